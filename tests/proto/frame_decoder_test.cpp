#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "proto_test_support.hpp"
#include "ridgeline/proto/frame.hpp"
#include "ridgeline/proto/frame_decoder.hpp"

namespace ridgeline_test_frame_decoder {

using namespace ridgeline;
using namespace ridgeline::proto;
using namespace ridgeline_test_proto_support;

struct received {
  std::uint8_t type;
  bytes payload;
};

template <std::size_t N>
std::vector<received> feed_all(frame_decoder<N>& d, const bytes& stream) {
  std::vector<received> out;
  d.feed(stream.data(), stream.size(), [&](const frame_view& f) {
    out.push_back({static_cast<std::uint8_t>(f.type), bytes(f.payload, f.payload + f.payload_bytes)});
  });
  return out;
}

bytes operator+(bytes a, const bytes& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Every field of the counters, so that a test states all of them.
struct expected_counts {
  std::uint32_t ok = 0, idle = 0, oversized = 0, cobs = 0, truncated = 0, bad_length = 0, bad_crc = 0,
                bad_magic = 0, version = 0, type = 0;
};
void check_counts(const frame_decoder_counters& c, const expected_counts& e) {
  CHECK(c.frames_ok == e.ok);
  CHECK(c.idle_delimiters == e.idle);
  CHECK(c.oversized == e.oversized);
  CHECK(c.cobs_error == e.cobs);
  CHECK(c.truncated == e.truncated);
  CHECK(c.bad_length == e.bad_length);
  CHECK(c.bad_crc == e.bad_crc);
  CHECK(c.bad_magic == e.bad_magic);
  CHECK(c.unknown_version == e.version);
  CHECK(c.unknown_type == e.type);
}

const bytes payload_a = from_hex("11 00 22 33 00 00 44");
const bytes payload_b = from_hex("55 66");

TEST_CASE("decoder: garbage before a frame is one cobs error, then the frame") {
  frame_decoder<64> d;
  const bytes stream = from_hex("12 34 56 00") + wire(raw_frame(0x03, payload_a));
  const std::vector<received> r = feed_all(d, stream);
  REQUIRE(r.size() == 1);
  CHECK(r[0].payload == payload_a);
  expected_counts e;
  e.ok = 1;
  e.cobs = 1;
  check_counts(d.counters(), e);
}

TEST_CASE("decoder: joining mid-frame, a flipped bit, a truncated frame, and recovery after each") {
  const bytes good = wire(raw_frame(0x03, payload_a));
  // The tail of a frame whose start was missed: decodes to a short or CRC-failing frame.
  bytes tail(good.begin() + 8, good.end());
  // A flipped bit in a data byte (not a code byte, not turning into 0x00).
  bytes flipped = good;
  REQUIRE(flipped[3] != 0);
  flipped[3] ^= 0x04;
  REQUIRE(flipped[3] != 0);
  // A frame cut short and closed on a block boundary: the length field promises more.
  bytes raw = raw_frame(0x03, payload_a);
  bytes cut_raw(raw.begin(), raw.end() - 3);
  const bytes cut = wire(cut_raw);
  // A frame cut inside a COBS block.
  bytes cut_block(good.begin(), good.begin() + 4);
  cut_block.push_back(0);

  frame_decoder<64> d;
  const bytes stream = tail + good + flipped + good + cut + good + cut_block + wire(raw_frame(0x01, payload_b));
  const std::vector<received> r = feed_all(d, stream);
  REQUIRE(r.size() == 4);
  CHECK(r[0].payload == payload_a);
  CHECK(r[3].type == 0x01);
  CHECK(r[3].payload == payload_b);
  const frame_decoder_counters& c = d.counters();
  CHECK(c.frames_ok == 4);
  CHECK(c.rejected() == 4);
  CHECK(c.bad_crc >= 1);  // the flipped bit (and maybe the tail)
  CHECK(c.truncated >= 1);  // the cut frame
  CHECK(c.cobs_error >= 1);  // the frame cut inside a block
}

TEST_CASE("decoder: each rejection reason is counted exactly") {
  frame_decoder<32> d;  // payloads of up to 22 bytes
  const bytes ok = wire(raw_frame(0x10, payload_a));
  bytes flipped = ok;
  flipped[2] ^= 0x01;
  bytes raw = raw_frame(0x10, payload_a);
  const bytes stream = from_hex("00 00") +                                     // 2 idle
                       ok +                                                    // ok
                       wire(raw_frame(0x10, bytes(23, 0x5A))) +                // oversized
                       ok +                                                    // ok
                       from_hex("05 01 02 00") +                               // cobs
                       wire(from_hex("52 4C 01 10 00")) +                      // truncated (< 10)
                       wire(bytes(raw.begin(), raw.end() - 1)) +               // truncated (length)
                       wire(raw_frame(0x10, payload_a, 1, 0x52, 0x4C, 6)) +    // bad_length
                       flipped +                                               // bad_crc
                       wire(raw_frame(0x10, payload_a, 1, 0x41, 0x4C)) +       // bad_magic
                       wire(raw_frame(0x10, payload_a, 2)) +                   // unknown_version
                       wire(raw_frame(0x10, payload_a, 0)) +                   // unknown_version
                       wire(raw_frame(0x20, payload_a)) +                      // unknown_type
                       ok;                                                     // ok
  // Byte by byte, recording each event.
  std::vector<frame_error> reasons;
  for (std::uint8_t b : stream) {
    const decode_event ev = d.push(b);
    if (ev == decode_event::rejected) reasons.push_back(d.last_error());
    if (ev == decode_event::frame) {
      CHECK(d.last_error() == frame_error::none);
      CHECK(bytes(d.frame().payload, d.frame().payload + d.frame().payload_bytes) == payload_a);
      CHECK(d.frame_size() == payload_a.size() + frame_overhead_bytes);
    }
  }
  const std::vector<frame_error> expected_reasons{
      frame_error::oversized, frame_error::cobs_error, frame_error::truncated, frame_error::truncated,
      frame_error::bad_length, frame_error::bad_crc, frame_error::bad_magic, frame_error::unknown_version,
      frame_error::unknown_version, frame_error::unknown_type};
  CHECK(reasons == expected_reasons);
  expected_counts e;
  e.ok = 3;
  e.idle = 2;
  e.oversized = 1;
  e.cobs = 1;
  e.truncated = 2;
  e.bad_length = 1;
  e.bad_crc = 1;
  e.bad_magic = 1;
  e.version = 2;
  e.type = 1;
  check_counts(d.counters(), e);
  CHECK(d.counters().count(frame_error::truncated) == 2);
  CHECK(d.counters().rejected() == 10);
  d.clear_counters();
  check_counts(d.counters(), expected_counts{});
}

TEST_CASE("decoder: a frame of exactly MaxFrameBytes is taken, one byte more is oversized") {
  frame_decoder<40> d;
  static_assert(frame_decoder<40>::max_frame_payload_bytes == 30, "capacity arithmetic");
  const bytes fits(30, 0x33), too_big(31, 0x33);
  const std::vector<received> r =
      feed_all(d, wire(raw_frame(0x02, fits)) + wire(raw_frame(0x02, too_big)) + wire(raw_frame(0x02, fits)));
  REQUIRE(r.size() == 2);
  CHECK(r[0].payload == fits);
  CHECK(r[1].payload == fits);
  CHECK(d.counters().oversized == 1);
  CHECK(d.counters().rejected() == 1);
}

TEST_CASE("decoder: a long run without delimiter never grows past the buffer") {
  frame_decoder<16> d;
  bytes noise(10000);
  std::mt19937 rng(3);
  for (auto& b : noise) b = static_cast<std::uint8_t>(1 + rng() % 255);
  for (std::uint8_t b : noise) {
    CHECK(d.push(b) == decode_event::none);
    CHECK(d.pending_bytes() <= 16);
  }
  const std::vector<received> r = feed_all(d, from_hex("00") + wire(raw_frame(0x03, from_hex("01 02"))));
  REQUIRE(r.size() == 1);
  CHECK(d.counters().oversized == 1);
  CHECK(d.counters().idle_delimiters == 0);
}

TEST_CASE("decoder: chunks of any size give the same frames as single bytes") {
  bytes stream;
  std::mt19937 rng(11);
  for (int i = 0; i < 30; ++i) {
    bytes p(rng() % 40);
    for (auto& b : p) b = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : rng());
    stream = stream + wire(raw_frame(0x01, p));
    if (i % 4 == 0) stream = stream + from_hex("7E 7E 00");  // garbage in between
  }
  frame_decoder<64> one;
  std::vector<received> by_byte;
  for (std::uint8_t b : stream)
    if (one.push(b) == decode_event::frame)
      by_byte.push_back({0x01, bytes(one.frame().payload, one.frame().payload + one.frame().payload_bytes)});
  CHECK(by_byte.size() == 30);
  for (std::size_t chunk = 1; chunk < 20; ++chunk) {
    CAPTURE(chunk);
    // consume(): stops after each frame's delimiter; the caller resumes with the rest.
    frame_decoder<64> d;
    std::vector<received> consumed;
    // feed(): a callback per frame.
    frame_decoder<64> f;
    std::vector<received> fed;
    for (std::size_t pos = 0; pos < stream.size(); pos += chunk) {
      const std::size_t n = stream.size() - pos < chunk ? stream.size() - pos : chunk;
      std::size_t used = 0;
      while (used < n) {
        const std::size_t before = d.counters().frames_ok;
        used += d.consume(stream.data() + pos + used, n - used);
        if (d.counters().frames_ok != before)
          consumed.push_back({0x01, bytes(d.frame().payload, d.frame().payload + d.frame().payload_bytes)});
      }
      f.feed(stream.data() + pos, n, [&](const frame_view& v) {
        fed.push_back({0x01, bytes(v.payload, v.payload + v.payload_bytes)});
      });
    }
    REQUIRE(fed.size() == by_byte.size());
    REQUIRE(consumed.size() == by_byte.size());
    for (std::size_t i = 0; i < fed.size(); ++i) {
      CHECK(fed[i].payload == by_byte[i].payload);
      CHECK(consumed[i].payload == by_byte[i].payload);
    }
    CHECK(f.counters().rejected() == one.counters().rejected());
    CHECK(d.counters().rejected() == one.counters().rejected());
  }
}

TEST_CASE("decoder: consume() stops after each frame") {
  const bytes stream = wire(raw_frame(0x03, payload_a)) + wire(raw_frame(0x03, payload_b));
  frame_decoder<64> d;
  const std::size_t first = d.consume(stream.data(), stream.size());
  CHECK(first == wire(raw_frame(0x03, payload_a)).size());
  CHECK(bytes(d.frame().payload, d.frame().payload + d.frame().payload_bytes) == payload_a);
  const std::size_t second = d.consume(stream.data() + first, stream.size() - first);
  CHECK(first + second == stream.size());
  CHECK(bytes(d.frame().payload, d.frame().payload + d.frame().payload_bytes) == payload_b);
  CHECK(d.consume(stream.data(), 3) == 3);  // no frame completes
  d.reset();
  CHECK(d.pending_bytes() == 0);
}

TEST_CASE("decoder: a stream of frames with random corruption recovers at the next frame") {
  std::mt19937 rng(2024);
  const int frames = 400;
  bytes stream;
  std::vector<bytes> sent;
  std::vector<bool> expect_received;
  bool previous_lost_delimiter = false;
  for (int i = 0; i < frames; ++i) {
    bytes p(4 + rng() % 60);
    for (auto& b : p) b = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0 : rng());
    p[0] = static_cast<std::uint8_t>(i);
    p[1] = static_cast<std::uint8_t>(i >> 8);
    bytes w = wire(raw_frame(0x01, p));
    const unsigned kind = rng() % 6;  // 0..2 intact, 3 flip a bit, 4 drop a byte, 5 lose the delimiter
    bool intact = true;
    const std::size_t at = rng() % (w.size() - 1);  // never the delimiter itself
    if (kind == 3) {
      const std::uint8_t mask = static_cast<std::uint8_t>(1u << (rng() % 8));
      w[at] ^= mask;
      intact = false;
    } else if (kind == 4) {
      w.erase(w.begin() + static_cast<std::ptrdiff_t>(at));
      intact = false;
    } else if (kind == 5) {
      w.pop_back();
      intact = false;
    }
    // A frame whose predecessor lost its delimiter is merged with it and lost too.
    expect_received.push_back(intact && !previous_lost_delimiter);
    previous_lost_delimiter = kind == 5;
    sent.push_back(p);
    stream = stream + w;
    if (rng() % 10 == 0) {  // line noise between frames, closed by a 0x00 (which also ends a merged frame)
      stream = stream + from_hex("F0 0D 00");
      previous_lost_delimiter = false;
    }
  }
  frame_decoder<80> d;
  const std::vector<received> r = feed_all(d, stream);
  std::vector<bytes> expected;
  for (int i = 0; i < frames; ++i)
    if (expect_received[static_cast<std::size_t>(i)]) expected.push_back(sent[static_cast<std::size_t>(i)]);
  REQUIRE(r.size() == expected.size());
  for (std::size_t i = 0; i < r.size(); ++i) CHECK(r[i].payload == expected[i]);
  CHECK(d.counters().frames_ok == expected.size());
  CHECK(expected.size() > frames / 3);
  CHECK(d.counters().rejected() > 0);
}

}  // namespace ridgeline_test_frame_decoder

namespace ridgeline_test_frame_decoder {

// feed() and consume() take runs (the bytes up to each 0x00, the data of a COBS block copied at
// once); push() stays byte by byte, the definition. On streams of good frames, frames with
// flipped bits, zeroed, dropped and inserted bytes, cut frames, garbage and frames too large for
// the buffer, in random chunks: the same frames, errors, counters and bytes pending.
TEST_CASE("decoder: feed and consume in runs equal push byte by byte on damaged streams") {
  constexpr std::size_t max_frame = 700;
  std::mt19937 rng(1618);
  auto bytewise = std::make_unique<frame_decoder<max_frame>>();
  auto fed = std::make_unique<frame_decoder<max_frame>>();
  auto consumed = std::make_unique<frame_decoder<max_frame>>();
  std::size_t total_frames = 0, total_rejected = 0;
  for (int trial = 0; trial < 40; ++trial) {
    bytes stream;
    const int pieces = 1 + static_cast<int>(rng() % 12);
    for (int k = 0; k < pieces; ++k) {
      const unsigned zeros[] = {0, 2, 30, 128};
      const std::size_t len = rng() % 4 == 0 ? rng() % 1000 : rng() % 300;  // some beyond the buffer
      bytes frame(max_encoded_frame_bytes(len));
      const bytes payload = random_wire_bytes(rng, len, zeros[rng() % 4]);
      const result<std::size_t> n = encode_frame(rng() % 2 ? message_type::profile : message_type::reply,
                                                 payload.data(), len, frame.data(), frame.size());
      REQUIRE(n.has_value());
      frame.resize(*n);
      switch (rng() % 8) {
        case 0: frame[rng() % frame.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8)); break;
        case 1: frame[rng() % (frame.size() - 1)] = 0; break;
        case 2: frame.erase(frame.begin() + static_cast<std::ptrdiff_t>(rng() % (frame.size() - 1))); break;
        case 3: frame.insert(frame.begin() + static_cast<std::ptrdiff_t>(rng() % frame.size()), static_cast<std::uint8_t>(1 + rng() % 255)); break;
        case 4: frame.erase(frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(rng() % frame.size())); break;
        case 5: frame = random_wire_bytes(rng, rng() % 400, zeros[rng() % 4]); break;
        default: break;  // intact
      }
      if (rng() % 5 == 0) frame.push_back(0);  // an idle delimiter
      stream.insert(stream.end(), frame.begin(), frame.end());
    }
    if (rng() % 2 == 0) stream.resize(stream.size() - rng() % (stream.size() / 2 + 1));  // cut off mid-frame
    // The definition: push() one byte at a time.
    std::vector<bytes> want_frames;
    for (std::uint8_t b : stream) {
      const decode_event e = bytewise->push(b);
      if (e == decode_event::frame) want_frames.emplace_back(bytewise->frame_bytes(), bytewise->frame_bytes() + bytewise->frame_size());
    }
    // feed() in random chunks.
    std::vector<bytes> got_frames;
    for (std::size_t at = 0; at < stream.size();) {
      const std::size_t n = std::min<std::size_t>(stream.size() - at, 1 + rng() % (rng() % 2 ? 9 : 900));
      fed->feed(stream.data() + at, n, [&](const frame_view& f) {
        got_frames.emplace_back(f.payload - frame_header_bytes, f.payload + f.payload_bytes + frame_crc_bytes);
      });
      at += n;
    }
    CHECK(got_frames == want_frames);
    // consume() in random chunks, stopping after each frame.
    std::vector<bytes> consumed_frames;
    for (std::size_t at = 0; at < stream.size();) {
      const std::size_t n = std::min<std::size_t>(stream.size() - at, 1 + rng() % 700);
      for (std::size_t used = 0; used < n;) {
        const std::uint32_t ok_before = consumed->counters().frames_ok;
        const std::size_t took = consumed->consume(stream.data() + at + used, n - used);
        REQUIRE(took >= 1);
        REQUIRE(took <= n - used);
        used += took;
        if (consumed->counters().frames_ok != ok_before) {
          CHECK(stream[at + used - 1] == 0);
          consumed_frames.emplace_back(consumed->frame_bytes(), consumed->frame_bytes() + consumed->frame_size());
        } else {
          CHECK(used == n);  // consume() takes everything when no frame completes
        }
      }
      at += n;
    }
    CHECK(consumed_frames == want_frames);
    const frame_decoder_counters& c = bytewise->counters();
    for (const frame_decoder<max_frame>* d : {fed.get(), consumed.get()}) {
      for (frame_error e : {frame_error::none, frame_error::oversized, frame_error::cobs_error, frame_error::truncated,
                            frame_error::bad_length, frame_error::bad_crc, frame_error::bad_magic,
                            frame_error::unknown_version, frame_error::unknown_type})
        CHECK(d->counters().count(e) == c.count(e));
      CHECK(d->counters().idle_delimiters == c.idle_delimiters);
      CHECK(d->pending_bytes() == bytewise->pending_bytes());
      CHECK(d->last_error() == bytewise->last_error());
    }
    total_frames += want_frames.size();
    total_rejected = c.rejected();
  }
  CHECK(total_frames > 20);
  CHECK(total_rejected > 40);
  CHECK(bytewise->counters().oversized > 0);
  CHECK(bytewise->counters().cobs_error > 0);
  CHECK(bytewise->counters().bad_crc > 0);
}

}  // namespace ridgeline_test_frame_decoder
