// The preview picture (io/height_preview.hpp), checked by its pixels on maps drawn here: two
// rectangular regions of known heights on a flat ground, non-square cells, invalid cells; and
// a tilted raw map levelled by io::analyse_depth_map.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "preview_png.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/height_preview.hpp"
#include "ridgeline/io/volume_report.hpp"

using namespace ridgeline;

namespace {

using rgb_t = std::array<std::uint8_t, 3>;

// The scene: 120 x 60 cells of 100 x 250 um (a 12 x 15 mm map), ground at 0, region A (label 1)
// cells 20..39 x 10..24 at 1500 um, region B (label 2) cells 70..99 x 30..49 at 3000 um, and
// cells 110..119 x 0..9 invalid.
constexpr std::int32_t W = 120, H = 60, DX = 100, DY = 250;
struct rect_cells {
  std::int32_t i0, i1, j0, j1;  // inclusive
  bool has(std::int32_t i, std::int32_t j) const { return i >= i0 && i <= i1 && j >= j0 && j <= j1; }
};
constexpr rect_cells region_a{20, 39, 10, 24}, region_b{70, 99, 30, 49}, invalid_block{110, 119, 0, 9};
constexpr std::int32_t height_a_um = 1500, height_b_um = 3000;

struct scene {
  io::depth_map_data map;
  std::vector<std::int32_t> labels;
  std::vector<io::preview_region> regions;
};

scene make_scene() {
  scene s;
  s.map.width_cells = W;
  s.map.height_cells = H;
  s.map.dx_um = DX;
  s.map.dy_um = DY;
  s.map.heights_um.assign(static_cast<std::size_t>(W * H), 0);
  s.labels.assign(static_cast<std::size_t>(W * H), 0);
  for (std::int32_t j = 0; j < H; ++j)
    for (std::int32_t i = 0; i < W; ++i) {
      const std::size_t c = static_cast<std::size_t>(j * W + i);
      if (region_a.has(i, j)) s.map.heights_um[c] = height_a_um, s.labels[c] = 1;
      if (region_b.has(i, j)) s.map.heights_um[c] = height_b_um, s.labels[c] = 2;
      if (invalid_block.has(i, j)) s.map.heights_um[c] = depth_invalid_um;
    }
  const double cell_mm2 = DX * DY * 1e-6;
  s.regions = {{20 * 15 * cell_mm2 * 1.5, 1.5}, {30 * 20 * cell_mm2 * 3.0, 3.0}};
  return s;
}

rgb_t pixel(const io::height_preview& p, std::int32_t x, std::int32_t y) {
  const std::uint8_t* q = &p.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(p.width_px) + static_cast<std::size_t>(x)) * 3];
  return {q[0], q[1], q[2]};
}

bool in_rect(const io::preview_rect& r, std::int32_t x, std::int32_t y) {
  return x >= r.x_px && x < r.x_px + r.width_px && y >= r.y_px && y < r.y_px + r.height_px;
}

bool under_label(const io::height_preview& p, std::int32_t x, std::int32_t y) {
  for (const io::preview_rect& r : p.labels)
    if (in_rect(r, x, y)) return true;
  return false;
}

// The picture pixels of cells i0..i1 along one axis of n cells shown on m pixels: the pixels u
// with floor(u n / m) in i0..i1, i.e. ceil(i0 m / n) .. ceil((i1 + 1) m / n) - 1.
std::array<std::int32_t, 2> pixel_span(std::int32_t i0, std::int32_t i1, std::int32_t n, std::int32_t m) {
  auto ceil_div = [](std::int64_t a, std::int64_t b) { return static_cast<std::int32_t>((a + b - 1) / b); };
  return {ceil_div(std::int64_t{i0} * m, n), ceil_div(std::int64_t{i1 + 1} * m, n) - 1};
}

// The picture pixel at the centre of cell (i, j).
std::array<std::int32_t, 2> cell_centre_px(const io::height_preview& p, std::int32_t i, std::int32_t j) {
  const auto u = pixel_span(i, i, W, p.map.width_px), v = pixel_span(j, j, H, p.map.height_px);
  return {p.map.x_px + (u[0] + u[1]) / 2, p.map.y_px + (v[0] + v[1]) / 2};
}

rgb_t viridis(int index) { return io::viridis_table()[static_cast<std::size_t>(index)]; }

std::size_t count_colour(const io::height_preview& p, const io::preview_rect& r, const rgb_t& c) {
  std::size_t n = 0;
  for (std::int32_t y = r.y_px; y < r.y_px + r.height_px; ++y)
    for (std::int32_t x = r.x_px; x < r.x_px + r.width_px; ++x) n += pixel(p, x, y) == c ? 1 : 0;
  return n;
}

}  // namespace

TEST_CASE("height preview: the map's colours, grey invalid cells, true aspect, bounded size") {
  scene s = make_scene();
  io::height_preview p;
  io::height_preview_options opt;
  opt.title = "scan 7 total 12.34 mm3";
  REQUIRE(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 2, opt, p).ok());
  REQUIRE(p.rgb.size() == static_cast<std::size_t>(p.width_px) * static_cast<std::size_t>(p.height_px) * 3);
  CHECK(p.width_px <= 1200);
  // 12 mm wide, 15 mm long: the box's 800 px of height bound it, at the true aspect.
  CHECK(p.map.height_px == 800);
  CHECK(std::abs(p.map.width_px - 800.0 * 12.0 / 15.0) <= 1.0);
  CHECK(p.map.x_px + p.map.width_px <= p.width_px);
  CHECK(p.map.y_px + p.map.height_px <= p.height_px);

  // The auto range: the ground (0) and region B (3000 um) are the map's extremes.
  CHECK(p.z_min_um == 0.0);
  CHECK(p.z_max_um == 3000.0);
  const std::array<std::int32_t, 2> ga = cell_centre_px(p, 5, 55), a = cell_centre_px(p, 30, 17),
                                    b = cell_centre_px(p, 85, 40), inv = cell_centre_px(p, 115, 5);
  CHECK(pixel(p, ga[0], ga[1]) == viridis(0));
  CHECK(pixel(p, a[0], a[1]) == viridis(128));  // 1500 / 3000 * 255 = 127.5, rounded up
  CHECK(pixel(p, b[0], b[1]) == viridis(255));
  CHECK(pixel(p, inv[0], inv[1]) == io::preview_colours::invalid);
  CHECK(io::preview_colour(1500, 0, 3000) == viridis(128));
  // Every pixel of the invalid block is grey.
  const auto iu = pixel_span(invalid_block.i0, invalid_block.i1, W, p.map.width_px);
  const auto iv = pixel_span(invalid_block.j0, invalid_block.j1, H, p.map.height_px);
  std::size_t grey = 0, checked = 0;
  for (std::int32_t v = iv[0]; v <= iv[1]; ++v)
    for (std::int32_t u = iu[0]; u <= iu[1]; ++u) {
      if (under_label(p, p.map.x_px + u, p.map.y_px + v)) continue;
      ++checked;
      grey += pixel(p, p.map.x_px + u, p.map.y_px + v) == io::preview_colours::invalid ? 1 : 0;
    }
  CHECK(checked > 0);
  CHECK(grey == checked);
  // Viridis never is the grey, so a valid cell cannot pass for an invalid one.
  CHECK(std::none_of(io::viridis_table().begin(), io::viridis_table().end(),
                     [](const rgb_t& c) { return c == io::preview_colours::invalid; }));

  // The title's text.
  CHECK(count_colour(p, p.title, io::preview_colours::text) > 50);
}

TEST_CASE("height preview: outlines on the region boundaries, labels beside the regions") {
  scene s = make_scene();
  io::height_preview p;
  REQUIRE(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 2, {}, p).ok());
  for (const rect_cells& r : {region_a, region_b}) {
    const auto u = pixel_span(r.i0, r.i1, W, p.map.width_px), v = pixel_span(r.j0, r.j1, H, p.map.height_px);
    std::size_t border = 0, border_red = 0, inside_red = 0, outside_red = 0;
    for (std::int32_t y = v[0] - 1; y <= v[1] + 1; ++y)
      for (std::int32_t x = u[0] - 1; x <= u[1] + 1; ++x) {
        const std::int32_t px = p.map.x_px + x, py = p.map.y_px + y;
        if (under_label(p, px, py)) continue;
        const bool red = pixel(p, px, py) == io::preview_colours::outline;
        const bool inside = x >= u[0] && x <= u[1] && y >= v[0] && y <= v[1];
        const bool on_border = inside && (x == u[0] || x == u[1] || y == v[0] || y == v[1]);
        if (on_border) ++border, border_red += red ? 1 : 0;
        else if (inside) inside_red += red ? 1 : 0;
        else outside_red += red ? 1 : 0;
      }
    CHECK(border > 100);
    CHECK(border_red == border);
    CHECK(inside_red == 0);
    CHECK(outside_red == 0);
  }
  // No outline away from the regions: the red pixels of the map are exactly the two borders.
  std::size_t red = 0;
  for (std::int32_t y = 0; y < p.map.height_px; ++y)
    for (std::int32_t x = 0; x < p.map.width_px; ++x)
      red += pixel(p, p.map.x_px + x, p.map.y_px + y) == io::preview_colours::outline ? 1 : 0;
  std::size_t borders = 0;
  for (const rect_cells& r : {region_a, region_b}) {
    const auto u = pixel_span(r.i0, r.i1, W, p.map.width_px), v = pixel_span(r.j0, r.j1, H, p.map.height_px);
    borders += static_cast<std::size_t>(2 * (u[1] - u[0] + 1) + 2 * (v[1] - v[0] - 1));
  }
  CHECK(red <= borders);
  CHECK(red + 200 >= borders);  // only what the label boxes hide is missing

  // The labels: a box with text beside each region, not over it, not over each other.
  REQUIRE(p.labels.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    const rect_cells r = k == 0 ? region_a : region_b;
    const auto u = pixel_span(r.i0, r.i1, W, p.map.width_px), v = pixel_span(r.j0, r.j1, H, p.map.height_px);
    const io::preview_rect region_px{p.map.x_px + u[0], p.map.y_px + v[0], u[1] - u[0] + 1, v[1] - v[0] + 1};
    const io::preview_rect& l = p.labels[k];
    CHECK(l.width_px > 0);
    CHECK(count_colour(p, l, io::preview_colours::text) > 100);
    CHECK(count_colour(p, l, io::preview_colours::label_box) > 100);
    const bool apart = l.x_px >= region_px.x_px + region_px.width_px || l.x_px + l.width_px <= region_px.x_px ||
                       l.y_px >= region_px.y_px + region_px.height_px || l.y_px + l.height_px <= region_px.y_px;
    CHECK(apart);
    // Beside it: within 10 px of the region's box.
    const std::int32_t gap_x = std::max({0, l.x_px - (region_px.x_px + region_px.width_px), region_px.x_px - (l.x_px + l.width_px)});
    const std::int32_t gap_y = std::max({0, l.y_px - (region_px.y_px + region_px.height_px), region_px.y_px - (l.y_px + l.height_px)});
    CHECK(std::max(gap_x, gap_y) <= 10);
  }
  const io::preview_rect &l0 = p.labels[0], &l1 = p.labels[1];
  CHECK((l0.x_px >= l1.x_px + l1.width_px || l1.x_px >= l0.x_px + l0.width_px || l0.y_px >= l1.y_px + l1.height_px ||
         l1.y_px >= l0.y_px + l0.height_px));
}

TEST_CASE("height preview: the colour bar spans the range, ticks in mm, a scale bar in mm") {
  scene s = make_scene();
  io::height_preview p;
  REQUIRE(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 2, {}, p).ok());
  const std::int32_t bx = p.bar.x_px + p.bar.width_px / 2;
  CHECK(p.bar.x_px >= p.map.x_px + p.map.width_px);
  CHECK(pixel(p, bx, p.bar.y_px) == viridis(255));                     // z_max: region B's height
  CHECK(pixel(p, bx, p.bar.y_px + p.bar.height_px - 1) == viridis(0));  // z_min: the ground
  CHECK(pixel(p, bx, p.bar.y_px + p.bar.height_px / 2) != viridis(0));
  // Ticks at 1 mm steps from 0 to 3 mm, each with text to the right of the bar.
  REQUIRE(p.ticks_mm.size() == 4);
  for (std::size_t k = 0; k < 4; ++k) CHECK(p.ticks_mm[k] == doctest::Approx(static_cast<double>(k)));
  const io::preview_rect tick_text{p.bar.x_px + p.bar.width_px + 8, p.bar.y_px - 7, 80, p.bar.height_px + 14};
  CHECK(count_colour(p, tick_text, io::preview_colours::text) > 200);
  // The scale bar: 2 mm (a quarter of 12 mm, rounded down to 1-2-5) at the map's scale.
  CHECK(p.scale_bar_mm == doctest::Approx(2.0));
  const double px_per_mm = p.map.width_px / 12.0;
  CHECK(std::abs(p.scale_bar.width_px - 2.0 * px_per_mm) <= 1.0);
  CHECK(p.scale_bar.y_px > p.map.y_px + p.map.height_px);
  CHECK(count_colour(p, p.scale_bar, io::preview_colours::text) ==
        static_cast<std::size_t>(p.scale_bar.width_px * p.scale_bar.height_px));
  const io::preview_rect scale_text{p.scale_bar.x_px + p.scale_bar.width_px + 4, p.scale_bar.y_px - 10, 80, 24};
  CHECK(count_colour(p, scale_text, io::preview_colours::text) > 30);
}

TEST_CASE("height preview: the range is robust to spikes, or given; a given range clamps") {
  scene s = make_scene();
  for (std::int32_t k = 0; k < 10; ++k) s.map.heights_um[static_cast<std::size_t>(55 * W + 2 * k)] = 50000;
  io::height_preview p;
  REQUIRE(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 2, {}, p).ok());
  CHECK(p.z_max_um == 3000.0);  // 10 spikes of 7100 cells stay beyond the 99.5 % quantile
  io::height_preview_options opt;
  opt.auto_range = false;
  opt.z_min_um = -1000;
  opt.z_max_um = 2000;
  REQUIRE(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 2, opt, p).ok());
  CHECK(p.z_min_um == -1000.0);
  CHECK(p.z_max_um == 2000.0);
  const auto g = cell_centre_px(p, 5, 45), a = cell_centre_px(p, 30, 17), b = cell_centre_px(p, 85, 40);
  CHECK(pixel(p, g[0], g[1]) == viridis(85));  // 1000 / 3000 * 255
  CHECK(pixel(p, a[0], a[1]) == viridis(213));  // 2500 / 3000 * 255 = 212.5
  CHECK(pixel(p, b[0], b[1]) == viridis(255));  // clamped
  // Ticks -1, 0, 1, 2 mm.
  REQUIRE(p.ticks_mm.size() == 4);
  CHECK(p.ticks_mm.front() == doctest::Approx(-1.0));
  CHECK(p.ticks_mm.back() == doctest::Approx(2.0));
}

TEST_CASE("height preview: many regions: the legend stays within the bounds, the rest counted") {
  // 200 regions of 2 x 2 cells on a 100 x 80 map: a legend of at most 12 rows and "+N more".
  io::depth_map_data m;
  m.width_cells = 100;
  m.height_cells = 80;
  m.heights_um.assign(8000, 0);
  std::vector<std::int32_t> labels(8000, 0);
  std::vector<io::preview_region> regions;
  for (std::int32_t r = 0; r < 10; ++r)
    for (std::int32_t q = 0; q < 20; ++q) {
      regions.push_back({0.001 * static_cast<double>(regions.size()), 0.5});
      for (std::int32_t dj = 0; dj < 2; ++dj)
        for (std::int32_t di = 0; di < 2; ++di) {
          const std::size_t c = static_cast<std::size_t>((4 + 7 * r + dj) * 100 + 2 + 5 * q + di);
          m.heights_um[c] = 500;
          labels[c] = static_cast<std::int32_t>(regions.size());
        }
    }
  io::height_preview p;
  REQUIRE(io::render_height_preview(m.view(), labels.data(), regions.data(), regions.size(), {}, p).ok());
  CHECK(p.width_px <= 1200);
  CHECK(p.legend.height_px == 12 * (7 * 2 + 2 * 2));
  CHECK(p.legend.x_px + p.legend.width_px <= p.width_px);
  CHECK(p.legend.y_px + p.legend.height_px <= p.height_px);
  CHECK(count_colour(p, p.legend, io::preview_colours::text) > 1000);
  // Every region has a label box inside the picture.
  for (const io::preview_rect& l : p.labels) {
    CHECK(l.width_px > 0);
    CHECK((l.x_px >= 0 && l.y_px >= 0 && l.x_px + l.width_px <= p.width_px && l.y_px + l.height_px <= p.height_px));
  }
}

TEST_CASE("height preview: bad input is refused") {
  scene s = make_scene();
  io::height_preview p;
  io::height_preview_options opt;
  CHECK(io::render_height_preview(depth_map{}, nullptr, nullptr, 0, opt, p) == status::invalid_argument);
  CHECK(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 1, opt, p) == status::invalid_argument);
  opt.auto_range = false;
  opt.z_min_um = opt.z_max_um = 5;
  CHECK(io::render_height_preview(s.map.view(), nullptr, nullptr, 0, opt, p) == status::invalid_argument);
  opt = {};
  opt.max_width_px = 100;
  CHECK(io::render_height_preview(s.map.view(), nullptr, nullptr, 0, opt, p) == status::invalid_argument);
  // A map without a valid cell still gives a picture (all grey).
  io::depth_map_data empty = s.map;
  std::fill(empty.heights_um.begin(), empty.heights_um.end(), depth_invalid_um);
  REQUIRE(io::render_height_preview(empty.view(), nullptr, nullptr, 0, {}, p).ok());
  const auto c = cell_centre_px(p, 60, 30);
  CHECK(pixel(p, c[0], c[1]) == io::preview_colours::invalid);
}

TEST_CASE("height preview: a tilted raw map is shown levelled (the analysis' map and labels)") {
  // The ground a plane tilted by 0.02 along X and 0.01 along Y over 1 mm; the regions stand
  // on it (vertical offsets), as a scan sees a part on a sloped conveyor.
  scene s = make_scene();
  io::depth_map_data raw = s.map;
  for (std::int32_t j = 0; j < H; ++j)
    for (std::int32_t i = 0; i < W; ++i) {
      std::int32_t& z = raw.heights_um[static_cast<std::size_t>(j * W + i)];
      if (z != depth_invalid_um) z += 1000 + static_cast<std::int32_t>(std::lround(0.02 * i * DX + 0.01 * j * DY));
    }
  io::height_preview before;
  REQUIRE(io::render_height_preview(raw.view(), nullptr, nullptr, 0, {}, before).ok());
  const auto left = cell_centre_px(before, 2, 30), right = cell_centre_px(before, 117, 30);
  CHECK(pixel(before, left[0], left[1]) != pixel(before, right[0], right[1]));  // the raw map's slope shows

  io::volume_report rep;
  io::volume_maps maps;
  REQUIRE(io::analyse_depth_map(raw.view(), io::volume_options{}, rep, &maps).ok());
  REQUIRE(rep.regions.size() == 2);
  REQUIRE(maps.labels.size() == static_cast<std::size_t>(W * H));
  // The labels are the regions drawn (the segmenter's order: A first, top row first).
  for (std::int32_t j = 0; j < H; ++j)
    for (std::int32_t i = 0; i < W; ++i) {
      const std::int32_t want = region_a.has(i, j) ? 1 : region_b.has(i, j) ? 2 : 0;
      REQUIRE(maps.labels[static_cast<std::size_t>(j * W + i)] == want);
    }
  std::vector<io::preview_region> regions;
  for (const scan_region& r : rep.regions) regions.push_back({r.volume_with_rim_mm3, r.measure.max_height_mm});
  CHECK(regions[1].max_height_mm == doctest::Approx(3.0).epsilon(0.01));
  io::height_preview p;
  REQUIRE(io::render_height_preview(maps.levelled.view(), maps.labels.data(), regions.data(), regions.size(), {}, p).ok());
  const auto l = cell_centre_px(p, 2, 30), r = cell_centre_px(p, 117, 30), t = cell_centre_px(p, 60, 2),
             bt = cell_centre_px(p, 60, 57);
  // The ground is one colour at both ends (the levelling is applied), the lowest of the range.
  CHECK(pixel(p, l[0], l[1]) == pixel(p, r[0], r[1]));
  CHECK(pixel(p, t[0], t[1]) == pixel(p, bt[0], bt[1]));
  CHECK(std::abs(p.z_min_um) <= 2.0);
  CHECK(std::abs(p.z_max_um - 3000.0) <= 2.0);
  const auto b = cell_centre_px(p, 85, 40);
  CHECK(pixel(p, b[0], b[1]) == viridis(255));
}

TEST_CASE("height preview: the PNG holds the picture, compressed") {
  scene s = make_scene();
  io::height_preview p;
  REQUIRE(io::render_height_preview(s.map.view(), s.labels.data(), s.regions.data(), 2, {}, p).ok());
  std::vector<std::uint8_t> png;
  REQUIRE(io::encode_preview_png(p, png).ok());
  const preview_test::png_image img = preview_test::read_png(std::string(png.begin(), png.end()));
  REQUIRE(img.error.empty());
  CHECK(img.width_px == p.width_px);
  CHECK(img.height_px == p.height_px);
  CHECK(img.rgb == p.rgb);
#if defined(RIDGELINE_TEST_HAS_ZLIB)
  CHECK(png.size() * 20 < p.rgb.size());  // flat colours: more than 20x smaller than the pixels
#endif
  io::height_preview none;
  std::vector<std::uint8_t> out;
  CHECK_FALSE(io::encode_preview_png(none, out).ok());
  CHECK_FALSE(io::write_preview_png_file("/nonexistent-dir/x/preview.png", p).ok());
}
