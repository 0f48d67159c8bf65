// ridgeline: control commands (message type 0x10, docs/protocol.md "Command"). A command payload
// is a 4-byte head (command id, command code, reserved) and the code's fixed arguments.
// parse_command() checks every byte and range and says, as a reply_code, why a command is
// refused; a refused command changes nothing (command_state.hpp applies the valid ones).
#ifndef RIDGELINE_PROTO_COMMAND_HPP
#define RIDGELINE_PROTO_COMMAND_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/result.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/proto/detail/byte_io.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline {
namespace proto {

/// Command codes (payload offset 2). The value travels as is, so an unknown code can be echoed.
enum class command_code : std::uint8_t {
  start = 0x01,             ///< start acquisition; no arguments
  stop = 0x02,              ///< stop acquisition; no arguments
  set_exposure = 0x03,      ///< u32 exposure_us
  set_thresholds = 0x04,    ///< extraction_thresholds, 8 bytes
  set_trigger_mode = 0x05,  ///< trigger_settings, 8 bytes; refused (busy) while running
  read_calibration = 0x06,  ///< calibration_request, 6 bytes; the reply carries a chunk
  read_version = 0x07,      ///< no arguments; the reply carries version_info
};

/// The outcome of a command (reply payload offset 3).
enum class reply_code : std::uint8_t {
  ok = 0,               ///< done; read commands carry their data
  unknown_command = 1,  ///< the command code is not defined in this version
  out_of_range = 2,     ///< an argument is outside its range (see command_limits)
  truncated = 3,        ///< the payload ends before the command's arguments do
  malformed = 4,        ///< bytes after the arguments, or a reserved byte is not 0
  busy = 5,             ///< not allowed in the current state (e.g. set_trigger_mode while running)
  not_available = 6,    ///< the data asked for does not exist (no calibration stored)
};
inline constexpr std::uint8_t max_reply_code = 6;

constexpr const char* to_string(reply_code c) noexcept {
  switch (c) {
    case reply_code::ok: return "ok";
    case reply_code::unknown_command: return "unknown command";
    case reply_code::out_of_range: return "argument out of range";
    case reply_code::truncated: return "truncated";
    case reply_code::malformed: return "malformed";
    case reply_code::busy: return "busy";
    case reply_code::not_available: return "not available";
  }
  return "unknown reply code";
}

/// How profiles are triggered.
enum class trigger_mode : std::uint8_t {
  free_run = 0,  ///< every free_run_period_us
  encoder = 1,   ///< every encoder_divider_counts encoder counts
  external = 2,  ///< on the external trigger input
};
inline constexpr std::uint8_t max_trigger_mode = 2;

/// Arguments of set_thresholds (see extract/config.hpp for their meaning).
struct extraction_thresholds {
  std::uint16_t gradient_threshold_dn = 12;             ///< 1..command_limits::max_level_dn
  std::uint16_t saturation_level_dn = 0;                ///< 0 (full scale)..max_level_dn
  std::uint16_t min_relative_intensity_permille = 100;  ///< 0..1000
  std::uint16_t max_region_width_px = 20;               ///< 2..max_region_width_limit_px (64)
};

/// The extractor's thresholds as set_thresholds carries them (each clamped to u16; the
/// extractor's own ranges are narrower).
constexpr extraction_thresholds thresholds_of(const extractor_config& c) noexcept {
  auto u16 = [](std::int32_t v) noexcept {
    return static_cast<std::uint16_t>(v < 0 ? 0 : (v > 0xFFFF ? 0xFFFF : v));
  };
  extraction_thresholds t;
  t.gradient_threshold_dn = u16(c.gradient_threshold_dn);
  t.saturation_level_dn = u16(c.saturation_level_dn);
  t.min_relative_intensity_permille = u16(c.min_relative_intensity_permille);
  t.max_region_width_px = u16(c.max_region_width_px);
  return t;
}

/// `c` with the four thresholds of `t` (the only place they meet the extractor's fields;
/// whether K is fixed or automatic is the caller's).
constexpr extractor_config with_thresholds(extractor_config c, const extraction_thresholds& t) noexcept {
  c.gradient_threshold_dn = t.gradient_threshold_dn;
  c.saturation_level_dn = t.saturation_level_dn;
  c.min_relative_intensity_permille = t.min_relative_intensity_permille;
  c.max_region_width_px = t.max_region_width_px;
  return c;
}

/// Arguments of set_trigger_mode. Both numbers are checked whatever the mode.
struct trigger_settings {
  trigger_mode mode = trigger_mode::free_run;
  std::uint16_t encoder_divider_counts = 1;  ///< >= 1
  std::uint32_t free_run_period_us = 10000;  ///< command_limits::min/max_free_run_period_us
};

/// Arguments of read_calibration: which part of the calibration blob to send.
struct calibration_request {
  std::uint32_t offset_bytes = 0;      ///< first byte of the blob wanted, <= the blob's size
  std::uint16_t max_chunk_bytes = 1;   ///< the most data bytes the client takes in one reply, >= 1
};

constexpr bool operator==(const extraction_thresholds& a, const extraction_thresholds& b) noexcept {
  return a.gradient_threshold_dn == b.gradient_threshold_dn && a.saturation_level_dn == b.saturation_level_dn &&
         a.min_relative_intensity_permille == b.min_relative_intensity_permille &&
         a.max_region_width_px == b.max_region_width_px;
}
constexpr bool operator==(const trigger_settings& a, const trigger_settings& b) noexcept {
  return a.mode == b.mode && a.encoder_divider_counts == b.encoder_divider_counts &&
         a.free_run_period_us == b.free_run_period_us;
}

/// A command. Only the arguments of `code` are meaningful; the others keep their defaults.
struct command {
  std::uint16_t command_id = 0;  ///< chosen by the client, echoed in the reply
  command_code code = command_code::read_version;
  std::uint32_t exposure_us = 0;
  extraction_thresholds thresholds;
  trigger_settings trigger;
  calibration_request calibration;
};

/// The ranges parse_command() accepts. A sensor sets them from its hardware.
struct command_limits {
  std::uint32_t min_exposure_us = 10;
  std::uint32_t max_exposure_us = 1000000;
  std::uint16_t max_level_dn = 4095;  ///< full scale of the sensor's pixels (12 bit)
  std::uint32_t min_free_run_period_us = 100;
  std::uint32_t max_free_run_period_us = 10000000;
};

inline constexpr std::size_t command_head_bytes = 4;

constexpr bool is_known_command_code(std::uint8_t c) noexcept { return c >= 0x01 && c <= 0x07; }

/// Argument bytes of a known command code (0 for an unknown one).
constexpr std::size_t command_args_bytes(command_code c) noexcept {
  switch (c) {
    case command_code::start:
    case command_code::stop:
    case command_code::read_version: return 0;
    case command_code::set_exposure: return 4;
    case command_code::set_thresholds: return 8;
    case command_code::set_trigger_mode: return 8;
    case command_code::read_calibration: return 6;
  }
  return 0;
}

/// Checks the arguments of `cmd` against `limits`: ok, unknown_command, or out_of_range.
constexpr reply_code validate_command(const command& cmd, const command_limits& limits) noexcept {
  switch (cmd.code) {
    case command_code::start:
    case command_code::stop:
    case command_code::read_version: return reply_code::ok;
    case command_code::set_exposure:
      return cmd.exposure_us >= limits.min_exposure_us && cmd.exposure_us <= limits.max_exposure_us
                 ? reply_code::ok
                 : reply_code::out_of_range;
    case command_code::set_thresholds: {
      const extraction_thresholds& t = cmd.thresholds;
      const bool in_range = t.gradient_threshold_dn >= 1 && t.gradient_threshold_dn <= limits.max_level_dn &&
                            t.saturation_level_dn <= limits.max_level_dn &&
                            t.min_relative_intensity_permille <= 1000 && t.max_region_width_px >= 2 &&
                            t.max_region_width_px <= max_region_width_limit_px;
      return in_range ? reply_code::ok : reply_code::out_of_range;
    }
    case command_code::set_trigger_mode: {
      const trigger_settings& t = cmd.trigger;
      const bool in_range = static_cast<std::uint8_t>(t.mode) <= max_trigger_mode && t.encoder_divider_counts >= 1 &&
                            t.free_run_period_us >= limits.min_free_run_period_us &&
                            t.free_run_period_us <= limits.max_free_run_period_us;
      return in_range ? reply_code::ok : reply_code::out_of_range;
    }
    case command_code::read_calibration:
      return cmd.calibration.max_chunk_bytes >= 1 ? reply_code::ok : reply_code::out_of_range;
  }
  return reply_code::unknown_command;
}

/// What parse_command() found: the code to reply with and the command. When code is not ok,
/// cmd holds what could be read (command_id when 2 bytes arrived, code when 3) for the reply.
struct parsed_command {
  reply_code code = reply_code::truncated;
  command cmd;
  constexpr bool ok() const noexcept { return code == reply_code::ok; }
};

/// Parses a command payload. Checks, in order: truncated (fewer than 4 bytes), unknown_command,
/// malformed (reserved byte 3 not 0), truncated (arguments cut short), malformed (bytes after
/// the arguments, a reserved argument byte not 0), out_of_range (validate_command).
/// Reads nothing outside payload[0, payload_bytes).
constexpr parsed_command parse_command(const std::uint8_t* payload, std::size_t payload_bytes,
                                       const command_limits& limits = command_limits{}) noexcept {
  parsed_command p;
  if (payload_bytes >= 2) p.cmd.command_id = detail::load_u16(payload);
  if (payload_bytes >= 3) p.cmd.code = static_cast<command_code>(payload[2]);
  if (payload_bytes < command_head_bytes) {
    p.code = reply_code::truncated;
    return p;
  }
  if (!is_known_command_code(payload[2])) {
    p.code = reply_code::unknown_command;
    return p;
  }
  if (payload[3] != 0) {
    p.code = reply_code::malformed;
    return p;
  }
  const std::size_t args = command_args_bytes(p.cmd.code);
  const std::size_t present = payload_bytes - command_head_bytes;
  if (present < args) {
    p.code = reply_code::truncated;
    return p;
  }
  if (present > args) {
    p.code = reply_code::malformed;
    return p;
  }
  detail::byte_reader r(payload + command_head_bytes, args);
  command c = p.cmd;
  switch (c.code) {
    case command_code::start:
    case command_code::stop:
    case command_code::read_version: break;
    case command_code::set_exposure: c.exposure_us = r.u32(); break;
    case command_code::set_thresholds:
      c.thresholds.gradient_threshold_dn = r.u16();
      c.thresholds.saturation_level_dn = r.u16();
      c.thresholds.min_relative_intensity_permille = r.u16();
      c.thresholds.max_region_width_px = r.u16();
      break;
    case command_code::set_trigger_mode: {
      c.trigger.mode = static_cast<trigger_mode>(r.u8());
      if (r.u8() != 0) {
        p.code = reply_code::malformed;
        return p;
      }
      c.trigger.encoder_divider_counts = r.u16();
      c.trigger.free_run_period_us = r.u32();
      break;
    }
    case command_code::read_calibration:
      c.calibration.offset_bytes = r.u32();
      c.calibration.max_chunk_bytes = r.u16();
      break;
  }
  p.code = validate_command(c, limits);
  if (p.code == reply_code::ok) p.cmd = c;
  return p;
}

/// The same from a verified frame; truncated... as above, and unknown_command when the frame is
/// not a command.
constexpr parsed_command parse_command(const frame_view& f, const command_limits& limits = command_limits{}) noexcept {
  if (f.type != message_type::command) {
    parsed_command p;
    p.code = reply_code::unknown_command;
    return p;
  }
  return parse_command(f.payload, f.payload_bytes, limits);
}

/// Payload bytes of `cmd` (head and arguments; 4 for an unknown code).
constexpr std::size_t command_payload_bytes(const command& cmd) noexcept {
  return command_head_bytes + command_args_bytes(cmd.code);
}

/// Encodes a command frame (the client side) into out[0, capacity). Writes the arguments as
/// they are, without range checks, so that a client can also send what a sensor must refuse;
/// invalid_argument only for an unknown code (its layout is unknown); buffer_full when the
/// frame does not fit.
[[nodiscard]] inline result<std::size_t> encode_command(const command& cmd, std::uint8_t* out,
                                                        std::size_t capacity) noexcept {
  if (!is_known_command_code(static_cast<std::uint8_t>(cmd.code))) return status::invalid_argument;
  return detail::encode_frame_with(
      message_type::command, command_payload_bytes(cmd), out, capacity, [&](detail::frame_writer& w) {
        detail::put_u16(w, cmd.command_id);
        w.put_u8(static_cast<std::uint8_t>(cmd.code));
        w.put_u8(0);
        switch (cmd.code) {
          case command_code::start:
          case command_code::stop:
          case command_code::read_version: break;
          case command_code::set_exposure: detail::put_u32(w, cmd.exposure_us); break;
          case command_code::set_thresholds:
            detail::put_u16(w, cmd.thresholds.gradient_threshold_dn);
            detail::put_u16(w, cmd.thresholds.saturation_level_dn);
            detail::put_u16(w, cmd.thresholds.min_relative_intensity_permille);
            detail::put_u16(w, cmd.thresholds.max_region_width_px);
            break;
          case command_code::set_trigger_mode:
            w.put_u8(static_cast<std::uint8_t>(cmd.trigger.mode));
            w.put_u8(0);
            detail::put_u16(w, cmd.trigger.encoder_divider_counts);
            detail::put_u32(w, cmd.trigger.free_run_period_us);
            break;
          case command_code::read_calibration:
            detail::put_u32(w, cmd.calibration.offset_bytes);
            detail::put_u16(w, cmd.calibration.max_chunk_bytes);
            break;
        }
      });
}

}  // namespace proto
}  // namespace ridgeline

#endif  // RIDGELINE_PROTO_COMMAND_HPP
