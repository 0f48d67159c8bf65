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

std::string fixed(double v, int decimals) { return format_fixed(v, decimals); }

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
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

outcome analyse_depth_map(const depth_map& map, const volume_options& opt, volume_report& out) {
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

  // The datum plane.
  if (opt.plane == volume_plane_mode::none) {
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
    const result<plane_fit_result> fit = fit_datum_plane(m, roi, opt.plane_fit);
    if (!fit) return outcome::failure(status::numeric_failure, std::string("the datum plane fit failed: ") + status_reason(fit.error()));
    out.plane = *fit;
    out.plane_tilt_deg = out.plane.plane.tilt_rad() * rad_to_deg;
    const result<rectify_stats> rs = rectify_to_plane(m, out.plane.plane, opt.rectify);
    if (!rs) return outcome::failure(status::numeric_failure, "rectification failed: the plane is not valid");
    out.rectified = *rs;
  }

  // The threshold, and the segmentation.
  std::unique_ptr<segmenter> seg = std::make_unique<segmenter>();
  const segment_config sc{opt.min_height_um, opt.min_area_mm2, opt.drop_border_regions};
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

  out.regions.resize(seg->region_count());
  const result<std::size_t> n = measure_regions(m, *seg, out.regions.data(), out.regions.size());
  if (!n || *n != out.regions.size()) {
    out.regions.clear();
    return outcome::failure(status::bad_format, "measuring the regions failed");
  }
  for (const region_measure& r : out.regions) {
    out.total_volume_mm3 += r.volume_mm3;
    out.total_area_mm2 += r.area_mm2;
  }
  return outcome::success();
}

std::string volume_report_json(const volume_report& r) {
  std::string s;
  s += "{\n";
  s += std::string("  \"format\": \"") + volume_report_format_name + "\",\n";
  s += "  \"version\": " + std::to_string(volume_report_format_version) + ",\n";
  s += "  \"map\": {\"width_cells\": " + std::to_string(r.width_cells) +
       ", \"height_cells\": " + std::to_string(r.height_cells) + ", \"dx_um\": " + std::to_string(r.dx_um) +
       ", \"dy_um\": " + std::to_string(r.dy_um) + ", \"x0_um\": " + std::to_string(r.x0_um) +
       ", \"y0_um\": " + std::to_string(r.y0_um) + ", \"valid_cells\": " + std::to_string(r.valid_cells) + "},\n";
  const datum_plane& p = r.plane.plane;
  s += std::string("  \"plane\": {\"mode\": \"") + to_string(r.plane_mode) + "\"";
  if (r.plane_mode != volume_plane_mode::none) {
    const cell_rect& q = r.plane_roi;
    s += ", \"roi_cells\": [" + std::to_string(q.x_first_cell) + ", " + std::to_string(q.y_first_cell) + ", " +
         std::to_string(q.x_first_cell + q.width_cells - 1) + ", " +
         std::to_string(q.y_first_cell + q.height_cells - 1) + "]";
    s += std::string(", \"robust\": \"") + to_string(r.plane_robust) + "\"";
  }
  s += ", \"normal\": [" + g17(p.nx) + ", " + g17(p.ny) + ", " + g17(p.nz) + "], \"d_um\": " + g17(p.d_um);
  // Z of the plane = z0 + sx X + sy Y (um, X and Y in um): easier to read than the normal.
  s += ", \"z_um_at_origin\": " + fixed(-p.d_um / p.nz, 3) + ", \"slope_x\": " + g17(-p.nx / p.nz) +
       ", \"slope_y\": " + g17(-p.ny / p.nz);
  s += ", \"tilt_deg\": " + fixed(r.plane_tilt_deg, 6) + ", \"rms_residual_um\": " + fixed(r.plane.rms_residual_um, 3) +
       ", \"used_cells\": " + std::to_string(r.plane.used_cells) +
       ", \"rejected_cells\": " + std::to_string(r.plane.rejected_cells) +
       ", \"iterations\": " + std::to_string(r.plane.iterations) + "},\n";
  s += std::string("  \"rectify\": {\"height\": \"") + to_string(r.rectify) +
       "\", \"cells_rectified\": " + std::to_string(r.rectified.cells_rectified) +
       ", \"cells_clamped\": " + std::to_string(r.rectified.cells_clamped) +
       ", \"max_abs_height_um\": " + fixed(r.rectified.max_abs_height_um, 3) + "},\n";
  s += std::string("  \"threshold\": {\"mode\": \"") + to_string(r.threshold_mode) +
       "\", \"threshold_um\": " + std::to_string(r.threshold_um) +
       ", \"mean_threshold_um\": " + std::to_string(r.threshold_mean_um) +
       ", \"median_threshold_um\": " + std::to_string(r.threshold_median_um) + "},\n";
  const segment_stats& g = r.segmentation;
  s += "  \"segmentation\": {\"runs\": " + std::to_string(g.runs) + ", \"blobs\": " + std::to_string(g.blobs) +
       ", \"kept\": " + std::to_string(g.kept) + ", \"dropped_low\": " + std::to_string(g.dropped_low) +
       ", \"dropped_small\": " + std::to_string(g.dropped_small) +
       ", \"dropped_border\": " + std::to_string(g.dropped_border) +
       ", \"max_runs\": " + std::to_string(r.max_runs) + ", \"max_labels\": " + std::to_string(r.max_labels) +
       ", \"min_height_um\": " + std::to_string(r.min_height_um) + ", \"min_area_mm2\": " + fixed(r.min_area_mm2, 6) +
       "},\n";
  s += "  \"total_volume_mm3\": " + fixed(r.total_volume_mm3, 6) + ",\n";
  s += "  \"total_area_mm2\": " + fixed(r.total_area_mm2, 6) + ",\n";
  s += "  \"regions\": [";
  for (std::size_t k = 0; k < r.regions.size(); ++k) {
    const region_measure& m = r.regions[k];
    s += k == 0 ? "\n" : ",\n";
    s += "    {\"id\": " + std::to_string(k + 1) + ", \"cell_count\": " + std::to_string(m.cell_count) +
         ", \"volume_mm3\": " + fixed(m.volume_mm3, 6) + ", \"area_mm2\": " + fixed(m.area_mm2, 6) +
         ", \"max_height_mm\": " + fixed(m.max_height_mm, 3) + ", \"mean_height_mm\": " + fixed(m.mean_height_mm, 6) +
         ", \"centroid_mm\": [" + fixed(m.centroid_x_mm, 6) + ", " + fixed(m.centroid_y_mm, 6) + "]" +
         ", \"bbox_mm\": [" + fixed(m.x_min_mm, 3) + ", " + fixed(m.y_min_mm, 3) + ", " + fixed(m.x_max_mm, 3) + ", " +
         fixed(m.y_max_mm, 3) + "]" + ", \"bbox_cells\": [" + std::to_string(m.x_first_cell) + ", " +
         std::to_string(m.y_first_cell) + ", " + std::to_string(m.x_last_cell) + ", " +
         std::to_string(m.y_last_cell) + "]" + ", \"length_mm\": " + fixed(m.length_mm, 6) +
         ", \"width_mm\": " + fixed(m.width_mm, 6) + ", \"width_moment_mm\": " + fixed(m.width_moment_mm, 6) +
         ", \"axis_angle_deg\": " + fixed(m.axis_angle_rad * rad_to_deg, 4) +
         ", \"touches_border\": " + (m.touches_border ? "true" : "false") + "}";
  }
  s += r.regions.empty() ? "]\n" : "\n  ]\n";
  s += "}\n";
  return s;
}

std::string volume_report_table(const volume_report& r) {
  std::string s;
  char line[512];
  std::snprintf(line, sizeof line, "%4s %12s %10s %8s %8s %9s %9s %9s %9s %9s %9s %9s %8s\n", "id", "volume_mm3",
                "area_mm2", "max_mm", "mean_mm", "cx_mm", "cy_mm", "xmin_mm", "ymin_mm", "xmax_mm", "ymax_mm",
                "length_mm", "width_mm");
  s += line;
  for (std::size_t k = 0; k < r.regions.size(); ++k) {
    const region_measure& m = r.regions[k];
    std::snprintf(line, sizeof line, "%4zu %12.4f %10.4f %8.3f %8.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %8.3f\n",
                  k + 1, m.volume_mm3, m.area_mm2, m.max_height_mm, m.mean_height_mm, m.centroid_x_mm,
                  m.centroid_y_mm, m.x_min_mm, m.y_min_mm, m.x_max_mm, m.y_max_mm, m.length_mm, m.width_mm);
    s += line;
  }
  std::snprintf(line, sizeof line, "total %zu region%s: %.4f mm3, %.4f mm2\n", r.regions.size(),
                r.regions.size() == 1 ? "" : "s", r.total_volume_mm3, r.total_area_mm2);
  s += line;
  return s;
}

}  // namespace ridgeline::io
