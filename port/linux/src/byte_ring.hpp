// ridgeline port layer (internal): a fixed-capacity byte FIFO for transmit queues. Storage is
// allocated once by reset(); push and pop never allocate. Not thread-safe.
#ifndef RIDGELINE_PORT_SRC_BYTE_RING_HPP
#define RIDGELINE_PORT_SRC_BYTE_RING_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

namespace ridgeline::port::detail {

class byte_ring {
 public:
  /// Allocates capacity_bytes of storage and empties the ring (setup only).
  void reset(std::size_t capacity_bytes) {
    storage_.assign(capacity_bytes, 0);
    head_ = 0;
    size_ = 0;
  }
  void clear() noexcept { head_ = 0; size_ = 0; }
  std::size_t capacity_bytes() const noexcept { return storage_.size(); }
  std::size_t size_bytes() const noexcept { return size_; }
  std::size_t free_bytes() const noexcept { return storage_.size() - size_; }
  bool empty() const noexcept { return size_ == 0; }

  /// Appends all of data[0, n) or nothing; false when it does not fit.
  bool push_all(const std::uint8_t* data, std::size_t n) noexcept {
    if (n > free_bytes()) return false;
    const std::size_t cap = storage_.size();
    std::size_t tail = head_ + size_;
    if (tail >= cap) tail -= cap;
    const std::size_t first = n < cap - tail ? n : cap - tail;
    if (first > 0) std::memcpy(storage_.data() + tail, data, first);
    if (n > first) std::memcpy(storage_.data(), data + first, n - first);
    size_ += n;
    return true;
  }
  /// The oldest contiguous run of queued bytes (may be shorter than size_bytes() at the wrap).
  const std::uint8_t* front() const noexcept { return storage_.data() + head_; }
  std::size_t front_bytes() const noexcept {
    const std::size_t to_end = storage_.size() - head_;
    return size_ < to_end ? size_ : to_end;
  }
  /// Removes n <= front_bytes() bytes from the front.
  void pop(std::size_t n) noexcept {
    head_ += n;
    if (head_ >= storage_.size()) head_ -= storage_.size();
    size_ -= n;
    if (size_ == 0) head_ = 0;
  }

 private:
  std::vector<std::uint8_t> storage_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace ridgeline::port::detail

#endif  // RIDGELINE_PORT_SRC_BYTE_RING_HPP
