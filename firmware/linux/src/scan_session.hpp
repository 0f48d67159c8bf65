// ridgeline-head: one scan after another, turned into messages. The per-frame chain
// (measure/scan_volume.hpp: extraction, mapping, the depth map from the points as they are
// sent), the sequence and scan numbering, and per scan the measurement and the scan-end
// message with the map's rules (proto/scan_map.hpp); every encoded frame goes to one
// port::message_sink. No sockets, no clock of its own beyond timing counters: a test feeds it
// frames and reads the messages (tests/firmware/scan_session_test.cpp).
//
// Two threads: the caller's (push_frame, poll_results and every other call; the only one that
// touches the sink) and the analysis thread the session starts in open(). There are two depth
// maps: at a scan's end the finished map goes to the analysis thread (datum plane,
// segmentation, volumes) and the next scan fills the other one. The analysis encodes the
// measurement and the scan-end; the caller sends them at its next push_frame or poll_results,
// so a scan's measurement and scan-end come after some profiles of the next scan (receivers
// match them by first_sequence, docs/protocol.md "Scan end"). When a scan ends while the
// analysis of the one before is still running, the caller does not wait: the scan goes out
// without a measurement (counted: scans_analysis_busy), its scan-end right after the analysed
// scan's (so that scan-ends keep the scans' order), and its map is reused, unless
// the caller lets it wait (set_wait_callback: the head, while its frame queue has room).
#ifndef RIDGELINE_HEAD_SCAN_SESSION_HPP
#define RIDGELINE_HEAD_SCAN_SESSION_HPP

#include <sched.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/head/head.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "frame.hpp"

namespace ridgeline::head {

class preview_writer;

/// The widest depth map a session holds, cells.
inline constexpr std::int32_t max_map_width_cells = 2048;
/// The most points of one profile (one per image line).
inline constexpr std::size_t max_line_points = 4096;

class web_store;

/// What a scan session measures and how it places the profiles.
struct scan_session_config {
  calib::sensor_calibration cal{};
  /// The chain: extraction (its thresholds are the session's until set_thresholds), the depth
  /// builder's rules (depth: trigger pitch or encoder scale, gaps, direction), segmentation,
  /// volumes.
  scan_volume_config chain{};
  /// The depth map: one row per frame of the scan.
  std::int32_t map_x0_um = 0;
  std::int32_t map_width_cells = 0;
  std::int32_t cell_x_um = 100;
  std::int32_t row_um = 200;
  std::int32_t frames_per_scan = 0;
  /// Placement: encoder counts with trigger_mode::encoder, else the frame's index in the scan.
  proto::trigger_mode trigger = proto::trigger_mode::free_run;
  /// The frames' significant bits: 8 (8-bit frames, head_frame::image8) or 9..16 (image16).
  /// The session allocates the chain of that pixel type only; the chain's levels (K, its
  /// lower bound, the saturation level) are in DN of this depth.
  int bit_depth = 8;
  /// A simulator's exact volume of each scan, sent in the scan-end (mm^3; < 0: unknown).
  double true_volume_mm3 = -1.0;
  bool quiet = true;  ///< no per-scan line on stderr
  std::string preview_dir;  ///< not empty: a picture per scan there (preview_writer.hpp)
  /// Z-only profiles (proto/profile_row.hpp): each profile resampled onto samples z_pitch_um
  /// apart from map_x0_um (the depth builder's rules), sent without X, and the map built from
  /// the samples as sent (gap rule: the pitch, proto::z_map_config).
  bool z_only_profiles = false;
  /// The Z-only pitch, um; 0: the map's cell (the samples are the map's rows).
  std::int32_t z_pitch_um = 0;
  /// The analysis thread at scan_session::analysis_policy (SCHED_BATCH) and analysis_nice;
  /// false: SCHED_OTHER at analysis_nice. make_session_config gives false when the processing
  /// is real-time (head_options::rt_priority >= 2), where SCHED_BATCH left more scans
  /// unmeasured (bench_head: firmware/linux/README.md "Threads").
  bool analysis_batch = true;
};

/// The session of the head's options (head_options: cell size, segmentation, material, policy,
/// K, gaps) over the platform the calibration sees: X from calib::platform_x_range_mm, one row
/// of pitch_um per frame (at least 1 um with the encoder), positions by pitch_um per frame or
/// encoder_um_per_count. true_volume_mm3 stays unknown. The Z-only pitch is o.z_pitch_um, or
/// with 0 the sensor's lateral sampling at the datum (auto_z_pitch_um). Frames of `bit_depth` bits (1..16):
/// the levels in DN of that depth, K (unless --k gave one: o.k_given) and automatic K's lower
/// bound the 8-bit ones x 2^(bits - 8). io::outcome: success or the error.
io::outcome make_session_config(const head_options& o, const calib::sensor_calibration& cal, std::int32_t pitch_um,
                                std::int32_t frames_per_scan, proto::trigger_mode trigger, scan_session_config& out,
                                int bit_depth = 8);

/// The sensor's own lateral sampling at the datum, whole um (>= 1): per image line (a row with
/// stripe_axis::rows, a column with cols: one point each) the world X where the stripe lies on
/// a flat platform (its laser-plane point at world Z = 0), their extent over the lines that see
/// it, minus one, rounded. 0 when fewer than two lines see the platform under the laser.
std::int32_t auto_z_pitch_um(const calib::sensor_calibration& cal, stripe_axis axis) noexcept;

/// Bytes the session's chain takes for frames of `bit_depth` bits (the 8 or the 16-bit one).
std::size_t chain_bytes(int bit_depth) noexcept;

/// One frame as the session needs it.
struct frame_meta {
  std::int64_t timestamp_ns = 0;   ///< start of exposure (or the trigger's time), CLOCK_MONOTONIC ns
  std::int64_t encoder_count = 0;  ///< the encoder position (read with trigger_mode::encoder only)
  std::uint32_t exposure_us = 0;   ///< the exposure reported in the profile
};

/// What push_frame did.
struct frame_outcome {
  status chain = status::ok;  ///< the chain's status for the frame (ok, or why it was refused)
  bool scan_ended = false;    ///< the frame was the scan's last: the scan went to the analysis (or out unmeasured)
};

class scan_session {
 public:
  /// The scheduling of the analysis thread: SCHED_BATCH at nice 5, below the acquisition and
  /// the processing (firmware/linux/README.md "Threads"; scan_session_config::analysis_batch).
  static constexpr int analysis_policy = SCHED_BATCH;
  static constexpr int analysis_nice = 5;
  scan_session();
  ~scan_session();
  scan_session(const scan_session&) = delete;
  scan_session& operator=(const scan_session&) = delete;

  /// Allocates the chain and the map and checks the configuration (the chain's begin()).
  /// io::outcome: success or the error. Messages go to `sink`, counts to `counters` (both outlive the
  /// session).
  io::outcome open(const scan_session_config& c, port::message_sink& sink, head_counters& counters);

  /// One frame: a profile message, and at the scan's last frame the scan to the analysis
  /// thread (its measurement and scan-end follow, poll_results). A frame when no scan is
  /// active starts one (thresholds set since are applied then). Returns io_error when the
  /// chain refuses the new thresholds at a scan start (nothing is sent: the head stops),
  /// bad_format for a frame of another pixel width (8 / 16 bits) or depth than the session's
  /// bit_depth (nothing is sent), else ok with the outcome.
  result<frame_outcome> push_frame(const head_frame& frame, const frame_meta& m) noexcept;
  result<frame_outcome> push_frame(image_view<std::uint8_t> frame, const frame_meta& m) noexcept {
    return push_frame(head_frame::of(frame), m);
  }
  result<frame_outcome> push_frame(image_view<std::uint16_t> frame, const frame_meta& m) noexcept {
    return push_frame(head_frame::of(frame), m);
  }
  /// The frames' bit depth the session was opened for.
  int bit_depth() const noexcept;
  /// The largest level in the frames' DN (2^bit_depth - 1): the protocol's max_level_dn.
  std::uint16_t max_level_dn() const noexcept { return static_cast<std::uint16_t>(full_scale_dn_of(bit_depth())); }
  /// Frames lost before the next frame pushed (reported in its profile, dropped_frames_before).
  /// They keep their places: each takes a sequence number and a row (position) of the scan,
  /// so a lost frame is a missing sequence and an empty (gap-filled) row, and the scans keep
  /// the source's boundaries. A scan whose last frames were lost ends at the next frame pushed
  /// (or at end_lost_scan()).
  void note_dropped(std::uint64_t frames) noexcept { pending_dropped_ += frames; }
  /// Frames reported in the next profile (frames_dropped) that keep no places: a self-paced
  /// camera's frames between two trigger edges, which no edge asked for.
  void note_skipped(std::uint64_t frames) noexcept { pending_skipped_ += frames; }
  /// Ends the scan in progress when the frames noted lost reach its end (the source stopped
  /// after them): its scan-end goes out as for a whole scan. true when it ended one.
  bool end_lost_scan() noexcept;

  /// Sends what the analysis thread finished (the measurement and the scan-end of a scan), if
  /// anything; push_frame does too. The number of scans whose results were sent. Without
  /// wait_for_worker it never blocks on the analysis thread (a results flag read first, then
  /// a try_lock: the thread may hold the lock preempted at a lower priority, and the
  /// processing polls at every frame); results it misses so are sent at the next call.
  std::size_t poll_results(bool wait_for_worker = false) noexcept;
  /// Waits up to timeout_ns for the analysis thread to finish what it was given, then sends
  /// it (poll_results). true when nothing is left to analyse.
  bool finish_analysis(std::int64_t timeout_ns) noexcept;
  /// Called from the analysis thread each time a result is ready (e.g. to wake the caller's
  /// wait); set before the first frame.
  void set_result_callback(void (*fn)(void*), void* ctx) noexcept {
    notify_ = fn;
    notify_ctx_ = ctx;
  }
  /// How long a scan's end may wait for the analysis of the scan before: while fn(ctx) is
  /// true (the head: while its frame queue has room for more frames, --analysis-wait-frames).
  /// Without it (the default) a scan ending while the analysis is busy goes out unmeasured
  /// (after the analysed scan's end). Counted either way: scans_analysis_waited, analysis_wait_ns, scans_analysis_busy.
  void set_wait_callback(bool (*fn)(void*), void* ctx) noexcept {
    may_wait_ = fn;
    may_wait_ctx_ = ctx;
  }
  /// True while the analysis thread has a scan (any thread may ask).
  bool analysing() const noexcept { return analysing_.load(std::memory_order_relaxed); }
  /// For tests: while held, the analysis thread starts nothing new (a scan ending meanwhile
  /// finds it busy).
  void hold_analysis(bool on) noexcept;
  /// Scans ended whose scan-end is not yet sent: handed to the analysis thread, or unmeasured
  /// and waiting for the analysed scan before them.
  std::size_t analyses_in_flight() const noexcept;
  /// The scan in progress is dropped: no scan-end, receivers drop it; the next frame starts a
  /// new scan.
  void abandon() noexcept { active_ = false; }
  bool scan_active() const noexcept { return active_; }

  /// The thresholds in use (those of the next scan once set_thresholds was called).
  proto::extraction_thresholds thresholds() const noexcept;
  /// ok when the extractor takes `t` (its own rules beyond the protocol's ranges), else
  /// invalid_argument; nothing changes.
  status check_thresholds(const proto::extraction_thresholds& t) const noexcept;
  /// `t` for the scans from the next one on. A K other than the one thresholds() reports
  /// makes K fixed (with automatic K it reports the fixed K that automatic replaces).
  void set_thresholds(const proto::extraction_thresholds& t) noexcept;

  /// Keeps a copy of each analysed scan's map as built, before levelling (head::keep_built_maps;
  /// a scan left unmeasured because the analysis was busy is not kept). Read built_map() only
  /// after finish_analysis().
  void keep_built_maps(bool on) noexcept { keep_built_ = on; }
  const depth_map& built_map() const noexcept { return built_map_; }
  /// Publishes each profile and each scan's map and results there too (the web page).
  void set_web_store(web_store* w) noexcept { web_ = w; }
  /// The preview pictures' writer (null without scan_session_config::preview_dir).
  preview_writer* previews() noexcept { return preview_.get(); }

 private:
  void end_scan() noexcept;
  void analysis_loop() noexcept;
  void send_unmeasured(const proto::scan_end_message& e) noexcept;
  struct state;
  struct worker;
  std::unique_ptr<state> s_;
  std::unique_ptr<worker> w_;
  void (*notify_)(void*) = nullptr;
  void* notify_ctx_ = nullptr;
  bool (*may_wait_)(void*) = nullptr;
  void* may_wait_ctx_ = nullptr;
  std::atomic<bool> analysing_{false};
  port::message_sink* sink_ = nullptr;
  head_counters* counters_ = nullptr;
  bool active_ = false;
  bool keep_built_ = false;
  std::uint64_t pending_dropped_ = 0;
  std::uint64_t pending_skipped_ = 0;
  depth_map built_map_{};
  web_store* web_ = nullptr;
  std::unique_ptr<preview_writer> preview_;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_SCAN_SESSION_HPP
