// ridgeline-head: the web page (--http HOST:PORT). libmicrohttpd serves, on its own thread, the
// page built into the firmware (firmware/linux/web: index.html, app.js, style.css, turned into
// byte arrays at build time; no CDN, no network) and JSON read from the web_store's snapshots:
//
//   GET  /api/profile   the latest profile: x_mm, z_mm (null where the line had no point)
//   GET  /api/scan      the last scan: map geometry, its height range, the regions' results
//   GET  /api/scan/map  its cells, little-endian int32 um, row-major (INT32_MIN: no data)
//   GET  /api/health    the head's counters and the last health message
//   GET  /api/settings  running, exposure, thresholds, trigger, and the command limits
//   POST /api/command   {"command": "start" | "stop" | "read_version"} or
//                       {"command": "set_exposure", "exposure_us": N} or
//                       {"command": "set_thresholds", "gradient_threshold_dn": K, ...}:
//                       encoded as a protocol command payload and run by the head's thread
//                       through the same handler as the TCP and serial links (web_store)
//
// Every error is a JSON {"error": sentence} with a 4xx status (404 unknown path, 405 method,
// 400 bad JSON or a value outside its type, 413 body too large, 422 / 409 refused by the head)
// or 503 when the head did not take the command within 2 s. Built without libmicrohttpd
// (RIDGELINE_HEAD_WEB=OFF), open() fails with a sentence saying so.
#ifndef RIDGELINE_HEAD_WEB_SERVER_HPP
#define RIDGELINE_HEAD_WEB_SERVER_HPP

#include <cstdint>
#include <memory>
#include <string>

#include "ridgeline/io/outcome.hpp"
#include "web_store.hpp"

namespace ridgeline::head {

/// True when this head was built with the web page.
bool web_page_built() noexcept;

class web_server {
 public:
  web_server();
  ~web_server();
  web_server(const web_server&) = delete;
  web_server& operator=(const web_server&) = delete;

  /// Listens on host_port ("A.B.C.D:PORT", PORT 0: ephemeral) and serves from `store` (which
  /// outlives the server) until close(). io::outcome: success or the error.
  io::outcome open(const std::string& host_port, web_store& store);
  /// The bound port (0 when not open).
  std::uint16_t port() const noexcept { return port_; }
  /// Stops the thread (requests in flight end first).
  void close() noexcept;

  struct impl;

 private:
  std::unique_ptr<impl> impl_;
  std::uint16_t port_ = 0;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_WEB_SERVER_HPP
