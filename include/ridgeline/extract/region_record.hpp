// ridgeline: what extraction records of the region behind a line's point for a stage after it,
// while the line's pixels are still there: the region's span, the linear-weight moments of the
// span widened by a margin, and (capacity permitting) the widened span's pixels.
//
// The reflection correction (reflection.hpp) works on these records, not on the frame: so any
// extractor that records them can feed it. frame_extractor records the chosen region of each
// line from the frame it holds (extract() with a record array); column_stream_extractor records
// every candidate as its region closes, from its ring of rows, and hands over the chosen ones
// at finish(). Both record the same values for the same frame (a test checks it).
//
// Integer only; no heap. The capacity of the pixel copy is a template parameter: 0 records the
// moments only (enough for reflection_method::moments), region_record_full_samples any region.
#ifndef RIDGELINE_EXTRACT_REGION_RECORD_HPP
#define RIDGELINE_EXTRACT_REGION_RECORD_HPP

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "ridgeline/extract/config.hpp"

namespace ridgeline {

/// The widest margin a record adds on each side of a region, px.
inline constexpr std::int32_t max_region_margin_px = 8;
/// Pixels a record needs to hold the widened span of any region.
inline constexpr std::size_t region_record_full_samples =
    static_cast<std::size_t>(max_region_width_limit_px + 2 * max_region_margin_px);
/// The longest line a record is made on, px (the reflection correction's 64-bit sums are proven
/// for it).
inline constexpr std::int32_t max_record_line_px = 8192;

/// The record of one line's region. `MaxSamples`: pixels of the widened span kept (0: none).
template <std::size_t MaxSamples>
struct region_record {
  static_assert(MaxSamples <= region_record_full_samples,
                "region_record needs at most region_record_full_samples pixels: no span is wider.");
  static constexpr std::size_t max_samples = MaxSamples;

  std::uint16_t first_px = 0;       ///< the candidate region [first_px, first_px + width_px)
  std::uint16_t width_px = 0;       ///< 0: no record (no region chosen, or nothing above its floor)
  std::uint16_t span_first_px = 0;  ///< the widened span's first pixel (first_px - margin, clipped)
  std::uint8_t span_px = 0;         ///< pixels in the widened span
  std::uint8_t margin_px = 0;       ///< the margin it was widened by
  /// The brighter of the pixels just outside the span (the span's own end pixel at a line's
  /// end), DN: the moments' weights are the pixels above it.
  std::uint16_t floor_dn = 0;
  std::uint8_t samples_px = 0;      ///< pixels held in samples: span_px, or 0 when MaxSamples < span_px
  std::int32_t centre_q8 = 0;       ///< linear-weight centre of the span, 1/256 px
  std::int32_t spread_q8 = 0;       ///< linear-weight spread about it, 1/256 px^2
  /// The span's raw pixels, DN: samples[0 .. samples_px); the rest is unspecified (never read,
  /// and not cleared when a record is made again).
  std::uint16_t samples[MaxSamples > 0 ? MaxSamples : 1] = {};

  constexpr bool valid() const noexcept { return width_px != 0; }
};

// clear_record_fields and copy_record below name every field but the pixels: a field added to
// region_record must be added there too.
static_assert(sizeof(region_record<0>) == 24, "region_record's fields changed: update clear_record_fields and copy_record");

namespace detail {
// A record's fields but its pixels, cleared (valid() false): the pixels beyond samples_px are
// never read, so they are not written (a record is 180 B, its fields 20).
template <std::size_t MaxSamples>
constexpr void clear_record_fields(region_record<MaxSamples>& r) noexcept {
  r.first_px = 0;
  r.width_px = 0;
  r.span_first_px = 0;
  r.span_px = 0;
  r.margin_px = 0;
  r.floor_dn = 0;
  r.samples_px = 0;
  r.centre_q8 = 0;
  r.spread_q8 = 0;
}
// Copies a record's fields and its samples_px pixels (not the unused rest of the array).
template <std::size_t MaxSamples>
constexpr void copy_record(const region_record<MaxSamples>& from, region_record<MaxSamples>& to) noexcept {
  to.first_px = from.first_px;
  to.width_px = from.width_px;
  to.span_first_px = from.span_first_px;
  to.span_px = from.span_px;
  to.margin_px = from.margin_px;
  to.floor_dn = from.floor_dn;
  to.samples_px = from.samples_px;
  to.centre_q8 = from.centre_q8;
  to.spread_q8 = from.spread_q8;
  if constexpr (MaxSamples > 0)
    for (std::size_t k = 0; k < from.samples_px; ++k) to.samples[k] = from.samples[k];
}
}  // namespace detail

/// The record type of an extractor that records nothing (column_stream_extractor's default).
struct no_region_record {};

/// True for a region_record<N>.
template <typename T>
struct is_region_record : std::false_type {};
template <std::size_t N>
struct is_region_record<region_record<N>> : std::true_type {};

/// Records region [first_px, first_px + width_px) of a line of `line_size_px` pixels, whose
/// pixel x is at(x), widened by `margin_px` on each side (clipped to the line): the moments
/// measured from the brighter pixel just outside the widened span, as region_centroid measures
/// its weights. False, and `out` cleared (valid() false), for an empty region, one wider than
/// max_region_width_limit_px or outside the line, a line longer than max_record_line_px, a
/// margin outside 0..max_region_margin_px, or nothing above the floor.
template <std::size_t MaxSamples, typename At>
constexpr bool record_region(const At& at, std::int32_t line_size_px, std::int32_t first_px, std::int32_t width_px,
                             std::int32_t margin_px, region_record<MaxSamples>& out) noexcept {
  detail::clear_record_fields(out);
  if (width_px <= 0 || width_px > max_region_width_limit_px || first_px < 0 || first_px + width_px > line_size_px ||
      line_size_px > max_record_line_px || margin_px < 0 || margin_px > max_region_margin_px)
    return false;
  const std::int32_t b = first_px - margin_px < 0 ? 0 : first_px - margin_px;
  const std::int32_t d =
      first_px + width_px - 1 + margin_px >= line_size_px ? line_size_px - 1 : first_px + width_px - 1 + margin_px;
  const std::int32_t left = b > 0 ? static_cast<std::int32_t>(at(b - 1)) : static_cast<std::int32_t>(at(b));
  const std::int32_t right = d + 1 < line_size_px ? static_cast<std::int32_t>(at(d + 1)) : static_cast<std::int32_t>(at(d));
  const std::int32_t floor_dn = left > right ? left : right;
  const std::int32_t n = d - b + 1;
  const bool keep = static_cast<std::size_t>(n) <= MaxSamples;
  // The pixels at or below the floor weigh 0 (taken without a branch: near the floor it would be
  // a coin toss). Plain locals, no lambda over them: the sums stay in registers.
  std::int64_t s0 = 0, s1 = 0, s2 = 0;
  for (std::int32_t k = 0; k < n; ++k) {
    const std::int32_t v = static_cast<std::int32_t>(at(b + k));
    if constexpr (MaxSamples > 0) {
      if (keep) out.samples[k] = static_cast<std::uint16_t>(v);
    }
    const std::int64_t w = v > floor_dn ? v - floor_dn : 0;
    const std::int64_t wk = w * k;
    s0 += w;
    s1 += wk;
    s2 += wk * k;
  }
  if (s0 == 0) return false;  // the fields are still cleared (only pixels were written)
  // Var = s2/s0 - (s1/s0)^2 = (s2 s0 - s1^2) / s0^2; at most 80 pixels (64 + 2 x 8), so
  // s2 < 80^2 * 65535 * 80 < 2^35 and s0 < 2^23: s2 s0 < 2^58.
  out.first_px = static_cast<std::uint16_t>(first_px);
  out.width_px = static_cast<std::uint16_t>(width_px);
  out.span_first_px = static_cast<std::uint16_t>(b);
  out.span_px = static_cast<std::uint8_t>(n);
  out.margin_px = static_cast<std::uint8_t>(margin_px);
  out.floor_dn = static_cast<std::uint16_t>(floor_dn);
  out.samples_px = keep ? static_cast<std::uint8_t>(n) : 0;
  out.centre_q8 = static_cast<std::int32_t>(static_cast<std::int64_t>(b) * 256 + (s1 * 256 + s0 / 2) / s0);
  out.spread_q8 = static_cast<std::int32_t>(((s2 * s0 - s1 * s1) / s0) * 256 / s0);
  return true;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_REGION_RECORD_HPP
