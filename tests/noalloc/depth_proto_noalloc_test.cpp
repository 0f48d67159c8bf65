// The depth map, datum plane, segmentation, region measures and the wire protocol never touch
// the heap: a tilted plane with a box built from profiles, levelled, segmented and measured;
// profiles encoded, fed byte by byte through the streaming decoder and decoded.
#include <doctest/doctest.h>

#include <cstdint>

#include "alloc_guard.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/depth/plane_fit.hpp"
#include "ridgeline/measure/regions.hpp"
#include "ridgeline/measure/segment.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/profile.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/region_encoder.hpp"
#include "ridgeline/proto/scan_map.hpp"

namespace ridgeline_test_depth_proto_noalloc {

using namespace ridgeline;

constexpr std::int32_t width_cells = 64, height_cells = 48;
std::int32_t cells[width_cells * height_cells];
std::uint8_t mask[width_cells * height_cells];
depth_map_builder<width_cells> builder;
depth_segmenter<4096, 1024> segmenter;

TEST_CASE("noalloc: profiles -> depth map -> plane -> segmentation -> volumes on no heap") {
  double volume_mm3 = 0.0, rim_mm3 = 0.0;
  std::size_t regions = 0;
  const auto stats = ridgeline_test::count_allocations([&] {
    const result<depth_map> map = depth_map::create(cells, width_cells, height_cells, width_cells, 100, 100);
    if (!map) return;
    depth_builder_config cfg;
    if (builder.begin(*map, cfg) != status::ok) return;
    profile_point_um profile[width_cells];
    for (std::int64_t row = 0; row < height_cells; ++row) {
      for (std::int32_t i = 0; i < width_cells; ++i) {
        const bool box = i >= 20 && i < 30 && row >= 10 && row < 20;  // 1 mm x 1 mm, 0.5 mm high
        profile[i] = profile_point_um{i * 100, static_cast<std::int32_t>(3 * i + 2 * row) + (box ? 500 : 0)};
      }
      if (!builder.push_profile_trigger(row, profile, width_cells)) return;
    }
    if (builder.finish() != status::ok) return;
    const result<plane_fit_result> pf = fit_datum_plane(*map, whole_map(*map));
    if (!pf || !rectify_to_plane(*map, pf->plane, rectify_height::vertical_offset)) return;
    if (segmenter.segment(*map, 100, segment_config{}) != status::ok) return;
    region_measure out[4];
    const result<std::size_t> n = measure_regions(*map, segmenter, out, 4);
    if (!n || *n != 1) return;
    regions = *n;
    volume_mm3 = out[0].volume_mm3;
    const result<double> rim = region_volume_with_rim_mm3(*map, segmenter.runs(), segmenter.run_count(),
                                                          segmenter.region_blob(0), 3, mask, sizeof mask);
    if (rim) rim_mm3 = *rim;
  });
  CHECK(stats.allocations == 0);
  CHECK(stats.deallocations == 0);
  REQUIRE(regions == 1);
  CHECK(volume_mm3 == doctest::Approx(0.5).epsilon(0.02));  // 100 cells of 0.01 mm2 x 0.5 mm
  CHECK(rim_mm3 == doctest::Approx(0.5).epsilon(0.02));
}

TEST_CASE("noalloc: profile frames encoded, stream-decoded and decoded on no heap") {
  std::uint32_t decoded = 0, mismatches = 0;
  const auto stats = ridgeline_test::count_allocations([&] {
    proto::profile_point points[200];
    for (int i = 0; i < 200; ++i) points[i] = proto::profile_point{static_cast<std::int16_t>(i * 7 - 500), 0};
    static std::uint8_t wire[8192];
    static proto::frame_decoder<2048> decoder;
    proto::profile_point back[200];
    for (std::uint32_t seq = 0; seq < 20; ++seq) {
      proto::profile_header h;
      h.sequence = seq;
      h.point_count = 200;
      const result<std::size_t> n = proto::encode_profile(h, points, 200, wire, sizeof wire);
      if (!n) return;
      for (std::size_t k = 0; k < *n; ++k)
        if (decoder.push(wire[k]) == proto::decode_event::frame) {
          const result<proto::profile_header> d = proto::decode_profile(decoder.frame(), back, 200);
          if (!d || d->sequence != seq) ++mismatches;
          for (int i = 0; i < 200; ++i) mismatches += back[i] == points[i] ? 0u : 1u;
          ++decoded;
        }
    }
  });
  CHECK(stats.allocations == 0);
  CHECK(stats.deallocations == 0);
  CHECK(decoded == 20);
  CHECK(mismatches == 0);
}

depth_map_builder<width_cells> host_builder;
std::int32_t host_cells[width_cells * height_cells];

TEST_CASE("noalloc: profiles in um encoded, the scan-end's rules and the host's rebuild on no heap") {
  std::uint32_t differ = 0, failures = 0;
  const auto stats = ridgeline_test::count_allocations([&] {
    const result<depth_map> map = depth_map::create(cells, width_cells, height_cells, width_cells, 100, 100);
    if (!map) { ++failures; return; }
    depth_builder_config cfg;
    if (builder.begin(*map, cfg) != status::ok) { ++failures; return; }
    proto::scan_end_message e;
    e.frame_count = height_cells;
    proto::set_scan_map_rules(e, *map, cfg, proto::trigger_mode::free_run);
    static std::uint8_t end_wire[256];
    if (!proto::encode_scan_end(e, end_wire, sizeof end_wire)) { ++failures; return; }
    const result<depth_map> host = proto::scan_map_create(e, host_cells, sizeof host_cells / sizeof host_cells[0]);
    if (!host) { ++failures; return; }
    host->fill(depth_invalid_um);
    if (host_builder.begin(*host, proto::scan_map_builder_config(e)) != status::ok) { ++failures; return; }
    static std::uint8_t wire[4096];
    static proto::frame_decoder<2048> decoder;
    proto::profile_point counts[width_cells], back[width_cells];
    profile_point_um profile[width_cells], sent[width_cells], um[width_cells];
    for (std::int64_t row = 0; row < height_cells; ++row) {
      for (std::int32_t i = 0; i < width_cells; ++i)
        profile[i] = profile_point_um{i * 100 + 3, static_cast<std::int32_t>(5 * i - 2 * row)};
      proto::profile_header h;
      h.sequence = static_cast<std::uint32_t>(row);
      const result<std::size_t> n = proto::encode_profile_um(h, profile, width_cells, depth_invalid_um, counts,
                                                             width_cells, wire, sizeof wire, sent);
      if (!n || !builder.push_profile_trigger(row, sent, width_cells)) { ++failures; return; }
      for (std::size_t k = 0; k < *n; ++k)
        if (decoder.push(wire[k]) == proto::decode_event::frame) {
          const result<proto::profile_header> d = proto::decode_profile(decoder.frame(), back, width_cells);
          if (!d || proto::profile_points_um(*d, back, um, width_cells) != status::ok ||
              !proto::push_scan_profile(host_builder, e, *d, um, d->point_count))
            ++failures;
        }
    }
    if (builder.finish() != status::ok || host_builder.finish() != status::ok) { ++failures; return; }
    for (std::int32_t j = 0; j < height_cells; ++j)
      for (std::int32_t i = 0; i < width_cells; ++i) differ += map->at(i, j) == host->at(i, j) ? 0u : 1u;
    region_measure m;
    m.cell_count = 3;
    const proto::region_measurement w = proto::to_region_measurement(0, m, 1.0);
    if (w.volume_um3 != 1000000000) ++failures;
  });
  CHECK(stats.allocations == 0);
  CHECK(stats.deallocations == 0);
  CHECK(failures == 0);
  CHECK(differ == 0);
}

}  // namespace ridgeline_test_depth_proto_noalloc
