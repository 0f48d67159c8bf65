// ridgeline-head's web page (--http, firmware/linux/src/web_server.*) end to end: the head runs as
// a child process on the simulator; a plain HTTP/1.1 client on loopback (raw sockets, so the
// server's own parsing is what is tested) and a wire-protocol client over TCP read it side by
// side. A setting posted over HTTP must be what the wire protocol then reports, a command over
// the wire must be what the page then shows, and bad requests get a 4xx with a sentence, never a
// crash. The page in a real browser: tests/firmware/web_page_test.py (chromium).
#include <doctest/doctest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <atomic>
#include <thread>

#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "web_store.hpp"

extern char** environ;

namespace ridgeline_test_head_web {

using namespace ridgeline;
using port::monotonic_now_ns;
constexpr std::int64_t ms = 1000000;

std::string work_dir(const std::string& name) {
  const std::string base = RIDGELINE_HEAD_TEST_WORK_DIR;
  ::mkdir(base.c_str(), 0777);
  const std::string d = base + "/" + name;
  REQUIRE(std::system(("rm -rf '" + d + "'").c_str()) == 0);
  ::mkdir(d.c_str(), 0777);
  return d;
}

/// A head on the simulator with --http 127.0.0.1:0 (and the extra flags); the ports from its
/// ready file. SIGTERM at the end must give exit 0.
struct web_head {
  pid_t pid = -1;
  std::uint16_t tcp_port = 0, http_port = 0;
  std::string err_path;
  web_head(const std::string& dir, const std::vector<std::string>& extra) {
    const std::string ready = dir + "/ready";
    err_path = dir + "/stderr.txt";
    std::vector<std::string> args = {RIDGELINE_HEAD_PATH, "--source", "sim", "--sim-prerender", "1", "--quiet", "1",
                                     "--ready-file", ready, "--http", "127.0.0.1:0"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    REQUIRE(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0);
    posix_spawn_file_actions_destroy(&fa);
    const std::int64_t end = monotonic_now_ns() + 30000 * ms;
    while (monotonic_now_ns() < end) {
      std::ifstream in(ready);
      std::string line;
      while (in && std::getline(in, line)) {
        if (line.rfind("tcp_port=", 0) == 0) tcp_port = static_cast<std::uint16_t>(std::atoi(line.c_str() + 9));
        if (line.rfind("http_port=", 0) == 0) http_port = static_cast<std::uint16_t>(std::atoi(line.c_str() + 10));
      }
      if (http_port != 0) return;
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        break;
      }
      ::usleep(20000);
    }
    FAIL("the head did not become ready with an http_port");
  }
  bool alive() {  // without reaping (WNOWAIT): stop() still gets the exit status
    siginfo_t info{};
    return pid > 0 && waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == 0;
  }
  int stop() {
    kill(pid, SIGTERM);
    const std::int64_t end = monotonic_now_ns() + 15000 * ms;
    int st = 0;
    while (monotonic_now_ns() < end) {
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      ::usleep(10000);
    }
    return -1;
  }
  ~web_head() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      int st = 0;
      waitpid(pid, &st, 0);
    }
  }
};

struct http_response {
  int status = 0;  ///< 0: no response (connection failed or closed without one)
  std::string content_type;
  std::string body;
};

/// Sends `raw` (a whole request) and reads the response until the server closes (Connection:
/// close) or timeout_ms pass.
http_response http_raw(std::uint16_t port, const std::string& raw, int timeout_ms = 5000) {
  http_response r;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return r;
  }
  std::size_t sent = 0;
  while (sent < raw.size()) {
    const ssize_t n = ::send(fd, raw.data() + sent, raw.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<std::size_t>(n);
  }
  std::string in;
  const std::int64_t end = monotonic_now_ns() + timeout_ms * ms;
  char buf[65536];
  while (monotonic_now_ns() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    in.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  const std::size_t head_end = in.find("\r\n\r\n");
  if (in.rfind("HTTP/1.1 ", 0) != 0 || head_end == std::string::npos) return r;
  r.status = std::atoi(in.c_str() + 9);
  const std::string head = in.substr(0, head_end);
  const std::size_t ct = head.find("Content-Type: ");
  if (ct != std::string::npos) r.content_type = head.substr(ct + 14, head.find("\r\n", ct) - ct - 14);
  r.body = in.substr(head_end + 4);
  return r;
}

http_response http(std::uint16_t port, const std::string& method, const std::string& path,
                   const std::string& body = "") {
  std::string req = method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  if (!body.empty() || method == "POST")
    req += "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  return http_raw(port, req + "\r\n" + body);
}

/// The number after "\"key\": " in a JSON text (the server writes one space after the colon);
/// NAN when absent or not a number.
double json_number(const std::string& json, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const std::size_t at = json.find(k);
  if (at == std::string::npos) return NAN;
  char* end = nullptr;
  const double v = std::strtod(json.c_str() + at + k.size(), &end);
  return end == json.c_str() + at + k.size() ? NAN : v;
}

/// A wire-protocol client: every verified frame, decoded by the protocol's own decoder.
struct wire_client {
  port::tcp_client c;
  std::unique_ptr<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>> dec =
      std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<proto::profile_header> profiles;
  std::vector<proto::reply_view> replies;
  std::vector<proto::region_measurement> last_regions;
  std::vector<proto::scan_end_message> scan_ends;
  std::vector<proto::profile_point> pts = std::vector<proto::profile_point>(8192);
  proto::measurement_result<64> meas;

  void connect(std::uint16_t port) { REQUIRE(c.connect("127.0.0.1", port, 5000 * ms).ok()); }
  void pump() {
    std::uint8_t buf[65536];
    std::size_t got = 0;
    while (c.read(buf, sizeof buf, 0, got) == status::ok && got > 0)
      dec->feed(buf, got, [&](const proto::frame_view& f) {
        if (f.type == proto::message_type::profile) {
          const result<proto::profile_header> h = proto::decode_profile(f, pts.data(), pts.size());
          REQUIRE(h.has_value());
          profiles.push_back(*h);
        } else if (f.type == proto::message_type::reply) {
          const result<proto::reply_view> r = proto::decode_reply(f);
          REQUIRE(r.has_value());
          replies.push_back(*r);
        } else if (f.type == proto::message_type::measurement) {
          REQUIRE(proto::decode_measurement(f, meas) == status::ok);
          last_regions.assign(meas.regions, meas.regions + meas.header.region_count);
        } else if (f.type == proto::message_type::scan_end) {
          const result<proto::scan_end_message> e = proto::decode_scan_end(f);
          REQUIRE(e.has_value());
          scan_ends.push_back(*e);
        }
      });
  }
  template <typename Done>
  bool pump_until(Done&& done, int timeout_ms) {
    const std::int64_t end = monotonic_now_ns() + timeout_ms * ms;
    while (monotonic_now_ns() < end) {
      pump();
      if (done()) return true;
      ::usleep(2000);
    }
    return false;
  }
  void send_command(const proto::command& cmd) {
    std::uint8_t f[128];
    const result<std::size_t> n = proto::encode_command(cmd, f, sizeof f);
    REQUIRE(n.has_value());
    REQUIRE(c.send_all(f, *n, 2000 * ms) == status::ok);
  }
};

/// A handler that answers every payload with a frame holding the payload reversed (so a reply
/// can be matched to its command), on the "head's" thread.
struct echo_handler final : head::command_handler {
  std::thread::id thread;
  bool wrong_thread = false;
  std::size_t handle(const std::uint8_t* payload, std::size_t bytes, std::uint8_t* reply, std::size_t capacity) override {
    if (std::this_thread::get_id() != thread) wrong_thread = true;
    std::uint8_t rev[64];
    for (std::size_t i = 0; i < bytes; ++i) rev[i] = payload[bytes - 1 - i];
    const result<std::size_t> n = proto::encode_frame(proto::message_type::reply, rev, bytes, reply, capacity);
    return n ? *n : 0;
  }
};

TEST_CASE("web store: snapshots are never torn, every command gets its own reply on the head's thread, skips are counted") {
  head::web_store store;
  constexpr std::size_t points = 640;
  store.open(points, 64 * 32, 4);
  echo_handler handler;
  std::atomic<bool> done{false};
  std::uint64_t published = 0;
  std::thread head_thread([&] {
    handler.thread = std::this_thread::get_id();
    std::vector<profile_point_um> pts(points);
    std::vector<std::int32_t> cells(64 * 32);
    head::head_counters c;
    for (std::uint32_t k = 0; !done.load(); ++k) {
      // Every point of profile k says k: a reader that sees two values saw a torn copy.
      for (std::size_t i = 0; i < points; ++i) pts[i] = {static_cast<std::int32_t>(k), static_cast<std::int32_t>(2 * k)};
      proto::profile_header h;
      h.sequence = k;
      c.frames = k + 1;
      store.publish_profile(h, pts.data(), points - (k % 7), c);
      ++published;
      if (k % 50 == 0) {
        std::fill(cells.begin(), cells.end(), static_cast<std::int32_t>(k));
        const depth_map m = *depth_map::create(cells.data(), 64, 32, 64, 100, 200, 0, 0);
        proto::region_measurement r;
        r.region_id = static_cast<std::uint16_t>(k);
        store.publish_scan(k, 32, true, true, -1.0, m, &r, 1);
      }
      store.serve(handler);
    }
    store.close();
  });
  head::web_profile p;
  head::web_scan sc;
  int torn = 0, bad_replies = 0, ok = 0;
  for (int round = 0; round < 300; ++round) {
    store.copy_profile(p);
    if (p.present) {
      CHECK(p.points.size() == points - (p.sequence % 7));
      for (const profile_point_um& q : p.points)
        if (q.x_um != static_cast<std::int32_t>(p.sequence) || q.z_um != 2 * q.x_um) ++torn;
    }
    store.copy_scan(sc, true);
    if (sc.present) {
      CHECK(sc.cells.size() == std::size_t{64} * 32);
      for (const std::int32_t v : sc.cells)
        if (v != static_cast<std::int32_t>(sc.scan_id)) ++torn;
      CHECK(sc.regions.size() == 1);
      if (!sc.regions.empty()) CHECK(sc.regions[0].region_id == static_cast<std::uint16_t>(sc.scan_id));
    }
    const std::uint8_t cmd[4] = {static_cast<std::uint8_t>(round), 1, 2, static_cast<std::uint8_t>(round >> 8)};
    std::uint8_t reply[128];
    std::size_t n = 0;
    REQUIRE(store.submit(cmd, sizeof cmd, reply, sizeof reply, n, 2000) == head::web_submit::ok);
    proto::frame_decoder<128> dec;
    bool matched = false;
    dec.feed(reply, n, [&](const proto::frame_view& f) {
      matched = f.payload_bytes == 4 && f.payload[0] == cmd[3] && f.payload[3] == cmd[0];
    });
    if (matched) ++ok; else ++bad_replies;
  }
  done.store(true);
  head_thread.join();
  CHECK(torn == 0);
  CHECK(bad_replies == 0);
  CHECK(ok == 300);
  CHECK_FALSE(handler.wrong_thread);
  const head::web_health hl = store.health();
  CHECK(hl.profiles_published + hl.profiles_skipped == published);
  CHECK(hl.web_commands == 300);
  CHECK(hl.web_commands_timed_out == 0);
  // After close() a submit returns at once, without the head.
  std::uint8_t reply[16];
  std::size_t n = 0;
  const std::uint8_t cmd[4] = {1, 0, 1, 0};
  CHECK(store.submit(cmd, sizeof cmd, reply, sizeof reply, n, 2000) == head::web_submit::closed);
}

TEST_CASE("web store: a command the head does not take in time is withdrawn, not run later") {
  head::web_store store;
  store.open(16, 16, 1);
  echo_handler handler;
  handler.thread = std::this_thread::get_id();
  const std::uint8_t cmd[4] = {9, 0, 1, 0};
  std::uint8_t reply[64];
  std::size_t n = 0;
  CHECK(store.submit(cmd, sizeof cmd, reply, sizeof reply, n, 50) == head::web_submit::timed_out);
  CHECK(n == 0);
  struct counting final : head::command_handler {
    int calls = 0;
    std::size_t handle(const std::uint8_t*, std::size_t, std::uint8_t*, std::size_t) override { return ++calls, 0; }
  } later;
  store.serve(later);
  CHECK(later.calls == 0);
  CHECK(store.health().web_commands_timed_out == 1);
}

#if RIDGELINE_HEAD_WEB

TEST_CASE("head --http: the page's data are the wire's; a setting posted to the page is what the wire reports, and the reverse") {
  const std::string dir = work_dir("web_commands");
  web_head h(dir, {"--tcp", "127.0.0.1:0", "--period-us", "4000", "--exposure-us", "1000"});
  wire_client w;
  w.connect(h.tcp_port);
  // A measured scan on the wire (a scan whose analysis found the one before still running goes
  // out unmeasured: on a loaded machine that can be several).
  auto measured = [&] {
    for (const proto::scan_end_message& x : w.scan_ends)
      if ((x.flags & proto::scan_end_flags::measured) != 0 && !w.last_regions.empty()) return true;
    return false;
  };
  REQUIRE(w.pump_until(measured, 30000));
  proto::scan_end_message e{};
  for (const proto::scan_end_message& x : w.scan_ends)
    if ((x.flags & proto::scan_end_flags::measured) != 0) e = x;
  const std::vector<proto::region_measurement> regions = w.last_regions;
  REQUIRE(!regions.empty());
  // The page's last scan may already be a later one; with a replayed scan every scan measures the
  // same, but its id must be at least the wire's.
  const http_response s = http(h.http_port, "GET", "/api/scan");
  REQUIRE(s.status == 200);
  CHECK(json_number(s.body, "scan_id") >= e.scan_id);
  CHECK(json_number(s.body, "width_cells") == e.map_width_cells);
  CHECK(json_number(s.body, "height_cells") == e.map_height_cells);
  CHECK(json_number(s.body, "volume_mm3") == doctest::Approx(static_cast<double>(regions[0].volume_um3) / 1e9).epsilon(1e-3));
  CHECK(json_number(s.body, "area_mm2") == doctest::Approx(static_cast<double>(regions[0].area_um2) / 1e6).epsilon(1e-3));
  CHECK(json_number(s.body, "max_height_mm") == doctest::Approx(regions[0].max_height_um / 1000.0).epsilon(1e-3));
  CHECK(json_number(s.body, "z_max_mm") >= json_number(s.body, "max_height_mm"));
  const http_response m = http(h.http_port, "GET", "/api/scan/map");
  REQUIRE(m.status == 200);
  CHECK(m.content_type == "application/octet-stream");
  CHECK(m.body.size() == std::size_t{4} * e.map_width_cells * e.map_height_cells);
  // The profile: as many points as the wire's profiles have, and valid ones among them.
  const http_response p = http(h.http_port, "GET", "/api/profile");
  REQUIRE(p.status == 200);
  CHECK(json_number(p.body, "points") == w.profiles.back().point_count);
  CHECK(json_number(p.body, "sequence") >= w.profiles.front().sequence);
  CHECK(p.body.find("\"z_mm\": [") != std::string::npos);
  // The pages, built into the firmware.
  const http_response index = http(h.http_port, "GET", "/");
  REQUIRE(index.status == 200);
  CHECK(index.content_type.rfind("text/html", 0) == 0);
  CHECK(index.body.find("/app.js") != std::string::npos);
  CHECK(http(h.http_port, "GET", "/app.js").content_type.rfind("text/javascript", 0) == 0);
  CHECK(http(h.http_port, "GET", "/style.css").content_type.rfind("text/css", 0) == 0);
  const http_response health = http(h.http_port, "GET", "/api/health");
  CHECK(json_number(health.body, "frames_captured") > 0);
  CHECK(json_number(health.body, "profiles_sent") > 0);

  // The settings: exposure, stop and start over HTTP, a threshold over the wire and HTTP.
  // Exposure over HTTP: the reply's settings, then every later profile on the wire.
  const http_response r = http(h.http_port, "POST", "/api/command", R"({"command": "set_exposure", "exposure_us": 2345})");
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "application/json");
  CHECK(json_number(r.body, "exposure_us") == 2345);
  // The profiles queued before the command (the wire was not read during the requests) still
  // say 1000; from the first 2345 on, all do.
  auto first_new = [&] {
    for (std::size_t i = 0; i < w.profiles.size(); ++i)
      if (w.profiles[i].exposure_us == 2345) return i;
    return w.profiles.size();
  };
  REQUIRE(w.pump_until([&] { return first_new() + 20 <= w.profiles.size(); }, 10000));
  const std::size_t first = first_new();
  for (std::size_t i = 0; i < first; ++i) CHECK(w.profiles[i].exposure_us == 1000);
  for (std::size_t i = first; i < w.profiles.size(); ++i) CHECK(w.profiles[i].exposure_us == 2345);
  CHECK(json_number(http(h.http_port, "GET", "/api/settings").body, "exposure_us") == 2345);

  // Stop over HTTP: the wire's profiles stop (after the ones already queued), start resumes them.
  REQUIRE(http(h.http_port, "POST", "/api/command", R"({"command": "stop"})").status == 200);
  CHECK(http(h.http_port, "GET", "/api/settings").body.find("\"running\": false") != std::string::npos);
  w.pump_until([] { return false; }, 200);
  const std::size_t stopped_at = w.profiles.size();
  w.pump_until([] { return false; }, 400);
  CHECK(w.profiles.size() == stopped_at);
  REQUIRE(http(h.http_port, "POST", "/api/command", R"({"command": "start"})").status == 200);
  REQUIRE(w.pump_until([&] { return w.profiles.size() >= stopped_at + 5; }, 10000));

  // A threshold over the wire: the page's settings show it.
  proto::command cmd;
  cmd.command_id = 77;
  cmd.code = proto::command_code::set_thresholds;
  cmd.thresholds.gradient_threshold_dn = 20;
  w.send_command(cmd);
  REQUIRE(w.pump_until([&] { return !w.replies.empty(); }, 5000));
  CHECK(w.replies.back().code == proto::reply_code::ok);
  CHECK(json_number(http(h.http_port, "GET", "/api/settings").body, "gradient_threshold_dn") == 20);
  // And one over HTTP (one field: the others keep the head's values) shows on the page and counts
  // as a command in the head's health, like the wire's.
  const http_response t = http(h.http_port, "POST", "/api/command", R"({"command": "set_thresholds", "gradient_threshold_dn": 30})");
  REQUIRE(t.status == 200);
  CHECK(json_number(t.body, "gradient_threshold_dn") == 30);
  CHECK(json_number(t.body, "max_region_width_px") == 20);
  const http_response v = http(h.http_port, "POST", "/api/command", R"({"command": "read_version"})");
  REQUIRE(v.status == 200);
  CHECK(v.body.find("\"firmware\": \"0.1.0\"") != std::string::npos);
  REQUIRE(w.pump_until([&] { return json_number(http(h.http_port, "GET", "/api/health").body, "commands") >= 6; }, 3000));
  CHECK(h.stop() == 0);
}

TEST_CASE("head --http: bad requests get a 4xx with a sentence and change nothing, the head keeps running") {
  const std::string dir = work_dir("web_bad");
  web_head h(dir, {"--period-us", "5000", "--exposure-us", "1000"});
  struct probe {
    const char* what;
    std::string method, path, body;
    int want;
  };
  const std::vector<probe> probes = {
      {"unknown path", "GET", "/nope", "", 404},
      {"unknown endpoint", "GET", "/api/nope", "", 404},
      {"GET on the command", "GET", "/api/command", "", 405},
      {"POST on a read endpoint", "POST", "/api/profile", "{}", 405},
      {"DELETE on a page", "DELETE", "/index.html", "", 405},
      {"not JSON", "POST", "/api/command", "{\"command\": ", 400},
      {"not an object", "POST", "/api/command", "[1, 2]", 400},
      {"no command", "POST", "/api/command", "{}", 400},
      {"command not a string", "POST", "/api/command", "{\"command\": 3}", 400},
      {"unknown command", "POST", "/api/command", "{\"command\": \"reboot\"}", 400},
      {"unknown field", "POST", "/api/command", "{\"command\": \"stop\", \"now\": true}", 400},
      {"exposure missing", "POST", "/api/command", "{\"command\": \"set_exposure\"}", 400},
      {"exposure negative", "POST", "/api/command", "{\"command\": \"set_exposure\", \"exposure_us\": -1}", 400},
      {"exposure not whole", "POST", "/api/command", "{\"command\": \"set_exposure\", \"exposure_us\": 1.5}", 400},
      {"exposure beyond u32", "POST", "/api/command", "{\"command\": \"set_exposure\", \"exposure_us\": 1e12}", 400},
      {"exposure a string", "POST", "/api/command", "{\"command\": \"set_exposure\", \"exposure_us\": \"9\"}", 400},
      {"exposure below the head's range", "POST", "/api/command", "{\"command\": \"set_exposure\", \"exposure_us\": 5}", 422},
      {"exposure above the head's range", "POST", "/api/command", "{\"command\": \"set_exposure\", \"exposure_us\": 2000000}", 422},
      {"threshold 0", "POST", "/api/command", "{\"command\": \"set_thresholds\", \"gradient_threshold_dn\": 0}", 422},
      {"threshold above 8-bit full scale", "POST", "/api/command", "{\"command\": \"set_thresholds\", \"gradient_threshold_dn\": 300}", 422},
      {"thresholds without a value", "POST", "/api/command", "{\"command\": \"set_thresholds\"}", 400},
      {"body too large", "POST", "/api/command", "{\"command\": \"stop\", \"pad\": \"" + std::string(5000, 'x') + "\"}", 413},
  };
  for (const probe& p : probes) {
    INFO(p.what);
    const http_response r = http(h.http_port, p.method, p.path, p.body);
    CHECK(r.status == p.want);
    CHECK(r.body.find("\"error\": \"") != std::string::npos);
    REQUIRE(h.alive());
  }
  // Not HTTP at all, and a request cut off mid-header: the server answers 400 or closes; the
  // head lives on.
  const http_response junk = http_raw(h.http_port, std::string("\x00\x01\x02 garbage\r\n\r\n", 16), 500);
  CHECK((junk.status == 0 || (junk.status >= 400 && junk.status < 500)));
  (void)http_raw(h.http_port, "GET /api/hea", 300);
  REQUIRE(h.alive());
  // Nothing changed: the settings are the start's, the head still runs and measures.
  const std::string settings = http(h.http_port, "GET", "/api/settings").body;
  CHECK(json_number(settings, "exposure_us") == 1000);
  CHECK(json_number(settings, "gradient_threshold_dn") == 12);
  CHECK(settings.find("\"running\": true") != std::string::npos);
  // (The per-scan analysis still holds the head's loop for up to a few hundred ms: wait a while.)
  const double before = json_number(http(h.http_port, "GET", "/api/health").body, "frames_captured");
  const std::int64_t end = monotonic_now_ns() + 5000 * ms;
  while (monotonic_now_ns() < end &&
         json_number(http(h.http_port, "GET", "/api/health").body, "frames_captured") <= before)
    ::usleep(20000);
  CHECK(json_number(http(h.http_port, "GET", "/api/health").body, "frames_captured") > before);
  // The refusals by the head count as refused commands, like the wire's (4 probes got 422).
  CHECK(json_number(http(h.http_port, "GET", "/api/health").body, "commands_refused") == 4);
  CHECK(h.stop() == 0);
}

#else

TEST_CASE("head built without the web page: --http is a usage error with a sentence saying so") {
  const std::string dir = work_dir("web_off");
  const std::string err = dir + "/stderr.txt";
  const std::string cmd = std::string(RIDGELINE_HEAD_PATH) + " --source sim --http 127.0.0.1:0 2> " + err;
  const int rc = std::system(cmd.c_str());
  CHECK(WEXITSTATUS(rc) == 2);
  std::ifstream in(err);
  std::ostringstream s;
  s << in.rdbuf();
  CHECK(s.str().find("built without the web page") != std::string::npos);
}

#endif

}  // namespace ridgeline_test_head_web
