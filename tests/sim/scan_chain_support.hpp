// The scan chain of the scan tests (scan_volume_test.cpp, scan_transparent_test.cpp): a part
// scanned by the simulator through measure/scan_volume.hpp, and the scenes they share.
#ifndef RIDGELINE_TESTS_SIM_SCAN_CHAIN_SUPPORT_HPP
#define RIDGELINE_TESTS_SIM_SCAN_CHAIN_SUPPORT_HPP

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace ridgeline_test_scan_chain {

using namespace ridgeline;

// Columns of up to 960 px, 1280 of them: both scenes; maps up to chain_width_cells across.
inline constexpr std::int32_t chain_width_cells = 2048;
using chain_type = scan_volume<std::uint8_t, 960, 1280, static_cast<std::size_t>(chain_width_cells), 16384, 4096>;

// The profiler-resolution scene of bench_volume.
inline sim::calib_scene profiler_scene() {
  sim::calib_scene s = sim::default_calib_scene(1280, 960);
  s.camera.fx_px *= 2.0;
  s.camera.fy_px *= 2.0;
  return s;
}

struct scan_options {
  sim::calib_scene scene = sim::default_calib_scene();
  std::int32_t cell_um = 100;
  double reflection_intensity = 0.0;  ///< 0: off
  std::int32_t centroid_half_window_px = 0;
  reflection_side correction = reflection_side::none;
  sim::dropout_settings dropout{};
  bool transparent = false;  ///< for_transparent_parts(): leading edge, side from the calibration, fit
  double surface_gain = -1.0;  ///< the features' stripe gain; < 0: the part's own
  bool reflection_moments = false;  ///< reflection_method::moments instead of the settings' method
  bool keep_raw_map = false;  ///< also build the map of the chain's profiles before any plane (scan_outcome::raw_cells)
  bool ray_table = false;  ///< map by the calibration's ray table (scan_mapping::ray_table) instead of exactly
  bool y_spread = true;  ///< scan_volume_config::y_spread
};

struct scan_outcome {
  std::vector<scan_region> regions;
  scan_volume_result result{};
  scan_volume_stats stats{};
  depth_build_stats depth{};
  std::size_t frames = 0;
  reflection_side side_used = reflection_side::none;  ///< the chain's, resolved
  // The simulator's side of the reflection: columns where the truth has both the stripe on a
  // feature and the reflection, with the reflection at larger v (after) and smaller v.
  std::size_t truth_after = 0, truth_before = 0;
  scan_map_plan plan{};
  scan_volume_config config{};  ///< what the chain was given
  /// With scan_options::keep_raw_map: the chain's profiles (last_profile()) binned by a second
  /// builder with the chain's depth settings: the map a receiver or a file holds, unlevelled.
  std::vector<std::int32_t> raw_cells;
};

// Scans `part` at `pitch_mm` with noise seed `seed` through the chain, set up as every scan is
// (measure/scan_plan.hpp: the map over the platform the camera sees, cells opt.cell_um across,
// one row per frame; the scan defaults). Chain: chain_type or another scan_volume of its sizes.
template <typename Chain = chain_type>
scan_outcome run_scan(const sim::scan_part& part_in, double pitch_mm, std::uint64_t seed, const scan_options& opt = {}) {
  sim::scan_part part = part_in;
  if (opt.surface_gain >= 0.0)
    for (std::int32_t k = 0; k < part.feature_count; ++k) part.features[static_cast<std::size_t>(k)].surface_gain = opt.surface_gain;
  sim::scan_setup setup = sim::default_scan_setup(part, pitch_mm, opt.scene);
  setup.seed = seed;
  setup.reflection.enabled = opt.reflection_intensity > 0.0;
  setup.reflection.relative_intensity = opt.reflection_intensity;
  setup.dropout = opt.dropout;
  const sim::calib_scene& sc = setup.scene;
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sc);
  const std::int32_t dy_um = static_cast<std::int32_t>(std::lround(pitch_mm * 1000.0));
  const result<scan_map_plan> plan = plan_scan_map(cal, opt.cell_um, setup.frame_count, dy_um, chain_width_cells);
  REQUIRE(plan);
  std::vector<std::int32_t> cells(plan->cell_count());
  const result<depth_map> map = plan->map_over(cells.data());
  REQUIRE(map);
  scan_settings settings;
  settings.extraction.axis = stripe_axis::cols;
  settings.extraction.centroid_half_window_px = opt.centroid_half_window_px;
  settings.reflection = opt.correction;
  settings.pitch_um = dy_um;
  settings.cell_um = opt.cell_um;
  settings.transparent = opt.transparent;
  REQUIRE(validate(settings) == status::ok);
  scan_volume_config cfg = make_scan_volume_config(settings);
  if (opt.reflection_moments) cfg.reflection.method = reflection_method::moments;
  std::vector<std::int32_t> rays;
  if (opt.ray_table) {
    rays.resize(calib::ray_table::values_for(cfg.extraction.axis, cal.image_width_px, cal.image_height_px, 0));
    REQUIRE(calib::build_ray_table(cal, cfg.extraction.axis, 0, rays.data(), rays.size(), cfg.table) == status::ok);
    cfg.mapping = scan_mapping::ray_table;
  }
  cfg.y_spread = opt.y_spread;
  auto chain = std::make_unique<Chain>();
  REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
  scan_outcome out;
  out.side_used = chain->config().reflection.side;
  out.plan = *plan;
  out.config = cfg;
  auto raw_builder = std::make_unique<depth_map_builder<static_cast<std::size_t>(chain_width_cells)>>();
  result<depth_map> raw = status::invalid_argument;
  if (opt.keep_raw_map) {
    out.raw_cells.assign(plan->cell_count(), depth_invalid_um);
    raw = plan->map_over(out.raw_cells.data());
    REQUIRE(raw);
    REQUIRE(raw_builder->begin(*raw, cfg.depth) == status::ok);
  }
  std::vector<std::uint8_t> px(static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px));
  const mutable_image_view<std::uint8_t> view{px.data(), sc.width_px, sc.height_px, sc.width_px, 8};
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(sc.width_px));
  auto ws = std::make_unique<sim::scan_workspace>();
  for (std::int32_t n = 0; n < setup.frame_count; ++n) {
    REQUIRE(sim::render_scan_frame(setup, part, n, view, truth.data(), truth.size(), *ws) == status::ok);
    REQUIRE(chain->push_frame_trigger(view.view(), n) == status::ok);
    if (opt.keep_raw_map) REQUIRE(raw_builder->push_profile_trigger(n, chain->last_profile(), chain->last_profile_count()));
    for (const sim::scan_column_truth& t : truth)
      if (t.present && t.reflection && t.feature >= 0 && std::fabs(t.reflection_v_px - t.v_px) > 1.0)
        ++(t.reflection_v_px > t.v_px ? out.truth_after : out.truth_before);
  }
  if (opt.keep_raw_map) REQUIRE(raw_builder->finish() == status::ok);
  out.regions.resize(32);
  std::vector<std::uint8_t> mask(cells.size());
  const result<scan_volume_result> r = chain->finish(out.regions.data(), out.regions.size(), mask.data(), mask.size());
  REQUIRE(r);
  out.result = *r;
  out.regions.resize(r->regions_written);
  out.stats = chain->stats();
  out.depth = chain->depth_stats();
  out.frames = static_cast<std::size_t>(setup.frame_count);
  (void)truth;
  return out;
}

// A scene of width_px x 3/4 width_px px with focal_scale times default_calib_scene's focal
// length (which grows with the width), whose camera looks at the laser from either side at
// tilt_deg from the vertical (default_calib_scene: 30 deg, from -Y): from the other side the
// part's stripe moves the other way along the columns, and so does the substrate's reflection.
inline sim::calib_scene two_sided_scene(std::int32_t width_px, double focal_scale, double tilt_deg, bool other_side) {
  sim::calib_scene s = sim::default_calib_scene(width_px, width_px * 3 / 4);
  s.camera.fx_px *= focal_scale;
  s.camera.fy_px *= focal_scale;
  const double cx_w = s.board_origin_x_mm + 0.5 * (s.board.cols - 1) * s.board.pitch_mm;
  const double cy_w = s.board_origin_y_mm + 0.5 * (s.board.rows - 1) * s.board.pitch_mm;
  const double tilt = tilt_deg * 3.14159265358979323846 / 180.0;
  const double dist = (150.0 - 7.0) / std::cos(tilt);
  const double dy = dist * std::sin(tilt) * (other_side ? 1.0 : -1.0);
  s.world_to_camera = sim::look_at_pose(Eigen::Vector3d(cx_w, cy_w + dy, 150.0), Eigen::Vector3d(cx_w, cy_w, 7.0));
  return s;
}

}  // namespace ridgeline_test_scan_chain

#endif  // RIDGELINE_TESTS_SIM_SCAN_CHAIN_SUPPORT_HPP
