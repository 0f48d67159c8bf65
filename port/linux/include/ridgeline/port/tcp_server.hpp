// ridgeline port layer: the Ethernet side. tcp_server listens on an IPv4 address, serves up to
// max_clients clients and broadcasts encoded frames to all of them through a bounded queue per
// client, so that a slow or vanished client never stalls acquisition; it decodes the bytes each
// client sends with one frame_receiver per client (frame_receiver.hpp, the receive model of every
// byte stream) and hands complete frames (commands) to a callback. tcp_client is the host side
// (the receiver tool, the tests).
//
// Threading: tcp_server is single-threaded and driven by the caller: broadcast()/send_to() only
// copy into queues (and write what the kernel takes at once), poll_once(timeout_ns) accepts,
// reads, writes and detects closed clients. Call poll_once(0) from the acquisition loop, or
// from a dedicated thread if every call on the server is serialised by the caller. The
// command callback runs inside poll_once().
#ifndef RIDGELINE_PORT_TCP_SERVER_HPP
#define RIDGELINE_PORT_TCP_SERVER_HPP

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "ridgeline/port/frame_receiver.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/unique_fd.hpp"
#include "ridgeline/proto/frame.hpp"
#include "ridgeline/proto/frame_decoder.hpp"

namespace ridgeline::port {

struct tcp_server_config {
  std::string host = "0.0.0.0";                 ///< IPv4 address to bind, dotted quad
  std::uint16_t port = 0;                       ///< 0: an ephemeral port; see bound_port()
  std::size_t max_clients = 4;                  ///< further clients are accepted and closed at once, counted
  std::size_t client_queue_bytes = 256 * 1024;  ///< transmit queue per client; whole frames that do not fit are dropped
  int socket_send_buffer_bytes = 0;             ///< SO_SNDBUF of client sockets; 0 keeps the kernel's default
  int listen_backlog = 8;
};

/// Identifies one connection: slot index in the low 16 bits, a generation above, so that an
/// id is never reused while the server lives.
using tcp_client_id = std::uint32_t;

struct tcp_client_stats {
  tcp_client_id id = 0;
  bool connected = false;
  std::uint64_t frames_queued = 0;   ///< whole frames accepted into this client's queue
  std::uint64_t frames_dropped = 0;  ///< frames this client lost because its queue was full
  std::uint64_t bytes_sent = 0;      ///< bytes the kernel took for this client
  std::size_t queued_bytes = 0;      ///< bytes waiting in the queue now
  proto::frame_decoder_counters rx;  ///< what this client sent
};

struct tcp_server_counters {
  std::uint64_t clients_accepted = 0;      ///< connections taken into a slot
  std::uint64_t clients_refused = 0;       ///< connections closed at once: all slots in use
  std::uint64_t clients_closed = 0;        ///< clients that closed their side (EOF), slot freed
  std::uint64_t clients_dropped = 0;       ///< clients that vanished (reset, EPIPE, error), slot freed
  std::uint64_t frames_broadcast = 0;      ///< broadcast() calls
  std::uint64_t client_frames_dropped = 0; ///< per-client drops summed over all clients
};

class tcp_server final : public polled_sink {
 public:
  /// Called from poll_once() with every verified frame a client sent. The view is valid during
  /// the call only. Reply with send_to(id, ...).
  using frame_callback = std::function<void(tcp_client_id id, const proto::frame_view& frame)>;

  tcp_server();
  ~tcp_server() override;

  /// Binds and listens (SO_REUSEADDR) and allocates all client queues. ok; invalid_argument
  /// (host not a dotted quad, max_clients 0 or > 1024, client_queue_bytes 0); out_of_order
  /// (already open); io_error (socket/bind/listen failed; last_error()).
  io::outcome open(const tcp_server_config& cfg);
  /// Closes every client and the listening socket. Safe when closed.
  void close() noexcept;
  bool is_open() const noexcept;
  /// The port actually bound (the ephemeral one when cfg.port was 0); 0 when closed.
  std::uint16_t bound_port() const noexcept;

  /// Set at setup; called from poll_once().
  void set_frame_callback(frame_callback cb) { on_frame_ = std::move(cb); }

  /// Queues one whole encoded frame for every connected client and writes what each socket takes
  /// at once (unless held: hold_writes); never waits. A client whose queue cannot take the frame
  /// loses it (counted for that client). Returns ok (queued for all, or no client), buffer_full (dropped for at least one),
  /// too_large (larger than a client queue: dropped for all), io_error (not open).
  status broadcast(const std::uint8_t* bytes, std::size_t size_bytes) noexcept;
  /// message_sink: the same as broadcast().
  status send_frame(const std::uint8_t* bytes, std::size_t size_bytes) noexcept override {
    return broadcast(bytes, size_bytes);
  }
  sink_counters counters() const noexcept override;
  /// Queues a frame for one client (a reply) and writes what the socket takes, held or not. ok,
  /// buffer_full, too_large, not_found (no such client now).
  status send_to(tcp_client_id id, const std::uint8_t* bytes, std::size_t size_bytes) noexcept;

  /// Waits up to timeout_ns for any socket event, then accepts new clients, reads and decodes
  /// client bytes (calling the callback), writes queued bytes, and drops closed or failed clients.
  /// ok (something happened), timeout (nothing within timeout_ns), io_error (not open, poll failed).
  status poll_once(std::int64_t timeout_ns) noexcept override;
  /// polled_sink: the connected clients' queued bytes (summed, and the fullest) and the frames
  /// their decoders rejected.
  link_queue_stats queue_stats() const noexcept override;
  /// polled_sink: while held, broadcast() queues without writing until a client's
  /// queue holds hold_batch_bytes (or lacks room for the frame); hold_writes(false) writes
  /// every client's queue at once. Loopback here: a send() of 5 KB costs about 8.5 us, one of
  /// 41 KB 10.5 us.
  void hold_writes(bool held) noexcept override;
  /// The queued bytes at which a held client's queue is written anyway.
  static constexpr std::size_t hold_batch_bytes = 64 * 1024;

  std::size_t client_count() const noexcept;
  /// Stats of the client in slot `index` (0 <= index < max_clients); connected = false when empty.
  tcp_client_stats client_stats_at(std::size_t index) const noexcept;
  /// Stats of a client by id; connected = false when it is gone.
  tcp_client_stats client_stats(tcp_client_id id) const noexcept;
  tcp_server_counters server_counters() const noexcept;
  /// Ids of the connected clients written to out[0, capacity); returns how many there are.
  std::size_t client_ids(tcp_client_id* out, std::size_t capacity) const noexcept;

  std::string_view last_error() const noexcept override { return error_; }

 private:
  struct impl;
  status fail(status s, std::string message) noexcept;
  std::unique_ptr<impl> impl_;
  frame_callback on_frame_;
  std::string error_;
};

/// The host side of a connection: connect with a timeout, blocking reads with a timeout.
class tcp_client final : public byte_source {
 public:
  tcp_client() = default;
  ~tcp_client() override;

  /// Connects to host:port (IPv4 dotted quad) within timeout_ns. receive_buffer_bytes > 0 sets
  /// SO_RCVBUF before connecting (small values make a slow reader fill up quickly in tests).
  /// ok; invalid_argument (bad host); timeout; io_error (refused, unreachable; last_error()).
  io::outcome connect(const std::string& host, std::uint16_t port, std::int64_t timeout_ns,
                 int receive_buffer_bytes = 0);
  void close() noexcept;
  bool is_open() const noexcept { return fd_.is_valid(); }
  int native_handle() const noexcept { return fd_.get(); }

  /// byte_source. ok / timeout / io_error; EOF or reset sets disconnected().
  status read(std::uint8_t* out, std::size_t capacity_bytes, std::int64_t timeout_ns,
              std::size_t& bytes_read) noexcept override;
  bool disconnected() const noexcept override { return disconnected_; }

  /// Writes all of bytes[0, size_bytes) within timeout_ns (MSG_NOSIGNAL). ok; timeout (part may
  /// have gone out); io_error (the server went away).
  status send_all(const std::uint8_t* bytes, std::size_t size_bytes, std::int64_t timeout_ns) noexcept;

  std::string_view last_error() const noexcept override { return error_; }

 private:
  status fail(status s, std::string message) noexcept;
  unique_fd fd_;
  bool disconnected_ = false;
  std::string error_;
};

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_TCP_SERVER_HPP
