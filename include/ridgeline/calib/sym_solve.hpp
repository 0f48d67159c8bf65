// ridgeline: solve A x = b for a small symmetric positive definite A (the damped normal
// equations of eq. 6, and their inverse for the parameter covariance) by an LDL^T
// factorisation.
//
// Why not Eigen::LDLT: each fixed size of it is a deep template instantiation (pivoting,
// blocked updates, expression templates for every solve), and calibration needs several sizes
// (5, 6, 9, 18) in inline code that every including file compiles; with it, one translation unit
// holding the automatic calibration took about 30 s to build at -O2. The factorisation here is
// one non-template routine over a row-major array, shared by every size; the template is a thin
// wrapper with the part of Eigen::LDLT's interface that ridgeline uses. No pivoting: the
// matrices it is given are normal matrices (symmetric positive semi-definite), damped or with
// fixed parameters replaced by identity rows; a pivot below `relative_pivot_floor` times the
// largest diagonal element means "singular" (Eigen::NumericalIssue), never a garbage solution.
#ifndef RIDGELINE_CALIB_SYM_SOLVE_HPP
#define RIDGELINE_CALIB_SYM_SOLVE_HPP

#include <cmath>

#include <Eigen/Core>

namespace ridgeline {
namespace calib {
namespace detail {

/// A pivot d_j <= relative_pivot_floor * max_i |A_ii| (or not finite) fails the factorisation.
constexpr double relative_pivot_floor = 1e-14;

/// In place: the strictly lower triangle of the n x n row-major `a` becomes L (unit diagonal),
/// its diagonal D. Reads the lower triangle only. False when A is not (numerically) positive
/// definite.
inline bool ldlt_factor(double* a, int n) noexcept {
  double max_diag = 0.0;
  for (int i = 0; i < n; ++i) max_diag = std::fmax(max_diag, std::fabs(a[i * n + i]));
  if (!(max_diag > 0.0) || !std::isfinite(max_diag)) return false;
  const double floor = relative_pivot_floor * max_diag;
  for (int j = 0; j < n; ++j) {
    double d = a[j * n + j];
    for (int k = 0; k < j; ++k) d -= a[j * n + k] * a[j * n + k] * a[k * n + k];
    if (!(d > floor) || !std::isfinite(d)) return false;
    a[j * n + j] = d;
    for (int i = j + 1; i < n; ++i) {
      double s = a[i * n + j];
      for (int k = 0; k < j; ++k) s -= a[i * n + k] * a[j * n + k] * a[k * n + k];
      a[i * n + j] = s / d;
    }
  }
  return true;
}

/// Solves L D L^T x = b in place for `nrhs` right-hand sides stored as the columns of the
/// n x nrhs row-major `b`.
inline void ldlt_solve_in_place(const double* f, int n, double* b, int nrhs) noexcept {
  for (int c = 0; c < nrhs; ++c) {
    for (int i = 0; i < n; ++i) {  // L y = b
      double s = b[i * nrhs + c];
      for (int k = 0; k < i; ++k) s -= f[i * n + k] * b[k * nrhs + c];
      b[i * nrhs + c] = s;
    }
    for (int i = 0; i < n; ++i) b[i * nrhs + c] /= f[i * n + i];  // D z = y
    for (int i = n - 1; i >= 0; --i) {  // L^T x = z
      double s = b[i * nrhs + c];
      for (int k = i + 1; k < n; ++k) s -= f[k * n + i] * b[k * nrhs + c];
      b[i * nrhs + c] = s;
    }
  }
}

}  // namespace detail

/// LDL^T of a symmetric positive definite N x N matrix. info() is Eigen::Success or
/// Eigen::NumericalIssue (not positive definite to the pivot floor, or not finite); solve() of a
/// failed factorisation returns NaN, so that a caller checking allFinite() also notices.
template <int N>
class symmetric_solver {
  static_assert(N >= 1 && N <= 64, "symmetric_solver is meant for small matrices (1..64).");

 public:
  using matrix = Eigen::Matrix<double, N, N>;
  using vector = Eigen::Matrix<double, N, 1>;

  explicit symmetric_solver(const matrix& a) noexcept {
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) f_[i * N + j] = a(i, j);
    ok_ = detail::ldlt_factor(f_, N);
  }

  Eigen::ComputationInfo info() const noexcept { return ok_ ? Eigen::Success : Eigen::NumericalIssue; }

  template <int C>
  Eigen::Matrix<double, N, C> solve(const Eigen::Matrix<double, N, C>& b) const noexcept {
    static_assert(C >= 1, "solve() takes fixed-size right-hand sides.");
    Eigen::Matrix<double, N, C> x;
    if (!ok_) {
      x.setConstant(std::nan(""));
      return x;
    }
    double buf[N * C];
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < C; ++c) buf[i * C + c] = b(i, c);
    detail::ldlt_solve_in_place(f_, N, buf, C);
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < C; ++c) x(i, c) = buf[i * C + c];
    return x;
  }

  /// A^-1 (for covariances).
  matrix inverse() const noexcept { return solve(matrix(matrix::Identity())); }

 private:
  double f_[N * N];
  bool ok_ = false;
};

/// Solves A x = b with A scaled to a unit diagonal first (D^-1 A D^-1 y = D^-1 b, x = D^-1 y),
/// so that the pivot test compares like with like whatever the unknowns' units. Rows with a
/// zero diagonal give x_j = 0 (an unobserved or fixed unknown). False when the scaled matrix is
/// not positive definite or the result is not finite.
template <int N>
inline bool equilibrated_solve(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, 1>& b,
                               Eigen::Matrix<double, N, 1>& x) noexcept {
  Eigen::Matrix<double, N, 1> d;
  for (int j = 0; j < N; ++j) d(j) = A(j, j) > 0.0 ? std::sqrt(A(j, j)) : 0.0;
  Eigen::Matrix<double, N, N> S;
  Eigen::Matrix<double, N, 1> c;
  for (int i = 0; i < N; ++i) {
    c(i) = d(i) > 0.0 ? b(i) / d(i) : 0.0;
    for (int j = 0; j < N; ++j) S(i, j) = d(i) > 0.0 && d(j) > 0.0 ? A(i, j) / (d(i) * d(j)) : (i == j ? 1.0 : 0.0);
  }
  const symmetric_solver<N> l(S);
  if (l.info() != Eigen::Success) return false;
  x = l.solve(c);
  for (int j = 0; j < N; ++j) x(j) = d(j) > 0.0 ? x(j) / d(j) : 0.0;
  return x.allFinite();
}

/// A^-1 by equilibrated_solve's scaling; rows and columns with a zero diagonal stay 0.
template <int N>
inline bool equilibrated_inverse(const Eigen::Matrix<double, N, N>& A, Eigen::Matrix<double, N, N>& inv) noexcept {
  Eigen::Matrix<double, N, 1> d;
  for (int j = 0; j < N; ++j) d(j) = A(j, j) > 0.0 ? std::sqrt(A(j, j)) : 0.0;
  Eigen::Matrix<double, N, N> S;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) S(i, j) = d(i) > 0.0 && d(j) > 0.0 ? A(i, j) / (d(i) * d(j)) : (i == j ? 1.0 : 0.0);
  const symmetric_solver<N> l(S);
  if (l.info() != Eigen::Success) return false;
  inv = l.inverse();
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) inv(i, j) = d(i) > 0.0 && d(j) > 0.0 ? inv(i, j) / (d(i) * d(j)) : 0.0;
  return inv.allFinite();
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_SYM_SOLVE_HPP
