// ridgeline-head: the links (links.hpp).
#include "links.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>

namespace ridgeline::head {

using port::monotonic_now_ns;

io::outcome links::open(const head_options& o, command_handler& commands) {
  commands_ = &commands;
  max_clients_ = o.max_clients;
  if (!o.tcp.empty()) {
    const std::size_t c = o.tcp.rfind(':');
    port::tcp_server_config tc;
    tc.host = o.tcp.substr(0, c);
    tc.port = static_cast<std::uint16_t>(std::strtoul(o.tcp.c_str() + c + 1, nullptr, 10));
    tc.max_clients = o.max_clients;
    tc.client_queue_bytes = static_cast<std::size_t>(o.queue_kb) * 1024u;
    tcp_ = std::make_unique<port::tcp_server>();
    tcp_->set_frame_callback([this](port::tcp_client_id id, const proto::frame_view& f) {
      if (f.type != proto::message_type::command) return;
      const std::size_t n = commands_->handle(f.payload, f.payload_bytes, reply_buf_, sizeof reply_buf_);
      if (n > 0) (void)tcp_->send_to(id, reply_buf_, n);
    });
    if (io::outcome r = tcp_->open(tc); !r.ok()) return io::outcome::failure(r.code, "--tcp " + o.tcp + ": " + r.error);
    fanout_.add(*tcp_);
  }
  if (!o.serial.empty()) {
    port::uart_config uc;
    uc.device_path = o.serial;
    uc.baud = o.baud;
    uc.tx_queue_bytes = static_cast<std::size_t>(o.queue_kb) * 1024u;
    serial_ = std::make_unique<port::uart>();
    if (io::outcome r = serial_->open(uc); !r.ok()) return io::outcome::failure(r.code, "--serial " + o.serial + ": " + r.error);
    fanout_.add(*serial_, serial_.get());
    serial_rx_ = std::make_unique<port::framed_stream>(*serial_);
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
      if (!serial_->disconnected()) {
        (void)serial_rx_->poll_once(tcp_ ? 0 : rem, [&](const proto::frame_view& f) {
          if (f.type != proto::message_type::command) return;
          const std::size_t n = commands_->handle(f.payload, f.payload_bytes, reply_buf_, sizeof reply_buf_);
          if (n > 0) (void)serial_->send_frame(reply_buf_, n);
        });
      }
      if (!serial_->disconnected()) (void)serial_->poll_once(0);
      else if (!tcp_ && rem > 0) ::usleep(static_cast<useconds_t>(std::min<std::int64_t>(rem, 5000000) / 1000));
    }
    if (!tcp_ && !serial_ && rem > 0) ::usleep(static_cast<useconds_t>(rem / 1000));
  } while (monotonic_now_ns() < deadline);
}

link_stats links::stats() const noexcept {
  link_stats st;
  st.frames_rejected = serial_rx_ ? serial_rx_->counters().rejected() : 0;
  st.fullest_queue_bytes = serial_ ? serial_->tx_pending_bytes() : 0;
  if (tcp_) {
    for (std::size_t i = 0; i < max_clients_; ++i) {
      const port::tcp_client_stats c = tcp_->client_stats_at(i);
      if (!c.connected) continue;
      st.frames_rejected += c.rx.rejected();
      st.fullest_queue_bytes = std::max(st.fullest_queue_bytes, c.queued_bytes);
    }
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
      for (std::size_t i = 0; i < max_clients_; ++i) pending += tcp_->client_stats_at(i).queued_bytes;
    }
    if (serial_ && !serial_->disconnected()) {
      (void)serial_->poll_once(2000000);
      pending += serial_->tx_pending_bytes();
    }
    if (pending == 0) break;
  }
  if (tcp_) tcp_->close();
  if (serial_) serial_->close();
}

}  // namespace ridgeline::head
