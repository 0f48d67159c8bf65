// ridgeline: CRC-32 (IEEE 802.3), table driven, usable in constant expressions.
#ifndef RIDGELINE_CORE_CRC32_HPP
#define RIDGELINE_CORE_CRC32_HPP

#include <array>
#include <cstddef>
#include <cstdint>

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
}  // namespace detail

/// Continues a CRC-32 over `size` more bytes. Start with `state = crc32_init` and finish with
/// crc32_final(state); crc32() does all three for one buffer.
inline constexpr std::uint32_t crc32_init = 0xFFFFFFFFu;
constexpr std::uint32_t crc32_update(std::uint32_t state, const std::uint8_t* data,
                                     std::size_t size) noexcept {
  for (std::size_t i = 0; i < size; ++i)
    state = detail::crc32_table[(state ^ data[i]) & 0xFFu] ^ (state >> 8);
  return state;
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

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_CRC32_HPP
