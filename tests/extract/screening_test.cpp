#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "ridgeline/extract/screening.hpp"

using namespace ridgeline;

namespace {
stripe_point pt(double x_px) {
  stripe_point p;
  p.x = subpixel::from_q8(static_cast<std::int32_t>(std::lround(x_px * 256)));
  p.peak = 100;
  p.width_px = 6;
  p.source = point_source::measured;
  return p;
}
const stripe_point none{};

struct emitted {
  std::vector<stripe_point> points;
  std::vector<int> pushed_when_emitted;
};

// Feeds `in` through the stage, recording each emission and how many lines had been pushed then.
emitted screen(const std::vector<stripe_point>& in, extractor_config cfg = {}) {
  run_screen s;
  s.reset(cfg);
  emitted e;
  int pushed = 0;
  auto sink = [&](std::int32_t line, const stripe_point& p) {
    REQUIRE(line == static_cast<int>(e.points.size()));
    e.points.push_back(p);
    e.pushed_when_emitted.push_back(pushed);
  };
  for (const auto& p : in) {
    ++pushed;
    s.push(p, sink);
  }
  s.finish(sink);
  REQUIRE(e.points.size() == in.size());
  return e;
}
}  // namespace

TEST_CASE("screening: a short excursion is discarded and its gap repaired by equation 15") {
  std::vector<stripe_point> in;
  for (int y = 0; y < 20; ++y) in.push_back(pt(100 + 0.5 * y));
  for (int y = 8; y <= 10; ++y) in[static_cast<std::size_t>(y)] = pt(140);  // a glint chosen for 3 lines
  const emitted e = screen(in);
  for (int y = 0; y < 20; ++y) {
    CAPTURE(y);
    REQUIRE(e.points[static_cast<std::size_t>(y)].valid());
    CHECK(std::fabs(e.points[static_cast<std::size_t>(y)].x.px() - (100 + 0.5 * y)) < 1.0 / 256);
  }
  for (int y = 8; y <= 10; ++y) CHECK(e.points[static_cast<std::size_t>(y)].source == point_source::interpolated);
  CHECK(e.points[7].source == point_source::measured);
}

TEST_CASE("screening: equation 15 values between the gap's ends") {
  std::vector<stripe_point> in;
  for (int y = 0; y < 10; ++y) in.push_back(pt(50));
  in.push_back(none);
  in.push_back(none);
  in.push_back(none);
  for (int y = 13; y < 25; ++y) in.push_back(pt(52));
  const emitted e = screen(in);
  // P1 = (9, 50), P2 = (13, 52), N = 4: x_i = 50 + i/4 * 2.
  for (int i = 1; i <= 3; ++i) {
    const auto& p = e.points[static_cast<std::size_t>(9 + i)];
    CHECK(p.source == point_source::interpolated);
    CHECK(p.x.px() == doctest::Approx(50 + i * 0.5));
  }
}

TEST_CASE("screening: a gap longer than the threshold stays empty") {
  std::vector<stripe_point> in;
  for (int y = 0; y < 10; ++y) in.push_back(pt(50));
  for (int y = 0; y < 5; ++y) in.push_back(none);  // 5 > max_gap_lines 4
  for (int y = 0; y < 10; ++y) in.push_back(pt(50));
  const emitted e = screen(in);
  for (int y = 10; y < 15; ++y) CHECK_FALSE(e.points[static_cast<std::size_t>(y)].valid());
  for (int y : {0, 9, 15, 24}) CHECK(e.points[static_cast<std::size_t>(y)].source == point_source::measured);
}

TEST_CASE("screening: a real step in the surface is kept and not bridged") {
  std::vector<stripe_point> in;
  for (int y = 0; y < 10; ++y) in.push_back(pt(100));
  for (int y = 0; y < 10; ++y) in.push_back(pt(150));
  const emitted e = screen(in);
  for (int y = 0; y < 20; ++y) CHECK(e.points[static_cast<std::size_t>(y)].source == point_source::measured);
  CHECK(e.points[9].x.px() == 100);
  CHECK(e.points[10].x.px() == 150);
}

TEST_CASE("screening: short runs are discarded anywhere, including at the frame's ends") {
  std::vector<stripe_point> in;
  for (int y = 0; y < 3; ++y) in.push_back(pt(10));  // short run at the top
  for (int y = 0; y < 6; ++y) in.push_back(none);
  for (int y = 0; y < 8; ++y) in.push_back(pt(20));  // kept
  for (int y = 0; y < 6; ++y) in.push_back(none);
  for (int y = 0; y < 4; ++y) in.push_back(pt(30));  // short run at the end
  const emitted e = screen(in);
  for (int y = 0; y < 3; ++y) CHECK_FALSE(e.points[static_cast<std::size_t>(y)].valid());
  for (int y = 9; y < 17; ++y) CHECK(e.points[static_cast<std::size_t>(y)].valid());
  for (std::size_t y = in.size() - 4; y < in.size(); ++y) CHECK_FALSE(e.points[y].valid());
}

TEST_CASE("screening: every line is emitted exactly latency() lines after it was pushed") {
  extractor_config cfg;
  cfg.min_run_length_lines = 3;
  cfg.max_gap_lines = 2;
  std::vector<stripe_point> in;
  for (int y = 0; y < 30; ++y) in.push_back(y % 7 == 3 ? none : pt(100 + (y % 11 == 5 ? 40 : 0)));
  const emitted e = screen(in, cfg);
  const int latency = cfg.min_run_length_lines + cfg.max_gap_lines;
  for (int y = 0; y + latency < 30; ++y) CHECK(e.pushed_when_emitted[static_cast<std::size_t>(y)] == y + 1 + latency);
}

TEST_CASE("screening: min run 1 and gap 0 pass every point through") {
  extractor_config cfg;
  cfg.min_run_length_lines = 1;
  cfg.max_gap_lines = 0;
  std::vector<stripe_point> in{pt(1), none, pt(90), pt(3), none, none, pt(200)};
  const emitted e = screen(in, cfg);
  for (std::size_t i = 0; i < in.size(); ++i) {
    CHECK(e.points[i].valid() == in[i].valid());
    if (in[i].valid()) CHECK(e.points[i].x == in[i].x);
  }
}
