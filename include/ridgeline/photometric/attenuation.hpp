// ridgeline: Beer-Lambert attenuation by range for multispectral photometric stereo (the third
// seed, seed section 3.2, the water terms of photometric/lights.hpp): light k reaches a surface
// point at range r scaled by a_k(r) = exp(-A_k (r - D)) against the working distance D, so the
// unmixed signal of light k is multiplied by the gain exp(A_k (r - D)) before the solve
// (solve_pixel's gain_q14).
//
// The gains come from a table over range built once per lights file (double exp per entry) and
// are read per pixel in integer arithmetic (one shift, one multiply for the linear
// interpolation). The range per pixel (mm from the camera centre) is a 16-bit map in 1/16 mm
// (0 = unknown: gain 1, the working distance), filled on the host by
//  - fill_working_plane_ranges: the range where each pixel's ray meets the plane Z = D (the
//    tool's --calib, before any depth is known), or
//  - fill_ranges_from_depth: from a depth map (camera Z in mm per pixel), range = Z |ray|.
// Iterating with the laser depth (normals -> integrated, laser-anchored depth -> ranges ->
// normals) is the fusion's loop; per iteration it calls fill_ranges_from_depth then
// solve_normals_attenuated (docs/sweep.md, "Photometric stereo").
//
// Departure from the seed (its equations are lost): the attenuation is taken along the camera's
// ray only (range r) for every light, i.e. the lights sit near the camera, and the scattering
// that adds light (backscatter) is the constant offset B_c of lights.hpp.
#ifndef RIDGELINE_PHOTOMETRIC_ATTENUATION_HPP
#define RIDGELINE_PHOTOMETRIC_ATTENUATION_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/photometric/lights.hpp"
#include "ridgeline/photometric/normals.hpp"

namespace ridgeline {
namespace photometric {

/// Ranges in the range map: 1/16 mm in 16 bits (0 .. 4095.9 mm), 0 = unknown.
inline constexpr std::int32_t range_one_mm_q4 = 16;

/// A range in mm to the range map's unit (0 for NaN, <= 0 or beyond the 16-bit range).
inline std::uint16_t range_q4_from_mm(double r_mm) noexcept {
  if (!(r_mm > 0.0) || !(r_mm * range_one_mm_q4 < 65535.5)) return 0;
  const long v = std::lround(r_mm * range_one_mm_q4);
  return static_cast<std::uint16_t>(v < 1 ? 1 : v);
}

/// The per-light gains exp(A_k (r - D)) in Q14 over ranges r0 .. r0 + (N - 1) 2^step_shift
/// (1/16 mm), linear between entries, clamped at both ends, and capped at 16 (a gain above that
/// means the lights file or the range is wrong; it would also overflow the fixed-point solve).
template <std::size_t N = 256>
struct attenuation_lut {
  static_assert(N >= 2, "attenuation_lut needs at least two entries.");
  std::int32_t r0_q4 = 0;
  int step_shift = 0;
  std::int32_t gain_q14[N][3] = {};

  /// Outcomes: ok; invalid_argument for a range interval that is not 0 < r_min < r_max <= 4095
  /// mm, a working distance <= 0 or a negative or non-finite attenuation coefficient.
  static result<attenuation_lut> create(const light_set& lights, double r_min_mm,
                                        double r_max_mm) noexcept {
    if (!(r_min_mm > 0.0) || !(r_max_mm > r_min_mm) || !(r_max_mm <= 4095.0))
      return status::invalid_argument;
    if (!(lights.working_distance_mm > 0.0f) || !std::isfinite(lights.working_distance_mm))
      return status::invalid_argument;
    for (const channel_light& l : lights.lights)
      if (!(l.attenuation_per_mm >= 0.0f) || !std::isfinite(l.attenuation_per_mm))
        return status::invalid_argument;
    attenuation_lut t;
    t.r0_q4 = static_cast<std::int32_t>(std::floor(r_min_mm * range_one_mm_q4));
    const double span_q4 = r_max_mm * range_one_mm_q4 - t.r0_q4;
    while (static_cast<double>(N - 1) * std::ldexp(1.0, t.step_shift) < span_q4) ++t.step_shift;
    for (std::size_t i = 0; i < N; ++i) {
      const double r_mm = (t.r0_q4 + std::ldexp(static_cast<double>(i), t.step_shift)) / range_one_mm_q4;
      for (int k = 0; k < 3; ++k) {
        const double g = std::exp(static_cast<double>(lights.lights[k].attenuation_per_mm) *
                                  (r_mm - lights.working_distance_mm));
        t.gain_q14[i][k] = static_cast<std::int32_t>(std::lround(std::fmin(g, 16.0) * normal_one_q14));
      }
    }
    return t;
  }

  /// The three gains at a range in 1/16 mm (integer only). A range of 0 (unknown) gives 1.
  constexpr void gains_q14(std::int32_t range_q4, std::int32_t out[3]) const noexcept {
    if (range_q4 <= 0) {
      out[0] = out[1] = out[2] = normal_one_q14;
      return;
    }
    std::int32_t rel = range_q4 - r0_q4;
    if (rel < 0) rel = 0;
    std::int32_t i = rel >> step_shift;
    std::int32_t f = rel - (i << step_shift);
    if (i >= static_cast<std::int32_t>(N) - 1) {
      i = static_cast<std::int32_t>(N) - 2;
      f = std::int32_t{1} << step_shift;
    }
    for (int k = 0; k < 3; ++k) {
      const std::int64_t a = gain_q14[i][k];
      const std::int64_t b = gain_q14[i + 1][k];
      const std::int64_t v = a + (step_shift > 0 ? detail::shift_round((b - a) * f, step_shift) : 0);
      out[k] = static_cast<std::int32_t>(v);
    }
  }
};

/// Normals of a whole image with the Beer-Lambert correction: `range_q4` holds each pixel's range
/// in 1/16 mm (0 = unknown: no correction), same size as the image. Integer only per pixel.
/// Outcomes: those of solve_normals, and invalid_argument for a range map of another size.
template <typename View, std::size_t N>
status solve_normals_attenuated(const normal_setup& s, const attenuation_lut<N>& lut,
                                const View& image, const image_view<std::uint16_t>& range_q4,
                                const normal_map& out) noexcept {
  if (range_q4.width_px() != image.width_px() || range_q4.height_px() != image.height_px())
    return status::invalid_argument;
  return detail::solve_image(s, image, out, [&](std::int32_t x, std::int32_t y, std::int32_t* g) {
    lut.gains_q14(range_q4.at(x, y), g);
    return true;
  });
}

/// solve_normals_attenuated with the 3 x 3 mean of the light signals (solve_normals'
/// smoothing; the gains of the centre pixel apply to the mean). Outcomes: those of the smoothed
/// solve_normals, and invalid_argument for a range map of another size.
template <typename View, std::size_t N>
status solve_normals_attenuated(const normal_setup& s, const attenuation_lut<N>& lut,
                                const View& image, const image_view<std::uint16_t>& range_q4,
                                const normal_map& out, const normal_smoothing& smoothing) noexcept {
  if (range_q4.width_px() != image.width_px() || range_q4.height_px() != image.height_px())
    return status::invalid_argument;
  return detail::solve_image_smoothed(s, image, out, smoothing,
                                      [&](std::int32_t x, std::int32_t y, std::int32_t* g) {
                                        lut.gains_q14(range_q4.at(x, y), g);
                                        return true;
                                      });
}

/// Host helper (per camera, once): |ray| = |(x_u, y_u, 1)| of every pixel's undistorted ray,
/// the factor from camera Z to range. `out` holds width_px x height_px floats, row y at
/// y * stride_px. Outcomes: ok; invalid_argument for a zero focal length, bad sizes or a null
/// pointer; pixels whose undistortion fails get NaN.
inline status fill_ray_norms(const calib::camera_intrinsics& cam, std::int32_t width_px,
                             std::int32_t height_px, float* out, std::int32_t stride_px) noexcept {
  if (!(cam.fx_px != 0.0 && cam.fy_px != 0.0) || width_px < 0 || height_px < 0 ||
      stride_px < width_px || (out == nullptr && width_px > 0 && height_px > 0))
    return status::invalid_argument;
  for (std::int32_t y = 0; y < height_px; ++y)
    for (std::int32_t x = 0; x < width_px; ++x) {
      const result<Eigen::Vector3d> ray = calib::pixel_to_ray(cam, x, y);
      out[static_cast<std::ptrdiff_t>(y) * stride_px + x] =
          ray ? static_cast<float>(ray->norm()) : NAN;
    }
  return status::ok;
}

/// Host helper: the range map where every pixel's ray meets the plane Z = D (the working
/// distance): r = D |ray|. `ray_norm` from fill_ray_norms. Outcomes: ok; invalid_argument for
/// D <= 0, bad sizes or null pointers.
inline status fill_working_plane_ranges(const float* ray_norm, std::int32_t ray_stride_px,
                                        double working_distance_mm, std::int32_t width_px,
                                        std::int32_t height_px, std::uint16_t* out_q4,
                                        std::int32_t out_stride_px) noexcept {
  if (!(working_distance_mm > 0.0) || width_px < 0 || height_px < 0 ||
      ray_stride_px < width_px || out_stride_px < width_px ||
      ((ray_norm == nullptr || out_q4 == nullptr) && width_px > 0 && height_px > 0))
    return status::invalid_argument;
  for (std::int32_t y = 0; y < height_px; ++y)
    for (std::int32_t x = 0; x < width_px; ++x)
      out_q4[static_cast<std::ptrdiff_t>(y) * out_stride_px + x] = range_q4_from_mm(
          working_distance_mm * ray_norm[static_cast<std::ptrdiff_t>(y) * ray_stride_px + x]);
  return status::ok;
}

/// Host helper, the fusion's step per iteration: the range map from a depth map (camera Z in
/// mm, NaN or <= 0 where unknown: range 0), r = Z |ray|. Outcomes: ok; invalid_argument for
/// bad sizes or null pointers.
inline status fill_ranges_from_depth(const float* ray_norm, std::int32_t ray_stride_px,
                                     const float* depth_z_mm, std::int32_t depth_stride_px,
                                     std::int32_t width_px, std::int32_t height_px,
                                     std::uint16_t* out_q4, std::int32_t out_stride_px) noexcept {
  if (width_px < 0 || height_px < 0 || ray_stride_px < width_px || depth_stride_px < width_px ||
      out_stride_px < width_px ||
      ((ray_norm == nullptr || depth_z_mm == nullptr || out_q4 == nullptr) && width_px > 0 &&
       height_px > 0))
    return status::invalid_argument;
  for (std::int32_t y = 0; y < height_px; ++y)
    for (std::int32_t x = 0; x < width_px; ++x) {
      const double z = depth_z_mm[static_cast<std::ptrdiff_t>(y) * depth_stride_px + x];
      const double n = ray_norm[static_cast<std::ptrdiff_t>(y) * ray_stride_px + x];
      out_q4[static_cast<std::ptrdiff_t>(y) * out_stride_px + x] = range_q4_from_mm(z * n);
    }
  return status::ok;
}

}  // namespace photometric
}  // namespace ridgeline

#endif  // RIDGELINE_PHOTOMETRIC_ATTENUATION_HPP
