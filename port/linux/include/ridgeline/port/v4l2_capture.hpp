// ridgeline port layer: a V4L2 capture device (/dev/videoN) as a frame_source.
//
// MMAP streaming with the buffer count the driver grants, ppoll with a timeout, DQBUF/QBUF with
// no allocation per frame, GREY (std::uint8_t) and Y10/Y12/Y16 (std::uint16_t, value in the low
// bits), exposure through V4L2_CID_EXPOSURE_ABSOLUTE or V4L2_CID_EXPOSURE, CLOCK_MONOTONIC
// timestamps of the start of exposure (a driver's end-of-frame stamp, V4L2_BUF_FLAG_TSTAMP_SRC_EOF
// or none said, moved back by the frame interval when the driver reports one: the earliest a
// free-running camera's frame can have started), dropped frames counted from gaps in the
// driver's sequence numbers, clean
// stop()/start() cycles. Linux headers only (linux/videodev2.h), no libv4l.
//
// The pure parts (format arithmetic, sequence accounting) are in this header and need no device;
// tests/port/v4l2_logic_test.cpp checks them. The device part is tested against the kernel's
// vivid driver in a QEMU VM (tests/port/vm/, scripts/vm-test).
//
// Threading: one thread per object. Buffers are allocated by the driver at start() and mapped
// once; next_frame() only dequeues and re-queues.
#ifndef RIDGELINE_PORT_V4L2_CAPTURE_HPP
#define RIDGELINE_PORT_V4L2_CAPTURE_HPP

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/unique_fd.hpp"

namespace ridgeline::port {

/// The grey formats ridgeline captures.
enum class v4l2_pixel_format : std::uint8_t {
  grey = 0,  ///< V4L2_PIX_FMT_GREY: 8 bits, one byte per pixel
  y10 = 1,   ///< V4L2_PIX_FMT_Y10: 10 bits in the low bits of a little-endian 16-bit word
  y12 = 2,   ///< V4L2_PIX_FMT_Y12: 12 bits, as Y10
  y16 = 3,   ///< V4L2_PIX_FMT_Y16: 16 bits, little-endian word
};

/// The V4L2 fourcc code of a format (the value of V4L2_PIX_FMT_GREY etc.).
constexpr std::uint32_t v4l2_fourcc_of(v4l2_pixel_format f) noexcept {
  auto code = [](char a, char b, char c, char d) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(a)) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(b)) << 8) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(c)) << 16) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(d)) << 24);
  };
  switch (f) {
    case v4l2_pixel_format::grey: return code('G', 'R', 'E', 'Y');
    case v4l2_pixel_format::y10: return code('Y', '1', '0', ' ');
    case v4l2_pixel_format::y12: return code('Y', '1', '2', ' ');
    case v4l2_pixel_format::y16: return code('Y', '1', '6', ' ');
  }
  return 0;
}

/// Significant bits per pixel: 8, 10, 12 or 16.
constexpr int v4l2_bit_depth_of(v4l2_pixel_format f) noexcept {
  switch (f) {
    case v4l2_pixel_format::grey: return 8;
    case v4l2_pixel_format::y10: return 10;
    case v4l2_pixel_format::y12: return 12;
    case v4l2_pixel_format::y16: return 16;
  }
  return 0;
}

/// Bytes of one pixel in memory: 1 for GREY, 2 for Y10/Y12/Y16.
constexpr int v4l2_bytes_per_pixel_of(v4l2_pixel_format f) noexcept {
  return f == v4l2_pixel_format::grey ? 1 : 2;
}

/// "GREY", "Y10", "Y12", "Y16".
constexpr const char* to_string(v4l2_pixel_format f) noexcept {
  switch (f) {
    case v4l2_pixel_format::grey: return "GREY";
    case v4l2_pixel_format::y10: return "Y10";
    case v4l2_pixel_format::y12: return "Y12";
    case v4l2_pixel_format::y16: return "Y16";
  }
  return "?";
}

/// The pixel type a format is read as.
template <typename Pixel>
constexpr bool v4l2_format_fits(v4l2_pixel_format f) noexcept {
  return static_cast<int>(sizeof(Pixel)) == v4l2_bytes_per_pixel_of(f);
}

/// What the driver agreed to in VIDIOC_S_FMT.
struct v4l2_negotiated_format {
  v4l2_pixel_format format = v4l2_pixel_format::grey;
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::int32_t bytes_per_line = 0;   ///< row pitch in bytes (>= width_px * bytes per pixel)
  std::int32_t size_image_bytes = 0; ///< bytes of one whole image (>= bytes_per_line * height_px)
  std::int64_t frame_interval_ns = 0; ///< nominal time between frames (VIDIOC_G_PARM); 0 when unknown
};

/// Checks what a driver returned from S_FMT against what was asked: ok when the fourcc, width
/// and height are the requested ones and bytesperline / sizeimage can hold the image with whole
/// pixels per row; unsupported when the driver chose another fourcc or size (the device cannot
/// do what was asked); bad_format when the pitch or image size are inconsistent.
constexpr status v4l2_check_format(v4l2_pixel_format wanted, std::int32_t wanted_width_px,
                                   std::int32_t wanted_height_px, std::uint32_t got_fourcc,
                                   std::uint32_t got_width_px, std::uint32_t got_height_px,
                                   std::uint32_t got_bytes_per_line,
                                   std::uint32_t got_size_image) noexcept {
  if (got_fourcc != v4l2_fourcc_of(wanted)) return status::unsupported;
  if (got_width_px != static_cast<std::uint32_t>(wanted_width_px) ||
      got_height_px != static_cast<std::uint32_t>(wanted_height_px))
    return status::unsupported;
  const std::uint64_t bpp = static_cast<std::uint64_t>(v4l2_bytes_per_pixel_of(wanted));
  const std::uint64_t row_min = static_cast<std::uint64_t>(got_width_px) * bpp;
  if (got_bytes_per_line < row_min || got_bytes_per_line % bpp != 0) return status::bad_format;
  if (got_bytes_per_line > 0x7fffffffu) return status::bad_format;
  // The last row need only hold its pixels, not a whole pitch.
  const std::uint64_t image_min =
      got_height_px == 0 ? 0
                         : static_cast<std::uint64_t>(got_bytes_per_line) * (got_height_px - 1) + row_min;
  if (got_size_image < image_min) return status::bad_format;
  return status::ok;
}

/// Extends the driver's 32-bit buffer sequence numbers to 64 bits and counts the frames that
/// were skipped between two delivered ones. A pure state machine: feed it every dequeued
/// sequence number in order.
class v4l2_sequence_tracker {
 public:
  /// Forgets the history (call at every start(): V4L2 drivers restart sequences at 0).
  constexpr void reset() noexcept {
    started_ = false;
    last32_ = 0;
    last64_ = 0;
    dropped_total_ = 0;
    frames_ = 0;
    repeats_ = 0;
  }

  /// Accounts one delivered buffer. Returns the frames lost since the previous one (0 for the
  /// first frame after reset(), whatever its number: a driver may legitimately start above 0).
  /// `sequence64` is set to the extended frame number. A number equal to or behind the previous
  /// one (a driver bug or a repeated buffer) counts no drop and keeps the 64-bit counter
  /// strictly increasing by one; repeats() counts such cases.
  constexpr std::uint32_t update(std::uint32_t sequence32, std::uint64_t& sequence64) noexcept {
    ++frames_;
    if (!started_) {
      started_ = true;
      last32_ = sequence32;
      last64_ = sequence32;
      sequence64 = last64_;
      return 0;
    }
    // Unsigned difference handles the 2^32 wrap.
    const std::uint32_t step = sequence32 - last32_;
    last32_ = sequence32;
    if (step == 0 || step > 0x80000000u) {
      ++repeats_;
      ++last64_;
      sequence64 = last64_;
      return 0;
    }
    last64_ += step;
    sequence64 = last64_;
    dropped_total_ += step - 1;
    return step - 1;
  }

  constexpr std::uint64_t dropped_total() const noexcept { return dropped_total_; }
  constexpr std::uint64_t frames() const noexcept { return frames_; }
  constexpr std::uint64_t repeats() const noexcept { return repeats_; }

 private:
  bool started_ = false;
  std::uint32_t last32_ = 0;
  std::uint64_t last64_ = 0;
  std::uint64_t dropped_total_ = 0;
  std::uint64_t frames_ = 0;
  std::uint64_t repeats_ = 0;
};

/// How a capture is set up.
struct v4l2_config {
  std::string device_path = "/dev/video0";
  v4l2_pixel_format format = v4l2_pixel_format::grey;  ///< must fit the Pixel of the capture
  std::int32_t width_px = 640;
  std::int32_t height_px = 480;
  std::uint32_t buffer_count = 4;  ///< asked for; the driver may grant more or fewer (>= 2 needed)
  /// Frames per second to ask for with VIDIOC_S_PARM; 0 keeps the driver's default. The driver
  /// picks the nearest interval it has (v4l2_negotiated_format::frame_interval_ns says which);
  /// a device without V4L2_CAP_TIMEPERFRAME makes open() return unsupported.
  std::uint32_t frame_rate_hz = 0;
};

/// Which exposure control the device has.
enum class v4l2_exposure_control : std::uint8_t {
  none = 0,      ///< neither: set_exposure_us() returns unsupported
  absolute = 1,  ///< V4L2_CID_EXPOSURE_ABSOLUTE, in units of 100 us
  relative = 2,  ///< V4L2_CID_EXPOSURE, in device units (set_exposure_raw())
};

/// Counters since open().
struct v4l2_counters {
  std::uint64_t frames = 0;                ///< frames delivered by next_frame()
  std::uint64_t dropped = 0;               ///< frames lost, from sequence gaps (all streams since open)
  std::uint64_t bad_buffers = 0;           ///< buffers with V4L2_BUF_FLAG_ERROR or too few bytes
  std::uint64_t non_monotonic_stamps = 0;  ///< buffers whose timestamp was not CLOCK_MONOTONIC (replaced by the dequeue time)
  std::uint64_t timestamp_regressions = 0; ///< timestamps earlier than the previous frame's
  std::uint64_t end_of_frame_stamps = 0;   ///< buffers stamped at the end of the frame (not SOE): moved back by frame_interval_ns
  std::uint64_t starts = 0;                ///< successful start() calls
};

/// The device-level part, independent of the pixel type: fd, format, buffers, controls. Most
/// users want v4l2_capture<Pixel> below.
class v4l2_device {
 public:
  static constexpr std::uint32_t max_buffers = 32;

  v4l2_device() = default;
  v4l2_device(const v4l2_device&) = delete;
  v4l2_device& operator=(const v4l2_device&) = delete;
  ~v4l2_device();

  /// Opens the device, checks V4L2_CAP_VIDEO_CAPTURE and V4L2_CAP_STREAMING, sets the format and
  /// finds the exposure control. Returns ok; invalid_argument for an empty path, a size <= 0, or
  /// buffer_count outside 2..max_buffers; out_of_order when already open; unsupported when the
  /// device is no streaming capture device or refuses the format/size (last_error() says what
  /// it chose instead); bad_format for an inconsistent pitch; io_error when the OS refused.
  io::outcome open(const v4l2_config& cfg);
  /// Stops streaming if needed and closes. Safe to call when closed.
  void close() noexcept;
  bool is_open() const noexcept { return fd_.is_valid(); }
  bool is_streaming() const noexcept { return streaming_; }
  int native_handle() const noexcept { return fd_.get(); }

  /// REQBUFS (MMAP, the granted count), QUERYBUF + mmap each, QBUF all, STREAMON. ok;
  /// out_of_order when not open or already streaming; unsupported when the driver grants
  /// fewer than 2 buffers; io_error (everything acquired so far is released again).
  status start() noexcept;
  /// STREAMOFF, munmap, REQBUFS 0. ok or io_error; nothing to do when not streaming.
  status stop() noexcept;

  /// Waits up to timeout_ns (< 0: no limit) for a filled buffer and dequeues it; the buffer
  /// held from the previous call is re-queued first. ok: `data` points at the image bytes (valid
  /// until the next call, release() or stop()), `info` is set. timeout, out_of_order (not
  /// streaming), bad_format (an errored or short buffer: re-queued and counted), io_error.
  status dequeue(std::int64_t timeout_ns, frame_info& info, const std::uint8_t*& data) noexcept;
  /// Re-queues the buffer held by the last dequeue() now. ok (also when none is held) or io_error.
  status release() noexcept;

  /// Holding several frames (a pipeline queueing them without copies). dequeue_kept() is
  /// dequeue() that re-queues nothing: the buffer `index` stays out of the driver, its data
  /// valid, until requeue(index) or stop(); returns as dequeue(), and out_of_order when every
  /// granted buffer but one is kept (the driver needs one to fill). requeue(): ok;
  /// invalid_argument when `index` is not kept; io_error. Not to be mixed with dequeue() in one
  /// stream.
  status dequeue_kept(std::int64_t timeout_ns, frame_info& info, const std::uint8_t*& data,
                      std::uint32_t& index) noexcept;
  status requeue(std::uint32_t index) noexcept;
  /// Buffers kept by dequeue_kept() now.
  std::uint32_t kept_buffers() const noexcept;
  /// The buffer count asked for at the next start() (2..max_buffers): ok; invalid_argument;
  /// out_of_order while streaming.
  status set_buffer_count(std::uint32_t count) noexcept;

  const v4l2_negotiated_format& format() const noexcept { return format_; }
  std::uint32_t granted_buffers() const noexcept { return buffer_count_; }
  const v4l2_counters& counters() const noexcept { return counters_; }

  v4l2_exposure_control exposure_control() const noexcept { return exposure_kind_; }
  /// Sets the exposure time. With V4L2_CID_EXPOSURE_ABSOLUTE: rounded to the control's 100 us
  /// steps and clamped to its range; ok, and exposure_us() reports what was set. unsupported
  /// when the device has only V4L2_CID_EXPOSURE (device units: use set_exposure_raw()) or no
  /// exposure control at all (last_error() says which); io_error.
  status set_exposure_us(std::uint32_t exposure_us) noexcept;
  /// The exposure in microseconds as last read or set; 0 when unknown.
  std::uint32_t exposure_us() const noexcept { return exposure_us_; }
  /// Sets whichever exposure control exists in its own units. ok, unsupported, invalid_argument
  /// (outside the control's range), io_error.
  status set_exposure_raw(std::int32_t value) noexcept;

  /// Generic integer controls (gain, a driver's custom controls). find_control: ok and id set,
  /// or not_found. set_control / get_control: ok, invalid_argument (no such control, a value
  /// the driver refuses), io_error. The V4L2 control framework clamps an integer outside the
  /// control's range to it and reports ok: read back to know what was set.
  status find_control(std::string_view name, std::uint32_t& id) noexcept;
  status set_control(std::uint32_t id, std::int32_t value) noexcept;
  status get_control(std::uint32_t id, std::int32_t& value) noexcept;

  std::string_view last_error() const noexcept { return error_; }

 private:
  template <typename Pixel>
  friend class v4l2_capture;
  struct mapping {
    void* address = nullptr;
    std::size_t length_bytes = 0;
  };
  status fail(status s, std::string message) noexcept;
  status fail_errno(status s, const char* what, int err) noexcept;
  void unmap_all() noexcept;
  status queue(std::uint32_t index) noexcept;
  status take(std::int64_t timeout_ns, frame_info& info, const std::uint8_t*& data, std::uint32_t& index) noexcept;

  unique_fd fd_;
  bool streaming_ = false;
  v4l2_config cfg_;
  v4l2_negotiated_format format_;
  std::array<mapping, max_buffers> buffers_{};
  std::uint32_t buffer_count_ = 0;
  std::int32_t held_index_ = -1;
  std::uint32_t kept_mask_ = 0;  // buffers out of the driver by dequeue_kept()
  v4l2_sequence_tracker sequence_;
  std::int64_t last_timestamp_ns_ = 0;
  v4l2_counters counters_;
  v4l2_exposure_control exposure_kind_ = v4l2_exposure_control::none;
  std::int32_t exposure_min_ = 0, exposure_max_ = 0;
  std::uint32_t exposure_us_ = 0;
  std::string error_;
};

/// A V4L2 capture device as a frame_source of Pixel: std::uint8_t for GREY, std::uint16_t for
/// Y10/Y12/Y16 (image.bit_depth() says which). Instantiated for both in v4l2_capture.cpp.
template <typename Pixel>
class v4l2_capture final : public frame_source<Pixel> {
 public:
  v4l2_capture() = default;
  ~v4l2_capture() override = default;

  /// As v4l2_device::open(); also invalid_argument when cfg.format does not fit Pixel (GREY
  /// needs std::uint8_t, Y10/Y12/Y16 std::uint16_t).
  io::outcome open(const v4l2_config& cfg);
  void close() noexcept { device_.close(); }

  /// frame_source: see interfaces.hpp; errors as v4l2_device::start()/stop().
  status start() noexcept override { return device_.start(); }
  status stop() noexcept override { return device_.stop(); }
  /// frame_source: the image is a strided view (stride = bytesperline / sizeof(Pixel)) with the
  /// format's bit depth, valid until the next next_frame(), release() or stop().
  status next_frame(std::int64_t timeout_ns, frame_info& info, image_view<Pixel>& image) noexcept override;
  /// Gives the buffer of the last frame back to the driver early. ok or io_error.
  status release() noexcept { return device_.release(); }
  /// next_frame() that keeps the buffer: the image stays valid until requeue(buffer_index) or
  /// stop() (v4l2_device::dequeue_kept).
  status next_frame_kept(std::int64_t timeout_ns, frame_info& info, image_view<Pixel>& image,
                         std::uint32_t& buffer_index) noexcept;
  status requeue(std::uint32_t buffer_index) noexcept { return device_.requeue(buffer_index); }

  v4l2_device& device() noexcept { return device_; }
  const v4l2_device& device() const noexcept { return device_; }
  std::string_view last_error() const noexcept override { return device_.last_error(); }

 private:
  v4l2_device device_;
};

using v4l2_capture8 = v4l2_capture<std::uint8_t>;
using v4l2_capture16 = v4l2_capture<std::uint16_t>;

extern template class v4l2_capture<std::uint8_t>;
extern template class v4l2_capture<std::uint16_t>;

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_V4L2_CAPTURE_HPP
