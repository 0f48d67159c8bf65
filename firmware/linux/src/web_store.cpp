// ridgeline-head: the web page's snapshots and command mailbox (web_store.hpp).
#include "web_store.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

namespace ridgeline::head {

void web_store::open(std::size_t max_points, std::size_t max_cells, std::size_t max_regions) {
  profile_.points.assign(max_points, profile_point_um{});
  scan_.cells.assign(max_cells, depth_invalid_um);
  scan_.regions.assign(max_regions, proto::region_measurement{});
}

void web_store::publish_profile(const proto::profile_header& h, const profile_point_um* points, std::size_t count,
                                const head_counters& c) noexcept {
  if (!profile_m_.try_lock()) {
    profiles_skipped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::size_t n = std::min(count, profile_.points.size());
  std::memcpy(profile_.points.data(), points, n * sizeof(profile_point_um));
  profile_count_ = n;
  profile_.present = true;
  profile_.sequence = h.sequence;
  profile_.timestamp_ns = h.timestamp_ns;
  profile_.exposure_us = h.exposure_us;
  ++profiles_published_;
  profile_m_.unlock();
  // The counters: the same rule, never wait.
  if (state_m_.try_lock()) {
    health_.counters = c;
    state_m_.unlock();
  }
}

void web_store::publish_scan(std::uint32_t scan_id, std::uint32_t frame_count, bool levelled, bool measured,
                             double true_volume_mm3, const depth_map& map, const proto::region_measurement* regions,
                             std::size_t region_count) noexcept {
  // Once per scan, so this one waits for the lock (the reader holds it for one copy).
  std::lock_guard<std::mutex> lock(scan_m_);
  scan_.present = true;
  scan_.scan_id = scan_id;
  scan_.frame_count = frame_count;
  scan_.levelled = levelled;
  scan_.measured = measured;
  scan_.true_volume_mm3 = true_volume_mm3;
  const std::size_t w = static_cast<std::size_t>(map.width_cells()), hgt = static_cast<std::size_t>(map.height_cells());
  if (w * hgt <= scan_.cells.size()) {
    for (std::size_t j = 0; j < hgt; ++j)
      std::memcpy(scan_.cells.data() + j * w, map.data() + j * static_cast<std::size_t>(map.stride_cells()),
                  w * sizeof(std::int32_t));
    scan_.width_cells = map.width_cells();
    scan_.height_cells = map.height_cells();
    cell_count_ = w * hgt;
  } else {
    scan_.width_cells = scan_.height_cells = 0;
    cell_count_ = 0;
  }
  scan_.dx_um = map.dx_um();
  scan_.dy_um = map.dy_um();
  scan_.x0_um = map.x0_um();
  scan_.y0_um = map.y0_um();
  region_count_ = std::min(region_count, scan_.regions.size());
  std::copy(regions, regions + region_count_, scan_.regions.begin());
}

void web_store::publish_health(const proto::health_message& h, const head_counters& c) noexcept {
  std::lock_guard<std::mutex> lock(state_m_);
  health_.last_health = h;
  health_.health_present = true;
  health_.counters = c;
}

void web_store::publish_settings(const proto::sensor_settings& s, const proto::command_limits& l) noexcept {
  std::lock_guard<std::mutex> lock(state_m_);
  settings_.settings = s;
  settings_.limits = l;
}

void web_store::serve(command_handler& handler) noexcept {
  if (!cmd_pending_.load(std::memory_order_acquire)) return;
  std::uint8_t payload[sizeof cmd_payload_];
  std::size_t bytes = 0;
  {
    std::lock_guard<std::mutex> lock(cmd_m_);
    if (slot_ != slot::waiting) return;
    slot_ = slot::taken;
    cmd_pending_.store(false, std::memory_order_relaxed);
    bytes = cmd_bytes_;
    std::memcpy(payload, cmd_payload_, bytes);
  }
  std::uint8_t reply[sizeof cmd_reply_];
  const std::size_t n = handler.handle(payload, bytes, reply, sizeof reply);
  {
    std::lock_guard<std::mutex> lock(cmd_m_);
    std::memcpy(cmd_reply_, reply, n);
    cmd_reply_bytes_ = n;
    slot_ = slot::done;
  }
  cmd_cv_.notify_all();
}

void web_store::close() noexcept {
  {
    std::lock_guard<std::mutex> lock(cmd_m_);
    closed_ = true;
  }
  cmd_cv_.notify_all();
}

void web_store::copy_profile(web_profile& out) {
  std::lock_guard<std::mutex> lock(profile_m_);
  out.present = profile_.present;
  out.sequence = profile_.sequence;
  out.timestamp_ns = profile_.timestamp_ns;
  out.exposure_us = profile_.exposure_us;
  out.points.assign(profile_.points.begin(), profile_.points.begin() + static_cast<std::ptrdiff_t>(profile_count_));
}

void web_store::copy_scan(web_scan& out, bool with_cells) {
  std::lock_guard<std::mutex> lock(scan_m_);
  out.present = scan_.present;
  out.scan_id = scan_.scan_id;
  out.frame_count = scan_.frame_count;
  out.levelled = scan_.levelled;
  out.measured = scan_.measured;
  out.true_volume_mm3 = scan_.true_volume_mm3;
  out.width_cells = scan_.width_cells;
  out.height_cells = scan_.height_cells;
  out.dx_um = scan_.dx_um;
  out.dy_um = scan_.dy_um;
  out.x0_um = scan_.x0_um;
  out.y0_um = scan_.y0_um;
  if (with_cells)
    out.cells.assign(scan_.cells.begin(), scan_.cells.begin() + static_cast<std::ptrdiff_t>(cell_count_));
  else
    out.cells.clear();
  out.regions.assign(scan_.regions.begin(), scan_.regions.begin() + static_cast<std::ptrdiff_t>(region_count_));
}

web_health web_store::health() {
  web_health h;
  {
    std::lock_guard<std::mutex> lock(state_m_);
    h = health_;
  }
  {
    std::lock_guard<std::mutex> lock(profile_m_);
    h.profiles_published = profiles_published_;
  }
  h.profiles_skipped = profiles_skipped_.load(std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(cmd_m_);
  h.web_commands = web_commands_;
  h.web_commands_timed_out = web_commands_timed_out_;
  return h;
}

web_settings web_store::settings() {
  std::lock_guard<std::mutex> lock(state_m_);
  return settings_;
}

web_submit web_store::submit(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply,
                             std::size_t capacity, std::size_t& reply_bytes, int timeout_ms) {
  reply_bytes = 0;
  if (bytes > sizeof cmd_payload_) return web_submit::closed;  // no command is this long
  std::lock_guard<std::mutex> one(submit_m_);
  std::unique_lock<std::mutex> lock(cmd_m_);
  if (closed_) return web_submit::closed;
  std::memcpy(cmd_payload_, payload, bytes);
  cmd_bytes_ = bytes;
  slot_ = slot::waiting;
  ++web_commands_;
  cmd_pending_.store(true, std::memory_order_release);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (slot_ != slot::done) {
    if (slot_ == slot::waiting && (closed_ || std::chrono::steady_clock::now() >= deadline)) {
      // Not taken yet: withdrawn, so it is not applied later behind the page's back. Once the
      // head has taken it, its reply is waited for (the handler runs in microseconds).
      slot_ = slot::empty;
      cmd_pending_.store(false, std::memory_order_relaxed);
      if (closed_) return web_submit::closed;
      ++web_commands_timed_out_;
      return web_submit::timed_out;
    }
    if (slot_ == slot::waiting)
      cmd_cv_.wait_until(lock, deadline);
    else
      cmd_cv_.wait(lock);
  }
  slot_ = slot::empty;
  const std::size_t n = std::min(cmd_reply_bytes_, capacity);
  std::memcpy(reply, cmd_reply_, n);
  reply_bytes = n;
  return web_submit::ok;
}

}  // namespace ridgeline::head
