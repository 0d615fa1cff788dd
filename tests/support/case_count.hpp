#pragma once
// How many random cases a property test runs: `full` by default. SPB_TEST_CASES_PERCENT=N
// runs N % of them (at least one): scripts/cross-test sets it for the suites it runs under
// emulation in CI, where the full counts would take most of the CI's time.

#include <algorithm>
#include <cstdlib>

namespace spb::test {

inline int case_count(int full) {
  const char* percent = std::getenv("SPB_TEST_CASES_PERCENT");
  if (percent == nullptr || *percent == '\0') return full;
  const long p = std::clamp(std::strtol(percent, nullptr, 10), 0L, 100L);
  return std::max(1, static_cast<int>(static_cast<long>(full) * p / 100));
}

}  // namespace spb::test
