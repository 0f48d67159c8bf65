// ridgeline-head: the frame sources: the simulator (sim::render_scan_frame of a ready-made part,
// at 8, 10, 12 or 16 bits), a folder of PGM frames (8 or 16-bit) replayed in a loop, and a V4L2
// camera (GREY, Y10, Y12, Y16: port::v4l2_capture8 / v4l2_capture16). Each delivers head_frame
// (frame.hpp) and also knows what a scan is for it: how many frames, and how to start over.
//
// Holding frames (for a pipeline that queues frames between threads without copying them):
//   * By default a source holds one frame: the frame stays valid until the next next_frame() or
//     stop(), the port layer's contract (port/interfaces.hpp); release_frame() is optional.
//   * hold_frames(n), before start(), 1 <= n <= max_held_frames(): up to n frames stay valid at
//     once. With n > 1 each frame stays valid until release_frame(frame.slot) or stop(), and
//     next_frame() with n frames held returns buffer_full (nothing consumed, outputs unchanged)
//     until one is released. Slots are 0 .. n - 1; a frame's slot is free again once released.
//   * What holds them: the prerendered simulator keeps every frame of its scan (any n up to
//     max_held_frames(), nothing copied); the rendering simulator and the folder keep n frame
//     buffers, allocated at start(); the camera keeps n V4L2 buffers dequeued and re-queues
//     each at its release (it asks the driver for n + 2 buffers).
//   * One thread calls next_frame(); release_frame() may be called from another thread (the
//     slot bookkeeping is atomic), but no two threads release the same slot.
#ifndef RIDGELINE_HEAD_SOURCES_HPP
#define RIDGELINE_HEAD_SOURCES_HPP

#include <dirent.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "frame.hpp"
#include "ridgeline/head/head.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/v4l2_capture.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace ridgeline::head {

/// A frame source of head_frame (8 or 16-bit) that also knows what a scan is: how many frames,
/// and how to start over. The holding contract is at the top of this file.
class scan_source : public virtual port::port_object {
 public:
  /// Most frames any source holds at once.
  static constexpr std::uint32_t hold_limit = 64;

  /// The frames' significant bits (8: head_frame::image8; 9..16: image16), width and height;
  /// fixed from open() on (a folder's frames all agree, a camera's format is negotiated).
  virtual int bit_depth() const noexcept = 0;
  virtual std::int32_t width_px() const noexcept = 0;
  virtual std::int32_t height_px() const noexcept = 0;

  /// Starts delivering: ok; io_error (last_error() says why); out_of_order when started.
  virtual status start() noexcept = 0;
  /// Stops; every frame handed out becomes invalid and every slot free. ok or io_error.
  virtual status stop() noexcept = 0;
  /// Waits up to timeout_ns (port/interfaces.hpp's rules) for the next frame. ok: `info` and
  /// `frame` set; timeout; out_of_order (not started); buffer_full (held_frames_limit() frames
  /// held, nothing consumed); bad_format (a frame was lost: a damaged buffer, a file that does
  /// not match the folder; counted by the caller, last_error() says why); io_error.
  virtual status next_frame(std::int64_t timeout_ns, port::frame_info& info, head_frame& frame) noexcept = 0;

  /// The most frames this source can hold at once (hold_frames' bound).
  virtual std::uint32_t max_held_frames() const noexcept { return hold_limit; }
  /// Up to n frames stay valid at once (see the top of this file). Before start(): ok;
  /// invalid_argument (n == 0 or n > max_held_frames()); out_of_order (started).
  status hold_frames(std::uint32_t n) noexcept {
    if (started_) return status::out_of_order;
    if (n == 0 || n > max_held_frames() || n > hold_limit) return status::invalid_argument;
    held_limit_ = n;
    return status::ok;
  }
  std::uint32_t held_frames_limit() const noexcept { return held_limit_; }
  /// Gives the frame of `slot` back (any thread; a slot not held: nothing happens).
  void release_frame(std::uint32_t slot) noexcept {
    if (slot < hold_limit) held_.fetch_and(~(std::uint64_t{1} << slot), std::memory_order_acq_rel);
  }
  /// Frames handed out and not yet released (with limit 1: the last one, until the next call).
  std::uint32_t frames_held() const noexcept {
    return static_cast<std::uint32_t>(__builtin_popcountll(held_.load(std::memory_order_acquire)));
  }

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
  /// A free slot for the frame about to be delivered, marked held (with limit 1 the previous
  /// frame's slot is given back first); false when held_frames_limit() are held.
  bool take_slot(std::uint32_t& slot) noexcept {
    if (held_limit_ == 1) held_.store(0, std::memory_order_release);
    const std::uint64_t h = held_.load(std::memory_order_acquire);
    for (std::uint32_t s = 0; s < held_limit_; ++s) {
      const std::uint64_t bit = std::uint64_t{1} << s;
      if ((h & bit) == 0) {
        held_.fetch_or(bit, std::memory_order_acq_rel);
        slot = s;
        return true;
      }
    }
    return false;
  }
  bool slot_held(std::uint32_t slot) const noexcept {
    return (held_.load(std::memory_order_acquire) >> slot) & 1u;
  }
  void free_all_slots() noexcept { held_.store(0, std::memory_order_release); }
  status refuse_full() noexcept {
    error_ = "all " + std::to_string(held_limit_) + " held frames are in use: release one first";
    return status::buffer_full;
  }

  std::string error_;
  bool started_ = false;
  std::uint32_t held_limit_ = 1;

 private:
  std::atomic<std::uint64_t> held_{0};
};

/// The bit depths the simulator renders at (--sim-bits).
constexpr bool sim_bits_valid(int bits) noexcept { return bits == 8 || bits == 10 || bits == 12 || bits == 16; }

// ---------------------------------------------------------------------------------------------
// The simulator: sim::render_scan_frame of a ready-made part, scan after scan, at 8 bits
// (image8) or 10, 12, 16 bits (image16). Its levels (background, stripe, noise) are the 8-bit
// scene's scaled by 2^(bits - 8) (sim/calib_scene.hpp quantise), so the same scene at every
// depth: the same geometry, finer quantisation.
// ---------------------------------------------------------------------------------------------
class sim_source final : public scan_source {
 public:
  io::outcome open(const head_options& o) {
    sim::scan_part_kind kind{};
    if (sim::part_kind_from_string(o.sim_part.c_str(), kind) != status::ok)
      return io::outcome::failure(status::invalid_argument,
                                  "sim-part: unknown part '" + o.sim_part + "' (straight, curved, annular or dots)");
    if (!sim_bits_valid(o.sim_bits))
      return io::outcome::failure(status::invalid_argument,
                                  "sim-bits: " + std::to_string(o.sim_bits) + " (8, 10, 12 or 16)");
    bits_ = o.sim_bits;
    part_ = sim::make_part(kind);
    setup_ = sim::default_scan_setup(part_, o.sim_pitch_mm, sim::roi_calib_scene(o.sim_width_px, o.sim_height_px));
    setup_.reflection.enabled = o.sim_reflection > 0.0;  // off by default, as `ridgeline scan`
    setup_.reflection.relative_intensity = o.sim_reflection;
    seed_ = o.sim_seed;
    setup_.seed = seed_;
    const sim::calib_scene& sc = setup_.scene;
    frame_px_ = static_cast<std::size_t>(sc.width_px) * static_cast<std::size_t>(sc.height_px);
    truth_.resize(static_cast<std::size_t>(sc.width_px));
    ws_ = std::make_unique<sim::scan_workspace>();
    prerendered_ = o.sim_prerender;
    if (prerendered_) {
      const std::size_t total = frame_px_ * static_cast<std::size_t>(setup_.frame_count);
      if (wide()) recorded16_.assign(total, 0); else recorded8_.assign(total, 0);
      for (std::int32_t n = 0; n < setup_.frame_count; ++n)
        if (render(n, static_cast<std::size_t>(n)) != status::ok)
          return io::outcome::failure(status::invalid_argument, "the simulator refused frame " + std::to_string(n));
    }
    return {};
  }
  const sim::scan_setup& setup() const noexcept { return setup_; }
  double true_volume_mm3() const noexcept { return sim::part_volume_mm3(part_); }
  /// The truth of every column of the last frame rendered: without prerendering, of the frame
  /// the last next_frame() delivered (tests compare profiles with it).
  const std::vector<sim::scan_column_truth>& last_truth() const noexcept { return truth_; }

  int bit_depth() const noexcept override { return bits_; }
  std::int32_t width_px() const noexcept override { return setup_.scene.width_px; }
  std::int32_t height_px() const noexcept override { return setup_.scene.height_px; }
  std::int32_t frames_per_scan() const noexcept override { return setup_.frame_count; }
  void restart_scan() noexcept override { index_ = 0; }
  status start() noexcept override {
    if (started_) return status::out_of_order;
    if (!prerendered_) {
      // One frame buffer per slot (setup: this allocates).
      const std::size_t total = frame_px_ * held_limit_;
      if (wide()) pixels16_.assign(total, 0); else pixels8_.assign(total, 0);
    }
    free_all_slots();
    started_ = true;
    return status::ok;
  }
  status stop() noexcept override { started_ = false; free_all_slots(); return status::ok; }
  status next_frame(std::int64_t, port::frame_info& info, head_frame& frame) noexcept override {
    if (!started_) return status::out_of_order;
    std::uint32_t slot = 0;
    if (!take_slot(slot)) return refuse_full();
    std::size_t buffer = static_cast<std::size_t>(index_);
    if (!prerendered_) {
      if (index_ == 0) setup_.seed = seed_ + scan_++;  // new noise for every scan
      buffer = slot;
      if (render(index_, buffer) != status::ok) {
        release_frame(slot);
        error_ = "the simulator refused frame " + std::to_string(index_);
        return status::io_error;
      }
    }
    info.timestamp_ns = port::monotonic_now_ns();
    info.sequence = sequence_++;
    info.dropped_before = 0;
    info.exposure_us = 0;
    frame = wide() ? head_frame::of(view_of(recorded_or(pixels16_, recorded16_), buffer), slot)
                   : head_frame::of(view_of(recorded_or(pixels8_, recorded8_), buffer), slot);
    index_ = (index_ + 1) % setup_.frame_count;
    return status::ok;
  }

 private:
  bool wide() const noexcept { return bits_ > 8; }
  template <typename Pixel>
  const std::vector<Pixel>& recorded_or(const std::vector<Pixel>& live, const std::vector<Pixel>& rec) const noexcept {
    return prerendered_ ? rec : live;
  }
  template <typename Pixel>
  image_view<Pixel> view_of(const std::vector<Pixel>& v, std::size_t buffer) const noexcept {
    const sim::calib_scene& sc = setup_.scene;
    return image_view<Pixel>{v.data() + frame_px_ * buffer, sc.width_px, sc.height_px, sc.width_px, bits_};
  }
  template <typename Pixel>
  status render_into(std::vector<Pixel>& v, std::int32_t n, std::size_t buffer) noexcept {
    const sim::calib_scene& sc = setup_.scene;
    const mutable_image_view<Pixel> out{v.data() + frame_px_ * buffer, sc.width_px, sc.height_px, sc.width_px, bits_};
    return sim::render_scan_frame(setup_, part_, n, out, truth_.data(), truth_.size(), *ws_);
  }
  status render(std::int32_t n, std::size_t buffer) noexcept {
    if (wide()) return render_into(prerendered_ ? recorded16_ : pixels16_, n, buffer);
    return render_into(prerendered_ ? recorded8_ : pixels8_, n, buffer);
  }

  sim::scan_part part_{};
  sim::scan_setup setup_{};
  int bits_ = 8;
  bool prerendered_ = false;
  std::uint64_t seed_ = 1;
  std::uint64_t scan_ = 0;
  std::size_t frame_px_ = 0;
  std::vector<std::uint8_t> pixels8_, recorded8_;     // 8 bits: a buffer per slot, or the scan
  std::vector<std::uint16_t> pixels16_, recorded16_;  // 10..16 bits
  std::vector<sim::scan_column_truth> truth_;
  std::unique_ptr<sim::scan_workspace> ws_;
  std::int32_t index_ = 0;
  std::uint64_t sequence_ = 0;
};

// ---------------------------------------------------------------------------------------------
// A folder of frame_<n>.pgm, n = 0 .. N-1, replayed in a loop: one scan per pass. 8-bit PGMs
// (maxval < 256) give image8, 16-bit ones (maxval 256..65535) image16 with the depth of the
// maxval (1023: 10 bits, 4095: 12, 65535: 16). open() reads every file once: all must be
// readable PGMs of the same depth and size, else it fails naming the first file that is not.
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
    // Every frame must match the first: depth and size.
    for (std::size_t k = 0; k < files_.size(); ++k) {
      const io::pgm_read_result r = io::read_pgm_file(files_[k]);
      if (!r.ok()) return io::outcome::failure(r.code(), files_[k] + ": " + r.message);
      if (k == 0) {
        bits_ = r.image.bit_depth;
        wide_ = r.image.wide();
        width_px_ = r.image.width_px;
        height_px_ = r.image.height_px;
        continue;
      }
      const std::string mismatch = check(r.image);
      if (!mismatch.empty()) return io::outcome::failure(status::bad_format, files_[k] + ": " + mismatch);
    }
    return {};
  }
  int bit_depth() const noexcept override { return bits_; }
  std::int32_t width_px() const noexcept override { return width_px_; }
  std::int32_t height_px() const noexcept override { return height_px_; }
  std::int32_t frames_per_scan() const noexcept override { return static_cast<std::int32_t>(files_.size()); }
  void restart_scan() noexcept override { index_ = 0; }
  status start() noexcept override {
    if (started_) return status::out_of_order;
    slots_.clear();
    slots_.resize(held_limit_);
    free_all_slots();
    started_ = true;
    return status::ok;
  }
  status stop() noexcept override { started_ = false; free_all_slots(); return status::ok; }
  status next_frame(std::int64_t, port::frame_info& info, head_frame& frame) noexcept override {
    if (!started_) return status::out_of_order;
    std::uint32_t slot = 0;
    if (!take_slot(slot)) return refuse_full();
    // Replay, not a camera: the file is read here (this allocates, the one exception).
    const std::string& path = files_[index_];
    io::pgm_read_result& cur = slots_[slot];
    cur = io::read_pgm_file(path);
    index_ = (index_ + 1) % files_.size();
    const std::string mismatch = cur.ok() ? check(cur.image) : cur.message;
    if (!mismatch.empty()) {
      release_frame(slot);
      error_ = path + ": " + mismatch;
      return status::bad_format;
    }
    info.timestamp_ns = port::monotonic_now_ns();
    info.sequence = sequence_++;
    info.dropped_before = 0;
    info.exposure_us = 0;
    frame = wide_ ? head_frame::of(cur.image.view16(), slot) : head_frame::of(cur.image.view8(), slot);
    return status::ok;
  }

 private:
  // Empty when `img` has the folder's depth and size, else what differs.
  std::string check(const io::pgm_image& img) const {
    if (img.bit_depth != bits_ || img.wide() != wide_)
      return std::to_string(img.bit_depth) + "-bit (maxval " + std::to_string(img.maxval) + "), but " + files_[0] +
             " is " + std::to_string(bits_) + "-bit: all frames of a folder need the same depth";
    if (img.width_px != width_px_ || img.height_px != height_px_)
      return std::to_string(img.width_px) + " x " + std::to_string(img.height_px) + " px, but " + files_[0] + " is " +
             std::to_string(width_px_) + " x " + std::to_string(height_px_) + ": all frames of a folder need the same size";
    return {};
  }

  std::vector<std::string> files_;
  std::vector<io::pgm_read_result> slots_;
  int bits_ = 8;
  bool wide_ = false;
  std::int32_t width_px_ = 0, height_px_ = 0;
  std::size_t index_ = 0;
  std::uint64_t sequence_ = 0;
};

/// The V4L2 formats of --pixel-format: GREY, Y10, Y12, Y16; `auto` is tried deepest first
/// (v4l2_source::open).
bool pixel_format_from_string(const std::string& name, port::v4l2_pixel_format& out);

// ---------------------------------------------------------------------------------------------
// A V4L2 camera: GREY (image8), Y10 / Y12 / Y16 (image16, 10 / 12 / 16 bits); it paces itself.
// Holding n frames keeps n buffers dequeued (n + 2 asked of the driver, at least 4); a released
// buffer goes back to the driver at the next next_frame() (the thread that dequeues).
// ---------------------------------------------------------------------------------------------
class v4l2_source final : public scan_source {
 public:
  /// `format` "GREY", "Y10", "Y12", "Y16", or "auto": Y16, Y12, Y10, GREY, the first the device
  /// takes at w x h. Errors as port::v4l2_device::open (the last one tried with auto).
  io::outcome open(const std::string& path, std::int32_t w, std::int32_t h, const std::string& format = "GREY");
  port::v4l2_pixel_format pixel_format() const noexcept { return format_; }

  int bit_depth() const noexcept override { return port::v4l2_bit_depth_of(format_); }
  std::int32_t width_px() const noexcept override { return device().format().width_px; }
  std::int32_t height_px() const noexcept override { return device().format().height_px; }
  std::int32_t frames_per_scan() const noexcept override { return 0; }
  bool paced_by_head() const noexcept override { return false; }
  std::uint32_t max_held_frames() const noexcept override { return port::v4l2_device::max_buffers - 2; }
  status set_exposure_us(std::uint32_t us) noexcept override { return device().set_exposure_us(us); }
  status start() noexcept override;
  status stop() noexcept override;
  status next_frame(std::int64_t timeout_ns, port::frame_info& info, head_frame& frame) noexcept override;
  std::string_view last_error() const noexcept override {
    return error_.empty() ? device().last_error() : std::string_view(error_);
  }

 private:
  port::v4l2_device& device() noexcept { return wide() ? cam16_.device() : cam8_.device(); }
  const port::v4l2_device& device() const noexcept { return wide() ? cam16_.device() : cam8_.device(); }
  bool wide() const noexcept { return format_ != port::v4l2_pixel_format::grey; }

  port::v4l2_capture8 cam8_;
  port::v4l2_capture16 cam16_;
  port::v4l2_pixel_format format_ = port::v4l2_pixel_format::grey;
  std::array<std::int32_t, hold_limit> buffer_of_slot_{};  // the V4L2 buffer each slot holds, -1: none
};

inline bool pixel_format_from_string(const std::string& name, port::v4l2_pixel_format& out) {
  using port::v4l2_pixel_format;
  for (v4l2_pixel_format f : {v4l2_pixel_format::grey, v4l2_pixel_format::y10, v4l2_pixel_format::y12,
                              v4l2_pixel_format::y16})
    if (name == port::to_string(f)) {
      out = f;
      return true;
    }
  return false;
}

inline io::outcome v4l2_source::open(const std::string& path, std::int32_t w, std::int32_t h,
                                     const std::string& format) {
  using port::v4l2_pixel_format;
  port::v4l2_config cfg;
  cfg.device_path = path;
  cfg.width_px = w;
  cfg.height_px = h;
  std::vector<v4l2_pixel_format> tries;
  if (format == "auto") {
    tries = {v4l2_pixel_format::y16, v4l2_pixel_format::y12, v4l2_pixel_format::y10, v4l2_pixel_format::grey};
  } else {
    v4l2_pixel_format f{};
    if (!pixel_format_from_string(format, f))
      return io::outcome::failure(status::invalid_argument, "pixel-format: '" + format + "' (GREY, Y10, Y12, Y16 or auto)");
    tries = {f};
  }
  io::outcome r;
  for (v4l2_pixel_format f : tries) {
    cfg.format = f;
    format_ = f;
    r = wide() ? cam16_.open(cfg) : cam8_.open(cfg);
    if (r.ok() || r.code != status::unsupported) return r;
  }
  return r;
}

inline status v4l2_source::start() noexcept {
  if (started_) return status::out_of_order;
  error_.clear();
  buffer_of_slot_.fill(-1);
  if (held_limit_ > 1) {
    const status b = device().set_buffer_count(std::max<std::uint32_t>(4, held_limit_ + 2));
    if (b != status::ok) return b;
  }
  const status s = wide() ? cam16_.start() : cam8_.start();
  if (s != status::ok) return s;
  free_all_slots();
  started_ = true;
  return status::ok;
}

inline status v4l2_source::stop() noexcept {
  started_ = false;
  free_all_slots();
  buffer_of_slot_.fill(-1);
  return wide() ? cam16_.stop() : cam8_.stop();
}

inline status v4l2_source::next_frame(std::int64_t timeout_ns, port::frame_info& info, head_frame& frame) noexcept {
  if (!started_) return status::out_of_order;
  error_.clear();
  if (held_limit_ == 1) {
    // The port layer's contract: the previous buffer goes back at this call.
    status s = status::ok;
    if (wide()) {
      image_view<std::uint16_t> v;
      s = cam16_.next_frame(timeout_ns, info, v);
      if (s == status::ok) frame = head_frame::of(v, 0);
    } else {
      image_view<std::uint8_t> v;
      s = cam8_.next_frame(timeout_ns, info, v);
      if (s == status::ok) frame = head_frame::of(v, 0);
    }
    return s;
  }
  // Released slots give their buffers back to the driver first (here, on the dequeuing thread).
  for (std::uint32_t k = 0; k < held_limit_; ++k) {
    if (buffer_of_slot_[k] >= 0 && !slot_held(k)) {
      const status q = device().requeue(static_cast<std::uint32_t>(buffer_of_slot_[k]));
      buffer_of_slot_[k] = -1;
      if (q != status::ok) return status::io_error;
    }
  }
  std::uint32_t slot = 0;
  if (!take_slot(slot)) return refuse_full();
  if (buffer_of_slot_[slot] >= 0) {  // released after the loop above
    const status q = device().requeue(static_cast<std::uint32_t>(buffer_of_slot_[slot]));
    buffer_of_slot_[slot] = -1;
    if (q != status::ok) {
      release_frame(slot);
      return status::io_error;
    }
  }
  std::uint32_t index = 0;
  status s = status::ok;
  if (wide()) {
    image_view<std::uint16_t> v;
    s = cam16_.next_frame_kept(timeout_ns, info, v, index);
    if (s == status::ok) frame = head_frame::of(v, slot);
  } else {
    image_view<std::uint8_t> v;
    s = cam8_.next_frame_kept(timeout_ns, info, v, index);
    if (s == status::ok) frame = head_frame::of(v, slot);
  }
  if (s != status::ok) {
    release_frame(slot);
    return s;
  }
  buffer_of_slot_[slot] = static_cast<std::int32_t>(index);
  return status::ok;
}

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_SOURCES_HPP
