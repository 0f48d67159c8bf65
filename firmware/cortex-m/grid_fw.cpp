// ridgeline grid firmware: the laser-grid detection of one frame (issue 14: FLM, RCM and the
// topology, grid_format.hpp) on a Cortex-M, over a frame rendered by the simulator on the build
// host and embedded in flash (grid_frame.hpp). Its results go out through the semihosting
// console in the text form of grid_format.hpp, so that qemu can run it and firmware_grid can
// compare them with the host's (run_and_compare_grid.cmake). It also reports the stack it used
// (an "info" line, which the comparison leaves out): the stack below the caller's frame is
// painted first and its untouched part measured afterwards. No heap, no exceptions, no RTTI,
// no C library stdio.
#include <cstddef>
#include <cstdint>

#include "grid_format.hpp"
#include "grid_frame.hpp"
#include "semihosting.hpp"
#include "stack_paint.hpp"

namespace {

ridgeline_fw::grid_state state;

struct semihosting_tx {
  void write(const char* data, std::size_t size) noexcept {
    char line[ridgeline_fw::line_formatter::capacity_chars + 2];
    std::size_t n = 0;
    for (std::size_t i = 0; i < size && n + 1 < sizeof line; ++i) line[n++] = data[i];
    line[n] = '\0';
    ridgeline_fw::semihosting::write0(line);
  }
};

__attribute__((noinline)) void detect() noexcept {
  using namespace ridgeline_fw;
  const ridgeline::image_view<std::uint8_t> img{grid_frame::pixels, grid_frame::width_px, grid_frame::height_px,
                                                grid_frame::width_px, 8};
  grid_detect(img, state);
}

}  // namespace

// Called by startup.cpp.
int firmware_main() {
  using namespace ridgeline_fw;
  const std::uint32_t* const top = paint_stack();
  detect();
  const std::uint32_t used = stack_used(top);
  semihosting_tx tx;
  write_grid(tx, grid_frame::width_px, grid_frame::height_px, state);
  line_formatter f;
  f.text("info stack_bytes ").number(used).text(" of ").number(stack_room(top)).text("\n");
  tx.write(f.data(), f.size());
  return state.flm_status == ridgeline::status::ok && state.rcm_status == ridgeline::status::ok ? 0 : 1;
}
