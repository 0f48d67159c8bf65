#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/reflection.hpp"

namespace ridgeline_test_reflection {

using namespace ridgeline;

// A frame whose stripe crosses the columns (axis cols): the ground line g(u) = 80 + 0.01 u;
// over columns [p0, p1) a part raises the stripe by `lift_px` (towards smaller v) and, being
// transparent, leaves a reflection of `share` of the stripe's peak on the ground line. Every
// profile is a Gaussian of sigma 1.5 px sampled at the pixel centres, on a background of 6 DN.
struct scene {
  std::int32_t width = 400, height = 120;
  std::int32_t p0 = 150, p1 = 250;
  double lift_px = 3.0, share = 0.4;
  double part_gain = 1.0;  // the part's stripe peak against the ground's (a dim, transparent part < 1)
  bool flip = false;  // v -> height - 1 - v: the ground line then has the smaller x
  double ground(std::int32_t u) const { return 80.0 + 0.01 * u; }
  double stripe(std::int32_t u) const { return ground(u) - (u >= p0 && u < p1 ? lift_px : 0.0); }
  double line_x(double v) const { return flip ? height - 1 - v : v; }  // v in line (column) coordinates
};

std::vector<std::uint8_t> render(const scene& s) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(s.width) * static_cast<std::size_t>(s.height));
  const double sig = 1.5;
  for (std::int32_t u = 0; u < s.width; ++u) {
    const bool part = u >= s.p0 && u < s.p1;
    const double m = s.line_x(s.stripe(u)), g = s.line_x(s.ground(u));
    for (std::int32_t v = 0; v < s.height; ++v) {
      double i = 6.0 + (part ? s.part_gain : 1.0) * 160.0 * std::exp(-(v - m) * (v - m) / (2 * sig * sig));
      if (part) i += s.share * 160.0 * std::exp(-(v - g) * (v - g) / (2 * sig * sig));
      px[static_cast<std::size_t>(v) * static_cast<std::size_t>(s.width) + static_cast<std::size_t>(u)] =
          static_cast<std::uint8_t>(std::lround(std::fmin(i, 255.0)));
    }
  }
  return px;
}

using record = region_record<region_record_full_samples>;

struct extracted {
  std::vector<std::uint8_t> px;
  std::vector<stripe_point> points;
  std::vector<record> regions;  // the chosen regions, recorded with extract()'s margin
  image_view<std::uint8_t> view{};
};

extracted extract(const scene& s, spot_policy policy = spot_policy::best,
                  std::int32_t margin = reflection_config{}.moment_margin_px) {
  extracted e;
  e.px = render(s);
  e.view = image_view<std::uint8_t>::create(e.px.data(), s.width, s.height, s.width, 8).value();
  static frame_extractor<std::uint8_t, 512> fx;
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  cfg.policy = policy;
  cfg.leading_end = s.flip ? line_end::high_x : line_end::low_x;  // the part raises the stripe towards it
  REQUIRE(fx.configure(cfg) == status::ok);
  e.points.resize(static_cast<std::size_t>(s.width));
  e.regions.resize(static_cast<std::size_t>(s.width));
  REQUIRE(fx.extract(e.view, e.points.data(), e.points.size(), e.regions.data(), e.regions.size(), margin) ==
          status::ok);
  return e;
}

void check_corrected(const scene& s, reflection_side side) {
  extracted e = extract(s);
  const std::vector<stripe_point> before = e.points;
  // Without the correction the reflection pulls the part's points towards the ground line.
  double worst_before = 0.0;
  // (A plain comparison, not std::fmax: g++ 12 for AArch64 crashes vectorising an fmax
  // reduction at -O3, an internal compiler error in vect_transform_reduction.)
  for (std::int32_t u = s.p0 + 5; u < s.p1 - 5; ++u) {
    const double e = std::fabs(before[static_cast<std::size_t>(u)].x.px() - s.line_x(s.stripe(u)));
    if (e > worst_before) worst_before = e;
  }
  CHECK(worst_before > 0.4);
  reflection_config rc;
  rc.side = side;
  reflection_stats st;
  REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st) == status::ok);
  CHECK(st.ground_found);
  CHECK(st.measured_points == static_cast<std::uint32_t>(s.width));
  CHECK(st.ground_points >= static_cast<std::uint32_t>(s.width - (s.p1 - s.p0) - 8));
  // sigma^2 of the sampled profile about its centre, less what the floor cuts off: near 1.5^2.
  CHECK(st.ground_spread_q8 / 256.0 == doctest::Approx(2.25).epsilon(0.15));
  CHECK(st.corrected_points >= static_cast<std::uint32_t>(s.p1 - s.p0 - 10));
  CHECK(st.corrected_points <= static_cast<std::uint32_t>(s.p1 - s.p0));
  double worst_after = 0.0;
  for (std::int32_t u = s.p0 + 5; u < s.p1 - 5; ++u) {
    const stripe_point& p = e.points[static_cast<std::size_t>(u)];
    CHECK(p.source == point_source::measured);
    const double e = std::fabs(p.x.px() - s.line_x(s.stripe(u)));
    if (e > worst_after) worst_after = e;
  }
  const std::string name = to_string(side);
  MESSAGE("reflection " << name << ": worst part error " << worst_before << " px before, " << worst_after
                        << " px after; spread " << st.ground_spread_q8 / 256.0 << " px^2");
  // Measured 0.11 px (from 0.67): what is left is the moments' finite window and floor.
  CHECK(worst_after < 0.15);
  // Ground points are not touched.
  for (std::int32_t u = 0; u < s.width; ++u)
    if (u < s.p0 - 3 || u >= s.p1 + 3) CHECK(e.points[static_cast<std::size_t>(u)].x.q8 == before[static_cast<std::size_t>(u)].x.q8);
}

TEST_CASE("reflection: a reflection merged into the part's region is taken out (after and before)") {
  scene s;
  check_corrected(s, reflection_side::after);
  s.flip = true;
  check_corrected(s, reflection_side::before);
}

TEST_CASE("reflection: a reflection brighter than the stripe: the fit recovers it, the moments cannot") {
  // Reflection peaks of 0.6 .. 1.4 of the stripe's at lifts of 2 .. 5 px (1.3 .. 3.3 sigma),
  // the top surface chosen by spot_policy::leading_edge: the moments are limited to a share of
  // the light of one half (they stop at C + D), the fit is not. Both sides, noise-free pixels
  // rounded to DN.
  for (double share : {0.6, 1.0, 1.4})
    for (double lift : {2.0, 2.75, 3.5, 5.0})
      for (bool flip : {false, true}) {
        scene s;
        s.share = share;
        s.lift_px = lift;
        s.flip = flip;
        const reflection_side side = flip ? reflection_side::before : reflection_side::after;
        double worst[2] = {0.0, 0.0};
        for (int method = 0; method < 2; ++method) {
          extracted e = extract(s, spot_policy::leading_edge);
          reflection_config rc;
          rc.side = side;
          rc.method = method == 0 ? reflection_method::fit : reflection_method::moments;
          reflection_stats st;
          REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st) == status::ok);
          INFO("measured " << st.measured_points << " ground " << st.ground_points);
          REQUIRE(st.ground_found);
          for (std::int32_t u = s.p0 + 5; u < s.p1 - 5; ++u) {
            const stripe_point& p = e.points[static_cast<std::size_t>(u)];
            REQUIRE(p.valid());
            const double err = std::fabs(p.x.px() - s.line_x(s.stripe(u)));
            if (err > worst[method]) worst[method] = err;
          }
        }
        MESSAGE("share " << share << ", lift " << lift << " px" << std::string(flip ? " (before)" : "") << ": worst " << worst[0]
                         << " px with the fit, " << worst[1] << " px with the moments");
        // Measured at most 0.14 px with the fit (0.26 px for a reflection 1.4 times the stripe
        // 1.3 sigma from it, where the pair is barely resolved); the moments 0.12 .. 0.60 px
        // from a share of 1.
        CHECK(worst[0] < (share > 1.0 && lift < 2.5 ? 0.3 : 0.15));
        // At 5 px the two are regions of their own: leading_edge takes the stripe, nothing is
        // left to correct (and the ground line is still found with a quarter of the line
        // raised that far).
        if (lift > 2.5 && lift < 4.0 && share >= 1.0) CHECK(worst[1] > 0.15);
      }
}

TEST_CASE("reflection: a faint reflection's tail next to a dim stripe's region: the fit takes it out") {
  // A dim part (its stripe at 0.4 .. 0.6 of the ground's) with a faint reflection (0.08 .. 0.15
  // of the ground's stripe) 3.5 .. 4.5 px (2.3 .. 3 sigma) from it: the gradient test's region
  // ends short of the ground line, but the widened span holds the reflection's tail, which
  // pulls the centre towards it. The fit (the reflection on the ground line, outside the
  // span or not) takes it out; the moments need the region to span the ground line and leave
  // it. Mean error over the part's points, both sides.
  double worst_fit = 0.0, least_gain = 1e9, valid_share = 1.0;
  int cases = 0;
  for (double gain : {0.4, 0.6})
    for (double share : {0.08, 0.15})
      for (double lift : {3.5, 4.5})
        for (bool flip : {false, true}) {
          scene s;
          s.part_gain = gain;
          s.share = share;
          s.lift_px = lift;
          s.flip = flip;
          double mean[3] = {0.0, 0.0, 0.0};  // before, fit, moments (towards the ground: > 0)
          for (int method = 0; method < 3; ++method) {
            extracted e = extract(s, spot_policy::leading_edge);
            if (method > 0) {
              reflection_config rc;
              rc.side = flip ? reflection_side::before : reflection_side::after;
              rc.method = method == 1 ? reflection_method::fit : reflection_method::moments;
              REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc) == status::ok);
            }
            int n = 0, valid = 0;
            for (std::int32_t u = s.p0 + 5; u < s.p1 - 5; ++u, ++n) {
              const stripe_point& p = e.points[static_cast<std::size_t>(u)];
              if (!p.valid()) continue;
              ++valid;
              mean[method] += (p.x.px() - s.line_x(s.stripe(u))) * (flip ? -1.0 : 1.0);
            }
            REQUIRE(valid > 0);
            if (method == 0) valid_share = std::fmin(valid_share, static_cast<double>(valid) / n);
            mean[method] /= valid;
          }
          MESSAGE("gain " << gain << ", share " << share << ", lift " << lift << std::string(flip ? " (before)" : "") << ": mean error "
                          << mean[0] << " px before, " << mean[1] << " px with the fit, " << mean[2] << " with the moments");
          worst_fit = std::fmax(worst_fit, std::fabs(mean[1]));
          least_gain = std::fmin(least_gain, std::fabs(mean[0]) - std::fabs(mean[1]));
          ++cases;
        }
  MESSAGE("worst mean error with the fit " << worst_fit << " px; least gain " << least_gain << " px; fewest points "
                                           << 100.0 * valid_share << " % of the part's lines");
  CHECK(cases == 16);
  // Measured: 0.0001 .. 0.0026 px, and 0.030 px for the dimmest stripe with the brightest
  // reflection at 3.5 px, where the extractor gives a point in 37 % of the part's lines only
  // (before any correction: a reflection region that bright beside a stripe that dim); without
  // the fit of the tail, 0.034 .. 0.24 px.
  CHECK(worst_fit < 0.04);
  CHECK(least_gain > 0.03);
  CHECK(valid_share > 0.3);
}

TEST_CASE("reflection: points whose region does not reach the ground line, and side none, are left alone") {
  scene s;
  s.lift_px = 9.0;  // the reflection is a region of its own, which the extractor does not pick
  extracted e = extract(s);
  const std::vector<stripe_point> before = e.points;
  for (std::int32_t u = s.p0 + 2; u < s.p1 - 2; ++u)
    CHECK(std::fabs(before[static_cast<std::size_t>(u)].x.px() - s.stripe(u)) < 0.05);
  reflection_config rc;
  rc.side = reflection_side::after;
  reflection_stats st;
  REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st) == status::ok);
  CHECK(st.ground_found);
  CHECK(st.corrected_points == 0);
  for (std::size_t u = 0; u < e.points.size(); ++u) CHECK(e.points[u].x.q8 == before[u].x.q8);
  // The wrong side: the part lies on the side where no reflection is expected, nothing moves.
  s.lift_px = 3.0;
  e = extract(s);
  const std::vector<stripe_point> b2 = e.points;
  rc.side = reflection_side::before;
  REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st) == status::ok);
  CHECK(st.corrected_points == 0);
  rc.side = reflection_side::none;
  REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st) == status::ok);
  CHECK(st.corrected_points == 0);
  for (std::size_t u = 0; u < e.points.size(); ++u) CHECK(e.points[u].x.q8 == b2[u].x.q8);
}

TEST_CASE("reflection: no ground line, bad arguments") {
  scene s;
  s.p0 = 0;
  s.p1 = 400;  // the part fills the frame
  s.share = 0.0;
  extracted e = extract(s);
  const std::vector<stripe_point> before = e.points;
  reflection_config rc;
  rc.side = reflection_side::after;
  rc.min_ground_points = 500;  // more points than the frame has lines: no ground line
  reflection_stats st;
  REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st) == status::ok);
  CHECK_FALSE(st.ground_found);
  CHECK(st.corrected_points == 0);
  for (std::size_t u = 0; u < e.points.size(); ++u) CHECK(e.points[u].x.q8 == before[u].x.q8);
  rc = reflection_config{};
  rc.side = reflection_side::after;
  CHECK(correct_reflection(e.points.data(), e.regions.data(), 0, rc, &st) == status::invalid_argument);
  CHECK(correct_reflection(static_cast<stripe_point*>(nullptr), e.regions.data(), e.points.size(), rc, &st) ==
        status::invalid_argument);
  CHECK(correct_reflection(e.points.data(), static_cast<const record*>(nullptr), e.points.size(), rc, &st) ==
        status::invalid_argument);
  {  // records made with another margin than the configuration's
    reflection_config m = rc;
    m.moment_margin_px = 3;
    CHECK(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), m, &st) == status::invalid_argument);
  }
  for (auto bad : {&reflection_config::ground_tolerance_q8, &reflection_config::min_offset_q8,
                   &reflection_config::max_bridge_lines, &reflection_config::min_ground_points}) {
    reflection_config b = rc;
    b.*bad = 0;
    CHECK(validate(b) == status::invalid_argument);
    CHECK(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), b, &st) ==
          status::invalid_argument);
  }
  reflection_config b = rc;
  b.moment_margin_px = 9;
  CHECK(validate(b) == status::invalid_argument);
  b = rc;
  b.slope_factor_permille = 999;
  CHECK(validate(b) == status::invalid_argument);
  b = rc;
  b.max_slope_q8 = -1;
  CHECK(validate(b) == status::invalid_argument);
  CHECK(validate(rc) == status::ok);
}

// The same frame through column_stream_extractor, rows pushed one by one: the points it emits
// and the records it hands over at finish(). With `from_frame` a stream that keeps no records
// makes them at finish() from the frame (scan_volume's way); without, a recording stream keeps
// one per candidate as its rows arrive.
void stream(const extracted& e, const scene& s, spot_policy policy, std::int32_t margin, std::vector<stripe_point>& points,
            std::vector<record>& regions, bool from_frame) {
  static column_stream_extractor<std::uint8_t, 400, 8, 64, record> recording;  // 64 rows: margin 8 needs 40
  static column_stream_extractor<std::uint8_t, 400, 8> plain;
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  cfg.policy = policy;
  cfg.leading_end = s.flip ? line_end::high_x : line_end::low_x;
  points.assign(static_cast<std::size_t>(s.width), stripe_point{});
  regions.assign(static_cast<std::size_t>(s.width), record{});
  auto sink = [&](std::int32_t c, const stripe_point& p) { points[static_cast<std::size_t>(c)] = p; };
  auto push = [&](auto& cs) {
    REQUIRE(cs.begin(s.width, 8) == status::ok);
    for (std::int32_t y = 0; y < s.height; ++y) REQUIRE(cs.push_row(e.view.row(y)) == status::ok);
  };
  if (from_frame) {
    REQUIRE(plain.configure(cfg) == status::ok);
    push(plain);
    REQUIRE(plain.finish(sink, e.view, regions.data(), regions.size(), margin) == status::ok);
  } else {
    REQUIRE(recording.configure(cfg) == status::ok);
    REQUIRE(recording.record_margin(margin) == status::ok);
    push(recording);
    REQUIRE(recording.finish(sink, regions.data(), regions.size()) == status::ok);
  }
}

TEST_CASE("reflection: the column stream records what frame_extractor records, and both correct alike") {
  // Shares below and above the fit's threshold (moments and fit), both sides, both policies,
  // margins 0, 2 and 8 (8 reads 9 rows past a region: its records wait for rows to arrive).
  std::size_t corrected = 0, fitted_share = 0;
  for (double share : {0.3, 1.0})
    for (bool flip : {false, true})
      for (spot_policy policy : {spot_policy::best, spot_policy::leading_edge})
        for (std::int32_t margin : {0, 2, 8}) {
          scene s;
          s.share = share;
          s.flip = flip;
          s.lift_px = 2.5;
          extracted e = extract(s, policy, margin);
          std::vector<stripe_point> sp, fp;
          std::vector<record> sr, fr;
          stream(e, s, policy, margin, sp, sr, false);
          stream(e, s, policy, margin, fp, fr, true);
          std::size_t valid = 0;
          for (std::size_t u = 0; u < sp.size(); ++u) {
            INFO("column " << u << " margin " << margin);
            REQUIRE(sp[u].source == e.points[u].source);
            REQUIRE(sp[u].x.q8 == e.points[u].x.q8);
            REQUIRE(fp[u].source == e.points[u].source);
            REQUIRE(fp[u].x.q8 == e.points[u].x.q8);
            const record& a = e.regions[u];
            for (const record* bp : {&sr[u], &fr[u]}) {  // the recording stream's, the frame's
              const record& b = *bp;
              REQUIRE(a.valid() == b.valid());
              CHECK(a.first_px == b.first_px);
              CHECK(a.width_px == b.width_px);
              CHECK(a.span_first_px == b.span_first_px);
              CHECK(a.span_px == b.span_px);
              CHECK(a.margin_px == b.margin_px);
              CHECK(a.floor_dn == b.floor_dn);
              CHECK(a.samples_px == b.samples_px);
              CHECK(a.centre_q8 == b.centre_q8);
              CHECK(a.spread_q8 == b.spread_q8);
              for (std::size_t k = 0; k < a.samples_px; ++k) CHECK(a.samples[k] == b.samples[k]);
            }
            valid += a.valid() ? 1 : 0;
            // The record is the point's region, widened as asked.
            if (a.valid()) {
              CHECK(a.width_px == e.points[u].width_px);
              CHECK(a.span_px == a.width_px + 2 * margin);  // no region near the column's ends
            }
          }
          CHECK(valid == static_cast<std::size_t>(s.width));  // a stripe on every column
          reflection_config rc;
          rc.side = flip ? reflection_side::before : reflection_side::after;
          rc.moment_margin_px = margin;
          reflection_stats st_frame, st_stream;
          REQUIRE(correct_reflection(e.points.data(), e.regions.data(), e.points.size(), rc, &st_frame) == status::ok);
          REQUIRE(correct_reflection(sp.data(), sr.data(), sp.size(), rc, &st_stream) == status::ok);
          CHECK(st_frame.corrected_points == st_stream.corrected_points);
          CHECK(st_frame.ground_spread_q8 == st_stream.ground_spread_q8);
          for (std::size_t u = 0; u < sp.size(); ++u) CHECK(sp[u].x.q8 == e.points[u].x.q8);
          corrected += st_frame.corrected_points;
          if (share > 0.5) fitted_share += st_frame.corrected_points;
        }
  // The comparison is of corrected points, moments and fit alike.
  CHECK(corrected > 1000);
  CHECK(fitted_share > 500);
}

TEST_CASE("reflection: the column stream's records from a frame: errors are values, and the frame stays open") {
  scene s;
  extracted e = extract(s, spot_policy::best, 2);
  static column_stream_extractor<std::uint8_t, 400, 8> cs;
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  REQUIRE(cs.configure(cfg) == status::ok);
  std::vector<record> regions(static_cast<std::size_t>(s.width));
  std::vector<stripe_point> points(static_cast<std::size_t>(s.width));
  auto sink = [&](std::int32_t c, const stripe_point& p) { points[static_cast<std::size_t>(c)] = p; };
  CHECK(cs.finish(sink, e.view, regions.data(), regions.size(), 2) == status::out_of_order);  // no begin()
  REQUIRE(cs.begin(s.width, 8) == status::ok);
  for (std::int32_t y = 0; y < s.height; ++y) REQUIRE(cs.push_row(e.view.row(y)) == status::ok);
  const image_view<std::uint8_t> shorter{e.view.data(), s.width, s.height - 1, e.view.stride_px(), 8};
  const image_view<std::uint8_t> narrower{e.view.data(), s.width - 1, s.height, e.view.stride_px(), 8};
  CHECK(cs.finish(sink, e.view, static_cast<record*>(nullptr), regions.size(), 2) == status::invalid_argument);
  CHECK(cs.finish(sink, e.view, regions.data(), regions.size() - 1, 2) == status::invalid_argument);
  CHECK(cs.finish(sink, shorter, regions.data(), regions.size(), 2) == status::invalid_argument);
  CHECK(cs.finish(sink, narrower, regions.data(), regions.size(), 2) == status::invalid_argument);
  CHECK(cs.finish(sink, e.view, regions.data(), regions.size(), -1) == status::invalid_argument);
  CHECK(cs.finish(sink, e.view, regions.data(), regions.size(), max_region_margin_px + 1) == status::invalid_argument);
  // Still open: the same call with good arguments gives frame_extractor's records.
  REQUIRE(cs.finish(sink, e.view, regions.data(), regions.size(), 2) == status::ok);
  for (std::size_t u = 0; u < regions.size(); ++u) {
    CHECK(points[u].x.q8 == e.points[u].x.q8);
    CHECK(regions[u].valid() == e.regions[u].valid());
    CHECK(regions[u].centre_q8 == e.regions[u].centre_q8);
    CHECK(regions[u].spread_q8 == e.regions[u].spread_q8);
  }
  CHECK(cs.finish(sink, e.view, regions.data(), regions.size(), 2) == status::out_of_order);  // closed now
}

TEST_CASE("reflection: records without pixels: the moments still correct, the fit leaves the point alone") {
  scene s;
  s.share = 1.0;
  s.lift_px = 3.0;
  extracted e = extract(s, spot_policy::leading_edge);
  std::vector<region_record<0>> bare(e.regions.size());
  static frame_extractor<std::uint8_t, 512> fx;
  extractor_config cfg;
  cfg.axis = stripe_axis::cols;
  cfg.policy = spot_policy::leading_edge;
  REQUIRE(fx.configure(cfg) == status::ok);
  std::vector<stripe_point> pts(e.points.size());
  REQUIRE(fx.extract(e.view, pts.data(), pts.size(), bare.data(), bare.size(), 2) == status::ok);
  for (std::size_t u = 0; u < bare.size(); ++u) {
    CHECK(bare[u].samples_px == 0);
    CHECK(bare[u].centre_q8 == e.regions[u].centre_q8);
    CHECK(bare[u].spread_q8 == e.regions[u].spread_q8);
  }
  reflection_config rc;
  rc.side = reflection_side::after;
  reflection_stats full, none;
  std::vector<stripe_point> pts_full = e.points;
  REQUIRE(correct_reflection(pts_full.data(), e.regions.data(), pts_full.size(), rc, &full) == status::ok);
  REQUIRE(correct_reflection(pts.data(), bare.data(), pts.size(), rc, &none) == status::ok);
  CHECK(full.unfitted_points == 0);
  CHECK(none.unfitted_points > 50);  // a reflection as bright as the stripe: the fit's range
  CHECK(none.corrected_points + none.unfitted_points <= full.corrected_points + 2);
  rc.method = reflection_method::moments;
  std::vector<stripe_point> m_full = e.points, m_bare = e.points;
  REQUIRE(correct_reflection(m_full.data(), e.regions.data(), m_full.size(), rc, &full) == status::ok);
  REQUIRE(correct_reflection(m_bare.data(), bare.data(), m_bare.size(), rc, &none) == status::ok);
  CHECK(full.corrected_points == none.corrected_points);
  CHECK(full.corrected_points > 50);
  for (std::size_t u = 0; u < m_full.size(); ++u) CHECK(m_full[u].x.q8 == m_bare[u].x.q8);
}

TEST_CASE("reflection: side names read back as to_string writes them") {
  for (reflection_side side : {reflection_side::none, reflection_side::after, reflection_side::before}) {
    reflection_side got = side == reflection_side::none ? reflection_side::after : reflection_side::none;
    CHECK(reflection_side_from_string(to_string(side), got));
    CHECK(got == side);
  }
  reflection_side kept = reflection_side::after;
  for (const char* bad : {"", "aft", "afterwards", "After", "below"}) CHECK_FALSE(reflection_side_from_string(bad, kept));
  CHECK_FALSE(reflection_side_from_string(nullptr, kept));
  CHECK(kept == reflection_side::after);
}

}  // namespace ridgeline_test_reflection
