// ridgeline: datum plane fit (PCA, optionally robust) and rectification of a depth map to it.
//
// Paper section 4.1, Figure 12: cells of a region of interest (or randomly sampled cells of the
// platform) are fitted with a plane a x + b y + c z + d = 0 by principal component analysis,
// i.e. least squares of the orthogonal distance: the normal is the eigenvector of the smallest
// eigenvalue of the points' covariance. The robust option refits on the cells whose residual
// lies within k robust sigmas (MAD) or k RMS (sigma clipping), so what stands on the plane does
// not tilt it. Then the map is rectified so that the plane becomes Z = 0.
//
// Floating point (double) is used here: it runs once per scan, not per profile. No heap, no
// Eigen: the 3 x 3 symmetric eigen-problem is solved by cyclic Jacobi rotations below.
#ifndef RIDGELINE_DEPTH_PLANE_FIT_HPP
#define RIDGELINE_DEPTH_PLANE_FIT_HPP

#include <cmath>
#include <cstdint>
#include <limits>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"

namespace ridgeline {

/// A rectangle of cells: columns x_first_cell .. x_first_cell + width_cells - 1, rows likewise.
struct cell_rect {
  std::int32_t x_first_cell = 0;
  std::int32_t y_first_cell = 0;
  std::int32_t width_cells = 0;
  std::int32_t height_cells = 0;
};

/// The whole map as a cell_rect.
inline cell_rect whole_map(const depth_map& map) noexcept {
  return cell_rect{0, 0, map.width_cells(), map.height_cells()};
}

/// A plane nx X + ny Y + nz Z + d_um = 0 in the map's coordinates (um), with a unit normal
/// pointing up (nz > 0).
struct datum_plane {
  double nx = 0.0;
  double ny = 0.0;
  double nz = 1.0;
  double d_um = 0.0;

  /// Signed orthogonal distance of a point from the plane, um (positive above it).
  constexpr double distance_um(double x_um, double y_um, double z_um) const noexcept {
    return nx * x_um + ny * y_um + nz * z_um + d_um;
  }
  /// Z of the plane at (X, Y), um.
  constexpr double z_at_um(double x_um, double y_um) const noexcept {
    return -(nx * x_um + ny * y_um + d_um) / nz;
  }
  /// Angle between the plane's normal and +Z, radians.
  double tilt_rad() const noexcept { return std::acos(nz < 1.0 ? nz : 1.0); }
};

/// How outliers (what stands on the plane, holes in it) are kept out of the fit.
enum class plane_robustness : std::uint8_t {
  none,        ///< one least-squares fit over every valid cell
  /// Refit on cells with |residual| <= k * RMS of the previous fit's inliers. Cheap, but an
  /// object covering more than ~10 % of the region pulls the first fit so far that its residuals
  /// stay within k RMS: use mad then.
  sigma_clip,
  /// Refit on cells with |residual - median| <= k * 1.4826 * MAD (median absolute deviation,
  /// scaled to a Gaussian sigma). Works while the plane holds more than half of the cells.
  mad,
};

struct plane_fit_config {
  plane_robustness robust = plane_robustness::mad;
  double k = 3.0;               ///< rejection threshold in (robust) sigmas; > 0
  double min_reject_um = 2.0;   ///< the threshold is never below this (a perfect plane has MAD 0)
  int max_iterations = 10;      ///< robust refits at most; >= 1
  std::int64_t min_cells = 3;   ///< fewer valid (inlier) cells than this: not_found; >= 3
  /// Robust fits over a ROI of more than 2 x this many cells iterate on a regular lattice of at
  /// most this many of its cells (every s-th column of every s-th row), and only the last fit,
  /// with the lattice's last inlier rule, runs over every valid cell (one pass, sums about the
  /// lattice plane): the cost is ~one pass over the ROI instead of ~9 per iteration. The plane
  /// then differs from the fit that iterates over every cell by the lattice's sampling of the
  /// median and MAD: on maps of 10^5 to 2 x 10^6 cells (tilted datum, noise, holes, a bead or
  /// dots) by < 0.03 um in height anywhere on the map, so < 3 % of the rectified heights differ,
  /// by 1 um (their rounding), and rim volumes by < 6e-4 relative, a region's cell count by a
  /// cell at the threshold (benchmarks/measure/analysis.cpp; tests/depth/plane_fit_test.cpp).
  /// 0: iterate over every cell (the fit of the definition). fit_datum_plane_sampled ignores it.
  std::uint32_t lattice_cells = 4096;
};

struct plane_fit_result {
  datum_plane plane{};
  double rms_residual_um = 0.0;     ///< RMS orthogonal distance of the used cells
  std::int64_t used_cells = 0;      ///< cells in the final fit (inliers)
  std::int64_t rejected_cells = 0;  ///< valid cells rejected as outliers
  int iterations = 0;               ///< fits made (1 without robustness; on a lattice: its fits plus the final one)
  std::int64_t lattice_cells = 0;   ///< valid cells of the lattice the robust fits iterated on (0: every cell)
};

namespace detail {

/// Eigen-decomposition of a symmetric 3 x 3 matrix by cyclic Jacobi rotations: on return
/// values[k] are the eigenvalues in ascending order and vectors[.][k] the unit eigenvector of
/// values[k]. Returns false for non-finite input or no convergence in 50 sweeps (Jacobi
/// converges quadratically; 3 x 3 needs < 10 sweeps).
inline bool sym3_eigen_jacobi(const double a_in[3][3], double values[3], double vectors[3][3]) noexcept {
  double a[3][3];
  double scale = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      a[i][j] = 0.5 * (a_in[i][j] + a_in[j][i]);
      vectors[i][j] = i == j ? 1.0 : 0.0;
      scale += a[i][j] * a[i][j];
    }
  if (!std::isfinite(scale)) return false;
  bool converged = false;
  for (int sweep = 0; sweep < 50 && !converged; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (off <= 1e-30 * scale || off == 0.0) {
      converged = true;
      break;
    }
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        const double apq = a[p][q];
        if (apq == 0.0) continue;
        // Rotation angle that zeroes a[p][q] (Golub & Van Loan, symmetric Schur 2 x 2).
        const double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
        const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0);
        const double s = t * c;
        for (int k = 0; k < 3; ++k) {  // A <- A J (columns p, q)
          const double akp = a[k][p];
          const double akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {  // A <- J^T A (rows p, q)
          const double apk = a[p][k];
          const double aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 3; ++k) {  // V <- V J
          const double vkp = vectors[k][p];
          const double vkq = vectors[k][q];
          vectors[k][p] = c * vkp - s * vkq;
          vectors[k][q] = s * vkp + c * vkq;
        }
      }
  }
  if (!converged) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (!(off <= 1e-24 * scale)) return false;
  }
  for (int k = 0; k < 3; ++k) values[k] = a[k][k];
  // Sort ascending (3 elements: insertion sort), moving the eigenvector columns along.
  for (int i = 1; i < 3; ++i)
    for (int j = i; j > 0 && values[j] < values[j - 1]; --j) {
      const double tv = values[j];
      values[j] = values[j - 1];
      values[j - 1] = tv;
      for (int k = 0; k < 3; ++k) {
        const double tc = vectors[k][j];
        vectors[k][j] = vectors[k][j - 1];
        vectors[k][j - 1] = tc;
      }
    }
  return true;
}

/// A small deterministic generator (xorshift32) for the sampled fit: the same seed gives the
/// same cells on every platform.
struct xorshift32 {
  std::uint32_t state;
  constexpr explicit xorshift32(std::uint32_t seed) noexcept : state(seed != 0 ? seed : 0x9e3779b9u) {}
  constexpr std::uint32_t next() noexcept {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
  }
  /// Uniform in [0, n) for n > 0 (multiply-shift; bias < n / 2^32).
  constexpr std::uint32_t below(std::uint32_t n) noexcept {
    return static_cast<std::uint32_t>((static_cast<std::uint64_t>(next()) * n) >> 32);
  }
};

// The cells a fit visits: every valid cell of the ROI, or `samples` valid cells drawn
// pseudo-randomly from it (the same ones on every pass, by re-seeding). f(x_um, y_um, z_um).
struct fit_cells {
  const depth_map* map;
  cell_rect roi;
  bool sampled;
  std::uint32_t samples;
  std::uint32_t seed;
  std::int32_t stride = 1;  ///< not sampled: every stride-th cell of every stride-th row, from stride / 2

  template <typename F>
  void for_each(F&& f) const noexcept {
    if (!sampled) {
      const std::int32_t s = stride, o = stride / 2;
      for (std::int32_t j = roi.y_first_cell + o; j < roi.y_first_cell + roi.height_cells; j += s) {
        const std::int32_t* row = map->row_ptr(j);
        const double y = static_cast<double>(map->cell_y_um(j));
        for (std::int32_t i = roi.x_first_cell + o; i < roi.x_first_cell + roi.width_cells; i += s)
          if (row[i] != depth_invalid_um) f(static_cast<double>(map->cell_x_um(i)), y, static_cast<double>(row[i]));
      }
      return;
    }
    // Draws with replacement; invalid cells are redrawn, up to 16 draws per wanted sample, so
    // a mostly empty ROI ends instead of looping (fewer samples are then used).
    xorshift32 rng(seed);
    std::uint32_t found = 0;
    const std::uint64_t max_draws = static_cast<std::uint64_t>(samples) * 16u;
    for (std::uint64_t draw = 0; draw < max_draws && found < samples; ++draw) {
      const std::int32_t i = roi.x_first_cell + static_cast<std::int32_t>(rng.below(static_cast<std::uint32_t>(roi.width_cells)));
      const std::int32_t j = roi.y_first_cell + static_cast<std::int32_t>(rng.below(static_cast<std::uint32_t>(roi.height_cells)));
      const std::int32_t z = map->at(i, j);
      if (z == depth_invalid_um) continue;
      ++found;
      f(static_cast<double>(map->cell_x_um(i)), static_cast<double>(map->cell_y_um(j)), static_cast<double>(z));
    }
  }
};

// Which cells are inliers: all (first fit), or |distance - centre| <= threshold.
struct inlier_rule {
  bool all = true;
  datum_plane plane{};
  double centre_um = 0.0;
  double threshold_um = 0.0;
  constexpr bool operator()(double x, double y, double z) const noexcept {
    if (all) return true;
    const double r = plane.distance_um(x, y, z) - centre_um;
    return r <= threshold_um && r >= -threshold_um;
  }
};

// The plane through the mean (mx, my, mz) of n cells with covariance c (sums of centred
// products). numeric_failure for collinear cells or a vertical plane.
inline status plane_from_moments(double mx, double my, double mz, const double c_in[3][3], std::int64_t n,
                                 plane_fit_result& out) noexcept {
  double c[3][3];
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s) c[r][s] = r <= s ? c_in[r][s] : c_in[s][r];
  double values[3];
  double vectors[3][3];
  if (!sym3_eigen_jacobi(c, values, vectors)) return status::numeric_failure;
  // The cells must span a plane: the middle eigenvalue (spread along the second axis) must not
  // vanish against the largest.
  if (!(values[1] > 1e-12 * values[2])) return status::numeric_failure;
  double nx = vectors[0][0], ny = vectors[1][0], nz = vectors[2][0];
  const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
  nx /= len;
  ny /= len;
  nz /= len;
  if (nz < 0.0) {
    nx = -nx;
    ny = -ny;
    nz = -nz;
  }
  if (nz < 1e-6) return status::numeric_failure;  // a vertical plane is no datum for a height map
  out.plane = datum_plane{nx, ny, nz, -(nx * mx + ny * my + nz * mz)};
  // The smallest eigenvalue is the sum of squared orthogonal distances.
  const double ssq = values[0] > 0.0 ? values[0] : 0.0;
  out.rms_residual_um = std::sqrt(ssq / static_cast<double>(n));
  out.used_cells = n;
  return status::ok;
}

// One PCA fit over the inliers. Two passes (mean, then centred covariance) so that absolute
// coordinates of metres in um lose no precision. Returns not_found below min_cells,
// numeric_failure for collinear cells or a vertical plane.
inline status pca_fit(const fit_cells& cells, const inlier_rule& in, std::int64_t min_cells,
                      plane_fit_result& out) noexcept {
  std::int64_t n = 0;
  double sx = 0.0, sy = 0.0, sz = 0.0;
  cells.for_each([&](double x, double y, double z) {
    if (!in(x, y, z)) return;
    ++n;
    sx += x;
    sy += y;
    sz += z;
  });
  if (n < min_cells || n < 3) return status::not_found;
  const double mx = sx / static_cast<double>(n);
  const double my = sy / static_cast<double>(n);
  const double mz = sz / static_cast<double>(n);
  double c[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  cells.for_each([&](double x, double y, double z) {
    if (!in(x, y, z)) return;
    const double u[3] = {x - mx, y - my, z - mz};
    for (int r = 0; r < 3; ++r)
      for (int s = r; s < 3; ++s) c[r][s] += u[r] * u[s];
  });
  return plane_from_moments(mx, my, mz, c, n, out);
}

// pca_fit in one pass: the sums are taken about a reference point (rx, ry, rz) close to the
// inliers' mean (the lattice fit's), then moved to the mean (C = S - n d d^T, d the mean
// offset; with d small against the spread, nothing cancels). valid_cells counts every valid
// cell visited.
inline status pca_fit_one_pass(const fit_cells& cells, const inlier_rule& in, double rx, double ry, double rz,
                               std::int64_t min_cells, plane_fit_result& out, std::int64_t& valid_cells) noexcept {
  std::int64_t n = 0, visited = 0;
  double s1[3] = {0, 0, 0};
  double s2[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  cells.for_each([&](double x, double y, double z) {
    ++visited;
    if (!in(x, y, z)) return;
    ++n;
    const double u[3] = {x - rx, y - ry, z - rz};
    for (int r = 0; r < 3; ++r) {
      s1[r] += u[r];
      for (int s = r; s < 3; ++s) s2[r][s] += u[r] * u[s];
    }
  });
  valid_cells = visited;
  if (n < min_cells || n < 3) return status::not_found;
  const double nd = static_cast<double>(n);
  const double d[3] = {s1[0] / nd, s1[1] / nd, s1[2] / nd};
  double c[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (int r = 0; r < 3; ++r)
    for (int s = r; s < 3; ++s) c[r][s] = s2[r][s] - nd * d[r] * d[s];
  return plane_from_moments(rx + d[0], ry + d[1], rz + d[2], c, n, out);
}

// The value v with at least half of the visited residuals (r(x,y,z), filtered by nothing) at or
// below it, by bisection on the value: no storage beyond a fixed table, at most 60 halvings
// (until hi - lo <= 1e-4). The halvings are replayed in blocks of median_levels: one pass
// counts the residuals into the 2^median_levels leaves of the complete tree of the next
// median_levels midpoints (each computed as 0.5 * (lo + hi), exactly as the halving will), and
// the halvings then read the counts at or below each midpoint from the prefix sums. So the
// result is bit for bit that of one counting pass per halving, in about a tenth of the passes.
// lo/hi bound the residuals.
inline constexpr int median_levels = 10;
inline constexpr int median_leaves = 1 << median_levels;

// edges[m - 1] = the midpoint of leaves [a, b) (m = (a + b) / 2) over the value range [lo, hi].
inline void median_edges(double lo, double hi, int a, int b, double* edges) noexcept {
  if (b - a < 2) return;
  const int m = (a + b) / 2;
  const double mid = 0.5 * (lo + hi);
  edges[m - 1] = mid;
  median_edges(lo, mid, a, m, edges);
  median_edges(mid, hi, m, b, edges);
}

template <typename R>
double median_by_bisection(const fit_cells& cells, R&& residual, double lo, double hi, std::int64_t n) noexcept {
  const std::int64_t half = (n + 1) / 2;
  double edges[median_leaves - 1];
  std::uint32_t counts[median_leaves];
  int it = 0;
  while (it < 60 && hi - lo > 1e-4) {
    median_edges(lo, hi, 0, median_leaves, edges);
    for (int b = 0; b < median_leaves; ++b) counts[b] = 0;
    // Leaf b holds the residuals r with edges[b - 1] < r <= edges[b] (the first and last
    // unbounded): a guess from the uniform spacing, corrected by comparisons with the edges.
    const double span = hi - lo;
    const double scale = static_cast<double>(median_leaves) / span;
    cells.for_each([&](double x, double y, double z) {
      const double r = residual(x, y, z);
      const double t = (r - lo) * scale;
      int b = t >= 0.0 ? (t < static_cast<double>(median_leaves - 1) ? static_cast<int>(t) : median_leaves - 1) : 0;
      while (b > 0 && r <= edges[b - 1]) --b;
      while (b < median_leaves - 1 && r > edges[b]) ++b;
      ++counts[b];
    });
    // The halvings of this block, replayed: below_a counts the residuals <= the lower end of
    // the current leaf range [a, e) (edges[a - 1]), so those <= a midpoint are below_a plus the
    // leaves from a up to it.
    std::int64_t below_a = 0;
    int a = 0, e = median_leaves;
    for (int level = 0; level < median_levels && it < 60 && hi - lo > 1e-4; ++level, ++it) {
      const int m = (a + e) / 2;
      const double mid = 0.5 * (lo + hi);  // == edges[m - 1]
      std::int64_t below = below_a;
      for (int b = a; b < m; ++b) below += counts[b];
      if (below >= half) {
        hi = mid;
        e = m;
      } else {
        lo = mid;
        a = m;
        below_a = below;
      }
    }
  }
  return 0.5 * (lo + hi);
}

// The fit of the definition over `cells`: a first fit over all of them, then with robustness
// refits under the rule from the previous fit until the inlier set stops changing or
// max_iterations refits were made. last_rule: the rule of the returned fit; total: the cells.
inline status robust_fit(const fit_cells& cells, const plane_fit_config& cfg, plane_fit_result& fit,
                         inlier_rule& last_rule, std::int64_t& total) noexcept {
  fit = plane_fit_result{};
  last_rule = inlier_rule{};
  status s = pca_fit(cells, last_rule, cfg.min_cells, fit);
  if (s != status::ok) return s;
  total = fit.used_cells;
  fit.iterations = 1;
  if (cfg.robust != plane_robustness::none) {
    std::int64_t previous_used = total;
    for (int it = 1; it < cfg.max_iterations + 1; ++it) {
      inlier_rule next{};
      next.all = false;
      next.plane = fit.plane;
      if (cfg.robust == plane_robustness::sigma_clip) {
        next.centre_um = 0.0;
        next.threshold_um = cfg.k * fit.rms_residual_um;
      } else {
        const datum_plane p = fit.plane;
        double lo = std::numeric_limits<double>::max();
        double hi = -lo;
        cells.for_each([&](double x, double y, double z) {
          const double r = p.distance_um(x, y, z);
          lo = r < lo ? r : lo;
          hi = r > hi ? r : hi;
        });
        const double centre = median_by_bisection(
            cells, [&](double x, double y, double z) { return p.distance_um(x, y, z); }, lo, hi, total);
        const double spread = (hi - centre) > (centre - lo) ? hi - centre : centre - lo;
        const double mad = median_by_bisection(
            cells,
            [&](double x, double y, double z) {
              const double r = p.distance_um(x, y, z) - centre;
              return r >= 0.0 ? r : -r;
            },
            0.0, spread, total);
        next.centre_um = centre;
        next.threshold_um = cfg.k * 1.4826 * mad;
      }
      if (next.threshold_um < cfg.min_reject_um) next.threshold_um = cfg.min_reject_um;
      plane_fit_result refit{};
      s = pca_fit(cells, next, cfg.min_cells, refit);
      if (s != status::ok) return s;
      refit.iterations = fit.iterations + 1;
      fit = refit;
      last_rule = next;
      if (fit.used_cells == previous_used) break;  // the inlier set stopped changing
      previous_used = fit.used_cells;
    }
  }
  fit.rejected_cells = total - fit.used_cells;
  return status::ok;
}

// The lattice stride for `cfg` over `roi`: 1 (every cell) unless a robust fit over more than
// 2 x lattice_cells cells, then the smallest s whose lattice holds at most lattice_cells cells.
inline std::int32_t lattice_stride(cell_rect roi, const plane_fit_config& cfg) noexcept {
  const std::int64_t cells = static_cast<std::int64_t>(roi.width_cells) * roi.height_cells;
  if (cfg.robust == plane_robustness::none || cfg.lattice_cells == 0 ||
      cells <= 2 * static_cast<std::int64_t>(cfg.lattice_cells))
    return 1;
  std::int32_t s = static_cast<std::int32_t>(std::sqrt(static_cast<double>(cells) / cfg.lattice_cells));
  s = s < 1 ? 1 : s;
  auto count = [&](std::int32_t st) {
    const std::int64_t nx = (roi.width_cells - st / 2 + st - 1) / st;
    const std::int64_t ny = (roi.height_cells - st / 2 + st - 1) / st;
    return nx * ny;
  };
  while (count(s) > static_cast<std::int64_t>(cfg.lattice_cells)) ++s;
  return s;
}

inline result<plane_fit_result> fit_plane_impl(const depth_map& map, cell_rect roi, bool sampled,
                                               std::uint32_t samples, std::uint32_t seed,
                                               const plane_fit_config& cfg) noexcept {
  if (roi.width_cells <= 0 || roi.height_cells <= 0 || roi.x_first_cell < 0 || roi.y_first_cell < 0 ||
      roi.x_first_cell > map.width_cells() - roi.width_cells ||
      roi.y_first_cell > map.height_cells() - roi.height_cells)
    return status::invalid_argument;
  if (!(cfg.k > 0.0) || !(cfg.min_reject_um >= 0.0) || cfg.max_iterations < 1 || cfg.min_cells < 3 ||
      (sampled && samples < 3))
    return status::invalid_argument;
  const fit_cells cells{&map, roi, sampled, samples, seed};
  plane_fit_result fit{};
  inlier_rule rule{};
  std::int64_t total = 0;
  const std::int32_t stride = sampled ? 1 : lattice_stride(roi, cfg);
  if (stride > 1) {
    // Iterate on the lattice, then one fit over every valid cell with the lattice's last rule,
    // its sums taken about the lattice plane over the ROI's centre. Should the lattice hold too
    // few cells (a mostly empty ROI), the fit iterates over every cell instead.
    fit_cells lattice = cells;
    lattice.stride = stride;
    if (robust_fit(lattice, cfg, fit, rule, total) == status::ok) {
      const double rx = 0.5 * static_cast<double>(map.cell_x_um(roi.x_first_cell) +
                                                   map.cell_x_um(roi.x_first_cell + roi.width_cells - 1));
      const double ry = 0.5 * static_cast<double>(map.cell_y_um(roi.y_first_cell) +
                                                   map.cell_y_um(roi.y_first_cell + roi.height_cells - 1));
      const double rz = fit.plane.z_at_um(rx, ry);
      plane_fit_result full{};
      std::int64_t valid = 0;
      const status s = pca_fit_one_pass(cells, rule, rx, ry, rz, cfg.min_cells, full, valid);
      if (s != status::ok) return s;
      full.iterations = fit.iterations + 1;
      full.rejected_cells = valid - full.used_cells;
      full.lattice_cells = total;
      return full;
    }
  }
  const status s = robust_fit(cells, cfg, fit, rule, total);
  if (s != status::ok) return s;
  return fit;
}

}  // namespace detail

/// Fits the datum plane to every valid cell of `roi` (cells, within the map). Returns
/// - the plane, the RMS orthogonal residual of the used cells, used and rejected counts;
/// - invalid_argument: roi empty or not inside the map, or a bad config (k <= 0,
///   max_iterations < 1, min_cells < 3);
/// - not_found: fewer than min_cells valid cells (or inliers after rejection);
/// - numeric_failure: the cells are collinear, or the plane is vertical.
/// Cost: 2 passes over the ROI per fit; the MAD option adds one pass for the residuals' range
/// and ~2 x 3 counting passes per iteration (the medians are found by bisection, replayed ten
/// halvings per pass from a 1024-leaf count table on the stack, 12 KB; no other storage). A
/// robust fit over more than 2 x cfg.lattice_cells cells iterates on a lattice of that many
/// and makes one pass over the ROI (plane_fit_config::lattice_cells says what that changes).
inline result<plane_fit_result> fit_datum_plane(const depth_map& map, cell_rect roi,
                                                const plane_fit_config& cfg = plane_fit_config{}) noexcept {
  return detail::fit_plane_impl(map, roi, false, 0, 0, cfg);
}

/// As fit_datum_plane, on `samples` (>= 3) valid cells drawn pseudo-randomly (xorshift32 from
/// `seed`, deterministic, with replacement) from `roi`: the paper's "randomly sampled regions of
/// the platform". Invalid cells are redrawn up to 16 draws per sample; with fewer than
/// min_cells found the result is not_found.
inline result<plane_fit_result> fit_datum_plane_sampled(const depth_map& map, cell_rect roi,
                                                        std::uint32_t samples, std::uint32_t seed,
                                                        const plane_fit_config& cfg = plane_fit_config{}) noexcept {
  return detail::fit_plane_impl(map, roi, true, samples, seed, cfg);
}

/// Which height the rectified map stores.
///
/// The rigid-body rectification of the paper rotates the data so that the plane becomes Z = 0.
/// Done exactly, it moves each point in X and Y too and needs a resampling onto the grid (a
/// second map and an interpolation, whose error is of the order of eq. 16's own discretisation).
/// For the small tilts of a fixtured part we keep every cell where it is and only replace its
/// height, with one of two bounded approximations (tilt theta, cos theta = nz):
enum class rectify_height : std::uint8_t {
  /// Height = signed orthogonal distance from the plane: exactly the rotated Z of the point.
  /// What is not done is the lateral move: the point should sit h sin(theta) away in X/Y, and
  /// the grid, horizontal, is a factor cos(theta) shorter than the plane along the tilt. So
  /// heights are exact, positions are off by at most h sin(theta) (1 mm at 1 degree: 17 um),
  /// areas and eq. 16 volumes are low by the factor cos(theta): relative error 1 - cos(theta)
  /// <= theta^2 / 2 (1 degree: 1.5e-4; 3 degrees: 1.4e-3).
  orthogonal_distance,
  /// Height = Z - Z_plane(X, Y) = distance / cos(theta): the vertical offset. By Cavalieri's
  /// principle the volume between plane and surface is the integral of the vertical offset over
  /// the horizontal projection, so eq. 16 volumes carry no tilt error at all; heights are high
  /// by the factor 1 / cos(theta) (relative error ~theta^2 / 2), positions are not moved.
  vertical_offset,
};

struct rectify_stats {
  std::int64_t cells_rectified = 0;  ///< valid cells rewritten
  std::int64_t cells_clamped = 0;    ///< results beyond the int32 range, clamped
  double tilt_rad = 0.0;             ///< angle of the plane to the XY plane
  double max_abs_height_um = 0.0;    ///< largest |new height|
  /// Upper bound of the lateral misplacement, max |h| sin(theta), um (orthogonal_distance).
  double max_lateral_error_um = 0.0;
};

/// Rewrites every valid cell of `map` as its height above `plane` (see rectify_height), rounded
/// to whole um (error <= 0.5 um). Invalid cells stay invalid. Returns invalid_argument (map
/// unchanged) for a plane whose normal is not unit length (to 1e-6) with nz > 0.
inline result<rectify_stats> rectify_to_plane(const depth_map& map, const datum_plane& plane,
                                              rectify_height mode = rectify_height::orthogonal_distance) noexcept {
  const double len2 = plane.nx * plane.nx + plane.ny * plane.ny + plane.nz * plane.nz;
  if (!(plane.nz > 0.0) || !(std::fabs(len2 - 1.0) < 2e-6) || !std::isfinite(plane.d_um))
    return status::invalid_argument;
  rectify_stats st{};
  st.tilt_rad = plane.tilt_rad();
  const double scale = mode == rectify_height::vertical_offset ? 1.0 / plane.nz : 1.0;
  constexpr double hi = static_cast<double>(std::numeric_limits<std::int32_t>::max());
  constexpr double lo = static_cast<double>(depth_invalid_um + 1);
  for (std::int32_t j = 0; j < map.height_cells(); ++j) {
    std::int32_t* row = map.row_ptr(j);
    const double y = static_cast<double>(map.cell_y_um(j));
    for (std::int32_t i = 0; i < map.width_cells(); ++i) {
      if (row[i] == depth_invalid_um) continue;
      const double h = scale * plane.distance_um(static_cast<double>(map.cell_x_um(i)), y, static_cast<double>(row[i]));
      const double r = std::floor(h + 0.5);
      if (r > hi || r < lo) {
        ++st.cells_clamped;
        row[i] = r > hi ? std::numeric_limits<std::int32_t>::max() : depth_invalid_um + 1;
      } else {
        row[i] = static_cast<std::int32_t>(r);
      }
      const double a = std::fabs(h);
      if (a > st.max_abs_height_um) st.max_abs_height_um = a;
      ++st.cells_rectified;
    }
  }
  st.max_lateral_error_um = st.max_abs_height_um * std::sin(st.tilt_rad);
  return st;
}

}  // namespace ridgeline

#endif  // RIDGELINE_DEPTH_PLANE_FIT_HPP
