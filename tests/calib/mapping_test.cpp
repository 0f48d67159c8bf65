// Exact mapping and the fixed-point grid table against it.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>

#include "calib_fixture.hpp"
#include "ridgeline/calib/fixed_lut.hpp"
#include "ridgeline/calib/mapping.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_mapping_test {

using namespace ridgeline;
using namespace ridgeline::calib;

namespace {
std::int32_t table[2 * 170 * 130];

// Max |X| and |Z| error (um) of the table over the image: every 2nd column, every row with a
// varying sub-pixel fraction. Points whose table cell is invalid are counted, not compared.
// Only points whose exact world Z lies in [z_lo, z_hi] mm (the measuring range) are compared.
void table_error(const sensor_calibration& s, const fixed_lut& t, double& ex_um, double& ez_um, long& invalid,
                 double z_lo = -1e9, double z_hi = 1e9) {
  ex_um = ez_um = 0.0;
  invalid = 0;
  for (int u = 0; u < s.image_width_px; u += 2)
    for (int v = 0; v < s.image_height_px - 1; ++v) {
      const std::int32_t q8 = v * 256 + ((u * 37 + v * 11) & 255);
      std::int32_t x_um = 0, z_um = 0;
      if (t.evaluate(u, q8, x_um, z_um) != status::ok) { ++invalid; continue; }
      const result<Eigen::Vector3d> w = map_to_world(s, u, q8 / 256.0);
      REQUIRE(w.has_value());
      if (w->z() < z_lo || w->z() > z_hi) continue;
      ex_um = std::fmax(ex_um, std::fabs(w->x() * 1000.0 - x_um));
      ez_um = std::fmax(ez_um, std::fabs(w->z() * 1000.0 - z_um));
    }
}
}  // namespace

TEST_CASE("mapping: the stripe of the truth maps back onto the laser plane") {
  const sensor_calibration s = calib_fixture::default_sensor();
  const plane lw = calib_fixture::laser_in_world(s);
  double u = 0.0, v = 0.0;
  REQUIRE(calib_fixture::project_world(s, Eigen::Vector3d(30.0, (lw.d_mm - lw.n.x() * 30.0 - lw.n.z() * 7.0) / lw.n.y(), 7.0), u, v));
  const result<Eigen::Vector3d> w = map_to_world(s, u, v);
  REQUIRE(w.has_value());
  CHECK(std::fabs(w->x() - 30.0) < 1e-6);
  CHECK(std::fabs(w->z() - 7.0) < 1e-6);
}

TEST_CASE("mapping: grid table error vs the exact mapping, per cell size") {
  const sensor_calibration s = calib_fixture::default_sensor();
  const result<double> zres = z_resolution_mm_per_px(s);
  REQUIRE(zres.has_value());
  const double bound_um = 0.1 * *zres * 1000.0;
  MESSAGE("Z resolution (world Z per 1 px of stripe along v at the image centre): " << *zres * 1000.0
          << " um/px; table bound (a tenth): " << bound_um << " um");
  for (int shift = 2; shift <= 6; ++shift) {
    fixed_lut t;
    REQUIRE(build_fixed_lut(s, shift, table, sizeof table / sizeof table[0], t) == status::ok);
    double ex, ez;
    long invalid;
    table_error(s, t, ex, ez, invalid);
    double rx, rz;
    long rinv;
    table_error(s, t, rx, rz, rinv, -10.0, 40.0);
    MESSAGE("cell " << (1 << shift) << " px: " << t.nodes_u << " x " << t.nodes_v << " nodes ("
            << fixed_lut::values_for(640, 480, shift) * 4 << " bytes), max error over the image X " << ex << " um, Z "
            << ez << " um; in the measuring range Z -10..40 mm: X " << rx << " um, Z " << rz << " um");
    ex = rx;
    ez = rz;
    CHECK(invalid == 0);
    if (shift == 3) {  // the chosen size: the largest cell that meets the bound
      CHECK(ez < bound_um);
      CHECK(ex < bound_um);
    }
  }
  fixed_lut t;
  CHECK(build_fixed_lut(s, 4, table, 10, t) == status::too_large);
  CHECK(build_fixed_lut(s, 9, table, sizeof table / sizeof table[0], t) == status::invalid_argument);
  REQUIRE(build_fixed_lut(s, 4, table, sizeof table / sizeof table[0], t) == status::ok);
  std::int32_t x, z;
  CHECK(t.evaluate(-1, 0, x, z) == status::invalid_argument);
  CHECK(t.evaluate(640, 0, x, z) == status::invalid_argument);
  CHECK(t.evaluate(0, 479 * 256 + 1, x, z) == status::invalid_argument);
  CHECK(t.evaluate(639, 479 * 256, x, z) == status::ok);
}

}  // namespace ridgeline_test_mapping_test
