// One per-scan analysis: the chain's (scan_volume::finish) and `ridgeline volume`'s
// (io::analyse_depth_map) are measure/scan_analysis.hpp's, so a simulated scan measured by
// the chain and the same scan's depth map written to files, read back and analysed with the
// default options give the same regions, bit for bit.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/volume_report.hpp"
#include "../sim/scan_chain_support.hpp"
#include "tool_test_support.hpp"

namespace ridgeline_test_scan_analysis_io {

using namespace ridgeline;
using ridgeline_test_scan_chain::run_scan;
using ridgeline_test_scan_chain::scan_options;
using ridgeline_test_scan_chain::scan_outcome;

TEST_CASE("one analysis: scan_volume::finish and analyse_depth_map on the map read back from files agree") {
  const sim::scan_part part = sim::make_dots_part();
  scan_options opt;
  opt.keep_raw_map = true;
  const scan_outcome o = run_scan(part, 0.3, 7, opt);
  REQUIRE(o.regions.size() == static_cast<std::size_t>(part.feature_count));
  std::vector<std::int32_t> raw_cells = o.raw_cells;
  const result<depth_map> raw = o.plan.map_over(raw_cells.data());
  REQUIRE(raw);

  const std::string dir = tool_test::fresh_dir("scan_analysis_io").string();
  const io::outcome w = io::write_depth_map_dir(dir, *raw);
  REQUIRE_MESSAGE(w.ok(), w.error);
  io::depth_map_data back;
  const io::outcome rd = io::read_depth_map_dir(dir, back);
  REQUIRE_MESSAGE(rd.ok(), rd.error);
  CHECK(back.heights_um == o.raw_cells);
  io::volume_report report;
  const io::outcome a = io::analyse_depth_map(back.view(), io::volume_options{}, report);
  REQUIRE_MESSAGE(a.ok(), a.error);

  CHECK(report.threshold_um == o.config.threshold_um);
  CHECK(report.plane.plane.nx == o.result.plane.plane.nx);
  CHECK(report.plane.plane.d_um == o.result.plane.plane.d_um);
  CHECK(report.segmentation.kept == o.result.segmentation.kept);
  REQUIRE(report.regions.size() == o.regions.size());
  double total = 0.0;
  for (std::size_t k = 0; k < report.regions.size(); ++k) {
    CHECK(report.regions[k].volume_with_rim_mm3 == o.regions[k].volume_with_rim_mm3);
    CHECK(report.regions[k].measure.volume_mm3 == o.regions[k].measure.volume_mm3);
    CHECK(report.regions[k].measure.cell_count == o.regions[k].measure.cell_count);
    CHECK(report.regions[k].local_datum_um == o.regions[k].local_datum_um);
    total += o.regions[k].volume_with_rim_mm3;
  }
  CHECK(report.total_volume_mm3 == doctest::Approx(total));
}

}  // namespace ridgeline_test_scan_analysis_io
