// bench_chain: the head's per-profile chain against extraction alone (issue 16, item 1), on
// pre-rendered simulated scans replayed from memory, with the stripe along columns (axis cols)
// and the automatic threshold as in the head (head_scan_defaults). Per profile: extraction alone (the frame extractor with the chain's
// configuration), the chain's extract_profile (extraction + mapping; the reflection step is off
// as in the head unless the part is transparent), the profile encoding (proto/profile_encoder.hpp
// encode_profile_um: counts, CRC, COBS) and the depth-map builder (push_profile_trigger), the way
// firmware/linux/src/scan_session.cpp runs them; mapping = extract_profile - extraction. Both
// mapping paths (scan_volume_config::mapping: exact, ray_table), and the ray table with the
// head's threshold_timing::previous_frame (each frame's K measured by the stream on the frame
// before: one pass over the frame; its points are checked against frame_extractor with that K
// fixed), at 640 x 480
// (sim::default_calib_scene) and 1280 x 256 (sim::roi_calib_scene), straight and annular bead.
// The "K before" row is the head's chain also in leaving out each profile's world-Y spread
// (scan_volume_config::y_spread false); the other rows keep it.
// Also the ray table's build time and memory per scene. The chain is the head's
// (scan_volume<uint8_t, 2048, 4096, 2048, 16384, 4096>). Times are medians over repeats of
// the whole scan: a shared machine is noisy; the ratios are taken within one run.
#include <time.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/calib/ray_table.hpp"
#include "ridgeline/measure/scan_plan.hpp"
#include "ridgeline/measure/scan_volume.hpp"
#include "ridgeline/proto/profile_encoder.hpp"
#include "ridgeline/proto/frame.hpp"
#include "ridgeline/sim/calib_scene.hpp"
#include "ridgeline/sim/scan_part.hpp"
#include "ridgeline/sim/scan_scene.hpp"

namespace {

using namespace ridgeline;

using chain_type = scan_volume<std::uint8_t, 2048, 4096, 2048, 16384, 4096>;

// This thread's CPU time: on a shared machine the wall clock also counts the time the thread
// waits for a core.
std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

struct scene_case {
  std::string name;
  sim::calib_scene scene;
  sim::scan_part part;
};

struct stage_times {  // ns per profile, medians over the repeats
  double gathered = 0;  // frame_extractor over gathered columns (the chain's extraction before issue 16's second pass)
  double extraction = 0, mapping = 0, extract_profile = 0, encode = 0, builder = 0;
  double chain() const { return extract_profile + encode + builder; }
};

struct scan_data {
  sim::scan_setup setup;
  calib::sensor_calibration cal;
  std::vector<std::uint8_t> frames;
  std::size_t frame_px = 0;
  image_view<std::uint8_t> frame(std::int32_t n) const {
    return image_view<std::uint8_t>{frames.data() + frame_px * static_cast<std::size_t>(n), setup.scene.width_px,
                                    setup.scene.height_px, setup.scene.width_px, 8};
  }
};

bool render(const scene_case& c, scan_data& d) {
  d.setup = sim::default_scan_setup(c.part, 0.2, c.scene);  // the head's default pitch (head_options::sim_pitch_mm)
  d.cal = sim::exact_sensor_calibration(d.setup.scene);
  d.frame_px = static_cast<std::size_t>(d.setup.scene.width_px) * static_cast<std::size_t>(d.setup.scene.height_px);
  d.frames.assign(d.frame_px * static_cast<std::size_t>(d.setup.frame_count), 0);
  std::vector<sim::scan_column_truth> truth(static_cast<std::size_t>(d.setup.scene.width_px));
  auto ws = std::make_unique<sim::scan_workspace>();
  for (std::int32_t n = 0; n < d.setup.frame_count; ++n) {
    const mutable_image_view<std::uint8_t> v{d.frames.data() + d.frame_px * static_cast<std::size_t>(n),
                                             d.setup.scene.width_px, d.setup.scene.height_px, d.setup.scene.width_px, 8};
    if (sim::render_scan_frame(d.setup, c.part, n, v, truth.data(), truth.size(), *ws) != status::ok) return false;
  }
  return true;
}

struct run_out {
  stage_times t;
  double points_per_profile = 0;
  double bytes_per_profile = 0;
  std::uint64_t map_failed = 0;
  std::uint64_t points_differing = 0;  // column stream against frame_extractor, field by field
  bool ok = false;
};

bool same_point(const stripe_point& a, const stripe_point& b) {  // field by field (not the padding)
  return a.x.q8 == b.x.q8 && a.peak == b.peak && a.width_px == b.width_px && a.source == b.source &&
         a.second_x.q8 == b.second_x.q8 && a.amplitude_dn == b.amplitude_dn &&
         a.second_amplitude_dn == b.second_amplitude_dn;
}

// The head's chain over the replayed scan, `repeats` times.
run_out run(const scan_data& d, scan_mapping mapping, const calib::ray_table& table, int repeats,
            threshold_timing timing = threshold_timing::this_frame) {
  run_out out;
  scan_settings st;
  st.extraction.axis = stripe_axis::cols;
  st.extraction.k_mode = threshold_mode::automatic;  // the head's defaults (head_scan_defaults)
  st.pitch_um = static_cast<std::int32_t>(std::lround(d.setup.pitch_mm * 1000.0));
  scan_volume_config cfg = make_scan_volume_config(st);
  cfg.mapping = mapping;
  cfg.table = table;
  cfg.k_timing = timing;
  // As the head (firmware/linux/src/scan_session.cpp): no world-Y spread per profile, which it
  // does not report (scan_volume_config::y_spread); the "ray table" row keeps it.
  cfg.y_spread = timing == threshold_timing::this_frame;
  const std::int32_t frames = d.setup.frame_count;
  const result<scan_map_plan> plan = plan_scan_map(d.cal, st.cell_um, frames, st.pitch_um, 2048);
  if (!plan) return out;
  std::vector<std::int32_t> cells(plan->cell_count());
  const result<depth_map> map = plan->map_over(cells.data());
  if (!map) return out;
  auto chain = std::make_unique<chain_type>();
  auto extractor = std::make_unique<frame_extractor<std::uint8_t, 2048, 8>>();
  auto stream = std::make_unique<column_stream_extractor<std::uint8_t, 4096, 8>>();
  std::vector<stripe_point> by_rows(4096), expected(4096);
  auto reference = std::make_unique<frame_extractor<std::uint8_t, 2048, 8>>();
  noise_meter meter;
  std::vector<std::uint8_t> peaks(4096);
  const std::size_t lines = static_cast<std::size_t>(d.setup.scene.width_px);
  std::vector<proto::profile_point> scratch(4096);
  std::vector<profile_point_um> sent(4096);
  std::vector<std::uint8_t> tx(proto::max_encoded_frame_bytes(proto::profile_payload_bytes(4096, true)));
  std::vector<double> gat, ext, mp, xp, enc, bld;
  std::vector<stripe_point> all(lines * static_cast<std::size_t>(frames));
  std::vector<profile_point_um> mapped(4096);
  std::uint64_t points = 0, bytes = 0, profiles = 0;
  // The cost of one pair of timer reads, taken off each timed call of the chain.
  std::int64_t timer_ns = 0;
  {
    const std::int64_t t0 = now_ns();
    for (int i = 0; i < 1000; ++i) (void)now_ns();
    timer_ns = (now_ns() - t0) / 1000;
  }
  for (int r = 0; r < repeats; ++r) {
    if (chain->begin(d.cal, *map, cfg) != status::ok) return out;
    if (extractor->configure(chain->config().extraction) != status::ok) return out;
    if (stream->configure(chain->config().extraction) != status::ok) return out;
    // Extraction alone, the whole scan: the frame extractor over gathered columns, then the
    // column stream over the rows (the chain's way, scan_volume.hpp), compared point for point.
    std::int64_t t0 = now_ns();
    for (std::int32_t n = 0; n < frames; ++n)
      if (extractor->extract(d.frame(n), all.data() + lines * static_cast<std::size_t>(n), lines) != status::ok) return out;
    gat.push_back(static_cast<double>(now_ns() - t0) / frames);
    std::int64_t stream_ns = 0;
    for (std::int32_t n = 0; n < frames; ++n) {
      const image_view<std::uint8_t> f = d.frame(n);
      t0 = now_ns();
      // K of the frame itself first, as the chain does (scan_volume.hpp extract_by_rows).
      // As scan_volume::extract_by_rows does: this_frame measures the frame first;
      // previous_frame measures only a scan's first frame, then the stream carries K on.
      const std::int32_t k_cfg = chain->config().extraction.gradient_threshold_dn;
      if (timing == threshold_timing::this_frame || !stream->has_next_threshold(8)) {
        const threshold_estimate k = measure_threshold(f, chain->config().extraction, meter, peaks.data(), peaks.size());
        const std::int32_t kf = k.valid() ? k.gradient_threshold_dn : k_cfg;
        const status b = timing == threshold_timing::this_frame ? stream->begin(f.width_px(), 8, kf)
                         : stream->seed_threshold(kf, 8) == status::ok ? stream->begin(f.width_px(), 8)
                                                                      : status::invalid_argument;
        if (b != status::ok) return out;
      } else if (stream->begin(f.width_px(), 8) != status::ok) {
        return out;
      }
      const std::size_t row_bytes = static_cast<std::size_t>(f.width_px());
      for (std::int32_t y = 0; y < f.height_px(); ++y) {
        if (y + 4 < f.height_px()) detail::prefetch_bytes(f.row_ptr(y + 4), row_bytes);
        (void)stream->push_row(f.row(y));
      }
      stripe_point* o = by_rows.data();
      if (stream->finish([o](std::int32_t line, const stripe_point& p) { o[line] = p; }) != status::ok) return out;
      stream_ns += now_ns() - t0 - timer_ns;
      if (r == 0 && timing == threshold_timing::this_frame)
        for (std::size_t i = 0; i < lines; ++i)
          out.points_differing += same_point(by_rows[i], all[lines * static_cast<std::size_t>(n) + i]) ? 0 : 1;
      if (r == 0 && timing == threshold_timing::previous_frame) {
        // frame_extractor with K fixed at what measure_threshold gives on the frame before
        // (on the scan's first frame, on itself): the points previous_frame promises.
        extractor_config fixed = chain->config().extraction;
        const threshold_estimate kp = measure_threshold(d.frame(n > 0 ? n - 1 : 0), fixed, meter, peaks.data(), peaks.size());
        fixed.k_mode = threshold_mode::fixed;
        fixed.gradient_threshold_dn = kp.valid() ? kp.gradient_threshold_dn : fixed.gradient_threshold_dn;
        if (reference->configure(fixed) != status::ok ||
            reference->extract(f, expected.data(), expected.size()) != status::ok)
          return out;
        for (std::size_t i = 0; i < lines; ++i) out.points_differing += same_point(by_rows[i], expected[i]) ? 0 : 1;
      }
    }
    ext.push_back(static_cast<double>(stream_ns) / frames);
    // Mapping alone, of the same points, the whole scan.
    t0 = now_ns();
    for (std::int32_t n = 0; n < frames; ++n) {
      std::size_t count = 0;
      const stripe_point* p = all.data() + lines * static_cast<std::size_t>(n);
      if (mapping == scan_mapping::exact) {
        calib::profile_mapping_stats ms;
        if (calib::map_profile_um(d.cal, p, lines, stripe_axis::cols, mapped.data(), mapped.size(), count, ms) != status::ok)
          return out;
      } else {
        calib::ray_mapping_stats rs;
        if (calib::map_profile_ray_um(table, p, lines, mapped.data(), mapped.size(), count, rs, cfg.y_spread) != status::ok)
          return out;
      }
    }
    mp.push_back(static_cast<double>(now_ns() - t0) / frames);
    // The chain as the head runs it, stage by stage.
    std::int64_t a = 0, b = 0, c = 0;
    for (std::int32_t n = 0; n < frames; ++n) {
      const std::int64_t s0 = now_ns();
      if (chain->extract_profile(d.frame(n)) != status::ok) return out;
      const std::int64_t s1 = now_ns();
      proto::profile_header h;
      h.sequence = static_cast<std::uint32_t>(n);
      h.encoder_count = n;
      const std::size_t count = chain->last_profile_count();
      const result<std::size_t> e = proto::encode_profile_um(h, chain->last_profile(), count, depth_invalid_um,
                                                             scratch.data(), scratch.size(), tx.data(), tx.size(),
                                                             sent.data());
      if (!e) return out;
      const std::int64_t s2 = now_ns();
      if (chain->push_profile_trigger(n, sent.data(), count) != status::ok) return out;
      const std::int64_t s3 = now_ns();
      a += s1 - s0 - timer_ns;
      b += s2 - s1 - timer_ns;
      c += s3 - s2 - timer_ns;
      points += count;
      bytes += *e;
      ++profiles;
    }
    xp.push_back(static_cast<double>(a) / frames);
    enc.push_back(static_cast<double>(b) / frames);
    bld.push_back(static_cast<double>(c) / frames);
    if (chain->finish_map() != status::ok) return out;
  }
  out.t.gathered = median(gat);
  out.t.extraction = median(ext);
  out.t.mapping = median(mp);
  out.t.extract_profile = median(xp);
  out.t.encode = median(enc);
  out.t.builder = median(bld);
  out.points_per_profile = static_cast<double>(points) / static_cast<double>(profiles);
  out.bytes_per_profile = static_cast<double>(bytes) / static_cast<double>(profiles);
  out.map_failed = chain->stats().points_map_failed;
  out.ok = true;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  const int repeats = opt.quick ? 1 : 7;
  std::vector<scene_case> cases;
  cases.push_back({"640x480 straight", sim::default_calib_scene(), sim::make_straight_bead_part()});
  cases.push_back({"640x480 annular", sim::default_calib_scene(), sim::make_annular_bead_part()});
  cases.push_back({"1280x256 straight", sim::roi_calib_scene(1280, 256), sim::make_straight_bead_part()});
  cases.push_back({"1280x256 annular", sim::roi_calib_scene(1280, 256), sim::make_annular_bead_part()});
  if (opt.quick) cases.erase(cases.begin() + 1), cases.erase(cases.begin() + 2);
  bench::json_rows json;
  std::printf("bench_chain: the per-profile chain (extract_profile + encode_profile_um + push_profile) against\n"
              "extraction alone, axis cols, pitch 0.2 mm, pre-rendered scans replayed, median of %d repeats;\n"
              "ns of thread CPU time per profile; extraction and mapping alone are timed over the whole scan,\n"
              "extr.+map (the chain's extract_profile), encode and builder per call; chain = the last three\n\n",
              repeats);
  bool all_ok = true;
  for (const scene_case& c : cases) {
    scan_data d;
    if (!render(c, d)) {
      std::fprintf(stderr, "bench_chain: the simulator refused %s\n", c.name.c_str());
      return 1;
    }
    std::vector<std::int32_t> rays(calib::ray_table::values_for(stripe_axis::cols, d.cal.image_width_px,
                                                                d.cal.image_height_px, 0));
    calib::ray_table table;
    const std::int64_t b0 = now_ns();
    if (calib::build_ray_table(d.cal, stripe_axis::cols, 0, rays.data(), rays.size(), table) != status::ok) return 1;
    const double build_ms = static_cast<double>(now_ns() - b0) * 1e-6;
    const run_out ex = run(d, scan_mapping::exact, table, repeats);
    const run_out rt = run(d, scan_mapping::ray_table, table, repeats);
    const run_out pf = run(d, scan_mapping::ray_table, table, repeats, threshold_timing::previous_frame);
    if (!ex.ok || !rt.ok || !pf.ok) {
      std::fprintf(stderr, "bench_chain: a run failed on %s\n", c.name.c_str());
      return 1;
    }
    std::printf("%s: %d frames, %.0f points per profile, %.0f bytes per encoded profile; ray table %.2f MB, built in %.0f ms\n",
                c.name.c_str(), d.setup.frame_count, rt.points_per_profile, rt.bytes_per_profile,
                static_cast<double>(rays.size()) * 4.0 / 1e6, build_ms);
    std::printf("  %-15s %11s %11s %11s %11s %11s %11s %11s %11s\n", "mapping", "gathered", "extraction", "mapping",
                "extr.+map", "encode", "builder", "chain", "chain/extr");
    for (int k = 0; k < 3; ++k) {
      const run_out& r = k == 0 ? ex : k == 1 ? rt : pf;
      const char* name = k == 0 ? "exact (double)" : k == 1 ? "ray table" : "ray, K before";
      const double ratio = r.t.chain() / r.t.extraction;
      std::printf("  %-15s %11.0f %11.0f %11.0f %11.0f %11.0f %11.0f %11.0f %11.2f\n", name, r.t.gathered, r.t.extraction,
                  r.t.mapping, r.t.extract_profile, r.t.encode, r.t.builder, r.t.chain(), ratio);
      if (r.points_differing != 0) {
        std::printf("  the column stream's points differ from frame_extractor's in %llu lines\n",
                    static_cast<unsigned long long>(r.points_differing));
        all_ok = false;
      }
      json.begin_row();
      json.add("scene", c.name);
      json.add("mapping", k == 0 ? "exact" : "ray_table");
      json.add("k_timing", k == 2 ? "previous_frame" : "this_frame");
      json.add("gathered_extraction_ns", r.t.gathered);
      json.add("extraction_ns", r.t.extraction);
      json.add("mapping_ns", r.t.mapping);
      json.add("extract_profile_ns", r.t.extract_profile);
      json.add("encode_ns", r.t.encode);
      json.add("builder_ns", r.t.builder);
      json.add("chain_ns", r.t.chain());
      json.add("chain_over_extraction", ratio);
      json.add("points_per_profile", r.points_per_profile);
      json.add("bytes_per_profile", r.bytes_per_profile);
      json.add("table_bytes", static_cast<long long>(rays.size() * 4));
      json.add("table_build_ms", build_ms);
      all_ok = all_ok && r.ok;
    }
    if (ex.map_failed != rt.map_failed)
      std::printf("  (points that did not map: exact %llu, ray table %llu)\n",
                  static_cast<unsigned long long>(ex.map_failed), static_cast<unsigned long long>(rt.map_failed));
    std::printf("\n");
  }
  if (!opt.json_path.empty() && !json.write(opt.json_path, "bench_chain", {{"quick", opt.quick ? "1" : "0"}})) {
    std::fprintf(stderr, "bench_chain: cannot write %s\n", opt.json_path.c_str());
    return 1;
  }
  return all_ok ? 0 : 1;
}
