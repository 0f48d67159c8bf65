// Instruction-count benchmark of the grid detection (scripts/bench-insn, second table): the
// detection of the embedded grid frame once (FLM, RCM, topology), then FLM flm_extra times
// more, RCM rcm_extra times more and the topology topology_extra times more, all on the same
// frame and with the same results. scripts/bench-insn counts the instructions of a run with
// no extra and of runs with N extra of one part; the difference over N is that part's cost per
// frame, free of start-up, loader and output. The same source builds for the host and for
// AArch64 Linux (extras from the command line) and as Cortex-M firmware (extras fixed at build
// time by RIDGELINE_GRID_BENCH_FLM, _RCM, _TOPOLOGY, as qemu passes no arguments to it). It
// prints a checksum of the results' text form (grid_format.hpp) without the refined points'
// floats, which every target must share: candidates, outcomes, counts, topology. The floats
// differ in their last bits between targets that fuse multiply-adds and those that do not
// (firmware_grid compares them with a tolerance), so the points only enter the second checksum.
#include <cstddef>
#include <cstdint>

#include "grid_format.hpp"
#include "grid_frame.hpp"

namespace {

ridgeline_fw::grid_state state;

// FNV-1a over the text form (one line per write): h over the lines without floats, all over all.
struct hash_tx {
  std::uint32_t h = 2166136261u;
  std::uint32_t all = 2166136261u;
  void write(const char* data, std::size_t size) noexcept {
    const bool floats = size > 0 && (data[0] == 'p' || data[0] == 'q');
    for (std::size_t i = 0; i < size; ++i) {
      if (!floats) h = (h ^ static_cast<unsigned char>(data[i])) * 16777619u;
      all = (all ^ static_cast<unsigned char>(data[i])) * 16777619u;
    }
  }
};
std::uint32_t points_checksum = 0;

std::uint32_t run(std::int32_t flm_extra, std::int32_t rcm_extra, std::int32_t topology_extra) noexcept {
  using namespace ridgeline_fw;
  const ridgeline::image_view<std::uint8_t> img{grid_frame::pixels, grid_frame::width_px, grid_frame::height_px,
                                                grid_frame::width_px, 8};
  for (std::int32_t k = 0; k <= flm_extra; ++k) grid_run_flm(img, state);
  for (std::int32_t k = 0; k <= rcm_extra; ++k) grid_run_rcm(img, state);
  grid_run_topology(state);
  for (std::int32_t k = 0; k < topology_extra; ++k)
    state.topology_status = state.topology.build(state.points, state.refined, grid_topology_config());
  hash_tx tx;
  write_grid(tx, grid_frame::width_px, grid_frame::height_px, state);
  points_checksum = tx.all;
  return tx.h;
}

}  // namespace

#if defined(__arm__) && !defined(__linux__)
#include "semihosting.hpp"

#if !defined(RIDGELINE_GRID_BENCH_FLM) || !defined(RIDGELINE_GRID_BENCH_RCM) || !defined(RIDGELINE_GRID_BENCH_TOPOLOGY)
#error "grid_insn_bench.cpp for Cortex-M needs RIDGELINE_GRID_BENCH_FLM, _RCM and _TOPOLOGY (extra runs)."
#endif

// Called by startup.cpp.
int firmware_main() {
  const std::uint32_t checksum = run(RIDGELINE_GRID_BENCH_FLM, RIDGELINE_GRID_BENCH_RCM, RIDGELINE_GRID_BENCH_TOPOLOGY);
  ridgeline_fw::line_formatter f;
  f.text("checksum ").number(checksum).text(" candidates ").number(state.flm.candidates);
  f.text(" refined ").number(static_cast<std::uint32_t>(state.refined)).text(" points ").number(points_checksum);
  f.text("\n");
  char line[ridgeline_fw::line_formatter::capacity_chars + 1] = {};
  for (std::size_t i = 0; i < f.size(); ++i) line[i] = f.data()[i];
  ridgeline_fw::semihosting::write0(line);
  return 0;
}
#else
#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  const int flm = argc > 1 ? std::atoi(argv[1]) : 0;
  const int rcm = argc > 2 ? std::atoi(argv[2]) : 0;
  const int topology = argc > 3 ? std::atoi(argv[3]) : 0;
  const std::uint32_t checksum = run(flm, rcm, topology);
  std::printf("checksum %d candidates %d refined %d points %d\n", static_cast<int>(checksum),
              static_cast<int>(state.flm.candidates), static_cast<int>(state.refined), static_cast<int>(points_checksum));
  return 0;
}
#endif
