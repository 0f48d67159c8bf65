// ridgeline: the scan-end message (type 0x04, docs/protocol.md "Scan end"). A scan on the wire
// is the profiles from one carrying profile_flags::scan_start up to this message, which closes
// it: which profiles belonged to it, how the sensor triggered and placed them along the scan,
// and every rule of the depth map the sensor built from them (geometry, gap limits, height
// window, direction mode), so that a host rebuilds exactly the sensor's map (proto/scan_map.hpp
// does); from a simulator also the true volume. The scan's measurement message (if the sensor
// measured it) comes just before.
#ifndef RIDGELINE_PROTO_SCAN_END_HPP
#define RIDGELINE_PROTO_SCAN_END_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/command.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// Bits of scan_end_message::flags; the others are reserved (written 0, rejected when set). Bit
/// 1 was `encoder_positions` before the trigger mode had its own field: a sender that still
/// sets it is rejected, never misread.
namespace scan_end_flags {
inline constexpr std::uint16_t true_volume_present = 1u << 0;  ///< true_volume_um3 holds a simulator's exact volume
inline constexpr std::uint16_t measured = 1u << 2;             ///< a measurement message of this scan was sent before
inline constexpr std::uint16_t known = 0x0005u;
}  // namespace scan_end_flags

/// The depth-map builder's direction modes as sent (depth/depth_map.hpp scan_direction_mode,
/// same numbers).
inline constexpr std::uint8_t max_scan_direction = 2;

/// The end of one scan (80 bytes on the wire).
struct scan_end_message {
  std::uint32_t scan_id = 0;            ///< +1 per scan started since sensor start
  std::uint32_t first_sequence = 0;     ///< sequence of the scan's first profile (the one with scan_start)
  std::uint32_t frame_count = 0;        ///< frames of the scan: its profiles are first_sequence .. + frame_count - 1
  std::uint16_t flags = 0;              ///< scan_end_flags
  /// How the profiles were triggered, and so placed: with encoder by their encoder_count, else
  /// by their index in the scan (sequence - first_sequence).
  trigger_mode trigger = trigger_mode::free_run;
  std::uint8_t direction = 0;           ///< the builder's scan_direction_mode (0 track_backward, 1 ignore_backward, 2 bidirectional)
  /// Scan travel (Y) per profile index, or per encoder count with the encoder trigger, in
  /// 1/65536 um (the builder's Q16: Y = round(position * this / 65536)); not 0.
  std::int64_t position_um_q16 = 0;
  std::int32_t map_x0_um = 0;           ///< X of the depth map's column 0 centre, um
  std::int32_t map_y0_um = 0;           ///< Y of its row 0 centre, um
  std::uint32_t map_cell_x_um = 0;      ///< cell size across the scan, um (>= 1)
  std::uint32_t map_cell_y_um = 0;      ///< cell size along the scan (row pitch), um (>= 1)
  std::uint32_t map_width_cells = 0;    ///< columns (>= 1)
  std::uint32_t map_height_cells = 0;   ///< rows (>= 1)
  std::int32_t max_gap_um = 0;          ///< neighbouring points further apart in X are not interpolated between (>= 0)
  std::int32_t max_gap_rows = 0;        ///< empty rows filled along Y across at most this many (>= 0)
  std::int32_t z_min_um = 0;            ///< points below are dropped (> INT32_MIN, the map's empty-cell value)
  std::int32_t z_max_um = 0;            ///< points above are dropped (>= z_min_um)
  std::int64_t true_volume_um3 = 0;     ///< the exact volume of what was scanned (simulator), um^3; 0 without the flag
  std::uint64_t timestamp_ns = 0;       ///< timestamp of the scan's last profile, ns

  constexpr bool encoder_positions() const noexcept { return trigger == trigger_mode::encoder; }
};

constexpr bool operator==(const scan_end_message& a, const scan_end_message& b) noexcept {
  return a.scan_id == b.scan_id && a.first_sequence == b.first_sequence && a.frame_count == b.frame_count &&
         a.flags == b.flags && a.trigger == b.trigger && a.direction == b.direction &&
         a.position_um_q16 == b.position_um_q16 && a.map_x0_um == b.map_x0_um && a.map_y0_um == b.map_y0_um &&
         a.map_cell_x_um == b.map_cell_x_um && a.map_cell_y_um == b.map_cell_y_um &&
         a.map_width_cells == b.map_width_cells && a.map_height_cells == b.map_height_cells &&
         a.max_gap_um == b.max_gap_um && a.max_gap_rows == b.max_gap_rows && a.z_min_um == b.z_min_um &&
         a.z_max_um == b.z_max_um && a.true_volume_um3 == b.true_volume_um3 && a.timestamp_ns == b.timestamp_ns;
}

inline constexpr std::size_t scan_end_payload_bytes = 80;

namespace detail {
/// The rules every scan-end obeys (docs/protocol.md 11a), shared by the encoder and decoder.
constexpr bool scan_end_consistent(const scan_end_message& m) noexcept {
  if ((m.flags & ~scan_end_flags::known) != 0) return false;
  if ((m.flags & scan_end_flags::true_volume_present) == 0 && m.true_volume_um3 != 0) return false;
  if (static_cast<std::uint8_t>(m.trigger) > max_trigger_mode || m.direction > max_scan_direction) return false;
  if (m.position_um_q16 == 0 || m.map_cell_x_um == 0 || m.map_cell_y_um == 0) return false;
  if (m.map_cell_x_um > 0x7FFFFFFFu || m.map_cell_y_um > 0x7FFFFFFFu) return false;
  if (m.map_width_cells == 0 || m.map_height_cells == 0) return false;
  if (m.max_gap_um < 0 || m.max_gap_rows < 0) return false;
  if (m.z_min_um == -2147483647 - 1 || m.z_min_um > m.z_max_um) return false;
  return true;
}
}  // namespace detail

/// Encodes a scan-end frame into out[0, capacity): the bytes written; invalid_argument when the
/// message breaks a rule of docs/protocol.md 11a (a reserved flag, a true volume without its
/// flag, an unknown trigger mode or direction, a position scale, cell size, width or height of
/// 0, a negative gap limit, z_min_um INT32_MIN or above z_max_um); buffer_full.
[[nodiscard]] inline result<std::size_t> encode_scan_end(const scan_end_message& m, std::uint8_t* out,
                                                         std::size_t capacity) noexcept {
  if (!detail::scan_end_consistent(m)) return status::invalid_argument;
  return detail::encode_frame_with(message_type::scan_end, scan_end_payload_bytes, out, capacity,
                                   [&](detail::frame_writer& w) {
                                     detail::put_u32(w, m.scan_id);
                                     detail::put_u32(w, m.first_sequence);
                                     detail::put_u32(w, m.frame_count);
                                     detail::put_u16(w, m.flags);
                                     w.put_u8(static_cast<std::uint8_t>(m.trigger));
                                     w.put_u8(m.direction);
                                     detail::put_i64(w, m.position_um_q16);
                                     detail::put_i32(w, m.map_x0_um);
                                     detail::put_i32(w, m.map_y0_um);
                                     detail::put_u32(w, m.map_cell_x_um);
                                     detail::put_u32(w, m.map_cell_y_um);
                                     detail::put_u32(w, m.map_width_cells);
                                     detail::put_u32(w, m.map_height_cells);
                                     detail::put_i32(w, m.max_gap_um);
                                     detail::put_i32(w, m.max_gap_rows);
                                     detail::put_i32(w, m.z_min_um);
                                     detail::put_i32(w, m.z_max_um);
                                     detail::put_i64(w, m.true_volume_um3);
                                     detail::put_u64(w, m.timestamp_ns);
                                   });
}

/// Decodes a scan-end payload: truncated when shorter than 80 bytes (the 48-byte scan-end of
/// earlier drafts is refused so, never misread); bad_format when longer or when it breaks a
/// rule of docs/protocol.md 11a (see encode_scan_end).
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
  const std::uint8_t trigger = r.u8();
  if (trigger > max_trigger_mode) return status::bad_format;
  m.trigger = static_cast<trigger_mode>(trigger);
  m.direction = r.u8();
  m.position_um_q16 = r.i64();
  m.map_x0_um = r.i32();
  m.map_y0_um = r.i32();
  m.map_cell_x_um = r.u32();
  m.map_cell_y_um = r.u32();
  m.map_width_cells = r.u32();
  m.map_height_cells = r.u32();
  m.max_gap_um = r.i32();
  m.max_gap_rows = r.i32();
  m.z_min_um = r.i32();
  m.z_max_um = r.i32();
  m.true_volume_um3 = r.i64();
  m.timestamp_ns = r.u64();
  if (!detail::scan_end_consistent(m)) return status::bad_format;
  return m;
}

[[nodiscard]] inline result<scan_end_message> decode_scan_end(const frame_view& f) noexcept {
  if (f.type != message_type::scan_end) return status::invalid_argument;
  return decode_scan_end(f.payload, f.payload_bytes);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_SCAN_END_HPP
