// ridgeline-head: the links. The TCP server (port::tcp_server: every client, whole frames
// queued per client) and the serial line (port::uart and its command decoding), opened from the
// options and then held as the port interfaces (port::polled_sink, the UART's byte_source) (every byte stream decoded by the port layer's receive model, port::frame_receiver),
// fanned out behind one port::message_sink for the session and the health messages;
// commands from either go to one command_handler and each reply back to the client that sent
// it. Single-threaded: service() drives both for a bounded time.
#ifndef RIDGELINE_HEAD_LINKS_HPP
#define RIDGELINE_HEAD_LINKS_HPP

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "ridgeline/head/head.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/port/uart.hpp"
#include "ridgeline/port/frame_receiver.hpp"

namespace ridgeline::head {

/// Every link of the head at once (the TCP clients, the serial line): each frame goes to all.
class fanout_sink final : public port::message_sink {
 public:
  /// A link; `rx`, when given, is the same link's receive side: while it is disconnected the
  /// link is skipped (a serial line that hung up: no frame, no error text made per frame).
  void add(port::message_sink& s, const port::byte_source* rx = nullptr) noexcept {
    if (count_ < 2) {
      sinks_[count_] = &s;
      rx_[count_++] = rx;
    }
  }
  /// Forgets every link (they are being closed).
  void clear() noexcept { count_ = 0; }
  /// ok when every link queued the frame, else the last failure (each link counts its own).
  status send_frame(const std::uint8_t* bytes, std::size_t size_bytes) noexcept override {
    status r = status::ok;
    for (std::size_t i = 0; i < count_; ++i) {
      if (rx_[i] != nullptr && rx_[i]->disconnected()) continue;
      const status st = sinks_[i]->send_frame(bytes, size_bytes);
      if (st != status::ok) r = st;
    }
    if (r == status::ok) {
      ++counters_.frames_queued;
      counters_.bytes_queued += size_bytes;
    } else {
      ++counters_.frames_dropped;
    }
    return r;
  }
  port::sink_counters counters() const noexcept override { return counters_; }
  std::string_view last_error() const noexcept override { return {}; }

 private:
  port::message_sink* sinks_[2] = {};
  const port::byte_source* rx_[2] = {};
  std::size_t count_ = 0;
  port::sink_counters counters_{};
};

/// Where the links hand a command payload: the reply frame's size in reply[0, capacity), 0
/// for none.
class command_handler {
 public:
  virtual std::size_t handle(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply,
                             std::size_t capacity) = 0;

 protected:
  ~command_handler() = default;
};

/// The sinks' state the health message reports.
struct link_stats {
  std::uint32_t frames_rejected = 0;  ///< frames the head's decoders dropped, every client and the serial line
  std::size_t fullest_queue_bytes = 0;
};

class links {
 public:
  /// Opens --tcp and --serial (either, both or none). io::outcome: success or the error.
  io::outcome open(const head_options& o, command_handler& commands);
  /// Every link, as one sink.
  port::message_sink& sink() noexcept { return fanout_; }
  /// Polls the links (reads commands, answers, drains queues) for wait_ns (0: once).
  void service(std::int64_t wait_ns);
  /// port::polled_sink::hold_writes on every link: the processing thread holds while more
  /// frames wait behind the one it processes, so that a backlog's profiles leave in a few large
  /// writes, and releases (everything queued is written) when it has caught up.
  void hold_writes(bool held) noexcept {
    if (tcp_) tcp_->hold_writes(held);
    if (serial_) serial_->hold_writes(held);
  }
  link_stats stats() const noexcept;
  /// Gives the queues up to timeout_ms to drain, then closes everything.
  void flush_and_close(std::uint32_t timeout_ms);
  std::uint16_t tcp_port() const noexcept { return tcp_port_; }

 private:
  // Built as port::tcp_server and port::uart in open(), held as the port interfaces after.
  command_handler* commands_ = nullptr;
  fanout_sink fanout_;
  std::unique_ptr<port::polled_sink> tcp_;
  std::uint16_t tcp_port_ = 0;
  std::unique_ptr<port::polled_sink> serial_;        // owns the UART
  port::byte_source* serial_in_ = nullptr;          // the same UART's receive side
  std::unique_ptr<port::framed_stream> serial_rx_;  // the UART's receive model
  std::uint8_t reply_buf_[512] = {};
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_LINKS_HPP
