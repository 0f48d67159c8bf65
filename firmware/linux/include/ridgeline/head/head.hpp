// ridgeline-head: the Linux sensor head firmware as a class, so that the executable
// (src/main.cpp), the benchmark (benchmarks/head/) and tests run the same code.
//
// Three threads (firmware/linux/README.md "Threads"): the acquisition thread runs the trigger
// (free-run timer, GPIO edge, encoder position) and the frame source (simulator, folder of PGM
// frames, V4L2) and copies each frame into a bounded queue; the processing thread (the caller
// of run()) runs the per-frame chain of measure/scan_volume.hpp (extraction, mapping, depth
// map), encodes and sends the profiles and owns the links (port::tcp_server, port::uart: whole
// frames queued, a slow client loses whole frames, never stalls the head), the commands and the
// health messages; the analysis thread measures each finished scan (datum plane,
// segmentation, volumes) on the second of two depth maps while the next scan fills the other.
// Nothing waits on a later stage: a full queue drops the frame, a busy analysis leaves the scan
// unmeasured, and both are counted (head_counters). Everything is allocated in open(); the
// per-frame path does not allocate (the folder source excepted: it reads one file per frame).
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
  int sim_bits = 8;                     ///< sim-bits: the simulator's bit depth, 8 | 10 | 12 | 16
  std::string pixel_format = "GREY";    ///< pixel-format: V4L2 format, GREY | Y10 | Y12 | Y16 | auto
  bool k_given = false;                 ///< k: a fixed K was given (in the frame's DN; else 12 x 2^(bits - 8))
  std::string tcp;                      ///< tcp: HOST:PORT to listen on (PORT 0: ephemeral); empty: none
  std::string http;                     ///< http: HOST:PORT of the web page (PORT 0: ephemeral); empty: none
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
  std::uint32_t frame_queue = 64;       ///< frame-queue: frames between acquisition and processing
  /// rt-priority: SCHED_FIFO priority of the acquisition thread, 1..99 (0, the default: the
  /// normal scheduler), and from 2 up of the processing (the thread that calls run(), for as
  /// long as run() runs) at one less. A late wake-up of more than 16 periods skips free-run
  /// ticks (ticks_skipped); under load a real-time acquisition wakes on time, and a real-time
  /// processing is not preempted by the analysis or a receiver on the same machine. Refused by
  /// the system (no CAP_SYS_NICE, no RT budget): said once on stderr, the head goes on without it.
  std::uint32_t rt_priority = 0;
  /// analysis-wait-frames: a scan ending while the previous scan's analysis runs waits for it
  /// while fewer frames than this are queued (0: never waits, the scan goes out unmeasured)
  std::uint32_t analysis_wait_frames = 0;
  std::int32_t sim_width_px = 640;      ///< sim-width-px: the simulator's frame width
  std::int32_t sim_height_px = 480;     ///< sim-height-px: its rows (below 3/4 of the width: a window on the line)
  std::uint32_t serial_number = 1;      ///< serial-number (read_version)
  bool start_stopped = false;           ///< stopped: wait for a start command
  std::int64_t max_scans = 0;           ///< max-scans: exit after this many scans (0: run until stopped)
  std::string ready_file;               ///< ready-file: written ("tcp_port=N", "http_port=N") once listening
  bool quiet = false;                   ///< quiet: no per-scan line on stderr
  std::string preview_dir;              ///< preview-dir: a picture per scan, DIR/scan_<id>.png (empty: none)
  /// profile-format: xz (false, the default: X and Z per point) | z (true: Z only, on uniform X
  /// samples z_pitch_um apart, about half the bytes: docs/protocol.md 9a).
  bool z_only_profiles = false;
  /// z-pitch-um: the Z-only samples' pitch (0, the default: the sensor's lateral sampling at
  /// the datum, scan_session.hpp auto_z_pitch_um).
  std::int32_t z_pitch_um = 0;
};

/// Applies one setting by its key ("source", "tcp", ...): success, or invalid_argument (a bad
/// value, an unknown key) with the sentence.
io::outcome apply_option(const std::string& key, const std::string& value, head_options& o);
/// Applies a configuration file's text: `key = value` lines, `#` comments, blank lines.
/// Errors name the line ("line 3: unknown key 'x'").
io::outcome apply_config_text(const std::string& text, head_options& o);
/// The help text of the executable.
const char* usage_text() noexcept;

/// A count one thread writes and any thread reads while the head runs (a relaxed atomic;
/// copied and compared as its value).
template <typename T>
class head_count {
 public:
  head_count(T v = 0) noexcept : v_(v) {}  // NOLINT: a count reads as its value
  head_count(const head_count& o) noexcept : v_(o.load()) {}
  head_count& operator=(const head_count& o) noexcept {
    v_.store(o.load(), std::memory_order_relaxed);
    return *this;
  }
  T load() const noexcept { return v_.load(std::memory_order_relaxed); }
  operator T() const noexcept { return load(); }  // NOLINT
  head_count& operator++() noexcept {
    v_.fetch_add(1, std::memory_order_relaxed);
    return *this;
  }
  head_count& operator+=(T d) noexcept {
    v_.fetch_add(d, std::memory_order_relaxed);
    return *this;
  }

 private:
  std::atomic<T> v_;
};

/// What the head did since open(). Each stage counts what it got and what became of it; once
/// the head is idle (nothing queued, no analysis running) every frame captured is accounted for:
///   captured = frames + frames_dropped + frames_unreadable   (the source's frames, lost or not)
///   acquisition: frames = frames_queued + frames_queue_full
///   processing:  frames_queued = frames_processed + frames_failed + frames_unsent
///   so captured = frames_processed + (frames_dropped + frames_unreadable + frames_queue_full
///                                     + frames_failed + frames_unsent)
///   analysis:    scans_completed = scans_measured + scans_unmeasured
///                (scans_analysis_busy of the unmeasured were not analysed at all).
/// While it runs, the differences are the frames in flight. The health message reports every
/// term (firmware/linux/README.md "Counters").
struct head_counters {
  using count = head_count<std::uint64_t>;
  using time_ns = head_count<std::int64_t>;
  // The acquisition thread.
  count frames;                ///< frames the source delivered
  count frames_dropped;        ///< lost by the source before delivery (its dropped_before), and skipped ones
  /// Of frames_dropped: a self-paced camera's frames under an edge or encoder trigger that no
  /// edge took (made before an edge's, or after it and before the next edge's), released by the
  /// head or dropped by the driver (firmware/linux/README.md "What it does").
  count frames_skipped;
  /// Edges (or encoder steps) whose frame, the camera's first exposed at or after the edge, did
  /// not come within the bounded wait (the camera stopped or stalled): no frame, the edge's
  /// place in the scan is kept as a lost frame (a missing sequence, not in frames_dropped).
  count edge_timeouts;
  count frames_unreadable;     ///< frames the source could not read (a file that is not a frame)
  /// Free-run ticks of a source the head paces (the simulator, a folder) skipped because the
  /// acquisition woke more than trigger_scheduler::catch_up_ticks (16) periods late: those
  /// frames were never made, so nothing of a scan is lost, but the rate is below the period's
  /// (not in the balance).
  count ticks_skipped;
  count frames_queued;         ///< delivered frames handed to the processing
  count frames_queue_full;     ///< delivered frames dropped: the frame queue was full
  // The processing thread.
  count frames_processed;      ///< profile sent, the chain took the frame
  count frames_failed;         ///< refused by the chain (its profile is sent empty; not in the map)
  count frames_unsent;         ///< the profile could not be encoded (nothing sent)
  count profiles_sent;
  count profile_bytes;         ///< encoded profile bytes (each counted once, not per client)
  count scans_completed;       ///< scan-ends sent
  count scans_measured;        ///< of those, with their measurement
  count scans_unmeasured;      ///< completed but not measured (the analysis failed or was busy)
  count scans_analysis_busy;   ///< of the unmeasured: the previous scan's analysis was still running
  count scans_analysis_waited; ///< scan ends that waited for the analysis (analysis-wait-frames)
  count frames_lost_in_analysis;  ///< frames lost (any reason at acquisition) while an analysis ran
  count commands;
  count commands_refused;
  count health_sent;
  time_ns render_ns;           ///< time in the frame source (the simulator's rendering)
  time_ns chain_ns;            ///< time in push_frame (extraction, mapping, map)
  time_ns send_ns;             ///< encode and queue to the sinks
  time_ns finish_ns;           ///< per-scan analysis (plane, segmentation, volumes), on its thread
  time_ns analysis_wait_ns;    ///< the processing's waits for the analysis (analysis-wait-frames)
  time_ns first_profile_ns;    ///< monotonic time the first profile was sent (0: none yet)
  time_ns last_profile_ns;     ///< monotonic time the latest profile was sent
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
  /// The web page's port bound (0 without --http).
  std::uint16_t http_port() const noexcept;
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
  friend struct head_test_access;  // head_testing.hpp: a test's own source and trigger
  std::unique_ptr<impl> impl_;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_HEAD_HPP
