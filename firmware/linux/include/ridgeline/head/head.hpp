// ridgeline-head: the Linux sensor head firmware as a class, so that the executable
// (src/main.cpp), the benchmark (benchmarks/head/) and tests run the same code.
//
// One thread drives everything: the trigger (free-run timer, GPIO edge, encoder position), the
// frame source (simulator, folder of PGM frames, V4L2), the measuring chain of
// measure/scan_volume.hpp (extraction, mapping, depth map per frame; datum plane,
// segmentation, volumes per scan), the sinks (port::tcp_server, port::uart: whole frames
// queued, a slow client loses whole frames, never stalls the head), commands from any client
// and health messages. Everything is allocated in open(); the per-frame path does not allocate
// (the folder source excepted: it reads one file per frame).
//
// Errors are values: open() and the option setters return the host's io::outcome (a status code
// and a sentence for a person).
#ifndef RIDGELINE_HEAD_HEAD_HPP
#define RIDGELINE_HEAD_HEAD_HPP

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/extract/reflection.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/measure/scan_plan.hpp"

namespace ridgeline::head {

inline constexpr std::uint16_t firmware_major = 0;
inline constexpr std::uint16_t firmware_minor = 1;
inline constexpr std::uint16_t firmware_patch = 0;

/// The scan settings of a head before any option: the library's (scan_settings), with the
/// stripe along the image columns and K automatic (from each frame's noise and contrast).
inline scan_settings head_scan_defaults() noexcept {
  scan_settings s;
  s.extraction.axis = stripe_axis::cols;
  s.extraction.k_mode = threshold_mode::automatic;
  return s;
}

/// Every setting of the head. The names in comments are the configuration-file keys and the
/// flags (--KEY VALUE); `ridgeline-head --help` lists them with their defaults.
struct head_options {
  std::string source = "sim";           ///< source: sim | v4l2:/dev/videoN | folder:DIR (frame_<n>.pgm)
  std::string sim_part = "straight";    ///< sim-part: straight | curved | annular | dots
  double sim_pitch_mm = 0.2;            ///< sim-pitch-mm: part travel per simulated frame
  double sim_reflection = 0.0;          ///< sim-reflection: the transparent parts' reflection, 0..1 (0: off)
  std::uint64_t sim_seed = 1;           ///< sim-seed: noise seed of scan 0 (scan k: seed + k)
  bool sim_prerender = false;           ///< sim-prerender: render one scan at start and replay it
  std::string tcp;                      ///< tcp: HOST:PORT to listen on (PORT 0: ephemeral); empty: none
  std::string serial;                   ///< serial: a tty or pty slave; empty: none
  std::uint32_t baud = 115200;          ///< baud
  std::string calib_path;               ///< calib: calibration JSON or blob (default for sim: its exact one)
  std::string trigger = "free-run";     ///< trigger: free-run | gpio:CHIP:LINE | encoder:CHIP:A:B
  std::uint32_t period_us = 10000;      ///< period-us: free-run period
  std::uint32_t encoder_divider = 1;    ///< encoder-divider: a profile every N encoder counts
  double encoder_um_per_count = 1.0;    ///< encoder-um: travel per encoder count, um
  double pitch_mm = 0.2;                ///< pitch-mm: travel per profile (not sim: the sim's pitch is sim-pitch-mm)
  std::int32_t scan_frames = 0;         ///< scan-frames: frames per scan (0: the source's: sim, folder)
  /// The scan's rules, the library's defaults and ranges (measure/scan_plan.hpp) but with the
  /// stripe along the image columns and K automatic (head_scan_defaults): cell-um (cell_um),
  /// threshold-um, min-area-mm2, rim-cells (rim_margin_cells), datum-ring-cells, max-gap-um,
  /// material (transparent), policy (extraction.policy, policy_given), reflection-side
  /// (reflection, reflection_given), centre (extraction.centre), k (extraction.k_mode and
  /// gradient_threshold_dn). Its pitch_um and encoder scale are the setup's (pitch-mm or
  /// sim-pitch-mm, encoder-um), not read from here.
  scan_settings scan = head_scan_defaults();
  std::uint32_t exposure_us = 1000;     ///< exposure-us: initial exposure
  std::uint32_t health_ms = 1000;       ///< health-ms: health message period
  std::uint32_t max_clients = 4;        ///< max-clients
  std::uint32_t queue_kb = 1024;        ///< queue-kb: transmit queue per client / of the UART, KiB
  std::uint32_t serial_number = 1;      ///< serial-number (read_version)
  bool start_stopped = false;           ///< stopped: wait for a start command
  std::int64_t max_scans = 0;           ///< max-scans: exit after this many scans (0: run until stopped)
  std::string ready_file;               ///< ready-file: written ("tcp_port=N") once listening
  bool quiet = false;                   ///< quiet: no per-scan line on stderr
  std::string preview_dir;              ///< preview-dir: a picture per scan, DIR/scan_<id>.png (empty: none)
};

/// Applies one setting by its key ("source", "tcp", ...): success, or invalid_argument (a bad
/// value, an unknown key) with the sentence.
io::outcome apply_option(const std::string& key, const std::string& value, head_options& o);
/// Applies a configuration file's text: `key = value` lines, `#` comments, blank lines.
/// Errors name the line ("line 3: unknown key 'x'").
io::outcome apply_config_text(const std::string& text, head_options& o);
/// The help text of the executable.
const char* usage_text() noexcept;

/// What the head did since open().
struct head_counters {
  std::uint64_t frames = 0;             ///< frames captured
  std::uint64_t frames_dropped = 0;     ///< reported by the source
  std::uint64_t frames_failed = 0;      ///< refused by the chain
  std::uint64_t profiles_sent = 0;
  std::uint64_t profile_bytes = 0;      ///< encoded profile bytes (each counted once, not per client)
  std::uint64_t scans_completed = 0;
  std::uint64_t scans_unmeasured = 0;   ///< completed but the per-scan measurement failed
  std::uint64_t commands = 0;
  std::uint64_t commands_refused = 0;
  std::uint64_t health_sent = 0;
  std::int64_t render_ns = 0;           ///< time in the frame source (the simulator's rendering)
  std::int64_t chain_ns = 0;            ///< time in push_frame (extraction, mapping, map)
  std::int64_t send_ns = 0;             ///< encode and queue to the sinks
  std::int64_t finish_ns = 0;           ///< per-scan finish (plane, segmentation, volumes)
};

class head {
 public:
  head();
  ~head();
  head(const head&) = delete;
  head& operator=(const head&) = delete;

  /// Sets everything up (source, calibration, chain, sinks): success, or the failing step's code and
  /// sentence.
  io::outcome open(const head_options& o);
  /// Runs until `stop` becomes true (a signal handler's flag) or max_scans scans are done:
  /// the frame in progress is finished, then the transmit queues are flushed for at most
  /// flush_timeout_ms and everything is closed. Returns 0, or 1 after a device failure
  /// (message on stderr).
  int run(const std::atomic<bool>& stop, std::uint32_t flush_timeout_ms = 2000);

  /// The TCP port bound (0 without TCP).
  std::uint16_t tcp_port() const noexcept;
  const head_counters& counters() const noexcept;
  /// The simulator's exact volume of one scan's part, mm^3 (0 for other sources).
  double true_volume_mm3() const noexcept;
  /// Frames per scan.
  std::int32_t scan_frames() const noexcept;
  /// Keeps a copy of each scan's depth map as built from its profiles, before it is levelled
  /// (the map a receiver rebuilds from the profiles and the scan-end's rules), for tests that
  /// compare the two. Call before run(); costs one copy of the map per scan.
  void keep_built_maps(bool on) noexcept;
  /// The last scan's map as built (an empty map before the first scan, or without
  /// keep_built_maps). Read it only while run() is not running.
  const depth_map& built_map() const noexcept;

  struct impl;

 private:
  std::unique_ptr<impl> impl_;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_HEAD_HPP
