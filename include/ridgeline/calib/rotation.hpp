// ridgeline: rotation vectors (axis times angle, radians) <-> rotation matrices.
#ifndef RIDGELINE_CALIB_ROTATION_HPP
#define RIDGELINE_CALIB_ROTATION_HPP

#include <cmath>

#include <Eigen/Core>
#include <Eigen/LU>  // MatrixBase::inverse(), which Eigen/Core only declares

namespace ridgeline {
namespace calib {

/// Rodrigues' formula: the rotation by |r_rad| radians about r_rad / |r_rad|. Below 1e-9 rad the
/// first-order form I + [r]x is used, which is exact to double precision there.
inline Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& r_rad) noexcept {
  const double theta = r_rad.norm();
  Eigen::Matrix3d k;
  k << 0.0, -r_rad.z(), r_rad.y(), r_rad.z(), 0.0, -r_rad.x(), -r_rad.y(), r_rad.x(), 0.0;
  if (theta < 1e-9) return Eigen::Matrix3d::Identity() + k;
  const double s = std::sin(theta) / theta;
  const double c = (1.0 - std::cos(theta)) / (theta * theta);
  return Eigen::Matrix3d::Identity() + s * k + c * (k * k);
}

/// The rotation of a rotation vector and its three partial derivatives dR / dr_i (Gallego and
/// Yezzi, "A compact formula for the derivative of a 3-D rotation in exponential coordinates",
/// 2015): dR/dr_i = (r_i [r]x + [r x ((I - R) e_i)]x) R / |r|^2; at |r| < 1e-9 the limit
/// [e_i]x, exact to first order there.
inline void rotation_with_derivatives(const Eigen::Vector3d& r_rad, Eigen::Matrix3d& R, Eigen::Matrix3d (&dR)[3]) noexcept {
  R = rotation_from_vector(r_rad);
  const auto skew = [](const Eigen::Vector3d& a) noexcept {
    Eigen::Matrix3d k;
    k << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
    return k;
  };
  const double n2 = r_rad.squaredNorm();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(i);
    if (n2 < 1e-18) { dR[i] = skew(e); continue; }
    const Eigen::Vector3d a = (Eigen::Matrix3d::Identity() - R) * e;
    const Eigen::Vector3d w(r_rad.y() * a.z() - r_rad.z() * a.y(), r_rad.z() * a.x() - r_rad.x() * a.z(),
                            r_rad.x() * a.y() - r_rad.y() * a.x());  // r x a (no Eigen/Geometry here)
    dR[i] = ((r_rad(i) * skew(r_rad) + skew(w)) / n2) * R;
  }
}

/// The rotation vector (radians) of a rotation matrix, angle in [0, pi].
inline Eigen::Vector3d vector_from_rotation(const Eigen::Matrix3d& R) noexcept {
  const double cos_theta = std::fmax(-1.0, std::fmin(1.0, 0.5 * (R.trace() - 1.0)));
  const double theta = std::acos(cos_theta);
  const Eigen::Vector3d w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  if (theta < 1e-9) return 0.5 * w;
  if (std::sin(theta) < 1e-6) {
    // Near pi: the axis from the largest diagonal of (R + I) / 2 = a a^T.
    const Eigen::Matrix3d a = 0.5 * (R + Eigen::Matrix3d::Identity());
    int i = 0;
    if (a(1, 1) > a(i, i)) i = 1;
    if (a(2, 2) > a(i, i)) i = 2;
    Eigen::Vector3d axis = a.col(i) / std::sqrt(std::fmax(a(i, i), 1e-300));
    return theta * axis.normalized();
  }
  return (theta / (2.0 * std::sin(theta))) * w;
}

/// The nearest rotation (Frobenius norm) to a 3x3 matrix, by polar iteration; for matrices
/// that are already close to a rotation (a homography's columns, a DLT's rotation).
inline Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& M) noexcept {
  // Newton's polar iteration X <- (X + X^-T) / 2 converges quadratically for det(M) > 0.
  Eigen::Matrix3d X = M;
  for (int i = 0; i < 30; ++i) {
    const Eigen::Matrix3d next = 0.5 * (X + X.inverse().transpose());
    const double change = (next - X).norm();
    X = next;
    if (change < 1e-15) break;
  }
  return X;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_ROTATION_HPP
