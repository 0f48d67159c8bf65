// ridgeline io library: the lights file of multispectral photometric stereo (issue 15's
// interface; docs/sweep.md "Colour input"), a versioned JSON document holding the numbers of
// photometric::light_set (photometric/lights.hpp, seed section 3.2):
//
//   {"format": "ridgeline-lights", "version": 1, "working_distance_mm": D,
//    "lights": [{"channel": "r", "direction": [x, y, z], "intensity_dn": I,
//                "backscatter_dn": B, "attenuation_per_mm": A}, ... one per channel],
//    "crosstalk": [[c_rr, c_rg, c_rb], [c_gr, c_gg, c_gb], [c_br, c_bg, c_bb]]}
//
// Rules (the reader checks them all; the writer refuses a light_set that breaks them):
//  - "lights" holds exactly three objects, one for each of "r", "g" and "b", in any order;
//  - "direction" is the vector towards the light in the camera frame (X right, Y down, Z
//    forward): three finite numbers, not zero, normalised on reading; the lights are on the
//    camera's side of the scene, so its z must be negative;
//  - intensity_dn > 0, backscatter_dn >= 0, attenuation_per_mm >= 0 (optional, default 0: air),
//    working_distance_mm > 0, all finite;
//  - "crosstalk" is optional (default the identity; written only when it is not): C[c][k],
//    rows the camera channel c, columns the light k; finite, a positive diagonal (each channel
//    sees its own light) and not singular (|det C| > 1e-6), so that it can be inverted;
//  - another "format" is refused (bad_format), another "version" too (unsupported).
// Unknown members are ignored. No Eigen.
#ifndef RIDGELINE_IO_LIGHTS_FILE_HPP
#define RIDGELINE_IO_LIGHTS_FILE_HPP

#include <string>

#include "ridgeline/io/outcome.hpp"
#include "ridgeline/photometric/lights.hpp"

namespace ridgeline::io {

inline constexpr const char* lights_format_name = "ridgeline-lights";
/// The version this code writes and reads; another version is rejected (unsupported).
inline constexpr int lights_format_version = 1;
/// The smallest |det C| of a crosstalk matrix the reader accepts.
inline constexpr double lights_min_crosstalk_det = 1e-6;

/// The JSON text of `lights` (numbers as %.17g, so the floats read back bit for bit; the
/// direction is normalised again on reading). Fails with invalid_argument when lights[i] is
/// not channel i or a value breaks the rules above (the message names the field).
outcome format_lights_json(const photometric::light_set& lights, std::string& out);

/// Parses a lights file's text into out (unchanged on failure). Errors name the problem and
/// the field, not the file: syntax errors with line and column; "not a lights file" (wrong
/// "format"); "unsupported version N" (status unsupported); a missing member or one of the
/// wrong kind ("missing field \"lights[1].intensity_dn\""); a channel missing, repeated or not
/// one of r, g, b; a zero, non-finite or z >= 0 direction; a value out of its range; a
/// crosstalk matrix that is not 3 x 3, has a diagonal <= 0 or is singular. All failures are
/// bad_format except the version's.
outcome parse_lights_json(const std::string& text, photometric::light_set& out);

/// Writes the lights file. Errors start with the path.
outcome write_lights_file(const std::string& path, const photometric::light_set& lights);

/// Reads a lights file; errors start with the path ("lights.json: field
/// \"lights[0].direction\" has z = 0.3 >= 0: ..."). `out` is unchanged on failure.
outcome read_lights_file(const std::string& path, photometric::light_set& out);

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_LIGHTS_FILE_HPP
