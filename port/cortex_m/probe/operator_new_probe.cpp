// Links, but with operator new in the image: tests/cross runs the no-heap symbol check on it
// and expects that check to fail, so the check is known to see a heap user.
#include <new>

int* volatile g_sink = nullptr;

int main() {
  g_sink = new int(3);
  return *g_sink == 3 ? 0 : 1;
}
