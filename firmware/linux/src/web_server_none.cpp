// ridgeline-head built without the web page (RIDGELINE_HEAD_WEB=OFF, no libmicrohttpd): --http
// is refused with a sentence saying so (web_server.hpp).
#include "web_server.hpp"

namespace ridgeline::head {

struct web_server::impl {};

bool web_page_built() noexcept { return false; }

web_server::web_server() = default;
web_server::~web_server() = default;

io::outcome web_server::open(const std::string& host_port, web_store& /*store*/) {
  return io::outcome::failure(status::unsupported,
                              "--http " + host_port +
                                  ": this ridgeline-head was built without the web page (RIDGELINE_HEAD_WEB=OFF: "
                                  "libmicrohttpd-dev, scripts/setup-deps)");
}

void web_server::close() noexcept {}

}  // namespace ridgeline::head
