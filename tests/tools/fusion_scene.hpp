// A test scene for the host fusion tests (depth_fusion_test.cpp, sweep_fusion_test.cpp): a
// tilted plane with a spherical cap on a random camera, its truth per pixel, the laser centres
// of a plane rotating about a vertical axis, and a rendered Lambertian background.
#ifndef RIDGELINE_TESTS_TOOLS_FUSION_SCENE_HPP
#define RIDGELINE_TESTS_TOOLS_FUSION_SCENE_HPP

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/photometric/lights.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sweep/types.hpp"

namespace fusion_scene {

using namespace ridgeline;

struct scene {
  calib::camera_intrinsics cam;
  int w = 160, h = 120;
  double dist_mm = 400.0;
  Eigen::Vector3d plane_n;  // n . X = d, facing the camera
  double plane_d = 0.0;
  Eigen::Vector3d centre;
  double radius = 0.0;
  std::vector<double> z_mm;           // truth per pixel (NaN: nothing)
  std::vector<Eigen::Vector3d> n;     // true normals

  bool hit(const Eigen::Vector3d& r, double& z, Eigen::Vector3d& nn) const {
    const double nr = plane_n.dot(r);
    double best = std::numeric_limits<double>::infinity();
    if (nr < -0.1) {
      best = plane_d / nr;
      nn = plane_n;
    }
    const double a = r.dot(r), b = -2.0 * r.dot(centre), c = centre.dot(centre) - radius * radius;
    const double disc = b * b - 4.0 * a * c;
    if (disc > 0.0) {
      const double s = (-b - std::sqrt(disc)) / (2.0 * a);
      if (s > 0.0 && s < best) {
        best = s;
        nn = (s * r - centre) / radius;
      }
    }
    z = best;
    return std::isfinite(best);
  }
};

inline scene random_scene(sim::rng& g, int w, int h) {
  scene sc;
  sc.w = w;
  sc.h = h;
  sc.cam.fx_px = g.uniform(180.0, 300.0) * w / 160.0;
  sc.cam.fy_px = sc.cam.fx_px;
  sc.cam.cx_px = w / 2.0 + g.uniform(-5.0, 5.0);
  sc.cam.cy_px = h / 2.0 + g.uniform(-5.0, 5.0);
  sc.cam.k1 = g.uniform(-0.1, 0.1);
  sc.dist_mm = g.uniform(300.0, 500.0);
  sc.plane_n = Eigen::Vector3d(g.uniform(-0.3, 0.3), g.uniform(-0.3, 0.3), -1.0).normalized();
  sc.plane_d = -sc.dist_mm * -sc.plane_n.z();
  sc.radius = g.uniform(0.15, 0.25) * sc.dist_mm * w / sc.cam.fx_px;
  sc.centre = Eigen::Vector3d(g.uniform(-0.05, 0.05) * sc.dist_mm, g.uniform(-0.05, 0.05) * sc.dist_mm,
                              sc.dist_mm + 0.7 * sc.radius);
  sc.z_mm.assign(static_cast<std::size_t>(w * h), std::numeric_limits<double>::quiet_NaN());
  sc.n.assign(static_cast<std::size_t>(w * h), Eigen::Vector3d::Zero());
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const result<Eigen::Vector3d> r = calib::pixel_to_ray(sc.cam, u, v);
      if (!r) continue;
      double z = 0.0;
      Eigen::Vector3d nn = Eigen::Vector3d::Zero();
      if (!sc.hit(*r, z, nn)) continue;
      sc.z_mm[static_cast<std::size_t>(v * w + u)] = z;
      sc.n[static_cast<std::size_t>(v * w + u)] = nn;
    }
  return sc;
}

/// The plane of frame f of `frames`: through the vertical axis at x = baseline_mm, aimed at
/// column 6 + (w - 12) f / (frames - 1) at the scene's distance.
inline sweep::frame_plane laser_plane(const scene& sc, int f, int frames, double baseline_mm) {
  const double u_f = 6.0 + (sc.w - 12.0) * f / (frames - 1.0);
  const double xt = (u_f - sc.cam.cx_px) / sc.cam.fx_px * sc.dist_mm;
  Eigen::Vector3d n(sc.dist_mm, 0.0, -(xt - baseline_mm));
  n.normalize();
  sweep::frame_plane p;
  p.frame = f;
  for (int k = 0; k < 3; ++k) p.n[k] = n[k];
  p.d_mm = n.x() * baseline_mm;
  return p;
}

/// The laser centre of plane p in row v (sub-pixel column where the surface crosses the plane),
/// or NaN.
inline double laser_centre_px(const scene& sc, const sweep::frame_plane& p, int v) {
  const Eigen::Vector3d n(p.n[0], p.n[1], p.n[2]);
  double prev = std::numeric_limits<double>::quiet_NaN();
  for (int u = 0; u < sc.w; ++u) {
    const std::size_t i = static_cast<std::size_t>(v * sc.w + u);
    double s = std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(sc.z_mm[i])) {
      const result<Eigen::Vector3d> r = calib::pixel_to_ray(sc.cam, u, v);
      if (r) s = n.dot(*r * sc.z_mm[i]) - p.d_mm;
    }
    if (std::isfinite(prev) && std::isfinite(s) && (prev < 0.0) != (s < 0.0)) return u - 1 + prev / (prev - s);
    prev = s;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

/// Three lights from three directions with per-channel attenuation.
inline photometric::light_set random_lights(sim::rng& g, double working_distance_mm, double attenuation_per_mm) {
  photometric::light_set l;
  l.working_distance_mm = static_cast<float>(working_distance_mm);
  for (int k = 0; k < 3; ++k) {
    const double a = 2.0 * 3.14159265358979 * k / 3.0 + g.uniform(-0.3, 0.3);
    const double tilt = g.uniform(0.4, 0.6);
    const Eigen::Vector3d d = Eigen::Vector3d(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), -std::cos(tilt)).normalized();
    l.lights[k].channel = static_cast<rgb_channel>(k);
    for (int c = 0; c < 3; ++c) l.lights[k].direction[c] = static_cast<float>(d[c]);
    l.lights[k].intensity_dn = static_cast<float>(g.uniform(150.0, 200.0));
    l.lights[k].backscatter_dn = static_cast<float>(g.uniform(3.0, 10.0));
    l.lights[k].attenuation_per_mm = static_cast<float>(attenuation_per_mm * (1.0 + 0.5 * k));
  }
  return l;
}

/// The background (8-bit interleaved RGB) of the scene under `lights`: B + E rho (n . l) exp(-A (r - D)),
/// rounded, albedo rho = 0.8, plus Gaussian noise of `noise_dn`.
inline std::vector<std::uint8_t> render_background(const scene& sc, const photometric::light_set& l, sim::rng& g,
                                                   double noise_dn) {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(3 * sc.w * sc.h), 0);
  for (int v = 0; v < sc.h; ++v)
    for (int u = 0; u < sc.w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * sc.w + u);
      if (!std::isfinite(sc.z_mm[i])) continue;
      const result<Eigen::Vector3d> r = calib::pixel_to_ray(sc.cam, u, v);
      const double range = sc.z_mm[i] * r->norm();
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d d(l.lights[k].direction[0], l.lights[k].direction[1], l.lights[k].direction[2]);
        const double shade = std::fmax(0.0, sc.n[i].dot(d));
        const double val = l.lights[k].backscatter_dn +
                           l.lights[k].intensity_dn * 0.8 * shade *
                               std::exp(-l.lights[k].attenuation_per_mm * (range - l.working_distance_mm)) +
                           noise_dn * g.normal();
        img[3 * i + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(std::lround(std::fmin(255.0, std::fmax(0.0, val))));
      }
    }
  return img;
}

}  // namespace fusion_scene

#endif  // RIDGELINE_TESTS_TOOLS_FUSION_SCENE_HPP
