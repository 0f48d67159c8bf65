// ridgeline-head: the scan session (scan_session.hpp).
#include "scan_session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "preview_writer.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/region_encoder.hpp"
#include "ridgeline/proto/scan_map.hpp"

namespace ridgeline::head {
namespace {

using port::monotonic_now_ns;

constexpr std::int32_t max_line_px = 2048;
constexpr std::size_t max_lines = 4096;
constexpr std::size_t max_width_cells = static_cast<std::size_t>(max_map_width_cells);
constexpr std::size_t max_regions = 64;

/// The measuring chain (measure/scan_volume.hpp).
using chain_type = scan_volume<std::uint8_t, max_line_px, max_lines, max_width_cells, 16384, 4096>;

}  // namespace

struct scan_session::state {
  scan_session_config cfg{};
  chain_type chain;
  std::vector<std::int32_t> cells;
  std::vector<std::uint8_t> mask;
  depth_map map{};
  std::vector<std::int32_t> built_cells;
  scan_region regions[max_regions];
  proto::region_measurement wire_regions[max_regions];
  std::vector<std::uint8_t> tx;              // one encoded frame
  std::vector<proto::profile_point> points;  // one profile's points, in counts
  std::vector<profile_point_um> sent;        // the same as a receiver reads them, um

  bool thresholds_dirty = false;
  proto::extraction_thresholds next_thresholds{};
  std::uint32_t scan_id = 0;
  std::uint32_t sequence = 0;  // next profile's sequence
  std::uint32_t first_sequence = 0;
  std::int32_t index = 0;      // frames of the scan so far
  std::uint32_t last_sequence = 0;
  std::uint64_t last_timestamp_ns = 0;
};

io::outcome make_session_config(const head_options& o, const calib::sensor_calibration& cal, std::int32_t pitch_um,
                                std::int32_t frames_per_scan, proto::trigger_mode trigger, scan_session_config& out) {
  out = scan_session_config{};
  // The chain's configuration, the way every driver sets a scan up (measure/scan_plan.hpp).
  scan_settings st = o.scan;
  st.pitch_um = pitch_um;
  st.encoder_um_per_count_q16 = static_cast<std::int64_t>(std::llround(o.encoder_um_per_count * 65536.0));
  if (validate(st) != status::ok) return io::outcome::failure(status::invalid_argument, "the scan settings are out of range");
  // X over the platform the camera sees, one row per frame.
  const result<scan_map_plan> plan = plan_scan_map(cal, st.cell_um, frames_per_scan, pitch_um, max_map_width_cells);
  if (!plan) {
    switch (plan.error()) {
      case status::not_found: return io::outcome::failure(plan.error(), "the calibration does not see the platform");
      case status::too_large:
        return io::outcome::failure(plan.error(), "the platform is wider than " + std::to_string(max_map_width_cells) +
                                                " cells of " + std::to_string(st.cell_um) + " um: use a larger --cell-um");
      case status::invalid_argument:
        return io::outcome::failure(plan.error(), "a scan needs at least one frame and a pitch of at least 1 um");
      default: return io::outcome::failure(plan.error(), "the calibration's view of the platform is out of range");
    }
  }
  out.cal = cal;
  out.map_width_cells = plan->width_cells;
  out.map_x0_um = plan->x0_um;
  out.cell_x_um = plan->dx_um;
  out.row_um = plan->dy_um;
  out.frames_per_scan = frames_per_scan;
  out.trigger = trigger;
  out.quiet = o.quiet;
  out.preview_dir = o.preview_dir;
  out.chain = make_scan_volume_config(st);
  return {};
}

scan_session::scan_session() = default;
scan_session::~scan_session() = default;

io::outcome scan_session::open(const scan_session_config& c, port::message_sink& sink, head_counters& counters) {
  if (c.map_width_cells <= 0 || c.map_width_cells > static_cast<std::int32_t>(max_width_cells))
    return io::outcome::failure(status::too_large, "the depth map is " + std::to_string(c.map_width_cells) +
                                                   " cells wide, at most " + std::to_string(max_width_cells));
  if (c.frames_per_scan <= 0) return io::outcome::failure(status::invalid_argument, "a scan needs at least one frame");
  s_ = std::make_unique<state>();
  state& s = *s_;
  s.cfg = c;
  s.cells.assign(static_cast<std::size_t>(c.map_width_cells) * static_cast<std::size_t>(c.frames_per_scan),
                 depth_invalid_um);
  s.mask.assign(s.cells.size(), 0);
  const result<depth_map> m = depth_map::create(s.cells.data(), c.map_width_cells, c.frames_per_scan,
                                                c.map_width_cells, c.cell_x_um, c.row_um, c.map_x0_um, 0);
  if (!m) return io::outcome::failure(m.error(), "the depth map geometry is invalid");
  s.map = *m;
  if (const status st = s.chain.begin(c.cal, s.map, c.chain); st != status::ok)
    return io::outcome::failure(
        st, needs_rising_end(c.chain)
                ? "the measuring chain refused its configuration: the calibration does not say which way the stripe "
                  "moves along the columns when the surface rises (policy leading-edge, reflection-side auto need it)"
                : "the measuring chain refused its configuration");
  s.points.assign(max_lines, proto::profile_point{});
  s.sent.assign(max_lines, profile_point_um{});
  s.tx.assign(std::max(proto::max_encoded_frame_bytes(proto::profile_payload_bytes(max_lines, true)),
                       proto::max_encoded_frame_bytes(proto::measurement_payload_bytes(max_regions))),
              0);
  sink_ = &sink;
  counters_ = &counters;
  active_ = false;
  preview_.reset(c.preview_dir.empty() ? nullptr : new preview_writer(c.preview_dir));
  return {};
}

proto::extraction_thresholds scan_session::thresholds() const noexcept {
  return s_->thresholds_dirty ? s_->next_thresholds : proto::thresholds_of(s_->cfg.chain.extraction);
}

status scan_session::check_thresholds(const proto::extraction_thresholds& t) const noexcept {
  return validate(proto::with_thresholds(s_->cfg.chain.extraction, t)) == status::ok ? status::ok
                                                                                     : status::invalid_argument;
}

void scan_session::set_thresholds(const proto::extraction_thresholds& t) noexcept {
  if (t == thresholds()) return;
  s_->next_thresholds = t;
  s_->thresholds_dirty = true;
}

result<frame_outcome> scan_session::push_frame(image_view<std::uint8_t> frame, const frame_meta& m) noexcept {
  state& s = *s_;
  head_counters& counters = *counters_;
  const std::int64_t t1 = monotonic_now_ns();
  std::uint16_t flags = 0;
  if (!active_) {
    if (s.thresholds_dirty) {
      // A K other than the one reported fixes K (with k = auto the report holds the fixed K
      // that auto replaces, so re-sending the reported thresholds keeps auto).
      if (s.next_thresholds.gradient_threshold_dn != s.cfg.chain.extraction.gradient_threshold_dn)
        s.cfg.chain.extraction.k_mode = threshold_mode::fixed;
      s.cfg.chain.extraction = proto::with_thresholds(s.cfg.chain.extraction, s.next_thresholds);
      s.thresholds_dirty = false;
    }
    if (s.chain.begin(s.cfg.cal, s.map, s.cfg.chain) != status::ok) return status::io_error;
    active_ = true;
    s.first_sequence = s.sequence;
    s.index = 0;
    flags |= proto::profile_flags::scan_start;
  }
  const bool use_encoder = s.cfg.trigger == proto::trigger_mode::encoder;
  frame_outcome out;
  out.chain = s.chain.extract_profile(frame);
  const std::int64_t t2 = monotonic_now_ns();
  counters.chain_ns += t2 - t1;

  // The profile in integer counts (exact to the um for a span up to 65530 um, else to half its
  // scale); the map is built from the points as sent, so that a receiver rebuilds it exactly.
  proto::profile_header h;
  h.sequence = s.sequence;
  h.timestamp_ns = static_cast<std::uint64_t>(m.timestamp_ns);
  h.encoder_count = use_encoder ? m.encoder_count : s.index;
  h.exposure_us = m.exposure_us;
  h.dropped_frames_before = static_cast<std::uint16_t>(std::min<std::uint64_t>(pending_dropped_, 65535));
  if (h.dropped_frames_before != 0) flags |= proto::profile_flags::frames_dropped;
  h.flags = flags;
  const std::size_t n = s.chain.last_profile_count();
  const result<std::size_t> enc = proto::encode_profile_um(h, s.chain.last_profile(), n, depth_invalid_um,
                                                           s.points.data(), s.points.size(), s.tx.data(), s.tx.size(),
                                                           s.sent.data());
  if (enc) {
    (void)sink_->send_frame(s.tx.data(), *enc);
    ++counters.profiles_sent;
    counters.profile_bytes += *enc;
    pending_dropped_ = 0;
  }
  const std::int64_t t3 = monotonic_now_ns();
  counters.send_ns += t3 - t2;
  if (out.chain == status::ok)
    out.chain = use_encoder ? s.chain.push_profile_encoder(m.encoder_count, s.sent.data(), n)
                            : s.chain.push_profile_trigger(s.index, s.sent.data(), n);
  if (out.chain != status::ok) ++counters.frames_failed;
  counters.chain_ns += monotonic_now_ns() - t3;
  s.last_sequence = s.sequence;
  s.last_timestamp_ns = h.timestamp_ns;
  ++s.sequence;
  ++s.index;
  if (s.index >= s.cfg.frames_per_scan) {
    end_scan();
    out.scan_ended = true;
  }
  return out;
}

void scan_session::end_scan() noexcept {
  state& s = *s_;
  head_counters& counters = *counters_;
  const std::int64_t t0 = monotonic_now_ns();
  active_ = false;
  const bool map_ok = s.chain.finish_map() == status::ok;
  if (map_ok && keep_built_) {
    s.built_cells.assign(s.chain.map().data(), s.chain.map().data() + s.cells.size());
    built_map_ = *depth_map::create(s.built_cells.data(), s.map.width_cells(), s.map.height_cells(),
                                    s.map.width_cells(), s.map.dx_um(), s.map.dy_um(), s.map.x0_um(), s.map.y0_um());
  }
  const result<scan_volume_result> r = map_ok ? s.chain.finish(s.regions, max_regions, s.mask.data(), s.mask.size())
                                              : result<scan_volume_result>(status::out_of_order);
  proto::scan_end_message e;
  e.scan_id = s.scan_id++;
  e.first_sequence = s.first_sequence;
  e.frame_count = static_cast<std::uint32_t>(s.index);
  proto::set_scan_map_rules(e, s.map, s.chain.config().depth, s.cfg.trigger);
  e.timestamp_ns = s.last_timestamp_ns;
  if (s.cfg.true_volume_mm3 >= 0.0) {
    e.flags |= proto::scan_end_flags::true_volume_present;
    e.true_volume_um3 = static_cast<std::int64_t>(std::llround(s.cfg.true_volume_mm3 * 1e9));
  }
  double total_mm3 = 0.0;
  if (r) {
    proto::measurement_header mh;
    mh.sequence = s.last_sequence;
    mh.timestamp_ns = s.last_timestamp_ns;
    mh.region_count = static_cast<std::uint16_t>(r->regions_written);
    for (std::size_t k = 0; k < r->regions_written; ++k) {
      s.wire_regions[k] = proto::to_region_measurement(static_cast<std::uint16_t>(k), s.regions[k].measure,
                                                       s.regions[k].volume_with_rim_mm3);
      total_mm3 += s.regions[k].volume_with_rim_mm3;
    }
    const result<std::size_t> n =
        proto::encode_measurement(mh, s.wire_regions, r->regions_written, s.tx.data(), s.tx.size());
    if (n) {
      (void)sink_->send_frame(s.tx.data(), *n);
      e.flags |= proto::scan_end_flags::measured;
    }
    // The picture: a copy handed to the preview thread (preview_writer.hpp), drawn off this path.
    if (preview_) preview_->submit(s.chain.map(), s.chain.segmentation(), s.regions, r->regions_written, e.scan_id, s.cfg.true_volume_mm3);
  } else {
    ++counters.scans_unmeasured;
  }
  const result<std::size_t> n = proto::encode_scan_end(e, s.tx.data(), s.tx.size());
  if (n) (void)sink_->send_frame(s.tx.data(), *n);
  ++counters.scans_completed;
  counters.finish_ns += monotonic_now_ns() - t0;
  if (!s.cfg.quiet) {
    if (r)
      std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles from sequence %u, %zu region(s), %.4f mm3%s\n",
                   e.scan_id, e.frame_count, e.first_sequence, r->regions_written, total_mm3,
                   s.cfg.true_volume_mm3 >= 0.0 ? (" (true " + std::to_string(s.cfg.true_volume_mm3) + " mm3)").c_str()
                                                : "");
    else
      std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles, not measured: %s\n", e.scan_id, e.frame_count,
                   to_string(r.error()));
  }
}

}  // namespace ridgeline::head
