// The head (ridgeline::head::head, firmware/linux) end to end inside the test VM
// (scripts/vm-test): in-process, its run() on a thread, its frames from vivid through V4L2, its
// triggers from gpio-sim lines this program drives, its profiles read back over loopback TCP.
//
//   vm_head_test [/dev/videoN]   (needs vivid, gpio-sim and configfs, as vm_gpio_test)
//
// Four heads one after the other, each on /dev/videoN (640 x 480 at 25 fps, the calibration the
// simulator's default scene has, written here as a blob):
//   1. free-run, started by a start command, at GREY and at Y16 (--pixel-format): every frame
//      captured arrives as a profile, the sequences are dense, a scan-end follows every
//      --scan-frames profiles, the frames vivid dropped (sequence gaps) are in the profiles'
//      dropped-before and the head's counter;
//   2. gpio:CHIP:0 (GREY): one profile per rising edge, none for a falling edge or without edges,
//      none exposed before its edge, and most the first frame after it (within one frame
//      period; vivid drops frames under load), with vivid stamping the end of the frame (its default:
//      the port layer moves the stamp back by the frame interval) and, when vivid has the
//      control, the start of exposure;
//   3. encoder:CHIP:2:3 (GREY) with --encoder-divider 4: one profile per 4 quadrature counts, forward
//      and back, each carrying the encoder count.
// The gpio-sim chip is its own (configfs "ridgeline-head", 4 lines), apart from vm_gpio_test's.
#include <fcntl.h>
#include <linux/videodev2.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "ridgeline/head/head.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/scan_scene.hpp"
#include "vm_check.hpp"

namespace {

using namespace ridgeline;
using ridgeline_vm::checker;
using port::monotonic_now_ns;

constexpr std::int64_t ms = 1000000;
constexpr std::int32_t width_px = 640, height_px = 480;
constexpr std::uint32_t fps = 25;
const char* g_device = "/dev/video0";
const char* g_calib = "/tmp/head_calib.blob";

void sleep_ms(int n) {
  timespec ts{n / 1000, static_cast<long>(n % 1000) * 1000000L};
  nanosleep(&ts, nullptr);
}

// ---------------------------------------------------------------------------------------------
// Set-up: loopback, vivid's size and rate, the calibration, a gpio-sim chip.
// ---------------------------------------------------------------------------------------------
bool loopback_up() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return false;
  ifreq r{};
  std::strncpy(r.ifr_name, "lo", IFNAMSIZ - 1);
  bool ok = ::ioctl(fd, SIOCGIFFLAGS, &r) == 0;
  r.ifr_flags = static_cast<short>(r.ifr_flags | IFF_UP | IFF_RUNNING);
  ok = ok && ::ioctl(fd, SIOCSIFFLAGS, &r) == 0;
  ::close(fd);
  return ok;
}

// GREY at the calibration's size and 25 fps: vivid keeps the frame interval of a size across
// opens, so the head's own S_FMT (same size, no S_PARM) gets it. Returns the frame period, ns.
std::int64_t prepare_vivid(checker& c) {
  const int fd = ::open(g_device, O_RDWR);
  if (fd < 0) {
    c.check(false, "open %s: %s", g_device, std::strerror(errno));
    return 0;
  }
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix.width = width_px;
  f.fmt.pix.height = height_px;
  f.fmt.pix.pixelformat = V4L2_PIX_FMT_GREY;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  const bool fmt_ok = ::ioctl(fd, VIDIOC_S_FMT, &f) == 0 && f.fmt.pix.width == width_px &&
                      f.fmt.pix.height == height_px && f.fmt.pix.pixelformat == V4L2_PIX_FMT_GREY;
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  p.parm.capture.timeperframe.numerator = 1;
  p.parm.capture.timeperframe.denominator = fps;
  const bool parm_ok = ::ioctl(fd, VIDIOC_S_PARM, &p) == 0 && p.parm.capture.timeperframe.denominator > 0;
  ::close(fd);
  const std::int64_t period_ns =
      parm_ok ? 1000000000LL * p.parm.capture.timeperframe.numerator / p.parm.capture.timeperframe.denominator : 0;
  c.check(fmt_ok && parm_ok && period_ns > 0, "vivid: GREY %dx%d, frame period %.1f ms", width_px, height_px,
          period_ns / 1e6);
  return period_ns;
}

bool write_calibration(checker& c) {
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(sim::default_calib_scene(width_px, height_px));
  const io::outcome r = io::write_calibration_blob_file(g_calib, cal);
  return c.check(r.ok() && cal.image_width_px == width_px && cal.image_height_px == height_px,
                 "calibration %dx%d (the simulator's default scene, exact) written to %s %s", cal.image_width_px,
                 cal.image_height_px, g_calib, r.error.c_str());
}

const std::string cfs = "/sys/kernel/config/gpio-sim/ridgeline-head";
std::string g_chip, g_sysfs;

bool write_file(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0) return false;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}
std::string read_file(const std::string& path) {
  char buf[128] = {};
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return "";
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  std::string s(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}
bool make_chip(checker& c) {
  bool ok = ::mkdir(cfs.c_str(), 0755) == 0 || errno == EEXIST;
  ok = ok && (::mkdir((cfs + "/bank0").c_str(), 0755) == 0 || errno == EEXIST);
  ok = ok && write_file(cfs + "/bank0/num_lines", "4") && write_file(cfs + "/live", "1");
  const std::string chip = read_file(cfs + "/bank0/chip_name"), dev = read_file(cfs + "/dev_name");
  g_chip = "/dev/" + chip;
  g_sysfs = "/sys/devices/platform/" + dev + "/" + chip;
  return c.check(ok && !chip.empty() && ::access(g_chip.c_str(), F_OK) == 0, "gpio-sim chip %s for the head's triggers",
                 g_chip.c_str());
}
bool pull(int line, bool up) {
  return write_file(g_sysfs + "/sim_gpio" + std::to_string(line) + "/pull", up ? "pull-up" : "pull-down");
}

// vivid's "Timestamp Source" control (a menu: 0 End of Frame, 1 Start of Exposure), found by
// name; false when the device has none. Set while nobody streams.
bool set_vivid_timestamp_source(bool start_of_exposure) {
  const int fd = ::open(g_device, O_RDWR);
  if (fd < 0) return false;
  bool done = false;
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (!done && ::ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (std::strcmp(reinterpret_cast<const char*>(q.name), "Timestamp Source") == 0) {
      v4l2_control ctl{};
      ctl.id = q.id;
      ctl.value = start_of_exposure ? 1 : 0;
      done = ::ioctl(fd, VIDIOC_S_CTRL, &ctl) == 0;
      break;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  ::close(fd);
  return done;
}

// ---------------------------------------------------------------------------------------------
// A client over loopback TCP: every profile header, scan-end and reply in arrival order.
// ---------------------------------------------------------------------------------------------
struct event {
  proto::message_type type;
  std::size_t index;  // into profiles / ends
};

struct client {
  port::tcp_client tcp;
  std::unique_ptr<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>> dec =
      std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<proto::profile_header> profiles;
  std::vector<proto::scan_end_message> ends;
  std::vector<event> order;
  std::size_t replies_ok = 0, undecodable = 0;
  std::vector<proto::profile_point> pts = std::vector<proto::profile_point>(8192);

  void pump_once(std::int64_t timeout_ns) {
    std::uint8_t buf[65536];
    std::size_t got = 0;
    while (tcp.is_open() && tcp.read(buf, sizeof buf, timeout_ns, got) == status::ok && got > 0) {
      timeout_ns = 0;
      dec->feed(buf, got, [&](const proto::frame_view& f) {
        if (f.type == proto::message_type::profile) {
          const result<proto::profile_header> h = proto::decode_profile(f, pts.data(), pts.size());
          if (!h) { ++undecodable; return; }
          order.push_back({f.type, profiles.size()});
          profiles.push_back(*h);
        } else if (f.type == proto::message_type::scan_end) {
          const result<proto::scan_end_message> e = proto::decode_scan_end(f);
          if (!e) { ++undecodable; return; }
          order.push_back({f.type, ends.size()});
          ends.push_back(*e);
        } else if (f.type == proto::message_type::reply) {
          const result<proto::reply_view> r = proto::decode_reply(f);
          if (r && r->code == proto::reply_code::ok) ++replies_ok;
        }
      });
    }
  }
  template <typename Done>
  bool pump_until(Done&& done, int timeout_ms) {
    const std::int64_t end = monotonic_now_ns() + timeout_ms * ms;
    while (monotonic_now_ns() < end) {
      pump_once(5 * ms);
      if (done()) return true;
    }
    return done();
  }
  /// Reads until the head closes the connection (after its run() ended).
  void drain(int timeout_ms) {
    const std::int64_t end = monotonic_now_ns() + timeout_ms * ms;
    while (!tcp.disconnected() && monotonic_now_ns() < end) pump_once(5 * ms);
  }
  bool command(proto::command_code code, std::uint16_t id) {
    proto::command cmd;
    cmd.command_id = id;
    cmd.code = code;
    std::uint8_t out[256];
    const result<std::size_t> n = proto::encode_command(cmd, out, sizeof out);
    return n && tcp.send_all(out, *n, 2000 * ms) == status::ok;
  }
};

/// A head on a thread of its own.
struct running_head {
  std::unique_ptr<head::head> h = std::make_unique<head::head>();
  std::atomic<bool> stop{false};
  int rc = -1;
  std::thread t;
  io::outcome open_and_run(const head::head_options& o) {
    io::outcome r = h->open(o);
    if (r.ok()) t = std::thread([this] { rc = h->run(stop); });
    return r;
  }
  int finish() {
    stop = true;
    if (t.joinable()) t.join();
    return rc;
  }
  ~running_head() { finish(); }
};

head::head_options base_options(std::int32_t scan_frames) {
  head::head_options o;
  o.source = std::string("v4l2:") + g_device;
  o.calib_path = g_calib;
  o.scan_frames = scan_frames;
  o.tcp = "127.0.0.1:0";
  o.quiet = true;
  o.health_ms = 500;
  return o;
}

// The client is connected and the head serves it: a read_version answered.
bool connect_and_ping(checker& c, client& cl, std::uint16_t port) {
  const bool conn = cl.tcp.connect("127.0.0.1", port, 5000 * ms).ok();
  const bool sent = conn && cl.command(proto::command_code::read_version, 1);
  const bool answered = sent && cl.pump_until([&] { return cl.replies_ok >= 1; }, 10000);
  return c.check(answered, "client on 127.0.0.1:%u, read_version answered", static_cast<unsigned>(port));
}

// What every head run must show in its stream: sequences dense from the first profile, the
// scan_start flag on every scan_frames-th, a scan-end right after each scan's last profile with
// its first sequence, count and trigger mode, and nothing undecodable.
void check_stream(checker& c, const char* what, const client& cl, std::int32_t scan_frames, proto::trigger_mode mode) {
  const std::vector<proto::profile_header>& p = cl.profiles;
  bool dense = true, starts = true;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (i > 0 && p[i].sequence != p[i - 1].sequence + 1) dense = false;
    const bool want_start = i % static_cast<std::size_t>(scan_frames) == 0;
    if (((p[i].flags & proto::profile_flags::scan_start) != 0) != want_start) starts = false;
  }
  c.check(!p.empty() && dense, "%s: %zu profiles, sequences dense from %u", what, p.size(), p.empty() ? 0u : p[0].sequence);
  c.check(starts, "%s: scan_start on every %d-th profile", what, scan_frames);
  // Scan-ends: after profile k*S + S - 1 (later with the analysis on its own thread), in order.
  const std::size_t want_ends = p.size() / static_cast<std::size_t>(scan_frames);
  bool placed = cl.ends.size() == want_ends;
  std::size_t profiles_before = 0, end_index = 0;
  for (const event& e : cl.order) {
    if (e.type == proto::message_type::profile) {
      ++profiles_before;
      continue;
    }
    const proto::scan_end_message& se = cl.ends[e.index];
    const std::size_t first = end_index * static_cast<std::size_t>(scan_frames);
    placed = placed && profiles_before >= first + static_cast<std::size_t>(scan_frames) &&
             se.frame_count == static_cast<std::uint32_t>(scan_frames) && se.first_sequence == p[first].sequence &&
             se.trigger == mode && se.scan_id == cl.ends[0].scan_id + end_index;
    ++end_index;
  }
  c.check(placed, "%s: %zu scan-ends (want %zu), each after its %d profiles, first sequence, trigger mode %d", what,
          cl.ends.size(), want_ends, scan_frames, static_cast<int>(mode));
  c.check(cl.undecodable == 0 && cl.dec->counters().rejected() == 0, "%s: every frame decoded (rejected %llu)", what,
          static_cast<unsigned long long>(cl.dec->counters().rejected()));
}

// The frames vivid dropped: each profile's dropped-before against its timestamp step (vivid
// numbers its frames by time, 25 per second), and their sum against the head's counter. With
// `stopped_ns` (an edge trigger: the frames after the last edge are skipped at the stop, in no
// profile), the head's count may exceed the sum by the frames between the last profile and then.
void check_drops(checker& c, const char* what, const client& cl, const head::head_counters& k, std::int64_t period_ns,
                 std::int64_t stopped_ns = 0) {
  const std::vector<proto::profile_header>& p = cl.profiles;
  std::uint64_t dropped = 0;
  for (const proto::profile_header& h : p) dropped += h.dropped_frames_before;
  if (stopped_ns == 0 || p.empty()) {
    c.check(dropped == k.frames_dropped, "%s: dropped-before in the profiles sum to %llu, the head counted %llu", what,
            static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(k.frames_dropped));
  } else {
    const std::int64_t tail = (stopped_ns - static_cast<std::int64_t>(p.back().timestamp_ns)) / period_ns + 1;
    c.check(dropped <= k.frames_dropped && k.frames_dropped - dropped <= static_cast<std::uint64_t>(tail),
            "%s: dropped-before in the profiles sum to %llu, the head counted %llu (%llu after the last profile, "
            "at most %lld)",
            what, static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(k.frames_dropped),
            static_cast<unsigned long long>(k.frames_dropped - dropped), static_cast<long long>(tail));
  }
  if (p.size() < 2) return;
  // Over the whole run (timestamp jitter does not add up: vivid schedules by absolute time).
  double spanned = 0, worst = 0;
  for (std::size_t i = 1; i < p.size(); ++i) {
    const double steps = static_cast<double>(p[i].timestamp_ns - p[i - 1].timestamp_ns) / static_cast<double>(period_ns);
    const double counted = 1.0 + p[i].dropped_frames_before;
    worst = std::max(worst, std::fabs(steps - counted));
    spanned += counted;
  }
  const double by_time =
      static_cast<double>(p.back().timestamp_ns - p.front().timestamp_ns) / static_cast<double>(period_ns);
  c.check(std::fabs(by_time - spanned) <= 1.5,
          "%s: frames spanned by the timestamps %.2f, by the sequences and drops %.0f (worst step %.2f frames)", what,
          by_time, spanned, worst);
}

void check_counters(checker& c, const char* what, const client& cl, const head::head_counters& k, int rc) {
  c.check(rc == 0, "%s: run() returned %d", what, rc);
  c.check(k.frames == cl.profiles.size() && k.profiles_sent == cl.profiles.size() && k.frames_failed == 0,
          "%s: every frame captured was sent and received: frames %llu, sent %llu, received %zu, failed %llu", what,
          static_cast<unsigned long long>(k.frames), static_cast<unsigned long long>(k.profiles_sent), cl.profiles.size(),
          static_cast<unsigned long long>(k.frames_failed));
}

// 1. Free-run: the camera paces the head; `format` GREY (8 bits) or Y16 (16-bit words).
void free_run(checker& c, std::int64_t period_ns, const char* format) {
  std::printf("-- head: v4l2 free-run, --pixel-format %s\n", format);
  constexpr std::int32_t scan_frames = 6;
  head::head_options o = base_options(scan_frames);
  o.pixel_format = format;
  const std::string name = std::string("free-run ") + format;
  const char* what = name.c_str();
  o.start_stopped = true;  // the client's start command starts it: the client sees every frame
  running_head rh;
  const io::outcome r = rh.open_and_run(o);
  if (!c.check(r.ok(), "%s: head open: %s", what, r.error.c_str())) return;
  c.check(rh.h->scan_frames() == scan_frames, "%s: %d frames per scan", what, rh.h->scan_frames());
  client cl;
  if (!connect_and_ping(c, cl, rh.h->tcp_port())) return;
  c.check(cl.profiles.empty(), "%s: stopped head sends no profile (%zu)", what, cl.profiles.size());
  const std::int64_t t0 = monotonic_now_ns();
  cl.command(proto::command_code::start, 2);
  const bool got = cl.pump_until([&] { return cl.ends.size() >= 3; }, 30000);
  const double secs = (monotonic_now_ns() - t0) / 1e9;
  c.check(got, "%s: 3 scans within 30 s (%.1f s, %zu profiles: %.1f per second)", what, secs, cl.profiles.size(),
          cl.profiles.size() / secs);
  // The format the head set on the device (vivid's format is the device's, seen from any fd).
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  const int fd = ::open(g_device, O_RDWR);
  const bool queried = fd >= 0 && ::ioctl(fd, VIDIOC_G_FMT, &f) == 0;
  if (fd >= 0) ::close(fd);
  const std::uint32_t want = std::string(format) == "Y16" ? V4L2_PIX_FMT_Y16 : V4L2_PIX_FMT_GREY;
  c.check(queried && f.fmt.pix.pixelformat == want && f.fmt.pix.width == width_px && f.fmt.pix.height == height_px,
          "%s: the device streams %.4s %ux%u", what, reinterpret_cast<const char*>(&f.fmt.pix.pixelformat),
          f.fmt.pix.width, f.fmt.pix.height);
  const int rc = rh.finish();
  cl.drain(5000);
  check_stream(c, what, cl, scan_frames, proto::trigger_mode::free_run);
  check_counters(c, what, cl, rh.h->counters(), rc);
  check_drops(c, what, cl, rh.h->counters(), period_ns);
}

// 2. GPIO edge trigger: line 0, rising edges; vivid stamping the start of exposure (`soe`) or
// the end of the frame.
void gpio_edges(checker& c, std::int64_t period_ns, bool soe) {
  const char* what = soe ? "gpio (vivid: start-of-exposure stamps)" : "gpio (vivid: end-of-frame stamps)";
  std::printf("-- head: v4l2, --trigger gpio:%s:0, %s\n", g_chip.c_str(), what);
  constexpr std::int32_t scan_frames = 4;
  constexpr int pulses = 9;
  pull(0, false);
  head::head_options o = base_options(scan_frames);
  o.trigger = "gpio:" + g_chip + ":0";
  running_head rh;
  const io::outcome r = rh.open_and_run(o);
  if (!c.check(r.ok(), "%s: head open: %s", what, r.error.c_str())) return;
  client cl;
  if (!connect_and_ping(c, cl, rh.h->tcp_port())) return;
  cl.pump_until([] { return false; }, 400);
  c.check(cl.profiles.empty(), "%s: no edge, no profile in 400 ms (%zu)", what, cl.profiles.size());
  bool each = true, falling_none = true;
  std::int64_t edge_after[pulses] = {}, edge_before[pulses] = {};  // the edge is between the two
  for (int i = 0; i < pulses; ++i) {
    // Pulses at different phases of vivid's frames (a step of 0.37 of a period).
    sleep_ms(static_cast<int>((i * 37 % 100) * (period_ns / ms) / 100));
    edge_after[i] = monotonic_now_ns();
    pull(0, true);
    edge_before[i] = monotonic_now_ns();
    each = cl.pump_until([&] { return cl.profiles.size() == static_cast<std::size_t>(i + 1); }, 5000) && each;
    pull(0, false);
    // The falling edge makes none (and the head meanwhile skips the camera's frames).
    cl.pump_until([] { return false; }, 250);
    falling_none = falling_none && cl.profiles.size() == static_cast<std::size_t>(i + 1);
  }
  c.check(each, "%s: one profile per rising edge, %d pulses -> %zu profiles", what, pulses, cl.profiles.size());
  c.check(falling_none, "%s: no profile for the falling edges", what);
  const std::int64_t stopped = monotonic_now_ns();
  const int rc = rh.finish();
  cl.drain(5000);
  // No profile's frame was exposed before its edge (the stale frame the head must never take):
  // its start of exposure (the profile's timestamp) is at or after the edge, asserted for every
  // pulse. The first such frame starts less than a frame period after the edge; a later one
  // means the frame between was lost, which vivid does on a loaded machine (a driver drop and a
  // frame the head skipped look the same in a profile), so this part is asserted for most of
  // the pulses only. head_trigger_test.cpp checks the exact first frame deterministically.
  bool none_stale = cl.profiles.size() == static_cast<std::size_t>(pulses);
  int first_taken = 0;
  double worst_early_ms = 1e9, worst_late_ms = -1e9;
  for (std::size_t i = 0; i < cl.profiles.size() && i < static_cast<std::size_t>(pulses); ++i) {
    const std::int64_t ts = static_cast<std::int64_t>(cl.profiles[i].timestamp_ns);
    const bool after = ts >= edge_after[i];
    const bool first = after && ts < edge_before[i] + period_ns;
    if (!first)
      c.info("%s: pulse %zu: exposure starts %.2f ms after the edge (its write took %.2f ms), dropped-before %u", what,
             i, (ts - edge_after[i]) / 1e6, (edge_before[i] - edge_after[i]) / 1e6,
             static_cast<unsigned>(cl.profiles[i].dropped_frames_before));
    none_stale = none_stale && after;
    first_taken += first ? 1 : 0;
    worst_early_ms = std::min(worst_early_ms, (ts - edge_after[i]) / 1e6);
    worst_late_ms = std::max(worst_late_ms, (ts - edge_before[i] - period_ns) / 1e6);
  }
  c.check(none_stale, "%s: no profile's exposure starts before its edge (start - edge: at least %.2f ms, want >= 0)",
          what, worst_early_ms);
  c.check(2 * first_taken > pulses,
          "%s: most profiles are the first frame after their edge: %d of %d within a frame period (start - (edge + "
          "period): at most %.2f ms)",
          what, first_taken, pulses, worst_late_ms);
  check_stream(c, what, cl, scan_frames, proto::trigger_mode::external);
  check_counters(c, what, cl, rh.h->counters(), rc);
  check_drops(c, what, cl, rh.h->counters(), period_ns, stopped);
  const head::head_counters& k = rh.h->counters();
  c.check(k.frames_dropped > 0 && k.frames_skipped == k.frames_dropped && k.edge_timeouts == 0,
          "%s: the camera ran on between edges: %llu frames skipped and counted, no edge timed out (%llu)", what,
          static_cast<unsigned long long>(k.frames_skipped), static_cast<unsigned long long>(k.edge_timeouts));
}

// One quadrature step (A leads B forward: 00 -> 10 -> 11 -> 01), lines 2 (A) and 3 (B).
void quad_step(bool& a, bool& b, bool forward) {
  const int state = (a ? 2 : 0) | (b ? 1 : 0);
  static const int fwd[4] = {2, 0, 3, 1};
  static const int back[4] = {1, 3, 0, 2};
  const int next = forward ? fwd[state] : back[state];
  const bool na = (next & 2) != 0, nb = (next & 1) != 0;
  if (na != a) pull(2, na);
  if (nb != b) pull(3, nb);
  a = na;
  b = nb;
  sleep_ms(10);
}

// 3. Encoder: a profile every 4 counts, the count in the profile.
void encoder(checker& c) {
  std::printf("-- head: v4l2, --trigger encoder:%s:2:3 --encoder-divider 4\n", g_chip.c_str());
  constexpr std::int32_t scan_frames = 5;
  constexpr std::uint32_t divider = 4;
  pull(2, false);
  pull(3, false);
  head::head_options o = base_options(scan_frames);
  o.trigger = "encoder:" + g_chip + ":2:3";
  o.encoder_divider = divider;
  running_head rh;
  const io::outcome r = rh.open_and_run(o);
  if (!c.check(r.ok(), "encoder: head open: %s", r.error.c_str())) return;
  client cl;
  if (!connect_and_ping(c, cl, rh.h->tcp_port())) return;
  bool a = false, b = false;
  // 3 counts: below the divider, nothing.
  for (int i = 0; i < 3; ++i) quad_step(a, b, true);
  cl.pump_until([] { return false; }, 400);
  c.check(cl.profiles.empty(), "encoder: 3 counts (< divider) -> no profile (%zu)", cl.profiles.size());
  // Then the 4th, and on: 12 forward, 8 back, a profile after each 4 counts.
  const bool dirs[5] = {true, true, true, false, false};
  const std::int64_t want[5] = {4, 8, 12, 8, 4};
  bool each = true;
  for (int g = 0; g < 5; ++g) {
    for (int i = (g == 0 ? 3 : 0); i < 4; ++i) quad_step(a, b, dirs[g]);
    each = cl.pump_until([&] { return cl.profiles.size() == static_cast<std::size_t>(g + 1); }, 5000) && each;
  }
  cl.pump_until([] { return false; }, 300);
  c.check(each && cl.profiles.size() == 5, "encoder: 12 counts forward, 8 back -> %zu profiles (want 5)",
          cl.profiles.size());
  bool counts = cl.profiles.size() == 5;
  std::string got;
  for (std::size_t i = 0; i < cl.profiles.size(); ++i) {
    got += " " + std::to_string(cl.profiles[i].encoder_count);
    if (i < 5) counts = counts && cl.profiles[i].encoder_count == want[i];
  }
  c.check(counts, "encoder: counts in the profiles:%s (want 4 8 12 8 4)", got.c_str());
  const int rc = rh.finish();
  cl.drain(5000);
  check_stream(c, "encoder", cl, scan_frames, proto::trigger_mode::encoder);
  check_counters(c, "encoder", cl, rh.h->counters(), rc);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1) g_device = argv[1];
  checker c{"head"};
  std::printf("vm_head_test: the head in-process on %s (vivid) and gpio-sim\n", g_device);
  const std::int64_t t0 = monotonic_now_ns();
  c.check(loopback_up(), "loopback interface up");
  const std::int64_t period_ns = prepare_vivid(c);
  if (period_ns > 0 && write_calibration(c)) {
    free_run(c, period_ns, "GREY");
    free_run(c, period_ns, "Y16");
    if (make_chip(c)) {
      gpio_edges(c, period_ns, false);  // vivid's default
      if (set_vivid_timestamp_source(true)) {
        gpio_edges(c, period_ns, true);
        set_vivid_timestamp_source(false);
      } else {
        c.info("vivid has no Timestamp Source control: the start-of-exposure case is not run");
      }
      encoder(c);
    }
  }
  c.info("vm_head_test took %.1f s", (monotonic_now_ns() - t0) / 1e9);
  return c.finish();
}
