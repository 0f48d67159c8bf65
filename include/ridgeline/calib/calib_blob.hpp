// ridgeline: sensor_calibration as a compact blob for flash (framing in blob_format.hpp).
// Payload (kind sensor_calibration, 208 bytes): image width and height (int32), then 25
// little-endian IEEE doubles: fx, fy, cx, cy, k1, k2, k3, p1, p2, R (row major, 9), t_mm (3),
// laser plane n (3), d_mm.
#ifndef RIDGELINE_CALIB_CALIB_BLOB_HPP
#define RIDGELINE_CALIB_CALIB_BLOB_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ridgeline/calib/blob_format.hpp"
#include "ridgeline/calib/types.hpp"

namespace ridgeline {
namespace calib {

inline constexpr std::size_t calibration_payload_bytes = 8u + 25u * 8u;
/// Bytes of a sensor_calibration blob: 16 header + 208 payload + 4 CRC = 228.
inline constexpr std::size_t calibration_blob_bytes = blob_header_bytes + calibration_payload_bytes + blob_crc_bytes;

/// Writes `cal` into out[0, capacity). too_large (buffer_too_small) when capacity <
/// calibration_blob_bytes; on success `bytes` is calibration_blob_bytes.
inline blob_result write_calibration_blob(const sensor_calibration& cal, std::uint8_t* out,
                                          std::size_t capacity) noexcept {
  const blob_result r = detail::begin_blob(out, capacity, blob_kind::sensor_calibration, calibration_payload_bytes);
  if (!r.ok()) return r;
  std::uint8_t* p = out + blob_header_bytes;
  detail::put_i32(p, cal.image_width_px);
  detail::put_i32(p + 4, cal.image_height_px);
  double v[25];
  const camera_intrinsics& c = cal.camera;
  const double head[9] = {c.fx_px, c.fy_px, c.cx_px, c.cy_px, c.k1, c.k2, c.k3, c.p1, c.p2};
  for (int i = 0; i < 9; ++i) v[i] = head[i];
  for (int r0 = 0; r0 < 3; ++r0)
    for (int c0 = 0; c0 < 3; ++c0) v[9 + 3 * r0 + c0] = cal.world_to_camera.R(r0, c0);
  for (int i = 0; i < 3; ++i) v[18 + i] = cal.world_to_camera.t_mm(i);
  for (int i = 0; i < 3; ++i) v[21 + i] = cal.laser_in_camera.n(i);
  v[24] = cal.laser_in_camera.d_mm;
  for (int i = 0; i < 25; ++i) detail::put_f64(p + 8 + 8 * i, v[i]);
  detail::finish_blob(out, calibration_payload_bytes);
  return r;
}

/// Reads a blob written by write_calibration_blob into `out` (unchanged on failure).
/// truncated, bad_format (wrong magic, payload size, CRC), unsupported (version, kind), and
/// invalid_argument (bad_values) when the values are not finite, the image size is not
/// positive, R is not a rotation (|R^T R - I| > 1e-6) or |n| is not 1 (1e-6).
inline blob_result read_calibration_blob(const std::uint8_t* in, std::size_t size, sensor_calibration& out) noexcept {
  std::size_t payload = 0;
  const blob_result r = detail::check_blob(in, size, blob_kind::sensor_calibration, calibration_payload_bytes,
                                           calibration_payload_bytes, payload);
  if (!r.ok()) return r;
  const std::uint8_t* p = in + blob_header_bytes;
  sensor_calibration cal;
  cal.image_width_px = detail::get_i32(p);
  cal.image_height_px = detail::get_i32(p + 4);
  double v[25];
  for (int i = 0; i < 25; ++i) {
    v[i] = detail::get_f64(p + 8 + 8 * i);
    if (!std::isfinite(v[i])) return blob_failure(blob_issue::bad_values);
  }
  cal.camera = camera_intrinsics{v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]};
  for (int r0 = 0; r0 < 3; ++r0)
    for (int c0 = 0; c0 < 3; ++c0) cal.world_to_camera.R(r0, c0) = v[9 + 3 * r0 + c0];
  for (int i = 0; i < 3; ++i) cal.world_to_camera.t_mm(i) = v[18 + i];
  for (int i = 0; i < 3; ++i) cal.laser_in_camera.n(i) = v[21 + i];
  cal.laser_in_camera.d_mm = v[24];
  const bool rotation =
      (cal.world_to_camera.R.transpose() * cal.world_to_camera.R - Eigen::Matrix3d::Identity()).norm() < 1e-6 &&
      cal.world_to_camera.R.determinant() > 0.0;
  if (cal.image_width_px <= 0 || cal.image_height_px <= 0 || !rotation ||
      std::fabs(cal.laser_in_camera.n.norm() - 1.0) > 1e-6 || !(cal.camera.fx_px > 0.0) || !(cal.camera.fy_px > 0.0))
    return blob_failure(blob_issue::bad_values);
  out = cal;
  return r;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_CALIB_BLOB_HPP
