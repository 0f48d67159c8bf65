// ridgeline: linear initialisation of a camera: the plane homography (normalised DLT), Zhang's
// closed-form intrinsics from >= 3 non-parallel views, the pose from a homography, and the 3-D
// DLT of a projection matrix from non-coplanar points with its K [R | t] decomposition.
// None of these model distortion; they only start the Levenberg-Marquardt refinement.
#ifndef RIDGELINE_CALIB_HOMOGRAPHY_HPP
#define RIDGELINE_CALIB_HOMOGRAPHY_HPP

#include <cmath>
#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/calib/sym_eigen.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// One correspondence of two planes: (x, y) on the source, (u, v) on the target (board mm ->
/// image px for a board homography; the other way round for image -> board interpolation).
struct point_pair {
  double x = 0.0, y = 0.0;
  double u = 0.0, v = 0.0;
};

namespace detail {
/// Hartley normalisation of 2-D points: centroid to the origin, mean distance sqrt(2).
template <typename Get>
inline bool normalization_2d(std::size_t n, Get&& get, Eigen::Matrix3d& T) noexcept {
  double mx = 0.0, my = 0.0;
  for (std::size_t i = 0; i < n; ++i) { const Eigen::Vector2d p = get(i); mx += p.x(); my += p.y(); }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) { const Eigen::Vector2d p = get(i); mean += std::hypot(p.x() - mx, p.y() - my); }
  mean /= static_cast<double>(n);
  if (!(mean > 1e-300)) return false;
  const double s = std::sqrt(2.0) / mean;
  T << s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0;
  return true;
}
}  // namespace detail

/// True when the source points (x, y) of the pairs span a plane: the smaller eigenvalue of their
/// 2x2 scatter is above `relative` times the larger (default 1e-6). Collinear or repeated
/// points give no homography.
template <typename Get>
inline bool pairs_span_plane_fn(std::size_t n, Get&& get, double relative = 1e-6) noexcept {
  if (n < 3) return false;
  double mx = 0.0, my = 0.0;
  for (std::size_t i = 0; i < n; ++i) { const point_pair q = get(i); mx += q.x; my += q.y; }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
  double sxx = 0.0, sxy = 0.0, syy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const point_pair q = get(i);
    const double dx = q.x - mx, dy = q.y - my;
    sxx += dx * dx; sxy += dx * dy; syy += dy * dy;
  }
  const double tr = sxx + syy, det = sxx * syy - sxy * sxy;
  const double disc = std::sqrt(std::fmax(0.0, 0.25 * tr * tr - det));
  const double big = 0.5 * tr + disc, small = 0.5 * tr - disc;
  return big > 0.0 && small > relative * big;
}
inline bool pairs_span_plane(const point_pair* pairs, std::size_t n, double relative = 1e-6) noexcept {
  return pairs != nullptr && pairs_span_plane_fn(n, [&](std::size_t i) { return pairs[i]; }, relative);
}

/// The homography H with (u, v, 1) ~ H (x, y, 1) from n >= 4 pairs: normalised DLT (Hartley),
/// the normal equations A^T A (9x9) accumulated pair by pair and solved by the eigenvector of
/// the smallest eigenvalue. Scaled so that H(2, 2) = 1 where possible (else |H| = 1).
/// invalid_argument for fewer than 4 pairs or collinear source or target points;
/// numeric_failure when the solution is not unique (smallest eigenvalue not isolated).
/// fit_homography_fn takes the pairs from get(i) -> point_pair, i < n, instead of an array.
template <typename Get>
inline result<Eigen::Matrix3d> fit_homography_fn(std::size_t n, Get&& get) noexcept {
  if (n < 4) return status::invalid_argument;
  if (!pairs_span_plane_fn(n, get)) return status::invalid_argument;
  const auto swapped = [&](std::size_t i) { const point_pair q = get(i); return point_pair{q.u, q.v, q.x, q.y}; };
  if (!pairs_span_plane_fn(n, swapped)) return status::invalid_argument;
  Eigen::Matrix3d Ts, Tt;
  if (!detail::normalization_2d(n, [&](std::size_t i) { const point_pair q = get(i); return Eigen::Vector2d(q.x, q.y); }, Ts) ||
      !detail::normalization_2d(n, [&](std::size_t i) { const point_pair q = get(i); return Eigen::Vector2d(q.u, q.v); }, Tt))
    return status::invalid_argument;
  Eigen::Matrix<double, 9, 9> ata = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const point_pair q = get(i);
    const Eigen::Vector3d s = Ts * Eigen::Vector3d(q.x, q.y, 1.0);
    const Eigen::Vector3d t = Tt * Eigen::Vector3d(q.u, q.v, 1.0);
    Eigen::Matrix<double, 9, 1> r1, r2;
    r1 << s.x(), s.y(), 1.0, 0.0, 0.0, 0.0, -t.x() * s.x(), -t.x() * s.y(), -t.x();
    r2 << 0.0, 0.0, 0.0, s.x(), s.y(), 1.0, -t.y() * s.x(), -t.y() * s.y(), -t.y();
    ata.noalias() += r1 * r1.transpose();
    ata.noalias() += r2 * r2.transpose();
  }
  symmetric_eigen<9> es(ata);
  if (es.info() != Eigen::Success) return status::numeric_failure;
  const Eigen::Matrix<double, 9, 1> ev = es.eigenvalues();
  if (n > 4 && !(ev(1) > 1e-12 * ev(8))) return status::numeric_failure;
  const Eigen::Matrix<double, 9, 1> h = es.eigenvectors().col(0);
  Eigen::Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Eigen::Matrix3d H = Tt.inverse() * Hn * Ts;
  if (std::fabs(H(2, 2)) > 1e-12 * H.norm()) H /= H(2, 2);
  else H /= H.norm();
  if (!H.allFinite()) return status::numeric_failure;
  return H;
}
inline result<Eigen::Matrix3d> fit_homography(const point_pair* pairs, std::size_t n) noexcept {
  if (pairs == nullptr) return status::invalid_argument;
  return fit_homography_fn(n, [&](std::size_t i) { return pairs[i]; });
}

/// Applies a homography to a point: (u, v) of H (x, y, 1). Returns false at infinity.
inline bool apply_homography(const Eigen::Matrix3d& H, double x, double y, double& u, double& v) noexcept {
  const Eigen::Vector3d p = H * Eigen::Vector3d(x, y, 1.0);
  if (!(std::fabs(p.z()) > 1e-300)) return false;
  u = p.x() / p.z();
  v = p.y() / p.z();
  return true;
}

namespace detail {
// Zhang (2000), eq. 8: v_ij of one homography, so that h_i^T B h_j = v_ij^T b.
inline Eigen::Matrix<double, 6, 1> zhang_v(const Eigen::Matrix3d& H, int i, int j) noexcept {
  Eigen::Matrix<double, 6, 1> v;
  v << H(0, i) * H(0, j), H(0, i) * H(1, j) + H(1, i) * H(0, j), H(1, i) * H(1, j),
      H(2, i) * H(0, j) + H(0, i) * H(2, j), H(2, i) * H(1, j) + H(1, i) * H(2, j), H(2, i) * H(2, j);
  return v;
}
}  // namespace detail

/// Zhang's closed-form intrinsics (skew dropped, no distortion) from n >= 3 board -> image
/// homographies of non-parallel board poses. invalid_argument for fewer than 3 or for poses
/// whose constraints are degenerate (parallel boards: the two smallest eigenvalues of V^T V are
/// not separated); numeric_failure when the recovered B is not positive definite (noise).
inline result<camera_intrinsics> zhang_intrinsics(const Eigen::Matrix3d* H, std::size_t n) noexcept {
  if (H == nullptr || n < 3) return status::invalid_argument;
  // Pixel coordinates are scaled to about 1 first (N H): the constraints are then balanced.
  double scale = 0.0;
  for (std::size_t k = 0; k < n; ++k) scale += std::fabs(H[k](0, 2)) + std::fabs(H[k](1, 2));
  scale = scale > 0.0 ? static_cast<double>(2 * n) / scale : 1.0;
  const Eigen::Matrix3d N = Eigen::Vector3d(scale, scale, 1.0).asDiagonal();
  Eigen::Matrix<double, 6, 6> vtv = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Matrix3d h = N * H[k];
    h /= h.norm();
    const Eigen::Matrix<double, 6, 1> a = detail::zhang_v(h, 0, 1);
    const Eigen::Matrix<double, 6, 1> b = detail::zhang_v(h, 0, 0) - detail::zhang_v(h, 1, 1);
    vtv.noalias() += a * a.transpose();
    vtv.noalias() += b * b.transpose();
  }
  symmetric_eigen<6> es(vtv);
  if (es.info() != Eigen::Success) return status::numeric_failure;
  if (!(es.eigenvalues()(1) > 1e-9 * es.eigenvalues()(5))) return status::invalid_argument;
  Eigen::Matrix<double, 6, 1> b = es.eigenvectors().col(0);
  if (b(0) < 0.0) b = -b;
  const double B11 = b(0), B12 = b(1), B22 = b(2), B13 = b(3), B23 = b(4), B33 = b(5);
  const double den = B11 * B22 - B12 * B12;
  if (!(den > 0.0) || !(B11 > 0.0)) return status::numeric_failure;
  // Zhang (2000), appendix B.
  const double v0 = (B12 * B13 - B11 * B23) / den;
  const double lambda = B33 - (B13 * B13 + v0 * (B12 * B13 - B11 * B23)) / B11;
  if (!(lambda / B11 > 0.0)) return status::numeric_failure;
  const double alpha = std::sqrt(lambda / B11);
  const double beta = std::sqrt(lambda * B11 / den);
  const double gamma = -B12 * alpha * alpha * beta / lambda;
  const double u0 = gamma * v0 / beta - B13 * alpha * alpha / lambda;
  camera_intrinsics c{};
  c.fx_px = alpha / scale;
  c.fy_px = beta / scale;
  c.cx_px = u0 / scale;
  c.cy_px = v0 / scale;
  if (!std::isfinite(c.fx_px) || !std::isfinite(c.fy_px) || !std::isfinite(c.cx_px) || !std::isfinite(c.cy_px))
    return status::numeric_failure;
  return c;
}

/// The board -> camera pose from a board -> image homography and the pinhole intrinsics
/// (Zhang 2000, sect. 3.1): r1 = l K^-1 h1, r2 = l K^-1 h2, t = l K^-1 h3, R made orthonormal,
/// the board in front of the camera. numeric_failure for a degenerate homography.
inline result<pose> pose_from_homography(const Eigen::Matrix3d& H, const camera_intrinsics& c) noexcept {
  Eigen::Matrix3d K;
  K << c.fx_px, 0.0, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0;
  const Eigen::Matrix3d M = K.inverse() * H;
  const double n1 = M.col(0).norm(), n2 = M.col(1).norm();
  if (!(n1 > 0.0 && n2 > 0.0)) return status::numeric_failure;
  double l = 2.0 / (n1 + n2);
  if (M(2, 2) * l < 0.0) l = -l;  // the board origin in front of the camera (t_z > 0)
  Eigen::Matrix3d R0;
  R0.col(0) = l * M.col(0);
  R0.col(1) = l * M.col(1);
  R0.col(2) = R0.col(0).cross(R0.col(1));
  pose p;
  p.R = nearest_rotation(R0);
  p.t_mm = l * M.col(2);
  if (!p.R.allFinite() || !p.t_mm.allFinite()) return status::numeric_failure;
  return p;
}

/// A 3-D <-> image correspondence for the projection-matrix DLT.
struct point_correspondence {
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
  double u_px = 0.0, v_px = 0.0;
};

/// Intrinsics and pose from the DLT of the 3x4 projection matrix P ~ K [R | t] over n >= 6
/// non-coplanar points (normalised: image points to mean distance sqrt(2), 3-D points to
/// sqrt(3); the 12x12 normal equations accumulated point by point), then P = K [R | t] by an RQ
/// decomposition with positive focal lengths; the skew of K is dropped.
/// invalid_argument for fewer than 6 points or points that do not span 3-D (coplanar: the
/// smallest eigenvalue of their 3x3 scatter below 1e-9 of the largest); numeric_failure when the
/// smallest singular vector is not isolated or the decomposition degenerates.
/// projection_dlt_fn takes the points from get(i) -> point_correspondence, i < n.
template <typename Get>
inline status projection_dlt_fn(std::size_t n, Get&& get, camera_intrinsics& cam_out, pose& pose_out) noexcept {
  if (n < 6) return status::invalid_argument;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector2d mean2 = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const point_correspondence q = get(i);
    mean += Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm);
    mean2 += Eigen::Vector2d(q.u_px, q.v_px);
  }
  mean /= static_cast<double>(n);
  mean2 /= static_cast<double>(n);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  double d3 = 0.0, d2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const point_correspondence q = get(i);
    const Eigen::Vector3d d = Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm) - mean;
    scatter.noalias() += d * d.transpose();
    d3 += d.norm();
    d2 += (Eigen::Vector2d(q.u_px, q.v_px) - mean2).norm();
  }
  symmetric_eigen<3> sc(scatter);
  if (!(sc.eigenvalues()(0) > 1e-9 * sc.eigenvalues()(2))) return status::invalid_argument;
  if (!(d3 > 0.0 && d2 > 0.0)) return status::invalid_argument;
  const double s3 = std::sqrt(3.0) * static_cast<double>(n) / d3;
  const double s2 = std::sqrt(2.0) * static_cast<double>(n) / d2;
  Eigen::Matrix<double, 12, 12> ata = Eigen::Matrix<double, 12, 12>::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const point_correspondence q = get(i);
    const Eigen::Vector3d X = s3 * (Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm) - mean);
    const double u = s2 * (q.u_px - mean2.x()), v = s2 * (q.v_px - mean2.y());
    Eigen::Matrix<double, 12, 1> r1, r2;
    r1 << X.x(), X.y(), X.z(), 1.0, 0.0, 0.0, 0.0, 0.0, -u * X.x(), -u * X.y(), -u * X.z(), -u;
    r2 << 0.0, 0.0, 0.0, 0.0, X.x(), X.y(), X.z(), 1.0, -v * X.x(), -v * X.y(), -v * X.z(), -v;
    ata.noalias() += r1 * r1.transpose();
    ata.noalias() += r2 * r2.transpose();
  }
  symmetric_eigen<12> es(ata);
  if (es.info() != Eigen::Success) return status::numeric_failure;
  if (!(es.eigenvalues()(1) > 1e-12 * es.eigenvalues()(11))) return status::numeric_failure;
  const Eigen::Matrix<double, 12, 1> p = es.eigenvectors().col(0);
  Eigen::Matrix<double, 3, 4> Pn;
  Pn << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), p(8), p(9), p(10), p(11);
  // Undo the normalisations: P = T2^-1 Pn T3.
  Eigen::Matrix3d T2inv;
  T2inv << 1.0 / s2, 0.0, mean2.x(), 0.0, 1.0 / s2, mean2.y(), 0.0, 0.0, 1.0;
  Eigen::Matrix4d T3 = Eigen::Matrix4d::Identity();
  T3.topLeftCorner<3, 3>() *= s3;
  T3.topRightCorner<3, 1>() = -s3 * mean;
  Eigen::Matrix<double, 3, 4> P = T2inv * Pn * T3;
  Eigen::Matrix3d M = P.leftCols<3>();
  if (M.determinant() < 0.0) { P = -P; M = -M; }
  // RQ decomposition M = K R (K upper triangular, R orthonormal) by Gram-Schmidt on the rows
  // of M from the last one up: row 3 of M is K33 r3, row 2 is K22 r2 + K23 r3, row 1 is
  // K11 r1 + K12 r2 + K13 r3. (Eigen's HouseholderQR would do it too, at a compile cost of about
  // 1.5 s in every file that includes this header.)
  Eigen::Matrix3d K = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d R;
  for (int i = 2; i >= 0; --i) {
    Eigen::Vector3d r = M.row(i).transpose();
    for (int k = i + 1; k < 3; ++k) {
      K(i, k) = r.dot(R.row(k).transpose());
      r -= K(i, k) * R.row(k).transpose();
    }
    K(i, i) = r.norm();
    if (!(K(i, i) > 0.0)) return status::numeric_failure;
    R.row(i) = (r / K(i, i)).transpose();
  }
  for (int i = 0; i < 3; ++i) {
    if (K(i, i) < 0.0) { K.col(i) = -K.col(i); R.row(i) = -R.row(i); }
  }
  if (!(K(2, 2) > 0.0) || R.determinant() < 0.0) return status::numeric_failure;
  const Eigen::Vector3d t = K.inverse() * P.col(3);
  K /= K(2, 2);
  camera_intrinsics c{};
  c.fx_px = K(0, 0);
  c.fy_px = K(1, 1);
  c.cx_px = K(0, 2);
  c.cy_px = K(1, 2);
  pose_out.R = nearest_rotation(R);
  pose_out.t_mm = t;
  cam_out = c;
  if (!pose_out.R.allFinite() || !t.allFinite() || !(c.fx_px > 0.0 && c.fy_px > 0.0)) return status::numeric_failure;
  return status::ok;
}
inline status projection_dlt(const point_correspondence* pts, std::size_t n, camera_intrinsics& cam_out,
                             pose& pose_out) noexcept {
  if (pts == nullptr) return status::invalid_argument;
  return projection_dlt_fn(n, [&](std::size_t i) { return pts[i]; }, cam_out, pose_out);
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_HOMOGRAPHY_HPP
