// ridgeline port layer: unique_fd, the one owner of a file descriptor (after libcamera's
// UniqueFD). Move-only: exactly one object closes a descriptor, once, so no adapter needs a raw
// ::close on each error path, and a moved-from or released owner closes nothing.
#ifndef RIDGELINE_PORT_UNIQUE_FD_HPP
#define RIDGELINE_PORT_UNIQUE_FD_HPP

#include <unistd.h>

namespace ridgeline::port {

class unique_fd {
 public:
  /// Owns nothing (get() == -1).
  constexpr unique_fd() noexcept = default;
  /// Takes ownership of fd; a negative value (a failed ::open or ::socket) means nothing.
  constexpr explicit unique_fd(int fd) noexcept : fd_(fd < 0 ? -1 : fd) {}
  ~unique_fd() { reset(); }

  unique_fd(const unique_fd&) = delete;
  unique_fd& operator=(const unique_fd&) = delete;
  /// The descriptor moves; other owns nothing afterwards.
  unique_fd(unique_fd&& other) noexcept : fd_(other.release()) {}
  /// Closes what this one owned, then takes other's descriptor.
  unique_fd& operator=(unique_fd&& other) noexcept {
    reset(other.release());
    return *this;
  }

  /// The descriptor, still owned; -1 when empty.
  constexpr int get() const noexcept { return fd_; }
  constexpr bool is_valid() const noexcept { return fd_ >= 0; }
  constexpr explicit operator bool() const noexcept { return is_valid(); }

  /// Gives the descriptor up without closing it; the caller closes it. -1 when empty.
  [[nodiscard]] int release() noexcept {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  /// Closes the descriptor owned (if any and if it is not fd itself) and owns fd instead.
  /// close() errors are not reported: the descriptor is gone either way (close(2), "Dealing
  /// with error returns"), and retrying could close a descriptor another thread just opened.
  void reset(int fd = -1) noexcept {
    if (fd < 0) fd = -1;
    if (fd_ >= 0 && fd_ != fd) (void)::close(fd_);
    fd_ = fd;
  }

 private:
  int fd_ = -1;
};

}  // namespace ridgeline::port

#endif  // RIDGELINE_PORT_UNIQUE_FD_HPP
