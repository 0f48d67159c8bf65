// ridgeline io library: the preview picture of a scan, the one `ridgeline scan`, `ridgeline
// receive` and the head (--preview-dir) write. It shows the levelled map (height above the
// datum plane, the output of measure/scan_analysis.hpp) in viridis over a stated range, invalid
// cells grey, each region's outline (its 8-connected boundary) in red with a label "R1 12.34
// mm3" beside it, a colour bar with ticks in mm, a scale bar in mm along X, a legend of the
// regions (volume, highest point) and a title line. Cells need not be square (cell X size vs
// row pitch): the map is scaled to its true aspect inside a bounded box. Text is drawn with a
// built-in 5 x 7 bitmap font.
//
// Written as a zlib-compressed PNG (the flat colour areas shrink some 20-50x; zlib1g), or in
// stored deflate blocks (encode_rgb_png) in a build without zlib.
// Host code: the picture and the PNG are allocated here.
#ifndef RIDGELINE_IO_HEIGHT_PREVIEW_HPP
#define RIDGELINE_IO_HEIGHT_PREVIEW_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/measure/scan_analysis.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io {

/// What the label of region k (cells labelled k + 1) says.
struct preview_region {
  double volume_mm3 = 0.0;      ///< shown as "R<k+1> 12.34 mm3" beside it and in the legend
  double max_height_mm = 0.0;   ///< in the legend ("max 1.23 mm"); the automatic range holds it
};

/// The colours of the picture (the map's heights: io::viridis_table()).
namespace preview_colours {
inline constexpr std::array<std::uint8_t, 3> background{{20, 20, 20}};
inline constexpr std::array<std::uint8_t, 3> invalid{{128, 128, 128}};  ///< no height in the cell
inline constexpr std::array<std::uint8_t, 3> outline{{255, 40, 40}};    ///< region boundaries
inline constexpr std::array<std::uint8_t, 3> text{{255, 255, 255}};     ///< text, ticks, scale bar
inline constexpr std::array<std::uint8_t, 3> label_box{{0, 0, 0}};      ///< behind a region's label
}  // namespace preview_colours

struct height_preview_options {
  /// The heights at the colour bar's ends. auto_range: the 0.5 % and 99.5 % quantiles of the
  /// valid heights (a few spikes do not wash the picture out), widened to hold 0 (the datum)
  /// and every region's max_height_mm; else z_min_um .. z_max_um. Heights outside are clamped
  /// to the ends.
  bool auto_range = true;
  std::int32_t z_min_um = 0;
  std::int32_t z_max_um = 0;
  /// The picture's bounds; the map fills a box of at most max_map_width_px x
  /// max_map_height_px at its true aspect (small maps are enlarged, large ones reduced).
  std::int32_t max_width_px = 1200;
  std::int32_t max_map_height_px = 800;
  std::int32_t text_scale = 2;  ///< font pixels per glyph dot (glyphs 5 x 7 dots)
  std::string title;            ///< the first line (e.g. "scan 3  total 12.34 mm3  true 12.40 mm3")
};

/// A pixel rectangle of the picture (inclusive origin, width x height).
struct preview_rect {
  std::int32_t x_px = 0, y_px = 0, width_px = 0, height_px = 0;
};

/// The picture and where its parts are (for tests and callers that add to it).
struct height_preview {
  std::int32_t width_px = 0, height_px = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3, row by row, R G B
  /// The map: picture pixel (map.x_px + u, map.y_px + v) shows cell
  /// (u * width_cells / map.width_px, v * height_cells / map.height_px) (integer division);
  /// cell row j is picture row j (scan direction downwards), column i is X.
  preview_rect map{};
  /// The colour bar: its top row is colour 255 (z_max_um), its bottom row colour 0 (z_min_um).
  preview_rect bar{};
  preview_rect scale_bar{};  ///< the scale bar's bar (scale_bar_mm long)
  double scale_bar_mm = 0.0;
  double z_min_um = 0.0, z_max_um = 0.0;  ///< the range used
  std::vector<double> ticks_mm;           ///< the colour bar's labelled heights
  /// Region k's label box beside it ("R1 12.34 mm3", or "R1" where the long one fits nowhere
  /// clear of the regions and earlier labels), in region order; empty when the region has no
  /// pixel (reduced away).
  std::vector<preview_rect> labels;
  preview_rect legend{};  ///< "R1 12.34 mm3 max 1.23 mm" per region, in columns below the map
  preview_rect title{};
};

/// The colour of height z_um over [z_min_um, z_max_um]: viridis_table()[round(255 t)] with t
/// = (z - min) / (max - min) clamped to [0, 1] (t = 0 when max <= min).
std::array<std::uint8_t, 3> preview_colour(double z_um, double z_min_um, double z_max_um) noexcept;

/// Draws the picture of `heights` (um above the datum, depth_invalid_um for no height).
/// `labels`, when not null, holds one label per cell (dense, row by row): 0 for no region,
/// k + 1 for region k < region_count, whose label text comes from regions[k]. Fails
/// (invalid_argument) for an empty map, a label above region_count, a given range with
/// z_max_um <= z_min_um, or bounds too small for the picture (max_width_px < 200,
/// max_map_height_px < 50, text_scale not in 1..4).
outcome render_height_preview(const depth_map& heights, const std::int32_t* labels, const preview_region* regions,
                              std::size_t region_count, const height_preview_options& opt, height_preview& out);

/// The picture as a PNG (RGB 8-bit, zlib-compressed; stored blocks without zlib), appended to
/// `out`; fails for an empty picture or when zlib fails.
outcome encode_preview_png(const height_preview& p, std::vector<std::uint8_t>& out);
/// encode_preview_png written to `path` (the message names the file when writing fails).
outcome write_preview_png_file(const std::string& path, const height_preview& p);

/// The labels' values of measured regions (measure_scan_regions' output): the rim-inclusive
/// volume and the highest cell.
inline std::vector<preview_region> preview_regions_of(const scan_region* regions, std::size_t count) {
  std::vector<preview_region> out(count);
  for (std::size_t k = 0; k < count; ++k) out[k] = {regions[k].volume_with_rim_mm3, regions[k].measure.max_height_mm};
  return out;
}

/// Parses "LO,HI" (mm, LO < HI) into a given range of `opt` (the tools' --preview-range-mm).
/// Fails with a sentence naming what is wrong.
outcome parse_preview_range_mm(const std::string& text, height_preview_options& opt);

/// Per-cell labels for render_height_preview from a depth_segmenter (measure/segment.hpp) that
/// segmented a map of width_cells x height_cells: 0 outside the kept regions, k + 1 in kept
/// region k (the order of measure_scan_regions). `out` is resized to the cell count.
template <class Segmenter>
void region_labels_of(const Segmenter& seg, std::int32_t width_cells, std::int32_t height_cells,
                      std::vector<std::int32_t>& out) {
  out.assign(static_cast<std::size_t>(width_cells) * static_cast<std::size_t>(height_cells), 0);
  std::vector<std::int32_t> of_blob(seg.labeller().blob_count(), 0);
  for (std::size_t k = 0; k < seg.region_count(); ++k) {
    const std::int32_t b = seg.region_blob(k);
    if (b >= 0 && static_cast<std::size_t>(b) < of_blob.size()) of_blob[static_cast<std::size_t>(b)] = static_cast<std::int32_t>(k + 1);
  }
  for (std::size_t r = 0; r < seg.run_count(); ++r) {
    const auto& run = seg.runs()[r];
    if (run.blob < 0 || static_cast<std::size_t>(run.blob) >= of_blob.size() || run.row < 0 || run.row >= height_cells)
      continue;
    const std::int32_t label = of_blob[static_cast<std::size_t>(run.blob)];
    if (label == 0) continue;
    std::int32_t* row = out.data() + static_cast<std::size_t>(run.row) * static_cast<std::size_t>(width_cells);
    for (std::int32_t x = run.x_first < 0 ? 0 : run.x_first; x <= run.x_last && x < width_cells; ++x) row[x] = label;
  }
}

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_HEIGHT_PREVIEW_HPP
