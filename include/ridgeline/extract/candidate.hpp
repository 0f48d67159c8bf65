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
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CANDIDATE_HPP
