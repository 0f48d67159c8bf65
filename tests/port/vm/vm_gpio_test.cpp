// GPIO against the kernel's gpio-sim driver, inside the test VM (scripts/vm-test). The program
// makes its own simulated chip through configfs (8 lines), drives inputs by writing pull-up /
// pull-down to sim_gpioK/pull and reads outputs back from sim_gpioK/value.
//
//   vm_gpio_test            (needs gpio-sim loaded and configfs at /sys/kernel/config)
//
// Lines: 0 trigger (both edges), 1 laser enable, 2 light, 3/4 encoder A/B, 5 rising-only
// trigger, 6 active-low output, 7 unused.
#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "ridgeline/port/gpio.hpp"
#include "vm_check.hpp"

#if !defined(RIDGELINE_GPIOD_API)
#error "vm_gpio_test needs the GPIO classes: build with libgpiod (RIDGELINE_GPIOD_API)."
#endif

namespace {

using namespace ridgeline;
using namespace ridgeline::port;
using ridgeline_vm::checker;

constexpr std::int64_t ms = 1000000;
const std::string cfs = "/sys/kernel/config/gpio-sim/ridgeline";
std::string g_chip;   // "/dev/gpiochipN"
std::string g_sysfs;  // "/sys/devices/platform/gpio-sim.0/gpiochipN"

bool write_file(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0) {
    std::printf("  write %s: %s\n", path.c_str(), std::strerror(errno));
    return false;
  }
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  if (!ok) std::printf("  write %s: %s\n", path.c_str(), std::strerror(errno));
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
  ok = ok && write_file(cfs + "/bank0/num_lines", "8");
  ok = ok && write_file(cfs + "/bank0/label", "ridgeline-sim");
  ok = ok && write_file(cfs + "/live", "1");
  const std::string chip = read_file(cfs + "/bank0/chip_name");
  const std::string dev = read_file(cfs + "/dev_name");
  g_chip = "/dev/" + chip;
  g_sysfs = "/sys/devices/platform/" + dev + "/" + chip;
  return c.check(ok && !chip.empty() && !dev.empty() && ::access(g_chip.c_str(), F_OK) == 0,
                 "gpio-sim chip through configfs: %s (%s)", g_chip.c_str(), g_sysfs.c_str());
}

bool pull(int line, bool up) { return write_file(g_sysfs + "/sim_gpio" + std::to_string(line) + "/pull", up ? "pull-up" : "pull-down"); }
std::string value(int line) { return read_file(g_sysfs + "/sim_gpio" + std::to_string(line) + "/value"); }

gpio_line_config line(std::uint32_t offset, bool active_low = false) {
  gpio_line_config l;
  l.chip = g_chip;
  l.offset = offset;
  l.active_low = active_low;
  l.consumer = "vm-test";
  return l;
}

void trigger(checker& c) {
  std::printf("-- trigger input\n");
  gpio_trigger_input t;
  status s = t.open(line(0), edge_detection::both).code;
  if (!c.check(s == status::ok, "trigger: request line 0 for both edges (%.*s)", static_cast<int>(t.last_error().size()),
               t.last_error().data()))
    return;
  trigger_event ev{};
  c.check(t.wait_edge(50 * ms, ev) == status::timeout, "trigger: no edge -> timeout after 50 ms");
  // Pulses: pull up / down, each edge's kernel timestamp against the time of the sysfs write.
  constexpr int n = 10;
  double lat_min = 1e9, lat_max = 0, lat_sum = 0;
  bool kinds_ok = true, order_ok = true, all = true;
  std::int64_t prev_ts = 0;
  std::uint64_t prev_seq = 0;
  for (int i = 0; i < 2 * n; ++i) {
    const bool up = (i % 2) == 0;
    const std::int64_t t0 = monotonic_now_ns();
    pull(0, up);
    s = t.wait_edge(1000 * ms, ev);
    if (s != status::ok) {
      all = false;
      break;
    }
    const double lat_us = (ev.timestamp_ns - t0) / 1e3;
    lat_min = std::min(lat_min, lat_us);
    lat_max = std::max(lat_max, lat_us);
    lat_sum += lat_us;
    kinds_ok = kinds_ok && ev.kind == (up ? edge::rising : edge::falling);
    order_ok = order_ok && ev.timestamp_ns >= t0 && ev.timestamp_ns > prev_ts && ev.sequence == prev_seq + 1 &&
               ev.missed_before == 0;
    prev_ts = ev.timestamp_ns;
    prev_seq = ev.sequence;
  }
  c.check(all, "trigger: %d edges from %d pulses", all ? 2 * n : 0, n);
  c.check(kinds_ok, "trigger: rising then falling, as pulled");
  c.check(order_ok, "trigger: CLOCK_MONOTONIC stamps after the write, increasing, sequence +1");
  c.check(all && lat_max < 500e3, "trigger: edge timestamp - write time: min %.0f us, mean %.0f us, max %.0f us",
          lat_min, lat_sum / (2 * n), lat_max);
  bool level = false;
  c.check(t.get_level(level) == status::ok && !level, "trigger: level reads low after the last pull-down");
  std::int64_t pos = 0, ts = 0;
  c.check(t.read_position(pos, ts) == status::unsupported, "trigger: no encoder attached -> unsupported");

  // A burst without reading: the kernel queues the edges (16 per line in the v1 uAPI).
  for (int i = 0; i < 6; ++i) pull(0, (i % 2) == 0);
  int burst = 0;
  while (t.wait_edge(300 * ms, ev) == status::ok) ++burst;
  c.check(burst == 6, "trigger: a burst of 6 edges read back later: %d", burst);
  c.info("missed-edge counting: %s", gpio_trigger_input::reports_missed() ? "libgpiod 2 line sequence numbers"
                                                                          : "not available with libgpiod 1");
  t.close();

  gpio_trigger_input r;
  if (c.check(r.open(line(5), edge_detection::rising) == status::ok, "rising-only trigger on line 5")) {
    pull(5, true);
    pull(5, false);
    pull(5, true);
    pull(5, false);
    int rising = 0, other = 0;
    while (r.wait_edge(300 * ms, ev) == status::ok) (ev.kind == edge::rising ? rising : other)++;
    c.check(rising == 2 && other == 0, "rising-only: 2 pulses -> %d rising, %d falling", rising, other);
  }
  gpio_trigger_input busy1, busy2;
  (void)busy1.open(line(7), edge_detection::both);
  const status sb = busy2.open(line(7), edge_detection::both).code;
  c.check(sb == status::io_error, "a line requested twice: io_error (%.*s)", static_cast<int>(busy2.last_error().size()),
          busy2.last_error().data());
}

void outputs(checker& c) {
  std::printf("-- outputs\n");
  gpio_output laser, light, inverted;
  const bool opened = laser.open(line(1), false) == status::ok && light.open(line(2), false) == status::ok &&
                      inverted.open(line(6, true), false) == status::ok;
  if (!c.check(opened, "outputs: laser (1), light (2), active-low (6) requested off (%.*s)",
               static_cast<int>(laser.last_error().size()), laser.last_error().data()))
    return;
  c.check(value(1) == "0" && value(2) == "0" && value(6) == "1", "outputs: off reads back 0, 0, active-low 1 (%s %s %s)",
          value(1).c_str(), value(2).c_str(), value(6).c_str());
  bool on = false;
  // Each step: act, then read back (the reads are separate statements: argument order is unspecified).
  bool ok = laser.set(true) == status::ok && laser.get(on) == status::ok && on;
  std::string v1 = value(1), v2 = value(2);
  c.check(ok && v1 == "1" && v2 == "0", "laser on: sim_gpio1/value %s, light stays %s", v1.c_str(), v2.c_str());
  ok = light.set(true) == status::ok;
  v2 = value(2);
  c.check(ok && v2 == "1", "light on: sim_gpio2/value %s", v2.c_str());
  ok = laser.set(false) == status::ok && laser.get(on) == status::ok && !on;
  v1 = value(1);
  c.check(ok && v1 == "0", "laser off (a background frame): sim_gpio1/value %s", v1.c_str());
  ok = inverted.set(true) == status::ok && inverted.get(on) == status::ok && on;
  const std::string v6 = value(6);
  c.check(ok && v6 == "0", "active-low on drives the line low: sim_gpio6/value %s", v6.c_str());
  // A toggle speed figure (each set is one ioctl).
  const std::int64_t t0 = monotonic_now_ns();
  for (int i = 0; i < 1000; ++i) (void)light.set((i & 1) != 0);
  c.info("outputs: 1000 set() calls in %.1f ms", (monotonic_now_ns() - t0) / 1e6);
  gpio_output closed;
  c.check(closed.set(true) == status::out_of_order, "set() before open(): out_of_order");
}

// One quadrature step forward (A leads B) or backward, from the current (a, b).
void quad_step(bool& a, bool& b, bool forward) {
  // Forward Gray sequence 00 -> 10 -> 11 -> 01 -> 00 (A<<1 | B).
  const int state = (a ? 2 : 0) | (b ? 1 : 0);
  static const int fwd[4] = {2, 0, 3, 1};   // next state after 00, 01, 10, 11
  static const int back[4] = {1, 3, 0, 2};
  const int next = forward ? fwd[state] : back[state];
  const bool na = (next & 2) != 0, nb = (next & 1) != 0;
  if (na != a) pull(3, na);
  if (nb != b) pull(4, nb);
  a = na;
  b = nb;
}

void encoder(checker& c) {
  std::printf("-- encoder\n");
  pull(3, false);
  pull(4, false);
  gpio_encoder enc;
  if (!c.check(enc.open(line(3), 4, encoder_mode::quadrature_x4) == status::ok, "encoder: lines 3/4 quadrature (%.*s)",
               static_cast<int>(enc.last_error().size()), enc.last_error().data()))
    return;
  bool a = false, b = false;
  // Stepwise: update after every edge.
  for (int i = 0; i < 12; ++i) {
    quad_step(a, b, true);
    (void)enc.update(500 * ms);
  }
  c.check(enc.position_counts() == 12, "encoder: 3 forward cycles stepwise -> %lld counts",
          static_cast<long long>(enc.position_counts()));
  // A burst without reading, then drain: 8 steps back.
  for (int i = 0; i < 8; ++i) quad_step(a, b, false);
  const std::int64_t deadline = monotonic_now_ns() + 2000 * ms;
  while (enc.edges() < 20 && monotonic_now_ns() < deadline) (void)enc.update(100 * ms);
  c.check(enc.position_counts() == 4 && enc.invalid_transitions() == 0,
          "encoder: 2 backward cycles as a burst -> %lld counts, %llu invalid, %llu edges",
          static_cast<long long>(enc.position_counts()), static_cast<unsigned long long>(enc.invalid_transitions()),
          static_cast<unsigned long long>(enc.edges()));
  gpio_trigger_input t;
  if (t.open(line(0), edge_detection::rising) == status::ok) {
    t.attach_encoder(&enc);
    std::int64_t pos = 0, ts = 0;
    const status sp = t.read_position(pos, ts);
    c.check(sp == status::ok && pos == 4 && ts > 0,
            "trigger with encoder attached: read_position %lld", static_cast<long long>(pos));
  }
  enc.close();

  // Step/direction: B low = forward.
  pull(3, false);
  pull(4, false);
  gpio_encoder sd;
  if (c.check(sd.open(line(3), 4, encoder_mode::step_direction) == status::ok, "encoder: step/direction")) {
    for (int i = 0; i < 3; ++i) {
      pull(3, true);
      pull(3, false);
    }
    pull(4, true);
    for (int i = 0; i < 2; ++i) {
      pull(3, true);
      pull(3, false);
    }
    const std::int64_t dl = monotonic_now_ns() + 2000 * ms;
    while (sd.edges() < 11 && monotonic_now_ns() < dl) (void)sd.update(100 * ms);
    c.check(sd.position_counts() == 1, "step/direction: 3 steps forward, 2 back -> %lld",
            static_cast<long long>(sd.position_counts()));
  }
}

}  // namespace

int main() {
  checker c{"gpio"};
  std::printf("vm_gpio_test (libgpiod API %d)\n", gpiod_api_version());
  if (make_chip(c)) {
    trigger(c);
    outputs(c);
    encoder(c);
  }
  return c.finish();
}
