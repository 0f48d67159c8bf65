// ridgeline port layer: GPIO lines through libgpiod: a trigger input with edge events, output
// lines (laser enable, illumination) and a quadrature encoder.
//
// Two back ends, one chosen at configure time by port/linux/gpio.cmake from the libgpiod that
// pkg-config finds: src/gpio/gpiod_v1.cpp for libgpiod 1.x (Debian 12 ships 1.6),
// src/gpio/gpiod_v2.cpp for 2.x. RIDGELINE_GPIOD_API is then 1 or 2 (a compile definition of
// ridgeline_port_linux, public). Without libgpiod these classes are not built; the pure decoders
// in this header are always available.
//
// Differences between the back ends, visible through reports_missed():
//   * libgpiod 2 gives per-line sequence numbers, so edges the kernel dropped (its event queue
//     overflowed) are counted in trigger_event::missed_before. libgpiod 1 has no such numbers:
//     missed_before stays 0 there.
//   * Timestamps are CLOCK_MONOTONIC in both (the v1 uAPI uses it since Linux 5.7; the v2
//     back end asks for it explicitly).
//
// Tested against the kernel's gpio-sim driver in a QEMU VM (tests/port/vm/, scripts/vm-test);
// the decoders in tests/port/gpio_logic_test.cpp.
#ifndef RIDGELINE_PORT_GPIO_HPP
#define RIDGELINE_PORT_GPIO_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "ridgeline/core/status.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/port/interfaces.hpp"

namespace ridgeline::port {

// ---------------------------------------------------------------------------------------------
// Pure decoding (no libgpiod needed)
// ---------------------------------------------------------------------------------------------

/// How two encoder lines A and B are read.
enum class encoder_mode : std::uint8_t {
  /// Quadrature, every edge of A and B counted (x4). Forward (+1 per edge) is A leading B:
  /// (A,B) = 00 -> 10 -> 11 -> 01 -> 00. A change of both lines at once (an edge was missed)
  /// counts nothing and is reported in invalid_transitions().
  quadrature_x4 = 0,
  /// Step and direction: every rising edge of A is one count, +1 while B (direction) is low,
  /// -1 while B is high. Edges of B only update the direction.
  step_direction = 1,
};

/// The count change of one quadrature transition between two (A<<1 | B) states: -1, 0 (no
/// change) or +1; 2 when both lines changed at once (not decodable).
constexpr int quadrature_step(std::uint8_t old_ab, std::uint8_t new_ab) noexcept {
  // Rows: old state 00, 01, 10, 11; columns: new state. Forward: 00 -> 10 -> 11 -> 01 -> 00.
  constexpr signed char table[4][4] = {
      {0, -1, +1, 2},
      {+1, 0, 2, -1},
      {-1, 2, 0, +1},
      {2, +1, -1, 0},
  };
  return table[old_ab & 3u][new_ab & 3u];
}

/// Decodes a stream of edge events (line 0 = A, line 1 = B, new level) into a signed count.
class encoder_decoder {
 public:
  constexpr explicit encoder_decoder(encoder_mode mode = encoder_mode::quadrature_x4) noexcept : mode_(mode) {}

  /// Starts from the current line levels with count 0.
  constexpr void reset(bool a_high, bool b_high) noexcept {
    state_ = static_cast<std::uint8_t>((a_high ? 2u : 0u) | (b_high ? 1u : 0u));
    count_ = 0;
    invalid_ = 0;
  }

  /// One edge: `line` 0 for A, 1 for B, `high` the level after the edge. An edge to the level
  /// the line already had means an opposite edge was lost: counted as invalid, no count change.
  constexpr void apply(int line, bool high) noexcept {
    const std::uint8_t bit = line == 0 ? 2u : 1u;
    const std::uint8_t next = static_cast<std::uint8_t>(high ? (state_ | bit) : (state_ & ~bit));
    if (next == state_) {
      ++invalid_;
      return;
    }
    if (mode_ == encoder_mode::quadrature_x4) {
      const int step = quadrature_step(state_, next);
      if (step == 2) ++invalid_;
      else count_ += step;
    } else if (line == 0 && high) {
      count_ += (state_ & 1u) ? -1 : +1;
    }
    state_ = next;
  }

  constexpr std::int64_t count() const noexcept { return count_; }
  constexpr std::uint64_t invalid_transitions() const noexcept { return invalid_; }
  constexpr std::uint8_t state() const noexcept { return state_; }
  constexpr encoder_mode mode() const noexcept { return mode_; }

 private:
  encoder_mode mode_;
  std::uint8_t state_ = 0;
  std::int64_t count_ = 0;
  std::uint64_t invalid_ = 0;
};

/// Missed edges between two kernel line sequence numbers (libgpiod 2): 0 for consecutive ones,
/// and 0 for the first event (previous = 0: kernel numbers start at 1).
constexpr std::uint32_t missed_between(std::uint64_t previous_seqno, std::uint64_t seqno) noexcept {
  if (previous_seqno == 0 || seqno <= previous_seqno) return 0;
  const std::uint64_t gap = seqno - previous_seqno - 1;
  return gap > 0xffffffffu ? 0xffffffffu : static_cast<std::uint32_t>(gap);
}

// ---------------------------------------------------------------------------------------------
// Lines (libgpiod)
// ---------------------------------------------------------------------------------------------

/// Which edges a trigger input reports.
enum class edge_detection : std::uint8_t { rising = 0, falling = 1, both = 2 };

/// One GPIO line.
struct gpio_line_config {
  std::string chip = "/dev/gpiochip0";  ///< path, or a name under /dev ("gpiochip0")
  std::uint32_t offset = 0;             ///< line offset on the chip
  bool active_low = false;              ///< logical "on"/rising is electrical low
  std::string consumer = "ridgeline";   ///< the label the kernel shows for the request
};

/// True when this build has the GPIO classes (libgpiod found at configure time).
constexpr bool gpio_available() noexcept {
#if defined(RIDGELINE_GPIOD_API)
  return true;
#else
  return false;
#endif
}

/// The libgpiod API version the GPIO classes use: 1, 2, or 0 when absent.
constexpr int gpiod_api_version() noexcept {
#if defined(RIDGELINE_GPIOD_API)
  return RIDGELINE_GPIOD_API;
#else
  return 0;
#endif
}

#if defined(RIDGELINE_GPIOD_API)

class gpio_encoder;

/// A trigger input: one line requested for edge events with kernel timestamps.
class gpio_trigger_input final : public trigger_input {
 public:
  gpio_trigger_input();
  ~gpio_trigger_input() override;

  /// Requests the line as an input with the given edge detection. ok; out_of_order when already
  /// open; invalid_argument for an empty chip; io_error when the chip or line cannot be had
  /// (absent, busy: last_error() says which).
  io::outcome open(const gpio_line_config& cfg, edge_detection edges);
  void close() noexcept;
  bool is_open() const noexcept;

  /// trigger_input: waits up to timeout_ns (< 0: no limit, 0: poll) for the next edge. ok,
  /// timeout, out_of_order (not open), io_error. event.sequence counts edges since open() (the
  /// kernel's line sequence number with libgpiod 2); event.missed_before is the edges the
  /// kernel lost before this one (libgpiod 2 only, see reports_missed()).
  status wait_edge(std::int64_t timeout_ns, trigger_event& event) noexcept override;
  /// trigger_input: the attached encoder's position (attach_encoder()), else unsupported.
  status read_position(std::int64_t& position_counts, std::int64_t& timestamp_ns) noexcept override;
  /// Makes read_position() report this encoder (not owned; nullptr detaches).
  void attach_encoder(gpio_encoder* encoder) noexcept { encoder_ = encoder; }

  /// The current logical level of the line. ok or io_error.
  status get_level(bool& high) noexcept;
  /// Whether missed_before can be non-zero with this back end (libgpiod 2).
  static constexpr bool reports_missed() noexcept { return RIDGELINE_GPIOD_API >= 2; }
  /// Edges lost in total (libgpiod 2 only).
  std::uint64_t missed_total() const noexcept { return missed_total_; }

  std::string_view last_error() const noexcept override { return error_; }

 private:
  struct impl;
  status fail(status s, std::string message) noexcept;
  std::unique_ptr<impl> impl_;
  gpio_encoder* encoder_ = nullptr;
  std::uint64_t count_ = 0;
  std::uint64_t last_seqno_ = 0;
  std::uint64_t missed_total_ = 0;
  std::string error_;
};

/// An output line: laser enable, illumination for calibration or background frames.
class gpio_output final : public output_line {
 public:
  gpio_output();
  ~gpio_output() override;

  /// Requests the line as an output driven to `initially_on` (logical, see active_low). ok;
  /// out_of_order when open; invalid_argument; io_error.
  io::outcome open(const gpio_line_config& cfg, bool initially_on);
  /// Releases the line (the kernel keeps or resets the level, as the driver does).
  void close() noexcept;
  bool is_open() const noexcept;

  /// output_line: ok, out_of_order (not open), io_error.
  status set(bool on) noexcept override;
  /// output_line: the driven logical state as the kernel reports it. ok, out_of_order, io_error.
  status get(bool& on) noexcept override;

  std::string_view last_error() const noexcept override { return error_; }

 private:
  struct impl;
  status fail(status s, std::string message) noexcept;
  std::unique_ptr<impl> impl_;
  std::string error_;
};

/// A two-line encoder (quadrature A/B or step/direction, see encoder_mode), decoded from edge
/// events of both lines in kernel timestamp order. The count is signed 64-bit (no wrap in
/// practice). Edges are taken from the kernel when update() runs: call it often enough that the
/// kernel's per-request event queue (16 events per line by default) does not overflow; lost
/// edges show up as invalid_transitions() (and missed_edges() with libgpiod 2).
class gpio_encoder final : public port_object {
 public:
  gpio_encoder();
  ~gpio_encoder() override;

  /// Requests both lines (same chip, cfg.offset is A) for both edges, reads their levels and
  /// starts at count 0. ok; out_of_order; invalid_argument (same offsets, empty chip); io_error.
  io::outcome open(const gpio_line_config& line_a, std::uint32_t offset_b, encoder_mode mode);
  void close() noexcept;
  bool is_open() const noexcept;

  /// Waits up to timeout_ns for edges, then decodes every edge the kernel has queued. ok (at
  /// least one edge decoded), timeout, out_of_order, io_error.
  status update(std::int64_t timeout_ns) noexcept;
  /// Decodes what is queued (no wait) and reports the count and the time of this reading.
  /// ok, out_of_order, io_error.
  status read_position(std::int64_t& position_counts, std::int64_t& timestamp_ns) noexcept;

  std::int64_t position_counts() const noexcept { return decoder_.count(); }
  std::uint64_t invalid_transitions() const noexcept { return decoder_.invalid_transitions(); }
  std::uint64_t edges() const noexcept { return edges_; }
  std::uint64_t missed_edges() const noexcept { return missed_; }
  /// CLOCK_MONOTONIC time of the last decoded edge, 0 before the first.
  std::int64_t last_edge_timestamp_ns() const noexcept { return last_edge_ns_; }

  std::string_view last_error() const noexcept override { return error_; }

 private:
  struct impl;
  status fail(status s, std::string message) noexcept;
  std::unique_ptr<impl> impl_;
  encoder_decoder decoder_;
  std::uint64_t edges_ = 0;
  std::uint64_t missed_ = 0;
  std::int64_t last_edge_ns_ = 0;
  std::string error_;
};

#endif  // RIDGELINE_GPIOD_API

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_GPIO_HPP
