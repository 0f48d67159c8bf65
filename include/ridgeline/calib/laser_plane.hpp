// ridgeline: fitting a plane to 3-D points (the laser plane), streaming: the points are added one
// by one to a fixed-size accumulator and the plane is the eigenvector of the smallest
// eigenvalue of the 3x3 scatter matrix (PCA / total least squares).
#ifndef RIDGELINE_CALIB_LASER_PLANE_HPP
#define RIDGELINE_CALIB_LASER_PLANE_HPP

#include <cmath>
#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/sym_eigen.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// Sums for a plane fit. The first point is the reference the others are taken relative to, so
/// the sums stay well conditioned far from the origin.
class plane_accumulator {
 public:
  void add(const Eigen::Vector3d& x_mm) noexcept {
    if (count_ == 0) ref_ = x_mm;
    const Eigen::Vector3d d = x_mm - ref_;
    sum_ += d;
    outer_.noalias() += d * d.transpose();
    ++count_;
  }
  std::size_t count() const noexcept { return count_; }

  /// The plane n . X = d_mm (|n| = 1, oriented so that d_mm >= 0: the origin, the camera centre
  /// in the camera frame, on the negative side). invalid_argument for fewer than 3 points or
  /// points that do not span a plane (collinear: the middle eigenvalue of the scatter below
  /// 1e-10 of the largest); `rms_mm`, when given, receives the RMS point-plane distance.
  result<plane> fit(double* rms_mm = nullptr) const noexcept {
    if (count_ < 3) return status::invalid_argument;
    const double n = static_cast<double>(count_);
    const Eigen::Vector3d mean = sum_ / n;
    const Eigen::Matrix3d scatter = outer_ - n * mean * mean.transpose();
    symmetric_eigen<3> es(scatter);
    if (es.info() != Eigen::Success) return status::numeric_failure;
    const Eigen::Vector3d ev = es.eigenvalues();
    if (!(ev(1) > 1e-10 * ev(2))) return status::invalid_argument;
    plane p;
    p.n = es.eigenvectors().col(0).normalized();
    const Eigen::Vector3d centroid = ref_ + mean;
    p.d_mm = p.n.dot(centroid);
    if (p.d_mm < 0.0) { p.n = -p.n; p.d_mm = -p.d_mm; }
    if (rms_mm) *rms_mm = std::sqrt(std::fmax(0.0, ev(0)) / n);
    return p;
  }

 private:
  Eigen::Vector3d ref_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer_ = Eigen::Matrix3d::Zero();
  std::size_t count_ = 0;
};

/// Signed distance (mm) of a point from a plane: n . X - d.
inline double plane_distance_mm(const plane& p, const Eigen::Vector3d& x_mm) noexcept {
  return p.n.dot(x_mm) - p.d_mm;
}

/// The plane in another frame: for X_b = R X_a + t, a plane n . X_a = d becomes
/// (R n) . X_b = d + (R n) . t.
inline plane transform_plane(const plane& p, const Eigen::Matrix3d& R, const Eigen::Vector3d& t_mm) noexcept {
  plane q;
  q.n = R * p.n;
  q.d_mm = p.d_mm + q.n.dot(t_mm);
  return q;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_LASER_PLANE_HPP
