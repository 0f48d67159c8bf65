#include <doctest/doctest.h>

#include <cstdlib>
#include <initializer_list>

#include <cmath>

#include "ridgeline/extract/dwmf_score.hpp"

using namespace ridgeline;

namespace {
candidate cand(double x_px, int peak, int width = 6) {
  candidate c;
  c.x = subpixel::from_q8(static_cast<std::int32_t>(std::lround(x_px * 256)));
  c.peak_dn = static_cast<std::uint16_t>(peak);
  c.width_px = static_cast<std::uint16_t>(width);
  c.first_px = static_cast<std::int32_t>(x_px) - width / 2;
  return c;
}
double to_unit(std::uint32_t final_score) { return final_score / (1000.0 * score_one_q16); }
}  // namespace

TEST_CASE("DWMF-SS: the worked example of Figure 8") {
  // Row 1 holds the previously chosen (red) point; row 2 candidates a and b; row 3 continues a.
  // I(a) = 200, I(b) = 150, R = 28 columns, zValue = 5 px.
  const candidate row1[] = {cand(10, 190)};
  const candidate row2[] = {cand(11, 200), cand(19, 150)};
  const candidate row3[] = {cand(12, 195)};
  const candidate_span neighbours[] = {{row1, 1}, {row3, 1}};
  const subpixel prev = row1[0].x;
  extractor_config cfg;  // alpha 0.1, beta 0.8, gamma 0.1, zValue 5 px
  dwmf_scores s[2];
  dwmf_score_line({row2, 2}, neighbours, 2, &prev, 28, cfg, s);

  // By hand: L(a) = 2 (both neighbours within 5 px), L(b) = 0 -> Sc = 1, 0.
  // Si = 200/200, 150/200. Sh = 1 - 1/28, 1 - 9/28.
  const double expect_a = 0.1 * 1.0 + 0.8 * 1.0 + 0.1 * (1.0 - 1.0 / 28.0);
  const double expect_b = 0.1 * 0.0 + 0.8 * 0.75 + 0.1 * (1.0 - 9.0 / 28.0);
  CHECK(s[0].continuity_q16 == score_one_q16);
  CHECK(s[1].continuity_q16 == 0);
  CHECK(s[1].intensity_q16 == score_one_q16 * 3 / 4);
  CHECK(to_unit(s[0].final_score) == doctest::Approx(expect_a).epsilon(1e-4));
  CHECK(to_unit(s[1].final_score) == doctest::Approx(expect_b).epsilon(1e-4));
  CHECK(s[0].final_score > s[1].final_score);
  CHECK(choose_candidate({row2, 2}, neighbours, 2, &prev, 28, cfg, s) == 0);
}

TEST_CASE("DWMF-SS: continuity and history outvote a brighter glint when weighted so") {
  const candidate above[] = {cand(50, 120)};
  const candidate line[] = {cand(50.5, 120), cand(90, 250)};
  const candidate below[] = {cand(51, 118)};
  const candidate_span neighbours[] = {{above, 1}, {below, 1}};
  const subpixel prev = above[0].x;
  dwmf_scores s[2];
  extractor_config paper;
  CHECK(choose_candidate({line, 2}, neighbours, 2, &prev, 640, paper, s) == 1);  // beta 0.8 favours the glint
  extractor_config cont = paper;
  cont.alpha_continuity_permille = 600;
  cont.beta_intensity_permille = 200;
  cont.gamma_history_permille = 200;
  CHECK(choose_candidate({line, 2}, neighbours, 2, &prev, 640, cont, s) == 0);
}

TEST_CASE("DWMF-SS: equation 14 rejects dim and wide candidates") {
  const candidate line[] = {cand(10, 1000), cand(30, 99), cand(50, 100), cand(70, 900, 21)};
  dwmf_scores s[4];
  extractor_config cfg;
  dwmf_score_line({line, 4}, nullptr, 0, nullptr, 100, cfg, s);
  CHECK(s[0].final_score > 0);
  CHECK(s[1].final_score == 0);  // 9.9% of I_max
  CHECK(s[2].final_score > 0);   // exactly 10% stays
  CHECK(s[3].final_score == 0);  // 21 px > 20 px
  CHECK(s[0].history_q16 == 0);  // no previous point, no history score
}

TEST_CASE("spot policies: strongest, first, last skip rejected candidates") {
  const candidate line[] = {cand(10, 20), cand(30, 500), cand(50, 800), cand(70, 300), cand(90, 50)};
  dwmf_scores s[5];
  extractor_config cfg;
  cfg.policy = spot_policy::strongest;
  CHECK(choose_candidate({line, 5}, nullptr, 0, nullptr, 100, cfg, s) == 2);
  cfg.policy = spot_policy::first;
  CHECK(choose_candidate({line, 5}, nullptr, 0, nullptr, 100, cfg, s) == 1);  // 20 < 10% of 800
  cfg.policy = spot_policy::last;
  CHECK(choose_candidate({line, 5}, nullptr, 0, nullptr, 100, cfg, s) == 3);  // 50 < 80
  CHECK(choose_candidate({line, 0}, nullptr, 0, nullptr, 100, cfg, s) == -1);
}

TEST_CASE("spot policies: nearest follows the previous point, leading_edge the configured end") {
  const candidate line[] = {cand(10, 20), cand(30, 500), cand(50, 800), cand(70, 300), cand(90, 50)};
  dwmf_scores s[5];
  extractor_config cfg;
  cfg.policy = spot_policy::nearest;
  for (int prev_px : {0, 28, 41, 62, 75, 99}) {
    const subpixel prev = subpixel::from_px(prev_px);
    // The nearest of the candidates that equation 14 keeps (x 30, 50, 70), by brute force here.
    std::int32_t want = -1;
    for (std::int32_t k : {1, 2, 3})
      if (want < 0 || std::abs(10 + 20 * k - prev_px) < std::abs(10 + 20 * want - prev_px)) want = k;
    CHECK(choose_candidate({line, 5}, nullptr, 0, &prev, 100, cfg, s) == want);
  }
  // Without a previous point it is DWMF-SS: the brightest here (no neighbours).
  CHECK(choose_candidate({line, 5}, nullptr, 0, nullptr, 100, cfg, s) == 2);
  cfg.policy = spot_policy::leading_edge;
  cfg.leading_end = line_end::low_x;
  CHECK(choose_candidate({line, 5}, nullptr, 0, nullptr, 100, cfg, s) == 1);
  cfg.leading_end = line_end::high_x;
  CHECK(choose_candidate({line, 5}, nullptr, 0, nullptr, 100, cfg, s) == 3);
  CHECK(validate(cfg) == status::ok);
  cfg.leading_end = static_cast<line_end>(2);
  CHECK(validate(cfg) == status::invalid_argument);
}

TEST_CASE("spot policies and centre estimators read back from the names to_string writes") {
  for (std::uint8_t k = 0; k <= static_cast<std::uint8_t>(spot_policy::leading_edge); ++k) {
    const spot_policy p = static_cast<spot_policy>(k);
    spot_policy got = spot_policy::all;
    CHECK(spot_policy_from_string(to_string(p), got));
    CHECK(got == p);
  }
  for (std::uint8_t k = 0; k <= static_cast<std::uint8_t>(centre_estimator::robust); ++k) {
    const centre_estimator e = static_cast<centre_estimator>(k);
    centre_estimator got = centre_estimator::cog;
    CHECK(centre_estimator_from_string(to_string(e), got));
    CHECK(got == e);
  }
  spot_policy p = spot_policy::first;
  CHECK_FALSE(spot_policy_from_string("leading", p));
  CHECK_FALSE(spot_policy_from_string("leading-edge2", p));
  CHECK_FALSE(spot_policy_from_string(nullptr, p));
  CHECK(p == spot_policy::first);
}

TEST_CASE("DWMF-SS: history is clamped at zero beyond R") {
  const candidate line[] = {cand(5, 100), cand(95, 100)};
  const subpixel prev = subpixel::from_px(0);
  dwmf_scores s[2];
  extractor_config cfg;
  cfg.history_norm_px = 50;
  dwmf_score_line({line, 2}, nullptr, 0, &prev, 100, cfg, s);
  CHECK(s[0].history_q16 == score_one_q16 - score_one_q16 * 5 / 50);
  CHECK(s[1].history_q16 == 0);
}
