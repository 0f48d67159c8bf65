// The head in-process with a camera that runs on its own clock under an edge trigger
// (firmware/linux/README.md "What it does"): a fake free-running camera (frames exposed every
// period from a known start, each delivered at its end, a driver with a fixed number of
// buffers that drops what it has no buffer for) and edges at known times. On each edge the head
// must take exactly the camera's first frame exposed at or after it, count every other frame as
// skipped (in no scan place), keep the health balance, and, when the camera stops, report the
// edges' timeouts without hanging.
#include <doctest/doctest.h>

#include <sys/stat.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "head_testing.hpp"
#include "trigger.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/sim/calib_scene.hpp"

#if defined(RIDGELINE_HEAD_TEST_WORK_DIR)

namespace ridgeline_test_head_trigger {

using namespace ridgeline;
using port::monotonic_now_ns;

constexpr std::int64_t ms = 1000000;
constexpr std::int32_t frame_w_px = 160, frame_h_px = 120;

void sleep_until_ns(std::int64_t t) {
  const std::int64_t d = t - monotonic_now_ns();
  if (d <= 0) return;
  timespec ts{static_cast<time_t>(d / 1000000000LL), static_cast<long>(d % 1000000000LL)};
  nanosleep(&ts, nullptr);
}

// The time both fakes count from, set by the test once its client is connected (until then the
// camera makes no frame and no edge comes).
struct fake_clock {
  std::atomic<std::int64_t> t0_ns{std::int64_t{1} << 60};
};

// Frame k is exposed from t0 + k * period (its timestamp, the start of exposure) and delivered at
// t0 + (k + 1) * period, into one of the driver's buffers (held_frames_limit() + 2, as
// v4l2_source asks) if one is free, else dropped (a gap in the sequence numbers). Frames from
// stop_frame on never come.
class fake_camera final : public head::scan_source {
 public:
  fake_camera(const fake_clock& clock, std::int64_t period_ns, std::int64_t stop_frame)
      : clock_(clock), period_(period_ns), stop_(stop_frame), pixels_(static_cast<std::size_t>(frame_w_px * frame_h_px), 0) {}

  int bit_depth() const noexcept override { return 8; }
  std::int32_t width_px() const noexcept override { return frame_w_px; }
  std::int32_t height_px() const noexcept override { return frame_h_px; }
  std::int32_t frames_per_scan() const noexcept override { return 0; }
  bool paced_by_head() const noexcept override { return false; }
  status start() noexcept override {
    started_ = true;
    free_all_slots();
    return status::ok;
  }
  status stop() noexcept override {
    started_ = false;
    free_all_slots();
    return status::ok;
  }
  status next_frame(std::int64_t timeout_ns, port::frame_info& info, head::head_frame& frame) noexcept override {
    if (!started_) return status::out_of_order;
    std::uint32_t slot = 0;
    if (!take_slot(slot)) return refuse_full();
    const std::int64_t deadline = monotonic_now_ns() + std::max<std::int64_t>(timeout_ns, 0);
    const std::int64_t t0_ = clock_.t0_ns.load();
    while (true) {
      const std::int64_t now = monotonic_now_ns();
      fill(t0_, now, slot);
      if (!ready_.empty()) {
        const std::int64_t k = ready_.front();
        ready_.pop_front();
        info.sequence = static_cast<std::uint64_t>(k);
        info.timestamp_ns = t0_ + k * period_;
        info.dropped_before = static_cast<std::uint32_t>(k - delivered_last_ - 1);
        info.exposure_us = 0;
        delivered_last_ = k;
        ++delivered_;
        frame = head::head_frame::of(image_view<std::uint8_t>{pixels_.data(), width_px(), height_px(), width_px(), 8}, slot);
        return status::ok;
      }
      if (now >= deadline) {
        release_frame(slot);
        return status::timeout;
      }
      sleep_until_ns(std::min(deadline, t0_ + (next_ + 1) * period_));
    }
  }
  /// The last frame delivered (-1: none): the head has seen frames 0 .. this, delivered or in gaps.
  std::int64_t last_delivered() const noexcept { return delivered_last_; }
  std::int64_t delivered() const noexcept { return delivered_; }
  std::int64_t driver_dropped() const noexcept { return dropped_; }

 private:
  // Frames whose end has passed go into free driver buffers, or are dropped.
  void fill(std::int64_t t0_, std::int64_t now, std::uint32_t taking_slot) noexcept {
    const std::uint32_t buffers = held_frames_limit() + 2;
    for (; next_ < stop_ && t0_ + (next_ + 1) * period_ <= now; ++next_) {
      const std::uint32_t held = frames_held() - (slot_held(taking_slot) ? 1u : 0u);
      if (held + ready_.size() < buffers) ready_.push_back(next_);
      else ++dropped_;
    }
  }

  const fake_clock& clock_;
  std::int64_t period_, stop_;
  std::vector<std::uint8_t> pixels_;  // every frame is the same dark image: only the times matter here
  std::deque<std::int64_t> ready_;
  std::int64_t next_ = 0, delivered_last_ = -1, delivered_ = 0, dropped_ = 0;
};

// Rising edges at given times after t0, each seen by the head `late_ns` after it (its timestamp
// is still the edge's): wait_edge returns it once the clock passes t0 + time + late.
struct edge_at {
  std::int64_t t_ns, late_ns;  // t_ns: from t0
};
class fake_edges final : public port::trigger_input {
 public:
  fake_edges(const fake_clock& clock, std::vector<edge_at> e) : clock_(clock), edges_(std::move(e)) {}
  status wait_edge(std::int64_t timeout_ns, port::trigger_event& ev) noexcept override {
    const std::int64_t deadline = monotonic_now_ns() + timeout_ns;
    if (next_ >= edges_.size()) {
      sleep_until_ns(deadline);
      return status::timeout;
    }
    const edge_at& e = edges_[next_];
    const std::int64_t t = clock_.t0_ns.load() + e.t_ns;
    sleep_until_ns(std::min(deadline, t + e.late_ns));
    if (monotonic_now_ns() < t + e.late_ns) return status::timeout;
    ev.timestamp_ns = t;
    ev.kind = port::edge::rising;
    ev.sequence = ++next_;
    ev.missed_before = 0;
    return status::ok;
  }
  std::string_view last_error() const noexcept override { return {}; }

 private:
  const fake_clock& clock_;
  std::vector<edge_at> edges_;
  std::size_t next_ = 0;
};

struct stream {
  std::vector<proto::profile_header> profiles;
  std::vector<proto::health_message> health;
  std::size_t undecodable = 0;
};

// Reads the head's stream over loopback until `done` or the timeout, then (after stop) to its close.
struct client {
  port::tcp_client tcp;
  std::unique_ptr<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>> dec =
      std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<proto::profile_point> pts = std::vector<proto::profile_point>(4096);
  stream s;
  void pump(std::int64_t timeout_ns) {
    std::uint8_t buf[65536];
    std::size_t got = 0;
    while (tcp.is_open() && tcp.read(buf, sizeof buf, timeout_ns, got) == status::ok && got > 0) {
      timeout_ns = 0;
      dec->feed(buf, got, [&](const proto::frame_view& f) {
        if (f.type == proto::message_type::profile) {
          const result<proto::profile_header> h = proto::decode_profile(f, pts.data(), pts.size());
          if (h) s.profiles.push_back(*h); else ++s.undecodable;
        } else if (f.type == proto::message_type::health) {
          const result<proto::health_message> h = proto::decode_health(f.payload, f.payload_bytes);
          if (h) s.health.push_back(*h); else ++s.undecodable;
        }
      });
    }
  }
};

struct run_result {
  stream s;
  head::head_counters k;
  std::int64_t t0 = 0;  // the fakes' time origin
  std::int64_t last_delivered = -1, delivered = 0, driver_dropped = 0;
  double stop_s = 0;  // from the stop to run()'s return
  int rc = -1;
};

// One head on the fake camera and edges: runs until `profiles` arrived (or 10 s), then
// `linger_ns` more, then stops it.
run_result run_head(std::int64_t period_ns, std::int64_t stop_frame, std::vector<edge_at> edges, std::size_t profiles,
                    std::int64_t linger_ns) {
  ::mkdir(RIDGELINE_HEAD_TEST_WORK_DIR, 0755);  // (exists: fine)
  const std::string cal = std::string(RIDGELINE_HEAD_TEST_WORK_DIR) + "/trigger_cal.bin";
  REQUIRE(io::write_calibration_blob_file(cal, sim::exact_sensor_calibration(sim::default_calib_scene(frame_w_px, frame_h_px))).ok());
  head::head_options o;
  o.calib_path = cal;
  o.scan_frames = 4;
  o.tcp = "127.0.0.1:0";
  o.quiet = true;
  o.health_ms = 100;
  fake_clock clock;
  auto cam = std::make_unique<fake_camera>(clock, period_ns, stop_frame);
  fake_camera& camera = *cam;
  head::head h;
  const io::outcome r = head::head_test_access::open(h, o, std::move(cam),
                                                      std::make_unique<fake_edges>(clock, std::move(edges)),
                                                      proto::trigger_mode::external);
  REQUIRE_MESSAGE(r.ok(), r.error);
  std::atomic<bool> stop{false};
  run_result out;
  std::thread t([&] { out.rc = h.run(stop); });
  client cl;
  REQUIRE(cl.tcp.connect("127.0.0.1", h.tcp_port(), 2000 * ms).ok());
  cl.pump(20 * ms);  // the head has served the new client (its poll runs every 1 ms)
  out.t0 = monotonic_now_ns() + 20 * ms;
  clock.t0_ns = out.t0;
  const std::int64_t end = monotonic_now_ns() + 10000 * ms;
  while (cl.s.profiles.size() < profiles && monotonic_now_ns() < end) cl.pump(5 * ms);
  const std::int64_t linger_end = monotonic_now_ns() + linger_ns;
  while (monotonic_now_ns() < linger_end) cl.pump(5 * ms);
  const std::int64_t t_stop = monotonic_now_ns();
  stop = true;
  t.join();
  out.stop_s = static_cast<double>(monotonic_now_ns() - t_stop) * 1e-9;
  const std::int64_t drain_end = monotonic_now_ns() + 2000 * ms;
  while (!cl.tcp.disconnected() && monotonic_now_ns() < drain_end) cl.pump(5 * ms);
  out.s = cl.s;
  out.k = h.counters();
  out.last_delivered = camera.last_delivered();
  out.delivered = camera.delivered();
  out.driver_dropped = camera.driver_dropped();
  return out;
}

// Every frame the head saw is counted once, as taken or skipped, and the stages balance.
void check_balance(const run_result& r) {
  const head::head_counters& k = r.k;
  CHECK(k.frames + k.frames_dropped + k.frames_unreadable == static_cast<std::uint64_t>(r.last_delivered + 1));
  CHECK(k.frames_dropped == k.frames_skipped);  // nothing else was lost
  CHECK(k.frames == k.frames_queued + k.frames_queue_full);
  CHECK(k.frames_queued == k.frames_processed + k.frames_failed + k.frames_unsent);
  CHECK(k.frames_processed == r.s.profiles.size());
  REQUIRE_FALSE(r.s.health.empty());
  const proto::health_message& h = r.s.health.back();  // the final one: nothing in flight
  CHECK(h.balanced());
  CHECK(h.frames_in_flight() == 0);
  CHECK(h.dropped_source == k.frames_dropped);
  CHECK(h.frames_captured == static_cast<std::uint64_t>(r.last_delivered + 1));
  CHECK(h.edge_timeouts == k.edge_timeouts);  // the edges without a frame reach the host too
  CHECK(h.ticks_skipped == 0);                // an edge trigger has no free-run ticks
  CHECK(r.s.undecodable == 0);
}

TEST_CASE("head trigger: a free-running camera under an edge trigger gives the first frame exposed at or after each edge") {
  // 4 ms frames; edges at known fractions of a frame, several frames apart, some exactly on a
  // frame's start (at or after: that frame), some seen late by the head (the frame is already
  // read and held when the edge is seen), one seen later than the frames it skips.
  const std::int64_t period = 4 * ms;
  struct plan {
    std::int64_t frame;   // the edge falls in this frame's exposure
    int tenths;           // ... this far into it (0: exactly at its start)
    std::int64_t late_ns; // when the head sees it, after the edge
  };
  const plan plans[] = {{6, 5, 0},           {9, 0, 0},           {13, 1, 0},          {17, 9, 0},
                        {20, 5, 2 * period}, {26, 0, period},     {29, 3, 0},          {30, 7, 0},
                        {36, 5, 3 * period}, {41, 2, 0},          {47, 0, 2 * period}, {52, 8, period / 2}};
  std::vector<edge_at> edges;
  std::vector<std::int64_t> want;  // the frame each edge must take
  for (const plan& p : plans) {
    edges.push_back({p.frame * period + p.tenths * period / 10, p.late_ns});
    want.push_back(p.tenths == 0 ? p.frame : p.frame + 1);
  }
  const run_result r = run_head(period, 1000000, edges, want.size(), 60 * ms);
  const std::int64_t t0 = r.t0;
  CHECK(r.rc == 0);
  REQUIRE(r.s.profiles.size() == want.size());
  std::int64_t prev = -1;
  for (std::size_t i = 0; i < want.size(); ++i) {
    const proto::profile_header& p = r.s.profiles[i];
    CAPTURE(i);
    CHECK(static_cast<std::int64_t>(p.timestamp_ns) == t0 + want[i] * period);  // exactly that frame
    CHECK(static_cast<std::int64_t>(p.timestamp_ns) >= t0 + edges[i].t_ns);
    // The frames between the previous edge's and this one are reported before it, skipped.
    CHECK(p.dropped_frames_before == want[i] - prev - 1);
    if (i > 0) CHECK(p.sequence == r.s.profiles[i - 1].sequence + 1);  // skipped frames have no places
    prev = want[i];
  }
  CHECK(r.k.frames == want.size());
  CHECK(r.k.edge_timeouts == 0);
  check_balance(r);
  MESSAGE("frames seen " << r.last_delivered + 1 << ", taken " << r.k.frames << ", skipped " << r.k.frames_skipped
                         << " (the driver dropped " << r.driver_dropped << ")");
}

TEST_CASE("head trigger: a camera that stops: its edges time out, counted and reported, no hang") {
  // Frames 0 .. 19 (80 ms), then none. Two edges while it runs, two after it stopped.
  const std::int64_t period = 4 * ms;
  const std::vector<edge_at> edges = {{5 * period + period / 2, 0}, {12 * period, 0}, {30 * period, 0}, {40 * period, 0}};
  // Each timed-out edge waits 200 ms + 4 periods + the exposure (1 ms): about 0.22 s.
  const run_result r = run_head(period, 20, edges, 2, 500 * ms);  // both timeouts are over about 0.4 s after t0
  const std::int64_t t0 = r.t0;
  CHECK(r.rc == 0);
  REQUIRE(r.s.profiles.size() == 2);
  CHECK(static_cast<std::int64_t>(r.s.profiles[0].timestamp_ns) == t0 + 6 * period);
  CHECK(static_cast<std::int64_t>(r.s.profiles[1].timestamp_ns) == t0 + 12 * period);
  CHECK(r.k.edge_timeouts == 2);
  CHECK(r.last_delivered == 19);  // every frame the camera made reached the head
  CHECK(r.stop_s < 1.0);          // the stop is seen within one bounded wait
  check_balance(r);
}

// The free-run timer alone, on a simulated clock: a head that wakes late by random amounts.
// Every tick on the grid t0 + k period is either taken or skipped (taken + skipped = the ticks
// due by the last poll); up to catch_up_ticks periods late nothing is skipped and the rate is the
// period's; further behind, the oldest ticks are skipped and the burst stays bounded.
struct free_run_sim {
  ridgeline::head::trigger_scheduler t;
  ridgeline::proto::trigger_settings s;
  std::int64_t t0 = 1000000000, now = 0, taken = 0, skipped = 0, max_burst = 0;
  explicit free_run_sim(std::uint32_t period_us) {
    s.mode = ridgeline::proto::trigger_mode::free_run;
    s.free_run_period_us = period_us;
    t.restart(t0);
    now = t0;
  }
  // One wake-up at `now`: every frame due is taken (each capture costs capture_ns).
  void wake(std::int64_t capture_ns) {
    std::int64_t burst = 0;
    for (;;) {
      ridgeline::head::trigger_due due;
      std::int64_t wait = 0;
      if (!t.poll(now, s, /*paced_by_head=*/true, due, wait)) break;
      now += capture_ns;
      skipped += static_cast<std::int64_t>(t.captured(now, s));
      ++taken;
      ++burst;
      REQUIRE(burst < 1000);  // never a burst without end
    }
    max_burst = std::max(max_burst, burst);
  }
  std::int64_t wait_ns() const { return t.wait_ns(now, true); }
  std::int64_t ticks_due() const { return (now - t0) / (static_cast<std::int64_t>(s.free_run_period_us) * 1000) + 1; }
};

TEST_CASE("head trigger: the free-run timer keeps its grid through late wake-ups, skips only beyond its catch-up, counted") {
  std::mt19937_64 rng(20261224);
  for (const std::uint32_t period_us : {100u, 200u, 1000u}) {
    CAPTURE(period_us);
    const std::int64_t p = static_cast<std::int64_t>(period_us) * 1000;
    const std::int64_t catch_up = ridgeline::head::trigger_scheduler::catch_up_ticks;
    // Late by up to catch_up - 0.5 periods after each wait, captures of 10 us: no tick skipped.
    free_run_sim a(period_us);
    std::uniform_int_distribution<std::int64_t> late(0, catch_up * p - p / 2);
    for (int i = 0; i < 5000; ++i) {
      a.wake(10000);
      a.now += a.wait_ns() + late(rng);
    }
    a.wake(10000);
    CHECK(a.skipped == 0);
    CHECK(a.taken == a.ticks_due());
    // The ticks due at the wake-up, and those that fall due during the burst's captures.
    const std::int64_t capture_ns = 10000;
    CHECK(a.max_burst <= catch_up + 1 + ((catch_up + 1) * capture_ns + p - capture_ns - 1) / (p - capture_ns));
    CHECK(a.max_burst >= 2);  // it did catch up
    // Stalls of 3..40 periods now and then: what is more than catch_up behind is skipped, the
    // rest taken; every tick is one or the other.
    free_run_sim b(period_us);
    std::uniform_int_distribution<std::int64_t> stall(3 * p, 40 * p);
    std::int64_t stalls_beyond = 0;
    for (int i = 0; i < 2000; ++i) {
      b.wake(5000);
      const std::int64_t extra = i % 50 == 7 ? stall(rng) : 0;
      stalls_beyond += extra > (catch_up + 1) * p ? 1 : 0;
      b.now += b.wait_ns() + extra;
    }
    b.wake(5000);
    CHECK(b.taken + b.skipped == b.ticks_due());
    CHECK(b.skipped > 0);
    CHECK(stalls_beyond > 0);
    CHECK(b.max_burst <= catch_up + 2 + ((catch_up + 2) * 5000 + p - 5000 - 1) / (p - 5000));
    // Each stall of s periods skips about s - catch_up ticks: at most 40 per stall of 40 stalls.
    CHECK(b.skipped <= 40 * 40);
  }
}

}  // namespace ridgeline_test_head_trigger

#endif
