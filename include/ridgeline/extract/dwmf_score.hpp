// ridgeline: the dynamic weighted multi-factor score (DWMF-SS, equations 10 to 14) that picks
// one candidate per line, and the simpler spot-selection policies beside it.
#ifndef RIDGELINE_EXTRACT_DWMF_SCORE_HPP
#define RIDGELINE_EXTRACT_DWMF_SCORE_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/extract/candidate.hpp"
#include "ridgeline/extract/config.hpp"

namespace ridgeline {

/// A read-only run of candidates (one line's list).
struct candidate_span {
  const candidate* data = nullptr;
  std::size_t size = 0;
  constexpr const candidate& operator[](std::size_t i) const noexcept { return data[i]; }
};

/// Scores are fixed point: 65536 is 1.0.
constexpr std::uint32_t score_one_q16 = 65536;

/// The partial and final scores of one candidate. Final = alpha*Sc + beta*Si + gamma*Sh with
/// the weights in per-mille, so a final score of 1000 * score_one_q16 means "perfect on all".
struct dwmf_scores {
  std::uint32_t continuity_q16 = 0;  ///< equation 11
  std::uint32_t intensity_q16 = 0;   ///< equation 12
  std::uint32_t history_q16 = 0;     ///< equation 13 (0 when there is no previous point)
  std::uint32_t final_score = 0;     ///< equation 14, 0 for a rejected candidate
};

/// True when equation 14 rejects a candidate: dimmer than min_relative_intensity of the line's
/// brightest candidate, or wider than max_region_width_px.
constexpr bool dwmf_rejected(const candidate& c, std::uint32_t line_max_peak_dn,
                             const extractor_config& cfg) noexcept {
  return std::uint32_t{c.peak_dn} * 1000u <
             static_cast<std::uint32_t>(cfg.min_relative_intensity_permille) * line_max_peak_dn ||
         c.width_px > cfg.max_region_width_px;
}

/// Brightest candidate peak of a line (I_max of equation 12), 0 for an empty line.
constexpr std::uint32_t line_max_peak_dn(candidate_span line) noexcept {
  std::uint32_t m = 0;
  for (std::size_t i = 0; i < line.size; ++i) m = line[i].peak_dn > m ? line[i].peak_dn : m;
  return m;
}

/// Computes equations 10 to 14 for every candidate of `line`.
/// - `neighbours`: the candidate lists of the lines within continuity_radius_lines before and
///   after (lines outside the frame are simply absent).
/// - `previous`: the point chosen on the preceding line (x_prev of equation 13), or nullptr.
/// - `line_size_px`: the line length, R of equation 13 when cfg.history_norm_px is 0.
/// Writes line.size entries to `scores`.
inline void dwmf_score_line(candidate_span line, const candidate_span* neighbours,
                            std::size_t neighbour_count, const subpixel* previous,
                            std::int32_t line_size_px, const extractor_config& cfg,
                            dwmf_scores* scores) noexcept {
  const std::uint32_t imax = line_max_peak_dn(line);
  const std::int32_t r_px = cfg.history_norm_px > 0 ? cfg.history_norm_px : line_size_px;
  // Equation 10: L(k) = number of neighbouring-line candidates within zValue.
  std::uint32_t max_l = 0;
  for (std::size_t k = 0; k < line.size; ++k) {
    std::uint32_t l = 0;
    for (std::size_t n = 0; n < neighbour_count; ++n)
      for (std::size_t i = 0; i < neighbours[n].size; ++i)
        l += abs_distance_q8(line[k].x, neighbours[n][i].x) <= cfg.continuity_offset_q8 ? 1u : 0u;
    scores[k].continuity_q16 = l;  // raw count for now
    max_l = l > max_l ? l : max_l;
  }
  for (std::size_t k = 0; k < line.size; ++k) {
    dwmf_scores& s = scores[k];
    // Equation 11.
    s.continuity_q16 = max_l ? (s.continuity_q16 * score_one_q16) / max_l : 0u;
    // Equation 12.
    s.intensity_q16 = imax ? (std::uint32_t{line[k].peak_dn} * score_one_q16) / imax : 0u;
    // Equation 13, clamped at 0 beyond R.
    s.history_q16 = 0;
    if (previous != nullptr && r_px > 0) {
      const std::uint32_t d_q8 = static_cast<std::uint32_t>(abs_distance_q8(line[k].x, *previous));
      const std::uint32_t r_q8 = static_cast<std::uint32_t>(r_px) << 8;
      if (d_q8 < r_q8) s.history_q16 = score_one_q16 - (d_q8 << 8) / static_cast<std::uint32_t>(r_px);
    }
    // Equation 14.
    s.final_score = dwmf_rejected(line[k], imax, cfg)
                        ? 0u
                        : static_cast<std::uint32_t>(cfg.alpha_continuity_permille) * s.continuity_q16 +
                              static_cast<std::uint32_t>(cfg.beta_intensity_permille) * s.intensity_q16 +
                              static_cast<std::uint32_t>(cfg.gamma_history_permille) * s.history_q16;
  }
}

/// choose_candidate for a line of at most one candidate (line.size <= 1), which every policy
/// picks unless equation 14 rejects it (it is its own I_max, so only its width can): 0, or -1.
constexpr std::int32_t choose_single_candidate(candidate_span line, const extractor_config& cfg) noexcept {
  return line.size == 0 || dwmf_rejected(line[0], line[0].peak_dn, cfg) ? -1 : 0;
}

/// The index of the candidate a single-point policy chooses on `line`, or -1 for none.
/// best: the highest DWMF final score above 0 (ties: smaller x). strongest, first, last,
/// nearest (to `previous`; without it as best; ties: smaller x) and leading_edge (the one
/// nearest cfg.leading_end): among the candidates equation 14 does not reject. `scores` is scratch with room for line.size.
/// A line of at most one candidate is never scored: `neighbours` and `scores` may then be null.
/// Precondition: cfg.policy != spot_policy::all.
inline std::int32_t choose_candidate(candidate_span line, const candidate_span* neighbours,
                                     std::size_t neighbour_count, const subpixel* previous,
                                     std::int32_t line_size_px, const extractor_config& cfg,
                                     dwmf_scores* scores) noexcept {
  // At most one candidate: the scores would change nothing.
  if (line.size <= 1) return choose_single_candidate(line, cfg);
  std::int32_t best = -1;
  if (cfg.policy == spot_policy::best || (cfg.policy == spot_policy::nearest && previous == nullptr)) {
    dwmf_score_line(line, neighbours, neighbour_count, previous, line_size_px, cfg, scores);
    std::uint32_t best_score = 0;
    for (std::size_t k = 0; k < line.size; ++k)
      if (scores[k].final_score > best_score) {
        best_score = scores[k].final_score;
        best = static_cast<std::int32_t>(k);
      }
    return best;
  }
  const std::uint32_t imax = line_max_peak_dn(line);
  for (std::size_t k = 0; k < line.size; ++k) {
    if (dwmf_rejected(line[k], imax, cfg)) continue;
    const auto ki = static_cast<std::int32_t>(k);
    switch (cfg.policy) {
      case spot_policy::strongest:
        if (best < 0 || line[k].peak_dn > line[static_cast<std::size_t>(best)].peak_dn) best = ki;
        break;
      case spot_policy::first:
        if (best < 0) best = ki;
        break;
      case spot_policy::last:
        best = ki;
        break;
      case spot_policy::nearest:
        if (best < 0 || abs_distance_q8(line[k].x, *previous) <
                            abs_distance_q8(line[static_cast<std::size_t>(best)].x, *previous))
          best = ki;
        break;
      case spot_policy::leading_edge:
        if (best < 0 || cfg.leading_end == line_end::high_x) best = ki;
        break;
      default:
        break;
    }
  }
  return best;
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_DWMF_SCORE_HPP
