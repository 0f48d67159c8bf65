// ridgeline: the sensor-side effect of commands on its settings, as a pure function, so that
// "a refused command changes nothing" is a property the core's tests check.
#ifndef RIDGELINE_PROTO_COMMAND_STATE_HPP
#define RIDGELINE_PROTO_COMMAND_STATE_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/proto/command.hpp"

namespace ridgeline {
namespace proto {

/// What commands change on a sensor.
struct sensor_settings {
  bool running = false;
  std::uint32_t exposure_us = 1000;
  extraction_thresholds thresholds;
  trigger_settings trigger;
};

constexpr bool operator==(const sensor_settings& a, const sensor_settings& b) noexcept {
  return a.running == b.running && a.exposure_us == b.exposure_us && a.thresholds == b.thresholds &&
         a.trigger == b.trigger;
}
constexpr bool operator!=(const sensor_settings& a, const sensor_settings& b) noexcept { return !(a == b); }

/// Applies `cmd` to `s`. Returns ok and the new settings, or a refusal with `s` unchanged:
/// unknown_command or out_of_range (validate_command: the same checks as parse_command, for a
/// command built in code), busy for set_trigger_mode while running. start while running and
/// stop while stopped are ok and change nothing; read_version and read_calibration change
/// nothing (their data is the reply's business).
constexpr reply_code apply_command(const command& cmd, sensor_settings& s,
                                   const command_limits& limits = command_limits{}) noexcept {
  const reply_code v = validate_command(cmd, limits);
  if (v != reply_code::ok) return v;
  switch (cmd.code) {
    case command_code::start: s.running = true; break;
    case command_code::stop: s.running = false; break;
    case command_code::set_exposure: s.exposure_us = cmd.exposure_us; break;
    case command_code::set_thresholds: s.thresholds = cmd.thresholds; break;
    case command_code::set_trigger_mode:
      if (s.running) return reply_code::busy;
      s.trigger = cmd.trigger;
      break;
    case command_code::read_calibration:
    case command_code::read_version: break;
  }
  return reply_code::ok;
}

/// Parses a command payload and applies it: the reply code to send, with `s` unchanged unless
/// it is ok. `parsed` receives the parse (for the reply's id and code echo).
constexpr reply_code handle_command(const std::uint8_t* payload, std::size_t payload_bytes, sensor_settings& s,
                                    parsed_command& parsed,
                                    const command_limits& limits = command_limits{}) noexcept {
  parsed = parse_command(payload, payload_bytes, limits);
  if (!parsed.ok()) return parsed.code;
  return apply_command(parsed.cmd, s, limits);
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_COMMAND_STATE_HPP
