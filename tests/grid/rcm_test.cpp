// Tests of grid/rcm.hpp (the robust correction, RCM, seed section 2.3) on crossings drawn here:
// two Gaussian strips along known lines or quadratics (rotated, bent, with noise, an occluded
// arm, a glint, a saturated centre), the truth their intersection computed in double by Newton
// on the drawn curves, independently of the code under test.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "ridgeline/grid/rcm.hpp"

namespace {

using ridgeline::image_view;
using ridgeline::status;
using ridgeline::grid::crossing_candidate;
using ridgeline::grid::crossing_point;
using ridgeline::grid::rcm_config;
using ridgeline::grid::rcm_config_for;
using ridgeline::grid::rcm_detail;
using ridgeline::grid::rcm_refiner;
using ridgeline::grid::refine_outcome;

/// A strip's centre curve across = p0 + p1 (along - ref) + p2 (along - ref)^2.
struct curve {
  double p0 = 0.0, p1 = 0.0, p2 = 0.0, ref = 0.0;
  double at(double a) const { return p0 + (a - ref) * (p1 + (a - ref) * p2); }
  double slope(double a) const { return p1 + 2.0 * p2 * (a - ref); }
};

struct drawn_crossing {
  int width = 96, height = 96;
  curve horizontal;  // v(u)
  curve vertical;    // u(v)
  double sigma_px = 1.5;
  double amp_h_dn = 150.0, amp_v_dn = 150.0, background_dn = 12.0;
  double noise_dn = 0.0;
  int bits = 8;
  // The horizontal strip is absent for u in [occlude_u0, occlude_u1).
  double occlude_u0 = 1e9, occlude_u1 = 1e9;
  // A kink: for u > kink_u the horizontal strip's centre gains kink_slope (u - kink_u) (its
  // right arm on another face, as at a fold or a silhouette).
  double kink_u = 1e9, kink_slope = 0.0;
  // A glint: a Gaussian spot.
  double glint_u = 0.0, glint_v = 0.0, glint_sigma = 0.0, glint_dn = 0.0;
};

/// The noiseless image (4 x 4 samples per pixel), not yet clipped or quantised.
std::vector<double> render_clean(const drawn_crossing& s) {
  std::vector<double> img(static_cast<std::size_t>(s.width * s.height), 0.0);
  const double inv2s2 = 1.0 / (2.0 * s.sigma_px * s.sigma_px);
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      double acc = 0.0;
      for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) {
          const double u = x - 0.375 + 0.25 * sx, v = y - 0.375 + 0.25 * sy;
          const bool kinked = u > s.kink_u;
          const double hs = s.horizontal.slope(u) + (kinked ? s.kink_slope : 0.0);
          const double hv = s.horizontal.at(u) + (kinked ? s.kink_slope * (u - s.kink_u) : 0.0);
          const double dh = (v - hv) / std::sqrt(1.0 + hs * hs);
          const double vs = s.vertical.slope(v);
          const double dv = (u - s.vertical.at(v)) / std::sqrt(1.0 + vs * vs);
          double val = s.background_dn;
          if (!(u >= s.occlude_u0 && u < s.occlude_u1)) val += s.amp_h_dn * std::exp(-dh * dh * inv2s2);
          val += s.amp_v_dn * std::exp(-dv * dv * inv2s2);
          if (s.glint_dn > 0.0) {
            const double gu = u - s.glint_u, gv = v - s.glint_v;
            val += s.glint_dn * std::exp(-(gu * gu + gv * gv) / (2.0 * s.glint_sigma * s.glint_sigma));
          }
          acc += val;
        }
      img[static_cast<std::size_t>(y * s.width + x)] = acc / 16.0;
    }
  return img;
}

std::vector<std::uint16_t> quantise(const drawn_crossing& s, const std::vector<double>& clean,
                                    std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const double full = static_cast<double>((1 << s.bits) - 1);
  std::vector<std::uint16_t> out(clean.size());
  for (std::size_t i = 0; i < clean.size(); ++i) {
    double v = std::round(clean[i] + (s.noise_dn > 0.0 ? s.noise_dn * n(rng) : 0.0));
    v = v < 0.0 ? 0.0 : (v > full ? full : v);
    out[i] = static_cast<std::uint16_t>(v);
  }
  return out;
}

/// The drawn curves' intersection: Newton in double on v = H(u), u = G(v).
void truth(const drawn_crossing& s, double& u, double& v) {
  u = s.vertical.p0;
  v = s.horizontal.p0;
  for (int it = 0; it < 50; ++it) {
    const double f1 = s.horizontal.at(u) - v, f2 = s.vertical.at(v) - u;
    const double hs = s.horizontal.slope(u), gs = s.vertical.slope(v);
    const double det = hs * gs - 1.0;
    u -= (gs * f1 + f2) / det;
    v -= (f1 + hs * f2) / det;
  }
}

/// A random crossing: the grid rotated by up to +-25 degrees, the strips not quite
/// perpendicular, optionally bent, the crossing at a random sub-pixel place near the middle.
drawn_crossing random_crossing(std::mt19937& rng, bool bent) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  drawn_crossing s;
  const double pi = 3.14159265358979;
  const double rot = (U(rng) - 0.5) * 50.0 * pi / 180.0;
  const double skew = (U(rng) - 0.5) * 16.0 * pi / 180.0;
  s.sigma_px = 1.0 + 1.5 * U(rng);
  s.amp_h_dn = 60.0 + 140.0 * U(rng);
  s.amp_v_dn = 60.0 + 140.0 * U(rng);
  s.background_dn = 5.0 + 20.0 * U(rng);
  const double cu = 44.0 + 8.0 * U(rng), cv = 44.0 + 8.0 * U(rng);
  s.horizontal.ref = cu;
  s.horizontal.p0 = cv;
  s.horizontal.p1 = std::tan(rot);
  s.vertical.ref = cv;
  s.vertical.p0 = cu;
  s.vertical.p1 = -std::tan(rot + skew);
  if (bent) {
    s.horizontal.p2 = (U(rng) - 0.5) * 2.0 * 0.012;
    s.vertical.p2 = (U(rng) - 0.5) * 2.0 * 0.012;
  }
  return s;
}

crossing_candidate candidate_near(double u, double v, std::mt19937& rng, double err_px) {
  std::uniform_real_distribution<double> U(-err_px, err_px);
  crossing_candidate c;
  c.u_px = static_cast<std::int32_t>(std::lround(u + U(rng)));
  c.v_px = static_cast<std::int32_t>(std::lround(v + U(rng)));
  c.merged_count = 1;
  return c;
}

rcm_refiner make_refiner(double sigma_px, float radius_px = 30.0f) {
  rcm_config cfg = rcm_config_for(static_cast<float>(sigma_px), radius_px / 0.4f);
  const auto r = rcm_refiner::create(cfg);
  REQUIRE(r.has_value());
  return r.value();
}

image_view<std::uint16_t> view(const drawn_crossing& s, const std::vector<std::uint16_t>& px) {
  return image_view<std::uint16_t>(px.data(), s.width, s.height, s.width, s.bits);
}

}  // namespace

TEST_CASE("rcm: noiseless drawn crossings, straight and bent, rotated, within 0.02 px") {
  std::mt19937 rng(1401);
  for (int bent = 0; bent <= 1; ++bent) {
    double worst = 0.0;
    int quadratics = 0;
    for (int trial = 0; trial < 24; ++trial) {
      const drawn_crossing s = random_crossing(rng, bent != 0);
      const auto clean = render_clean(s);
      const auto px = quantise(s, clean, rng);
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      const rcm_refiner rcm = make_refiner(s.sigma_px);
      rcm_detail det;
      const auto r = rcm.refine(view(s, px), candidate_near(tu, tv, rng, 3.0), &det);
      REQUIRE(r.has_value());
      const crossing_point p = r.value();
      CAPTURE(trial);
      CAPTURE(s.sigma_px);
      CAPTURE(s.horizontal.p1);
      CAPTURE(s.vertical.p1);
      REQUIRE(p.outcome == refine_outcome::ok);
      const double e = std::hypot(p.u_px - tu, p.v_px - tv);
      worst = e > worst ? e : worst;
      CHECK(e < 0.02);
      CHECK(p.horizontal_centres >= 30);
      CHECK(p.vertical_centres >= 30);
      CHECK(p.arms == 0x0F);  // all four arms seen and kept
      // The fitted slopes are the drawn ones at the crossing.
      CHECK(std::fabs(p.horizontal_slope - s.horizontal.slope(tu)) < 0.01);
      CHECK(std::fabs(p.vertical_slope - s.vertical.slope(tv)) < 0.01);
      quadratics += (det.horizontal.degree == 2) + (det.vertical.degree == 2);
    }
    MESSAGE("bent " << bent << ": worst error " << worst << " px, quadratic fits " << quadratics
                    << " of 48");
    if (bent == 0)
      CHECK(quadratics <= 8);  // straight strips mostly keep the line
    else
      CHECK(quadratics >= 30);  // bent ones mostly need the curvature term
  }
}

TEST_CASE("rcm: a bent strip fitted by a line alone would be off; the quadratic is chosen") {
  std::mt19937 rng(7);
  drawn_crossing s = random_crossing(rng, false);
  s.horizontal.p2 = 0.01;  // 9 px of sag at the ROI's edge (R = 30)
  s.horizontal.p0 += 0.3;
  const auto px = quantise(s, render_clean(s), rng);
  double tu = 0.0, tv = 0.0;
  truth(s, tu, tv);
  rcm_detail det;
  const auto r = make_refiner(s.sigma_px).refine(view(s, px), candidate_near(tu, tv, rng, 2.0), &det);
  REQUIRE(r.has_value());
  REQUIRE(r.value().outcome == refine_outcome::ok);
  CHECK(det.horizontal.degree == 2);
  CHECK(std::hypot(r.value().u_px - tu, r.value().v_px - tv) < 0.03);
  // The same with lines only: the line misses by far more.
  // By default the line's residual (above max_residual_sigma_px) refuses it.
  rcm_config lines_only = make_refiner(s.sigma_px).config();
  lines_only.max_degree = 1;
  const crossing_candidate c2 = candidate_near(tu, tv, rng, 2.0);
  const auto refused = rcm_refiner::create(lines_only).value().refine(view(s, px), c2, &det);
  REQUIRE(refused.has_value());
  CHECK(refused.value().outcome == refine_outcome::fit_failed);
  CHECK(det.horizontal.residual_sigma_px > lines_only.max_residual_sigma_px);
  lines_only.max_residual_sigma_px = 100.0f;
  const auto rl = rcm_refiner::create(lines_only).value().refine(view(s, px), c2, &det);
  REQUIRE(rl.has_value());
  CHECK(det.horizontal.degree == 1);
  REQUIRE(rl.value().outcome == refine_outcome::ok);
  CHECK(std::hypot(rl.value().u_px - tu, rl.value().v_px - tv) > 0.3);
}

TEST_CASE("rcm: covariance agrees with the scatter over noise draws, error within the goal") {
  std::mt19937 rng(99);
  for (int geometry = 0; geometry < 4; ++geometry) {
    drawn_crossing s = random_crossing(rng, geometry % 2 == 1);
    s.noise_dn = 2.0 + 2.0 * geometry / 3.0;
    const auto clean = render_clean(s);
    double tu = 0.0, tv = 0.0;
    truth(s, tu, tv);
    const rcm_refiner rcm = make_refiner(s.sigma_px);
    const crossing_candidate cand = candidate_near(tu, tv, rng, 2.0);
    const int draws = 40;
    double su = 0.0, sv = 0.0, suu = 0.0, svv = 0.0, pred_tr = 0.0, sq_err = 0.0;
    for (int k = 0; k < draws; ++k) {
      const auto px = quantise(s, clean, rng);
      const auto r = rcm.refine(view(s, px), cand);
      REQUIRE(r.has_value());
      REQUIRE(r.value().outcome == refine_outcome::ok);
      const double du = r.value().u_px - tu, dv = r.value().v_px - tv;
      su += du;
      sv += dv;
      suu += du * du;
      svv += dv * dv;
      sq_err += du * du + dv * dv;
      pred_tr += r.value().cov_uu_px2 + r.value().cov_vv_px2;
      CHECK(r.value().cov_uu_px2 > 0.0f);
      CHECK(r.value().cov_vv_px2 > 0.0f);
      CHECK(r.value().cov_uv_px2 * r.value().cov_uv_px2 <
            r.value().cov_uu_px2 * r.value().cov_vv_px2);
    }
    const double mu = su / draws, mv = sv / draws;
    const double scatter_tr = (suu / draws - mu * mu + svv / draws - mv * mv) * draws / (draws - 1.0);
    const double ratio = scatter_tr / (pred_tr / draws);
    const double rms = std::sqrt(sq_err / draws);
    MESSAGE("geometry " << geometry << ": noise " << s.noise_dn << " DN, RMS error " << rms
                        << " px, scatter / predicted variance " << ratio);
    CHECK(ratio > 0.4);
    CHECK(ratio < 2.5);
    CHECK(rms < 0.05);
  }
}

TEST_CASE("rcm: an occluded arm, a glint on an arm and a saturated centre") {
  std::mt19937 rng(5);
  SUBCASE("the right arm of the horizontal strip is missing") {
    for (int trial = 0; trial < 6; ++trial) {
      drawn_crossing s = random_crossing(rng, false);
      s.noise_dn = 1.5;
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      s.occlude_u0 = tu + 4.0;
      s.occlude_u1 = 1e9;
      const auto px = quantise(s, render_clean(s), rng);
      rcm_detail det;
      const auto r = make_refiner(s.sigma_px).refine(view(s, px), candidate_near(tu, tv, rng, 2.0), &det);
      REQUIRE(r.has_value());
      REQUIRE(r.value().outcome == refine_outcome::ok);
      for (std::int32_t i = 0; i < det.horizontal.count; ++i) CHECK(det.horizontal.along_px[i] < tu + 4.0);
      CHECK(std::hypot(r.value().u_px - tu, r.value().v_px - tv) < 0.1);
      // Fitted from three arms: grid topology will not link it along +u.
      CHECK(r.value().arms == ((1u << ridgeline::grid::along_minus_u) | (1u << ridgeline::grid::along_plus_v) |
                               (1u << ridgeline::grid::along_minus_v)));
    }
  }
  SUBCASE("a glint beside the horizontal arm is removed as outliers") {
    double worst_with = 0.0;
    int removed = 0;
    for (int trial = 0; trial < 6; ++trial) {
      drawn_crossing s = random_crossing(rng, false);
      s.noise_dn = 1.0;
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      s.glint_u = tu - 16.0;
      s.glint_v = s.horizontal.at(s.glint_u) + 2.5 * s.sigma_px;
      s.glint_sigma = 1.5;
      s.glint_dn = 120.0;
      const auto px = quantise(s, render_clean(s), rng);
      rcm_detail det;
      const auto r = make_refiner(s.sigma_px).refine(view(s, px), candidate_near(tu, tv, rng, 2.0), &det);
      REQUIRE(r.has_value());
      REQUIRE(r.value().outcome == refine_outcome::ok);
      removed += r.value().outliers_removed;
      // The glint's cuts are the outliers.
      for (std::int32_t i = 0; i < det.horizontal.count; ++i)
        if (!det.horizontal.inlier[i]) CHECK(std::fabs(det.horizontal.along_px[i] - s.glint_u) < 8.0);
      const double e = std::hypot(r.value().u_px - tu, r.value().v_px - tv);
      worst_with = e > worst_with ? e : worst_with;
    }
    CHECK(removed >= 6);
    CHECK(worst_with < 0.05);
  }
  SUBCASE("the crossing saturates") {
    for (int trial = 0; trial < 6; ++trial) {
      drawn_crossing s = random_crossing(rng, false);
      s.amp_h_dn = 200.0;
      s.amp_v_dn = 200.0;
      s.noise_dn = 1.0;
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      const auto px = quantise(s, render_clean(s), rng);
      const image_view<std::uint16_t> img = view(s, px);
      REQUIRE(img.row(static_cast<int>(std::lround(tv)))[std::lround(tu)] == 255);
      const auto r = make_refiner(s.sigma_px).refine(img, candidate_near(tu, tv, rng, 2.0));
      REQUIRE(r.has_value());
      REQUIRE(r.value().outcome == refine_outcome::ok);
      CHECK(std::hypot(r.value().u_px - tu, r.value().v_px - tv) < 0.05);
    }
  }
}

TEST_CASE("rcm: an arm bent at the crossing is left out; a strip ending short of the other is no crossing") {
  std::mt19937 rng(23);
  SUBCASE("the horizontal strip's right arm turns at the crossing (a fold or a silhouette)") {
    // Neither a line nor a quadratic describes both arms: the arm that a line describes is
    // kept, and the crossing is where the drawn strips meet.
    for (int trial = 0; trial < 8; ++trial) {
      drawn_crossing s = random_crossing(rng, false);
      s.noise_dn = 1.0;
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      s.kink_u = tu;
      s.kink_slope = (trial % 2 ? 1.0 : -1.0) * (0.25 + 0.05 * trial);
      const auto px = quantise(s, render_clean(s), rng);
      rcm_detail det;
      const auto r = make_refiner(s.sigma_px).refine(view(s, px), candidate_near(tu, tv, rng, 2.0), &det);
      REQUIRE(r.has_value());
      INFO("trial " << trial << " kink " << s.kink_slope);
      REQUIRE(r.value().outcome == refine_outcome::ok);
      // One arm only: every kept centre on one side of the candidate.
      bool before = false, after = false;
      for (std::int32_t i = 0; i < det.horizontal.count; ++i)
        (det.horizontal.along_px[i] < det.horizontal.origin_px ? before : after) = true;
      CHECK(before != after);
      CHECK(std::hypot(r.value().u_px - tu, r.value().v_px - tv) < 0.15);
    }
  }
  SUBCASE("the horizontal strip ends before it meets the vertical one (a T-junction)") {
    // A pseudo-crossing: the intersection of the fits has the vertical strip's light alone.
    for (int trial = 0; trial < 8; ++trial) {
      drawn_crossing s = random_crossing(rng, false);
      s.noise_dn = 1.0;
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      // Its end 3 sigma + 2..4 px short of the vertical strip's centre line.
      s.occlude_u0 = tu - (3.0 * s.sigma_px + 2.0 + 0.25 * trial);
      s.occlude_u1 = 1e9;
      const auto px = quantise(s, render_clean(s), rng);
      const auto r = make_refiner(s.sigma_px).refine(view(s, px), candidate_near(tu, tv, rng, 2.0));
      REQUIRE(r.has_value());
      INFO("trial " << trial);
      CHECK(r.value().outcome == refine_outcome::strip_ends);
    }
    // Where its light reaches the crossing, it is one (the occluded-arm case above, here at
    // 1 sigma past the centre line).
    for (int trial = 0; trial < 8; ++trial) {
      drawn_crossing s = random_crossing(rng, false);
      s.noise_dn = 1.0;
      double tu = 0.0, tv = 0.0;
      truth(s, tu, tv);
      s.occlude_u0 = tu + s.sigma_px;
      const auto px = quantise(s, render_clean(s), rng);
      const auto r = make_refiner(s.sigma_px).refine(view(s, px), candidate_near(tu, tv, rng, 2.0));
      REQUIRE(r.has_value());
      INFO("trial " << trial);
      CHECK(r.value().outcome == refine_outcome::ok);
    }
  }
}

TEST_CASE("rcm: failures give their outcome") {
  std::mt19937 rng(11);
  drawn_crossing s = random_crossing(rng, false);
  double tu = 0.0, tv = 0.0;
  truth(s, tu, tv);
  const rcm_refiner rcm = make_refiner(s.sigma_px);
  SUBCASE("no horizontal strip") {
    s.amp_h_dn = 0.0;
    const auto px = quantise(s, render_clean(s), rng);
    const auto r = rcm.refine(view(s, px), candidate_near(tu, tv, rng, 1.0));
    REQUIRE(r.has_value());
    CHECK(r.value().outcome == refine_outcome::too_few_horizontal);
    CHECK(r.value().cov_uu_px2 == 0.0f);
  }
  SUBCASE("no vertical strip") {
    s.amp_v_dn = 0.0;
    const auto px = quantise(s, render_clean(s), rng);
    const auto r = rcm.refine(view(s, px), candidate_near(tu, tv, rng, 1.0));
    REQUIRE(r.has_value());
    CHECK(r.value().outcome == refine_outcome::too_few_vertical);
  }
  SUBCASE("a dark image") {
    s.amp_h_dn = 0.0;
    s.amp_v_dn = 0.0;
    s.noise_dn = 2.0;
    const auto px = quantise(s, render_clean(s), rng);
    const auto r = rcm.refine(view(s, px), candidate_near(tu, tv, rng, 1.0));
    REQUIRE(r.has_value());
    CHECK(r.value().outcome == refine_outcome::too_few_horizontal);
  }
  SUBCASE("nearly parallel strips") {
    // The "horizontal" strip at dv/du = 0.7 (35 degrees) and the "vertical" one at du/dv = 1
    // (45 degrees): 10 degrees apart, below rcm_min_crossing_angle_rad. Both are still within
    // 45 degrees of their cut directions, so both give centres.
    s.horizontal.p1 = 0.7;
    s.vertical.p1 = 1.0;
    const auto px = quantise(s, render_clean(s), rng);
    double pu = 0.0, pv = 0.0;
    truth(s, pu, pv);
    const auto r = rcm.refine(view(s, px), candidate_near(pu, pv, rng, 0.0));
    REQUIRE(r.has_value());
    CHECK(r.value().outcome == refine_outcome::parallel_strips);
  }
  SUBCASE("a candidate 9.9 px from the crossing") {
    // Both strips are still found (the first cuts search +-(3 + k/2) px), but their intersection
    // lies beyond max_move_px (2 x 3 + 2 = 8 px) of the candidate.
    const auto px = quantise(s, render_clean(s), rng);
    crossing_candidate c;
    c.u_px = static_cast<std::int32_t>(std::lround(tu + 7.0));
    c.v_px = static_cast<std::int32_t>(std::lround(tv + 7.0));
    rcm_detail det;
    const auto r = rcm.refine(view(s, px), c, &det);
    REQUIRE(r.has_value());
    CHECK(r.value().outcome == refine_outcome::moved_too_far);
    CHECK(det.horizontal.inliers >= rcm.config().min_centres);
    CHECK(det.vertical.inliers >= rcm.config().min_centres);
    // With a larger allowance the same candidate gives the crossing.
    rcm_config far = rcm.config();
    far.max_move_px = 14.0f;
    const auto rf = rcm_refiner::create(far).value().refine(view(s, px), c);
    REQUIRE(rf.has_value());
    REQUIRE(rf.value().outcome == refine_outcome::ok);
    CHECK(std::hypot(rf.value().u_px - tu, rf.value().v_px - tv) < 0.05);
  }
  SUBCASE("a candidate near a lone strip end") {
    // Only the vertical strip is present near the candidate; the horizontal strip runs 20 px
    // below it, out of the first cuts' window: too few horizontal centres, not a wrong point.
    const auto px = quantise(s, render_clean(s), rng);
    crossing_candidate c = candidate_near(tu, tv - 20.0, rng, 0.0);
    const auto r = rcm.refine(view(s, px), c);
    REQUIRE(r.has_value());
    // Either no horizontal centres at all, or the column cuts caught the tilted vertical strip
    // itself (at 45 degrees or more from them: poor centres, or the same strip twice, whose
    // fits then do not cross near the candidate): any outcome but ok.
    CHECK(r.value().outcome != refine_outcome::ok);
  }
}

TEST_CASE("rcm: bad arguments give a status") {
  rcm_config cfg;
  CHECK(rcm_refiner::create(cfg).has_value());
  rcm_config bad = cfg;
  bad.strip_sigma_px = 0.1f;
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.roi_radius_px = 200.0f;
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.roi_radius_px = std::nanf("");
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.exclusion_radius_px = 23.0f;
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.min_centres = 2;
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.max_move_px = 25.0f;  // beyond R = 24
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.max_degree = 3;
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);
  bad = cfg;
  bad.max_gap_cuts = 0;
  CHECK(rcm_refiner::create(bad).error() == status::invalid_argument);

  // rcm_config_for keeps R clear of the exclusion disc for any valid strip and any spacing.
  for (float sigma = 0.5f; sigma <= 5.0f; sigma += 0.5f)
    for (float spacing = 1.0f; spacing <= 400.0f; spacing *= 2.0f) {
      CAPTURE(sigma);
      CAPTURE(spacing);
      const auto made = rcm_refiner::create(rcm_config_for(sigma, spacing));
      REQUIRE(made.has_value());
      CHECK(made.value().config().roi_radius_px >= made.value().config().exclusion_radius_px + 3.0f);
    }
  CHECK(rcm_refiner::create(rcm_config_for(7.0f, 100.0f)).error() == status::invalid_argument);

  const rcm_refiner rcm = rcm_refiner::create(cfg).value();
  std::vector<std::uint8_t> px(64 * 64, 0);
  const image_view<std::uint8_t> img(px.data(), 64, 64, 64);
  crossing_candidate c;
  c.u_px = 64;
  c.v_px = 10;
  CHECK(rcm.refine(img, c).error() == status::invalid_argument);
  c.u_px = -1;
  CHECK(rcm.refine(img, c).error() == status::invalid_argument);
  c.u_px = 10;
  CHECK(rcm.refine(image_view<std::uint8_t>(), c).error() == status::invalid_argument);
  crossing_point out[2];
  CHECK(rcm.refine_all(img, &c, 1, out, 0) == status::invalid_argument);
  CHECK(rcm.refine_all(img, nullptr, 1, out, 2) == status::invalid_argument);
  std::size_t good = 99;
  CHECK(rcm.refine_all(img, &c, 1, out, 2, &good) == status::ok);
  CHECK(good == 0);
  CHECK(out[0].outcome != refine_outcome::ok);
  // A candidate at the image edge: the cuts would leave the image; no crash, an outcome.
  c.u_px = 0;
  c.v_px = 0;
  const auto r = rcm.refine(img, c);
  REQUIRE(r.has_value());
  CHECK(r.value().outcome != refine_outcome::ok);
}

// On the laser-grid simulator at random rigs (focal length, baseline, distance, distortion,
// grid pitch and roll, strip width drawn by sim::random_grid_setup), candidates drawn within
// 3 px of the truth: the refined crossings against the simulator's truth.
#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"

TEST_CASE("rcm: simulated frames at random rigs") {
  using namespace ridgeline;
  sim::rng r(20261224);
  std::mt19937 jitter(3);
  for (int rig = 0; rig < 4; ++rig) {
    sim::grid_setup g = sim::random_grid_setup(r, 320, 480);
    const sim::grid_surface kind = rig % 2 == 0 ? sim::grid_surface::plane : sim::grid_surface::fold_convex;
    sim::grid_scene scene = sim::make_grid_scene(kind, g.working_distance_mm, &r);
    // Untextured: the accuracy of the method itself (a texture whose period in the image is a
    // few strip widths moves the strips' intensity peaks; the bench measures textured scenes).
    scene.texture_contrast = 0.0;
    const int w = g.rig.left.width_px, h = g.rig.left.height_px;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
    REQUIRE(sim::render_grid_image(g, scene, sim::grid_camera::left, 11u + rig,
                                   mutable_image_view<std::uint8_t>{img.data(), w, h, w, 8}) == status::ok);
    std::vector<sim::crossing_truth> truth(1024);
    sim::grid_truth_summary sum;
    REQUIRE(sim::grid_truth(g, scene, truth.data(), truth.size(), sum) == status::ok);
    const double f = g.rig.left.camera.fx_px;
    const rcm_refiner rcm = rcm_refiner::create(rcm_config_for(static_cast<float>(g.projector.sigma_rad * f),
                                                               static_cast<float>(g.projector.pitch_rad * f)))
                                .value();
    const image_view<std::uint8_t> view(img.data(), w, h, w, 8);
    double sq = 0.0, sq_cand = 0.0;
    int n = 0, clean = 0, refused = 0;
    for (int k = 0; k < sum.stored; ++k) {
      const sim::crossing_truth& t = truth[static_cast<std::size_t>(k)];
      if (!t.clean_left()) continue;
      ++clean;
      const crossing_candidate c = candidate_near(t.u_left_px, t.v_left_px, jitter, 3.0);
      const auto p = rcm.refine(view, c);
      REQUIRE(p.has_value());
      if (p.value().outcome != refine_outcome::ok) {
        ++refused;
        continue;
      }
      const double e2 = std::pow(p.value().u_px - t.u_left_px, 2) + std::pow(p.value().v_px - t.v_left_px, 2);
      sq += e2;
      sq_cand += std::pow(c.u_px - t.u_left_px, 2) + std::pow(c.v_px - t.v_left_px, 2);
      ++n;
    }
    CAPTURE(rig);
    REQUIRE(n > 0);
    const double rms = std::sqrt(sq / n), rms_cand = std::sqrt(sq_cand / n);
    MESSAGE("rig " << rig << " (" << w << " x " << h << ", " << std::string(to_string(kind)) << "): " << n << " of " << clean
                   << " clean crossings refined, RMS " << rms << " px (candidates " << rms_cand << " px)");
    CHECK(refused <= clean / 20);
    CHECK(rms < 0.05);
    CHECK(rms < rms_cand / 10.0);

    // The same rig with the simulator's weak texture (contrast 0.08): worse, but still far
    // better than the candidates.
    scene.texture_contrast = 0.08;
    REQUIRE(sim::render_grid_image(g, scene, sim::grid_camera::left, 11u + rig,
                                   mutable_image_view<std::uint8_t>{img.data(), w, h, w, 8}) == status::ok);
    double sq_tex = 0.0;
    int n_tex = 0;
    for (int k = 0; k < sum.stored; ++k) {
      const sim::crossing_truth& t = truth[static_cast<std::size_t>(k)];
      if (!t.clean_left()) continue;
      const crossing_candidate c = candidate_near(t.u_left_px, t.v_left_px, jitter, 3.0);
      const auto p = rcm.refine(view, c);
      REQUIRE(p.has_value());
      if (p.value().outcome != refine_outcome::ok) continue;
      sq_tex += std::pow(p.value().u_px - t.u_left_px, 2) + std::pow(p.value().v_px - t.v_left_px, 2);
      ++n_tex;
    }
    REQUIRE(n_tex > 0);
    MESSAGE("  textured: RMS " << std::sqrt(sq_tex / n_tex) << " px");
    CHECK(n_tex >= clean - clean / 20);
    CHECK(std::sqrt(sq_tex / n_tex) < 0.3);
  }
}
