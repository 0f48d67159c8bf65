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
// out; (5) grid ordering: a seed dot with two grid steps (two pairs of opposite neighbours
// among its six nearest, the most orthogonal pair) gives the two grid directions; a homography
// from grid to image, refitted after each ring, predicts the next ring of dots, corrected by
// the residual of the placed neighbours (the lens distortion the homography leaves), which are
// matched within match_tolerance of the local spacing. The steps found are a basis of the dot
// lattice but, under strong tilt and perspective, not always the board's own axes (a sheared
// basis such as a and a - b); when the grid grown fits the board neither way round, a shear
// of the basis whose extent is exactly the board's is taken instead. This holds for tilts of
// 45 degrees and more in any direction (foreshortening 0.7 plus perspective convergence).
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

/// A dot-like blob before grid ordering (for inspection).
struct dot_candidate {
  double u_px = 0.0;
  double v_px = 0.0;
  std::int32_t area_px = 0;
  /// Grid index relative to the seed along its two steps (when assigned). Under strong tilt
  /// these steps can be a sheared basis of the lattice (see the header comment), so (i, j)
  /// need not be the board's axes; the output's (row, col) are.
  std::int32_t i = 0;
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
    const std::int64_t max_area = cfg.max_area_px > 0
                                      ? cfg.max_area_px
                                      : static_cast<std::int64_t>(img.width_px()) * img.height_px() / 20;
    std::size_t dot_like = 0;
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
      if (dot_like >= MaxDots) return fail(res, ridgeline::status::buffer_full, board_error::candidate_overflow);
      blob_of_[dot_like++] = static_cast<std::int32_t>(b);
    }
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
    const board_error ge = order_grid(board, cfg, res);
    std::int32_t assigned = 0;
    for (std::size_t k = 0; k < candidate_count_; ++k) assigned += cand_[k].assigned ? 1 : 0;
    res.unassigned = res.candidates - assigned;
    if (ge != board_error::none) return fail(res, ridgeline::status::not_found, ge);

    const std::int32_t cells = board.rows * board.cols;
    for (std::int32_t q = 0; q < cells; ++q) slot_[q] = -1;
    for (std::size_t k = 0; k < candidate_count_; ++k) {
      if (!cand_[k].assigned) continue;
      std::int32_t row = 0, col = 0;
      board_index(cand_[k], row, col);
      slot_[row * board.cols + col] = static_cast<std::int32_t>(k);
    }
    std::size_t n = 0;
    for (std::int32_t q = 0; q < cells; ++q) {
      const std::int32_t k = slot_[q];
      if (k < 0) continue;
      out[n++] = board_dot{static_cast<std::int16_t>(q / board.cols), static_cast<std::int16_t>(q % board.cols),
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
    // false where the denominator is not positive: w = 1 at the seed, and it keeps its sign
    // over the whole board plane in front of the camera, so a cell beyond that is no dot.
    bool predict(double i, double j, double& u, double& v) const noexcept {
      const double w = h[6] * i + h[7] * j + 1.0;
      if (!(w > 1e-6)) return false;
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

  // The K nearest other candidates of k (indices, nearest first; -1 when fewer exist).
  template <int K>
  void nearest(std::size_t k, std::int32_t (&idx)[K]) const noexcept {
    double d[K];
    for (int q = 0; q < K; ++q) {
      d[q] = 1e300;
      idx[q] = -1;
    }
    for (std::size_t o = 0; o < candidate_count_; ++o) {
      if (o == k) continue;
      const double du = cand_[o].u_px - cand_[k].u_px;
      const double dv = cand_[o].v_px - cand_[k].v_px;
      double dd = du * du + dv * dv;
      std::int32_t oi = static_cast<std::int32_t>(o);
      for (int q = 0; q < K; ++q)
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

  // Tries candidate s as the seed. Among its six nearest neighbours, two that are opposite
  // (e + e' shorter than 2 match_tolerance |e|) form a grid step; s is a seed when two such
  // steps, at 45..135 degrees and within 2:1 in length, exist. Of several, the most
  // orthogonal pair is taken: under a 45-degree tilt about the board's diagonal plus
  // perspective, the short diagonal a - b can be shorter than b (the four nearest are then
  // +-a and +-(a - b), a sheared basis at ~50 degrees, against ~65 for a and b). Six
  // neighbours hold b then too. A dot on the board's edge has one step only.
  bool seed_axes(std::size_t s, const board_detect_config& cfg, double (&a)[2], double (&b)[2],
                 std::int32_t (&nb)[4]) const noexcept {
    constexpr int k_near = 6;
    std::int32_t idx[k_near];
    nearest(s, idx);
    double e[k_near][2];
    double len[k_near];
    int m = 0;
    for (; m < k_near && idx[m] >= 0; ++m) {
      e[m][0] = cand_[idx[m]].u_px - cand_[s].u_px;
      e[m][1] = cand_[idx[m]].v_px - cand_[s].v_px;
      len[m] = std::sqrt(e[m][0] * e[m][0] + e[m][1] * e[m][1]);
    }
    if (m < 4) return false;
    // Opposite pairs: each neighbour with its most opposite unpaired partner.
    int pair[k_near / 2][2];
    int np = 0;
    bool used[k_near] = {};
    for (int x = 0; x < m; ++x) {
      if (used[x]) continue;
      int best = -1;
      double best_s = 2.0 * cfg.match_tolerance * len[x];
      for (int y = x + 1; y < m; ++y) {
        if (used[y]) continue;
        const double sx = e[x][0] + e[y][0];
        const double sy = e[x][1] + e[y][1];
        const double sl = std::sqrt(sx * sx + sy * sy);
        if (sl < best_s) { best_s = sl; best = y; }
      }
      if (best < 0) continue;
      used[x] = used[best] = true;
      pair[np][0] = x;
      pair[np][1] = best;
      ++np;
    }
    // The most orthogonal acceptable pair of steps (smallest |cos|).
    int pa = -1, pb = -1;
    double best_cos = 0.7;  // 45..135 degrees
    for (int p = 0; p < np; ++p)
      for (int q = p + 1; q < np; ++q) {
        const double ax = 0.5 * (e[pair[p][0]][0] - e[pair[p][1]][0]);
        const double ay = 0.5 * (e[pair[p][0]][1] - e[pair[p][1]][1]);
        const double bx = 0.5 * (e[pair[q][0]][0] - e[pair[q][1]][0]);
        const double by = 0.5 * (e[pair[q][0]][1] - e[pair[q][1]][1]);
        const double la = std::sqrt(ax * ax + ay * ay);
        const double lb = std::sqrt(bx * bx + by * by);
        if (!(la > 0.0) || !(lb > 0.0) || la > 2.0 * lb || lb > 2.0 * la) continue;
        const double c = std::fabs(ax * bx + ay * by) / (la * lb);
        if (c < best_cos) { best_cos = c; pa = p; pb = q; }
      }
    if (pa < 0) return false;
    // Mean half-differences are the two axes.
    int ia0 = pair[pa][0], ia1 = pair[pa][1], ib0 = pair[pb][0], ib1 = pair[pb][1];
    double ax[2] = {0.5 * (e[ia0][0] - e[ia1][0]), 0.5 * (e[ia0][1] - e[ia1][1])};
    double bx[2] = {0.5 * (e[ib0][0] - e[ib1][0]), 0.5 * (e[ib0][1] - e[ib1][1])};
    const double la = std::sqrt(ax[0] * ax[0] + ax[1] * ax[1]);
    const double lb = std::sqrt(bx[0] * bx[0] + bx[1] * bx[1]);
    // Columns run along the axis closer to +u.
    if (std::fabs(bx[0]) / lb > std::fabs(ax[0]) / la) {
      const double t0 = ax[0], t1 = ax[1];
      ax[0] = bx[0]; ax[1] = bx[1];
      bx[0] = t0; bx[1] = t1;
      int t = ia0; ia0 = ib0; ib0 = t;
      t = ia1; ia1 = ib1; ib1 = t;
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

  // Whether the centres lie on one line: the ratio of their principal std deviations < 0.05.
  // Only asked once no seed is found, to name the reason: a long thin board seen at a slant
  // (3 x 64 dots foreshortened to 0.7) has a ratio of 0.02 and is still a grid.
  bool centres_collinear(double mu, double mv) const noexcept {
    double cuu = 0.0, cvv = 0.0, cuv = 0.0;
    for (std::size_t k = 0; k < candidate_count_; ++k) {
      const double du = cand_[k].u_px - mu;
      const double dv = cand_[k].v_px - mv;
      cuu += du * du; cvv += dv * dv; cuv += du * dv;
    }
    const double ht = 0.5 * (cuu + cvv);
    const double det = cuu * cvv - cuv * cuv;
    const double disc = std::sqrt(ht * ht - det > 0.0 ? ht * ht - det : 0.0);
    return !(ht - disc > 0.0025 * (ht + disc));
  }

  // A labelling (col, row) = l (i, j) + offset of the relative indices.
  struct labelling {
    std::int32_t l[2][2] = {{1, 0}, {0, 1}};
    std::int32_t col0 = 0, row0 = 0;  // offsets: the smallest col and row become 0
    std::int32_t ncols = 0, nrows = 0;
  };

  // The extent of the assigned candidates under x.l; sets x's offsets and extent.
  void measure(labelling& x) const noexcept {
    std::int32_t cmin = 1 << 30, cmax = -(1 << 30), rmin = 1 << 30, rmax = -(1 << 30);
    for (std::size_t k = 0; k < candidate_count_; ++k) {
      if (!cand_[k].assigned) continue;
      const std::int32_t c = x.l[0][0] * cand_[k].i + x.l[0][1] * cand_[k].j;
      const std::int32_t r = x.l[1][0] * cand_[k].i + x.l[1][1] * cand_[k].j;
      cmin = c < cmin ? c : cmin;
      cmax = c > cmax ? c : cmax;
      rmin = r < rmin ? r : rmin;
      rmax = r > rmax ? r : rmax;
    }
    x.col0 = -cmin;
    x.row0 = -rmin;
    x.ncols = cmax - cmin + 1;
    x.nrows = rmax - rmin + 1;
  }

  // The labelling whose rows are the functionals f (of (i, j), det +-1), oriented as the
  // seed is: col along the one whose grid direction is nearest image +u, pointing to +u;
  // row signed so that det > 0, which keeps the handedness of (i, j).
  labelling oriented(const std::int32_t (&f)[2][2], const double (&a)[2], const double (&b)[2]) const noexcept {
    const std::int32_t det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
    // Columns of f^-1: the (i, j) steps along which one functional grows and the other stays.
    const std::int32_t inv[2][2] = {{f[1][1] * det, -f[0][1] * det}, {-f[1][0] * det, f[0][0] * det}};
    double d[2][2];
    for (int q = 0; q < 2; ++q) {
      d[q][0] = inv[0][q] * a[0] + inv[1][q] * b[0];
      d[q][1] = inv[0][q] * a[1] + inv[1][q] * b[1];
    }
    const double n0 = std::sqrt(d[0][0] * d[0][0] + d[0][1] * d[0][1]);
    const double n1 = std::sqrt(d[1][0] * d[1][0] + d[1][1] * d[1][1]);
    const int c = std::fabs(d[1][0]) * n0 > std::fabs(d[0][0]) * n1 ? 1 : 0;
    const std::int32_t sc = d[c][0] < 0.0 ? -1 : 1;
    labelling x;
    for (int q = 0; q < 2; ++q) {
      x.l[0][q] = sc * f[c][q];
      x.l[1][q] = f[1 - c][q];
    }
    if (x.l[0][0] * x.l[1][1] - x.l[0][1] * x.l[1][0] < 0)
      for (int q = 0; q < 2; ++q) x.l[1][q] = -x.l[1][q];
    measure(x);
    return x;
  }

  board_error order_grid(const dot_grid_board& board, const board_detect_config& cfg,
                         board_detection& res) noexcept {
    const std::size_t n = candidate_count_;
    if (n < 5) return board_error::too_few_dots;
    double mu = 0.0, mv = 0.0;
    for (std::size_t k = 0; k < n; ++k) { mu += cand_[k].u_px; mv += cand_[k].v_px; }
    mu /= static_cast<double>(n);
    mv /= static_cast<double>(n);

    // Seed: the candidate nearest the centre of all whose neighbours form a cross.
    std::int32_t seed = -1;
    double a[2] = {}, b[2] = {};
    std::int32_t nb[4] = {};
    for (std::size_t k = 0; k < n; ++k) tried_[k] = false;
    for (std::size_t attempt = 0; attempt < n && seed < 0; ++attempt) {
      std::int32_t best = -1;
      double best_d = 1e300;
      for (std::size_t k = 0; k < n; ++k) {
        if (tried_[k]) continue;
        const double d = (cand_[k].u_px - mu) * (cand_[k].u_px - mu) + (cand_[k].v_px - mv) * (cand_[k].v_px - mv);
        if (d < best_d) { best_d = d; best = static_cast<std::int32_t>(k); }
      }
      tried_[best] = true;
      if (seed_axes(static_cast<std::size_t>(best), cfg, a, b, nb)) seed = best;
    }
    if (seed < 0) return centres_collinear(mu, mv) ? board_error::collinear_dots : board_error::no_seed_cell;

    auto assign = [&](std::int32_t k, std::int32_t i, std::int32_t j) noexcept {
      cand_[k].assigned = true;
      cand_[k].i = i;
      cand_[k].j = j;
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

    // Grow ring by ring (Chebyshev distance from the seed), refitting after each ring. Each
    // cell is visited once, in its ring; at ring 1 the seed's cross is already placed. The
    // rings may reach rows + cols - 2: a sheared basis (see below) spans the board so far.
    const std::int32_t max_ring = board.rows + board.cols - 2;
    for (std::int32_t ring = 1; ring <= max_ring; ++ring) {
      std::int32_t added = 0;
      for (std::int32_t j = -ring; j <= ring; ++j)
        for (std::int32_t i = -ring; i <= ring; ++i) {
          if (i > -ring && i < ring && j > -ring && j < ring) continue;  // inside the ring
          if (ring == 1 && (i == 0 || j == 0)) continue;                // the seed's cross
          double u = 0.0, v = 0.0, ua = 0.0, va = 0.0, ub = 0.0, vb = 0.0;
          if (!g.predict(i, j, u, v) || !g.predict(i + 1, j, ua, va) || !g.predict(i, j + 1, ub, vb)) continue;
          const double sa = std::sqrt((ua - u) * (ua - u) + (va - v) * (va - v));
          const double sb = std::sqrt((ub - u) * (ub - u) + (vb - v) * (vb - v));
          const double tol = cfg.match_tolerance * (sa < sb ? sa : sb);
          // Plus the mean residual of the placed neighbours: what the one homography does
          // not model (lens distortion: 0.3 spacing and more at the edge of a wide-angle
          // view with k1 = -0.35) varies slowly across the grid.
          double du = 0.0, dv = 0.0;
          std::int32_t nn = 0;
          for (std::size_t k = 0; k < n; ++k) {
            const dot_candidate& c = cand_[k];
            if (!c.assigned || c.i < i - 1 || c.i > i + 1 || c.j < j - 1 || c.j > j + 1) continue;
            double pu = 0.0, pv = 0.0;
            if (!g.predict(c.i, c.j, pu, pv)) continue;
            du += c.u_px - pu;
            dv += c.v_px - pv;
            ++nn;
          }
          if (nn > 0) {
            u += du / nn;
            v += dv / nn;
          }
          std::int32_t best = -1;
          double best_d = tol * tol;
          for (std::size_t k = 0; k < n; ++k) {
            if (cand_[k].assigned) continue;
            const double d = (cand_[k].u_px - u) * (cand_[k].u_px - u) + (cand_[k].v_px - v) * (cand_[k].v_px - v);
            if (d < best_d) { best_d = d; best = static_cast<std::int32_t>(k); }
          }
          if (best >= 0) {
            assign(best, i, j);
            ++added;
          }
        }
      // A ring without a dot: the board (convex, its dots 8-connected in any basis the seed
      // can have) ends inside the previous ring.
      if (added == 0) break;
      (void)fit_map(g);
    }

    // The labelling: the seed's axes, or when the grid grown with them fits the board
    // neither way round, a shear of them whose extent is exactly the board's. A seed's steps
    // are a basis of the dot lattice, but not always the board's own axes (see seed_axes):
    // with (a, a - b) the board appears as a parallelogram, too wide in (i, j).
    const std::int32_t identity[2][2] = {{1, 0}, {0, 1}};
    labelling x = oriented(identity, a, b);
    auto fits = [&](const labelling& y, bool turned) noexcept {
      return turned ? y.ncols <= board.rows && y.nrows <= board.cols : y.ncols <= board.cols && y.nrows <= board.rows;
    };
    auto exact = [&](const labelling& y, bool turned) noexcept {
      return turned ? y.ncols == board.rows && y.nrows == board.cols : y.ncols == board.cols && y.nrows == board.rows;
    };
    if (!fits(x, false) && !fits(x, true)) {
      const std::int32_t shears[4][2][2] = {{{1, 0}, {1, 1}}, {{1, 0}, {1, -1}}, {{1, 1}, {0, 1}}, {{1, -1}, {0, 1}}};
      for (const auto& f : shears) {
        const labelling y = oriented(f, a, b);
        if (exact(y, false) || exact(y, true)) {
          x = y;
          break;
        }
      }
    }
    res.grid_cols = x.ncols;
    res.grid_rows = x.nrows;
    turned_ = false;
    if (exact(x, false)) {
      // The board as seen.
    } else if (exact(x, true)) {
      // A non-square board whose row axis is nearest +u. Turned by 90 degrees:
      // (col, row) = (row', -col') + const, a rotation, so the handedness is kept.
      if (!cfg.any_turn) return board_error::grid_turned;
      turned_ = true;
    } else if (fits(x, false) || (fits(x, true) && cfg.any_turn)) {
      return board_error::grid_incomplete;
    } else {
      return fits(x, true) ? board_error::grid_turned : board_error::grid_too_large;
    }
    if (turned_) {
      labelling t;
      for (int q = 0; q < 2; ++q) {
        t.l[0][q] = x.l[1][q];
        t.l[1][q] = -x.l[0][q];
      }
      measure(t);
      x = t;
    }
    res.turned = turned_;
    label_ = x;
    return board_error::none;
  }

  // The board (row, col) of an assigned candidate (see order_grid).
  void board_index(const dot_candidate& c, std::int32_t& row, std::int32_t& col) const noexcept {
    col = label_.l[0][0] * c.i + label_.l[0][1] * c.j + label_.col0;
    row = label_.l[1][0] * c.i + label_.l[1][1] * c.j + label_.row0;
  }

  run_labeller<MaxRuns, MaxLabels> labels_{};
  tile_threshold tiles_{};
  dot_candidate cand_[MaxDots] = {};
  std::size_t candidate_count_ = 0;
  std::int32_t blob_of_[MaxDots] = {};  // the labeller's blob of each dot-like blob
  bool tried_[MaxDots] = {};            // seed search: candidates already tried
  std::int32_t slot_[MaxDots] = {};     // output: board index row * cols + col -> candidate or -1
  labelling label_{};                   // of the last successful ordering
  bool turned_ = false;
};

}  // namespace ridgeline::calib

#endif  // RIDGELINE_CALIB_BOARD_DETECT_HPP
