// centre_estimator::two (extract/two_component.hpp): the fit against the Cramer-Rao bound of
// its model, its fallbacks, the single stripe's width measured on the fly, and both extractors.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/two_component.hpp"
#include "ridgeline/sim/cramer_rao.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

// The file's names in a namespace of their own: the unity builds put several test files in one
// translation unit (tests/CMakeLists.txt).
namespace two_component_test {

namespace {

constexpr int line_px = 96;
constexpr double background_dn = 10.0;

// Background + two pixel-integrated Gaussians (as stripe_frame.hpp renders them) + noise,
// rounded and clipped to 8 bits.
void render_line(double m1, double a1, double m2, double a2, double sigma, double noise, sim::rng& g,
                 std::uint8_t* px) {
  for (int x = 0; x < line_px; ++x) {
    double v = background_dn + a1 * sim::pixel_gaussian(x, m1, sigma) + a2 * sim::pixel_gaussian(x, m2, sigma);
    if (noise > 0) v += noise * g.normal();
    v = std::floor(v + 0.5);
    px[x] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

struct mixture_result {
  int trials = 0, resolved = 0, swapped = 0;
  double bias1 = 0, rms1 = 0, bias2 = 0, rms2 = 0;  // each fitted centre against the line on its side
  double crb1 = 0, crb2 = 0;                         // RMS of the per-trial bounds
};

// `trials` lines with the lines at m1 and m1 + sep * sigma (random phase), fitted over the
// pixels within 3 sigma of either, with the true spread and a lone stripe's moment over the
// same kind of window as the reference.
mixture_result run_mixture(double sep_sigma, double ratio, double sigma, double noise, int trials, std::uint64_t seed) {
  mixture_result r;
  sim::rng g(seed);
  const double a1 = 160.0, a2 = ratio * a1;
  const float s = static_cast<float>(std::sqrt(sigma * sigma + 1.0 / 12.0));
  std::uint8_t px[line_px];
  render_line(48.3, a1, 48.3, 0.0, sigma, 0.0, g, px);
  region_shape single{};
  REQUIRE(measure_region_shape(px, line_px, static_cast<int>(std::floor(48.3 - 3 * sigma)),
                               static_cast<int>(std::ceil(48.3 + 3 * sigma)), single));
  double crb1 = 0, crb2 = 0;
  for (int t = 0; t < trials; ++t) {
    const double m1 = 40.0 + g.uniform(0.0, 1.0), m2 = m1 + sep_sigma * sigma;
    render_line(m1, a1, m2, a2, sigma, noise, g, px);
    const int first = static_cast<int>(std::floor(m1 - 3 * sigma)), last = static_cast<int>(std::ceil(m2 + 3 * sigma));
    region_shape sh{};
    REQUIRE(measure_region_shape(px, line_px, first, last, sh));
    const result<sim::two_component_crb> b = sim::crb_two_component(m1, a1, m2, a2, sigma, noise, first, last);
    REQUIRE(b);
    crb1 += b.value().m1_px * b.value().m1_px;
    crb2 += b.value().m2_px * b.value().m2_px;
    ++r.trials;
    const two_fit f = fit_two_components(px, line_px, first, last, s, sh, single.spread_px2, 0.5f, 8.0f, 3.0f);
    CHECK(f.iterations <= two_component_max_iterations);
    if (!f.resolved()) continue;
    CHECK(f.a1_dn >= f.a2_dn);
    ++r.resolved;
    const double f1 = f.m1.px(), f2 = f.m2.px();
    r.swapped += f1 > f2;
    const double d1 = (f1 < f2 ? f1 : f2) - m1, d2 = (f1 < f2 ? f2 : f1) - m2;
    r.bias1 += d1;
    r.rms1 += d1 * d1;
    r.bias2 += d2;
    r.rms2 += d2 * d2;
  }
  r.crb1 = std::sqrt(crb1 / r.trials);
  r.crb2 = std::sqrt(crb2 / r.trials);
  if (r.resolved > 0) {
    r.bias1 /= r.resolved;
    r.bias2 /= r.resolved;
    r.rms1 = std::sqrt(r.rms1 / r.resolved);
    r.rms2 = std::sqrt(r.rms2 / r.resolved);
  }
  return r;
}

// A frame whose stripe has a second line of the same width `offset_px` beside it at `ratio`
// of its height: merged into one candidate region for offsets below about 3 sigma.
sim::stripe_scenario merged_scenario(int w, int h, double offset_px, double ratio) {
  sim::stripe_scenario sc = sim::make_scenario(sim::scenario_id::clean, w, h);
  sc.reflection_ratio = ratio;
  sc.reflection_offset_px = offset_px;
  sc.reflection_sigma_px = sc.sigma_px;
  return sc;
}

template <typename Pixel>
void render(const sim::stripe_scenario& sc, std::uint64_t seed, std::vector<Pixel>& img,
            std::vector<sim::truth_row>& truth) {
  img.assign(static_cast<std::size_t>(sc.width_px * sc.height_px), 0);
  truth.assign(static_cast<std::size_t>(sc.height_px), sim::truth_row{});
  mutable_image_view<Pixel> mv{img.data(), sc.width_px, sc.height_px, sc.width_px, sc.bit_depth};
  REQUIRE(sim::render_stripe_frame(sc, seed, mv, truth.data(), truth.size()) == status::ok);
}

extractor_config two_config() {
  extractor_config c;
  c.centre = centre_estimator::two;
  return c;
}

}  // namespace

TEST_CASE("two_component: the fit comes within 1.6x of the Cramer-Rao bound from 2 sigma apart") {
  // sigma 2 px, 160 DN, noise 2 DN: the bound is 0.019-0.034 px for the brighter line and
  // 0.02-0.34 px for the other; every fit resolves, bias and RMS over 300 seeded lines.
  std::uint64_t seed = 11;
  for (double sep : {2.0, 3.0, 4.0, 6.0})
    for (double ratio : {0.1, 0.3, 0.5, 0.7, 0.9}) {
      const mixture_result r = run_mixture(sep, ratio, 2.0, 2.0, 300, seed++);
      CAPTURE(sep);
      CAPTURE(ratio);
      CAPTURE(r.rms1);
      CAPTURE(r.crb1);
      CAPTURE(r.rms2);
      CAPTURE(r.crb2);
      // A tenth of the height 2 sigma away is at the edge of what the noise resolves.
      CHECK(r.resolved >= r.trials * (ratio < 0.2 && sep < 2.5 ? 90 : 99) / 100);
      CHECK(r.swapped == 0);
      CHECK(r.rms1 <= 1.6 * r.crb1);
      CHECK(r.rms2 <= 1.6 * r.crb2);
      CHECK(std::fabs(r.bias1) <= 0.5 * r.crb1);
      CHECK(std::fabs(r.bias2) <= 0.5 * r.crb2);
    }
}

TEST_CASE("two_component: the Cramer-Rao bound of the two-component model") {
  // Far apart, each line's bound is that of a lone line (the one-parameter bound of
  // cramer_rao.hpp is a little lower: it knows the height and the background).
  sim::stripe_scenario sc{};
  sc.width_px = line_px;
  sc.sigma_px = 2.0;
  sc.noise_sigma_dn = 2.0;
  const double lone = sim::crb_row_std_px(sc, 30.3, 160.0).value();
  const sim::two_component_crb far = sim::crb_two_component(30.3, 160.0, 60.3, 160.0, 2.0, 2.0, 15, 75).value();
  CHECK(far.m1_px == doctest::Approx(far.m2_px).epsilon(1e-6));
  CHECK(far.m1_px >= lone);
  CHECK(far.m1_px <= 1.1 * lone);
  // The bound grows without limit as the lines merge, and at a fifth of the height the
  // dimmer line's bound is about five times the brighter's.
  double last = 0;
  for (double sep : {4.0, 2.0, 1.0, 0.5, 0.25}) {
    const sim::two_component_crb b = sim::crb_two_component(40.0, 160.0, 40.0 + sep * 2.0, 160.0, 2.0, 2.0, 30, 60).value();
    CHECK(b.m1_px > last);
    last = b.m1_px;
  }
  CHECK(last > 1.0);
  const sim::two_component_crb weak = sim::crb_two_component(40.0, 160.0, 52.0, 32.0, 2.0, 2.0, 30, 62).value();
  CHECK(weak.m2_px / weak.m1_px == doctest::Approx(5.0).epsilon(0.1));
  CHECK(!sim::crb_two_component(40.0, 160.0, 40.0, 80.0, 2.0, 2.0, 30, 50));  // one line: singular
  CHECK(sim::crb_two_component(40.0, -1.0, 44.0, 80.0, 2.0, 2.0, 30, 50).error() == status::invalid_argument);
}

TEST_CASE("two_component: closer than the noise can resolve, the fit falls back to one line") {
  // A quarter sigma apart the pair is one line to within the noise: nearly every fit says so
  // (too_close, no_second or another fallback), never NaN.
  std::uint64_t seed = 101;
  for (double ratio : {0.1, 0.5, 0.9}) {
    const mixture_result r = run_mixture(0.25, ratio, 2.0, 2.0, 200, seed++);
    CAPTURE(ratio);
    CHECK(r.resolved <= r.trials / 10);
  }
  // A lone line is one line.
  sim::rng g(7);
  std::uint8_t px[line_px];
  int resolved = 0;
  for (int t = 0; t < 200; ++t) {
    const double m = 40.0 + g.uniform(0.0, 1.0);
    render_line(m, 160.0, m, 0.0, 2.0, 2.0, g, px);
    region_shape sh{};
    REQUIRE(measure_region_shape(px, line_px, 33, 48, sh));
    const two_fit f = fit_two_components(px, line_px, 33, 48, 2.0207f, sh, 3.8f, 0.5f, 8.0f);
    resolved += f.resolved();
  }
  CHECK(resolved <= 4);
  // A lone line wider than the stripe (2.5 px against 2): two lines of 2 px can imitate it, one
  // line of free width explains it as well, and so it is one line.
  int wide_resolved = 0, wide_one_line = 0;
  for (int t = 0; t < 200; ++t) {
    const double m = 40.0 + g.uniform(0.0, 1.0);
    render_line(m, 110.0, m, 0.0, 2.5, 2.0, g, px);
    region_shape sh{};
    REQUIRE(measure_region_shape(px, line_px, 31, 49, sh));
    const two_fit f = fit_two_components(px, line_px, 31, 49, 2.0207f, sh, 3.8f, 0.5f, 8.0f, 3.0f);
    wide_resolved += f.resolved();
    wide_one_line += f.outcome == two_fit_outcome::one_line;
  }
  CHECK(wide_resolved <= 10);
  CHECK(wide_one_line >= 100);
  // Inputs the fit cannot take.
  region_shape sh{};
  CHECK(fit_two_components(px, line_px, 10, 12, 2.0f, sh, 4.0f, 0.5f).outcome == two_fit_outcome::bad_input);
  CHECK(fit_two_components(px, line_px, 10, 30, 0.0f, sh, 4.0f, 0.5f).outcome == two_fit_outcome::bad_input);
  CHECK(fit_two_components(px, line_px, 80, 100, 2.0f, sh, 4.0f, 0.5f).outcome == two_fit_outcome::bad_input);
  CHECK(!measure_region_shape(px, line_px, 0, 90, sh));  // wider than the widest window
}

TEST_CASE("two_component: the single stripe's width, measured on the fly, converges to the true one") {
  // Lone stripes, and stripes with a wider reflection (1.25 sigma, 55 %) 6 sigma away in a
  // region of its own: the width is the stripe's (each line offers its brightest region only).
  for (double sigma : {1.5, 2.0, 3.0}) {
    for (double refl : {0.0, 0.55}) {
      sim::stripe_scenario sc = merged_scenario(320, 240, 6.0 * sigma, refl);
      sc.sigma_px = sigma;
      sc.reflection_sigma_px = 1.25 * sigma;
      extractor_config cfg = two_config();
      cfg.max_region_width_px = 32;
      static frame_extractor<std::uint8_t, 1024> fx;
      REQUIRE(fx.configure(cfg) == status::ok);
      fx.reset_width();  // the same configuration as the last round's keeps its width
      CHECK(!fx.width().measured());
      CHECK(fx.width().sigma_px() == doctest::Approx(std::sqrt(4.0 + 1.0 / 12.0)));  // the default, 2 px
      std::vector<std::uint8_t> img;
      std::vector<sim::truth_row> truth;
      std::vector<stripe_point> pts(static_cast<std::size_t>(sc.height_px));
      const double expected = std::sqrt(sigma * sigma + 1.0 / 12.0);
      CAPTURE(sigma);
      CAPTURE(refl);
      for (int f = 0; f < 3; ++f) {
        render(sc, 40u + static_cast<unsigned>(f), img, truth);
        REQUIRE(fx.extract(image_view<std::uint8_t>(img.data(), sc.width_px, sc.height_px, sc.width_px, 8), pts.data(),
                           pts.size()) == status::ok);
        // The first frame fits with the default; from the second on with the last frame's.
        CHECK(fx.width().measured() == (f > 0));
        if (f > 0) CHECK(fx.width().sigma_px() == doctest::Approx(expected).epsilon(0.03));
        CHECK(fx.width().frame_regions() >= static_cast<std::uint32_t>(sc.height_px * 9 / 10));
      }
    }
  }
  // extract_all (which reconfigures the policy) keeps the width; a new cfg.two starts again.
  {
    sim::stripe_scenario sc = merged_scenario(320, 240, 18.0, 0.0);
    sc.sigma_px = 3.0;
    static frame_extractor<std::uint8_t, 1024> fx;
    extractor_config cfg = two_config();
    REQUIRE(fx.configure(cfg) == status::ok);
    std::vector<std::uint8_t> img;
    std::vector<sim::truth_row> truth;
    std::vector<stripe_point> pts(static_cast<std::size_t>(sc.height_px));
    render(sc, 1, img, truth);
    const image_view<std::uint8_t> view(img.data(), sc.width_px, sc.height_px, sc.width_px, 8);
    REQUIRE(fx.extract(view, pts.data(), pts.size()) == status::ok);
    REQUIRE(fx.extract_all(view, [](std::int32_t, const stripe_point&) {}) == status::ok);
    CHECK(fx.width().measured());
    CHECK(fx.width().sigma_px() == doctest::Approx(std::sqrt(9.0 + 1.0 / 12.0)).epsilon(0.03));
    REQUIRE(fx.configure(cfg) == status::ok);  // the same: kept
    CHECK(fx.width().measured());
    cfg.two.default_sigma_q8 = 384;
    REQUIRE(fx.configure(cfg) == status::ok);  // another: from its default again
    CHECK(!fx.width().measured());
    CHECK(fx.width().sigma_px() == doctest::Approx(std::sqrt(1.5 * 1.5 + 1.0 / 12.0)));
  }
  // Every line merged: no line offers a sample, and the width in use stays the default.
  const sim::stripe_scenario sc = merged_scenario(320, 240, 5.0, 0.4);
  static frame_extractor<std::uint8_t, 1024> fx;
  REQUIRE(fx.configure(two_config()) == status::ok);
  std::vector<std::uint8_t> img;
  std::vector<sim::truth_row> truth;
  std::vector<stripe_point> pts(static_cast<std::size_t>(sc.height_px));
  for (int f = 0; f < 2; ++f) {
    render(sc, 60u + static_cast<unsigned>(f), img, truth);
    REQUIRE(fx.extract(image_view<std::uint8_t>(img.data(), sc.width_px, sc.height_px, sc.width_px, 8), pts.data(),
                       pts.size()) == status::ok);
  }
  CHECK(!fx.width().measured());
  CHECK(fx.width().frame_regions() < 16u);
}

TEST_CASE("two_component: a merged second line no longer pulls the centre; single regions keep their cog") {
  // The second line 2.5 sigma beside the stripe at 40 % of its height: equation 7 makes one
  // region of both, and the centre of gravity lands 0.7 px towards it.
  const sim::stripe_scenario sc = merged_scenario(320, 240, 5.0, 0.4);
  std::vector<std::uint8_t> img;
  std::vector<sim::truth_row> truth;
  static frame_extractor<std::uint8_t, 1024> cog, two;
  REQUIRE(cog.configure(extractor_config{}) == status::ok);
  REQUIRE(two.configure(two_config()) == status::ok);
  std::vector<stripe_point> pc(static_cast<std::size_t>(sc.height_px)), pt(pc.size());
  for (int f = 0; f < 2; ++f) {  // the first frame measures the width
    render(sc, 70u + static_cast<unsigned>(f), img, truth);
    const image_view<std::uint8_t> view(img.data(), sc.width_px, sc.height_px, sc.width_px, 8);
    REQUIRE(cog.extract(view, pc.data(), pc.size()) == status::ok);
    REQUIRE(two.extract(view, pt.data(), pt.size()) == status::ok);
  }
  double cog_bias = 0, two_sq = 0, second_sq = 0;
  int n = 0;
  for (std::size_t y = 0; y < pt.size(); ++y) {
    if (!truth[y].present || !pt[y].valid() || !pc[y].valid()) continue;
    ++n;
    cog_bias += pc[y].x.px() - truth[y].x_px;
    const double e = pt[y].x.px() - truth[y].x_px;
    two_sq += e * e;
    if (pt[y].second_amplitude_dn > 0) {
      const double e2 = pt[y].second_x.px() - (truth[y].x_px + 5.0);
      second_sq += e2 * e2;
      CHECK(pt[y].amplitude_dn > pt[y].second_amplitude_dn);
      CHECK(pt[y].second_amplitude_dn == doctest::Approx(80).epsilon(0.25));
    }
  }
  REQUIRE(n > sc.height_px * 9 / 10);
  cog_bias /= n;
  const double two_rms = std::sqrt(two_sq / n);
  // The two-component bound of each row over the pixels within 3 sigma of either line.
  double crb_sq = 0;
  int crb_n = 0;
  for (std::size_t y = 0; y < pt.size(); ++y) {
    if (!truth[y].present) continue;
    const double x0 = truth[y].x_px;
    const result<sim::two_component_crb> b =
        sim::crb_two_component(x0, sc.peak_dn, x0 + 5.0, 0.4 * sc.peak_dn, sc.sigma_px, sc.noise_sigma_dn,
                               static_cast<std::int32_t>(std::floor(x0 - 6.0)), static_cast<std::int32_t>(std::ceil(x0 + 11.0)));
    REQUIRE(b);
    crb_sq += b.value().m1_px * b.value().m1_px;
    ++crb_n;
  }
  const double crb = std::sqrt(crb_sq / crb_n);
  CAPTURE(cog_bias);
  CAPTURE(two_rms);
  CAPTURE(crb);
  CHECK(cog_bias > 0.5);
  CHECK(two_rms < 0.06);
  CHECK(two_rms <= 1.3 * crb);  // measured 0.020 px against 0.021 px
  CHECK(two.stats().two_resolved_regions >= static_cast<std::uint32_t>(n * 95 / 100));
  CHECK(two.stats().two_fitted_regions >= two.stats().two_resolved_regions);
  CHECK(std::sqrt(second_sq / two.stats().two_resolved_regions) < 0.15);

  // Lone stripes: hardly anything is flagged, and every region kept single has its cog centre
  // to the bit (and so do the chosen points).
  for (sim::scenario_id id : {sim::scenario_id::clean, sim::scenario_id::noisy, sim::scenario_id::dropouts_short}) {
    const sim::stripe_scenario s1 = sim::make_scenario(id, 320, 240);
    for (int f = 0; f < 2; ++f) {
      render(s1, 90u + static_cast<unsigned>(f), img, truth);
      const image_view<std::uint8_t> view(img.data(), s1.width_px, s1.height_px, s1.width_px, 8);
      REQUIRE(cog.extract(view, pc.data(), pc.size()) == status::ok);
      REQUIRE(two.extract(view, pt.data(), pt.size()) == status::ok);
    }
    CAPTURE(std::string(sim::to_string(id)));
    CHECK(two.stats().two_resolved_regions <= 2u);
    CHECK(two.stats().two_fitted_regions <= static_cast<std::uint32_t>(s1.height_px / 20));
    for (std::size_t y = 0; y < pt.size(); ++y) {
      if (pt[y].second_amplitude_dn != 0 || pt[y].source != point_source::measured) continue;
      CHECK(pt[y].x == pc[y].x);
      CHECK(pt[y].second_x == pt[y].x);
      CHECK(pt[y].source == pc[y].source);
    }
  }
}

TEST_CASE("two_component: the column stream gives the line extractor's points") {
  struct variant {
    double offset;
    int filter;
  };
  // Mean filters 1 and 7 change the margin the column stream has (mean_filter / 2 + 1).
  for (variant v : {variant{5.0, 3}, variant{7.0, 3}, variant{12.0, 3}, variant{5.0, 1}, variant{4.0, 7}}) {
    const double offset = v.offset;
    const sim::stripe_scenario sc = merged_scenario(200, 150, offset, 0.45);
    std::vector<std::uint8_t> a, t(static_cast<std::size_t>(200 * 150));
    std::vector<sim::truth_row> truth;
    extractor_config cfg = two_config();
    cfg.axis = stripe_axis::cols;
    cfg.mean_filter_width_px = v.filter;
    CAPTURE(v.filter);
    static frame_extractor<std::uint8_t, 1024, 4> whole;
    static column_stream_extractor<std::uint8_t, 1024, 4, 32> cs;
    REQUIRE(whole.configure(cfg) == status::ok);
    REQUIRE(cs.configure(cfg) == status::ok);
    whole.reset_width();
    cs.reset_width();
    for (int f = 0; f < 3; ++f) {
      render(sc, 5u + static_cast<unsigned>(f), a, truth);
      mutable_image_view<std::uint8_t> mv{a.data(), 200, 150, 200, 8};
      mutable_image_view<std::uint8_t> tv{t.data(), 150, 200, 150, 8};
      REQUIRE(sim::transpose(mv.view(), tv) == status::ok);
      std::vector<stripe_point> expected(150);
      REQUIRE(whole.extract(tv.view(), expected.data(), expected.size()) == status::ok);
      REQUIRE(cs.begin(150, 8) == status::ok);
      for (int y = 0; y < 200; ++y) REQUIRE(cs.push_row(tv.view().row(y)) == status::ok);
      std::vector<stripe_point> got;
      REQUIRE(cs.finish([&](std::int32_t, const stripe_point& p) { got.push_back(p); }) == status::ok);
      REQUIRE(got.size() == expected.size());
      CAPTURE(offset);
      CAPTURE(f);
      for (std::size_t i = 0; i < got.size(); ++i) {
        CAPTURE(i);
        CHECK(got[i].x == expected[i].x);
        CHECK(got[i].second_x == expected[i].second_x);
        CHECK(got[i].amplitude_dn == expected[i].amplitude_dn);
        CHECK(got[i].second_amplitude_dn == expected[i].second_amplitude_dn);
        CHECK(got[i].source == expected[i].source);
      }
      CHECK(cs.stats().two_fitted_regions == whole.stats().two_fitted_regions);
      CHECK(cs.stats().two_resolved_regions == whole.stats().two_resolved_regions);
      CHECK(cs.width().sigma_px() == whole.width().sigma_px());
      if (offset < 6.0 && f > 0) CHECK(whole.stats().two_resolved_regions > 100u);
    }
  }
}

TEST_CASE("two_component: the floor's cut of a lone stripe's moments") {
  CHECK(floor_cut_spread_ratio(8.0f) == 1.0f);
  CHECK(floor_cut_kurtosis(8.0f) == 3.0f);
  // Against numerical integrals of (g - g(alpha)) over [-alpha, alpha] in double.
  for (double alpha : {1.5, 2.0, 3.0, 4.0, 5.0}) {
    double m0 = 0, m2 = 0, m4 = 0;
    const int steps = 200000;
    const double e = std::exp(-0.5 * alpha * alpha), du = 2 * alpha / steps;
    for (int i = 0; i < steps; ++i) {
      const double u = -alpha + (i + 0.5) * du, w = (std::exp(-0.5 * u * u) - e) * du;
      m0 += w;
      m2 += w * u * u;
      m4 += w * u * u * u * u;
    }
    CAPTURE(alpha);
    CHECK(floor_cut_spread_ratio(static_cast<float>(alpha)) == doctest::Approx(m2 / m0).epsilon(1e-4));
    CHECK(floor_cut_kurtosis(static_cast<float>(alpha)) == doctest::Approx(m4 * m0 / (m2 * m2)).epsilon(1e-3));
  }
}

TEST_CASE("two_component: the floor-cut tables against exp and erf in double") {
  // The closed forms of floor_cut_spread_ratio's and floor_cut_kurtosis's docs, in double (the
  // tables come from a series instead: scripts/gen-floor-cut-tables), at 20000 alphas that are
  // not the tables' nodes. Below alpha 1 the closed forms lose digits to cancellation, so the
  // check starts there; the integrals of the test above cover 1.5 .. 5 independently.
  double worst_ratio = 0.0, worst_kurtosis = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const double alpha = 1.0 + 7.0 * (i + 0.37) / 20000.0;
    const double e = std::exp(-0.5 * alpha * alpha);
    const double i0 = std::sqrt(2.0 * 3.14159265358979323846) * std::erf(alpha / std::sqrt(2.0));
    const double m0 = i0 - 2.0 * alpha * e, m2 = m0 - (2.0 / 3.0) * alpha * alpha * alpha * e;
    const double m4 = 3.0 * i0 - (2.0 * alpha * alpha * alpha + 6.0 * alpha) * e - 0.4 * std::pow(alpha, 5) * e;
    const float a = static_cast<float>(alpha);
    worst_ratio = std::max(worst_ratio, std::fabs(floor_cut_spread_ratio(a) - m2 / m0));
    worst_kurtosis = std::max(worst_kurtosis, std::fabs(floor_cut_kurtosis(a) - m4 * m0 / (m2 * m2)));
  }
  MESSAGE("floor-cut tables: worst |error| of the spread ratio " << worst_ratio << ", of the kurtosis "
                                                                   << worst_kurtosis);
  CHECK(worst_ratio < 1e-6);
  CHECK(worst_kurtosis < 2e-6);
  // The ends and the degenerate window.
  CHECK(floor_cut_spread_ratio(7.9999f) == doctest::Approx(1.0).epsilon(1e-6));
  CHECK(floor_cut_spread_ratio(0.1f) == 1.0f);
  CHECK(floor_cut_spread_ratio(-1.0f) == 1.0f);
  CHECK(floor_cut_spread_ratio(0.3f) == 0.05f);  // the clamp: 0.2 alpha^2 = 0.018
  CHECK(floor_cut_kurtosis(0.2f) == doctest::Approx(15.0 / 7.0).epsilon(2e-3));
  CHECK(floor_cut_kurtosis(std::nanf("")) == 3.0f);
}

TEST_CASE("two_component: the kurtosis pre-test spares the fits of a separate, wider line") {
  const sim::stripe_scenario sc = sim::make_scenario(sim::scenario_id::reflection55, 320, 240);
  std::vector<std::uint8_t> img;
  std::vector<sim::truth_row> truth;
  render(sc, 8, img, truth);
  const image_view<std::uint8_t> view(img.data(), sc.width_px, sc.height_px, sc.width_px, 8);
  std::vector<stripe_point> always(static_cast<std::size_t>(sc.height_px)), spared(always.size());
  static frame_extractor<std::uint8_t, 1024> fx;
  extractor_config cfg = two_config();
  REQUIRE(fx.configure(cfg) == status::ok);
  REQUIRE(fx.extract(view, always.data(), always.size()) == status::ok);
  const std::uint32_t fitted_always = fx.stats().two_fitted_regions;
  cfg.two.one_line_kurtosis_permille = 150;
  REQUIRE(fx.configure(cfg) == status::ok);
  REQUIRE(fx.extract(view, spared.data(), spared.size()) == status::ok);
  CHECK(fitted_always > static_cast<std::uint32_t>(sc.height_px / 2));  // the reflection's regions are wider
  CHECK(fx.stats().two_fitted_regions < fitted_always / 10);
  for (std::size_t y = 0; y < always.size(); ++y) CHECK(spared[y].x == always[y].x);  // the stripe is untouched
}

TEST_CASE("two_component: 12-bit frames") {
  sim::stripe_scenario sc = merged_scenario(320, 120, 5.0, 0.4);
  sc.bit_depth = 12;
  sc.peak_dn = 3200.0;
  sc.noise_sigma_dn = 32.0;
  sc.background_dn = 160.0;
  std::vector<std::uint16_t> img;
  std::vector<sim::truth_row> truth;
  static frame_extractor<std::uint16_t, 1024> fx;
  extractor_config cfg = default_config_for_bit_depth(12);
  cfg.centre = centre_estimator::two;
  REQUIRE(fx.configure(cfg) == status::ok);
  std::vector<stripe_point> pts(static_cast<std::size_t>(sc.height_px));
  render(sc, 3, img, truth);
  REQUIRE(fx.extract(image_view<std::uint16_t>(img.data(), sc.width_px, sc.height_px, sc.width_px, 12), pts.data(),
                     pts.size()) == status::ok);
  double sq = 0;
  int n = 0;
  for (std::size_t y = 0; y < pts.size(); ++y) {
    if (!truth[y].present || !pts[y].valid()) continue;
    const double e = pts[y].x.px() - truth[y].x_px;
    sq += e * e;
    ++n;
    if (pts[y].second_amplitude_dn > 0) CHECK(pts[y].second_amplitude_dn == doctest::Approx(1280).epsilon(0.2));
  }
  REQUIRE(n > sc.height_px * 9 / 10);
  CHECK(std::sqrt(sq / n) < 0.06);
  CHECK(fx.stats().two_resolved_regions >= static_cast<std::uint32_t>(n * 95 / 100));
}

TEST_CASE("two_component: configuration ranges") {
  extractor_config c = two_config();
  CHECK(validate(c) == status::ok);
  c.two.default_sigma_q8 = 10;
  CHECK(validate(c) == status::invalid_argument);
  c = two_config();
  c.two.margin_px = 9;
  CHECK(validate(c) == status::invalid_argument);
  c = two_config();
  c.two.min_separation_permille = 50;
  CHECK(validate(c) == status::invalid_argument);
  // The column stream needs the margin's rows in its ring too.
  c = two_config();
  c.max_region_width_px = 28;
  column_stream_extractor<std::uint8_t, 64, 4, 32> cs;
  CHECK(cs.configure(c) == status::invalid_argument);
  c.centre = centre_estimator::cog;
  CHECK(cs.configure(c) == status::ok);
}

}  // namespace two_component_test
