// ridgeline-head: one scan after another, turned into messages. The per-frame chain
// (measure/scan_volume.hpp: extraction, mapping, the depth map from the points as they are
// sent), the sequence and scan numbering, and per scan the measurement and the scan-end
// message with the map's rules (proto/scan_map.hpp); every encoded frame goes to one
// port::message_sink. No sockets, no clock of its own beyond timing counters: a test feeds it
// frames and reads the messages (tests/firmware/scan_session_test.cpp).
#ifndef RIDGELINE_HEAD_SCAN_SESSION_HPP
#define RIDGELINE_HEAD_SCAN_SESSION_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/head/head.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/protocol.hpp"

namespace ridgeline::head {

class preview_writer;

/// The widest depth map a session holds, cells.
inline constexpr std::int32_t max_map_width_cells = 2048;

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
  /// A simulator's exact volume of each scan, sent in the scan-end (mm^3; < 0: unknown).
  double true_volume_mm3 = -1.0;
  bool quiet = true;  ///< no per-scan line on stderr
  std::string preview_dir;  ///< not empty: a picture per scan there (preview_writer.hpp)
};

/// The session of the head's options (head_options: cell size, segmentation, material, policy,
/// K, gaps) over the platform the calibration sees: X from calib::platform_x_range_mm, one row
/// of pitch_um per frame (at least 1 um with the encoder), positions by pitch_um per frame or
/// encoder_um_per_count. true_volume_mm3 stays unknown. io::outcome: success or the error.
io::outcome make_session_config(const head_options& o, const calib::sensor_calibration& cal, std::int32_t pitch_um,
                                std::int32_t frames_per_scan, proto::trigger_mode trigger, scan_session_config& out);

/// One frame as the session needs it.
struct frame_meta {
  std::int64_t timestamp_ns = 0;   ///< start of exposure (or the trigger's time), CLOCK_MONOTONIC ns
  std::int64_t encoder_count = 0;  ///< the encoder position (read with trigger_mode::encoder only)
  std::uint32_t exposure_us = 0;   ///< the exposure reported in the profile
};

/// What push_frame did.
struct frame_outcome {
  status chain = status::ok;  ///< the chain's status for the frame (ok, or why it was refused)
  bool scan_ended = false;    ///< the frame was the scan's last: measurement and scan-end were sent
};

class scan_session {
 public:
  scan_session();
  ~scan_session();
  scan_session(const scan_session&) = delete;
  scan_session& operator=(const scan_session&) = delete;

  /// Allocates the chain and the map and checks the configuration (the chain's begin()).
  /// io::outcome: success or the error. Messages go to `sink`, counts to `counters` (both outlive the
  /// session).
  io::outcome open(const scan_session_config& c, port::message_sink& sink, head_counters& counters);

  /// One frame: a profile message, and at the scan's last frame the measurement and the
  /// scan-end. A frame when no scan is active starts one (thresholds set since are applied
  /// then). Returns io_error when the chain refuses the new thresholds at a scan start
  /// (nothing is sent: the head stops), else ok with the outcome.
  result<frame_outcome> push_frame(image_view<std::uint8_t> frame, const frame_meta& m) noexcept;
  /// Frames lost before the next profile (reported in it, frames_dropped).
  void note_dropped(std::uint64_t frames) noexcept { pending_dropped_ += frames; }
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

  /// Keeps a copy of each scan's map as built, before levelling (head::keep_built_maps).
  void keep_built_maps(bool on) noexcept { keep_built_ = on; }
  const depth_map& built_map() const noexcept { return built_map_; }
  /// The preview pictures' writer (null without scan_session_config::preview_dir).
  preview_writer* previews() noexcept { return preview_.get(); }

 private:
  void end_scan() noexcept;
  struct state;
  std::unique_ptr<state> s_;
  port::message_sink* sink_ = nullptr;
  head_counters* counters_ = nullptr;
  bool active_ = false;
  bool keep_built_ = false;
  std::uint64_t pending_dropped_ = 0;
  depth_map built_map_{};
  std::unique_ptr<preview_writer> preview_;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_SCAN_SESSION_HPP
