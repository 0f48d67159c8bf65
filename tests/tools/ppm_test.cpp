// The PPM (P6) reader and writer of the io library: good files at 8 and 16 bits, the header
// rules it shares with the PGM reader, one precise error per kind of bad input, writing from
// strided and bgr views, and robustness against every truncation and many mutations.
#include <doctest/doctest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/ppm.hpp"
#include "tool_test_support.hpp"

using ridgeline::rgb_channel;
using ridgeline::rgb_order;
using ridgeline::rgb_view;
using ridgeline::io::ppm_errc;
using ridgeline::io::ppm_read_result;
using ridgeline::io::read_ppm;
using ridgeline::io::read_ppm_file;

namespace ppm_test {

ppm_read_result parse(const std::string& s) { return read_ppm(s.data(), s.size()); }

std::string bytes(std::initializer_list<int> v) {
  std::string s;
  for (int b : v) s.push_back(static_cast<char>(b));
  return s;
}

void check_fails(const std::string& file, ppm_errc code, const std::string& reason) {
  const ppm_read_result r = parse(file);
  CHECK_FALSE(r.ok());
  CHECK(r.error == code);
  CHECK_MESSAGE(r.message.find(reason) != std::string::npos, "message: " << r.message);
  CHECK(r.image.samples8.empty());
  CHECK(r.image.samples16.empty());
}

// A small LCG, so that the test images differ from case to case without a fixed answer.
struct lcg {
  std::uint32_t state;
  std::uint32_t next() {
    state = state * 1664525u + 1013904223u;
    return state >> 8;
  }
};

std::string encoded(const std::vector<std::uint8_t>& out) { return std::string(out.begin(), out.end()); }

}  // namespace ppm_test

using namespace ppm_test;

TEST_SUITE("io") {

TEST_CASE("ppm: an 8-bit image is read as interleaved R, G, B with its size and bit depth") {
  const ppm_read_result r = parse("P6\n2 2\n255\n" + bytes({1, 2, 3, 4, 5, 6, 7, 8, 9, 250, 251, 252}));
  REQUIRE(r.ok());
  CHECK(r.message.empty());
  CHECK(r.image.width_px == 2);
  CHECK(r.image.height_px == 2);
  CHECK(r.image.maxval == 255);
  CHECK(r.image.bit_depth == 8);
  CHECK_FALSE(r.image.wide());
  CHECK(r.image.samples8 == std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6, 7, 8, 9, 250, 251, 252});
  CHECK(r.image.samples16.empty());
  const rgb_view<std::uint8_t> v = r.image.view8();
  CHECK(v.width_px() == 2);
  CHECK(v.height_px() == 2);
  CHECK(v.stride_samples() == 6);
  CHECK(v.bit_depth() == 8);
  CHECK(v.order() == rgb_order::rgb);
  CHECK(v.at(1, 0, rgb_channel::r) == 4);
  CHECK(v.at(1, 0, rgb_channel::b) == 6);
  CHECK(v.at(0, 1, rgb_channel::g) == 8);
  CHECK(v.at(1, 1, rgb_channel::b) == 252);
  CHECK(r.image.view16().empty());
}

TEST_CASE("ppm: a 16-bit image is big-endian, and maxval sets the bit depth") {
  const ppm_read_result r =
      parse("P6 1 2 4095\n" + bytes({0x0f, 0xff, 0x01, 0x02, 0x00, 0x00, 0x08, 0x00, 0x00, 0x01, 0x0a, 0xbc}));
  REQUIRE(r.ok());
  CHECK(r.image.wide());
  CHECK(r.image.bit_depth == 12);
  CHECK(r.image.samples8.empty());
  CHECK(r.image.samples16 == std::vector<std::uint16_t>{4095, 258, 0, 2048, 1, 0x0abc});
  const rgb_view<std::uint16_t> v = r.image.view16();
  CHECK(v.bit_depth() == 12);
  CHECK(v.at(0, 1, rgb_channel::b) == 0x0abc);
  CHECK(r.image.view8().empty());

  const ppm_read_result two = parse("P6 1 1 256\n" + bytes({0x01, 0x00, 0, 0, 0, 7}));
  REQUIRE(two.ok());
  CHECK(two.image.wide());
  CHECK(two.image.bit_depth == 9);
  CHECK(two.image.samples16 == std::vector<std::uint16_t>{256, 0, 7});
}

TEST_CASE("ppm: comments and whitespace as in PGM, one whitespace byte before the raster") {
  const std::string data = bytes({10, 20, 30, 40, 50, 60});
  const ppm_read_result a = parse("P6\n# a test\n#again\n2\t# width\r\n 1 #height\n#x\n255\n" + data);
  REQUIRE(a.ok());
  CHECK(a.image.width_px == 2);
  CHECK(a.image.height_px == 1);
  CHECK(a.image.samples8 == std::vector<std::uint8_t>{10, 20, 30, 40, 50, 60});
  const ppm_read_result b = parse("P6#magic\n2 1 255#last\n" + data);
  REQUIRE(b.ok());
  CHECK(b.image.samples8 == a.image.samples8);
  const ppm_read_result c = parse("P6 2 1 #c\r255\r" + data);
  REQUIRE(c.ok());
  CHECK(c.image.samples8 == a.image.samples8);
  // "\n#" after maxval: '#' is the first sample, and a second whitespace byte is data.
  const ppm_read_result d = parse("P6 1 1 255\n#\n\n");
  REQUIRE(d.ok());
  CHECK(d.image.samples8 == std::vector<std::uint8_t>{'#', '\n', '\n'});
}

TEST_CASE("ppm: of several concatenated images only the first is read") {
  const ppm_read_result r = parse("P6 1 1 255\n" + bytes({1, 2, 3}) + "P6 2 1 255\n" + std::string(6, 'x'));
  REQUIRE(r.ok());
  CHECK(r.image.width_px == 1);
  CHECK(r.image.samples8 == std::vector<std::uint8_t>{1, 2, 3});
}

TEST_CASE("ppm: wrong magic numbers name what the file is") {
  check_fails("P3\n1 1\n255\n1 2 3\n", ppm_errc::bad_magic, "plain (ASCII) PPM, magic \"P3\", is not supported");
  check_fails("P5\n2 2\n255\n" + std::string(4, 'x'), ppm_errc::bad_magic, "a PGM grey image (magic \"P5\"), not a PPM");
  check_fails("P2\n2 2\n255\n1 2 3 4\n", ppm_errc::bad_magic, "PGM grey image (magic \"P2\")");
  check_fails("P4\n8 1\nx", ppm_errc::bad_magic, "PBM");
  check_fails("P1\n1 1\n1\n", ppm_errc::bad_magic, "PBM");
  check_fails("P7\nWIDTH 1\n", ppm_errc::bad_magic, "PAM");
  check_fails("GIF89a", ppm_errc::bad_magic, "not a PPM file: it starts with 'G' 'I'");
  check_fails("\x89PNG", ppm_errc::bad_magic, "0x89");
  check_fails("P", ppm_errc::bad_magic, "too short for the magic number \"P6\"");
  check_fails("P62 2 255\n", ppm_errc::bad_magic, "\"P6\" is followed by '2'");
  check_fails("p6 1 1 255\n", ppm_errc::bad_magic, "not a PPM");
}

TEST_CASE("ppm: empty input, bad or missing header numbers") {
  check_fails("", ppm_errc::empty, "empty file (no PPM header)");
  CHECK(read_ppm(nullptr, 0).error == ppm_errc::empty);
  CHECK(read_ppm(nullptr, 10).error == ppm_errc::empty);
  check_fails("P6", ppm_errc::bad_header, "header ends after the magic");
  check_fails("P6\n", ppm_errc::bad_header, "header ends before the width");
  check_fails("P6\n3", ppm_errc::bad_header, "header ends after the width");
  check_fails("P6\n3 2\n", ppm_errc::bad_header, "header ends before the maxval");
  check_fails("P6\n-3 2\n255\n", ppm_errc::bad_header, "expected the width");
  check_fails("P6\n3 +2\n255\n", ppm_errc::bad_header, "expected the height");
  check_fails("P6\n3x 2\n255\n", ppm_errc::bad_header, "unexpected 'x' after the width");
  check_fails("P6\n1 1\n255x", ppm_errc::bad_header, "after the maxval");
  check_fails("P6\n1 1\n255\x01\x02\x03\x04", ppm_errc::bad_header, "byte 0x01");
}

TEST_CASE("ppm: bad maxval, zero and absurd sizes, refused before anything is allocated") {
  check_fails("P6\n1 1\n0\nxxx", ppm_errc::bad_maxval, "maxval 0 ");
  check_fails("P6\n1 1\n65536\n" + std::string(6, 'x'), ppm_errc::bad_maxval, "maxval 65536 is outside 1..65535");
  check_fails("P6\n0 480\n255\n", ppm_errc::bad_size, "width is 0");
  check_fails("P6\n640 0\n255\n", ppm_errc::bad_size, "height is 0");
  check_fails("P6\n100000 10\n255\n", ppm_errc::too_large, "width 100000 exceeds the limit of 65535 px");
  check_fails("P6\n10 65536\n255\n", ppm_errc::too_large, "height 65536");
  check_fails("P6\n8192 8193\n255\n", ppm_errc::too_large, "67117056 pixels, more than the limit of 67108864");
  // 2^26 pixels passes the header checks; the missing 384 MiB are found missing without
  // allocating them.
  check_fails("P6\n8192 8192\n65535\n", ppm_errc::truncated, "expected 402653184 bytes, found 0");
}

TEST_CASE("ppm: truncated pixel data says how many bytes were expected and found") {
  check_fails("P6\n2 1\n255\n" + bytes({1, 2, 3, 4, 5}), ppm_errc::truncated,
              "truncated pixel data: expected 6 bytes, found 5");
  check_fails("P6\n1 2\n1023\n" + bytes({0, 1, 0, 2, 0, 3, 0}), ppm_errc::truncated, "expected 12 bytes, found 7");
  check_fails("P6\n640 480\n255\n" + std::string(1000, '\0'), ppm_errc::truncated, "expected 921600 bytes, found 1000");
  check_fails("P6\n1 1\n255", ppm_errc::truncated, "expected 3 bytes, found 0");
}

TEST_CASE("ppm: a sample above maxval is named with its pixel and channel") {
  check_fails("P6\n2 1\n100\n" + bytes({100, 0, 0, 0, 101, 0}), ppm_errc::bad_sample,
              "sample 101 at x 1, y 0, channel g exceeds maxval 100");
  check_fails("P6\n1 2\n4095\n" + bytes({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x10, 0x00}), ppm_errc::bad_sample,
              "sample 4096 at x 0, y 1, channel b exceeds maxval 4095");
}

TEST_CASE("ppm: error codes map to names and host codes as PGM's") {
  using ridgeline::status;
  CHECK(std::string(to_string(ppm_errc::truncated)) == "truncated");
  CHECK(std::string(to_string(ppm_errc::bad_sample)) == "bad sample");
  CHECK(to_status(ppm_errc::ok) == status::ok);
  CHECK(to_status(ppm_errc::unreadable) == status::io_error);
  CHECK(to_status(ppm_errc::empty) == status::truncated);
  CHECK(to_status(ppm_errc::too_large) == status::too_large);
  CHECK(to_status(ppm_errc::bad_maxval) == status::bad_format);
  const ppm_read_result r = parse("P6 1 1 255\n");
  CHECK(r.as_outcome().code == status::truncated);
  CHECK(r.as_outcome().error == r.message);
}

TEST_CASE("ppm: every truncation of a valid file fails cleanly, mutations never crash") {
  std::string file = "P6\n# comment\n3 2\n4095\n";
  for (int i = 0; i < 18; ++i) file += bytes({(i * 7) & 0x0f, (i * 37) & 0xff});
  REQUIRE(parse(file).ok());
  for (std::size_t n = 0; n < file.size(); ++n) {
    const std::vector<char> prefix(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(n));
    const ppm_read_result r = read_ppm(prefix.data(), prefix.size());
    CHECK_FALSE(r.ok());
    CHECK_FALSE(r.message.empty());
  }
  lcg rng{54321u};
  const char alphabet[] = "P6 \t\r\n#0123456789x\xff";
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<char> m(file.begin(), file.end());
    for (int k = 0; k < 3; ++k) {
      const std::size_t pos = rng.next() % 40;
      m[pos] = alphabet[rng.next() % (sizeof alphabet - 1)];
    }
    m.resize(m.size() - rng.next() % 8);
    const ppm_read_result r = read_ppm(m.data(), m.size());
    if (r.ok()) {
      const std::size_t n = 3u * static_cast<std::size_t>(r.image.width_px) * static_cast<std::size_t>(r.image.height_px);
      CHECK((r.image.wide() ? r.image.samples16.size() : r.image.samples8.size()) == n);
      CHECK(r.image.bit_depth == ridgeline::io::bit_depth_for_maxval(r.image.maxval));
    } else {
      CHECK_FALSE(r.message.empty());
    }
  }
}

TEST_CASE("ppm: the writer's bytes from rgb and bgr views with odd strides") {
  std::vector<std::uint8_t> out;
  // 2 x 2, rgb, stride 7 samples (one pad sample per row, not a multiple of 3).
  const std::uint8_t rgb8[] = {1, 2, 3, 4, 5, 6, 99, 7, 8, 9, 10, 11, 12, 99};
  REQUIRE(ridgeline::io::encode_ppm(rgb_view<std::uint8_t>(rgb8, 2, 2, 7), out).ok());
  CHECK(encoded(out) == "P6\n2 2\n255\n" + bytes({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}));
  // The same pixels stored B, G, R: the file is still R, G, B.
  const std::uint8_t bgr8[] = {3, 2, 1, 6, 5, 4, 99, 9, 8, 7, 12, 11, 10, 99};
  out.clear();
  REQUIRE(ridgeline::io::encode_ppm(rgb_view<std::uint8_t>(bgr8, 2, 2, 7, 8, rgb_order::bgr), out).ok());
  CHECK(encoded(out) == "P6\n2 2\n255\n" + bytes({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12}));
  // 12 bits: maxval 4095, big-endian.
  const std::uint16_t p16[] = {4095, 258, 0, 77};
  out.clear();
  REQUIRE(ridgeline::io::encode_ppm(rgb_view<std::uint16_t>(p16, 1, 1, 4, 12), out).ok());
  CHECK(encoded(out) == "P6\n1 1\n4095\n" + bytes({0x0f, 0xff, 0x01, 0x02, 0x00, 0x00}));
  // A 16-bit view of 8-bit depth writes 1-byte samples (maxval 255).
  const std::uint16_t low[] = {255, 1, 2};
  out.clear();
  REQUIRE(ridgeline::io::encode_ppm(rgb_view<std::uint16_t>(low, 1, 1, 3, 8), out).ok());
  CHECK(encoded(out) == "P6\n1 1\n255\n" + bytes({255, 1, 2}));

  // Refused, output unchanged.
  out.clear();
  const std::uint16_t big[] = {0, 0, 0, 4096, 0, 0};
  const ridgeline::io::outcome e = ridgeline::io::encode_ppm(rgb_view<std::uint16_t>(big, 2, 1, 6, 12), out);
  CHECK_FALSE(e.ok());
  CHECK(e.code == ridgeline::status::invalid_argument);
  CHECK(e.error.find("sample 4096 at x 1, y 0, channel r exceeds maxval 4095") != std::string::npos);
  const std::uint16_t big_bgr[] = {0, 0, 300};  // the last sample is r in bgr order
  const ridgeline::io::outcome eb =
      ridgeline::io::encode_ppm(rgb_view<std::uint16_t>(big_bgr, 1, 1, 3, 8, rgb_order::bgr), out);
  CHECK(eb.error.find("channel r") != std::string::npos);
  CHECK_FALSE(ridgeline::io::encode_ppm(rgb_view<std::uint8_t>(), out).ok());
  CHECK_FALSE(ridgeline::io::encode_ppm(rgb_view<std::uint8_t>(rgb8, 0, 2, 7), out).ok());
  CHECK(out.empty());
}

TEST_CASE_TEMPLATE("ppm: random images round-trip through the writer and the reader", Pixel, std::uint8_t,
                   std::uint16_t) {
  lcg rng{sizeof(Pixel) == 1 ? 7u : 11u};
  const int depths8[] = {8, 5, 1};
  const int depths16[] = {16, 12, 10, 9, 8};
  const int* depths = sizeof(Pixel) == 1 ? depths8 : depths16;
  const int n_depths = sizeof(Pixel) == 1 ? 3 : 5;
  for (int trial = 0; trial < 20; ++trial) {
    const int depth = depths[trial % n_depths];
    const std::int32_t w = 1 + static_cast<std::int32_t>(rng.next() % 13);
    const std::int32_t h = 1 + static_cast<std::int32_t>(rng.next() % 9);
    const std::int32_t stride = 3 * w + static_cast<std::int32_t>(rng.next() % 5);
    const rgb_order order = (trial & 1) ? rgb_order::bgr : rgb_order::rgb;
    const std::uint32_t maxval = (1u << depth) - 1u;
    std::vector<Pixel> data(static_cast<std::size_t>(stride) * static_cast<std::size_t>(h));
    for (Pixel& p : data) p = static_cast<Pixel>(rng.next() % (maxval + 1u));
    const rgb_view<Pixel> v(data.data(), w, h, stride, depth, order);
    std::vector<std::uint8_t> out;
    REQUIRE(ridgeline::io::encode_ppm(v, out).ok());
    const ppm_read_result r = read_ppm(out.data(), out.size());
    REQUIRE(r.ok());
    CHECK(r.image.width_px == w);
    CHECK(r.image.height_px == h);
    CHECK(r.image.maxval == maxval);
    CHECK(r.image.bit_depth == depth);
    CHECK(r.image.wide() == (maxval >= 256));
    for (std::int32_t y = 0; y < h; ++y)
      for (std::int32_t x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) {
          // The source sample, addressed by hand: offset c in rgb order, 2 - c in bgr order.
          const std::size_t src = static_cast<std::size_t>(y) * static_cast<std::size_t>(stride) +
                                  3u * static_cast<std::size_t>(x) +
                                  static_cast<std::size_t>(order == rgb_order::rgb ? c : 2 - c);
          const std::size_t dst = 3u * (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                                        static_cast<std::size_t>(x)) + static_cast<std::size_t>(c);
          const std::uint32_t got = r.image.wide() ? r.image.samples16[dst] : r.image.samples8[dst];
          CHECK(got == data[src]);
        }
  }
}

TEST_CASE("ppm: files round-trip, and unreadable files are reported") {
  const auto dir = tool_test::fresh_dir("ppm_files");
  const std::uint16_t p16[] = {0, 1000, 4095, 17, 2048, 3};
  const std::string f16 = (dir / "a16.ppm").string();
  REQUIRE(ridgeline::io::write_ppm_file(f16, rgb_view<std::uint16_t>(p16, 2, 1, 6, 12)).ok());
  const ppm_read_result r16 = read_ppm_file(f16);
  REQUIRE(r16.ok());
  CHECK(r16.image.samples16 == std::vector<std::uint16_t>(p16, p16 + 6));
  CHECK(r16.image.bit_depth == 12);

  const std::uint8_t p8[] = {5, 6, 7, 8, 9, 10};
  const std::string f8 = (dir / "a8.ppm").string();
  REQUIRE(ridgeline::io::write_ppm_file(f8, rgb_view<std::uint8_t>(p8, 1, 2, 3)).ok());
  const ppm_read_result r8 = read_ppm_file(f8);
  REQUIRE(r8.ok());
  CHECK(r8.image.samples8 == std::vector<std::uint8_t>(p8, p8 + 6));

  tool_test::write_file(dir / "short.ppm", "P6\n640 480\n255\n" + std::string(1000, 'x'));
  const ppm_read_result s = read_ppm_file((dir / "short.ppm").string());
  CHECK(s.error == ppm_errc::truncated);
  CHECK(s.message == "truncated pixel data: expected 921600 bytes, found 1000");

  tool_test::write_file(dir / "empty.ppm", std::string());
  CHECK(read_ppm_file((dir / "empty.ppm").string()).error == ppm_errc::empty);

  const ppm_read_result missing = read_ppm_file((dir / "does_not_exist.ppm").string());
  CHECK(missing.error == ppm_errc::unreadable);
  CHECK(missing.message.find("No such file") != std::string::npos);
  const ppm_read_result directory = read_ppm_file(dir.string());
  CHECK(directory.error == ppm_errc::unreadable);
  CHECK_FALSE(directory.message.empty());

  const ridgeline::io::outcome w =
      ridgeline::io::write_ppm_file((dir / "no_such_dir" / "x.ppm").string(), rgb_view<std::uint8_t>(p8, 1, 2, 3));
  CHECK_FALSE(w.ok());
  CHECK(w.code == ridgeline::status::io_error);
  CHECK(w.error.find("cannot create") != std::string::npos);
}

}  // TEST_SUITE("io")
