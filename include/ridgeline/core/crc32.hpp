// ridgeline: CRC-32 (IEEE 802.3), table driven, usable in constant expressions.
//
// Runs of bytes go slice-by-N (RIDGELINE_CRC32_SLICES tables, config.hpp): N bytes per step
// through N tables, each table advancing the CRC over one more zero byte, so that the N lookups
// of a step are independent. The result is the same as one byte at a time through one table.
#ifndef RIDGELINE_CORE_CRC32_HPP
#define RIDGELINE_CORE_CRC32_HPP

#include <array>
#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"

namespace ridgeline {

namespace detail {
/// The 256-entry table of the reflected IEEE 802.3 polynomial 0xEDB88320, built at compile time.
constexpr std::array<std::uint32_t, 256> make_crc32_table() noexcept {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256u; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
    table[i] = c;
  }
  return table;
}
inline constexpr std::array<std::uint32_t, 256> crc32_table = make_crc32_table();

/// One byte through the one table: the definition every faster path equals.
constexpr std::uint32_t crc32_update_bytewise(std::uint32_t state, const std::uint8_t* data,
                                              std::size_t size) noexcept {
  for (std::size_t i = 0; i < size; ++i) state = crc32_table[(state ^ data[i]) & 0xFFu] ^ (state >> 8);
  return state;
}

/// Slices x 256 entries: table k is the CRC of a byte followed by k zero bytes, so table k of
/// the byte at position j of an N-byte step is table 0 advanced by the N - 1 - j bytes after it.
template <std::size_t Slices>
constexpr std::array<std::array<std::uint32_t, 256>, Slices> make_crc32_slice_tables() noexcept {
  std::array<std::array<std::uint32_t, 256>, Slices> t{};
  t[0] = make_crc32_table();
  for (std::size_t k = 1; k < Slices; ++k)
    for (std::size_t i = 0; i < 256u; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  return t;
}
template <std::size_t Slices>
inline constexpr std::array<std::array<std::uint32_t, 256>, Slices> crc32_slice_tables =
    make_crc32_slice_tables<Slices>();

// Four bytes little-endian by shifts (the compilers make one load of it where that is allowed),
// so that the slice path stays a constant expression and independent of the host's byte order.
constexpr std::uint32_t crc32_load_le32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

/// Slice-by-Slices (4, 8 or 16) over data[0, size), the tail (size % Slices) one byte at a time.
template <std::size_t Slices>
constexpr std::uint32_t crc32_update_sliced(std::uint32_t state, const std::uint8_t* data,
                                            std::size_t size) noexcept {
  static_assert(Slices == 4 || Slices == 8 || Slices == 16, "CRC-32 slicing is by 4, 8 or 16 bytes.");
  const auto& t = crc32_slice_tables<Slices>;
  while (size >= Slices) {
    std::uint32_t c = 0;
    for (std::size_t w = 0; w < Slices; w += 4) {
      // The state enters the first word only; each byte of a word goes through the table that
      // advances it over the bytes after it in this step.
      const std::uint32_t v = crc32_load_le32(data + w) ^ (w == 0 ? state : 0u);
      const std::size_t k = Slices - 1 - w;
      c ^= t[k][v & 0xFFu] ^ t[k - 1][(v >> 8) & 0xFFu] ^ t[k - 2][(v >> 16) & 0xFFu] ^ t[k - 3][v >> 24];
    }
    state = c;
    data += Slices;
    size -= Slices;
  }
  return crc32_update_bytewise(state, data, size);
}
}  // namespace detail

/// Continues a CRC-32 over `size` more bytes. Start with `state = crc32_init` and finish with
/// crc32_final(state); crc32() does all three for one buffer. Any split of a buffer into runs
/// gives the same CRC as the whole.
inline constexpr std::uint32_t crc32_init = 0xFFFFFFFFu;
constexpr std::uint32_t crc32_update(std::uint32_t state, const std::uint8_t* data,
                                     std::size_t size) noexcept {
#if RIDGELINE_CRC32_SLICES > 1
  // Below two steps the tables' setup does not pay (and a frame writer's single bytes stay short).
  if (size >= 2u * RIDGELINE_CRC32_SLICES) return detail::crc32_update_sliced<RIDGELINE_CRC32_SLICES>(state, data, size);
#endif
  return detail::crc32_update_bytewise(state, data, size);
}
constexpr std::uint32_t crc32_final(std::uint32_t state) noexcept { return state ^ 0xFFFFFFFFu; }

/// CRC-32 (IEEE 802.3: reflected, init and final XOR 0xFFFFFFFF) of a byte buffer.
constexpr std::uint32_t crc32(const std::uint8_t* data, std::size_t size) noexcept {
  return crc32_final(crc32_update(crc32_init, data, size));
}

/// The same over characters (for constant-expression checks on string literals).
constexpr std::uint32_t crc32(const char* text, std::size_t size) noexcept {
  std::uint32_t state = crc32_init;
  for (std::size_t i = 0; i < size; ++i)
    state = detail::crc32_table[(state ^ static_cast<std::uint8_t>(text[i])) & 0xFFu] ^ (state >> 8);
  return crc32_final(state);
}

static_assert(crc32("123456789", 9) == 0xCBF43926u,
              "CRC-32 must give the IEEE 802.3 check value 0xCBF43926 for \"123456789\".");

namespace detail {
constexpr std::uint8_t crc32_check_bytes[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9', 'a', 'b', 'c', 'd', 'e',
                                              'f', 'g', 'h', 'i', 'j', 'k', 'l', 'm', 'n', 'o', 'p', 'q', 'r', 's',
                                              't', 'u', 'v', 'w', 'x', 'y', 'z'};
}  // namespace detail
static_assert(crc32(detail::crc32_check_bytes, 9) == 0xCBF43926u,
              "CRC-32 over bytes must give the IEEE 802.3 check value 0xCBF43926 for \"123456789\".");
static_assert(crc32(detail::crc32_check_bytes, sizeof detail::crc32_check_bytes) ==
                  crc32_final(detail::crc32_update_bytewise(crc32_init, detail::crc32_check_bytes,
                                                            sizeof detail::crc32_check_bytes)),
              "The sliced CRC-32 (RIDGELINE_CRC32_SLICES) must equal the one-table CRC-32.");
}  // namespace ridgeline

#endif  // RIDGELINE_CORE_CRC32_HPP
