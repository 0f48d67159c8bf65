// The calibration file (io/: calib_file.hpp): JSON written and read back bit for bit,
// the blob read by content, and every kind of bad file rejected with a message that names the
// file and the problem.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "tool_test_support.hpp"

namespace {

using ridgeline::io::calibration_file;

calibration_file sample() {
  calibration_file f;
  ridgeline::calib::sensor_calibration& c = f.cal;
  c.image_width_px = 1280;
  c.image_height_px = 1024;
  c.camera = {2400.123456789012, 2399.987654321098, 641.3333333333333, 509.1, -0.1 / 3.0, 0.05, 1e-300,
              1.0e-3 / 7.0, -5e-4};
  c.world_to_camera.R = ridgeline::calib::rotation_from_vector(Eigen::Vector3d(2.6, -0.01, 0.003));
  c.world_to_camera.t_mm = Eigen::Vector3d(-28.016853121251074, 21.7, 160.0 / 3.0);
  c.laser_in_camera.n = Eigen::Vector3d(1e-5, -0.8658, 0.5003).normalized();
  c.laser_in_camera.d_mm = 86.090872557977463;
  f.method = "auto";
  f.figures = {{"reprojection_rms_px", 0.1 / 3.0}, {"iterations", 80}};
  f.parameters = {{"fx_px", 2400.1, 0.1 / 7.0}, {"k1", -0.1, 2.5e-3}};
  return f;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void check_equal(const calibration_file& a, const calibration_file& b) {
  const auto& x = a.cal;
  const auto& y = b.cal;
  CHECK(x.image_width_px == y.image_width_px);
  CHECK(x.image_height_px == y.image_height_px);
  const double xa[] = {x.camera.fx_px, x.camera.fy_px, x.camera.cx_px, x.camera.cy_px, x.camera.k1,
                       x.camera.k2,    x.camera.k3,    x.camera.p1,    x.camera.p2,    x.laser_in_camera.d_mm};
  const double ya[] = {y.camera.fx_px, y.camera.fy_px, y.camera.cx_px, y.camera.cy_px, y.camera.k1,
                       y.camera.k2,    y.camera.k3,    y.camera.p1,    y.camera.p2,    y.laser_in_camera.d_mm};
  for (int i = 0; i < 10; ++i) CHECK(same_bits(xa[i], ya[i]));
  for (int i = 0; i < 9; ++i) CHECK(same_bits(x.world_to_camera.R(i / 3, i % 3), y.world_to_camera.R(i / 3, i % 3)));
  for (int i = 0; i < 3; ++i) {
    CHECK(same_bits(x.world_to_camera.t_mm(i), y.world_to_camera.t_mm(i)));
    CHECK(same_bits(x.laser_in_camera.n(i), y.laser_in_camera.n(i)));
  }
}

std::string good_text() {
  std::string t;
  REQUIRE(ridgeline::io::format_calibration_json(sample(), t).ok());
  return t;
}

// The error of reading `text` from a file, or "" when it reads.
std::string error_of(const std::string& text, const std::string& name = "bad.json") {
  const auto dir = tool_test::fresh_dir("calib_file_bad");
  const auto p = dir / name;
  tool_test::write_file(p, text);
  calibration_file f;
  const ridgeline::io::outcome o = ridgeline::io::read_calibration_file(p.string(), f);
  if (!o.ok()) CHECK_MESSAGE(o.error.find(p.string()) == 0, o.error);  // names the file
  return o.error;
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  REQUIRE_MESSAGE(at != std::string::npos, from);
  return s.replace(at, from.size(), to);
}

}  // namespace

TEST_CASE("calibration JSON: written and read back bit for bit, and the blob by content") {
  const calibration_file f = sample();
  const auto dir = tool_test::fresh_dir("calib_file_roundtrip");
  const std::string json = (dir / "cal.json").string(), blob = (dir / "cal.bin").string();
  REQUIRE(ridgeline::io::write_calibration_json_file(json, f).ok());
  REQUIRE(ridgeline::io::write_calibration_blob_file(blob, f.cal).ok());
  calibration_file g, h;
  const ridgeline::io::outcome o = ridgeline::io::read_calibration_file(json, g);
  REQUIRE_MESSAGE(o.ok(), o.error);
  check_equal(f, g);
  CHECK(g.method == "auto");
  REQUIRE(g.figures.size() == 2);
  CHECK(g.figures[0].first == "reprojection_rms_px");
  CHECK(same_bits(g.figures[0].second, f.figures[0].second));
  REQUIRE(g.parameters.size() == 2);
  CHECK(g.parameters[0].name == "fx_px");
  CHECK(same_bits(g.parameters[0].sigma, f.parameters[0].sigma));
  REQUIRE(ridgeline::io::read_calibration_file(blob, h).ok());
  check_equal(f, h);
  CHECK(h.method == "blob");
  // Written again, the text is the same.
  std::string t1, t2;
  REQUIRE(ridgeline::io::format_calibration_json(f, t1).ok());
  REQUIRE(ridgeline::io::format_calibration_json(g, t2).ok());
  CHECK(t1 == t2);
}

TEST_CASE("calibration JSON: the world frame is written, read back, and board when absent") {
  using ridgeline::calib::output_frame;
  const auto dir = tool_test::fresh_dir("calib_file_frame");
  for (const output_frame frame : {output_frame::board, output_frame::profiler}) {
    CAPTURE(ridgeline::calib::to_string(frame));
    calibration_file f = sample();
    f.frame = frame;
    std::string text;
    REQUIRE(ridgeline::io::format_calibration_json(f, text).ok());
    CHECK(text.find(std::string("\"world_frame\": \"") + ridgeline::calib::to_string(frame) + "\",\n") !=
          std::string::npos);
    const std::string json = (dir / "cal.json").string();
    tool_test::write_file(json, text);
    calibration_file g;
    g.frame = frame == output_frame::board ? output_frame::profiler : output_frame::board;
    REQUIRE(ridgeline::io::read_calibration_file(json, g).ok());
    CHECK(g.frame == frame);
    check_equal(f, g);
    // A file from before the field (the line taken out) is in the board frame.
    const std::string old_text =
        replaced(text, std::string("  \"world_frame\": \"") + ridgeline::calib::to_string(frame) + "\",\n", "");
    tool_test::write_file(json, old_text);
    calibration_file h;
    h.frame = output_frame::profiler;
    REQUIRE(ridgeline::io::read_calibration_file(json, h).ok());
    CHECK(h.frame == output_frame::board);
    check_equal(f, h);
    // A blob has no room for it: board.
    const std::string blob = (dir / "cal.bin").string();
    REQUIRE(ridgeline::io::write_calibration_blob_file(blob, f.cal).ok());
    calibration_file b;
    b.frame = output_frame::profiler;
    REQUIRE(ridgeline::io::read_calibration_file(blob, b).ok());
    CHECK(b.frame == output_frame::board);
  }
  const std::string good = good_text();
  for (const char* bad : {"\"Profiler\"", "\"\"", "1", "null", "\"board\\u0000\"", "[\"board\"]"}) {
    CAPTURE(bad);
    const std::string e = error_of(replaced(good, "\"world_frame\": \"board\"", std::string("\"world_frame\": ") + bad));
    CHECK_MESSAGE(e.find("field \"world_frame\" must be \"board\" or \"profiler\"") != std::string::npos, e);
  }
}

TEST_CASE("calibration JSON: a non-finite value is not written") {
  calibration_file f = sample();
  f.cal.camera.k2 = std::nan("");
  std::string t;
  CHECK_FALSE(ridgeline::io::format_calibration_json(f, t).ok());
}

TEST_CASE("calibration JSON: bad files are rejected with the file and the problem") {
  const std::string good = good_text();
  CHECK(error_of(good).empty());

  SUBCASE("syntax error with line and column") {
    const std::string e = error_of(replaced(good, "\"version\": 1,", "\"version\" 1,"));
    CHECK_MESSAGE(e.find("line 3, column 13: expected ':'") != std::string::npos, e);
    const std::string e2 = error_of(replaced(good, "\"k1\": ", "\"k1\": +"));
    CHECK_MESSAGE(e2.find("line 10") != std::string::npos, e2);
    CHECK(!error_of(replaced(good, "\"method\"", "\"method\",")).empty());
    CHECK(!error_of(good + "x").empty());
    CHECK(error_of(replaced(good, "\"format\"", "\"format\": 0, \"format\"")).find("duplicate key") != std::string::npos);
  }
  SUBCASE("truncated") {
    for (std::size_t n : {std::size_t{1}, std::size_t{40}, good.size() / 2, good.size() - 3}) {
      const std::string e = error_of(good.substr(0, n));
      CHECK_MESSAGE(e.find("unexpected end of file") != std::string::npos, e);
    }
    CHECK(error_of("").find("empty file") != std::string::npos);
  }
  SUBCASE("wrong format or version") {
    CHECK(error_of("[1, 2]").find("not a calibration file") != std::string::npos);
    CHECK(error_of(replaced(good, "ridgeline-calibration", "something-else")).find("not a calibration file") != std::string::npos);
    CHECK(error_of(replaced(good, "\"version\": 1", "\"version\": 2")).find("unsupported version 2") != std::string::npos);
    CHECK(error_of(replaced(good, "\"version\": 1", "\"version\": 1.5")).find("\"version\"") != std::string::npos);
  }
  SUBCASE("incomplete or unusable") {
    CHECK(error_of(replaced(good, "\"cy_px\"", "\"cy\"")).find("missing field \"camera.cy_px\"") != std::string::npos);
    CHECK(error_of(replaced(good, "\"d_mm\"", "\"dmm\"")).find("laser_plane_camera.d_mm") != std::string::npos);
    CHECK(error_of(replaced(good, "\"fx_px\": ", "\"fx_px\": \"2400\", \"x\": ")).find("must be a number") != std::string::npos);
    CHECK(error_of(replaced(good, "\"fx_px\": ", "\"fx_px\": 1e999, \"x\": ")).find("out of range") != std::string::npos);
    CHECK(error_of(replaced(good, "\"t_mm\": [", "\"t_mm\": [1, ")).find("3 numbers") != std::string::npos);
    CHECK(error_of(replaced(good, "\"method\": \"auto\"", "\"method\": \"magic\"")).find("\"method\"") != std::string::npos);
    CHECK(error_of(replaced(good, "\"report\"", "\"rep\"")).find("missing field \"report\"") != std::string::npos);
    // R scaled by 1 + 1e-5: not a rotation.
    calibration_file f = sample();
    f.cal.world_to_camera.R *= 1.0 + 1e-5;
    std::string t;
    REQUIRE(ridgeline::io::format_calibration_json(f, t).ok());
    CHECK(error_of(t).find("is not a rotation") != std::string::npos);
    f = sample();
    f.cal.world_to_camera.R.row(0) *= -1.0;  // a reflection
    REQUIRE(ridgeline::io::format_calibration_json(f, t).ok());
    CHECK(error_of(t).find("is not a rotation") != std::string::npos);
  }
  SUBCASE("a corrupt blob") {
    const auto dir = tool_test::fresh_dir("calib_blob_bad");
    const std::string blob = (dir / "b.bin").string();
    REQUIRE(ridgeline::io::write_calibration_blob_file(blob, sample().cal).ok());
    std::string bytes = tool_test::read_file(blob);
    bytes[40] = static_cast<char>(bytes[40] ^ 1);
    CHECK(error_of(bytes, "b.bin").find("CRC") != std::string::npos);
    CHECK(error_of(bytes.substr(0, 100), "b.bin").find("truncated") != std::string::npos);
  }
  SUBCASE("a missing file") { 
    calibration_file f;
    const ridgeline::io::outcome o = ridgeline::io::read_calibration_file("/nonexistent/cal.json", f);
    CHECK(o.error.find("/nonexistent/cal.json: cannot open") == 0);
  }
}
