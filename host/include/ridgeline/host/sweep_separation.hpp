// ridgeline host library: the first half of the sweep chain over a whole recorded sweep held in
// memory (issue 15 items 2 and 3): the keyframe separation (sweep/separation.hpp, seed section
// 3.3) and the extraction of one laser centre per image row on each separated frame, plus the
// average of the restored backgrounds (the image the normals are solved from: averaging the
// frames' backgrounds lowers the noise by sqrt(frames)).
#ifndef RIDGELINE_HOST_SWEEP_SEPARATION_HPP
#define RIDGELINE_HOST_SWEEP_SEPARATION_HPP

#include <cstdint>
#include <vector>

#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/host/sweep_fusion.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/sweep/separation.hpp"

namespace ridgeline::host {

/// The ring size of the separator the host runs (frames; the latency is half of it).
inline constexpr int sweep_ring_frames = 8;

template <typename Pixel>
struct sweep_separation_result {
  std::int32_t width_px = 0, height_px = 0;
  std::vector<laser_centre> centres;    ///< frame numbers as given, one per row with a centre
  std::vector<Pixel> background;        ///< the average restored background, interleaved RGB
  sweep::separation_counters counters{};
  double separate_extract_ms = 0.0;     ///< separation + extraction of every frame
  double per_frame_ms = 0.0;
};

/// Separates and extracts `frames` (same size and bit depth, in sweep order; frame_numbers[k]
/// is frame k's number n) with the keyframe settings and the extractor's (axis rows: the laser
/// line runs down the image). Fails (invalid_argument, with a sentence naming the frame) for
/// frames of different sizes or bit depths, fewer than 3 frames, a width above 4096 px or bad
/// settings.
io::outcome separate_sweep(const std::vector<rgb_view<std::uint8_t>>& frames, const std::vector<std::int32_t>& frame_numbers,
                           const sweep::keyframe_config& keyframes, const extractor_config& extraction,
                           sweep_separation_result<std::uint8_t>& out);
io::outcome separate_sweep(const std::vector<rgb_view<std::uint16_t>>& frames, const std::vector<std::int32_t>& frame_numbers,
                           const sweep::keyframe_config& keyframes, const extractor_config& extraction,
                           sweep_separation_result<std::uint16_t>& out);

}  // namespace ridgeline::host

#endif  // RIDGELINE_HOST_SWEEP_SEPARATION_HPP
