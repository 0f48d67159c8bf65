// ridgeline: the grey-level density weight of equation 9 as a compile-time integer table.
//
// Equation 9 weighs a pixel of grey level I (8-bit) by w(I) = I / (256 - I). Generalised to B-bit
// data it is w(u) = u / (1 - u) with u = I / 2^B. It grows without bound towards full scale
// (w(255) = 255 against w(200) = 3.6), so the brightest pixel alone decides the centre (pixel
// locking: 0.07 px RMS on a 2 px stripe peaking at 245 of 255). ridgeline keeps equation 9 up to
// a knee at u = 3/4 (w = 3) and continues it above the knee with its own slope there
// (w = 3 + 16 (u - 3/4), up to 7 at full scale): the weight stays smooth in I, so bright
// stripes keep their sub-pixel information, and bounded, so integer sums cannot overflow.
// Clipped (saturated) regions do not use these weights at all: see centroid.hpp.
// Weights are integers scaled so that w = 7 is 4096 (12 bits): with regions of at most 64 px
// the centroid's sums fit 32 bits.
// The table is indexed by the top bits of the pixel: 8 index bits for 8-bit data, 12 for
// 16-bit words carrying 10, 12 or 16-bit data.
#ifndef RIDGELINE_EXTRACT_DENSITY_WEIGHT_HPP
#define RIDGELINE_EXTRACT_DENSITY_WEIGHT_HPP

#include <array>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"

namespace ridgeline {

/// The weight of a full-scale pixel, and the bound of every weight.
constexpr std::uint32_t density_weight_max = 4096;

namespace detail {

template <int IndexBits>
struct density_weight_table {
  static constexpr std::uint32_t size = 1u << IndexBits;
  static constexpr std::uint32_t knee = size * 3u / 4u;

  static constexpr std::array<std::uint16_t, size> make() noexcept {
    std::array<std::uint16_t, size> t{};
    for (std::uint32_t i = 0; i < size; ++i) {
      // round(4096 * w / 7): below the knee w = i / (size - i); above it
      // w = 3 + 16 (i - knee) / size, the tangent of equation 9 at the knee.
      const std::uint64_t num = i < knee ? std::uint64_t{density_weight_max} * i
                                         : std::uint64_t{density_weight_max} * (3u * size + 16u * (i - knee));
      const std::uint64_t den = i < knee ? std::uint64_t{7} * (size - i) : std::uint64_t{7} * size;
      t[i] = static_cast<std::uint16_t>((num + den / 2) / den);
    }
    return t;
  }
  static constexpr std::array<std::uint16_t, size> values = make();
};

}  // namespace detail

/// Number of index bits of the weight table used for a pixel type.
template <typename Pixel>
constexpr int density_weight_index_bits() noexcept {
  return sizeof(Pixel) == 1 ? 8 : 12;
}

/// Maps pixels of `bit_depth` significant bits to the weight table's index.
template <typename Pixel>
struct density_weight {
  static constexpr int index_bits = density_weight_index_bits<Pixel>();

  /// bit_depth: 1..8 for uint8_t, 1..16 for uint16_t (the caller validated it).
  /// linear: weigh by the normalised grey level itself (centroid_weight::linear) instead.
  constexpr explicit density_weight(int bit_depth, bool linear = false) noexcept
      : shift_right_(bit_depth > index_bits ? bit_depth - index_bits : 0),
        shift_left_(bit_depth < index_bits ? index_bits - bit_depth : 0), linear_(linear) {}

  /// The weight table itself, indexed by the pixel's value, when that is what operator() does:
  /// 8-bit data in 8-bit pixels with the density weight (no shift, no value beyond the table).
  /// Null otherwise. Per-pixel loops take it to skip the shifts, clamp and weight choice.
  constexpr const std::uint16_t* direct_table() const noexcept {
    return sizeof(Pixel) == 1 && shift_right_ == 0 && shift_left_ == 0 && !linear_
               ? detail::density_weight_table<index_bits>::values.data()
               : nullptr;
  }

  /// The weight of a pixel, 0..density_weight_max. Values above the bit depth's full scale are
  /// clamped to it.
  constexpr std::uint32_t operator()(std::uint32_t value_dn) const noexcept {
    std::uint32_t i = (value_dn >> shift_right_) << shift_left_;
    if (i >= detail::density_weight_table<index_bits>::size)
      i = detail::density_weight_table<index_bits>::size - 1;
    return linear_ ? (i << 12) >> index_bits : detail::density_weight_table<index_bits>::values[i];
  }

 private:
  int shift_right_;
  int shift_left_;
  bool linear_;
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_DENSITY_WEIGHT_HPP
