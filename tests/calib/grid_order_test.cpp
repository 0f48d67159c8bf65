// Tests of the grid ordering (calib/grid_order.hpp) from tables of points: grids of known order
// projected through random homographies and radial distortion, shuffled, with some points left
// out and some strays added, and the tables it must refuse.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "ridgeline/calib/grid_order.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_grid_order_test {

namespace {

namespace calib = ridgeline::calib;

// One point of a table with its known board index (-1, -1 for a stray).
struct known_point {
  double u_px = 0.0, v_px = 0.0;
  int row = -1, col = -1;
};

// How a board of rows x cols dots appears: col steps along angle_deg from image +u (screen
// angles, counter-clockwise: towards -v), row steps 90 degrees further (towards -v at angle 0:
// the front of the board, rows_up), the row step foreshortened by `foreshorten`; perspective
// w = 1 + g x + h y over the centred grid (x, y); radial distortion k1 about the image centre
// (r normalised by 500 px).
struct view {
  double angle_deg = 0.0;
  double spacing_px = 30.0;
  double foreshorten = 1.0;
  double g = 0.0, h = 0.0;
  double k1 = 0.0;
  double cu = 640.0, cv = 480.0;
};

void project(const view& w, int rows, int cols, double col, double row, double& u, double& v) {
  const double a = w.angle_deg * 3.14159265358979323846 / 180.0;
  // Screen angles counter-clockwise (v down): direction (cos a, -sin a).
  const double cu_ = std::cos(a), cv_ = -std::sin(a);     // col step
  const double ru_ = -std::sin(a), rv_ = -std::cos(a);    // row step: 90 degrees further
  const double x = col - 0.5 * (cols - 1);
  const double y = row - 0.5 * (rows - 1);
  const double den = 1.0 + w.g * x + w.h * y;
  const double du = w.spacing_px * (x * cu_ + w.foreshorten * y * ru_) / den;
  const double dv = w.spacing_px * (x * cv_ + w.foreshorten * y * rv_) / den;
  const double r2 = (du * du + dv * dv) / (500.0 * 500.0);
  u = w.cu + du * (1.0 + w.k1 * r2);
  v = w.cv + dv * (1.0 + w.k1 * r2);
}

std::vector<known_point> grid_points(const view& w, int rows, int cols) {
  std::vector<known_point> p;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      known_point k;
      k.row = r;
      k.col = c;
      project(w, rows, cols, c, r, k.u_px, k.v_px);
      p.push_back(k);
    }
  return p;
}

std::vector<calib::dot_candidate> candidates(const std::vector<known_point>& p) {
  std::vector<calib::dot_candidate> c(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) {
    c[k].u_px = p[k].u_px;
    c[k].v_px = p[k].v_px;
    c[k].area_px = static_cast<std::int32_t>(k);  // left alone by the ordering: the table's index
  }
  return c;
}

calib::grid_orderer<>& orderer() {
  static calib::grid_orderer<> o;
  return o;
}

calib::grid_order_result order(std::vector<calib::dot_candidate>& c, int rows, int cols,
                               calib::grid_order_config cfg = {}) {
  return orderer().order(c.data(), c.size(), calib::dot_grid_board{rows, cols, 5.0}, cfg);
}

}  // namespace

TEST_CASE("grid_order: random views of grids 3 x 3 .. 12 x 9, shuffled, some missing, some strays") {
  std::mt19937 rng(20261223u);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const int sizes[][2] = {{3, 3}, {3, 4}, {4, 6}, {5, 5}, {7, 9}, {9, 7}, {8, 11}, {12, 9}, {3, 20}, {6, 6}};
  int cases = 0;
  for (int rep = 0; rep < 4; ++rep)
    for (const auto& sz : sizes) {
      const int rows = sz[0], cols = sz[1];
      const int big = rows > cols ? rows : cols;
      view w;
      w.angle_deg = -35.0 + 70.0 * uni(rng);
      w.spacing_px = 18.0 + 30.0 * uni(rng);
      w.foreshorten = 0.7 + 0.3 * uni(rng);
      w.g = (uni(rng) - 0.5) * 0.5 / big;  // |g x| + |h y| <= 0.25: the board in front of the camera
      w.h = (uni(rng) - 0.5) * 0.5 / big;
      w.k1 = rep % 2 == 1 ? -0.15 + 0.25 * uni(rng) : 0.0;
      std::vector<known_point> p = grid_points(w, rows, cols);
      // A few dots missing (grids of 4 x 4 and more: every row and column keeps dots).
      const int missing = rows >= 4 && cols >= 4 ? 1 + rep % 3 : 0;
      for (int m = 0; m < missing; ++m) p.erase(p.begin() + static_cast<long>(uni(rng) * (p.size() - 1)));
      // Strays half a cell away from every grid position: one inside, one outside the board.
      const int strays = rep >= 2 ? 2 : 0;
      for (int s = 0; s < strays; ++s) {
        known_point k;
        const double c = s == 0 ? std::floor(uni(rng) * (cols - 1)) + 0.5 : -1.5;
        const double r = s == 0 ? std::floor(uni(rng) * (rows - 1)) + 0.5 : std::floor(uni(rng) * (rows - 1)) + 0.5;
        project(w, rows, cols, c, r, k.u_px, k.v_px);
        p.push_back(k);
      }
      std::shuffle(p.begin(), p.end(), rng);
      std::vector<calib::dot_candidate> c = candidates(p);
      CAPTURE(rows);
      CAPTURE(cols);
      CAPTURE(rep);
      CAPTURE(w.angle_deg);
      const calib::grid_order_result res = order(c, rows, cols);
      REQUIRE(res.ok());
      CHECK(res.grid_cols == cols);
      CHECK(res.grid_rows == rows);
      CHECK_FALSE(res.turned);
      CHECK(res.assigned == static_cast<int>(p.size()) - strays);
      int right = 0;
      for (std::size_t k = 0; k < p.size(); ++k) {
        CHECK(c[k].area_px == static_cast<std::int32_t>(k));
        CHECK(c[k].u_px == p[k].u_px);
        std::int32_t row = -7, col = -7;
        const bool placed = orderer().board_index(c[k], row, col);
        if (p[k].row < 0) {
          CHECK_FALSE(placed);
          CHECK_FALSE(c[k].assigned);
          continue;
        }
        CHECK(placed);
        right += row == p[k].row && col == p[k].col ? 1 : 0;
      }
      CHECK(right == static_cast<int>(p.size()) - strays);
      // write_dots: the placed points, sorted by row then col, at their own positions.
      std::vector<calib::board_dot> out(static_cast<std::size_t>(rows * cols));
      const std::size_t found = orderer().write_dots(c.data(), c.size(), out.data(), out.size());
      REQUIRE(found == p.size() - static_cast<std::size_t>(strays));
      for (std::size_t k = 0; k < found; ++k) {
        if (k > 0) CHECK(out[k - 1].row * cols + out[k - 1].col < out[k].row * cols + out[k].col);
        const auto hit = std::find_if(p.begin(), p.end(), [&](const known_point& q) {
          return q.row == out[k].row && q.col == out[k].col;
        });
        REQUIRE(hit != p.end());
        CHECK(hit->u_px == out[k].u_px);
        CHECK(hit->v_px == out[k].v_px);
      }
      CHECK(orderer().write_dots(c.data(), c.size(), out.data(), out.size() - 1) == 0);
      ++cases;
    }
  CHECK(cases == 40);
}

TEST_CASE("grid_order: a board turned by 90 degrees is grid_turned, and with any_turn its own indices") {
  view w;
  w.angle_deg = 90.0;  // the board's X axis towards -v
  w.spacing_px = 25.0;
  const std::vector<known_point> p = grid_points(w, 5, 8);
  std::vector<calib::dot_candidate> c = candidates(p);
  calib::grid_order_result res = order(c, 5, 8);
  CHECK(res.error == calib::grid_order_error::grid_turned);
  CHECK(res.grid_cols == 5);  // the grid as seen: 5 along +u, 8 along the other direction
  CHECK(res.grid_rows == 8);
  std::int32_t row = 0, col = 0;
  CHECK_FALSE(orderer().board_index(c[0], row, col));
  CHECK(orderer().write_dots(c.data(), c.size(), nullptr, 0) == 0);

  calib::grid_order_config any;
  any.any_turn = true;
  res = order(c, 5, 8, any);
  REQUIRE(res.ok());
  CHECK(res.turned);
  int right = 0;
  for (std::size_t k = 0; k < p.size(); ++k)
    if (orderer().board_index(c[k], row, col)) right += row == p[k].row && col == p[k].col ? 1 : 0;
  CHECK(right == 40);
}

TEST_CASE("grid_order: rows_up = false numbers rows downwards") {
  view w;
  w.angle_deg = 10.0;
  const std::vector<known_point> p = grid_points(w, 4, 6);
  std::vector<calib::dot_candidate> c = candidates(p);
  calib::grid_order_config down;
  down.rows_up = false;
  REQUIRE(order(c, 4, 6, down).ok());
  int mirrored = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    std::int32_t row = 0, col = 0;
    REQUIRE(orderer().board_index(c[k], row, col));
    mirrored += row == 3 - p[k].row && col == p[k].col ? 1 : 0;
  }
  CHECK(mirrored == 24);
}

TEST_CASE("grid_order: tables it must refuse fail with the reason") {
  view w;
  w.angle_deg = 5.0;
  std::vector<known_point> full = grid_points(w, 6, 7);

  SUBCASE("a whole edge row missing: the origin is unknown") {
    std::vector<known_point> p;
    for (const known_point& k : full)
      if (k.row != 0) p.push_back(k);
    std::vector<calib::dot_candidate> c = candidates(p);
    const calib::grid_order_result r = order(c, 6, 7);
    CHECK(r.error == calib::grid_order_error::grid_incomplete);
    CHECK(r.grid_cols == 7);
    CHECK(r.grid_rows == 5);
    CHECK(r.assigned == 35);
  }
  SUBCASE("a board description smaller than the grid") {
    std::vector<calib::dot_candidate> c = candidates(full);
    const calib::grid_order_result r = order(c, 5, 5);
    CHECK(r.error == calib::grid_order_error::grid_too_large);
    CHECK(r.grid_cols == 7);
    CHECK(r.grid_rows == 6);
  }
  SUBCASE("rows and columns swapped in the description") {
    std::vector<calib::dot_candidate> c = candidates(full);
    CHECK(order(c, 7, 6).error == calib::grid_order_error::grid_turned);
  }
  SUBCASE("four points") {
    std::vector<calib::dot_candidate> c = candidates(full);
    c.resize(4);
    CHECK(order(c, 6, 7).error == calib::grid_order_error::too_few_dots);
    CHECK(order(c, 6, 7).assigned == 0);
  }
  SUBCASE("points on one line") {
    std::vector<known_point> p;
    for (const known_point& k : full)
      if (k.row == 2) p.push_back(k);
    std::vector<calib::dot_candidate> c = candidates(p);
    CHECK(order(c, 6, 7).error == calib::grid_order_error::collinear_dots);
  }
  SUBCASE("two rows: every point has one grid step only") {
    std::vector<known_point> p;
    for (int col = 0; col < 10; ++col)
      for (int row = 0; row < 2; ++row) {
        known_point k;
        project(w, 2, 10, col, row, k.u_px, k.v_px);
        p.push_back(k);
      }
    std::vector<calib::dot_candidate> c = candidates(p);
    CHECK(order(c, 3, 10).error == calib::grid_order_error::no_seed_cell);
  }
  SUBCASE("bad arguments") {
    std::vector<calib::dot_candidate> c = candidates(full);
    CHECK(order(c, 2, 7).error == calib::grid_order_error::invalid_argument);
    calib::grid_order_config loose;
    loose.match_tolerance = 0.5;
    CHECK(order(c, 6, 7, loose).error == calib::grid_order_error::invalid_argument);
    CHECK(orderer().order(nullptr, 10, calib::dot_grid_board{6, 7, 5.0}, {}).error ==
          calib::grid_order_error::invalid_argument);
    calib::grid_orderer<16> small;
    CHECK(small.order(c.data(), c.size(), calib::dot_grid_board{3, 3, 5.0}, {}).error ==
          calib::grid_order_error::invalid_argument);  // 42 points > 16
    CHECK(small.order(c.data(), 9, calib::dot_grid_board{5, 4, 5.0}, {}).error ==
          calib::grid_order_error::invalid_argument);  // 20 cells > 16
  }
}

}  // namespace ridgeline_test_grid_order_test
