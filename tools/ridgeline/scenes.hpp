// ridgeline command-line tool: simulated frames that own their memory, and scenario names.
#ifndef RIDGELINE_TOOLS_SCENES_HPP
#define RIDGELINE_TOOLS_SCENES_HPP

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/scenarios.hpp"
#include "ridgeline/sim/stripe_frame.hpp"

namespace ridgeline::cli {

/// Parses a scenario name (sim::to_string of a scenario_id).
bool parse_scenario(const std::string& name, sim::scenario_id& out) noexcept;
/// Every scenario name, separated by ", ".
std::string scenario_names();

/// A rendered frame: 8-bit pixels for bit depths up to 8, 16-bit above, and one truth row per
/// image row. Buffers are reused from frame to frame.
struct sim_frame {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  int bit_depth = 8;
  std::vector<std::uint8_t> pixels8;
  std::vector<std::uint16_t> pixels16;
  std::vector<sim::truth_row> truth;

  bool wide() const noexcept { return bit_depth > 8; }
  image_view<std::uint8_t> view8() const noexcept {
    return image_view<std::uint8_t>(pixels8.data(), width_px, height_px, width_px, bit_depth);
  }
  image_view<std::uint16_t> view16() const noexcept {
    return image_view<std::uint16_t>(pixels16.data(), width_px, height_px, width_px, bit_depth);
  }
  /// Renders scenario s with seed into this frame. invalid_argument when validate(s) fails.
  status render(const sim::stripe_scenario& s, std::uint64_t seed);
};

}  // namespace ridgeline::cli

#endif  // RIDGELINE_TOOLS_SCENES_HPP
