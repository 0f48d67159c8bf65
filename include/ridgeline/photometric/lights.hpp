// ridgeline: the light model of multispectral photometric stereo (the third seed,
// underwater-laser-triangulation-photometric-stereo.txt, section 3.2): three distant lights of
// different colours (red, green, blue) from three directions, one RGB image.
//
// Model (camera frame: X right, Y down, Z forward; ranges in mm; samples in DN):
//   I_c = B_c + sum_k C[c][k] * E_k * a_k(r) * rho * max(0, l_k . n)
// for channel c of a pixel whose surface point lies at range r (distance from the camera
// centre) with unit normal n (pointing towards the camera) and grey albedo rho (1 = white), where
//   l_k       the unit vector towards light k (channel_light::direction),
//   E_k       light k's value on a white Lambertian target facing it at the working distance D
//             on the optical axis (channel_light::intensity_dn),
//   B_c       the channel's additive offset: backscatter and black level (backscatter_dn),
//   a_k(r)    = exp(-A_k (r - D)), Beer-Lambert in water against the value at D
//             (attenuation_per_mm; 0 in air),
//   C         the 3x3 channel crosstalk: C[c][k] is how much of light k's colour channel c sees
//             (the identity when the lights' spectra and the camera's filters do not overlap).
// The lights file (io/lights_file.hpp, "ridgeline-lights") holds exactly these numbers.
//
// No Eigen and no heap: the set-up that inverts the model per image lives in
// photometric/normals.hpp.
#ifndef RIDGELINE_PHOTOMETRIC_LIGHTS_HPP
#define RIDGELINE_PHOTOMETRIC_LIGHTS_HPP

#include <cstdint>

#include "ridgeline/core/rgb_view.hpp"

namespace ridgeline {
namespace photometric {

/// One coloured light, the one channel `channel` sees (in the lights file, one per channel).
struct channel_light {
  rgb_channel channel = rgb_channel::r;
  float direction[3] = {0.0f, 0.0f, -1.0f};  ///< unit vector towards the light, camera frame
  float intensity_dn = 0.0f;                 ///< E_k: white target facing the light at D
  float backscatter_dn = 0.0f;               ///< B_c: additive offset of the channel
  float attenuation_per_mm = 0.0f;           ///< A_k: Beer-Lambert coefficient, 1/mm (>= 0)
};

/// The three lights, indexed by rgb_channel (lights[0] is the red channel's), the working
/// distance and the crosstalk.
struct light_set {
  channel_light lights[rgb_channel_count] = {
      {rgb_channel::r, {0.0f, 0.0f, -1.0f}, 0.0f, 0.0f, 0.0f},
      {rgb_channel::g, {0.0f, 0.0f, -1.0f}, 0.0f, 0.0f, 0.0f},
      {rgb_channel::b, {0.0f, 0.0f, -1.0f}, 0.0f, 0.0f, 0.0f}};
  float working_distance_mm = 0.0f;  ///< D
  /// C[c][k]; the identity unless the lights file gives "crosstalk".
  float crosstalk[rgb_channel_count][rgb_channel_count] = {
      {1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}};

  constexpr const channel_light& light(rgb_channel c) const noexcept {
    return lights[static_cast<int>(c)];
  }
};

}  // namespace photometric
}  // namespace ridgeline

#endif  // RIDGELINE_PHOTOMETRIC_LIGHTS_HPP
