// ridgeline-head: settings from the configuration file and the command line (the same keys).
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "ridgeline/head/head.hpp"
#include "ridgeline/measure/scan_defaults.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "web_server.hpp"

namespace ridgeline::head {
namespace {

io::outcome bad(const std::string& key, const std::string& what, const std::string& value) {
  return io::outcome::failure(status::invalid_argument, key + ": expected " + what + ", got '" + value + "'");
}

bool parse_i64(const std::string& v, std::int64_t lo, std::int64_t hi, std::int64_t& out) {
  if (v.empty() || v.size() > 19) return false;
  for (std::size_t i = (v[0] == '-' ? 1 : 0); i < v.size(); ++i)
    if (v[i] < '0' || v[i] > '9') return false;
  if (v == "-") return false;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), nullptr, 10);
  if (errno == ERANGE || x < lo || x > hi) return false;
  out = x;
  return true;
}

bool parse_f64(const std::string& v, double lo, double hi, double& out) {
  if (v.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (errno == ERANGE || end != v.c_str() + v.size() || !std::isfinite(x) || x < lo || x > hi) return false;
  out = x;
  return true;
}

bool parse_bool(const std::string& v, bool& out) {
  if (v == "1" || v == "true" || v == "yes" || v == "on") { out = true; return true; }
  if (v == "0" || v == "false" || v == "no" || v == "off") { out = false; return true; }
  return false;
}

std::string trim(const std::string& s) {
  const std::size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return {};
  const std::size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

}  // namespace

io::outcome apply_option(const std::string& key, const std::string& value, head_options& o) {
  std::int64_t i = 0;
  double d = 0.0;
  auto int_opt = [&](std::int64_t lo, std::int64_t hi, auto& dst) -> io::outcome {
    if (!parse_i64(value, lo, hi, i))
      return bad(key, "an integer in " + std::to_string(lo) + ".." + std::to_string(hi), value);
    dst = static_cast<std::remove_reference_t<decltype(dst)>>(i);
    return {};
  };
  auto dbl_opt = [&](double lo, double hi, double& dst) -> io::outcome {
    if (!parse_f64(value, lo, hi, d))
      return bad(key, "a number in " + std::to_string(lo) + ".." + std::to_string(hi), value);
    dst = d;
    return {};
  };
  auto bool_opt = [&](bool& dst) -> io::outcome {
    return parse_bool(value, dst) ? io::outcome::success() : bad(key, "1/0, true/false, yes/no or on/off", value);
  };
  if (key == "source") {
    if (value != "sim" && value.rfind("v4l2:", 0) != 0 && value.rfind("folder:", 0) != 0)
      return bad(key, "sim, v4l2:/dev/videoN or folder:DIR", value);
    o.source = value;
    return {};
  }
  if (key == "sim-part") {
    sim::scan_part_kind kind{};
    if (sim::part_kind_from_string(value.c_str(), kind) != status::ok)
      return bad(key, "straight, curved, annular or dots", value);
    o.sim_part = value;
    return {};
  }
  if (key == "sim-pitch-mm") return dbl_opt(0.01, 10.0, o.sim_pitch_mm);
  if (key == "sim-reflection") return dbl_opt(0.0, 1.0, o.sim_reflection);
  if (key == "sim-seed") return int_opt(0, INT64_MAX, o.sim_seed);
  if (key == "sim-prerender") return bool_opt(o.sim_prerender);
  if (key == "sim-bits") {
    if (value != "8" && value != "10" && value != "12" && value != "16") return bad(key, "8, 10, 12 or 16", value);
    o.sim_bits = std::atoi(value.c_str());
    return {};
  }
  if (key == "pixel-format") {
    if (value != "GREY" && value != "Y10" && value != "Y12" && value != "Y16" && value != "auto")
      return bad(key, "GREY, Y10, Y12, Y16 or auto", value);
    o.pixel_format = value;
    return {};
  }
  if (key == "tcp" || key == "http") {
    const std::size_t c = value.rfind(':');
    if (c == std::string::npos || c == 0 || !parse_i64(value.substr(c + 1), 0, 65535, i))
      return bad(key, "HOST:PORT (IPv4 dotted quad, port 0..65535)", value);
    if (key == "http" && !web_page_built())
      return io::outcome::failure(status::unsupported, "http: this ridgeline-head was built without the web page "
                                                       "(RIDGELINE_HEAD_WEB=OFF: libmicrohttpd-dev, scripts/setup-deps)");
    (key == "tcp" ? o.tcp : o.http) = value;
    return {};
  }
  if (key == "serial") {
    if (value.empty()) return bad(key, "a device path", value);
    o.serial = value;
    return {};
  }
  if (key == "baud") return int_opt(50, 4000000, o.baud);
  if (key == "calib") { o.calib_path = value; return {}; }
  if (key == "trigger") {
    if (value != "free-run" && value.rfind("gpio:", 0) != 0 && value.rfind("encoder:", 0) != 0)
      return bad(key, "free-run, gpio:CHIP:LINE or encoder:CHIP:A:B", value);
    o.trigger = value;
    return {};
  }
  if (key == "period-us") return int_opt(100, 10000000, o.period_us);
  if (key == "encoder-divider") return int_opt(1, 65535, o.encoder_divider);
  if (key == "encoder-um") return dbl_opt(0.001, 1000.0, o.encoder_um_per_count);
  if (key == "pitch-mm") return dbl_opt(0.001, 100.0, o.pitch_mm);
  if (key == "scan-frames") return int_opt(0, 32767, o.scan_frames);
  if (key == "cell-um") return int_opt(1, scan_limits::max_cell_um, o.scan.cell_um);
  if (key == "threshold-um") return int_opt(0, scan_limits::max_threshold_um, o.scan.threshold_um);
  if (key == "min-area-mm2") return dbl_opt(0.0, scan_limits::max_min_area_mm2, o.scan.min_area_mm2);
  if (key == "rim-cells") return int_opt(0, scan_limits::max_rim_margin_cells, o.scan.rim_margin_cells);
  if (key == "datum-ring-cells") return int_opt(0, scan_limits::max_datum_ring_cells, o.scan.datum_ring_cells);
  if (key == "reflection-side") {
    if (!ridgeline::reflection_side_from_string(value.c_str(), o.scan.reflection))
      return bad(key, "none, after, before or auto", value);
    o.scan.reflection_given = true;
    return {};
  }
  if (key == "centre") {
    if (!ridgeline::centre_estimator_from_string(value.c_str(), o.scan.extraction.centre)) return bad(key, "cog, peak, two or robust", value);
    return {};
  }
  if (key == "material") {
    if (value != "opaque" && value != "transparent") return bad(key, "opaque or transparent", value);
    o.scan.transparent = value == "transparent";
    return {};
  }
  if (key == "policy") {
    ridgeline::spot_policy p{};
    if (ridgeline::spot_policy_from_string(value.c_str(), p) && p != ridgeline::spot_policy::all) {
      o.scan.extraction.policy = p;
      o.scan.policy_given = true;
      return {};
    }
    return bad(key, "best, strongest, first, last, nearest or leading-edge", value);
  }
  if (key == "max-gap-um") return int_opt(0, scan_limits::max_gap_um, o.scan.max_gap_um);
  if (key == "k") {
    if (value == "auto") {
      o.scan.extraction.k_mode = threshold_mode::automatic;
      o.scan.extraction.gradient_threshold_dn = head_scan_defaults().extraction.gradient_threshold_dn;
      o.k_given = false;
      return {};
    }
    if (!parse_i64(value, 1, 65535, i)) return bad(key, "auto or an integer in 1..65535", value);
    o.scan.extraction.k_mode = threshold_mode::fixed;
    o.scan.extraction.gradient_threshold_dn = static_cast<std::int32_t>(i);
    o.k_given = true;
    return {};
  }
  if (key == "exposure-us") return int_opt(10, 1000000, o.exposure_us);
  if (key == "health-ms") return int_opt(10, 3600000, o.health_ms);
  if (key == "max-clients") return int_opt(1, 64, o.max_clients);
  if (key == "queue-kb") return int_opt(16, 1 << 20, o.queue_kb);
  if (key == "frame-queue") return int_opt(1, 4096, o.frame_queue);
  if (key == "rt-priority") return int_opt(0, 99, o.rt_priority);
  if (key == "analysis-wait-frames") return int_opt(0, 4096, o.analysis_wait_frames);
  if (key == "sim-width-px") return int_opt(64, 4096, o.sim_width_px);
  if (key == "sim-height-px") return int_opt(16, 4096, o.sim_height_px);
  if (key == "serial-number") return int_opt(0, 0xFFFFFFFFll, o.serial_number);
  if (key == "stopped") return bool_opt(o.start_stopped);
  if (key == "max-scans") return int_opt(0, INT64_MAX, o.max_scans);
  if (key == "ready-file") { o.ready_file = value; return {}; }
  if (key == "quiet") return bool_opt(o.quiet);
  if (key == "preview-dir") {
    if (value.empty()) return bad(key, "a directory", value);
    o.preview_dir = value;
    return {};
  }
  if (key == "profile-format") {
    if (value != "xz" && value != "z") return bad(key, "xz or z", value);
    o.z_only_profiles = value == "z";
    return {};
  }
  if (key == "z-pitch-um") return int_opt(0, 1000000, o.z_pitch_um);
  return io::outcome::failure(status::invalid_argument, "unknown key '" + key + "'");
}

io::outcome apply_config_text(const std::string& text, head_options& o) {
  std::size_t pos = 0;
  int line_no = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string raw = text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    const std::size_t hash = raw.find('#');
    const std::string line = trim(hash == std::string::npos ? raw : raw.substr(0, hash));
    if (line.empty()) continue;
    const std::size_t eq = line.find('=');
    if (eq == std::string::npos)
      return io::outcome::failure(status::invalid_argument, "line " + std::to_string(line_no) + ": expected 'key = value'");
    const io::outcome r = apply_option(trim(line.substr(0, eq)), trim(line.substr(eq + 1)), o);
    if (!r.ok()) return io::outcome::failure(r.code, "line " + std::to_string(line_no) + ": " + r.error);
  }
  return {};
}

const char* usage_text() noexcept {
  return "usage: ridgeline-head [--config FILE] [--KEY VALUE]...\n"
         "\n"
         "The ridgeline sensor head: frames from a source, stripe extraction and mapping per frame,\n"
         "one profile message per frame to every client; per scan the depth map, datum plane,\n"
         "segmentation and volumes, sent as a measurement and a scan-end message; health once a\n"
         "second; commands from any client (docs/protocol.md). Runs until SIGINT or SIGTERM.\n"
         "\n"
         "A configuration file holds 'key = value' lines (# comments) with the keys below; flags\n"
         "given after it override it.\n"
         "\n"
         "  --source S          sim (default) | v4l2:/dev/videoN | folder:DIR (frame_<n>.pgm, all of one\n"
         "                      depth and size: 8-bit, or 16-bit with the maxval's depth, e.g. 4095: 12)\n"
         "  --pixel-format F    V4L2 format: GREY (default, 8 bits) | Y10 | Y12 | Y16 | auto (the first of\n"
         "                      Y16, Y12, Y10, GREY the device takes)\n"
         "  --tcp HOST:PORT     listen for clients (PORT 0: an ephemeral port, see --ready-file)\n"
         "  --http HOST:PORT    serve the web page (live profile, last scan's map and results, health,\n"
         "                      settings; firmware/linux/README.md) (PORT 0: ephemeral; default off;\n"
         "                      refused when built with RIDGELINE_HEAD_WEB=OFF)\n"
         "  --serial DEVICE     stream on a serial port or pty slave too (both may be active)\n"
         "  --baud N            serial baud rate (default 115200)\n"
         "  --calib FILE        calibration JSON or blob (default for sim: the simulator's exact one)\n"
         "  --trigger T         free-run (default) | gpio:CHIP:LINE | encoder:CHIP:A:B\n"
         "  --period-us N       free-run period (default 10000; 100..10000000)\n"
         "  --encoder-divider N a profile every N encoder counts (default 1)\n"
         "  --encoder-um U      travel per encoder count, um (default 1)\n"
         "  --pitch-mm P        travel per profile with free-run / gpio (default 0.2; sim: --sim-pitch-mm)\n"
         "  --scan-frames N     frames per scan (default: the simulated scan's, or the folder's)\n"
         "  --sim-part P        straight (default) | curved | annular | dots\n"
         "  --sim-pitch-mm P    simulated travel per frame (default 0.2)\n"
         "  --sim-reflection R  the simulated part's reflection from the substrate, 0..1 of the\n"
         "                      stripe (default 0: off; see --material transparent)\n"
         "  --sim-seed S        noise seed (scan k uses S + k; default 1)\n"
         "  --sim-prerender B   render one scan at start and replay it (default off)\n"
         "  --sim-width-px N    the simulator's frame width (default 640)\n"
         "  --sim-height-px N   its rows; below 3/4 of the width, a window on the laser line (default 480)\n"
         "  --sim-bits N        the simulator's bit depth: 8 (default) | 10 | 12 | 16 (levels x 2^(N-8))\n"
         "  --cell-um D         depth-map cell across the scan, um (default 100)\n"
         "  --threshold-um T    segmentation threshold (default 50)\n"
         "  --min-area-mm2 A    smallest region (default 0.5)\n"
         "  --rim-cells N       volume rim margin (default 6)\n"
         "  --datum-ring-cells N  local datum ring beyond the rim (default 4; 0: the plane)\n"
         "  --material M        opaque|transparent: transparent parts default to --policy leading-edge\n"
         "                      and --reflection-side auto (default opaque)\n"
         "  --policy P          best|strongest|first|last|nearest|leading-edge: peak selection\n"
         "                      (default best; leading-edge with --material transparent)\n"
         "  --reflection-side S   none|after|before|auto: substrate reflection correction, auto from\n"
         "                      the calibration (default none; auto with --material transparent)\n"
         "  --centre E          cog|peak|two|robust: how each stripe region is centred (default cog)\n"
         "  --max-gap-um G      interpolate profiles across gaps up to G (default 1500)\n"
         "  --k auto|DN         extraction's gradient threshold K: auto (default) from each frame's\n"
         "                      noise and stripe contrast, or fixed (12: the paper's); a\n"
         "                      set_thresholds with another K than the reported one fixes it.\n"
         "                      Levels are in DN of the frames' depth: K given is taken as is,\n"
         "                      the defaults are the 8-bit ones x 2^(bits-8) (12-bit: K 192)\n"
         "  --exposure-us N     initial exposure (default 1000)\n"
         "  --health-ms N       health period (default 1000)\n"
         "  --max-clients N     TCP clients (default 4)\n"
         "  --queue-kb N        transmit queue per client and of the serial port, KiB (default 1024)\n"
         "  --frame-queue N     frames between the acquisition and the processing (default 64)\n"
         "  --rt-priority N     SCHED_FIFO priority 1..99 of the acquisition thread, so that it\n"
         "                      wakes on time under load, and from 2 of the processing at N - 1\n"
         "                      (default 0: the normal scheduler; refused by the system: said\n"
         "                      once, the head goes on without it)\n"
         "  --analysis-wait-frames N  a scan ending while the previous one is analysed waits while\n"
         "                      fewer than N frames are queued (default 0: it goes out unmeasured)\n"
         "  --serial-number N   reported by read_version (default 1)\n"
         "  --stopped B         start stopped, wait for a start command (default off)\n"
         "  --max-scans N       exit 0 after N scans (default 0: run until stopped)\n"
         "  --ready-file FILE   written with 'tcp_port=N' (and 'http_port=N') once the head is listening\n"
         "  --quiet B           no line per scan on stderr\n"
         "  --preview-dir DIR   a picture of each scan, DIR/scan_<id>.png: the height above the\n"
         "                      datum, regions outlined with their volumes (written on a thread\n"
         "                      of its own; a failure is reported, never fatal)\n"
         "  --profile-format F  xz (default): X and Z per point | z: Z only on uniform X samples,\n"
         "                      about half the bytes (docs/protocol.md 9a)\n"
         "  --z-pitch-um N      the Z-only samples' pitch, um (default 0: the sensor's lateral\n"
         "                      sampling at the datum, the stripe's X extent on a flat platform\n"
         "                      over the image lines)\n"
         "\n"
         "exit status: 0 after SIGINT/SIGTERM or --max-scans, 1 setup or device failure, 2 usage error.\n";
}

}  // namespace ridgeline::head
