// libFuzzer target: the streaming frame decoder and every message decoder behind it.
//
// Input byte 0 chooses the chunk size (bits 0-3) and the mode (bit 7):
//   raw mode         the rest is a byte stream, fed as it is;
//   structured mode  the rest is records [type][length][length payload bytes][flip], each made
//                    into a valid frame by encode_frame (so the fuzzer reaches the message
//                    decoders without having to find CRCs), with bit `flip` of the frame's
//                    encoding inverted when flip != 0.
// Invariants (a violation traps): every 0x00 is counted exactly once; the decoder never holds
// more than its buffer; chunked and byte-wise feeding agree; every verified frame re-encodes to
// the bytes it came from (or to their one accepted non-minimal COBS form) and decodes again to
// the same frame; every message that decodes re-encodes to the same frame; in structured mode
// every frame left intact is received.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/proto/protocol.hpp"

namespace {

using namespace ridgeline;
using namespace ridgeline::proto;

#define FUZZ_CHECK(cond)       \
  do {                         \
    if (!(cond)) __builtin_trap(); \
  } while (0)

constexpr std::size_t max_frame = 300;
constexpr std::size_t max_wire = max_encoded_frame_bytes(max_frame - frame_overhead_bytes);
using decoder = frame_decoder<max_frame>;

bool same_bytes(const std::uint8_t* a, std::size_t na, const std::uint8_t* b, std::size_t nb) {
  return na == nb && (na == 0 || std::memcmp(a, b, na) == 0);
}

// A typed message that decodes must re-encode to exactly `frame_wire` (the canonical frame).
void check_message(const frame_view& f, const std::uint8_t* frame_wire, std::size_t frame_wire_size) {
  static std::uint8_t out[max_wire];
  switch (f.type) {
    case message_type::profile: {
      static profile_point points[max_frame];
      const result<profile_header> h = decode_profile(f, points, max_frame);
      if (!h) {
        FUZZ_CHECK(h.error() == status::truncated || h.error() == status::bad_format);
        return;
      }
      FUZZ_CHECK(profile_payload_bytes(h->point_count, h->has_x()) == f.payload_bytes);
      const result<std::size_t> n = encode_profile(*h, points, h->point_count, out, sizeof out);
      FUZZ_CHECK(n.has_value() && same_bytes(out, *n, frame_wire, frame_wire_size));
      return;
    }
    case message_type::measurement: {
      static measurement_result<8> m;
      const status s = decode_measurement(f, m);
      if (s != status::ok) {
        FUZZ_CHECK(s == status::truncated || s == status::bad_format || s == status::too_large);
        return;
      }
      const result<std::size_t> n = encode_measurement(m, out, sizeof out);
      FUZZ_CHECK(n.has_value() && same_bytes(out, *n, frame_wire, frame_wire_size));
      return;
    }
    case message_type::health: {
      const result<health_message> h = decode_health(f);
      if (!h) return;
      const result<std::size_t> n = encode_health(*h, out, sizeof out);
      FUZZ_CHECK(n.has_value() && same_bytes(out, *n, frame_wire, frame_wire_size));
      return;
    }
    case message_type::scan_end: {
      const result<scan_end_message> e = decode_scan_end(f);
      if (!e) return;
      const result<std::size_t> n = encode_scan_end(*e, out, sizeof out);
      FUZZ_CHECK(n.has_value() && same_bytes(out, *n, frame_wire, frame_wire_size));
      return;
    }
    case message_type::command: {
      const parsed_command p = parse_command(f);
      if (!p.ok()) return;
      const result<std::size_t> n = encode_command(p.cmd, out, sizeof out);
      FUZZ_CHECK(n.has_value() && same_bytes(out, *n, frame_wire, frame_wire_size));
      return;
    }
    case message_type::reply: {
      const result<reply_view> r = decode_reply(f);
      if (!r) return;
      FUZZ_CHECK(r->data_bytes + reply_head_bytes == f.payload_bytes);
      const result<std::size_t> n =
          encode_reply(r->command_id, r->command_code, r->code, r->data, r->data_bytes, out, sizeof out);
      FUZZ_CHECK(n.has_value() && same_bytes(out, *n, frame_wire, frame_wire_size));
      const result<version_info> v = decode_version_info(*r);
      if (v) {
        const result<std::size_t> m = encode_version_reply(r->command_id, *v, out, sizeof out);
        FUZZ_CHECK(m.has_value() && same_bytes(out, *m, frame_wire, frame_wire_size));
      }
      const result<calibration_chunk> c = decode_calibration_chunk(*r);
      if (c) FUZZ_CHECK(c->offset_bytes <= c->total_bytes && c->chunk_bytes <= c->total_bytes - c->offset_bytes);
      return;
    }
  }
  FUZZ_CHECK(false);  // the decoder let an unknown type through
}

// A verified frame, the encoded bytes it came from (segment, without the delimiter).
void check_frame_out(const decoder& d, const std::uint8_t* segment, std::size_t segment_size) {
  const frame_view& f = d.frame();
  FUZZ_CHECK(d.frame_size() == f.payload_bytes + frame_overhead_bytes);
  FUZZ_CHECK(d.frame_size() <= max_frame);
  FUZZ_CHECK(f.payload == d.frame_bytes() + frame_header_bytes);
  // The segment un-stuffs to the frame's bytes.
  static std::uint8_t raw[max_frame];
  const result<std::size_t> u = cobs_decode(segment, segment_size, raw, sizeof raw);
  FUZZ_CHECK(u.has_value() && same_bytes(raw, *u, d.frame_bytes(), d.frame_size()));
  // Re-encoding gives the segment: minimal COBS, or the segment has the one other form the
  // decoder accepts (a final empty 0x01 block after a full block).
  static std::uint8_t wire[max_wire];
  const result<std::size_t> n = encode_frame(f.type, f.payload, f.payload_bytes, wire, sizeof wire);
  FUZZ_CHECK(n.has_value() && *n >= 1 && wire[*n - 1] == 0);
  const std::size_t enc = *n - 1;
  const bool minimal = same_bytes(wire, enc, segment, segment_size);
  const bool paper_form = segment_size == enc + 1 && segment[enc] == 0x01 && same_bytes(wire, enc, segment, enc);
  FUZZ_CHECK(minimal || paper_form);
  // The re-encoding decodes to the same frame in a fresh decoder.
  static decoder again;
  again.reset();
  again.clear_counters();
  FUZZ_CHECK(again.consume(wire, *n) == *n);
  FUZZ_CHECK(again.counters().frames_ok == 1 && again.counters().rejected() == 0);
  FUZZ_CHECK(same_bytes(again.frame_bytes(), again.frame_size(), d.frame_bytes(), d.frame_size()));
  check_message(f, wire, *n);
}

void check_counters_equal(const frame_decoder_counters& a, const frame_decoder_counters& b) {
  FUZZ_CHECK(a.frames_ok == b.frames_ok && a.idle_delimiters == b.idle_delimiters && a.oversized == b.oversized &&
             a.cobs_error == b.cobs_error && a.truncated == b.truncated && a.bad_length == b.bad_length &&
             a.bad_crc == b.bad_crc && a.bad_magic == b.bad_magic && a.unknown_version == b.unknown_version &&
             a.unknown_type == b.unknown_type);
}

// Runs the stream through a byte-wise and a chunked decoder; returns the frames received.
std::size_t run_stream(const std::uint8_t* s, std::size_t size, std::size_t chunk) {
  static decoder bytewise;
  static decoder chunked;
  bytewise.reset();
  bytewise.clear_counters();
  chunked.reset();
  chunked.clear_counters();
  std::size_t zeros = 0;
  std::size_t segment_start = 0;
  std::size_t frames = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const decode_event e = bytewise.push(s[i]);
    FUZZ_CHECK(bytewise.pending_bytes() <= max_frame);
    if (s[i] != 0) {
      FUZZ_CHECK(e == decode_event::none);
      continue;
    }
    ++zeros;
    if (e == decode_event::frame) {
      ++frames;
      FUZZ_CHECK(bytewise.last_error() == frame_error::none);
      check_frame_out(bytewise, s + segment_start, i - segment_start);
    } else if (e == decode_event::rejected) {
      FUZZ_CHECK(bytewise.last_error() != frame_error::none);
    } else {
      FUZZ_CHECK(i == segment_start);  // an idle delimiter: nothing since the previous one
    }
    segment_start = i + 1;
  }
  const frame_decoder_counters& c = bytewise.counters();
  FUZZ_CHECK(c.frames_ok + c.idle_delimiters + c.rejected() == zeros);
  FUZZ_CHECK(c.frames_ok == frames);

  std::size_t chunked_frames = 0;
  for (std::size_t pos = 0; pos < size; pos += chunk) {
    const std::size_t n = size - pos < chunk ? size - pos : chunk;
    chunked.feed(s + pos, n, [&](const frame_view& f) {
      ++chunked_frames;
      FUZZ_CHECK(f.payload_bytes + frame_overhead_bytes <= max_frame);
    });
  }
  FUZZ_CHECK(chunked_frames == frames);
  check_counters_equal(c, chunked.counters());
  FUZZ_CHECK(chunked.pending_bytes() == bytewise.pending_bytes());
  return frames;
}

// Structured mode: records made into valid frames, some with one bit flipped.
void run_structured(const std::uint8_t* data, std::size_t size, std::size_t chunk) {
  static std::uint8_t stream[16 * 1024];
  std::size_t used = 0;
  std::size_t expected = 0;
  std::size_t flipped = 0;
  std::size_t pos = 0;
  while (pos + 2 <= size) {
    const std::uint8_t type = data[pos];
    const std::size_t len = data[pos + 1];
    pos += 2;
    if (pos + len + 1 > size) break;
    const std::uint8_t* payload = data + pos;
    const std::uint8_t flip = data[pos + len];
    pos += len + 1;
    const message_type t = static_cast<message_type>(is_known_message_type(type) ? type : 0x01);
    const result<std::size_t> n = encode_frame(t, payload, len, stream + used, sizeof stream - used);
    if (!n) {
      FUZZ_CHECK(n.error() == status::buffer_full);
      break;
    }
    bool intact = true;
    if (flip != 0) {
      const std::size_t bit = (static_cast<std::size_t>(flip) * 7u) % (8u * (*n - 1));
      stream[used + bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
      intact = false;
      ++flipped;
    }
    // A frame bigger than the decoder's buffer is oversized; an intact one that fits arrives.
    if (intact && len + frame_overhead_bytes <= max_frame) ++expected;
    // The flip never touches the delimiter, so a damaged frame never takes the next one with it.
    used += *n;
  }
  const std::size_t got = run_stream(stream, used, chunk);
  FUZZ_CHECK(got >= expected);
  // A flip that is not caught (a changed code byte can, with odds of about 2^-32) or that makes
  // a 0x00 splitting the frame in two yields at most two extra frames.
  FUZZ_CHECK(got <= expected + 2 * flipped);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = (data[0] & 0x0Fu) + 1u;
  if ((data[0] & 0x80u) != 0) run_structured(data + 1, size - 1, chunk);
  else run_stream(data + 1, size - 1, chunk);
  // The one-shot COBS decoder over the raw input, into a small buffer: never outside it.
  static std::uint8_t small[64];
  const result<std::size_t> d = cobs_decode(data, size, small, sizeof small);
  if (d) FUZZ_CHECK(*d <= sizeof small);
  return 0;
}
