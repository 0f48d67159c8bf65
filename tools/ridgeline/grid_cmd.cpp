// ridgeline grid / simulate-grid: the laser-grid stereo pipeline (stereo/grid_stereo.hpp) on a
// pair of PGM images with a stereo calibration file (io/stereo_file.hpp), and simulated pairs
// from the grid simulator (sim/grid_scene.hpp, sim/grid_render.hpp) to try it on. Needs Eigen
// (the stereo maths): without it both commands exit with status 2.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"
#include "points_ply.hpp"

#ifdef RIDGELINE_TOOL_HAS_CALIB
#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/stereo_file.hpp"
#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/stereo/grid_stereo.hpp"
#endif

namespace ridgeline::cli {

namespace {

constexpr const char* grid_usage =
    "usage: ridgeline grid --stereo FILE.json --left L.pgm --right R.pgm [--out DIR] [options]\n"
    "\n"
    "Finds the crossings of a projected laser grid in both images of a calibrated pair and\n"
    "prints their 3-D points (stereo/grid_stereo.hpp: FLM candidates, RCM sub-pixel crossings,\n"
    "grid topology per image, undistortion, epipolar matching with topology consistency,\n"
    "triangulation). Standard output is CSV with the header\n"
    "  i,j,u_left,v_left,u_right,v_right,X_mm,Y_mm,Z_mm\n"
    "one line per matched crossing: (i, j) its grid indices relative to the reference crossing\n"
    "of the left image (empty where the crossing is not connected to it), the pixels in both\n"
    "images (pixel centres at integer coordinates, as distorted in the images) and the point in\n"
    "the left camera's frame (X right, Y down, Z forward, mm).\n"
    "\n"
    "options:\n"
    "  --stereo FILE      stereo calibration file (ridgeline-stereo-calibration, version 1)\n"
    "  --left L.pgm       left image, 8- or 16-bit PGM of the calibration's size\n"
    "  --right R.pgm      right image, the same\n"
    "  --out DIR          also write DIR/points.ply (ASCII, x y z in mm) and DIR/overlay.png\n"
    "                     (both images side by side: green circles matched crossings, red\n"
    "                     squares refined crossings left unmatched, blue crosses FLM candidates\n"
    "                     that the refinement rejected)\n"
    "  --strip-width-px W strip width (FWHM) in px, the FLM box-filter and merge scale\n"
    "                     and RCM's strip sigma (default 0: measured in each image)\n"
    "  --spacing-px S     grid spacing in px (default 0: estimated in each image from the\n"
    "                     FLM candidates)\n"
    "  --roi-radius-px R  RCM ROI radius in px (default 0: 0.4 x the spacing, seed section\n"
    "                     2.3.2)\n"
    "  --threshold T      FLM's Hessian-determinant threshold, its det_permille / 1000\n"
    "                     (0..4; default 0: the FLM default, 0.35)\n"
    "  --max-epipolar-px D  largest distance from the epipolar line for a match, px\n"
    "                     (default 0: the matcher's default)\n"
    "  --summary          print the pipeline's counts on standard error\n"
    "\n"
    "exit status: 0 success (also with no crossing found), 1 bad input (unreadable or\n"
    "malformed stereo file or image, an image size that differs from the calibration, a\n"
    "capacity exceeded, output error), 2 usage error (or not available: a build without\n"
    "Eigen).\n";

constexpr const char* simulate_grid_usage =
    "usage: ridgeline simulate-grid --out DIR [--scene S] [--preset P] [--light L] [--bits B]\n"
    "                               [--seed N]\n"
    "\n"
    "Renders a stereo pair of the laser-grid simulator (sim/grid_scene.hpp) and writes\n"
    "DIR/left.pgm, DIR/right.pgm, DIR/stereo.json (the exact rig, as 'ridgeline grid --stereo'\n"
    "reads it) and DIR/truth.csv: one line per grid crossing (i, j) with its true point in the\n"
    "left camera's frame, its pixels in both images and whether each camera sees it\n"
    "(header i,j,X_mm,Y_mm,Z_mm,u_left,v_left,u_right,v_right,visible_left,visible_right,\n"
    "clean_left,clean_right; clean: visible and clear of occlusion and fold edges).\n"
    "\n"
    "options:\n"
    "  --out DIR          output directory (created when missing)\n"
    "  --scene S          plane (default), fold (a box edge), fold-concave, curved (a\n"
    "                     cylinder), sphere or steps (a box on a plane: occlusion, shadow)\n"
    "  --preset P         seed (default: 2048 x 2048, f 3500 px, baseline 120 mm, 1 m; the\n"
    "                     seed's setup class), compact (1280 x 1024, baseline 80 mm, 700 mm)\n"
    "                     or random (a rig drawn from --seed: 640..1280 px wide, f, baseline,\n"
    "                     distance, toe-in, roll, distortion, grid pitch and strip width)\n"
    "  --light L          normal (default), dim or none (ambient light)\n"
    "  --bits B           8 (default) or 16 (the same light, scaled to 16 bits)\n"
    "  --seed N           noise seed, and the scene's (and with random the rig's) draw\n"
    "                     (default 1; 0: the nominal scene)\n"
    "\n"
    "exit status: 0 success, 1 output error, 2 usage error (or not available: a build\n"
    "without Eigen).\n";

}  // namespace

const char* grid_usage_text(const std::string& command) {
  if (command == "grid") return grid_usage;
  if (command == "simulate-grid") return simulate_grid_usage;
  return nullptr;
}

#ifndef RIDGELINE_TOOL_HAS_CALIB

namespace {
int not_available(int argc, char** argv, const char* command) {
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(grid_usage_text(command), stdout);
      return exit_ok;
    }
  std::fprintf(stderr, "ridgeline %s: not available in this build (built without Eigen)\n", command);
  return exit_usage;
}
}  // namespace

int run_grid(int argc, char** argv) { return not_available(argc, argv, "grid"); }
int run_simulate_grid(int argc, char** argv) { return not_available(argc, argv, "simulate-grid"); }

#else

namespace {

namespace fs = std::filesystem;

// The tool's capacities: a grid of up to 64 x 64 crossings per image with room for false
// candidates, images up to tool_grid_max_width_px wide.
using tool_pipeline = stereo::grid_stereo_pipeline<stereo::grid_stereo_capacity::host>;

std::string fixed(double v, int decimals) { return io::format_fixed(v, decimals); }

// --- Overlay ----------------------------------------------------------------------------------

struct rgb_canvas {
  std::int32_t width = 0, height = 0;
  std::vector<std::uint8_t> px;

  void put(std::int32_t x, std::int32_t y, const std::uint8_t c[3]) {
    if (x < 0 || y < 0 || x >= width || y >= height) return;
    std::uint8_t* p = &px[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  }
  void circle(double cx, double cy, double r, const std::uint8_t c[3]) {
    const int steps = static_cast<int>(8 * r) + 8;
    for (int k = 0; k < steps; ++k) {
      const double a = 6.283185307179586 * k / steps;
      put(static_cast<std::int32_t>(std::lround(cx + r * std::cos(a))), static_cast<std::int32_t>(std::lround(cy + r * std::sin(a))), c);
    }
  }
  void square(double cx, double cy, std::int32_t h, const std::uint8_t c[3]) {
    const std::int32_t x = static_cast<std::int32_t>(std::lround(cx)), y = static_cast<std::int32_t>(std::lround(cy));
    for (std::int32_t k = -h; k <= h; ++k) {
      put(x + k, y - h, c);
      put(x + k, y + h, c);
      put(x - h, y + k, c);
      put(x + h, y + k, c);
    }
  }
  void cross(double cx, double cy, std::int32_t h, const std::uint8_t c[3]) {
    const std::int32_t x = static_cast<std::int32_t>(std::lround(cx)), y = static_cast<std::int32_t>(std::lround(cy));
    for (std::int32_t k = -h; k <= h; ++k) {
      put(x + k, y + k, c);
      put(x + k, y - k, c);
    }
  }
};

void paint_grey(rgb_canvas& c, const io::pgm_image& img, std::int32_t x0) {
  // 16-bit images are shown by their high 8 bits relative to maxval.
  const double scale = 255.0 / static_cast<double>(img.maxval);
  for (std::int32_t y = 0; y < img.height_px; ++y)
    for (std::int32_t x = 0; x < img.width_px; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * static_cast<std::size_t>(img.width_px) + static_cast<std::size_t>(x);
      const double v = img.wide() ? img.pixels16[k] : img.pixels8[k];
      const std::uint8_t g = static_cast<std::uint8_t>(std::lround(v * scale > 255.0 ? 255.0 : v * scale));
      const std::uint8_t col[3] = {g, g, g};
      c.put(x0 + x, y, col);
    }
}

constexpr std::uint8_t colour_matched[3] = {0, 230, 0};
constexpr std::uint8_t colour_unmatched[3] = {255, 40, 40};
constexpr std::uint8_t colour_rejected[3] = {60, 120, 255};

void draw_camera(rgb_canvas& c, const tool_pipeline& p, stereo::side s, std::int32_t x0, float spacing_px) {
  const auto& cam = p.camera(s);
  const double r = spacing_px > 0.0f ? 0.18 * spacing_px : 8.0;
  const std::int32_t h = static_cast<std::int32_t>(r * 0.7) + 1;
  for (std::size_t k = 0; k < cam.point_count; ++k) {
    const grid::crossing_point& q = cam.points[k];
    if (q.outcome != grid::refine_outcome::ok) {
      c.cross(x0 + q.candidate_u_px, q.candidate_v_px, h, colour_rejected);
      continue;
    }
    if (cam.match[k] >= 0) {
      c.circle(x0 + q.u_px, q.v_px, r, colour_matched);
      c.circle(x0 + q.u_px, q.v_px, r + 1.0, colour_matched);
    } else {
      c.square(x0 + q.u_px, q.v_px, h, colour_unmatched);
    }
  }
}

io::outcome write_overlay(const std::string& path, const io::pgm_image& l, const io::pgm_image& r, const tool_pipeline& p) {
  rgb_canvas c;
  c.width = l.width_px + r.width_px;
  c.height = l.height_px > r.height_px ? l.height_px : r.height_px;
  c.px.assign(static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height) * 3, 0);
  paint_grey(c, l, 0);
  paint_grey(c, r, l.width_px);
  draw_camera(c, p, stereo::side::left, 0, p.report().spacing_px);
  draw_camera(c, p, stereo::side::right, l.width_px, p.report().spacing_px);
  return io::write_rgb_png_file(path, c.width, c.height, c.px.data());
}

// --- Text outputs -----------------------------------------------------------------------------

std::string format_csv(const tool_pipeline& p) {
  std::string s = "i,j,u_left,v_left,u_right,v_right,X_mm,Y_mm,Z_mm\n";
  for (std::size_t k = 0; k < p.point_count(); ++k) {
    const stereo::grid_stereo_point& q = p.point(k);
    if (q.indexed) {
      s += std::to_string(q.i);
      s.push_back(',');
      s += std::to_string(q.j);
      s.push_back(',');
    } else {
      s += ",,";
    }
    s += fixed(q.u_left_px, 4) + "," + fixed(q.v_left_px, 4) + "," + fixed(q.u_right_px, 4) + "," +
         fixed(q.v_right_px, 4) + "," + fixed(q.x_mm, 4) + "," + fixed(q.y_mm, 4) + "," + fixed(q.z_mm, 4) + "\n";
  }
  return s;
}

std::string format_ply(const tool_pipeline& p) {
  return format_points_ply("ridgeline grid: matched crossings, left camera frame, mm", p.point_count(),
                           [&](std::size_t k, double& x, double& y, double& z) {
                             const stereo::grid_stereo_point& q = p.point(k);
                             x = q.x_mm;
                             y = q.y_mm;
                             z = q.z_mm;
                           });
}

void print_summary(const stereo::grid_stereo_report& r) {
  auto cam = [](const char* name, const stereo::grid_camera_report& c) {
    std::fprintf(stderr, "%s: %d candidates (%d over capacity), %d refined, %d duplicates, %d rejected", name,
                 c.candidates, c.candidate_overflow, c.refined, c.duplicates, c.candidates - c.refined - c.duplicates);
    for (int k = 1; k < stereo::refine_outcome_count; ++k)
      if (c.rejected[k] > 0)
        std::fprintf(stderr, " [%s: %d]", grid::to_string(static_cast<grid::refine_outcome>(k)), c.rejected[k]);
    std::fprintf(stderr, ", %d indexed\n", c.indexed);
  };
  std::fprintf(stderr, "spacing %.1f px, ROI radius %.1f px\n", static_cast<double>(r.spacing_px),
               static_cast<double>(r.roi_radius_px));
  cam("left", r.left);
  cam("right", r.right);
  std::fprintf(stderr, "matched %d, triangulation failed %d, point overflow %d\n", r.matched,
               r.triangulation_failed, r.point_overflow);
  for (int k = 1; k < stereo::unmatched_reason_count; ++k)
    if (r.unmatched_left[k] > 0 || r.unmatched_right[k] > 0)
      std::fprintf(stderr, "unmatched (%s): %d left, %d right\n", stereo::unmatched_reason_name(k),
                   r.unmatched_left[k], r.unmatched_right[k]);
}

template <typename Pixel>
status run_on(tool_pipeline& p, const stereo::stereo_rig& rig, const io::pgm_image& l, const io::pgm_image& r,
              const stereo::grid_stereo_config& cfg);

template <>
status run_on<std::uint8_t>(tool_pipeline& p, const stereo::stereo_rig& rig, const io::pgm_image& l,
                            const io::pgm_image& r, const stereo::grid_stereo_config& cfg) {
  return p.run(rig, l.view8(), r.view8(), cfg);
}

template <>
status run_on<std::uint16_t>(tool_pipeline& p, const stereo::stereo_rig& rig, const io::pgm_image& l,
                             const io::pgm_image& r, const stereo::grid_stereo_config& cfg) {
  return p.run(rig, l.view16(), r.view16(), cfg);
}

// An 8-bit image as 16-bit samples of the same light (x 257), so that a pair of mixed depths
// runs through one pixel type.
void widen(io::pgm_image& img) {
  if (img.wide()) return;
  img.pixels16.resize(img.pixels8.size());
  for (std::size_t k = 0; k < img.pixels8.size(); ++k) img.pixels16[k] = static_cast<std::uint16_t>(img.pixels8[k] * 257u);
  img.pixels8.clear();
  img.maxval = img.maxval * 257u;
  img.bit_depth = io::bit_depth_for_maxval(img.maxval);
}

}  // namespace

int run_grid(int argc, char** argv) {
  constexpr const char* command = "grid";
  const std::vector<option_spec> specs = {{"stereo", true},      {"left", true},     {"right", true},
                                          {"out", true},         {"strip-width-px", true},
                                          {"spacing-px", true},  {"roi-radius-px", true},
                                          {"threshold", true},   {"max-epipolar-px", true},
                                          {"summary", false}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* stereo_path = a.last("stereo");
  const std::string* left_path = a.last("left");
  const std::string* right_path = a.last("right");
  if (stereo_path == nullptr) return usage_error(command, "--stereo FILE is required");
  if (left_path == nullptr || right_path == nullptr) return usage_error(command, "--left and --right are required");

  stereo::grid_stereo_config cfg;
  struct dopt {
    const char* name;
    double lo, hi;
    float* out;
  };
  const dopt dopts[] = {{"strip-width-px", 0.0, 100.0, &cfg.strip_width_px},
                        {"spacing-px", 0.0, 2000.0, &cfg.spacing_px},
                        {"roi-radius-px", 0.0, 1000.0, &cfg.roi_radius_px},
                        {"threshold", 0.0, 4.0, &cfg.relative_threshold},
                        {"max-epipolar-px", 0.0, 100.0, &cfg.max_epipolar_px}};
  for (const dopt& o : dopts)
    if (const std::string* v = a.last(o.name)) {
      double x = 0.0;
      if (const io::outcome r = parse_double_option(*v, o.name, o.lo, o.hi, x); !r.ok()) return usage_error(command, r.error);
      *o.out = static_cast<float>(x);
    }

  io::stereo_calibration_file sf;
  if (const io::outcome o = io::read_stereo_calibration_file(*stereo_path, sf); !o.ok()) {
    std::fflush(stdout);
    std::fprintf(stderr, "ridgeline %s: %s\n", command, o.error.c_str());
    return exit_bad_input;
  }
  io::pgm_read_result lr = io::read_pgm_file(*left_path);
  if (!lr.ok()) return input_error(command, *left_path, lr.message);
  io::pgm_read_result rr = io::read_pgm_file(*right_path);
  if (!rr.ok()) return input_error(command, *right_path, rr.message);
  const stereo::camera_view* views[2] = {&sf.rig.left, &sf.rig.right};
  const io::pgm_image* imgs[2] = {&lr.image, &rr.image};
  const std::string* paths[2] = {left_path, right_path};
  for (int k = 0; k < 2; ++k)
    if (imgs[k]->width_px != views[k]->width_px || imgs[k]->height_px != views[k]->height_px)
      return input_error(command, *paths[k],
                         std::to_string(imgs[k]->width_px) + " x " + std::to_string(imgs[k]->height_px) + " px, but " +
                             *stereo_path + " calibrates the " + (k == 0 ? "left" : "right") + " camera at " +
                             std::to_string(views[k]->width_px) + " x " + std::to_string(views[k]->height_px) + " px");
  if (lr.image.wide() != rr.image.wide()) {
    widen(lr.image);
    widen(rr.image);
  }

  auto pipeline = std::make_unique<tool_pipeline>();
  const status s = lr.image.wide() ? run_on<std::uint16_t>(*pipeline, sf.rig, lr.image, rr.image, cfg)
                                   : run_on<std::uint8_t>(*pipeline, sf.rig, lr.image, rr.image, cfg);
  if (a.has("summary")) print_summary(pipeline->report());
  if (s == status::invalid_argument)
    return input_error(command, *stereo_path, "the pipeline rejected the rig or the options (invalid argument)");
  if (s == status::too_large)
    return input_error(command, *left_path, "the images are larger than the tool's capacity (" +
                                                std::to_string(stereo::grid_stereo_capacity::host::max_width_px) + " px wide)");
  if (s != status::ok && s != status::buffer_full)
    return input_error(command, *left_path, std::string("the pipeline failed: ") + to_string(s));
  // buffer_full: more crossings than the capacity; the report counts them, the rest is valid.
  if (s == status::buffer_full) std::fprintf(stderr, "ridgeline grid: warning: capacity exceeded, some crossings dropped (see --summary)\n");

  const std::string csv = format_csv(*pipeline);
  std::fwrite(csv.data(), 1, csv.size(), stdout);
  if (std::fflush(stdout) != 0) return input_error(command, "standard output", "write error");

  if (const std::string* out = a.last("out")) {
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec) return input_error(command, *out, "cannot create the directory: " + ec.message());
    const std::string ply_path = (fs::path(*out) / "points.ply").string();
    const std::string ply = format_ply(*pipeline);
    if (const io::outcome o = io::write_bytes_file(ply_path, ply.data(), ply.size()); !o.ok())
      return input_error(command, ply_path, o.error);
    const std::string png_path = (fs::path(*out) / "overlay.png").string();
    if (const io::outcome o = write_overlay(png_path, lr.image, rr.image, *pipeline); !o.ok())
      return input_error(command, png_path, o.error);
  }
  return exit_ok;
}

// --- simulate-grid ----------------------------------------------------------------------------

namespace {

bool parse_scene(const std::string& name, sim::grid_surface& out) {
  if (name == "plane") out = sim::grid_surface::plane;
  else if (name == "fold") out = sim::grid_surface::fold_convex;
  else if (name == "fold-concave") out = sim::grid_surface::fold_concave;
  else if (name == "curved") out = sim::grid_surface::cylinder;
  else if (name == "sphere") out = sim::grid_surface::sphere;
  else if (name == "steps") out = sim::grid_surface::step;
  else return false;
  return true;
}

}  // namespace

int run_simulate_grid(int argc, char** argv) {
  constexpr const char* command = "simulate-grid";
  const std::vector<option_spec> specs = {{"out", true},   {"scene", true}, {"preset", true},
                                          {"light", true}, {"bits", true},  {"seed", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  const std::string* out_dir = a.last("out");
  if (out_dir == nullptr || out_dir->empty()) return usage_error(command, "--out DIR is required");
  sim::grid_surface surface = sim::grid_surface::plane;
  if (const std::string* v = a.last("scene"); v != nullptr && !parse_scene(*v, surface))
    return usage_error(command, "unknown scene '" + *v + "' (plane, fold, fold-concave, curved, sphere or steps)");
  const std::string preset = a.last("preset") ? *a.last("preset") : "seed";
  if (preset != "seed" && preset != "compact" && preset != "random")
    return usage_error(command, "unknown preset '" + preset + "' (seed, compact or random)");
  const std::string light = a.last("light") ? *a.last("light") : "normal";
  if (light != "normal" && light != "dim" && light != "none")
    return usage_error(command, "unknown light '" + light + "' (normal, dim or none)");
  std::int64_t bits = 8, seed = 1;
  if (const io::outcome r = parse_int_options(a, {int_option{"bits", 8, 16, &bits}, int_option{"seed", 0, INT64_MAX, &seed}}); !r.ok())
    return usage_error(command, r.error);
  if (bits != 8 && bits != 16) return usage_error(command, "--bits: expected 8 or 16");

  sim::rng r(static_cast<std::uint64_t>(seed) * 0x9E3779B97F4A7C15ull + 17u);
  sim::grid_setup g = preset == "seed" ? sim::seed_grid_setup()
                      : preset == "compact" ? sim::compact_grid_setup()
                                            : sim::random_grid_setup(r, 640, 1280);
  sim::grid_scene scene = sim::make_grid_scene(surface, g.working_distance_mm, seed == 0 ? nullptr : &r);
  scene.ambient_dn = sim::ambient_dn(light == "normal" ? sim::ambient_level::normal
                                     : light == "dim"  ? sim::ambient_level::dim
                                                       : sim::ambient_level::none);
  if (sim::validate(g) != status::ok || sim::validate(scene) != status::ok)
    return usage_error(command, "the simulator rejected the setup (seed " + std::to_string(seed) + ")");

  std::error_code ec;
  const fs::path dir(*out_dir);
  fs::create_directories(dir, ec);
  if (ec) return input_error(command, *out_dir, "cannot create the directory: " + ec.message());

  const int bit_depth = static_cast<int>(bits);
  const std::uint32_t maxval = bit_depth == 8 ? 255u : 65535u;
  for (int k = 0; k < 2; ++k) {
    const stereo::camera_view& v = k == 0 ? g.rig.left : g.rig.right;
    const std::string path = (dir / (k == 0 ? "left.pgm" : "right.pgm")).string();
    const std::size_t n = static_cast<std::size_t>(v.width_px) * static_cast<std::size_t>(v.height_px);
    io::outcome o;
    if (bit_depth == 8) {
      std::vector<std::uint8_t> px(n);
      mutable_image_view<std::uint8_t> img{px.data(), v.width_px, v.height_px, v.width_px, 8};
      if (sim::render_grid_image(g, scene, k == 1 ? sim::grid_camera::right : sim::grid_camera::left, static_cast<std::uint64_t>(seed) * 2u + static_cast<std::uint64_t>(k), img) != status::ok)
        return usage_error(command, "the simulator cannot render this setup");
      o = io::write_pgm_file(path, img.view(), maxval);
    } else {
      std::vector<std::uint16_t> px(n);
      mutable_image_view<std::uint16_t> img{px.data(), v.width_px, v.height_px, v.width_px, 16};
      if (sim::render_grid_image(g, scene, k == 1 ? sim::grid_camera::right : sim::grid_camera::left, static_cast<std::uint64_t>(seed) * 2u + static_cast<std::uint64_t>(k), img) != status::ok)
        return usage_error(command, "the simulator cannot render this setup");
      o = io::write_pgm_file(path, img.view(), maxval);
    }
    if (!o.ok()) return input_error(command, path, o.error);
  }

  io::stereo_calibration_file sf;
  sf.rig = g.rig;
  const std::string rig_path = (dir / "stereo.json").string();
  if (const io::outcome o = io::write_stereo_calibration_file(rig_path, sf); !o.ok()) {
    std::fprintf(stderr, "ridgeline %s: %s\n", command, o.error.c_str());
    return exit_bad_input;
  }

  const std::size_t total = static_cast<std::size_t>(2 * g.projector.half_count_i + 1) *
                            static_cast<std::size_t>(2 * g.projector.half_count_j + 1);
  std::vector<sim::crossing_truth> truth(total);
  sim::grid_truth_summary summary;
  if (sim::grid_truth(g, scene, truth.data(), truth.size(), summary) != status::ok)
    return usage_error(command, "the simulator cannot compute the truth of this setup");
  std::string t = "i,j,X_mm,Y_mm,Z_mm,u_left,v_left,u_right,v_right,visible_left,visible_right,clean_left,clean_right\n";
  for (const sim::crossing_truth& c : truth) {
    const bool hit = (c.flags_left & sim::crossing_no_surface) == 0;
    t += std::to_string(c.i) + "," + std::to_string(c.j) + ",";
    t += hit ? fixed(c.point_mm.x(), 6) + "," + fixed(c.point_mm.y(), 6) + "," + fixed(c.point_mm.z(), 6) : std::string(",,");
    t += "," + fixed(c.u_left_px, 6) + "," + fixed(c.v_left_px, 6) + "," + fixed(c.u_right_px, 6) + "," +
         fixed(c.v_right_px, 6) + "," + (c.visible_left() ? "1" : "0") + "," + (c.visible_right() ? "1" : "0") + "," +
         (c.clean_left() ? "1" : "0") + "," + (c.clean_right() ? "1" : "0") + "\n";
  }
  const std::string truth_path = (dir / "truth.csv").string();
  if (const io::outcome o = io::write_bytes_file(truth_path, t.data(), t.size()); !o.ok())
    return input_error(command, truth_path, o.error);

  std::printf("ridgeline simulate-grid: %s on the %s preset, %d x %d px, %d-bit, %d crossings (%d visible in both), in %s\n",
              sim::to_string(surface), preset.c_str(), g.rig.left.width_px, g.rig.left.height_px, bit_depth,
              summary.crossings, summary.visible_both, out_dir->c_str());
  return exit_ok;
}

#endif

}  // namespace ridgeline::cli
