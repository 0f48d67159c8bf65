// ridgeline: all candidate regions of one line (equation 7) with their centres (equations 8, 9).
#ifndef RIDGELINE_EXTRACT_CANDIDATE_FINDER_HPP
#define RIDGELINE_EXTRACT_CANDIDATE_FINDER_HPP

#include <cstdint>

#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/extract/candidate.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/density_weight.hpp"

namespace ridgeline {

/// What the candidate search of one line dropped, counted.
struct candidate_counts {
  std::uint32_t regions_too_wide = 0;  ///< regions wider than max_region_width_px (eq. 14, w > 20)
  std::uint32_t regions_flat = 0;      ///< regions with no weight above their edges
  std::uint32_t dropped_full = 0;      ///< regions lost because the candidate buffer was full

  constexpr void add(const candidate_counts& o) noexcept {
    regions_too_wide += o.regions_too_wide;
    regions_flat += o.regions_flat;
    dropped_full += o.dropped_full;
  }
};

namespace detail {

/// Keeps the buffer in x order; when full, the dimmest candidate makes room for a brighter one
/// (so that noise cannot push the stripe out) and one drop is counted either way.
inline void insert_candidate(vector_ref<candidate>& out, const candidate& c,
                             candidate_counts& counts) noexcept {
  if (out.full()) {
    ++counts.dropped_full;
    std::size_t weakest = 0;
    for (std::size_t i = 1; i < out.size(); ++i)
      if (out[i].peak_dn < out[weakest].peak_dn) weakest = i;
    if (out.size() == 0 || out[weakest].peak_dn >= c.peak_dn) return;
    for (std::size_t i = weakest; i + 1 < out.size(); ++i) out[i] = out[i + 1];
    out.pop_back();
  }
  out.unchecked_push_back(c);
  // Regions arrive in x order except after a replacement: restore order by one insertion step.
  for (std::size_t i = out.size() - 1; i > 0 && out[i].x < out[i - 1].x; --i) {
    const candidate t = out[i];
    out[i] = out[i - 1];
    out[i - 1] = t;
  }
}

/// The centre of region [b, d] of `line` as the configuration asks: the centre of gravity
/// (equation 8) over the brightest pixel +- centroid_half_window_px when that is > 0 (the
/// first of equal brightest pixels), else over the whole region. Both the line extractor and
/// the column stream centre their regions here. False: nothing above the region's floor.
template <typename Pixel>
constexpr bool region_centre(const Pixel* line, std::int32_t size_px, std::int32_t b, std::int32_t d,
                             const extractor_config& cfg, density_weight<Pixel> weight, std::uint32_t saturation_dn,
                             subpixel& out, std::uint32_t* peak) noexcept {
  std::int32_t cb = b, cd = d;
  if (cfg.centroid_half_window_px > 0) {
    std::int32_t p = b;
    for (std::int32_t x = b + 1; x <= d; ++x)
      if (line[x] > line[p]) p = x;
    cb = p - cfg.centroid_half_window_px > b ? p - cfg.centroid_half_window_px : b;
    cd = p + cfg.centroid_half_window_px < d ? p + cfg.centroid_half_window_px : d;
  }
  return region_centroid(line, size_px, cb, cd, weight, saturation_dn, out, peak);
}

template <typename Pixel>
struct region_builder {
  enum class phase : std::uint8_t { idle, rising, falling };

  const Pixel* line;
  std::int32_t size_px;
  const extractor_config& cfg;  // the widest region, and how regions are centred (region_centre)
  std::uint32_t saturation_dn;
  density_weight<Pixel> weight;
  vector_ref<candidate>& out;
  candidate_counts& counts;
  phase state = phase::idle;
  std::int32_t b = 0;
  std::int32_t d = 0;

  void emit() noexcept {
    state = phase::idle;
    const std::int32_t width = d - b + 1;
    if (width > cfg.max_region_width_px) {
      ++counts.regions_too_wide;
      return;
    }
    candidate c{};
    std::uint32_t peak = 0;
    if (!region_centre(line, size_px, b, d, cfg, weight, saturation_dn, c.x, &peak)) {
      ++counts.regions_flat;
      return;
    }
    c.first_px = b;
    c.width_px = static_cast<std::uint16_t>(width);
    c.peak_dn = static_cast<std::uint16_t>(peak);
    insert_candidate(out, c, counts);
  }
  // I_b - I_a >= K at a = x - 1, b = x.
  void rising(std::int32_t x) noexcept {
    if (state == phase::falling) emit();
    if (state == phase::idle) {
      b = x;
      state = phase::rising;
    } else if (x - b >= cfg.max_region_width_px) {
      b = x;  // a rise that never fell within the widest region: start again here
    }
  }
  // I_d - I_e >= K at d = x - 1, e = x.
  void falling(std::int32_t x) noexcept {
    if (state == phase::rising) {
      d = x - 1;
      state = phase::falling;
    } else if (state == phase::falling) {
      if (x - 1 - b < cfg.max_region_width_px) {
        d = x - 1;  // the fall goes on
      } else {
        emit();  // a late fall belongs to no rise
      }
    }
  }
  void finish() noexcept {
    if (state == phase::falling) emit();
    state = phase::idle;
  }
};

}  // namespace detail

/// Finds the candidate regions of one line and appends their centres to `out` in x order
/// (`out` is cleared first; its overflow_count() is not used: drops are in `counts`).
///
/// The mean filter of width w = cfg.mean_filter_width_px is applied implicitly: the step between
/// neighbouring w-wide box means is (I[x+h] - I[x-1-h]) / w, so equation 7's test becomes
/// I[x+h] - I[x-1-h] >= K*w on raw pixels, exact in integers and with no filtered copy of the
/// line. Region bounds are in the filtered line's coordinates; the centroid reads raw pixels
/// (a box filter adds nothing to a linear centre of gravity and would blur the peak that
/// equation 9 emphasises).
///
/// `saturation_dn` is the level at which pixels count as clipped (see centroid.hpp).
/// `gradient_threshold_dn` is K (the automatic threshold's value, or cfg.gradient_threshold_dn
/// as the overload without it passes), >= 1.
/// Preconditions: validate(cfg) == ok, `line` holds `size_px` pixels.
template <typename Pixel>
inline void find_candidates(const Pixel* line, std::int32_t size_px, const extractor_config& cfg,
                            std::int32_t gradient_threshold_dn, density_weight<Pixel> weight,
                            std::uint32_t saturation_dn, vector_ref<candidate>& out,
                            candidate_counts& counts) noexcept {
  out.clear();
  const std::int32_t w = cfg.mean_filter_width_px;
  const std::int32_t h = w / 2;
  const std::int32_t kw = gradient_threshold_dn * w;
  // Samples x = h + 1 ... size_px - 1 - h compare box sums that lie wholly inside the line.
  const std::int32_t count = size_px - w;
  if (count <= 0) return;
  if (kw > static_cast<std::int32_t>((1u << (8 * sizeof(Pixel))) - 1u)) return;  // no step that large

  detail::region_builder<Pixel> rb{line, size_px, cfg, saturation_dn, weight, out, counts};
  const Pixel* hi = line + w;  // hi[j] = I[x + h] for x = h + 1 + j
  const Pixel* lo = line;      // lo[j] = I[x - 1 - h]
  const std::int32_t x0 = h + 1;
  // Events in x order: rising and falling bits of a block are disjoint.
  auto decode = [&](std::int32_t j_base, detail::event_masks m) noexcept {
    std::uint32_t bits = m.rising | m.falling;
    while (bits != 0) {
      const int k = __builtin_ctz(bits);
      bits &= bits - 1;
      const std::int32_t x = x0 + j_base + k;
      if ((m.rising >> k) & 1u) rb.rising(x);
      else rb.falling(x);
    }
  };
  std::int32_t j = 0;
  for (; j + 2 * detail::event_block_px <= count; j += 2 * detail::event_block_px) {
    if (!detail::pair_has_event(hi + j, lo + j, kw)) continue;  // most of a line: background
    for (int half = 0; half < 2; ++half) {
      const std::int32_t jb = j + half * detail::event_block_px;
      const detail::event_masks m = detail::block_events(hi + jb, lo + jb, kw);
      if (m.any()) decode(jb, m);
    }
  }
  for (; j + detail::event_block_px <= count; j += detail::event_block_px) {
    const detail::event_masks m = detail::block_events(hi + j, lo + j, kw);
    if (m.any()) decode(j, m);
  }
  if (j < count) {  // the tail: a last block that overlaps the one before, already-seen bits masked off
    const std::int32_t back = count >= detail::event_block_px ? count - detail::event_block_px : 0;
    if (count >= detail::event_block_px) {
      detail::event_masks m = detail::block_events(hi + back, lo + back, kw);
      const std::uint32_t fresh = ~((1u << (j - back)) - 1u);
      m.rising &= fresh;
      m.falling &= fresh;
      if (m.any()) decode(back, m);
    } else {
      decode(0, detail::block_events_scalar_n(hi, lo, kw, count));  // a line shorter than a block
    }
  }
  rb.finish();
}

/// find_candidates with K = cfg.gradient_threshold_dn (threshold_mode::fixed).
template <typename Pixel>
inline void find_candidates(const Pixel* line, std::int32_t size_px, const extractor_config& cfg,
                            density_weight<Pixel> weight, std::uint32_t saturation_dn,
                            vector_ref<candidate>& out, candidate_counts& counts) noexcept {
  find_candidates(line, size_px, cfg, cfg.gradient_threshold_dn, weight, saturation_dn, out, counts);
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_CANDIDATE_FINDER_HPP
