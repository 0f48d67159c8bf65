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
// every frame left intact is received; Z-only rows (check_profile_row) are the builder's rows and
// survive the wire.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/proto/profile_row.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/proto/scan_map.hpp"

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

// Z-only profiles (proto/profile_row.hpp) from any decoded profile: the row resampler is the
// depth map builder's own resampling, for the profile's points on a grid drawn from its header;
// a Z-only profile laid onto a grid (decode_profile_row) is refused without writing anything or
// holds its points' Z in their cells and nothing elsewhere; a row sent again as a Z-only profile
// (encode_profile_row) decodes to the same row, and the map built from it (z_map_config) is the row.
void check_z_only_on_grid(const profile_header& h, const profile_point* points, std::int32_t cells_before,
                          std::int32_t width);
void check_profile_row(const profile_header& h, const profile_point* points) {
  constexpr std::int32_t max_w = 64;
  static profile_point_um um[max_frame];
  static std::int32_t row[max_w + 1], back[max_w + 1], cells[max_w];
  static depth_map_builder<max_w> builder;
  FUZZ_CHECK(profile_points_um(h, points, um, max_frame) == status::ok);
  // A grid from the header's bytes: cells of 1..1024 um, 1..64 of them, around the points' X.
  const std::int32_t cell = 1 + static_cast<std::int32_t>(h.sequence & 0x3FFu);
  const std::int32_t width = 1 + static_cast<std::int32_t>((h.sequence >> 10) & 0x3Fu);
  const std::int32_t x0 = static_cast<std::int32_t>(h.x_offset_nm / 1000) - static_cast<std::int32_t>((h.sequence >> 16) & 0xFFu) * cell;
  const row_grid g{x0, cell, width};
  depth_builder_config cfg;
  cfg.max_gap_um = static_cast<std::int32_t>(h.exposure_us & 0xFFFFu);
  cfg.z_min_um = -static_cast<std::int32_t>(h.encoder_count & 0xFFFFFF);
  cfg.z_max_um = static_cast<std::int32_t>((h.encoder_count >> 24) & 0xFFFFFF);
  row[width] = 12345;
  FUZZ_CHECK(resample_profile_row(um, h.point_count, g, cfg, row, max_w) == status::ok);
  FUZZ_CHECK(row[width] == 12345);
  const depth_map map(cells, width, 1, width, cell, 1, x0, 0);
  FUZZ_CHECK(builder.begin(map, cfg) == status::ok);
  FUZZ_CHECK(builder.push_profile_um(0, um, h.point_count).has_value());
  FUZZ_CHECK(builder.finish() == status::ok);
  for (std::int32_t i = 0; i < width; ++i) FUZZ_CHECK(row[i] == cells[i]);
  // The row as a Z-only profile, and back onto the grid.
  static profile_point scratch[max_w], again[max_w];
  static std::uint8_t wire[max_encoded_frame_bytes(profile_payload_bytes(max_w, false))];
  static frame_decoder<profile_payload_bytes(max_w, false) + frame_overhead_bytes> d;
  profile_header rh;
  rh.sequence = h.sequence;
  const result<std::size_t> n = encode_profile_row(rh, row, g, scratch, max_w, wire, sizeof wire);
  if (!n) {
    FUZZ_CHECK(n.error() == status::too_large);  // only an X or Z beyond the header's range
    return;
  }
  d.reset();
  FUZZ_CHECK(d.consume(wire, *n) == *n && d.last_error() == frame_error::none);
  const result<profile_header> rd = decode_profile(d.frame(), again, max_w);
  FUZZ_CHECK(rd.has_value() && !rd->has_x());
  FUZZ_CHECK(decode_profile_row(*rd, again, g, back, max_w) == status::ok);
  for (std::int32_t i = 0; i < width; ++i) {
    if (row[i] == depth_invalid_um) FUZZ_CHECK(back[i] == depth_invalid_um);
    else FUZZ_CHECK(back[i] - row[i] <= static_cast<std::int32_t>(rd->z_scale_nm / 2000) &&
                    row[i] - back[i] <= static_cast<std::int32_t>(rd->z_scale_nm / 2000));
    if (rd->z_scale_nm == 1000) FUZZ_CHECK(back[i] == row[i]);
  }
  // The map a receiver builds from the samples as read (z_map_config) over the grid's own
  // cells is the row (exact Z only: a coarser scale may move a sample out of the Z window).
  if (rd->z_scale_nm == 1000) {
    static profile_point_um read[max_w];
    FUZZ_CHECK(profile_points_um(*rd, again, read, max_w) == status::ok);
    FUZZ_CHECK(builder.begin(map, z_map_config(cfg, g)) == status::ok);
    FUZZ_CHECK(builder.push_profile_um(0, read, rd->point_count).has_value());
    FUZZ_CHECK(builder.finish() == status::ok);
    for (std::int32_t i = 0; i < width; ++i) FUZZ_CHECK(cells[i] == row[i]);
  }
  // The fuzzed profile itself laid onto the grid: refused and untouched, or exactly its points.
  if (h.has_x()) {
    back[0] = 777;
    FUZZ_CHECK(decode_profile_row(h, points, g, back, max_w) == status::bad_format && back[0] == 777);
    return;
  }
  // As sent, and with X on whole um (so that it can lie on a grid's cells): refused and
  // untouched, or the points' Z in their cells.
  for (int pass = 0; pass < 2; ++pass) {
    profile_header zh = h;
    if (pass == 1) {
      zh.x_offset_nm = static_cast<std::int32_t>(zh.x_offset_nm / 1000 * 1000);
      zh.x_scale_nm = zh.x_scale_nm / 1000 * 1000 + (zh.x_scale_nm < 1000 ? 1000 : 0);
    }
    check_z_only_on_grid(zh, points, static_cast<std::int32_t>((h.sequence >> 16) & 0xFFu), width);
  }
}

// A grid of `width` cells of the profile's spacing (whole um, else 1 um) whose column
// `cells_before` is at the profile's first point's X (whole um).
void check_z_only_on_grid(const profile_header& h, const profile_point* points, std::int32_t cells_before,
                          std::int32_t width) {
  constexpr std::int32_t max_w = 64;
  static std::int32_t back[max_w + 1];
  static profile_point_um um[max_frame];
  FUZZ_CHECK(profile_points_um(h, points, um, max_frame) == status::ok);
  const std::int64_t cell = h.x_scale_nm % 1000 == 0 && h.x_scale_nm / 1000 <= 0x7FFFFFFFu ? h.x_scale_nm / 1000 : 1;
  const std::int64_t x0_64 = h.x_offset_nm / 1000 - cells_before * cell;
  if (x0_64 < INT32_MIN || x0_64 > INT32_MAX) return;
  const std::int32_t x0 = static_cast<std::int32_t>(x0_64);
  const row_grid own{x0, static_cast<std::int32_t>(cell), width};
  for (std::int32_t i = 0; i <= max_w; ++i) back[i] = 777;
  const status s = decode_profile_row(h, points, own, back, max_w);
  if (s != status::ok) {
    FUZZ_CHECK(s == status::bad_format || s == status::invalid_argument);
    for (std::int32_t i = 0; i <= max_w; ++i) FUZZ_CHECK(back[i] == 777);
    return;
  }
  const std::int64_t first = (static_cast<std::int64_t>(h.x_offset_nm) - static_cast<std::int64_t>(x0) * 1000) /
                             (static_cast<std::int64_t>(own.cell_x_um) * 1000);
  std::size_t held = 0;
  for (std::int32_t i = 0; i < width; ++i) held += back[i] != depth_invalid_um ? 1 : 0;
  std::size_t valid = 0;
  for (std::size_t k = 0; k < h.point_count; ++k) {
    FUZZ_CHECK(first + static_cast<std::int64_t>(k) < width);
    const std::int32_t v = back[first + static_cast<std::int64_t>(k)];
    FUZZ_CHECK(points[k].valid() ? v == um[k].z_um : v == depth_invalid_um);
    valid += points[k].valid() ? 1 : 0;
  }
  FUZZ_CHECK(held == valid && back[width] == 777);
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
      check_profile_row(*h, points);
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
