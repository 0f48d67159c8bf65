// ridgeline-head: the trigger scheduler (trigger.hpp).
#include "trigger.hpp"

#include <algorithm>
#include <cstdlib>
#include <vector>

#include "ridgeline/port/gpio.hpp"

namespace ridgeline::head {
namespace {

#if defined(RIDGELINE_GPIOD_API)
/// The quadrature encoder as a trigger_input: read_position decodes the edges queued within
/// about 1 ms; it has no edge of its own to wait for.
class encoder_input final : public port::trigger_input {
 public:
  port::gpio_encoder enc;
  status wait_edge(std::int64_t, port::trigger_event&) noexcept override { return status::unsupported; }
  status read_position(std::int64_t& position_counts, std::int64_t& timestamp_ns) noexcept override {
    (void)enc.update(1000000);
    return enc.read_position(position_counts, timestamp_ns);
  }
  std::string_view last_error() const noexcept override { return enc.last_error(); }
};
#endif

}  // namespace

trigger_scheduler::trigger_scheduler() = default;
trigger_scheduler::~trigger_scheduler() = default;

io::outcome trigger_scheduler::open(const std::string& spec) {
  mode_ = proto::trigger_mode::free_run;
  if (spec.rfind("gpio:", 0) != 0 && spec.rfind("encoder:", 0) != 0) return {};
#if defined(RIDGELINE_GPIOD_API)
  std::vector<std::string> parts;
  std::size_t p = 0;
  while (true) {
    const std::size_t c = spec.find(':', p);
    parts.push_back(spec.substr(p, c == std::string::npos ? std::string::npos : c - p));
    if (c == std::string::npos) break;
    p = c + 1;
  }
  port::gpio_line_config lc;
  if (parts[0] == "gpio") {
    if (parts.size() != 3) return io::outcome::failure(status::invalid_argument, "--trigger gpio:CHIP:LINE expected, got '" + spec + "'");
    lc.chip = parts[1];
    lc.offset = static_cast<std::uint32_t>(std::strtoul(parts[2].c_str(), nullptr, 10));
    auto g = std::make_unique<port::gpio_trigger_input>();
    if (io::outcome r = g->open(lc, port::edge_detection::rising); !r.ok()) return r;
    input_ = std::move(g);
    mode_ = proto::trigger_mode::external;
  } else {
    if (parts.size() != 4) return io::outcome::failure(status::invalid_argument, "--trigger encoder:CHIP:A:B expected, got '" + spec + "'");
    lc.chip = parts[1];
    lc.offset = static_cast<std::uint32_t>(std::strtoul(parts[2].c_str(), nullptr, 10));
    auto e = std::make_unique<encoder_input>();
    if (io::outcome r = e->enc.open(lc, static_cast<std::uint32_t>(std::strtoul(parts[3].c_str(), nullptr, 10)),
                                    port::encoder_mode::quadrature_x4);
        !r.ok())
      return r;
    input_ = std::move(e);
    mode_ = proto::trigger_mode::encoder;
  }
  return {};
#else
  return io::outcome::failure(status::unsupported, "--trigger " + spec + ": this build has no GPIO support (libgpiod not found)");
#endif
}

bool trigger_scheduler::poll(std::int64_t now_ns, const proto::trigger_settings& t, bool paced_by_head,
                             trigger_due& due, std::int64_t& wait_ns) noexcept {
  const std::int64_t slice_ns = 5000000;
  due = trigger_due{};
  switch (mode_) {
    case proto::trigger_mode::free_run:
      if (!paced_by_head) {  // the camera's frame rate paces the loop (next_frame waits)
        due.trigger_ns = now_ns;
        wait_ns = 0;
        return true;
      }
      if (now_ns >= next_trigger_ns_) {
        due.trigger_ns = now_ns;
        wait_ns = 0;
        return true;
      }
      wait_ns = std::min<std::int64_t>(next_trigger_ns_ - now_ns, slice_ns);
      return false;
    case proto::trigger_mode::external: {
      wait_ns = 0;
      port::trigger_event ev;
      if (input_->wait_edge(1000000, ev) != status::ok) return false;
      due.trigger_ns = ev.timestamp_ns;
      return true;
    }
    case proto::trigger_mode::encoder: {
      wait_ns = 0;
      std::int64_t pos = 0, ts = 0;
      if (input_->read_position(pos, ts) != status::ok) return false;
      if (!encoder_primed_) {
        last_encoder_trigger_ = pos;
        encoder_primed_ = true;
      }
      const std::int64_t div = t.encoder_divider_counts;
      if (pos - last_encoder_trigger_ < div && last_encoder_trigger_ - pos < div) return false;
      last_encoder_trigger_ = pos;
      due.trigger_ns = ts;
      due.encoder_count = pos;
      return true;
    }
  }
  wait_ns = slice_ns;
  return false;
}

std::uint64_t trigger_scheduler::captured(std::int64_t now_ns, const proto::trigger_settings& t) noexcept {
  if (mode_ != proto::trigger_mode::free_run) return 0;
  // The timer keeps its phase, so the rate is the period's on average despite late wake-ups,
  // as a free-running camera's does: it goes on exposing while the head is late, and its frames
  // wait in the driver's buffers. Up to catch_up_ticks ticks behind, the frames due are taken
  // one after the other (at once); further behind, the oldest ticks are skipped (returned, for
  // the head's ticks_skipped): the burst is bounded, as a camera's buffers are.
  const std::int64_t period_ns = static_cast<std::int64_t>(t.free_run_period_us) * 1000;
  next_trigger_ns_ += period_ns;
  if (period_ns <= 0) {
    next_trigger_ns_ = now_ns;
    return 0;
  }
  const std::int64_t oldest_ns = now_ns - catch_up_ticks * period_ns;
  if (next_trigger_ns_ >= oldest_ns) return 0;
  const std::int64_t behind = (oldest_ns - next_trigger_ns_ + period_ns - 1) / period_ns;
  next_trigger_ns_ += behind * period_ns;
  return static_cast<std::uint64_t>(behind);
}

}  // namespace ridgeline::head
