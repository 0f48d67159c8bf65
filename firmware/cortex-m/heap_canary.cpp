// Not part of any firmware: the object that firmware_no_heap_check_detects_heap feeds to the
// no-heap check, which must reject it (operator new, operator delete, __cxa_throw, malloc).
#include <cstdlib>

int* ridgeline_canary_allocate(int n) {
  if (n < 0) throw n;
  void* raw = std::malloc(4);
  std::free(raw);
  return new int[static_cast<unsigned>(n)];
}

void ridgeline_canary_release(int* p) { delete[] p; }
