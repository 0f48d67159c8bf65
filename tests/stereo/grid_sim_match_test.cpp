// Topology + matching + triangulation on the laser-grid simulator's truth (sim/grid_scene.hpp):
// every surface it builds, random rigs, the truth pixels plus noise as detections.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "ridgeline/grid/topology.hpp"
#include "ridgeline/sim/grid_scene.hpp"
#include "ridgeline/stereo/epipolar_match.hpp"
#include "ridgeline/stereo/triangulate.hpp"
#include "ridgeline/stereo/undistort.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_stereo_grid_sim_match_test {

using namespace ridgeline;
using namespace ridgeline::stereo;

struct image_side {
  std::vector<grid::crossing_point> points;
  std::vector<int> truth;  // index into the truth array
  std::vector<normalized_point> norm;
  grid::grid_topology<1024> topo;
};

// The image slope of a strip through crossing (i, j): project two points of the surface a
// twentieth of a pitch either side along the strip. False when they leave the crossing's face.
bool strip_slope(const sim::grid_setup& g, const sim::grid_scene& s, int side, const sim::crossing_truth& t,
                 bool horizontal, float& slope) {
  double u[2], v[2];
  for (int k = 0; k < 2; ++k) {
    const double off = k == 0 ? -0.05 : 0.05;
    const double pr = g.projector.pitch_rad;
    const Eigen::Vector3d dp(std::tan((t.i + (horizontal ? off : 0.0)) * pr), std::tan((t.j + (horizontal ? 0.0 : off)) * pr), 1.0);
    const sim::ray_hit h = sim::cast_ray(s, sim::projector_centre(g), g.projector.projector_from_left.R.transpose() * dp);
    if (h.face != t.face) return false;
    const Eigen::Vector3d xc = side == 0 ? h.point_mm : Eigen::Vector3d(sim::apply(g.rig.right_from_left, h.point_mm));
    if (!sim::project_camera_point(side == 0 ? g.rig.left.camera : g.rig.right.camera, xc, u[k], v[k])) return false;
  }
  slope = horizontal ? static_cast<float>((v[1] - v[0]) / (u[1] - u[0])) : static_cast<float>((u[1] - u[0]) / (v[1] - v[0]));
  return std::isfinite(slope);
}

void detect(const sim::grid_setup& g, const sim::grid_scene& s, const std::vector<sim::crossing_truth>& truth, int side,
            sim::rng& r, double sigma_px, image_side& out) {
  out.points.clear();
  out.truth.clear();
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const sim::crossing_truth& t = truth[k];
    if (!(side == 0 ? t.visible_left() : t.visible_right())) continue;
    grid::crossing_point p;
    if (!strip_slope(g, s, side, t, true, p.horizontal_slope) || !strip_slope(g, s, side, t, false, p.vertical_slope))
      continue;  // at an edge: a real detector's fits would not be clean either
    p.u_px = static_cast<float>((side == 0 ? t.u_left_px : t.u_right_px) + r.normal(0.0, sigma_px));
    p.v_px = static_cast<float>((side == 0 ? t.v_left_px : t.v_right_px) + r.normal(0.0, sigma_px));
    p.cov_uu_px2 = p.cov_vv_px2 = static_cast<float>(sigma_px * sigma_px);
    out.points.push_back(p);
    out.truth.push_back(static_cast<int>(k));
  }
  out.norm.assign(out.points.size(), normalized_point{});
  const calib::camera_intrinsics& c = side == 0 ? g.rig.left.camera : g.rig.right.camera;
  REQUIRE(undistort_crossings(c, out.points.data(), out.points.size(), out.norm.data()) == status::ok);
  grid::topology_config tc;
  tc.spacing_px = static_cast<float>(c.fx_px * g.projector.pitch_rad);
  REQUIRE(out.topo.build(out.points.data(), out.points.size(), tc) == status::ok);
}

TEST_CASE("grid_sim_match: every simulated surface, random rigs: no wrong pair, and the visible crossings matched") {
  static image_side L, R;
  static epipolar_matcher<1024> m;
  static sim::crossing_truth truth_buf[1200];
  sim::rng r(0x9a1du);
  const sim::grid_surface kinds[] = {sim::grid_surface::plane,    sim::grid_surface::fold_convex,
                                     sim::grid_surface::fold_concave, sim::grid_surface::cylinder,
                                     sim::grid_surface::sphere,   sim::grid_surface::step};
  int total_both = 0, total_matched = 0;
  for (int trial = 0; trial < 18; ++trial) {
    const sim::grid_surface kind = kinds[trial % 6];
    const sim::grid_setup g = sim::random_grid_setup(r, 640, 2048);
    const sim::grid_scene s = sim::make_grid_scene(kind, g.working_distance_mm, &r);
    sim::grid_truth_summary sum;
    REQUIRE(sim::grid_truth(g, s, truth_buf, 1200, sum) == status::ok);
    const std::vector<sim::crossing_truth> truth(truth_buf, truth_buf + sum.stored);
    detect(g, s, truth, 0, r, 0.05, L);
    detect(g, s, truth, 1, r, 0.05, R);
    // The depth range: the visible crossings' depths, 3 % either side.
    double z_lo = 1e300, z_hi = 0.0;
    for (int t : L.truth) {
      z_lo = std::fmin(z_lo, truth[t].point_mm.z());
      z_hi = std::fmax(z_hi, truth[t].point_mm.z());
    }
    match_config cfg;
    cfg.max_epipolar_px = 1.0;
    cfg.z_min_mm = 0.97 * z_lo;
    cfg.z_max_mm = 1.03 * z_hi;
    match_input il{L.norm.data(), L.norm.size(), L.topo.nodes(), L.topo.components()};
    match_input ir{R.norm.data(), R.norm.size(), R.topo.nodes(), R.topo.components()};
    REQUIRE(m.match(g.rig, il, ir, cfg) == status::ok);
    int wrong = 0, both = 0;
    double worst_mm = 0.0;
    std::vector<char> in_right(truth.size(), 0);
    for (int t : R.truth) in_right[t] = 1;
    for (int t : L.truth) both += in_right[t];
    for (std::size_t k = 0; k < m.match_count(); ++k) {
      const stereo_match& p = m.match_at(k);
      if (L.truth[p.left] != R.truth[p.right]) {
        ++wrong;
        continue;
      }
      triangulated_point tp;
      REQUIRE(triangulate(g.rig, L.norm[p.left], R.norm[p.right], tp) == status::ok);
      worst_mm = std::fmax(worst_mm, (tp.X_mm - truth[L.truth[p.left]].point_mm).norm() /
                                         std::sqrt(tp.cov_mm2.trace()));
    }
    const match_stats& st = m.stats();
    MESSAGE(static_cast<int>(kind) << ": " << L.points.size() << " / " << R.points.size() << " detections, " << both
            << " in both, " << m.match_count() << " matched, " << wrong << " wrong; ambiguous components "
            << st.ambiguous_components_left << " / " << st.ambiguous_components_right << ", inconsistent "
            << st.inconsistent_components_left << " / " << st.inconsistent_components_right << "; worst error "
            << worst_mm << " sigma; depth " << z_lo << ".." << z_hi << " mm; left unmatched: no candidate "
            << st.left[static_cast<int>(unmatched_reason::no_candidate)] << ", ambiguous offset "
            << st.left[static_cast<int>(unmatched_reason::ambiguous_offset)] << ", no partner at offset "
            << st.left[static_cast<int>(unmatched_reason::no_partner_at_offset)] << ", ambiguous epipolar "
            << st.left[static_cast<int>(unmatched_reason::ambiguous_epipolar)] << ", inconsistent "
            << st.left[static_cast<int>(unmatched_reason::inconsistent_component)]);
    CAPTURE(trial);
    CHECK(wrong == 0);
    CHECK(worst_mm < 6.0);
    total_both += both;
    total_matched += static_cast<int>(m.match_count());
  }
  // 240 scenes of this kind: 96.7 % matched, none wrong (docs/grid.md).
  CHECK(total_matched >= 0.9 * total_both);
}

}  // namespace ridgeline_test_stereo_grid_sim_match_test
