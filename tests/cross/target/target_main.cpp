// The on-target test runner: runs every TEST() linked into the image and exits (through
// semihosting) with the number of failed tests, so QEMU's exit status is the result.

#include "spb/port/cortex_m/semihosting.hpp"
#include "target_test.hpp"

namespace spb::target_test {
namespace {

using spb::port::cortex_m::semihost_write;
using spb::port::cortex_m::TextLine;

TestCase* g_first = nullptr;
TestCase* g_last = nullptr;
int g_failures_in_test = 0;

}  // namespace

Registrar::Registrar(TestCase& tc) noexcept {
  tc.next = nullptr;
  if (g_last == nullptr) {
    g_first = &tc;
  } else {
    g_last->next = &tc;
  }
  g_last = &tc;
}

Failure::Failure(const char* file, int line, const char* check) noexcept {
  ++g_failures_in_test;
  line_.add(file).add(":").add(static_cast<std::int64_t>(line)).add(": failed: ").add(check);
}

Failure::~Failure() {
  line_.add("\n");
  semihost_write(line_.c_str());
}

int run_all() noexcept {
  int tests = 0;
  int failed = 0;
  for (TestCase* tc = g_first; tc != nullptr; tc = tc->next) {
    TextLine line;
    line.add("[ RUN      ] ").add(tc->suite).add(".").add(tc->name).add("\n");
    semihost_write(line.c_str());
    g_failures_in_test = 0;
    tc->body();
    ++tests;
    line.clear();
    line.add(g_failures_in_test == 0 ? "[       OK ] " : "[  FAILED  ] ").add(tc->suite).add(".");
    line.add(tc->name).add("\n");
    semihost_write(line.c_str());
    failed += g_failures_in_test == 0 ? 0 : 1;
  }
  TextLine summary;
  summary.add("[==========] ").add(static_cast<std::int64_t>(tests)).add(" tests, ");
  summary.add(static_cast<std::int64_t>(failed)).add(" failed (").add(sizeof(SPB_SCALAR) == 4 ? "float" : "double");
  summary.add(", ").add(static_cast<std::int64_t>(kPropertyCases)).add(" random cases per property)\n");
  semihost_write(summary.c_str());
  return failed;
}

}  // namespace spb::target_test

int main() { return spb::target_test::run_all(); }
