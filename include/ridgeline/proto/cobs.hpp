// ridgeline: Consistent Overhead Byte Stuffing (Cheshire and Baker, 1999), the byte stuffing of
// the wire protocol (docs/protocol.md). An encoded block never contains 0x00, so 0x00 can
// delimit frames on a byte stream and a receiver resynchronises at the next 0x00.
//
// The encoder writes the common minimal form (the Wikipedia examples): a block of 254 non-zero
// bytes that ends the input is not followed by an empty 0x01 block. The decoder accepts that
// form and the form with the trailing 0x01 block (the paper's algorithm).
#ifndef RIDGELINE_PROTO_COBS_HPP
#define RIDGELINE_PROTO_COBS_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace proto {

/// Largest COBS encoding of `size` bytes, without the 0x00 delimiter: one code byte per started
/// block of 254 bytes (at least one). An upper bound for sizing buffers; cobs_encode() returns
/// the exact size.
constexpr std::size_t cobs_max_encoded_bytes(std::size_t size) noexcept { return size + size / 254u + 1u; }

namespace detail {

/// Streaming COBS encoder into out[0, capacity). Bytes past capacity are not written but are
/// counted, so size() after finish() is the exact encoded size even when overflow() is set.
class cobs_writer {
 public:
  constexpr cobs_writer(std::uint8_t* out, std::size_t capacity) noexcept : out_(out), capacity_(capacity) {}

  constexpr void put_u8(std::uint8_t b) noexcept {
    after_full_block_ = false;
    if (b == 0) {
      close_block();
      return;
    }
    write(pos_++, b);
    if (++code_ == 0xFFu) {
      close_block();
      after_full_block_ = true;
    }
  }
  /// Writes the last code byte (nothing more may be put) and, when `delimiter`, a 0x00.
  constexpr void finish(bool delimiter) noexcept {
    if (after_full_block_) {
      --pos_;  // the slot reserved for the next code byte is not needed: the input ended
    } else {
      write(code_pos_, code_);
    }
    if (delimiter) write(pos_++, 0);
  }
  constexpr std::size_t size() const noexcept { return pos_; }
  constexpr bool overflow() const noexcept { return pos_ > capacity_; }

 private:
  constexpr void write(std::size_t at, std::uint8_t b) noexcept {
    if (at < capacity_) out_[at] = b;
  }
  constexpr void close_block() noexcept {
    write(code_pos_, code_);
    code_pos_ = pos_++;
    code_ = 1;
  }

  std::uint8_t* out_;
  std::size_t capacity_;
  std::size_t code_pos_ = 0;  // where the current block's code byte goes
  std::size_t pos_ = 1;       // the next data byte's position
  std::uint8_t code_ = 1;     // 1 + data bytes in the current block
  bool after_full_block_ = false;
};

/// Streaming COBS decoder state: one encoded (non-zero) byte in, at most one decoded byte out.
class cobs_unstuffer {
 public:
  /// Feeds a non-zero encoded byte; returns the decoded byte (0..255) or -1 when none.
  constexpr int push(std::uint8_t b) noexcept {
    if (left_ == 0) {  // b is a code byte: b - 1 data bytes follow, then an implied 0x00
      const int out = zero_pending_ ? 0 : -1;
      left_ = static_cast<std::uint8_t>(b - 1u);
      zero_pending_ = b != 0xFFu;
      return out;
    }
    --left_;
    return b;
  }
  /// True when the input so far ends on a block boundary (a complete encoding).
  constexpr bool complete() const noexcept { return left_ == 0; }
  constexpr void reset() noexcept { *this = cobs_unstuffer{}; }

 private:
  std::uint8_t left_ = 0;
  bool zero_pending_ = false;
};

}  // namespace detail

/// COBS-encodes in[0, size) into out[0, capacity), without the 0x00 delimiter.
/// Returns the encoded size, or buffer_full when capacity is smaller than that (nothing is
/// written at or beyond out + capacity; the contents below it are unspecified).
[[nodiscard]] inline result<std::size_t> cobs_encode(const std::uint8_t* in, std::size_t size, std::uint8_t* out,
                                                   std::size_t capacity) noexcept {
  detail::cobs_writer w(out, capacity);
  for (std::size_t i = 0; i < size; ++i) w.put_u8(in[i]);
  w.finish(false);
  if (w.overflow()) return status::buffer_full;
  return w.size();
}

/// Decodes one COBS encoding in[0, size) (without its delimiter) into out[0, capacity).
/// Returns the decoded size; bad_format when the input holds a 0x00 or is empty, truncated
/// when the last block is shorter than its code byte says, buffer_full when the decoded bytes
/// do not fit (nothing is written at or beyond out + capacity).
[[nodiscard]] inline result<std::size_t> cobs_decode(const std::uint8_t* in, std::size_t size, std::uint8_t* out,
                                                   std::size_t capacity) noexcept {
  if (size == 0) return status::bad_format;
  detail::cobs_unstuffer u;
  std::size_t n = 0;
  for (std::size_t i = 0; i < size; ++i) {
    if (in[i] == 0) return status::bad_format;
    const int b = u.push(in[i]);
    if (b < 0) continue;
    if (n >= capacity) return status::buffer_full;
    out[n++] = static_cast<std::uint8_t>(b);
  }
  if (!u.complete()) return status::truncated;
  return n;
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_COBS_HPP
