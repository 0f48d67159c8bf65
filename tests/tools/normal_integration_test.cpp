// Tests of host/normal_integration.hpp (ridgeline::host): the perspective log-depth gradients
// against finite differences of known surfaces, and the DCT Poisson integration of a tilted plane
// and of a sphere with an unknown background, on random cameras (with distortion).
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/host/normal_integration.hpp"
#include "ridgeline/sim/rng.hpp"

namespace normal_integration_test {

using namespace ridgeline;

constexpr float nan_f = std::numeric_limits<float>::quiet_NaN();

calib::camera_intrinsics random_camera(sim::rng& g, int w, int h, bool distortion) {
  calib::camera_intrinsics c;
  c.fx_px = g.uniform(150.0, 600.0);
  c.fy_px = c.fx_px * g.uniform(0.95, 1.05);
  c.cx_px = w / 2.0 + g.uniform(-8.0, 8.0);
  c.cy_px = h / 2.0 + g.uniform(-8.0, 8.0);
  if (distortion) {
    c.k1 = g.uniform(-0.15, 0.15);
    c.k2 = g.uniform(-0.05, 0.05);
    c.p1 = g.uniform(-0.002, 0.002);
    c.p2 = g.uniform(-0.002, 0.002);
  }
  return c;
}

// A surface hit by a ray (x, y, 1) from the origin: its depth Z and unit normal towards the
// camera, or false.
struct plane_surface {
  Eigen::Vector3d n;  // unit, n . X = d, d < 0 so that n faces the camera
  double d;
  bool hit(const Eigen::Vector3d& r, double& z, Eigen::Vector3d& normal) const {
    const double nr = n.dot(r);
    if (!(nr < -0.2)) return false;
    z = d / nr;
    normal = n;
    return z > 0.0;
  }
};

struct sphere_surface {
  Eigen::Vector3d c;
  double radius;
  bool hit(const Eigen::Vector3d& r, double& z, Eigen::Vector3d& normal) const {
    // |s r - c|^2 = R^2, nearest root.
    const double a = r.dot(r), b = -2.0 * r.dot(c), cc = c.dot(c) - radius * radius;
    const double disc = b * b - 4.0 * a * cc;
    if (!(disc > 0.0)) return false;
    const double s = (-b - std::sqrt(disc)) / (2.0 * a);
    if (!(s > 0.0)) return false;
    const Eigen::Vector3d x = s * r;
    normal = (x - c) / radius;
    z = x.z();
    return true;
  }
};

template <class Surface>
void render(const host::pixel_rays& rays, const Surface& s, std::vector<float>& normals, std::vector<double>& log_z) {
  const std::size_t n = rays.x.size();
  normals.assign(3 * n, nan_f);
  log_z.assign(n, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < n; ++i) {
    if (!rays.valid[i]) continue;
    double z;
    Eigen::Vector3d nn = Eigen::Vector3d::Zero();
    if (!s.hit(Eigen::Vector3d(rays.x[i], rays.y[i], 1.0), z, nn)) continue;
    normals[3 * i] = static_cast<float>(nn.x());
    normals[3 * i + 1] = static_cast<float>(nn.y());
    normals[3 * i + 2] = static_cast<float>(nn.z());
    log_z[i] = std::log(z);
  }
}

// RMS of (a - b - mean(a - b)) over `mask`, and the count.
double rms_up_to_constant(const std::vector<double>& a, const std::vector<double>& b, const std::vector<std::uint8_t>& mask,
                          int& count) {
  double mean = 0.0;
  count = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (mask[i]) {
      mean += a[i] - b[i];
      ++count;
    }
  mean /= count;
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (mask[i]) s += (a[i] - b[i] - mean) * (a[i] - b[i] - mean);
  return std::sqrt(s / count);
}

TEST_CASE("log-depth gradients from normals match finite differences of ln Z (perspective, distortion)") {
  sim::rng g(1501);
  const int w = 160, h = 120;
  for (int trial = 0; trial < 6; ++trial) {
    const calib::camera_intrinsics cam = random_camera(g, w, h, trial % 2 == 1);
    host::pixel_rays rays;
    REQUIRE(host::make_pixel_rays(cam, w, h, rays).ok());
    // A tilted plane and a sphere, at random distances.
    const double dist = g.uniform(100.0, 900.0);
    plane_surface pl;
    pl.n = Eigen::Vector3d(g.uniform(-0.5, 0.5), g.uniform(-0.5, 0.5), -1.0).normalized();
    pl.d = -dist * -pl.n.z();
    sphere_surface sp{Eigen::Vector3d(g.uniform(-0.1, 0.1) * dist, g.uniform(-0.1, 0.1) * dist, dist), 0.4 * dist};
    for (int which = 0; which < 2; ++which) {
      std::vector<float> normals;
      std::vector<double> log_z;
      if (which == 0)
        render(rays, pl, normals, log_z);
      else
        render(rays, sp, normals, log_z);
      host::log_depth_gradients grad;
      host::gradients_from_normals(rays, normals.data(), grad);
      int checked = 0;
      for (int v = 1; v + 1 < h; v += 3)
        for (int u = 1; u + 1 < w; u += 3) {
          const std::size_t i = static_cast<std::size_t>(v * w + u);
          if (!grad.known[i] || !grad.known[i - 1] || !grad.known[i + 1] || !grad.known[i - w] || !grad.known[i + w]) continue;
          // Central differences of the true ln Z over +-0.01 px, through the camera model's own
          // undistortion (not the ray table's derivatives).
          auto log_z_at = [&](double uu, double vv) {
            const result<Eigen::Vector3d> r = calib::pixel_to_ray(cam, uu, vv);
            double z = 0.0;
            Eigen::Vector3d nn = Eigen::Vector3d::Zero();
            const bool ok = r && (which == 0 ? pl.hit(*r, z, nn) : sp.hit(*r, z, nn));
            return ok ? std::log(z) : std::numeric_limits<double>::quiet_NaN();
          };
          const double e = 0.01;
          const double du = (log_z_at(u + e, v) - log_z_at(u - e, v)) / (2.0 * e);
          const double dv = (log_z_at(u, v + e) - log_z_at(u, v - e)) / (2.0 * e);
          if (!std::isfinite(du) || !std::isfinite(dv)) continue;
          const double scale = std::fabs(du) + std::fabs(dv);
          CHECK(std::fabs(grad.d_du[i] - du) < 1e-4 * scale + 1e-8);
          CHECK(std::fabs(grad.d_dv[i] - dv) < 1e-4 * scale + 1e-8);
          ++checked;
        }
      CHECK(checked > 200);
    }
  }
}

TEST_CASE("a normal facing away or at grazing incidence is unknown") {
  calib::camera_intrinsics cam;
  cam.fx_px = cam.fy_px = 200.0;
  cam.cx_px = 10.0;
  cam.cy_px = 10.0;
  host::pixel_rays rays;
  REQUIRE(host::make_pixel_rays(cam, 21, 21, rays).ok());
  std::vector<float> normals(3 * 21 * 21, 0.0f);
  for (std::size_t i = 0; i < 21 * 21; ++i) normals[3 * i + 2] = -1.0f;  // facing the camera
  const std::size_t centre = 10 * 21 + 10;
  normals[3 * centre + 2] = 1.0f;  // facing away
  normals[3 * 0 + 0] = 1.0f;       // grazing: n = (1, 0, 0) at the corner
  normals[3 * 0 + 2] = 0.0f;
  normals[3 * 1 + 0] = nan_f;
  host::log_depth_gradients grad;
  host::gradients_from_normals(rays, normals.data(), grad);
  CHECK(grad.known[2] == 1);
  CHECK(grad.known[centre] == 0);
  CHECK(grad.known[0] == 0);
  CHECK(grad.known[1] == 0);
  CHECK(grad.d_du[2] == doctest::Approx(0.0));
}

TEST_CASE("the DCT solver recovers a tilted plane's ln Z on random cameras") {
  sim::rng g(1502);
  const int w = 160, h = 120;
  host::poisson_dct_solver solver(w, h);
  for (int trial = 0; trial < 4; ++trial) {
    const calib::camera_intrinsics cam = random_camera(g, w, h, trial >= 2);
    host::pixel_rays rays;
    REQUIRE(host::make_pixel_rays(cam, w, h, rays).ok());
    plane_surface pl;
    pl.n = Eigen::Vector3d(g.uniform(-0.4, 0.4), g.uniform(-0.4, 0.4), -1.0).normalized();
    pl.d = -g.uniform(200.0, 600.0) * -pl.n.z();
    std::vector<float> normals;
    std::vector<double> log_z, est;
    render(rays, pl, normals, log_z);
    host::log_depth_gradients grad;
    host::poisson_report rep;
    REQUIRE(host::integrate_normals(rays, normals.data(), solver, est, host::poisson_options{}, &grad, &rep).ok());
    int count = 0;
    const double rms = rms_up_to_constant(est, log_z, grad.known, count);
    MESSAGE("plane trial " << trial << ": rms ln Z " << rms << " over " << count << " px, " << rep.iterations << " CG steps");
    // 1e-5 in ln Z is 4 um at 400 mm.
    CHECK(rms < 1e-5);
    CHECK(count > w * h / 2);
  }
}

TEST_CASE("the DCT solver recovers a sphere with an unknown background (holes weighted down)") {
  sim::rng g(1503);
  const int w = 160, h = 120;
  host::poisson_dct_solver solver(w, h);
  for (int trial = 0; trial < 3; ++trial) {
    const calib::camera_intrinsics cam = random_camera(g, w, h, trial == 2);
    host::pixel_rays rays;
    REQUIRE(host::make_pixel_rays(cam, w, h, rays).ok());
    const double dist = g.uniform(200.0, 600.0);
    // Radius so that the sphere covers about half the image's width.
    const double radius = 0.25 * w / cam.fx_px * dist;
    sphere_surface sp{Eigen::Vector3d(g.uniform(-0.05, 0.05) * dist, g.uniform(-0.05, 0.05) * dist, dist), radius};
    std::vector<float> normals;
    std::vector<double> log_z, est, plain;
    render(rays, sp, normals, log_z);
    host::log_depth_gradients grad;
    host::poisson_report rep;
    REQUIRE(host::integrate_normals(rays, normals.data(), solver, est, host::poisson_options{}, &grad, &rep).ok());
    host::poisson_options fc;
    fc.hole_weight = 1.0;  // plain Frankot-Chellappa, holes at full weight
    REQUIRE(solver.solve(grad, plain, fc).ok());
    int count = 0, count_plain = 0;
    const double rms = rms_up_to_constant(est, log_z, grad.known, count);
    const double rms_plain = rms_up_to_constant(plain, log_z, grad.known, count_plain);
    MESSAGE("sphere trial " << trial << ": rms ln Z " << rms << " (plain FC " << rms_plain << ") over " << count
                            << " px, " << rep.iterations << " CG steps, residual " << rep.relative_residual);
    // In mm at the sphere's distance: the weighted solve well below 0.05 mm; plain FC is pulled
    // flat by the background and is much worse, which is why holes are weighted down.
    CHECK(rms * dist < 0.05);
    CHECK(rms_plain > 5.0 * rms);
    CHECK(count > 1000);
  }
}

TEST_CASE("solve rejects a gradient field of another size; bad ray sizes are rejected") {
  host::poisson_dct_solver solver(8, 6);
  host::log_depth_gradients grad;
  grad.width_px = 6;
  grad.height_px = 8;
  std::vector<double> z;
  CHECK(solver.solve(grad, z).code == status::invalid_argument);
  host::pixel_rays rays;
  CHECK(host::make_pixel_rays(calib::camera_intrinsics{}, 0, 10, rays).code == status::invalid_argument);
  calib::camera_intrinsics zero_f;
  zero_f.fx_px = 0.0;
  CHECK(host::make_pixel_rays(zero_f, 10, 10, rays).code == status::invalid_argument);
}

}  // namespace normal_integration_test
