// ridgeline port layer, private: the outcome of a setup call (open, connect) from the status it
// ends with and the message fail() left in the object's last error.
#ifndef RIDGELINE_PORT_SRC_TO_OUTCOME_HPP
#define RIDGELINE_PORT_SRC_TO_OUTCOME_HPP

#include <string>

#include "ridgeline/core/status.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::port::detail {

/// s with the object's message (read after s was computed: a reference, not a copy).
inline io::outcome to_outcome(status s, const std::string& last_error) {
  if (s == status::ok) return io::outcome::success();
  return io::outcome::failure(s, last_error);
}

}  // namespace ridgeline::port::detail

#endif  // RIDGELINE_PORT_SRC_TO_OUTCOME_HPP
