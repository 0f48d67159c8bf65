// ridgeline port layer: the small interfaces the head firmware runs against. Each has a Linux
// implementation (V4L2, GPIO, UART, TCP) and a simulator implementation, so the same head code
// runs on real devices and in tests. Virtual dispatch is fine here; the core stays templates.
//
// Common rules for every interface in this header:
//   * Every interface derives virtually from port_object, so one class may implement several
//     (a UART is a message_sink and a byte_source) and still have one last_error().
//   * No exceptions. A call that can fail returns a ridgeline::status; the documentation of each
//     call lists the values it returns. After a failure, last_error() returns a human-readable
//     sentence (with the errno text where the OS failed) until the next failing call.
//   * Timeouts are in nanoseconds: timeout_ns < 0 waits without limit, 0 only polls, > 0 waits
//     at most that long. A wait that ends without the event returns status::timeout.
//   * Timestamps are CLOCK_MONOTONIC in nanoseconds (monotonic_now_ns()), so frames, trigger
//     edges and messages from different devices can be compared.
//   * Nothing allocates per frame, edge or message after setup (start()/open()).
//   * Objects are not copyable; one thread uses one object unless the implementation says more.
#ifndef RIDGELINE_PORT_INTERFACES_HPP
#define RIDGELINE_PORT_INTERFACES_HPP

#include <time.h>

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline::port {

/// CLOCK_MONOTONIC now, in nanoseconds. The time base of every timestamp_ns in the port layer.
inline std::int64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + static_cast<std::int64_t>(ts.tv_nsec);
}

/// What every port object shares: no copies, a virtual destructor, the text of the last failure.
class port_object {
 public:
  port_object() = default;
  port_object(const port_object&) = delete;
  port_object& operator=(const port_object&) = delete;
  virtual ~port_object() = default;

  /// A sentence describing the last failure ("open /dev/ttyS1: No such file or directory
  /// (errno 2)"); empty when nothing failed yet. Valid until the next call on this object.
  virtual std::string_view last_error() const noexcept = 0;
};

// ---------------------------------------------------------------------------------------------
// Image acquisition
// ---------------------------------------------------------------------------------------------

/// What a frame_source reports with each image.
struct frame_info {
  std::uint64_t sequence = 0;        ///< frame counter of the source, +1 per captured frame (gaps = drops)
  std::int64_t timestamp_ns = 0;     ///< CLOCK_MONOTONIC time of the start of exposure (or the best estimate: v4l2_capture.hpp)
  std::uint32_t dropped_before = 0;  ///< frames the source lost between the previous delivered frame and this one
  std::uint32_t exposure_us = 0;     ///< exposure time of this frame in microseconds (0 when unknown)
};

/// A camera (V4L2 capture device, simulator...) delivering grey images of Pixel (std::uint8_t
/// for GREY, std::uint16_t for Y10/Y12/Y16 with the value in the low bits; image_view's
/// bit_depth says how many bits). The image memory belongs to the source.
template <typename Pixel>
class frame_source : public virtual port_object {
 public:
  using pixel_type = Pixel;

  /// Starts streaming. ok; io_error when the device refused (last_error() says why);
  /// out_of_order when already started.
  virtual status start() noexcept = 0;
  /// Stops streaming and gives all buffers back; views handed out before become invalid.
  /// Calling it when stopped does nothing. ok or io_error.
  virtual status stop() noexcept = 0;

  /// Waits up to timeout_ns for the next image. On ok, `info` and `image` describe it; the
  /// image stays valid until the next call of next_frame() or stop() (the source then reuses
  /// its buffer), so process or copy it before asking for the next one. Returns:
  ///   ok           - a frame; `info` and `image` are set
  ///   timeout      - no frame within timeout_ns; outputs unchanged
  ///   out_of_order - not started; outputs unchanged
  ///   bad_format   - the driver delivered a buffer that does not match the negotiated format
  ///                  (too short...); it was dropped and counted in the next dropped_before
  ///   io_error     - the device failed or vanished (last_error() says why)
  virtual status next_frame(std::int64_t timeout_ns, frame_info& info, image_view<Pixel>& image) noexcept = 0;
};

using frame_source8 = frame_source<std::uint8_t>;
using frame_source16 = frame_source<std::uint16_t>;

// ---------------------------------------------------------------------------------------------
// Trigger and encoder input, output lines
// ---------------------------------------------------------------------------------------------

enum class edge : std::uint8_t {
  rising = 0,
  falling = 1,
};

/// One edge seen on a trigger input.
struct trigger_event {
  std::int64_t timestamp_ns = 0;    ///< CLOCK_MONOTONIC time of the edge (kernel timestamp where available)
  edge kind = edge::rising;         ///< which edge
  std::uint64_t sequence = 0;       ///< edges seen on this input since start, this one included
  std::uint32_t missed_before = 0;  ///< edges the kernel or driver lost before this one (queue overflow)
};

/// An external trigger (a GPIO line with edge detection) and, optionally, an encoder position.
class trigger_input : public virtual port_object {
 public:
  /// Waits up to timeout_ns for the next configured edge. ok (event set), timeout (event
  /// unchanged), io_error (last_error() says why).
  virtual status wait_edge(std::int64_t timeout_ns, trigger_event& event) noexcept = 0;

  /// Reads the encoder position in counts (signed, wraps as the implementation documents) and
  /// the CLOCK_MONOTONIC time of the reading. ok; unsupported when this input has no encoder
  /// (the default); io_error.
  virtual status read_position(std::int64_t& position_counts, std::int64_t& timestamp_ns) noexcept {
    (void)position_counts;
    (void)timestamp_ns;
    return status::unsupported;
  }
};

/// One digital output: laser enable, illumination, a status light. "on" is the logical state;
/// the implementation handles active-low wiring.
class output_line : public virtual port_object {
 public:
  /// Drives the line. ok or io_error.
  virtual status set(bool on) noexcept = 0;
  /// Reads back the driven state. ok (on set) or io_error (on unchanged).
  virtual status get(bool& on) noexcept = 0;
};

// ---------------------------------------------------------------------------------------------
// Byte streams (UART, TCP): whole encoded frames out, bytes in
// ---------------------------------------------------------------------------------------------

/// Counters of a message_sink since construction. Each wraps modulo 2^64.
struct sink_counters {
  std::uint64_t frames_queued = 0;   ///< frames accepted whole into the transmit queue
  std::uint64_t frames_dropped = 0;  ///< frames refused (queue full, too large, link down)
  std::uint64_t bytes_queued = 0;    ///< bytes of the accepted frames
};

/// Where the head sends encoded frames (proto::encode_*: COBS bytes and the 0x00 delimiter).
/// send_frame() never blocks: a frame is copied whole into a bounded transmit queue or dropped
/// whole and counted, so a slow or absent receiver never stalls acquisition and never gets half
/// a frame. The queue drains in the background (a service thread or poll_once(), see the
/// implementation).
class message_sink : public virtual port_object {
 public:
  /// Queues bytes[0, size_bytes) as one frame. Returns:
  ///   ok          - queued whole (for a multi-client sink: for every connected client, or there
  ///                 is no client)
  ///   buffer_full - dropped and counted: the queue (of at least one client) had no room
  ///   too_large   - dropped and counted: larger than the queue can ever hold
  ///   io_error    - dropped and counted: the link is down (disconnected, not open)
  virtual status send_frame(const std::uint8_t* bytes, std::size_t size_bytes) noexcept = 0;
  virtual sink_counters counters() const noexcept = 0;
};

/// What a link's transmit queue holds now, and what its own receive side refused: the figures
/// a head reports in its health message.
struct link_queue_stats {
  std::size_t pending_bytes = 0;        ///< queued, not yet taken by the kernel (every client's summed)
  std::size_t fullest_queue_bytes = 0;  ///< the fullest single queue (of a multi-client link: its fullest client's)
  std::uint64_t frames_rejected = 0;    ///< received frames the link's own decoders rejected (0: it decodes none)
};

/// A message_sink its caller drives (no service thread: the TCP server, the UART). poll_once()
/// moves queued bytes into the kernel and does the link's other work (a server accepts, reads
/// and decodes its clients); the implementation documents its returns (ok, timeout, io_error).
class polled_sink : public message_sink {
 public:
  virtual status poll_once(std::int64_t timeout_ns) noexcept = 0;
  virtual link_queue_stats queue_stats() const noexcept = 0;
  /// While held, send_frame() only queues (no write to the kernel) until the queued bytes reach
  /// the link's batch size; releasing writes what is queued. A producer with more frames
  /// waiting holds, so that its frames leave in a few large writes instead of one per frame
  /// (a write's cost hardly depends on its size). poll_once() still writes. The default (a link
  /// without batching) ignores it.
  virtual void hold_writes(bool held) noexcept { (void)held; }
};

/// The same interface under the name the issue uses for the serial side.
using byte_sink = message_sink;

/// Where the head reads command bytes from (feed them to a proto::frame_decoder).
class byte_source : public virtual port_object {
 public:
  /// Waits up to timeout_ns until at least one byte is available, then reads up to
  /// capacity_bytes into out without waiting further; bytes_read is set to the count. Returns
  /// ok (bytes_read >= 1), timeout (bytes_read = 0), or io_error (bytes_read = 0; when the peer
  /// hung up, disconnected() becomes true and stays true).
  virtual status read(std::uint8_t* out, std::size_t capacity_bytes, std::int64_t timeout_ns,
                      std::size_t& bytes_read) noexcept = 0;
  /// True once the other end went away (tty hangup/EIO, socket EOF or reset).
  virtual bool disconnected() const noexcept = 0;
};

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_INTERFACES_HPP
