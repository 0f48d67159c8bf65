// ridgeline io library: outcome, the one error shape of the host side (the io library, the port
// layer's setup calls, the tools): success, or a failure with a reason code and a sentence for a
// person. The code is the core's status, so a caller branches on it as on any core result and
// the port layer's codes carry through; the message says what went wrong. Host code only (it
// holds a std::string). Calls that run per frame or per byte (port::message_sink::send_frame,
// byte_source::read, poll_once) return the bare status instead, which never allocates, and keep
// the message in last_error().
#ifndef RIDGELINE_IO_OUTCOME_HPP
#define RIDGELINE_IO_OUTCOME_HPP

#include <string>
#include <utility>

#include "ridgeline/core/status.hpp"

namespace ridgeline::io {

/// Success (code ok, empty error), or a failure: a code other than ok and a message meant for a
/// person (no trailing newline, no program name: the caller prefixes what it is working on, e.g.
/// the file name).
struct [[nodiscard]] outcome {
  status code = status::ok;  ///< why it failed; ok on success
  std::string error;         ///< the sentence for a person; empty on success

  static outcome success() { return outcome{}; }
  /// code must not be status::ok (it is made io_error then: a failure is never ok).
  static outcome failure(status code, std::string message) {
    return outcome{code == status::ok ? status::io_error : code, std::move(message)};
  }
  bool ok() const noexcept { return code == status::ok; }
};

/// An outcome compares equal to its code, so that `open(...) == status::ok` reads as for a
/// status.
inline bool operator==(const outcome& o, status s) noexcept { return o.code == s; }
inline bool operator!=(const outcome& o, status s) noexcept { return o.code != s; }

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_OUTCOME_HPP
