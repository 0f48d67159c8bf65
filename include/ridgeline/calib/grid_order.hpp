// ridgeline: the order of a dot grid: detected dot centres (a table of image points, in any
// order, with some missing and some strays) -> the board's (row, col) of each.
//
// A seed dot with two grid steps (two pairs of opposite neighbours among its six nearest, the
// most orthogonal pair) gives the two grid directions; a homography from grid to image,
// refitted after each ring (least squares with h33 = 1, solved with Eigen), predicts the next
// ring of dots, corrected by the residual of the placed neighbours (the lens distortion the
// homography leaves), which are matched within match_tolerance of the local spacing. The steps
// found are a basis of the dot lattice but, under strong tilt and perspective, not always the
// board's own axes (a sheared basis such as a and a - b); when the grid grown fits the board
// neither way round, a shear of the basis whose extent is exactly the board's is taken
// instead. This holds for tilts of 45 degrees and more in any direction (foreshortening 0.7
// plus perspective convergence).
//
// Index convention (the board has no orientation marker): col increases along the grid
// direction closest to image +u; with rows_up (the default) row increases along the other
// direction, towards -v: that is how a camera sees the FRONT of a board whose X (cols) and
// Y (rows) axes with its normal form a right-handed frame, as calib/types.hpp defines it, so
// (row, col) are the board's own indices. Col 0 is the leftmost column, row 0 the bottom row.
// rows_up = false numbers rows downwards (a mirrored board frame). Without any_turn the
// board's X axis must be within +-45 degrees of image +u (a board turned by 180 degrees is
// labelled from the other corner); a grid that fits the board only with rows and columns
// swapped is grid_turned, not relabelled. With any_turn any in-plane angle works and the
// labelling stays right-handed (calib/board_detect.hpp's header comment says which corner
// becomes the origin). Without a marker the origin is fixed only by the grid's extent: every
// row and every column of the board must hold at least one point, else grid_incomplete.
//
// The points are the caller's (dot_candidate: board_detector's candidates, or any table);
// the orderer writes their relative indices and keeps the labelling. Double precision
// (calibration runs off the real-time path); no heap: the orderer's tables are sized by
// MaxDots (about 5 MaxDots + 100 bytes).
#ifndef RIDGELINE_CALIB_GRID_ORDER_HPP
#define RIDGELINE_CALIB_GRID_ORDER_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ridgeline/calib/types.hpp"

namespace ridgeline::calib {

/// Why an ordering failed (grid_order_result::error); none on success. board_detector reports
/// each under the board_error of the same name, with status not_found (invalid_argument:
/// status invalid_argument).
enum class grid_order_error : std::uint8_t {
  none = 0,
  invalid_argument,  ///< board < 3 x 3 or > MaxDots cells, more than MaxDots points, null points,
                     ///< match_tolerance outside 0.05..0.45
  too_few_dots,      ///< fewer than 5 points
  collinear_dots,    ///< no seed, and the points lie on one line
  no_seed_cell,      ///< no point has two grid steps (opposite neighbour pairs)
  grid_incomplete,   ///< a whole row or column is missing: the origin is unknown
  grid_too_large,    ///< more rows or columns than the board has, either way round
  grid_turned,       ///< without any_turn: the grid fits the board only with rows and columns swapped
};

/// Parameters of the ordering (board_detect_config holds the same three).
struct grid_order_config {
  double match_tolerance = 0.3;  ///< grid match radius, fraction of the local spacing, 0.05..0.45
  bool rows_up = true;           ///< row index increases towards -v (see the header comment)
  bool any_turn = false;         ///< the board may appear at any in-plane angle (see above)
};

/// A dot-like blob (or any point of a table) before grid ordering, with what the ordering
/// found for it.
struct dot_candidate {
  double u_px = 0.0;
  double v_px = 0.0;
  std::int32_t area_px = 0;
  /// Grid index relative to the seed along its two steps (when assigned). Under strong tilt
  /// these steps can be a sheared basis of the lattice (see the header comment), so (i, j)
  /// need not be the board's axes; grid_orderer::board_index gives the board's (row, col).
  std::int32_t i = 0;
  std::int32_t j = 0;
  bool assigned = false;
};

/// The outcome of one ordering.
struct grid_order_result {
  grid_order_error error = grid_order_error::none;
  /// The extent of the grid found, before any relabelling: grid_cols along the grid direction
  /// nearest image +u, grid_rows along the other. Set once a grid has grown (on success and
  /// for grid_incomplete, grid_too_large and grid_turned), else 0.
  std::int32_t grid_cols = 0;
  std::int32_t grid_rows = 0;
  std::int32_t assigned = 0;  ///< points placed on the grid (also on failure, as far as it got)
  bool turned = false;        ///< any_turn: the grid was relabelled as turned by 90 degrees
  constexpr bool ok() const noexcept { return error == grid_order_error::none; }
};

/// Orders tables of up to MaxDots points on boards of up to MaxDots cells.
template <std::size_t MaxDots = 512>
class grid_orderer {
  static_assert(MaxDots >= 9 && MaxDots <= 8192,
                "grid_orderer needs MaxDots between 9 (a 3 x 3 board) and 8192.");

 public:
  /// Orders points[0 .. n) on `board`: sets each point's assigned, i and j (assigned false,
  /// i = j = 0 for a point that fits no grid position), and on success keeps the labelling
  /// for board_index() and write_dots(). u_px, v_px and area_px are left as they are. On
  /// failure the error says why (see grid_order_error), and grid_cols x grid_rows is the
  /// extent found where a grid had grown.
  grid_order_result order(dot_candidate* points, std::size_t n, const dot_grid_board& board,
                          const grid_order_config& cfg) noexcept {
    grid_order_result res;
    valid_ = false;
    if (points == nullptr || n > MaxDots || board.rows < 3 || board.cols < 3 ||
        static_cast<std::size_t>(board.rows) * static_cast<std::size_t>(board.cols) > MaxDots ||
        !(cfg.match_tolerance >= 0.05 && cfg.match_tolerance <= 0.45)) {
      res.error = grid_order_error::invalid_argument;
      return res;
    }
    cand_ = points;
    n_ = n;
    for (std::size_t k = 0; k < n; ++k) {
      cand_[k].assigned = false;
      cand_[k].i = 0;
      cand_[k].j = 0;
    }
    res.error = order_grid(board, cfg, res);
    for (std::size_t k = 0; k < n; ++k) res.assigned += cand_[k].assigned ? 1 : 0;
    valid_ = res.ok();
    rows_ = board.rows;
    cols_ = board.cols;
    return res;
  }

  /// The board (row, col) of an assigned point under the labelling of the last successful
  /// order(); false (row and col untouched) for an unassigned point or without one.
  bool board_index(const dot_candidate& c, std::int32_t& row, std::int32_t& col) const noexcept {
    if (!valid_ || !c.assigned) return false;
    col = label_.l[0][0] * c.i + label_.l[0][1] * c.j + label_.col0;
    row = label_.l[1][0] * c.i + label_.l[1][1] * c.j + label_.row0;
    return true;
  }

  /// Writes the points placed by the last successful order() (the same points[0 .. n)) as
  /// board dots sorted by row then col to out[0 .. found) and returns found; 0 without a
  /// successful ordering, or when out_capacity < rows * cols.
  std::size_t write_dots(const dot_candidate* points, std::size_t n, board_dot* out,
                         std::size_t out_capacity) noexcept {
    const std::int32_t cells = rows_ * cols_;
    if (!valid_ || points == nullptr || out == nullptr || n > MaxDots ||
        out_capacity < static_cast<std::size_t>(cells))
      return 0;
    for (std::int32_t q = 0; q < cells; ++q) slot_[q] = -1;
    for (std::size_t k = 0; k < n; ++k) {
      std::int32_t row = 0, col = 0;
      if (!board_index(points[k], row, col)) continue;
      slot_[row * cols_ + col] = static_cast<std::int32_t>(k);
    }
    std::size_t found = 0;
    for (std::int32_t q = 0; q < cells; ++q) {
      const std::int32_t k = slot_[q];
      if (k < 0) continue;
      out[found++] = board_dot{static_cast<std::int16_t>(q / cols_), static_cast<std::int16_t>(q % cols_),
                               points[k].u_px, points[k].v_px};
    }
    return found;
  }

 private:
  // A homography from relative grid (i, j) to image, in image coordinates relative to
  // (ou, ov) and divided by `scale`.
  struct grid_map {
    double h[8] = {1, 0, 0, 0, 1, 0, 0, 0};
    double ou = 0.0, ov = 0.0, scale = 1.0;
    // false where the denominator is not positive: w = 1 at the seed, and it keeps its sign
    // over the whole board plane in front of the camera, so a cell beyond that is no dot.
    bool predict(double i, double j, double& u, double& v) const noexcept {
      const double w = h[6] * i + h[7] * j + 1.0;
      if (!(w > 1e-6)) return false;
      u = ou + scale * (h[0] * i + h[1] * j + h[2]) / w;
      v = ov + scale * (h[3] * i + h[4] * j + h[5]) / w;
      return true;
    }
  };

  // Fits the map to every assigned candidate (least squares, h33 = 1): the 8 x 8 normal
  // equations, solved by LU with partial pivoting. false if fewer than 4 are placed or a
  // pivot is below 1e-12 (singular: the placed dots do not fix a homography).
  bool fit_map(grid_map& g) const noexcept {
    Eigen::Matrix<double, 8, 8> a = Eigen::Matrix<double, 8, 8>::Zero();
    Eigen::Matrix<double, 8, 1> rhs = Eigen::Matrix<double, 8, 1>::Zero();
    std::int32_t n = 0;
    for (std::size_t k = 0; k < n_; ++k) {
      const dot_candidate& c = cand_[k];
      if (!c.assigned) continue;
      ++n;
      const double i = c.i;
      const double j = c.j;
      const double u = (c.u_px - g.ou) / g.scale;
      const double v = (c.v_px - g.ov) / g.scale;
      const double ru[8] = {i, j, 1.0, 0.0, 0.0, 0.0, -u * i, -u * j};
      const double rv[8] = {0.0, 0.0, 0.0, i, j, 1.0, -v * i, -v * j};
      for (int r = 0; r < 8; ++r) {
        for (int q = 0; q < 8; ++q) a(r, q) += ru[r] * ru[q] + rv[r] * rv[q];
        rhs(r) += ru[r] * u + rv[r] * v;
      }
    }
    if (n < 4) return false;
    const Eigen::PartialPivLU<Eigen::Matrix<double, 8, 8>> lu(a);
    if (!(lu.matrixLU().diagonal().cwiseAbs().minCoeff() > 1e-12)) return false;
    const Eigen::Matrix<double, 8, 1> h = lu.solve(rhs);
    if (!h.allFinite()) return false;
    for (int r = 0; r < 8; ++r) g.h[r] = h(r);
    return true;
  }

  // The K nearest other candidates of k (indices, nearest first; -1 when fewer exist).
  template <int K>
  void nearest(std::size_t k, std::int32_t (&idx)[K]) const noexcept {
    double d[K];
    for (int q = 0; q < K; ++q) {
      d[q] = 1e300;
      idx[q] = -1;
    }
    for (std::size_t o = 0; o < n_; ++o) {
      if (o == k) continue;
      const double du = cand_[o].u_px - cand_[k].u_px;
      const double dv = cand_[o].v_px - cand_[k].v_px;
      double dd = du * du + dv * dv;
      std::int32_t oi = static_cast<std::int32_t>(o);
      for (int q = 0; q < K; ++q)
        if (dd < d[q]) {
          const double td = d[q];
          const std::int32_t ti = idx[q];
          d[q] = dd;
          idx[q] = oi;
          dd = td;
          oi = ti;
        }
    }
  }

  // Tries candidate s as the seed. Among its six nearest neighbours, two that are opposite
  // (e + e' shorter than 2 match_tolerance |e|) form a grid step; s is a seed when two such
  // steps, at 45..135 degrees and within 2:1 in length, exist. Of several, the most
  // orthogonal pair is taken: under a 45-degree tilt about the board's diagonal plus
  // perspective, the short diagonal a - b can be shorter than b (the four nearest are then
  // +-a and +-(a - b), a sheared basis at ~50 degrees, against ~65 for a and b). Six
  // neighbours hold b then too. A dot on the board's edge has one step only.
  bool seed_axes(std::size_t s, const grid_order_config& cfg, double (&a)[2], double (&b)[2],
                 std::int32_t (&nb)[4]) const noexcept {
    constexpr int k_near = 6;
    std::int32_t idx[k_near];
    nearest(s, idx);
    double e[k_near][2];
    double len[k_near];
    int m = 0;
    for (; m < k_near && idx[m] >= 0; ++m) {
      e[m][0] = cand_[idx[m]].u_px - cand_[s].u_px;
      e[m][1] = cand_[idx[m]].v_px - cand_[s].v_px;
      len[m] = std::sqrt(e[m][0] * e[m][0] + e[m][1] * e[m][1]);
    }
    if (m < 4) return false;
    // Opposite pairs: each neighbour with its most opposite unpaired partner.
    int pair[k_near / 2][2];
    int np = 0;
    bool used[k_near] = {};
    for (int x = 0; x < m; ++x) {
      if (used[x]) continue;
      int best = -1;
      double best_s = 2.0 * cfg.match_tolerance * len[x];
      for (int y = x + 1; y < m; ++y) {
        if (used[y]) continue;
        const double sx = e[x][0] + e[y][0];
        const double sy = e[x][1] + e[y][1];
        const double sl = std::sqrt(sx * sx + sy * sy);
        if (sl < best_s) { best_s = sl; best = y; }
      }
      if (best < 0) continue;
      used[x] = used[best] = true;
      pair[np][0] = x;
      pair[np][1] = best;
      ++np;
    }
    // The most orthogonal acceptable pair of steps (smallest |cos|).
    int pa = -1, pb = -1;
    double best_cos = 0.7;  // 45..135 degrees
    for (int p = 0; p < np; ++p)
      for (int q = p + 1; q < np; ++q) {
        const double ax = 0.5 * (e[pair[p][0]][0] - e[pair[p][1]][0]);
        const double ay = 0.5 * (e[pair[p][0]][1] - e[pair[p][1]][1]);
        const double bx = 0.5 * (e[pair[q][0]][0] - e[pair[q][1]][0]);
        const double by = 0.5 * (e[pair[q][0]][1] - e[pair[q][1]][1]);
        const double la = std::sqrt(ax * ax + ay * ay);
        const double lb = std::sqrt(bx * bx + by * by);
        if (!(la > 0.0) || !(lb > 0.0) || la > 2.0 * lb || lb > 2.0 * la) continue;
        const double c = std::fabs(ax * bx + ay * by) / (la * lb);
        if (c < best_cos) { best_cos = c; pa = p; pb = q; }
      }
    if (pa < 0) return false;
    // Mean half-differences are the two axes.
    int ia0 = pair[pa][0], ia1 = pair[pa][1], ib0 = pair[pb][0], ib1 = pair[pb][1];
    double ax[2] = {0.5 * (e[ia0][0] - e[ia1][0]), 0.5 * (e[ia0][1] - e[ia1][1])};
    double bx[2] = {0.5 * (e[ib0][0] - e[ib1][0]), 0.5 * (e[ib0][1] - e[ib1][1])};
    const double la = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1]);
    const double lb = std::sqrt(bx[0] * bx[0] + bx[1] * bx[1]);
    // Columns run along the axis closer to +u.
    if (std::fabs(bx[0]) / lb > std::fabs(ax[0]) / la) {
      const double t0 = ax[0], t1 = ax[1];
      ax[0] = bx[0]; ax[1] = bx[1];
      bx[0] = t0; bx[1] = t1;
      int t = ia0; ia0 = ib0; ib0 = t;
      t = ia1; ia1 = ib1; ib1 = t;
    }
    if (ax[0] < 0.0) {
      ax[0] = -ax[0]; ax[1] = -ax[1];
      const int t = ia0; ia0 = ia1; ia1 = t;
    }
    // Rows: towards a turned by -90 degrees on screen (up) with rows_up, else +90 (down).
    const double ref[2] = {cfg.rows_up ? ax[1] : -ax[1], cfg.rows_up ? -ax[0] : ax[0]};
    if (bx[0] * ref[0] + bx[1] * ref[1] < 0.0) {
      bx[0] = -bx[0]; bx[1] = -bx[1];
      const int t = ib0; ib0 = ib1; ib1 = t;
    }
    a[0] = ax[0]; a[1] = ax[1];
    b[0] = bx[0]; b[1] = bx[1];
    nb[0] = idx[ia0]; nb[1] = idx[ia1]; nb[2] = idx[ib0]; nb[3] = idx[ib1];  // +a, -a, +b, -b
    return true;
  }

  // Whether the centres lie on one line: the ratio of their principal std deviations < 0.05.
  // Only asked once no seed is found, to name the reason: a long thin board seen at a slant
  // (3 x 64 dots foreshortened to 0.7) has a ratio of 0.02 and is still a grid.
  bool centres_collinear(double mu, double mv) const noexcept {
    double cuu = 0.0, cvv = 0.0, cuv = 0.0;
    for (std::size_t k = 0; k < n_; ++k) {
      const double du = cand_[k].u_px - mu;
      const double dv = cand_[k].v_px - mv;
      cuu += du * du; cvv += dv * dv; cuv += du * dv;
    }
    const double ht = 0.5 * (cuu + cvv);
    const double det = cuu * cvv - cuv * cuv;
    const double disc = std::sqrt(ht * ht - det > 0.0 ? ht * ht - det : 0.0);
    return !(ht - disc > 0.0025 * (ht + disc));
  }

  // A labelling (col, row) = l (i, j) + offset of the relative indices.
  struct labelling {
    std::int32_t l[2][2] = {{1, 0}, {0, 1}};
    std::int32_t col0 = 0, row0 = 0;  // offsets: the smallest col and row become 0
    std::int32_t ncols = 0, nrows = 0;
  };

  // The extent of the assigned candidates under x.l; sets x's offsets and extent.
  void measure(labelling& x) const noexcept {
    std::int32_t cmin = 1 << 30, cmax = -(1 << 30), rmin = 1 << 30, rmax = -(1 << 30);
    for (std::size_t k = 0; k < n_; ++k) {
      if (!cand_[k].assigned) continue;
      const std::int32_t c = x.l[0][0] * cand_[k].i + x.l[0][1] * cand_[k].j;
      const std::int32_t r = x.l[1][0] * cand_[k].i + x.l[1][1] * cand_[k].j;
      cmin = c < cmin ? c : cmin;
      cmax = c > cmax ? c : cmax;
      rmin = r < rmin ? r : rmin;
      rmax = r > rmax ? r : rmax;
    }
    x.col0 = -cmin;
    x.row0 = -rmin;
    x.ncols = cmax - cmin + 1;
    x.nrows = rmax - rmin + 1;
  }

  // The labelling whose rows are the functionals f (of (i, j), det +-1), oriented as the
  // seed is: col along the one whose grid direction is nearest image +u, pointing to +u;
  // row signed so that det > 0, which keeps the handedness of (i, j).
  labelling oriented(const std::int32_t (&f)[2][2], const double (&a)[2], const double (&b)[2]) const noexcept {
    const std::int32_t det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
    // Columns of f^-1: the (i, j) steps along which one functional grows and the other stays.
    const std::int32_t inv[2][2] = {{f[1][1] * det, -f[0][1] * det}, {-f[1][0] * det, f[0][0] * det}};
    double d[2][2];
    for (int q = 0; q < 2; ++q) {
      d[q][0] = inv[0][q] * a[0] + inv[1][q] * b[0];
      d[q][1] = inv[0][q] * a[1] + inv[1][q] * b[1];
    }
    const double n0 = std::sqrt(d[0][0] * d[0][0] + d[0][1] * d[0][1]);
    const double n1 = std::sqrt(d[1][0] * d[1][0] + d[1][1] * d[1][1]);
    const int c = std::fabs(d[1][0]) * n0 > std::fabs(d[0][0]) * n1 ? 1 : 0;
    const std::int32_t sc = d[c][0] < 0.0 ? -1 : 1;
    labelling x;
    for (int q = 0; q < 2; ++q) {
      x.l[0][q] = sc * f[c][q];
      x.l[1][q] = f[1 - c][q];
    }
    if (x.l[0][0] * x.l[1][1] - x.l[0][1] * x.l[1][0] < 0)
      for (int q = 0; q < 2; ++q) x.l[1][q] = -x.l[1][q];
    measure(x);
    return x;
  }

  grid_order_error order_grid(const dot_grid_board& board, const grid_order_config& cfg,
                              grid_order_result& res) noexcept {
    const std::size_t n = n_;
    if (n < 5) return grid_order_error::too_few_dots;
    double mu = 0.0, mv = 0.0;
    for (std::size_t k = 0; k < n; ++k) { mu += cand_[k].u_px; mv += cand_[k].v_px; }
    mu /= static_cast<double>(n);
    mv /= static_cast<double>(n);

    // Seed: the candidate nearest the centre of all whose neighbours form a cross.
    std::int32_t seed = -1;
    double a[2] = {}, b[2] = {};
    std::int32_t nb[4] = {};
    for (std::size_t k = 0; k < n; ++k) tried_[k] = false;
    for (std::size_t attempt = 0; attempt < n && seed < 0; ++attempt) {
      std::int32_t best = -1;
      double best_d = 1e300;
      for (std::size_t k = 0; k < n; ++k) {
        if (tried_[k]) continue;
        const double d = (cand_[k].u_px - mu) * (cand_[k].u_px - mu) + (cand_[k].v_px - mv) * (cand_[k].v_px - mv);
        if (d < best_d) { best_d = d; best = static_cast<std::int32_t>(k); }
      }
      tried_[best] = true;
      if (seed_axes(static_cast<std::size_t>(best), cfg, a, b, nb)) seed = best;
    }
    if (seed < 0) return centres_collinear(mu, mv) ? grid_order_error::collinear_dots : grid_order_error::no_seed_cell;

    auto assign = [&](std::int32_t k, std::int32_t i, std::int32_t j) noexcept {
      cand_[k].assigned = true;
      cand_[k].i = i;
      cand_[k].j = j;
    };
    assign(seed, 0, 0);
    assign(nb[0], 1, 0);
    assign(nb[1], -1, 0);
    assign(nb[2], 0, 1);
    assign(nb[3], 0, -1);
    grid_map g;
    g.ou = cand_[seed].u_px;
    g.ov = cand_[seed].v_px;
    g.scale = std::sqrt(std::sqrt((a[0] * a[0] + a[1] * a[1]) * (b[0] * b[0] + b[1] * b[1])));
    if (!fit_map(g)) return grid_order_error::no_seed_cell;

    // Grow ring by ring (Chebyshev distance from the seed), refitting after each ring. Each
    // cell is visited once, in its ring; at ring 1 the seed's cross is already placed. The
    // rings may reach rows + cols - 2: a sheared basis (see below) spans the board so far.
    const std::int32_t max_ring = board.rows + board.cols - 2;
    for (std::int32_t ring = 1; ring <= max_ring; ++ring) {
      std::int32_t added = 0;
      for (std::int32_t j = -ring; j <= ring; ++j)
        for (std::int32_t i = -ring; i <= ring; ++i) {
          if (i > -ring && i < ring && j > -ring && j < ring) continue;  // inside the ring
          if (ring == 1 && (i == 0 || j == 0)) continue;                // the seed's cross
          double u = 0.0, v = 0.0, ua = 0.0, va = 0.0, ub = 0.0, vb = 0.0;
          if (!g.predict(i, j, u, v) || !g.predict(i + 1, j, ua, va) || !g.predict(i, j + 1, ub, vb)) continue;
          const double sa = std::sqrt((ua - u) * (ua - u) + (va - v) * (va - v));
          const double sb = std::sqrt((ub - u) * (ub - u) + (vb - v) * (vb - v));
          const double tol = cfg.match_tolerance * (sa < sb ? sa : sb);
          // Plus the mean residual of the placed neighbours: what the one homography does
          // not model (lens distortion: 0.3 spacing and more at the edge of a wide-angle
          // view with k1 = -0.35) varies slowly across the grid.
          double du = 0.0, dv = 0.0;
          std::int32_t nn = 0;
          for (std::size_t k = 0; k < n; ++k) {
            const dot_candidate& c = cand_[k];
            if (!c.assigned || c.i < i - 1 || c.i > i + 1 || c.j < j - 1 || c.j > j + 1) continue;
            double pu = 0.0, pv = 0.0;
            if (!g.predict(c.i, c.j, pu, pv)) continue;
            du += c.u_px - pu;
            dv += c.v_px - pv;
            ++nn;
          }
          if (nn > 0) {
            u += du / nn;
            v += dv / nn;
          }
          std::int32_t best = -1;
          double best_d = tol * tol;
          for (std::size_t k = 0; k < n; ++k) {
            if (cand_[k].assigned) continue;
            const double d = (cand_[k].u_px - u) * (cand_[k].u_px - u) + (cand_[k].v_px - v) * (cand_[k].v_px - v);
            if (d < best_d) { best_d = d; best = static_cast<std::int32_t>(k); }
          }
          if (best >= 0) {
            assign(best, i, j);
            ++added;
          }
        }
      // A ring without a dot: the board (convex, its dots 8-connected in any basis the seed
      // can have) ends inside the previous ring.
      if (added == 0) break;
      (void)fit_map(g);
    }

    // The labelling: the seed's axes, or when the grid grown with them fits the board
    // neither way round, a shear of them whose extent is exactly the board's. A seed's steps
    // are a basis of the dot lattice, but not always the board's own axes (see seed_axes):
    // with (a, a - b) the board appears as a parallelogram, too wide in (i, j).
    const std::int32_t identity[2][2] = {{1, 0}, {0, 1}};
    labelling x = oriented(identity, a, b);
    auto fits = [&](const labelling& y, bool turned) noexcept {
      return turned ? y.ncols <= board.rows && y.nrows <= board.cols : y.ncols <= board.cols && y.nrows <= board.rows;
    };
    auto exact = [&](const labelling& y, bool turned) noexcept {
      return turned ? y.ncols == board.rows && y.nrows == board.cols : y.ncols == board.cols && y.nrows == board.rows;
    };
    if (!fits(x, false) && !fits(x, true)) {
      const std::int32_t shears[4][2][2] = {{{1, 0}, {1, 1}}, {{1, 0}, {1, -1}}, {{1, 1}, {0, 1}}, {{1, -1}, {0, 1}}};
      for (const auto& f : shears) {
        const labelling y = oriented(f, a, b);
        if (exact(y, false) || exact(y, true)) {
          x = y;
          break;
        }
      }
    }
    res.grid_cols = x.ncols;
    res.grid_rows = x.nrows;
    turned_ = false;
    if (exact(x, false)) {
      // The board as seen.
    } else if (exact(x, true)) {
      // A non-square board whose row axis is nearest +u. Turned by 90 degrees:
      // (col, row) = (row', -col') + const, a rotation, so the handedness is kept.
      if (!cfg.any_turn) return grid_order_error::grid_turned;
      turned_ = true;
    } else if (fits(x, false) || (fits(x, true) && cfg.any_turn)) {
      return grid_order_error::grid_incomplete;
    } else {
      return fits(x, true) ? grid_order_error::grid_turned : grid_order_error::grid_too_large;
    }
    if (turned_) {
      labelling t;
      for (int q = 0; q < 2; ++q) {
        t.l[0][q] = x.l[1][q];
        t.l[1][q] = -x.l[0][q];
      }
      measure(t);
      x = t;
    }
    res.turned = turned_;
    label_ = x;
    return grid_order_error::none;
  }

  dot_candidate* cand_ = nullptr;  // the points of the current order() call
  std::size_t n_ = 0;
  bool tried_[MaxDots] = {};       // seed search: points already tried
  std::int32_t slot_[MaxDots] = {};  // write_dots: board index row * cols + col -> point or -1
  labelling label_{};              // of the last successful ordering
  std::int32_t rows_ = 0, cols_ = 0;
  bool turned_ = false;
  bool valid_ = false;             // label_ holds a successful ordering
};

}  // namespace ridgeline::calib

#endif  // RIDGELINE_CALIB_GRID_ORDER_HPP
