// Speed of the stripe extractors on one core, against the "read floor": one plain pass that
// sums every pixel of the same frame (PSADBW on x86-64, as wide as the line scan's path: AVX-512
// or AVX2 VPSADBW when the extractor scans with AVX-512 or AVX2, SSE2 otherwise; NEON pairwise
// adds on AArch64, a scalar loop elsewhere), the least work that still reads the whole frame.
// The SSE2 floor is printed too (floor_sse2), so the x_floor column is never taken against a
// narrower floor than the extractor's.
//
//   bench_extract_speed [--quick] [--json FILE] [--path scalar|sse2|neon|avx2|avx512]
//
// --path (or RIDGELINE_SCAN_PATH=...) forces the line scan's path (detail::set_scan_path; the
// floor follows it); by default the widest this CPU has.
//
// Frames: the clean scenario (8-bit) at each size. Times are steady_clock time per frame, the
// best of repeated batches; extraction/read-floor and extraction/ggcm ratios beside.
// dwmf_cs: the same frame turned so that the stripe crosses the columns, streamed row by row
// through column_stream_extractor (all per-pixel work as rows arrive, no frame buffer).
// dwmf_peak, dwmf_robust: dwmf with extractor_config::centre = peak, robust (issue 12; dwmf is
// centre_estimator::cog). A second table times the centre of one candidate region alone
// (detail::region_centre over the regions of the 640x480 frames of the clean and speckle
// scenarios), per estimator, in ns per region. dwmf_auto, dwmf_cs_auto: dwmf and dwmf_cs with
// threshold_mode::automatic (frame_extractor measures the frame first; the column stream samples
// as rows arrive and sets the next frame's K; on this frame both K are 12, so the difference is
// the measurement's cost). k_meas: the measurement alone (measure_threshold with the defaults:
// every 16th row, its noise at every 16th step).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/extract/candidate_finder.hpp"
#include "ridgeline/extract/column_stream.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/ggcm.hpp"
#include "ridgeline/extract/steger.hpp"
#include "ridgeline/sim/scenarios.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif

using namespace ridgeline;

namespace {

__attribute__((noinline)) std::uint64_t read_floor(const std::uint8_t* p, std::size_t n) {
  std::uint64_t total = 0;
  std::size_t i = 0;
#if defined(__SSE2__)
  __m128i acc = _mm_setzero_si128();
  const __m128i zero = _mm_setzero_si128();
  for (; i + 16 <= n; i += 16)
    acc = _mm_add_epi64(acc, _mm_sad_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i)), zero));
  total = static_cast<std::uint64_t>(_mm_cvtsi128_si64(acc)) +
          static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(acc, acc)));
#elif defined(__aarch64__)
  uint32x4_t acc = vdupq_n_u32(0);
  for (; i + 16 <= n; i += 16) acc = vpadalq_u16(acc, vpaddlq_u8(vld1q_u8(p + i)));
  total = vaddvq_u32(acc);
#endif
  for (; i < n; ++i) total += p[i];
  return total;
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define RIDGELINE_BENCH_WIDE_FLOOR 1
__attribute__((noinline, target("avx2"))) std::uint64_t read_floor_avx2(const std::uint8_t* p, std::size_t n) {
  std::size_t i = 0;
  __m256i acc = _mm256_setzero_si256();
  const __m256i zero = _mm256_setzero_si256();
  for (; i + 32 <= n; i += 32)
    acc = _mm256_add_epi64(acc, _mm256_sad_epu8(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + i)), zero));
  alignas(32) std::uint64_t lanes[4];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), acc);
  std::uint64_t total = lanes[0] + lanes[1] + lanes[2] + lanes[3];
  for (; i < n; ++i) total += p[i];
  return total;
}
__attribute__((noinline, target("avx512f,avx512bw"))) std::uint64_t read_floor_avx512(const std::uint8_t* p,
                                                                                     std::size_t n) {
  std::size_t i = 0;
  __m512i acc = _mm512_setzero_si512();
  const __m512i zero = _mm512_setzero_si512();
  for (; i + 64 <= n; i += 64) acc = _mm512_add_epi64(acc, _mm512_sad_epu8(_mm512_loadu_si512(p + i), zero));
  alignas(64) std::uint64_t lanes[8];
  _mm512_store_si512(lanes, acc);
  std::uint64_t total = 0;
  for (std::uint64_t v : lanes) total += v;
  for (; i < n; ++i) total += p[i];
  return total;
}
#endif

// The floor as wide as the line scan's path.
std::uint64_t read_floor_widest(detail::scan_path path, const std::uint8_t* p, std::size_t n) {
#if defined(RIDGELINE_BENCH_WIDE_FLOOR)
  if (path == detail::scan_path::avx512) return read_floor_avx512(p, n);
  if (path == detail::scan_path::avx2) return read_floor_avx2(p, n);
#endif
  (void)path;
  return read_floor(p, n);
}

const char* read_floor_path(detail::scan_path path) {
#if defined(RIDGELINE_BENCH_WIDE_FLOOR)
  if (path == detail::scan_path::avx512) return "avx512";
  if (path == detail::scan_path::avx2) return "avx2";
#endif
  (void)path;
#if defined(__SSE2__)
  return "sse2";
#elif defined(__aarch64__)
  return "neon";
#else
  return "scalar";
#endif
}

// Seconds per call of f: the fastest of `batches` batches of at least `min_batch_s` each (the
// least disturbed by other processes; every batch does the same work).
template <typename F>
double time_per_call(F&& f, int batches, double min_batch_s) {
  using clk = std::chrono::steady_clock;
  f();  // warm caches and code
  int reps = 1;
  for (;;) {
    const auto t0 = clk::now();
    for (int r = 0; r < reps; ++r) f();
    const double s = std::chrono::duration<double>(clk::now() - t0).count();
    if (s >= min_batch_s) break;
    reps *= 2;
  }
  std::vector<double> per;
  for (int b = 0; b < batches; ++b) {
    const auto t0 = clk::now();
    for (int r = 0; r < reps; ++r) f();
    per.push_back(std::chrono::duration<double>(clk::now() - t0).count() / reps);
  }
  return *std::min_element(per.begin(), per.end());
}

volatile std::uint64_t g_sink;

}  // namespace

int main(int argc, char** argv) {
  // --path NAME (or RIDGELINE_SCAN_PATH): the line scan's path, taken out before the options.
  const char* want_path = std::getenv("RIDGELINE_SCAN_PATH");
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (i > 0 && !std::strcmp(argv[i], "--path") && i + 1 < argc) want_path = argv[++i];
    else args.push_back(argv[i]);
  }
  const bench::options opt = bench::parse_options(static_cast<int>(args.size()), args.data(),
                                                  "[--quick] [--json FILE] [--path scalar|sse2|neon|avx2|avx512]");
  if (!opt.ok) return 2;
  if (want_path != nullptr && *want_path != '\0') {
    bool set = false;
    for (detail::scan_path p : {detail::scan_path::scalar, detail::scan_path::sse2, detail::scan_path::neon,
                                detail::scan_path::avx2, detail::scan_path::avx512})
      if (!std::strcmp(want_path, detail::scan_path_name(p))) set = detail::set_scan_path(p);
    if (!set) {
      std::fprintf(stderr, "scan path %s: unknown or not available here\n", want_path);
      return 2;
    }
  }
  const detail::scan_path path = detail::active_scan_path();
  const int batches = opt.quick ? 3 : 15;
  const double min_batch_s = opt.quick ? 0.01 : 0.05;
  const int sizes[4][2] = {{640, 480}, {1280, 1024}, {2048, 256}, {2048, 2048}};
  bench::json_rows json;
  std::printf("Extraction speed, one core, clean 8-bit stripe; extractor's line scan path %s, read floor path %s "
              "(floor_sse2: the SSE2 floor)\n\n",
              detail::scan_path_name(path), read_floor_path(path));
  std::printf("%-10s %-12s %10s %10s %10s %10s %9s\n", "frame", "method", "us/frame", "frames/s", "Mpx/s",
              "x_floor", "x_ggcm");
  static frame_extractor<std::uint8_t, 4096> dwmf, dwmf_peak, dwmf_robust;
  {
    extractor_config c;
    c.centre = centre_estimator::peak;
    (void)dwmf_peak.configure(c);
    c.centre = centre_estimator::robust;
    (void)dwmf_robust.configure(c);
  }
  static frame_extractor<std::uint8_t, 4096> dwmf_auto;
  static column_stream_extractor<std::uint8_t, 2048, 4, 32> colstream, colstream_auto;
  extractor_config automatic{};
  automatic.k_mode = threshold_mode::automatic;
  (void)dwmf_auto.configure(automatic);
  (void)colstream_auto.configure(automatic);
  static noise_meter meter;
  static steger_scratch<4096> scratch;
  const steger_config stc = steger_config::create(512, 256).value();
  for (const auto& wh : sizes) {
    const int w = wh[0], h = wh[1];
    const sim::stripe_scenario sc = sim::make_scenario(sim::scenario_id::clean, w, h);
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
    std::vector<sim::truth_row> truth(static_cast<std::size_t>(h));
    std::vector<stripe_point> pts(static_cast<std::size_t>(h));
    mutable_image_view<std::uint8_t> mv{img.data(), w, h, w, 8};
    if (sim::render_stripe_frame(sc, 7, mv, truth.data(), truth.size()) != status::ok) return 1;
    const image_view<std::uint8_t> view = mv.view();
    ggcm_config gc;
    gc.threshold_dn = 16;
    const double t_floor =
        time_per_call([&] { g_sink = read_floor_widest(path, img.data(), img.size()); }, batches, min_batch_s);
    const double t_floor_sse2 = time_per_call([&] { g_sink = read_floor(img.data(), img.size()); }, batches, min_batch_s);
    const double t_ggcm = time_per_call([&] { (void)ggcm_frame(view, stripe_axis::rows, gc, pts.data(), pts.size()); }, batches, min_batch_s);
    const double t_dwmf = time_per_call([&] { (void)dwmf.extract(view, pts.data(), pts.size()); }, batches, min_batch_s);
    const double t_peak = time_per_call([&] { (void)dwmf_peak.extract(view, pts.data(), pts.size()); }, batches, min_batch_s);
    const double t_robust = time_per_call([&] { (void)dwmf_robust.extract(view, pts.data(), pts.size()); }, batches, min_batch_s);
    const double t_auto = time_per_call([&] { (void)dwmf_auto.extract(view, pts.data(), pts.size()); }, batches, min_batch_s);
    const double t_meas = time_per_call([&] { g_sink = static_cast<std::uint64_t>(measure_threshold(view, automatic, meter).gradient_threshold_dn); },
                                        batches, min_batch_s);
    // The same frame turned so the stripe crosses the columns, streamed row by row.
    std::vector<std::uint8_t> turned(img.size());
    mutable_image_view<std::uint8_t> tv{turned.data(), h, w, h, 8};
    if (sim::transpose(view, tv) != status::ok) return 1;
    double t_cols = 0, t_cols_auto = 0;
    if (h <= 2048) {
      t_cols = time_per_call([&] {
        (void)colstream.begin(h, 8);
        for (int y = 0; y < w; ++y) (void)colstream.push_row(tv.view().row(y));
        (void)colstream.finish([&](std::int32_t c, const stripe_point& p) { pts[static_cast<std::size_t>(c)] = p; });
      }, batches, min_batch_s);
      t_cols_auto = time_per_call([&] {
        (void)colstream_auto.begin(h, 8);
        for (int y = 0; y < w; ++y) (void)colstream_auto.push_row(tv.view().row(y));
        (void)colstream_auto.finish([&](std::int32_t c, const stripe_point& p) { pts[static_cast<std::size_t>(c)] = p; });
      }, batches, min_batch_s);
    }
    const double t_steger = time_per_call([&] { (void)steger_frame(view, stripe_axis::rows, stc, scratch, pts.data(), pts.size()); }, batches, min_batch_s);
    const struct { const char* name; double t; } rows[] = {
        {"floor", t_floor}, {"floor_sse2", t_floor_sse2}, {"dwmf", t_dwmf}, {"dwmf_peak", t_peak}, {"dwmf_robust", t_robust},
        {"dwmf_auto", t_auto}, {"k_meas", t_meas}, {"dwmf_cs", t_cols}, {"dwmf_cs_auto", t_cols_auto},
        {"ggcm", t_ggcm}, {"steger", t_steger}};
    char frame[24];
    std::snprintf(frame, sizeof frame, "%dx%d", w, h);
    for (const auto& r : rows) {
      if (r.t <= 0) continue;
      const double mpx = static_cast<double>(w) * h / r.t / 1e6;
      std::printf("%-10s %-12s %10.1f %10.0f %10.0f %10.2f %9.2f\n", frame, r.name, r.t * 1e6, 1.0 / r.t, mpx,
                  r.t / t_floor, r.t / t_ggcm);
      json.begin_row();
      json.add("frame", frame);
      json.add("width_px", static_cast<long long>(w));
      json.add("height_px", static_cast<long long>(h));
      json.add("method", r.name);
      json.add("ns_per_frame", r.t * 1e9);
      json.add("frames_per_s", 1.0 / r.t);
      json.add("mpixel_per_s", mpx);
      json.add("ratio_to_read_floor", r.t / t_floor);
      json.add("ratio_to_read_floor_sse2", r.t / t_floor_sse2);
      json.add("ratio_to_ggcm", r.t / t_ggcm);
    }
  }
  std::printf("\nGoals (issue 17): dwmf <= 1.5x the read floor at every size, >= 30 kHz (frames/s) at 2048x256, the\n"
              "column stream (dwmf_cs) <= 2x the read floor; x_floor is against the floor as wide as the scan's path.\n");

  // The centre of one region alone, per estimator: the regions of 640x480 frames found once,
  // then detail::region_centre over all of them, repeatedly.
  std::printf("\nCentre of one candidate region (detail::region_centre), ns per region, 640x480 frames\n\n");
  std::printf("%-10s %-11s %8s %10s %8s\n", "scenario", "estimator", "regions", "ns/region", "x_cog");
  // halo_glints: where centre_estimator::robust runs its halo fit to the end (elsewhere most
  // regions stop at the tail's significance test, after the same fit).
  for (sim::scenario_id id : {sim::scenario_id::clean, sim::scenario_id::speckle, sim::scenario_id::halo_glints}) {
    const sim::stripe_scenario sc = sim::make_scenario(id, 640, 480);
    std::vector<std::uint8_t> img(640u * 480u);
    std::vector<sim::truth_row> truth(480);
    mutable_image_view<std::uint8_t> mv{img.data(), 640, 480, 640, 8};
    if (sim::render_stripe_frame(sc, 7, mv, truth.data(), truth.size()) != status::ok) return 1;
    struct region {
      const std::uint8_t* line;
      std::int32_t b, d;
    };
    std::vector<region> regions;
    const extractor_config base;
    const density_weight<std::uint8_t> weight(8);
    for (int y = 0; y < 480; ++y) {
      std::array<candidate, 16> buf{};
      vector_ref<candidate> cands{buf.data(), buf.size()};
      candidate_counts counts;
      const std::uint8_t* line = img.data() + static_cast<std::size_t>(y) * 640u;
      find_candidates(line, 640, base, weight, 255, cands, counts);
      for (const candidate& c : cands) regions.push_back({line, c.first_px, c.first_px + c.width_px - 1});
    }
    double t_cog = 0;
    // two: region_centre's part of it (cog); the fit itself is in bench_two_component.
    for (centre_estimator e : {centre_estimator::cog, centre_estimator::peak, centre_estimator::robust,
                               centre_estimator::two}) {
      extractor_config cfg;
      cfg.centre = e;
      const double t = time_per_call([&] {
        std::uint64_t acc = 0;
        for (const region& r : regions) {
          subpixel x;
          std::uint32_t peak = 0;
          if (detail::region_centre(r.line, 640, r.b, r.d, cfg, weight, 255u, x, &peak)) acc += static_cast<std::uint32_t>(x.q8);
        }
        g_sink = acc;
      }, batches, min_batch_s) / static_cast<double>(regions.size());
      if (e == centre_estimator::cog) t_cog = t;
      std::printf("%-10s %-11s %8zu %10.1f %8.2f\n", sim::to_string(id), to_string(e), regions.size(), t * 1e9, t / t_cog);
      json.begin_row();
      json.add("frame", "640x480");
      json.add("scenario", sim::to_string(id));
      json.add("method", std::string("region_centre_") + to_string(e));
      json.add("ns_per_region", t * 1e9);
      json.add("ratio_to_cog", t / t_cog);
    }
  }
  if (!opt.json_path.empty() &&
      !json.write(opt.json_path, "extract_speed", {{"read_floor_path", read_floor_path(path)},
                                                   {"event_scan_path", detail::scan_path_name(path)}})) {
    std::fprintf(stderr, "cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return 0;
}
