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

// A random step: a floor plane and, beyond the vertical plane X = x_edge, a raised top parallel
// to it (height H towards the camera). x_edge > 0: the wall faces the camera and shows as an
// unknown strip; x_edge < 0: the top's edge occludes the floor. A light's shadow masks the floor
// next to the wall (only in the upper half of the image in odd trials, so there the two
// surfaces touch with known normals and only the laser can cut them).
TEST_CASE("fused depth across a random step: both sides right, nothing ramped across the step") {
  sim::rng g(7215);
  const int w = 160, h = 120;
  host::poisson_dct_solver solver(w, h);
  for (int trial = 0; trial < 4; ++trial) {
    calib::camera_intrinsics cam;
    cam.fx_px = g.uniform(180.0, 300.0);
    cam.fy_px = cam.fx_px;
    cam.cx_px = w / 2.0 + g.uniform(-5.0, 5.0);
    cam.cy_px = h / 2.0 + g.uniform(-5.0, 5.0);
    cam.k1 = g.uniform(-0.05, 0.05);
    host::pixel_rays rays;
    REQUIRE(host::make_pixel_rays(cam, w, h, rays).ok());
    const double dist = g.uniform(300.0, 500.0);
    const Eigen::Vector3d n = Eigen::Vector3d(g.uniform(-0.15, 0.15), g.uniform(-0.15, 0.15), -1.0).normalized();
    const double d_floor = -dist * -n.z();
    const double step_mm = g.uniform(5.0, 30.0);
    const double d_top = d_floor + step_mm;  // n . X = d: n points to the camera (-Z), so nearer means larger d
    const double half_view = 0.5 * w / cam.fx_px * dist;
    const double x_edge = g.uniform(0.15, 0.45) * half_view * (trial % 2 == 0 ? 1.0 : -1.0);
    const double shadow_mm = g.uniform(0.6, 1.2) * step_mm * 0.5;
    const bool partial_shadow = trial % 2 == 1;
    const double noise_rad = 0.2 * 3.14159265 / 180.0;
    std::vector<float> normals(3 * w * h, std::numeric_limits<float>::quiet_NaN());
    std::vector<double> truth_z(w * h, std::numeric_limits<double>::quiet_NaN());
    std::vector<int> side(w * h, 0);  // 1 floor, 2 top, 3 wall, 4 shadow
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * w + u);
        const Eigen::Vector3d r(rays.x[i], rays.y[i], 1.0);
        const double nr = n.dot(r);
        const Eigen::Vector3d top = r * (d_top / nr), floor = r * (d_floor / nr);
        if (top.x() > x_edge) {
          truth_z[i] = top.z();
          side[i] = 2;
        } else if (floor.x() > x_edge) {
          truth_z[i] = x_edge / r.x();  // the wall X = x_edge between the two
          side[i] = 3;
          continue;
        } else {
          truth_z[i] = floor.z();
          side[i] = 1;
          if (floor.x() > x_edge - shadow_mm && (!partial_shadow || v < h / 2)) {
            side[i] = 4;
            continue;
          }
        }
        Eigen::Vector3d m = n;
        m.x() += noise_rad * g.normal();
        m.y() += noise_rad * g.normal();
        m.normalize();
        for (int k = 0; k < 3; ++k) normals[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(m[k]);
      }
    host::log_depth_gradients grad;
    host::gradients_from_normals(rays, normals.data(), grad);
    host::fusion_options opt;
    host::label_regions(w, h, grad.known, host::region_erosion_for(opt, w), grad.region);
    std::vector<double> log_ps;
    REQUIRE(solver.solve(grad, log_ps).ok());
    // Laser: planes through a vertical axis at baseline b, one line every 6 px or so; the
    // centre is where n . X - d changes sign along the row (the wall included: it is seen).
    const double baseline = g.uniform(80.0, 150.0) * (g.uniform01() < 0.5 ? 1.0 : -1.0);
    std::vector<host::laser_depth_point> pts;
    const int frames = 24;
    for (int f = 0; f < frames; ++f) {
      const double u_f = 6.0 + (w - 12.0) * f / (frames - 1.0);
      const double xt = (u_f - cam.cx_px) / cam.fx_px * dist;
      Eigen::Vector3d ln(dist, 0.0, -(xt - baseline));
      ln.normalize();
      const double ld = ln.x() * baseline;
      for (int v = 0; v < h; ++v) {
        double prev = std::numeric_limits<double>::quiet_NaN();
        for (int u = 0; u < w; ++u) {
          const std::size_t i = static_cast<std::size_t>(v * w + u);
          const double sd = ln.dot(Eigen::Vector3d(rays.x[i], rays.y[i], 1.0) * truth_z[i]) - ld;
          if (std::isfinite(prev) && (prev < 0.0) != (sd < 0.0)) {
            // Only where both pixels see the same surface (the laser crossing the step is no
            // centre of either side).
            if (side[i] == side[i - 1]) {
              const double x = u - 1 + prev / (prev - sd) + 0.05 * g.normal();
              const result<Eigen::Vector3d> r = calib::pixel_to_ray(cam, x, v);
              if (r) {
                const double nr = n.dot(*r);
                const double z = (side[i] == 2 ? d_top : side[i] == 3 ? x_edge * nr / r->x() : d_floor) / nr;
                const result<Eigen::Vector3d> X =
                    calib::intersect_ray_plane(Eigen::Vector3d::Zero(), *r, calib::plane{ln, ld});
                if (X && std::fabs(X->z() - z * r->z()) < 1.0) pts.push_back(host::laser_depth_point{v, static_cast<float>(x), X->z(), f});
              }
            }
            break;
          }
          prev = sd;
        }
      }
    }
    REQUIRE(pts.size() > 1000);
    host::fusion_report rep;
    std::vector<float> fused;
    REQUIRE(host::fuse_depth(w, h, log_ps, grad.known, pts, opt, fused, &rep, &grad.region).ok());
    // Per side: the largest error and the coverage of the pixels with a normal.
    double worst[3] = {0.0, 0.0, 0.0};
    int known_px[3] = {0, 0, 0}, fused_px[3] = {0, 0, 0}, masked_fused = 0;
    for (std::size_t i = 0; i < fused.size(); ++i) {
      const int sd = side[i];
      if (sd >= 3) {
        if (std::isfinite(fused[i])) ++masked_fused;
        continue;
      }
      if (!grad.known[i]) continue;
      ++known_px[sd];
      if (!std::isfinite(fused[i])) continue;
      ++fused_px[sd];
      worst[sd] = std::max(worst[sd], std::fabs(fused[i] - truth_z[i]));
    }
    MESSAGE("trial " << trial << ": step " << step_mm << " mm at " << x_edge << " mm, " << (partial_shadow ? "half" : "full")
                     << " shadow; worst error floor " << worst[1] << " mm, top " << worst[2] << " mm; fused " << fused_px[1]
                     << "/" << known_px[1] << " floor px, " << fused_px[2] << "/" << known_px[2] << " top px; " << rep.regions
                     << " regions, " << rep.pixels_at_cuts << " px at cuts");
    // The wall and the shadow have no normal: no depth there (nothing invented).
    CHECK(masked_fused == 0);
    // Both sides are fused (all but the cut's margin and the eroded corners), and right: within
    // 0.5 mm everywhere, where a ramp across the step would be off by up to the step (5..30 mm)
    // next to it. 0.5 mm is about ten times the error of this scene without a step (the laser's
    // 0.05 px centre noise and the 0.2 degree normal noise give a few hundredths of a mm).
    CHECK(fused_px[1] > known_px[1] * 8 / 10);
    CHECK(fused_px[2] > known_px[2] * 8 / 10);
    CHECK(worst[1] < 0.5);
    CHECK(worst[2] < 0.5);
    // The fusion before the regions (one region) does ramp across the step.
    host::fusion_options one = opt;
    one.split_regions = false;
    std::vector<float> ramped;
    REQUIRE(host::fuse_depth(w, h, log_ps, grad.known, pts, one, ramped).ok());
    double worst_one = 0.0;
    for (std::size_t i = 0; i < ramped.size(); ++i)
      if (std::isfinite(ramped[i]) && side[i] <= 2 && grad.known[i])
        worst_one = std::max(worst_one, std::fabs(ramped[i] - truth_z[i]));
    CHECK(worst_one > 0.2 * step_mm);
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
