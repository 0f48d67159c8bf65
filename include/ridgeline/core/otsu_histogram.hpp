// ridgeline: Otsu's threshold of a 1-D histogram, the one shared by the depth map's height
// threshold (measure/otsu.hpp) and board detection's image threshold (calib/board_detect.hpp).
// In core/ so that both stages include it without one depending on the other.
#ifndef RIDGELINE_CORE_OTSU_HISTOGRAM_HPP
#define RIDGELINE_CORE_OTSU_HISTOGRAM_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {

/// Otsu's threshold of a histogram.
struct otsu_result {
  std::size_t threshold_bin = 0;  ///< class 0 = bins 0..threshold_bin, class 1 = the rest
  double between_variance = 0.0;  ///< w0 w1 (mu0 - mu1)^2, in bins^2
  double separability = 0.0;      ///< between / total variance, 0..1 (1: two spikes)
};

/// Which split otsu_threshold_1d takes where several give the same between-class variance.
enum class otsu_tie : std::uint8_t {
  /// The middle one of that plateau (within a relative 1e-12), so that the threshold lies
  /// midway between two modes with empty bins between them (the depth map's heights).
  middle = 0,
  /// The first one, compared exactly on w0 w1 (mu0 - mu1)^2 (board detection's image
  /// threshold: the dark class ends at the first bin of the gap).
  first,
};

/// Otsu's threshold: the split maximising the between-class variance; ties by `tie`.
/// O(bin_count), no storage. invalid_argument: bins null or bin_count < 2; not_found: fewer
/// than two non-empty bins.
inline result<otsu_result> otsu_threshold_1d(const std::uint32_t* bins, std::size_t bin_count,
                                             otsu_tie tie = otsu_tie::middle) noexcept {
  if (bins == nullptr || bin_count < 2) return status::invalid_argument;
  double n = 0.0, sum = 0.0, sum2 = 0.0;
  std::size_t nonempty = 0;
  for (std::size_t b = 0; b < bin_count; ++b) {
    const double c = bins[b];
    n += c;
    sum += c * static_cast<double>(b);
    sum2 += c * static_cast<double>(b) * static_cast<double>(b);
    nonempty += bins[b] != 0 ? 1 : 0;
  }
  if (nonempty < 2) return status::not_found;
  const double mean = sum / n;
  const double total_var = sum2 / n - mean * mean;
  double best = -1.0;
  std::size_t best_first = 0, best_last = 0;
  double w0 = 0.0, s0 = 0.0;
  for (std::size_t t = 0; t + 1 < bin_count; ++t) {
    w0 += bins[t];
    s0 += static_cast<double>(bins[t]) * static_cast<double>(t);
    const double w1 = n - w0;
    if (w0 <= 0.0 || w1 <= 0.0) continue;
    const double m0 = s0 / w0;
    const double m1 = (sum - s0) / w1;
    if (tie == otsu_tie::first) {
      const double d = m0 - m1;
      const double raw = w0 * w1 * d * d;  // n^2 times the variance: the same order
      if (raw > best) {
        best = raw;
        best_first = best_last = t;
      }
      continue;
    }
    const double v = (w0 / n) * (w1 / n) * (m0 - m1) * (m0 - m1);
    if (v > best * (1.0 + 1e-12)) {
      best = v;
      best_first = best_last = t;
    } else if (v >= best * (1.0 - 1e-12)) {
      best_last = t;  // same maximum: extend the plateau
    }
  }
  if (tie == otsu_tie::first) best /= n * n;
  otsu_result r{};
  r.threshold_bin = best_first + (best_last - best_first) / 2;
  r.between_variance = best;
  r.separability = total_var > 0.0 ? best / total_var : 0.0;
  return r;
}

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_OTSU_HISTOGRAM_HPP
