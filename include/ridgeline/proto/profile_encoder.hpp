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

/// The count nearest to v_um (halves away from the offset), clamped to -32767 .. 32767.
constexpr std::int16_t to_counts(std::int64_t v_um, const count_scale& s) noexcept {
  const std::int64_t d = v_um - s.offset_um;
  const std::int64_t c = d >= 0 ? (d + s.scale_um / 2) / s.scale_um : -((-d + s.scale_um / 2) / s.scale_um);
  return static_cast<std::int16_t>(c < -32767 ? -32767 : (c > 32767 ? 32767 : c));
}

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
  std::int64_t zlo = INT64_MAX, zhi = INT64_MIN, xlo = INT64_MAX, xhi = INT64_MIN;
  for (std::size_t i = 0; i < count; ++i) {
    if (points[i].z_um == invalid_z_um) continue;
    zlo = points[i].z_um < zlo ? points[i].z_um : zlo;
    zhi = points[i].z_um > zhi ? points[i].z_um : zhi;
    xlo = points[i].x_um < xlo ? points[i].x_um : xlo;
    xhi = points[i].x_um > xhi ? points[i].x_um : xhi;
  }
  const count_scale zs = choose_count_scale(zlo, zhi);
  const count_scale xs = choose_count_scale(xlo, xhi);
  if (!detail::fits_header(zs) || !detail::fits_header(xs)) return status::too_large;
  for (std::size_t i = 0; i < count; ++i) {
    if (points[i].z_um == invalid_z_um) {
      scratch[i] = profile_point{invalid_point_counts, 0};
    } else {
      scratch[i].z_counts = to_counts(points[i].z_um, zs);
      scratch[i].x_counts = to_counts(points[i].x_um, xs);
    }
  }
  if (sent != nullptr) {
    for (std::size_t i = 0; i < count; ++i) {
      const bool valid = scratch[i].z_counts != invalid_point_counts;
      sent[i].x_um = static_cast<std::int32_t>(xs.offset_um + static_cast<std::int64_t>(scratch[i].x_counts) * xs.scale_um);
      sent[i].z_um = valid ? static_cast<std::int32_t>(zs.offset_um + static_cast<std::int64_t>(scratch[i].z_counts) * zs.scale_um)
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
