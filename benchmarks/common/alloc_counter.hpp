// Counts heap allocations made by this program (include in exactly one .cpp of a benchmark).
#ifndef RIDGELINE_BENCH_ALLOC_COUNTER_HPP
#define RIDGELINE_BENCH_ALLOC_COUNTER_HPP

#include <atomic>
#include <cstdlib>
#include <new>

namespace ridgeline::bench {
inline std::atomic<long long> heap_allocations{0};
}

void* operator new(std::size_t n) {
  ridgeline::bench::heap_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  ridgeline::bench::heap_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#endif
