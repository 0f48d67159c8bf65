// ridgeline fuse: the whole laser-sweep chain on recorded frames (issue 15 item 5): separation
// and extraction per frame (seed section 3.3), triangulation with each frame's laser plane
// (section 3.1), normals from the averaged restored background (section 3.2), their
// integration and the fusion with the laser points plus the attenuation loop (section 3.4);
// host/sweep_separation.hpp and host/sweep_fusion.hpp do the work. Writes depth.pfm,
// points.ply and depth.png.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"
#include "depth_picture.hpp"
#include "points_ply.hpp"

#ifdef RIDGELINE_TOOL_HAS_HOST
#include "ridgeline/host/sweep_fusion.hpp"
#include "ridgeline/host/sweep_separation.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/frame_folder.hpp"
#include "ridgeline/io/laser_planes_file.hpp"
#include "ridgeline/io/lights_file.hpp"
#include "ridgeline/io/pfm.hpp"
#include "ridgeline/io/ppm.hpp"
#endif

namespace ridgeline::cli {

namespace {

constexpr const char* fuse_usage =
    "usage: ridgeline fuse --calib CAMERA.json --lasers LASERS.csv --frames DIR --lights FILE.json\n"
    "                      --out OUTDIR\n"
    "\n"
    "The whole laser-sweep chain: DIR holds frame_<n>.ppm (sweep order by n, leading zeros\n"
    "allowed), the sweep of a static scene (8 or 16 bits, all the calibration's size). Each frame\n"
    "is separated (keyframe restoration) and its laser centres extracted, one per image row; each\n"
    "centre is triangulated with its frame's plane from LASERS.csv (frame,nx,ny,nz,d_mm); the\n"
    "normals come from the average of the restored backgrounds with the lights of FILE.json, are\n"
    "integrated (DCT Poisson) and anchored to the laser points, weighted by the distance to the\n"
    "nearest laser line; the fused depth gives each pixel its range for the Beer-Lambert\n"
    "correction and the normals are solved once more. CAMERA.json is a calibration file (its\n"
    "camera part and image size are used).\n"
    "\n"
    "Writes OUTDIR/depth.pfm (1-channel PFM, camera-frame Z in mm, NaN where unknown),\n"
    "OUTDIR/points.ply (the fused points, camera frame, mm) and OUTDIR/depth.png (viridis with a\n"
    "colour bar labelled in mm), and prints a summary.\n"
    "\n"
    "exit status: 0 success, 1 bad input (an unreadable or malformed file, frames of different\n"
    "sizes or not the calibration's, a frame without a plane, no laser found), 2 usage error.\n";

}  // namespace

const char* fuse_usage_text(const std::string& command) { return command == "fuse" ? fuse_usage : nullptr; }

#ifndef RIDGELINE_TOOL_HAS_HOST

int run_fuse(int argc, char** argv) {
  for (int i = 2; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(fuse_usage, stdout);
      return exit_ok;
    }
  std::fprintf(stderr, "ridgeline fuse: not available in this build (built without FFTW or Eigen)\n");
  return exit_usage;
}

#else

namespace {

namespace fs = std::filesystem;
constexpr const char* command = "fuse";
constexpr std::size_t max_sweep_frames = 4096;

template <typename Pixel>
int fuse_frames(const std::vector<io::ppm_image>& images, const std::vector<std::string>& paths,
                const std::vector<std::int32_t>& numbers, const calib::camera_intrinsics& camera,
                const photometric::light_set& lights, const std::vector<sweep::frame_plane>& planes,
                const std::string& lights_path, const std::string& out_dir) {
  std::vector<rgb_view<Pixel>> views;
  for (const io::ppm_image& im : images) {
    if constexpr (sizeof(Pixel) == 1)
      views.push_back(im.view8());
    else
      views.push_back(im.view16());
  }
  const std::int32_t w = images[0].width_px, h = images[0].height_px;
  const int bits = images[0].bit_depth;
  sweep::keyframe_config kc;  // the laser's colour is not known: equal weights, thresholds automatic
  extractor_config ec;
  ec.gradient_threshold_dn = 4 << (bits > 8 ? bits - 8 : 0);  // the separated image has no background
  host::sweep_separation_result<Pixel> sep;
  if (io::outcome o = host::separate_sweep(views, numbers, kc, ec, sep); !o.ok())
    return input_error(command, paths[0], o.error);
  if (sep.centres.empty()) return input_error(command, paths[0], "no laser centre found in any frame");
  std::unique_ptr<host::sweep_fusion> chain;
  if (io::outcome o = host::sweep_fusion::create(camera, lights, w, h, bits, host::sweep_fusion_config{}, chain); !o.ok())
    return input_error(command, lights_path, o.error);
  host::sweep_fusion_result r;
  if (io::outcome o = chain->run(rgb_view<Pixel>(sep.background.data(), w, h, 3 * w, bits), sep.centres, planes, r);
      !o.ok())
    return input_error(command, paths[0], o.error);
  // Outputs.
  std::error_code mk;
  fs::create_directories(out_dir, mk);
  if (mk) return input_error(command, out_dir, "cannot create the directory: " + mk.message());
  const std::string pfm = (fs::path(out_dir) / "depth.pfm").string();
  if (io::outcome o = io::write_pfm_file(pfm, w, h, 1, r.depth_mm.data(), r.depth_mm.size()); !o.ok())
    return input_error(command, pfm, o.error);
  std::vector<std::size_t> known;
  for (std::size_t i = 0; i < r.depth_mm.size(); ++i)
    if (std::isfinite(r.depth_mm[i])) known.push_back(i);
  const host::pixel_rays& rays = chain->rays();
  const std::string ply = format_points_ply("ridgeline fuse: fused depth, camera frame, mm", known.size(),
                                            [&](std::size_t k, double& x, double& y, double& z) {
                                              const std::size_t i = known[k];
                                              z = r.depth_mm[i];
                                              x = rays.x[i] * z;
                                              y = rays.y[i] * z;
                                            });
  const std::string ply_path = (fs::path(out_dir) / "points.ply").string();
  if (io::outcome o = io::write_bytes_file(ply_path, ply.data(), ply.size()); !o.ok())
    return input_error(command, ply_path, o.error);
  const depth_picture pic = render_depth_picture(w, h, r.depth_mm.data());
  const std::string png = (fs::path(out_dir) / "depth.png").string();
  if (io::outcome o = io::write_rgb_png_file(png, pic.width_px, pic.height_px, pic.rgb.data()); !o.ok())
    return input_error(command, png, o.error);
  const double pct = 100.0 * static_cast<double>(known.size()) / static_cast<double>(r.depth_mm.size());
  std::printf("frames: %zu of %d x %d px, %d bits\n", images.size(), w, h, bits);
  std::printf("laser centres: %zu (%d without a plane, %d not triangulated), %d used, %d outliers\n",
              sep.centres.size(), r.centres_without_plane, r.centres_not_triangulated, r.report.points_used,
              r.report.points_outliers);
  std::printf("normals: %d px; fused depth: %zu px (%.1f %%), %.2f .. %.2f mm\n", r.normal_pixels, known.size(), pct,
              pic.z_min_mm, pic.z_max_mm);
  std::printf("regions: %d (%d without a laser point: %d px left unknown); %d px left unknown beside cuts, "
              "%d px given their region's median\n",
              r.report.regions, r.report.regions_unanchored, r.report.pixels_unanchored, r.report.pixels_at_cuts,
              r.report.pixels_region_filled);
  std::printf("time (one core): separation + extraction %.1f ms per frame, fusion %.0f ms\n", sep.per_frame_ms,
              r.timing.total_ms);
  std::printf("written: %s, %s, %s\n", pfm.c_str(), ply_path.c_str(), png.c_str());
  return exit_ok;
}

}  // namespace

int run_fuse(int argc, char** argv) {
  parsed_args a;
  const int early = parse_command_args(argc, argv, command,
                                       {{"calib", true}, {"lasers", true}, {"frames", true}, {"lights", true}, {"out", true}},
                                       a);
  if (early >= 0) return early;
  for (const char* name : {"calib", "lasers", "frames", "lights", "out"})
    if (!a.has(name)) return usage_error(command, std::string("--") + name + " is required");
  const std::string calib_path = *a.last("calib"), lasers_path = *a.last("lasers"), frames_dir = *a.last("frames"),
                    lights_path = *a.last("lights"), out_dir = *a.last("out");
  io::calibration_file cal;
  if (io::outcome o = io::read_calibration_file(calib_path, cal); !o.ok()) return input_error(command, calib_path, o.error);
  std::vector<sweep::frame_plane> planes;
  if (io::outcome o = io::read_laser_planes_file(lasers_path, planes); !o.ok())
    return input_error(command, lasers_path, o.error);
  photometric::light_set lights;
  if (io::outcome o = io::read_lights_file(lights_path, lights); !o.ok()) return input_error(command, lights_path, o.error);
  // The frame folder (io/frame_folder.hpp): frame_<n>.ppm sorted by n.
  std::vector<io::frame_file> folder;
  if (io::outcome o = io::list_frame_folder(frames_dir, folder); !o.ok()) {
    std::fflush(stdout);
    std::fprintf(stderr, "ridgeline %s: %s\n", command, o.error.c_str());
    return exit_bad_input;
  }
  if (folder.size() < 3 || folder.size() > max_sweep_frames)
    return input_error(command, frames_dir,
                       std::to_string(folder.size()) + " frames; a sweep needs 3 to " + std::to_string(max_sweep_frames));
  std::vector<std::string> paths;
  std::vector<std::int32_t> numbers;
  for (const io::frame_file& f : folder) {
    paths.push_back(f.path);
    numbers.push_back(f.frame);
  }
  // Every frame needs its plane.
  std::map<std::int32_t, bool> has_plane;
  for (const sweep::frame_plane& p : planes) has_plane[p.frame] = true;
  for (std::size_t k = 0; k < numbers.size(); ++k)
    if (!has_plane.count(numbers[k]))
      return input_error(command, lasers_path, "no plane for frame " + std::to_string(numbers[k]) + " (" +
                                                   fs::path(paths[k]).filename().string() + ")");
  std::vector<io::ppm_image> images;
  images.reserve(paths.size());
  for (std::size_t k = 0; k < paths.size(); ++k) {
    io::ppm_read_result rr = io::read_ppm_file(paths[k]);
    if (!rr.ok()) return input_error(command, paths[k], rr.message);
    const io::ppm_image& first = k == 0 ? rr.image : images[0];
    if (rr.image.width_px != first.width_px || rr.image.height_px != first.height_px || rr.image.maxval != first.maxval)
      return input_error(command, paths[k],
                         std::to_string(rr.image.width_px) + " x " + std::to_string(rr.image.height_px) + " px, maxval " +
                             std::to_string(rr.image.maxval) + ", but " + fs::path(paths[0]).filename().string() +
                             " is " + std::to_string(first.width_px) + " x " + std::to_string(first.height_px) +
                             " px, maxval " + std::to_string(first.maxval) + ": frames of different sizes or depths");
    if (rr.image.width_px != cal.cal.image_width_px || rr.image.height_px != cal.cal.image_height_px)
      return input_error(command, paths[k],
                         std::to_string(rr.image.width_px) + " x " + std::to_string(rr.image.height_px) +
                             " px, but the calibration " + calib_path + " is for " +
                             std::to_string(cal.cal.image_width_px) + " x " + std::to_string(cal.cal.image_height_px) +
                             " px");
    images.push_back(std::move(rr.image));
  }
  if (images[0].wide())
    return fuse_frames<std::uint16_t>(images, paths, numbers, cal.cal.camera, lights, planes, lights_path, out_dir);
  return fuse_frames<std::uint8_t>(images, paths, numbers, cal.cal.camera, lights, planes, lights_path, out_dir);
}

#endif

}  // namespace ridgeline::cli
