// Memory of the extractor: the static size of its state for each frame size (everything lives
// in the object: no heap), and the heap allocations counted while extracting (must be zero).
//
//   bench_extract_memory [--quick] [--json FILE]
#include <cstdint>
#include <cstdio>
#include <vector>

#include "../common/alloc_counter.hpp"
#include "../common/report.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;

namespace {

template <std::int32_t MaxColumn>
long long run(int w, int h, bench::json_rows& json, int frames) {
  using rows_extractor = stripe_extractor<std::uint8_t, 8>;
  using frame_cols = frame_extractor<std::uint8_t, MaxColumn, 8>;
  static frame_cols fx;
  const sim::stripe_scenario sc = sim::make_scenario(sim::scenario_id::clean, w, h);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
  std::vector<sim::truth_row> truth(static_cast<std::size_t>(h));
  std::vector<stripe_point> pts(static_cast<std::size_t>(h));
  mutable_image_view<std::uint8_t> mv{img.data(), w, h, w, 8};
  if (sim::render_stripe_frame(sc, 3, mv, truth.data(), truth.size()) != status::ok) return -1;
  const long long before = bench::heap_allocations.load();
  for (int f = 0; f < frames; ++f)
    if (fx.extract(mv.view(), pts.data(), pts.size()) != status::ok) return -1;
  const long long allocs = bench::heap_allocations.load() - before;
  const std::size_t out_bytes = static_cast<std::size_t>(h) * sizeof(stripe_point);
  std::printf("%5dx%-5d %14zu %18zu %16zu %12lld\n", w, h, sizeof(rows_extractor), sizeof(frame_cols), out_bytes,
              allocs);
  char frame[24];
  std::snprintf(frame, sizeof frame, "%dx%d", w, h);
  json.begin_row();
  json.add("frame", frame);
  json.add("stripe_extractor_bytes", static_cast<long long>(sizeof(rows_extractor)));
  json.add("frame_extractor_cols_bytes", static_cast<long long>(sizeof(frame_cols)));
  json.add("profile_bytes", static_cast<long long>(out_bytes));
  json.add("heap_allocations", allocs);
  return allocs;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  const int frames = opt.quick ? 2 : 20;
  bench::json_rows json;
  std::printf("Extractor memory (8-bit, 8 candidates per line). stripe_extractor serves any row length;\n"
              "frame_extractor adds a column buffer of the frame height for axis cols.\n\n");
  std::printf("%-11s %14s %18s %16s %12s\n", "frame", "stripe_extr_B", "frame_extr_cols_B", "profile_B", "heap_allocs");
  long long total = 0;
  total += run<480>(640, 480, json, frames);
  total += run<1024>(1280, 1024, json, frames);
  total += run<256>(2048, 256, json, frames);
  total += run<2048>(2048, 2048, json, frames);
  std::printf("\nsizeof(candidate) = %zu B, sizeof(stripe_point) = %zu B, sizeof(run_screen) = %zu B\n",
              sizeof(candidate), sizeof(stripe_point), sizeof(run_screen));
  std::printf("Heap allocations during extraction: %lld (goal 0): %s\n", total, total == 0 ? "met" : "NOT MET");
  if (!opt.json_path.empty() && !json.write(opt.json_path, "extract_memory", {})) return 1;
  return total == 0 ? 0 : 1;
}
