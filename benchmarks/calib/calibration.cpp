// Calibration on rendered images, both methods on the same simulated scene (sim::
// default_calib_scene: camera, distortion, laser plane and platform known):
//   auto      the lifting-platform method (auto_calibrate): 8 steps of 2 mm, one board image
//             and one laser image per step;
//   two-step  the classic method (two_step_calibrate): 15 free board poses with a laser image
//             each, then the board on the platform at Z = 0 for the world frame;
//   opencv    (when built with OpenCV) cv::calibrateCamera on the two-step set's detected dots,
//             a least-squares laser plane through its stripe points and cv::solvePnP on the
//             world board: the classic method done by OpenCV, on the same detected points.
// Every image goes through the head's own board detector and stripe extractor.
//
// Evaluation on an independent test set: laser images of the platform at Z = 0, 1, ..., 14 mm
// (new noise). For every image column with a stripe:
//   calib-only  the TRUE stripe centre (u, v) mapped with the calibration, against the true
//               world point: the error due to the calibration alone;
//   chain       the EXTRACTED centre mapped: what the sensor reports.
// Reprojection RMS is compared with the dot localisation error (detected centroid against the
// area centroid of the rendered dot's projected outline): the "noise level" of the dots in
// pixels. (Against the projected centre the error is 3x larger: the perspective shift of
// circular dots, which both solvers model: camera_model.hpp, circle_centre_normalized.)
//
// Sweep (issue 11, item 5): both methods over seeded random sensors (sim/random_sensor.hpp:
// image size, field of view, lens, stand-off, triangulation angle, roll, board, lift, poses and
// noise drawn per seed), on model-consistent observations without rendering, through the same
// harness as tests/calib/calib_sweep_test.cpp (tests/calib/calib_sweep.hpp; definitions there).
// ratio = RMS 3-D error of the calibration on held-out stripe pixels / that of the TRUE
// calibration on the same pixels; good: converged with ratio <= 2. Sensor i is seed 1 + i.
//
//   bench_calibration [--quick] [--json FILE] [--sweep N] [--sweep-only]
//     --sweep N      sensors in the sweep (default 200, --quick 10; 0: no sweep)
//     --sweep-only   the sweep alone, without the rendered scene
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "../../tests/calib/calib_sweep.hpp"
#include "../common/alloc_counter.hpp"
#include "../common/report.hpp"
#include "ridgeline/calib/auto_calib.hpp"
#include "ridgeline/calib/board_detect.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/two_step.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/calib_poses.hpp"
#include "ridgeline/sim/calib_render.hpp"
#include "ridgeline/sim/calib_scene.hpp"

#ifdef RIDGELINE_BENCH_HAS_OPENCV
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#endif

using namespace ridgeline;

namespace {

using clock_type = std::chrono::steady_clock;
constexpr std::size_t max_poses = 64;

// ---- stack high-water mark: paint a region below the caller's frame, run, count ---------
constexpr std::size_t stack_probe_bytes = 2u << 20;
constexpr unsigned char stack_paint = 0xA5;

__attribute__((noinline)) void paint_stack() {
  unsigned char b[stack_probe_bytes];
  volatile unsigned char* p = b;
  for (std::size_t i = 0; i < stack_probe_bytes; ++i) p[i] = stack_paint;
  asm volatile("" : : "r"(p) : "memory");
}
// Bytes of the probe region that were overwritten since paint_stack (from the same caller).
__attribute__((noinline)) std::size_t stack_used() {
  unsigned char b[stack_probe_bytes];
  volatile unsigned char* p = b;
  asm volatile("" : "+r"(p) : : "memory");  // what lies there is unknown to the compiler
  std::size_t i = 0;
  while (i < stack_probe_bytes && p[i] == stack_paint) ++i;
  return stack_probe_bytes - i;
}

struct step_data {
  std::vector<calib::board_dot> dots;
  std::vector<calib::image_point> stripe;
};

struct detect_stats {
  double sum_sq_px = 0.0;       // Euclidean, detected against the projected dot centre
  double sum_sq_area_px = 0.0;  // ... against the area centroid of the projected outline
  std::size_t n = 0;
  double rms() const { return n ? std::sqrt(sum_sq_px / static_cast<double>(n)) : 0.0; }
  double rms_area() const { return n ? std::sqrt(sum_sq_area_px / static_cast<double>(n)) : 0.0; }
};

class image_pipeline {
 public:
  image_pipeline(const sim::calib_scene& s)
      : s_(s), px_(static_cast<std::size_t>(s.width_px) * s.height_px),
        view_{px_.data(), s.width_px, s.height_px, s.width_px, 8},
        dt_(static_cast<std::size_t>(s.board.rows * s.board.cols)), lt_(static_cast<std::size_t>(s.width_px)),
        pts_(static_cast<std::size_t>(s.width_px)) {
    extractor_config cfg;
    cfg.axis = stripe_axis::cols;  // the default scene's stripe runs along u
    (void)ex_->configure(cfg);
  }
  mutable_image_view<std::uint8_t>& view() { return view_; }
  std::vector<sim::dot_truth>& dot_truth() { return dt_; }
  std::vector<sim::stripe_truth>& stripe_truth() { return lt_; }

  bool detect(std::vector<calib::board_dot>& dots, detect_stats& ds) {
    dots.assign(dt_.size(), calib::board_dot{});
    const calib::board_detection det = det_->detect(view_.view(), s_.board, calib::board_detect_config{}, dots.data(), dots.size());
    if (!det.ok()) return false;
    dots.resize(static_cast<std::size_t>(det.found));
    for (const calib::board_dot& d : dots) {
      const sim::dot_truth& t = dt_[static_cast<std::size_t>(d.row * s_.board.cols + d.col)];
      ds.sum_sq_px += (d.u_px - t.u_px) * (d.u_px - t.u_px) + (d.v_px - t.v_px) * (d.v_px - t.v_px);
      ds.sum_sq_area_px += (d.u_px - t.area_u_px) * (d.u_px - t.area_u_px) + (d.v_px - t.area_v_px) * (d.v_px - t.area_v_px);
      ++ds.n;
    }
    return true;
  }
  // Measured stripe centres (u = column, v = sub-pixel row); also v_by_column (NaN: none).
  bool extract(std::vector<calib::image_point>& out, std::vector<double>* v_by_column = nullptr) {
    if (ex_->extract(view_.view(), pts_.data(), pts_.size()) != status::ok) return false;
    out.clear();
    if (v_by_column) v_by_column->assign(pts_.size(), std::nan(""));
    for (std::size_t u = 0; u < pts_.size(); ++u) {
      if (pts_[u].source != point_source::measured) continue;
      out.push_back(calib::image_point{static_cast<double>(u), pts_[u].x.px()});
      if (v_by_column) (*v_by_column)[u] = pts_[u].x.px();
    }
    return true;
  }

 private:
  sim::calib_scene s_;
  std::vector<std::uint8_t> px_;
  mutable_image_view<std::uint8_t> view_;
  std::vector<sim::dot_truth> dt_;
  std::vector<sim::stripe_truth> lt_;
  std::vector<stripe_point> pts_;
  std::unique_ptr<calib::board_detector<>> det_ = std::make_unique<calib::board_detector<>>();
  std::unique_ptr<frame_extractor<std::uint8_t, 2048, 8>> ex_ = std::make_unique<frame_extractor<std::uint8_t, 2048, 8>>();
};

struct test_point {
  double u_px, v_true_px, v_extracted_px;  // v_extracted NaN when the extractor found none
  double x_mm, y_mm, z_mm;                 // truth, in the calibration's world frame
};

struct error_stats {
  double sum_sq = 0.0, max = 0.0;
  std::size_t n = 0, failed = 0;
  void add(double e) { sum_sq += e * e; max = std::max(max, e); ++n; }
  double rms() const { return n ? std::sqrt(sum_sq / static_cast<double>(n)) : 0.0; }
};

struct method_result {
  bool ok = false;
  std::string why;
  calib::sensor_calibration cal;
  double reprojection_rms_px = 0.0, reprojection_max_px = 0.0;
  int iterations = 0;
  double time_ms = 0.0;
  std::size_t stack_bytes = 0;
  long long heap_allocations = 0;
  error_stats calib_only_um, chain_um;
};

void evaluate(method_result& m, const std::vector<test_point>& test) {
  if (!m.ok) return;
  for (const test_point& t : test) {
    const result<Eigen::Vector3d> a = calib::map_to_world(m.cal, t.u_px, t.v_true_px);
    const Eigen::Vector3d truth(t.x_mm, t.y_mm, t.z_mm);
    if (a) m.calib_only_um.add((*a - truth).norm() * 1000.0);
    else ++m.calib_only_um.failed;
    if (std::isnan(t.v_extracted_px)) continue;
    const result<Eigen::Vector3d> b = calib::map_to_world(m.cal, t.u_px, t.v_extracted_px);
    if (b) m.chain_um.add((*b - truth).norm() * 1000.0);
    else ++m.chain_um.failed;
  }
}

struct run_data {
  std::vector<step_data> lift, poses;
  std::vector<calib::board_dot> world;
  std::vector<double> lift_z_mm;
  std::vector<test_point> test;
  detect_stats lift_dots, pose_dots;
  std::size_t max_stack_input = 0;
};

bool render_all(const sim::calib_scene& s, std::uint64_t seed, run_data& d, std::string& why) {
  image_pipeline p(s);
  const double origin[3] = {s.board_origin_x_mm, s.board_origin_y_mm, 0.0};
  // Lifting platform.
  d.lift.assign(static_cast<std::size_t>(s.lift_steps), step_data{});
  for (std::int32_t i = 0; i < s.lift_steps; ++i) {
    const std::uint64_t sd = seed + 2u * static_cast<std::uint64_t>(i);
    if (sim::render_lift_board(s, i, sd, p.view(), p.dot_truth().data(), p.dot_truth().size()) != status::ok ||
        !p.detect(d.lift[static_cast<std::size_t>(i)].dots, d.lift_dots)) { why = "lift board " + std::to_string(i); return false; }
    if (sim::render_lift_laser(s, i, sd + 1u, p.view(), p.stripe_truth().data(), p.stripe_truth().size()) != status::ok ||
        !p.extract(d.lift[static_cast<std::size_t>(i)].stripe)) { why = "lift laser " + std::to_string(i); return false; }
    d.lift_z_mm.push_back(sim::lift_z_mm(s, i));
  }
  // Free poses.
  sim::free_pose_sequence seq;
  if (sim::make_free_poses(s, 15, seed, seq) != status::ok) { why = "free poses"; return false; }
  d.poses.assign(static_cast<std::size_t>(seq.count), step_data{});
  for (std::int32_t k = 0; k < seq.count; ++k) {
    const std::uint64_t sd = seed + 100u + 2u * static_cast<std::uint64_t>(k);
    const calib::pose& bp = seq.board_to_camera[static_cast<std::size_t>(k)];
    if (sim::render_board_image(s, bp, sd, p.view(), p.dot_truth().data(), p.dot_truth().size()) != status::ok ||
        !p.detect(d.poses[static_cast<std::size_t>(k)].dots, d.pose_dots)) { why = "pose board " + std::to_string(k); return false; }
    if (sim::render_laser_image(s, bp, seq.laser_in_camera, sd + 1u, p.view(), p.stripe_truth().data(),
                                p.stripe_truth().size()) != status::ok ||
        !p.extract(d.poses[static_cast<std::size_t>(k)].stripe)) { why = "pose laser " + std::to_string(k); return false; }
  }
  detect_stats world_stats;
  if (sim::render_lift_board(s, 0, seed + 1000003u, p.view(), p.dot_truth().data(), p.dot_truth().size()) != status::ok ||
      !p.detect(d.world, world_stats)) { why = "world board"; return false; }
  // Test set: Z = 0, 1, ..., 14 mm.
  sim::calib_scene e = s;
  e.lift_step_mm = 1.0;
  e.lift_steps = 15;
  std::vector<calib::image_point> unused;
  std::vector<double> v_by_col;
  for (std::int32_t i = 0; i < e.lift_steps; ++i) {
    if (sim::render_lift_laser(e, i, seed + 5000u + static_cast<std::uint64_t>(i), p.view(), p.stripe_truth().data(),
                               p.stripe_truth().size()) != status::ok || !p.extract(unused, &v_by_col)) { why = "test laser"; return false; }
    for (std::size_t u = 0; u < p.stripe_truth().size(); ++u) {
      const sim::stripe_truth& t = p.stripe_truth()[u];
      if (!t.present) continue;
      d.test.push_back(test_point{static_cast<double>(u), t.v_px, v_by_col[u], t.point_mm[0] - origin[0],
                                  t.point_mm[1] - origin[1], t.point_mm[2] - origin[2]});
    }
  }
  return true;
}

template <typename F>
void timed(method_result& m, int repeats, F&& f) {
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const long long a0 = bench::heap_allocations.load();
    paint_stack();
    const auto t0 = clock_type::now();
    f();
    const auto t1 = clock_type::now();
    m.stack_bytes = std::max(m.stack_bytes, stack_used());
    m.heap_allocations = std::max(m.heap_allocations, bench::heap_allocations.load() - a0);
    best = std::min(best, std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  m.time_ms = best;
}

method_result run_auto(const sim::calib_scene& s, const run_data& d, int repeats, std::size_t& workspace_bytes) {
  method_result m;
  std::vector<calib::platform_step> steps(d.lift.size());
  std::size_t total = 0;
  for (std::size_t i = 0; i < d.lift.size(); ++i) {
    steps[i] = calib::platform_step{d.lift_z_mm[i], d.lift[i].dots.data(), d.lift[i].dots.size(),
                                    d.lift[i].stripe.data(), d.lift[i].stripe.size()};
    total += d.lift[i].stripe.size();
  }
  std::vector<calib::stripe_sample> ws(total);
  workspace_bytes = ws.size() * sizeof(calib::stripe_sample);
  calib::auto_calib_report rep;
  status st = status::ok;
  timed(m, repeats, [&] {
    st = calib::auto_calibrate(s.board, steps.data(), steps.size(), s.width_px, s.height_px, ws.data(), ws.size(), m.cal, rep);
  });
  m.ok = st == status::ok;
  m.why = calib::to_string(rep.issue);
  m.reprojection_rms_px = rep.reprojection_rms_px;
  m.reprojection_max_px = rep.reprojection_max_px;
  m.iterations = rep.iterations;
  return m;
}

method_result run_two_step(const sim::calib_scene& s, const run_data& d, int repeats) {
  method_result m;
  std::vector<calib::board_pose_view> views(d.poses.size());
  for (std::size_t k = 0; k < d.poses.size(); ++k)
    views[k] = calib::board_pose_view{d.poses[k].dots.data(), d.poses[k].dots.size(), d.poses[k].stripe.data(),
                                      d.poses[k].stripe.size()};
  auto rep = std::make_unique<calib::two_step_report<max_poses>>();
  status st = status::ok;
  timed(m, repeats, [&] {
    st = calib::two_step_calibrate<max_poses>(s.board, views.data(), views.size(), d.world.data(), d.world.size(),
                                              s.width_px, s.height_px, m.cal, *rep);
  });
  m.ok = st == status::ok;
  m.why = calib::to_string(rep->issue);
  m.reprojection_rms_px = rep->reprojection_rms_px;
  m.reprojection_max_px = rep->reprojection_max_px;
  m.iterations = rep->iterations;
  return m;
}

#ifdef RIDGELINE_BENCH_HAS_OPENCV
// The classic method with OpenCV: calibrateCamera (k1, k2, p1, p2, k3), the laser plane fitted
// (total least squares) to the stripe points back-projected onto each pose's board plane, the
// world pose by solvePnP on the world board.
method_result run_opencv(const sim::calib_scene& s, const run_data& d, int repeats) {
  method_result m;
  const auto board_point = [&](const calib::board_dot& b) {
    return cv::Point3f(static_cast<float>(b.col * s.board.pitch_mm), static_cast<float>(b.row * s.board.pitch_mm), 0.0f);
  };
  std::vector<std::vector<cv::Point3f>> obj(d.poses.size());
  std::vector<std::vector<cv::Point2f>> img(d.poses.size());
  for (std::size_t k = 0; k < d.poses.size(); ++k)
    for (const calib::board_dot& b : d.poses[k].dots) {
      obj[k].push_back(board_point(b));
      img[k].push_back(cv::Point2f(static_cast<float>(b.u_px), static_cast<float>(b.v_px)));
    }
  bool ok = true;
  double rms = 0.0;
  timed(m, repeats, [&] {
    cv::Mat K, dist;
    std::vector<cv::Mat> rvecs, tvecs;
    rms = cv::calibrateCamera(obj, img, cv::Size(s.width_px, s.height_px), K, dist, rvecs, tvecs, 0,
                              cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
    // Laser plane.
    std::vector<cv::Point3d> pts;
    for (std::size_t k = 0; k < d.poses.size(); ++k) {
      if (d.poses[k].stripe.empty()) continue;
      cv::Mat R;
      cv::Rodrigues(rvecs[k], R);
      const cv::Vec3d n(R.at<double>(0, 2), R.at<double>(1, 2), R.at<double>(2, 2));
      const cv::Vec3d t(tvecs[k].at<double>(0), tvecs[k].at<double>(1), tvecs[k].at<double>(2));
      const double dd = n.dot(t);
      std::vector<cv::Point2d> in, und;
      for (const calib::image_point& q : d.poses[k].stripe) in.emplace_back(q.u_px, q.v_px);
      cv::undistortPoints(in, und, K, dist, cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-14));
      for (const cv::Point2d& q : und) {
        const cv::Vec3d ray(q.x, q.y, 1.0);
        const double sc = dd / n.dot(ray);
        pts.emplace_back(ray[0] * sc, ray[1] * sc, ray[2] * sc);
      }
    }
    cv::Mat P(static_cast<int>(pts.size()), 3, CV_64F);
    cv::Vec3d mean(0, 0, 0);
    for (const cv::Point3d& q : pts) mean += cv::Vec3d(q.x, q.y, q.z);
    mean /= static_cast<double>(pts.size());
    for (int i = 0; i < P.rows; ++i) {
      P.at<double>(i, 0) = pts[static_cast<std::size_t>(i)].x - mean[0];
      P.at<double>(i, 1) = pts[static_cast<std::size_t>(i)].y - mean[1];
      P.at<double>(i, 2) = pts[static_cast<std::size_t>(i)].z - mean[2];
    }
    cv::Mat w, u, vt;
    cv::SVD::compute(P, w, u, vt);
    cv::Vec3d n(vt.at<double>(2, 0), vt.at<double>(2, 1), vt.at<double>(2, 2));
    double dd = n.dot(mean);
    if (dd < 0) { n = -n; dd = -dd; }
    // World pose.
    std::vector<cv::Point3f> wobj;
    std::vector<cv::Point2f> wimg;
    for (const calib::board_dot& b : d.world) {
      wobj.push_back(board_point(b));
      wimg.push_back(cv::Point2f(static_cast<float>(b.u_px), static_cast<float>(b.v_px)));
    }
    cv::Mat rw, tw, Rw;
    ok = cv::solvePnP(wobj, wimg, K, dist, rw, tw, false, cv::SOLVEPNP_ITERATIVE);
    cv::Rodrigues(rw, Rw);
    calib::sensor_calibration& c = m.cal;
    c.camera.fx_px = K.at<double>(0, 0);
    c.camera.fy_px = K.at<double>(1, 1);
    c.camera.cx_px = K.at<double>(0, 2);
    c.camera.cy_px = K.at<double>(1, 2);
    c.camera.k1 = dist.at<double>(0);
    c.camera.k2 = dist.at<double>(1);
    c.camera.p1 = dist.at<double>(2);
    c.camera.p2 = dist.at<double>(3);
    c.camera.k3 = dist.at<double>(4);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) c.world_to_camera.R(i, j) = Rw.at<double>(i, j);
      c.world_to_camera.t_mm(i) = tw.at<double>(i);
      c.laser_in_camera.n(i) = n[i];
    }
    c.laser_in_camera.d_mm = dd;
    c.image_width_px = s.width_px;
    c.image_height_px = s.height_px;
  });
  m.ok = ok;
  m.why = ok ? "ok" : "solvePnP failed";
  m.reprojection_rms_px = rms;
  m.reprojection_max_px = std::nan("");
  m.iterations = -1;
  return m;
}
#endif

struct summary {
  const char* name;
  int runs = 0, failed = 0;
  double reproj_rms = 0.0, reproj_max = 0.0, calib_rms = 0.0, calib_max = 0.0, chain_rms = 0.0, chain_max = 0.0;
  double time_ms = 0.0, stack_kb = 0.0;
  long long heap = 0;
  int iterations = 0;
  void add(const method_result& m) {
    ++runs;
    if (!m.ok) { ++failed; return; }
    reproj_rms += m.reprojection_rms_px;
    reproj_max = std::max(reproj_max, m.reprojection_max_px);
    calib_rms += m.calib_only_um.sum_sq;
    calib_max = std::max(calib_max, m.calib_only_um.max);
    chain_rms += m.chain_um.sum_sq;
    chain_max = std::max(chain_max, m.chain_um.max);
    n_calib += m.calib_only_um.n;
    n_chain += m.chain_um.n;
    time_ms = std::max(time_ms, m.time_ms);
    stack_kb = std::max(stack_kb, static_cast<double>(m.stack_bytes) / 1024.0);
    heap = std::max(heap, m.heap_allocations);
    iterations = std::max(iterations, m.iterations);
  }
  std::size_t n_calib = 0, n_chain = 0;
};

// ---- the seeded geometry sweep ----------------------------------------------------------

void print_sweep(std::size_t n, bench::json_rows& json) {
  namespace sweep = calib_sweep;
  constexpr std::uint64_t first = 1;
  auto ws = std::make_unique<sweep::workspace>();
  auto sums = std::make_unique<sweep::summary[]>(2);
  sums[0].m = sweep::method::auto_lift;
  sums[1].m = sweep::method::two_step;
  std::size_t generator_failures = 0;
  std::vector<std::string> examples[2];
  char geometry[768];
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t seed = sweep::case_seed(first, i);
    if (sweep::prepare(*ws, seed) != status::ok) { ++generator_failures; continue; }
    for (int m = 0; m < 2; ++m) {
      const sweep::case_result r = sweep::run(*ws, m ? sweep::method::two_step : sweep::method::auto_lift);
      sums[m].add(r);
      if (r.cls != sweep::outcome::good && (r.cls != sweep::outcome::flagged || r.ratio > sweep::good_ratio) &&
          examples[m].size() < 4) {
        sweep::describe(ws->sensor, geometry, sizeof geometry);
        char buf[1024];
        char why[96];
        if (r.cls == sweep::outcome::failed) std::snprintf(why, sizeof why, "%s", calib::to_string(r.issue));
        else std::snprintf(why, sizeof why, "ratio %.3f, predicted %.3f", r.ratio, r.predicted_ratio);
        std::snprintf(buf, sizeof buf, "%s, %s: %s",
                      r.cls == sweep::outcome::bad ? "converged but bad" : (r.cls == sweep::outcome::flagged ? "flagged" : "failed"),
                      why, geometry);
        examples[m].push_back(buf);
      }
    }
  }
  std::printf("\nSweep: %zu random sensors (seeds %llu..%llu, sim/random_sensor.hpp), model-consistent observations;\n"
              "ratio = RMS 3-D error on held-out stripe pixels / that of the true calibration on the same pixels.\n\n",
              n, static_cast<unsigned long long>(first), static_cast<unsigned long long>(first + n - 1));
  std::printf("flagged = returned with calib_warning::imprecise or ill_determined (the self-check's stated cause);\n"
              "bad = returned without a warning and beyond 2x; 'unflagged' ratios are over the results without a warning.\n\n");
  std::printf("| method | sensors | good (ratio <= 2) | flagged (beyond 2x) | bad | failed | failure causes | unflagged "
              "ratio median | p95 | worst | all ratio p95 | worst | Z ratio median | CPU ms median | CPU ms p95 |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (int m = 0; m < 2; ++m) {
    const sweep::summary& s = sums[m];
    const sweep::figures f = sweep::figures_of(s);
    char causes[512];
    sweep::format_causes(s, causes, sizeof causes);
    std::printf("| %s | %zu | %zu | %zu (%zu) | %zu | %zu | %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f | %.0f |\n",
                sweep::to_string(s.m), s.cases, s.good, s.flagged, s.flagged_beyond, s.bad, s.failed, causes,
                f.clean_median, f.clean_p95, f.clean_worst, f.ratio_p95, f.ratio_worst, f.z_ratio_median, f.ms_median,
                f.ms_p95);
    json.begin_row();
    json.add("section", "sweep");
    json.add("method", sweep::to_string(s.m));
    json.add("sensors", static_cast<long long>(s.cases));
    json.add("first_seed", static_cast<long long>(first));
    json.add("good", static_cast<long long>(s.good));
    json.add("converged_bad", static_cast<long long>(s.bad));
    json.add("flagged", static_cast<long long>(s.flagged));
    json.add("flagged_beyond_2x", static_cast<long long>(s.flagged_beyond));
    json.add("unflagged_ratio_median", f.clean_median);
    json.add("unflagged_ratio_p95", f.clean_p95);
    json.add("unflagged_ratio_worst", f.clean_worst);
    json.add("failed", static_cast<long long>(s.failed));
    for (std::size_t k = 1; k < sweep::issue_count; ++k) {
      if (!s.by_issue[k]) continue;
      const std::string key = std::string("failed_") + sweep::issue_name(static_cast<calib::calib_issue>(k));
      json.add(key.c_str(), static_cast<long long>(s.by_issue[k]));
    }
    json.add("ratio_median", f.ratio_median);
    json.add("ratio_p95", f.ratio_p95);
    json.add("ratio_worst", f.ratio_worst);
    json.add("z_ratio_median", f.z_ratio_median);
    json.add("z_ratio_p95", f.z_ratio_p95);
    json.add("z_ratio_worst", f.z_ratio_worst);
    json.add("cpu_ms_median", f.ms_median);
    json.add("cpu_ms_p95", f.ms_p95);
  }
  if (generator_failures) std::printf("\ngenerator failures (sensors left out): %zu\n", generator_failures);
  for (int m = 0; m < 2; ++m)
    for (const std::string& e : examples[m]) std::printf("%s %s\n", sweep::to_string(sums[m].m), e.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  // The sweep's own options, taken out before the common ones are parsed.
  long sweep_cases = -1;
  bool sweep_only = false;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--sweep") && i + 1 < argc) sweep_cases = std::strtol(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--sweep-only")) sweep_only = true;
    else argv[kept++] = argv[i];
  }
  const bench::options opt = bench::parse_options(kept, argv, "[--quick] [--json FILE] [--sweep N] [--sweep-only]");
  if (!opt.ok) return 2;
  if (sweep_cases < 0) sweep_cases = opt.quick ? 10 : 200;
  if (sweep_only) {
    bench::json_rows json;
    if (sweep_cases > 0) print_sweep(static_cast<std::size_t>(sweep_cases), json);
    if (!opt.json_path.empty() && !json.write(opt.json_path, "calibration", {})) return 1;
    return 0;
  }
  const int runs = opt.quick ? 1 : 5;
  const int repeats = opt.quick ? 1 : 3;
  const sim::calib_scene s = sim::default_calib_scene();
  std::printf("Calibration on rendered images of the default scene (%d x %d px, fx %.0f px, k1 %.2f, k2 %.2f,\n"
              "board %dx%d dots pitch %.0f mm, laser plane Y = 34.5 mm, camera 150 mm up, 30 deg tilt).\n"
              "auto: %d lifting steps of %.0f mm; two-step: 15 free poses + the world board; %d noise seeds.\n"
              "Test set: laser images at Z = 0..14 mm (1 mm), new noise; errors are 3-D distances.\n\n",
              s.width_px, s.height_px, s.camera.fx_px, s.camera.k1, s.camera.k2, s.board.rows, s.board.cols,
              s.board.pitch_mm, s.lift_steps, s.lift_step_mm, runs);
  summary sums[3] = {{"auto"}, {"two-step"}, {"opencv"}};
  detect_stats lift_dots, pose_dots;
  std::size_t workspace_bytes = 0, test_points = 0;
  for (int r = 0; r < runs; ++r) {
    run_data d;
    std::string why;
    if (!render_all(s, 1000u * static_cast<std::uint64_t>(r + 1), d, why)) {
      std::fprintf(stderr, "bench_calibration: rendering or detection failed: %s\n", why.c_str());
      return 1;
    }
    lift_dots.sum_sq_px += d.lift_dots.sum_sq_px;
    lift_dots.n += d.lift_dots.n;
    pose_dots.sum_sq_px += d.pose_dots.sum_sq_px;
    lift_dots.sum_sq_area_px += d.lift_dots.sum_sq_area_px;
    pose_dots.sum_sq_area_px += d.pose_dots.sum_sq_area_px;
    pose_dots.n += d.pose_dots.n;
    test_points = d.test.size();
    method_result a = run_auto(s, d, repeats, workspace_bytes);
    evaluate(a, d.test);
    sums[0].add(a);
    method_result t = run_two_step(s, d, repeats);
    evaluate(t, d.test);
    sums[1].add(t);
#ifdef RIDGELINE_BENCH_HAS_OPENCV
    method_result o = run_opencv(s, d, repeats);
    evaluate(o, d.test);
    sums[2].add(o);
#endif
    if (!a.ok) std::printf("run %d: auto failed: %s\n", r, a.why.c_str());
    if (!t.ok) std::printf("run %d: two-step failed: %s\n", r, t.why.c_str());
  }
#ifdef RIDGELINE_BENCH_HAS_OPENCV
  const int methods = 3;
#else
  const int methods = 2;
#endif
  std::printf("dot localisation error (Euclidean RMS), detected vs projected centre: lifting %.4f px, free poses %.4f px;\n"
              "  vs the area centroid of the projected outline: lifting %.4f px, free poses %.4f px\n",
              lift_dots.rms(), pose_dots.rms(), lift_dots.rms_area(), pose_dots.rms_area());
  std::printf("test points per run: %zu\n\n", test_points);
  std::printf("| method | reproj RMS px | reproj / dot noise | reproj max px | calib-only RMS um | calib-only max um "
              "| chain RMS um | chain max um | time ms | stack KiB | heap allocs | iterations |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  bench::json_rows json;
  for (int k = 0; k < methods; ++k) {
    const summary& m = sums[k];
    const int ok = m.runs - m.failed;
    if (ok == 0) {
      std::printf("| %s | failed in all %d runs |\n", m.name, m.runs);
      continue;
    }
    const double noise = k == 0 ? lift_dots.rms_area() : pose_dots.rms_area();
    const double rr = m.reproj_rms / ok;
    const double crms = std::sqrt(m.calib_rms / static_cast<double>(m.n_calib));
    const double chrms = std::sqrt(m.chain_rms / static_cast<double>(m.n_chain));
    char maxs[32], heaps[32], iters[32];
    std::snprintf(maxs, sizeof maxs, k == 2 ? "-" : "%.4f", m.reproj_max);
    std::snprintf(heaps, sizeof heaps, k == 2 ? "-" : "%lld", m.heap);
    std::snprintf(iters, sizeof iters, k == 2 ? "-" : "%d", m.iterations);
    std::printf("| %s | %.4f | %.2f | %s | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %s | %s |\n", m.name, rr,
                rr / noise, maxs, crms, m.calib_max, chrms, m.chain_max, m.time_ms, m.stack_kb, heaps, iters);
    json.begin_row();
    json.add("method", m.name);
    json.add("runs_ok", static_cast<long long>(ok));
    json.add("reprojection_rms_px", rr);
    json.add("dot_noise_rms_px", noise);
    json.add("calib_only_rms_um", crms);
    json.add("calib_only_max_um", m.calib_max);
    json.add("chain_rms_um", chrms);
    json.add("chain_max_um", m.chain_max);
    json.add("time_ms", m.time_ms);
    json.add("stack_kib", m.stack_kb);
    json.add("heap_allocations", k == 2 ? -1LL : m.heap);
  }
  std::printf("\nmemory: auto workspace %zu B (stripe samples), auto_calib_report %zu B, two_step_report<%zu> %zu B,\n"
              "board_detector<> %zu B (static in the head), frame_extractor<u8, 2048, 8> %zu B; stack = high-water mark\n"
              "of the calibration call; heap allocs counted during it (opencv: not counted, it allocates).\n",
              workspace_bytes, sizeof(calib::auto_calib_report), max_poses, sizeof(calib::two_step_report<max_poses>),
              sizeof(calib::board_detector<>), sizeof(frame_extractor<std::uint8_t, 2048, 8>));
#ifndef RIDGELINE_BENCH_HAS_OPENCV
  std::printf("opencv: not built (no OpenCV found at configure time; Debian: libopencv-calib3d-dev).\n");
#endif
  // The sweep reports today's failures; they do not fail the benchmark.
  if (sweep_cases > 0) print_sweep(static_cast<std::size_t>(sweep_cases), json);
  if (!opt.json_path.empty() && !json.write(opt.json_path, "calibration", {})) return 1;
  return (sums[0].failed || sums[1].failed) ? 1 : 0;
}
