// Test fixture: a random binocular rig, a grid projector and a plane, projected by the
// simulator's own camera model (sim/camera_projection.hpp, independent of calib/), and
// "detections" made from the truth pixels with noise and drop-outs. Shared by
// tests/grid/topology_test.cpp and tests/stereo/*_test.cpp.
#ifndef RIDGELINE_TESTS_STEREO_GRID_PAIR_FIXTURE_HPP
#define RIDGELINE_TESTS_STEREO_GRID_PAIR_FIXTURE_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "ridgeline/grid/types.hpp"
#include "ridgeline/sim/camera_projection.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"

namespace grid_pair_fixture {

using namespace ridgeline;

constexpr double deg = 3.14159265358979323846 / 180.0;
constexpr int half_grid = 12;  // indices -12..12 of the projector's grid

struct truth_crossing {
  int i = 0, j = 0;             // the projector's grid indices
  Eigen::Vector3d X_mm{0, 0, 0};  // left camera frame
  bool visible[2] = {false, false};
  double u[2] = {0, 0}, v[2] = {0, 0};
  float horizontal_slope[2] = {0, 0}, vertical_slope[2] = {0, 0};
};

struct scene {
  stereo::stereo_rig rig{};
  Eigen::Vector3d projector_mm{0, 0, 0};
  Eigen::Matrix3d projector_R = Eigen::Matrix3d::Identity();
  double alpha_rad = 0.0;  // the projector's angular pitch
  double z0_mm = 0.0;
  calib::plane plane{};    // left camera frame, n . X = d
  std::vector<truth_crossing> truth;
  double z_min_true_mm = 1e300, z_max_true_mm = 0.0;
  double spacing_px[2] = {0, 0};  // median distance between grid neighbours, per image
};

inline calib::camera_intrinsics random_camera(sim::rng& g, double f_px) {
  calib::camera_intrinsics c;
  c.fx_px = f_px;
  c.fy_px = f_px * g.uniform(0.998, 1.002);
  c.cx_px = 1023.5 + g.uniform(-30.0, 30.0);
  c.cy_px = 1023.5 + g.uniform(-30.0, 30.0);
  c.k1 = g.uniform(-0.12, 0.08);
  c.k2 = g.uniform(-0.05, 0.05);
  c.p1 = g.uniform(-5e-4, 5e-4);
  c.p2 = g.uniform(-5e-4, 5e-4);
  return c;
}

/// A rig with the given focal length (the right one within 3 %) and baseline, random toe-in
/// (0-5 deg), roll (+-2 deg), pitch (+-1 deg) and distortion. on_axis: the right centre exactly
/// on the left X axis.
inline stereo::stereo_rig random_rig(sim::rng& g, bool on_axis, double f, double baseline_mm) {
  stereo::stereo_rig rig;
  rig.left.camera = random_camera(g, f);
  rig.right.camera = random_camera(g, f * g.uniform(0.97, 1.03));
  Eigen::Vector3d C(baseline_mm, 0.0, 0.0);
  if (!on_axis) C += Eigen::Vector3d(0.0, g.uniform(-2.0, 2.0), g.uniform(-2.0, 2.0));
  const Eigen::Matrix3d cam_R = sim::axis_angle(Eigen::Vector3d::UnitY(), -g.uniform(0.0, 5.0) * deg) *
                                sim::axis_angle(Eigen::Vector3d::UnitZ(), g.uniform(-2.0, 2.0) * deg) *
                                sim::axis_angle(Eigen::Vector3d::UnitX(), g.uniform(-1.0, 1.0) * deg);
  rig.right_from_left.R = cam_R.transpose();
  rig.right_from_left.t_mm = -(cam_R.transpose() * C);
  return rig;
}

inline bool project(const scene& s, int side, const Eigen::Vector3d& X, double& u, double& v) {
  const calib::camera_intrinsics& c = side == 0 ? s.rig.left.camera : s.rig.right.camera;
  const Eigen::Vector3d Xc = side == 0 ? X : Eigen::Vector3d(sim::apply(s.rig.right_from_left, X));
  return sim::project_camera_point(c, Xc, u, v);
}

inline bool grid_point(const scene& s, double i, double j, Eigen::Vector3d& X) {
  const Eigen::Vector3d d = s.projector_R * Eigen::Vector3d(i * s.alpha_rad, j * s.alpha_rad, 1.0);
  const double den = s.plane.n.dot(d);
  if (!(std::fabs(den) > 1e-12)) return false;
  const double t = (s.plane.d_mm - s.plane.n.dot(s.projector_mm)) / den;
  if (!(t > 0.0)) return false;
  X = s.projector_mm + t * d;
  return X.z() > 0.0;
}

/// A scene on a random plane (distance 700-1400 mm, tilt +-15 deg), focal length 1800-3600 px,
/// 10-18 grid columns across the field. projector_on_baseline: the projector's centre on the
/// baseline and its rows parallel to it, so that every horizontal strip lies exactly on an
/// epipolar line (needs an on-axis rig). The baseline is 1.4-2.9 grid pitches on the plane
/// (about 40-200 mm): one column of disparity is then more than the depth spread of the plane
/// (scene::z_*_true_mm), as in the seed's setup (about 14 columns, 120 mm at 1 m).
inline scene make_scene(sim::rng& g, bool projector_on_baseline) {
  scene s;
  const double f = g.uniform(1800.0, 3600.0);
  s.z0_mm = g.uniform(700.0, 1400.0);
  const double pitch_mm = 2048.0 / f * s.z0_mm / g.uniform(10.0, 18.0);
  const double b = pitch_mm / g.uniform(0.35, 0.7);
  s.rig = random_rig(g, projector_on_baseline, f, b);
  if (projector_on_baseline) {
    s.projector_mm = Eigen::Vector3d(b * g.uniform(0.3, 0.7), 0.0, 0.0);
    s.projector_R = sim::axis_angle(Eigen::Vector3d::UnitX(), g.uniform(-2.0, 2.0) * deg);
  } else {
    s.projector_mm = Eigen::Vector3d(b * g.uniform(0.3, 0.7), (g.uniform01() < 0.5 ? -1.0 : 1.0) * g.uniform(15.0, 40.0),
                                     g.uniform(-10.0, 10.0));
    s.projector_R = sim::axis_angle(Eigen::Vector3d::UnitZ(), g.uniform(-3.0, 3.0) * deg) *
                    sim::axis_angle(Eigen::Vector3d::UnitX(), g.uniform(-3.0, 3.0) * deg) *
                    sim::axis_angle(Eigen::Vector3d::UnitY(), g.uniform(-3.0, 3.0) * deg);
  }
  s.alpha_rad = pitch_mm / s.z0_mm;
  const Eigen::Vector3d n = sim::axis_angle(Eigen::Vector3d::UnitY(), g.uniform(-15.0, 15.0) * deg) *
                            sim::axis_angle(Eigen::Vector3d::UnitX(), g.uniform(-15.0, 15.0) * deg) *
                            Eigen::Vector3d(0.0, 0.0, 1.0);
  s.plane.n = n;
  s.plane.d_mm = n.dot(Eigen::Vector3d(0.0, 0.0, s.z0_mm));
  constexpr double margin = 12.0;
  for (int j = -half_grid; j <= half_grid; ++j)
    for (int i = -half_grid; i <= half_grid; ++i) {
      truth_crossing t;
      t.i = i;
      t.j = j;
      if (!grid_point(s, i, j, t.X_mm)) continue;
      bool any = false;
      for (int side = 0; side < 2; ++side) {
        double u = 0, v = 0;
        if (!project(s, side, t.X_mm, u, v)) continue;
        if (!(u >= margin && u <= 2047.0 - margin && v >= margin && v <= 2047.0 - margin)) continue;
        Eigen::Vector3d a, c;
        double ua, va, uc, vc;
        if (!grid_point(s, i - 0.01, j, a) || !grid_point(s, i + 0.01, j, c) || !project(s, side, a, ua, va) ||
            !project(s, side, c, uc, vc))
          continue;
        t.horizontal_slope[side] = static_cast<float>((vc - va) / (uc - ua));
        if (!grid_point(s, i, j - 0.01, a) || !grid_point(s, i, j + 0.01, c) || !project(s, side, a, ua, va) ||
            !project(s, side, c, uc, vc))
          continue;
        t.vertical_slope[side] = static_cast<float>((uc - ua) / (vc - va));
        t.visible[side] = true;
        t.u[side] = u;
        t.v[side] = v;
        any = true;
      }
      if (!any) continue;
      s.z_min_true_mm = std::fmin(s.z_min_true_mm, t.X_mm.z());
      s.z_max_true_mm = std::fmax(s.z_max_true_mm, t.X_mm.z());
      s.truth.push_back(t);
    }
  // Median neighbour distance per image (i + 1 neighbours).
  for (int side = 0; side < 2; ++side) {
    std::vector<double> d;
    for (const truth_crossing& a : s.truth)
      for (const truth_crossing& c : s.truth)
        if (a.visible[side] && c.visible[side] && c.j == a.j && c.i == a.i + 1)
          d.push_back(std::hypot(c.u[side] - a.u[side], c.v[side] - a.v[side]));
    if (d.empty()) continue;
    for (std::size_t x = 0; x < d.size(); ++x)  // selection of the median, small n
      for (std::size_t y = x + 1; y < d.size(); ++y)
        if (d[y] < d[x]) std::swap(d[x], d[y]);
    s.spacing_px[side] = d[d.size() / 2];
  }
  return s;
}

/// One image's detections: truth pixels plus isotropic noise sigma_px, each visible crossing
/// dropped with probability drop (occlusion, missed detection), in shuffled order.
/// truth_index[k] is the scene::truth entry of points[k].
struct detections {
  std::vector<grid::crossing_point> points;
  std::vector<int> truth_index;
};

inline detections detect(const scene& s, int side, sim::rng& g, double sigma_px, double drop) {
  detections d;
  for (std::size_t k = 0; k < s.truth.size(); ++k) {
    const truth_crossing& t = s.truth[k];
    if (!t.visible[side] || g.uniform01() < drop) continue;
    grid::crossing_point p;
    p.u_px = static_cast<float>(t.u[side] + (sigma_px > 0 ? g.normal(0.0, sigma_px) : 0.0));
    p.v_px = static_cast<float>(t.v[side] + (sigma_px > 0 ? g.normal(0.0, sigma_px) : 0.0));
    const double var = sigma_px > 0 ? sigma_px * sigma_px : 1e-4;
    p.cov_uu_px2 = static_cast<float>(var);
    p.cov_vv_px2 = static_cast<float>(var);
    p.horizontal_slope = t.horizontal_slope[side];
    p.vertical_slope = t.vertical_slope[side];
    p.candidate_u_px = static_cast<std::int32_t>(std::lround(t.u[side]));
    p.candidate_v_px = static_cast<std::int32_t>(std::lround(t.v[side]));
    d.points.push_back(p);
    d.truth_index.push_back(static_cast<int>(k));
  }
  for (std::size_t k = d.points.size(); k > 1; --k) {  // Fisher-Yates
    const std::size_t x = g.uniform_below(static_cast<std::uint32_t>(k));
    std::swap(d.points[k - 1], d.points[x]);
    std::swap(d.truth_index[k - 1], d.truth_index[x]);
  }
  return d;
}

}  // namespace grid_pair_fixture

#endif  // RIDGELINE_TESTS_STEREO_GRID_PAIR_FIXTURE_HPP
