#include "ridgeline/port/uart.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

#include "byte_ring.hpp"
#include "ridgeline/port/errno_text.hpp"
#include "to_outcome.hpp"

namespace ridgeline::port {

namespace {

struct baud_entry {
  std::uint32_t baud;
  speed_t code;
};

// The rates termios can name. Anything else would need BOTHER/termios2, which is left out on
// purpose: a non-standard rate is more often a typo than a wish.
constexpr baud_entry baud_table[] = {
    {50, B50},         {75, B75},         {110, B110},       {134, B134},       {150, B150},
    {200, B200},       {300, B300},       {600, B600},       {1200, B1200},     {1800, B1800},
    {2400, B2400},     {4800, B4800},     {9600, B9600},     {19200, B19200},   {38400, B38400},
    {57600, B57600},   {115200, B115200}, {230400, B230400},
#ifdef B460800
    {460800, B460800},
#endif
#ifdef B500000
    {500000, B500000},
#endif
#ifdef B576000
    {576000, B576000},
#endif
#ifdef B921600
    {921600, B921600},
#endif
#ifdef B1000000
    {1000000, B1000000},
#endif
#ifdef B1152000
    {1152000, B1152000},
#endif
#ifdef B1500000
    {1500000, B1500000},
#endif
#ifdef B2000000
    {2000000, B2000000},
#endif
#ifdef B2500000
    {2500000, B2500000},
#endif
#ifdef B3000000
    {3000000, B3000000},
#endif
#ifdef B3500000
    {3500000, B3500000},
#endif
#ifdef B4000000
    {4000000, B4000000},
#endif
};

bool find_baud(std::uint32_t baud, speed_t& code) noexcept {
  for (const baud_entry& e : baud_table)
    if (e.baud == baud) {
      code = e.code;
      return true;
    }
  return false;
}

int poll_timeout_ms(std::int64_t timeout_ns) noexcept {
  if (timeout_ns < 0) return -1;
  // Round up so that a short positive timeout still waits.
  const std::int64_t ms = (timeout_ns + 999999) / 1000000;
  return ms > 0x7FFFFFFF ? 0x7FFFFFFF : static_cast<int>(ms);
}

}  // namespace

bool is_standard_baud(std::uint32_t baud) noexcept {
  speed_t code{};
  return find_baud(baud, code);
}

struct uart::impl {
  detail::byte_ring tx;
};

uart::uart() = default;
uart::~uart() { close(); }

status uart::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

status uart::fail_errno(const char* what, int err) noexcept {
  return fail(status::io_error, errno_text(std::string(what) + " " + path_, err));
}

io::outcome uart::open(const uart_config& cfg) {
  if (fd_) return detail::to_outcome(fail(status::out_of_order, "uart " + path_ + " is already open"), error_);
  if (cfg.device_path.empty()) return detail::to_outcome(fail(status::invalid_argument, "uart: empty device path"), error_);
  if (cfg.tx_queue_bytes == 0)
    return detail::to_outcome(fail(status::invalid_argument, "uart " + cfg.device_path + ": tx_queue_bytes must be > 0"), error_);
  speed_t speed{};
  if (!find_baud(cfg.baud, speed)) {
    std::string list;
    for (const baud_entry& e : baud_table) list += (list.empty() ? "" : ", ") + std::to_string(e.baud);
    return detail::to_outcome(fail(status::unsupported, "uart " + cfg.device_path + ": " + std::to_string(cfg.baud) +
                                         " baud is not a standard rate; use one of " + list), error_);
  }
  path_ = cfg.device_path;
  disconnected_ = false;
  unique_fd owner(::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!owner) return detail::to_outcome(fail_errno("open", errno), error_);
  const int fd = owner.get();
  if (!::isatty(fd)) return detail::to_outcome(fail_errno("isatty (not a terminal)", errno), error_);
  termios t{};
  if (::tcgetattr(fd, &t) != 0) return detail::to_outcome(fail_errno("tcgetattr", errno), error_);
  // What cfmakeraw() does, spelled out so that every bit is visible, plus 8N1 and the options.
  t.c_iflag &= ~static_cast<tcflag_t>(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON |
                                      IXOFF | IXANY | INPCK);
  t.c_oflag &= ~static_cast<tcflag_t>(OPOST);
  t.c_lflag &= ~static_cast<tcflag_t>(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
  t.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  t.c_cflag |= CS8 | CREAD | CLOCAL;
  if (cfg.hardware_flow_control) t.c_cflag |= CRTSCTS;
  t.c_cc[VMIN] = 0;  // reads never wait in the driver: poll() does the waiting
  t.c_cc[VTIME] = 0;
  if (::cfsetispeed(&t, speed) != 0 || ::cfsetospeed(&t, speed) != 0) return detail::to_outcome(fail_errno("cfsetspeed", errno), error_);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) return detail::to_outcome(fail_errno("tcsetattr", errno), error_);
  // tcsetattr succeeds when any one change took; read back and check the essentials.
  termios check{};
  if (::tcgetattr(fd, &check) != 0 || (check.c_lflag & (ICANON | ECHO)) != 0 ||
      (check.c_cflag & CSIZE) != CS8 || ::cfgetospeed(&check) != speed) {
    return detail::to_outcome(fail(status::io_error, "uart " + path_ + ": the driver did not accept raw 8N1 at " +
                                      std::to_string(cfg.baud) + " baud"), error_);
  }
  ::tcflush(fd, TCIOFLUSH);
  if (!impl_) impl_ = std::make_unique<impl>();
  impl_->tx.reset(cfg.tx_queue_bytes);
  fd_ = std::move(owner);
  error_.clear();
  return io::outcome::success();
}

void uart::close() noexcept {
  fd_.reset();
  if (impl_) impl_->tx.clear();
}

std::size_t uart::tx_pending_bytes() const noexcept { return impl_ ? impl_->tx.size_bytes() : 0; }

status uart::drain() noexcept {
  detail::byte_ring& q = impl_->tx;
  while (!q.empty()) {
    const ssize_t n = ::write(fd_.get(), q.front(), q.front_bytes());
    if (n > 0) {
      q.pop(static_cast<std::size_t>(n));
      counters_.bytes_written += static_cast<std::uint64_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return status::timeout;
    const int err = n < 0 ? errno : EIO;
    if (err == EIO || err == ENXIO || err == ENODEV || err == EPIPE) {
      disconnected_ = true;
      q.clear();
      return fail(status::io_error, errno_text("write " + path_ + " (disconnected)", err));
    }
    return fail_errno("write", err);
  }
  return status::ok;
}

status uart::send_frame(const std::uint8_t* bytes, std::size_t size_bytes) noexcept {
  if (!fd_ || disconnected_) {
    ++counters_.tx.frames_dropped;
    return fail(status::io_error, !fd_ ? "uart: not open" : "uart " + path_ + ": disconnected");
  }
  detail::byte_ring& q = impl_->tx;
  if (size_bytes > q.capacity_bytes()) {
    ++counters_.tx.frames_dropped;
    return fail(status::too_large, "uart " + path_ + ": frame of " + std::to_string(size_bytes) +
                                       " bytes exceeds the transmit queue of " +
                                       std::to_string(q.capacity_bytes()) + " bytes");
  }
  // Make room first, so that a frame is only refused when the kernel is full too.
  if (!q.empty()) {
    const status s = drain();
    if (s == status::io_error) {
      ++counters_.tx.frames_dropped;
      return s;
    }
  }
  std::size_t done = 0;
  if (q.empty()) {
    // Fast path: straight into the kernel; the queue (which has room for the whole frame) takes
    // whatever the kernel does not.
    while (done < size_bytes) {
      const ssize_t n = ::write(fd_.get(), bytes + done, size_bytes - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
        counters_.bytes_written += static_cast<std::uint64_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
      const int err = n < 0 ? errno : EIO;
      if (done == 0) {
        ++counters_.tx.frames_dropped;
        if (err == EIO || err == ENXIO || err == ENODEV || err == EPIPE) disconnected_ = true;
        return fail(status::io_error, errno_text("write " + path_ + (disconnected_ ? " (disconnected)" : ""), err));
      }
      break;  // a part went out; queue the rest, the next drain reports the error
    }
  } else if (q.free_bytes() < size_bytes) {
    ++counters_.tx.frames_dropped;
    return status::buffer_full;  // not an error worth a message per frame: counted
  }
  q.push_all(bytes + done, size_bytes - done);  // fits: checked above
  ++counters_.tx.frames_queued;
  counters_.tx.bytes_queued += size_bytes;
  return status::ok;
}

status uart::poll_once(std::int64_t timeout_ns) noexcept {
  if (!fd_) return fail(status::io_error, "uart: not open");
  if (disconnected_) return fail(status::io_error, "uart " + path_ + ": disconnected");
  status s = drain();
  if (s != status::timeout) return s;
  pollfd p{fd_.get(), POLLOUT, 0};
  const int r = ::poll(&p, 1, poll_timeout_ms(timeout_ns));
  if (r < 0) return errno == EINTR ? status::timeout : fail_errno("poll", errno);
  if (r == 0) return status::timeout;
  if ((p.revents & (POLLHUP | POLLERR)) != 0 && (p.revents & POLLOUT) == 0) {
    disconnected_ = true;
    impl_->tx.clear();
    return fail(status::io_error, "uart " + path_ + ": hangup (disconnected)");
  }
  s = drain();
  return s;
}

status uart::read(std::uint8_t* out, std::size_t capacity_bytes, std::int64_t timeout_ns,
                  std::size_t& bytes_read) noexcept {
  bytes_read = 0;
  if (!fd_) return fail(status::io_error, "uart: not open");
  if (disconnected_) return fail(status::io_error, "uart " + path_ + ": disconnected");
  if (capacity_bytes == 0) return status::invalid_argument;
  const std::int64_t deadline_ns = timeout_ns < 0 ? -1 : monotonic_now_ns() + timeout_ns;
  bool hangup = false;  // poll said POLLHUP/POLLERR: no data now means the other end is gone
  for (;;) {
    const ssize_t n = ::read(fd_.get(), out, capacity_bytes);
    if (n > 0) {
      bytes_read = static_cast<std::size_t>(n);
      counters_.bytes_read += static_cast<std::uint64_t>(n);
      return status::ok;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      const int err = errno;
      if (err == EIO || err == ENXIO || err == ENODEV) {
        disconnected_ = true;
        impl_->tx.clear();
        return fail(status::io_error, errno_text("read " + path_ + " (disconnected)", err));
      }
      return fail_errno("read", err);
    }
    // n == 0 (VMIN = 0: no data) or EAGAIN: wait, moving queued transmit bytes meanwhile.
    if (hangup) {
      disconnected_ = true;
      impl_->tx.clear();
      return fail(status::io_error, "uart " + path_ + ": hangup (disconnected)");
    }
    std::int64_t left_ns = -1;
    if (deadline_ns >= 0) {
      left_ns = deadline_ns - monotonic_now_ns();
      if (left_ns <= 0) return status::timeout;
    }
    if (!impl_->tx.empty() && drain() == status::io_error) return status::io_error;
    pollfd p{fd_.get(), static_cast<short>(POLLIN | (impl_->tx.empty() ? 0 : POLLOUT)), 0};
    const int r = ::poll(&p, 1, poll_timeout_ms(left_ns));
    if (r < 0) {
      if (errno == EINTR) continue;
      return fail_errno("poll", errno);
    }
    if (r == 0) return status::timeout;
    if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) hangup = true;  // read once more, then report
  }
}

}  // namespace ridgeline::port
