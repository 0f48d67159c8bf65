// ridgeline: a depth map over caller storage, and the builder that resamples profiles into it.
//
// A depth map is the paper's "depth map data space" (section 3.3, Figure 10): a uniform grid of
// heights Z over X (across the laser line) and Y (along the scan), in real distance units.
// Heights are integer micrometres (int32) with one invalid value; positions are micrometres.
//
// The builder is the per-profile path, so it is integer only (a Cortex-M without FPU runs it):
// each profile's points are binned onto the X grid where they are dense and linearly
// interpolated where they are sparse (never across a gap wider than max_gap_um); the profile's
// scan position (trigger index x pitch, or encoder count x um per count) is quantised to the
// nearest row; several profiles in one row are averaged; rows skipped between two profiles are
// filled along Y only across at most max_gap_rows. Everything dropped is counted. A profile
// costs time in proportion to its points and the cells between them (the cells it touches),
// not the map's width; a row written after skipped rows fills them across the width.
#ifndef RIDGELINE_DEPTH_DEPTH_MAP_HPP
#define RIDGELINE_DEPTH_DEPTH_MAP_HPP

#include <cstddef>
#include <cstdint>
#include <limits>

#include "ridgeline/calib/profile_point.hpp"
#include "ridgeline/config.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {

namespace detail {
/// floor(a / b) for b > 0.
constexpr std::int64_t floor_div(std::int64_t a, std::int64_t b) noexcept {
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}
/// a / b rounded to nearest, halves away from zero, for b > 0.
constexpr std::int64_t div_round(std::int64_t a, std::int64_t b) noexcept {
  return a >= 0 ? (a + b / 2) / b : -((-a + b / 2) / b);
}
/// floor(a / b) and the remainder a - floor(a / b) b in [0, b), for b > 0: one division for
/// floor_div, div_round and the ceiling (floor + (remainder != 0)) of the same quotient.
struct floor_quotient {
  std::int64_t q = 0;
  std::int64_t r = 0;
  /// div_round(a, b) from the same quotient: halves away from zero (a >= 0: up; a < 0: down).
  constexpr std::int64_t rounded(bool a_negative, std::int64_t b) const noexcept {
    return q + (a_negative ? (r > b / 2 ? 1 : 0) : (r >= b - b / 2 ? 1 : 0));
  }
  constexpr std::int64_t ceil() const noexcept { return q + (r != 0 ? 1 : 0); }
};
constexpr floor_quotient floor_divmod(std::int64_t a, std::int64_t b) noexcept {
  floor_quotient f{a / b, a % b};
  if (f.r < 0) {
    f.q -= 1;
    f.r += b;
  }
  return f;
}
#if defined(__SIZEOF_INT128__)
#define RIDGELINE_DETAIL_BUILDER_RECIPROCALS 1
/// Steps up to this many um between two points interpolate by multiplication (reciprocals).
inline constexpr std::int64_t reciprocal_max_step_um = 256;
/// m[d] = floor((2^64 - 1) / d) + 1 = 2^64 / d + e (0 < e <= 1) for d = 2 .. 256: floor(x / d) =
/// (x m[d]) >> 64 exactly when x d < 2^64 (the product's error x e / 2^64 stays below 1 / d,
/// and the fraction of x / d is at most 1 - 1 / d). 2 KB of constants.
struct reciprocal_table {
  std::uint64_t m[reciprocal_max_step_um + 1] = {};
};
constexpr reciprocal_table make_reciprocals() noexcept {
  reciprocal_table t{};
  for (std::int64_t d = 2; d <= reciprocal_max_step_um; ++d) t.m[d] = ~std::uint64_t{0} / static_cast<std::uint64_t>(d) + 1u;
  return t;
}
inline constexpr reciprocal_table reciprocals = make_reciprocals();
/// div_round(n, d) for 2 <= d <= 256 and |n| < 2^40 (then x = |n| + d / 2 has x d < 2^49).
constexpr std::int64_t div_round_small(std::int64_t n, std::int64_t d) noexcept {
  __extension__ using u128 = unsigned __int128;
  // Without a branch on the sign (dz changes sign from point to point): |n| and the result's
  // sign by the sign mask.
  const std::uint64_t sign = static_cast<std::uint64_t>(0) - static_cast<std::uint64_t>(n < 0);
  const std::uint64_t x = ((static_cast<std::uint64_t>(n) ^ sign) - sign) + static_cast<std::uint64_t>(d / 2);
  const auto q = static_cast<std::uint64_t>((static_cast<u128>(x) * reciprocals.m[d]) >> 64);
  return static_cast<std::int64_t>((q ^ sign) - sign);
}
#else
#define RIDGELINE_DETAIL_BUILDER_RECIPROCALS 0
#endif
/// Clamps a 64-bit height to the valid int32 range (never produces depth_invalid_um).
constexpr std::int32_t clamp_height_um(std::int64_t z) noexcept {
  return z > std::numeric_limits<std::int32_t>::max()
             ? std::numeric_limits<std::int32_t>::max()
             : (z <= depth_invalid_um ? depth_invalid_um + 1 : static_cast<std::int32_t>(z));
}
}  // namespace detail

/// A mutable, non-owning view of a depth map: width_cells x height_cells heights (int32 um,
/// depth_invalid_um where empty) in caller memory, row j (scan position) starting at
/// data + j * stride_cells. The centre of cell (i, j) is at X = x0_um + i * dx_um,
/// Y = y0_um + j * dy_um. Read-only users take it by const reference and only read.
class depth_map {
 public:
  constexpr depth_map() noexcept = default;

  /// Checked construction. invalid_argument: null data with a non-empty size, a size < 0 or
  /// > 32767 cells (the labelling tables use 16-bit coordinates), stride < width, or a pitch
  /// <= 0.
  static result<depth_map> create(std::int32_t* data, std::int32_t width_cells,
                                  std::int32_t height_cells, std::int32_t stride_cells,
                                  std::int32_t dx_um, std::int32_t dy_um, std::int32_t x0_um = 0,
                                  std::int32_t y0_um = 0) noexcept {
    if (width_cells < 0 || height_cells < 0 || width_cells > 32767 || height_cells > 32767)
      return status::invalid_argument;
    if (stride_cells < width_cells || dx_um <= 0 || dy_um <= 0) return status::invalid_argument;
    if (data == nullptr && width_cells > 0 && height_cells > 0) return status::invalid_argument;
    return depth_map(data, width_cells, height_cells, stride_cells, dx_um, dy_um, x0_um, y0_um);
  }

  /// Unchecked construction; the caller has validated the arguments as create() does.
  constexpr depth_map(std::int32_t* data, std::int32_t width_cells, std::int32_t height_cells,
                      std::int32_t stride_cells, std::int32_t dx_um, std::int32_t dy_um,
                      std::int32_t x0_um = 0, std::int32_t y0_um = 0) noexcept
      : data_(data), width_(width_cells), height_(height_cells), stride_(stride_cells), dx_(dx_um),
        dy_(dy_um), x0_(x0_um), y0_(y0_um) {}

  constexpr std::int32_t* data() const noexcept { return data_; }
  constexpr std::int32_t width_cells() const noexcept { return width_; }
  constexpr std::int32_t height_cells() const noexcept { return height_; }
  constexpr std::int32_t stride_cells() const noexcept { return stride_; }
  constexpr std::int32_t dx_um() const noexcept { return dx_; }
  constexpr std::int32_t dy_um() const noexcept { return dy_; }
  constexpr std::int32_t x0_um() const noexcept { return x0_; }
  constexpr std::int32_t y0_um() const noexcept { return y0_; }
  constexpr bool empty() const noexcept { return width_ == 0 || height_ == 0; }
  /// X of the centre of column i, um (64-bit: i * dx may exceed int32 on huge maps).
  constexpr std::int64_t cell_x_um(std::int32_t i) const noexcept {
    return static_cast<std::int64_t>(x0_) + static_cast<std::int64_t>(i) * dx_;
  }
  /// Y of the centre of row j, um.
  constexpr std::int64_t cell_y_um(std::int32_t j) const noexcept {
    return static_cast<std::int64_t>(y0_) + static_cast<std::int64_t>(j) * dy_;
  }
  /// dx * dy, um^2.
  constexpr std::int64_t cell_area_um2() const noexcept {
    return static_cast<std::int64_t>(dx_) * dy_;
  }

  constexpr std::int32_t* row_ptr(std::int32_t j) const noexcept {
    return RIDGELINE_ASSERT(j >= 0 && j < height_), data_ + static_cast<std::ptrdiff_t>(j) * stride_;
  }
  constexpr std::int32_t at(std::int32_t i, std::int32_t j) const noexcept {
    return RIDGELINE_ASSERT(i >= 0 && i < width_), row_ptr(j)[i];
  }
  constexpr std::int32_t& ref(std::int32_t i, std::int32_t j) const noexcept {
    return RIDGELINE_ASSERT(i >= 0 && i < width_), row_ptr(j)[i];
  }
  constexpr bool valid(std::int32_t i, std::int32_t j) const noexcept {
    return at(i, j) != depth_invalid_um;
  }
  /// Sets every cell to z_um (depth_invalid_um to clear the map).
  constexpr void fill(std::int32_t z_um) const noexcept {
    for (std::int32_t j = 0; j < height_; ++j) {
      std::int32_t* r = row_ptr(j);
      for (std::int32_t i = 0; i < width_; ++i) r[i] = z_um;
    }
  }
  /// Number of cells that hold a height.
  constexpr std::int64_t valid_count() const noexcept {
    std::int64_t n = 0;
    for (std::int32_t j = 0; j < height_; ++j) {
      const std::int32_t* r = row_ptr(j);
      for (std::int32_t i = 0; i < width_; ++i) n += r[i] != depth_invalid_um ? 1 : 0;
    }
    return n;
  }

 private:
  std::int32_t* data_ = nullptr;
  std::int32_t width_ = 0;
  std::int32_t height_ = 0;
  std::int32_t stride_ = 0;
  std::int32_t dx_ = 1;
  std::int32_t dy_ = 1;
  std::int32_t x0_ = 0;
  std::int32_t y0_ = 0;
};

/// What the builder does when the scan position goes backward (after commercial profilers'
/// encoder trigger modes). Positions are compared in um along +Y; an encoder that counts down
/// while the part moves forward takes a negative scale.
enum class scan_direction_mode : std::uint8_t {
  /// A backward move is tracked: after it, a profile is accepted only when its position exceeds
  /// the furthest position reached so far (strictly), so ground scanned once is never written
  /// again. Also drops a profile at exactly the furthest position (the axis stood still).
  track_backward,
  /// Profiles taken while moving backward (position below the previous profile's, accepted or
  /// not) are dropped; as soon as the motion is forward again (position >= the previous
  /// profile's) profiles are accepted, also over ground already scanned: those rows are then
  /// written again (the later pass wins, see depth_map_builder).
  ignore_backward,
  /// Every profile is written at its position, whatever the direction (back-and-forth scans).
  bidirectional,
};

/// How the builder resamples. All lengths in um, positions relative to the map's grid.
struct depth_builder_config {
  scan_direction_mode direction = scan_direction_mode::track_backward;
  /// Two neighbouring points of a profile further apart than this in X are not interpolated
  /// between: the cells between them stay empty (unless a point falls into them). Must be >= 0.
  std::int32_t max_gap_um = 200;
  /// When two written rows are separated by 1..max_gap_rows empty rows, those rows are filled by
  /// linear interpolation along Y (cell by cell, only where both ends hold a height and the cell
  /// is still empty); wider gaps stay empty. 0 disables filling. Must be >= 0.
  std::int32_t max_gap_rows = 2;
  /// Points with Z outside [z_min_um, z_max_um] are dropped (counted).
  std::int32_t z_min_um = depth_invalid_um + 1;
  std::int32_t z_max_um = std::numeric_limits<std::int32_t>::max();
  /// push_profile_trigger: Y = trigger_index * trigger_pitch_um_q16 / 65536 (um, rounded).
  std::int64_t trigger_pitch_um_q16 = 100 * 65536;
  /// push_profile_encoder: Y = encoder_count * encoder_um_per_count_q16 / 65536 (um, rounded);
  /// Q16 so that fractional resolutions (0.5 um / count) stay exact. Non-zero.
  std::int64_t encoder_um_per_count_q16 = 65536;
};

/// Counts of everything the builder received, wrote, filled or dropped. Nothing is lost
/// silently: profiles_received == profiles_accepted + profiles_backward + profiles_outside_y,
/// and points_received == points_in_dropped_profiles + points_binned + points_invalid +
/// points_out_of_range_z + points_out_of_order + points_outside_x.
struct depth_build_stats {
  std::uint32_t profiles_received = 0;
  std::uint32_t profiles_accepted = 0;   ///< written (alone or averaged) into a row
  std::uint32_t profiles_backward = 0;   ///< dropped by the direction mode
  std::uint32_t profiles_outside_y = 0;  ///< position outside the map's rows
  std::uint32_t profiles_averaged = 0;   ///< accepted into a row that already had a profile of this pass
  std::uint32_t rows_written = 0;        ///< row flushes (a row written again by a later pass counts again)
  std::uint32_t rows_without_data = 0;   ///< rows whose accepted profiles had no usable point: left as a gap
  std::uint32_t rows_rewritten = 0;      ///< row flushes onto a row that an earlier pass had written
  std::uint32_t rows_filled_y = 0;       ///< empty rows filled (at least partly) by Y interpolation
  std::uint32_t rows_left_empty = 0;     ///< skipped rows not filled because the gap exceeded max_gap_rows
  std::uint64_t points_received = 0;
  std::uint64_t points_in_dropped_profiles = 0;  ///< points of profiles dropped as a whole
  std::uint64_t points_binned = 0;          ///< points averaged into their nearest cell
  std::uint64_t points_invalid = 0;         ///< z_um == depth_invalid_um
  std::uint64_t points_out_of_range_z = 0;  ///< outside [z_min_um, z_max_um]
  std::uint64_t points_out_of_order = 0;    ///< X below the previous kept point's X
  std::uint64_t points_outside_x = 0;       ///< nearest cell outside the map (still used to interpolate into it)
  std::uint64_t cells_interpolated_x = 0;   ///< cells set by interpolation between two points
  std::uint64_t cells_filled_y = 0;         ///< cells set by interpolation between two rows
};

/// What happened to one profile.
enum class profile_fate : std::uint8_t {
  accepted,             ///< written into its row (possibly averaged with others there)
  dropped_backward,     ///< dropped by the direction mode (counted in profiles_backward)
  dropped_outside_map,  ///< its row is outside the map (counted in profiles_outside_y)
};

/// Resamples profiles into a depth_map. MaxWidthCells bounds the map's width (the builder keeps
/// one row of accumulators and one of the last profile's cells: 16 bytes per cell, plus a 4 KB
/// bit set of written rows). No heap; integer arithmetic only (64-bit sums).
///
/// Several profiles in one row are averaged (the mean of each cell over the profiles that have
/// it): with jitter several profiles land in a row, and averaging uses all of them (noise falls
/// by sqrt(n)) and makes the row a box filter of the surface over the row's extent, where "last
/// wins" would throw data away and make the row depend on which profile came last. The average
/// is over one visit to the row; when a later pass (ignore_backward or bidirectional) comes back
/// to a row already written, each cell it measures replaces the older value (the later pass
/// wins): two passes can be offset by backlash, and blending them would blur edges.
///
/// Use: begin(), then push_profile_*() per profile, then finish() (flushes the last row).
template <std::size_t MaxWidthCells>
class depth_map_builder {
  static_assert(MaxWidthCells >= 1 && MaxWidthCells <= 32767,
                "depth_map_builder: MaxWidthCells must be 1..32767 (the widest map it will build).");

 public:
  static constexpr std::size_t max_width_cells = MaxWidthCells;

  /// Starts a map: clears `map` to depth_invalid_um and resets the statistics. Returns
  /// invalid_argument for an empty map, a negative max_gap_um / max_gap_rows, z_min > z_max or a
  /// zero encoder scale; too_large when the map is wider than MaxWidthCells. On failure the
  /// builder is idle (pushes return out_of_order).
  status begin(depth_map map, const depth_builder_config& cfg) noexcept {
    started_ = false;
    if (map.empty() || map.data() == nullptr) return status::invalid_argument;
    if (cfg.max_gap_um < 0 || cfg.max_gap_rows < 0 || cfg.z_min_um > cfg.z_max_um ||
        cfg.encoder_um_per_count_q16 == 0 || cfg.z_min_um == depth_invalid_um)
      return status::invalid_argument;
    if (static_cast<std::size_t>(map.width_cells()) > MaxWidthCells) return status::too_large;
    map_ = map;
    cfg_ = cfg;
    stats_ = depth_build_stats{};
    map_.fill(depth_invalid_um);
    for (std::size_t i = 0; i < MaxWidthCells; ++i) {
      row_sum_[i] = 0;
      row_count_[i] = 0;
      cur_[i] = depth_invalid_um;
    }
    cur_lo_ = max_cell;
    cur_hi_ = -1;
    sparse_ = false;
    acc_row_ = -1;
    row_lo_ = max_cell;
    row_hi_ = -1;
    last_flushed_row_ = -1;
    have_position_ = false;
    high_water_um_ = 0;
    previous_um_ = 0;
    for (std::size_t k = 0; k < sizeof(row_written_) / sizeof(row_written_[0]); ++k) row_written_[k] = 0;
    started_ = true;
    return status::ok;
  }

  /// Adds a profile taken at scan position y_um. `points` (count entries) should be in
  /// increasing X; a point whose X is below the previous kept one is dropped (counted).
  /// Returns the profile's fate, or out_of_order (no begin(), or after finish()) or
  /// invalid_argument (null points with count > 0); then nothing is changed or counted.
  result<profile_fate> push_profile_um(std::int64_t y_um, const profile_point_um* points,
                                       std::size_t count) noexcept {
    if (!started_) return status::out_of_order;
    if (points == nullptr && count > 0) return status::invalid_argument;
    ++stats_.profiles_received;
    stats_.points_received += count;
    if (!direction_accepts(y_um)) {
      ++stats_.profiles_backward;
      stats_.points_in_dropped_profiles += count;
      return profile_fate::dropped_backward;
    }
    const std::int64_t row = detail::div_round(y_um - map_.y0_um(), map_.dy_um());
    if (row < 0 || row >= map_.height_cells()) {
      ++stats_.profiles_outside_y;
      stats_.points_in_dropped_profiles += count;
      return profile_fate::dropped_outside_map;
    }
    const std::int32_t r = static_cast<std::int32_t>(row);
    if (r != acc_row_) {
      flush();
      acc_row_ = r;
    } else {
      ++stats_.profiles_averaged;
      fold_profile();
    }
    resample(points, count);
    ++stats_.profiles_accepted;
    return profile_fate::accepted;
  }

  /// Adds a profile taken at trigger `index`: Y = index * trigger_pitch_um_q16 / 65536.
  result<profile_fate> push_profile_trigger(std::int64_t index, const profile_point_um* points,
                                            std::size_t count) noexcept {
    return push_profile_um(scale_q16(index, cfg_.trigger_pitch_um_q16), points, count);
  }

  /// Adds a profile taken at encoder count `count_ticks` (unwrapped to 64 bits by the caller):
  /// Y = count_ticks * encoder_um_per_count_q16 / 65536.
  result<profile_fate> push_profile_encoder(std::int64_t count_ticks, const profile_point_um* points,
                                            std::size_t count) noexcept {
    return push_profile_um(scale_q16(count_ticks, cfg_.encoder_um_per_count_q16), points, count);
  }

  /// Writes the last row. Returns out_of_order when not started (or already finished).
  status finish() noexcept {
    if (!started_) return status::out_of_order;
    flush();
    started_ = false;
    return status::ok;
  }

  const depth_build_stats& stats() const noexcept { return stats_; }
  const depth_map& map() const noexcept { return map_; }

 private:
  static std::int64_t scale_q16(std::int64_t steps, std::int64_t q16) noexcept {
    // A product beyond 2^62 (a position of ~70 km) is saturated: it then falls outside any map.
    const std::int64_t aq = q16 < 0 ? -q16 : q16;
    const std::int64_t as = steps < 0 ? -steps : steps;
    if (aq != 0 && as > (std::int64_t{1} << 62) / aq)
      return (steps < 0) != (q16 < 0) ? -(std::int64_t{1} << 46) : (std::int64_t{1} << 46);
    return detail::div_round(steps * q16, 65536);
  }

  bool direction_accepts(std::int64_t y_um) noexcept {
    if (!have_position_) {
      have_position_ = true;
      high_water_um_ = y_um;
      previous_um_ = y_um;
      return true;
    }
    bool ok = true;
    switch (cfg_.direction) {
      case scan_direction_mode::track_backward: ok = y_um > high_water_um_; break;
      case scan_direction_mode::ignore_backward: ok = y_um >= previous_um_; break;
      case scan_direction_mode::bidirectional: ok = true; break;
    }
    if (y_um > high_water_um_) high_water_um_ = y_um;
    previous_um_ = y_um;
    return ok;
  }

  // The cells i_first .. i_last (clamped to the map) on the line from a to b, step = b.x - a.x.
  void interpolate(const profile_point_um& a, const profile_point_um& b, std::int64_t step, std::int64_t i_first,
                   std::int64_t i_last, std::uint64_t& interpolated, std::int64_t& first_cell,
                   std::int64_t& last_cell) noexcept {
    const std::int64_t w = map_.width_cells(), dx = map_.dx_um(), x0 = map_.x0_um();
    i_first = i_first > 0 ? i_first : 0;
    i_last = i_last < w - 1 ? i_last : w - 1;
    if (i_first > i_last) return;
    const std::int64_t dz = static_cast<std::int64_t>(b.z_um) - a.z_um;
    for (std::int64_t i = i_first; i <= i_last; ++i)
      cur_[i] = static_cast<std::int32_t>(a.z_um + detail::div_round(dz * (x0 + i * dx - a.x_um), step));
    interpolated += static_cast<std::uint64_t>(i_last - i_first + 1);
    first_cell = first_cell == static_cast<std::int64_t>(MaxWidthCells) ? i_first : first_cell;
    last_cell = i_last;
  }

  // Resamples one profile onto the X grid into cur_ (one value per cell). Each kept point is
  // binned into its nearest cell (the mean of the points there); then the cells whose centre
  // lies strictly between it and the previous kept point, no more than max_gap_um apart, that
  // no point fell into are interpolated. One pass does both, in increasing X: the kept points'
  // X only increases, so their nearest cells do not decrease, and a cell is complete when a
  // point goes to a later one. The cells strictly between two kept points that no point fell
  // into are those between the two points' own nearest cells (a cell centred between them is
  // the nearest of no other kept point). So a cell's value is a plain store from registers:
  // the mean of its points so far, stored at each of them (the last store stands), and a point
  // outside the map stores into a spare slot past the row (cur_[MaxWidthCells]). No branch on
  // whether a point ends its cell: at points about as dense as cells (bench_chain's 1280
  // points in 964 cells) it would be mispredicted at every other point.
  void resample(const profile_point_um* pts, std::size_t n) noexcept {
#if RIDGELINE_DETAIL_BUILDER_RECIPROCALS
    if (sparse_) {
      resample_as<true>(pts, n);
      return;
    }
#endif
    resample_as<false>(pts, n);
  }
  // Sparse (only where RIDGELINE_DETAIL_BUILDER_RECIPROCALS): the single cells between two
  // points without a branch (below); chosen when the profile before had at least one such cell
  // for every four points, since the branchless cell costs every point its arithmetic (1280
  // points in 964 cells: 4.9 -> 7.6 us) and saves the mispredicted branch only where such
  // cells are common (640 points in 1056 cells: 5.0 -> 4.5 us). Both ways give the same cells.
  template <bool Sparse>
  void resample_as(const profile_point_um* pts, std::size_t n) noexcept {
    const std::int64_t w = map_.width_cells();
    const std::int64_t dx = map_.dx_um();
    const std::int64_t x0 = map_.x0_um();
    const std::int32_t z_min = cfg_.z_min_um;
    // z usable when (uint32)(z - z_min) <= z_span: one comparison (depth_invalid_um < z_min).
    const auto z_span = static_cast<std::uint32_t>(static_cast<std::uint32_t>(cfg_.z_max_um) - static_cast<std::uint32_t>(z_min));
    const std::int64_t max_gap = cfg_.max_gap_um;
    // div_round(off, dx) = q + (r >= half), half by the sign of off (floor_quotient::rounded).
    const std::int64_t half_up = dx - dx / 2, half_down = dx / 2 + 1;
    constexpr std::int64_t spare = static_cast<std::int64_t>(MaxWidthCells);
    // The counts in registers (the compiler cannot keep a member across the stores into cur_),
    // added to stats_ at the end.
    std::uint64_t rejected = 0, out_of_order = 0, outside = 0, kept = 0, interpolated = 0;
    std::int64_t first_cell = spare, last_cell = -1;  // the cells written (none: first > last)
    // The open cell: the nearest cell of the last kept point (a), and the sum and count of the
    // kept points there (count 0 when the cell lies outside the map).
    std::int64_t open_cell = 0, open_sum = 0;
    std::uint32_t open_count = 0;
    // The open cell's value: the mean of its points. One or two points per cell are the usual
    // cases (points a little denser than cells): no 64-bit division by a variable for them.
    const auto open_value = [&]() noexcept {
      return static_cast<std::int32_t>(open_count <= 1   ? open_sum
                                       : open_count == 2 ? detail::div_round(open_sum, 2)
                                                         : detail::div_round(open_sum, open_count));
    };
    const auto usable = [&](std::int32_t z) noexcept {
      return static_cast<std::uint32_t>(static_cast<std::uint32_t>(z) - static_cast<std::uint32_t>(z_min)) <= z_span;
    };
    // b into its cell: a's (the open one) continued, or a new one. The cell's mean so far is
    // stored at every point (the last store stands): no branch on whether the cell ends here.
    const auto bin = [&](std::int64_t cell, std::int32_t z, bool same) noexcept {
      const bool inside = static_cast<std::uint64_t>(cell) < static_cast<std::uint64_t>(w);
      open_sum = (same ? open_sum : 0) + (inside ? z : 0);
      open_count = (same ? open_count : 0u) + (inside ? 1u : 0u);
      open_cell = cell;
      cur_[inside ? cell : spare] = open_value();
      first_cell = inside && first_cell == spare ? cell : first_cell;
      last_cell = inside ? cell : last_cell;
      outside += inside ? 0u : 1u;
    };
    std::size_t k = 0;
    while (k < n && !usable(pts[k].z_um)) ++k, ++rejected;
    if (k < n) {
      profile_point_um a = pts[k++];
      std::int64_t off = static_cast<std::int64_t>(a.x_um) - x0;
      detail::floor_quotient aq = detail::floor_divmod(off, dx);  // floor((a.x - x0) / dx)
      bin(aq.q + (aq.r >= (off < 0 ? half_down : half_up) ? 1 : 0), a.z_um, false);
      ++kept;
      for (; k < n; ++k) {
        const profile_point_um b = pts[k];
        if (!usable(b.z_um)) {
          ++rejected;
          continue;
        }
        if (b.x_um < a.x_um) {
          ++out_of_order;
          continue;
        }
        ++kept;
        off = static_cast<std::int64_t>(b.x_um) - x0;
        const std::int64_t step = static_cast<std::int64_t>(b.x_um) - a.x_um;
        if (step < 2 * dx) {
          // Less than 2 cells on: r < 3 dx, two conditional subtractions (no division, no
          // branch to mispredict: points and cells of about the same pitch make the number of
          // cells crossed irregular).
          aq.r += step;
          for (int t = 0; t < 2; ++t) {
            const bool over = aq.r >= dx;
            aq.r -= over ? dx : 0;
            aq.q += over ? 1 : 0;
          }
        } else {
          aq = detail::floor_divmod(off, dx);
        }
        const std::int64_t cell = aq.q + (aq.r >= (off < 0 ? half_down : half_up) ? 1 : 0);  // div_round(off, dx)
        // The cells centred strictly between a and b that no point fell into: those between
        // a's nearest cell and b's (a cell centred between the two is nearer to a or b than to
        // any other kept point, and a's and b's nearest hold points).
        const bool gap = cell - open_cell > 1 && step <= max_gap;
        if (!Sparse) {
          if (gap) interpolate(a, b, step, open_cell + 1, cell - 1, interpolated, first_cell, last_cell);
        } else {
#if RIDGELINE_DETAIL_BUILDER_RECIPROCALS
          // One cell between them (the usual gap where points are sparser than cells) is
          // interpolated without a branch and without a division: its value is computed at
          // every point and stored to the spare slot when there is no such cell, since whether
          // there is one changes from point to point (bench_chain's 640 points in 1056 cells:
          // 285 such cells a profile). Steps up to 256 um (2 <= step: a cell centred strictly
          // between).
          const bool single = cell - open_cell == 2 && step <= detail::reciprocal_max_step_um;
          if (gap && !single) {
            interpolate(a, b, step, open_cell + 1, cell - 1, interpolated, first_cell, last_cell);
          } else {
            const std::int64_t i = open_cell + 1;
            const bool write = gap && static_cast<std::uint64_t>(i) < static_cast<std::uint64_t>(w);
            // Where there is no cell to write, t and the step are clamped so that the product
            // stays small (|dz| < 2^32, t <= 256) and the table's index in range.
            std::int64_t t = x0 + i * dx - a.x_um;
            t = t < 0 ? 0 : (t > detail::reciprocal_max_step_um ? detail::reciprocal_max_step_um : t);
            const std::int64_t d = step < 2 ? 2 : (step > detail::reciprocal_max_step_um ? detail::reciprocal_max_step_um : step);
            const std::int64_t dz = static_cast<std::int64_t>(b.z_um) - a.z_um;
            cur_[write ? i : spare] = static_cast<std::int32_t>(a.z_um + detail::div_round_small(dz * t, d));
            interpolated += write ? 1u : 0u;
            first_cell = write && first_cell == spare ? i : first_cell;
            last_cell = write ? i : last_cell;
          }
#endif
        }
        bin(cell, b.z_um, cell == open_cell);
        a = b;
      }
    }
    // The rejected points by reason (rare: a second pass over the profile only when there are any).
    if (rejected != 0) {
      std::uint64_t invalid = 0;
      for (std::size_t i = 0; i < n; ++i) invalid += pts[i].z_um == depth_invalid_um ? 1u : 0u;
      stats_.points_invalid += invalid;
      stats_.points_out_of_range_z += rejected - invalid;
    }
    stats_.points_out_of_order += out_of_order;
    stats_.points_outside_x += outside;
    stats_.points_binned += kept - outside;
    stats_.cells_interpolated_x += interpolated;
    sparse_ = interpolated * 4 >= kept && kept > 0;
    cur_lo_ = static_cast<std::int32_t>(first_cell);
    cur_hi_ = static_cast<std::int32_t>(last_cell);
  }

  // Adds the profile in cur_ to the row's accumulators and clears cur_ (a second profile in
  // the row: the row's cells become means).
  void fold_profile() noexcept {
    for (std::int32_t i = cur_lo_; i <= cur_hi_; ++i) {
      const std::int32_t v = cur_[i];
      if (v == depth_invalid_um) continue;
      row_sum_[i] += v;
      ++row_count_[i];
      cur_[i] = depth_invalid_um;
    }
    if (cur_lo_ <= cur_hi_) {
      row_lo_ = cur_lo_ < row_lo_ ? cur_lo_ : row_lo_;
      row_hi_ = cur_hi_ > row_hi_ ? cur_hi_ : row_hi_;
    }
    cur_lo_ = max_cell;
    cur_hi_ = -1;
  }

  static constexpr std::int32_t max_cell = static_cast<std::int32_t>(MaxWidthCells);

  // Writes the accumulated row (mean per cell; cells without a sample are left as they are),
  // then fills the rows between it and the previously written row if the gap is short enough.
  // A row whose profiles brought no usable point (a dropped frame) is not written: it stays a
  // gap, which the next written row may fill (counted in rows_without_data).
  void flush() noexcept {
    if (acc_row_ < 0) return;
    const std::int32_t r = acc_row_;
    std::int32_t* row = map_.row_ptr(r);
    bool any = false;
    if (row_lo_ > row_hi_) {
      // One profile in the row (the usual case): its cells as they are, without the
      // accumulators. Written without a branch per cell; a cell it did not reach keeps its value.
      any = cur_lo_ <= cur_hi_;
      for (std::int32_t i = cur_lo_; i <= cur_hi_; ++i) {
        const std::int32_t v = cur_[i];
        row[i] = v != depth_invalid_um ? v : row[i];
        cur_[i] = depth_invalid_um;
      }
      cur_lo_ = max_cell;
      cur_hi_ = -1;
    } else {
      fold_profile();
      for (std::int32_t i = row_lo_; i <= row_hi_; ++i) {  // the cells the row's profiles touched
        if (row_count_[i] == 0) continue;
        row[i] = detail::clamp_height_um(row_count_[i] == 1 ? row_sum_[i] : detail::div_round(row_sum_[i], row_count_[i]));
        row_sum_[i] = 0;
        row_count_[i] = 0;
        any = true;
      }
    }
    row_lo_ = max_cell;
    row_hi_ = -1;
    acc_row_ = -1;
    if (!any) {
      ++stats_.rows_without_data;
      return;
    }
    ++stats_.rows_written;
    if (is_written(r)) ++stats_.rows_rewritten;
    mark_written(r);
    if (last_flushed_row_ >= 0 && last_flushed_row_ != r) fill_between(last_flushed_row_, r);
    last_flushed_row_ = r;
  }

  void fill_between(std::int32_t from, std::int32_t to) noexcept {
    const std::int32_t lo = from < to ? from : to;
    const std::int32_t hi = from < to ? to : from;
    const std::int32_t skipped = hi - lo - 1;
    if (skipped <= 0) return;
    if (skipped > cfg_.max_gap_rows) {
      // Only rows never written count as left empty (a bidirectional pass may jump over
      // written ground).
      for (std::int32_t j = lo + 1; j < hi; ++j) stats_.rows_left_empty += is_written(j) ? 0u : 1u;
      return;
    }
    const std::int32_t w = map_.width_cells();
    const std::int32_t* a = map_.row_ptr(lo);
    const std::int32_t* b = map_.row_ptr(hi);
    const std::int64_t span = hi - lo;
    for (std::int32_t j = lo + 1; j < hi; ++j) {
      std::int32_t* row = map_.row_ptr(j);
      bool any = false;
      for (std::int32_t i = 0; i < w; ++i) {
        if (a[i] == depth_invalid_um || b[i] == depth_invalid_um || row[i] != depth_invalid_um) continue;
        const std::int64_t dz = static_cast<std::int64_t>(b[i]) - a[i];
        row[i] = detail::clamp_height_um(a[i] + detail::div_round(dz * (j - lo), span));
        ++stats_.cells_filled_y;
        any = true;
      }
      if (any) ++stats_.rows_filled_y;
    }
  }

  // One bit per map row: written by a flush (for rows_rewritten and rows_left_empty).
  bool is_written(std::int32_t r) const noexcept { return (row_written_[r >> 5] >> (r & 31)) & 1u; }
  void mark_written(std::int32_t r) noexcept { row_written_[r >> 5] |= 1u << (r & 31); }

  depth_map map_{};
  depth_builder_config cfg_{};
  depth_build_stats stats_{};
  std::int64_t row_sum_[MaxWidthCells] = {};
  std::uint32_t row_count_[MaxWidthCells] = {};
  std::uint32_t row_written_[(32767 + 32) / 32] = {};  // 4 KB: any map height up to 32767 rows
  std::int32_t row_lo_ = max_cell, row_hi_ = -1;  // cells the row's accumulators hold (empty: lo > hi)
  // The last profile's cells (depth_invalid_um where it has none), and the spare slot the
  // resampling writes to while it stays in one cell.
  std::int32_t cur_[MaxWidthCells + 1] = {};
  std::int32_t cur_lo_ = max_cell, cur_hi_ = -1;  // the cells the last profile wrote
  bool sparse_ = false;  // the last profile had an interpolated cell for every four points or more (resample)
  std::int32_t acc_row_ = -1;
  std::int32_t last_flushed_row_ = -1;
  bool have_position_ = false;
  bool started_ = false;
  std::int64_t high_water_um_ = 0;
  std::int64_t previous_um_ = 0;
};

}  // namespace ridgeline

#endif  // RIDGELINE_DEPTH_DEPTH_MAP_HPP
