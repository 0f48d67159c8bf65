// ridgeline: renders the laser-grid simulator's camera frames (issue 14, item 5) into
// caller-owned 8-bit or 16-bit images. The world, the projector and the truth are in
// sim/grid_scene.hpp.
//
// Per pixel: the pixel's viewing ray (sim/camera_projection.hpp's model, inverted by Newton's
// method seeded from the neighbouring pixel) is cast into the scene; the hit point's albedo (with
// the weak texture) times the ambient light is the cheap path. Where the hit lies within a few
// strip sigmas (plus the pixel's footprint) of a light plane, the pixel is supersampled
// (supersample x supersample samples over the pixel) and each sample adds the laser: peak_dn x
// the strip profile (grid_scene.hpp laser_profile) x albedo x the cosine of incidence, zero in
// the projector's shadow. Where the pixel's corners see one face in one shadow state, the
// samples are interpolated between the corners and the blur is applied per strip analytically;
// elsewhere every sample is cast, over the pixel convolved with the blur. Then read and shot
// noise (seeded sim/rng.hpp), rounding and clipping: crossings, where two strips add, saturate
// in 8 bits with the presets.
//
// Limits: the ambient term is sampled once per pixel (at its centre) and not blurred; pixels
// whose centre is far from every strip are not supersampled even if a sub-pixel part of them
// sees a strip across an occlusion edge. Both only touch pixels on an occlusion edge.
#ifndef RIDGELINE_SIM_GRID_RENDER_HPP
#define RIDGELINE_SIM_GRID_RENDER_HPP

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/grid_scene.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline::sim {

/// Which camera of the pair a frame is rendered for.
enum class grid_camera : std::uint8_t { left, right };

namespace detail {

// Newton's inversion of distort_normalised started at (x, y) (a neighbour's solution): two or
// three steps instead of the cold start's five or six. false when it does not converge.
inline bool undistort_seeded(const calib::camera_intrinsics& c, double xd, double yd, double& x,
                             double& y) noexcept {
  return undistort_normalised_from(c, xd, yd, x, y, 1e-14);
}

// The undistorted normalised coordinates of pixel (u, v), seeded by (x, y) when `seeded`.
inline bool pixel_normalised(const calib::camera_intrinsics& c, double u, double v, bool seeded, double& x,
                             double& y) noexcept {
  const double xd = (u - c.cx_px) / c.fx_px;
  const double yd = (v - c.cy_px) / c.fy_px;
  if (seeded) {
    double sx = x;
    double sy = y;
    if (undistort_seeded(c, xd, yd, sx, sy)) {
      x = sx;
      y = sy;
      return true;
    }
  }
  return undistort_normalised(c, xd, yd, x, y);
}

template <typename Pixel>
bool image_fits(const stereo::camera_view& view, const mutable_image_view<Pixel>& out) noexcept {
  return out.data != nullptr && out.width_px == view.width_px && out.height_px == view.height_px &&
         out.stride_px >= out.width_px && out.bit_depth >= 8 && out.bit_depth <= max_bit_depth<Pixel>();
}

struct render_context {
  const grid_setup* g = nullptr;
  const grid_scene* s = nullptr;
  const calib::camera_intrinsics* cam = nullptr;
  Eigen::Matrix3d left_from_camera = Eigen::Matrix3d::Identity();
  Eigen::Vector3d camera_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d projector_centre = Eigen::Vector3d::Zero();
  double offsets[16] = {};
  double weights[16] = {};
  std::int32_t samples = 1;
  double box_offsets[8] = {};  // the fast path's samples: supersample per axis over the pixel
  std::int32_t box_samples = 1;
  bool may_shadow = true;  // false: no surface of the scene can shadow another (one convex primitive)
  // Strip tables: tan(k pitch) and 1 / sqrt(1 + tan^2) for k = -64..64 (index k + 64).
  double tan_k[129] = {};
  double inv_norm_k[129] = {};
  double tan_lim_i = 0.0;  // tan((I + 0.5) pitch): the horizontal strips' end
  double tan_lim_j = 0.0;
  double factor_i[129] = {};
  double factor_j[129] = {};
};

// The nearest strip index k in -half..half to tangent `tv`, from the table.
inline std::int32_t nearest_strip(const render_context& rc, double tv, std::int32_t half) noexcept {
  const double pitch = rc.g->projector.pitch_rad;
  std::int32_t k = static_cast<std::int32_t>(std::lround(tv / pitch));
  if (k > half) k = half;
  if (k < -half) k = -half;
  while (k < half && std::fabs(tv - rc.tan_k[k + 65]) < std::fabs(tv - rc.tan_k[k + 64])) ++k;
  while (k > -half && std::fabs(tv - rc.tan_k[k + 63]) < std::fabs(tv - rc.tan_k[k + 64])) --k;
  return k;
}

// laser_profile of grid_scene.hpp from the tables (the same formula, no atan2 / tan), with
// `min_dist` the distance to the nearest strip in sigmas (1e300 when none is in range).
inline double fast_profile(const render_context& rc, const Eigen::Vector3d& xp, double cutoff_sigmas,
                           double& min_dist) noexcept {
  min_dist = 1e300;
  if (!(xp.z() > 0.0)) return 0.0;
  const grid_projector& p = rc.g->projector;
  const double tx = xp.x() / xp.z();
  const double ty = xp.y() / xp.z();
  const double inv_sigma_norm = 1.0 / (p.sigma_rad * xp.norm());
  double sum = 0.0;
  if (std::fabs(ty) <= rc.tan_lim_j && std::fabs(tx) <= rc.tan_lim_i + 1.0) {
    const std::int32_t i = nearest_strip(rc, tx, p.half_count_i);
    const double a = std::fabs(xp.x() - rc.tan_k[i + 64] * xp.z()) * rc.inv_norm_k[i + 64] * inv_sigma_norm;
    if (a < min_dist) min_dist = a;
    if (a < cutoff_sigmas) sum += rc.factor_i[i + 64] * std::exp(-0.5 * a * a);
  }
  if (std::fabs(tx) <= rc.tan_lim_i && std::fabs(ty) <= rc.tan_lim_j + 1.0) {
    const std::int32_t j = nearest_strip(rc, ty, p.half_count_j);
    const double a = std::fabs(xp.y() - rc.tan_k[j + 64] * xp.z()) * rc.inv_norm_k[j + 64] * inv_sigma_norm;
    if (a < min_dist) min_dist = a;
    if (a < cutoff_sigmas) sum += rc.factor_j[j + 64] * std::exp(-0.5 * a * a);
  }
  return sum;
}

// The signed offset of projector-frame point xp from light plane k (vertical strip when
// `vertical`), in sigmas.
inline double strip_offset(const render_context& rc, const Eigen::Vector3d& xp, std::int32_t k, bool vertical) noexcept {
  const double c = vertical ? xp.x() : xp.y();
  return (c - rc.tan_k[k + 64] * xp.z()) * rc.inv_norm_k[k + 64] / (rc.g->projector.sigma_rad * xp.norm());
}

// fast_profile for the given strips i and j (the pixel's nearest), each Gaussian widened by
// its blur factor w = 1 + |grad a|^2 blur^2 (a Gaussian blurred by a Gaussian, exactly, while
// the offset a is linear over the blur's reach): exp(-a^2 / 2w) / sqrt(w). w = 1: no blur.
inline double fixed_profile(const render_context& rc, const Eigen::Vector3d& xp, std::int32_t i, std::int32_t j,
                            double wi, double wj) noexcept {
  if (!(xp.z() > 0.0)) return 0.0;
  const double tx = xp.x() / xp.z();
  const double ty = xp.y() / xp.z();
  double sum = 0.0;
  if (std::fabs(ty) <= rc.tan_lim_j && std::fabs(tx) <= rc.tan_lim_i + 1.0) {
    const double a = strip_offset(rc, xp, i, true);
    if (a * a < 25.0 * wi) sum += rc.factor_i[i + 64] * std::exp(-0.5 * a * a / wi) / std::sqrt(wi);
  }
  if (std::fabs(tx) <= rc.tan_lim_i && std::fabs(ty) <= rc.tan_lim_j + 1.0) {
    const double a = strip_offset(rc, xp, j, false);
    if (a * a < 25.0 * wj) sum += rc.factor_j[j + 64] * std::exp(-0.5 * a * a / wj) / std::sqrt(wj);
  }
  return sum;
}

// The radiance (8-bit DN) seen along left-frame direction `dir` from the camera centre:
// albedo x (ambient + laser). `texture` is the texture factor to use when the ray hits face
// `face` (the pixel centre's, smooth over a pixel), evaluated anew otherwise.
inline double sample_radiance(const render_context& rc, const Eigen::Vector3d& dir, std::int32_t face,
                              double texture) noexcept {
  const grid_scene& s = *rc.s;
  ray_hit h;
  double t_best = 1e300;
  std::int32_t best = -1;
  std::int32_t f = -1;
  for (std::int32_t k = 0; k < s.count; ++k) {
    std::int32_t fk = -1;
    if (hit_primitive(s.primitives[k], rc.camera_centre, dir, t_best, h.normal, fk)) {
      best = k;
      f = fk;
    }
  }
  if (best < 0) return s.background_dn;
  h.point_mm = rc.camera_centre + t_best * dir;
  const std::int32_t hit_face = best * 8 + f;
  const double albedo = s.primitives[best].albedo * (hit_face == face ? texture : texture_factor(s, h.point_mm));
  double value = s.ambient_dn;
  const grid_projector& p = rc.g->projector;
  const Eigen::Vector3d xp = apply(p.projector_from_left, h.point_mm);
  double dist = 0.0;
  const double prof = fast_profile(rc, xp, 5.0, dist);
  if (prof > 0.0) {
    const Eigen::Vector3d to_p = rc.projector_centre - h.point_mm;
    const double cos_inc = std::fabs(h.normal.dot(to_p)) / to_p.norm();
    // The face must turn towards both the camera and the projector.
    const bool same_side = (h.normal.dot(to_p) > 0.0) == (h.normal.dot(rc.camera_centre - h.point_mm) > 0.0);
    if (same_side && (!rc.may_shadow || lit_by_projector(*rc.g, s, h.point_mm)))
      value += p.peak_dn * prof * cos_inc;
  }
  return albedo * value;
}

// A pixel corner's view: the face it hits, the hit in projector coordinates, and whether the
// projector lights it.
struct corner_sample {
  std::int32_t face = -1;
  Eigen::Vector3d xp = Eigen::Vector3d::Zero();
  bool lit = false;
};

inline corner_sample eval_corner(const render_context& rc, const Eigen::Vector3d& dir) noexcept {
  corner_sample c;
  const grid_scene& s = *rc.s;
  double t_best = 1e300;
  Eigen::Vector3d normal;
  for (std::int32_t k = 0; k < s.count; ++k) {
    std::int32_t fk = -1;
    if (hit_primitive(s.primitives[k], rc.camera_centre, dir, t_best, normal, fk)) c.face = k * 8 + fk;
  }
  if (c.face < 0) return c;
  const Eigen::Vector3d hit = rc.camera_centre + t_best * dir;
  c.xp = apply(rc.g->projector.projector_from_left, hit);
  c.lit = !rc.may_shadow || lit_by_projector(*rc.g, s, hit);
  return c;
}

}  // namespace detail

/// Renders camera `which`'s frame of the scene into `out` (its size must be the camera's;
/// uint8_t images must have bit_depth 8, uint16_t 8..16). `seed` drives the noise only: the
/// same seed gives the same image. Returns invalid_argument (out untouched) for a bad setup,
/// scene or image, ok otherwise.
template <typename Pixel>
status render_grid_image(const grid_setup& g, const grid_scene& s, grid_camera which, std::uint64_t seed,
                         mutable_image_view<Pixel> out) noexcept {
  static_assert(is_pixel<Pixel>::value, "render_grid_image renders std::uint8_t or std::uint16_t images.");
  if (validate(g) != status::ok || validate(s) != status::ok) return status::invalid_argument;
  const bool right = which == grid_camera::right;
  const stereo::camera_view& view = right ? g.rig.right : g.rig.left;
  if (!detail::image_fits(view, out)) return status::invalid_argument;

  detail::render_context rc;
  rc.g = &g;
  rc.s = &s;
  rc.cam = &view.camera;
  if (right) {
    rc.left_from_camera = g.rig.right_from_left.R.transpose();
    rc.camera_centre = right_camera_centre(g);
  }
  rc.projector_centre = projector_centre(g);
  const grid_projector& p = g.projector;
  for (std::int32_t k = -64; k <= 64; ++k) {
    const double tn = std::tan(k * p.pitch_rad);
    rc.tan_k[k + 64] = tn;
    rc.inv_norm_k[k + 64] = 1.0 / std::sqrt(1.0 + tn * tn);
    rc.factor_i[k + 64] = detail::strip_factor(p, k, true);
    rc.factor_j[k + 64] = detail::strip_factor(p, k, false);
  }
  rc.tan_lim_i = std::tan((p.half_count_i + 0.5) * p.pitch_rad);
  rc.tan_lim_j = std::tan((p.half_count_j + 0.5) * p.pitch_rad);
  rc.may_shadow = s.count > 1 || s.primitives[0].kind == primitive_kind::cylinder;
  // Sample offsets and weights per axis: the pixel box, convolved with the blur Gaussian.
  const double blur = g.noise.blur_sigma_px;
  const double extent = blur > 0.0 ? 0.5 + 3.0 * blur : 0.5;
  std::int32_t n = g.supersample;
  if (blur > 0.0) n = static_cast<std::int32_t>(std::ceil(g.supersample * 2.0 * extent));
  if (n > 16) n = 16;
  rc.samples = n;
  double wsum = 0.0;
  for (std::int32_t k = 0; k < n; ++k) {
    const double o = -extent + (k + 0.5) * (2.0 * extent / n);
    rc.offsets[k] = o;
    rc.weights[k] = blur > 0.0 ? 0.5 * (std::erfc((o - 0.5) / (blur * 1.4142135623730951)) -
                                         std::erfc((o + 0.5) / (blur * 1.4142135623730951)))
                               : 1.0;
    wsum += rc.weights[k];
  }
  for (std::int32_t k = 0; k < n; ++k) rc.weights[k] /= wsum;
  rc.box_samples = g.supersample;
  for (std::int32_t k = 0; k < g.supersample; ++k) rc.box_offsets[k] = -0.5 + (k + 0.5) / g.supersample;

  const calib::camera_intrinsics& cam = view.camera;
  const double scale = (std::ldexp(1.0, out.bit_depth) - 1.0) / 255.0;
  const double max_value = std::ldexp(1.0, out.bit_depth) - 1.0;
  const double read2 = g.noise.read_noise_dn * g.noise.read_noise_dn;
  const bool noisy = g.noise.read_noise_dn > 0.0 || g.noise.dn_per_electron > 0.0;
  const double near_sigmas = 5.0;  // beyond 5 sigma a strip adds < 4e-6 of its peak
  rng noise(seed);
  detail::corner_sample cache[2];  // the right corners of pixel cache_u (top, bottom)
  std::int32_t cache_u = -2;
  double row_x = 0.0;
  double row_y = 0.0;
  bool row_seeded = false;
  for (std::int32_t v = 0; v < out.height_px; ++v) {
    Pixel* row = out.row_ptr(v);
    double x = row_x;
    double y = row_y;
    bool seeded = row_seeded;
    cache_u = -2;
    for (std::int32_t u = 0; u < out.width_px; ++u) {
      double value = s.background_dn;
      if (detail::pixel_normalised(cam, u, v, seeded, x, y)) {
        seeded = true;
        if (u == 0) {
          row_x = x;
          row_y = y;
          row_seeded = true;
        }
        const Eigen::Vector3d dir = rc.left_from_camera * Eigen::Vector3d(x, y, 1.0);
        double t_best = 1e300;
        std::int32_t best = -1;
        std::int32_t face = -1;
        Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
        for (std::int32_t k = 0; k < s.count; ++k) {
          std::int32_t fk = -1;
          if (detail::hit_primitive(s.primitives[k], rc.camera_centre, dir, t_best, normal, fk)) {
            best = k;
            face = best * 8 + fk;
          }
        }
        if (best >= 0) {
          const Eigen::Vector3d hit = rc.camera_centre + t_best * dir;
          const double texture = detail::texture_factor(s, hit);
          // Is a strip within reach of this pixel? Bound the pixel's footprint in projector
          // angle by its size on the surface over the projector's distance.
          const Eigen::Vector3d to_c = rc.camera_centre - hit;
          const double dist_c = to_c.norm();
          double cos_c = std::fabs(normal.dot(to_c)) / dist_c;
          if (cos_c < 0.05) cos_c = 0.05;
          const double dist_p = (rc.projector_centre - hit).norm();
          const double footprint_sigmas = dist_c / (cam.fx_px * cos_c) / dist_p * (extent + 0.75) / p.sigma_rad;
          double dist = 0.0;
          (void)detail::fast_profile(rc, apply(p.projector_from_left, hit), 0.0, dist);
          if (dist > near_sigmas + footprint_sigmas) {
            value = s.primitives[best].albedo * texture * s.ambient_dn;
          } else {
            // Sub-pixel rays by the distortion's local inverse Jacobian at the pixel centre
            // (second-order error, below 1e-5 px for the distortions allowed).
            const double r2 = x * x + y * y;
            const double radial = 1.0 + r2 * (cam.k1 + r2 * (cam.k2 + r2 * cam.k3));
            const double dradial = cam.k1 + r2 * (2.0 * cam.k2 + 3.0 * cam.k3 * r2);
            const double ja = radial + 2.0 * x * x * dradial + 2.0 * cam.p1 * y + 6.0 * cam.p2 * x;
            const double jb = 2.0 * x * y * dradial + 2.0 * cam.p1 * x + 2.0 * cam.p2 * y;
            const double jd = radial + 2.0 * y * y * dradial + 6.0 * cam.p1 * y + 2.0 * cam.p2 * x;
            const double det = ja * jd - jb * jb;
            const double xu = jd / det / cam.fx_px, yu = -jb / det / cam.fx_px;
            const double xv = -jb / det / cam.fy_px, yv = ja / det / cam.fy_px;
            const double cx = x, cy = y;
            auto corner_dir = [&](double du, double dv) {
              return Eigen::Vector3d(rc.left_from_camera *
                                     Eigen::Vector3d(cx + xu * du + xv * dv, cy + yu * du + yv * dv, 1.0));
            };
            // Fast path: when the four corners of the sampled area (the pixel, or the pixel and
            // the blur's reach) see the centre's face and the same shadow state, the
            // projector-frame point is interpolated bilinearly between the corners for every
            // sample (the surface is smooth over a pixel: the error is below 1e-3 sigma for the
            // primitives' curvatures, and symmetric); albedo and incidence are the centre's.
            // Without blur the right corners are kept for the next pixel.
            bool uniform = false;
            const bool lit_centre = !rc.may_shadow || lit_by_projector(g, s, hit);
            {
              detail::corner_sample c[4];  // top-left, top-right, bottom-left, bottom-right
              if (cache_u == u - 1 && cache[0].face == face && cache[1].face == face) {
                c[0] = cache[0];
                c[2] = cache[1];
              } else {
                c[0] = detail::eval_corner(rc, corner_dir(-0.5, -0.5));
                c[2] = detail::eval_corner(rc, corner_dir(-0.5, 0.5));
              }
              c[1] = detail::eval_corner(rc, corner_dir(0.5, -0.5));
              c[3] = detail::eval_corner(rc, corner_dir(0.5, 0.5));
              cache[0] = c[1];
              cache[1] = c[3];
              cache_u = u;
              uniform = true;
              for (int k = 0; k < 4; ++k)
                if (c[k].face != face || c[k].lit != lit_centre) uniform = false;
              if (uniform) {
                const Eigen::Vector3d to_p = rc.projector_centre - hit;
                const double cos_inc = std::fabs(normal.dot(to_p)) / to_p.norm();
                const bool same_side = (normal.dot(to_p) > 0.0) == (normal.dot(to_c) > 0.0);
                double laser = 0.0;
                if (same_side && lit_centre) {
                  const Eigen::Vector3d xpc = apply(p.projector_from_left, hit);
                  const std::int32_t si = detail::nearest_strip(rc, xpc.x() / xpc.z(), p.half_count_i);
                  const std::int32_t sj = detail::nearest_strip(rc, xpc.y() / xpc.z(), p.half_count_j);
                  double wi = 1.0;
                  double wj = 1.0;
                  if (blur > 0.0) {
                    // The offsets' gradients (sigmas per pixel) from the corners.
                    double ao[2][4];
                    for (int k = 0; k < 4; ++k) {
                      ao[0][k] = detail::strip_offset(rc, c[k].xp, si, true);
                      ao[1][k] = detail::strip_offset(rc, c[k].xp, sj, false);
                    }
                    for (int q = 0; q < 2; ++q) {
                      const double gu = 0.5 * ((ao[q][1] - ao[q][0]) + (ao[q][3] - ao[q][2]));
                      const double gv = 0.5 * ((ao[q][2] - ao[q][0]) + (ao[q][3] - ao[q][1]));
                      (q == 0 ? wi : wj) = 1.0 + (gu * gu + gv * gv) * blur * blur;
                    }
                  }
                  const std::int32_t nb = rc.box_samples;
                  for (std::int32_t a = 0; a < nb; ++a) {
                    const double t = rc.box_offsets[a] + 0.5;
                    const Eigen::Vector3d left = (1.0 - t) * c[0].xp + t * c[2].xp;
                    const Eigen::Vector3d right_xp = (1.0 - t) * c[1].xp + t * c[3].xp;
                    for (std::int32_t b = 0; b < nb; ++b) {
                      const double sb = rc.box_offsets[b] + 0.5;
                      laser += detail::fixed_profile(rc, (1.0 - sb) * left + sb * right_xp, si, sj, wi, wj);
                    }
                  }
                  laser /= static_cast<double>(nb * nb);
                }
                value = s.primitives[best].albedo * texture * (s.ambient_dn + p.peak_dn * cos_inc * laser);
              }
            }
            if (!uniform) {
              value = 0.0;
              for (std::int32_t a = 0; a < n; ++a) {
                const double dv = rc.offsets[a];
                for (std::int32_t b = 0; b < n; ++b) {
                  const double du = rc.offsets[b];
                  value += rc.weights[a] * rc.weights[b] * detail::sample_radiance(rc, corner_dir(du, dv), face, texture);
                }
              }
            }
          }
        }
      } else {
        seeded = false;
      }
      double dn = value;
      if (noisy) {
        const double var = read2 + (dn > 0.0 ? dn * g.noise.dn_per_electron : 0.0);
        dn += std::sqrt(var) * noise.normal();
      }
      double q = std::floor(dn * scale + 0.5);
      if (q < 0.0) q = 0.0;
      if (q > max_value) q = max_value;
      row[u] = static_cast<Pixel>(q);
    }
  }
  return status::ok;
}

/// Renders both cameras' frames; the noise seeds of the two are derived from `seed`. As
/// render_grid_image (invalid_argument, both images untouched, when either does not fit).
template <typename Pixel>
status render_grid_pair(const grid_setup& g, const grid_scene& s, std::uint64_t seed, mutable_image_view<Pixel> left,
                        mutable_image_view<Pixel> right) noexcept {
  if (validate(g) != status::ok || validate(s) != status::ok || !detail::image_fits(g.rig.left, left) ||
      !detail::image_fits(g.rig.right, right))
    return status::invalid_argument;
  std::uint64_t st = seed;
  const std::uint64_t seed_left = splitmix64_next(st);
  const std::uint64_t seed_right = splitmix64_next(st);
  const status a = render_grid_image(g, s, grid_camera::left, seed_left, left);
  if (a != status::ok) return a;
  return render_grid_image(g, s, grid_camera::right, seed_right, right);
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_GRID_RENDER_HPP
