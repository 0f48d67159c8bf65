// ridgeline photometric: per-pixel surface normals from one RGB image lit by three coloured
// lights (photometric/normals.hpp, the third seed's section 3.2), with the Beer-Lambert
// correction by range when a camera calibration gives each pixel's ray
// (photometric/attenuation.hpp). Reads the lights file (io/lights_file.hpp) and a PPM
// (io/ppm.hpp); writes normals.pfm (io/pfm.hpp) and normals.png (io/depth_io.hpp's PNG writer).
// Needs Eigen (the camera model): without it the command exits with status 2.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/lights_file.hpp"
#include "ridgeline/io/pfm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/photometric/attenuation.hpp"
#include "ridgeline/photometric/normals.hpp"
#endif

namespace ridgeline::cli {

namespace {

constexpr const char* photometric_usage =
    "usage: ridgeline photometric --lights FILE.json --image FILE.ppm [--calib CAMERA.json]\n"
    "                             --out OUTDIR [--pixelwise]\n"
    "\n"
    "Multispectral photometric stereo (photometric/normals.hpp): one RGB image lit by three\n"
    "coloured lights from three directions, a Lambertian surface of uniform (grey) colour.\n"
    "Per pixel it removes the backscatter, unmixes the channel crosstalk, takes the mean of the\n"
    "light signals over the 3 x 3 neighbours that are neither saturated nor shadowed (a noise\n"
    "reduction by up to 3), solves for the albedo times the normal in fixed point and\n"
    "normalises. It writes\n"
    "  OUTDIR/normals.pfm  3-channel Portable Float Map (little-endian, rows bottom-up as the\n"
    "                      format defines): unit normals in the camera frame (X right, Y down,\n"
    "                      Z forward) pointing towards the camera, NaN where unknown\n"
    "  OUTDIR/normals.png  the normal map as a picture, (n + 1) / 2 as R, G, B; unknown pixels\n"
    "                      black\n"
    "and prints one line of counts: valid, saturated, shadowed (a light does not reach), dark\n"
    "and facing-away pixels.\n"
    "\n"
    "options:\n"
    "  --lights FILE      lights file (ridgeline-lights, version 1): per channel the direction\n"
    "                     towards the light, intensity_dn, backscatter_dn, attenuation_per_mm;\n"
    "                     the working distance; optional crosstalk\n"
    "  --image FILE.ppm   the image, binary PPM (P6), 8 or 16 bit\n"
    "  --calib FILE       camera calibration (ridgeline-calibration; its camera part): the\n"
    "                     range of each pixel's ray to the working-distance plane corrects the\n"
    "                     water's attenuation (Beer-Lambert per channel). Without it the image\n"
    "                     is solved as if every pixel were at the working distance.\n"
    "  --out OUTDIR       output directory (created when missing)\n"
    "  --pixelwise        solve every pixel from its own samples only (no 3 x 3 mean)\n"
    "\n"
    "exit status: 0 success, 1 bad input (unreadable or malformed lights file, image or\n"
    "calibration; ill-conditioned lights: coplanar directions or a singular crosstalk; an\n"
    "image size that differs from the calibration's; output error), 2 usage error (or not\n"
    "available: a build without Eigen).\n";

}  // namespace

const char* photometric_usage_text(const std::string& command) {
  return command == "photometric" ? photometric_usage : nullptr;
}

#ifndef RIDGELINE_TOOL_HAS_CALIB

int run_photometric(int argc, char** argv) {
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(photometric_usage, stdout);
      return exit_ok;
    }
  std::fprintf(stderr, "ridgeline photometric: not available in this build (built without Eigen)\n");
  return exit_usage;
}

#else

namespace {

namespace fs = std::filesystem;

struct normal_outputs {
  std::vector<photometric::normal_q14> n;
  std::vector<std::uint8_t> mask;
  photometric::normal_map map(std::int32_t w, std::int32_t h) {
    const std::size_t count = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    n.assign(count, photometric::normal_q14{});
    mask.assign(count, 0);
    return photometric::normal_map{n.data(), nullptr, mask.data(), w, h, w};
  }
};

template <typename View>
status solve(const photometric::normal_setup& s, const View& view, const std::vector<std::uint16_t>* ranges,
             const photometric::attenuation_lut<256>* lut, bool pixelwise, normal_outputs& out) {
  const std::int32_t w = view.width_px(), h = view.height_px();
  const photometric::normal_map m = out.map(w, h);
  std::vector<std::int32_t> signal(static_cast<std::size_t>(w) * 9);
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(w) * 3);
  const photometric::normal_smoothing sm{signal.data(), mask.data(), w};
  if (ranges == nullptr) return pixelwise ? photometric::solve_normals(s, view, m) : photometric::solve_normals(s, view, m, sm);
  const image_view<std::uint16_t> rv(ranges->data(), w, h, w, 16);
  return pixelwise ? photometric::solve_normals_attenuated(s, *lut, view, rv, m)
                   : photometric::solve_normals_attenuated(s, *lut, view, rv, m, sm);
}

}  // namespace

int run_photometric(int argc, char** argv) {
  constexpr const char* command = "photometric";
  const std::vector<option_spec> specs = {{"lights", true}, {"image", true}, {"calib", true}, {"out", true},
                                          {"pixelwise", false}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* lights_path = a.last("lights");
  const std::string* image_path = a.last("image");
  const std::string* calib_path = a.last("calib");
  const std::string* out_dir = a.last("out");
  if (lights_path == nullptr) return usage_error(command, "--lights FILE.json is required");
  if (image_path == nullptr) return usage_error(command, "--image FILE.ppm is required");
  if (out_dir == nullptr || out_dir->empty()) return usage_error(command, "--out OUTDIR is required");

  photometric::light_set lights;
  if (const io::outcome o = io::read_lights_file(*lights_path, lights); !o.ok()) {
    std::fflush(stdout);
    std::fprintf(stderr, "ridgeline %s: %s\n", command, o.error.c_str());
    return exit_bad_input;
  }
  io::ppm_read_result img = io::read_ppm_file(*image_path);
  if (!img.ok()) return input_error(command, *image_path, img.message);
  const std::int32_t w = img.image.width_px, h = img.image.height_px;

  const result<photometric::normal_setup> setup = photometric::normal_setup::create(lights, img.image.bit_depth);
  if (!setup) {
    if (setup.error() == status::numeric_failure)
      return input_error(command, *lights_path,
                         "ill-conditioned lights: the directions are (nearly) coplanar or the crosstalk matrix "
                         "is (nearly) singular");
    return input_error(command, *lights_path,
                       "the lights do not fit the " + std::to_string(img.image.bit_depth) +
                           "-bit image: an intensity <= 0, a direction that is not a unit vector or a "
                           "backscatter at or above the maximum value " + std::to_string(img.image.maxval));
  }

  std::vector<std::uint16_t> ranges;
  photometric::attenuation_lut<256> lut;
  bool attenuate = false;
  if (calib_path != nullptr) {
    io::calibration_file cf;
    if (const io::outcome o = io::read_calibration_file(*calib_path, cf); !o.ok()) {
      std::fflush(stdout);
      std::fprintf(stderr, "ridgeline %s: %s\n", command, o.error.c_str());
      return exit_bad_input;
    }
    if (cf.cal.image_width_px != w || cf.cal.image_height_px != h)
      return input_error(command, *image_path,
                         std::to_string(w) + " x " + std::to_string(h) + " px, but " + *calib_path +
                             " calibrates the camera at " + std::to_string(cf.cal.image_width_px) + " x " +
                             std::to_string(cf.cal.image_height_px) + " px");
    const double D = lights.working_distance_mm;
    if (!(D > 0.0) || !(D < 4000.0))
      return input_error(command, *lights_path, "the working distance must be in 0..4000 mm for the attenuation");
    std::vector<float> ray_norm(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    if (photometric::fill_ray_norms(cf.cal.camera, w, h, ray_norm.data(), w) != status::ok)
      return input_error(command, *calib_path, "the camera has a zero focal length");
    ranges.resize(ray_norm.size());
    if (photometric::fill_working_plane_ranges(ray_norm.data(), w, D, w, h, ranges.data(), w) != status::ok)
      return input_error(command, *calib_path, "cannot compute the ranges of the pixels' rays");
    double r_min = 4095.0, r_max = 0.0;
    for (const std::uint16_t r : ranges)
      if (r != 0) {
        r_min = std::fmin(r_min, r / 16.0);
        r_max = std::fmax(r_max, r / 16.0);
      }
    if (!(r_max > r_min)) r_max = r_min + 1.0;
    const auto t = photometric::attenuation_lut<256>::create(lights, r_min, std::fmin(r_max, 4095.0));
    if (!t) return input_error(command, *lights_path, "bad attenuation coefficients (negative or not finite)");
    lut = *t;
    attenuate = true;
  }

  normal_outputs out;
  const std::vector<std::uint16_t>* rp = attenuate ? &ranges : nullptr;
  const bool pixelwise = a.has("pixelwise");
  const status s = img.image.wide() ? solve(*setup, img.image.view16(), rp, &lut, pixelwise, out)
                                    : solve(*setup, img.image.view8(), rp, &lut, pixelwise, out);
  if (s != status::ok) return input_error(command, *image_path, std::string("the solve failed: ") + to_string(s));

  const std::size_t count = out.n.size();
  std::vector<float> pfm(count * 3);
  std::vector<std::uint8_t> png(count * 3, 0);
  long valid = 0, saturated = 0, shadowed = 0, dark = 0, away = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint8_t m = out.mask[i];
    if (m & photometric::mask_saturated) ++saturated;
    if (m & photometric::mask_shadowed) ++shadowed;
    if (m & photometric::mask_dark) ++dark;
    if (m & photometric::mask_facing_away) ++away;
    if (m != 0) {
      pfm[i * 3] = pfm[i * 3 + 1] = pfm[i * 3 + 2] = NAN;
      continue;
    }
    ++valid;
    const double n[3] = {out.n[i].x / 16384.0, out.n[i].y / 16384.0, out.n[i].z / 16384.0};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; ++k) {
      pfm[i * 3 + k] = static_cast<float>(n[k] / len);
      const long v = std::lround((n[k] / len + 1.0) * 127.5);
      png[i * 3 + k] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
    }
  }

  std::error_code ec;
  fs::create_directories(*out_dir, ec);
  if (ec) return input_error(command, *out_dir, "cannot create the directory: " + ec.message());
  const std::string pfm_path = (fs::path(*out_dir) / "normals.pfm").string();
  if (const io::outcome o = io::write_pfm_file(pfm_path, w, h, 3, pfm.data(), pfm.size()); !o.ok())
    return input_error(command, pfm_path, o.error);
  const std::string png_path = (fs::path(*out_dir) / "normals.png").string();
  if (const io::outcome o = io::write_rgb_png_file(png_path, w, h, png.data()); !o.ok())
    return input_error(command, png_path, o.error);
  std::printf("pixels %ld, valid %ld, saturated %ld, shadowed %ld, dark %ld, facing away %ld%s\n",
              static_cast<long>(count), valid, saturated, shadowed, dark, away,
              attenuate ? ", attenuation corrected at the working-distance plane" : "");
  if (std::fflush(stdout) != 0) return input_error(command, "standard output", "write error");
  return exit_ok;
}

#endif

}  // namespace ridgeline::cli
