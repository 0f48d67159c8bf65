// The grid images' results, computed on the build host from the same embedded frame with the
// same code, settings and text form (grid_format.hpp). firmware_grid (run_and_compare_grid.cmake)
// compares the Cortex-M firmware's output under qemu with this.
#include <cstddef>
#include <cstdio>

#include "grid_format.hpp"
#include "grid_frame.hpp"

namespace {

struct stdout_tx {
  void write(const char* data, std::size_t size) noexcept { std::fwrite(data, 1, size, stdout); }
};

ridgeline_fw::grid_state state;

}  // namespace

int main() {
  using namespace ridgeline_fw;
  const ridgeline::image_view<std::uint8_t> img{grid_frame::pixels, grid_frame::width_px, grid_frame::height_px,
                                                grid_frame::width_px, 8};
  grid_detect(img, state);
  stdout_tx tx;
  write_grid(tx, grid_frame::width_px, grid_frame::height_px, state);
  return std::fflush(stdout) == 0 ? 0 : 1;
}
