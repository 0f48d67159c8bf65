// ridgeline: the frame of the wire protocol (docs/protocol.md, "Frame"): a 6-byte header, the
// payload, a CRC-32, COBS-encoded and terminated by 0x00. The same frames go over UART and TCP.
//
//   offset 0  u8   magic 0x52 ('R')
//   offset 1  u8   magic 0x4C ('L')
//   offset 2  u8   protocol version (protocol_version)
//   offset 3  u8   message type (message_type)
//   offset 4  u16  payload length in bytes, little-endian
//   offset 6  payload
//   then      u32  CRC-32 (IEEE 802.3) of header and payload, little-endian
#ifndef RIDGELINE_PROTO_FRAME_HPP
#define RIDGELINE_PROTO_FRAME_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/config.hpp"
#include "ridgeline/core/crc32.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/cobs.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"

namespace ridgeline {
namespace proto {

inline constexpr std::uint8_t frame_magic_0 = 0x52;  // 'R'
inline constexpr std::uint8_t frame_magic_1 = 0x4C;  // 'L'
/// The one version this code writes and accepts. Any change of a layout is a new number.
inline constexpr std::uint8_t protocol_version = 1;
inline constexpr std::size_t frame_header_bytes = 6;
inline constexpr std::size_t frame_crc_bytes = 4;
/// Header and CRC: the bytes of a frame around its payload (before COBS).
inline constexpr std::size_t frame_overhead_bytes = frame_header_bytes + frame_crc_bytes;
/// The payload length field is 16 bits.
inline constexpr std::size_t max_payload_bytes = 0xFFFFu;

/// Upper bound of the bytes on the wire for a payload of `payload_bytes`: COBS of header,
/// payload and CRC, plus the 0x00 delimiter. Size transmit buffers with it.
constexpr std::size_t max_encoded_frame_bytes(std::size_t payload_bytes) noexcept {
  return cobs_max_encoded_bytes(frame_overhead_bytes + payload_bytes) + 1u;
}

/// What a frame carries (header offset 3).
enum class message_type : std::uint8_t {
  profile = 0x01,      ///< sensor -> host: one profile (profile.hpp)
  measurement = 0x02,  ///< sensor -> host: per-region measurement results (measurement.hpp)
  health = 0x03,       ///< sensor -> host: counters and uptime (health.hpp)
  scan_end = 0x04,     ///< sensor -> host: a scan is complete, its bookkeeping (scan_end.hpp)
  command = 0x10,      ///< host -> sensor: a control command (command.hpp)
  reply = 0x11,        ///< sensor -> host: the answer to one command (reply.hpp)
};

constexpr bool is_known_message_type(std::uint8_t t) noexcept {
  return t == 0x01 || t == 0x02 || t == 0x03 || t == 0x04 || t == 0x10 || t == 0x11;
}

/// Why the decoder dropped the bytes between two 0x00 delimiters. Checked in this order.
enum class frame_error : std::uint8_t {
  none = 0,         ///< a verified frame
  oversized,        ///< more decoded bytes than the decoder's MaxFrameBytes (dropped unread)
  cobs_error,       ///< the COBS encoding ends inside a block (a code byte promised more bytes)
  truncated,        ///< shorter than header and CRC, or shorter than the length field says
  bad_length,       ///< longer than the length field says
  bad_crc,          ///< the CRC-32 does not match (corruption, or garbage between frames)
  bad_magic,        ///< the CRC matches but the frame does not start with "RL"
  unknown_version,  ///< a protocol version other than protocol_version
  unknown_type,     ///< a message type this version does not define
};

constexpr const char* to_string(frame_error e) noexcept {
  switch (e) {
    case frame_error::none: return "ok";
    case frame_error::oversized: return "oversized";
    case frame_error::cobs_error: return "COBS error";
    case frame_error::truncated: return "truncated";
    case frame_error::bad_length: return "bad length";
    case frame_error::bad_crc: return "bad CRC";
    case frame_error::bad_magic: return "bad magic";
    case frame_error::unknown_version: return "unknown version";
    case frame_error::unknown_type: return "unknown message type";
  }
  return "unknown frame error";
}

/// A verified frame: its type and payload. Points into the buffer it was checked in.
struct frame_view {
  message_type type = message_type::profile;
  const std::uint8_t* payload = nullptr;
  std::size_t payload_bytes = 0;
};

/// Checks one un-stuffed frame (header, payload, CRC: the COBS decoding of the bytes between
/// two delimiters) and on success points `out` at its payload (out is unchanged otherwise).
/// Returns the first failing check of truncated, bad_length, bad_crc, bad_magic,
/// unknown_version, unknown_type; none on success. Reads nothing outside frame[0, size).
inline frame_error check_frame(const std::uint8_t* frame, std::size_t size, frame_view& out) noexcept {
  if (size < frame_overhead_bytes) return frame_error::truncated;
  // Magic, version, type and length keep their offsets in every version, so the length can be
  // checked before the version is known.
  const std::size_t declared = detail::load_u16(frame + 4);
  const std::size_t present = size - frame_overhead_bytes;
  if (declared > present) return frame_error::truncated;
  if (declared < present) return frame_error::bad_length;
  const std::uint32_t crc = detail::load_u32(frame + size - frame_crc_bytes);
  if (crc32_final(ridgeline::detail::crc32_update_fast(crc32_init, frame, size - frame_crc_bytes)) != crc)
    return frame_error::bad_crc;
  if (frame[0] != frame_magic_0 || frame[1] != frame_magic_1) return frame_error::bad_magic;
  if (frame[2] != protocol_version) return frame_error::unknown_version;
  if (!is_known_message_type(frame[3])) return frame_error::unknown_type;
  out.type = static_cast<message_type>(frame[3]);
  out.payload = frame + frame_header_bytes;
  out.payload_bytes = declared;
  return frame_error::none;
}

namespace detail {

/// Writes one frame through COBS into out[0, capacity): header at construction, payload bytes
/// by put_u8 and put_bytes, CRC and delimiter by finish(). Never writes at or
/// beyond out + capacity. The plain bytes gather in a small stage and go through the CRC and
/// COBS a run at a time (crc32_update, cobs_writer::put_run): the same bytes as one at a time.
class frame_writer {
 public:
  /// The stage's size (bytes that put_u8 gathers before they go through the CRC and COBS):
  /// 128 on a Cortex-M (its stack), 512 elsewhere (longer runs for the CRC's folding).
#if defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M'
  static constexpr std::size_t stage_bytes = 128;
#else
  static constexpr std::size_t stage_bytes = 512;
#endif

  frame_writer(std::uint8_t* out, std::size_t capacity, message_type type, std::size_t payload_bytes) noexcept
      : cobs_(out, capacity), expected_(frame_header_bytes + payload_bytes) {
    RIDGELINE_ASSERT(payload_bytes <= max_payload_bytes);
    put_u8(frame_magic_0);
    put_u8(frame_magic_1);
    put_u8(protocol_version);
    put_u8(static_cast<std::uint8_t>(type));
    put_u16(*this, static_cast<std::uint16_t>(payload_bytes));
  }
  void put_u8(std::uint8_t b) noexcept {
    stage_[staged_++] = b;
    if (staged_ == stage_bytes) flush();
  }
  /// p[0, size), as put_u8 of each: into the stage when it is short and fits there, else
  /// after the staged bytes straight through the CRC and COBS.
  void put_bytes(const std::uint8_t* p, std::size_t size) noexcept {
    if (size <= stage_bytes - staged_ && (staged_ > 0 || size < stage_bytes / 4)) {
      if (size > 0) std::memcpy(stage_ + staged_, p, size);
      staged_ += size;
      if (staged_ == stage_bytes) flush();
      return;
    }
    flush();
    run(p, size);
  }
  /// The encoded size with delimiter, or buffer_full when it did not fit.
  result<std::size_t> finish() noexcept {
    flush();
    // A payload writer that wrote another count than it declared is a bug in this library.
    RIDGELINE_ASSERT(written_ == expected_);
    const std::uint32_t crc = crc32_final(crc_);
    for (int i = 0; i < 4; ++i) cobs_.put_u8(static_cast<std::uint8_t>((crc >> (8 * i)) & 0xFFu));
    cobs_.finish(true);
    if (cobs_.overflow()) return status::buffer_full;
    return cobs_.size();
  }

 private:
  void flush() noexcept {
    run(stage_, staged_);
    staged_ = 0;
  }
  void run(const std::uint8_t* p, std::size_t size) noexcept {
    if (size == 0) return;
    crc_ = ridgeline::detail::crc32_update_fast(crc_, p, size);
    cobs_.put_run(p, size);
    written_ += size;
  }

  cobs_writer cobs_;
  std::uint32_t crc_ = crc32_init;
  std::size_t written_ = 0;
  std::size_t expected_;
  std::size_t staged_ = 0;
  std::uint8_t stage_[stage_bytes];
};

/// A complete frame of `payload_bytes` whose payload `write(frame_writer&)` puts.
template <typename WritePayload>
result<std::size_t> encode_frame_with(message_type type, std::size_t payload_bytes, std::uint8_t* out,
                                      std::size_t capacity, WritePayload&& write) noexcept {
  if (payload_bytes > max_payload_bytes) return status::too_large;
  frame_writer w(out, capacity, type, payload_bytes);
  write(w);
  return w.finish();
}

}  // namespace detail

/// Encodes a frame of `type` around payload[0, payload_bytes) into out[0, capacity): header,
/// payload, CRC, COBS, and the 0x00 delimiter. Returns the bytes written (delimiter included);
/// too_large when payload_bytes > max_payload_bytes (nothing written); buffer_full when the
/// frame does not fit in capacity (nothing written at or beyond out + capacity).
[[nodiscard]] inline result<std::size_t> encode_frame(message_type type, const std::uint8_t* payload,
                                                      std::size_t payload_bytes, std::uint8_t* out,
                                                      std::size_t capacity) noexcept {
  return detail::encode_frame_with(type, payload_bytes, out, capacity, [&](detail::frame_writer& w) {
    w.put_bytes(payload, payload_bytes);
  });
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_FRAME_HPP
