// ridgeline: candidate stripe regions of one line and their sub-pixel centres.
//
// Equation 7 (direction-consistency-verified gradient test): a region opens where the grey level
// rises by at least K between neighbouring pixels (a -> b) and closes where it falls by at least
// K (d -> e); the candidate region is [b, d]. Equation 8 with the weight of equation 9 gives its
// centre (see centroid.hpp).
#ifndef RIDGELINE_EXTRACT_CANDIDATE_HPP
#define RIDGELINE_EXTRACT_CANDIDATE_HPP

#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"

namespace ridgeline {

/// One candidate stripe centre on a line.
struct candidate {
  subpixel x{};                 ///< centre, 1/256 px (equation 8)
  std::int32_t first_px = 0;    ///< b: first pixel of the region
  std::uint16_t width_px = 0;   ///< d - b + 1
  std::uint16_t peak_dn = 0;    ///< brightest raw pixel in [b, d], data units (I^(k) of eq. 12)
  /// centre_estimator::two: the other component's centre, 1/256 px (x is the brighter's);
  /// equal to x for a region kept single.
  subpixel second_x{};
  /// The height above the region's floor of the component at x, DN: the fitted height for a
  /// region resolved into two, else the brightest pixel less the floor of its window (0 when
  /// the estimator is not two).
  std::uint16_t amplitude_dn = 0;
  /// The fitted height of the component at second_x, DN; 0: the region is single.
  std::uint16_t second_amplitude_dn = 0;
};

namespace detail {
/// `to = c`, field by field. A candidate made in registers and copied whole is spilled to the
/// stack piece by piece and read back by one 16-byte load, which waits for the pieces' stores
/// (a store-forwarding stall, ~15 cycles: a third of the column stream's centre_region). The
/// same holds for stripe_point (screening.hpp).
inline void store_candidate(const candidate& c, candidate& to) noexcept {
  to.x = c.x;
  to.first_px = c.first_px;
  to.width_px = c.width_px;
  to.peak_dn = c.peak_dn;
  to.second_x = c.second_x;
  to.amplitude_dn = c.amplitude_dn;
  to.second_amplitude_dn = c.second_amplitude_dn;
}
}  // namespace detail

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CANDIDATE_HPP
