#include "ridgeline/port/v4l2_capture.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "ridgeline/port/errno_text.hpp"
#include "to_outcome.hpp"

namespace ridgeline::port {

namespace {

// ioctl, retried when a signal interrupted it.
int xioctl(int fd, unsigned long request, void* arg) noexcept {
  int r;
  do {
    r = ::ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

std::string fourcc_text(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xff);
  return s;
}

}  // namespace

v4l2_device::~v4l2_device() { close(); }

status v4l2_device::fail(status s, std::string message) noexcept {
  error_ = std::move(message);
  return s;
}

status v4l2_device::fail_errno(status s, const char* what, int err) noexcept {
  error_ = errno_text(cfg_.device_path + ": " + what, err);
  return s;
}

io::outcome v4l2_device::open(const v4l2_config& cfg) {
  if (fd_) return detail::to_outcome(fail(status::out_of_order, "v4l2: open() on a device that is already open"), error_);
  if (cfg.device_path.empty() || cfg.width_px <= 0 || cfg.height_px <= 0 || cfg.buffer_count < 2 ||
      cfg.buffer_count > max_buffers)
    return detail::to_outcome(fail(status::invalid_argument,
                "v4l2: needs a device path, a positive size and 2..32 buffers"), error_);
  cfg_ = cfg;
  fd_.reset(::open(cfg.device_path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC));
  if (!fd_) return detail::to_outcome(fail_errno(status::io_error, "open", errno), error_);

  v4l2_capability cap{};
  if (xioctl(fd_.get(), VIDIOC_QUERYCAP, &cap) < 0) {
    const int err = errno;
    close();
    return detail::to_outcome(fail_errno(err == ENOTTY ? status::unsupported : status::io_error,
                      "VIDIOC_QUERYCAP (not a V4L2 device?)", err), error_);
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    close();
    return detail::to_outcome(fail(status::unsupported, cfg.device_path +
                                         ": not a single-planar streaming capture device "
                                         "(needs V4L2_CAP_VIDEO_CAPTURE and V4L2_CAP_STREAMING)"), error_);
  }

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = static_cast<std::uint32_t>(cfg.width_px);
  fmt.fmt.pix.height = static_cast<std::uint32_t>(cfg.height_px);
  fmt.fmt.pix.pixelformat = v4l2_fourcc_of(cfg.format);
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctl(fd_.get(), VIDIOC_S_FMT, &fmt) < 0) {
    const int err = errno;
    close();
    return detail::to_outcome(fail_errno(status::io_error, "VIDIOC_S_FMT", err), error_);
  }
  const status fs = v4l2_check_format(cfg.format, cfg.width_px, cfg.height_px, fmt.fmt.pix.pixelformat,
                                      fmt.fmt.pix.width, fmt.fmt.pix.height, fmt.fmt.pix.bytesperline,
                                      fmt.fmt.pix.sizeimage);
  if (fs != status::ok) {
    std::string msg = cfg.device_path + ": asked for " + to_string(cfg.format) + " " +
                      std::to_string(cfg.width_px) + "x" + std::to_string(cfg.height_px) +
                      ", the driver chose " + fourcc_text(fmt.fmt.pix.pixelformat) + " " +
                      std::to_string(fmt.fmt.pix.width) + "x" + std::to_string(fmt.fmt.pix.height) +
                      " bytesperline " + std::to_string(fmt.fmt.pix.bytesperline) + " sizeimage " +
                      std::to_string(fmt.fmt.pix.sizeimage);
    close();
    return detail::to_outcome(fail(fs, std::move(msg)), error_);
  }
  if (cfg.frame_rate_hz > 0) {
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd_.get(), VIDIOC_G_PARM, &parm) < 0 || !(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      close();
      return detail::to_outcome(fail(status::unsupported, cfg.device_path + ": the device cannot set a frame rate (no V4L2_CAP_TIMEPERFRAME)"), error_);
    }
    parm.parm.capture.timeperframe.numerator = 1;
    parm.parm.capture.timeperframe.denominator = cfg.frame_rate_hz;
    if (xioctl(fd_.get(), VIDIOC_S_PARM, &parm) < 0) {
      const int err = errno;
      close();
      return detail::to_outcome(fail_errno(status::io_error, "VIDIOC_S_PARM", err), error_);
    }
  }
  format_.frame_interval_ns = 0;
  {
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd_.get(), VIDIOC_G_PARM, &parm) == 0 && parm.parm.capture.timeperframe.denominator != 0)
      format_.frame_interval_ns = static_cast<std::int64_t>(parm.parm.capture.timeperframe.numerator) * 1000000000LL /
                                  parm.parm.capture.timeperframe.denominator;
  }
  format_.format = cfg.format;
  format_.width_px = cfg.width_px;
  format_.height_px = cfg.height_px;
  format_.bytes_per_line = static_cast<std::int32_t>(fmt.fmt.pix.bytesperline);
  format_.size_image_bytes = static_cast<std::int32_t>(fmt.fmt.pix.sizeimage);

  // Exposure: the absolute control (100 us units) is preferred, it has a physical unit.
  exposure_kind_ = v4l2_exposure_control::none;
  exposure_us_ = 0;
  for (auto [id, kind] : {std::pair<std::uint32_t, v4l2_exposure_control>{V4L2_CID_EXPOSURE_ABSOLUTE, v4l2_exposure_control::absolute},
                          std::pair<std::uint32_t, v4l2_exposure_control>{V4L2_CID_EXPOSURE, v4l2_exposure_control::relative}}) {
    v4l2_queryctrl q{};
    q.id = id;
    if (xioctl(fd_.get(), VIDIOC_QUERYCTRL, &q) == 0 && !(q.flags & V4L2_CTRL_FLAG_DISABLED)) {
      exposure_kind_ = kind;
      exposure_min_ = q.minimum;
      exposure_max_ = q.maximum;
      std::int32_t v = 0;
      if (kind == v4l2_exposure_control::absolute && get_control(id, v) == status::ok && v > 0)
        exposure_us_ = static_cast<std::uint32_t>(v) * 100u;
      break;
    }
  }
  sequence_.reset();
  counters_ = v4l2_counters{};
  error_.clear();
  return io::outcome::success();
}

void v4l2_device::close() noexcept {
  if (!fd_) return;
  (void)stop();
  fd_.reset();
}

void v4l2_device::unmap_all() noexcept {
  for (std::uint32_t i = 0; i < max_buffers; ++i) {
    if (buffers_[i].address != nullptr) ::munmap(buffers_[i].address, buffers_[i].length_bytes);
    buffers_[i] = mapping{};
  }
}

status v4l2_device::queue(std::uint32_t index) noexcept {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  if (xioctl(fd_.get(), VIDIOC_QBUF, &b) < 0) return fail_errno(status::io_error, "VIDIOC_QBUF", errno);
  return status::ok;
}

status v4l2_device::start() noexcept {
  if (!fd_) return fail(status::out_of_order, "v4l2: start() before open()");
  if (streaming_) return fail(status::out_of_order, "v4l2: start() while streaming");

  v4l2_requestbuffers req{};
  req.count = cfg_.buffer_count;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_.get(), VIDIOC_REQBUFS, &req) < 0) return fail_errno(status::io_error, "VIDIOC_REQBUFS", errno);
  // The driver decides the count; more than we can track are given back by asking again.
  if (req.count > max_buffers) {
    req.count = max_buffers;
    if (xioctl(fd_.get(), VIDIOC_REQBUFS, &req) < 0) return fail_errno(status::io_error, "VIDIOC_REQBUFS", errno);
  }
  auto release_all = [this]() noexcept {
    unmap_all();
    v4l2_requestbuffers zero{};
    zero.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    zero.memory = V4L2_MEMORY_MMAP;
    (void)xioctl(fd_.get(), VIDIOC_REQBUFS, &zero);
    buffer_count_ = 0;
  };
  if (req.count < 2 || req.count > max_buffers) {
    const std::uint32_t granted = req.count;
    release_all();
    return fail(status::unsupported, cfg_.device_path + ": the driver granted " + std::to_string(granted) +
                                         " MMAP buffers, streaming needs 2 or more");
  }
  buffer_count_ = req.count;
  for (std::uint32_t i = 0; i < buffer_count_; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_.get(), VIDIOC_QUERYBUF, &b) < 0) {
      const int err = errno;
      release_all();
      return fail_errno(status::io_error, "VIDIOC_QUERYBUF", err);
    }
    void* p = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_.get(), b.m.offset);
    if (p == MAP_FAILED) {
      const int err = errno;
      release_all();
      return fail_errno(status::io_error, "mmap of a capture buffer", err);
    }
    buffers_[i] = mapping{p, b.length};
  }
  for (std::uint32_t i = 0; i < buffer_count_; ++i) {
    if (queue(i) != status::ok) {
      const std::string msg = error_;
      release_all();
      return fail(status::io_error, msg);
    }
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_.get(), VIDIOC_STREAMON, &type) < 0) {
    const int err = errno;
    release_all();
    return fail_errno(status::io_error, "VIDIOC_STREAMON", err);
  }
  streaming_ = true;
  held_index_ = -1;
  kept_mask_ = 0;
  sequence_.reset();
  last_timestamp_ns_ = 0;
  ++counters_.starts;
  return status::ok;
}

status v4l2_device::stop() noexcept {
  if (!streaming_) return status::ok;
  status s = status::ok;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  // STREAMOFF also takes every buffer out of the driver's queues.
  if (xioctl(fd_.get(), VIDIOC_STREAMOFF, &type) < 0) s = fail_errno(status::io_error, "VIDIOC_STREAMOFF", errno);
  streaming_ = false;
  held_index_ = -1;
  kept_mask_ = 0;
  unmap_all();
  v4l2_requestbuffers zero{};
  zero.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  zero.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_.get(), VIDIOC_REQBUFS, &zero) < 0 && s == status::ok)
    s = fail_errno(status::io_error, "VIDIOC_REQBUFS 0", errno);
  buffer_count_ = 0;
  return s;
}

status v4l2_device::release() noexcept {
  if (held_index_ < 0 || !streaming_) return status::ok;
  const std::uint32_t i = static_cast<std::uint32_t>(held_index_);
  held_index_ = -1;
  return queue(i);
}

status v4l2_device::dequeue(std::int64_t timeout_ns, frame_info& info, const std::uint8_t*& data) noexcept {
  if (!streaming_) return fail(status::out_of_order, "v4l2: next_frame() while not streaming");
  if (release() != status::ok) return status::io_error;
  std::uint32_t index = 0;
  const status s = take(timeout_ns, info, data, index);
  if (s == status::ok) held_index_ = static_cast<std::int32_t>(index);
  return s;
}

status v4l2_device::dequeue_kept(std::int64_t timeout_ns, frame_info& info, const std::uint8_t*& data,
                                 std::uint32_t& index) noexcept {
  if (!streaming_) return fail(status::out_of_order, "v4l2: next_frame() while not streaming");
  if (kept_buffers() + 1 >= buffer_count_)
    return fail(status::out_of_order, "v4l2: " + std::to_string(kept_buffers()) + " of " +
                                          std::to_string(buffer_count_) + " buffers kept: requeue one first");
  const status s = take(timeout_ns, info, data, index);
  if (s == status::ok) kept_mask_ |= 1u << index;
  return s;
}

status v4l2_device::requeue(std::uint32_t index) noexcept {
  if (!streaming_ || index >= buffer_count_ || (kept_mask_ & (1u << index)) == 0)
    return fail(status::invalid_argument, "v4l2: requeue of buffer " + std::to_string(index) + ", which is not kept");
  kept_mask_ &= ~(1u << index);
  return queue(index);
}

std::uint32_t v4l2_device::kept_buffers() const noexcept {
  return static_cast<std::uint32_t>(__builtin_popcount(kept_mask_));
}

status v4l2_device::set_buffer_count(std::uint32_t count) noexcept {
  if (streaming_) return fail(status::out_of_order, "v4l2: set_buffer_count() while streaming");
  if (count < 2 || count > max_buffers)
    return fail(status::invalid_argument, "v4l2: buffer count " + std::to_string(count) + " outside 2.." +
                                              std::to_string(max_buffers));
  cfg_.buffer_count = count;
  return status::ok;
}

status v4l2_device::take(std::int64_t timeout_ns, frame_info& info, const std::uint8_t*& data,
                         std::uint32_t& index) noexcept {
  const std::int64_t deadline_ns = timeout_ns < 0 ? -1 : monotonic_now_ns() + timeout_ns;
  for (;;) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_.get(), VIDIOC_DQBUF, &b) < 0) {
      const int err = errno;
      if (err != EAGAIN) return fail_errno(status::io_error, "VIDIOC_DQBUF", err);
      // Nothing ready: wait for POLLIN until the deadline.
      timespec ts{};
      timespec* tsp = nullptr;
      if (deadline_ns >= 0) {
        std::int64_t left_ns = deadline_ns - monotonic_now_ns();
        if (left_ns < 0) left_ns = 0;
        ts.tv_sec = static_cast<time_t>(left_ns / 1000000000LL);
        ts.tv_nsec = static_cast<long>(left_ns % 1000000000LL);
        tsp = &ts;
      }
      pollfd pfd{fd_.get(), POLLIN, 0};
      const int r = ::ppoll(&pfd, 1, tsp, nullptr);
      if (r < 0) {
        if (errno == EINTR) continue;
        return fail_errno(status::io_error, "ppoll", errno);
      }
      if (r == 0) return fail(status::timeout, "v4l2: no frame within the timeout");
      if (pfd.revents & (POLLERR | POLLHUP | POLLNVAL))
        if (!(pfd.revents & POLLIN)) return fail(status::io_error, cfg_.device_path + ": poll reports an error (device gone or stream stopped)");
      continue;
    }
    if (b.index >= buffer_count_) return fail(status::io_error, "v4l2: the driver returned an unknown buffer index");

    std::uint64_t seq64 = 0;
    const std::uint32_t dropped = sequence_.update(b.sequence, seq64);
    counters_.dropped += dropped;

    if ((b.flags & V4L2_BUF_FLAG_ERROR) || b.bytesused < static_cast<std::uint32_t>(format_.size_image_bytes)) {
      // A damaged frame is a lost frame: give the buffer back, count it, let the caller retry.
      ++counters_.bad_buffers;
      (void)queue(b.index);
      return fail(status::bad_format, "v4l2: the driver delivered an errored or short buffer (bytesused " +
                                          std::to_string(b.bytesused) + ")");
    }

    std::int64_t t_ns = static_cast<std::int64_t>(b.timestamp.tv_sec) * 1000000000LL +
                        static_cast<std::int64_t>(b.timestamp.tv_usec) * 1000LL;
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) {
      ++counters_.non_monotonic_stamps;
      t_ns = monotonic_now_ns();
    }
    // frame_info's timestamp is the start of exposure. A driver stamping the end of the frame
    // (V4L2_BUF_FLAG_TSTAMP_SRC_EOF, which is also what a driver that says nothing means) is
    // moved back by the nominal frame interval when the driver reports one (G_PARM): a
    // free-running camera's frames follow each other, so a frame's exposure began no earlier
    // than one interval before its end (an estimate on the early side: vivid's EOF stamp is
    // 0.9 of an interval after its start). Without an interval the stamp is left as it is.
    if ((b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) != V4L2_BUF_FLAG_TSTAMP_SRC_SOE) {
      ++counters_.end_of_frame_stamps;
      t_ns -= format_.frame_interval_ns;
    }
    if (counters_.frames > 0 && t_ns < last_timestamp_ns_) ++counters_.timestamp_regressions;
    last_timestamp_ns_ = t_ns;

    index = b.index;
    ++counters_.frames;
    info.sequence = seq64;
    info.timestamp_ns = t_ns;
    info.dropped_before = dropped;
    info.exposure_us = exposure_us_;
    data = static_cast<const std::uint8_t*>(buffers_[b.index].address);
    return status::ok;
  }
}

status v4l2_device::find_control(std::string_view name, std::uint32_t& id) noexcept {
  if (!fd_) return fail(status::out_of_order, "v4l2: find_control() before open()");
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (xioctl(fd_.get(), VIDIOC_QUERYCTRL, &q) == 0) {
    const std::size_t n = ::strnlen(reinterpret_cast<const char*>(q.name), sizeof q.name);
    if (std::string_view(reinterpret_cast<const char*>(q.name), n) == name) {
      id = q.id;
      return status::ok;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  return fail(status::not_found, cfg_.device_path + ": no control named '" + std::string(name) + "'");
}

status v4l2_device::set_control(std::uint32_t id, std::int32_t value) noexcept {
  if (!fd_) return fail(status::out_of_order, "v4l2: set_control() before open()");
  v4l2_control c{};
  c.id = id;
  c.value = value;
  if (xioctl(fd_.get(), VIDIOC_S_CTRL, &c) < 0) {
    const int err = errno;
    return fail_errno(err == ERANGE || err == EINVAL ? status::invalid_argument : status::io_error,
                      "VIDIOC_S_CTRL", err);
  }
  return status::ok;
}

status v4l2_device::get_control(std::uint32_t id, std::int32_t& value) noexcept {
  if (!fd_) return fail(status::out_of_order, "v4l2: get_control() before open()");
  v4l2_control c{};
  c.id = id;
  if (xioctl(fd_.get(), VIDIOC_G_CTRL, &c) < 0) {
    const int err = errno;
    return fail_errno(err == EINVAL ? status::invalid_argument : status::io_error, "VIDIOC_G_CTRL", err);
  }
  value = c.value;
  return status::ok;
}

status v4l2_device::set_exposure_us(std::uint32_t exposure_us) noexcept {
  if (!fd_) return fail(status::out_of_order, "v4l2: set_exposure_us() before open()");
  if (exposure_kind_ == v4l2_exposure_control::none)
    return fail(status::unsupported, cfg_.device_path +
                                         ": the device has no exposure control (neither "
                                         "V4L2_CID_EXPOSURE_ABSOLUTE nor V4L2_CID_EXPOSURE)");
  if (exposure_kind_ == v4l2_exposure_control::relative)
    return fail(status::unsupported, cfg_.device_path +
                                         ": the device has only V4L2_CID_EXPOSURE, in device units; "
                                         "use set_exposure_raw()");
  std::int64_t v = (static_cast<std::int64_t>(exposure_us) + 50) / 100;
  if (v < exposure_min_) v = exposure_min_;
  if (v > exposure_max_) v = exposure_max_;
  const status s = set_control(V4L2_CID_EXPOSURE_ABSOLUTE, static_cast<std::int32_t>(v));
  if (s != status::ok) return s;
  std::int32_t got = 0;
  if (get_control(V4L2_CID_EXPOSURE_ABSOLUTE, got) == status::ok) v = got;
  exposure_us_ = static_cast<std::uint32_t>(v) * 100u;
  return status::ok;
}

status v4l2_device::set_exposure_raw(std::int32_t value) noexcept {
  if (!fd_) return fail(status::out_of_order, "v4l2: set_exposure_raw() before open()");
  if (exposure_kind_ == v4l2_exposure_control::none)
    return fail(status::unsupported, cfg_.device_path +
                                         ": the device has no exposure control (neither "
                                         "V4L2_CID_EXPOSURE_ABSOLUTE nor V4L2_CID_EXPOSURE)");
  if (value < exposure_min_ || value > exposure_max_)
    return fail(status::invalid_argument, "v4l2: exposure value outside the control's range " +
                                              std::to_string(exposure_min_) + ".." + std::to_string(exposure_max_));
  const bool absolute = exposure_kind_ == v4l2_exposure_control::absolute;
  const status s = set_control(absolute ? V4L2_CID_EXPOSURE_ABSOLUTE : V4L2_CID_EXPOSURE, value);
  if (s == status::ok) exposure_us_ = absolute ? static_cast<std::uint32_t>(value) * 100u : 0u;
  return s;
}

template <typename Pixel>
io::outcome v4l2_capture<Pixel>::open(const v4l2_config& cfg) {
  if (!v4l2_format_fits<Pixel>(cfg.format))
    return detail::to_outcome(device_.fail(status::invalid_argument,
                        std::string("v4l2: format ") + to_string(cfg.format) +
                            (sizeof(Pixel) == 1 ? " needs v4l2_capture<std::uint16_t>"
                                                : " needs v4l2_capture<std::uint8_t>")), device_.error_);
  return device_.open(cfg);
}

template <typename Pixel>
status v4l2_capture<Pixel>::next_frame(std::int64_t timeout_ns, frame_info& info, image_view<Pixel>& image) noexcept {
  frame_info got{};
  const std::uint8_t* data = nullptr;
  const status s = device_.dequeue(timeout_ns, got, data);
  if (s != status::ok) return s;
  const v4l2_negotiated_format& f = device_.format();
  // The pitch was checked in open() to be a whole number of pixels and hold a row.
  image = image_view<Pixel>(reinterpret_cast<const Pixel*>(data), f.width_px, f.height_px,
                            f.bytes_per_line / static_cast<std::int32_t>(sizeof(Pixel)),
                            v4l2_bit_depth_of(f.format));
  info = got;
  return status::ok;
}

template <typename Pixel>
status v4l2_capture<Pixel>::next_frame_kept(std::int64_t timeout_ns, frame_info& info, image_view<Pixel>& image,
                                            std::uint32_t& buffer_index) noexcept {
  frame_info got{};
  const std::uint8_t* data = nullptr;
  std::uint32_t index = 0;
  const status s = device_.dequeue_kept(timeout_ns, got, data, index);
  if (s != status::ok) return s;
  const v4l2_negotiated_format& f = device_.format();
  image = image_view<Pixel>(reinterpret_cast<const Pixel*>(data), f.width_px, f.height_px,
                            f.bytes_per_line / static_cast<std::int32_t>(sizeof(Pixel)),
                            v4l2_bit_depth_of(f.format));
  info = got;
  buffer_index = index;
  return status::ok;
}

template class v4l2_capture<std::uint8_t>;
template class v4l2_capture<std::uint16_t>;

}  // namespace ridgeline::port
