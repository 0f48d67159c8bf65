// Rotating-laser calibration (calib/rotating_laser.hpp) on rendered board frames
// (sim/sweep_board.hpp): random geometries (f 600..2000 px at 640 px width, 250..600 mm,
// random laser axis offset and tilt, step, board poses, distortion), two board layouts, the
// uniform and the per-frame angle model, with and without the board line fit of seed section
// 3.1. Errors of every frame's plane against the truth: the angle between the normals, and the
// distance error at the working distance (the truth plane's point nearest (0, 0, z), z the
// points' mean depth, against the estimated plane); the step against the truth; the joint fit's
// RMS; time of the calibration alone (points in, model out), one core.
//
// --quick: 2 geometries per layout, for CTest.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/rotating_laser.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/sweep_board.hpp"

namespace {

using namespace ridgeline;
using namespace ridgeline::calib;

constexpr int W = 320, H = 240, frames = 8, poses = 3;

struct layout {
  const char* name;
  int rows, cols;
};

struct points_set {
  sim::sweep_board_setup su;
  std::vector<laser_board_point> with_line, without_line;
  std::size_t outliers = 0;
};

bool simulate(std::uint64_t seed, const layout& lay, points_set& out) {
  if (sim::make_sweep_board_setup(seed, W, H, frames, poses, out.su, lay.rows, lay.cols) != status::ok) return false;
  static board_detector<16384, 2048, 256> det;
  static frame_extractor<std::uint8_t, 512> fx;
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  if (fx.configure(cfg) != status::ok) return false;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(W * H));
  std::vector<sim::dot_truth> dt(static_cast<std::size_t>(lay.rows * lay.cols));
  std::vector<sim::stripe_truth> st(W);
  std::vector<stripe_point> prof(W);
  const std::size_t cap = static_cast<std::size_t>(poses * frames * W);
  out.with_line.assign(cap, laser_board_point{});
  out.without_line.assign(cap, laser_board_point{});
  std::size_t n1 = 0, n2 = 0;
  for (std::int32_t p = 0; p < poses; ++p) {
    const mutable_image_view<std::uint8_t> view{img.data(), W, H, W, 8};
    if (sim::render_board_image(out.su.scene, out.su.board_to_camera[p], seed * 31 + p, view, dt.data(), dt.size()) != status::ok)
      return false;
    board_dot dots[256];
    const board_detection d = det.detect(image_view<std::uint8_t>(img.data(), W, H, W), out.su.scene.board,
                                         board_detect_config{}, dots, 256);
    if (!d.ok()) return false;
    pose bp;
    two_step_report<4> tr;
    if (two_step_board_pose(out.su.scene.board, out.su.scene.camera, dots, static_cast<std::size_t>(d.found), bp, tr) != status::ok)
      return false;
    for (std::int32_t f = 0; f < frames; ++f) {
      if (sim::render_sweep_board_frame(out.su.scene, out.su.board_to_camera[p], out.su.laser, f, seed * 977 + p * 101 + f,
                                        view, st.data(), st.size()) != status::ok)
        return false;
      if (fx.extract(image_view<std::uint8_t>(img.data(), W, H, W), prof.data(), prof.size()) != status::ok) return false;
      profile_points_report rep;
      board_points_from_profile(out.su.scene.camera, bp, p, f, stripe_axis::cols, prof.data(), prof.size(), true,
                                out.with_line.data(), cap, &n1, &rep);
      out.outliers += rep.outliers;
      board_points_from_profile(out.su.scene.camera, bp, p, f, stripe_axis::cols, prof.data(), prof.size(), false,
                                out.without_line.data(), cap, &n2);
    }
  }
  out.with_line.resize(n1);
  out.without_line.resize(n2);
  return true;
}

struct stats {
  std::vector<double> angle_deg, dist_mm, step_rel, rms_mm, ms;
  int failed = 0;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1) + 0.5)];
}
double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}

void evaluate(const points_set& ps, const std::vector<laser_board_point>& pts, laser_angles mode, stats& st) {
  static rotating_laser_report<256> rep;
  rotating_laser_options opt;
  opt.angles = mode;
  sweep::rotating_laser est;
  const auto t0 = std::chrono::steady_clock::now();
  const status s = rotating_laser_calibrate<256>(pts.data(), pts.size(), est, rep, opt);
  const auto t1 = std::chrono::steady_clock::now();
  if (s != status::ok) { ++st.failed; return; }
  st.ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  st.rms_mm.push_back(rep.rms_mm);
  double z = 0.0;
  for (const laser_board_point& p : pts) z += p.x_mm[2];
  z /= static_cast<double>(pts.size());
  const Eigen::Vector3d kt(ps.su.laser.axis_dir), ke(est.axis_dir);
  const double sign = kt.dot(ke) > 0.0 ? 1.0 : -1.0;
  st.step_rel.push_back(std::fabs(sign * est.step_rad - ps.su.laser.step_rad) / std::fabs(ps.su.laser.step_rad));
  for (std::int32_t f = 0; f < frames; ++f) {
    const sweep::frame_plane t = sweep::plane_of_frame(ps.su.laser, f);
    const sweep::frame_plane e = calibrated_plane(est, rep, f);
    st.angle_deg.push_back(plane_angle_rad(t, e) * 180.0 / 3.14159265358979323846);
    const Eigen::Vector3d n(t.n[0], t.n[1], t.n[2]), q(0.0, 0.0, z);
    const Eigen::Vector3d x = q - n * (n.dot(q) - t.d_mm);
    st.dist_mm.push_back(std::fabs(e.n[0] * x.x() + e.n[1] * x.y() + e.n[2] * x.z() - e.d_mm));
  }
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  const int geometries = opt.quick ? 2 : 20;
  const layout layouts[2] = {{"9x7", 7, 9}, {"5x4", 4, 5}};
  bench::json_rows json;
  std::printf("Rotating-laser calibration, %d random geometries per layout, %dx%d px, %d poses x %d frames, noise 2 DN\n",
              geometries, W, H, poses, frames);
  std::printf("%-6s %-10s %-5s %5s %10s %10s %10s %10s %10s %9s %8s\n", "board", "angles", "line", "fail", "ang rms",
              "ang p95", "dist rms", "dist p95", "step rel", "fit rms", "ms");
  std::printf("%-6s %-10s %-5s %5s %10s %10s %10s %10s %10s %9s %8s\n", "", "", "", "", "deg", "deg", "mm", "mm", "",
              "mm", "");
  for (const layout& lay : layouts) {
    stats s_uni, s_pf, s_noline;
    int sim_failed = 0;
    for (int g = 0; g < geometries; ++g) {
      points_set ps;
      if (!simulate(1000 + static_cast<std::uint64_t>(g) + (lay.rows == 4 ? 500 : 0), lay, ps)) { ++sim_failed; continue; }
      evaluate(ps, ps.with_line, laser_angles::uniform, s_uni);
      evaluate(ps, ps.with_line, laser_angles::per_frame, s_pf);
      evaluate(ps, ps.without_line, laser_angles::uniform, s_noline);
    }
    struct row { const char* angles; const char* line; stats* st; };
    const row rows[3] = {{"uniform", "yes", &s_uni}, {"per-frame", "yes", &s_pf}, {"uniform", "no", &s_noline}};
    for (const row& r : rows) {
      const stats& st = *r.st;
      std::printf("%-6s %-10s %-5s %5d %10.4f %10.4f %10.4f %10.4f %10.5f %9.4f %8.2f\n", lay.name, r.angles, r.line,
                  st.failed + sim_failed, rms(st.angle_deg), percentile(st.angle_deg, 0.95), rms(st.dist_mm),
                  percentile(st.dist_mm, 0.95), rms(st.step_rel), rms(st.rms_mm), percentile(st.ms, 0.5));
      json.begin_row();
      json.add("board", lay.name);
      json.add("angles", r.angles);
      json.add("line_fit", std::string(r.line) == "yes");
      json.add("failed", static_cast<long long>(st.failed + sim_failed));
      json.add("angle_rms_deg", rms(st.angle_deg));
      json.add("angle_p95_deg", percentile(st.angle_deg, 0.95));
      json.add("distance_rms_mm", rms(st.dist_mm));
      json.add("distance_p95_mm", percentile(st.dist_mm, 0.95));
      json.add("step_rel_rms", rms(st.step_rel));
      json.add("fit_rms_mm", rms(st.rms_mm));
      json.add("median_ms", percentile(st.ms, 0.5));
    }
  }
  std::printf("ang: angle between the frame's true and estimated plane normals; dist: distance error at the\n"
              "working distance; step rel: |step error| / step; fit rms: the joint fit's point-plane RMS;\n"
              "ms: the calibration alone (median); fail: set-ups that could not be simulated or calibrated.\n");
  if (!opt.json_path.empty() && !json.write(opt.json_path, "bench_sweep_calib", {{"quick", opt.quick ? "1" : "0"}}))
    return 1;
  return 0;
}
