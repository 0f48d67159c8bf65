// ridgeline command-line tool: depth_picture.hpp.
#include "depth_picture.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "ridgeline/io/depth_io.hpp"

namespace ridgeline::cli {

namespace {

// 3 x 5 glyphs, one row per entry (bit 2 the left column): 0-9, '.', '-', 'm'.
constexpr std::uint8_t glyphs[13][5] = {
    {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1}, {7, 4, 7, 1, 7},
    {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7}, {0, 0, 0, 0, 2}, {0, 0, 7, 0, 0},
    {0, 0, 7, 7, 5}};

int glyph_index(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c == '.') return 10;
  if (c == '-') return 11;
  if (c == 'm') return 12;
  return -1;
}

constexpr int text_scale = 2;

void draw_text(depth_picture& p, int x0, int y0, const std::string& s) {
  for (char c : s) {
    const int g = glyph_index(c);
    if (g >= 0)
      for (int r = 0; r < 5; ++r)
        for (int col = 0; col < 3; ++col) {
          if (!((glyphs[g][r] >> (2 - col)) & 1)) continue;
          for (int dy = 0; dy < text_scale; ++dy)
            for (int dx = 0; dx < text_scale; ++dx) {
              const int x = x0 + col * text_scale + dx, y = y0 + r * text_scale + dy;
              if (x < 0 || y < 0 || x >= p.width_px || y >= p.height_px) continue;
              std::uint8_t* px = &p.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(p.width_px) + static_cast<std::size_t>(x)) * 3];
              px[0] = px[1] = px[2] = 255;
            }
        }
    x0 += 4 * text_scale;
  }
}

std::string label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2fmm", v);
  return buf;
}

}  // namespace

depth_picture render_depth_picture(std::int32_t width_px, std::int32_t height_px, const float* depth_mm) {
  depth_picture p;
  const std::size_t n = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
  double lo = 0.0, hi = 0.0;
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(depth_mm[i])) continue;
    if (!any) lo = hi = depth_mm[i];
    lo = std::min(lo, static_cast<double>(depth_mm[i]));
    hi = std::max(hi, static_cast<double>(depth_mm[i]));
    any = true;
  }
  p.z_min_mm = lo;
  p.z_max_mm = hi;
  const std::string top = label(hi), bottom = label(lo);
  const int text_w = static_cast<int>(std::max(top.size(), bottom.size())) * 4 * text_scale;
  const int gap = 10, bar_w = 16;
  p.width_px = width_px + gap + bar_w + 4 + text_w + 4;
  p.height_px = std::max<std::int32_t>(height_px, 5 * text_scale * 3);
  p.rgb.assign(static_cast<std::size_t>(p.width_px) * static_cast<std::size_t>(p.height_px) * 3, 0);
  const auto& table = io::viridis_table();
  const double span = hi > lo ? hi - lo : 1.0;
  auto colour = [&](double z) {
    const double t = std::clamp((z - lo) / span, 0.0, 1.0);
    return table[static_cast<std::size_t>(std::lround(t * 255.0))];
  };
  for (std::int32_t v = 0; v < height_px; ++v)
    for (std::int32_t u = 0; u < width_px; ++u) {
      const float z = depth_mm[static_cast<std::size_t>(v) * static_cast<std::size_t>(width_px) + static_cast<std::size_t>(u)];
      if (!std::isfinite(z)) continue;
      const auto c = colour(z);
      std::uint8_t* px = &p.rgb[(static_cast<std::size_t>(v) * static_cast<std::size_t>(p.width_px) + static_cast<std::size_t>(u)) * 3];
      px[0] = c[0];
      px[1] = c[1];
      px[2] = c[2];
    }
  // The bar: the farthest depth at the top row, the nearest at the bottom.
  const int bar_x = width_px + gap;
  for (int v = 0; v < p.height_px; ++v) {
    const double t = p.height_px > 1 ? 1.0 - static_cast<double>(v) / (p.height_px - 1) : 0.0;
    const auto c = colour(lo + t * span);
    for (int u = bar_x; u < bar_x + bar_w; ++u) {
      std::uint8_t* px = &p.rgb[(static_cast<std::size_t>(v) * static_cast<std::size_t>(p.width_px) + static_cast<std::size_t>(u)) * 3];
      px[0] = c[0];
      px[1] = c[1];
      px[2] = c[2];
    }
  }
  draw_text(p, bar_x + bar_w + 4, 0, top);
  draw_text(p, bar_x + bar_w + 4, p.height_px - 5 * text_scale, bottom);
  return p;
}

}  // namespace ridgeline::cli
