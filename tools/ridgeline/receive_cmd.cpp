// ridgeline receive: the host side of the wire protocol (docs/protocol.md). Connects to a head
// over TCP or a serial line, optionally sends commands, waits for complete scans (a profile
// with scan_start up to the scan_end message) and writes each: the profiles (CSV and the
// compact binary of tools/README.md), the depth map rebuilt from them with the core's
// depth_map_builder, its preview picture, and the head's measurement as JSON.
#include "cli.hpp"

#if defined(RIDGELINE_TOOL_HAS_PORT)

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/height_preview.hpp"
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/io/volume_report.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/port/uart.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/proto/scan_map.hpp"

namespace ridgeline::cli {
namespace {

constexpr const char* cmd_name = "receive";
constexpr std::size_t max_frame_bytes = proto::frame_overhead_bytes + proto::max_payload_bytes;

struct received_profile {
  proto::profile_header h;
  std::vector<proto::profile_point> points;
};

struct scan_data {
  std::vector<received_profile> profiles;
  proto::measurement_header mh{};
  std::vector<proto::region_measurement> regions;
  bool measured = false;
  proto::scan_end_message end{};
  std::uint64_t sequence_gaps = 0;
  bool have_health = false;
  proto::health_message health{};  // the head's last health before the scan-end
};

/// The head's pipeline counters in one line (docs/protocol.md "Health": the balance).
std::string health_line(const proto::health_message& h) {
  char b[640];
  std::snprintf(b, sizeof b,
                "head health at %.1f s: %llu frames captured = %llu processed + %llu dropped (source %llu, unreadable "
                "%llu, queue full %llu, chain %llu, unsent %llu) + %llu in flight%s; frame queue %u/%u; scans "
                "measured %u, unmeasured %u (analysis busy %u), %u in analysis; link drops %llu; edges without a "
                "frame %llu, free-run ticks skipped %llu",
                static_cast<double>(h.uptime_ms) * 1e-3, static_cast<unsigned long long>(h.frames_captured),
                static_cast<unsigned long long>(h.frames_processed), static_cast<unsigned long long>(h.frames_dropped),
                static_cast<unsigned long long>(h.dropped_source), static_cast<unsigned long long>(h.dropped_unreadable),
                static_cast<unsigned long long>(h.dropped_queue_full), static_cast<unsigned long long>(h.dropped_chain),
                static_cast<unsigned long long>(h.dropped_unsent), static_cast<unsigned long long>(h.frames_in_flight()),
                h.balanced() ? "" : " (NOT BALANCED)", h.frame_queue_depth, h.frame_queue_capacity, h.scans_measured,
                h.scans_unmeasured, h.scans_analysis_busy, h.analyses_in_flight,
                static_cast<unsigned long long>(h.link_dropped), static_cast<unsigned long long>(h.edge_timeouts),
                static_cast<unsigned long long>(h.ticks_skipped));
  return b;
}

void health_json(io::json_writer& w, const proto::health_message& h) {
  w.begin_object()
      .field("uptime_ms", h.uptime_ms)
      .field("frames_captured", h.frames_captured)
      .field("frames_processed", h.frames_processed)
      .field("frames_dropped", h.frames_dropped)
      .field("frames_in_flight", h.frames_in_flight())
      .field("balanced", h.balanced())
      .key("dropped")
      .begin_object(true)
      .field("source", h.dropped_source)
      .field("unreadable", h.dropped_unreadable)
      .field("queue_full", h.dropped_queue_full)
      .field("chain", h.dropped_chain)
      .field("unsent", h.dropped_unsent)
      .end_object()
      .field("frames_queued", h.frames_queued)
      .field("frame_queue_depth", h.frame_queue_depth)
      .field("frame_queue_capacity", h.frame_queue_capacity)
      .field("scans_measured", h.scans_measured)
      .field("scans_unmeasured", h.scans_unmeasured)
      .field("scans_analysis_busy", h.scans_analysis_busy)
      .field("analyses_in_flight", h.analyses_in_flight)
      .field("link_dropped", h.link_dropped)
      .field("candidate_overflows", h.candidate_overflows)
      .field("frames_rejected", h.frames_rejected)
      .field("edge_timeouts", h.edge_timeouts)
      .field("ticks_skipped", h.ticks_skipped)
      .end_object();
}

std::string fmt(double v, int decimals) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

void put_le(std::vector<std::uint8_t>& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu));
}

bool make_dir(const std::string& d) { return ::mkdir(d.c_str(), 0777) == 0 || errno == EEXIST; }

// profiles.bin: tools/README.md "profiles.bin".
std::vector<std::uint8_t> encode_profiles_bin(const scan_data& s) {
  std::vector<std::uint8_t> b;
  for (const char c : {'R', 'L', 'P', 'B'}) b.push_back(static_cast<std::uint8_t>(c));
  put_le(b, 1, 2);  // version
  put_le(b, 0, 2);
  put_le(b, s.profiles.size(), 4);
  put_le(b, 0, 4);
  for (const received_profile& p : s.profiles) {
    put_le(b, p.h.sequence, 4);
    put_le(b, p.h.timestamp_ns, 8);
    put_le(b, static_cast<std::uint64_t>(p.h.encoder_count), 8);
    put_le(b, p.h.exposure_us, 4);
    put_le(b, p.h.flags, 2);
    put_le(b, p.h.point_count, 2);
    put_le(b, p.h.z_scale_nm, 4);
    put_le(b, static_cast<std::uint32_t>(p.h.z_offset_nm), 4);
    put_le(b, p.h.x_scale_nm, 4);
    put_le(b, static_cast<std::uint32_t>(p.h.x_offset_nm), 4);
    for (std::size_t i = 0; i < p.h.point_count; ++i) {
      put_le(b, static_cast<std::uint16_t>(p.points[i].z_counts), 2);
      // A Z-only profile's x_counts is its index, so that x_nm = x_offset_nm + x_counts * x_scale_nm holds.
      put_le(b, static_cast<std::uint16_t>(p.h.has_x() ? p.points[i].x_counts : static_cast<std::int16_t>(i)), 2);
    }
  }
  return b;
}

// A region's value in the unit of `scale` when it was measured, else null (absent on the wire).
/// A measured value (its presence bit set), scaled, with `decimals` decimals; else null.
void measured_or_null(io::json_writer& w, const proto::region_measurement& r, std::uint16_t presence_bit,
                      std::int64_t v, double scale, int decimals) {
  if (r.has(presence_bit)) w.fixed(static_cast<double>(v) * scale, decimals);
  else w.null();
}

const char* trigger_name(proto::trigger_mode t) {
  switch (t) {
    case proto::trigger_mode::free_run: return "free-run";
    case proto::trigger_mode::encoder: return "encoder";
    case proto::trigger_mode::external: return "external";
  }
  return "unknown";
}

// The rules of the head's depth map (docs/protocol.md 11a), as the scan-end carried them.
/// A one-line object of whole numbers, in the order given.
template <typename Int>
void int_object(io::json_writer& w, std::initializer_list<std::pair<const char*, Int>> fields) {
  w.begin_object(true);
  for (const auto& f : fields) w.field(f.first, f.second);
  w.end_object();
}

void map_rules_json(io::json_writer& w, const proto::scan_end_message& e) {
  int_object<long long>(w, {{"x0_um", e.map_x0_um}, {"y0_um", e.map_y0_um}, {"cell_x_um", e.map_cell_x_um},
                            {"cell_y_um", e.map_cell_y_um}, {"width_cells", e.map_width_cells},
                            {"height_cells", e.map_height_cells}, {"max_gap_um", e.max_gap_um},
                            {"max_gap_rows", e.max_gap_rows}, {"z_min_um", e.z_min_um}, {"z_max_um", e.z_max_um},
                            {"direction", e.direction}});
}

void counters_json(io::json_writer& w, const proto::frame_decoder_counters& c) {
  int_object<unsigned long long>(w, {{"frames_ok", c.frames_ok}, {"idle_delimiters", c.idle_delimiters},
                                     {"rejected", c.rejected()}, {"oversized", c.oversized},
                                     {"cobs_error", c.cobs_error}, {"truncated", c.truncated},
                                     {"bad_length", c.bad_length}, {"bad_crc", c.bad_crc},
                                     {"bad_magic", c.bad_magic}, {"unknown_version", c.unknown_version},
                                     {"unknown_type", c.unknown_type}});
}

// DIR/preview.png: the rebuilt map levelled and segmented as the head does it with the scan
// defaults (io::analyse_depth_map), the regions outlined with their volumes. A map the analysis
// cannot level (no datum plane) is drawn as built, and the title says why.
std::string write_preview(const std::string& dir, const depth_map& built, const scan_data& s,
                          const io::height_preview_options& popt) {
  io::volume_report rep;
  io::volume_maps maps;
  const io::outcome a = io::analyse_depth_map(built, io::volume_options{}, rep, &maps);
  double head_mm3 = 0.0;
  for (const proto::region_measurement& r : s.regions)
    if (r.has(proto::region_flags::volume_present)) head_mm3 += static_cast<double>(r.volume_um3) * 1e-9;
  char title[200];
  int n = a.ok() ? std::snprintf(title, sizeof title, "scan %u  %zu region%s  %.2f mm3 (head %.2f)", s.end.scan_id,
                                 rep.regions.size(), rep.regions.size() == 1 ? "" : "s", rep.total_volume_mm3, head_mm3)
                 : std::snprintf(title, sizeof title, "scan %u  not levelled", s.end.scan_id);
  if ((s.end.flags & proto::scan_end_flags::true_volume_present) && n > 0 && static_cast<std::size_t>(n) < sizeof title)
    std::snprintf(title + n, sizeof title - static_cast<std::size_t>(n), "  true %.2f mm3",
                  static_cast<double>(s.end.true_volume_um3) * 1e-9);
  io::height_preview_options o = popt;
  o.title = title;
  const std::vector<io::preview_region> pr = io::preview_regions_of(rep.regions.data(), rep.regions.size());
  io::height_preview pic;
  const io::outcome r = a.ok() ? io::render_height_preview(maps.levelled.view(), maps.labels.data(), pr.data(), pr.size(), o, pic)
                               : io::render_height_preview(built, nullptr, nullptr, 0, o, pic);
  if (!r.ok()) return dir + "/preview.png: " + r.error;
  const io::outcome w = io::write_preview_png_file(dir + "/preview.png", pic);
  return w.ok() ? std::string() : w.error;
}

// Writes DIR/scan_<k>/... (preview.png unless popt is null); returns an empty string or the
// error. `measured_mm3` gets the sum.
std::string write_scan(const std::string& dir, const scan_data& s, const proto::frame_decoder_counters& dec,
                       std::uint64_t messages_rejected, double& measured_mm3, const io::height_preview_options* popt) {
  if (!make_dir(dir)) return dir + ": " + std::strerror(errno);
  // profiles.csv
  std::string csv = "sequence,timestamp_ns,encoder,point,x_mm,z_mm\n";
  for (const received_profile& p : s.profiles)
    for (std::size_t i = 0; i < p.h.point_count; ++i) {
      if (!p.points[i].valid()) continue;
      csv += std::to_string(p.h.sequence) + "," + std::to_string(p.h.timestamp_ns) + "," +
             std::to_string(p.h.encoder_count) + "," + std::to_string(i) + "," +
             fmt(static_cast<double>(proto::x_nm(p.h, p.points[i], i)) * 1e-6, 6) + "," +
             fmt(static_cast<double>(proto::z_nm(p.h, p.points[i])) * 1e-6, 6) + "\n";
    }
  io::outcome o = io::write_bytes_file(dir + "/profiles.csv", csv.data(), csv.size());
  if (!o.ok()) return o.error;
  const std::vector<std::uint8_t> bin = encode_profiles_bin(s);
  o = io::write_bytes_file(dir + "/profiles.bin", bin.data(), bin.size());
  if (!o.ok()) return o.error;

  // The depth map as the head built it before levelling it, rebuilt from the profiles with the
  // rules the scan-end message carries (proto/scan_map.hpp).
  const proto::scan_end_message& e = s.end;
  const bool enc = e.encoder_positions();
  constexpr std::size_t max_width = 16384;
  if (e.map_width_cells > max_width)
    return "the scan's map is " + std::to_string(e.map_width_cells) + " cells wide, at most " +
           std::to_string(max_width) + " here";
  if (proto::scan_map_cells(e) > (std::size_t{1} << 28))
    return "the scan's map has " + std::to_string(proto::scan_map_cells(e)) + " cells, too many";
  std::vector<std::int32_t> cells(proto::scan_map_cells(e), depth_invalid_um);
  const result<depth_map> map = proto::scan_map_create(e, cells.data(), cells.size());
  if (!map) return "the scan's map geometry is invalid";
  auto builder = std::make_unique<depth_map_builder<max_width>>();
  if (builder->begin(*map, proto::scan_map_builder_config(e)) != status::ok)
    return "the depth map builder refused the scan's rules";
  std::vector<profile_point_um> pts;
  for (const received_profile& p : s.profiles) {
    pts.resize(p.h.point_count);
    if (proto::profile_points_um(p.h, p.points.data(), pts.data(), pts.size()) != status::ok)
      return "a profile's points do not fit";
    (void)proto::push_scan_profile(*builder, e, p.h, pts.data(), pts.size());
  }
  (void)builder->finish();
  o = io::write_depth_map_dir(dir, *map);
  if (!o.ok()) return o.error;
  if (popt != nullptr)
    if (std::string err = write_preview(dir, *map, s, *popt); !err.empty()) return err;

  // results.json
  measured_mm3 = 0.0;
  io::json_writer w;
  w.begin_object()
      .field("format", "ridgeline-receive-results")
      .field("version", 1)
      .field("scan_id", e.scan_id)
      .field("first_sequence", e.first_sequence)
      .field("frame_count", e.frame_count)
      .field("profiles_received", s.profiles.size())
      .field("sequence_gaps", s.sequence_gaps)
      .field("trigger", trigger_name(e.trigger))
      .field_fixed("position_um_per_step", static_cast<double>(e.position_um_q16) / 65536.0, 6)
      .field("encoder_positions", enc)
      .key("map");
  map_rules_json(w, e);
  w.field("measured", s.measured).key("regions").begin_array();
  for (const proto::region_measurement& r : s.regions) {
    if (r.has(proto::region_flags::volume_present)) measured_mm3 += static_cast<double>(r.volume_um3) * 1e-9;
    w.begin_object(true)
        .field("id", r.region_id)
        .field("valid", (r.flags & proto::region_flags::valid) != 0)
        .field("cells", r.point_count)
        .key("volume_mm3");
    measured_or_null(w, r, proto::region_flags::volume_present, r.volume_um3, 1e-9, 6);
    w.key("area_mm2");
    measured_or_null(w, r, proto::region_flags::area_present, r.area_um2, 1e-6, 6);
    w.key("min_height_mm");
    measured_or_null(w, r, proto::region_flags::min_height_present, r.min_height_um, 1e-3, 3);
    w.key("max_height_mm");
    measured_or_null(w, r, proto::region_flags::max_height_present, r.max_height_um, 1e-3, 3);
    w.key("mean_height_mm");
    measured_or_null(w, r, proto::region_flags::mean_height_present, r.mean_height_um, 1e-3, 3);
    w.key("centroid_mm").begin_array(true);
    measured_or_null(w, r, proto::region_flags::centroid_x_present, r.centroid_x_um, 1e-3, 3);
    measured_or_null(w, r, proto::region_flags::centroid_y_present, r.centroid_y_um, 1e-3, 3);
    measured_or_null(w, r, proto::region_flags::centroid_z_present, r.centroid_z_um, 1e-3, 3);
    w.end_array().end_object();
  }
  w.end_array().field_fixed("volume_mm3", measured_mm3, 6);
  if (e.flags & proto::scan_end_flags::true_volume_present)
    w.field_fixed("true_volume_mm3", static_cast<double>(e.true_volume_um3) * 1e-9, 6);
  w.key("decoder");
  counters_json(w, dec);
  if (s.have_health) {
    w.key("head_health");
    health_json(w, s.health);
  }
  w.field("messages_rejected", messages_rejected).end_object();
  const std::string& j = w.str();
  o = io::write_bytes_file(dir + "/results.json", j.data(), j.size());
  if (!o.ok()) return o.error;
  return {};
}

struct link {
  port::tcp_client tcp;
  port::uart serial;
  bool is_tcp = true;
  status read(std::uint8_t* out, std::size_t cap, std::int64_t timeout_ns, std::size_t& got) {
    return is_tcp ? tcp.read(out, cap, timeout_ns, got) : serial.read(out, cap, timeout_ns, got);
  }
  status send(const std::uint8_t* b, std::size_t n) {
    if (is_tcp) return tcp.send_all(b, n, 2000000000LL);
    const status s = serial.send_frame(b, n);
    if (s != status::ok) return s;
    return serial.poll_once(2000000000LL);
  }
  bool disconnected() const { return is_tcp ? tcp.disconnected() : serial.disconnected(); }
  std::string error() const { return std::string(is_tcp ? tcp.last_error() : serial.last_error()); }
};

const char* code_name(proto::command_code c) {
  switch (c) {
    case proto::command_code::start: return "start";
    case proto::command_code::stop: return "stop";
    case proto::command_code::set_exposure: return "set_exposure";
    case proto::command_code::set_thresholds: return "set_thresholds";
    case proto::command_code::set_trigger_mode: return "set_trigger_mode";
    case proto::command_code::read_calibration: return "read_calibration";
    case proto::command_code::read_version: return "read_version";
  }
  return "unknown";
}

}  // namespace

int run_receive(int argc, char** argv) {
  const std::vector<option_spec> specs = {{"tcp", true},     {"serial", true},          {"baud", true},
                                          {"out", true},     {"scans", true},           {"timeout-s", true},
                                          {"command", true}, {"set-exposure-us", true}, {"set-period-us", true},
                                          {"quiet", false},  {"preview-range-mm", true},
                                          {"no-preview", false}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, cmd_name, specs, a); rc >= 0) return rc;
  if (a.has("tcp") == a.has("serial")) return usage_error(cmd_name, "give exactly one of --tcp HOST:PORT and --serial DEVICE");
  std::int64_t scans = 1, timeout_s = 60, baud = 115200;
  if (const io::outcome r = parse_int_options(a, {{"scans", 0, 1000000, &scans},
                                              {"timeout-s", 1, 86400, &timeout_s},
                                              {"baud", 50, 4000000, &baud}});
      !r.ok())
    return usage_error(cmd_name, r.error);
  if (scans > 0 && !a.has("out")) return usage_error(cmd_name, "--out DIR is needed (or --scans 0 to only send commands)");
  const std::string out_dir = a.has("out") ? *a.last("out") : std::string();
  const bool quiet = a.has("quiet") || !::isatty(2);  // the progress line only on a terminal
  io::height_preview_options preview_opt;
  const bool no_preview = a.has("no-preview");
  if (const std::string* v = a.last("preview-range-mm"))
    if (const io::outcome r = io::parse_preview_range_mm(*v, preview_opt); !r.ok())
      return usage_error(cmd_name, "--preview-range-mm: " + r.error);

  // The commands, in the order given.
  std::vector<proto::command> cmds;
  std::uint16_t next_id = 1;
  for (const auto& o : a.options) {
    proto::command c;
    c.command_id = next_id;
    if (o.first == "command") {
      if (o.second == "start") c.code = proto::command_code::start;
      else if (o.second == "stop") c.code = proto::command_code::stop;
      else if (o.second == "read-version") c.code = proto::command_code::read_version;
      else return usage_error(cmd_name, "--command: expected start, stop or read-version, got '" + o.second + "'");
    } else if (o.first == "set-exposure-us") {
      std::int64_t v = 0;
      if (const io::outcome r = parse_int_option(o.second, "set-exposure-us", 0, 0xFFFFFFFFll, v); !r.ok())
        return usage_error(cmd_name, r.error);
      c.code = proto::command_code::set_exposure;
      c.exposure_us = static_cast<std::uint32_t>(v);
    } else if (o.first == "set-period-us") {
      std::int64_t v = 0;
      if (const io::outcome r = parse_int_option(o.second, "set-period-us", 0, 0xFFFFFFFFll, v); !r.ok())
        return usage_error(cmd_name, r.error);
      c.code = proto::command_code::set_trigger_mode;
      c.trigger.free_run_period_us = static_cast<std::uint32_t>(v);
    } else {
      continue;
    }
    cmds.push_back(c);
    ++next_id;
  }

  link l;
  if (a.has("tcp")) {
    const std::string& hp = *a.last("tcp");
    const std::size_t c = hp.rfind(':');
    std::int64_t port = 0;
    if (c == std::string::npos || !parse_int_option(hp.substr(c + 1), "tcp", 1, 65535, port).ok())
      return usage_error(cmd_name, "--tcp: expected HOST:PORT, got '" + hp + "'");
    if (const io::outcome r = l.tcp.connect(hp.substr(0, c), static_cast<std::uint16_t>(port), 5000000000LL); !r.ok())
      return input_error(cmd_name, hp, r.error);
  } else {
    l.is_tcp = false;
    port::uart_config uc;
    uc.device_path = *a.last("serial");
    uc.baud = static_cast<std::uint32_t>(baud);
    if (const io::outcome r = l.serial.open(uc); !r.ok()) return input_error(cmd_name, uc.device_path, r.error);
  }

  auto decoder = std::make_unique<proto::frame_decoder<max_frame_bytes>>();
  std::vector<std::uint8_t> buf(64 * 1024);
  std::vector<proto::profile_point> points(proto::max_profile_points(false));
  std::vector<proto::region_measurement> regions(proto::max_measurement_regions);
  scan_data cur;
  bool in_scan = false;
  // Scans whose profiles are all in but whose scan-end has not come yet: the head analyses a
  // scan while the next one runs, so its measurement and scan-end come during the next scan.
  std::deque<scan_data> closed;
  constexpr std::size_t max_closed = 4;
  bool have_measurement = false;  // the measurement just before a scan-end
  proto::measurement_header pending_mh{};
  std::vector<proto::region_measurement> pending_regions;
  bool have_health = false;
  proto::health_message last_health{};
  std::uint64_t messages_rejected = 0;
  std::int64_t saved = 0;
  std::size_t cmd_sent = 0;
  bool awaiting_reply = false;
  bool failed = false;
  const std::int64_t deadline = port::monotonic_now_ns() + timeout_s * 1000000000LL;
  std::int64_t reply_deadline = 0, last_progress = 0;

  auto send_next_command = [&]() {
    if (cmd_sent >= cmds.size()) return;
    std::uint8_t f[128];
    const result<std::size_t> n = proto::encode_command(cmds[cmd_sent], f, sizeof f);
    if (!n || l.send(f, *n) != status::ok) {
      std::fprintf(stderr, "ridgeline receive: sending %s failed: %s\n", code_name(cmds[cmd_sent].code), l.error().c_str());
      failed = true;
      return;
    }
    awaiting_reply = true;
    reply_deadline = port::monotonic_now_ns() + 3000000000LL;
  };
  send_next_command();

  auto on_frame = [&](const proto::frame_view& f) {
    switch (f.type) {
      case proto::message_type::reply: {
        const result<proto::reply_view> r = proto::decode_reply(f);
        if (!r) { ++messages_rejected; return; }
        if (!awaiting_reply || cmd_sent >= cmds.size() || r->command_id != cmds[cmd_sent].command_id) return;
        std::string extra;
        if (const result<proto::version_info> v = proto::decode_version_info(*r))
          extra = ": protocol " + std::to_string(v->protocol_version) + ", firmware " + std::to_string(v->firmware_major) +
                  "." + std::to_string(v->firmware_minor) + "." + std::to_string(v->firmware_patch) + ", serial " +
                  std::to_string(v->serial_number);
        std::printf("reply to %s (id %u): %s%s\n", code_name(cmds[cmd_sent].code), r->command_id, proto::to_string(r->code),
                    extra.c_str());
        std::fflush(stdout);
        awaiting_reply = false;
        ++cmd_sent;
        send_next_command();
        return;
      }
      case proto::message_type::profile: {
        const result<proto::profile_header> h = proto::decode_profile(f, points.data(), points.size());
        if (!h) { ++messages_rejected; return; }
        if (h->flags & proto::profile_flags::scan_start) {
          if (in_scan && !cur.profiles.empty()) {  // waits for its scan-end (or is dropped)
            closed.push_back(std::move(cur));
            if (closed.size() > max_closed) closed.pop_front();
          }
          cur = scan_data{};
          in_scan = true;
        } else if (!in_scan) {
          return;  // the middle of a scan that started before we joined
        }
        if (!cur.profiles.empty()) {
          const std::uint32_t d = h->sequence - cur.profiles.back().h.sequence;
          if (d != 1) cur.sequence_gaps += d - 1;
        }
        received_profile rp;
        rp.h = *h;
        rp.points.resize(h->point_count);
        if (h->point_count > 0) std::memcpy(rp.points.data(), points.data(), h->point_count * sizeof(proto::profile_point));
        cur.profiles.push_back(std::move(rp));
        return;
      }
      case proto::message_type::measurement: {
        const result<proto::measurement_header> m =
            proto::decode_measurement(f.payload, f.payload_bytes, regions.data(), regions.size());
        if (!m) { ++messages_rejected; return; }
        // Its scan is the one of the scan-end that follows it.
        pending_mh = *m;
        pending_regions.assign(regions.begin(), regions.begin() + m->region_count);
        have_measurement = true;
        return;
      }
      case proto::message_type::health: {
        const result<proto::health_message> hm = proto::decode_health(f);
        if (!hm) { ++messages_rejected; return; }
        last_health = *hm;
        have_health = true;
        return;
      }
      case proto::message_type::scan_end: {
        const result<proto::scan_end_message> e = proto::decode_scan_end(f);
        if (!e) { ++messages_rejected; return; }
        const bool measurement = have_measurement;
        have_measurement = false;
        // The scan it closes: its first profile received lies in first_sequence ..
        // first_sequence + frame_count - 1 (the first frames may have been lost).
        const auto of_this_scan = [&](const scan_data& d) {
          return !d.profiles.empty() &&
                 static_cast<std::uint32_t>(d.profiles.front().h.sequence - e->first_sequence) < e->frame_count;
        };
        scan_data done;
        if (in_scan && of_this_scan(cur)) {
          in_scan = false;
          done = std::move(cur);
          cur = scan_data{};
        } else {
          auto it = closed.begin();
          while (it != closed.end() && !of_this_scan(*it)) ++it;
          if (it == closed.end()) return;  // a scan we did not see start
          done = std::move(*it);
          closed.erase(it);
        }
        if (saved >= scans) return;
        done.end = *e;
        done.measured = measurement && (e->flags & proto::scan_end_flags::measured) != 0;
        if (done.measured) {
          done.mh = pending_mh;
          done.regions = pending_regions;
        } else {
          done.regions.clear();
        }
        done.have_health = have_health;
        done.health = last_health;
        // Profiles lost at the start and the end of the scan count as gaps too.
        done.sequence_gaps += done.profiles.front().h.sequence - e->first_sequence;
        const std::uint32_t last = e->first_sequence + e->frame_count - 1;
        if (done.profiles.back().h.sequence != last) done.sequence_gaps += last - done.profiles.back().h.sequence;
        if (!make_dir(out_dir)) {
          std::fprintf(stderr, "\nridgeline receive: %s: %s\n", out_dir.c_str(), std::strerror(errno));
          failed = true;
          return;
        }
        const std::string dir = out_dir + "/scan_" + std::to_string(saved);
        double measured = 0.0;
        const std::string err = write_scan(dir, done, decoder->counters(), messages_rejected, measured, no_preview ? nullptr : &preview_opt);
        if (!err.empty()) {
          std::fprintf(stderr, "\nridgeline receive: %s\n", err.c_str());
          failed = true;
          return;
        }
        if (!quiet) std::fputs("\r\033[K", stderr);
        std::size_t without_volume = 0;
        for (const proto::region_measurement& r : done.regions)
          if (!r.has(proto::region_flags::volume_present)) ++without_volume;
        std::printf("scan %u: %zu profiles (%llu missing), %zu region(s), measured volume %.4f mm3", e->scan_id,
                    done.profiles.size(), static_cast<unsigned long long>(done.sequence_gaps), done.regions.size(), measured);
        if (without_volume > 0) std::printf(" (%zu region(s) without a volume: not measured)", without_volume);
        if (e->flags & proto::scan_end_flags::true_volume_present) {
          const double t = static_cast<double>(e->true_volume_um3) * 1e-9;
          std::printf(", true volume %.4f mm3 (%+.2f %%)", t, t > 0 ? 100.0 * (measured - t) / t : 0.0);
        }
        std::printf("; picture %s/preview.png\n", dir.c_str());
        if (saved + 1 >= scans) std::printf("%s\n", have_health ? health_line(last_health).c_str() : "head health: no health message received yet");
        std::fflush(stdout);
        ++saved;
        return;
      }
      default: return;
    }
  };

  while (!failed) {
    if (saved >= scans && cmd_sent >= cmds.size()) break;
    const std::int64_t now = port::monotonic_now_ns();
    if (now >= deadline) {
      if (!quiet) std::fputs("\n", stderr);
      std::fprintf(stderr, "ridgeline receive: timeout: %lld of %lld scan(s) complete after %lld s\n",
                   static_cast<long long>(saved), static_cast<long long>(scans), static_cast<long long>(timeout_s));
      return exit_bad_input;
    }
    if (awaiting_reply && now >= reply_deadline) {
      std::fprintf(stderr, "ridgeline receive: no reply to %s within 3 s\n", code_name(cmds[cmd_sent].code));
      return exit_bad_input;
    }
    std::size_t got = 0;
    const status s = l.read(buf.data(), buf.size(), 100000000LL, got);
    if (s == status::ok) {
      decoder->feed(buf.data(), got, on_frame);
    } else if (s != status::timeout || l.disconnected()) {
      std::fprintf(stderr, "\nridgeline receive: the connection failed: %s\n",
                   l.disconnected() ? "the head went away" : l.error().c_str());
      return exit_bad_input;
    }
    if (!quiet && now - last_progress > 200000000LL && saved < scans) {
      last_progress = now;
      std::fprintf(stderr, "\r\033[Kscan %lld/%lld: %s %zu profiles, %u frames rejected", static_cast<long long>(saved + 1),
                   static_cast<long long>(scans), in_scan ? "receiving," : "waiting for a scan start,",
                   in_scan ? cur.profiles.size() : 0, decoder->counters().rejected());
    }
  }
  return failed ? exit_bad_input : exit_ok;
}

}  // namespace ridgeline::cli

#else  // no port layer in this build

#include <cstdio>

namespace ridgeline::cli {
int run_receive(int, char**) {
  std::fputs("ridgeline receive: not available in this build (it needs the Linux port layer, port/linux)\n", stderr);
  return exit_usage;
}
}  // namespace ridgeline::cli

#endif
