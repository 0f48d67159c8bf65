// The laser-grid detection alone, for the size report (issue 14): FLM, RCM and the topology of
// grid_format.hpp over a caller's 8-bit frame, and nothing else (no start-up code, no output).
// Linked with --gc-sections, its text is the code a firmware pays for grid detection, its bss
// the detection's state (the band's integral image, maxima, candidates, points, topology).
// RIDGELINE_FW_GRID_PART selects a part alone: 1 FLM, 2 RCM (on the caller's candidates),
// 3 all (the default).
#include <cstdint>

#include "grid_format.hpp"

#ifndef RIDGELINE_FW_GRID_PART
#define RIDGELINE_FW_GRID_PART 3
#endif

// Not static: the compiler must not assume the state is written only here (RCM alone reads
// candidates it never sees written).
ridgeline_fw::grid_state ridgeline_grid_state;

// The entry point of the image (see CMakeLists.txt). The results go to a volatile so that the
// compiler cannot drop the work; the frame comes from the caller so it cannot be folded.
volatile std::int32_t ridgeline_grid_checksum;

extern "C" void ridgeline_detect_grid(const std::uint8_t* pixels, std::int32_t width_px, std::int32_t height_px,
                                      std::int32_t candidates) {
  ridgeline_fw::grid_state& state = ridgeline_grid_state;
  const ridgeline::image_view<std::uint8_t> img{pixels, width_px, height_px, width_px, 8};
#if RIDGELINE_FW_GRID_PART == 1
  (void)candidates;
  ridgeline_fw::grid_run_flm(img, state);
  ridgeline_grid_checksum = state.flm.candidates;
#elif RIDGELINE_FW_GRID_PART == 2
  state.flm.candidates = candidates;
  ridgeline_fw::grid_run_rcm(img, state);
  ridgeline_grid_checksum = static_cast<std::int32_t>(state.refined) + static_cast<std::int32_t>(state.points[0].u_px);
#else
  (void)candidates;
  ridgeline_fw::grid_detect(img, state);
  ridgeline_grid_checksum = static_cast<std::int32_t>(state.refined) + state.topology.stats().links;
#endif
}
