// bench_head: the whole head in-process on the simulator: source -> chain (extraction, mapping,
// depth map) -> profile encoding -> tcp_server -> a loopback client. Profiles per second,
// frame-to-received-profile latency (p50 / p99; the profile's timestamp is the frame's
// CLOCK_MONOTONIC time), bytes per profile on the wire, CPU per profile (whole process, the
// client included). The simulator's render time is measured apart, in a second run that
// renders live (it dominates a live head); the first run replays one pre-rendered scan.
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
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
  double render_ms_per_frame = 0.0, chain_ms_per_frame = 0.0, send_us_per_frame = 0.0, finish_ms_per_scan = 0.0;
  long long steady_allocations = 0;     // heap allocations between the first and the last scan end
  std::uint64_t steady_profiles = 0;     // profiles in that span
  bool ok = false;
};

run_result run(bool prerender, std::int64_t scans) {
  run_result out;
  head::head_options o;
  o.source = "sim";
  o.sim_prerender = prerender;
  o.tcp = "127.0.0.1:0";
  o.period_us = 100;  // as fast as the head goes
  o.max_scans = scans;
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
  const std::int64_t cpu0 = cpu_ns(), t0 = port::monotonic_now_ns();
  std::thread t([&] { (void)h.run(stop, 500); });
  auto dec = std::make_unique<proto::frame_decoder<proto::frame_overhead_bytes + proto::max_payload_bytes>>();
  std::vector<proto::profile_point> pts(8192);
  std::vector<double> lat_us;
  lat_us.reserve(100000);
  std::uint64_t bytes = 0, scan_ends = 0;
  long long alloc_mark = 0;
  std::size_t profiles_mark = 0;
  std::vector<std::uint8_t> buf(1 << 16);
  const std::int64_t deadline = t0 + 600LL * 1000000000LL;
  while (scan_ends < static_cast<std::uint64_t>(scans) && port::monotonic_now_ns() < deadline) {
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
        bytes += dec->frame_size();  // un-stuffed; the wire adds COBS and the delimiter, below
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
  const std::int64_t t1 = port::monotonic_now_ns();
  stop = true;
  t.join();
  const std::int64_t cpu1 = cpu_ns();
  const head::head_counters& k = h.counters();
  if (lat_us.empty()) return out;
  std::sort(lat_us.begin(), lat_us.end());
  out.profiles = lat_us.size();
  out.seconds = static_cast<double>(t1 - t0) * 1e-9;
  out.p50_us = lat_us[lat_us.size() / 2];
  out.p99_us = lat_us[std::min(lat_us.size() - 1, lat_us.size() * 99 / 100)];
  out.bytes_per_profile = static_cast<double>(k.profile_bytes) / static_cast<double>(k.profiles_sent);
  (void)bytes;
  out.cpu_us_per_profile = static_cast<double>(cpu1 - cpu0) * 1e-3 / static_cast<double>(out.profiles);
  out.render_ms_per_frame = static_cast<double>(k.render_ns) * 1e-6 / static_cast<double>(k.frames);
  out.chain_ms_per_frame = static_cast<double>(k.chain_ns) * 1e-6 / static_cast<double>(k.frames);
  out.send_us_per_frame = static_cast<double>(k.send_ns) * 1e-3 / static_cast<double>(k.frames);
  out.finish_ms_per_scan = k.scans_completed ? static_cast<double>(k.finish_ns) * 1e-6 / static_cast<double>(k.scans_completed) : 0.0;
  out.ok = true;
  return out;
}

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
  const run_result replay = run(true, quick ? 2 : 10);
  const run_result live = run(false, 1);
  if (!replay.ok || !live.ok) {
    std::fprintf(stderr, "bench_head: a run failed\n");
    return 1;
  }
  std::printf("ridgeline-head on the simulator (straight bead, 640 x 480, 8-bit, 120 frames per scan), loopback TCP\n\n");
  std::printf("%-34s %14s %14s\n", "", "replayed scan", "live render");
  std::printf("%-34s %14llu %14llu\n", "profiles received", static_cast<unsigned long long>(replay.profiles),
              static_cast<unsigned long long>(live.profiles));
  std::printf("%-34s %14.1f %14.1f\n", "profiles per second", replay.profiles / replay.seconds, live.profiles / live.seconds);
  std::printf("%-34s %14.0f %14.0f\n", "latency frame -> client p50, us", replay.p50_us, live.p50_us);
  std::printf("%-34s %14.0f %14.0f\n", "latency frame -> client p99, us", replay.p99_us, live.p99_us);
  std::printf("%-34s %14.0f %14.0f\n", "bytes per profile on the wire", replay.bytes_per_profile, live.bytes_per_profile);
  std::printf("%-34s %14.0f %14.0f\n", "CPU per profile (process), us", replay.cpu_us_per_profile, live.cpu_us_per_profile);
  std::printf("%-34s %14.3f %14.3f\n", "source (simulator) per frame, ms", replay.render_ms_per_frame, live.render_ms_per_frame);
  std::printf("%-34s %14.3f %14.3f\n", "chain per frame, ms", replay.chain_ms_per_frame, live.chain_ms_per_frame);
  std::printf("%-34s %14.1f %14.1f\n", "encode + queue per frame, us", replay.send_us_per_frame, live.send_us_per_frame);
  std::printf("%-34s %14.2f %14.2f\n", "finish per scan (plane..volume), ms", replay.finish_ms_per_scan, live.finish_ms_per_scan);
  std::printf("%-34s %14lld %14s\n", "heap allocations, steady state", replay.steady_allocations, "-");
  std::printf("%-34s %14llu %14s\n", "  over profiles", static_cast<unsigned long long>(replay.steady_profiles), "-");
  std::printf("\nLatency: from the frame's timestamp (start of exposure; for the simulator the start of its\n"
              "rendering, so the live column includes the render time) to the client's read.\n");
  if (!json.empty()) {
    std::FILE* f = std::fopen(json.c_str(), "w");
    if (f == nullptr) return 1;
    auto obj = [&](const char* name, const run_result& r, bool last) {
      std::fprintf(f,
                   "  \"%s\": {\"profiles\": %llu, \"profiles_per_s\": %.2f, \"latency_p50_us\": %.1f, "
                   "\"latency_p99_us\": %.1f, \"bytes_per_profile\": %.1f, \"cpu_us_per_profile\": %.1f, "
                   "\"render_ms_per_frame\": %.4f, \"chain_ms_per_frame\": %.4f, \"send_us_per_frame\": %.2f, \"finish_ms_per_scan\": %.3f}%s\n",
                   name, static_cast<unsigned long long>(r.profiles), r.profiles / r.seconds, r.p50_us, r.p99_us,
                   r.bytes_per_profile, r.cpu_us_per_profile, r.render_ms_per_frame, r.chain_ms_per_frame,
                   r.send_us_per_frame, r.finish_ms_per_scan, last ? "" : ",");
    };
    std::fprintf(f, "{\n  \"benchmark\": \"head_throughput\",\n  \"steady_allocations\": %lld,\n  \"steady_profiles\": %llu,\n",
                 replay.steady_allocations, static_cast<unsigned long long>(replay.steady_profiles));
    obj("replayed", replay, false);
    obj("live_render", live, true);
    std::fprintf(f, "}\n");
    std::fclose(f);
  }
  return 0;
}
