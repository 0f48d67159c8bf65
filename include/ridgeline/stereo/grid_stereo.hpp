// ridgeline: the laser-grid stereo pipeline in one call (issue 14): a pair of images of a
// projected laser grid in, the 3-D points of its crossings out, on caller-provided fixed
// storage. This is what a firmware user calls.
//
// Stages, per image, then for the pair (docs/grid.md, "The pipeline and the tools"):
//  1. FLM (grid/flm.hpp, seed section 2.2): integer crossing candidates, row band by row band
//     through an integral image of Capacity::band_rows rows (seed eqs. 1-3).
//  2. The grid spacing, per image, when the caller gives none: the median distance of each
//     candidate to its nearest neighbour. Not in the seed (its R is set by hand, section
//     2.3.2); it is what lets one set of defaults work from 45 to 100 px spacing.
//  3. RCM (grid/rcm.hpp, seed section 2.3): the sub-pixel crossing with covariance, ROI radius
//     tied to the spacing. Two candidates refined onto one crossing (near occlusion edges) keep
//     one point: the seed's redundancy removal (eqs. 2-3) applied again after the correction.
//  4. Grid topology (grid/topology.hpp): neighbours and (i, j).
//  5. Undistortion (stereo/undistort.hpp) with each camera's model.
//  6. Matching (stereo/epipolar_match.hpp, seed section 2.3.4): epipolar distance plus topology
//     consistency, one-to-one with a left-right check, a reason for every point left unmatched.
//  7. Triangulation (stereo/triangulate.hpp): optimal (Lindstrom's niter2 on the essential
//     matrix; the seed's "parallax reconstruction", section 2.3.4), with each point's covariance.
// Every count is in the report: candidates, refined, rejected by refine_outcome, indexed,
// matched, unmatched by reason, overflows.
//
// No heap, no exceptions: grid_stereo_pipeline<Capacity> holds all storage (a few MB for the
// host capacities: place it statically or allocate it once). The stages are public too
// (detect, refine, index, match_and_triangulate) so that a benchmark or a device with its own
// scheduling can run them one at a time; run() is the one call.
#ifndef RIDGELINE_STEREO_GRID_STEREO_HPP
#define RIDGELINE_STEREO_GRID_STEREO_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/grid/flm.hpp"
#include "ridgeline/grid/integral_image.hpp"
#include "ridgeline/grid/rcm.hpp"
#include "ridgeline/grid/topology.hpp"
#include "ridgeline/grid/types.hpp"
#include "ridgeline/stereo/epipolar_match.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"
#include "ridgeline/stereo/triangulate.hpp"
#include "ridgeline/stereo/undistort.hpp"

namespace ridgeline {
namespace stereo {

/// The capacities of a pipeline: the widest image, the rows of FLM's integral-image band, the
/// most crossings (candidates) per image and the most matched points.
template <std::int32_t MaxWidthPx, std::int32_t BandRows, std::size_t MaxCrossings>
struct grid_stereo_capacities {
  static_assert(MaxWidthPx >= 16 && BandRows >= 16 && MaxCrossings >= 4,
                "grid_stereo_capacities<MaxWidthPx, BandRows, MaxCrossings>: images must be at least "
                "16 px wide, the FLM band at least 16 rows (it also holds the filter margins), and "
                "at least 4 crossings per image.");
  static_assert(MaxCrossings <= 32767, "grid_stereo_capacities: at most 32767 crossings (16-bit grid indices).");
  static constexpr std::int32_t max_width_px = MaxWidthPx;
  static constexpr std::int32_t band_rows = BandRows;
  static constexpr std::size_t max_crossings = MaxCrossings;
};

/// Ready-made capacities.
struct grid_stereo_capacity {
  /// Host tools: images up to 8192 px wide, a 512-row band, 4096 crossings per image (~25 MB).
  using host = grid_stereo_capacities<8192, 512, 4096>;
  /// The seed's 2048 x 2048 cameras on a device: a 160-row band (its filter margins take 74
  /// rows at 5 px strips), 1024 crossings per image (~2.7 MB).
  using seed_device = grid_stereo_capacities<2048, 160, 1024>;
};

/// The number of refine_outcome values (grid/types.hpp).
inline constexpr int refine_outcome_count = 7;
static_assert(static_cast<int>(grid::refine_outcome::strip_ends) + 1 == refine_outcome_count,
              "grid_stereo.hpp: refine_outcome gained a value; update refine_outcome_count to count it.");

/// What the caller may set. Zeros mean "automatic" as documented per field; the sub-stage
/// configurations are used as given except for the fields named here.
struct grid_stereo_config {
  /// Strip width (FWHM, px): FLM's strip_width_px (rounded) and RCM's strip sigma
  /// (FWHM / 2.3548). 0: measured per image (detail::estimate_strip_fwhm), or
  /// flm.strip_width_px as given when measure_strip_width is false or the measure fails.
  float strip_width_px = 0.0f;
  bool measure_strip_width = true;
  /// Grid spacing in the images (px). 0: estimated per image from the FLM candidates.
  float spacing_px = 0.0f;
  /// RCM ROI radius (px). 0: rcm_config_for's 0.4 x the spacing (seed section 2.3.2).
  float roi_radius_px = 0.0f;
  /// FLM's Hessian threshold override, as a fraction: flm_config::det_permille / 1000; 0: flm
  /// as given.
  float relative_threshold = 0.0f;
  /// Matching: largest epipolar distance (px); 0: match.max_epipolar_px as given.
  float max_epipolar_px = 0.0f;
  grid::flm_config flm{};
  grid::topology_config topology{};  ///< spacing_px is replaced by the (estimated) spacing
  match_config match{};
};

/// Which image of the pair.
enum class side : std::uint8_t { left = 0, right = 1 };

/// One image's counts.
struct grid_camera_report {
  /// FLM candidates kept (<= max_crossings); candidates = refined + duplicates + rejected.
  std::int32_t candidates = 0;
  std::int32_t candidate_overflow = 0;  ///< FLM candidates dropped: the array was full
  std::int32_t peak_overflow = 0;       ///< FLM maxima lost: its peak workspace was full
  std::int32_t refined = 0;             ///< RCM outcome ok, duplicates not counted
  std::int32_t duplicates = 0;          ///< refined onto a crossing another candidate gave (removed)
  std::int32_t rejected[refine_outcome_count] = {};  ///< per refine_outcome (index 0, ok, unused)
  std::int32_t undistort_failed = 0;    ///< refined, but outside the distortion's inverse
  std::int32_t indexed = 0;             ///< in the main topology component: (i, j) known
  std::int32_t components = 0;          ///< topology components
  float spacing_px = 0.0f;              ///< the spacing used (given or estimated)
  float strip_width_px = 0.0f;          ///< the strip width used (given or measured)
  grid::flm_report flm{};
  grid::topology_stats topology{};
};

/// The whole pair's counts.
struct grid_stereo_report {
  grid_camera_report left{};
  grid_camera_report right{};
  float strip_width_px = 0.0f;  ///< the left image's strip width
  float spacing_px = 0.0f;      ///< the left image's spacing (the overlay's scale)
  float roi_radius_px = 0.0f;   ///< the left image's RCM ROI radius
  std::int32_t matched = 0;               ///< pairs from the matcher
  std::int32_t triangulation_failed = 0;  ///< pairs whose rays do not meet in front of both cameras
  std::int32_t point_overflow = 0;        ///< triangulated pairs that did not fit (never > 0 today)
  std::int32_t points = 0;                ///< 3-D points written
  /// Points of each image per unmatched_reason (index 0: matched).
  std::uint32_t unmatched_left[unmatched_reason_count] = {};
  std::uint32_t unmatched_right[unmatched_reason_count] = {};
  match_stats match{};
};

/// A short name of unmatched_reason number k (for reports).
constexpr const char* unmatched_reason_name(int k) noexcept { return to_string(static_cast<unmatched_reason>(k)); }

/// One 3-D point: a matched crossing of both images.
struct grid_stereo_point {
  std::int32_t left = -1;   ///< index into camera(side::left).points
  std::int32_t right = -1;  ///< index into camera(side::right).points
  std::int16_t i = 0;       ///< grid indices of the left crossing (valid when indexed)
  std::int16_t j = 0;
  bool indexed = false;
  float u_left_px = 0.0f, v_left_px = 0.0f;    ///< refined crossing, as seen (distorted)
  float u_right_px = 0.0f, v_right_px = 0.0f;
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;   ///< left camera frame
  double cov_mm2[6] = {};                      ///< xx, xy, xz, yy, yz, zz
  float epipolar_px = 0.0f;                    ///< the pair's RMS epipolar distance
  float reprojection_left_px = 0.0f, reprojection_right_px = 0.0f;
};

/// One image's working data, readable after the stages ran.
template <std::size_t MaxCrossings>
struct grid_camera_data {
  grid::crossing_candidate candidates[MaxCrossings];
  grid::crossing_point points[MaxCrossings];  ///< one per candidate, same order (outcome says);
                                              ///< duplicates removed from both (refine())
  normalized_point normalized[MaxCrossings];
  std::int32_t match[MaxCrossings];           ///< the point of the other image it matched, or -1
  std::size_t candidate_count = 0;
  std::size_t point_count = 0;
  grid::grid_topology<MaxCrossings> topology;
};

namespace detail {

/// The k-th smallest of v[0..n) (0-based), reordering v (quickselect).
inline float select_kth(float* v, std::size_t n, std::size_t k) noexcept {
  std::size_t lo = 0, hi = n - 1;
  while (lo < hi) {
    const float pivot = v[lo + (hi - lo) / 2];
    std::size_t i = lo, j = hi;
    while (i <= j) {
      while (v[i] < pivot) ++i;
      while (pivot < v[j]) --j;
      if (i <= j) {
        const float t = v[i];
        v[i] = v[j];
        v[j] = t;
        ++i;
        if (j == 0) break;
        --j;
      }
    }
    if (k <= j) hi = j;
    else if (k >= i) lo = i;
    else break;
  }
  return v[k];
}

/// The strip width (FWHM, px) measured in the image: on every step-th row, each run of pixels
/// brighter than background + 6 noise (FLM's levels) and at most 48 px long (a vertical strip
/// crossing the row; a horizontal strip along the row gives a longer run and is skipped) gives
/// the width at half its height above the local base (the darkest pixel within 4 px outside the
/// run; the run must stand out of it by 6 noise and a third of the strip contrast), the edges
/// interpolated linearly. The median of all runs; 0 when fewer than 8. Not in
/// the seed (its W is known, section 2.2.2); it lets one set of defaults work on strips from 3
/// to 12 px. Integer scan, float per run.
template <typename Pixel, std::size_t N>
float estimate_strip_fwhm(const image_view<Pixel>& img, const grid::flm_levels& lv, float (&scratch)[N]) noexcept {
  const std::int32_t W = img.width_px(), H = img.height_px();
  if (!lv.usable || W < 16 || H < 16) return 0.0f;
  const std::int32_t thr = lv.background_dn + 6 * lv.noise_dn;
  const std::int32_t step = H / 96 > 1 ? H / 96 : 1;
  std::size_t n = 0;
  for (std::int32_t y = step / 2; y < H && n < N; y += step) {
    const Pixel* p = img.row_ptr(y);
    std::int32_t x = 4;
    while (x < W - 4 && n < N) {
      if (static_cast<std::int32_t>(p[x]) <= thr) {
        ++x;
        // Skip the background 8 pixels at a time (a branch-free maximum per block); the
        // first block with a pixel above thr is scanned pixel by pixel as before.
        while (x + 8 <= W - 4) {
          std::int32_t hi = static_cast<std::int32_t>(p[x]);
          for (std::int32_t k = 1; k < 8; ++k) {
            const std::int32_t v = static_cast<std::int32_t>(p[x + k]);
            hi = v > hi ? v : hi;
          }
          if (hi > thr) break;
          x += 8;
        }
        continue;
      }
      const std::int32_t a = x;
      std::int32_t peak_x = x;
      while (x < W - 4 && static_cast<std::int32_t>(p[x]) > thr) {
        if (p[x] > p[peak_x]) peak_x = x;
        ++x;
      }
      const std::int32_t b = x;  // the run is [a, b)
      if (b - a > 48 || b >= W - 4) continue;
      std::int32_t base = p[a - 1];
      for (std::int32_t k = a - 4; k < a; ++k) base = static_cast<std::int32_t>(p[k]) < base ? p[k] : base;
      for (std::int32_t k = b; k < b + 4; ++k) base = static_cast<std::int32_t>(p[k]) < base ? p[k] : base;
      // A strip stands out of its local base by a good part of the strips' contrast; a brighter
      // surface (a nearer face, a texture patch) only lifts the base.
      const std::int32_t height = static_cast<std::int32_t>(p[peak_x]) - base;
      if (height < 6 * lv.noise_dn || 3 * height < lv.contrast_dn) continue;
      const float half = 0.5f * static_cast<float>(base + static_cast<std::int32_t>(p[peak_x]));
      std::int32_t l = peak_x, r = peak_x;
      while (l > a - 4 && static_cast<float>(p[l - 1]) > half) --l;
      while (r < b + 3 && static_cast<float>(p[r + 1]) > half) ++r;
      if (l <= a - 4 || r >= b + 3) continue;  // the half level is not crossed near the run
      const float pl = static_cast<float>(p[l]), pl1 = static_cast<float>(p[l - 1]);
      const float pr = static_cast<float>(p[r]), pr1 = static_cast<float>(p[r + 1]);
      const float el = static_cast<float>(l) - (pl - half) / (pl - pl1);
      const float er = static_cast<float>(r) + (pr - half) / (pr - pr1);
      scratch[n++] = er - el;
    }
  }
  if (n < 8) return 0.0f;
  return select_kth(scratch, n, n / 2);
}

/// The median nearest-neighbour distance of n candidates (px); 0 for fewer than 4. The nearest
/// neighbour of a crossing is one grid step away along a strip, so the median is the spacing
/// as long as most candidates are true crossings. Candidates sorted by v_px (FLM's order) are
/// searched outwards from each one until the row distance alone exceeds the best found (the
/// same minimum as comparing all pairs, in about O(n sqrt n)); any other order compares all
/// pairs, O(n^2).
template <std::size_t N>
float median_neighbour_distance(const grid::crossing_candidate* c, std::size_t n, float (&scratch)[N]) noexcept {
  if (n < 4) return 0.0f;
  const std::size_t m = n < N ? n : N;
  bool sorted = true;
  for (std::size_t k = 1; k < n && sorted; ++k) sorted = c[k - 1].v_px <= c[k].v_px;
  const auto d2_of = [&](std::size_t a, std::size_t b) {
    const std::int64_t du = c[a].u_px - c[b].u_px, dv = c[a].v_px - c[b].v_px;
    return du * du + dv * dv;
  };
  for (std::size_t a = 0; a < m; ++a) {
    std::int64_t best = -1;
    const auto consider = [&](std::size_t b) {
      const std::int64_t d2 = d2_of(a, b);
      if (d2 > 0 && (best < 0 || d2 < best)) best = d2;
    };
    if (sorted) {
      // Rows further than sqrt(best) cannot hold a nearer neighbour; d2 == 0 (a repeated
      // position) is skipped as in the full comparison.
      for (std::size_t b = a + 1; b < n; ++b) {
        const std::int64_t dv = c[b].v_px - c[a].v_px;
        if (best >= 0 && dv * dv > best) break;
        consider(b);
      }
      for (std::size_t b = a; b-- > 0;) {
        const std::int64_t dv = c[a].v_px - c[b].v_px;
        if (best >= 0 && dv * dv > best) break;
        consider(b);
      }
    } else {
      for (std::size_t b = 0; b < n; ++b)
        if (b != a) consider(b);
    }
    scratch[a] = best < 0 ? 0.0f : std::sqrt(static_cast<float>(best));
  }
  return select_kth(scratch, m, m / 2);
}

}  // namespace detail

/// The pipeline with its storage. Not copyable in practice (megabytes); construct once.
template <typename Capacity = grid_stereo_capacity::host>
class grid_stereo_pipeline {
  static constexpr std::size_t N = Capacity::max_crossings;
  // FLM's workspace: the band's integral image (its filter margins included in band_rows) and
  // the coarse rows at the finest step (flm_coarse_words with step 1).
  static constexpr std::size_t integral_capacity = grid::integral_words(Capacity::max_width_px, Capacity::band_rows) +
                                                   6 * (static_cast<std::size_t>(Capacity::max_width_px) + 2) + 1;
  static constexpr std::int32_t peak_capacity = static_cast<std::int32_t>(4 * N);

 public:
  using camera_data = grid_camera_data<N>;

  /// Checks the rig and the configuration and resolves the configuration's automatic fields
  /// that do not depend on the images. Clears every result. Returns ok; invalid_argument for
  /// a camera with a non-positive size or focal length, an FLM or matching configuration out
  /// of range; too_large for an image wider than Capacity::max_width_px.
  [[nodiscard]] status begin(const stereo_rig& rig, const grid_stereo_config& cfg) noexcept {
    report_ = grid_stereo_report{};
    point_count_ = 0;
    for (camera_data* c : {&cams_[0], &cams_[1]}) c->candidate_count = c->point_count = 0;
    rig_ = rig;
    cfg_ = cfg;
    ready_ = false;
    if (cfg.strip_width_px > 0.0f) cfg_.flm.strip_width_px = static_cast<std::int32_t>(std::lround(cfg.strip_width_px));
    if (cfg.relative_threshold > 0.0f) cfg_.flm.det_permille = static_cast<std::int32_t>(std::lround(cfg.relative_threshold * 1000.0f));
    if (cfg.max_epipolar_px > 0.0f) cfg_.match.max_epipolar_px = cfg.max_epipolar_px;
    if (grid::validate(cfg_.flm) != status::ok) return status::invalid_argument;
    if (!(cfg.spacing_px >= 0.0f) || !(cfg.roi_radius_px >= 0.0f) || !(cfg.strip_width_px >= 0.0f))
      return status::invalid_argument;
    for (const camera_view* v : {&rig.left, &rig.right}) {
      if (v->width_px < 16 || v->height_px < 16 || !(v->camera.fx_px > 0.0) || !(v->camera.fy_px > 0.0))
        return status::invalid_argument;
      if (v->width_px > Capacity::max_width_px) return status::too_large;
    }
    cfg_strip_width_px_ = cfg.strip_width_px;
    auto_strip_ = cfg.measure_strip_width;
    ready_ = true;
    return status::ok;
  }

  /// Stage 1, FLM on one image (its size must be the rig's camera's). Returns ok; buffer_full
  /// when candidates or FLM maxima were dropped for capacity (counted; the rest is valid);
  /// invalid_argument when begin() did not succeed or the image does not fit the rig;
  /// too_large when Capacity::band_rows cannot hold one band and the filter margins of the
  /// (measured) strip width.
  template <typename Pixel>
  [[nodiscard]] status detect(side s, image_view<Pixel> img) noexcept {
    if (!ready_ || !fits(s, img)) return status::invalid_argument;
    camera_data& c = cams_[slot(s)];
    grid_camera_report& r = cam_report(s);
    // The strip width, measured per image when the caller gives none.
    grid::flm_config fc = cfg_.flm;
    r.strip_width_px = cfg_strip_width_px_ > 0.0f ? cfg_strip_width_px_ : static_cast<float>(fc.strip_width_px);
    // The frame's levels, measured once: the strip measure and FLM both use them (they depend
    // on level_row_step and min_contrast_noise, not on the strip width set below).
    const grid::flm_levels levels = grid::measure_levels(img, fc);
    if (!(cfg_strip_width_px_ > 0.0f) && auto_strip_) {
      const float w = detail::estimate_strip_fwhm(img, levels, scratch_);
      if (w > 0.0f) {
        const float lo = static_cast<float>(grid::flm_min_strip_width_px), hi = static_cast<float>(grid::flm_max_strip_width_px);
        r.strip_width_px = w < lo ? lo : (w > hi ? hi : w);
        fc.strip_width_px = static_cast<std::int32_t>(std::lround(r.strip_width_px));
      }
    }
    if (s == side::left) report_.strip_width_px = r.strip_width_px;
    const grid::flm_workspace ws{integral_, integral_capacity, peaks_, peak_capacity};
    // Too few rows for one band beyond the filter margins at this strip width: a capacity limit.
    if (grid::flm_workspace_words(img.width_px(), 1, fc) > integral_capacity) return status::too_large;
    const status st = grid::find_crossings(img, fc, levels, ws, c.candidates, static_cast<std::int32_t>(N), r.flm);
    if (st == status::invalid_argument) return st;
    c.candidate_count = static_cast<std::size_t>(r.flm.candidates);
    c.point_count = 0;
    r.candidates = r.flm.candidates;
    r.candidate_overflow = r.flm.candidate_overflow;
    r.peak_overflow = r.flm.peak_overflow;
    return st;
  }

  /// Stage 2 and 3, the spacing, RCM on the image detect() saw, and the removal of duplicates
  /// (two candidates refined onto one crossing: remove_duplicates). Returns ok; invalid_argument
  /// when detect() has not run on this side, the image does not fit, or the RCM configuration
  /// derived from the strip width, spacing and ROI radius is out of range (e.g. a spacing so
  /// small that the ROI is below 4 px).
  template <typename Pixel>
  [[nodiscard]] status refine(side s, image_view<Pixel> img) noexcept {
    if (!ready_ || !fits(s, img)) return status::invalid_argument;
    camera_data& c = cams_[slot(s)];
    grid_camera_report& r = cam_report(s);
    float spacing = cfg_.spacing_px > 0.0f ? cfg_.spacing_px
                                           : detail::median_neighbour_distance(c.candidates, c.candidate_count, scratch_);
    if (!(spacing > 0.0f)) spacing = cfg_.topology.spacing_px;  // too few candidates to tell
    r.spacing_px = spacing;
    grid::rcm_config rc = grid::rcm_config_for(r.strip_width_px / 2.3548f, spacing);
    if (cfg_.roi_radius_px > 0.0f) rc.roi_radius_px = cfg_.roi_radius_px;
    const result<grid::rcm_refiner> refiner = grid::rcm_refiner::create(rc);
    if (!refiner) return status::invalid_argument;
    if (s == side::left) {
      report_.spacing_px = spacing;
      report_.roi_radius_px = refiner.value().config().roi_radius_px;
    }
    std::size_t ok_count = 0;
    const status st = refiner.value().refine_all(img, c.candidates, c.candidate_count, c.points, N, &ok_count);
    if (st != status::ok) return st;
    c.point_count = c.candidate_count;
    for (int k = 0; k < refine_outcome_count; ++k) r.rejected[k] = 0;
    for (std::size_t k = 0; k < c.point_count; ++k)
      if (c.points[k].outcome != grid::refine_outcome::ok) ++r.rejected[static_cast<int>(c.points[k].outcome)];
    r.duplicates = remove_duplicates(c, 0.25f * spacing);
    r.refined = static_cast<std::int32_t>(ok_count) - r.duplicates;
    return status::ok;
  }

  /// Stage 4 and 5, topology and undistortion of one image's refined crossings. Returns ok, or
  /// invalid_argument when begin() did not succeed.
  [[nodiscard]] status index(side s) noexcept {
    if (!ready_) return status::invalid_argument;
    camera_data& c = cams_[slot(s)];
    grid_camera_report& r = cam_report(s);
    grid::topology_config tc = cfg_.topology;
    tc.spacing_px = r.spacing_px > 0.0f ? r.spacing_px : tc.spacing_px;
    const status st = c.topology.build(c.points, c.point_count, tc);
    if (st != status::ok) return st;
    r.topology = c.topology.stats();
    r.components = r.topology.components;
    r.indexed = 0;
    for (std::size_t k = 0; k < c.point_count; ++k) r.indexed += c.topology.node(k).indexed ? 1 : 0;
    const camera_view& v = s == side::left ? rig_.left : rig_.right;
    std::size_t failed = 0;
    const status su = undistort_crossings(v.camera, c.points, c.point_count, c.normalized, &failed);
    if (su != status::ok) return su;
    // undistort_crossings counts the unrefined crossings too; only the refined ones failed.
    r.undistort_failed = static_cast<std::int32_t>(failed) - (static_cast<std::int32_t>(c.point_count) - r.refined);
    return status::ok;
  }

  /// Stage 6 and 7, matching and triangulation. Returns ok, or what the matcher returns
  /// (invalid_argument for a matching configuration out of range).
  [[nodiscard]] status match_and_triangulate() noexcept {
    if (!ready_) return status::invalid_argument;
    point_count_ = 0;
    const match_input in[2] = {
        {cams_[0].normalized, cams_[0].point_count, cams_[0].topology.nodes(), cams_[0].topology.components()},
        {cams_[1].normalized, cams_[1].point_count, cams_[1].topology.nodes(), cams_[1].topology.components()}};
    const status st = matcher_.match(rig_, in[0], in[1], cfg_.match);
    if (st != status::ok) return st;
    const match_stats& ms = matcher_.stats();
    report_.match = ms;
    for (int k = 0; k < unmatched_reason_count; ++k) {
      report_.unmatched_left[k] = ms.left[k];
      report_.unmatched_right[k] = ms.right[k];
    }
    report_.matched = static_cast<std::int32_t>(matcher_.match_count());
    for (int s = 0; s < 2; ++s)
      for (std::size_t k = 0; k < cams_[s].point_count; ++k) cams_[s].match[k] = -1;
    for (std::size_t k = 0; k < matcher_.match_count(); ++k) {
      const stereo_match& m = matcher_.match_at(k);
      triangulated_point t;
      if (triangulate(rig_, cams_[0].normalized[m.left], cams_[1].normalized[m.right], t) != status::ok) {
        ++report_.triangulation_failed;
        continue;
      }
      if (point_count_ >= N) {
        ++report_.point_overflow;
        continue;
      }
      grid_stereo_point& p = points_[point_count_++];
      const grid::crossing_point& a = cams_[0].points[m.left];
      const grid::crossing_point& b = cams_[1].points[m.right];
      const grid::grid_node& node = cams_[0].topology.node(static_cast<std::size_t>(m.left));
      p.left = m.left;
      p.right = m.right;
      p.indexed = node.indexed;
      p.i = node.i;
      p.j = node.j;
      p.u_left_px = a.u_px;
      p.v_left_px = a.v_px;
      p.u_right_px = b.u_px;
      p.v_right_px = b.v_px;
      p.x_mm = t.X_mm.x();
      p.y_mm = t.X_mm.y();
      p.z_mm = t.X_mm.z();
      const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
      for (int e = 0; e < 6; ++e) p.cov_mm2[e] = t.cov_mm2(idx[e][0], idx[e][1]);
      p.epipolar_px = m.epipolar_px;
      p.reprojection_left_px = static_cast<float>(t.reprojection_left_px);
      p.reprojection_right_px = static_cast<float>(t.reprojection_right_px);
      cams_[0].match[m.left] = m.right;
      cams_[1].match[m.right] = m.left;
    }
    report_.points = static_cast<std::int32_t>(point_count_);
    return status::ok;
  }

  /// The one call: begin, then every stage on both images. Returns ok; buffer_full when some
  /// stage dropped data for capacity (counted in the report; the points are valid);
  /// invalid_argument or too_large as begin() and the stages (the report then holds what was
  /// done so far).
  template <typename Pixel>
  [[nodiscard]] status run(const stereo_rig& rig, image_view<Pixel> left, image_view<Pixel> right,
                           const grid_stereo_config& cfg) noexcept {
    status st = begin(rig, cfg);
    if (st != status::ok) return st;
    bool full = false;
    const image_view<Pixel> img[2] = {left, right};
    for (int k = 0; k < 2; ++k) {
      const side s = static_cast<side>(k);
      st = detect(s, img[k]);
      if (st == status::buffer_full) full = true;
      else if (st != status::ok) return st;
      if ((st = refine(s, img[k])) != status::ok) return st;
      if ((st = index(s)) != status::ok) return st;
    }
    if ((st = match_and_triangulate()) != status::ok) return st;
    return full || report_.point_overflow > 0 ? status::buffer_full : status::ok;
  }

  const grid_stereo_report& report() const noexcept { return report_; }
  const camera_data& camera(side s) const noexcept { return cams_[slot(s)]; }
  std::size_t point_count() const noexcept { return point_count_; }
  const grid_stereo_point& point(std::size_t k) const noexcept { return points_[k]; }
  const grid_stereo_point* points() const noexcept { return points_; }
  /// Why crossing k of image s is unmatched (unmatched_reason::matched when it is); valid
  /// after match_and_triangulate().
  unmatched_reason reason(side s, std::size_t k) const noexcept {
    return s == side::left ? matcher_.left_reason(k) : matcher_.right_reason(k);
  }

 private:
  static constexpr int slot(side s) noexcept { return s == side::left ? 0 : 1; }

  // Two FLM candidates near an occlusion or fold edge can refine to one crossing (each fits
  // the same two strips). Of refined points closer than min_px (a quarter of the spacing: true
  // crossings are a spacing apart) the one with the smaller covariance trace stays; the others
  // leave both arrays, which stay parallel. Returns how many left. O(n^2) distance tests.
  static std::int32_t remove_duplicates(camera_data& c, float min_px) noexcept {
    const float min2 = min_px * min_px;
    std::int32_t removed = 0;
    std::size_t kept = 0;
    for (std::size_t a = 0; a < c.point_count; ++a) {
      const grid::crossing_point& p = c.points[a];
      bool drop = false;
      if (p.outcome == grid::refine_outcome::ok) {
        const float tp = p.cov_uu_px2 + p.cov_vv_px2;
        for (std::size_t b = 0; b < c.point_count && !drop; ++b) {
          const grid::crossing_point& q = c.points[b];
          if (b == a || q.outcome != grid::refine_outcome::ok) continue;
          const float du = p.u_px - q.u_px, dv = p.v_px - q.v_px;
          if (!(du * du + dv * dv < min2)) continue;
          const float tq = q.cov_uu_px2 + q.cov_vv_px2;
          drop = tq < tp || (tq == tp && b < a);  // the better one, or the first of equals, stays
        }
      }
      if (drop) {
        ++removed;
        continue;
      }
      c.points[kept] = c.points[a];
      c.candidates[kept] = c.candidates[a];
      ++kept;
    }
    c.point_count = c.candidate_count = kept;
    return removed;
  }
  grid_camera_report& cam_report(side s) noexcept { return s == side::left ? report_.left : report_.right; }
  template <typename Pixel>
  bool fits(side s, const image_view<Pixel>& img) const noexcept {
    const camera_view& v = s == side::left ? rig_.left : rig_.right;
    return img.data() != nullptr && img.width_px() == v.width_px && img.height_px() == v.height_px;
  }

  stereo_rig rig_{};
  grid_stereo_config cfg_{};
  bool ready_ = false;
  bool auto_strip_ = true;
  float cfg_strip_width_px_ = 0.0f;
  grid_stereo_report report_{};
  camera_data cams_[2];
  std::uint32_t integral_[integral_capacity];
  grid::flm_peak peaks_[peak_capacity];
  float scratch_[N];
  epipolar_matcher<N> matcher_;
  grid_stereo_point points_[N];
  std::size_t point_count_ = 0;
};

}  // namespace stereo
}  // namespace ridgeline

#endif  // RIDGELINE_STEREO_GRID_STEREO_HPP
