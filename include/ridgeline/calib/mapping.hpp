// ridgeline: stripe centre (u, v) -> world point, exact (floating point) and the builder of the
// integer grid table of fixed_lut.hpp.
//
// Table choice, by measurement (tests/calib/mapping_test.cpp prints the figures): a bilinear
// grid against the exact mapping, default test geometry (640 x 480, f = 800 px, camera 220 mm
// away at 30 deg, k1 = -0.08). Z resolution, defined as the world Z change per 1 px of stripe
// displacement along v at the image centre: 671 um/px, so the bound is 67 um. Max error in the
// measuring range (world Z -10..40 mm): cells of 4 px 11 um, 8 px 39 um, 16 px 157 um, 32 px
// 624 um; the error grows with the square of the cell. 8 px cells (81 x 61 nodes, 39.5 KB) are
// the largest that meet the bound. Over the whole image (rays that meet the laser plane far
// outside the measuring range) the error is far larger (1 mm at 8 px): the table is for the
// measuring range only. A per-column rational fit was not tried.
//
// The ray table (ray_table.hpp, build_ray_table below) is the per-line alternative with memory:
// nodes every pixel along each image line, cubic interpolation, the double path's integer
// micrometres for >= 99.5 % of points and never more than 1 um off (tests/calib/ray_table_test.cpp).
#ifndef RIDGELINE_CALIB_MAPPING_HPP
#define RIDGELINE_CALIB_MAPPING_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/fixed_lut.hpp"
#include "ridgeline/calib/ray_table.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/axis.hpp"

namespace ridgeline {
namespace calib {

/// The stripe centre (u, v) as a camera-frame point (mm) on the laser plane: undistortion,
/// ray, ray-plane intersection. numeric_failure where undistortion fails or the ray is parallel
/// to the plane; not_found when the plane is behind the camera along that ray.
inline result<Eigen::Vector3d> map_to_camera(const sensor_calibration& cal, double u_px, double v_px) noexcept {
  const result<Eigen::Vector3d> ray = pixel_to_ray(cal.camera, u_px, v_px);
  if (!ray) return ray.error();
  return intersect_ray_plane(Eigen::Vector3d::Zero(), *ray, cal.laser_in_camera);
}

/// The stripe centre (u, v) as a world (platform) point in mm: map_to_camera, then
/// X = R^T (X_cam - t). The same failures.
inline result<Eigen::Vector3d> map_to_world(const sensor_calibration& cal, double u_px, double v_px) noexcept {
  const result<Eigen::Vector3d> c = map_to_camera(cal, u_px, v_px);
  if (!c) return c.error();
  return to_world(cal.world_to_camera, *c);
}

/// The sensor's Z resolution as defined for the table bound: |world Z change| per 1 px of
/// stripe displacement along v at the image centre (central difference over +-0.5 px), in mm.
inline result<double> z_resolution_mm_per_px(const sensor_calibration& cal) noexcept {
  const double u = 0.5 * (cal.image_width_px - 1), v = 0.5 * (cal.image_height_px - 1);
  const result<Eigen::Vector3d> a = map_to_world(cal, u, v - 0.5);
  const result<Eigen::Vector3d> b = map_to_world(cal, u, v + 0.5);
  if (!a) return a.error();
  if (!b) return b.error();
  return std::fabs(b->z() - a->z());
}

/// The end of an image line (a row for axis rows, a column for axis cols) towards which the
/// stripe moves when the surface under the laser rises (comes nearer the camera): the image
/// of the laser-plane point at the image centre and of the same point raised by 1 % of its
/// distance along the world's up direction within the laser plane (world Z minus its
/// component along the plane's normal). This is the part's side of a transparent part: the
/// substrate seen through it lies on the ground line, at the other end
/// (extractor_config::leading_end, reflection_side). numeric_failure or not_found where
/// map_to_camera fails at the centre or the raised point does not project; invalid_argument
/// when up lies across the laser plane or the stripe moves by less than 1e-6 px along the line
/// (it moves across it: the line axis is the stripe's own direction).
inline result<line_end> rising_end(const sensor_calibration& cal, stripe_axis axis) noexcept {
  const double u = 0.5 * (cal.image_width_px - 1), v = 0.5 * (cal.image_height_px - 1);
  const result<Eigen::Vector3d> p = map_to_camera(cal, u, v);
  if (!p) return p.error();
  const Eigen::Vector3d up_cam = cal.world_to_camera.R * Eigen::Vector3d(0.0, 0.0, 1.0);
  const Eigen::Vector3d n = cal.laser_in_camera.n.normalized();
  Eigen::Vector3d up = up_cam - up_cam.dot(n) * n;
  if (!(up.norm() > 1e-6)) return status::invalid_argument;
  up.normalize();
  const result<Eigen::Vector2d> a = project_px(cal.camera, *p);
  const result<Eigen::Vector2d> b = project_px(cal.camera, *p + 0.01 * p->norm() * up);
  if (!a) return a.error();
  if (!b) return b.error();
  const double along = axis == stripe_axis::rows ? b->x() - a->x() : b->y() - a->y();
  if (!(std::fabs(along) > 1e-6)) return status::invalid_argument;
  return along > 0.0 ? line_end::high_x : line_end::low_x;
}

/// The world X range (mm) of the platform the camera sees: the image border, every 4 px, mapped
/// to world Z = 0 (map_to_world with the laser plane replaced by the platform plane). What a
/// depth map across the scan has to cover. False when no border point maps (the camera does not
/// see the platform).
inline bool platform_x_range_mm(const sensor_calibration& cal, double& x_lo_mm, double& x_hi_mm) noexcept {
  sensor_calibration c = cal;
  const Eigen::Vector3d n = cal.world_to_camera.R * Eigen::Vector3d::UnitZ();
  c.laser_in_camera.n = n;
  c.laser_in_camera.d_mm = n.dot(cal.world_to_camera.t_mm);
  const double w = cal.image_width_px - 1.0, h = cal.image_height_px - 1.0;
  x_lo_mm = 1e300;
  x_hi_mm = -1e300;
  bool any = false;
  const auto add = [&](double u, double v) noexcept {
    const result<Eigen::Vector3d> p = map_to_world(c, u, v);
    if (!p || !std::isfinite(p->x())) return;
    x_lo_mm = std::fmin(x_lo_mm, p->x());
    x_hi_mm = std::fmax(x_hi_mm, p->x());
    any = true;
  };
  for (double u = 0.0; u < w; u += 4.0) { add(u, 0.0); add(u, h); }
  for (double v = 0.0; v < h; v += 4.0) { add(0.0, v); add(w, v); }
  add(w, 0.0);
  add(w, h);
  return any && x_hi_mm > x_lo_mm;
}

/// Fills a fixed_lut over storage[0, capacity) (int32 values, fixed_lut::values_for(...) of
/// them) from the exact mapping, cells of 2^cell_shift px. invalid_argument for a shift outside
/// [0, fixed_lut::max_cell_shift] or a non-positive image size; too_large when the storage is
/// too small. Nodes that do not map, or map beyond +-2^31 um, are set to invalid_node.
inline status build_fixed_lut(const sensor_calibration& cal, std::int32_t cell_shift, std::int32_t* storage,
                              std::size_t capacity, fixed_lut& out) noexcept {
  if (cell_shift < 0 || cell_shift > fixed_lut::max_cell_shift || cal.image_width_px <= 0 || cal.image_height_px <= 0)
    return status::invalid_argument;
  const std::size_t need = fixed_lut::values_for(cal.image_width_px, cal.image_height_px, cell_shift);
  if (storage == nullptr || capacity < need) return status::too_large;
  fixed_lut t;
  t.width_px = cal.image_width_px;
  t.height_px = cal.image_height_px;
  t.cell_shift = cell_shift;
  t.nodes_u = fixed_lut::nodes_for(t.width_px, cell_shift);
  t.nodes_v = fixed_lut::nodes_for(t.height_px, cell_shift);
  for (std::int32_t j = 0; j < t.nodes_v; ++j) {
    for (std::int32_t i = 0; i < t.nodes_u; ++i) {
      std::int32_t* node = storage + 2 * (static_cast<std::ptrdiff_t>(j) * t.nodes_u + i);
      node[0] = node[1] = fixed_lut::invalid_node;
      const result<Eigen::Vector3d> w =
          map_to_world(cal, static_cast<double>(i << cell_shift), static_cast<double>(j << cell_shift));
      if (!w) continue;
      const double x_um = std::round(w->x() * 1000.0), z_um = std::round(w->z() * 1000.0);
      if (std::fabs(x_um) > 2.0e9 || std::fabs(z_um) > 2.0e9) continue;
      node[0] = static_cast<std::int32_t>(x_um);
      node[1] = static_cast<std::int32_t>(z_um);
    }
  }
  t.nodes = storage;
  out = t;
  return status::ok;
}

/// Fills a ray_table (calib/ray_table.hpp) over storage[0, capacity) (int32 values,
/// ray_table::values_for(axis, width, height, pitch_shift) of them) from the exact mapping:
/// for every line of `axis`, map_to_world at each node's pixel, rounded to 1/256 um, and the
/// world laser plane's Y = y0 + yx X + yz Z. invalid_argument for a pitch_shift outside
/// [0, ray_table::max_pitch_shift] or a non-positive image size; too_large for null storage or
/// storage too small. Nodes that do not map, or map beyond +-2^31 / 256 um (8.39 m), are set to
/// invalid_node. Cost: one map_to_world per node (640 x 480 along columns: 0.31 M nodes).
inline status build_ray_table(const sensor_calibration& cal, stripe_axis axis, std::int32_t pitch_shift,
                              std::int32_t* storage, std::size_t capacity, ray_table& out) noexcept {
  if (pitch_shift < 0 || pitch_shift > ray_table::max_pitch_shift || cal.image_width_px <= 0 ||
      cal.image_height_px <= 0)
    return status::invalid_argument;
  const std::size_t need = ray_table::values_for(axis, cal.image_width_px, cal.image_height_px, pitch_shift);
  if (storage == nullptr || capacity < need) return status::too_large;
  ray_table t;
  t.axis = axis;
  t.width_px = cal.image_width_px;
  t.height_px = cal.image_height_px;
  t.pitch_shift = pitch_shift;
  t.nodes_per_line = ray_table::nodes_per_line_for(t.length_px(), pitch_shift);
  const double scale = 1000.0 * (1 << ray_table::node_frac_bits), limit = 2147483000.0;
  for (std::int32_t line = 0; line < t.lines(); ++line) {
    for (std::int32_t k = -1; k <= t.nodes_per_line - 2; ++k) {
      std::int32_t* node = storage + 2 * (static_cast<std::ptrdiff_t>(line) * t.nodes_per_line + k + 1);
      node[0] = node[1] = ray_table::invalid_node;
      const double along = static_cast<double>(k) * static_cast<double>(1 << pitch_shift);
      const double u = axis == stripe_axis::cols ? static_cast<double>(line) : along;
      const double v = axis == stripe_axis::cols ? along : static_cast<double>(line);
      const result<Eigen::Vector3d> w = map_to_world(cal, u, v);
      if (!w) continue;
      const double x = std::round(w->x() * scale), z = std::round(w->z() * scale);
      if (!(std::fabs(x) < limit) || !(std::fabs(z) < limit)) continue;
      node[0] = static_cast<std::int32_t>(x);
      node[1] = static_cast<std::int32_t>(z);
    }
  }
  // The laser plane in the world frame: n_c . (R P + t) = d_c, so (R^T n_c) . P = d_c - n_c . t.
  const Eigen::Vector3d n = cal.world_to_camera.R.transpose() * cal.laser_in_camera.n;
  const double d_um = 1000.0 * (cal.laser_in_camera.d_mm - cal.laser_in_camera.n.dot(cal.world_to_camera.t_mm));
  t.y_known = false;
  if (std::fabs(n.y()) > 1e-3 * n.norm()) {
    const double yx = -n.x() / n.y(), yz = -n.z() / n.y(), y0 = d_um / n.y();
    if (std::fabs(yx) < 1024.0 && std::fabs(yz) < 1024.0 && std::fabs(y0) < 1e15) {
      const double q = static_cast<double>(std::int64_t{1} << ray_table::y_frac_bits);
      t.yx_q20 = static_cast<std::int64_t>(std::llround(yx * q));
      t.yz_q20 = static_cast<std::int64_t>(std::llround(yz * q));
      t.y0_um = static_cast<std::int64_t>(std::llround(y0));
      t.y_known = true;
    }
  }
  t.nodes = storage;
  out = t;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_MAPPING_HPP
