// ridgeline: little-endian fields written and read one byte at a time (no struct punning, so
// unaligned buffers and big-endian hosts are fine), with bounds checks that count, not trap.
#ifndef RIDGELINE_PROTO_DETAIL_BYTE_IO_HPP
#define RIDGELINE_PROTO_DETAIL_BYTE_IO_HPP

#include <cstddef>
#include <cstdint>

namespace ridgeline {
namespace proto {
namespace detail {

/// Writes into out[0, capacity). A put past the end writes nothing and sets overflow(); the
/// writer keeps counting, so size() is the number of bytes the whole message needs.
class span_writer {
 public:
  constexpr span_writer(std::uint8_t* out, std::size_t capacity) noexcept : out_(out), capacity_(capacity) {}
  constexpr void put_u8(std::uint8_t v) noexcept {
    if (size_ < capacity_) out_[size_] = v;
    else overflow_ = true;
    ++size_;
  }
  constexpr std::size_t size() const noexcept { return size_; }
  constexpr bool overflow() const noexcept { return overflow_; }

 private:
  std::uint8_t* out_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  bool overflow_ = false;
};

/// Counts the bytes a message would take, writing nothing.
class counting_writer {
 public:
  constexpr void put_u8(std::uint8_t) noexcept { ++size_; }
  constexpr std::size_t size() const noexcept { return size_; }

 private:
  std::size_t size_ = 0;
};

template <typename Sink>
constexpr void put_u16(Sink& s, std::uint16_t v) noexcept {
  s.put_u8(static_cast<std::uint8_t>(v & 0xFFu));
  s.put_u8(static_cast<std::uint8_t>(v >> 8));
}
template <typename Sink>
constexpr void put_u32(Sink& s, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) s.put_u8(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
}
template <typename Sink>
constexpr void put_u64(Sink& s, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) s.put_u8(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
}
// Signed values travel as their two's complement bit pattern (conversion to unsigned is defined).
template <typename Sink>
constexpr void put_i16(Sink& s, std::int16_t v) noexcept { put_u16(s, static_cast<std::uint16_t>(v)); }
template <typename Sink>
constexpr void put_i32(Sink& s, std::int32_t v) noexcept { put_u32(s, static_cast<std::uint32_t>(v)); }
template <typename Sink>
constexpr void put_i64(Sink& s, std::int64_t v) noexcept { put_u64(s, static_cast<std::uint64_t>(v)); }

// Two's complement bit pattern back to a signed value without implementation-defined
// conversions: values above the signed maximum are mapped by subtraction.
constexpr std::int16_t to_i16(std::uint16_t u) noexcept {
  return u <= 0x7FFFu ? static_cast<std::int16_t>(u)
                      : static_cast<std::int16_t>(-static_cast<std::int32_t>(0xFFFFu - u) - 1);
}
constexpr std::int32_t to_i32(std::uint32_t u) noexcept {
  return u <= 0x7FFFFFFFu ? static_cast<std::int32_t>(u)
                          : static_cast<std::int32_t>(-static_cast<std::int64_t>(0xFFFFFFFFu - u) - 1);
}
constexpr std::int64_t to_i64(std::uint64_t u) noexcept {
  return u <= 0x7FFFFFFFFFFFFFFFull ? static_cast<std::int64_t>(u)
                                    : -static_cast<std::int64_t>(0xFFFFFFFFFFFFFFFFull - u) - 1;
}

/// Reads from in[0, size). A read past the end yields 0 and sets short_read(); callers check
/// once at the end rather than before every field.
class byte_reader {
 public:
  constexpr byte_reader(const std::uint8_t* in, std::size_t size) noexcept : in_(in), size_(size) {}
  constexpr std::uint8_t u8() noexcept {
    if (pos_ >= size_) {
      short_ = true;
      return 0;
    }
    return in_[pos_++];
  }
  constexpr std::uint16_t u16() noexcept {
    const std::uint16_t lo = u8();
    return static_cast<std::uint16_t>(lo | (static_cast<std::uint16_t>(u8()) << 8));
  }
  constexpr std::uint32_t u32() noexcept {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(u8()) << (8 * i);
    return v;
  }
  constexpr std::uint64_t u64() noexcept {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(u8()) << (8 * i);
    return v;
  }
  constexpr std::int16_t i16() noexcept { return to_i16(u16()); }
  constexpr std::int32_t i32() noexcept { return to_i32(u32()); }
  constexpr std::int64_t i64() noexcept { return to_i64(u64()); }

  constexpr std::size_t position() const noexcept { return pos_; }
  constexpr std::size_t remaining() const noexcept { return pos_ < size_ ? size_ - pos_ : 0; }
  constexpr bool short_read() const noexcept { return short_; }
  constexpr const std::uint8_t* current() const noexcept { return in_ + (pos_ < size_ ? pos_ : size_); }
  /// Skips n bytes (clamped to the end, which sets short_read()).
  constexpr void skip(std::size_t n) noexcept {
    if (n > remaining()) {
      short_ = true;
      pos_ = size_;
    } else {
      pos_ += n;
    }
  }

 private:
  const std::uint8_t* in_;
  std::size_t size_;
  std::size_t pos_ = 0;
  bool short_ = false;
};

/// Little-endian reads from a buffer known to be long enough (the caller checked the size).
constexpr std::uint16_t load_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (static_cast<std::uint16_t>(p[1]) << 8));
}
constexpr std::uint32_t load_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

}  // namespace detail
}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_DETAIL_BYTE_IO_HPP
