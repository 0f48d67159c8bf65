// ridgeline: sub-pixel positions in fixed point (1/256 px).
#ifndef RIDGELINE_CORE_FIXED_POINT_HPP
#define RIDGELINE_CORE_FIXED_POINT_HPP

#include <cstdint>

namespace ridgeline {

/// A position or length along an image line in 1/256 pixel (Q24.8), pixel centres at integer
/// pixel coordinates: raw 0 is the centre of pixel 0, raw 256 the centre of pixel 1.
/// The range is +-8388607 px, far beyond any sensor. Arithmetic is integer only.
struct subpixel {
  static constexpr int fraction_bits = 8;
  static constexpr std::int32_t one_px_q8 = 1 << fraction_bits;

  std::int32_t q8 = 0;  ///< value in 1/256 px

  static constexpr subpixel from_q8(std::int32_t raw_q8) noexcept { return subpixel{raw_q8}; }
  static constexpr subpixel from_px(std::int32_t whole_px) noexcept {
    return subpixel{whole_px * one_px_q8};
  }
  /// Whole pixels, rounded to nearest (halves away from zero).
  constexpr std::int32_t round_px() const noexcept {
    return q8 >= 0 ? (q8 + one_px_q8 / 2) >> fraction_bits : -((-q8 + one_px_q8 / 2) >> fraction_bits);
  }
  /// For hosts and reports only: the value in pixels as a double.
  constexpr double px() const noexcept { return static_cast<double>(q8) / one_px_q8; }

  friend constexpr bool operator==(subpixel a, subpixel b) noexcept { return a.q8 == b.q8; }
  friend constexpr bool operator!=(subpixel a, subpixel b) noexcept { return a.q8 != b.q8; }
  friend constexpr bool operator<(subpixel a, subpixel b) noexcept { return a.q8 < b.q8; }
  friend constexpr subpixel operator-(subpixel a, subpixel b) noexcept { return subpixel{a.q8 - b.q8}; }
  friend constexpr subpixel operator+(subpixel a, subpixel b) noexcept { return subpixel{a.q8 + b.q8}; }
};

/// |a - b| in 1/256 px.
constexpr std::int32_t abs_distance_q8(subpixel a, subpixel b) noexcept {
  return a.q8 >= b.q8 ? a.q8 - b.q8 : b.q8 - a.q8;
}

/// Rounded integer division for non-negative numerator and positive denominator.
constexpr std::uint32_t div_round_u32(std::uint32_t num, std::uint32_t den) noexcept {
  return (num + den / 2u) / den;
}

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_FIXED_POINT_HPP
