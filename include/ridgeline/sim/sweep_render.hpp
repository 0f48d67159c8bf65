// ridgeline: the laser-sweep simulator's renderer and truth (issue 15, item 6), over the world of
// sim/sweep_scene.hpp.
//
// Two steps, so that a 48-frame sweep costs one ray cast per pixel:
//  1. precompute_sweep(): once per scene, into caller-owned storage (sweep_pixels_needed()
//     elements of each array): per pixel the surface point, its normal, range, albedo, which
//     lights reach it (a cast shadow is marched towards each distant light against the height
//     field), whether the laser's emitter sees it, the noise-free static image
//       I_c = B_c + sum_k C[c][k] E_k a_k(r) rho max(0, l_k . n) [light k reaches]
//     (photometric/lights.hpp's model exactly, seed section 3.2) and the laser's value per channel
//     on the plane (sweep_scene.hpp, sweep_laser).
//  2. render_sweep_frame(): per frame, the static image plus the laser's Gaussian sheet where a
//     pixel's point is within 5 sigma of the frame's plane, then shot and read noise (a sum of four
//     uniform 8-bit deviates per sample: an integer random stream, the same everywhere), rounding
//     and saturation at 2^bits - 1.
// Pixels are point-sampled at their centres (integer coordinates).
//
// Truth: sweep_truth_centres() gives per frame and image row the sub-pixel column whose surface
// point lies on the frame's plane, found along the row by a bracketed root of the signed plane
// distance on exact ray casts; per pixel, sweep_static holds depth Z, range, normal, albedo and
// the light mask.
//
// No heap, no exceptions: the caller owns every array.
#ifndef RIDGELINE_SIM_SWEEP_RENDER_HPP
#define RIDGELINE_SIM_SWEEP_RENDER_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/sweep_scene.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline::sim {

/// What the per-frame render reads of a pixel (48 bytes, kept together for the frame loop; the
/// noise figures of the scene are baked in by the precompute).
struct sweep_render_pixel {
  float point_mm[3] = {0.0f, 0.0f, 0.0f};  ///< camera frame; NaN where the ray meets no surface
  float static_dn[3] = {0.0f, 0.0f, 0.0f}; ///< the noise-free image without the laser (r, g, b)
  float laser_dn[3] = {0.0f, 0.0f, 0.0f};  ///< the laser's value on the plane (0: not lit)
  float noise_dn[3] = {0.0f, 0.0f, 0.0f};  ///< the noise's standard deviation on static_dn
};

/// Flags of sweep_truth_pixel::flags.
enum sweep_pixel_flag : std::uint8_t {
  sweep_hit = 1u,          ///< the ray meets the object or the floor
  sweep_light_r = 2u,      ///< light 0 (red channel's) reaches the point: facing it, not shadowed
  sweep_light_g = 4u,      ///< light 1
  sweep_light_b = 8u,      ///< light 2
  sweep_laser_seen = 16u,  ///< the laser's emitter sees the point and it faces the emitter
};

/// The per-pixel truth.
struct sweep_truth_pixel {
  float normal[3] = {0.0f, 0.0f, 0.0f};  ///< unit, camera frame, towards the camera; NaN: no hit
  float depth_mm = 0.0f;                 ///< camera-frame Z; NaN: no hit
  float range_mm = 0.0f;                 ///< distance from the camera centre; NaN: no hit
  float albedo = 0.0f;                   ///< grey rho; 0 where no hit
  std::uint8_t flags = 0;                ///< sweep_pixel_flag bits
  /// Bit k set when light k reaches the pixel (the lights mask).
  constexpr std::uint8_t light_mask() const noexcept { return static_cast<std::uint8_t>((flags >> 1) & 7u); }
};

/// Caller storage for the precompute: both arrays of at least sweep_pixels_needed() elements,
/// row-major (pixel (u, v) at v * width + u).
struct sweep_static {
  sweep_render_pixel* render = nullptr;
  sweep_truth_pixel* truth = nullptr;
  std::size_t count = 0;  ///< elements in each array
};

/// Elements needed in each of sweep_static's arrays.
constexpr std::size_t sweep_pixels_needed(const sweep_scene& s) noexcept {
  return static_cast<std::size_t>(s.camera.width_px > 0 ? s.camera.width_px : 0) *
         static_cast<std::size_t>(s.camera.height_px > 0 ? s.camera.height_px : 0);
}

/// Bytes needed by both arrays together.
constexpr std::size_t sweep_bytes_needed(const sweep_scene& s) noexcept {
  return sweep_pixels_needed(s) * (sizeof(sweep_render_pixel) + sizeof(sweep_truth_pixel));
}

/// The laser plane of frame n (sweep::plane_of_frame of the scene's laser).
inline sweep::frame_plane sweep_plane(const sweep_scene& s, std::int32_t frame) noexcept {
  return sweep::plane_of_frame(s.laser.motion, frame);
}

// ------------------------------------------------------------------------------------------
// Exact ray casting against the height field
// ------------------------------------------------------------------------------------------

namespace detail {

// The march: a step of f / (|D_z| + 3 |D_xy|) (safe where |grad h| <= 3, which holds on the
// shell everywhere), clamped to [0.1, 2] mm on the shell and [0.1, 0.4] mm on the steps, whose
// walls are steeper: the march then never steps over a corner more than 0.4 mm thick along the
// ray. Then Illinois regula falsi to 1e-9 mm.
inline constexpr double sweep_step_min_mm = 0.1;
inline double sweep_step_max_mm(const sweep_object& ob) noexcept {
  return ob.kind == sweep_object_kind::shell ? 2.0 : 0.4;
}

inline bool sweep_inside_floor(const sweep_object& o, double x, double y) noexcept {
  return std::fabs(x) <= o.floor_half_x_mm && std::fabs(y) <= o.floor_half_y_mm;
}

// f(s) = z - h(x, y) along the ray o + s d (object frame).
inline double sweep_gap(const sweep_object& ob, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double s) noexcept {
  const Eigen::Vector3d p = o + s * d;
  return p.z() - sweep_height_mm(ob, p.x(), p.y());
}

inline double sweep_step(const sweep_object& ob, double f, const Eigen::Vector3d& d) noexcept {
  const double den = std::fabs(d.z()) + 3.0 * std::sqrt(d.x() * d.x() + d.y() * d.y());
  double st = f / den;
  if (!(st > sweep_step_min_mm)) st = sweep_step_min_mm;
  const double top = sweep_step_max_mm(ob);
  if (st > top) st = top;
  return st;
}

// Illinois on a bracket f(a) > 0 >= f(b).
inline double sweep_root(const sweep_object& ob, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double a,
                         double fa, double b, double fb) noexcept {
  int side = 0;
  for (int it = 0; it < 100 && b - a > 1e-9; ++it) {
    double c = (a * fb - b * fa) / (fb - fa);
    if (!(c > a && c < b)) c = 0.5 * (a + b);
    const double fc = sweep_gap(ob, o, d, c);
    if (fc > 0.0) {
      a = c;
      fa = fc;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = c;
      fb = fc;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  return 0.5 * (a + b);
}

}  // namespace detail

/// A ray's first hit on the object or the floor (object frame).
struct sweep_ray_hit {
  bool hit = false;
  Eigen::Vector3d point_obj = Eigen::Vector3d::Zero();
};

namespace detail {

// The hull [s0, s1] of the ray parameters where the ray's floor projection is inside one of the
// object's support circles; false when it never is.
inline bool sweep_support_span(const sweep_object& ob, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double& s0,
                               double& s1) noexcept {
  const sweep_support sp = sweep_support_of(ob);
  bool any = false;
  s0 = 1e300;
  s1 = -1e300;
  for (int i = 0; i < sp.count; ++i) {
    const double ox = o.x() - sp.cx[i], oy = o.y() - sp.cy[i];
    const double a = d.x() * d.x() + d.y() * d.y();
    const double b = ox * d.x() + oy * d.y();
    const double c = ox * ox + oy * oy - sp.radius[i] * sp.radius[i];
    double lo = 0.0, hi = 0.0;
    if (a < 1e-24) {
      if (!(c < 0.0)) continue;
      lo = -1e300;
      hi = 1e300;
    } else {
      const double disc = b * b - a * c;
      if (!(disc > 0.0)) continue;
      const double q = std::sqrt(disc);
      lo = (-b - q) / a;
      hi = (-b + q) / a;
    }
    any = true;
    if (lo < s0) s0 = lo;
    if (hi > s1) s1 = hi;
  }
  return any;
}

}  // namespace detail

/// Casts the ray origin + s dir (object frame, dir unit length, s > 0) against the height field
/// below the object's highest point. No hit when the ray goes up or leaves the floor rectangle.
/// Outside the object's support circles only the floor's relief is marched.
inline sweep_ray_hit sweep_cast_object(const sweep_object& ob, const Eigen::Vector3d& o, const Eigen::Vector3d& d) noexcept {
  sweep_ray_hit out;
  if (!(d.z() < -1e-12)) return out;
  const double hmax = sweep_max_height_mm(ob);
  const double base = sweep_floor_ceiling_mm(ob);
  double sp0 = 0.0, sp1 = 0.0;
  const bool has_span = detail::sweep_support_span(ob, o, d, sp0, sp1);
  const double s_base = (base - o.z()) / d.z();  // where the ray comes down to the floor's relief
  double s = o.z() > hmax ? (hmax - o.z()) / d.z() : 0.0;
  const double s_end = (-1e-6 - o.z()) / d.z();  // just below the floor (h >= 0 everywhere)
  // Above the relief and outside the supports nothing can be hit: jump.
  auto skip = [&](double t) {
    if (has_span && t >= sp0 && t <= sp1) return t;
    if (t >= s_base) return t;
    return (has_span && sp0 > t && sp0 < s_base) ? sp0 : s_base;
  };
  s = skip(s);
  if (s > s_end) s = s_end;
  double f = detail::sweep_gap(ob, o, d, s);
  auto finish = [&](double r) {
    const Eigen::Vector3d p = o + r * d;
    if (!detail::sweep_inside_floor(ob, p.x(), p.y())) return out;
    out.hit = true;
    out.point_obj = p;
    return out;
  };
  if (f == 0.0) return finish(s);
  if (!(f > 0.0)) return out;
  while (s < s_end) {
    double sn = skip(s + detail::sweep_step(ob, f, d));
    if (sn > s_end) sn = s_end;
    const double fn = detail::sweep_gap(ob, o, d, sn);
    if (fn == 0.0) return finish(sn);
    if (!(fn > 0.0)) return finish(detail::sweep_root(ob, o, d, s, f, sn, fn));
    s = sn;
    f = fn;
  }
  return out;
}

/// True when the segment from p (object frame, on the surface) towards the unit direction d,
/// up to length max_len_mm, stays above the height field (the start is lifted by 1e-4 mm along
/// the normal to leave the surface). Outside the supports and above the floor's relief the
/// segment is free.
inline bool sweep_path_free(const sweep_object& ob, const Eigen::Vector3d& p, const Eigen::Vector3d& normal_obj,
                            const Eigen::Vector3d& d, double max_len_mm) noexcept {
  const double hmax = sweep_max_height_mm(ob);
  const double base = sweep_floor_ceiling_mm(ob);
  const Eigen::Vector3d o = p + 1e-4 * normal_obj;
  double sp0 = 0.0, sp1 = 0.0;
  const bool has_span = detail::sweep_support_span(ob, o, d, sp0, sp1);
  double s = 0.0;
  double f = detail::sweep_gap(ob, o, d, 0.0);
  for (int it = 0; it < 100000; ++it) {
    const Eigen::Vector3d q = o + s * d;
    if (q.z() > hmax || s >= max_len_mm) return true;
    if (d.z() >= 0.0 && q.z() > base) {
      if (!has_span || s > sp1) return true;  // rising above the relief past every support
      if (s < sp0) {                          // jump to the first support
        s = sp0;
        f = detail::sweep_gap(ob, o, d, s);
        if (f < 0.0) return false;
        continue;
      }
    }
    if (!detail::sweep_inside_floor(ob, q.x(), q.y()) && d.z() >= 0.0) return true;
    s += detail::sweep_step(ob, f > 0.0 ? f : 0.0, d);
    if (s > max_len_mm) s = max_len_mm;
    f = detail::sweep_gap(ob, o, d, s);
    if (f < 0.0) return false;
  }
  return true;
}

/// The camera centre in the object frame.
inline Eigen::Vector3d sweep_camera_in_object(const sweep_object& ob) noexcept {
  return -(ob.object_to_camera.R.transpose() * ob.object_to_camera.t_mm);
}

/// Casts the camera ray through the camera-frame direction ray_cam (any length); the hit in the
/// camera frame in `point_cam`. False when it meets nothing.
inline bool sweep_cast_camera_ray(const sweep_scene& s, const Eigen::Vector3d& ray_cam, Eigen::Vector3d& point_cam) noexcept {
  const sweep_object& ob = s.object;
  const Eigen::Vector3d d = ob.object_to_camera.R.transpose() * ray_cam.normalized();
  const sweep_ray_hit h = sweep_cast_object(ob, sweep_camera_in_object(ob), d);
  if (!h.hit) return false;
  point_cam = apply(ob.object_to_camera, h.point_obj);
  return true;
}

/// The surface point seen at sub-pixel (u, v) (camera frame). False when the distortion cannot
/// be inverted there or the ray meets nothing.
inline bool sweep_point_at(const sweep_scene& s, double u_px, double v_px, Eigen::Vector3d& point_cam) noexcept {
  Eigen::Vector3d ray;
  if (!pixel_ray(s.camera.intrinsics, u_px, v_px, ray)) return false;
  return sweep_cast_camera_ray(s, ray, point_cam);
}

/// The backscatter of channel c at pixel (u, v): backscatter_dn, times a smooth variation of
/// +- backscatter_variation over the image (the stress case outside the model).
inline double sweep_backscatter_dn(const sweep_scene& s, int c, double u_px, double v_px) noexcept {
  const double b = s.lights.lights[c].backscatter_dn;
  if (s.backscatter_variation == 0.0) return b;
  const double x = u_px / s.camera.width_px - 0.5;
  const double y = v_px / s.camera.height_px - 0.5;
  return b * (1.0 + s.backscatter_variation * (0.6 * x + 0.4 * std::cos(3.141592653589793 * (y + 0.3 * c))));
}

// ------------------------------------------------------------------------------------------
// The precompute
// ------------------------------------------------------------------------------------------

/// Renders the static scene into `st`. invalid_argument when validate(s) fails or st's arrays
/// are null or shorter than sweep_pixels_needed(s) (nothing written then); numeric_failure when
/// the distortion cannot be inverted at some pixel (the lens folds inside the image; the
/// pixels before it are written). Costs one ray cast and four shadow marches per pixel.
inline status precompute_sweep(const sweep_scene& s, const sweep_static& st) noexcept {
  const status v = validate(s);
  if (v != status::ok) return v;
  if (st.render == nullptr || st.truth == nullptr || st.count < sweep_pixels_needed(s)) return status::invalid_argument;
  const sweep_object& ob = s.object;
  const Eigen::Matrix3d& R = ob.object_to_camera.R;
  const Eigen::Vector3d cam_obj = sweep_camera_in_object(ob);
  const sweep_texture tex = make_sweep_texture(ob.texture_seed);
  const double D = s.lights.working_distance_mm;
  Eigen::Vector3d light_cam[3], light_obj[3];
  for (int k = 0; k < 3; ++k) {
    const float* dir = s.lights.lights[k].direction;
    light_cam[k] = Eigen::Vector3d(dir[0], dir[1], dir[2]).normalized();
    light_obj[k] = R.transpose() * light_cam[k];
  }
  const Eigen::Vector3d emitter_cam(s.laser.motion.axis_point_mm[0], s.laser.motion.axis_point_mm[1],
                                    s.laser.motion.axis_point_mm[2]);
  const Eigen::Vector3d emitter_obj = apply_inverse(ob.object_to_camera, emitter_cam);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const calib::camera_intrinsics& K = s.camera.intrinsics;
  const std::int32_t W = s.camera.width_px, H = s.camera.height_px;
  for (std::int32_t v = 0; v < H; ++v) {
    double x = 0.0, y = 0.0;
    bool seeded = false;
    for (std::int32_t u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(W) + static_cast<std::size_t>(u);
      sweep_render_pixel& rp = st.render[i];
      sweep_truth_pixel& tp = st.truth[i];
      const double xd = (u - K.cx_px) / K.fx_px, yd = (v - K.cy_px) / K.fy_px;
      if (!seeded) { x = xd; y = yd; }
      if (!undistort_normalised_from(K, xd, yd, x, y, 1e-13)) return status::numeric_failure;
      seeded = true;
      for (int c = 0; c < 3; ++c) {
        rp.static_dn[c] = static_cast<float>(sweep_backscatter_dn(s, c, u, v));
        rp.laser_dn[c] = 0.0f;
      }
      auto set_noise = [&] {
        for (int c = 0; c < 3; ++c) {
          const double sig = rp.static_dn[c] > 0.0f ? rp.static_dn[c] : 0.0;
          rp.noise_dn[c] = static_cast<float>(std::sqrt(s.camera.read_noise_dn * s.camera.read_noise_dn +
                                                        s.camera.dn_per_electron * sig));
        }
      };
      const Eigen::Vector3d d = R.transpose() * Eigen::Vector3d(x, y, 1.0).normalized();
      const sweep_ray_hit h = sweep_cast_object(ob, cam_obj, d);
      if (!h.hit) {
        for (int j = 0; j < 3; ++j) { rp.point_mm[j] = nan; tp.normal[j] = nan; }
        tp.depth_mm = nan;
        tp.range_mm = nan;
        tp.albedo = 0.0f;
        tp.flags = 0;
        set_noise();
        continue;
      }
      const Eigen::Vector3d p_obj = h.point_obj;
      const Eigen::Vector3d n_obj = sweep_normal_object(ob, p_obj.x(), p_obj.y());
      const Eigen::Vector3d p_cam = apply(ob.object_to_camera, p_obj);
      const Eigen::Vector3d n_cam = R * n_obj;
      const double r = p_cam.norm();
      const double rho = sweep_albedo(tex, ob.texture_contrast, p_obj);
      std::uint8_t flags = sweep_hit;
      double term[3] = {0.0, 0.0, 0.0};
      for (int k = 0; k < 3; ++k) {
        const double cosk = n_cam.dot(light_cam[k]);
        if (!(cosk > 0.0)) continue;
        if (!sweep_path_free(ob, p_obj, n_obj, light_obj[k], 1e30)) continue;
        flags = static_cast<std::uint8_t>(flags | (2u << k));
        const photometric::channel_light& l = s.lights.lights[k];
        term[k] = l.intensity_dn * std::exp(-static_cast<double>(l.attenuation_per_mm) * (r - D)) * rho * cosk;
      }
      for (int c = 0; c < 3; ++c) {
        double sum = 0.0;
        for (int k = 0; k < 3; ++k) sum += static_cast<double>(s.lights.crosstalk[c][k]) * term[k];
        rp.static_dn[c] = static_cast<float>(rp.static_dn[c] + sum);
      }
      const Eigen::Vector3d to_emitter = emitter_obj - p_obj;
      const double r_laser = to_emitter.norm();
      const Eigen::Vector3d l_obj = to_emitter / r_laser;
      const double cos_laser = n_obj.dot(l_obj);
      if (cos_laser > 0.0 && sweep_path_free(ob, p_obj, n_obj, l_obj, r_laser)) {
        flags = static_cast<std::uint8_t>(flags | sweep_laser_seen);
        for (int c = 0; c < 3; ++c) {
          const double a = std::exp(-static_cast<double>(s.lights.lights[c].attenuation_per_mm) * (r_laser + r - 2.0 * D));
          rp.laser_dn[c] = static_cast<float>(s.laser.peak_dn * s.laser.gain[c] * rho * cos_laser * a);
        }
      }
      for (int j = 0; j < 3; ++j) {
        rp.point_mm[j] = static_cast<float>(p_cam[j]);
        tp.normal[j] = static_cast<float>(n_cam[j]);
      }
      tp.depth_mm = static_cast<float>(p_cam.z());
      set_noise();
      tp.range_mm = static_cast<float>(r);
      tp.albedo = static_cast<float>(rho);
      tp.flags = flags;
    }
  }
  return status::ok;
}

// ------------------------------------------------------------------------------------------
// One frame
// ------------------------------------------------------------------------------------------

/// How render_sweep_frame draws a frame.
struct sweep_frame_options {
  bool laser_on = true;   ///< false: the laser-off frame of an alternating-exposure sensor
  bool noise = true;      ///< false: the noise-free image, rounded and saturated
  std::uint64_t seed = 1; ///< the noise's seed; the frame number and laser_on are mixed in
};

/// The laser's sheet at signed distance dist_mm from the plane: exp(-dist^2 / (2 sigma^2)),
/// 0 beyond 5 sigma (below 4e-6 of the peak).
inline float sweep_sheet(float dist_mm, float sigma_mm) noexcept {
  const float t = dist_mm / sigma_mm;
  if (!(t * t < 25.0f)) return 0.0f;
  return std::exp(-0.5f * t * t);
}

/// Renders frame `frame` (its plane sweep_plane(s, frame)) from the precompute into `out`.
/// invalid_argument when st is short or null, `out`'s size differs from the camera's, its
/// stride is below 3 * width, its data is null or its bit depth differs from the scene's (or
/// the sample type cannot hold it). Noise: per sample, sigma^2 = read^2 + dn_per_electron *
/// max(0, signal), an approximately Gaussian deviate (the sum of four uniform 8-bit deviates,
/// scaled to unit variance; bounded at 3.46 sigma).
template <typename Pixel>
status render_sweep_frame(const sweep_scene& s, const sweep_static& st, std::int32_t frame,
                          const sweep_frame_options& opt, const mutable_rgb_view<Pixel>& out) noexcept {
  const std::int32_t W = s.camera.width_px, H = s.camera.height_px;
  if (st.render == nullptr || st.count < sweep_pixels_needed(s)) return status::invalid_argument;
  if (out.data == nullptr || out.width_px != W || out.height_px != H || out.stride_samples < 3 * W)
    return status::invalid_argument;
  if (out.bit_depth != s.camera.bit_depth || s.camera.bit_depth > max_bit_depth<Pixel>() || s.camera.bit_depth < 1)
    return status::invalid_argument;
  const float maxval = static_cast<float>((1u << s.camera.bit_depth) - 1u);
  const sweep::frame_plane pl = sweep_plane(s, frame);
  const float n0 = static_cast<float>(pl.n[0]), n1 = static_cast<float>(pl.n[1]), n2 = static_cast<float>(pl.n[2]);
  const float d = static_cast<float>(pl.d_mm);
  const float sigma = static_cast<float>(s.laser.sigma_mm);
  const float read2 = static_cast<float>(s.camera.read_noise_dn * s.camera.read_noise_dn);
  const float shot = static_cast<float>(s.camera.dn_per_electron);
  std::uint64_t sm = opt.seed ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(frame)) * 0x9e3779b97f4a7c15ull) ^
                     (opt.laser_on ? 0x1234567ull : 0x7654321ull);
  rng g(splitmix64_next(sm));
  // Sum of four uniform 8-bit deviates (32 random bits a sample) minus its mean, scaled to unit
  // variance: var of one uniform on 0..255 is (256^2 - 1) / 12.
  const float unit = static_cast<float>(1.0 / std::sqrt(4.0 * (256.0 * 256.0 - 1.0) / 12.0));
  std::uint64_t pool = 0;
  bool half_left = false;
  auto next32 = [&]() noexcept {
    if (half_left) {
      half_left = false;
      return static_cast<std::uint32_t>(pool >> 32);
    }
    pool = g.next_u64();
    half_left = true;
    return static_cast<std::uint32_t>(pool);
  };
  for (std::int32_t v = 0; v < H; ++v) {
    Pixel* row = out.row_ptr(v);
    const sweep_render_pixel* src = st.render + static_cast<std::size_t>(v) * static_cast<std::size_t>(W);
    for (std::int32_t u = 0; u < W; ++u) {
      const sweep_render_pixel& p = src[u];
      float val[3] = {p.static_dn[0], p.static_dn[1], p.static_dn[2]};
      float sd[3] = {p.noise_dn[0], p.noise_dn[1], p.noise_dn[2]};
      if (opt.laser_on && (p.laser_dn[0] > 0.0f || p.laser_dn[1] > 0.0f || p.laser_dn[2] > 0.0f)) {
        const float dist = n0 * p.point_mm[0] + n1 * p.point_mm[1] + n2 * p.point_mm[2] - d;
        const float gsh = sweep_sheet(dist, sigma);
        if (gsh > 0.0f)
          for (int c = 0; c < 3; ++c) {
            val[c] += gsh * p.laser_dn[c];
            sd[c] = std::sqrt(read2 + shot * (val[c] > 0.0f ? val[c] : 0.0f));
          }
      }
      if (opt.noise) {
        for (int c = 0; c < 3; ++c) {
          const std::uint32_t r = next32();
          const std::int32_t sum = static_cast<std::int32_t>((r & 0xffu) + ((r >> 8) & 0xffu) + ((r >> 16) & 0xffu) + (r >> 24));
          val[c] += sd[c] * (static_cast<float>(sum - 2 * 255) * unit);
        }
      }
      for (int c = 0; c < 3; ++c) {
        // floor(x + 0.5) saturated to 0..maxval, as a truncation of the clamped value.
        float y = val[c] + 0.5f;
        y = y > 0.0f ? y : 0.0f;
        y = y < maxval ? y : maxval;
        row[3 * u + c] = static_cast<Pixel>(y);
      }
    }
  }
  return status::ok;
}

// ------------------------------------------------------------------------------------------
// Truth
// ------------------------------------------------------------------------------------------

/// Flags of sweep_row_truth.
enum sweep_row_flag : std::uint8_t {
  sweep_row_found = 1u,     ///< x_px holds the laser centre on this row
  sweep_row_multiple = 2u,  ///< the row meets the plane more than once where the laser shows;
                            ///< x_px is the crossing with the strongest laser (sum over channels)
  sweep_row_near_edge = 4u, ///< within 3 sheet sigmas (at least 2 px) of x_px the stripe is cut:
                            ///< a pixel the emitter does not see, or a jump of the plane distance
                            ///< (a depth discontinuity); the imaged stripe is then one-sided
};

/// The truth of one frame's row.
struct sweep_row_truth {
  double x_px = std::numeric_limits<double>::quiet_NaN();  ///< NaN: the laser is absent
  std::uint8_t flags = 0;
  std::int32_t crossings = 0;  ///< how many crossings where the laser shows
};

/// The laser centre of frame `frame` on every image row into `rows` (height_px elements):
/// where the row's surface crosses the plane between two neighbouring pixels that the laser
/// reaches (sweep_laser_seen), the crossing is refined on exact ray casts to |n . X - d| <
/// 1e-6 mm; a sign change across a depth discontinuity (the ray-cast distance does not go to
/// zero) is not a crossing, nor one whose point the emitter does not see. invalid_argument for
/// short or null storage or rows, or a scene that fails validate().
inline status sweep_truth_centres(const sweep_scene& s, const sweep_static& st, std::int32_t frame,
                                  sweep_row_truth* rows, std::int32_t row_count) noexcept {
  if (validate(s) != status::ok) return status::invalid_argument;
  const std::int32_t W = s.camera.width_px, H = s.camera.height_px;
  if (st.render == nullptr || st.truth == nullptr || st.count < sweep_pixels_needed(s) || rows == nullptr ||
      row_count < H)
    return status::invalid_argument;
  const sweep::frame_plane pl = sweep_plane(s, frame);
  const Eigen::Vector3d n(pl.n[0], pl.n[1], pl.n[2]);
  const Eigen::Vector3d emitter_cam(s.laser.motion.axis_point_mm[0], s.laser.motion.axis_point_mm[1],
                                    s.laser.motion.axis_point_mm[2]);
  const sweep_object& ob = s.object;
  auto dist_at = [&](double u, double v, Eigen::Vector3d& p, bool& ok) {
    ok = sweep_point_at(s, u, v, p);
    return ok ? n.dot(p) - pl.d_mm : 0.0;
  };
  for (std::int32_t v = 0; v < H; ++v) {
    sweep_row_truth rt;
    double best_strength = -1.0;
    bool edge = false;
    const std::size_t base = static_cast<std::size_t>(v) * static_cast<std::size_t>(W);
    for (std::int32_t u = 0; u + 1 < W; ++u) {
      const sweep_truth_pixel& t0 = st.truth[base + u];
      const sweep_truth_pixel& t1 = st.truth[base + u + 1];
      if (!(t0.flags & sweep_laser_seen) || !(t1.flags & sweep_laser_seen)) continue;
      const sweep_render_pixel& r0 = st.render[base + u];
      const sweep_render_pixel& r1 = st.render[base + u + 1];
      Eigen::Vector3d p;
      bool ok0 = false, ok1 = false;
      // Exact distances at the two pixel centres (the stored points are floats).
      const double g0c = n.dot(Eigen::Vector3d(r0.point_mm[0], r0.point_mm[1], r0.point_mm[2])) - pl.d_mm;
      const double g1c = n.dot(Eigen::Vector3d(r1.point_mm[0], r1.point_mm[1], r1.point_mm[2])) - pl.d_mm;
      if ((g0c > 0.0) == (g1c > 0.0) && std::fabs(g0c) > 1e-3 && std::fabs(g1c) > 1e-3) continue;
      double a = u, b = u + 1.0;
      double ga = dist_at(a, v, p, ok0);
      double gb = dist_at(b, v, p, ok1);
      if (!ok0 || !ok1 || (ga > 0.0) == (gb > 0.0)) continue;
      int side = 0;
      double x = a, gx = ga;
      bool ok = true;
      for (int it = 0; it < 80; ++it) {
        x = (a * gb - b * ga) / (gb - ga);
        if (!(x > a && x < b)) x = 0.5 * (a + b);
        gx = dist_at(x, v, p, ok);
        if (!ok) break;
        if (std::fabs(gx) < 1e-7 || b - a < 1e-10) break;
        if ((gx > 0.0) == (ga > 0.0)) {
          a = x; ga = gx;
          if (side == -1) gb *= 0.5;
          side = -1;
        } else {
          b = x; gb = gx;
          if (side == 1) ga *= 0.5;
          side = 1;
        }
      }
      if (!ok || !(std::fabs(gx) < 1e-6)) continue;  // a depth discontinuity, not a crossing
      // The emitter must see the crossing itself.
      const Eigen::Vector3d p_obj = apply_inverse(ob.object_to_camera, p);
      const Eigen::Vector3d n_obj = sweep_normal_object(ob, p_obj.x(), p_obj.y());
      const Eigen::Vector3d e_obj = apply_inverse(ob.object_to_camera, emitter_cam);
      const Eigen::Vector3d to_e = e_obj - p_obj;
      if (!(n_obj.dot(to_e) > 0.0) || !sweep_path_free(ob, p_obj, n_obj, to_e.normalized(), to_e.norm())) continue;
      ++rt.crossings;
      const double strength = static_cast<double>(r0.laser_dn[0] + r0.laser_dn[1] + r0.laser_dn[2] + r1.laser_dn[0] +
                                                  r1.laser_dn[1] + r1.laser_dn[2]);
      if (strength > best_strength) {
        best_strength = strength;
        rt.x_px = x;
        // Is the stripe around it whole? Its half width in px from the distance's slope.
        const double slope = std::fabs(g1c - g0c);
        const double half = slope > 1e-9 ? 3.0 * s.laser.sigma_mm / slope : 1e9;
        const std::int32_t reach = static_cast<std::int32_t>(std::ceil(half < 2.0 ? 2.0 : (half > 64.0 ? 64.0 : half)));
        edge = false;
        double prev = 0.0;
        for (std::int32_t k = u - reach; k <= u + 1 + reach && !edge; ++k) {
          if (k < 0 || k >= W) { edge = true; break; }
          const sweep_render_pixel& rk = st.render[base + k];
          if (!(st.truth[base + k].flags & sweep_laser_seen)) { edge = true; break; }
          const double gk = n.dot(Eigen::Vector3d(rk.point_mm[0], rk.point_mm[1], rk.point_mm[2])) - pl.d_mm;
          if (k > u - reach && std::fabs(gk - prev) > 3.0 * slope + 1e-3) edge = true;
          prev = gk;
        }
      }
    }
    if (rt.crossings > 0) rt.flags = sweep_row_found;
    if (rt.crossings > 1) rt.flags = static_cast<std::uint8_t>(rt.flags | sweep_row_multiple);
    if (rt.crossings > 0 && edge) rt.flags = static_cast<std::uint8_t>(rt.flags | sweep_row_near_edge);
    rows[v] = rt;
  }
  return status::ok;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SWEEP_RENDER_HPP
