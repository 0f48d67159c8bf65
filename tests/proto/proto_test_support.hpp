// Test helpers for tests/proto: reference implementations written independently of the headers
// under test (a bitwise CRC-32, a block-splitting COBS encoder), and hex parsing.
#ifndef RIDGELINE_TESTS_PROTO_PROTO_TEST_SUPPORT_HPP
#define RIDGELINE_TESTS_PROTO_PROTO_TEST_SUPPORT_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/cobs.hpp"
#include "ridgeline/proto/profile.hpp"

namespace ridgeline_test_proto_support {

using bytes = std::vector<std::uint8_t>;

/// "06 52 4C" -> {0x06, 0x52, 0x4C}; spaces and newlines are ignored.
inline bytes from_hex(const std::string& text) {
  bytes out;
  int nibble = -1;
  for (char c : text) {
    int v = -1;
    if (c >= '0' && c <= '9') v = c - '0';
    else if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
    else continue;
    if (nibble < 0) {
      nibble = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(nibble * 16 + v));
      nibble = -1;
    }
  }
  return out;
}

/// CRC-32/ISO-HDLC bit by bit (no table): reflected polynomial 0xEDB88320, init and xorout
/// 0xFFFFFFFF.
inline std::uint32_t bitwise_crc32(const std::uint8_t* data, std::size_t size) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

/// COBS by splitting the input at its zeros into runs, and each run into full pieces of 254
/// bytes (code 0xFF) and a last piece shorter than 254 that carries the run's zero (code
/// length + 1). The minimal form: a last run that ends with a full piece gets no empty piece.
inline bytes reference_cobs(const bytes& in) {
  std::vector<bytes> runs(1);
  for (std::uint8_t b : in) {
    if (b == 0) runs.emplace_back();
    else runs.back().push_back(b);
  }
  bytes out;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const bytes& run = runs[r];
    std::size_t i = 0;
    for (; run.size() - i >= 254; i += 254) {
      out.push_back(0xFF);
      out.insert(out.end(), run.begin() + static_cast<std::ptrdiff_t>(i), run.begin() + static_cast<std::ptrdiff_t>(i + 254));
    }
    const bool last_run = r + 1 == runs.size();
    if (last_run && i == run.size() && i > 0) break;
    out.push_back(static_cast<std::uint8_t>(run.size() - i + 1));
    out.insert(out.end(), run.begin() + static_cast<std::ptrdiff_t>(i), run.end());
  }
  return out;
}

inline bytes concat(bytes a, const bytes& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

inline void put_le(bytes& out, std::uint64_t v, int n) {
  for (int i = 0; i < n; ++i) out.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
}

/// An un-stuffed frame from its parts, with the bitwise CRC; length field as given.
inline bytes raw_frame(std::uint8_t type, const bytes& payload, std::uint8_t version = 1,
                       std::uint8_t magic0 = 0x52, std::uint8_t magic1 = 0x4C, long length_field = -1) {
  bytes f{magic0, magic1, version, type};
  put_le(f, static_cast<std::uint64_t>(length_field < 0 ? static_cast<long>(payload.size()) : length_field), 2);
  f.insert(f.end(), payload.begin(), payload.end());
  put_le(f, bitwise_crc32(f.data(), f.size()), 4);
  return f;
}

/// COBS of `raw` and the delimiter: what goes on the wire.
inline bytes wire(const bytes& raw) {
  bytes w = reference_cobs(raw);
  w.push_back(0);
  return w;
}

/// The frame writer as it was before it worked in runs: every byte of the raw frame (bitwise
/// CRC) through detail::cobs_writer::put_u8, then the last code byte and the delimiter. `out`
/// gets exactly what that writer wrote (also when the frame does not fit).
inline ridgeline::result<std::size_t> per_byte_encode(const bytes& raw, std::uint8_t* out, std::size_t capacity) {
  ridgeline::proto::detail::cobs_writer w(out, capacity);
  for (std::uint8_t b : raw) w.put_u8(b);
  w.finish(true);
  if (w.overflow()) return ridgeline::status::buffer_full;
  return w.size();
}

/// COBS decoding one byte at a time, as cobs_decode was before it worked in blocks.
inline ridgeline::result<std::size_t> per_byte_cobs_decode(const std::uint8_t* in, std::size_t size, std::uint8_t* out,
                                                           std::size_t capacity) {
  if (size == 0) return ridgeline::status::bad_format;
  ridgeline::proto::detail::cobs_unstuffer u;
  std::size_t n = 0;
  for (std::size_t i = 0; i < size; ++i) {
    if (in[i] == 0) return ridgeline::status::bad_format;
    const int b = u.push(in[i]);
    if (b < 0) continue;
    if (n >= capacity) return ridgeline::status::buffer_full;
    out[n++] = static_cast<std::uint8_t>(b);
  }
  if (!u.complete()) return ridgeline::status::truncated;
  return n;
}

/// Random bytes in which each is 0x00 with probability zero_in_256 / 256, with now and then a
/// run of 250..600 non-zero bytes (COBS's full 254-byte blocks).
template <typename Rng>
bytes random_wire_bytes(Rng& rng, std::size_t size, unsigned zero_in_256) {
  bytes b(size);
  for (std::size_t i = 0; i < size; ++i) {
    if (rng() % 64 == 0) {  // a long run without zeros
      const std::size_t run = 250 + rng() % 351;
      for (std::size_t k = 0; k < run && i < size; ++k, ++i) b[i] = static_cast<std::uint8_t>(1 + rng() % 255);
      if (i >= size) break;
    }
    b[i] = rng() % 256 < zero_in_256 ? 0 : static_cast<std::uint8_t>(1 + rng() % 255);
  }
  return b;
}

// A profile's payload from the layout of docs/protocol.md, field by field.
inline bytes reference_profile_payload(const ridgeline::proto::profile_header& h,
                                       const std::vector<ridgeline::proto::profile_point>& pts) {
  bytes p;
  put_le(p, h.sequence, 4);
  put_le(p, h.timestamp_ns, 8);
  put_le(p, static_cast<std::uint64_t>(h.encoder_count), 8);
  put_le(p, h.exposure_us, 4);
  put_le(p, h.flags, 2);
  put_le(p, h.dropped_frames_before, 2);
  put_le(p, h.z_scale_nm, 4);
  put_le(p, static_cast<std::uint32_t>(h.z_offset_nm), 4);
  put_le(p, h.x_scale_nm, 4);
  put_le(p, static_cast<std::uint32_t>(h.x_offset_nm), 4);
  put_le(p, h.point_count, 2);
  put_le(p, 0, 2);
  for (const ridgeline::proto::profile_point& q : pts) {
    put_le(p, static_cast<std::uint16_t>(q.z_counts), 2);
    if (h.has_x()) put_le(p, static_cast<std::uint16_t>(q.x_counts), 2);
  }
  return p;
}

inline std::uint64_t le_at(const bytes& b, std::size_t offset, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(b[offset + static_cast<std::size_t>(i)]) << (8 * i);
  return v;
}

}  // namespace ridgeline_test_proto_support

#endif  // RIDGELINE_TESTS_PROTO_PROTO_TEST_SUPPORT_HPP
