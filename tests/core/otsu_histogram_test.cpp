#include <doctest/doctest.h>

#include <cstdint>

#include "ridgeline/core/otsu_histogram.hpp"

namespace ridgeline_test_otsu_histogram {

using namespace ridgeline;

TEST_CASE("otsu_histogram: two modes with a gap: the first split or the middle of the plateau") {
  // 6 counts at bin 10 and 4 at bin 20: every split 10..19 separates them equally well.
  std::uint32_t bins[32] = {};
  bins[10] = 6;
  bins[20] = 4;
  const result<otsu_result> mid = otsu_threshold_1d(bins, 32);
  const result<otsu_result> first = otsu_threshold_1d(bins, 32, otsu_tie::first);
  REQUIRE(mid);
  REQUIRE(first);
  CHECK(mid->threshold_bin == 14);  // (10 + 19) / 2
  CHECK(first->threshold_bin == 10);
  // w0 w1 (mu0 - mu1)^2 with weights 0.6, 0.4 and 10 bins apart; two spikes: separability 1.
  CHECK(mid->between_variance == doctest::Approx(0.6 * 0.4 * 100.0));
  CHECK(first->between_variance == doctest::Approx(0.6 * 0.4 * 100.0));
  CHECK(first->separability == doctest::Approx(1.0));
}

TEST_CASE("otsu_histogram: one level or no bins") {
  std::uint32_t one[8] = {0, 0, 7, 0, 0, 0, 0, 0};
  CHECK(otsu_threshold_1d(one, 8).error() == status::not_found);
  CHECK(otsu_threshold_1d(one, 8, otsu_tie::first).error() == status::not_found);
  CHECK(otsu_threshold_1d(nullptr, 8).error() == status::invalid_argument);
  CHECK(otsu_threshold_1d(one, 1).error() == status::invalid_argument);
}

}  // namespace ridgeline_test_otsu_histogram
