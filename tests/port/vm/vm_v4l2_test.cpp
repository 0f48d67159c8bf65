// V4L2 capture against the kernel's vivid driver, inside the test VM (scripts/vm-test).
// vivid is loaded with n_devs=1 node_types=0x1 (one capture node, /dev/video0); its default
// input is a webcam with the 75% colour-bar pattern.
//
//   vm_v4l2_test [/dev/videoN]
#include <linux/videodev2.h>
#include <time.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "ridgeline/port/v4l2_capture.hpp"
#include "vm_check.hpp"

// Every heap allocation is counted, so the capture loop can be shown to allocate nothing.
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  void* p = std::malloc(n ? n : 1);
  if (p == nullptr) std::abort();
  return p;
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

using namespace ridgeline;
using namespace ridgeline::port;
using ridgeline_vm::checker;

constexpr std::int64_t ms = 1000000;
const char* g_device = "/dev/video0";

void sleep_ms(int n) {
  timespec ts{n / 1000, static_cast<long>(n % 1000) * 1000000L};
  nanosleep(&ts, nullptr);
}

v4l2_config config(v4l2_pixel_format f) {
  v4l2_config c;
  c.device_path = g_device;
  c.format = f;
  c.width_px = 640;
  c.height_px = 480;
  c.buffer_count = 4;
  c.frame_rate_hz = 25;  // vivid's default at 640x480 is 5 fps
  return c;
}

// The colour bars (white, yellow, cyan, green, magenta, red, blue, black) have strictly
// decreasing luma from left to right: sample the centre of each of the 8 bars in a middle row
// (vivid draws its text overlay at the top).
template <typename Pixel>
bool bars_decrease(const image_view<Pixel>& img, unsigned (&bar)[8]) {
  const std::int32_t y = img.height_px() / 2;
  for (int i = 0; i < 8; ++i) bar[i] = img.at((2 * i + 1) * img.width_px() / 16, y);
  for (int i = 0; i < 7; ++i)
    if (!(bar[i] > bar[i + 1])) return false;
  return true;
}

template <typename Pixel>
bool all_within_depth(const image_view<Pixel>& img) {
  const unsigned limit = 1u << img.bit_depth();
  for (std::int32_t y = 0; y < img.height_px(); ++y)
    for (std::int32_t x = 0; x < img.width_px(); ++x)
      if (static_cast<unsigned>(img.at(x, y)) >= limit) return false;
  return true;
}

template <typename Pixel>
void stream_format(checker& c, v4l2_pixel_format f) {
  std::printf("-- %s 640x480\n", to_string(f));
  v4l2_capture<Pixel> cam;
  status s = cam.open(config(f)).code;
  if (!c.check(s == status::ok, "%s: open: %s %.*s", to_string(f), ridgeline::to_string(s),
               static_cast<int>(cam.last_error().size()), cam.last_error().data()))
    return;
  const v4l2_negotiated_format& nf = cam.device().format();
  c.check(nf.bytes_per_line >= 640 * v4l2_bytes_per_pixel_of(f), "%s: bytesperline %d, sizeimage %d, interval %.1f ms",
          to_string(f), nf.bytes_per_line, nf.size_image_bytes, nf.frame_interval_ns / 1e6);
  s = cam.start();
  if (!c.check(s == status::ok, "%s: start: %s %.*s", to_string(f), ridgeline::to_string(s),
               static_cast<int>(cam.last_error().size()), cam.last_error().data()))
    return;
  c.check(cam.device().granted_buffers() >= 2, "%s: driver granted %u buffers (asked 4)", to_string(f),
          cam.device().granted_buffers());

  constexpr int n = 10;
  frame_info info[n];
  unsigned bars[8] = {};
  bool bars_ok = true, depth_ok = true, stride_ok = true;
  int got = 0;
  const long alloc_before = g_allocations.load();
  const std::int64_t t0 = monotonic_now_ns();
  for (int i = 0; i < n; ++i) {
    image_view<Pixel> img;
    s = cam.next_frame(2000 * ms, info[i], img);
    if (s != status::ok) break;
    ++got;
    bars_ok = bars_ok && bars_decrease(img, bars);
    if (i == 0 || i == n - 1) depth_ok = depth_ok && all_within_depth(img);
    stride_ok = stride_ok && img.stride_px() * static_cast<std::int32_t>(sizeof(Pixel)) == nf.bytes_per_line &&
                img.bit_depth() == v4l2_bit_depth_of(f) && img.width_px() == 640 && img.height_px() == 480;
  }
  const std::int64_t t1 = monotonic_now_ns();
  const long allocs = g_allocations.load() - alloc_before;
  c.check(got == n, "%s: %d of %d frames in %.0f ms (%.1f fps)%s%.*s", to_string(f), got, n, (t1 - t0) / 1e6,
          got > 1 ? (got - 1) * 1e9 / static_cast<double>(info[got - 1].timestamp_ns - info[0].timestamp_ns) : 0.0,
          s == status::ok ? "" : ": ", s == status::ok ? 0 : static_cast<int>(cam.last_error().size()),
          cam.last_error().data());
  c.check(allocs == 0, "%s: no heap allocation in the capture loop (%ld)", to_string(f), allocs);
  c.check(stride_ok, "%s: view stride = bytesperline / %zu, bit depth %d", to_string(f), sizeof(Pixel),
          v4l2_bit_depth_of(f));
  c.check(bars_ok, "%s: colour bars decrease left to right: %u %u %u %u %u %u %u %u", to_string(f), bars[0], bars[1],
          bars[2], bars[3], bars[4], bars[5], bars[6], bars[7]);
  c.check(depth_ok, "%s: every pixel below 2^%d", to_string(f), v4l2_bit_depth_of(f));
  bool seq_ok = true, ts_ok = true;
  for (int i = 1; i < got; ++i) {
    seq_ok = seq_ok && info[i].sequence == info[i - 1].sequence + 1 + info[i].dropped_before;
    ts_ok = ts_ok && info[i].timestamp_ns > info[i - 1].timestamp_ns;
  }
  c.check(seq_ok, "%s: sequence %llu..%llu accounted (dropped %llu)", to_string(f),
          static_cast<unsigned long long>(info[0].sequence),
          static_cast<unsigned long long>(got ? info[got - 1].sequence : 0),
          static_cast<unsigned long long>(cam.device().counters().dropped));
  c.check(cam.device().counters().dropped == 0, "%s: no frame dropped while dequeuing promptly", to_string(f));
  c.check(ts_ok && cam.device().counters().non_monotonic_stamps == 0,
          "%s: CLOCK_MONOTONIC timestamps, strictly increasing", to_string(f));
  // vivid stamps up to ~1 frame period ahead of generation: allow a second either way.
  const std::int64_t now = monotonic_now_ns();
  c.check(got > 0 && info[got - 1].timestamp_ns > now - 1000 * ms && info[got - 1].timestamp_ns < now + 1000 * ms,
          "%s: last timestamp %.1f ms from now", to_string(f), got ? (info[got - 1].timestamp_ns - now) / 1e6 : 0.0);
  s = cam.stop();
  c.check(s == status::ok, "%s: stop", to_string(f));
}

void controls(checker& c) {
  std::printf("-- controls\n");
  v4l2_capture8 cam;
  if (!c.check(cam.open(config(v4l2_pixel_format::grey)) == status::ok, "controls: open")) return;
  v4l2_device& d = cam.device();
  const status s = d.set_exposure_us(10000);
  if (d.exposure_control() == v4l2_exposure_control::none) {
    c.check(s == status::unsupported, "exposure: vivid has no exposure control, set_exposure_us says: %s (%.*s)",
            ridgeline::to_string(s), static_cast<int>(d.last_error().size()), d.last_error().data());
  } else {
    c.check(s == status::ok || s == status::unsupported, "exposure: control %d, set 10 ms: %s, now %u us",
            static_cast<int>(d.exposure_control()), ridgeline::to_string(s), d.exposure_us());
  }
  // Gain is vivid's nearest thing: autogain off, then the value reads back.
  c.check(d.set_control(V4L2_CID_AUTOGAIN, 0) == status::ok, "gain: autogain off");
  std::int32_t gain = -1;
  const bool gain_ok = d.set_control(V4L2_CID_GAIN, 42) == status::ok && d.get_control(V4L2_CID_GAIN, gain) == status::ok;
  c.check(gain_ok && gain == 42, "gain: set 42, read %d", gain);
  // The V4L2 control framework clamps an integer control to its range rather than refusing.
  const bool clamp_ok = d.set_control(V4L2_CID_GAIN, 1000) == status::ok && d.get_control(V4L2_CID_GAIN, gain) == status::ok;
  c.check(clamp_ok && gain == 255, "gain: 1000 is clamped by the driver to %d", gain);
  std::uint32_t id = 0;
  c.check(d.find_control("No Such Control", id) == status::not_found, "find_control: unknown name");
}

void restart_and_errors(checker& c) {
  std::printf("-- stop / restart, errors\n");
  v4l2_capture8 cam;
  if (!c.check(cam.open(config(v4l2_pixel_format::grey)) == status::ok, "restart: open")) return;
  frame_info info{};
  image_view<std::uint8_t> img;
  c.check(cam.next_frame(10 * ms, info, img) == status::out_of_order, "next_frame before start: out_of_order");
  bool all_ok = true;
  std::uint64_t first_seq[3] = {};
  for (int cycle = 0; cycle < 3; ++cycle) {
    all_ok = all_ok && cam.start() == status::ok;
    all_ok = all_ok && cam.start() == status::out_of_order;
    for (int i = 0; i < 3 && all_ok; ++i) {
      all_ok = cam.next_frame(2000 * ms, info, img) == status::ok;
      if (i == 0) first_seq[cycle] = info.sequence;
    }
    all_ok = all_ok && cam.stop() == status::ok && cam.stop() == status::ok;
  }
  c.check(all_ok && cam.device().counters().starts == 3,
          "3 cycles of start (a second start: out_of_order), 3 frames, stop (twice: no-op)");
  c.check(first_seq[1] == first_seq[0] && first_seq[2] == first_seq[0],
          "sequence restarts at every start: %llu %llu %llu", static_cast<unsigned long long>(first_seq[0]),
          static_cast<unsigned long long>(first_seq[1]), static_cast<unsigned long long>(first_seq[2]));
  // A timeout: ask with 1 ms right after start (vivid's first frame takes a frame period).
  (void)cam.start();
  const std::int64_t t0 = monotonic_now_ns();
  const status s = cam.next_frame(1 * ms, info, img);
  const double waited_ms = (monotonic_now_ns() - t0) / 1e6;
  c.check(s == status::ok || (s == status::timeout && waited_ms >= 0.9), "1 ms timeout: %s after %.2f ms",
          ridgeline::to_string(s), waited_ms);
  (void)cam.stop();
  cam.close();

  v4l2_capture8 wrong;
  const status sw = wrong.open(config(v4l2_pixel_format::y16)).code;
  c.check(sw == status::invalid_argument,
          "Y16 into an 8-bit capture: invalid_argument (%.*s)", static_cast<int>(wrong.last_error().size()),
          wrong.last_error().data());
  v4l2_config odd = config(v4l2_pixel_format::grey);
  odd.width_px = 641;
  odd.height_px = 479;
  const status so = wrong.open(odd).code;
  c.check(so == status::unsupported, "641x479: %s (%.*s)", ridgeline::to_string(so),
          static_cast<int>(wrong.last_error().size()), wrong.last_error().data());
  v4l2_config none = config(v4l2_pixel_format::grey);
  none.device_path = "/dev/video9";
  v4l2_capture8 absent;
  const status sa = absent.open(none).code;
  c.check(sa == status::io_error, "absent device: io_error (%.*s)",
          static_cast<int>(absent.last_error().size()), absent.last_error().data());
}

void dropped_frames(checker& c) {
  std::printf("-- dropped frames\n");
  v4l2_capture8 cam;
  if (!c.check(cam.open(config(v4l2_pixel_format::grey)) == status::ok && cam.start() == status::ok,
               "drop: open and start"))
    return;
  frame_info info{};
  image_view<std::uint8_t> img;
  // 1. Starve the driver: hold one buffer, leave the others queued and do not dequeue for
  //    1 s (25 frame periods at 25 fps): vivid finds no free buffer and skips sequence numbers.
  (void)cam.next_frame(2000 * ms, info, img);
  sleep_ms(1000);
  std::uint64_t seen = 0;
  std::uint64_t prev = info.sequence;
  bool consistent = true;
  for (int i = 0; i < 8; ++i) {
    if (cam.next_frame(2000 * ms, info, img) != status::ok) break;
    seen += info.dropped_before;
    consistent = consistent && info.sequence == prev + 1 + info.dropped_before;
    prev = info.sequence;
  }
  c.check(seen >= 5 && consistent, "not dequeuing for 1 s: %llu frames dropped, counted from sequence gaps",
          static_cast<unsigned long long>(seen));
  // 2. vivid's error-injection control drops a percentage of frames.
  std::uint32_t id = 0;
  if (cam.device().find_control("Percentage of Dropped Buffers", id) == status::ok) {
    const std::uint64_t before = cam.device().counters().dropped;
    c.check(cam.device().set_control(id, 50) == status::ok, "drop: 50%% dropped buffers");
    int frames = 0;
    consistent = true;
    prev = 0;
    for (int i = 0; i < 20; ++i) {
      if (cam.next_frame(2000 * ms, info, img) != status::ok) break;
      if (frames > 0) consistent = consistent && info.sequence == prev + 1 + info.dropped_before;
      prev = info.sequence;
      ++frames;
    }
    const std::uint64_t dropped = cam.device().counters().dropped - before;
    c.check(frames == 20 && dropped >= 5 && consistent, "50%% injected drops: %d frames delivered, %llu dropped",
            frames, static_cast<unsigned long long>(dropped));
    (void)cam.device().set_control(id, 0);
  } else {
    c.info("vivid has no 'Percentage of Dropped Buffers' control (no_error_inj=1?): injected drops not tested");
  }
  (void)cam.stop();
}

// Holding frames (a pipeline's queue): Y16 buffers kept out of the driver by dequeue_kept()
// stay distinct and readable while later ones arrive, one buffer always stays with the driver,
// and each goes back at requeue().
void kept_buffers(checker& c) {
  std::printf("-- Y16 kept buffers\n");
  v4l2_capture16 cam;
  if (!c.check(cam.open(config(v4l2_pixel_format::y16)) == status::ok, "kept: open")) return;
  c.check(cam.device().set_buffer_count(1) == status::invalid_argument, "kept: 1 buffer refused");
  c.check(cam.device().set_buffer_count(6) == status::ok, "kept: ask for 6 buffers");
  if (!c.check(cam.start() == status::ok, "kept: start")) return;
  c.check(cam.device().set_buffer_count(4) == status::out_of_order, "kept: no new count while streaming");
  const std::uint32_t granted = cam.device().granted_buffers();
  c.check(granted >= 3, "kept: %u buffers granted", granted);
  constexpr std::uint32_t max_kept = 32;
  image_view<std::uint16_t> img[max_kept];
  frame_info info[max_kept];
  std::uint32_t index[max_kept] = {};
  std::uint32_t mask = 0;
  std::uint32_t kept = 0;
  bool ok = true;
  for (; kept + 1 < granted && kept < max_kept; ++kept) {
    if (cam.next_frame_kept(2000 * ms, info[kept], img[kept], index[kept]) != status::ok) { ok = false; break; }
    mask |= 1u << index[kept];
  }
  c.check(ok && static_cast<std::uint32_t>(__builtin_popcount(mask)) == kept && cam.device().kept_buffers() == kept,
          "kept: %u frames held at once in distinct buffers", kept);
  unsigned bars[8] = {};
  bool readable = true;
  for (std::uint32_t k = 0; k < kept; ++k) readable = readable && bars_decrease(img[k], bars) && all_within_depth(img[k]);
  c.check(readable, "kept: every held Y16 image still readable (colour bars, below 2^16)");
  image_view<std::uint16_t> extra;
  frame_info extra_info;
  std::uint32_t extra_index = 0;
  c.check(cam.next_frame_kept(100 * ms, extra_info, extra, extra_index) == status::out_of_order,
          "kept: the last buffer stays with the driver (out_of_order)");
  c.check(cam.requeue(31) == status::invalid_argument, "kept: requeue of a buffer not kept: invalid_argument");
  bool cycled = kept > 0;
  std::uint64_t last_seq = kept > 0 ? info[kept - 1].sequence : 0;
  for (int round = 0; round < 6 && cycled; ++round) {
    const std::uint32_t k = static_cast<std::uint32_t>(round) % kept;
    cycled = cam.requeue(index[k]) == status::ok &&
             cam.next_frame_kept(2000 * ms, info[k], img[k], index[k]) == status::ok && info[k].sequence > last_seq &&
             bars_decrease(img[k], bars);
    if (cycled) last_seq = info[k].sequence;
  }
  c.check(cycled && cam.device().kept_buffers() == kept, "kept: requeue one, the next frame arrives (6 rounds)");
  c.check(cam.stop() == status::ok && cam.device().kept_buffers() == 0, "kept: stop gives every buffer back");
  c.check(cam.start() == status::ok && cam.next_frame(2000 * ms, extra_info, extra) == status::ok,
          "kept: streams again after stop");
  (void)cam.stop();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1) g_device = argv[1];
  checker c{"v4l2"};
  std::printf("vm_v4l2_test on %s\n", g_device);
  stream_format<std::uint8_t>(c, v4l2_pixel_format::grey);
  stream_format<std::uint16_t>(c, v4l2_pixel_format::y10);
  stream_format<std::uint16_t>(c, v4l2_pixel_format::y12);
  stream_format<std::uint16_t>(c, v4l2_pixel_format::y16);
  controls(c);
  restart_and_errors(c);
  dropped_frames(c);
  kept_buffers(c);
  return c.finish();
}
