// ridgeline: a calibration's own estimate of how well it maps, so that a result the data do not
// support is flagged instead of returned as if it were good.
//
// Two errors reach a mapped stripe point: the stripe centre's own noise (which even the true
// calibration maps into the world) and the calibration's error. The first is sigma_s |dX/dn|,
// with sigma_s the stripe noise across the stripe (px) and dX/dn the world displacement per
// pixel across it; sigma_s is measured on the calibration's own laser images: on a flat board
// the stripe is a straight line in undistorted coordinates, so the scatter of its points about
// a fitted line is the noise. The second is J C J^T, with C the covariance of the 18 parameters
// (camera, world pose, laser plane; auto_param order) and J = dX/dtheta by central differences
// of map_to_world. The ratio sqrt(1 + calibration^2 / noise^2) predicts what a comparison with
// the truth would find (the sweep, tests/calib/calib_sweep_test.cpp, compares the two).
#ifndef RIDGELINE_CALIB_SELF_CHECK_HPP
#define RIDGELINE_CALIB_SELF_CHECK_HPP

#include <cmath>
#include <cstddef>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/types.hpp"

namespace ridgeline {
namespace calib {

/// The prediction (RMS over the sampled stripe points, um).
struct mapping_uncertainty {
  double calibration_um = 0.0;  ///< from the parameters' covariance
  double noise_um = 0.0;        ///< from the stripe noise, as the true calibration would see it
  double stripe_sigma_px = 0.0; ///< the measured stripe noise across the stripe
  double ratio = 1.0;           ///< sqrt(1 + calibration^2 / noise^2)
  std::size_t samples = 0;
};

/// A predicted ratio above this sets calib_warning::imprecise. Not 2 (the sweep's bound): the
/// prediction is an expectation, and one calibration's actual ratio scatters about it (on the
/// sweep's two-step sensors, predicted 1.53 where 2.32 was measured; tests/calib/
/// calib_sweep_test.cpp). Above 1.5 the calibration's own error exceeds 1.1 x the stripe noise.
inline constexpr double imprecise_ratio_limit = 1.5;

namespace detail {

inline sensor_calibration calibration_of(const sensor_calibration& base, const Eigen::Matrix<double, 18, 1>& t) noexcept {
  sensor_calibration c = base;
  c.camera = camera_intrinsics{t(0), t(1), t(2), t(3), t(4), t(5), t(6), t(7), t(8)};
  c.world_to_camera.R = rotation_from_vector(Eigen::Vector3d(t(9), t(10), t(11)));
  c.world_to_camera.t_mm = Eigen::Vector3d(t(12), t(13), t(14));
  const Eigen::Vector3d q(t(15), t(16), t(17));
  c.laser_in_camera.n = q / q.norm();
  c.laser_in_camera.d_mm = 1.0 / q.norm();
  return c;
}

inline Eigen::Matrix<double, 18, 1> parameters_of(const sensor_calibration& c) noexcept {
  Eigen::Matrix<double, 18, 1> t;
  const Eigen::Vector3d r = vector_from_rotation(c.world_to_camera.R);
  const Eigen::Vector3d q = c.laser_in_camera.n / c.laser_in_camera.d_mm;
  t << c.camera.fx_px, c.camera.fy_px, c.camera.cx_px, c.camera.cy_px, c.camera.k1, c.camera.k2, c.camera.k3,
      c.camera.p1, c.camera.p2, r.x(), r.y(), r.z(), c.world_to_camera.t_mm.x(), c.world_to_camera.t_mm.y(),
      c.world_to_camera.t_mm.z(), q.x(), q.y(), q.z();
  return t;
}

}  // namespace detail

/// Accumulates the stripe noise across the stripe from the laser images of flat boards: per
/// view, a line through the undistorted points (total least squares); add() every view's
/// points, then sigma_px() is the pooled RMS distance in pixels (at the camera's fx).
class stripe_noise_estimate {
 public:
  void add(const camera_intrinsics& cam, const image_point* pts, std::size_t n) noexcept {
    if (pts == nullptr || n < 8) return;
    double m[2] = {0.0, 0.0}, s[3] = {0.0, 0.0, 0.0};
    std::size_t k = 0;
    Eigen::Vector2d first = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const result<Eigen::Vector2d> x = undistort_px(cam, pts[i].u_px, pts[i].v_px);
      if (!x) continue;
      if (k == 0) first = *x;
      const Eigen::Vector2d d = *x - first;  // about the first point: less cancellation
      m[0] += d.x(); m[1] += d.y();
      s[0] += d.x() * d.x(); s[1] += d.x() * d.y(); s[2] += d.y() * d.y();
      ++k;
    }
    if (k < 8) return;
    const double kn = static_cast<double>(k);
    const double cxx = s[0] / kn - m[0] * m[0] / (kn * kn), cxy = s[1] / kn - m[0] * m[1] / (kn * kn),
                 cyy = s[2] / kn - m[1] * m[1] / (kn * kn);
    const double ht = 0.5 * (cxx + cyy), det = cxx * cyy - cxy * cxy;
    const double small = ht - std::sqrt(std::fmax(0.0, ht * ht - det));  // variance across the line
    sum_sq_px_ += std::fmax(0.0, small) * kn * cam.fx_px * cam.fx_px;
    count_ += k > 2 ? k - 2 : 0;  // a line has 2 parameters
  }
  double sigma_px() const noexcept { return count_ ? std::sqrt(sum_sq_px_ / static_cast<double>(count_)) : 0.0; }

 private:
  double sum_sq_px_ = 0.0;
  std::size_t count_ = 0;
};

/// Predicts the mapping error of `cal` over stripe points `pts` (n of them; every
/// n / max_samples-th is used, and each point's neighbours in the array give the stripe's
/// direction, so pass the points of one view in order along the stripe) with the covariance
/// `cov` of the 18 parameters in auto_param order and the stripe noise sigma_px. Points that
/// do not map are skipped; samples 0 when none maps.
inline mapping_uncertainty predict_mapping_uncertainty(const sensor_calibration& cal,
                                                       const Eigen::Matrix<double, 18, 18>& cov,
                                                       const image_point* pts, std::size_t n, double sigma_px,
                                                       std::size_t max_samples = 64) noexcept {
  mapping_uncertainty out;
  out.stripe_sigma_px = sigma_px;
  if (pts == nullptr || n < 3 || max_samples == 0) return out;
  const Eigen::Matrix<double, 18, 1> t0 = detail::parameters_of(cal);
  Eigen::Matrix<double, 18, 1> h;
  for (int j = 0; j < 18; ++j) h(j) = 1e-6 * std::fmax(std::fabs(t0(j)), j < 4 ? 1.0 : 1e-3);  // px for fx..cy, else a floor of 1e-3
  const std::size_t stride = n / max_samples > 0 ? n / max_samples : 1;
  double cal_sum = 0.0, noise_sum = 0.0;
  for (std::size_t i = 1; i + 1 < n; i += stride) {
    const image_point& p = pts[i];
    Eigen::Vector2d along(pts[i + 1].u_px - pts[i - 1].u_px, pts[i + 1].v_px - pts[i - 1].v_px);
    if (!(along.norm() > 1e-9) || along.norm() > 50.0) continue;  // a gap or another view
    const Eigen::Vector2d across = Eigen::Vector2d(-along.y(), along.x()).normalized();
    const result<Eigen::Vector3d> a = map_to_world(cal, p.u_px + 0.5 * across.x(), p.v_px + 0.5 * across.y());
    const result<Eigen::Vector3d> b = map_to_world(cal, p.u_px - 0.5 * across.x(), p.v_px - 0.5 * across.y());
    if (!a || !b) continue;
    Eigen::Matrix<double, 3, 18> J;
    bool ok = true;
    for (int j = 0; j < 18 && ok; ++j) {
      Eigen::Matrix<double, 18, 1> tp = t0, tm = t0;
      tp(j) += h(j);
      tm(j) -= h(j);
      const result<Eigen::Vector3d> xp = map_to_world(detail::calibration_of(cal, tp), p.u_px, p.v_px);
      const result<Eigen::Vector3d> xm = map_to_world(detail::calibration_of(cal, tm), p.u_px, p.v_px);
      if (!xp || !xm) { ok = false; break; }
      J.col(j) = (*xp - *xm) / (2.0 * h(j));
    }
    if (!ok) continue;
    cal_sum += (J * cov * J.transpose()).trace();
    noise_sum += sigma_px * sigma_px * (*a - *b).squaredNorm();
    ++out.samples;
  }
  if (out.samples == 0) return out;
  out.calibration_um = 1000.0 * std::sqrt(cal_sum / static_cast<double>(out.samples));
  out.noise_um = 1000.0 * std::sqrt(noise_sum / static_cast<double>(out.samples));
  out.ratio = out.noise_um > 0.0 ? std::sqrt(1.0 + (out.calibration_um * out.calibration_um) / (out.noise_um * out.noise_um))
                                 : HUGE_VAL;
  return out;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_SELF_CHECK_HPP
