// ridgeline io library: height_preview.hpp.
#include "ridgeline/io/height_preview.hpp"

#if defined(RIDGELINE_IO_HAS_ZLIB)
#include <zlib.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "preview_font.hpp"
#include "ridgeline/io/depth_io.hpp"

namespace ridgeline::io {

namespace {

using rgb_t = std::array<std::uint8_t, 3>;

constexpr std::int32_t margin_px = 10;
constexpr std::int32_t bar_gap_px = 16;     // map to colour bar
constexpr std::int32_t bar_width_px = 24;
constexpr std::int32_t tick_px = 6;
constexpr std::int32_t min_bar_height_px = 150;

struct canvas {
  std::int32_t w, h;
  std::vector<std::uint8_t>& rgb;
  void put(std::int32_t x, std::int32_t y, const rgb_t& c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  }
  void fill(std::int32_t x, std::int32_t y, std::int32_t fw, std::int32_t fh, const rgb_t& c) {
    for (std::int32_t v = y; v < y + fh; ++v)
      for (std::int32_t u = x; u < x + fw; ++u) put(u, v, c);
  }
};

std::int32_t text_width(const std::string& s, std::int32_t ts) {
  return s.empty() ? 0 : static_cast<std::int32_t>(s.size()) * (detail::glyph_cols + 1) * ts - ts;
}

void draw_text(canvas& c, std::int32_t x, std::int32_t y, const std::string& s, std::int32_t ts, const rgb_t& colour) {
  for (char ch : s) {
    const detail::glyph& g = detail::glyph_of(ch);
    for (int r = 0; r < detail::glyph_rows; ++r)
      for (int col = 0; col < detail::glyph_cols; ++col)
        if (g.rows[r][col] == '#') c.fill(x + col * ts, y + r * ts, ts, ts, colour);
    x += (detail::glyph_cols + 1) * ts;
  }
}

std::string fixed(double v, int decimals) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

// The smallest of 1, 2, 5 x 10^k at least `raw` (up = true) or the largest at most it.
double nice_step(double raw, bool up) {
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  if (up) return (f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0) * mag;
  return (f >= 5.0 ? 5.0 : f >= 2.0 ? 2.0 : 1.0) * mag;
}

int decimals_for(double step) {
  int d = 0;
  while (d < 6 && std::fabs(step * std::pow(10.0, d) - std::round(step * std::pow(10.0, d))) > 1e-6) ++d;
  return d;
}

bool overlaps(const preview_rect& a, const preview_rect& b) {
  return a.x_px < b.x_px + b.width_px && b.x_px < a.x_px + a.width_px && a.y_px < b.y_px + b.height_px &&
         b.y_px < a.y_px + a.height_px;
}

#if defined(RIDGELINE_IO_HAS_ZLIB)
void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>((v >> s) & 0xFFu));
}

void put_chunk(std::vector<std::uint8_t>& out, const char* type, const std::uint8_t* data, std::size_t size) {
  put_be32(out, static_cast<std::uint32_t>(size));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (size > 0) out.insert(out.end(), data, data + size);
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, out.data() + start, static_cast<uInt>(size + 4));
  put_be32(out, static_cast<std::uint32_t>(crc));
}
#endif

}  // namespace

std::array<std::uint8_t, 3> preview_colour(double z_um, double z_min_um, double z_max_um) noexcept {
  const double span = z_max_um - z_min_um;
  double t = span > 0.0 ? (z_um - z_min_um) / span : 0.0;
  t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
  return viridis_table()[static_cast<std::size_t>(std::lround(t * 255.0))];
}

outcome render_height_preview(const depth_map& heights, const std::int32_t* labels, const preview_region* regions,
                              std::size_t region_count, const height_preview_options& opt, height_preview& out) {
  out = height_preview{};
  if (heights.empty() || heights.data() == nullptr) return outcome::failure(status::invalid_argument, "the map is empty");
  if (opt.max_width_px < 200 || opt.max_map_height_px < 50 || opt.text_scale < 1 || opt.text_scale > 4)
    return outcome::failure(status::invalid_argument,
                            "the preview needs max_width_px >= 200, max_map_height_px >= 50 and text_scale 1..4");
  if (!opt.auto_range && opt.z_max_um <= opt.z_min_um)
    return outcome::failure(status::invalid_argument, "the preview range is empty: z_max_um must exceed z_min_um");
  if (labels == nullptr && region_count > 0)
    return outcome::failure(status::invalid_argument, "regions given without their labels");
  if (region_count > 0 && regions == nullptr)
    return outcome::failure(status::invalid_argument, "labels given without the regions' values");
  const std::int32_t W = heights.width_cells(), H = heights.height_cells();
  const std::size_t cells = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  if (labels != nullptr)
    for (std::size_t i = 0; i < cells; ++i)
      if (labels[i] < 0 || static_cast<std::size_t>(labels[i]) > region_count)
        return outcome::failure(status::invalid_argument, "cell " + std::to_string(i % static_cast<std::size_t>(W)) + "," +
                                                              std::to_string(i / static_cast<std::size_t>(W)) +
                                                              ": label " + std::to_string(labels[i]) + " beyond the " +
                                                              std::to_string(region_count) + " region(s)");

  // The range.
  double lo = opt.z_min_um, hi = opt.z_max_um;
  if (opt.auto_range) {
    std::vector<std::int32_t> z;
    z.reserve(cells);
    for (std::int32_t j = 0; j < H; ++j) {
      const std::int32_t* row = heights.row_ptr(j);
      for (std::int32_t i = 0; i < W; ++i)
        if (row[i] != depth_invalid_um) z.push_back(row[i]);
    }
    lo = hi = 0.0;
    if (!z.empty()) {
      const std::size_t n = z.size();
      const std::size_t a = static_cast<std::size_t>(std::floor(0.005 * static_cast<double>(n - 1)));
      const std::size_t b = static_cast<std::size_t>(std::ceil(0.995 * static_cast<double>(n - 1)));
      std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(a), z.end());
      lo = z[a];
      std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(b), z.end());
      hi = z[b];
    }
    // Heights are above the datum: the range holds the datum (0) and every region's top.
    lo = std::min(lo, 0.0);
    hi = std::max(hi, 0.0);
    for (std::size_t k = 0; k < region_count; ++k) hi = std::max(hi, std::round(regions[k].max_height_mm * 1e3));
    if (hi <= lo) hi = lo + 1.0;
  }
  out.z_min_um = lo;
  out.z_max_um = hi;

  // The colour bar's ticks (1, 2 or 5 x 10^k mm, about five) and their labels.
  const std::int32_t ts = opt.text_scale, gh = detail::glyph_rows * ts;
  const double lo_mm = lo * 1e-3, hi_mm = hi * 1e-3;
  const double step = nice_step((hi_mm - lo_mm) / 5.0, true);
  const int dec = decimals_for(step);
  std::vector<std::string> tick_text;
  for (double t = std::ceil(lo_mm / step - 1e-9) * step; t <= hi_mm + step * 1e-9; t += step) {
    const double v = std::fabs(t) < step * 1e-6 ? 0.0 : t;
    out.ticks_mm.push_back(v);
    tick_text.push_back(fixed(v, dec) + " mm");
  }
  std::int32_t tick_w = 0;
  for (const std::string& s : tick_text) tick_w = std::max(tick_w, text_width(s, ts));
  const std::int32_t right_w = bar_gap_px + bar_width_px + tick_px + 4 + tick_w + margin_px;

  // The map's box and its true aspect.
  const std::int32_t box_w = opt.max_width_px - margin_px - right_w, box_h = opt.max_map_height_px;
  if (box_w < 50) return outcome::failure(status::invalid_argument, "max_width_px leaves no room for the map");
  const double w_um = static_cast<double>(W) * heights.dx_um(), h_um = static_cast<double>(H) * heights.dy_um();
  const double px_per_um = std::min(box_w / w_um, box_h / h_um);
  const std::int32_t map_w = std::clamp<std::int32_t>(static_cast<std::int32_t>(std::lround(w_um * px_per_um)), 1, box_w);
  const std::int32_t map_h = std::clamp<std::int32_t>(static_cast<std::int32_t>(std::lround(h_um * px_per_um)), 1, box_h);

  // Layout: title, then the map with the bar to its right, then the scale bar.
  const std::int32_t map_y = margin_px + gh + 10;
  const std::int32_t bar_h = std::max(map_h, min_bar_height_px);
  const std::int32_t scale_y = map_y + map_h + 12;
  // The legend: one entry per region in columns below the scale bar, at most 12 rows.
  std::vector<std::string> legend_text(region_count);
  std::int32_t legend_col_w = 0;
  for (std::size_t k = 0; k < region_count; ++k) {
    legend_text[k] = "R" + std::to_string(k + 1) + " " + fixed(regions[k].volume_mm3, 2) + " mm3 max " +
                     fixed(regions[k].max_height_mm, 2) + " mm";
    legend_col_w = std::max(legend_col_w, text_width(legend_text[k], ts) + 6 * ts * 2);
  }
  const std::int32_t content_w = std::max(margin_px + map_w + right_w, 2 * margin_px + text_width(opt.title, ts));
  const std::int32_t legend_avail_w =
      std::min(opt.max_width_px, std::max(content_w, legend_col_w + 2 * margin_px)) - 2 * margin_px;
  const std::int32_t legend_cols = region_count == 0 ? 0 : std::max(1, legend_avail_w / std::max(1, legend_col_w));
  const std::int32_t legend_rows_needed =
      legend_cols == 0 ? 0 : static_cast<std::int32_t>((region_count + static_cast<std::size_t>(legend_cols) - 1) / static_cast<std::size_t>(legend_cols));
  const std::int32_t legend_rows = std::min(legend_rows_needed, 12);
  std::size_t legend_shown = std::min(region_count, static_cast<std::size_t>(legend_rows) * static_cast<std::size_t>(std::max(legend_cols, 1)));
  if (legend_shown < region_count && legend_shown > 0) --legend_shown;  // room for "+N more"
  const std::int32_t legend_y = scale_y + std::max(10, gh) + 12;
  out.legend = preview_rect{margin_px, legend_y, legend_cols * legend_col_w, legend_rows * (gh + 2 * ts)};
  out.width_px = std::min(opt.max_width_px, std::max(content_w, region_count ? legend_col_w + 2 * margin_px : 0));
  out.height_px = std::max(legend_rows > 0 ? legend_y + out.legend.height_px : scale_y + std::max(10, gh),
                           map_y + bar_h + gh / 2) + margin_px;
  out.map = preview_rect{margin_px, map_y, map_w, map_h};
  out.bar = preview_rect{margin_px + map_w + bar_gap_px, map_y, bar_width_px, bar_h};
  out.title = preview_rect{margin_px, margin_px, std::min(text_width(opt.title, ts), out.width_px - 2 * margin_px), gh};
  out.rgb.assign(static_cast<std::size_t>(out.width_px) * static_cast<std::size_t>(out.height_px) * 3, 0);
  canvas c{out.width_px, out.height_px, out.rgb};
  c.fill(0, 0, out.width_px, out.height_px, preview_colours::background);

  // The map, one picture pixel at a time (nearest cell), and the label of each pixel.
  std::vector<std::int32_t> cell_of_u(static_cast<std::size_t>(map_w)), cell_of_v(static_cast<std::size_t>(map_h));
  for (std::int32_t u = 0; u < map_w; ++u)
    cell_of_u[static_cast<std::size_t>(u)] = static_cast<std::int32_t>(static_cast<std::int64_t>(u) * W / map_w);
  for (std::int32_t v = 0; v < map_h; ++v)
    cell_of_v[static_cast<std::size_t>(v)] = static_cast<std::int32_t>(static_cast<std::int64_t>(v) * H / map_h);
  std::vector<std::int32_t> px_label(labels ? static_cast<std::size_t>(map_w) * static_cast<std::size_t>(map_h) : 0, 0);
  for (std::int32_t v = 0; v < map_h; ++v) {
    const std::int32_t j = cell_of_v[static_cast<std::size_t>(v)];
    const std::int32_t* row = heights.row_ptr(j);
    for (std::int32_t u = 0; u < map_w; ++u) {
      const std::int32_t i = cell_of_u[static_cast<std::size_t>(u)];
      const std::int32_t z = row[i];
      c.put(margin_px + u, map_y + v, z == depth_invalid_um ? preview_colours::invalid : preview_colour(z, lo, hi));
      if (labels)
        px_label[static_cast<std::size_t>(v) * static_cast<std::size_t>(map_w) + static_cast<std::size_t>(u)] =
            labels[static_cast<std::size_t>(j) * static_cast<std::size_t>(W) + static_cast<std::size_t>(i)];
    }
  }

  // Outlines: a region's pixel with one of its 8 neighbours outside the region (or outside the
  // map) is on its boundary. Also each region's pixel bounding box, for its label.
  std::vector<std::int32_t> u_lo(region_count, map_w), u_hi(region_count, -1), v_lo(region_count, map_h),
      v_hi(region_count, -1);
  if (labels) {
    auto at = [&](std::int32_t u, std::int32_t v) -> std::int32_t {
      if (u < 0 || v < 0 || u >= map_w || v >= map_h) return -1;
      return px_label[static_cast<std::size_t>(v) * static_cast<std::size_t>(map_w) + static_cast<std::size_t>(u)];
    };
    for (std::int32_t v = 0; v < map_h; ++v)
      for (std::int32_t u = 0; u < map_w; ++u) {
        const std::int32_t l = at(u, v);
        if (l <= 0) continue;
        const std::size_t k = static_cast<std::size_t>(l - 1);
        u_lo[k] = std::min(u_lo[k], u);
        u_hi[k] = std::max(u_hi[k], u);
        v_lo[k] = std::min(v_lo[k], v);
        v_hi[k] = std::max(v_hi[k], v);
        bool edge = false;
        for (int dv = -1; dv <= 1 && !edge; ++dv)
          for (int du = -1; du <= 1 && !edge; ++du) edge = at(u + du, v + dv) != l;
        if (edge) c.put(margin_px + u, map_y + v, preview_colours::outline);
      }
  }

  // The colour bar, its ticks and their labels.
  for (std::int32_t r = 0; r < bar_h; ++r) {
    const double t = bar_h > 1 ? 1.0 - static_cast<double>(r) / (bar_h - 1) : 0.0;
    c.fill(out.bar.x_px, map_y + r, bar_width_px, 1, viridis_table()[static_cast<std::size_t>(std::lround(t * 255.0))]);
  }
  for (std::size_t k = 0; k < out.ticks_mm.size(); ++k) {
    const double f = (hi_mm - out.ticks_mm[k]) / (hi_mm - lo_mm);
    const std::int32_t y = map_y + static_cast<std::int32_t>(std::lround(f * (bar_h - 1)));
    const std::int32_t x = out.bar.x_px + bar_width_px;
    c.fill(x, y, tick_px, 1, preview_colours::text);
    draw_text(c, x + tick_px + 4, std::clamp(y - gh / 2, 0, out.height_px - gh), tick_text[k], ts, preview_colours::text);
  }

  // The scale bar: 1, 2 or 5 x 10^k mm, at most a quarter of the map's width.
  out.scale_bar_mm = nice_step(w_um * 1e-3 / 4.0, false);
  const std::int32_t sb_w = std::max<std::int32_t>(1, static_cast<std::int32_t>(std::lround(out.scale_bar_mm * 1e3 * px_per_um)));
  out.scale_bar = preview_rect{margin_px, scale_y + 3, sb_w, 4};
  c.fill(margin_px, scale_y + 3, sb_w, 4, preview_colours::text);
  c.fill(margin_px, scale_y, 2, 10, preview_colours::text);
  c.fill(margin_px + sb_w - 2, scale_y, 2, 10, preview_colours::text);
  draw_text(c, margin_px + sb_w + 8, scale_y + 5 - gh / 2, fixed(out.scale_bar_mm, decimals_for(out.scale_bar_mm)) + " mm", ts,
            preview_colours::text);

  // The regions' labels beside them: "R1 12.34 mm3" where it fits inside the map clear of every
  // region and earlier label, else "R1" alone, else "R1" at the first place. The legend below
  // lists each region's volume and highest point.
  out.labels.assign(region_count, preview_rect{});
  std::vector<preview_rect> placed;
  const std::int32_t bh = gh + 2 * ts;
  for (std::size_t k = 0; k < region_count; ++k) {
    if (u_hi[k] < 0) continue;  // no pixel of it survived the reduction
    const std::string tag = "R" + std::to_string(k + 1);
    const std::string texts[2] = {tag + " " + fixed(regions[k].volume_mm3, 2) + " mm3", tag};
    const std::int32_t x0 = margin_px + u_lo[k], x1 = margin_px + u_hi[k], y0 = map_y + v_lo[k], y1 = map_y + v_hi[k];
    auto in_map = [&](const preview_rect& r) {
      return r.x_px >= out.map.x_px && r.y_px >= out.map.y_px && r.x_px + r.width_px <= out.map.x_px + map_w &&
             r.y_px + r.height_px <= out.map.y_px + map_h;
    };
    bool found = false;
    preview_rect chosen{};
    std::string text = texts[1];
    for (const std::string& t : texts) {
      const std::int32_t bw = text_width(t, ts) + 2 * ts;
      const preview_rect cand[4] = {{x1 + 4, (y0 + y1) / 2 - bh / 2, bw, bh},
                                    {x0 - 4 - bw, (y0 + y1) / 2 - bh / 2, bw, bh},
                                    {x0, y1 + 4, bw, bh},
                                    {x0, y0 - 4 - bh, bw, bh}};
      for (const preview_rect& r : cand) {
        bool free = in_map(r);
        for (const preview_rect& q : placed) free = free && !overlaps(r, q);
        for (std::size_t o = 0; o < region_count && free; ++o)
          if (u_hi[o] >= 0)
            free = !overlaps(r, preview_rect{margin_px + u_lo[o], map_y + v_lo[o], u_hi[o] - u_lo[o] + 1,
                                             v_hi[o] - v_lo[o] + 1});
        if (free) {
          chosen = r;
          text = t;
          found = true;
          break;
        }
      }
      if (found) break;
      chosen = cand[0];  // the short tag's first place, moved into the picture
    }
    if (!found) {
      chosen.x_px = std::clamp(chosen.x_px, 0, std::max(0, out.width_px - chosen.width_px));
      chosen.y_px = std::clamp(chosen.y_px, 0, std::max(0, out.height_px - chosen.height_px));
    }
    placed.push_back(chosen);
    out.labels[k] = chosen;
    c.fill(chosen.x_px, chosen.y_px, chosen.width_px, chosen.height_px, preview_colours::label_box);
    draw_text(c, chosen.x_px + ts, chosen.y_px + ts, text, ts, preview_colours::text);
  }
  if (legend_rows > 0) {
    for (std::size_t k = 0; k < legend_shown; ++k) {
      const std::int32_t col = static_cast<std::int32_t>(k) / legend_rows, row = static_cast<std::int32_t>(k) % legend_rows;
      draw_text(c, margin_px + col * legend_col_w, out.legend.y_px + row * (gh + 2 * ts), legend_text[k], ts,
                preview_colours::text);
    }
    if (legend_shown < region_count)
      draw_text(c, margin_px + (legend_cols - 1) * legend_col_w, out.legend.y_px + (legend_rows - 1) * (gh + 2 * ts),
                "+" + std::to_string(region_count - legend_shown) + " more", ts, preview_colours::text);
  }

  draw_text(c, margin_px, margin_px, opt.title, ts, preview_colours::text);
  return outcome::success();
}

outcome parse_preview_range_mm(const std::string& text, height_preview_options& opt) {
  const std::size_t comma = text.find(',');
  auto number = [](const std::string& t, double& v) {
    if (t.empty()) return false;
    char* end = nullptr;
    v = std::strtod(t.c_str(), &end);
    return end == t.c_str() + t.size() && std::isfinite(v) && std::fabs(v) < 1e6;
  };
  double lo = 0.0, hi = 0.0;
  if (comma == std::string::npos || !number(text.substr(0, comma), lo) || !number(text.substr(comma + 1), hi))
    return outcome::failure(status::invalid_argument, "expected LO,HI in mm (e.g. -0.5,3), got '" + text + "'");
  const std::int64_t lo_um = std::llround(lo * 1e3), hi_um = std::llround(hi * 1e3);
  if (hi_um <= lo_um) return outcome::failure(status::invalid_argument, "HI must exceed LO by 1 um at least, got '" + text + "'");
  opt.auto_range = false;
  opt.z_min_um = static_cast<std::int32_t>(lo_um);
  opt.z_max_um = static_cast<std::int32_t>(hi_um);
  return outcome::success();
}

outcome encode_preview_png(const height_preview& p, std::vector<std::uint8_t>& out) {
  if (p.width_px <= 0 || p.height_px <= 0 ||
      p.rgb.size() != static_cast<std::size_t>(p.width_px) * static_cast<std::size_t>(p.height_px) * 3)
    return outcome::failure(status::invalid_argument, "the picture is empty");
#if !defined(RIDGELINE_IO_HAS_ZLIB)
  return encode_rgb_png(p.width_px, p.height_px, p.rgb.data(), out);  // stored blocks
#else
  const std::size_t stride = static_cast<std::size_t>(p.width_px) * 3;
  std::vector<std::uint8_t> raw;
  raw.reserve(static_cast<std::size_t>(p.height_px) * (stride + 1));
  for (std::int32_t j = 0; j < p.height_px; ++j) {
    raw.push_back(0);  // filter type none
    const std::uint8_t* row = p.rgb.data() + static_cast<std::size_t>(j) * stride;
    raw.insert(raw.end(), row, row + stride);
  }
  uLongf zsize = compressBound(static_cast<uLong>(raw.size()));
  std::vector<std::uint8_t> z(zsize);
  if (compress2(z.data(), &zsize, raw.data(), static_cast<uLong>(raw.size()), 6) != Z_OK)
    return outcome::failure(status::io_error, "zlib could not compress the picture");
  static constexpr std::uint8_t signature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  out.insert(out.end(), signature, signature + 8);
  std::vector<std::uint8_t> ihdr;
  put_be32(ihdr, static_cast<std::uint32_t>(p.width_px));
  put_be32(ihdr, static_cast<std::uint32_t>(p.height_px));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8 bits, RGB, deflate, adaptive filtering, no interlace
  put_chunk(out, "IHDR", ihdr.data(), ihdr.size());
  put_chunk(out, "IDAT", z.data(), zsize);
  put_chunk(out, "IEND", nullptr, 0);
  return outcome::success();
#endif
}

outcome write_preview_png_file(const std::string& path, const height_preview& p) {
  std::vector<std::uint8_t> png;
  outcome o = encode_preview_png(p, png);
  if (!o.ok()) return o;
  o = write_bytes_file(path, png.data(), png.size());
  if (!o.ok()) return outcome::failure(o.code, path + ": " + o.error);
  return o;
}

}  // namespace ridgeline::io
