// ridgeline: what a least-squares solution's normal matrix says about its parameters: the
// covariance, which parameters the data cannot determine, and the most correlated pair.
//
// Why equilibrate: calibration parameters span many orders of magnitude (a focal length of
// 2000 px beside a k3 whose effect at the edge of the data is r^6 ~ 1e-4), so the raw normal
// matrix's diagonal spans 13 orders and a relative pivot test on it fails for reasons that have
// nothing to do with the data. Scaled to a unit diagonal, D^-1 A D^-1 (D = sqrt(diag A)), the
// matrix is a correlation-like matrix whose eigenvalues measure only how far the parameters'
// effects are from being linearly dependent, whatever their units; its smallest eigenvalue is
// invariant to any rescaling of the parameters.
#ifndef RIDGELINE_CALIB_COVARIANCE_HPP
#define RIDGELINE_CALIB_COVARIANCE_HPP

#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "ridgeline/calib/sym_eigen.hpp"
#include "ridgeline/calib/sym_solve.hpp"

namespace ridgeline {
namespace calib {

/// The covariance of a least-squares solution and what it says.
template <int N>
struct covariance_summary {
  /// s^2 A^-1 over the determined parameters, in the problem's units; rows and columns of
  /// fixed and ill-determined parameters are 0.
  Eigen::Matrix<double, N, N> covariance = Eigen::Matrix<double, N, N>::Zero();
  /// Standard deviations: 0 for a fixed parameter, NaN for an ill-determined one. The sigmas of
  /// the others are conditional on the ill-determined ones being held where they are.
  Eigen::Matrix<double, N, 1> sigma = Eigen::Matrix<double, N, 1>::Zero();
  std::uint64_t ill_determined_mask = 0;  ///< bit j: free, but the data do not determine it
  /// Smallest eigenvalue of the unit-diagonal normal matrix over the free parameters (1: the
  /// parameters' effects are orthogonal; 0: linearly dependent).
  double min_relative_eigenvalue = 1.0;
  int correlated_i = -1;   ///< the most correlated pair of determined parameters (i < j), or -1
  int correlated_j = -1;
  double correlation = 0.0;  ///< their correlation coefficient, -1..1
  bool ok = false;           ///< the analysis ran (false: non-finite input or no free parameter)
};

/// Analyses the normal matrix A = J^T W J (problem units) of a solution: parameters whose bit is
/// clear in `free_mask`, or whose diagonal is 0 (nothing depends on them), count as fixed. A
/// parameter is ill-determined when it takes part (squared eigenvector component >= 0.1) in a
/// direction whose relative eigenvalue is below `min_relative_eigenvalue`; such parameters are
/// left out and the rest analysed again (at most N rounds). `s2` scales A^-1 to the covariance
/// (the variance factor cost / (m - n)). Returns the summary; ok false only for a non-finite A.
template <int N>
inline covariance_summary<N> analyse_normal(const Eigen::Matrix<double, N, N>& A, std::uint64_t free_mask, double s2,
                                            double min_relative_eigenvalue = 1e-12) noexcept {
  static_assert(N >= 1 && N <= 32, "analyse_normal is meant for small parameter vectors (1..32).");
  using mat = Eigen::Matrix<double, N, N>;
  covariance_summary<N> out;
  if (!A.allFinite()) return out;
  bool use[N];
  Eigen::Matrix<double, N, 1> d = Eigen::Matrix<double, N, 1>::Ones();
  int free_count = 0;
  for (int j = 0; j < N; ++j) {
    use[j] = ((free_mask >> j) & 1u) != 0 && A(j, j) > 0.0;
    if (use[j]) {
      d(j) = std::sqrt(A(j, j));
      ++free_count;
    }
  }
  if (free_count == 0) { out.ok = true; return out; }
  bool first = true;
  for (int round = 0; round < N; ++round) {
    mat S = mat::Identity();
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j)
        if (use[i] && use[j]) S(i, j) = A(i, j) / (d(i) * d(j));
    const symmetric_eigen<N> es(S);
    if (es.info() != Eigen::Success) return out;
    // Identity rows (fixed parameters) add eigenvalues of exactly 1 and do not mix with the rest.
    bool any = false;
    for (int k = 0; k < N; ++k) {
      const double lambda = es.eigenvalues()(k);
      if (first) out.min_relative_eigenvalue = std::fmin(out.min_relative_eigenvalue, lambda);
      if (lambda >= min_relative_eigenvalue) continue;
      int biggest = -1;
      for (int j = 0; j < N; ++j) {
        if (!use[j]) continue;
        const double c2 = es.eigenvectors()(j, k) * es.eigenvectors()(j, k);
        if (c2 >= 0.1) { use[j] = false; out.ill_determined_mask |= std::uint64_t{1} << j; any = true; }
        if (biggest < 0 || c2 > es.eigenvectors()(biggest, k) * es.eigenvectors()(biggest, k)) biggest = j;
      }
      if (!any && biggest >= 0) {  // spread thinly over many: leave out the largest share
        use[biggest] = false;
        out.ill_determined_mask |= std::uint64_t{1} << biggest;
        any = true;
      }
    }
    first = false;
    if (any) continue;
    const symmetric_solver<N> ldlt(S);
    if (ldlt.info() != Eigen::Success) {
      // The eigenvalues passed but the factorisation did not (a pivot at the floor): treat the
      // smallest direction's leading parameter as ill-determined and try again.
      int k = 0;
      for (int q = 1; q < N; ++q)
        if (es.eigenvalues()(q) < es.eigenvalues()(k)) k = q;
      int biggest = -1;
      for (int j = 0; j < N; ++j)
        if (use[j] && (biggest < 0 || std::fabs(es.eigenvectors()(j, k)) > std::fabs(es.eigenvectors()(biggest, k))))
          biggest = j;
      if (biggest < 0) break;
      use[biggest] = false;
      out.ill_determined_mask |= std::uint64_t{1} << biggest;
      continue;
    }
    const mat inv = ldlt.inverse();
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j)
        out.covariance(i, j) = use[i] && use[j] ? s2 * inv(i, j) / (d(i) * d(j)) : 0.0;
    break;
  }
  double best = -1.0;
  for (int i = 0; i < N; ++i) {
    const bool ill = ((out.ill_determined_mask >> i) & 1u) != 0;
    out.sigma(i) = ill ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(std::fmax(0.0, out.covariance(i, i)));
    if (!use[i]) continue;
    for (int j = i + 1; j < N; ++j) {
      if (!use[j]) continue;
      const double den = std::sqrt(out.covariance(i, i) * out.covariance(j, j));
      if (!(den > 0.0)) continue;
      const double r = out.covariance(i, j) / den;
      if (std::fabs(r) > best) { best = std::fabs(r); out.correlated_i = i; out.correlated_j = j; out.correlation = r; }
    }
  }
  out.ok = true;
  return out;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_COVARIANCE_HPP
