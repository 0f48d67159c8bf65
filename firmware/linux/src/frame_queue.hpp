// ridgeline-head: the bounded queue between the acquisition thread and the processing. A ring of
// frame slots allocated once (open()); each slot holds a copy of one frame's pixels, because a
// source's image is valid only until its next next_frame() (port/interfaces.hpp). One producer,
// one consumer. The producer never waits: begin_push() on a full queue returns nullptr and the
// caller counts the drop (head_counters::frames_queue_full). The consumer waits on a condition
// variable that push and wake() signal.
#ifndef RIDGELINE_HEAD_FRAME_QUEUE_HPP
#define RIDGELINE_HEAD_FRAME_QUEUE_HPP

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <vector>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/io/outcome.hpp"
#include "scan_session.hpp"

namespace ridgeline::head {

/// One frame in the queue: its pixels (rows packed, stride = width) and what the acquisition
/// knew about it.
struct queued_frame {
  std::vector<std::uint8_t> pixels;  // capacity: the largest frame, allocated by open()
  std::int32_t width_px = 0, height_px = 0;
  std::int32_t bits = 8;
  frame_meta meta{};
  std::uint64_t lost_before = 0;  ///< frames lost since the previous queued frame (every reason)
  bool abandon_before = false;    ///< a stop command abandoned the scan in progress before this frame

  image_view<std::uint8_t> view() const noexcept {
    return image_view<std::uint8_t>{pixels.data(), width_px, height_px, width_px, bits};
  }
  /// Copies `img` in; false when it is larger than the slot (nothing copied).
  bool assign(const image_view<std::uint8_t>& img) noexcept {
    const std::size_t w = static_cast<std::size_t>(img.width_px()), h = static_cast<std::size_t>(img.height_px());
    if (img.width_px() <= 0 || img.height_px() <= 0 || w * h > pixels.size()) return false;
    if (img.stride_px() == img.width_px()) {
      std::memcpy(pixels.data(), img.data(), w * h);
    } else {
      for (std::size_t y = 0; y < h; ++y)
        std::memcpy(pixels.data() + y * w, img.data() + y * static_cast<std::size_t>(img.stride_px()), w);
    }
    width_px = img.width_px();
    height_px = img.height_px();
    bits = img.bit_depth();
    return true;
  }
};

class frame_queue {
 public:
  /// `slots` slots of `max_frame_bytes` each. io::outcome: success or the error (0 slots).
  io::outcome open(std::size_t slots, std::size_t max_frame_bytes) {
    if (slots == 0) return io::outcome::failure(status::invalid_argument, "the frame queue needs at least one slot");
    slots_.assign(slots, queued_frame{});
    for (queued_frame& f : slots_) f.pixels.assign(max_frame_bytes, 0);
    head_ = tail_ = count_ = 0;
    return {};
  }
  std::size_t capacity() const noexcept { return slots_.size(); }
  std::size_t depth() const noexcept {
    std::lock_guard<std::mutex> lk(m_);
    return count_;
  }

  /// Producer: the free slot to fill, or nullptr when the queue is full. The slot is the
  /// producer's until commit_push().
  queued_frame* begin_push() noexcept {
    std::lock_guard<std::mutex> lk(m_);
    return count_ < slots_.size() ? &slots_[tail_] : nullptr;
  }
  /// Producer: the slot of begin_push() goes to the consumer.
  void commit_push() noexcept {
    {
      std::lock_guard<std::mutex> lk(m_);
      tail_ = (tail_ + 1) % slots_.size();
      ++count_;
    }
    cv_.notify_one();
  }

  /// Consumer: the oldest frame, waiting up to timeout_ns for one; nullptr after the timeout or
  /// a wake(). The slot is the consumer's until pop().
  queued_frame* front(std::int64_t timeout_ns) noexcept {
    std::unique_lock<std::mutex> lk(m_);
    if (count_ == 0 && !woken_ && timeout_ns > 0)
      cv_.wait_for(lk, std::chrono::nanoseconds(timeout_ns), [&] { return count_ > 0 || woken_; });
    woken_ = false;
    return count_ > 0 ? &slots_[head_] : nullptr;
  }
  void pop() noexcept {
    std::lock_guard<std::mutex> lk(m_);
    head_ = (head_ + 1) % slots_.size();
    --count_;
  }
  /// Any thread: the consumer's wait returns now (there is other work: analysis results, the
  /// acquisition ended).
  void wake() noexcept {
    {
      std::lock_guard<std::mutex> lk(m_);
      woken_ = true;
    }
    cv_.notify_one();
  }

 private:
  std::vector<queued_frame> slots_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::size_t head_ = 0, tail_ = 0, count_ = 0;
  bool woken_ = false;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_FRAME_QUEUE_HPP
