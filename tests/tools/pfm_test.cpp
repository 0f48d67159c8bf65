// The Portable Float Map writer and reader of the io library: rows from the bottom up in the
// file and from the top down in memory, NaN and infinities bit for bit, both byte orders, and
// one precise error per kind of bad input.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "ridgeline/io/pfm.hpp"
#include "tool_test_support.hpp"

using ridgeline::io::pfm_errc;
using ridgeline::io::pfm_read_result;
using ridgeline::io::read_pfm;

namespace pfm_test {

pfm_read_result parse(const std::string& s) { return read_pfm(s.data(), s.size()); }

std::string bytes(std::initializer_list<int> v) {
  std::string s;
  for (int b : v) s.push_back(static_cast<char>(b));
  return s;
}

std::uint32_t bits_of(float f) {
  std::uint32_t b = 0;
  std::memcpy(&b, &f, 4);
  return b;
}

void check_fails(const std::string& file, pfm_errc code, const std::string& reason) {
  const pfm_read_result r = parse(file);
  CHECK_FALSE(r.ok());
  CHECK(r.error == code);
  CHECK_MESSAGE(r.message.find(reason) != std::string::npos, "message: " << r.message);
  CHECK(r.image.samples.empty());
}

std::vector<std::uint8_t> encode(std::int32_t w, std::int32_t h, int ch, const std::vector<float>& v) {
  std::vector<std::uint8_t> out;
  REQUIRE(ridgeline::io::encode_pfm(w, h, ch, v.data(), v.size(), out).ok());
  return out;
}

}  // namespace pfm_test

using namespace pfm_test;

TEST_SUITE("io") {

TEST_CASE("pfm: the writer puts the bottom row first, little-endian, after \"Pf\" and scale -1") {
  // Top row {1, 2}, bottom row {-2, 0.5}; their IEEE-754 patterns are 0x3f800000, 0x40000000,
  // 0xc0000000 and 0x3f000000.
  const std::vector<std::uint8_t> out = encode(2, 2, 1, {1.0f, 2.0f, -2.0f, 0.5f});
  const std::string header = "Pf\n2 2\n-1.0\n";
  REQUIRE(out.size() == header.size() + 16);
  CHECK(std::string(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(header.size())) == header);
  CHECK(std::string(out.begin() + static_cast<std::ptrdiff_t>(header.size()), out.end()) ==
        bytes({0, 0, 0, 0xc0, 0, 0, 0, 0x3f, 0, 0, 0x80, 0x3f, 0, 0, 0, 0x40}));

  // Three channels: "PF", pixels of R, G, B; 1 x 2 image, top pixel (1, 2, -2), bottom (0.5, 0, -0).
  const std::vector<std::uint8_t> rgb = encode(1, 2, 3, {1.0f, 2.0f, -2.0f, 0.5f, 0.0f, -0.0f});
  const std::string h3 = "PF\n1 2\n-1.0\n";
  CHECK(std::string(rgb.begin(), rgb.begin() + static_cast<std::ptrdiff_t>(h3.size())) == h3);
  CHECK(std::string(rgb.begin() + static_cast<std::ptrdiff_t>(h3.size()), rgb.end()) ==
        bytes({0, 0, 0, 0x3f, 0, 0, 0, 0, 0, 0, 0, 0x80, 0, 0, 0x80, 0x3f, 0, 0, 0, 0x40, 0, 0, 0, 0xc0}));
}

TEST_CASE("pfm: random images round-trip bit for bit, NaN and infinities included") {
  std::uint32_t state = 99u;
  auto next = [&]() {
    state = state * 1664525u + 1013904223u;
    return state >> 8;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (int trial = 0; trial < 12; ++trial) {
    const int ch = (trial & 1) ? 3 : 1;
    const std::int32_t w = 1 + static_cast<std::int32_t>(next() % 11);
    const std::int32_t h = 1 + static_cast<std::int32_t>(next() % 7);
    std::vector<float> v(static_cast<std::size_t>(w * h * ch));
    for (float& f : v) {
      const std::uint32_t k = next() % 10;
      f = k == 0 ? nan : (k == 1 ? -inf : static_cast<float>(static_cast<int>(next() % 20001) - 10000) / 37.0f);
    }
    const std::vector<std::uint8_t> out = encode(w, h, ch, v);
    const pfm_read_result r = read_pfm(out.data(), out.size());
    REQUIRE(r.ok());
    CHECK(r.image.width_px == w);
    CHECK(r.image.height_px == h);
    CHECK(r.image.channels == ch);
    CHECK(r.image.little_endian);
    CHECK(r.image.scale == 1.0f);
    REQUIRE(r.image.samples.size() == v.size());
    for (std::size_t i = 0; i < v.size(); ++i) CHECK(bits_of(r.image.samples[i]) == bits_of(v[i]));
    CHECK(std::isnan(r.image.samples[0]) == std::isnan(v[0]));
  }
}

TEST_CASE("pfm: a big-endian file (positive scale) is read top row first, the scale reported") {
  // 1 x 2, one channel: the file's first row is the bottom one.
  const pfm_read_result r = parse("Pf\n1 2\n2.5\n" + bytes({0x40, 0, 0, 0, 0x3f, 0x80, 0, 0}));
  REQUIRE(r.ok());
  CHECK_FALSE(r.image.little_endian);
  CHECK(r.image.scale == 2.5f);
  CHECK(r.image.samples == std::vector<float>{1.0f, 2.0f});
  // Three channels, 2 x 1, big-endian; a NaN pattern survives.
  const pfm_read_result c = parse("PF 2 1 1\n" + bytes({0x3f, 0x80, 0, 0, 0x7f, 0xc0, 0, 1, 0xc0, 0, 0, 0,
                                                         0, 0, 0, 0, 0x3f, 0, 0, 0, 0x40, 0, 0, 0}));
  REQUIRE(c.ok());
  CHECK(c.image.channels == 3);
  CHECK(c.image.samples[0] == 1.0f);
  CHECK(bits_of(c.image.samples[1]) == 0x7fc00001u);
  CHECK(c.image.samples[2] == -2.0f);
  CHECK(c.image.samples[4] == 0.5f);
  CHECK(c.image.samples[5] == 2.0f);
  // A little-endian scale with another magnitude, CR as the whitespace, trailing bytes ignored.
  const pfm_read_result l = parse("Pf\r1\r1\r-0.5\r" + bytes({0, 0, 0x80, 0x3f}) + "junk");
  REQUIRE(l.ok());
  CHECK(l.image.little_endian);
  CHECK(l.image.scale == 0.5f);
  CHECK(l.image.samples == std::vector<float>{1.0f});
}

TEST_CASE("pfm: every kind of bad input is named") {
  check_fails("", pfm_errc::empty, "empty file (no PFM header)");
  CHECK(read_pfm(nullptr, 5).error == pfm_errc::empty);
  check_fails("P6\n1 1\n255\nabc", pfm_errc::bad_magic, "a netpbm image (magic \"P6\"), not a PFM");
  check_fails("PX 1 1 -1\n", pfm_errc::bad_magic, "not a PFM file: it starts with 'P' 'X'");
  check_fails("P", pfm_errc::bad_magic, "too short");
  check_fails("PF1 1 -1\n", pfm_errc::bad_magic, "\"PF\" is followed by '1'");
  check_fails("PF", pfm_errc::bad_header, "header ends after the magic number");
  check_fails("Pf\n", pfm_errc::bad_header, "header ends before the width");
  check_fails("Pf\n# c\n1 1\n-1\n", pfm_errc::bad_header, "a comment before the width");
  check_fails("Pf\n-1 1\n-1\n", pfm_errc::bad_header, "expected the width (a decimal number), found '-'");
  check_fails("Pf\n1x 1\n-1\n", pfm_errc::bad_header, "unexpected 'x' after the width");
  check_fails("Pf\n1", pfm_errc::bad_header, "header ends after the width");
  check_fails("Pf\n1 1", pfm_errc::bad_header, "header ends after the height");
  check_fails("Pf\n1 1\n", pfm_errc::bad_header, "header ends before the scale");
  check_fails("Pf\n0 1\n-1\n", pfm_errc::bad_size, "width is 0");
  check_fails("Pf\n1 0\n-1\n", pfm_errc::bad_size, "height is 0");
  check_fails("Pf\n70000 1\n-1\n", pfm_errc::too_large, "width 70000 exceeds the limit of 65535 px");
  check_fails("Pf\n8192 8193\n-1\n", pfm_errc::too_large, "more than the limit of 67108864");
  check_fails("Pf\n1 1\n0\n" + std::string(4, '\0'), pfm_errc::bad_scale, "scale \"0\" is not a finite non-zero");
  check_fails("Pf\n1 1\nnan\n" + std::string(4, '\0'), pfm_errc::bad_scale, "scale \"nan\"");
  check_fails("Pf\n1 1\n-1e999\n" + std::string(4, '\0'), pfm_errc::bad_scale, "scale \"-1e999\"");
  check_fails("Pf\n1 1\n-1.0x\n" + std::string(4, '\0'), pfm_errc::bad_scale, "scale \"-1.0x\"");
  check_fails("Pf\n1 1\n--1\n" + std::string(4, '\0'), pfm_errc::bad_scale, "scale \"--1\"");
  check_fails("Pf\n2 2\n-1.0\n" + std::string(15, '\0'), pfm_errc::truncated,
              "truncated float data: expected 16 bytes, found 15");
  check_fails("PF\n640 480\n-1.0\n" + std::string(1000, '\0'), pfm_errc::truncated,
              "expected 3686400 bytes, found 1000");
  check_fails("Pf\n1 1\n-1.0", pfm_errc::truncated, "expected 4 bytes, found 0");
  // The maximum size passes the header checks; the missing 768 MiB are not allocated.
  check_fails("PF\n8192 8192\n-1\n", pfm_errc::truncated, "expected 805306368 bytes, found 0");
  CHECK(std::string(to_string(pfm_errc::bad_scale)) == "bad scale");
  CHECK(to_status(pfm_errc::truncated) == ridgeline::status::truncated);
  CHECK(to_status(pfm_errc::bad_scale) == ridgeline::status::bad_format);
  CHECK(to_status(pfm_errc::unreadable) == ridgeline::status::io_error);
  CHECK(to_status(pfm_errc::too_large) == ridgeline::status::too_large);
}

TEST_CASE("pfm: every truncation of a valid file fails cleanly") {
  const std::vector<std::uint8_t> file = encode(3, 2, 3, std::vector<float>(18, 0.25f));
  REQUIRE(read_pfm(file.data(), file.size()).ok());
  for (std::size_t n = 0; n < file.size(); ++n) {
    const std::vector<std::uint8_t> prefix(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(n));
    const pfm_read_result r = read_pfm(prefix.data(), prefix.size());
    CHECK_FALSE(r.ok());
    CHECK_FALSE(r.message.empty());
  }
}

TEST_CASE("pfm: the writer refuses bad arguments and leaves the output unchanged") {
  const std::vector<float> v(6, 1.0f);
  std::vector<std::uint8_t> out;
  const ridgeline::io::outcome c2 = ridgeline::io::encode_pfm(3, 1, 2, v.data(), v.size(), out);
  CHECK(c2.code == ridgeline::status::invalid_argument);
  CHECK(c2.error.find("1 or 3 channels, not 2") != std::string::npos);
  CHECK_FALSE(ridgeline::io::encode_pfm(0, 1, 1, v.data(), 0, out).ok());
  CHECK_FALSE(ridgeline::io::encode_pfm(2, -1, 1, v.data(), 6, out).ok());
  CHECK_FALSE(ridgeline::io::encode_pfm(70000, 1, 1, v.data(), 70000, out).ok());
  const ridgeline::io::outcome n = ridgeline::io::encode_pfm(2, 1, 3, v.data(), 5, out);
  CHECK(n.error.find("expected 6 samples (2 x 1 x 3), got 5") != std::string::npos);
  CHECK_FALSE(ridgeline::io::encode_pfm(2, 1, 3, nullptr, 6, out).ok());
  CHECK(out.empty());
}

TEST_CASE("pfm: files round-trip, and unreadable files are reported") {
  const auto dir = tool_test::fresh_dir("pfm_files");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<float> v = {1.5f, nan, -3.0f, 400.25f, nan, 0.0f};
  const std::string path = (dir / "depth.pfm").string();
  REQUIRE(ridgeline::io::write_pfm_file(path, 3, 2, 1, v.data(), v.size()).ok());
  const pfm_read_result r = ridgeline::io::read_pfm_file(path);
  REQUIRE(r.ok());
  REQUIRE(r.image.samples.size() == 6);
  for (std::size_t i = 0; i < v.size(); ++i) CHECK(bits_of(r.image.samples[i]) == bits_of(v[i]));

  tool_test::write_file(dir / "empty.pfm", std::string());
  CHECK(ridgeline::io::read_pfm_file((dir / "empty.pfm").string()).error == pfm_errc::empty);
  const pfm_read_result missing = ridgeline::io::read_pfm_file((dir / "nope.pfm").string());
  CHECK(missing.error == pfm_errc::unreadable);
  CHECK(missing.message.find("No such file") != std::string::npos);
  const pfm_read_result d = ridgeline::io::read_pfm_file(dir.string());
  CHECK(d.error == pfm_errc::unreadable);
  CHECK_FALSE(d.message.empty());
  const ridgeline::io::outcome w =
      ridgeline::io::write_pfm_file((dir / "no_dir" / "x.pfm").string(), 3, 2, 1, v.data(), v.size());
  CHECK(w.code == ridgeline::status::io_error);
  CHECK(w.error.find("cannot create") != std::string::npos);
}

}  // TEST_SUITE("io")
