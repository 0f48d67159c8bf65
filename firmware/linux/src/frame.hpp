// ridgeline-head: one frame as the head's stages pass it from a source (sources.hpp) to the
// scan session (scan_session.hpp): 8-bit pixels, or 16-bit pixels with the value in the low
// bits (10, 12 or 16 significant bits), and which of the source's buffers holds it.
#ifndef RIDGELINE_HEAD_FRAME_HPP
#define RIDGELINE_HEAD_FRAME_HPP

#include <cstdint>

#include "ridgeline/core/image_view.hpp"

namespace ridgeline::head {

/// A non-owning frame of 8 or 16-bit grey pixels. Exactly one of image8 / image16 holds it
/// (`wide` says which); the view's bit_depth() is the frame's significant bits: 8 (or fewer) for
/// image8 (V4L2 GREY, an 8-bit PGM, the simulator at 8 bits), 9..16 for image16 (V4L2
/// Y10/Y12/Y16, a PGM of maxval >= 256, the simulator at 10, 12 or 16 bits). Every level the
/// chain compares with a pixel (K, the saturation level, the protocol's thresholds) is in DN of
/// that depth. The memory belongs to the source; `slot` names the buffer for
/// scan_source::release_frame (sources.hpp says how long the frame stays valid).
struct head_frame {
  image_view<std::uint8_t> image8{};
  image_view<std::uint16_t> image16{};
  bool wide = false;       ///< true: image16 holds the frame; false: image8
  std::uint32_t slot = 0;  ///< the source's buffer (0 .. the source's held-frame limit - 1)

  static head_frame of(image_view<std::uint8_t> v, std::uint32_t slot = 0) noexcept {
    head_frame f;
    f.image8 = v;
    f.slot = slot;
    return f;
  }
  static head_frame of(image_view<std::uint16_t> v, std::uint32_t slot = 0) noexcept {
    head_frame f;
    f.image16 = v;
    f.wide = true;
    f.slot = slot;
    return f;
  }

  int bit_depth() const noexcept { return wide ? image16.bit_depth() : image8.bit_depth(); }
  std::int32_t width_px() const noexcept { return wide ? image16.width_px() : image8.width_px(); }
  std::int32_t height_px() const noexcept { return wide ? image16.height_px() : image8.height_px(); }
  bool empty() const noexcept { return wide ? image16.empty() : image8.empty(); }
};

/// The largest level of `bit_depth` bits, 2^bits - 1 (1..16 bits; 255 for 8).
constexpr std::uint32_t full_scale_dn_of(int bit_depth) noexcept { return (1u << bit_depth) - 1u; }

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_FRAME_HPP
