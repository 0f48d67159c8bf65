// ridgeline: the scan-end message (type 0x04, docs/protocol.md "Scan end"). A scan on the wire
// is the profiles from one carrying profile_flags::scan_start up to this message, which closes
// it: which profiles belonged to it, how to place them along the scan (trigger pitch or encoder
// scale), the depth map geometry the sensor used, and, from a simulator, the true volume.
// The scan's measurement message (if the sensor measured it) comes just before.
#ifndef RIDGELINE_PROTO_SCAN_END_HPP
#define RIDGELINE_PROTO_SCAN_END_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// Bits of scan_end_message::flags; the others are reserved (written 0, rejected when set).
namespace scan_end_flags {
inline constexpr std::uint16_t true_volume_present = 1u << 0;  ///< true_volume_um3 holds a simulator's exact volume
inline constexpr std::uint16_t encoder_positions = 1u << 1;    ///< profiles are placed by encoder_count, not by index
inline constexpr std::uint16_t measured = 1u << 2;             ///< a measurement message of this scan was sent before
inline constexpr std::uint16_t known = 0x0007u;
}  // namespace scan_end_flags

/// The end of one scan (48 bytes on the wire).
struct scan_end_message {
  std::uint32_t scan_id = 0;            ///< +1 per scan started since sensor start
  std::uint32_t first_sequence = 0;     ///< sequence of the scan's first profile (the one with scan_start)
  std::uint32_t frame_count = 0;        ///< frames of the scan: its profiles are first_sequence .. + frame_count - 1
  std::uint16_t flags = 0;              ///< scan_end_flags
  std::int32_t position_scale_nm = 0;   ///< scan travel per profile index (or per encoder count with encoder_positions), nm
  std::int32_t map_x0_um = 0;           ///< X of the first depth-map column's centre, um
  std::uint32_t map_cell_x_um = 0;      ///< depth-map cell size across the scan, um (>= 1)
  std::uint32_t map_width_cells = 0;    ///< depth-map columns
  std::int64_t true_volume_um3 = 0;     ///< the exact volume of what was scanned (simulator), um^3; 0 without the flag
  std::uint64_t timestamp_ns = 0;       ///< timestamp of the scan's last profile, ns
};

constexpr bool operator==(const scan_end_message& a, const scan_end_message& b) noexcept {
  return a.scan_id == b.scan_id && a.first_sequence == b.first_sequence && a.frame_count == b.frame_count &&
         a.flags == b.flags && a.position_scale_nm == b.position_scale_nm && a.map_x0_um == b.map_x0_um &&
         a.map_cell_x_um == b.map_cell_x_um && a.map_width_cells == b.map_width_cells &&
         a.true_volume_um3 == b.true_volume_um3 && a.timestamp_ns == b.timestamp_ns;
}

inline constexpr std::size_t scan_end_payload_bytes = 48;

/// Encodes a scan-end frame into out[0, capacity): the bytes written; invalid_argument for a
/// reserved flag, map_cell_x_um 0, or a true volume without its flag; buffer_full.
[[nodiscard]] inline result<std::size_t> encode_scan_end(const scan_end_message& m, std::uint8_t* out,
                                                         std::size_t capacity) noexcept {
  if ((m.flags & ~scan_end_flags::known) != 0 || m.map_cell_x_um == 0) return status::invalid_argument;
  if ((m.flags & scan_end_flags::true_volume_present) == 0 && m.true_volume_um3 != 0) return status::invalid_argument;
  return detail::encode_frame_with(message_type::scan_end, scan_end_payload_bytes, out, capacity,
                                   [&](detail::frame_writer& w) {
                                     detail::put_u32(w, m.scan_id);
                                     detail::put_u32(w, m.first_sequence);
                                     detail::put_u32(w, m.frame_count);
                                     detail::put_u16(w, m.flags);
                                     detail::put_u16(w, 0);  // reserved
                                     detail::put_i32(w, m.position_scale_nm);
                                     detail::put_i32(w, m.map_x0_um);
                                     detail::put_u32(w, m.map_cell_x_um);
                                     detail::put_u32(w, m.map_width_cells);
                                     detail::put_i64(w, m.true_volume_um3);
                                     detail::put_u64(w, m.timestamp_ns);
                                   });
}

/// Decodes a scan-end payload: truncated when shorter than 48 bytes; bad_format when longer, a
/// reserved field or flag is not 0, map_cell_x_um is 0 or a true volume comes without its flag.
[[nodiscard]] inline result<scan_end_message> decode_scan_end(const std::uint8_t* payload,
                                                              std::size_t payload_bytes) noexcept {
  if (payload_bytes < scan_end_payload_bytes) return status::truncated;
  if (payload_bytes > scan_end_payload_bytes) return status::bad_format;
  detail::byte_reader r(payload, payload_bytes);
  scan_end_message m;
  m.scan_id = r.u32();
  m.first_sequence = r.u32();
  m.frame_count = r.u32();
  m.flags = r.u16();
  const std::uint16_t reserved = r.u16();
  m.position_scale_nm = r.i32();
  m.map_x0_um = r.i32();
  m.map_cell_x_um = r.u32();
  m.map_width_cells = r.u32();
  m.true_volume_um3 = r.i64();
  m.timestamp_ns = r.u64();
  if (reserved != 0 || (m.flags & ~scan_end_flags::known) != 0 || m.map_cell_x_um == 0) return status::bad_format;
  if ((m.flags & scan_end_flags::true_volume_present) == 0 && m.true_volume_um3 != 0) return status::bad_format;
  return m;
}

[[nodiscard]] inline result<scan_end_message> decode_scan_end(const frame_view& f) noexcept {
  if (f.type != message_type::scan_end) return status::invalid_argument;
  return decode_scan_end(f.payload, f.payload_bytes);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_SCAN_END_HPP
