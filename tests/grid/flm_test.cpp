// Tests of the fast localisation of grid crossings (grid/flm.hpp, grid/integral_image.hpp).
// The frames are drawn here, independently of the simulator: two families of Gaussian strips
// (FWHM w) at random pitch, rotation, bending, levels, noise and bit depth, with the crossings'
// truth solved numerically from the same strip equations.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "ridgeline/grid/flm.hpp"
#include "ridgeline/grid/integral_image.hpp"
#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"

namespace flm_test {

using ridgeline::image_view;
using ridgeline::status;
using namespace ridgeline::grid;

const double pi = std::acos(-1.0);

struct point {
  double u, v;
};

// A grid of strips. In coordinates turned by `angle` about the image centre, (x', y'), the
// vertical strip i is x' - a sin(2 pi y' / lambda) = offset_u + i pitch_u and the horizontal
// strip j is y' - a sin(2 pi x' / lambda) = offset_v + j pitch_v.
struct grid_spec {
  int width = 320, height = 240;
  double pitch_u = 32, pitch_v = 30, offset_u = 3, offset_v = 7;
  double angle = 0.0, bend = 0.0, lambda = 200.0;
  double fwhm = 5.0;
  double background = 20, peak = 150;  // DN: strip peak above background
  double noise = 1.0;
  bool horizontal = true, vertical = true;
  bool saturate_sum = true;  // crossing = sum of both strips (clipped), else their max
  int bit_depth = 8;
};

template <typename Pixel>
struct frame {
  int w = 0, h = 0;
  std::vector<Pixel> px;
  std::vector<point> truth;  // crossings inside the frame
  image_view<Pixel> view() const { return image_view<Pixel>(px.data(), w, h, w, bit_depth); }
  int bit_depth = 8;
};

template <typename Pixel>
frame<Pixel> draw(const grid_spec& s, std::uint32_t seed, double texture = 0.0) {
  frame<Pixel> f;
  f.w = s.width;
  f.h = s.height;
  f.bit_depth = s.bit_depth;
  f.px.resize(static_cast<std::size_t>(f.w) * f.h);
  const double cu = 0.5 * (f.w - 1), cv = 0.5 * (f.h - 1);
  const double ca = std::cos(s.angle), sa = std::sin(s.angle);
  const double sigma = s.fwhm / 2.354820045;
  const double k = 2 * pi / s.lambda;
  const double maxv = std::ldexp(1.0, s.bit_depth) - 1;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  // Smooth texture: a few wide random blobs of +-texture DN.
  struct blob { double u, v, r, a; };
  std::vector<blob> blobs;
  std::uniform_real_distribution<double> U(0.0, 1.0);
  if (texture > 0)
    for (int b = 0; b < 40; ++b)
      blobs.push_back({U(rng) * f.w, U(rng) * f.h, 4 + 20 * U(rng), texture * (2 * U(rng) - 1)});
  for (int y = 0; y < f.h; ++y)
    for (int x = 0; x < f.w; ++x) {
      const double du = x - cu, dv = y - cv;
      const double xr = ca * du + sa * dv, yr = -sa * du + ca * dv;
      double gv = 0, gh = 0;
      if (s.vertical) {
        const double t = xr - s.bend * std::sin(k * yr) - s.offset_u;
        const double d = t - s.pitch_u * std::round(t / s.pitch_u);
        gv = std::exp(-d * d / (2 * sigma * sigma));
      }
      if (s.horizontal) {
        const double t = yr - s.bend * std::sin(k * xr) - s.offset_v;
        const double d = t - s.pitch_v * std::round(t / s.pitch_v);
        gh = std::exp(-d * d / (2 * sigma * sigma));
      }
      double v = s.background + s.peak * (s.saturate_sum ? gv + gh : std::max(gv, gh));
      for (const blob& b : blobs) {
        const double rr = ((x - b.u) * (x - b.u) + (y - b.v) * (y - b.v)) / (b.r * b.r);
        v += b.a * std::exp(-rr);
      }
      v += s.noise * nd(rng);
      v = std::min(maxv, std::max(0.0, std::round(v)));
      f.px[static_cast<std::size_t>(y) * f.w + x] = static_cast<Pixel>(v);
    }
  if (s.vertical && s.horizontal) {
    const double reach = std::hypot(f.w, f.h);
    for (int i = -int(reach / s.pitch_u) - 2; i <= int(reach / s.pitch_u) + 2; ++i)
      for (int j = -int(reach / s.pitch_v) - 2; j <= int(reach / s.pitch_v) + 2; ++j) {
        double xr = s.offset_u + i * s.pitch_u, yr = s.offset_v + j * s.pitch_v;
        for (int it = 0; it < 60; ++it) {  // fixed point: contraction when 2 pi bend / lambda < 1
          xr = s.offset_u + i * s.pitch_u + s.bend * std::sin(k * yr);
          yr = s.offset_v + j * s.pitch_v + s.bend * std::sin(k * xr);
        }
        const double u = cu + ca * xr - sa * yr, v = cv + sa * xr + ca * yr;
        if (u >= 0 && v >= 0 && u <= f.w - 1 && v <= f.h - 1) f.truth.push_back({u, v});
      }
  }
  return f;
}

struct run_result {
  status st = status::ok;
  std::vector<crossing_candidate> cand;
  flm_report report;
};

template <typename Pixel>
run_result run(const frame<Pixel>& f, const flm_config& c, std::int32_t capacity = 4096) {
  run_result r;
  std::vector<std::uint32_t> integral(flm_workspace_words(f.w, f.h, c));
  std::vector<flm_peak> peaks(8192);
  const flm_workspace ws{integral.data(), integral.size(), peaks.data(), static_cast<std::int32_t>(peaks.size())};
  r.cand.resize(static_cast<std::size_t>(capacity > 0 ? capacity : 1));
  r.st = find_crossings(f.view(), c, ws, r.cand.data(), capacity, r.report);
  r.cand.resize(static_cast<std::size_t>(r.report.candidates));
  return r;
}

struct score {
  int visible = 0, found = 0, false_pos = 0, duplicates = 0;
  double worst_px = 0;
};

// Visible: at least `border` px inside the frame. A candidate is true when within tol px of a
// crossing; a crossing matched by two candidates counts a duplicate.
template <typename Pixel>
score evaluate(const frame<Pixel>& f, const std::vector<crossing_candidate>& cand, int border, double tol) {
  score s;
  std::vector<int> hits(f.truth.size(), 0);
  for (const crossing_candidate& c : cand) {
    int best = -1;
    double bd = 1e9;
    for (std::size_t t = 0; t < f.truth.size(); ++t) {
      const double d = std::hypot(c.u_px - f.truth[t].u, c.v_px - f.truth[t].v);
      if (d < bd) { bd = d; best = static_cast<int>(t); }
    }
    if (best < 0 || bd > tol) { ++s.false_pos; continue; }
    ++hits[static_cast<std::size_t>(best)];
    s.worst_px = std::max(s.worst_px, bd);
  }
  for (std::size_t t = 0; t < f.truth.size(); ++t) {
    const bool inside = f.truth[t].u >= border && f.truth[t].v >= border && f.truth[t].u <= f.w - 1 - border &&
                        f.truth[t].v <= f.h - 1 - border;
    if (hits[t] > 1) s.duplicates += hits[t] - 1;
    if (!inside) continue;
    ++s.visible;
    if (hits[t] > 0) ++s.found;
  }
  return s;
}

TEST_CASE("integral image box sums equal direct sums, 8- and 16-bit, with wrap-around") {
  std::mt19937 rng(7);
  std::vector<std::uint16_t> px(97 * 61);
  for (auto& p : px) p = static_cast<std::uint16_t>(rng() & 0xffff);
  const image_view<std::uint16_t> img(px.data(), 97, 61, 97, 16);
  std::vector<std::uint32_t> t(integral_words(97, 61));
  // Rows 5..60 of the image as a band: box sums must not depend on where the band starts.
  const image_view<std::uint16_t> band(px.data() + 5 * 97, 97, 56, 97, 16);
  const integral_view iv = build_integral(band, 5, t.data());
  for (int k = 0; k < 400; ++k) {
    const int x0 = static_cast<int>(rng() % 97), x1 = x0 + static_cast<int>(rng() % (98 - x0));
    const int y0 = 5 + static_cast<int>(rng() % 56), y1 = y0 + static_cast<int>(rng() % (62 - y0));
    std::uint64_t direct = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) direct += px[static_cast<std::size_t>(y) * 97 + x];
    REQUIRE(direct < (std::uint64_t{1} << 32));
    CHECK(iv.box(x0, y0, x1, y1) == static_cast<std::uint32_t>(direct));
  }
  (void)img;
}

template <typename Pixel>
void check_table(std::uint32_t seed) {
  std::mt19937 rng(seed);
  for (int w : {1, 7, 15, 16, 17, 31, 33, 64, 77}) {
    const int h = 1 + static_cast<int>(rng() % 9);
    std::vector<Pixel> px(static_cast<std::size_t>(w) * h);
    for (auto& p : px) p = static_cast<Pixel>(rng());  // full range of the type
    std::vector<std::uint32_t> t(integral_words(w, h), 0xdeadbeefu);
    (void)build_integral(image_view<Pixel>(px.data(), w, h, w), 0, t.data());
    // Entry (x, y): sum of rows < y, columns < x, modulo 2^32 (here exact: small frames).
    for (int y = 0; y <= h; ++y)
      for (int x = 0; x <= w; ++x) {
        std::uint64_t sum = 0;
        for (int yy = 0; yy < y; ++yy)
          for (int xx = 0; xx < x; ++xx) sum += px[static_cast<std::size_t>(yy) * w + xx];
        CHECK(t[static_cast<std::size_t>(y) * (w + 1) + x] == static_cast<std::uint32_t>(sum));
      }
  }
}

TEST_CASE("integral image: every entry equals the direct sum (vector path and scalar tails)") {
  check_table<std::uint8_t>(3);
  check_table<std::uint16_t>(4);
}

TEST_CASE("configuration: validation and derived sizes") {
  flm_config c;
  CHECK(validate(c) == status::ok);
  const flm_geometry g3 = flm_geometry_of([] { flm_config k; k.strip_width_px = 3; return k; }());
  CHECK(g3.lobe == 3);
  CHECK(g3.lobe_length == 5);
  // SURF's weight 0.9 for its 9 x 9 filter (0.912 exactly).
  CHECK(g3.dxy_weight_q10 >= 930);
  CHECK(g3.dxy_weight_q10 <= 936);
  const flm_geometry g5 = flm_geometry_of(c);
  CHECK(g5.lobe == 5);
  CHECK(g5.dxy_weight_q10 > g3.dxy_weight_q10);
  CHECK(g5.dxy_weight_q10 < 1024);
  flm_config b = c;
  b.strip_width_px = 1;
  CHECK(validate(b) == status::invalid_argument);
  b = c;
  b.strip_width_px = 32;
  CHECK(validate(b) == status::invalid_argument);
  b = c;
  b.coarse_step_px = 6;
  CHECK(validate(b) == status::invalid_argument);
  b = c;
  b.det_permille = 0;
  CHECK(validate(b) == status::invalid_argument);
  b = c;
  b.min_arms = 2;
  CHECK(validate(b) == status::invalid_argument);
}

template <typename Pixel>
void check_random_grids(int bit_depth, std::uint32_t seed0, int count, bool bent, double tol_px) {
  std::mt19937 rng(seed0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int n = 0; n < count; ++n) {
    grid_spec s;
    s.bit_depth = bit_depth;
    s.width = 256 + static_cast<int>(U(rng) * 128);
    s.height = 200 + static_cast<int>(U(rng) * 100);
    s.fwhm = 3.0 + U(rng) * 5.0;
    s.pitch_u = s.fwhm * (5 + U(rng) * 4);
    s.pitch_v = s.fwhm * (5 + U(rng) * 4);
    s.offset_u = U(rng) * s.pitch_u;
    s.offset_v = U(rng) * s.pitch_v;
    s.angle = (U(rng) - 0.5) * 1.2;
    if (bent) {
      s.lambda = 150 + U(rng) * 200;
      s.bend = U(rng) * 0.12 * s.lambda / (2 * pi);
    }
    const double scale = std::ldexp(1.0, bit_depth - 8);
    s.background = (5 + U(rng) * 40) * scale;
    s.peak = (25 + U(rng) * 200) * scale;  // dim to saturating
    s.noise = (0.5 + U(rng) * 2.0) * scale;
    s.saturate_sum = U(rng) < 0.5;
    const frame<Pixel> f = draw<Pixel>(s, rng());
    flm_config c;
    c.strip_width_px = static_cast<std::int32_t>(std::lround(s.fwhm));
    const run_result r = run(f, c);
    CAPTURE(n);
    CAPTURE(s.fwhm);
    CAPTURE(s.angle);
    CAPTURE(s.bend);
    CAPTURE(s.peak);
    CAPTURE(s.noise);
    CAPTURE(s.pitch_u);
    CAPTURE(s.pitch_v);
    REQUIRE(r.st == status::ok);
    CHECK(r.report.levels.usable);
    const score sc = evaluate(f, r.cand, flm_geometry_of(c).border_px + 2, tol_px);
    CAPTURE(sc.visible);
    CAPTURE(sc.worst_px);
    CHECK(sc.visible > 10);
    CHECK(sc.found == sc.visible);
    CHECK(sc.false_pos == 0);
    CHECK(sc.duplicates == 0);
  }
}

TEST_CASE("every crossing of random straight grids is found within 1.5 px, no false candidates (8-bit)") {
  check_random_grids<std::uint8_t>(8, 101, 12, false, 1.5);
}

// Strongly bent strips (amplitude up to 0.12 lambda / 2 pi) pull the box Hessian's maximum up to
// ~2 px off the crossing of the centre lines.
TEST_CASE("every crossing of random bent grids is found within 2.5 px, no false candidates (12-bit in 16)") {
  check_random_grids<std::uint16_t>(12, 202, 8, true, 2.5);
}

TEST_CASE("strips alone, texture and dark frames give no candidates") {
  std::mt19937 rng(303);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int n = 0; n < 6; ++n) {
    grid_spec s;
    s.angle = (U(rng) - 0.5) * 1.6;
    s.fwhm = 3 + 4 * U(rng);
    s.bend = n % 2 ? 5.0 : 0.0;
    flm_config c;
    c.strip_width_px = static_cast<std::int32_t>(std::lround(s.fwhm));
    // One family only: a strip is not a crossing.
    s.horizontal = n % 3 != 0;
    s.vertical = !s.horizontal;
    CHECK(run(draw<std::uint8_t>(s, rng()), c).cand.empty());
    // Texture (smooth blobs of +-60 DN) without strips.
    s.horizontal = s.vertical = false;
    const run_result t = run(draw<std::uint8_t>(s, rng(), 60.0), c);
    CHECK(t.cand.empty());
    // Dark: noise only.
    s.background = 2;
    s.noise = 1.5;
    const run_result d = run(draw<std::uint8_t>(s, rng()), c);
    CHECK(d.cand.empty());
    CHECK_FALSE(d.report.levels.usable);
  }
}

TEST_CASE("texture under the grid adds no false candidates") {
  grid_spec s;
  s.width = 360;
  s.height = 280;
  s.angle = 0.3;
  s.peak = 120;
  const frame<std::uint8_t> f = draw<std::uint8_t>(s, 5, 30.0);
  flm_config c;
  const run_result r = run(f, c);
  const score sc = evaluate(f, r.cand, flm_geometry_of(c).border_px + 2, 2.0);
  CHECK(sc.visible > 50);
  CHECK(sc.found == sc.visible);
  CHECK(sc.false_pos == 0);
}

TEST_CASE("merge_maxima: maxima closer than w merge into the strongest, carrying their counts (eqs. 2, 3)") {
  // Independent expectation: brute force over all pairs, on random clusters.
  std::mt19937 rng(77);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<flm_peak> pk;
    const int n = 5 + static_cast<int>(rng() % 60);
    for (int i = 0; i < n; ++i) {
      flm_peak p;
      p.v_px = static_cast<std::int32_t>(rng() % 60);
      p.u_px = static_cast<std::int32_t>(rng() % 60);
      p.det = (rng() % 7 == 0) ? -1 : static_cast<std::int64_t>(rng() % 5);  // ties and invalid ones
      p.count = 1 + rng() % 4;
      pk.push_back(p);
    }
    std::sort(pk.begin(), pk.end(), [](const flm_peak& a, const flm_peak& b) { return a.v_px < b.v_px; });
    for (auto& p : pk) p.start_row = p.v_px;  // ascent length 0
    const std::int32_t w = 2 + static_cast<std::int32_t>(rng() % 8);
    const std::int32_t y0 = static_cast<std::int32_t>(rng() % 20), y1 = y0 + 10 + static_cast<std::int32_t>(rng() % 40);
    std::vector<flm_peak> got = pk;
    const std::int32_t away = merge_maxima(got.data(), n, w, w, y0, y1);
    std::int32_t want_away = 0;
    for (int i = 0; i < n; ++i) {
      const flm_peak& p = pk[static_cast<std::size_t>(i)];
      bool keep = p.det >= 0 && p.v_px >= y0 && p.v_px < y1;
      std::uint32_t sum = 0;
      if (keep) {
        for (int j = 0; j < n; ++j) {
          const flm_peak& o = pk[static_cast<std::size_t>(j)];
          if (o.det < 0 || (o.u_px - p.u_px) * (o.u_px - p.u_px) + (o.v_px - p.v_px) * (o.v_px - p.v_px) >= w * w) continue;
          sum += o.count;
          const bool earlier = o.v_px < p.v_px || (o.v_px == p.v_px && o.u_px < p.u_px);
          if (j != i && (o.det > p.det || (o.det == p.det && earlier))) keep = false;
        }
        if (!keep) ++want_away;
      }
      CHECK(got[static_cast<std::size_t>(i)].kept == keep);
      if (keep) CHECK(got[static_cast<std::size_t>(i)].merged == sum);
    }
    CHECK(away == want_away);
  }
  // Two maxima 3 px apart, w = 5: one survives, the stronger, with both counts.
  flm_peak two[2];
  two[0].u_px = 10; two[0].v_px = 10; two[0].start_row = 10; two[0].det = 50; two[0].count = 3;
  two[1].u_px = 13; two[1].v_px = 10; two[1].start_row = 10; two[1].det = 80; two[1].count = 2;
  CHECK(merge_maxima(two, 2, 5, 5, 0, 100) == 1);
  CHECK_FALSE(two[0].kept);
  CHECK(two[1].kept);
  CHECK(two[1].merged == 5);
  // w = 3: 3 px apart is not closer than w; both stay.
  CHECK(merge_maxima(two, 2, 3, 3, 0, 100) == 0);
  CHECK(two[0].kept);
  CHECK(two[1].kept);
}

// A finer coarse step gives many more raw detections per crossing; after the ascent and the
// merge each crossing still gives exactly one candidate, none closer than w to another.
TEST_CASE("redundant detections merge: one candidate per crossing, none closer than w") {
  grid_spec s;
  s.angle = 0.2;
  s.fwhm = 7;
  s.pitch_u = s.pitch_v = 40;
  s.peak = 300;  // clipped at 255: flat-topped crossings
  s.noise = 4;
  const frame<std::uint8_t> f = draw<std::uint8_t>(s, 9);
  flm_config c;
  c.strip_width_px = 7;
  c.coarse_step_px = 1;
  const run_result r = run(f, c);
  REQUIRE(r.st == status::ok);
  const score sc = evaluate(f, r.cand, flm_geometry_of(c).border_px + 2, 2.0);
  CHECK(sc.visible > 20);
  CHECK(sc.found == sc.visible);
  CHECK(sc.duplicates == 0);
  CHECK(sc.false_pos == 0);
  CHECK(r.report.raw_detections > 10 * static_cast<std::int32_t>(r.cand.size()));
  std::uint64_t merged = 0;
  for (std::size_t i = 0; i < r.cand.size(); ++i) {
    CHECK(r.cand[i].merged_count >= 1);
    merged += r.cand[i].merged_count;
    for (std::size_t j = i + 1; j < r.cand.size(); ++j)
      CHECK(std::hypot(r.cand[i].u_px - r.cand[j].u_px, r.cand[i].v_px - r.cand[j].v_px) >= 7.0);
  }
  CHECK(merged <= static_cast<std::uint64_t>(r.report.raw_detections));
}

TEST_CASE("a full candidate array is counted, and the candidates kept are the first ones") {
  grid_spec s;
  const frame<std::uint8_t> f = draw<std::uint8_t>(s, 11);
  flm_config c;
  const run_result all = run(f, c);
  REQUIRE(all.st == status::ok);
  REQUIRE(all.cand.size() > 20);
  const std::int32_t cap = static_cast<std::int32_t>(all.cand.size()) / 3;
  const run_result part = run(f, c, cap);
  CHECK(part.st == status::buffer_full);
  CHECK(part.report.candidates == cap);
  CHECK(part.report.candidate_overflow == static_cast<std::int32_t>(all.cand.size()) - cap);
  for (std::int32_t i = 0; i < cap; ++i) {
    CHECK(part.cand[static_cast<std::size_t>(i)].u_px == all.cand[static_cast<std::size_t>(i)].u_px);
    CHECK(part.cand[static_cast<std::size_t>(i)].v_px == all.cand[static_cast<std::size_t>(i)].v_px);
  }
  // A peak store too small is counted too.
  std::vector<std::uint32_t> integral(flm_workspace_words(f.w, f.h, c));
  std::vector<flm_peak> peaks(5);
  std::vector<crossing_candidate> out(4096);
  flm_report rep;
  const flm_workspace ws{integral.data(), integral.size(), peaks.data(), 5};
  CHECK(find_crossings(f.view(), c, ws, out.data(), 4096, rep) == status::buffer_full);
  CHECK(rep.peak_overflow > 0);
}

template <typename Pixel>
void check_bands(int bit_depth) {
  std::mt19937 rng(404 + bit_depth);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int n = 0; n < 4; ++n) {
    grid_spec s;
    s.bit_depth = bit_depth;
    s.angle = U(rng) - 0.5;
    s.bend = 4 * U(rng);
    s.fwhm = 3 + 4 * U(rng);
    s.pitch_u = s.fwhm * 6;
    s.pitch_v = s.fwhm * 7;
    s.peak *= std::ldexp(1.0, bit_depth - 8);
    s.noise *= std::ldexp(1.0, bit_depth - 8);
    const frame<Pixel> f = draw<Pixel>(s, rng());
    flm_config c;
    c.strip_width_px = static_cast<std::int32_t>(std::lround(s.fwhm));
    const run_result whole = run(f, c);
    REQUIRE(whole.st == status::ok);
    REQUIRE(whole.cand.size() > 10);
    const std::int32_t m = flm_margin_rows(c);
    // Random partitions; each band gets only its rows and margins, in a buffer of its own.
    for (int trial = 0; trial < 3; ++trial) {
      std::vector<crossing_candidate> out(4096);
      flm_report rep;
      std::vector<flm_peak> peaks(8192);
      std::int32_t y0 = 0;
      while (y0 < f.h) {
        const std::int32_t y1 = std::min<std::int32_t>(f.h, y0 + 1 + static_cast<std::int32_t>(U(rng) * 60));
        const std::int32_t a = std::max(0, y0 - m), b = std::min(f.h, y1 + m);
        std::vector<Pixel> buf(f.px.begin() + static_cast<std::ptrdiff_t>(a) * f.w,
                               f.px.begin() + static_cast<std::ptrdiff_t>(b) * f.w);
        const image_view<Pixel> rows(buf.data(), f.w, b - a, f.w, bit_depth);
        std::vector<std::uint32_t> integral(flm_workspace_words(f.w, y1 - y0, c));
        const flm_workspace ws{integral.data(), integral.size(), peaks.data(), 8192};
        REQUIRE(find_crossings_band(rows, a, f.h, y0, y1, c, whole.report.levels, ws, out.data(), 4096, rep) ==
                status::ok);
        y0 = y1;
      }
      REQUIRE(rep.candidates == whole.report.candidates);
      for (std::size_t i = 0; i < whole.cand.size(); ++i) {
        CHECK(out[i].u_px == whole.cand[i].u_px);
        CHECK(out[i].v_px == whole.cand[i].v_px);
        CHECK(out[i].response == whole.cand[i].response);
        CHECK(out[i].merged_count == whole.cand[i].merged_count);
      }
      CHECK(rep.raw_detections == whole.report.raw_detections);
      CHECK(rep.maxima == whole.report.maxima);
      CHECK(rep.merged_away == whole.report.merged_away);
      CHECK(rep.rejected_arms == whole.report.rejected_arms);
    }
  }
}

TEST_CASE("band by band gives exactly the candidates of the whole frame") {
  check_bands<std::uint8_t>(8);
  check_bands<std::uint16_t>(16);
}

TEST_CASE("bad arguments give invalid_argument and change nothing") {
  grid_spec s;
  const frame<std::uint8_t> f = draw<std::uint8_t>(s, 13);
  flm_config c;
  std::vector<std::uint32_t> integral(flm_workspace_words(f.w, f.h, c));
  std::vector<flm_peak> peaks(1024);
  std::vector<crossing_candidate> out(1024);
  const flm_workspace ws{integral.data(), integral.size(), peaks.data(), 1024};
  flm_report rep;
  flm_config bad = c;
  bad.strip_width_px = 0;
  CHECK(find_crossings(f.view(), bad, ws, out.data(), 1024, rep) == status::invalid_argument);
  CHECK(find_crossings(f.view(), c, ws, nullptr, 10, rep) == status::invalid_argument);
  CHECK(find_crossings(f.view(), c, ws, out.data(), -1, rep) == status::invalid_argument);
  CHECK(find_crossings(image_view<std::uint8_t>(), c, ws, out.data(), 1024, rep) == status::invalid_argument);
  const flm_workspace tiny{integral.data(), flm_workspace_words(f.w, 0, c), peaks.data(), 1024};
  CHECK(find_crossings(f.view(), c, tiny, out.data(), 1024, rep) == status::invalid_argument);
  const flm_workspace nopeaks{integral.data(), integral.size(), nullptr, 0};
  CHECK(find_crossings(f.view(), c, nopeaks, out.data(), 1024, rep) == status::invalid_argument);
  const flm_levels lv = measure_levels(f.view(), c);
  rep = flm_report{};
  // Rows that do not cover the band's margins; bands outside the frame.
  const image_view<std::uint8_t> part(f.px.data() + 50 * f.w, f.w, 40, f.w);
  CHECK(find_crossings_band(part, 50, f.h, 60, 80, c, lv, ws, out.data(), 1024, rep) == status::invalid_argument);
  CHECK(find_crossings_band(f.view(), 0, f.h, -1, 10, c, lv, ws, out.data(), 1024, rep) == status::invalid_argument);
  CHECK(find_crossings_band(f.view(), 0, f.h, 10, f.h + 1, c, lv, ws, out.data(), 1024, rep) == status::invalid_argument);
  CHECK(find_crossings_band(f.view(), 0, f.h, 20, 10, c, lv, ws, out.data(), 1024, rep) == status::invalid_argument);
  CHECK(rep.candidates == 0);
  // A small workspace still works band by band (find_crossings picks the band height).
  const flm_workspace small{integral.data(), flm_workspace_words(f.w, 16, c), peaks.data(), 1024};
  CHECK(find_crossings(f.view(), c, small, out.data(), 1024, rep) == status::ok);
  CHECK(rep.candidates > 10);
}

}  // namespace flm_test

// On the simulator's scenes at random rigs (sim/grid_scene.hpp, sim/grid_render.hpp): every
// clean crossing (visible, arms clear of edges) is found within 2 px, and no candidate lies
// away from a visible crossing on planes and folds; where surfaces occlude each other (step,
// cylinder and sphere before a back plane) T-junctions of strips on two surfaces, which
// min_arms = 3 lets through, are bounded.
namespace flm_test {

TEST_CASE("simulator scenes at random rigs: every clean crossing found, no false candidates without occlusion") {
  using namespace ridgeline::sim;
  rng r(1414);
  const grid_surface surfaces[] = {grid_surface::plane,    grid_surface::fold_convex, grid_surface::fold_concave,
                                   grid_surface::cylinder, grid_surface::sphere,      grid_surface::step};
  const ambient_level light[] = {ambient_level::normal, ambient_level::dim, ambient_level::none};
  int occl_false = 0, occl_cands = 0, total_clean = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const grid_setup g = random_grid_setup(r, 320, 480);
    const grid_surface kind = surfaces[trial % 6];
    grid_scene s = make_grid_scene(kind, g.working_distance_mm, &r);
    s.ambient_dn = ambient_dn(light[(trial / 2) % 3]);
    frame<std::uint8_t> f;
    f.w = g.rig.left.width_px;
    f.h = g.rig.left.height_px;
    f.px.resize(static_cast<std::size_t>(f.w) * f.h);
    ridgeline::mutable_image_view<std::uint8_t> mv{f.px.data(), f.w, f.h, f.w, 8};
    REQUIRE(render_grid_image(g, s, grid_camera::left, r.next_u64(), mv) == status::ok);
    std::vector<crossing_truth> truth(4096);
    grid_truth_summary sum;
    REQUIRE(grid_truth(g, s, truth.data(), truth.size(), sum) == status::ok);
    truth.resize(static_cast<std::size_t>(sum.stored));
    flm_config c;
    c.strip_width_px = static_cast<std::int32_t>(std::lround(2.3548 * g.projector.sigma_rad * g.rig.left.camera.fx_px));
    const run_result res = run(f, c);
    REQUIRE(res.st == status::ok);
    const double border = flm_geometry_of(c).border_px + 2;
    int clean = 0, found = 0, false_pos = 0;
    for (const crossing_truth& t : truth) {
      if (!t.clean_left() || t.u_left_px < border || t.v_left_px < border || t.u_left_px > f.w - 1 - border ||
          t.v_left_px > f.h - 1 - border)
        continue;
      ++clean;
      for (const crossing_candidate& k : res.cand)
        if (std::hypot(k.u_px - t.u_left_px, k.v_px - t.v_left_px) <= 2.0) { ++found; break; }
    }
    for (const crossing_candidate& k : res.cand) {
      bool near = false;
      for (const crossing_truth& t : truth)
        near = near || (t.visible_left() && std::hypot(k.u_px - t.u_left_px, k.v_px - t.v_left_px) <= 3.0);
      if (!near) ++false_pos;
    }
    CAPTURE(trial);
    const std::string kind_name = to_string(kind);
    CAPTURE(kind_name);
    CAPTURE(s.ambient_dn);
    CAPTURE(c.strip_width_px);
    CAPTURE(f.w);
    CHECK(found == clean);
    total_clean += clean;
    if (kind == grid_surface::step || kind == grid_surface::cylinder || kind == grid_surface::sphere) {
      occl_false += false_pos;
      occl_cands += static_cast<int>(res.cand.size());
    } else {
      CHECK(false_pos == 0);
    }
  }
  CHECK(total_clean > 100);
  CHECK(occl_false * 20 <= occl_cands);  // at most 5 % where surfaces occlude each other
}

}  // namespace flm_test
