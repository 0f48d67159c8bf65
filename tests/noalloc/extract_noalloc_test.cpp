// The whole extraction pipeline, with every heap call counted: rendering a frame, extracting
// it whole and streamed, with every spot policy, both weights, every centre estimator, both axes, the reflection
// correction and the baselines.
// Any allocation fails the test.
#include <doctest/doctest.h>

#include <cstdint>

#include "alloc_guard.hpp"
#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/ggcm.hpp"
#include "ridgeline/extract/reflection.hpp"
#include "ridgeline/extract/steger.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

namespace {
constexpr int w = 320, h = 240;
std::uint8_t frame8[w * h];
std::uint8_t transposed8[w * h];
std::uint16_t frame16[w * h];
sim::truth_row truth[w];
stripe_point points[w];
frame_extractor<std::uint8_t, 512> fx8;
frame_extractor<std::uint16_t, 512> fx16;
stripe_extractor<std::uint8_t> stream8;
steger_scratch<512> steger_rows;
column_stream_extractor<std::uint8_t, 512, 4, 32> column_stream;
region_record<region_record_full_samples> regions[w];  // the reflection correction's records
column_stream_extractor<std::uint8_t, 512, 4, 32, region_record<region_record_full_samples>> column_records;
}  // namespace

TEST_CASE("no allocation: simulate and extract with every policy, weight, centre estimator and axis") {
  REQUIRE(ridgeline_test::malloc_is_counted());
  long points_seen = 0;
  const ridgeline_test::alloc_stats s = ridgeline_test::count_allocations([&] {
    for (sim::scenario_id id : sim::all_scenarios) {
      sim::stripe_scenario sc = sim::make_scenario(id, w, h);
      if (sc.bit_depth > 8) {
        mutable_image_view<std::uint16_t> mv{frame16, w, h, w, sc.bit_depth};
        if (sim::render_stripe_frame(sc, 5, mv, truth, w) != status::ok) return;
        (void)fx16.configure(default_config_for_bit_depth(sc.bit_depth));
        if (fx16.extract(mv.view(), points, w) != status::ok) return;
        points_seen += fx16.stats().measured_points;
        continue;
      }
      mutable_image_view<std::uint8_t> mv{frame8, w, h, w, 8};
      if (sim::render_stripe_frame(sc, 5, mv, truth, w) != status::ok) return;
      for (spot_policy p : {spot_policy::best, spot_policy::strongest, spot_policy::first, spot_policy::last}) {
        for (centroid_weight cw : {centroid_weight::density, centroid_weight::linear}) {
          extractor_config cfg;
          cfg.policy = p;
          cfg.weight = cw;
          (void)fx8.configure(cfg);
          if (fx8.extract(mv.view(), points, w) != status::ok) return;
          points_seen += fx8.stats().measured_points;
        }
      }
      // Every centre estimator (issue 12).
      for (centre_estimator ce : {centre_estimator::peak, centre_estimator::robust, centre_estimator::two}) {
        extractor_config cfg;
        cfg.centre = ce;
        (void)fx8.configure(cfg);
        if (fx8.extract(mv.view(), points, w) != status::ok) return;
        points_seen += fx8.stats().measured_points;
      }
      (void)fx8.extract_all(mv.view(), [&](std::int32_t, const stripe_point& q) { points_seen += q.valid(); });
      // Streaming, row by row as a DMA line callback would deliver them.
      (void)stream8.configure(extractor_config{});
      (void)stream8.begin(w, 8);
      for (int y = 0; y < h; ++y)
        (void)stream8.push_line(mv.view().row(y), [&](std::int32_t, const stripe_point& q) { points_seen += q.valid(); });
      (void)stream8.finish([&](std::int32_t, const stripe_point& q) { points_seen += q.valid(); });
      // Columns.
      mutable_image_view<std::uint8_t> tv{transposed8, h, w, h, 8};
      (void)sim::transpose(mv.view(), tv);
      extractor_config cols;
      cols.axis = stripe_axis::cols;
      (void)fx8.configure(cols);
      if (fx8.extract(tv.view(), points, w, regions, w, reflection_config{}.moment_margin_px) != status::ok) return;
      points_seen += fx8.stats().measured_points;
      // The reflection correction on those points (both sides).
      for (reflection_side side : {reflection_side::after, reflection_side::before}) {
        reflection_config rc;
        rc.side = side;
        reflection_stats rs;
        if (correct_reflection(points, regions, h, rc, &rs) != status::ok) return;
        points_seen += rs.ground_points;
      }
      // The same records from the column stream.
      (void)column_records.configure(extractor_config{});
      (void)column_records.begin(h, 8);
      for (int y = 0; y < w; ++y) (void)column_records.push_row(tv.view().row(y));
      (void)column_records.finish([&](std::int32_t, const stripe_point& q) { points_seen += q.valid(); }, regions, w);
      // Columns streamed row by row.
      (void)column_stream.configure(extractor_config{});
      (void)column_stream.begin(h, 8);
      for (int y = 0; y < w; ++y) (void)column_stream.push_row(tv.view().row(y));
      (void)column_stream.finish([&](std::int32_t, const stripe_point& q) { points_seen += q.valid(); });
      // The two-component fit (centre_estimator::two), by rows and streamed by columns.
      extractor_config two;
      two.centre = centre_estimator::two;
      (void)fx8.configure(two);
      if (fx8.extract(mv.view(), points, w) != status::ok) return;
      points_seen += fx8.stats().measured_points;
      (void)column_stream.configure(two);
      (void)column_stream.begin(h, 8);
      for (int y = 0; y < w; ++y) (void)column_stream.push_row(tv.view().row(y));
      (void)column_stream.finish([&](std::int32_t, const stripe_point& q) { points_seen += q.valid(); });
      // Baselines.
      if (ggcm_frame(mv.view(), stripe_axis::rows, ggcm_config{}, points, w) != status::ok) return;
      if (steger_frame(mv.view(), stripe_axis::rows, steger_config{}, steger_rows, points, w) != status::ok) return;
    }
  });
  CHECK(s.allocations == 0);
  CHECK(s.deallocations == 0);
  CHECK(points_seen > 9L * 16 * h / 2);  // the pipeline really ran
}
