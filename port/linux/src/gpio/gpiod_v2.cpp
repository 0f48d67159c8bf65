// The GPIO classes of gpio.hpp on libgpiod 2.x: the v2 character-device uAPI, one request per
// object (the encoder's two lines in one request, so its edges arrive in one ordered queue),
// CLOCK_MONOTONIC asked for explicitly, and per-line sequence numbers that reveal edges the
// kernel dropped when its queue overflowed.
#include <gpiod.h>

#include <cerrno>
#include <utility>

#include "ridgeline/port/errno_text.hpp"
#include "ridgeline/port/gpio.hpp"
#include "../to_outcome.hpp"

#if RIDGELINE_GPIOD_API != 2
#error "gpiod_v2.cpp is the libgpiod 2.x back end; gpio.cmake must define RIDGELINE_GPIOD_API=2 for it."
#endif

namespace ridgeline::port {

namespace {

std::string chip_path(const std::string& chip) { return chip.empty() || chip[0] == '/' ? chip : "/dev/" + chip; }

// One line request with its chip; the settings objects are only needed while requesting.
struct request {
  gpiod_chip* chip = nullptr;
  gpiod_line_request* req = nullptr;
  void release() noexcept {
    if (req != nullptr) gpiod_line_request_release(req);
    if (chip != nullptr) gpiod_chip_close(chip);
    req = nullptr;
    chip = nullptr;
  }
};

struct line_setup {
  gpiod_line_direction direction = GPIOD_LINE_DIRECTION_INPUT;
  gpiod_line_edge edge = GPIOD_LINE_EDGE_NONE;
  bool active_low = false;
  bool output_on = false;
};

// Requests `count` lines of `chip` with the same settings. Returns ok or io_error with `error`.
status make_request(const std::string& chip, const std::string& consumer, const unsigned int* offsets,
                    std::size_t count, const line_setup& setup, request& out, std::string& error) {
  const std::string path = chip_path(chip);
  out.chip = gpiod_chip_open(path.c_str());
  if (out.chip == nullptr) {
    error = errno_text("gpio: open " + path, errno);
    return status::io_error;
  }
  gpiod_line_settings* settings = gpiod_line_settings_new();
  gpiod_line_config* line_cfg = gpiod_line_config_new();
  gpiod_request_config* req_cfg = gpiod_request_config_new();
  int err = 0;
  if (settings == nullptr || line_cfg == nullptr || req_cfg == nullptr) err = ENOMEM;
  if (err == 0) {
    gpiod_line_settings_set_direction(settings, setup.direction);
    gpiod_line_settings_set_active_low(settings, setup.active_low);
    if (setup.direction == GPIOD_LINE_DIRECTION_OUTPUT) {
      gpiod_line_settings_set_output_value(settings, setup.output_on ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE);
    } else {
      gpiod_line_settings_set_edge_detection(settings, setup.edge);
      gpiod_line_settings_set_event_clock(settings, GPIOD_LINE_CLOCK_MONOTONIC);
    }
    if (gpiod_line_config_add_line_settings(line_cfg, offsets, count, settings) < 0) err = errno;
  }
  if (err == 0) {
    gpiod_request_config_set_consumer(req_cfg, consumer.c_str());
    out.req = gpiod_chip_request_lines(out.chip, req_cfg, line_cfg);
    if (out.req == nullptr) err = errno;
  }
  if (req_cfg != nullptr) gpiod_request_config_free(req_cfg);
  if (line_cfg != nullptr) gpiod_line_config_free(line_cfg);
  if (settings != nullptr) gpiod_line_settings_free(settings);
  if (err != 0) {
    std::string lines;
    for (std::size_t i = 0; i < count; ++i) lines += (i ? "," : "") + std::to_string(offsets[i]);
    error = errno_text("gpio: request " + path + " line " + lines, err);
    out.release();
    return status::io_error;
  }
  return status::ok;
}

// ppoll-like semantics over gpiod_line_request_wait_edge_events: < 0 waits without limit.
int wait_events(gpiod_line_request* req, std::int64_t timeout_ns) noexcept {
  int r;
  do {
    r = gpiod_line_request_wait_edge_events(req, timeout_ns);
  } while (r < 0 && errno == EINTR);
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// gpio_trigger_input
// ---------------------------------------------------------------------------------------------

struct gpio_trigger_input::impl {
  request r;
  unsigned int offset = 0;
  gpiod_edge_event_buffer* events = nullptr;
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
  line_setup setup;
  setup.active_low = cfg.active_low;
  setup.edge = edges == edge_detection::rising    ? GPIOD_LINE_EDGE_RISING
               : edges == edge_detection::falling ? GPIOD_LINE_EDGE_FALLING
                                                  : GPIOD_LINE_EDGE_BOTH;
  p->offset = cfg.offset;
  std::string err;
  if (make_request(cfg.chip, cfg.consumer, &p->offset, 1, setup, p->r, err) != status::ok)
    return detail::to_outcome(fail(status::io_error, err), error_);
  // One event per read: wait_edge() hands out one edge per call.
  p->events = gpiod_edge_event_buffer_new(1);
  if (p->events == nullptr) {
    p->r.release();
    return detail::to_outcome(fail(status::io_error, errno_text("gpio: edge event buffer", ENOMEM)), error_);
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
  if (impl_->events != nullptr) gpiod_edge_event_buffer_free(impl_->events);
  impl_->r.release();
  impl_.reset();
}

status gpio_trigger_input::wait_edge(std::int64_t timeout_ns, trigger_event& event) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: wait_edge() before open()");
  const int r = wait_events(impl_->r.req, timeout_ns);
  if (r < 0) return fail(status::io_error, errno_text("gpio: wait for edges on " + impl_->name, errno));
  if (r == 0) return fail(status::timeout, "gpio: no edge within the timeout");
  const int n = gpiod_line_request_read_edge_events(impl_->r.req, impl_->events, 1);
  if (n < 0) return fail(status::io_error, errno_text("gpio: read edges of " + impl_->name, errno));
  if (n == 0) return fail(status::timeout, "gpio: no edge within the timeout");
  gpiod_edge_event* ev = gpiod_edge_event_buffer_get_event(impl_->events, 0);
  const std::uint64_t seqno = gpiod_edge_event_get_line_seqno(ev);
  const std::uint32_t missed = missed_between(last_seqno_, seqno);
  last_seqno_ = seqno;
  missed_total_ += missed;
  count_ = seqno;
  event.timestamp_ns = static_cast<std::int64_t>(gpiod_edge_event_get_timestamp_ns(ev));
  event.kind = gpiod_edge_event_get_event_type(ev) == GPIOD_EDGE_EVENT_RISING_EDGE ? edge::rising : edge::falling;
  event.sequence = seqno;
  event.missed_before = missed;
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
  const gpiod_line_value v = gpiod_line_request_get_value(impl_->r.req, impl_->offset);
  if (v == GPIOD_LINE_VALUE_ERROR) return fail(status::io_error, errno_text("gpio: read " + impl_->name, errno));
  high = v == GPIOD_LINE_VALUE_ACTIVE;
  return status::ok;
}

// ---------------------------------------------------------------------------------------------
// gpio_output
// ---------------------------------------------------------------------------------------------

struct gpio_output::impl {
  request r;
  unsigned int offset = 0;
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
  line_setup setup;
  setup.direction = GPIOD_LINE_DIRECTION_OUTPUT;
  setup.active_low = cfg.active_low;
  setup.output_on = initially_on;
  p->offset = cfg.offset;
  std::string err;
  if (make_request(cfg.chip, cfg.consumer, &p->offset, 1, setup, p->r, err) != status::ok)
    return detail::to_outcome(fail(status::io_error, err), error_);
  p->name = chip_path(cfg.chip) + " line " + std::to_string(cfg.offset);
  impl_ = std::move(p);
  error_.clear();
  return io::outcome::success();
}

void gpio_output::close() noexcept {
  if (!impl_) return;
  impl_->r.release();
  impl_.reset();
}

status gpio_output::set(bool on) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: set() before open()");
  if (gpiod_line_request_set_value(impl_->r.req, impl_->offset,
                                   on ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE) < 0)
    return fail(status::io_error, errno_text("gpio: set " + impl_->name, errno));
  return status::ok;
}

status gpio_output::get(bool& on) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: get() before open()");
  const gpiod_line_value v = gpiod_line_request_get_value(impl_->r.req, impl_->offset);
  if (v == GPIOD_LINE_VALUE_ERROR) return fail(status::io_error, errno_text("gpio: read " + impl_->name, errno));
  on = v == GPIOD_LINE_VALUE_ACTIVE;
  return status::ok;
}

// ---------------------------------------------------------------------------------------------
// gpio_encoder
// ---------------------------------------------------------------------------------------------

struct gpio_encoder::impl {
  request r;
  unsigned int offsets[2] = {0, 0};
  static constexpr std::size_t batch = 32;
  gpiod_edge_event_buffer* events = nullptr;
  std::uint64_t last_seqno[2] = {0, 0};
  std::string name;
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
  p->offsets[0] = line_a.offset;
  p->offsets[1] = offset_b;
  line_setup setup;
  setup.active_low = line_a.active_low;
  setup.edge = GPIOD_LINE_EDGE_BOTH;
  std::string err;
  if (make_request(line_a.chip, line_a.consumer, p->offsets, 2, setup, p->r, err) != status::ok)
    return detail::to_outcome(fail(status::io_error, err), error_);
  p->events = gpiod_edge_event_buffer_new(impl::batch);
  gpiod_line_value values[2] = {GPIOD_LINE_VALUE_ERROR, GPIOD_LINE_VALUE_ERROR};
  if (p->events == nullptr || gpiod_line_request_get_values(p->r.req, values) < 0) {
    const int e = p->events == nullptr ? ENOMEM : errno;
    if (p->events != nullptr) gpiod_edge_event_buffer_free(p->events);
    p->r.release();
    return detail::to_outcome(fail(status::io_error, errno_text("gpio: read encoder lines on " + chip_path(line_a.chip), e)), error_);
  }
  p->name = chip_path(line_a.chip) + " lines " + std::to_string(p->offsets[0]) + "/" + std::to_string(p->offsets[1]);
  impl_ = std::move(p);
  decoder_ = encoder_decoder(mode);
  decoder_.reset(values[0] == GPIOD_LINE_VALUE_ACTIVE, values[1] == GPIOD_LINE_VALUE_ACTIVE);
  edges_ = 0;
  missed_ = 0;
  last_edge_ns_ = 0;
  error_.clear();
  return io::outcome::success();
}

void gpio_encoder::close() noexcept {
  if (!impl_) return;
  if (impl_->events != nullptr) gpiod_edge_event_buffer_free(impl_->events);
  impl_->r.release();
  impl_.reset();
}

status gpio_encoder::update(std::int64_t timeout_ns) noexcept {
  if (!impl_) return fail(status::out_of_order, "gpio: encoder update() before open()");
  int r = wait_events(impl_->r.req, timeout_ns);
  if (r < 0) return fail(status::io_error, errno_text("gpio: wait for edges on " + impl_->name, errno));
  if (r == 0) return fail(status::timeout, "gpio: no encoder edge within the timeout");
  bool any = false;
  while (r > 0) {
    const int n = gpiod_line_request_read_edge_events(impl_->r.req, impl_->events, impl::batch);
    if (n < 0) return fail(status::io_error, errno_text("gpio: read edges of " + impl_->name, errno));
    for (int i = 0; i < n; ++i) {
      gpiod_edge_event* ev = gpiod_edge_event_buffer_get_event(impl_->events, static_cast<unsigned long>(i));
      const int line = gpiod_edge_event_get_line_offset(ev) == impl_->offsets[0] ? 0 : 1;
      const std::uint64_t seqno = gpiod_edge_event_get_line_seqno(ev);
      missed_ += missed_between(impl_->last_seqno[line], seqno);
      impl_->last_seqno[line] = seqno;
      decoder_.apply(line, gpiod_edge_event_get_event_type(ev) == GPIOD_EDGE_EVENT_RISING_EDGE);
      ++edges_;
      last_edge_ns_ = static_cast<std::int64_t>(gpiod_edge_event_get_timestamp_ns(ev));
      any = true;
    }
    if (n < static_cast<int>(impl::batch)) break;
    r = wait_events(impl_->r.req, 0);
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
