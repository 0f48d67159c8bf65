// ridgeline: secondary screening of chosen points (jumps and short runs) and gap repair by
// linear interpolation (equation 15), as one streaming stage with a fixed latency.
//
// A run is a sequence of points in which each lies within jump_threshold of the previous one and
// at most max_gap_lines empty lines after it. A run spanning fewer than min_run_length_lines
// lines is discarded (section 3.2: "anomalous jump region"). The stage keeps the last confirmed
// run ("main") and one unconfirmed run ("suspect"): a point that continues main discards the
// suspect, so a short excursion (a glint picked for three lines) disappears and main's gap is
// repaired; a suspect that reaches the minimum length becomes main (a real step in the surface).
// Gaps are repaired only inside a run, where both ends are measured and at most max_gap_lines
// apart: longer gaps, and gaps across a jump, stay empty - no invented points.
//
// Every decision about line k is final once line k + min_run_length_lines + max_gap_lines has
// been pushed, so the stage emits line k exactly then: latency() lines behind its input.
#ifndef RIDGELINE_EXTRACT_SCREENING_HPP
#define RIDGELINE_EXTRACT_SCREENING_HPP

#include <cstdint>

#include "ridgeline/config.hpp"
#include "ridgeline/core/fixed_point.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline {

/// What screening and repair did, counted.
struct screening_counts {
  std::uint32_t discarded_points = 0;     ///< measured points dropped as parts of short runs
  std::uint32_t discarded_runs = 0;       ///< runs dropped for being short
  std::uint32_t interpolated_points = 0;  ///< points filled by equation 15
};

namespace detail {
/// Equation 15: the i-th of the n - 1 points between p1 (i = 0) and p2 (i = n), rounded.
constexpr std::int32_t lerp_round(std::int32_t v1, std::int32_t v2, std::int32_t i, std::int32_t n) noexcept {
  const std::int64_t num = static_cast<std::int64_t>(v2 - v1) * i;
  const std::int64_t q = num >= 0 ? (num + n / 2) / n : -((-num + n / 2) / n);
  return v1 + static_cast<std::int32_t>(q);
}
}  // namespace detail

class run_screen {
 public:
  /// Ring capacity: a power of two (the index is a mask), at least the largest latency the
  /// configuration allows plus the line being decided.
  static constexpr std::int32_t ring_lines = 128;
  static_assert(ring_lines >= 2 * max_screen_window_lines + 1 && (ring_lines & (ring_lines - 1)) == 0,
                "the screening ring must hold latency + 1 lines and be a power of two");

  /// Resets the stage for a new frame with the given parameters (validated by the caller).
  void reset(const extractor_config& cfg) noexcept {
    min_run_ = cfg.min_run_length_lines;
    max_gap_ = cfg.max_gap_lines;
    jump_q8_ = cfg.jump_threshold_q8;
    next_in_ = 0;
    next_out_ = 0;
    main_ = run{};
    suspect_ = run{};
    counts_ = screening_counts{};
  }

  /// Lines between a push and the emission of that line.
  constexpr std::int32_t latency() const noexcept { return min_run_ + max_gap_; }
  const screening_counts& counts() const noexcept { return counts_; }

  /// Takes the chosen point of the next line (source none for no point) and emits, through
  /// sink(line, point), every line whose decision is now final.
  template <typename Sink>
  void push(const stripe_point& p, Sink& sink) noexcept {
    push_held(p);
    emit_final(sink);
  }

  /// push() without the emission: the lines it makes final wait in the ring for emit_final().
  /// At most room() pushes between two emit_final() calls.
  void push_held(const stripe_point& p) noexcept {
    const std::int32_t j = next_in_++;
    slot& s = at(j);
    copy_point(p, s.point);
    if (p.valid() && !suspect_.active && main_.active && main_.last == j - 1 &&
        abs_distance_q8(p.x, main_.last_x) <= jump_q8_) {
      // The common case: main goes on from the line before (what accept() does then, with no
      // suspect to discard and no gap to fill).
      s.state = mark::kept;
      main_.last = j;
      main_.last_x = p.x;
    } else {
      s.state = p.valid() ? mark::pending : mark::empty;
      if (suspect_.active && j - suspect_.last - 1 > max_gap_) discard_suspect();
      if (p.valid()) accept(j, p);
    }
  }
  /// Lines that can be pushed (push_held) before the ring is full: lines not yet emitted hold it.
  constexpr std::int32_t room() const noexcept { return ring_lines - (next_in_ - next_out_); }
  /// Emits every line whose decision is final, through sink(line, point): what push() would
  /// have emitted by now.
  template <typename Sink>
  void emit_final(Sink& sink) noexcept {
    const std::int32_t last = next_in_ - 1 - latency();  // the sink pushes nothing
    while (next_out_ <= last) emit_one(sink);
  }

  /// Ends the frame: an unconfirmed run is discarded, and every remaining line is emitted.
  template <typename Sink>
  void finish(Sink& sink) noexcept {
    if (suspect_.active) discard_suspect();
    while (next_out_ < next_in_) emit_one(sink);
  }

 private:
  enum class mark : std::uint8_t { empty, pending, kept };
  // A point field by field: a caller's point built in registers and spilled piece by piece
  // would otherwise be read back by one 16-byte load, which waits for the pieces' stores (a
  // store-forwarding stall: about 30 % of the selection's time, 5 us of a 1280-column frame).
  static void copy_point(const stripe_point& p, stripe_point& to) noexcept {
    to.x = p.x;
    to.peak = p.peak;
    to.width_px = p.width_px;
    to.source = p.source;
    to.second_x = p.second_x;
    to.amplitude_dn = p.amplitude_dn;
    to.second_amplitude_dn = p.second_amplitude_dn;
  }
  struct slot {
    stripe_point point{};
    mark state = mark::empty;
  };
  struct run {
    bool active = false;
    std::int32_t first = 0;
    std::int32_t last = 0;
    subpixel last_x{};
  };

  slot& at(std::int32_t line) noexcept { return ring_[line & (ring_lines - 1)]; }

  bool continues(const run& r, std::int32_t j, const stripe_point& p) const noexcept {
    return r.active && j - r.last - 1 <= max_gap_ && abs_distance_q8(p.x, r.last_x) <= jump_q8_;
  }

  RIDGELINE_NOINLINE void accept(std::int32_t j, const stripe_point& p) noexcept {
    if (continues(main_, j, p)) {
      if (suspect_.active) discard_suspect();
      fill_gap(main_.last, j);
      at(j).state = mark::kept;
      main_.last = j;
      main_.last_x = p.x;
      return;
    }
    if (continues(suspect_, j, p)) {
      suspect_.last = j;
      suspect_.last_x = p.x;
    } else {
      if (suspect_.active) discard_suspect();
      suspect_ = run{true, j, j, p.x};
    }
    if (suspect_.last - suspect_.first + 1 >= min_run_) confirm_suspect();
  }

  void confirm_suspect() noexcept {
    std::int32_t prev = -1;
    for (std::int32_t k = suspect_.first; k <= suspect_.last; ++k) {
      if (at(k).state != mark::pending) continue;
      at(k).state = mark::kept;
      if (prev >= 0) fill_gap(prev, k);
      prev = k;
    }
    main_ = run{true, suspect_.first, suspect_.last, suspect_.last_x};
    suspect_ = run{};
  }

  RIDGELINE_NOINLINE void discard_suspect() noexcept {
    for (std::int32_t k = suspect_.first; k <= suspect_.last; ++k) {
      if (at(k).state != mark::pending) continue;
      at(k).state = mark::empty;
      at(k).point = stripe_point{};
      ++counts_.discarded_points;
    }
    ++counts_.discarded_runs;
    suspect_ = run{};
  }

  // Equation 15 between the measured points of lines a and b (a < b, b - a - 1 <= max_gap).
  void fill_gap(std::int32_t a, std::int32_t b) noexcept {
    const std::int32_t n = b - a;
    if (n < 2) return;
    const stripe_point& p1 = at(a).point;
    const stripe_point& p2 = at(b).point;
    for (std::int32_t i = 1; i < n; ++i) {
      slot& s = at(a + i);
      s.point.x = subpixel::from_q8(detail::lerp_round(p1.x.q8, p2.x.q8, i, n));
      s.point.peak = static_cast<std::uint16_t>(detail::lerp_round(p1.peak, p2.peak, i, n));
      s.point.width_px = 0;
      s.point.source = point_source::interpolated;
      s.state = mark::kept;
      ++counts_.interpolated_points;
    }
  }

  template <typename Sink>
  void emit_one(Sink& sink) noexcept {
    const slot& s = at(next_out_);
    RIDGELINE_ASSERT(s.state != mark::pending);
    sink(next_out_, s.state == mark::kept ? s.point : stripe_point{});
    ++next_out_;
  }

  slot ring_[ring_lines];
  std::int32_t min_run_ = 5;
  std::int32_t max_gap_ = 4;
  std::int32_t jump_q8_ = 3 * 256;
  std::int32_t next_in_ = 0;
  std::int32_t next_out_ = 0;
  run main_{};
  run suspect_{};
  screening_counts counts_{};
};

}  // namespace ridgeline

#endif  // RIDGELINE_EXTRACT_SCREENING_HPP
