// ridgeline port layer: the text of an errno value for error messages ("open /dev/video0:
// No such file or directory (errno 2)").
#ifndef RIDGELINE_PORT_ERRNO_TEXT_HPP
#define RIDGELINE_PORT_ERRNO_TEXT_HPP

#include <string>

namespace ridgeline::port {

/// "what: strerror(err) (errno err)".
std::string errno_text(const std::string& what, int err);

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_ERRNO_TEXT_HPP
