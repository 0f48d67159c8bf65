// The core types never touch the heap: fixed-capacity vectors, image views and results.
#include <doctest/doctest.h>

#include <cstdint>

#include "alloc_guard.hpp"
#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace {
inline void escape(const void* p) { __asm__ __volatile__("" : : "g"(p) : "memory"); }
}  // namespace

TEST_CASE("noalloc: fixed_vector and vector_ref fill, overflow, copy and clear on no heap") {
  int sum = 0;
  std::uint32_t overflow = 0;
  const auto stats = ridgeline_test::count_allocations([&] {
    ridgeline::fixed_vector<int, 64> v;
    for (int i = 0; i < 100; ++i) (void)v.try_push_back(i);  // 36 overflow
    overflow = v.overflow_count();
    ridgeline::fixed_vector<int, 64> copy = v;
    copy.truncate(10);
    copy.pop_back();
    for (int x : copy) sum += x;
    int storage[4];
    ridgeline::vector_ref<int> ref(storage, 4);
    ref.unchecked_push_back(5);
    sum += ref.back();
    v.clear();
    escape(&v);
    escape(&copy);
  });
  CHECK(stats.allocations == 0);
  CHECK(stats.deallocations == 0);
  CHECK(overflow == 36);
  CHECK(sum == 36 + 5);
}

TEST_CASE("noalloc: image_view creation, failure and row access on no heap") {
  static std::uint16_t pixels[8 * 6];
  for (int i = 0; i < 8 * 6; ++i) pixels[i] = static_cast<std::uint16_t>(i * 7);
  std::uint32_t total = 0;
  bool rejected = false;
  const auto stats = ridgeline_test::count_allocations([&] {
    auto view = ridgeline::image_view<std::uint16_t>::from_bytes_per_line(pixels, 6, 6, 16, 12);
    if (!view) return;
    for (std::int32_t y = 0; y < view->height_px(); ++y) {
      const auto line = view->row(y);
      for (std::int32_t x = 0; x < line.size_px; ++x) total += line[x];
    }
    auto bad = ridgeline::image_view<std::uint8_t>::create(nullptr, 4, 4, 2);
    rejected = !bad && bad.error() == ridgeline::status::invalid_argument;
    ridgeline::mutable_image_view<std::uint16_t> out{pixels, 8, 6, 8, 16};
    out.row_ptr(5)[7] = 1;
    total += out.view().at(7, 5);
  });
  CHECK(stats.allocations == 0);
  CHECK(rejected);
  CHECK(total > 0);
}

TEST_CASE("noalloc: result and subpixel arithmetic on no heap") {
  std::int32_t px = 0;
  const auto stats = ridgeline_test::count_allocations([&] {
    ridgeline::result<ridgeline::subpixel> r = ridgeline::subpixel::from_q8(3 * 256 + 130);
    ridgeline::result<ridgeline::subpixel> moved = static_cast<decltype(r)&&>(r);
    ridgeline::result<ridgeline::subpixel> failed = ridgeline::status::not_found;
    failed = moved;
    px = failed.value().round_px() + moved.value_or(ridgeline::subpixel{}).round_px();
    escape(&failed);
  });
  CHECK(stats.allocations == 0);
  CHECK(px == 8);
}
