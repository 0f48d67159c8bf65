#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "proto_test_support.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/health.hpp"
#include "ridgeline/proto/measurement.hpp"
#include "ridgeline/proto/profile.hpp"
#include "ridgeline/proto/scan_end.hpp"

namespace ridgeline_test_messages {

using namespace ridgeline;
using namespace ridgeline::proto;
using namespace ridgeline_test_proto_support;

// The un-stuffed payload of an encoded frame (via the frame decoder, checked by it).
bytes payload_of(const std::uint8_t* wire_bytes, std::size_t size) {
  static frame_decoder<max_payload_bytes + frame_overhead_bytes> d;
  bytes out;
  std::size_t frames = 0;
  d.feed(wire_bytes, size, [&](const frame_view& f) {
    ++frames;
    out.assign(f.payload, f.payload + f.payload_bytes);
  });
  CHECK(frames == 1);
  return out;
}

profile_header extreme_header(bool with_x, std::uint16_t count) {
  profile_header h;
  h.sequence = std::numeric_limits<std::uint32_t>::max();
  h.timestamp_ns = std::numeric_limits<std::uint64_t>::max();
  h.encoder_count = std::numeric_limits<std::int64_t>::min();
  h.exposure_us = std::numeric_limits<std::uint32_t>::max();
  h.flags = static_cast<std::uint16_t>((with_x ? profile_flags::x_present : 0) | profile_flags::frames_dropped |
                                       profile_flags::saturated | profile_flags::candidates_overflowed);
  h.dropped_frames_before = 0xFFFF;
  h.z_scale_nm = std::numeric_limits<std::uint32_t>::max();
  h.z_offset_nm = std::numeric_limits<std::int32_t>::min();
  h.x_scale_nm = 1;
  h.x_offset_nm = std::numeric_limits<std::int32_t>::max();
  h.point_count = count;
  return h;
}

void check_same(const profile_header& a, const profile_header& b) {
  CHECK(a.sequence == b.sequence);
  CHECK(a.timestamp_ns == b.timestamp_ns);
  CHECK(a.encoder_count == b.encoder_count);
  CHECK(a.exposure_us == b.exposure_us);
  CHECK(a.flags == b.flags);
  CHECK(a.dropped_frames_before == b.dropped_frames_before);
  CHECK(a.z_scale_nm == b.z_scale_nm);
  CHECK(a.z_offset_nm == b.z_offset_nm);
  CHECK(a.x_scale_nm == b.x_scale_nm);
  CHECK(a.x_offset_nm == b.x_offset_nm);
  CHECK(a.point_count == b.point_count);
}

TEST_CASE("profile: round trip with boundary values, with and without x") {
  for (bool with_x : {false, true}) {
    CAPTURE(with_x);
    const std::vector<profile_point> pts{{std::numeric_limits<std::int16_t>::max(), std::numeric_limits<std::int16_t>::min()},
                                         {invalid_point_counts, invalid_point_counts},
                                         {std::numeric_limits<std::int16_t>::min() + 1, 0},
                                         {0, std::numeric_limits<std::int16_t>::max()},
                                         {-1, -1}};
    const profile_header h = extreme_header(with_x, 5);
    const std::size_t payload_size = profile_payload_bytes(5, with_x);
    CHECK(payload_size == 48 + 5 * (with_x ? 4u : 2u));
    std::uint8_t out[256];
    const result<std::size_t> n = encode_profile(h, pts.data(), pts.size(), out, sizeof out);
    REQUIRE(n.has_value());
    const bytes p = payload_of(out, *n);
    REQUIRE(p.size() == payload_size);
    // Offsets of docs/protocol.md, read independently.
    CHECK(le_at(p, 0, 4) == 0xFFFFFFFFu);
    CHECK(le_at(p, 4, 8) == 0xFFFFFFFFFFFFFFFFull);
    CHECK(le_at(p, 12, 8) == 0x8000000000000000ull);
    CHECK(le_at(p, 20, 4) == 0xFFFFFFFFu);
    CHECK(le_at(p, 24, 2) == (with_x ? 0x0Fu : 0x0Eu));
    CHECK(le_at(p, 26, 2) == 0xFFFFu);
    CHECK(le_at(p, 28, 4) == 0xFFFFFFFFu);
    CHECK(le_at(p, 32, 4) == 0x80000000u);
    CHECK(le_at(p, 36, 4) == 1u);
    CHECK(le_at(p, 40, 4) == 0x7FFFFFFFu);
    CHECK(le_at(p, 44, 2) == 5u);
    CHECK(le_at(p, 46, 2) == 0u);
    CHECK(le_at(p, 48, 2) == 0x7FFFu);
    CHECK(le_at(p, with_x ? 52 : 50, 2) == 0x8000u);  // the invalid marker
    if (with_x) CHECK(le_at(p, 50, 2) == 0x8000u);

    profile_point back[5];
    const result<profile_header> d = decode_profile(p.data(), p.size(), back, 5);
    REQUIRE(d.has_value());
    check_same(*d, h);
    for (std::size_t i = 0; i < 5; ++i) {
      CHECK(back[i].z_counts == pts[i].z_counts);
      CHECK(back[i].x_counts == (with_x ? pts[i].x_counts : 0));
    }
    CHECK_FALSE(back[1].valid());
    CHECK(back[0].valid());

    // Exact and one-byte-short output buffers.
    std::uint8_t exact[256];
    for (auto& b : exact) b = 0xAA;
    const result<std::size_t> e = encode_profile(h, pts.data(), pts.size(), exact, *n);
    REQUIRE(e.has_value());
    CHECK(*e == *n);
    CHECK(exact[*n] == 0xAA);
    for (auto& b : exact) b = 0xAA;
    CHECK(encode_profile(h, pts.data(), pts.size(), exact, *n - 1).error() == status::buffer_full);
    for (std::size_t i = *n - 1; i < sizeof exact; ++i) CHECK(exact[i] == 0xAA);

    // A capacity one point short: too_large, and the caller's points untouched.
    profile_point canary[5];
    for (auto& c : canary) c = {1234, 4321};
    CHECK(decode_profile(p.data(), p.size(), canary, 4).error() == status::too_large);
    for (const auto& c : canary) CHECK(c == profile_point{1234, 4321});
  }
}

TEST_CASE("profile: empty and largest profiles") {
  profile_header h;
  std::uint8_t small[80];
  const result<std::size_t> n = encode_profile(h, nullptr, 0, small, sizeof small);
  REQUIRE(n.has_value());
  const bytes p = payload_of(small, *n);
  CHECK(p.size() == 48);
  const result<profile_header> d = decode_profile(p.data(), p.size(), nullptr, 0);
  REQUIRE(d.has_value());
  CHECK(d->point_count == 0);

  for (bool with_x : {false, true}) {
    const std::size_t max_points = max_profile_points(with_x);
    CHECK(max_points == (with_x ? 16371u : 32743u));
    static std::vector<profile_point> pts;
    pts.assign(max_points + 1, profile_point{});
    for (std::size_t i = 0; i < pts.size(); ++i)
      pts[i] = {static_cast<std::int16_t>(i * 7 - 30000), static_cast<std::int16_t>(i)};
    profile_header big;
    big.flags = with_x ? profile_flags::x_present : 0;
    big.point_count = static_cast<std::uint16_t>(max_points);
    static std::vector<std::uint8_t> out(max_encoded_frame_bytes(max_payload_bytes));
    const result<std::size_t> e = encode_profile(big, pts.data(), max_points, out.data(), out.size());
    REQUIRE(e.has_value());
    const bytes payload = payload_of(out.data(), *e);
    CHECK(payload.size() <= max_payload_bytes);
    static std::vector<profile_point> back;
    back.assign(max_points, profile_point{});
    const result<profile_header> dd = decode_profile(payload.data(), payload.size(), back.data(), back.size());
    REQUIRE(dd.has_value());
    for (std::size_t i = 0; i < max_points; ++i) {
      CHECK(back[i].z_counts == pts[i].z_counts);
      if (with_x) CHECK(back[i].x_counts == pts[i].x_counts);
    }
    big.point_count = static_cast<std::uint16_t>(max_points + 1);
    CHECK(encode_profile(big, pts.data(), max_points + 1, out.data(), out.size()).error() == status::too_large);
  }
}

TEST_CASE("profile: bad headers are refused on both sides") {
  const profile_point pts[2] = {{1, 2}, {3, 4}};
  std::uint8_t out[128];
  profile_header h;
  h.point_count = 1;
  CHECK(encode_profile(h, pts, 2, out, sizeof out).error() == status::invalid_argument);  // count mismatch
  h.point_count = 2;
  h.flags = 0x0020;
  CHECK(encode_profile(h, pts, 2, out, sizeof out).error() == status::invalid_argument);  // reserved flag
  h.flags = 0;
  h.z_scale_nm = 0;
  CHECK(encode_profile(h, pts, 2, out, sizeof out).error() == status::invalid_argument);
  h.z_scale_nm = 1000;
  h.dropped_frames_before = 3;  // without the frames_dropped flag
  CHECK(encode_profile(h, pts, 2, out, sizeof out).error() == status::invalid_argument);
  h.flags = profile_flags::frames_dropped;
  const result<std::size_t> n = encode_profile(h, pts, 2, out, sizeof out);
  REQUIRE(n.has_value());
  const bytes good = payload_of(out, *n);
  profile_point back[2];
  REQUIRE(decode_profile(good.data(), good.size(), back, 2).has_value());

  CHECK(decode_profile(good.data(), 47, back, 2).error() == status::truncated);
  CHECK(decode_profile(good.data(), good.size() - 1, back, 2).error() == status::truncated);
  bytes longer = good;
  longer.push_back(0);
  CHECK(decode_profile(longer.data(), longer.size(), back, 2).error() == status::bad_format);
  bytes reserved = good;
  reserved[46] = 1;
  CHECK(decode_profile(reserved.data(), reserved.size(), back, 2).error() == status::bad_format);
  bytes flag = good;
  flag[25] = 0x80;
  CHECK(decode_profile(flag.data(), flag.size(), back, 2).error() == status::bad_format);
  bytes no_drop = good;
  no_drop[26] = 0;  // count 0 with the flag set
  CHECK(decode_profile(no_drop.data(), no_drop.size(), back, 2).error() == status::bad_format);

  frame_view wrong;
  wrong.type = message_type::health;
  CHECK(decode_profile(wrong, back, 2).error() == status::invalid_argument);
}

TEST_CASE("profile: integer conversion to nanometres") {
  profile_header h;
  h.z_scale_nm = 500;
  h.z_offset_nm = -1000000;
  h.x_scale_nm = 25000;
  h.x_offset_nm = 100;
  CHECK(z_nm(h, {2000, 0}) == 0);
  CHECK(z_nm(h, {-32767, 0}) == -1000000 - 32767LL * 500);
  CHECK(x_nm(h, {0, 0}, 10) == 100 + 10 * 25000);
  h.flags = profile_flags::x_present;
  CHECK(x_nm(h, {0, -4}, 10) == 100 - 4 * 25000);
  h.z_scale_nm = 0xFFFFFFFFu;
  h.z_offset_nm = std::numeric_limits<std::int32_t>::max();
  CHECK(z_nm(h, {32767, 0}) == 2147483647LL + 32767LL * 4294967295LL);
}

region_measurement region(std::uint16_t id, std::int64_t big) {
  region_measurement m;
  m.region_id = id;
  m.flags = region_flags::known;  // valid, every value present
  m.point_count = 0xFFFFFFFFu;
  m.volume_um3 = big;
  m.area_um2 = -big;
  m.min_height_um = std::numeric_limits<std::int32_t>::min();
  m.max_height_um = std::numeric_limits<std::int32_t>::max();
  m.mean_height_um = -1;
  m.centroid_x_um = 123456;
  m.centroid_z_um = -654321;
  m.centroid_y_um = -7;
  return m;
}

TEST_CASE("measurement: round trip, layout, capacity and errors") {
  measurement_result<4> m;
  m.header.sequence = 99;
  m.header.timestamp_ns = 0x0102030405060708ull;
  m.header.region_count = 3;
  m.regions[0] = region(0, std::numeric_limits<std::int64_t>::max());
  m.regions[1] = region(0xFFFF, std::numeric_limits<std::int64_t>::min() + 1);
  m.regions[2] = region_measurement{};
  std::uint8_t out[256];
  const result<std::size_t> n = encode_measurement(m, out, sizeof out);
  REQUIRE(n.has_value());
  const bytes p = payload_of(out, *n);
  REQUIRE(p.size() == 16 + 3 * 48);
  CHECK(le_at(p, 0, 4) == 99);
  CHECK(le_at(p, 4, 8) == 0x0102030405060708ull);
  CHECK(le_at(p, 12, 2) == 3);
  CHECK(le_at(p, 14, 2) == 0);
  const std::size_t r1 = 16 + 48;
  CHECK(le_at(p, r1 + 0, 2) == 0xFFFF);
  CHECK(le_at(p, r1 + 2, 2) == 0x01FF);
  CHECK(le_at(p, r1 + 4, 4) == 0xFFFFFFFFu);
  CHECK(le_at(p, r1 + 8, 8) == 0x8000000000000001ull);
  CHECK(le_at(p, r1 + 16, 8) == 0x7FFFFFFFFFFFFFFFull);
  CHECK(le_at(p, r1 + 24, 4) == 0x80000000u);
  CHECK(le_at(p, r1 + 28, 4) == 0x7FFFFFFFu);
  CHECK(le_at(p, r1 + 32, 4) == 0xFFFFFFFFu);
  CHECK(le_at(p, r1 + 36, 4) == 123456u);
  CHECK(le_at(p, r1 + 40, 4) == static_cast<std::uint32_t>(-654321));
  CHECK(le_at(p, r1 + 44, 4) == static_cast<std::uint32_t>(-7));

  measurement_result<3> back;
  REQUIRE(decode_measurement(p.data(), p.size(), back) == status::ok);
  CHECK(back.header.sequence == 99);
  CHECK(back.header.timestamp_ns == m.header.timestamp_ns);
  CHECK(back.header.region_count == 3);
  for (int i = 0; i < 3; ++i) CHECK(back.regions[i] == m.regions[i]);

  measurement_result<2> small;
  small.regions[0].region_id = 77;
  CHECK(decode_measurement(p.data(), p.size(), small) == status::too_large);
  CHECK(small.regions[0].region_id == 77);
  CHECK(small.header.region_count == 0);

  CHECK(decode_measurement(p.data(), p.size() - 1, back) == status::truncated);
  CHECK(decode_measurement(p.data(), 15, back) == status::truncated);
  bytes longer = p;
  longer.push_back(1);
  CHECK(decode_measurement(longer.data(), longer.size(), back) == status::bad_format);
  bytes flag = p;
  flag[r1 + 3] = 0x02;  // bit 9: reserved
  back.regions[0].region_id = 5;
  CHECK(decode_measurement(flag.data(), flag.size(), back) == status::bad_format);
  CHECK(back.regions[0].region_id == 5);  // untouched
  // A value without its presence bit (the drafts before presence bits sent such regions).
  bytes absent = p;
  absent[r1 + 2] = 0x01;  // valid only, the values still there
  absent[r1 + 3] = 0x00;
  CHECK(decode_measurement(absent.data(), absent.size(), back) == status::bad_format);
  CHECK(back.regions[0].region_id == 5);

  std::uint8_t exact[256];
  for (auto& b : exact) b = 0xAA;
  CHECK(encode_measurement(m, exact, *n).has_value());
  CHECK(exact[*n] == 0xAA);
  CHECK(encode_measurement(m, exact, *n - 1).error() == status::buffer_full);
  m.header.region_count = 5;
  CHECK(encode_measurement(m, out, sizeof out).error() == status::invalid_argument);
  m.header.region_count = 1;
  m.regions[0].flags = 0x8000;
  CHECK(encode_measurement(m, out, sizeof out).error() == status::invalid_argument);
  m.regions[0] = region(1, 5);
  m.regions[0].flags = static_cast<std::uint16_t>(region_flags::known & ~region_flags::centroid_z_present);
  CHECK(encode_measurement(m, out, sizeof out).error() == status::invalid_argument);  // centroid_z not 0
  CHECK(max_measurement_regions == 1364);
}

TEST_CASE("measurement: each absent value travels as absent, each present one as itself") {
  const std::uint16_t bits[] = {region_flags::volume_present,     region_flags::area_present,
                                region_flags::min_height_present, region_flags::max_height_present,
                                region_flags::mean_height_present, region_flags::centroid_x_present,
                                region_flags::centroid_y_present, region_flags::centroid_z_present};
  for (const std::uint16_t bit : bits) {
    CAPTURE(bit);
    region_measurement r;
    r.region_id = 9;
    r.flags = static_cast<std::uint16_t>(region_flags::valid | bit);
    r.point_count = 12;
    // Only the field of `bit` holds a value; the others are absent, so 0.
    if (bit == region_flags::volume_present) r.volume_um3 = -3;
    if (bit == region_flags::area_present) r.area_um2 = 4;
    if (bit == region_flags::min_height_present) r.min_height_um = 0;  // a measured 0 stays measured
    if (bit == region_flags::max_height_present) r.max_height_um = 6;
    if (bit == region_flags::mean_height_present) r.mean_height_um = 7;
    if (bit == region_flags::centroid_x_present) r.centroid_x_um = 8;
    if (bit == region_flags::centroid_y_present) r.centroid_y_um = 9;
    if (bit == region_flags::centroid_z_present) r.centroid_z_um = 10;
    measurement_header h;
    h.region_count = 1;
    std::uint8_t out[128];
    const result<std::size_t> n = encode_measurement(h, &r, 1, out, sizeof out);
    REQUIRE(n.has_value());
    const bytes p = payload_of(out, *n);
    CHECK(le_at(p, 16 + 2, 2) == (1u | bit));
    region_measurement back;
    REQUIRE(decode_measurement(p.data(), p.size(), &back, 1).has_value());
    CHECK(back == r);
    for (const std::uint16_t other : bits) CHECK(back.has(other) == (other == bit));
  }
}

TEST_CASE("health: round trip of extreme values, layout and length errors") {
  health_message h;
  h.uptime_ms = 0xFFFFFFFFFFFFFFFFull;
  h.frames_captured = 0x1122334455667788ull;
  h.frames_dropped = 1;
  h.candidate_overflows = 0x8000000000000000ull;
  h.frames_rejected = 0xFFFFFFFFu;
  h.queue_depth_frames = 0xFFFF;
  h.queue_capacity_frames = 16;
  // The pipeline's counters after the first 40 bytes, each a distinct value.
  h.frames_queued = 0x0102030405060708ull;
  h.frames_processed = 0xFFFFFFFFFFFFFFFEull;
  h.dropped_source = 2;
  h.dropped_unreadable = 3;
  h.dropped_queue_full = 0x8000000000000001ull;
  h.dropped_chain = 5;
  h.dropped_unsent = 6;
  h.link_dropped = 7;
  h.scans_measured = 0xFFFFFFFFu;
  h.scans_unmeasured = 9;
  h.scans_analysis_busy = 10;
  h.frame_queue_depth = 0xFFFF;
  h.frame_queue_capacity = 64;
  h.analyses_in_flight = 2;
  h.edge_timeouts = 0x8877665544332211ull;
  h.ticks_skipped = 11;
  std::uint8_t out[200];
  const result<std::size_t> n = encode_health(h, out, sizeof out);
  REQUIRE(n.has_value());
  const bytes p = payload_of(out, *n);
  REQUIRE(p.size() == 144);
  CHECK(le_at(p, 40, 8) == h.frames_queued);
  CHECK(le_at(p, 48, 8) == h.frames_processed);
  CHECK(le_at(p, 56, 8) == 2);
  CHECK(le_at(p, 64, 8) == 3);
  CHECK(le_at(p, 72, 8) == h.dropped_queue_full);
  CHECK(le_at(p, 80, 8) == 5);
  CHECK(le_at(p, 88, 8) == 6);
  CHECK(le_at(p, 96, 8) == 7);
  CHECK(le_at(p, 104, 4) == 0xFFFFFFFFu);
  CHECK(le_at(p, 108, 4) == 9);
  CHECK(le_at(p, 112, 4) == 10);
  CHECK(le_at(p, 116, 2) == 0xFFFF);
  CHECK(le_at(p, 118, 2) == 64);
  CHECK(le_at(p, 120, 1) == 2);
  CHECK(le_at(p, 121, 7) == 0);
  CHECK(le_at(p, 128, 8) == h.edge_timeouts);
  CHECK(le_at(p, 136, 8) == 11);
  CHECK(le_at(p, 0, 8) == h.uptime_ms);
  CHECK(le_at(p, 8, 8) == h.frames_captured);
  CHECK(le_at(p, 16, 8) == 1);
  CHECK(le_at(p, 24, 8) == h.candidate_overflows);
  CHECK(le_at(p, 32, 4) == 0xFFFFFFFFu);
  CHECK(le_at(p, 36, 2) == 0xFFFF);
  CHECK(le_at(p, 38, 2) == 16);
  const result<health_message> d = decode_health(p.data(), p.size());
  REQUIRE(d.has_value());
  CHECK(*d == h);
  CHECK(decode_health(p.data(), 143).error() == status::truncated);
  CHECK(decode_health(p.data(), 128).error() == status::truncated);  // the second draft's health
  CHECK(decode_health(p.data(), 40).error() == status::truncated);   // the first draft's
  for (std::size_t k = 121; k < 128; ++k) {  // reserved bytes
    bytes r = p;
    r[k] = 1;
    CHECK(decode_health(r.data(), r.size()).error() == status::bad_format);
  }
  bytes longer = p;
  longer.push_back(0);
  CHECK(decode_health(longer.data(), longer.size()).error() == status::bad_format);
  CHECK(encode_health(h, out, *n - 1).error() == status::buffer_full);
  const result<std::size_t> exact = encode_health(h, out, *n);
  CHECK(exact.has_value());
}

TEST_CASE("health: the balance of the pipeline's counters") {
  health_message h;
  h.dropped_source = 1;
  h.dropped_unreadable = 2;
  h.dropped_queue_full = 3;
  h.dropped_chain = 4;
  h.dropped_unsent = 5;
  h.frames_dropped = 15;
  h.frames_processed = 100;
  h.frames_queued = 110;        // 100 + 4 + 5 + 1 in flight
  h.frames_captured = 117;      // 110 + 1 + 2 + 3 + 1 in flight
  CHECK(h.balanced());
  CHECK(h.frames_in_flight() == 2);
  h.frames_dropped = 14;  // a reason left out
  CHECK_FALSE(h.balanced());
  h.frames_dropped = 15;
  h.frames_queued = 108;  // more out of processing than in
  CHECK_FALSE(h.balanced());
}

scan_end_message full_scan_end() {
  scan_end_message m;
  m.scan_id = 3;
  m.first_sequence = 0xFFFFFFF0u;
  m.frame_count = 111;
  m.flags = scan_end_flags::true_volume_present | scan_end_flags::measured;
  m.trigger = trigger_mode::encoder;
  m.direction = 2;
  m.position_um_q16 = -0x0123456789LL;
  m.map_x0_um = -12345;
  m.map_y0_um = 777;
  m.map_cell_x_um = 100;
  m.map_cell_y_um = 200;
  m.map_width_cells = 250;
  m.map_height_cells = 111;
  m.max_gap_um = 1500;
  m.max_gap_rows = 2;
  m.z_min_um = -5000;
  m.z_max_um = 2147483647;
  m.true_volume_um3 = 18000000000LL;
  m.timestamp_ns = 0x0102030405060708ull;
  return m;
}

TEST_CASE("scan_end: round trip, layout of docs/protocol.md, and errors") {
  const scan_end_message m = full_scan_end();
  std::uint8_t out[160];
  const result<std::size_t> n = encode_scan_end(m, out, sizeof out);
  REQUIRE(n.has_value());
  const bytes p = payload_of(out, *n);
  REQUIRE(p.size() == 80);
  CHECK(le_at(p, 0, 4) == 3);
  CHECK(le_at(p, 4, 4) == 0xFFFFFFF0u);
  CHECK(le_at(p, 8, 4) == 111);
  CHECK(le_at(p, 12, 2) == 5);
  CHECK(le_at(p, 14, 1) == 1);  // encoder
  CHECK(le_at(p, 15, 1) == 2);
  CHECK(le_at(p, 16, 8) == static_cast<std::uint64_t>(-0x0123456789LL));
  CHECK(le_at(p, 24, 4) == static_cast<std::uint32_t>(-12345));
  CHECK(le_at(p, 28, 4) == 777);
  CHECK(le_at(p, 32, 4) == 100);
  CHECK(le_at(p, 36, 4) == 200);
  CHECK(le_at(p, 40, 4) == 250);
  CHECK(le_at(p, 44, 4) == 111);
  CHECK(le_at(p, 48, 4) == 1500);
  CHECK(le_at(p, 52, 4) == 2);
  CHECK(le_at(p, 56, 4) == static_cast<std::uint32_t>(-5000));
  CHECK(le_at(p, 60, 4) == 0x7FFFFFFFu);
  CHECK(le_at(p, 64, 8) == 18000000000ull);
  CHECK(le_at(p, 72, 8) == 0x0102030405060708ull);
  const result<scan_end_message> back = decode_scan_end(p.data(), p.size());
  REQUIRE(back.has_value());
  CHECK(*back == m);
  CHECK(back->encoder_positions());

  // The 48-byte scan-end of the drafts before the map's rules travelled: refused, not misread.
  CHECK(decode_scan_end(p.data(), 48).error() == status::truncated);
  CHECK(decode_scan_end(p.data(), 79).error() == status::truncated);
  bytes longer = p;
  longer.push_back(0);
  CHECK(decode_scan_end(longer.data(), longer.size()).error() == status::bad_format);
  struct corruption {
    std::size_t offset;
    std::uint8_t value;
    std::string what;
  };
  const corruption bad_bytes[] = {
      {12, 0x02, "bit 1, once encoder_positions"}, {12, 0x08, "a reserved flag"},
      {12, 0x04, "a true volume without its flag"}, {14, 3, "an unknown trigger mode"},
      {15, 3, "an unknown direction"},             {32, 0, "cell X 0"},
      {36, 0, "cell Y 0"},                          {40, 0, "width 0"},
      {44, 0, "height 0"},                          {51, 0x80, "a negative max gap"},
      {55, 0x80, "negative max gap rows"},          {63, 0x80, "z_max below z_min"}};
  for (const corruption& c : bad_bytes) {
    CAPTURE(c.what);
    bytes b = p;
    b[c.offset] = c.value;
    CHECK(decode_scan_end(b.data(), b.size()).error() == status::bad_format);
  }
  bytes z_min = p;  // INT32_MIN is the map's empty cell, never a height limit
  z_min[56] = z_min[57] = z_min[58] = 0;
  z_min[59] = 0x80;
  CHECK(decode_scan_end(z_min.data(), z_min.size()).error() == status::bad_format);
  bytes zero_scale = p;
  for (std::size_t i = 16; i < 24; ++i) zero_scale[i] = 0;
  CHECK(decode_scan_end(zero_scale.data(), zero_scale.size()).error() == status::bad_format);

  scan_end_message bad = m;
  bad.flags = 0x0010;
  CHECK(encode_scan_end(bad, out, sizeof out).error() == status::invalid_argument);
  bad = m;
  bad.flags = 0;
  CHECK(encode_scan_end(bad, out, sizeof out).error() == status::invalid_argument);
  bad = m;
  bad.map_cell_x_um = 0;
  CHECK(encode_scan_end(bad, out, sizeof out).error() == status::invalid_argument);
  bad = m;
  bad.position_um_q16 = 0;
  CHECK(encode_scan_end(bad, out, sizeof out).error() == status::invalid_argument);
  bad = m;
  bad.z_min_um = 5;
  bad.z_max_um = 4;
  CHECK(encode_scan_end(bad, out, sizeof out).error() == status::invalid_argument);
  bad = m;
  bad.direction = 3;
  CHECK(encode_scan_end(bad, out, sizeof out).error() == status::invalid_argument);
  CHECK(encode_scan_end(m, out, *n - 1).error() == status::buffer_full);
}

TEST_CASE("profile: the scan_start flag is bit 4 and round-trips") {
  profile_header h;
  h.flags = profile_flags::scan_start;
  h.point_count = 1;
  const profile_point pt{5, 0};
  std::uint8_t out[128];
  const result<std::size_t> n = encode_profile(h, &pt, 1, out, sizeof out);
  REQUIRE(n.has_value());
  const bytes p = payload_of(out, *n);
  CHECK(le_at(p, 24, 2) == 0x10u);
  profile_point back[1];
  const result<profile_header> d = decode_profile(p.data(), p.size(), back, 1);
  REQUIRE(d.has_value());
  CHECK(d->flags == profile_flags::scan_start);
}

}  // namespace ridgeline_test_messages

namespace ridgeline_test_messages {

// Counts of several kinds: any, many 0x00 bytes (multiples of 256, small values, invalid points
// 0x8000), no 0x00 bytes at all (long COBS blocks), invalid points.
std::int16_t random_counts(std::mt19937& rng, int kind) {
  const auto any = [&] { return static_cast<std::int16_t>(static_cast<std::int32_t>(rng() % 65535u) - 32767); };
  switch (kind) {
    case 0: return any();
    case 1: {
      const std::int16_t zeroish[] = {0, 256, -256, 0x7F00, 5, -32768, 0x0100, 0x00FF};
      return rng() % 3 == 0 ? any() : zeroish[rng() % 8];
    }
    case 2: return static_cast<std::int16_t>(((1 + rng() % 127) << 8) | (1 + rng() % 255));
    default: return rng() % 4 == 0 ? invalid_point_counts : any();
  }
}

// encode_profile writes in runs (a stage of points, the sliced CRC, COBS in blocks): its frames
// equal the per-byte writer's over the reference payload, at every capacity for some of them;
// decode_profile reads them back, and refuses a payload one byte short or long as before.
TEST_CASE("profile: encode and decode byte for byte against the per-byte reference, every capacity") {
  std::mt19937 rng(1616);
  for (int trial = 0; trial < 60; ++trial) {
    const bool with_x = trial % 2 == 0;
    const std::size_t count = trial < 6 ? static_cast<std::size_t>(trial * 250) % 4097 : (rng() % 4097);
    const int kind = trial % 4;
    profile_header h;
    h.sequence = static_cast<std::uint32_t>(rng());
    h.timestamp_ns = (static_cast<std::uint64_t>(rng()) << 32) | rng();
    h.encoder_count = -static_cast<std::int64_t>(rng());
    h.exposure_us = trial % 3 == 0 ? 0u : static_cast<std::uint32_t>(rng());
    h.flags = static_cast<std::uint16_t>((with_x ? profile_flags::x_present : 0) | (trial % 5 == 0 ? profile_flags::scan_start : 0));
    h.z_scale_nm = 1000;
    h.z_offset_nm = static_cast<std::int32_t>(rng() % 2000000) - 1000000;
    h.x_scale_nm = trial % 3 == 0 ? 256u : 1000u;
    h.x_offset_nm = 0;
    h.point_count = static_cast<std::uint16_t>(count);
    std::vector<profile_point> pts(count);
    for (auto& q : pts) {
      q.z_counts = random_counts(rng, kind);
      q.x_counts = with_x ? random_counts(rng, kind) : std::int16_t{0};
    }
    const bytes payload = reference_profile_payload(h, pts);
    REQUIRE(payload.size() == profile_payload_bytes(count, with_x));
    const bytes raw = raw_frame(0x01, payload);
    const std::size_t max = max_encoded_frame_bytes(payload.size());
    bytes want(max + 4, 0x5A), got(max + 4, 0x5A);
    const result<std::size_t> w = per_byte_encode(raw, want.data(), max);
    REQUIRE(w.has_value());
    const result<std::size_t> g = encode_profile(h, pts.data(), count, got.data(), max);
    REQUIRE(g.has_value());
    CHECK(*g == *w);
    REQUIRE(got == want);
    // Every capacity for the smaller profiles, every 61st and the last 200 for the others.
    const bool sweep = payload.size() < 1200;
    for (std::size_t cap = 0; cap < *w; ++cap) {
      if (!sweep && cap + 200 < *w && cap % 61 != 0) continue;
      std::fill(want.begin(), want.end(), 0x5A);
      std::fill(got.begin(), got.end(), 0x5A);
      CHECK(per_byte_encode(raw, want.data(), cap).error() == status::buffer_full);
      const result<std::size_t> gc = encode_profile(h, pts.data(), count, got.data(), cap);
      REQUIRE(!gc.has_value());
      CHECK(gc.error() == status::buffer_full);
      if (got != want) {
        CHECK_MESSAGE(got == want, "points " << count << " capacity " << cap);
        break;
      }
    }
    // Back: the same header and points; one byte short or long is refused; too small a
    // capacity writes nothing.
    std::vector<profile_point> back(count + 1, profile_point{7, 7});
    const result<profile_header> d = decode_profile(payload.data(), payload.size(), back.data(), count);
    REQUIRE(d.has_value());
    check_same(*d, h);
    bool same = true;
    for (std::size_t i = 0; i < count; ++i) same = same && back[i] == profile_point{pts[i].z_counts, with_x ? pts[i].x_counts : std::int16_t{0}};
    CHECK(same);
    CHECK(back[count] == profile_point{7, 7});
    bytes longer = payload;
    longer.push_back(0);
    CHECK(decode_profile(longer.data(), longer.size(), back.data(), count + 1).error() == status::bad_format);
    CHECK(decode_profile(payload.data(), payload.size() - 1, back.data(), count + 1).error() ==
          status::truncated);
    if (count > 0) {
      std::vector<profile_point> small(count, profile_point{3, 3});
      CHECK(decode_profile(payload.data(), payload.size(), small.data(), count - 1).error() == status::too_large);
      bool untouched = true;
      for (const auto& q : small) untouched = untouched && q == profile_point{3, 3};
      CHECK(untouched);
    }
  }
}

}  // namespace ridgeline_test_messages
