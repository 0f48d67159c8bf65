// ridgeline: synthetic parts for the scan simulator: a slightly tilted substrate with adhesive
// beads (straight, curvilinear, annular) and dots standing on it, and their true volumes.
//
// Part frame: millimetres, Z up, X along the laser line, Y the scan direction (see
// scan_scene.hpp for how the part frame sits in the world frame of a scan).
//
// Substrate: the unbounded plane Z = slope_x X + slope_y Y + z0 (it fills the laser line, as
// calib_scene.hpp's planes fill the view).
//
// Every feature has the same cross-section: a circular cap (circular segment) of footprint
// width w = 2a and height h (0 < h <= a; h = a is a half disc), i.e. at horizontal distance d
// from the feature's PATH the feature stands
//   f(d) = sqrt(R^2 - d^2) - (R - h)   for d < a,   0 beyond,   R = (a^2 + h^2) / (2 h)
// vertically above the substrate. The path is a point (a dot: f revolved, a spherical cap), or
// a chain of up to max_bead_pieces pieces, each a straight segment or a circular arc given by
// its length and signed curvature and joined with a continuous heading (a "turtle" path), so
// straight, curvilinear (S-curves, arcs) and annular (one closed full circle) beads are all the
// same shape: the set of points within a of the path, lifted by f. An open bead therefore has
// rounded ends (half a spherical cap at each end).
//
// Surface height: substrate + the largest feature height at (X, Y) (features may touch or
// overlap; the surface is then their union).
//
// True volume of a feature: the volume of the solid between the substrate plane and the
// feature's surface. It is a volume, so it does not depend on whether it is measured vertically
// or perpendicular to the substrate (the solid is defined by vertical offsets over the tilted
// substrate, and Cavalieri's principle then gives the integral of f over the horizontal plane).
// Analytically:
//   V = A * L + (open ? V_cap : 0),   A = R^2 acos((R - h) / R) - (R - h) a,
//   V_cap = pi h^2 (3 R - h) / 3
// with L the path length. A * L holds for any path whose radius of curvature stays above a
// (validate() requires it) and that does not come within 2a of itself except where its pieces
// join (the caller's promise): because the cross-section is symmetric about the path, the
// inner and outer halves of every bent piece cancel to first order and exactly for arcs
// (Pappus's theorem; for the annulus V = 2 pi R_ring A). The two half caps of an open path make
// one spherical cap; a closed path has none. numeric_volume_mm3() integrates f on a grid
// instead, to cross-check.
//
// No heap, no exceptions; only <array>, <cmath>, <cstdint> and ridgeline/core.
#ifndef RIDGELINE_SIM_SCAN_PART_HPP
#define RIDGELINE_SIM_SCAN_PART_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/enum_names.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline::sim {

/// Pieces per bead path.
inline constexpr std::int32_t max_bead_pieces = 4;
/// Features per part.
inline constexpr std::int32_t max_scan_features = 16;

/// One piece of a bead path: `length_mm` (> 0) along a circle of signed curvature
/// `curvature_per_mm` (1/mm; > 0 turns left, i.e. counter-clockwise seen from above; 0 straight).
struct bead_piece {
  double length_mm = 0.0;
  double curvature_per_mm = 0.0;
};

/// An adhesive bead or dot (see the header comment for the shape).
struct scan_feature {
  double width_mm = 1.6;          ///< footprint width 2a, mm, > 0
  double height_mm = 0.6;         ///< cap height h above the substrate, mm, 0 < h <= width / 2
  double start_x_mm = 0.0;        ///< start of the path (a dot's centre), part frame, mm
  double start_y_mm = 0.0;
  double heading_rad = 0.0;       ///< direction of the path at its start (0: +X, pi/2: +Y)
  std::int32_t piece_count = 0;   ///< 0: a dot; 1..max_bead_pieces: a bead
  std::array<bead_piece, max_bead_pieces> pieces{};
  bool closed = false;            ///< the path ends where it starts (an annulus): no end caps
  bool transparent = true;        ///< light enters it (transparent adhesive): secondary reflection
  double surface_gain = 1.0;      ///< stripe brightness on this feature relative to the substrate, >= 0
};

/// The substrate plane Z = slope_x X + slope_y Y + z0_mm (part frame).
struct scan_substrate {
  double slope_x = 0.0;  ///< dZ/dX, unitless
  double slope_y = 0.0;  ///< dZ/dY, unitless
  double z0_mm = 0.0;
};

/// A part: the substrate and up to max_scan_features features.
struct scan_part {
  scan_substrate substrate{};
  std::int32_t feature_count = 0;
  std::array<scan_feature, max_scan_features> features{};

  /// Appends a feature. buffer_full (part unchanged) when max_scan_features are present.
  status try_add(const scan_feature& f) noexcept {
    if (feature_count >= max_scan_features) return status::buffer_full;
    features[static_cast<std::size_t>(feature_count++)] = f;
    return status::ok;
  }
};

/// Substrate height at part (x, y), mm.
constexpr double substrate_z_mm(const scan_substrate& s, double x_mm, double y_mm) noexcept {
  return s.slope_x * x_mm + s.slope_y * y_mm + s.z0_mm;
}

namespace detail {

inline constexpr double scan_pi = 3.14159265358979323846;

// One path piece, ready for distance queries.
struct piece_geometry {
  double x0, y0;         // start point
  double dx, dy;         // unit heading at the start (straight pieces)
  double length;
  double curvature;
  double cx, cy;         // centre (arcs)
  double radius;         // 1 / |curvature| (arcs)
  double phi0;           // angle of the start point about the centre (arcs)
  double sweep;          // |curvature| * length (arcs)
  double xe, ye;         // end point
  bool full_circle;
};

// A feature, ready for height queries: its pieces, profile constants and bounding box.
struct feature_geometry {
  std::int32_t pieces = 0;
  std::array<piece_geometry, max_bead_pieces> piece{};
  double x0 = 0.0, y0 = 0.0;          // path start (a dot's centre)
  double x_end = 0.0, y_end = 0.0;    // path end
  double heading_end = 0.0;
  double a = 0.0;                     // half width
  double a2 = 0.0;
  double R = 0.0;                     // profile circle radius
  double c = 0.0;                     // R - h
  double R2 = 0.0;
  double box[4] = {0.0, 0.0, 0.0, 0.0};  // x_min, x_max, y_min, y_max of the footprint
};

inline feature_geometry make_feature_geometry(const scan_feature& f) noexcept {
  feature_geometry g;
  g.a = 0.5 * f.width_mm;
  g.a2 = g.a * g.a;
  const double h = f.height_mm;
  g.R = h > 0.0 ? (g.a2 + h * h) / (2.0 * h) : 0.0;
  g.c = g.R - h;
  g.R2 = g.R * g.R;
  g.x0 = f.start_x_mm;
  g.y0 = f.start_y_mm;
  double x = f.start_x_mm, y = f.start_y_mm, th = f.heading_rad;
  double lo_x = x, hi_x = x, lo_y = y, hi_y = y;
  const std::int32_t n = f.piece_count < 0 ? 0 : (f.piece_count > max_bead_pieces ? max_bead_pieces : f.piece_count);
  g.pieces = n;
  for (std::int32_t i = 0; i < n; ++i) {
    const bead_piece& p = f.pieces[static_cast<std::size_t>(i)];
    piece_geometry& q = g.piece[static_cast<std::size_t>(i)];
    q.x0 = x;
    q.y0 = y;
    q.dx = std::cos(th);
    q.dy = std::sin(th);
    q.length = p.length_mm;
    q.curvature = p.curvature_per_mm;
    q.full_circle = false;
    if (p.curvature_per_mm == 0.0) {
      q.cx = q.cy = q.radius = q.phi0 = q.sweep = 0.0;
      x += q.dx * p.length_mm;
      y += q.dy * p.length_mm;
    } else {
      const double k = p.curvature_per_mm;
      q.cx = x - q.dy / k;  // centre = start + (1/k) * left normal (-sin, cos)
      q.cy = y + q.dx / k;
      q.radius = 1.0 / std::fabs(k);
      q.phi0 = std::atan2(y - q.cy, x - q.cx);
      q.sweep = std::fabs(k) * p.length_mm;
      q.full_circle = q.sweep >= 2.0 * scan_pi - 1e-12;
      th += k * p.length_mm;
      x = q.cx + std::sin(th) / k;  // centre - (1/k) * left normal at the new heading
      y = q.cy - std::cos(th) / k;
      // The arc's box: the circle's, which is never too small.
      lo_x = std::fmin(lo_x, q.cx - q.radius);
      hi_x = std::fmax(hi_x, q.cx + q.radius);
      lo_y = std::fmin(lo_y, q.cy - q.radius);
      hi_y = std::fmax(hi_y, q.cy + q.radius);
    }
    q.xe = x;
    q.ye = y;
    lo_x = std::fmin(lo_x, x);
    hi_x = std::fmax(hi_x, x);
    lo_y = std::fmin(lo_y, y);
    hi_y = std::fmax(hi_y, y);
  }
  g.x_end = x;
  g.y_end = y;
  g.heading_end = th;
  g.box[0] = lo_x - g.a;
  g.box[1] = hi_x + g.a;
  g.box[2] = lo_y - g.a;
  g.box[3] = hi_y + g.a;
  return g;
}

// Squared horizontal distance from (x, y) to the feature's path.
inline double path_distance2(const feature_geometry& g, double x, double y) noexcept {
  if (g.pieces == 0) {
    const double ex = x - g.x0, ey = y - g.y0;
    return ex * ex + ey * ey;
  }
  double best = 1e300;
  for (std::int32_t i = 0; i < g.pieces; ++i) {
    const piece_geometry& q = g.piece[static_cast<std::size_t>(i)];
    double d2 = 0.0;
    if (q.curvature == 0.0) {
      const double ex = x - q.x0, ey = y - q.y0;
      double t = ex * q.dx + ey * q.dy;
      t = t < 0.0 ? 0.0 : (t > q.length ? q.length : t);
      const double fx = ex - t * q.dx, fy = ey - t * q.dy;
      d2 = fx * fx + fy * fy;
    } else {
      const double ex = x - q.cx, ey = y - q.cy;
      const double r = std::sqrt(ex * ex + ey * ey);
      bool on_arc = q.full_circle;
      if (!on_arc) {
        double delta = std::atan2(ey, ex) - q.phi0;
        if (q.curvature < 0.0) delta = -delta;
        delta = std::fmod(delta, 2.0 * scan_pi);
        if (delta < 0.0) delta += 2.0 * scan_pi;
        on_arc = delta <= q.sweep;
      }
      if (on_arc) {
        d2 = (r - q.radius) * (r - q.radius);
      } else {
        // Beyond the arc the nearest path point is one of its ends.
        const double sx = x - q.x0, sy = y - q.y0;
        const double tx = x - q.xe, ty = y - q.ye;
        d2 = std::fmin(sx * sx + sy * sy, tx * tx + ty * ty);
      }
    }
    best = d2 < best ? d2 : best;
  }
  return best;
}

// Height of the feature above the substrate at (x, y), mm (0 outside its footprint).
inline double feature_height(const feature_geometry& g, double x, double y) noexcept {
  if (x <= g.box[0] || x >= g.box[1] || y <= g.box[2] || y >= g.box[3]) return 0.0;
  const double d2 = path_distance2(g, x, y);
  if (d2 >= g.a2) return 0.0;
  const double z = std::sqrt(g.R2 - d2) - g.c;
  return z > 0.0 ? z : 0.0;
}

// Every feature of a part, ready for height queries.
struct part_geometry {
  scan_substrate substrate{};
  std::int32_t count = 0;
  std::array<feature_geometry, max_scan_features> feature{};
  double max_height = 0.0;  // the largest feature height, mm
};

inline void make_part_geometry(const scan_part& p, part_geometry& g) noexcept {
  g.substrate = p.substrate;
  g.count = p.feature_count < 0 ? 0 : (p.feature_count > max_scan_features ? max_scan_features : p.feature_count);
  g.max_height = 0.0;
  for (std::int32_t i = 0; i < g.count; ++i) {
    const scan_feature& f = p.features[static_cast<std::size_t>(i)];
    g.feature[static_cast<std::size_t>(i)] = make_feature_geometry(f);
    g.max_height = f.height_mm > g.max_height ? f.height_mm : g.max_height;
  }
}

// Height of the tallest feature at (x, y) above the substrate, and its index (-1: none).
inline double features_height(const part_geometry& g, double x, double y, std::int32_t& which) noexcept {
  double best = 0.0;
  which = -1;
  for (std::int32_t i = 0; i < g.count; ++i) {
    const double z = feature_height(g.feature[static_cast<std::size_t>(i)], x, y);
    if (z > best) {
      best = z;
      which = i;
    }
  }
  return best;
}

inline double surface_height(const part_geometry& g, double x, double y) noexcept {
  std::int32_t which = -1;
  return substrate_z_mm(g.substrate, x, y) + features_height(g, x, y, which);
}

}  // namespace detail

/// Checks a feature: finite values, 0 < width, 0 < height <= width / 2, 0..max_bead_pieces
/// pieces of positive length whose radius of curvature exceeds width / 2 (|curvature| *
/// width / 2 < 1), surface_gain >= 0, and for a closed path at least one piece and an end
/// within 1e-6 mm of the start. status::ok or status::invalid_argument.
inline status validate(const scan_feature& f) noexcept {
  const double values[] = {f.width_mm, f.height_mm, f.start_x_mm, f.start_y_mm, f.heading_rad, f.surface_gain};
  for (double v : values)
    if (!std::isfinite(v)) return status::invalid_argument;
  if (!(f.width_mm > 0.0) || !(f.height_mm > 0.0) || !(f.height_mm <= 0.5 * f.width_mm) ||
      f.surface_gain < 0.0)
    return status::invalid_argument;
  if (f.piece_count < 0 || f.piece_count > max_bead_pieces) return status::invalid_argument;
  for (std::int32_t i = 0; i < f.piece_count; ++i) {
    const bead_piece& p = f.pieces[static_cast<std::size_t>(i)];
    if (!std::isfinite(p.length_mm) || !std::isfinite(p.curvature_per_mm) || !(p.length_mm > 0.0))
      return status::invalid_argument;
    if (!(std::fabs(p.curvature_per_mm) * 0.5 * f.width_mm < 1.0)) return status::invalid_argument;
  }
  if (f.closed) {
    if (f.piece_count < 1) return status::invalid_argument;
    const detail::feature_geometry g = detail::make_feature_geometry(f);
    if (!(std::hypot(g.x_end - g.x0, g.y_end - g.y0) < 1e-6)) return status::invalid_argument;
  }
  return status::ok;
}

/// Checks a part: 0..max_scan_features valid features, finite substrate slopes of at most 0.5
/// (27 degrees). status::ok or status::invalid_argument.
inline status validate(const scan_part& p) noexcept {
  const scan_substrate& s = p.substrate;
  if (!std::isfinite(s.slope_x) || !std::isfinite(s.slope_y) || !std::isfinite(s.z0_mm) ||
      std::fabs(s.slope_x) > 0.5 || std::fabs(s.slope_y) > 0.5)
    return status::invalid_argument;
  if (p.feature_count < 0 || p.feature_count > max_scan_features) return status::invalid_argument;
  for (std::int32_t i = 0; i < p.feature_count; ++i)
    if (validate(p.features[static_cast<std::size_t>(i)]) != status::ok) return status::invalid_argument;
  return status::ok;
}

/// Height of feature `f` above the substrate at part (x, y), mm (0 outside its footprint).
inline double feature_height_mm(const scan_feature& f, double x_mm, double y_mm) noexcept {
  return detail::feature_height(detail::make_feature_geometry(f), x_mm, y_mm);
}

/// Height of the part's surface at part (x, y), mm: substrate plus the tallest feature there.
/// (Builds the part's geometry on each call; the renderer builds it once per frame.)
inline double part_height_mm(const scan_part& p, double x_mm, double y_mm) noexcept {
  detail::part_geometry g;
  detail::make_part_geometry(p, g);
  return detail::surface_height(g, x_mm, y_mm);
}

/// Length of a feature's path, mm (0 for a dot).
inline double path_length_mm(const scan_feature& f) noexcept {
  double l = 0.0;
  for (std::int32_t i = 0; i < f.piece_count && i < max_bead_pieces; ++i) l += f.pieces[static_cast<std::size_t>(i)].length_mm;
  return l;
}

/// Area of the cross-section (circular segment of chord width_mm and height height_mm), mm^2.
inline double cross_section_area_mm2(const scan_feature& f) noexcept {
  const double a = 0.5 * f.width_mm, h = f.height_mm;
  if (!(h > 0.0) || !(a > 0.0)) return 0.0;
  const double R = (a * a + h * h) / (2.0 * h);
  const double c = R - h;
  return R * R * std::acos(c / R) - c * a;
}

/// Volume of the spherical cap of base radius width_mm / 2 and height height_mm, mm^3 (a dot;
/// also the two rounded ends of an open bead together).
inline double cap_volume_mm3(const scan_feature& f) noexcept {
  const double a = 0.5 * f.width_mm, h = f.height_mm;
  if (!(h > 0.0) || !(a > 0.0)) return 0.0;
  const double R = (a * a + h * h) / (2.0 * h);
  return detail::scan_pi * h * h * (3.0 * R - h) / 3.0;
}

/// The true (analytic) volume of a feature above the substrate, mm^3 (header comment). Exact
/// for a valid feature whose path does not come within width_mm of itself away from its joints.
inline double feature_volume_mm3(const scan_feature& f) noexcept {
  return cross_section_area_mm2(f) * path_length_mm(f) + (f.closed ? 0.0 : cap_volume_mm3(f));
}

/// The sum of the features' analytic volumes, mm^3: the true volume of the part's adhesive
/// when the features' footprints do not overlap.
inline double part_volume_mm3(const scan_part& p) noexcept {
  double v = 0.0;
  for (std::int32_t i = 0; i < p.feature_count && i < max_scan_features; ++i)
    v += feature_volume_mm3(p.features[static_cast<std::size_t>(i)]);
  return v;
}

/// The volume of feature `f` by the midpoint rule on a square grid of `step_mm` (> 0) over its
/// footprint's bounding box, mm^3; 0 for a step <= 0 or more than 2^28 grid cells. The
/// integrand is smooth inside the footprint with a kink at its rim, so the error falls as
/// step^2 (about 1e-5 relative at 0.01 mm on the ready-made beads; the test measures it).
inline double numeric_volume_mm3(const scan_feature& f, double step_mm) noexcept {
  if (!(step_mm > 0.0)) return 0.0;
  const detail::feature_geometry g = detail::make_feature_geometry(f);
  const double nx = std::ceil((g.box[1] - g.box[0]) / step_mm);
  const double ny = std::ceil((g.box[3] - g.box[2]) / step_mm);
  if (!(nx * ny <= 268435456.0)) return 0.0;
  const std::int64_t ix = static_cast<std::int64_t>(nx), iy = static_cast<std::int64_t>(ny);
  double sum = 0.0;
  for (std::int64_t j = 0; j < iy; ++j) {
    const double y = g.box[2] + (static_cast<double>(j) + 0.5) * step_mm;
    double row = 0.0;
    for (std::int64_t i = 0; i < ix; ++i)
      row += detail::feature_height(g, g.box[0] + (static_cast<double>(i) + 0.5) * step_mm, y);
    sum += row;
  }
  return sum * step_mm * step_mm;
}

/// The volume of the whole adhesive of a part (the union of its features: the largest feature
/// height at each point) by the midpoint rule on a grid of `step_mm` over the union of the
/// footprints' boxes, mm^3. Equals the sum of numeric_volume_mm3 when footprints do not overlap.
/// 0 for a step <= 0, no features or more than 2^28 grid cells.
inline double numeric_part_volume_mm3(const scan_part& p, double step_mm) noexcept {
  if (!(step_mm > 0.0) || p.feature_count < 1) return 0.0;
  detail::part_geometry g;
  detail::make_part_geometry(p, g);
  double box[4] = {1e300, -1e300, 1e300, -1e300};
  for (std::int32_t i = 0; i < g.count; ++i) {
    const double* b = g.feature[static_cast<std::size_t>(i)].box;
    box[0] = std::fmin(box[0], b[0]);
    box[1] = std::fmax(box[1], b[1]);
    box[2] = std::fmin(box[2], b[2]);
    box[3] = std::fmax(box[3], b[3]);
  }
  const double nx = std::ceil((box[1] - box[0]) / step_mm);
  const double ny = std::ceil((box[3] - box[2]) / step_mm);
  if (!(nx * ny <= 268435456.0)) return 0.0;
  const std::int64_t ix = static_cast<std::int64_t>(nx), iy = static_cast<std::int64_t>(ny);
  double sum = 0.0;
  std::int32_t which = -1;
  for (std::int64_t j = 0; j < iy; ++j) {
    const double y = box[2] + (static_cast<double>(j) + 0.5) * step_mm;
    double row = 0.0;
    for (std::int64_t i = 0; i < ix; ++i)
      row += detail::features_height(g, box[0] + (static_cast<double>(i) + 0.5) * step_mm, y, which);
    sum += row;
  }
  return sum * step_mm * step_mm;
}

/// The box (part frame, mm) that holds every feature's footprint: x_min, x_max, y_min, y_max.
/// All zero for a part without features.
inline void features_box_mm(const scan_part& p, double box[4]) noexcept {
  box[0] = box[1] = box[2] = box[3] = 0.0;
  for (std::int32_t i = 0; i < p.feature_count && i < max_scan_features; ++i) {
    const detail::feature_geometry g = detail::make_feature_geometry(p.features[static_cast<std::size_t>(i)]);
    if (i == 0) {
      for (int k = 0; k < 4; ++k) box[k] = g.box[k];
    } else {
      box[0] = std::fmin(box[0], g.box[0]);
      box[1] = std::fmax(box[1], g.box[1]);
      box[2] = std::fmin(box[2], g.box[2]);
      box[3] = std::fmax(box[3], g.box[3]);
    }
  }
}

// ---- Ready-made parts, sized for default_calib_scene() (the laser line sees part X of
// about -8..84 mm at Z = 0; every part here lies within X 20..58). Volumes are of the order of
// the specimens of Tables 4 and 5 (10..35 mm^3). The substrate is tilted by 0.3 degrees about
// an axis at 30 degrees to Y (slope_x = tan(0.3 deg) cos 30, slope_y = tan(0.3 deg) sin 30)
// and lies 0.5 mm above the platform. Beads and dots are transparent with surface gain 0.8.

/// The substrate of the ready-made parts (see above).
inline scan_substrate ready_made_substrate() noexcept {
  const double t = std::tan(0.3 * detail::scan_pi / 180.0);
  scan_substrate s;
  s.slope_x = t * std::cos(30.0 * detail::scan_pi / 180.0);
  s.slope_y = t * std::sin(30.0 * detail::scan_pi / 180.0);
  s.z0_mm = 0.5;
  return s;
}

namespace detail {
inline scan_feature adhesive(double width_mm, double height_mm, double x_mm, double y_mm, double heading_rad) noexcept {
  scan_feature f;
  f.width_mm = width_mm;
  f.height_mm = height_mm;
  f.start_x_mm = x_mm;
  f.start_y_mm = y_mm;
  f.heading_rad = heading_rad;
  f.transparent = true;
  f.surface_gain = 0.8;
  return f;
}
}  // namespace detail

/// A straight bead (Table 4): width 1.8 mm, height 0.7 mm, 25.6 mm long from part (30, 4) to
/// (46, 24), rounded ends. True volume 24.99 mm^3.
inline scan_part make_straight_bead_part() noexcept {
  scan_part p;
  p.substrate = ready_made_substrate();
  scan_feature f = detail::adhesive(1.8, 0.7, 30.0, 4.0, std::atan2(20.0, 16.0));
  f.piece_count = 1;
  f.pieces[0] = bead_piece{std::hypot(16.0, 20.0), 0.0};
  (void)p.try_add(f);
  return p;
}

/// A curvilinear bead (Table 5 a-c): an S of two quarter circles of radius 8 mm (right turn,
/// then left turn) from part (28, 4) heading +Y to (44, 20) heading +Y; width 1.6 mm, height
/// 0.6 mm, rounded ends. True volume 18.49 mm^3.
inline scan_part make_curved_bead_part() noexcept {
  scan_part p;
  p.substrate = ready_made_substrate();
  scan_feature f = detail::adhesive(1.6, 0.6, 28.0, 4.0, 0.5 * detail::scan_pi);
  f.piece_count = 2;
  f.pieces[0] = bead_piece{8.0 * 0.5 * detail::scan_pi, -1.0 / 8.0};
  f.pieces[1] = bead_piece{8.0 * 0.5 * detail::scan_pi, 1.0 / 8.0};
  (void)p.try_add(f);
  return p;
}

/// An annular bead (Table 5 d-f): a ring of radius 6 mm about part (38, 12), width 1.4 mm,
/// height 0.5 mm. True volume 2 pi 6 A = 19.28 mm^3 (Pappus).
inline scan_part make_annular_bead_part() noexcept {
  scan_part p;
  p.substrate = ready_made_substrate();
  // Start at the bottom of the ring heading +X, one full left turn.
  scan_feature f = detail::adhesive(1.4, 0.5, 38.0, 6.0, 0.0);
  f.piece_count = 1;
  f.pieces[0] = bead_piece{2.0 * detail::scan_pi * 6.0, 1.0 / 6.0};
  f.closed = true;
  (void)p.try_add(f);
  return p;
}

/// Five dots (spherical caps) across the line: base diameters 1.6, 2.0, 2.4, 3.0, 2.4 mm,
/// heights 0.4, 0.7, 1.2 (a hemisphere), 1.0, 0.6 mm, at part X 24, 31, 38, 45, 52 and
/// Y 6, 8, 10, 8, 6. True volumes 0.436, 1.279, 3.619, 4.058, 1.470 mm^3 (10.86 in all).
inline scan_part make_dots_part() noexcept {
  scan_part p;
  p.substrate = ready_made_substrate();
  const double d[5] = {1.6, 2.0, 2.4, 3.0, 2.4};
  const double h[5] = {0.4, 0.7, 1.2, 1.0, 0.6};
  const double x[5] = {24.0, 31.0, 38.0, 45.0, 52.0};
  const double y[5] = {6.0, 8.0, 10.0, 8.0, 6.0};
  for (int i = 0; i < 5; ++i) (void)p.try_add(detail::adhesive(d[i], h[i], x[i], y[i], 0.0));
  return p;
}

/// The ready-made parts by name.
enum class scan_part_kind : std::uint8_t { straight, curved, annular, dots };

/// "straight", "curved", "annular", "dots".
constexpr const char* to_string(scan_part_kind k) noexcept {
  switch (k) {
    case scan_part_kind::straight: return "straight";
    case scan_part_kind::curved: return "curved";
    case scan_part_kind::annular: return "annular";
    case scan_part_kind::dots: return "dots";
  }
  return "unknown";
}

/// The part named `name` (to_string's names) into `out`: ok, or invalid_argument (out
/// unchanged) for any other text or null.
constexpr status part_kind_from_string(const char* name, scan_part_kind& out) noexcept {
  return enum_from_string(name, scan_part_kind::dots, out) ? status::ok : status::invalid_argument;
}

/// The ready-made part of that kind.
inline scan_part make_part(scan_part_kind k) noexcept {
  switch (k) {
    case scan_part_kind::straight: return make_straight_bead_part();
    case scan_part_kind::curved: return make_curved_bead_part();
    case scan_part_kind::annular: return make_annular_bead_part();
    case scan_part_kind::dots: return make_dots_part();
  }
  return make_straight_bead_part();
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SCAN_PART_HPP
