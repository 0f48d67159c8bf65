// The UART port over real pseudo-terminals: the uart class opens the slave, the test talks
// through the master.
#include "ridgeline/port/uart.hpp"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <string>

#include <doctest/doctest.h>

#include "stream_test_util.hpp"

namespace ridgeline_test_uart {

using ridgeline::status;
using ridgeline::port::uart;
using ridgeline::port::uart_config;
using namespace ridgeline_test_stream;

constexpr std::int64_t ms_ns = 1000000;
constexpr std::int64_t test_limit_ns = 5000 * ms_ns;  // no loop in these tests runs longer

/// A pty pair; the master is non-blocking and closed by the destructor.
struct pty_pair {
  int master_fd = -1;
  std::string slave_path;

  pty_pair() {
    master_fd = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (master_fd < 0) return;
    if (::grantpt(master_fd) != 0 || ::unlockpt(master_fd) != 0) {
      ::close(master_fd);
      master_fd = -1;
      return;
    }
    const char* name = ::ptsname(master_fd);
    if (name != nullptr) slave_path = name;
  }
  ~pty_pair() { close_master(); }
  void close_master() {
    if (master_fd >= 0) ::close(master_fd);
    master_fd = -1;
  }
  bool ok() const { return master_fd >= 0 && !slave_path.empty(); }

  /// Writes all bytes to the master within the test limit; false on timeout or error. While
  /// the pty is full, `on_full` runs (the test reads the uart side there).
  template <typename OnFull>
  bool write_all(const std::uint8_t* p, std::size_t n, OnFull on_full) const {
    const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
    std::size_t done = 0;
    while (done < n) {
      const ssize_t w = ::write(master_fd, p + done, n - done);
      if (w > 0) {
        done += static_cast<std::size_t>(w);
        continue;
      }
      if (w < 0 && errno != EAGAIN && errno != EINTR) return false;
      if (ridgeline::port::monotonic_now_ns() > deadline) return false;
      on_full();
      pollfd pf{master_fd, POLLOUT, 0};
      ::poll(&pf, 1, 1);
    }
    return true;
  }
  template <typename OnFull>
  bool write_all(const bytes& b, OnFull on_full) const { return write_all(b.data(), b.size(), on_full); }

  /// Reads what the master has now into r (non-blocking); returns the byte count.
  std::size_t read_some(checking_receiver& r) const {
    std::uint8_t buf[4096];
    std::size_t total = 0;
    for (;;) {
      const ssize_t n = ::read(master_fd, buf, sizeof buf);
      if (n <= 0) return total;
      r.feed(buf, static_cast<std::size_t>(n));
      total += static_cast<std::size_t>(n);
    }
  }
};

uart_config config_for(const pty_pair& p, std::uint32_t baud = 115200, std::size_t tx_queue_bytes = 256 * 1024) {
  uart_config c;
  c.device_path = p.slave_path;
  c.baud = baud;
  c.tx_queue_bytes = tx_queue_bytes;
  return c;
}

/// Moves the uart's transmit queue to the master until `want` frames arrived or the limit.
void drain_to_master(uart& u, const pty_pair& p, checking_receiver& r, std::size_t want) {
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  while (r.seqs.size() + r.decoder->counters().rejected() < want && ridgeline::port::monotonic_now_ns() < deadline) {
    (void)u.poll_once(ms_ns);
    p.read_some(r);
  }
}

/// Reads from the uart into r until `want` frames (good or bad) were seen or the limit.
void read_from_uart(uart& u, checking_receiver& r, std::size_t want, std::int64_t wait_ns = 100 * ms_ns) {
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  std::uint8_t buf[1024];
  while (r.seqs.size() + r.decoder->counters().rejected() < want && ridgeline::port::monotonic_now_ns() < deadline) {
    std::size_t n = 0;
    const status s = u.read(buf, sizeof buf, wait_ns, n);
    if (s == status::ok) r.feed(buf, n);
    else if (s != status::timeout || wait_ns == 0) break;  // wait_ns 0: only what is there now
  }
}

TEST_CASE("uart: opening a pty slave sets raw 8N1 at the configured baud rate") {
  pty_pair p;
  REQUIRE(p.ok());
  for (const std::uint32_t baud : {9600u, 115200u, 921600u}) {
    CAPTURE(baud);
    uart u;
    REQUIRE_MESSAGE(u.open(config_for(p, baud)) == status::ok, std::string(u.last_error()));
    termios t{};
    REQUIRE(::tcgetattr(u.native_handle(), &t) == 0);
    CHECK((t.c_lflag & (ICANON | ECHO | ECHONL | ISIG | IEXTEN)) == 0);
    CHECK((t.c_iflag & (ICRNL | INLCR | IGNCR | IXON | IXOFF | ISTRIP | BRKINT | PARMRK)) == 0);
    CHECK((t.c_oflag & OPOST) == 0);
    CHECK((t.c_cflag & CSIZE) == CS8);
    CHECK((t.c_cflag & (PARENB | CSTOPB | CRTSCTS)) == 0);
    CHECK((t.c_cflag & (CREAD | CLOCAL)) == (CREAD | CLOCAL));
    CHECK(t.c_cc[VMIN] == 0);
    CHECK(t.c_cc[VTIME] == 0);
    const speed_t want = baud == 9600 ? B9600 : baud == 115200 ? B115200 : B921600;
    CHECK(::cfgetospeed(&t) == want);
    CHECK(::cfgetispeed(&t) == want);
    CHECK((::fcntl(u.native_handle(), F_GETFL) & O_NONBLOCK) != 0);
  }
}

TEST_CASE("uart: hardware flow control is an option") {
  pty_pair p;
  REQUIRE(p.ok());
  uart_config c = config_for(p);
  c.hardware_flow_control = true;
  uart u;
  REQUIRE_MESSAGE(u.open(c) == status::ok, std::string(u.last_error()));
  termios t{};
  REQUIRE(::tcgetattr(u.native_handle(), &t) == 0);
  CHECK((t.c_cflag & CRTSCTS) != 0);
}

TEST_CASE("uart: bad configurations are refused with a clear message") {
  pty_pair p;
  REQUIRE(p.ok());
  uart u;
  CHECK(u.open(config_for(p, 123456)) == status::unsupported);
  CHECK(std::string(u.last_error()).find("123456 baud is not a standard rate") != std::string::npos);
  CHECK(std::string(u.last_error()).find("115200") != std::string::npos);  // the list of valid rates
  CHECK_FALSE(u.is_open());
  CHECK_FALSE(ridgeline::port::is_standard_baud(0));
  CHECK(ridgeline::port::is_standard_baud(115200));

  CHECK(u.open(config_for(p, 115200, 0)) == status::invalid_argument);
  uart_config missing;
  missing.device_path = "/dev/ridgeline-no-such-tty";
  CHECK(u.open(missing) == status::io_error);
  CHECK(std::string(u.last_error()).find("No such file or directory") != std::string::npos);
  uart_config not_tty;
  not_tty.device_path = "/dev/null";
  CHECK(u.open(not_tty) == status::io_error);
  CHECK(std::string(u.last_error()).find("not a terminal") != std::string::npos);

  REQUIRE(u.open(config_for(p)) == status::ok);
  CHECK(u.open(config_for(p)) == status::out_of_order);
}

TEST_CASE("uart: 1000 frames to the host arrive once, in order, bit-identical") {
  pty_pair p;
  REQUIRE(p.ok());
  uart u;
  REQUIRE_MESSAGE(u.open(config_for(p)) == status::ok, std::string(u.last_error()));
  checking_receiver r;
  constexpr std::uint32_t frames = 1000;
  std::size_t not_ok = 0;
  for (std::uint32_t seq = 0; seq < frames; ++seq) {
    const bytes f = make_frame(seq);
    if (u.send_frame(f.data(), f.size()) != status::ok) ++not_ok;
    p.read_some(r);
  }
  drain_to_master(u, p, r, frames);
  CHECK(not_ok == 0);
  CHECK(r.is_run(0, frames));
  CHECK(r.mismatched == 0);
  CHECK(r.decoder->counters().rejected() == 0);
  CHECK(u.counters().frames_queued == frames);
  CHECK(u.counters().frames_dropped == 0);
  CHECK(u.tx_pending_bytes() == 0);
}

TEST_CASE("uart: 1000 frames from the host arrive once, in order, bit-identical") {
  pty_pair p;
  REQUIRE(p.ok());
  uart u;
  REQUIRE_MESSAGE(u.open(config_for(p)) == status::ok, std::string(u.last_error()));
  checking_receiver r;
  constexpr std::uint32_t frames = 1000;
  // The pty holds a few kB: whenever it is full, the test reads the uart side.
  for (std::uint32_t seq = 0; seq < frames; ++seq) {
    REQUIRE(p.write_all(make_frame(seq), [&] { read_from_uart(u, r, frames, 0); }));
  }
  read_from_uart(u, r, frames);
  CHECK(r.is_run(0, frames));
  CHECK(r.mismatched == 0);
  CHECK(r.decoder->counters().rejected() == 0);
  CHECK(u.uart_stats().bytes_read > 0);
}

TEST_CASE("uart: corrupted bytes are counted as bad frames and the stream recovers at the next frame") {
  pty_pair p;
  REQUIRE(p.ok());
  uart u;
  REQUIRE_MESSAGE(u.open(config_for(p)) == status::ok, std::string(u.last_error()));
  checking_receiver r;
  constexpr std::uint32_t frames = 300;
  std::vector<std::uint32_t> expected;
  std::size_t corrupted = 0;
  std::size_t garbage_runs = 0;
  auto service = [&] { read_from_uart(u, r, frames + 100, 0); };
  for (std::uint32_t seq = 0; seq < frames; ++seq) {
    bytes f = make_frame(seq);
    if (seq % 10 == 3) {
      // Flip one byte inside the frame (never the delimiter): the CRC, COBS or length check fails.
      const std::size_t at = 1 + (seq * 13u) % (f.size() - 2);
      f[at] = static_cast<std::uint8_t>(f[at] ^ 0x5Au);
      if (f[at] == 0) f[at] = 0x01;  // keep it one bad frame (a 0x00 would make two)
      ++corrupted;
    } else {
      expected.push_back(seq);
    }
    if (seq % 25 == 7) {
      // Line noise between frames, ended by a 0x00: one more rejected "frame".
      const std::uint8_t noise[] = {0x13, 0x37, 0xFF, 0x42, 0x00};
      REQUIRE(p.write_all(noise, sizeof noise, service));
      ++garbage_runs;
    }
    REQUIRE(p.write_all(f, service));
  }
  read_from_uart(u, r, expected.size() + corrupted + garbage_runs);
  CHECK(corrupted == 30);
  CHECK(garbage_runs == 12);
  CHECK(r.seqs == expected);  // every intact frame, once, in order: recovery at the next frame
  CHECK(r.mismatched == 0);
  CHECK(r.decoder->counters().frames_ok == frames - corrupted);
  CHECK(r.decoder->counters().rejected() == corrupted + garbage_runs);
}

TEST_CASE("uart: closing the master is reported as a disconnect") {
  pty_pair p;
  REQUIRE(p.ok());
  uart u;
  REQUIRE_MESSAGE(u.open(config_for(p)) == status::ok, std::string(u.last_error()));
  std::uint8_t buf[64];
  std::size_t n = 0;
  CHECK(u.read(buf, sizeof buf, 20 * ms_ns, n) == status::timeout);
  CHECK_FALSE(u.disconnected());
  p.close_master();
  const std::int64_t t0 = ridgeline::port::monotonic_now_ns();
  const status s = u.read(buf, sizeof buf, 2000 * ms_ns, n);
  CHECK(s == status::io_error);
  CHECK(u.disconnected());
  CHECK(ridgeline::port::monotonic_now_ns() - t0 < 1900 * ms_ns);  // reported, not timed out
  CHECK(std::string(u.last_error()).find("disconnected") != std::string::npos);
  const bytes f = make_frame(1);
  CHECK(u.send_frame(f.data(), f.size()) == status::io_error);
  CHECK(u.counters().frames_dropped == 1);
}

TEST_CASE("uart: a receiver that does not read fills the bounded queue; frames are dropped and counted, never blocking") {
  pty_pair p;
  REQUIRE(p.ok());
  uart u;
  constexpr std::size_t queue_bytes = 16 * 1024;
  REQUIRE_MESSAGE(u.open(config_for(p, 115200, queue_bytes)) == status::ok, std::string(u.last_error()));
  constexpr std::uint32_t frames = 2000;  // about 1.5 MB, far more than the pty and the queue hold
  std::size_t ok = 0;
  std::size_t full = 0;
  std::size_t other = 0;
  for (std::uint32_t seq = 0; seq < frames; ++seq) {
    const bytes f = make_frame(seq, 1400);
    const status s = u.send_frame(f.data(), f.size());
    if (s == status::ok) ++ok;
    else if (s == status::buffer_full) ++full;
    else ++other;
    CHECK(u.tx_pending_bytes() <= queue_bytes);
  }
  CHECK(other == 0);
  CHECK(full > 0);
  CHECK(ok + full == frames);
  CHECK(u.counters().frames_queued == ok);
  CHECK(u.counters().frames_dropped == full);
  MESSAGE("queued " << ok << " frames, dropped " << full);

  const bytes too_big(queue_bytes + 1, 0x11);
  CHECK(u.send_frame(too_big.data(), too_big.size()) == status::too_large);

  // Now the host reads: it gets exactly the queued frames, whole and in order.
  checking_receiver r;
  r.max_extra_bytes = 1400;
  drain_to_master(u, p, r, ok);
  CHECK(r.seqs.size() == ok);
  CHECK(r.strictly_increasing());
  CHECK(r.mismatched == 0);
  CHECK(r.decoder->counters().rejected() == 0);
  CHECK(u.tx_pending_bytes() == 0);
}

}  // namespace ridgeline_test_uart
