// The stereo calibration file (io/: stereo_file.hpp): random rigs written and read back bit for
// bit, the layout, and every kind of malformed file rejected with a message that names
// the file and the problem.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "ridgeline/calib/rotation.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/stereo_file.hpp"
#include "tool_test_support.hpp"

namespace stereo_file_test {

using ridgeline::io::stereo_calibration_file;

// A rig drawn at random: focal lengths, centres, distortion, sizes, rotation, baseline.
stereo_calibration_file random_rig(std::mt19937_64& g) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  stereo_calibration_file f;
  for (int side = 0; side < 2; ++side) {
    ridgeline::stereo::camera_view& v = side == 0 ? f.rig.left : f.rig.right;
    v.width_px = 320 + static_cast<std::int32_t>(g() % 3000);
    v.height_px = 240 + static_cast<std::int32_t>(g() % 3000);
    v.camera = {1500.0 + 1000.0 * u(g), 1500.0 + 1000.0 * u(g), 0.5 * v.width_px + 20.0 * u(g),
                0.5 * v.height_px + 20.0 * u(g), 0.3 * u(g), 0.1 * u(g), 1e-3 * u(g), 1e-3 * u(g), 1e-3 * u(g)};
  }
  f.rig.right_from_left.R = ridgeline::calib::rotation_from_vector(Eigen::Vector3d(0.1 * u(g), 0.3 * u(g), 0.1 * u(g)));
  f.rig.right_from_left.t_mm = Eigen::Vector3d(-130.0 + 70.0 * u(g), 5.0 * u(g), 5.0 * u(g));
  f.figures = {{"left_rms_px", 0.1 / 3.0}, {"baseline_sigma_mm", 1e-3 * std::fabs(u(g))}};
  return f;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void check_same_view(const ridgeline::stereo::camera_view& a, const ridgeline::stereo::camera_view& b) {
  CHECK(a.width_px == b.width_px);
  CHECK(a.height_px == b.height_px);
  const double x[] = {a.camera.fx_px, a.camera.fy_px, a.camera.cx_px, a.camera.cy_px, a.camera.k1,
                      a.camera.k2,    a.camera.k3,    a.camera.p1,    a.camera.p2};
  const double y[] = {b.camera.fx_px, b.camera.fy_px, b.camera.cx_px, b.camera.cy_px, b.camera.k1,
                      b.camera.k2,    b.camera.k3,    b.camera.p1,    b.camera.p2};
  for (int i = 0; i < 9; ++i) CHECK(same_bits(x[i], y[i]));
}

std::string text_of(const stereo_calibration_file& f) {
  std::string t;
  REQUIRE(ridgeline::io::format_stereo_calibration_json(f, t).ok());
  return t;
}

std::string good_text() {
  std::mt19937_64 g(7);
  return text_of(random_rig(g));
}

// `text` with the first occurrence of `from` replaced by `to` (which must exist).
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE_MESSAGE(at != std::string::npos, from);
  return text.replace(at, from.size(), to);
}

// The error of reading `text` from a file, or "" when it reads.
std::string read_error(const std::string& text, ridgeline::status* code = nullptr) {
  const auto dir = tool_test::fresh_dir("stereo_file_bad");
  const std::string path = (dir / "rig.json").string();
  tool_test::write_file(path, text);
  stereo_calibration_file f;
  const ridgeline::io::outcome o = ridgeline::io::read_stereo_calibration_file(path, f);
  if (code) *code = o.code;
  if (o.ok()) return "";
  CHECK_MESSAGE(o.error.rfind(path + ": ", 0) == 0, o.error);  // the file is named first
  return o.error;
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The tests stay inside the namespace: in a unity build its names must not meet the other files'.

TEST_CASE("stereo file: random rigs round trip bit for bit through the file") {
  std::mt19937_64 g(20261223);
  const auto dir = tool_test::fresh_dir("stereo_file_round_trip");
  for (int k = 0; k < 20; ++k) {
    const stereo_calibration_file f = random_rig(g);
    const std::string path = (dir / ("rig" + std::to_string(k) + ".json")).string();
    REQUIRE(ridgeline::io::write_stereo_calibration_file(path, f).ok());
    stereo_calibration_file b;
    const ridgeline::io::outcome o = ridgeline::io::read_stereo_calibration_file(path, b);
    REQUIRE_MESSAGE(o.ok(), o.error);
    check_same_view(f.rig.left, b.rig.left);
    check_same_view(f.rig.right, b.rig.right);
    for (int i = 0; i < 9; ++i) CHECK(same_bits(f.rig.right_from_left.R(i / 3, i % 3), b.rig.right_from_left.R(i / 3, i % 3)));
    for (int i = 0; i < 3; ++i) CHECK(same_bits(f.rig.right_from_left.t_mm(i), b.rig.right_from_left.t_mm(i)));
    REQUIRE(b.figures.size() == f.figures.size());
    for (std::size_t i = 0; i < f.figures.size(); ++i) {
      CHECK(b.figures[i].first == f.figures[i].first);
      CHECK(same_bits(b.figures[i].second, f.figures[i].second));
    }
  }
}

TEST_CASE("stereo file: the issue's layout, and the image / camera objects of the calibration file") {
  std::mt19937_64 g(3);
  const stereo_calibration_file f = random_rig(g);
  const std::string t = text_of(f);
  CHECK(has(t, "\"format\": \"ridgeline-stereo-calibration\""));
  CHECK(has(t, "\"version\": 1"));
  CHECK(has(t, "\"right_from_left\""));
  CHECK(has(t, "\"t_mm\""));
  // A calibration file written with the left camera holds the same image and camera text.
  ridgeline::io::calibration_file c;
  c.cal.camera = f.rig.left.camera;
  c.cal.image_width_px = f.rig.left.width_px;
  c.cal.image_height_px = f.rig.left.height_px;
  std::string ct;
  REQUIRE(ridgeline::io::format_calibration_json(c, ct).ok());
  const std::size_t a = ct.find("\"image\""), b = ct.find("\"world_frame\"");
  REQUIRE(a != std::string::npos);
  REQUIRE(b != std::string::npos);
  const std::string block = ct.substr(a, ct.rfind('}', b) + 1 - a);  // "image" .. the camera's '}' 
  // Inside "left" the lines are indented two spaces more.
  std::string indented;
  for (std::size_t i = 0; i < block.size(); ++i) {
    indented += block[i];
    if (block[i] == '\n' && i + 1 < block.size()) indented += "  ";
  }
  CHECK_MESSAGE(has(t, indented), t);
  // No report: no "report" member, and it still reads.
  stereo_calibration_file bare = f;
  bare.figures.clear();
  const std::string bt = text_of(bare);
  CHECK_FALSE(has(bt, "report"));
  CHECK(read_error(bt) == "");
}

TEST_CASE("stereo file: malformed files are rejected with the file and the problem named") {
  const std::string good = good_text();
  CHECK(read_error(good) == "");
  ridgeline::status code = ridgeline::status::ok;
  // Not JSON, truncated, empty, missing.
  CHECK(has(read_error(good.substr(0, good.size() / 2), &code), "unexpected end of file"));
  CHECK(code == ridgeline::status::bad_format);
  CHECK(has(read_error("", &code), "empty file"));
  {
    stereo_calibration_file f;
    const ridgeline::io::outcome o = ridgeline::io::read_stereo_calibration_file("/nonexistent/rig.json", f);
    CHECK(o.code == ridgeline::status::io_error);
    CHECK(has(o.error, "/nonexistent/rig.json: cannot open"));
  }
  // Wrong format: a mono calibration file, or another name.
  CHECK(has(read_error(replaced(good, "ridgeline-stereo-calibration", "ridgeline-calibration")),
            "not a stereo calibration file: \"format\" must be \"ridgeline-stereo-calibration\", got \"ridgeline-calibration\""));
  CHECK(has(read_error("[1, 2]"), "not a stereo calibration file"));
  // Version.
  CHECK(has(read_error(replaced(good, "\"version\": 1", "\"version\": 2"), &code), "unsupported version 2"));
  CHECK(code == ridgeline::status::unsupported);
  CHECK(has(read_error(replaced(good, "\"version\": 1", "\"version\": 1.5")), "\"version\" must be a positive integer"));
  CHECK(has(read_error(replaced(good, "\"version\": 1", "\"version\": \"1\"")), "field \"version\" must be a number"));
  // Missing members, named by their full path.
  CHECK(has(read_error(replaced(good, "\"right\":", "\"rigth\":")), "missing field \"right\""));
  CHECK(has(read_error(replaced(good, "\"right_from_left\":", "\"rfl\":")), "missing field \"right_from_left\""));
  CHECK(has(read_error(replaced(good, "\"image\":", "\"img\":")), "missing field \"left.image\""));
  CHECK(has(read_error(replaced(good, "\"k3\":", "\"k4\":")), "missing field \"left.camera.k3\""));
  {
    // The right camera's k1: the second occurrence.
    std::string t = good;
    const std::size_t at = t.find("\"k1\":", t.find("\"right\":"));
    REQUIRE(at != std::string::npos);
    t.replace(at, 5, "\"kx\":");
    CHECK(has(read_error(t), "missing field \"right.camera.k1\""));
  }
  CHECK(has(read_error(replaced(good, "\"t_mm\":", "\"t\":")), "missing field \"right_from_left.t_mm\""));
  // Non-numeric values.
  CHECK(has(read_error(replaced(good, "\"fx_px\": ", "\"fx_px\": \"x\", \"old\": ")), "field \"left.camera.fx_px\" must be a number"));
  CHECK(has(read_error(replaced(good, "\"t_mm\": [", "\"t_mm\": [null, ")), "must hold 3 numbers"));
  {
    const std::size_t a = good.find("\"t_mm\": [") + 9;
    std::string t = good;
    t.replace(a, good.find(',', a) - a, "true");
    CHECK(has(read_error(t), "field \"right_from_left.t_mm\"[0] is not a finite number"));
  }
  // Sizes <= 0 or not whole, focal lengths <= 0.
  {
    const std::size_t a = good.find("\"width_px\": ") + 12;
    std::string t = good;
    t.replace(a, good.find(',', a) - a, "0");
    CHECK(has(read_error(t), "\"left.image\": width_px and height_px must be integers in 1..65535"));
    t = good;
    t.replace(a, good.find(',', a) - a, "-640");
    CHECK(has(read_error(t), "\"left.image\": width_px and height_px must be integers"));
  }
  {
    std::string t = good;
    const std::size_t at = t.find("\"height_px\": ", t.find("\"right\":")) + 13;
    t.replace(at, t.find('}', at) - at, "480.5");
    CHECK(has(read_error(t), "\"right.image\": width_px and height_px must be integers"));
  }
  {
    const std::size_t a = good.find("\"fy_px\": ") + 9;
    std::string t = good;
    t.replace(a, good.find(',', a) - a, "-1200");
    CHECK(has(read_error(t), "\"left.camera\": fx_px and fy_px must be positive"));
  }
  // R: not 3 rows, a row not 3 numbers, not a rotation (scaled, a reflection), within tolerance.
  {
    std::mt19937_64 g(11);
    stereo_calibration_file f = random_rig(g);
    for (double scale : {1.0 + 1e-4, -1.0}) {
      stereo_calibration_file b = f;
      if (scale < 0) b.rig.right_from_left.R.row(2) *= -1.0;  // det -1: a reflection
      else b.rig.right_from_left.R *= scale;
      CHECK(has(read_error(text_of(b)), "field \"right_from_left.R\" is not a rotation"));
    }
    // A rotation rounded to 9 digits is one within the tolerance.
    stereo_calibration_file b = f;
    for (int i = 0; i < 9; ++i) b.rig.right_from_left.R(i / 3, i % 3) = std::round(1e9 * f.rig.right_from_left.R(i / 3, i % 3)) * 1e-9;
    CHECK(read_error(text_of(b)) == "");
    b = f;
    b.rig.right_from_left.t_mm.setZero();
    CHECK(has(read_error(text_of(b)), "\"right_from_left.t_mm\" is zero"));
  }
  {
    const std::size_t a = good.find("\"R\": [");
    const std::size_t row2 = good.find('[', good.find(']', a + 7) + 1);  // the second row
    std::string t = good;
    t.replace(row2, good.find(']', row2) + 1 - row2, "[1, 2]");
    CHECK(has(read_error(t), "field \"right_from_left.R[1]\" must hold 3 numbers"));
  }
  CHECK(has(read_error(replaced(good, "\"R\": [", "\"R\": [[1, 0, 0], ")), "\"right_from_left.R\" must hold 3 rows"));
  // Syntax: a trailing comma and a duplicate key, with their line.
  CHECK(has(read_error(replaced(good, "\"version\": 1,", "\"version\": 1,,")), "line 3"));
  CHECK(has(read_error(replaced(good, "\"version\": 1,", "\"version\": 1, \"version\": 1,")), "duplicate key \"version\""));
  // The report must be an object when present; its non-numbers are skipped.
  CHECK(has(read_error(replaced(good, "\"report\": {", "\"report\": 3, \"x\": {")), "field \"report\" must be an object"));
  CHECK(read_error(replaced(good, "\"report\": {", "\"report\": {\"note\": \"text\", ")) == "");
}

TEST_CASE("stereo file: writing refuses values that cannot be read back") {
  std::mt19937_64 g(5);
  stereo_calibration_file f = random_rig(g);
  std::string t;
  f.rig.right.camera.k2 = std::nan("");
  CHECK(ridgeline::io::format_stereo_calibration_json(f, t).code == ridgeline::status::bad_format);
  f = random_rig(g);
  f.rig.left.height_px = 0;
  CHECK(ridgeline::io::format_stereo_calibration_json(f, t).code == ridgeline::status::invalid_argument);
  const auto dir = tool_test::fresh_dir("stereo_file_write");
  const ridgeline::io::outcome o = ridgeline::io::write_stereo_calibration_file((dir / "no/such/dir/rig.json").string(), random_rig(g));
  CHECK(o.code == ridgeline::status::io_error);
  CHECK(has(o.error, "rig.json: cannot create"));
}

}  // namespace stereo_file_test
