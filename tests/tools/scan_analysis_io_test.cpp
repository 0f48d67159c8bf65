// One per-scan analysis: the chain's (scan_volume::finish) and `ridgeline volume`'s
// (host::analyse_depth_map) are measure/scan_analysis.hpp's, so a simulated scan measured by
// the chain and the same scan's depth map written to files, read back and analysed with the
// default options give the same regions, bit for bit.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/host/depth_io.hpp"
#include "ridgeline/host/volume_report.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"
#include "tool_test_support.hpp"

namespace ridgeline_test_scan_analysis_io {

using namespace ridgeline;

using chain_type = scan_volume<std::uint8_t, 480, 640, 2048, 65536, 8192>;

TEST_CASE("one analysis: scan_volume::finish and analyse_depth_map on the map read back from files agree") {
  const sim::scan_part part = sim::make_dots_part();
  sim::scan_setup setup = sim::default_scan_setup(part, 0.3);
  setup.reflection.enabled = false;
  setup.seed = 7;
  const sim::calib_scene& sc = setup.scene;
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sc);
  scan_settings settings;
  settings.extraction.axis = stripe_axis::cols;
  settings.pitch_um = 300;
  const scan_volume_config cfg = make_scan_volume_config(settings);
  const result<scan_map_plan> plan = plan_scan_map(cal, settings.cell_um, setup.frame_count, settings.pitch_um, 2048);
  REQUIRE(plan);
  // The chain's map, and a second one built from the profiles the chain mapped (what the head
  // sends), before any plane: the raw map a receiver or a file holds.
  std::vector<std::int32_t> cells(plan->cell_count()), raw_cells(plan->cell_count(), depth_invalid_um);
  const result<depth_map> map = plan->map_over(cells.data());
  const result<depth_map> raw = plan->map_over(raw_cells.data());
  REQUIRE(map);
  REQUIRE(raw);
  auto chain = std::make_unique<chain_type>();
  auto builder = std::make_unique<depth_map_builder<2048>>();
  REQUIRE(chain->begin(cal, *map, cfg) == status::ok);
  REQUIRE(builder->begin(*raw, cfg.depth) == status::ok);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px));
  const mutable_image_view<std::uint8_t> view{px.data(), sc.width_px, sc.height_px, sc.width_px, 8};
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(sc.width_px));
  auto ws = std::make_unique<sim::scan_workspace>();
  for (std::int32_t n = 0; n < setup.frame_count; ++n) {
    REQUIRE(sim::render_scan_frame(setup, part, n, view, truth.data(), truth.size(), *ws) == status::ok);
    REQUIRE(chain->push_frame_trigger(view.view(), n) == status::ok);
    REQUIRE(builder->push_profile_trigger(n, chain->last_profile(), chain->last_profile_count()));
  }
  REQUIRE(builder->finish() == status::ok);
  std::vector<scan_region> regions(64);
  std::vector<std::uint8_t> mask(cells.size());
  const result<scan_volume_result> r = chain->finish(regions.data(), regions.size(), mask.data(), mask.size());
  REQUIRE(r);
  REQUIRE(r->regions_written == static_cast<std::size_t>(part.feature_count));

  const std::string dir = tool_test::fresh_dir("scan_analysis_io").string();
  const host::outcome w = host::write_depth_map_dir(dir, *raw);
  REQUIRE_MESSAGE(w.ok(), w.error);
  host::depth_map_data back;
  const host::outcome rd = host::read_depth_map_dir(dir, back);
  REQUIRE_MESSAGE(rd.ok(), rd.error);
  CHECK(back.heights_um == raw_cells);
  host::volume_report report;
  const host::outcome a = host::analyse_depth_map(back.view(), host::volume_options{}, report);
  REQUIRE_MESSAGE(a.ok(), a.error);

  CHECK(report.threshold_um == cfg.threshold_um);
  CHECK(report.plane.plane.nx == r->plane.plane.nx);
  CHECK(report.plane.plane.d_um == r->plane.plane.d_um);
  CHECK(report.segmentation.kept == r->segmentation.kept);
  REQUIRE(report.regions.size() == r->regions_written);
  double total = 0.0;
  for (std::size_t k = 0; k < report.regions.size(); ++k) {
    CHECK(report.regions[k].volume_with_rim_mm3 == regions[k].volume_with_rim_mm3);
    CHECK(report.regions[k].measure.volume_mm3 == regions[k].measure.volume_mm3);
    CHECK(report.regions[k].measure.cell_count == regions[k].measure.cell_count);
    CHECK(report.regions[k].local_datum_um == regions[k].local_datum_um);
    total += regions[k].volume_with_rim_mm3;
  }
  CHECK(report.total_volume_mm3 == doctest::Approx(total));
  // The chain rewrote its own map as heights above its datum; the raw map is untouched.
  CHECK(cells != raw_cells);
}

}  // namespace ridgeline_test_scan_analysis_io
