// The PGM reader and writer of the io library: good files of every sample width, the header
// rules of the netpbm specification, one precise error per kind of bad input, and robustness
// against every truncation and many mutations of a valid file.
#include <doctest/doctest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/pgm.hpp"
#include "tool_test_support.hpp"

using ridgeline::image_view;
using ridgeline::io::pgm_errc;
using ridgeline::io::pgm_read_result;
using ridgeline::io::read_pgm;
using ridgeline::io::read_pgm_file;

namespace {

pgm_read_result parse(const std::string& s) { return read_pgm(s.data(), s.size()); }

std::string bytes(std::initializer_list<int> v) {
  std::string s;
  for (int b : v) s.push_back(static_cast<char>(b));
  return s;
}

// The error code and message of a buffer that must fail.
void check_fails(const std::string& file, pgm_errc code, const std::string& reason) {
  const pgm_read_result r = parse(file);
  CHECK_FALSE(r.ok());
  CHECK(r.error == code);
  CHECK_MESSAGE(r.message.find(reason) != std::string::npos, "message: " << r.message);
  CHECK(r.image.pixels8.empty());
  CHECK(r.image.pixels16.empty());
}

}  // namespace

TEST_SUITE("io") {

TEST_CASE("pgm: an 8-bit image is read with its size, maxval, bit depth and samples") {
  const pgm_read_result r = parse("P5\n3 2\n255\n" + bytes({0, 1, 2, 253, 254, 255}));
  REQUIRE(r.ok());
  CHECK(r.message.empty());
  CHECK(r.image.width_px == 3);
  CHECK(r.image.height_px == 2);
  CHECK(r.image.maxval == 255);
  CHECK(r.image.bit_depth == 8);
  CHECK_FALSE(r.image.wide());
  CHECK(r.image.pixels8 == std::vector<std::uint8_t>{0, 1, 2, 253, 254, 255});
  CHECK(r.image.pixels16.empty());
  const image_view<std::uint8_t> v = r.image.view8();
  CHECK(v.width_px() == 3);
  CHECK(v.height_px() == 2);
  CHECK(v.bit_depth() == 8);
  CHECK(v.at(2, 1) == 255);
  CHECK(r.image.view16().empty());
}

TEST_CASE("pgm: a 16-bit image is big-endian, and maxval sets the bit depth") {
  const pgm_read_result r =
      parse("P5\n2 2\n4095\n" + bytes({0x0f, 0xff, 0x01, 0x02, 0x00, 0x00, 0x08, 0x00}));
  REQUIRE(r.ok());
  CHECK(r.image.wide());
  CHECK(r.image.maxval == 4095);
  CHECK(r.image.bit_depth == 12);
  CHECK(r.image.pixels8.empty());
  CHECK(r.image.pixels16 == std::vector<std::uint16_t>{4095, 258, 0, 2048});
  const image_view<std::uint16_t> v = r.image.view16();
  CHECK(v.bit_depth() == 12);
  CHECK(v.at(1, 0) == 258);
  CHECK(r.image.view8().empty());

  const pgm_read_result full = parse("P5 1 1 65535\n" + bytes({0xff, 0xfe}));
  REQUIRE(full.ok());
  CHECK(full.image.bit_depth == 16);
  CHECK(full.image.pixels16[0] == 65534);

  // 256 is the first maxval with 2-byte samples; 255 the last with 1-byte samples.
  const pgm_read_result two = parse("P5 1 1 256\n" + bytes({0x01, 0x00}));
  REQUIRE(two.ok());
  CHECK(two.image.wide());
  CHECK(two.image.bit_depth == 9);
  CHECK(two.image.pixels16[0] == 256);
}

TEST_CASE("pgm: bit depth is the number of bits of maxval") {
  using ridgeline::io::bit_depth_for_maxval;
  CHECK(bit_depth_for_maxval(0) == 0);
  CHECK(bit_depth_for_maxval(1) == 1);
  CHECK(bit_depth_for_maxval(255) == 8);
  CHECK(bit_depth_for_maxval(256) == 9);
  CHECK(bit_depth_for_maxval(1023) == 10);
  CHECK(bit_depth_for_maxval(4095) == 12);
  CHECK(bit_depth_for_maxval(65535) == 16);
  const pgm_read_result r = parse("P5 2 1 1\n" + bytes({0, 1}));
  REQUIRE(r.ok());
  CHECK(r.image.bit_depth == 1);
}

TEST_CASE("pgm: comments and every kind of whitespace in the header") {
  const std::string data = bytes({10, 20, 30, 40});
  // Comments before each number, CR, TAB and blanks as separators.
  const pgm_read_result a = parse("P5\n# made by a test\n#another\n2\t# width\r\n 2 #height\n#x\n255\n" + data);
  REQUIRE(a.ok());
  CHECK(a.image.width_px == 2);
  CHECK(a.image.height_px == 2);
  CHECK(a.image.pixels8 == std::vector<std::uint8_t>{10, 20, 30, 40});
  // A comment right after the magic, and one right after the maxval digits: its LF is the
  // single whitespace before the raster (as libnetpbm reads it).
  const pgm_read_result b = parse("P5#magic\n2 2 255#last\n" + data);
  REQUIRE(b.ok());
  CHECK(b.image.pixels8 == std::vector<std::uint8_t>{10, 20, 30, 40});
  // A comment ending with CR.
  const pgm_read_result c = parse("P5 2 2 #c\r255\r" + data);
  REQUIRE(c.ok());
  CHECK(c.image.pixels8 == std::vector<std::uint8_t>{10, 20, 30, 40});
}

TEST_CASE("pgm: exactly one whitespace byte after maxval, the rest is pixel data") {
  // "\n#" after maxval: the '#' is the first sample, not a comment.
  const pgm_read_result r = parse("P5 1 2 255\n#\n");
  REQUIRE(r.ok());
  CHECK(r.image.pixels8 == std::vector<std::uint8_t>{'#', '\n'});
  // A second whitespace byte is data too.
  const pgm_read_result s = parse("P5 2 1 255\n\n\x07");
  REQUIRE(s.ok());
  CHECK(s.image.pixels8 == std::vector<std::uint8_t>{'\n', 7});
}

TEST_CASE("pgm: of several concatenated images only the first is read") {
  const std::string first = "P5 2 1 255\n" + bytes({1, 2});
  const std::string second = "P5 3 1 255\n" + bytes({3, 4, 5});
  const pgm_read_result r = parse(first + second);
  REQUIRE(r.ok());
  CHECK(r.image.width_px == 2);
  CHECK(r.image.pixels8 == std::vector<std::uint8_t>{1, 2});
}

TEST_CASE("pgm: wrong magic numbers") {
  check_fails("P2\n2 2\n255\n1 2 3 4\n", pgm_errc::bad_magic, "P2");
  check_fails("P6\n2 2\n255\n" + std::string(12, 'x'), pgm_errc::bad_magic, "PPM");
  check_fails("P4\n8 1\n" + std::string(1, 'x'), pgm_errc::bad_magic, "PBM");
  check_fails("P7\nWIDTH 1\n", pgm_errc::bad_magic, "PAM");
  check_fails("GIF89a", pgm_errc::bad_magic, "not a PGM");
  check_fails("\x89PNG", pgm_errc::bad_magic, "0x89");
  check_fails("P", pgm_errc::bad_magic, "too short");
  check_fails("P52 2 255\n", pgm_errc::bad_magic, "followed by '2'");
  check_fails("p5 2 2 255\n", pgm_errc::bad_magic, "not a PGM");
}

TEST_CASE("pgm: empty input") {
  check_fails("", pgm_errc::empty, "empty");
  const pgm_read_result r = read_pgm(nullptr, 0);
  CHECK(r.error == pgm_errc::empty);
  const pgm_read_result n = read_pgm(nullptr, 100);  // a null buffer is empty, whatever its size
  CHECK(n.error == pgm_errc::empty);
}

TEST_CASE("pgm: bad or missing header numbers") {
  check_fails("P5", pgm_errc::bad_header, "header ends after the magic");
  check_fails("P5\n", pgm_errc::bad_header, "header ends before the width");
  check_fails("P5 # only a comment", pgm_errc::bad_header, "before the width");
  check_fails("P5\n3", pgm_errc::bad_header, "header ends after the width");
  check_fails("P5\n3\n", pgm_errc::bad_header, "header ends before the height");
  check_fails("P5\n3 2\n", pgm_errc::bad_header, "header ends before the maxval");
  check_fails("P5\n-3 2\n255\n", pgm_errc::bad_header, "expected the width");
  check_fails("P5\n3 +2\n255\n", pgm_errc::bad_header, "expected the height");
  check_fails("P5\n3 2\nmax\n", pgm_errc::bad_header, "expected the maxval");
  check_fails("P5\n3x 2\n255\n", pgm_errc::bad_header, "unexpected 'x' after the width");
  check_fails("P5\n3 2.5\n255\n", pgm_errc::bad_header, "after the height");
  check_fails("P5\n1 1\n255x", pgm_errc::bad_header, "after the maxval");
  check_fails("P5\n1 1\n255\x01\x02", pgm_errc::bad_header, "byte 0x01");
}

TEST_CASE("pgm: maxval 0 and above 65535") {
  check_fails("P5\n4 4\n0\n" + std::string(16, 'x'), pgm_errc::bad_maxval, "maxval 0 ");
  check_fails("P5\n1 1\n65536\n\x01\x02", pgm_errc::bad_maxval, "maxval 65536");
  check_fails("P5\n1 1\n99999999999999999999999999999999\n", pgm_errc::bad_maxval, "outside 1..65535");
}

TEST_CASE("pgm: zero and absurd sizes are refused before anything is allocated") {
  check_fails("P5\n0 480\n255\n", pgm_errc::bad_size, "width is 0");
  check_fails("P5\n640 0\n255\n", pgm_errc::bad_size, "height is 0");
  check_fails("P5\n100000 100000\n255\n", pgm_errc::too_large, "width 100000 exceeds the limit of 65535");
  check_fails("P5\n10 65536\n255\n", pgm_errc::too_large, "height 65536");
  check_fails("P5\n18446744073709551617 1\n255\n", pgm_errc::too_large, "width 18446744073709551617");
  check_fails("P5\n65535 65535\n65535\n", pgm_errc::too_large, "more than the limit of 268435456");
  check_fails("P5\n16384 16385\n255\n", pgm_errc::too_large, "268451840 pixels");
  // 2^28 pixels is allowed by the header checks; the missing data is then found without
  // allocating 512 MiB.
  check_fails("P5\n16384 16384\n65535\n", pgm_errc::truncated, "expected 536870912 bytes, found 0");
}

TEST_CASE("pgm: truncated pixel data says how many bytes were expected and found") {
  check_fails("P5\n3 2\n255\n" + bytes({1, 2, 3, 4, 5}), pgm_errc::truncated,
              "truncated pixel data: expected 6 bytes, found 5");
  check_fails("P5\n3 2\n1023\n" + bytes({0, 1, 0, 2, 0, 3, 0}), pgm_errc::truncated,
              "expected 12 bytes, found 7");
  check_fails("P5\n640 480\n255\n" + std::string(1000, '\0'), pgm_errc::truncated,
              "expected 307200 bytes, found 1000");
  check_fails("P5\n2 2\n255\n", pgm_errc::truncated, "expected 4 bytes, found 0");
  check_fails("P5\n2 2\n255", pgm_errc::truncated, "expected 4 bytes, found 0");
}

TEST_CASE("pgm: a sample above maxval is an error") {
  check_fails("P5\n2 1\n100\n" + bytes({100, 101}), pgm_errc::bad_sample, "sample 101 at x 1, y 0");
  check_fails("P5\n1 2\n4095\n" + bytes({0x0f, 0xff, 0x10, 0x00}), pgm_errc::bad_sample,
              "sample 4096 at x 0, y 1 exceeds maxval 4095");
}

TEST_CASE("pgm: every truncation of a valid file fails cleanly, mutations never crash") {
  std::string file = "P5\n# comment\n5 3\n4095\n";
  for (int i = 0; i < 15; ++i) file += bytes({(i * 7) & 0x0f, (i * 37) & 0xff});
  REQUIRE(parse(file).ok());
  for (std::size_t n = 0; n < file.size(); ++n) {
    // A copy of exactly n bytes, so that a read past the end is a sanitizer error.
    const std::vector<char> prefix(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(n));
    const pgm_read_result r = read_pgm(prefix.data(), prefix.size());
    CHECK_FALSE(r.ok());
    CHECK_FALSE(r.message.empty());
  }
  // Deterministic mutations of the header and the first samples.
  std::uint32_t state = 12345u;
  const char alphabet[] = "P5 \t\r\n#0123456789x\xff";
  for (int trial = 0; trial < 5000; ++trial) {
    std::vector<char> m(file.begin(), file.end());
    for (int k = 0; k < 3; ++k) {
      state = state * 1664525u + 1013904223u;
      const std::size_t pos = (state >> 8) % 40;
      state = state * 1664525u + 1013904223u;
      m[pos] = alphabet[(state >> 8) % (sizeof alphabet - 1)];
    }
    state = state * 1664525u + 1013904223u;
    m.resize(m.size() - (state >> 8) % 8);
    const pgm_read_result r = read_pgm(m.data(), m.size());
    if (r.ok()) {
      const std::size_t n = static_cast<std::size_t>(r.image.width_px) * static_cast<std::size_t>(r.image.height_px);
      CHECK((r.image.wide() ? r.image.pixels16.size() : r.image.pixels8.size()) == n);
      CHECK(r.image.bit_depth == ridgeline::io::bit_depth_for_maxval(r.image.maxval));
    } else {
      CHECK_FALSE(r.message.empty());
    }
  }
}

TEST_CASE("pgm: the writer's bytes, 8 and 16 bits") {
  const std::uint8_t p8[] = {0, 128, 255, 7, 8, 9};
  std::vector<std::uint8_t> out;
  REQUIRE(ridgeline::io::encode_pgm(image_view<std::uint8_t>(p8, 3, 2, 3), 255, out).ok());
  CHECK(std::string(out.begin(), out.end()) == "P5\n3 2\n255\n" + bytes({0, 128, 255, 7, 8, 9}));

  const std::uint16_t p16[] = {4095, 258, 0, 1};
  out.clear();
  REQUIRE(ridgeline::io::encode_pgm(image_view<std::uint16_t>(p16, 2, 2, 2, 12), 4095, out).ok());
  CHECK(std::string(out.begin(), out.end()) ==
        "P5\n2 2\n4095\n" + bytes({0x0f, 0xff, 0x01, 0x02, 0x00, 0x00, 0x00, 0x01}));

  // A strided view writes only its width.
  const std::uint8_t strided[] = {1, 2, 99, 3, 4, 99};
  out.clear();
  REQUIRE(ridgeline::io::encode_pgm(image_view<std::uint8_t>(strided, 2, 2, 3), 255, out).ok());
  CHECK(std::string(out.begin(), out.end()) == "P5\n2 2\n255\n" + bytes({1, 2, 3, 4}));

  // Refused, output unchanged.
  out.clear();
  CHECK_FALSE(ridgeline::io::encode_pgm(image_view<std::uint8_t>(p8, 3, 2, 3), 0, out).ok());
  CHECK_FALSE(ridgeline::io::encode_pgm(image_view<std::uint16_t>(p16, 2, 2, 2), 65536, out).ok());
  const ridgeline::io::outcome big = ridgeline::io::encode_pgm(image_view<std::uint8_t>(p8, 3, 2, 3), 200, out);
  CHECK_FALSE(big.ok());
  CHECK(big.error.find("sample 255") != std::string::npos);
  CHECK_FALSE(ridgeline::io::encode_pgm(image_view<std::uint8_t>(), 255, out).ok());
  CHECK(out.empty());
}

TEST_CASE("pgm: files round-trip, and unreadable files are reported") {
  const auto dir = tool_test::fresh_dir("pgm_files");
  const std::uint16_t p16[] = {0, 1000, 4095, 17, 2048, 3};
  const std::string f16 = (dir / "a16.pgm").string();
  REQUIRE(ridgeline::io::write_pgm_file(f16, image_view<std::uint16_t>(p16, 3, 2, 3, 12), 4095).ok());
  const pgm_read_result r16 = read_pgm_file(f16);
  REQUIRE(r16.ok());
  CHECK(r16.image.pixels16 == std::vector<std::uint16_t>(p16, p16 + 6));
  CHECK(r16.image.bit_depth == 12);

  const std::uint8_t p8[] = {5, 6, 7, 8};
  const std::string f8 = (dir / "a8.pgm").string();
  REQUIRE(ridgeline::io::write_pgm_file(f8, image_view<std::uint8_t>(p8, 4, 1, 4), 255).ok());
  const pgm_read_result r8 = read_pgm_file(f8);
  REQUIRE(r8.ok());
  CHECK(r8.image.pixels8 == std::vector<std::uint8_t>(p8, p8 + 4));

  // A file that announces more data than it has: found counts what is there.
  tool_test::write_file(dir / "short.pgm", "P5\n640 480\n255\n" + std::string(1000, 'x'));
  const pgm_read_result s = read_pgm_file((dir / "short.pgm").string());
  CHECK(s.error == pgm_errc::truncated);
  CHECK(s.message == "truncated pixel data: expected 307200 bytes, found 1000");

  tool_test::write_file(dir / "empty.pgm", std::string());
  CHECK(read_pgm_file((dir / "empty.pgm").string()).error == pgm_errc::empty);

  const pgm_read_result missing = read_pgm_file((dir / "does_not_exist.pgm").string());
  CHECK(missing.error == pgm_errc::unreadable);
  CHECK(missing.message.find("No such file") != std::string::npos);

  const pgm_read_result directory = read_pgm_file(dir.string());
  CHECK(directory.error == pgm_errc::unreadable);
  CHECK_FALSE(directory.message.empty());

  const ridgeline::io::outcome w =
      ridgeline::io::write_pgm_file((dir / "no_such_dir" / "x.pgm").string(),
                                      image_view<std::uint8_t>(p8, 4, 1, 4), 255);
  CHECK_FALSE(w.ok());
  CHECK(w.error.find("cannot create") != std::string::npos);
}

}  // TEST_SUITE("io")
