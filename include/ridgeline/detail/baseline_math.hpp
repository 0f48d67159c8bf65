// ridgeline: small integer helpers for the baseline extractors (Steger): an integer square root,
// a 64 x 64 / 64 multiply-divide with a 128-bit intermediate, and a fixed-point exp(-u).
// Not public API. Everything is constexpr integer arithmetic, so it runs on cores without an FPU
// and can be checked with static_assert.
#ifndef RIDGELINE_DETAIL_BASELINE_MATH_HPP
#define RIDGELINE_DETAIL_BASELINE_MATH_HPP

#include <cstdint>

namespace ridgeline {
namespace detail {

/// floor(sqrt(v)) for any 64-bit unsigned v, by the bit-by-bit method (no division, no
/// multiplication): 32 iterations of shifts, adds and compares.
constexpr std::uint32_t isqrt_u64(std::uint64_t v) noexcept {
  std::uint64_t root = 0;
  std::uint64_t bit = std::uint64_t{1} << 62;
  while (bit > v) bit >>= 2;
  while (bit != 0) {
    if (v >= root + bit) {
      v -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
    bit >>= 2;
  }
  return static_cast<std::uint32_t>(root);
}

/// round(a * b / c) for c > 0, with the product held exactly in 128 bits (two 64-bit words).
/// The caller guarantees that the quotient fits in 64 bits. Used at configuration time only:
/// the division is a 128-step shift-subtract loop.
constexpr std::uint64_t mul_div_round_u64(std::uint64_t a, std::uint64_t b, std::uint64_t c) noexcept {
  // 128-bit product from 32-bit halves.
  const std::uint64_t a_lo = a & 0xFFFFFFFFu, a_hi = a >> 32;
  const std::uint64_t b_lo = b & 0xFFFFFFFFu, b_hi = b >> 32;
  const std::uint64_t ll = a_lo * b_lo, lh = a_lo * b_hi, hl = a_hi * b_lo, hh = a_hi * b_hi;
  const std::uint64_t mid = (ll >> 32) + (lh & 0xFFFFFFFFu) + (hl & 0xFFFFFFFFu);
  std::uint64_t lo = (ll & 0xFFFFFFFFu) | (mid << 32);
  std::uint64_t hi = hh + (lh >> 32) + (hl >> 32) + (mid >> 32);
  // + c/2 for rounding.
  const std::uint64_t half = c / 2u;
  const std::uint64_t lo2 = lo + half;
  hi += (lo2 < lo) ? 1u : 0u;
  lo = lo2;
  // Long division of (hi:lo) by c, one bit at a time; rem < c always.
  std::uint64_t rem = 0, quo = 0;
  for (int i = 127; i >= 0; --i) {
    const std::uint64_t bit = i >= 64 ? (hi >> (i - 64)) & 1u : (lo >> i) & 1u;
    const bool carry = (rem >> 63) != 0;  // rem * 2 would overflow: it is then certainly >= c
    rem = (rem << 1) | bit;
    if (carry || rem >= c) {
      rem -= c;
      if (i < 64) quo |= std::uint64_t{1} << i;
    }
  }
  return quo;
}

/// The signed form of mul_div_round_u64: round(a * b / c), halves away from zero, c > 0.
constexpr std::int64_t mul_div_round_i64(std::int64_t a, std::uint64_t b, std::uint64_t c) noexcept {
  const bool negative = a < 0;
  const std::uint64_t mag = negative ? std::uint64_t{0} - static_cast<std::uint64_t>(a)
                                     : static_cast<std::uint64_t>(a);
  const std::uint64_t q = mul_div_round_u64(mag, b, c);
  return negative ? -static_cast<std::int64_t>(q) : static_cast<std::int64_t>(q);
}

/// round(num / den) for den > 0, halves away from zero, in 64 bits.
constexpr std::int64_t div_round_i64(std::int64_t num, std::int64_t den) noexcept {
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

/// exp(-u) in Q30 (2^30 = 1.0) for u >= 0 given in Q30. Range reduction u = k ln2 + r with
/// r in [0, ln2), exp(-r) by a degree-13 Taylor polynomial (truncation error < 1e-13), then a
/// shift by k. Absolute error about 1e-8 (a few units of 2^-30). Configuration-time use only.
constexpr std::uint32_t exp_neg_q30(std::uint64_t u_q30) noexcept {
  constexpr std::uint64_t ln2_q30 = 744261118u;  // round(ln 2 * 2^30)
  constexpr std::int64_t one_q30 = std::int64_t{1} << 30;
  const std::uint64_t k = u_q30 / ln2_q30;
  if (k >= 40) return 0;  // exp(-27.7) < 2^-31: below one unit
  const std::int64_t r = static_cast<std::int64_t>(u_q30 - k * ln2_q30);
  // Horner: p = 1 - r/1 (1 - r/2 (1 - r/3 (...))).
  std::int64_t p = one_q30;
  for (std::int64_t n = 13; n >= 1; --n) p = one_q30 - div_round_i64((r * p) >> 30, n);
  const std::int64_t rounded = k == 0 ? p : (p + (std::int64_t{1} << (k - 1))) >> k;
  return static_cast<std::uint32_t>(rounded);
}

}  // namespace detail
}  // namespace ridgeline

#endif  // RIDGELINE_DETAIL_BASELINE_MATH_HPP
