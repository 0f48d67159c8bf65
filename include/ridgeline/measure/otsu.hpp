// ridgeline: Otsu thresholds of a depth map: 1D over heights, and the paper's 3D Otsu over
// (height, local mean, local median).
//
// Paper section 4.2: the rectified depth map is binarised by 3D Otsu thresholding (its
// reference [29]) before run-length labelling. 3D Otsu treats each cell as a vector (f, g, h):
// its height f, the mean g and the median h of its (2r+1) x (2r+1) neighbourhood. A threshold
// (s, t, q) splits the 3D histogram into the background box C0 = {f <= s, g <= t, h <= q} and
// the object box C1 = {f > s, g > t, h > q} (the six other octants hold edges and noise and
// belong to neither), and Otsu's criterion picks the (s, t, q) maximising the trace of the
// between-class scatter, tr S_B = w0 |mu0 - muT|^2 + w1 |mu1 - muT|^2.
//
// Bounded memory: the three components are quantised to Levels levels each over the map's
// height range, so the histogram has Levels^3 bins (16^3 = 16 KB, 32^3 = 128 KB of uint32 in
// caller storage). Many published versions approximate C1 by the complement of C0
// (w1 = 1 - w0); here both boxes are summed exactly, from prefix tables built one f-slab at a
// time, so only O(Levels^2) running sums are kept beside the histogram.
//
// Runs once per scan; floating point in the criterion, integers in the histogram.
#ifndef RIDGELINE_MEASURE_OTSU_HPP
#define RIDGELINE_MEASURE_OTSU_HPP

#include <cstddef>
#include <cstdint>
#include <limits>

#include "ridgeline/core/otsu_histogram.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"

namespace ridgeline {

// ---------------------------------------------------------------------------------------------
// 1D Otsu
// ---------------------------------------------------------------------------------------------

/// What fill_height_histogram counted.
struct height_histogram_stats {
  std::int64_t cells_counted = 0;  ///< valid cells (all of them are in some bin)
  std::int64_t below_range = 0;    ///< heights below min_um, counted in bin 0
  std::int64_t above_range = 0;    ///< heights beyond the last bin, counted in the last bin
};

/// Histogram of the valid heights of `map`: bin b counts heights in
/// [min_um + b * bin_width_um, min_um + (b + 1) * bin_width_um). Heights outside the range are
/// clamped into the first or last bin and counted. `bins` (bin_count entries, caller storage)
/// is overwritten. invalid_argument: bins null, bin_count 0, or bin_width_um <= 0.
inline result<height_histogram_stats> fill_height_histogram(const depth_map& map, std::int32_t min_um,
                                                            std::int32_t bin_width_um, std::uint32_t* bins,
                                                            std::size_t bin_count) noexcept {
  if (bins == nullptr || bin_count == 0 || bin_width_um <= 0) return status::invalid_argument;
  for (std::size_t b = 0; b < bin_count; ++b) bins[b] = 0;
  height_histogram_stats st{};
  const std::int64_t last = static_cast<std::int64_t>(bin_count) - 1;
  for (std::int32_t j = 0; j < map.height_cells(); ++j) {
    const std::int32_t* row = map.row_ptr(j);
    for (std::int32_t i = 0; i < map.width_cells(); ++i) {
      if (row[i] == depth_invalid_um) continue;
      std::int64_t b = detail::floor_div(static_cast<std::int64_t>(row[i]) - min_um, bin_width_um);
      if (b < 0) {
        b = 0;
        ++st.below_range;
      } else if (b > last) {
        b = last;
        ++st.above_range;
      }
      ++bins[b];
      ++st.cells_counted;
    }
  }
  return st;
}

/// The height threshold (um) of a histogram threshold bin: heights > this value are in class 1
/// (the bins after threshold_bin).
constexpr std::int32_t otsu_bin_to_threshold_um(std::int32_t min_um, std::int32_t bin_width_um,
                                                std::size_t threshold_bin) noexcept {
  return detail::clamp_height_um(static_cast<std::int64_t>(min_um) +
                                 (static_cast<std::int64_t>(threshold_bin) + 1) * bin_width_um - 1);
}

/// fill_height_histogram, otsu_threshold_1d and otsu_bin_to_threshold_um in one call: the
/// height (um) above which cells are foreground. Errors as those functions.
inline result<std::int32_t> otsu_height_threshold_um(const depth_map& map, std::int32_t min_um,
                                                     std::int32_t bin_width_um, std::uint32_t* bins,
                                                     std::size_t bin_count) noexcept {
  const result<height_histogram_stats> h = fill_height_histogram(map, min_um, bin_width_um, bins, bin_count);
  if (!h) return h.error();
  const result<otsu_result> o = otsu_threshold_1d(bins, bin_count);
  if (!o) return o.error();
  return otsu_bin_to_threshold_um(min_um, bin_width_um, o->threshold_bin);
}

// ---------------------------------------------------------------------------------------------
// 3D Otsu
// ---------------------------------------------------------------------------------------------

/// The quantisation of heights to 3D-Otsu levels: level(z) = (z - min_um) * levels / range_um,
/// for min_um <= z < min_um + range_um (clamped outside).
struct otsu3d_quantiser {
  std::int32_t min_um = 0;
  std::int64_t range_um = 1;
  std::int32_t levels = 16;
  constexpr std::int32_t level(std::int64_t z_um) const noexcept {
    const std::int64_t l = detail::floor_div((z_um - min_um) * levels, range_um);
    return l < 0 ? 0 : (l >= levels ? levels - 1 : static_cast<std::int32_t>(l));
  }
  /// The largest height whose level is <= lvl: heights above it have level > lvl.
  constexpr std::int32_t level_top_um(std::int32_t lvl) const noexcept {
    // level(z) > lvl  <=>  (z - min) * levels >= (lvl + 1) * range  <=>  z >= min + ceil(...)
    const std::int64_t num = static_cast<std::int64_t>(lvl + 1) * range_um;
    return detail::clamp_height_um(min_um + (num + levels - 1) / levels - 1);
  }
};

namespace detail {
/// Mean and median (lower middle for an even count) of the valid heights in the
/// (2 radius + 1)^2 window around (i, j), clipped at the map's border. False when the centre
/// cell is invalid. radius 1..2 (at most 25 values, sorted by insertion).
inline bool local_mean_median(const depth_map& map, std::int32_t i, std::int32_t j, std::int32_t radius,
                              std::int32_t& mean_um, std::int32_t& median_um) noexcept {
  if (map.at(i, j) == depth_invalid_um) return false;
  std::int32_t v[25];
  std::int32_t n = 0;
  std::int64_t sum = 0;
  for (std::int32_t y = j - radius; y <= j + radius; ++y) {
    if (y < 0 || y >= map.height_cells()) continue;
    const std::int32_t* row = map.row_ptr(y);
    for (std::int32_t x = i - radius; x <= i + radius; ++x) {
      if (x < 0 || x >= map.width_cells() || row[x] == depth_invalid_um) continue;
      std::int32_t k = n++;
      const std::int32_t z = row[x];
      sum += z;
      while (k > 0 && v[k - 1] > z) {
        v[k] = v[k - 1];
        --k;
      }
      v[k] = z;
    }
  }
  mean_um = static_cast<std::int32_t>(div_round(sum, n));
  median_um = v[(n - 1) / 2];
  return true;
}
}  // namespace detail

/// Caller-owned storage for 3D Otsu with Levels levels per component: the Levels^3 histogram
/// (uint32) and 8 Levels^2 running sums (uint64). Levels 16: 32 KB; 32: 192 KB. Place it in
/// static memory.
template <int Levels>
struct otsu3d_workspace {
  static_assert(Levels >= 2 && Levels <= 64,
                "otsu3d_workspace: use 2..64 levels per component (16 or 32 are typical; the "
                "histogram has Levels^3 bins).");
  static constexpr int levels = Levels;
  static constexpr std::size_t plane_bins = static_cast<std::size_t>(Levels) * Levels;
  std::uint32_t histogram[static_cast<std::size_t>(Levels) * Levels * Levels];
  // [0..3]: count, sum f, sum g, sum h; "all" over every f slab, "run" over slabs 0..s.
  std::uint64_t all[4][plane_bins];
  std::uint64_t run[4][plane_bins];
};

struct otsu3d_config {
  std::int32_t radius_cells = 1;  ///< neighbourhood (2r + 1)^2 for mean and median; 1 or 2
  /// false: quantise over [min, max] of the valid heights; true: over [min_um, max_um].
  bool fixed_range = false;
  std::int32_t min_um = 0;
  std::int32_t max_um = 0;
};

struct otsu3d_result {
  std::int32_t s_level = 0;  ///< height threshold level (f > s is object)
  std::int32_t t_level = 0;  ///< local mean threshold level (g > t)
  std::int32_t q_level = 0;  ///< local median threshold level (h > q)
  otsu3d_quantiser quantiser{};
  std::int32_t height_threshold_um = 0;  ///< heights above this have f > s
  double trace_between = 0.0;            ///< tr S_B at the optimum, levels^2
  std::int64_t cells = 0;                ///< valid cells in the histogram
  std::int64_t cells_object = 0;         ///< cells in C1 (f > s, g > t, h > q)
  std::int64_t cells_background = 0;     ///< cells in C0; the rest are edge/noise octants
};

/// The paper's 3D Otsu threshold of `map` (section 4.2, reference [29]). Complexity:
/// O(cells * (2r+1)^2 log) for the neighbourhood statistics, O(Levels^3) for the histogram
/// prefix sums and the exhaustive search over (s, t, q); memory: the workspace only.
/// Returns invalid_argument (bad radius, fixed range with max < min, empty map), not_found
/// (fewer than two valid cells, or all in one level so no split has two non-empty boxes).
template <int Levels>
result<otsu3d_result> otsu3d_threshold(const depth_map& map, otsu3d_workspace<Levels>& ws,
                                       const otsu3d_config& cfg = otsu3d_config{}) noexcept {
  constexpr int L = Levels;
  constexpr std::size_t P = otsu3d_workspace<Levels>::plane_bins;
  if (cfg.radius_cells < 1 || cfg.radius_cells > 2 || map.empty() || map.data() == nullptr)
    return status::invalid_argument;
  if (cfg.fixed_range && cfg.max_um < cfg.min_um) return status::invalid_argument;
  otsu3d_result res{};
  // Range of the heights.
  std::int32_t lo = cfg.min_um, hi = cfg.max_um;
  if (!cfg.fixed_range) {
    lo = std::numeric_limits<std::int32_t>::max();
    hi = depth_invalid_um;
    for (std::int32_t j = 0; j < map.height_cells(); ++j) {
      const std::int32_t* row = map.row_ptr(j);
      for (std::int32_t i = 0; i < map.width_cells(); ++i) {
        if (row[i] == depth_invalid_um) continue;
        lo = row[i] < lo ? row[i] : lo;
        hi = row[i] > hi ? row[i] : hi;
      }
    }
    if (hi < lo) return status::not_found;
  }
  res.quantiser = otsu3d_quantiser{lo, static_cast<std::int64_t>(hi) - lo + 1, L};
  const otsu3d_quantiser& qz = res.quantiser;
  // The 3D histogram.
  for (std::size_t b = 0; b < static_cast<std::size_t>(L) * L * L; ++b) ws.histogram[b] = 0;
  for (std::int32_t j = 0; j < map.height_cells(); ++j)
    for (std::int32_t i = 0; i < map.width_cells(); ++i) {
      std::int32_t mean = 0, median = 0;
      if (!detail::local_mean_median(map, i, j, cfg.radius_cells, mean, median)) continue;
      const std::size_t f = static_cast<std::size_t>(qz.level(map.at(i, j)));
      const std::size_t g = static_cast<std::size_t>(qz.level(mean));
      const std::size_t h = static_cast<std::size_t>(qz.level(median));
      ++ws.histogram[(f * L + g) * L + h];
      ++res.cells;
    }
  if (res.cells < 2) return status::not_found;

  // Adds the 2D prefix sums (over g <= t, h <= q) of f-slab s to dst.
  auto add_slab = [&](std::uint64_t (&dst)[4][P], int s) noexcept {
    std::uint64_t col[4][L];
    for (int m = 0; m < 4; ++m)
      for (int q = 0; q < L; ++q) col[m][q] = 0;
    for (int t = 0; t < L; ++t) {
      std::uint64_t rowacc[4] = {0, 0, 0, 0};
      for (int q = 0; q < L; ++q) {
        const std::uint64_t c = ws.histogram[(static_cast<std::size_t>(s) * L + t) * L + q];
        rowacc[0] += c;
        rowacc[1] += c * static_cast<std::uint64_t>(s);
        rowacc[2] += c * static_cast<std::uint64_t>(t);
        rowacc[3] += c * static_cast<std::uint64_t>(q);
        for (int m = 0; m < 4; ++m) {
          col[m][q] += rowacc[m];
          dst[m][static_cast<std::size_t>(t) * L + q] += col[m][q];
        }
      }
    }
  };
  for (int m = 0; m < 4; ++m)
    for (std::size_t b = 0; b < P; ++b) {
      ws.all[m][b] = 0;
      ws.run[m][b] = 0;
    }
  for (int s = 0; s < L; ++s) add_slab(ws.all, s);

  const double n = static_cast<double>(res.cells);
  const std::size_t last = static_cast<std::size_t>(L - 1) * L + (L - 1);
  const double mu_t[3] = {static_cast<double>(ws.all[1][last]) / n, static_cast<double>(ws.all[2][last]) / n,
                          static_cast<double>(ws.all[3][last]) / n};
  // Sum over g > t, h > q of a prefix table.
  auto suffix = [&](const std::uint64_t* tab, int t, int q) noexcept {
    const std::uint64_t total = tab[last];
    const std::uint64_t a = tab[static_cast<std::size_t>(t) * L + (L - 1)];
    const std::uint64_t b = tab[static_cast<std::size_t>(L - 1) * L + q];
    const std::uint64_t c = tab[static_cast<std::size_t>(t) * L + q];
    return total - a - b + c;
  };
  double best = -1.0;
  bool found = false;
  for (int s = 0; s + 1 < L; ++s) {
    add_slab(ws.run, s);
    for (int t = 0; t + 1 < L; ++t)
      for (int q = 0; q + 1 < L; ++q) {
        const std::size_t k = static_cast<std::size_t>(t) * L + q;
        const std::uint64_t n0 = ws.run[0][k];
        const std::uint64_t n1 = suffix(ws.all[0], t, q) - suffix(ws.run[0], t, q);
        if (n0 == 0 || n1 == 0) continue;
        double tr = 0.0;
        for (int m = 0; m < 3; ++m) {
          const double m0 = static_cast<double>(ws.run[m + 1][k]) / static_cast<double>(n0);
          const double m1 = static_cast<double>(suffix(ws.all[m + 1], t, q) - suffix(ws.run[m + 1], t, q)) /
                            static_cast<double>(n1);
          tr += static_cast<double>(n0) / n * (m0 - mu_t[m]) * (m0 - mu_t[m]) +
                static_cast<double>(n1) / n * (m1 - mu_t[m]) * (m1 - mu_t[m]);
        }
        if (tr > best) {
          best = tr;
          found = true;
          res.s_level = s;
          res.t_level = t;
          res.q_level = q;
          res.cells_background = static_cast<std::int64_t>(n0);
          res.cells_object = static_cast<std::int64_t>(n1);
        }
      }
  }
  if (!found) return status::not_found;
  res.trace_between = best;
  res.height_threshold_um = qz.level_top_um(res.s_level);
  return res;
}

/// A classifier for depth_segmenter (begin_row(y), operator()(x)) that binarises a map by a 3D
/// Otsu result: a cell is foreground when its height, local mean and local median are all above
/// their thresholds (box C1); edge and noise octants are background.
class otsu3d_classifier {
 public:
  otsu3d_classifier(const depth_map& map, const otsu3d_result& r, std::int32_t radius_cells) noexcept
      : map_(&map), r_(r), radius_(radius_cells) {}
  void begin_row(std::int32_t y) noexcept { y_ = y; }
  bool operator()(std::int32_t x) const noexcept {
    std::int32_t mean = 0, median = 0;
    if (!detail::local_mean_median(*map_, x, y_, radius_, mean, median)) return false;
    const otsu3d_quantiser& qz = r_.quantiser;
    return qz.level(map_->at(x, y_)) > r_.s_level && qz.level(mean) > r_.t_level && qz.level(median) > r_.q_level;
  }

 private:
  const depth_map* map_;
  otsu3d_result r_;
  std::int32_t radius_;
  std::int32_t y_ = 0;
};

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_OTSU_HPP
