// ridgeline-head: the head firmware's setup and one loop (head.hpp describes it) over its stages:
// sources.hpp, trigger.hpp, scan_session.hpp, commands.hpp, links.hpp.
#include "ridgeline/head/head.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "ridgeline/calib/calib_blob.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "commands.hpp"
#include "links.hpp"
#include "scan_session.hpp"
#include "sources.hpp"
#include "trigger.hpp"
#include "web_server.hpp"
#include "web_store.hpp"

namespace ridgeline::head {

using port::monotonic_now_ns;

struct head::impl final : command_handler {
  head_options opt;
  std::unique_ptr<scan_source> source;
  sim_source* sim = nullptr;
  calib::sensor_calibration cal{};
  std::uint8_t cal_blob[calib::calibration_blob_bytes] = {};
  std::int32_t frames_per_scan = 0, pitch_um = 0;
  trigger_scheduler trigger;
  scan_session session;
  links link;
  web_store web;      // the web page's snapshots and command mailbox (--http)
  web_server http;

  proto::sensor_settings settings{};
  proto::command_limits limits{};

  std::uint64_t pending_dropped = 0;  // frames lost before the next frame the session gets

  std::int64_t start_ns = 0, next_health_ns = 0;
  head_counters counters{};
  bool device_failed = false;

  io::outcome setup(const head_options& o);
  void send_all(const std::uint8_t* bytes, std::size_t n);
  void capture(std::int64_t trigger_ns, std::int64_t encoder_count);
  void send_health(std::int64_t now);
  std::size_t handle(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply,
                     std::size_t capacity) override;
};

io::outcome head::impl::setup(const head_options& o) {
  opt = o;
  settings.running = !o.start_stopped;
  settings.exposure_us = o.exposure_us;
  settings.trigger.free_run_period_us = o.period_us;
  settings.trigger.encoder_divider_counts = static_cast<std::uint16_t>(o.encoder_divider);

  // Source and calibration.
  if (o.source == "sim") {
    auto s = std::make_unique<sim_source>();
    if (io::outcome e = s->open(o); !e.ok()) return e;
    cal = sim::exact_sensor_calibration(s->setup().scene);
    pitch_um = static_cast<std::int32_t>(std::lround(s->setup().pitch_mm * 1000.0));
    sim = s.get();
    source = std::move(s);
  } else {
    pitch_um = static_cast<std::int32_t>(std::lround(o.pitch_mm * 1000.0));
    if (o.calib_path.empty()) return io::outcome::failure(status::invalid_argument, "--calib FILE is needed with --source " + o.source);
  }
  if (!o.calib_path.empty()) {
    io::calibration_file f;
    const io::outcome r = io::read_calibration_file(o.calib_path, f);
    if (!r.ok()) return r;
    cal = f.cal;
  }
  if (o.source.rfind("folder:", 0) == 0) {
    auto s = std::make_unique<folder_source>();
    if (io::outcome e = s->open(o.source.substr(7)); !e.ok()) return e;
    source = std::move(s);
  } else if (o.source.rfind("v4l2:", 0) == 0) {
    auto s = std::make_unique<v4l2_source>();
    if (io::outcome e = s->open(o.source.substr(5), cal.image_width_px, cal.image_height_px); !e.ok()) return e;
    source = std::move(s);
  }
  const calib::blob_result br = calib::write_calibration_blob(cal, cal_blob, sizeof cal_blob);
  if (!br.ok()) return io::outcome::failure(status::invalid_argument, "the calibration cannot be written as a blob");
  frames_per_scan = o.scan_frames > 0 ? o.scan_frames : source->frames_per_scan();
  if (frames_per_scan <= 0) return io::outcome::failure(status::invalid_argument, "--scan-frames N is needed with --source " + o.source);

  // Trigger.
  if (io::outcome e = trigger.open(o.trigger); !e.ok()) return e;
  settings.trigger.mode = trigger.mode();

  // The chain and its map.
  scan_session_config sc;
  if (io::outcome e = make_session_config(o, cal, pitch_um, frames_per_scan, settings.trigger.mode, sc); !e.ok())
    return e;
  sc.true_volume_mm3 = sim != nullptr ? sim->true_volume_mm3() : -1.0;
  limits.max_level_dn = 255;  // 8-bit frames
  if (io::outcome e = session.open(sc, link.sink(), counters); !e.ok()) return e;
  settings.thresholds = session.thresholds();

  // Links.
  if (io::outcome e = link.open(o, *this); !e.ok()) return e;
  if (!o.http.empty()) {
    web.open(max_line_points, static_cast<std::size_t>(sc.map_width_cells) * static_cast<std::size_t>(frames_per_scan), 64);
    web.publish_settings(settings, limits);
    session.set_web_store(&web);
    if (io::outcome e = http.open(o.http, web); !e.ok()) return e;
  }
  if (const status st = source->start(); st != status::ok)
    return io::outcome::failure(st, "the source did not start: " + std::string(source->last_error()));
  start_ns = monotonic_now_ns();
  trigger.restart(start_ns);
  next_health_ns = start_ns + static_cast<std::int64_t>(o.health_ms) * 1000000;
  return {};
}

void head::impl::send_all(const std::uint8_t* bytes, std::size_t n) { (void)link.sink().send_frame(bytes, n); }

void head::impl::capture(std::int64_t trigger_ns, std::int64_t encoder_count) {
  port::frame_info info;
  image_view<std::uint8_t> img;
  const std::int64_t t0 = monotonic_now_ns();
  const status s = source->next_frame(1000000000LL, info, img);
  const std::int64_t t1 = monotonic_now_ns();
  counters.render_ns += t1 - t0;
  if (s == status::timeout) return;
  if (s != status::ok) {
    if (s == status::bad_format) { ++pending_dropped; ++counters.frames_dropped; return; }
    std::fprintf(stderr, "ridgeline-head: frame source failed: %.*s\n", static_cast<int>(source->last_error().size()),
                 source->last_error().data());
    device_failed = true;
    return;
  }
  ++counters.frames;
  counters.frames_dropped += info.dropped_before;
  session.note_dropped(pending_dropped + info.dropped_before);
  pending_dropped = 0;
  frame_meta m;
  m.timestamp_ns = info.timestamp_ns != 0 ? info.timestamp_ns : trigger_ns;
  m.encoder_count = encoder_count;
  m.exposure_us = info.exposure_us != 0 ? info.exposure_us : settings.exposure_us;
  const result<frame_outcome> r = session.push_frame(img, m);
  if (!r) {
    std::fprintf(stderr, "ridgeline-head: the chain refused the thresholds; the previous ones are kept\n");
    device_failed = true;
    return;
  }
  if (r->scan_ended) source->restart_scan();
}

void head::impl::send_health(std::int64_t now) {
  proto::health_message h;
  h.uptime_ms = static_cast<std::uint64_t>((now - start_ns) / 1000000);
  h.frames_captured = counters.frames;
  h.frames_dropped = counters.frames_dropped;
  const link_stats ls = link.stats();
  const std::size_t queued = ls.fullest_queue_bytes;
  h.frames_rejected = ls.frames_rejected;
  const std::size_t per_frame = counters.profiles_sent > 0 ? counters.profile_bytes / counters.profiles_sent : 1;
  h.queue_depth_frames = static_cast<std::uint16_t>(std::min<std::size_t>(queued / std::max<std::size_t>(per_frame, 1), 65535));
  h.queue_capacity_frames = static_cast<std::uint16_t>(
      std::min<std::size_t>(static_cast<std::size_t>(opt.queue_kb) * 1024u / std::max<std::size_t>(per_frame, 1), 65535));
  std::uint8_t buf[128];
  const result<std::size_t> n = proto::encode_health(h, buf, sizeof buf);
  if (n) {
    send_all(buf, *n);
    ++counters.health_sent;
  }
  web.publish_health(h, counters);
}

std::size_t head::impl::handle(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply,
                               std::size_t capacity) {
  command_context c{settings, limits, session, *source, trigger, cal_blob, sizeof cal_blob, opt.serial_number, counters};
  const std::size_t n = ridgeline::head::handle_command(c, payload, bytes, reply, capacity);
  web.publish_settings(settings, limits);  // from any link: the page shows what the head has
  return n;
}

head::head() : impl_(std::make_unique<impl>()) {}
head::~head() = default;

io::outcome head::open(const head_options& o) { return impl_->setup(o); }

int head::run(const std::atomic<bool>& stop, std::uint32_t flush_timeout_ms) {
  impl& s = *impl_;
  const std::int64_t slice_ns = 5000000;
  while (!stop.load() && !s.device_failed &&
         !(s.opt.max_scans > 0 && static_cast<std::int64_t>(s.counters.scans_completed) >= s.opt.max_scans)) {
    std::int64_t now = monotonic_now_ns();
    std::int64_t wait = slice_ns;
    if (s.settings.running) {
      const bool paced = s.source->paced_by_head();
      trigger_due due;
      if (s.trigger.poll(now, s.settings.trigger, paced, due, wait)) {
        s.capture(due.trigger_ns, due.encoder_count);
        now = monotonic_now_ns();
        s.trigger.captured(now, s.settings.trigger);
        wait = s.trigger.wait_ns(now, paced);
      }
    }
    now = monotonic_now_ns();
    if (now >= s.next_health_ns) {
      s.send_health(now);
      s.next_health_ns += static_cast<std::int64_t>(s.opt.health_ms) * 1000000;
      if (s.next_health_ns < now) s.next_health_ns = now + static_cast<std::int64_t>(s.opt.health_ms) * 1000000;
    }
    wait = std::min(wait, std::max<std::int64_t>(s.next_health_ns - now, 0));
    s.link.service(wait);
    s.web.serve(s);  // a command from the web page, through handle() like the links'
  }
  // Shutdown: the queues get a bounded time to drain.
  s.web.close();
  s.http.close();
  (void)s.source->stop();
  s.link.flush_and_close(flush_timeout_ms);
  return s.device_failed ? 1 : 0;
}

std::uint16_t head::tcp_port() const noexcept { return impl_->link.tcp_port(); }
std::uint16_t head::http_port() const noexcept { return impl_->http.port(); }
const head_counters& head::counters() const noexcept { return impl_->counters; }
double head::true_volume_mm3() const noexcept { return impl_->sim ? impl_->sim->true_volume_mm3() : 0.0; }
std::int32_t head::scan_frames() const noexcept { return impl_->frames_per_scan; }
void head::keep_built_maps(bool on) noexcept { impl_->session.keep_built_maps(on); }
const depth_map& head::built_map() const noexcept { return impl_->session.built_map(); }

}  // namespace ridgeline::head
