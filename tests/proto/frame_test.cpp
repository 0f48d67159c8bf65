#include <doctest/doctest.h>

#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <random>
#include <vector>

#include "proto_test_support.hpp"
#include "ridgeline/core/crc32.hpp"
#include "ridgeline/proto/command.hpp"
#include "ridgeline/proto/frame.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/profile.hpp"
#include "ridgeline/proto/reply.hpp"

namespace ridgeline_test_frame {

using namespace ridgeline;
using namespace ridgeline::proto;
using namespace ridgeline_test_proto_support;

TEST_CASE("crc32: the check value and the bitwise definition") {
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  CHECK(crc32(check, sizeof check) == 0xCBF43926u);
  CHECK(bitwise_crc32(check, sizeof check) == 0xCBF43926u);
  static_assert(crc32("123456789", 9) == 0xCBF43926u, "CRC-32 check value");
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    bytes data(rng() % 600);
    for (auto& b : data) b = static_cast<std::uint8_t>(rng());
    CHECK(crc32(data.data(), data.size()) == bitwise_crc32(data.data(), data.size()));
  }
}

// The sliced CRC (RIDGELINE_CRC32_SLICES, and each of 4, 8, 16 whatever the build chose) and the
// run-time one (crc32_update_fast: PCLMULQDQ folding for runs of 64 bytes and more where the CPU
// has it) are the one-table CRC: every length 0..300 at every alignment 0..15, longer buffers up to 4096 at
// random alignments, and any split of a buffer into runs continued by crc32_update.
TEST_CASE("crc32: the sliced paths equal the one-table definition at every length, alignment and split") {
  std::mt19937 rng(16);
  bytes pool(4096 + 16);
  for (auto& b : pool) b = static_cast<std::uint8_t>(rng());
  const auto check_one = [&](const std::uint8_t* p, std::size_t n) {
    const std::uint32_t want = ridgeline::detail::crc32_update_bytewise(crc32_init, p, n);
    const bool same = crc32_update(crc32_init, p, n) == want &&
                      ridgeline::detail::crc32_update_fast(crc32_init, p, n) == want &&
                      ridgeline::detail::crc32_update_sliced<4>(crc32_init, p, n) == want &&
                      ridgeline::detail::crc32_update_sliced<8>(crc32_init, p, n) == want &&
                      ridgeline::detail::crc32_update_sliced<16>(crc32_init, p, n) == want;
    if (!same) CHECK_MESSAGE(same, "length " << n);
    return same;
  };
  std::size_t failed = 0;
  for (std::size_t n = 0; n <= 300; ++n)
    for (std::size_t align = 0; align < 16; ++align) failed += check_one(pool.data() + align, n) ? 0 : 1;
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = trial < 4 ? 4093 + static_cast<std::size_t>(trial) : 301 + rng() % 3796;
    failed += check_one(pool.data() + rng() % 16, n) ? 0 : 1;
  }
  CHECK(failed == 0);
#if RIDGELINE_DETAIL_CRC32_CLMUL
  if (ridgeline::detail::crc32_clmul_available()) {  // the folding alone, from any state
    for (std::size_t n = 64; n <= 4096; n += 16) {
      const std::uint32_t from = static_cast<std::uint32_t>(rng());
      const std::uint8_t* p = pool.data() + n % 16;
      if (ridgeline::detail::crc32_update_clmul(from, p, n) != ridgeline::detail::crc32_update_bytewise(from, p, n)) ++failed;
    }
    CHECK(failed == 0);
  } else {
    MESSAGE("this CPU has no PCLMULQDQ: the CRC's folding path is not tested here");
  }
#endif
  // The bitwise definition (no table) on some of them.
  for (std::size_t n : {0u, 1u, 15u, 16u, 31u, 32u, 33u, 1000u, 4096u})
    CHECK(crc32(pool.data() + 3, n) == bitwise_crc32(pool.data() + 3, n));
  // Random splits into runs of 0..200 bytes (short runs take the one-table path, longer ones
  // the slices or the folding), continued across the splits.
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = rng() % 4097;
    const std::uint8_t* p = pool.data() + rng() % 16;
    std::uint32_t state = crc32_init;
    for (std::size_t at = 0; at < n;) {
      const std::size_t run = std::min<std::size_t>(n - at, rng() % 201);
      state = trial % 2 ? crc32_update(state, p + at, run) : ridgeline::detail::crc32_update_fast(state, p + at, run);
      at += run;
    }
    CHECK(crc32_final(state) == bitwise_crc32(p, n));
  }
}

// encode_frame works in runs (a stage, the sliced CRC, COBS a block at a time): its output
// equals the per-byte writer's, and so does every byte it writes when the frame does not fit,
// at every capacity; nothing at or beyond out + capacity is touched.
TEST_CASE("encode_frame: byte for byte the per-byte writer, at every capacity") {
  std::mt19937 rng(161);
  int full_sweeps = 0;
  for (int trial = 0; trial < 120; ++trial) {
    const unsigned zeros[] = {0, 1, 8, 64, 200, 256};
    const std::size_t len = trial < 8 ? static_cast<std::size_t>(trial) * 127 : rng() % 1400;
    const bytes payload = random_wire_bytes(rng, len, zeros[trial % 6]);
    const std::uint8_t type = static_cast<std::uint8_t>(trial % 2 == 0 ? 0x01 : 0x11);
    const bytes raw = raw_frame(type, payload);
    const std::size_t max = max_encoded_frame_bytes(len);
    bytes want(max + 8, 0xA5), got(max + 8, 0xA5);
    const result<std::size_t> w = per_byte_encode(raw, want.data(), max);
    REQUIRE(w.has_value());
    const result<std::size_t> g = encode_frame(static_cast<message_type>(type), payload.data(), len, got.data(), max);
    REQUIRE(g.has_value());
    CHECK(*g == *w);
    CHECK(got == want);
    CHECK(bytes(got.begin(), got.begin() + static_cast<std::ptrdiff_t>(*g)) == wire(raw));
    // Every capacity from 0 to the exact size for some; a few near the end for the rest.
    const bool sweep = trial % 10 == 0 || len < 40;
    full_sweeps += sweep ? 1 : 0;
    for (std::size_t cap = 0; cap <= *w; ++cap) {
      if (!sweep && cap + 300 < *w && cap % 97 != 0) continue;
      std::fill(want.begin(), want.end(), 0xA5);
      std::fill(got.begin(), got.end(), 0xA5);
      const result<std::size_t> wc = per_byte_encode(raw, want.data(), cap);
      const result<std::size_t> gc = encode_frame(static_cast<message_type>(type), payload.data(), len, got.data(), cap);
      REQUIRE(gc.has_value() == wc.has_value());
      if (!gc) {
        CHECK(gc.error() == status::buffer_full);
        CHECK(cap < *w);
      } else {
        CHECK(cap == *w);
      }
      if (got != want) {
        CHECK_MESSAGE(got == want, "payload " << len << " capacity " << cap);
        break;
      }
    }
  }
  CHECK(full_sweeps >= 12);
  std::uint8_t out[4];
  CHECK(encode_frame(message_type::reply, nullptr, max_payload_bytes + 1, out, sizeof out).error() == status::too_large);
}

// The worked example of docs/protocol.md: command id 1, set_exposure 500 us.
const char* const worked_command_wire = "06 52 4C 01 10 08 02 01 02 03 03 F4 01 01 01 04 0F 95 54 00";
const char* const worked_command_raw = "52 4C 01 10 08 00 01 00 03 00 F4 01 00 00 00 0F 95 54";

TEST_CASE("frame: the worked example, byte for byte") {
  const bytes expected = from_hex(worked_command_wire);
  REQUIRE(expected.size() == 20);
  // Independently: the reference COBS over the raw frame with the bitwise CRC.
  const bytes payload = from_hex("01 00 03 00 F4 01 00 00");
  CHECK(raw_frame(0x10, payload) == from_hex(worked_command_raw));
  CHECK(wire(raw_frame(0x10, payload)) == expected);

  command cmd;
  cmd.command_id = 1;
  cmd.code = command_code::set_exposure;
  cmd.exposure_us = 500;
  std::uint8_t out[32];
  for (auto& b : out) b = 0xAA;
  const result<std::size_t> n = encode_command(cmd, out, 20);  // exactly the size
  REQUIRE(n.has_value());
  CHECK(bytes(out, out + *n) == expected);
  CHECK(out[20] == 0xAA);
  CHECK(*n <= max_encoded_frame_bytes(payload.size()));

  for (auto& b : out) b = 0xAA;
  CHECK(encode_command(cmd, out, 19).error() == status::buffer_full);  // one byte short
  for (std::size_t i = 19; i < sizeof out; ++i) CHECK(out[i] == 0xAA);

  const result<std::size_t> m = encode_frame(message_type::command, payload.data(), payload.size(), out, sizeof out);
  REQUIRE(m.has_value());
  CHECK(bytes(out, out + *m) == expected);

  frame_decoder<64> dec;
  std::size_t frames = 0;
  dec.feed(expected.data(), expected.size(), [&](const frame_view& f) {
    ++frames;
    CHECK(f.type == message_type::command);
    CHECK(bytes(f.payload, f.payload + f.payload_bytes) == payload);
  });
  CHECK(frames == 1);
  const parsed_command p = parse_command(dec.frame());
  CHECK(p.ok());
  CHECK(p.cmd.exposure_us == 500);
}

TEST_CASE("frame: the worked reply example") {
  const bytes expected = from_hex("06 52 4C 01 11 04 02 01 02 03 05 44 2F CE 63 00");
  CHECK(wire(raw_frame(0x11, from_hex("01 00 03 00"))) == expected);
  std::uint8_t out[32];
  const result<std::size_t> n = encode_reply(1, 0x03, reply_code::ok, nullptr, 0, out, sizeof out);
  REQUIRE(n.has_value());
  CHECK(bytes(out, out + *n) == expected);
}

TEST_CASE("frame: the worked profile example") {
  const bytes expected = from_hex(
      "06 52 4C 01 01 36 02 07 01 01 04 40 42 0F 01 01 01 01 0B FB FF FF FF FF FF FF FF F4 01 01 01 "
      "01 01 01 03 E8 03 01 07 B0 3C FF FF 50 C3 01 01 01 01 01 02 03 01 01 02 64 01 08 80 FF FF 35 "
      "E5 25 62 00");
  profile_header h;
  h.sequence = 7;
  h.timestamp_ns = 1000000;
  h.encoder_count = -5;
  h.exposure_us = 500;
  h.z_scale_nm = 1000;
  h.z_offset_nm = -50000;
  h.x_scale_nm = 50000;
  h.x_offset_nm = 0;
  h.point_count = 3;
  const profile_point pts[3] = {{100, 0}, {invalid_point_counts, 0}, {-1, 0}};
  std::uint8_t out[128];
  const result<std::size_t> n = encode_profile(h, pts, 3, out, sizeof out);
  REQUIRE(n.has_value());
  CHECK(bytes(out, out + *n) == expected);
}

TEST_CASE("frame: encode_frame sizes, limits and an empty payload") {
  std::uint8_t out[16];
  const result<std::size_t> n = encode_frame(message_type::health, nullptr, 0, out, sizeof out);
  REQUIRE(n.has_value());
  CHECK(bytes(out, out + *n) == wire(raw_frame(0x03, {})));
  CHECK(*n <= max_encoded_frame_bytes(0));

  static std::uint8_t big[max_payload_bytes + 1];
  static std::uint8_t big_out[max_encoded_frame_bytes(max_payload_bytes + 1)];
  for (std::size_t i = 0; i < sizeof big; ++i) big[i] = static_cast<std::uint8_t>(i % 251 + 1);
  CHECK(encode_frame(message_type::profile, big, max_payload_bytes + 1, big_out, sizeof big_out).error() ==
        status::too_large);
  const result<std::size_t> full = encode_frame(message_type::profile, big, max_payload_bytes, big_out, sizeof big_out);
  REQUIRE(full.has_value());
  CHECK(*full <= max_encoded_frame_bytes(max_payload_bytes));
  const bytes ref = wire(raw_frame(0x01, bytes(big, big + max_payload_bytes)));
  CHECK(bytes(big_out, big_out + *full) == ref);
}

TEST_CASE("frame: check_frame's reasons, in order") {
  const bytes payload = from_hex("01 02 03");
  frame_view v;
  bytes good = raw_frame(0x03, payload);
  CHECK(check_frame(good.data(), good.size(), v) == frame_error::none);
  CHECK(v.type == message_type::health);
  CHECK(v.payload_bytes == 3);
  CHECK(v.payload == good.data() + 6);

  CHECK(check_frame(good.data(), 9, v) == frame_error::truncated);  // shorter than header + CRC
  const bytes long_claim = raw_frame(0x03, payload, 1, 0x52, 0x4C, 4);
  CHECK(check_frame(long_claim.data(), long_claim.size(), v) == frame_error::truncated);
  const bytes short_claim = raw_frame(0x03, payload, 1, 0x52, 0x4C, 2);
  CHECK(check_frame(short_claim.data(), short_claim.size(), v) == frame_error::bad_length);
  bytes flipped = good;
  flipped[7] ^= 0x10;
  CHECK(check_frame(flipped.data(), flipped.size(), v) == frame_error::bad_crc);
  const bytes magic = raw_frame(0x03, payload, 1, 0x52, 0x4D);
  CHECK(check_frame(magic.data(), magic.size(), v) == frame_error::bad_magic);
  const bytes version = raw_frame(0x03, payload, 2);
  CHECK(check_frame(version.data(), version.size(), v) == frame_error::unknown_version);
  const bytes type = raw_frame(0x7F, payload);
  CHECK(check_frame(type.data(), type.size(), v) == frame_error::unknown_type);
}

}  // namespace ridgeline_test_frame
