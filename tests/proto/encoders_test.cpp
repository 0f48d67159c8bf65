// The encoders of proto/ (profile_encoder.hpp, region_encoder.hpp, scan_map.hpp) against the
// decoders: what a sensor sends is what a host reads back, and a map rebuilt from the wire with
// the scan-end's rules is the sensor's map, cell for cell, under both placement rules.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "proto_test_support.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/region_encoder.hpp"
#include "ridgeline/proto/scan_map.hpp"

namespace ridgeline_test_encoders {

using namespace ridgeline;
using namespace ridgeline::proto;
using bytes = std::vector<std::uint8_t>;

// The one frame in wire_bytes, decoded by the frame decoder.
struct one_frame {
  message_type type{};
  bytes payload;
};
one_frame decode_one(const std::uint8_t* wire_bytes, std::size_t size) {
  auto d = std::make_unique<frame_decoder<max_payload_bytes + frame_overhead_bytes>>();
  one_frame out;
  int frames = 0;
  d->feed(wire_bytes, size, [&](const frame_view& f) {
    ++frames;
    out.type = f.type;
    out.payload.assign(f.payload, f.payload + f.payload_bytes);
  });
  REQUIRE(frames == 1);
  return out;
}

// Decodes a profile frame back into um points (invalid: depth_invalid_um).
std::vector<profile_point_um> round_trip(const std::vector<profile_point_um>& in, profile_header* header_out = nullptr) {
  std::vector<profile_point> scratch(in.size() + 1);
  bytes out(max_encoded_frame_bytes(profile_payload_bytes(in.size(), true)));
  profile_header h;
  h.sequence = 41;
  h.encoder_count = -7;
  const result<std::size_t> n =
      encode_profile_um(h, in.data(), in.size(), depth_invalid_um, scratch.data(), scratch.size(), out.data(), out.size());
  REQUIRE(n.has_value());
  const one_frame f = decode_one(out.data(), *n);
  REQUIRE(f.type == message_type::profile);
  std::vector<profile_point> pts(in.size() + 1);
  const result<profile_header> back = decode_profile(f.payload.data(), f.payload.size(), pts.data(), pts.size());
  REQUIRE(back.has_value());
  CHECK(back->sequence == 41);
  CHECK(back->encoder_count == -7);
  CHECK(back->has_x());
  REQUIRE(back->point_count == in.size());
  if (header_out != nullptr) *header_out = *back;
  std::vector<profile_point_um> um(in.size());
  REQUIRE(profile_points_um(*back, pts.data(), um.data(), um.size()) == status::ok);
  return um;
}

TEST_CASE("encode_profile_um: a span up to 65530 um travels exactly; invalid points stay invalid") {
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int32_t> x(-20000, 45530), z(-1000, 64530);
  std::vector<profile_point_um> in(500);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = {x(rng), i % 7 == 3 ? depth_invalid_um : z(rng)};
  in[0] = {-20000, -1000};  // both spans exactly 65530 um
  in[1] = {45530, 64530};
  const std::vector<profile_point_um> back = round_trip(in);
  for (std::size_t i = 0; i < in.size(); ++i) {
    CAPTURE(i);
    CHECK(back[i].z_um == in[i].z_um);
    if (in[i].z_um != depth_invalid_um) CHECK(back[i].x_um == in[i].x_um);
  }
}

TEST_CASE("encode_profile_um: a wider span gets a coarser whole-um scale, within half of it") {
  std::vector<profile_point_um> in = {{-100000, 0}, {0, 50}, {99999, 200000}, {12345, depth_invalid_um}};
  profile_header h;
  const std::vector<profile_point_um> back = round_trip(in, &h);
  // Span 199999 um: half span + 1 = 100000 -> scale ceil(100000 / 32766) = 4 um.
  CHECK(h.x_scale_nm == 4000);
  CHECK(h.z_scale_nm == 4000);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(std::abs(back[i].x_um - in[i].x_um) <= 2);
    CHECK(std::abs(back[i].z_um - in[i].z_um) <= 2);
  }
  CHECK(back[3].z_um == depth_invalid_um);
}

TEST_CASE("encode_profile_um: a profile whose X or Z offset is beyond +-2147 mm is refused, not clamped") {
  profile_point scratch[2];
  std::uint8_t out[256];
  std::vector<profile_point_um> sent(2);
  // The midpoints of these spans lie beyond the header's i32 nm offset (2147.48 mm).
  const profile_point_um far_x[2] = {{2200000, 10}, {2200100, 20}};
  const profile_point_um far_z[2] = {{10, -2300000}, {20, -2300050}};
  const profile_point_um near_edge[2] = {{2147000, 10}, {2147400, 20}};  // midpoint 2147.2 mm: fits
  CHECK(encode_profile_um(profile_header{}, far_x, 2, depth_invalid_um, scratch, 2, out, sizeof out, sent.data())
            .error() == status::too_large);
  CHECK(encode_profile_um(profile_header{}, far_z, 2, depth_invalid_um, scratch, 2, out, sizeof out, sent.data())
            .error() == status::too_large);
  const result<std::size_t> ok =
      encode_profile_um(profile_header{}, near_edge, 2, depth_invalid_um, scratch, 2, out, sizeof out, sent.data());
  REQUIRE(ok);
  CHECK(sent[0].x_um == 2147000);
  CHECK(sent[1].x_um == 2147400);
}

TEST_CASE("encode_profile_um: no valid point, empty profile, and its errors") {
  profile_header h;
  const std::vector<profile_point_um> none = {{5, depth_invalid_um}, {6, depth_invalid_um}};
  const std::vector<profile_point_um> back = round_trip(none, &h);
  CHECK(h.z_scale_nm == 1000);
  CHECK(h.z_offset_nm == 0);
  CHECK(back[0].z_um == depth_invalid_um);
  CHECK(back[1].z_um == depth_invalid_um);
  CHECK(round_trip({}).empty());

  profile_point scratch[2];
  std::uint8_t out[256];
  const profile_point_um three[3] = {{1, 1}, {2, 2}, {3, 3}};
  CHECK(encode_profile_um(profile_header{}, three, 3, depth_invalid_um, scratch, 2, out, sizeof out).error() ==
        status::too_large);
  CHECK(encode_profile_um(profile_header{}, three, 2, depth_invalid_um, scratch, 2, out, 20).error() ==
        status::buffer_full);
  profile_header reserved;
  reserved.flags = 0x8000;
  CHECK(encode_profile_um(reserved, three, 2, depth_invalid_um, scratch, 2, out, sizeof out).error() ==
        status::invalid_argument);
  CHECK(encode_profile_um<profile_point_um>(profile_header{}, nullptr, 2, depth_invalid_um, scratch, 2, out,
                                            sizeof out)
            .error() == status::invalid_argument);
}

// encode_profile_um (spans in 32 bits, unit scales without divisions, the frame in runs)
// against its definition: the scales of choose_count_scale over the valid points, each count by
// to_counts, the payload field by field, the frame by the per-byte writer; `sent` from the
// counts. Profiles of 0..4096 points: unit and coarser scales, invalid points, values whose
// counts hold many 0x00 bytes or none; every capacity for some.
TEST_CASE("encode_profile_um: byte for byte its definition through the per-byte writer") {
  namespace sup = ridgeline_test_proto_support;
  std::mt19937 rng(1617);
  int sweeps = 0, refused = 0, scales_seen[2] = {0, 0}, pow2_seen = 0;
  for (int trial = 0; trial < 48; ++trial) {
    const bool sweep = trial % 8 == 5;  // every capacity, on profiles of up to 400 points
    const std::size_t count = trial < 4 ? static_cast<std::size_t>(trial) * 1365 : rng() % (sweep ? 401 : 4097);
    const int kind = trial % 8;
    // Spans: 1 um scales (kinds 0-3, 5 at exactly 65530 um), coarser (4), the whole int32 range
    // (6, scale 65539 um), and offsets at the header's +-2147 mm limit (7).
    // Kind 4 also at spans whose scales are powers of two (2, 4, 8 and 2^14 um: the encoder's
    // shifts) and one past them (2^14 + 1).
    const std::int64_t coarse[] = {900000, 120000, 240000, 480000, 1073640000, 1073700000};
    const std::int64_t span = kind == 4 ? coarse[(trial / 8) % 6]
                                        : (kind == 5 ? 65530 : (kind == 6 ? 4294967294LL : (kind == 7 ? 300000 : 20000)));
    const bool centred = kind == 6 || span > 1000000000;  // Z over the same range as X, the offsets near 0
    const std::int64_t base = kind == 6 ? INT32_MIN + 1
                              : span > 1000000000 ? -span / 2
                              : kind == 7 ? (trial % 16 == 7 ? 2147483 - 150000 : -2147483 - 150000)
                                          : static_cast<std::int64_t>(rng() % 200000) - 100000;
    std::vector<profile_point_um> in(count);
    for (std::size_t i = 0; i < count; ++i) {
      auto& q = in[i];
      const auto within = [&](std::int64_t from) {
        return static_cast<std::int32_t>(from + static_cast<std::int64_t>(rng() % static_cast<std::uint64_t>(span + 1)));
      };
      q.x_um = within(base);
      q.z_um = within(centred || kind == 7 ? base : base / 2);
      if (kind == 1) {  // counts with 0x00 bytes: values on multiples of 256 from the middle
        q.x_um = static_cast<std::int32_t>(base + span / 2 + 256 * (static_cast<std::int32_t>(rng() % 60) - 30));
        q.z_um = static_cast<std::int32_t>(base / 2 + span / 2 + static_cast<std::int32_t>(rng() % 4) * 256);
      }
      if (kind == 2 && i > 0) q.z_um = in[i - 1].z_um;  // flat: repeated counts
      if (kind == 3 ? rng() % 3 == 0 : rng() % 50 == 0) q.z_um = depth_invalid_um;
    }
    if ((kind == 4 || kind == 5 || kind == 6) && count > 2) {  // the span's ends exactly
      in[0] = {static_cast<std::int32_t>(base), static_cast<std::int32_t>(centred ? base : base / 2)};
      in[1] = {static_cast<std::int32_t>(base + span), static_cast<std::int32_t>((centred ? base : base / 2) + span)};
    }
    // The definition.
    std::int64_t zlo = INT64_MAX, zhi = INT64_MIN, xlo = INT64_MAX, xhi = INT64_MIN;
    for (const auto& q : in) {
      if (q.z_um == depth_invalid_um) continue;
      zlo = std::min<std::int64_t>(zlo, q.z_um);
      zhi = std::max<std::int64_t>(zhi, q.z_um);
      xlo = std::min<std::int64_t>(xlo, q.x_um);
      xhi = std::max<std::int64_t>(xhi, q.x_um);
    }
    const count_scale zs = choose_count_scale(zlo, zhi), xs = choose_count_scale(xlo, xhi);
    if (!proto::detail::fits_header(zs) || !proto::detail::fits_header(xs)) {
      std::vector<profile_point> scratch(count);
      bytes out(16);
      CHECK(encode_profile_um(profile_header{}, in.data(), count, depth_invalid_um, scratch.data(), count, out.data(),
                              out.size())
                .error() == status::too_large);
      ++refused;
      continue;
    }
    ++scales_seen[zs.scale_um == 1 ? 0 : 1];
    ++scales_seen[xs.scale_um == 1 ? 0 : 1];
    for (const std::int64_t k : {xs.scale_um, zs.scale_um})
      if (k == 2 || k == 4 || k == 8 || k == 16384 || k == 16385) pow2_seen |= 1 << (k == 2 ? 0 : k == 4 ? 1 : k == 8 ? 2 : k == 16384 ? 3 : 4);
    profile_header h;
    h.sequence = static_cast<std::uint32_t>(trial);
    h.timestamp_ns = 123456789u * static_cast<std::uint64_t>(trial);
    h.encoder_count = trial - 20;
    h.exposure_us = 250;
    h.flags = static_cast<std::uint16_t>(profile_flags::x_present | (trial % 7 == 0 ? profile_flags::saturated : 0));
    h.z_scale_nm = static_cast<std::uint32_t>(zs.scale_um * 1000);
    h.z_offset_nm = static_cast<std::int32_t>(zs.offset_um * 1000);
    h.x_scale_nm = static_cast<std::uint32_t>(xs.scale_um * 1000);
    h.x_offset_nm = static_cast<std::int32_t>(xs.offset_um * 1000);
    h.point_count = static_cast<std::uint16_t>(count);
    std::vector<profile_point> counts(count);
    std::vector<profile_point_um> want_sent(count);
    for (std::size_t i = 0; i < count; ++i) {
      const bool valid = in[i].z_um != depth_invalid_um;
      counts[i] = valid ? profile_point{to_counts(in[i].z_um, zs), to_counts(in[i].x_um, xs)} : profile_point{};
      want_sent[i].x_um = static_cast<std::int32_t>(xs.offset_um + counts[i].x_counts * xs.scale_um);
      want_sent[i].z_um = valid ? static_cast<std::int32_t>(zs.offset_um + counts[i].z_counts * zs.scale_um) : depth_invalid_um;
      // (A sent value beyond int32 wraps, as the encoder's cast does; only at the int32 range's ends.)
    }
    const bytes raw = sup::raw_frame(0x01, sup::reference_profile_payload(h, counts));
    const std::size_t max = max_encoded_frame_bytes(profile_payload_bytes(count, true));
    bytes want(max + 4, 0x3C), got(max + 4, 0x3C);
    const result<std::size_t> w = sup::per_byte_encode(raw, want.data(), max);
    REQUIRE(w.has_value());
    CHECK(bytes(want.begin(), want.begin() + static_cast<std::ptrdiff_t>(*w)) == sup::wire(raw));
    std::vector<profile_point> scratch(count + 1);
    std::vector<profile_point_um> sent(count);
    h.flags = static_cast<std::uint16_t>(h.flags & ~profile_flags::x_present);  // set by the encoder
    const result<std::size_t> g = encode_profile_um(h, in.data(), count, depth_invalid_um, scratch.data(),
                                                    scratch.size(), got.data(), max, sent.data());
    REQUIRE(g.has_value());
    CHECK(*g == *w);
    CHECK(got == want);
    bool same_sent = true;
    for (std::size_t i = 0; i < count; ++i)
      same_sent = same_sent && sent[i].x_um == want_sent[i].x_um && sent[i].z_um == want_sent[i].z_um;
    CHECK(same_sent);
    // sent may be the points themselves.
    std::vector<profile_point_um> in_place = in;
    REQUIRE(encode_profile_um(h, in_place.data(), count, depth_invalid_um, scratch.data(), scratch.size(), got.data(),
                              max, in_place.data())
                .has_value());
    same_sent = true;
    for (std::size_t i = 0; i < count; ++i)
      same_sent = same_sent && in_place[i].x_um == want_sent[i].x_um && in_place[i].z_um == want_sent[i].z_um;
    CHECK(same_sent);
    if (!sweep) continue;
    ++sweeps;
    for (std::size_t cap = 0; cap < *w; ++cap) {
      std::fill(want.begin(), want.end(), 0x3C);
      std::fill(got.begin(), got.end(), 0x3C);
      CHECK(sup::per_byte_encode(raw, want.data(), cap).error() == status::buffer_full);
      const result<std::size_t> gc = encode_profile_um(h, in.data(), count, depth_invalid_um, scratch.data(),
                                                       scratch.size(), got.data(), cap);
      REQUIRE(!gc.has_value());
      CHECK(gc.error() == status::buffer_full);
      if (got != want) {
        CHECK_MESSAGE(got == want, "points " << count << " capacity " << cap);
        break;
      }
    }
  }
  CHECK(sweeps == 6);
  CHECK(refused < 6);
  CHECK(scales_seen[0] > 20);
  CHECK(scales_seen[1] > 20);
  CHECK(pow2_seen == 31);  // scales 2, 4, 8, 2^14 (the shifts) and 2^14 + 1 (the double path)
}

// The encoder's counters (detail::unit_counter at 1 um, else the division by multiplication
// detail::count_divider) are to_counts for every value
// of 32 bits at every scale and offset a header holds (fits_header), the halves and the clamp
// included.
TEST_CASE("count_divider: exactly to_counts at every scale a header holds") {
  std::mt19937_64 rng(1620);
  std::size_t differ = 0, checked = 0;
  const std::int64_t fixed_scales[] = {1, 2, 3, 7, 256, 1000, 4095, 65536, 999999, 4294966, 4294967};
  for (int trial = 0; trial < 400; ++trial) {
    count_scale s;
    s.scale_um = trial < 11 ? fixed_scales[trial] : 1 + static_cast<std::int64_t>(rng() % (trial % 2 ? 4294967u : 300u));
    s.offset_um = trial % 5 == 0 ? (trial % 10 == 0 ? 2147483 : -2147483) : static_cast<std::int64_t>(rng() % 4294967u) - 2147483;
    REQUIRE(proto::detail::fits_header(s));
    const proto::detail::unit_counter unit{s.offset_um};
    const proto::detail::count_divider divide(s.scale_um >= 2 ? s : count_scale{s.offset_um, 2});
    for (int k = 0; k < 300; ++k) {
      std::int64_t v = 0;
      switch (k % 4) {
        case 0: v = static_cast<std::int32_t>(static_cast<std::uint32_t>(rng())); break;  // any int32
        case 1: {  // at a half: offset + (q + 1/2) scale, and one either side
          const std::int64_t q = static_cast<std::int64_t>(rng() % 70000) - 35000;
          v = s.offset_um + q * s.scale_um + s.scale_um / 2 + static_cast<std::int64_t>(rng() % 3) - 1;
          break;
        }
        case 2: v = k % 8 == 2 ? INT32_MIN : INT32_MAX; break;
        default: v = s.offset_um + static_cast<std::int64_t>(rng() % 2001) - 1000; break;
      }
      if (v < INT32_MIN || v > INT32_MAX) continue;
      ++checked;
      const std::int32_t v32 = static_cast<std::int32_t>(v);
      differ += (s.scale_um == 1 ? unit(v32) : divide(v32)) == to_counts(v, s) ? 0 : 1;
    }
  }
  CHECK(checked > 100000);
  CHECK(differ == 0);
}

TEST_CASE("choose_count_scale and to_counts") {
  const count_scale s = choose_count_scale(0, 65530);
  CHECK(s.scale_um == 1);
  CHECK(s.offset_um == 32765);
  CHECK(to_counts(0, s) == -32765);
  CHECK(to_counts(65530, s) == 32765);
  CHECK(choose_count_scale(0, 65531).scale_um == 2);
  const count_scale big = choose_count_scale(0, 1000000);
  CHECK(to_counts(0, big) >= -32767);
  CHECK(to_counts(2000000, big) == 32767);  // clamped, never the invalid -32768
  CHECK(to_counts(-2000000, big) == -32767);
  CHECK(choose_count_scale(5, 4).scale_um == 1);
}

TEST_CASE("to_region_measurement: every value of the region present, in um, and read back") {
  region_measure m;
  m.cell_count = 1234;
  m.area_mm2 = 12.3456789;
  m.min_height_mm = 0.0504;
  m.max_height_mm = 1.2346;
  m.mean_height_mm = 0.6;
  m.centroid_x_mm = -10.0004;
  m.centroid_y_mm = 25.5;
  m.centroid_z_mm = 0.4005;
  const region_measurement w = to_region_measurement(3, m, 7.0000000004);
  CHECK(w.region_id == 3);
  CHECK(w.flags == region_flags::known);
  CHECK(w.point_count == 1234);
  CHECK(w.volume_um3 == 7000000000LL);
  CHECK(w.area_um2 == 12345679);
  CHECK(w.min_height_um == 50);
  CHECK(w.max_height_um == 1235);
  CHECK(w.mean_height_um == 600);
  CHECK(w.centroid_x_um == -10000);
  CHECK(w.centroid_y_um == 25500);
  CHECK(w.centroid_z_um == 401);  // 400.5 rounds away from zero
  measurement_header h;
  h.region_count = 1;
  std::uint8_t out[128];
  const result<std::size_t> n = encode_measurement(h, &w, 1, out, sizeof out);
  REQUIRE(n.has_value());
  const one_frame f = decode_one(out, *n);
  region_measurement back;
  REQUIRE(decode_measurement(f.payload.data(), f.payload.size(), &back, 1).has_value());
  CHECK(back == w);
}

// A sensor's map, built from profiles in um, against the map a host rebuilds from the same
// profiles after the wire (profiles and scan-end encoded, decoded, rules applied).
void check_rebuild(trigger_mode mode, const depth_builder_config& cfg, std::int32_t dy_um) {
  constexpr std::int32_t width = 120, height = 60;
  std::vector<std::int32_t> sensor_cells(width * height);
  const depth_map sensor = *depth_map::create(sensor_cells.data(), width, height, width, 250, dy_um, -15000, 300);
  sensor.fill(depth_invalid_um);
  auto b = std::make_unique<depth_map_builder<256>>();
  REQUIRE(b->begin(sensor, cfg) == status::ok);

  std::mt19937 rng(static_cast<unsigned>(mode) + 11);
  std::uniform_int_distribution<std::int32_t> dz(-40, 40), skip(0, 9);
  std::vector<bytes> wire;
  std::int64_t encoder = 1000;
  const std::uint32_t first_sequence = 0xFFFFFFFEu;  // wraps inside the scan
  for (std::int32_t k = 0; k < 70; ++k) {
    std::vector<profile_point_um> pts;
    for (std::int32_t i = 0; i < 90; ++i) {
      const std::int32_t x = -15500 + i * 340 + dz(rng);
      const std::int32_t z = skip(rng) == 0 ? depth_invalid_um : 2000 + 30 * i - 25 * k + dz(rng) * 50;
      pts.push_back({x, z});
    }
    encoder += 3 + skip(rng) % 3 - (k == 30 ? 20 : 0);  // one step back
    profile_header h;
    h.sequence = first_sequence + static_cast<std::uint32_t>(k);
    h.encoder_count = encoder;
    if (mode == trigger_mode::encoder) (void)b->push_profile_encoder(encoder, pts.data(), pts.size());
    else (void)b->push_profile_trigger(k, pts.data(), pts.size());
    std::vector<profile_point> scratch(pts.size());
    bytes out(max_encoded_frame_bytes(profile_payload_bytes(pts.size(), true)));
    const result<std::size_t> n = encode_profile_um(h, pts.data(), pts.size(), depth_invalid_um, scratch.data(),
                                                    scratch.size(), out.data(), out.size());
    REQUIRE(n.has_value());
    out.resize(*n);
    wire.push_back(out);
  }
  REQUIRE(b->finish() == status::ok);
  scan_end_message e;
  e.first_sequence = first_sequence;
  e.frame_count = 70;
  set_scan_map_rules(e, sensor, cfg, mode);
  std::uint8_t end_bytes[160];
  const result<std::size_t> en = encode_scan_end(e, end_bytes, sizeof end_bytes);
  REQUIRE(en.has_value());

  // The host's side: only the bytes.
  const one_frame ef = decode_one(end_bytes, *en);
  const result<scan_end_message> got = decode_scan_end(ef.payload.data(), ef.payload.size());
  REQUIRE(got.has_value());
  std::vector<std::int32_t> host_cells(scan_map_cells(*got), 12345);
  CHECK(scan_map_create(*got, host_cells.data(), host_cells.size() - 1).error() == status::buffer_full);
  const result<depth_map> host = scan_map_create(*got, host_cells.data(), host_cells.size());
  REQUIRE(host.has_value());
  host->fill(depth_invalid_um);
  auto hb = std::make_unique<depth_map_builder<256>>();
  REQUIRE(hb->begin(*host, scan_map_builder_config(*got)) == status::ok);
  for (const bytes& w : wire) {
    const one_frame pf = decode_one(w.data(), w.size());
    std::vector<profile_point> pts(200);
    const result<profile_header> h = decode_profile(pf.payload.data(), pf.payload.size(), pts.data(), pts.size());
    REQUIRE(h.has_value());
    std::vector<profile_point_um> um(h->point_count);
    REQUIRE(profile_points_um(*h, pts.data(), um.data(), um.size()) == status::ok);
    REQUIRE(push_scan_profile(*hb, *got, *h, um.data(), um.size()).has_value());
  }
  REQUIRE(hb->finish() == status::ok);

  REQUIRE(host->width_cells() == width);
  REQUIRE(host->height_cells() == height);
  CHECK(host->dx_um() == 250);
  CHECK(host->dy_um() == dy_um);
  CHECK(host->x0_um() == -15000);
  CHECK(host->y0_um() == 300);
  std::size_t valid = 0, differ = 0;
  for (std::int32_t j = 0; j < height; ++j)
    for (std::int32_t i = 0; i < width; ++i) {
      if (sensor.at(i, j) != depth_invalid_um) ++valid;
      if (sensor.at(i, j) != host->at(i, j)) ++differ;
    }
  CHECK(differ == 0);
  CHECK(valid > 1000);  // the comparison is over a real map, not an empty one
  CHECK(b->stats().points_binned == hb->stats().points_binned);
  CHECK(b->stats().profiles_backward == hb->stats().profiles_backward);
}

TEST_CASE("scan_map: the host rebuilds the sensor's map cell for cell, placed by index or by encoder") {
  depth_builder_config timed;
  timed.trigger_pitch_um_q16 = 200 * 65536 + 1234;  // a pitch that is not whole um
  timed.max_gap_um = 700;
  timed.max_gap_rows = 3;
  timed.z_min_um = -500;
  timed.z_max_um = 3500;
  SUBCASE("timed") { check_rebuild(trigger_mode::free_run, timed, 200); }
  SUBCASE("external trigger") { check_rebuild(trigger_mode::external, timed, 200); }
  depth_builder_config enc = timed;
  enc.trigger_pitch_um_q16 = 65536;  // not what the encoder rule reads
  enc.encoder_um_per_count_q16 = 19661;  // 0.3 um per count: nm would round it
  enc.direction = scan_direction_mode::ignore_backward;
  SUBCASE("encoder") { check_rebuild(trigger_mode::encoder, enc, 1); }
}

TEST_CASE("scan_map: the rules round-trip into the builder's configuration") {
  depth_builder_config c;
  c.direction = scan_direction_mode::bidirectional;
  c.max_gap_um = 1;
  c.max_gap_rows = 0;
  c.z_min_um = -3;
  c.z_max_um = 4;
  c.trigger_pitch_um_q16 = 77;
  c.encoder_um_per_count_q16 = -99;
  std::int32_t cells[6];
  const depth_map m = *depth_map::create(cells, 3, 2, 3, 5, 6, 7, 8);
  scan_end_message e;
  set_scan_map_rules(e, m, c, trigger_mode::encoder);
  CHECK(e.position_um_q16 == -99);
  const depth_builder_config back = scan_map_builder_config(e);
  CHECK(back.direction == c.direction);
  CHECK(back.max_gap_um == 1);
  CHECK(back.max_gap_rows == 0);
  CHECK(back.z_min_um == -3);
  CHECK(back.z_max_um == 4);
  CHECK(back.encoder_um_per_count_q16 == -99);
  set_scan_map_rules(e, m, c, trigger_mode::free_run);
  CHECK(e.position_um_q16 == 77);
  CHECK(scan_map_builder_config(e).trigger_pitch_um_q16 == 77);
  CHECK(scan_map_cells(e) == 6);
  e.map_width_cells = 0x80000000u;
  CHECK(scan_map_create(e, cells, 6).error() == status::invalid_argument);
}

}  // namespace ridgeline_test_encoders
