// The automatic gradient threshold (threshold_mode::automatic, auto_threshold.hpp): its noise
// estimate against the simulator's known noise, its formula against floating point, the
// streaming rules (first frame, the next frame's K), and issue 12's goals on random dim, thin
// stripes with gaps: >= 99 % of the stripe rows found, no point in a row without a stripe
// beyond gap repair, and no loss on bright or noisy stripes.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/extract/auto_threshold.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

namespace {

extractor_config automatic() {
  extractor_config c;
  c.k_mode = threshold_mode::automatic;
  return c;
}

struct tally {
  long present = 0, found = 0, outliers = 0, long_gap_rows = 0, invented = 0;
  double sum_sq = 0;
  double rms() const { return found ? std::sqrt(sum_sq / static_cast<double>(found)) : NAN; }
  double found_share() const { return present ? static_cast<double>(found) / static_cast<double>(present) : NAN; }
  void add(const tally& o) {
    present += o.present;
    found += o.found;
    outliers += o.outliers;
    long_gap_rows += o.long_gap_rows;
    invented += o.invented;
    sum_sq += o.sum_sq;
  }
};

// As bench_extract_accuracy counts: rows of a gap longer than max_gap_lines must stay empty
// (a point there is invented); found = present rows with a point; outliers beyond 1 px.
tally score(const std::vector<sim::truth_row>& truth, const std::vector<stripe_point>& pts, int max_gap) {
  tally t;
  const int h = static_cast<int>(truth.size());
  for (int y = 0; y < h;) {
    if (truth[static_cast<std::size_t>(y)].present) {
      ++y;
      continue;
    }
    int e = y;
    while (e < h && !truth[static_cast<std::size_t>(e)].present) ++e;
    if (e - y > max_gap)
      for (int k = y; k < e; ++k) {
        ++t.long_gap_rows;
        t.invented += pts[static_cast<std::size_t>(k)].valid() ? 1 : 0;
      }
    y = e;
  }
  for (int y = 0; y < h; ++y) {
    const sim::truth_row& r = truth[static_cast<std::size_t>(y)];
    if (!r.present) continue;
    ++t.present;
    const stripe_point& p = pts[static_cast<std::size_t>(y)];
    if (!p.valid()) continue;
    ++t.found;
    const double e = p.x.px() - r.x_px;
    t.outliers += std::fabs(e) > 1.0 ? 1 : 0;
    t.sum_sq += e * e;
  }
  return t;
}

struct frame {
  std::vector<std::uint8_t> pixels;
  std::vector<sim::truth_row> truth;
  int w = 0, h = 0;
  image_view<std::uint8_t> view() const { return image_view<std::uint8_t>{pixels.data(), w, h, w, 8}; }
};

frame render(const sim::stripe_scenario& sc, unsigned seed) {
  frame f;
  f.w = sc.width_px;
  f.h = sc.height_px;
  f.pixels.resize(static_cast<std::size_t>(f.w * f.h));
  f.truth.resize(static_cast<std::size_t>(f.h));
  mutable_image_view<std::uint8_t> mv{f.pixels.data(), f.w, f.h, f.w, 8};
  REQUIRE(sim::render_stripe_frame(sc, seed, mv, f.truth.data(), f.truth.size()) == status::ok);
  return f;
}

tally extract(const frame& f, const extractor_config& cfg, std::int32_t* k = nullptr) {
  static frame_extractor<std::uint8_t, 1024> fx;
  REQUIRE(fx.configure(cfg) == status::ok);
  std::vector<stripe_point> pts(static_cast<std::size_t>(f.h));
  REQUIRE(fx.extract(f.view(), pts.data(), pts.size()) == status::ok);
  if (k != nullptr) *k = fx.gradient_threshold_dn();
  return score(f.truth, pts, cfg.max_gap_lines);
}

// A random dim, thin stripe: the mean peak 20-48 DN (modulated by +-25 %: 15-60 DN in the
// rows), FWHM 1-2 px, noise 0.5-1.5 DN, background 2-12 DN, a random curve (w >= 200 px).
sim::stripe_scenario random_dim_thin(sim::rng& r, int w, int h) {
  sim::stripe_scenario sc = sim::make_dim_thin_scenario(w, h, r.uniform(20.0, 48.0), r.uniform(1.0, 2.0),
                                                        r.uniform(0.5, 1.5), r.uniform(2.0, 12.0));
  sc.phase_rad = r.uniform(0.0, 6.283);
  sc.period_rows = r.uniform(300.0, 800.0);
  sc.amplitude_px = r.uniform(0.0, 60.0);  // at most 1.3 px per row: within the continuity tests
  sc.slope_px_per_row = r.uniform(-0.05, 0.05);
  sc.intensity_period_rows = r.uniform(100.0, 400.0);
  return sc;
}

}  // namespace

TEST_CASE("auto threshold: configuration fields are validated and scaled") {
  extractor_config c = automatic();
  CHECK(validate(c) == status::ok);
  CHECK(extractor_config{}.k_mode == threshold_mode::fixed);  // the library's default: the paper's K = 12
  auto bad = [](auto change) {
    extractor_config x = automatic();
    change(x);
    return validate(x) == status::invalid_argument;
  };
  CHECK(bad([](extractor_config& x) { x.k_mode = static_cast<threshold_mode>(2); }));
  CHECK(bad([](extractor_config& x) { x.k_min_dn = 0; }));
  CHECK(bad([](extractor_config& x) { x.k_min_dn = 65536; }));
  CHECK(bad([](extractor_config& x) { x.k_noise_factor_permille = -1; }));
  CHECK(bad([](extractor_config& x) { x.k_noise_factor_permille = 100001; }));
  CHECK(bad([](extractor_config& x) { x.k_contrast_permille = 1001; }));
  CHECK(bad([](extractor_config& x) { x.noise_sample_step = 0; }));
  CHECK(bad([](extractor_config& x) { x.noise_sample_step = max_noise_sample_step + 1; }));
  CHECK(default_config_for_bit_depth(12).k_min_dn == 3 * 16);
  CHECK(default_config_for_bit_depth(8).k_min_dn == 3);
  CHECK(std::string(to_string(threshold_mode::automatic)) == "auto");
}

TEST_CASE("auto threshold: K follows the formula (against floating point)") {
  sim::rng r(31);
  for (int i = 0; i < 2000; ++i) {
    extractor_config c = automatic();
    c.mean_filter_width_px = 1 + 2 * static_cast<std::int32_t>(r.uniform(0.0, 7.99));
    c.k_min_dn = 1 + static_cast<std::int32_t>(r.uniform(0.0, 20.0));
    c.k_noise_factor_permille = static_cast<std::int32_t>(r.uniform(0.0, 100000.0));
    c.k_contrast_permille = static_cast<std::int32_t>(r.uniform(0.0, 1000.0));
    const std::int32_t noise_q8 = static_cast<std::int32_t>(r.uniform(0.0, 65536.0 * 16));
    const std::int32_t contrast_q8 = static_cast<std::int32_t>(r.uniform(0.0, 65536.0 * 256));
    const double w = c.mean_filter_width_px;
    const double kn = std::ceil(c.k_noise_factor_permille / 1000.0 * noise_q8 / 256.0 / w - 1e-9);
    const double kc = std::ceil(c.k_contrast_permille / 1000.0 * contrast_q8 / 256.0 / w - 1e-9);
    const double want = std::min(65535.0, std::max({static_cast<double>(c.k_min_dn), kn, kc}));
    CHECK(automatic_gradient_threshold_dn(c, noise_q8, contrast_q8) == static_cast<std::int32_t>(want));
  }
}

TEST_CASE("auto threshold: the median step measures the simulator's noise") {
  // White Gaussian noise sigma: the median |I[j+w] - I[j]| is 0.6745 sqrt(2) sigma = 0.954 sigma
  // (for sigma well above the 1 DN quantisation), here from 1200 samples.
  sim::rng r(5);
  for (int i = 0; i < 12; ++i) {
    const double sigma = r.uniform(2.0, 9.0);
    sim::stripe_scenario sc = sim::make_scenario(sim::scenario_id::clean, 640, 480);
    sc.noise_sigma_dn = sigma;
    sc.background_dn = 60.0;
    sc.peak_dn = r.uniform(60.0, 150.0);
    const frame f = render(sc, 40u + static_cast<unsigned>(i));
    noise_meter m;
    const threshold_estimate e = measure_threshold(f.view(), automatic(), m);
    CAPTURE(sigma);
    CHECK(e.samples == 30u * 40u);  // every 16th row, every 16th of its 637 steps
    CHECK(m.samples() == e.samples);
    CHECK(e.noise_q8 / 256.0 == doctest::Approx(0.954 * sigma).epsilon(0.1));  // 1200 samples, a stripe in each row
    // The contrast: the stripe's largest step, which most rows hold (sigma 2 px: 3 px apart
    // about 0.53 of the peak, plus the noise's share).
    CHECK(e.contrast_q8 / 256.0 > 0.3 * sc.peak_dn);
    CHECK(e.contrast_q8 / 256.0 < 0.8 * sc.peak_dn + 4 * sigma);
    CHECK(e.gradient_threshold_dn == automatic_gradient_threshold_dn(automatic(), e.noise_q8, e.contrast_q8));
  }
}

TEST_CASE("auto threshold: the vector largest step equals the scalar one") {
  sim::rng r(11);
  std::vector<std::uint8_t> a(300);
  std::vector<std::uint16_t> b(300);
  for (int i = 0; i < 400; ++i) {
    const std::int32_t n = static_cast<std::int32_t>(r.uniform(0.0, 299.99));
    const std::int32_t w = 1 + 2 * static_cast<std::int32_t>(r.uniform(0.0, 7.99));
    const double spread = r.uniform(0.0, 1.0);
    for (std::size_t k = 0; k < a.size(); ++k) {
      a[k] = static_cast<std::uint8_t>(r.uniform(0.0, 255.99 * spread));
      b[k] = static_cast<std::uint16_t>(r.uniform(0.0, 65535.99 * spread));
    }
    CAPTURE(n);
    CAPTURE(w);
    CHECK(detail::largest_step(a.data(), n, w) == detail::largest_step_scalar(a.data(), n, w));
    CHECK(detail::largest_step(b.data(), n, w) == detail::largest_step_scalar(b.data(), n, w));
  }
  const std::uint16_t extremes[12] = {0, 65535, 0, 65535, 1, 65534, 0, 0, 65535, 65535, 0, 65535};
  CHECK(detail::largest_step(extremes, 12, 1) == 65535u);
  CHECK(detail::largest_step(extremes, 12, 1) == detail::largest_step_scalar(extremes, 12, 1));
}

// measure_threshold along columns (a pass over rows, vector steps per chunk of columns) against
// its definition: every n-th column measured as a line (noise_meter::add_line) of the frame
// turned, on random frames of odd sizes, filters and sample steps, 8 and 16 bits, every path.
template <typename Pixel>
void check_measure_cols(sim::rng& r, Pixel max_dn) {
  const std::int32_t width = 1 + static_cast<std::int32_t>(r.uniform(0.0, 700.0));
  const std::int32_t height = 1 + static_cast<std::int32_t>(r.uniform(0.0, 90.0));
  extractor_config c = automatic();
  c.axis = stripe_axis::cols;
  c.mean_filter_width_px = 1 + 2 * static_cast<std::int32_t>(r.uniform(0.0, 4.99));
  c.noise_sample_step = 1 + static_cast<std::int32_t>(r.uniform(0.0, static_cast<double>(max_noise_sample_step) - 0.01));
  std::vector<Pixel> px(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  const double spread = r.uniform(0.0, 1.0);
  for (Pixel& p : px) p = static_cast<Pixel>(r.uniform(0.0, (static_cast<double>(max_dn) + 0.99) * spread));
  const int bits = sizeof(Pixel) == 1 ? 8 : 16;
  const image_view<Pixel> img{px.data(), width, height, width, bits};
  noise_meter want;
  want.reset(bits);
  std::vector<Pixel> line(static_cast<std::size_t>(height));
  for (std::int32_t x = 0; x < width; ++x) {
    for (std::int32_t y = 0; y < height; ++y) line[static_cast<std::size_t>(y)] = px[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)];
    want.add_line(line.data(), height, x, c.mean_filter_width_px, c.noise_sample_step);
  }
  const threshold_estimate e = want.estimate(c);
  for (detail::scan_path p : {detail::scan_path::scalar, detail::scan_path::sse2, detail::scan_path::neon,
                              detail::scan_path::avx2, detail::scan_path::avx512}) {
    if (!detail::set_scan_path(p)) continue;
    noise_meter m;
    const threshold_estimate g = measure_threshold(img, c, m);
    CAPTURE(width);
    CAPTURE(height);
    CAPTURE(c.noise_sample_step);
    CAPTURE(detail::scan_path_name(p));
    CHECK(g.samples == e.samples);
    CHECK(g.noise_q8 == e.noise_q8);
    CHECK(g.contrast_q8 == e.contrast_q8);
    CHECK(g.gradient_threshold_dn == e.gradient_threshold_dn);
    CHECK(m.samples() == want.samples());
    // With a workspace of the frame's width (one pass), and one too small (the chunked pass).
    std::vector<Pixel> ws(static_cast<std::size_t>(width) + 3, static_cast<Pixel>(7));
    for (std::size_t size : {ws.size(), static_cast<std::size_t>(width), static_cast<std::size_t>(width) - 1}) {
      noise_meter mw;
      const threshold_estimate gw = measure_threshold(img, c, mw, ws.data(), size);
      CHECK(gw.samples == e.samples);
      CHECK(gw.noise_q8 == e.noise_q8);
      CHECK(gw.contrast_q8 == e.contrast_q8);
      CHECK(gw.gradient_threshold_dn == e.gradient_threshold_dn);
    }
  }
  (void)detail::set_scan_path(detail::best_scan_path());
}

TEST_CASE("auto threshold: measured along columns as the columns' own lines would be, on every path") {
  sim::rng r(29);
  for (int i = 0; i < 60; ++i) {
    check_measure_cols<std::uint8_t>(r, 255);
    check_measure_cols<std::uint16_t>(r, 65535);
  }
}

TEST_CASE("auto threshold: the interpolated median of known steps") {
  noise_meter m;
  m.reset(8);
  // 100 steps: 40 of 0, 30 of 1, 30 of 5. The 50th sample lies in the 1s, a third into them:
  // bin 1 stands for [0.5, 1.5), so the median is 0.5 + 10/30 = 0.8333 DN.
  for (int i = 0; i < 40; ++i) m.add_step(0);
  for (int i = 0; i < 30; ++i) m.add_step(1);
  for (int i = 0; i < 30; ++i) m.add_step(5);
  m.add_line_peak(40);
  m.add_line_peak(50);
  m.add_line_peak(300);  // beyond the last bin (252..255 DN at 8 bits): counts there
  const threshold_estimate e = m.estimate(automatic());
  CHECK(e.samples == 100u);
  CHECK(e.noise_q8 == (128 + 256 * 10 / 30));
  // The middle of 3 line peaks: bins of 4 DN, 50 in bin 12 = the integers 48..51, standing for
  // [47.5, 51.5); the middle sample (1.5 of 3) half-way in: 49.5 DN.
  CHECK(e.contrast_q8 == 256 * 495 / 10);
  CHECK(sizeof(noise_meter) <= 800u);
  m.reset(8);
  for (int i = 0; i < 63; ++i) m.add_step(3);
  CHECK_FALSE(m.estimate(automatic()).valid());  // fewer than min_noise_samples
  m.add_step(3);
  CHECK(m.estimate(automatic()).valid());
}

TEST_CASE("auto threshold: streaming starts at gradient_threshold_dn, then uses the last frame's K") {
  const frame dim = render(sim::make_dim_thin_scenario(320, 240, 30.0, 1.5, 1.0, 6.0), 3);
  const frame bright = render(sim::make_scenario(sim::scenario_id::noisy, 320, 240), 4);
  extractor_config c = automatic();
  c.gradient_threshold_dn = 20;
  static stripe_extractor<std::uint8_t> sx;
  REQUIRE(sx.configure(c) == status::ok);
  auto sink = [](std::int32_t, const stripe_point&) {};
  noise_meter m;
  std::int32_t expected_k = 20;  // the first frame
  for (const frame* f : {&dim, &bright, &dim, &dim}) {
    REQUIRE(sx.begin(f->w, 8) == status::ok);
    CHECK(sx.gradient_threshold_dn() == expected_k);
    for (int y = 0; y < f->h; ++y) REQUIRE(sx.push_line(f->view().row(y), sink) == status::ok);
    REQUIRE(sx.finish(sink) == status::ok);
    const threshold_estimate e = measure_threshold(f->view(), c, m);
    CHECK(sx.measured_threshold().samples == e.samples);
    CHECK(sx.measured_threshold().noise_q8 == e.noise_q8);
    CHECK(sx.measured_threshold().contrast_q8 == e.contrast_q8);
    CHECK(sx.measured_threshold().gradient_threshold_dn == e.gradient_threshold_dn);
    expected_k = e.gradient_threshold_dn;
  }
  CHECK(measure_threshold(dim.view(), c, m).gradient_threshold_dn == 3);  // k_min
  CHECK(measure_threshold(bright.view(), c, m).gradient_threshold_dn > 12);  // noise 8 DN
  // An explicit K for one frame, and configure() forgets the measured K.
  REQUIRE(sx.begin(dim.w, 8, 7) == status::ok);
  CHECK(sx.gradient_threshold_dn() == 7);
  REQUIRE(sx.finish(sink) == status::ok);
  CHECK(sx.begin(dim.w, 8, 0) == status::invalid_argument);
  CHECK(sx.begin(dim.w, 8, 65536) == status::invalid_argument);
  REQUIRE(sx.configure(c) == status::ok);
  REQUIRE(sx.begin(dim.w, 8) == status::ok);
  CHECK(sx.gradient_threshold_dn() == 20);
  REQUIRE(sx.finish(sink) == status::ok);
  // frame_extractor measures the frame itself first: its K is the frame's own.
  static frame_extractor<std::uint8_t, 1024> fx;
  REQUIRE(fx.configure(c) == status::ok);
  std::vector<stripe_point> pts(static_cast<std::size_t>(dim.h));
  REQUIRE(fx.extract(dim.view(), pts.data(), pts.size()) == status::ok);
  CHECK(fx.gradient_threshold_dn() == measure_threshold(dim.view(), c, m).gradient_threshold_dn);
  CHECK(fx.measured_threshold().valid());
}

TEST_CASE("auto threshold: fixed mode ignores the automatic fields") {
  const frame f = render(sim::make_dim_thin_scenario(320, 240, 40.0, 1.5, 1.0, 6.0), 8);
  extractor_config a;
  extractor_config b;
  b.k_min_dn = 1;
  b.k_noise_factor_permille = 0;
  b.k_contrast_permille = 0;
  b.noise_sample_step = 1;
  static frame_extractor<std::uint8_t, 1024> fa, fb;
  REQUIRE(fa.configure(a) == status::ok);
  REQUIRE(fb.configure(b) == status::ok);
  std::vector<stripe_point> pa(240), pb(240);
  REQUIRE(fa.extract(f.view(), pa.data(), pa.size()) == status::ok);
  REQUIRE(fb.extract(f.view(), pb.data(), pb.size()) == status::ok);
  for (std::size_t i = 0; i < pa.size(); ++i) {
    CHECK(pa[i].x == pb[i].x);
    CHECK(pa[i].source == pb[i].source);
  }
  CHECK(fa.gradient_threshold_dn() == 12);
  CHECK_FALSE(fa.measured_threshold().valid());
}

TEST_CASE("auto threshold: dim, thin stripes with gaps (issue 12 goals, random draws)") {
  // Seeds and draws other than those the defaults were tuned on.
  sim::rng r(20261216);
  tally all_auto, all_fixed;
  for (int i = 0; i < 24; ++i) {
    const sim::stripe_scenario sc = random_dim_thin(r, 480, 320);
    const frame f = render(sc, 9000u + static_cast<unsigned>(i));
    std::int32_t k = 0;
    const tally a = extract(f, automatic(), &k);
    const tally x = extract(f, extractor_config{});
    CAPTURE(i);
    CAPTURE(sc.peak_dn);
    CAPTURE(sc.sigma_px);
    CAPTURE(sc.noise_sigma_dn);
    CAPTURE(sc.background_dn);
    CAPTURE(k);
    REQUIRE(a.long_gap_rows > 0);
    CHECK(a.invented == 0);               // no point where the stripe is absent
    CHECK(a.found_share() >= 0.98);       // every draw
    CHECK(a.outliers <= a.found / 200);   // the points found are the stripe's
    CHECK(a.rms() < 0.25);
    all_auto.add(a);
    all_fixed.add(x);
  }
  MESSAGE("dim thin, 24 draws: auto found " << 100.0 * all_auto.found_share() << " %, invented " << all_auto.invented
                                             << ", rms " << all_auto.rms() << " px; fixed K = 12 found "
                                             << 100.0 * all_fixed.found_share() << " %");
  CHECK(all_auto.found_share() >= 0.99);  // the goal
  CHECK(all_auto.invented == 0);
  CHECK(all_fixed.found_share() < 0.6);  // what the fixed K misses (so that the test means something)
}

TEST_CASE("auto threshold: bright, noisy and clean stripes keep their accuracy") {
  sim::rng r(77);
  for (int i = 0; i < 18; ++i) {
    sim::stripe_scenario sc = sim::make_scenario(sim::scenario_id::dropouts_long, 480, 320);
    sc.peak_dn = r.uniform(120.0, 240.0);
    sc.sigma_px = r.uniform(1.2, 3.0);
    sc.background_dn = r.uniform(0.0, 30.0);
    sc.phase_rad = r.uniform(0.0, 6.283);
    const int kind = i % 3;  // clean, noisy, speckled
    sc.noise_sigma_dn = kind == 1 ? r.uniform(5.0, 10.0) : r.uniform(0.5, 3.0);
    sc.speckle_contrast = kind == 2 ? r.uniform(0.08, 0.2) : 0.0;
    const frame f = render(sc, 500u + static_cast<unsigned>(i));
    std::int32_t k = 0;
    const tally a = extract(f, automatic(), &k);
    const tally x = extract(f, extractor_config{});
    CAPTURE(i);
    CAPTURE(kind);
    CAPTURE(sc.peak_dn);
    CAPTURE(sc.sigma_px);
    CAPTURE(sc.noise_sigma_dn);
    CAPTURE(sc.speckle_contrast);
    CAPTURE(k);
    CHECK(a.invented == 0);
    CHECK(a.outliers <= x.outliers);  // no new false points
    CHECK(a.found >= x.found);
    if (kind == 0) CHECK(a.rms() <= x.rms() * 1.05 + 1e-4);  // clean: the accuracy hardly changes
    else CHECK(a.rms() <= x.rms() * 1.10 + 1e-4);
  }
}
