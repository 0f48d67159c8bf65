// Tests of the allocation counter itself: it must see every kind of heap use, or a green
// noalloc test would prove nothing.
#include <doctest/doctest.h>

#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include "alloc_guard.hpp"

namespace {

// Makes p observable so the optimiser cannot elide the allocation that produced it.
inline void escape(const void* p) { __asm__ __volatile__("" : : "g"(p) : "memory"); }

struct alignas(64) over_aligned {
  unsigned char bytes[64];
};

}  // namespace

TEST_CASE("alloc_guard: counts a std::vector that grows") {
  ridgeline_test::alloc_guard guard;
  {
    std::vector<int> v;
    for (int i = 0; i < 100; ++i) v.push_back(i);
    escape(v.data());
  }
  guard.stop();
  CHECK(guard.allocations() >= 1);
  CHECK(guard.deallocations() == guard.allocations());
  CHECK(guard.counted().bytes >= 100 * sizeof(int));
}

TEST_CASE("alloc_guard: counts every form of operator new") {
  const auto stats = ridgeline_test::count_allocations([] {
    int* a = new int(1);
    escape(a);
    delete a;
    int* b = new int[8];
    escape(b);
    delete[] b;
    int* c = new (std::nothrow) int(3);
    escape(c);
    delete c;
    auto* d = new over_aligned;  // aligned operator new (C++17)
    escape(d);
    delete d;
    auto* e = new over_aligned[2];
    escape(e);
    delete[] e;
    auto f = std::make_unique<long>(7);
    escape(f.get());
  });
  CHECK(stats.allocations == 6);
  CHECK(stats.deallocations == 6);
}

TEST_CASE("alloc_guard: counts the C allocation functions") {
  if (!ridgeline_test::malloc_is_counted()) {
    MESSAGE("malloc is not replaced on this C library; only operator new is counted");
    return;
  }
  const auto stats = ridgeline_test::count_allocations([] {
    void* a = std::malloc(16);
    escape(a);
    a = std::realloc(a, 4096);
    escape(a);
    std::free(a);
    void* b = std::calloc(4, 8);
    escape(b);
    std::free(b);
    void* c = std::aligned_alloc(64, 128);
    escape(c);
    std::free(c);
  });
  CHECK(stats.allocations == 4);
  CHECK(stats.deallocations == 3);
}

TEST_CASE("alloc_guard: counts nothing outside its lifetime, nothing for no heap use") {
  std::vector<int> before(10);
  escape(before.data());
  const auto stats = ridgeline_test::count_allocations([] {
    int local[16] = {};
    escape(local);
  });
  CHECK(stats.allocations == 0);
  CHECK(stats.deallocations == 0);
  std::vector<int> after(10);
  escape(after.data());
}
