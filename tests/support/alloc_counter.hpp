#pragma once
// Counts heap allocations (malloc, calloc, realloc, aligned_alloc, operator new) made by this
// process, for the no-heap tests. Works plain (interposes malloc) and under AddressSanitizer
// (uses the sanitizer's allocation hooks).

#include <cstddef>

namespace spb::test {

/// Number of heap allocations since the process started.
std::size_t allocation_count() noexcept;

/// Counts allocations made between construction and count().
class AllocationCounter {
 public:
  AllocationCounter() noexcept : start_(allocation_count()) {}
  [[nodiscard]] std::size_t count() const noexcept { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace spb::test
