// Calibration with every heap call counted (and EIGEN_NO_MALLOC: Eigen aborts on heap use):
// the lifting-platform solver, the mapping, the table and the blobs; the random sensors of the
// calibration sweep.
#include <doctest/doctest.h>

#include <cstdint>

#include "../calib/calib_fixture.hpp"
#include "../calib/two_step_fixture.hpp"
#include "alloc_guard.hpp"
#include "ridgeline/calib/auto_calib.hpp"
#include "ridgeline/calib/calib_blob.hpp"
#include "ridgeline/calib/fixed_lut.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/sim/random_sensor.hpp"

using namespace ridgeline;
using namespace ridgeline::calib;

namespace {
calib_fixture::platform_data data;
stripe_sample workspace[calib_fixture::max_steps * calib_fixture::max_stripe];
std::int32_t table[2 * 41 * 31];
std::uint8_t blob[512];
}  // namespace

TEST_CASE("no allocation: calibrate, map, build and evaluate the table, write and read blobs") {
  REQUIRE(ridgeline_test::malloc_is_counted());
  const sensor_calibration truth = calib_fixture::default_sensor();
  calib_fixture::make_platform(data, truth, 5, 5.0, 0.05, 0.05, 11);
  status st = status::unsupported;
  long mapped = 0;
  const ridgeline_test::alloc_stats s = ridgeline_test::count_allocations([&] {
    sensor_calibration cal;
    auto_calib_report rep;
    st = auto_calibrate(calib_fixture::default_board(), data.steps, data.step_count, 640, 480, workspace,
                        sizeof workspace / sizeof workspace[0], cal, rep);
    fixed_lut t;
    if (build_fixed_lut(cal, 4, table, sizeof table / sizeof table[0], t) != status::ok) return;
    for (int u = 0; u < 640; u += 5) {
      std::int32_t x, z;
      mapped += t.evaluate(u, 200 * 256 + u, x, z) == status::ok;
      mapped += map_to_world(cal, u, 200.5).has_value();
    }
    const blob_result w = write_calibration_blob(cal, blob, sizeof blob);
    sensor_calibration back;
    if (!w.ok() || !read_calibration_blob(blob, w.bytes, back).ok()) mapped = -1;
  });
  CHECK(st == status::ok);
  CHECK(mapped == 2 * 128);
  CHECK(s.allocations == 0);
}

namespace {
two_step_fixture::data_set two_step_data;
}  // namespace

TEST_CASE("no allocation: the two-step calibration") {
  REQUIRE(ridgeline_test::malloc_is_counted());
  two_step_fixture::make(two_step_data, 16, 0.05, 5);
  status st = status::unsupported;
  const ridgeline_test::alloc_stats s = ridgeline_test::count_allocations([&] {
    sensor_calibration cal;
    two_step_report<16> rep;
    st = two_step_calibrate<16>(calib_fixture::default_board(), two_step_data.views, 16, two_step_data.world,
                                two_step_data.world_count, 640, 480, cal, rep);
  });
  CHECK(st == status::ok);
  CHECK(s.allocations == 0);
}

namespace {
sim::random_sensor random_sensor;
sim::random_sensor_lift random_lift;
sim::random_sensor_poses random_poses;
sim::random_sensor_eval random_eval;
}  // namespace

TEST_CASE("no allocation: a random sensor of the calibration sweep and all its data") {
  REQUIRE(ridgeline_test::malloc_is_counted());
  status st[4] = {status::unsupported, status::unsupported, status::unsupported, status::unsupported};
  const ridgeline_test::alloc_stats s = ridgeline_test::count_allocations([&] {
    st[0] = sim::draw_random_sensor(7, random_sensor);
    st[1] = sim::make_lift_observations(random_sensor, random_lift);
    st[2] = sim::make_pose_observations(random_sensor, random_poses);
    st[3] = sim::make_evaluation(random_sensor, random_eval);
  });
  for (status x : st) CHECK(x == status::ok);
  CHECK(random_eval.count > 0);
  CHECK(s.allocations == 0);
}
