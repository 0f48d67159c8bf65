// ridgeline-head: the links (links.hpp).
#include "links.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>

namespace ridgeline::head {

using port::monotonic_now_ns;

io::outcome links::open(const head_options& o, command_handler& commands) {
  commands_ = &commands;
  if (!o.tcp.empty()) {
    const std::size_t c = o.tcp.rfind(':');
    port::tcp_server_config tc;
    tc.host = o.tcp.substr(0, c);
    tc.port = static_cast<std::uint16_t>(std::strtoul(o.tcp.c_str() + c + 1, nullptr, 10));
    tc.max_clients = o.max_clients;
    tc.client_queue_bytes = static_cast<std::size_t>(o.queue_kb) * 1024u;
    auto server = std::make_unique<port::tcp_server>();
    port::tcp_server* srv = server.get();  // the reply goes to the client that sent the command
    server->set_frame_callback([this, srv](port::tcp_client_id id, const proto::frame_view& f) {
      if (f.type != proto::message_type::command) return;
      const std::size_t n = commands_->handle(f.payload, f.payload_bytes, reply_buf_, sizeof reply_buf_);
      if (n > 0) (void)srv->send_to(id, reply_buf_, n);
    });
    if (io::outcome r = server->open(tc); !r.ok()) return io::outcome::failure(r.code, "--tcp " + o.tcp + ": " + r.error);
    tcp_port_ = server->bound_port();
    tcp_ = std::move(server);
    fanout_.add(*tcp_);
  }
  if (!o.serial.empty()) {
    port::uart_config uc;
    uc.device_path = o.serial;
    uc.baud = o.baud;
    uc.tx_queue_bytes = static_cast<std::size_t>(o.queue_kb) * 1024u;
    auto u = std::make_unique<port::uart>();
    if (io::outcome r = u->open(uc); !r.ok()) return io::outcome::failure(r.code, "--serial " + o.serial + ": " + r.error);
    serial_in_ = u.get();
    serial_ = std::move(u);
    fanout_.add(*serial_, serial_in_);
    serial_rx_ = std::make_unique<port::framed_stream>(*serial_in_);
    // One delimiter first: ends whatever partial frame the receiver holds.
    const std::uint8_t zero = 0;
    (void)serial_->send_frame(&zero, 1);
  }
  return {};
}

void links::service(std::int64_t wait_ns) {
  const std::int64_t deadline = monotonic_now_ns() + std::max<std::int64_t>(wait_ns, 0);
  do {
    const std::int64_t rem = std::max<std::int64_t>(deadline - monotonic_now_ns(), 0);
    if (tcp_) (void)tcp_->poll_once(serial_ ? std::min<std::int64_t>(rem, 1000000) : rem);
    if (serial_) {
      if (!serial_in_->disconnected()) {
        (void)serial_rx_->poll_once(tcp_ ? 0 : rem, [&](const proto::frame_view& f) {
          if (f.type != proto::message_type::command) return;
          const std::size_t n = commands_->handle(f.payload, f.payload_bytes, reply_buf_, sizeof reply_buf_);
          if (n > 0) (void)serial_->send_frame(reply_buf_, n);
        });
      }
      if (!serial_in_->disconnected()) (void)serial_->poll_once(0);
      else if (!tcp_ && rem > 0) ::usleep(static_cast<useconds_t>(std::min<std::int64_t>(rem, 5000000) / 1000));
    }
    if (!tcp_ && !serial_ && rem > 0) ::usleep(static_cast<useconds_t>(rem / 1000));
  } while (monotonic_now_ns() < deadline);
}

link_stats links::stats() const noexcept {
  link_stats st;
  st.frames_rejected = serial_rx_ ? serial_rx_->counters().rejected() : 0;
  st.fullest_queue_bytes = serial_ ? serial_->queue_stats().fullest_queue_bytes : 0;
  if (tcp_) {
    const port::link_queue_stats q = tcp_->queue_stats();
    st.frames_rejected += static_cast<std::uint32_t>(q.frames_rejected);
    st.fullest_queue_bytes = std::max(st.fullest_queue_bytes, q.fullest_queue_bytes);
  }
  return st;
}

void links::flush_and_close(std::uint32_t timeout_ms) {
  // Whole frames only are queued; give the queues a bounded time to drain.
  const std::int64_t flush_end = monotonic_now_ns() + static_cast<std::int64_t>(timeout_ms) * 1000000;
  while (monotonic_now_ns() < flush_end) {
    std::size_t pending = 0;
    if (tcp_) {
      (void)tcp_->poll_once(2000000);
      pending += tcp_->queue_stats().pending_bytes;
    }
    if (serial_ && !serial_in_->disconnected()) {
      (void)serial_->poll_once(2000000);
      pending += serial_->queue_stats().pending_bytes;
    }
    if (pending == 0) break;
  }
  // Closing is the links' end: the server and the UART close when released.
  fanout_.clear();
  serial_rx_.reset();
  serial_in_ = nullptr;
  serial_.reset();
  tcp_.reset();
  tcp_port_ = 0;
}

}  // namespace ridgeline::head
