// ridgeline: a profile in micrometres (x_um, z_um per point, as the measuring chain makes it)
// turned into a profile message (proto/profile.hpp): per-point X and Z as i16 counts with the
// smallest whole-micrometre scale that holds the profile's span, so a span of up to 65530 um
// travels exactly (1 um per count) and a larger one within half its scale; the sender can have
// the points as they travel, to measure exactly what a receiver reads.
#ifndef RIDGELINE_PROTO_PROFILE_ENCODER_HPP
#define RIDGELINE_PROTO_PROFILE_ENCODER_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/detail/simd.hpp"
#include "ridgeline/proto/profile.hpp"

namespace ridgeline {
namespace proto {

/// value_um = offset_um + counts * scale_um.
struct count_scale {
  std::int64_t offset_um = 0;
  std::int64_t scale_um = 1;  ///< >= 1
};

/// Offset and scale so that every value of [lo_um, hi_um] fits an i16 count (-32767 .. 32767;
/// -32768 is the invalid point): scale 1 um for a span up to 65530 um. lo > hi (no values):
/// offset 0, scale 1.
constexpr count_scale choose_count_scale(std::int64_t lo_um, std::int64_t hi_um) noexcept {
  if (lo_um > hi_um) return {};
  count_scale s;
  s.offset_um = lo_um + (hi_um - lo_um) / 2;
  const std::int64_t half = hi_um - s.offset_um + 1;
  s.scale_um = (half + 32765) / 32766;
  if (s.scale_um < 1) s.scale_um = 1;
  return s;
}

namespace detail {
constexpr std::int16_t clamp_counts(std::int64_t c) noexcept {
  const std::int64_t lo = c < -32767 ? -32767 : c;
  return static_cast<std::int16_t>(lo > 32767 ? 32767 : lo);
}
}  // namespace detail

/// The count nearest to v_um (halves away from the offset), clamped to -32767 .. 32767.
constexpr std::int16_t to_counts(std::int64_t v_um, const count_scale& s) noexcept {
  const std::int64_t d = v_um - s.offset_um;
  const std::int64_t c = d >= 0 ? (d + s.scale_um / 2) / s.scale_um : -((-d + s.scale_um / 2) / s.scale_um);
  return detail::clamp_counts(c);
}

namespace detail {
/// to_counts for the 32-bit values of a profile, with the division by the scale (the same for
/// every point) done as a multiplication where the compiler has 64 x 64 -> 128-bit products:
/// q = (n * m) >> 64 with m = floor((2^64 - 1) / scale) + 1 is exactly floor(n / scale) for
/// every n < 2^33 and 2 <= scale < 2^30 (the error n (m - 2^64 / scale) / 2^64 < 2^-31 stays below
/// 1 / scale). Here n = |v - offset| + scale / 2 < 2^32 + 2^22 (|offset| <= 2^22 by
/// fits_header) and scale <= 4294967 < 2^23 (fits_header), so the counts equal to_counts'.
class count_divider {
 public:
  explicit count_divider(const count_scale& s) noexcept : s_(s) {
#if defined(__SIZEOF_INT128__)
    RIDGELINE_ASSERT(s.scale_um >= 2);  // scale 1 would need m = 2^64: unit_counter
    m_ = ~std::uint64_t{0} / static_cast<std::uint64_t>(s.scale_um) + 1u;
#endif
  }
  std::int16_t operator()(std::int32_t v_um) const noexcept {
#if defined(__SIZEOF_INT128__)
    __extension__ using u128 = unsigned __int128;
    // Without branches on the sign (a profile's Z scatters around the offset): |d| and the
    // quotient's sign by the sign mask.
    const std::int64_t d = static_cast<std::int64_t>(v_um) - s_.offset_um;
    const std::uint64_t sign = static_cast<std::uint64_t>(0) - static_cast<std::uint64_t>(d < 0);
    const std::uint64_t n = ((static_cast<std::uint64_t>(d) ^ sign) - sign) + static_cast<std::uint64_t>(s_.scale_um / 2);
    const auto q = static_cast<std::uint64_t>((static_cast<u128>(n) * m_) >> 64);
    return clamp_counts(static_cast<std::int64_t>((q ^ sign) - sign));
#else
    return to_counts(v_um, s_);
#endif
  }

 private:
  count_scale s_;
  std::uint64_t m_ = 0;
};

/// to_counts at a scale of 1 um: the clamped difference.
struct unit_counter {
  std::int64_t offset_um;
  std::int16_t operator()(std::int32_t v_um) const noexcept { return clamp_counts(v_um - offset_um); }
};

#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
// SSE2: the spans and counts of a profile, 4 points at a time, over blocks of the points' X and
// Z gathered into arrays (PointUm is any type with x_um and z_um). Exactly the scalar results.
inline constexpr std::size_t simd_block_points = 64;
/// Whether PointUm is two int32, x_um then z_um (profile_point_um's layout), for the shuffles
/// of gather_block and store_sent.
template <typename PointUm>
constexpr bool sent_layout() noexcept {
  return sizeof(PointUm) == 8 && offsetof(PointUm, x_um) == 0 && offsetof(PointUm, z_um) == 4;
}
/// n (a multiple of 4) points' Z and X into z[0, n), x[0, n).
template <typename PointUm>
void gather_block(const PointUm* points, std::size_t n, std::int32_t* z, std::int32_t* x) noexcept {
  if (sent_layout<PointUm>()) {
    // Four points are two vectors x0 z0 x1 z1, x2 z2 x3 z3: two shuffles and two unpacks.
    for (std::size_t i = 0; i < n; i += 4) {
      const __m128i* p = reinterpret_cast<const __m128i*>(points + i);
      const __m128i a = _mm_shuffle_epi32(_mm_loadu_si128(p), _MM_SHUFFLE(3, 1, 2, 0));      // x0 x1 z0 z1
      const __m128i b = _mm_shuffle_epi32(_mm_loadu_si128(p + 1), _MM_SHUFFLE(3, 1, 2, 0));  // x2 x3 z2 z3
      _mm_store_si128(reinterpret_cast<__m128i*>(x + i), _mm_unpacklo_epi64(a, b));
      _mm_store_si128(reinterpret_cast<__m128i*>(z + i), _mm_unpackhi_epi64(a, b));
    }
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    z[i] = points[i].z_um;
    x[i] = points[i].x_um;
  }
}
inline __m128i min_epi32_sse2(__m128i a, __m128i b) noexcept {
  const __m128i gt = _mm_cmpgt_epi32(a, b);
  return _mm_or_si128(_mm_and_si128(gt, b), _mm_andnot_si128(gt, a));
}
inline __m128i max_epi32_sse2(__m128i a, __m128i b) noexcept {
  const __m128i gt = _mm_cmpgt_epi32(a, b);
  return _mm_or_si128(_mm_and_si128(gt, a), _mm_andnot_si128(gt, b));
}
inline std::int32_t hmin_epi32_sse2(__m128i v) noexcept {
  v = min_epi32_sse2(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(1, 0, 3, 2)));
  v = min_epi32_sse2(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(v);
}
inline std::int32_t hmax_epi32_sse2(__m128i v) noexcept {
  v = max_epi32_sse2(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(1, 0, 3, 2)));
  v = max_epi32_sse2(v, _mm_shuffle_epi32(v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_cvtsi128_si32(v);
}

/// The Z and X spans (zlo, zhi, xlo, xhi) of points[0, m), m = count rounded down to 4, into
/// span; returns m. Masked: the invalid points (z == invalid_z_um) left out. Not masked: all
/// points taken, any_invalid set when there was an invalid one (the spans are then wrong).
template <bool Masked, typename PointUm>
std::size_t span_sse2(const PointUm* points, std::size_t count, std::int32_t invalid_z_um, std::int32_t (&span)[4],
                      bool& any_invalid) noexcept {
  const __m128i invalid = _mm_set1_epi32(invalid_z_um), high = _mm_set1_epi32(INT32_MAX), low = _mm_set1_epi32(INT32_MIN);
  __m128i vzlo = high, vzhi = low, vxlo = high, vxhi = low, seen = _mm_setzero_si128();
  alignas(16) std::int32_t zb[simd_block_points], xb[simd_block_points];
  std::size_t first = 0;
  for (; count - first >= 4; first += simd_block_points) {
    const std::size_t rest = count - first;
    const std::size_t m = (rest < simd_block_points ? rest : simd_block_points) & ~std::size_t{3};
    gather_block(points + first, m, zb, xb);
    for (std::size_t k = 0; k < m; k += 4) {
      __m128i z = _mm_load_si128(reinterpret_cast<const __m128i*>(zb + k));
      __m128i x = _mm_load_si128(reinterpret_cast<const __m128i*>(xb + k));
      const __m128i bad = _mm_cmpeq_epi32(z, invalid);
      if (Masked) {
        const __m128i zl = _mm_or_si128(_mm_and_si128(bad, high), _mm_andnot_si128(bad, z));
        const __m128i xl = _mm_or_si128(_mm_and_si128(bad, high), _mm_andnot_si128(bad, x));
        z = _mm_or_si128(_mm_and_si128(bad, low), _mm_andnot_si128(bad, z));
        x = _mm_or_si128(_mm_and_si128(bad, low), _mm_andnot_si128(bad, x));
        vzlo = min_epi32_sse2(vzlo, zl);
        vxlo = min_epi32_sse2(vxlo, xl);
      } else {
        seen = _mm_or_si128(seen, bad);
        vzlo = min_epi32_sse2(vzlo, z);
        vxlo = min_epi32_sse2(vxlo, x);
      }
      vzhi = max_epi32_sse2(vzhi, z);
      vxhi = max_epi32_sse2(vxhi, x);
    }
    if (m < simd_block_points) {
      first += m;
      break;
    }
  }
  span[0] = hmin_epi32_sse2(vzlo);
  span[1] = hmax_epi32_sse2(vzhi);
  span[2] = hmin_epi32_sse2(vxlo);
  span[3] = hmax_epi32_sse2(vxhi);
  if (!Masked) any_invalid = _mm_movemask_epi8(seen) != 0;
  return first;
}

/// A scale of 2^k um, 1 <= k <= 14: |v - offset| of a valid point stays below 32767 x 2^14 <
/// 2^29, and its count is (|d| + 2^(k-1)) >> k with d's sign, in 32-bit lanes.
constexpr int scale_shift(const count_scale& s) noexcept {
  for (int k = 1; k <= 14; ++k)
    if (s.scale_um == (std::int64_t{1} << k)) return k;
  return 0;
}
/// to_counts of 4 values at one scale, in double: d = v - offset and n = |d| + scale / 2 are
/// integers below 2^34, exact in double; t = n * fl(1 / scale) + 2^-30 is within 2^-36 of
/// n / scale + 2^-30 while n / scale < 2^15 (two roundings of relative 2^-53), so that its
/// integer part is floor(n / scale) (the fraction of n / scale is 0 or at least 1 / scale >
/// 2^-23); min(t, 32767) is the clamp (a larger t means a count of at least 32768), and
/// truncating t with the sign of d gives to_counts.
/// At a scale of 1 um the count of a valid point is v - offset itself, in 32 bits: the valid
/// points lie in [lo, hi], the offset too, and the span is at most 65530 um, so that
/// |v - offset| <= 32765 (no clamp); an invalid point's value is dropped by the caller. At a
/// scale of 2^k um (scale_shift) the count is a shift in 32-bit lanes.
struct counts_sse2 {
  __m128d offset, half, inverse;
  __m128i offset32, half32;
  bool unit;
  int shift;  // scale_shift: 0 for the double path
  explicit counts_sse2(const count_scale& s) noexcept
      : offset(_mm_set1_pd(static_cast<double>(s.offset_um))),
        half(_mm_set1_pd(static_cast<double>(s.scale_um / 2))),
        inverse(_mm_set1_pd(1.0 / static_cast<double>(s.scale_um))),
        offset32(_mm_set1_epi32(static_cast<std::int32_t>(s.offset_um))),  // |offset| <= 2147483 um: fits_header
        half32(_mm_set1_epi32(static_cast<std::int32_t>(s.scale_um / 2))),
        unit(s.scale_um == 1),
        shift(scale_shift(s)) {}
  __m128i two(__m128d v) const noexcept {
    const __m128d d = _mm_sub_pd(v, offset);
    const __m128d sign = _mm_and_pd(d, _mm_set1_pd(-0.0));
    const __m128d a = _mm_xor_pd(d, sign);
    __m128d t = _mm_add_pd(_mm_mul_pd(_mm_add_pd(a, half), inverse), _mm_set1_pd(0x1p-30));
    t = _mm_min_pd(t, _mm_set1_pd(32767.0));
    return _mm_cvttpd_epi32(_mm_xor_pd(t, sign));
  }
  __m128i operator()(__m128i v) const noexcept {
    if (unit) return _mm_sub_epi32(v, offset32);
    if (shift != 0) {
      // The lanes of invalid points wrap here; the caller replaces them.
      const __m128i d = _mm_sub_epi32(v, offset32);
      const __m128i sign = _mm_srai_epi32(d, 31);
      const __m128i a = _mm_sub_epi32(_mm_xor_si128(d, sign), sign);
      const __m128i c = _mm_srl_epi32(_mm_add_epi32(a, half32), _mm_cvtsi32_si128(shift));
      return _mm_sub_epi32(_mm_xor_si128(c, sign), sign);
    }
    const __m128i lo = two(_mm_cvtepi32_pd(v));
    const __m128i hi = two(_mm_cvtepi32_pd(_mm_shuffle_epi32(v, _MM_SHUFFLE(1, 0, 3, 2))));
    return _mm_unpacklo_epi64(lo, hi);
  }
};
static_assert(sizeof(profile_point) == 4, "profile_point is two int16: z_counts, then x_counts.");

/// Whether offset + c x scale is an int32 for every count c (|c| <= 32767).
constexpr bool sent_fits_int32(const count_scale& s) noexcept {
  const std::int64_t off = s.offset_um < 0 ? -s.offset_um : s.offset_um;
  return off + 32767 * s.scale_um <= INT32_MAX;
}
/// offset + counts x scale of 4 counts (int32 lanes), in double where the scale is not 1 um:
/// the values are integers below 2^31 (sent_fits_int32), exact in double and in the conversion.
struct sent_sse2 {
  __m128d offset, scale;
  __m128i offset32;
  bool unit;
  int shift;  // scale_shift: 2^shift um (counts shifted), 0 for the double path
  explicit sent_sse2(const count_scale& s) noexcept
      : offset(_mm_set1_pd(static_cast<double>(s.offset_um))),
        scale(_mm_set1_pd(static_cast<double>(s.scale_um))),
        offset32(_mm_set1_epi32(static_cast<std::int32_t>(s.offset_um))),
        unit(s.scale_um == 1),
        shift(scale_shift(s)) {}
  __m128i operator()(__m128i c) const noexcept {
    if (unit) return _mm_add_epi32(c, offset32);
    if (shift != 0) return _mm_add_epi32(_mm_sll_epi32(c, _mm_cvtsi32_si128(shift)), offset32);
    const __m128i lo = _mm_cvttpd_epi32(_mm_add_pd(offset, _mm_mul_pd(_mm_cvtepi32_pd(c), scale)));
    const __m128i hi = _mm_cvttpd_epi32(
        _mm_add_pd(offset, _mm_mul_pd(_mm_cvtepi32_pd(_mm_shuffle_epi32(c, _MM_SHUFFLE(1, 0, 3, 2))), scale)));
    return _mm_unpacklo_epi64(lo, hi);
  }
};
/// Four points (x_um, z_um) from lanes of X and Z, for a PointUm that is two int32 (sent_layout).
template <typename PointUm>
void store_sent(PointUm* out, __m128i x, __m128i z) noexcept {
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm_unpacklo_epi32(x, z));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out) + 1, _mm_unpackhi_epi32(x, z));
}
#endif

/// The counts of points[0, count) (invalid_z_um: the invalid point), Z and X by the counters.
template <typename PointUm, typename ZCounter, typename XCounter>
void make_counts(const PointUm* points, std::size_t count, std::int32_t invalid_z_um, const ZCounter& zc,
                 const XCounter& xc, profile_point* scratch) noexcept {
  for (std::size_t i = 0; i < count; ++i) {
    const std::int32_t z = points[i].z_um, x = points[i].x_um;
    const bool valid = z != invalid_z_um;
    profile_point c;
    c.z_counts = valid ? zc(z) : invalid_point_counts;
    c.x_counts = valid ? xc(x) : std::int16_t{0};
    scratch[i] = c;
  }
}
}  // namespace detail

namespace detail {
/// Whether a count scale fits a profile header: the offset as i32 nm (+-2147 mm), the scale as
/// u32 nm. A scale that does not fit is refused (too_large), never clamped: a clamped offset
/// would send every point wrong.
constexpr bool fits_header(const count_scale& s) noexcept {
  return s.offset_um * 1000 >= INT32_MIN && s.offset_um * 1000 <= INT32_MAX &&
         s.scale_um * 1000 <= static_cast<std::int64_t>(UINT32_MAX);
}
}  // namespace detail

/// Encodes points[0, count) (any type with int32 x_um and z_um; z_um == invalid_z_um: no
/// point) as a profile frame with per-point X into out[0, capacity), using scratch[0,
/// scratch_capacity) for the counts. From `h` the sequence, timestamp, encoder count,
/// exposure, dropped-frames count and flags are taken; x_present, the scales, offsets and the
/// point count are set here (the scales from the valid points' spans, choose_count_scale).
/// `sent`, when not null, receives points[0, count) as a receiver reads them back (each value
/// offset + counts x scale; an invalid point keeps invalid_z_um and gets X = the X offset), so
/// that a sender can measure exactly what it sends; it is written once the counts are made,
/// also when the frame then does not fit. It may be `points` itself.
/// Returns the bytes written; too_large when count > scratch_capacity or the profile's point
/// limit, or when the X or Z offset (the middle of the points' span) is beyond +-2147 mm
/// (detail::fits_header); otherwise as encode_profile (invalid_argument, buffer_full).
template <typename PointUm>
[[nodiscard]] result<std::size_t> encode_profile_um(profile_header h, const PointUm* points, std::size_t count,
                                                    std::int32_t invalid_z_um, profile_point* scratch,
                                                    std::size_t scratch_capacity, std::uint8_t* out,
                                                    std::size_t capacity, PointUm* sent = nullptr) noexcept {
  if ((points == nullptr || scratch == nullptr) && count > 0) return status::invalid_argument;
  if (count > scratch_capacity || count > max_profile_points(true)) return status::too_large;
  // The spans in 32 bits (the points' own type): with no valid point lo > hi as before.
  std::int32_t zlo = INT32_MAX, zhi = INT32_MIN, xlo = INT32_MAX, xhi = INT32_MIN;
  std::size_t first = 0;  // the points before it are done by SSE2
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  {
    // Without masking the invalid points first (a mapped profile has none); only when one
    // turns up, again with them masked.
    std::int32_t span[4];
    bool any_invalid = false;
    first = detail::span_sse2<false>(points, count, invalid_z_um, span, any_invalid);
    if (any_invalid) first = detail::span_sse2<true>(points, count, invalid_z_um, span, any_invalid);
    zlo = span[0];
    zhi = span[1];
    xlo = span[2];
    xhi = span[3];
  }
#endif
  for (std::size_t i = first; i < count; ++i) {
    const std::int32_t z = points[i].z_um, x = points[i].x_um;
    if (z == invalid_z_um) continue;
    zlo = z < zlo ? z : zlo;
    zhi = z > zhi ? z : zhi;
    xlo = x < xlo ? x : xlo;
    xhi = x > xhi ? x : xhi;
  }
  const count_scale zs = choose_count_scale(zlo, zhi);
  const count_scale xs = choose_count_scale(xlo, xhi);
  if (!detail::fits_header(zs) || !detail::fits_header(xs)) return status::too_large;
  // A scale of 1 um (any span up to 65530 um) makes to_counts the clamped difference; a coarser
  // one divides by multiplying (detail::count_divider): the same counts without two 64-bit
  // divisions per point.
  first = 0;
  std::size_t sent_done = 0;  // the points whose `sent` the SSE2 loop wrote
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  {
    const detail::counts_sse2 zc(zs), xc(xs);
    // The points as sent, in the same loop, where every value offset + counts x scale is an
    // int32 (then exact in double and through the conversion: the scalar loop below gives the
    // same); a profile whose values could leave int32 takes the scalar loop.
    const bool sent_here = detail::sent_layout<PointUm>() && sent != nullptr && detail::sent_fits_int32(zs) &&
                           detail::sent_fits_int32(xs);
    const detail::sent_sse2 z_sent(zs), x_sent(xs);
    const __m128i invalid = _mm_set1_epi32(invalid_z_um), invalid_counts = _mm_set1_epi32(invalid_point_counts);
    alignas(16) std::int32_t zb[detail::simd_block_points], xb[detail::simd_block_points];
    for (; count - first >= 4;) {
      const std::size_t rest = count - first;
      const std::size_t m = (rest < detail::simd_block_points ? rest : detail::simd_block_points) & ~std::size_t{3};
      detail::gather_block(points + first, m, zb, xb);
      for (std::size_t k = 0; k < m; k += 4) {
        const __m128i z = _mm_load_si128(reinterpret_cast<const __m128i*>(zb + k));
        const __m128i x = _mm_load_si128(reinterpret_cast<const __m128i*>(xb + k));
        const __m128i bad = _mm_cmpeq_epi32(z, invalid);
        const __m128i zq = _mm_or_si128(_mm_andnot_si128(bad, zc(z)), _mm_and_si128(bad, invalid_counts));
        const __m128i xq = _mm_andnot_si128(bad, xc(x));
        const __m128i packed = _mm_packs_epi32(zq, xq);  // z0..z3 x0..x3, all within int16
        _mm_storeu_si128(reinterpret_cast<__m128i*>(scratch + first + k),
                         _mm_unpacklo_epi16(packed, _mm_srli_si128(packed, 8)));
        if (sent_here) {
          // An invalid point keeps invalid_z_um and gets X = the X offset (its X counts are 0).
          const __m128i zv = _mm_or_si128(_mm_andnot_si128(bad, z_sent(zq)), _mm_and_si128(bad, invalid));
          const __m128i xv = x_sent(xq);
          detail::store_sent(sent + first + k, xv, zv);
        }
      }
      first += m;
    }
    if (sent_here) sent_done = first;
  }
#endif
  const detail::unit_counter zu{zs.offset_um}, xu{xs.offset_um};
  const PointUm* rest_points = points + first;
  profile_point* rest_scratch = scratch + first;
  const std::size_t rest = count - first;
  if (zs.scale_um == 1 && xs.scale_um == 1) detail::make_counts(rest_points, rest, invalid_z_um, zu, xu, rest_scratch);
  else if (zs.scale_um == 1) detail::make_counts(rest_points, rest, invalid_z_um, zu, detail::count_divider(xs), rest_scratch);
  else if (xs.scale_um == 1) detail::make_counts(rest_points, rest, invalid_z_um, detail::count_divider(zs), xu, rest_scratch);
  else detail::make_counts(rest_points, rest, invalid_z_um, detail::count_divider(zs), detail::count_divider(xs), rest_scratch);
  if (sent != nullptr) {
    const std::int64_t zo = zs.offset_um, xo = xs.offset_um, zk = zs.scale_um, xk = xs.scale_um;
    for (std::size_t i = sent_done; i < count; ++i) {
      const profile_point c = scratch[i];
      sent[i].x_um = static_cast<std::int32_t>(xo + static_cast<std::int64_t>(c.x_counts) * xk);
      sent[i].z_um = c.z_counts != invalid_point_counts ? static_cast<std::int32_t>(zo + static_cast<std::int64_t>(c.z_counts) * zk)
                                                        : invalid_z_um;
    }
  }
  h.flags = static_cast<std::uint16_t>(h.flags | profile_flags::x_present);
  h.z_scale_nm = static_cast<std::uint32_t>(zs.scale_um * 1000);
  h.z_offset_nm = static_cast<std::int32_t>(zs.offset_um * 1000);
  h.x_scale_nm = static_cast<std::uint32_t>(xs.scale_um * 1000);
  h.x_offset_nm = static_cast<std::int32_t>(xs.offset_um * 1000);
  h.point_count = static_cast<std::uint16_t>(count);
  return encode_profile(h, scratch, count, out, capacity);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_PROFILE_ENCODER_HPP
