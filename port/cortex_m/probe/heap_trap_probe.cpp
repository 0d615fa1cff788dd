// Must fail to link: newlib's printf of a float needs its allocator, so the link-time heap
// trap (src/heap_trap.cpp, cortex_m.ld) fires. tests/cross builds it and expects that error.
#include <cstdio>

int main() {
  char text[32];
  return std::snprintf(text, sizeof text, "%f", 1.5) > 0 ? 0 : 1;
}
