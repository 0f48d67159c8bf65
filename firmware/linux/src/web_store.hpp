// ridgeline-head: what the web page (web_server.hpp) shows, as snapshots, and its way in to the
// command path. The head's thread publishes (the latest profile, the last scan's map and
// regions, the health counters, the settings) into storage allocated in open(), so publishing
// never allocates; the HTTP thread copies a snapshot out under the same mutex and formats it
// on its own time. A profile is published with try_lock: when the HTTP thread holds the lock
// the profile is skipped and counted (profiles_skipped), the head never waits for a browser.
//
// Commands from the page take the wire protocol's path: the HTTP thread puts a command payload
// (proto/command.hpp) into a one-slot mailbox and waits; the head's thread, once per loop
// (serve), hands it to the same command_handler the TCP and serial links use and posts the
// reply frame back. The HTTP thread never touches the head's state.
#ifndef RIDGELINE_HEAD_WEB_STORE_HPP
#define RIDGELINE_HEAD_WEB_STORE_HPP

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

#include "ridgeline/calib/profile_point.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/head/head.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "links.hpp"

namespace ridgeline::head {

/// The latest profile, as sent (um; z_um == depth_invalid_um where the line had no point).
struct web_profile {
  bool present = false;
  std::uint32_t sequence = 0;
  std::uint64_t timestamp_ns = 0;
  std::uint32_t exposure_us = 0;
  std::vector<profile_point_um> points;  ///< resized to the count by copy_profile
};

/// The last completed scan.
struct web_scan {
  bool present = false;
  std::uint32_t scan_id = 0;
  std::uint32_t frame_count = 0;
  bool levelled = false;  ///< the cells are heights above the datum plane (else the map as built)
  bool measured = false;  ///< the regions were measured (a measurement message was sent)
  double true_volume_mm3 = -1.0;  ///< the simulator's (< 0: unknown)
  std::int32_t width_cells = 0, height_cells = 0, dx_um = 0, dy_um = 0, x0_um = 0, y0_um = 0;
  std::vector<std::int32_t> cells;                  ///< row-major, width * height; depth_invalid_um: no data
  std::vector<proto::region_measurement> regions;  ///< as in the measurement message
};

/// Counters for the health endpoint: the head's, the last health message's, and the store's own.
struct web_health {
  head_counters counters{};
  proto::health_message last_health{};  ///< the last one sent (uptime etc.)
  bool health_present = false;
  std::uint64_t profiles_published = 0;
  std::uint64_t profiles_skipped = 0;  ///< the HTTP thread held the lock: the page missed that one
  std::uint64_t web_commands = 0;
  std::uint64_t web_commands_timed_out = 0;
};

/// The settings the page shows and edits.
struct web_settings {
  proto::sensor_settings settings{};
  proto::command_limits limits{};
};

/// What submit() did.
enum class web_submit { ok, timed_out, closed };

class web_store {
 public:
  /// Allocates for profiles of up to max_points points, maps of up to max_cells cells and up to
  /// max_regions regions.
  void open(std::size_t max_points, std::size_t max_cells, std::size_t max_regions);

  // ---- the head's thread (no allocation; profile: never waits)
  /// The counters are copied too (the page's health numbers move with the profiles).
  void publish_profile(const proto::profile_header& h, const profile_point_um* points, std::size_t count,
                       const head_counters& c) noexcept;
  /// The scan's map (its cells beyond max_cells are left out: width and height are then 0) and
  /// regions[0, region_count) (at most max_regions kept).
  void publish_scan(std::uint32_t scan_id, std::uint32_t frame_count, bool levelled, bool measured,
                    double true_volume_mm3, const depth_map& map, const proto::region_measurement* regions,
                    std::size_t region_count) noexcept;
  void publish_health(const proto::health_message& h, const head_counters& c) noexcept;
  void publish_settings(const proto::sensor_settings& s, const proto::command_limits& l) noexcept;
  /// Runs a command the HTTP thread waits for, if any, through `handler`; returns at once
  /// otherwise (one atomic load).
  void serve(command_handler& handler) noexcept;
  /// No more commands: a waiting submit() returns closed, later ones too.
  void close() noexcept;

  // ---- the HTTP thread
  void copy_profile(web_profile& out);
  void copy_scan(web_scan& out, bool with_cells);
  web_health health();
  web_settings settings();
  /// Hands payload[0, bytes) to the head's thread and waits up to timeout_ms for the reply
  /// frame (reply[0, reply_bytes), 0 when the head encoded none).
  web_submit submit(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply, std::size_t capacity,
                    std::size_t& reply_bytes, int timeout_ms);

 private:
  std::mutex profile_m_;
  web_profile profile_;
  std::size_t profile_count_ = 0;
  std::uint64_t profiles_published_ = 0;
  std::atomic<std::uint64_t> profiles_skipped_{0};

  std::mutex scan_m_;
  web_scan scan_;
  std::size_t cell_count_ = 0, region_count_ = 0;

  std::mutex state_m_;
  web_health health_;
  web_settings settings_;

  // The command mailbox: one command at a time.
  std::mutex cmd_m_;
  std::condition_variable cmd_cv_;
  std::mutex submit_m_;  // one submit() at a time
  std::atomic<bool> cmd_pending_{false};  // a command waits in the slot (read without the lock)
  enum class slot { empty, waiting, taken, done } slot_ = slot::empty;
  bool closed_ = false;
  std::uint8_t cmd_payload_[64] = {};
  std::size_t cmd_bytes_ = 0;
  std::uint8_t cmd_reply_[512] = {};
  std::size_t cmd_reply_bytes_ = 0;
  std::uint64_t web_commands_ = 0, web_commands_timed_out_ = 0;  // under cmd_m_
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_WEB_STORE_HPP
