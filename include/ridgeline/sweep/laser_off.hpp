// ridgeline: laser separation by laser-off subtraction (alternating exposures). Not in the seed
// (section 3.3 separates with keyframes from a continuous sweep); many sensors instead pulse the
// laser on every other exposure. Each laser-on frame's background is the nearest laser-off
// frame before and after it, averaged per sample ((a + b + 1) >> 1) when both exist, the one
// that exists otherwise; the laser-only image is max(on - background, 0) combined with the
// laser's colour weights (laser_value), by default divided by the background
// (albedo_normalisation, distortion_area.hpp). The scene must not move between the exposures.
//
// Streaming: push(frame, laser_on) in capture order; a laser-on frame is emitted when the next
// laser-off frame arrives (latency one frame), or when another laser-on frame or flush() comes
// first (then with the previous laser-off frame only). A laser-on frame with no laser-off frame
// at all is emitted with background = frame, a zero laser image and rows_without_clean = height
// (counted): nothing is invented. Laser-off frames are not emitted. Caller storage: three
// frames (laser_off_buffers). No heap.
#ifndef RIDGELINE_SWEEP_LASER_OFF_HPP
#define RIDGELINE_SWEEP_LASER_OFF_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sweep/distortion_area.hpp"
#include "ridgeline/sweep/separation.hpp"

namespace ridgeline {
namespace sweep {

/// Caller storage of laser_off_separator: three interleaved RGB frames and the outputs.
template <typename Pixel>
struct laser_off_buffers {
  Pixel* frames = nullptr;  ///< 3 frames, 3 * width * height each
  std::size_t frames_count = 0;
  Pixel* background = nullptr;  ///< 3 * width * height
  std::size_t background_count = 0;
  Pixel* laser = nullptr;  ///< width * height
  std::size_t laser_count = 0;
};

/// Counters since configure().
struct laser_off_counters {
  std::uint32_t frames_in = 0;
  std::uint32_t laser_on_in = 0;
  std::uint32_t frames_out = 0;
  std::uint32_t with_both_off = 0;  ///< emitted with an off frame on each side
  std::uint32_t with_one_off = 0;   ///< emitted with one off frame
  std::uint32_t without_off = 0;    ///< emitted with none (zero laser)
};

template <typename Pixel>
class laser_off_separator {
  static_assert(is_pixel<Pixel>::value, "laser_off_separator reads 8-bit or 16-bit samples.");

 public:
  /// invalid_argument for bad weights (sum 0, outside 0..256), sizes, bit depth, short buffers or
  /// a bad normalisation.
  status configure(const laser_weights& w, std::int32_t width_px, std::int32_t height_px, int bit_depth,
                   const laser_off_buffers<Pixel>& buf, const albedo_normalisation& norm = {}) noexcept {
    if (validate(norm) != status::ok) return status::invalid_argument;
    std::int32_t s = 0;
    for (int c = 0; c < 3; ++c) {
      if (w.q8[c] < 0 || w.q8[c] > 256) return status::invalid_argument;
      s += w.q8[c];
    }
    if (s == 0 || width_px < 1 || height_px < 1 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>())
      return status::invalid_argument;
    const std::size_t n = 3 * static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
    if (buf.frames == nullptr || buf.frames_count < 3 * n || buf.background == nullptr ||
        buf.background_count < n || buf.laser == nullptr || buf.laser_count < n / 3)
      return status::invalid_argument;
    w_ = w;
    norm_ = make_normaliser(norm, bit_depth);
    width_ = width_px;
    height_ = height_px;
    bits_ = bit_depth;
    n_ = n;
    buf_ = buf;
    prev_off_ = -1;
    pending_ = -1;
    pushed_ = 0;
    open_ = true;
    counters_ = laser_off_counters{};
    return status::ok;
  }

  /// Takes the next exposure. out_of_order before configure() or after flush();
  /// invalid_argument for a size or bit depth other than configure()'s.
  template <typename Sink>
  status push(rgb_view<Pixel> frame, bool laser_on, Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    if (frame.width_px() != width_ || frame.height_px() != height_ || frame.bit_depth() != bits_ ||
        frame.data() == nullptr)
      return status::invalid_argument;
    const int slot = free_slot();
    Pixel* d = buf_.frames + static_cast<std::size_t>(slot) * n_;
    for (std::int32_t y = 0; y < height_; ++y) {
      const Pixel* s = frame.row_ptr(y);
      Pixel* o = d + static_cast<std::size_t>(y) * 3 * static_cast<std::size_t>(width_);
      if (frame.order() == rgb_order::rgb) {
        std::memcpy(o, s, sizeof(Pixel) * 3 * static_cast<std::size_t>(width_));
      } else {
        for (std::int32_t x = 0; x < width_; ++x) {
          o[3 * x] = s[3 * x + 2];
          o[3 * x + 1] = s[3 * x + 1];
          o[3 * x + 2] = s[3 * x];
        }
      }
    }
    const std::int32_t index = pushed_++;
    ++counters_.frames_in;
    if (laser_on) {
      ++counters_.laser_on_in;
      if (pending_ >= 0) emit(-1, sink);
      pending_ = slot;
      pending_index_ = index;
    } else {
      if (pending_ >= 0) emit(slot, sink);
      prev_off_ = slot;
    }
    return status::ok;
  }

  /// Ends the sequence: emits a pending laser-on frame. out_of_order before configure() or twice.
  template <typename Sink>
  status flush(Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    open_ = false;
    if (pending_ >= 0) emit(-1, sink);
    return status::ok;
  }

  const laser_off_counters& counters() const noexcept { return counters_; }

 private:
  int free_slot() const noexcept {
    for (int s = 0; s < 3; ++s)
      if (s != prev_off_ && s != pending_) return s;
    return 0;
  }

  // Emits the pending laser-on frame with the previous off frame and `next_off` (-1 = none).
  template <typename Sink>
  void emit(int next_off, Sink& sink) noexcept {
    const Pixel* on = buf_.frames + static_cast<std::size_t>(pending_) * n_;
    const Pixel* a = prev_off_ >= 0 ? buf_.frames + static_cast<std::size_t>(prev_off_) * n_ : nullptr;
    const Pixel* b = next_off >= 0 ? buf_.frames + static_cast<std::size_t>(next_off) * n_ : nullptr;
    const std::int32_t max_dn = (1 << bits_) - 1;
    separated_frame<Pixel> out;
    out.frame = pending_index_;
    if (a == nullptr && b == nullptr) {
      std::memcpy(buf_.background, on, sizeof(Pixel) * n_);
      std::memset(buf_.laser, 0, sizeof(Pixel) * (n_ / 3));
      out.rows_without_clean = height_;
      ++counters_.without_off;
    } else {
      if (a != nullptr && b != nullptr) {
        Pixel* const bo = buf_.background;
        const std::size_t n = n_;
        for (std::size_t i = 0; i < n; ++i) bo[i] = static_cast<Pixel>((static_cast<std::uint32_t>(a[i]) + b[i] + 1u) >> 1);
        ++counters_.with_both_off;
      } else {
        std::memcpy(buf_.background, a != nullptr ? a : b, sizeof(Pixel) * n_);
        ++counters_.with_one_off;
      }
      // Locals: the stores go through a Pixel pointer (for 8 bit, a char type that may alias
      // the members), so nothing here is reloaded from the object in the loop.
      const std::size_t px = n_ / 3;
      Pixel* const lo = buf_.laser;
      const Pixel* const bg = buf_.background;
      const laser_weights w = w_;
      const normaliser& nm = norm_;
      if (nm.enabled) {
        for (std::size_t i = 0; i < px; ++i)
          lo[i] = normalised_laser(laser_value(on + 3 * i, bg + 3 * i, w, max_dn), bg + 3 * i, nm);
      } else {
        for (std::size_t i = 0; i < px; ++i) lo[i] = laser_value(on + 3 * i, bg + 3 * i, w, max_dn);
      }
    }
    out.background = rgb_view<Pixel>(buf_.background, width_, height_, 3 * width_, bits_, rgb_order::rgb);
    out.laser = image_view<Pixel>(buf_.laser, width_, height_, width_, bits_);
    out.rows = nullptr;
    pending_ = -1;
    ++counters_.frames_out;
    sink(static_cast<const separated_frame<Pixel>&>(out));
  }

  laser_weights w_{};
  normaliser norm_{};
  laser_off_buffers<Pixel> buf_{};
  std::int32_t width_ = 0, height_ = 0;
  int bits_ = 8;
  std::size_t n_ = 0;
  int prev_off_ = -1, pending_ = -1;
  std::int32_t pending_index_ = 0, pushed_ = 0;
  bool open_ = false;
  laser_off_counters counters_{};
};

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_LASER_OFF_HPP
