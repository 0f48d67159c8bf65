// The Cortex-M4/M7 (ARMv7E-M DSP) form of the event scan, detail/event_scan_dsp.hpp: its masks
// against the scalar definition. On hosts the byte instructions are emulated, so this checks
// the word arithmetic (the excess over kw - 1, the non-zero-byte gather by multiplication);
// the instructions themselves are checked where they run, by the firmware's profile under qemu
// (scripts/cross-check cortex-m).
#include <doctest/doctest.h>

#include <cstdint>
#include <random>

#include "ridgeline/detail/event_scan.hpp"
#include "ridgeline/detail/event_scan_dsp.hpp"

namespace ridgeline_test_event_scan_dsp {

using namespace ridgeline;

namespace {
void check(const std::uint8_t* a, const std::uint8_t* b, std::int32_t kw) {
  const detail::event_masks r0 = detail::block_events_scalar(a, b, kw);
  const detail::event_masks r1 = detail::block_events_scalar(a + 16, b + 16, kw);
  std::uint32_t rising = 0, falling = 0;
  detail::dsp::block_events(a, b, kw, rising, falling);
  REQUIRE(rising == r0.rising);
  REQUIRE(falling == r0.falling);
  detail::dsp::block_events(a + 16, b + 16, kw, rising, falling);
  REQUIRE(rising == r1.rising);
  REQUIRE(falling == r1.falling);
  REQUIRE(detail::dsp::pair_has_event(a, b, kw) == (r0.any() || r1.any()));
}
}  // namespace

TEST_CASE("event scan dsp: the word form's masks equal the scalar ones") {
  std::mt19937 rng(17);
  std::uint8_t a[32], b[32];
  for (int trial = 0; trial < 8000; ++trial) {
    // Differences spread from a few DN to the whole range, so that every K meets steps just
    // below, at and above it; the edge levels 0 and 255 often.
    const int spread = 1 + static_cast<int>(rng() % 255);
    for (int i = 0; i < 32; ++i) {
      int base = static_cast<int>(rng() % 256);
      if (rng() % 8 == 0) base = rng() % 2 ? 255 : 0;
      int other = base + static_cast<int>(rng() % (2 * spread + 1)) - spread;
      other = other < 0 ? 0 : (other > 255 ? 255 : other);
      a[i] = static_cast<std::uint8_t>(base);
      b[i] = static_cast<std::uint8_t>(other);
    }
    const std::int32_t kw = trial % 16 == 0 ? (trial % 32 == 0 ? 1 : 255) : 1 + static_cast<std::int32_t>(rng() % 255);
    check(a, b, kw);
  }
}

TEST_CASE("event scan dsp: a step of exactly kw counts, kw - 1 does not, in every lane") {
  for (std::int32_t kw : {1, 2, 36, 127, 128, 129, 254, 255}) {
    for (int lane = 0; lane < 32; ++lane) {
      for (int delta : {kw - 1, kw, -kw, -(kw - 1)}) {
        std::uint8_t a[32], b[32];
        for (int i = 0; i < 32; ++i) a[i] = b[i] = static_cast<std::uint8_t>(100 + (i % 3));
        // The step placed at both ends of the pixel range where it fits.
        for (int low : {0, 255 - (delta < 0 ? -delta : delta)}) {
          const int d = delta < 0 ? -delta : delta;
          if (low < 0 || low + d > 255) continue;
          a[lane] = static_cast<std::uint8_t>(delta >= 0 ? low + d : low);
          b[lane] = static_cast<std::uint8_t>(delta >= 0 ? low : low + d);
          check(a, b, kw);
        }
      }
    }
  }
}

}  // namespace ridgeline_test_event_scan_dsp
