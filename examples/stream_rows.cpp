// The smallest useful ridgeline program: feed a sensor's rows to the streaming extractor as a
// camera DMA callback would, and print the stripe centre of every row as it comes out.
//
// Build: g++ -std=c++17 -O2 -I include examples/stream_rows.cpp -o stream_rows
#include <cstdint>
#include <cstdio>

#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/scenarios.hpp"

namespace {
constexpr int width_px = 640;
constexpr int height_px = 480;
std::uint8_t frame[width_px * height_px];  // stands in for the camera's line buffers
ridgeline::sim::truth_row truth[height_px];
ridgeline::stripe_extractor<std::uint8_t> extractor;  // ~4 KB of state, no heap
}  // namespace

int main() {
  // A simulated frame with a known stripe: replace with rows from your camera.
  const auto scenario = ridgeline::sim::make_scenario(ridgeline::sim::scenario_id::noisy, width_px, height_px);
  ridgeline::mutable_image_view<std::uint8_t> view{frame, width_px, height_px, width_px, 8};
  if (ridgeline::sim::render_stripe_frame(scenario, 1, view, truth, height_px) != ridgeline::status::ok) return 1;

  ridgeline::extractor_config cfg;  // the paper's defaults: K = 12, alpha/beta/gamma = 0.1/0.8/0.1
  if (extractor.configure(cfg) != ridgeline::status::ok) return 1;
  if (extractor.begin(width_px, 8) != ridgeline::status::ok) return 1;

  // Called once per row, in order, exactly latency_lines() rows after the row arrived.
  auto on_point = [](std::int32_t row, const ridgeline::stripe_point& p) {
    if (!p.valid()) {
      std::printf("%d,\n", row);
      return;
    }
    // p.x is in 1/256 px; print it exactly, and the truth beside it.
    std::printf("%d,%.4f,%.4f%s\n", row, p.x.q8 / 256.0, truth[row].x_px,
                p.source == ridgeline::point_source::interpolated ? ",interpolated" : "");
  };
  std::printf("row,x_px,true_x_px  (latency %d rows)\n", extractor.latency_lines());
  for (int y = 0; y < height_px; ++y) {
    const ridgeline::line_view<std::uint8_t> row{frame + y * width_px, width_px};  // the DMA'd row
    if (extractor.push_line(row, on_point) != ridgeline::status::ok) return 1;
  }
  if (extractor.finish(on_point) != ridgeline::status::ok) return 1;

  const ridgeline::extraction_stats& s = extractor.stats();
  std::fprintf(stderr, "rows %u, measured %u, interpolated %u, empty %u, candidate overflows %u\n", s.lines,
               s.measured_points, s.screening.interpolated_points, s.empty_lines, s.lines_with_overflow);
  return 0;
}
