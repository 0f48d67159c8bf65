// ridgeline: replies to commands (message type 0x11, docs/protocol.md "Reply"). Every command
// frame gets exactly one reply: the command id and code echoed, a reply_code, and for an ok
// read_version or read_calibration a data block. The calibration blob is opaque here and may be
// larger than a frame: the client reads it in chunks, each asked for by offset, so the sensor
// keeps no transfer state and a lost reply is simply asked for again.
#ifndef RIDGELINE_PROTO_REPLY_HPP
#define RIDGELINE_PROTO_REPLY_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/command.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

inline constexpr std::size_t reply_head_bytes = 4;
inline constexpr std::size_t version_info_bytes = 16;
inline constexpr std::size_t calibration_chunk_head_bytes = 10;
/// The most calibration bytes one reply frame can carry (65521).
inline constexpr std::size_t max_calibration_chunk_bytes =
    max_payload_bytes - reply_head_bytes - calibration_chunk_head_bytes;

/// A decoded reply; `data` points into the frame's payload.
struct reply_view {
  std::uint16_t command_id = 0;
  std::uint8_t command_code = 0;  ///< as received in the command (maybe not a known command_code)
  reply_code code = reply_code::ok;
  const std::uint8_t* data = nullptr;
  std::size_t data_bytes = 0;  ///< 0 unless code is ok and the command reads something
};

/// The answer to read_version.
struct version_info {
  std::uint8_t protocol_version = proto::protocol_version;
  std::uint16_t firmware_major = 0;
  std::uint16_t firmware_minor = 0;
  std::uint16_t firmware_patch = 0;
  std::uint32_t serial_number = 0;
  std::uint16_t max_rx_frame_bytes = 0;  ///< the largest un-stuffed frame the sensor accepts
};

constexpr bool operator==(const version_info& a, const version_info& b) noexcept {
  return a.protocol_version == b.protocol_version && a.firmware_major == b.firmware_major &&
         a.firmware_minor == b.firmware_minor && a.firmware_patch == b.firmware_patch &&
         a.serial_number == b.serial_number && a.max_rx_frame_bytes == b.max_rx_frame_bytes;
}

/// One chunk of the calibration blob; `data` points into the frame's payload.
struct calibration_chunk {
  std::uint32_t total_bytes = 0;   ///< size of the whole blob
  std::uint32_t offset_bytes = 0;  ///< where data[0] sits in the blob
  const std::uint8_t* data = nullptr;
  std::uint16_t chunk_bytes = 0;   ///< data bytes here; offset + chunk == total on the last
};

namespace detail {
template <typename Sink>
void put_reply_head(Sink& w, std::uint16_t command_id, std::uint8_t code, reply_code rc) noexcept {
  put_u16(w, command_id);
  w.put_u8(code);
  w.put_u8(static_cast<std::uint8_t>(rc));
}
}  // namespace detail

/// Encodes a reply frame with an optional data block data[0, data_bytes) into out[0, capacity).
/// invalid_argument when data_bytes > 0 with a code other than ok; too_large when the payload
/// would exceed max_payload_bytes; buffer_full when the frame does not fit.
[[nodiscard]] inline result<std::size_t> encode_reply(std::uint16_t command_id, std::uint8_t command_code,
                                                      reply_code code, const std::uint8_t* data,
                                                      std::size_t data_bytes, std::uint8_t* out,
                                                      std::size_t capacity) noexcept {
  if (data_bytes > 0 && code != reply_code::ok) return status::invalid_argument;
  if (data_bytes > max_payload_bytes - reply_head_bytes) return status::too_large;
  return detail::encode_frame_with(message_type::reply, reply_head_bytes + data_bytes, out, capacity,
                                   [&](detail::frame_writer& w) {
                                     detail::put_reply_head(w, command_id, command_code, code);
                                     if (data_bytes > 0) w.put_bytes(data, data_bytes);
                                   });
}

/// The data-less reply to a parsed command (its id and code echoed), e.g. for any refusal.
[[nodiscard]] inline result<std::size_t> encode_reply(const parsed_command& p, reply_code code, std::uint8_t* out,
                                                      std::size_t capacity) noexcept {
  return encode_reply(p.cmd.command_id, static_cast<std::uint8_t>(p.cmd.code), code, nullptr, 0, out, capacity);
}

/// The ok reply to read_version with `v` as data (16 bytes).
[[nodiscard]] inline result<std::size_t> encode_version_reply(std::uint16_t command_id, const version_info& v,
                                                              std::uint8_t* out, std::size_t capacity) noexcept {
  return detail::encode_frame_with(
      message_type::reply, reply_head_bytes + version_info_bytes, out, capacity, [&](detail::frame_writer& w) {
        detail::put_reply_head(w, command_id, static_cast<std::uint8_t>(command_code::read_version), reply_code::ok);
        w.put_u8(v.protocol_version);
        w.put_u8(0);  // reserved
        detail::put_u16(w, v.firmware_major);
        detail::put_u16(w, v.firmware_minor);
        detail::put_u16(w, v.firmware_patch);
        detail::put_u32(w, v.serial_number);
        detail::put_u16(w, v.max_rx_frame_bytes);
        detail::put_u16(w, 0);  // reserved
      });
}

/// The reply to read_calibration `req` from the blob blob[0, blob_bytes): not_available when
/// blob_bytes is 0 (no calibration stored), out_of_range when req.offset_bytes > blob_bytes or
/// blob_bytes does not fit 32 bits, else ok with the chunk from offset_bytes of
/// min(req.max_chunk_bytes, sensor_max_chunk_bytes, max_calibration_chunk_bytes, the rest) bytes
/// (0 bytes exactly when the offset is the blob's end). Returns the frame's size, or
/// buffer_full when it does not fit; `code` receives the reply code sent.
[[nodiscard]] inline result<std::size_t> encode_calibration_reply(std::uint16_t command_id,
                                                                  const calibration_request& req,
                                                                  const std::uint8_t* blob, std::size_t blob_bytes,
                                                                  std::size_t sensor_max_chunk_bytes,
                                                                  std::uint8_t* out, std::size_t capacity,
                                                                  reply_code& code) noexcept {
  const std::uint8_t cc = static_cast<std::uint8_t>(command_code::read_calibration);
  if (blob_bytes == 0) {
    code = reply_code::not_available;
    return encode_reply(command_id, cc, code, nullptr, 0, out, capacity);
  }
  if (blob_bytes > 0xFFFFFFFFu || req.offset_bytes > blob_bytes) {
    code = reply_code::out_of_range;
    return encode_reply(command_id, cc, code, nullptr, 0, out, capacity);
  }
  std::size_t chunk = blob_bytes - req.offset_bytes;
  if (chunk > req.max_chunk_bytes) chunk = req.max_chunk_bytes;
  if (chunk > sensor_max_chunk_bytes) chunk = sensor_max_chunk_bytes;
  if (chunk > max_calibration_chunk_bytes) chunk = max_calibration_chunk_bytes;
  code = reply_code::ok;
  return detail::encode_frame_with(message_type::reply, reply_head_bytes + calibration_chunk_head_bytes + chunk, out,
                                   capacity, [&](detail::frame_writer& w) {
                                     detail::put_reply_head(w, command_id, cc, reply_code::ok);
                                     detail::put_u32(w, static_cast<std::uint32_t>(blob_bytes));
                                     detail::put_u32(w, req.offset_bytes);
                                     detail::put_u16(w, static_cast<std::uint16_t>(chunk));
                                     if (chunk > 0) w.put_bytes(blob + req.offset_bytes, chunk);
                                   });
}

/// Decodes a reply payload. truncated when shorter than 4 bytes; bad_format when the reply code
/// is not defined or a refusal carries data.
[[nodiscard]] inline result<reply_view> decode_reply(const std::uint8_t* payload, std::size_t payload_bytes) noexcept {
  if (payload_bytes < reply_head_bytes) return status::truncated;
  reply_view r;
  r.command_id = detail::load_u16(payload);
  r.command_code = payload[2];
  if (payload[3] > max_reply_code) return status::bad_format;
  r.code = static_cast<reply_code>(payload[3]);
  r.data_bytes = payload_bytes - reply_head_bytes;
  if (r.code != reply_code::ok && r.data_bytes != 0) return status::bad_format;
  r.data = payload + reply_head_bytes;
  return r;
}

[[nodiscard]] inline result<reply_view> decode_reply(const frame_view& f) noexcept {
  if (f.type != message_type::reply) return status::invalid_argument;
  return decode_reply(f.payload, f.payload_bytes);
}

/// The version_info of an ok read_version reply: invalid_argument for another reply, truncated
/// or bad_format for a data block of the wrong size or with a reserved byte not 0.
[[nodiscard]] inline result<version_info> decode_version_info(const reply_view& r) noexcept {
  if (r.command_code != static_cast<std::uint8_t>(command_code::read_version) || r.code != reply_code::ok)
    return status::invalid_argument;
  if (r.data_bytes < version_info_bytes) return status::truncated;
  if (r.data_bytes > version_info_bytes) return status::bad_format;
  detail::byte_reader b(r.data, r.data_bytes);
  version_info v;
  v.protocol_version = b.u8();
  const std::uint8_t reserved0 = b.u8();
  v.firmware_major = b.u16();
  v.firmware_minor = b.u16();
  v.firmware_patch = b.u16();
  v.serial_number = b.u32();
  v.max_rx_frame_bytes = b.u16();
  const std::uint16_t reserved1 = b.u16();
  if (reserved0 != 0 || reserved1 != 0) return status::bad_format;
  return v;
}

/// The chunk of an ok read_calibration reply: invalid_argument for another reply; truncated
/// when the data block is shorter than its chunk length says; bad_format when longer, or when
/// offset + chunk exceeds the total.
[[nodiscard]] inline result<calibration_chunk> decode_calibration_chunk(const reply_view& r) noexcept {
  if (r.command_code != static_cast<std::uint8_t>(command_code::read_calibration) || r.code != reply_code::ok)
    return status::invalid_argument;
  if (r.data_bytes < calibration_chunk_head_bytes) return status::truncated;
  detail::byte_reader b(r.data, r.data_bytes);
  calibration_chunk c;
  c.total_bytes = b.u32();
  c.offset_bytes = b.u32();
  c.chunk_bytes = b.u16();
  const std::size_t present = r.data_bytes - calibration_chunk_head_bytes;
  if (present < c.chunk_bytes) return status::truncated;
  if (present > c.chunk_bytes) return status::bad_format;
  if (c.offset_bytes > c.total_bytes || c.chunk_bytes > c.total_bytes - c.offset_bytes) return status::bad_format;
  c.data = r.data + calibration_chunk_head_bytes;
  return c;
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_REPLY_HPP
