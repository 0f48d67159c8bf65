// ridgeline: the health message (type 0x03, docs/protocol.md "Health"): counters and uptime the
// sensor sends periodically, 40 bytes.
#ifndef RIDGELINE_PROTO_HEALTH_HPP
#define RIDGELINE_PROTO_HEALTH_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// Counters since the sensor started; all monotonic (they wrap only at 2^64 or 2^32).
struct health_message {
  std::uint64_t uptime_ms = 0;             ///< time since start, ms
  std::uint64_t frames_captured = 0;       ///< camera frames exposed
  std::uint64_t frames_dropped = 0;        ///< frames lost (no buffer, link too slow)
  std::uint64_t candidate_overflows = 0;   ///< lines with more stripe candidates than the buffer holds
  std::uint32_t frames_rejected = 0;       ///< frames the sensor's own decoder dropped (all reasons)
  std::uint16_t queue_depth_frames = 0;    ///< profiles waiting to be sent now
  std::uint16_t queue_capacity_frames = 0; ///< the queue's capacity
};

constexpr bool operator==(const health_message& a, const health_message& b) noexcept {
  return a.uptime_ms == b.uptime_ms && a.frames_captured == b.frames_captured &&
         a.frames_dropped == b.frames_dropped && a.candidate_overflows == b.candidate_overflows &&
         a.frames_rejected == b.frames_rejected && a.queue_depth_frames == b.queue_depth_frames &&
         a.queue_capacity_frames == b.queue_capacity_frames;
}

inline constexpr std::size_t health_payload_bytes = 40;

/// Encodes a health frame into out[0, capacity); the bytes written, or buffer_full.
[[nodiscard]] inline result<std::size_t> encode_health(const health_message& h, std::uint8_t* out,
                                                       std::size_t capacity) noexcept {
  return detail::encode_frame_with(message_type::health, health_payload_bytes, out, capacity,
                                   [&](detail::frame_writer& w) {
                                     detail::put_u64(w, h.uptime_ms);
                                     detail::put_u64(w, h.frames_captured);
                                     detail::put_u64(w, h.frames_dropped);
                                     detail::put_u64(w, h.candidate_overflows);
                                     detail::put_u32(w, h.frames_rejected);
                                     detail::put_u16(w, h.queue_depth_frames);
                                     detail::put_u16(w, h.queue_capacity_frames);
                                   });
}

/// Decodes a health payload: truncated when shorter than 40 bytes, bad_format when longer.
[[nodiscard]] inline result<health_message> decode_health(const std::uint8_t* payload,
                                                          std::size_t payload_bytes) noexcept {
  if (payload_bytes < health_payload_bytes) return status::truncated;
  if (payload_bytes > health_payload_bytes) return status::bad_format;
  detail::byte_reader r(payload, payload_bytes);
  health_message h;
  h.uptime_ms = r.u64();
  h.frames_captured = r.u64();
  h.frames_dropped = r.u64();
  h.candidate_overflows = r.u64();
  h.frames_rejected = r.u32();
  h.queue_depth_frames = r.u16();
  h.queue_capacity_frames = r.u16();
  return h;
}

[[nodiscard]] inline result<health_message> decode_health(const frame_view& f) noexcept {
  if (f.type != message_type::health) return status::invalid_argument;
  return decode_health(f.payload, f.payload_bytes);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_HEALTH_HPP
