// ridgeline: a small Levenberg-Marquardt engine over a fixed-size parameter vector, the
// refinement step of eq. 6 of the lifting-platform calibration:
//   Theta(k+1) = Theta(k) - [J^T W J + lambda I]^-1 J^T W e
// The full Jacobian is never stored: each observation's residual block (at most R values) is
// differentiated (analytically where the problem offers jacobian(), else by central finite
// differences over the parameters it depends on), and its contribution J_i^T W_i J_i and
// J_i^T W_i e_i is added to the N x N normal equations. The damped system is solved with a unit
// diagonal (lambda I on D^-1 A D^-1, i.e. Marquardt's lambda diag(A)), and the covariance is
// analysed in the same scaling (covariance.hpp), so neither depends on the parameters' units.
#ifndef RIDGELINE_CALIB_LM_HPP
#define RIDGELINE_CALIB_LM_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "ridgeline/calib/covariance.hpp"
#include "ridgeline/calib/sym_solve.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// Why the iteration stopped.
enum class lm_stop : std::uint8_t {
  converged,        ///< relative step AND relative cost decrease below their tolerances (eq. 6)
  zero_cost,        ///< the cost reached (numerically) zero
  damping_limit,    ///< no step decreases the cost even at the largest damping: a minimum to
                    ///< machine precision (accepted as converged)
  max_iterations,   ///< the iteration limit came first (numeric_failure)
  singular,         ///< the normal equations could not be solved (numeric_failure)
  bad_start,        ///< a residual could not be evaluated at the start (invalid_argument)
};

constexpr const char* to_string(lm_stop s) noexcept {
  switch (s) {
    case lm_stop::converged: return "converged";
    case lm_stop::zero_cost: return "zero cost";
    case lm_stop::damping_limit: return "damping limit";
    case lm_stop::max_iterations: return "iteration limit";
    case lm_stop::singular: return "singular normal equations";
    case lm_stop::bad_start: return "residual not defined at the start";
  }
  return "unknown";
}

struct lm_options {
  int max_iterations = 100;        ///< solves of the damped system (accepted or not)
  double lambda_initial = 1e-3;    ///< damping at the start, relative to the equilibrated diagonal
  double lambda_up = 10.0;         ///< factor on a rejected step (cost increase): retry
  double lambda_down = 0.1;        ///< factor on an accepted step
  double lambda_min = 1e-12;
  double lambda_max = 1e12;
  double step_tolerance = 1e-9;    ///< on |dTheta| / (|Theta| + tol), scaled parameters
  double cost_tolerance = 1e-10;   ///< on (cost_old - cost_new) / cost_old
  double fd_step = 1e-6;           ///< central-difference step, times parameter_scale(j)
  /// Bit j set: theta_j is held at its start value (a term left out of the model, a parameter
  /// known from elsewhere). At most 64 parameters can be named here.
  std::uint64_t fixed_mask = 0;
  /// A direction of the unit-diagonal normal matrix with a smaller eigenvalue is not determined
  /// by the data (covariance.hpp); its parameters get sigma NaN and are reported.
  double min_relative_eigenvalue = 1e-12;
};

/// The outcome. `normal` is J^T W J at the solution in the problem's own units; `sigma` the
/// parameter standard deviations sqrt(s^2 (J^T W J)^-1_ii) with s^2 = cost / (m - n_free);
/// fixed parameters (fixed_mask, or no observation depends on them) get sigma 0, parameters
/// the data do not determine sigma NaN (ill_determined_mask): the minimum itself stands, as
/// any point along an undetermined direction fits the data alike.
template <int N>
struct lm_report {
  Eigen::Matrix<double, N, N> normal = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, 1> sigma = Eigen::Matrix<double, N, 1>::Zero();
  double initial_cost = 0.0;   ///< sum of e^T W e at the start
  double final_cost = 0.0;     ///< ... at the solution
  double s2 = 0.0;             ///< final_cost / (m - n_free), the variance factor
  std::size_t residual_count = 0;  ///< m
  int free_parameters = 0;         ///< n_free
  int iterations = 0;              ///< damped solves
  int accepted_steps = 0;
  double last_relative_step = 0.0;
  double last_relative_decrease = 0.0;
  double lambda = 0.0;
  lm_stop reason = lm_stop::bad_start;
  std::uint64_t fixed_mask = 0;           ///< held fixed: by the options or unobserved
  std::uint64_t ill_determined_mask = 0;  ///< free but undetermined (sigma NaN)
  double min_relative_eigenvalue = 1.0;   ///< of the unit-diagonal normal matrix (covariance.hpp)
  int correlated_i = -1, correlated_j = -1;  ///< the most correlated pair, or -1
  double correlation = 0.0;
};

/// The problem a caller hands to lm_minimize<N, R>:
///   std::size_t observation_count() const;
///   int residual_dim(std::size_t i) const;                  // 1..R residuals of observation i
///   int active_parameters(std::size_t i, int* idx) const;   // the parameters it depends on
///   bool residual(std::size_t i, const Eigen::Matrix<double, N, 1>& theta,
///                 Eigen::Matrix<double, R, 1>& e) const;     // false: not defined there
///   Eigen::Matrix<double, R, R> weight(std::size_t i) const; // W_i, the inverse covariance
///   double parameter_scale(int j) const;                     // typical magnitude of theta_j
/// and optionally, for analytic derivatives instead of central differences:
///   bool jacobian(std::size_t i, const Eigen::Matrix<double, N, 1>& theta,
///                 Eigen::Matrix<double, R, 1>& e, Eigen::Matrix<double, R, N>& J) const;
///   // e as residual(); column a of J = d e / d theta_{idx[a]} for the a-th active parameter
/// Parameters are scaled by parameter_scale for the step test and the difference steps; the
/// damped system is equilibrated to a unit diagonal before every solve (Marquardt's scaling:
/// lambda diag(J^T W J)), so the damping and the pivot tests do not depend on the units.
namespace detail {

template <typename P, int N, int R, typename = void>
struct lm_has_jacobian : std::false_type {};
template <typename P, int N, int R>
struct lm_has_jacobian<P, N, R,
                       std::void_t<decltype(std::declval<const P&>().jacobian(
                           std::size_t{}, std::declval<const Eigen::Matrix<double, N, 1>&>(),
                           std::declval<Eigen::Matrix<double, R, 1>&>(), std::declval<Eigen::Matrix<double, R, N>&>()))>>
    : std::true_type {};

template <int N, int R, typename Problem>
inline double lm_cost(const Problem& p, const Eigen::Matrix<double, N, 1>& theta, std::size_t* m) noexcept {
  double cost = 0.0;
  std::size_t count = 0;
  Eigen::Matrix<double, R, 1> e;
  const std::size_t n = p.observation_count();
  for (std::size_t i = 0; i < n; ++i) {
    e.setZero();
    if (!p.residual(i, theta, e)) return std::numeric_limits<double>::infinity();
    const int dim = p.residual_dim(i);
    const Eigen::Matrix<double, R, R> W = p.weight(i);
    for (int a = dim; a < R; ++a) e(a) = 0.0;
    cost += e.dot(W * e);
    count += static_cast<std::size_t>(dim);
  }
  if (m) *m = count;
  return std::isfinite(cost) ? cost : std::numeric_limits<double>::infinity();
}

/// Normal equations in scaled parameters (theta_j = scale_j phi_j): A = J^T W J, g = J^T W e.
/// Fixed parameters (fixed_mask) get no column.
template <int N, int R, typename Problem>
inline bool lm_normal(const Problem& p, const Eigen::Matrix<double, N, 1>& theta,
                      const Eigen::Matrix<double, N, 1>& scale, double fd_step, std::uint64_t fixed_mask,
                      Eigen::Matrix<double, N, N>& A, Eigen::Matrix<double, N, 1>& g) noexcept {
  A.setZero();
  g.setZero();
  Eigen::Matrix<double, N, 1> t = theta;
  Eigen::Matrix<double, R, 1> e0, ep, em;
  Eigen::Matrix<double, R, N> J;
  int idx[N];
  const std::size_t n = p.observation_count();
  for (std::size_t i = 0; i < n; ++i) {
    const int dim = p.residual_dim(i);
    const int k = p.active_parameters(i, idx);
    e0.setZero();
    if constexpr (lm_has_jacobian<Problem, N, R>::value) {
      J.setZero();
      if (!p.jacobian(i, theta, e0, J)) return false;
      for (int a = 0; a < k; ++a) J.col(a) *= scale(idx[a]);  // d e / d phi_j
    } else {
      if (!p.residual(i, theta, e0)) return false;
      for (int a = 0; a < k; ++a) {
        const int j = idx[a];
        if ((fixed_mask >> j) & 1u) { J.col(a).setZero(); continue; }
        const double h = fd_step * scale(j);
        ep.setZero();
        em.setZero();
        t(j) = theta(j) + h;
        const bool okp = p.residual(i, t, ep);
        t(j) = theta(j) - h;
        const bool okm = p.residual(i, t, em);
        t(j) = theta(j);
        if (!okp || !okm) return false;
        // d e / d phi_j = d e / d theta_j * scale_j, and h = fd_step * scale_j.
        J.col(a) = (ep - em) / (2.0 * fd_step);
      }
    }
    for (int a = 0; a < k; ++a)
      if ((fixed_mask >> idx[a]) & 1u) J.col(a).setZero();
    // The lower triangle of J^T W J over the active parameters only, as plain loops over the
    // R rows (W and e beyond residual_dim zeroed, so R is a compile-time bound), mirrored once
    // at the end: the accumulation is most of the work of a normal-equation build.
    Eigen::Matrix<double, R, R> W = p.weight(i);
    for (int r = dim; r < R; ++r) { W.row(r).setZero(); W.col(r).setZero(); e0(r) = 0.0; }
    double WJ[R][N];
    double We[R];
    for (int r = 0; r < R; ++r) {
      We[r] = 0.0;
      for (int q = 0; q < R; ++q) We[r] += W(r, q) * e0(q);
      for (int a = 0; a < k; ++a) {
        double v = 0.0;
        for (int q = 0; q < R; ++q) v += W(r, q) * J(q, a);
        WJ[r][a] = v;
      }
    }
    double Jr[R][N];  // J's rows as contiguous arrays
    for (int r = 0; r < R; ++r)
      for (int a = 0; a < k; ++a) Jr[r][a] = J(r, a);
    for (int a = 0; a < k; ++a) {
      double ga = 0.0;
      for (int r = 0; r < R; ++r) ga += Jr[r][a] * We[r];
      g(idx[a]) += ga;
    }
    bool contiguous = true;  // the usual case: idx[a] = idx[0] + a
    for (int a = 1; a < k; ++a) contiguous = contiguous && idx[a] == idx[0] + a;
    if (contiguous && k > 0) {
      // Column by column (column-major A): the inner loop runs down a contiguous column and
      // vectorises.
      const int i0 = idx[0];
      for (int b = 0; b < k; ++b) {
        double* colb = &A(0, i0 + b) + i0;
        double w[R];
        for (int r = 0; r < R; ++r) w[r] = WJ[r][b];
        for (int a = b; a < k; ++a) {
          double v = 0.0;
          for (int r = 0; r < R; ++r) v += Jr[r][a] * w[r];
          colb[a] += v;
        }
      }
    } else {
      for (int a = 0; a < k; ++a)
        for (int b = 0; b <= a; ++b) {
          double v = 0.0;
          for (int r = 0; r < R; ++r) v += Jr[r][a] * WJ[r][b];
          const int ia = idx[a], ib = idx[b];
          if (ia >= ib) A(ia, ib) += v;
          else A(ib, ia) += v;
        }
    }
  }
  for (int a = 0; a < N; ++a)
    for (int b = 0; b < a; ++b) A(b, a) = A(a, b);
  return A.allFinite() && g.allFinite();
}

}  // namespace detail

/// Minimises sum_i e_i^T W_i e_i over theta (in place), eq. 6 with lambda control: a step that
/// raises the cost is retried with lambda * lambda_up, an accepted one lowers lambda by
/// lambda_down; it stops when BOTH the relative step and the relative cost decrease are below
/// their tolerances. Returns ok (converged, zero_cost, damping_limit: a minimum, whatever its
/// covariance says; see the report's ill_determined_mask), numeric_failure (max_iterations,
/// singular: no step could be solved at any damping) or invalid_argument (bad_start); the report
/// is filled in all cases.
template <int N, int R, typename Problem>
inline status lm_minimize(const Problem& p, Eigen::Matrix<double, N, 1>& theta, lm_report<N>& rep,
                          const lm_options& opt = lm_options{}) noexcept {
  static_assert(N > 0 && R > 0, "lm_minimize needs at least one parameter and one residual per observation.");
  static_assert(N <= 32, "lm_minimize is meant for small parameter vectors (at most 32).");
  using vec = Eigen::Matrix<double, N, 1>;
  using mat = Eigen::Matrix<double, N, N>;
  rep = lm_report<N>{};
  vec scale;
  for (int j = 0; j < N; ++j) {
    const double s = std::fabs(p.parameter_scale(j));
    scale(j) = s > 0.0 && std::isfinite(s) ? s : 1.0;
  }
  std::size_t m = 0;
  double cost = detail::lm_cost<N, R>(p, theta, &m);
  rep.initial_cost = cost;
  rep.residual_count = m;
  if (!std::isfinite(cost)) { rep.reason = lm_stop::bad_start; return status::invalid_argument; }
  mat A;
  vec g;
  if (!detail::lm_normal<N, R>(p, theta, scale, opt.fd_step, opt.fixed_mask, A, g)) {
    rep.reason = lm_stop::bad_start;
    return status::invalid_argument;
  }
  double lambda = opt.lambda_initial;
  lm_stop reason = lm_stop::max_iterations;
  mat Ad;
  vec d;
  while (rep.iterations < opt.max_iterations) {
    if (cost <= 1e-300) { reason = lm_stop::zero_cost; break; }
    // Equilibrated damped system: (D^-1 A D^-1 + lambda I) y = -D^-1 g, step = D^-1 y.
    for (int j = 0; j < N; ++j) d(j) = A(j, j) > 0.0 ? std::sqrt(A(j, j)) : 0.0;
    vec gd;
    for (int i = 0; i < N; ++i) {
      gd(i) = d(i) > 0.0 ? -g(i) / d(i) : 0.0;
      for (int j = 0; j < N; ++j) Ad(i, j) = d(i) > 0.0 && d(j) > 0.0 ? A(i, j) / (d(i) * d(j)) : 0.0;
      Ad(i, i) = d(i) > 0.0 ? 1.0 + lambda : 1.0;
    }
    ++rep.iterations;
    const symmetric_solver<N> ldlt(Ad);
    vec step_scaled = ldlt.solve(gd);  // eq. 6, in equilibrated parameters
    for (int j = 0; j < N; ++j) step_scaled(j) = d(j) > 0.0 ? step_scaled(j) / d(j) : 0.0;
    if (ldlt.info() != Eigen::Success || !step_scaled.allFinite()) {
      lambda *= opt.lambda_up;
      if (lambda > opt.lambda_max) { reason = lm_stop::singular; break; }
      continue;
    }
    const vec trial = theta + step_scaled.cwiseProduct(scale);
    const double trial_cost = detail::lm_cost<N, R>(p, trial, nullptr);
    if (trial_cost < cost) {
      const double rel_step = step_scaled.norm() / (theta.cwiseQuotient(scale).norm() + opt.step_tolerance);
      const double rel_dec = (cost - trial_cost) / cost;
      theta = trial;
      cost = trial_cost;
      ++rep.accepted_steps;
      rep.last_relative_step = rel_step;
      rep.last_relative_decrease = rel_dec;
      lambda = std::fmax(opt.lambda_min, lambda * opt.lambda_down);
      if (!detail::lm_normal<N, R>(p, theta, scale, opt.fd_step, opt.fixed_mask, A, g)) { reason = lm_stop::singular; break; }
      if (rel_step < opt.step_tolerance && rel_dec < opt.cost_tolerance) { reason = lm_stop::converged; break; }
    } else {
      lambda *= opt.lambda_up;
      if (lambda > opt.lambda_max) { reason = lm_stop::damping_limit; break; }
    }
  }
  rep.final_cost = cost;
  rep.lambda = lambda;
  rep.reason = reason;
  // Covariance: (J^T W J)^-1 over the determined parameters, in the problem's units.
  std::uint64_t free_mask = 0;
  int free = 0;
  for (int j = 0; j < N; ++j) {
    if (A(j, j) > 0.0) { free_mask |= std::uint64_t{1} << j; ++free; }
    else rep.fixed_mask |= std::uint64_t{1} << j;
  }
  rep.free_parameters = free;
  rep.s2 = m > static_cast<std::size_t>(free) ? cost / static_cast<double>(m - static_cast<std::size_t>(free)) : 0.0;
  mat Au;
  for (int j = 0; j < N; ++j)
    for (int k = 0; k < N; ++k) Au(j, k) = A(j, k) / (scale(j) * scale(k));
  rep.normal = Au;
  const covariance_summary<N> cov = analyse_normal<N>(Au, free_mask, rep.s2, opt.min_relative_eigenvalue);
  rep.sigma = cov.sigma;
  rep.ill_determined_mask = cov.ill_determined_mask;
  rep.min_relative_eigenvalue = cov.min_relative_eigenvalue;
  rep.correlated_i = cov.correlated_i;
  rep.correlated_j = cov.correlated_j;
  rep.correlation = cov.correlation;
  if (!cov.ok) for (int j = 0; j < N; ++j) rep.sigma(j) = std::numeric_limits<double>::quiet_NaN();
  if (reason == lm_stop::max_iterations || reason == lm_stop::singular) return status::numeric_failure;
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_LM_HPP
