// ridgeline-head: the frame sources, beside the port layer's frame_source they implement
// (port/interfaces.hpp): the simulator (sim::render_scan_frame of a ready-made part), a folder
// of PGM frames replayed in a loop, and a V4L2 camera (port::v4l2_capture8). Each also knows
// what a scan is for it: how many frames, and how to start over.
#ifndef RIDGELINE_HEAD_SOURCES_HPP
#define RIDGELINE_HEAD_SOURCES_HPP

#include <dirent.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/head/head.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/v4l2_capture.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace ridgeline::head {

/// A frame source that also knows what a scan is: how many frames, and how to start over.
class scan_source : public port::frame_source8 {
 public:
  /// Frames of one scan (0: unknown, the configuration must say).
  virtual std::int32_t frames_per_scan() const noexcept = 0;
  /// The next frame delivered is the first of a scan.
  virtual void restart_scan() noexcept {}
  /// The source renders frames when asked (sim, folder): the free-run timer paces it. A camera
  /// paces itself.
  virtual bool paced_by_head() const noexcept { return true; }
  virtual status set_exposure_us(std::uint32_t) noexcept { return status::ok; }
  std::string_view last_error() const noexcept override { return error_; }

 protected:
  std::string error_;
};

// ---------------------------------------------------------------------------------------------
// The simulator: sim::render_scan_frame of a ready-made part, scan after scan.
// ---------------------------------------------------------------------------------------------
class sim_source final : public scan_source {
 public:
  io::outcome open(const head_options& o) {
    sim::scan_part_kind kind{};
    if (sim::part_kind_from_string(o.sim_part.c_str(), kind) != status::ok)
      return io::outcome::failure(status::invalid_argument,
                                  "sim-part: unknown part '" + o.sim_part + "' (straight, curved, annular or dots)");
    part_ = sim::make_part(kind);
    setup_ = sim::default_scan_setup(part_, o.sim_pitch_mm, sim::roi_calib_scene(o.sim_width_px, o.sim_height_px));
    setup_.reflection.enabled = o.sim_reflection > 0.0;  // off by default, as `ridgeline scan`
    setup_.reflection.relative_intensity = o.sim_reflection;
    seed_ = o.sim_seed;
    setup_.seed = seed_;
    const sim::calib_scene& sc = setup_.scene;
    pixels_.assign(static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px), 0);
    truth_.resize(static_cast<std::size_t>(sc.width_px));
    ws_ = std::make_unique<sim::scan_workspace>();
    if (o.sim_prerender) {
      const std::size_t frame_px = pixels_.size();
      recorded_.assign(frame_px * static_cast<std::size_t>(setup_.frame_count), 0);
      for (std::int32_t n = 0; n < setup_.frame_count; ++n) {
        const mutable_image_view<std::uint8_t> v{recorded_.data() + frame_px * static_cast<std::size_t>(n),
                                                 sc.width_px, sc.height_px, sc.width_px, 8};
        if (sim::render_scan_frame(setup_, part_, n, v, truth_.data(), truth_.size(), *ws_) != status::ok)
          return io::outcome::failure(status::invalid_argument, "the simulator refused frame " + std::to_string(n));
      }
    }
    return {};
  }
  const sim::scan_setup& setup() const noexcept { return setup_; }
  double true_volume_mm3() const noexcept { return sim::part_volume_mm3(part_); }

  std::int32_t frames_per_scan() const noexcept override { return setup_.frame_count; }
  void restart_scan() noexcept override { index_ = 0; }
  status start() noexcept override { started_ = true; return status::ok; }
  status stop() noexcept override { started_ = false; return status::ok; }
  status next_frame(std::int64_t, port::frame_info& info, image_view<std::uint8_t>& image) noexcept override {
    if (!started_) return status::out_of_order;
    const sim::calib_scene& sc = setup_.scene;
    info.timestamp_ns = port::monotonic_now_ns();
    info.sequence = sequence_++;
    info.dropped_before = 0;
    info.exposure_us = 0;
    if (!recorded_.empty()) {
      image = image_view<std::uint8_t>{recorded_.data() + pixels_.size() * static_cast<std::size_t>(index_),
                                       sc.width_px, sc.height_px, sc.width_px, 8};
    } else {
      if (index_ == 0) setup_.seed = seed_ + scan_++;  // new noise for every scan
      const mutable_image_view<std::uint8_t> v{pixels_.data(), sc.width_px, sc.height_px, sc.width_px, 8};
      if (sim::render_scan_frame(setup_, part_, index_, v, truth_.data(), truth_.size(), *ws_) != status::ok) {
        error_ = "the simulator refused frame " + std::to_string(index_);
        return status::io_error;
      }
      image = v.view();
    }
    index_ = (index_ + 1) % setup_.frame_count;
    return status::ok;
  }

 private:
  sim::scan_part part_{};
  sim::scan_setup setup_{};
  std::uint64_t seed_ = 1;
  std::uint64_t scan_ = 0;
  std::vector<std::uint8_t> pixels_;
  std::vector<std::uint8_t> recorded_;
  std::vector<sim::scan_column_truth> truth_;
  std::unique_ptr<sim::scan_workspace> ws_;
  std::int32_t index_ = 0;
  std::uint64_t sequence_ = 0;
  bool started_ = false;
};

// ---------------------------------------------------------------------------------------------
// A folder of frame_<n>.pgm (8-bit), n = 0 .. N-1, replayed in a loop: one scan per pass.
// ---------------------------------------------------------------------------------------------
class folder_source final : public scan_source {
 public:
  io::outcome open(const std::string& dir) {
    DIR* d = opendir(dir.c_str());
    if (d == nullptr) return io::outcome::failure(status::io_error, dir + ": " + std::strerror(errno));
    std::map<long, std::string> found;
    while (dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      if (name.size() < 11 || name.rfind("frame_", 0) != 0 || name.substr(name.size() - 4) != ".pgm") continue;
      const std::string num = name.substr(6, name.size() - 10);
      if (num.empty() || num.size() > 9 || num.find_first_not_of("0123456789") != std::string::npos) continue;
      found[std::strtol(num.c_str(), nullptr, 10)] = dir + "/" + name;
    }
    closedir(d);
    if (found.empty()) return io::outcome::failure(status::not_found, dir + ": no frame_<n>.pgm files");
    long expect = 0;
    for (const auto& f : found) {
      if (f.first != expect) return io::outcome::failure(status::not_found, dir + ": frame " + std::to_string(expect) + " is missing");
      files_.push_back(f.second);
      ++expect;
    }
    return {};
  }
  std::int32_t frames_per_scan() const noexcept override { return static_cast<std::int32_t>(files_.size()); }
  void restart_scan() noexcept override { index_ = 0; }
  status start() noexcept override { started_ = true; return status::ok; }
  status stop() noexcept override { started_ = false; return status::ok; }
  status next_frame(std::int64_t, port::frame_info& info, image_view<std::uint8_t>& image) noexcept override {
    if (!started_) return status::out_of_order;
    info.timestamp_ns = port::monotonic_now_ns();
    info.sequence = sequence_++;
    info.dropped_before = 0;
    info.exposure_us = 0;
    // Replay, not a camera: the file is read here (this allocates, the one exception).
    const std::string& path = files_[index_];
    current_ = io::read_pgm_file(path);
    index_ = (index_ + 1) % files_.size();
    if (!current_.ok() || current_.image.wide()) {
      error_ = path + ": " + (current_.ok() ? std::string("16-bit frames are not supported by the head") : current_.message);
      return status::bad_format;
    }
    image = current_.image.view8();
    return status::ok;
  }

 private:
  std::vector<std::string> files_;
  io::pgm_read_result current_;
  std::size_t index_ = 0;
  std::uint64_t sequence_ = 0;
  bool started_ = false;
};

// ---------------------------------------------------------------------------------------------
// A V4L2 camera (8-bit GREY); it paces itself.
// ---------------------------------------------------------------------------------------------
class v4l2_source final : public scan_source {
 public:
  io::outcome open(const std::string& path, std::int32_t w, std::int32_t h) {
    port::v4l2_config cfg;
    cfg.device_path = path;
    cfg.width_px = w;
    cfg.height_px = h;
    return cam_.open(cfg);
  }
  std::int32_t frames_per_scan() const noexcept override { return 0; }
  bool paced_by_head() const noexcept override { return false; }
  status set_exposure_us(std::uint32_t us) noexcept override { return cam_.device().set_exposure_us(us); }
  status start() noexcept override { return cam_.start(); }
  status stop() noexcept override { return cam_.stop(); }
  status next_frame(std::int64_t timeout_ns, port::frame_info& info, image_view<std::uint8_t>& image) noexcept override {
    return cam_.next_frame(timeout_ns, info, image);
  }
  std::string_view last_error() const noexcept override { return cam_.last_error(); }

 private:
  port::v4l2_capture8 cam_;
};


}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_SOURCES_HPP
