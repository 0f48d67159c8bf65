// ridgeline: eigen-decomposition of a small symmetric matrix by cyclic Jacobi rotations.
//
// Why not Eigen::SelfAdjointEigenSolver: every fixed size of it costs about 4.5 s of compiler
// front-end per translation unit (measured with g++ 12), and calibration needs several sizes
// (3, 6, 9, 12) in inline code that every including file compiles. This template is a few
// loops: cheap to compile, allocation-free, accurate to rounding for the small, well-scaled
// normal matrices calibration builds (tested against Eigen's solver).
#ifndef RIDGELINE_CALIB_SYM_EIGEN_HPP
#define RIDGELINE_CALIB_SYM_EIGEN_HPP

#include <cmath>

#include <Eigen/Core>

namespace ridgeline {
namespace calib {

/// Eigenvalues (ascending) and eigenvectors (columns, orthonormal) of a symmetric N x N matrix;
/// only the lower triangle's mirror image is assumed, the input is read whole. The interface is
/// the part of Eigen::SelfAdjointEigenSolver that ridgeline uses.
template <int N>
class symmetric_eigen {
  static_assert(N >= 1 && N <= 32, "symmetric_eigen is meant for small matrices (1..32).");

 public:
  using matrix = Eigen::Matrix<double, N, N>;
  using vector = Eigen::Matrix<double, N, 1>;

  explicit symmetric_eigen(const matrix& a_in) noexcept { compute(a_in); }

  /// Eigen::Success, or Eigen::NoConvergence when 100 sweeps did not diagonalise the matrix
  /// (or it held a non-finite value).
  Eigen::ComputationInfo info() const noexcept { return info_; }
  const vector& eigenvalues() const noexcept { return values_; }
  const matrix& eigenvectors() const noexcept { return vectors_; }

 private:
  void compute(const matrix& a_in) noexcept {
    double a[N][N];
    double v[N][N];
    double scale = 0.0;
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) {
        a[i][j] = 0.5 * (a_in(i, j) + a_in(j, i));
        v[i][j] = i == j ? 1.0 : 0.0;
        scale += a[i][j] * a[i][j];
      }
    info_ = Eigen::NoConvergence;
    if (std::isfinite(scale)) {
      for (int sweep = 0; sweep < 100; ++sweep) {
        double off = 0.0;
        for (int p = 0; p < N; ++p)
          for (int q = p + 1; q < N; ++q) off += a[p][q] * a[p][q];
        if (off <= 1e-32 * scale) {
          info_ = Eigen::Success;
          break;
        }
        for (int p = 0; p < N; ++p)
          for (int q = p + 1; q < N; ++q) {
            const double apq = a[p][q];
            if (apq == 0.0) continue;
            // The rotation that zeroes a[p][q]: cot(2 phi) = (a_qq - a_pp) / (2 a_pq).
            const double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
            const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
            const double c = 1.0 / std::sqrt(t * t + 1.0);
            const double s = t * c;
            for (int k = 0; k < N; ++k) {  // A <- A J
              const double akp = a[k][p], akq = a[k][q];
              a[k][p] = c * akp - s * akq;
              a[k][q] = s * akp + c * akq;
            }
            for (int k = 0; k < N; ++k) {  // A <- J^T A
              const double apk = a[p][k], aqk = a[q][k];
              a[p][k] = c * apk - s * aqk;
              a[q][k] = s * apk + c * aqk;
            }
            for (int k = 0; k < N; ++k) {  // V <- V J
              const double vkp = v[k][p], vkq = v[k][q];
              v[k][p] = c * vkp - s * vkq;
              v[k][q] = s * vkp + c * vkq;
            }
          }
      }
    }
    // Ascending order (selection sort: N is small).
    int order[N];
    for (int i = 0; i < N; ++i) order[i] = i;
    for (int i = 0; i < N; ++i)
      for (int j = i + 1; j < N; ++j)
        if (a[order[j]][order[j]] < a[order[i]][order[i]]) {
          const int t = order[i];
          order[i] = order[j];
          order[j] = t;
        }
    for (int i = 0; i < N; ++i) {
      values_(i) = a[order[i]][order[i]];
      for (int k = 0; k < N; ++k) vectors_(k, i) = v[k][order[i]];
    }
  }

  vector values_ = vector::Zero();
  matrix vectors_ = matrix::Identity();
  Eigen::ComputationInfo info_ = Eigen::NoConvergence;
};

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_SYM_EIGEN_HPP
