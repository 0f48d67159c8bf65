// ridgeline: the vocabulary of the laser-grid stages (the second seed,
// binocular-laser-grid-weak-texture.txt): a grid projector draws horizontal and vertical strips,
// and their crossings are the feature points.
//
// Frames and units: image pixels, (u, v) = (column, row), pixel centres at integer coordinates.
// A "horizontal" strip runs along u (its centre is a function v(u)); a "vertical" strip runs
// along v (u(v)). Grid indices (i, j): i counts vertical strips (grows with u), j counts
// horizontal strips (grows with v), both relative to the reference crossing of grid/topology.hpp.
//
// Data flow (docs/grid.md):
//   image -> grid/flm.hpp (crossing_candidate, integer pixels)
//         -> grid/rcm.hpp (crossing_point, sub-pixel with covariance)
//         -> grid/topology.hpp (grid_node: neighbours and (i, j))
//         -> stereo/ (matching both cameras, triangulation).
// No Eigen here: these types run on a device.
#ifndef RIDGELINE_GRID_TYPES_HPP
#define RIDGELINE_GRID_TYPES_HPP

#include <cstdint>

namespace ridgeline {
namespace grid {

/// One crossing found by the fast localisation (FLM, seed section 2.2): the integer pixel of
/// its merged response, the response there and how many raw detections were merged into it
/// (seed equations 2 and 3).
struct crossing_candidate {
  std::int32_t u_px = 0;
  std::int32_t v_px = 0;
  std::int32_t response = 0;       ///< the Hessian-determinant response (FLM's scale; grid/flm.hpp)
  std::uint16_t merged_count = 0;  ///< raw detections merged into this one (>= 1)
};

/// Why the robust correction (RCM, seed section 2.3) did or did not give a sub-pixel point.
enum class refine_outcome : std::uint8_t {
  ok = 0,
  too_few_horizontal,  ///< fewer Steger centres of the horizontal strip than the fit needs
  too_few_vertical,    ///< the same for the vertical strip
  fit_failed,          ///< a weighted fit met a singular system or does not describe its strip
  parallel_strips,     ///< the two fitted strips do not cross at a usable angle
  moved_too_far,       ///< the intersection lies farther than rcm_config::max_move_px from the candidate
  strip_ends,          ///< a strip seen on one side only ends short of the other: the intersection lacks its light
};

constexpr const char* to_string(refine_outcome o) noexcept {
  switch (o) {
    case refine_outcome::ok: return "ok";
    case refine_outcome::too_few_horizontal: return "too few horizontal strip centres";
    case refine_outcome::too_few_vertical: return "too few vertical strip centres";
    case refine_outcome::fit_failed: return "strip fit failed";
    case refine_outcome::parallel_strips: return "strips nearly parallel";
    case refine_outcome::moved_too_far: return "intersection too far from the candidate";
    case refine_outcome::strip_ends: return "a strip ends short of the other (T-junction)";
  }
  return "unknown";
}

/// One refined crossing: the intersection of the two fitted strip centre lines, with its
/// covariance propagated from the fits' residuals. Single precision: the per-crossing maths runs
/// on a Cortex-M7's FPU; float resolves 1/4000 px at 2048 px.
struct crossing_point {
  float u_px = 0.0f;
  float v_px = 0.0f;
  float cov_uu_px2 = 0.0f;
  float cov_uv_px2 = 0.0f;
  float cov_vv_px2 = 0.0f;
  float horizontal_slope = 0.0f;  ///< dv/du of the horizontal strip's fit at the crossing
  float vertical_slope = 0.0f;    ///< du/dv of the vertical strip's fit at the crossing
  std::int32_t candidate_u_px = 0;  ///< the FLM candidate it came from
  std::int32_t candidate_v_px = 0;
  std::uint16_t horizontal_centres = 0;  ///< Steger centres kept in the horizontal fit
  std::uint16_t vertical_centres = 0;    ///< Steger centres kept in the vertical fit
  std::uint16_t outliers_removed = 0;    ///< centres dropped as outliers (both fits)
  /// The arms its fits were made from, one bit per grid_direction (1 << along_plus_u, ...):
  /// where a strip was seen on one side of the crossing only (an arm occluded, in shadow or on
  /// another face), the other side's bit is clear, and grid topology does not link along it.
  /// All four by default.
  std::uint8_t arms = 0x0F;
  refine_outcome outcome = refine_outcome::ok;
};

/// "No neighbour" in grid_node::neighbour.
inline constexpr std::int32_t no_neighbour = -1;

/// Directions of grid_node::neighbour: along the horizontal strip (+u / -u) and along the
/// vertical strip (+v / -v).
enum grid_direction : std::uint8_t { along_plus_u = 0, along_minus_u = 1, along_plus_v = 2, along_minus_v = 3 };

/// A crossing's place in the grid: its neighbours (indices into the same crossing_point array,
/// or no_neighbour) and its (i, j) indices where the grid can be followed from the reference.
struct grid_node {
  std::int32_t neighbour[4] = {no_neighbour, no_neighbour, no_neighbour, no_neighbour};
  std::int16_t i = 0;
  std::int16_t j = 0;
  bool indexed = false;  ///< false: not connected to the reference crossing; i and j unknown
};

}  // namespace grid
}  // namespace ridgeline

#endif  // RIDGELINE_GRID_TYPES_HPP
