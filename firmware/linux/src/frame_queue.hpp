// ridgeline-head: the bounded queue between the acquisition thread and the processing: a ring of
// slots allocated once (open()), each holding one frame as the source delivered it (head_frame:
// a view of the source's buffer, no copy) with what the acquisition knew about it. The source
// holds capacity() + 1 frames at once (scan_source::hold_frames: the queued ones and the one just
// captured), and the consumer gives each frame back (scan_source::release_frame) when it pops it.
// One producer, one consumer. The producer never waits: begin_push() on a full queue returns
// nullptr and the caller counts the drop (head_counters::frames_queue_full). The consumer waits
// on a condition variable that push and wake() signal.
#ifndef RIDGELINE_HEAD_FRAME_QUEUE_HPP
#define RIDGELINE_HEAD_FRAME_QUEUE_HPP

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

#include "frame.hpp"
#include "ridgeline/io/outcome.hpp"
#include "scan_session.hpp"

namespace ridgeline::head {

/// One frame in the queue and what the acquisition knew about it.
struct queued_frame {
  head_frame frame{};             ///< the source's buffer (frame.slot), valid until released
  frame_meta meta{};
  std::uint64_t lost_before = 0;  ///< frames lost since the previous queued frame (every reason)
  /// Frames a self-paced camera made and dropped between two edges of an edge or encoder
  /// trigger: reported in the profile (dropped_frames_before), no places in the scan.
  std::uint64_t skipped_before = 0;
  bool abandon_before = false;    ///< a stop command abandoned the scan in progress before this frame
};

class frame_queue {
 public:
  /// `slots` slots. io::outcome: success or the error (0 slots).
  io::outcome open(std::size_t slots) {
    if (slots == 0) return io::outcome::failure(status::invalid_argument, "the frame queue needs at least one slot");
    slots_.assign(slots, queued_frame{});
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
