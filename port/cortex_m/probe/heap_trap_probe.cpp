// Must fail to link: proves the heap trap of cortex_m.ld. tests/cross builds it and expects
// the link error naming spb_heap_is_forbidden_in_firmware.
#include <cstdlib>
#include <new>

int main() {
  void* p = std::malloc(16);
  int* q = new int(3);
  const int r = (p != nullptr ? 1 : 0) + *q;
  delete q;
  std::free(p);
  return r;
}
