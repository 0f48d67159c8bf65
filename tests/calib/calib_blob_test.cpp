// Calibration and table blobs: round trip and every rejection.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>

#include "calib_fixture.hpp"
#include "ridgeline/calib/calib_blob.hpp"
#include "ridgeline/calib/fixed_lut.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/core/crc32.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_calib_blob_test {

using namespace ridgeline;
using namespace ridgeline::calib;

static_assert(crc32("123456789", 9) == 0xCBF43926u, "CRC-32 check value");
static_assert(calibration_blob_bytes == 228, "calibration blob size");

TEST_CASE("calib_blob: round trip and corruption") {
  const sensor_calibration s = calib_fixture::default_sensor();
  std::uint8_t buf[300];
  CHECK(write_calibration_blob(s, buf, 100).issue == blob_issue::buffer_too_small);
  CHECK(write_calibration_blob(s, buf, 100).code == status::too_large);
  const blob_result w = write_calibration_blob(s, buf, sizeof buf);
  REQUIRE(w.ok());
  CHECK(w.bytes == calibration_blob_bytes);
  sensor_calibration r;
  REQUIRE(read_calibration_blob(buf, w.bytes, r).ok());
  CHECK(r.camera.fx_px == s.camera.fx_px);
  CHECK(r.camera.p2 == s.camera.p2);
  CHECK(r.world_to_camera.R == s.world_to_camera.R);
  CHECK(r.world_to_camera.t_mm == s.world_to_camera.t_mm);
  CHECK(r.laser_in_camera.n == s.laser_in_camera.n);
  CHECK(r.laser_in_camera.d_mm == s.laser_in_camera.d_mm);
  CHECK(r.image_width_px == 640);

  blob_result b = read_calibration_blob(buf, w.bytes - 1, r);
  CHECK(b.issue == blob_issue::truncated);
  CHECK(b.code == status::truncated);
  CHECK(read_calibration_blob(buf, 10, r).code == status::truncated);
  std::uint8_t bad[300];
  std::memcpy(bad, buf, sizeof buf);
  bad[0] = 'X';
  b = read_calibration_blob(bad, w.bytes, r);
  CHECK(b.issue == blob_issue::bad_magic);
  CHECK(b.code == status::bad_format);
  std::memcpy(bad, buf, sizeof buf);
  bad[4] = 2;
  b = read_calibration_blob(bad, w.bytes, r);
  CHECK(b.issue == blob_issue::unsupported_version);
  CHECK(b.code == status::unsupported);
  std::memcpy(bad, buf, sizeof buf);
  bad[6] = 2;
  CHECK(read_calibration_blob(bad, w.bytes, r).issue == blob_issue::wrong_kind);
  for (std::size_t pos : {std::size_t{20}, std::size_t{100}, calibration_blob_bytes - 1}) {
    std::memcpy(bad, buf, sizeof buf);
    bad[pos] ^= 0x10;
    b = read_calibration_blob(bad, w.bytes, r);
    CHECK(b.issue == blob_issue::bad_crc);
    CHECK(b.code == status::bad_format);
  }
  // Well-formed (CRC recomputed) but not a rotation.
  sensor_calibration broken = s;
  broken.world_to_camera.R(0, 0) = 2.0;
  REQUIRE(write_calibration_blob(broken, bad, sizeof bad).ok());
  CHECK(read_calibration_blob(bad, w.bytes, r).issue == blob_issue::bad_values);
}

TEST_CASE("calib_blob: the fixed-point table round trip") {
  static std::int32_t nodes[2 * 41 * 31], back[2 * 41 * 31];
  static std::uint8_t buf[16 + 20 + 4 * 2 * 41 * 31 + 4];
  const sensor_calibration s = calib_fixture::default_sensor();
  fixed_lut t, r;
  REQUIRE(build_fixed_lut(s, 4, nodes, sizeof nodes / sizeof nodes[0], t) == status::ok);
  const blob_result w = write_fixed_lut_blob(t, buf, sizeof buf);
  REQUIRE(w.ok());
  CHECK(w.bytes == fixed_lut_blob_size(t));
  REQUIRE(read_fixed_lut_blob(buf, w.bytes, back, sizeof back / sizeof back[0], r).ok());
  CHECK(std::memcmp(nodes, back, sizeof nodes) == 0);
  CHECK(read_fixed_lut_blob(buf, w.bytes, back, 100, r).issue == blob_issue::buffer_too_small);
  buf[40] ^= 1;
  CHECK(read_fixed_lut_blob(buf, w.bytes, back, sizeof back / sizeof back[0], r).issue == blob_issue::bad_crc);
  sensor_calibration c;
  CHECK(read_calibration_blob(buf, w.bytes, c).issue == blob_issue::wrong_kind);
}

}  // namespace ridgeline_test_calib_blob_test
