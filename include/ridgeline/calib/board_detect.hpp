// ridgeline: detection and ordering of the dots of a dot-grid calibration board.
//
// Steps: (1) a threshold: by default a local one from tiles (see tile_threshold), robust to
// uneven light; or Otsu's over the image histogram; or a fixed one;
// (2) run-length encoding and 8-connected labelling in fixed tables (core/run_length_labels.hpp);
// (3) blob filters: area, ellipse fill (area / (4 pi sqrt(det C)), 1 for any filled ellipse,
// C the blob's pixel covariance), aspect ratio, and rejection of blobs touching the image
// border (partly visible dots); (4) a sub-pixel centre per blob: the grey-level centroid over
// the blob's bounding box widened by centroid_margin_px, weighted by the fraction of light the
// dot removes (dark dots: (B - I) / B; bright dots: (I - B) / B), where B is a plane fitted to
// the background pixels on the window's frame, so that a smooth illumination gradient neither
// shifts nor scales the weights; pixels of other blobs are left out; (5) grid ordering: a seed
// dot whose four nearest neighbours form two opposite pairs gives the two grid directions; a
// homography from grid to image, refitted after each ring, predicts the next ring of dots,
// which are matched within match_tolerance of the local spacing.
//
// Index convention (the board has no orientation marker): col increases along the grid
// direction closest to image +u; with rows_up (the default) row increases along the other
// direction, towards -v: that is how a camera sees the FRONT of a board whose X (cols) and
// Y (rows) axes with its normal form a right-handed frame, as calib/types.hpp defines it, so
// (row, col) are the board's own indices. Col 0 is the leftmost column, row 0 the bottom row.
// rows_up = false numbers rows downwards (a mirrored board frame). The automatic method thus
// needs the board roughly aligned: the board's X axis within +-40 degrees of image +u (at 45
// degrees the two directions swap). Without a marker the origin is fixed only by the grid's
// extent: every row and every column of the board must have at least one dot detected, else
// the result is grid_incomplete (a guess would shift all indices).
//
// Per-pixel thresholding and labelling are integer; the centroid and the grid geometry use
// double (calibration runs off the real-time path). No heap: every table is inside the
// board_detector object (see its size).
#ifndef RIDGELINE_CALIB_BOARD_DETECT_HPP
#define RIDGELINE_CALIB_BOARD_DETECT_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/core/run_length_labels.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline::calib {

/// Whether the dots are darker or brighter than the board.
enum class dot_polarity : std::uint8_t { dark_on_bright = 0, bright_on_dark };

/// Why a detection failed (board_detection::error); none on success.
enum class board_error : std::uint8_t {
  none = 0,
  invalid_argument,    ///< empty image, bad config, board < 3 x 3, output smaller than rows * cols
  run_overflow,        ///< more foreground runs than MaxRuns (status buffer_full)
  label_overflow,      ///< more provisional labels than MaxLabels (status buffer_full)
  candidate_overflow,  ///< more dot-like blobs than MaxDots (status buffer_full)
  too_few_dots,        ///< fewer than 5 dot-like blobs (status not_found)
  collinear_dots,      ///< the dot-like blobs lie on one line (status not_found)
  no_seed_cell,        ///< no dot has four neighbours forming a grid cross (status not_found)
  grid_incomplete,     ///< a whole row or column is missing: the origin is unknown (not_found)
  grid_too_large,      ///< more rows or columns than the board has (not_found)
};

/// A short, stable name for a board_error.
constexpr const char* to_string(board_error e) noexcept {
  switch (e) {
    case board_error::none: return "none";
    case board_error::invalid_argument: return "invalid argument";
    case board_error::run_overflow: return "run table full";
    case board_error::label_overflow: return "label table full";
    case board_error::candidate_overflow: return "dot candidate table full";
    case board_error::too_few_dots: return "too few dots";
    case board_error::collinear_dots: return "dots are collinear";
    case board_error::no_seed_cell: return "no dot with four grid neighbours";
    case board_error::grid_incomplete: return "a whole row or column of the board is missing";
    case board_error::grid_too_large: return "more rows or columns than the board has";
  }
  return "unknown";
}

/// How the image is binarised.
enum class threshold_mode : std::uint8_t {
  local_tiles = 0,  ///< per-tile thresholds, bilinearly interpolated (tile_threshold); default
  otsu,             ///< one Otsu threshold over the image
  fixed,            ///< board_detect_config::threshold_dn
};

/// Parameters of board detection.
struct board_detect_config {
  dot_polarity polarity = dot_polarity::dark_on_bright;
  threshold_mode threshold = threshold_mode::local_tiles;
  /// fixed mode: foreground is I <= threshold_dn (dark dots) or I > threshold_dn (bright dots),
  /// in DN of the image's bit depth.
  std::int32_t threshold_dn = 0;
  /// local_tiles: tile side, a power of two 16..512 px, larger than a dot's image diameter;
  /// 0 = the smallest power of two >= width / 10 (64 px at 640, 128 px at 1280).
  std::int32_t tile_px = 0;
  /// local_tiles: a tile holds dot and board when max - min >= max(this, max / 2), in 8-bit DN
  /// (scaled to the image's depth). So dots must differ from the board by 2:1 or more; a
  /// uniform tile under a steep light gradient then does not pass for a contrasted one.
  std::int32_t min_contrast_dn = 24;
  std::int32_t min_area_px = 12;   ///< smaller blobs are rejected (noise), >= 1
  std::int32_t max_area_px = 0;    ///< larger blobs are rejected; 0 = width * height / 20
  double min_fill = 0.8;           ///< ellipse fill bounds (1 for a filled ellipse)
  double max_fill = 1.25;
  double max_aspect = 4.0;         ///< largest ratio of the blob's principal std deviations
  std::int32_t centroid_margin_px = 4;  ///< centroid window beyond the blob's box, 1..32 px; >= 3 blur sigma + 1
  double match_tolerance = 0.3;    ///< grid match radius, fraction of the local spacing, 0.05..0.45
  bool rows_up = true;             ///< row index increases towards -v (see the header comment)
};

/// The outcome of one detection. Counts are filled as far as the detection got.
struct board_detection {
  ridgeline::status status = ridgeline::status::ok;
  board_error error = board_error::none;
  std::int32_t threshold_dn = 0;   ///< the threshold used (local_tiles: the mean tile threshold)
  std::int32_t blobs = 0;          ///< connected foreground blobs
  std::int32_t rejected = 0;       ///< blobs failing a filter (area, shape, weight), border included
  std::int32_t rejected_border = 0;  ///< of which touching the image border (partly visible)
  std::int32_t candidates = 0;     ///< dot-like blobs with a centre
  std::int32_t found = 0;          ///< dots placed on the grid (written to the output)
  std::int32_t missing = 0;        ///< rows * cols - found
  std::int32_t unassigned = 0;     ///< candidates that fit no grid position (stray blobs)
  constexpr bool ok() const noexcept { return status == ridgeline::status::ok; }
};

/// A dot-like blob before grid ordering (for inspection).
struct dot_candidate {
  double u_px = 0.0;
  double v_px = 0.0;
  std::int32_t area_px = 0;
  std::int32_t i = 0;      ///< grid index relative to the seed (when assigned)
  std::int32_t j = 0;
  bool assigned = false;
};

/// Reports the Otsu threshold of `img`: foreground (dark) is I <= returned value, in DN of the
/// image's bit depth; computed on a 256-bin histogram of the top 8 significant bits.
/// Returns 0 for an empty image.
template <typename Pixel>
std::int32_t otsu_threshold(image_view<Pixel> img) noexcept {
  if (img.empty() || img.data() == nullptr) return 0;
  const int shift = img.bit_depth() > 8 ? img.bit_depth() - 8 : 0;
  std::uint32_t hist[256] = {};
  for (std::int32_t y = 0; y < img.height_px(); ++y) {
    const Pixel* row = img.row_ptr(y);
    for (std::int32_t x = 0; x < img.width_px(); ++x) {
      const std::uint32_t b = static_cast<std::uint32_t>(row[x]) >> shift;
      ++hist[b > 255u ? 255u : b];
    }
  }
  double total = 0.0;
  double sum_all = 0.0;
  for (int t = 0; t < 256; ++t) {
    total += hist[t];
    sum_all += static_cast<double>(t) * hist[t];
  }
  double w0 = 0.0;
  double sum0 = 0.0;
  double best = -1.0;
  int best_t = 0;
  for (int t = 0; t < 255; ++t) {
    w0 += hist[t];
    sum0 += static_cast<double>(t) * hist[t];
    const double w1 = total - w0;
    if (w0 <= 0.0 || w1 <= 0.0) continue;
    const double d = sum0 / w0 - (sum_all - sum0) / w1;
    const double between = w0 * w1 * d * d;
    if (between > best) {
      best = between;
      best_t = t;
    }
  }
  return (best_t << shift) + ((1 << shift) - 1);
}

/// Capacity of tile_threshold's grid along each axis.
inline constexpr std::int32_t max_threshold_tiles = 64;

/// A local threshold for board images under uneven light. The image is cut into square tiles;
/// a tile whose grey range is large enough (max - min >= max / 2 and >= the minimum contrast:
/// it holds dot and board) gets the mid-range
/// (min + max) / 2; a uniform tile (board only, or only dot when tiles are too small) gets its
/// board level (max for dark dots, min for bright ones) times the mean ratio threshold / board
/// level of the contrasted tiles, so that the threshold follows the illumination everywhere.
/// The threshold of pixel (x, y) is the bilinear interpolation between tile centres, in
/// integers. A classifier for run_labeller.
class tile_threshold {
 public:
  /// Computes the tile thresholds of `img` with tiles of tile_px (a power of two, doubled until
  /// the grid fits max_threshold_tiles per axis). `dark`: foreground is I <= threshold.
  /// Returns false (the classifier is then unusable) when no tile has enough contrast or the
  /// arguments are bad.
  template <typename Pixel>
  bool build(image_view<Pixel> img, std::int32_t tile_px, bool dark, std::int32_t min_contrast_dn) noexcept {
    if (img.empty() || img.data() == nullptr || tile_px < 2 || (tile_px & (tile_px - 1)) != 0) return false;
    dark_ = dark;
    log2_ = 0;
    while ((1 << log2_) < tile_px) ++log2_;
    while (((img.width_px() + (1 << log2_) - 1) >> log2_) > max_threshold_tiles ||
           ((img.height_px() + (1 << log2_) - 1) >> log2_) > max_threshold_tiles)
      ++log2_;
    const std::int32_t t = 1 << log2_;
    ntx_ = (img.width_px() + t - 1) >> log2_;
    nty_ = (img.height_px() + t - 1) >> log2_;
    const std::int32_t contrast = min_contrast_dn << (img.bit_depth() > 8 ? img.bit_depth() - 8 : 0);
    std::int64_t ratio_sum_q8 = 0;
    std::int32_t valid = 0;
    std::int64_t thr_sum = 0;
    for (std::int32_t ty = 0; ty < nty_; ++ty)
      for (std::int32_t tx = 0; tx < ntx_; ++tx) {
        std::int32_t lo = 0x7fffffff;
        std::int32_t hi = -1;
        const std::int32_t y1 = (ty + 1) * t < img.height_px() ? (ty + 1) * t : img.height_px();
        const std::int32_t x1 = (tx + 1) * t < img.width_px() ? (tx + 1) * t : img.width_px();
        for (std::int32_t y = ty * t; y < y1; ++y) {
          const Pixel* row = img.row_ptr(y);
          for (std::int32_t x = tx * t; x < x1; ++x) {
            const std::int32_t p = row[x];
            lo = p < lo ? p : lo;
            hi = p > hi ? p : hi;
          }
        }
        lo_[ty * ntx_ + tx] = lo;
        hi_[ty * ntx_ + tx] = hi;
        const bool ok = hi - lo >= contrast && hi - lo >= hi / 2;
        thr_[ty * ntx_ + tx] = ok ? (lo + hi) / 2 : -1;
        if (ok) {
          const std::int32_t board_level = dark ? hi : lo;
          if (board_level > 0) {
            ratio_sum_q8 += (static_cast<std::int64_t>((lo + hi) / 2) << 8) / board_level;
            ++valid;
          }
        }
      }
    if (valid == 0) return false;
    const std::int64_t ratio_q8 = ratio_sum_q8 / valid;
    for (std::int32_t k = 0; k < ntx_ * nty_; ++k) {
      if (thr_[k] < 0) thr_[k] = static_cast<std::int32_t>(((dark ? hi_[k] : lo_[k]) * ratio_q8) >> 8);
      thr_sum += thr_[k];
    }
    mean_ = static_cast<std::int32_t>(thr_sum / (ntx_ * nty_));
    return true;
  }

  /// Prepares the interpolated thresholds of row y.
  void begin_row(std::int32_t y) noexcept {
    const std::int32_t t = 1 << log2_;
    const std::int32_t q = y + t / 2;
    const std::int32_t s = q >> log2_;
    const std::int32_t f = q & (t - 1);
    const std::int32_t r0 = clamp(s - 1, nty_);
    const std::int32_t r1 = clamp(s, nty_);
    for (std::int32_t k = 0; k <= ntx_ + 1; ++k) {
      const std::int32_t c = clamp(k - 1, ntx_);
      row_[k] = (thr_[r0 * ntx_ + c] * (t - f) + thr_[r1 * ntx_ + c] * f) >> log2_;
    }
  }
  /// The threshold at column x of the current row, DN.
  std::int32_t threshold_at(std::int32_t x) const noexcept {
    const std::int32_t t = 1 << log2_;
    const std::int32_t q = x + t / 2;
    const std::int32_t s = q >> log2_;
    const std::int32_t f = q & (t - 1);
    return (row_[s] * (t - f) + row_[s + 1] * f) >> log2_;
  }
  template <typename Pixel>
  bool operator()(Pixel p, std::int32_t x) const noexcept {
    const std::int32_t th = threshold_at(x);
    return dark_ ? static_cast<std::int32_t>(p) <= th : static_cast<std::int32_t>(p) > th;
  }
  std::int32_t tile_px() const noexcept { return 1 << log2_; }
  std::int32_t mean_threshold_dn() const noexcept { return mean_; }

 private:
  static std::int32_t clamp(std::int32_t v, std::int32_t n) noexcept { return v < 0 ? 0 : (v >= n ? n - 1 : v); }

  std::int32_t thr_[max_threshold_tiles * max_threshold_tiles] = {};
  std::int32_t lo_[max_threshold_tiles * max_threshold_tiles] = {};
  std::int32_t hi_[max_threshold_tiles * max_threshold_tiles] = {};
  std::int32_t row_[max_threshold_tiles + 2] = {};
  std::int32_t log2_ = 5;
  std::int32_t ntx_ = 1;
  std::int32_t nty_ = 1;
  std::int32_t mean_ = 0;
  bool dark_ = true;
};

/// The board detector. MaxRuns and MaxLabels size the labelling tables (a 640 x 480 image of a
/// 9 x 7 board needs ~1.5k runs and ~100 labels; noise adds labels), MaxDots the dot-like
/// blobs and the largest board (rows * cols). Size about 12 MaxRuns + 84 MaxLabels +
/// 48 MaxDots + 50k (tile tables) bytes: keep it static or inside a longer-lived object.
template <std::size_t MaxRuns = 8192, std::size_t MaxLabels = 2048, std::size_t MaxDots = 512>
class board_detector {
  static_assert(MaxDots >= 9 && MaxDots <= 8192,
                "board_detector needs MaxDots between 9 (a 3 x 3 board) and 8192.");

 public:
  static constexpr std::size_t max_dots = MaxDots;

  /// Detects and orders the dots of `board` in `img` and writes the found dots, sorted by row
  /// then col, to out[0 .. found). out_capacity must be >= rows * cols. On failure nothing
  /// useful is in `out`; the result's error says why (see board_error for the status of each).
  template <typename Pixel>
  board_detection detect(image_view<Pixel> img, const dot_grid_board& board,
                         const board_detect_config& cfg, board_dot* out,
                         std::size_t out_capacity) noexcept {
    board_detection res;
    candidate_count_ = 0;
    const bool cfg_ok = cfg.min_area_px >= 1 && cfg.max_area_px >= 0 && cfg.min_fill > 0.0 &&
                        cfg.max_fill > cfg.min_fill && cfg.max_aspect >= 1.0 &&
                        cfg.centroid_margin_px >= 1 && cfg.centroid_margin_px <= 32 &&
                        cfg.match_tolerance >= 0.05 && cfg.match_tolerance <= 0.45 &&
                        cfg.threshold_dn >= 0 && cfg.min_contrast_dn >= 1 &&
                        static_cast<std::uint8_t>(cfg.threshold) <= static_cast<std::uint8_t>(threshold_mode::fixed) &&
                        (cfg.tile_px == 0 || (cfg.tile_px >= 16 && cfg.tile_px <= 512 &&
                                              (cfg.tile_px & (cfg.tile_px - 1)) == 0));
    if (img.empty() || img.data() == nullptr || !cfg_ok || board.rows < 3 || board.cols < 3 ||
        static_cast<std::size_t>(board.rows) * static_cast<std::size_t>(board.cols) > MaxDots ||
        out == nullptr ||
        out_capacity < static_cast<std::size_t>(board.rows) * static_cast<std::size_t>(board.cols))
      return fail(res, ridgeline::status::invalid_argument, board_error::invalid_argument);

    // 1-2. Threshold and label (integer per-pixel work).
    const bool dark = cfg.polarity == dot_polarity::dark_on_bright;
    status ls = ridgeline::status::ok;
    std::int32_t tile = cfg.tile_px;
    if (tile == 0) {
      tile = 16;
      while (tile * 10 < img.width_px() && tile < 512) tile *= 2;
    }
    if (cfg.threshold == threshold_mode::local_tiles &&
        tiles_.build(img, tile, dark, cfg.min_contrast_dn)) {
      res.threshold_dn = tiles_.mean_threshold_dn();
      ls = labels_.label(img, tiles_);
    } else {
      // Otsu (also when no tile has contrast: the labelling then finds what it finds).
      const std::int32_t t = cfg.threshold == threshold_mode::fixed ? cfg.threshold_dn : otsu_threshold(img);
      res.threshold_dn = t;
      global_threshold g{static_cast<std::uint32_t>(t), dark};
      ls = labels_.label(img, g);
    }
    if (ls == ridgeline::status::buffer_full)
      return fail(res, ls, labels_.overflow() == labelling_overflow::runs ? board_error::run_overflow
                                                                          : board_error::label_overflow);
    if (ls != ridgeline::status::ok) return fail(res, ls, board_error::invalid_argument);
    res.blobs = static_cast<std::int32_t>(labels_.blob_count());

    // 3-4. Filter blobs and centre the dot-like ones.
    const std::int64_t max_area = cfg.max_area_px > 0
                                      ? cfg.max_area_px
                                      : static_cast<std::int64_t>(img.width_px()) * img.height_px() / 20;
    for (std::size_t b = 0; b < labels_.blob_count(); ++b) {
      const blob_moments& m = labels_.blob(b);
      if (m.touches_border) {
        ++res.rejected;
        ++res.rejected_border;
        continue;
      }
      if (m.area_px < cfg.min_area_px || m.area_px > max_area || !dot_shaped(m, cfg)) {
        ++res.rejected;
        continue;
      }
      dot_candidate c;
      if (!grey_centroid(img, b, m, cfg, dark, c)) {
        ++res.rejected;
        continue;
      }
      if (candidate_count_ >= MaxDots)
        return fail(res, ridgeline::status::buffer_full, board_error::candidate_overflow);
      cand_[candidate_count_++] = c;
    }
    res.candidates = static_cast<std::int32_t>(candidate_count_);

    // 5. Grid ordering.
    const board_error ge = order_grid(board, cfg);
    std::int32_t assigned = 0;
    for (std::size_t k = 0; k < candidate_count_; ++k) assigned += cand_[k].assigned ? 1 : 0;
    res.unassigned = res.candidates - assigned;
    if (ge != board_error::none) return fail(res, ridgeline::status::not_found, ge);

    std::size_t n = 0;
    for (std::int32_t row = 0; row < board.rows; ++row)
      for (std::int32_t col = 0; col < board.cols; ++col) {
        const std::int32_t k = cell(imin_ + col, jmin_ + row);
        if (k < 0) continue;
        out[n++] = board_dot{static_cast<std::int16_t>(row), static_cast<std::int16_t>(col),
                             cand_[k].u_px, cand_[k].v_px};
      }
    res.found = static_cast<std::int32_t>(n);
    res.missing = board.rows * board.cols - res.found;
    return res;
  }

  /// The dot-like blobs of the last detect() call, with their relative grid indices.
  std::size_t candidate_count() const noexcept { return candidate_count_; }
  const dot_candidate& candidate(std::size_t i) const noexcept {
    return RIDGELINE_ASSERT(i < candidate_count_), cand_[i];
  }

 private:
  static board_detection fail(board_detection r, ridgeline::status s, board_error e) noexcept {
    r.status = s;
    r.error = e;
    r.found = 0;
    r.missing = 0;
    return r;
  }

  // Pixel-centre covariance of a blob from its integer moments.
  static void covariance(const blob_moments& m, double& cxx, double& cyy, double& cxy) noexcept {
    const double n = static_cast<double>(m.area_px);
    const double mx = m.sum_x / n;
    const double my = m.sum_y / n;
    cxx = m.sum_xx / n - mx * mx + 1.0 / 12.0;  // + the pixel's own extent
    cyy = m.sum_yy / n - my * my + 1.0 / 12.0;
    cxy = m.sum_xy / n - mx * my;
  }

  static bool dot_shaped(const blob_moments& m, const board_detect_config& cfg) noexcept {
    double cxx = 0.0;
    double cyy = 0.0;
    double cxy = 0.0;
    covariance(m, cxx, cyy, cxy);
    const double det = cxx * cyy - cxy * cxy;
    if (!(det > 0.0)) return false;
    const double fill = static_cast<double>(m.area_px) / (12.566370614359172954 * std::sqrt(det));
    const double half_tr = 0.5 * (cxx + cyy);
    const double disc = std::sqrt(half_tr * half_tr - det > 0.0 ? half_tr * half_tr - det : 0.0);
    const double l_min = half_tr - disc;
    const double l_max = half_tr + disc;
    if (!(l_min > 0.0)) return false;
    return fill >= cfg.min_fill && fill <= cfg.max_fill &&
           l_max <= cfg.max_aspect * cfg.max_aspect * l_min;
  }

  // Grey-level centroid of blob b over its widened box (see the header comment).
  template <typename Pixel>
  bool grey_centroid(image_view<Pixel> img, std::size_t b, const blob_moments& m,
                     const board_detect_config& cfg, bool dark, dot_candidate& c) const noexcept {
    const std::int32_t mg = cfg.centroid_margin_px;
    const std::int32_t x0 = m.x_min - mg < 0 ? 0 : m.x_min - mg;
    const std::int32_t y0 = m.y_min - mg < 0 ? 0 : m.y_min - mg;
    const std::int32_t x1 = m.x_max + mg > img.width_px() - 1 ? img.width_px() - 1 : m.x_max + mg;
    const std::int32_t y1 = m.y_max + mg > img.height_px() - 1 ? img.height_px() - 1 : m.y_max + mg;
    const double xc = 0.5 * (x0 + x1);
    const double yc = 0.5 * (y0 + y1);
    // Least-squares plane over the window's frame, background pixels only.
    double a[3][4] = {};
    for (std::int32_t y = y0; y <= y1; ++y) {
      const Pixel* row = img.row_ptr(y);
      const bool edge_row = y == y0 || y == y1;
      std::size_t k = labels_.first_run_of_row(y);
      for (std::int32_t x = x0; x <= x1; x = (edge_row || x != x0) ? x + (edge_row ? 1 : x1 + 1 - x) : x1) {
        while (k < labels_.run_count() && labels_.runs()[k].row == y && labels_.runs()[k].x_last < x) ++k;
        const bool fg = k < labels_.run_count() && labels_.runs()[k].row == y && labels_.runs()[k].x_first <= x;
        if (fg) continue;
        const double f[3] = {1.0, x - xc, y - yc};
        const double val = static_cast<double>(row[x]);
        for (int r = 0; r < 3; ++r) {
          for (int q = 0; q < 3; ++q) a[r][q] += f[r] * f[q];
          a[r][3] += f[r] * val;
        }
      }
    }
    double plane[3] = {};
    if (!solve3(a, plane)) return false;
    // Weighted centroid; pixels of other blobs are skipped.
    double sw = 0.0;
    double swx = 0.0;
    double swy = 0.0;
    for (std::int32_t y = y0; y <= y1; ++y) {
      const Pixel* row = img.row_ptr(y);
      std::size_t k = labels_.first_run_of_row(y);
      for (std::int32_t x = x0; x <= x1; ++x) {
        while (k < labels_.run_count() && labels_.runs()[k].row == y && labels_.runs()[k].x_last < x) ++k;
        const bool fg = k < labels_.run_count() && labels_.runs()[k].row == y && labels_.runs()[k].x_first <= x;
        if (fg && labels_.runs()[k].blob != static_cast<std::int32_t>(b)) continue;
        const double bg = plane[0] + plane[1] * (x - xc) + plane[2] * (y - yc);
        if (!(bg > 0.0)) return false;
        const double val = static_cast<double>(row[x]);
        const double w = dark ? (bg - val) / bg : (val - bg) / bg;
        sw += w;
        swx += w * x;
        swy += w * y;
      }
    }
    if (!(sw > 0.0)) return false;
    c = dot_candidate{};
    c.u_px = swx / sw;
    c.v_px = swy / sw;
    c.area_px = static_cast<std::int32_t>(m.area_px);
    return true;
  }

  // Gauss-Jordan with partial pivoting on an N x (N + 1) augmented matrix.
  template <int N>
  static bool solve(double (&a)[N][N + 1], double (&x)[N]) noexcept {
    for (int col = 0; col < N; ++col) {
      int piv = col;
      for (int r = col + 1; r < N; ++r)
        if (std::fabs(a[r][col]) > std::fabs(a[piv][col])) piv = r;
      if (!(std::fabs(a[piv][col]) > 1e-12)) return false;
      if (piv != col)
        for (int q = 0; q <= N; ++q) {
          const double tmp = a[col][q];
          a[col][q] = a[piv][q];
          a[piv][q] = tmp;
        }
      for (int r = 0; r < N; ++r) {
        if (r == col) continue;
        const double f = a[r][col] / a[col][col];
        for (int q = col; q <= N; ++q) a[r][q] -= f * a[col][q];
      }
    }
    for (int r = 0; r < N; ++r) x[r] = a[r][N] / a[r][r];
    return true;
  }
  static bool solve3(double (&a)[3][4], double (&x)[3]) noexcept { return solve<3>(a, x); }

  // --- grid ordering -------------------------------------------------------------------

  // A homography from relative grid (i, j) to image, in image coordinates relative to
  // (ou, ov) and divided by `scale`.
  struct grid_map {
    double h[8] = {1, 0, 0, 0, 1, 0, 0, 0};
    double ou = 0.0, ov = 0.0, scale = 1.0;
    bool predict(double i, double j, double& u, double& v) const noexcept {
      const double w = h[6] * i + h[7] * j + 1.0;
      if (!(std::fabs(w) > 1e-9)) return false;
      u = ou + scale * (h[0] * i + h[1] * j + h[2]) / w;
      v = ov + scale * (h[3] * i + h[4] * j + h[5]) / w;
      return true;
    }
  };

  // Fits the map to every assigned candidate (least squares, h33 = 1). false if singular.
  bool fit_map(grid_map& g) const noexcept {
    double a[8][9] = {};
    std::int32_t n = 0;
    for (std::size_t k = 0; k < candidate_count_; ++k) {
      const dot_candidate& c = cand_[k];
      if (!c.assigned) continue;
      ++n;
      const double i = c.i;
      const double j = c.j;
      const double u = (c.u_px - g.ou) / g.scale;
      const double v = (c.v_px - g.ov) / g.scale;
      const double ru[8] = {i, j, 1.0, 0.0, 0.0, 0.0, -u * i, -u * j};
      const double rv[8] = {0.0, 0.0, 0.0, i, j, 1.0, -v * i, -v * j};
      for (int r = 0; r < 8; ++r) {
        for (int q = 0; q < 8; ++q) a[r][q] += ru[r] * ru[q] + rv[r] * rv[q];
        a[r][8] += ru[r] * u + rv[r] * v;
      }
    }
    if (n < 4) return false;
    double h[8] = {};
    if (!solve<8>(a, h)) return false;
    for (int r = 0; r < 8; ++r) g.h[r] = h[r];
    return true;
  }

  std::int32_t& cell(std::int32_t i, std::int32_t j) noexcept {
    return cells_[static_cast<std::size_t>((j + half_rows_) * (2 * half_cols_ + 1) + (i + half_cols_))];
  }
  bool in_cells(std::int32_t i, std::int32_t j) const noexcept {
    return i >= -half_cols_ && i <= half_cols_ && j >= -half_rows_ && j <= half_rows_;
  }

  // The four nearest other candidates of k (indices, nearest first; -1 when fewer exist).
  void nearest4(std::size_t k, std::int32_t (&idx)[4]) const noexcept {
    double d[4] = {1e300, 1e300, 1e300, 1e300};
    for (int q = 0; q < 4; ++q) idx[q] = -1;
    for (std::size_t o = 0; o < candidate_count_; ++o) {
      if (o == k) continue;
      const double du = cand_[o].u_px - cand_[k].u_px;
      const double dv = cand_[o].v_px - cand_[k].v_px;
      double dd = du * du + dv * dv;
      std::int32_t oi = static_cast<std::int32_t>(o);
      for (int q = 0; q < 4; ++q)
        if (dd < d[q]) {
          const double td = d[q];
          const std::int32_t ti = idx[q];
          d[q] = dd;
          idx[q] = oi;
          dd = td;
          oi = ti;
        }
    }
  }

  // Tries candidate s as the seed: its four nearest neighbours must form two opposite pairs.
  bool seed_axes(std::size_t s, const board_detect_config& cfg, double (&a)[2], double (&b)[2],
                 std::int32_t (&nb)[4]) const noexcept {
    std::int32_t idx[4];
    nearest4(s, idx);
    if (idx[3] < 0) return false;
    double e[4][2];
    for (int q = 0; q < 4; ++q) {
      e[q][0] = cand_[idx[q]].u_px - cand_[s].u_px;
      e[q][1] = cand_[idx[q]].v_px - cand_[s].v_px;
    }
    // Partner of e[0]: the most opposite of the other three; the remaining two must pair up.
    int p0 = 1;
    for (int q = 2; q < 4; ++q)
      if (e[q][0] * e[0][0] + e[q][1] * e[0][1] < e[p0][0] * e[0][0] + e[p0][1] * e[0][1]) p0 = q;
    int r1 = -1;
    int r2 = -1;
    for (int q = 1; q < 4; ++q) {
      if (q == p0) continue;
      if (r1 < 0) r1 = q; else r2 = q;
    }
    auto opposite = [&](int x, int y) noexcept {
      const double lx = std::sqrt(e[x][0] * e[x][0] + e[x][1] * e[x][1]);
      const double sx = e[x][0] + e[y][0];
      const double sy = e[x][1] + e[y][1];
      return std::sqrt(sx * sx + sy * sy) < 2.0 * cfg.match_tolerance * lx;
    };
    if (!opposite(0, p0) || !opposite(r1, r2)) return false;
    // Mean half-differences are the two axes.
    double ax[2] = {0.5 * (e[0][0] - e[p0][0]), 0.5 * (e[0][1] - e[p0][1])};
    double bx[2] = {0.5 * (e[r1][0] - e[r2][0]), 0.5 * (e[r1][1] - e[r2][1])};
    const double la = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1]);
    const double lb = std::sqrt(bx[0] * bx[0] + bx[1] * bx[1]);
    if (!(la > 0.0) || !(lb > 0.0) || la > 2.0 * lb || lb > 2.0 * la) return false;
    if (std::fabs(ax[0] * bx[0] + ax[1] * bx[1]) > 0.5 * la * lb) return false;  // 60..120 deg
    // Columns run along the axis closer to +u.
    int ia0 = 0, ia1 = p0, ib0 = r1, ib1 = r2;
    if (std::fabs(bx[0]) / lb > std::fabs(ax[0]) / la) {
      const double t0 = ax[0], t1 = ax[1];
      ax[0] = bx[0]; ax[1] = bx[1];
      bx[0] = t0; bx[1] = t1;
      ia0 = r1; ia1 = r2; ib0 = 0; ib1 = p0;
    }
    if (ax[0] < 0.0) {
      ax[0] = -ax[0]; ax[1] = -ax[1];
      const int t = ia0; ia0 = ia1; ia1 = t;
    }
    // Rows: towards a turned by -90 degrees on screen (up) with rows_up, else +90 (down).
    const double ref[2] = {cfg.rows_up ? ax[1] : -ax[1], cfg.rows_up ? -ax[0] : ax[0]};
    if (bx[0] * ref[0] + bx[1] * ref[1] < 0.0) {
      bx[0] = -bx[0]; bx[1] = -bx[1];
      const int t = ib0; ib0 = ib1; ib1 = t;
    }
    a[0] = ax[0]; a[1] = ax[1];
    b[0] = bx[0]; b[1] = bx[1];
    nb[0] = idx[ia0]; nb[1] = idx[ia1]; nb[2] = idx[ib0]; nb[3] = idx[ib1];  // +a, -a, +b, -b
    return true;
  }

  board_error order_grid(const dot_grid_board& board, const board_detect_config& cfg) noexcept {
    const std::size_t n = candidate_count_;
    if (n < 5) return board_error::too_few_dots;
    // Collinearity: the ratio of the principal std deviations of the centres.
    double mu = 0.0, mv = 0.0;
    for (std::size_t k = 0; k < n; ++k) { mu += cand_[k].u_px; mv += cand_[k].v_px; }
    mu /= static_cast<double>(n);
    mv /= static_cast<double>(n);
    double cuu = 0.0, cvv = 0.0, cuv = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double du = cand_[k].u_px - mu;
      const double dv = cand_[k].v_px - mv;
      cuu += du * du; cvv += dv * dv; cuv += du * dv;
    }
    const double ht = 0.5 * (cuu + cvv);
    const double det = cuu * cvv - cuv * cuv;
    const double disc = std::sqrt(ht * ht - det > 0.0 ? ht * ht - det : 0.0);
    if (!(ht - disc > 0.0025 * (ht + disc))) return board_error::collinear_dots;  // std ratio < 0.05

    // Seed: the candidate nearest the centre of all whose neighbours form a cross.
    half_cols_ = board.cols - 1;
    half_rows_ = board.rows - 1;
    std::int32_t seed = -1;
    double a[2] = {}, b[2] = {};
    std::int32_t nb[4] = {};
    bool tried[MaxDots] = {};
    for (std::size_t attempt = 0; attempt < n && seed < 0; ++attempt) {
      std::int32_t best = -1;
      double best_d = 1e300;
      for (std::size_t k = 0; k < n; ++k) {
        if (tried[k]) continue;
        const double d = (cand_[k].u_px - mu) * (cand_[k].u_px - mu) + (cand_[k].v_px - mv) * (cand_[k].v_px - mv);
        if (d < best_d) { best_d = d; best = static_cast<std::int32_t>(k); }
      }
      tried[best] = true;
      if (seed_axes(static_cast<std::size_t>(best), cfg, a, b, nb)) seed = best;
    }
    if (seed < 0) return board_error::no_seed_cell;

    const std::size_t cells = static_cast<std::size_t>(2 * half_cols_ + 1) * static_cast<std::size_t>(2 * half_rows_ + 1);
    for (std::size_t q = 0; q < cells; ++q) cells_[q] = -1;
    auto assign = [&](std::int32_t k, std::int32_t i, std::int32_t j) noexcept {
      cand_[k].assigned = true;
      cand_[k].i = i;
      cand_[k].j = j;
      cell(i, j) = k;
    };
    assign(seed, 0, 0);
    assign(nb[0], 1, 0);
    assign(nb[1], -1, 0);
    assign(nb[2], 0, 1);
    assign(nb[3], 0, -1);
    grid_map g;
    g.ou = cand_[seed].u_px;
    g.ov = cand_[seed].v_px;
    g.scale = std::sqrt(std::sqrt((a[0] * a[0] + a[1] * a[1]) * (b[0] * b[0] + b[1] * b[1])));
    if (!fit_map(g)) return board_error::no_seed_cell;

    // Grow ring by ring (Chebyshev distance from the seed), refitting after each ring.
    const std::int32_t max_ring = half_cols_ > half_rows_ ? half_cols_ : half_rows_;
    for (std::int32_t ring = 1; ring <= max_ring; ++ring) {
      bool any = false;
      for (std::int32_t j = -ring; j <= ring; ++j)
        for (std::int32_t i = -ring; i <= ring; ++i) {
          if ((i > -ring && i < ring && j > -ring && j < ring) || !in_cells(i, j)) continue;
          if (cell(i, j) >= 0) continue;
          double u = 0.0, v = 0.0, ua = 0.0, va = 0.0, ub = 0.0, vb = 0.0;
          if (!g.predict(i, j, u, v) || !g.predict(i + 1, j, ua, va) || !g.predict(i, j + 1, ub, vb)) continue;
          const double sa = std::sqrt((ua - u) * (ua - u) + (va - v) * (va - v));
          const double sb = std::sqrt((ub - u) * (ub - u) + (vb - v) * (vb - v));
          const double tol = cfg.match_tolerance * (sa < sb ? sa : sb);
          std::int32_t best = -1;
          double best_d = tol * tol;
          for (std::size_t k = 0; k < n; ++k) {
            if (cand_[k].assigned) continue;
            const double d = (cand_[k].u_px - u) * (cand_[k].u_px - u) + (cand_[k].v_px - v) * (cand_[k].v_px - v);
            if (d < best_d) { best_d = d; best = static_cast<std::int32_t>(k); }
          }
          if (best >= 0) {
            assign(best, i, j);
            any = true;
          }
        }
      if (any) (void)fit_map(g);
    }

    // The extent fixes the origin.
    imin_ = 1 << 20; jmin_ = 1 << 20;
    std::int32_t imax = -(1 << 20), jmax = -(1 << 20);
    for (std::size_t k = 0; k < n; ++k) {
      if (!cand_[k].assigned) continue;
      if (cand_[k].i < imin_) imin_ = cand_[k].i;
      if (cand_[k].i > imax) imax = cand_[k].i;
      if (cand_[k].j < jmin_) jmin_ = cand_[k].j;
      if (cand_[k].j > jmax) jmax = cand_[k].j;
    }
    const std::int32_t ncols = imax - imin_ + 1;
    const std::int32_t nrows = jmax - jmin_ + 1;
    if (ncols > board.cols || nrows > board.rows) return board_error::grid_too_large;
    if (ncols < board.cols || nrows < board.rows) return board_error::grid_incomplete;
    return board_error::none;
  }

  run_labeller<MaxRuns, MaxLabels> labels_{};
  tile_threshold tiles_{};
  dot_candidate cand_[MaxDots] = {};
  std::size_t candidate_count_ = 0;
  // Relative grid cells (-half_cols..half_cols) x (-half_rows..half_rows): candidate or -1.
  std::int32_t cells_[4 * MaxDots] = {};
  std::int32_t half_cols_ = 0;
  std::int32_t half_rows_ = 0;
  std::int32_t imin_ = 0;
  std::int32_t jmin_ = 0;
};

}  // namespace ridgeline::calib

#endif  // RIDGELINE_CALIB_BOARD_DETECT_HPP
