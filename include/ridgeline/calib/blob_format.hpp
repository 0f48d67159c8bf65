// ridgeline: the framing of calibration blobs for flash, shared by the sensor_calibration blob
// (calib_blob.hpp) and the fixed-point table blob (fixed_lut.hpp). No Eigen, no floating point
// needed, so a microcontroller can check and read a blob.
//
// Layout, all fields little-endian:
//   offset 0   4 bytes  magic "RLCB"
//   offset 4   u16      format version (blob_format_version)
//   offset 6   u16      kind (blob_kind)
//   offset 8   u32      payload size in bytes
//   offset 12  u32      reserved, 0
//   offset 16  payload
//   then       u32      CRC-32 (IEEE 802.3) of everything before it (header and payload)
#ifndef RIDGELINE_CALIB_BLOB_FORMAT_HPP
#define RIDGELINE_CALIB_BLOB_FORMAT_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/core/crc32.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

inline constexpr std::uint8_t blob_magic[4] = {'R', 'L', 'C', 'B'};
/// Readers accept exactly this version: a different layout is a different number.
inline constexpr std::uint16_t blob_format_version = 1;
inline constexpr std::size_t blob_header_bytes = 16;
inline constexpr std::size_t blob_crc_bytes = 4;

enum class blob_kind : std::uint16_t {
  sensor_calibration = 1,  ///< calib::sensor_calibration as doubles (calib_blob.hpp)
  fixed_lut = 2,           ///< calib::fixed_lut nodes as int32 micrometres (fixed_lut.hpp)
};

/// Why a blob was not written or not read. Each maps to one status (see blob_status).
enum class blob_issue : std::uint8_t {
  none,                 ///< ok
  buffer_too_small,     ///< writer: the caller's buffer cannot hold the blob (too_large)
  truncated,            ///< fewer bytes than the header says (truncated)
  bad_magic,            ///< not a ridgeline calibration blob (bad_format)
  unsupported_version,  ///< a format version this reader does not know (unsupported)
  wrong_kind,           ///< a blob of another kind (unsupported)
  bad_size,             ///< the payload size does not fit the kind (bad_format)
  bad_crc,              ///< the CRC does not match: corrupt (bad_format)
  bad_values,           ///< well-formed but the values are not usable (invalid_argument)
};

constexpr const char* to_string(blob_issue i) noexcept {
  switch (i) {
    case blob_issue::none: return "ok";
    case blob_issue::buffer_too_small: return "buffer too small";
    case blob_issue::truncated: return "truncated";
    case blob_issue::bad_magic: return "wrong magic";
    case blob_issue::unsupported_version: return "unsupported format version";
    case blob_issue::wrong_kind: return "wrong blob kind";
    case blob_issue::bad_size: return "payload size does not match the kind";
    case blob_issue::bad_crc: return "CRC mismatch (corrupt)";
    case blob_issue::bad_values: return "values out of range";
  }
  return "unknown";
}

constexpr status blob_status(blob_issue i) noexcept {
  switch (i) {
    case blob_issue::none: return status::ok;
    case blob_issue::buffer_too_small: return status::too_large;
    case blob_issue::truncated: return status::truncated;
    case blob_issue::bad_magic: return status::bad_format;
    case blob_issue::unsupported_version: return status::unsupported;
    case blob_issue::wrong_kind: return status::unsupported;
    case blob_issue::bad_size: return status::bad_format;
    case blob_issue::bad_crc: return status::bad_format;
    case blob_issue::bad_values: return status::invalid_argument;
  }
  return status::bad_format;
}

/// What a blob writer or reader reports: the status, the reason, and the blob's size in bytes.
struct blob_result {
  status code = status::ok;
  blob_issue issue = blob_issue::none;
  std::size_t bytes = 0;
  constexpr bool ok() const noexcept { return code == status::ok; }
};

constexpr blob_result blob_failure(blob_issue i) noexcept { return blob_result{blob_status(i), i, 0}; }

namespace detail {
inline void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void put_i32(std::uint8_t* p, std::int32_t v) noexcept { put_u32(p, static_cast<std::uint32_t>(v)); }
inline void put_f64(std::uint8_t* p, double v) noexcept {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);  // IEEE 754 binary64 on every supported target
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(bits >> (8 * i));
}
inline std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
inline std::int32_t get_i32(const std::uint8_t* p) noexcept {
  const std::uint32_t u = get_u32(p);
  std::int32_t v = 0;
  std::memcpy(&v, &u, sizeof v);
  return v;
}
inline double get_f64(const std::uint8_t* p) noexcept {
  std::uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  double v = 0.0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

/// Writes the header for a payload of `payload_bytes`; the caller then writes the payload at
/// out + blob_header_bytes and calls finish_blob.
inline blob_result begin_blob(std::uint8_t* out, std::size_t capacity, blob_kind kind,
                              std::size_t payload_bytes) noexcept {
  const std::size_t total = blob_header_bytes + payload_bytes + blob_crc_bytes;
  if (out == nullptr || capacity < total) return blob_failure(blob_issue::buffer_too_small);
  std::memcpy(out, blob_magic, 4);
  put_u16(out + 4, blob_format_version);
  put_u16(out + 6, static_cast<std::uint16_t>(kind));
  put_u32(out + 8, static_cast<std::uint32_t>(payload_bytes));
  put_u32(out + 12, 0u);
  return blob_result{status::ok, blob_issue::none, total};
}
inline void finish_blob(std::uint8_t* out, std::size_t payload_bytes) noexcept {
  const std::size_t n = blob_header_bytes + payload_bytes;
  put_u32(out + n, crc32(out, n));
}

/// Checks framing, version, kind and CRC, in that order; on success `payload_bytes` is set.
/// The payload size is checked against [min_payload, max_payload] before the CRC is computed.
inline blob_result check_blob(const std::uint8_t* in, std::size_t size, blob_kind kind, std::size_t min_payload,
                              std::size_t max_payload, std::size_t& payload_bytes) noexcept {
  if (in == nullptr || size < blob_header_bytes) return blob_failure(blob_issue::truncated);
  if (std::memcmp(in, blob_magic, 4) != 0) return blob_failure(blob_issue::bad_magic);
  if (get_u16(in + 4) != blob_format_version) return blob_failure(blob_issue::unsupported_version);
  if (get_u16(in + 6) != static_cast<std::uint16_t>(kind)) return blob_failure(blob_issue::wrong_kind);
  const std::size_t payload = get_u32(in + 8);
  if (payload < min_payload || payload > max_payload) return blob_failure(blob_issue::bad_size);
  const std::size_t total = blob_header_bytes + payload + blob_crc_bytes;
  if (size < total) return blob_failure(blob_issue::truncated);
  if (crc32(in, blob_header_bytes + payload) != get_u32(in + blob_header_bytes + payload))
    return blob_failure(blob_issue::bad_crc);
  payload_bytes = payload;
  return blob_result{status::ok, blob_issue::none, total};
}
}  // namespace detail

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_BLOB_FORMAT_HPP
