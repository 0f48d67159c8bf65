// Instruction-count benchmark of the extractor (scripts/bench-insn): runs the streaming
// extractor over the embedded frame `frames` times. The same source builds for the host, for
// AArch64 Linux (frames from the command line) and as Cortex-M firmware (frames fixed at build
// time by RIDGELINE_BENCH_FRAMES, as qemu passes no arguments to it). scripts/bench-insn
// counts the instructions of a run with 0 frames and of one with N frames; the difference over
// N is the extractor's cost per frame, free of start-up and loader instructions.
#include <cstdint>

#include "profile_format.hpp"
#include "sim_frame.hpp"

namespace {

ridgeline_fw::extractor_type extractor;

// Consumes the points so that nothing is optimised away; printed, so a wrong run shows.
std::uint32_t run_frames(std::int32_t frames) noexcept {
  using namespace ridgeline_fw;
  std::uint32_t checksum = 0;
  auto sink = [&checksum](std::int32_t row, const ridgeline::stripe_point& p) noexcept {
    checksum = checksum * 31u + static_cast<std::uint32_t>(row + p.x.q8 + p.peak);
  };
  (void)extractor.configure(firmware_config());
  for (std::int32_t f = 0; f < frames; ++f) {
    (void)extractor.begin(sim_frame::width_px, 8);
    for (std::int32_t y = 0; y < sim_frame::height_px; ++y) {
      const ridgeline::line_view<std::uint8_t> line{sim_frame::pixels + y * sim_frame::width_px,
                                                    sim_frame::width_px};
      (void)extractor.push_line(line, sink);
    }
    (void)extractor.finish(sink);
  }
  return checksum;
}

}  // namespace

#if defined(__arm__) && !defined(__linux__)
#include "semihosting.hpp"

#ifndef RIDGELINE_BENCH_FRAMES
#error "insn_bench.cpp for Cortex-M needs RIDGELINE_BENCH_FRAMES (frames to extract)."
#endif

// Called by startup.cpp.
int firmware_main() {
  const std::uint32_t checksum = run_frames(RIDGELINE_BENCH_FRAMES);
  ridgeline_fw::line_formatter f;
  f.text("checksum ").number(checksum).text("\n");
  char line[ridgeline_fw::line_formatter::capacity_chars + 1] = {};
  for (std::size_t i = 0; i < f.size(); ++i) line[i] = f.data()[i];
  ridgeline_fw::semihosting::write0(line);
  return 0;
}
#else
#include <cstdio>
#include <cstdlib>

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 1;
  std::printf("checksum %d\n", static_cast<int>(run_frames(frames)));
  return 0;
}
#endif
