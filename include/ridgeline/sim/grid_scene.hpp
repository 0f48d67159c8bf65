// ridgeline: the laser-grid simulator's world (issue 14, item 5): a grid projector between two
// cameras, a scene of analytic surfaces, and the ground truth of every grid crossing.
//
// The sensor is the second seed's (binocular-laser-grid-weak-texture.txt, section 2.1): a laser
// projector draws horizontal and vertical strips; two mono cameras see their crossings.
// Rendering is in sim/grid_render.hpp; this header holds the geometry both it and the truth use.
//
// Frames: the world is the left camera's frame (X right, Y down, Z forward, mm), as in
// stereo/stereo_rig.hpp; X_right = R X_left + t_mm. The projector's pose is projector_from_left
// (X_proj = R X_left + t_mm). In the projector frame, vertical strip i is the light plane
// x = tan(i * pitch) z and horizontal strip j the plane y = tan(j * pitch) z, so crossing (i, j)
// is the projector ray (tan(i pitch), tan(j pitch), 1). Each strip is a Gaussian (seed section
// 2.3.1: the strip cross-section is Gaussian, peaked at the centre) across its light
// plane with an angular sigma, so its width in mm grows with distance as a real laser's does.
// Pixel centres are at integer coordinates. The cameras use sim/camera_projection.hpp (the
// simulator's own Brown-Conrady model), never calib/.
//
// No heap, no exceptions: scenes hold a fixed number of primitives; truth goes into caller arrays.
#ifndef RIDGELINE_SIM_GRID_SCENE_HPP
#define RIDGELINE_SIM_GRID_SCENE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"

namespace ridgeline::sim {

// ------------------------------------------------------------------------------------------
// The projector and the camera conditions
// ------------------------------------------------------------------------------------------

/// The grid laser projector (seed section 2.1): strips i = -half_count_i..half_count_i
/// (vertical, i grows with the projector's x) and j = -half_count_j..half_count_j (horizontal).
/// A strip ends half a pitch beyond the last crossing it meets.
struct grid_projector {
  calib::pose projector_from_left{};  ///< X_proj = R X_left + t_mm
  double pitch_rad = 0.026;           ///< angle between neighbouring light planes
  std::int32_t half_count_i = 8;      ///< I: vertical strips -I..I
  std::int32_t half_count_j = 6;      ///< J: horizontal strips -J..J
  double sigma_rad = 7.3e-4;          ///< Gaussian sigma across a light plane (FWHM = 2.355 sigma)
  double peak_dn = 170.0;             ///< one strip's peak on albedo 1, facing the projector (8-bit DN)
  double strip_variation = 0.0;       ///< relative per-strip peak variation, uniform in +-this
  std::uint64_t variation_seed = 1;   ///< seeds the per-strip variation
};

/// The cameras' noise and optics. Intensities are in 8-bit DN; a deeper image scales all of
/// them by (2^bit_depth - 1) / 255.
struct grid_camera_noise {
  double read_noise_dn = 0.8;          ///< Gaussian read noise, standard deviation
  double dn_per_electron = 0.0255;     ///< shot noise: variance = signal_dn * dn_per_electron (0: none)
  double blur_sigma_px = 0.0;          ///< Gaussian optical blur of the strips (0 to 1.5 px; grid_render.hpp)
};

/// Everything of the sensor but the scene: the two cameras, the projector, noise, sampling.
struct grid_setup {
  stereo::stereo_rig rig{};
  grid_projector projector{};
  grid_camera_noise noise{};
  std::int32_t supersample = 3;        ///< samples per pixel per axis (1..8) where a strip is near
  double working_distance_mm = 1000.0; ///< where cameras and projector converge (scene builders)
};

// ------------------------------------------------------------------------------------------
// Scenes
// ------------------------------------------------------------------------------------------

/// Analytic surface primitives, ray-cast per sample (first hit wins).
enum class primitive_kind : std::uint8_t {
  plane,     ///< infinite plane through `centre_mm`, normal axes.col(2)
  patch,     ///< rectangle: centre, in-plane axes col(0), col(1), half sizes size.x, size.y, normal col(2)
  box,       ///< solid box: centre, axes (columns), half sizes size (x, y, z)
  sphere,    ///< centre, radius size.x
  cylinder,  ///< open tube: axis through centre along axes.col(2), radius size.x, half length size.z
};

/// One primitive of a scene; all in the left camera frame (mm).
struct surface_primitive {
  primitive_kind kind = primitive_kind::plane;
  Eigen::Vector3d centre_mm = Eigen::Vector3d(0.0, 0.0, 1000.0);
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< orthonormal columns
  Eigen::Vector3d size_mm = Eigen::Vector3d(1.0, 1.0, 1.0);
  double albedo = 1.0;  ///< reflectance scale of both ambient and laser light (0..2)
};

/// The surfaces the scene builders make.
enum class grid_surface : std::uint8_t {
  plane,         ///< one tilted plane
  fold_convex,   ///< a box edge: two planes meeting at a ridge towards the cameras
  fold_concave,  ///< two planes meeting at a valley away from the cameras
  cylinder,      ///< a cylinder standing before a back plane
  sphere,        ///< a sphere before a back plane
  step,          ///< a box standing on a plane: camera occlusion and projector shadow
};

constexpr const char* to_string(grid_surface s) noexcept {
  switch (s) {
    case grid_surface::plane: return "plane";
    case grid_surface::fold_convex: return "fold_convex";
    case grid_surface::fold_concave: return "fold_concave";
    case grid_surface::cylinder: return "cylinder";
    case grid_surface::sphere: return "sphere";
    case grid_surface::step: return "step";
  }
  return "unknown";
}

/// Ambient light presets (8-bit DN on albedo 1).
enum class ambient_level : std::uint8_t { normal, dim, none };

constexpr double ambient_dn(ambient_level a) noexcept {
  return a == ambient_level::normal ? 40.0 : a == ambient_level::dim ? 10.0 : 0.0;
}

/// A scene: up to max_primitives surfaces, ambient light and a weak texture (a smooth,
/// low-contrast albedo variation, seed section 1: weak-texture surfaces).
struct grid_scene {
  static constexpr std::int32_t max_primitives = 8;
  surface_primitive primitives[max_primitives]{};
  std::int32_t count = 0;
  double ambient_dn = 40.0;        ///< ambient light on albedo 1 (8-bit DN)
  double texture_contrast = 0.08;  ///< albedo varies by +- this (0..0.9)
  double texture_period_mm = 40.0; ///< the texture's longest period
  double background_dn = 0.0;      ///< what a ray that hits nothing sees

  /// Appends a primitive. buffer_full when the scene has max_primitives already.
  status add(const surface_primitive& p) noexcept {
    if (count >= max_primitives) return status::buffer_full;
    primitives[count++] = p;
    return status::ok;
  }
};

/// The first hit of a ray: distance parameter t (in units of the direction's length), the point,
/// the unit normal facing the ray, and which face (primitive * 8 + face) it belongs to.
struct ray_hit {
  double t = 0.0;
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  std::int32_t face = -1;  ///< -1: nothing hit
  double albedo = 0.0;
};

namespace detail {

inline constexpr double hit_epsilon = 1e-9;

inline bool hit_plane(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& c,
                      const Eigen::Vector3d& n, double& t) noexcept {
  const double den = n.dot(d);
  if (!(std::fabs(den) > 1e-15)) return false;
  t = n.dot(c - o) / den;
  return t > hit_epsilon;
}

// Ray against one primitive; t_best is updated (and true returned) when this hit is nearer.
inline bool hit_primitive(const surface_primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                          double& t_best, Eigen::Vector3d& normal, std::int32_t& face) noexcept {
  switch (p.kind) {
    case primitive_kind::plane: {
      double t = 0.0;
      const Eigen::Vector3d n = p.axes.col(2);
      if (!hit_plane(o, d, p.centre_mm, n, t) || !(t < t_best)) return false;
      t_best = t;
      normal = n;
      face = 0;
      return true;
    }
    case primitive_kind::patch: {
      double t = 0.0;
      const Eigen::Vector3d n = p.axes.col(2);
      if (!hit_plane(o, d, p.centre_mm, n, t) || !(t < t_best)) return false;
      const Eigen::Vector3d q = o + t * d - p.centre_mm;
      if (std::fabs(q.dot(p.axes.col(0))) > p.size_mm.x() || std::fabs(q.dot(p.axes.col(1))) > p.size_mm.y())
        return false;
      t_best = t;
      normal = n;
      face = 0;
      return true;
    }
    case primitive_kind::box: {
      // Slab method in the box's frame.
      const Eigen::Vector3d lo = p.axes.transpose() * (o - p.centre_mm);
      const Eigen::Vector3d ld = p.axes.transpose() * d;
      double t_near = -1e300;
      double t_far = 1e300;
      int axis_near = -1;
      int axis_far = -1;
      for (int a = 0; a < 3; ++a) {
        const double h = p.size_mm[a];
        if (std::fabs(ld[a]) < 1e-15) {
          if (lo[a] < -h || lo[a] > h) return false;
          continue;
        }
        double t0 = (-h - lo[a]) / ld[a];
        double t1 = (h - lo[a]) / ld[a];
        if (t0 > t1) {
          const double s = t0;
          t0 = t1;
          t1 = s;
        }
        if (t0 > t_near) {
          t_near = t0;
          axis_near = a;
        }
        if (t1 < t_far) {
          t_far = t1;
          axis_far = a;
        }
      }
      if (t_near > t_far) return false;
      double t = t_near;
      int axis = axis_near;
      if (!(t > hit_epsilon)) {  // inside the box: the exit face
        t = t_far;
        axis = axis_far;
      }
      if (!(t > hit_epsilon) || !(t < t_best) || axis < 0) return false;
      const double sgn = (lo[axis] + t * ld[axis]) > 0.0 ? 1.0 : -1.0;
      t_best = t;
      normal = sgn * p.axes.col(axis);
      face = axis * 2 + (sgn > 0.0 ? 1 : 0);
      return true;
    }
    case primitive_kind::sphere: {
      const Eigen::Vector3d oc = o - p.centre_mm;
      const double a = d.squaredNorm();
      const double b = oc.dot(d);
      const double c = oc.squaredNorm() - p.size_mm.x() * p.size_mm.x();
      const double disc = b * b - a * c;
      if (!(disc >= 0.0)) return false;
      const double s = std::sqrt(disc);
      double t = (-b - s) / a;
      if (!(t > hit_epsilon)) t = (-b + s) / a;
      if (!(t > hit_epsilon) || !(t < t_best)) return false;
      t_best = t;
      normal = (o + t * d - p.centre_mm) / p.size_mm.x();
      face = 0;
      return true;
    }
    case primitive_kind::cylinder: {
      const Eigen::Vector3d ax = p.axes.col(2);
      const Eigen::Vector3d oc = o - p.centre_mm;
      const Eigen::Vector3d op = oc - oc.dot(ax) * ax;
      const Eigen::Vector3d dp = d - d.dot(ax) * ax;
      const double a = dp.squaredNorm();
      if (!(a > 1e-24)) return false;
      const double b = op.dot(dp);
      const double c = op.squaredNorm() - p.size_mm.x() * p.size_mm.x();
      const double disc = b * b - a * c;
      if (!(disc >= 0.0)) return false;
      const double s = std::sqrt(disc);
      const double roots[2] = {(-b - s) / a, (-b + s) / a};
      for (int k = 0; k < 2; ++k) {
        const double t = roots[k];
        if (!(t > hit_epsilon) || !(t < t_best)) continue;
        const double h = (oc + t * d).dot(ax);
        if (std::fabs(h) > p.size_mm.z()) continue;
        const Eigen::Vector3d q = oc + t * d;
        t_best = t;
        normal = (q - q.dot(ax) * ax) / p.size_mm.x();
        face = k;
        return true;
      }
      return false;
    }
  }
  return false;
}

// sin(2 pi cycles) to 1e-7 by a Taylor polynomial after range reduction: the texture needs
// no more, and std::sin of large arguments was a fifth of the rendering time.
inline double sin_cycles(double cycles) noexcept {
  double y = 6.283185307179586 * (cycles - std::floor(cycles + 0.5));  // [-pi, pi]
  if (y > 1.5707963267948966) y = 3.141592653589793 - y;
  if (y < -1.5707963267948966) y = -3.141592653589793 - y;
  const double y2 = y * y;
  return y * (1.0 + y2 * (-1.0 / 6 + y2 * (1.0 / 120 + y2 * (-1.0 / 5040 + y2 * (1.0 / 362880 - y2 / 39916800.0)))));
}

// The weak texture: a smooth albedo factor 1 + contrast * (...) in [1 - contrast, 1 + contrast],
// a function of the 3-D point so that both cameras see the same surface.
inline double texture_factor(const grid_scene& s, const Eigen::Vector3d& x) noexcept {
  if (s.texture_contrast == 0.0) return 1.0;
  const double k = 1.0 / s.texture_period_mm;
  const double a = sin_cycles(k * (0.80 * x.x() + 0.35 * x.y() + 0.49 * x.z()) + 0.11);
  const double b = sin_cycles(k * (-0.42 * x.x() + 1.31 * x.y() + 0.29 * x.z()) + 0.33);
  return 1.0 + s.texture_contrast * 0.5 * (a + b);
}

inline bool orthonormal(const Eigen::Matrix3d& r) noexcept {
  return ((r.transpose() * r) - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 &&
         std::fabs(r.determinant() - 1.0) < 1e-9;
}

inline bool finite(double x) noexcept { return std::isfinite(x); }

inline bool valid_camera(const stereo::camera_view& v) noexcept {
  const calib::camera_intrinsics& c = v.camera;
  if (v.width_px < 8 || v.height_px < 8 || v.width_px > 16384 || v.height_px > 16384) return false;
  if (!(c.fx_px > 1.0) || !(c.fy_px > 1.0) || !finite(c.fx_px) || !finite(c.fy_px)) return false;
  if (!finite(c.cx_px) || !finite(c.cy_px)) return false;
  if (!finite(c.k1) || !finite(c.k2) || !finite(c.k3) || !finite(c.p1) || !finite(c.p2)) return false;
  if (std::fabs(c.k1) > 2.0 || std::fabs(c.k2) > 5.0 || std::fabs(c.k3) > 10.0 || std::fabs(c.p1) > 0.1 ||
      std::fabs(c.p2) > 0.1)
    return false;
  return true;
}

// A per-strip intensity factor, deterministic in (seed, strip): no storage needed.
inline double strip_factor(const grid_projector& p, std::int32_t strip, bool vertical) noexcept {
  if (p.strip_variation == 0.0) return 1.0;
  std::uint64_t st = p.variation_seed * 0x9e3779b97f4a7c15ull +
                     static_cast<std::uint64_t>(static_cast<std::int64_t>(strip) * 2 + (vertical ? 1 : 0));
  const double u = static_cast<double>(splitmix64_next(st) >> 11) * (1.0 / 9007199254740992.0);
  return 1.0 + p.strip_variation * (2.0 * u - 1.0);
}

}  // namespace detail

/// Casts the ray o + t d (t > 0; d need not be unit) into the scene; the nearest hit, with
/// face -1 when nothing is hit.
inline ray_hit cast_ray(const grid_scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d) noexcept {
  ray_hit h;
  double t_best = 1e300;
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  std::int32_t face = -1;
  std::int32_t best = -1;
  for (std::int32_t k = 0; k < s.count; ++k) {
    std::int32_t f = -1;
    if (detail::hit_primitive(s.primitives[k], o, d, t_best, n, f)) {
      best = k;
      face = f;
      h.normal = n;
    }
  }
  if (best < 0) return h;
  h.t = t_best;
  h.point_mm = o + t_best * d;
  if (h.normal.dot(d) > 0.0) h.normal = -h.normal;
  h.face = best * 8 + face;
  h.albedo = s.primitives[best].albedo * detail::texture_factor(s, h.point_mm);
  return h;
}

/// Checks a scene: 1..max_primitives primitives with positive sizes, orthonormal axes, albedo
/// in [0, 2], ambient and background in [0, 255], contrast in [0, 0.9], period > 0.
/// invalid_argument otherwise.
inline status validate(const grid_scene& s) noexcept {
  if (s.count < 1 || s.count > grid_scene::max_primitives) return status::invalid_argument;
  if (!(s.ambient_dn >= 0.0 && s.ambient_dn <= 255.0)) return status::invalid_argument;
  if (!(s.background_dn >= 0.0 && s.background_dn <= 255.0)) return status::invalid_argument;
  if (!(s.texture_contrast >= 0.0 && s.texture_contrast <= 0.9)) return status::invalid_argument;
  if (!(s.texture_period_mm > 0.0) || !detail::finite(s.texture_period_mm)) return status::invalid_argument;
  for (std::int32_t k = 0; k < s.count; ++k) {
    const surface_primitive& p = s.primitives[k];
    if (!detail::orthonormal(p.axes)) return status::invalid_argument;
    if (!p.centre_mm.allFinite()) return status::invalid_argument;
    if (!(p.albedo >= 0.0 && p.albedo <= 2.0)) return status::invalid_argument;
    const bool need3 = p.kind == primitive_kind::box;
    const bool need2 = need3 || p.kind == primitive_kind::patch;
    if (p.kind != primitive_kind::plane && !(p.size_mm.x() > 0.0)) return status::invalid_argument;
    if (need2 && !(p.size_mm.y() > 0.0)) return status::invalid_argument;
    if ((need3 || p.kind == primitive_kind::cylinder) && !(p.size_mm.z() > 0.0)) return status::invalid_argument;
  }
  return status::ok;
}

/// Checks a setup: cameras with sizes 8..16384 px, positive focal lengths and moderate
/// distortion, orthonormal rotations, supersample 1..8, pitch in (0, 0.5] rad, sigma in
/// (0, pitch / 4], half counts 0..64 with (I + 0.5) pitch and (J + 0.5) pitch < 1.4 rad, peak in [0, 1000] DN,
/// variation in [0, 0.9], noise >= 0, blur in [0, 1.5] px. invalid_argument otherwise.
inline status validate(const grid_setup& g) noexcept {
  if (!detail::valid_camera(g.rig.left) || !detail::valid_camera(g.rig.right)) return status::invalid_argument;
  if (!detail::orthonormal(g.rig.right_from_left.R) || !g.rig.right_from_left.t_mm.allFinite())
    return status::invalid_argument;
  const grid_projector& p = g.projector;
  if (!detail::orthonormal(p.projector_from_left.R) || !p.projector_from_left.t_mm.allFinite())
    return status::invalid_argument;
  if (g.supersample < 1 || g.supersample > 8) return status::invalid_argument;
  if (!(p.pitch_rad > 0.0 && p.pitch_rad <= 0.5)) return status::invalid_argument;
  if (!(p.sigma_rad > 0.0 && p.sigma_rad <= 0.25 * p.pitch_rad)) return status::invalid_argument;
  if (p.half_count_i < 0 || p.half_count_i > 64 || p.half_count_j < 0 || p.half_count_j > 64)
    return status::invalid_argument;
  if (!((p.half_count_i + 0.5) * p.pitch_rad < 1.4) || !((p.half_count_j + 0.5) * p.pitch_rad < 1.4))
    return status::invalid_argument;
  if (!(p.peak_dn >= 0.0 && p.peak_dn <= 1000.0)) return status::invalid_argument;
  if (!(p.strip_variation >= 0.0 && p.strip_variation <= 0.9)) return status::invalid_argument;
  const grid_camera_noise& n = g.noise;
  if (!(n.read_noise_dn >= 0.0 && n.read_noise_dn < 100.0)) return status::invalid_argument;
  if (!(n.dn_per_electron >= 0.0 && n.dn_per_electron < 10.0)) return status::invalid_argument;
  if (!(n.blur_sigma_px >= 0.0 && n.blur_sigma_px <= 1.5)) return status::invalid_argument;
  if (!(g.working_distance_mm > 0.0) || !detail::finite(g.working_distance_mm)) return status::invalid_argument;
  return status::ok;
}

// ------------------------------------------------------------------------------------------
// Projector geometry
// ------------------------------------------------------------------------------------------

/// The projector's centre in the left frame (mm).
inline Eigen::Vector3d projector_centre(const grid_setup& g) noexcept {
  const calib::pose& p = g.projector.projector_from_left;
  return -(p.R.transpose() * p.t_mm);
}

/// The right camera's centre in the left frame (mm).
inline Eigen::Vector3d right_camera_centre(const grid_setup& g) noexcept {
  const calib::pose& p = g.rig.right_from_left;
  return -(p.R.transpose() * p.t_mm);
}

/// The direction (left frame, not unit) of crossing (i, j)'s projector ray.
inline Eigen::Vector3d crossing_direction(const grid_setup& g, std::int32_t i, std::int32_t j) noexcept {
  const double pr = g.projector.pitch_rad;
  const Eigen::Vector3d dp(std::tan(i * pr), std::tan(j * pr), 1.0);
  return g.projector.projector_from_left.R.transpose() * dp;
}

/// Light plane of vertical strip i (horizontal = false) or horizontal strip j (true), in the left
/// frame: n . X = d_mm with |n| = 1.
inline calib::plane light_plane(const grid_setup& g, std::int32_t index, bool horizontal) noexcept {
  const double tn = std::tan(index * g.projector.pitch_rad);
  Eigen::Vector3d np = horizontal ? Eigen::Vector3d(0.0, 1.0, -tn) : Eigen::Vector3d(1.0, 0.0, -tn);
  np.normalize();
  calib::pose left_from_projector;
  left_from_projector.R = g.projector.projector_from_left.R.transpose();
  left_from_projector.t_mm = projector_centre(g);
  calib::plane pl;
  pl.n = np;
  pl.d_mm = 0.0;
  return transform_plane(left_from_projector, pl);
}

/// The laser irradiance factor at a point seen in projector coordinates xp (mm): the sum of
/// the nearest vertical and horizontal strips' Gaussians exp(-a^2 / (2 sigma^2)), a the sine of
/// the angle between the point's direction and the light plane (each at most strip_factor), before
/// shadowing, albedo and incidence. `near` is false (and 0 returned) when both are farther
/// than `cutoff_sigmas` sigmas.
inline double laser_profile(const grid_projector& p, const Eigen::Vector3d& xp, double cutoff_sigmas,
                            bool& near) noexcept {
  near = false;
  if (!(xp.z() > 0.0)) return 0.0;
  const double inv_norm = 1.0 / xp.norm();
  const double az = std::atan2(xp.x(), xp.z());
  const double el = std::atan2(xp.y(), xp.z());
  const double lim_i = (p.half_count_i + 0.5) * p.pitch_rad;
  const double lim_j = (p.half_count_j + 0.5) * p.pitch_rad;
  if (std::fabs(az) > lim_i + 4.0 * p.sigma_rad || std::fabs(el) > lim_j + 4.0 * p.sigma_rad) return 0.0;
  const double cut = cutoff_sigmas * p.sigma_rad;
  const double inv2s2 = 0.5 / (p.sigma_rad * p.sigma_rad);
  double sum = 0.0;
  // Vertical strip: the nearest i by azimuth; angle from its plane via the plane normal.
  const std::int32_t i = static_cast<std::int32_t>(std::lround(az / p.pitch_rad));
  if (i >= -p.half_count_i && i <= p.half_count_i && std::fabs(el) <= lim_j) {
    const double tn = std::tan(i * p.pitch_rad);
    const double s = (xp.x() - tn * xp.z()) / std::sqrt(1.0 + tn * tn) * inv_norm;
    if (std::fabs(s) < cut) {
      const double a = s;
      near = true;
      sum += detail::strip_factor(p, i, true) * std::exp(-a * a * inv2s2);
    }
  }
  const std::int32_t j = static_cast<std::int32_t>(std::lround(el / p.pitch_rad));
  if (j >= -p.half_count_j && j <= p.half_count_j && std::fabs(az) <= lim_i) {
    const double tn = std::tan(j * p.pitch_rad);
    const double s = (xp.y() - tn * xp.z()) / std::sqrt(1.0 + tn * tn) * inv_norm;
    if (std::fabs(s) < cut) {
      const double a = s;
      near = true;
      sum += detail::strip_factor(p, j, false) * std::exp(-a * a * inv2s2);
    }
  }
  return sum;
}

/// True when the projector's ray to `x_mm` (a surface point, left frame) reaches it first, i.e.
/// the point is not in the projector's shadow.
inline bool lit_by_projector(const grid_setup& g, const grid_scene& s, const Eigen::Vector3d& x_mm) noexcept {
  const Eigen::Vector3d pc = projector_centre(g);
  const ray_hit h = cast_ray(s, pc, x_mm - pc);
  return h.face >= 0 && h.t >= 1.0 - 1e-7;
}

/// True when the camera with centre `c_mm` (left frame) sees the surface point `x_mm` (no
/// surface in between).
inline bool seen_from(const grid_scene& s, const Eigen::Vector3d& c_mm, const Eigen::Vector3d& x_mm) noexcept {
  const ray_hit h = cast_ray(s, c_mm, x_mm - c_mm);
  return h.face >= 0 && h.t >= 1.0 - 1e-7;
}

// ------------------------------------------------------------------------------------------
// Ground truth
// ------------------------------------------------------------------------------------------

/// Why a crossing is not visible in one camera (bit flags; 0 = visible).
enum crossing_flag : std::uint8_t {
  crossing_no_surface = 1u << 0,    ///< the projector ray hits nothing
  crossing_outside_image = 1u << 1, ///< the point projects outside the image (with the margin) or behind
  crossing_occluded = 1u << 2,      ///< a surface lies between the camera and the point, or the
                                    ///< surface turns its back to the camera
  crossing_near_edge = 1u << 3,     ///< within the edge margin of an occlusion, shadow or fold edge
                                    ///< (visible, but its arms are not all on one face and in view)
};

/// Truth of one crossing (i, j).
struct crossing_truth {
  std::int32_t i = 0;
  std::int32_t j = 0;
  Eigen::Vector3d point_mm = Eigen::Vector3d::Zero();  ///< projector ray's first hit, left frame
  double u_left_px = 0.0, v_left_px = 0.0;             ///< distorted pixel in the left image
  double u_right_px = 0.0, v_right_px = 0.0;           ///< distorted pixel in the right image
  std::uint8_t flags_left = 0;                         ///< crossing_flag bits for the left camera
  std::uint8_t flags_right = 0;
  std::int32_t face = -1;                              ///< the scene face hit (primitive * 8 + face)
  /// The strips' directions through the crossing in each image (as grid/types.hpp's
  /// crossing_point): dv/du of horizontal strip j and du/dv of vertical strip i, by central
  /// differences along the light planes over +-0.02 pitch; 0 where a camera cannot see them.
  double horizontal_slope_left = 0.0, vertical_slope_left = 0.0;
  double horizontal_slope_right = 0.0, vertical_slope_right = 0.0;

  /// Visible: a surface, inside the image, not occluded (near_edge allowed).
  constexpr bool visible_left() const noexcept { return (flags_left & ~crossing_near_edge) == 0; }
  constexpr bool visible_right() const noexcept { return (flags_right & ~crossing_near_edge) == 0; }
  /// Visible and clear of edges: what detectors should find without excuse.
  constexpr bool clean_left() const noexcept { return flags_left == 0; }
  constexpr bool clean_right() const noexcept { return flags_right == 0; }
};

/// Options of grid_truth.
struct grid_truth_options {
  double image_margin_px = 8.0;  ///< a crossing closer than this to the image border is outside
  double edge_margin = 0.4;      ///< near_edge radius along the arms, as a fraction of the pitch
};

/// Counts of grid_truth.
struct grid_truth_summary {
  std::int32_t crossings = 0;      ///< (2I+1)(2J+1)
  std::int32_t stored = 0;
  std::int32_t overflow = 0;       ///< crossings that did not fit the caller's array
  std::int32_t visible_left = 0;
  std::int32_t visible_right = 0;
  std::int32_t visible_both = 0;
  std::int32_t clean_both = 0;     ///< visible in both and not near an edge
};

namespace detail {

inline std::uint8_t camera_flags(const grid_setup& g, const grid_scene& s, const Eigen::Vector3d& x,
                                 const Eigen::Vector3d& normal, bool right, const grid_truth_options& o, double& u,
                                 double& v) noexcept {
  const stereo::camera_view& cam = right ? g.rig.right : g.rig.left;
  const Eigen::Vector3d xc = right ? apply(g.rig.right_from_left, x) : x;
  std::uint8_t f = 0;
  if (!project_camera_point(cam.camera, xc, u, v)) {
    u = v = 0.0;
    return crossing_outside_image;
  }
  // Distortion folds back far outside the field of view: require the undistorted ray to agree.
  if (!(u >= o.image_margin_px && v >= o.image_margin_px && u <= cam.width_px - 1 - o.image_margin_px &&
        v <= cam.height_px - 1 - o.image_margin_px))
    f |= crossing_outside_image;
  const Eigen::Vector3d c = right ? right_camera_centre(g) : Eigen::Vector3d::Zero();
  // Hidden: something in between, or the surface turns its back to the camera (the normal
  // faces the projector; an open patch lit from one side is dark from the other).
  if (!seen_from(s, c, x) || !(normal.dot(c - x) > 0.0)) f |= crossing_occluded;
  return f;
}

}  // namespace detail

/// The truth of every crossing (i, j), i = -I..I outer, j = -J..J inner loop order. Fills
/// out[0..capacity) and `summary`. Returns invalid_argument for a bad setup or scene (summary
/// zeroed, out untouched), buffer_full when some crossings did not fit (the first `capacity` are
/// stored and all are counted in summary, overflow included), ok otherwise. `out` may be null
/// with capacity 0 to count only.
inline status grid_truth(const grid_setup& g, const grid_scene& s, crossing_truth* out, std::size_t capacity,
                         grid_truth_summary& summary, const grid_truth_options& o = {}) noexcept {
  summary = grid_truth_summary{};
  if (validate(g) != status::ok || validate(s) != status::ok) return status::invalid_argument;
  if (out == nullptr && capacity != 0) return status::invalid_argument;
  if (!(o.image_margin_px >= 0.0) || !(o.edge_margin >= 0.0 && o.edge_margin < 1.0)) return status::invalid_argument;
  const Eigen::Vector3d pc = projector_centre(g);
  const Eigen::Vector3d cr = right_camera_centre(g);
  const grid_projector& p = g.projector;
  for (std::int32_t i = -p.half_count_i; i <= p.half_count_i; ++i) {
    for (std::int32_t j = -p.half_count_j; j <= p.half_count_j; ++j) {
      crossing_truth t;
      t.i = i;
      t.j = j;
      const ray_hit h = cast_ray(s, pc, crossing_direction(g, i, j));
      if (h.face < 0) {
        t.flags_left = t.flags_right = crossing_no_surface;
      } else {
        t.point_mm = h.point_mm;
        t.face = h.face;
        t.flags_left = detail::camera_flags(g, s, h.point_mm, h.normal, false, o, t.u_left_px, t.v_left_px);
        t.flags_right = detail::camera_flags(g, s, h.point_mm, h.normal, true, o, t.u_right_px, t.v_right_px);
        // Strip directions in both images by central differences along the two light planes.
        const double eps = 0.02;
        const double pr = p.pitch_rad;
        const Eigen::Matrix3d left_from_p = p.projector_from_left.R.transpose();
        for (int along_i = 0; along_i < 2; ++along_i) {  // 0: vertical strip (vary j), 1: horizontal (vary i)
          double uu[2][2] = {};
          double vv[2][2] = {};
          bool ok = true;
          for (int sgn = 0; sgn < 2 && ok; ++sgn) {
            const double e = sgn == 0 ? -eps : eps;
            const Eigen::Vector3d dp(std::tan((i + (along_i ? e : 0.0)) * pr), std::tan((j + (along_i ? 0.0 : e)) * pr), 1.0);
            const ray_hit hs = cast_ray(s, pc, left_from_p * dp);
            if (hs.face < 0) {
              ok = false;
              break;
            }
            ok = project_camera_point(g.rig.left.camera, hs.point_mm, uu[0][sgn], vv[0][sgn]) &&
                 project_camera_point(g.rig.right.camera, apply(g.rig.right_from_left, hs.point_mm), uu[1][sgn],
                                      vv[1][sgn]);
          }
          if (!ok) continue;
          for (int cam = 0; cam < 2; ++cam) {
            const double du = uu[cam][1] - uu[cam][0];
            const double dv = vv[cam][1] - vv[cam][0];
            const double slope = along_i ? (std::fabs(du) > 1e-12 ? dv / du : 0.0) : (std::fabs(dv) > 1e-12 ? du / dv : 0.0);
            double& target = along_i ? (cam ? t.horizontal_slope_right : t.horizontal_slope_left)
                                     : (cam ? t.vertical_slope_right : t.vertical_slope_left);
            target = slope;
          }
        }
        // Near an edge: a point along any of the four arms within the margin lies on another
        // face (fold, step, silhouette), or is hidden from a camera (occlusion edge).
        if (o.edge_margin > 0.0) {
          bool edge_l = false;
          bool edge_r = false;
          for (int k = 1; k <= 4 && !(edge_l && edge_r); ++k) {
            const double off = o.edge_margin * (k / 4.0);
            const double di[4] = {off, -off, 0.0, 0.0};
            const double dj[4] = {0.0, 0.0, off, -off};
            for (int a = 0; a < 4; ++a) {
              const Eigen::Vector3d dp(std::tan((i + di[a]) * pr), std::tan((j + dj[a]) * pr), 1.0);
              const ray_hit ha = cast_ray(s, pc, left_from_p * dp);
              if (ha.face != h.face) {
                edge_l = edge_r = true;
                break;
              }
              if (!seen_from(s, Eigen::Vector3d::Zero(), ha.point_mm)) edge_l = true;
              if (!seen_from(s, cr, ha.point_mm)) edge_r = true;
            }
          }
          if (edge_l) t.flags_left |= crossing_near_edge;
          if (edge_r) t.flags_right |= crossing_near_edge;
        }
      }
      ++summary.crossings;
      if (t.visible_left()) ++summary.visible_left;
      if (t.visible_right()) ++summary.visible_right;
      if (t.visible_left() && t.visible_right()) ++summary.visible_both;
      if (t.clean_left() && t.clean_right()) ++summary.clean_both;
      if (static_cast<std::size_t>(summary.stored) < capacity) {
        out[summary.stored++] = t;
      } else {
        ++summary.overflow;
      }
    }
  }
  return summary.overflow > 0 ? status::buffer_full : status::ok;
}

// ------------------------------------------------------------------------------------------
// Setups: presets and random rigs
// ------------------------------------------------------------------------------------------

/// The pose (X_frame = R X_left + t) of a camera-like frame with its centre at `centre_mm`,
/// its z axis towards `target_mm`, x roughly along the left camera's x, then rolled by `roll_rad`
/// about its z axis.
inline calib::pose look_at(const Eigen::Vector3d& centre_mm, const Eigen::Vector3d& target_mm,
                           double roll_rad) noexcept {
  const Eigen::Vector3d z = (target_mm - centre_mm).normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d rows;
  rows.row(0) = x.transpose();
  rows.row(1) = y.transpose();
  rows.row(2) = z.transpose();
  calib::pose p;
  p.R = axis_angle(Eigen::Vector3d::UnitZ(), roll_rad) * rows;
  p.t_mm = -(p.R * centre_mm);
  return p;
}

/// The second seed's setup class (issue 14, benchmarks): 2048 x 2048 cameras with f = 3500 px
/// (a 19 mm lens on 5.5 um pixels), baseline 120 mm, toed in to meet at 1 m; the projector
/// between them, 25 mm above the baseline, 17 x 13 = 221 crossings at a pitch of 0.026 rad
/// (91 px at 1 m), strips 6 px wide (FWHM), two strips saturating an 8-bit crossing.
inline grid_setup seed_grid_setup() noexcept {
  grid_setup g;
  calib::camera_intrinsics c;
  c.fx_px = 3500.0;
  c.fy_px = 3500.0;
  c.cx_px = 1023.5;
  c.cy_px = 1023.5;
  c.k1 = -0.08;
  c.k2 = 0.12;
  c.p1 = 2e-4;
  c.p2 = -1e-4;
  g.rig.left.camera = c;
  g.rig.left.width_px = g.rig.left.height_px = 2048;
  g.rig.right = g.rig.left;
  g.rig.right.camera.cx_px = 1026.0;
  g.rig.right.camera.cy_px = 1021.0;
  g.rig.right.camera.k1 = -0.075;
  g.working_distance_mm = 1000.0;
  const Eigen::Vector3d target(0.0, 0.0, 1000.0);
  g.rig.right_from_left = look_at(Eigen::Vector3d(120.0, 0.0, 0.0), target, 0.002);
  g.projector.projector_from_left = look_at(Eigen::Vector3d(60.0, -25.0, 5.0), target, 0.0);
  g.projector.pitch_rad = 0.026;
  g.projector.half_count_i = 8;
  g.projector.half_count_j = 6;
  g.projector.sigma_rad = 6.0 / 2.3548 / 3500.0;
  g.projector.peak_dn = 170.0;
  g.projector.strip_variation = 0.1;
  return g;
}

/// A second, different setup for benchmarks: 1280 x 1024 cameras, f = 2200 px, baseline 80 mm,
/// meeting at 700 mm, stronger distortion, the grid rolled by 3 degrees, 15 x 11 crossings at
/// 0.03 rad (66 px at 700 mm), strips 5 px wide.
inline grid_setup compact_grid_setup() noexcept {
  grid_setup g;
  calib::camera_intrinsics c;
  c.fx_px = 2200.0;
  c.fy_px = 2200.0;
  c.cx_px = 642.0;
  c.cy_px = 509.0;
  c.k1 = 0.15;
  c.k2 = -0.3;
  c.p1 = -5e-4;
  c.p2 = 3e-4;
  g.rig.left.camera = c;
  g.rig.left.width_px = 1280;
  g.rig.left.height_px = 1024;
  g.rig.right = g.rig.left;
  g.rig.right.camera.cx_px = 637.0;
  g.rig.right.camera.fx_px = g.rig.right.camera.fy_px = 2190.0;
  g.working_distance_mm = 700.0;
  const Eigen::Vector3d target(0.0, 0.0, 700.0);
  g.rig.right_from_left = look_at(Eigen::Vector3d(80.0, 1.0, -2.0), target, -0.004);
  g.projector.projector_from_left = look_at(Eigen::Vector3d(40.0, 18.0, 0.0), target, 0.052);
  g.projector.pitch_rad = 0.03;
  g.projector.half_count_i = 7;
  g.projector.half_count_j = 5;
  g.projector.sigma_rad = 5.0 / 2.3548 / 2200.0;
  g.projector.peak_dn = 180.0;
  g.projector.strip_variation = 0.15;
  return g;
}

/// A random rig (tests, benchmarks): image width in [min_width_px, max_width_px] (height 0.75
/// to 1.0 of it), f 0.9..2.0 x width, baseline 60..200 mm, distance 500..1500 mm, toe-in to a
/// point at 0.7..1.4 x the distance, right camera roll +-1.5 deg, distortion k1 +-0.15,
/// k2 +-0.1, p1, p2 +-1e-3, grid pitch 45..100 px at the distance, roll +-6 deg, strips
/// 4..8 px FWHM, the grid spanning about 70 % of the image. Noise and supersample as defaults.
inline grid_setup random_grid_setup(rng& r, std::int32_t min_width_px = 320,
                                    std::int32_t max_width_px = 2048) noexcept {
  grid_setup g;
  const std::int32_t w = r.uniform_int(min_width_px, max_width_px);
  const std::int32_t h = static_cast<std::int32_t>(w * r.uniform(0.75, 1.0));
  const double f = w * r.uniform(0.9, 2.0);
  for (int k = 0; k < 2; ++k) {
    stereo::camera_view& v = k == 0 ? g.rig.left : g.rig.right;
    v.width_px = w;
    v.height_px = h;
    v.camera.fx_px = f * r.uniform(0.99, 1.01);
    v.camera.fy_px = v.camera.fx_px * r.uniform(0.998, 1.002);
    v.camera.cx_px = (w - 1) * 0.5 + w * r.uniform(-0.03, 0.03);
    v.camera.cy_px = (h - 1) * 0.5 + h * r.uniform(-0.03, 0.03);
    v.camera.k1 = r.uniform(-0.15, 0.15);
    v.camera.k2 = r.uniform(-0.1, 0.1);
    v.camera.p1 = r.uniform(-1e-3, 1e-3);
    v.camera.p2 = r.uniform(-1e-3, 1e-3);
  }
  const double b = r.uniform(60.0, 200.0);
  const double d = r.uniform(500.0, 1500.0);
  g.working_distance_mm = d;
  const Eigen::Vector3d target(0.0, 0.0, d);
  const Eigen::Vector3d aim(r.uniform(-5.0, 5.0), r.uniform(-5.0, 5.0), d * r.uniform(0.7, 1.4));
  g.rig.right_from_left = look_at(Eigen::Vector3d(b, r.uniform(-2.0, 2.0), r.uniform(-2.0, 2.0)), aim,
                                  r.uniform(-0.026, 0.026));
  const Eigen::Vector3d pc(b * r.uniform(0.4, 0.6), r.uniform(-30.0, 30.0), r.uniform(-10.0, 10.0));
  g.projector.projector_from_left = look_at(pc, target, r.uniform(-0.105, 0.105));
  const double pitch_px = r.uniform(45.0, 100.0);
  g.projector.pitch_rad = pitch_px / f;
  g.projector.half_count_i = static_cast<std::int32_t>(0.35 * w / pitch_px);
  g.projector.half_count_j = static_cast<std::int32_t>(0.35 * h / pitch_px);
  g.projector.sigma_rad = r.uniform(4.0, 8.0) / 2.3548 / f;
  g.projector.peak_dn = r.uniform(140.0, 200.0);
  g.projector.strip_variation = r.uniform(0.0, 0.15);
  g.projector.variation_seed = r.next_u64();
  return g;
}

// ------------------------------------------------------------------------------------------
// Scene builders
// ------------------------------------------------------------------------------------------

namespace detail {

inline surface_primitive make_plane(const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                                    double albedo = 1.0) noexcept {
  surface_primitive p;
  p.kind = primitive_kind::plane;
  p.centre_mm = point;
  const Eigen::Vector3d z = normal.normalized();
  const Eigen::Vector3d ref = std::fabs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = ref.cross(z).normalized();
  p.axes.col(0) = x;
  p.axes.col(1) = z.cross(x);
  p.axes.col(2) = z;
  p.albedo = albedo;
  return p;
}

// A rectangle that starts at the line through `edge` along `along` and extends `extent_mm`
// in direction `away` (perpendicular to `along`).
inline surface_primitive make_half_patch(const Eigen::Vector3d& edge, const Eigen::Vector3d& along,
                                         const Eigen::Vector3d& away, double extent_mm, double albedo) noexcept {
  surface_primitive p;
  p.kind = primitive_kind::patch;
  const Eigen::Vector3d a = along.normalized();
  const Eigen::Vector3d w = (away - away.dot(a) * a).normalized();
  p.axes.col(0) = w;
  p.axes.col(1) = a;
  p.axes.col(2) = w.cross(a);
  p.centre_mm = edge + 0.5 * extent_mm * w;
  p.size_mm = Eigen::Vector3d(0.5 * extent_mm, 4.0 * extent_mm, 0.0);
  p.albedo = albedo;
  return p;
}

}  // namespace detail

/// A scene of the given surface at `distance_mm` on the left camera's axis. With r == nullptr
/// the nominal scene; with an rng, tilts, sizes, positions and albedo are drawn around it:
///  plane: tilted up to 25 deg (nominal 10 deg about x, -8 deg about y);
///  fold_convex / fold_concave: two faces 18..35 deg from facing the cameras, edge at the
///   distance, edge direction within 20 deg of vertical;
///  cylinder: radius 0.12..0.3 x distance, axis within 20 deg of vertical, back plane behind;
///  sphere: radius 0.1..0.25 x distance, back plane behind;
///  step: a box 0.15..0.3 x distance wide and 0.1..0.2 deep standing on a plane at distance + depth.
/// The texture contrast is 0.08 and ambient normal; change them in the result.
inline grid_scene make_grid_scene(grid_surface kind, double distance_mm, rng* r = nullptr) noexcept {
  grid_scene s;
  auto u = [&](double nominal, double lo, double hi) { return r ? r->uniform(lo, hi) : nominal; };
  const double d = distance_mm;
  const Eigen::Vector3d towards_camera(0.0, 0.0, -1.0);
  switch (kind) {
    case grid_surface::plane: {
      const Eigen::Matrix3d rot = axis_angle(Eigen::Vector3d::UnitX(), u(0.17, -0.44, 0.44)) *
                                  axis_angle(Eigen::Vector3d::UnitY(), u(-0.14, -0.44, 0.44));
      (void)s.add(detail::make_plane(Eigen::Vector3d(0.0, 0.0, d), rot * towards_camera, u(1.0, 0.7, 1.2)));
      break;
    }
    case grid_surface::fold_convex:
    case grid_surface::fold_concave: {
      const bool convex = kind == grid_surface::fold_convex;
      const double tilt = axis_angle(Eigen::Vector3d::UnitZ(), u(0.1, -0.35, 0.35)).col(1).x();
      const Eigen::Vector3d along(tilt, 1.0, 0.0);
      const Eigen::Vector3d edge(u(0.0, -0.05 * d, 0.05 * d), 0.0, d);
      const double a1 = u(0.45, 0.31, 0.61);
      const double a2 = u(0.5, 0.31, 0.61);
      const double back = convex ? 1.0 : -1.0;  // convex: faces recede from the edge
      const Eigen::Vector3d w1(std::cos(a1), 0.0, back * std::sin(a1));
      const Eigen::Vector3d w2(-std::cos(a2), 0.0, back * std::sin(a2));
      (void)s.add(detail::make_half_patch(edge, along, w1, 3.0 * d, u(1.0, 0.8, 1.1)));
      (void)s.add(detail::make_half_patch(edge, along, w2, 3.0 * d, u(0.9, 0.7, 1.1)));
      break;
    }
    case grid_surface::cylinder: {
      const double rad = d * u(0.2, 0.12, 0.3);
      surface_primitive c;
      c.kind = primitive_kind::cylinder;
      c.centre_mm = Eigen::Vector3d(u(0.0, -0.05 * d, 0.05 * d), 0.0, d + rad);
      const Eigen::Matrix3d rot = axis_angle(Eigen::Vector3d::UnitZ(), u(0.05, -0.35, 0.35));
      c.axes.col(0) = rot * Eigen::Vector3d::UnitX();
      c.axes.col(1) = rot * Eigen::Vector3d::UnitZ();
      c.axes.col(2) = rot * Eigen::Vector3d::UnitY();
      c.axes.col(1) = c.axes.col(2).cross(c.axes.col(0));
      c.size_mm = Eigen::Vector3d(rad, rad, 2.0 * d);
      c.albedo = u(1.0, 0.8, 1.2);
      (void)s.add(c);
      (void)s.add(detail::make_plane(Eigen::Vector3d(0.0, 0.0, d + 2.0 * rad + u(0.1, 0.05, 0.3) * d),
                                     towards_camera, u(0.8, 0.6, 1.0)));
      break;
    }
    case grid_surface::sphere: {
      const double rad = d * u(0.18, 0.1, 0.25);
      surface_primitive c;
      c.kind = primitive_kind::sphere;
      c.centre_mm = Eigen::Vector3d(u(0.0, -0.05 * d, 0.05 * d), u(0.0, -0.05 * d, 0.05 * d), d + rad);
      c.size_mm = Eigen::Vector3d(rad, rad, rad);
      c.albedo = u(1.0, 0.8, 1.2);
      (void)s.add(c);
      (void)s.add(detail::make_plane(Eigen::Vector3d(0.0, 0.0, d + 2.0 * rad + u(0.1, 0.05, 0.3) * d),
                                     towards_camera, u(0.8, 0.6, 1.0)));
      break;
    }
    case grid_surface::step: {
      const double depth = d * u(0.12, 0.1, 0.2);
      const double half_w = 0.5 * d * u(0.2, 0.15, 0.3);
      surface_primitive b;
      b.kind = primitive_kind::box;
      const Eigen::Matrix3d rot = axis_angle(Eigen::Vector3d::UnitY(), u(0.1, -0.3, 0.3));
      b.axes = rot;
      b.size_mm = Eigen::Vector3d(half_w, half_w * u(1.3, 0.8, 2.0), 0.5 * depth);
      b.centre_mm = Eigen::Vector3d(u(0.0, -0.04 * d, 0.04 * d), u(0.0, -0.04 * d, 0.04 * d), d + 0.5 * depth);
      b.albedo = u(1.0, 0.8, 1.2);
      (void)s.add(b);
      (void)s.add(detail::make_plane(Eigen::Vector3d(0.0, 0.0, d + depth), towards_camera, u(0.85, 0.6, 1.1)));
      break;
    }
  }
  return s;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_GRID_SCENE_HPP
