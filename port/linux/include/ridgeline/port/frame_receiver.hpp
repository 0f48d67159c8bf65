// ridgeline port layer: the receive model of every byte stream (a TCP client, a UART, a pipe).
// A frame_receiver holds the protocol frame decoder of one stream: bytes in, verified frames out
// to a callback, bad frames counted by reason. framed_stream pairs one with a byte_source (a
// uart, a tcp_client) and reads and decodes in one call; tcp_server keeps one frame_receiver per
// client and feeds it from its own poll loop. Allocation-free; single-threaded like the streams.
#ifndef RIDGELINE_PORT_FRAME_RECEIVER_HPP
#define RIDGELINE_PORT_FRAME_RECEIVER_HPP

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <utility>

#include "ridgeline/core/status.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/frame.hpp"
#include "ridgeline/proto/frame_decoder.hpp"

namespace ridgeline::port {

/// The largest un-stuffed frame a peer may send to a head (commands are at most a few dozen
/// bytes); longer ones are dropped as oversized.
inline constexpr std::size_t rx_max_frame_bytes = 256;

/// One stream's decoder: feed it every byte the stream delivers, in order.
class frame_receiver {
 public:
  /// Decodes data[0, size), calling on_frame(const proto::frame_view&) for each verified frame
  /// (the view is valid during the call only); bad frames are dropped and counted. Returns the
  /// number of verified frames.
  template <class OnFrame>
  std::size_t feed(const std::uint8_t* data, std::size_t size, OnFrame&& on_frame) noexcept {
    std::size_t frames = 0;
    decoder_.feed(data, size, [&](const proto::frame_view& f) {
      ++frames;
      on_frame(f);
    });
    return frames;
  }

  /// Every frame seen since restart(), good and bad by reason (proto::frame_decoder_counters).
  const proto::frame_decoder_counters& counters() const noexcept { return decoder_.counters(); }
  /// Frames dropped since restart(), all reasons together.
  std::uint32_t rejected() const noexcept { return decoder_.counters().rejected(); }
  /// Why the last frame was dropped (frame_error::none if the last one was good).
  proto::frame_error last_error() const noexcept { return decoder_.last_error(); }

  /// The link was reset (a reconnect, a break): drops the frame in progress, keeps the counters.
  void reset() noexcept { decoder_.reset(); }
  /// A new stream (a new client in the same slot): drops the frame in progress and the counters.
  void restart() noexcept {
    decoder_.reset();
    decoder_.clear_counters();
  }

 private:
  proto::frame_decoder<rx_max_frame_bytes> decoder_;
};

/// A byte_source and its frame_receiver: poll_once() reads what the source has and decodes it.
/// The source must outlive the framed_stream.
class framed_stream {
 public:
  explicit framed_stream(byte_source& source) noexcept : source_(&source) {}

  /// Waits up to timeout_ns (0: no wait, < 0: forever) for bytes, reads what is there (at most
  /// read_chunk_bytes) and decodes it, calling on_frame for each verified frame. Returns ok
  /// (bytes were read: zero or more frames), timeout (nothing within timeout_ns), io_error (the
  /// source failed or is disconnected: last_error() is the source's message).
  template <class OnFrame>
  status poll_once(std::int64_t timeout_ns, OnFrame&& on_frame) noexcept {
    if (source_->disconnected()) return status::io_error;
    std::size_t got = 0;
    const status s = source_->read(buf_, sizeof buf_, timeout_ns, got);
    if (s != status::ok) return s;
    (void)rx_.feed(buf_, got, std::forward<OnFrame>(on_frame));
    return status::ok;
  }

  const frame_receiver& receiver() const noexcept { return rx_; }
  frame_receiver& receiver() noexcept { return rx_; }
  const proto::frame_decoder_counters& counters() const noexcept { return rx_.counters(); }
  bool disconnected() const noexcept { return source_->disconnected(); }
  std::string_view last_error() const noexcept { return source_->last_error(); }

  /// Bytes one poll_once() reads at most.
  static constexpr std::size_t read_chunk_bytes = 4096;

 private:
  byte_source* source_;
  frame_receiver rx_;
  std::uint8_t buf_[read_chunk_bytes] = {};
};

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_FRAME_RECEIVER_HPP
