// The whole laser-grid stereo pipeline (stereo/grid_stereo.hpp) per pair of images on the
// laser-grid simulator, against the seed's own tables (binocular-laser-grid-weak-texture.txt,
// Tables 2-6) and the goals.
//
//   bench_grid_stereo [--quick] [--json FILE] [--section calibrated-rig|calibration-design|opencv]
//
// Presets: the seed's setup class (sim::seed_grid_setup: 2048 x 2048, f 3500 px, baseline
// 120 mm, 1 m, 221 crossings) and a second, different one (sim::compact_grid_setup: 1280 x 1024,
// baseline 80 mm, 700 mm, stronger distortion, rolled grid). Surfaces: plane, convex and
// concave fold, cylinder ("curved"), sphere, step (occlusion and shadow), the plane under dim
// and no ambient light. --quick: two small random rigs (640 px wide), plane and step.
//
// Figures per pair (both images, 8-bit, the pipeline's defaults: strip width and spacing
// measured, nothing tuned):
//  - visible: crossings the simulator says both cameras see (visible_left/right: on a surface,
//    inside the image, not occluded; near an edge allowed).
//  - found %: visible crossings with a 3-D point whose pixels lie within 2 px of the truth in
//    both images. Goal >= 99.5 %. false %: points not within 2 px of any visible crossing in
//    both images (or a second point of one), share of all points. Goal <= 0.2 %.
//  - RMS mm: 3-D error of the found points against the truth's point, over the clean ones
//    (clear of occlusion, shadow and fold edges: their arms lie on one face). Goal <= 0.15 mm
//    at 1 m. RMS all: every found point, those near edges included (a 2 px error there is
//    ~28 mm of depth on a small rig).
//  - dist: pairs of clean found points whose true distance lies in 350 +- 50 mm (the seed's 350 mm
//    plate, Table 5), the RMS relative error of their measured distance, per mille. Goal
//    <= 0.3 per mille; the seed reached 0.68-1.29 per mille. "-" when the scene has no such pair.
//  - time: the best of repeated runs of the whole pair on one core (steady_clock), and the
//    split: FLM (detect, both images, strip-width measure included), RCM (refine, spacing
//    estimate included), topology (index: topology and undistortion), matching and
//    triangulation. Goal <= 20 ms per pair.
//  - heap: operator new calls during the pipeline's calls (alloc_counter.hpp). Goal 0.
// The seed's figures (MATLAB, i7-8750H, per 2048 x 2048 image): FLM 99.0 % of 208 crossings
// (Table 2), 96-98 % (Table 3); absolute error 0.24-0.45 mm and 0.68-1.29 per mille on 350 mm
// (Table 5); 0.13 s FLM + 0.37 s RCM + 0.04 s reconstruction (Table 5).
// The rig: the simulator's true one ("true"), and ("calib") the rig stereo calibration
// (calib/stereo_calibrate.hpp) finds from simulated board poses per preset (the dots' true
// projections with 0.05 px noise), on the same images. The poses follow the "field" design:
// 60 poses of a 12 x 16 dot board half as wide as the view, spread across the whole view and
// tilted by 10..50 degrees. Section calibration-design compares it, on the plane scene and
// over 5 calibrations each (different poses and noise), with 30 such poses and with the
// "centre" design this benchmark used before (15 poses of a 9 x 12 board a third of the view wide, near the middle, tilted by
// 10..35 degrees): with the centre design the principal points and the relative rotation are
// poorly told apart, and the error that leaves moves all points alike. Section opencv (when OpenCV is installed): cv::
// triangulatePoints on the same matches (normalised coordinates from stereo/undistort.hpp, the
// DLT), its RMS 3-D error beside ours; with section calibration-design, cv::calibrateCamera and
// cv::stereoCalibrate on the same dots, the plane's RMS with OpenCV's rig beside ours.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../common/alloc_counter.hpp"
#include "../common/report.hpp"
#include "ridgeline/calib/stereo_calibrate.hpp"
#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/stereo_board.hpp"
#include "ridgeline/stereo/grid_stereo.hpp"

#ifdef RIDGELINE_BENCH_HAS_OPENCV
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#endif

using namespace ridgeline;

namespace {

using clock_type = std::chrono::steady_clock;
using pipeline_type = stereo::grid_stereo_pipeline<stereo::grid_stereo_capacity::seed_device>;

struct scene_case {
  const char* preset;  // "seed", "compact" or "random"
  const char* name;
  sim::grid_surface surface;
  sim::ambient_level ambient;
};

struct figures {
  int visible = 0, points = 0, found = 0, false_points = 0;
  double rms_mm = 0.0;      // clean crossings (clear of occlusion, shadow and fold edges)
  double rms_all_mm = 0.0;  // every found crossing, near edges included
  int clean_found = 0;
  int distance_pairs = 0;
  double distance_permille = 0.0, distance_mean_mm = 0.0;
  double ms_total = 0.0, ms_flm = 0.0, ms_rcm = 0.0, ms_topology = 0.0, ms_match = 0.0;
  long long heap = 0;
  double opencv_rms_mm = -1.0;
  status st = status::ok;
  stereo::grid_stereo_report report{};
};

double ms_between(clock_type::time_point a, clock_type::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

#ifdef RIDGELINE_BENCH_HAS_OPENCV
// cv::triangulatePoints (DLT) on the pipeline's matches in normalised coordinates: P_left =
// [I | 0], P_right = [R | t]. RMS 3-D error against the truth of the same found points.
double opencv_rms(const pipeline_type& p, const stereo::stereo_rig& rig, const std::vector<int>& truth_of_point,
                  const std::vector<sim::crossing_truth>& truth) {
  std::vector<cv::Point2d> l, r;
  std::vector<int> which;
  for (std::size_t k = 0; k < p.point_count(); ++k) {
    if (truth_of_point[k] < 0) continue;
    const stereo::grid_stereo_point& q = p.point(k);
    const stereo::normalized_point& a = p.camera(stereo::side::left).normalized[q.left];
    const stereo::normalized_point& b = p.camera(stereo::side::right).normalized[q.right];
    l.emplace_back(a.x, a.y);
    r.emplace_back(b.x, b.y);
    which.push_back(truth_of_point[k]);
  }
  if (l.empty()) return -1.0;
  cv::Matx34d P1(1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0), P2;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) P2(i, j) = rig.right_from_left.R(i, j);
    P2(i, 3) = rig.right_from_left.t_mm(i);
  }
  cv::Mat X;
  cv::triangulatePoints(P1, P2, l, r, X);
  X.convertTo(X, CV_64F);
  double se = 0.0;
  for (int k = 0; k < X.cols; ++k) {
    const double w = X.at<double>(3, k);
    const Eigen::Vector3d x(X.at<double>(0, k) / w, X.at<double>(1, k) / w, X.at<double>(2, k) / w);
    se += (x - truth[static_cast<std::size_t>(which[static_cast<std::size_t>(k)])].point_mm).squaredNorm();
  }
  return std::sqrt(se / X.cols);
}
#endif

// A rendered pair and its truth.
struct rendered_pair {
  std::int32_t w = 0, h = 0;
  std::vector<std::uint8_t> left, right;
  std::vector<sim::crossing_truth> truth;
  bool ok = false;
};

rendered_pair render(const sim::grid_setup& g, const sim::grid_scene& s, std::uint64_t seed) {
  rendered_pair r;
  r.w = g.rig.left.width_px;
  r.h = g.rig.left.height_px;
  r.left.assign(static_cast<std::size_t>(r.w) * static_cast<std::size_t>(r.h), 0);
  r.right = r.left;
  r.ok = sim::render_grid_pair(g, s, seed, mutable_image_view<std::uint8_t>{r.left.data(), r.w, r.h, r.w, 8},
                               mutable_image_view<std::uint8_t>{r.right.data(), r.w, r.h, r.w, 8}) == status::ok;
  r.truth.resize(static_cast<std::size_t>((2 * g.projector.half_count_i + 1) * (2 * g.projector.half_count_j + 1)));
  sim::grid_truth_summary sum;
  r.ok = r.ok && sim::grid_truth(g, s, r.truth.data(), r.truth.size(), sum) == status::ok;
  return r;
}

// A calibration design: the board and how its poses are drawn (sim/stereo_board.hpp).
struct calib_design {
  const char* name;
  int poses;
  std::int16_t rows, cols;
  double board_fraction;  ///< the board's width over the view's at the working distance
  sim::board_pose_draw draw;
};
// The benchmark's calibration, as a rig that must hold across the whole image is calibrated.
constexpr calib_design field_design{"field", 60, 12, 16, 0.50, {50.0, 0.20}};
// The same with half the poses (section calibration-design).
constexpr calib_design field_half_design{"field", 30, 12, 16, 0.50, {50.0, 0.20}};
// The benchmark's earlier one, for comparison: a smaller board near the middle of the view.
constexpr calib_design centre_design{"centre", 15, 9, 12, 0.35, {35.0, 0.10}};
constexpr int max_design_poses = 64;
constexpr int max_design_dots = 12 * 16;

// The rig from stereo calibration on simulated board poses (calib/stereo_calibrate.hpp):
// `d.poses` poses of `d`'s dot board that both cameras of `g` see whole (sim/stereo_board.hpp),
// the dots' true projections plus Gaussian noise of `noise_px` (what a board detector measures;
// rendering and detecting 120 images of 2048 x 2048 px would dominate the benchmark). Returns
// false when a step fails; `baseline_error_mm` receives |t| - |t_true|.
#ifdef RIDGELINE_BENCH_HAS_OPENCV
// cv::calibrateCamera per camera, then cv::stereoCalibrate on both (intrinsics refined, k1, k2,
// p1, p2 as ours: CALIB_FIX_K3), on the same dots; false when OpenCV fails.
bool opencv_stereo_rig(const calib::dot_grid_board& board, const calib::stereo_pose_view* views, int poses,
                       const stereo::stereo_rig& like, stereo::stereo_rig& out) {
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img[2];
  for (int k = 0; k < poses; ++k) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> l, r;
    for (std::size_t n = 0; n < views[k].left_count; ++n) {
      const calib::board_dot& a = views[k].left[n];
      const calib::board_dot& b = views[k].right[n];
      o.emplace_back(static_cast<float>(a.col * board.pitch_mm), static_cast<float>(a.row * board.pitch_mm), 0.0f);
      l.emplace_back(static_cast<float>(a.u_px), static_cast<float>(a.v_px));
      r.emplace_back(static_cast<float>(b.u_px), static_cast<float>(b.v_px));
    }
    obj.push_back(o);
    img[0].push_back(l);
    img[1].push_back(r);
  }
  const cv::Size size(like.left.width_px, like.left.height_px);
  cv::Mat K[2], D[2];
  std::vector<cv::Mat> rv, tv;
  for (int c = 0; c < 2; ++c) {
    cv::calibrateCamera(obj, img[c], size, K[c], D[c], rv, tv, cv::CALIB_FIX_K3);
    if (K[c].empty()) return false;
  }
  cv::Mat R, T, E, F;
  cv::stereoCalibrate(obj, img[0], img[1], K[0], D[0], K[1], D[1], size, R, T, E, F,
                      cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  if (R.empty() || T.empty()) return false;
  out = like;
  for (int c = 0; c < 2; ++c) {
    calib::camera_intrinsics& ci = c == 0 ? out.left.camera : out.right.camera;
    ci.fx_px = K[c].at<double>(0, 0);
    ci.fy_px = K[c].at<double>(1, 1);
    ci.cx_px = K[c].at<double>(0, 2);
    ci.cy_px = K[c].at<double>(1, 2);
    ci.k1 = D[c].at<double>(0);
    ci.k2 = D[c].at<double>(1);
    ci.p1 = D[c].at<double>(2);
    ci.p2 = D[c].at<double>(3);
    ci.k3 = 0.0;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.right_from_left.R(i, j) = R.at<double>(i, j);
    out.right_from_left.t_mm(i) = T.at<double>(i);
  }
  return true;
}
#endif

// `opencv_out`, when not null and OpenCV is built in, receives cv::stereoCalibrate's rig from the
// same dots (opencv_ok says whether it succeeded).
bool calibrated_rig(const sim::grid_setup& g, const calib_design& d, double noise_px, std::uint64_t seed,
                    stereo::stereo_rig& out, double& baseline_error_mm, double& rms_px,
                    stereo::stereo_rig* opencv_out = nullptr, bool* opencv_ok = nullptr) {
  if (d.poses > max_design_poses || d.rows * d.cols > max_design_dots) return false;
  sim::stereo_board_scene sb;
  sb.rig = g.rig;
  sb.distance_mm = g.working_distance_mm;
  sb.draw = d.draw;
  const double view_mm = g.rig.left.width_px / g.rig.left.camera.fx_px * g.working_distance_mm;
  sb.board.rows = d.rows;
  sb.board.cols = d.cols;
  sb.board.pitch_mm = d.board_fraction * view_mm / (sb.board.cols - 1);
  sb.board.dot_diameter_mm = 0.45 * sb.board.pitch_mm;
  // The rig frame: origin between the camera centres, Z towards the working point.
  const Eigen::Vector3d c_right = g.rig.right_from_left.R.transpose() * (-g.rig.right_from_left.t_mm);
  const calib::pose rig_from_left = sim::look_at(0.5 * c_right, Eigen::Vector3d(0.0, 0.0, g.working_distance_mm), 0.0);
  sb.rig_to_left.R = rig_from_left.R.transpose();
  sb.rig_to_left.t_mm = -(rig_from_left.R.transpose() * rig_from_left.t_mm);
  calib::pose board_to_left[max_design_poses];
  if (sim::make_stereo_board_poses(sb, d.poses, seed, board_to_left) != status::ok) return false;
  static calib::board_dot dots[max_design_poses][2][max_design_dots];
  calib::stereo_pose_view views[max_design_poses];
  sim::rng r(seed * 7u + 1u);
  for (int k = 0; k < d.poses; ++k) {
    for (int side = 0; side < 2; ++side) {
      const calib::pose p = sim::board_to_camera(sb, board_to_left[k], side);
      const calib::camera_intrinsics& cam = side == 0 ? g.rig.left.camera : g.rig.right.camera;
      int n = 0;
      for (int row = 0; row < sb.board.rows; ++row)
        for (int col = 0; col < sb.board.cols; ++col) {
          const Eigen::Vector3d xb(col * sb.board.pitch_mm, row * sb.board.pitch_mm, 0.0);
          double u = 0.0, v = 0.0;
          if (!sim::project_camera_point(cam, p.R * xb + p.t_mm, u, v)) return false;
          calib::board_dot& dot = dots[k][side][n++];
          dot.row = static_cast<std::int16_t>(row);
          dot.col = static_cast<std::int16_t>(col);
          dot.u_px = u + noise_px * r.normal();
          dot.v_px = v + noise_px * r.normal();
        }
      if (side == 0) {
        views[k].left = dots[k][0];
        views[k].left_count = static_cast<std::size_t>(n);
      } else {
        views[k].right = dots[k][1];
        views[k].right_count = static_cast<std::size_t>(n);
      }
    }
  }
  static calib::stereo_calib_report<max_design_poses> rep;
  if (calib::stereo_calibrate<max_design_poses>(sb.board, views, static_cast<std::size_t>(d.poses), g.rig.left.width_px,
                                                g.rig.left.height_px, g.rig.right.width_px, g.rig.right.height_px, out,
                                                rep) != status::ok)
    return false;
  baseline_error_mm = out.right_from_left.t_mm.norm() - g.rig.right_from_left.t_mm.norm();
  rms_px = 0.5 * (rep.camera[0].reprojection_rms_px + rep.camera[1].reprojection_rms_px);
#ifdef RIDGELINE_BENCH_HAS_OPENCV
  if (opencv_out != nullptr && opencv_ok != nullptr) *opencv_ok = opencv_stereo_rig(sb.board, views, d.poses, g.rig, *opencv_out);
#else
  (void)opencv_out;
  if (opencv_ok != nullptr) *opencv_ok = false;
#endif
  return true;
}

figures run_case(pipeline_type& p, const rendered_pair& img, const stereo::stereo_rig& rig, int runs, bool with_opencv) {
  figures f;
  if (!img.ok) {
    f.st = status::invalid_argument;
    return f;
  }
  const std::int32_t w = img.w, h = img.h;
  const image_view<std::uint8_t> L(img.left.data(), w, h, w), R(img.right.data(), w, h, w);
  const std::vector<sim::crossing_truth>& truth = img.truth;

  // Timed runs, stage by stage; the figures come from the last run (all runs are identical).
  const stereo::grid_stereo_config cfg{};
  double best = 1e30;
  for (int k = 0; k < runs; ++k) {
    const long long heap0 = bench::heap_allocations.load();
    const clock_type::time_point t0 = clock_type::now();
    status st = p.begin(rig, cfg);
    bool full = false;
    const auto keep = [&](status x) {
      if (x == status::buffer_full) full = true;
      else if (x != status::ok && st == status::ok) st = x;
    };
    keep(p.detect(stereo::side::left, L));
    keep(p.detect(stereo::side::right, R));
    const clock_type::time_point t1 = clock_type::now();
    keep(p.refine(stereo::side::left, L));
    keep(p.refine(stereo::side::right, R));
    const clock_type::time_point t2 = clock_type::now();
    keep(p.index(stereo::side::left));
    keep(p.index(stereo::side::right));
    const clock_type::time_point t3 = clock_type::now();
    keep(p.match_and_triangulate());
    const clock_type::time_point t4 = clock_type::now();
    f.heap = bench::heap_allocations.load() - heap0;
    f.st = st == status::ok && full ? status::buffer_full : st;
    const double total = ms_between(t0, t4);
    if (total < best) {
      best = total;
      f.ms_total = total;
      f.ms_flm = ms_between(t0, t1);
      f.ms_rcm = ms_between(t1, t2);
      f.ms_topology = ms_between(t2, t3);
      f.ms_match = ms_between(t3, t4);
    }
  }
  f.report = p.report();

  // Truth association: each point to the nearest crossing visible in both, within 2 px in both.
  std::vector<int> hits(truth.size(), 0), truth_of_point(p.point_count(), -1);
  for (const sim::crossing_truth& t : truth) f.visible += t.visible_left() && t.visible_right() ? 1 : 0;
  f.points = static_cast<int>(p.point_count());
  double se = 0.0, se_all = 0.0;
  for (std::size_t k = 0; k < p.point_count(); ++k) {
    const stereo::grid_stereo_point& q = p.point(k);
    int best_t = -1;
    double bd = 1e30;
    for (std::size_t t = 0; t < truth.size(); ++t) {
      if (!truth[t].visible_left() || !truth[t].visible_right()) continue;
      const double d = std::hypot(truth[t].u_left_px - q.u_left_px, truth[t].v_left_px - q.v_left_px);
      if (d < bd) {
        bd = d;
        best_t = static_cast<int>(t);
      }
    }
    if (best_t < 0 || bd > 2.0 ||
        std::hypot(truth[static_cast<std::size_t>(best_t)].u_right_px - q.u_right_px,
                   truth[static_cast<std::size_t>(best_t)].v_right_px - q.v_right_px) > 2.0 ||
        hits[static_cast<std::size_t>(best_t)]++ > 0) {
      ++f.false_points;
      continue;
    }
    truth_of_point[k] = best_t;
    ++f.found;
    const sim::crossing_truth& t = truth[static_cast<std::size_t>(best_t)];
    const double e2 = (Eigen::Vector3d(q.x_mm, q.y_mm, q.z_mm) - t.point_mm).squaredNorm();
    se_all += e2;
    if (t.clean_left() && t.clean_right()) {
      se += e2;
      ++f.clean_found;
    }
  }
  f.rms_mm = f.clean_found > 0 ? std::sqrt(se / f.clean_found) : 0.0;
  f.rms_all_mm = f.found > 0 ? std::sqrt(se_all / f.found) : 0.0;

  // Distances of ~350 mm between found points (the seed's plate, Table 5).
  double de = 0.0, dl = 0.0;
  for (std::size_t a = 0; a < p.point_count(); ++a) {
    if (truth_of_point[a] < 0) continue;
    for (std::size_t b = a + 1; b < p.point_count(); ++b) {
      if (truth_of_point[b] < 0) continue;
      const sim::crossing_truth& ca = truth[static_cast<std::size_t>(truth_of_point[a])];
      const sim::crossing_truth& cb = truth[static_cast<std::size_t>(truth_of_point[b])];
      if (!ca.clean_left() || !ca.clean_right() || !cb.clean_left() || !cb.clean_right()) continue;
      const Eigen::Vector3d ta = ca.point_mm, tb = cb.point_mm;
      const double d_true = (ta - tb).norm();
      if (std::fabs(d_true - 350.0) > 50.0) continue;
      const stereo::grid_stereo_point& qa = p.point(a);
      const stereo::grid_stereo_point& qb = p.point(b);
      const double d = (Eigen::Vector3d(qa.x_mm, qa.y_mm, qa.z_mm) - Eigen::Vector3d(qb.x_mm, qb.y_mm, qb.z_mm)).norm();
      const double rel = (d - d_true) / d_true * 1000.0;
      de += rel * rel;
      dl += d_true;
      ++f.distance_pairs;
    }
  }
  if (f.distance_pairs > 0) {
    f.distance_permille = std::sqrt(de / f.distance_pairs);
    f.distance_mean_mm = dl / f.distance_pairs;
  }
#ifdef RIDGELINE_BENCH_HAS_OPENCV
  if (with_opencv) f.opencv_rms_mm = opencv_rms(p, rig, truth_of_point, truth);
#else
  (void)with_opencv;
#endif
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt =
      bench::parse_options(argc, argv, "[--quick] [--json FILE] [--section calibrated-rig|calibration-design|opencv]");
  if (!opt.ok) return 2;
  using sim::ambient_level;
  using sim::grid_surface;
  std::vector<scene_case> cases = {
      {"seed", "plane", grid_surface::plane, ambient_level::normal},
      {"seed", "fold", grid_surface::fold_convex, ambient_level::normal},
      {"seed", "fold concave", grid_surface::fold_concave, ambient_level::normal},
      {"seed", "curved", grid_surface::cylinder, ambient_level::normal},
      {"seed", "sphere", grid_surface::sphere, ambient_level::normal},
      {"seed", "steps", grid_surface::step, ambient_level::normal},
      {"seed", "plane dim", grid_surface::plane, ambient_level::dim},
      {"seed", "plane no light", grid_surface::plane, ambient_level::none},
      {"compact", "plane", grid_surface::plane, ambient_level::normal},
      {"compact", "fold", grid_surface::fold_convex, ambient_level::normal},
      {"compact", "curved", grid_surface::cylinder, ambient_level::normal},
      {"compact", "steps", grid_surface::step, ambient_level::normal},
      {"compact", "plane dim", grid_surface::plane, ambient_level::dim},
      {"compact", "plane no light", grid_surface::plane, ambient_level::none},
  };
  if (opt.quick)
    cases = {{"random", "plane", grid_surface::plane, ambient_level::normal},
             {"random", "steps", grid_surface::step, ambient_level::normal}};
  const int runs = opt.quick ? 3 : 7;
#ifdef RIDGELINE_BENCH_HAS_OPENCV
  const bool opencv = opt.runs("opencv"), opencv_built = true;
#else
  const bool opencv = false, opencv_built = false;
#endif

  // The pipeline with the device capacities of the seed's cameras, allocated once.
  std::unique_ptr<pipeline_type> p(new pipeline_type());
  std::printf("Laser-grid stereo pipeline (stereo/grid_stereo.hpp), whole pair, true and calibrated rig; storage %zu bytes "
              "(grid_stereo_capacity::seed_device)\n",
              sizeof(pipeline_type));
  const bool main_table = opt.section.empty() || opt.section == "calibrated-rig" || opt.section == "opencv";
  if (main_table) {
    std::printf("%-8s %-15s %-5s %9s %7s %6s %7s %7s %8s %8s %6s %7s %8s %6s %6s %6s %6s %5s %s\n", "preset", "scene", "rig", "size",
                "visible", "found", "rate %", "false %", "RMS mm", "RMS all", "pairs", "dist %o", "ms/pair", "FLM", "RCM", "topo",
                "match", "heap", "goals");
    std::printf("%-8s %-15s %-5s %9s %7s %6s %7s %7s %8s %8s %6s %7s %8s %6s %6s %6s %6s %5s %s\n", "seed", "Tables 2-5", "",
                "2048x2048", "208", "206", "99.0", "-", "0.24-0.45", "-", "6", "0.7-1.3", "1040", "260", "740", "-", "40", "-",
                "(per pair: twice the seed's per-image FLM and RCM)");
  }
  bench::json_rows json;
  const bool with_calibrated = opt.runs("calibrated-rig") || opt.section.empty();
  std::string calibrated_for;
  bool calibrated_ok = false;
  stereo::stereo_rig calibrated{};
  double baseline_error_mm = 0.0, calib_rms_px = 0.0;
  std::uint64_t seed = 5000;
  sim::rng r(424242u);
  bool all_met = true;
  for (const scene_case& sc : cases) {
    if (!main_table) break;
    const std::string preset = sc.preset;
    const sim::grid_setup g = preset == "seed"      ? sim::seed_grid_setup()
                              : preset == "compact" ? sim::compact_grid_setup()
                                                    : sim::random_grid_setup(r, 640, 640);
    sim::grid_scene s = sim::make_grid_scene(sc.surface, g.working_distance_mm);
    s.ambient_dn = sim::ambient_dn(sc.ambient);
    const rendered_pair img = render(g, s, ++seed);
    // The calibrated rig, once per preset (the same boards for every scene of it); a random
    // rig is drawn per scene.
    if (preset != calibrated_for || preset == "random") {
      calibrated_for = preset;
      calibrated_ok = with_calibrated &&
                      calibrated_rig(g, field_design, 0.05, 77u + seed, calibrated, baseline_error_mm, calib_rms_px);
      if (with_calibrated)
        std::printf("%-8s stereo calibration, design %s (%d poses, %dx%d dots), 0.05 px dot noise: %s, reprojection "
                    "RMS %.3f px, baseline error %+.4f mm\n",
                    sc.preset, field_design.name, field_design.poses, field_design.rows, field_design.cols,
                    calibrated_ok ? "ok" : "FAILED", calib_rms_px, baseline_error_mm);
    }
    for (int which = 0; which < 2; ++which) {
    if (which == 1 && !calibrated_ok) continue;
    const char* rig_name = which == 0 ? "true" : "calib";
    const figures f = run_case(*p, img, which == 0 ? g.rig : calibrated, runs, opencv && which == 0);
    if (f.st != status::ok) std::fprintf(stderr, "%s %s: pipeline status %s\n", sc.preset, sc.name, to_string(f.st));
    const double rate = f.visible > 0 ? 100.0 * f.found / f.visible : 0.0;
    const double fp = f.points > 0 ? 100.0 * f.false_points / f.points : 0.0;
    const bool at_1m = preset == "seed";
    const bool met = rate >= 99.5 && fp <= 0.2 && (!at_1m || f.rms_mm <= 0.15) &&
                     (f.distance_pairs == 0 || f.distance_permille <= 0.3) && f.ms_total <= 20.0 && f.heap == 0;
    all_met = all_met && met;
    char size[32], dist[32];
    std::snprintf(size, sizeof size, "%dx%d", g.rig.left.width_px, g.rig.left.height_px);
    if (f.distance_pairs > 0) std::snprintf(dist, sizeof dist, "%.3f", f.distance_permille);
    else std::snprintf(dist, sizeof dist, "-");
    std::string goals;
    if (rate < 99.5) goals += " found";
    if (fp > 0.2) goals += " false";
    if (at_1m && f.rms_mm > 0.15) goals += " RMS";
    if (f.distance_pairs > 0 && f.distance_permille > 0.3) goals += " dist";
    if (f.ms_total > 20.0) goals += " time";
    if (f.heap != 0) goals += " heap";
    std::printf("%-8s %-15s %-5s %9s %7d %6d %7.2f %7.2f %8.4f %8.4f %6d %7s %8.2f %6.2f %6.2f %6.2f %6.2f %5lld %s\n",
                sc.preset, sc.name, rig_name, size, f.visible, f.found, rate, fp, f.rms_mm, f.rms_all_mm, f.distance_pairs, dist, f.ms_total,
                f.ms_flm, f.ms_rcm, f.ms_topology, f.ms_match, f.heap,
                goals.empty() ? "met" : ("NOT met:" + goals).c_str());
    if (f.opencv_rms_mm >= 0.0)
      std::printf("%-8s %-15s   OpenCV triangulatePoints (DLT) on the same matches: RMS %.4f mm (ours on the same points, RMS all: %.4f)\n", "",
                  "", f.opencv_rms_mm, f.rms_all_mm);
    json.begin_row();
    json.add("preset", sc.preset);
    json.add("scene", sc.name);
    json.add("rig", rig_name);
    json.add("width_px", static_cast<long long>(g.rig.left.width_px));
    json.add("height_px", static_cast<long long>(g.rig.left.height_px));
    json.add("status", to_string(f.st));
    json.add("visible", static_cast<long long>(f.visible));
    json.add("points", static_cast<long long>(f.points));
    json.add("found", static_cast<long long>(f.found));
    json.add("found_percent", rate);
    json.add("false_percent", fp);
    json.add("rms_mm", f.rms_mm);
    json.add("rms_all_mm", f.rms_all_mm);
    json.add("clean_found", static_cast<long long>(f.clean_found));
    json.add("distance_pairs", static_cast<long long>(f.distance_pairs));
    json.add("distance_mean_mm", f.distance_mean_mm);
    json.add("distance_rms_permille", f.distance_permille);
    json.add("ms_per_pair", f.ms_total);
    json.add("ms_flm", f.ms_flm);
    json.add("ms_rcm", f.ms_rcm);
    json.add("ms_topology", f.ms_topology);
    json.add("ms_match_triangulate", f.ms_match);
    json.add("heap_allocations", f.heap);
    json.add("candidates_left", static_cast<long long>(f.report.left.candidates));
    json.add("candidates_right", static_cast<long long>(f.report.right.candidates));
    json.add("refined_left", static_cast<long long>(f.report.left.refined));
    json.add("refined_right", static_cast<long long>(f.report.right.refined));
    json.add("indexed_left", static_cast<long long>(f.report.left.indexed));
    json.add("matched", static_cast<long long>(f.report.matched));
    json.add("strip_width_px", static_cast<double>(f.report.strip_width_px));
    json.add("spacing_px", static_cast<double>(f.report.spacing_px));
    json.add("opencv_rms_mm", f.opencv_rms_mm);
    json.add("goals_met", met);
    }
  }
  if (main_table)
    std::printf("goals: found >= 99.5 %%, false <= 0.2 %%, RMS <= 0.15 mm at 1 m (seed preset), distance <= 0.3 per "
                "mille, <= 20 ms per pair, 0 heap: %s\n",
                all_met ? "all met" : "not all met (see the rows)");

  // Section calibration-design: the absolute error on the plane scene with the rig of each of
  // several calibrations (different poses and dot noise) per design.
  if (opt.runs("calibration-design")) {
    const int calibrations = opt.quick ? 2 : 5;
    std::printf("\nCalibration design: plane scene, RMS mm over the clean found points with the rig of each of %d "
                "calibrations (0.05 px dot noise, new poses and noise each)\n",
                calibrations);
    std::printf("%-8s %-7s %5s %6s %7s %6s %6s  %s\n", "preset", "design", "poses", "dots", "board", "tilt", "shift",
                "RMS mm per calibration | median  max");
    const std::vector<std::string> presets =
        opt.quick ? std::vector<std::string>{"random"} : std::vector<std::string>{"seed", "compact"};
    bool field_met = true;
    for (const std::string& preset : presets) {
      const sim::grid_setup g = preset == "seed"      ? sim::seed_grid_setup()
                                : preset == "compact" ? sim::compact_grid_setup()
                                                      : sim::random_grid_setup(r, 640, 640);
      const sim::grid_scene s = sim::make_grid_scene(grid_surface::plane, g.working_distance_mm);
      const rendered_pair img = render(g, s, ++seed);
      for (const calib_design* d : {&centre_design, &field_half_design, &field_design}) {
        std::vector<double> rms;
        std::string each, each_cv;
        for (int c = 0; c < calibrations; ++c) {
          stereo::stereo_rig rig{}, cv_rig{};
          double be = 0.0, rp = 0.0;
          bool cv_ok = false;
          char buf[32];
          if (!calibrated_rig(g, *d, 0.05, 9001u + 131u * static_cast<std::uint64_t>(c), rig, be, rp,
                              opencv_built ? &cv_rig : nullptr, &cv_ok)) {
            each += " FAILED";
            rms.push_back(1e30);
            continue;
          }
          const figures f = run_case(*p, img, rig, 1, false);
          rms.push_back(f.st == status::ok ? f.rms_mm : 1e30);
          std::snprintf(buf, sizeof buf, " %.4f", rms.back());
          each += buf;
          if (opencv_built) {
            const figures fc = run_case(*p, img, cv_rig, 1, false);
            std::snprintf(buf, sizeof buf, " %.4f", cv_ok && fc.st == status::ok ? fc.rms_mm : -1.0);
            each_cv += buf;
          }
        }
        std::vector<double> sorted = rms;
        std::sort(sorted.begin(), sorted.end());
        const double median = sorted[sorted.size() / 2], worst = sorted.back();
        if (preset == "seed" && d == &field_design && worst > 0.15) field_met = false;
        char dots[16], board[16];
        std::snprintf(dots, sizeof dots, "%dx%d", d->rows, d->cols);
        std::snprintf(board, sizeof board, "%.0f %%", 100.0 * d->board_fraction);
        std::printf("%-8s %-7s %5d %6s %7s %6.0f %6.2f %s | %.4f %.4f\n", preset.c_str(), d->name, d->poses, dots, board,
                    d->draw.max_tilt_deg, d->draw.max_shift, each.c_str(), median, worst);
        if (opencv_built)
          std::printf("%-8s %-7s   cv::stereoCalibrate on the same dots:%s\n", "", "", each_cv.c_str());
        json.begin_row();
        json.add("section", "calibration-design");
        json.add("preset", preset);
        json.add("design", d->name);
        json.add("poses", static_cast<long long>(d->poses));
        json.add("calibrations", static_cast<long long>(calibrations));
        json.add("rms_mm_median", median);
        json.add("rms_mm_max", worst);
      }
    }
    if (!opt.quick)
      std::printf("goal RMS <= 0.15 mm at 1 m (seed preset) with the field design, every calibration: %s\n",
                  field_met ? "met" : "NOT met");
  }
  if (!opt.json_path.empty() &&
      !json.write(opt.json_path, "bench_grid_stereo",
                  {{"rig", "true"}, {"quick", opt.quick ? "1" : "0"}, {"storage_bytes", std::to_string(sizeof(pipeline_type))}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return 0;
}
