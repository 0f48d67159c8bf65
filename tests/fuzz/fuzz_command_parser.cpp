// libFuzzer target: parse_command, apply_command and the reply to every command.
//
// The input is a command payload (what follows the frame header). Invariants (a violation
// traps): the reply code is one parse_command documents; id and code are echoed as far as they
// arrived; a valid command re-encodes to exactly the input and passes validate_command; a
// refused command leaves the settings unchanged, an applied one leaves them within the limits;
// applying the same command twice changes nothing more; the reply always fits its frame.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "ridgeline/proto/protocol.hpp"

namespace {

using namespace ridgeline;
using namespace ridgeline::proto;

#define FUZZ_CHECK(cond)           \
  do {                             \
    if (!(cond)) __builtin_trap(); \
  } while (0)

bool within_limits(const sensor_settings& s, const command_limits& l) {
  const extraction_thresholds& t = s.thresholds;
  return s.exposure_us >= l.min_exposure_us && s.exposure_us <= l.max_exposure_us && t.gradient_threshold_dn >= 1 &&
         t.gradient_threshold_dn <= l.max_level_dn && t.saturation_level_dn <= l.max_level_dn &&
         t.min_relative_intensity_permille <= 1000 && t.max_region_width_px >= 2 &&
         t.max_region_width_px <= max_region_width_limit_px &&
         static_cast<std::uint8_t>(s.trigger.mode) <= max_trigger_mode && s.trigger.encoder_divider_counts >= 1 &&
         s.trigger.free_run_period_us >= l.min_free_run_period_us &&
         s.trigger.free_run_period_us <= l.max_free_run_period_us;
}

void run(const std::uint8_t* data, std::size_t size, bool running) {
  const command_limits limits;
  const parsed_command p = parse_command(data, size, limits);
  const std::uint8_t code = static_cast<std::uint8_t>(p.code);
  FUZZ_CHECK(code <= static_cast<std::uint8_t>(reply_code::malformed));  // parse never says busy
  if (size >= 2) FUZZ_CHECK(p.cmd.command_id == static_cast<std::uint16_t>(data[0] | (data[1] << 8)));
  if (size >= 3) FUZZ_CHECK(static_cast<std::uint8_t>(p.cmd.code) == data[2]);
  if (size < command_head_bytes) FUZZ_CHECK(p.code == reply_code::truncated);

  static std::uint8_t out[max_encoded_frame_bytes(64)];
  if (p.ok()) {
    FUZZ_CHECK(validate_command(p.cmd, limits) == reply_code::ok);
    FUZZ_CHECK(command_payload_bytes(p.cmd) == size);
    const result<std::size_t> n = encode_command(p.cmd, out, sizeof out);
    FUZZ_CHECK(n.has_value());
    static frame_decoder<64> d;
    d.reset();
    FUZZ_CHECK(d.consume(out, *n) == *n && d.last_error() == frame_error::none);
    FUZZ_CHECK(d.frame().payload_bytes == size && std::memcmp(d.frame().payload, data, size) == 0);
  }

  sensor_settings s;
  s.running = running;
  const sensor_settings before = s;
  parsed_command again;
  const reply_code r = handle_command(data, size, s, again, limits);
  FUZZ_CHECK(again.code == p.code);
  if (r != reply_code::ok) {
    FUZZ_CHECK(s == before);
    FUZZ_CHECK(r == p.code || (r == reply_code::busy && running));
  } else {
    FUZZ_CHECK(within_limits(s, limits));
    const sensor_settings once = s;
    parsed_command twice;
    FUZZ_CHECK(handle_command(data, size, s, twice, limits) == reply_code::ok);
    FUZZ_CHECK(s == once);
  }

  // The reply (a refusal, or an ok without data) always fits the smallest reply frame buffer.
  const result<std::size_t> reply = encode_reply(p, r, out, max_encoded_frame_bytes(reply_head_bytes));
  FUZZ_CHECK(reply.has_value());
  if (p.ok() && p.cmd.code == command_code::read_calibration) {
    static std::uint8_t blob[300];
    for (std::size_t i = 0; i < sizeof blob; ++i) blob[i] = static_cast<std::uint8_t>(i);
    static std::uint8_t big[max_encoded_frame_bytes(reply_head_bytes + calibration_chunk_head_bytes + 300)];
    reply_code rc = reply_code::ok;
    const result<std::size_t> n =
        encode_calibration_reply(p.cmd.command_id, p.cmd.calibration, blob, sizeof blob, 128, big, sizeof big, rc);
    FUZZ_CHECK(n.has_value());
    FUZZ_CHECK(rc == (p.cmd.calibration.offset_bytes <= sizeof blob ? reply_code::ok : reply_code::out_of_range));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  run(data, size, false);
  run(data, size, true);
  return 0;
}
