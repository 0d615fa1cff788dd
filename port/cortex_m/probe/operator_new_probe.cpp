// Links, with an operator new of its own (libstdc++'s would fail the link on the heap trap):
// tests/cross runs the no-heap symbol check on it and expects that check to fail, so the
// check is known to see a heap user that the link-time trap cannot.
#include <cstddef>
#include <new>

namespace {
alignas(8) unsigned char g_arena[64];
}  // namespace

[[gnu::noinline]] void* operator new(std::size_t) { return g_arena; }
[[gnu::noinline]] void operator delete(void*) noexcept {}
[[gnu::noinline]] void operator delete(void*, std::size_t) noexcept {}

int* volatile g_sink = nullptr;

int main() {
  g_sink = new int(3);
  const int r = *g_sink == 3 ? 0 : 1;
  delete g_sink;
  return r;
}
