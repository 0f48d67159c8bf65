// ridgeline: the profile message (type 0x01, docs/protocol.md "Profile"). Integer Z (and
// optionally X) per point with a scale and an offset in the header, as commercial profilers send
// them: z_nm = z_offset_nm + z_counts * z_scale_nm. Without per-point X the points are evenly
// spaced: x_nm = x_offset_nm + index * x_scale_nm.
#ifndef RIDGELINE_PROTO_PROFILE_HPP
#define RIDGELINE_PROTO_PROFILE_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// A point's z_counts (and x_counts) value that means "no point on this line".
inline constexpr std::int16_t invalid_point_counts = -32768;  // 0x8000 on the wire

/// Bits of profile_header::flags. Bits not listed are reserved: written 0, rejected when set.
namespace profile_flags {
inline constexpr std::uint16_t x_present = 1u << 0;               ///< each point carries x_counts
inline constexpr std::uint16_t frames_dropped = 1u << 1;          ///< dropped_frames_before > 0
inline constexpr std::uint16_t saturated = 1u << 2;               ///< some stripe pixels were clipped
inline constexpr std::uint16_t candidates_overflowed = 1u << 3;   ///< a line had more candidates than kept
inline constexpr std::uint16_t scan_start = 1u << 4;              ///< the first profile of a scan (scan_end.hpp)
inline constexpr std::uint16_t known = 0x001Fu;
}  // namespace profile_flags

/// The fixed part of a profile message (payload offsets 0..47).
struct profile_header {
  std::uint32_t sequence = 0;               ///< profile number, +1 per captured frame (wraps)
  std::uint64_t timestamp_ns = 0;           ///< exposure start, ns on the sensor's clock
  std::int64_t encoder_count = 0;           ///< encoder position at exposure start, counts
  std::uint32_t exposure_us = 0;            ///< exposure time, us
  std::uint16_t flags = 0;                  ///< profile_flags
  std::uint16_t dropped_frames_before = 0;  ///< frames lost between the previous profile sent and this one (saturates)
  std::uint32_t z_scale_nm = 1000;          ///< nm per z count, >= 1
  std::int32_t z_offset_nm = 0;             ///< z of count 0, nm
  std::uint32_t x_scale_nm = 1000;          ///< nm per x count, or the point spacing without x, >= 1
  std::int32_t x_offset_nm = 0;             ///< x of count 0 (of point 0 without x), nm
  std::uint16_t point_count = 0;            ///< points that follow

  constexpr bool has_x() const noexcept { return (flags & profile_flags::x_present) != 0; }
};

/// One point as sent: counts to be scaled by the header.
struct profile_point {
  std::int16_t z_counts = invalid_point_counts;  ///< invalid_point_counts: no point
  std::int16_t x_counts = 0;                     ///< only on the wire with x_present; else 0 after decoding
  constexpr bool valid() const noexcept { return z_counts != invalid_point_counts; }
};

constexpr bool operator==(const profile_point& a, const profile_point& b) noexcept {
  return a.z_counts == b.z_counts && a.x_counts == b.x_counts;
}

inline constexpr std::size_t profile_header_bytes = 48;

/// Bytes per point on the wire: 2 (z) or 4 (z, x).
constexpr std::size_t profile_point_bytes(bool has_x) noexcept { return has_x ? 4u : 2u; }
/// Payload size of a profile of `points` points.
constexpr std::size_t profile_payload_bytes(std::size_t points, bool has_x) noexcept {
  return profile_header_bytes + points * profile_point_bytes(has_x);
}
/// The most points one frame can carry: 32743 without x, 16371 with x.
constexpr std::size_t max_profile_points(bool has_x) noexcept {
  return (max_payload_bytes - profile_header_bytes) / profile_point_bytes(has_x);
}

/// Z of a point in nm (integer arithmetic only). Meaningless for an invalid point.
constexpr std::int64_t z_nm(const profile_header& h, const profile_point& p) noexcept {
  return static_cast<std::int64_t>(h.z_offset_nm) + static_cast<std::int64_t>(p.z_counts) * h.z_scale_nm;
}
/// X of the point at `index` in nm: from x_counts with x_present, else from the index.
constexpr std::int64_t x_nm(const profile_header& h, const profile_point& p, std::size_t index) noexcept {
  const std::int64_t counts = h.has_x() ? static_cast<std::int64_t>(p.x_counts) : static_cast<std::int64_t>(index);
  return static_cast<std::int64_t>(h.x_offset_nm) + counts * h.x_scale_nm;
}

namespace detail {
constexpr bool profile_header_consistent(const profile_header& h) noexcept {
  return (h.flags & ~profile_flags::known) == 0 && h.z_scale_nm != 0 && h.x_scale_nm != 0 &&
         ((h.flags & profile_flags::frames_dropped) != 0) == (h.dropped_frames_before != 0);
}
template <typename Sink>
void put_profile_points(Sink& s, const profile_point* points, std::size_t count, bool x) noexcept {
  for (std::size_t i = 0; i < count; ++i) {
    put_i16(s, points[i].z_counts);
    if (x) put_i16(s, points[i].x_counts);
  }
}
// The same into a frame writer, a block of points at a time (the same bytes): the block goes
// through the CRC and COBS as one run.
inline void put_profile_points(frame_writer& w, const profile_point* points, std::size_t count, bool x) noexcept {
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  // On a little-endian machine the points with X are their own wire bytes (z_counts, then
  // x_counts, each int16 little-endian): they go through the CRC and COBS where they are.
  static_assert(sizeof(profile_point) == 4, "profile_point is two int16: z_counts, then x_counts.");
  if (x) {
    w.put_bytes(reinterpret_cast<const std::uint8_t*>(points), 4 * count);
    return;
  }
#endif
  constexpr std::size_t block_points = frame_writer::stage_bytes / 4;
  std::uint8_t block[4 * block_points];
  while (count > 0) {
    const std::size_t m = count < block_points ? count : block_points;
    if (x) {
      for (std::size_t i = 0; i < m; ++i) {
        const auto z = static_cast<std::uint16_t>(points[i].z_counts);
        const auto xc = static_cast<std::uint16_t>(points[i].x_counts);
        block[4 * i] = static_cast<std::uint8_t>(z & 0xFFu);
        block[4 * i + 1] = static_cast<std::uint8_t>(z >> 8);
        block[4 * i + 2] = static_cast<std::uint8_t>(xc & 0xFFu);
        block[4 * i + 3] = static_cast<std::uint8_t>(xc >> 8);
      }
    } else {
      for (std::size_t i = 0; i < m; ++i) {
        const auto z = static_cast<std::uint16_t>(points[i].z_counts);
        block[2 * i] = static_cast<std::uint8_t>(z & 0xFFu);
        block[2 * i + 1] = static_cast<std::uint8_t>(z >> 8);
      }
    }
    w.put_bytes(block, m * profile_point_bytes(x));
    points += m;
    count -= m;
  }
}
template <typename Sink>
void put_profile(Sink& s, const profile_header& h, const profile_point* points, std::size_t count) noexcept {
  put_u32(s, h.sequence);
  put_u64(s, h.timestamp_ns);
  put_i64(s, h.encoder_count);
  put_u32(s, h.exposure_us);
  put_u16(s, h.flags);
  put_u16(s, h.dropped_frames_before);
  put_u32(s, h.z_scale_nm);
  put_i32(s, h.z_offset_nm);
  put_u32(s, h.x_scale_nm);
  put_i32(s, h.x_offset_nm);
  put_u16(s, static_cast<std::uint16_t>(count));
  put_u16(s, 0);  // reserved
  put_profile_points(s, points, count, h.has_x());
}
}  // namespace detail

/// Encodes a profile frame (header, points[0, count), CRC, COBS, delimiter) into
/// out[0, capacity). Returns the bytes written. invalid_argument when h.point_count != count,
/// a reserved flag is set, a scale is 0, or frames_dropped disagrees with dropped_frames_before;
/// too_large when count > max_profile_points(h.has_x()); buffer_full when the frame does not
/// fit (nothing is written at or beyond out + capacity).
[[nodiscard]] inline result<std::size_t> encode_profile(const profile_header& h, const profile_point* points,
                                                        std::size_t count, std::uint8_t* out,
                                                        std::size_t capacity) noexcept {
  if (h.point_count != count || !detail::profile_header_consistent(h)) return status::invalid_argument;
  if (count > max_profile_points(h.has_x())) return status::too_large;
  return detail::encode_frame_with(message_type::profile, profile_payload_bytes(count, h.has_x()), out, capacity,
                                   [&](detail::frame_writer& w) { detail::put_profile(w, h, points, count); });
}

/// Decodes a profile payload into the header and points[0, capacity). Returns the header;
/// points[0, header.point_count) hold the points. truncated when the payload is shorter than
/// its header and point count say; bad_format when it is longer, a reserved field or flag is
/// not 0, a scale is 0 or frames_dropped disagrees with dropped_frames_before; too_large when
/// point_count > capacity (nothing is written to points: a profile is never cut short).
[[nodiscard]] inline result<profile_header> decode_profile(const std::uint8_t* payload, std::size_t payload_bytes,
                                                           profile_point* points, std::size_t capacity) noexcept {
  if (payload_bytes < profile_header_bytes) return status::truncated;
  detail::byte_reader r(payload, payload_bytes);
  profile_header h;
  h.sequence = r.u32();
  h.timestamp_ns = r.u64();
  h.encoder_count = r.i64();
  h.exposure_us = r.u32();
  h.flags = r.u16();
  h.dropped_frames_before = r.u16();
  h.z_scale_nm = r.u32();
  h.z_offset_nm = r.i32();
  h.x_scale_nm = r.u32();
  h.x_offset_nm = r.i32();
  h.point_count = r.u16();
  const std::uint16_t reserved = r.u16();
  if (reserved != 0 || !detail::profile_header_consistent(h)) return status::bad_format;
  const std::size_t expected = profile_payload_bytes(h.point_count, h.has_x());
  if (payload_bytes < expected) return status::truncated;
  if (payload_bytes > expected) return status::bad_format;
  if (h.point_count > capacity) return status::too_large;
  // The size is checked: the points are read straight from the payload.
  const std::uint8_t* p = payload + profile_header_bytes;
  const std::size_t n = h.point_count;
  if (h.has_x()) {
    for (std::size_t i = 0; i < n; ++i) {
      points[i].z_counts = detail::to_i16(detail::load_u16(p + 4 * i));
      points[i].x_counts = detail::to_i16(detail::load_u16(p + 4 * i + 2));
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      points[i].z_counts = detail::to_i16(detail::load_u16(p + 2 * i));
      points[i].x_counts = 0;
    }
  }
  return h;
}

/// The same from a verified frame; invalid_argument when the frame is not a profile.
[[nodiscard]] inline result<profile_header> decode_profile(const frame_view& f, profile_point* points,
                                                           std::size_t capacity) noexcept {
  if (f.type != message_type::profile) return status::invalid_argument;
  return decode_profile(f.payload, f.payload_bytes, points, capacity);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_PROFILE_HPP
