// ridgeline: the streaming frame decoder. Bytes come in one at a time or in chunks of any size;
// every 0x00 ends a frame, which is un-stuffed as it arrives into a buffer of MaxFrameBytes
// inside the decoder and then checked (frame.hpp). A bad frame is dropped and its reason
// counted, and decoding starts afresh after its delimiter: that is the resynchronisation.
#ifndef RIDGELINE_PROTO_FRAME_DECODER_HPP
#define RIDGELINE_PROTO_FRAME_DECODER_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/proto/cobs.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// What a frame_decoder has seen since construction or clear_counters(). Each counter wraps
/// modulo 2^32. Every 0x00 delimiter adds one to exactly one of these fields.
struct frame_decoder_counters {
  std::uint32_t frames_ok = 0;        ///< verified frames handed out
  std::uint32_t idle_delimiters = 0;  ///< a 0x00 with no bytes since the previous one (not an error)
  std::uint32_t oversized = 0;        ///< frame_error::oversized
  std::uint32_t cobs_error = 0;       ///< frame_error::cobs_error
  std::uint32_t truncated = 0;        ///< frame_error::truncated
  std::uint32_t bad_length = 0;       ///< frame_error::bad_length
  std::uint32_t bad_crc = 0;          ///< frame_error::bad_crc
  std::uint32_t bad_magic = 0;        ///< frame_error::bad_magic
  std::uint32_t unknown_version = 0;  ///< frame_error::unknown_version
  std::uint32_t unknown_type = 0;     ///< frame_error::unknown_type

  /// The counter of one reason (frames_ok for frame_error::none).
  constexpr std::uint32_t count(frame_error e) const noexcept {
    switch (e) {
      case frame_error::none: return frames_ok;
      case frame_error::oversized: return oversized;
      case frame_error::cobs_error: return cobs_error;
      case frame_error::truncated: return truncated;
      case frame_error::bad_length: return bad_length;
      case frame_error::bad_crc: return bad_crc;
      case frame_error::bad_magic: return bad_magic;
      case frame_error::unknown_version: return unknown_version;
      case frame_error::unknown_type: return unknown_type;
    }
    return 0;
  }
  /// Frames dropped, all reasons together.
  constexpr std::uint32_t rejected() const noexcept {
    return oversized + cobs_error + truncated + bad_length + bad_crc + bad_magic + unknown_version + unknown_type;
  }
};

/// What one byte did.
enum class decode_event : std::uint8_t {
  none = 0,  ///< nothing complete yet (or an idle delimiter)
  frame,     ///< a verified frame is available through frame() until the next byte is pushed
  rejected,  ///< a frame was dropped; last_error() says why
};

/// Decodes frames of at most MaxFrameBytes un-stuffed bytes (header + payload + CRC, so a
/// payload of up to MaxFrameBytes - frame_overhead_bytes). Holds MaxFrameBytes of storage;
/// never allocates and never reads or writes outside its buffer or the caller's input.
template <std::size_t MaxFrameBytes>
class frame_decoder {
  static_assert(MaxFrameBytes >= frame_overhead_bytes,
                "frame_decoder needs MaxFrameBytes of at least frame_overhead_bytes (10): the header and "
                "CRC of an empty payload.");
  static_assert(MaxFrameBytes <= frame_overhead_bytes + proto::max_payload_bytes,
                "frame_decoder's MaxFrameBytes is larger than any frame can be (10 + 65535 bytes).");

 public:
  static constexpr std::size_t max_frame_bytes = MaxFrameBytes;
  static constexpr std::size_t max_frame_payload_bytes = MaxFrameBytes - frame_overhead_bytes;

  /// Feeds one byte from the stream.
  decode_event push(std::uint8_t b) noexcept {
    if (b != 0) {
      in_frame_ = true;
      const int out = unstuffer_.push(b);
      if (out >= 0) {
        if (size_ < MaxFrameBytes) buffer_[size_++] = static_cast<std::uint8_t>(out);
        else overflow_ = true;
      }
      return decode_event::none;
    }
    if (!in_frame_) {
      ++counters_.idle_delimiters;
      return decode_event::none;
    }
    frame_error e = frame_error::none;
    if (overflow_) e = frame_error::oversized;
    else if (!unstuffer_.complete()) e = frame_error::cobs_error;
    else e = check_frame(buffer_, size_, frame_);
    frame_size_ = e == frame_error::none ? size_ : 0;
    last_error_ = e;
    start_frame();
    count(e);
    return e == frame_error::none ? decode_event::frame : decode_event::rejected;
  }

  /// Feeds data[0, size) up to and including the first delimiter that completes a verified
  /// frame, and returns how many bytes it took (size when no frame completed). Call again with
  /// the rest after using frame().
  std::size_t consume(const std::uint8_t* data, std::size_t size) noexcept {
    bool framed = false;
    return consume_to_frame(data, size, framed);
  }

  /// Feeds all of data[0, size), calling on_frame(const frame_view&) for each verified frame.
  template <typename OnFrame>
  void feed(const std::uint8_t* data, std::size_t size, OnFrame&& on_frame) noexcept {
    for (std::size_t i = 0; i < size;) {
      bool framed = false;
      i += consume_to_frame(data + i, size - i, framed);
      if (framed) on_frame(static_cast<const frame_view&>(frame_));
    }
  }

  /// The last verified frame; valid only after push() returned decode_event::frame (or
  /// consume() stopped on one) and until the next byte is fed.
  const frame_view& frame() const noexcept { return frame_; }
  /// The last verified frame's un-stuffed bytes (header, payload, CRC); same validity.
  const std::uint8_t* frame_bytes() const noexcept { return buffer_; }
  std::size_t frame_size() const noexcept { return frame_size_; }
  /// Why the last frame was dropped (none if the last frame was good).
  frame_error last_error() const noexcept { return last_error_; }
  const frame_decoder_counters& counters() const noexcept { return counters_; }
  /// Un-stuffed bytes of the frame in progress (at most MaxFrameBytes).
  std::size_t pending_bytes() const noexcept { return size_; }

  /// Drops the frame in progress (e.g. after a link reset); counters are kept.
  void reset() noexcept { start_frame(); }
  void clear_counters() noexcept { counters_ = frame_decoder_counters{}; }

 private:
  // consume(): up to and including the delimiter that completes a verified frame (framed set),
  // or all of data[0, size).
  std::size_t consume_to_frame(const std::uint8_t* data, std::size_t size, bool& framed) noexcept {
    std::size_t i = 0;
    while (i < size) {
      const std::size_t z = i + detail::find_zero(data + i, size - i);
      push_run(data + i, z - i);
      if (z == size) break;
      i = z + 1;
      if (push(0) == decode_event::frame) {
        framed = true;
        return i;
      }
    }
    return size;
  }

  // data[0, size), which holds no 0x00, as push() of each byte: code bytes one at a time, the
  // data bytes of a block copied at once (those beyond the buffer dropped, as push() does).
  void push_run(const std::uint8_t* data, std::size_t size) noexcept {
    if (size == 0) return;
    in_frame_ = true;
    while (size > 0) {
      std::size_t m = unstuffer_.data_left();
      if (m == 0) {
        if (unstuffer_.push(*data) >= 0) append_zero();
        ++data;
        --size;
        continue;
      }
      if (m > size) m = size;
      const std::size_t room = MaxFrameBytes - size_;
      const std::size_t kept = m < room ? m : room;
      if (kept > 0) std::memcpy(buffer_ + size_, data, kept);
      size_ += kept;
      if (kept < m) overflow_ = true;
      unstuffer_.skip_data(m);
      data += m;
      size -= m;
    }
  }
  // The implied 0x00 a code byte releases (the only byte unstuffer_.push() returns for one).
  void append_zero() noexcept {
    if (size_ < MaxFrameBytes) buffer_[size_++] = 0;
    else overflow_ = true;
  }
  void start_frame() noexcept {
    size_ = 0;
    overflow_ = false;
    in_frame_ = false;
    unstuffer_.reset();
  }
  void count(frame_error e) noexcept {
    switch (e) {
      case frame_error::none: ++counters_.frames_ok; break;
      case frame_error::oversized: ++counters_.oversized; break;
      case frame_error::cobs_error: ++counters_.cobs_error; break;
      case frame_error::truncated: ++counters_.truncated; break;
      case frame_error::bad_length: ++counters_.bad_length; break;
      case frame_error::bad_crc: ++counters_.bad_crc; break;
      case frame_error::bad_magic: ++counters_.bad_magic; break;
      case frame_error::unknown_version: ++counters_.unknown_version; break;
      case frame_error::unknown_type: ++counters_.unknown_type; break;
    }
  }

  std::uint8_t buffer_[MaxFrameBytes] = {};
  std::size_t size_ = 0;
  std::size_t frame_size_ = 0;
  detail::cobs_unstuffer unstuffer_;
  frame_view frame_;
  frame_decoder_counters counters_;
  frame_error last_error_ = frame_error::none;
  bool overflow_ = false;
  bool in_frame_ = false;
};

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_FRAME_DECODER_HPP
