// ridgeline: the calibration scene's images (sim/calib_scene.hpp): board images (light on,
// laser off) and laser images (laser on, light off), in a free pose or at a lifting step, with
// their ground truth. How they are drawn: calib_scene.hpp's header comment.
#ifndef RIDGELINE_SIM_CALIB_RENDER_HPP
#define RIDGELINE_SIM_CALIB_RENDER_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline::sim {

/// Renders a board image (light on, laser off) of the board in pose `board_to_camera` into the
/// top-left s.width_px x s.height_px pixels of `out`, and the truth of every dot into
/// truth[r * cols + c] (rows * cols entries). Dots in `hidden` (may be null) are not drawn.
/// Pixel std::uint8_t needs out.bit_depth 8; std::uint16_t takes 8..16 (levels scale by
/// 2^(bits - 8)). `seed` selects the noise. About 30 ms for 640 x 480 at -O2 (only pixels in
/// the dots' image boxes are traced back to the board; ~20 KB of stack for those boxes).
/// Returns invalid_argument (nothing written) when validate(s) fails, `out` is too small or
/// has the wrong depth, or truth_count < rows * cols.
template <typename Pixel>
status render_board_image(const calib_scene& s, const calib::pose& board_to_camera, std::uint64_t seed,
                          mutable_image_view<Pixel> out, dot_truth* truth, std::size_t truth_count,
                          const dot_mask* hidden = nullptr) noexcept {
  static_assert(is_pixel<Pixel>::value, "render_board_image renders std::uint8_t or std::uint16_t images.");
  if (!detail::out_fits(s, out)) return status::invalid_argument;
  const status gt = board_ground_truth(s, board_to_camera, truth, truth_count, hidden);
  if (gt != status::ok) return gt;

  const board_appearance& look = s.board_look;
  const detail::board_view view = detail::make_view(s, board_to_camera);
  const double sigma = look.blur_sigma_px;
  // Beyond 5 sigma + 1 px from an outline a pixel is exactly paper or dot (Phi(-5) * 190 DN is
  // 6e-5 DN).
  const double reach_px = 5.0 * sigma + 1.0;
  const double reach_mm = reach_px * view.max_mm_per_px(s.width_px, s.height_px);
  const double radius = 0.5 * s.board.dot_diameter_mm;
  const double pitch = s.board.pitch_mm;
  const std::int32_t ns = look.supersample;
  rng noise(seed);

  // Image boxes of the dots (outline widened by reach + 1 px): only pixels inside one are
  // traced back to the board; a dot whose outline does not project gets the whole image.
  const std::int32_t ndots = s.board.rows * s.board.cols;
  std::int32_t box[max_scene_dots][4];
  for (std::int32_t i = 0; i < ndots; ++i) {
    double lo_u = 1e300, hi_u = -1e300, lo_v = 1e300, hi_v = -1e300;
    bool ok = true;
    for (int k = 0; k < 32 && ok; ++k) {
      const double a = 6.283185307179586477 * k / 32.0;
      const Eigen::Vector3d q((i % s.board.cols) * pitch + radius * std::cos(a),
                              (i / s.board.cols) * pitch + radius * std::sin(a), 0.0);
      double u = 0.0, v = 0.0;
      ok = project_camera_point(s.camera, apply(board_to_camera, q), u, v);
      lo_u = u < lo_u ? u : lo_u;
      hi_u = u > hi_u ? u : hi_u;
      lo_v = v < lo_v ? v : lo_v;
      hi_v = v > hi_v ? v : hi_v;
    }
    const double m = reach_px + 1.0;
    const bool whole = !ok || !(hi_u - lo_u < 4.0 * s.width_px) || !(hi_v - lo_v < 4.0 * s.height_px);
    auto clampi = [](double v, std::int32_t n) noexcept {
      return v < -1.0 ? -1 : (v > n ? n : static_cast<std::int32_t>(std::floor(v)));
    };
    box[i][0] = whole ? 0 : clampi(lo_u - m, s.width_px);
    box[i][1] = whole ? s.width_px : clampi(hi_u + m + 1.0, s.width_px);
    box[i][2] = whole ? 0 : clampi(lo_v - m, s.height_px);
    box[i][3] = whole ? s.height_px : clampi(hi_v + m + 1.0, s.height_px);
  }
  std::int32_t active[max_scene_dots];

  for (std::int32_t y = 0; y < s.height_px; ++y) {
    Pixel* row = out.row_ptr(y);
    std::int32_t nactive = 0;
    for (std::int32_t i = 0; i < ndots; ++i)
      if (y >= box[i][2] && y <= box[i][3]) active[nactive++] = i;
    for (std::int32_t x = 0; x < s.width_px; ++x) {
      double coverage = 0.0;
      bool near = false;
      for (std::int32_t k = 0; k < nactive && !near; ++k)
        near = x >= box[active[k]][0] && x <= box[active[k]][1];
      Eigen::Vector2d b;
      if (near && view.board_point(x, y, b)) {
        // The (up to) four dots around the board point: only they can reach it.
        const double gc = std::floor(b.x() / pitch);
        const double gr = std::floor(b.y() / pitch);
        bool have_j = false;
        Eigen::Matrix2d j = Eigen::Matrix2d::Zero();
        for (int dr = 0; dr <= 1; ++dr)
          for (int dc = 0; dc <= 1; ++dc) {
            const double rr = gr + dr;
            const double cc = gc + dc;
            if (rr < 0.0 || cc < 0.0 || rr >= s.board.rows || cc >= s.board.cols) continue;
            const std::int32_t index = static_cast<std::int32_t>(rr) * s.board.cols + static_cast<std::int32_t>(cc);
            if (hidden != nullptr && hidden->hidden(index)) continue;
            const Eigen::Vector2d centre(cc * pitch, rr * pitch);
            const Eigen::Vector2d off = b - centre;
            const double dist = off.norm();
            if (dist > radius + reach_mm) continue;
            if (!have_j) {
              if (!view.jacobian(x, y, b, j)) continue;
              have_j = true;
            }
            // Signed outline distance in px at the pixel centre, and its image gradient.
            const Eigen::Vector2d radial = dist > 1e-12 ? Eigen::Vector2d(off / dist) : Eigen::Vector2d(1.0, 0.0);
            const Eigen::Vector2d g = j.transpose() * radial;  // mm per px along u, v
            const double gn = g.norm();
            if (!(gn > 1e-12)) continue;
            const double d_centre_px = (dist - radius) / gn;
            if (d_centre_px > reach_px) continue;
            if (d_centre_px < -reach_px) {
              coverage += 1.0;
              continue;
            }
            double acc = 0.0;
            for (std::int32_t sy = 0; sy < ns; ++sy)
              for (std::int32_t sx = 0; sx < ns; ++sx) {
                const Eigen::Vector2d delta((sx + 0.5) / ns - 0.5, (sy + 0.5) / ns - 0.5);
                const Eigen::Vector2d q = off + j * delta;
                const double d_px = (q.norm() - radius) / gn;
                acc += sigma > 0.0 ? detail::phi(-d_px / sigma) : (d_px < 0.0 ? 1.0 : 0.0);
              }
            coverage += acc / (ns * ns);
          }
      }
      coverage = coverage > 1.0 ? 1.0 : coverage;
      const double gain = light_gain(look.light, s.width_px, s.height_px, x, y);
      double v = gain * (look.paper_dn + (look.dot_dn - look.paper_dn) * coverage);
      if (look.noise_sigma_dn > 0.0) v += look.noise_sigma_dn * noise.normal();
      row[x] = detail::quantise<Pixel>(v, out.bit_depth);
    }
  }
  return status::ok;
}

/// Renders a laser image (laser on, light off): the line where `laser_in_camera` meets the
/// board plane of pose `board_to_camera`, into the top-left s.width_px x s.height_px pixels of
/// `out`, and per image column u the truth truth[u] (s.width_px entries; point_mm in the board
/// frame). Output depths as render_board_image. About 20 ms for 640 x 480 at -O2.
/// Returns invalid_argument (nothing written) when validate(s) fails, `out` is too small or
/// has the wrong depth, truth_count < s.width_px, or the laser plane is parallel to the board.
template <typename Pixel>
status render_laser_image(const calib_scene& s, const calib::pose& board_to_camera,
                          const calib::plane& laser_in_camera_frame, std::uint64_t seed,
                          mutable_image_view<Pixel> out, stripe_truth* truth,
                          std::size_t truth_count) noexcept {
  static_assert(is_pixel<Pixel>::value, "render_laser_image renders std::uint8_t or std::uint16_t images.");
  if (validate(s) != status::ok || !detail::out_fits(s, out)) return status::invalid_argument;
  if (truth == nullptr || truth_count < static_cast<std::size_t>(s.width_px)) return status::invalid_argument;
  const detail::board_view view = detail::make_view(s, board_to_camera);
  const Eigen::Vector3d nl = laser_in_camera_frame.n;
  const double nn = nl.norm();
  if (!(nn > 0.0)) return status::invalid_argument;
  const Eigen::Vector3d nb = view.plane.n;
  // Gradient of the laser plane's function within the board plane: s(X) is then the signed
  // distance (mm) of a board point from the line.
  const double g_mm = (nl - nl.dot(nb) * nb).norm();
  if (!(g_mm > 1e-9 * nn)) return status::invalid_argument;
  auto line_distance = [&](double u, double v, double& sd, Eigen::Vector3d* xc) noexcept {
    Eigen::Vector2d b;
    Eigen::Vector3d p;
    if (!view.board_point(u, v, b, &p)) return false;
    sd = (nl.dot(p) - laser_in_camera_frame.d_mm) / g_mm;
    if (xc != nullptr) *xc = p;
    return true;
  };

  // Truth per column: the root of s(u, v) = 0 in v (one sign change per column for a line),
  // bracketed on a 4-row grid and refined by bisection to 1e-12 px.
  for (std::int32_t x = 0; x < s.width_px; ++x) {
    stripe_truth t;
    double prev = 0.0;
    bool have_prev = false;
    for (std::int32_t y = -4; y <= s.height_px + 3; y += 4) {
      double sd = 0.0;
      if (!line_distance(x, y, sd, nullptr)) { have_prev = false; continue; }
      if (have_prev && ((prev <= 0.0) != (sd <= 0.0))) {
        double lo = y - 4.0;
        double hi = y;
        double slo = prev;
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          double sm = 0.0;
          if (!line_distance(x, mid, sm, nullptr)) break;
          if ((sm <= 0.0) == (slo <= 0.0)) { lo = mid; slo = sm; } else { hi = mid; }
        }
        const double v0 = 0.5 * (lo + hi);
        Eigen::Vector3d xc;
        double sm = 0.0;
        if (v0 >= 0.0 && v0 <= s.height_px - 1.0 && line_distance(x, v0, sm, &xc)) {
          const Eigen::Vector3d pb = apply_inverse(board_to_camera, xc);
          t.present = true;
          t.v_px = v0;
          for (int k = 0; k < 3; ++k) {
            t.point_mm[k] = pb[k];
            t.camera_mm[k] = xc[k];
          }
        }
        break;
      }
      prev = sd;
      have_prev = true;
    }
    truth[x] = t;
  }

  const stripe_appearance& look = s.stripe_look;
  const double sigma = look.sigma_px;
  const double reach_mm = (5.5 * sigma + 1.0) * view.max_mm_per_px(s.width_px, s.height_px);
  const std::int32_t ns = look.supersample;
  rng noise(seed);
  for (std::int32_t y = 0; y < s.height_px; ++y) {
    Pixel* row = out.row_ptr(y);
    for (std::int32_t x = 0; x < s.width_px; ++x) {
      double laser = 0.0;
      double sd = 0.0;
      // Where the column's truth is known, only a band around it can be lit.
      bool near = true;
      if (truth[x].present) {
        const std::int32_t xa = x > 0 ? x - 1 : x;
        const std::int32_t xb = x + 1 < s.width_px ? x + 1 : x;
        if (truth[xa].present && truth[xb].present && xb > xa) {
          const double slope = (truth[xb].v_px - truth[xa].v_px) / (xb - xa);
          const double band = (5.5 * sigma + 2.0) * std::sqrt(1.0 + slope * slope) + 2.0;
          near = std::fabs(y - truth[x].v_px) <= band;
        }
      }
      if (near && line_distance(x, y, sd, nullptr) && std::fabs(sd) <= reach_mm) {
        double a = 0.0;
        double c = 0.0;
        if (line_distance(x + 0.25, y, a, nullptr) && line_distance(x, y + 0.25, c, nullptr)) {
          const Eigen::Vector2d g(4.0 * (a - sd), 4.0 * (c - sd));  // mm per px
          const double gn = g.norm();
          if (gn > 1e-12) {
            double acc = 0.0;
            for (std::int32_t sy = 0; sy < ns; ++sy)
              for (std::int32_t sx = 0; sx < ns; ++sx) {
                const Eigen::Vector2d delta((sx + 0.5) / ns - 0.5, (sy + 0.5) / ns - 0.5);
                const double d_px = (sd + g.dot(delta)) / gn / sigma;
                acc += std::exp(-0.5 * d_px * d_px);
              }
            laser = look.peak_dn * acc / (ns * ns);
          }
        }
      }
      double v = look.background_dn + laser;
      if (look.noise_sigma_dn > 0.0) v += look.noise_sigma_dn * noise.normal();
      row[x] = detail::quantise<Pixel>(v, out.bit_depth);
    }
  }
  return status::ok;
}

/// The board image of lifting step `step` (0 .. lift_steps - 1; the step-0 image also defines
/// the world frame). As render_board_image; invalid_argument for a step out of range.
template <typename Pixel>
status render_lift_board(const calib_scene& s, std::int32_t step, std::uint64_t seed,
                         mutable_image_view<Pixel> out, dot_truth* truth, std::size_t truth_count,
                         const dot_mask* hidden = nullptr) noexcept {
  if (step < 0 || step >= s.lift_steps) return status::invalid_argument;
  return render_board_image(s, lift_board_to_camera(s, step), seed, out, truth, truth_count, hidden);
}

/// The laser image of lifting step `step`: the line where s.laser_in_world meets the plane
/// Z = z_i. As render_laser_image, but truth point_mm is in the WORLD frame (Z = z_i).
template <typename Pixel>
status render_lift_laser(const calib_scene& s, std::int32_t step, std::uint64_t seed,
                         mutable_image_view<Pixel> out, stripe_truth* truth,
                         std::size_t truth_count) noexcept {
  if (step < 0 || step >= s.lift_steps) return status::invalid_argument;
  const status st = render_laser_image(s, lift_board_to_camera(s, step), laser_in_camera(s), seed,
                                       out, truth, truth_count);
  if (st != status::ok) return st;
  const double offset[3] = {s.board_origin_x_mm, s.board_origin_y_mm, lift_z_mm(s, step)};
  for (std::int32_t x = 0; x < s.width_px; ++x)
    for (int k = 0; k < 3; ++k) truth[x].point_mm[k] += offset[k];
  return status::ok;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_CALIB_RENDER_HPP
