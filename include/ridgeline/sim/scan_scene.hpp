// ridgeline: the end-to-end scan simulator (issue #5): synthetic parts (scan_part.hpp) pass
// under the sensor of a calibration scene (calib_scene.hpp), and each scan position is rendered
// as the laser image the camera would record, with per-column ground truth.
//
// The sensor is the scene's: its camera, its world_to_camera pose and its laser plane
// `laser_in_world`, so a calibration made from the scene (or exact_sensor_calibration()) maps
// the frames. The laser emitter is a line projector whose fan origin E lies on the laser plane
// at the foot of the perpendicular from the camera centre to that plane (the sensor head: the
// camera's height, one triangulation baseline from the camera; in the default scene E = world
// (38, 34.5, 150) mm and the camera centre (38, -51.56, 150) mm), shifted by
// scan_setup::emitter_shift_mm along the laser line.
//
// Scanning: the part moves along world Y under the fixed sensor. Frame n images the part's
// surface where the laser plane cuts it when the part frame is shifted by
//   world = part + (0, offset_n, 0),   offset_n = y_ref - (y_start_mm + n * pitch_mm),
// y_ref the world Y of the laser line's reference point L0 (the point of the line where the
// laser plane meets world Z = 0 that is nearest below the camera). For the default (vertical)
// laser plane Y = 34.5 mm this means: frame n sees the part's cross-section at part
// Y = y_start_mm + n * pitch_mm. frame_offset_y_mm() gives offset_n.
//
// Rendering one frame:
//  1. The laser line on the surface is sampled along the line L0 + s t (t the horizontal
//     direction of the laser plane, along +u in the image): for a vertical laser plane the
//     surface point over L0 + s t is exact (the height function there); for a tilted one it is
//     the first surface point met going down the plane. Base samples are spaced
//     sample_spacing_px apart in the image; an interval is bisected where consecutive image
//     points are more than 0.5 px apart, and where the sample state (lit, seen, reflecting)
//     changes, down to 1e-5 mm, so stripe ends at shadows and occlusions are exact.
//  2. Laser shadow: a sample is lit when the segment from it to E stays above the surface;
//     camera occlusion: it is seen when the segment from it to the camera centre stays above
//     the surface. Both are marched in steps of march_step_mm (a blocker thinner than the step
//     along the segment can be missed) until the segment is above substrate + tallest feature.
//     Only lit, seen samples make the stripe; the rest is missing, as on a real sensor.
//  3. Secondary reflection: where a lit, seen sample lies on a transparent feature, light that
//     enters the bead also lights the substrate under it; the camera sees that spot through
//     the bead. It is placed at the projection of the substrate point vertically below the
//     surface point (refraction at the bead surface is ignored), with
//     reflection.relative_intensity times the stripe peak. It merges with the stripe at the
//     bead's rim, where the two points coincide.
//  4. The image is the sampled curves blurred by a Gaussian point spread of sigma_px
//     (scene.stripe_look): each connected piece (chain) of the curve is a polyline, and a pixel
//     gets peak * gain * exp(-d^2 / (2 s^2)) * (Phi(t0 / s) + Phi(t1 / s) - 1), d its distance
//     to the chain, t0, t1 its distances along the chain from the chain's two ends (only for
//     ends that are real, i.e. where the stripe stops), s^2 = sigma^2 + 1/12 (the pixel's box
//     integration folded into the blur; the centroid is unchanged). That is the exact image of
//     a straight line segment under the blur and its close approximation for curves. Chains add.
//     Stripe gain is 1 on the substrate and the feature's surface_gain on a feature. Then
//     background_dn and Gaussian noise (noise_sigma_dn) are added, as calib_scene.hpp does;
//     stripe_look.supersample is not used.
//  5. Dropouts: per frame, by a random stream seeded from (seed, frame), the whole frame is
//     dropped with dropout.frame_probability (no stripe, every truth column dropped), and at
//     each column a run of 1..max_run_px dropped columns starts with column_run_probability
//     (no stripe or reflection in them).
//
// Ground truth per image column u: whether a seen stripe crosses the column's centre line, the
// exact v there (the crossing refined on the exact geometry to 1e-9 px), the world and part
// points, the feature it lies on; whether a hidden (occluded) or unlit (shadowed) part of the
// laser line projects there; the reflection's v; dropout.
//
// No heap: the samples live in a scan_workspace (about 330 KB) that the caller provides, or
// on the stack for the overload without one. No exceptions. Deterministic: the same inputs
// give the same image, bit for bit, on one platform and build (see stripe_frame.hpp).
#ifndef RIDGELINE_SIM_SCAN_SCENE_HPP
#define RIDGELINE_SIM_SCAN_SCENE_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/scan_part.hpp"

namespace ridgeline::sim {

/// Capacity of a scan_workspace in laser-line samples per frame.
inline constexpr std::int32_t max_scan_samples = 8192;
/// The widest image the scan simulator renders, px.
inline constexpr std::int32_t max_scan_width_px = 4096;

/// The secondary reflection inside transparent features.
struct reflection_settings {
  bool enabled = true;
  double relative_intensity = 0.35;  ///< its peak over the stripe's peak, in [0, 1]
};

/// Missing stripe data.
struct dropout_settings {
  double frame_probability = 0.0;       ///< chance that a whole frame is dropped, [0, 1]
  double column_run_probability = 0.0;  ///< chance per column that a dropped run starts there, [0, 1]
  std::int32_t max_run_px = 12;         ///< longest dropped run, columns, >= 1
};

/// A scan: the sensor (a calibration scene), the motion and the effects.
struct scan_setup {
  calib_scene scene = default_calib_scene();
  double emitter_shift_mm = 0.0;    ///< shift of the fan origin along the laser line (header comment)
  double pitch_mm = 0.1;            ///< part motion per frame, mm (any finite value; may be negative)
  std::int32_t frame_count = 1;     ///< frames 0 .. frame_count - 1, >= 1
  double y_start_mm = 0.0;          ///< part Y under the laser at frame 0, mm
  reflection_settings reflection{};
  dropout_settings dropout{};
  std::uint64_t seed = 1;           ///< noise and dropouts
  double march_step_mm = 0.02;      ///< step of the shadow and occlusion marches, (0, 1] mm
  double sample_spacing_px = 0.3;   ///< image spacing of the base samples, [0.05, 2] px
};

/// The ground truth of one image column of a scan frame.
struct scan_column_truth {
  bool present = false;     ///< a lit, seen stripe crosses this column (u = column index)
  double v_px = 0.0;        ///< its image row; with several crossings, the highest surface point's
  double world_mm[3] = {0.0, 0.0, 0.0};  ///< that surface point, world frame, mm
  double part_mm[3] = {0.0, 0.0, 0.0};   ///< the same point in the part frame, mm
  std::int16_t feature = -1;             ///< index of the feature it lies on; -1: the substrate
  std::uint8_t crossings = 0;            ///< lit, seen stripe crossings of the column (0..255)
  bool occluded = false;    ///< a lit part of the laser line hidden from the camera projects here
  bool shadowed = false;    ///< an unlit (laser-shadowed) part of the line projects here
  bool reflection = false;  ///< the secondary reflection crosses this column
  double reflection_v_px = 0.0;  ///< its image row (the first crossing along the line)
  bool dropped = false;     ///< dropout: no stripe here by the dropout process
};

/// What happened in one frame. Sample counts are of the base samples (evenly spaced along the
/// line) that project inside the image, so ratios are fractions of the visible line's length.
struct scan_frame_info {
  bool frame_dropped = false;
  double part_y_mm = 0.0;          ///< y_start_mm + n * pitch_mm
  double offset_y_mm = 0.0;        ///< world = part + (0, offset_y_mm, 0)
  std::int32_t samples = 0;        ///< base samples inside the image
  std::int32_t seen = 0;           ///< lit and seen (the stripe)
  std::int32_t occluded = 0;       ///< lit, hidden from the camera
  std::int32_t shadowed = 0;       ///< not lit
  std::int32_t on_feature = 0;     ///< on a feature (lit or not)
  std::int32_t on_feature_lost = 0;  ///< on a feature and occluded or shadowed
  std::int32_t total_samples = 0;  ///< every sample, refinements included
  bool sample_capacity_reached = false;  ///< refinement stopped at max_scan_samples
  std::int32_t columns_present = 0;
  std::int32_t columns_dropped = 0;
  std::int32_t columns_reflection = 0;
};

/// One laser-line sample (workspace storage).
struct scan_sample {
  double s_mm = 0.0;       ///< position along the line L0 + s t
  float u = 0.0f, v = 0.0f;    ///< image of the surface point
  float ru = 0.0f, rv = 0.0f;  ///< image of the reflection point (when reflecting)
  std::int8_t feature = -1;
  std::uint8_t code = 0;   ///< bit 0 lit, 1 seen, 2 reflecting, 3 valid
};

/// Caller-owned scratch memory of render_scan_frame (about 330 KB; may be static).
struct scan_workspace {
  std::array<scan_sample, max_scan_samples> samples;
  std::array<std::int32_t, max_scan_width_px> lo;
  std::array<std::int32_t, max_scan_width_px> hi;
  std::array<float, max_scan_width_px> vmin;
  std::array<float, max_scan_width_px> vmax;
  std::array<std::uint8_t, max_scan_width_px> dropped;
};

/// Checks a setup: validate(scene), width <= max_scan_width_px, a laser plane within 30
/// degrees of vertical (|n_z| < 0.5), frame_count >= 1, finite pitch and start, march step in
/// (0, 1] mm, sample spacing in [0.05, 2] px, reflection intensity and probabilities in [0, 1],
/// max_run_px >= 1. status::ok or status::invalid_argument.
inline status validate(const scan_setup& s) noexcept {
  if (validate(s.scene) != status::ok || s.scene.width_px > max_scan_width_px) return status::invalid_argument;
  if (!(std::fabs(s.scene.laser_in_world.n.z()) < 0.5)) return status::invalid_argument;
  if (s.frame_count < 1 || !std::isfinite(s.pitch_mm) || !std::isfinite(s.y_start_mm) ||
      !std::isfinite(s.emitter_shift_mm))
    return status::invalid_argument;
  if (!(s.march_step_mm > 0.0 && s.march_step_mm <= 1.0)) return status::invalid_argument;
  if (!(s.sample_spacing_px >= 0.05 && s.sample_spacing_px <= 2.0)) return status::invalid_argument;
  const double r = s.reflection.relative_intensity;
  const double pf = s.dropout.frame_probability, pc = s.dropout.column_run_probability;
  if (!(r >= 0.0 && r <= 1.0) || !(pf >= 0.0 && pf <= 1.0) || !(pc >= 0.0 && pc <= 1.0))
    return status::invalid_argument;
  if (s.dropout.max_run_px < 1) return status::invalid_argument;
  return status::ok;
}

/// The exact calibration of a scene's sensor (what a perfect calibration would find).
inline calib::sensor_calibration exact_sensor_calibration(const calib_scene& s) noexcept {
  calib::sensor_calibration c;
  c.camera = s.camera;
  c.world_to_camera = s.world_to_camera;
  c.laser_in_camera = laser_in_camera(s);
  c.image_width_px = s.width_px;
  c.image_height_px = s.height_px;
  return c;
}

/// The camera centre in the world frame, mm.
inline Eigen::Vector3d camera_centre_world(const calib_scene& s) noexcept {
  return -(s.world_to_camera.R.transpose() * s.world_to_camera.t_mm);
}

namespace detail {

// The fixed geometry of a scan: camera centre, laser line frame, emitter.
struct scan_geometry {
  Eigen::Vector3d camera;  // camera centre, world
  Eigen::Vector3d n;       // laser normal, world
  double d = 0.0;
  Eigen::Vector3d l0;      // reference point of the line (Z = 0)
  Eigen::Vector3d t;       // horizontal direction of the line, towards +u
  Eigen::Vector3d w;       // "up" within the laser plane
  Eigen::Vector3d emitter;
  bool vertical = true;
};

inline scan_geometry make_scan_geometry(const scan_setup& s) noexcept {
  scan_geometry g;
  g.camera = camera_centre_world(s.scene);
  g.n = s.scene.laser_in_world.n;
  g.d = s.scene.laser_in_world.d_mm;
  const Eigen::Vector3d nh(g.n.x(), g.n.y(), 0.0);
  const double nh2 = nh.squaredNorm();  // > 0.75 by validate()
  g.t = Eigen::Vector3d(g.n.y(), -g.n.x(), 0.0) / std::sqrt(nh2);
  if (g.t.dot(s.scene.world_to_camera.R.row(0).transpose()) < 0.0) g.t = -g.t;
  const Eigen::Vector3d base = nh * (g.d / nh2);
  const Eigen::Vector3d foot(g.camera.x(), g.camera.y(), 0.0);
  g.l0 = base + (foot - base).dot(g.t) * g.t;
  g.vertical = std::fabs(g.n.z()) < 1e-12;
  g.w = (Eigen::Vector3d::UnitZ() - g.n.z() * g.n).normalized();
  g.emitter = g.camera - (g.n.dot(g.camera) - g.d) * g.n + s.emitter_shift_mm * g.t;
  return g;
}

// Per-stream seeds of a frame: independent streams for noise and dropouts.
inline std::uint64_t frame_stream_seed(std::uint64_t seed, std::int32_t frame, std::uint64_t stream) noexcept {
  std::uint64_t sm = seed;
  std::uint64_t z = splitmix64_next(sm) ^ (static_cast<std::uint64_t>(static_cast<std::uint32_t>(frame)) * 0xd1b54a32d192ed03ull) ^
                    (stream * 0x8cb92ba72f3d8dd7ull);
  return splitmix64_next(z);
}

// One frame's view of the part: heights in the world frame and the visibility tests.
struct scan_frame_context {
  const part_geometry* part;
  const scan_geometry* geo;
  const calib_scene* scene;
  double offset_y;    // world = part + (0, offset_y, 0)
  double step;        // march step, mm
  bool reflect;

  double substrate_world(double x, double y) const noexcept {
    return substrate_z_mm(part->substrate, x, y - offset_y);
  }
  double height_world(double x, double y, std::int32_t& which) const noexcept {
    return substrate_world(x, y) + features_height(*part, x, y - offset_y, which);
  }
  // The surface point of the laser line at s (world) and the feature there.
  bool surface_point(double s, Eigen::Vector3d& p, std::int32_t& which) const noexcept {
    const Eigen::Vector3d b = geo->l0 + s * geo->t;
    if (geo->vertical) {
      p = b;
      p.z() = height_world(b.x(), b.y(), which);
      return true;
    }
    // Tilted plane: march down along w from above the tallest feature.
    const Eigen::Vector3d& w = geo->w;
    auto above = [&](double lambda, std::int32_t& k) noexcept {
      const Eigen::Vector3d q = b + lambda * w;
      return q.z() > height_world(q.x(), q.y(), k);
    };
    std::int32_t k = -1;
    double hi = (substrate_world(b.x(), b.y()) + part->max_height + 2.0) / w.z();
    for (int it = 0; it < 20 && !above(hi, k); ++it) hi += 2.0;
    if (!above(hi, k)) return false;
    const double dl = step;
    double lo = hi;
    bool found = false;
    for (int it = 0; it < 200000; ++it) {
      lo = hi - dl;
      if (!above(lo, k)) {
        found = true;
        break;
      }
      hi = lo;
    }
    if (!found) return false;
    for (int it = 0; it < 48; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (above(mid, k)) hi = mid; else lo = mid;
    }
    p = b + hi * w;
    (void)height_world(p.x(), p.y(), which);
    return true;
  }
  // Whether the segment from p towards `to` stays above the surface.
  bool clear_towards(const Eigen::Vector3d& p, const Eigen::Vector3d& to) const noexcept {
    const Eigen::Vector3d dir = to - p;
    const double len = dir.norm();
    if (!(len > 0.0)) return true;
    const Eigen::Vector3d u = dir / len;
    for (std::int32_t k = 1;; ++k) {
      const double l = k * step;
      if (l >= len) return true;
      const Eigen::Vector3d q = p + l * u;
      const double sub = substrate_world(q.x(), q.y());
      if (q.z() - sub > part->max_height + 1e-9) return true;
      std::int32_t which = -1;
      if (q.z() < sub + features_height(*part, q.x(), q.y() - offset_y, which) - 1e-9) return false;
    }
  }
  bool project(const Eigen::Vector3d& pw, double& u, double& v) const noexcept {
    return project_camera_point(scene->camera, apply(scene->world_to_camera, pw), u, v);
  }
  scan_sample sample(double s) const noexcept {
    scan_sample out;
    out.s_mm = s;
    Eigen::Vector3d p;
    std::int32_t which = -1;
    double u = 0.0, v = 0.0;
    if (!surface_point(s, p, which) || !project(p, u, v)) return out;
    out.code = 8;
    out.u = static_cast<float>(u);
    out.v = static_cast<float>(v);
    out.feature = static_cast<std::int8_t>(which);
    if (clear_towards(p, geo->emitter)) out.code |= 1;
    if (clear_towards(p, geo->camera)) out.code |= 2;
    if (reflect && (out.code & 3) == 3 && which >= 0 && part_transparent[which]) {
      const Eigen::Vector3d q(p.x(), p.y(), substrate_world(p.x(), p.y()));
      double ru = 0.0, rv = 0.0;
      if (project(q, ru, rv)) {
        out.code |= 4;
        out.ru = static_cast<float>(ru);
        out.rv = static_cast<float>(rv);
      }
    }
    return out;
  }
  bool part_transparent[max_scan_features] = {};
};

inline bool is_main(const scan_sample& a) noexcept { return (a.code & 11) == 11; }
inline bool is_reflect(const scan_sample& a) noexcept { return (a.code & 12) == 12; }

// Emits the samples strictly between a and b, in order, where the interval needs them.
struct sample_refiner {
  const scan_frame_context* ctx;
  scan_sample* out;
  std::int32_t capacity;
  std::int32_t count = 0;
  bool full = false;
  double max_gap2 = 0.25;

  bool needs_split(const scan_sample& a, const scan_sample& b, int depth) const noexcept {
    if (((a.code ^ b.code) & 15) != 0) return depth < 40 && (b.s_mm - a.s_mm) > 1e-5;
    if (depth >= 12) return false;
    if (is_main(a)) {
      const double du = double(b.u) - a.u, dv = double(b.v) - a.v;
      if (du * du + dv * dv > max_gap2) return true;
    }
    if (is_reflect(a)) {
      const double du = double(b.ru) - a.ru, dv = double(b.rv) - a.rv;
      if (du * du + dv * dv > max_gap2) return true;
    }
    return false;
  }
  void emit(const scan_sample& x) noexcept {
    if (count < capacity) out[count++] = x;
  }
  void refine(const scan_sample& a, const scan_sample& b, int depth) noexcept {
    if (!needs_split(a, b, depth)) return;
    if (count + 2 > capacity - reserve) {
      full = true;
      return;
    }
    const scan_sample m = ctx->sample(0.5 * (a.s_mm + b.s_mm));
    refine(a, m, depth + 1);
    emit(m);
    refine(m, b, depth + 1);
  }
  std::int32_t reserve = 0;  // slots kept free for the base samples still to come
};

// Illinois regula falsi on u(s) = x over [sa, sb]; `reflection` selects the curve.
inline bool refine_crossing(const scan_frame_context& ctx, double sa, double sb, double x, bool reflection,
                            double& v_out, Eigen::Vector3d& p_out, std::int32_t& which_out) noexcept {
  auto eval = [&](double s, double& u, double& v, Eigen::Vector3d& p, std::int32_t& which) noexcept {
    if (!ctx.surface_point(s, p, which)) return false;
    Eigen::Vector3d q = p;
    if (reflection) q.z() = ctx.substrate_world(p.x(), p.y());
    return ctx.project(q, u, v);
  };
  double ua = 0.0, va = 0.0, ub = 0.0, vb = 0.0;
  Eigen::Vector3d pa, pb;
  std::int32_t wa = -1, wb = -1;
  if (!eval(sa, ua, va, pa, wa) || !eval(sb, ub, vb, pb, wb)) return false;
  double fa = ua - x, fb = ub - x;
  if ((fa > 0.0) == (fb > 0.0)) {
    // Float storage put the crossing at the bracket's end: take the nearer end.
    const bool take_a = std::fabs(fa) <= std::fabs(fb);
    v_out = take_a ? va : vb;
    p_out = take_a ? pa : pb;
    which_out = take_a ? wa : wb;
    return std::fabs(take_a ? fa : fb) < 1e-3;
  }
  int side = 0;
  double s = sa, u = ua, v = va;
  Eigen::Vector3d p = pa;
  std::int32_t which = wa;
  for (int it = 0; it < 60; ++it) {
    s = (sa * fb - sb * fa) / (fb - fa);
    if (!eval(s, u, v, p, which)) return false;
    const double f = u - x;
    if (std::fabs(f) < 1e-9 || std::fabs(sb - sa) < 1e-13) break;
    if ((f > 0.0) == (fb > 0.0)) {
      sb = s;
      fb = f;
      if (side == -1) fa *= 0.5;
      side = -1;
    } else {
      sa = s;
      fa = f;
      if (side == 1) fb *= 0.5;
      side = 1;
    }
  }
  v_out = v;
  p_out = p;
  which_out = which;
  return true;
}

// The blurred image of the chains of one curve (main or reflection) at pixel (x, y), relative
// to the peak: sum over chains of gain * exp(-d^2 / 2 s^2) * end factor.
template <bool Reflection>
inline double chains_at(const scan_sample* smp, std::int32_t n, std::int32_t lo, std::int32_t hi, double x,
                        double y, double inv2s2, double inv_s, double reach2, const double* gain) noexcept {
  auto has = [&](std::int32_t i) noexcept {
    return i >= 0 && i < n && (Reflection ? is_reflect(smp[i]) : is_main(smp[i]));
  };
  auto pu = [&](std::int32_t i) noexcept { return Reflection ? double(smp[i].ru) : double(smp[i].u); };
  auto pv = [&](std::int32_t i) noexcept { return Reflection ? double(smp[i].rv) : double(smp[i].v); };
  double total = 0.0;
  std::int32_t i = lo;
  while (i < hi) {
    if (!has(i) || !has(i + 1)) {
      ++i;
      continue;
    }
    const std::int32_t start = i;
    const bool real_start = !has(start - 1);
    double best = 1e300;
    double best_gain = 1.0;
    std::int32_t j = start;
    for (; j < hi && has(j + 1); ++j) {
      const double ax = pu(j), ay = pv(j);
      const double ex = pu(j + 1) - ax, ey = pv(j + 1) - ay;
      const double qx = x - ax, qy = y - ay;
      const double len2 = ex * ex + ey * ey;
      double tau = len2 > 1e-18 ? (qx * ex + qy * ey) / len2 : 0.0;
      const bool open_lo = j == start && real_start;
      const bool open_hi = !has(j + 2);
      if (tau < 0.0 && !open_lo) tau = 0.0;
      if (tau > 1.0 && !open_hi) tau = 1.0;
      const double fx = qx - tau * ex, fy = qy - tau * ey;
      const double d2 = fx * fx + fy * fy;
      if (d2 < best) {
        best = d2;
        best_gain = gain[Reflection ? 0 : (smp[j].feature + 1)];
      }
    }
    const std::int32_t end = j;  // last vertex of the chain within the window
    const bool real_end = !has(end + 1);
    if (best < reach2) {
      double factor = 1.0;
      if (real_start) {
        const double dx = pu(start + 1) - pu(start), dy = pv(start + 1) - pv(start);
        const double l = std::sqrt(dx * dx + dy * dy);
        if (l > 1e-12) factor += phi(((x - pu(start)) * dx + (y - pv(start)) * dy) / l * inv_s) - 1.0;
      }
      if (real_end) {
        const double dx = pu(end - 1) - pu(end), dy = pv(end - 1) - pv(end);
        const double l = std::sqrt(dx * dx + dy * dy);
        if (l > 1e-12) factor += phi(((x - pu(end)) * dx + (y - pv(end)) * dy) / l * inv_s) - 1.0;
      }
      if (factor > 0.0) total += best_gain * std::exp(-best * inv2s2) * factor;
    }
    i = end;
  }
  return total;
}

}  // namespace detail

/// Part Y under the laser at frame n: y_start_mm + n * pitch_mm.
inline double frame_part_y_mm(const scan_setup& s, std::int32_t frame) noexcept {
  return s.y_start_mm + frame * s.pitch_mm;
}

/// The world offset of the part at frame n: world = part + (0, offset, 0) (header comment).
inline double frame_offset_y_mm(const scan_setup& s, std::int32_t frame) noexcept {
  return detail::make_scan_geometry(s).l0.y() - frame_part_y_mm(s, frame);
}

/// The laser emitter's fan origin in the world frame, mm (header comment).
inline Eigen::Vector3d laser_emitter_world(const scan_setup& s) noexcept {
  return detail::make_scan_geometry(s).emitter;
}

/// A setup that scans the whole of `part` at `pitch_mm` (> 0) with `scene`: from 1 mm before
/// its features' box to 1 mm after it (frame_count = ceil((box + 2 mm) / pitch) + 1; at least
/// 1). Other fields keep their defaults.
inline scan_setup default_scan_setup(const scan_part& part, double pitch_mm = 0.1,
                                     const calib_scene& scene = default_calib_scene()) noexcept {
  scan_setup s;
  s.scene = scene;
  s.pitch_mm = pitch_mm > 0.0 ? pitch_mm : 0.1;
  double box[4];
  features_box_mm(part, box);
  s.y_start_mm = box[2] - 1.0;
  const double span = box[3] - box[2] + 2.0;
  s.frame_count = static_cast<std::int32_t>(std::ceil(span / s.pitch_mm)) + 1;
  return s;
}

namespace detail {

// The phases of render_scan_frame, in order (the header comment's steps).

// Step 5, dropouts: ws.dropped[x] for each of the W columns, by the frame's dropout stream.
// Returns whether the whole frame is dropped.
inline bool mark_dropouts(const scan_setup& setup, std::int32_t frame_index, std::int32_t W,
                          scan_workspace& ws) noexcept {
  rng drop(frame_stream_seed(setup.seed, frame_index, 0xd7));
  const bool frame_dropped =
      setup.dropout.frame_probability > 0.0 && drop.uniform01() < setup.dropout.frame_probability;
  for (std::int32_t x = 0; x < W; ++x) ws.dropped[static_cast<std::size_t>(x)] = frame_dropped ? 1u : 0u;
  if (!frame_dropped && setup.dropout.column_run_probability > 0.0) {
    for (std::int32_t x = 0; x < W;) {
      if (drop.uniform01() < setup.dropout.column_run_probability) {
        const std::int32_t len = drop.uniform_int(1, setup.dropout.max_run_px);
        for (std::int32_t k = x; k < x + len && k < W; ++k) ws.dropped[static_cast<std::size_t>(k)] = 1u;
        x += len;
      } else {
        ++x;
      }
    }
  }
  return frame_dropped;
}

// The stretch s_lo .. s_hi (mm along the line) of the laser line that projects into the W x H
// image plus the blur's `reach`, from a 0.5 mm scan of the reference line Z = 0, and the
// largest image step per mm along it (px_per_mm; 0 when nothing projects).
inline void visible_line_stretch(const scan_frame_context& ctx, const scan_geometry& geo, std::int32_t W,
                                 std::int32_t H, double reach, double& s_lo, double& s_hi,
                                 double& px_per_mm) noexcept {
  s_lo = 1e300;
  s_hi = -1e300;
  px_per_mm = 0.0;
  double pu = 0.0;
  bool have = false;
  for (double s = -600.0; s <= 600.0; s += 0.5) {
    double u = 0.0, v = 0.0;
    const Eigen::Vector3d p = geo.l0 + s * geo.t;
    if (!ctx.project(p, u, v)) { have = false; continue; }
    const bool in_view = u >= -reach - 2.0 && u <= W - 1 + reach + 2.0 && v >= -reach - 2.0 && v <= H - 1 + reach + 2.0;
    if (have && in_view) px_per_mm = std::fmax(px_per_mm, std::fabs(u - pu) / 0.5);
    pu = u;
    have = in_view;
    if (in_view) {
      s_lo = std::fmin(s_lo, s);
      s_hi = std::fmax(s_hi, s);
    }
  }
}

// Step 1, sampling: the line from s_lo - 2 mm to s_hi + 2 mm in base samples
// sample_spacing_px apart, refined at jumps and state changes, into ws.samples; the base
// samples' counts into fi. Returns the number of samples.
inline std::int32_t sample_laser_line(const scan_frame_context& ctx, const scan_setup& setup, std::int32_t W,
                                      double s_lo, double s_hi, double px_per_mm, scan_workspace& ws,
                                      scan_frame_info& fi) noexcept {
  s_lo -= 2.0;
  s_hi += 2.0;
  double ds = setup.sample_spacing_px / px_per_mm;
  std::int32_t base = static_cast<std::int32_t>(std::ceil((s_hi - s_lo) / ds)) + 1;
  if (base > max_scan_samples / 2) {
    base = max_scan_samples / 2;
    ds = (s_hi - s_lo) / (base - 1);
  }
  sample_refiner ref{&ctx, ws.samples.data(), max_scan_samples};
  scan_sample prev = ctx.sample(s_lo);
  ref.emit(prev);
  for (std::int32_t k = 1; k < base; ++k) {
    const scan_sample cur = ctx.sample(s_lo + k * ds);
    ref.reserve = base - k;
    ref.refine(prev, cur, 0);
    ref.emit(cur);
    const bool inside = cur.code != 0 && cur.u >= 0.0f && cur.u <= static_cast<float>(W - 1);
    if (inside) {
      ++fi.samples;
      if ((cur.code & 3) == 3) ++fi.seen;
      else if ((cur.code & 1) == 0) ++fi.shadowed;
      else ++fi.occluded;
      if (cur.feature >= 0) {
        ++fi.on_feature;
        if ((cur.code & 3) != 3) ++fi.on_feature_lost;
      }
    }
    prev = cur;
  }
  fi.sample_capacity_reached = ref.full;
  return ref.count;
}

// The ground truth of the W columns: crossings of each column's centre line by the n samples'
// stripe and reflection curves, refined on the exact geometry; the column counts into fi.
inline void column_truth(const scan_frame_context& ctx, const scan_sample* smp, std::int32_t n, std::int32_t W,
                         const scan_workspace& ws, scan_column_truth* truth, scan_frame_info& fi) noexcept {
  for (std::int32_t x = 0; x < W; ++x) {
    scan_column_truth t;
    t.dropped = ws.dropped[static_cast<std::size_t>(x)] != 0u;
    truth[x] = t;
  }
  for (std::int32_t i = 0; i + 1 < n; ++i) {
    const scan_sample& a = smp[i];
    const scan_sample& b = smp[i + 1];
    if ((a.code & 8) == 0 || (b.code & 8) == 0) continue;
    for (int curve = 0; curve < 2; ++curve) {
      const bool refl = curve == 1;
      if (refl && !(is_reflect(a) && is_reflect(b))) continue;
      const double ua = refl ? a.ru : a.u, ub = refl ? b.ru : b.u;
      if (ua == ub) continue;
      const double lo = std::fmin(ua, ub), hi = std::fmax(ua, ub);
      std::int32_t x0 = static_cast<std::int32_t>(std::ceil(lo));
      std::int32_t x1 = static_cast<std::int32_t>(std::ceil(hi)) - 1;  // x < hi
      x0 = x0 < 0 ? 0 : x0;
      x1 = x1 > W - 1 ? W - 1 : x1;
      for (std::int32_t x = x0; x <= x1; ++x) {
        scan_column_truth& t = truth[x];
        if (t.dropped) continue;
        if (refl) {
          if (t.reflection) continue;
          double v = 0.0;
          Eigen::Vector3d p;
          std::int32_t which = -1;
          if (refine_crossing(ctx, a.s_mm, b.s_mm, x, true, v, p, which)) {
            t.reflection = true;
            t.reflection_v_px = v;
          }
          continue;
        }
        if (is_main(a) && is_main(b)) {
          double v = 0.0;
          Eigen::Vector3d p;
          std::int32_t which = -1;
          if (!refine_crossing(ctx, a.s_mm, b.s_mm, x, false, v, p, which)) continue;
          if (t.crossings < 255u) ++t.crossings;
          if (!t.present || p.z() > t.world_mm[2]) {
            t.present = true;
            t.v_px = v;
            t.feature = static_cast<std::int16_t>(which);
            for (int k = 0; k < 3; ++k) t.world_mm[k] = p[k];
            t.part_mm[0] = p.x();
            t.part_mm[1] = p.y() - ctx.offset_y;
            t.part_mm[2] = p.z();
          }
        } else if ((a.code & 1) == 0 || (b.code & 1) == 0) {
          t.shadowed = true;
        } else {
          t.occluded = true;
        }
      }
    }
  }
  for (std::int32_t x = 0; x < W; ++x) {
    fi.columns_present += truth[x].present ? 1 : 0;
    fi.columns_dropped += truth[x].dropped ? 1 : 0;
    fi.columns_reflection += truth[x].reflection ? 1 : 0;
  }
}

// Per column of W: the window ws.lo .. ws.hi of the n samples whose segments come within
// `reach`, and their v range ws.vmin .. ws.vmax (what step 4 looks at per pixel).
inline void column_sample_windows(const scan_sample* smp, std::int32_t n, std::int32_t W, double reach,
                                  scan_workspace& ws) noexcept {
  for (std::int32_t x = 0; x < W; ++x) {
    ws.lo[static_cast<std::size_t>(x)] = std::numeric_limits<std::int32_t>::max();
    ws.hi[static_cast<std::size_t>(x)] = -1;
    ws.vmin[static_cast<std::size_t>(x)] = std::numeric_limits<float>::max();
    ws.vmax[static_cast<std::size_t>(x)] = -std::numeric_limits<float>::max();
  }
  for (std::int32_t i = 0; i + 1 < n; ++i) {
    const scan_sample& a = smp[i];
    const scan_sample& b = smp[i + 1];
    const bool m = is_main(a) && is_main(b);
    const bool r = is_reflect(a) && is_reflect(b);
    if (!m && !r) continue;
    float ulo = 1e30f, uhi = -1e30f, vlo = 1e30f, vhi = -1e30f;
    if (m) {
      ulo = std::fmin(a.u, b.u); uhi = std::fmax(a.u, b.u);
      vlo = std::fmin(a.v, b.v); vhi = std::fmax(a.v, b.v);
    }
    if (r) {
      ulo = std::fmin(ulo, std::fmin(a.ru, b.ru)); uhi = std::fmax(uhi, std::fmax(a.ru, b.ru));
      vlo = std::fmin(vlo, std::fmin(a.rv, b.rv)); vhi = std::fmax(vhi, std::fmax(a.rv, b.rv));
    }
    double xa = std::floor(ulo - reach), xb = std::ceil(uhi + reach);
    if (xb < 0.0 || xa > W - 1) continue;
    const std::int32_t x0 = xa < 0.0 ? 0 : static_cast<std::int32_t>(xa);
    const std::int32_t x1 = xb > W - 1 ? W - 1 : static_cast<std::int32_t>(xb);
    for (std::int32_t x = x0; x <= x1; ++x) {
      const std::size_t k = static_cast<std::size_t>(x);
      ws.lo[k] = i < ws.lo[k] ? i : ws.lo[k];
      ws.hi[k] = i + 1 > ws.hi[k] ? i + 1 : ws.hi[k];
      ws.vmin[k] = std::fmin(ws.vmin[k], vlo);
      ws.vmax[k] = std::fmax(ws.vmax[k], vhi);
    }
  }
}

// Step 4, the image: row by row (the noise stream runs in row-major order as in
// calib_scene.hpp), the blurred chains of the n samples (stripe gain per feature, the
// reflection at its relative intensity), background and noise, quantised into `out`.
template <typename Pixel>
void render_rows(const scan_setup& setup, const scan_part& part, std::int32_t feature_count, std::int32_t frame_index,
                 const scan_frame_context& ctx, const scan_sample* smp, std::int32_t n, double sig, double reach,
                 const scan_workspace& ws, mutable_image_view<Pixel> out) noexcept {
  const calib_scene& sc = setup.scene;
  const std::int32_t W = sc.width_px;
  const std::int32_t H = sc.height_px;
  const stripe_appearance& look = sc.stripe_look;
  double gain[max_scan_features + 1];
  gain[0] = 1.0;
  for (std::int32_t i = 0; i < feature_count; ++i) gain[i + 1] = part.features[static_cast<std::size_t>(i)].surface_gain;
  const double refl_gain[1] = {setup.reflection.relative_intensity};
  const double inv2s2 = 1.0 / (2.0 * sig * sig);
  const double inv_s = 1.0 / sig;
  const double reach2 = reach * reach;
  rng noise(frame_stream_seed(setup.seed, frame_index, 0x4e));
  for (std::int32_t y = 0; y < H; ++y) {
    Pixel* row = out.row_ptr(y);
    for (std::int32_t x = 0; x < W; ++x) {
      const std::size_t k = static_cast<std::size_t>(x);
      double laser = 0.0;
      if (ws.dropped[k] == 0u && ws.hi[k] >= 0 && y >= ws.vmin[k] - reach && y <= ws.vmax[k] + reach) {
        laser = chains_at<false>(smp, n, ws.lo[k], ws.hi[k], x, y, inv2s2, inv_s, reach2, gain);
        if (ctx.reflect) laser += chains_at<true>(smp, n, ws.lo[k], ws.hi[k], x, y, inv2s2, inv_s, reach2, refl_gain);
        laser *= look.peak_dn;
      }
      double v = look.background_dn + laser;
      if (look.noise_sigma_dn > 0.0) v += look.noise_sigma_dn * noise.normal();
      row[x] = quantise<Pixel>(v, out.bit_depth);
    }
  }
}

}  // namespace detail

/// Renders frame `frame_index` (0 .. frame_count - 1) of the scan of `part` into the top-left
/// scene.width_px x scene.height_px pixels of `out` (std::uint8_t needs bit_depth 8,
/// std::uint16_t takes 8..16, levels scaled by 2^(bits - 8) as in calib_scene.hpp), the truth
/// of every column into truth[0 .. width_px) and, when `info` is not null, the frame's counts.
/// About 8..15 ms for 640 x 480 at -O2 with the ready-made parts (tests/sim/scan_scene_test.cpp
/// prints it).
/// Returns invalid_argument (nothing written) when validate(setup) or validate(part) fails, the
/// frame index is out of range, `out` is too small, null or of the wrong depth, truth is null
/// or truth_capacity < width_px, or the emitter or the camera is not above the part's surface.
template <typename Pixel>
status render_scan_frame(const scan_setup& setup, const scan_part& part, std::int32_t frame_index,
                         mutable_image_view<Pixel> out, scan_column_truth* truth, std::size_t truth_capacity,
                         scan_workspace& ws, scan_frame_info* info = nullptr) noexcept {
  static_assert(is_pixel<Pixel>::value, "render_scan_frame renders std::uint8_t or std::uint16_t images.");
  if (validate(setup) != status::ok || validate(part) != status::ok) return status::invalid_argument;
  const calib_scene& sc = setup.scene;
  if (frame_index < 0 || frame_index >= setup.frame_count) return status::invalid_argument;
  if (!detail::out_fits(sc, out)) return status::invalid_argument;
  if (truth == nullptr || truth_capacity < static_cast<std::size_t>(sc.width_px)) return status::invalid_argument;

  detail::part_geometry pg;
  detail::make_part_geometry(part, pg);
  const detail::scan_geometry geo = detail::make_scan_geometry(setup);
  detail::scan_frame_context ctx{&pg, &geo, &sc, frame_offset_y_mm(setup, frame_index), setup.march_step_mm,
                                 setup.reflection.enabled && setup.reflection.relative_intensity > 0.0};
  for (std::int32_t i = 0; i < pg.count; ++i) ctx.part_transparent[i] = part.features[static_cast<std::size_t>(i)].transparent;
  {
    // The emitter and the camera must look down on the part.
    const double top = ctx.substrate_world(geo.l0.x(), geo.l0.y()) + pg.max_height + 1.0;
    if (!(geo.emitter.z() > top) || !(geo.camera.z() > top)) return status::invalid_argument;
  }

  const std::int32_t W = sc.width_px;
  const double sig = std::sqrt(sc.stripe_look.sigma_px * sc.stripe_look.sigma_px + 1.0 / 12.0);
  const double reach = 5.0 * sig + 1.0;

  scan_frame_info fi;
  fi.part_y_mm = frame_part_y_mm(setup, frame_index);
  fi.offset_y_mm = ctx.offset_y;
  fi.frame_dropped = detail::mark_dropouts(setup, frame_index, W, ws);

  double s_lo = 0.0, s_hi = 0.0, px_per_mm = 0.0;
  detail::visible_line_stretch(ctx, geo, W, sc.height_px, reach, s_lo, s_hi, px_per_mm);
  std::int32_t n = 0;
  if (!fi.frame_dropped && s_lo <= s_hi && px_per_mm > 0.0)
    n = detail::sample_laser_line(ctx, setup, W, s_lo, s_hi, px_per_mm, ws, fi);
  fi.total_samples = n;
  const scan_sample* smp = ws.samples.data();

  detail::column_truth(ctx, smp, n, W, ws, truth, fi);
  detail::column_sample_windows(smp, n, W, reach, ws);
  detail::render_rows(setup, part, pg.count, frame_index, ctx, smp, n, sig, reach, ws, out);
  if (info != nullptr) *info = fi;
  return status::ok;
}

/// render_scan_frame with its workspace on the stack (about 330 KB of stack).
template <typename Pixel>
status render_scan_frame(const scan_setup& setup, const scan_part& part, std::int32_t frame_index,
                         mutable_image_view<Pixel> out, scan_column_truth* truth, std::size_t truth_capacity,
                         scan_frame_info* info = nullptr) noexcept {
  scan_workspace ws;
  return render_scan_frame(setup, part, frame_index, out, truth, truth_capacity, ws, info);
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_SCAN_SCENE_HPP
