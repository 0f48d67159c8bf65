// ridgeline: a profile in micrometres (x_um, z_um per point, as the measuring chain makes it)
// turned into a profile message (proto/profile.hpp): per-point X and Z as i16 counts with the
// smallest whole-micrometre scale that holds the profile's span, so a span of up to 65530 um
// travels exactly (1 um per count) and a larger one within half its scale; the sender can have
// the points as they travel, to measure exactly what a receiver reads.
#ifndef RIDGELINE_PROTO_PROFILE_ENCODER_HPP
#define RIDGELINE_PROTO_PROFILE_ENCODER_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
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
  return static_cast<std::int16_t>(c < -32767 ? -32767 : (c > 32767 ? 32767 : c));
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
    // Scale 1 would need m = 2^64: q = n then, without the product.
    m_ = s.scale_um > 1 ? ~std::uint64_t{0} / static_cast<std::uint64_t>(s.scale_um) + 1u : 0u;
#endif
  }
  std::int16_t operator()(std::int32_t v_um) const noexcept {
#if defined(__SIZEOF_INT128__)
    __extension__ using u128 = unsigned __int128;
    const std::int64_t d = static_cast<std::int64_t>(v_um) - s_.offset_um;
    const std::uint64_t n = static_cast<std::uint64_t>(d >= 0 ? d : -d) + static_cast<std::uint64_t>(s_.scale_um / 2);
    const auto q = static_cast<std::int64_t>(m_ == 0 ? n : static_cast<std::uint64_t>((static_cast<u128>(n) * m_) >> 64));
    return clamp_counts(d >= 0 ? q : -q);
#else
    return to_counts(v_um, s_);
#endif
  }

 private:
  count_scale s_;
  std::uint64_t m_ = 0;
};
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
  for (std::size_t i = 0; i < count; ++i) {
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
  if (zs.scale_um == 1 && xs.scale_um == 1) {
    const std::int64_t zo = zs.offset_um, xo = xs.offset_um;
    for (std::size_t i = 0; i < count; ++i) {
      const std::int32_t z = points[i].z_um, x = points[i].x_um;
      const bool valid = z != invalid_z_um;
      scratch[i].z_counts = valid ? detail::clamp_counts(z - zo) : invalid_point_counts;
      scratch[i].x_counts = valid ? detail::clamp_counts(x - xo) : std::int16_t{0};
    }
  } else {
    const detail::count_divider zc(zs), xc(xs);
    for (std::size_t i = 0; i < count; ++i) {
      const std::int32_t z = points[i].z_um, x = points[i].x_um;
      if (z == invalid_z_um) {
        scratch[i] = profile_point{invalid_point_counts, 0};
      } else {
        scratch[i].z_counts = zc(z);
        scratch[i].x_counts = xc(x);
      }
    }
  }
  if (sent != nullptr) {
    const std::int64_t zo = zs.offset_um, xo = xs.offset_um, zk = zs.scale_um, xk = xs.scale_um;
    for (std::size_t i = 0; i < count; ++i) {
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
