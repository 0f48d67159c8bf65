// Epipolar matching with topology: true correspondences on random rigs and planes, with
// crossings missing in one image or the other, reasons for every unmatched crossing, ambiguity
// counted rather than guessed.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "grid_pair_fixture.hpp"
#include "ridgeline/grid/topology.hpp"
#include "ridgeline/stereo/epipolar_match.hpp"
#include "ridgeline/stereo/triangulate.hpp"
#include "ridgeline/stereo/undistort.hpp"

// A namespace per file: the calibration tests build as one unity translation unit.
namespace ridgeline_test_stereo_epipolar_match_test {

using namespace ridgeline;
using namespace ridgeline::stereo;
namespace fx = grid_pair_fixture;

struct side {
  fx::detections det;
  std::vector<normalized_point> norm;
  grid::grid_topology<1024> topo;
  match_input input(bool with_topology) const {
    match_input in;
    in.points = norm.data();
    in.count = norm.size();
    if (with_topology) {
      in.nodes = topo.nodes();
      in.component = topo.components();
    }
    return in;
  }
};

void prepare(const fx::scene& s, int which, side& out, sim::rng& g, double sigma_px, double drop) {
  out.det = fx::detect(s, which, g, sigma_px, drop);
  out.norm.assign(out.det.points.size(), normalized_point{});
  const calib::camera_intrinsics& c = which == 0 ? s.rig.left.camera : s.rig.right.camera;
  REQUIRE(undistort_crossings(c, out.det.points.data(), out.det.points.size(), out.norm.data()) == status::ok);
  grid::topology_config cfg;
  cfg.spacing_px = static_cast<float>(s.spacing_px[which]);
  REQUIRE(out.topo.build(out.det.points.data(), out.det.points.size(), cfg) == status::ok);
}

// The truth indices detected in the other image.
std::vector<char> detected_in(const fx::scene& s, const side& other) {
  std::vector<char> in(s.truth.size(), 0);
  for (int t : other.det.truth_index) in[t] = 1;
  return in;
}

struct tally {
  int wrong = 0, matched = 0, both = 0, only_one_matched = 0;
};

// Checks every match and every reason against the truth; returns the counts.
template <typename Matcher>
tally check_result(const fx::scene& s, const side& L, const side& R, const Matcher& m) {
  tally t;
  const match_stats& st = m.stats();
  for (std::size_t k = 0; k < m.match_count(); ++k) {
    const stereo_match& p = m.match_at(k);
    if (L.det.truth_index[p.left] != R.det.truth_index[p.right]) ++t.wrong;
    CHECK(m.left_partner(p.left) == p.right);
    CHECK(m.right_partner(p.right) == p.left);
    CHECK(m.left_reason(p.left) == unmatched_reason::matched);
    CHECK(m.right_reason(p.right) == unmatched_reason::matched);
  }
  t.matched = static_cast<int>(m.match_count());
  const std::vector<char> in_right = detected_in(s, R), in_left = detected_in(s, L);
  std::uint32_t count_l[unmatched_reason_count] = {}, count_r[unmatched_reason_count] = {};
  for (std::size_t k = 0; k < L.det.points.size(); ++k) {
    const unmatched_reason r = m.left_reason(k);
    count_l[static_cast<int>(r)]++;
    if (in_right[L.det.truth_index[k]]) ++t.both;
    else if (r == unmatched_reason::matched) ++t.only_one_matched;
    if (r != unmatched_reason::matched) CHECK(m.left_partner(k) == -1);
  }
  for (std::size_t k = 0; k < R.det.points.size(); ++k) {
    const unmatched_reason r = m.right_reason(k);
    count_r[static_cast<int>(r)]++;
    if (!in_left[R.det.truth_index[k]] && r == unmatched_reason::matched) ++t.only_one_matched;
    if (r != unmatched_reason::matched) CHECK(m.right_partner(k) == -1);
  }
  for (int r = 0; r < unmatched_reason_count; ++r) {
    CHECK(st.left[r] == count_l[r]);
    CHECK(st.right[r] == count_r[r]);
  }
  CHECK(st.matches == m.match_count());
  CHECK(st.left[0] == m.match_count());
  CHECK(st.right[0] == m.match_count());
  return t;
}

match_config tight_config(const fx::scene& s) {
  match_config cfg;
  cfg.max_epipolar_px = 1.0;
  cfg.z_min_mm = 0.97 * s.z_min_true_mm;
  cfg.z_max_mm = 1.03 * s.z_max_true_mm;
  return cfg;
}

TEST_CASE("epipolar_match: random rigs and planes, crossings missing in either image: the true pairs") {
  static side L, R;
  static epipolar_matcher<1024> m;
  sim::rng g(0x3a7c4u);
  int matched = 0, both = 0;
  for (int trial = 0; trial < 16; ++trial) {
    const fx::scene s = fx::make_scene(g, trial % 2 == 0);
    prepare(s, 0, L, g, 0.1, 0.05);
    prepare(s, 1, R, g, 0.1, 0.05);
    REQUIRE(m.match(s.rig, L.input(true), R.input(true), tight_config(s)) == status::ok);
    CAPTURE(trial);
    const tally t = check_result(s, L, R, m);
    CHECK(t.wrong == 0);
    CHECK(t.only_one_matched == 0);
    CHECK(t.matched >= 0.97 * t.both);
    CHECK(m.stats().ambiguous_components_left == 0);
    matched += t.matched;
    both += t.both;
    // Crossings the other camera did not detect are unmatched for a reason that says so.
    const std::vector<char> in_right = detected_in(s, R);
    for (std::size_t k = 0; k < L.det.points.size(); ++k)
      if (!in_right[L.det.truth_index[k]]) {
        const unmatched_reason r = m.left_reason(k);
        CHECK((r == unmatched_reason::no_candidate || r == unmatched_reason::no_partner_at_offset));
      }
    // The matched pairs triangulate onto the truth, within their covariance.
    double nees = 0.0;
    for (std::size_t k = 0; k < m.match_count(); ++k) {
      const stereo_match& p = m.match_at(k);
      triangulated_point tp;
      REQUIRE(triangulate(s.rig, L.norm[p.left], R.norm[p.right], tp) == status::ok);
      const Eigen::Vector3d e = tp.X_mm - s.truth[L.det.truth_index[p.left]].X_mm;
      nees += e.dot(tp.cov_mm2.inverse() * e);
      CHECK(p.depth_mm == doctest::Approx(tp.X_mm.z()).epsilon(0.01));
    }
    if (m.match_count() > 50) {
      nees /= static_cast<double>(m.match_count());
      CHECK(nees > 2.0);
      CHECK(nees < 4.2);
    }
  }
  MESSAGE("matched " << matched << " of " << both << " crossings detected in both images");
}

TEST_CASE("epipolar_match: strips on the epipolar lines and a wide depth range: ambiguity is counted, not guessed") {
  static side L, R;
  static epipolar_matcher<1024> m;
  sim::rng g(0xa4b1u);
  for (int trial = 0; trial < 8; ++trial) {
    const fx::scene s = fx::make_scene(g, true);
    prepare(s, 0, L, g, 0.1, 0.03);
    prepare(s, 1, R, g, 0.1, 0.03);
    match_config cfg;
    cfg.max_epipolar_px = 1.0;
    cfg.z_min_mm = 0.4 * s.z_min_true_mm;
    cfg.z_max_mm = 3.0 * s.z_max_true_mm;
    REQUIRE(m.match(s.rig, L.input(true), R.input(true), cfg) == status::ok);
    CAPTURE(trial);
    const tally t = check_result(s, L, R, m);
    CHECK(t.wrong == 0);
    CHECK(m.stats().ambiguous_components_left >= 1);
    CHECK(m.stats().ambiguous_components_right >= 1);
    CHECK(m.stats().left[static_cast<int>(unmatched_reason::ambiguous_offset)] > 0.6 * L.det.points.size());
    // The same scene with the depth range that excludes one column of disparity: resolved.
    REQUIRE(m.match(s.rig, L.input(true), R.input(true), tight_config(s)) == status::ok);
    const tally u = check_result(s, L, R, m);
    CHECK(u.wrong == 0);
    CHECK(u.matched >= 0.97 * u.both);
  }
}

TEST_CASE("epipolar_match: without topology, only crossings alone on their epipolar segment are matched") {
  static side L, R;
  static epipolar_matcher<1024> m;
  sim::rng g(0x70b0u);
  int matched = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const fx::scene s = fx::make_scene(g, false);
    prepare(s, 0, L, g, 0.1, 0.05);
    prepare(s, 1, R, g, 0.1, 0.05);
    REQUIRE(m.match(s.rig, L.input(false), R.input(false), tight_config(s)) == status::ok);
    const tally t = check_result(s, L, R, m);
    CHECK(t.wrong == 0);
    matched += t.matched;
    for (std::size_t k = 0; k < L.det.points.size(); ++k) {
      const unmatched_reason r = m.left_reason(k);
      CHECK(r != unmatched_reason::ambiguous_offset);
      CHECK(r != unmatched_reason::no_partner_at_offset);
    }
  }
  CHECK(matched > 0);
}

TEST_CASE("epipolar_match: unrefined crossings and a full candidate store are reasons of their own") {
  static side L, R;
  static epipolar_matcher<1024, 64> small;
  sim::rng g(0x5eedu);
  const fx::scene s = fx::make_scene(g, false);
  prepare(s, 0, L, g, 0.1, 0.0);
  prepare(s, 1, R, g, 0.1, 0.0);
  L.norm[3].valid = false;
  REQUIRE(small.match(s.rig, L.input(true), R.input(true), tight_config(s)) == status::ok);
  CHECK(small.left_reason(3) == unmatched_reason::not_valid);
  CHECK(small.stats().left[static_cast<int>(unmatched_reason::not_valid)] == 1);
  CHECK(small.stats().candidate_pairs == 64);
  CHECK(small.stats().candidate_overflow > 0);
  CHECK(small.stats().left[static_cast<int>(unmatched_reason::candidate_overflow)] > 0);
  const tally t = check_result(s, L, R, small);
  CHECK(t.wrong == 0);
}

TEST_CASE("epipolar_match: bad arguments give a status") {
  static epipolar_matcher<4> m;
  stereo_rig rig;
  normalized_point p[5];
  match_input a, b;
  a.points = p;
  a.count = 2;
  b = a;
  match_config cfg;
  CHECK(m.match(rig, a, b, cfg) == status::ok);
  cfg.z_max_mm = cfg.z_min_mm;
  CHECK(m.match(rig, a, b, cfg) == status::invalid_argument);
  cfg = match_config{};
  cfg.max_epipolar_px = 0.0;
  CHECK(m.match(rig, a, b, cfg) == status::invalid_argument);
  cfg = match_config{};
  cfg.vote_margin = 1.5;
  CHECK(m.match(rig, a, b, cfg) == status::invalid_argument);
  cfg = match_config{};
  a.count = 5;
  CHECK(m.match(rig, a, b, cfg) == status::too_large);
  a.count = 2;
  a.points = nullptr;
  CHECK(m.match(rig, a, b, cfg) == status::invalid_argument);
  a.points = p;
  grid::grid_node nodes[2];
  a.nodes = nodes;  // without component
  CHECK(m.match(rig, a, b, cfg) == status::invalid_argument);
  CHECK(m.match_count() == 0);
}

}  // namespace ridgeline_test_stereo_epipolar_match_test
