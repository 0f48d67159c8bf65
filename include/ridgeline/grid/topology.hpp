// ridgeline: the grid topology of the refined crossings (issue 14, item 3): each crossing is
// linked to its neighbours along both strips, and every connected set of links ("component")
// is indexed (i, j) by breadth-first traversal from a reference crossing.
//
// The seed has no topology step: its matching (seed section 2.3.4) relies on the epipolar
// constraint alone. With a horizontal baseline every crossing of one horizontal strip lies near
// the same epipolar line, so stereo/epipolar_match.hpp needs the indices to tell them apart
// (docs/grid.md, "Grid topology").
//
// Linking rule (per crossing p and direction +u, -u, +v, -v):
//  - the strip's direction at p is t = (1, dv/du) for +-u and (du/dv, 1) for +-v, from the fitted
//    slopes of crossing_point; a candidate q must lie within max_angle_rad of that direction
//    both at p and at q (q's own slope), and at a distance in
//    [min_link_ratio, max_link_ratio] x spacing_px;
//  - p keeps the nearest such q; p and q are linked only when the choice is mutual (q's nearest
//    in the opposite direction is p);
//  - only along arms both crossings were fitted from (crossing_point::arms: p's arm towards q
//    and q's towards p): a crossing whose strip was seen on one side only (its other arm on
//    another face, occluded or in shadow) has no evidence of the strip beyond it, and the
//    crossing that direction would find lies across the edge, on another face.
// Step rule (a gap of one missing crossing is bridged, it does not shift the indices):
//  - a link's length d is compared with the local spacing s along the same axis: the shortest of
//    the links along that axis next to it, i.e. the strip's continuation before p and after q,
//    and the links of the two parallel strips that start at p's and q's neighbours across;
//    when there is none, s = spacing_px. |d / s - 1| <= step_tolerance (0.12): step 1;
//    |d / s - 2| <= step_tolerance: step 2 (one crossing missing between them); otherwise the
//    link is dropped (counted as irregular). The tolerance also cuts most links across a depth
//    discontinuity (a step's or a sphere's silhouette), where the strip's image jumps along
//    itself and the spacing changes abruptly; the angle test (max_angle_rad, 0.07 rad) cuts those
//    where it jumps across. The parts then become separate components, which is what the stereo
//    matcher needs (one index offset per component).
//  - limits: two missing crossings in a row are not bridged (the link is dropped); when every
//    link next to a bridge is itself a bridge, the bridge is taken as one step, and the
//    traversal then meets the disagreement as a conflict (counted) where the grid closes around
//    it.
// Indices: i grows with u along a horizontal strip, j with v along a vertical strip
// (grid/types.hpp). A link seen again from an already indexed crossing whose indices disagree
// with the step is a conflict: counted (topology_stats::conflicting_links), and the first,
// breadth-first (shortest) path's indices are kept.
//
// Cost: a Shell sort by v, then distance tests against the crossings within the longest link in
// v (about n^2 x 2 max_link_ratio spacing / image height), O(n) for the traversal. No heap: the caller owns the storage (grid_topology<N>).
#ifndef RIDGELINE_GRID_TOPOLOGY_HPP
#define RIDGELINE_GRID_TOPOLOGY_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/status.hpp"
#include "ridgeline/grid/types.hpp"

namespace ridgeline {
namespace grid {

/// "Not in any component": an isolated crossing without links (topology_view::component).
inline constexpr std::int32_t no_component = -1;

/// Parameters of the linking and indexing (see the header comment for the rules).
struct topology_config {
  float spacing_px = 100.0f;      ///< nominal distance between neighbouring crossings (> 0)
  float min_link_ratio = 0.4f;    ///< shortest link, x spacing_px (> 0)
  float max_link_ratio = 2.6f;    ///< longest link (a bridged gap), x spacing_px (> min_link_ratio)
  float max_angle_rad = 0.07f;    ///< link direction vs strip direction, at both ends (0, pi/2)
  float step_tolerance = 0.12f;  ///< |d / s - step| allowed for step 1 or 2, (0, 0.5)
  bool bridge_gaps = true;        ///< false: no step 2 (links near 2 s are dropped)
  /// Where the main reference is looked for (the best-connected crossing nearest this point);
  /// negative: the centroid of all crossings.
  float reference_u_px = -1.0f;
  float reference_v_px = -1.0f;
};

/// What build_topology found.
struct topology_stats {
  std::int32_t links = 0;              ///< mutual links kept (each counted once)
  std::int32_t bridged_links = 0;      ///< of these, links with step 2 (one crossing missing)
  std::int32_t irregular_links = 0;    ///< mutual links dropped by the step rule (d / s off 1 and 2)
  std::int32_t conflicting_links = 0;  ///< links whose two ends' indices disagree with the step
  std::int32_t components = 0;         ///< connected components (of >= 2 crossings)
  std::int32_t isolated = 0;           ///< crossings without any link
  std::int32_t main_component = no_component;  ///< the largest component
  std::int32_t main_reference = -1;    ///< its reference crossing (i = j = 0), or -1
  std::int32_t main_size = 0;          ///< crossings in the main component
};

/// The caller's storage for build_topology: `capacity` entries at each pointer.
///  nodes[k]      the crossing's neighbours and (i, j) (grid/types.hpp). (i, j) are relative to
///                the reference of the crossing's own component; grid_node::indexed is true only
///                in the main component (the largest), i.e. where (i, j) are relative to the
///                main reference. In the other components i and j are still filled (relative to
///                their own reference; stereo matching uses them), indexed is false.
///  component[k]  the component of crossing k (0, 1, ...), or no_component when isolated.
///  steps[4 k + d] the step (1 or 2) of the link of crossing k in direction d (0 = none).
///  queue[k]      workspace of the traversal.
///  reference     per component (capacity entries): its reference crossing; size: its size.
struct topology_view {
  grid_node* nodes = nullptr;
  std::int32_t* component = nullptr;
  std::uint8_t* steps = nullptr;
  std::int32_t* queue = nullptr;
  std::int32_t* reference = nullptr;
  std::int32_t* size = nullptr;
  std::size_t capacity = 0;
};

namespace detail {

/// p's strip direction for grid direction d (not normalised): (1, dv/du) or (du/dv, 1), signed.
inline void strip_direction(const crossing_point& p, int d, float& tx, float& ty) noexcept {
  if (d < 2) {
    tx = 1.0f;
    ty = p.horizontal_slope;
  } else {
    tx = p.vertical_slope;
    ty = 1.0f;
  }
  if (d == along_minus_u || d == along_minus_v) {
    tx = -tx;
    ty = -ty;
  }
}

inline int opposite(int d) noexcept { return d ^ 1; }

}  // namespace detail

/// Links the n crossings, finds the components and indexes each by breadth-first traversal
/// from its reference: the crossing with the most links, the nearest to the reference point
/// (config) among equals. Fills view.nodes, component, steps, reference, size and `stats`.
/// Crossings whose outcome is not refine_outcome::ok are left isolated.
/// Returns:
///  - ok;
///  - invalid_argument: a null pointer with n > 0, or a config outside its documented range
///    (nothing written);
///  - too_large: n > view.capacity (nothing written), or n beyond the int16 index range.
[[nodiscard]] inline status build_topology(const crossing_point* points, std::size_t n,
                                           const topology_config& cfg, const topology_view& view,
                                           topology_stats& stats) noexcept {
  if (n > 0 && (points == nullptr || view.nodes == nullptr || view.component == nullptr ||
                view.steps == nullptr || view.queue == nullptr || view.reference == nullptr ||
                view.size == nullptr))
    return status::invalid_argument;
  if (!(cfg.spacing_px > 0.0f) || !(cfg.min_link_ratio > 0.0f) ||
      !(cfg.max_link_ratio > cfg.min_link_ratio) || !(cfg.max_angle_rad > 0.0f) ||
      !(cfg.max_angle_rad < 1.5707963f) || !(cfg.step_tolerance > 0.0f && cfg.step_tolerance < 0.5f))
    return status::invalid_argument;
  if (n > view.capacity || n > 32767u) return status::too_large;
  stats = topology_stats{};
  const float cos_max = std::cos(cfg.max_angle_rad);
  const float d_min = cfg.min_link_ratio * cfg.spacing_px;
  const float d_max = cfg.max_link_ratio * cfg.spacing_px;
  const std::int32_t count = static_cast<std::int32_t>(n);

  // 1. Nearest candidate per direction (stored in nodes[].neighbour for now).
  for (std::int32_t p = 0; p < count; ++p) {
    view.nodes[p] = grid_node{};
    view.component[p] = no_component;
    for (int d = 0; d < 4; ++d) view.steps[4 * p + d] = 0;
  }
  // Visit only the crossings within d_max in v: indices sorted by v (Shell sort, in queue).
  for (std::int32_t p = 0; p < count; ++p) view.queue[p] = p;
  for (std::int32_t gap = count / 2; gap > 0; gap /= 2)
    for (std::int32_t x = gap; x < count; ++x) {
      const std::int32_t moving = view.queue[x];
      std::int32_t y = x;
      while (y >= gap && points[view.queue[y - gap]].v_px > points[moving].v_px) {
        view.queue[y] = view.queue[y - gap];
        y -= gap;
      }
      view.queue[y] = moving;
    }
  const float cos2 = cos_max * cos_max;
  const float d_min2 = d_min * d_min, d_max2 = d_max * d_max;
  // (w . t)^2 >= cos^2 |w|^2 |t|^2 with w . t > 0: w within the cone about t, without a root.
  auto in_cone = [&](float wx, float wy, float w2, const crossing_point& c, int d) {
    float tx, ty;
    detail::strip_direction(c, d, tx, ty);
    const float dot = wx * tx + wy * ty;
    return dot > 0.0f && dot * dot >= cos2 * w2 * (tx * tx + ty * ty);
  };
  float best_dist2[4];
  std::int32_t first = 0;  // the first sorted crossing with v >= v_p - d_max
  for (std::int32_t x = 0; x < count; ++x) {
    const std::int32_t p = view.queue[x];
    const crossing_point& a = points[p];
    while (points[view.queue[first]].v_px < a.v_px - d_max) ++first;
    if (a.outcome != refine_outcome::ok) continue;
    for (float& b : best_dist2) b = d_max2;
    for (std::int32_t y = first; y < count; ++y) {
      const std::int32_t q = view.queue[y];
      const float wy = points[q].v_px - a.v_px;
      if (wy > d_max) break;
      if (q == p || points[q].outcome != refine_outcome::ok) continue;
      const float wx = points[q].u_px - a.u_px;
      if (std::fabs(wx) > d_max) continue;
      const float w2 = wx * wx + wy * wy;
      if (!(w2 >= d_min2 && w2 < d_max2)) continue;
      for (int d = 0; d < 4; ++d) {
        if (!(w2 < best_dist2[d])) continue;
        if (((a.arms >> d) & 1u) == 0 || ((points[q].arms >> detail::opposite(d)) & 1u) == 0) continue;
        if (!in_cone(wx, wy, w2, a, d) || !in_cone(wx, wy, w2, points[q], d)) continue;
        best_dist2[d] = w2;
        view.nodes[p].neighbour[d] = q;
      }
    }
  }
  // 2. Keep mutual choices only. Clearing a one-sided choice in place is safe: it can only be
  // the partner of a pair that is not mutual either.
  for (std::int32_t p = 0; p < count; ++p)
    for (int d = 0; d < 4; ++d) {
      const std::int32_t q = view.nodes[p].neighbour[d];
      if (q != no_neighbour && view.nodes[q].neighbour[detail::opposite(d)] != p)
        view.nodes[p].neighbour[d] = no_neighbour;
    }
  // 3. Steps, from the local spacing along the same axis (the strip's continuation).
  auto length = [&](std::int32_t p, std::int32_t q) {
    const float wx = points[q].u_px - points[p].u_px, wy = points[q].v_px - points[p].v_px;
    return std::sqrt(wx * wx + wy * wy);
  };
  for (std::int32_t p = 0; p < count; ++p)
    for (int d = 0; d < 4; d += 2) {  // +u and +v: each link once
      const std::int32_t q = view.nodes[p].neighbour[d];
      if (q == no_neighbour) continue;
      const float len = length(p, q);
      float s = -1.0f;
      auto consider = [&](std::int32_t from, int dir) {
        if (from == no_neighbour) return;
        const std::int32_t to = view.nodes[from].neighbour[dir];
        if (to == no_neighbour) return;
        const float l = length(from, to);
        if (s < 0.0f || l < s) s = l;
      };
      const int perp = d == along_plus_u ? along_plus_v : along_plus_u;
      consider(p, detail::opposite(d));  // the strip's continuation before p
      consider(q, d);                    // and after q
      for (int side = 0; side < 2; ++side) {  // the parallel strips' links beside p and q
        consider(view.nodes[p].neighbour[perp + side], d);
        consider(view.nodes[q].neighbour[perp + side], detail::opposite(d));
      }
      if (s < 0.0f) s = cfg.spacing_px;
      const float ratio = len / s;
      std::uint8_t step = 0;
      if (std::fabs(ratio - 1.0f) <= cfg.step_tolerance) step = 1;
      else if (cfg.bridge_gaps && std::fabs(ratio - 2.0f) <= cfg.step_tolerance) step = 2;
      view.steps[4 * p + d] = step;
      view.steps[4 * q + detail::opposite(d)] = step;
      if (step == 0) ++stats.irregular_links;
    }
  for (std::int32_t p = 0; p < count; ++p)
    for (int d = 0; d < 4; ++d) {
      if (view.steps[4 * p + d] == 0) {
        view.nodes[p].neighbour[d] = no_neighbour;
      } else if (d == along_plus_u || d == along_plus_v) {
        ++stats.links;
        if (view.steps[4 * p + d] == 2) ++stats.bridged_links;
      }
    }

  // 4. Components (breadth-first, any seed), then each one's reference.
  float ref_u = cfg.reference_u_px, ref_v = cfg.reference_v_px;
  if (ref_u < 0.0f || ref_v < 0.0f) {
    double su = 0.0, sv = 0.0;
    for (std::int32_t p = 0; p < count; ++p) {
      su += points[p].u_px;
      sv += points[p].v_px;
    }
    ref_u = count > 0 ? static_cast<float>(su / count) : 0.0f;
    ref_v = count > 0 ? static_cast<float>(sv / count) : 0.0f;
  }
  auto links_of = [&](std::int32_t p) {
    int k = 0;
    for (int d = 0; d < 4; ++d) k += view.nodes[p].neighbour[d] != no_neighbour ? 1 : 0;
    return k;
  };
  std::int32_t components = 0;
  for (std::int32_t seed = 0; seed < count; ++seed) {
    if (view.component[seed] != no_component) continue;
    if (links_of(seed) == 0) {
      ++stats.isolated;
      continue;
    }
    const std::int32_t c = components++;
    std::int32_t head = 0, tail = 0;
    view.queue[tail++] = seed;
    view.component[seed] = c;
    std::int32_t best = seed;
    float best_d2 = 0.0f;
    int best_links = -1;
    while (head < tail) {
      const std::int32_t p = view.queue[head++];
      const int k = links_of(p);
      const float du = points[p].u_px - ref_u, dv = points[p].v_px - ref_v;
      const float d2 = du * du + dv * dv;
      if (k > best_links || (k == best_links && d2 < best_d2)) {
        best = p;
        best_links = k;
        best_d2 = d2;
      }
      for (int d = 0; d < 4; ++d) {
        const std::int32_t q = view.nodes[p].neighbour[d];
        if (q != no_neighbour && view.component[q] == no_component) {
          view.component[q] = c;
          view.queue[tail++] = q;
        }
      }
    }
    view.reference[c] = best;
    view.size[c] = tail;
    if (tail > stats.main_size) {
      stats.main_size = tail;
      stats.main_component = c;
      stats.main_reference = best;
    }
  }
  stats.components = components;

  // 5. Indices by breadth-first traversal from each reference; conflicts counted once per link.
  for (std::int32_t c = 0; c < components; ++c) {
    std::int32_t head = 0, tail = 0;
    const std::int32_t r = view.reference[c];
    view.queue[tail++] = r;
    view.nodes[r].i = 0;
    view.nodes[r].j = 0;
    view.nodes[r].indexed = true;  // cleared below outside the main component
    while (head < tail) {
      const std::int32_t p = view.queue[head++];
      for (int d = 0; d < 4; ++d) {
        const std::int32_t q = view.nodes[p].neighbour[d];
        if (q == no_neighbour) continue;
        const int step = view.steps[4 * p + d];
        const int di = d == along_plus_u ? step : (d == along_minus_u ? -step : 0);
        const int dj = d == along_plus_v ? step : (d == along_minus_v ? -step : 0);
        const int qi = view.nodes[p].i + di, qj = view.nodes[p].j + dj;
        if (!view.nodes[q].indexed) {
          view.nodes[q].i = static_cast<std::int16_t>(qi);
          view.nodes[q].j = static_cast<std::int16_t>(qj);
          view.nodes[q].indexed = true;
          view.queue[tail++] = q;
        } else if ((d == along_plus_u || d == along_plus_v) &&
                   (view.nodes[q].i != qi || view.nodes[q].j != qj)) {
          ++stats.conflicting_links;
        }
      }
    }
  }
  for (std::int32_t p = 0; p < count; ++p)
    if (view.component[p] != stats.main_component) view.nodes[p].indexed = false;
  return status::ok;
}

/// Storage for up to Capacity crossings (about 40 bytes each), and the call in one object.
template <std::size_t Capacity>
class grid_topology {
  static_assert(Capacity > 0 && Capacity <= 32767,
                "grid_topology<Capacity>: the capacity must be 1 to 32767 crossings (the grid "
                "indices are 16-bit).");

 public:
  /// build_topology over this object's storage (see there for the outcomes).
  [[nodiscard]] status build(const crossing_point* points, std::size_t n, const topology_config& cfg) noexcept {
    count_ = 0;
    const status s = build_topology(points, n, cfg, view(), stats_);
    if (s == status::ok) count_ = n;
    return s;
  }
  topology_view view() noexcept {
    return topology_view{nodes_, component_, steps_, queue_, reference_, size_, Capacity};
  }
  std::size_t size() const noexcept { return count_; }
  const grid_node* nodes() const noexcept { return nodes_; }
  const grid_node& node(std::size_t k) const noexcept { return nodes_[k]; }
  /// The component of crossing k, or no_component.
  const std::int32_t* components() const noexcept { return component_; }
  std::int32_t component(std::size_t k) const noexcept { return component_[k]; }
  const topology_stats& stats() const noexcept { return stats_; }

 private:
  grid_node nodes_[Capacity];
  std::int32_t component_[Capacity];
  std::uint8_t steps_[4 * Capacity];
  std::int32_t queue_[Capacity];
  std::int32_t reference_[Capacity];
  std::int32_t size_[Capacity];
  topology_stats stats_{};
  std::size_t count_ = 0;
};

}  // namespace grid
}  // namespace ridgeline

#endif  // RIDGELINE_GRID_TOPOLOGY_HPP
