// ridgeline: run-time outcomes as values (no exceptions).
#ifndef RIDGELINE_CORE_STATUS_HPP
#define RIDGELINE_CORE_STATUS_HPP

#include <cstdint>

namespace ridgeline {

/// What an operation that can fail at run time reports. Every public function that returns a
/// status documents which of these it can return and what each means for its outputs.
enum class status : std::uint8_t {
  ok = 0,
  invalid_argument,   ///< a parameter is outside its documented range; nothing was changed
  too_large,          ///< the input exceeds a compile-time capacity (frame wider than MaxWidth...)
  buffer_full,        ///< a fixed-capacity container could not take one more element
  out_of_order,       ///< a streaming call came in the wrong sequence (row after end, ...)
  incomplete,         ///< not enough data yet (streaming) or the input ended early
  bad_format,         ///< the bytes are not of the expected format (magic, header)
  truncated,          ///< the data ends before the format says it should
  unsupported,        ///< well-formed but not handled (bit depth, version, option)
  not_found,          ///< the thing looked for is absent (no stripe in a row, no board...)
  numeric_failure,    ///< a numeric method did not converge or met a singular system
  io_error,           ///< the operating system reported an error (port layer and tools only)
  timeout,            ///< a wait ended without the event (port layer only)
};

/// A short, stable, lower-case name for a status (for logs and messages).
constexpr const char* to_string(status s) noexcept {
  switch (s) {
    case status::ok: return "ok";
    case status::invalid_argument: return "invalid argument";
    case status::too_large: return "too large for the configured capacity";
    case status::buffer_full: return "buffer full";
    case status::out_of_order: return "call out of order";
    case status::incomplete: return "incomplete";
    case status::bad_format: return "bad format";
    case status::truncated: return "truncated";
    case status::unsupported: return "unsupported";
    case status::not_found: return "not found";
    case status::numeric_failure: return "numeric failure";
    case status::io_error: return "i/o error";
    case status::timeout: return "timeout";
  }
  return "unknown status";
}

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_STATUS_HPP
