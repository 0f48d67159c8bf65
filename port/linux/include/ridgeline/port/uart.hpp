// ridgeline port layer: a serial port (or a pseudo-terminal slave) in raw mode, 8N1, as a
// message_sink for encoded frames and a byte_source for command bytes.
//
// Threading: single-threaded and driven by the caller. send_frame() writes what the kernel takes
// at once and queues the rest of the frame; poll_once() (and read(), while it waits) moves more of
// the queue into the kernel. Call poll_once(0) from the acquisition loop, or read() with a
// timeout from a loop that waits for commands. Nothing here blocks: the fd is O_NONBLOCK.
#ifndef RIDGELINE_PORT_UART_HPP
#define RIDGELINE_PORT_UART_HPP

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "ridgeline/io/outcome.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/unique_fd.hpp"

namespace ridgeline::port {

struct uart_config {
  std::string device_path;              ///< "/dev/ttyS1", "/dev/ttyUSB0", a pty slave "/dev/pts/3"
  std::uint32_t baud = 115200;          ///< a standard rate (is_standard_baud()); others: unsupported
  bool hardware_flow_control = false;   ///< RTS/CTS; off by default (no flow control)
  std::size_t tx_queue_bytes = 64 * 1024;  ///< transmit queue bound; frames that do not fit are dropped
};

/// True for the rates termios names (50 ... 4000000 baud, as far as this libc defines them).
bool is_standard_baud(std::uint32_t baud) noexcept;

/// Counters of a uart beyond sink_counters.
struct uart_counters {
  sink_counters tx;                  ///< frames queued/dropped, bytes queued
  std::uint64_t bytes_written = 0;   ///< bytes the kernel accepted
  std::uint64_t bytes_read = 0;      ///< bytes read()
};

class uart final : public polled_sink, public byte_source {
 public:
  uart();
  ~uart() override;

  /// Opens cfg.device_path (O_RDWR | O_NOCTTY | O_NONBLOCK), checks it is a terminal, sets raw
  /// mode (no input/output processing, no echo, no signals, 8 data bits, no parity, one stop bit,
  /// receiver on, modem lines ignored, VMIN = VTIME = 0 because reads are poll-based), the baud
  /// rate and optional RTS/CTS, and flushes both directions; allocates the transmit queue.
  /// Returns ok; unsupported for a baud rate that is not standard (nothing opened);
  /// invalid_argument for an empty path or tx_queue_bytes = 0; out_of_order when already open;
  /// io_error when the OS refused (last_error() has the errno text).
  io::outcome open(const uart_config& cfg);
  /// Closes the fd (queued bytes are discarded). Safe to call when closed.
  void close() noexcept;
  bool is_open() const noexcept { return fd_.is_valid(); }
  /// The fd, for tcgetattr and poll integration; -1 when closed.
  int native_handle() const noexcept { return fd_.get(); }

  // message_sink. send_frame: ok / buffer_full / too_large / io_error (not open or disconnected).
  status send_frame(const std::uint8_t* bytes, std::size_t size_bytes) noexcept override;
  sink_counters counters() const noexcept override { return counters_.tx; }
  uart_counters uart_stats() const noexcept { return counters_; }
  /// Bytes queued in user space and not yet taken by the kernel.
  std::size_t tx_pending_bytes() const noexcept;

  /// Moves queued bytes into the kernel, waiting up to timeout_ns for room if the queue is not
  /// empty. ok (queue empty now), timeout (bytes still queued), io_error (disconnected or failed).
  status poll_once(std::int64_t timeout_ns) noexcept override;
  /// polled_sink: tx_pending_bytes() (one queue); it decodes nothing itself (frames_rejected 0:
  /// a port::framed_stream over it counts its rejects).
  link_queue_stats queue_stats() const noexcept override {
    link_queue_stats q;
    q.pending_bytes = q.fullest_queue_bytes = tx_pending_bytes();
    return q;
  }

  // byte_source. read: ok / timeout / io_error; EIO or POLLHUP (the other end of a pty closed,
  // a USB adapter unplugged) sets disconnected().
  status read(std::uint8_t* out, std::size_t capacity_bytes, std::int64_t timeout_ns,
              std::size_t& bytes_read) noexcept override;
  bool disconnected() const noexcept override { return disconnected_; }

  std::string_view last_error() const noexcept override { return error_; }

 private:
  struct impl;
  status fail(status s, std::string message) noexcept;
  status fail_errno(const char* what, int err) noexcept;
  status drain() noexcept;

  unique_fd fd_;
  bool disconnected_ = false;
  std::string path_;
  std::string error_;
  uart_counters counters_;
  std::unique_ptr<impl> impl_;
};

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_UART_HPP
