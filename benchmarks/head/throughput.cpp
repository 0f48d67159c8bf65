// bench_head: the whole head in-process on the simulator: acquisition thread -> frame queue ->
// processing (extraction, mapping, depth map, profile encoding) -> tcp_server -> a loopback
// client, the end-of-scan analysis on its own thread. Per case: profiles per second received,
// frame-to-received-profile latency (p50 / p99; the profile's timestamp is the frame's
// CLOCK_MONOTONIC time), the drops per stage (the source, the full frame queue, the chain) and
// those while an analysis ran, scans measured, heap allocations in the steady state, CPU per
// profile (whole process, the client included). Cases: the default 640 x 480 simulator at
// 5 kHz and the 1280 x 256 window (sim::roi_calib_scene) at 10 kHz, one scan replayed
// (pre-rendered: the source costs nothing), the straight bead and a second part (annular),
// the 1280 px cases also with --rt-priority 10 (the acquisition at SCHED_FIFO 10, the processing at 9);
// then the 640 x 480 simulator at 5 kHz through `ridgeline receive` as a process, and one
// live-rendered scan for the simulator's render time.
#include <time.h>

#include <stdlib.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../common/alloc_counter.hpp"
#include "ridgeline/head/head.hpp"
#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/proto/protocol.hpp"

namespace {

using namespace ridgeline;

std::int64_t cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

struct run_result {
  std::uint64_t profiles = 0;
  double seconds = 0.0, p50_us = 0.0, p99_us = 0.0, bytes_per_profile = 0.0, cpu_us_per_profile = 0.0;
  double render_ms_per_frame = 0.0, chain_us_per_frame = 0.0, send_us_per_frame = 0.0, finish_ms_per_scan = 0.0;
  head::head_counters k{};
  long long steady_allocations = 0;     // heap allocations between the first and the last scan end
  std::uint64_t steady_profiles = 0;     // profiles in that span
  bool ok = false;
};

struct run_case {
  const char* name;
  std::int32_t width_px, height_px;
  const char* part;
  std::uint32_t period_us;
  bool prerender;
  std::int64_t scans;
  bool quick;  ///< run under --quick (CTest) too
  std::uint32_t rt_priority = 0;  ///< head_options::rt_priority (0: the acquisition at normal priority)
};

run_result run(const run_case& rc) {
  run_result out;
  head::head_options o;
  o.source = "sim";
  o.sim_prerender = rc.prerender;
  o.sim_width_px = rc.width_px;
  o.sim_height_px = rc.height_px;
  o.sim_part = rc.part;
  o.tcp = "127.0.0.1:0";
  o.period_us = rc.period_us;
  o.max_scans = rc.scans;
  o.rt_priority = rc.rt_priority;
  o.start_stopped = true;  // started once the client is in: it sees every frame
  o.quiet = true;
  head::head h;
  const io::outcome r = h.open(o);
  if (!r.ok()) {
    std::fprintf(stderr, "bench_head: %s\n", r.error.c_str());
    return out;
  }
  port::tcp_client c;
  if (!c.connect("127.0.0.1", h.tcp_port(), 5000000000LL).ok()) return out;
  std::atomic<bool> stop{false};
  std::thread t([&] { (void)h.run(stop, 2000); });
  {
    proto::command start;
    start.code = proto::command_code::start;
    start.command_id = 1;
    std::uint8_t f[64];
    const result<std::size_t> n = proto::encode_command(start, f, sizeof f);
    if (!n || c.send_all(f, *n, 2000000000LL) != status::ok) {
      stop = true;
      t.join();
      return out;
    }
  }
  const std::int64_t cpu0 = cpu_ns(), t0 = port::monotonic_now_ns();
  auto dec = std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<proto::profile_point> pts(8192);
  std::vector<double> lat_us;
  lat_us.reserve(1000000);
  std::uint64_t scan_ends = 0;
  long long alloc_mark = 0;
  std::size_t profiles_mark = 0;
  std::int64_t first_ns = 0, last_ns = 0;
  std::vector<std::uint8_t> buf(1 << 16);
  const std::int64_t deadline = t0 + 600LL * 1000000000LL;
  while (scan_ends < static_cast<std::uint64_t>(rc.scans) && port::monotonic_now_ns() < deadline) {
    std::size_t got = 0;
    const status s = c.read(buf.data(), buf.size(), 100000000LL, got);
    if (s != status::ok) {
      if (c.disconnected()) break;
      continue;
    }
    const std::int64_t now = port::monotonic_now_ns();
    dec->feed(buf.data(), got, [&](const proto::frame_view& f) {
      if (f.type == proto::message_type::profile) {
        const result<proto::profile_header> ph = proto::decode_profile(f, pts.data(), pts.size());
        if (!ph) return;
        lat_us.push_back(static_cast<double>(now - static_cast<std::int64_t>(ph->timestamp_ns)) * 1e-3);
        if (first_ns == 0) first_ns = now;
        last_ns = now;
      } else if (f.type == proto::message_type::scan_end) {
        ++scan_ends;
        // Steady state: from the first scan end on (setup and the first connection are done).
        const long long a = bench::heap_allocations.load();
        if (scan_ends == 1) {
          alloc_mark = a;
          profiles_mark = lat_us.size();
        } else {
          out.steady_allocations = a - alloc_mark;
          out.steady_profiles = lat_us.size() - profiles_mark;
        }
      }
    });
  }
  t.join();  // the head ends by itself after max_scans
  const std::int64_t cpu1 = cpu_ns();
  const head::head_counters& k = h.counters();
  out.k = k;
  if (lat_us.size() < 2) return out;
  std::sort(lat_us.begin(), lat_us.end());
  out.profiles = lat_us.size();
  out.seconds = static_cast<double>(last_ns - first_ns) * 1e-9;
  out.p50_us = lat_us[lat_us.size() / 2];
  out.p99_us = lat_us[std::min(lat_us.size() - 1, lat_us.size() * 99 / 100)];
  out.bytes_per_profile = static_cast<double>(k.profile_bytes) / static_cast<double>(k.profiles_sent);
  out.cpu_us_per_profile = static_cast<double>(cpu1 - cpu0) * 1e-3 / static_cast<double>(out.profiles);
  const double frames = static_cast<double>(std::max<std::uint64_t>(k.frames, 1));
  out.render_ms_per_frame = static_cast<double>(k.render_ns) * 1e-6 / frames;
  // Per frame the processing took (a frame dropped at the full queue never reached the chain).
  const double processed = static_cast<double>(std::max<std::uint64_t>(k.frames_processed + k.frames_failed, 1));
  out.chain_us_per_frame = static_cast<double>(k.chain_ns) * 1e-3 / processed;
  out.send_us_per_frame = static_cast<double>(k.send_ns) * 1e-3 / processed;
  const std::uint64_t analysed = k.scans_measured + k.scans_unmeasured - k.scans_analysis_busy;
  out.finish_ms_per_scan = analysed ? static_cast<double>(k.finish_ns) * 1e-6 / static_cast<double>(analysed) : 0.0;
  out.ok = true;
  return out;
}

#if defined(RIDGELINE_CLI_PATH)
/// The head in-process, `ridgeline receive` as a process saving every scan: profiles per second
/// the head sent while receive took them all (receive's "N profiles (M missing)" lines).
struct receive_result {
  double profiles_per_s = 0.0;
  std::uint64_t profiles_saved = 0, missing = 0, link_dropped = 0;
  head::head_counters k{};
  bool ok = false;
};

receive_result run_receive(std::uint32_t period_us, std::int64_t scans, std::int64_t saved_scans, std::uint32_t rt_priority) {
  receive_result out;
  head::head_options o;
  o.source = "sim";
  o.sim_prerender = true;
  o.tcp = "127.0.0.1:0";
  o.period_us = period_us;
  o.rt_priority = rt_priority;
  o.max_scans = scans;
  o.start_stopped = true;
  o.quiet = true;
  head::head h;
  if (!h.open(o).ok()) return out;
  char dir[] = "/tmp/bench_head_receive_XXXXXX";
  if (mkdtemp(dir) == nullptr) return out;
  const std::string cmd = std::string(RIDGELINE_CLI_PATH) + " receive --tcp 127.0.0.1:" + std::to_string(h.tcp_port()) +
                          " --out " + dir + "/out --quiet --timeout-s 120 --command start --scans " +
                          std::to_string(saved_scans) + " > " + dir + "/stdout.txt 2>&1";
  std::atomic<bool> stop{false};
  std::int64_t t0 = 0, t1 = 0;
  std::thread t([&] {
    t0 = port::monotonic_now_ns();
    (void)h.run(stop, 5000);
    t1 = port::monotonic_now_ns();
  });
  const int rc = std::system(cmd.c_str());
  t.join();  // the head ends by itself after max_scans
  out.k = h.counters();
  std::FILE* f = std::fopen((std::string(dir) + "/stdout.txt").c_str(), "r");
  if (f != nullptr) {
    char line[1024];
    while (std::fgets(line, sizeof line, f) != nullptr) {
      unsigned id = 0;
      unsigned long long n = 0, m = 0;
      if (std::sscanf(line, "scan %u: %llu profiles (%llu missing)", &id, &n, &m) == 3) {
        out.profiles_saved += n;
        out.missing += m;
      }
    }
    std::fclose(f);
  }
  (void)std::system((std::string("rm -rf ") + dir).c_str());
  out.link_dropped = 0;
  // From the first profile sent to the last: the head's run also holds receive's start (a
  // process, its connection and command) and the last scan's analysis, which are no rate.
  const std::int64_t span_ns = out.k.last_profile_ns - out.k.first_profile_ns;
  out.profiles_per_s = span_ns > 0 ? static_cast<double>(out.k.profiles_sent - 1) / (static_cast<double>(span_ns) * 1e-9)
                                   : static_cast<double>(out.k.profiles_sent) / (static_cast<double>(t1 - t0) * 1e-9);
  out.ok = rc == 0 && out.profiles_saved > 0;
  return out;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::string json;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) json = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_head [--quick] [--json FILE]\n");
      return 2;
    }
  }
  const std::int64_t scans = quick ? 3 : 20;
  const run_case cases[] = {
      {"640x480 straight 5k", 640, 480, "straight", 200, true, scans, true},
      {"640x480 annular 5k", 640, 480, "annular", 200, true, scans, false},
      {"1280x256 straight 10k", 1280, 256, "straight", 100, true, scans, true},
      {"1280x256 annular 10k", 1280, 256, "annular", 100, true, scans, true},
      {"1280x256 straight rt", 1280, 256, "straight", 100, true, scans, false, 10},
      {"1280x256 annular rt", 1280, 256, "annular", 100, true, scans, false, 10},
      {"640x480 live render", 640, 480, "straight", 100, false, 2, false},
  };
  constexpr std::size_t all_cases = sizeof cases / sizeof cases[0];
  const std::size_t n_cases = quick ? 3 : all_cases;
  run_case chosen[all_cases];
  for (std::size_t i = 0, j = 0; i < all_cases; ++i)
    if (!quick || cases[i].quick) chosen[j++] = cases[i];
  run_result res[all_cases];
  for (std::size_t i = 0; i < n_cases; ++i) {
    res[i] = run(chosen[i]);
    if (!res[i].ok) {
      std::fprintf(stderr, "bench_head: case %s failed\n", chosen[i].name);
      return 1;
    }
  }
  std::printf("ridgeline-head on the simulator (8-bit, 120 frames per scan, %lld scans per case, one replayed), loopback TCP\n\n",
              static_cast<long long>(scans));
  std::printf("%-30s", "");
  for (std::size_t i = 0; i < n_cases; ++i) std::printf(" %22s", chosen[i].name);
  std::printf("\n");
  auto row = [&](const char* label, auto f) {
    std::printf("%-30s", label);
    for (std::size_t i = 0; i < n_cases; ++i) std::printf(" %22s", f(res[i]).c_str());
    std::printf("\n");
  };
  auto num = [](double v, int d) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", d, v);
    return std::string(b);
  };
  auto cnt = [](std::uint64_t v) { return std::to_string(v); };
  row("profiles received", [&](const run_result& r) { return cnt(r.profiles); });
  row("profiles per second", [&](const run_result& r) { return num(static_cast<double>(r.profiles) / r.seconds, 0); });
  row("latency p50, us", [&](const run_result& r) { return num(r.p50_us, 0); });
  row("latency p99, us", [&](const run_result& r) { return num(r.p99_us, 0); });
  row("frames captured", [&](const run_result& r) { return cnt(r.k.frames + r.k.frames_dropped + r.k.frames_unreadable); });
  row("dropped: source", [&](const run_result& r) { return cnt(r.k.frames_dropped + r.k.frames_unreadable); });
  row("ticks skipped (> 16 periods late)", [&](const run_result& r) { return cnt(r.k.ticks_skipped); });
  row("dropped: frame queue full", [&](const run_result& r) { return cnt(r.k.frames_queue_full); });
  row("dropped: chain refused", [&](const run_result& r) { return cnt(r.k.frames_failed + r.k.frames_unsent); });
  row("lost while an analysis ran", [&](const run_result& r) { return cnt(r.k.frames_lost_in_analysis); });
  row("scans measured / ended", [&](const run_result& r) {
    return cnt(r.k.scans_measured) + " / " + cnt(r.k.scans_completed);
  });
  row("  analysis busy (unmeasured)", [&](const run_result& r) { return cnt(r.k.scans_analysis_busy); });
  row("heap allocations, steady", [&](const run_result& r) { return std::to_string(r.steady_allocations); });
  row("  over profiles", [&](const run_result& r) { return cnt(r.steady_profiles); });
  row("CPU per profile (process), us", [&](const run_result& r) { return num(r.cpu_us_per_profile, 1); });
  row("chain per frame, us", [&](const run_result& r) { return num(r.chain_us_per_frame, 1); });
  row("encode + queue per frame, us", [&](const run_result& r) { return num(r.send_us_per_frame, 1); });
  row("source per frame, ms", [&](const run_result& r) { return num(r.render_ms_per_frame, 3); });
  row("analysis per scan, ms", [&](const run_result& r) { return num(r.finish_ms_per_scan, 1); });
  row("bytes per profile", [&](const run_result& r) { return num(r.bytes_per_profile, 0); });
  std::printf("\nAsked: 5 kHz (period 200 us) at 640 px, 10 kHz (100 us) at 1280 px; \"rt\": the acquisition thread at\n"
              "SCHED_FIFO 10 and the processing at 9 (--rt-priority 10; normal priority when the system refuses).\n"
              "Latency: from the frame's timestamp (for the simulator the start of its next_frame, so the live\n"
              "column includes the render time) to the client's read. Frames are never copied: the queue holds the source's buffers.\n");
#if defined(RIDGELINE_CLI_PATH)
  if (quick) goto json_out;  // CTest: the in-process cases only
  {
  // receive saves the first 3 scans that end (a scan whose every frame was lost never does).
  // Twice: the acquisition at normal priority, then at SCHED_FIFO 10 (--rt-priority 10) if the
  // system allows it.
  std::printf("\nThrough `ridgeline receive` (a process saving the first 3 scans), 640 x 480 straight, 5 kHz asked, 30 scans:\n");
  for (const std::uint32_t rt : {0u, 10u}) {
    const receive_result rr = run_receive(200, 30, 3, rt);
    if (!rr.ok) {
      std::fprintf(stderr, "bench_head: the run through ridgeline receive failed\n");
      return 1;
    }
    std::printf("  %-26s %.0f profiles/s sent, %llu of them saved, %llu missing; dropped: queue full %llu, source %llu; "
                "scans measured %llu of %llu; free-run ticks skipped %llu\n",
                rt == 0 ? "acquisition at normal:" : "acquisition --rt-priority 10:", rr.profiles_per_s,
                static_cast<unsigned long long>(rr.profiles_saved), static_cast<unsigned long long>(rr.missing),
                static_cast<unsigned long long>(rr.k.frames_queue_full), static_cast<unsigned long long>(rr.k.frames_dropped),
                static_cast<unsigned long long>(rr.k.scans_measured), static_cast<unsigned long long>(rr.k.scans_completed),
                static_cast<unsigned long long>(rr.k.ticks_skipped));
  }
  }
json_out:
#endif
  if (!json.empty()) {
    std::FILE* f = std::fopen(json.c_str(), "w");
    if (f == nullptr) return 1;
    std::fprintf(f, "{\n  \"benchmark\": \"head_throughput\",\n  \"cases\": [\n");
    for (std::size_t i = 0; i < n_cases; ++i) {
      const run_result& r = res[i];
      std::fprintf(f,
                   "    {\"name\": \"%s\", \"profiles\": %llu, \"profiles_per_s\": %.1f, \"latency_p50_us\": %.1f, "
                   "\"latency_p99_us\": %.1f, \"dropped_queue_full\": %llu, \"dropped_source\": %llu, "
                   "\"dropped_chain\": %llu, \"lost_in_analysis\": %llu, \"scans_measured\": %llu, "
                   "\"scans_completed\": %llu, \"steady_allocations\": %lld, \"cpu_us_per_profile\": %.2f, "
                   "\"chain_us_per_frame\": %.2f, \"analysis_ms_per_scan\": %.2f}%s\n",
                   chosen[i].name, static_cast<unsigned long long>(r.profiles), r.profiles / r.seconds, r.p50_us, r.p99_us,
                   static_cast<unsigned long long>(r.k.frames_queue_full),
                   static_cast<unsigned long long>(r.k.frames_dropped + r.k.frames_unreadable),
                   static_cast<unsigned long long>(r.k.frames_failed + r.k.frames_unsent),
                   static_cast<unsigned long long>(r.k.frames_lost_in_analysis),
                   static_cast<unsigned long long>(r.k.scans_measured), static_cast<unsigned long long>(r.k.scans_completed),
                   r.steady_allocations, r.cpu_us_per_profile, r.chain_us_per_frame, r.finish_ms_per_scan,
                   i + 1 < n_cases ? "," : "");
    }
    std::fprintf(f, "  ]\n}\n");
    std::fclose(f);
  }
  return 0;
}
