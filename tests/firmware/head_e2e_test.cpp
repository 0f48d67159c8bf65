// ridgeline-head end to end: the head runs as a child process (posix_spawn) on the simulator;
// clients read it over loopback TCP and over real pseudo-terminals. Every wait has a hard
// timeout (a failing test never hangs); the head is ended with SIGTERM and must exit 0.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "../tools/preview_png.hpp"
#include "ridgeline/io/calib_file.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/port/uart.hpp"
#include "ridgeline/proto/protocol.hpp"
#include "sources.hpp"

extern char** environ;

namespace ridgeline_test_head_e2e {

using namespace ridgeline;
using bytes = std::vector<std::uint8_t>;
using port::monotonic_now_ns;

constexpr std::int64_t ms = 1000000;

std::string work_dir(const std::string& name) {
  const std::string base = RIDGELINE_HEAD_TEST_WORK_DIR;
  ::mkdir(base.c_str(), 0777);
  const std::string d = base + "/" + name;
  const std::string cmd = "rm -rf '" + d + "'";
  REQUIRE(std::system(cmd.c_str()) == 0);
  ::mkdir(d.c_str(), 0777);
  return d;
}

pid_t spawn(const std::vector<std::string>& args, const std::string& stdout_path = "/dev/null") {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  REQUIRE(rc == 0);
  return pid;
}

/// Waits up to timeout_ms for the child; its exit status, or -1 (it is then killed).
int wait_exit(pid_t pid, int timeout_ms) {
  const std::int64_t end = monotonic_now_ns() + timeout_ms * ms;
  int st = 0;
  while (monotonic_now_ns() < end) {
    const pid_t r = waitpid(pid, &st, WNOHANG);
    if (r == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    ::usleep(10000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, &st, 0);
  return -1;
}

// Whether the child still runs, without reaping it (WNOWAIT): a waitpid here would take an
// exited child's status, and the wait_exit after it would then find no child and time out
// (-1): the head e2e cases that end when the head exits failed so, now and then, under load.
bool alive(pid_t pid) {
  siginfo_t info{};
  return waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == 0;
}

/// A head on the simulator (one scan rendered at start and replayed: fast and deterministic).
struct head_process {
  pid_t pid = -1;
  std::uint16_t port = 0;
  head_process(const std::string& dir, const std::vector<std::string>& extra) {
    const std::string ready = dir + "/ready";
    // A scan ending while the one before is still analysed (a slow or sanitized build) waits
    // for it while the frame queue has room, so that every scan is measured.
    std::vector<std::string> args = {RIDGELINE_HEAD_PATH, "--source", "sim", "--sim-prerender", "1", "--quiet", "1",
                                     "--ready-file", ready, "--analysis-wait-frames", "48"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid = spawn(args);
    const std::int64_t end = monotonic_now_ns() + 30000 * ms;  // includes rendering one scan
    while (monotonic_now_ns() < end) {
      std::ifstream in(ready);
      std::string line;
      if (in && std::getline(in, line) && line.rfind("tcp_port=", 0) == 0) {
        port = static_cast<std::uint16_t>(std::atoi(line.c_str() + 9));
        return;
      }
      if (!alive(pid)) break;
      ::usleep(20000);
    }
    kill(pid, SIGKILL);  // the destructor does not run for a constructor that fails
    int st = 0;
    waitpid(pid, &st, 0);
    pid = -1;
    FAIL("the head did not become ready");
  }
  /// SIGTERM; the exit status (0 expected).
  int stop() {
    if (pid < 0) return -1;
    kill(pid, SIGTERM);
    const int rc = wait_exit(pid, 15000);
    pid = -1;
    return rc;
  }
  ~head_process() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      int st = 0;
      waitpid(pid, &st, 0);
    }
  }
};

/// One verified frame as received.
struct frame_rec {
  proto::message_type type;
  bytes raw;  // un-stuffed: header, payload, CRC
  const std::uint8_t* payload() const { return raw.data() + proto::frame_header_bytes; }
  std::size_t payload_bytes() const { return raw.size() - proto::frame_overhead_bytes; }
};

struct complete_scan {
  proto::scan_end_message end;
  std::vector<std::uint32_t> sequences;  // profile sequences in arrival order
  std::vector<bytes> profile_frames;     // their raw frames
};

/// Decodes a byte stream into frames and complete scans.
struct stream {
  std::unique_ptr<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>> dec =
      std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<frame_rec> frames;
  std::vector<complete_scan> scans;
  complete_scan cur;
  bool in_scan = false;
  std::vector<complete_scan> closed;  // all profiles in, the scan-end (sent after its analysis) not yet
  std::vector<proto::profile_point> pts = std::vector<proto::profile_point>(8192);

  void feed(const std::uint8_t* d, std::size_t n) {
    dec->feed(d, n, [&](const proto::frame_view& f) {
      frame_rec r{f.type, bytes(dec->frame_bytes(), dec->frame_bytes() + dec->frame_size())};
      if (f.type == proto::message_type::profile) {
        const result<proto::profile_header> h = proto::decode_profile(f, pts.data(), pts.size());
        REQUIRE(h.has_value());
        if (h->flags & proto::profile_flags::scan_start) {
          if (in_scan && !cur.sequences.empty()) closed.push_back(cur);
          cur = complete_scan{};
          in_scan = true;
        }
        if (in_scan) {
          cur.sequences.push_back(h->sequence);
          cur.profile_frames.push_back(r.raw);
        }
      } else if (f.type == proto::message_type::scan_end) {
        const result<proto::scan_end_message> e = proto::decode_scan_end(f);
        REQUIRE(e.has_value());
        if (in_scan && !cur.sequences.empty() && cur.sequences.front() == e->first_sequence) {
          cur.end = *e;
          scans.push_back(cur);
          in_scan = false;
        } else {
          for (std::size_t k = 0; k < closed.size(); ++k)
            if (closed[k].sequences.front() == e->first_sequence) {
              closed[k].end = *e;
              scans.push_back(closed[k]);
              closed.erase(closed.begin() + static_cast<std::ptrdiff_t>(k));
              break;
            }
        }
      }
      frames.push_back(std::move(r));
    });
  }
};

struct tcp_reader {
  port::tcp_client c;
  stream s;
  bool open = false;
  void connect(std::uint16_t port, int rcvbuf = 0) {
    REQUIRE(c.connect("127.0.0.1", port, 5000 * ms, rcvbuf).ok());
    open = true;
  }
  void pump() {
    std::uint8_t buf[65536];
    std::size_t got = 0;
    while (open && c.read(buf, sizeof buf, 0, got) == status::ok) s.feed(buf, got);
  }
};

/// A pty pair: the master fd and the slave's path.
struct pty {
  int master = -1;
  std::string slave;
  pty() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    REQUIRE(master >= 0);
    REQUIRE(grantpt(master) == 0);
    REQUIRE(unlockpt(master) == 0);
    slave = ptsname(master);
    termios t{};
    tcgetattr(master, &t);
    cfmakeraw(&t);
    tcsetattr(master, TCSANOW, &t);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  }
  ~pty() {
    if (master >= 0) ::close(master);
  }
  /// Reads what is there (waits up to timeout_ms for the first byte).
  std::size_t read(std::uint8_t* out, std::size_t cap, int timeout_ms) {
    pollfd p{master, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return 0;
    const ssize_t n = ::read(master, out, cap);
    return n > 0 ? static_cast<std::size_t>(n) : 0;
  }
};

/// Pumps until `done()` or timeout_ms; false on timeout.
template <typename Pump, typename Done>
bool pump_until(Pump&& pump, Done&& done, int timeout_ms) {
  const std::int64_t end = monotonic_now_ns() + timeout_ms * ms;
  while (monotonic_now_ns() < end) {
    pump();
    if (done()) return true;
    ::usleep(1000);
  }
  return false;
}

void check_scan_whole(const complete_scan& sc) {
  REQUIRE(sc.sequences.size() == sc.end.frame_count);
  for (std::size_t i = 0; i < sc.sequences.size(); ++i) CHECK(sc.sequences[i] == sc.end.first_sequence + i);
}

const complete_scan* find_scan(const stream& s, std::uint32_t id) {
  for (const complete_scan& c : s.scans)
    if (c.end.scan_id == id) return &c;
  return nullptr;
}

TEST_CASE("head: over loopback TCP and a real pty at once, every profile of a scan arrives once, in order, bit-identical") {
  const std::string dir = work_dir("tcp_pty");
  pty p;
  head_process h(dir, {"--tcp", "127.0.0.1:0", "--serial", p.slave, "--period-us", "4000"});
  tcp_reader a;
  a.connect(h.port);
  stream b;
  std::uint8_t buf[65536];
  auto pump = [&] {
    a.pump();
    const std::size_t n = p.read(buf, sizeof buf, 0);
    if (n) b.feed(buf, n);
  };
  // Two complete scans on both: the first complete one on each may differ (joining).
  REQUIRE(pump_until(pump, [&] { return a.s.scans.size() >= 2 && b.scans.size() >= 2; }, 60000));
  // The two links may be a scan apart (one joined later, or the pty lags on a loaded machine):
  // take TCP's second complete scan and wait until the pty has the same one.
  const std::uint32_t id = a.s.scans[1].end.scan_id;
  REQUIRE(pump_until(pump, [&] { return find_scan(b, id) != nullptr; }, 60000));
  const complete_scan& sa = *find_scan(a.s, id);
  const complete_scan* sb = find_scan(b, id);
  REQUIRE(sb != nullptr);
  check_scan_whole(sa);
  check_scan_whole(*sb);
  CHECK(sa.end == sb->end);
  REQUIRE(sa.profile_frames.size() == sb->profile_frames.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < sa.profile_frames.size(); ++i) differing += sa.profile_frames[i] != sb->profile_frames[i];
  CHECK(differing == 0);
  CHECK(a.s.dec->counters().rejected() == 0);
  CHECK(b.dec->counters().rejected() == 0);
  // The true volume travels with the simulator's scans.
  CHECK((sa.end.flags & proto::scan_end_flags::true_volume_present) != 0);
  CHECK(sa.end.true_volume_um3 > 0);
  // Health messages arrive (once a second). Two scans at 4 ms a frame can pass in less than a
  // second after the connection, so wait for one rather than count what came with the scans.
  auto health_count = [&] {
    std::size_t n = 0;
    for (const frame_rec& f : a.s.frames) n += f.type == proto::message_type::health;
    return n;
  };
  CHECK(pump_until(pump, [&] { return health_count() >= 1; }, 10000));
  CHECK(health_count() >= 1);
  CHECK(h.stop() == 0);
}

TEST_CASE("head: corrupted bytes on the serial path are counted and dropped, the stream recovers at the next frame") {
  const std::string dir = work_dir("corrupt");
  pty head_side, client_side;
  head_process h(dir, {"--serial", head_side.slave, "--period-us", "4000"});
  port::uart rx;
  port::uart_config uc;
  uc.device_path = client_side.slave;
  REQUIRE(rx.open(uc).ok());
  // The relay: head -> client, flipping one byte in every 7th frame (never making or removing
  // a 0x00, so frame boundaries stay where they are).
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> frames_relayed{0}, frames_corrupted{0};
  std::thread relay([&] {
    std::uint8_t buf[8192];
    std::uint64_t frame = 0;
    std::size_t in_frame = 0;
    while (!stop.load()) {
      const std::size_t n = head_side.read(buf, sizeof buf, 10);
      for (std::size_t i = 0; i < n; ++i) {
        if (buf[i] == 0) {
          if (in_frame > 0) ++frame;
          in_frame = 0;
          continue;
        }
        ++in_frame;
        if (frame % 7 == 3 && in_frame == 20) {
          std::uint8_t v = static_cast<std::uint8_t>(buf[i] ^ 0x55);
          if (v == 0) v = static_cast<std::uint8_t>(buf[i] ^ 0xAA);
          buf[i] = v;
          ++frames_corrupted;
        }
      }
      // Everything read is written whole (so the count below is what the client can see).
      std::size_t off = 0;
      const std::int64_t give_up = monotonic_now_ns() + 2000 * ms;
      while (off < n && monotonic_now_ns() < give_up) {
        const ssize_t w = ::write(client_side.master, buf + off, n - off);
        if (w > 0) off += static_cast<std::size_t>(w);
        else ::usleep(500);
      }
      frames_relayed = frame;
    }
  });
  stream s;
  std::uint8_t buf[65536];
  auto pump = [&] {
    std::size_t got = 0;
    while (rx.read(buf, sizeof buf, 0, got) == status::ok) s.feed(buf, got);
  };
  const bool got_frames = pump_until(pump, [&] { return s.dec->counters().frames_ok >= 400; }, 60000);
  stop = true;
  relay.join();
  // What the relay wrote last reaches the client.
  pump_until(pump, [&] { return s.dec->counters().frames_ok + s.dec->counters().rejected() >= frames_relayed.load(); },
             2000);
  REQUIRE(got_frames);
  const proto::frame_decoder_counters& c = s.dec->counters();
  MESSAGE("relayed " << frames_relayed.load() << " frames, corrupted " << frames_corrupted.load() << "; received ok "
                     << c.frames_ok << ", rejected " << c.rejected() << " (bad CRC " << c.bad_crc << ", COBS "
                     << c.cobs_error << ", truncated " << c.truncated << ", bad length " << c.bad_length << ")");
  CHECK(frames_corrupted.load() > 0);
  // Every corrupted frame was dropped and counted, and only it: the next frame was received.
  CHECK(c.rejected() == frames_corrupted.load());
  CHECK(c.frames_ok + c.rejected() == frames_relayed.load());
  CHECK(alive(h.pid));
  CHECK(h.stop() == 0);
}

TEST_CASE("head: a client that disconnects mid-scan, one that never reads and one joining late leave the others complete") {
  const std::string dir = work_dir("clients");
  head_process h(dir, {"--tcp", "127.0.0.1:0", "--period-us", "3000", "--queue-kb", "64"});
  tcp_reader ref, quitter, sleeper, late;
  ref.connect(h.port);
  quitter.connect(h.port);
  sleeper.connect(h.port, 4096);  // never read: its queue fills, it loses whole frames
  // The quitter leaves in the middle of a scan.
  REQUIRE(pump_until([&] { ref.pump(); quitter.pump(); },
                     [&] { return quitter.s.in_scan && quitter.s.cur.sequences.size() >= 30; }, 30000));
  quitter.c.close();
  quitter.open = false;
  // The late joiner arrives half a scan later.
  REQUIRE(pump_until([&] { ref.pump(); }, [&] { return ref.s.in_scan && ref.s.cur.sequences.size() >= 60; }, 30000));
  late.connect(h.port);
  REQUIRE(pump_until([&] { ref.pump(); late.pump(); }, [&] { return ref.s.scans.size() >= 3 && late.s.scans.size() >= 1; },
                     60000));
  for (const complete_scan& sc : ref.s.scans) check_scan_whole(sc);
  const complete_scan& ls = late.s.scans[0];
  check_scan_whole(ls);
  const complete_scan* rs = find_scan(ref.s, ls.end.scan_id);
  REQUIRE(rs != nullptr);
  CHECK(rs->profile_frames == ls.profile_frames);
  // The late joiner skipped the partial scan it joined: its first complete scan starts later.
  CHECK(ls.end.first_sequence > ref.s.scans[0].end.first_sequence);
  CHECK(alive(h.pid));
  CHECK(h.stop() == 0);
}

bytes command_frame(const bytes& payload) {
  bytes out(proto::max_encoded_frame_bytes(payload.size()));
  const result<std::size_t> n =
      proto::encode_frame(proto::message_type::command, payload.data(), payload.size(), out.data(), out.size());
  REQUIRE(n.has_value());
  out.resize(*n);
  return out;
}

TEST_CASE("head: bad commands get an error reply and change nothing") {
  const std::string dir = work_dir("commands");
  head_process h(dir, {"--tcp", "127.0.0.1:0", "--period-us", "5000", "--exposure-us", "1000"});
  tcp_reader c;
  c.connect(h.port);
  struct probe {
    const char* what;
    bytes payload;
    proto::reply_code want;
  };
  const std::vector<probe> probes = {
      {"unknown code", {1, 0, 0x42, 0}, proto::reply_code::unknown_command},
      {"exposure out of range", {2, 0, 0x03, 0, 5, 0, 0, 0}, proto::reply_code::out_of_range},
      {"truncated head", {3, 0}, proto::reply_code::truncated},
      {"truncated arguments", {4, 0, 0x03, 0, 0xF4}, proto::reply_code::truncated},
      {"trailing bytes", {5, 0, 0x01, 0, 9}, proto::reply_code::malformed},
      {"trigger mode while running", {6, 0, 0x05, 0, 0, 0, 1, 0, 0x10, 0x27, 0, 0}, proto::reply_code::busy},
      {"thresholds out of range", {7, 0, 0x04, 0, 0, 0, 0, 0, 100, 0, 20, 0}, proto::reply_code::out_of_range},
  };
  for (const probe& p : probes) {
    const bytes f = command_frame(p.payload);
    REQUIRE(c.c.send_all(f.data(), f.size(), 2000 * ms) == status::ok);
  }
  auto replies = [&] {
    std::vector<proto::reply_view> r;
    for (const frame_rec& f : c.s.frames)
      if (f.type == proto::message_type::reply) {
        const result<proto::reply_view> v = proto::decode_reply(f.payload(), f.payload_bytes());
        REQUIRE(v.has_value());
        r.push_back(*v);
      }
    return r;
  };
  REQUIRE(pump_until([&] { c.pump(); }, [&] { return replies().size() >= probes.size(); }, 10000));
  const std::vector<proto::reply_view> r = replies();
  for (std::size_t i = 0; i < probes.size(); ++i) {
    INFO(probes[i].what);
    CHECK(r[i].code == probes[i].want);
  }
  // Nothing changed: the exposure in the profiles is still 1000 us, and the head still runs.
  const std::size_t mark = c.s.frames.size();
  std::vector<proto::profile_point> pts(8192);
  auto exposures_after = [&](std::size_t from) {
    std::vector<std::uint32_t> e;
    for (std::size_t i = from; i < c.s.frames.size(); ++i)
      if (c.s.frames[i].type == proto::message_type::profile) {
        const result<proto::profile_header> ph =
            proto::decode_profile(c.s.frames[i].payload(), c.s.frames[i].payload_bytes(), pts.data(), pts.size());
        REQUIRE(ph.has_value());
        e.push_back(ph->exposure_us);
      }
    return e;
  };
  REQUIRE(pump_until([&] { c.pump(); }, [&] { return exposures_after(mark).size() >= 10; }, 10000));
  for (std::uint32_t e : exposures_after(mark)) CHECK(e == 1000);
  // A good command does change it (so the check above can fail).
  const bytes good = command_frame({9, 0, 0x03, 0, 0xBC, 0x02, 0, 0});  // 700 us
  REQUIRE(c.c.send_all(good.data(), good.size(), 2000 * ms) == status::ok);
  REQUIRE(pump_until([&] { c.pump(); }, [&] { return replies().size() > probes.size(); }, 10000));
  CHECK(replies().back().code == proto::reply_code::ok);
  const std::size_t mark2 = c.s.frames.size();
  // Frames captured before the command and still queued keep the exposure they were taken
  // with (at most the frame queue's 64); from the first at 700 us on, every one is.
  REQUIRE(pump_until([&] { c.pump(); },
                     [&] {
                       const std::vector<std::uint32_t> e = exposures_after(mark2);
                       return std::count(e.begin(), e.end(), 700u) >= 5;
                     },
                     10000));
  const std::vector<std::uint32_t> after = exposures_after(mark2);
  const auto first700 = std::find(after.begin(), after.end(), 700u);
  CHECK(first700 - after.begin() <= 64);
  for (auto it = after.begin(); it != first700; ++it) CHECK(*it == 1000);
  for (auto it = first700; it != after.end(); ++it) CHECK(*it == 700);
  CHECK(h.stop() == 0);
}

/// A head started stopped, started by a command once the client is in, run to its end
/// (--max-scans): everything it sent, and its last health message (sent at its exit).
struct whole_run {
  stream s;
  proto::health_message health{};
  std::size_t health_messages = 0;
  int rc = -1;
};

whole_run run_whole(const std::string& dir, std::vector<std::string> extra) {
  extra.insert(extra.end(), {"--tcp", "127.0.0.1:0", "--stopped", "1"});
  head_process h(dir, extra);
  tcp_reader c;
  c.connect(h.port);
  const bytes start = command_frame({1, 0, 0x01, 0});
  REQUIRE(c.c.send_all(start.data(), start.size(), 2000 * ms) == status::ok);
  whole_run out;
  const bool ended = pump_until([&] { c.pump(); }, [&] { return !alive(h.pid) || c.c.disconnected(); }, 120000);
  REQUIRE(ended);
  out.rc = wait_exit(h.pid, 15000);
  h.pid = -1;
  c.pump();
  for (const frame_rec& f : c.s.frames)
    if (f.type == proto::message_type::health) {
      const result<proto::health_message> hm = proto::decode_health(f.payload(), f.payload_bytes());
      REQUIRE(hm.has_value());
      out.health = *hm;
      ++out.health_messages;
    }
  out.s = std::move(c.s);
  return out;
}

/// Profiles received, and the sum of their dropped_frames_before.
std::pair<std::uint64_t, std::uint64_t> profiles_and_lost(const stream& s) {
  std::vector<proto::profile_point> pts(8192);
  std::uint64_t n = 0, lost = 0;
  for (const frame_rec& f : s.frames)
    if (f.type == proto::message_type::profile) {
      const result<proto::profile_header> h = proto::decode_profile(f.payload(), f.payload_bytes(), pts.data(), pts.size());
      REQUIRE(h.has_value());
      ++n;
      lost += h->dropped_frames_before;
    }
  return {n, lost};
}

TEST_CASE("head: a one-frame queue and a fast trigger drop frames; every frame is counted, the balance holds") {
  const std::string dir = work_dir("balance");
  // 10 kHz asked, the chain takes longer than 100 us: the processing is behind, the one-slot
  // queue is often full and the acquisition drops frames (it does not wait).
  const whole_run r = run_whole(dir, {"--period-us", "100", "--frame-queue", "1", "--max-scans", "3",
                                      "--analysis-wait-frames", "0", "--health-ms", "100"});
  CHECK(r.rc == 0);
  REQUIRE(r.health_messages >= 1);
  const proto::health_message& h = r.health;
  const std::uint64_t fps = 120;  // the straight bead's scan
  CHECK(h.frames_captured == 3 * fps);  // three whole scans captured, lost frames included
  CHECK(h.balanced());
  CHECK(h.frames_in_flight() == 0);
  CHECK(h.dropped_queue_full > 0);
  CHECK(h.frame_queue_capacity == 1);
  CHECK(h.edge_timeouts == 0);
  CHECK(h.frames_captured == h.frames_processed + h.frames_dropped);
  CHECK(h.frames_queued == h.frames_processed + h.dropped_chain + h.dropped_unsent);
  CHECK(h.frames_captured == h.frames_queued + h.dropped_source + h.dropped_unreadable + h.dropped_queue_full);
  // The receiver's own count: a profile per queued frame, and the frames the profiles say were
  // lost before them are the acquisition's drops (the last scan's lost tail excepted).
  const auto [profiles, lost] = profiles_and_lost(r.s);
  CHECK(profiles == h.frames_queued);
  CHECK(lost <= h.dropped_source + h.dropped_unreadable + h.dropped_queue_full);
  // The frames lost after the last queued one are in no profile: they are the last
  // sequences of the three scans' range that no profile carries.
  std::uint32_t last_sequence = 0;
  {
    std::vector<proto::profile_point> pts(8192);
    for (const frame_rec& f : r.s.frames)
      if (f.type == proto::message_type::profile) {
        const result<proto::profile_header> ph = proto::decode_profile(f.payload(), f.payload_bytes(), pts.data(), pts.size());
        REQUIRE(ph.has_value());
        last_sequence = std::max(last_sequence, ph->sequence);
      }
  }
  CHECK(lost + (3 * fps - 1 - last_sequence) == h.dropped_source + h.dropped_unreadable + h.dropped_queue_full);
  // Every scan with a frame processed ended (measured or not); a scan lost whole is in no
  // message but its frames are counted.
  std::size_t ends = 0;
  for (const frame_rec& f : r.s.frames) ends += f.type == proto::message_type::scan_end;
  CHECK(ends >= 1);
  CHECK(ends == h.scans_measured + h.scans_unmeasured);
}

// The simulator rendering each frame live (milliseconds a frame) under a 100 us free-run timer:
// every wake-up is far more than the timer's catch-up (16 ticks, 1.6 ms) behind, so the ticks
// it cannot make are skipped, counted and sent in health; they are not frames, so no frame is
// dropped and the scan is whole. A pitch of 2 mm: 12 frames a scan.
TEST_CASE("head: a live-rendered simulator under a fast timer: its skipped ticks reach the host, no frame lost") {
  const std::string dir = work_dir("ticks_skipped");
  const whole_run r = run_whole(dir, {"--period-us", "100", "--sim-prerender", "0", "--sim-pitch-mm", "2",
                                      "--max-scans", "1", "--health-ms", "100"});
  CHECK(r.rc == 0);
  REQUIRE(r.health_messages >= 1);
  const proto::health_message& h = r.health;
  REQUIRE(h.frames_captured >= 2);
  // Each render takes longer than 16 periods (1.6 ms): at least (frames - 1) renders' worth.
  CHECK(h.ticks_skipped >= h.frames_captured - 1);
  CHECK(h.frames_dropped == 0);
  CHECK(h.balanced());
  CHECK(h.edge_timeouts == 0);
  const auto [profiles, lost] = profiles_and_lost(r.s);
  CHECK(profiles == h.frames_captured);
  CHECK(lost == 0);
}

TEST_CASE("head: no frame is lost while the end-of-scan analysis runs") {
  const std::string dir = work_dir("no_loss");
  // 250 Hz: the chain keeps up (also in a sanitized build); each scan's analysis (about
  // 100 ms, 25 frames) runs while the next scan is captured, and the processing never waits.
  const whole_run r = run_whole(dir, {"--period-us", "4000", "--max-scans", "3", "--analysis-wait-frames", "0"});
  CHECK(r.rc == 0);
  REQUIRE(r.health_messages >= 1);
  const proto::health_message& h = r.health;
  CHECK(h.frames_captured == 360);
  CHECK(h.frames_dropped == 0);
  CHECK(h.balanced());
  CHECK(h.frames_processed == 360);
  // The scans: every sequence.
  REQUIRE(r.s.scans.size() == 3);
  for (const complete_scan& sc : r.s.scans) check_scan_whole(sc);
  std::size_t scan1_profiles_before_end0 = 0;
  std::vector<proto::profile_point> pts(8192);
  for (const frame_rec& f : r.s.frames) {
    if (f.type == proto::message_type::scan_end) {
      const result<proto::scan_end_message> e = proto::decode_scan_end(f.payload(), f.payload_bytes());
      REQUIRE(e.has_value());
      if (e->scan_id == 0) break;
    } else if (f.type == proto::message_type::profile) {
      const result<proto::profile_header> ph = proto::decode_profile(f.payload(), f.payload_bytes(), pts.data(), pts.size());
      REQUIRE(ph.has_value());
      if (ph->sequence >= 120) ++scan1_profiles_before_end0;
    }
  }
  // Whether the analysis outlasted the first frames of the next scan depends on its speed (a
  // few ms since the analysis work): only reported. The session test holds an analysis while
  // the next scan's frames go through (scan_session_test.cpp).
  MESSAGE("profiles of scan 1 before scan 0's end: " << scan1_profiles_before_end0);
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs the head to completion with stderr into a file; its exit status (-1 on timeout).
int run_head(const std::string& dir, const std::vector<std::string>& args, std::string& err_text) {
  std::vector<std::string> a = {RIDGELINE_HEAD_PATH};
  a.insert(a.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (const std::string& x : a) argv.push_back(const_cast<char*>(x.c_str()));
  argv.push_back(nullptr);
  const std::string err_path = dir + "/stderr.txt";
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  REQUIRE(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&fa);
  const int rc = wait_exit(pid, 60000);
  err_text = read_text(err_path);
  return rc;
}

// A preview picture of the simulator's straight bead: a valid PNG of bounded size, the bead
// outlined and labelled, the ground (tilted in the raw map) one colour at both ends.
void check_preview_png(const std::string& path) {
  INFO(path);
  const preview_test::png_image img = preview_test::read_png(read_text(path));
  REQUIRE_MESSAGE(img.error.empty(), img.error);
  CHECK(img.width_px <= 1200);
  const preview_test::preview_look l = preview_test::look_at(img);
  CHECK(l.outline_px > 100);
  CHECK(l.text_px > 500);
  REQUIRE(l.ground_left >= 0);
  MESSAGE("ground colour index at the ends: " << l.ground_left << ", " << l.ground_right);
  CHECK(std::abs(l.ground_left - l.ground_right) <= 6);
  CHECK(l.ground_left <= 30);
}

TEST_CASE("ridgeline-head --preview-dir: a picture per scan; one that cannot be written is reported, not fatal") {
  const std::string dir = work_dir("head_preview");
  std::string err;
  const std::string pics = dir + "/pics/deeper";
  CHECK(run_head(dir, {"--source", "sim", "--sim-prerender", "1", "--period-us", "1000", "--max-scans", "2",
                       "--preview-dir", pics, "--quiet", "1"}, err) == 0);
  CHECK(err.find("preview") == std::string::npos);
  check_preview_png(pics + "/scan_0.png");
  // Scan 1 has a picture when it was measured (on a busy machine its analysis may find the
  // one of scan 0 still running: then it goes out unmeasured, without a picture).
  struct stat st{};
  if (::stat((pics + "/scan_1.png").c_str(), &st) == 0) check_preview_png(pics + "/scan_1.png");
  // A directory that cannot be created: the scan's failure on stderr, the head runs on to its end.
  CHECK(run_head(dir, {"--source", "sim", "--sim-prerender", "1", "--period-us", "1000", "--max-scans", "1",
                       "--preview-dir", "/proc/no-such-dir", "--quiet", "1"}, err) == 0);
  CHECK(err.find("preview of scan 0 not written: /proc/no-such-dir") != std::string::npos);
  CHECK(err.find("previews: 0 written, ") != std::string::npos);
  CHECK(run_head(dir, {"--preview-dir", ""}, err) == 2);
}

TEST_CASE("ridgeline-head: --help, usage errors, the configuration file and flags over it, SIGINT") {
  const std::string dir = work_dir("cli");
  std::string err;
  CHECK(run_head(dir, {"--help"}, err) == 0);
  CHECK(run_head(dir, {"--period-us", "5"}, err) == 2);
  CHECK(err.find("period-us: expected an integer in 100..10000000, got '5'") != std::string::npos);
  CHECK(run_head(dir, {"--reflection-side", "below"}, err) == 2);
  CHECK(err.find("reflection-side: expected none, after, before or auto, got 'below'") != std::string::npos);
  CHECK(run_head(dir, {"--material", "glass"}, err) == 2);
  CHECK(err.find("material: expected opaque or transparent, got 'glass'") != std::string::npos);
  CHECK(run_head(dir, {"--policy", "brightest"}, err) == 2);
  CHECK(err.find("policy: expected best, strongest, first, last, nearest or leading-edge, got 'brightest'") !=
        std::string::npos);
  CHECK(run_head(dir, {"--centre", "middle"}, err) == 2);
  CHECK(err.find("centre: expected cog, peak, two or robust, got 'middle'") != std::string::npos);
  CHECK(run_head(dir, {"--profile-format", "zx"}, err) == 2);
  CHECK(err.find("profile-format: expected xz or z, got 'zx'") != std::string::npos);
  CHECK(run_head(dir, {"--z-pitch-um", "-1"}, err) == 2);
  CHECK(err.find("z-pitch-um: expected an integer in 0..1000000, got '-1'") != std::string::npos);
  // 105.6 mm of platform in 10 um samples: more than a profile holds.
  CHECK(run_head(dir, {"--profile-format", "z", "--z-pitch-um", "10", "--max-scans", "1"}, err) == 1);
  CHECK(err.find("samples of 10 um, at most") != std::string::npos);
  CHECK(run_head(dir, {"--rt-priority", "100"}, err) == 2);
  CHECK(err.find("rt-priority: expected an integer in 0..99, got '100'") != std::string::npos);
  CHECK(run_head(dir, {"--no-such", "1"}, err) == 2);
  CHECK(err.find("unknown key 'no-such'") != std::string::npos);
  {
    std::ofstream bad(dir + "/bad.conf");
    bad << "# a comment\nsource = sim\n\nperiod-us = fast\n";
  }
  CHECK(run_head(dir, {"--config", dir + "/bad.conf"}, err) == 2);
  CHECK(err.find("bad.conf: line 4: period-us: expected an integer") != std::string::npos);
  CHECK(run_head(dir, {"--serial", "/nonexistent/tty"}, err) == 1);
  CHECK(err.find("/nonexistent/tty") != std::string::npos);
  // A configuration file runs the head; the flag after it overrides its max-scans.
  {
    std::ofstream good(dir + "/good.conf");
    good << "source = sim   # the simulator\nsim-prerender = yes\nperiod-us = 1000\nmax-scans = 5\n"
            "tcp = 127.0.0.1:0\nmaterial = transparent\nsim-reflection = 0.5\ndatum-ring-cells = 3\ncentre = peak\n"
            "profile-format = z\nz-pitch-um = 150\n";
  }
  CHECK(run_head(dir, {"--config", dir + "/good.conf", "--max-scans", "1"}, err) == 0);
  CHECK(err.find("scan 0: 120 profiles") != std::string::npos);
  CHECK(err.find("scan 1:") == std::string::npos);
  // SIGINT ends a running head cleanly, as SIGTERM does.
  head_process h(dir, {"--tcp", "127.0.0.1:0"});
  tcp_reader c;
  c.connect(h.port);
  REQUIRE(pump_until([&] { c.pump(); }, [&] { return c.s.frames.size() >= 5; }, 20000));
  kill(h.pid, SIGINT);
  CHECK(wait_exit(h.pid, 15000) == 0);
  h.pid = -1;
  // Every frame that reached the client is whole: nothing rejected after the head closed.
  c.pump();
  CHECK(c.s.dec->counters().rejected() == 0);
}

#if defined(RIDGELINE_CLI_PATH)

double json_number(const std::string& text, const std::string& key) {
  const std::size_t k = text.find("\"" + key + "\":");
  REQUIRE(k != std::string::npos);
  return std::strtod(text.c_str() + k + key.size() + 3, nullptr);
}

void check_receive_output(const std::string& out) {
  for (const char* f : {"profiles.csv", "profiles.bin", "depth.pgm", "depth.json", "preview.png", "results.json"}) {
    struct stat st{};
    INFO(f);
    CHECK(::stat((out + "/scan_0/" + f).c_str(), &st) == 0);
    CHECK(st.st_size > 0);
  }
  const std::string j = read_text(out + "/scan_0/results.json");
  const double measured = json_number(j, "volume_mm3");
  const double truth = json_number(j, "true_volume_mm3");
  MESSAGE("ridgeline receive: measured " << measured << " mm3, true " << truth << " mm3");
  REQUIRE(truth > 0.0);
  // The straight bead through the whole chain: within 3 % (tests/sim/scan_volume_test.cpp).
  CHECK(std::fabs(measured - truth) / truth < 0.03);
  CHECK(json_number(j, "profiles_received") == json_number(j, "frame_count"));
  CHECK(json_number(j, "sequence_gaps") == 0);
  check_preview_png(out + "/scan_0/preview.png");
  // ... while the map as built (depth.pgm, before levelling) is tilted: its ground's median
  // height differs between the left and the right quarter (the substrate's 0.3 degrees).
  ridgeline::io::depth_map_data m;
  REQUIRE(ridgeline::io::read_depth_map_dir(out + "/scan_0", m).ok());
  std::vector<std::int32_t> left, right;
  for (std::int32_t j = 0; j < m.height_cells; ++j)
    for (std::int32_t i = 0; i < m.width_cells; ++i) {
      const std::int32_t z = m.heights_um[static_cast<std::size_t>(j * m.width_cells + i)];
      if (z == ridgeline::depth_invalid_um) continue;
      if (i < m.width_cells / 4) left.push_back(z);
      if (i >= 3 * m.width_cells / 4) right.push_back(z);
    }
  REQUIRE((left.size() > 100 && right.size() > 100));
  std::nth_element(left.begin(), left.begin() + static_cast<std::ptrdiff_t>(left.size() / 2), left.end());
  std::nth_element(right.begin(), right.begin() + static_cast<std::ptrdiff_t>(right.size() / 2), right.end());
  const std::int32_t tilt_um = right[right.size() / 2] - left[left.size() / 2];
  MESSAGE("raw map: ground right minus left quarter " << tilt_um << " um");
  CHECK(std::abs(tilt_um) > 100);
}

TEST_CASE("ridgeline receive over TCP: one scan, every file, the volume within 3 % of the simulator's") {
  const std::string dir = work_dir("receive_tcp");
  head_process h(dir, {"--tcp", "127.0.0.1:0", "--period-us", "4000"});
  const pid_t r = spawn({RIDGELINE_CLI_PATH, "receive", "--tcp", "127.0.0.1:" + std::to_string(h.port), "--out",
                         dir + "/out", "--timeout-s", "60", "--command", "read-version"},
                        dir + "/stdout.txt");
  REQUIRE(wait_exit(r, 90000) == 0);
  const std::string so = read_text(dir + "/stdout.txt");
  CHECK(so.find("reply to read_version (id 1): ok") != std::string::npos);
  CHECK(so.find("true volume") != std::string::npos);
  check_receive_output(dir + "/out");
  CHECK(h.stop() == 0);
}

TEST_CASE("head --source folder: frames of `ridgeline scan --write-frames` replayed through the process, measured as scan measures them") {
  const std::string dir = work_dir("folder");
  // The frames and their calibration: the simulator's straight bead, 120 frames of 640 x 480.
  const pid_t sc = spawn({RIDGELINE_CLI_PATH, "scan", "--simulate", "straight", "--pitch-mm", "0.2", "--write-frames",
                          "--out", dir + "/scan"},
                         dir + "/scan_stdout.txt");
  REQUIRE(wait_exit(sc, 120000) == 0);
  const std::string report = read_text(dir + "/scan/report.json");
  const double frames = json_number(report, "frames");
  REQUIRE(frames == 120);
  // Stopped until receive's start, so that receive sees the first pass whole; the folder is
  // replayed in a loop, one scan per pass. (The flags after head_process's own override its
  // --source sim.)
  head_process h(dir, {"--source", "folder:" + dir + "/scan/frames", "--calib", dir + "/scan/frames/calibration.json",
                       "--pitch-mm", "0.2", "--period-us", "2000", "--tcp", "127.0.0.1:0", "--stopped", "1"});
  const pid_t r = spawn({RIDGELINE_CLI_PATH, "receive", "--tcp", "127.0.0.1:" + std::to_string(h.port), "--out",
                         dir + "/out", "--timeout-s", "60", "--command", "start"},
                        dir + "/stdout.txt");
  REQUIRE(wait_exit(r, 90000) == 0);
  const std::string j = read_text(dir + "/out/scan_0/results.json");
  CHECK(json_number(j, "frame_count") == frames);
  CHECK(json_number(j, "profiles_received") == frames);
  CHECK(json_number(j, "sequence_gaps") == 0);
  CHECK(j.find("\"trigger\": \"free-run\"") != std::string::npos);
  // Every point scan mapped is in the profiles (profiles.csv: one line per valid point).
  std::ifstream csv(dir + "/out/scan_0/profiles.csv");
  std::string line;
  double points = -1;  // the header line
  while (std::getline(csv, line)) ++points;
  CHECK(points == json_number(report, "points_mapped"));
  CHECK(points > 0.9 * 640 * frames);
  // The same map geometry, and the head's volume and area those of scan on the same frames: the
  // head builds its map from the profiles as sent (1 um counts), scan from the unrounded points,
  // so they agree to the rounding (measured: 0.02 %), not bit for bit.
  CHECK(json_number(j, "x0_um") == json_number(report, "x0_um"));
  CHECK(json_number(j, "width_cells") == json_number(report, "width_cells"));
  CHECK(json_number(j, "height_cells") == frames);
  const double v_head = json_number(j, "volume_mm3"), v_scan = json_number(report, "total_volume_mm3");
  const double a_head = json_number(j, "area_mm2"), a_scan = json_number(report, "total_area_mm2");
  const double truth = json_number(report, "true_total_volume_mm3");
  MESSAGE("folder replay: head " << v_head << " mm3, " << a_head << " mm2; scan " << v_scan << " mm3, " << a_scan
                                 << " mm2; true " << truth << " mm3");
  CHECK(std::fabs(v_head - v_scan) / v_scan < 0.002);
  CHECK(std::fabs(a_head - a_scan) / a_scan < 0.002);
  CHECK(std::fabs(v_head - truth) / truth < 0.03);
  // The next pass is the same scan again: a later client gets it whole, every profile's points
  // the same as the first pass's (only the sequences and timestamps move on).
  tcp_reader c;
  c.connect(h.port);
  REQUIRE(pump_until([&] { c.pump(); }, [&] { return !c.s.scans.empty(); }, 60000));
  const complete_scan& again = c.s.scans[0];
  check_scan_whole(again);
  CHECK(again.end.frame_count == frames);
  CHECK(again.end.scan_id > 0);
  std::vector<proto::profile_point> pts(8192);
  double points_again = 0;
  for (const bytes& f : again.profile_frames) {
    const result<proto::profile_header> ph = proto::decode_profile(f.data() + proto::frame_header_bytes,
                                                                   f.size() - proto::frame_overhead_bytes, pts.data(), pts.size());
    REQUIRE(ph.has_value());
    for (std::uint16_t i = 0; i < ph->point_count; ++i) points_again += pts[i].valid();
  }
  CHECK(points_again == points);
  CHECK(h.stop() == 0);
}

TEST_CASE("ridgeline receive --serial: through a pty relay, commands and one scan") {
  const std::string dir = work_dir("receive_serial");
  pty head_side, client_side;
  head_process h(dir, {"--serial", head_side.slave, "--period-us", "4000"});
  std::atomic<bool> stop{false};
  std::thread relay([&] {
    std::uint8_t buf[8192];
    while (!stop.load()) {
      pollfd p[2] = {{head_side.master, POLLIN, 0}, {client_side.master, POLLIN, 0}};
      if (::poll(p, 2, 10) <= 0) continue;
      for (int k = 0; k < 2; ++k) {
        if (!(p[k].revents & POLLIN)) continue;
        const ssize_t n = ::read(p[k].fd, buf, sizeof buf);
        if (n <= 0) continue;
        const int to = k == 0 ? client_side.master : head_side.master;
        ssize_t off = 0;
        const std::int64_t end = monotonic_now_ns() + 1000 * ms;
        while (off < n && monotonic_now_ns() < end && !stop.load()) {
          const ssize_t w = ::write(to, buf + off, static_cast<std::size_t>(n - off));
          if (w > 0) off += w;
          else ::usleep(500);  // nobody reads yet: what does not fit within 1 s is lost
        }
      }
    }
  });
  const pid_t r = spawn({RIDGELINE_CLI_PATH, "receive", "--serial", client_side.slave, "--out", dir + "/out",
                         "--timeout-s", "60", "--command", "read-version"},
                        dir + "/stdout.txt");
  const int rc = wait_exit(r, 90000);
  stop = true;
  relay.join();
  REQUIRE(rc == 0);
  CHECK(read_text(dir + "/stdout.txt").find("reply to read_version (id 1): ok") != std::string::npos);
  check_receive_output(dir + "/out");
  CHECK(h.stop() == 0);
}

#endif

// ---------------------------------------------------------------------------------------------
// Bit depths end to end: a folder of 16-bit PGMs, bad folders.
// ---------------------------------------------------------------------------------------------

/// The volume of "scan 0: ... mm3" on the head's stderr (-1 when absent).
double scan0_volume_mm3(const std::string& err) {
  const std::size_t k = err.find("scan 0: ");
  if (k == std::string::npos) return -1.0;
  const std::size_t r = err.find("region(s), ", k);
  if (r == std::string::npos) return -1.0;
  return std::strtod(err.c_str() + r + 11, nullptr);
}

TEST_CASE("ridgeline-head --source folder: 16-bit PGMs of a simulated scan are measured; mixed folders exit 1") {
  const std::string dir = work_dir("folder16");
  const std::string frames = dir + "/frames";
  ::mkdir(frames.c_str(), 0777);
  std::string err;
  CHECK(run_head(dir, {"--sim-bits", "9"}, err) == 2);
  CHECK(err.find("sim-bits: expected 8, 10, 12 or 16, got '9'") != std::string::npos);
  CHECK(run_head(dir, {"--pixel-format", "RGB3"}, err) == 2);
  CHECK(err.find("pixel-format: expected GREY, Y10, Y12, Y16 or auto, got 'RGB3'") != std::string::npos);
  // The simulator's scan at 16 bits, written as PGMs of maxval 65535, and its exact calibration.
  head::head_options o;
  o.sim_bits = 16;
  o.sim_pitch_mm = 1.0;  // 25 frames, 15 MB of PGMs
  head::sim_source sim;
  REQUIRE(sim.open(o).ok());
  REQUIRE(sim.start() == status::ok);
  const std::int32_t n = sim.frames_per_scan();
  for (std::int32_t k = 0; k < n; ++k) {
    port::frame_info info;
    head::head_frame f;
    REQUIRE(sim.next_frame(0, info, f) == status::ok);
    REQUIRE(f.wide);
    REQUIRE(io::write_pgm_file(frames + "/frame_" + std::to_string(k) + ".pgm", f.image16, 65535).ok());
  }
  REQUIRE(io::write_calibration_blob_file(dir + "/cal.bin", sim::exact_sensor_calibration(sim.setup().scene)).ok());
  CHECK(run_head(dir, {"--source", "folder:" + frames, "--calib", dir + "/cal.bin", "--pitch-mm", "1.0",
                       "--period-us", "1000", "--max-scans", "1", "--tcp", "127.0.0.1:0"},
                 err) == 0);
  INFO(err);
  CHECK(err.find("scan 0: " + std::to_string(n) + " profiles") != std::string::npos);
  const double v = scan0_volume_mm3(err);
  MESSAGE("16-bit folder: " << v << " mm3, true " << sim.true_volume_mm3() << " mm3");
  CHECK(std::fabs(v - sim.true_volume_mm3()) / sim.true_volume_mm3() < 0.03);

  // One 8-bit frame among them: exit 1, naming it.
  {
    std::vector<std::uint8_t> p(640 * 480, 10);
    REQUIRE(io::write_pgm_file(frames + "/frame_3.pgm", image_view<std::uint8_t>(p.data(), 640, 480, 640, 8), 255).ok());
  }
  CHECK(run_head(dir, {"--source", "folder:" + frames, "--calib", dir + "/cal.bin", "--max-scans", "1"}, err) == 1);
  CHECK(err.find(frames + "/frame_3.pgm: 8-bit (maxval 255)") != std::string::npos);
  CHECK(err.find("same depth") != std::string::npos);
  // One of another size: exit 1, naming it.
  {
    std::vector<std::uint16_t> p(320 * 480, 1000);
    REQUIRE(io::write_pgm_file(frames + "/frame_3.pgm", image_view<std::uint16_t>(p.data(), 320, 480, 320, 16), 65535)
                .ok());
  }
  CHECK(run_head(dir, {"--source", "folder:" + frames, "--calib", dir + "/cal.bin", "--max-scans", "1"}, err) == 1);
  CHECK(err.find(frames + "/frame_3.pgm: 320 x 480 px") != std::string::npos);
  CHECK(err.find("same size") != std::string::npos);
  REQUIRE(std::system(("rm -rf '" + frames + "'").c_str()) == 0);  // 15 MB
  // Frames of one size, but not the calibration's: exit 1, both sizes named.
  ::mkdir(frames.c_str(), 0777);
  for (int k = 0; k < 2; ++k) {
    std::vector<std::uint16_t> p(320 * 240, 1000);
    REQUIRE(io::write_pgm_file(frames + "/frame_" + std::to_string(k) + ".pgm",
                               image_view<std::uint16_t>(p.data(), 320, 240, 320, 16), 4095)
                .ok());
  }
  CHECK(run_head(dir, {"--source", "folder:" + frames, "--calib", dir + "/cal.bin", "--max-scans", "1"}, err) == 1);
  CHECK(err.find("the source's frames are 320 x 240 px, the calibration's image 640 x 480") != std::string::npos);
}

#if defined(RIDGELINE_CLI_PATH)
TEST_CASE("ridgeline-head --sim-bits 12: thresholds in 12-bit DN, one scan through ridgeline receive within 3 %") {
  const std::string dir = work_dir("sim12");
  head_process h(dir, {"--sim-bits", "12", "--sim-pitch-mm", "1.0", "--tcp", "127.0.0.1:0", "--period-us", "2000"});
  tcp_reader c;
  c.connect(h.port);
  // max_level_dn is 4095: K 4096 is out of range, K 300 (above 8 bits' 255) and a saturation
  // level of 4095 are taken.
  const bytes too_high = command_frame({1, 0, 0x04, 0, 0x00, 0x10, 0, 0, 100, 0, 20, 0});
  const bytes k300 = command_frame({2, 0, 0x04, 0, 0x2C, 0x01, 0xFF, 0x0F, 100, 0, 20, 0});
  REQUIRE(c.c.send_all(too_high.data(), too_high.size(), 2000 * ms) == status::ok);
  REQUIRE(c.c.send_all(k300.data(), k300.size(), 2000 * ms) == status::ok);
  std::vector<proto::reply_view> replies;
  REQUIRE(pump_until(
      [&] {
        c.pump();
        replies.clear();
        for (const frame_rec& f : c.s.frames)
          if (f.type == proto::message_type::reply) {
            const result<proto::reply_view> v = proto::decode_reply(f.payload(), f.payload_bytes());
            REQUIRE(v.has_value());
            replies.push_back(*v);
          }
      },
      [&] { return replies.size() >= 2; }, 10000));
  CHECK(replies[0].code == proto::reply_code::out_of_range);
  CHECK(replies[1].code == proto::reply_code::ok);
  const pid_t r = spawn({RIDGELINE_CLI_PATH, "receive", "--tcp", "127.0.0.1:" + std::to_string(h.port), "--out",
                         dir + "/out", "--timeout-s", "60"},
                        dir + "/stdout.txt");
  REQUIRE(wait_exit(r, 90000) == 0);
  check_receive_output(dir + "/out");
  CHECK(h.stop() == 0);
}
#endif

}  // namespace ridgeline_test_head_e2e
