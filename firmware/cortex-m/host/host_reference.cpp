// The firmware's profile, computed on the build host from the same embedded frame with the same
// extractor settings and the same text form (profile_format.hpp). firmware_profile_test
// compares its output with the firmware's under qemu, byte for byte.
#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "profile_format.hpp"
#include "sim_frame.hpp"

namespace {

struct stdout_tx {
  void write(const char* data, std::size_t size) noexcept { std::fwrite(data, 1, size, stdout); }
};

}  // namespace

int main() {
  using namespace ridgeline_fw;
  static extractor_type extractor;
  stdout_tx tx;
  if (extractor.configure(firmware_config()) != ridgeline::status::ok) return 1;
  if (extractor.begin(sim_frame::width_px, 8) != ridgeline::status::ok) return 1;
  write_header(tx, sim_frame::width_px, sim_frame::height_px);
  auto sink = [&tx](std::int32_t row, const ridgeline::stripe_point& p) noexcept { write_point(tx, row, p); };
  for (std::int32_t y = 0; y < sim_frame::height_px; ++y) {
    const ridgeline::line_view<std::uint8_t> line{sim_frame::pixels + y * sim_frame::width_px,
                                                  sim_frame::width_px};
    if (extractor.push_line(line, sink) != ridgeline::status::ok) return 1;
  }
  if (extractor.finish(sink) != ridgeline::status::ok) return 1;
  write_footer(tx, extractor.stats());
  return std::fflush(stdout) == 0 ? 0 : 1;
}
