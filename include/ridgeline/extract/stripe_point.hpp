// ridgeline: what extraction produces for one image line.
#ifndef RIDGELINE_EXTRACT_STRIPE_POINT_HPP
#define RIDGELINE_EXTRACT_STRIPE_POINT_HPP

#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"

namespace ridgeline {

/// Where a line's point came from.
enum class point_source : std::uint8_t {
  none = 0,      ///< the line has no point (no stripe, rejected, or a gap too long to repair)
  measured,      ///< a sub-pixel centre computed from the line's pixels
  interpolated,  ///< filled by gap repair (equation 15) between two measured points
};

/// The stripe centre found on one image line (a row, or a column with axis cols).
struct stripe_point {
  subpixel x{};                 ///< centre along the line, 1/256 px, pixel centres at integers
  std::uint16_t peak = 0;       ///< brightest pixel of the candidate region, in data units
  std::uint16_t width_px = 0;   ///< candidate region width in px (0 for interpolated points)
  point_source source = point_source::none;
  /// centre_estimator::two (candidate.hpp): the region's other component, 1/256 px; x holds
  /// the brighter. Which of the two is the part's stripe is the selection's choice (a
  /// transparent part's stripe lies away from the substrate's ground line), left to a later
  /// stage; this stage reports both. Equal to x for a single region.
  subpixel second_x{};
  std::uint16_t amplitude_dn = 0;         ///< height of the component at x above the floor, DN
  std::uint16_t second_amplitude_dn = 0;  ///< height of the component at second_x, DN; 0 = single

  constexpr bool valid() const noexcept { return source != point_source::none; }
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_STRIPE_POINT_HPP
