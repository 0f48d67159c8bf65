// ridgeline firmware: the laser-grid detection of one frame (issue 14: FLM, RCM, topology) with
// the settings, the storage and the text form shared by the Cortex-M images (grid_fw.cpp,
// grid_only.cpp, grid_insn_bench.cpp) and their host builds (host/grid_host_reference.cpp,
// scripts/bench-insn), so that every target runs the very same code on the same frame.
//
// Settings: the embedded frame's (host/grid_frame_gen.cpp): strips 3 px wide (FWHM), grid
// spacing about 38 px. Storage: static, no heap; FLM runs band by band over an integral image
// of grid_band_rows rows and its margins (80.9 KB for 320 px, with its coarse rows 88.6 KB), so
// that it fits cortex-m.ld's 128 KB RAM with 30 KB of stack.
//
// Text form, one line each (integers only):
//   grid <w>x<h> 8-bit
//   flm <status> <background> <noise> <contrast> <usable> <candidates> <maxima> <raw> <overflow>
//   c <k> <u_px> <v_px> <response> <merged_count> <refine_outcome>     per FLM candidate
//   rcm <status> <refined>
//   p <k> <outcome> <u_q16> <v_q16> <h_centres> <v_centres> <outliers> <cov_uu_q32> <cov_uv_q32>
//     <cov_vv_q32>                                                    per refined point
//   q <k> <u> <v> <cov_uu> <cov_uv> <cov_vv> <h_slope> <v_slope>       the same point's floats as
//                                                                     their IEEE-754 bit patterns
//   topology <links> <bridged> <components> <main_size> <isolated> <conflicts>
//   n <k> <i> <j> <indexed>                                           per point
//   end
// u_q16 and v_q16 are the point in 1/65536 px (rounded), below float's resolution at 320 px
// (1/32768 px), and the covariance in 2^-32 px^2, so that a comparison with a tolerance can read
// them; the q lines are exact.
#ifndef RIDGELINE_FIRMWARE_GRID_FORMAT_HPP
#define RIDGELINE_FIRMWARE_GRID_FORMAT_HPP

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "profile_format.hpp"
#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/grid/flm.hpp"
#include "ridgeline/grid/rcm.hpp"
#include "ridgeline/grid/topology.hpp"
#include "ridgeline/grid/types.hpp"

namespace ridgeline_fw {

/// Crossings one frame may hold (the embedded frame has 35).
constexpr std::int32_t grid_max_crossings = 64;
/// det(H) maxima per band (with its margins) before FLM counts an overflow.
constexpr std::int32_t grid_peak_capacity = 160;
/// Image rows FLM decides per band; its integral image covers them and 2 margins.
constexpr std::int32_t grid_band_rows = 24;
/// The widest frame the storage is sized for, px.
constexpr std::int32_t grid_max_width_px = 320;

constexpr ridgeline::grid::flm_config grid_flm_config() noexcept {
  ridgeline::grid::flm_config c{};
  c.strip_width_px = 3;
  return c;
}

/// RCM for strips of 3 px FWHM (sigma 1.27 px) and a spacing of 38 px: R = 15.2 px.
inline ridgeline::grid::rcm_config grid_rcm_config() noexcept {
  return ridgeline::grid::rcm_config_for(3.0f / 2.3548f, 38.0f);
}

/// The topology for the same spacing. The frame's sphere bends the strips by more than the
/// default 4 degrees between neighbours and changes the spacing along them by more than 12 %
/// (it is 2.6 spacings wide in a 320 px frame), so both limits are wider than the defaults.
inline ridgeline::grid::topology_config grid_topology_config() noexcept {
  ridgeline::grid::topology_config c;
  c.spacing_px = 38.0f;
  c.max_angle_rad = 0.25f;
  c.step_tolerance = 0.25f;
  return c;
}

/// FLM's workspace: the band's integral image with its margins and three rows of coarse responses.
constexpr std::size_t grid_workspace_words =
    ridgeline::grid::flm_workspace_words(grid_max_width_px, grid_band_rows, grid_flm_config());

/// Everything the detection of one frame writes: static in the images (.bss).
struct grid_state {
  std::uint32_t flm_words[grid_workspace_words];
  ridgeline::grid::flm_peak peaks[grid_peak_capacity];
  ridgeline::grid::crossing_candidate candidates[grid_max_crossings];
  ridgeline::grid::crossing_point points[grid_max_crossings];
  ridgeline::grid::grid_topology<grid_max_crossings> topology;
  ridgeline::grid::flm_report flm{};
  ridgeline::status flm_status = ridgeline::status::ok;
  ridgeline::status rcm_status = ridgeline::status::ok;
  ridgeline::status topology_status = ridgeline::status::ok;
  std::size_t refined = 0;  ///< points with outcome ok
  /// Each candidate's refine_outcome (points[] is compacted for the topology).
  std::uint8_t outcomes[grid_max_crossings] = {};
};

/// FLM over the frame (find_crossings: the levels, then band by band).
inline void grid_run_flm(const ridgeline::image_view<std::uint8_t>& img, grid_state& s) noexcept {
  const ridgeline::grid::flm_workspace ws{s.flm_words, grid_workspace_words, s.peaks, grid_peak_capacity};
  s.flm_status = ridgeline::grid::find_crossings(img, grid_flm_config(), ws, s.candidates, grid_max_crossings, s.flm);
}

/// RCM on every candidate FLM wrote.
inline void grid_run_rcm(const ridgeline::image_view<std::uint8_t>& img, grid_state& s) noexcept {
  const ridgeline::result<ridgeline::grid::rcm_refiner> r = ridgeline::grid::rcm_refiner::create(grid_rcm_config());
  if (!r) {
    s.rcm_status = r.error();
    return;
  }
  s.rcm_status = r.value().refine_all(img, s.candidates, static_cast<std::size_t>(s.flm.candidates), s.points,
                                      grid_max_crossings, &s.refined);
}

/// The topology of the refined points (those with outcome ok, compacted to the front first).
inline void grid_run_topology(grid_state& s) noexcept {
  std::size_t n = 0;
  for (std::int32_t k = 0; k < s.flm.candidates; ++k) s.outcomes[k] = static_cast<std::uint8_t>(s.points[k].outcome);
  for (std::int32_t k = 0; k < s.flm.candidates; ++k)
    if (s.points[k].outcome == ridgeline::grid::refine_outcome::ok) s.points[n++] = s.points[k];
  s.topology_status = s.topology.build(s.points, n, grid_topology_config());
}

/// The whole detection of one frame.
inline void grid_detect(const ridgeline::image_view<std::uint8_t>& img, grid_state& s) noexcept {
  grid_run_flm(img, s);
  grid_run_rcm(img, s);
  grid_run_topology(s);
}

namespace detail {
inline std::int32_t float_bits(float f) noexcept {
  std::int32_t b = 0;
  std::memcpy(&b, &f, sizeof b);
  return b;
}
// x * 2^shift rounded, clamped to int32.
inline std::int32_t fixed(float x, float scale) noexcept {
  const float s = x * scale;
  if (!(s > -2147483520.0f)) return -2147483647 - 1;
  if (!(s < 2147483520.0f)) return 2147483647;
  return static_cast<std::int32_t>(s < 0.0f ? s - 0.5f : s + 0.5f);
}
inline std::int32_t q16(float px) noexcept { return fixed(px, 65536.0f); }
inline std::int32_t q32(float px2) noexcept { return fixed(px2, 4294967296.0f); }
template <typename Tx>
void send(Tx& tx, line_formatter& f) noexcept {
  f.text("\n");
  tx.write(f.data(), f.size());
  f.clear();
}
}  // namespace detail

/// Writes the detection's results in the text form above. The points are those grid_detect
/// left: after grid_run_topology, the ok points compacted to the front (refined of them).
template <typename Tx>
void write_grid(Tx& tx, std::int32_t width_px, std::int32_t height_px, const grid_state& s) noexcept {
  using detail::send;
  line_formatter f;
  f.text("grid ").number(width_px).text("x").number(height_px).text(" 8-bit");
  send(tx, f);
  const ridgeline::grid::flm_report& r = s.flm;
  f.text("flm ").number(static_cast<std::int32_t>(s.flm_status)).text(" ").number(r.levels.background_dn);
  f.text(" ").number(r.levels.noise_dn).text(" ").number(r.levels.contrast_dn).text(" ");
  f.number(static_cast<std::int32_t>(r.levels.usable)).text(" ").number(r.candidates).text(" ").number(r.maxima);
  f.text(" ").number(r.raw_detections).text(" ").number(r.candidate_overflow + r.peak_overflow);
  send(tx, f);
  for (std::int32_t k = 0; k < r.candidates && k < grid_max_crossings; ++k) {
    const ridgeline::grid::crossing_candidate& c = s.candidates[k];
    f.text("c ").number(k).text(" ").number(c.u_px).text(" ").number(c.v_px).text(" ").number(c.response);
    f.text(" ").number(static_cast<std::int32_t>(c.merged_count)).text(" ").number(static_cast<std::int32_t>(s.outcomes[k]));
    send(tx, f);
  }
  f.text("rcm ").number(static_cast<std::int32_t>(s.rcm_status)).text(" ").number(static_cast<std::int32_t>(s.refined));
  send(tx, f);
  for (std::size_t k = 0; k < s.refined; ++k) {
    const ridgeline::grid::crossing_point& p = s.points[k];
    const std::int32_t i = static_cast<std::int32_t>(k);
    f.text("p ").number(i).text(" ").number(static_cast<std::int32_t>(p.outcome)).text(" ");
    f.number(detail::q16(p.u_px)).text(" ").number(detail::q16(p.v_px)).text(" ");
    f.number(static_cast<std::int32_t>(p.horizontal_centres)).text(" ").number(static_cast<std::int32_t>(p.vertical_centres));
    f.text(" ").number(static_cast<std::int32_t>(p.outliers_removed)).text(" ").number(detail::q32(p.cov_uu_px2));
    f.text(" ").number(detail::q32(p.cov_uv_px2)).text(" ").number(detail::q32(p.cov_vv_px2));
    send(tx, f);
    f.text("q ").number(i);
    const float fs[7] = {p.u_px, p.v_px, p.cov_uu_px2, p.cov_uv_px2, p.cov_vv_px2, p.horizontal_slope, p.vertical_slope};
    for (float v : fs) f.text(" ").number(detail::float_bits(v));
    send(tx, f);
  }
  const ridgeline::grid::topology_stats& t = s.topology.stats();
  f.text("topology ").number(static_cast<std::int32_t>(s.topology_status)).text(" ").number(t.links).text(" ");
  f.number(t.bridged_links).text(" ").number(t.components).text(" ").number(t.main_size).text(" ");
  f.number(t.isolated).text(" ").number(t.conflicting_links);
  send(tx, f);
  for (std::size_t k = 0; k < s.topology.size(); ++k) {
    const ridgeline::grid::grid_node& n = s.topology.node(k);
    f.text("n ").number(static_cast<std::int32_t>(k)).text(" ").number(static_cast<std::int32_t>(n.i)).text(" ");
    f.number(static_cast<std::int32_t>(n.j)).text(" ").number(static_cast<std::int32_t>(n.indexed));
    send(tx, f);
  }
  f.text("end");
  send(tx, f);
}

}  // namespace ridgeline_fw

#endif  // RIDGELINE_FIRMWARE_GRID_FORMAT_HPP
