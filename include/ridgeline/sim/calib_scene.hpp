// ridgeline: synthetic calibration sequences with ground truth: a dot-grid board on a lifting
// platform (the automatic method) and a board in free poses (the classic two-step method),
// each with board images (light on, laser off) and laser images (laser on, light off). This
// header holds the scene and its ground truth; the images are drawn by sim/calib_render.hpp,
// the free poses made by sim/calib_poses.hpp.
//
// Geometry follows calib/types.hpp: pixels with centres at integer (u, v); world (platform)
// frame in mm, Z up, Z = 0 the board plane at lifting step 0; dot (row, col) of the board at
// board coordinates (col * pitch, row * pitch, 0); a pose maps its frame to the camera frame.
// On the platform the board frame is the world frame shifted by (board_origin_x_mm,
// board_origin_y_mm, z_i): dot (r, c) is at world (c * pitch + origin_x, r * pitch + origin_y, z_i).
//
// Board images: DARK dots on a BRIGHT board (board_appearance::dot_dn < paper_dn; swap the two
// levels for bright dots). Each pixel is the mean of supersample x supersample samples over
// its footprint; at each sample the dot coverage is the Gaussian-blurred edge
// Phi(-d / blur_sigma_px), d the signed image distance (px) to the projected dot outline
// (outside > 0), computed exactly through the distorted camera at the pixel and linearised
// within the pixel. This is a Gaussian blur of the edge that treats the outline as locally
// straight (the outline's radius, ~15 px in the default scene, is >> blur), so no scratch image
// is needed. Grey level = gain(u, v) * (paper + (dot - paper) * coverage) + noise, where gain
// is the smooth uneven-light field (vignetting times a linear gradient).
// The board and platform surfaces are unbounded planes (the white surface fills the view).
//
// Laser images: the line where the laser plane meets the board plane, through the distorted
// camera, rendered as a Gaussian ridge peak * exp(-d^2 / (2 sigma^2)) across the line (d the
// image distance to the line, px, supersampled like the dots) on a dark background, plus noise.
//
// Ground truth of a dot: the PROJECTED CENTRE (the circle's centre mapped through the pose and
// the distorted camera), which is what a calibration solver must match. Under perspective and
// distortion it is not the centre of the projected outline: dot_truth also gives the area
// centroid of the projected outline (what a grey-level centroid measures). In the default
// scene the two differ by up to 0.072 px at 640 x 480 and 0.145 px at 1280 x 1024 (the
// difference scales with the dot's image size; tests/sim/calib_scene_test.cpp measures it), so
// a solver fed with blob centroids carries that bias unless it models it.
//
// Everything is rendered into caller-owned views; no heap. Reproducibility is as in
// stripe_frame.hpp: bit-identical on one platform and build, rare 1 DN differences across
// C libraries.
#ifndef RIDGELINE_SIM_CALIB_SCENE_HPP
#define RIDGELINE_SIM_CALIB_SCENE_HPP

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <Eigen/Core>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"

namespace ridgeline::sim {

/// The smooth gain field of uneven illumination, unitless, 1 at the image centre:
///   gain = (1 - vignetting * rho^2) * (1 + gradient_u * un + gradient_v * vn)
/// with un, vn in [-1, 1] from the left/top to the right/bottom edge and rho the distance from
/// the image centre over the half diagonal (1 at the corners).
struct light_field {
  double vignetting = 0.2;   ///< relative gain loss at the corners, in [0, 1)
  double gradient_u = 0.15;  ///< relative gain change from the centre to the right edge
  double gradient_v = 0.1;   ///< relative gain change from the centre to the bottom edge
};

/// The gain of `lf` at pixel (u, v) of a width x height image.
inline double light_gain(const light_field& lf, std::int32_t width_px, std::int32_t height_px,
                         double u_px, double v_px) noexcept {
  const double hu = 0.5 * (width_px - 1);
  const double hv = 0.5 * (height_px - 1);
  const double un = hu > 0.0 ? (u_px - hu) / hu : 0.0;
  const double vn = hv > 0.0 ? (v_px - hv) / hv : 0.0;
  const double rho2 = 0.5 * (un * un + vn * vn);
  return (1.0 - lf.vignetting * rho2) * (1.0 + lf.gradient_u * un + lf.gradient_v * vn);
}

/// How a board image looks. Grey levels in 8-bit DN (scaled by 2^(bits - 8) for deeper pixels).
struct board_appearance {
  double paper_dn = 190.0;        ///< board surface at gain 1
  double dot_dn = 35.0;           ///< dot surface at gain 1 (below paper: dark dots, the default)
  double blur_sigma_px = 0.7;     ///< Gaussian blur of the edges, px, >= 0 (0: sharp edges)
  /// Samples per pixel along each axis, 1..8. With blur >= 0.5 px the blurred edge is smooth
  /// and 3 is as accurate as 8 (noise-free centroids agree to 0.005 px); sharp edges (blur 0)
  /// need 8 (4 leaves ~0.01 px of aliasing in the centroids).
  std::int32_t supersample = 3;
  double noise_sigma_dn = 2.0;    ///< additive Gaussian noise, DN, >= 0
  light_field light{};            ///< uneven illumination
};

/// How a laser image looks (grey levels as in board_appearance).
struct stripe_appearance {
  double peak_dn = 180.0;         ///< ridge height, DN
  double sigma_px = 1.5;          ///< Gaussian std across the line in the image, px, > 0
  double background_dn = 6.0;     ///< dark background (ambient light off)
  std::int32_t supersample = 3;   ///< samples per pixel along each axis, 1..8
  double noise_sigma_dn = 2.0;    ///< additive Gaussian noise, DN, >= 0
};

/// A calibration scene. Start from default_calib_scene() and change what a test needs.
struct calib_scene {
  std::int32_t width_px = 640;
  std::int32_t height_px = 480;
  calib::camera_intrinsics camera{};
  calib::pose world_to_camera{};          ///< the camera above the platform
  calib::dot_grid_board board{};
  double board_origin_x_mm = 0.0;         ///< world X of dot (0, 0) on the platform
  double board_origin_y_mm = 0.0;         ///< world Y of dot (0, 0) on the platform
  calib::plane laser_in_world{};          ///< the laser plane n . X = d in the WORLD frame
  std::int32_t lift_steps = 8;            ///< platform positions 0 .. lift_steps - 1
  double lift_step_mm = 2.0;              ///< z_i = i * lift_step_mm
  board_appearance board_look{};
  stripe_appearance stripe_look{};
};

/// The pose of a camera at `eye` (world, mm) looking at `target`, with its x axis along world
/// +X projected perpendicular to the viewing direction (so board columns run along +u and,
/// seen from above, board rows run up the image: world +Y maps to -v). The viewing direction
/// must not be parallel to world X.
inline calib::pose look_at_pose(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) noexcept {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z.x() * z;
  x.normalize();
  const Eigen::Vector3d y(z.y() * x.z() - z.z() * x.y(), z.z() * x.x() - z.x() * x.z(),
                          z.x() * x.y() - z.y() * x.x());  // z cross x
  calib::pose p;
  p.R.row(0) = x.transpose();
  p.R.row(1) = y.transpose();
  p.R.row(2) = z.transpose();
  p.t_mm = -(p.R * eye);
  return p;
}

/// The default scene, a small laser profiler: camera 150 mm above the platform looking down at
/// 30 degrees from vertical towards +Y, fx = fy = 1200 px per 640 px of width (the same field of
/// view at any size; 1280 x 1024 works too), k1 = -0.1, k2 = 0.05, p1 = 1e-3, p2 = 5e-4;
/// 9 x 7 dots, pitch 7 mm, diameter 3.5 mm (it fills about two thirds of the view), dot (0, 0)
/// at world (10, 10); a vertical laser plane Y = 34.5 mm (between dot rows 3 and 4) whose line
/// runs along +u; 8 lifting steps of 2 mm. Every dot is inside the image at every step.
inline calib_scene default_calib_scene(std::int32_t width_px = 640, std::int32_t height_px = 480) noexcept {
  calib_scene s;
  s.width_px = width_px;
  s.height_px = height_px;
  const double scale = width_px / 640.0;
  s.camera.fx_px = 1200.0 * scale;
  s.camera.fy_px = 1200.0 * scale;
  s.camera.cx_px = 0.5 * (width_px - 1) + 3.0 * scale;
  s.camera.cy_px = 0.5 * (height_px - 1) - 2.0 * scale;
  s.camera.k1 = -0.1;
  s.camera.k2 = 0.05;
  s.camera.k3 = 0.0;
  s.camera.p1 = 1e-3;
  s.camera.p2 = 5e-4;
  s.board.rows = 7;
  s.board.cols = 9;
  s.board.pitch_mm = 7.0;
  s.board.dot_diameter_mm = 3.5;
  s.board_origin_x_mm = 10.0;
  s.board_origin_y_mm = 10.0;
  const double cx_w = s.board_origin_x_mm + 0.5 * (s.board.cols - 1) * s.board.pitch_mm;
  const double cy_w = s.board_origin_y_mm + 0.5 * (s.board.rows - 1) * s.board.pitch_mm;
  const double tilt = 30.0 * 3.14159265358979323846 / 180.0;
  const double height_mm = 150.0;
  const double mid_z = 7.0;  // aim at the middle of the lift range
  const double dist = (height_mm - mid_z) / std::cos(tilt);
  const Eigen::Vector3d target(cx_w, cy_w, mid_z);
  const Eigen::Vector3d eye(cx_w, cy_w - dist * std::sin(tilt), height_mm);
  s.world_to_camera = look_at_pose(eye, target);
  s.laser_in_world.n = Eigen::Vector3d(0.0, 1.0, 0.0);
  s.laser_in_world.d_mm = cy_w + 0.5 * s.board.pitch_mm;
  s.lift_steps = 8;
  s.lift_step_mm = 2.0;
  return s;
}

/// A line-rate profiler's view: the scene of default_calib_scene(width_px, 3/4 width_px) (the
/// same field of view, finer pixels) read through a window of height_px full-width rows (a
/// region of interest, as profilers read at kHz rates: 1280 x 256 at 10 kHz). The window is
/// placed on the rows where the laser line falls on the platform's middle (world X at the board
/// centre) between Z = -2 mm and Z = +6 mm, centred on them, inside the full image; the camera's
/// cy_px moves with the window (cy_px of the window = cy_px of the full image - first row).
/// height_px larger than the full image keeps the full image.
inline calib_scene roi_calib_scene(std::int32_t width_px, std::int32_t height_px) noexcept {
  const std::int32_t full_h = width_px * 3 / 4;
  calib_scene s = default_calib_scene(width_px, full_h);
  if (height_px >= full_h || height_px <= 0) return s;
  const double x_mm = s.board_origin_x_mm + 0.5 * (s.board.cols - 1) * s.board.pitch_mm;
  // The laser plane n . X = d meets X = x_mm, Z = z at Y = (d - n_x x - n_z z) / n_y.
  const Eigen::Vector3d& n = s.laser_in_world.n;
  double v_lo = 1e300, v_hi = -1e300;
  for (double z_mm = -2.0; z_mm <= 6.0; z_mm += 1.0) {
    const double y_mm = (s.laser_in_world.d_mm - n.x() * x_mm - n.z() * z_mm) / n.y();
    double u_px = 0.0, v_px = 0.0;
    if (!project_camera_point(s.camera, apply(s.world_to_camera, Eigen::Vector3d(x_mm, y_mm, z_mm)), u_px, v_px))
      continue;
    v_lo = v_px < v_lo ? v_px : v_lo;
    v_hi = v_px > v_hi ? v_px : v_hi;
  }
  double top = std::floor(0.5 * (v_lo + v_hi) - 0.5 * height_px);
  if (!(top >= 0.0)) top = 0.0;
  if (top > full_h - height_px) top = full_h - height_px;
  s.camera.cy_px -= top;
  s.height_px = height_px;
  return s;
}

/// The largest board the simulator draws (rows * cols), and the capacity of dot_mask.
inline constexpr std::int32_t max_scene_dots = 1024;

/// Checks a scene: sizes 1..8192 px, positive focal lengths, a board of 1..max_scene_dots dots
/// with 0 < diameter < pitch, a unit laser normal, finite levels, blur >= 0, stripe sigma > 0,
/// supersampling 1..8, noise >= 0, lift_steps >= 1. status::ok or status::invalid_argument.
inline status validate(const calib_scene& s) noexcept {
  if (s.width_px < 1 || s.height_px < 1 || s.width_px > 8192 || s.height_px > 8192)
    return status::invalid_argument;
  if (!(s.camera.fx_px > 0.0) || !(s.camera.fy_px > 0.0)) return status::invalid_argument;
  if (s.board.rows < 1 || s.board.cols < 1 || s.board.rows * s.board.cols > max_scene_dots)
    return status::invalid_argument;
  if (!(s.board.pitch_mm > 0.0) || !(s.board.dot_diameter_mm > 0.0) ||
      !(s.board.dot_diameter_mm < s.board.pitch_mm))
    return status::invalid_argument;
  if (!(std::fabs(s.laser_in_world.n.norm() - 1.0) < 1e-9)) return status::invalid_argument;
  const board_appearance& b = s.board_look;
  const stripe_appearance& l = s.stripe_look;
  const double values[] = {b.paper_dn, b.dot_dn, b.blur_sigma_px, b.noise_sigma_dn, l.peak_dn,
                           l.sigma_px, l.background_dn, l.noise_sigma_dn, s.lift_step_mm,
                           s.board_origin_x_mm, s.board_origin_y_mm, s.laser_in_world.d_mm,
                           b.light.vignetting, b.light.gradient_u, b.light.gradient_v};
  for (double v : values)
    if (!std::isfinite(v)) return status::invalid_argument;
  if (b.blur_sigma_px < 0.0 || b.noise_sigma_dn < 0.0 || !(l.sigma_px > 0.0) || l.noise_sigma_dn < 0.0)
    return status::invalid_argument;
  if (b.supersample < 1 || b.supersample > 8 || l.supersample < 1 || l.supersample > 8)
    return status::invalid_argument;
  if (s.lift_steps < 1) return status::invalid_argument;
  return status::ok;
}

/// Dots left out of a board image (to test detection with missing dots), by index
/// row * cols + col, up to max_scene_dots.
struct dot_mask {
  std::array<std::uint64_t, max_scene_dots / 64> bits{};
  constexpr void hide(std::int32_t index) noexcept {
    if (index >= 0 && index < max_scene_dots)
      bits[static_cast<std::size_t>(index) / 64u] |= std::uint64_t{1} << (index % 64);
  }
  constexpr bool hidden(std::int32_t index) const noexcept {
    return index >= 0 && index < max_scene_dots &&
           ((bits[static_cast<std::size_t>(index) / 64u] >> (index % 64)) & 1u) != 0u;
  }
};

/// The ground truth of one dot of a board image.
struct dot_truth {
  std::int16_t row = 0;
  std::int16_t col = 0;
  double u_px = 0.0;       ///< projected centre of the dot (what a solver must match), px
  double v_px = 0.0;
  double area_u_px = 0.0;  ///< area centroid of the projected (distorted) outline, px
  double area_v_px = 0.0;
  bool rendered = false;   ///< false when masked out (or behind the camera)
  bool inside = false;     ///< the whole outline, widened by 1 px + 3 blur sigma, is in the image
};

/// The ground truth of one image column of a laser image.
struct stripe_truth {
  bool present = false;    ///< the line crosses this column inside the image
  double v_px = 0.0;       ///< image row of the stripe centre (where the laser plane meets the board)
  double point_mm[3] = {0.0, 0.0, 0.0};   ///< that point in the world frame (lifting sequence) or
                                          ///< the board frame (free poses), mm
  double camera_mm[3] = {0.0, 0.0, 0.0};  ///< the same point in the camera frame, mm
};

/// World Z of the board at lifting step `step`, mm.
inline double lift_z_mm(const calib_scene& s, std::int32_t step) noexcept {
  return step * s.lift_step_mm;
}

/// The board-to-camera pose at lifting step `step`.
inline calib::pose lift_board_to_camera(const calib_scene& s, std::int32_t step) noexcept {
  calib::pose board_to_world;
  board_to_world.t_mm = Eigen::Vector3d(s.board_origin_x_mm, s.board_origin_y_mm, lift_z_mm(s, step));
  return compose(board_to_world, s.world_to_camera);
}

/// The laser plane of the scene in the camera frame (fixed: the laser is mounted on the camera).
inline calib::plane laser_in_camera(const calib_scene& s) noexcept {
  return transform_plane(s.world_to_camera, s.laser_in_world);
}

namespace detail {

// The mapping between the image and the board plane for one board pose.
struct board_view {
  const calib::camera_intrinsics* cam;
  calib::pose pose;      // board -> camera
  calib::plane plane;    // board face in the camera frame

  // Board coordinates (mm) of the point seen at pixel (u, v); false when the ray misses.
  bool board_point(double u, double v, Eigen::Vector2d& b, Eigen::Vector3d* xc_out = nullptr) const noexcept {
    Eigen::Vector3d ray;
    Eigen::Vector3d xc;
    if (!pixel_ray(*cam, u, v, ray) || !intersect_ray_plane(ray, plane, xc)) return false;
    const Eigen::Vector3d xb = apply_inverse(pose, xc);
    b = Eigen::Vector2d(xb.x(), xb.y());
    if (xc_out != nullptr) *xc_out = xc;
    return true;
  }
  // d(board)/d(u, v) at a pixel whose board point is p0, by forward differences of 1/4 px
  // (the mapping is smooth: the error, ~1e-5 relative, is far below anything measured).
  bool jacobian(double u, double v, const Eigen::Vector2d& p0, Eigen::Matrix2d& j) const noexcept {
    Eigen::Vector2d a;
    Eigen::Vector2d c;
    if (!board_point(u + 0.25, v, a) || !board_point(u, v + 0.25, c)) return false;
    j.col(0) = 4.0 * (a - p0);
    j.col(1) = 4.0 * (c - p0);
    return true;
  }
  bool jacobian(double u, double v, Eigen::Matrix2d& j) const noexcept {
    Eigen::Vector2d p0;
    return board_point(u, v, p0) && jacobian(u, v, p0, j);
  }
  // A bound on the mm per px along any direction (the Jacobian's Frobenius norm, which is at
  // least its spectral norm), over 5 x 5 samples of the image, times 1.25 for the parts between.
  double max_mm_per_px(std::int32_t w, std::int32_t h) const noexcept {
    double m = 0.0;
    for (int i = 0; i < 5; ++i)
      for (int k = 0; k < 5; ++k) {
        Eigen::Matrix2d j;
        if (!jacobian((w - 1) * i / 4.0, (h - 1) * k / 4.0, j)) continue;
        const double s = j.norm();
        m = s > m ? s : m;
      }
    return 1.25 * m;
  }
};

inline board_view make_view(const calib_scene& s, const calib::pose& board_to_camera) noexcept {
  return board_view{&s.camera, board_to_camera, board_plane_in_camera(board_to_camera)};
}

// Standard normal cumulative distribution, whether `out` holds the scene's image, and a level
// in 8-bit DN to a pixel of `bit_depth` bits (the board, laser and scan renderers share them).
inline double phi(double x) noexcept { return 0.5 * std::erfc(-x * 0.70710678118654752440); }

template <typename Pixel>
inline bool out_fits(const calib_scene& s, const mutable_image_view<Pixel>& out) noexcept {
  const bool depth_ok = std::is_same<Pixel, std::uint8_t>::value
                            ? (out.bit_depth == 8)
                            : (out.bit_depth >= 8 && out.bit_depth <= 16);
  return depth_ok && out.data != nullptr && out.width_px >= s.width_px &&
         out.height_px >= s.height_px && out.stride_px >= out.width_px;
}

template <typename Pixel>
inline Pixel quantise(double v_dn8, int bit_depth) noexcept {
  const double scale = static_cast<double>(1u << (bit_depth - 8));
  const double full = static_cast<double>((1u << bit_depth) - 1u);
  double v = std::floor(v_dn8 * scale + 0.5);
  v = v < 0.0 ? 0.0 : (v > full ? full : v);
  return static_cast<Pixel>(v);
}

// Truth of one dot: projected centre, area centroid of a 256-gon outline, visibility.
inline dot_truth dot_ground_truth(const calib_scene& s, const calib::pose& board_to_camera,
                                  std::int32_t r, std::int32_t c, double margin_px) noexcept {
  dot_truth t;
  t.row = static_cast<std::int16_t>(r);
  t.col = static_cast<std::int16_t>(c);
  const double p = s.board.pitch_mm;
  const Eigen::Vector3d centre(c * p, r * p, 0.0);
  if (!project_camera_point(s.camera, apply(board_to_camera, centre), t.u_px, t.v_px)) return t;
  constexpr int n = 256;
  const double radius = 0.5 * s.board.dot_diameter_mm;
  double area2 = 0.0;
  double cu = 0.0;
  double cv = 0.0;
  bool inside = true;
  double pu = 0.0;
  double pv = 0.0;
  double fu = 0.0;
  double fv = 0.0;
  for (int k = 0; k <= n; ++k) {
    double u = fu;
    double v = fv;
    if (k < n) {
      const double a = 6.283185307179586477 * k / n;
      const Eigen::Vector3d q = centre + radius * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
      if (!project_camera_point(s.camera, apply(board_to_camera, q), u, v)) return t;
      if (u < margin_px || v < margin_px || u > s.width_px - 1 - margin_px ||
          v > s.height_px - 1 - margin_px)
        inside = false;
    }
    if (k == 0) {
      fu = u;
      fv = v;
    } else {
      const double cross = pu * v - u * pv;
      area2 += cross;
      cu += (pu + u) * cross;
      cv += (pv + v) * cross;
    }
    pu = u;
    pv = v;
  }
  if (std::fabs(area2) > 1e-12) {
    t.area_u_px = cu / (3.0 * area2);
    t.area_v_px = cv / (3.0 * area2);
  }
  t.rendered = true;
  t.inside = inside;
  return t;
}

}  // namespace detail

/// The ground truth of every dot for a board pose, without rendering: truth[r * cols + c] for
/// rows * cols entries. `hidden` (may be null) marks dots as not rendered. Returns
/// invalid_argument (nothing written) when validate(s) fails or truth_count < rows * cols.
inline status board_ground_truth(const calib_scene& s, const calib::pose& board_to_camera,
                                 dot_truth* truth, std::size_t truth_count,
                                 const dot_mask* hidden = nullptr) noexcept {
  if (validate(s) != status::ok) return status::invalid_argument;
  const std::int32_t n = s.board.rows * s.board.cols;
  if (truth == nullptr || truth_count < static_cast<std::size_t>(n)) return status::invalid_argument;
  const double margin = 1.0 + 3.0 * s.board_look.blur_sigma_px;
  for (std::int32_t r = 0; r < s.board.rows; ++r)
    for (std::int32_t c = 0; c < s.board.cols; ++c) {
      const std::int32_t i = r * s.board.cols + c;
      truth[i] = detail::dot_ground_truth(s, board_to_camera, r, c, margin);
      if (hidden != nullptr && hidden->hidden(i)) truth[i].rendered = false;
    }
  return status::ok;
}

/// Whether every dot of the board (widened by `margin_px`) projects inside the image.
inline bool all_dots_inside(const calib_scene& s, const calib::pose& board_to_camera,
                            double margin_px) noexcept {
  for (std::int32_t r = 0; r < s.board.rows; ++r)
    for (std::int32_t c = 0; c < s.board.cols; ++c) {
      const dot_truth t = detail::dot_ground_truth(s, board_to_camera, r, c, margin_px);
      if (!t.rendered || !t.inside) return false;
    }
  return true;
}

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_CALIB_SCENE_HPP
