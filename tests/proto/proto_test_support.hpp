// Test helpers for tests/proto: reference implementations written independently of the headers
// under test (a bitwise CRC-32, a block-splitting COBS encoder), and hex parsing.
#ifndef RIDGELINE_TESTS_PROTO_PROTO_TEST_SUPPORT_HPP
#define RIDGELINE_TESTS_PROTO_PROTO_TEST_SUPPORT_HPP

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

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

inline std::uint64_t le_at(const bytes& b, std::size_t offset, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(b[offset + static_cast<std::size_t>(i)]) << (8 * i);
  return v;
}

}  // namespace ridgeline_test_proto_support

#endif  // RIDGELINE_TESTS_PROTO_PROTO_TEST_SUPPORT_HPP
