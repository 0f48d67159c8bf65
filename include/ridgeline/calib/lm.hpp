// ridgeline: a small Levenberg-Marquardt engine over a fixed-size parameter vector, the
// refinement step of eq. 6 of the lifting-platform calibration:
//   Theta(k+1) = Theta(k) - [J^T W J + lambda I]^-1 J^T W e
// The full Jacobian is never stored: each observation's residual block (at most R values) is
// differentiated by central finite differences over the parameters it depends on, and its
// contribution J_i^T W_i J_i and J_i^T W_i e_i is added to the N x N normal equations.
#ifndef RIDGELINE_CALIB_LM_HPP
#define RIDGELINE_CALIB_LM_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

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
  double lambda_initial = 1e-3;    ///< damping at the start (in scaled parameters)
  double lambda_up = 10.0;         ///< factor on a rejected step (cost increase): retry
  double lambda_down = 0.1;        ///< factor on an accepted step
  double lambda_min = 1e-12;
  double lambda_max = 1e12;
  double step_tolerance = 1e-9;    ///< on |dTheta| / (|Theta| + tol), scaled parameters
  double cost_tolerance = 1e-10;   ///< on (cost_old - cost_new) / cost_old
  double fd_step = 1e-6;           ///< central-difference step, times parameter_scale(j)
};

/// The outcome. `normal` is J^T W J at the solution in the problem's own units; `sigma` the
/// parameter standard deviations sqrt(s^2 (J^T W J)^-1_ii) with s^2 = cost / (m - n_free);
/// parameters that no observation depends on are held fixed and get sigma 0.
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
};

/// The problem a caller hands to lm_minimize<N, R>:
///   std::size_t observation_count() const;
///   int residual_dim(std::size_t i) const;                  // 1..R residuals of observation i
///   int active_parameters(std::size_t i, int* idx) const;   // the parameters it depends on
///   bool residual(std::size_t i, const Eigen::Matrix<double, N, 1>& theta,
///                 Eigen::Matrix<double, R, 1>& e) const;     // false: not defined there
///   Eigen::Matrix<double, R, R> weight(std::size_t i) const; // W_i, the inverse covariance
///   double parameter_scale(int j) const;                     // typical magnitude of theta_j
/// Parameters are scaled by parameter_scale internally, so the lambda I of eq. 6 damps every
/// parameter alike whatever its unit (pixels, radians, 1/mm).
namespace detail {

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
template <int N, int R, typename Problem>
inline bool lm_normal(const Problem& p, const Eigen::Matrix<double, N, 1>& theta,
                      const Eigen::Matrix<double, N, 1>& scale, double fd_step,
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
    if (!p.residual(i, theta, e0)) return false;
    for (int a = 0; a < k; ++a) {
      const int j = idx[a];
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
    Eigen::Matrix<double, R, R> W = p.weight(i);
    for (int r = dim; r < R; ++r) { W.row(r).setZero(); W.col(r).setZero(); e0(r) = 0.0; }
    const Eigen::Matrix<double, R, 1> We = W * e0;
    for (int a = 0; a < k; ++a) {
      const Eigen::Matrix<double, R, 1> WJa = W * J.col(a);
      g(idx[a]) += J.col(a).dot(We);
      for (int b = 0; b < k; ++b) A(idx[b], idx[a]) += J.col(b).dot(WJa);
    }
  }
  return A.allFinite() && g.allFinite();
}

}  // namespace detail

/// Minimises sum_i e_i^T W_i e_i over theta (in place), eq. 6 with lambda control: a step that
/// raises the cost is retried with lambda * lambda_up, an accepted one lowers lambda by
/// lambda_down; it stops when BOTH the relative step and the relative cost decrease are below
/// their tolerances. Returns ok (converged, zero_cost, damping_limit), numeric_failure
/// (max_iterations, singular) or invalid_argument (bad_start); the report is filled in all cases.
template <int N, int R, typename Problem>
inline status lm_minimize(const Problem& p, Eigen::Matrix<double, N, 1>& theta, lm_report<N>& rep,
                          const lm_options& opt = lm_options{}) noexcept {
  static_assert(N > 0 && R > 0, "lm_minimize needs at least one parameter and one residual per observation.");
  using vec = Eigen::Matrix<double, N, 1>;
  using mat = Eigen::Matrix<double, N, N>;
  rep = lm_report<N>{};
  vec scale;
  for (int j = 0; j < N; ++j) {
    const double s = std::fabs(p.parameter_scale(j));
    scale(j) = s > 0.0 ? s : 1.0;
  }
  std::size_t m = 0;
  double cost = detail::lm_cost<N, R>(p, theta, &m);
  rep.initial_cost = cost;
  rep.residual_count = m;
  if (!std::isfinite(cost)) { rep.reason = lm_stop::bad_start; return status::invalid_argument; }
  mat A;
  vec g;
  if (!detail::lm_normal<N, R>(p, theta, scale, opt.fd_step, A, g)) {
    rep.reason = lm_stop::bad_start;
    return status::invalid_argument;
  }
  double lambda = opt.lambda_initial;
  lm_stop reason = lm_stop::max_iterations;
  mat Ad;
  while (rep.iterations < opt.max_iterations) {
    if (cost <= 1e-300) { reason = lm_stop::zero_cost; break; }
    Ad = A;
    vec gd = g;
    for (int j = 0; j < N; ++j) {
      if (A(j, j) == 0.0) { Ad.row(j).setZero(); Ad.col(j).setZero(); Ad(j, j) = 1.0; gd(j) = 0.0; }
      else Ad(j, j) += lambda;
    }
    ++rep.iterations;
    const symmetric_solver<N> ldlt(Ad);
    const vec step_scaled = ldlt.solve(vec(-gd));  // eq. 6, in scaled parameters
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
      if (!detail::lm_normal<N, R>(p, theta, scale, opt.fd_step, A, g)) { reason = lm_stop::singular; break; }
      if (rel_step < opt.step_tolerance && rel_dec < opt.cost_tolerance) { reason = lm_stop::converged; break; }
    } else {
      lambda *= opt.lambda_up;
      if (lambda > opt.lambda_max) { reason = lm_stop::damping_limit; break; }
    }
  }
  rep.final_cost = cost;
  rep.lambda = lambda;
  rep.reason = reason;
  // Covariance: (J^T W J)^-1 with the fixed parameters left out, back in the problem's units.
  int free = 0;
  mat Af = A;
  for (int j = 0; j < N; ++j) {
    if (A(j, j) == 0.0) { Af.row(j).setZero(); Af.col(j).setZero(); Af(j, j) = 1.0; }
    else ++free;
  }
  rep.free_parameters = free;
  rep.s2 = m > static_cast<std::size_t>(free) ? cost / static_cast<double>(m - static_cast<std::size_t>(free)) : 0.0;
  const symmetric_solver<N> ldlt(Af);
  const mat inv = ldlt.inverse();
  bool cov_ok = ldlt.info() == Eigen::Success && inv.allFinite();
  for (int j = 0; j < N; ++j) {
    for (int k = 0; k < N; ++k) rep.normal(j, k) = A(j, k) / (scale(j) * scale(k));
    const double c = inv(j, j) * scale(j) * scale(j);
    if (A(j, j) == 0.0) rep.sigma(j) = 0.0;
    else if (c >= 0.0 && cov_ok) rep.sigma(j) = std::sqrt(rep.s2 * c);
    else { rep.sigma(j) = std::numeric_limits<double>::quiet_NaN(); cov_ok = false; }
  }
  if (reason == lm_stop::max_iterations) return status::numeric_failure;
  if (reason == lm_stop::singular || !cov_ok) { rep.reason = lm_stop::singular; return status::numeric_failure; }
  return status::ok;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_LM_HPP
