// The head's scan session without sockets: simulator frames in, messages out to a sink that
// keeps them. A host rebuilds the depth map from those messages alone (proto/scan_map.hpp) and
// gets the session's own map, cell for cell, with the frames placed by index (timed trigger)
// and by encoder counts; the scan's profiles, measurement and scan-end come in order.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/io/pgm.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/proto/scan_map.hpp"
#include "preview_writer.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "scan_session.hpp"
#include "sources.hpp"

namespace ridgeline_test_scan_session {

using namespace ridgeline;
using bytes = std::vector<std::uint8_t>;

/// A message_sink that keeps every frame.
class keeping_sink final : public port::message_sink {
 public:
  std::vector<bytes> frames;
  status send_frame(const std::uint8_t* b, std::size_t n) noexcept override {
    frames.emplace_back(b, b + n);
    return status::ok;
  }
  port::sink_counters counters() const noexcept override { return {}; }
  std::string_view last_error() const noexcept override { return {}; }
};

struct decoded {
  proto::message_type type{};
  bytes payload;
};

std::vector<decoded> decode_all(const std::vector<bytes>& frames) {
  auto d = std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<decoded> out;
  for (const bytes& f : frames)
    d->feed(f.data(), f.size(), [&](const proto::frame_view& v) {
      out.push_back({v.type, bytes(v.payload, v.payload + v.payload_bytes)});
    });
  REQUIRE(d->counters().rejected() == 0);
  return out;
}

void check_session(proto::trigger_mode mode) {
  head::head_options o;
  o.sim_part = "straight";
  o.encoder_um_per_count = 50.0;  // 4 counts per 0.2 mm frame
  o.quiet = true;
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  REQUIRE(sim.start() == status::ok);
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sim.setup().scene);
  const std::int32_t pitch_um = static_cast<std::int32_t>(std::lround(sim.setup().pitch_mm * 1000.0));
  head::scan_session_config c;
  REQUIRE(head::make_session_config(o, cal, pitch_um, sim.frames_per_scan(), mode, c).ok());
  c.true_volume_mm3 = sim.true_volume_mm3();
  keeping_sink sink;
  head::head_counters counters;
  auto session = std::make_unique<head::scan_session>();
  session->keep_built_maps(true);
  REQUIRE(session->open(c, sink, counters).ok());

  const std::int32_t frames = sim.frames_per_scan();
  // Frames 1, 2 and 3 (before the part) are lost (rendered, never pushed): they keep their sequence numbers
  // and rows, the scan still ends at the source's last frame.
  const auto lost = [](std::int32_t k) { return k >= 1 && k < 4; };
  const std::int32_t pushed = frames - 3;
  bool ended = false;
  for (std::int32_t k = 0; k < frames; ++k) {
    port::frame_info info;
    head::head_frame img;
    REQUIRE(sim.next_frame(0, info, img) == status::ok);
    if (lost(k)) {
      session->note_dropped(1);
      continue;
    }
    head::frame_meta m;
    m.timestamp_ns = 1000 + k;
    m.encoder_count = 4 * k;  // the head's map starts at Y 0: count 0 at the scan start
    m.exposure_us = 700;
    const result<head::frame_outcome> r = session->push_frame(img, m);
    REQUIRE(r.has_value());
    CHECK(r->chain == status::ok);
    ended = r->scan_ended;
    CHECK(ended == (k == frames - 1));
    CHECK(session->scan_active() == !ended);
  }
  // The analysis runs on its own thread; its measurement and scan-end come when it is done.
  REQUIRE(session->finish_analysis(60000000000LL));
  CHECK(counters.scans_completed == 1);
  CHECK(counters.scans_measured == 1);
  CHECK(counters.profiles_sent == static_cast<std::uint64_t>(pushed));
  CHECK(counters.frames_processed == static_cast<std::uint64_t>(pushed));

  // The host's side: only the messages.
  const std::vector<decoded> msgs = decode_all(sink.frames);
  REQUIRE(msgs.size() == static_cast<std::size_t>(pushed) + 2);
  REQUIRE(msgs[pushed].type == proto::message_type::measurement);
  REQUIRE(msgs[pushed + 1].type == proto::message_type::scan_end);
  const result<proto::scan_end_message> e = proto::decode_scan_end(msgs[pushed + 1].payload.data(), msgs[pushed + 1].payload.size());
  REQUIRE(e.has_value());
  CHECK(e->trigger == mode);
  CHECK(e->frame_count == static_cast<std::uint32_t>(frames));
  CHECK((e->flags & proto::scan_end_flags::measured) != 0);
  CHECK(e->max_gap_um == o.scan.max_gap_um);
  CHECK(e->position_um_q16 == (mode == proto::trigger_mode::encoder ? 50 * 65536 : pitch_um * 65536));

  std::vector<std::int32_t> cells(proto::scan_map_cells(*e));
  const result<depth_map> map = proto::scan_map_create(*e, cells.data(), cells.size());
  REQUIRE(map.has_value());
  map->fill(depth_invalid_um);
  auto b = std::make_unique<depth_map_builder<4096>>();
  REQUIRE(b->begin(*map, proto::scan_map_builder_config(*e)) == status::ok);
  std::vector<proto::profile_point> pts(4096);
  std::vector<profile_point_um> um(4096);
  for (std::int32_t k = 0, i = 0; k < frames; ++k) {
    if (lost(k)) continue;
    REQUIRE(msgs[i].type == proto::message_type::profile);
    const result<proto::profile_header> h = proto::decode_profile(msgs[i].payload.data(), msgs[i].payload.size(), pts.data(), pts.size());
    ++i;
    REQUIRE(h.has_value());
    CHECK(h->sequence == e->first_sequence + static_cast<std::uint32_t>(k));
    CHECK(((h->flags & proto::profile_flags::scan_start) != 0) == (k == 0));
    CHECK(h->dropped_frames_before == (k == 4 ? 3 : 0));
    CHECK(h->exposure_us == 700);
    CHECK(h->timestamp_ns == static_cast<std::uint64_t>(1000 + k));
    CHECK(h->encoder_count == (mode == proto::trigger_mode::encoder ? 4 * k : k));
    REQUIRE(proto::profile_points_um(*h, pts.data(), um.data(), um.size()) == status::ok);
    REQUIRE(proto::push_scan_profile(*b, *e, *h, um.data(), h->point_count).has_value());
  }
  REQUIRE(b->finish() == status::ok);

  const depth_map& mine = session->built_map();
  REQUIRE(mine.width_cells() == map->width_cells());
  REQUIRE(mine.height_cells() == map->height_cells());
  CHECK(mine.dy_um() == map->dy_um());
  CHECK(mine.y0_um() == map->y0_um());
  std::size_t valid = 0, differ = 0;
  for (std::int32_t j = 0; j < mine.height_cells(); ++j)
    for (std::int32_t i = 0; i < mine.width_cells(); ++i) {
      if (mine.at(i, j) != depth_invalid_um) ++valid;
      if (mine.at(i, j) != map->at(i, j)) ++differ;
    }
  CHECK(differ == 0);
  CHECK(valid > static_cast<std::size_t>(mine.width_cells()) * static_cast<std::size_t>(mine.height_cells()) / 2);

  // The measurement: every value present, the straight bead's volume within 3 %.
  std::vector<proto::region_measurement> regions(8);
  const result<proto::measurement_header> mh =
      proto::decode_measurement(msgs[pushed].payload.data(), msgs[pushed].payload.size(), regions.data(), regions.size());
  REQUIRE(mh.has_value());
  REQUIRE(mh->region_count >= 1);
  double volume_mm3 = 0.0;
  for (std::size_t k = 0; k < mh->region_count; ++k) {
    CHECK(regions[k].flags == proto::region_flags::known);
    CHECK(regions[k].min_height_um <= regions[k].mean_height_um);
    CHECK(regions[k].mean_height_um <= regions[k].max_height_um);
    CHECK(regions[k].centroid_z_um > 0);
    volume_mm3 += static_cast<double>(regions[k].volume_um3) * 1e-9;
  }
  CHECK(std::fabs(volume_mm3 - sim.true_volume_mm3()) / sim.true_volume_mm3() < 0.03);

  // An abandoned scan: the next frame starts a new one.
  sim.restart_scan();
  port::frame_info info;
  head::head_frame img;
  REQUIRE(sim.next_frame(0, info, img) == status::ok);
  REQUIRE(session->push_frame(img, head::frame_meta{}).has_value());
  session->abandon();
  CHECK_FALSE(session->scan_active());
  sink.frames.clear();
  REQUIRE(session->push_frame(img, head::frame_meta{}).has_value());
  const std::vector<decoded> again = decode_all(sink.frames);
  REQUIRE(again.size() == 1);
  const result<proto::profile_header> h = proto::decode_profile(again[0].payload.data(), again[0].payload.size(), pts.data(), pts.size());
  REQUIRE(h.has_value());
  CHECK((h->flags & proto::profile_flags::scan_start) != 0);
  CHECK(h->sequence == e->first_sequence + static_cast<std::uint32_t>(frames) + 1);
  session->abandon();
  CHECK(session->finish_analysis(60000000000LL));
}

TEST_CASE("scan session: timed trigger, the host's map from the messages is the session's") {
  check_session(proto::trigger_mode::free_run);
}

TEST_CASE("scan session: encoder trigger, the host's map from the messages is the session's") {
  check_session(proto::trigger_mode::encoder);
}

TEST_CASE("sim source: an unknown part name is an error, not the dots") {
  head::head_options o;
  o.sim_part = "cube";
  head::sim_source sim;
  const io::outcome r = sim.open(o);
  CHECK(r.code == status::invalid_argument);
  CHECK(r.error.find("unknown part 'cube'") != std::string::npos);
}

TEST_CASE("scan session: thresholds the extractor refuses are refused; others wait for the next scan") {
  head::head_options o;
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  head::scan_session_config c;
  REQUIRE(head::make_session_config(o, sim::exact_sensor_calibration(sim.setup().scene), 200, 4,
                                    proto::trigger_mode::free_run, c)
              .ok());
  keeping_sink sink;
  head::head_counters counters;
  auto session = std::make_unique<head::scan_session>();
  REQUIRE(session->open(c, sink, counters).ok());
  proto::extraction_thresholds t = session->thresholds();
  CHECK(t.gradient_threshold_dn == c.chain.extraction.gradient_threshold_dn);
  proto::extraction_thresholds bad = t;
  bad.max_region_width_px = 1;  // below the extractor's minimum
  CHECK(session->check_thresholds(bad) == status::invalid_argument);
  t.gradient_threshold_dn = 30;
  CHECK(session->check_thresholds(t) == status::ok);
  session->set_thresholds(t);
  CHECK(session->thresholds() == t);
}

// Bytes per profile with X and Z-only (--profile-format z, samples of z_pitch_um, --z-pitch-um,
// 0: the sensor's own), the same frames through two sessions (cells of cell_um, --cell-um): 16 frames from the middle of the scan of `part_name` at 640 x 480 (the head's
// simulator) or through a 1280 x 256 window (sim::roi_calib_scene); the Z-only session's map,
// rebuilt by a host from its messages alone, is its own.
void check_profile_forms(const char* part_name, std::int32_t width_px, std::int32_t cell_um = 100,
                         std::int32_t z_pitch_um = 0) {
  sim::scan_part_kind kind{};
  REQUIRE(sim::part_kind_from_string(part_name, kind) == status::ok);
  const sim::scan_part part = sim::make_part(kind);
  const sim::calib_scene scene = width_px == 640 ? sim::default_calib_scene() : sim::roi_calib_scene(width_px, 256);
  sim::scan_setup setup = sim::default_scan_setup(part, 0.2, scene);
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(scene);
  constexpr std::int32_t frames = 16;
  head::head_options o;
  o.quiet = true;
  o.scan.cell_um = cell_um;
  o.z_pitch_um = z_pitch_um;
  head::scan_session_config c;
  REQUIRE(head::make_session_config(o, cal, 200, frames, proto::trigger_mode::free_run, c).ok());
  if (z_pitch_um > 0) CHECK(c.z_pitch_um == z_pitch_um);
  keeping_sink sinks[2];
  head::head_counters counters[2];
  std::unique_ptr<head::scan_session> sessions[2];
  for (int f = 0; f < 2; ++f) {
    c.z_only_profiles = f == 1;
    sessions[f] = std::make_unique<head::scan_session>();
    sessions[f]->keep_built_maps(true);
    REQUIRE(sessions[f]->open(c, sinks[f], counters[f]).ok());
  }
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(scene.width_px) * static_cast<std::size_t>(scene.height_px));
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(scene.width_px));
  auto ws = std::make_unique<sim::scan_workspace>();
  const std::int32_t first = setup.frame_count / 2 - frames / 2;
  std::size_t points = 0;
  for (std::int32_t k = 0; k < frames; ++k) {
    const mutable_image_view<std::uint8_t> v{pixels.data(), scene.width_px, scene.height_px, scene.width_px, 8};
    REQUIRE(sim::render_scan_frame(setup, part, first + k, v, truth.data(), truth.size(), *ws) == status::ok);
    for (int f = 0; f < 2; ++f) {
      const result<head::frame_outcome> r = sessions[f]->push_frame(
          *image_view<std::uint8_t>::create(pixels.data(), scene.width_px, scene.height_px, scene.width_px, 8),
          head::frame_meta{});
      REQUIRE(r.has_value());
      CHECK(r->chain == status::ok);
    }
  }
  for (int f = 0; f < 2; ++f) REQUIRE(sessions[f]->finish_analysis(60000000000LL));  // the scan-ends
  // The host's map from the Z-only messages.
  const std::vector<decoded> msgs = decode_all(sinks[1].frames);
  REQUIRE(msgs.size() == frames + 2);
  const result<proto::scan_end_message> e = proto::decode_scan_end(msgs[frames + 1].payload.data(), msgs[frames + 1].payload.size());
  REQUIRE(e.has_value());
  CHECK(e->max_gap_um == c.z_pitch_um);
  std::vector<std::int32_t> cells(proto::scan_map_cells(*e));
  const result<depth_map> map = proto::scan_map_create(*e, cells.data(), cells.size());
  REQUIRE(map.has_value());
  auto b = std::make_unique<depth_map_builder<4096>>();
  REQUIRE(b->begin(*map, proto::scan_map_builder_config(*e)) == status::ok);
  std::vector<proto::profile_point> pts(4096);
  std::vector<profile_point_um> um(4096);
  for (std::int32_t k = 0; k < frames; ++k) {
    const result<proto::profile_header> h = proto::decode_profile(msgs[k].payload.data(), msgs[k].payload.size(), pts.data(), pts.size());
    REQUIRE(h.has_value());
    CHECK(!h->has_x());
    CHECK(h->x_scale_nm == static_cast<std::uint32_t>(c.z_pitch_um) * 1000u);
    points += h->point_count;
    REQUIRE(proto::profile_points_um(*h, pts.data(), um.data(), um.size()) == status::ok);
    REQUIRE(proto::push_scan_profile(*b, *e, *h, um.data(), h->point_count).has_value());
  }
  REQUIRE(b->finish() == status::ok);
  // The points' own spacing with X: their extent over their number, per profile.
  double spacing_um = 0.0;
  const std::vector<decoded> xmsgs = decode_all(sinks[0].frames);
  for (std::int32_t k = 0; k < frames; ++k) {
    const result<proto::profile_header> h = proto::decode_profile(xmsgs[k].payload.data(), xmsgs[k].payload.size(), pts.data(), pts.size());
    REQUIRE(h.has_value());
    REQUIRE(proto::profile_points_um(*h, pts.data(), um.data(), um.size()) == status::ok);
    std::int32_t lo = INT32_MAX, hi = INT32_MIN, nv = 0;
    for (std::size_t i = 0; i < h->point_count; ++i)
      if (um[i].z_um != depth_invalid_um) {
        lo = std::min(lo, um[i].x_um);
        hi = std::max(hi, um[i].x_um);
        ++nv;
      }
    if (nv > 1) spacing_um += static_cast<double>(hi - lo) / (nv - 1) / frames;
  }
  const depth_map& mine = sessions[1]->built_map();
  std::size_t valid = 0, differ = 0;
  for (std::int32_t j = 0; j < mine.height_cells(); ++j)
    for (std::int32_t i = 0; i < mine.width_cells(); ++i) {
      if (mine.at(i, j) != depth_invalid_um) ++valid;
      if (mine.at(i, j) != map->at(i, j)) ++differ;
    }
  CHECK(differ == 0);
  CHECK(valid > static_cast<std::size_t>(mine.width_cells()) * frames / 2);
  const double xz = static_cast<double>(counters[0].profile_bytes) / frames;
  const double z = static_cast<double>(counters[1].profile_bytes) / frames;
  MESSAGE(width_px << " px, " << std::string(part_name) << ", map " << mine.width_cells() << " cells of " << mine.dx_um()
                   << " um, Z-only pitch " << c.z_pitch_um << " um: X and Z " << xz << " bytes per profile, Z-only "
                   << z << " (" << 100.0 * z / xz << " %, " << static_cast<double>(points) / frames
                   << " samples per profile, the points " << spacing_um << " um apart); encode + queue "
                   << 1e-3 * static_cast<double>(counters[0].send_ns) / frames << " / "
                   << 1e-3 * static_cast<double>(counters[1].send_ns) / frames << " us per frame");
  // Each Z-only profile is 48 header bytes and 2 per cell sent, framed (10 bytes, COBS).
  CHECK(z >= 48.0 + 10.0 + 2.0 * static_cast<double>(points) / frames);
  CHECK(z < xz);
  // The default pitch is the sensor's own sampling: the points' spacing on the part (mostly the
  // platform) within 3 %, and about half the bytes.
  if (z_pitch_um == 0) {
    CHECK(std::fabs(c.z_pitch_um - spacing_um) < 0.03 * spacing_um);
    CHECK(z <= 0.55 * xz);
  }
}

TEST_CASE("scan session: Z-only profiles at 640 and 1280 px, two parts: the host's map is the session's; bytes") {
  SUBCASE("640 straight") { check_profile_forms("straight", 640); }
  SUBCASE("640 dots") { check_profile_forms("dots", 640); }
  SUBCASE("1280 straight") { check_profile_forms("straight", 1280); }
  SUBCASE("1280 dots") { check_profile_forms("dots", 1280); }
  SUBCASE("640 straight, cells of 160 um") { check_profile_forms("straight", 640, 160); }
  SUBCASE("640 dots, --z-pitch-um 100: the map's own cells (its rows)") { check_profile_forms("dots", 640, 100, 100); }
  SUBCASE("1280 straight, --z-pitch-um 37") { check_profile_forms("straight", 1280, 100, 37); }
}

// ---------------------------------------------------------------------------------------------
// Bit depths: the same scene at 8, 12 and 16 bits through the session.
// ---------------------------------------------------------------------------------------------

/// What one scan at a bit depth gave, against the simulator's truth.
struct depth_run {
  double rms_um = 0.0;        ///< profile Z against the truth surface, where the surface is smooth
  std::size_t compared = 0;   ///< points compared
  std::size_t points = 0;     ///< valid points sent
  double volume_mm3 = 0.0;    ///< the measurement's total
  double true_volume_mm3 = 0.0;
};

/// Z of the truth surface at world X (um), interpolated between the two truth columns around
/// it; false where they are missing, occluded, more than 3 columns apart or step by more than
/// 50 um (the bead's flanks: there the error is the stripe's, not the depth's).
bool truth_z_um(const std::vector<std::pair<double, double>>& t, double x_um, double& z_um) {
  auto it = std::lower_bound(t.begin(), t.end(), std::make_pair(x_um, -1e300));
  if (it == t.begin() || it == t.end()) return false;
  const auto& b = *it;
  const auto& a = *(it - 1);
  if (b.first - a.first > 300.0 || std::fabs(b.second - a.second) > 50.0) return false;
  const double f = (x_um - a.first) / (b.first - a.first);
  z_um = a.second + f * (b.second - a.second);
  return true;
}

/// One scan of the straight bead at `bits`; `transparent`: the bead's substrate reflection at
/// half the stripe, measured as the head does with --material transparent (leading-edge policy,
/// the reflection taken out).
depth_run run_at_bits(int bits, bool transparent = false) {
  head::head_options o;
  o.sim_part = "straight";
  if (transparent) {
    o.sim_reflection = 0.5;
    o.scan.transparent = true;
  }
  o.sim_bits = bits;
  o.sim_pitch_mm = 1.0;  // 25 frames: light enough for CI (the volume still within 1 %)
  o.sim_seed = 7;        // the same noise at every depth
  o.quiet = true;
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  REQUIRE(sim.bit_depth() == bits);
  REQUIRE(sim.start() == status::ok);
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sim.setup().scene);
  const std::int32_t pitch_um = static_cast<std::int32_t>(std::lround(sim.setup().pitch_mm * 1000.0));
  head::scan_session_config c;
  REQUIRE(head::make_session_config(o, cal, pitch_um, sim.frames_per_scan(), proto::trigger_mode::free_run, c, bits)
              .ok());
  // The levels in the frame's DN: the 8-bit defaults x 2^(bits - 8).
  const extractor_config d8 = head::head_scan_defaults().extraction;
  CHECK(c.bit_depth == bits);
  CHECK(c.chain.extraction.gradient_threshold_dn == d8.gradient_threshold_dn << (bits - 8));
  CHECK(c.chain.extraction.k_min_dn == d8.k_min_dn << (bits - 8));
  keeping_sink sink;
  head::head_counters counters;
  auto session = std::make_unique<head::scan_session>();
  REQUIRE(session->open(c, sink, counters).ok());
  CHECK(session->bit_depth() == bits);
  CHECK(session->max_level_dn() == (1u << bits) - 1u);
  CHECK(session->thresholds().gradient_threshold_dn == d8.gradient_threshold_dn << (bits - 8));

  depth_run out;
  out.true_volume_mm3 = sim.true_volume_mm3();
  double sum2 = 0.0;
  std::vector<proto::profile_point> pts(4096);
  std::vector<profile_point_um> um(4096);
  std::vector<std::pair<double, double>> truth;  // (X, Z) um of the frame's lit, seen columns
  for (std::int32_t k = 0; k < sim.frames_per_scan(); ++k) {
    port::frame_info info;
    head::head_frame img;
    REQUIRE(sim.next_frame(0, info, img) == status::ok);
    REQUIRE(img.wide == (bits > 8));
    REQUIRE(img.bit_depth() == bits);
    truth.clear();
    for (const sim::scan_column_truth& t : sim.last_truth())
      if (t.present && !t.occluded && t.crossings == 1) truth.emplace_back(t.world_mm[0] * 1000.0, t.world_mm[2] * 1000.0);
    std::sort(truth.begin(), truth.end());
    const std::size_t before = sink.frames.size();
    const result<head::frame_outcome> r = session->push_frame(img, head::frame_meta{});
    REQUIRE(r.has_value());
    CHECK(r->chain == status::ok);
    const std::vector<decoded> msgs = decode_all({sink.frames[before]});
    REQUIRE(msgs.size() == 1);
    REQUIRE(msgs[0].type == proto::message_type::profile);
    const result<proto::profile_header> h =
        proto::decode_profile(msgs[0].payload.data(), msgs[0].payload.size(), pts.data(), pts.size());
    REQUIRE(h.has_value());
    REQUIRE(proto::profile_points_um(*h, pts.data(), um.data(), um.size()) == status::ok);
    for (std::size_t i = 0; i < h->point_count; ++i) {
      if (um[i].z_um == depth_invalid_um) continue;
      ++out.points;
      double z = 0.0;
      if (!truth_z_um(truth, um[i].x_um, z)) continue;
      sum2 += (um[i].z_um - z) * (um[i].z_um - z);
      ++out.compared;
    }
  }
  REQUIRE(session->finish_analysis(60000000000LL));  // the measurement and scan-end come from the analysis thread
  CHECK(counters.scans_completed == 1);
  out.rms_um = out.compared > 0 ? std::sqrt(sum2 / static_cast<double>(out.compared)) : 1e9;
  const std::vector<decoded> all = decode_all(sink.frames);
  REQUIRE(all.size() >= 2);
  REQUIRE(all[all.size() - 2].type == proto::message_type::measurement);
  std::vector<proto::region_measurement> regions(8);
  const result<proto::measurement_header> mh = proto::decode_measurement(
      all[all.size() - 2].payload.data(), all[all.size() - 2].payload.size(), regions.data(), regions.size());
  REQUIRE(mh.has_value());
  for (std::size_t k = 0; k < mh->region_count; ++k) out.volume_mm3 += static_cast<double>(regions[k].volume_um3) * 1e-9;
  return out;
}

TEST_CASE("scan session: the same scene at 8, 12 and 16 bits gives the same profile, against the simulator's truth") {
  const depth_run r8 = run_at_bits(8);
  const depth_run r12 = run_at_bits(12);
  const depth_run r16 = run_at_bits(16);
  for (const depth_run* r : {&r8, &r12, &r16}) {
    MESSAGE("points " << r->points << ", compared " << r->compared << ", Z RMS " << r->rms_um << " um, volume "
                      << r->volume_mm3 << " mm3 (true " << r->true_volume_mm3 << ")");
    // Most of the sent points lie on smooth surface (substrate and bead top).
    CHECK(r->compared > r->points / 2);
    // Sub-pixel noise: 2 DN (8-bit) noise on a 180 DN stripe is a few hundredths of a pixel,
    // about 10 um of Z here; a frame read at the wrong depth or levels in the wrong DN moves
    // points by pixels (hundreds of um) or loses them.
    CHECK(r->rms_um < 15.0);
    CHECK(std::fabs(r->volume_mm3 - r->true_volume_mm3) / r->true_volume_mm3 < 0.03);
  }
  // The same geometry: the deeper frames find the same points, as accurately (finer
  // quantisation, the same noise in 8-bit terms).
  for (const depth_run* r : {&r12, &r16}) {
    CHECK(std::fabs(static_cast<double>(r->points) - static_cast<double>(r8.points)) <= 0.01 * r8.points);
    CHECK(r->rms_um < 1.2 * r8.rms_um + 1.0);
    CHECK(std::fabs(r->volume_mm3 - r8.volume_mm3) / r8.volume_mm3 < 0.01);
  }
}

TEST_CASE("scan session: a transparent bead's reflection is taken out the same at 8 and 12 bits") {
  const depth_run r8 = run_at_bits(8, true);
  const depth_run r12 = run_at_bits(12, true);
  for (const depth_run* r : {&r8, &r12}) {
    MESSAGE("transparent: points " << r->points << ", compared " << r->compared << ", Z RMS " << r->rms_um
                                   << " um, volume " << r->volume_mm3 << " mm3 (true " << r->true_volume_mm3 << ")");
    CHECK(r->compared > r->points / 2);
    CHECK(r->rms_um < 15.0);
    CHECK(std::fabs(r->volume_mm3 - r->true_volume_mm3) / r->true_volume_mm3 < 0.03);
  }
  CHECK(std::fabs(static_cast<double>(r12.points) - static_cast<double>(r8.points)) <= 0.01 * r8.points);
  CHECK(r12.rms_um < 1.2 * r8.rms_um + 1.0);
  CHECK(std::fabs(r12.volume_mm3 - r8.volume_mm3) / r8.volume_mm3 < 0.01);
}

TEST_CASE("scan session: a frame of another depth than the session's is refused, nothing sent") {
  head::head_options o;
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  head::scan_session_config c;
  REQUIRE(head::make_session_config(o, sim::exact_sensor_calibration(sim.setup().scene), 200, 4,
                                    proto::trigger_mode::free_run, c, 12)
              .ok());
  keeping_sink sink;
  head::head_counters counters;
  head::scan_session session;
  REQUIRE(session.open(c, sink, counters).ok());
  std::vector<std::uint8_t> p8(640 * 480, 6);
  std::vector<std::uint16_t> p16(640 * 480, 96);
  CHECK(session.push_frame(image_view<std::uint8_t>(p8.data(), 640, 480, 640, 8), head::frame_meta{}).error() ==
        status::bad_format);
  CHECK(session.push_frame(image_view<std::uint16_t>(p16.data(), 640, 480, 640, 16), head::frame_meta{}).error() ==
        status::bad_format);
  CHECK(sink.frames.empty());
  const result<head::frame_outcome> r =
      session.push_frame(image_view<std::uint16_t>(p16.data(), 640, 480, 640, 12), head::frame_meta{});
  REQUIRE(r.has_value());
  CHECK(sink.frames.size() == 1);
  // A K given on the command line is in the frame's DN already: not scaled.
  o.k_given = true;
  o.scan.extraction.k_mode = threshold_mode::fixed;
  o.scan.extraction.gradient_threshold_dn = 200;
  REQUIRE(head::make_session_config(o, sim::exact_sensor_calibration(sim.setup().scene), 200, 4,
                                    proto::trigger_mode::free_run, c, 12)
              .ok());
  CHECK(c.chain.extraction.gradient_threshold_dn == 200);
  CHECK(c.chain.extraction.k_min_dn == head::head_scan_defaults().extraction.k_min_dn * 16);
}

// ---------------------------------------------------------------------------------------------
// Sources: holding several frames, the folder's depths.
// ---------------------------------------------------------------------------------------------

/// A copy of a frame's pixels (as 16-bit values).
std::vector<std::uint16_t> pixels_of(const head::head_frame& f) {
  std::vector<std::uint16_t> v;
  for (std::int32_t y = 0; y < f.height_px(); ++y)
    for (std::int32_t x = 0; x < f.width_px(); ++x) v.push_back(f.wide ? f.image16.at(x, y) : f.image8.at(x, y));
  return v;
}

/// Holds 3 frames of `src`, checks buffer_full, releases one out of order, and that every held
/// frame still has the pixels it was delivered with after the others came.
void check_holding(head::scan_source& src) {
  REQUIRE(src.hold_frames(0) == status::invalid_argument);
  REQUIRE(src.hold_frames(src.max_held_frames() + 1) == status::invalid_argument);
  REQUIRE(src.hold_frames(3) == status::ok);
  REQUIRE(src.start() == status::ok);
  CHECK(src.hold_frames(2) == status::out_of_order);
  port::frame_info info;
  head::head_frame f[4];
  std::vector<std::uint16_t> copy[4];
  for (int k = 0; k < 3; ++k) {
    REQUIRE(src.next_frame(0, info, f[k]) == status::ok);
    copy[k] = pixels_of(f[k]);
  }
  CHECK(f[0].slot != f[1].slot);
  CHECK(f[1].slot != f[2].slot);
  CHECK(f[0].slot != f[2].slot);
  CHECK(src.frames_held() == 3);
  CHECK(src.next_frame(0, info, f[3]) == status::buffer_full);
  src.release_frame(f[1].slot);
  CHECK(src.frames_held() == 2);
  REQUIRE(src.next_frame(0, info, f[3]) == status::ok);
  CHECK(f[3].slot == f[1].slot);
  copy[3] = pixels_of(f[3]);
  CHECK(copy[3] != copy[2]);  // another frame (the check below can fail)
  CHECK(pixels_of(f[0]) == copy[0]);
  CHECK(pixels_of(f[2]) == copy[2]);
  CHECK(pixels_of(f[3]) == copy[3]);
  REQUIRE(src.stop() == status::ok);
  CHECK(src.frames_held() == 0);
}

TEST_CASE("sim source: holds N frames at once, rendered at 12 bits or replayed") {
  for (bool prerender : {false, true}) {
    INFO("prerender " << prerender);
    head::head_options o;
    o.sim_bits = 12;
    o.sim_pitch_mm = 2.0;  // few frames
    o.sim_prerender = prerender;
    head::sim_source sim;
    REQUIRE(sim.open(o).ok());
    CHECK(sim.bit_depth() == 12);
    check_holding(sim);
  }
  head::head_options o;
  o.sim_bits = 9;
  head::sim_source sim;
  const io::outcome r = sim.open(o);
  CHECK(r.code == status::invalid_argument);
  CHECK(r.error.find("sim-bits") != std::string::npos);
}

std::string folder_dir(const std::string& name) {
  const std::string d = std::string(RIDGELINE_HEAD_TEST_WORK_DIR) + "/" + name;
  REQUIRE(std::system(("rm -rf '" + d + "' && mkdir -p '" + d + "'").c_str()) == 0);
  return d;
}

/// frame_<k>.pgm of w x h, every pixel k * 37 + x (mod maxval + 1).
void write_frame(const std::string& dir, int k, std::int32_t w, std::int32_t h, std::uint32_t maxval) {
  const std::string path = dir + "/frame_" + std::to_string(k) + ".pgm";
  if (maxval < 256) {
    std::vector<std::uint8_t> p(static_cast<std::size_t>(w * h));
    for (std::int32_t i = 0; i < w * h; ++i) p[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>((k * 37 + i % w) % (maxval + 1));
    REQUIRE(io::write_pgm_file(path, image_view<std::uint8_t>(p.data(), w, h, w, 8), maxval).ok());
  } else {
    std::vector<std::uint16_t> p(static_cast<std::size_t>(w * h));
    for (std::int32_t i = 0; i < w * h; ++i) p[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>((k * 37 + i % w) % (maxval + 1));
    REQUIRE(io::write_pgm_file(path, image_view<std::uint16_t>(p.data(), w, h, w, 16), maxval).ok());
  }
}

TEST_CASE("folder source: 8 and 16-bit PGMs, one depth and size per folder, frames held") {
  for (std::uint32_t maxval : {255u, 1023u, 4095u, 65535u}) {
    INFO("maxval " << maxval);
    const std::string d = folder_dir("folder_" + std::to_string(maxval));
    for (int k = 0; k < 5; ++k) write_frame(d, k, 16, 8, maxval);
    head::folder_source f;
    REQUIRE(f.open(d).ok());
    const int bits = io::bit_depth_for_maxval(maxval);
    CHECK(f.bit_depth() == bits);
    CHECK(f.width_px() == 16);
    CHECK(f.height_px() == 8);
    CHECK(f.frames_per_scan() == 5);
    REQUIRE(f.start() == status::ok);
    port::frame_info info;
    head::head_frame fr;
    REQUIRE(f.next_frame(0, info, fr) == status::ok);
    CHECK(fr.wide == (maxval > 255));
    CHECK(fr.bit_depth() == bits);
    CHECK(pixels_of(fr)[3] == 3);
    REQUIRE(f.next_frame(0, info, fr) == status::ok);
    CHECK(pixels_of(fr)[3] == (37 + 3) % (maxval + 1));
    REQUIRE(f.stop() == status::ok);
    check_holding(f);
  }
  // Mixed depths and sizes: open() fails naming the first file that differs.
  const std::string mixed = folder_dir("folder_mixed_depth");
  write_frame(mixed, 0, 16, 8, 4095);
  write_frame(mixed, 1, 16, 8, 4095);
  write_frame(mixed, 2, 16, 8, 255);
  head::folder_source f1;
  io::outcome r = f1.open(mixed);
  CHECK(r.code == status::bad_format);
  CHECK(r.error.find("frame_2.pgm: 8-bit (maxval 255)") != std::string::npos);
  CHECK(r.error.find("same depth") != std::string::npos);
  const std::string sized = folder_dir("folder_mixed_size");
  write_frame(sized, 0, 16, 8, 65535);
  write_frame(sized, 1, 16, 9, 65535);
  head::folder_source f2;
  r = f2.open(sized);
  CHECK(r.code == status::bad_format);
  CHECK(r.error.find("frame_1.pgm: 16 x 9 px") != std::string::npos);
  CHECK(r.error.find("same size") != std::string::npos);
  // A file that changes after open() is a lost frame, named.
  const std::string later = folder_dir("folder_later");
  write_frame(later, 0, 16, 8, 4095);
  write_frame(later, 1, 16, 8, 4095);
  head::folder_source f3;
  REQUIRE(f3.open(later).ok());
  write_frame(later, 1, 16, 8, 1023);
  REQUIRE(f3.start() == status::ok);
  port::frame_info info;
  head::head_frame fr;
  CHECK(f3.next_frame(0, info, fr) == status::ok);
  CHECK(f3.next_frame(0, info, fr) == status::bad_format);
  CHECK(std::string(f3.last_error()).find("frame_1.pgm: 10-bit") != std::string::npos);
  CHECK(f3.frames_held() == 0);
}

}  // namespace ridgeline_test_scan_session

namespace ridgeline_test_scan_session {

/// The scan-ends among `frames`, in arrival order: (scan_id, measured).
std::vector<std::pair<std::uint32_t, bool>> scan_ends(const std::vector<bytes>& frames) {
  std::vector<std::pair<std::uint32_t, bool>> out;
  for (const decoded& d : decode_all(frames))
    if (d.type == proto::message_type::scan_end) {
      const result<proto::scan_end_message> e = proto::decode_scan_end(d.payload.data(), d.payload.size());
      REQUIRE(e.has_value());
      out.emplace_back(e->scan_id, (e->flags & proto::scan_end_flags::measured) != 0);
    }
  return out;
}

TEST_CASE("scan session: a scan ending while the analysis of the one before runs goes out unmeasured after it, or waits when allowed") {
  head::head_options o;
  o.quiet = true;
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  REQUIRE(sim.start() == status::ok);
  head::scan_session_config c;
  constexpr std::int32_t fps = 8;
  REQUIRE(head::make_session_config(o, sim::exact_sensor_calibration(sim.setup().scene), 200, fps,
                                    proto::trigger_mode::free_run, c)
              .ok());
  keeping_sink sink;
  head::head_counters counters;
  auto session = std::make_unique<head::scan_session>();
  REQUIRE(session->open(c, sink, counters).ok());
  auto push_scan = [&] {
    for (std::int32_t k = 0; k < fps; ++k) {
      port::frame_info info;
      head::head_frame img;
      REQUIRE(sim.next_frame(0, info, img) == status::ok);
      REQUIRE(session->push_frame(img, head::frame_meta{}).has_value());
    }
  };
  // Scan 0 goes to the analysis, which is held: scan 1 finds it busy and is not measured; its
  // scan-end waits for scan 0's, so that they keep the scans' order.
  session->hold_analysis(true);
  push_scan();
  CHECK(session->analyses_in_flight() == 1);
  CHECK(session->analysing());
  push_scan();
  CHECK(counters.scans_analysis_busy == 1);
  CHECK(counters.scans_completed == 0);
  CHECK(session->analyses_in_flight() == 2);
  CHECK(counters.frames_processed == 2 * fps);
  CHECK(scan_ends(sink.frames).empty());
  session->hold_analysis(false);
  REQUIRE(session->finish_analysis(60000000000LL));
  CHECK_FALSE(session->analysing());
  CHECK(session->analyses_in_flight() == 0);
  CHECK(counters.scans_completed == 2);
  CHECK(counters.scans_unmeasured == 1);
  // Scan 0's analysis ran (the plane before the part: no region, but measured), then scan 1.
  CHECK(scan_ends(sink.frames) == std::vector<std::pair<std::uint32_t, bool>>{{0, true}, {1, false}});
  CHECK(counters.scans_measured == 1);

  // Allowed to wait (the head: while its frame queue has room): scan 3 waits for scan 2's
  // analysis (released by the wait itself here) and is measured.
  sink.frames.clear();
  struct waiter {
    head::scan_session* s;
    int calls = 0;
  } w{session.get()};
  session->set_wait_callback(
      [](void* p) {
        waiter& x = *static_cast<waiter*>(p);
        if (x.calls++ == 0) x.s->hold_analysis(false);
        return true;
      },
      &w);
  session->hold_analysis(true);
  push_scan();
  push_scan();
  REQUIRE(session->finish_analysis(60000000000LL));
  CHECK(w.calls >= 1);
  CHECK(counters.scans_analysis_waited == 1);
  CHECK(counters.scans_analysis_busy == 1);  // unchanged
  CHECK(scan_ends(sink.frames) == std::vector<std::pair<std::uint32_t, bool>>{{2, true}, {3, true}});
  CHECK(counters.scans_completed == 4);
  CHECK(counters.scans_measured + counters.scans_unmeasured == counters.scans_completed);
}

TEST_CASE("scan session --preview-dir: every measured scan's picture is written or counted as dropped") {
  head::head_options o;
  o.sim_part = "straight";
  o.preview_dir = std::string(RIDGELINE_HEAD_TEST_WORK_DIR) + "/session_preview";
  std::error_code ec;
  std::filesystem::remove_all(o.preview_dir, ec);
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  REQUIRE(sim.start() == status::ok);
  const std::int32_t pitch_um = static_cast<std::int32_t>(std::lround(sim.setup().pitch_mm * 1000.0));
  head::scan_session_config c;
  REQUIRE(head::make_session_config(o, sim::exact_sensor_calibration(sim.setup().scene), pitch_um, 30,
                                    proto::trigger_mode::free_run, c)
              .ok());
  CHECK(c.preview_dir == o.preview_dir);
  keeping_sink sink;
  head::head_counters counters;
  auto session = std::make_unique<head::scan_session>();
  REQUIRE(session->open(c, sink, counters).ok());
  REQUIRE(session->previews() != nullptr);
  // Four scans of 30 frames back to back: perhaps faster than pictures are drawn (some dropped).
  for (std::int32_t k = 0; k < 4 * 30; ++k) {
    port::frame_info info;
    head::head_frame img;
    REQUIRE(sim.next_frame(0, info, img) == status::ok);
    REQUIRE(session->push_frame(img, head::frame_meta{}).has_value());
  }
  REQUIRE(session->finish_analysis(std::int64_t{20} * 1000000000));
  session->previews()->drain();
  const std::uint64_t measured = counters.scans_measured;
  CHECK(counters.scans_completed == 4);
  CHECK(measured >= 1);
  const head::preview_writer& w = *session->previews();
  CHECK(w.failed() == 0);
  CHECK(w.written() >= 1);
  CHECK(w.written() + w.dropped() == measured);
  std::uint64_t files = 0;
  for (std::uint32_t id = 0; id < 4; ++id) files += std::filesystem::is_regular_file(o.preview_dir + "/scan_" + std::to_string(id) + ".png") ? 1 : 0;
  CHECK(files == w.written());
  // Without the option there is no writer.
  head::head_options plain;
  head::scan_session_config c2;
  REQUIRE(head::make_session_config(plain, sim::exact_sensor_calibration(sim.setup().scene), pitch_um, 30,
                                    proto::trigger_mode::free_run, c2)
              .ok());
  auto s2 = std::make_unique<head::scan_session>();
  REQUIRE(s2->open(c2, sink, counters).ok());
  CHECK(s2->previews() == nullptr);
}

}  // namespace ridgeline_test_scan_session
