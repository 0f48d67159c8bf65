// The head class in-process on the simulator against `ridgeline receive` over loopback TCP: the
// depth map receive rebuilds from the profiles and the scan-end's rules is the head's own map
// (as built, before levelling), cell for cell, with X per point and with Z-only profiles
// (--profile-format z), and the two forms give the same volume. The encoder placement rule is checked without
// hardware in tests/proto/encoders_test.cpp (the head reads an encoder only through GPIO).
#include <doctest/doctest.h>

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/syscall.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ridgeline/head/head.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "ridgeline/proto/scan_map.hpp"

extern char** environ;

#if defined(RIDGELINE_CLI_PATH)

namespace ridgeline_test_head_map {

using namespace ridgeline;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

long long json_int(const std::string& text, const std::string& key) {
  const std::size_t k = text.find("\"" + key + "\":");
  REQUIRE(k != std::string::npos);
  return std::strtoll(text.c_str() + k + key.size() + 3, nullptr, 10);
}

// A depth map directory written by receive (tools/README.md "Depth maps"): its geometry and
// heights in um (depth_invalid_um for an empty cell), read here without the host library.
struct map_file {
  long long width = 0, height = 0, dx = 0, dy = 0, x0 = 0, y0 = 0;
  std::vector<std::int32_t> cells;
};
map_file read_map_dir(const std::string& dir) {
  map_file m;
  const std::string j = read_file(dir + "/depth.json");
  m.width = json_int(j, "width");
  m.height = json_int(j, "height");
  m.dx = json_int(j, "dx_um");
  m.dy = json_int(j, "dy_um");
  m.x0 = json_int(j, "x0_um");
  m.y0 = json_int(j, "y0_um");
  const long long off = json_int(j, "z_offset_um"), scale = json_int(j, "z_scale_um");
  const std::string pgm = read_file(dir + "/depth.pgm");
  std::istringstream hs(pgm);
  std::string magic;
  long long w = 0, h = 0, maxval = 0;
  hs >> magic >> w >> h >> maxval;
  REQUIRE(magic == "P5");
  REQUIRE(w == m.width);
  REQUIRE(h == m.height);
  REQUIRE(maxval == 65535);
  const std::size_t start = static_cast<std::size_t>(hs.tellg()) + 1;
  REQUIRE(pgm.size() == start + static_cast<std::size_t>(w * h * 2));
  for (long long i = 0; i < w * h; ++i) {
    const unsigned v = (static_cast<unsigned char>(pgm[start + 2 * i]) << 8) | static_cast<unsigned char>(pgm[start + 2 * i + 1]);
    m.cells.push_back(v == 0 ? depth_invalid_um : static_cast<std::int32_t>(off + v * scale));
  }
  return m;
}

int wait_exit(pid_t pid, int timeout_ms) {
  const std::int64_t end = port::monotonic_now_ns() + timeout_ms * 1000000LL;
  int st = 0;
  while (port::monotonic_now_ns() < end) {
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    ::usleep(10000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &st, 0);
  return -1;
}

/// `ridgeline receive --tcp 127.0.0.1:PORT --out DIR/out` and `extra`, its stdout in DIR/stdout.txt.
pid_t spawn_receive(const std::string& port, const std::string& dir, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {RIDGELINE_CLI_PATH, "receive", "--tcp", "127.0.0.1:" + port, "--out", dir + "/out",
                                   "--timeout-s", "60"};
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, (dir + "/stdout.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// One scan of the head in-process (profiles with X, or Z-only: --profile-format z) received by
// `ridgeline receive`: the head's map as built, receive's map (checked to be the head's, cell for
// cell), its results.json and the bytes per profile.
struct head_scan {
  std::vector<std::int32_t> head_cells;
  map_file got;
  std::string results;
  std::string csv;
  double bytes_per_profile = 0.0;
  long long z_pitch_um = 0;  ///< Z-only: the samples' pitch (the CSV's X step, the scan-end's gap rule)
};

// The first profile's valid points in the CSV: their X extent over their number, minus one (um).
double first_profile_spacing_um(const std::string& csv) {
  std::size_t pos = csv.find('\n') + 1;
  long long seq0 = -1;
  double lo = 1e300, hi = -1e300;
  int n = 0;
  while (pos < csv.size()) {
    const std::size_t nl = csv.find('\n', pos);
    const std::string l = csv.substr(pos, nl - pos);
    pos = nl == std::string::npos ? csv.size() : nl + 1;
    const long long seq = std::atoll(l.c_str());
    if (seq0 < 0) seq0 = seq;
    if (seq != seq0) break;
    std::size_t c = 0;
    for (int k = 0; k < 4; ++k) c = l.find(',', c) + 1;
    const double x_mm = std::strtod(l.c_str() + c, nullptr);
    lo = std::fmin(lo, x_mm);
    hi = std::fmax(hi, x_mm);
    ++n;
  }
  return n > 1 ? (hi - lo) * 1000.0 / (n - 1) : 0.0;
}
head_scan run_head_scan(const std::string& name, bool z_only) {
  const std::string base = RIDGELINE_HEAD_TEST_WORK_DIR;
  ::mkdir(base.c_str(), 0777);
  const std::string dir = base + "/" + name;
  REQUIRE(std::system(("rm -rf '" + dir + "'").c_str()) == 0);
  ::mkdir(dir.c_str(), 0777);

  head::head_options o;
  o.source = "sim";
  o.sim_prerender = true;
  o.tcp = "127.0.0.1:0";
  o.period_us = 4000;
  o.quiet = true;
  o.start_stopped = true;  // receive's start command starts the one scan: receive sees all of it
  o.max_scans = 1;
  o.z_only_profiles = z_only;
  head::head h;
  h.keep_built_maps(true);
  REQUIRE(h.open(o).ok());
  std::atomic<bool> stop{false};
  int head_rc = -1;
  std::thread runner([&] { head_rc = h.run(stop); });

  const pid_t pid = spawn_receive(std::to_string(h.tcp_port()), dir, {"--command", "start"});
  const int sp = pid > 0 ? 0 : -1;
  const int rc = sp == 0 ? wait_exit(pid, 90000) : -1;
  stop = true;
  runner.join();
  REQUIRE(sp == 0);
  REQUIRE(rc == 0);
  CHECK(head_rc == 0);
  CHECK(h.counters().scans_completed == 1);

  const depth_map& mine = h.built_map();
  REQUIRE(!mine.empty());
  head_scan out;
  out.got = read_map_dir(dir + "/out/scan_0");
  const map_file& got = out.got;
  REQUIRE(got.width == mine.width_cells());
  REQUIRE(got.height == mine.height_cells());
  CHECK(got.dx == mine.dx_um());
  CHECK(got.dy == mine.dy_um());
  CHECK(got.x0 == mine.x0_um());
  CHECK(got.y0 == mine.y0_um());
  std::size_t valid = 0, differ = 0;
  for (std::int32_t j = 0; j < mine.height_cells(); ++j)
    for (std::int32_t i = 0; i < mine.width_cells(); ++i) {
      const std::int32_t a = mine.at(i, j);
      const std::int32_t b = got.cells[static_cast<std::size_t>(j) * static_cast<std::size_t>(got.width) + i];
      out.head_cells.push_back(a);
      if (a != depth_invalid_um) ++valid;
      if (a != b) ++differ;
    }
  REQUIRE(h.counters().profiles_sent > 0);
  out.bytes_per_profile = static_cast<double>(h.counters().profile_bytes) / static_cast<double>(h.counters().profiles_sent);
  MESSAGE(std::string(z_only ? "Z-only" : "X and Z") << ": head map " << mine.width_cells() << " x " << mine.height_cells() << ", "
          << valid << " valid cells, " << out.bytes_per_profile << " bytes per profile");
  CHECK(differ == 0);
  CHECK(valid > static_cast<std::size_t>(mine.width_cells()) * static_cast<std::size_t>(mine.height_cells()) / 2);
  // The measured values all arrive as present; the rules as the head used them.
  out.results = read_file(dir + "/out/scan_0/results.json");
  out.csv = read_file(dir + "/out/scan_0/profiles.csv");
  CHECK(out.results.find("null") == std::string::npos);
  CHECK(out.results.find("\"trigger\": \"free-run\"") != std::string::npos);
  // Z-only samples come interpolated across X by the scan's gap rule: the map is built from them
  // interpolating between neighbouring samples only (gap rule: the samples' pitch).
  const long long gap = json_int(out.results, "max_gap_um");
  if (!z_only) CHECK(gap == o.scan.max_gap_um);
  else {
    // The pitch: the CSV's points (X at their samples) lie on it, and it is the sensor's own
    // sampling, the platform (the map's width, within a cell at each end) over its lines.
    std::int64_t x_first_um = 0, point_first = -1, steps = 0;
    std::size_t pos = out.csv.find('\n') + 1;
    for (int line = 0; line < 4 && pos < out.csv.size(); ++line) {
      const std::size_t nl = out.csv.find('\n', pos);
      const std::string l = out.csv.substr(pos, nl - pos);
      pos = nl + 1;
      std::size_t c3 = 0;
      for (int k = 0; k < 3; ++k) c3 = l.find(',', c3) + 1;
      const long long point = std::atoll(l.c_str() + c3);
      const std::int64_t x_um = std::llround(std::strtod(l.c_str() + l.find(',', c3) + 1, nullptr) * 1000.0);
      if (point_first < 0) {
        point_first = point;
        x_first_um = x_um;
      } else {
        CHECK(x_um - x_first_um == (point - point_first) * gap);
        ++steps;
      }
    }
    CHECK(steps == 3);
    out.z_pitch_um = gap;
  }
  return out;
}

TEST_CASE("head in-process -> ridgeline receive over TCP: receive's depth map is the head's, cell for cell, in both "
          "profile forms, and the two forms give the same map") {
  const head_scan xz = run_head_scan("head_map", false);
  const head_scan z = run_head_scan("head_map_z", true);
  // The same replayed scan. Z-only samples at the sensor's own pitch (about 165 um here) against
  // the points themselves: the map differs where the samples smooth the points' X (steep edges)
  // and at the ends of the stripe; the volume agrees.
  REQUIRE(z.head_cells.size() == xz.head_cells.size());
  std::size_t differ = 0, validity = 0, valid = 0;
  std::int64_t worst = 0, sum_abs = 0;
  for (std::size_t k = 0; k < z.head_cells.size(); ++k) {
    const std::int32_t a = z.head_cells[k], b = xz.head_cells[k];
    if (b != depth_invalid_um) ++valid;
    if ((a == depth_invalid_um) != (b == depth_invalid_um)) { ++validity; continue; }
    if (a == b) continue;
    ++differ;
    const std::int64_t d = std::llabs(static_cast<std::int64_t>(a) - b);
    sum_abs += d;
    worst = d > worst ? d : worst;
  }
  MESSAGE("Z-only against X and Z: " << differ << " of " << valid << " cells differ (mean "
                                      << static_cast<double>(sum_abs) / static_cast<double>(differ > 0 ? differ : 1)
                                      << " um, worst " << worst << " um), " << validity << " differ in holding a height");
  CHECK(validity * 100 < valid);
  // The default pitch is the sensor's own sampling: the points' spacing within 3 %.
  const double spacing = first_profile_spacing_um(xz.csv);
  MESSAGE("Z-only pitch " << z.z_pitch_um << " um, the points " << spacing << " um apart");
  CHECK(std::fabs(static_cast<double>(z.z_pitch_um) - spacing) < 0.03 * spacing);
  // About half the bytes: 2 per sample at the points' own pitch against 4 per point.
  MESSAGE("bytes per profile: X and Z " << xz.bytes_per_profile << ", Z-only " << z.bytes_per_profile << " ("
                                        << 100.0 * z.bytes_per_profile / xz.bytes_per_profile << " %)");
  CHECK(z.bytes_per_profile < 0.55 * xz.bytes_per_profile);
  // The CSV keeps its columns; a Z-only point's X is its cell's centre.
  const std::string header = "sequence,timestamp_ns,encoder,point,x_mm,z_mm\n";
  CHECK(z.csv.compare(0, header.size(), header) == 0);
  CHECK(xz.csv.compare(0, header.size(), header) == 0);
  // The head's measurement from the two maps: the same volume within 1 % (measured: -0.55 %, the
  // region 15 cells of 2613 smaller at the bead's foot), both within 3 % of the simulator's truth.
  const std::size_t kz = z.results.find("\"volume_mm3\": "), kx = xz.results.find("\"volume_mm3\": ");
  REQUIRE(kz != std::string::npos);
  REQUIRE(kx != std::string::npos);
  const double vz = std::strtod(z.results.c_str() + kz + 14, nullptr), vx = std::strtod(xz.results.c_str() + kx + 14, nullptr);
  CHECK(vx > 1.0);
  const std::size_t kt = xz.results.find("\"true_volume_mm3\": ");
  REQUIRE(kt != std::string::npos);
  const double vt = std::strtod(xz.results.c_str() + kt + 19, nullptr);
  MESSAGE("volume: X and Z " << vx << " mm3, Z-only " << vz << " mm3 (" << 100.0 * (vz - vx) / vx << " %), true "
                             << vt << " mm3");
  CHECK(std::fabs(vz - vx) < 1e-2 * vx);
  CHECK(std::fabs(vx - vt) < 0.03 * vt);
  CHECK(std::fabs(vz - vt) < 0.03 * vt);
}

TEST_CASE("ridgeline receive: a value the sensor did not measure is null, never a measured 0") {
  const std::string base = RIDGELINE_HEAD_TEST_WORK_DIR;
  ::mkdir(base.c_str(), 0777);
  const std::string dir = base + "/receive_absent";
  REQUIRE(std::system(("rm -rf '" + dir + "'").c_str()) == 0);
  ::mkdir(dir.c_str(), 0777);
  // A sensor of two profiles whose one region has only a volume and a (measured) 0 lowest point.
  port::tcp_server server;
  port::tcp_server_config tc;
  tc.host = "127.0.0.1";
  REQUIRE(server.open(tc).ok());
  const pid_t pid = spawn_receive(std::to_string(server.bound_port()), dir);
  REQUIRE(pid > 0);
  const std::int64_t end = port::monotonic_now_ns() + 10000000000LL;
  while (server.client_count() == 0 && port::monotonic_now_ns() < end) (void)server.poll_once(10000000);
  REQUIRE(server.client_count() == 1);
  std::vector<std::uint8_t> wire(4096);
  auto send = [&](const result<std::size_t>& n) {
    REQUIRE(n.has_value());
    REQUIRE(server.broadcast(wire.data(), *n) == status::ok);
  };
  for (std::uint32_t k = 0; k < 2; ++k) {
    const profile_point_um pts[3] = {{0, 100}, {100, 150}, {200, 120}};
    proto::profile_header h;
    h.sequence = 7 + k;
    h.flags = k == 0 ? proto::profile_flags::scan_start : 0;
    proto::profile_point scratch[3];
    send(proto::encode_profile_um(h, pts, 3, depth_invalid_um, scratch, 3, wire.data(), wire.size()));
  }
  proto::region_measurement r;
  r.flags = proto::region_flags::valid | proto::region_flags::volume_present | proto::region_flags::min_height_present;
  r.point_count = 6;
  r.volume_um3 = 2500000000LL;  // 2.5 mm3
  proto::measurement_header mh;
  mh.region_count = 1;
  send(proto::encode_measurement(mh, &r, 1, wire.data(), wire.size()));
  proto::scan_end_message e;
  e.first_sequence = 7;
  e.frame_count = 2;
  e.flags = proto::scan_end_flags::measured;
  std::int32_t cells[3 * 2];
  depth_builder_config cfg;
  proto::set_scan_map_rules(e, *depth_map::create(cells, 3, 2, 3, 100, 200), cfg, proto::trigger_mode::free_run);
  send(proto::encode_scan_end(e, wire.data(), wire.size()));
  const std::int64_t until = port::monotonic_now_ns() + 30000000000LL;
  int rc = -1, st = 0;
  while (port::monotonic_now_ns() < until) {
    (void)server.poll_once(10000000);
    if (waitpid(pid, &st, WNOHANG) == pid) {
      rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
      break;
    }
  }
  if (rc == -1) wait_exit(pid, 1000);
  REQUIRE(rc == 0);
  const std::string j = read_file(dir + "/out/scan_0/results.json");
  // Numbers as io::json_writer writes them: fixed decimals without trailing zeros (a measured 0 is 0).
  CHECK(j.find("\"volume_mm3\": 2.5, \"area_mm2\": null") != std::string::npos);
  CHECK(j.find("\"min_height_mm\": 0, \"max_height_mm\": null, \"mean_height_mm\": null") != std::string::npos);
  CHECK(j.find("\"centroid_mm\": [null, null, null]") != std::string::npos);
  const std::string so = read_file(dir + "/stdout.txt");
  CHECK(so.find("measured volume 2.5000 mm3") != std::string::npos);
}


// --rt-priority 10: while run() runs, the acquisition thread is SCHED_FIFO 10 and the thread
// that called run() (the processing) SCHED_FIFO 9; the caller's own policy is back after run().
// Read from /proc (fields 40 and 41 of each task's stat: rt_priority, policy). Where the system
// refuses real-time scheduling (no CAP_SYS_NICE), the head runs at normal priority: checked so.
namespace {
struct sched_of {
  int rt_priority = -1, policy = -1, nice = 99;
};
sched_of task_sched(long tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/stat");
  std::string all;
  std::getline(in, all);
  sched_of r;
  const std::size_t close = all.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos) return r;
  std::istringstream rest(all.substr(close + 2));
  std::string field;
  // Fields 3 .. 39 then 40 (rt_priority) and 41 (policy); 19 is the nice value.
  for (int f = 3; f <= 41 && rest >> field; ++f) {
    if (f == 19) r.nice = std::atoi(field.c_str());
    if (f == 40) r.rt_priority = std::atoi(field.c_str());
    if (f == 41) r.policy = std::atoi(field.c_str());
  }
  return r;
}
std::vector<long> task_ids() {
  std::vector<long> ids;
  DIR* d = ::opendir("/proc/self/task");
  if (d == nullptr) return ids;
  while (dirent* e = ::readdir(d))
    if (e->d_name[0] != '.') ids.push_back(std::atol(e->d_name));
  ::closedir(d);
  return ids;
}
}  // namespace

TEST_CASE("head: --rt-priority 10 runs the acquisition at SCHED_FIFO 10 and the processing at 9, the caller's policy restored") {
  sched_param probe{};
  probe.sched_priority = 1;
  int old_policy = 0;
  sched_param old_param{};
  REQUIRE(pthread_getschedparam(pthread_self(), &old_policy, &old_param) == 0);
  const bool rt_allowed = pthread_setschedparam(pthread_self(), SCHED_FIFO, &probe) == 0;
  if (rt_allowed) REQUIRE(pthread_setschedparam(pthread_self(), old_policy, &old_param) == 0);
  head::head_options o;
  o.source = "sim";
  o.sim_prerender = true;
  o.period_us = 1000;
  o.quiet = true;
  o.rt_priority = 10;
  head::head h;
  REQUIRE(h.open(o).ok());
  std::atomic<bool> stop{false};
  std::atomic<long> runner_tid{0};
  std::atomic<int> policy_after{-1};
  int head_rc = -1;
  std::thread runner([&] {
    runner_tid = static_cast<long>(::syscall(SYS_gettid));
    head_rc = h.run(stop);
    policy_after = sched_getscheduler(0);
  });
  // Wait until frames flow (the acquisition has set its priority by then).
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + 20000000000LL;
  while (h.counters().frames_processed < 20 && ridgeline::port::monotonic_now_ns() < deadline) ::usleep(5000);
  CHECK(h.counters().frames_processed >= 20);
  int fifo_10 = 0, batch = 0, nice_5 = 0;
  sched_of processing;
  for (long tid : task_ids()) {
    const sched_of t = task_sched(tid);
    if (tid == runner_tid.load()) processing = t;
    else if (t.policy == SCHED_FIFO && t.rt_priority == 10) ++fifo_10;
    batch += t.policy == SCHED_BATCH;
    nice_5 += t.policy == SCHED_OTHER && t.nice == 5;
  }
  // Beside a real-time processing the analysis stays SCHED_OTHER at nice 5 (not SCHED_BATCH).
  CHECK(batch == 0);
  CHECK(nice_5 == 1);
  stop = true;
  runner.join();
  CHECK(head_rc == 0);
  if (rt_allowed) {
    CHECK(fifo_10 == 1);  // the acquisition
    CHECK(processing.policy == SCHED_FIFO);
    CHECK(processing.rt_priority == 9);
  } else {
    MESSAGE("real-time scheduling refused here: the head ran at normal priority");
    CHECK(fifo_10 == 0);
    CHECK(processing.policy == SCHED_OTHER);
  }
  CHECK(policy_after.load() == old_policy);  // run() gave the caller its policy back
}

// The analysis thread: SCHED_BATCH at nice 5 while the head runs at normal priority, the only
// thread of the process so (the acquisition and the processing keep the caller's policy and
// nice value). From /proc as above. (With --rt-priority it stays SCHED_OTHER: the test above.)
TEST_CASE("head: the analysis thread runs SCHED_BATCH at nice 5, the acquisition and the processing as the caller") {
  head::head_options o;
  o.source = "sim";
  o.sim_prerender = true;
  o.period_us = 1000;
  o.quiet = true;
  head::head h;
  REQUIRE(h.open(o).ok());
  const sched_of caller = task_sched(static_cast<long>(::syscall(SYS_gettid)));
  std::atomic<bool> stop{false};
  std::atomic<long> runner_tid{0};
  int head_rc = -1;
  std::thread runner([&] {
    runner_tid = static_cast<long>(::syscall(SYS_gettid));
    head_rc = h.run(stop);
  });
  // A scan analysed (120 frames at 1 kHz): the analysis thread has set its policy by then.
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + 20000000000LL;
  while (h.counters().scans_measured < 1 && ridgeline::port::monotonic_now_ns() < deadline) ::usleep(5000);
  CHECK(h.counters().scans_measured >= 1);
  int batch = 0, batch_nice_5 = 0, other = 0;
  sched_of processing;
  for (long tid : task_ids()) {
    const sched_of t = task_sched(tid);
    if (tid == runner_tid.load()) processing = t;
    if (t.policy == SCHED_BATCH) {
      ++batch;
      batch_nice_5 += t.nice == 5;
    } else if (t.policy != caller.policy || t.nice != caller.nice) {
      ++other;
    }
  }
  stop = true;
  runner.join();
  CHECK(head_rc == 0);
  CHECK(batch == 1);
  CHECK(batch_nice_5 == 1);
  CHECK(other == 0);
  CHECK(processing.policy == caller.policy);
  CHECK(processing.nice == caller.nice);
}

}  // namespace ridgeline_test_head_map

#endif
