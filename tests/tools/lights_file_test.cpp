// The lights file (io/lights_file.hpp): random light sets round-trip through the writer and
// the reader, directions are normalised, the optional members take their defaults, and every
// rule of the format is enforced by the reader (and by the writer) with the field named.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "ridgeline/io/lights_file.hpp"
#include "tool_test_support.hpp"

using ridgeline::rgb_channel;
using ridgeline::io::format_lights_json;
using ridgeline::io::outcome;
using ridgeline::io::parse_lights_json;
using ridgeline::photometric::light_set;

namespace lights_file_test {

struct lcg {
  std::uint32_t state;
  double uniform(double lo, double hi) {
    state = state * 1664525u + 1013904223u;
    return lo + (hi - lo) * static_cast<double>(state >> 8) / 16777216.0;
  }
};

light_set random_lights(lcg& rng, bool with_crosstalk) {
  light_set s;
  s.working_distance_mm = static_cast<float>(rng.uniform(50.0, 1500.0));
  for (int c = 0; c < 3; ++c) {
    // A unit vector towards the camera side: tilt up to 70 degrees from -Z, any azimuth.
    const double tilt = rng.uniform(0.0, 1.2), az = rng.uniform(-3.14159, 3.14159);
    s.lights[c].channel = static_cast<rgb_channel>(c);
    s.lights[c].direction[0] = static_cast<float>(std::sin(tilt) * std::cos(az));
    s.lights[c].direction[1] = static_cast<float>(std::sin(tilt) * std::sin(az));
    s.lights[c].direction[2] = static_cast<float>(-std::cos(tilt));
    s.lights[c].intensity_dn = static_cast<float>(rng.uniform(10.0, 60000.0));
    s.lights[c].backscatter_dn = static_cast<float>(rng.uniform(0.0, 500.0));
    s.lights[c].attenuation_per_mm = static_cast<float>(rng.uniform(0.0, 0.01));
  }
  if (with_crosstalk)
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) s.crosstalk[r][k] = static_cast<float>(r == k ? rng.uniform(0.7, 1.0) : rng.uniform(0.0, 0.2));
  return s;
}

// A valid document, with `lights` and `extra` members substituted.
std::string doc(const std::string& lights, const std::string& extra = "", const std::string& head =
                    "\"format\": \"ridgeline-lights\", \"version\": 1, \"working_distance_mm\": 400") {
  return "{" + head + ", \"lights\": [" + lights + "]" + extra + "}";
}
const std::string red = R"({"channel": "r", "direction": [0.5, 0, -1], "intensity_dn": 200, "backscatter_dn": 3, "attenuation_per_mm": 0.001})";
const std::string green = R"({"channel": "g", "direction": [0, 0.5, -1], "intensity_dn": 180, "backscatter_dn": 0})";
const std::string blue = R"({"channel": "b", "direction": [-0.5, -0.5, -1], "intensity_dn": 150, "backscatter_dn": 2.5, "attenuation_per_mm": 0})";
const std::string good = doc(red + ", " + green + ", " + blue);

void check_rejects(const std::string& text, const std::string& reason,
                   ridgeline::status code = ridgeline::status::bad_format) {
  light_set s;
  s.working_distance_mm = 123.0f;
  const outcome o = parse_lights_json(text, s);
  CHECK_FALSE(o.ok());
  CHECK(o.code == code);
  CHECK_MESSAGE(o.error.find(reason) != std::string::npos, "message: " << o.error);
  CHECK(s.working_distance_mm == 123.0f);  // unchanged
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

}  // namespace lights_file_test

using namespace lights_file_test;

TEST_SUITE("io") {

TEST_CASE("lights file: random light sets round-trip, crosstalk written only when not the identity") {
  lcg rng{2024u};
  for (int trial = 0; trial < 20; ++trial) {
    const bool cross = trial % 2 == 1;
    const light_set s = random_lights(rng, cross);
    std::string text;
    REQUIRE(format_lights_json(s, text).ok());
    CHECK((text.find("\"crosstalk\"") != std::string::npos) == cross);
    light_set back;
    const outcome o = parse_lights_json(text, back);
    REQUIRE_MESSAGE(o.ok(), o.error);
    CHECK(back.working_distance_mm == s.working_distance_mm);
    for (int c = 0; c < 3; ++c) {
      CHECK(back.lights[c].channel == static_cast<rgb_channel>(c));
      for (int k = 0; k < 3; ++k) CHECK(std::fabs(back.lights[c].direction[k] - s.lights[c].direction[k]) < 1e-6f);
      CHECK(back.lights[c].intensity_dn == s.lights[c].intensity_dn);
      CHECK(back.lights[c].backscatter_dn == s.lights[c].backscatter_dn);
      CHECK(back.lights[c].attenuation_per_mm == s.lights[c].attenuation_per_mm);
    }
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) CHECK(back.crosstalk[r][k] == s.crosstalk[r][k]);
  }
}

TEST_CASE("lights file: any order of channels, directions normalised, attenuation optional") {
  light_set s;
  const outcome o = parse_lights_json(doc(blue + ", " + red + ", " + green), s);
  REQUIRE_MESSAGE(o.ok(), o.error);
  CHECK(s.working_distance_mm == 400.0f);
  const double n_r = std::sqrt(0.25 + 1.0), n_b = std::sqrt(0.25 + 0.25 + 1.0);
  CHECK(s.light(rgb_channel::r).direction[0] == doctest::Approx(0.5 / n_r).epsilon(1e-6));
  CHECK(s.light(rgb_channel::r).direction[2] == doctest::Approx(-1.0 / n_r).epsilon(1e-6));
  CHECK(s.light(rgb_channel::b).direction[1] == doctest::Approx(-0.5 / n_b).epsilon(1e-6));
  CHECK(s.light(rgb_channel::r).attenuation_per_mm == doctest::Approx(0.001));
  CHECK(s.light(rgb_channel::g).attenuation_per_mm == 0.0f);  // absent: air
  CHECK(s.light(rgb_channel::g).intensity_dn == 180.0f);
  CHECK(s.light(rgb_channel::b).backscatter_dn == 2.5f);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) CHECK(s.crosstalk[r][k] == (r == k ? 1.0f : 0.0f));
  // An explicit crosstalk matrix, and unknown members ignored.
  light_set t;
  REQUIRE(parse_lights_json(doc(red + ", " + green + ", " + blue,
                                ", \"crosstalk\": [[1, 0.1, 0], [0.05, 0.9, 0.1], [0, 0.2, 0.8]], \"note\": \"x\""),
                            t)
              .ok());
  CHECK(t.crosstalk[1][0] == 0.05f);
  CHECK(t.crosstalk[2][1] == 0.2f);
}

TEST_CASE("lights file: the reader rejects every broken rule and names the field") {
  check_rejects("{", "line 1");
  check_rejects("[1, 2]", "not a lights file");
  check_rejects(replaced(good, "ridgeline-lights", "ridgeline-calibration"), "\"format\" must be \"ridgeline-lights\", got \"ridgeline-calibration\"");
  check_rejects(replaced(good, "\"version\": 1", "\"version\": 2"), "unsupported version 2", ridgeline::status::unsupported);
  check_rejects(replaced(good, "\"version\": 1", "\"version\": 1.5"), "\"version\" must be a positive integer");
  check_rejects(replaced(good, "\"working_distance_mm\": 400", "\"working_distance_mm\": 0"), "\"working_distance_mm\" must be a finite number > 0");
  check_rejects(replaced(good, "\"working_distance_mm\": 400", "\"working_distance_mm\": -4"), "working_distance_mm");
  check_rejects(replaced(good, ", \"working_distance_mm\": 400", ""), "missing field \"working_distance_mm\"");
  check_rejects(doc(red + ", " + green), "must hold 3 lights");
  check_rejects(doc(red + ", " + green + ", " + blue + ", " + blue), "must hold 3 lights");
  check_rejects(doc(red + ", " + red + ", " + blue), "field \"lights[1].channel\": channel \"r\" has a light already");
  check_rejects(doc(red + ", " + green + ", " + replaced(blue, "\"b\"", "\"ir\"")), "\"lights[2].channel\" is \"ir\"");
  check_rejects(doc(red + ", " + green + ", " + replaced(blue, "\"b\"", "7")), "\"lights[2].channel\" must be a string");
  check_rejects(doc(red + ", 5, " + blue), "field \"lights[1]\" must be an object");
  check_rejects(doc(replaced(red, "[0.5, 0, -1]", "[0, 0, 0]") + ", " + green + ", " + blue), "\"lights[0].direction\" is the zero vector");
  check_rejects(doc(replaced(red, "[0.5, 0, -1]", "[0.5, 0, 1]") + ", " + green + ", " + blue), "\"lights[0].direction\" has z = 1 >= 0");
  check_rejects(doc(replaced(red, "[0.5, 0, -1]", "[1, 0, 0]") + ", " + green + ", " + blue), "has z = 0 >= 0");
  check_rejects(doc(replaced(red, "[0.5, 0, -1]", "[0.5, -1]") + ", " + green + ", " + blue), "\"lights[0].direction\" must hold 3 numbers");
  check_rejects(doc(replaced(red, "[0.5, 0, -1]", "[0.5, null, -1]") + ", " + green + ", " + blue), "\"lights[0].direction\"[1] is not a finite number");
  check_rejects(doc(red + ", " + replaced(green, "\"intensity_dn\": 180", "\"intensity_dn\": 0") + ", " + blue), "\"lights[1].intensity_dn\" must be a finite number > 0");
  check_rejects(doc(red + ", " + replaced(green, ", \"intensity_dn\": 180", "") + ", " + blue), "missing field \"lights[1].intensity_dn\"");
  check_rejects(doc(red + ", " + replaced(green, "\"backscatter_dn\": 0", "\"backscatter_dn\": -1") + ", " + blue), "\"lights[1].backscatter_dn\" must be a finite number >= 0");
  check_rejects(doc(red + ", " + replaced(green, "\"backscatter_dn\": 0", "\"backscatter_dn\": \"0\"") + ", " + blue), "\"lights[1].backscatter_dn\" must be a number");
  check_rejects(doc(replaced(red, "0.001", "-0.001") + ", " + green + ", " + blue), "\"lights[0].attenuation_per_mm\" must be a finite number >= 0");
  check_rejects(doc(replaced(red, "0.001", "1e999") + ", " + green + ", " + blue), "out of range");
  const std::string three = red + ", " + green + ", " + blue;
  check_rejects(doc(three, ", \"crosstalk\": [[1, 0, 0], [0, 1, 0]]"), "\"crosstalk\" must be an array of 3 rows");
  check_rejects(doc(three, ", \"crosstalk\": [[1, 0, 0], [0, 1], [0, 0, 1]]"), "\"crosstalk[1]\" must hold 3 numbers");
  check_rejects(doc(three, ", \"crosstalk\": [[1, 0, 0], [0, 1, 0], [0, true, 1]]"), "\"crosstalk[2]\"[1] is not a finite number");
  check_rejects(doc(three, ", \"crosstalk\": [[1, 0, 0], [0, 0, 0.5], [0, 0.5, 1]]"), "\"crosstalk\"[1][1] is 0: the diagonal must be > 0");
  check_rejects(doc(three, ", \"crosstalk\": [[1, 1, 0], [1, 1, 0], [0, 0, 1]]"), "\"crosstalk\" is singular");
}

TEST_CASE("lights file: the writer refuses what the reader would reject") {
  lcg rng{7u};
  const light_set ok = random_lights(rng, false);
  std::string text;
  auto refuses = [&](const light_set& s, const std::string& reason) {
    text = "unchanged";
    const outcome o = format_lights_json(s, text);
    CHECK(o.code == ridgeline::status::invalid_argument);
    CHECK_MESSAGE(o.error.find(reason) != std::string::npos, "message: " << o.error);
    CHECK(text == "unchanged");
  };
  light_set s = ok;
  s.working_distance_mm = 0.0f;
  refuses(s, "working_distance_mm");
  s = ok;
  s.lights[1].channel = rgb_channel::r;
  refuses(s, "lights[1] is the light of channel \"r\"");
  s = ok;
  s.lights[2].direction[2] = 0.1f;
  refuses(s, "\"lights[2].direction\" has z = 0.1");
  s = ok;
  s.lights[0].intensity_dn = std::nanf("");
  refuses(s, "\"lights[0].intensity_dn\"");
  s = ok;
  s.crosstalk[0][0] = 0.0f;
  refuses(s, "crosstalk");
}

TEST_CASE("lights file: files round-trip; errors start with the path") {
  const auto dir = tool_test::fresh_dir("lights_files");
  lcg rng{99u};
  const light_set s = random_lights(rng, true);
  const std::string path = (dir / "lights.json").string();
  REQUIRE(ridgeline::io::write_lights_file(path, s).ok());
  light_set back;
  REQUIRE(ridgeline::io::read_lights_file(path, back).ok());
  CHECK(back.lights[2].intensity_dn == s.lights[2].intensity_dn);
  CHECK(back.crosstalk[0][1] == s.crosstalk[0][1]);

  tool_test::write_file(dir / "bad.json", replaced(good, "[0.5, 0, -1]", "[0.5, 0, 1]"));
  const outcome b = ridgeline::io::read_lights_file((dir / "bad.json").string(), back);
  CHECK(b.code == ridgeline::status::bad_format);
  CHECK(b.error.rfind((dir / "bad.json").string() + ": field \"lights[0].direction\"", 0) == 0);
  tool_test::write_file(dir / "empty.json", std::string());
  const outcome e = ridgeline::io::read_lights_file((dir / "empty.json").string(), back);
  CHECK(e.code == ridgeline::status::truncated);
  CHECK(e.error.find("empty file") != std::string::npos);
  const outcome m = ridgeline::io::read_lights_file((dir / "missing.json").string(), back);
  CHECK(m.code == ridgeline::status::io_error);
  CHECK(m.error.find("missing.json: cannot open") != std::string::npos);
  light_set bad = s;
  bad.lights[0].backscatter_dn = -1.0f;
  const outcome w = ridgeline::io::write_lights_file((dir / "w.json").string(), bad);
  CHECK(w.error.rfind((dir / "w.json").string() + ": ", 0) == 0);
  CHECK_FALSE(std::filesystem::exists(dir / "w.json"));
}

}  // TEST_SUITE("io")
