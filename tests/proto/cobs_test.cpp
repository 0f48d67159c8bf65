#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "proto_test_support.hpp"
#include "ridgeline/proto/cobs.hpp"

namespace ridgeline_test_cobs {

using namespace ridgeline;
using namespace ridgeline::proto;
using ridgeline_test_proto_support::bytes;
using ridgeline_test_proto_support::from_hex;
using ridgeline_test_proto_support::reference_cobs;

bytes iota(int first, int last) {  // first..last inclusive
  bytes b;
  for (int v = first; v <= last; ++v) b.push_back(static_cast<std::uint8_t>(v));
  return b;
}
bytes cat(bytes a, const bytes& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

struct vector_case {
  bytes decoded;
  bytes encoded;  // as published: with the 0x00 delimiter
};

// The examples of the Wikipedia article "Consistent Overhead Byte Stuffing" (the paper's
// algorithm in its minimal form), delimiter included.
std::vector<vector_case> published() {
  return {
      {from_hex("00"), from_hex("01 01 00")},
      {from_hex("00 00"), from_hex("01 01 01 00")},
      {from_hex("00 11 00"), from_hex("01 02 11 01 00")},
      {from_hex("11 22 00 33"), from_hex("03 11 22 02 33 00")},
      {from_hex("11 22 33 44"), from_hex("05 11 22 33 44 00")},
      {from_hex("11 00 00 00"), from_hex("02 11 01 01 01 00")},
      // 254 non-zero bytes 01..FE
      {iota(1, 254), cat(cat(from_hex("FF"), iota(1, 254)), from_hex("00"))},
      // 255 bytes 00..FE
      {iota(0, 254), cat(cat(from_hex("01 FF"), iota(1, 254)), from_hex("00"))},
      // 255 non-zero bytes 01..FF
      {iota(1, 255), cat(cat(from_hex("FF"), iota(1, 254)), from_hex("02 FF 00"))},
      // 02..FF 00
      {cat(iota(2, 255), from_hex("00")), cat(cat(from_hex("FF"), iota(2, 255)), from_hex("01 01 00"))},
      // 03..FF 00 01
      {cat(iota(3, 255), from_hex("00 01")), cat(cat(from_hex("FE"), iota(3, 255)), from_hex("02 01 00"))},
  };
}

TEST_CASE("cobs: the published examples, exact and one-byte-short buffers") {
  for (const vector_case& c : published()) {
    CAPTURE(c.decoded.size());
    const bytes expected(c.encoded.begin(), c.encoded.end() - 1);  // cobs_encode writes no delimiter
    CHECK(reference_cobs(c.decoded) == expected);  // the test's own reference agrees

    bytes out(expected.size() + 8, 0xAA);
    const result<std::size_t> n = cobs_encode(c.decoded.data(), c.decoded.size(), out.data(), expected.size());
    REQUIRE(n.has_value());
    CHECK(*n == expected.size());
    CHECK(bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(*n)) == expected);
    CHECK(out[expected.size()] == 0xAA);
    CHECK(*n <= cobs_max_encoded_bytes(c.decoded.size()));

    bytes small(expected.size() + 8, 0xAA);
    const result<std::size_t> s = cobs_encode(c.decoded.data(), c.decoded.size(), small.data(), expected.size() - 1);
    CHECK(s.error() == status::buffer_full);
    for (std::size_t i = expected.size() - 1; i < small.size(); ++i) CHECK(small[i] == 0xAA);

    bytes back(c.decoded.size() + 8, 0xAA);
    const result<std::size_t> d = cobs_decode(expected.data(), expected.size(), back.data(), c.decoded.size());
    REQUIRE(d.has_value());
    CHECK(bytes(back.begin(), back.begin() + static_cast<std::ptrdiff_t>(*d)) == c.decoded);
    CHECK(back[c.decoded.size()] == 0xAA);
    const result<std::size_t> d_small =
        cobs_decode(expected.data(), expected.size(), back.data(), c.decoded.size() - 1);
    CHECK(d_small.error() == status::buffer_full);
  }
}

TEST_CASE("cobs: empty input encodes to one code byte") {
  std::uint8_t out[1] = {0xAA};
  const result<std::size_t> n = cobs_encode(nullptr, 0, out, 1);
  REQUIRE(n.has_value());
  CHECK(*n == 1);
  CHECK(out[0] == 0x01);
  CHECK(cobs_encode(nullptr, 0, out, 0).error() == status::buffer_full);
  std::uint8_t back[1];
  const result<std::size_t> d = cobs_decode(out, 1, back, 0);
  REQUIRE(d.has_value());
  CHECK(*d == 0);
}

TEST_CASE("cobs: malformed encodings are rejected") {
  std::uint8_t out[16];
  const bytes with_zero = from_hex("03 11 00 22");
  CHECK(cobs_decode(with_zero.data(), with_zero.size(), out, sizeof out).error() == status::bad_format);
  CHECK(cobs_decode(out, 0, out, sizeof out).error() == status::bad_format);
  const bytes short_block = from_hex("05 11 22");  // the code promises four bytes
  CHECK(cobs_decode(short_block.data(), short_block.size(), out, sizeof out).error() == status::truncated);
}

TEST_CASE("cobs: the paper's form with an empty block after a final full block decodes too") {
  const bytes data = iota(1, 254);
  const bytes paper = cat(cat(from_hex("FF"), data), from_hex("01"));
  bytes back(300);
  const result<std::size_t> d = cobs_decode(paper.data(), paper.size(), back.data(), back.size());
  REQUIRE(d.has_value());
  CHECK(bytes(back.begin(), back.begin() + static_cast<std::ptrdiff_t>(*d)) == data);
}

TEST_CASE("cobs: random data round trips and matches the reference encoder") {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 400; ++trial) {
    const std::size_t size = static_cast<std::size_t>(rng() % 1200);
    const unsigned zero_one_in = 1 + rng() % 300;  // from mostly zeros to almost none
    bytes in(size);
    for (auto& b : in) b = (rng() % zero_one_in == 0) ? 0 : static_cast<std::uint8_t>(1 + rng() % 255);
    const bytes ref = reference_cobs(in);
    bytes enc(cobs_max_encoded_bytes(size));
    const result<std::size_t> n = cobs_encode(in.data(), in.size(), enc.data(), enc.size());
    REQUIRE(n.has_value());
    enc.resize(*n);
    CHECK(enc == ref);
    for (std::uint8_t b : enc) CHECK(b != 0);
    bytes dec(size);
    const result<std::size_t> d = cobs_decode(enc.data(), enc.size(), dec.data(), dec.size());
    REQUIRE(d.has_value());
    CHECK(*d == size);
    CHECK(dec == in);
  }
}

}  // namespace ridgeline_test_cobs

namespace ridgeline_test_cobs {

// cobs_encode and cobs_decode work a block at a time; the definitions are the per-byte writer
// and decoder (proto_test_support.hpp). On valid encodings with long blocks and many zeros and on
// damaged ones (a 0x00 inside, a code byte promising more than is left, bytes dropped), at every
// capacity: the same result, the same error, the same bytes written.
TEST_CASE("cobs: encode and decode in blocks equal the per-byte definitions, every capacity") {
  using ridgeline_test_proto_support::per_byte_cobs_decode;
  using ridgeline_test_proto_support::random_wire_bytes;
  std::mt19937 rng(1619);
  int errors_seen[4] = {0, 0, 0, 0};  // ok, bad_format, truncated, buffer_full
  for (int trial = 0; trial < 160; ++trial) {
    const unsigned zeros[] = {0, 1, 16, 128, 256};
    const bytes in = random_wire_bytes(rng, trial < 10 ? static_cast<std::size_t>(trial) * 60 : rng() % 700, zeros[trial % 5]);
    const bytes enc = reference_cobs(in);
    // Encoding, at every capacity up to the size (each written byte as the per-byte writer's).
    for (std::size_t cap = 0; cap <= enc.size() + 1; ++cap) {
      if (trial % 4 != 0 && cap + 20 < enc.size() && cap % 17 != 0) continue;
      bytes got(enc.size() + 4, 0xEE), want(enc.size() + 4, 0xEE);
      ridgeline::proto::detail::cobs_writer w(want.data(), cap);
      for (std::uint8_t b : in) w.put_u8(b);
      w.finish(false);
      const result<std::size_t> g = cobs_encode(in.data(), in.size(), got.data(), cap);
      REQUIRE(g.has_value() == !w.overflow());
      if (g) CHECK(*g == enc.size());
      else CHECK(g.error() == status::buffer_full);
      if (got != want) {
        CHECK_MESSAGE(got == want, "size " << in.size() << " capacity " << cap);
        break;
      }
    }
    // Decoding: the encoding, or a damaged copy.
    bytes d = enc;
    switch (trial % 5) {
      case 1: d[rng() % d.size()] = 0; break;
      case 2: d.resize(d.size() - rng() % (d.size() / 3 + 1)); break;
      case 3: d.erase(d.begin() + static_cast<std::ptrdiff_t>(rng() % d.size())); break;
      case 4: d[rng() % d.size()] = static_cast<std::uint8_t>(1 + rng() % 255); break;
      default: break;
    }
    for (std::size_t cap = 0; cap <= in.size() + 2; ++cap) {
      if (trial % 3 != 0 && cap + 20 < in.size() && cap % 13 != 0) continue;
      bytes got(in.size() + 4, 0xEE), want(in.size() + 4, 0xEE);
      const result<std::size_t> g = cobs_decode(d.data(), d.size(), got.data(), cap);
      const result<std::size_t> r = per_byte_cobs_decode(d.data(), d.size(), want.data(), cap);
      REQUIRE(g.has_value() == r.has_value());
      if (g) {
        CHECK(*g == *r);
        ++errors_seen[0];
        CHECK(bytes(got.begin(), got.begin() + static_cast<std::ptrdiff_t>(*g)) ==
              bytes(want.begin(), want.begin() + static_cast<std::ptrdiff_t>(*r)));
      } else {
        CHECK(g.error() == r.error());
        ++errors_seen[g.error() == status::bad_format ? 1 : g.error() == status::truncated ? 2 : 3];
      }
      // Nothing at or beyond capacity.
      bool untouched = true;
      for (std::size_t k = cap; k < got.size(); ++k) untouched = untouched && got[k] == 0xEE;
      CHECK(untouched);
    }
  }
  for (int k = 0; k < 4; ++k) CHECK(errors_seen[k] > 10);
}

}  // namespace ridgeline_test_cobs
