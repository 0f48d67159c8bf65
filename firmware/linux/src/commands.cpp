// ridgeline-head: the command policy (commands.hpp).
#include "commands.hpp"

#include "ridgeline/port/frame_receiver.hpp"
#include "ridgeline/port/interfaces.hpp"

namespace ridgeline::head {

std::size_t handle_command(command_context& c, const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply_buf,
                           std::size_t reply_capacity) {
  proto::sensor_settings& settings = c.settings;
  head_counters& counters = c.counters;
  ++counters.commands;
  proto::parsed_command parsed;
  proto::sensor_settings next = settings;
  proto::reply_code code = proto::handle_command(payload, bytes, next, parsed, c.limits);
  // Trigger modes this head was not set up for are refused (nothing changes).
  if (code == proto::reply_code::ok && parsed.cmd.code == proto::command_code::set_trigger_mode) {
    // The settings hold the one mode the head was set up for (a command never changes it).
    if (parsed.cmd.trigger.mode != settings.trigger.mode) code = proto::reply_code::not_available;
  }
  // Thresholds the extractor would refuse (its own rules beyond the protocol's ranges) are out
  // of range here, before anything changes.
  if (code == proto::reply_code::ok && parsed.cmd.code == proto::command_code::set_thresholds) {
    if (c.session.check_thresholds(parsed.cmd.thresholds) != status::ok) code = proto::reply_code::out_of_range;
  }
  if (code == proto::reply_code::ok && parsed.cmd.code == proto::command_code::set_exposure &&
      c.source.set_exposure_us(parsed.cmd.exposure_us) != status::ok)
    code = proto::reply_code::not_available;
  if (code != proto::reply_code::ok) {
    ++counters.commands_refused;
    const result<std::size_t> n = proto::encode_reply(parsed, code, reply_buf, reply_capacity);
    return n ? *n : 0;
  }
  const bool was_running = settings.running;
  settings = next;
  c.session.set_thresholds(settings.thresholds);  // from the next scan on
  if (was_running && !settings.running) {
    c.abandon_scan = true;  // the scan in progress is abandoned: no scan_end, receivers drop it
    c.source.restart_scan();
  }
  if (!was_running && settings.running) c.trigger.restart(port::monotonic_now_ns());
  result<std::size_t> n = status::invalid_argument;
  if (parsed.cmd.code == proto::command_code::read_version) {
    proto::version_info v;
    v.firmware_major = firmware_major;
    v.firmware_minor = firmware_minor;
    v.firmware_patch = firmware_patch;
    v.serial_number = c.serial_number;
    v.max_rx_frame_bytes = static_cast<std::uint16_t>(port::rx_max_frame_bytes);
    n = proto::encode_version_reply(parsed.cmd.command_id, v, reply_buf, reply_capacity);
  } else if (parsed.cmd.code == proto::command_code::read_calibration) {
    proto::reply_code rc = proto::reply_code::ok;
    n = proto::encode_calibration_reply(parsed.cmd.command_id, parsed.cmd.calibration, c.cal_blob, c.cal_blob_bytes,
                                        reply_capacity - 64, reply_buf, reply_capacity, rc);
  } else {
    n = proto::encode_reply(parsed, proto::reply_code::ok, reply_buf, reply_capacity);
  }
  return n ? *n : 0;
}

}  // namespace ridgeline::head
