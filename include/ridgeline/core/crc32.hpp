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

// RIDGELINE_DETAIL_CRC32_CLMUL: 1 when long runs may take the carry-less multiplication path
// (x86-64 PCLMULQDQ, chosen at run time by cpuid: GCC or Clang, RIDGELINE_ENABLE_SIMD and
// RIDGELINE_ENABLE_DISPATCH). It gives the same CRC as the tables.
#if RIDGELINE_ENABLE_SIMD && RIDGELINE_ENABLE_DISPATCH && defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && \
    defined(__SSE2__)
#define RIDGELINE_DETAIL_CRC32_CLMUL 1
#include <emmintrin.h>
#include <wmmintrin.h>
#else
#define RIDGELINE_DETAIL_CRC32_CLMUL 0
#endif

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

namespace detail {
#if RIDGELINE_DETAIL_CRC32_CLMUL
/// The CRC over data[0, size), size >= 64 and a multiple of 16, by folding 128-bit lanes with
/// carry-less products and a Barrett reduction at the end (Gopal et al., "Fast CRC Computation
/// for Generic Polynomials Using PCLMULQDQ Instruction", Intel 2009; the constants are those of
/// the reflected polynomial 0xEDB88320 given there: x^(4*128+32), x^(4*128-32), x^(128+32),
/// x^(128-32), x^64 mod P, and P and its Barrett constant).
// x's two halves multiplied by k's (its 128 bits moved on by the distance k stands for), plus next.
__attribute__((target("pclmul,sse2"))) inline __m128i crc32_clmul_fold(__m128i x, __m128i k, __m128i next) noexcept {
  return _mm_xor_si128(_mm_xor_si128(_mm_clmulepi64_si128(x, k, 0x00), _mm_clmulepi64_si128(x, k, 0x11)), next);
}
__attribute__((target("pclmul,sse2"))) inline std::uint32_t crc32_update_clmul(std::uint32_t state,
                                                                              const std::uint8_t* data,
                                                                              std::size_t size) noexcept {
  const __m128i k1k2 = _mm_set_epi64x(0x01c6e41596, 0x0154442bd4);
  const __m128i k3k4 = _mm_set_epi64x(0x00ccaa009e, 0x01751997d0);
  const __m128i k5k0 = _mm_set_epi64x(0, 0x0163cd6124);
  const __m128i poly = _mm_set_epi64x(0x01f7011641, 0x01db710641);
  const auto load = [](const std::uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); };
  __m128i x1 = _mm_xor_si128(load(data), _mm_cvtsi32_si128(static_cast<int>(state)));
  __m128i x2 = load(data + 16), x3 = load(data + 32), x4 = load(data + 48);
  data += 64;
  size -= 64;
  for (; size >= 64; data += 64, size -= 64) {  // four lanes, 64 bytes a step
    x1 = crc32_clmul_fold(x1, k1k2, load(data));
    x2 = crc32_clmul_fold(x2, k1k2, load(data + 16));
    x3 = crc32_clmul_fold(x3, k1k2, load(data + 32));
    x4 = crc32_clmul_fold(x4, k1k2, load(data + 48));
  }
  x1 = crc32_clmul_fold(x1, k3k4, x2);  // the four lanes into one
  x1 = crc32_clmul_fold(x1, k3k4, x3);
  x1 = crc32_clmul_fold(x1, k3k4, x4);
  for (; size >= 16; data += 16, size -= 16) x1 = crc32_clmul_fold(x1, k3k4, load(data));
  // 128 -> 64 bits, then 64 -> 32 by Barrett reduction.
  const __m128i low32 = _mm_setr_epi32(-1, 0, -1, 0);
  __m128i x = _mm_xor_si128(_mm_srli_si128(x1, 8), _mm_clmulepi64_si128(x1, k3k4, 0x10));
  x = _mm_xor_si128(_mm_srli_si128(x, 4), _mm_clmulepi64_si128(_mm_and_si128(x, low32), k5k0, 0x00));
  __m128i t = _mm_clmulepi64_si128(_mm_and_si128(x, low32), poly, 0x10);
  t = _mm_clmulepi64_si128(_mm_and_si128(t, low32), poly, 0x00);
  x = _mm_xor_si128(x, t);
  return static_cast<std::uint32_t>(_mm_cvtsi128_si32(_mm_srli_si128(x, 4)));
}
/// Whether this CPU has PCLMULQDQ (asked once).
inline bool crc32_clmul_available() noexcept {
  static const bool available = __builtin_cpu_supports("pclmul") != 0;
  return available;
}
#endif

/// crc32_update at run time: runs of 64 bytes and more by carry-less multiplication where the
/// CPU has it (RIDGELINE_DETAIL_CRC32_CLMUL), the rest by the tables. Not a constant expression.
inline std::uint32_t crc32_update_fast(std::uint32_t state, const std::uint8_t* data, std::size_t size) noexcept {
#if RIDGELINE_DETAIL_CRC32_CLMUL
  if (size >= 64 && crc32_clmul_available()) {
    const std::size_t folded = size & ~std::size_t{15};
    state = crc32_update_clmul(state, data, folded);
    data += folded;
    size -= folded;
  }
#endif
  return crc32_update(state, data, size);
}
}  // namespace detail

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
