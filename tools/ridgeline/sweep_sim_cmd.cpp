// ridgeline simulate-sweep: renders a laser sweep of the sweep simulator (sim/sweep_scene.hpp,
// sim/sweep_render.hpp; issue 15 item 6) with the files the sweep commands read (frames, laser
// planes, lights, camera) and the truth (laser centres per row, depth, normals). Needs Eigen
// (the simulator's geometry and the calibration file): without it the command exits with status 2.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/laser_planes_file.hpp"
#include "ridgeline/io/lights_file.hpp"
#include "ridgeline/io/pfm.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"
#endif

namespace ridgeline::cli {

namespace {

constexpr const char* simulate_sweep_usage =
    "usage: ridgeline simulate-sweep --out DIR [--scene S] [--preset P] [--frames N] [--bits B]\n"
    "                                [--seed N] [--mode M] [--crosstalk X]\n"
    "                                [--backscatter-variation F]\n"
    "\n"
    "Renders a laser sweep of the sweep simulator (sim/sweep_scene.hpp): a static RGB camera over\n"
    "a textured object in attenuating, backscattering water, three coloured lights and a\n"
    "rotating laser plane. Writes\n"
    "  DIR/frames/frame_<n>.ppm   the frames (P6; maxval 255 or 4095)\n"
    "  DIR/lasers.csv             the laser plane of every laser-on frame (frame,nx,ny,nz,d_mm)\n"
    "  DIR/lights.json            the lights (ridgeline-lights; not in --mode unmix, whose red\n"
    "                             light is off, which the lights file cannot hold)\n"
    "  DIR/camera.json            the camera (ridgeline-calibration, method truth; the world\n"
    "                             frame is the camera frame, the laser plane frame 0's)\n"
    "  DIR/truth_centres.csv      frame,row,x: the laser centre of every laser-on frame and row\n"
    "                             (x empty where the laser is absent; where a row meets the\n"
    "                             plane twice, the crossing with the stronger laser)\n"
    "  DIR/truth_depth.pfm        camera-frame Z per pixel, mm (NaN: no surface)\n"
    "  DIR/truth_normals.pfm      unit normals, camera frame, towards the camera (NaN: none)\n"
    "  DIR/truth_albedo.pfm       grey albedo (0: no surface)\n"
    "  DIR/truth_mask.pgm         per pixel: bit k (1, 2, 4) light k reaches it, 8 the laser's\n"
    "                             emitter sees it\n"
    "\n"
    "options:\n"
    "  --out DIR          output directory (created when missing)\n"
    "  --scene S          shell (default: a ribbed dome), steps (a box and a cylinder on a\n"
    "                     wavy floor: depth discontinuities, shadows) or random (a scene drawn\n"
    "                     from --seed: focal length, distance, lights, laser, water,\n"
    "                     distortion, object)\n"
    "  --preset P         default (1024 x 768, 48 frames, 400 mm) or compact (320 x 240, 16\n"
    "                     frames); random scenes are 320 x 240 with compact, 640 x 480 else\n"
    "  --frames N         laser positions (1..1000; default the preset's)\n"
    "  --bits B           8 (default) or 16 (12 significant bits, maxval 4095)\n"
    "  --seed N           noise seed (and the random scene's; default 1)\n"
    "  --mode M           keyframe (default: the laser in every frame), laser-off (alternating\n"
    "                     exposures: frame 2k has the laser at position k, frame 2k+1 is\n"
    "                     laser-off) or unmix (lights in green and blue only, a red laser)\n"
    "  --crosstalk X      every off-diagonal entry of the 3x3 channel crosstalk (0..0.3;\n"
    "                     default 0; written to lights.json)\n"
    "  --backscatter-variation F  the backscatter varies smoothly by up to +-F of its value\n"
    "                     over the image (0..0.9; default 0): a stress case outside the light\n"
    "                     model, which lights.json cannot hold\n"
    "\n"
    "exit status: 0 success, 1 output error, 2 usage error (or not available: a build\n"
    "without Eigen).\n";

}  // namespace

const char* sweep_sim_usage_text(const std::string& command) {
  return command == "simulate-sweep" ? simulate_sweep_usage : nullptr;
}

#ifndef RIDGELINE_TOOL_HAS_CALIB

int run_simulate_sweep(int argc, char** argv) {
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(simulate_sweep_usage, stdout);
      return exit_ok;
    }
  std::fprintf(stderr, "ridgeline simulate-sweep: not available in this build (built without Eigen)\n");
  return exit_usage;
}

#else

namespace {

namespace fs = std::filesystem;

bool write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return false;
  f << text;
  f.close();
  return static_cast<bool>(f);
}

template <typename Pixel>
int render_frames(const char* command, const sim::sweep_scene& s, const sim::sweep_static& st, const fs::path& frames_dir,
                  const std::string& mode, std::uint64_t seed, std::int32_t& written) {
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  std::vector<Pixel> px(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3u);
  mutable_rgb_view<Pixel> img{px.data(), w, h, 3 * w, s.camera.bit_depth};
  const bool alternate = mode == "laser-off";
  written = 0;
  for (std::int32_t k = 0; k < s.laser.frame_count; ++k)
    for (int off = 0; off < (alternate ? 2 : 1); ++off) {
      const std::int32_t n = alternate ? 2 * k + off : k;
      sim::sweep_frame_options o;
      o.laser_on = off == 0;
      o.seed = seed + static_cast<std::uint64_t>(n) * 0x51ull;
      if (sim::render_sweep_frame(s, st, k, o, img) != status::ok) {
        std::fprintf(stderr, "ridgeline %s: the simulator cannot render this scene\n", command);
        return exit_bad_input;
      }
      const std::string path = (frames_dir / ("frame_" + std::to_string(n) + ".ppm")).string();
      if (const io::outcome r = io::write_ppm_file(path, img.view()); !r.ok()) return input_error(command, path, r.error);
      ++written;
    }
  return exit_ok;
}

}  // namespace

int run_simulate_sweep(int argc, char** argv) {
  constexpr const char* command = "simulate-sweep";
  const std::vector<option_spec> specs = {{"out", true},  {"scene", true}, {"preset", true}, {"frames", true},
                                          {"bits", true}, {"seed", true},  {"mode", true},
                                          {"crosstalk", true}, {"backscatter-variation", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* out_dir = a.last("out");
  if (out_dir == nullptr || out_dir->empty()) return usage_error(command, "--out DIR is required");
  const std::string scene_name = a.last("scene") ? *a.last("scene") : "shell";
  if (scene_name != "shell" && scene_name != "steps" && scene_name != "random")
    return usage_error(command, "unknown scene '" + scene_name + "' (shell, steps or random)");
  const std::string preset = a.last("preset") ? *a.last("preset") : "default";
  if (preset != "default" && preset != "compact")
    return usage_error(command, "unknown preset '" + preset + "' (default or compact)");
  const std::string mode = a.last("mode") ? *a.last("mode") : "keyframe";
  if (mode != "keyframe" && mode != "laser-off" && mode != "unmix")
    return usage_error(command, "unknown mode '" + mode + "' (keyframe, laser-off or unmix)");
  std::int64_t bits = 8, seed = 1, frames = 0;
  if (const io::outcome r = parse_int_options(a, {int_option{"bits", 8, 16, &bits}, int_option{"seed", 0, INT64_MAX, &seed},
                                                  int_option{"frames", 1, 1000, &frames}});
      !r.ok())
    return usage_error(command, r.error);
  if (bits != 8 && bits != 16) return usage_error(command, "--bits: expected 8 or 16");
  double crosstalk = 0.0, variation = 0.0;
  if (const std::string* v = a.last("crosstalk"))
    if (const io::outcome r = parse_double_option(*v, "crosstalk", 0.0, 0.3, crosstalk); !r.ok()) return usage_error(command, r.error);
  if (const std::string* v = a.last("backscatter-variation"))
    if (const io::outcome r = parse_double_option(*v, "backscatter-variation", 0.0, 0.9, variation); !r.ok())
      return usage_error(command, r.error);
  const int bit_depth = bits == 8 ? 8 : 12;

  sim::sweep_scene s;
  if (scene_name == "random") {
    const bool compact = preset == "compact";
    s = sim::random_sweep_scene(static_cast<std::uint64_t>(seed), compact ? 320 : 640, compact ? 240 : 480,
                                compact ? 16 : 48, 8);
  } else {
    const sim::sweep_object_kind kind = scene_name == "steps" ? sim::sweep_object_kind::steps : sim::sweep_object_kind::shell;
    s = preset == "compact" ? sim::compact_sweep_scene(kind, 8) : sim::default_sweep_scene(kind, 8);
  }
  if (frames > 0) {
    // The same sweep (first and last plane), in another number of steps.
    const double span = s.laser.motion.step_rad * (s.laser.frame_count - 1);
    s.laser.frame_count = static_cast<std::int32_t>(frames);
    s.laser.motion.step_rad = frames > 1 ? span / static_cast<double>(frames - 1) : 0.0;
  }
  if (mode == "unmix") sim::sweep_make_unmix(s);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k)
      if (c != k) s.lights.crosstalk[c][k] = static_cast<float>(crosstalk);
  s.backscatter_variation = variation;
  sim::sweep_set_bit_depth(s, bit_depth);
  if (sim::validate(s) != status::ok)
    return usage_error(command, "the simulator rejected the scene (seed " + std::to_string(seed) + ")");

  std::error_code ec;
  const fs::path dir(*out_dir);
  const fs::path frames_dir = dir / "frames";
  fs::create_directories(frames_dir, ec);
  if (ec) return input_error(command, frames_dir.string(), "cannot create the directory: " + ec.message());

  std::vector<sim::sweep_render_pixel> render(sim::sweep_pixels_needed(s));
  std::vector<sim::sweep_truth_pixel> truth(render.size());
  const sim::sweep_static st{render.data(), truth.data(), render.size()};
  if (sim::precompute_sweep(s, st) != status::ok) {
    std::fprintf(stderr, "ridgeline %s: the simulator cannot render this scene (the lens distortion folds inside the image)\n",
                 command);
    return exit_bad_input;
  }
  std::int32_t written = 0;
  const int rc = bit_depth == 8
                     ? render_frames<std::uint8_t>(command, s, st, frames_dir, mode, static_cast<std::uint64_t>(seed), written)
                     : render_frames<std::uint16_t>(command, s, st, frames_dir, mode, static_cast<std::uint64_t>(seed), written);
  if (rc != exit_ok) return rc;

  // Planes and truth centres, under the file's frame numbers.
  const bool alternate = mode == "laser-off";
  std::vector<sweep::frame_plane> planes;
  std::string centres = "frame,row,x\n";
  std::vector<sim::sweep_row_truth> rows(static_cast<std::size_t>(s.camera.height_px));
  for (std::int32_t k = 0; k < s.laser.frame_count; ++k) {
    const std::int32_t n = alternate ? 2 * k : k;
    sweep::frame_plane p = sim::sweep_plane(s, k);
    p.frame = n;
    planes.push_back(p);
    if (sim::sweep_truth_centres(s, st, k, rows.data(), s.camera.height_px) != status::ok) {
      std::fprintf(stderr, "ridgeline %s: the truth of frame %d cannot be computed\n", command, static_cast<int>(n));
      return exit_bad_input;
    }
    for (std::int32_t v = 0; v < s.camera.height_px; ++v) {
      centres += std::to_string(n) + "," + std::to_string(v) + ",";
      if (rows[static_cast<std::size_t>(v)].flags & sim::sweep_row_found) centres += io::format_fixed(rows[static_cast<std::size_t>(v)].x_px, 4);
      centres += "\n";
    }
  }
  const std::string lasers_path = (dir / "lasers.csv").string();
  if (const io::outcome r = io::write_laser_planes_file(lasers_path, planes); !r.ok()) return input_error(command, lasers_path, r.error);
  const std::string centres_path = (dir / "truth_centres.csv").string();
  if (!write_text(centres_path, centres)) return input_error(command, centres_path, "cannot write the file");

  if (mode != "unmix") {
    const std::string lights_path = (dir / "lights.json").string();
    if (const io::outcome r = io::write_lights_file(lights_path, s.lights); !r.ok()) return input_error(command, lights_path, r.error);
  }

  io::calibration_file cf;
  cf.method = "truth";
  cf.cal.camera = s.camera.intrinsics;
  cf.cal.image_width_px = s.camera.width_px;
  cf.cal.image_height_px = s.camera.height_px;
  const sweep::frame_plane p0 = sim::sweep_plane(s, 0);
  cf.cal.laser_in_camera.n = Eigen::Vector3d(p0.n[0], p0.n[1], p0.n[2]);
  cf.cal.laser_in_camera.d_mm = p0.d_mm;
  cf.notes.push_back({"source", "ridgeline simulate-sweep --scene " + scene_name + " --preset " + preset + " --seed " +
                                    std::to_string(seed) + "; world frame = camera frame"});
  const std::string camera_path = (dir / "camera.json").string();
  if (const io::outcome r = io::write_calibration_json_file(camera_path, cf); !r.ok())
    return input_error(command, camera_path, r.error);

  const std::size_t n_px = truth.size();
  std::vector<float> depth(n_px), normals(3 * n_px), albedo(n_px);
  std::vector<std::uint8_t> mask(n_px);
  for (std::size_t i = 0; i < n_px; ++i) {
    depth[i] = truth[i].depth_mm;
    for (int c = 0; c < 3; ++c) normals[3 * i + static_cast<std::size_t>(c)] = truth[i].normal[c];
    albedo[i] = truth[i].albedo;
    mask[i] = static_cast<std::uint8_t>(truth[i].light_mask() | ((truth[i].flags & sim::sweep_laser_seen) ? 8u : 0u));
  }
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  struct pfm_out {
    const char* name;
    int channels;
    const std::vector<float>* data;
  };
  for (const pfm_out& o : {pfm_out{"truth_depth.pfm", 1, &depth}, pfm_out{"truth_normals.pfm", 3, &normals},
                           pfm_out{"truth_albedo.pfm", 1, &albedo}}) {
    const std::string path = (dir / o.name).string();
    if (const io::outcome r = io::write_pfm_file(path, w, h, o.channels, o.data->data(), o.data->size()); !r.ok())
      return input_error(command, path, r.error);
  }
  const std::string mask_path = (dir / "truth_mask.pgm").string();
  if (const io::outcome r = io::write_pgm_file(mask_path, image_view<std::uint8_t>(mask.data(), w, h, w, 8), 255u); !r.ok())
    return input_error(command, mask_path, r.error);

  std::printf("simulate-sweep: %d frames of %d x %d (%d bits, %s, %s) in %s\n", static_cast<int>(written), static_cast<int>(w),
              static_cast<int>(h), bit_depth, scene_name.c_str(), mode.c_str(), dir.string().c_str());
  return exit_ok;
}

#endif

}  // namespace ridgeline::cli
