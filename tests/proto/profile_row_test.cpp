// Z-only profiles (proto/profile_row.hpp, docs/protocol.md 9a): the resampler is the depth map
// builder's own resampling, and at any pitch an independent computation's; a map built from
// Z-only rows on the map's own grid sent over the wire is the map built from the points
// themselves, cell for cell; at another pitch the map from the samples keeps every gap the
// points' map leaves; malformed Z-only packets are refused by status.
#include <doctest/doctest.h>

#include <cstddef>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/profile_row.hpp"
#include "ridgeline/proto/scan_map.hpp"

namespace ridgeline_test_profile_row {

using namespace ridgeline;
using namespace ridgeline::proto;
using bytes = std::vector<std::uint8_t>;

// The one frame in the bytes, through the streaming decoder: its payload.
bytes payload_of(const std::uint8_t* wire, std::size_t size) {
  auto d = std::make_unique<frame_decoder<max_payload_bytes + frame_overhead_bytes>>();
  bytes out;
  int frames = 0;
  d->feed(wire, size, [&](const frame_view& f) {
    ++frames;
    REQUIRE(f.type == message_type::profile);
    out.assign(f.payload, f.payload + f.payload_bytes);
  });
  REQUIRE(frames == 1);
  return out;
}

// A random profile over roughly [-15000, 15000] um: mostly increasing X with jitter (so some
// points come out of order), invalid points, points outside the Z window and outside the map,
// and holes of random widths (some wider than the gap limit).
std::vector<profile_point_um> random_profile(std::mt19937& rng, std::int32_t k) {
  std::uniform_int_distribution<std::int32_t> jitter(-60, 60), pick(0, 39), step(40, 260), z(-800, 4000);
  std::vector<profile_point_um> pts;
  std::int32_t x = -16500 + jitter(rng) * 10;
  for (int i = 0; i < 400 && x < 16500; ++i) {
    const int p = pick(rng);
    if (p == 0) x += 900 + 20 * jitter(rng);  // a hole
    x += step(rng);
    std::int32_t zz = 1500 + (x / 37) % 900 - 13 * k + jitter(rng) * 5;
    if (p == 1) zz = depth_invalid_um;
    if (p == 2) zz = z(rng) * 4;  // some beyond the Z window
    pts.push_back({x + (p == 3 ? -400 : 0), zz});  // p == 3: out of order
  }
  return pts;
}

TEST_CASE("resample_profile_row: the row depth_map_builder adds for one profile") {
  std::mt19937 rng(7);
  depth_builder_config cfg;
  cfg.max_gap_um = 450;
  cfg.z_min_um = -1000;
  cfg.z_max_um = 3000;
  constexpr std::int32_t w = 230;
  std::vector<std::int32_t> cells(w), row(w + 3, 77);
  auto b = std::make_unique<depth_map_builder<256>>();
  std::size_t valid = 0, interpolated = 0;
  for (std::int32_t k = 0; k < 150; ++k) {
    const std::int32_t dx = 100 + (k % 3) * 70;  // 100, 170, 240 um: points per cell from ~0.5 to ~2
    const depth_map map = *depth_map::create(cells.data(), w, 1, w, dx, 200, -12000 - k * 7, 0);
    const std::vector<profile_point_um> pts = random_profile(rng, k);
    REQUIRE(b->begin(map, cfg) == status::ok);
    REQUIRE(b->push_profile_um(0, pts.data(), pts.size()).has_value());
    REQUIRE(b->finish() == status::ok);
    REQUIRE(resample_profile_row(pts.data(), pts.size(), row_grid_of(map), cfg, row.data(), row.size()) == status::ok);
    std::size_t differ = 0;
    for (std::int32_t i = 0; i < w; ++i) {
      if (map.at(i, 0) != row[static_cast<std::size_t>(i)]) ++differ;
      if (row[static_cast<std::size_t>(i)] != depth_invalid_um) ++valid;
    }
    CHECK(differ == 0);
    CHECK(row[w] == 77);  // nothing beyond the grid's width
    interpolated += b->stats().cells_interpolated_x;
  }
  CHECK(valid > 150 * w / 2);  // real rows, not empty ones
  CHECK(interpolated > 1000);  // the interpolation pass is exercised
  // Its errors.
  const row_grid g{0, 100, w};
  CHECK(resample_profile_row(nullptr, 1, g, cfg, row.data(), row.size()) == status::invalid_argument);
  CHECK(resample_profile_row(nullptr, 0, row_grid{0, 0, w}, cfg, row.data(), row.size()) == status::invalid_argument);
  CHECK(resample_profile_row(nullptr, 0, row_grid{0, 10, -1}, cfg, row.data(), row.size()) == status::invalid_argument);
  row.assign(w, 5);
  CHECK(resample_profile_row(nullptr, 0, g, cfg, row.data(), w - 1) == status::too_large);
  CHECK(row[0] == 5);
}

// The samples of `pts` on `g` computed directly from resample_profile_row's contract, in
// doubles, cell by cell: the kept points (usable Z, X not below the previous kept one), each
// sample the rounded mean of the kept points nearest to it, else the interpolation between the
// consecutive kept points at most max_gap_um apart whose X lie strictly around its centre.
std::vector<std::int32_t> reference_samples(const std::vector<profile_point_um>& pts, const row_grid& g,
                                            const depth_builder_config& cfg) {
  std::vector<profile_point_um> kept;
  for (const profile_point_um& p : pts) {
    if (p.z_um == depth_invalid_um || p.z_um < cfg.z_min_um || p.z_um > cfg.z_max_um) continue;
    if (!kept.empty() && p.x_um < kept.back().x_um) continue;
    kept.push_back(p);
  }
  std::vector<std::int32_t> out(static_cast<std::size_t>(g.width_cells), depth_invalid_um);
  for (std::int32_t i = 0; i < g.width_cells; ++i) {
    const double c = static_cast<double>(g.x0_um) + static_cast<double>(i) * g.cell_x_um;
    double sum = 0.0;
    int count = 0;
    for (const profile_point_um& p : kept)
      if (std::lround((p.x_um - static_cast<double>(g.x0_um)) / g.cell_x_um) == i) {
        sum += p.z_um;
        ++count;
      }
    if (count > 0) {
      out[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(std::lround(sum / count));
      continue;
    }
    for (std::size_t k = 1; k < kept.size(); ++k) {
      const profile_point_um a = kept[k - 1], b = kept[k];
      if (!(a.x_um < c && c < b.x_um) || b.x_um - a.x_um > cfg.max_gap_um) continue;
      out[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(
          a.z_um + std::lround(static_cast<double>(b.z_um - a.z_um) * (c - a.x_um) / (b.x_um - a.x_um)));
      break;
    }
  }
  return out;
}

TEST_CASE("resample_profile_row at any pitch: an independent computation of its contract, on random profiles") {
  std::mt19937 rng(11);
  std::uniform_int_distribution<std::int32_t> pitch(1, 700), origin(-17000, -9000), gap(0, 1500), width(1, 400);
  std::size_t valid = 0, interpolated = 0;
  for (int k = 0; k < 120; ++k) {
    const row_grid g{origin(rng), k % 10 == 0 ? 100 : pitch(rng), width(rng)};
    depth_builder_config cfg;
    cfg.max_gap_um = gap(rng);
    cfg.z_min_um = -1000;
    cfg.z_max_um = 3000;
    const std::vector<profile_point_um> pts = random_profile(rng, k);
    std::vector<std::int32_t> row(static_cast<std::size_t>(g.width_cells) + 1, 77);
    REQUIRE(resample_profile_row(pts.data(), pts.size(), g, cfg, row.data(), row.size()) == status::ok);
    CHECK(row.back() == 77);
    row.pop_back();
    const std::vector<std::int32_t> want = reference_samples(pts, g, cfg);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (row[i] != want[i]) ++differ;
      if (row[i] != depth_invalid_um) ++valid;
    }
    CHECK_MESSAGE(differ == 0, "pitch " << g.cell_x_um << " um, max gap " << cfg.max_gap_um);
    // The interpolated share: samples no point is nearest to.
    for (std::size_t i = 0; i < row.size(); ++i) {
      bool binned = false;
      for (const profile_point_um& p : pts)
        binned = binned || std::lround((p.x_um - static_cast<double>(g.x0_um)) / g.cell_x_um) == static_cast<long>(i);
      if (!binned && row[i] != depth_invalid_um) ++interpolated;
    }
  }
  CHECK(valid > 5000);
  CHECK(interpolated > 500);
}

// Z-only samples at pitch `pitch_um` over a map of 100 um cells, through the wire: the map a
// receiver builds from them (z_map_config) leaves empty every cell the points' own map leaves
// empty across a gap wider than the gap rule and two pitches, except within half a pitch and
// half a cell of its ends; the samples inside such a gap arrive invalid.
void check_gaps_at_pitch(std::int32_t pitch_um, std::int32_t max_gap_um, std::uint32_t seed) {
  std::mt19937 rng(seed);
  depth_builder_config cfg;
  cfg.max_gap_um = max_gap_um;
  cfg.max_gap_rows = 0;  // X only: no filling along Y
  cfg.z_min_um = -1000;
  cfg.z_max_um = 3000;
  cfg.trigger_pitch_um_q16 = 200 * 65536;
  constexpr std::int32_t w = 300, h = 40, dx = 100;
  std::vector<std::int32_t> a_cells(w * h), z_cells(w * h);
  const depth_map a = *depth_map::create(a_cells.data(), w, h, w, dx, 200, -15000, 0);
  const depth_map zm = *depth_map::create(z_cells.data(), w, h, w, dx, 200, -15000, 0);
  const row_grid g = z_grid_over(zm, pitch_um);
  CHECK(g.x0_um == zm.x0_um());
  CHECK(static_cast<std::int64_t>(g.width_cells - 1) * pitch_um >= static_cast<std::int64_t>(w - 1) * dx);
  CHECK(static_cast<std::int64_t>(g.width_cells - 2) * pitch_um < static_cast<std::int64_t>(w - 1) * dx);
  auto ab = std::make_unique<depth_map_builder<512>>();
  auto zb = std::make_unique<depth_map_builder<512>>();
  REQUIRE(ab->begin(a, cfg) == status::ok);
  REQUIRE(zb->begin(zm, z_map_config(cfg, g)) == status::ok);
  const std::size_t gw = static_cast<std::size_t>(g.width_cells);
  std::vector<std::int32_t> samples(gw);
  std::vector<profile_point> scratch(gw), decoded(gw);
  std::vector<profile_point_um> sent(gw), read(gw);
  bytes wire(max_encoded_frame_bytes(profile_payload_bytes(gw, false)));
  std::size_t gaps = 0, gap_cells = 0, kept_empty = 0, invalid_inside = 0, samples_inside = 0;
  std::vector<std::vector<std::pair<std::int32_t, std::int32_t>>> wide_of(h);
  for (std::int32_t k = 0; k < h; ++k) {
    const std::vector<profile_point_um> pts = random_profile(rng, k);
    REQUIRE(ab->push_profile_trigger(k, pts.data(), pts.size()).has_value());
    REQUIRE(resample_profile_row(pts.data(), pts.size(), g, cfg, samples.data(), samples.size()) == status::ok);
    profile_header hd;
    hd.sequence = static_cast<std::uint32_t>(k);
    std::size_t sent_count = 0;
    const result<std::size_t> n = encode_profile_row(hd, samples.data(), g, scratch.data(), scratch.size(), wire.data(),
                                                     wire.size(), sent.data(), &sent_count);
    REQUIRE(n.has_value());
    const bytes p = payload_of(wire.data(), *n);
    const result<profile_header> got = decode_profile(p.data(), p.size(), decoded.data(), decoded.size());
    REQUIRE(got.has_value());
    CHECK(!got->has_x());
    CHECK(got->x_scale_nm == static_cast<std::uint32_t>(pitch_um) * 1000);
    REQUIRE(got->point_count == sent_count);
    REQUIRE(profile_points_um(*got, decoded.data(), read.data(), read.size()) == status::ok);
    for (std::size_t i = 0; i < sent_count; ++i) {
      CHECK(read[i].x_um == sent[i].x_um);
      CHECK(read[i].z_um == sent[i].z_um);
    }
    REQUIRE(zb->push_profile_trigger(k, read.data(), sent_count).has_value());
    // The wide gaps between consecutive kept points, and the samples inside them as received.
    bool have = false;
    profile_point_um prev{};
    for (const profile_point_um& q : pts) {
      if (q.z_um == depth_invalid_um || q.z_um < cfg.z_min_um || q.z_um > cfg.z_max_um) continue;
      if (have && q.x_um < prev.x_um) continue;
      if (have && q.x_um - prev.x_um > std::max(max_gap_um, 2 * pitch_um)) {
        wide_of[static_cast<std::size_t>(k)].push_back({prev.x_um, q.x_um});
        for (std::size_t i = 0; i < sent_count; ++i) {
          if (2 * (read[i].x_um - prev.x_um) <= pitch_um || 2 * (q.x_um - read[i].x_um) <= pitch_um) continue;
          ++samples_inside;
          if (read[i].z_um == depth_invalid_um) ++invalid_inside;
        }
      }
      prev = q;
      have = true;
    }
  }
  REQUIRE(ab->finish() == status::ok);
  REQUIRE(zb->finish() == status::ok);
  const std::int32_t margin2 = pitch_um + dx;  // twice the margin at each end
  for (std::int32_t j = 0; j < h; ++j)
    for (const auto& ab_x : wide_of[static_cast<std::size_t>(j)]) {
      ++gaps;
      for (std::int32_t i = 0; i < w; ++i) {
        const std::int32_t c = a.cell_x_um(i);
        if (2 * (c - ab_x.first) <= margin2 || 2 * (ab_x.second - c) <= margin2) continue;
        ++gap_cells;
        CHECK(a.at(i, j) == depth_invalid_um);
        if (zm.at(i, j) == depth_invalid_um) ++kept_empty;
      }
    }
  CHECK(gaps > 10);
  CHECK(gap_cells > 50);
  CHECK(kept_empty == gap_cells);
  CHECK(invalid_inside == samples_inside);
  std::size_t validity = 0, valid = 0;
  for (std::int32_t j = 0; j < h; ++j)
    for (std::int32_t i = 0; i < w; ++i) {
      if (a.at(i, j) != depth_invalid_um) ++valid;
      if ((a.at(i, j) == depth_invalid_um) != (zm.at(i, j) == depth_invalid_um)) ++validity;
    }
  MESSAGE("pitch " << pitch_um << " um, gap rule " << max_gap_um << " um: " << gaps << " wide gaps, " << gap_cells
                   << " cells inside them all empty from the samples; " << validity << " of " << valid
                   << " valid cells differ in holding a height between the two maps");
  CHECK(valid > static_cast<std::size_t>(w * h) / 3);
}

TEST_CASE("Z-only samples at another pitch than the map's cells keep the gaps the points' map leaves") {
  SUBCASE("pitch 165 um, gap rule 450 um") { check_gaps_at_pitch(165, 450, 21); }
  SUBCASE("pitch 73 um, gap rule 300 um") { check_gaps_at_pitch(73, 300, 22); }
  SUBCASE("pitch 260 um, gap rule 200 um") { check_gaps_at_pitch(260, 200, 23); }
}

// A scan of `frames` random profiles placed by index with a pitch that puts several profiles in
// some rows and skips others (averaging, Y filling): built from the points, and from Z-only
// rows that went over the wire; the two maps, cell for cell.
void check_scan(std::int32_t dx, std::int64_t pitch_q16, std::uint32_t seed) {
  std::mt19937 rng(seed);
  depth_builder_config cfg;
  cfg.max_gap_um = 600;
  cfg.max_gap_rows = 2;
  cfg.z_min_um = -1000;
  cfg.z_max_um = 3000;
  cfg.trigger_pitch_um_q16 = pitch_q16;
  constexpr std::int32_t w = 180, h = 60;
  std::vector<std::int32_t> a_cells(w * h), b_cells(w * h), row(w), back(w);
  const depth_map a = *depth_map::create(a_cells.data(), w, h, w, dx, 200, -14000, 0);
  const depth_map bm = *depth_map::create(b_cells.data(), w, h, w, dx, 200, -14000, 0);
  auto ab = std::make_unique<depth_map_builder<256>>();
  auto bb = std::make_unique<depth_map_builder<256>>();
  REQUIRE(ab->begin(a, cfg) == status::ok);
  REQUIRE(bb->begin(bm, z_map_config(cfg, row_grid_of(bm))) == status::ok);
  std::vector<profile_point> scratch(w), decoded(w);
  std::vector<profile_point_um> sent(w), read(w);
  bytes wire(max_encoded_frame_bytes(profile_payload_bytes(w, false)));
  std::size_t z_bytes = 0, xz_bytes = 0;
  for (std::int32_t k = 0; k < 75; ++k) {
    const std::vector<profile_point_um> pts = random_profile(rng, k);
    REQUIRE(ab->push_profile_trigger(k, pts.data(), pts.size()).has_value());
    // The sensor: the row, its frame, the points as sent.
    REQUIRE(resample_profile_row(pts.data(), pts.size(), row_grid_of(bm), cfg, row.data(), row.size()) == status::ok);
    profile_header hd;
    hd.sequence = 100 + static_cast<std::uint32_t>(k);
    hd.flags = k == 0 ? profile_flags::scan_start : 0;
    std::size_t sent_count = 99999;
    const result<std::size_t> n = encode_profile_row(hd, row.data(), row_grid_of(bm), scratch.data(), scratch.size(),
                                                     wire.data(), wire.size(), sent.data(), &sent_count);
    REQUIRE(n.has_value());
    z_bytes += *n;
    // The receiver: only the bytes, through the decoder every version-1 receiver has.
    const bytes p = payload_of(wire.data(), *n);
    const result<profile_header> got = decode_profile(p.data(), p.size(), decoded.data(), decoded.size());
    REQUIRE(got.has_value());
    CHECK(!got->has_x());
    CHECK(got->sequence == hd.sequence);
    CHECK(got->flags == hd.flags);
    REQUIRE(got->point_count == sent_count);
    REQUIRE(profile_points_um(*got, decoded.data(), read.data(), read.size()) == status::ok);
    for (std::size_t i = 0; i < sent_count; ++i) {
      CHECK(read[i].x_um == sent[i].x_um);
      CHECK(read[i].z_um == sent[i].z_um);
    }
    // The points as sent are the row's cells, exactly (the span is far below 65530 um).
    REQUIRE(decode_profile_row(*got, decoded.data(), row_grid_of(bm), back.data(), back.size()) == status::ok);
    CHECK(back == row);
    REQUIRE(bb->push_profile_trigger(k, read.data(), sent_count).has_value());
    // The same profile with X, for the byte count.
    std::vector<profile_point> xs(pts.size());
    bytes xw(max_encoded_frame_bytes(profile_payload_bytes(pts.size(), true)));
    const result<std::size_t> xn =
        encode_profile_um(hd, pts.data(), pts.size(), depth_invalid_um, xs.data(), xs.size(), xw.data(), xw.size());
    REQUIRE(xn.has_value());
    xz_bytes += *xn;
  }
  REQUIRE(ab->finish() == status::ok);
  REQUIRE(bb->finish() == status::ok);
  std::size_t valid = 0, differ = 0;
  for (std::int32_t j = 0; j < h; ++j)
    for (std::int32_t i = 0; i < w; ++i) {
      if (a.at(i, j) != depth_invalid_um) ++valid;
      if (a.at(i, j) != bm.at(i, j)) ++differ;
    }
  CHECK(differ == 0);
  CHECK(valid > static_cast<std::size_t>(w * h) / 3);
  CHECK(ab->stats().profiles_averaged == bb->stats().profiles_averaged);
  CHECK(ab->stats().cells_filled_y == bb->stats().cells_filled_y);
  CHECK(bb->stats().cells_interpolated_x == 0);  // the rows came interpolated; on the map's grid, nothing between
  MESSAGE("dx " << dx << " um: " << z_bytes / 75 << " bytes per Z-only profile, " << xz_bytes / 75 << " with X");
  CHECK(z_bytes < xz_bytes);
}

TEST_CASE("Z-only rows over the wire rebuild the map built from the points, cell for cell") {
  SUBCASE("one profile per row, cells of 170 um") { check_scan(170, 200 * 65536, 3); }
  SUBCASE("profiles averaged in rows and rows skipped and filled, cells of 230 um") {
    check_scan(230, 270 * 65536 + 4321, 4);  // 1.35 rows per profile: pairs share rows, rows are skipped
  }
  SUBCASE("cells of 100 um, several points per cell and holes") { check_scan(100, 150 * 65536, 5); }
}

TEST_CASE("encode_profile_row: the span of valid cells, invalid cells marked, Z scale and offset") {
  const row_grid g{-5000, 250, 12};
  const std::int32_t I = depth_invalid_um;
  const std::int32_t row[12] = {I, I, 1200, I, -300, 64000, I, I, 700, I, I, I};
  profile_point scratch[12];
  profile_point_um sent[12];
  std::size_t sent_count = 0;
  std::uint8_t wire[128];
  profile_header hd;
  hd.flags = profile_flags::x_present | profile_flags::saturated;  // x_present is cleared
  const result<std::size_t> n = encode_profile_row(hd, row, g, scratch, 12, wire, sizeof wire, sent, &sent_count);
  REQUIRE(n.has_value());
  const bytes p = payload_of(wire, *n);
  CHECK(p.size() == profile_header_bytes + 2 * 7);  // cells 2 .. 8
  profile_point pts[12];
  const result<profile_header> got = decode_profile(p.data(), p.size(), pts, 12);
  REQUIRE(got.has_value());
  CHECK(got->flags == profile_flags::saturated);
  CHECK(got->point_count == 7);
  CHECK(got->x_scale_nm == 250000);
  CHECK(got->x_offset_nm == (-5000 + 2 * 250) * 1000);
  CHECK(got->z_scale_nm == 1000);  // span 64300 um: whole um
  CHECK(!pts[1].valid());
  CHECK(z_nm(*got, pts[3]) == 64000000);
  CHECK(z_nm(*got, pts[0]) == 1200000);
  REQUIRE(sent_count == 7);
  CHECK(sent[0].x_um == -4500);
  CHECK(sent[6].x_um == -4500 + 6 * 250);
  CHECK(sent[2].z_um == -300);
  CHECK(sent[1].z_um == depth_invalid_um);

  // A span beyond 65530 um: a coarser whole-um scale, each cell within half of it.
  const std::int32_t wide[3] = {-40000, 1, 90001};
  const result<std::size_t> wn = encode_profile_row(profile_header{}, wide, row_grid{0, 100, 3}, scratch, 12, wire,
                                                    sizeof wire, sent, &sent_count);
  REQUIRE(wn.has_value());
  const bytes wp = payload_of(wire, *wn);
  const result<profile_header> wg = decode_profile(wp.data(), wp.size(), pts, 12);
  REQUIRE(wg.has_value());
  CHECK(wg->z_scale_nm == 2000);
  for (int i = 0; i < 3; ++i) {
    CHECK(z_nm(*wg, pts[i]) / 1000 - wide[i] <= 1);
    CHECK(wide[i] - z_nm(*wg, pts[i]) / 1000 <= 1);
    CHECK(sent[i].z_um == z_nm(*wg, pts[i]) / 1000);
  }

  // An empty row: a profile of no points at the grid's origin.
  const std::int32_t empty[4] = {I, I, I, I};
  const result<std::size_t> en = encode_profile_row(profile_header{}, empty, row_grid{300, 100, 4}, scratch, 12, wire,
                                                    sizeof wire, sent, &sent_count);
  REQUIRE(en.has_value());
  const bytes ep = payload_of(wire, *en);
  CHECK(ep.size() == profile_header_bytes);
  CHECK(sent_count == 0);
}

TEST_CASE("encode_profile_row: its errors") {
  const std::int32_t row[4] = {10, 20, 30, 40};
  profile_point scratch[4];
  std::uint8_t wire[128];
  CHECK(encode_profile_row(profile_header{}, row, row_grid{0, 100, 4}, scratch, 3, wire, sizeof wire).error() ==
        status::too_large);  // wider than the scratch
  CHECK(encode_profile_row(profile_header{}, nullptr, row_grid{0, 100, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::invalid_argument);
  CHECK(encode_profile_row(profile_header{}, row, row_grid{0, 0, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::invalid_argument);
  // The first cell's X or the cell size beyond what the header holds (+-2147483647 nm, 4294967295 nm).
  CHECK(encode_profile_row(profile_header{}, row, row_grid{2147484, 100, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::too_large);
  CHECK(encode_profile_row(profile_header{}, row, row_grid{-2147484, 100, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::too_large);
  CHECK(encode_profile_row(profile_header{}, row, row_grid{0, 4294968, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::too_large);
  // Heights whose middle lies beyond +-2147 mm of 0: the Z offset does not fit the header.
  const std::int32_t far[4] = {2147484, 2147490, depth_invalid_um, 2147600};
  CHECK(encode_profile_row(profile_header{}, far, row_grid{0, 100, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::too_large);
  const std::int32_t near_edge[4] = {2147000, 2147400, depth_invalid_um, 2147450};
  CHECK(encode_profile_row(profile_header{}, near_edge, row_grid{0, 100, 4}, scratch, 4, wire, sizeof wire).has_value());
  profile_header bad;
  bad.dropped_frames_before = 3;  // without frames_dropped
  CHECK(encode_profile_row(bad, row, row_grid{0, 100, 4}, scratch, 4, wire, sizeof wire).error() ==
        status::invalid_argument);
  std::uint8_t small[40];
  for (std::uint8_t& b : small) b = 0xAA;
  CHECK(encode_profile_row(profile_header{}, row, row_grid{0, 100, 4}, scratch, 4, small, 30).error() ==
        status::buffer_full);
  CHECK(small[30] == 0xAA);
}

TEST_CASE("Z-only packets that are malformed are refused, never misread") {
  const std::int32_t row[6] = {100, depth_invalid_um, 300, 400, 500, 600};
  const row_grid g{1000, 200, 6};
  profile_point scratch[6], pts[8];
  std::uint8_t wire[128];
  const result<std::size_t> n = encode_profile_row(profile_header{}, row, g, scratch, 6, wire, sizeof wire);
  REQUIRE(n.has_value());
  const bytes good = payload_of(wire, *n);
  REQUIRE(good.size() == 48 + 12);
  REQUIRE(decode_profile(good.data(), good.size(), pts, 8).has_value());

  // Truncated: a byte short, only the header, half a header.
  bytes p = good;
  p.pop_back();
  CHECK(decode_profile(p.data(), p.size(), pts, 8).error() == status::truncated);
  CHECK(decode_profile(good.data(), 48, pts, 8).error() == status::truncated);
  CHECK(decode_profile(good.data(), 20, pts, 8).error() == status::truncated);
  // Bad counts: more points than the payload holds, fewer (trailing bytes), more than the caller holds.
  p = good;
  p[44] = 7;
  CHECK(decode_profile(p.data(), p.size(), pts, 8).error() == status::truncated);
  p[44] = 5;
  CHECK(decode_profile(p.data(), p.size(), pts, 8).error() == status::bad_format);
  CHECK(decode_profile(good.data(), good.size(), pts, 5).error() == status::too_large);
  // Out-of-range scale: a zero Z or X scale, a reserved flag bit.
  p = good;
  p[28] = p[29] = p[30] = p[31] = 0;
  CHECK(decode_profile(p.data(), p.size(), pts, 8).error() == status::bad_format);
  p = good;
  p[36] = p[37] = p[38] = p[39] = 0;
  CHECK(decode_profile(p.data(), p.size(), pts, 8).error() == status::bad_format);
  p = good;
  p[25] = 0x80;
  CHECK(decode_profile(p.data(), p.size(), pts, 8).error() == status::bad_format);

  // On the grid: the decoded profile is refused unless it lies on the grid's cells.
  const result<profile_header> h = decode_profile(good.data(), good.size(), pts, 8);
  REQUIRE(h.has_value());
  std::int32_t out[8];
  for (std::int32_t& v : out) v = 55;
  REQUIRE(decode_profile_row(*h, pts, g, out, 8) == status::ok);
  CHECK(out[0] == 100);
  CHECK(out[1] == depth_invalid_um);
  CHECK(out[5] == 600);
  CHECK(out[6] == 55);
  for (std::int32_t& v : out) v = 55;
  profile_header x = *h;
  x.x_scale_nm = 199999;  // a spacing other than the cell
  CHECK(decode_profile_row(x, pts, g, out, 8) == status::bad_format);
  x = *h;
  x.x_scale_nm = 200000u * 3;
  CHECK(decode_profile_row(x, pts, g, out, 8) == status::bad_format);
  x = *h;
  x.x_offset_nm += 1;  // between two cell centres
  CHECK(decode_profile_row(x, pts, g, out, 8) == status::bad_format);
  x = *h;
  x.x_offset_nm += 200000;  // one cell later: the last point falls off the grid
  CHECK(decode_profile_row(x, pts, g, out, 8) == status::bad_format);
  x = *h;
  x.x_offset_nm -= 200000;  // one cell before column 0
  CHECK(decode_profile_row(x, pts, g, out, 8) == status::bad_format);
  x = *h;
  x.flags |= profile_flags::x_present;  // per-point X: not a row
  CHECK(decode_profile_row(x, pts, g, out, 8) == status::bad_format);
  CHECK(decode_profile_row(*h, pts, g, out, 5) == status::too_large);
  CHECK(decode_profile_row(*h, nullptr, g, out, 8) == status::invalid_argument);
  CHECK(decode_profile_row(*h, pts, row_grid{1000, 0, 6}, out, 8) == status::invalid_argument);
  CHECK(out[0] == 55);  // nothing written by a refusal
  // A huge Z scale saturates to the int32 range, never to the empty cell's value.
  x = *h;
  x.z_scale_nm = 0xFFFFFFFFu;
  x.z_offset_nm = 0;
  pts[0].z_counts = -32767;
  REQUIRE(decode_profile_row(x, pts, g, out, 8) == status::ok);
  CHECK(out[0] == INT32_MIN + 1);
}

}  // namespace ridgeline_test_profile_row
