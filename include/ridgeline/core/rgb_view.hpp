// ridgeline: non-owning views over colour images, 8 or 16 bits per sample: interleaved
// (RGBRGB..., or BGR as V4L2's BGR24 delivers it) and planar (three grey planes, as a camera's
// ISP or a demosaicing step writes them). The third seed
// (underwater-laser-triangulation-photometric-stereo.txt) reads one RGB camera: each channel sees
// one of three coloured lights, and the laser shows in some or all of them.
//
// Both views give the same accessors (width_px, height_px, bit_depth, at(x, y, channel)), so a
// stage written as a template over the view runs on either; the fast paths use row_ptr (interleaved)
// or plane(c).row_ptr (planar).
#ifndef RIDGELINE_CORE_RGB_VIEW_HPP
#define RIDGELINE_CORE_RGB_VIEW_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/result.hpp"

namespace ridgeline {

/// A colour channel. The value is the channel's index in every per-channel array of the library
/// (lights, thresholds, crosstalk rows and columns).
enum class rgb_channel : std::uint8_t { r = 0, g = 1, b = 2 };

inline constexpr int rgb_channel_count = 3;

constexpr const char* to_string(rgb_channel c) noexcept {
  switch (c) {
    case rgb_channel::r: return "r";
    case rgb_channel::g: return "g";
    case rgb_channel::b: return "b";
  }
  return "?";
}

/// The order of the three samples of an interleaved pixel in memory.
enum class rgb_order : std::uint8_t {
  rgb = 0,  ///< R, G, B (PPM, V4L2 RGB24 / RGB48)
  bgr = 1,  ///< B, G, R (V4L2 BGR24, OpenCV)
};

/// One pixel's three samples, in channel order (r, g, b) whatever the memory order.
template <typename Pixel>
struct rgb_pixel {
  Pixel r = 0;
  Pixel g = 0;
  Pixel b = 0;
  constexpr Pixel operator[](rgb_channel c) const noexcept {
    return c == rgb_channel::r ? r : (c == rgb_channel::g ? g : b);
  }
};

/// Interleaved colour image: pixel (x, y) is the three samples at
/// data + y * stride_samples + 3 * x. `stride_samples` is the distance between the starts of two
/// rows in samples (elements of Pixel, >= 3 * width_px): V4L2's bytesperline / sizeof(Pixel),
/// which need not be a multiple of 3. `bit_depth` as in image_view (8 for uint8_t; 10, 12 or 16
/// for uint16_t, value in the low bits).
template <typename Pixel>
class rgb_view {
  static_assert(is_pixel<Pixel>::value,
                "ridgeline reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) samples only.");

 public:
  constexpr rgb_view() noexcept = default;

  /// Checked construction: invalid_argument for a null pointer with a non-empty size, negative
  /// sizes, a stride below 3 * width_px, or a bit depth the sample type cannot hold.
  static constexpr result<rgb_view> create(const Pixel* data, std::int32_t width_px,
                                           std::int32_t height_px, std::int32_t stride_samples,
                                           int bit_depth = max_bit_depth<Pixel>(),
                                           rgb_order order = rgb_order::rgb) noexcept {
    if (width_px < 0 || height_px < 0) return status::invalid_argument;
    if (width_px > (INT32_MAX / 3) || stride_samples < 3 * width_px) return status::invalid_argument;
    if (data == nullptr && width_px > 0 && height_px > 0) return status::invalid_argument;
    if (bit_depth < 1 || bit_depth > max_bit_depth<Pixel>()) return status::invalid_argument;
    return rgb_view(data, width_px, height_px, stride_samples, bit_depth, order);
  }

  /// Checked construction from a byte stride (V4L2 bytesperline): a whole number of samples,
  /// otherwise invalid_argument.
  static constexpr result<rgb_view> from_bytes_per_line(const Pixel* data, std::int32_t width_px,
                                                        std::int32_t height_px,
                                                        std::int32_t bytes_per_line,
                                                        int bit_depth = max_bit_depth<Pixel>(),
                                                        rgb_order order = rgb_order::rgb) noexcept {
    if (bytes_per_line < 0 || bytes_per_line % static_cast<std::int32_t>(sizeof(Pixel)) != 0)
      return status::invalid_argument;
    return create(data, width_px, height_px,
                  bytes_per_line / static_cast<std::int32_t>(sizeof(Pixel)), bit_depth, order);
  }

  /// Unchecked construction for arguments the caller has validated.
  constexpr rgb_view(const Pixel* data, std::int32_t width_px, std::int32_t height_px,
                     std::int32_t stride_samples, int bit_depth = max_bit_depth<Pixel>(),
                     rgb_order order = rgb_order::rgb) noexcept
      : data_(data), width_px_(width_px), height_px_(height_px), stride_samples_(stride_samples),
        bit_depth_(bit_depth), order_(order) {}

  constexpr const Pixel* data() const noexcept { return data_; }
  constexpr std::int32_t width_px() const noexcept { return width_px_; }
  constexpr std::int32_t height_px() const noexcept { return height_px_; }
  constexpr std::int32_t stride_samples() const noexcept { return stride_samples_; }
  constexpr int bit_depth() const noexcept { return bit_depth_; }
  constexpr rgb_order order() const noexcept { return order_; }
  constexpr bool empty() const noexcept { return width_px_ == 0 || height_px_ == 0; }

  /// The offset of channel c inside a pixel's three samples (0, 1 or 2).
  constexpr int sample_offset(rgb_channel c) const noexcept {
    return order_ == rgb_order::rgb ? static_cast<int>(c) : 2 - static_cast<int>(c);
  }
  /// The first sample of row y.
  constexpr const Pixel* row_ptr(std::int32_t y) const noexcept {
    return RIDGELINE_ASSERT(y >= 0 && y < height_px_),
           data_ + static_cast<std::ptrdiff_t>(y) * stride_samples_;
  }
  constexpr Pixel at(std::int32_t x, std::int32_t y, rgb_channel c) const noexcept {
    return RIDGELINE_ASSERT(x >= 0 && x < width_px_), row_ptr(y)[3 * x + sample_offset(c)];
  }
  constexpr rgb_pixel<Pixel> pixel(std::int32_t x, std::int32_t y) const noexcept {
    return rgb_pixel<Pixel>{at(x, y, rgb_channel::r), at(x, y, rgb_channel::g),
                            at(x, y, rgb_channel::b)};
  }

 private:
  const Pixel* data_ = nullptr;
  std::int32_t width_px_ = 0;
  std::int32_t height_px_ = 0;
  std::int32_t stride_samples_ = 0;
  int bit_depth_ = max_bit_depth<Pixel>();
  rgb_order order_ = rgb_order::rgb;
};

/// Planar colour image: three grey planes of the same size and bit depth, each with its own
/// pointer and a common stride in pixels.
template <typename Pixel>
class planar_rgb_view {
  static_assert(is_pixel<Pixel>::value,
                "ridgeline reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) samples only.");

 public:
  constexpr planar_rgb_view() noexcept = default;

  /// Checked construction: invalid_argument for a null plane with a non-empty size, negative
  /// sizes, a stride below the width, or a bad bit depth.
  static constexpr result<planar_rgb_view> create(const Pixel* r, const Pixel* g, const Pixel* b,
                                                  std::int32_t width_px, std::int32_t height_px,
                                                  std::int32_t stride_px,
                                                  int bit_depth = max_bit_depth<Pixel>()) noexcept {
    if (width_px < 0 || height_px < 0 || stride_px < width_px) return status::invalid_argument;
    if ((r == nullptr || g == nullptr || b == nullptr) && width_px > 0 && height_px > 0)
      return status::invalid_argument;
    if (bit_depth < 1 || bit_depth > max_bit_depth<Pixel>()) return status::invalid_argument;
    return planar_rgb_view(r, g, b, width_px, height_px, stride_px, bit_depth);
  }

  /// Unchecked construction for arguments the caller has validated.
  constexpr planar_rgb_view(const Pixel* r, const Pixel* g, const Pixel* b, std::int32_t width_px,
                            std::int32_t height_px, std::int32_t stride_px,
                            int bit_depth = max_bit_depth<Pixel>()) noexcept
      : planes_{r, g, b}, width_px_(width_px), height_px_(height_px), stride_px_(stride_px),
        bit_depth_(bit_depth) {}

  constexpr std::int32_t width_px() const noexcept { return width_px_; }
  constexpr std::int32_t height_px() const noexcept { return height_px_; }
  constexpr std::int32_t stride_px() const noexcept { return stride_px_; }
  constexpr int bit_depth() const noexcept { return bit_depth_; }
  constexpr bool empty() const noexcept { return width_px_ == 0 || height_px_ == 0; }

  /// One channel as a grey image (what the extractor reads).
  constexpr image_view<Pixel> plane(rgb_channel c) const noexcept {
    return image_view<Pixel>(planes_[static_cast<int>(c)], width_px_, height_px_, stride_px_,
                             bit_depth_);
  }
  constexpr Pixel at(std::int32_t x, std::int32_t y, rgb_channel c) const noexcept {
    return plane(c).at(x, y);
  }
  constexpr rgb_pixel<Pixel> pixel(std::int32_t x, std::int32_t y) const noexcept {
    return rgb_pixel<Pixel>{at(x, y, rgb_channel::r), at(x, y, rgb_channel::g),
                            at(x, y, rgb_channel::b)};
  }

 private:
  const Pixel* planes_[3] = {nullptr, nullptr, nullptr};
  std::int32_t width_px_ = 0;
  std::int32_t height_px_ = 0;
  std::int32_t stride_px_ = 0;
  int bit_depth_ = max_bit_depth<Pixel>();
};

/// A mutable interleaved view (R, G, B order) for code that renders into caller-owned memory.
template <typename Pixel>
struct mutable_rgb_view {
  static_assert(is_pixel<Pixel>::value,
                "ridgeline reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) samples only.");
  Pixel* data = nullptr;
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::int32_t stride_samples = 0;  ///< >= 3 * width_px
  int bit_depth = max_bit_depth<Pixel>();

  constexpr Pixel* row_ptr(std::int32_t y) const noexcept {
    return RIDGELINE_ASSERT(y >= 0 && y < height_px),
           data + static_cast<std::ptrdiff_t>(y) * stride_samples;
  }
  constexpr Pixel& at(std::int32_t x, std::int32_t y, rgb_channel c) const noexcept {
    return RIDGELINE_ASSERT(x >= 0 && x < width_px), row_ptr(y)[3 * x + static_cast<int>(c)];
  }
  constexpr rgb_view<Pixel> view() const noexcept {
    return rgb_view<Pixel>(data, width_px, height_px, stride_samples, bit_depth, rgb_order::rgb);
  }
};

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_RGB_VIEW_HPP
