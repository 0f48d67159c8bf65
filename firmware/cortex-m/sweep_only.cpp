// The laser sweep's per-pixel stages alone (issue 15), for the size report and the soft-float
// check: the keyframe separation of one RGB frame (sweep/separation.hpp) and the normals of one
// RGB image with the 3 x 3 mean (photometric/normals.hpp), over the caller's frames and storage,
// and nothing else (no start-up code, no output). Linked with --gc-sections, its text is the
// code a firmware pays for them. On the Cortex-M0+ (no FPU) the image must reference no
// soft-float helper (check_no_soft_float.cmake): the per-pixel paths are integer, and the
// per-image set-up (normal_setup::create, double) runs elsewhere (host or once at start) and
// arrives here as the set-up's integers.
#include <cstdint>

#include "ridgeline/photometric/normals.hpp"
#include "ridgeline/sweep/separation.hpp"

namespace {

constexpr std::int32_t max_width_px = 160;
using separator = ridgeline::sweep::keyframe_separator<std::uint8_t, 4, max_width_px, 2>;

}  // namespace

// Not static: the compiler must not assume the state is written only here.
separator ridgeline_sweep_separator;
ridgeline::photometric::normal_smoothing_storage<max_width_px> ridgeline_sweep_smoothing;

// The results go to a volatile so that the compiler cannot drop the work; frames, buffers and
// the set-up come from the caller so nothing can be folded.
volatile std::int32_t ridgeline_sweep_checksum;

extern "C" std::int32_t ridgeline_sweep_pixels(const std::uint8_t* frame_rgb, std::int32_t width_px,
                                               std::int32_t height_px,
                                               const ridgeline::sweep::keyframe_config* config,
                                               const ridgeline::sweep::separation_buffers<std::uint8_t>* buffers,
                                               const ridgeline::photometric::normal_setup* setup,
                                               const ridgeline::photometric::normal_map* normals) {
  const ridgeline::rgb_view<std::uint8_t> frame{frame_rgb, width_px, height_px, 3 * width_px, 8};
  ridgeline::status s = ridgeline_sweep_separator.configure(*config, width_px, height_px, 8, *buffers);
  if (s != ridgeline::status::ok) return static_cast<std::int32_t>(s);
  s = ridgeline_sweep_separator.push(frame, [](const ridgeline::sweep::separated_frame<std::uint8_t>& f) {
    ridgeline_sweep_checksum = ridgeline_sweep_checksum + static_cast<std::int32_t>(f.laser.at(0, 0));
  });
  if (s != ridgeline::status::ok) return static_cast<std::int32_t>(s);
  s = ridgeline::photometric::solve_normals(*setup, frame, *normals, ridgeline_sweep_smoothing.view());
  ridgeline_sweep_checksum = ridgeline_sweep_checksum + normals->mask[0];
  return static_cast<std::int32_t>(s);
}
