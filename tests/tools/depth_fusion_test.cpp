// Tests of host/depth_fusion.hpp: a random scene (a tilted plane with a spherical cap, a random
// camera), its normals with smooth and random errors integrated by host/normal_integration.hpp,
// laser points from a random rotating plane with centre noise; the fused map must be better
// than both the laser alone and the photometric surface alone, and equal the laser on the lines.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/host/depth_fusion.hpp"
#include "ridgeline/host/normal_integration.hpp"
#include "ridgeline/sim/rng.hpp"

namespace depth_fusion_test {

using namespace ridgeline;

struct scene {
  Eigen::Vector3d plane_n;  // n . X = d, facing the camera
  double plane_d;
  Eigen::Vector3d centre;
  double radius;
  // The nearest hit of the ray r (x, y, 1): Z and the normal.
  bool hit(const Eigen::Vector3d& r, double& z, Eigen::Vector3d& n) const {
    const double nr = plane_n.dot(r);
    double best = std::numeric_limits<double>::infinity();
    if (nr < -0.1) {
      best = plane_d / nr;
      n = plane_n;
    }
    const double a = r.dot(r), b = -2.0 * r.dot(centre), c = centre.dot(centre) - radius * radius;
    const double disc = b * b - 4.0 * a * c;
    if (disc > 0.0) {
      const double s = (-b - std::sqrt(disc)) / (2.0 * a);
      if (s > 0.0 && s < best) {
        best = s;
        n = (s * r - centre) / radius;
      }
    }
    z = best;
    return std::isfinite(best);
  }
};

TEST_CASE("fused depth beats the laser alone and the photometric surface alone on random scenes") {
  sim::rng g(1531);
  const int w = 160, h = 120;
  host::poisson_dct_solver solver(w, h);
  for (int trial = 0; trial < 3; ++trial) {
    calib::camera_intrinsics cam;
    cam.fx_px = g.uniform(180.0, 300.0);
    cam.fy_px = cam.fx_px;
    cam.cx_px = w / 2.0 + g.uniform(-5.0, 5.0);
    cam.cy_px = h / 2.0 + g.uniform(-5.0, 5.0);
    cam.k1 = g.uniform(-0.1, 0.1);
    host::pixel_rays rays;
    REQUIRE(host::make_pixel_rays(cam, w, h, rays).ok());
    const double dist = g.uniform(300.0, 500.0);
    scene sc;
    sc.plane_n = Eigen::Vector3d(g.uniform(-0.3, 0.3), g.uniform(-0.3, 0.3), -1.0).normalized();
    sc.plane_d = -dist * -sc.plane_n.z();
    sc.radius = g.uniform(0.15, 0.25) * dist * w / cam.fx_px;
    sc.centre = Eigen::Vector3d(g.uniform(-0.05, 0.05) * dist, g.uniform(-0.05, 0.05) * dist, dist + 0.7 * sc.radius);
    // Normals with a smooth tilt error (as a wrong light model gives) and random noise.
    const double bias_rad = g.uniform(0.5, 1.0) * 3.14159265 / 180.0, noise_rad = 0.3 * 3.14159265 / 180.0;
    const double ph = g.uniform(0.0, 6.28);
    std::vector<float> normals(3 * w * h, std::numeric_limits<float>::quiet_NaN());
    std::vector<double> truth_z(w * h, std::numeric_limits<double>::quiet_NaN());
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * w + u);
        double z;
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        if (!sc.hit(Eigen::Vector3d(rays.x[i], rays.y[i], 1.0), z, n)) continue;
        truth_z[i] = z;
        n.x() += bias_rad * std::sin(ph + 3.0 * u / w) + noise_rad * g.normal();
        n.y() += bias_rad * std::cos(ph + 2.0 * v / h) + noise_rad * g.normal();
        n.normalize();
        for (int k = 0; k < 3; ++k) normals[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(n[k]);
      }
    host::log_depth_gradients grad;
    std::vector<double> log_ps;
    REQUIRE(host::integrate_normals(rays, normals.data(), solver, log_ps, host::poisson_options{}, &grad).ok());
    // Laser: planes through a vertical axis at baseline b, one line per frame, every 6 px or so.
    const double baseline = g.uniform(80.0, 150.0) * (trial % 2 == 0 ? 1.0 : -1.0);
    std::vector<host::laser_depth_point> pts;
    const int frames = 24;
    for (int f = 0; f < frames; ++f) {
      // The plane through (baseline, 0, 0) containing the Y axis direction, hitting the optical
      // axis's neighbourhood at column u_f.
      const double u_f = 6.0 + (w - 12.0) * f / (frames - 1.0);
      const double xt = (u_f - cam.cx_px) / cam.fx_px * dist;
      Eigen::Vector3d n(dist, 0.0, -(xt - baseline));  // perpendicular to (xt - b, 0, dist) and Y
      n.normalize();
      const double d = n.x() * baseline;
      for (int v = 0; v < h; ++v) {
        // The sign change of n . X - d along the row (X the surface point of each pixel).
        double prev = std::numeric_limits<double>::quiet_NaN();
        for (int u = 0; u < w; ++u) {
          const std::size_t i = static_cast<std::size_t>(v * w + u);
          const double s = std::isfinite(truth_z[i]) ? n.dot(Eigen::Vector3d(rays.x[i], rays.y[i], 1.0) * truth_z[i]) - d
                                                     : std::numeric_limits<double>::quiet_NaN();
          if (std::isfinite(prev) && std::isfinite(s) && (prev < 0.0) != (s < 0.0)) {
            const double x = u - 1 + prev / (prev - s) + 0.05 * g.normal();  // centre noise 0.05 px
            const result<Eigen::Vector3d> r = calib::pixel_to_ray(cam, x, v);
            if (r) {
              const result<Eigen::Vector3d> X = calib::intersect_ray_plane(Eigen::Vector3d::Zero(), *r, calib::plane{n, d});
              if (X) pts.push_back(host::laser_depth_point{v, static_cast<float>(x), X->z(), f});
            }
            break;
          }
          prev = s;
        }
      }
    }
    REQUIRE(pts.size() > 1000);
    double rms[3];
    int counts[3];
    const host::fusion_mode modes[3] = {host::fusion_mode::fused, host::fusion_mode::laser_only,
                                        host::fusion_mode::photometric_only};
    std::vector<float> fused;
    host::fusion_report rep;
    for (int m = 0; m < 3; ++m) {
      host::fusion_options opt;
      opt.mode = modes[m];
      std::vector<float> depth;
      REQUIRE(host::fuse_depth(w, h, log_ps, grad.known, pts, opt, depth, m == 0 ? &rep : nullptr).ok());
      // The three maps are compared on the pixels the fused one reports.
      if (m == 0) fused = depth;
      double s = 0.0;
      int c = 0;
      for (std::size_t i = 0; i < depth.size(); ++i) {
        if (!std::isfinite(fused[i]) || !std::isfinite(depth[i])) continue;
        s += (depth[i] - truth_z[i]) * (depth[i] - truth_z[i]);
        ++c;
      }
      rms[m] = std::sqrt(s / c);
      counts[m] = c;
    }
    MESSAGE("trial " << trial << ": RMS fused " << rms[0] << " mm, laser only " << rms[1] << " mm, photometric only "
                     << rms[2] << " mm over " << counts[0] << " px; " << rep.points_used << " points, "
                     << rep.points_outliers << " outliers");
    CHECK(rms[0] < rms[1]);
    CHECK(rms[0] < rms[2]);
    CHECK(counts[0] > w * h * 8 / 10);
    // Without the smoothing along and across the lines, the fused depth on a line is the laser's (within
    // the photometric surface's change over a fraction of a pixel).
    host::fusion_options exact_opt;
    exact_opt.line_smoothing_rows = 0;
    exact_opt.field_smoothing_px = 0;
    std::vector<float> exact;
    REQUIRE(host::fuse_depth(w, h, log_ps, grad.known, pts, exact_opt, exact).ok());
    int on_line = 0;
    double on_line_err = 0.0;
    for (const auto& p : pts) {
      const long u = std::lround(p.x_px);
      if (std::fabs(p.x_px - static_cast<float>(u)) > 0.05f) continue;
      const float z = exact[static_cast<std::size_t>(p.row * w + u)];
      if (!std::isfinite(z)) continue;
      on_line_err = std::max(on_line_err, std::fabs(z - p.z_mm) / p.z_mm);
      ++on_line;
    }
    CHECK(on_line > 20);
    CHECK(on_line_err < 2e-3);
  }
}

TEST_CASE("fuse_depth rejects mismatched sizes and a map without usable laser points") {
  std::vector<double> log_ps(4 * 3, 0.0);
  std::vector<std::uint8_t> known(4 * 3, 1);
  std::vector<float> depth;
  std::vector<host::laser_depth_point> pts = {{1, 1.5f, 400.0}};
  CHECK(host::fuse_depth(4, 4, log_ps, known, pts, host::fusion_options{}, depth).code == status::invalid_argument);
  std::vector<host::laser_depth_point> off = {{7, 1.5f, 400.0}, {1, -2.0f, 400.0}, {1, 1.0f, -5.0}};
  host::fusion_report rep;
  CHECK(host::fuse_depth(4, 3, log_ps, known, off, host::fusion_options{}, depth, &rep).code == status::invalid_argument);
  CHECK(rep.points_outside == 3);
  REQUIRE(host::fuse_depth(4, 3, log_ps, known, pts, host::fusion_options{}, depth, &rep).ok());
  CHECK(depth[1 * 4 + 1] == doctest::Approx(400.0f));
  CHECK(rep.points_used == 1);
}

TEST_CASE("laser_distance_px is the Euclidean distance to the nearest rounded point") {
  std::vector<host::laser_depth_point> pts = {{2, 3.4f, 400.0}, {9, 0.6f, 400.0}};
  const std::vector<float> d = host::laser_distance_px(10, 12, pts);
  CHECK(d[2 * 10 + 3] == 0.0f);
  CHECK(d[0] == doctest::Approx(std::sqrt(13.0f)));
  CHECK(d[11 * 10 + 1] == doctest::Approx(2.0f));
  CHECK(std::isinf(host::laser_distance_px(3, 3, {})[4]));
}

}  // namespace depth_fusion_test
