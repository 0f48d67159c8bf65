// The GPIO classes of gpio.hpp on libgpiod 1.x (1.6 on Debian 12): the v1 character-device
// uAPI, one event fd per line. CLOCK_MONOTONIC timestamps (the kernel's v1 line events use it
// since Linux 5.7); no sequence numbers, so lost edges cannot be counted here.
#include <gpiod.h>
#include <poll.h>

#include <cerrno>
#include <utility>

#include "ridgeline/port/errno_text.hpp"
#include "ridgeline/port/gpio.hpp"
#include "../to_outcome.hpp"

#if RIDGELINE_GPIOD_API != 1
#error "gpiod_v1.cpp is the libgpiod 1.x back end; gpio.cmake must define RIDGELINE_GPIOD_API=1 for it."
#endif

namespace ridgeline::port {

namespace {

std::string chip_path(const std::string& chip) { return chip.empty() || chip[0] == '/' ? chip : "/dev/" + chip; }

std::int64_t to_ns(const timespec& ts) noexcept {
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + static_cast<std::int64_t>(ts.tv_nsec);
}

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return ts;
}

// Opens the chip and gets the line; on failure returns the message.
struct chip_line {
  gpiod_chip* chip = nullptr;
  gpiod_line* line = nullptr;
  void release() noexcept {
    if (line != nullptr) gpiod_line_release(line);
    if (chip != nullptr) gpiod_chip_close(chip);
    line = nullptr;
    chip = nullptr;
  }
};

bool open_line(const std::string& chip, std::uint32_t offset, gpiod_chip*& c, gpiod_line*& l, std::string& error) {
  const std::string path = chip_path(chip);
  c = gpiod_chip_open(path.c_str());
  if (c == nullptr) {
    error = errno_text("gpio: open " + path, errno);
    return false;
  }
  l = gpiod_chip_get_line(c, offset);
  if (l == nullptr) {
    error = errno_text("gpio: " + path + " line " + std::to_string(offset), errno);
    gpiod_chip_close(c);
    c = nullptr;
    return false;
  }
  return true;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// gpio_trigger_input
// ---------------------------------------------------------------------------------------------

struct gpio_trigger_input::impl {
  chip_line cl;
  std::string name;
};

gpio_trigger_input::gpio_trigger_input() = default;
gpio_trigger_input::~gpio_trigger_input() { close(); }

status gpio_trigger_input::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

bool gpio_trigger_input::is_open() const noexcept { return impl_ != nullptr; }

io::outcome gpio_trigger_input::open(const gpio_line_config& cfg, edge_detection edges) {
  if (impl_) return detail::to_outcome(fail(status::out_of_order, "gpio: trigger input already open"), error_);
  if (cfg.chip.empty()) return detail::to_outcome(fail(status::invalid_argument, "gpio: no chip given"), error_);
  auto p = std::make_unique<impl>();
  std::string err;
  if (!open_line(cfg.chip, cfg.offset, p->cl.chip, p->cl.line, err)) return detail::to_outcome(fail(status::io_error, err), error_);
  const int flags = cfg.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  int r = -1;
  switch (edges) {
    case edge_detection::rising: r = gpiod_line_request_rising_edge_events_flags(p->cl.line, cfg.consumer.c_str(), flags); break;
    case edge_detection::falling: r = gpiod_line_request_falling_edge_events_flags(p->cl.line, cfg.consumer.c_str(), flags); break;
    case edge_detection::both: r = gpiod_line_request_both_edges_events_flags(p->cl.line, cfg.consumer.c_str(), flags); break;
  }
  if (r < 0) {
    const int e = errno;
    gpiod_chip_close(p->cl.chip);
    return detail::to_outcome(fail(status::io_error, errno_text("gpio: request edge events on " + chip_path(cfg.chip) + " line " +
                                                 std::to_string(cfg.offset), e)), error_);
  }
  p->name = chip_path(cfg.chip) + " line " + std::to_string(cfg.offset);
  impl_ = std::move(p);
  count_ = 0;
  last_seqno_ = 0;
  missed_total_ = 0;
  error_.clear();
  return io::outcome::success();
}

void gpio_trigger_input::close() noexcept {
  if (!impl_) return;
  impl_->cl.release();
  impl_.reset();
}

status gpio_trigger_input::wait_edge(std::int64_t timeout_ns, trigger_event& event) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: wait_edge() before open()");
  // gpiod_line_event_wait has no "forever": poll the event fd directly.
  const int fd = gpiod_line_event_get_fd(impl_->cl.line);
  if (fd < 0) return fail(status::io_error, errno_text("gpio: event fd of " + impl_->name, errno));
  timespec ts = to_timespec(timeout_ns < 0 ? 0 : timeout_ns);
  pollfd pfd{fd, POLLIN, 0};
  int r;
  do {
    r = ::ppoll(&pfd, 1, timeout_ns < 0 ? nullptr : &ts, nullptr);
  } while (r < 0 && errno == EINTR);
  if (r < 0) return fail(status::io_error, errno_text("gpio: poll " + impl_->name, errno));
  if (r == 0) return fail(status::timeout, "gpio: no edge within the timeout");
  gpiod_line_event ev{};
  if (gpiod_line_event_read(impl_->cl.line, &ev) < 0)
    return fail(status::io_error, errno_text("gpio: read event of " + impl_->name, errno));
  ++count_;
  event.timestamp_ns = to_ns(ev.ts);
  event.kind = ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? edge::rising : edge::falling;
  event.sequence = count_;
  event.missed_before = 0;
  return status::ok;
}

status gpio_trigger_input::read_position(std::int64_t& position_counts, std::int64_t& timestamp_ns) noexcept {
  if (encoder_ == nullptr) return fail(status::unsupported, "gpio: no encoder attached to this trigger input");
  const status s = encoder_->read_position(position_counts, timestamp_ns);
  if (s != status::ok) error_ = std::string(encoder_->last_error());
  return s;
}

status gpio_trigger_input::get_level(bool& high) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: get_level() before open()");
  const int v = gpiod_line_get_value(impl_->cl.line);
  if (v < 0) return fail(status::io_error, errno_text("gpio: read " + impl_->name, errno));
  high = v != 0;
  return status::ok;
}

// ---------------------------------------------------------------------------------------------
// gpio_output
// ---------------------------------------------------------------------------------------------

struct gpio_output::impl {
  chip_line cl;
  std::string name;
};

gpio_output::gpio_output() = default;
gpio_output::~gpio_output() { close(); }

status gpio_output::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

bool gpio_output::is_open() const noexcept { return impl_ != nullptr; }

io::outcome gpio_output::open(const gpio_line_config& cfg, bool initially_on) {
  if (impl_) return detail::to_outcome(fail(status::out_of_order, "gpio: output already open"), error_);
  if (cfg.chip.empty()) return detail::to_outcome(fail(status::invalid_argument, "gpio: no chip given"), error_);
  auto p = std::make_unique<impl>();
  std::string err;
  if (!open_line(cfg.chip, cfg.offset, p->cl.chip, p->cl.line, err)) return detail::to_outcome(fail(status::io_error, err), error_);
  const int flags = cfg.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (gpiod_line_request_output_flags(p->cl.line, cfg.consumer.c_str(), flags, initially_on ? 1 : 0) < 0) {
    const int e = errno;
    gpiod_chip_close(p->cl.chip);
    return detail::to_outcome(fail(status::io_error, errno_text("gpio: request output " + chip_path(cfg.chip) + " line " +
                                                 std::to_string(cfg.offset), e)), error_);
  }
  p->name = chip_path(cfg.chip) + " line " + std::to_string(cfg.offset);
  impl_ = std::move(p);
  error_.clear();
  return io::outcome::success();
}

void gpio_output::close() noexcept {
  if (!impl_) return;
  impl_->cl.release();
  impl_.reset();
}

status gpio_output::set(bool on) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: set() before open()");
  if (gpiod_line_set_value(impl_->cl.line, on ? 1 : 0) < 0)
    return fail(status::io_error, errno_text("gpio: set " + impl_->name, errno));
  return status::ok;
}

status gpio_output::get(bool& on) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: get() before open()");
  const int v = gpiod_line_get_value(impl_->cl.line);
  if (v < 0) return fail(status::io_error, errno_text("gpio: read " + impl_->name, errno));
  on = v != 0;
  return status::ok;
}

// ---------------------------------------------------------------------------------------------
// gpio_encoder
// ---------------------------------------------------------------------------------------------

struct gpio_encoder::impl {
  gpiod_chip* chip = nullptr;
  gpiod_line* line[2] = {nullptr, nullptr};
  std::string name;
  // Events read from each line's fd, merged by timestamp (v1 has one queue per line).
  static constexpr int batch = 16;
  gpiod_line_event ev[2][batch];
};

gpio_encoder::gpio_encoder() = default;
gpio_encoder::~gpio_encoder() { close(); }

status gpio_encoder::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

bool gpio_encoder::is_open() const noexcept { return impl_ != nullptr; }

io::outcome gpio_encoder::open(const gpio_line_config& line_a, std::uint32_t offset_b, encoder_mode mode) {
  if (impl_) return detail::to_outcome(fail(status::out_of_order, "gpio: encoder already open"), error_);
  if (line_a.chip.empty() || line_a.offset == offset_b)
    return detail::to_outcome(fail(status::invalid_argument, "gpio: an encoder needs a chip and two different lines"), error_);
  auto p = std::make_unique<impl>();
  const std::string path = chip_path(line_a.chip);
  p->chip = gpiod_chip_open(path.c_str());
  if (p->chip == nullptr) return detail::to_outcome(fail(status::io_error, errno_text("gpio: open " + path, errno)), error_);
  const std::uint32_t offsets[2] = {line_a.offset, offset_b};
  const int flags = line_a.active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  for (int i = 0; i < 2; ++i) {
    p->line[i] = gpiod_chip_get_line(p->chip, offsets[i]);
    if (p->line[i] == nullptr ||
        gpiod_line_request_both_edges_events_flags(p->line[i], line_a.consumer.c_str(), flags) < 0) {
      const int e = errno;
      gpiod_chip_close(p->chip);  // also releases requested lines
      return detail::to_outcome(fail(status::io_error, errno_text("gpio: request edge events on " + path + " line " +
                                                   std::to_string(offsets[i]), e)), error_);
    }
  }
  const int a = gpiod_line_get_value(p->line[0]);
  const int b = gpiod_line_get_value(p->line[1]);
  if (a < 0 || b < 0) {
    const int e = errno;
    gpiod_chip_close(p->chip);
    return detail::to_outcome(fail(status::io_error, errno_text("gpio: read encoder lines on " + path, e)), error_);
  }
  p->name = path + " lines " + std::to_string(offsets[0]) + "/" + std::to_string(offsets[1]);
  impl_ = std::move(p);
  decoder_ = encoder_decoder(mode);
  decoder_.reset(a != 0, b != 0);
  edges_ = 0;
  missed_ = 0;
  last_edge_ns_ = 0;
  error_.clear();
  return io::outcome::success();
}

void gpio_encoder::close() noexcept {
  if (!impl_) return;
  for (gpiod_line* l : impl_->line)
    if (l != nullptr) gpiod_line_release(l);
  gpiod_chip_close(impl_->chip);
  impl_.reset();
}

status gpio_encoder::update(std::int64_t timeout_ns) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: encoder update() before open()");
  pollfd pfd[2];
  for (int i = 0; i < 2; ++i) {
    pfd[i].fd = gpiod_line_event_get_fd(impl_->line[i]);
    pfd[i].events = POLLIN;
    pfd[i].revents = 0;
  }
  timespec ts = to_timespec(timeout_ns < 0 ? 0 : timeout_ns);
  int r;
  do {
    r = ::ppoll(pfd, 2, timeout_ns < 0 ? nullptr : &ts, nullptr);
  } while (r < 0 && errno == EINTR);
  if (r < 0) return fail(status::io_error, errno_text("gpio: poll " + impl_->name, errno));
  if (r == 0) return fail(status::timeout, "gpio: no encoder edge within the timeout");
  bool any = false;
  // Drain both queues in rounds; within a round, merge the two by kernel timestamp.
  for (;;) {
    int n[2] = {0, 0};
    for (int i = 0; i < 2; ++i) {
      pollfd one{pfd[i].fd, POLLIN, 0};
      if (::poll(&one, 1, 0) <= 0) continue;
      n[i] = gpiod_line_event_read_multiple(impl_->line[i], impl_->ev[i], impl::batch);
      if (n[i] < 0) return fail(status::io_error, errno_text("gpio: read events of " + impl_->name, errno));
    }
    if (n[0] == 0 && n[1] == 0) break;
    int k[2] = {0, 0};
    while (k[0] < n[0] || k[1] < n[1]) {
      int pick;
      if (k[0] >= n[0]) pick = 1;
      else if (k[1] >= n[1]) pick = 0;
      else pick = to_ns(impl_->ev[0][k[0]].ts) <= to_ns(impl_->ev[1][k[1]].ts) ? 0 : 1;
      const gpiod_line_event& e = impl_->ev[pick][k[pick]++];
      decoder_.apply(pick, e.event_type == GPIOD_LINE_EVENT_RISING_EDGE);
      ++edges_;
      last_edge_ns_ = to_ns(e.ts);
      any = true;
    }
  }
  return any ? status::ok : fail(status::timeout, "gpio: no encoder edge within the timeout");
}

status gpio_encoder::read_position(std::int64_t& position_counts, std::int64_t& timestamp_ns) noexcept {
  const status s = update(0);
  if (s != status::ok && s != status::timeout) return s;
  position_counts = decoder_.count();
  timestamp_ns = monotonic_now_ns();
  return status::ok;
}

}  // namespace ridgeline::port
