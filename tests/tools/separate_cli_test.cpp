// `ridgeline separate`, run as a child process on frame folders written here: a static random
// texture with a line moving across it (drawn at random), its centres and the restored
// background checked against the truth computed here; the three modes; --axis cols; bad inputs
// exit 1 naming the file.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/sim/rng.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;
namespace io = ridgeline::io;
using tool_test::run_result;
using tool_test::run_tool;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) v.push_back(line);
  return v;
}

// A sweep: texture plus a line added to it (not scaled by the texture: the laser-off and unmix
// checks run with --normalise off, which is exact for this model) (vertical; transposed with `cols`), laser colour (1, 0.4, 0.1).
struct sweep_frames {
  std::int32_t w = 120, h = 48;
  int bits = 8;
  bool cols = false;  // the line runs along the rows (horizontal), moving down
  double x0 = 12.0, step = 9.0, slope = 0.15, sigma = 1.2, amp = 400.0;
  std::vector<std::int32_t> bg;
  double colour[3] = {1.0, 0.4, 0.1};

  void init(ridgeline::sim::rng& r) {
    bg.resize(static_cast<std::size_t>(3 * w * h));
    const double top = (1 << bits) - 1;
    for (auto& v : bg) v = static_cast<std::int32_t>((0.15 + 0.3 * r.uniform01()) * top);
    amp = top * (1.3 + 0.3 * r.uniform01());
    x0 = 10.0 + 3.0 * r.uniform01();
    step = 8.0 + 3.0 * r.uniform01();
    slope = 0.3 * r.uniform01() - 0.1;
  }
  std::int32_t lines() const { return cols ? w : h; }
  std::int32_t across() const { return cols ? h : w; }
  double centre(std::int32_t n, std::int32_t line) const { return x0 + step * n + slope * line; }
  std::int32_t frames() const {
    std::int32_t n = 0;
    while (x0 + step * n + (slope > 0 ? slope * lines() : 0.0) < across() - 8.0) ++n;
    return n;
  }
  double line_value(std::int32_t n, std::int32_t x, std::int32_t y, bool laser_on = true) const {
    if (!laser_on) return 0.0;
    const std::int32_t line = cols ? x : y, pos = cols ? y : x;
    const double c = centre(n, line), s = sigma * std::sqrt(2.0);
    return amp * 0.5 * (std::erf((pos + 0.5 - c) / s) - std::erf((pos - 0.5 - c) / s));
  }
  std::vector<std::uint16_t> frame(std::int32_t n, bool laser_on = true) const {
    std::vector<std::uint16_t> f(static_cast<std::size_t>(3 * w * h));
    const double top = (1 << bits) - 1;
    for (std::int32_t y = 0; y < h; ++y)
      for (std::int32_t x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) {
          const std::size_t i = static_cast<std::size_t>(3 * (y * w + x) + c);
          const double v = bg[i] + std::lround(line_value(n, x, y, laser_on) * colour[c]);
          f[i] = static_cast<std::uint16_t>(v > top ? top : v);
        }
    return f;
  }
  void write(const fs::path& dir, std::int32_t file_number, const std::vector<std::uint16_t>& f) const {
    const std::string p = (dir / ("frame_" + std::to_string(file_number) + ".ppm")).string();
    if (bits <= 8) {
      std::vector<std::uint8_t> b(f.begin(), f.end());
      REQUIRE(io::write_ppm_file(p, ridgeline::rgb_view<std::uint8_t>(b.data(), w, h, 3 * w, 8)).ok());
    } else {
      REQUIRE(io::write_ppm_file(p, ridgeline::rgb_view<std::uint16_t>(f.data(), w, h, 3 * w, bits)).ok());
    }
  }
};

// Parses the CSV: (frame, line) -> x (NaN when empty). Checks the header and the shape.
std::vector<std::vector<double>> parse_csv(const std::string& out, std::int32_t frames, std::int32_t lines,
                                           const std::vector<std::int32_t>& numbers) {
  const std::vector<std::string> l = lines_of(out);
  REQUIRE(!l.empty());
  CHECK(l[0] == "frame,row,x");
  REQUIRE(static_cast<std::int32_t>(l.size()) == 1 + frames * lines);
  std::vector<std::vector<double>> x(static_cast<std::size_t>(frames),
                                     std::vector<double>(static_cast<std::size_t>(lines), NAN));
  for (std::size_t k = 1; k < l.size(); ++k) {
    const std::size_t a = l[k].find(','), b = l[k].find(',', a + 1);
    REQUIRE(b != std::string::npos);
    const std::int32_t f = std::atoi(l[k].substr(0, a).c_str());
    const std::int32_t row = std::atoi(l[k].substr(a + 1, b - a - 1).c_str());
    const std::int32_t idx = static_cast<std::int32_t>((k - 1) / static_cast<std::size_t>(lines));
    CHECK(f == numbers[static_cast<std::size_t>(idx)]);
    CHECK(row == static_cast<std::int32_t>((k - 1) % static_cast<std::size_t>(lines)));
    const std::string v = l[k].substr(b + 1);
    if (!v.empty()) x[static_cast<std::size_t>(idx)][static_cast<std::size_t>(row)] = std::atof(v.c_str());
  }
  return x;
}

}  // namespace

TEST_CASE("separate: centres, laser and background files of a keyframe sweep (rows and cols, 8 and 16 bit)") {
  ridgeline::sim::rng r(1521);
  for (int variant = 0; variant < 3; ++variant) {
    sweep_frames s;
    s.cols = variant == 1;
    if (s.cols) {
      s.w = 48;
      s.h = 120;
    }
    s.bits = variant == 2 ? 12 : 8;
    s.init(r);
    const fs::path dir = tool_test::fresh_dir("separate_in_" + std::to_string(variant));
    const fs::path out = tool_test::fresh_dir("separate_out_" + std::to_string(variant));
    const std::int32_t n = s.frames();
    REQUIRE(n >= 5);
    std::vector<std::int32_t> numbers;
    for (std::int32_t i = 0; i < n; ++i) {
      s.write(dir, 3 * i + 1, s.frame(i));  // numbers 1, 4, 7, ...: taken in order
      numbers.push_back(3 * i + 1);
    }
    std::vector<std::string> args = {"separate", "--frames", dir.string(), "--out", out.string(), "--laser", "1,0.4,0.1"};
    if (s.cols) {
      args.push_back("--axis");
      args.push_back("cols");
    }
    const run_result rr = run_tool(args);
    INFO(rr.err);
    REQUIRE(rr.status == 0);
    const auto x = parse_csv(rr.out, n, s.lines(), numbers);
    double se = 0;
    std::int32_t found = 0, truth = 0;
    for (std::int32_t f = 0; f < n; ++f)
      for (std::int32_t line = 0; line < s.lines(); ++line) {
        ++truth;
        const double v = x[static_cast<std::size_t>(f)][static_cast<std::size_t>(line)];
        if (std::isnan(v)) continue;
        ++found;
        const double e = v - s.centre(f, line);
        se += e * e;
      }
    CHECK(found >= truth * 97 / 100);
    CHECK(std::sqrt(se / found) < 0.12);
    // The files: the background of an inner frame is the true background (its neighbours are
    // clean), the laser image is zero far from the line.
    const std::int32_t mid = n / 2;
    const io::ppm_read_result b = io::read_ppm_file((out / ("background_" + std::to_string(numbers[mid]) + ".ppm")).string());
    REQUIRE(b.ok());
    CHECK(b.image.width_px == s.w);
    CHECK(b.image.bit_depth == s.bits);
    for (std::size_t i = 0; i < s.bg.size(); ++i) {
      const std::int32_t v = b.image.wide() ? b.image.samples16[i] : b.image.samples8[i];
      REQUIRE(v == s.bg[i]);
    }
    const io::pgm_read_result l = io::read_pgm_file((out / ("laser_" + std::to_string(numbers[mid]) + ".pgm")).string());
    REQUIRE(l.ok());
    CHECK(l.image.width_px == s.w);
    CHECK(l.image.height_px == s.h);
    for (std::int32_t y = 0; y < s.h; ++y)
      for (std::int32_t xx = 0; xx < s.w; ++xx) {
        const std::int32_t line = s.cols ? xx : y, pos = s.cols ? y : xx;
        if (std::fabs(pos - s.centre(mid, line)) > 8.0) {
          const std::size_t i = static_cast<std::size_t>(y * s.w + xx);
          REQUIRE((l.image.wide() ? l.image.pixels16[i] : l.image.pixels8[i]) == 0);
        }
      }
  }
}

TEST_CASE("separate: laser-off and unmix modes") {
  ridgeline::sim::rng r(1522);
  sweep_frames s;
  s.init(r);
  const std::int32_t n = s.frames();
  // Laser-off: even file numbers are the laser-off exposures (the scene alone).
  {
    const fs::path dir = tool_test::fresh_dir("separate_off_in");
    const fs::path out = tool_test::fresh_dir("separate_off_out");
    std::vector<std::int32_t> numbers;
    for (std::int32_t i = 0; i < n; ++i) {
      s.write(dir, 2 * i, s.frame(i, false));
      s.write(dir, 2 * i + 1, s.frame(i));
      numbers.push_back(2 * i + 1);
    }
    const run_result rr =
        run_tool({"separate", "--frames", dir.string(), "--out", out.string(), "--mode", "laser-off", "--laser", "1,0.4,0.1",
                  "--normalise", "off"});
    INFO(rr.err);
    REQUIRE(rr.status == 0);
    const auto x = parse_csv(rr.out, n, s.lines(), numbers);
    std::int32_t found = 0;
    for (std::int32_t f = 0; f < n; ++f)
      for (std::int32_t line = 0; line < s.lines(); ++line) {
        const double v = x[static_cast<std::size_t>(f)][static_cast<std::size_t>(line)];
        if (std::isnan(v)) continue;
        ++found;
        CHECK(std::fabs(v - s.centre(f, line)) < 0.25);
      }
    CHECK(found >= n * s.lines() * 97 / 100);
    CHECK(fs::exists(out / "laser_1.pgm"));
    CHECK(!fs::exists(out / "laser_0.pgm"));
  }
  // Unmix: a scene lit in green and blue only, a red laser.
  {
    sweep_frames u = s;
    for (std::size_t i = 0; i < u.bg.size(); i += 3) u.bg[i] = 0;
    u.colour[1] = 0.0;
    u.colour[2] = 0.0;
    const fs::path dir = tool_test::fresh_dir("separate_unmix_in");
    const fs::path out = tool_test::fresh_dir("separate_unmix_out");
    std::vector<std::int32_t> numbers;
    for (std::int32_t i = 0; i < n; ++i) {
      u.write(dir, i, u.frame(i));
      numbers.push_back(i);
    }
    const run_result rr = run_tool({"separate", "--frames", dir.string(), "--out", out.string(), "--mode", "unmix",
                                    "--laser", "1,0,0", "--scene", "0,1,0", "--scene", "0,0,1", "--normalise", "off"});
    INFO(rr.err);
    REQUIRE(rr.status == 0);
    const auto x = parse_csv(rr.out, n, u.lines(), numbers);
    std::int32_t found = 0;
    for (std::int32_t f = 0; f < n; ++f)
      for (std::int32_t line = 0; line < u.lines(); ++line) {
        const double v = x[static_cast<std::size_t>(f)][static_cast<std::size_t>(line)];
        if (std::isnan(v)) continue;
        ++found;
        CHECK(std::fabs(v - u.centre(f, line)) < 0.25);
      }
    CHECK(found >= n * u.lines() * 97 / 100);
    // An ill-conditioned set-up: the laser's colour in the span of the scene's.
    const run_result bad = run_tool({"separate", "--frames", dir.string(), "--out", out.string(), "--mode", "unmix",
                                     "--laser", "0,1,1", "--scene", "0,1,0", "--scene", "0,0,1"});
    CHECK(bad.status == 1);
    CHECK(bad.err.find("ill-conditioned") != std::string::npos);
  }
}

TEST_CASE("separate: bad input exits 1 naming the file") {
  ridgeline::sim::rng r(1523);
  sweep_frames s;
  s.w = 40;
  s.h = 12;
  s.init(r);
  const fs::path out = tool_test::fresh_dir("separate_bad_out");
  {
    const fs::path dir = tool_test::fresh_dir("separate_empty");
    const run_result rr = run_tool({"separate", "--frames", dir.string(), "--out", out.string()});
    CHECK(rr.status == 1);
    CHECK(rr.err.find(dir.string()) != std::string::npos);
    CHECK(rr.err.find("no frame") != std::string::npos);
  }
  {
    const fs::path dir = tool_test::fresh_dir("separate_sizes");
    s.write(dir, 0, s.frame(0));
    s.write(dir, 1, s.frame(1));
    sweep_frames t = s;
    t.w = 41;
    t.bg.resize(static_cast<std::size_t>(3 * t.w * t.h), 50);
    t.write(dir, 2, t.frame(2));
    const run_result rr = run_tool({"separate", "--frames", dir.string(), "--out", out.string()});
    CHECK(rr.status == 1);
    CHECK(rr.err.find("frame_2.ppm") != std::string::npos);
    CHECK(rr.err.find("size") != std::string::npos);
  }
  {
    const fs::path dir = tool_test::fresh_dir("separate_depths");
    s.write(dir, 0, s.frame(0));
    sweep_frames t = s;
    t.bits = 12;
    t.write(dir, 1, t.frame(1));
    const run_result rr = run_tool({"separate", "--frames", dir.string(), "--out", out.string()});
    CHECK(rr.status == 1);
    CHECK(rr.err.find("frame_1.ppm") != std::string::npos);
    CHECK(rr.err.find("maxval") != std::string::npos);
  }
  {
    const fs::path dir = tool_test::fresh_dir("separate_corrupt");
    s.write(dir, 0, s.frame(0));
    tool_test::write_file(dir / "frame_1.ppm", std::string("P6\n40 12\n255\nshort"));
    const run_result rr = run_tool({"separate", "--frames", dir.string(), "--out", out.string()});
    CHECK(rr.status == 1);
    CHECK(rr.err.find("frame_1.ppm") != std::string::npos);
    CHECK(rr.err.find("truncated") != std::string::npos);
  }
  {
    const run_result rr = run_tool({"separate", "--frames", "/nonexistent/separate", "--out", out.string()});
    CHECK(rr.status == 1);
    CHECK(rr.err.find("/nonexistent/separate") != std::string::npos);
  }
  CHECK(run_tool({"separate", "--out", out.string()}).status == 2);
  CHECK(run_tool({"separate", "--frames", "x", "--out", out.string(), "--axis", "diagonal"}).status == 2);
  CHECK(run_tool({"separate", "--frames", "x", "--out", out.string(), "--ring", "2"}).status == 2);
  CHECK(run_tool({"separate", "--frames", "x", "--out", out.string(), "--laser", "0,0,0"}).status == 2);
  const run_result help = run_tool({"help", "separate"});
  CHECK(help.status == 0);
  CHECK(help.out.find("--frames DIR --out OUTDIR") != std::string::npos);
}
