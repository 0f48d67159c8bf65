// ridgeline: streaming extraction of a stripe that crosses the columns (axis cols) while the
// sensor delivers rows: the usual sensor geometry, whose laser line lies along the long sensor
// axis and whose camera DMA hands over one row at a time. (The Linux head, firmware/linux, takes
// whole frames through frame_extractor, which records the regions its reflection correction
// needs; this extractor records the same ones: Record below.)
//
// The per-pixel work happens as each row arrives: the gradient test of equation 7 runs down
// every column at once (the row extractor's line scan, detail::scan_events: 32 to 128 columns
// per test on the widest vector path there is, the same masks), only the columns with a step
// are touched, each column keeps its own region state, and a region's centre (equations 8, 9)
// is taken from a small ring of the latest rows as soon as the region can no longer grow (a
// wheel of due rows says which, so that the columns waiting are not looked at every row). Only
// the choice of one point per column (equations 10-15) waits for the end of the frame, because
// a column's neighbours and history are the columns beside it. No frame buffer is needed: the
// ring holds RingRows rows. The points equal frame_extractor's with axis cols exactly (a test
// checks it).
//
// threshold_mode::automatic: the noise is sampled as rows arrive (the same steps down the same
// columns as stripe_extractor samples along them, auto_threshold.hpp) and sets K of the next
// frame at finish(); a first frame uses cfg.gradient_threshold_dn. A frame begun with an explicit
// K (begin(width, bits, k)) uses that. With the K of the frame equal, the points equal
// frame_extractor's in both modes.
//
// Region records (region_record.hpp, for the reflection correction): with Record a
// region_record<N>, every candidate's region is recorded from the ring once the rows past its
// widened span have arrived (or the column has ended), and finish(sink, records, count) hands
// over the chosen one of each column: the same records as frame_extractor::extract with records
// makes of the same frame with axis cols.
#ifndef RIDGELINE_EXTRACT_COLUMN_STREAM_HPP
#define RIDGELINE_EXTRACT_COLUMN_STREAM_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "ridgeline/core/fixed_vector.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/extract/auto_threshold.hpp"
#include "ridgeline/extract/candidate_finder.hpp"
#include "ridgeline/extract/centroid.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/region_record.hpp"

namespace ridgeline {

/// MaxWidth: the widest row accepted. MaxCandidates: candidates kept per column. RingRows: rows
/// kept for centroids, a power of two; configure() needs max_region_width_px +
/// mean_filter_width_px / 2 + 3 <= RingRows (the oldest row a region still open can need), and
/// with centre_estimator::two max_region_width_px + mean_filter_width_px / 2 + 2 + m <= RingRows
/// for its margin m = min(two.margin_px, mean_filter_width_px / 2 + 1), and with
/// centre_estimator::robust max_region_width_px + 2 halo_fit_margin_px <= RingRows (its fit
/// reads halo_fit_margin_px rows each side of a region, so a region is centred, in the order the
/// regions came, once the rows past it have arrived: region_halo_fit sees the same pixels as in
/// the line extractor; one region per column waits, and a column whose second region is final
/// before the first one's rows have arrived centres the first with the rows it has). State size
/// is about (RingRows + 1) * MaxWidth * sizeof(Pixel) + MaxWidth * (20 * MaxCandidates + 83)
/// bytes, and 800 bytes of the automatic threshold's meter. Record: no_region_record (records
/// nothing), or region_record<N> to record regions (record_margin()): then also
/// MaxWidth * (MaxCandidates * sizeof(Record) + 67) bytes, and configure() needs
/// max_region_width_px + mean_filter_width_px / 2 + (halo_fit_margin_px with centre robust)
/// + 2 margin + 3 <= RingRows.
template <typename Pixel, std::int32_t MaxWidth, std::size_t MaxCandidates = 4, std::int32_t RingRows = 32,
          typename Record = no_region_record>
class column_stream_extractor {
  static_assert(is_pixel<Pixel>::value, "column_stream_extractor reads 8-bit or 16-bit pixels.");
  static_assert(MaxWidth >= 1 && MaxWidth <= 65535, "column_stream_extractor needs MaxWidth in 1..65535.");
  static_assert(RingRows >= 8 && (RingRows & (RingRows - 1)) == 0,
                "column_stream_extractor needs RingRows a power of two, at least 8.");

 public:
  /// Whether this extractor records regions (Record is a region_record).
  static constexpr bool records = !std::is_same<Record, no_region_record>::value;
  static_assert(!records || is_region_record<Record>::value,
                "column_stream_extractor records into region_record<N> or, with no_region_record, not at all.");

  column_stream_extractor() noexcept { (void)configure(extractor_config{}); }

  /// invalid_argument when validate(cfg) fails or the regions and filter need more rows than
  /// RingRows holds. cfg.axis is ignored (this extractor is for axis cols). The single
  /// stripe's width (width()) starts again from cfg.two's default when cfg.centre or cfg.two
  /// change, as in stripe_extractor::configure.
  status configure(const extractor_config& cfg) noexcept {
    if (validate(cfg) != status::ok) return status::invalid_argument;
    if (cfg.max_region_width_px + cfg.mean_filter_width_px / 2 + 3 > RingRows ||
        cfg.mean_filter_width_px + 1 > RingRows ||
        cfg.max_region_width_px + cfg.mean_filter_width_px / 2 + 2 + two_margin(cfg) > RingRows ||
        cfg.max_region_width_px + 2 * halo_margin(cfg) > RingRows || !records_fit(cfg, margin_))
      return status::invalid_argument;
    const bool fresh = !configured_ || cfg.centre != cfg_.centre || cfg.two != cfg_.two;
    cfg_ = cfg;
    cfg_.axis = stripe_axis::cols;
    configured_ = true;
    cog_in_ring_ = cfg_.centre == centre_estimator::cog && cfg_.centroid_half_window_px == 0;
    if (fresh) two_width_.reset(cfg_.two);  // as stripe_extractor::configure
    next_k_dn_ = 0;
    measured_ = threshold_estimate{};
    return select_.configure(cfg_);
  }
  const extractor_config& config() const noexcept { return cfg_; }

  /// With records: the margin the regions are widened by (reflection_config::moment_margin_px),
  /// 0..max_region_margin_px, default 2; takes effect at the next begin(). invalid_argument
  /// (nothing changed) outside that range, without records, or when the ring is too small for
  /// it with the current configuration (class comment).
  status record_margin(std::int32_t margin_px) noexcept {
    if (!records || margin_px < 0 || margin_px > max_region_margin_px || !records_fit(cfg_, margin_px))
      return status::invalid_argument;
    margin_ = margin_px;
    return status::ok;
  }
  std::int32_t record_margin() const noexcept { return margin_; }

  /// K of the current (or last) frame, DN.
  std::int32_t gradient_threshold_dn() const noexcept { return k_dn_; }
  /// threshold_mode::automatic: whether begin(width, bit_depth) has a measured K for a frame of
  /// `bit_depth` bits (the last finished frame's, or seed_threshold's), rather than
  /// cfg.gradient_threshold_dn. False after configure().
  bool has_next_threshold(int bit_depth) const noexcept { return next_k_dn_ > 0 && next_k_bits_ == bit_depth; }
  /// Gives the next begin(width, bit_depth) of this bit depth, in automatic mode, K =
  /// `gradient_threshold_dn` as if the frame before had measured it: for a first frame measured
  /// by itself (measure_threshold) when the stream should measure each later one for the next.
  /// invalid_argument (nothing changed) for a K outside 1..65535 or a bit depth the pixel type
  /// cannot hold.
  status seed_threshold(std::int32_t gradient_threshold_dn, int bit_depth) noexcept {
    if (gradient_threshold_dn < 1 || gradient_threshold_dn > 65535 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>())
      return status::invalid_argument;
    next_k_dn_ = gradient_threshold_dn;
    next_k_bits_ = bit_depth;
    return status::ok;
  }
  /// The automatic threshold's measurement of the last finished frame (invalid in fixed mode,
  /// for a frame begun with an explicit K, and before the first frame).
  const threshold_estimate& measured_threshold() const noexcept { return measured_; }

  /// Starts a frame of rows of `width_px` pixels: too_large above MaxWidth; invalid_argument
  /// for a width below 1 or a bit depth the pixel type cannot hold.
  status begin(std::int32_t width_px, int bit_depth) noexcept {
    if (width_px > MaxWidth) return status::too_large;
    if (width_px < 1 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>()) return status::invalid_argument;
    const bool automatic = cfg_.k_mode == threshold_mode::automatic;
    k_dn_ = automatic && next_k_dn_ > 0 && next_k_bits_ == bit_depth ? next_k_dn_ : cfg_.gradient_threshold_dn;
    measure_ = automatic;
    return start(width_px, bit_depth);
  }

  /// begin() with K = `gradient_threshold_dn` for this frame, whatever the mode (and no
  /// measurement): invalid_argument also for a K outside 1..65535.
  status begin(std::int32_t width_px, int bit_depth, std::int32_t gradient_threshold_dn) noexcept {
    if (width_px > MaxWidth) return status::too_large;
    if (width_px < 1 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>() || gradient_threshold_dn < 1 ||
        gradient_threshold_dn > 65535)
      return status::invalid_argument;
    k_dn_ = gradient_threshold_dn;
    measure_ = false;
    return start(width_px, bit_depth);
  }

  /// Takes the next row: copies it into the ring and advances every column's region search.
  /// out_of_order outside begin()..finish(); invalid_argument for a row of another width.
  status push_row(line_view<Pixel> row) noexcept {
    if (!open_) return status::out_of_order;
    if (row.size_px != width_ || row.data == nullptr) return status::invalid_argument;
    Pixel* dst = ring_row(rows_);
    const std::int32_t w = cfg_.mean_filter_width_px;
    const std::int32_t r = rows_++;
    const std::int32_t kw = k_dn_ * w;
    std::memcpy(dst, row.data, static_cast<std::size_t>(width_) * sizeof(Pixel));
    if (r < w) return status::ok;  // the first sample compares rows w and 0
    const std::int32_t x = r - w / 2;  // the sample (filtered-row coordinate) this row completes
    const detail::scan_path path = detail::active_scan_path();
    if (measure_) measure_row(path, r);
    if (kw <= static_cast<std::int32_t>((1u << (8 * sizeof(Pixel))) - 1u)) {
      // The block test down every column: the line scan's words on the widest path there is,
      // events in column order; only the columns with a step are touched.
      detail::scan_events(path, dst, ring_row(r - w), width_, kw,
                          [this, x](std::int32_t c, auto rising, auto falling) noexcept { this->apply(c, rising, falling, x); });
    }
    if (wheel_) {
      sweep_due(x);
      if constexpr (records) records_due(r);
    } else {
      sweep(x);
    }
    return status::ok;
  }

  /// Ends the frame: closes open regions, chooses one point per column and emits them through
  /// sink(column, point), in column order. out_of_order without begin().
  template <typename Sink>
  status finish(Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    open_ = false;
    if (wheel_) {
      // The falling regions still waiting for their last sample are final now (the order of
      // the columns does not matter: each column's regions are its own).
      for (std::int32_t c = 0; c < width_; ++c) {
        if (state_[c] == phase::falling) emit(c);
        if constexpr (records) {
          if (rec_wait_[c] != 0) complete_records(c, true);  // the column's end clips the spans
        }
      }
      const std::size_t n = static_cast<std::size_t>(width_);
      std::memset(state_, 0, n * sizeof state_[0]);  // phase::idle
      std::memset(quick_, 0, n * sizeof quick_[0]);
      std::memset(listed_, 0, n * sizeof listed_[0]);
      for (std::int32_t i = 0; i < RingRows; ++i) due_head_[i] = no_column;
      if constexpr (records) {
        std::memset(rec_listed_, 0, n * sizeof rec_listed_[0]);
        for (std::int32_t i = 0; i < RingRows; ++i) rec_due_head_[i] = no_column;
      }
    } else {
      for (std::int32_t i = 0; i < active_count_; ++i) {
        const std::int32_t c = active_[i];
        if (state_[c] == phase::falling) emit(c);
        if (pending_[c]) centre_pending(c);  // the column's end clips its window, as the line's end
        if constexpr (records) complete_records(c, true);  // and the records' spans
        state_[c] = phase::idle;
        quick_[c] = 0;
        listed_[c] = 0;
      }
    }
    active_count_ = 0;
    // The columns' width samples, for the next frame (a histogram: the order does not matter).
    if (cfg_.centre == centre_estimator::two)
      for (std::int32_t c = 0; c < width_; ++c) sample_[c].add_to(two_width_);
    if (measure_) {
      if (rows_ > cfg_.mean_filter_width_px)
        for (std::int32_t c = 0; c < width_; c += cfg_.noise_sample_step) meter_.add_line_peak(col_peak_[c]);
      measured_ = meter_.estimate(cfg_);
      if (measured_.valid()) {
        next_k_dn_ = measured_.gradient_threshold_dn;
        next_k_bits_ = bit_depth_;
      }
    }
    const std::int32_t line_size = rows_ > 0 ? rows_ : 1;
    const status b = select_.begin(line_size, bit_depth_);
    if (b != status::ok) return b;
    // Every column's candidates at once, where they are (the frame's region drops carried by
    // the first column, each column's buffer-full drops by itself).
    const status p = select_.push_frame_candidates(cands_, count_, dropped_, width_, drops_, sink);
    if (p != status::ok) return p;
    return select_.finish(sink);
  }

  /// finish() that also writes the record of each column's chosen region into records[0 ..
  /// width) from `frame`, the frame whose rows were pushed, still whole in the caller's memory
  /// (scan_volume's case): its pixels, read down each chosen column, widened by `margin_px`
  /// (an invalid record where none was chosen). These are frame_extractor's records of the same
  /// frame, made for the chosen regions alone: a stream without records (Record
  /// no_region_record) does it, with none of the memory or time of a record per candidate.
  /// invalid_argument (the frame stays open) for null records, records_count below the
  /// frame's width, a frame of another size than the rows pushed (width, count) or a margin
  /// outside 0..max_region_margin_px; out_of_order without begin(); finish()'s own errors with
  /// every record invalid.
  template <typename Sink, std::size_t MaxSamples>
  status finish(Sink&& sink, image_view<Pixel> frame, region_record<MaxSamples>* out, std::size_t records_count,
                std::int32_t margin_px) noexcept {
    if (!open_) return status::out_of_order;
    if (out == nullptr || records_count < static_cast<std::size_t>(width_) || frame.width_px() != width_ ||
        frame.height_px() != rows_ || margin_px < 0 || margin_px > max_region_margin_px)
      return status::invalid_argument;
    for (std::int32_t c = 0; c < width_; ++c) detail::clear_record_fields(out[c]);  // spot_policy all chooses none
    // The choice notes each column's region; the records are made after it, column after
    // column: neighbouring columns read the same rows' cache lines (made as each choice comes,
    // between the choices' own work, they took twice the time: 1280 x 960 frames).
    struct noting {
      static void note(void* context, std::int32_t line, const candidate* c, std::int32_t) noexcept {
        region_record<MaxSamples>& r = static_cast<region_record<MaxSamples>*>(context)[line];
        if (c == nullptr) return;
        r.first_px = c->first_px;
        r.width_px = c->width_px;
      }
    };
    select_.set_choice_hook(&noting::note, out);
    const status s = finish(sink);
    select_.set_choice_hook(nullptr, nullptr);
    if (s == status::ok) {
      record_chosen(frame, out, margin_px);
    } else {  // the choice stopped part way: no record rather than some
      for (std::int32_t c = 0; c < width_; ++c) detail::clear_record_fields(out[c]);
    }
    return s;
  }

  /// finish() that also writes the record of each column's chosen region into records[0 ..
  /// width) (an invalid record where none was chosen); with records only. invalid_argument (the
  /// frame stays open) for null records or records_count below the frame's width; out_of_order
  /// without begin().
  template <typename Sink>
  status finish(Sink&& sink, Record* out, std::size_t records_count) noexcept {
    static_assert(records, "finish with records needs a column_stream_extractor whose Record is a region_record.");
    if (!open_) return status::out_of_order;
    if (out == nullptr || records_count < static_cast<std::size_t>(width_)) return status::invalid_argument;
    for (std::int32_t c = 0; c < width_; ++c) chosen_[c] = -1;
    select_.set_choice_hook(&column_stream_extractor::note_choice, this);
    const status s = finish(sink);
    select_.set_choice_hook(nullptr, nullptr);
    // A column longer than the records' longest line has none (as frame_extractor's records).
    const bool fit = rows_ <= max_record_line_px;
    for (std::int32_t c = 0; c < width_; ++c) {  // the fields and the pixels held, not the whole array
      if (fit && chosen_[c] >= 0)
        detail::copy_record(rec_[c][chosen_[c]], out[c]);
      else
        detail::clear_record_fields(out[c]);
    }
    return s;
  }

  const extraction_stats& stats() const noexcept { return select_.stats(); }
  /// centre_estimator::two's measurement of the single stripe's width (as stripe_extractor's).
  const stripe_width_tracker& width() const noexcept { return two_width_; }
  /// Starts that width again from the configured default (from the next begin()).
  void reset_width() noexcept { two_width_.reset(cfg_.two); }
  /// Rows pushed in the current (or last) frame.
  std::int32_t rows() const noexcept { return rows_; }

 private:
  enum class phase : std::uint8_t { idle, rising, falling };

  // The record type in storage (a small stand-in without records) and the capacity of each
  // column's queue of regions waiting for the rows past their span: their ends lie within
  // max_region_margin_px + 1 rows and two regions' ends at least 2 apart, so 8 is enough.
  using stored_record = typename std::conditional<records, Record, region_record<0>>::type;
  static constexpr std::int32_t rec_cols = records ? MaxWidth : 1;
  static constexpr std::size_t rec_cands = records ? MaxCandidates : 1;
  static constexpr std::int32_t rec_queue = 8;

  static constexpr bool records_fit(const extractor_config& c, std::int32_t margin_px) noexcept {
    return !records || c.max_region_width_px + c.mean_filter_width_px / 2 + halo_margin(c) + 2 * margin_px + 3 <= RingRows;
  }

  bool waiting(std::int32_t c) const noexcept {
    if constexpr (records) return rec_wait_[c] != 0;
    (void)c;
    return false;
  }

  // The records of the regions finish(sink, frame, ...) noted, from the frame (out of line: the
  // moments' sums stay in registers).
  template <std::size_t MaxSamples>
  RIDGELINE_NOINLINE void record_chosen(image_view<Pixel> frame, region_record<MaxSamples>* out,
                                        std::int32_t margin_px) const noexcept {
    for (std::int32_t c = 0; c < width_; ++c) {
      if (out[c].width_px == 0) continue;
      const std::int32_t first = out[c].first_px, width = out[c].width_px;
      (void)detail::record_column_region(frame, c, first, width, margin_px, out[c]);
    }
  }

  static void note_choice(void* self, std::int32_t line, const candidate*, std::int32_t index) noexcept {
    static_cast<column_stream_extractor*>(self)->chosen_[line] = static_cast<std::int16_t>(index);
  }

  // Region [b, d] of column c has just become a candidate (or was dropped): its record waits
  // for the rows past its span (row d + margin + 1), unless they are here.
  void queue_record(std::int32_t c, std::int32_t b, std::int32_t d) noexcept {
    if (!records) return;
    if (rec_wait_[c] == rec_queue) complete_records(c, true);  // cannot happen (rec_queue's comment)
    rec_b_[c][rec_wait_[c]] = b;
    rec_d_[c][rec_wait_[c]] = d;
    ++rec_wait_[c];
    complete_records(c, false);
    if (wheel_ && rec_wait_[c] != 0 && !rec_listed_[c]) link_record(c);
  }

  // The records' wheel (with wheel_): a column whose records wait sits in the bucket of the row
  // its first waiting record is complete at, d + margin + 1 (the regions queue in order, so
  // that one comes first; it lies 1 .. margin + 1 rows ahead of the row that queued it, fewer
  // than RingRows), and is looked at only then, where sweep() looks at every active column
  // after every row. complete_records() is the same either way; it runs at the same rows.
  void link_record(std::int32_t c) noexcept {
    rec_listed_[c] = 1;
    const std::int32_t slot = (rec_d_[c][0] + margin_ + 1) & (RingRows - 1);
    rec_due_next_[c] = rec_due_head_[slot];
    rec_due_head_[slot] = static_cast<std::uint16_t>(c);
  }
  // After row r: the columns whose first waiting record is complete with it.
  void records_due(std::int32_t r) noexcept {
    const std::int32_t slot = r & (RingRows - 1);
    std::uint16_t c = rec_due_head_[slot];
    rec_due_head_[slot] = no_column;
    while (c != no_column) {
      const std::uint16_t next = rec_due_next_[c];
      rec_listed_[c] = 0;
      complete_records(c, false);
      if (rec_wait_[c] != 0) link_record(c);
      c = next;
    }
  }

  // Records the waiting regions of column c whose rows have all arrived (all of them at the
  // column's end, `end`, which clips the spans as a line's end clips them).
  void complete_records(std::int32_t c, bool end) noexcept {
    std::int32_t kept = 0;
    for (std::int32_t q = 0; q < rec_wait_[c]; ++q) {
      const std::int32_t b = rec_b_[c][q], d = rec_d_[c][q];
      if (!end && d + margin_ + 1 > rows_ - 1) {
        rec_b_[c][kept] = b;
        rec_d_[c][kept] = d;
        ++kept;
        continue;
      }
      for (std::size_t k = 0; k < count_[c]; ++k) {
        if (cands_[c][k].first_px != b) continue;
        // Before the column's end no span reaches it: the longest line stands in for its length.
        (void)record_region([this, c](std::int32_t y) noexcept { return ring_row(y)[c]; },
                            end ? rows_ : max_record_line_px, b, d - b + 1, margin_, rec_[c][k]);
        break;
      }
    }
    rec_wait_[c] = static_cast<std::uint8_t>(kept);
  }

  // The pixels centre_estimator::two adds on each side of a region (region_centre_two).
  static constexpr std::int32_t two_margin(const extractor_config& c) noexcept {
    if (c.centre != centre_estimator::two) return 0;
    return c.two.margin_px < c.mean_filter_width_px / 2 + 1 ? c.two.margin_px : c.mean_filter_width_px / 2 + 1;
  }
  // The rows centre_estimator::robust reads on each side of a region (region_halo_fit), which
  // may be more than the rows that have arrived when the region is final: such a region waits.
  static constexpr std::int32_t halo_margin(const extractor_config& c) noexcept {
#if RIDGELINE_ENABLE_CENTRE_FIT
    return c.centre == centre_estimator::robust ? halo_fit_margin_px : 0;
#else
    (void)c;
    return 0;
#endif
  }

  status start(std::int32_t width_px, int bit_depth) noexcept {
    width_ = width_px;
    stride_ = ring_stride(width_px);
    bit_depth_ = bit_depth;
    weight_ = density_weight<Pixel>(bit_depth, cfg_.weight == centroid_weight::linear);
    table_ = weight_.direct_table();
    saturation_dn_ = cfg_.saturation_level_dn > 0 ? static_cast<std::uint32_t>(cfg_.saturation_level_dn)
                                                  : (1u << bit_depth) - 1u;
    rows_ = 0;
    two_width_.begin_frame();
    active_count_ = 0;
    wheel_ = halo_margin(cfg_) == 0;
    for (std::int32_t i = 0; i < RingRows; ++i) due_head_[i] = no_column;
    drops_ = candidate_counts{};
    // Each column's state, zero (phase::idle), an array at a time.
    const std::size_t n = static_cast<std::size_t>(width_px);
    std::memset(state_, 0, n * sizeof state_[0]);
    std::memset(quick_, 0, n * sizeof quick_[0]);
    std::memset(count_, 0, n * sizeof count_[0]);
    std::memset(dropped_, 0, n * sizeof dropped_[0]);
    std::memset(listed_, 0, n * sizeof listed_[0]);
    std::memset(col_peak_, 0, n * sizeof col_peak_[0]);
    std::memset(pending_, 0, n * sizeof pending_[0]);
    if constexpr (records) {
      std::memset(rec_wait_, 0, n * sizeof rec_wait_[0]);
      std::memset(rec_listed_, 0, n * sizeof rec_listed_[0]);
      for (std::int32_t i = 0; i < RingRows; ++i) rec_due_head_[i] = no_column;
    }
    // The width samples (centre_estimator::two) written since they were last reset: the others
    // still are (48 bytes a column not written for nothing every frame).
    for (std::int32_t c = 0; c < sampled_px_; ++c) sample_[c] = detail::width_sample{};
    sampled_px_ = 0;
    if (measure_) meter_.reset(bit_depth);
    open_ = true;
    return status::ok;
  }

  // What row r completes of stripe_extractor's measurement of line (column) c, sample j = r - w:
  // the largest step of every n-th column (of every column, in one vector pass on the scan's
  // path: finish() reads every n-th), and their noise samples where r - w is a multiple of n.
  void measure_row(detail::scan_path path, std::int32_t r) noexcept {
    const std::int32_t w = cfg_.mean_filter_width_px;
    detail::track_steps(path, col_peak_, ring_row(r), ring_row(r - w), width_);
    sample_noise(r);
  }
  // The noise samples row r completes (every n-th column where r - w is a multiple of n).
  void sample_noise(std::int32_t r) noexcept {
    const std::int32_t w = cfg_.mean_filter_width_px;
    const std::int32_t n = cfg_.noise_sample_step;
    if ((r - w) % n != 0) return;
    const Pixel* hi = ring_row(r);
    const Pixel* lo = ring_row(r - w);
    meter_.add_steps(hi, lo, width_, n);
  }

  // The events of one word of columns c0 + k (bit k of the masks, 32 or 64 bits): the rises,
  // then the falls, each in column order. A column has one event a row and its regions are
  // its own (their centres, records and drops; the drops are sums), so which column's event
  // comes first does not matter; the falls keep their order (the wheel's buckets list them).
  // Most events go on with what the row before did (a stripe's flank is a run of steps down
  // each column): such a rise does nothing and such a fall moves the region's end, which
  // quick_ tells from one number.
  template <typename Mask>
  void apply(std::int32_t c0, Mask rise, Mask fall, std::int32_t x) noexcept {
    for (Mask bits = rise; bits != 0; bits &= bits - 1) {
      const std::int32_t c = c0 + detail::mask_ctz(bits);
      if (x >= quick_[c]) rising(c, x);  // else rising with x - b < max_region_width_px: nothing
    }
    for (Mask bits = fall; bits != 0; bits &= bits - 1) {
      const std::int32_t c = c0 + detail::mask_ctz(bits);
      if (x <= -quick_[c]) d_[c] = x - 1;  // falling with x - 1 - b < max_region_width_px
      else falling(c, x);
    }
  }

  // The same rules as detail::region_builder, one column at a time (quick_ kept with state_
  // and b_: apply()).
  void rising(std::int32_t c, std::int32_t x) noexcept {
    if (state_[c] == phase::falling) {
      emit(c);  // the column stays on the active list: it opens again at once
      b_[c] = x;
      state_[c] = phase::rising;
    } else if (state_[c] == phase::idle) {
      b_[c] = x;
      state_[c] = phase::rising;
      if (!wheel_ && !listed_[c]) {
        listed_[c] = 1;
        active_[active_count_++] = static_cast<std::uint16_t>(c);
      }
    } else if (x - b_[c] >= cfg_.max_region_width_px) {
      b_[c] = x;
    }
    quick_[c] = b_[c] + cfg_.max_region_width_px;
  }
  void falling(std::int32_t c, std::int32_t x) noexcept {
    if (state_[c] == phase::rising) {
      d_[c] = x - 1;
      state_[c] = phase::falling;
      quick_[c] = -(b_[c] + cfg_.max_region_width_px);
      if (wheel_) schedule(c, x);
    } else if (state_[c] == phase::falling) {
      if (x - 1 - b_[c] < cfg_.max_region_width_px) d_[c] = x - 1;
      else emit(c);
    }
  }

  // After sample x: a falling region that sample x + 1 can no longer extend is final, so it is
  // centred now, while its rows are still in the ring; idle columns leave the active list.
  void sweep(std::int32_t x) noexcept {
    std::int32_t kept = 0;
    for (std::int32_t i = 0; i < active_count_; ++i) {
      const std::int32_t c = active_[i];
      if (state_[c] == phase::falling && x - b_[c] >= cfg_.max_region_width_px) emit(c);
      if (pending_[c] && pending_d_[c] + halo_margin(cfg_) <= rows_ - 1) centre_pending(c);
      if constexpr (records) {
        if (rec_wait_[c] != 0) complete_records(c, false);
      }
      if (state_[c] != phase::idle || pending_[c] || waiting(c))
        active_[kept++] = static_cast<std::uint16_t>(c);
      else listed_[c] = 0;
    }
    active_count_ = kept;
  }

  // The wheel (wheel_: without robust's wait, where nothing but a falling region's end, and
  // with records a waiting record's rows, need a look after each sample; the records have a
  // wheel of their own, link_record): sweep()'s test, x - b >= max_region_width_px for a
  // falling column, first holds at sample due = max(b + max_region_width_px, x_fall), fixed
  // when the region starts to fall (b changes only by a rise, and a rise ends a falling region).
  // So instead of every active column after every sample, only the columns due at x are
  // looked at: buckets of columns by due sample modulo RingRows (due - x <= max_region_width_px
  // < RingRows), chained through due_next_. A column sits in at most one bucket (listed_); one
  // whose region was ended by a rise and that falls again before its old bucket comes due is
  // moved to its new due sample then (later dues are strictly later: a new region starts after
  // the old one fell).
  void schedule(std::int32_t c, std::int32_t x) noexcept {
    const std::int32_t due = b_[c] + cfg_.max_region_width_px > x ? b_[c] + cfg_.max_region_width_px : x;
    due_[c] = due;
    if (!listed_[c]) link(c, due);
  }
  void link(std::int32_t c, std::int32_t due) noexcept {
    listed_[c] = 1;
    const std::int32_t slot = due & (RingRows - 1);
    due_next_[c] = due_head_[slot];
    due_head_[slot] = static_cast<std::uint16_t>(c);
  }
  void sweep_due(std::int32_t x) noexcept {
    const std::int32_t slot = x & (RingRows - 1);
    std::uint16_t c = due_head_[slot];
    due_head_[slot] = no_column;
    while (c != no_column) {
      const std::uint16_t next = due_next_[c];
      listed_[c] = 0;
      if (state_[c] == phase::falling) {
        if (due_[c] == x) emit(c);
        else link(c, due_[c]);  // due_[c] > x: it fell again (class comment above)
      }
      c = next;
    }
  }

  // Region [b_, d_] of column c is final: centred now, or, when the estimator reads rows past
  // it that have not arrived (robust), once they have (sweep; finish). A region still waiting
  // is centred first, with the rows there are, so that the column's regions stay in order.
  void emit(std::int32_t c) noexcept {
    state_[c] = phase::idle;
    quick_[c] = 0;
    if (halo_margin(cfg_) == 0) centre_region(c, b_[c], d_[c]);
    else emit_or_wait(c);
  }
  RIDGELINE_NOINLINE void emit_or_wait(std::int32_t c) noexcept {
    const std::int32_t m = halo_margin(cfg_);
    if (pending_[c]) centre_pending(c);
    if (d_[c] + m <= rows_ - 1) {
      centre_region(c, b_[c], d_[c]);
      return;
    }
    pending_[c] = 1;
    pending_b_[c] = b_[c];
    pending_d_[c] = d_[c];
  }
  void centre_pending(std::int32_t c) noexcept {
    pending_[c] = 0;
    centre_region(c, pending_b_[c], pending_d_[c]);
  }

  RIDGELINE_NOINLINE void centre_region(std::int32_t c, std::int32_t b, std::int32_t d) noexcept {
    if (d - b + 1 > cfg_.max_region_width_px) {
      ++drops_.regions_too_wide;
      return;
    }
    // centre_estimator::cog over the whole region (centroid_half_window_px 0) as region_centre
    // takes it on centre_window's window, straight down column c in the ring instead: the
    // floor from rows b - 1 and d + 1 (row b, row d at the column's ends, as the window's ends
    // clip it), region_centroid's sums over rows b .. d in at most two runs (the ring wraps
    // once at most), the candidate as centre_window makes it. A saturated region (its
    // half-level crossings read the pixels around them) is left to centre_window.
    if (cog_in_ring_) {
      const std::ptrdiff_t stride = stride_;
      const std::int32_t first = b & (RingRows - 1);
      const Pixel* const top = ring_ + c;  // column c of the ring's first row
      const Pixel* p = top + first * stride;
      const std::uint32_t left_dn = b > 0 ? (first > 0 ? p[-stride] : top[(RingRows - 1) * stride]) : *p;
      const std::uint32_t right_dn = ring_row(d + 1 < rows_ ? d + 1 : d)[c];
      const std::uint32_t floor_dn = left_dn > right_dn ? left_dn : right_dn;
      const std::int32_t n = d - b + 1;
      const std::int32_t run = n < RingRows - first ? n : RingRows - first;
      std::uint32_t sum_w = 0, moment = 0, peak_dn = 0;
      auto sum_region = [&](auto weight_of) noexcept {
        detail::centroid_sums<decltype(weight_of)> sums{weight_of, floor_dn, weight_of(floor_dn)};
        for (const Pixel* const end = p + run * stride; p != end; p += stride) sums.add(*p);
        if (run < n)
          for (const Pixel *q = top, *const end = top + (n - run) * stride; q != end; q += stride) sums.add(*q);
        sum_w = sums.sum_w(static_cast<std::uint32_t>(n));
        moment = sums.moment(static_cast<std::uint32_t>(n));
        peak_dn = sums.peak_dn();
      };
      // 8-bit data: the table read directly (detail::with_weight_of), found at start().
      const std::uint16_t* const table = table_;
      if (table != nullptr) sum_region([table](std::uint32_t v) noexcept { return static_cast<std::uint32_t>(table[v]); });
      else sum_region(weight_);
      if (sum_w == 0) {
        ++drops_.regions_flat;
        return;
      }
      if (peak_dn < saturation_dn_ || floor_dn >= saturation_dn_) {
        const subpixel x = detail::centroid_from_sums(b, sum_w, moment);
        add_candidate(c, b, d,
                      candidate{x, b, static_cast<std::uint16_t>(n), static_cast<std::uint16_t>(peak_dn), x, 0, 0});
        return;
      }
    }
    centre_by_window(c, b, d);
  }

  // centre_region by centre_window.
  RIDGELINE_NOINLINE void centre_by_window(std::int32_t c, std::int32_t b, std::int32_t d) noexcept {
    candidate cand;
    if (!centre_window(c, b, d, cand)) {
      ++drops_.regions_flat;
      return;
    }
    add_candidate(c, b, d, cand);
  }

  // The centre of region [b, d] of column c by cfg_.centre, over a window gathered down the
  // column (the line extractor's region_centre or region_centre_two on it). False: flat.
  bool centre_window(std::int32_t c, std::int32_t b, std::int32_t d, candidate& out) noexcept {
    // Rows b - e0 .. d + e0 of column c, e0 = max(1, margin): a (b >= 1 always) and e (the
    // falling sample) exist, and so do the margin's rows (two_margin <= mean_filter / 2 + 1;
    // the column's end, rows_, clips them at finish() as the line's end clips them in the line
    // extractor). The window starts at row `base`.
    const std::int32_t m = two_margin(cfg_) > halo_margin(cfg_) ? two_margin(cfg_) : halo_margin(cfg_);
    const std::int32_t e0 = m > 1 ? m : 1;
    const std::int32_t base = b - e0 > 0 ? b - e0 : 0;
    const std::int32_t top = d + e0 < rows_ - 1 ? d + e0 : rows_ - 1;
    Pixel window[max_region_width_limit_px + 2 * 9];
    const std::int32_t n = top - base + 1;
    {  // down the column, in at most two runs (the ring wraps once at most: n <= RingRows)
      const std::int32_t first = base & (RingRows - 1);
      const std::int32_t run = n < RingRows - first ? n : RingRows - first;
      const Pixel* p = ring_row(first) + c;
      for (std::int32_t i = 0; i < run; ++i, p += stride_) window[i] = *p;
      p = ring_ + c;
      for (std::int32_t i = run; i < n; ++i, p += stride_) window[i] = *p;
    }
    candidate cand{};
    if (RIDGELINE_ENABLE_CENTRE_FIT != 0 && cfg_.centre == centre_estimator::two) {
      sampled_px_ = width_;  // sample_[c] may change (reset at the next start())
      if (!detail::region_centre_two(window, n, b - base, d - base, cfg_, weight_, saturation_dn_, two_width_, cand,
                                     drops_, sample_[c]))
        return false;
      cand.second_x = subpixel::from_q8(cand.second_x.q8 + base * subpixel::one_px_q8);
    } else {
      std::uint32_t peak = 0;
      if (!detail::region_centre(window, n, b - base, d - base, cfg_, weight_, saturation_dn_, cand.x, &peak))
        return false;
      cand.peak_dn = static_cast<std::uint16_t>(peak);
      cand.second_x = subpixel::from_q8(cand.x.q8 + base * subpixel::one_px_q8);
    }
    cand.x = subpixel::from_q8(cand.x.q8 + base * subpixel::one_px_q8);
    cand.first_px = b;
    cand.width_px = static_cast<std::uint16_t>(d - b + 1);
    out = cand;
    return true;
  }

  // Region [b, d]'s candidate into column c's list (insert_candidate: x order, the dimmest
  // dropped when full), its record following it.
  void add_candidate(std::int32_t c, std::int32_t b, std::int32_t d, const candidate& cand) noexcept {
    // Room, and no candidate to the right of it (regions come in order): insert_candidate
    // appends it and moves nothing, neither candidates nor their records. Its record is
    // written whole when its rows have arrived (record_region), always before finish() reads it.
    const std::size_t had = count_[c];
    if (had < MaxCandidates && (had == 0 || !(cand.x < cands_[c][had - 1].x))) {
      detail::store_candidate(cand, cands_[c][had]);
      count_[c] = static_cast<std::uint8_t>(had + 1);
      if constexpr (records) queue_record(c, b, d);
      return;
    }
    insert_candidate(c, b, d, cand);
  }
  RIDGELINE_NOINLINE void insert_candidate(std::int32_t c, std::int32_t b, std::int32_t d,
                                           const candidate& cand) noexcept {
    vector_ref<candidate> list(cands_[c], MaxCandidates, count_[c]);
    candidate_counts counts{};
    std::int32_t before[rec_cands] = {};  // the records follow their candidates (by first pixel)
    const std::size_t had = count_[c];
    if constexpr (records)
      for (std::size_t k = 0; k < had; ++k) before[k] = cands_[c][k].first_px;
    detail::insert_candidate(list, cand, counts);
    count_[c] = static_cast<std::uint8_t>(list.size());
    if (counts.dropped_full != 0 && dropped_[c] < 0xFFFFu) ++dropped_[c];
    if constexpr (records) {
      stored_record moved[rec_cands];
      for (std::size_t k = 0; k < count_[c]; ++k) {
        detail::clear_record_fields(moved[k]);
        for (std::size_t j = 0; j < had; ++j)
          if (before[j] == cands_[c][k].first_px) detail::copy_record(rec_[c][j], moved[k]);
      }
      for (std::size_t k = 0; k < count_[c]; ++k) detail::copy_record(moved[k], rec_[c][k]);
      queue_record(c, b, d);
    }
  }

  extractor_config cfg_{};
  stripe_extractor<Pixel, MaxCandidates> select_{};
  stripe_width_tracker two_width_{};
  density_weight<Pixel> weight_{max_bit_depth<Pixel>()};
  const std::uint16_t* table_ = nullptr;  // weight_.direct_table()
  bool cog_in_ring_ = false;              // cog over the whole region: centre_region's own way
  std::uint32_t saturation_dn_ = 0;
  std::int32_t width_ = 0;
  int bit_depth_ = 8;
  std::int32_t rows_ = 0;
  bool open_ = false;
  bool configured_ = false;
  candidate_counts drops_{};
  // The ring: RingRows rows of stride_ pixels, the frame's width rounded up to a cache line plus
  // one line, so that a column's window down the ring (centre_region) falls in as many cache
  // sets as it has rows: at a stride of a multiple of 4 KiB (MaxWidth 2048 or 4096 bytes, say)
  // every row of a column maps to the same L1 set and the window's reads miss (a 1280 x 256
  // scan frame of the head, extracted again and again by a 4096-wide stream: 111 -> 70 us, by
  // a timing program, before issue 16's per-column cuts).
  static constexpr std::int32_t line_px = static_cast<std::int32_t>(64 / sizeof(Pixel));
  static constexpr std::int32_t ring_stride(std::int32_t width_px) noexcept {
    return (width_px + line_px - 1) / line_px * line_px + line_px;
  }
  Pixel* ring_row(std::int32_t r) noexcept { return ring_ + static_cast<std::size_t>(r & (RingRows - 1)) * static_cast<std::size_t>(stride_); }
  std::int32_t stride_ = ring_stride(MaxWidth);
  alignas(64) Pixel ring_[static_cast<std::size_t>(RingRows) * static_cast<std::size_t>(ring_stride(MaxWidth))] = {};
  candidate cands_[MaxWidth][MaxCandidates] = {};
  std::uint8_t count_[MaxWidth] = {};
  std::uint16_t dropped_[MaxWidth] = {};  // buffer-full drops per column (saturating)
  std::uint8_t listed_[MaxWidth] = {};    // on the active list
  detail::width_sample sample_[MaxWidth] = {};  // centre_estimator::two: each column's width sample
  std::int32_t sampled_px_ = 0;                 // sample_[0 .. sampled_px_) may not be reset
  phase state_[MaxWidth] = {};
  // What apply() tells an event by: b + max_region_width_px while rising (a rise before it
  // does nothing), -(b + max_region_width_px) while falling (a fall up to it moves d), 0 idle
  // (rows are from 1: anything goes to rising() and falling()).
  std::int32_t quick_[MaxWidth] = {};
  std::int32_t b_[MaxWidth] = {};
  std::int32_t d_[MaxWidth] = {};
  std::uint8_t pending_[MaxWidth] = {};  // robust: a final region waits for the rows past it
  std::int32_t pending_b_[MaxWidth] = {};
  std::int32_t pending_d_[MaxWidth] = {};
  std::uint16_t active_[MaxWidth] = {};
  std::int32_t active_count_ = 0;
  // The wheel (schedule()): whether this frame uses it, each column's due sample, the buckets'
  // first columns and each column's next one in its bucket.
  static constexpr std::uint16_t no_column = 0xFFFFu;
  bool wheel_ = false;
  std::int32_t due_[MaxWidth] = {};
  std::uint16_t due_head_[RingRows] = {};
  std::uint16_t due_next_[MaxWidth] = {};
  // The threshold: K of this frame, the measured one for the next, the meter and the largest
  // sampled step of each sampled column.
  std::int32_t k_dn_ = 12;
  std::int32_t next_k_dn_ = 0;
  int next_k_bits_ = 0;
  bool measure_ = false;
  threshold_estimate measured_{};
  noise_meter meter_{};
  alignas(64) Pixel col_peak_[MaxWidth] = {};  // read and written a vector at a time, as the ring's rows
  // Records: the margin, each candidate's record, the regions waiting for their rows, and the
  // choice of each column at finish().
  std::int32_t margin_ = 2;
  stored_record rec_[rec_cols][rec_cands] = {};
  std::int32_t rec_b_[rec_cols][rec_queue] = {};
  std::int32_t rec_d_[rec_cols][rec_queue] = {};
  std::uint8_t rec_wait_[rec_cols] = {};
  std::int16_t chosen_[rec_cols] = {};
  // The records' wheel (link_record): whether a column is in a bucket, the buckets' first
  // columns and each column's next one.
  std::uint8_t rec_listed_[rec_cols] = {};
  std::uint16_t rec_due_head_[RingRows] = {};
  std::uint16_t rec_due_next_[rec_cols] = {};
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_COLUMN_STREAM_HPP
