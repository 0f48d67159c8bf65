// The soak: ridgeline-head as a process on the replayed simulator (--sim-prerender 1), free-run
// at a rate asked for, streaming to a loopback TCP client for a minute, while the head's
// resident memory is sampled every second from /proc/PID/status. At the end: every frame the
// head captured was sent and received (sequences dense from 0, as many as the head counted),
// every scan closed by its scan-end, the head's dropped and rejected counters 0, and the
// resident memory constant after the first scans.
//
// Skipped in the normal run (doctest::skip); scripts/soak and the CTest test
// ridgeline_head_soak (label soak) run it with --no-skip. Settings from the environment:
// RIDGELINE_SOAK_RATE_HZ (default 500), RIDGELINE_SOAK_SECONDS (default 60),
// RIDGELINE_SOAK_MIN_RATE_HZ (default 0: the rate reached is reported, not asserted: a rate is a
// benchmark's figure, bench_head's), RIDGELINE_SOAK_REPORT (a file for the figures as JSON).
#include <doctest/doctest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/proto/protocol.hpp"

extern char** environ;

namespace ridgeline_test_head_soak {

using namespace ridgeline;
using port::monotonic_now_ns;
constexpr std::int64_t ms = 1000000;

double env_number(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::strtod(v, nullptr) : fallback;
}

/// VmRSS of a process, KiB (-1 when it cannot be read).
long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  return -1;
}

/// What the client saw, decoded as it arrives (nothing of the profiles is kept).
struct soak_stream {
  std::unique_ptr<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>> dec =
      std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<proto::profile_point> pts = std::vector<proto::profile_point>(8192);
  std::uint64_t profiles = 0, gaps = 0, skipped = 0, dropped_before = 0, scan_ends = 0, bad_scan_ends = 0;
  std::uint64_t undecodable = 0, unmeasured = 0;
  std::uint64_t replies = 0, health = 0;
  std::uint32_t next_sequence = 0;
  // The scans begun (first sequence, profiles so far), the oldest dropped once closed: a
  // scan-end may come after the next scan's first profiles (an analysis on its own thread).
  std::vector<std::pair<std::uint32_t, std::uint64_t>> open_scans;
  proto::health_message last_health{};

  void feed(const std::uint8_t* d, std::size_t n) {
    dec->feed(d, n, [&](const proto::frame_view& f) {
      if (f.type == proto::message_type::profile) {
        const result<proto::profile_header> h = proto::decode_profile(f, pts.data(), pts.size());
        if (!h) { ++undecodable; return; }
        if (h->sequence != next_sequence) {
          ++gaps;
          skipped += h->sequence - next_sequence;  // sequences number the frames captured
        }
        next_sequence = h->sequence + 1;
        dropped_before += h->dropped_frames_before;
        if (h->flags & proto::profile_flags::scan_start) open_scans.emplace_back(h->sequence, 0);
        if (!open_scans.empty()) ++open_scans.back().second;
        ++profiles;
      } else if (f.type == proto::message_type::scan_end) {
        const result<proto::scan_end_message> e = proto::decode_scan_end(f);
        if (!e) { ++undecodable; return; }
        ++scan_ends;
        if ((e->flags & proto::scan_end_flags::measured) == 0) ++unmeasured;
        // Its own profiles, all of them (none dropped). Scans may close out of order (a scan
        // left unmeasured while the previous one's analysis runs ends first).
        std::size_t k = 0;
        while (k < open_scans.size() && open_scans[k].first != e->first_sequence) ++k;
        if (k == open_scans.size() || open_scans[k].second != e->frame_count) ++bad_scan_ends;
        if (k < open_scans.size()) open_scans.erase(open_scans.begin() + static_cast<long>(k));
        if (open_scans.size() > 16) open_scans.erase(open_scans.begin());  // never closed: counted at the end
      } else if (f.type == proto::message_type::health) {
        const result<proto::health_message> hm = proto::decode_health(f);
        if (!hm) { ++undecodable; return; }
        last_health = *hm;
        ++health;
      } else if (f.type == proto::message_type::reply) {
        ++replies;
      }
    });
  }
};

TEST_CASE("head soak: a minute at the asked rate to a loopback client, no frame lost, resident memory constant" *
          doctest::skip()) {
  const double rate_hz = env_number("RIDGELINE_SOAK_RATE_HZ", 500);
  const double seconds = env_number("RIDGELINE_SOAK_SECONDS", 60);
  const double min_rate_hz = env_number("RIDGELINE_SOAK_MIN_RATE_HZ", 0);
  REQUIRE(rate_hz >= 1);
  REQUIRE(rate_hz <= 10000);
  REQUIRE(seconds >= 12);
  const std::string base = RIDGELINE_HEAD_TEST_WORK_DIR;
  ::mkdir(base.c_str(), 0777);
  const std::string dir = base + "/soak";
  REQUIRE(std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "'").c_str()) == 0);

  // The head, stopped until the client's start: the client sees every frame from sequence 0.
  const std::string ready = dir + "/ready", err_path = dir + "/stderr.txt";
  const long period_us = std::max(100L, static_cast<long>(1e6 / rate_hz + 0.5));
  std::vector<std::string> args = {RIDGELINE_HEAD_PATH, "--source", "sim", "--sim-prerender", "1", "--period-us",
                                   std::to_string(period_us), "--tcp", "127.0.0.1:0", "--stopped", "1", "--ready-file",
                                   ready, "--quiet", "0"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  REQUIRE(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&fa);
  struct reaper {
    pid_t& pid;
    ~reaper() {
      if (pid > 0) {
        kill(pid, SIGKILL);
        int st = 0;
        waitpid(pid, &st, 0);
      }
    }
  } reap{pid};
  std::uint16_t tcp_port = 0;
  for (const std::int64_t end = monotonic_now_ns() + 60000 * ms; tcp_port == 0 && monotonic_now_ns() < end;) {
    std::ifstream in(ready);
    std::string line;
    if (in && std::getline(in, line) && line.rfind("tcp_port=", 0) == 0)
      tcp_port = static_cast<std::uint16_t>(std::atoi(line.c_str() + 9));
    else
      ::usleep(20000);
  }
  REQUIRE(tcp_port != 0);

  port::tcp_client c;
  REQUIRE(c.connect("127.0.0.1", tcp_port, 5000 * ms).ok());
  soak_stream s;
  {
    proto::command start;
    start.command_id = 1;
    start.code = proto::command_code::start;
    std::uint8_t out[64];
    const result<std::size_t> n = proto::encode_command(start, out, sizeof out);
    REQUIRE(n.has_value());
    REQUIRE(c.send_all(out, *n, 2000 * ms) == status::ok);
  }
  std::vector<long> rss;  // one sample a second
  std::vector<std::uint64_t> received_at;  // profiles received at each sample
  std::uint8_t buf[1 << 16];
  const std::int64_t t0 = monotonic_now_ns();
  const std::int64_t t_end = t0 + static_cast<std::int64_t>(seconds * 1e9);
  std::int64_t next_sample = t0 + 1000 * ms;
  while (monotonic_now_ns() < t_end && !c.disconnected()) {
    std::size_t got = 0;
    if (c.read(buf, sizeof buf, 2 * ms, got) == status::ok && got > 0) s.feed(buf, got);
    const std::int64_t now = monotonic_now_ns();
    if (now >= next_sample) {
      rss.push_back(rss_kib(pid));
      received_at.push_back(s.profiles);
      next_sample += 1000 * ms;
    }
  }
  const double elapsed_s = (monotonic_now_ns() - t0) / 1e9;
  REQUIRE(!c.disconnected());
  // Stop: the head finishes the frame, drains its queues to the client, closes, exits 0.
  kill(pid, SIGTERM);
  for (const std::int64_t end = monotonic_now_ns() + 20000 * ms; !c.disconnected() && monotonic_now_ns() < end;) {
    std::size_t got = 0;
    if (c.read(buf, sizeof buf, 5 * ms, got) == status::ok && got > 0) s.feed(buf, got);
  }
  int st = 0, rc = -1;
  for (const std::int64_t end = monotonic_now_ns() + 20000 * ms; monotonic_now_ns() < end; ::usleep(10000))
    if (waitpid(pid, &st, WNOHANG) == pid) {
      rc = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      pid = -1;
      break;
    }
  CHECK(rc == 0);

  // The head's own count: "ridgeline-head: stopped after N frames, M profiles, K scans".
  std::ifstream err(err_path);
  std::stringstream es;
  es << err.rdbuf();
  const std::string e = es.str();
  unsigned long long frames = 0, sent = 0, scans = 0;
  const std::size_t at = e.find("stopped after ");
  REQUIRE(at != std::string::npos);
  REQUIRE(std::sscanf(e.c_str() + at, "stopped after %llu frames, %llu profiles, %llu scans", &frames, &sent, &scans) == 3);

  // The rate over the whole run, and over the last 50 s (after the first scans).
  const std::size_t warm = std::min<std::size_t>(10, rss.size() / 2);
  const double rate = s.profiles / elapsed_s;
  const double steady_rate =
      rss.size() > warm + 1 ? static_cast<double>(received_at.back() - received_at[warm]) / (rss.size() - 1 - warm) : 0.0;
  long rss_min = 0, rss_max = 0;
  if (rss.size() > warm) {
    rss_min = *std::min_element(rss.begin() + static_cast<long>(warm), rss.end());
    rss_max = *std::max_element(rss.begin() + static_cast<long>(warm), rss.end());
  }
  std::ostringstream samples, samples_json;
  for (std::size_t i = 0; i < rss.size(); ++i) {
    samples << (i ? " " : "") << rss[i];
    samples_json << (i ? ", " : "") << rss[i];
  }
  MESSAGE("soak: asked " << rate_hz << " Hz (period " << period_us << " us) for " << elapsed_s << " s; received "
                         << s.profiles << " profiles (" << rate << " per second, " << steady_rate
                         << " per second after " << warm << " s), head: " << frames << " frames, " << sent
                         << " profiles, " << scans << " scans; scan-ends " << s.scan_ends << " (" << s.unmeasured
                         << " unmeasured); gaps " << s.gaps
                         << ", dropped " << s.dropped_before << ", health frames_dropped "
                         << s.last_health.frames_dropped << ", rejected " << s.last_health.frames_rejected
                         << "; VmRSS KiB after " << warm << " s: min " << rss_min << ", max " << rss_max
                         << "; samples: " << samples.str());
  if (const char* report = std::getenv("RIDGELINE_SOAK_REPORT"); report != nullptr && *report != '\0') {
    std::ofstream j(report);
    j << "{\"rate_asked_hz\": " << rate_hz << ", \"period_us\": " << period_us << ", \"seconds\": " << elapsed_s
      << ", \"profiles_received\": " << s.profiles << ", \"rate_hz\": " << rate << ", \"steady_rate_hz\": "
      << steady_rate << ", \"head_frames\": " << frames << ", \"head_profiles\": " << sent << ", \"scans\": " << scans << ", \"scans_unmeasured\": " << s.unmeasured
      << ", \"sequence_gaps\": " << s.gaps << ", \"frames_dropped\": " << s.last_health.frames_dropped
      << ", \"rss_kib_min\": " << rss_min << ", \"rss_kib_max\": " << rss_max << ", \"rss_kib\": [" << samples_json.str()
      << "]}\n";
  }

  // The balance: every frame the head captured is a profile received or counted as dropped (in
  // the head's last health message; those before a profile also in its dropped-before, which is
  // the gap in the sequences).
  CHECK(frames > 0);
  CHECK(s.profiles + s.last_health.frames_dropped == frames);
  CHECK(s.dropped_before <= s.last_health.frames_dropped);
  CHECK(s.skipped == s.dropped_before);
  // And none dropped: every frame captured was sent and received, in order, without a gap.
  CHECK(s.profiles == frames);
  CHECK(sent == frames);
  CHECK(s.gaps == 0);
  CHECK(s.dropped_before == 0);
  CHECK(s.undecodable == 0);
  CHECK(s.dec->counters().rejected() == 0);
  // Every scan closed, by the scan-end of its own profiles (the last may be cut by the stop).
  // A scan the head could not measure in time is reported (scans_unmeasured), not failed: that
  // is the analysis's speed, a benchmark's matter.
  CHECK(s.scan_ends == scans);
  CHECK(s.bad_scan_ends == 0);
  CHECK(s.scan_ends >= s.profiles / 120);
  // The head's own counters, as its last health message says them.
  CHECK(s.health >= static_cast<std::uint64_t>(seconds) - 2);
  CHECK(s.last_health.frames_dropped == 0);
  CHECK(s.last_health.frames_rejected == 0);
  // Resident memory: everything is allocated in open() and the steady state allocates nothing,
  // so after the first scans (every page of the map, the chain and the client queue touched) it
  // stays put (measured: the same VmRSS in every sample from the first second on). The bound,
  // 128 KiB (32 pages), is below what a leak of one byte per profile would add in 50 s at 5 kHz
  // (244 KiB), of 3 bytes per profile at 860 per second, or of one profile's 2.6 KB at 1 Hz.
  REQUIRE(rss.size() >= warm + 2);
  CHECK(rss_min > 0);
  CHECK(rss_max - rss_min <= 128);
  if (min_rate_hz > 0) CHECK(steady_rate >= min_rate_hz);
}

}  // namespace ridgeline_test_head_soak
