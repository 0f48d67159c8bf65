// ridgeline: laser separation by keyframe restoration over a ring of K frames (seed section 3.3).
//
// The seed, for a keyframe j: find the distorted area of j by per-channel thresholds
// (distortion_area.hpp); take the pair (j-1, j+1) and test whether their distorted areas
// intersect j's; while they do, widen the pair to (j-2, j+2), (j-3, j+3), ...; then replace
// j's distorted area by the average of the pair's pixels there (the restored background) and
// subtract the restored keyframe from the original: the laser-only image.
//
// Here:
// - The test is made per image row: row y of j is restored from the nearest frames whose
//   distorted spans in row y do not intersect j's. With pair_search::symmetric (the default,
//   the seed's reading) k grows until j-k and j+k are both clean in that row; with
//   pair_search::independent each side takes its own nearest clean frame. Per row is the seed's
//   area test restricted to the pixels that are restored, so one bent row does not push the
//   whole frame to a wider pair.
// - At the ends of the sweep (or of the ring) where one side has no frame, or where no symmetric
//   pair is clean within the ring, the row is restored from the nearest clean frame of each side
//   found (one side if that is all there is). A row with no clean frame within the ring keeps
//   frame j's pixels as its background, gets a zero laser row (no laser is invented) and is
//   reported (row_outcome::no_clean_neighbour, counted).
// - The laser-only grey image is max(frame - background, 0) per channel, combined with the
//   laser's colour weights (laser_value, distortion_area.hpp), in the frame's sample type and
//   bit depth, and by default divided by the restored background (albedo_normalisation: the
//   texture's albedo cancels; not in the seed). It is zero outside the distorted spans.
// - The reference of the distortion test (running_minimum) is the per-pixel minimum of every
//   frame pushed so far; the first R/2 + 1 frames are tested against the minimum of all of them,
//   once they are in.
//
// Streaming: push() takes the frames in order and emits separated frame j through the sink once
// frame j + R/2 has arrived (latency R/2 frames for a ring of R <= K frames); flush() at the end
// of the sweep emits the rest. The ring holds the last R frames; frame j can look R/2 frames ahead
// and R - 1 - R/2 back.
// Memory is the caller's (separation_buffers, sizes from keyframe_separator::sizes_for):
// K frames, the reference, the span lists, the background and laser outputs. No heap.
#ifndef RIDGELINE_SWEEP_SEPARATION_HPP
#define RIDGELINE_SWEEP_SEPARATION_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sweep/distortion_area.hpp"

namespace ridgeline {
namespace sweep {

/// How the clean frames of a row are searched.
enum class pair_search : std::uint8_t {
  symmetric = 0,  ///< the seed: the smallest k with j-k and j+k both clean (fallback: see above)
  independent,    ///< the nearest clean frame on each side separately
};

/// What became of one row of a separated frame.
enum class row_outcome : std::uint8_t {
  undistorted = 0,     ///< no distorted pixel: background = frame, laser = 0
  restored_pair,       ///< restored from one clean frame on each side (averaged)
  restored_one_side,   ///< restored from the one clean frame found (an end of the sweep)
  no_clean_neighbour,  ///< no clean frame within the ring: background = frame, laser = 0
};

/// The settings of the keyframe separation.
struct keyframe_config {
  separation_thresholds thresholds{};
  pair_search search = pair_search::symmetric;
  laser_weights weights{};
  /// Frames in the ring, 3..K (the separator's capacity); 0 = K.
  int ring_frames = 0;
  /// The laser-only image divided by the restored background (distortion_area.hpp).
  albedo_normalisation normalisation{};
};

/// invalid_argument for a value outside its documented range.
constexpr status validate(const keyframe_config& c) noexcept {
  if (validate(c.thresholds) != status::ok || validate(c.normalisation) != status::ok) return status::invalid_argument;
  std::int32_t s = 0;
  for (int k = 0; k < 3; ++k) {
    if (c.weights.q8[k] < 0 || c.weights.q8[k] > 256) return status::invalid_argument;
    s += c.weights.q8[k];
  }
  return s > 0 ? status::ok : status::invalid_argument;
}

/// Caller storage of a separator. Each pointer with its capacity in elements; sizes_for()
/// gives what a frame size needs.
template <typename Pixel>
struct separation_buffers {
  Pixel* frames = nullptr;            ///< K frames, interleaved RGB, 3 * width * height each
  std::size_t frames_count = 0;
  Pixel* reference = nullptr;         ///< 3 * width * height
  std::size_t reference_count = 0;
  row_span* spans = nullptr;          ///< K * height * MaxSpans
  std::size_t spans_count = 0;
  std::uint8_t* span_counts = nullptr;  ///< K * height
  std::size_t span_counts_count = 0;
  Pixel* background = nullptr;        ///< 3 * width * height (the emitted background)
  std::size_t background_count = 0;
  Pixel* laser = nullptr;             ///< width * height (the emitted laser-only image)
  std::size_t laser_count = 0;
  row_outcome* rows = nullptr;        ///< height (the emitted row outcomes)
  std::size_t rows_count = 0;
};

/// The element counts of separation_buffers for a frame size.
struct separation_sizes {
  std::size_t frames = 0, reference = 0, spans = 0, span_counts = 0, background = 0, laser = 0, rows = 0;
};

/// One separated frame, valid during the sink call.
template <typename Pixel>
struct separated_frame {
  std::int32_t frame = 0;            ///< index of the frame in push order (0 = first)
  rgb_view<Pixel> background{};      ///< restored background (RGB order)
  image_view<Pixel> laser{};         ///< laser-only grey image
  const row_outcome* rows = nullptr; ///< one per image row
  std::int32_t rows_without_clean = 0;
};

/// Counters since configure().
struct separation_counters {
  std::uint32_t frames_in = 0;
  std::uint32_t frames_out = 0;
  std::uint32_t rows_distorted = 0;        ///< emitted rows with a distorted span
  std::uint32_t rows_restored_pair = 0;
  std::uint32_t rows_restored_one_side = 0;
  std::uint32_t rows_without_clean = 0;    ///< emitted rows with no clean frame in the ring
  std::uint32_t rows_span_merged = 0;      ///< tested rows with more runs than MaxSpans
};

/// The keyframe separator. K frames in the ring at most (3..64; keyframe_config::ring_frames), MaxWidth pixels per row at most,
/// MaxSpans distorted spans per row.
template <typename Pixel, int K = 8, std::int32_t MaxWidth = 4096, std::size_t MaxSpans = 4>
class keyframe_separator {
  static_assert(is_pixel<Pixel>::value, "keyframe_separator reads 8-bit or 16-bit samples.");
  static_assert(K >= 3 && K <= 64, "the ring holds 3 to 64 frames");
  static_assert(MaxWidth >= 1 && MaxWidth <= 65535, "rows up to 65535 px");
  static_assert(MaxSpans >= 1 && MaxSpans <= 255, "1 to 255 spans per row");

 public:
  /// The ring's capacity (keyframe_config::ring_frames may use fewer).
  static constexpr int capacity_frames = K;
  /// Frames of look-ahead, R / 2 for a ring of R frames: the latency of push().
  int lookahead() const noexcept { return r_ / 2; }
  int ring_frames() const noexcept { return r_; }

  /// The buffer sizes for a frame size and a ring of `ring_frames` frames (0 = K).
  static constexpr separation_sizes sizes_for(std::int32_t width_px, std::int32_t height_px,
                                              int ring_frames = 0) noexcept {
    const std::size_t r = static_cast<std::size_t>(ring_frames <= 0 || ring_frames > K ? K : ring_frames);
    const std::size_t px = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
    separation_sizes s;
    s.frames = 3 * px * r;
    s.reference = 3 * px;
    s.spans = r * static_cast<std::size_t>(height_px) * MaxSpans;
    s.span_counts = r * static_cast<std::size_t>(height_px);
    s.background = 3 * px;
    s.laser = px;
    s.rows = static_cast<std::size_t>(height_px);
    return s;
  }

  /// Starts a sweep of frames of this size and bit depth. invalid_argument for a bad config, a
  /// size below 1 x 1, a bad bit depth, or a null or short buffer; too_large for a width above
  /// MaxWidth. Resets the counters.
  status configure(const keyframe_config& cfg, std::int32_t width_px, std::int32_t height_px, int bit_depth,
                   const separation_buffers<Pixel>& buf) noexcept {
    if (validate(cfg) != status::ok) return status::invalid_argument;
    if (cfg.ring_frames != 0 && (cfg.ring_frames < 3 || cfg.ring_frames > K)) return status::invalid_argument;
    if (width_px < 1 || height_px < 1 || bit_depth < 1 || bit_depth > max_bit_depth<Pixel>())
      return status::invalid_argument;
    if (width_px > MaxWidth) return status::too_large;
    const separation_sizes s = sizes_for(width_px, height_px, cfg.ring_frames);
    if (buf.frames == nullptr || buf.frames_count < s.frames || buf.reference == nullptr ||
        buf.reference_count < s.reference || buf.spans == nullptr || buf.spans_count < s.spans ||
        buf.span_counts == nullptr || buf.span_counts_count < s.span_counts || buf.background == nullptr ||
        buf.background_count < s.background || buf.laser == nullptr || buf.laser_count < s.laser ||
        buf.rows == nullptr || buf.rows_count < s.rows)
      return status::invalid_argument;
    cfg_ = cfg;
    r_ = cfg.ring_frames == 0 ? K : cfg.ring_frames;
    w_ = width_px;
    h_ = height_px;
    bits_ = bit_depth;
    max_dn_ = (1 << bit_depth) - 1;
    norm_ = make_normaliser(cfg.normalisation, bit_depth);
    buf_ = buf;
    frame_samples_ = 3 * static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_);
    pushed_ = 0;
    emitted_ = 0;
    open_ = true;
    counters_ = separation_counters{};
    return status::ok;
  }

  /// Takes the next frame (copied into the ring) and emits the frames that are ready.
  /// out_of_order before configure() or after flush(); invalid_argument for a frame whose size
  /// or bit depth differs from configure()'s (nothing taken).
  template <typename Sink>
  status push(rgb_view<Pixel> frame, Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    if (frame.width_px() != w_ || frame.height_px() != h_ || frame.bit_depth() != bits_ || frame.data() == nullptr)
      return status::invalid_argument;
    Pixel* dst = slot_frame(pushed_);
    for (std::int32_t y = 0; y < h_; ++y) {
      const Pixel* src = frame.row_ptr(y);
      Pixel* d = dst + static_cast<std::size_t>(y) * 3 * static_cast<std::size_t>(w_);
      if (frame.order() == rgb_order::rgb) {
        std::memcpy(d, src, sizeof(Pixel) * 3 * static_cast<std::size_t>(w_));
      } else {
        for (std::int32_t x = 0; x < w_; ++x) {
          d[3 * x] = src[3 * x + 2];
          d[3 * x + 1] = src[3 * x + 1];
          d[3 * x + 2] = src[3 * x];
        }
      }
    }
    return accept(sink);
  }

  /// push() for a planar frame (copied into the ring interleaved).
  template <typename Sink>
  status push(planar_rgb_view<Pixel> frame, Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    if (frame.width_px() != w_ || frame.height_px() != h_ || frame.bit_depth() != bits_)
      return status::invalid_argument;
    Pixel* dst = slot_frame(pushed_);
    for (int c = 0; c < 3; ++c) {
      const image_view<Pixel> p = frame.plane(static_cast<rgb_channel>(c));
      if (p.data() == nullptr) return status::invalid_argument;
      for (std::int32_t y = 0; y < h_; ++y) {
        const Pixel* src = p.row_ptr(y);
        Pixel* d = dst + static_cast<std::size_t>(y) * 3 * static_cast<std::size_t>(w_) + c;
        for (std::int32_t x = 0; x < w_; ++x) d[3 * x] = src[x];
      }
    }
    return accept(sink);
  }

  /// Ends the sweep: emits every frame not yet emitted (their look-ahead is what arrived).
  /// out_of_order before configure() or twice. configure() starts the next sweep.
  template <typename Sink>
  status flush(Sink&& sink) noexcept {
    if (!open_) return status::out_of_order;
    open_ = false;
    if (pushed_ > 0 && pushed_ < fill_frames()) test_fill();
    while (emitted_ < pushed_) emit(emitted_, sink);
    return status::ok;
  }

  const separation_counters& counters() const noexcept { return counters_; }
  const keyframe_config& config() const noexcept { return cfg_; }

  /// The distorted spans of frame `frame` in row y (the frame must still be in the ring and
  /// tested); count 0 otherwise.
  std::size_t spans_of(std::int32_t frame, std::int32_t y, const row_span*& out) const noexcept {
    if (frame < 0 || frame >= pushed_ || frame < pushed_ - r_ || y < 0 || y >= h_ || !tested(frame)) {
      out = nullptr;
      return 0;
    }
    out = slot_spans(frame, y);
    return *slot_count(frame, y);
  }

 private:
  std::int32_t fill_frames() const noexcept { return lookahead() + 1; }
  bool tested(std::int32_t frame) const noexcept { return pushed_ >= fill_frames() || !open_ || frame < 0; }

  Pixel* slot_frame(std::int32_t frame) const noexcept {
    return buf_.frames + static_cast<std::size_t>(frame % r_) * frame_samples_;
  }
  row_span* slot_spans(std::int32_t frame, std::int32_t y) const noexcept {
    return buf_.spans + (static_cast<std::size_t>(frame % r_) * static_cast<std::size_t>(h_) + static_cast<std::size_t>(y)) * MaxSpans;
  }
  std::uint8_t* slot_count(std::int32_t frame, std::int32_t y) const noexcept {
    return buf_.span_counts + static_cast<std::size_t>(frame % r_) * static_cast<std::size_t>(h_) + static_cast<std::size_t>(y);
  }

  template <typename Sink>
  status accept(Sink& sink) noexcept {
    const std::int32_t n = pushed_++;
    ++counters_.frames_in;
    const bool running = cfg_.thresholds.reference == distortion_reference::running_minimum;
    const Pixel* f = slot_frame(n);
    if (n < fill_frames()) {
      // Fill: the reference is the minimum of the first H + 1 frames, then they are tested.
      if (running) {
        if (n == 0) {
          std::memcpy(buf_.reference, f, sizeof(Pixel) * frame_samples_);
        } else {
          min_into(buf_.reference, f, frame_samples_);
        }
      }
      if (n == fill_frames() - 1) test_fill();
    } else {
      // Steady state: the test against the minimum of all frames before, fused with its update
      // (frame - min(ref, frame) = max(frame - ref, 0)).
      test_frame(n, true);
    }
    if (pushed_ >= fill_frames())
      while (emitted_ + lookahead() < pushed_) emit(emitted_, sink);
    return status::ok;
  }

  static void min_into(Pixel* ref, const Pixel* f, std::size_t count) noexcept {
    for (std::size_t i = 0; i < count; ++i) ref[i] = f[i] < ref[i] ? f[i] : ref[i];
  }

  void test_fill() noexcept {
    for (std::int32_t i = 0; i < pushed_; ++i) test_frame(i, false);
  }

  // Distorted spans of frame n, against the reference (updated with the frame when `update`).
  void test_frame(std::int32_t n, bool update) noexcept {
    const separation_thresholds& t = cfg_.thresholds;
    const bool running = t.reference == distortion_reference::running_minimum;
    Pixel* f = slot_frame(n);
    const std::ptrdiff_t stride = 3 * static_cast<std::ptrdiff_t>(w_);
    const channel_levels lv = frame_levels(f, running ? buf_.reference : nullptr, w_, h_, stride, bits_, t);
    // The mask rows are kept in a ring of 2m + 1 rows; row yo's spans come from the union of
    // rows yo - m .. yo + m (the vertical margin), m rows after row yo + m was tested.
    const std::int32_t m = t.vertical_margin_px;
    const std::int32_t ring = 2 * m + 1;
    for (std::int32_t y = 0; y < h_ + m; ++y) {
      if (y < h_) {
        const Pixel* row = f + y * stride;
        Pixel* ref = running ? buf_.reference + y * stride : nullptr;
        distortion_mask_row(row, ref, w_, lv, t.laser_channels, t.combine, mask_rows_[y % ring]);
        if (update && running) min_into(ref, row, static_cast<std::size_t>(stride));
      }
      const std::int32_t yo = y - m;
      if (yo < 0) continue;
      const std::uint8_t* mask = mask_rows_[yo % ring];
      if (m > 0) {
        const std::int32_t a = yo - m < 0 ? 0 : yo - m, b = yo + m >= h_ ? h_ - 1 : yo + m;
        std::memcpy(mask_, mask_rows_[a % ring], static_cast<std::size_t>(w_));
        for (std::int32_t k = a + 1; k <= b; ++k) {
          const std::uint8_t* src = mask_rows_[k % ring];
          for (std::int32_t x = 0; x < w_; ++x) mask_[x] = static_cast<std::uint8_t>(mask_[x] | src[x]);
        }
        mask = mask_;
      }
      bool merged = false;
      const std::size_t ns = spans_from_mask<MaxSpans>(mask, w_, t.margin_px, slot_spans(n, yo), merged);
      *slot_count(n, yo) = static_cast<std::uint8_t>(ns);
      if (merged) ++counters_.rows_span_merged;
    }
  }

  // Is frame m clean in row y against j's spans?
  bool clean(std::int32_t m, std::int32_t y, const row_span* js, std::size_t nj) const noexcept {
    return !spans_intersect(js, nj, slot_spans(m, y), *slot_count(m, y));
  }

  template <typename Sink>
  void emit(std::int32_t j, Sink& sink) noexcept {
    const std::int32_t oldest = pushed_ - r_ < 0 ? 0 : pushed_ - r_;
    const std::int32_t newest = pushed_ - 1;
    const Pixel* fj = slot_frame(j);
    const std::size_t row_samples = 3 * static_cast<std::size_t>(w_);
    std::int32_t without = 0;
    for (std::int32_t y = 0; y < h_; ++y) {
      const Pixel* frow = fj + static_cast<std::size_t>(y) * row_samples;
      Pixel* brow = buf_.background + static_cast<std::size_t>(y) * row_samples;
      Pixel* lrow = buf_.laser + static_cast<std::size_t>(y) * static_cast<std::size_t>(w_);
      std::memcpy(brow, frow, sizeof(Pixel) * row_samples);
      std::memset(lrow, 0, sizeof(Pixel) * static_cast<std::size_t>(w_));
      const row_span* js = slot_spans(j, y);
      const std::size_t nj = *slot_count(j, y);
      if (nj == 0) {
        buf_.rows[y] = row_outcome::undistorted;
        continue;
      }
      ++counters_.rows_distorted;
      // The search: nearest clean frame per side (kl, kr), and the smallest symmetric k.
      std::int32_t kl = 0, kr = 0, ks = 0;
      const std::int32_t kmax = r_;
      for (std::int32_t k = 1; k < kmax; ++k) {
        const bool has_l = j - k >= oldest, has_r = j + k <= newest;
        if (!has_l && !has_r) break;
        const bool cl = has_l && clean(j - k, y, js, nj);
        const bool cr = has_r && clean(j + k, y, js, nj);
        if (cl && kl == 0) kl = k;
        if (cr && kr == 0) kr = k;
        if (cl && cr) {
          ks = k;
          break;
        }
        if (cfg_.search == pair_search::independent && (kl != 0 || !has_l) && (kr != 0 || !has_r)) break;
      }
      std::int32_t a = 0, b = 0;  // the frames used (offsets), 0 = none
      if (cfg_.search == pair_search::symmetric && ks != 0) {
        a = -ks;
        b = ks;
      } else {
        a = kl != 0 ? -kl : 0;
        b = kr;
      }
      if (a == 0 && b == 0) {
        buf_.rows[y] = row_outcome::no_clean_neighbour;
        ++without;
        continue;
      }
      const Pixel* pa = a != 0 ? slot_frame(j + a) + static_cast<std::size_t>(y) * row_samples : nullptr;
      const Pixel* pb = b != 0 ? slot_frame(j + b) + static_cast<std::size_t>(y) * row_samples : nullptr;
      const bool pair = pa != nullptr && pb != nullptr;
      buf_.rows[y] = pair ? row_outcome::restored_pair : row_outcome::restored_one_side;
      if (pair) {
        ++counters_.rows_restored_pair;
      } else {
        ++counters_.rows_restored_one_side;
      }
      const Pixel* one = pa != nullptr ? pa : pb;
      for (std::size_t s = 0; s < nj; ++s) {
        const std::size_t x0 = 3 * static_cast<std::size_t>(js[s].x0), x1 = 3 * static_cast<std::size_t>(js[s].x1);
        if (pair) {
          for (std::size_t i = x0; i < x1; ++i)
            brow[i] = static_cast<Pixel>((static_cast<std::uint32_t>(pa[i]) + pb[i] + 1u) >> 1);
        } else {
          for (std::size_t i = x0; i < x1; ++i) brow[i] = one[i];
        }
        for (std::size_t x = js[s].x0; x < js[s].x1; ++x)
          lrow[x] = normalised_laser(laser_value(frow + 3 * x, brow + 3 * x, cfg_.weights, max_dn_), brow + 3 * x, norm_);
      }
    }
    counters_.rows_without_clean += static_cast<std::uint32_t>(without);
    separated_frame<Pixel> out;
    out.frame = j;
    out.background = rgb_view<Pixel>(buf_.background, w_, h_, 3 * w_, bits_, rgb_order::rgb);
    out.laser = image_view<Pixel>(buf_.laser, w_, h_, w_, bits_);
    out.rows = buf_.rows;
    out.rows_without_clean = without;
    ++emitted_;
    ++counters_.frames_out;
    sink(static_cast<const separated_frame<Pixel>&>(out));
  }

  keyframe_config cfg_{};
  separation_buffers<Pixel> buf_{};
  std::size_t frame_samples_ = 0;
  std::int32_t w_ = 0, h_ = 0;
  int bits_ = 8;
  std::int32_t max_dn_ = 255;
  normaliser norm_{};
  std::int32_t pushed_ = 0, emitted_ = 0;
  int r_ = K;
  bool open_ = false;
  separation_counters counters_{};
  std::uint8_t mask_[MaxWidth] = {};
  std::uint8_t mask_rows_[2 * max_vertical_margin_px + 1][MaxWidth] = {};
};

/// The extractor settings for a laser-only image: the defaults with the given axis, the
/// gradient threshold K = 4 DN of an 8-bit image scaled to the bit depth (the laser-only image
/// has a background of 0 and about 1 DN of noise; the default 12 DN, made for a stripe on a lit
/// scene, loses the dim rows of a sweep: 51 % of the compact shell's rows found against 98.6 %
/// at 4, bench_sweep_separation --quick), and no gap repair
/// (max_gap_lines 0: an interpolated point would be invented where the laser is occluded or
/// where a row had no clean neighbour).
inline extractor_config separated_extractor_config(stripe_axis axis, int bit_depth) noexcept {
  extractor_config c;
  c.axis = axis;
  c.gradient_threshold_dn = 4 << (bit_depth > 8 ? bit_depth - 8 : 0);
  c.max_gap_lines = 0;
  return c;
}

/// Extraction on a separated frame (the first half of item 3): the existing extractor on the
/// laser-only image, one stripe_point per image row (axis rows) or column (axis cols), into
/// out[0 .. lines). With axis rows a row without a clean neighbour gets no point, even where
/// the extractor's gap repair would have bridged it (no laser is invented). Returns the
/// extractor's status.
template <typename Pixel, std::int32_t MaxColumnLength, std::size_t MaxCandidates>
status extract_separated(frame_extractor<Pixel, MaxColumnLength, MaxCandidates>& ex, const separated_frame<Pixel>& f,
                         stripe_point* out, std::size_t out_count) noexcept {
  const status s = ex.extract(f.laser, out, out_count);
  if (s != status::ok) return s;
  if (ex.config().axis == stripe_axis::rows && f.rows != nullptr)
    for (std::int32_t y = 0; y < f.laser.height_px(); ++y)
      if (f.rows[y] == row_outcome::no_clean_neighbour) out[y] = stripe_point{};
  return status::ok;
}

/// Separation + extraction per frame: pushes frames into a separator and, for every separated
/// frame, runs extract_separated into the caller's points (one per line) and calls
/// sink(const separated_frame<Pixel>&, const stripe_point* points, std::size_t lines, status).
template <typename Separator, typename Extractor>
class separating_extractor {
 public:
  separating_extractor(Separator& sep, Extractor& ex, stripe_point* points, std::size_t points_count) noexcept
      : sep_(sep), ex_(ex), points_(points), count_(points_count) {}

  template <typename View, typename Sink>
  status push(View frame, Sink&& sink) noexcept {
    auto on = [&](const auto& f) noexcept { deliver(f, sink); };
    return sep_.push(frame, on);
  }
  template <typename Sink>
  status flush(Sink&& sink) noexcept {
    auto on = [&](const auto& f) noexcept { deliver(f, sink); };
    return sep_.flush(on);
  }

 private:
  template <typename Frame, typename Sink>
  void deliver(const Frame& f, Sink& sink) noexcept {
    const bool rows = ex_.config().axis == stripe_axis::rows;
    const std::size_t lines = static_cast<std::size_t>(rows ? f.laser.height_px() : f.laser.width_px());
    const status s = extract_separated(ex_, f, points_, count_);
    sink(f, points_, lines, s);
  }
  Separator& sep_;
  Extractor& ex_;
  stripe_point* points_;
  std::size_t count_;
};

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_SEPARATION_HPP
