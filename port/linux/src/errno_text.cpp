#include "ridgeline/port/errno_text.hpp"

#include <cstring>

namespace ridgeline::port {

std::string errno_text(const std::string& what, int err) {
  char buf[256];
  // The GNU strerror_r returns the message (possibly not in buf); the XSI one fills buf.
#if defined(__GLIBC__) && defined(_GNU_SOURCE)
  const char* msg = strerror_r(err, buf, sizeof buf);
#else
  const char* msg = strerror_r(err, buf, sizeof buf) == 0 ? buf : "unknown error";
#endif
  return what + ": " + msg + " (errno " + std::to_string(err) + ")";
}

}  // namespace ridgeline::port
