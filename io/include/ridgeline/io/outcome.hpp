// ridgeline io library: the error value host functions return when they have nothing else to
// return. Host code only (it holds a std::string).
#ifndef RIDGELINE_IO_OUTCOME_HPP
#define RIDGELINE_IO_OUTCOME_HPP

#include <string>
#include <utility>

namespace ridgeline::io {

/// Success, or a failure with a message meant for a person (no trailing newline, no program
/// name: the caller prefixes what it is working on, e.g. the file name).
struct [[nodiscard]] outcome {
  std::string error;  ///< empty on success

  static outcome success() { return outcome{}; }
  static outcome failure(std::string message) { return outcome{std::move(message)}; }
  bool ok() const noexcept { return error.empty(); }
};

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_OUTCOME_HPP
