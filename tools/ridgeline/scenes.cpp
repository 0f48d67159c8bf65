// ridgeline command-line tool: simulated frames (see scenes.hpp).
#include "scenes.hpp"

namespace ridgeline::cli {

bool parse_scenario(const std::string& name, sim::scenario_id& out) noexcept {
  for (sim::scenario_id id : sim::all_scenarios)
    if (name == sim::to_string(id)) {
      out = id;
      return true;
    }
  return false;
}

std::string scenario_names() {
  std::string s;
  for (sim::scenario_id id : sim::all_scenarios) {
    if (!s.empty()) s += ", ";
    s += sim::to_string(id);
  }
  return s;
}

status sim_frame::render(const sim::stripe_scenario& s, std::uint64_t seed) {
  if (sim::validate(s) != status::ok) return status::invalid_argument;
  width_px = s.width_px;
  height_px = s.height_px;
  bit_depth = s.bit_depth;
  const std::size_t n = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
  truth.resize(static_cast<std::size_t>(height_px));
  if (wide()) {
    pixels16.resize(n);
    return sim::render_stripe_frame<std::uint16_t>(
        s, seed, mutable_image_view<std::uint16_t>{pixels16.data(), width_px, height_px, width_px, bit_depth},
        truth.data(), truth.size());
  }
  pixels8.resize(n);
  return sim::render_stripe_frame<std::uint8_t>(
      s, seed, mutable_image_view<std::uint8_t>{pixels8.data(), width_px, height_px, width_px, bit_depth},
      truth.data(), truth.size());
}

}  // namespace ridgeline::cli
