// End to end: simulated scans of the ready-made parts (sim/scan_scene.hpp: the real
// triangulation geometry, occlusion, noise, transparent-bead reflection) through the whole
// chain of measure/scan_volume.hpp (extraction, mapping with the scene's calibration, depth
// map, datum plane, segmentation, eq. 16 volume), against the parts' exact volumes: at the
// default calibration scene (640 x 480, ~0.45 mm/px in Z: the measured state, short of the
// issue's goals) and at the profiler-resolution scene (1280 x 960, twice the focal length,
// ~0.11 mm/px in Z: the goals). The transparent-bead reflection is off except in the last
// case: in the default scene it lies 1-4 px from the stripe, inside the same candidate region,
// and pulls the centre down by ~1 px (measured -24 % volume with it on); see docs/volume.md.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

// A namespace per file: the calibration and scan tests build as unity translation units.
namespace ridgeline_test_scan_volume {

using namespace ridgeline;

// Columns of up to 960 px, 1280 of them: both scenes.
using chain_type = scan_volume<std::uint8_t, 960, 1280, 1024, 16384, 4096>;

// The profiler-resolution scene of bench_volume.
sim::calib_scene profiler_scene() {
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
};

// Scans `part` at `pitch_mm` with noise seed `seed` through the chain; map cells opt.cell_um
// across, one row per frame, X from the features' box - 3 mm.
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
  double box[4];
  sim::features_box_mm(part, box);
  const std::int32_t dx_um = opt.cell_um;
  const std::int32_t dy_um = static_cast<std::int32_t>(std::lround(pitch_mm * 1000.0));
  const std::int32_t width = static_cast<std::int32_t>(std::ceil((box[1] - box[0] + 6.0) * 1000.0 / dx_um));
  const std::int32_t height = setup.frame_count;
  std::vector<std::int32_t> cells(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  const result<depth_map> map = depth_map::create(cells.data(), width, height, width, dx_um, dy_um,
                                                  static_cast<std::int32_t>(std::lround((box[0] - 3.0) * 1000.0)), 0);
  REQUIRE(map);
  scan_volume_config cfg;
  cfg.extraction.axis = stripe_axis::cols;
  cfg.extraction.centroid_half_window_px = opt.centroid_half_window_px;
  cfg.reflection.side = opt.correction;
  cfg.depth.trigger_pitch_um_q16 = static_cast<std::int64_t>(dy_um) * 65536;
  cfg.depth.max_gap_um = 1500;  // occluded flanks: interpolated across, as profilers do
  cfg.segment.min_area_mm2 = 0.5;
  if (opt.transparent) cfg = for_transparent_parts(cfg);
  auto chain = std::make_unique<chain_type>();
  REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
  scan_outcome out;
  out.side_used = chain->config().reflection.side;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px));
  const mutable_image_view<std::uint8_t> view{px.data(), sc.width_px, sc.height_px, sc.width_px, 8};
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(sc.width_px));
  auto ws = std::make_unique<sim::scan_workspace>();
  for (std::int32_t n = 0; n < setup.frame_count; ++n) {
    REQUIRE(sim::render_scan_frame(setup, part, n, view, truth.data(), truth.size(), *ws) == status::ok);
    REQUIRE(chain->push_frame_trigger(view.view(), n) == status::ok);
    for (const sim::scan_column_truth& t : truth)
      if (t.present && t.reflection && t.feature >= 0 && std::fabs(t.reflection_v_px - t.v_px) > 1.0)
        ++(t.reflection_v_px > t.v_px ? out.truth_after : out.truth_before);
  }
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

// The region whose centroid lies nearest the feature's footprint centre (part frame: map y =
// part y - y_start of the default setup).
const scan_region* match(const scan_outcome& o, const sim::scan_part& part, const sim::scan_feature& f, double pitch_mm) {
  const sim::scan_setup setup = sim::default_scan_setup(part, pitch_mm);
  const sim::detail::feature_geometry g = sim::detail::make_feature_geometry(f);
  const double cx = 0.5 * (g.box[0] + g.box[1]), cy = 0.5 * (g.box[2] + g.box[3]) - setup.y_start_mm;
  const scan_region* best = nullptr;
  double bd = 1e300;
  for (const scan_region& r : o.regions) {
    const double d = std::hypot(r.measure.centroid_x_mm - cx, r.measure.centroid_y_mm - cy);
    if (d < bd) { bd = d; best = &r; }
  }
  return bd < 3.0 ? best : nullptr;
}

TEST_CASE("scan_volume: a straight bead, end to end, within 3 % of its exact volume") {
  const sim::scan_part part = sim::make_straight_bead_part();
  const scan_outcome o = run_scan(part, 0.2, 11);
  // Bookkeeping: every frame extracted and mapped, every profile accepted.
  CHECK(o.stats.frames == o.frames);
  CHECK(o.stats.frames_extracted == o.frames);
  CHECK(o.stats.points_map_failed == 0);
  CHECK(o.depth.profiles_accepted == o.frames);
  CHECK(o.result.segmentation.kept == 1);
  REQUIRE(o.regions.size() == 1);
  // The datum: the substrate's 0.3 degree tilt is found.
  MESSAGE("plane tilt " << o.result.rectified.tilt_rad * 180.0 / 3.14159265358979 << " deg, residual "
                        << o.result.plane.rms_residual_um << " um");
  CHECK(std::fabs(o.result.rectified.tilt_rad * 180.0 / 3.14159265358979 - 0.3) < 0.05);
  const double truth = sim::feature_volume_mm3(part.features[0]);
  const scan_region& r = o.regions[0];
  const double rel = (r.volume_with_rim_mm3 - truth) / truth;
  const double rel_inner = (r.measure.volume_mm3 - truth) / truth;
  MESSAGE("straight bead: true " << truth << " mm3, measured " << r.volume_with_rim_mm3 << " mm3 ("
                                 << 100.0 * rel << " %); above threshold only " << r.measure.volume_mm3 << " ("
                                 << 100.0 * rel_inner << " %); length " << r.measure.length_mm << " mm, width "
                                 << r.measure.width_mm << " mm");
  // Measured +1.8 % (pitch 0.2 mm, 0.1 mm cells, the default scene's ~0.45 mm/px Z resolution,
  // occluded flanks interpolated). The goal is 0.5 %: not met yet (see the README).
  CHECK(std::fabs(rel) < 0.03);
  // The threshold alone loses the flanks: the rim margin is what recovers them.
  CHECK(r.measure.volume_mm3 < r.volume_with_rim_mm3);
  CHECK(r.measure.max_height_mm == doctest::Approx(part.features[0].height_mm).epsilon(0.05));
}

TEST_CASE("scan_volume: five dots, each found and measured within 6 % of its exact volume") {
  const sim::scan_part part = sim::make_dots_part();
  const scan_outcome o = run_scan(part, 0.2, 5);
  CHECK(o.stats.frames_extracted == o.frames);
  REQUIRE(o.regions.size() == static_cast<std::size_t>(part.feature_count));
  for (std::int32_t k = 0; k < part.feature_count; ++k) {
    const sim::scan_feature& f = part.features[k];
    const scan_region* r = match(o, part, f, 0.2);
    REQUIRE(r != nullptr);
    const double truth = sim::feature_volume_mm3(f);
    const double rel = (r->volume_with_rim_mm3 - truth) / truth;
    MESSAGE("dot " << k << ": true " << truth << " mm3, measured " << r->volume_with_rim_mm3 << " mm3 (" << 100.0 * rel
                   << " %)");
    // Measured -4.6 % (the smallest, 0.44 mm3) to +0.5 %; goal 0.5 % not met yet.
    CHECK(std::fabs(rel) < 0.06);
  }
}

TEST_CASE("scan_volume: at the profiler-resolution scene the issue's goals hold: straight bead 0.5 %, annular 1 %") {
  scan_options opt;
  opt.scene = profiler_scene();
  opt.cell_um = 50;
  const sim::scan_part straight = sim::make_straight_bead_part();
  const sim::scan_part ring = sim::make_annular_bead_part();
  const scan_outcome a = run_scan(straight, 0.2, 21, opt);
  const scan_outcome b = run_scan(ring, 0.2, 22, opt);
  REQUIRE(a.regions.size() == 1);
  REQUIRE(b.regions.size() == 1);
  const double ta = sim::feature_volume_mm3(straight.features[0]), tb = sim::feature_volume_mm3(ring.features[0]);
  const double ra = (a.regions[0].volume_with_rim_mm3 - ta) / ta, rb = (b.regions[0].volume_with_rim_mm3 - tb) / tb;
  MESSAGE("profiler scene: straight bead " << 100.0 * ra << " %, annular bead " << 100.0 * rb << " %; local datum "
                                           << a.regions[0].local_datum_um << " um over " << a.regions[0].datum_ring_cells
                                           << " ring cells");
  // Measured +0.25 % and -0.06 % (bench_volume, 20 scans at pitch 0.1 mm: +0.28 %, -0.02 %).
  CHECK(std::fabs(ra) < 0.005);
  CHECK(std::fabs(rb) < 0.01);
  CHECK(a.regions[0].datum_ring_cells > 0);
  // The local datum is the ground next to the bead: within a few um of the levelled plane.
  CHECK(std::fabs(a.regions[0].local_datum_um) < 5.0);
}

TEST_CASE("scan_volume: the transparent bead's reflection: whole region, half window, correct_reflection") {
  // The reflection at 0.35 of the stripe's peak (an unsuitable substrate colour) pulls the
  // whole-region centroid towards the substrate (measured -3.4 %); suppressed to 0.1 (the
  // paper's spectral background optimisation) and with the centre of gravity over the
  // brightest pixel +- 2 px, the goal holds again (measured -0.07 %); at 0.35 with the
  // correction of extract/reflection.hpp it holds too (measured +0.41 %; +0.14 % with the moments alone).
  scan_options opt;
  opt.scene = profiler_scene();
  opt.cell_um = 50;
  const sim::scan_part part = sim::make_straight_bead_part();
  const double truth = sim::feature_volume_mm3(part.features[0]);
  opt.reflection_intensity = 0.35;
  const scan_outcome bad = run_scan(part, 0.3, 31, opt);
  opt.reflection_intensity = 0.1;
  opt.centroid_half_window_px = 2;
  const scan_outcome good = run_scan(part, 0.3, 31, opt);
  REQUIRE(bad.regions.size() == 1);
  REQUIRE(good.regions.size() == 1);
  const double rbad = (bad.regions[0].volume_with_rim_mm3 - truth) / truth;
  const double rgood = (good.regions[0].volume_with_rim_mm3 - truth) / truth;
  opt.reflection_intensity = 0.35;
  opt.centroid_half_window_px = 0;
  opt.correction = reflection_side::after;
  const scan_outcome fixed = run_scan(part, 0.3, 31, opt);
  REQUIRE(fixed.regions.size() == 1);
  const double rfixed = (fixed.regions[0].volume_with_rim_mm3 - truth) / truth;
  MESSAGE("reflection 0.35, whole region: " << 100.0 * rbad << " %; reflection 0.1, half window 2 px: " << 100.0 * rgood
                                            << " %; reflection 0.35 corrected: " << 100.0 * rfixed << " % ("
                                            << fixed.stats.points_reflection_corrected << " points moved)");
  CHECK(rbad < -0.02);
  CHECK(std::fabs(rgood) < 0.005);
  CHECK(std::fabs(rfixed) < 0.005);
  CHECK(fixed.stats.points_reflection_corrected > 0);
  CHECK(fixed.stats.frames_without_ground == 0);
}

// A profiler-resolution scene (0.07 mm/px in Z) whose camera looks at the laser from either
// side at `tilt_deg` from the vertical: from the other side the part's stripe moves the other
// way along the columns, and so does the side of the substrate's reflection.
sim::calib_scene two_sided_scene(double tilt_deg, bool other_side, double focal_scale) {
  sim::calib_scene s = profiler_scene();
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

TEST_CASE("scan_volume: transparent parts: the reflection's side from the calibration, either side, any share") {
  // Drawn sensors (camera on either side of the laser, tilt 25..40 deg, focal length x0.8..1.1)
  // and parts (reflection 0.1..0.7 of the substrate's stripe, the bead's own stripe 0.6..1.0 of
  // it, so the reflection is at times brighter than the stripe): for_transparent_parts() finds
  // the side the simulator put the reflection on, and the straight bead's volume holds to the
  // issue's goals (1 % up to a reflection of 0.3, 3 % beyond).
  sim::rng g(0x7a11);
  const sim::scan_part part = sim::make_straight_bead_part();
  const double truth = sim::feature_volume_mm3(part.features[0]);
  for (int k = 0; k < 4; ++k) {
    scan_options opt;
    const bool other = (k % 2) == 1;
    const double tilt = g.uniform(25.0, 40.0), focal = g.uniform(0.8, 1.1);
    opt.scene = two_sided_scene(tilt, other, focal);
    opt.cell_um = 50;
    opt.transparent = true;
    opt.reflection_intensity = g.uniform(0.1, 0.7);
    opt.surface_gain = g.uniform(0.6, 1.0);
    const scan_outcome o = run_scan(part, 0.3, 40 + static_cast<std::uint64_t>(k), opt);
    const double zres = *calib::z_resolution_mm_per_px(sim::exact_sensor_calibration(opt.scene));
    REQUIRE(o.regions.size() == 1);
    const double rel = (o.regions[0].volume_with_rim_mm3 - truth) / truth;
    MESSAGE("camera " << (other ? "+Y" : "-Y") << " tilt " << tilt << " deg, " << zres << " mm/px in Z, reflection "
                      << opt.reflection_intensity << ", bead gain " << opt.surface_gain << ": side "
                      << std::string(to_string(o.side_used)) << " (truth: " << o.truth_after << " columns after, " << o.truth_before
                      << " before), volume " << 100.0 * rel << " %, " << o.stats.points_reflection_corrected
                      << " points fitted");
    CHECK(o.truth_after + o.truth_before > 100);
    CHECK(o.side_used == (o.truth_after > o.truth_before ? reflection_side::after : reflection_side::before));
    CHECK(std::min(o.truth_after, o.truth_before) * 50 < std::max(o.truth_after, o.truth_before));
    CHECK(std::fabs(rel) < (opt.reflection_intensity <= 0.3 ? 0.01 : 0.03));
    CHECK(o.stats.frames_without_ground == 0);
  }
}

TEST_CASE("scan_volume: dropped frames and dropped column runs are bridged, counted, and cost little volume") {
  const sim::scan_part part = sim::make_straight_bead_part();
  const double truth = sim::feature_volume_mm3(part.features[0]);
  const scan_outcome clean = run_scan(part, 0.2, 41);
  scan_options opt;
  opt.dropout.frame_probability = 0.1;       // one frame in ten lost whole
  opt.dropout.column_run_probability = 0.003;  // runs of 1..12 columns without stripe
  const scan_outcome lossy = run_scan(part, 0.2, 41, opt);
  REQUIRE(clean.regions.size() == 1);
  REQUIRE(lossy.regions.size() == 1);
  const double rc = (clean.regions[0].volume_with_rim_mm3 - truth) / truth;
  const double rl = (lossy.regions[0].volume_with_rim_mm3 - truth) / truth;
  MESSAGE("dropouts: " << 100.0 * rc << " % without, " << 100.0 * rl << " % with; lines without stripe "
                       << clean.stats.points_no_stripe << " -> " << lossy.stats.points_no_stripe << "; rows filled in Y "
                       << lossy.depth.rows_filled_y << ", without data " << lossy.depth.rows_without_data
                       << ", left empty " << lossy.depth.rows_left_empty
                       << "; cells interpolated in X " << clean.depth.cells_interpolated_x << " -> "
                       << lossy.depth.cells_interpolated_x);
  // Every frame still arrives and is extracted; the losses show in the counts.
  CHECK(lossy.stats.frames_extracted == lossy.frames);
  CHECK(lossy.stats.points_no_stripe > clean.stats.points_no_stripe + 640);  // at least one whole frame
  CHECK(lossy.depth.profiles_accepted == lossy.frames);  // a dropped frame still arrives, empty
  CHECK(lossy.depth.rows_without_data > 0);
  CHECK(lossy.depth.rows_filled_y > 0);
  // Gaps of one or two rows (0.2-0.4 mm) and up to 12 columns are bridged: the volume moves little.
  CHECK(std::fabs(rl - rc) < 0.01);
}

TEST_CASE("scan_volume: call order and capacity errors") {
  auto chain = std::make_unique<chain_type>();
  std::uint8_t px[64] = {};
  const image_view<std::uint8_t> img = image_view<std::uint8_t>::create(px, 8, 8, 8, 8).value();
  CHECK(chain->push_frame_trigger(img, 0) == status::out_of_order);
  std::uint8_t mask[16];
  CHECK(chain->finish(nullptr, 0, mask, sizeof mask).error() == status::out_of_order);
  std::int32_t cells[16];
  const result<depth_map> map = depth_map::create(cells, 4, 4, 4, 100, 100);
  REQUIRE(map);
  scan_volume_config cfg;
  cfg.threshold_um = -1;
  CHECK(chain->begin(sim::exact_sensor_calibration(sim::default_calib_scene()), *map, cfg) == status::invalid_argument);
  cfg = scan_volume_config{};
  cfg.extraction.axis = stripe_axis::cols;
  REQUIRE(chain->begin(sim::exact_sensor_calibration(sim::default_calib_scene()), *map, cfg) == status::ok);
  // A frame with more lines than MaxLines (1280 columns) is refused and counted.
  std::vector<std::uint8_t> wide(1300 * 4);
  const image_view<std::uint8_t> w = image_view<std::uint8_t>::create(wide.data(), 1300, 4, 1300, 8).value();
  CHECK(chain->push_frame_trigger(w, 0) == status::too_large);
  CHECK(chain->stats().frames_failed == 1);
  // An empty scan has no plane to fit.
  CHECK_FALSE(chain->finish(nullptr, 0, mask, sizeof mask));
}

}  // namespace ridgeline_test_scan_volume
