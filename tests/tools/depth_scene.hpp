// A synthetic depth map for the depth-map file and volume tests: a tilted datum plane with a
// box and a spherical cap of known volume on it, a few micrometres of deterministic noise and
// invalid cells (a shadow strip and scattered dropouts) on the background.
#ifndef RIDGELINE_TESTS_TOOLS_DEPTH_SCENE_HPP
#define RIDGELINE_TESTS_TOOLS_DEPTH_SCENE_HPP

#include <cmath>
#include <cstdint>

#include "ridgeline/io/depth_io.hpp"

namespace depth_scene {

// 400 x 300 cells of 100 um; cell i spans X = [100 i, 100 (i + 1)) um (x0 = 50 um, the centre).
constexpr std::int32_t width = 400, height = 300, pitch_um = 100, x0_um = 50, y0_um = 50;
// The plane: Z = 1000 + 0.02 X - 0.01 Y (um): a tilt of 1.28 degrees.
constexpr double plane_z0_um = 1000.0, plane_sx = 0.02, plane_sy = -0.01;
// The box: cells i 50..129, j 50..109 (X 5..13 mm, Y 5..11 mm), 2 mm above the plane
// (vertically): 8 x 6 x 2 = 96 mm3, centroid (9, 8) mm.
constexpr std::int32_t box_i0 = 50, box_i1 = 130, box_j0 = 50, box_j1 = 110;
constexpr double box_height_um = 2000.0, box_volume_mm3 = 96.0, box_cx_mm = 9.0, box_cy_mm = 8.0;
// The cap: base radius a = 5 mm, height h = 2 mm, centre (28, 15) mm; sphere radius
// R = (a^2 + h^2) / (2 h) = 7.25 mm; V = pi h (3 a^2 + h^2) / 6 = 82.7286 mm3.
constexpr double cap_cx_um = 28000.0, cap_cy_um = 15000.0, cap_a_um = 5000.0, cap_h_um = 2000.0;
constexpr double cap_r_um = (cap_a_um * cap_a_um + cap_h_um * cap_h_um) / (2.0 * cap_h_um);
inline double cap_volume_mm3() {
  return 3.14159265358979323846 * (cap_h_um * 1e-3) * (3.0 * cap_a_um * cap_a_um * 1e-6 + cap_h_um * cap_h_um * 1e-6) / 6.0;
}
// The shadow strip: columns 380..389 invalid.
constexpr std::int32_t shadow_i0 = 380, shadow_i1 = 390;

inline double cell_x(std::int32_t i) { return x0_um + static_cast<double>(i) * pitch_um; }
inline double cell_y(std::int32_t j) { return y0_um + static_cast<double>(j) * pitch_um; }

/// The height of the cap above the plane at cell (i, j), um (0 outside).
inline double cap_height_um(std::int32_t i, std::int32_t j) {
  const double dx = cell_x(i) - cap_cx_um, dy = cell_y(j) - cap_cy_um;
  const double r2 = dx * dx + dy * dy;
  if (r2 >= cap_a_um * cap_a_um) return 0.0;
  return std::sqrt(cap_r_um * cap_r_um - r2) - (cap_r_um - cap_h_um);
}
inline bool in_box(std::int32_t i, std::int32_t j) { return i >= box_i0 && i < box_i1 && j >= box_j0 && j < box_j1; }

/// The cap's volume in the map (eq. 16 over the cell centres), counting only cells whose
/// height is above threshold_um: what a perfect plane and segmentation would measure.
inline double cap_discrete_volume_mm3(double threshold_um) {
  double sum = 0.0;
  for (std::int32_t j = 0; j < height; ++j)
    for (std::int32_t i = 0; i < width; ++i) {
      const double h = cap_height_um(i, j);
      if (h > threshold_um) sum += h;
    }
  return sum * pitch_um * pitch_um * 1e-9;
}

/// Uniform noise in [-amplitude, amplitude] um, the same on every platform.
inline std::int32_t noise_um(std::int32_t i, std::int32_t j, std::int32_t amplitude) {
  std::uint32_t h = static_cast<std::uint32_t>(i) * 73856093u ^ static_cast<std::uint32_t>(j) * 19349663u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return static_cast<std::int32_t>(h % static_cast<std::uint32_t>(2 * amplitude + 1)) - amplitude;
}

/// The scene (noise amplitude in um, 0 for none).
inline ridgeline::io::depth_map_data make(std::int32_t noise_amplitude_um = 3) {
  ridgeline::io::depth_map_data d;
  d.width_cells = width;
  d.height_cells = height;
  d.dx_um = d.dy_um = pitch_um;
  d.x0_um = x0_um;
  d.y0_um = y0_um;
  d.heights_um.resize(static_cast<std::size_t>(width) * height);
  for (std::int32_t j = 0; j < height; ++j)
    for (std::int32_t i = 0; i < width; ++i) {
      double z = plane_z0_um + plane_sx * cell_x(i) + plane_sy * cell_y(j);
      const double cap = cap_height_um(i, j);
      const bool object = in_box(i, j) || cap > 0.0;
      if (in_box(i, j)) z += box_height_um;
      z += cap;
      std::int32_t v = static_cast<std::int32_t>(std::floor(z + 0.5));
      if (noise_amplitude_um > 0) v += noise_um(i, j, noise_amplitude_um);
      if (!object && ((i >= shadow_i0 && i < shadow_i1) || (i * 7 + j * 13) % 97 == 0)) v = ridgeline::depth_invalid_um;
      d.heights_um[static_cast<std::size_t>(j) * width + i] = v;
    }
  return d;
}

}  // namespace depth_scene

#endif  // RIDGELINE_TESTS_TOOLS_DEPTH_SCENE_HPP
