#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/depth/plane_fit.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline_test_plane_fit {

using namespace ridgeline;

struct map_store {
  std::vector<std::int32_t> cells;
  depth_map map;
  map_store(std::int32_t w, std::int32_t h, std::int32_t dx, std::int32_t dy)
      : cells(static_cast<std::size_t>(w) * h, depth_invalid_um) {
    map = depth_map::create(cells.data(), w, h, w, dx, dy, 0, 0).value();
  }
};

// z = z0 + sx x + sy y, rounded to whole um.
void tilted(const depth_map& m, double z0, double sx, double sy) {
  for (std::int32_t j = 0; j < m.height_cells(); ++j)
    for (std::int32_t i = 0; i < m.width_cells(); ++i)
      m.ref(i, j) = static_cast<std::int32_t>(std::lround(z0 + sx * m.cell_x_um(i) + sy * m.cell_y_um(j)));
}

bool within(double a, double b, double tol) { return std::fabs(a - b) <= tol; }

// The unit normal (pointing up) of z = z0 + sx x + sy y.
void expected_normal(double sx, double sy, double n[3]) {
  const double len = std::sqrt(sx * sx + sy * sy + 1.0);
  n[0] = -sx / len;
  n[1] = -sy / len;
  n[2] = 1.0 / len;
}

TEST_CASE("plane fit: Jacobi eigen-solver on a known symmetric matrix") {
  // A = Q diag(1, 4, 9) Q^T with Q a rotation about (1, 1, 1).
  const double c = std::cos(0.7), s = std::sin(0.7), k = 1.0 / 3.0;
  const double q[3][3] = {{c + k * (1 - c), k * (1 - c) - s / std::sqrt(3.0), k * (1 - c) + s / std::sqrt(3.0)},
                          {k * (1 - c) + s / std::sqrt(3.0), c + k * (1 - c), k * (1 - c) - s / std::sqrt(3.0)},
                          {k * (1 - c) - s / std::sqrt(3.0), k * (1 - c) + s / std::sqrt(3.0), c + k * (1 - c)}};
  const double d[3] = {9.0, 1.0, 4.0};
  double a[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      a[i][j] = 0.0;
      for (int m = 0; m < 3; ++m) a[i][j] += q[i][m] * d[m] * q[j][m];
    }
  double values[3], vectors[3][3];
  REQUIRE(detail::sym3_eigen_jacobi(a, values, vectors));
  CHECK(values[0] == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(values[1] == doctest::Approx(4.0).epsilon(1e-12));
  CHECK(values[2] == doctest::Approx(9.0).epsilon(1e-12));
  // Eigenvector of 1 is column 1 of Q (up to sign).
  const double dot = vectors[0][0] * q[0][1] + vectors[1][0] * q[1][1] + vectors[2][0] * q[2][1];
  CHECK(std::fabs(dot) == doctest::Approx(1.0).epsilon(1e-12));
}

TEST_CASE("plane fit: a tilted plane comes out level") {
  // 2 degrees about a skew axis; 80 x 50 cells of 100 um; z rounded to um (RMS 1/sqrt(12)).
  map_store s(80, 50, 100, 100);
  const double sx = std::tan(2.0 * 3.14159265358979 / 180.0) * 0.8, sy = -0.6 * std::tan(2.0 * 3.14159265358979 / 180.0);
  tilted(s.map, 3000.0, sx, sy);
  const result<plane_fit_result> r = fit_datum_plane(s.map, whole_map(s.map));
  REQUIRE(r.has_value());
  double n[3];
  expected_normal(sx, sy, n);
  CHECK(within(r->plane.nx, n[0], 1e-5));
  CHECK(within(r->plane.ny, n[1], 1e-5));
  CHECK(within(r->plane.nz, n[2], 1e-7));
  CHECK(r->plane.tilt_rad() == doctest::Approx(2.0 * 3.14159265358979 / 180.0).epsilon(1e-5));
  CHECK(r->rms_residual_um < 0.32);  // the rounding to whole um: 1/sqrt(12) = 0.289
  CHECK(r->used_cells == 4000);
  CHECK(r->rejected_cells == 0);
  MESSAGE("tilted plane: RMS residual " << r->rms_residual_um << " um (rounding floor 0.289)");
  const result<rectify_stats> rs = rectify_to_plane(s.map, r->plane);
  REQUIRE(rs.has_value());
  CHECK(rs->cells_rectified == 4000);
  std::int32_t worst = 0;
  for (std::int32_t j = 0; j < 50; ++j)
    for (std::int32_t i = 0; i < 80; ++i) worst = std::abs(s.map.at(i, j)) > worst ? std::abs(s.map.at(i, j)) : worst;
  CHECK(worst <= 1);
}

TEST_CASE("plane fit: the robust fit ignores a block standing on the plane") {
  map_store s(80, 50, 100, 100);
  const double sx = 0.01, sy = 0.02;
  tilted(s.map, 1000.0, sx, sy);
  // A 500 um block over 20 x 40 cells (20 % of the map).
  for (std::int32_t j = 5; j < 45; ++j)
    for (std::int32_t i = 50; i < 70; ++i) s.map.ref(i, j) += 500;
  double n[3];
  expected_normal(sx, sy, n);

  plane_fit_config plain;
  plain.robust = plane_robustness::none;
  const result<plane_fit_result> a = fit_datum_plane(s.map, whole_map(s.map), plain);
  REQUIRE(a.has_value());
  CHECK(std::fabs(a->plane.nx - n[0]) > 1e-3);  // the block tilts the least-squares plane
  CHECK(a->rms_residual_um > 100.0);

  const result<plane_fit_result> r = fit_datum_plane(s.map, whole_map(s.map));  // MAD by default
  REQUIRE(r.has_value());
  CHECK(within(r->plane.nx, n[0], 1e-5));
  CHECK(within(r->plane.ny, n[1], 1e-5));
  CHECK(r->rejected_cells == 800);
  CHECK(r->used_cells == 3200);
  CHECK(r->rms_residual_um < 0.32);
  CHECK(r->plane.z_at_um(4000.0, 2500.0) == doctest::Approx(1000.0 + sx * 4000.0 + sy * 2500.0).epsilon(1e-6));
  MESSAGE("robust fit with block: " << r->iterations << " fits, rejected " << r->rejected_cells
                                    << " cells, RMS " << r->rms_residual_um << " um; plain LSQ RMS "
                                    << a->rms_residual_um << " um");

  // The sampled fit (paper: random samples of the platform), deterministic by seed.
  const result<plane_fit_result> p1 = fit_datum_plane_sampled(s.map, whole_map(s.map), 600, 12345u);
  const result<plane_fit_result> p2 = fit_datum_plane_sampled(s.map, whole_map(s.map), 600, 12345u);
  REQUIRE(p1.has_value());
  REQUIRE(p2.has_value());
  CHECK(p1->plane.nx == p2->plane.nx);
  CHECK(p1->plane.d_um == p2->plane.d_um);
  CHECK(p1->used_cells + p1->rejected_cells == 600);
  CHECK(within(p1->plane.nx, n[0], 1e-4));
  CHECK(within(p1->plane.ny, n[1], 1e-4));
  CHECK(p1->rejected_cells > 60);  // ~20 % of 600 samples fall on the block
  CHECK(p1->rejected_cells < 180);

  // Rectified: the ground at 0, the block at 500 / sqrt(1 + sx^2 + sy^2) (orthogonal).
  REQUIRE(rectify_to_plane(s.map, r->plane).has_value());
  CHECK(std::abs(s.map.at(10, 10)) <= 1);
  CHECK(std::abs(s.map.at(60, 20) - static_cast<std::int32_t>(std::lround(500.0 * n[2]))) <= 1);
}

TEST_CASE("plane fit: a ROI on the ground only, and invalid cells skipped") {
  map_store s(40, 40, 50, 50);
  tilted(s.map, 200.0, -0.03, 0.005);
  for (std::int32_t j = 0; j < 40; ++j) s.map.ref(j, j) = depth_invalid_um;
  for (std::int32_t j = 20; j < 40; ++j)
    for (std::int32_t i = 20; i < 40; ++i) s.map.ref(i, j) += 2000;
  plane_fit_config plain;
  plain.robust = plane_robustness::none;
  const result<plane_fit_result> r = fit_datum_plane(s.map, cell_rect{0, 0, 40, 20}, plain);
  REQUIRE(r.has_value());
  CHECK(r->used_cells == 40 * 20 - 20);
  double n[3];
  expected_normal(-0.03, 0.005, n);
  CHECK(within(r->plane.nx, n[0], 1e-5));
}

TEST_CASE("plane fit: sigma clipping works for a small outlier set") {
  map_store s(60, 60, 100, 100);
  tilted(s.map, 0.0, 0.004, -0.002);
  for (std::int32_t j = 10; j < 16; ++j)
    for (std::int32_t i = 10; i < 16; ++i) s.map.ref(i, j) += 800;  // 1 % of the cells
  plane_fit_config c;
  c.robust = plane_robustness::sigma_clip;
  const result<plane_fit_result> r = fit_datum_plane(s.map, whole_map(s.map), c);
  REQUIRE(r.has_value());
  CHECK(r->rejected_cells == 36);
  CHECK(r->rms_residual_um < 0.32);
}

TEST_CASE("plane fit: failures are values") {
  map_store s(10, 10, 100, 100);
  CHECK(fit_datum_plane(s.map, cell_rect{5, 5, 6, 2}).error() == status::invalid_argument);  // outside
  CHECK(fit_datum_plane(s.map, cell_rect{0, 0, 0, 2}).error() == status::invalid_argument);
  CHECK(fit_datum_plane(s.map, whole_map(s.map)).error() == status::not_found);  // all invalid
  tilted(s.map, 0.0, 0.01, 0.0);
  CHECK(fit_datum_plane(s.map, cell_rect{0, 3, 10, 1}).error() == status::numeric_failure);  // one line
  plane_fit_config bad;
  bad.k = 0.0;
  CHECK(fit_datum_plane(s.map, whole_map(s.map), bad).error() == status::invalid_argument);
  CHECK(fit_datum_plane_sampled(s.map, whole_map(s.map), 2, 1u).error() == status::invalid_argument);
  datum_plane not_unit{0.0, 0.0, 2.0, 0.0};
  CHECK(rectify_to_plane(s.map, not_unit).error() == status::invalid_argument);
}

TEST_CASE("plane fit: rectification modes differ by the factor cos(tilt)") {
  // 3 degrees about Y; a cell 1000 um above the plane (vertically).
  map_store a(50, 20, 100, 100), b(50, 20, 100, 100);
  const double sx = std::tan(3.0 * 3.14159265358979 / 180.0);
  tilted(a.map, 0.0, sx, 0.0);
  tilted(b.map, 0.0, sx, 0.0);
  a.map.ref(25, 10) += 1000;
  b.map.ref(25, 10) += 1000;
  const plane_fit_result fa = fit_datum_plane(a.map, whole_map(a.map)).value();
  REQUIRE(rectify_to_plane(a.map, fa.plane, rectify_height::orthogonal_distance).has_value());
  REQUIRE(rectify_to_plane(b.map, fa.plane, rectify_height::vertical_offset).has_value());
  CHECK(std::abs(b.map.at(25, 10) - 1000) <= 1);
  CHECK(std::abs(a.map.at(25, 10) - static_cast<std::int32_t>(std::lround(1000.0 * std::cos(3.0 * 3.14159265358979 / 180.0)))) <= 1);
}

// The robust MAD fit as fit_datum_plane documents it, with the medians found by one counting
// pass over stored residuals per halving (the plain bisection): fit_datum_plane replays ten
// halvings per pass from a count table and must give the same fit to the last bit.
double reference_median(const std::vector<double>& r, double lo, double hi) {
  const std::int64_t half = (static_cast<std::int64_t>(r.size()) + 1) / 2;
  for (int it = 0; it < 60 && hi - lo > 1e-4; ++it) {
    const double mid = 0.5 * (lo + hi);
    std::int64_t below = 0;
    for (double v : r) below += v <= mid ? 1 : 0;
    if (below >= half) hi = mid; else lo = mid;
  }
  return 0.5 * (lo + hi);
}

plane_fit_result reference_mad_fit(const depth_map& m, const plane_fit_config& cfg) {
  const detail::fit_cells cells{&m, whole_map(m), false, 0, 0};
  plane_fit_result fit{};
  REQUIRE(detail::pca_fit(cells, detail::inlier_rule{}, cfg.min_cells, fit) == status::ok);
  const std::int64_t total = fit.used_cells;
  fit.iterations = 1;
  std::int64_t previous = total;
  for (int it = 1; it < cfg.max_iterations + 1; ++it) {
    std::vector<double> r;
    for (std::int32_t j = 0; j < m.height_cells(); ++j)
      for (std::int32_t i = 0; i < m.width_cells(); ++i)
        if (m.valid(i, j))
          r.push_back(fit.plane.distance_um(static_cast<double>(m.cell_x_um(i)), static_cast<double>(m.cell_y_um(j)),
                                            static_cast<double>(m.at(i, j))));
    const double lo = *std::min_element(r.begin(), r.end());
    const double hi = *std::max_element(r.begin(), r.end());
    const double centre = reference_median(r, lo, hi);
    const double spread = (hi - centre) > (centre - lo) ? hi - centre : centre - lo;
    for (double& v : r) v = v - centre >= 0.0 ? v - centre : -(v - centre);
    const double mad = reference_median(r, 0.0, spread);
    detail::inlier_rule rule{};
    rule.all = false;
    rule.plane = fit.plane;
    rule.centre_um = centre;
    rule.threshold_um = std::max(cfg.k * 1.4826 * mad, cfg.min_reject_um);
    plane_fit_result refit{};
    REQUIRE(detail::pca_fit(cells, rule, cfg.min_cells, refit) == status::ok);
    refit.iterations = fit.iterations + 1;
    fit = refit;
    if (fit.used_cells == previous) break;
    previous = fit.used_cells;
  }
  fit.rejected_cells = total - fit.used_cells;
  return fit;
}

TEST_CASE("plane fit: the MAD fit equals the plain bisection to the last bit on random maps") {
  sim::rng rng(0x5eed16u);
  for (int trial = 0; trial < 12; ++trial) {
    const std::int32_t w = rng.uniform_int(20, 300), h = rng.uniform_int(10, 120);
    map_store s(w, h, rng.uniform_int(20, 200), rng.uniform_int(20, 200));
    const double sx = rng.uniform(-0.02, 0.02), sy = rng.uniform(-0.02, 0.02);
    const double z0 = rng.uniform(-50000.0, 50000.0), noise = rng.uniform(0.0, 20.0);
    const double hole = rng.uniform(0.0, 0.2), block_h = rng.uniform(100.0, 3000.0);
    const std::int32_t bx = rng.uniform_int(0, w / 2), by = rng.uniform_int(0, h / 2);
    for (std::int32_t j = 0; j < h; ++j)
      for (std::int32_t i = 0; i < w; ++i) {
        double z = z0 + sx * static_cast<double>(s.map.cell_x_um(i)) + sy * static_cast<double>(s.map.cell_y_um(j)) +
                   noise * rng.normal();
        if (i >= bx && i < bx + w / 3 && j >= by && j < by + h / 3) z += block_h;
        s.map.ref(i, j) = rng.uniform01() < hole ? depth_invalid_um : static_cast<std::int32_t>(std::lround(z));
      }
    plane_fit_config cfg{};
    cfg.k = rng.uniform(2.0, 4.0);
    cfg.lattice_cells = 0;  // iterate over every cell: the fit of the definition
    const result<plane_fit_result> got = fit_datum_plane(s.map, whole_map(s.map), cfg);
    REQUIRE(got.has_value());
    const plane_fit_result want = reference_mad_fit(s.map, cfg);
    CAPTURE(trial);
    CHECK(got->plane.nx == want.plane.nx);
    CHECK(got->plane.ny == want.plane.ny);
    CHECK(got->plane.nz == want.plane.nz);
    CHECK(got->plane.d_um == want.plane.d_um);
    CHECK(got->rms_residual_um == want.rms_residual_um);
    CHECK(got->used_cells == want.used_cells);
    CHECK(got->rejected_cells == want.rejected_cells);
    CHECK(got->iterations == want.iterations);
  }
}

// The lattice fit (the default on maps of more than 2 x lattice_cells cells) against the fit
// over every cell (lattice_cells = 0) on random maps of 10^5 .. 2.4 x 10^5 cells: a tilted
// datum with noise, holes and a block or a row of bumps covering 5 .. 30 % of it. The planes
// must agree to well under the 0.5 um rounding of the rectified heights over the whole map.
TEST_CASE("plane fit: the lattice fit agrees with the fit over every cell") {
  sim::rng rng(0x1a771ceu);
  double worst_um = 0.0;
  for (int trial = 0; trial < 4; ++trial) {
    const std::int32_t w = rng.uniform_int(500, 1200), h = rng.uniform_int(200, 200);
    map_store s(w, h, 100, 100);
    const double sx = rng.uniform(-0.01, 0.01), sy = rng.uniform(-0.01, 0.01);
    const double noise = rng.uniform(2.0, 15.0), cover = rng.uniform(0.05, 0.3);
    for (std::int32_t j = 0; j < h; ++j)
      for (std::int32_t i = 0; i < w; ++i) {
        double z = 20000.0 + sx * static_cast<double>(s.map.cell_x_um(i)) + sy * static_cast<double>(s.map.cell_y_um(j)) +
                   noise * rng.normal();
        if (trial % 2 == 0 ? i < cover * w : ((i / 40) % 2 == 0 && (j / 40) % 2 == 0 && i < 2.0 * cover * w))
          z += 300.0 + 200.0 * std::sin(0.05 * i);
        s.map.ref(i, j) = rng.uniform01() < 0.03 ? depth_invalid_um : static_cast<std::int32_t>(std::lround(z));
      }
    plane_fit_config exact_cfg{};
    exact_cfg.lattice_cells = 0;
    const result<plane_fit_result> exact = fit_datum_plane(s.map, whole_map(s.map), exact_cfg);
    const result<plane_fit_result> lattice = fit_datum_plane(s.map, whole_map(s.map));
    REQUIRE(exact.has_value());
    REQUIRE(lattice.has_value());
    CHECK(lattice->lattice_cells > 0);
    CHECK(lattice->lattice_cells <= 16384);
    CHECK(exact->lattice_cells == 0);
    CHECK(lattice->used_cells + lattice->rejected_cells == exact->used_cells + exact->rejected_cells);
    CHECK(std::abs(lattice->used_cells - exact->used_cells) <= exact->used_cells / 200);
    for (std::int32_t j : {0, h - 1})
      for (std::int32_t i : {0, w - 1}) {
        const double x = static_cast<double>(s.map.cell_x_um(i)), y = static_cast<double>(s.map.cell_y_um(j));
        worst_um = std::max(worst_um, std::fabs(lattice->plane.z_at_um(x, y) - exact->plane.z_at_um(x, y)));
      }
  }
  MESSAGE("lattice vs full plane fit: largest height difference over the maps " << worst_um << " um");
  CHECK(worst_um < 0.1);
}

}  // namespace ridgeline_test_plane_fit
