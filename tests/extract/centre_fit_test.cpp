// The centre estimators of issue 12 (extract/centre_fit.hpp): the integer Gaussian log fit
// (centre_estimator::peak), the half-level crossing midpoint, and the stripe-plus-halo fit
// that centre_estimator::robust runs from it (extract/halo_fit.hpp), against double references
// of the documented formulas and against the truth of pixel-integrated Gaussian stripes (with
// and without the simulator's one-sided halo) drawn at random.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "ridgeline/extract/candidate_finder.hpp"
#include "ridgeline/extract/centre_fit.hpp"
#include "ridgeline/sim/cramer_rao.hpp"
#include "ridgeline/sim/stripe_frame.hpp"

using namespace ridgeline;

namespace {

constexpr int line_px = 64;

struct profile_spec {
  double x0_px, sigma_px, peak_dn, background_dn;
  double noise_dn = 0, speckle = 0;
  double halo_ratio = 0, halo_decay_px = 6;  // a one-sided exponential tail from x0
  int halo_side = +1;                         // +1: toward larger x, -1: smaller
};

// A pixel-integrated Gaussian line (the simulator's own pixel model), rounded and clipped.
template <typename Pixel>
std::vector<Pixel> render(const profile_spec& s, double full_scale, std::mt19937& rng) {
  std::normal_distribution<double> n01(0, 1);
  std::vector<Pixel> v(line_px);
  for (int x = 0; x < line_px; ++x) {
    double laser = s.peak_dn * sim::pixel_gaussian(x, s.x0_px, s.sigma_px);
    if (s.halo_ratio > 0)
      laser += s.halo_ratio * s.peak_dn * sim::detail::pixel_exponential_tail(x, s.x0_px, s.halo_decay_px, s.halo_side);
    if (s.speckle > 0) laser *= std::fmax(0.0, 1 + s.speckle * n01(rng));
    double val = s.background_dn + laser + (s.noise_dn > 0 ? s.noise_dn * n01(rng) : 0.0);
    val = std::floor(val + 0.5);
    v[static_cast<std::size_t>(x)] = static_cast<Pixel>(std::fmin(std::fmax(val, 0.0), full_scale));
  }
  return v;
}

// The region the tests centre: the truth +- ceil(2.5 sigma) (at least 1 px each side).
void region_of(const profile_spec& s, int& first, int& last) {
  const int r = static_cast<int>(std::ceil(2.5 * s.sigma_px));
  const int c = static_cast<int>(std::lround(s.x0_px));
  first = c - (r < 1 ? 1 : r);
  last = c + (r < 1 ? 1 : r);
}

// The documented peak fit in double: floor the dimmer outside pixel, pixels outwards from the
// first brightest while a >= a_p / 64 and within 8 px, weights a^2 (density) or
// a^2 / (a^2 + (a_p / 16)^2) (linear), least squares of ln a on (1, u, u^2), vertex -b / 2c.
// NAN where the documented fit falls back (fewer than 3 pixels, no maximum, vertex outside).
// A clipped brightest pixel (>= sat) is left out, with a_p at the clipping level.
template <typename Pixel>
double reference_peak_fit(const std::vector<Pixel>& v, int first, int last, bool linear, double sat = 1e9) {
  const double floor = std::fmin(v[static_cast<std::size_t>(first - 1)], v[static_cast<std::size_t>(last + 1)]);
  int p = first;
  for (int x = first + 1; x <= last; ++x)
    if (v[static_cast<std::size_t>(x)] > v[static_cast<std::size_t>(p)]) p = x;
  const bool clipped = v[static_cast<std::size_t>(p)] >= sat;
  const double ap = (clipped ? sat : v[static_cast<std::size_t>(p)]) - floor;
  auto a = [&](int x) { return std::fmax(v[static_cast<std::size_t>(x)] - floor, 0.0); };
  int lo = p, hi = p;
  while (lo > first && lo > p - 8 && a(lo - 1) * 64 >= ap) --lo;
  while (hi < last && hi < p + 8 && a(hi + 1) * 64 >= ap) ++hi;
  if (hi - lo + 1 < 3 || (clipped && (lo == p || hi == p))) return NAN;
  double m[3][4] = {};
  for (int x = lo; x <= hi; ++x) {
    if (clipped && x == p) continue;
    const double r = a(x) / ap;
    const double w = linear ? r * r / (r * r + 1.0 / 256) : r * r;
    const double u = x - p, y = std::log(a(x));
    const double basis[3] = {1, u, u * u};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += w * basis[i] * basis[j];
      m[i][3] += w * basis[i] * y;
    }
  }
  for (int c = 0; c < 3; ++c)  // Gauss-Jordan
    for (int r = 0; r < 3; ++r)
      if (r != c) {
        const double f = m[r][c] / m[c][c];
        for (int k = 0; k < 4; ++k) m[r][k] -= f * m[c][k];
      }
  const double b = m[1][3] / m[1][1], cc = m[2][3] / m[2][2];
  if (!(cc < 0)) return NAN;
  const double vertex = p - b / (2 * cc);
  return vertex < lo - 1 || vertex > hi + 1 ? NAN : vertex;
}

// The documented robust centre in double: the midpoint of the linearly interpolated crossings
// of the level halfway between the brighter outside pixel and the brightest pixel.
template <typename Pixel>
double reference_half_level(const std::vector<Pixel>& v, int first, int last) {
  const double floor = std::fmax(v[static_cast<std::size_t>(first - 1)], v[static_cast<std::size_t>(last + 1)]);
  int p = first;
  for (int x = first + 1; x <= last; ++x)
    if (v[static_cast<std::size_t>(x)] > v[static_cast<std::size_t>(p)]) p = x;
  const double level = std::ceil((floor + v[static_cast<std::size_t>(p)]) / 2);  // the integer level, as documented
  auto at = [&](int x) { return static_cast<double>(v[static_cast<std::size_t>(x)]); };
  int xl = p, xr = p;
  while (at(xl - 1) >= level) --xl;
  while (at(xr + 1) >= level) ++xr;
  const double left = xl - 1 + (level - at(xl - 1)) / (at(xl) - at(xl - 1));
  const double right = xr + (at(xr) - level) / (at(xr) - at(xr + 1));
  return 0.5 * (left + right);
}

struct stats {
  double sum = 0, sum_sq = 0;
  long n = 0;
  void add(double e) {
    sum += e;
    sum_sq += e * e;
    ++n;
  }
  double bias() const { return sum / static_cast<double>(n); }
  double rms() const { return std::sqrt(sum_sq / static_cast<double>(n)); }
};

template <typename Pixel>
constexpr double full_scale() {
  return sizeof(Pixel) == 1 ? 255.0 : 4095.0;
}
template <typename Pixel>
constexpr int bits() {
  return sizeof(Pixel) == 1 ? 8 : 12;
}

}  // namespace

TEST_CASE("centre_fit: log2_q10 is within one unit of 1024 log2 v") {
  for (std::uint32_t v = 1; v < 70000; ++v) {
    CAPTURE(v);
    REQUIRE(std::fabs(detail::log2_q10(v) - 1024.0 * std::log2(static_cast<double>(v))) <= 1.0);
  }
  std::mt19937 rng(3);
  for (int i = 0; i < 20000; ++i) {
    const std::uint32_t v = static_cast<std::uint32_t>(rng()) | 1u;
    CAPTURE(v);
    REQUIRE(std::fabs(detail::log2_q10(v) - 1024.0 * std::log2(static_cast<double>(v))) <= 1.0);
  }
  static_assert(detail::log2_q10(1) == 0 && detail::log2_q10(2) == 1024 && detail::log2_q10(65536) == 16 * 1024,
                "log2_q10 is exact at powers of two");
}

TEST_CASE_TEMPLATE("centre_fit: the integer peak fit equals the double fit, noiseless stripes at random", Pixel,
                   std::uint8_t, std::uint16_t) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> frac(0, 1), sig(0.6, 3.0), amp(0.3, 0.9);
  const density_weight<Pixel> w(bits<Pixel>());
  const double scale = full_scale<Pixel>();
  stats truth_err[2];
  int fits = 0;
  for (int i = 0; i < 3000; ++i) {
    profile_spec s{30 + frac(rng), sig(rng), amp(rng) * scale, scale * 0.04};
    const std::vector<Pixel> v = render<Pixel>(s, scale, rng);
    int first = 0, last = 0;
    region_of(s, first, last);
    for (int lin = 0; lin < 2; ++lin) {
      CAPTURE(s.x0_px);
      CAPTURE(s.sigma_px);
      CAPTURE(s.peak_dn);
      CAPTURE(lin);
      subpixel got;
      REQUIRE(region_peak_fit(v.data(), line_px, first, last, w, lin == 1, static_cast<std::uint32_t>(scale) + 1, got));
      const double ref = reference_peak_fit(v, first, last, lin == 1);
      if (ref == ref) {
        ++fits;
        // The integer fit: log2 within 2^-10, weights in 1/256: within 2/256 px of the double fit.
        CHECK(std::fabs(got.px() - ref) <= 2.0 / 256);
      }
      truth_err[lin].add(got.px() - s.x0_px);
    }
  }
  CHECK(fits > 5000);  // the fit itself, not its fallback, is what was compared
  // Against the truth: a Gaussian sampled by pixels is a Gaussian of variance sigma^2 + 1/12
  // only approximately; the residual (and the rounding of the pixels) stays below 0.01 px RMS.
  for (int lin = 0; lin < 2; ++lin) {
    CAPTURE(lin);
    MESSAGE("noiseless peak fit (linear weights ", lin, "): bias ", truth_err[lin].bias(), " rms ", truth_err[lin].rms());
    CHECK(std::fabs(truth_err[lin].bias()) < 0.002);
    CHECK(truth_err[lin].rms() < 0.01);
  }
}

TEST_CASE_TEMPLATE("centre_fit: the robust centre equals the double crossing midpoint, noiseless stripes at random",
                   Pixel, std::uint8_t, std::uint16_t) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> frac(0, 1), sig(0.6, 3.0), amp(0.3, 0.9);
  const density_weight<Pixel> w(bits<Pixel>());
  const double scale = full_scale<Pixel>();
  stats truth_err;
  for (int i = 0; i < 3000; ++i) {
    profile_spec s{30 + frac(rng), sig(rng), amp(rng) * scale, scale * 0.04};
    const std::vector<Pixel> v = render<Pixel>(s, scale, rng);
    int first = 0, last = 0;
    region_of(s, first, last);
    CAPTURE(s.x0_px);
    CAPTURE(s.sigma_px);
    subpixel got;
    REQUIRE(region_half_level_centre(v.data(), line_px, first, last, w, static_cast<std::uint32_t>(scale) + 1, got));
    CHECK(std::fabs(got.px() - reference_half_level(v, first, last)) <= 1.0 / 256);
    truth_err.add(got.px() - s.x0_px);
  }
  // Linear interpolation of a Gaussian flank: below 0.03 px RMS for sigma 0.6 to 3 px.
  CHECK(std::fabs(truth_err.bias()) < 0.003);
  CHECK(truth_err.rms() < 0.03);
}

TEST_CASE_TEMPLATE("centre_fit: bias and RMS under additive noise and speckle, against the centre of gravity",
                   Pixel, std::uint8_t, std::uint16_t) {
  const density_weight<Pixel> dens(bits<Pixel>()), lin(bits<Pixel>(), true);
  const double scale = full_scale<Pixel>();
  const std::uint32_t sat = static_cast<std::uint32_t>(scale) + 1;
  for (int speckle = 0; speckle < 2; ++speckle) {
    std::mt19937 rng(47 + static_cast<unsigned>(speckle));
    std::uniform_real_distribution<double> frac(0, 1);
    stats cog, cog_lin, peak, peak_lin, robust;
    // The same noise as a simulator scenario, for the Cramer-Rao bound of each line.
    sim::stripe_scenario sc{};
    sc.width_px = line_px;
    sc.height_px = 1;
    sc.bit_depth = bits<Pixel>();
    sc.sigma_px = 2.0;
    sc.background_dn = 0.04 * scale;
    sc.noise_sigma_dn = scale / 128;  // 2 DN at 8 bits
    sc.speckle_contrast = speckle ? 0.15 : 0.0;
    double crb_sq = 0;
    for (int i = 0; i < 20000; ++i) {
      profile_spec s{30 + frac(rng), 2.0, 0.78 * scale, 0.04 * scale};
      s.noise_dn = sc.noise_sigma_dn;
      s.speckle = sc.speckle_contrast;
      const result<double> crb = sim::crb_row_std_px(sc, s.x0_px, s.peak_dn);
      REQUIRE(crb);
      crb_sq += crb.value() * crb.value();
      const std::vector<Pixel> v = render<Pixel>(s, scale, rng);
      int first = 0, last = 0;
      region_of(s, first, last);
      subpixel c;
      REQUIRE(region_centroid(v.data(), line_px, first, last, dens, sat, c));
      cog.add(c.px() - s.x0_px);
      REQUIRE(region_centroid(v.data(), line_px, first, last, lin, sat, c));
      cog_lin.add(c.px() - s.x0_px);
      REQUIRE(region_peak_fit(v.data(), line_px, first, last, dens, false, sat, c));
      peak.add(c.px() - s.x0_px);
      REQUIRE(region_peak_fit(v.data(), line_px, first, last, dens, true, sat, c));
      peak_lin.add(c.px() - s.x0_px);
      REQUIRE(region_half_level_centre(v.data(), line_px, first, last, dens, sat, c));
      robust.add(c.px() - s.x0_px);
    }
    CAPTURE(speckle);
    CAPTURE(cog.rms());
    CAPTURE(cog_lin.rms());
    CAPTURE(peak.rms());
    CAPTURE(peak_lin.rms());
    CAPTURE(robust.rms());
    const double crb = std::sqrt(crb_sq / cog.n);
    MESSAGE("rms px (", sizeof(Pixel) * 8, "-bit words, speckle ", speckle, "): CRB ", crb, ", cog ", cog.rms(),
            ", cog linear ", cog_lin.rms(), ", peak ", peak.rms(), ", peak linear ", peak_lin.rms(), ", robust ",
            robust.rms());
    // No estimator is biased on a symmetric stripe (20000 draws: the bias's own noise < 0.002 px).
    for (const stats* e : {&cog, &cog_lin, &peak, &peak_lin, &robust}) CHECK(std::fabs(e->bias()) < 0.005);
    if (speckle == 0) {
      // Additive noise: the a^2-weighted log fit is the efficient one (the inverse variance of
      // ln a); it beats the density-weighted centre of gravity.
      CHECK(peak.rms() < cog.rms());
      CHECK(peak.rms() < 1.05 * crb);
    } else {
      // Speckle: the linear-weight fit beats both centres of gravity.
      CHECK(peak_lin.rms() < cog_lin.rms());
      CHECK(peak_lin.rms() < cog.rms() * 0.75);
      CHECK(peak_lin.rms() < 1.15 * crb);  // measured 1.06x here (regions +-2.5 sigma; the benchmark: 1.20x)
    }
  }
}

namespace {

// The region the candidate finder draws with the defaults around the one stripe of v (false:
// not exactly one region).
bool finder_region(const std::vector<std::uint8_t>& v, int& first, int& last) {
  const density_weight<std::uint8_t> dens(8);
  std::array<candidate, 8> buf{};
  vector_ref<candidate> out{buf.data(), buf.size()};
  candidate_counts counts;
  find_candidates(v.data(), line_px, extractor_config{}, dens, 256, out, counts);
  if (out.size() != 1) return false;
  first = out[0].first_px;
  last = first + out[0].width_px - 1;
  return true;
}

}  // namespace

TEST_CASE("centre_fit: beside a one-sided halo the half-level centre is pulled less than the centre of gravity, "
          "and the halo fit (robust) removes the pull") {
  const density_weight<std::uint8_t> dens(8);
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> frac(0, 1);
  stats cog, half, half_ref, fit;
  for (int i = 0; i < 5000; ++i) {
    profile_spec s{30 + frac(rng), 2.0, 200, 10};
    s.noise_dn = 2;
    s.halo_ratio = 0.25;
    const std::vector<std::uint8_t> v = render<std::uint8_t>(s, 255, rng);
    int first = 0, last = 0;
    REQUIRE(finder_region(v, first, last));
    subpixel c;
    REQUIRE(region_centroid(v.data(), line_px, first, last, dens, 256, c));
    cog.add(c.px() - s.x0_px);
    REQUIRE(region_half_level_centre(v.data(), line_px, first, last, dens, 256, c));
    half.add(c.px() - s.x0_px);
    half_ref.add(reference_half_level(v, first, last) - s.x0_px);
    extractor_config cfg;
    cfg.centre = centre_estimator::robust;
    REQUIRE(detail::region_centre(v.data(), line_px, first, last, cfg, dens, 256, c, nullptr));
    fit.add(c.px() - s.x0_px);
  }
  MESSAGE("halo bias px: cog ", cog.bias(), ", half level ", half.bias(), ", robust (halo fit) ", fit.bias(),
          " (RMS ", fit.rms(), ")");
  // The half-level crossings move by the halo's level over the flank's slope there: +0.29 px
  // for this halo (25 %, 6 px decay, sigma 2 px), against +0.36 px for the centre of gravity.
  CHECK(std::fabs(half.bias() - half_ref.bias()) < 0.002);
  CHECK(half.bias() < cog.bias() - 0.05);
  CHECK(half.bias() > 0.2);
  CHECK(half.bias() < 0.32);
  // Issue 12's goal: at most 0.05 px with the halo modelled.
  CHECK(std::fabs(fit.bias()) < 0.05);
  CHECK(fit.rms() < 0.1);
}

TEST_CASE("centre_fit: the halo fit recovers the simulator's stripe and tail, noiseless draws at random") {
  // The simulator's pixel model (pixel_gaussian, pixel_exponential_tail) in doubles, unrounded
  // where the model is exact: what the fit recovers then is the truth, to float precision.
  std::mt19937 rng(67);
  std::uniform_real_distribution<double> frac(0, 1), sig(1.0, 3.0), ratio(0.1, 0.4), decay(3.0, 10.0);
  int exact = 0, tail_exact = 0;
  double worst_px = 0;
  for (int i = 0; i < 400; ++i) {
    const double x0 = 30 + frac(rng), sigma = sig(rng), r = ratio(rng), len = decay(rng);
    const int side = frac(rng) < 0.5 ? -1 : 1;
    std::vector<float> v(line_px);
    for (int x = 0; x < line_px; ++x)
      v[static_cast<std::size_t>(x)] = static_cast<float>(
          12 + 3000 * sim::pixel_gaussian(x, x0, sigma) + r * 3000 * sim::detail::pixel_exponential_tail(x, x0, len, side));
    const int first = static_cast<int>(x0) - 14, n = 29;
    // Started as region_halo_fit starts: pulled 0.3 px towards the halo.
    const halo_fit_result f = fit_halo_side(v.data() + first, first, n, side, static_cast<float>(x0 + 0.3 * side),
                                            static_cast<float>(sigma));
    CAPTURE(x0);
    CAPTURE(sigma);
    CAPTURE(r);
    CAPTURE(len);
    CAPTURE(side);
    REQUIRE(f.ok);
    const double e = std::fabs(f.centre_px - x0);
    worst_px = std::fmax(worst_px, e);
    if (e < 0.01) ++exact;
    if (std::fabs(f.decay_px - len) < 0.02 * len && std::fabs(f.halo_dn - r * 3000) < 0.02 * r * 3000) ++tail_exact;
  }
  MESSAGE("noiseless halo fits: centre within 0.01 px ", exact, " of 400, decay and height within 2 % ", tail_exact,
          ", worst centre error ", worst_px, " px");
  // A few fits stop short of the minimum within halo_fit_max_iterations (a slow valley along
  // L when the tail is faint); none goes astray.
  CHECK(exact >= 392);
  CHECK(tail_exact >= 380);
  CHECK(worst_px < 0.1);
}

TEST_CASE("centre_fit: the halo fit over random halos, stripes and noise (issue 12: bias <= 0.05 px)") {
  // Halo 10-40 % of the peak, decay 3-10 px, stripe sigma 1-3 px, either side, noise 0.5-3 DN,
  // peak 120-220 DN over 10 DN, 8 bits, the finder's regions; errors signed towards the halo.
  std::mt19937 rng(71);
  std::uniform_real_distribution<double> frac(0, 1);
  const density_weight<std::uint8_t> dens(8);
  extractor_config cfg;
  cfg.centre = centre_estimator::robust;
  stats half, fit;
  stats by_sigma[2];  // sigma below and above 2 px
  for (int i = 0; i < 6000; ++i) {
    profile_spec s{30 + frac(rng), 1 + 2 * frac(rng), 120 + 100 * frac(rng), 10};
    s.halo_ratio = 0.1 + 0.3 * frac(rng);
    s.halo_decay_px = 3 + 7 * frac(rng);
    s.halo_side = frac(rng) < 0.5 ? -1 : 1;
    s.noise_dn = 0.5 + 2.5 * frac(rng);
    const std::vector<std::uint8_t> v = render<std::uint8_t>(s, 255, rng);
    int first = 0, last = 0;
    if (!finder_region(v, first, last)) continue;  // a noise blob beside the stripe: not this test's
    subpixel c;
    REQUIRE(region_half_level_centre(v.data(), line_px, first, last, dens, 256, c));
    half.add((c.px() - s.x0_px) * s.halo_side);
    REQUIRE(detail::region_centre(v.data(), line_px, first, last, cfg, dens, 256, c, nullptr));
    const double e = (c.px() - s.x0_px) * s.halo_side;
    fit.add(e);
    by_sigma[s.sigma_px < 2 ? 0 : 1].add(e);
  }
  MESSAGE("random halos: half level bias ", half.bias(), " RMS ", half.rms(), "; robust (halo fit) bias ", fit.bias(),
          " RMS ", fit.rms(), "; sigma < 2: ", by_sigma[0].bias(), " / ", by_sigma[0].rms(), ", sigma >= 2: ",
          by_sigma[1].bias(), " / ", by_sigma[1].rms(), " (n ", fit.n, ")");
  CHECK(fit.n > 5500);
  CHECK(half.bias() > 0.15);
  CHECK(std::fabs(fit.bias()) < 0.05);
  CHECK(std::fabs(by_sigma[0].bias()) < 0.05);
  CHECK(std::fabs(by_sigma[1].bias()) < 0.05);
  CHECK(fit.rms() < 0.1);
}

TEST_CASE("centre_fit: without a halo the halo fit is unbiased and within 2x the Cramer-Rao bound") {
  std::mt19937 rng(73);
  std::uniform_real_distribution<double> frac(0, 1);
  const density_weight<std::uint8_t> dens(8);
  extractor_config cfg;
  cfg.centre = centre_estimator::robust;
  sim::stripe_scenario sc{};
  sc.width_px = line_px;
  sc.height_px = 1;
  sc.sigma_px = 2.0;
  sc.background_dn = 10;
  sc.noise_sigma_dn = 2;
  stats fit, half;
  double crb_sq = 0;
  for (int i = 0; i < 6000; ++i) {
    profile_spec s{30 + frac(rng), 2.0, 200, 10};
    s.noise_dn = 2;
    const std::vector<std::uint8_t> v = render<std::uint8_t>(s, 255, rng);
    int first = 0, last = 0;
    if (!finder_region(v, first, last)) continue;
    const result<double> crb = sim::crb_row_std_px(sc, s.x0_px, s.peak_dn);
    REQUIRE(crb);
    crb_sq += crb.value() * crb.value();
    subpixel c;
    REQUIRE(region_half_level_centre(v.data(), line_px, first, last, dens, 256, c));
    half.add(c.px() - s.x0_px);
    REQUIRE(detail::region_centre(v.data(), line_px, first, last, cfg, dens, 256, c, nullptr));
    fit.add(c.px() - s.x0_px);
  }
  const double crb = std::sqrt(crb_sq / static_cast<double>(fit.n));
  MESSAGE("no halo: CRB ", crb, ", half level RMS ", half.rms(), ", robust (halo fit) bias ", fit.bias(), " RMS ",
          fit.rms());
  // Most lines keep the half-level centre (their tail is below halo_fit_min_z); the rest take
  // a six-parameter fit for a four-parameter stripe: measured 1.7x the bound (the half-level
  // centre alone 1.4x, the fit on every line 2.2x, the peak fit 1.0x: the tool for additive noise).
  CHECK(std::fabs(fit.bias()) < 0.005);
  CHECK(fit.rms() < 2.0 * crb);
}

TEST_CASE_TEMPLATE("centre_fit: saturated regions (two or more clipped pixels) keep the flank midpoint", Pixel,
                   std::uint8_t, std::uint16_t) {
  std::mt19937 rng(59);
  std::uniform_real_distribution<double> frac(0, 1), sig(0.8, 3.0), over(1.2, 4.0);
  const density_weight<Pixel> w(bits<Pixel>());
  const double scale = full_scale<Pixel>();
  const std::uint32_t sat = static_cast<std::uint32_t>(scale);
  int wide = 0;
  for (int i = 0; i < 2000; ++i) {
    profile_spec s{30 + frac(rng), sig(rng), over(rng) * scale, 0.04 * scale};
    s.noise_dn = scale / 128;
    const std::vector<Pixel> v = render<Pixel>(s, scale, rng);
    int first = 0, last = 0;
    region_of(s, first, last);
    int clipped = 0;
    for (int x = first; x <= last; ++x) clipped += v[static_cast<std::size_t>(x)] >= sat;
    subpixel ref, got;
    REQUIRE(region_centroid(v.data(), line_px, first, last, w, sat, ref));
    if (clipped >= 2) {
      REQUIRE(region_peak_fit(v.data(), line_px, first, last, w, false, sat, got));
      CHECK(got == ref);
      REQUIRE(region_peak_fit(v.data(), line_px, first, last, w, true, sat, got));
      CHECK(got == ref);
      ++wide;
    }
    REQUIRE(region_half_level_centre(v.data(), line_px, first, last, w, sat, got));
    CHECK(got == ref);  // the half-level centre: every clipped region
    REQUIRE(region_halo_fit(v.data(), line_px, first, last, w, sat, got));
    CHECK(got == ref);  // and the halo fit (centre_estimator::robust) keeps it
  }
  CHECK(wide > 1500);
}

TEST_CASE_TEMPLATE("centre_fit: one clipped pixel is left out of the peak fit, two keep the flank midpoint", Pixel,
                   std::uint8_t, std::uint16_t) {
  std::mt19937 rng(67);
  std::uniform_real_distribution<double> frac(0, 1), sig(1.0, 3.0);
  const density_weight<Pixel> w(bits<Pixel>());
  const double scale = full_scale<Pixel>();
  const std::uint32_t sat = static_cast<std::uint32_t>(scale);
  int one = 0, two = 0;
  stats err;
  for (int i = 0; i < 4000; ++i) {
    profile_spec s{30 + frac(rng), sig(rng), 0.9 * scale, 0.04 * scale};
    std::vector<Pixel> v = render<Pixel>(s, scale, rng);
    int first = 0, last = 0;
    region_of(s, first, last);
    const int p = detail::brightest_px(v.data(), first, last);
    // Clip the brightest pixel (as a speckle peak above full scale does), and on every other
    // draw its brighter neighbour too.
    v[static_cast<std::size_t>(p)] = static_cast<Pixel>(sat);
    const bool both = i % 2 == 1;
    const int q = v[static_cast<std::size_t>(p - 1)] > v[static_cast<std::size_t>(p + 1)] ? p - 1 : p + 1;
    if (both) v[static_cast<std::size_t>(q)] = static_cast<Pixel>(sat);
    CAPTURE(s.x0_px);
    CAPTURE(s.sigma_px);
    subpixel got, flank;
    REQUIRE(region_peak_fit(v.data(), line_px, first, last, w, false, sat, got));
    REQUIRE(region_centroid(v.data(), line_px, first, last, w, sat, flank));
    if (both) {
      ++two;
      CHECK(got == flank);
    } else {
      const double ref = reference_peak_fit(v, first, last, false, sat);
      REQUIRE(ref == ref);
      ++one;
      CHECK(std::fabs(got.px() - ref) <= 2.0 / 256);
      err.add(got.px() - s.x0_px);
    }
  }
  CHECK(one == 2000);
  CHECK(two == 2000);
  // The pixels beside a clipped one still carry the centre: noiseless, within 0.01 px RMS of
  // the truth (a_p, the clipping level, only scales the weights and shifts ln a by a constant).
  MESSAGE("one clipped pixel, peak fit against the truth: bias ", err.bias(), " rms ", err.rms());
  CHECK(std::fabs(err.bias()) < 0.002);
  CHECK(err.rms() < 0.01);
}

TEST_CASE("centre_fit: region_centre dispatches on cfg.centre; cog (and two, for now) is region_centroid") {
  std::mt19937 rng(61);
  std::uniform_real_distribution<double> frac(0, 1), sig(0.6, 3.0);
  const density_weight<std::uint8_t> w(8);
  for (int i = 0; i < 500; ++i) {
    profile_spec s{30 + frac(rng), sig(rng), 190, 10};
    s.noise_dn = 2;
    const std::vector<std::uint8_t> v = render<std::uint8_t>(s, 255, rng);
    int first = 0, last = 0;
    region_of(s, first, last);
    for (int hw : {0, 2}) {
      extractor_config cfg;
      cfg.centroid_half_window_px = hw;
      int cb = first, cd = last;
      if (hw > 0) {
        const int p = detail::brightest_px(v.data(), first, last);
        cb = std::max(first, p - hw);
        cd = std::min(last, p + hw);
      }
      subpixel expect, got;
      std::uint32_t pk = 0;
      REQUIRE(region_centroid(v.data(), line_px, cb, cd, w, 255, expect));
      for (centre_estimator e : {centre_estimator::cog, centre_estimator::two}) {
        cfg.centre = e;
        REQUIRE(detail::region_centre(v.data(), line_px, first, last, cfg, w, 255, got, &pk));
        CHECK(got == expect);
      }
      cfg.centre = centre_estimator::peak;
      REQUIRE(region_peak_fit(v.data(), line_px, cb, cd, w, false, 255, expect));
      REQUIRE(detail::region_centre(v.data(), line_px, first, last, cfg, w, 255, got, &pk));
      CHECK(got == expect);
      cfg.centre = centre_estimator::robust;
      REQUIRE(region_halo_fit(v.data(), line_px, cb, cd, w, 255, expect));
      REQUIRE(detail::region_centre(v.data(), line_px, first, last, cfg, w, 255, got, &pk));
      CHECK(got == expect);
    }
  }
}

TEST_CASE("centre_fit: a flat region is no stripe for any estimator") {
  const std::vector<std::uint8_t> v(line_px, 40);
  const density_weight<std::uint8_t> w(8);
  subpixel out = subpixel::from_px(7);
  CHECK_FALSE(region_peak_fit(v.data(), line_px, 10, 20, w, false, 255, out));
  CHECK_FALSE(region_half_level_centre(v.data(), line_px, 10, 20, w, 255, out));
  CHECK_FALSE(region_halo_fit(v.data(), line_px, 10, 20, w, 255, out));
  CHECK(out == subpixel::from_px(7));
}

TEST_CASE("centre_fit: every estimator validates, names round-trip, an unknown value is rejected") {
  for (centre_estimator e : {centre_estimator::cog, centre_estimator::peak, centre_estimator::two,
                             centre_estimator::robust}) {
    extractor_config c;
    c.centre = e;
    CHECK(validate(c) == status::ok);
    centre_estimator back = centre_estimator::cog;
    CHECK(centre_estimator_from_string(to_string(e), back));
    CHECK(back == e);
  }
  extractor_config c;
  c.centre = static_cast<centre_estimator>(4);
  CHECK(validate(c) == status::invalid_argument);
  centre_estimator e = centre_estimator::peak;
  CHECK_FALSE(centre_estimator_from_string("gauss", e));
  CHECK(e == centre_estimator::peak);
}
