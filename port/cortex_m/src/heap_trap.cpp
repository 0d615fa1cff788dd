// Heap traps; see cortex_m.ld.
//
// 1. Link time: newlib's allocator grows the heap through _sbrk. This is the only _sbrk, in
//    the section .spb_heap_trap, which cortex_m.ld requires to be empty after the linker's
//    garbage collection: any reachable use of newlib's allocator (printf of a float, its
//    assert, strdup, ...) fails the link.
// 2. Run time: the images link with --wrap for malloc, calloc, realloc and free, so no
//    allocator is linked at all and a call that does reach them ends here, reports and exits
//    with status 72. Eigen's fixed-size decompositions keep such calls on fallback paths that
//    never run for small fixed sizes (SelfAdjointEigenSolver<6x6> only calls aligned_malloc
//    for a null buffer or blocks of 48+); those paths stay linkable and die loudly if reached.
// libstdc++'s operator new and exceptions reach newlib's allocator and fail the link too;
// tests/cross also checks with nm that no _Znwj, _Znaj,
// __cxa_throw or __cxa_allocate_exception is in an image.

#include <cstddef>

#include "spb/port/cortex_m/semihosting.hpp"

namespace {

constexpr int kHeapExitCode = 72;

[[noreturn]] void heap_used(const char* what) noexcept {
  spb::port::cortex_m::semihost_write("spb: heap use in firmware: ");
  spb::port::cortex_m::semihost_write(what);
  spb::port::cortex_m::semihost_write("\n");
  spb::port::cortex_m::semihost_exit(kHeapExitCode);
}

}  // namespace

extern "C" __attribute__((section(".spb_heap_trap"))) void* _sbrk(std::ptrdiff_t) { heap_used("_sbrk"); }

extern "C" void* __wrap_malloc(std::size_t) { heap_used("malloc"); }
extern "C" void* __wrap_calloc(std::size_t, std::size_t) { heap_used("calloc"); }
extern "C" void* __wrap_realloc(void*, std::size_t) { heap_used("realloc"); }
extern "C" void __wrap_free(void*) { heap_used("free"); }
