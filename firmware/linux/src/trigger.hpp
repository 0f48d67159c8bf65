// ridgeline-head: when to capture. The trigger of --trigger (free-run, gpio:CHIP:LINE,
// encoder:CHIP:A:B) behind port::trigger_input (port/interfaces.hpp): an external edge is
// wait_edge, an encoder is read_position, and the free-run timer paces a source that renders
// on request (a camera paces itself).
#ifndef RIDGELINE_HEAD_TRIGGER_HPP
#define RIDGELINE_HEAD_TRIGGER_HPP

#include <cstdint>
#include <memory>
#include <string>

#include "ridgeline/io/outcome.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/command.hpp"

namespace ridgeline::head {

/// A frame is due: when (the edge's or the encoder reading's time, or now) and at which
/// encoder count (0 without an encoder).
struct trigger_due {
  std::int64_t trigger_ns = 0;
  std::int64_t encoder_count = 0;
};

class trigger_scheduler {
 public:
  trigger_scheduler();
  ~trigger_scheduler();
  trigger_scheduler(const trigger_scheduler&) = delete;
  trigger_scheduler& operator=(const trigger_scheduler&) = delete;

  /// Parses and opens `spec` (free-run | gpio:CHIP:LINE | encoder:CHIP:A:B). io::outcome: success or
  /// the error (a malformed spec, a line that cannot be had, no GPIO in this build).
  io::outcome open(const std::string& spec);
  /// Takes `input` as the trigger, in `mode` (external: its edges; encoder: its positions), instead
  /// of a spec's GPIO lines: for tests (head_testing.hpp). free_run ignores the input.
  void open_input(std::unique_ptr<port::trigger_input> input, proto::trigger_mode mode) noexcept {
    input_ = std::move(input);
    mode_ = input_ ? mode : proto::trigger_mode::free_run;
    encoder_primed_ = false;
  }
  /// The trigger mode opened (the one the head reports and accepts).
  proto::trigger_mode mode() const noexcept { return mode_; }
  /// The free-run timer starts over at `now_ns` (start, a start command).
  void restart(std::int64_t now_ns) noexcept { next_trigger_ns_ = now_ns; }

  /// Whether a frame is due now under `t` (its period and encoder divider), waiting at most
  /// about 1 ms on an edge or encoder input; `paced_by_head`: the source renders on request,
  /// so the free-run timer paces it (else every call is due: the camera's next_frame waits).
  /// wait_ns is how long the caller may wait for other work before asking again.
  bool poll(std::int64_t now_ns, const proto::trigger_settings& t, bool paced_by_head, trigger_due& due,
            std::int64_t& wait_ns) noexcept;
  /// Free-run ticks a late head may still take at once after a wake-up (a camera's buffers).
  static constexpr std::int64_t catch_up_ticks = 16;
  /// After a free-run frame: the next trigger one period on the grid. Returns the ticks skipped
  /// because the head was more than catch_up_ticks periods late (0 when it was not, and outside
  /// free-run): a source paced by the head never made those frames, so nothing of a scan is lost.
  std::uint64_t captured(std::int64_t now_ns, const proto::trigger_settings& t) noexcept;
  /// How long the caller may wait before the next poll (free-run paced by the head: until the
  /// next trigger, at most 5 ms; otherwise 0).
  std::int64_t wait_ns(std::int64_t now_ns, bool paced_by_head) const noexcept {
    if (mode_ != proto::trigger_mode::free_run || !paced_by_head) return 0;
    const std::int64_t w = next_trigger_ns_ - now_ns;
    return w < 5000000 ? w : 5000000;
  }

 private:
  proto::trigger_mode mode_ = proto::trigger_mode::free_run;
  std::unique_ptr<port::trigger_input> input_;
  std::int64_t next_trigger_ns_ = 0;
  std::int64_t last_encoder_trigger_ = 0;
  bool encoder_primed_ = false;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_TRIGGER_HPP
