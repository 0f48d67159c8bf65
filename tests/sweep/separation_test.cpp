// Tests of the laser separation (seed section 3.3: keyframes over a ring; laser-off subtraction;
// spectral unmixing) and of extraction on the separated image, on hand-made frames: a static
// random texture and a moving line, drawn at random, with the truth computed here.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/rng.hpp"
#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"
#include "ridgeline/sweep/distortion_area.hpp"
#include "ridgeline/sweep/laser_off.hpp"
#include "ridgeline/sweep/separation.hpp"
#include "ridgeline/sweep/spectral_unmix.hpp"

// A namespace per file: the Eigen suite builds as one unity translation unit.
namespace ridgeline_test_sweep_separation {

namespace {

using ridgeline::frame_extractor;
using ridgeline::rgb_view;
using ridgeline::status;
using ridgeline::stripe_point;
namespace sw = ridgeline::sweep;
namespace sim = ridgeline::sim;

// A static textured scene and a line moving across it.
struct scene {
  std::int32_t w = 96, h = 32;
  int bits = 8;
  std::vector<std::int32_t> bg;  // true background, 3 per pixel
  double x0 = 10.0, step = 7.0, slope = 0.2, sigma = 1.1, amp = 150.0;
  double colour[3] = {1.0, 0.3, 0.1};  // the laser's colour (per channel gain)
  std::int32_t line_rows = 1 << 30;  // the line exists in rows y < line_rows
  std::int32_t slow_rows = 0;        // in rows y < slow_rows the line moves slow_step px per frame
  double slow_step = 0.7;
  double noise = 0.0;

  void make_background(sim::rng& r) {
    bg.assign(static_cast<std::size_t>(3 * w * h), 0);
    const std::int32_t top = (1 << bits) - 1;
    for (auto& v : bg) {
      // Texture well above 0 and below saturation: 15..45 % of full scale.
      v = static_cast<std::int32_t>((0.15 + 0.3 * r.uniform01()) * top);
    }
  }
  double centre(std::int32_t frame, std::int32_t y) const {
    return x0 + (y < slow_rows ? slow_step : step) * frame + slope * y;
  }
  // Frames whose line stays 8 px inside the image in every row (a line just outside the image
  // leaves tails below the threshold in it, which no threshold can see).
  std::int32_t frames_inside() const {
    std::int32_t n = 0;
    while (x0 + step * n + (slope > 0 ? slope * (h - 1) : 0.0) < w - 8.0) ++n;
    return n;
  }
  bool has_line(std::int32_t frame, std::int32_t y) const {
    const double c = centre(frame, y);
    return y < line_rows && c > 2.0 && c < w - 3.0;
  }
  // The line's contribution (unit gain) at pixel x: a pixel-integrated Gaussian.
  double profile(std::int32_t frame, std::int32_t x, std::int32_t y) const {
    if (y >= line_rows) return 0.0;
    const double c = centre(frame, y);
    const double s = sigma * std::sqrt(2.0);
    return amp * 0.5 * (std::erf((x + 0.5 - c) / s) - std::erf((x - 0.5 - c) / s));
  }
  template <typename Pixel>
  std::vector<Pixel> frame(std::int32_t n, sim::rng* r = nullptr, double scale = 1.0) const {
    std::vector<Pixel> out(static_cast<std::size_t>(3 * w * h));
    const double top = (1 << bits) - 1;
    for (std::int32_t y = 0; y < h; ++y)
      for (std::int32_t x = 0; x < w; ++x) {
        const double p = profile(n, x, y) * scale;
        for (int c = 0; c < 3; ++c) {
          const std::size_t i = static_cast<std::size_t>(3 * (y * w + x) + c);
          double v = bg[i] + std::lround(p * colour[c]);
          if (r != nullptr && noise > 0.0) v += std::lround(noise * r->normal());
          out[i] = static_cast<Pixel>(v < 0 ? 0 : (v > top ? top : v));
        }
      }
    return out;
  }
};

template <typename Pixel, int K>
struct ring_storage {
  std::vector<Pixel> frames, reference, background, laser;
  std::vector<sw::row_span> spans;
  std::vector<std::uint8_t> counts;
  std::vector<sw::row_outcome> rows;
  sw::separation_buffers<Pixel> buf;
  ring_storage(std::int32_t w, std::int32_t h) {
    const sw::separation_sizes s = sw::keyframe_separator<Pixel, K, 256>::sizes_for(w, h);
    frames.resize(s.frames);
    reference.resize(s.reference);
    background.resize(s.background);
    laser.resize(s.laser);
    spans.resize(s.spans);
    counts.resize(s.span_counts);
    rows.resize(s.rows);
    buf = sw::separation_buffers<Pixel>{frames.data(), frames.size(), reference.data(), reference.size(),
                                        spans.data(), spans.size(), counts.data(), counts.size(),
                                        background.data(), background.size(), laser.data(), laser.size(),
                                        rows.data(), rows.size()};
  }
};

// What a sink keeps of one separated frame.
template <typename Pixel>
struct kept {
  std::int32_t frame = 0;
  std::vector<Pixel> background, laser;
  std::vector<sw::row_outcome> rows;
  std::int32_t without = 0;
};

template <typename Pixel>
kept<Pixel> keep(const sw::separated_frame<Pixel>& f) {
  kept<Pixel> k;
  k.frame = f.frame;
  const std::int32_t w = f.laser.width_px(), h = f.laser.height_px();
  for (std::int32_t y = 0; y < h; ++y) {
    for (std::int32_t x = 0; x < 3 * w; ++x) k.background.push_back(f.background.row_ptr(y)[x]);
    for (std::int32_t x = 0; x < w; ++x) k.laser.push_back(f.laser.row_ptr(y)[x]);
    if (f.rows != nullptr) k.rows.push_back(f.rows[y]);
  }
  k.without = f.rows_without_clean;
  return k;
}

// The laser-only value written out again: (sum_c w_c max(f_c - b_c, 0) + 128) >> 8, clamped.
std::int32_t expected_laser(const std::int32_t* f, const std::int32_t* b, const sw::laser_weights& w, std::int32_t top) {
  std::int64_t s = 0;
  for (int c = 0; c < 3; ++c) s += static_cast<std::int64_t>(w.q8[c]) * (f[c] > b[c] ? f[c] - b[c] : 0);
  const std::int64_t v = (s + 128) / 256;
  return static_cast<std::int32_t>(v > top ? top : v);
}

template <typename Pixel, int K>
std::vector<kept<Pixel>> run_keyframes(const scene& sc, std::int32_t frames, const sw::keyframe_config& cfg,
                                       sim::rng* noise = nullptr) {
  ring_storage<Pixel, K> st(sc.w, sc.h);
  sw::keyframe_separator<Pixel, K, 256> sep;
  REQUIRE(sep.configure(cfg, sc.w, sc.h, sc.bits, st.buf) == status::ok);
  std::vector<kept<Pixel>> out;
  auto sink = [&](const sw::separated_frame<Pixel>& f) { out.push_back(keep(f)); };
  for (std::int32_t n = 0; n < frames; ++n) {
    const std::vector<Pixel> f = sc.frame<Pixel>(n, noise);
    const rgb_view<Pixel> v(f.data(), sc.w, sc.h, 3 * sc.w, sc.bits);
    REQUIRE(sep.push(v, sink) == status::ok);
    // Latency: frame j is out once frame j + R/2 is in.
    const std::int32_t r = cfg.ring_frames == 0 ? K : cfg.ring_frames;
    CHECK(static_cast<std::int32_t>(out.size()) == (n + 1 > r / 2 ? n + 1 - r / 2 : 0));
  }
  REQUIRE(sep.flush(sink) == status::ok);
  CHECK(sep.flush(sink) == status::out_of_order);
  CHECK(static_cast<std::int32_t>(out.size()) == frames);
  CHECK(sep.counters().frames_in == static_cast<std::uint32_t>(frames));
  CHECK(sep.counters().frames_out == static_cast<std::uint32_t>(frames));
  for (std::int32_t j = 0; j < frames; ++j) CHECK(out[static_cast<std::size_t>(j)].frame == j);
  return out;
}

sw::keyframe_config fixed_config(std::int32_t t_dn, const scene& sc) {
  sw::keyframe_config c;
  c.thresholds.source = sw::threshold_source::fixed;
  for (int k = 0; k < 3; ++k) c.thresholds.fixed_dn[k] = t_dn;
  c.normalisation.enabled = false;  // the exact checks compare the plain difference
  REQUIRE(sw::weights_for_colour(sc.colour[0], sc.colour[1], sc.colour[2], c.weights) == status::ok);
  return c;
}

scene random_scene(sim::rng& r, int bits = 8) {
  scene sc;
  sc.bits = bits;
  sc.w = 80 + r.uniform_int(0, 40);
  sc.h = 20 + r.uniform_int(0, 16);
  sc.step = 8.0 + 4.0 * r.uniform01();
  sc.x0 = 9.0 + 3.0 * r.uniform01();
  sc.slope = -0.15 + 0.5 * r.uniform01();
  sc.sigma = 0.9 + 0.5 * r.uniform01();
  sc.amp = ((1 << bits) - 1) * (1.2 + 0.4 * r.uniform01());  // peak 0.35-0.55 of full scale
  sc.colour[0] = 1.0;
  sc.colour[1] = 0.5 * r.uniform01();
  sc.colour[2] = 0.3 * r.uniform01();
  sc.make_background(r);
  return sc;
}

// Checks every row of every separated frame against the truth: where restored, the background
// is the true background and the laser image is the line; elsewhere the outcome says why.
template <typename Pixel>
void check_exact(const scene& sc, const std::vector<kept<Pixel>>& out, const sw::laser_weights& w,
                 std::int32_t threshold_dn, std::int32_t& restored_rows, std::int32_t& one_side_rows) {
  const std::int32_t top = (1 << sc.bits) - 1;
  std::int64_t bad = 0;  // mismatching samples (counted, not asserted one by one: fast under ASan)
  for (const kept<Pixel>& k : out) {
    const std::vector<Pixel> f = sc.frame<Pixel>(k.frame);
    for (std::int32_t y = 0; y < sc.h; ++y) {
      const sw::row_outcome o = k.rows[static_cast<std::size_t>(y)];
      if (o == sw::row_outcome::no_clean_neighbour) {
        for (std::int32_t x = 0; x < sc.w; ++x) bad += k.laser[static_cast<std::size_t>(y * sc.w + x)] == 0 ? 0 : 1;
        continue;
      }
      if (o == sw::row_outcome::restored_one_side) ++one_side_rows;
      if (o != sw::row_outcome::undistorted) ++restored_rows;
      for (std::int32_t x = 0; x < sc.w; ++x) {
        std::int32_t fv[3], bv[3];
        for (int c = 0; c < 3; ++c) {
          const std::size_t i = static_cast<std::size_t>(3 * (y * sc.w + x) + c);
          fv[c] = f[i];
          bv[c] = sc.bg[i];
          if (o == sw::row_outcome::undistorted) {
            // Nothing over the threshold: the frame is kept (a tail of a line outside the image
            // below the threshold stays in it).
            REQUIRE(k.background[i] == f[i]);
            bad += fv[c] - bv[c] <= threshold_dn ? 0 : 1;
          } else {
            bad += static_cast<std::int32_t>(k.background[i]) == bv[c] ? 0 : 1;
          }
        }
        const std::int32_t want = o == sw::row_outcome::undistorted ? 0 : expected_laser(fv, bv, w, top);
        bad += static_cast<std::int32_t>(k.laser[static_cast<std::size_t>(y * sc.w + x)]) == want ? 0 : 1;
      }
    }
  }
  CHECK(bad == 0);
}

}  // namespace

TEST_CASE("separation: spans from a mask are widened, merged, capped and intersect as expected") {
  std::uint8_t m[40] = {};
  for (int x = 5; x < 8; ++x) m[x] = 1;
  for (int x = 12; x < 14; ++x) m[x] = 1;  // 4 px from the first: merged once widened by 2
  for (int x = 30; x < 31; ++x) m[x] = 1;
  for (int x = 38; x < 40; ++x) m[x] = 1;  // clipped at the end
  sw::row_span s[4];
  bool merged = true;
  std::size_t n = sw::spans_from_mask<4>(m, 40, 2, s, merged);
  REQUIRE(n == 3);
  CHECK(!merged);
  CHECK((s[0].x0 == 3 && s[0].x1 == 16));
  CHECK((s[1].x0 == 28 && s[1].x1 == 33));
  CHECK((s[2].x0 == 36 && s[2].x1 == 40));
  // Capacity 2: the last span grows over the rest.
  n = sw::spans_from_mask<2>(m, 40, 2, s, merged);
  REQUIRE(n == 2);
  CHECK(merged);
  CHECK((s[1].x0 == 28 && s[1].x1 == 40));
  const sw::row_span a[2] = {{3, 10}, {20, 25}};
  const sw::row_span b[2] = {{10, 20}, {25, 30}};  // touching ends only: no common pixel
  const sw::row_span c[1] = {{24, 26}};
  CHECK(!sw::spans_intersect(a, 2, b, 2));
  CHECK(sw::spans_intersect(a, 2, c, 1));
  CHECK(sw::spans_intersect(c, 1, a, 2));
  CHECK(!sw::spans_intersect(a, 0, c, 1));
}

TEST_CASE("separation: restored background and laser image are exact where neighbours are clean") {
  sim::rng r(1501);
  for (int trial = 0; trial < 6; ++trial) {
    const scene sc = random_scene(r);
    const sw::keyframe_config cfg = fixed_config(6, sc);
    const std::int32_t frames = sc.frames_inside();
    const auto out = run_keyframes<std::uint8_t, 8>(sc, frames, cfg);
    std::int32_t restored = 0, one_side = 0;
    check_exact(sc, out, cfg.weights, cfg.thresholds.fixed_dn[0], restored, one_side);
    // The line is in every row of every frame where it is inside the image: all restored.
    std::int32_t lines = 0;
    for (std::int32_t n = 0; n < frames; ++n)
      for (std::int32_t y = 0; y < sc.h; ++y) lines += sc.has_line(n, y) ? 1 : 0;
    CHECK(restored >= lines);
    CHECK(one_side > 0);  // the ends of the sweep
    for (const auto& k : out) CHECK(k.without == 0);
  }
}

TEST_CASE("separation: the interval widens while the neighbours' areas intersect") {
  sim::rng r(1502);
  for (int trial = 0; trial < 4; ++trial) {
    scene sc = random_scene(r);
    sc.step = 4.0 + r.uniform01();  // neighbours one frame away overlap (spans ~ 11 px wide)
    const sw::keyframe_config cfg = fixed_config(6, sc);
    ring_storage<std::uint8_t, 9> st(sc.w, sc.h);
    sw::keyframe_separator<std::uint8_t, 9, 256> sep;
    REQUIRE(sep.configure(cfg, sc.w, sc.h, sc.bits, st.buf) == status::ok);
    std::vector<kept<std::uint8_t>> out;
    std::int32_t checked = 0;
    const std::int32_t frames = 12;
    auto sink = [&](const sw::separated_frame<std::uint8_t>& f) {
      out.push_back(keep(f));
      // Frame j's row y and its neighbours one frame away do intersect (so the result below
      // being exact means the search went further).
      const sw::row_span *a = nullptr, *b = nullptr;
      for (std::int32_t y = 0; y < sc.h; ++y) {
        const std::size_t na = sep.spans_of(f.frame, y, a);
        const std::size_t nb = sep.spans_of(f.frame + 1, y, b);
        if (na > 0 && nb > 0) {
          CHECK(sw::spans_intersect(a, na, b, nb));
          ++checked;
        }
      }
    };
    for (std::int32_t n = 0; n < frames; ++n) {
      const auto f = sc.frame<std::uint8_t>(n);
      REQUIRE(sep.push(rgb_view<std::uint8_t>(f.data(), sc.w, sc.h, 3 * sc.w, 8), sink) == status::ok);
    }
    REQUIRE(sep.flush(sink) == status::ok);
    CHECK(checked > 0);
    std::int32_t restored = 0, one_side = 0;
    check_exact(sc, out, cfg.weights, cfg.thresholds.fixed_dn[0], restored, one_side);
    CHECK(restored > 0);
  }
}

TEST_CASE("separation: independent search gives the same exact restoration") {
  sim::rng r(1503);
  const scene sc = random_scene(r);
  sw::keyframe_config cfg = fixed_config(6, sc);
  cfg.search = sw::pair_search::independent;
  const auto out = run_keyframes<std::uint8_t, 6>(sc, 9, cfg);
  std::int32_t restored = 0, one_side = 0;
  check_exact(sc, out, cfg.weights, cfg.thresholds.fixed_dn[0], restored, one_side);
  CHECK(restored > 0);
}

TEST_CASE("separation: a ring of R frames in a larger capacity gives the R-frame result") {
  sim::rng r(1510);
  const scene sc = random_scene(r);
  sw::keyframe_config cfg = fixed_config(6, sc);
  const auto a = run_keyframes<std::uint8_t, 5>(sc, sc.frames_inside(), cfg);
  cfg.ring_frames = 5;
  const auto b = run_keyframes<std::uint8_t, 12>(sc, sc.frames_inside(), cfg);
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].laser == b[i].laser);
    CHECK(a[i].background == b[i].background);
    CHECK(a[i].rows == b[i].rows);
  }
  cfg.ring_frames = 13;
  ring_storage<std::uint8_t, 12> st(sc.w, sc.h);
  sw::keyframe_separator<std::uint8_t, 12, 256> sep;
  CHECK(sep.configure(cfg, sc.w, sc.h, 8, st.buf) == status::invalid_argument);
  cfg.ring_frames = 2;
  CHECK(sep.configure(cfg, sc.w, sc.h, 8, st.buf) == status::invalid_argument);
}

TEST_CASE("separation: no clean neighbour is reported, and no laser is invented") {
  sim::rng r(1504);
  for (int trial = 0; trial < 3; ++trial) {
    scene sc = random_scene(r);
    sc.slow_rows = 6 + r.uniform_int(0, 4);  // the line moves 0.7 px per frame there
    sc.line_rows = sc.h - 4 - r.uniform_int(0, 3);                // and is absent at the bottom
    const sw::keyframe_config cfg = fixed_config(6, sc);
    const std::int32_t frames = 7;
    const auto out = run_keyframes<std::uint8_t, 6>(sc, frames, cfg);
    // In the slow rows every frame of the ring overlaps frame j's distorted span (about 12 px
    // wide, moving 0.7 px per frame over at most 5 frames): no clean neighbour.
    std::int32_t reported = 0;
    frame_extractor<std::uint8_t, 256> ex;
    ridgeline::extractor_config ec;
    REQUIRE(ex.configure(ec) == status::ok);
    for (const auto& k : out) {
      for (std::int32_t y = 0; y < sc.h; ++y) {
        const sw::row_outcome o = k.rows[static_cast<std::size_t>(y)];
        if (y < sc.slow_rows) {
          CHECK(o != sw::row_outcome::restored_pair);
          CHECK(o != sw::row_outcome::restored_one_side);
          if (o == sw::row_outcome::no_clean_neighbour) ++reported;
          for (std::int32_t x = 0; x < sc.w; ++x) CHECK(k.laser[static_cast<std::size_t>(y * sc.w + x)] == 0);
        }
        if (y >= sc.line_rows) {
          // Below the line's end: distorted only within the vertical margin (restored, exact).
          if (y >= sc.line_rows + cfg.thresholds.vertical_margin_px) CHECK(o == sw::row_outcome::undistorted);
          for (std::int32_t x = 0; x < sc.w; ++x) CHECK(k.laser[static_cast<std::size_t>(y * sc.w + x)] == 0);
        }
      }
      std::int32_t counted = 0;
      for (const auto o : k.rows) counted += o == sw::row_outcome::no_clean_neighbour ? 1 : 0;
      CHECK(counted == k.without);
      // Extraction: no point in the slow rows nor below the line.
      sw::separated_frame<std::uint8_t> f;
      f.frame = k.frame;
      f.laser = ridgeline::image_view<std::uint8_t>(k.laser.data(), sc.w, sc.h, sc.w, 8);
      f.background = rgb_view<std::uint8_t>(k.background.data(), sc.w, sc.h, 3 * sc.w, 8);
      f.rows = k.rows.data();
      std::vector<stripe_point> pts(static_cast<std::size_t>(sc.h));
      REQUIRE(sw::extract_separated(ex, f, pts.data(), pts.size()) == status::ok);
      for (std::int32_t y = 0; y < sc.h; ++y) {
        if (y < sc.slow_rows || y >= sc.line_rows) {
          CHECK(!pts[static_cast<std::size_t>(y)].valid());
        }
      }
    }
    CHECK(reported > 0);
  }
}

TEST_CASE("separation: centres from the separated image with noise and the automatic threshold") {
  sim::rng r(1505);
  for (int bits : {8, 12}) {
    for (int trial = 0; trial < 3; ++trial) {
      scene sc = random_scene(r, bits);
      sc.noise = 1.0 * (1 << (bits - 8));
      sw::keyframe_config cfg;
      REQUIRE(sw::weights_for_colour(sc.colour[0], sc.colour[1], sc.colour[2], cfg.weights) == status::ok);
      const std::int32_t frames = sc.frames_inside();
      double se = 0.0;
      std::int32_t n = 0, truth = 0, invented = 0;
      auto check = [&](auto tag) {
        using P = decltype(tag);
        const auto out = run_keyframes<P, 8>(sc, frames, cfg, &r);
        frame_extractor<P, 256> ex;
        ridgeline::extractor_config ec;
        ec.gradient_threshold_dn = 12 << (bits - 8);
        REQUIRE(ex.configure(ec) == status::ok);
        for (const auto& k : out) {
          sw::separated_frame<P> f;
          f.laser = ridgeline::image_view<P>(k.laser.data(), sc.w, sc.h, sc.w, bits);
          f.rows = k.rows.data();
          std::vector<stripe_point> pts(static_cast<std::size_t>(sc.h));
          REQUIRE(sw::extract_separated(ex, f, pts.data(), pts.size()) == status::ok);
          for (std::int32_t y = 0; y < sc.h; ++y) {
            const bool has = sc.has_line(k.frame, y) && sc.centre(k.frame, y) > 4 && sc.centre(k.frame, y) < sc.w - 5;
            const stripe_point& p = pts[static_cast<std::size_t>(y)];
            if (has) ++truth;
            if (!sc.has_line(k.frame, y) && p.valid() && sc.centre(k.frame, y) < -3) ++invented;
            if (has && p.valid()) {
              const double e = p.x.px() - sc.centre(k.frame, y);
              se += e * e;
              ++n;
            }
          }
        }
      };
      if (bits == 8) check(std::uint8_t{});
      else check(std::uint16_t{});
      REQUIRE(truth > 0);
      CHECK(n >= truth * 95 / 100);
      CHECK(std::sqrt(se / n) < 0.15);
      CHECK(invented == 0);
    }
  }
}

TEST_CASE("separation: the 16-bit path is exact too (12 and 16 bits)") {
  sim::rng r(1506);
  for (int bits : {12, 16}) {
    const scene sc = random_scene(r, bits);
    const sw::keyframe_config cfg = fixed_config(6 << (bits - 8), sc);
    const std::int32_t frames = sc.frames_inside();
    const auto out = run_keyframes<std::uint16_t, 8>(sc, frames, cfg);
    std::int32_t restored = 0, one_side = 0;
    check_exact(sc, out, cfg.weights, cfg.thresholds.fixed_dn[0], restored, one_side);
    CHECK(restored > 0);
  }
}

namespace {
template <typename P>
std::int32_t check_normalisation(const scene& sc, const sw::keyframe_config& plain, const sw::keyframe_config& norm) {
  const auto a = run_keyframes<P, 6>(sc, sc.frames_inside(), plain);
  const auto b = run_keyframes<P, 6>(sc, sc.frames_inside(), norm);
  REQUIRE(a.size() == b.size());
  const std::int64_t ref = std::int64_t{1} << (sc.bits - 1), top = (1 << sc.bits) - 1;
  std::int32_t nonzero = 0;
  std::int64_t bad = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    CHECK(a[k].background == b[k].background);
    for (std::size_t i = 0; i < a[k].laser.size(); ++i) {
      const std::int64_t v = a[k].laser[i];
      std::int64_t bg = static_cast<std::int64_t>(a[k].background[3 * i]) + a[k].background[3 * i + 1] +
                        a[k].background[3 * i + 2] - 3;
      bg = bg < ref / 4 ? ref / 4 : bg;
      // The Q16 reciprocal of the documented formula, written out again.
      const std::int64_t recip = ((ref << 16) + bg / 2) / bg;
      std::int64_t want = (v * recip + 32768) >> 16;
      want = want > top ? top : want;
      bad += static_cast<std::int64_t>(b[k].laser[i]) == want ? 0 : 1;
      nonzero += v > 0 ? 1 : 0;
    }
  }
  CHECK(bad == 0);
  return nonzero;
}
}  // namespace

TEST_CASE("separation: the albedo normalisation divides the laser by the restored background") {
  sim::rng r(1511);
  for (int bits : {8, 12}) {
    const scene sc = random_scene(r, bits);
    const sw::keyframe_config plain = fixed_config(6 << (bits - 8), sc);
    sw::keyframe_config norm = plain;
    norm.normalisation.enabled = true;
    norm.normalisation.offset_dn[1] = 3;
    norm.normalisation.max_gain = 4;
    const std::int32_t nonzero = bits == 8 ? check_normalisation<std::uint8_t>(sc, plain, norm)
                                           : check_normalisation<std::uint16_t>(sc, plain, norm);
    CHECK(nonzero > 0);
  }
}

TEST_CASE("separation: bad arguments are statuses") {
  const scene sc;
  ring_storage<std::uint8_t, 4> st(sc.w, sc.h);
  sw::keyframe_separator<std::uint8_t, 4, 256> sep;
  sw::keyframe_config cfg;
  auto sink = [](const sw::separated_frame<std::uint8_t>&) {};
  std::vector<std::uint8_t> f(static_cast<std::size_t>(3 * sc.w * sc.h));
  CHECK(sep.push(rgb_view<std::uint8_t>(f.data(), sc.w, sc.h, 3 * sc.w, 8), sink) == status::out_of_order);
  CHECK(sep.configure(cfg, 300, sc.h, 8, st.buf) == status::too_large);
  CHECK(sep.configure(cfg, sc.w, sc.h, 9, st.buf) == status::invalid_argument);
  sw::separation_buffers<std::uint8_t> shortb = st.buf;
  shortb.spans_count -= 1;
  CHECK(sep.configure(cfg, sc.w, sc.h, 8, shortb) == status::invalid_argument);
  cfg.thresholds.laser_channels = 0;
  CHECK(sep.configure(cfg, sc.w, sc.h, 8, st.buf) == status::invalid_argument);
  cfg.thresholds.laser_channels = 1;
  cfg.normalisation.max_gain = 0;
  CHECK(sep.configure(cfg, sc.w, sc.h, 8, st.buf) == status::invalid_argument);
  cfg.normalisation.max_gain = 8;
  cfg.thresholds.vertical_margin_px = 9;
  CHECK(sep.configure(cfg, sc.w, sc.h, 8, st.buf) == status::invalid_argument);
  cfg.thresholds.vertical_margin_px = 3;
  REQUIRE(sep.configure(cfg, sc.w, sc.h, 8, st.buf) == status::ok);
  CHECK(sep.push(rgb_view<std::uint8_t>(f.data(), sc.w - 1, sc.h, 3 * sc.w, 8), sink) == status::invalid_argument);
  CHECK(sep.push(rgb_view<std::uint8_t>(f.data(), sc.w, sc.h, 3 * sc.w, 7), sink) == status::invalid_argument);
  CHECK(sep.counters().frames_in == 0);
  sw::laser_weights w;
  CHECK(sw::weights_for_colour(0, 0, 0, w) == status::invalid_argument);
  CHECK(sw::weights_for_colour(-1, 1, 0, w) == status::invalid_argument);
  REQUIRE(sw::weights_for_colour(3, 1, 0, w) == status::ok);
  // w = l l_max / |l|^2 = (3, 1, 0) 3 / 10: w . l = l_max.
  CHECK(w.q8[0] == 230);
  CHECK(w.q8[1] == 77);
  CHECK(w.q8[2] == 0);
  REQUIRE(sw::weights_for_colour(1, 1, 1, w) == status::ok);
  CHECK((w.q8[0] == 85 && w.q8[1] == 85 && w.q8[2] == 85));
}

TEST_CASE("separation: BGR and planar input give the same result as RGB") {
  sim::rng r(1507);
  const scene sc = random_scene(r);
  const sw::keyframe_config cfg = fixed_config(6, sc);
  ring_storage<std::uint8_t, 6> s1(sc.w, sc.h), s2(sc.w, sc.h), s3(sc.w, sc.h);
  sw::keyframe_separator<std::uint8_t, 6, 256> a, b, c;
  REQUIRE(a.configure(cfg, sc.w, sc.h, 8, s1.buf) == status::ok);
  REQUIRE(b.configure(cfg, sc.w, sc.h, 8, s2.buf) == status::ok);
  REQUIRE(c.configure(cfg, sc.w, sc.h, 8, s3.buf) == status::ok);
  std::vector<kept<std::uint8_t>> ka, kb, kc;
  auto sa = [&](const sw::separated_frame<std::uint8_t>& f) { ka.push_back(keep(f)); };
  auto sb = [&](const sw::separated_frame<std::uint8_t>& f) { kb.push_back(keep(f)); };
  auto scb = [&](const sw::separated_frame<std::uint8_t>& f) { kc.push_back(keep(f)); };
  for (std::int32_t n = 0; n < 8; ++n) {
    const auto f = sc.frame<std::uint8_t>(n);
    std::vector<std::uint8_t> bgr(f.size()), planes(f.size());
    const std::size_t px = f.size() / 3;
    for (std::size_t i = 0; i < px; ++i)
      for (int ch = 0; ch < 3; ++ch) {
        bgr[3 * i + static_cast<std::size_t>(2 - ch)] = f[3 * i + static_cast<std::size_t>(ch)];
        planes[static_cast<std::size_t>(ch) * px + i] = f[3 * i + static_cast<std::size_t>(ch)];
      }
    REQUIRE(a.push(rgb_view<std::uint8_t>(f.data(), sc.w, sc.h, 3 * sc.w, 8), sa) == status::ok);
    REQUIRE(b.push(rgb_view<std::uint8_t>(bgr.data(), sc.w, sc.h, 3 * sc.w, 8, ridgeline::rgb_order::bgr), sb) ==
            status::ok);
    REQUIRE(c.push(ridgeline::planar_rgb_view<std::uint8_t>(planes.data(), planes.data() + px, planes.data() + 2 * px,
                                                            sc.w, sc.h, sc.w, 8),
                   scb) == status::ok);
  }
  REQUIRE(a.flush(sa) == status::ok);
  REQUIRE(b.flush(sb) == status::ok);
  REQUIRE(c.flush(scb) == status::ok);
  REQUIRE(ka.size() == kb.size());
  REQUIRE(ka.size() == kc.size());
  for (std::size_t i = 0; i < ka.size(); ++i) {
    CHECK(ka[i].laser == kb[i].laser);
    CHECK(ka[i].background == kb[i].background);
    CHECK(ka[i].laser == kc[i].laser);
    CHECK(ka[i].background == kc[i].background);
  }
}

TEST_CASE("separation: laser-off subtraction averages the neighbouring off frames") {
  sim::rng r(1508);
  for (int bits : {8, 16}) {
    scene sc = random_scene(r, bits);
    sw::laser_weights w;
    REQUIRE(sw::weights_for_colour(sc.colour[0], sc.colour[1], sc.colour[2], w) == status::ok);
    const std::size_t n = static_cast<std::size_t>(3 * sc.w * sc.h);
    std::vector<std::uint16_t> frames(3 * n), bgo(n), lo(n / 3);
    sw::laser_off_separator<std::uint16_t> sep;
    sw::albedo_normalisation off;
    off.enabled = false;
    REQUIRE(sep.configure(w, sc.w, sc.h, bits, {frames.data(), frames.size(), bgo.data(), bgo.size(), lo.data(), lo.size()},
                          off) == status::ok);
    // Exposures: off, on, off, on, on, off, on (flush). The off frames differ by a brightness
    // offset, so the average is visible.
    const bool on[7] = {false, true, false, true, true, false, true};
    std::vector<std::vector<std::uint16_t>> seen(7);
    std::vector<kept<std::uint16_t>> out;
    auto sink = [&](const sw::separated_frame<std::uint16_t>& f) { out.push_back(keep(f)); };
    for (int i = 0; i < 7; ++i) {
      seen[static_cast<std::size_t>(i)] = on[i] ? sc.frame<std::uint16_t>(i) : sc.frame<std::uint16_t>(i, nullptr, 0.0);
      if (!on[i])
        for (auto& v : seen[static_cast<std::size_t>(i)]) v = static_cast<std::uint16_t>(v + i);
      REQUIRE(sep.push(rgb_view<std::uint16_t>(seen[static_cast<std::size_t>(i)].data(), sc.w, sc.h, 3 * sc.w, bits),
                       on[i], sink) == status::ok);
    }
    REQUIRE(sep.flush(sink) == status::ok);
    REQUIRE(out.size() == 4);
    const int prev_off[4] = {0, 2, 2, 5}, next_off[4] = {2, -1, 5, -1};
    const int index[4] = {1, 3, 4, 6};
    CHECK(sep.counters().with_both_off == 2);
    CHECK(sep.counters().with_one_off == 2);
    const std::int32_t top = (1 << bits) - 1;
    std::int64_t bad = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      CHECK(out[k].frame == index[k]);
      const auto& f = seen[static_cast<std::size_t>(index[k])];
      const auto& a = seen[static_cast<std::size_t>(prev_off[k])];
      for (std::size_t i = 0; i < n; i += 3) {
        std::int32_t fv[3], bv[3];
        for (std::size_t c = 0; c < 3; ++c) {
          const std::int32_t av = a[i + c];
          bv[c] = next_off[k] < 0 ? av : (av + seen[static_cast<std::size_t>(next_off[k])][i + c] + 1) / 2;
          fv[c] = f[i + c];
          bad += out[k].background[i + c] == bv[c] ? 0 : 1;
        }
        bad += out[k].laser[i / 3] == expected_laser(fv, bv, w, top) ? 0 : 1;
      }
    }
    CHECK(bad == 0);
    // Nothing before any off frame: no laser.
    sw::laser_off_separator<std::uint16_t> s2;
    REQUIRE(s2.configure(w, sc.w, sc.h, bits, {frames.data(), frames.size(), bgo.data(), bgo.size(), lo.data(), lo.size()}) ==
            status::ok);
    out.clear();
    REQUIRE(s2.push(rgb_view<std::uint16_t>(seen[1].data(), sc.w, sc.h, 3 * sc.w, bits), true, sink) == status::ok);
    REQUIRE(s2.flush(sink) == status::ok);
    REQUIRE(out.size() == 1);
    CHECK(out[0].without == sc.h);
    for (auto v : out[0].laser) REQUIRE(v == 0);
  }
}

TEST_CASE("separation: spectral unmixing recovers the laser under two scene colours") {
  sim::rng r(1509);
  for (int trial = 0; trial < 6; ++trial) {
    const int bits = trial % 2 == 0 ? 8 : 16;
    const double top = (1 << bits) - 1;
    sw::unmix_setup s;
    // A red-ish laser; scene lights green-ish and blue-ish, drawn at random.
    s.laser[0] = 1.0;
    s.laser[1] = 0.2 * r.uniform01();
    s.laser[2] = 0.1 * r.uniform01();
    s.scene[0][0] = 0.1 * r.uniform01();
    s.scene[0][1] = 1.0;
    s.scene[0][2] = 0.3 * r.uniform01();
    s.scene[1][0] = 0.1 * r.uniform01();
    s.scene[1][1] = 0.3 * r.uniform01();
    s.scene[1][2] = 1.0;
    s.scene_count = 2;
    s.normalise = false;
    sw::spectral_unmixer<std::uint16_t> u;
    REQUIRE(u.configure(s) == status::ok);
    CHECK(u.noise_gain() >= 1.0);
    const std::int32_t w = 40, h = 10;
    std::vector<std::uint16_t> f(static_cast<std::size_t>(3 * w * h)), lo(static_cast<std::size_t>(w * h)),
        bo(static_cast<std::size_t>(3 * w * h));
    std::vector<double> truth(static_cast<std::size_t>(w * h));
    for (std::int32_t i = 0; i < w * h; ++i) {
      const double a = (i % 7 == 0) ? 0.5 * top * r.uniform01() : 0.0;
      const double b1 = 0.4 * top * r.uniform01(), b2 = 0.4 * top * r.uniform01();
      truth[static_cast<std::size_t>(i)] = a;
      for (int c = 0; c < 3; ++c) {
        const double v = a * s.laser[c] + b1 * s.scene[0][c] + b2 * s.scene[1][c];
        f[static_cast<std::size_t>(3 * i + c)] = static_cast<std::uint16_t>(std::lround(v > top ? top : v));
      }
    }
    REQUIRE(u.separate(rgb_view<std::uint16_t>(f.data(), w, h, 3 * w, bits),
                       {lo.data(), w, h, w, bits}, {bo.data(), w, h, 3 * w, bits}) == status::ok);
    if (bits == 8) {
      // The 8-bit path (32-bit sums) gives the 16-bit path's result on the same samples.
      sw::spectral_unmixer<std::uint8_t> u8;
      REQUIRE(u8.configure(s) == status::ok);
      std::vector<std::uint8_t> f8(f.begin(), f.end()), lo8(lo.size()), bo8(bo.size());
      REQUIRE(u8.separate(rgb_view<std::uint8_t>(f8.data(), w, h, 3 * w, 8), {lo8.data(), w, h, w, 8},
                          {bo8.data(), w, h, 3 * w, 8}) == status::ok);
      for (std::size_t i = 0; i < lo.size(); ++i) REQUIRE(lo8[i] == lo[i]);
      for (std::size_t i = 0; i < bo.size(); ++i) REQUIRE(bo8[i] == bo[i]);
    }
    // Rounding of the inputs (0.5 DN per channel) through the gain, plus the Q12 coefficients.
    const double tol = 0.5 * u.noise_gain() * std::sqrt(3.0) + top * 3.0 * u.noise_gain() / 4096.0 + 1.0;
    for (std::int32_t i = 0; i < w * h; ++i) {
      CHECK(std::fabs(lo[static_cast<std::size_t>(i)] - truth[static_cast<std::size_t>(i)]) <= tol);
      // The background has no laser left: the laser channel's background is the scene's part.
      const double scene_r = f[static_cast<std::size_t>(3 * i)] - truth[static_cast<std::size_t>(i)] * s.laser[0];
      CHECK(std::fabs(bo[static_cast<std::size_t>(3 * i)] - (scene_r < 0 ? 0 : scene_r)) <= tol + 1.0);
    }
  }
  // Ill-conditioned set-ups are rejected.
  sw::spectral_unmixer<std::uint8_t> u;
  sw::unmix_setup s;
  s.laser[0] = 0.5; s.laser[1] = 0.5; s.laser[2] = 0.0;  // in the span of the two scene colours
  s.scene[0][0] = 1; s.scene[0][1] = 0; s.scene[0][2] = 0;
  s.scene[1][0] = 0; s.scene[1][1] = 1; s.scene[1][2] = 0;
  CHECK(u.configure(s) == status::numeric_failure);
  s.laser[2] = 0.05;  // barely out of it: gain 20 > 8
  CHECK(u.configure(s) == status::numeric_failure);
  s.max_noise_gain = 30.0;
  CHECK(u.configure(s) == status::ok);
  s.scene[1][0] = 1; s.scene[1][1] = 0.01;  // nearly parallel scene colours
  CHECK(u.configure(s) == status::numeric_failure);
  s.scene_count = 3;
  CHECK(u.configure(s) == status::invalid_argument);
  s.scene_count = 0;
  s.laser[0] = 0; s.laser[1] = 0; s.laser[2] = 0;
  CHECK(u.configure(s) == status::invalid_argument);
  std::uint8_t px[3] = {0, 0, 0};
  sw::spectral_unmixer<std::uint8_t> fresh;
  CHECK(fresh.separate(rgb_view<std::uint8_t>(px, 1, 1, 3), {px, 1, 1, 1, 8}, {px, 1, 1, 3, 8}) == status::out_of_order);
}

}  // namespace ridgeline_test_sweep_separation

// Random scenes from the sweep simulator (sim/sweep_scene.hpp): the three modes against its
// truth. Not tuned on: the geometry, lights, laser and texture are drawn per seed.

namespace ridgeline_test_sweep_separation {
namespace {

struct sim_sweep {
  sim::sweep_scene s;
  std::vector<std::vector<std::uint8_t>> on, off;
  std::vector<std::vector<double>> truth;       // x per row, NaN where none
  std::vector<std::vector<std::int32_t>> peak;  // the noise-free laser's brightest value per row
};

sim_sweep render_sim(const sim::sweep_scene& s) {
  sim_sweep r;
  r.s = s;
  const std::size_t n = sim::sweep_pixels_needed(s);
  std::vector<sim::sweep_render_pixel> rp(n);
  std::vector<sim::sweep_truth_pixel> tp(n);
  const sim::sweep_static st{rp.data(), tp.data(), n};
  REQUIRE(sim::precompute_sweep(s, st) == status::ok);
  const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
  std::vector<std::uint8_t> clean_on(3 * n), clean_off(3 * n);
  for (std::int32_t f = 0; f < s.laser.frame_count; ++f) {
    std::vector<std::uint8_t> a(3 * n), b(3 * n);
    sim::sweep_frame_options o;
    REQUIRE(sim::render_sweep_frame(s, st, f, o, ridgeline::mutable_rgb_view<std::uint8_t>{a.data(), w, h, 3 * w, 8}) == status::ok);
    o.laser_on = false;
    REQUIRE(sim::render_sweep_frame(s, st, f, o, ridgeline::mutable_rgb_view<std::uint8_t>{b.data(), w, h, 3 * w, 8}) == status::ok);
    o.noise = false;
    REQUIRE(sim::render_sweep_frame(s, st, f, o, ridgeline::mutable_rgb_view<std::uint8_t>{clean_off.data(), w, h, 3 * w, 8}) ==
            status::ok);
    o.laser_on = true;
    REQUIRE(sim::render_sweep_frame(s, st, f, o, ridgeline::mutable_rgb_view<std::uint8_t>{clean_on.data(), w, h, 3 * w, 8}) ==
            status::ok);
    r.on.push_back(std::move(a));
    r.off.push_back(std::move(b));
    std::vector<sim::sweep_row_truth> t(static_cast<std::size_t>(h));
    REQUIRE(sim::sweep_truth_centres(s, st, f, t.data(), h) == status::ok);
    std::vector<double> x(static_cast<std::size_t>(h));
    std::vector<std::int32_t> pk(static_cast<std::size_t>(h), 0);
    for (std::int32_t y = 0; y < h; ++y) {
      x[static_cast<std::size_t>(y)] = t[static_cast<std::size_t>(y)].x_px;
      for (std::int32_t i = 3 * y * w; i < 3 * (y + 1) * w; ++i) {
        const std::int32_t d = static_cast<std::int32_t>(clean_on[static_cast<std::size_t>(i)]) - clean_off[static_cast<std::size_t>(i)];
        pk[static_cast<std::size_t>(y)] = std::max(pk[static_cast<std::size_t>(y)], d);
      }
    }
    r.truth.push_back(std::move(x));
    r.peak.push_back(std::move(pk));
  }
  return r;
}

struct sim_score {
  std::int32_t truth = 0, found = 0, outliers = 0, invented = 0;
  double se = 0.0;
  std::int32_t inliers = 0;
  void add(const sim_sweep& r, std::int32_t frame, const std::vector<stripe_point>& pts) {
    for (std::size_t y = 0; y < pts.size(); ++y) {
      const double t = r.truth[static_cast<std::size_t>(frame)][y];
      const bool has = std::isfinite(t), got = pts[y].valid();
      truth += has ? 1 : 0;
      // Nothing where the laser is absent: no truth and no laser light in the noise-free frames.
      if (!has && got && r.peak[static_cast<std::size_t>(frame)][y] < 2) ++invented;
      if (has && got) {
        ++found;
        const double e = pts[y].x.px() - t;
        if (std::fabs(e) > 1.0) {
          ++outliers;
        } else {
          se += e * e;
          ++inliers;
        }
      }
    }
  }
  void check(const char* mode) const {
    INFO(mode << ": truth " << truth << " found " << found << " outliers " << outliers << " invented " << invented
              << " rms " << std::sqrt(se / (inliers > 0 ? inliers : 1)));
    REQUIRE(truth > 100);
    CHECK(found >= truth * 95 / 100);
    CHECK(outliers <= found / 50);
    CHECK(std::sqrt(se / inliers) < 0.25);
    CHECK(invented == 0);
  }
};

sw::albedo_normalisation sim_normalisation(const sim::sweep_scene& s) {
  sw::albedo_normalisation a;
  for (int c = 0; c < 3; ++c) a.offset_dn[c] = static_cast<std::int32_t>(std::lround(s.lights.lights[c].backscatter_dn));
  return a;
}

}  // namespace

TEST_CASE("separation: random simulated sweeps, the three modes against the simulator's truth") {
  for (std::uint64_t seed : {151u, 152u, 153u}) {
    CAPTURE(seed);
    const sim::sweep_scene s = sim::random_sweep_scene(seed, 160, 120, 12);
    const std::int32_t w = s.camera.width_px, h = s.camera.height_px;
    sw::laser_weights wt;
    REQUIRE(sw::weights_for_colour(s.laser.gain[0], s.laser.gain[1], s.laser.gain[2], wt) == status::ok);
    frame_extractor<std::uint8_t, 256> ex;
    REQUIRE(ex.configure(sw::separated_extractor_config(ridgeline::stripe_axis::rows, 8)) == status::ok);
    std::vector<stripe_point> pts(static_cast<std::size_t>(h));
    const sim_sweep r = render_sim(s);
    {
      sw::keyframe_config cfg;
      cfg.weights = wt;
      cfg.thresholds.laser_channels = 1 | 2;
      cfg.normalisation = sim_normalisation(s);
      ring_storage<std::uint8_t, 8> st(w, h);
      sw::keyframe_separator<std::uint8_t, 8, 256> sep;
      REQUIRE(sep.configure(cfg, w, h, 8, st.buf) == status::ok);
      sim_score sc;
      auto sink = [&](const sw::separated_frame<std::uint8_t>& f) {
        REQUIRE(sw::extract_separated(ex, f, pts.data(), pts.size()) == status::ok);
        sc.add(r, f.frame, pts);
      };
      for (const auto& f : r.on) REQUIRE(sep.push(rgb_view<std::uint8_t>(f.data(), w, h, 3 * w, 8), sink) == status::ok);
      REQUIRE(sep.flush(sink) == status::ok);
      sc.check("keyframe");
    }
    {
      const std::size_t n3 = 3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
      std::vector<std::uint8_t> frames(3 * n3), bg(n3), lo(n3 / 3);
      sw::laser_off_separator<std::uint8_t> sep;
      REQUIRE(sep.configure(wt, w, h, 8, {frames.data(), frames.size(), bg.data(), bg.size(), lo.data(), lo.size()},
                            sim_normalisation(s)) == status::ok);
      sim_score sc;
      auto sink = [&](const sw::separated_frame<std::uint8_t>& f) {
        REQUIRE(sw::extract_separated(ex, f, pts.data(), pts.size()) == status::ok);
        sc.add(r, f.frame / 2, pts);
      };
      for (std::size_t i = 0; i < r.on.size(); ++i) {
        REQUIRE(sep.push(rgb_view<std::uint8_t>(r.off[i].data(), w, h, 3 * w, 8), false, sink) == status::ok);
        REQUIRE(sep.push(rgb_view<std::uint8_t>(r.on[i].data(), w, h, 3 * w, 8), true, sink) == status::ok);
      }
      REQUIRE(sep.flush(sink) == status::ok);
      CHECK(sep.counters().with_both_off == r.on.size() - 1);
      sc.check("laser-off");
    }
    {
      sim::sweep_scene su = s;
      sim::sweep_make_unmix(su);
      const sim_sweep ru = render_sim(su);
      sw::unmix_setup u;
      for (int c = 0; c < 3; ++c) {
        u.laser[c] = su.laser.gain[c];
        u.scene[0][c] = su.lights.crosstalk[c][1];
        u.scene[1][c] = su.lights.crosstalk[c][2];
        u.offset_dn[c] = static_cast<std::int32_t>(std::lround(su.lights.lights[c].backscatter_dn));
      }
      sw::spectral_unmixer<std::uint8_t> um;
      REQUIRE(um.configure(u) == status::ok);
      std::vector<std::uint8_t> bg(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h)),
          lo(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
      sim_score sc;
      for (std::size_t i = 0; i < ru.on.size(); ++i) {
        const ridgeline::mutable_image_view<std::uint8_t> lv{lo.data(), w, h, w, 8};
        REQUIRE(um.separate(rgb_view<std::uint8_t>(ru.on[i].data(), w, h, 3 * w, 8), lv,
                            ridgeline::mutable_rgb_view<std::uint8_t>{bg.data(), w, h, 3 * w, 8}) == status::ok);
        sw::separated_frame<std::uint8_t> f;
        f.laser = lv.view();
        REQUIRE(sw::extract_separated(ex, f, pts.data(), pts.size()) == status::ok);
        sc.add(ru, static_cast<std::int32_t>(i), pts);
      }
      sc.check("unmix");
    }
  }
}

}  // namespace ridgeline_test_sweep_separation
