// The size of the sweeps (tests/calib/calib_sweep_test.cpp, tests/sim/scan_transparent_test.cpp),
// chosen at run time so that the full sweep needs no build of its own: the calibration suite's
// binary runs them small by default and in full under the CTest test ridgeline_calib_sweep_tests
// (label sweep, optimised builds), which sets these variables:
//   RIDGELINE_SWEEP_FULL=1   the full sweep (200 sensors per method; 16 transparent scans)
//   RIDGELINE_SWEEP_GOALS=1  with it, assert the issues' goals (calib sweep: unwarned ratio <= 2,
//                            median <= 1.2)
#ifndef RIDGELINE_TESTS_SWEEP_MODE_HPP
#define RIDGELINE_TESTS_SWEEP_MODE_HPP

#include <cstdlib>
#include <cstring>

namespace ridgeline_test_sweep {

inline bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && std::strcmp(v, "1") == 0;
}
/// The full sweep (else the small one of the unit suites).
inline bool full() { return env_flag("RIDGELINE_SWEEP_FULL"); }
/// The goals are asserted (only with the full sweep).
inline bool goals() { return full() && env_flag("RIDGELINE_SWEEP_GOALS"); }

}  // namespace ridgeline_test_sweep

#endif  // RIDGELINE_TESTS_SWEEP_MODE_HPP
