// ridgeline-head: the head firmware's setup and its three threads (head.hpp describes them;
// firmware/linux/README.md "Threads") over its stages: sources.hpp, trigger.hpp,
// frame_queue.hpp, scan_session.hpp, commands.hpp, links.hpp.
//
// Who owns what:
//   acquisition thread: the trigger, the source, the settings it reads (running, trigger,
//     exposure) and the frame queue's producer side; it never waits on the processing.
//   processing thread (the caller of run()): the queue's consumer side, the scan session (the
//     per-frame chain, encoding), every sink and link (TCP server, UART: single-threaded port
//     objects, only this thread calls them), the commands and the health messages.
//   analysis thread (inside scan_session): one finished map at a time; its results go back to
//     the processing thread, which sends them.
// A command runs on the processing thread with the acquisition paused at the top of its loop
// (between two frames), so the source, the trigger and the settings have one user at a time.
#include "ridgeline/head/head.hpp"

#include <sys/prctl.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

#include "ridgeline/calib/calib_blob.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "commands.hpp"
#include "frame_queue.hpp"
#include "head_testing.hpp"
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
  frame_queue queue;
  scan_session session;
  links link;
  web_store web;      // the web page's snapshots and command mailbox (--http)
  web_server http;

  proto::sensor_settings settings{};
  proto::command_limits limits{};

  std::int64_t start_ns = 0, next_health_ns = 0, last_service_ns = 0;
  head_counters counters{};
  std::atomic<bool> device_failed{false};

  // The acquisition thread and its hand-shakes (ctl_m guards paused and acq_running).
  std::thread acq;
  std::mutex ctl_m;
  std::condition_variable ctl_cv;
  std::atomic<bool> acq_stop{false}, pause_req{false}, acq_done{false};
  bool paused = false, acq_running = false;
  // The acquisition's own (or the processing's while the acquisition is paused or done).
  std::uint64_t lost_pending = 0;  // frames lost since the last queued frame
  std::uint64_t skipped_pending = 0;  // an untriggered camera's frames since the last queued frame
  // A self-paced camera under an edge or encoder trigger (firmware/linux/README.md "What it
  // does", a camera on its own clock): on an edge at T the head takes the camera's first frame
  // exposed at or after T. Between edges it keeps reading the camera (so that the driver always
  // has buffers to fill) and holds the newest frames here, oldest first: a frame exposed after
  // an edge may be read before the edge is seen. Older frames are released and counted skipped.
  struct held_frame {
    head_frame img{};
    port::frame_info info{};
  };
  static constexpr std::uint32_t lookback_frames = 4;
  bool edge_camera = false;  // fixed at setup: the source paces itself, the trigger is not free-run
  held_frame lookback[lookback_frames];
  std::uint32_t lookback_count = 0;
  bool edge_pending = false;      // an edge seen, its frame not yet taken
  trigger_due edge{};
  std::int64_t edge_deadline_ns = 0;
  std::int64_t camera_period_ns = 0;  // measured from the frames' timestamps and sequences
  std::int64_t last_frame_ts = 0, last_timeout_note_ns = 0;
  std::uint64_t last_frame_seq = 0;
  bool have_last_frame = false;
  std::int32_t scan_captured = 0;  // frames of the scan in progress captured, lost or not
  std::int64_t scans_captured = 0;
  bool abandon_next = false;

  io::outcome setup(const head_options& o, std::unique_ptr<scan_source> given_source = nullptr,
                    std::unique_ptr<port::trigger_input> given_trigger = nullptr,
                    proto::trigger_mode given_mode = proto::trigger_mode::free_run);
  void acquisition_loop() noexcept;
  void capture(std::int64_t trigger_ns, std::int64_t encoder_count) noexcept;
  void enqueue(const head_frame& img, const port::frame_info& info, std::int64_t trigger_ns,
               std::int64_t encoder_count) noexcept;
  status next_source_frame(std::int64_t timeout_ns, port::frame_info& info, head_frame& img) noexcept;
  status read_camera(std::int64_t timeout_ns, port::frame_info& info, head_frame& img) noexcept;
  void skip_frame(const held_frame& f) noexcept;
  void drop_oldest_held() noexcept;
  void drain_camera() noexcept;
  void capture_edge() noexcept;
  std::int64_t edge_wait_ns() const noexcept;
  void count_captured(std::uint64_t n) noexcept;
  void process(queued_frame& f) noexcept;
  void service_links(std::int64_t now) noexcept;
  void send_health(std::int64_t now);
  void pause_acquisition();
  void resume_acquisition();
  void stop_acquisition();
  std::size_t handle(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply,
                     std::size_t capacity) override;
};

io::outcome head::impl::setup(const head_options& o, std::unique_ptr<scan_source> given_source,
                              std::unique_ptr<port::trigger_input> given_trigger, proto::trigger_mode given_mode) {
  opt = o;
  settings.running = !o.start_stopped;
  settings.exposure_us = o.exposure_us;
  settings.trigger.free_run_period_us = o.period_us;
  settings.trigger.encoder_divider_counts = static_cast<std::uint16_t>(o.encoder_divider);

  // Source and calibration.
  if (given_source) {  // a test's own (head_testing.hpp): its calibration from --calib
    pitch_um = static_cast<std::int32_t>(std::lround(o.pitch_mm * 1000.0));
    if (o.calib_path.empty()) return io::outcome::failure(status::invalid_argument, "--calib FILE is needed with a given source");
  } else if (o.source == "sim") {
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
  if (given_source) {
    source = std::move(given_source);
  } else if (o.source.rfind("folder:", 0) == 0) {
    auto s = std::make_unique<folder_source>();
    if (io::outcome e = s->open(o.source.substr(7)); !e.ok()) return e;
    source = std::move(s);
  } else if (o.source.rfind("v4l2:", 0) == 0) {
    auto s = std::make_unique<v4l2_source>();
    if (io::outcome e = s->open(o.source.substr(5), cal.image_width_px, cal.image_height_px, o.pixel_format); !e.ok())
      return e;
    source = std::move(s);
  }
  if (source->width_px() != cal.image_width_px || source->height_px() != cal.image_height_px)
    return io::outcome::failure(status::invalid_argument,
                                "the source's frames are " + std::to_string(source->width_px()) + " x " +
                                    std::to_string(source->height_px()) + " px, the calibration's image " +
                                    std::to_string(cal.image_width_px) + " x " + std::to_string(cal.image_height_px));
  const calib::blob_result br = calib::write_calibration_blob(cal, cal_blob, sizeof cal_blob);
  if (!br.ok()) return io::outcome::failure(status::invalid_argument, "the calibration cannot be written as a blob");
  frames_per_scan = o.scan_frames > 0 ? o.scan_frames : source->frames_per_scan();
  if (frames_per_scan <= 0) return io::outcome::failure(status::invalid_argument, "--scan-frames N is needed with --source " + o.source);

  // Trigger.
  if (given_trigger) trigger.open_input(std::move(given_trigger), given_mode);
  else if (io::outcome e = trigger.open(o.trigger); !e.ok()) return e;
  settings.trigger.mode = trigger.mode();
  edge_camera = !source->paced_by_head() && settings.trigger.mode != proto::trigger_mode::free_run;

  // The frame queue: the source holds its frames (no copy), the queued ones and the one just
  // captured (sources.hpp "Holding frames"), and with a self-paced camera under an edge trigger
  // the frames held between edges (lookback_frames). The queue holds only frames an edge took
  // (never stale ones: they are chosen by their timestamps before they are queued), so it is
  // as long as for free-run: it fills only when the processing is behind.
  const std::uint32_t extra = 1 + (edge_camera ? lookback_frames : 0);
  if (source->max_held_frames() < extra + 1)
    return io::outcome::failure(status::unsupported, "the source cannot hold " + std::to_string(extra + 1) + " frames at once");
  const std::uint32_t slots = std::min<std::uint32_t>(o.frame_queue, source->max_held_frames() - extra);
  if (const status st = source->hold_frames(slots + extra); st != status::ok)
    return io::outcome::failure(st, "the source cannot hold " + std::to_string(slots + extra) + " frames");
  if (io::outcome e = queue.open(slots); !e.ok()) return e;

  // The chain and its maps.
  scan_session_config sc;
  if (io::outcome e = make_session_config(o, cal, pitch_um, frames_per_scan, settings.trigger.mode, sc,
                                         source->bit_depth());
      !e.ok())
    return e;
  sc.true_volume_mm3 = sim != nullptr ? sim->true_volume_mm3() : -1.0;
  if (io::outcome e = session.open(sc, link.sink(), counters); !e.ok()) return e;
  session.set_result_callback([](void* q) { static_cast<frame_queue*>(q)->wake(); }, &queue);
  if (o.analysis_wait_frames > 0)
    session.set_wait_callback(
        [](void* p) {
          const impl& h = *static_cast<const impl*>(p);
          return h.queue.depth() < std::min<std::size_t>(h.opt.analysis_wait_frames, h.queue.capacity());
        },
        this);
  limits.max_level_dn = session.max_level_dn();  // 2^bits - 1 of the source's frames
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

// ---- The acquisition thread ------------------------------------------------------------------

void head::impl::count_captured(std::uint64_t n) noexcept {
  // The scans keep the source's boundaries whatever was lost (scan_session::note_dropped).
  const std::uint64_t total = static_cast<std::uint64_t>(scan_captured) + n;
  const std::uint64_t fps = static_cast<std::uint64_t>(frames_per_scan);
  scans_captured += static_cast<std::int64_t>(total / fps);
  scan_captured = static_cast<std::int32_t>(total % fps);
  if (total >= fps && scan_captured == 0) source->restart_scan();
}

// The source's next frame within timeout_ns, its time counted; an unreadable frame is counted
// (frames_unreadable) and a failure reported once and marked (device_failed). The callers give
// an unreadable frame a place in the scan or none.
status head::impl::next_source_frame(std::int64_t timeout_ns, port::frame_info& info, head_frame& img) noexcept {
  const std::int64_t t0 = monotonic_now_ns();
  const status s = source->next_frame(timeout_ns, info, img);
  counters.render_ns += monotonic_now_ns() - t0;
  if (s == status::ok || s == status::timeout || s == status::buffer_full) return s;
  if (s == status::bad_format) {
    ++counters.frames_unreadable;
    return s;
  }
  std::fprintf(stderr, "ridgeline-head: frame source failed: %.*s\n", static_cast<int>(source->last_error().size()),
               source->last_error().data());
  device_failed = true;
  return s;
}

void head::impl::capture(std::int64_t trigger_ns, std::int64_t encoder_count) noexcept {
  port::frame_info info;
  head_frame img;
  // A bounded wait, so that a command or the stop is seen within 50 ms without frames.
  const status s = next_source_frame(50000000LL, info, img);
  if (s == status::bad_format) {  // unreadable: its place in the scan is kept, as a lost frame
    ++lost_pending;
    count_captured(1);
    return;
  }
  if (s != status::ok) return;  // timeout; buffer full (cannot be: it holds the queue + 1); failed
  if (info.dropped_before != 0) {
    counters.frames_dropped += info.dropped_before;
    if (session.analysing()) counters.frames_lost_in_analysis += info.dropped_before;
    lost_pending += info.dropped_before;
    count_captured(info.dropped_before);
  }
  enqueue(img, info, trigger_ns, encoder_count);
}

void head::impl::enqueue(const head_frame& img, const port::frame_info& info, std::int64_t trigger_ns,
                         std::int64_t encoder_count) noexcept {
  ++counters.frames;
  queued_frame* q = queue.begin_push();
  if (q == nullptr) {  // the processing is behind: this frame is lost, acquisition goes on
    source->release_frame(img.slot);
    ++counters.frames_queue_full;
    if (session.analysing()) ++counters.frames_lost_in_analysis;
    ++lost_pending;
    count_captured(1);
    return;
  }
  q->frame = img;
  q->meta.timestamp_ns = info.timestamp_ns != 0 ? info.timestamp_ns : trigger_ns;
  q->meta.encoder_count = encoder_count;
  q->meta.exposure_us = info.exposure_us != 0 ? info.exposure_us : settings.exposure_us;
  q->lost_before = lost_pending;
  q->skipped_before = skipped_pending;
  skipped_pending = 0;
  q->abandon_before = abandon_next;
  lost_pending = 0;
  abandon_next = false;
  queue.commit_push();
  ++counters.frames_queued;
  count_captured(1);
}

// ---- A self-paced camera under an edge or encoder trigger ----------------------------------

status head::impl::read_camera(std::int64_t timeout_ns, port::frame_info& info, head_frame& img) noexcept {
  const status s = next_source_frame(timeout_ns, info, img);
  if (s != status::ok) return s;  // unreadable: counted, no place (it was no edge's yet)
  if (info.dropped_before != 0) {  // the driver had no buffer: made while no edge asked for them
    counters.frames_dropped += info.dropped_before;
    counters.frames_skipped += info.dropped_before;
    skipped_pending += info.dropped_before;
  }
  if (have_last_frame && info.sequence > last_frame_seq && info.timestamp_ns > last_frame_ts)
    camera_period_ns = (info.timestamp_ns - last_frame_ts) / static_cast<std::int64_t>(info.sequence - last_frame_seq);
  last_frame_seq = info.sequence;
  last_frame_ts = info.timestamp_ns;
  have_last_frame = true;
  return s;
}

void head::impl::skip_frame(const held_frame& f) noexcept {
  source->release_frame(f.img.slot);
  ++counters.frames_dropped;  // captured, not delivered to the scan: the balance's dropped_source
  ++counters.frames_skipped;
  ++skipped_pending;           // reported in the next profile's dropped-before, no place
}

void head::impl::drop_oldest_held() noexcept {
  skip_frame(lookback[0]);
  for (std::uint32_t k = 1; k < lookback_count; ++k) lookback[k - 1] = lookback[k];
  --lookback_count;
}

void head::impl::drain_camera() noexcept {
  // Whatever the camera has ready (bounded: a camera faster than this loop drops in its driver,
  // counted from the sequence gaps); the newest lookback_frames are kept.
  for (std::uint32_t n = 0; n < 64 && !device_failed.load(); ++n) {
    held_frame f;
    const status s = read_camera(0, f.info, f.img);  // into the slot the next capture would use
    if (s == status::bad_format) continue;
    if (s != status::ok) return;
    if (lookback_count == lookback_frames) drop_oldest_held();
    lookback[lookback_count++] = f;
  }
}

std::int64_t head::impl::edge_wait_ns() const noexcept {
  // The frame exposed at or after the edge ends within about a frame period plus the exposure;
  // four periods and 200 ms of slack for a loaded machine, at most 5 s.
  const std::int64_t exposure_ns = static_cast<std::int64_t>(settings.exposure_us) * 1000;
  return std::min<std::int64_t>(200000000LL + 4 * camera_period_ns + exposure_ns, 5000000000LL);
}

void head::impl::capture_edge() noexcept {
  // The frames held since the last edge first: those exposed before this edge are skipped.
  while (lookback_count > 0 && lookback[0].info.timestamp_ns < edge.trigger_ns) drop_oldest_held();
  if (lookback_count > 0) {
    const held_frame f = lookback[0];
    for (std::uint32_t k = 1; k < lookback_count; ++k) lookback[k - 1] = lookback[k];
    --lookback_count;
    edge_pending = false;
    enqueue(f.img, f.info, edge.trigger_ns, edge.encoder_count);
    return;
  }
  // Then the camera, until its first frame exposed at or after the edge, or the deadline. At
  // most 50 ms per call, so that a command or the stop is seen (the edge stays pending).
  const std::int64_t slice_end = monotonic_now_ns() + 50000000LL;
  while (!device_failed.load()) {
    const std::int64_t now = monotonic_now_ns();
    if (now >= edge_deadline_ns) {
      // No frame: the camera stopped or stalls. Counted; the edge's place in the scan is kept
      // as a lost frame, so that the scan's rows stay on the edges.
      ++counters.edge_timeouts;
      ++lost_pending;
      count_captured(1);
      edge_pending = false;
      if (now - last_timeout_note_ns >= 1000000000LL) {
        std::fprintf(stderr, "ridgeline-head: no frame from the camera within %lld ms of a trigger edge (%llu so far)\n",
                     static_cast<long long>((edge_deadline_ns - edge.trigger_ns) / 1000000),
                     static_cast<unsigned long long>(counters.edge_timeouts.load()));
        last_timeout_note_ns = now;
      }
      return;
    }
    if (now >= slice_end) return;
    held_frame f;
    const status s = read_camera(std::min(edge_deadline_ns, slice_end) - now, f.info, f.img);
    if (s == status::timeout || s == status::bad_format) continue;
    if (s != status::ok) return;  // buffer_full cannot be (a slot is kept for it); a failure is noted
    if (f.info.timestamp_ns < edge.trigger_ns) {
      skip_frame(f);
      continue;
    }
    edge_pending = false;
    enqueue(f.img, f.info, edge.trigger_ns, edge.encoder_count);
    return;
  }
}

void head::impl::acquisition_loop() noexcept {
  // Short waits to the next free-run trigger are slept precisely (the default timer slack of
  // 50 us is half a 10 kHz period).
  (void)prctl(PR_SET_TIMERSLACK, 1000UL, 0, 0, 0);
  if (opt.rt_priority > 0) {
    sched_param sp{};
    sp.sched_priority = static_cast<int>(opt.rt_priority);
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (e != 0)
      std::fprintf(stderr, "ridgeline-head: --rt-priority %u refused (%s): the acquisition runs at normal priority\n",
                   static_cast<unsigned>(opt.rt_priority), std::strerror(e));
  }
  while (!acq_stop.load()) {
    if (pause_req.load()) {
      std::unique_lock<std::mutex> lk(ctl_m);
      paused = true;
      ctl_cv.notify_all();
      ctl_cv.wait(lk, [&] { return !pause_req.load() || acq_stop.load(); });
      paused = false;
      continue;
    }
    if (device_failed.load()) break;
    if (opt.max_scans > 0 && scans_captured >= opt.max_scans) break;  // every frame of the last scan is in
    std::int64_t now = monotonic_now_ns();
    std::int64_t wait = 5000000;
    if (settings.running && edge_camera) {
      if (!edge_pending) {
        trigger_due due;
        if (trigger.poll(now, settings.trigger, false, due, wait)) {
          edge = due;
          edge_pending = true;
          edge_deadline_ns = due.trigger_ns + edge_wait_ns();
        } else {
          drain_camera();
        }
      }
      if (edge_pending) capture_edge();
      wait = 0;
    } else if (settings.running) {
      const bool paced = source->paced_by_head();
      trigger_due due;
      if (trigger.poll(now, settings.trigger, paced, due, wait)) {
        capture(due.trigger_ns, due.encoder_count);
        now = monotonic_now_ns();
        counters.ticks_skipped += trigger.captured(now, settings.trigger);
        wait = trigger.wait_ns(now, paced);
      }
    }
    if (wait > 0) {
      std::unique_lock<std::mutex> lk(ctl_m);
      ctl_cv.wait_for(lk, std::chrono::nanoseconds(wait), [&] { return pause_req.load() || acq_stop.load(); });
    }
  }
  while (lookback_count > 0) drop_oldest_held();  // captured, never an edge's: skipped
  {
    std::lock_guard<std::mutex> lk(ctl_m);
    acq_running = false;
    acq_done = true;
  }
  ctl_cv.notify_all();
  queue.wake();
}

void head::impl::pause_acquisition() {
  std::unique_lock<std::mutex> lk(ctl_m);
  if (!acq_running) return;
  pause_req = true;
  ctl_cv.notify_all();
  ctl_cv.wait(lk, [&] { return paused || !acq_running; });
}

void head::impl::resume_acquisition() {
  {
    std::lock_guard<std::mutex> lk(ctl_m);
    pause_req = false;
  }
  ctl_cv.notify_all();
}

void head::impl::stop_acquisition() {
  {
    std::lock_guard<std::mutex> lk(ctl_m);
    acq_stop = true;
  }
  ctl_cv.notify_all();
  if (acq.joinable()) acq.join();  // within one next_frame (at most its 50 ms wait) or one render
}

// ---- The processing thread -------------------------------------------------------------------

void head::impl::process(queued_frame& f) noexcept {
  if (f.abandon_before) session.abandon();
  session.note_dropped(f.lost_before);
  session.note_skipped(f.skipped_before);
  const result<frame_outcome> r = session.push_frame(f.frame, f.meta);
  source->release_frame(f.frame.slot);
  if (!r) {
    std::fprintf(stderr, "ridgeline-head: %s\n", r.error() == status::bad_format ? "a frame of another bit depth than the session's"
                                                  : "the chain refused the thresholds; the previous ones are kept");
    device_failed = true;
  }
}

void head::impl::service_links(std::int64_t now) noexcept {
  link.service(0);
  last_service_ns = now;
}

void head::impl::send_health(std::int64_t now) {
  const head_counters& k = counters;
  proto::health_message h;
  h.uptime_ms = static_cast<std::uint64_t>((now - start_ns) / 1000000);
  // Read downstream first, so that no stage shows more out than in.
  h.scans_measured = static_cast<std::uint32_t>(k.scans_measured);
  h.scans_unmeasured = static_cast<std::uint32_t>(k.scans_unmeasured);
  h.scans_analysis_busy = static_cast<std::uint32_t>(k.scans_analysis_busy);
  h.frames_processed = k.frames_processed;
  h.dropped_chain = k.frames_failed;
  h.dropped_unsent = k.frames_unsent;
  h.frames_queued = k.frames_queued;
  h.dropped_queue_full = k.frames_queue_full;
  h.dropped_source = k.frames_dropped;
  h.dropped_unreadable = k.frames_unreadable;
  h.frames_captured = k.frames + h.dropped_source + h.dropped_unreadable;
  h.frames_dropped = h.dropped_source + h.dropped_unreadable + h.dropped_queue_full + h.dropped_chain + h.dropped_unsent;
  h.frame_queue_depth = static_cast<std::uint16_t>(std::min<std::size_t>(queue.depth(), 65535));
  h.frame_queue_capacity = static_cast<std::uint16_t>(std::min<std::size_t>(queue.capacity(), 65535));
  h.analyses_in_flight = static_cast<std::uint8_t>(session.analyses_in_flight());
  h.edge_timeouts = k.edge_timeouts;
  h.ticks_skipped = k.ticks_skipped;
  const port::sink_counters sc = link.sink().counters();
  h.link_dropped = sc.frames_dropped;
  const link_stats ls = link.stats();
  const std::size_t queued = ls.fullest_queue_bytes;
  h.frames_rejected = ls.frames_rejected;
  const std::size_t per_frame = k.profiles_sent > 0 ? k.profile_bytes / k.profiles_sent : 1;
  h.queue_depth_frames = static_cast<std::uint16_t>(std::min<std::size_t>(queued / std::max<std::size_t>(per_frame, 1), 65535));
  h.queue_capacity_frames = static_cast<std::uint16_t>(
      std::min<std::size_t>(static_cast<std::size_t>(opt.queue_kb) * 1024u / std::max<std::size_t>(per_frame, 1), 65535));
  std::uint8_t buf[proto::frame_overhead_bytes + proto::health_payload_bytes + 16];
  const result<std::size_t> n = proto::encode_health(h, buf, sizeof buf);
  if (n) {
    (void)link.sink().send_frame(buf, *n);
    ++counters.health_sent;
  }
  web.publish_health(h, counters);
}

std::size_t head::impl::handle(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply,
                               std::size_t capacity) {
  // The processing thread, inside link.service(): the acquisition waits at the top of its loop.
  pause_acquisition();
  command_context c{settings, limits, session, *source, trigger, cal_blob, sizeof cal_blob, opt.serial_number, counters};
  const std::size_t n = ridgeline::head::handle_command(c, payload, bytes, reply, capacity);
  if (c.abandon_scan) {
    abandon_next = true;  // at the next queued frame: the frames queued before the stop are the old scan's
    scan_captured = 0;
    lost_pending = 0;
    edge_pending = false;  // an edge before the stop takes no frame of the next scan
  }
  web.publish_settings(settings, limits);  // from any link: the page shows what the head has
  resume_acquisition();
  return n;
}

head::head() : impl_(std::make_unique<impl>()) {}
head::~head() {
  if (impl_) impl_->stop_acquisition();
}

io::outcome head::open(const head_options& o) { return impl_->setup(o); }

namespace {
// The calling thread at SCHED_FIFO rt_priority - 1 while it lives (rt_priority >= 2), its own
// policy back at the end. Refused by the system: said once on stderr, nothing changed.
class processing_priority {
 public:
  explicit processing_priority(std::uint32_t rt_priority) noexcept {
    if (rt_priority < 2) return;
    if (pthread_getschedparam(pthread_self(), &policy_, &param_) != 0) return;
    sched_param sp{};
    sp.sched_priority = static_cast<int>(rt_priority) - 1;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (e != 0) {
      std::fprintf(stderr, "ridgeline-head: SCHED_FIFO %d for the processing refused (%s): it runs at normal priority\n",
                   sp.sched_priority, std::strerror(e));
      return;
    }
    changed_ = true;
  }
  ~processing_priority() {
    if (changed_) (void)pthread_setschedparam(pthread_self(), policy_, &param_);
  }
  processing_priority(const processing_priority&) = delete;
  processing_priority& operator=(const processing_priority&) = delete;

 private:
  bool changed_ = false;
  int policy_ = SCHED_OTHER;
  sched_param param_{};
};
}  // namespace

int head::run(const std::atomic<bool>& stop, std::uint32_t flush_timeout_ms) {
  impl& s = *impl_;
  if (s.acq.joinable() || s.acq_done) return 1;  // run() once per open()
  {
    std::lock_guard<std::mutex> lk(s.ctl_m);
    s.acq_running = true;
  }
  s.acq = std::thread([&s] { s.acquisition_loop(); });
  // --rt-priority N >= 2: the processing (this thread, until run() returns) at SCHED_FIFO
  // N - 1, below the acquisition and above every normal thread (the analysis, a receiver on the
  // same machine), so that a frame is not left waiting while another thread has the core.
  const processing_priority keep_priority(s.opt.rt_priority);
  const std::int64_t service_ns = 1000000;  // the links are polled at least every 1 ms
  bool tail_noted = false;
  while (!stop.load() && !s.device_failed.load()) {
    std::int64_t now = monotonic_now_ns();
    const std::int64_t wait = std::max<std::int64_t>(
        std::min(s.next_health_ns - now, s.last_service_ns + service_ns - now), 0);
    queued_frame* const f = s.queue.front(wait);
    if (f != nullptr) {
      // More frames behind this one: its profile waits in the client queues and leaves with
      // theirs (links::hold_writes); the last of a backlog writes them all. A write costs
      // about the same whatever its size, so a backlog drains faster and no latency is added
      // when the head keeps up.
      s.link.hold_writes(s.queue.depth() > 1);
      s.process(*f);
      s.queue.pop();
      if (s.queue.depth() == 0) s.link.hold_writes(false);
    }
    (void)s.session.poll_results();
    now = monotonic_now_ns();
    // The links: after a frame, every 200 us (a poll() per profile would cost a few us a frame;
    // send_frame and hold_writes(false) write the queued bytes themselves); when no frame came
    // (the wait above ran out), at once.
    if (now - s.last_service_ns >= 200000 || f == nullptr) s.service_links(now);
    s.web.serve(s);  // a command from the web page, through handle() like the links'
    if (now >= s.next_health_ns) {
      s.send_health(now);
      s.next_health_ns += static_cast<std::int64_t>(s.opt.health_ms) * 1000000;
      if (s.next_health_ns < now) s.next_health_ns = now + static_cast<std::int64_t>(s.opt.health_ms) * 1000000;
    }
    if (s.acq_done.load() && s.queue.depth() == 0) {
      // The acquisition ended (max_scans, a device failure): the last scan's lost tail, the
      // analysis in flight, then out.
      if (!tail_noted) {
        s.session.note_dropped(s.lost_pending);
        (void)s.session.end_lost_scan();
        tail_noted = true;
      }
      if (s.session.analyses_in_flight() == 0) break;
    }
  }
  // Shutdown: the acquisition thread first (bounded by one next_frame), then what it queued,
  // then the analysis in flight (bounded by one analysis), then the links' queues get a
  // bounded time to drain.
  s.stop_acquisition();
  while (queued_frame* f = s.queue.front(0)) {
    if (!s.device_failed.load()) s.process(*f);
    else ++s.counters.frames_failed;  // a failed chain takes nothing more: counted, not sent
    s.queue.pop();
  }
  if (!tail_noted) {
    s.session.note_dropped(s.lost_pending);
    (void)s.session.end_lost_scan();
  }
  s.web.close();  // no more commands from the page; then its server stops
  s.http.close();
  (void)s.session.finish_analysis(5000000000LL);
  (void)s.source->stop();
  s.send_health(monotonic_now_ns());  // the final counts: nothing in flight any more
  s.link.flush_and_close(flush_timeout_ms);
  return s.device_failed.load() ? 1 : 0;
}

std::uint16_t head::tcp_port() const noexcept { return impl_->link.tcp_port(); }
std::uint16_t head::http_port() const noexcept { return impl_->http.port(); }
const head_counters& head::counters() const noexcept { return impl_->counters; }
double head::true_volume_mm3() const noexcept { return impl_->sim ? impl_->sim->true_volume_mm3() : 0.0; }
std::int32_t head::scan_frames() const noexcept { return impl_->frames_per_scan; }
void head::keep_built_maps(bool on) noexcept { impl_->session.keep_built_maps(on); }
const depth_map& head::built_map() const noexcept { return impl_->session.built_map(); }

io::outcome head_test_access::open(head& h, const head_options& o, std::unique_ptr<scan_source> source,
                                   std::unique_ptr<port::trigger_input> trigger, proto::trigger_mode mode) {
  return h.impl_->setup(o, std::move(source), std::move(trigger), mode);
}

}  // namespace ridgeline::head
