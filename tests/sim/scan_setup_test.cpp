// The scan set-up every driver shares (measure/scan_plan.hpp, measure/scan_defaults.hpp) and
// the simulator's helpers for it (part names, sim/scan_match.hpp): the map's geometry against
// calib::platform_x_range_mm computed here, every setting carried into the chain's
// configuration, the refusals, and region-to-feature matching on hand-made regions.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/sim/scan_match.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace ridgeline_test_scan_setup {

using namespace ridgeline;

TEST_CASE("plan_scan_map: whole cells over the platform the camera sees, one row per frame") {
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sim::default_calib_scene());
  double lo = 0.0, hi = 0.0;
  REQUIRE(calib::platform_x_range_mm(cal, lo, hi));
  const result<scan_map_plan> p = plan_scan_map(cal, 100, 81, 300, 4096);
  REQUIRE(p);
  const std::int32_t first = static_cast<std::int32_t>(std::floor(lo * 10.0));  // 100 um cells
  const std::int32_t last = static_cast<std::int32_t>(std::ceil(hi * 10.0));
  CHECK(p->x0_um == first * 100);
  CHECK(p->width_cells == last - first + 1);
  CHECK(p->x0_um <= lo * 1000.0);
  CHECK(p->x0_um + (p->width_cells - 1) * 100 >= hi * 1000.0);
  CHECK(p->height_cells == 81);
  CHECK(p->dx_um == 100);
  CHECK(p->dy_um == 300);
  CHECK(p->y0_um == 0);
  CHECK(p->cell_count() == static_cast<std::size_t>(p->width_cells) * 81u);
  std::vector<std::int32_t> cells(p->cell_count());
  const result<depth_map> m = p->map_over(cells.data());
  REQUIRE(m);
  CHECK(m->width_cells() == p->width_cells);
  CHECK(m->x0_um() == p->x0_um);
  // Refusals.
  CHECK(plan_scan_map(cal, 100, 81, 300, p->width_cells - 1).error() == status::too_large);
  CHECK(plan_scan_map(cal, 100, 81, 300, p->width_cells));
  CHECK(plan_scan_map(cal, 0, 81, 300, 4096).error() == status::invalid_argument);
  CHECK(plan_scan_map(cal, 100, 0, 300, 4096).error() == status::invalid_argument);
  CHECK(plan_scan_map(cal, 100, 81, 0, 4096).error() == status::invalid_argument);
}

TEST_CASE("make_scan_volume_config carries every setting; the defaults are scan_defaults'") {
  const scan_volume_config d = make_scan_volume_config(scan_settings{});
  CHECK(d.threshold_um == scan_defaults::threshold_um);
  CHECK(d.segment.min_area_mm2 == scan_defaults::min_area_mm2);
  CHECK(d.rim_margin_cells == scan_defaults::rim_margin_cells);
  CHECK(d.datum_ring_cells == scan_defaults::datum_ring_cells);
  CHECK(d.depth.max_gap_um == scan_defaults::max_gap_um);
  CHECK(d.mapping == scan_mapping::exact);  // `ridgeline scan` maps exactly; the head opts into its ray table
  // scan_volume_config's own defaults are the same rules.
  const scan_volume_config plain{};
  CHECK(plain.threshold_um == d.threshold_um);
  CHECK(plain.segment.min_area_mm2 == d.segment.min_area_mm2);
  CHECK(plain.depth.max_gap_um == d.depth.max_gap_um);

  scan_settings s;
  s.extraction.axis = stripe_axis::cols;
  s.extraction.policy = spot_policy::nearest;
  s.pitch_um = 250;
  s.encoder_um_per_count_q16 = 3 * 65536 / 2;
  s.max_gap_um = 900;
  s.threshold_um = 70;
  s.min_area_mm2 = 0.25;
  s.rim_margin_cells = 3;
  s.datum_ring_cells = 2;
  s.reflection = reflection_side::before;
  CHECK(validate(s) == status::ok);
  scan_volume_config c = make_scan_volume_config(s);
  CHECK(c.extraction.axis == stripe_axis::cols);
  CHECK(c.extraction.policy == spot_policy::nearest);
  CHECK(c.depth.trigger_pitch_um_q16 == 250 * 65536);
  CHECK(c.depth.encoder_um_per_count_q16 == 3 * 65536 / 2);
  CHECK(c.depth.max_gap_um == 900);
  CHECK(c.threshold_um == 70);
  CHECK(c.segment.min_area_mm2 == 0.25);
  CHECK(c.rim_margin_cells == 3);
  CHECK(c.datum_ring_cells == 2);
  CHECK(c.reflection.side == reflection_side::before);
  CHECK_FALSE(needs_rising_end(c));
  const scan_analysis_config a = analysis_config(c);
  CHECK(a.threshold_um == 70);
  CHECK(a.rim_margin_cells == 3);
  CHECK(a.datum_ring_cells == 2);
  CHECK(a.segment.min_area_mm2 == 0.25);
  // Transparent: the material's policy and side, unless given.
  s.transparent = true;
  c = make_scan_volume_config(s);
  CHECK(c.extraction.policy == spot_policy::leading_edge);
  CHECK(c.reflection.side == reflection_side::automatic);
  CHECK(needs_rising_end(c));
  s.policy_given = true;
  s.reflection_given = true;
  c = make_scan_volume_config(s);
  CHECK(c.extraction.policy == spot_policy::nearest);
  CHECK(c.reflection.side == reflection_side::before);
  // The limits.
  scan_settings bad;
  bad.rim_margin_cells = scan_limits::max_rim_margin_cells + 1;
  CHECK(validate(bad) == status::invalid_argument);
  bad = scan_settings{};
  bad.cell_um = 0;
  CHECK(validate(bad) == status::invalid_argument);
  bad = scan_settings{};
  bad.min_area_mm2 = -0.1;
  CHECK(validate(bad) == status::invalid_argument);
  bad = scan_settings{};
  bad.threshold_um = -1;
  CHECK(validate(bad) == status::invalid_argument);
}

TEST_CASE("part names: every ready-made part by name, anything else refused") {
  for (sim::scan_part_kind k : {sim::scan_part_kind::straight, sim::scan_part_kind::curved,
                                sim::scan_part_kind::annular, sim::scan_part_kind::dots}) {
    sim::scan_part_kind back = sim::scan_part_kind::dots;
    REQUIRE(sim::part_kind_from_string(to_string(k), back) == status::ok);
    CHECK(back == k);
  }
  CHECK(sim::make_part(sim::scan_part_kind::dots).feature_count == 5);
  CHECK(sim::part_volume_mm3(sim::make_part(sim::scan_part_kind::straight)) ==
        sim::part_volume_mm3(sim::make_straight_bead_part()));
  sim::scan_part_kind k = sim::scan_part_kind::curved;
  CHECK(sim::part_kind_from_string("cube", k) == status::invalid_argument);
  CHECK(sim::part_kind_from_string("", k) == status::invalid_argument);
  CHECK(sim::part_kind_from_string("dot", k) == status::invalid_argument);
  CHECK(sim::part_kind_from_string(nullptr, k) == status::invalid_argument);
  CHECK(k == sim::scan_part_kind::curved);
}

TEST_CASE("match_regions_to_features: the nearest footprint centre within 3 mm, and back") {
  const sim::scan_part part = sim::make_dots_part();  // dots at X 24, 31, 38, 45, 52, Y 6, 8, 10, 8, 6
  const sim::scan_setup setup = sim::default_scan_setup(part, 0.2);
  // Map Y = part Y - y_start; y_start = box y_min - 1 mm.
  const double y0 = setup.y_start_mm;
  std::vector<scan_region> r(4);
  r[0].measure.centroid_x_mm = 38.4;  // dot 2 (0.4 mm off)
  r[0].measure.centroid_y_mm = 10.0 - y0;
  r[1].measure.centroid_x_mm = 24.0;  // dot 0, off by 2.9 mm in Y
  r[1].measure.centroid_y_mm = 6.0 - y0 + 2.9;
  r[2].measure.centroid_x_mm = 60.0;  // nothing within 3 mm
  r[2].measure.centroid_y_mm = 6.0 - y0;
  r[3].measure.centroid_x_mm = 38.1;  // dot 2 again, nearer
  r[3].measure.centroid_y_mm = 10.0 - y0;
  std::vector<sim::region_match> m(r.size());
  sim::match_regions_to_features(r.data(), r.size(), part, setup, m.data());
  CHECK(m[0].feature == 2);
  CHECK(m[0].distance_mm == doctest::Approx(0.4));
  CHECK(m[1].feature == 0);
  CHECK(m[1].distance_mm == doctest::Approx(2.9));
  CHECK(m[2].feature == -1);
  CHECK(m[3].feature == 2);
  std::int32_t of[5];
  sim::regions_of_features(m.data(), m.size(), part.feature_count, of);
  CHECK(of[0] == 1);
  CHECK(of[1] == -1);
  CHECK(of[2] == 3);  // the nearer of the two
  CHECK(of[3] == -1);
  CHECK(of[4] == -1);
}

}  // namespace ridgeline_test_scan_setup
