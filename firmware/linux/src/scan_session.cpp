// ridgeline-head: the scan session (scan_session.hpp).
#include "scan_session.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

#include "preview_writer.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/profile_row.hpp"
#include "ridgeline/proto/region_encoder.hpp"
#include "ridgeline/proto/scan_map.hpp"
#include "web_store.hpp"

namespace ridgeline::head {
namespace {

using port::monotonic_now_ns;

constexpr std::int32_t max_line_px = 2048;
constexpr std::size_t max_lines = max_line_points;
constexpr std::size_t max_width_cells = static_cast<std::size_t>(max_map_width_cells);
constexpr std::size_t max_regions = 64;

/// The measuring chains (measure/scan_volume.hpp), one per pixel type: a session allocates the
/// one of its frames' bit depth.
constexpr std::size_t max_runs = 16384, max_labels = 4096;
template <typename Pixel>
using chain_of = scan_volume<Pixel, max_line_px, max_lines, max_width_cells, max_runs, max_labels>;
using chain8 = chain_of<std::uint8_t>;
using chain16 = chain_of<std::uint16_t>;

}  // namespace

struct scan_session::state {
  scan_session_config cfg{};
  std::unique_ptr<chain8> c8;    // 8-bit frames
  std::unique_ptr<chain16> c16;  // 9..16-bit frames
  /// Calls f with the chain in use.
  template <typename F>
  decltype(auto) with_chain(F&& f) {
    if (c16) return f(*c16);
    return f(*c8);
  }
  std::vector<std::int32_t> cells[2];  // the two maps: one filled, the other analysed
  depth_map maps[2]{};
  int filling = 0;                     // the map the chain fills
  // Unmeasured scan-ends (the analysis was busy) held back until the analysed scan's end before
  // them is sent, so that scan-ends go out in scan order (more than max_deferred: at once).
  static constexpr int max_deferred = 8;
  proto::scan_end_message deferred[max_deferred]{};
  int deferred_n = 0;
  std::vector<std::int32_t> rays;  // the ray table's nodes (scan_mapping::ray_table)
  std::vector<std::uint8_t> tx;              // one encoded frame
  std::vector<proto::profile_point> points;  // one profile's points, in counts
  std::vector<profile_point_um> sent;        // the same as a receiver reads them, um
  std::vector<std::int32_t> row;             // Z-only: the profile's samples on zgrid, um
  depth_builder_config row_rules{};          // Z-only: the rules the samples are resampled by
  proto::row_grid zgrid{};                   // Z-only: the samples' X

  /// The profile[0, n) as a frame in tx (with X, or as its samples on zgrid: cfg.z_only_profiles); sent_n
  /// gets the number of points in `sent`, the profile as a receiver reads it.
  result<std::size_t> encode_profile(const proto::profile_header& h, const profile_point_um* profile, std::size_t n,
                                     std::size_t& sent_n) noexcept {
    sent_n = n;
    if (!cfg.z_only_profiles)
      return proto::encode_profile_um(h, profile, n, depth_invalid_um, points.data(), points.size(), tx.data(),
                                      tx.size(), sent.data());
    sent_n = 0;
    const status st = proto::resample_profile_row(profile, n, zgrid, row_rules, row.data(), row.size());
    if (st != status::ok) return st;
    return proto::encode_profile_row(h, row.data(), zgrid, points.data(), points.size(), tx.data(),
                                     tx.size(), sent.data(), &sent_n);
  }

  bool thresholds_dirty = false;
  proto::extraction_thresholds next_thresholds{};
  std::uint32_t scan_id = 0;
  std::uint32_t sequence = 0;  // next profile's sequence
  std::uint32_t first_sequence = 0;
  std::int32_t index = 0;      // frames of the scan so far
  std::uint32_t last_sequence = 0;
  std::uint64_t last_timestamp_ns = 0;
};

/// The analysis thread and what passes between it and the caller (under m).
struct scan_session::worker {
  std::thread thread;
  std::mutex m;
  std::condition_variable cv;       // the worker waits for a job or the stop
  std::condition_variable done_cv;  // finish_analysis waits for the results
  bool stop = false, hold = false;
  // The job: a finished map, its scan-end (all but the measured flag) and the analysis' rules.
  bool job = false, running = false;
  int job_map = 0;
  proto::scan_end_message end{};
  std::uint32_t last_sequence = 0;
  std::uint64_t last_timestamp_ns = 0;
  scan_analysis_config analysis{};
  // The results: the measurement and scan-end frames, ready to send.
  // ready: written under m; poll_results also reads it without m, to skip the lock when
  // nothing is ready.
  std::atomic<bool> ready{false};
  bool measured = false;
  std::vector<std::uint8_t> measurement_frame, end_frame;
  std::size_t measurement_bytes = 0, end_bytes = 0;
  // The worker's own storage.
  depth_segmenter<max_runs, max_labels> seg;
  scan_region regions[max_regions];
  proto::region_measurement wire_regions[max_regions];
  std::vector<std::uint8_t> mask;
  std::vector<std::int32_t> built_cells;
  bool quiet = true;
  bool batch = true;  // scan_session_config::analysis_batch
  double true_volume_mm3 = -1.0;
};

io::outcome make_session_config(const head_options& o, const calib::sensor_calibration& cal, std::int32_t pitch_um,
                                std::int32_t frames_per_scan, proto::trigger_mode trigger, scan_session_config& out,
                                int bit_depth) {
  out = scan_session_config{};
  if (bit_depth < 1 || bit_depth > 16)
    return io::outcome::failure(status::invalid_argument, "frames of " + std::to_string(bit_depth) + " bits (1..16)");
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
  out.analysis_batch = o.rt_priority < 2;
  out.preview_dir = o.preview_dir;
  out.z_only_profiles = o.z_only_profiles;
  out.chain = make_scan_volume_config(st);
  out.z_pitch_um = o.z_pitch_um > 0 ? o.z_pitch_um : auto_z_pitch_um(cal, out.chain.extraction.axis);
  // The levels in DN of the frames' depth (extract/config.hpp: default_config_for_bit_depth).
  out.bit_depth = bit_depth;
  if (bit_depth > 8) {
    const int up = bit_depth - 8;
    if (!o.k_given) out.chain.extraction.gradient_threshold_dn <<= up;
    out.chain.extraction.k_min_dn <<= up;
  }
  out.chain.mapping = scan_mapping::ray_table;  // built once in open(): integer per point, within 1 um of exact
  out.chain.y_spread = false;  // scan_volume_stats::max_y_spread_um is not reported by the head
  // The automatic K of each frame from the one before (the scan's first frame measures
  // itself): one pass over each frame instead of two (measure/scan_volume.hpp).
  out.chain.k_timing = threshold_timing::previous_frame;
  return {};
}

std::int32_t auto_z_pitch_um(const calib::sensor_calibration& cal, stripe_axis axis) noexcept {
  // Per image line, where the stripe would lie on the platform: the point of the line whose
  // laser-plane point has world Z = 0 (bisection along the line; Z is monotone along it).
  const bool by_rows = axis == stripe_axis::rows;
  const int lines = by_rows ? cal.image_height_px : cal.image_width_px;
  const double along = (by_rows ? cal.image_width_px : cal.image_height_px) - 1.0;
  const auto world_at = [&](int line, double t, Eigen::Vector3d& w) {
    const result<Eigen::Vector3d> p = by_rows ? calib::map_to_world(cal, t, line) : calib::map_to_world(cal, line, t);
    if (!p || !p->allFinite()) return false;
    w = *p;
    return true;
  };
  double x_lo = 1e300, x_hi = -1e300;
  int seen = 0;
  for (int line = 0; line < lines; ++line) {
    Eigen::Vector3d a, b;
    double ta = 0.0, tb = along;
    if (!world_at(line, ta, a) || !world_at(line, tb, b) || (a.z() > 0.0) == (b.z() > 0.0)) continue;
    for (int k = 0; k < 40; ++k) {
      const double tm = 0.5 * (ta + tb);
      Eigen::Vector3d m;
      if (!world_at(line, tm, m)) break;
      if ((m.z() > 0.0) == (a.z() > 0.0)) { ta = tm; a = m; } else { tb = tm; b = m; }
    }
    const double x = 0.5 * (a.x() + b.x());
    x_lo = std::min(x_lo, x);
    x_hi = std::max(x_hi, x);
    ++seen;
  }
  if (seen < 2 || !(x_hi > x_lo)) return 0;
  const double p = std::round((x_hi - x_lo) * 1000.0 / (seen - 1));
  return p < 1.0 ? 1 : (p > 1e6 ? 1000000 : static_cast<std::int32_t>(p));
}

std::size_t chain_bytes(int bit_depth) noexcept { return bit_depth > 8 ? sizeof(chain16) : sizeof(chain8); }

int scan_session::bit_depth() const noexcept { return s_ ? s_->cfg.bit_depth : 8; }

scan_session::scan_session() = default;


io::outcome scan_session::open(const scan_session_config& c, port::message_sink& sink, head_counters& counters) {
  if (c.map_width_cells <= 0 || c.map_width_cells > static_cast<std::int32_t>(max_width_cells))
    return io::outcome::failure(status::too_large, "the depth map is " + std::to_string(c.map_width_cells) +
                                                   " cells wide, at most " + std::to_string(max_width_cells));
  if (c.frames_per_scan <= 0) return io::outcome::failure(status::invalid_argument, "a scan needs at least one frame");
  if (w_) return io::outcome::failure(status::out_of_order, "the scan session is already open");
  s_ = std::make_unique<state>();
  state& s = *s_;
  s.cfg = c;
  const std::size_t cells = static_cast<std::size_t>(c.map_width_cells) * static_cast<std::size_t>(c.frames_per_scan);
  for (int k = 0; k < 2; ++k) {
    s.cells[k].assign(cells, depth_invalid_um);
    const result<depth_map> m = depth_map::create(s.cells[k].data(), c.map_width_cells, c.frames_per_scan,
                                                  c.map_width_cells, c.cell_x_um, c.row_um, c.map_x0_um, 0);
    if (!m) return io::outcome::failure(m.error(), "the depth map geometry is invalid");
    s.maps[k] = *m;
  }
  s.filling = 0;
  if (c.bit_depth < 1 || c.bit_depth > 16)
    return io::outcome::failure(status::invalid_argument, "frames of " + std::to_string(c.bit_depth) + " bits (1..16)");
  if (c.bit_depth > 8) s.c16 = std::make_unique<chain16>(); else s.c8 = std::make_unique<chain8>();
  if (c.chain.mapping == scan_mapping::ray_table) {
    s.rays.assign(calib::ray_table::values_for(c.chain.extraction.axis, c.cal.image_width_px, c.cal.image_height_px, 0), 0);
    if (calib::build_ray_table(c.cal, c.chain.extraction.axis, 0, s.rays.data(), s.rays.size(), s.cfg.chain.table) != status::ok)
      return io::outcome::failure(status::invalid_argument, "the calibration's ray table could not be built");
  }
  if (c.z_only_profiles) {
    // The profiles are resampled by the scan's rules onto samples of the Z-only pitch over the
    // map, and the map is built from the samples as sent; every sample's X must fit the
    // profile header (i32 nm) and the grid a profile (4096 samples here).
    const std::int32_t pitch_um = c.z_pitch_um > 0 ? c.z_pitch_um : c.cell_x_um;
    s.zgrid = proto::z_grid_over(s.maps[0], pitch_um);
    const std::int64_t x_lo_nm = static_cast<std::int64_t>(s.zgrid.x0_um) * 1000;
    const std::int64_t x_hi_nm = (s.zgrid.x0_um + static_cast<std::int64_t>(s.zgrid.width_cells - 1) * pitch_um) * 1000;
    if (x_lo_nm < INT32_MIN || x_hi_nm > INT32_MAX || static_cast<std::int64_t>(pitch_um) * 1000 > UINT32_MAX)
      return io::outcome::failure(status::too_large, "the depth map's X reaches beyond +-2147 mm: Z-only profiles cannot "
                                                     "carry it (use --profile-format xz)");
    const std::size_t limit = std::min(max_lines, proto::max_profile_points(false));
    if (static_cast<std::size_t>(s.zgrid.width_cells) > limit)
      return io::outcome::failure(status::too_large, "the Z-only grid is " + std::to_string(s.zgrid.width_cells) +
                                                     " samples of " + std::to_string(pitch_um) + " um, at most " +
                                                     std::to_string(limit) + ": use a larger --z-pitch-um");
    s.row_rules = c.chain.depth;
    s.cfg.chain.depth = proto::z_map_config(c.chain.depth, s.zgrid);
    s.row.assign(static_cast<std::size_t>(s.zgrid.width_cells), depth_invalid_um);
  }
  if (const status st = s.with_chain([&](auto& ch) { return ch.begin(c.cal, s.maps[0], s.cfg.chain); }); st != status::ok)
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
  auto w = std::make_unique<worker>();
  w->mask.assign(cells, 0);
  w->quiet = c.quiet;
  w->batch = c.analysis_batch;
  w->true_volume_mm3 = c.true_volume_mm3;
  w->measurement_frame.assign(proto::max_encoded_frame_bytes(proto::measurement_payload_bytes(max_regions)), 0);
  w->end_frame.assign(proto::max_encoded_frame_bytes(proto::scan_end_payload_bytes), 0);
  sink_ = &sink;
  counters_ = &counters;
  active_ = false;
  preview_.reset(c.preview_dir.empty() ? nullptr : new preview_writer(c.preview_dir));
  w_ = std::move(w);
  w_->thread = std::thread([this] { analysis_loop(); });
  return {};
}

scan_session::~scan_session() {
  if (!w_) return;
  {
    std::lock_guard<std::mutex> lk(w_->m);
    w_->stop = true;
    w_->hold = false;
  }
  w_->cv.notify_all();
  w_->thread.join();
}

void scan_session::hold_analysis(bool on) noexcept {
  {
    std::lock_guard<std::mutex> lk(w_->m);
    w_->hold = on;
  }
  w_->cv.notify_all();
}

std::size_t scan_session::analyses_in_flight() const noexcept {
  std::lock_guard<std::mutex> lk(w_->m);
  return static_cast<std::size_t>(w_->job) + static_cast<std::size_t>(w_->running) + static_cast<std::size_t>(w_->ready) +
         static_cast<std::size_t>(s_->deferred_n);
}

void scan_session::send_unmeasured(const proto::scan_end_message& e) noexcept {
  const result<std::size_t> n = proto::encode_scan_end(e, s_->tx.data(), s_->tx.size());
  if (n) (void)sink_->send_frame(s_->tx.data(), *n);
  ++counters_->scans_completed;
  ++counters_->scans_unmeasured;
}

void scan_session::analysis_loop() noexcept {
  worker& w = *w_;
  state& s = *s_;
  // Below the acquisition and the processing (analysis_policy at analysis_nice, for this
  // thread alone): an analysis of a few ms must not hold a core that the acquisition's next
  // trigger or the processing's next frame wakes up for; it has the scan's length to finish (a
  // busy analysis is counted). SCHED_BATCH (no privilege needed) marks it CPU-bound: its
  // wake-up does not preempt the thread running (beside a processing at normal priority only:
  // scan_session_config::analysis_batch).
  if (w.batch) {
    sched_param batch{};
    (void)pthread_setschedparam(pthread_self(), analysis_policy, &batch);
  }
  (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), analysis_nice);
  std::unique_lock<std::mutex> lk(w.m);
  for (;;) {
    w.cv.wait(lk, [&] { return (w.job && !w.hold) || (w.stop && !w.job); });
    if (!w.job) return;  // stopped with nothing left
    w.job = false;
    w.running = true;
    const int k = w.job_map;
    proto::scan_end_message e = w.end;
    const scan_analysis_config cfg = w.analysis;
    const std::uint32_t last_sequence = w.last_sequence;
    const std::uint64_t last_timestamp_ns = w.last_timestamp_ns;
    lk.unlock();

    // The map s.maps[k] is this thread's until the result is handed back.
    const std::int64_t t0 = monotonic_now_ns();
    const depth_map& map = s.maps[k];
    if (keep_built_) {
      w.built_cells.resize(s.cells[k].size());  // allocates once (a test's option)
      std::copy(s.cells[k].begin(), s.cells[k].end(), w.built_cells.begin());
      built_map_ = *depth_map::create(w.built_cells.data(), map.width_cells(), map.height_cells(), map.width_cells(),
                                      map.dx_um(), map.dy_um(), map.x0_um(), map.y0_um());
    }
    const result<scan_volume_result> r =
        analyse_scan_map(map, cfg, w.seg, w.regions, max_regions, w.mask.data(), w.mask.size());
    std::size_t mbytes = 0;
    double total_mm3 = 0.0;
    if (r) {
      proto::measurement_header mh;
      mh.sequence = last_sequence;
      mh.timestamp_ns = last_timestamp_ns;
      mh.region_count = static_cast<std::uint16_t>(r->regions_written);
      for (std::size_t j = 0; j < r->regions_written; ++j) {
        w.wire_regions[j] = proto::to_region_measurement(static_cast<std::uint16_t>(j), w.regions[j].measure,
                                                         w.regions[j].volume_with_rim_mm3);
        total_mm3 += w.regions[j].volume_with_rim_mm3;
      }
      const result<std::size_t> n = proto::encode_measurement(mh, w.wire_regions, r->regions_written,
                                                              w.measurement_frame.data(), w.measurement_frame.size());
      if (n) {
        mbytes = *n;
        e.flags |= proto::scan_end_flags::measured;
      }
      // The picture: a copy handed to the preview thread (preview_writer.hpp), drawn off this one.
      if (preview_) preview_->submit(map, w.seg, w.regions, r->regions_written, e.scan_id, w.true_volume_mm3);
    }
    if (web_ != nullptr)  // the analysed map: heights above the datum when it was measured
      web_->publish_scan(e.scan_id, e.frame_count, r.has_value(), mbytes > 0, w.true_volume_mm3, map, w.wire_regions,
                         r ? r->regions_written : 0);
    const result<std::size_t> n = proto::encode_scan_end(e, w.end_frame.data(), w.end_frame.size());
    counters_->finish_ns += monotonic_now_ns() - t0;
    if (!w.quiet) {
      if (r)
        std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles from sequence %u, %zu region(s), %.4f mm3%s\n",
                     e.scan_id, e.frame_count, e.first_sequence, r->regions_written, total_mm3,
                     w.true_volume_mm3 >= 0.0 ? (" (true " + std::to_string(w.true_volume_mm3) + " mm3)").c_str() : "");
      else
        std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles, not measured: %s\n", e.scan_id, e.frame_count,
                     to_string(r.error()));
    }

    lk.lock();
    w.measured = mbytes > 0;
    w.measurement_bytes = mbytes;
    w.end_bytes = n ? *n : 0;
    w.running = false;
    w.ready = true;
    analysing_ = false;
    w.done_cv.notify_all();
    // The wake-up outside the lock: the processing it wakes takes the lock at once.
    lk.unlock();
    if (notify_ != nullptr) notify_(notify_ctx_);
    lk.lock();
  }
}

std::size_t scan_session::poll_results(bool wait_for_worker) noexcept {
  worker& w = *w_;
  if (!wait_for_worker && !w.ready.load(std::memory_order_acquire)) return 0;
  std::unique_lock<std::mutex> lk(w.m, std::defer_lock);
  if (wait_for_worker) lk.lock();
  else if (!lk.try_lock()) return 0;
  if (!w.ready) return 0;
  // The frames are not touched by the worker until the next job, which only this thread gives.
  const bool measured = w.measured;
  const std::size_t mb = w.measurement_bytes, eb = w.end_bytes;
  w.ready = false;
  lk.unlock();
  const std::int64_t t0 = monotonic_now_ns();
  if (mb > 0) (void)sink_->send_frame(w.measurement_frame.data(), mb);
  if (eb > 0) (void)sink_->send_frame(w.end_frame.data(), eb);
  ++counters_->scans_completed;
  if (measured) ++counters_->scans_measured;
  else ++counters_->scans_unmeasured;
  // The scans that ended while it was analysed, unmeasured, in order.
  state& s = *s_;
  const std::size_t sent = 1 + static_cast<std::size_t>(s.deferred_n);
  for (int k = 0; k < s.deferred_n; ++k) send_unmeasured(s.deferred[k]);
  s.deferred_n = 0;
  counters_->send_ns += monotonic_now_ns() - t0;
  return sent;
}

bool scan_session::finish_analysis(std::int64_t timeout_ns) noexcept {
  if (!w_) return true;
  worker& w = *w_;
  bool idle = false;
  {
    std::unique_lock<std::mutex> lk(w.m);
    idle = w.done_cv.wait_for(lk, std::chrono::nanoseconds(timeout_ns), [&] { return !w.job && !w.running; });
  }
  (void)poll_results(true);
  return idle;
}

bool scan_session::end_lost_scan() noexcept {
  if (!active_ || pending_dropped_ == 0) return false;
  state& s = *s_;
  const std::uint64_t room = static_cast<std::uint64_t>(s.cfg.frames_per_scan - s.index);
  if (pending_dropped_ < room) return false;
  s.sequence += static_cast<std::uint32_t>(room);
  s.index += static_cast<std::int32_t>(room);
  pending_dropped_ -= room;
  end_scan();
  return true;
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

result<frame_outcome> scan_session::push_frame(const head_frame& frame, const frame_meta& m) noexcept {
  state& s = *s_;
  if (frame.wide != (s.c16 != nullptr) || frame.bit_depth() != s.cfg.bit_depth) return status::bad_format;
  head_counters& counters = *counters_;
  (void)poll_results();
  const std::int64_t t1 = monotonic_now_ns();
  std::uint16_t flags = 0;
  // Frames lost before this one keep their places (note_dropped): through the end of the scan
  // in progress, then whole scans, then into the scan this frame belongs to.
  const std::uint64_t lost = pending_dropped_;
  std::uint64_t lost_in_scan = 0;
  if (active_ && pending_dropped_ > 0) {
    (void)end_lost_scan();
    if (active_) {
      s.sequence += static_cast<std::uint32_t>(pending_dropped_);
      s.index += static_cast<std::int32_t>(pending_dropped_);
      pending_dropped_ = 0;
    }
  }
  if (!active_ && pending_dropped_ > 0) {
    const std::uint64_t fps = static_cast<std::uint64_t>(s.cfg.frames_per_scan);
    s.sequence += static_cast<std::uint32_t>(pending_dropped_ / fps * fps);
    lost_in_scan = pending_dropped_ % fps;
  }
  pending_dropped_ = lost;  // reported in this frame's profile
  if (!active_) {
    if (s.thresholds_dirty) {
      // A K other than the one reported fixes K (with k = auto the report holds the fixed K
      // that auto replaces, so re-sending the reported thresholds keeps auto).
      if (s.next_thresholds.gradient_threshold_dn != s.cfg.chain.extraction.gradient_threshold_dn)
        s.cfg.chain.extraction.k_mode = threshold_mode::fixed;
      s.cfg.chain.extraction = proto::with_thresholds(s.cfg.chain.extraction, s.next_thresholds);
      s.thresholds_dirty = false;
    }
    if (s.with_chain([&](auto& ch) { return ch.begin(s.cfg.cal, s.maps[s.filling], s.cfg.chain); }) != status::ok)
      return status::io_error;
    active_ = true;
    s.first_sequence = s.sequence;
    s.index = static_cast<std::int32_t>(lost_in_scan);
    s.sequence += static_cast<std::uint32_t>(lost_in_scan);
    flags |= proto::profile_flags::scan_start;
  }
  const bool use_encoder = s.cfg.trigger == proto::trigger_mode::encoder;
  frame_outcome out;
  out.chain = s.c16 ? s.c16->extract_profile(frame.image16) : s.c8->extract_profile(frame.image8);
  const std::int64_t t2 = monotonic_now_ns();
  counters.chain_ns += t2 - t1;

  // The profile in integer counts (exact to the um for a span up to 65530 um, else to half its
  // scale); the map is built from the points as sent, so that a receiver rebuilds it exactly.
  proto::profile_header h;
  h.sequence = s.sequence;
  h.timestamp_ns = static_cast<std::uint64_t>(m.timestamp_ns);
  h.encoder_count = use_encoder ? m.encoder_count : s.index;
  h.exposure_us = m.exposure_us;
  h.dropped_frames_before = static_cast<std::uint16_t>(std::min<std::uint64_t>(pending_dropped_ + pending_skipped_, 65535));
  if (h.dropped_frames_before != 0) flags |= proto::profile_flags::frames_dropped;
  h.flags = flags;
  const profile_point_um* profile = s.with_chain([](auto& ch) { return ch.last_profile(); });
  std::size_t n = 0;  // the points as sent (Z-only: the row's cells)
  const result<std::size_t> enc =
      s.encode_profile(h, profile, s.with_chain([](auto& ch) { return ch.last_profile_count(); }), n);
  if (enc) {
    (void)sink_->send_frame(s.tx.data(), *enc);
    ++counters.profiles_sent;
    const std::int64_t sent_ns = monotonic_now_ns();
    if (counters.first_profile_ns == 0) counters.first_profile_ns = sent_ns;
    counters.last_profile_ns = sent_ns;
    counters.profile_bytes += *enc;
    if (web_ != nullptr) web_->publish_profile(h, s.sent.data(), n, counters);
  }
  pending_dropped_ = 0;
  pending_skipped_ = 0;
  const std::int64_t t3 = monotonic_now_ns();
  counters.send_ns += t3 - t2;
  if (out.chain == status::ok)
    out.chain = s.with_chain([&](auto& ch) {
      return use_encoder ? ch.push_profile_encoder(m.encoder_count, s.sent.data(), n)
                         : ch.push_profile_trigger(s.index, s.sent.data(), n);
    });
  if (out.chain != status::ok) ++counters.frames_failed;
  else if (!enc) ++counters.frames_unsent;
  else ++counters.frames_processed;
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
  worker& w = *w_;
  head_counters& counters = *counters_;
  const std::int64_t t0 = monotonic_now_ns();
  active_ = false;
  (void)poll_results(true);  // the previous scan's results first: the worker holds at most one
  const bool map_ok = s.with_chain([](auto& ch) { return ch.finish_map(); }) == status::ok;
  proto::scan_end_message e;
  e.scan_id = s.scan_id++;
  e.first_sequence = s.first_sequence;
  e.frame_count = static_cast<std::uint32_t>(s.index);
  const scan_volume_config chain_cfg = s.with_chain([](auto& ch) -> const scan_volume_config& { return ch.config(); });
  proto::set_scan_map_rules(e, s.maps[s.filling], chain_cfg.depth, s.cfg.trigger);
  e.timestamp_ns = s.last_timestamp_ns;
  if (s.cfg.true_volume_mm3 >= 0.0) {
    e.flags |= proto::scan_end_flags::true_volume_present;
    e.true_volume_um3 = static_cast<std::int64_t>(std::llround(s.cfg.true_volume_mm3 * 1e9));
  }
  const auto hand = [&]() {
    std::lock_guard<std::mutex> lk(w.m);
    if (w.job || w.running || w.ready) return false;
    w.job = true;
    w.job_map = s.filling;
    w.end = e;
    w.last_sequence = s.last_sequence;
    w.last_timestamp_ns = s.last_timestamp_ns;
    w.analysis = analysis_config(chain_cfg);
    analysing_ = true;
    return true;
  };
  bool handed = map_ok && hand();
  if (map_ok && !handed && may_wait_ != nullptr && may_wait_(may_wait_ctx_)) {
    // The caller lets the processing wait while it costs no frame (its queue has room).
    ++counters.scans_analysis_waited;
    const std::int64_t tw = monotonic_now_ns();
    while (!handed && may_wait_(may_wait_ctx_)) {
      {
        std::unique_lock<std::mutex> lk(w.m);
        w.done_cv.wait_for(lk, std::chrono::milliseconds(1), [&] { return !w.job && !w.running; });
      }
      (void)poll_results(true);
      handed = hand();
    }
    counters.analysis_wait_ns += monotonic_now_ns() - tw;
  }
  if (handed) {
    w.cv.notify_one();
    s.filling = 1 - s.filling;  // the next scan fills the other map
  } else {
    // The analysis is busy with the scan before (or the map could not be finished): this
    // scan goes out unmeasured, after the end of the scan still analysed (deferred), and its
    // map is filled again by the next scan.
    if (map_ok) ++counters.scans_analysis_busy;
    bool in_flight = false;
    {
      std::lock_guard<std::mutex> lk(w.m);
      in_flight = w.job || w.running || w.ready;
    }
    if (in_flight && s.deferred_n < state::max_deferred) s.deferred[s.deferred_n++] = e;
    else send_unmeasured(e);
    if (!s.cfg.quiet)
      std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles, not measured: %s\n", e.scan_id, e.frame_count,
                   map_ok ? "the analysis of the scan before was still running" : "its map could not be finished");
  }
  counters.chain_ns += monotonic_now_ns() - t0;
}

}  // namespace ridgeline::head
