#include <doctest/doctest.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "proto_test_support.hpp"
#include "ridgeline/proto/command.hpp"
#include "ridgeline/proto/command_state.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/reply.hpp"

namespace ridgeline_test_command {

using namespace ridgeline;
using namespace ridgeline::proto;
using namespace ridgeline_test_proto_support;

// Payloads written by hand from docs/protocol.md (not by encode_command).
bytes head(std::uint16_t id, std::uint8_t code) {
  bytes b;
  put_le(b, id, 2);
  b.push_back(code);
  b.push_back(0);
  return b;
}
bytes exposure(std::uint32_t us) {
  bytes b = head(7, 0x03);
  put_le(b, us, 4);
  return b;
}
bytes thresholds(std::uint16_t k, std::uint16_t sat, std::uint16_t permille, std::uint16_t width) {
  bytes b = head(8, 0x04);
  put_le(b, k, 2);
  put_le(b, sat, 2);
  put_le(b, permille, 2);
  put_le(b, width, 2);
  return b;
}
bytes trigger(std::uint8_t mode, std::uint16_t divider, std::uint32_t period_us, std::uint8_t reserved = 0) {
  bytes b = head(9, 0x05);
  b.push_back(mode);
  b.push_back(reserved);
  put_le(b, divider, 2);
  put_le(b, period_us, 4);
  return b;
}
bytes calibration(std::uint32_t offset, std::uint16_t max_chunk) {
  bytes b = head(10, 0x06);
  put_le(b, offset, 4);
  put_le(b, max_chunk, 2);
  return b;
}

sensor_settings non_default_settings() {
  sensor_settings s;
  s.exposure_us = 777;
  s.thresholds = {30, 4000, 250, 12};
  s.trigger = {trigger_mode::encoder, 4, 5000};
  return s;
}

TEST_CASE("command: every valid command parses and applies") {
  const command_limits lim;
  sensor_settings s = non_default_settings();
  parsed_command p;

  CHECK(handle_command(head(1, 0x01).data(), 4, s, p, lim) == reply_code::ok);
  CHECK(p.cmd.command_id == 1);
  CHECK(p.cmd.code == command_code::start);
  CHECK(s.running);
  CHECK(handle_command(head(1, 0x01).data(), 4, s, p, lim) == reply_code::ok);  // again: no change
  CHECK(s.running);

  bytes e = exposure(10);
  CHECK(handle_command(e.data(), e.size(), s, p, lim) == reply_code::ok);
  CHECK(s.exposure_us == 10);
  e = exposure(1000000);
  CHECK(handle_command(e.data(), e.size(), s, p, lim) == reply_code::ok);
  CHECK(s.exposure_us == 1000000);
  CHECK(p.cmd.command_id == 7);

  const bytes t = thresholds(4095, 4095, 1000, 64);
  CHECK(handle_command(t.data(), t.size(), s, p, lim) == reply_code::ok);
  CHECK(s.thresholds == extraction_thresholds{4095, 4095, 1000, 64});
  const bytes t2 = thresholds(1, 0, 0, 2);
  CHECK(handle_command(t2.data(), t2.size(), s, p, lim) == reply_code::ok);
  CHECK(s.thresholds == extraction_thresholds{1, 0, 0, 2});

  // set_trigger_mode is refused while running, and allowed when stopped.
  const sensor_settings before = s;
  const bytes tr = trigger(2, 65535, 10000000);
  CHECK(handle_command(tr.data(), tr.size(), s, p, lim) == reply_code::busy);
  CHECK(s == before);
  CHECK(handle_command(head(2, 0x02).data(), 4, s, p, lim) == reply_code::ok);
  CHECK_FALSE(s.running);
  CHECK(handle_command(tr.data(), tr.size(), s, p, lim) == reply_code::ok);
  CHECK(s.trigger == trigger_settings{trigger_mode::external, 65535, 10000000});
  const bytes tr2 = trigger(0, 1, 100);
  CHECK(handle_command(tr2.data(), tr2.size(), s, p, lim) == reply_code::ok);
  CHECK(s.trigger == trigger_settings{trigger_mode::free_run, 1, 100});

  const sensor_settings unchanged = s;
  const bytes c = calibration(0xFFFFFFFFu, 1);
  CHECK(handle_command(c.data(), c.size(), s, p, lim) == reply_code::ok);
  CHECK(p.cmd.calibration.offset_bytes == 0xFFFFFFFFu);
  CHECK(p.cmd.calibration.max_chunk_bytes == 1);
  CHECK(handle_command(head(3, 0x07).data(), 4, s, p, lim) == reply_code::ok);
  CHECK(p.cmd.code == command_code::read_version);
  CHECK(s == unchanged);
}

struct bad_case {
  const char* what;
  bytes payload;
  reply_code expected;
};

TEST_CASE("command: bad commands get the right code and change nothing") {
  bytes with_trailing = exposure(500);
  with_trailing.push_back(0);
  const bytes exposure_500 = exposure(500);
  const bytes exposure_short(exposure_500.begin(), exposure_500.end() - 1);
  bytes reserved_head = head(1, 0x01);
  reserved_head[3] = 1;
  const std::vector<bad_case> cases{
      {"empty", {}, reply_code::truncated},
      {"one byte", from_hex("01"), reply_code::truncated},
      {"three bytes", from_hex("01 00 03"), reply_code::truncated},
      {"code 0", head(1, 0x00), reply_code::unknown_command},
      {"code 8", head(1, 0x08), reply_code::unknown_command},
      {"code FF", head(1, 0xFF), reply_code::unknown_command},
      {"reserved head byte", reserved_head, reply_code::malformed},
      {"trailing byte", with_trailing, reply_code::malformed},
      {"start with argument", concat(head(1, 0x01), from_hex("00")), reply_code::malformed},
      {"exposure short", exposure_short, reply_code::truncated},
      {"exposure below", exposure(9), reply_code::out_of_range},
      {"exposure above", exposure(1000001), reply_code::out_of_range},
      {"exposure zero", exposure(0), reply_code::out_of_range},
      {"gradient 0", thresholds(0, 0, 100, 20), reply_code::out_of_range},
      {"gradient above", thresholds(4096, 0, 100, 20), reply_code::out_of_range},
      {"saturation above", thresholds(12, 4096, 100, 20), reply_code::out_of_range},
      {"permille above", thresholds(12, 0, 1001, 20), reply_code::out_of_range},
      {"width 1", thresholds(12, 0, 100, 1), reply_code::out_of_range},
      {"width 65", thresholds(12, 0, 100, 65), reply_code::out_of_range},
      {"trigger mode 3", trigger(3, 1, 1000), reply_code::out_of_range},
      {"trigger mode FF", trigger(0xFF, 1, 1000), reply_code::out_of_range},
      {"divider 0", trigger(1, 0, 1000), reply_code::out_of_range},
      {"period below", trigger(0, 1, 99), reply_code::out_of_range},
      {"period above", trigger(0, 1, 10000001), reply_code::out_of_range},
      {"trigger reserved", trigger(0, 1, 1000, 1), reply_code::malformed},
      {"chunk 0", calibration(0, 0), reply_code::out_of_range},
  };
  for (const bad_case& c : cases) {
    const std::string what = c.what;
    CAPTURE(what);
    sensor_settings s = non_default_settings();
    const sensor_settings before = s;
    parsed_command p;
    CHECK(handle_command(c.payload.data(), c.payload.size(), s, p) == c.expected);
    CHECK(p.code == c.expected);
    CHECK(s == before);
    if (c.payload.size() >= 2) CHECK(p.cmd.command_id == le_at(c.payload, 0, 2));
    if (c.payload.size() >= 3) CHECK(static_cast<std::uint8_t>(p.cmd.code) == c.payload[2]);
    // The refusal reply echoes id and code.
    std::uint8_t out[32];
    const result<std::size_t> n = encode_reply(p, p.code, out, sizeof out);
    REQUIRE(n.has_value());
    frame_decoder<32> d;
    REQUIRE(d.consume(out, *n) == *n);
    const result<reply_view> r = decode_reply(d.frame());
    REQUIRE(r.has_value());
    CHECK(r->code == c.expected);
    CHECK(r->command_id == p.cmd.command_id);
    CHECK(r->data_bytes == 0);
  }
}

TEST_CASE("command: every truncation of every valid command is truncated and changes nothing") {
  const std::vector<bytes> valid{head(1, 0x01), head(1, 0x02), exposure(500), thresholds(12, 0, 100, 20),
                                 trigger(1, 4, 1000), calibration(0, 512), head(1, 0x07)};
  for (const bytes& v : valid) {
    sensor_settings s;
    parsed_command p;
    CHECK(handle_command(v.data(), v.size(), s, p) == reply_code::ok);
    for (std::size_t n = 0; n < v.size(); ++n) {
      sensor_settings t = non_default_settings();
      const sensor_settings before = t;
      CHECK(handle_command(v.data(), n, t, p) == reply_code::truncated);
      CHECK(t == before);
    }
  }
}

TEST_CASE("command: apply_command re-checks a command built in code") {
  sensor_settings s = non_default_settings();
  const sensor_settings before = s;
  command c;
  c.code = command_code::set_exposure;
  c.exposure_us = 5;
  CHECK(apply_command(c, s) == reply_code::out_of_range);
  c.code = static_cast<command_code>(0x42);
  CHECK(apply_command(c, s) == reply_code::unknown_command);
  CHECK(s == before);
  command_limits narrow;
  narrow.max_exposure_us = 100;
  c.code = command_code::set_exposure;
  c.exposure_us = 101;
  CHECK(apply_command(c, s, narrow) == reply_code::out_of_range);
  c.exposure_us = 100;
  CHECK(apply_command(c, s, narrow) == reply_code::ok);
  CHECK(s.exposure_us == 100);
}

TEST_CASE("command: encode_command writes what the hand-written layout says") {
  command c;
  c.command_id = 0xBEEF;
  c.code = command_code::set_trigger_mode;
  c.trigger = {trigger_mode::encoder, 0x1234, 0x00ABCDEF};
  std::uint8_t out[64];
  const result<std::size_t> n = encode_command(c, out, sizeof out);
  REQUIRE(n.has_value());
  bytes expected = head(0xBEEF, 0x05);
  expected = concat(expected, from_hex("01 00 34 12 EF CD AB 00"));
  CHECK(bytes(out, out + *n) == wire(raw_frame(0x10, expected)));
  c.code = static_cast<command_code>(0x99);
  CHECK(encode_command(c, out, sizeof out).error() == status::invalid_argument);

  // Round trip of each code through the frame decoder and parse_command.
  for (std::uint8_t code = 1; code <= 7; ++code) {
    command k;
    k.command_id = code;
    k.code = static_cast<command_code>(code);
    k.exposure_us = 1234;
    k.thresholds = {10, 20, 30, 40};
    k.trigger = {trigger_mode::external, 3, 2000};
    k.calibration = {77, 88};
    const result<std::size_t> m = encode_command(k, out, sizeof out);
    REQUIRE(m.has_value());
    frame_decoder<32> d;
    REQUIRE(d.consume(out, *m) == *m);
    const parsed_command p = parse_command(d.frame());
    REQUIRE(p.ok());
    CHECK(p.cmd.command_id == code);
    CHECK(p.cmd.code == k.code);
    if (code == 3) CHECK(p.cmd.exposure_us == 1234);
    if (code == 4) CHECK(p.cmd.thresholds == k.thresholds);
    if (code == 5) CHECK(p.cmd.trigger == k.trigger);
    if (code == 6) CHECK(p.cmd.calibration.offset_bytes == 77);
  }
}

TEST_CASE("reply: version info round trip and layout") {
  version_info v;
  v.firmware_major = 1;
  v.firmware_minor = 0xFFFF;
  v.firmware_patch = 3;
  v.serial_number = 0xDEADBEEF;
  v.max_rx_frame_bytes = 266;
  std::uint8_t out[64];
  const result<std::size_t> n = encode_version_reply(42, v, out, sizeof out);
  REQUIRE(n.has_value());
  const bytes payload = from_hex("2A 00 07 00 01 00 01 00 FF FF 03 00 EF BE AD DE 0A 01 00 00");
  CHECK(bytes(out, out + *n) == wire(raw_frame(0x11, payload)));
  CHECK(encode_version_reply(42, v, out, *n - 1).error() == status::buffer_full);
  const result<reply_view> r = decode_reply(payload.data(), payload.size());
  REQUIRE(r.has_value());
  CHECK(r->command_id == 42);
  const result<version_info> back = decode_version_info(*r);
  REQUIRE(back.has_value());
  CHECK(*back == v);

  bytes bad = payload;
  bad[5] = 1;  // reserved
  CHECK(decode_version_info(*decode_reply(bad.data(), bad.size())).error() == status::bad_format);
  CHECK(decode_version_info(*decode_reply(payload.data(), payload.size() - 1)).error() == status::truncated);
  bytes not_version = payload;
  not_version[2] = 0x06;
  CHECK(decode_version_info(*decode_reply(not_version.data(), not_version.size())).error() ==
        status::invalid_argument);
}

TEST_CASE("reply: decode_reply rejects what no sensor sends") {
  CHECK(decode_reply(nullptr, 0).error() == status::truncated);
  const bytes bad_code = from_hex("01 00 03 07");
  CHECK(decode_reply(bad_code.data(), bad_code.size()).error() == status::bad_format);
  const bytes refusal_with_data = from_hex("01 00 03 02 55");
  CHECK(decode_reply(refusal_with_data.data(), refusal_with_data.size()).error() == status::bad_format);
  std::uint8_t out[32];
  const std::uint8_t data[1] = {1};
  CHECK(encode_reply(1, 3, reply_code::busy, data, 1, out, sizeof out).error() == status::invalid_argument);
}

TEST_CASE("reply: the calibration blob is read in chunks and reassembled") {
  bytes blob(1000);
  for (std::size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<std::uint8_t>(i * 31 + 7);
  bytes assembled;
  std::uint32_t offset = 0;
  int replies = 0;
  std::vector<std::uint8_t> out(max_encoded_frame_bytes(reply_head_bytes + calibration_chunk_head_bytes + 300));
  frame_decoder<400> d;
  for (;;) {
    const calibration_request req{offset, 300};
    reply_code code = reply_code::malformed;
    // The sensor's own limit (256) is below the client's (300).
    const result<std::size_t> n = encode_calibration_reply(5, req, blob.data(), blob.size(), 256, out.data(), out.size(), code);
    REQUIRE(n.has_value());
    REQUIRE(code == reply_code::ok);
    REQUIRE(d.consume(out.data(), *n) == *n);
    const result<reply_view> r = decode_reply(d.frame());
    REQUIRE(r.has_value());
    const result<calibration_chunk> c = decode_calibration_chunk(*r);
    REQUIRE(c.has_value());
    CHECK(c->total_bytes == 1000);
    CHECK(c->offset_bytes == offset);
    CHECK(c->chunk_bytes == (1000 - offset < 256 ? 1000 - offset : 256));
    assembled.insert(assembled.end(), c->data, c->data + c->chunk_bytes);
    offset += c->chunk_bytes;
    ++replies;
    if (offset == c->total_bytes) break;
  }
  CHECK(replies == 4);
  CHECK(assembled == blob);

  reply_code code = reply_code::ok;
  std::uint8_t small[64];
  // Offset at the end: ok with an empty chunk. Past it: out_of_range. No blob: not_available.
  REQUIRE(encode_calibration_reply(5, {1000, 300}, blob.data(), blob.size(), 256, small, sizeof small, code).has_value());
  CHECK(code == reply_code::ok);
  REQUIRE(encode_calibration_reply(5, {1001, 300}, blob.data(), blob.size(), 256, small, sizeof small, code).has_value());
  CHECK(code == reply_code::out_of_range);
  REQUIRE(encode_calibration_reply(5, {0, 300}, nullptr, 0, 256, small, sizeof small, code).has_value());
  CHECK(code == reply_code::not_available);
  // A frame that does not fit the caller's buffer.
  CHECK(encode_calibration_reply(5, {0, 300}, blob.data(), blob.size(), 256, small, sizeof small, code).error() ==
        status::buffer_full);

  // Chunks that contradict themselves are refused.
  bytes chunk = from_hex("06 00 06 00");
  put_le(chunk, 10, 4);   // total
  put_le(chunk, 8, 4);    // offset
  put_le(chunk, 3, 2);    // chunk: 8 + 3 > 10
  chunk = concat(chunk, from_hex("01 02 03"));
  CHECK(decode_calibration_chunk(*decode_reply(chunk.data(), chunk.size())).error() == status::bad_format);
  CHECK(decode_calibration_chunk(*decode_reply(chunk.data(), chunk.size() - 1)).error() == status::truncated);
}

}  // namespace ridgeline_test_command
