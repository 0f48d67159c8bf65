// ridgeline: the measurement result message (type 0x02, docs/protocol.md "Measurement result"):
// per-region volume, area, heights and centroid as scaled integers (micrometre units, named in
// each field), never floating point, so a microcontroller without FPU writes and reads them.
#ifndef RIDGELINE_PROTO_MEASUREMENT_HPP
#define RIDGELINE_PROTO_MEASUREMENT_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// Bits of region_measurement::flags; the others are reserved (written 0, rejected when set).
/// A value is on the wire only with its presence bit: without it the field is 0 and means
/// "not measured" (never a measured 0). Regions of the drafts before presence bits (values
/// without bits) are rejected, never misread; a receiver of those drafts rejects the bits as
/// reserved.
namespace region_flags {
inline constexpr std::uint16_t valid = 1u << 0;                 ///< enough points: the values mean something
inline constexpr std::uint16_t volume_present = 1u << 1;        ///< volume_um3 was measured
inline constexpr std::uint16_t area_present = 1u << 2;          ///< area_um2 was measured
inline constexpr std::uint16_t min_height_present = 1u << 3;    ///< min_height_um was measured
inline constexpr std::uint16_t max_height_present = 1u << 4;    ///< max_height_um was measured
inline constexpr std::uint16_t mean_height_present = 1u << 5;   ///< mean_height_um was measured
inline constexpr std::uint16_t centroid_x_present = 1u << 6;    ///< centroid_x_um was measured
inline constexpr std::uint16_t centroid_y_present = 1u << 7;    ///< centroid_y_um was measured
inline constexpr std::uint16_t centroid_z_present = 1u << 8;    ///< centroid_z_um was measured
inline constexpr std::uint16_t known = 0x01FFu;
}  // namespace region_flags

/// The results of one region of interest (48 bytes on the wire). Each value is meaningful only
/// with its presence bit in flags (region_flags); without it, it is 0.
struct region_measurement {
  std::uint16_t region_id = 0;       ///< the region's number in the sensor's configuration
  std::uint16_t flags = 0;           ///< region_flags
  std::uint32_t point_count = 0;     ///< points that went into the values
  std::int64_t volume_um3 = 0;       ///< volume above the reference plane, cubic micrometres
  std::int64_t area_um2 = 0;         ///< area of the region's footprint (or cross-section), square micrometres
  std::int32_t min_height_um = 0;    ///< lowest point, um
  std::int32_t max_height_um = 0;    ///< highest point, um
  std::int32_t mean_height_um = 0;   ///< mean height, um
  std::int32_t centroid_x_um = 0;    ///< centroid across the profile, um
  std::int32_t centroid_z_um = 0;    ///< centroid in height (of the area or volume above the reference), um
  std::int32_t centroid_y_um = 0;    ///< centroid along the scan (the depth map's Y), um

  constexpr bool has(std::uint16_t presence_bit) const noexcept { return (flags & presence_bit) != 0; }
};

namespace detail {
/// Every field without its presence bit is 0 (docs/protocol.md 10).
constexpr bool region_absent_fields_zero(const region_measurement& m) noexcept {
  return (m.has(region_flags::volume_present) || m.volume_um3 == 0) &&
         (m.has(region_flags::area_present) || m.area_um2 == 0) &&
         (m.has(region_flags::min_height_present) || m.min_height_um == 0) &&
         (m.has(region_flags::max_height_present) || m.max_height_um == 0) &&
         (m.has(region_flags::mean_height_present) || m.mean_height_um == 0) &&
         (m.has(region_flags::centroid_x_present) || m.centroid_x_um == 0) &&
         (m.has(region_flags::centroid_y_present) || m.centroid_y_um == 0) &&
         (m.has(region_flags::centroid_z_present) || m.centroid_z_um == 0);
}
}  // namespace detail

constexpr bool operator==(const region_measurement& a, const region_measurement& b) noexcept {
  return a.region_id == b.region_id && a.flags == b.flags && a.point_count == b.point_count &&
         a.volume_um3 == b.volume_um3 && a.area_um2 == b.area_um2 && a.min_height_um == b.min_height_um &&
         a.max_height_um == b.max_height_um && a.mean_height_um == b.mean_height_um &&
         a.centroid_x_um == b.centroid_x_um && a.centroid_z_um == b.centroid_z_um &&
         a.centroid_y_um == b.centroid_y_um;
}

/// The fixed part of a measurement message (payload offsets 0..15).
struct measurement_header {
  std::uint32_t sequence = 0;      ///< sequence of the (last) profile the results come from
  std::uint64_t timestamp_ns = 0;  ///< that profile's timestamp, ns
  std::uint16_t region_count = 0;  ///< regions that follow
};

/// A measurement with room for MaxRegions regions (regions[0, header.region_count) in use).
template <std::size_t MaxRegions>
struct measurement_result {
  static_assert(MaxRegions > 0, "measurement_result needs room for at least one region.");
  measurement_header header;
  region_measurement regions[MaxRegions] = {};
  static constexpr std::size_t capacity = MaxRegions;
};

inline constexpr std::size_t measurement_header_bytes = 16;
inline constexpr std::size_t region_measurement_bytes = 48;
/// The most regions one frame can carry (1364).
inline constexpr std::size_t max_measurement_regions = (max_payload_bytes - measurement_header_bytes) / region_measurement_bytes;

constexpr std::size_t measurement_payload_bytes(std::size_t regions) noexcept {
  return measurement_header_bytes + regions * region_measurement_bytes;
}

/// Encodes a measurement frame with regions[0, count) into out[0, capacity). Returns the bytes
/// written. invalid_argument when h.region_count != count, a region has a reserved flag or a
/// value other than 0 without its presence bit;
/// too_large when count > max_measurement_regions; buffer_full when the frame does not fit.
[[nodiscard]] inline result<std::size_t> encode_measurement(const measurement_header& h,
                                                            const region_measurement* regions, std::size_t count,
                                                            std::uint8_t* out, std::size_t capacity) noexcept {
  if (h.region_count != count) return status::invalid_argument;
  if (count > max_measurement_regions) return status::too_large;
  for (std::size_t i = 0; i < count; ++i)
    if ((regions[i].flags & ~region_flags::known) != 0 || !detail::region_absent_fields_zero(regions[i]))
      return status::invalid_argument;
  return detail::encode_frame_with(
      message_type::measurement, measurement_payload_bytes(count), out, capacity, [&](detail::frame_writer& w) {
        detail::put_u32(w, h.sequence);
        detail::put_u64(w, h.timestamp_ns);
        detail::put_u16(w, static_cast<std::uint16_t>(count));
        detail::put_u16(w, 0);  // reserved
        for (std::size_t i = 0; i < count; ++i) {
          const region_measurement& m = regions[i];
          detail::put_u16(w, m.region_id);
          detail::put_u16(w, m.flags);
          detail::put_u32(w, m.point_count);
          detail::put_i64(w, m.volume_um3);
          detail::put_i64(w, m.area_um2);
          detail::put_i32(w, m.min_height_um);
          detail::put_i32(w, m.max_height_um);
          detail::put_i32(w, m.mean_height_um);
          detail::put_i32(w, m.centroid_x_um);
          detail::put_i32(w, m.centroid_z_um);
          detail::put_i32(w, m.centroid_y_um);
        }
      });
}

template <std::size_t MaxRegions>
[[nodiscard]] result<std::size_t> encode_measurement(const measurement_result<MaxRegions>& m, std::uint8_t* out,
                                                     std::size_t capacity) noexcept {
  if (m.header.region_count > MaxRegions) return status::invalid_argument;
  return encode_measurement(m.header, m.regions, m.header.region_count, out, capacity);
}

/// Decodes a measurement payload into the header and regions[0, capacity). truncated when the
/// payload is shorter than its region count says; bad_format when longer, a reserved field or
/// flag is not 0, or a value without its presence bit is not 0; too_large when region_count >
/// capacity. On any failure the caller's regions are untouched.
[[nodiscard]] inline result<measurement_header> decode_measurement(const std::uint8_t* payload,
                                                                   std::size_t payload_bytes,
                                                                   region_measurement* regions,
                                                                   std::size_t capacity) noexcept {
  if (payload_bytes < measurement_header_bytes) return status::truncated;
  detail::byte_reader r(payload, payload_bytes);
  measurement_header h;
  h.sequence = r.u32();
  h.timestamp_ns = r.u64();
  h.region_count = r.u16();
  if (r.u16() != 0) return status::bad_format;
  const std::size_t expected = measurement_payload_bytes(h.region_count);
  if (payload_bytes < expected) return status::truncated;
  if (payload_bytes > expected) return status::bad_format;
  if (h.region_count > capacity) return status::too_large;
  // Every region is checked (pass 0) before any is written (pass 1): a rejected payload leaves
  // the caller's regions untouched.
  for (int pass = 0; pass < 2; ++pass) {
    detail::byte_reader rr(payload + measurement_header_bytes, payload_bytes - measurement_header_bytes);
    for (std::size_t i = 0; i < h.region_count; ++i) {
      region_measurement m;
      m.region_id = rr.u16();
      m.flags = rr.u16();
      m.point_count = rr.u32();
      m.volume_um3 = rr.i64();
      m.area_um2 = rr.i64();
      m.min_height_um = rr.i32();
      m.max_height_um = rr.i32();
      m.mean_height_um = rr.i32();
      m.centroid_x_um = rr.i32();
      m.centroid_z_um = rr.i32();
      m.centroid_y_um = rr.i32();
      if (pass == 0) {
        if ((m.flags & ~region_flags::known) != 0 || !detail::region_absent_fields_zero(m)) return status::bad_format;
      } else {
        regions[i] = m;
      }
    }
  }
  return h;
}

/// Decodes into a measurement_result (unchanged on failure, except on success).
template <std::size_t MaxRegions>
[[nodiscard]] status decode_measurement(const std::uint8_t* payload, std::size_t payload_bytes,
                                        measurement_result<MaxRegions>& out) noexcept {
  const result<measurement_header> h = decode_measurement(payload, payload_bytes, out.regions, MaxRegions);
  if (!h) return h.error();
  out.header = *h;
  return status::ok;
}

template <std::size_t MaxRegions>
[[nodiscard]] status decode_measurement(const frame_view& f, measurement_result<MaxRegions>& out) noexcept {
  if (f.type != message_type::measurement) return status::invalid_argument;
  return decode_measurement(f.payload, f.payload_bytes, out);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_MEASUREMENT_HPP
