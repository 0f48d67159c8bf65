#include "ridgeline/port/tcp_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <utility>
#include <vector>

#include "byte_ring.hpp"
#include "ridgeline/port/errno_text.hpp"
#include "to_outcome.hpp"

namespace ridgeline::port {

namespace {

constexpr std::size_t max_client_slots = 1024;
constexpr std::size_t rx_chunk_bytes = 4096;

int poll_timeout_ms(std::int64_t timeout_ns) noexcept {
  if (timeout_ns < 0) return -1;
  const std::int64_t ms = (timeout_ns + 999999) / 1000000;
  return ms > 0x7FFFFFFF ? 0x7FFFFFFF : static_cast<int>(ms);
}

bool parse_ipv4(const std::string& host, in_addr& out) noexcept {
  return ::inet_pton(AF_INET, host.c_str(), &out) == 1;
}

}  // namespace

struct tcp_server::impl {
  struct slot {
    unique_fd fd;
    tcp_client_id id = 0;
    detail::byte_ring queue;
    frame_receiver rx;
    std::uint64_t frames_queued = 0;
    std::uint64_t frames_dropped = 0;
    std::uint64_t bytes_sent = 0;
  };

  tcp_server_config cfg;
  unique_fd listen_fd;
  std::uint16_t port = 0;
  std::vector<slot> slots;
  std::vector<pollfd> pfds;         // [0] is the listening socket, then one per connected client
  std::vector<std::size_t> pfd_slot;  // slot index of pfds[i] (i >= 1)
  std::uint32_t generation = 0;
  tcp_server_counters counters;
  sink_counters sink;
  bool held = false;  // hold_writes
  std::uint8_t rx_buf[rx_chunk_bytes] = {};

  std::size_t slot_of(tcp_client_id id) const noexcept {
    const std::size_t i = id & 0xFFFFu;
    return i < slots.size() && slots[i].fd && slots[i].id == id ? i : slots.size();
  }

  void drop(slot& s, bool vanished) noexcept {
    if (!s.fd) return;
    s.fd.reset();
    s.queue.clear();
    s.rx.reset();
    if (vanished) ++counters.clients_dropped;
    else ++counters.clients_closed;
  }

  // Writes queued bytes until the kernel is full. False when the client vanished (dropped).
  bool flush(slot& s) noexcept {
    while (!s.queue.empty()) {
      const ssize_t n = ::send(s.fd.get(), s.queue.front(), s.queue.front_bytes(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) {
        s.queue.pop(static_cast<std::size_t>(n));
        s.bytes_sent += static_cast<std::uint64_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
      drop(s, true);
      return false;
    }
    return true;
  }

  // Queues one frame for one client: ok, buffer_full (dropped, counted) or not_found.
  // Held (hold_writes): written only once the queue holds hold_batch_bytes, or to make room.
  // Otherwise the frame goes behind what is queued and all of it is written: one send() per
  // frame, not one for the queue and one for the frame.
  status enqueue(slot& s, const std::uint8_t* bytes, std::size_t size_bytes, bool may_hold = true) noexcept {
    if (s.queue.free_bytes() < size_bytes && !flush(s)) return status::not_found;
    if (s.queue.free_bytes() < size_bytes) {
      ++s.frames_dropped;
      ++counters.client_frames_dropped;
      return status::buffer_full;
    }
    s.queue.push_all(bytes, size_bytes);
    ++s.frames_queued;
    if (held && may_hold && s.queue.size_bytes() < tcp_server::hold_batch_bytes) return status::ok;
    if (!flush(s)) return status::not_found;
    return status::ok;
  }

  void accept_all() noexcept {
    for (;;) {
      unique_fd fd(::accept4(listen_fd.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
      if (!fd) return;  // EAGAIN (done) or a transient accept error: try again next poll
      std::size_t free_slot = slots.size();
      for (std::size_t i = 0; i < slots.size(); ++i)
        if (!slots[i].fd) {
          free_slot = i;
          break;
        }
      if (free_slot == slots.size()) {
        ++counters.clients_refused;
        continue;  // fd closes here
      }
      const int one = 1;
      ::setsockopt(fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      if (cfg.socket_send_buffer_bytes > 0)
        ::setsockopt(fd.get(), SOL_SOCKET, SO_SNDBUF, &cfg.socket_send_buffer_bytes,
                     sizeof cfg.socket_send_buffer_bytes);
      slot& s = slots[free_slot];
      s.fd = std::move(fd);
      generation = generation >= 0xFFFFu ? 1 : generation + 1;
      s.id = (static_cast<tcp_client_id>(generation) << 16) | static_cast<tcp_client_id>(free_slot);
      s.queue.clear();
      s.rx.restart();
      s.frames_queued = s.frames_dropped = s.bytes_sent = 0;
      ++counters.clients_accepted;
    }
  }
};

tcp_server::tcp_server() : impl_(std::make_unique<impl>()) {}
tcp_server::~tcp_server() { close(); }

status tcp_server::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

io::outcome tcp_server::open(const tcp_server_config& cfg) {
  impl& m = *impl_;
  if (m.listen_fd) return detail::to_outcome(fail(status::out_of_order, "tcp_server: already open"), error_);
  in_addr addr{};
  if (!parse_ipv4(cfg.host, addr))
    return detail::to_outcome(fail(status::invalid_argument, "tcp_server: '" + cfg.host + "' is not an IPv4 dotted-quad address"), error_);
  if (cfg.max_clients == 0 || cfg.max_clients > max_client_slots)
    return detail::to_outcome(fail(status::invalid_argument, "tcp_server: max_clients must be 1..1024, not " + std::to_string(cfg.max_clients)), error_);
  if (cfg.client_queue_bytes == 0) return detail::to_outcome(fail(status::invalid_argument, "tcp_server: client_queue_bytes must be > 0"), error_);

  unique_fd fd(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!fd) return detail::to_outcome(fail(status::io_error, errno_text("tcp_server: socket", errno)), error_);
  const int one = 1;
  ::setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(cfg.port);
  sa.sin_addr = addr;
  const std::string where = cfg.host + ":" + std::to_string(cfg.port);
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0) {
    const int err = errno;  // before the message is built
    return detail::to_outcome(fail(status::io_error, errno_text("tcp_server: bind " + where, err)), error_);
  }
  if (::listen(fd.get(), cfg.listen_backlog > 0 ? cfg.listen_backlog : 8) != 0) {
    const int err = errno;  // before the message is built
    return detail::to_outcome(fail(status::io_error, errno_text("tcp_server: listen " + where, err)), error_);
  }
  socklen_t len = sizeof sa;
  if (::getsockname(fd.get(), reinterpret_cast<sockaddr*>(&sa), &len) != 0) {
    const int err = errno;  // before the message is built
    return detail::to_outcome(fail(status::io_error, errno_text("tcp_server: getsockname " + where, err)), error_);
  }
  m.cfg = cfg;
  m.listen_fd = std::move(fd);
  m.port = ntohs(sa.sin_port);
  m.slots = std::vector<impl::slot>(cfg.max_clients);
  for (impl::slot& s : m.slots) s.queue.reset(cfg.client_queue_bytes);
  m.pfds.assign(cfg.max_clients + 1, pollfd{});
  m.pfd_slot.assign(cfg.max_clients + 1, 0);
  m.counters = tcp_server_counters{};
  m.sink = sink_counters{};
  error_.clear();
  return io::outcome::success();
}

void tcp_server::close() noexcept {
  impl& m = *impl_;
  for (impl::slot& s : m.slots) {
    s.fd.reset();
    s.queue.clear();
  }
  m.listen_fd.reset();
  m.port = 0;
}

bool tcp_server::is_open() const noexcept { return impl_->listen_fd.is_valid(); }
std::uint16_t tcp_server::bound_port() const noexcept { return impl_->port; }

status tcp_server::broadcast(const std::uint8_t* bytes, std::size_t size_bytes) noexcept {
  impl& m = *impl_;
  if (!m.listen_fd) {
    ++m.sink.frames_dropped;
    return fail(status::io_error, "tcp_server: not open");
  }
  ++m.counters.frames_broadcast;
  if (size_bytes > m.cfg.client_queue_bytes) {
    ++m.sink.frames_dropped;
    for (impl::slot& s : m.slots)
      if (s.fd) {
        ++s.frames_dropped;
        ++m.counters.client_frames_dropped;
      }
    return fail(status::too_large, "tcp_server: frame of " + std::to_string(size_bytes) +
                                       " bytes exceeds the client queue of " +
                                       std::to_string(m.cfg.client_queue_bytes) + " bytes");
  }
  bool any_dropped = false;
  for (impl::slot& s : m.slots)
    if (s.fd && m.enqueue(s, bytes, size_bytes) == status::buffer_full) any_dropped = true;
  if (any_dropped) {
    ++m.sink.frames_dropped;
    return status::buffer_full;
  }
  ++m.sink.frames_queued;
  m.sink.bytes_queued += size_bytes;
  return status::ok;
}

sink_counters tcp_server::counters() const noexcept { return impl_->sink; }

status tcp_server::send_to(tcp_client_id id, const std::uint8_t* bytes, std::size_t size_bytes) noexcept {
  impl& m = *impl_;
  const std::size_t i = m.slot_of(id);
  if (i == m.slots.size()) return status::not_found;
  impl::slot& s = m.slots[i];
  if (size_bytes > s.queue.capacity_bytes()) {
    ++s.frames_dropped;
    ++m.counters.client_frames_dropped;
    return status::too_large;
  }
  return m.enqueue(s, bytes, size_bytes, /*may_hold=*/false);  // a reply is never held
}

void tcp_server::hold_writes(bool held) noexcept {
  impl& m = *impl_;
  const bool release = m.held && !held;
  m.held = held;
  if (!release) return;
  for (impl::slot& s : m.slots)
    if (s.fd && !s.queue.empty()) (void)m.flush(s);
}

status tcp_server::poll_once(std::int64_t timeout_ns) noexcept {
  impl& m = *impl_;
  if (!m.listen_fd) return fail(status::io_error, "tcp_server: not open");
  std::size_t n = 0;
  m.pfds[n++] = pollfd{m.listen_fd.get(), POLLIN, 0};
  for (std::size_t i = 0; i < m.slots.size(); ++i) {
    const impl::slot& s = m.slots[i];
    if (!s.fd) continue;
    m.pfd_slot[n] = i;
    m.pfds[n++] = pollfd{s.fd.get(), static_cast<short>(POLLIN | (s.queue.empty() ? 0 : POLLOUT)), 0};
  }
  const int r = ::poll(m.pfds.data(), static_cast<nfds_t>(n), poll_timeout_ms(timeout_ns));
  if (r < 0) return errno == EINTR ? status::timeout : fail(status::io_error, errno_text("tcp_server: poll", errno));
  if (r == 0) return status::timeout;

  for (std::size_t k = 1; k < n; ++k) {
    const short ev = m.pfds[k].revents;
    if (ev == 0) continue;
    impl::slot& s = m.slots[m.pfd_slot[k]];
    if (s.fd.get() != m.pfds[k].fd) continue;  // dropped meanwhile (by a callback)
    if ((ev & (POLLIN | POLLHUP | POLLERR)) != 0) {
      // Read what there is; EOF or an error ends the client. POLLHUP alone still lets recv
      // report the last bytes and then EOF.
      for (;;) {
        const ssize_t got = ::recv(s.fd.get(), m.rx_buf, sizeof m.rx_buf, MSG_DONTWAIT);
        if (got > 0) {
          const tcp_client_id id = s.id;
          (void)s.rx.feed(m.rx_buf, static_cast<std::size_t>(got), [&](const proto::frame_view& f) {
            if (on_frame_) on_frame_(id, f);
          });
          if (!s.fd) break;
          continue;
        }
        if (got < 0 && errno == EINTR) continue;
        if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
        m.drop(s, /*vanished=*/got < 0);  // EOF: the client closed; an error: it vanished (reset...)
        break;
      }
      if (!s.fd) continue;
    }
    if ((ev & POLLOUT) != 0) m.flush(s);
  }
  if ((m.pfds[0].revents & POLLIN) != 0) m.accept_all();
  return status::ok;
}

std::size_t tcp_server::client_count() const noexcept {
  std::size_t n = 0;
  for (const impl::slot& s : impl_->slots) n += s.fd ? 1 : 0;
  return n;
}

namespace {
tcp_client_stats stats_of(bool connected, tcp_client_id id, std::uint64_t q,
                          std::uint64_t d, std::uint64_t b, std::size_t pending,
                          const proto::frame_decoder_counters& rx) noexcept {
  tcp_client_stats st;
  st.id = id;
  st.connected = connected;
  st.frames_queued = q;
  st.frames_dropped = d;
  st.bytes_sent = b;
  st.queued_bytes = pending;
  st.rx = rx;
  return st;
}
}  // namespace

tcp_client_stats tcp_server::client_stats_at(std::size_t index) const noexcept {
  if (index >= impl_->slots.size()) return tcp_client_stats{};
  const impl::slot& s = impl_->slots[index];
  return stats_of(s.fd.is_valid(), s.id, s.frames_queued, s.frames_dropped, s.bytes_sent,
                  s.queue.size_bytes(), s.rx.counters());
}

tcp_client_stats tcp_server::client_stats(tcp_client_id id) const noexcept {
  const std::size_t i = id & 0xFFFFu;
  if (i >= impl_->slots.size() || impl_->slots[i].id != id) return tcp_client_stats{};
  return client_stats_at(i);
}

link_queue_stats tcp_server::queue_stats() const noexcept {
  link_queue_stats q;
  for (std::size_t i = 0; i < impl_->slots.size(); ++i) {
    const tcp_client_stats c = client_stats_at(i);
    if (!c.connected) continue;
    q.pending_bytes += c.queued_bytes;
    q.fullest_queue_bytes = std::max(q.fullest_queue_bytes, c.queued_bytes);
    q.frames_rejected += c.rx.rejected();
  }
  return q;
}

tcp_server_counters tcp_server::server_counters() const noexcept { return impl_->counters; }

std::size_t tcp_server::client_ids(tcp_client_id* out, std::size_t capacity) const noexcept {
  std::size_t n = 0;
  for (const impl::slot& s : impl_->slots)
    if (s.fd) {
      if (n < capacity) out[n] = s.id;
      ++n;
    }
  return n;
}

// ---------------------------------------------------------------------------------------------

tcp_client::~tcp_client() { close(); }

status tcp_client::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

void tcp_client::close() noexcept { fd_.reset(); }

io::outcome tcp_client::connect(const std::string& host, std::uint16_t port, std::int64_t timeout_ns,
                           int receive_buffer_bytes) {
  close();
  disconnected_ = false;
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(port);
  if (!parse_ipv4(host, sa.sin_addr))
    return detail::to_outcome(fail(status::invalid_argument, "tcp_client: '" + host + "' is not an IPv4 dotted-quad address"), error_);
  const std::string where = host + ":" + std::to_string(port);
  unique_fd fd(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!fd) return detail::to_outcome(fail(status::io_error, errno_text("tcp_client: socket", errno)), error_);
  if (receive_buffer_bytes > 0)
    ::setsockopt(fd.get(), SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes);
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0) {
    if (errno != EINPROGRESS) {
      const int err = errno;
      return detail::to_outcome(fail(status::io_error, errno_text("tcp_client: connect " + where, err)), error_);
    }
    pollfd p{fd.get(), POLLOUT, 0};
    int r = 0;
    do r = ::poll(&p, 1, poll_timeout_ms(timeout_ns));
    while (r < 0 && errno == EINTR);
    if (r == 0) return detail::to_outcome(fail(status::timeout, "tcp_client: connect " + where + ": no answer within the timeout"), error_);
    int err = 0;
    socklen_t len = sizeof err;
    if (r < 0) err = errno;
    else if (::getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &err, &len) != 0) err = errno;
    if (err != 0) return detail::to_outcome(fail(status::io_error, errno_text("tcp_client: connect " + where, err)), error_);
  }
  const int one = 1;
  ::setsockopt(fd.get(), IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  fd_ = std::move(fd);
  error_.clear();
  return io::outcome::success();
}

status tcp_client::read(std::uint8_t* out, std::size_t capacity_bytes, std::int64_t timeout_ns,
                        std::size_t& bytes_read) noexcept {
  bytes_read = 0;
  if (!fd_) return fail(status::io_error, "tcp_client: not connected");
  if (disconnected_) return fail(status::io_error, "tcp_client: disconnected");
  if (capacity_bytes == 0) return status::invalid_argument;
  const std::int64_t deadline_ns = timeout_ns < 0 ? -1 : monotonic_now_ns() + timeout_ns;
  for (;;) {
    const ssize_t n = ::recv(fd_.get(), out, capacity_bytes, MSG_DONTWAIT);
    if (n > 0) {
      bytes_read = static_cast<std::size_t>(n);
      return status::ok;
    }
    if (n == 0) {
      disconnected_ = true;
      return fail(status::io_error, "tcp_client: the server closed the connection (disconnected)");
    }
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) {
      const int err = errno;
      disconnected_ = true;
      return fail(status::io_error, errno_text("tcp_client: recv (disconnected)", err));
    }
    std::int64_t left_ns = -1;
    if (deadline_ns >= 0) {
      left_ns = deadline_ns - monotonic_now_ns();
      if (left_ns <= 0) return status::timeout;
    }
    pollfd p{fd_.get(), POLLIN, 0};
    const int r = ::poll(&p, 1, poll_timeout_ms(left_ns));
    if (r < 0 && errno != EINTR) return fail(status::io_error, errno_text("tcp_client: poll", errno));
    if (r == 0) return status::timeout;
  }
}

status tcp_client::send_all(const std::uint8_t* bytes, std::size_t size_bytes, std::int64_t timeout_ns) noexcept {
  if (!fd_) return fail(status::io_error, "tcp_client: not connected");
  const std::int64_t deadline_ns = timeout_ns < 0 ? -1 : monotonic_now_ns() + timeout_ns;
  std::size_t done = 0;
  while (done < size_bytes) {
    const ssize_t n = ::send(fd_.get(), bytes + done, size_bytes - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      const int err = errno;
      disconnected_ = true;
      return fail(status::io_error, errno_text("tcp_client: send (disconnected)", err));
    }
    std::int64_t left_ns = -1;
    if (deadline_ns >= 0) {
      left_ns = deadline_ns - monotonic_now_ns();
      if (left_ns <= 0) return fail(status::timeout, "tcp_client: send: timeout");
    }
    pollfd p{fd_.get(), POLLOUT, 0};
    const int r = ::poll(&p, 1, poll_timeout_ms(left_ns));
    if (r < 0 && errno != EINTR) return fail(status::io_error, errno_text("tcp_client: poll", errno));
    if (r == 0) return fail(status::timeout, "tcp_client: send: timeout");
  }
  return status::ok;
}

}  // namespace ridgeline::port
