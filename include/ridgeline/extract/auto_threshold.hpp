// ridgeline: the automatic gradient threshold (threshold_mode::automatic): K of equation 7 from
// the noise and the stripe contrast measured on a frame.
//
// Equation 7 on the mean-filtered line is the step test I[x+h] - I[x-1-h] >= K w on raw pixels
// w = 2h + 1 apart (candidate_finder.hpp). So the noise that matters is that of the same steps:
// the meter samples |I[j+w] - I[j]| on every n-th line at every n-th j (n = noise_sample_step)
// into a 128-bin histogram and takes its median, which a stripe (a few samples per line) hardly
// moves. For white noise of standard deviation sigma the median of |I[j+w] - I[j]| is
// 0.6745 x sqrt(2) sigma = 0.954 sigma; a step of F times it is F x 0.67 standard deviations of
// a step, so k_noise_factor_permille = 5000 puts the test 3.4 step sigmas above the noise and a
// noise candidate (a rise and a fall within one region) at about 1e-7 per sample. The contrast
// part (k_contrast_permille) is a fraction of the median over the sampled lines of each line's
// largest step (over every position): the stripe's edge where it is present in most lines.
//
// Cost: a histogram increment per sampled step (1/256 of the pixels at n = 16), an
// abs-difference-and-max pass over every n-th line (1/16 of the pixels; SSE2 / NEON along rows;
// along columns one vector pass over every pixel, row by row, which reads the frame as cache
// lines), one pass over 192 bins per frame for the medians; integers only. 776 bytes of state.
#ifndef RIDGELINE_EXTRACT_AUTO_THRESHOLD_HPP
#define RIDGELINE_EXTRACT_AUTO_THRESHOLD_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/detail/simd.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/config.hpp"

namespace ridgeline {

namespace detail {

/// max over j of |line[j+w] - line[j]|, j + w < size_px (0 when size_px <= w): the scalar form,
/// the definition.
template <typename Pixel>
constexpr std::uint32_t largest_step_scalar(const Pixel* line, std::int32_t size_px, std::int32_t w) noexcept {
  std::uint32_t top = 0;
  for (std::int32_t j = 0; j + w < size_px; ++j) {
    const std::uint32_t a = line[j + w] > line[j] ? static_cast<std::uint32_t>(line[j + w] - line[j])
                                                  : static_cast<std::uint32_t>(line[j] - line[j + w]);
    top = a > top ? a : top;
  }
  return top;
}

/// largest_step_scalar, 16 (8-bit) or 8 (16-bit) steps per vector operation where the build
/// has SSE2 or NEON; the same result (a test checks it).
inline std::uint32_t largest_step(const std::uint8_t* line, std::int32_t size_px, std::int32_t w) noexcept {
  std::int32_t j = 0;
  std::uint32_t top = 0;
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  __m128i acc = _mm_setzero_si128();
  for (; j + w + 16 <= size_px; j += 16) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(line + j + w));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(line + j));
    acc = _mm_max_epu8(acc, _mm_or_si128(_mm_subs_epu8(a, b), _mm_subs_epu8(b, a)));
  }
  alignas(16) std::uint8_t lanes[16];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
  for (std::uint8_t v : lanes) top = v > top ? v : top;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  uint8x16_t acc = vdupq_n_u8(0);
  for (; j + w + 16 <= size_px; j += 16) acc = vmaxq_u8(acc, vabdq_u8(vld1q_u8(line + j + w), vld1q_u8(line + j)));
  top = vmaxvq_u8(acc);
#endif
  const std::uint32_t rest = largest_step_scalar(line + j, size_px - j, w);
  return rest > top ? rest : top;
}

/// The 16-bit form of largest_step.
inline std::uint32_t largest_step(const std::uint16_t* line, std::int32_t size_px, std::int32_t w) noexcept {
  std::int32_t j = 0;
  std::uint32_t top = 0;
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  __m128i acc = _mm_setzero_si128();
  for (; j + w + 8 <= size_px; j += 8) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(line + j + w));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(line + j));
    const __m128i d = _mm_or_si128(_mm_subs_epu16(a, b), _mm_subs_epu16(b, a));
    acc = _mm_adds_epu16(_mm_subs_epu16(d, acc), acc);  // max(d, acc) without SSE4.1
  }
  alignas(16) std::uint16_t lanes[8];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
  for (std::uint16_t v : lanes) top = v > top ? v : top;
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  uint16x8_t acc = vdupq_n_u16(0);
  for (; j + w + 8 <= size_px; j += 8) acc = vmaxq_u16(acc, vabdq_u16(vld1q_u16(line + j + w), vld1q_u16(line + j)));
  top = vmaxvq_u16(acc);
#endif
  const std::uint32_t rest = largest_step_scalar(line + j, size_px - j, w);
  return rest > top ? rest : top;
}

/// peak[c] = max(peak[c], |hi[c] - lo[c]|) for every c < n: the scalar form, the definition.
template <typename Pixel>
constexpr void track_steps_scalar(Pixel* peak, const Pixel* hi, const Pixel* lo, std::int32_t n) noexcept {
  for (std::int32_t c = 0; c < n; ++c) {
    const Pixel a = static_cast<Pixel>(hi[c] > lo[c] ? hi[c] - lo[c] : lo[c] - hi[c]);
    peak[c] = a > peak[c] ? a : peak[c];
  }
}

// The vector forms of track_steps: the columns they did (a multiple of their width); the
// scalar form does the rest.
#if defined(RIDGELINE_DETAIL_SCAN_AVX512)
RIDGELINE_DETAIL_TARGET_AVX512 inline std::int32_t track_steps_avx512(std::uint8_t* peak, const std::uint8_t* hi,
                                                                      const std::uint8_t* lo, std::int32_t n) noexcept {
  std::int32_t c = 0;
  for (; c + 64 <= n; c += 64) {
    const __m512i a = _mm512_loadu_si512(hi + c), b = _mm512_loadu_si512(lo + c);
    const __m512i d = _mm512_or_si512(_mm512_subs_epu8(a, b), _mm512_subs_epu8(b, a));
    _mm512_storeu_si512(peak + c, _mm512_max_epu8(_mm512_loadu_si512(peak + c), d));
  }
  return c;
}
RIDGELINE_DETAIL_TARGET_AVX512 inline std::int32_t track_steps_avx512(std::uint16_t* peak, const std::uint16_t* hi,
                                                                      const std::uint16_t* lo, std::int32_t n) noexcept {
  std::int32_t c = 0;
  for (; c + 32 <= n; c += 32) {
    const __m512i a = _mm512_loadu_si512(hi + c), b = _mm512_loadu_si512(lo + c);
    const __m512i d = _mm512_or_si512(_mm512_subs_epu16(a, b), _mm512_subs_epu16(b, a));
    _mm512_storeu_si512(peak + c, _mm512_max_epu16(_mm512_loadu_si512(peak + c), d));
  }
  return c;
}
#endif
#if defined(RIDGELINE_DETAIL_SCAN_AVX2)
RIDGELINE_DETAIL_TARGET_AVX2 inline std::int32_t track_steps_avx2(std::uint8_t* peak, const std::uint8_t* hi,
                                                                  const std::uint8_t* lo, std::int32_t n) noexcept {
  std::int32_t c = 0;
  for (; c + 32 <= n; c += 32) {
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(hi + c));
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lo + c));
    __m256i* p = reinterpret_cast<__m256i*>(peak + c);
    _mm256_storeu_si256(p, _mm256_max_epu8(_mm256_loadu_si256(p), _mm256_or_si256(_mm256_subs_epu8(a, b), _mm256_subs_epu8(b, a))));
  }
  return c;
}
RIDGELINE_DETAIL_TARGET_AVX2 inline std::int32_t track_steps_avx2(std::uint16_t* peak, const std::uint16_t* hi,
                                                                  const std::uint16_t* lo, std::int32_t n) noexcept {
  std::int32_t c = 0;
  for (; c + 16 <= n; c += 16) {
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(hi + c));
    const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lo + c));
    __m256i* p = reinterpret_cast<__m256i*>(peak + c);
    _mm256_storeu_si256(p, _mm256_max_epu16(_mm256_loadu_si256(p), _mm256_or_si256(_mm256_subs_epu16(a, b), _mm256_subs_epu16(b, a))));
  }
  return c;
}
#endif
inline std::int32_t track_steps_base(std::uint8_t* peak, const std::uint8_t* hi, const std::uint8_t* lo,
                                     std::int32_t n) noexcept {
  std::int32_t c = 0;
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  for (; c + 16 <= n; c += 16) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + c));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + c));
    __m128i* p = reinterpret_cast<__m128i*>(peak + c);
    _mm_storeu_si128(p, _mm_max_epu8(_mm_loadu_si128(p), _mm_or_si128(_mm_subs_epu8(a, b), _mm_subs_epu8(b, a))));
  }
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  for (; c + 16 <= n; c += 16) vst1q_u8(peak + c, vmaxq_u8(vld1q_u8(peak + c), vabdq_u8(vld1q_u8(hi + c), vld1q_u8(lo + c))));
#else
  (void)peak, (void)hi, (void)lo, (void)n;
#endif
  return c;
}
inline std::int32_t track_steps_base(std::uint16_t* peak, const std::uint16_t* hi, const std::uint16_t* lo,
                                     std::int32_t n) noexcept {
  std::int32_t c = 0;
#if defined(RIDGELINE_DETAIL_SIMD_SSE2)
  for (; c + 8 <= n; c += 8) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + c));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + c));
    __m128i* p = reinterpret_cast<__m128i*>(peak + c);
    const __m128i d = _mm_or_si128(_mm_subs_epu16(a, b), _mm_subs_epu16(b, a));
    const __m128i q = _mm_loadu_si128(p);
    _mm_storeu_si128(p, _mm_adds_epu16(_mm_subs_epu16(d, q), q));  // max(d, q) without SSE4.1
  }
#elif defined(RIDGELINE_DETAIL_SIMD_NEON)
  for (; c + 8 <= n; c += 8) vst1q_u16(peak + c, vmaxq_u16(vld1q_u16(peak + c), vabdq_u16(vld1q_u16(hi + c), vld1q_u16(lo + c))));
#else
  (void)peak, (void)hi, (void)lo, (void)n;
#endif
  return c;
}

/// track_steps_scalar on the line scan's path `path` (one scan_path_available allows: AVX-512
/// and AVX2 where the scan has them, else the baseline vector ISA): the column stream's largest
/// steps of every column, of which it reads the measured ones (every noise_sample_step-th: at
/// the default step of 16 one vector pass over all columns costs less than a scalar stride).
/// The same values on every path (a test checks it).
template <typename Pixel>
inline void track_steps(scan_path path, Pixel* peak, const Pixel* hi, const Pixel* lo, std::int32_t n) noexcept {
  std::int32_t c = 0;
#if defined(RIDGELINE_DETAIL_SCAN_AVX512)
  if (path == scan_path::avx512) c = track_steps_avx512(peak, hi, lo, n);
  else
#endif
#if defined(RIDGELINE_DETAIL_SCAN_AVX2)
  if (path == scan_path::avx2) c = track_steps_avx2(peak, hi, lo, n);
  else
#endif
  if (path != scan_path::scalar) c = track_steps_base(peak, hi, lo, n);
  track_steps_scalar(peak + c, hi + c, lo + c, n - c);
}

}  // namespace detail

/// Bins of the step histogram (the noise); the last bin holds every larger step.
constexpr std::int32_t noise_step_bins = 128;
/// Bins of the line-peak histogram (the contrast), spanning the full scale.
constexpr std::int32_t noise_peak_bins = 64;
/// Fewest sampled steps that make an estimate; a frame with fewer leaves K where it was.
constexpr std::uint32_t min_noise_samples = 64;

/// What the measurement of one frame gave.
struct threshold_estimate {
  std::uint32_t samples = 0;               ///< steps sampled
  std::int32_t noise_q8 = 0;               ///< median |I[j+w] - I[j]| of the samples, 1/256 DN
  std::int32_t contrast_q8 = 0;            ///< median of the sampled lines' largest steps, 1/256 DN
  std::int32_t gradient_threshold_dn = 0;  ///< the K they give, DN; 0: too few samples

  /// True when enough steps were sampled for a K.
  constexpr bool valid() const noexcept { return gradient_threshold_dn > 0; }
};

/// K from a measured noise and contrast (1/256 DN): max(k_min_dn, ceil(factor x noise / w),
/// ceil(contrast_permille x contrast / w)), at most 65535. Precondition: validate(cfg) == ok.
constexpr std::int32_t automatic_gradient_threshold_dn(const extractor_config& cfg, std::int32_t noise_q8,
                                                       std::int32_t contrast_q8) noexcept {
  const std::int64_t w = cfg.mean_filter_width_px;
  const std::int64_t den = 1000 * 256 * w;
  const std::int64_t kn = (static_cast<std::int64_t>(cfg.k_noise_factor_permille) * noise_q8 + den - 1) / den;
  const std::int64_t kc = (static_cast<std::int64_t>(cfg.k_contrast_permille) * contrast_q8 + den - 1) / den;
  std::int64_t k = cfg.k_min_dn;
  if (kn > k) k = kn;
  if (kc > k) k = kc;
  return k > 65535 ? 65535 : static_cast<std::int32_t>(k);
}

/// Accumulates the sampled steps of a frame and turns them into a threshold_estimate. 776 bytes
/// (two histograms of 32-bit counts, 128 and 64 bins); no heap.
class noise_meter {
 public:
  /// Starts a frame of `bit_depth` bits (1..16). A bin of the step histogram spans 1 DN up to
  /// 10 bits and 2^(bits - 10) DN above (its 128 bins reach 127 DN at 8 bits, 508 DN at 12: the
  /// noise, resolved); one of the line-peak histogram 2^(bits - 6) DN (its 64 bins reach full
  /// scale: the stripe's edges, 4 DN a bin at 8 bits).
  constexpr void reset(int bit_depth) noexcept {
    shift_ = bit_depth > 10 ? bit_depth - 10 : 0;
    peak_shift_ = bit_depth > 6 ? bit_depth - 6 : 0;
    samples_ = 0;
    lines_ = 0;
    for (std::int32_t i = 0; i < noise_step_bins; ++i) steps_[i] = 0;
    for (std::int32_t i = 0; i < noise_peak_bins; ++i) peaks_[i] = 0;
  }

  /// One sampled step |I[j+w] - I[j]|, DN.
  constexpr void add_step(std::uint32_t abs_step_dn) noexcept {
    ++steps_[bin(abs_step_dn, shift_, noise_step_bins)];
    ++samples_;
  }
  /// add_step(|hi[k] - lo[k]|) for k = 0, step, 2 step, ... below count (step >= 1): a row of
  /// columns' samples. The count and the shift are kept in registers (the histogram's stores
  /// could otherwise alias them: a store of the count per sample).
  template <typename Pixel>
  void add_steps(const Pixel* hi, const Pixel* lo, std::int32_t count, std::int32_t step) noexcept {
    const int shift = shift_;
    std::uint32_t n = 0;
    for (std::int32_t k = 0; k < count; k += step, ++n) ++steps_[bin(abs_step(hi[k], lo[k]), shift, noise_step_bins)];
    samples_ += n;
  }
  /// The largest sampled step of one line (call once per sampled line that had a sample), DN.
  constexpr void add_line_peak(std::uint32_t max_step_dn) noexcept {
    ++peaks_[bin(max_step_dn, peak_shift_, noise_peak_bins)];
    ++lines_;
  }

  /// Samples line `line_index` of `size_px` pixels when line_index is a multiple of `step`: the
  /// steps |I[j+w] - I[j]| for j = 0, step, 2 step, ... with j + w < size_px (the noise), and the
  /// largest step of the line over every j (the contrast: a thin stripe's steepest step is one
  /// or two j wide, which a sampled j would miss).
  template <typename Pixel>
  void add_line(const Pixel* line, std::int32_t size_px, std::int32_t line_index, std::int32_t w,
                std::int32_t step) noexcept {
    if (line_index % step != 0 || size_px <= w) return;
    add_steps(line + w, line, size_px - w, step);
    add_line_peak(detail::largest_step(line, size_px, w));
  }

  /// |a - b| in the pixel type (which always holds it).
  template <typename Pixel>
  static constexpr Pixel abs_step(Pixel a, Pixel b) noexcept {
    return static_cast<Pixel>(a > b ? a - b : b - a);
  }



  /// Steps sampled since reset().
  constexpr std::uint32_t samples() const noexcept { return samples_; }

  /// The estimate of the frame so far under cfg (gradient_threshold_dn 0 below min_noise_samples).
  constexpr threshold_estimate estimate(const extractor_config& cfg) const noexcept {
    threshold_estimate e{};
    e.samples = samples_;
    if (samples_ < min_noise_samples) return e;
    e.noise_q8 = median_q8(steps_, samples_, shift_);
    e.contrast_q8 = lines_ > 0 ? median_q8(peaks_, lines_, peak_shift_) : 0;
    e.gradient_threshold_dn = automatic_gradient_threshold_dn(cfg, e.noise_q8, e.contrast_q8);
    return e;
  }

 private:
  static constexpr std::int32_t bin(std::uint32_t v, int shift, std::int32_t bins) noexcept {
    const std::uint32_t b = v >> shift;
    return b >= static_cast<std::uint32_t>(bins) ? bins - 1 : static_cast<std::int32_t>(b);
  }

  // The interpolated median, 1/256 DN. The integers of bin v are v 2^s .. (v+1) 2^s - 1; each
  // stands for the interval +-1/2 about it (0 for [0, 1/2)), over which its count is spread.
  template <std::int32_t Bins>
  static constexpr std::int32_t median_q8(const std::uint32_t (&h)[Bins], std::uint32_t n, int shift) noexcept {
    std::uint32_t cum = 0;
    std::int32_t v = 0;
    // The bin holding the middle sample: 2 cum <= n < 2 (cum + h[v]).
    while (v < Bins - 1 && 2u * (cum + h[v]) <= n) cum += h[v++];
    const std::int64_t lo = v == 0 ? 0 : (static_cast<std::int64_t>(v) << shift) * 256 - 128;
    const std::int64_t hi = (static_cast<std::int64_t>(v + 1) << shift) * 256 - 128;
    const std::int64_t count = h[v] > 0 ? h[v] : 1;
    const std::int64_t m = lo + (hi - lo) * (static_cast<std::int64_t>(n) - 2 * static_cast<std::int64_t>(cum)) / (2 * count);
    return static_cast<std::int32_t>(m > 0x7FFFFFFF ? 0x7FFFFFFF : m);
  }

  std::uint32_t steps_[noise_step_bins] = {};
  std::uint32_t peaks_[noise_peak_bins] = {};
  std::uint32_t samples_ = 0;
  std::uint32_t lines_ = 0;
  int shift_ = 0;
  int peak_shift_ = 0;
};

namespace detail {
// measure_threshold's columns (axis cols), `chunk` columns at a time (a multiple of n, or the
// whole width) with top[0, chunk) for their largest steps: row by row, every column's largest
// step by track_steps (one vector pass on the line scan's path: cheaper than a scalar stride
// over every n-th column, and the rows are read as cache lines), the noise samples of the
// measured columns (every n-th) on every n-th step row, then the measured columns' peaks. The
// meter counts into histograms, so the order of the samples does not matter. The fewer the
// chunks the better: each is a pass down the frame (the 120 scan frames of bench_chain's
// 1280 x 256 scan replayed from memory: 38 us a frame in chunks of 256 columns, 24 us in one).
// The rows measure_columns asks for ahead of the one it reads (prefetch_bytes): a frame fresh
// from memory, 120 scan frames of 1280 x 256 replayed (bench_chain's), 68 -> 65 us a frame for
// the measurement and the column stream after it (4 to 16 rows ahead: the same).
constexpr std::int32_t measure_ahead_rows = 8;
template <typename Pixel>
void measure_columns(image_view<Pixel> img, std::int32_t w, std::int32_t n, noise_meter& meter, Pixel* top,
                     std::int32_t chunk) noexcept {
  const std::int32_t width = img.width_px(), height = img.height_px();
  const scan_path path = active_scan_path();
  for (std::int32_t c0 = 0; c0 < width; c0 += chunk) {
    const std::int32_t m = width - c0 < chunk ? width - c0 : chunk;
    for (std::int32_t k = 0; k < m; ++k) top[k] = 0;
    for (std::int32_t j = 0; j + w < height; ++j) {
      const Pixel* lo = img.row_ptr(j) + c0;
      const Pixel* hi = img.row_ptr(j + w) + c0;
      if (j + w + measure_ahead_rows < height)
        prefetch_bytes(img.row_ptr(j + w + measure_ahead_rows) + c0, static_cast<std::size_t>(m) * sizeof(Pixel));
      track_steps(path, top, hi, lo, m);
      if (j % n == 0)
        meter.add_steps(hi, lo, m, n);
    }
    for (std::int32_t k = 0; k < m; k += n) meter.add_line_peak(top[k]);
  }
}
}  // namespace detail

/// Measures a whole frame with `meter` (reset first) as the streaming extractors do along
/// cfg.axis: lines are the rows (axis rows) or the columns (axis cols); every
/// cfg.noise_sample_step-th line is measured (noise_meter::add_line), steps w =
/// cfg.mean_filter_width_px apart. Returns meter.estimate(cfg). Precondition: validate(cfg) == ok.
/// Along columns it keeps the largest steps of 256 columns on the stack (256 or 512 bytes) and
/// so passes down the frame once per 256 columns; the overload with a workspace passes once.
template <typename Pixel>
threshold_estimate measure_threshold(image_view<Pixel> img, const extractor_config& cfg, noise_meter& meter) noexcept {
  meter.reset(img.bit_depth());
  const std::int32_t w = cfg.mean_filter_width_px;
  const std::int32_t n = cfg.noise_sample_step;
  if (cfg.axis == stripe_axis::rows) {
    for (std::int32_t y = 0; y < img.height_px(); y += n) meter.add_line(img.row_ptr(y), img.width_px(), y, w, n);
  } else if (img.height_px() > w) {
    constexpr std::int32_t chunk_px = 256;  // >= max_noise_sample_step
    Pixel top[chunk_px];
    detail::measure_columns(img, w, n, meter, top, chunk_px / n * n);
  }
  return meter.estimate(cfg);
}

/// The same with the caller's workspace for the largest steps along columns: with
/// workspace_px >= the frame's width one pass down the frame (the chunked pass otherwise). Rows
/// need none. The same estimate as without.
template <typename Pixel>
threshold_estimate measure_threshold(image_view<Pixel> img, const extractor_config& cfg, noise_meter& meter,
                                     Pixel* workspace, std::size_t workspace_px) noexcept {
  if (cfg.axis == stripe_axis::rows || workspace == nullptr || workspace_px < static_cast<std::size_t>(img.width_px()))
    return measure_threshold(img, cfg, meter);
  meter.reset(img.bit_depth());
  if (img.height_px() > cfg.mean_filter_width_px)
    detail::measure_columns(img, cfg.mean_filter_width_px, cfg.noise_sample_step, meter, workspace, img.width_px());
  return meter.estimate(cfg);
}

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_AUTO_THRESHOLD_HPP
