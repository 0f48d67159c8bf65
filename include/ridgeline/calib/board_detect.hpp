// ridgeline: detection and ordering of the dots of a dot-grid calibration board.
//
// Steps: (1) a threshold: by default a local one from tiles (see tile_threshold), robust to
// uneven light; or Otsu's over the image histogram; or a fixed one;
// (2) run-length encoding and 8-connected labelling in fixed tables (core/run_length_labels.hpp);
// (3) blob filters: area, ellipse fill (area / (4 pi sqrt(det C)), 1 for any filled ellipse,
// C the blob's pixel covariance), aspect ratio, and rejection of blobs touching the image
// border (partly visible dots); (4) a sub-pixel centre per blob: the grey-level centroid over
// the blob's bounding box widened by centroid_margin_px (less where another dot is nearer:
// at most half the gap between the two, so that a neighbour's blurred rim stays out), weighted
// by the fraction of light the dot removes (dark dots: (B - I) / B; bright dots: (I - B) / B),
// where B is a plane fitted to the background pixels on the window's frame, so that a smooth
// illumination gradient neither shifts nor scales the weights; pixels of other blobs are left
// out; (5) grid ordering (calib/grid_order.hpp): a seed dot's two grid steps and a homography
// refitted ring by ring place the candidates on the board's rows and columns.
//
// Index convention (the board has no orientation marker): col increases along the grid
// direction closest to image +u; with rows_up (the default) row increases along the other
// direction, towards -v: that is how a camera sees the FRONT of a board whose X (cols) and
// Y (rows) axes with its normal form a right-handed frame, as calib/types.hpp defines it, so
// (row, col) are the board's own indices. Col 0 is the leftmost column, row 0 the bottom row.
// rows_up = false numbers rows downwards (a mirrored board frame). By default
// (board_detect_config::any_turn false) the board's X axis must thus be within +-45 degrees
// of image +u (a board turned by 180 degrees is labelled from the other corner); a grid that
// fits the board only with rows and columns swapped is grid_turned, not relabelled: for the
// automatic method (every step must be labelled alike, which holds because the steps share
// one orientation) and for an image that defines the world frame, that is more likely a board
// description with rows and columns swapped than a turned board. Keep the board's X axis
// within +-40 degrees of +u there: near 45 degrees the two directions swap.
// With any_turn (free poses: the two-step method) any in-plane angle works, and the labelling
// is still right-handed: when only the swapped reading fits (a non-square board whose row
// axis is nearest +u), col increases along the grid direction that rows would follow, the
// one towards -v (+v without rows_up), and row against the first; so a non-square board
// gets its own indices while its X axis points between +u and -v (-45..135 degrees on
// screen, counter-clockwise from +u) and the 180-degree turn of them otherwise. A square
// board is always read the first way: one of its four turns, chosen by which axis is nearest
// +u. Near the switching angles the seed's local directions decide, once for the whole
// board, so every dot of one image is labelled alike (board_detection::turned says which way
// round the grid was read). Without a marker the origin is fixed only by the grid's extent:
// every row and every column of the board must have at least one dot detected, else the
// result is grid_incomplete (a guess would shift all indices).
//
// This header holds steps 1-4: the thresholds (otsu_threshold, tile_threshold) and, inside
// board_detector, blob filtering (select_dots, dot_shaped) and the centre of a dot, each in its
// own section; blob filtering stays here because apart it would be two short functions over
// the labeller's blobs that nothing else uses. Step 5 is calib/grid_order.hpp, usable on any
// table of points.
//
// Per-pixel thresholding and labelling are integer; the centroid and the grid geometry use
// double (calibration runs off the real-time path), their small linear systems solved by
// Eigen's LU. No heap: every table is inside the board_detector object (see its size).
#ifndef RIDGELINE_CALIB_BOARD_DETECT_HPP
#define RIDGELINE_CALIB_BOARD_DETECT_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/LU>

#include "ridgeline/calib/grid_order.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/run_length_labels.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/otsu_histogram.hpp"
#include "ridgeline/core/result.hpp"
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
  collinear_dots,      ///< no seed, and the dot-like blobs lie on one line (status not_found)
  no_seed_cell,        ///< no dot has two grid steps: opposite neighbour pairs (not_found)
  grid_incomplete,     ///< a whole row or column is missing: the origin is unknown (not_found)
  grid_too_large,      ///< more rows or columns than the board has, either way round (not_found)
  grid_turned,         ///< without any_turn: the grid fits the board only turned by 90 degrees,
                       ///< rows and columns swapped (not_found; see board_detect_config::any_turn)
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
    case board_error::grid_turned: return "the grid fits the board only with rows and columns swapped";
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
  /// Centroid window beyond the blob's box, 1..32 px; >= 3 blur sigma + 1. Less where another
  /// dot is nearer: at most half the gap between the two (at least 1 px).
  std::int32_t centroid_margin_px = 4;
  double match_tolerance = 0.3;    ///< grid match radius, fraction of the local spacing, 0.05..0.45
  bool rows_up = true;             ///< row index increases towards -v (see the header comment)
  /// Whether the board may appear at any in-plane angle (free poses, as the two-step method
  /// takes them). false (the default): the board's X axis must be the grid direction nearest
  /// image +u (within +-45 degrees, or turned by 180 degrees, which labels from the other
  /// corner), as the automatic method and an image that defines the world frame need; a grid
  /// that fits the board only with rows and columns swapped is grid_turned, so that a board
  /// description with rows and columns swapped is not taken for a turned board. true: such a
  /// grid is relabelled as the board turned by 90 degrees (see the header comment).
  bool any_turn = false;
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
  /// The extent of the grid found, before any relabelling: grid_cols along the grid direction
  /// nearest image +u, grid_rows along the other. Set once the ordering has grown a grid (on
  /// success and for grid_incomplete, grid_too_large and grid_turned), else 0. Against the
  /// board's cols x rows it tells a board description with rows and columns swapped
  /// (grid_cols == board.rows and grid_rows == board.cols) from a partly hidden board.
  std::int32_t grid_cols = 0;
  std::int32_t grid_rows = 0;
  bool turned = false;             ///< any_turn: the grid was relabelled as turned by 90 degrees
  constexpr bool ok() const noexcept { return status == ridgeline::status::ok; }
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
  // A histogram of one grey level (not_found) has no split: bin 0.
  const result<otsu_result> o = otsu_threshold_1d(hist, 256, otsu_tie::first);
  const int best_t = o ? static_cast<int>(o->threshold_bin) : 0;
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
/// blobs and the largest board (rows * cols). Size about 12 MaxRuns + 80 MaxLabels +
/// 41 MaxDots + 50k (tile tables) bytes: keep it static or inside a longer-lived object.
template <std::size_t MaxRuns = 8192, std::size_t MaxLabels = 2048, std::size_t MaxDots = 512>
class board_detector {
  static_assert(MaxDots >= 9 && MaxDots <= 8192,
                "board_detector needs MaxDots between 9 (a 3 x 3 board) and 8192.");

 public:
  static constexpr std::size_t max_dots = MaxDots;

  /// Detects and orders the dots of `board` in `img` and writes the found dots, sorted by row
  /// then col, to out[0 .. found). out_capacity must be >= rows * cols. On failure nothing
  /// useful is in `out`; the result's error says why (see board_error for the status of each),
  /// and for the ordering's failures grid_cols x grid_rows is the extent found.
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
    std::size_t dot_like = 0;
    if (!select_dots(img.width_px(), img.height_px(), cfg, res, dot_like))
      return fail(res, ridgeline::status::buffer_full, board_error::candidate_overflow);
    for (std::size_t q = 0; q < dot_like; ++q) {
      const std::size_t b = static_cast<std::size_t>(blob_of_[q]);
      dot_candidate c;
      if (!grey_centroid(img, b, labels_.blob(b), centroid_margin(q, dot_like, cfg), dark, c)) {
        ++res.rejected;
        continue;
      }
      cand_[candidate_count_++] = c;
    }
    res.candidates = static_cast<std::int32_t>(candidate_count_);

    // 5. Grid ordering.
    const grid_order_result go =
        order_.order(cand_, candidate_count_, board, grid_order_config{cfg.match_tolerance, cfg.rows_up, cfg.any_turn});
    res.unassigned = res.candidates - go.assigned;
    res.grid_cols = go.grid_cols;
    res.grid_rows = go.grid_rows;
    res.turned = go.turned;
    if (!go.ok()) return fail(res, ridgeline::status::not_found, board_error_of(go.error));
    const std::size_t n = order_.write_dots(cand_, candidate_count_, out, out_capacity);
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
  // The ordering's failures under their board_error names (invalid_argument cannot happen:
  // detect() checked the board and the tolerance, and there are at most MaxDots candidates).
  static constexpr board_error board_error_of(grid_order_error e) noexcept {
    switch (e) {
      case grid_order_error::none: return board_error::none;
      case grid_order_error::invalid_argument: return board_error::invalid_argument;
      case grid_order_error::too_few_dots: return board_error::too_few_dots;
      case grid_order_error::collinear_dots: return board_error::collinear_dots;
      case grid_order_error::no_seed_cell: return board_error::no_seed_cell;
      case grid_order_error::grid_incomplete: return board_error::grid_incomplete;
      case grid_order_error::grid_too_large: return board_error::grid_too_large;
      case grid_order_error::grid_turned: return board_error::grid_turned;
    }
    return board_error::invalid_argument;
  }

  static board_detection fail(board_detection r, ridgeline::status s, board_error e) noexcept {
    r.status = s;
    r.error = e;
    r.found = 0;
    r.missing = 0;
    return r;
  }

  // --- blob filtering: which connected components count as dots ----------------------

  // Keeps the labeller's blobs that can be dots in blob_of_[0 .. dot_like): not touching the
  // image border (a partly visible dot's centroid is biased), area within bounds, and dot
  // shaped (dot_shaped); counts the others in res.rejected (and rejected_border). false when
  // more than MaxDots pass (candidate_overflow).
  bool select_dots(std::int32_t width_px, std::int32_t height_px, const board_detect_config& cfg,
                   board_detection& res, std::size_t& dot_like) noexcept {
    const std::int64_t max_area = cfg.max_area_px > 0 ? cfg.max_area_px
                                                      : static_cast<std::int64_t>(width_px) * height_px / 20;
    dot_like = 0;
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
      if (dot_like >= MaxDots) return false;
      blob_of_[dot_like++] = static_cast<std::int32_t>(b);
    }
    return true;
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

  // Whether a blob is shaped like a dot: ellipse fill within min_fill..max_fill and aspect
  // ratio (of the principal std deviations) at most max_aspect (see the header comment).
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

  // --- the centre of a dot -------------------------------------------------------------

  // The centroid margin of dot-like blob q of `count`: at most half the gap to the nearest
  // other dot-like blob, so that no window reaches a neighbour's blurred rim, which is not
  // foreground but darkens the window on one side and pulls the centroid towards it (0.1 to
  // 0.3 px with 5 px gaps); at least 1 px. The gap is measured along the line between the
  // centres, each blob's extent along it taken from its covariance as a filled ellipse's
  // (2 sqrt(d' C d)): bounding boxes would understate it for a turned board.
  std::int32_t centroid_margin(std::size_t q, std::size_t count, const board_detect_config& cfg) const noexcept {
    const blob_moments& m = labels_.blob(static_cast<std::size_t>(blob_of_[q]));
    double mxx = 0.0, myy = 0.0, mxy = 0.0;
    covariance(m, mxx, myy, mxy);
    const double mu = static_cast<double>(m.sum_x) / static_cast<double>(m.area_px);
    const double mv = static_cast<double>(m.sum_y) / static_cast<double>(m.area_px);
    double gap = static_cast<double>(2 * cfg.centroid_margin_px);
    for (std::size_t o = 0; o < count; ++o) {
      if (o == q) continue;
      const blob_moments& n = labels_.blob(static_cast<std::size_t>(blob_of_[o]));
      const double du = static_cast<double>(n.sum_x) / static_cast<double>(n.area_px) - mu;
      const double dv = static_cast<double>(n.sum_y) / static_cast<double>(n.area_px) - mv;
      const double dist = std::sqrt(du * du + dv * dv);
      // Cheap rejection: blobs farther than both extents plus the widest margin cannot matter.
      if (dist - 0.5 * (m.x_max - m.x_min + m.y_max - m.y_min + n.x_max - n.x_min + n.y_max - n.y_min) -
              4.0 > gap)
        continue;
      if (!(dist > 0.0)) return 1;
      double nxx = 0.0, nyy = 0.0, nxy = 0.0;
      covariance(n, nxx, nyy, nxy);
      const double cu = du / dist, cv = dv / dist;
      const double em = mxx * cu * cu + 2.0 * mxy * cu * cv + myy * cv * cv;
      const double en = nxx * cu * cu + 2.0 * nxy * cu * cv + nyy * cv * cv;
      const double g = dist - 2.0 * std::sqrt(em > 0.0 ? em : 0.0) - 2.0 * std::sqrt(en > 0.0 ? en : 0.0);
      gap = g < gap ? g : gap;
    }
    const std::int32_t half = static_cast<std::int32_t>(std::floor(0.5 * gap));
    return half < 1 ? 1 : (half < cfg.centroid_margin_px ? half : cfg.centroid_margin_px);
  }

  // The plane of the background: the 3 x 3 normal equations a (augmented by the right-hand
  // side), solved by LU with partial pivoting; false if a pivot is below 1e-12 (singular).
  static bool solve_plane(const double (&a)[3][4], double (&x)[3]) noexcept {
    Eigen::Matrix3d m;
    Eigen::Vector3d rhs;
    for (int r = 0; r < 3; ++r) {
      for (int q = 0; q < 3; ++q) m(r, q) = a[r][q];
      rhs(r) = a[r][3];
    }
    const Eigen::PartialPivLU<Eigen::Matrix3d> lu(m);
    if (!(lu.matrixLU().diagonal().cwiseAbs().minCoeff() > 1e-12)) return false;
    const Eigen::Vector3d p = lu.solve(rhs);
    for (int r = 0; r < 3; ++r) x[r] = p(r);
    return true;
  }

  // Grey-level centroid of blob b over its box widened by mg px (see the header comment).
  template <typename Pixel>
  bool grey_centroid(image_view<Pixel> img, std::size_t b, const blob_moments& m, std::int32_t mg,
                     bool dark, dot_candidate& c) const noexcept {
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
    if (!solve_plane(a, plane)) return false;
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

  run_labeller<MaxRuns, MaxLabels> labels_{};
  tile_threshold tiles_{};
  dot_candidate cand_[MaxDots] = {};
  std::size_t candidate_count_ = 0;
  std::int32_t blob_of_[MaxDots] = {};  // the labeller's blob of each dot-like blob
  grid_orderer<MaxDots> order_{};
};

}  // namespace ridgeline::calib

#endif  // RIDGELINE_CALIB_BOARD_DETECT_HPP
