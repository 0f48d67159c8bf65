// The laser planes file (io/laser_planes_file.hpp): random planes round-trip bit for bit,
// nearly unit normals are normalised (the same plane), and every broken rule is refused with
// its line number.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/laser_planes_file.hpp"
#include "tool_test_support.hpp"

using ridgeline::io::outcome;
using ridgeline::io::parse_laser_planes_csv;
using ridgeline::sweep::frame_plane;

namespace laser_planes_file_test {

std::vector<frame_plane> random_planes(std::uint32_t seed, int n) {
  std::uint32_t state = seed;
  auto uniform = [&](double lo, double hi) {
    state = state * 1664525u + 1013904223u;
    return lo + (hi - lo) * static_cast<double>(state >> 8) / 16777216.0;
  };
  std::vector<frame_plane> planes;
  for (int i = 0; i < n; ++i) {
    frame_plane p;
    p.frame = 3 * i + static_cast<std::int32_t>(uniform(0.0, 2.99));  // gaps, increasing
    const double a = uniform(-1.2, 1.2), b = uniform(-0.3, 0.3);
    p.n[0] = std::cos(a) * std::cos(b);
    p.n[1] = std::sin(b);
    p.n[2] = std::sin(a) * std::cos(b);
    p.d_mm = uniform(-200.0, 200.0);
    planes.push_back(p);
  }
  return planes;
}

void check_rejects(const std::string& text, const std::string& reason) {
  std::vector<frame_plane> planes(1);
  planes[0].frame = 42;
  const outcome o = parse_laser_planes_csv(text, planes);
  CHECK_FALSE(o.ok());
  CHECK(o.code == ridgeline::status::bad_format);
  CHECK_MESSAGE(o.error.find(reason) != std::string::npos, "message: " << o.error);
  REQUIRE(planes.size() == 1);
  CHECK(planes[0].frame == 42);  // unchanged
}

const std::string header = "frame,nx,ny,nz,d_mm\n";

}  // namespace laser_planes_file_test

using namespace laser_planes_file_test;

TEST_SUITE("io") {

TEST_CASE("laser planes file: random planes round-trip bit for bit, in the file's order") {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    std::vector<frame_plane> planes = random_planes(seed, 12 + static_cast<int>(seed));
    std::swap(planes[0], planes[5]);  // not sorted: the order is kept
    std::string text;
    REQUIRE(ridgeline::io::format_laser_planes_csv(planes, text).ok());
    CHECK(text.rfind(header, 0) == 0);
    std::vector<frame_plane> back;
    const outcome o = parse_laser_planes_csv(text, back);
    REQUIRE_MESSAGE(o.ok(), o.error);
    REQUIRE(back.size() == planes.size());
    for (std::size_t i = 0; i < planes.size(); ++i) {
      CHECK(back[i].frame == planes[i].frame);
      // |n| of a unit vector computed in double is 1 within an ulp or two: normalising may
      // change the last bit, not more.
      for (int k = 0; k < 3; ++k) CHECK(std::fabs(back[i].n[k] - planes[i].n[k]) <= 4e-16);
      CHECK(std::fabs(back[i].d_mm - planes[i].d_mm) <= 1e-13);
    }
  }
}

TEST_CASE("laser planes file: nearly unit normals are normalised with d, CR LF and no final LF accepted") {
  std::vector<frame_plane> p;
  // |n| = 1.0005 (within 1e-3): n and d divided by it, the same plane.
  const double s = 1.0005;
  const std::string text = header.substr(0, header.size() - 1) + "\r\n7,0,0," + std::to_string(s) + ",400.2\r\n0,0.6,0.8,0,-3";
  const outcome o = parse_laser_planes_csv(text, p);
  REQUIRE_MESSAGE(o.ok(), o.error);
  REQUIRE(p.size() == 2);
  CHECK(p[0].frame == 7);
  CHECK(p[0].n[2] == doctest::Approx(1.0).epsilon(1e-15));
  CHECK(p[0].d_mm == doctest::Approx(400.2 / s).epsilon(1e-12));
  CHECK(p[1].frame == 0);
  CHECK(p[1].n[0] == doctest::Approx(0.6));
  CHECK(p[1].n[1] == doctest::Approx(0.8));
  CHECK(p[1].d_mm == -3.0);
  // Leading zeros in the frame number are the same number.
  REQUIRE(parse_laser_planes_csv(header + "007,1,0,0,5\n", p).ok());
  CHECK(p[0].frame == 7);
}

TEST_CASE("laser planes file: every broken rule is refused with its line") {
  check_rejects("", "empty file");
  check_rejects("frame,row,x\n0,1,2\n", "line 1: expected the header \"frame,nx,ny,nz,d_mm\", found \"frame,row,x\"");
  check_rejects("0,1,0,0,5\n", "line 1: expected the header");
  check_rejects(header, "no laser planes after the header");
  check_rejects(header + "0,1,0,0\n", "line 2: expected 5 fields (frame,nx,ny,nz,d_mm), found 4");
  check_rejects(header + "0,1,0,0,5,6\n", "line 2: expected 5 fields");
  check_rejects(header + "0,1,0,0,5\n\n1,1,0,0,5\n", "line 3: empty line");
  check_rejects(header + "0,1,0,0,5\n-1,1,0,0,5\n", "line 3: negative frame number -1");
  check_rejects(header + "x,1,0,0,5\n", "line 2: frame \"x\" is not a whole number");
  check_rejects(header + "1.5,1,0,0,5\n", "frame \"1.5\" is not a whole number");
  check_rejects(header + "3000000000,1,0,0,5\n", "above 2147483647");
  check_rejects(header + "0,1,0,abc,5\n", "line 2: nz \"abc\" is not a number");
  check_rejects(header + "0,1,0,,5\n", "nz \"\" is not a number");
  check_rejects(header + "0,1,0,0,5mm\n", "d_mm \"5mm\" is not a number");
  check_rejects(header + "0,nan,0,0,5\n", "line 2: nx is not finite");
  check_rejects(header + "0,1,0,0,inf\n", "d_mm is not finite");
  check_rejects(header + "0,1,0,0,1e999\n", "d_mm is not finite");
  check_rejects(header + "0,0.5,0,0,5\n", "line 2: |n| = 0.5, not 1 within 0.001");
  check_rejects(header + "0,1.0011,0,0,5\n", "|n| = 1.0011");
  check_rejects(header + "0,0,0,0,5\n", "|n| = 0");
  check_rejects(header + "7,1,0,0,5\n3,1,0,0,5\n007,0,1,0,2\n", "line 4: frame 7 appears again (first on line 2)");
}

TEST_CASE("laser planes file: the writer refuses what the reader would") {
  std::vector<frame_plane> planes = random_planes(9, 4);
  std::string text = "unchanged";
  auto refuses = [&](const std::vector<frame_plane>& p, const std::string& reason) {
    const outcome o = ridgeline::io::format_laser_planes_csv(p, text);
    CHECK(o.code == ridgeline::status::invalid_argument);
    CHECK_MESSAGE(o.error.find(reason) != std::string::npos, "message: " << o.error);
    CHECK(text == "unchanged");
  };
  refuses({}, "no laser planes");
  std::vector<frame_plane> p = planes;
  p[2].frame = p[0].frame;
  refuses(p, "planes[2]: frame " + std::to_string(p[0].frame) + " appears twice (first in planes[0])");
  p = planes;
  p[1].frame = -4;
  refuses(p, "planes[1]: negative frame number -4");
  p = planes;
  p[3].n[0] *= 2.0;
  refuses(p, "planes[3]: |n| = ");
  p = planes;
  p[0].d_mm = std::nan("");
  refuses(p, "planes[0]: d_mm is not finite");
}

TEST_CASE("laser planes file: files round-trip; errors start with the path") {
  const auto dir = tool_test::fresh_dir("laser_planes_files");
  const std::vector<frame_plane> planes = random_planes(17, 48);
  const std::string path = (dir / "lasers.csv").string();
  REQUIRE(ridgeline::io::write_laser_planes_file(path, planes).ok());
  std::vector<frame_plane> back;
  REQUIRE(ridgeline::io::read_laser_planes_file(path, back).ok());
  CHECK(back.size() == 48);
  CHECK(back[47].frame == planes[47].frame);
  tool_test::write_file(dir / "bad.csv", header + "0,1,0,0,5\n0,1,0,0,6\n");
  const outcome b = ridgeline::io::read_laser_planes_file((dir / "bad.csv").string(), back);
  CHECK(b.error == (dir / "bad.csv").string() + ": line 3: frame 0 appears again (first on line 2)");
  CHECK(back.size() == 48);
  const outcome m = ridgeline::io::read_laser_planes_file((dir / "none.csv").string(), back);
  CHECK(m.code == ridgeline::status::io_error);
  CHECK(m.error.find("none.csv") != std::string::npos);
  const outcome w = ridgeline::io::write_laser_planes_file((dir / "no_dir" / "x.csv").string(), planes);
  CHECK(w.code == ridgeline::status::io_error);
}

}  // TEST_SUITE("io")
