// ridgeline: the whole measuring chain of a scan, frame -> rows -> points -> world -> depth map
// -> datum plane -> regions (transparent-adhesive paper, sections 3.3 and 4, Figures 10 to 14):
//
//   per frame   stripe extraction (dwmf, extractor.hpp) along the configured axis, mapping of the
//               measured centres to world X, Z (calib/profile_mapping.hpp), one profile into the
//               depth map at its scan position (depth/depth_map.hpp: trigger index x pitch, or an
//               encoder count); bounded time per frame, no heap;
//   per scan    the analysis of measure/scan_analysis.hpp: datum-plane fit (PCA, robust: what
//               stands on the plane is rejected) and rectification, segmentation by a height
//               threshold (run-length 8-connected labelling, overflow reported), and per region
//               the measures of regions.hpp, the volume (eq. 16) taken over the region dilated
//               by a rim margin so that flanks below the threshold are not lost.
//
// measure/scan_plan.hpp sets a scan up (the map's geometry, this configuration from a
// driver's settings); measure/scan_defaults.hpp holds the defaults.
//
// Every buffer is the caller's or a member of fixed size; the class is large (frame_extractor
// column buffer, the column stream's per-column state, builder row, run and label tables, the
// reflection correction's region records: see RecordSamples for their size): keep it static or
// in a long-lived object.
// Extraction along columns (axis cols, the head's geometry), with or without the reflection correction,
// runs the frame's rows through extract/column_stream.hpp instead of gathering its columns: the
// same points bit for bit (column_stream_test.cpp, scan_volume_test.cpp), about half the time on
// the head's scan frames (bench_chain: 1280 x 256 122 -> 67 us, issue 16). The stream's state
// costs memory: the head's chain, scan_volume<uint8_t, 2048, 4096, 2048, 16384, 4096>, is 2.61 MB
// (1.49 MB without it). With the reflection correction the same stream records the chosen
// regions the correction reads from the frame itself once the frame's choice is made
// (column_stream_extractor::finish with a frame): the same records as frame_extractor's
// (scan_volume_test.cpp), and no record per candidate (a second, recording stream did that
// before: 9.9 MB, and no faster). The frame extractor stays for axis rows, for a chain without
// StreamRecords and for a configuration whose regions the stream's ring cannot hold
// (column_stream_extractor::configure).
// Mapping (scan_volume_config::mapping): exact, double precision with a Newton undistortion per
// point (calib/profile_mapping.hpp), or by the caller's ray table (calib/ray_table.hpp: integer
// per point, within 1 um of exact and identical for >= 99.5 % of points, 8 bytes per pixel; the
// head's choice, 7x faster: bench_chain). On a microcontroller the same chain would map with
// calib/fixed_lut.hpp.
#ifndef RIDGELINE_MEASURE_SCAN_VOLUME_HPP
#define RIDGELINE_MEASURE_SCAN_VOLUME_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/profile_mapping.hpp"
#include "ridgeline/calib/ray_table.hpp"
#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/depth/plane_fit.hpp"
#include "ridgeline/detail/simd.hpp"
#include "ridgeline/extract/auto_threshold.hpp"
#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/reflection.hpp"
#include "ridgeline/extract/region_record.hpp"
#include "ridgeline/measure/regions.hpp"
#include "ridgeline/measure/scan_analysis.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/measure/segment.hpp"

namespace ridgeline {

/// The depth-map builder's settings of a scan: the builder's defaults with the scan's gap rule
/// (scan_defaults::max_gap_um).
constexpr depth_builder_config scan_depth_config() noexcept {
  depth_builder_config d{};
  d.max_gap_um = scan_defaults::max_gap_um;
  return d;
}

/// How the chain maps stripe centres to world X, Z (calib/).
enum class scan_mapping : std::uint8_t {
  /// calib::map_profile_um: double precision, a Newton undistortion per point (the reference).
  exact,
  /// calib::map_profile_ray_um through scan_volume_config::table: integer per point, the exact
  /// path's micrometres for >= 99.5 % of points and never more than 1 um off (ray_table.hpp).
  ray_table,
};

/// Which frame the automatic threshold (threshold_mode::automatic) of a frame is measured on,
/// where the chain extracts through the column stream (axis cols, no reflection correction;
/// scan_volume::by_column_stream). Elsewhere every frame is measured by itself.
enum class threshold_timing : std::uint8_t {
  /// The frame itself, before it is extracted: frame_extractor's points exactly, at the cost of
  /// a pass over the frame before the extraction's (memory-bound on a frame fresh from DRAM).
  this_frame,
  /// The frame before it in the scan, measured by the column stream while it extracted that
  /// one (as a streaming sensor must: it has no frame to measure first); the first frame of a
  /// scan is measured by itself. The points are frame_extractor's with K fixed at the previous
  /// frame's measurement. One pass over each frame instead of two: the head's choice.
  previous_frame,
};

/// The whole chain's configuration; its defaults are the scan's (measure/scan_defaults.hpp).
/// The per-scan part (plane .. datum_ring_cells) is the scan_analysis_config that finish()
/// runs (analysis_config()).
struct scan_volume_config {
  extractor_config extraction{};          ///< axis: along which the stripe is found per line
  reflection_config reflection{};         ///< the substrate's reflection through a transparent part (off by default)
  depth_builder_config depth = scan_depth_config();  ///< positions, direction mode, gap limits
  plane_fit_config plane{};               ///< robust by default (MAD)
  rectify_height rectify = rectify_height::vertical_offset;  ///< exact eq.-16 volume on a tilted datum
  std::int32_t threshold_um = scan_defaults::threshold_um;  ///< segmentation: heights above this are "part"
  segment_config segment{0, scan_defaults::min_area_mm2, false};  ///< minimum height and area
  std::int32_t rim_margin_cells = scan_defaults::rim_margin_cells;  ///< volume over the region dilated by this (0: the region only)
  /// Width of the ring outside the rim whose ground (|height| <= threshold_um) is each region's
  /// local datum (regions.hpp, region_volume_local_datum_mm3), cells; 0: the levelled plane.
  std::int32_t datum_ring_cells = scan_defaults::datum_ring_cells;
  /// exact by default (a scan mapped once, as `ridgeline scan` does, costs as many exact mappings
  /// as building a table); the head maps by its table (built once per calibration, reused by
  /// every scan).
  scan_mapping mapping = scan_mapping::exact;
  /// The automatic threshold's frame (threshold_timing); this_frame by default (`ridgeline
  /// scan`), previous_frame on the head.
  threshold_timing k_timing = threshold_timing::this_frame;
  /// Whether each profile's world-Y spread (the laser plane's tilt across the profile) goes into
  /// scan_volume_stats::max_y_spread_um (false: it stays 0). With scan_mapping::ray_table false
  /// saves two products and two comparisons a point (1.4 us a 1280-point profile, bench_chain).
  /// The head does not report it and turns it off; the points are the same either way.
  bool y_spread = true;
  /// With scan_mapping::ray_table: the caller's table (calib::build_ray_table from the same
  /// calibration, along extraction.axis), which must outlive the scan. Not read otherwise.
  calib::ray_table table{};
};

/// The per-scan analysis of `cfg` (the datum plane over the whole map).
constexpr scan_analysis_config analysis_config(const scan_volume_config& cfg) noexcept {
  scan_analysis_config a;
  a.plane = cfg.plane;
  a.rectify = cfg.rectify;
  a.threshold_um = cfg.threshold_um;
  a.segment = cfg.segment;
  a.rim_margin_cells = cfg.rim_margin_cells;
  a.datum_ring_cells = cfg.datum_ring_cells;
  return a;
}

/// `cfg` set up for transparent parts (adhesive beads and dots on a substrate): the substrate,
/// seen through the part, lights a second stripe on the ground line. The top surface is taken
/// (spot_policy::leading_edge: the candidate nearest the end of the line the stripe rises
/// towards, found from the calibration), and a region where the two merge is resolved by a fit
/// against the ground line (reflection_side::automatic, reflection_method::fit).
constexpr scan_volume_config for_transparent_parts(scan_volume_config cfg) noexcept {
  cfg.extraction.policy = spot_policy::leading_edge;
  cfg.reflection.side = reflection_side::automatic;
  cfg.reflection.method = reflection_method::fit;
  return cfg;
}

/// Counts of the whole scan: frames == frames_extracted + frames_failed.
struct scan_volume_stats {
  std::uint32_t frames = 0;
  std::uint32_t frames_extracted = 0;
  std::uint32_t frames_failed = 0;        ///< extraction or mapping refused the frame (bad size)
  std::uint64_t points_mapped = 0;
  std::uint64_t points_no_stripe = 0;     ///< lines without a measured centre (occlusion, dropouts)
  std::uint64_t points_map_failed = 0;
  std::uint64_t points_reflection_corrected = 0;  ///< moved by correct_reflection (reflection.side != none)
  std::uint32_t frames_without_ground = 0;        ///< frames the reflection correction found no ground line in
  double max_y_spread_um = 0.0;           ///< largest world-Y spread of one profile (laser plane tilt)
};

/// The chain for frames up to MaxLineLength pixels long per line (the column length for axis
/// cols) and MaxLines lines, maps up to MaxWidthCells cells wide, with run / label tables of
/// MaxRuns / MaxLabels entries.
///
/// RecordSamples is the pixel capacity of the MaxLines region records the reflection
/// correction works on (extract/region_record.hpp), which the chain holds whether or not it
/// corrects reflections: sizeof(region_record<N>) = 20 + 2 max(N, 1) bytes rounded up to 4.
///   region_record_full_samples (80, the default): 180 B a line, 720 KiB at 4096 lines; every
///     method works on every region;
///   0: 24 B a line, 96 KiB at 4096 lines (624 KiB less); the moments only: enough for
///     reflection_method::moments (the same volumes), while reflection_method::fit leaves each
///     point it would fit alone and counts it (reflection_stats::unfitted_points);
///   any N between: points whose region's widened span fits N pixels are fitted, the others
///     counted so.
/// A chain that never corrects reflections can take 0.
///
/// StreamRecords: whether the reflection correction's frames (axis cols) run through the column
/// stream, their chosen regions recorded from the frame (true, the default), as the frames
/// without it do, rather than through frame_extractor (false, which gathers the columns): the
/// same points and the same memory either way; with the stream the chain with the correction
/// on costs 1.4-1.5x the chain without it (bench_volume --section cost), with frame_extractor
/// 2.9-4.1x.
template <typename Pixel, std::int32_t MaxLineLength = 2048, std::size_t MaxLines = 4096,
          std::size_t MaxWidthCells = 2048, std::size_t MaxRuns = 16384, std::size_t MaxLabels = 4096,
          std::size_t RecordSamples = region_record_full_samples, bool StreamRecords = true>
class scan_volume {
 public:
  /// The region record the chain keeps per line.
  using record_type = region_record<RecordSamples>;

  /// Starts a scan into `map` (caller storage, filled with invalid). invalid_argument for a bad
  /// configuration (extractor, reflection correction, builder, threshold < 0, margin < 0).
  ///
  /// The geometry decides two settings from the calibration (calib::rising_end at the image
  /// centre): extraction.leading_end, which spot_policy::leading_edge looks for, and
  /// reflection.side when it is automatic (reflection_side_for). invalid_argument too when either
  /// is needed and the calibration cannot say (the line axis is the stripe's own direction).
  /// config() is the configuration with both resolved. With scan_mapping::ray_table,
  /// invalid_argument too for a table that is unset, of another image size or axis than the
  /// calibration and extraction.axis, or that does not map the image centre to the
  /// calibration's point within 2 um (a table built from another calibration).
  status begin(const calib::sensor_calibration& cal, depth_map map, const scan_volume_config& cfg_in) noexcept {
    started_ = false;
    scan_volume_config cfg = cfg_in;
    if (cfg.extraction.policy == spot_policy::leading_edge || cfg.reflection.side == reflection_side::automatic) {
      const result<line_end> rising = calib::rising_end(cal, cfg.extraction.axis);
      if (!rising) return status::invalid_argument;
      cfg.extraction.leading_end = *rising;
      if (cfg.reflection.side == reflection_side::automatic) cfg.reflection.side = reflection_side_for(*rising);
    }
    if (validate(analysis_config(cfg)) != status::ok) return status::invalid_argument;
    if (frames_.configure(cfg.extraction) != status::ok || validate(cfg.reflection) != status::ok)
      return status::invalid_argument;
    // With the reflection correction the stream's chosen regions are recorded from the frame
    // at finish (StreamRecords).
    stream_on_ = cfg.extraction.axis == stripe_axis::cols &&
                 (cfg.reflection.side == reflection_side::none || StreamRecords) &&
                 stream_.configure(cfg.extraction) == status::ok;
    if (cfg.mapping == scan_mapping::ray_table && !table_matches(cal, cfg.table, cfg.extraction.axis))
      return status::invalid_argument;
    map.fill(depth_invalid_um);
    if (builder_.begin(map, cfg.depth) != status::ok) return status::invalid_argument;
    cal_ = cal;
    cfg_ = cfg;
    map_ = map;
    stats_ = scan_volume_stats{};
    started_ = true;
    map_finished_ = false;
    return status::ok;
  }

  /// One frame at trigger index `trigger` (position trigger x depth.trigger_pitch_um_q16).
  /// Returns out_of_order before begin(); the extractor's status for a frame it refuses
  /// (too_large: taller than MaxLineLength with axis cols; counted in frames_failed), or
  /// invalid_argument with scan_mapping::ray_table for a frame of another size than the table's
  /// (counted in frames_failed); else the
  /// builder's outcome (a profile dropped by the direction mode or outside the map is ok and
  /// counted by the builder: depth_stats()).
  status push_frame_trigger(image_view<Pixel> frame, std::int64_t trigger) noexcept {
    return push(frame, trigger, false);
  }
  /// The same with an encoder count (position count x depth.encoder_um_per_count_q16).
  status push_frame_encoder(image_view<Pixel> frame, std::int64_t count) noexcept { return push(frame, count, true); }

  /// The first half of push_frame_*: extraction, reflection correction and mapping of one
  /// frame into last_profile(), without adding it to the map, for a caller that changes the
  /// profile before it goes into the map (the head adds it as its wire message carries it:
  /// push_profile_*). Returns as push_frame_* (out_of_order before begin(), the extractor's
  /// refusal counted in frames_failed).
  status extract_profile(image_view<Pixel> frame) noexcept {
    last_count_ = 0;
    if (!started_) return status::out_of_order;
    ++stats_.frames;
    const std::size_t lines = static_cast<std::size_t>(cfg_.extraction.axis == stripe_axis::cols ? frame.width_px()
                                                                                                   : frame.height_px());
    if (lines > MaxLines) { ++stats_.frames_failed; return status::too_large; }
    if (cfg_.mapping == scan_mapping::ray_table &&
        (frame.width_px() != cfg_.table.width_px || frame.height_px() != cfg_.table.height_px)) {
      ++stats_.frames_failed;
      return status::invalid_argument;
    }
    const bool reflect = cfg_.reflection.side != reflection_side::none;
    const bool by_rows = stream_on_ && lines <= static_cast<std::size_t>(stream_lines);
    const status es = by_rows   ? extract_by_rows(stream_, frame, reflect)
                      : reflect ? frames_.extract(frame, points_, lines, regions_, MaxLines, cfg_.reflection.moment_margin_px)
                                : frames_.extract(frame, points_, lines);
    if (es != status::ok) { ++stats_.frames_failed; return es; }
    if (reflect) {
      reflection_stats rs;
      if (correct_reflection(points_, regions_, lines, cfg_.reflection, &rs) != status::ok) {
        ++stats_.frames_failed;
        return status::invalid_argument;
      }
      stats_.points_reflection_corrected += rs.corrected_points;
      if (!rs.ground_found) ++stats_.frames_without_ground;
    }
    std::size_t count = 0;
    double y_spread_um = 0.0;
    if (cfg_.mapping == scan_mapping::ray_table) {
      calib::ray_mapping_stats rs;
      if (calib::map_profile_ray_um(cfg_.table, points_, lines, profile_, MaxLines, count, rs, cfg_.y_spread) != status::ok) {
        ++stats_.frames_failed;
        return status::invalid_argument;
      }
      stats_.points_mapped += rs.mapped;
      stats_.points_no_stripe += rs.no_point + rs.gap_filled;
      stats_.points_map_failed += rs.map_failed + rs.outside_image;
      y_spread_um = static_cast<double>(rs.y_spread_um());
    } else {
      calib::profile_mapping_stats ms;
      if (calib::map_profile_um(cal_, points_, lines, cfg_.extraction.axis, profile_, MaxLines, count, ms) != status::ok) {
        ++stats_.frames_failed;
        return status::invalid_argument;
      }
      stats_.points_mapped += ms.mapped;
      stats_.points_no_stripe += ms.no_point + ms.gap_filled;
      stats_.points_map_failed += ms.map_failed + ms.out_of_range;
      y_spread_um = cfg_.y_spread ? ms.y_spread_um() : 0.0;
    }
    ++stats_.frames_extracted;
    if (y_spread_um > stats_.max_y_spread_um) stats_.max_y_spread_um = y_spread_um;
    last_count_ = count;
    return status::ok;
  }
  /// The second half: points[0, count) into the map at trigger index `trigger` (or encoder
  /// count), as push_frame_* would add the extracted profile. out_of_order before begin() or
  /// after finish_map().
  status push_profile_trigger(std::int64_t trigger, const profile_point_um* points, std::size_t count) noexcept {
    return add(trigger, points, count, false);
  }
  status push_profile_encoder(std::int64_t count_ticks, const profile_point_um* points, std::size_t count) noexcept {
    return add(count_ticks, points, count, true);
  }

  /// Ends the depth map alone (the builder's last row and its Y fill): map() is then the map as
  /// built from the profiles, before finish() levels it (what a receiver of the profiles
  /// rebuilds, proto/scan_map.hpp). finish() goes on from there. out_of_order before begin()
  /// or when the map is already finished.
  status finish_map() noexcept {
    if (!started_ || map_finished_) return status::out_of_order;
    if (builder_.finish() != status::ok) return status::out_of_order;
    map_finished_ = true;
    return status::ok;
  }

  /// Ends the scan: the per-scan analysis of measure/scan_analysis.hpp (analyse_scan_map: plane,
  /// rectification, segmentation, measures of up to `capacity` regions into `out`, in the
  /// labeller's order) on the map. Returns out_of_order before begin(); else analyse_scan_map's
  /// outcome: the plane fit's error (e.g. not_found: too few valid cells); buffer_full when the
  /// run or label table overflowed (segmentation().overflow() says which; nothing is measured
  /// then); ok, with result.region_count possibly larger than capacity (only `capacity` written).
  result<scan_volume_result> finish(scan_region* out, std::size_t capacity, std::uint8_t* mask,
                                    std::size_t mask_bytes) noexcept {
    if (!started_) return status::out_of_order;
    started_ = false;
    if (!map_finished_ && builder_.finish() != status::ok) return status::out_of_order;
    map_finished_ = false;
    return analyse_scan_map(map_, analysis_config(cfg_), seg_, out, capacity, mask, mask_bytes);
  }

  /// The world profile of the last frame pushed (mapped points in line order; what the head
  /// sends), valid until the next push; count 0 after a refused frame.
  const profile_point_um* last_profile() const noexcept { return profile_; }
  std::size_t last_profile_count() const noexcept { return last_count_; }

  const scan_volume_stats& stats() const noexcept { return stats_; }
  /// Whether the scan begun last extracts through a column stream (axis cols, regions that the
  /// stream's ring holds, and with the reflection correction StreamRecords: file comment)
  /// rather than frame_extractor.
  bool by_column_stream() const noexcept { return stream_on_; }
  /// The configuration of the scan begun last, with leading_end and an automatic reflection
  /// side resolved (begin()).
  const scan_volume_config& config() const noexcept { return cfg_; }
  const depth_build_stats& depth_stats() const noexcept { return builder_.stats(); }
  const depth_segmenter<MaxRuns, MaxLabels>& segmentation() const noexcept { return seg_; }
  const depth_map& map() const noexcept { return map_; }

 private:
  // The table is the calibration's along `axis`: sizes, and the image centre's point (the exact
  // mapping at set-up, double precision) within 2 um.
  static bool table_matches(const calib::sensor_calibration& cal, const calib::ray_table& t, stripe_axis axis) noexcept {
    if (t.nodes == nullptr || t.axis != axis || t.width_px != cal.image_width_px || t.height_px != cal.image_height_px)
      return false;
    const std::int32_t line = t.lines() / 2, pos_q8 = (t.length_px() - 1) * 128 + 77;
    std::int32_t x_um = 0, z_um = 0;
    const status ts = t.evaluate(line, pos_q8, x_um, z_um);
    const double along = pos_q8 / 256.0;
    const result<Eigen::Vector3d> w = calib::map_to_world(cal, axis == stripe_axis::cols ? line : along,
                                                          axis == stripe_axis::cols ? along : line);
    if (!w || ts != status::ok) return !w && ts != status::ok;  // both fail: the centre does not map
    return std::fabs(w->x() * 1000.0 - x_um) <= 2.0 && std::fabs(w->z() * 1000.0 - z_um) <= 2.0;
  }

  // Axis cols through the column stream, with frame_extractor's outcomes and points: too_large
  // for columns longer than MaxLineLength, invalid_argument for an empty frame. With the
  // automatic threshold and threshold_timing::this_frame the frame is measured first and
  // extracted with its own K, as frame_extractor does; with previous_frame the stream uses the
  // K it measured on the frame before (the scan's first frame is measured first and seeds it).
  template <typename Stream>
  status extract_by_rows(Stream& stream, image_view<Pixel> frame, bool records) noexcept {
    if (frame.empty()) return status::invalid_argument;
    if (frame.height_px() > MaxLineLength) return status::too_large;
    const extractor_config& c = cfg_.extraction;
    status b = status::ok;
    const bool measure_first = c.k_mode == threshold_mode::automatic &&
                               (cfg_.k_timing == threshold_timing::this_frame || !stream.has_next_threshold(frame.bit_depth()));
    if (measure_first) {
      const threshold_estimate m = measure_threshold(frame, c, meter_, peaks_, static_cast<std::size_t>(stream_lines));
      const std::int32_t k = m.valid() ? m.gradient_threshold_dn : c.gradient_threshold_dn;
      if (cfg_.k_timing == threshold_timing::this_frame) b = stream.begin(frame.width_px(), frame.bit_depth(), k);
      else b = stream.seed_threshold(k, frame.bit_depth()) == status::ok ? stream.begin(frame.width_px(), frame.bit_depth())
                                                                        : status::invalid_argument;
    } else {
      b = stream.begin(frame.width_px(), frame.bit_depth());
    }
    if (b != status::ok) return b;
    // The rows a few ahead are asked for (a frame fresh from memory: the stream works on each
    // row before it reads the next, and the hardware alone lags; 120 scan frames of 1280 x 256
    // replayed with previous_frame, 78 -> 61 us a frame, bench_chain's frames).
    const std::int32_t h = frame.height_px();
    const std::size_t row_bytes = static_cast<std::size_t>(frame.width_px()) * sizeof(Pixel);
    for (std::int32_t y = 0; y < h; ++y) {
      if (y + stream_ahead_rows < h) detail::prefetch_bytes(frame.row_ptr(y + stream_ahead_rows), row_bytes);
      (void)stream.push_row(frame.row(y));
    }
    stripe_point* out = points_;
    const auto sink = [out](std::int32_t line, const stripe_point& p) noexcept { out[line] = p; };
    return records ? stream.finish(sink, frame, regions_, MaxLines, cfg_.reflection.moment_margin_px) : stream.finish(sink);
  }
  static constexpr std::int32_t stream_ahead_rows = 4;

  status push(image_view<Pixel> frame, std::int64_t position, bool encoder) noexcept {
    const status es = extract_profile(frame);
    if (es != status::ok) return es;
    return add(position, profile_, last_count_, encoder);
  }

  status add(std::int64_t position, const profile_point_um* points, std::size_t count, bool encoder) noexcept {
    if (!started_ || map_finished_) return status::out_of_order;
    const result<profile_fate> f = encoder ? builder_.push_profile_encoder(position, points, count)
                                           : builder_.push_profile_trigger(position, points, count);
    return f ? status::ok : f.error();
  }

  // The column stream's widest frame: MaxLines columns (at most its 65535).
  static constexpr std::int32_t stream_lines = MaxLines < 65535 ? static_cast<std::int32_t>(MaxLines) : 65535;
  frame_extractor<Pixel, MaxLineLength, 8> frames_{};
  column_stream_extractor<Pixel, stream_lines, 8> stream_{};
  noise_meter meter_{};
  alignas(64) Pixel peaks_[stream_lines] = {};  // the automatic threshold's workspace (measure_threshold)
  bool stream_on_ = false;
  depth_map_builder<MaxWidthCells> builder_{};
  depth_segmenter<MaxRuns, MaxLabels> seg_{};
  stripe_point points_[MaxLines] = {};
  record_type regions_[MaxLines] = {};  // for the reflection correction
  profile_point_um profile_[MaxLines] = {};
  calib::sensor_calibration cal_{};
  scan_volume_config cfg_{};
  depth_map map_{};
  scan_volume_stats stats_{};
  std::size_t last_count_ = 0;
  bool started_ = false;
  bool map_finished_ = false;
};

}  // namespace ridgeline

#endif  // RIDGELINE_MEASURE_SCAN_VOLUME_HPP
