// ridgeline io library: the volume analysis of a depth map and its report (see
// volume_report.hpp).
#include "ridgeline/io/volume_report.hpp"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/height_preview.hpp"
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/measure/otsu.hpp"

namespace ridgeline::io {

namespace {

using segmenter = depth_segmenter<volume_max_runs, volume_max_labels>;

constexpr double rad_to_deg = 57.29577951308232;

const char* to_string(plane_robustness r) noexcept {
  switch (r) {
    case plane_robustness::none: return "none";
    case plane_robustness::sigma_clip: return "sigma-clip";
    case plane_robustness::mad: return "mad";
  }
  return "unknown";
}

const char* to_string(rectify_height r) noexcept {
  return r == rectify_height::vertical_offset ? "vertical-offset" : "orthogonal-distance";
}

const char* status_reason(status s) noexcept {
  switch (s) {
    case status::not_found: return "too few valid cells (or inliers)";
    case status::numeric_failure: return "the cells are collinear or the plane is vertical";
    case status::invalid_argument: return "invalid region or configuration";
    default: return "failed";
  }
}

std::string overflow_message(const segmenter& seg, const volume_report& r) {
  const bool runs = seg.overflow() == labelling_overflow::runs;
  return std::string("segmentation tables overflowed: more than ") +
         std::to_string(runs ? volume_max_runs : volume_max_labels) +
         (runs ? " foreground runs" : " provisional labels (separate foreground pieces)") + " at threshold " +
         std::to_string(r.threshold_um) +
         " um; the map is too fragmented (noise above the threshold?): raise the threshold "
         "(--threshold-um) or clean the map";
}

}  // namespace

const char* to_string(volume_plane_mode m) noexcept {
  switch (m) {
    case volume_plane_mode::automatic: return "auto";
    case volume_plane_mode::roi: return "roi";
    case volume_plane_mode::none: return "none";
  }
  return "unknown";
}

const char* to_string(volume_threshold_mode m) noexcept {
  switch (m) {
    case volume_threshold_mode::fixed: return "fixed";
    case volume_threshold_mode::otsu_1d: return "otsu-1d";
    case volume_threshold_mode::otsu_3d: return "otsu-3d";
  }
  return "unknown";
}

outcome analyse_depth_map(const depth_map& map, const volume_options& opt, volume_report& out, volume_maps* maps) {
  out = volume_report{};
  out.width_cells = map.width_cells();
  out.height_cells = map.height_cells();
  out.dx_um = map.dx_um();
  out.dy_um = map.dy_um();
  out.x0_um = map.x0_um();
  out.y0_um = map.y0_um();
  out.plane_mode = opt.plane;
  out.plane_robust = opt.plane_fit.robust;
  out.rectify = opt.rectify;
  out.threshold_mode = opt.threshold;
  out.min_height_um = opt.min_height_um;
  out.min_area_mm2 = opt.min_area_mm2;
  if (map.empty() || map.data() == nullptr) return outcome::failure(status::invalid_argument, "the depth map is empty");
  out.valid_cells = map.valid_count();
  if (out.valid_cells == 0) return outcome::failure(status::not_found, "the depth map has no valid cell");

  depth_map_data work = depth_map_data::copy_of(map);
  const depth_map m = work.view();

  // The datum plane (measure/scan_analysis.hpp).
  scan_analysis_config ac;
  ac.plane = opt.plane_fit;
  ac.rectify = opt.rectify;
  ac.rim_margin_cells = opt.rim_margin_cells;
  ac.datum_ring_cells = opt.datum_ring_cells;
  ac.segment = segment_config{opt.min_height_um, opt.min_area_mm2, opt.drop_border_regions};
  out.rim_margin_cells = opt.rim_margin_cells;
  out.datum_ring_cells = opt.datum_ring_cells;
  if (opt.rim_margin_cells < 0 || opt.datum_ring_cells < 0)
    return outcome::failure(status::invalid_argument, "the rim margin and the datum ring must be >= 0 cells");
  if (opt.plane == volume_plane_mode::none) {
    ac.datum = datum_source::none;
    out.plane_roi = cell_rect{};
    out.plane.plane = datum_plane{0.0, 0.0, 1.0, 0.0};
  } else {
    const cell_rect roi = opt.plane == volume_plane_mode::roi ? opt.plane_roi : whole_map(m);
    out.plane_roi = roi;
    if (roi.width_cells <= 0 || roi.height_cells <= 0 || roi.x_first_cell < 0 || roi.y_first_cell < 0 ||
        roi.x_first_cell > m.width_cells() - roi.width_cells || roi.y_first_cell > m.height_cells() - roi.height_cells)
      return outcome::failure(status::invalid_argument, "the plane region (cells " + std::to_string(roi.x_first_cell) + "," +
                              std::to_string(roi.y_first_cell) + " .. " +
                              std::to_string(roi.x_first_cell + roi.width_cells - 1) + "," +
                              std::to_string(roi.y_first_cell + roi.height_cells - 1) + ") is not inside the " +
                              std::to_string(m.width_cells()) + " x " + std::to_string(m.height_cells()) + " map");
    ac.datum = opt.plane == volume_plane_mode::roi ? datum_source::roi : datum_source::whole_map;
    ac.plane_roi = roi;
    // A plane the fit returns is always valid for rectify_to_plane: an error is the fit's.
    const result<datum_levelling> lv = level_to_datum(m, ac);
    if (!lv) return outcome::failure(status::numeric_failure, std::string("the datum plane fit failed: ") + status_reason(lv.error()));
    out.plane = lv->plane;
    out.plane_tilt_deg = out.plane.plane.tilt_rad() * rad_to_deg;
    out.rectified = lv->rectified;
  }

  // The threshold, and the segmentation.
  std::unique_ptr<segmenter> seg = std::make_unique<segmenter>();
  const segment_config& sc = ac.segment;
  status s = status::ok;
  if (opt.threshold == volume_threshold_mode::fixed) {
    out.threshold_um = opt.threshold_um;
    s = seg->segment(m, out.threshold_um, sc);
  } else if (opt.threshold == volume_threshold_mode::otsu_1d) {
    std::int64_t lo = INT64_MAX, hi = INT64_MIN;
    for (std::int32_t j = 0; j < m.height_cells(); ++j) {
      const std::int32_t* row = m.row_ptr(j);
      for (std::int32_t i = 0; i < m.width_cells(); ++i)
        if (row[i] != depth_invalid_um) {
          lo = row[i] < lo ? row[i] : lo;
          hi = row[i] > hi ? row[i] : hi;
        }
    }
    constexpr std::size_t bins = 1024;
    const std::int64_t width = (hi - lo + 1 + static_cast<std::int64_t>(bins) - 1) / static_cast<std::int64_t>(bins);
    std::vector<std::uint32_t> hist(bins);
    const result<std::int32_t> t = otsu_height_threshold_um(m, static_cast<std::int32_t>(lo),
                                                            static_cast<std::int32_t>(width < 1 ? 1 : width),
                                                            hist.data(), hist.size());
    if (!t) return outcome::failure(status::not_found, "Otsu found no threshold: every valid height lies in one histogram bin");
    out.threshold_um = *t;
    s = seg->segment(m, out.threshold_um, sc);
  } else {
    auto ws = std::make_unique<otsu3d_workspace<32>>();
    const otsu3d_config oc{};
    const result<otsu3d_result> t = otsu3d_threshold(m, *ws, oc);
    if (!t) return outcome::failure(status::not_found, "3D Otsu found no threshold: the heights do not split into two classes");
    out.threshold_um = t->height_threshold_um;
    out.threshold_mean_um = t->quantiser.level_top_um(t->t_level);
    out.threshold_median_um = t->quantiser.level_top_um(t->q_level);
    otsu3d_classifier classify(m, *t, oc.radius_cells);
    s = seg->segment_with(m, classify, sc);
  }
  if (opt.threshold != volume_threshold_mode::otsu_3d) out.threshold_mean_um = out.threshold_median_um = out.threshold_um;
  if (s == status::buffer_full) return outcome::failure(status::buffer_full, overflow_message(*seg, out));
  if (s != status::ok) return outcome::failure(status::bad_format, "segmentation failed");
  out.segmentation = seg->stats();
  if (maps != nullptr) {
    maps->levelled = work;
    region_labels_of(*seg, m.width_cells(), m.height_cells(), maps->labels);
  }

  // The regions, as the chain measures them (the ring's ground: |height| <= the threshold).
  ac.threshold_um = out.threshold_um;
  out.regions.resize(seg->region_count());
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(m.width_cells()) * static_cast<std::size_t>(m.height_cells()));
  const result<std::size_t> n =
      measure_scan_regions(m, *seg, ac, out.regions.data(), out.regions.size(), mask.data(), mask.size());
  if (!n || *n != out.regions.size()) {
    out.regions.clear();
    return outcome::failure(status::bad_format, "measuring the regions failed");
  }
  for (const scan_region& r : out.regions) {
    out.total_volume_mm3 += r.volume_with_rim_mm3;
    out.total_volume_above_threshold_mm3 += r.measure.volume_mm3;
    out.total_area_mm2 += r.measure.area_mm2;
  }
  return outcome::success();
}

void region_json_fields(json_writer& w, std::size_t id, const scan_region& r) {
  const region_measure& m = r.measure;
  w.field("id", id).field("cell_count", m.cell_count);
  w.field_fixed("volume_mm3", r.volume_with_rim_mm3, 6).field_fixed("local_datum_um", r.local_datum_um, 3);
  w.field("datum_ring_cells", r.datum_ring_cells).field_fixed("volume_above_threshold_mm3", m.volume_mm3, 6);
  w.field_fixed("area_mm2", m.area_mm2, 6).field_fixed("max_height_mm", m.max_height_mm, 3);
  w.field_fixed("mean_height_mm", m.mean_height_mm, 6);
  w.key("centroid_mm").begin_array().fixed(m.centroid_x_mm, 6).fixed(m.centroid_y_mm, 6).end_array();
  w.key("bbox_mm").begin_array().fixed(m.x_min_mm, 3).fixed(m.y_min_mm, 3).fixed(m.x_max_mm, 3);
  w.fixed(m.y_max_mm, 3).end_array();
  w.key("bbox_cells").begin_array().value(m.x_first_cell).value(m.y_first_cell).value(m.x_last_cell);
  w.value(m.y_last_cell).end_array();
  w.field_fixed("length_mm", m.length_mm, 6).field_fixed("width_mm", m.width_mm, 6);
  w.field_fixed("width_moment_mm", m.width_moment_mm, 6).field_fixed("axis_angle_deg", m.axis_angle_rad * rad_to_deg, 4);
  w.field("touches_border", m.touches_border);
}

std::string volume_report_json(const volume_report& r) {
  json_writer w;
  w.begin_object();
  w.field("format", volume_report_format_name).field("version", volume_report_format_version);
  w.key("map").begin_object(true);
  w.field("width_cells", r.width_cells).field("height_cells", r.height_cells).field("dx_um", r.dx_um);
  w.field("dy_um", r.dy_um).field("x0_um", r.x0_um).field("y0_um", r.y0_um).field("valid_cells", r.valid_cells);
  w.end_object();
  const datum_plane& p = r.plane.plane;
  w.key("plane").begin_object(true).field("mode", to_string(r.plane_mode));
  if (r.plane_mode != volume_plane_mode::none) {
    const cell_rect& q = r.plane_roi;
    w.key("roi_cells").begin_array(true).value(q.x_first_cell).value(q.y_first_cell);
    w.value(q.x_first_cell + q.width_cells - 1).value(q.y_first_cell + q.height_cells - 1).end_array();
    w.field("robust", to_string(r.plane_robust));
  }
  w.key("normal").begin_array(true).g17(p.nx).g17(p.ny).g17(p.nz).end_array().field_g17("d_um", p.d_um);
  // Z of the plane = z0 + sx X + sy Y (um, X and Y in um): easier to read than the normal.
  w.field_fixed("z_um_at_origin", -p.d_um / p.nz, 3).field_g17("slope_x", -p.nx / p.nz).field_g17("slope_y", -p.ny / p.nz);
  w.field_fixed("tilt_deg", r.plane_tilt_deg, 6).field_fixed("rms_residual_um", r.plane.rms_residual_um, 3);
  w.field("used_cells", r.plane.used_cells).field("rejected_cells", r.plane.rejected_cells);
  w.field("iterations", r.plane.iterations).end_object();
  w.key("rectify").begin_object(true).field("height", to_string(r.rectify));
  w.field("cells_rectified", r.rectified.cells_rectified).field("cells_clamped", r.rectified.cells_clamped);
  w.field_fixed("max_abs_height_um", r.rectified.max_abs_height_um, 3).end_object();
  w.key("threshold").begin_object(true).field("mode", to_string(r.threshold_mode)).field("threshold_um", r.threshold_um);
  w.field("mean_threshold_um", r.threshold_mean_um).field("median_threshold_um", r.threshold_median_um).end_object();
  const segment_stats& g = r.segmentation;
  w.key("segmentation").begin_object(true).field("runs", g.runs).field("blobs", g.blobs).field("kept", g.kept);
  w.field("dropped_low", g.dropped_low).field("dropped_small", g.dropped_small).field("dropped_border", g.dropped_border);
  w.field("max_runs", r.max_runs).field("max_labels", r.max_labels).field("min_height_um", r.min_height_um);
  w.field_fixed("min_area_mm2", r.min_area_mm2, 6).field("rim_cells", r.rim_margin_cells);
  w.field("datum_ring_cells", r.datum_ring_cells).end_object();
  w.field_fixed("total_volume_mm3", r.total_volume_mm3, 6);
  w.field_fixed("total_volume_above_threshold_mm3", r.total_volume_above_threshold_mm3, 6);
  w.field_fixed("total_area_mm2", r.total_area_mm2, 6);
  w.key("regions").begin_array();
  for (std::size_t k = 0; k < r.regions.size(); ++k) {
    w.begin_object(true);
    region_json_fields(w, k + 1, r.regions[k]);
    w.end_object();
  }
  w.end_array();
  w.end_object();
  return w.str();
}

std::string volume_report_table(const volume_report& r) {
  std::string s;
  char line[512];
  std::snprintf(line, sizeof line, "%4s %12s %10s %8s %8s %9s %9s %9s %9s %9s %9s %9s %8s\n", "id", "volume_mm3",
                "area_mm2", "max_mm", "mean_mm", "cx_mm", "cy_mm", "xmin_mm", "ymin_mm", "xmax_mm", "ymax_mm",
                "length_mm", "width_mm");
  s += line;
  for (std::size_t k = 0; k < r.regions.size(); ++k) {
    const region_measure& m = r.regions[k].measure;
    std::snprintf(line, sizeof line, "%4zu %12.4f %10.4f %8.3f %8.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %8.3f\n",
                  k + 1, r.regions[k].volume_with_rim_mm3, m.area_mm2, m.max_height_mm, m.mean_height_mm, m.centroid_x_mm,
                  m.centroid_y_mm, m.x_min_mm, m.y_min_mm, m.x_max_mm, m.y_max_mm, m.length_mm, m.width_mm);
    s += line;
  }
  std::snprintf(line, sizeof line, "total %zu region%s: %.4f mm3, %.4f mm2\n", r.regions.size(),
                r.regions.size() == 1 ? "" : "s", r.total_volume_mm3, r.total_area_mm2);
  s += line;
  return s;
}

}  // namespace ridgeline::io
