// `ridgeline photometric` run as a child process: a lights file written here by hand (the
// issue's Interfaces), images of a random surface rendered here from the light model in double,
// normals.pfm read back and checked against the surface's normals; the attenuation with
// --calib; bad inputs exit 1 naming the file.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/pfm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/sim/rng.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

// Everything in a namespace of its own, apart from the other tool tests' helpers.
namespace photometric_cli_test {

namespace {

namespace fs = std::filesystem;
namespace io = ridgeline::io;
using tool_test::run_result;
using tool_test::run_tool;

constexpr double kPi = 3.14159265358979323846;

struct light {
  double dir[3];
  double intensity, backscatter, attenuation;
};

struct scene {
  light l[3];
  double D = 400.0;
  int bits = 8;
  std::int32_t w = 64, h = 48;
  ridgeline::calib::camera_intrinsics cam;
};

scene random_scene(ridgeline::sim::rng& g, int bits) {
  scene s;
  s.bits = bits;
  const double maxv = std::ldexp(1.0, bits) - 1.0;
  const double a0 = g.uniform(0.0, 2.0 * kPi);
  for (int k = 0; k < 3; ++k) {
    const double t = g.uniform(20.0, 50.0) * kPi / 180.0;
    const double az = a0 + k * 2.0 * kPi / 3.0 + g.uniform(-20.0, 20.0) * kPi / 180.0;
    s.l[k] = light{{std::sin(t) * std::cos(az), std::sin(t) * std::sin(az), -std::cos(t)},
                   g.uniform(0.45, 0.6) * maxv, g.uniform(0.01, 0.05) * maxv, g.uniform(0.0005, 0.003)};
  }
  s.l[2].attenuation = 0.0;  // different per channel: ignoring it biases the normals
  s.D = g.uniform(250.0, 600.0);
  s.cam.fx_px = s.cam.fy_px = g.uniform(40.0, 70.0);  // a wide view: ranges vary over the image
  s.cam.cx_px = s.w / 2.0 - 0.5;
  s.cam.cy_px = s.h / 2.0 - 0.5;
  return s;
}

std::string lights_json(const scene& s) {
  std::string j = "{\"format\": \"ridgeline-lights\", \"version\": 1, \"working_distance_mm\": " +
                  std::to_string(s.D) + ", \"lights\": [";
  const char* names[3] = {"r", "g", "b"};
  for (int k = 0; k < 3; ++k) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%s{\"channel\": \"%s\", \"direction\": [%.9f, %.9f, %.9f], \"intensity_dn\": %.6f, "
                  "\"backscatter_dn\": %.6f, \"attenuation_per_mm\": %.9f}",
                  k ? ", " : "", names[k], s.l[k].dir[0], s.l[k].dir[1], s.l[k].dir[2], s.l[k].intensity,
                  s.l[k].backscatter, s.l[k].attenuation);
    j += buf;
  }
  return j + "]}\n";
}

// The surface: a smooth bump field, normal per pixel (towards the camera), grey albedo.
void surface_normal(std::int32_t x, std::int32_t y, double n[3]) {
  const double gx = 0.35 * std::sin(0.21 * x + 0.4) + 0.15 * std::cos(0.13 * y);
  const double gy = 0.3 * std::cos(0.17 * y - 0.2) - 0.1 * std::sin(0.11 * x);
  const double len = std::sqrt(gx * gx + gy * gy + 1.0);
  n[0] = gx / len;
  n[1] = gy / len;
  n[2] = -1.0 / len;
}

// Renders the image: the pixel's surface point lies on its ray at the working-distance plane
// (range D |ray|) when `wet`, else at D.
std::vector<std::uint16_t> render(const scene& s, bool wet) {
  std::vector<std::uint16_t> px(static_cast<std::size_t>(s.w) * s.h * 3);
  const double maxv = std::ldexp(1.0, s.bits) - 1.0;
  for (std::int32_t y = 0; y < s.h; ++y)
    for (std::int32_t x = 0; x < s.w; ++x) {
      double n[3];
      surface_normal(x, y, n);
      const double xn = (x - s.cam.cx_px) / s.cam.fx_px, yn = (y - s.cam.cy_px) / s.cam.fy_px;
      const double r = wet ? s.D * std::sqrt(xn * xn + yn * yn + 1.0) : s.D;
      const double rho = 0.6 + 0.2 * std::sin(0.05 * (x + y));
      for (int k = 0; k < 3; ++k) {
        const double dot = s.l[k].dir[0] * n[0] + s.l[k].dir[1] * n[1] + s.l[k].dir[2] * n[2];
        const double a = std::exp(-s.l[k].attenuation * (r - s.D));
        const double v = s.l[k].backscatter + s.l[k].intensity * a * rho * std::fmax(0.0, dot);
        px[(static_cast<std::size_t>(y) * s.w + x) * 3 + k] =
            static_cast<std::uint16_t>(std::fmin(maxv, std::floor(v + 0.5)));
      }
    }
  return px;
}

void write_image(const fs::path& p, const scene& s, const std::vector<std::uint16_t>& px) {
  if (s.bits == 8) {
    std::vector<std::uint8_t> b(px.begin(), px.end());
    const auto v = ridgeline::rgb_view<std::uint8_t>(b.data(), s.w, s.h, 3 * s.w, 8);
    REQUIRE(io::write_ppm_file(p.string(), v).ok());
  } else {
    const auto v = ridgeline::rgb_view<std::uint16_t>(px.data(), s.w, s.h, 3 * s.w, s.bits);
    REQUIRE(io::write_ppm_file(p.string(), v).ok());
  }
}

void write_calib(const fs::path& p, const scene& s, std::int32_t w, std::int32_t h) {
  io::calibration_file f;
  f.method = "truth";
  f.cal.camera = s.cam;
  f.cal.image_width_px = w;
  f.cal.image_height_px = h;
  f.cal.laser_in_camera.n = Eigen::Vector3d(1.0, 0.0, 0.0);
  f.cal.laser_in_camera.d_mm = 10.0;
  REQUIRE(io::write_calibration_json_file(p.string(), f).ok());
}

// Median and worst angle (degrees) between normals.pfm and the surface; the count of NaN pixels.
struct pfm_check {
  double median_deg = 0.0, max_deg = 0.0;
  int nan = 0, valid = 0;
};

pfm_check check_pfm(const fs::path& p, const scene& s) {
  const io::pfm_read_result r = io::read_pfm_file(p.string());
  REQUIRE_MESSAGE(r.ok(), r.message);
  REQUIRE(r.image.channels == 3);
  REQUIRE(r.image.width_px == s.w);
  REQUIRE(r.image.height_px == s.h);
  pfm_check c;
  std::vector<double> errs;
  for (std::int32_t y = 0; y < s.h; ++y)
    for (std::int32_t x = 0; x < s.w; ++x) {
      const float* v = &r.image.samples[(static_cast<std::size_t>(y) * s.w + x) * 3];
      if (std::isnan(v[0])) {
        CHECK((std::isnan(v[1]) && std::isnan(v[2])));
        ++c.nan;
        continue;
      }
      double n[3];
      surface_normal(x, y, n);
      CHECK(std::fabs(std::sqrt(double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2]) - 1.0) < 1e-5);
      const double dot = n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
      errs.push_back(std::acos(std::fmin(1.0, dot)) * 180.0 / kPi);
      ++c.valid;
    }
  std::sort(errs.begin(), errs.end());
  if (!errs.empty()) {
    c.median_deg = errs[errs.size() / 2];
    c.max_deg = errs.back();
  }
  return c;
}

run_result photometric(const fs::path& d, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args{"photometric", "--lights", (d / "lights.json").string(), "--image",
                                (d / "image.ppm").string(), "--out", (d / "out").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_tool(args);
}

}  // namespace

TEST_CASE("photometric cli: normals of random surfaces and light sets, 8 and 16 bit") {
  ridgeline::sim::rng g(0x9e0f15u);
  for (int trial = 0; trial < 4; ++trial) {
    scene s = random_scene(g, trial % 2 ? 16 : 8);
    for (auto& l : s.l) l.attenuation = 0.0;
    const fs::path d = tool_test::fresh_dir("photometric_" + std::to_string(trial));
    tool_test::write_file(d / "lights.json", lights_json(s));
    write_image(d / "image.ppm", s, render(s, false));
    const run_result r = photometric(d, {"--pixelwise"});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.out.find("valid") != std::string::npos);
    const pfm_check c = check_pfm(d / "out" / "normals.pfm", s);
    // The default 3 x 3 mean: on this curved surface the median within a fraction of a degree; the
    // worst at the image border, where the neighbourhood is one-sided (a half-pixel shift).
    const run_result rm = photometric(d);
    REQUIRE_MESSAGE(rm.status == 0, rm.err);
    const pfm_check cm = check_pfm(d / "out" / "normals.pfm", s);
    CHECK(cm.valid >= c.valid * 95 / 100);
    CHECK(cm.median_deg < (s.bits == 8 ? 1.0 : 0.3));
    CHECK(cm.max_deg < (s.bits == 8 ? 4.0 : 3.0));
    // Every light reaches this surface (slopes below 25 degrees, lights 20-50 degrees off axis
    // and 120 apart in azimuth, rarely grazing): most pixels are solved.
    CHECK(c.valid > s.w * s.h * 8 / 10);
    CHECK(c.median_deg < (s.bits == 8 ? 1.0 : 0.05));
    CHECK(c.max_deg < (s.bits == 8 ? 5.0 : 0.5));
    const std::string png = tool_test::read_file(d / "out" / "normals.png");
    REQUIRE(png.size() > 8);
    CHECK(png.substr(1, 3) == "PNG");
  }
}

TEST_CASE("photometric cli: --calib corrects the attenuation along each pixel's ray") {
  ridgeline::sim::rng g(0xa77e0u);
  for (int trial = 0; trial < 2; ++trial) {
    const scene s = random_scene(g, 16);
    const fs::path d = tool_test::fresh_dir("photometric_calib_" + std::to_string(trial));
    tool_test::write_file(d / "lights.json", lights_json(s));
    write_image(d / "image.ppm", s, render(s, true));
    write_calib(d / "camera.json", s, s.w, s.h);
    const run_result with = photometric(d, {"--calib", (d / "camera.json").string(), "--pixelwise"});
    REQUIRE_MESSAGE(with.status == 0, with.err);
    const pfm_check a = check_pfm(d / "out" / "normals.pfm", s);
    const run_result without = photometric(d, {"--pixelwise"});
    REQUIRE_MESSAGE(without.status == 0, without.err);
    const pfm_check b = check_pfm(d / "out" / "normals.pfm", s);
    CHECK(a.median_deg < 0.1);
    CHECK(a.max_deg < 0.5);
    CHECK(b.max_deg > 4.0 * a.max_deg);
  }
}

TEST_CASE("photometric cli: bad input exits 1 naming the file") {
  ridgeline::sim::rng g(3);
  scene s = random_scene(g, 8);
  const fs::path d = tool_test::fresh_dir("photometric_bad");
  tool_test::write_file(d / "lights.json", lights_json(s));
  write_image(d / "image.ppm", s, render(s, false));

  // Missing and malformed lights files.
  run_result r = run_tool({"photometric", "--lights", (d / "none.json").string(), "--image",
                           (d / "image.ppm").string(), "--out", (d / "out").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("none.json") != std::string::npos);
  tool_test::write_file(d / "broken.json", "{\"format\": \"ridgeline-lights\", \"version\": 1,");
  r = run_tool({"photometric", "--lights", (d / "broken.json").string(), "--image", (d / "image.ppm").string(),
                "--out", (d / "out").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("broken.json") != std::string::npos);

  // Coplanar lights (all three directions in the plane x = 0): ill-conditioned.
  scene cop = s;
  const double t[3] = {-0.6, 0.1, 0.7};
  for (int k = 0; k < 3; ++k) {
    cop.l[k].dir[0] = 0.0;
    cop.l[k].dir[1] = std::sin(t[k]);
    cop.l[k].dir[2] = -std::cos(t[k]);
  }
  tool_test::write_file(d / "coplanar.json", lights_json(cop));
  r = run_tool({"photometric", "--lights", (d / "coplanar.json").string(), "--image", (d / "image.ppm").string(),
                "--out", (d / "out").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("coplanar.json") != std::string::npos);
  CHECK(r.err.find("ill-conditioned") != std::string::npos);

  // A grey image, a truncated image.
  tool_test::write_file(d / "grey.pgm", std::string("P5 2 2 255\n\x01\x02\x03\x04", 15));
  r = run_tool({"photometric", "--lights", (d / "lights.json").string(), "--image", (d / "grey.pgm").string(),
                "--out", (d / "out").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("grey.pgm") != std::string::npos);
  const std::string full = tool_test::read_file(d / "image.ppm");
  tool_test::write_file(d / "short.ppm", full.substr(0, full.size() / 2));
  r = run_tool({"photometric", "--lights", (d / "lights.json").string(), "--image", (d / "short.ppm").string(),
                "--out", (d / "out").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("short.ppm") != std::string::npos);

  // An image size that is not the calibration's.
  write_calib(d / "camera.json", s, s.w + 1, s.h);
  r = photometric(d, {"--calib", (d / "camera.json").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("image.ppm") != std::string::npos);
  CHECK(r.err.find("camera.json") != std::string::npos);
  tool_test::write_file(d / "camera_bad.json", "not json");
  r = photometric(d, {"--calib", (d / "camera_bad.json").string()});
  CHECK(r.status == 1);
  CHECK(r.err.find("camera_bad.json") != std::string::npos);

  // Usage errors: status 2.
  CHECK(run_tool({"photometric", "--lights", (d / "lights.json").string(), "--image", (d / "image.ppm").string()}).status == 2);
  CHECK(run_tool({"photometric", "--bogus"}).status == 2);
  const run_result help = run_tool({"help", "photometric"});
  CHECK(help.status == 0);
  CHECK(help.out.find("normals.pfm") != std::string::npos);
}

}  // namespace photometric_cli_test
