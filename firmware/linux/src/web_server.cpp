// ridgeline-head: the web page's server on libmicrohttpd (web_server.hpp).
#include "web_server.hpp"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#define RIDGELINE_IO_JSON_READER_NO_CAMERA
#include "json_reader.hpp"  // io/src: the strict JSON reader of the calibration files
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "web_assets.hpp"   // generated from firmware/linux/web (cmake/embed_web.cmake)

namespace ridgeline::head {

bool web_page_built() noexcept { return true; }

namespace {

constexpr std::size_t max_body_bytes = 4096;
constexpr int command_timeout_ms = 2000;

/// One request's state across libmicrohttpd's calls (the body arrives in pieces).
struct request {
  std::string body;
  bool too_large = false;
};

struct reply {
  unsigned status = MHD_HTTP_OK;
  std::string content_type = "application/json";
  std::string body;
};

reply error_reply(unsigned status, const std::string& sentence) {
  reply r;
  r.status = status;
  io::json_writer w;
  w.begin_object(true).field("error", sentence).end_object();
  r.body = w.str();
  return r;
}

reply json_reply(const io::json_writer& w) {
  reply r;
  r.body = w.str();
  return r;
}

double mm(std::int64_t um) { return static_cast<double>(um) / 1000.0; }

void write_settings(io::json_writer& w, const web_settings& s) {
  w.begin_object(true);
  w.field("running", s.settings.running);
  w.field("exposure_us", s.settings.exposure_us);
  w.key("thresholds").begin_object(true);
  w.field("gradient_threshold_dn", s.settings.thresholds.gradient_threshold_dn);
  w.field("saturation_level_dn", s.settings.thresholds.saturation_level_dn);
  w.field("min_relative_intensity_permille", s.settings.thresholds.min_relative_intensity_permille);
  w.field("max_region_width_px", s.settings.thresholds.max_region_width_px);
  w.end_object();
  w.key("trigger").begin_object(true);
  const char* mode = s.settings.trigger.mode == proto::trigger_mode::free_run  ? "free-run"
                     : s.settings.trigger.mode == proto::trigger_mode::encoder ? "encoder"
                                                                               : "external";
  w.field("mode", mode);
  w.field("free_run_period_us", s.settings.trigger.free_run_period_us);
  w.field("encoder_divider_counts", s.settings.trigger.encoder_divider_counts);
  w.end_object();
  w.key("limits").begin_object(true);
  w.field("min_exposure_us", s.limits.min_exposure_us);
  w.field("max_exposure_us", s.limits.max_exposure_us);
  w.field("max_level_dn", s.limits.max_level_dn);
  w.end_object();
  w.end_object();
}

reply get_profile(web_store& store) {
  web_profile p;
  store.copy_profile(p);
  io::json_writer w;
  w.begin_object(true);
  if (!p.present) {
    w.key("sequence").null();
    w.field("points", 0);
    w.end_object();
    return json_reply(w);
  }
  w.field("sequence", p.sequence);
  w.field("timestamp_ns", static_cast<unsigned long long>(p.timestamp_ns));
  w.field("exposure_us", p.exposure_us);
  w.field("points", p.points.size());
  w.key("x_mm").begin_array(true);
  for (const profile_point_um& q : p.points) w.fixed(mm(q.x_um), 3);
  w.end_array();
  w.key("z_mm").begin_array(true);
  for (const profile_point_um& q : p.points) {
    if (q.z_um == depth_invalid_um)
      w.null();
    else
      w.fixed(mm(q.z_um), 3);
  }
  w.end_array();
  w.end_object();
  return json_reply(w);
}

void write_region(io::json_writer& w, const proto::region_measurement& m) {
  auto opt = [&](const char* key, std::uint16_t bit, double v, int decimals) {
    w.key(key);
    if (m.has(bit))
      w.fixed(v, decimals);
    else
      w.null();  // not measured: never a measured 0
  };
  w.begin_object(true);
  w.field("id", m.region_id);
  w.field("valid", m.has(proto::region_flags::valid));
  w.field("points", m.point_count);
  opt("volume_mm3", proto::region_flags::volume_present, static_cast<double>(m.volume_um3) / 1e9, 4);
  opt("area_mm2", proto::region_flags::area_present, static_cast<double>(m.area_um2) / 1e6, 3);
  opt("min_height_mm", proto::region_flags::min_height_present, mm(m.min_height_um), 3);
  opt("max_height_mm", proto::region_flags::max_height_present, mm(m.max_height_um), 3);
  opt("mean_height_mm", proto::region_flags::mean_height_present, mm(m.mean_height_um), 3);
  opt("centroid_x_mm", proto::region_flags::centroid_x_present, mm(m.centroid_x_um), 3);
  opt("centroid_y_mm", proto::region_flags::centroid_y_present, mm(m.centroid_y_um), 3);
  w.end_object();
}

reply get_scan(web_store& store) {
  web_scan s;
  store.copy_scan(s, true);
  io::json_writer w;
  w.begin_object(true);
  if (!s.present) {
    w.key("scan_id").null();
    w.end_object();
    return json_reply(w);
  }
  std::int32_t lo = std::numeric_limits<std::int32_t>::max(), hi = std::numeric_limits<std::int32_t>::min();
  std::size_t valid = 0;
  for (const std::int32_t c : s.cells) {
    if (c == depth_invalid_um) continue;
    lo = std::min(lo, c);
    hi = std::max(hi, c);
    ++valid;
  }
  w.field("scan_id", s.scan_id);
  w.field("frames", s.frame_count);
  w.field("levelled", s.levelled);
  w.field("heights", s.levelled ? "above the datum plane" : "the map as built");
  w.field("measured", s.measured);
  w.field("width_cells", s.width_cells);
  w.field("height_cells", s.height_cells);
  w.field_fixed("dx_mm", mm(s.dx_um), 3);
  w.field_fixed("dy_mm", mm(s.dy_um), 3);
  w.field_fixed("x0_mm", mm(s.x0_um), 3);
  w.field_fixed("y0_mm", mm(s.y0_um), 3);
  w.field("valid_cells", valid);
  w.key("z_min_mm");
  if (valid > 0) w.fixed(mm(lo), 3); else w.null();
  w.key("z_max_mm");
  if (valid > 0) w.fixed(mm(hi), 3); else w.null();
  w.key("true_volume_mm3");
  if (s.true_volume_mm3 >= 0.0) w.fixed(s.true_volume_mm3, 4); else w.null();
  double total = 0.0;
  for (const proto::region_measurement& m : s.regions)
    if (m.has(proto::region_flags::volume_present)) total += static_cast<double>(m.volume_um3) / 1e9;
  w.field_fixed("volume_mm3", total, 4);
  w.key("regions").begin_array(true);
  for (const proto::region_measurement& m : s.regions) write_region(w, m);
  w.end_array();
  w.end_object();
  return json_reply(w);
}

reply get_scan_map(web_store& store) {
  web_scan s;
  store.copy_scan(s, true);
  if (!s.present) return error_reply(MHD_HTTP_NOT_FOUND, "no scan has completed yet");
  reply r;
  r.content_type = "application/octet-stream";
  r.body.resize(s.cells.size() * 4);
  for (std::size_t i = 0; i < s.cells.size(); ++i) {
    const std::uint32_t v = static_cast<std::uint32_t>(s.cells[i]);
    for (int b = 0; b < 4; ++b) r.body[i * 4 + static_cast<std::size_t>(b)] = static_cast<char>((v >> (8 * b)) & 0xFFu);
  }
  return r;
}

reply get_health(web_store& store) {
  const web_health h = store.health();
  const head_counters& c = h.counters;
  io::json_writer w;
  w.begin_object(true);
  w.key("uptime_ms");
  if (h.health_present) w.value(static_cast<unsigned long long>(h.last_health.uptime_ms)); else w.null();
  w.field("frames_captured", static_cast<unsigned long long>(c.frames));
  w.field("frames_dropped", static_cast<unsigned long long>(c.frames_dropped));
  w.field("frames_unreadable", static_cast<unsigned long long>(c.frames_unreadable));
  w.field("frames_queued", static_cast<unsigned long long>(c.frames_queued));
  w.field("frames_queue_full", static_cast<unsigned long long>(c.frames_queue_full));
  w.field("frames_processed", static_cast<unsigned long long>(c.frames_processed));
  w.field("frames_failed", static_cast<unsigned long long>(c.frames_failed));
  w.field("frames_unsent", static_cast<unsigned long long>(c.frames_unsent));
  w.field("frames_lost_in_analysis", static_cast<unsigned long long>(c.frames_lost_in_analysis));
  w.field("frames_skipped", static_cast<unsigned long long>(c.frames_skipped));
  w.field("edge_timeouts", static_cast<unsigned long long>(c.edge_timeouts));
  w.field("ticks_skipped", static_cast<unsigned long long>(c.ticks_skipped));
  w.field("profiles_sent", static_cast<unsigned long long>(c.profiles_sent));
  w.field("profile_bytes", static_cast<unsigned long long>(c.profile_bytes));
  w.field("scans_completed", static_cast<unsigned long long>(c.scans_completed));
  w.field("scans_measured", static_cast<unsigned long long>(c.scans_measured));
  w.field("scans_unmeasured", static_cast<unsigned long long>(c.scans_unmeasured));
  w.field("scans_analysis_busy", static_cast<unsigned long long>(c.scans_analysis_busy));
  w.field("commands", static_cast<unsigned long long>(c.commands));
  w.field("commands_refused", static_cast<unsigned long long>(c.commands_refused));
  w.field("health_sent", static_cast<unsigned long long>(c.health_sent));
  w.field("frames_rejected", h.last_health.frames_rejected);
  w.field("queue_depth_frames", h.last_health.queue_depth_frames);
  w.field("queue_capacity_frames", h.last_health.queue_capacity_frames);
  w.field("frame_queue_depth", h.last_health.frame_queue_depth);
  w.field("frame_queue_capacity", h.last_health.frame_queue_capacity);
  w.field("analyses_in_flight", static_cast<unsigned>(h.last_health.analyses_in_flight));
  w.field_fixed("chain_ms_per_frame", c.frames > 0 ? static_cast<double>(c.chain_ns) / 1e6 / static_cast<double>(c.frames) : 0.0, 4);
  w.field_fixed("finish_ms_per_scan", c.scans_completed > 0 ? static_cast<double>(c.finish_ns) / 1e6 / static_cast<double>(c.scans_completed) : 0.0, 2);
  w.field("web_profiles_published", static_cast<unsigned long long>(h.profiles_published));
  w.field("web_profiles_skipped", static_cast<unsigned long long>(h.profiles_skipped));
  w.field("web_commands", static_cast<unsigned long long>(h.web_commands));
  w.field("web_commands_timed_out", static_cast<unsigned long long>(h.web_commands_timed_out));
  w.end_object();
  return json_reply(w);
}

reply get_settings(web_store& store) {
  io::json_writer w;
  write_settings(w, store.settings());
  return json_reply(w);
}

/// An integer member of `o` in [lo, hi]: false with `error` set when absent (and required), not
/// a whole number or out of range.
bool integer_field(const io::detail::json_value& o, const char* key, double lo, double hi, bool required,
                   std::uint32_t& out, std::string& error) {
  const io::detail::json_value* v = o.find(key);
  if (v == nullptr) {
    if (required) error = std::string("'") + key + "' is missing";
    return !required;
  }
  if (v->kind != io::detail::json_value::number_v || std::floor(v->number) != v->number || v->number < lo ||
      v->number > hi) {
    error = std::string("'") + key + "' must be a whole number in " + std::to_string(static_cast<long long>(lo)) +
            ".." + std::to_string(static_cast<long long>(hi));
    return false;
  }
  out = static_cast<std::uint32_t>(v->number);
  return true;
}

}  // namespace

struct web_server::impl {
  web_store* store = nullptr;
  MHD_Daemon* daemon = nullptr;
  std::uint16_t next_command_id = 1;  // only the HTTP thread uses it

  reply post_command(const std::string& body);
  reply route(const char* url, const char* method, const std::string& body);
};

reply web_server::impl::post_command(const std::string& body) {
  io::detail::json_value doc;
  io::detail::json_parser parser(body);
  if (!parser.parse(doc)) return error_reply(MHD_HTTP_BAD_REQUEST, "the body is not JSON: " + parser.error());
  if (doc.kind != io::detail::json_value::object_v)
    return error_reply(MHD_HTTP_BAD_REQUEST, "the body must be a JSON object with a \"command\"");
  const io::detail::json_value* name = doc.find("command");
  if (name == nullptr || name->kind != io::detail::json_value::string_v)
    return error_reply(MHD_HTTP_BAD_REQUEST, "\"command\" (a string) is missing");
  proto::command cmd;
  cmd.command_id = next_command_id++;
  std::vector<const char*> allowed = {"command"};
  std::string error;
  if (name->text == "start") {
    cmd.code = proto::command_code::start;
  } else if (name->text == "stop") {
    cmd.code = proto::command_code::stop;
  } else if (name->text == "read_version") {
    cmd.code = proto::command_code::read_version;
  } else if (name->text == "set_exposure") {
    cmd.code = proto::command_code::set_exposure;
    allowed.push_back("exposure_us");
    if (!integer_field(doc, "exposure_us", 0, 4294967295.0, true, cmd.exposure_us, error))
      return error_reply(MHD_HTTP_BAD_REQUEST, error);
  } else if (name->text == "set_thresholds") {
    cmd.code = proto::command_code::set_thresholds;
    // The fields not given keep the head's current values.
    proto::extraction_thresholds& t = cmd.thresholds;
    t = store->settings().settings.thresholds;
    const char* keys[] = {"gradient_threshold_dn", "saturation_level_dn", "min_relative_intensity_permille",
                          "max_region_width_px"};
    std::uint16_t* fields[] = {&t.gradient_threshold_dn, &t.saturation_level_dn, &t.min_relative_intensity_permille,
                               &t.max_region_width_px};
    bool any = false;
    for (int k = 0; k < 4; ++k) {
      allowed.push_back(keys[k]);
      std::uint32_t v = *fields[k];
      if (!integer_field(doc, keys[k], 0, 65535, false, v, error)) return error_reply(MHD_HTTP_BAD_REQUEST, error);
      any = any || doc.find(keys[k]) != nullptr;
      *fields[k] = static_cast<std::uint16_t>(v);
    }
    if (!any) return error_reply(MHD_HTTP_BAD_REQUEST, "set_thresholds needs at least one of its four thresholds");
  } else {
    return error_reply(MHD_HTTP_BAD_REQUEST, "unknown command '" + name->text +
                                                 "' (start, stop, set_exposure, set_thresholds, read_version)");
  }
  for (const auto& m : doc.members)
    if (std::find_if(allowed.begin(), allowed.end(), [&](const char* a) { return m.first == a; }) == allowed.end())
      return error_reply(MHD_HTTP_BAD_REQUEST, "unknown field '" + m.first + "' for " + name->text);

  // The command as a client puts it on the wire, then its payload as a link's decoder hands it on.
  std::uint8_t frame[128];
  const result<std::size_t> n = proto::encode_command(cmd, frame, sizeof frame);
  if (!n) return error_reply(MHD_HTTP_INTERNAL_SERVER_ERROR, "the command could not be encoded");
  proto::frame_decoder<128> dec;
  std::uint8_t payload[64];
  std::size_t payload_bytes = 0;
  dec.feed(frame, *n, [&](const proto::frame_view& f) {
    payload_bytes = std::min(f.payload_bytes, sizeof payload);
    std::memcpy(payload, f.payload, payload_bytes);
  });
  std::uint8_t reply_frame[512];
  std::size_t reply_bytes = 0;
  const web_submit sub = store->submit(payload, payload_bytes, reply_frame, sizeof reply_frame, reply_bytes, command_timeout_ms);
  if (sub == web_submit::closed) return error_reply(MHD_HTTP_SERVICE_UNAVAILABLE, "the head is shutting down");
  if (sub == web_submit::timed_out)
    return error_reply(MHD_HTTP_SERVICE_UNAVAILABLE, "the head did not take the command within 2 s; nothing changed");
  // The reply frame, decoded as a client would.
  proto::reply_view rv;
  bool have = false;
  proto::frame_decoder<512> rdec;
  std::uint8_t data[64];
  rdec.feed(reply_frame, reply_bytes, [&](const proto::frame_view& f) {
    const result<proto::reply_view> r = proto::decode_reply(f);
    if (!r) return;
    rv = *r;
    rv.data_bytes = std::min(rv.data_bytes, sizeof data);
    std::memcpy(data, rv.data, rv.data_bytes);
    rv.data = data;
    have = true;
  });
  if (!have) return error_reply(MHD_HTTP_INTERNAL_SERVER_ERROR, "the head sent no reply it could encode");
  io::json_writer w;
  w.begin_object(true);
  w.field("command", name->text);
  w.field("reply", proto::to_string(rv.code));
  w.field("reply_code", static_cast<unsigned>(rv.code));
  if (rv.code == proto::reply_code::ok && cmd.code == proto::command_code::read_version) {
    const result<proto::version_info> v = proto::decode_version_info(rv);
    if (v) {
      w.key("version").begin_object(true);
      w.field("protocol", v->protocol_version);
      w.field("firmware", std::to_string(v->firmware_major) + "." + std::to_string(v->firmware_minor) + "." +
                              std::to_string(v->firmware_patch));
      w.field("serial_number", v->serial_number);
      w.end_object();
    }
  }
  w.key("settings");
  write_settings(w, store->settings());
  w.end_object();
  reply r = json_reply(w);
  switch (rv.code) {
    case proto::reply_code::ok: break;
    case proto::reply_code::out_of_range: r.status = 422u; break;
    case proto::reply_code::busy:
    case proto::reply_code::not_available: r.status = MHD_HTTP_CONFLICT; break;
    default: r.status = MHD_HTTP_BAD_REQUEST; break;
  }
  if (rv.code != proto::reply_code::ok) {
    // The refusal with the error sentence the other 4xx carry, and the unchanged settings.
    io::json_writer e;
    e.begin_object(true);
    e.field("error", std::string("the head refused ") + name->text + ": " + proto::to_string(rv.code));
    e.field("reply", proto::to_string(rv.code));
    e.field("reply_code", static_cast<unsigned>(rv.code));
    e.key("settings");
    write_settings(e, store->settings());
    e.end_object();
    r.body = e.str();
  }
  return r;
}

reply web_server::impl::route(const char* url, const char* method, const std::string& body) {
  const std::string path = url;
  const bool get = std::strcmp(method, "GET") == 0 || std::strcmp(method, "HEAD") == 0;
  const bool post = std::strcmp(method, "POST") == 0;
  if (path == "/api/command") {
    if (!post) return error_reply(MHD_HTTP_METHOD_NOT_ALLOWED, "/api/command takes POST with a JSON body");
    return post_command(body);
  }
  if (path.rfind("/api/", 0) == 0) {
    if (!get) return error_reply(MHD_HTTP_METHOD_NOT_ALLOWED, path + " takes GET");
    if (path == "/api/profile") return get_profile(*store);
    if (path == "/api/scan") return get_scan(*store);
    if (path == "/api/scan/map") return get_scan_map(*store);
    if (path == "/api/health") return get_health(*store);
    if (path == "/api/settings") return get_settings(*store);
    return error_reply(MHD_HTTP_NOT_FOUND, "no endpoint " + path +
                                               " (/api/profile, /api/scan, /api/scan/map, /api/health, /api/settings, "
                                               "/api/command)");
  }
  const std::string file = path == "/" ? "/index.html" : path;
  for (const web_assets::asset& a : web_assets::all) {
    if (file != a.path) continue;
    if (!get) return error_reply(MHD_HTTP_METHOD_NOT_ALLOWED, path + " takes GET");
    reply r;
    r.content_type = a.content_type;
    r.body.assign(reinterpret_cast<const char*>(a.data), a.size);
    return r;
  }
  return error_reply(MHD_HTTP_NOT_FOUND, "no page " + path);
}

namespace {

MHD_Result on_request(void* cls, MHD_Connection* connection, const char* url, const char* method,
                      const char* /*version*/, const char* upload_data, std::size_t* upload_data_size,
                      void** con_cls) {
  web_server::impl& s = *static_cast<web_server::impl*>(cls);
  if (*con_cls == nullptr) {
    *con_cls = new request;  // the first call: headers only
    return MHD_YES;
  }
  request& rq = *static_cast<request*>(*con_cls);
  if (*upload_data_size > 0) {
    if (rq.body.size() + *upload_data_size > max_body_bytes)
      rq.too_large = true;
    else
      rq.body.append(upload_data, *upload_data_size);
    *upload_data_size = 0;
    return MHD_YES;
  }
  const reply r = rq.too_large ? error_reply(413u,
                                             "the body is larger than " + std::to_string(max_body_bytes) + " bytes")
                               : s.route(url, method, rq.body);
  MHD_Response* resp = MHD_create_response_from_buffer(r.body.size(), const_cast<char*>(r.body.data()),
                                                       MHD_RESPMEM_MUST_COPY);
  if (resp == nullptr) return MHD_NO;
  MHD_add_response_header(resp, "Content-Type", r.content_type.c_str());
  MHD_add_response_header(resp, "Cache-Control", "no-store");
  const MHD_Result q = MHD_queue_response(connection, r.status, resp);
  MHD_destroy_response(resp);
  return q;
}

void on_completed(void* /*cls*/, MHD_Connection* /*connection*/, void** con_cls, MHD_RequestTerminationCode /*toe*/) {
  delete static_cast<request*>(*con_cls);
  *con_cls = nullptr;
}

}  // namespace

web_server::web_server() = default;
web_server::~web_server() { close(); }

io::outcome web_server::open(const std::string& host_port, web_store& store) {
  close();
  const std::size_t c = host_port.rfind(':');
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  char* end = nullptr;
  const unsigned long port = c == std::string::npos ? 70000 : std::strtoul(host_port.c_str() + c + 1, &end, 10);
  if (c == std::string::npos || port > 65535 || end == host_port.c_str() + c + 1 || *end != '\0' ||
      inet_pton(AF_INET, host_port.substr(0, c).c_str(), &addr.sin_addr) != 1)
    return io::outcome::failure(status::invalid_argument, "--http " + host_port + ": expected A.B.C.D:PORT");
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  impl_ = std::make_unique<impl>();
  impl_->store = &store;
  impl_->daemon = MHD_start_daemon(
      MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_AUTO, 0, nullptr, nullptr, &on_request, impl_.get(),
      MHD_OPTION_SOCK_ADDR, reinterpret_cast<const sockaddr*>(&addr), MHD_OPTION_CONNECTION_LIMIT, 16u,
      MHD_OPTION_CONNECTION_TIMEOUT, 10u, MHD_OPTION_NOTIFY_COMPLETED, &on_completed, nullptr, MHD_OPTION_END);
  if (impl_->daemon == nullptr) {
    impl_.reset();
    return io::outcome::failure(status::io_error, "--http " + host_port + ": cannot listen (address in use or not local?)");
  }
  const MHD_DaemonInfo* info = MHD_get_daemon_info(impl_->daemon, MHD_DAEMON_INFO_BIND_PORT);
  port_ = info != nullptr ? info->port : static_cast<std::uint16_t>(port);
  return {};
}

void web_server::close() noexcept {
  if (impl_ && impl_->daemon != nullptr) MHD_stop_daemon(impl_->daemon);
  impl_.reset();
  port_ = 0;
}

}  // namespace ridgeline::head
