// ridgeline host library: normal integration (normal_integration.hpp; seed section 3.4).
#include "ridgeline/host/normal_integration.hpp"

#include <cmath>
#include <limits>
#include <string>

#include <fftw3.h>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ridgeline/calib/camera_model.hpp"

namespace ridgeline::host {

io::outcome make_pixel_rays(const calib::camera_intrinsics& camera, std::int32_t width_px,
                            std::int32_t height_px, pixel_rays& out) {
  if (width_px < 1 || height_px < 1 || width_px > 32767 || height_px > 32767)
    return io::outcome::failure(status::invalid_argument,
                                "image size " + std::to_string(width_px) + " x " + std::to_string(height_px) +
                                    " is outside 1..32767");
  if (!(camera.fx_px != 0.0 && camera.fy_px != 0.0) || !std::isfinite(camera.fx_px) || !std::isfinite(camera.fy_px))
    return io::outcome::failure(status::invalid_argument, "the camera's focal length is zero or not finite");
  const std::size_t n = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
  out.width_px = width_px;
  out.height_px = height_px;
  out.x.assign(n, 0.0);
  out.y.assign(n, 0.0);
  out.x_u.assign(n, 0.0);
  out.x_v.assign(n, 0.0);
  out.y_u.assign(n, 0.0);
  out.y_v.assign(n, 0.0);
  out.valid.assign(n, 0);
  const bool distorted = camera.k1 != 0.0 || camera.k2 != 0.0 || camera.k3 != 0.0 || camera.p1 != 0.0 || camera.p2 != 0.0;
  for (std::int32_t v = 0; v < height_px; ++v) {
    for (std::int32_t u = 0; u < width_px; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_px) + static_cast<std::size_t>(u);
      if (!distorted) {
        out.x[i] = (u - camera.cx_px) / camera.fx_px;
        out.y[i] = (v - camera.cy_px) / camera.fy_px;
        out.x_u[i] = 1.0 / camera.fx_px;
        out.y_v[i] = 1.0 / camera.fy_px;
        out.valid[i] = 1;
        continue;
      }
      const result<Eigen::Vector2d> p = calib::undistort_px(camera, u, v);
      if (!p) continue;
      // d x_d / d x = J, and x_d = ((u - cx) / fx, (v - cy) / fy): d x / d(u, v) = J^-1 diag(1/fx, 1/fy).
      const Eigen::Matrix2d j_inv = calib::distortion_jacobian(camera, *p).inverse();
      out.x[i] = p->x();
      out.y[i] = p->y();
      out.x_u[i] = j_inv(0, 0) / camera.fx_px;
      out.x_v[i] = j_inv(0, 1) / camera.fy_px;
      out.y_u[i] = j_inv(1, 0) / camera.fx_px;
      out.y_v[i] = j_inv(1, 1) / camera.fy_px;
      out.valid[i] = 1;
    }
  }
  return io::outcome::success();
}

void gradients_from_normals(const pixel_rays& rays, const float* normals_xyz, log_depth_gradients& out) {
  const std::size_t n = static_cast<std::size_t>(rays.width_px) * static_cast<std::size_t>(rays.height_px);
  out.width_px = rays.width_px;
  out.height_px = rays.height_px;
  out.d_du.assign(n, 0.0);
  out.d_dv.assign(n, 0.0);
  out.known.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!rays.valid[i]) continue;
    const double nx = normals_xyz[3 * i], ny = normals_xyz[3 * i + 1], nz = normals_xyz[3 * i + 2];
    if (!std::isfinite(nx) || !std::isfinite(ny) || !std::isfinite(nz)) continue;
    const double x = rays.x[i], y = rays.y[i];
    const double n_dot_r = nx * x + ny * y + nz;
    const double r_norm = std::sqrt(x * x + y * y + 1.0);
    const double n_norm = std::sqrt(nx * nx + ny * ny + nz * nz);
    // Facing the camera means n . r < 0; near grazing the slope is unbounded.
    if (!(-n_dot_r > min_normal_ray_cosine * r_norm * n_norm)) continue;
    out.d_du[i] = -(nx * rays.x_u[i] + ny * rays.y_u[i]) / n_dot_r;
    out.d_dv[i] = -(nx * rays.x_v[i] + ny * rays.y_v[i]) / n_dot_r;
    out.known[i] = 1;
  }
}

poisson_dct_solver::poisson_dct_solver(std::int32_t width_px, std::int32_t height_px, bool measure_plans)
    : width_(width_px < 1 ? 1 : width_px), height_(height_px < 1 ? 1 : height_px) {
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  buffer_ = fftw_alloc_real(n);
  spectrum_ = fftw_alloc_real(n);
  // FFTW's 2-D arrays are row-major with the last index fastest: n0 = rows, n1 = columns.
  // FFTW_MEASURE times candidate plans once per size (a second or two at 1024 x 768, paid at
  // set-up) for transforms about twice as fast as FFTW_ESTIMATE's; it overwrites the buffers,
  // which hold nothing yet.
  const unsigned flags = measure_plans ? FFTW_MEASURE : FFTW_ESTIMATE;
  forward_ = fftw_plan_r2r_2d(height_, width_, buffer_, spectrum_, FFTW_REDFT10, FFTW_REDFT10, flags);
  inverse_ = fftw_plan_r2r_2d(height_, width_, spectrum_, buffer_, FFTW_REDFT01, FFTW_REDFT01, flags);
  // The 1-D Laplacian with free ends (-1 2 -1, 1 -1 at the ends) has the DCT-II eigenvalues
  // 2 - 2 cos(pi k / N).
  const double pi = 3.14159265358979323846;
  eigen_x_.resize(static_cast<std::size_t>(width_));
  eigen_y_.resize(static_cast<std::size_t>(height_));
  for (std::int32_t k = 0; k < width_; ++k) eigen_x_[static_cast<std::size_t>(k)] = 2.0 - 2.0 * std::cos(pi * k / width_);
  for (std::int32_t k = 0; k < height_; ++k) eigen_y_[static_cast<std::size_t>(k)] = 2.0 - 2.0 * std::cos(pi * k / height_);
}

poisson_dct_solver::~poisson_dct_solver() {
  if (forward_) fftw_destroy_plan(static_cast<fftw_plan>(forward_));
  if (inverse_) fftw_destroy_plan(static_cast<fftw_plan>(inverse_));
  fftw_free(buffer_);
  fftw_free(spectrum_);
}

void poisson_dct_solver::solve_laplacian(double* b) {
  const std::size_t w = static_cast<std::size_t>(width_), h = static_cast<std::size_t>(height_);
  for (std::size_t i = 0; i < w * h; ++i) buffer_[i] = b[i];
  fftw_execute(static_cast<fftw_plan>(forward_));
  // REDFT10 then REDFT01 multiplies by 2N per dimension; the DC term (the mean, which L cannot
  // see) is set to 0.
  const double scale = 1.0 / (4.0 * static_cast<double>(w) * static_cast<double>(h));
  for (std::size_t v = 0; v < h; ++v)
    for (std::size_t u = 0; u < w; ++u) {
      const double lambda = eigen_x_[u] + eigen_y_[v];
      spectrum_[v * w + u] = (u == 0 && v == 0) ? 0.0 : spectrum_[v * w + u] * scale / lambda;
    }
  fftw_execute(static_cast<fftw_plan>(inverse_));
  for (std::size_t i = 0; i < w * h; ++i) b[i] = buffer_[i];
}

namespace {

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace

io::outcome poisson_dct_solver::solve(const log_depth_gradients& g, std::vector<double>& z,
                                      const poisson_options& options, poisson_report* report) {
  if (g.width_px != width_ || g.height_px != height_)
    return io::outcome::failure(status::invalid_argument, "gradient field of " + std::to_string(g.width_px) + " x " +
                                                              std::to_string(g.height_px) + " for a solver of " +
                                                              std::to_string(width_) + " x " + std::to_string(height_));
  const std::size_t w = static_cast<std::size_t>(width_), h = static_cast<std::size_t>(height_), n = w * h;
  const double hole_w = options.hole_weight;
  const bool cut = g.region.size() == n;
  auto pair_known = [&](std::size_t i, std::size_t j) {
    return g.known[i] && g.known[j] && (!cut || g.region[i] == g.region[j]);
  };
  // The normal equations A z = b of the weighted least squares over pixel pairs: b_k = the sum
  // over the pairs into k of weight * gradient minus that over the pairs out of k.
  std::vector<double>& b = r_;
  b.assign(n, 0.0);
  bool any_hole = false;
  for (std::size_t v = 0; v < h; ++v)
    for (std::size_t u = 0; u + 1 < w; ++u) {
      const std::size_t i = v * w + u, j = i + 1;
      if (!pair_known(i, j)) {
        any_hole = true;
        continue;
      }
      const double e = 0.5 * (g.d_du[i] + g.d_du[j]);
      b[j] += e;
      b[i] -= e;
    }
  for (std::size_t v = 0; v + 1 < h; ++v)
    for (std::size_t u = 0; u < w; ++u) {
      const std::size_t i = v * w + u, j = i + w;
      if (!pair_known(i, j)) {
        any_hole = true;
        continue;
      }
      const double e = 0.5 * (g.d_dv[i] + g.d_dv[j]);
      b[j] += e;
      b[i] -= e;
    }
  const double b_norm = std::sqrt(dot(b, b));
  const bool warm = options.warm_start && z.size() == n && any_hole && hole_w != 1.0;
  if (!warm) {
    z = b;
    solve_laplacian(z.data());  // plain Frankot-Chellappa: exact when every pair has weight 1
  }
  poisson_report rep;
  if (!any_hole || hole_w == 1.0 || b_norm == 0.0) {
    if (report) *report = rep;
    return io::outcome::success();
  }
  // A x: the weighted pair Laplacian (1 for known pairs, hole_w otherwise).
  auto apply = [&](const std::vector<double>& x, std::vector<double>& out) {
    out.assign(n, 0.0);
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t u = 0; u + 1 < w; ++u) {
        const std::size_t i = v * w + u, j = i + 1;
        const double wt = pair_known(i, j) ? 1.0 : hole_w;
        const double d = wt * (x[i] - x[j]);
        out[i] += d;
        out[j] -= d;
      }
    for (std::size_t v = 0; v + 1 < h; ++v)
      for (std::size_t u = 0; u < w; ++u) {
        const std::size_t i = v * w + u, j = i + w;
        const double wt = pair_known(i, j) ? 1.0 : hole_w;
        const double d = wt * (x[i] - x[j]);
        out[i] += d;
        out[j] -= d;
      }
  };
  // Preconditioned conjugate gradients from the plain solution, the DCT solve as preconditioner
  // (it is A with every weight 1).
  std::vector<double>& r = r_;
  apply(z, ap_);
  for (std::size_t i = 0; i < n; ++i) r[i] -= ap_[i];
  z_ = r;
  solve_laplacian(z_.data());
  p_ = z_;
  double rz = dot(r, z_);
  double res = std::sqrt(dot(r, r));
  int it = 0;
  while (it < options.max_iterations && res > options.tolerance * b_norm) {
    apply(p_, ap_);
    const double pap = dot(p_, ap_);
    if (!(pap > 0.0)) break;
    const double alpha = rz / pap;
    for (std::size_t i = 0; i < n; ++i) {
      z[i] += alpha * p_[i];
      r[i] -= alpha * ap_[i];
    }
    ++it;
    res = std::sqrt(dot(r, r));
    z_ = r;
    solve_laplacian(z_.data());
    const double rz_next = dot(r, z_);
    const double beta = rz_next / rz;
    rz = rz_next;
    for (std::size_t i = 0; i < n; ++i) p_[i] = z_[i] + beta * p_[i];
  }
  double mean = 0.0;
  for (double x : z) mean += x;
  mean /= static_cast<double>(n);
  for (double& x : z) x -= mean;
  rep.iterations = it;
  rep.relative_residual = res / b_norm;
  if (report) *report = rep;
  return io::outcome::success();
}

io::outcome integrate_normals(const pixel_rays& rays, const float* normals_xyz, poisson_dct_solver& solver,
                              std::vector<double>& log_depth, const poisson_options& options,
                              log_depth_gradients* gradients_out, poisson_report* report) {
  log_depth_gradients local;
  log_depth_gradients& g = gradients_out ? *gradients_out : local;
  gradients_from_normals(rays, normals_xyz, g);
  return solver.solve(g, log_depth, options, report);
}

}  // namespace ridgeline::host
