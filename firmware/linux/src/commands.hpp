// ridgeline-head: the command policy. The protocol's checks (proto::handle_command on a copy
// of the settings) and the head's own: a trigger mode it was not set up for is not_available,
// thresholds the extractor refuses are out_of_range, an exposure the source cannot set is
// not_available; a refused command changes nothing. An accepted one is applied: thresholds
// from the next scan on, stop abandons the scan in progress (abandon_scan), start restarts the
// free-run timer. The caller runs it with the acquisition paused (head.cpp).
#ifndef RIDGELINE_HEAD_COMMANDS_HPP
#define RIDGELINE_HEAD_COMMANDS_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/head/head.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "scan_session.hpp"
#include "sources.hpp"
#include "trigger.hpp"

namespace ridgeline::head {

/// What a command may read or change.
struct command_context {
  proto::sensor_settings& settings;
  const proto::command_limits& limits;
  scan_session& session;
  scan_source& source;
  trigger_scheduler& trigger;
  const std::uint8_t* cal_blob;
  std::size_t cal_blob_bytes;
  std::uint32_t serial_number;
  head_counters& counters;
  /// Set by an accepted stop: the caller abandons the scan in progress where the frame stream
  /// stands (the frames already queued belong to it).
  bool abandon_scan = false;
};

/// Handles one command payload; the reply frame's bytes in reply_buf[0, reply_capacity) (0
/// when it could not be encoded).
std::size_t handle_command(command_context& c, const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply_buf,
                           std::size_t reply_capacity);

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_COMMANDS_HPP
