// ridgeline: the laser-sweep simulator's world (issue 15, item 6): a static RGB camera looking
// at a textured object in attenuating, backscattering water, lit by three distant coloured
// lights (seed section 3.2) and swept by a rotating laser plane (seed sections 3.1, 3.3).
// Rendering, the per-pixel precompute and the truth are in sim/sweep_render.hpp.
//
// Frames and units: the camera frame (X right, Y down, Z forward, mm) is the world. The object
// is a height field over a floor plane: in the object frame (x, y on the floor, z the height
// above it, towards the camera) the surface is z = h(x, y) inside the floor rectangle
// |x| <= floor_half_x_mm, |y| <= floor_half_y_mm; object_to_camera maps it to the camera
// (X_cam = R X_obj + t). Rays are cast exactly against h (a march with a safe step, then a
// bracketed root, sweep_render.hpp). Normals come from central differences of the analytic h
// (step 1e-5 mm: about 1e-9 of error, far below anything measured).
//
// Objects:
//  - shell: an elliptic dome (the seed's shell targets, section 4.4) with radial ribs and
//    concentric growth rings, on a gently flat floor;
//  - steps: a box with a wavy top and a standing cylinder on a wavy floor: steep walls (0.6 mm
//    wide smooth steps, so normals stay defined) give depth discontinuities in the image, cast
//    shadows and laser occlusion (the seed's harder "conch" and airplane targets).
//
// Texture: grey albedo 0.3..1.0, a smooth variation plus bands and spots with sharp edges.
// Multispectral photometric stereo separates the three lights by colour, so it needs the
// surface to have one chromaticity (grey: the same albedo in every channel); a coloured
// albedo is outside the model (seed section 3.2) and not offered here.
//
// No heap and no exceptions; Eigen fixed-size only.
#ifndef RIDGELINE_SIM_SWEEP_SCENE_HPP
#define RIDGELINE_SIM_SWEEP_SCENE_HPP

#include <cmath>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/photometric/lights.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline::sim {

/// The objects the simulator can place on the floor.
enum class sweep_object_kind : std::uint8_t {
  shell,  ///< smooth elliptic dome with radial ribs and growth rings
  steps,  ///< box with a wavy top + standing cylinder on a wavy floor (depth discontinuities)
};

constexpr const char* to_string(sweep_object_kind k) noexcept {
  return k == sweep_object_kind::shell ? "shell" : k == sweep_object_kind::steps ? "steps" : "?";
}

/// The object: a height field over a floor rectangle. Sizes in mm in the object frame.
struct sweep_object {
  sweep_object_kind kind = sweep_object_kind::shell;
  calib::pose object_to_camera{};  ///< X_cam = R X_obj + t_mm; R.col(2) points towards the camera
  double floor_half_x_mm = 150.0;  ///< the floor rectangle (rays beyond it see only water)
  double floor_half_y_mm = 110.0;
  double size_mm = 60.0;           ///< shell: the dome's x radius; steps: the scale of the layout
  double height_mm = 30.0;         ///< shell: dome height; steps: the box's height (cylinder 1.6x)
  std::uint64_t texture_seed = 7;  ///< phases and directions of the texture
  double texture_contrast = 1.0;   ///< 0: uniform albedo 0.65; 1: the full 0.3..1.0 texture
};

/// The camera: intrinsics (sim/camera_projection.hpp's model), size, bit depth and noise.
/// All DN values of a scene (lights, backscatter, laser, noise) are in the output's DN.
struct sweep_camera {
  calib::camera_intrinsics intrinsics{};
  std::int32_t width_px = 1024;
  std::int32_t height_px = 768;
  int bit_depth = 8;              ///< 8 (uint8_t samples) or 9..16 (uint16_t; 12 for "16-bit")
  double read_noise_dn = 0.8;     ///< Gaussian read noise, standard deviation
  double dn_per_electron = 0.03;  ///< shot noise: variance = signal_dn * dn_per_electron (0: none)
};

/// The rotating laser: the plane of frame n is sweep::plane_of_frame(motion, n). The emitter is
/// the point motion.axis_point_mm (the fan's apex, on the axis); a surface point is lit only
/// when the segment from it to the emitter is free. Its value on channel c at a point on the
/// plane is peak_dn * gain[c] * rho * max(0, n . l) * exp(-A_c (r_laser + r - 2 D)) with l the
/// unit vector to the emitter and r_laser the distance to it; across the plane it falls off as
/// a Gaussian of the distance to the plane with standard deviation sigma_mm (the sheet).
struct sweep_laser {
  sweep::rotating_laser motion{};
  std::int32_t frame_count = 48;
  double gain[rgb_channel_count] = {1.0, 0.35, 0.04};  ///< per channel: mostly red, some green
  double peak_dn = 110.0;  ///< white target facing the laser at the working distance, on the plane
  double sigma_mm = 0.35;  ///< Gaussian sheet thickness (standard deviation) across the plane
};

/// A whole scene. lights.working_distance_mm is D for both the lights and the laser; the
/// lights' attenuation_per_mm is the water's per channel and attenuates the laser too.
struct sweep_scene {
  sweep_camera camera{};
  sweep_object object{};
  photometric::light_set lights{};
  sweep_laser laser{};
  /// Stress case outside the light model: the backscatter varies smoothly over the image by up
  /// to +- this fraction of backscatter_dn (0: constant per channel, as the model assumes).
  double backscatter_variation = 0.0;
};

// ------------------------------------------------------------------------------------------
// The height fields and the texture
// ------------------------------------------------------------------------------------------

namespace detail {

// 0 below -w/2, 1 above w/2, C1 cubic in between: the steep but smooth wall of a step.
inline double sweep_edge(double t, double w) noexcept {
  const double s = t / w + 0.5;
  if (s <= 0.0) return 0.0;
  if (s >= 1.0) return 1.0;
  return s * s * (3.0 - 2.0 * s);
}

inline constexpr double sweep_wall_mm = 0.6;

}  // namespace detail

/// The largest height of the object (mm): rays and shadows are marched below it only.
inline double sweep_max_height_mm(const sweep_object& o) noexcept {
  if (o.kind == sweep_object_kind::shell) return o.height_mm * 1.25 + 1.0;
  return o.height_mm * 1.6 + 0.2 * o.height_mm + 6.0;
}

/// Where the object rises above its floor: circles (object frame, mm) outside which the height
/// is at most sweep_floor_ceiling_mm(); the ray casts skip the rest of the floor quickly.
struct sweep_support {
  double cx[2] = {0.0, 0.0}, cy[2] = {0.0, 0.0}, radius[2] = {0.0, 0.0};
  int count = 0;
};

inline sweep_support sweep_support_of(const sweep_object& o) noexcept {
  sweep_support s;
  if (o.kind == sweep_object_kind::shell) {
    s.radius[0] = o.size_mm + 1e-6;
    s.count = 1;
    return s;
  }
  const double L = o.size_mm, w = 0.6;
  s.cx[0] = -0.45 * L;
  s.cy[0] = -0.1 * L;
  s.radius[0] = std::sqrt((0.4 * L + w) * (0.4 * L + w) + (0.55 * L + w) * (0.55 * L + w)) + w;
  s.cx[1] = 0.5 * L;
  s.cy[1] = 0.15 * L;
  s.radius[1] = 0.3 * L + 2.0 * w;
  s.count = 2;
  return s;
}

/// The largest height outside the supports (the floor's own relief).
inline double sweep_floor_ceiling_mm(const sweep_object& o) noexcept {
  return o.kind == sweep_object_kind::shell ? 0.0 : 4.0;
}

/// h(x, y): the surface height above the floor (mm, >= 0), object frame, inside the floor
/// rectangle (0 outside it, where there is no surface).
inline double sweep_height_mm(const sweep_object& o, double x, double y) noexcept {
  if (o.kind == sweep_object_kind::shell) {
    const double rx = o.size_mm;
    const double ry = 0.8 * o.size_mm;
    const double a = x / rx;
    const double b = y / ry;
    const double s2 = a * a + b * b;
    if (s2 >= 1.0) return 0.0;
    const double s = std::sqrt(s2);
    const double dome = o.height_mm * (1.0 - s2) * (1.0 - s2);
    // Ribs: 14 radial ribs, weighted by s^2 (1 - s)^2 so the dome's apex and rim stay smooth.
    const double rib_mm = 0.05 * o.height_mm;
    const double ribs = rib_mm * 16.0 * s2 * (1.0 - s) * (1.0 - s) * std::cos(14.0 * std::atan2(b, a));
    // Growth rings every 8 mm, weighted by s (1 - s)^2.
    const double ring_mm = 0.02 * o.height_mm;
    const double rings = ring_mm * 6.75 * s * (1.0 - s) * (1.0 - s) * std::cos(6.283185307179586 * s * rx / 8.0);
    const double h = dome + ribs + rings;
    return h > 0.0 ? h : 0.0;
  }
  // steps: wavy floor, a box with a wavy top, a standing cylinder.
  const double L = o.size_mm;
  const double hb = o.height_mm;
  const double w = detail::sweep_wall_mm;
  const double floor_wave = 2.0 + 2.0 * std::sin(6.283185307179586 * x / (0.9 * L)) *
                                      std::cos(6.283185307179586 * y / (1.3 * L));
  const double bx = x + 0.45 * L, by = y + 0.1 * L;
  const double box = hb * detail::sweep_edge(0.4 * L - std::fabs(bx), w) *
                     detail::sweep_edge(0.55 * L - std::fabs(by), w) *
                     (1.0 + 0.1 * std::sin(6.283185307179586 * (x + 0.5 * y) / (0.25 * L)));
  const double cx = x - 0.5 * L, cy = y - 0.15 * L;
  const double rc = std::sqrt(cx * cx + cy * cy);
  const double rcap = 0.3 * L;
  const double cyl = detail::sweep_edge(rcap - rc, w) * (1.6 * hb + 0.15 * hb * (1.0 - (rc * rc) / (rcap * rcap)));
  return floor_wave + box + cyl;
}

/// The unit surface normal at (x, y) in the object frame (pointing up, towards the camera side):
/// (-dh/dx, -dh/dy, 1) normalised, by central differences of sweep_height_mm.
inline Eigen::Vector3d sweep_normal_object(const sweep_object& o, double x, double y) noexcept {
  const double e = 1e-5;
  const double gx = (sweep_height_mm(o, x + e, y) - sweep_height_mm(o, x - e, y)) / (2.0 * e);
  const double gy = (sweep_height_mm(o, x, y + e) - sweep_height_mm(o, x, y - e)) / (2.0 * e);
  return Eigen::Vector3d(-gx, -gy, 1.0).normalized();
}

/// The texture's random parameters (drawn once from texture_seed).
struct sweep_texture {
  double k1[3] = {0.0, 0.0, 0.0}, k2[3] = {0.0, 0.0, 0.0}, band[3] = {0.0, 0.0, 0.0};
  double phase1 = 0.0, phase2 = 0.0, band_period_mm = 9.0, spot_period_mm = 17.0;
  double spot_offset[2] = {0.0, 0.0};
};

inline sweep_texture make_sweep_texture(std::uint64_t seed) noexcept {
  rng g(seed ^ 0x5eed7e47u);
  sweep_texture t;
  const double two_pi = 6.283185307179586;
  auto dir = [&](double* k, double period_mm) {
    const double a = g.uniform(0.0, two_pi);
    const double e = g.uniform(-0.3, 0.3);
    k[0] = std::cos(a) * two_pi / period_mm;
    k[1] = std::sin(a) * two_pi / period_mm;
    k[2] = e * two_pi / period_mm;
  };
  dir(t.k1, g.uniform(35.0, 70.0));
  dir(t.k2, g.uniform(18.0, 30.0));
  dir(t.band, 6.283185307179586);  // |band| = 1: a unit direction
  t.phase1 = g.uniform(0.0, two_pi);
  t.phase2 = g.uniform(0.0, two_pi);
  t.band_period_mm = g.uniform(20.0, 32.0);
  t.spot_period_mm = g.uniform(24.0, 34.0);
  t.spot_offset[0] = g.uniform(0.0, t.spot_period_mm);
  t.spot_offset[1] = g.uniform(0.0, t.spot_period_mm);
  return t;
}

/// The grey albedo rho at an object-frame point (0.3..1.0): smooth waves, bands 30 % dark with
/// sharp edges, and bright round spots of 3 mm radius with sharp edges.
inline double sweep_albedo(const sweep_texture& t, double contrast, const Eigen::Vector3d& p) noexcept {
  const double base = 0.65;
  double v = 0.14 * std::sin(t.k1[0] * p.x() + t.k1[1] * p.y() + t.k1[2] * p.z() + t.phase1) +
             0.07 * std::cos(t.k2[0] * p.x() + t.k2[1] * p.y() + t.k2[2] * p.z() + t.phase2);
  const double bpos = (t.band[0] * p.x() + t.band[1] * p.y() + t.band[2] * p.z()) / t.band_period_mm;
  if (bpos - std::floor(bpos) < 0.3) v -= 0.22;
  const double sp = t.spot_period_mm;
  const double sx = p.x() + t.spot_offset[0] - sp * std::floor((p.x() + t.spot_offset[0]) / sp) - 0.5 * sp;
  const double sy = p.y() + t.spot_offset[1] - sp * std::floor((p.y() + t.spot_offset[1]) / sp) - 0.5 * sp;
  if (sx * sx + sy * sy < 9.0) v += 0.3;
  double rho = base + contrast * v;
  if (rho < 0.3) rho = 0.3;
  if (rho > 1.0) rho = 1.0;
  return rho;
}

// ------------------------------------------------------------------------------------------
// Validation
// ------------------------------------------------------------------------------------------

namespace detail {
inline bool sweep_unit(const double* v, double tol) noexcept {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return std::isfinite(n) && std::fabs(n - 1.0) < tol;
}
inline bool sweep_finite_nonneg(double v) noexcept { return std::isfinite(v) && v >= 0.0; }
}  // namespace detail

/// Checks a scene. invalid_argument when: the image size is outside 1..16384, the bit depth
/// outside 1..16, fx or fy not positive, a noise figure negative; a light direction not unit
/// (1e-3) or an intensity, backscatter or attenuation negative, D not positive, a crosstalk
/// entry not finite; the laser's axis or reference normal not unit or not perpendicular
/// (1e-6), sigma_mm not positive, peak or a gain negative, frame_count < 1; the object's R not a
/// rotation (1e-9), the floor or sizes not positive, a texture contrast outside 0..1, the camera
/// centre not above the object's highest point; backscatter_variation outside 0..0.9.
inline status validate(const sweep_scene& s) noexcept {
  const sweep_camera& c = s.camera;
  if (c.width_px < 1 || c.height_px < 1 || c.width_px > 16384 || c.height_px > 16384) return status::invalid_argument;
  if (c.bit_depth < 1 || c.bit_depth > 16) return status::invalid_argument;
  if (!(c.intrinsics.fx_px > 0.0) || !(c.intrinsics.fy_px > 0.0)) return status::invalid_argument;
  if (!detail::sweep_finite_nonneg(c.read_noise_dn) || !detail::sweep_finite_nonneg(c.dn_per_electron))
    return status::invalid_argument;
  for (const photometric::channel_light& l : s.lights.lights) {
    const double d[3] = {l.direction[0], l.direction[1], l.direction[2]};
    if (!detail::sweep_unit(d, 1e-3)) return status::invalid_argument;
    if (!detail::sweep_finite_nonneg(l.intensity_dn) || !detail::sweep_finite_nonneg(l.backscatter_dn) ||
        !detail::sweep_finite_nonneg(l.attenuation_per_mm))
      return status::invalid_argument;
  }
  if (!(s.lights.working_distance_mm > 0.0) || !std::isfinite(s.lights.working_distance_mm))
    return status::invalid_argument;
  for (const auto& row : s.lights.crosstalk)
    for (float v : row)
      if (!std::isfinite(v)) return status::invalid_argument;
  const sweep_laser& L = s.laser;
  if (!detail::sweep_unit(L.motion.axis_dir, 1e-6) || !detail::sweep_unit(L.motion.normal_at_zero, 1e-6))
    return status::invalid_argument;
  const double dot = L.motion.axis_dir[0] * L.motion.normal_at_zero[0] +
                     L.motion.axis_dir[1] * L.motion.normal_at_zero[1] +
                     L.motion.axis_dir[2] * L.motion.normal_at_zero[2];
  if (!(std::fabs(dot) < 1e-6)) return status::invalid_argument;
  if (!(L.sigma_mm > 0.0) || !std::isfinite(L.sigma_mm) || !detail::sweep_finite_nonneg(L.peak_dn))
    return status::invalid_argument;
  for (double gch : L.gain)
    if (!detail::sweep_finite_nonneg(gch)) return status::invalid_argument;
  if (L.frame_count < 1) return status::invalid_argument;
  if (!std::isfinite(L.motion.angle0_rad) || !std::isfinite(L.motion.step_rad)) return status::invalid_argument;
  const sweep_object& o = s.object;
  const Eigen::Matrix3d& R = o.object_to_camera.R;
  if (!R.allFinite() || !((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9) ||
      !(R.determinant() > 0.0) || !o.object_to_camera.t_mm.allFinite())
    return status::invalid_argument;
  if (!(o.floor_half_x_mm > 0.0) || !(o.floor_half_y_mm > 0.0) || !(o.size_mm > 0.0) || !(o.height_mm > 0.0))
    return status::invalid_argument;
  if (!(o.texture_contrast >= 0.0 && o.texture_contrast <= 1.0)) return status::invalid_argument;
  const Eigen::Vector3d centre_obj = -(R.transpose() * o.object_to_camera.t_mm);
  if (!(centre_obj.z() > sweep_max_height_mm(o) + 1.0)) return status::invalid_argument;
  if (!(s.backscatter_variation >= 0.0 && s.backscatter_variation <= 0.9)) return status::invalid_argument;
  return status::ok;
}

// ------------------------------------------------------------------------------------------
// Presets and the random scene
// ------------------------------------------------------------------------------------------

/// Light k's direction: `off_axis_rad` from the direction back to the camera (-Z), at azimuth
/// `azimuth_rad` in the image plane (0: towards +X, pi/2: towards +Y, down).
inline void sweep_light_direction(double off_axis_rad, double azimuth_rad, float* out) noexcept {
  out[0] = static_cast<float>(std::sin(off_axis_rad) * std::cos(azimuth_rad));
  out[1] = static_cast<float>(std::sin(off_axis_rad) * std::sin(azimuth_rad));
  out[2] = static_cast<float>(-std::cos(off_axis_rad));
  const double n = std::sqrt(double(out[0]) * out[0] + double(out[1]) * out[1] + double(out[2]) * out[2]);
  for (int i = 0; i < 3; ++i) out[i] = static_cast<float>(out[i] / n);
}

/// Sets the laser to rotate about an axis through `emitter_mm` along `axis_dir` (unit), with
/// frame 0's plane through the camera-frame point `first_mm` and the last frame's through
/// `last_mm` (both on the object), in frame_count equal steps. The reference normal is the one
/// of the plane through the axis and first_mm.
inline void sweep_laser_between(sweep_laser& L, const Eigen::Vector3d& emitter_mm, const Eigen::Vector3d& axis_dir,
                                const Eigen::Vector3d& first_mm, const Eigen::Vector3d& last_mm) noexcept {
  const Eigen::Vector3d k = axis_dir.normalized();
  auto normal_through = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d v = p - emitter_mm;
    return k.cross(v).normalized();
  };
  const Eigen::Vector3d n0 = normal_through(first_mm);
  const Eigen::Vector3d n1 = normal_through(last_mm);
  // The signed angle from n0 to n1 about k.
  const double ang = std::atan2(k.dot(n0.cross(n1)), n0.dot(n1));
  for (int i = 0; i < 3; ++i) {
    L.motion.axis_point_mm[i] = emitter_mm[i];
    L.motion.axis_dir[i] = k[i];
    L.motion.normal_at_zero[i] = n0[i];
  }
  L.motion.angle0_rad = 0.0;
  L.motion.step_rad = L.frame_count > 1 ? ang / static_cast<double>(L.frame_count - 1) : 0.0;
}

/// Scales every DN value of a scene built for 8-bit output (lights, backscatter, laser peak,
/// noise) to `bit_depth` bits: by (2^bits - 1) / 255 (variance per DN scales alike).
inline void sweep_set_bit_depth(sweep_scene& s, int bit_depth) noexcept {
  const double f = (std::ldexp(1.0, bit_depth) - 1.0) / 255.0;
  for (photometric::channel_light& l : s.lights.lights) {
    l.intensity_dn = static_cast<float>(l.intensity_dn * f);
    l.backscatter_dn = static_cast<float>(l.backscatter_dn * f);
  }
  s.laser.peak_dn *= f;
  s.camera.read_noise_dn *= f;
  s.camera.dn_per_electron *= f;
  s.camera.bit_depth = bit_depth;
}

/// The goal scene: 1024 x 768, f = 1500 px with a mild barrel distortion, the floor at
/// 425 mm under a shell 32 mm high (its top near 393 mm, the working distance D = 400 mm), the
/// floor tilted 8 degrees; lights 35 degrees off the axis at azimuths -90, 150 and 30 degrees
/// (r, g, b); clear sea water, per mm: red 4e-4, green 1e-4, blue 5e-5 (Beer-Lambert, the
/// orders of pure sea water's absorption at 650, 530 and 460 nm); backscatter 10, 12, 14 DN;
/// 48 frames sweeping the laser from x = -75 to +75 mm at 400 mm, the emitter 230 mm to the left
/// of the camera (a triangulation angle of about 30 degrees), axis along Y.
/// `kind` picks the object; DN values are for 8 bits, scaled to `bit_depth`.
inline sweep_scene default_sweep_scene(sweep_object_kind kind = sweep_object_kind::shell, int bit_depth = 8) noexcept {
  sweep_scene s;
  s.camera.width_px = 1024;
  s.camera.height_px = 768;
  s.camera.intrinsics.fx_px = 1500.0;
  s.camera.intrinsics.fy_px = 1500.0;
  s.camera.intrinsics.cx_px = 511.3;
  s.camera.intrinsics.cy_px = 384.6;
  s.camera.intrinsics.k1 = -0.06;
  s.camera.intrinsics.k2 = 0.02;
  s.camera.intrinsics.p1 = 2e-4;
  s.camera.intrinsics.p2 = -1e-4;
  s.object.kind = kind;
  const double tilt = 8.0 * 3.141592653589793 / 180.0;
  // Object z points towards the camera (-Z_cam), tilted about X_cam.
  Eigen::Matrix3d R;
  R << 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0;  // x -> X, y -> -Y, z -> -Z
  s.object.object_to_camera.R = axis_angle(Eigen::Vector3d::UnitX(), tilt) * R;
  s.object.object_to_camera.t_mm = Eigen::Vector3d(0.0, 0.0, 425.0);
  s.object.floor_half_x_mm = 160.0;
  s.object.floor_half_y_mm = 125.0;
  s.object.size_mm = kind == sweep_object_kind::shell ? 70.0 : 80.0;
  s.object.height_mm = kind == sweep_object_kind::shell ? 32.0 : 18.0;
  const double deg = 3.141592653589793 / 180.0;
  const double az[3] = {-90.0, 150.0, 30.0};
  const float atten[3] = {4e-4f, 1e-4f, 5e-5f};
  const float back[3] = {10.0f, 12.0f, 14.0f};
  const float inten[3] = {115.0f, 120.0f, 125.0f};
  for (int k = 0; k < 3; ++k) {
    photometric::channel_light& l = s.lights.lights[k];
    l.channel = static_cast<rgb_channel>(k);
    sweep_light_direction(35.0 * deg, az[k] * deg, l.direction);
    l.intensity_dn = inten[k];
    l.backscatter_dn = back[k];
    l.attenuation_per_mm = atten[k];
  }
  s.lights.working_distance_mm = 400.0;
  s.laser.frame_count = 48;
  sweep_laser_between(s.laser, Eigen::Vector3d(-230.0, 0.0, 0.0), Eigen::Vector3d::UnitY(),
                      Eigen::Vector3d(-75.0, 0.0, 400.0), Eigen::Vector3d(75.0, 0.0, 400.0));
  sweep_set_bit_depth(s, bit_depth);
  return s;
}

/// The unit tests' scene: the default one at 320 x 240 (f = 470 px), 16 frames.
inline sweep_scene compact_sweep_scene(sweep_object_kind kind = sweep_object_kind::shell, int bit_depth = 8) noexcept {
  sweep_scene s = default_sweep_scene(kind, 8);
  const double f = 320.0 / 1024.0;
  s.camera.width_px = 320;
  s.camera.height_px = 240;
  s.camera.intrinsics.fx_px *= f;
  s.camera.intrinsics.fy_px *= f;
  s.camera.intrinsics.cx_px = 159.6;
  s.camera.intrinsics.cy_px = 120.2;
  s.laser.frame_count = 16;
  sweep_laser_between(s.laser, Eigen::Vector3d(-230.0, 0.0, 0.0), Eigen::Vector3d::UnitY(),
                      Eigen::Vector3d(-75.0, 0.0, 400.0), Eigen::Vector3d(75.0, 0.0, 400.0));
  sweep_set_bit_depth(s, bit_depth);
  return s;
}

/// The spectral-unmixing variant: the scene's lights in green and blue only (the red light's
/// intensity 0) and a red laser (gain 1, 0, 0), so the laser's colour differs from the scene's.
inline void sweep_make_unmix(sweep_scene& s) noexcept {
  s.lights.lights[0].intensity_dn = 0.0f;
  s.laser.gain[0] = 1.0;
  s.laser.gain[1] = 0.0;
  s.laser.gain[2] = 0.0;
}

/// A scene drawn at random for tests of other parts: width x height, `frames` frames; the focal
/// length (0.9..1.7 x width), the floor's distance (250..600 mm) and tilt (up to 15 degrees about a
/// random axis), the object (kind, size scaled with distance, texture seed), the lights (25..45
/// degrees off axis, azimuths about 120 degrees apart with +-20 degrees of jitter, intensities
/// 90..130 DN), attenuation (red 3e-4..6e-4, green 0.7e-4..1.5e-4, blue 3e-5..8e-5 per mm),
/// backscatter (5..20 DN), distortion (k1 -0.15..0.05, k2 -0.05..0.1, p1, p2 +-5e-4), the laser
/// (emitter 25..35 degrees of triangulation angle to the left or the right, axis within 10 degrees
/// of Y, sweeping 70 % of the object's width). DN values are for 8 bits, scaled to bit_depth.
inline sweep_scene random_sweep_scene(std::uint64_t seed, std::int32_t width_px = 160, std::int32_t height_px = 120,
                                      std::int32_t frames = 12, int bit_depth = 8) noexcept {
  rng g(seed);
  sweep_scene s = default_sweep_scene(g.uniform01() < 0.5 ? sweep_object_kind::shell : sweep_object_kind::steps, 8);
  const double deg = 3.141592653589793 / 180.0;
  s.camera.width_px = width_px;
  s.camera.height_px = height_px;
  const double f = g.uniform(0.9, 1.7) * width_px;
  s.camera.intrinsics.fx_px = f;
  s.camera.intrinsics.fy_px = f * g.uniform(0.995, 1.005);
  s.camera.intrinsics.cx_px = 0.5 * (width_px - 1) + g.uniform(-0.03, 0.03) * width_px;
  s.camera.intrinsics.cy_px = 0.5 * (height_px - 1) + g.uniform(-0.03, 0.03) * height_px;
  s.camera.intrinsics.k1 = g.uniform(-0.15, 0.05);
  s.camera.intrinsics.k2 = g.uniform(-0.05, 0.1);
  s.camera.intrinsics.p1 = g.uniform(-5e-4, 5e-4);
  s.camera.intrinsics.p2 = g.uniform(-5e-4, 5e-4);
  const double dist = g.uniform(250.0, 600.0);
  const double half_w = 0.5 * width_px / f * dist;  // half the field's width at the floor, mm
  const double tilt_axis = g.uniform(0.0, 2.0 * 3.141592653589793);
  const double tilt = g.uniform(0.0, 15.0) * deg;
  Eigen::Matrix3d R0;
  R0 << 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0;
  s.object.object_to_camera.R =
      axis_angle(Eigen::Vector3d(std::cos(tilt_axis), std::sin(tilt_axis), 0.0), tilt) *
      axis_angle(Eigen::Vector3d::UnitZ(), g.uniform(-0.5, 0.5)) * R0;
  s.object.object_to_camera.t_mm = Eigen::Vector3d(g.uniform(-0.05, 0.05) * half_w, g.uniform(-0.05, 0.05) * half_w, dist);
  s.object.floor_half_x_mm = 1.6 * half_w;
  s.object.floor_half_y_mm = 1.6 * half_w;
  s.object.size_mm = g.uniform(0.45, 0.6) * half_w;
  s.object.height_mm = s.object.kind == sweep_object_kind::shell ? g.uniform(0.3, 0.5) * s.object.size_mm
                                                                  : g.uniform(0.15, 0.25) * s.object.size_mm;
  s.object.texture_seed = g.next_u64();
  s.lights.working_distance_mm = dist - 0.5 * s.object.height_mm;
  const double az0 = g.uniform(0.0, 2.0 * 3.141592653589793);
  for (int k = 0; k < 3; ++k) {
    photometric::channel_light& l = s.lights.lights[k];
    sweep_light_direction(g.uniform(25.0, 45.0) * deg, az0 + (120.0 * k + g.uniform(-20.0, 20.0)) * deg, l.direction);
    l.intensity_dn = static_cast<float>(g.uniform(90.0, 130.0));
    l.backscatter_dn = static_cast<float>(g.uniform(5.0, 20.0));
  }
  s.lights.lights[0].attenuation_per_mm = static_cast<float>(g.uniform(3e-4, 6e-4));
  s.lights.lights[1].attenuation_per_mm = static_cast<float>(g.uniform(0.7e-4, 1.5e-4));
  s.lights.lights[2].attenuation_per_mm = static_cast<float>(g.uniform(3e-5, 8e-5));
  const double tri = g.uniform(25.0, 35.0) * deg;
  const double side = g.uniform01() < 0.5 ? -1.0 : 1.0;
  const double zw = s.lights.working_distance_mm;
  const Eigen::Vector3d emitter(side * std::tan(tri) * zw, g.uniform(-0.1, 0.1) * zw, g.uniform(-0.05, 0.05) * zw);
  const double axis_tilt = g.uniform(-10.0, 10.0) * deg;
  const Eigen::Vector3d axis(std::sin(axis_tilt), std::cos(axis_tilt), 0.0);
  s.laser.frame_count = frames;
  const double sweep_half = 0.7 * s.object.size_mm;
  const Eigen::Vector3d c_obj = s.object.object_to_camera.t_mm;
  sweep_laser_between(s.laser, emitter, axis, Eigen::Vector3d(c_obj.x() - sweep_half, c_obj.y(), zw),
                      Eigen::Vector3d(c_obj.x() + sweep_half, c_obj.y(), zw));
  s.laser.sigma_mm = g.uniform(0.6, 1.2) * dist / f;  // 0.6..1.2 px at the floor
  sweep_set_bit_depth(s, bit_depth);
  return s;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SWEEP_SCENE_HPP
