// ridgeline tests: count heap allocations made by the code under test.
//
// The noalloc test executable replaces every global operator new and operator delete (plain,
// array, nothrow, aligned, sized) and, on glibc, malloc, calloc, realloc, free, aligned_alloc,
// memalign and posix_memalign. Each replacement counts while at least one alloc_guard is armed
// and then forwards to the C library's allocator. doctest allocates for its own messages, so
// arm a guard only around the code under test and check the counts after stop():
//
//   ridgeline_test::alloc_guard guard;
//   run_the_pipeline();
//   guard.stop();
//   CHECK(guard.allocations() == 0);
//
// or, for one expression:
//
//   CHECK(ridgeline_test::count_allocations([&] { run_the_pipeline(); }).allocations == 0);
#ifndef RIDGELINE_TESTS_NOALLOC_ALLOC_GUARD_HPP
#define RIDGELINE_TESTS_NOALLOC_ALLOC_GUARD_HPP

#include <cstddef>

namespace ridgeline_test {

/// Counts since some starting point.
struct alloc_stats {
  std::size_t allocations = 0;    ///< calls that obtained memory (new, malloc, calloc, realloc...)
  std::size_t deallocations = 0;  ///< calls that released memory (delete, free of non-null)
  std::size_t bytes = 0;          ///< bytes requested by the counted allocations
};

/// Running totals of everything counted while armed (since the program started).
alloc_stats alloc_totals() noexcept;

/// True when this program's allocator is replaced and counting works; false on a C library
/// where only operator new/delete could be replaced (malloc then goes uncounted).
bool malloc_is_counted() noexcept;

/// Arms counting for its lifetime (guards nest; counting runs while any is armed).
class alloc_guard {
 public:
  alloc_guard() noexcept;
  ~alloc_guard();
  alloc_guard(const alloc_guard&) = delete;
  alloc_guard& operator=(const alloc_guard&) = delete;

  /// Disarms and freezes the counts; later calls do nothing. The destructor calls it too.
  void stop() noexcept;

  /// What was counted between construction and stop() (or now, while still armed).
  alloc_stats counted() const noexcept;
  std::size_t allocations() const noexcept { return counted().allocations; }
  std::size_t deallocations() const noexcept { return counted().deallocations; }

 private:
  alloc_stats start_{};
  alloc_stats stop_{};
  bool armed_ = false;
};

/// Runs f() under a guard and returns what it counted.
template <typename F>
alloc_stats count_allocations(F&& f) {
  alloc_guard guard;
  static_cast<F&&>(f)();
  guard.stop();
  return guard.counted();
}

}  // namespace ridgeline_test

#endif  // RIDGELINE_TESTS_NOALLOC_ALLOC_GUARD_HPP
