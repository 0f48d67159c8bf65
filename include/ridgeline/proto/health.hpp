// ridgeline: the health message (type 0x03, docs/protocol.md "Health"): counters and uptime the
// sensor sends periodically, 144 bytes: the first 40 as in the first draft, then the
// pipeline's counters per stage, which balance (captured = processed + dropped + in flight),
// then (after 7 reserved bytes, where the second draft ended) the trigger's edges without a
// frame and the free-run ticks skipped.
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
  // The pipeline, per stage (docs/protocol.md "Health": the balance).
  std::uint64_t frames_queued = 0;         ///< acquisition -> processing
  std::uint64_t frames_processed = 0;      ///< profile sent, the chain took the frame
  std::uint64_t dropped_source = 0;        ///< lost by the camera / source before delivery, or no edge took it (docs/protocol.md)
  std::uint64_t dropped_unreadable = 0;    ///< delivered but not readable as a frame (bad file, wrong size)
  std::uint64_t dropped_queue_full = 0;    ///< the processing was behind: the frame queue was full
  std::uint64_t dropped_chain = 0;         ///< refused by the chain (sent as an empty profile)
  std::uint64_t dropped_unsent = 0;        ///< processed but its profile could not be encoded
  std::uint64_t link_dropped = 0;          ///< messages at least one link (a slow client) dropped
  std::uint32_t scans_measured = 0;        ///< scans ended with their measurement
  std::uint32_t scans_unmeasured = 0;      ///< scans ended without (the analysis failed or was busy)
  std::uint32_t scans_analysis_busy = 0;   ///< of those: the previous scan's analysis was still running
  std::uint16_t frame_queue_depth = 0;     ///< frames waiting for the processing now
  std::uint16_t frame_queue_capacity = 0;  ///< the frame queue's slots
  std::uint8_t analyses_in_flight = 0;     ///< scans ended whose analysis is not yet sent
  // After the reserved bytes (docs/protocol.md "Health"): not frames, so not in the balance.
  std::uint64_t edge_timeouts = 0;         ///< trigger edges whose frame never came (a lost scan place each)
  std::uint64_t ticks_skipped = 0;         ///< free-run ticks of a sensor-paced source skipped: frames never made

  /// Frames captured and not yet processed or dropped (0 when the sensor is idle):
  /// frames_captured - frames_processed - frames_dropped.
  constexpr std::uint64_t frames_in_flight() const noexcept { return frames_captured - frames_processed - frames_dropped; }
  /// The balance holds per stage: frames_dropped is the sum of the reasons, and the
  /// acquisition's and processing's counts add up.
  constexpr bool balanced() const noexcept {
    return frames_dropped == dropped_source + dropped_unreadable + dropped_queue_full + dropped_chain + dropped_unsent &&
           frames_captured >= frames_queued + dropped_source + dropped_unreadable + dropped_queue_full &&
           frames_queued >= frames_processed + dropped_chain + dropped_unsent;
  }
};

constexpr bool operator==(const health_message& a, const health_message& b) noexcept {
  return a.uptime_ms == b.uptime_ms && a.frames_captured == b.frames_captured &&
         a.frames_dropped == b.frames_dropped && a.candidate_overflows == b.candidate_overflows &&
         a.frames_rejected == b.frames_rejected && a.queue_depth_frames == b.queue_depth_frames &&
         a.queue_capacity_frames == b.queue_capacity_frames && a.frames_queued == b.frames_queued &&
         a.frames_processed == b.frames_processed && a.dropped_source == b.dropped_source &&
         a.dropped_unreadable == b.dropped_unreadable && a.dropped_queue_full == b.dropped_queue_full &&
         a.dropped_chain == b.dropped_chain && a.dropped_unsent == b.dropped_unsent && a.link_dropped == b.link_dropped &&
         a.scans_measured == b.scans_measured && a.scans_unmeasured == b.scans_unmeasured &&
         a.scans_analysis_busy == b.scans_analysis_busy && a.frame_queue_depth == b.frame_queue_depth &&
         a.frame_queue_capacity == b.frame_queue_capacity && a.analyses_in_flight == b.analyses_in_flight &&
         a.edge_timeouts == b.edge_timeouts && a.ticks_skipped == b.ticks_skipped;
}

inline constexpr std::size_t health_payload_bytes = 144;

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
                                     detail::put_u64(w, h.frames_queued);
                                     detail::put_u64(w, h.frames_processed);
                                     detail::put_u64(w, h.dropped_source);
                                     detail::put_u64(w, h.dropped_unreadable);
                                     detail::put_u64(w, h.dropped_queue_full);
                                     detail::put_u64(w, h.dropped_chain);
                                     detail::put_u64(w, h.dropped_unsent);
                                     detail::put_u64(w, h.link_dropped);
                                     detail::put_u32(w, h.scans_measured);
                                     detail::put_u32(w, h.scans_unmeasured);
                                     detail::put_u32(w, h.scans_analysis_busy);
                                     detail::put_u16(w, h.frame_queue_depth);
                                     detail::put_u16(w, h.frame_queue_capacity);
                                     w.put_u8(h.analyses_in_flight);
                                     w.put_u8(0);  // reserved
                                     detail::put_u16(w, 0);
                                     detail::put_u32(w, 0);
                                     detail::put_u64(w, h.edge_timeouts);
                                     detail::put_u64(w, h.ticks_skipped);
                                   });
}

/// Decodes a health payload: truncated when shorter than 144 bytes (the 40- and 128-byte health
/// of the earlier drafts too), bad_format when longer or a reserved byte is not 0.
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
  h.frames_queued = r.u64();
  h.frames_processed = r.u64();
  h.dropped_source = r.u64();
  h.dropped_unreadable = r.u64();
  h.dropped_queue_full = r.u64();
  h.dropped_chain = r.u64();
  h.dropped_unsent = r.u64();
  h.link_dropped = r.u64();
  h.scans_measured = r.u32();
  h.scans_unmeasured = r.u32();
  h.scans_analysis_busy = r.u32();
  h.frame_queue_depth = r.u16();
  h.frame_queue_capacity = r.u16();
  h.analyses_in_flight = r.u8();
  if (r.u8() != 0 || r.u16() != 0 || r.u32() != 0) return status::bad_format;
  h.edge_timeouts = r.u64();
  h.ticks_skipped = r.u64();
  return h;
}

[[nodiscard]] inline result<health_message> decode_health(const frame_view& f) noexcept {
  if (f.type != message_type::health) return status::invalid_argument;
  return decode_health(f.payload, f.payload_bytes);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_HEALTH_HPP
