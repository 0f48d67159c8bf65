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

#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/sim/scan_match.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

// A namespace per file: the calibration and scan tests build as unity translation units.
#include "scan_chain_support.hpp"

namespace ridgeline_test_scan_volume {

using namespace ridgeline;
using namespace ridgeline_test_scan_chain;

// The region matched to the feature (sim/scan_match.hpp), or null.
const scan_region* match(const scan_outcome& o, const sim::scan_part& part, std::int32_t feature, double pitch_mm) {
  const sim::scan_setup setup = sim::default_scan_setup(part, pitch_mm);
  std::vector<sim::region_match> m(o.regions.size());
  sim::match_regions_to_features(o.regions.data(), o.regions.size(), part, setup, m.data());
  std::vector<std::int32_t> of(static_cast<std::size_t>(part.feature_count));
  sim::regions_of_features(m.data(), m.size(), part.feature_count, of.data());
  const std::int32_t k = of[static_cast<std::size_t>(feature)];
  return k < 0 ? nullptr : &o.regions[static_cast<std::size_t>(k)];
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
    const scan_region* r = match(o, part, k, 0.2);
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

TEST_CASE("scan_volume: region records of 0 samples give the moments correction's volumes of the full ones") {
  // RecordSamples = 0 keeps the moments only, which is all reflection_method::moments reads: the
  // same points are moved by the same amounts, so every figure of the scan is the same.
  using moments_chain = scan_volume<std::uint8_t, 960, 1280, static_cast<std::size_t>(chain_width_cells), 16384, 4096, 0>;
  // A record per line (the column stream records the chosen regions from the frame itself).
  static_assert(sizeof(moments_chain) + 1280 * (sizeof(chain_type::record_type) - sizeof(moments_chain::record_type)) ==
                    sizeof(chain_type),
                "the records are the only difference between the two chains");
  scan_options opt;
  opt.reflection_intensity = 0.35;
  opt.correction = reflection_side::after;
  opt.reflection_moments = true;
  const sim::scan_part part = sim::make_dots_part();
  const scan_outcome full = run_scan(part, 0.3, 33, opt);
  const scan_outcome small = run_scan<moments_chain>(part, 0.3, 33, opt);
  CHECK(full.config.reflection.method == reflection_method::moments);
  CHECK(full.stats.points_reflection_corrected > 0);
  CHECK(small.stats.points_reflection_corrected == full.stats.points_reflection_corrected);
  CHECK(small.stats.points_mapped == full.stats.points_mapped);
  CHECK(small.stats.frames_without_ground == full.stats.frames_without_ground);
  CHECK(small.result.region_count == full.result.region_count);
  REQUIRE(full.regions.size() >= 1);
  REQUIRE(small.regions.size() == full.regions.size());
  for (std::size_t k = 0; k < full.regions.size(); ++k) {
    CHECK(small.regions[k].measure.area_mm2 == full.regions[k].measure.area_mm2);
    CHECK(small.regions[k].measure.volume_mm3 == full.regions[k].measure.volume_mm3);
    CHECK(small.regions[k].volume_with_rim_mm3 == full.regions[k].volume_with_rim_mm3);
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

TEST_CASE("scan_volume: the ray table's depth map is the exact path's within 1 um, cell by cell") {
  // The annular part (flanks all round: points near cell boundaries on every slope), coarse
  // pitch to stay light; the same frames through both mappings.
  const sim::scan_part part = sim::make_part(sim::scan_part_kind::annular);
  scan_options opt;
  opt.keep_raw_map = true;
  const scan_outcome exact = run_scan(part, 0.4, 7, opt);
  opt.ray_table = true;
  const scan_outcome table = run_scan(part, 0.4, 7, opt);
  CHECK(exact.config.mapping == scan_mapping::exact);
  CHECK(table.config.mapping == scan_mapping::ray_table);
  CHECK(table.stats.points_mapped == exact.stats.points_mapped);
  CHECK(table.stats.points_map_failed == exact.stats.points_map_failed);
  CHECK(table.stats.points_no_stripe == exact.stats.points_no_stripe);
  CHECK(std::fabs(table.stats.max_y_spread_um - exact.stats.max_y_spread_um) <= 2.0);
  // Without the Y spread (the head's y_spread = false): the same map, cell for cell, and no spread.
  opt.y_spread = false;
  const scan_outcome no_y = run_scan(part, 0.4, 7, opt);
  CHECK(no_y.stats.max_y_spread_um == 0.0);
  CHECK(no_y.stats.points_mapped == table.stats.points_mapped);
  CHECK(no_y.raw_cells == table.raw_cells);
  CHECK(no_y.result.region_count == table.result.region_count);
  REQUIRE(table.raw_cells.size() == exact.raw_cells.size());
  std::size_t valid = 0, same = 0, one = 0, other_validity = 0;
  std::int64_t worst = 0;
  for (std::size_t i = 0; i < exact.raw_cells.size(); ++i) {
    const std::int32_t a = exact.raw_cells[i], b = table.raw_cells[i];
    if ((a == depth_invalid_um) != (b == depth_invalid_um)) { ++other_validity; continue; }
    if (a == depth_invalid_um) continue;
    ++valid;
    const std::int64_t d = std::llabs(static_cast<std::int64_t>(a) - b);
    worst = std::max(worst, d);
    same += d == 0;
    one += d == 1;
  }
  MESSAGE("ray table vs exact, annular part: " << valid << " cells, " << same << " identical, " << one
                                                << " 1 um off, worst " << worst << " um; validity differs in "
                                                << other_validity << "; volume " << exact.regions[0].volume_with_rim_mm3
                                                << " vs " << table.regions[0].volume_with_rim_mm3 << " mm3");
  // Measured (seed 7): 99.94 % of 37000 cells identical, the rest 1 um off, the same cells valid,
  // volumes 2e-5 apart.
  CHECK(valid > 10000);
  CHECK(other_validity == 0);
  CHECK(worst <= 2);
  CHECK(static_cast<double>(same) >= 0.99 * static_cast<double>(valid));
  REQUIRE(exact.regions.size() == table.regions.size());
  for (std::size_t k = 0; k < exact.regions.size(); ++k)
    CHECK(std::fabs(table.regions[k].volume_with_rim_mm3 - exact.regions[k].volume_with_rim_mm3) <=
          1e-3 * std::fabs(exact.regions[k].volume_with_rim_mm3));
}

TEST_CASE("scan_volume: the ray table mapping refuses tables and frames that are not the calibration's") {
  auto chain = std::make_unique<chain_type>();
  std::int32_t cells[16];
  const result<depth_map> map = depth_map::create(cells, 4, 4, 4, 100, 100);
  REQUIRE(map);
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sim::default_calib_scene(64, 48));
  scan_volume_config cfg;
  cfg.extraction.axis = stripe_axis::cols;
  cfg.mapping = scan_mapping::ray_table;
  CHECK(chain->begin(cal, *map, cfg) == status::invalid_argument);  // no table
  std::vector<std::int32_t> rays(calib::ray_table::values_for(stripe_axis::rows, 64, 48, 0));
  REQUIRE(calib::build_ray_table(cal, stripe_axis::rows, 0, rays.data(), rays.size(), cfg.table) == status::ok);
  CHECK(chain->begin(cal, *map, cfg) == status::invalid_argument);  // the other axis
  rays.assign(calib::ray_table::values_for(stripe_axis::cols, 64, 48, 0), 0);
  calib::sensor_calibration other = cal;
  other.world_to_camera.t_mm.z() += 5.0;
  REQUIRE(calib::build_ray_table(other, stripe_axis::cols, 0, rays.data(), rays.size(), cfg.table) == status::ok);
  CHECK(chain->begin(cal, *map, cfg) == status::invalid_argument);  // another calibration
  const calib::sensor_calibration bigger = sim::exact_sensor_calibration(sim::default_calib_scene(80, 60));
  CHECK(chain->begin(bigger, *map, cfg) == status::invalid_argument);  // another image size
  REQUIRE(calib::build_ray_table(cal, stripe_axis::cols, 0, rays.data(), rays.size(), cfg.table) == status::ok);
  REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
  // A frame of another size than the table's is refused and counted.
  std::vector<std::uint8_t> px(64 * 40);
  CHECK(chain->extract_profile(image_view<std::uint8_t>::create(px.data(), 64, 40, 64, 8).value()) ==
        status::invalid_argument);
  CHECK(chain->stats().frames_failed == 1);
  px.assign(64 * 48, 0);
  CHECK(chain->extract_profile(image_view<std::uint8_t>::create(px.data(), 64, 48, 64, 8).value()) == status::ok);
  CHECK(chain->stats().frames_extracted == 1);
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

// A w x h frame of noise below `noise` DN with 400 blobs of random size and level (from
// `min_level` up, some saturated) drawn by `next(n)` (uniform in 0 .. n - 1).
template <typename Next>
void draw_blobs(std::uint8_t* px, std::int32_t w, std::int32_t h, std::int32_t noise, std::int32_t min_level, Next& next) {
  for (std::int32_t i = 0; i < w * h; ++i) px[i] = static_cast<std::uint8_t>(next(static_cast<std::uint32_t>(noise)));
  for (int b = 0; b < 400; ++b) {
    const std::int32_t cx = next(static_cast<std::uint32_t>(w)), cy = next(static_cast<std::uint32_t>(h));
    const std::int32_t r = 1 + next(6), level = min_level + next(static_cast<std::uint32_t>(256 - min_level));
    for (std::int32_t y = std::max(0, cy - r); y <= std::min(h - 1, cy + r); ++y)
      for (std::int32_t x = std::max(0, cx - 2); x <= std::min(w - 1, cx + 2); ++x)
        px[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
            static_cast<std::uint8_t>(std::max<std::int32_t>(level - 30 * std::abs(y - cy) / r, 0));
  }
}

// The chain extracts axis-cols frames without the reflection correction through the column
// stream (scan_volume.hpp extract_by_rows): its profile must be frame_extractor's points mapped,
// exactly, for every configuration; one the stream's ring cannot hold falls back to
// frame_extractor. Frames: the head's scan frames of two parts, and random blobs on noise.
TEST_CASE("scan_volume: axis-cols profiles through the column stream equal frame_extractor's, mapped") {
  const sim::calib_scene scene = sim::default_calib_scene();
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(scene);
  std::vector<std::int32_t> cells(64 * 64);
  const result<depth_map> map = depth_map::create(cells.data(), 64, 64, 64, 1000, 1000);
  REQUIRE(map);
  const std::int32_t w = scene.width_px, h = scene.height_px;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::vector<stripe_point> pts(static_cast<std::size_t>(w));
  std::vector<profile_point_um> want(static_cast<std::size_t>(w));
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(w));
  auto ws = std::make_unique<sim::scan_workspace>();
  auto stream = std::make_unique<column_stream_extractor<std::uint8_t, 640, 8>>();
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
  auto next = [&rng](std::uint32_t n) {
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return static_cast<std::int32_t>(rng % n);
  };
  std::size_t compared = 0, mapped = 0, streamed = 0, estimates = 0;
  for (int trial = 0; trial < 24; ++trial) {
    scan_volume_config cfg;
    cfg.extraction.axis = stripe_axis::cols;
    if (trial % 3 != 0) cfg.extraction.k_mode = threshold_mode::automatic;
    if (trial >= 8) {  // random settings; some the stream's 32-row ring cannot hold
      cfg.extraction.mean_filter_width_px = 1 + 2 * next(5);
      cfg.extraction.gradient_threshold_dn = 2 + next(20);
      cfg.extraction.max_region_width_px = trial % 5 == 0 ? 40 : 4 + next(24);
      cfg.extraction.centre = static_cast<centre_estimator>(next(3));
      cfg.extraction.policy = static_cast<spot_policy>(next(4));
    }
    // Fresh extractors: centre_estimator::two's width carries over from frame to frame in
    // each; three frames per trial (with the blobs, the noise and so the automatic K change).
    auto chain = std::make_unique<chain_type>();
    auto frames = std::make_unique<frame_extractor<std::uint8_t, 960, 8>>();
    REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
    REQUIRE(frames->configure(chain->config().extraction) == status::ok);
    // The stream's 32-row ring holds a region, the filter's reach and with centre two its
    // margin (column_stream.hpp, configure).
    const extractor_config& e = cfg.extraction;
    const std::int32_t two_m = e.centre == centre_estimator::two ? std::min(e.two.margin_px, e.mean_filter_width_px / 2 + 1) : 0;
    CHECK(chain->by_column_stream() == (e.max_region_width_px + e.mean_filter_width_px / 2 + 3 <= 32 &&
                                        e.max_region_width_px + e.mean_filter_width_px / 2 + 2 + two_m <= 32));
    streamed += chain->by_column_stream();
    const sim::scan_part part = trial % 2 == 0 ? sim::make_straight_bead_part() : sim::make_annular_bead_part();
    sim::scan_setup setup = sim::default_scan_setup(part, 0.2, scene);
    setup.seed = static_cast<std::uint64_t>(trial) + 1;
    const std::int32_t first = next(static_cast<std::uint32_t>(setup.frame_count - 3));
    const std::int32_t noise_dn = 4 + next(40);
    for (std::int32_t f = 0; f < 3; ++f) {
      const mutable_image_view<std::uint8_t> v{px.data(), w, h, w, 8};
      if (trial < 12) {  // the head's frames: a bead or a ring on the platform, noise per trial
        REQUIRE(sim::render_scan_frame(setup, part, first + f, v, truth.data(), truth.size(), *ws) == status::ok);
      } else {  // blobs of random size and level on noise, some saturated, the noise per frame
        draw_blobs(px.data(), w, h, f == 0 ? noise_dn : 4 + next(40), 40, next);
      }
      const image_view<std::uint8_t> img{px.data(), w, h, w, 8};
      REQUIRE(chain->extract_profile(img) == status::ok);
      REQUIRE(frames->extract(img, pts.data(), pts.size()) == status::ok);
      std::size_t count = 0;
      calib::profile_mapping_stats ms;
      REQUIRE(calib::map_profile_um(cal, pts.data(), pts.size(), stripe_axis::cols, want.data(), want.size(), count, ms) ==
              status::ok);
      INFO("trial " << trial << " frame " << f);
      REQUIRE(chain->last_profile_count() == count);
      bool same = true;
      for (std::size_t i = 0; i < count; ++i)
        same = same && chain->last_profile()[i].x_um == want[i].x_um && chain->last_profile()[i].z_um == want[i].z_um;
      CHECK(same);
      ++compared;
      mapped += count;
      // The stream's own automatic measurement as the rows arrive (the K of its next frame) is
      // measure_threshold's of the frame.
      if (e.k_mode == threshold_mode::automatic && stream->configure(e) == status::ok) {
        REQUIRE(stream->begin(w, 8) == status::ok);
        for (std::int32_t y = 0; y < h; ++y) REQUIRE(stream->push_row(img.row(y)) == status::ok);
        REQUIRE(stream->finish([](std::int32_t, const stripe_point&) {}) == status::ok);
        noise_meter meter;
        const threshold_estimate a = stream->measured_threshold(), b = measure_threshold(img, e, meter);
        CHECK(a.samples == b.samples);
        CHECK(a.noise_q8 == b.noise_q8);
        CHECK(a.contrast_q8 == b.contrast_q8);
        CHECK(a.gradient_threshold_dn == b.gradient_threshold_dn);
        ++estimates;
      }
    }
  }
  CHECK(compared == 72);
  CHECK(streamed >= 16);
  CHECK(mapped > 36 * 500);  // the scan frames' profiles are nearly whole
  CHECK(estimates >= 20);
}

// With the reflection correction the chain extracts axis-cols frames through its recording
// column stream: the profile must be frame_extractor's points with its region records,
// corrected (correct_reflection) and mapped, exactly; a configuration whose widened regions
// the stream's ring cannot hold falls back to frame_extractor. Frames: transparent beads with
// the substrate's reflection at a random intensity, and random blobs on noise.
TEST_CASE("scan_volume: with the reflection correction, axis-cols profiles through the recording stream equal "
          "frame_extractor's records, corrected and mapped") {
  const sim::calib_scene scene = sim::default_calib_scene();
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(scene);
  std::vector<std::int32_t> cells(64 * 64);
  const result<depth_map> map = depth_map::create(cells.data(), 64, 64, 64, 1000, 1000);
  REQUIRE(map);
  const std::int32_t w = scene.width_px, h = scene.height_px;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::vector<stripe_point> pts(static_cast<std::size_t>(w));
  std::vector<chain_type::record_type> recs(static_cast<std::size_t>(w));
  std::vector<profile_point_um> want(static_cast<std::size_t>(w));
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(w));
  auto ws = std::make_unique<sim::scan_workspace>();
  std::uint64_t rng = 0x2545F4914F6CDD1Dull;
  auto next = [&rng](std::uint32_t n) {
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return static_cast<std::int32_t>(rng % n);
  };
  std::size_t compared = 0, streamed = 0, fell_back = 0, corrected = 0;
  for (int trial = 0; trial < 24; ++trial) {
    scan_volume_config cfg;
    cfg.extraction.axis = stripe_axis::cols;
    if (trial % 2 == 0) {
      cfg = for_transparent_parts(cfg);  // leading edge, the side from the calibration, the fit
    } else {
      cfg.reflection.side = next(2) == 0 ? reflection_side::after : reflection_side::before;
      cfg.reflection.method = next(2) == 0 ? reflection_method::moments : reflection_method::fit;
    }
    if (trial % 3 != 0) cfg.extraction.k_mode = threshold_mode::automatic;
    if (trial >= 6) {  // random settings; some the stream's 32-row ring cannot hold with the margin
      cfg.extraction.mean_filter_width_px = 1 + 2 * next(5);
      cfg.extraction.gradient_threshold_dn = 2 + next(20);
      cfg.extraction.max_region_width_px = trial % 7 == 0 ? 28 : 4 + next(20);
      cfg.extraction.centre = static_cast<centre_estimator>(next(3));
      cfg.reflection.moment_margin_px = next(5);
    }
    auto chain = std::make_unique<chain_type>();
    auto frames = std::make_unique<frame_extractor<std::uint8_t, 960, 8>>();
    // The same chain without the recording stream (StreamRecords false): frame_extractor.
    using unstreamed_chain = scan_volume<std::uint8_t, 960, 1280, static_cast<std::size_t>(chain_width_cells), 16384, 4096,
                                         region_record_full_samples, false>;
    auto plain = std::make_unique<unstreamed_chain>();
    REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
    REQUIRE(plain->begin(cal, *map, cfg) == status::ok);
    CHECK_FALSE(plain->by_column_stream());
    const scan_volume_config& used = chain->config();
    REQUIRE(frames->configure(used.extraction) == status::ok);
    REQUIRE(used.reflection.side != reflection_side::none);
    streamed += chain->by_column_stream() ? 1 : 0;
    fell_back += chain->by_column_stream() ? 0 : 1;
    const sim::scan_part part = trial % 4 < 2 ? sim::make_straight_bead_part() : sim::make_annular_bead_part();
    sim::scan_setup setup = sim::default_scan_setup(part, 0.2, scene);
    setup.seed = static_cast<std::uint64_t>(trial) + 101;
    setup.reflection.enabled = true;
    setup.reflection.relative_intensity = 0.1 + 0.1 * next(7);
    const std::int32_t first = next(static_cast<std::uint32_t>(setup.frame_count - 3));
    std::uint64_t want_corrected = 0;
    for (std::int32_t f = 0; f < 3; ++f) {
      const mutable_image_view<std::uint8_t> v{px.data(), w, h, w, 8};
      if (trial < 18) {
        REQUIRE(sim::render_scan_frame(setup, part, first + f, v, truth.data(), truth.size(), *ws) == status::ok);
      } else {
        draw_blobs(px.data(), w, h, 4 + next(40), 40, next);
      }
      const image_view<std::uint8_t> img{px.data(), w, h, w, 8};
      REQUIRE(chain->extract_profile(img) == status::ok);
      REQUIRE(plain->extract_profile(img) == status::ok);
      REQUIRE(frames->extract(img, pts.data(), pts.size(), recs.data(), recs.size(), used.reflection.moment_margin_px) ==
              status::ok);
      reflection_stats rs;
      REQUIRE(correct_reflection(pts.data(), recs.data(), pts.size(), used.reflection, &rs) == status::ok);
      want_corrected += rs.corrected_points;
      std::size_t count = 0;
      calib::profile_mapping_stats ms;
      REQUIRE(calib::map_profile_um(cal, pts.data(), pts.size(), stripe_axis::cols, want.data(), want.size(), count, ms) ==
              status::ok);
      INFO("trial " << trial << " frame " << f << " by stream " << chain->by_column_stream());
      REQUIRE(chain->last_profile_count() == count);
      REQUIRE(plain->last_profile_count() == count);
      bool same = true;
      for (std::size_t i = 0; i < count; ++i)
        same = same && chain->last_profile()[i].x_um == want[i].x_um && chain->last_profile()[i].z_um == want[i].z_um &&
               plain->last_profile()[i].x_um == want[i].x_um && plain->last_profile()[i].z_um == want[i].z_um;
      CHECK(same);
      ++compared;
    }
    CHECK(chain->stats().points_reflection_corrected == want_corrected);
    CHECK(plain->stats().points_reflection_corrected == want_corrected);
    corrected += want_corrected;
  }
  CHECK(compared == 72);
  CHECK(streamed >= 16);
  CHECK(fell_back >= 1);
  MESSAGE("recording stream: " << streamed << " of 24 scans, " << corrected << " points corrected");
  CHECK(corrected > 200);  // the correction did change points
}

// threshold_timing::previous_frame (the head's): each axis-cols profile is frame_extractor's
// with K fixed at measure_threshold's of the frame before, and a scan's first frame is measured
// by itself; the K changes from frame to frame here (the noise does). this_frame on the same
// frames is frame_extractor's with the automatic K, which differs where the K does.
TEST_CASE("scan_volume: previous_frame takes each frame's K from the frame before, the scan's first from itself") {
  const sim::calib_scene scene = sim::default_calib_scene();
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(scene);
  std::vector<std::int32_t> cells(64 * 64);
  const result<depth_map> map = depth_map::create(cells.data(), 64, 64, 64, 1000, 1000);
  REQUIRE(map);
  const std::int32_t w = scene.width_px, h = scene.height_px;
  constexpr int frames_per_scan = 5;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * frames_per_scan);
  std::vector<stripe_point> pts(static_cast<std::size_t>(w));
  std::vector<profile_point_um> want(static_cast<std::size_t>(w));
  std::uint64_t rng = 0xD1B54A32D192ED03ull;
  auto next = [&rng](std::uint32_t n) {
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return static_cast<std::int32_t>(rng % n);
  };
  auto frame = [&](int f) {
    return image_view<std::uint8_t>{px.data() + static_cast<std::size_t>(f) * static_cast<std::size_t>(w) * static_cast<std::size_t>(h),
                                    w, h, w, 8};
  };
  // Profiles of `chain` on the scan's frames against frame_extractor's with the given K per
  // frame, mapped by the exact path; how many differ.
  auto compare = [&](chain_type& chain, const std::int32_t (&k_dn)[frames_per_scan], const extractor_config& e) {
    int differing = 0;
    for (int f = 0; f < frames_per_scan; ++f) {
      REQUIRE(chain.extract_profile(frame(f)) == status::ok);
      extractor_config fixed = e;
      fixed.k_mode = threshold_mode::fixed;
      fixed.gradient_threshold_dn = k_dn[f];
      auto ref = std::make_unique<frame_extractor<std::uint8_t, 960, 8>>();
      REQUIRE(ref->configure(fixed) == status::ok);
      REQUIRE(ref->extract(frame(f), pts.data(), pts.size()) == status::ok);
      std::size_t count = 0;
      calib::profile_mapping_stats ms;
      REQUIRE(calib::map_profile_um(cal, pts.data(), pts.size(), stripe_axis::cols, want.data(), want.size(), count, ms) ==
              status::ok);
      bool same = chain.last_profile_count() == count;
      for (std::size_t i = 0; same && i < count; ++i)
        same = chain.last_profile()[i].x_um == want[i].x_um && chain.last_profile()[i].z_um == want[i].z_um;
      differing += same ? 0 : 1;
    }
    return differing;
  };
  int k_changes = 0, this_frame_differs = 0, trials = 0;
  for (int trial = 0; trial < 10; ++trial) {
    // Blobs of random size and level on noise whose level changes per frame.
    for (int f = 0; f < frames_per_scan; ++f) {
      draw_blobs(px.data() + static_cast<std::size_t>(f) * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), w, h,
                 2 + next(60), 60, next);
    }
    scan_volume_config cfg;
    cfg.extraction.axis = stripe_axis::cols;
    cfg.extraction.k_mode = threshold_mode::automatic;
    if (trial >= 3) {
      cfg.extraction.mean_filter_width_px = 1 + 2 * next(4);
      cfg.extraction.max_region_width_px = 4 + next(20);
    }
    // K of each frame measured alone (measure_threshold), the configured one where too few
    // steps were sampled.
    std::int32_t own[frames_per_scan], before[frames_per_scan];
    for (int f = 0; f < frames_per_scan; ++f) {
      noise_meter meter;
      const threshold_estimate m = measure_threshold(frame(f), cfg.extraction, meter);
      own[f] = m.valid() ? m.gradient_threshold_dn : cfg.extraction.gradient_threshold_dn;
    }
    for (int f = 0; f < frames_per_scan; ++f) before[f] = own[f > 0 ? f - 1 : 0];
    for (int f = 1; f < frames_per_scan; ++f) k_changes += own[f] != own[f - 1] ? 1 : 0;
    INFO("trial " << trial);
    auto chain = std::make_unique<chain_type>();
    cfg.k_timing = threshold_timing::previous_frame;
    REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
    REQUIRE(chain->by_column_stream());
    CHECK(compare(*chain, before, chain->config().extraction) == 0);
    // A second scan starts over: its first frame is measured by itself again.
    REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
    CHECK(compare(*chain, before, chain->config().extraction) == 0);
    cfg.k_timing = threshold_timing::this_frame;
    REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
    CHECK(compare(*chain, own, chain->config().extraction) == 0);
    REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
    this_frame_differs += compare(*chain, before, chain->config().extraction);
    ++trials;
  }
  CHECK(trials == 10);
  CHECK(k_changes >= 20);          // the K did change from frame to frame
  CHECK(this_frame_differs >= 10);  // and then the two timings' profiles differ
}

}  // namespace ridgeline_test_scan_volume
