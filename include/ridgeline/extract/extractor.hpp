// ridgeline: the DWMF-SS stripe extractor, streaming line by line or over a whole frame.
//
// Data flow per line: candidates (equations 7-9) -> choice (equations 10-14 or another spot
// policy) -> secondary screening and gap repair (equation 15) -> one stripe_point per line.
// All state lives in the object: no heap, sizes fixed by the template parameters.
#ifndef RIDGELINE_EXTRACT_EXTRACTOR_HPP
#define RIDGELINE_EXTRACT_EXTRACTOR_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/auto_threshold.hpp"
#include "ridgeline/extract/candidate.hpp"
#include "ridgeline/extract/candidate_finder.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/density_weight.hpp"
#include "ridgeline/extract/dwmf_score.hpp"
#include "ridgeline/extract/region_record.hpp"
#include "ridgeline/extract/screening.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {

/// Counters of one frame (reset by begin()). Nothing is lost without being counted here.
struct extraction_stats {
  std::uint32_t lines = 0;                  ///< lines pushed
  std::uint32_t candidates = 0;             ///< candidates kept in the per-line buffers
  std::uint32_t lines_with_overflow = 0;    ///< lines whose candidate buffer was full
  candidate_counts candidate_drops{};       ///< regions dropped (too wide, flat, buffer full)
  std::uint32_t chosen_points = 0;          ///< lines where the policy chose a candidate
  screening_counts screening{};             ///< discarded by screening, filled by repair
  std::uint32_t measured_points = 0;        ///< emitted points with source measured
  std::uint32_t empty_lines = 0;            ///< emitted lines with no point
  /// centre_estimator::two: regions fitted with two components (candidate_drops.two_fitted).
  std::uint32_t two_fitted_regions = 0;
  /// ... and of them resolved into two (candidate_drops.two_resolved).
  std::uint32_t two_resolved_regions = 0;
};

/// The streaming extractor. `MaxCandidates` is the per-line candidate capacity (the stripe, its
/// reflections, glints); when a line has more, the dimmest are dropped and counted.
///
/// Use: configure() once, then per frame begin(), push_line() for every line in order, finish().
/// Lines are emitted through sink(std::int32_t line, const stripe_point&), exactly once per
/// line and in order (for spot_policy::all: once per candidate, in x order, or once with an
/// empty point for a line without candidates), latency_lines() lines after they were pushed;
/// finish() emits the rest.
///
/// K of equation 7: with threshold_mode::fixed, cfg.gradient_threshold_dn. With
/// threshold_mode::automatic the extractor samples the noise of the lines it is pushed
/// (auto_threshold.hpp) and, at finish(), sets the K of the next frame from it; the first frame
/// after configure() (or one too small to measure) keeps the K before it, at first
/// cfg.gradient_threshold_dn. K stays constant within a frame. begin() with an explicit K sets
/// it for one frame (frame_extractor passes the K it measured on the whole frame).
template <typename Pixel, std::size_t MaxCandidates = 8>
class stripe_extractor {
  static_assert(is_pixel<Pixel>::value,
                "stripe_extractor reads 8-bit (std::uint8_t) or 16-bit (std::uint16_t) pixels.");
  static_assert(MaxCandidates >= 1 && MaxCandidates <= 255,
                "stripe_extractor needs MaxCandidates between 1 and 255 per line.");

 public:
  static constexpr std::size_t max_candidates = MaxCandidates;

  stripe_extractor() noexcept { (void)configure(extractor_config{}); }

  /// Sets the parameters. invalid_argument (nothing changed) when validate(cfg) fails.
  /// Takes effect at the next begin(). When cfg.centre or cfg.two differ from the current
  /// ones (and on the first call), the single stripe's width that centre_estimator::two
  /// measures (width()) starts again from cfg.two's default; another change (the policy, as
  /// frame_extractor::extract_all makes) keeps it.
  status configure(const extractor_config& cfg) noexcept {
    if (validate(cfg) != status::ok) return status::invalid_argument;
    const bool fresh = !configured_ || cfg.centre != cfg_.centre || cfg.two != cfg_.two;
    cfg_ = cfg;
    configured_ = true;
    if (fresh) width_.reset(cfg_.two);
    next_k_dn_ = 0;
    measured_ = threshold_estimate{};
    return status::ok;
  }

  /// Starts the single stripe's width again from cfg.two's default (from the next begin()).
  void reset_width() noexcept { width_.reset(cfg_.two); }
  const extractor_config& config() const noexcept { return cfg_; }

  /// K of the current (or last) frame, DN.
  std::int32_t gradient_threshold_dn() const noexcept { return k_dn_; }
  /// The automatic threshold's measurement of the last finished frame (invalid in fixed mode,
  /// for a frame begun with an explicit K, and before the first frame).
  const threshold_estimate& measured_threshold() const noexcept { return measured_; }

  /// Starts a frame of lines of `line_size_px` pixels with `bit_depth` significant bits.
  /// invalid_argument for line_size_px < 1 or a bit depth the pixel type cannot hold.
  status begin(std::int32_t line_size_px, int bit_depth) noexcept {
    if (line_size_px < 1 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>())
      return status::invalid_argument;
    const bool automatic = cfg_.k_mode == threshold_mode::automatic;
    k_dn_ = automatic && next_k_dn_ > 0 && next_k_bits_ == bit_depth ? next_k_dn_ : cfg_.gradient_threshold_dn;
    measure_ = automatic;
    if (measure_) meter_.reset(bit_depth);
    bit_depth_ = bit_depth;
    return start(line_size_px, bit_depth);
  }

  /// begin() with K = `gradient_threshold_dn` for this frame, whatever the mode (and no
  /// measurement): invalid_argument also for a K outside 1..65535.
  status begin(std::int32_t line_size_px, int bit_depth, std::int32_t gradient_threshold_dn) noexcept {
    if (line_size_px < 1 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>() || gradient_threshold_dn < 1 ||
        gradient_threshold_dn > 65535)
      return status::invalid_argument;
    k_dn_ = gradient_threshold_dn;
    measure_ = false;
    bit_depth_ = bit_depth;
    return start(line_size_px, bit_depth);
  }

  /// Lines between push_line(k) and the emission of line k.
  constexpr std::int32_t latency_lines() const noexcept {
    return cfg_.policy == spot_policy::all
               ? 0
               : cfg_.continuity_radius_lines + cfg_.min_run_length_lines + cfg_.max_gap_lines;
  }

  /// Processes the next line. out_of_order before begin() or after finish(); invalid_argument
  /// when the line's size differs from begin()'s (the line is ignored).
  template <typename Sink>
  status push_line(line_view<Pixel> line, Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    if (line.size_px != line_size_px_ || line.data == nullptr) return status::invalid_argument;
    vector_ref<candidate> cands(cand_[slot(pushed_)], MaxCandidates);
    if (measure_) meter_.add_line(line.data, line.size_px, pushed_, cfg_.mean_filter_width_px, cfg_.noise_sample_step);
    // The width is measured for centre_estimator::two only (as column_stream_extractor does):
    // other estimators never read it, and a null tracker leaves the width sample's float maths
    // (logf, erff) out of a cog-only build (RIDGELINE_ENABLE_CENTRE_FIT 0).
    stripe_width_tracker* const width =
        RIDGELINE_ENABLE_CENTRE_FIT != 0 && cfg_.centre == centre_estimator::two ? &width_ : nullptr;
    // The search counts its drops straight into the frame's totals (find_candidates adds to
    // them), rather than into a zeroed per-line record added afterwards.
    candidate_counts& drops = stats_.candidate_drops;
    const std::uint32_t full_before = drops.dropped_full;
    find_candidates(line.data, line.size_px, cfg_, k_dn_, weight_, saturation_dn_, cands, drops, width);
    stats_.lines_with_overflow += drops.dropped_full != full_before ? 1u : 0u;
    stats_.two_fitted_regions = drops.two_fitted;  // always equal (both from 0 at begin())
    stats_.two_resolved_regions = drops.two_resolved;
    accept_line(cands.size(), sink);
    return status::ok;
  }

  /// The selection stage alone: takes the next line's candidates, found elsewhere (the
  /// column-streaming extractor finds them as rows arrive), in x order, at most MaxCandidates
  /// (more: invalid_argument, nothing taken). `drops` is what their search dropped.
  template <typename Sink>
  status push_candidates(const candidate* cands, std::size_t count, const candidate_counts& drops,
                         Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    if (count > MaxCandidates || (count > 0 && cands == nullptr)) return status::invalid_argument;
    candidate* dst = cand_[slot(pushed_)];
    for (std::size_t k = 0; k < count; ++k) dst[k] = cands[k];
    accept_candidates(count, drops, sink);
    return status::ok;
  }

  /// The selection stage over a whole frame whose candidates are all known at once (the
  /// column-streaming extractor's, at its frame's end): as push_candidates of lines 0, 1, ...
  /// lines - 1 in turn, where line i's candidates are lists[i][0 .. counts[i]) (x order, at most
  /// MaxCandidates) and its drops are full_drops[i] buffer-full drops, line 0's also `drops`
  /// (regions too wide or flat, two fitted and resolved; its dropped_full is not read). The same
  /// choices, points, stats, hook and sink calls in the same order; but the lists are read where
  /// they are, not copied into the ring, and every line is chosen as it comes (all its
  /// neighbours are there). Only as a frame's whole input: out_of_order unless begun and nothing
  /// pushed yet; invalid_argument (nothing taken) for a count above MaxCandidates, null arrays
  /// or lines < 0. finish() follows.
  template <typename Sink>
  status push_frame_candidates(const candidate (*lists)[MaxCandidates], const std::uint8_t* counts,
                               const std::uint16_t* full_drops, std::int32_t lines, const candidate_counts& drops,
                               Sink&& sink) noexcept {
    if (!open_ || pushed_ != 0) return status::out_of_order;
    if (lines < 0 || (lines > 0 && (lists == nullptr || counts == nullptr || full_drops == nullptr)))
      return status::invalid_argument;
    // The stats of every line (sums: their order does not matter), and the counts checked.
    std::uint32_t total = 0, overflowed = 0, full = 0, too_many = 0;
    for (std::int32_t i = 0; i < lines; ++i) {
      total += counts[i];
      overflowed += full_drops[i] != 0 ? 1u : 0u;
      full += full_drops[i];
      too_many += counts[i] > MaxCandidates ? 1u : 0u;
    }
    if (too_many != 0) return status::invalid_argument;
    stats_.lines += static_cast<std::uint32_t>(lines);
    stats_.candidates += total;
    stats_.lines_with_overflow += overflowed;
    if (lines > 0) {
      candidate_counts first = drops;
      first.dropped_full = 0;
      stats_.candidate_drops.add(first);
      stats_.two_fitted_regions += drops.two_fitted;
      stats_.two_resolved_regions += drops.two_resolved;
    }
    stats_.candidate_drops.dropped_full += full;
    pushed_ = lines;
    auto spans = [lists, counts](std::int32_t i) noexcept { return candidate_span{lists[i], counts[i]}; };
    if (cfg_.policy == spot_policy::all) {
      for (std::int32_t i = 0; i < lines; ++i) emit_all(spans(i), i, sink);
      chosen_ = lines;
      return status::ok;
    }
    // Lines chosen and screened as many at a time as the screening's ring holds, then the
    // lines that made final emitted: the same calls in the same order as push() line by line,
    // but the loops apart (the sink, the caller's code, is not called inside the choice's).
    auto counting = [&](std::int32_t line_no, const stripe_point& q) noexcept { count_and_emit(line_no, q, sink); };
    for (std::int32_t j = 0; j < lines;) {
      const std::int32_t room = screen_.room();
      const std::int32_t end = lines - j < room ? lines : j + room;
      for (; j < end; ++j) screen_.push_held(choose_point(j, spans(j), lines, spans));
      screen_.emit_final(counting);
    }
    return status::ok;
  }

  /// Ends the frame and emits every line not yet emitted. out_of_order without begin().
  template <typename Sink>
  status finish(Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    open_ = false;
    if (measure_) {
      measured_ = meter_.estimate(cfg_);
      if (measured_.valid()) {
        next_k_dn_ = measured_.gradient_threshold_dn;
        next_k_bits_ = bit_depth_;
      }
    }
    if (cfg_.policy != spot_policy::all) {
      while (chosen_ < pushed_) choose(chosen_, sink);
      auto counting = [&](std::int32_t line, const stripe_point& p) noexcept { count_and_emit(line, p, sink); };
      screen_.finish(counting);
      stats_.screening = screen_.counts();
    }
    return status::ok;
  }

  const extraction_stats& stats() const noexcept { return stats_; }

  /// centre_estimator::two's measurement of the single stripe's width: the width in use in
  /// this frame (latched from the last frame by begin()) and this frame's measurement so far.
  /// Measured only while the configuration's centre is two (other estimators do not use it).
  const stripe_width_tracker& width() const noexcept { return width_; }

  /// Called once per line as its candidate is chosen (not for spot_policy::all), before the
  /// point goes through screening: the line, the chosen candidate and its index in the line's
  /// list (null and -1 when none was chosen). The extractors record the chosen region through
  /// it (region_record.hpp).
  using choice_hook = void (*)(void* context, std::int32_t line, const candidate* chosen, std::int32_t index);
  /// Sets (or, with null, removes) the hook; it stays until changed.
  void set_choice_hook(choice_hook hook, void* context) noexcept {
    hook_ = hook;
    hook_context_ = context;
  }

 private:
  status start(std::int32_t line_size_px, int bit_depth) noexcept {
    line_size_px_ = line_size_px;
    weight_ = density_weight<Pixel>(bit_depth, cfg_.weight == centroid_weight::linear);
    saturation_dn_ = cfg_.saturation_level_dn > 0 ? static_cast<std::uint32_t>(cfg_.saturation_level_dn)
                                                  : (1u << bit_depth) - 1u;
    radius_ = cfg_.continuity_radius_lines;
    width_.begin_frame();  // the last frame's single-stripe width, if it measured one
    screen_.reset(cfg_);
    stats_ = extraction_stats{};
    pushed_ = 0;
    chosen_ = 0;
    last_choice_line_ = -1;
    open_ = true;
    return status::ok;
  }

  // Candidate lists of the last 2r+1 lines, in a ring whose size is a power of two.
  static constexpr std::int32_t cand_ring = 16;
  static_assert(cand_ring >= 2 * max_continuity_radius_lines + 1, "the candidate ring must hold 2r+1 lines");
  static constexpr std::int32_t slot(std::int32_t line) noexcept { return line & (cand_ring - 1); }

  candidate_span span_of(std::int32_t line) const noexcept {
    return candidate_span{cand_[slot(line)], cand_size_[slot(line)]};
  }

  template <typename Sink>
  void accept_candidates(std::size_t count, const candidate_counts& drops, Sink& sink) noexcept {
    stats_.lines_with_overflow += drops.dropped_full ? 1u : 0u;
    stats_.candidate_drops.add(drops);
    stats_.two_fitted_regions += drops.two_fitted;
    stats_.two_resolved_regions += drops.two_resolved;
    accept_line(count, sink);
  }

  // The next line's `count` candidates are in its ring slot and its drops counted.
  template <typename Sink>
  void accept_line(std::size_t count, Sink& sink) noexcept {
    const std::int32_t i = pushed_++;
    ++stats_.lines;
    cand_size_[slot(i)] = static_cast<std::uint8_t>(count);
    stats_.candidates += static_cast<std::uint32_t>(count);
    if (cfg_.policy == spot_policy::all) {
      emit_all(span_of(i), i, sink);
      return;
    }
    if (i - radius_ >= 0) choose(i - radius_, sink);
  }

  template <typename Sink>
  void count_and_emit(std::int32_t line, const stripe_point& p, Sink& sink) noexcept {
    if (p.source == point_source::measured) ++stats_.measured_points;
    if (!p.valid()) ++stats_.empty_lines;
    sink(line, p);
  }

  // Chooses the point of line j (all lines up to j + r that exist have been pushed).
  template <typename Sink>
  void choose(std::int32_t j, Sink& sink) noexcept {
    const stripe_point p =
        choose_point(j, span_of(j), pushed_, [this](std::int32_t i) noexcept { return span_of(i); });
    auto counting = [&](std::int32_t line_no, const stripe_point& q) noexcept { count_and_emit(line_no, q, sink); };
    screen_.push(p, counting);
  }

  // The point choose() takes of line j, whose candidates are `line`, with lines 0 .. lines - 1
  // pushed and spans(i) the list of line i (an empty point for none), the hook called and the
  // choice counted; screening is the caller's.
  template <typename Spans>
  stripe_point choose_point(std::int32_t j, candidate_span line, std::int32_t lines, const Spans& spans) noexcept {
    chosen_ = j + 1;
    // A line of one candidate (most lines) or none: choose_candidate reads neither the previous
    // point, the neighbours nor the scores, so none is gathered (nor zeroed: 256 bytes of stack).
    const std::int32_t k = line.size <= 1 ? choose_single_candidate(line, cfg_) : choose_among(j, line, lines, spans);
    if (hook_ != nullptr) hook_(hook_context_, j, k >= 0 ? &line[static_cast<std::size_t>(k)] : nullptr, k);
    if (k < 0) return stripe_point{};
    const candidate& c = line[static_cast<std::size_t>(k)];
    stripe_point p{c.x, c.peak_dn, c.width_px, point_source::measured, c.second_x, c.amplitude_dn,
                   c.second_amplitude_dn};
    // leading_edge on a region resolved into two (centre two): the component nearer the
    // leading end is the surface, the other what lies behind it (a transparent part's
    // substrate), whichever is brighter.
    if (cfg_.policy == spot_policy::leading_edge && c.second_amplitude_dn > 0 &&
        (cfg_.leading_end == line_end::low_x ? c.second_x.q8 < c.x.q8 : c.second_x.q8 > c.x.q8)) {
      p.x = c.second_x;
      p.second_x = c.x;
      p.amplitude_dn = c.second_amplitude_dn;
      p.second_amplitude_dn = c.amplitude_dn;
    }
    last_choice_line_ = j;
    last_choice_x_ = p.x;
    ++stats_.chosen_points;
    return p;
  }

  // choose_candidate over a line of two or more candidates, with the lists of the lines within
  // the continuity radius around j.
  template <typename Spans>
  RIDGELINE_NOINLINE std::int32_t choose_among(std::int32_t j, candidate_span line, std::int32_t lines,
                                               const Spans& spans) noexcept {
    const bool have_prev = last_choice_line_ >= 0 && j - last_choice_line_ - 1 <= cfg_.max_gap_lines;
    const subpixel* const prev = have_prev ? &last_choice_x_ : nullptr;
    candidate_span neighbours[2 * max_continuity_radius_lines];
    std::size_t n = 0;
    for (std::int32_t d = 1; d <= radius_; ++d) {
      if (j - d >= 0) neighbours[n++] = spans(j - d);
      if (j + d < lines) neighbours[n++] = spans(j + d);
    }
    dwmf_scores scores[MaxCandidates];
    return choose_candidate(line, neighbours, n, prev, line_size_px_, cfg_, scores);
  }

  template <typename Sink>
  void emit_all(candidate_span line, std::int32_t i, Sink& sink) noexcept {
    if (line.size == 0) {
      count_and_emit(i, stripe_point{}, sink);
      return;
    }
    for (std::size_t k = 0; k < line.size; ++k) {
      stripe_point p{line[k].x,        line[k].peak_dn,      line[k].width_px,
                     point_source::measured, line[k].second_x, line[k].amplitude_dn,
                     line[k].second_amplitude_dn};
      count_and_emit(i, p, sink);
    }
  }

  extractor_config cfg_{};
  density_weight<Pixel> weight_{max_bit_depth<Pixel>()};
  std::uint32_t saturation_dn_ = (1u << max_bit_depth<Pixel>()) - 1u;
  candidate cand_[cand_ring][MaxCandidates] = {};
  std::uint8_t cand_size_[cand_ring] = {};
  run_screen screen_{};
  stripe_width_tracker width_{};
  extraction_stats stats_{};
  std::int32_t line_size_px_ = 0;
  std::int32_t radius_ = 1;
  std::int32_t pushed_ = 0;
  std::int32_t chosen_ = 0;
  std::int32_t last_choice_line_ = -1;
  subpixel last_choice_x_{};
  choice_hook hook_ = nullptr;
  void* hook_context_ = nullptr;
  bool open_ = false;
  bool configured_ = false;
  // The threshold: K of this frame, the measured one for the next, the meter.
  std::int32_t k_dn_ = 12;
  std::int32_t next_k_dn_ = 0;
  int next_k_bits_ = 0;
  int bit_depth_ = 8;
  bool measure_ = false;
  threshold_estimate measured_{};
  noise_meter meter_{};
};

namespace detail {
// The record of region [first_px, first_px + width_px) of column `column` of the whole frame
// `img` (record_region down the column).
template <typename Pixel, std::size_t MaxSamples>
bool record_column_region(const image_view<Pixel>& img, std::int32_t column, std::int32_t first_px, std::int32_t width_px,
                          std::int32_t margin_px, region_record<MaxSamples>& out) noexcept {
  return record_region([&img, column](std::int32_t y) noexcept { return img.row_ptr(y)[column]; }, img.height_px(),
                       first_px, width_px, margin_px, out);
}

// A choice hook (stripe_extractor::set_choice_hook) that records line `line`'s chosen region
// from the whole frame `img` into regions[line] (an invalid record where none was chosen):
// frame_extractor's records, and column_stream_extractor's from a frame it was pushed.
template <typename Pixel, std::size_t MaxSamples>
struct frame_region_recorder {
  image_view<Pixel> img;
  bool by_rows;
  region_record<MaxSamples>* regions;
  std::int32_t margin_px;
  static void record(void* context, std::int32_t line, const candidate* c, std::int32_t) noexcept {
    const frame_region_recorder& r = *static_cast<const frame_region_recorder*>(context);
    region_record<MaxSamples>& out = r.regions[line];
    if (c == nullptr) {
      detail::clear_record_fields(out);
      return;
    }
    const image_view<Pixel>& im = r.img;
    if (r.by_rows) {
      const Pixel* row = im.row_ptr(line);
      (void)record_region([row](std::int32_t x) noexcept { return row[x]; }, im.width_px(), c->first_px, c->width_px,
                          r.margin_px, out);
    } else {
      (void)record_column_region(im, line, c->first_px, c->width_px, r.margin_px, out);
    }
  }
};
}  // namespace detail

/// The whole-frame form: one stripe_point per line into out[0 .. lines), where lines are the
/// image rows (axis rows) or columns (axis cols, gathered 8 at a time into an internal buffer of
/// 8 x MaxColumnLength pixels: 16 KB for 8-bit pixels at 2048). It runs the streaming extractor,
/// so both give identical points.
template <typename Pixel, std::int32_t MaxColumnLength = 2048, std::size_t MaxCandidates = 8>
class frame_extractor {
 public:
  using line_extractor = stripe_extractor<Pixel, MaxCandidates>;

  /// invalid_argument when validate(cfg) fails.
  status configure(const extractor_config& cfg) noexcept {
    measured_ = threshold_estimate{};
    return lines_.configure(cfg);
  }
  const extractor_config& config() const noexcept { return lines_.config(); }

  /// Extracts one point per line of `img`. Returns
  /// - invalid_argument: out_count is smaller than the number of lines, the image is empty, or
  ///   the policy is spot_policy::all (which has several points per line: use extract_all);
  /// - too_large: axis cols with an image taller than MaxColumnLength;
  /// - ok otherwise; stats() then describe the frame.
  status extract(image_view<Pixel> img, stripe_point* out, std::size_t out_count) noexcept {
    if (lines_.config().policy == spot_policy::all) return status::invalid_argument;
    auto sink = [out](std::int32_t line, const stripe_point& p) noexcept { out[line] = p; };
    return run(img, out_count, out != nullptr, sink);
  }

  /// extract() that also records the chosen region of each line into regions[0 .. lines)
  /// (region_record.hpp: widened by `margin_px`, from this frame's pixels, as the choice is made;
  /// a line without a chosen region gets an invalid record), for the reflection correction.
  /// invalid_argument also for null regions, regions_count smaller than the number of lines or
  /// a margin outside 0..max_region_margin_px.
  template <std::size_t MaxSamples>
  status extract(image_view<Pixel> img, stripe_point* out, std::size_t out_count, region_record<MaxSamples>* regions,
                 std::size_t regions_count, std::int32_t margin_px) noexcept {
    if (regions == nullptr || margin_px < 0 || margin_px > max_region_margin_px) return status::invalid_argument;
    const bool by_rows = lines_.config().axis == stripe_axis::rows;
    if (regions_count < static_cast<std::size_t>(by_rows ? img.height_px() : img.width_px()))
      return status::invalid_argument;
    detail::frame_region_recorder<Pixel, MaxSamples> rec{img, by_rows, regions, margin_px};
    lines_.set_choice_hook(&detail::frame_region_recorder<Pixel, MaxSamples>::record, &rec);
    const status s = extract(img, out, out_count);
    lines_.set_choice_hook(nullptr, nullptr);
    return s;
  }

  /// Every candidate of every line, for spot_policy::all (or to inspect candidates under any
  /// policy): sink(line, point) once per candidate in line and x order.
  template <typename Sink>
  status extract_all(image_view<Pixel> img, Sink&& sink) noexcept {
    extractor_config c = lines_.config();
    const extractor_config saved = c;
    c.policy = spot_policy::all;
    (void)lines_.configure(c);
    const status s = run(img, static_cast<std::size_t>(-1), true, sink);
    (void)lines_.configure(saved);
    return s;
  }

  const extraction_stats& stats() const noexcept { return lines_.stats(); }
  std::int32_t latency_lines() const noexcept { return lines_.latency_lines(); }
  /// centre_estimator::two's single-stripe width (stripe_extractor::width()).
  const stripe_width_tracker& width() const noexcept { return lines_.width(); }
  /// Starts that width again from the configured default (stripe_extractor::reset_width()).
  void reset_width() noexcept { lines_.reset_width(); }
  /// K used on the last frame, DN.
  std::int32_t gradient_threshold_dn() const noexcept { return lines_.gradient_threshold_dn(); }
  /// With threshold_mode::automatic: the measurement of the last frame, taken before it was
  /// extracted (its K is the frame's, or gradient_threshold_dn's when too small to measure).
  const threshold_estimate& measured_threshold() const noexcept { return measured_; }

 private:
  template <typename Sink>
  status run(image_view<Pixel> img, std::size_t out_count, bool have_out, Sink& sink) noexcept {
    const bool by_rows = lines_.config().axis == stripe_axis::rows;
    const std::int32_t line_count = by_rows ? img.height_px() : img.width_px();
    const std::int32_t line_size = by_rows ? img.width_px() : img.height_px();
    if (img.empty() || !have_out || out_count < static_cast<std::size_t>(line_count))
      return status::invalid_argument;
    if (!by_rows && line_size > MaxColumnLength) return status::too_large;
    const extractor_config& cfg = lines_.config();
    status b = status::ok;
    if (cfg.k_mode == threshold_mode::automatic) {
      // The whole frame is here: it is measured first and extracted with its own K.
      // The column buffer is free until the columns are gathered: the measurement's workspace.
      measured_ = measure_threshold(img, cfg, meter_, columns_, sizeof columns_ / sizeof columns_[0]);
      b = lines_.begin(line_size, img.bit_depth(),
                       measured_.valid() ? measured_.gradient_threshold_dn : cfg.gradient_threshold_dn);
    } else {
      b = lines_.begin(line_size, img.bit_depth());
    }
    if (b != status::ok) return b;
    if (by_rows) {
      for (std::int32_t i = 0; i < line_count; ++i) (void)lines_.push_line(img.row(i), sink);
      return lines_.finish(sink);
    }
    // Columns are gathered column_block at a time: each row's pixels of the block are read
    // together (one cache line) instead of one column's whole height per column: a 640 x 480
    // scan frame along columns 258 -> 110 us at -O3 (190 us at -O2; bench_chain).
    for (std::int32_t i0 = 0; i0 < line_count; i0 += column_block) {
      const std::int32_t n = line_count - i0 < column_block ? line_count - i0 : column_block;
      std::int32_t y = 0;
      if (n == column_block) y = gather_8x8(img, i0, line_size);
      for (; y < line_size; ++y) {
        const Pixel* src = img.row_ptr(y) + i0;
        for (std::int32_t k = 0; k < n; ++k) columns_[k * MaxColumnLength + y] = src[k];
      }
      for (std::int32_t k = 0; k < n; ++k)
        (void)lines_.push_line(line_view<Pixel>{columns_ + k * MaxColumnLength, line_size}, sink);
    }
    return lines_.finish(sink);
  }

  static constexpr std::int32_t column_block = 8;  ///< columns gathered per pass over the rows (axis cols)

  // Columns i0 .. i0 + 7 of rows 0 .. 8 floor(line_size / 8) into columns_, 8 x 8 pixels at a
  // time: 8 row loads of 8 bytes, a byte transpose in 64-bit registers (three rounds of masked
  // swaps), 8 column stores. 8-bit pixels on a little-endian target only (elsewhere it gathers
  // nothing and the caller's scalar loop does it all). Returns the first row not gathered.
  std::int32_t gather_8x8(const image_view<Pixel>& img, std::int32_t i0, std::int32_t line_size) noexcept {
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    if constexpr (sizeof(Pixel) == 1) {
      std::int32_t y0 = 0;
      // On the first block of a 64-byte stripe of columns, ask for the next stripe's cache lines:
      // a frame fresh from memory is read down its columns, which the hardware does not
      // prefetch on its own (a miss per row otherwise).
      const bool ahead = (i0 & 63) == 0 && i0 + 64 < img.width_px();
      for (; y0 + 8 <= line_size; y0 += 8) {
        std::uint64_t r[8];
        for (int i = 0; i < 8; ++i) {
          const Pixel* row = img.row_ptr(y0 + i);
#if defined(__GNUC__) && !defined(__clang__)
// GCC 12 at -O3, with a caller's image of constant size inlined, warns of a read past the image
// on a path it cannot exclude (y0 + 8 <= line_size <= the image's height, i0 + 8 <= its width).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wstringop-overread"
#endif
          std::memcpy(&r[i], row + i0, 8);
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#if defined(__GNUC__)
          if (ahead) __builtin_prefetch(row + i0 + 64);
#endif
        }
        for (int i = 0; i < 8; i += 2) {
          const std::uint64_t t = ((r[i] >> 8) ^ r[i + 1]) & 0x00FF00FF00FF00FFull;
          r[i + 1] ^= t;
          r[i] ^= t << 8;
        }
        for (int i : {0, 1, 4, 5}) {
          const std::uint64_t t = ((r[i] >> 16) ^ r[i + 2]) & 0x0000FFFF0000FFFFull;
          r[i + 2] ^= t;
          r[i] ^= t << 16;
        }
        for (int i = 0; i < 4; ++i) {
          const std::uint64_t t = ((r[i] >> 32) ^ r[i + 4]) & 0x00000000FFFFFFFFull;
          r[i + 4] ^= t;
          r[i] ^= t << 32;
        }
        for (int k = 0; k < 8; ++k) std::memcpy(columns_ + k * MaxColumnLength + y0, &r[k], 8);
      }
      return y0;
    }
#endif
    (void)img;
    (void)i0;
    (void)line_size;
    return 0;
  }

  line_extractor lines_{};
  Pixel columns_[column_block * MaxColumnLength] = {};
  threshold_estimate measured_{};
  noise_meter meter_{};
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_EXTRACTOR_HPP
