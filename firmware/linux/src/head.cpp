// ridgeline-head: the head firmware's one loop (head.hpp describes it).
#include "ridgeline/head/head.hpp"

#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "ridgeline/calib/calib_blob.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/port/gpio.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/frame_receiver.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/port/uart.hpp"
#include "ridgeline/port/v4l2_capture.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace ridgeline::head {
namespace {

using port::monotonic_now_ns;

constexpr std::int32_t max_line_px = 2048;
constexpr std::size_t max_lines = 4096;
constexpr std::size_t max_width_cells = 2048;
constexpr std::size_t max_regions = 64;

/// The measuring chain (measure/scan_volume.hpp); last_profile() is what each profile message
/// carries.
using chain_type = scan_volume<std::uint8_t, max_line_px, max_lines, max_width_cells, 16384, 4096>;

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
  std::string open(const head_options& o) {
    if (o.sim_part == "straight") part_ = sim::make_straight_bead_part();
    else if (o.sim_part == "curved") part_ = sim::make_curved_bead_part();
    else if (o.sim_part == "annular") part_ = sim::make_annular_bead_part();
    else part_ = sim::make_dots_part();
    setup_ = sim::default_scan_setup(part_, o.sim_pitch_mm);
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
          return "the simulator refused frame " + std::to_string(n);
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
    info.timestamp_ns = monotonic_now_ns();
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
  std::string open(const std::string& dir) {
    DIR* d = opendir(dir.c_str());
    if (d == nullptr) return dir + ": " + std::strerror(errno);
    std::map<long, std::string> found;
    while (dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      if (name.size() < 11 || name.rfind("frame_", 0) != 0 || name.substr(name.size() - 4) != ".pgm") continue;
      const std::string num = name.substr(6, name.size() - 10);
      if (num.empty() || num.size() > 9 || num.find_first_not_of("0123456789") != std::string::npos) continue;
      found[std::strtol(num.c_str(), nullptr, 10)] = dir + "/" + name;
    }
    closedir(d);
    if (found.empty()) return dir + ": no frame_<n>.pgm files";
    long expect = 0;
    for (const auto& f : found) {
      if (f.first != expect) return dir + ": frame " + std::to_string(expect) + " is missing";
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
    info.timestamp_ns = monotonic_now_ns();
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
  std::string open(const std::string& path, std::int32_t w, std::int32_t h) {
    port::v4l2_config cfg;
    cfg.device_path = path;
    cfg.width_px = w;
    cfg.height_px = h;
    if (cam_.open(cfg) != status::ok) return std::string(cam_.last_error());
    return {};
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


// Offset and scale (um) so that every value of [lo, hi] fits an i16 count: scale 1 um (exact)
// for a span up to 65532 um.
void choose_counts(std::int64_t lo, std::int64_t hi, std::int64_t& offset_um, std::int64_t& scale_um) {
  if (lo > hi) { offset_um = 0; scale_um = 1; return; }
  offset_um = lo + (hi - lo) / 2;
  const std::int64_t half = hi - offset_um + 1;
  scale_um = std::max<std::int64_t>(1, (half + 32765) / 32766);
}

std::int16_t to_counts(std::int64_t v_um, std::int64_t offset_um, std::int64_t scale_um) {
  const std::int64_t d = v_um - offset_um;
  const std::int64_t c = d >= 0 ? (d + scale_um / 2) / scale_um : -((-d + scale_um / 2) / scale_um);
  return static_cast<std::int16_t>(std::clamp<std::int64_t>(c, -32767, 32767));
}

}  // namespace

enum class trigger_kind { free_run, gpio, encoder };

struct head::impl {
  head_options opt;
  std::unique_ptr<scan_source> source;
  sim_source* sim = nullptr;
  calib::sensor_calibration cal{};
  std::uint8_t cal_blob[calib::calibration_blob_bytes] = {};
  std::unique_ptr<chain_type> chain;
  scan_volume_config chain_cfg{};
  std::vector<std::int32_t> cells;
  std::vector<std::uint8_t> mask;
  depth_map map{};
  std::int32_t map_x0_um = 0, map_width = 0, frames_per_scan = 0, pitch_um = 0;
  scan_region regions[max_regions];
  proto::region_measurement wire_regions[max_regions];

  std::unique_ptr<port::tcp_server> tcp;
  std::unique_ptr<port::uart> serial;
  std::unique_ptr<port::framed_stream> serial_rx;  // the UART's receive model

  trigger_kind trigger = trigger_kind::free_run;
#if defined(RIDGELINE_GPIOD_API)
  std::unique_ptr<port::gpio_trigger_input> gpio;
  std::unique_ptr<port::gpio_encoder> encoder;
#endif
  std::int64_t last_encoder_trigger = 0;
  bool encoder_primed = false;

  proto::sensor_settings settings{};
  proto::command_limits limits{};
  std::vector<std::uint8_t> tx;             // one encoded frame
  std::vector<proto::profile_point> points; // one profile's points
  std::uint8_t reply_buf[512] = {};

  // Scan state.
  bool scan_active = false;
  bool thresholds_dirty = false;
  std::uint32_t scan_id = 0;
  std::uint32_t sequence = 0;          // next profile's sequence
  std::uint32_t scan_first_sequence = 0;
  std::int32_t scan_index = 0;
  std::uint32_t last_seq = 0;
  std::uint64_t last_ts = 0;
  std::uint64_t pending_dropped = 0;

  std::int64_t start_ns = 0, next_trigger_ns = 0, next_health_ns = 0;
  head_counters counters{};
  bool device_failed = false;

  std::string setup(const head_options& o);
  void send_all(const std::uint8_t* bytes, std::size_t n);
  void capture(std::int64_t trigger_ns, std::int64_t encoder_count);
  void end_scan();
  void send_health(std::int64_t now);
  std::size_t handle_command(const std::uint8_t* payload, std::size_t bytes);
  void service_io(std::int64_t wait_ns);
  void apply_thresholds();
};

std::string head::impl::setup(const head_options& o) {
  opt = o;
  settings.running = !o.start_stopped;
  settings.exposure_us = o.exposure_us;
  settings.trigger.free_run_period_us = o.period_us;
  settings.trigger.encoder_divider_counts = static_cast<std::uint16_t>(o.encoder_divider);

  // Source and calibration.
  if (o.source == "sim") {
    auto s = std::make_unique<sim_source>();
    if (std::string e = s->open(o); !e.empty()) return e;
    cal = sim::exact_sensor_calibration(s->setup().scene);
    pitch_um = static_cast<std::int32_t>(std::lround(s->setup().pitch_mm * 1000.0));
    sim = s.get();
    source = std::move(s);
  } else {
    pitch_um = static_cast<std::int32_t>(std::lround(o.pitch_mm * 1000.0));
    if (o.calib_path.empty()) return "--calib FILE is needed with --source " + o.source;
  }
  if (!o.calib_path.empty()) {
    io::calibration_file f;
    const io::outcome r = io::read_calibration_file(o.calib_path, f);
    if (!r.ok()) return r.error;
    cal = f.cal;
  }
  if (o.source.rfind("folder:", 0) == 0) {
    auto s = std::make_unique<folder_source>();
    if (std::string e = s->open(o.source.substr(7)); !e.empty()) return e;
    source = std::move(s);
  } else if (o.source.rfind("v4l2:", 0) == 0) {
    auto s = std::make_unique<v4l2_source>();
    if (std::string e = s->open(o.source.substr(5), cal.image_width_px, cal.image_height_px); !e.empty()) return e;
    source = std::move(s);
  }
  const calib::blob_result br = calib::write_calibration_blob(cal, cal_blob, sizeof cal_blob);
  if (!br.ok()) return "the calibration cannot be written as a blob";
  frames_per_scan = o.scan_frames > 0 ? o.scan_frames : source->frames_per_scan();
  if (frames_per_scan <= 0) return "--scan-frames N is needed with --source " + o.source;

  // Trigger.
  if (o.trigger.rfind("gpio:", 0) == 0 || o.trigger.rfind("encoder:", 0) == 0) {
#if defined(RIDGELINE_GPIOD_API)
    std::vector<std::string> parts;
    std::size_t p = 0;
    while (true) {
      const std::size_t c = o.trigger.find(':', p);
      parts.push_back(o.trigger.substr(p, c == std::string::npos ? std::string::npos : c - p));
      if (c == std::string::npos) break;
      p = c + 1;
    }
    port::gpio_line_config lc;
    if (parts[0] == "gpio") {
      if (parts.size() != 3) return "--trigger gpio:CHIP:LINE expected, got '" + o.trigger + "'";
      lc.chip = parts[1];
      lc.offset = static_cast<std::uint32_t>(std::strtoul(parts[2].c_str(), nullptr, 10));
      gpio = std::make_unique<port::gpio_trigger_input>();
      if (gpio->open(lc, port::edge_detection::rising) != status::ok) return std::string(gpio->last_error());
      trigger = trigger_kind::gpio;
      settings.trigger.mode = proto::trigger_mode::external;
    } else {
      if (parts.size() != 4) return "--trigger encoder:CHIP:A:B expected, got '" + o.trigger + "'";
      lc.chip = parts[1];
      lc.offset = static_cast<std::uint32_t>(std::strtoul(parts[2].c_str(), nullptr, 10));
      encoder = std::make_unique<port::gpio_encoder>();
      if (encoder->open(lc, static_cast<std::uint32_t>(std::strtoul(parts[3].c_str(), nullptr, 10)),
                        port::encoder_mode::quadrature_x4) != status::ok)
        return std::string(encoder->last_error());
      trigger = trigger_kind::encoder;
      settings.trigger.mode = proto::trigger_mode::encoder;
    }
#else
    return "--trigger " + o.trigger + ": this build has no GPIO support (libgpiod not found)";
#endif
  }

  // The chain and its map: X over the platform the camera sees, one row per frame.
  double x_lo = 0.0, x_hi = 0.0;
  if (!calib::platform_x_range_mm(cal, x_lo, x_hi)) return "the calibration does not see the platform";
  const double dx = o.cell_um;
  const std::int64_t lo_cell = static_cast<std::int64_t>(std::floor(x_lo * 1000.0 / dx));
  const std::int64_t hi_cell = static_cast<std::int64_t>(std::ceil(x_hi * 1000.0 / dx));
  if (hi_cell - lo_cell + 1 > static_cast<std::int64_t>(max_width_cells))
    return "the platform is " + std::to_string(hi_cell - lo_cell + 1) + " cells of " + std::to_string(o.cell_um) +
           " um wide, at most " + std::to_string(max_width_cells) + ": use a larger --cell-um";
  map_width = static_cast<std::int32_t>(hi_cell - lo_cell + 1);
  map_x0_um = static_cast<std::int32_t>(lo_cell * o.cell_um);
  const std::int32_t row_um = trigger == trigger_kind::encoder ? std::max(1, pitch_um) : pitch_um;
  cells.assign(static_cast<std::size_t>(map_width) * static_cast<std::size_t>(frames_per_scan), depth_invalid_um);
  mask.assign(cells.size(), 0);
  const result<depth_map> m = depth_map::create(cells.data(), map_width, frames_per_scan, map_width, o.cell_um,
                                                row_um, map_x0_um, 0);
  if (!m) return "the depth map geometry is invalid";
  map = *m;
  chain_cfg.extraction.axis = stripe_axis::cols;
  chain_cfg.extraction.centre = o.centre;
  chain_cfg.depth.trigger_pitch_um_q16 = static_cast<std::int64_t>(pitch_um) * 65536;
  chain_cfg.depth.encoder_um_per_count_q16 = static_cast<std::int64_t>(std::llround(o.encoder_um_per_count * 65536.0));
  chain_cfg.depth.max_gap_um = o.max_gap_um;
  chain_cfg.extraction.k_mode = o.k_dn > 0 ? threshold_mode::fixed : threshold_mode::automatic;
  if (o.k_dn > 0) chain_cfg.extraction.gradient_threshold_dn = o.k_dn;
  chain_cfg.threshold_um = o.threshold_um;
  chain_cfg.segment.min_area_mm2 = o.min_area_mm2;
  chain_cfg.rim_margin_cells = o.rim_cells;
  chain_cfg.datum_ring_cells = o.datum_ring_cells;
  if (o.transparent) chain_cfg = for_transparent_parts(chain_cfg);
  if (!o.transparent || o.reflection_given) chain_cfg.reflection.side = o.reflection;
  if (!o.transparent || o.policy_given) chain_cfg.extraction.policy = o.policy;
  settings.thresholds.gradient_threshold_dn = static_cast<std::uint16_t>(chain_cfg.extraction.gradient_threshold_dn);
  settings.thresholds.saturation_level_dn = static_cast<std::uint16_t>(chain_cfg.extraction.saturation_level_dn);
  settings.thresholds.min_relative_intensity_permille =
      static_cast<std::uint16_t>(chain_cfg.extraction.min_relative_intensity_permille);
  settings.thresholds.max_region_width_px = static_cast<std::uint16_t>(chain_cfg.extraction.max_region_width_px);
  limits.max_level_dn = 255;  // 8-bit frames
  chain = std::make_unique<chain_type>();
  if (chain->begin(cal, map, chain_cfg) != status::ok)
    return chain_cfg.extraction.policy == spot_policy::leading_edge || chain_cfg.reflection.side == reflection_side::automatic
               ? "the measuring chain refused its configuration: the calibration does not say which way the stripe "
                 "moves along the columns when the surface rises (policy leading-edge, reflection-side auto need it)"
               : "the measuring chain refused its configuration";

  // Buffers of the hot path.
  points.assign(max_lines, proto::profile_point{});
  tx.assign(std::max(proto::max_encoded_frame_bytes(proto::profile_payload_bytes(max_lines, true)),
                     proto::max_encoded_frame_bytes(proto::measurement_payload_bytes(max_regions))),
            0);

  // Sinks.
  if (!o.tcp.empty()) {
    const std::size_t c = o.tcp.rfind(':');
    port::tcp_server_config tc;
    tc.host = o.tcp.substr(0, c);
    tc.port = static_cast<std::uint16_t>(std::strtoul(o.tcp.c_str() + c + 1, nullptr, 10));
    tc.max_clients = o.max_clients;
    tc.client_queue_bytes = static_cast<std::size_t>(o.queue_kb) * 1024u;
    tcp = std::make_unique<port::tcp_server>();
    tcp->set_frame_callback([this](port::tcp_client_id id, const proto::frame_view& f) {
      if (f.type != proto::message_type::command) return;
      const std::size_t n = handle_command(f.payload, f.payload_bytes);
      if (n > 0) (void)tcp->send_to(id, reply_buf, n);
    });
    if (tcp->open(tc) != status::ok) return "--tcp " + o.tcp + ": " + std::string(tcp->last_error());
  }
  if (!o.serial.empty()) {
    port::uart_config uc;
    uc.device_path = o.serial;
    uc.baud = o.baud;
    uc.tx_queue_bytes = static_cast<std::size_t>(o.queue_kb) * 1024u;
    serial = std::make_unique<port::uart>();
    if (serial->open(uc) != status::ok) return "--serial " + o.serial + ": " + std::string(serial->last_error());
    serial_rx = std::make_unique<port::framed_stream>(*serial);
    // One delimiter first: ends whatever partial frame the receiver holds.
    const std::uint8_t zero = 0;
    (void)serial->send_frame(&zero, 1);
  }
  if (source->start() != status::ok) return "the source did not start: " + std::string(source->last_error());
  start_ns = monotonic_now_ns();
  next_trigger_ns = start_ns;
  next_health_ns = start_ns + static_cast<std::int64_t>(o.health_ms) * 1000000;
  return {};
}

void head::impl::send_all(const std::uint8_t* bytes, std::size_t n) {
  if (tcp) (void)tcp->broadcast(bytes, n);
  if (serial && !serial->disconnected()) (void)serial->send_frame(bytes, n);
}

void head::impl::apply_thresholds() {
  // A K other than the one the head reports fixes K (with k = auto the report holds the fixed K
  // that auto replaces, so re-sending the reported thresholds keeps auto).
  if (settings.thresholds.gradient_threshold_dn != chain_cfg.extraction.gradient_threshold_dn)
    chain_cfg.extraction.k_mode = threshold_mode::fixed;
  chain_cfg.extraction.gradient_threshold_dn = settings.thresholds.gradient_threshold_dn;
  chain_cfg.extraction.saturation_level_dn = settings.thresholds.saturation_level_dn;
  chain_cfg.extraction.min_relative_intensity_permille = settings.thresholds.min_relative_intensity_permille;
  chain_cfg.extraction.max_region_width_px = settings.thresholds.max_region_width_px;
  thresholds_dirty = false;
}

void head::impl::capture(std::int64_t trigger_ns, std::int64_t encoder_count) {
  port::frame_info info;
  image_view<std::uint8_t> img;
  const std::int64_t t0 = monotonic_now_ns();
  const status s = source->next_frame(1000000000LL, info, img);
  const std::int64_t t1 = monotonic_now_ns();
  counters.render_ns += t1 - t0;
  if (s == status::timeout) return;
  if (s != status::ok) {
    if (s == status::bad_format) { ++pending_dropped; ++counters.frames_dropped; return; }
    std::fprintf(stderr, "ridgeline-head: frame source failed: %.*s\n", static_cast<int>(source->last_error().size()),
                 source->last_error().data());
    device_failed = true;
    return;
  }
  ++counters.frames;
  pending_dropped += info.dropped_before;
  counters.frames_dropped += info.dropped_before;
  std::uint16_t flags = proto::profile_flags::x_present;
  if (!scan_active) {
    if (thresholds_dirty) apply_thresholds();
    if (chain->begin(cal, map, chain_cfg) != status::ok) {
      std::fprintf(stderr, "ridgeline-head: the chain refused the thresholds; the previous ones are kept\n");
      device_failed = true;
      return;
    }
    scan_active = true;
    scan_first_sequence = sequence;
    scan_index = 0;
    flags |= proto::profile_flags::scan_start;
  }
  const bool use_encoder = trigger == trigger_kind::encoder;
  const status cs = use_encoder ? chain->push_frame_encoder(img, encoder_count)
                                : chain->push_frame_trigger(img, scan_index);
  const std::int64_t t2 = monotonic_now_ns();
  counters.chain_ns += t2 - t1;
  if (cs != status::ok) ++counters.frames_failed;

  // The profile: what went into the map, in integer counts.
  const profile_point_um* pp = chain->last_profile();
  const std::size_t n = chain->last_profile_count();
  std::int64_t zlo = INT64_MAX, zhi = INT64_MIN, xlo = INT64_MAX, xhi = INT64_MIN;
  for (std::size_t i = 0; i < n; ++i) {
    if (pp[i].z_um == depth_invalid_um) continue;
    zlo = std::min<std::int64_t>(zlo, pp[i].z_um);
    zhi = std::max<std::int64_t>(zhi, pp[i].z_um);
    xlo = std::min<std::int64_t>(xlo, pp[i].x_um);
    xhi = std::max<std::int64_t>(xhi, pp[i].x_um);
  }
  std::int64_t zo = 0, zs = 1, xo = 0, xs = 1;
  choose_counts(zlo, zhi, zo, zs);
  choose_counts(xlo, xhi, xo, xs);
  for (std::size_t i = 0; i < n; ++i) {
    if (pp[i].z_um == depth_invalid_um) {
      points[i] = proto::profile_point{proto::invalid_point_counts, 0};
    } else {
      points[i].z_counts = to_counts(pp[i].z_um, zo, zs);
      points[i].x_counts = to_counts(pp[i].x_um, xo, xs);
    }
  }
  proto::profile_header h;
  h.sequence = sequence;
  h.timestamp_ns = static_cast<std::uint64_t>(info.timestamp_ns != 0 ? info.timestamp_ns : trigger_ns);
  h.encoder_count = use_encoder ? encoder_count : scan_index;
  h.exposure_us = info.exposure_us != 0 ? info.exposure_us : settings.exposure_us;
  h.dropped_frames_before = static_cast<std::uint16_t>(std::min<std::uint64_t>(pending_dropped, 65535));
  if (h.dropped_frames_before != 0) flags |= proto::profile_flags::frames_dropped;
  h.flags = flags;
  h.z_scale_nm = static_cast<std::uint32_t>(zs * 1000);
  h.z_offset_nm = static_cast<std::int32_t>(std::clamp<std::int64_t>(zo * 1000, INT32_MIN, INT32_MAX));
  h.x_scale_nm = static_cast<std::uint32_t>(xs * 1000);
  h.x_offset_nm = static_cast<std::int32_t>(std::clamp<std::int64_t>(xo * 1000, INT32_MIN, INT32_MAX));
  h.point_count = static_cast<std::uint16_t>(n);
  const result<std::size_t> enc = proto::encode_profile(h, points.data(), n, tx.data(), tx.size());
  if (enc) {
    send_all(tx.data(), *enc);
    ++counters.profiles_sent;
    counters.profile_bytes += *enc;
    pending_dropped = 0;
  }
  last_seq = sequence;
  last_ts = h.timestamp_ns;
  ++sequence;
  ++scan_index;
  counters.send_ns += monotonic_now_ns() - t2;
  if (scan_index >= frames_per_scan) end_scan();
}

void head::impl::end_scan() {
  const std::int64_t t0 = monotonic_now_ns();
  scan_active = false;
  const result<scan_volume_result> r = chain->finish(regions, max_regions, mask.data(), mask.size());
  proto::scan_end_message e;
  e.scan_id = scan_id++;
  e.first_sequence = scan_first_sequence;
  e.frame_count = static_cast<std::uint32_t>(scan_index);
  e.position_scale_nm = trigger == trigger_kind::encoder
                            ? static_cast<std::int32_t>(std::lround(opt.encoder_um_per_count * 1000.0))
                            : pitch_um * 1000;
  if (trigger == trigger_kind::encoder) e.flags |= proto::scan_end_flags::encoder_positions;
  e.map_x0_um = map_x0_um;
  e.map_cell_x_um = static_cast<std::uint32_t>(opt.cell_um);
  e.map_width_cells = static_cast<std::uint32_t>(map_width);
  e.timestamp_ns = last_ts;
  if (sim != nullptr) {
    e.flags |= proto::scan_end_flags::true_volume_present;
    e.true_volume_um3 = static_cast<std::int64_t>(std::llround(sim->true_volume_mm3() * 1e9));
  }
  double total_mm3 = 0.0;
  if (r) {
    proto::measurement_header mh;
    mh.sequence = last_seq;
    mh.timestamp_ns = last_ts;
    mh.region_count = static_cast<std::uint16_t>(r->regions_written);
    for (std::size_t k = 0; k < r->regions_written; ++k) {
      const region_measure& m = regions[k].measure;
      proto::region_measurement& w = wire_regions[k];
      w = proto::region_measurement{};
      w.region_id = static_cast<std::uint16_t>(k);
      w.flags = proto::region_flags::valid;
      w.point_count = static_cast<std::uint32_t>(std::min<std::int64_t>(m.cell_count, 0xFFFFFFFFll));
      w.volume_um3 = static_cast<std::int64_t>(std::llround(regions[k].volume_with_rim_mm3 * 1e9));
      w.area_um2 = static_cast<std::int64_t>(std::llround(m.area_mm2 * 1e6));
      w.max_height_um = static_cast<std::int32_t>(std::lround(m.max_height_mm * 1000.0));
      w.mean_height_um = static_cast<std::int32_t>(std::lround(m.mean_height_mm * 1000.0));
      w.min_height_um = 0;  // not measured by the chain
      w.centroid_x_um = static_cast<std::int32_t>(std::lround(m.centroid_x_mm * 1000.0));
      w.centroid_y_um = static_cast<std::int32_t>(std::lround(m.centroid_y_mm * 1000.0));
      w.centroid_z_um = w.mean_height_um / 2;  // a flat cross-section's centroid: half the mean height
      total_mm3 += regions[k].volume_with_rim_mm3;
    }
    const result<std::size_t> n = proto::encode_measurement(mh, wire_regions, r->regions_written, tx.data(), tx.size());
    if (n) {
      send_all(tx.data(), *n);
      e.flags |= proto::scan_end_flags::measured;
    }
  } else {
    ++counters.scans_unmeasured;
  }
  const result<std::size_t> n = proto::encode_scan_end(e, tx.data(), tx.size());
  if (n) send_all(tx.data(), *n);
  ++counters.scans_completed;
  counters.finish_ns += monotonic_now_ns() - t0;
  if (!opt.quiet) {
    if (r)
      std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles from sequence %u, %zu region(s), %.4f mm3%s\n",
                   e.scan_id, e.frame_count, e.first_sequence, r->regions_written, total_mm3,
                   sim ? (" (true " + std::to_string(sim->true_volume_mm3()) + " mm3)").c_str() : "");
    else
      std::fprintf(stderr, "ridgeline-head: scan %u: %u profiles, not measured: %s\n", e.scan_id, e.frame_count,
                   to_string(r.error()));
  }
  source->restart_scan();
}

void head::impl::send_health(std::int64_t now) {
  proto::health_message h;
  h.uptime_ms = static_cast<std::uint64_t>((now - start_ns) / 1000000);
  h.frames_captured = counters.frames;
  h.frames_dropped = counters.frames_dropped;
  std::uint32_t rejected = serial_rx ? serial_rx->counters().rejected() : 0;
  std::size_t queued = serial ? serial->tx_pending_bytes() : 0;
  if (tcp) {
    for (std::size_t i = 0; i < opt.max_clients; ++i) {
      const port::tcp_client_stats st = tcp->client_stats_at(i);
      if (!st.connected) continue;
      rejected += st.rx.rejected();
      queued = std::max(queued, st.queued_bytes);
    }
  }
  h.frames_rejected = rejected;
  const std::size_t per_frame = counters.profiles_sent > 0 ? counters.profile_bytes / counters.profiles_sent : 1;
  h.queue_depth_frames = static_cast<std::uint16_t>(std::min<std::size_t>(queued / std::max<std::size_t>(per_frame, 1), 65535));
  h.queue_capacity_frames = static_cast<std::uint16_t>(
      std::min<std::size_t>(static_cast<std::size_t>(opt.queue_kb) * 1024u / std::max<std::size_t>(per_frame, 1), 65535));
  std::uint8_t buf[128];
  const result<std::size_t> n = proto::encode_health(h, buf, sizeof buf);
  if (n) {
    send_all(buf, *n);
    ++counters.health_sent;
  }
}

std::size_t head::impl::handle_command(const std::uint8_t* payload, std::size_t bytes) {
  ++counters.commands;
  proto::parsed_command parsed;
  proto::sensor_settings next = settings;
  proto::reply_code code = proto::handle_command(payload, bytes, next, parsed, limits);
  // Trigger modes this head was not set up for are refused (nothing changes).
  if (code == proto::reply_code::ok && parsed.cmd.code == proto::command_code::set_trigger_mode) {
    const proto::trigger_mode want = parsed.cmd.trigger.mode;
    const bool have = (want == proto::trigger_mode::free_run && trigger == trigger_kind::free_run) ||
                      (want == proto::trigger_mode::external && trigger == trigger_kind::gpio) ||
                      (want == proto::trigger_mode::encoder && trigger == trigger_kind::encoder);
    if (!have) code = proto::reply_code::not_available;
  }
  // Thresholds the extractor would refuse (its own rules beyond the protocol's ranges) are out
  // of range here, before anything changes.
  if (code == proto::reply_code::ok && parsed.cmd.code == proto::command_code::set_thresholds) {
    extractor_config x = chain_cfg.extraction;
    x.gradient_threshold_dn = parsed.cmd.thresholds.gradient_threshold_dn;
    x.saturation_level_dn = parsed.cmd.thresholds.saturation_level_dn;
    x.min_relative_intensity_permille = parsed.cmd.thresholds.min_relative_intensity_permille;
    x.max_region_width_px = parsed.cmd.thresholds.max_region_width_px;
    if (validate(x) != status::ok) code = proto::reply_code::out_of_range;
  }
  if (code == proto::reply_code::ok && parsed.cmd.code == proto::command_code::set_exposure &&
      source->set_exposure_us(parsed.cmd.exposure_us) != status::ok)
    code = proto::reply_code::not_available;
  if (code != proto::reply_code::ok) {
    ++counters.commands_refused;
    const result<std::size_t> n = proto::encode_reply(parsed, code, reply_buf, sizeof reply_buf);
    return n ? *n : 0;
  }
  const bool was_running = settings.running;
  if (!(next.thresholds == settings.thresholds)) thresholds_dirty = true;
  settings = next;
  if (was_running && !settings.running) {
    scan_active = false;  // the scan in progress is abandoned: no scan_end, receivers drop it
    source->restart_scan();
  }
  if (!was_running && settings.running) next_trigger_ns = monotonic_now_ns();
  result<std::size_t> n = status::invalid_argument;
  if (parsed.cmd.code == proto::command_code::read_version) {
    proto::version_info v;
    v.firmware_major = firmware_major;
    v.firmware_minor = firmware_minor;
    v.firmware_patch = firmware_patch;
    v.serial_number = opt.serial_number;
    v.max_rx_frame_bytes = static_cast<std::uint16_t>(port::tcp_rx_max_frame_bytes);
    n = proto::encode_version_reply(parsed.cmd.command_id, v, reply_buf, sizeof reply_buf);
  } else if (parsed.cmd.code == proto::command_code::read_calibration) {
    proto::reply_code rc = proto::reply_code::ok;
    n = proto::encode_calibration_reply(parsed.cmd.command_id, parsed.cmd.calibration, cal_blob, sizeof cal_blob,
                                        sizeof reply_buf - 64, reply_buf, sizeof reply_buf, rc);
  } else {
    n = proto::encode_reply(parsed, proto::reply_code::ok, reply_buf, sizeof reply_buf);
  }
  return n ? *n : 0;
}

void head::impl::service_io(std::int64_t wait_ns) {
  const std::int64_t deadline = monotonic_now_ns() + std::max<std::int64_t>(wait_ns, 0);
  do {
    const std::int64_t rem = std::max<std::int64_t>(deadline - monotonic_now_ns(), 0);
    if (tcp) (void)tcp->poll_once(serial ? std::min<std::int64_t>(rem, 1000000) : rem);
    if (serial) {
      if (!serial->disconnected()) {
        (void)serial_rx->poll_once(tcp ? 0 : rem, [&](const proto::frame_view& f) {
          if (f.type != proto::message_type::command) return;
          const std::size_t n = handle_command(f.payload, f.payload_bytes);
          if (n > 0) (void)serial->send_frame(reply_buf, n);
        });
      }
      if (!serial->disconnected()) (void)serial->poll_once(0);
      else if (!tcp && rem > 0) ::usleep(static_cast<useconds_t>(std::min<std::int64_t>(rem, 5000000) / 1000));
    }
    if (!tcp && !serial && rem > 0) ::usleep(static_cast<useconds_t>(rem / 1000));
  } while (monotonic_now_ns() < deadline);
}

head::head() : impl_(std::make_unique<impl>()) {}
head::~head() = default;

std::string head::open(const head_options& o) { return impl_->setup(o); }

int head::run(const std::atomic<bool>& stop, std::uint32_t flush_timeout_ms) {
  impl& s = *impl_;
  const std::int64_t slice_ns = 5000000;
  while (!stop.load() && !s.device_failed &&
         !(s.opt.max_scans > 0 && static_cast<std::int64_t>(s.counters.scans_completed) >= s.opt.max_scans)) {
    std::int64_t now = monotonic_now_ns();
    std::int64_t wait = slice_ns;
    if (s.settings.running) {
      if (s.trigger == trigger_kind::free_run) {
        if (s.source->paced_by_head()) {
          if (now >= s.next_trigger_ns) {
            s.capture(now, 0);
            s.next_trigger_ns += static_cast<std::int64_t>(s.settings.trigger.free_run_period_us) * 1000;
            now = monotonic_now_ns();
            if (s.next_trigger_ns < now) s.next_trigger_ns = now;  // behind: no burst to catch up
          }
          wait = std::min<std::int64_t>(s.next_trigger_ns - now, slice_ns);
        } else {
          s.capture(now, 0);  // the camera's frame rate paces the loop (next_frame waits)
          wait = 0;
        }
      }
#if defined(RIDGELINE_GPIOD_API)
      else if (s.trigger == trigger_kind::gpio) {
        port::trigger_event ev;
        if (s.gpio->wait_edge(1000000, ev) == status::ok) s.capture(ev.timestamp_ns, 0);
        wait = 0;
      } else {
        std::int64_t pos = 0, ts = 0;
        (void)s.encoder->update(1000000);
        if (s.encoder->read_position(pos, ts) == status::ok) {
          if (!s.encoder_primed) { s.last_encoder_trigger = pos; s.encoder_primed = true; }
          const std::int64_t div = s.settings.trigger.encoder_divider_counts;
          if (pos - s.last_encoder_trigger >= div || s.last_encoder_trigger - pos >= div) {
            s.last_encoder_trigger = pos;
            s.capture(ts, pos);
          }
        }
        wait = 0;
      }
#endif
    }
    now = monotonic_now_ns();
    if (now >= s.next_health_ns) {
      s.send_health(now);
      s.next_health_ns += static_cast<std::int64_t>(s.opt.health_ms) * 1000000;
      if (s.next_health_ns < now) s.next_health_ns = now + static_cast<std::int64_t>(s.opt.health_ms) * 1000000;
    }
    wait = std::min(wait, std::max<std::int64_t>(s.next_health_ns - now, 0));
    s.service_io(wait);
  }
  // Shutdown: whole frames only are queued; give the queues a bounded time to drain.
  (void)s.source->stop();
  const std::int64_t flush_end = monotonic_now_ns() + static_cast<std::int64_t>(flush_timeout_ms) * 1000000;
  while (monotonic_now_ns() < flush_end) {
    std::size_t pending = 0;
    if (s.tcp) {
      (void)s.tcp->poll_once(2000000);
      for (std::size_t i = 0; i < s.opt.max_clients; ++i) pending += s.tcp->client_stats_at(i).queued_bytes;
    }
    if (s.serial && !s.serial->disconnected()) {
      (void)s.serial->poll_once(2000000);
      pending += s.serial->tx_pending_bytes();
    }
    if (pending == 0) break;
  }
  if (s.tcp) s.tcp->close();
  if (s.serial) s.serial->close();
  return s.device_failed ? 1 : 0;
}

std::uint16_t head::tcp_port() const noexcept { return impl_->tcp ? impl_->tcp->bound_port() : 0; }
const head_counters& head::counters() const noexcept { return impl_->counters; }
double head::true_volume_mm3() const noexcept { return impl_->sim ? impl_->sim->true_volume_mm3() : 0.0; }
std::int32_t head::scan_frames() const noexcept { return impl_->frames_per_scan; }

}  // namespace ridgeline::head
