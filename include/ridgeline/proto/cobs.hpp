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
#include <cstring>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace proto {

/// Largest COBS encoding of `size` bytes, without the 0x00 delimiter: one code byte per started
/// block of 254 bytes (at least one). An upper bound for sizing buffers; cobs_encode() returns
/// the exact size.
constexpr std::size_t cobs_max_encoded_bytes(std::size_t size) noexcept { return size + size / 254u + 1u; }

namespace detail {

/// The byte index (0 = the lowest address) of the lowest 0x00 flagged in a zero_bytes mask.
inline std::size_t lowest_flagged_byte(std::size_t m) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  return static_cast<std::size_t>(sizeof(std::size_t) == 8 ? __builtin_ctzll(static_cast<unsigned long long>(m))
                                                           : __builtin_ctz(static_cast<unsigned>(m))) / 8u;
#else
  std::size_t k = 0;
  while ((m & 0x80u) == 0) m >>= 8, ++k;
  return k;
#endif
}
/// The 0x00 bytes of a word w: the top bit of each such byte set, nothing else
/// ((w & 0x7F..7F) + 0x7F..7F sets the top bit of every byte whose low seven bits are not all
/// 0, without carries between bytes; OR w adds the bytes whose top bit is set). Exact for every
/// byte, unlike (w - 0x01..01) & ~w & 0x80..80, which may also flag a 0x01 above a 0x00.
inline std::size_t zero_bytes(std::size_t w) noexcept {
  constexpr std::size_t low7 = ~std::size_t{0} / 0xFFu * 0x7Fu;
  return ~(((w & low7) + low7) | w | low7);
}
/// Whether words load little-endian (the zero_bytes masks' byte order).
inline constexpr bool cobs_little_endian =
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__)
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
#else
    false;
#endif

/// The index of the first 0x00 in p[0, size), or size when there is none. A machine word at a
/// time (zero_bytes), read with memcpy, so p needs no alignment; on a little-endian machine the
/// lowest flagged byte is the index, elsewhere the bytes of the word that has one are looked at.
inline std::size_t find_zero(const std::uint8_t* p, std::size_t size) noexcept {
  std::size_t i = 0;
  for (; size - i >= sizeof(std::size_t); i += sizeof(std::size_t)) {
    std::size_t w;
    std::memcpy(&w, p + i, sizeof w);
    const std::size_t m = zero_bytes(w);
    if (m == 0) continue;
    if (cobs_little_endian) return i + lowest_flagged_byte(m);
    break;
  }
  for (; i < size; ++i)
    if (p[i] == 0) return i;
  return size;
}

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
  /// The same as put_u8 of p[0], ..., p[size - 1], a block at a time: up to the end of the
  /// current block (254 data bytes) the bytes are copied at once, 0x00s included. Each 0x00
  /// lands where the code byte of the block it starts goes, and is overwritten by that code
  /// byte when the block ends; the 0x00s are found a word at a time (zero_bytes). Writes
  /// exactly what put_u8 writes.
  void put_run(const std::uint8_t* p, std::size_t size) noexcept {
    while (size > 0) {
      const std::size_t room = 0xFFu - code_;  // data bytes the current block still takes, 1..254
      const std::size_t take = size < room ? size : room;
      copy(pos_, p, take);
      // Closes the block at each 0x00 of p[0, take); `done` is the bytes up to and with the
      // last 0x00 so far. After a 0x00 fewer than 254 bytes of the chunk are left, so no block
      // fills up before the chunk ends.
      std::size_t done = 0;
      const auto zero_at = [&](std::size_t z) noexcept {
        write(code_pos_, static_cast<std::uint8_t>(code_ + (z - done)));
        code_pos_ = pos_ + z;
        code_ = 1;
        done = z + 1;
      };
      std::size_t i = 0;
      if (cobs_little_endian) {
        for (; take - i >= sizeof(std::size_t); i += sizeof(std::size_t)) {
          std::size_t w;
          std::memcpy(&w, p + i, sizeof w);
          for (std::size_t m = zero_bytes(w); m != 0; m &= m - 1) zero_at(i + lowest_flagged_byte(m));
        }
      }
      for (; i < take; ++i)
        if (p[i] == 0) zero_at(i);
      pos_ += take;
      code_ = static_cast<std::uint8_t>(code_ + (take - done));
      after_full_block_ = false;
      if (code_ == 0xFFu) {
        close_block();
        after_full_block_ = true;
      }
      p += take;
      size -= take;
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
  // p[0, n) at out[at, ...), as far as it lies below capacity.
  void copy(std::size_t at, const std::uint8_t* p, std::size_t n) noexcept {
    if (at >= capacity_ || n == 0) return;
    std::memcpy(out_ + at, p, n < capacity_ - at ? n : capacity_ - at);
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
  /// Data bytes still to come in the current block (0: the next byte is a code byte). They
  /// decode to themselves, so a caller may copy up to that many and skip_data() them.
  constexpr std::size_t data_left() const noexcept { return left_; }
  /// Takes n <= data_left() data bytes that the caller copied itself.
  constexpr void skip_data(std::size_t n) noexcept { left_ = static_cast<std::uint8_t>(left_ - n); }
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
  if (size > 0) w.put_run(in, size);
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
  // A block at a time; of the errors a byte-wise decoder would meet, the first in the input wins.
  std::size_t i = 0;
  std::size_t n = 0;
  bool zero_pending = false;  // the previous block ended with an implied 0x00, sent at this code byte
  while (i < size) {
    const std::uint8_t code = in[i++];
    if (code == 0) return status::bad_format;
    if (zero_pending) {
      if (n >= capacity) return status::buffer_full;
      out[n++] = 0;
    }
    const std::size_t want = code - 1u;
    const std::size_t avail = want < size - i ? want : size - i;
    const std::size_t zero_at = detail::find_zero(in + i, avail);
    const std::size_t room = capacity - n;
    if (zero_at < avail && zero_at <= room) return status::bad_format;
    if (avail > room) return status::buffer_full;
    if (avail > 0) std::memcpy(out + n, in + i, avail);
    n += avail;
    i += avail;
    if (avail < want) return status::truncated;  // the input ends inside this block
    zero_pending = code != 0xFFu;
  }
  return n;
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_COBS_HPP
