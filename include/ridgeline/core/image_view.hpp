// ridgeline: non-owning, strided views over 8-bit and 16-bit grey images and single lines.
#ifndef RIDGELINE_CORE_IMAGE_VIEW_HPP
#define RIDGELINE_CORE_IMAGE_VIEW_HPP

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "ridgeline/config.hpp"
#include "ridgeline/core/result.hpp"

namespace ridgeline {

/// The pixel types ridgeline reads: 8-bit GREY, and 10/12/16-bit data in 16-bit words (value in
/// the low bits, as V4L2's Y10/Y12/Y16 deliver it).
template <typename Pixel>
struct is_pixel : std::integral_constant<bool, std::is_same<Pixel, std::uint8_t>::value ||
                                                   std::is_same<Pixel, std::uint16_t>::value> {};

/// The number of significant bits a pixel type can carry at most.
template <typename Pixel>
constexpr int max_bit_depth() noexcept {
  return static_cast<int>(sizeof(Pixel) * 8);
}

/// A non-owning view of one image line (a row, or a column gathered into contiguous memory):
/// `size_px` pixels starting at `data`. This is what a DMA line callback delivers.
template <typename Pixel>
struct line_view {
  static_assert(is_pixel<Pixel>::value,
                "ridgeline reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) grey pixels only.");
  const Pixel* data = nullptr;
  std::int32_t size_px = 0;

  constexpr Pixel operator[](std::int32_t x) const noexcept {
    return RIDGELINE_ASSERT(x >= 0 && x < size_px), data[x];
  }
  constexpr bool empty() const noexcept { return size_px <= 0; }
};

/// A non-owning, strided view of a grey image. `stride_px` is the distance between the starts of
/// two rows in pixels (>= width_px); V4L2's bytesperline divided by sizeof(Pixel).
/// `bit_depth` says how many low bits of each pixel are significant (8 for uint8_t;
/// 10, 12 or 16 for uint16_t).
template <typename Pixel>
class image_view {
  static_assert(is_pixel<Pixel>::value,
                "ridgeline reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) grey pixels only.");

 public:
  constexpr image_view() noexcept = default;

  /// Checked construction. Returns invalid_argument for a null pointer with a non-empty size,
  /// negative sizes, a stride smaller than the width, or a bit depth that the pixel type cannot
  /// hold (uint8_t: 1..8, uint16_t: 1..16).
  static constexpr result<image_view> create(const Pixel* data, std::int32_t width_px,
                                             std::int32_t height_px, std::int32_t stride_px,
                                             int bit_depth = max_bit_depth<Pixel>()) noexcept {
    if (width_px < 0 || height_px < 0 || stride_px < width_px) return status::invalid_argument;
    if (data == nullptr && width_px > 0 && height_px > 0) return status::invalid_argument;
    if (bit_depth < 1 || bit_depth > max_bit_depth<Pixel>()) return status::invalid_argument;
    return image_view(data, width_px, height_px, stride_px, bit_depth);
  }

  /// Checked construction from a byte stride (V4L2 bytesperline). The byte stride must be a
  /// whole number of pixels, otherwise invalid_argument.
  static constexpr result<image_view> from_bytes_per_line(const Pixel* data, std::int32_t width_px,
                                                          std::int32_t height_px,
                                                          std::int32_t bytes_per_line,
                                                          int bit_depth = max_bit_depth<Pixel>()) noexcept {
    if (bytes_per_line < 0 || bytes_per_line % static_cast<std::int32_t>(sizeof(Pixel)) != 0)
      return status::invalid_argument;
    return create(data, width_px, height_px,
                  bytes_per_line / static_cast<std::int32_t>(sizeof(Pixel)), bit_depth);
  }

  /// Unchecked construction for a dense image whose arguments the caller has validated.
  constexpr image_view(const Pixel* data, std::int32_t width_px, std::int32_t height_px,
                       std::int32_t stride_px, int bit_depth = max_bit_depth<Pixel>()) noexcept
      : data_(data), width_px_(width_px), height_px_(height_px), stride_px_(stride_px),
        bit_depth_(bit_depth) {}

  constexpr const Pixel* data() const noexcept { return data_; }
  constexpr std::int32_t width_px() const noexcept { return width_px_; }
  constexpr std::int32_t height_px() const noexcept { return height_px_; }
  constexpr std::int32_t stride_px() const noexcept { return stride_px_; }
  constexpr int bit_depth() const noexcept { return bit_depth_; }
  constexpr bool empty() const noexcept { return width_px_ == 0 || height_px_ == 0; }

  constexpr const Pixel* row_ptr(std::int32_t y) const noexcept {
    return RIDGELINE_ASSERT(y >= 0 && y < height_px_),
           data_ + static_cast<std::ptrdiff_t>(y) * stride_px_;
  }
  constexpr line_view<Pixel> row(std::int32_t y) const noexcept {
    return line_view<Pixel>{row_ptr(y), width_px_};
  }
  constexpr Pixel at(std::int32_t x, std::int32_t y) const noexcept {
    return RIDGELINE_ASSERT(x >= 0 && x < width_px_), row_ptr(y)[x];
  }

 private:
  const Pixel* data_ = nullptr;
  std::int32_t width_px_ = 0;
  std::int32_t height_px_ = 0;
  std::int32_t stride_px_ = 0;
  int bit_depth_ = max_bit_depth<Pixel>();
};

/// A mutable view for code that renders into caller-owned memory (the simulator, tools).
template <typename Pixel>
struct mutable_image_view {
  static_assert(is_pixel<Pixel>::value,
                "ridgeline reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) grey pixels only.");
  Pixel* data = nullptr;
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::int32_t stride_px = 0;
  int bit_depth = max_bit_depth<Pixel>();

  constexpr Pixel* row_ptr(std::int32_t y) const noexcept {
    return RIDGELINE_ASSERT(y >= 0 && y < height_px), data + static_cast<std::ptrdiff_t>(y) * stride_px;
  }
  constexpr image_view<Pixel> view() const noexcept {
    return image_view<Pixel>(data, width_px, height_px, stride_px, bit_depth);
  }
};

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_IMAGE_VIEW_HPP
