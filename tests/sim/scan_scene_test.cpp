// Tests of the scan simulator: volumes (analytic against numeric), geometry against the
// calibration's own camera model (calib/camera_model.hpp, a separate implementation from
// sim's), the rendered stripe against its truth, occlusion and laser shadow against ray-sphere
// intersections written out here, reflections, dropouts, determinism and bad inputs.
#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim_test_support.hpp"
#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/calib/mapping.hpp"
#include "ridgeline/sim/scan_scene.hpp"

// A namespace per file: the tests may build as one unity translation unit.
namespace ridgeline_test_scan_scene {

namespace {

using ridgeline::mutable_image_view;
using ridgeline::status;
namespace sim = ridgeline::sim;
namespace calib = ridgeline::calib;

using sim_test::owned_image;

// One frame with everything it produced.
struct frame {
  owned_image img{640, 480};
  std::vector<sim::scan_column_truth> truth = std::vector<sim::scan_column_truth>(640);
  sim::scan_frame_info info{};
  status st = status::ok;
};

sim::scan_workspace& workspace() {
  static std::unique_ptr<sim::scan_workspace> ws(new sim::scan_workspace);
  return *ws;
}

void render(const sim::scan_setup& s, const sim::scan_part& p, std::int32_t n, frame& f) {
  f.st = sim::render_scan_frame(s, p, n, f.img.view(), f.truth.data(), f.truth.size(), workspace(), &f.info);
}

sim::scan_setup quiet_setup() {
  sim::scan_setup s;
  s.scene.stripe_look.noise_sigma_dn = 0.0;
  s.scene.stripe_look.background_dn = 0.0;
  s.frame_count = 1;
  return s;
}

// The setup whose frame 0 has the laser at part Y = y.
sim::scan_setup at_part_y(sim::scan_setup s, double y) {
  s.y_start_mm = y;
  s.frame_count = 1;
  return s;
}

// Expectations from calib/camera_model.hpp.
bool project_calib(const sim::calib_scene& s, const Eigen::Vector3d& world, double& u, double& v) {
  const auto r = calib::project_px(s.camera, calib::to_camera(s.world_to_camera, world));
  if (!r) return false;
  u = r->x();
  v = r->y();
  return true;
}

// World X of the point of the line (Y = y_line, Z = 0) that projects to column u (the
// projection's u grows with X along this line), by bisection with calib's projection.
double line_x_at_column(const sim::calib_scene& s, double y_line, double u) {
  double lo = -50.0, hi = 130.0;
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    double um = 0.0, vm = 0.0;
    REQUIRE(project_calib(s, Eigen::Vector3d(mid, y_line, 0.0), um, vm));
    if (um < u) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// Whether the open segment from p to q passes inside the upper half of the sphere (c, r).
bool segment_hits_upper_sphere(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& c, double r) {
  const Eigen::Vector3d d = q - p;
  const Eigen::Vector3d m = p - c;
  const double a = d.dot(d), b = 2.0 * m.dot(d), cc = m.dot(m) - r * r;
  const double disc = b * b - 4.0 * a * cc;
  if (disc <= 0.0) return false;
  const double t0 = (-b - std::sqrt(disc)) / (2.0 * a), t1 = (-b + std::sqrt(disc)) / (2.0 * a);
  // The chord inside the sphere is [t0, t1]; it is in the upper half when some point of it
  // within (0, 1) has z > c.z (z is linear in t: check the clipped ends).
  const double lo = std::fmax(t0, 1e-9), hi = std::fmin(t1, 1.0);
  if (lo >= hi) return false;
  return p.z() + lo * d.z() > c.z() || p.z() + hi * d.z() > c.z();
}

Eigen::Vector3d camera_centre(const sim::calib_scene& s) {
  return -(s.world_to_camera.R.transpose() * s.world_to_camera.t_mm);
}

sim::scan_part flat_part() {
  sim::scan_part p;
  p.substrate = sim::scan_substrate{};
  return p;
}

// A hemisphere of radius r at part (x, y) on the flat substrate Z = 0, opaque.
sim::scan_part dome_part(double x, double y, double r) {
  sim::scan_part p = flat_part();
  sim::scan_feature f;
  f.width_mm = 2.0 * r;
  f.height_mm = r;
  f.start_x_mm = x;
  f.start_y_mm = y;
  f.piece_count = 0;
  f.transparent = false;
  REQUIRE(p.try_add(f) == status::ok);
  return p;
}

}  // namespace

TEST_CASE("scan_scene: analytic and numeric volumes agree") {
  // Midpoint rule with a kink at the rim: the error falls as step^2; measured at 0.01 mm it
  // is below 3e-5 relative for every ready-made feature (the hemisphere, whose rim is
  // vertical, is the worst), so 1e-4 is the bound; at 0.05 mm, 25 times that.
  const sim::scan_part parts[4] = {sim::make_straight_bead_part(), sim::make_curved_bead_part(),
                                   sim::make_annular_bead_part(), sim::make_dots_part()};
  for (const sim::scan_part& p : parts) {
    REQUIRE(sim::validate(p) == status::ok);
    double sum = 0.0;
    for (std::int32_t i = 0; i < p.feature_count; ++i) {
      const sim::scan_feature& f = p.features[static_cast<std::size_t>(i)];
      const double a = sim::feature_volume_mm3(f);
      const double n1 = sim::numeric_volume_mm3(f, 0.01);
      const double n5 = sim::numeric_volume_mm3(f, 0.05);
      CHECK(std::fabs(n1 - a) < 1e-4 * a);
      CHECK(std::fabs(n5 - a) < 2.5e-3 * a);
      sum += a;
    }
    CHECK(sim::part_volume_mm3(p) == doctest::Approx(sum).epsilon(1e-12));
    // Footprints do not overlap: the union's integral is the sum.
    CHECK(std::fabs(sim::numeric_part_volume_mm3(p, 0.02) - sum) < 4e-4 * sum);
  }
  // The formulas themselves: a half disc and a hemisphere.
  sim::scan_feature hemi;
  hemi.width_mm = 2.0;
  hemi.height_mm = 1.0;
  CHECK(sim::cross_section_area_mm2(hemi) == doctest::Approx(3.14159265358979 / 2.0).epsilon(1e-12));
  CHECK(sim::cap_volume_mm3(hemi) == doctest::Approx(2.0 * 3.14159265358979 / 3.0).epsilon(1e-12));
  // Ready-made values stated in scan_part.hpp.
  CHECK(sim::part_volume_mm3(sim::make_straight_bead_part()) == doctest::Approx(24.99).epsilon(1e-3));
  CHECK(sim::part_volume_mm3(sim::make_curved_bead_part()) == doctest::Approx(18.49).epsilon(1e-3));
  CHECK(sim::part_volume_mm3(sim::make_annular_bead_part()) == doctest::Approx(19.28).epsilon(1e-3));
  CHECK(sim::part_volume_mm3(sim::make_dots_part()) == doctest::Approx(10.86).epsilon(1e-3));
}

TEST_CASE("scan_scene: part heights follow the shape") {
  const sim::scan_part p = sim::make_annular_bead_part();
  const sim::scan_substrate& s = p.substrate;
  // On the ring's centre line the bead stands its full height; in the hole and outside, none.
  CHECK(sim::part_height_mm(p, 44.0, 12.0) == doctest::Approx(sim::substrate_z_mm(s, 44.0, 12.0) + 0.5).epsilon(1e-12));
  CHECK(sim::part_height_mm(p, 38.0, 12.0) == doctest::Approx(sim::substrate_z_mm(s, 38.0, 12.0)).epsilon(1e-12));
  CHECK(sim::part_height_mm(p, 38.0, 18.8) == doctest::Approx(sim::substrate_z_mm(s, 38.0, 18.8)).epsilon(1e-12));
  // Rim: zero height at half width from the path.
  CHECK(sim::feature_height_mm(p.features[0], 44.7, 12.0) == doctest::Approx(0.0));
  // The S-bead passes through its joint (36, 12) at full height.
  CHECK(sim::feature_height_mm(sim::make_curved_bead_part().features[0], 36.0, 12.0) == doctest::Approx(0.6).epsilon(1e-9));
  // Bad features are refused.
  sim::scan_feature f;
  f.height_mm = 1.0;  // above half the width
  CHECK(sim::validate(f) == status::invalid_argument);
  f = sim::scan_feature{};
  f.piece_count = 1;
  f.pieces[0] = sim::bead_piece{5.0, 2.0};  // radius 0.5 mm below the half width 0.8
  CHECK(sim::validate(f) == status::invalid_argument);
  f.pieces[0] = sim::bead_piece{5.0, 0.0};
  f.closed = true;  // a straight path does not close
  CHECK(sim::validate(f) == status::invalid_argument);
}

TEST_CASE("scan_scene: a flat substrate gives the stripe where calib's projection puts the line") {
  const sim::scan_setup s = quiet_setup();
  frame f;
  render(s, flat_part(), 0, f);
  REQUIRE(f.st == status::ok);
  const double y_line = s.scene.laser_in_world.d_mm;  // vertical plane Y = 34.5
  CHECK(f.info.columns_present == 640);
  double worst_v = 0.0, worst_point = 0.0;
  for (std::int32_t x = 0; x < 640; ++x) {
    const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
    REQUIRE(t.present);
    CHECK(t.crossings == 1);
    CHECK(t.feature == -1);
    // Independent expectation: the line point that calib projects to this column.
    const double X = line_x_at_column(s.scene, y_line, x);
    double u = 0.0, v = 0.0;
    REQUIRE(project_calib(s.scene, Eigen::Vector3d(X, y_line, 0.0), u, v));
    worst_v = std::fmax(worst_v, std::fabs(v - t.v_px));
    worst_point = std::fmax(worst_point, std::fabs(t.world_mm[0] - X) + std::fabs(t.world_mm[1] - y_line) +
                                             std::fabs(t.world_mm[2]));
  }
  CHECK(worst_v < 1e-6);
  CHECK(worst_point < 1e-6);
}

TEST_CASE("scan_scene: a calibration of the scene maps the truth back to the surface") {
  // The exact calibration through calib/mapping.hpp (calib's own camera model): every truth
  // (u, v) maps to its world point, which lies on the part's surface in the frame's pose.
  const sim::scan_part p = sim::make_curved_bead_part();
  const sim::scan_setup s = at_part_y(quiet_setup(), 12.0);  // through the S's middle
  frame f;
  render(s, p, 0, f);
  REQUIRE(f.st == status::ok);
  const calib::sensor_calibration cal = sim::exact_sensor_calibration(s.scene);
  const double offset = sim::frame_offset_y_mm(s, 0);
  int on_bead = 0;
  double worst = 0.0, worst_surface = 0.0;
  for (std::int32_t x = 0; x < 640; ++x) {
    const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
    if (!t.present) continue;
    const auto w = calib::map_to_world(cal, x, t.v_px);
    REQUIRE(w);
    worst = std::fmax(worst, (*w - Eigen::Vector3d(t.world_mm[0], t.world_mm[1], t.world_mm[2])).norm());
    CHECK(t.part_mm[1] == doctest::Approx(t.world_mm[1] - offset));
    worst_surface = std::fmax(worst_surface, std::fabs(sim::part_height_mm(p, t.part_mm[0], t.part_mm[1]) - t.part_mm[2]));
    on_bead += t.feature == 0 ? 1 : 0;
  }
  CHECK(worst < 1e-6);
  CHECK(worst_surface < 1e-9);
  CHECK(on_bead > 40);  // the S runs along the line here: a long stretch on the bead
}

TEST_CASE("scan_scene: the truth v is the rendered stripe's centroid") {
  const sim::scan_part parts[2] = {sim::make_curved_bead_part(), sim::make_dots_part()};
  const double ys[2] = {8.5, 10.3};
  double worst = 0.0;
  int checked = 0;
  for (int k = 0; k < 2; ++k) {
    sim::scan_setup s = at_part_y(quiet_setup(), ys[k]);
    s.reflection.enabled = false;
    frame f;
    render(s, parts[k], 0, f);
    REQUIRE(f.st == status::ok);
    for (std::int32_t x = 12; x < 628; ++x) {
      // Columns with one crossing in a straight, gentle stretch of stripe: within 12 columns
      // (beyond the blur's reach) the stripe is present, single and within 0.5 px of the
      // tangent at x. A centroid along a column is unbiased for a straight line; a kink or
      // another piece of stripe (a dot's wall) nearby pulls it.
      const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
      const double slope = 0.5 * (f.truth[static_cast<std::size_t>(x + 1)].v_px - f.truth[static_cast<std::size_t>(x - 1)].v_px);
      bool clean = std::fabs(slope) < 1.0;
      for (std::int32_t d = -12; d <= 12 && clean; ++d) {
        const sim::scan_column_truth& n = f.truth[static_cast<std::size_t>(x + d)];
        clean = n.present && n.crossings == 1 && !n.occluded && !n.shadowed &&
                std::fabs(n.v_px - (t.v_px + slope * d)) < 0.5;
      }
      if (!clean) continue;
      const std::int32_t r0 = static_cast<std::int32_t>(std::floor(t.v_px)) - 9;
      double sw = 0.0, swv = 0.0;
      for (std::int32_t y = r0; y <= r0 + 19; ++y) {
        if (y < 0 || y >= 480) continue;
        sw += f.img.at(x, y);
        swv += f.img.at(x, y) * y;
      }
      REQUIRE(sw > 0.0);
      worst = std::fmax(worst, std::fabs(swv / sw - t.v_px));
      ++checked;
    }
  }
  MESSAGE("centroid vs truth over " << checked << " columns: worst " << worst << " px");
  CHECK(checked > 800);
  // 8-bit quantisation of a 180 DN ridge limits the centroid to about 0.02 px.
  CHECK(worst < 0.05);
}

TEST_CASE("scan_scene: behind a tall dome the stripe is missing where the camera's rays meet it") {
  // A hemisphere of radius 2 mm at part (38, 10); the laser 2.1 mm behind its centre (on the
  // side away from the camera) lights only the substrate, part of which the dome hides.
  const double r = 2.0, xc = 38.0, yc = 10.0, behind = 2.1;
  const sim::scan_part p = dome_part(xc, yc, r);
  const sim::scan_setup s = at_part_y(quiet_setup(), yc + behind);
  frame f;
  render(s, p, 0, f);
  REQUIRE(f.st == status::ok);
  const double y_line = s.scene.laser_in_world.d_mm;
  const Eigen::Vector3d dome(xc, y_line - behind, 0.0);  // world
  const Eigen::Vector3d cam = camera_centre(s.scene);
  std::vector<int> hidden(640);
  for (std::int32_t x = 0; x < 640; ++x) {
    const Eigen::Vector3d pt(line_x_at_column(s.scene, y_line, x), y_line, 0.0);
    hidden[static_cast<std::size_t>(x)] = segment_hits_upper_sphere(pt, cam, dome, r) ? 1 : 0;
  }
  int n_hidden = 0, compared = 0;
  for (std::int32_t x = 1; x < 639; ++x) {
    const int hx = hidden[static_cast<std::size_t>(x)];
    n_hidden += hx;
    // Skip the columns at the interval's ends (the march step and the pixel grid decide them).
    if (hidden[static_cast<std::size_t>(x - 1)] != hx || hidden[static_cast<std::size_t>(x + 1)] != hx) continue;
    const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
    CHECK(t.present == (hx == 0));
    if (hx != 0) CHECK(t.occluded);
    ++compared;
  }
  MESSAGE("occluded columns by ray-sphere: " << n_hidden);
  CHECK(n_hidden > 10);
  CHECK(compared > 600);
  CHECK(f.info.occluded > 0);
  CHECK(f.info.shadowed == 0);
}

TEST_CASE("scan_scene: a dome in the laser plane casts the emitter's shadow") {
  // The emitter moved 250 mm along -X: its rays come in at 59 degrees and the dome, cut
  // through its centre, shadows the substrate beyond it on +X.
  const double r = 2.0, xc = 38.0, yc = 10.0;
  const sim::scan_part p = dome_part(xc, yc, r);
  sim::scan_setup s = at_part_y(quiet_setup(), yc);
  s.emitter_shift_mm = -250.0;
  frame f;
  render(s, p, 0, f);
  REQUIRE(f.st == status::ok);
  const double y_line = s.scene.laser_in_world.d_mm;
  const Eigen::Vector3d e = sim::laser_emitter_world(s);
  CHECK(e.x() == doctest::Approx(38.0 - 250.0));
  CHECK(e.z() == doctest::Approx(150.0));
  const Eigen::Vector3d dome(xc, y_line, 0.0);
  int n_shadow = 0, compared = 0;
  std::vector<int> shade(640), ground(640);
  for (std::int32_t x = 0; x < 640; ++x) {
    const double X = line_x_at_column(s.scene, y_line, x);
    const Eigen::Vector3d pt(X, y_line, 0.0);
    shade[static_cast<std::size_t>(x)] = segment_hits_upper_sphere(pt, e, dome, r) ? 1 : 0;
    // Columns whose substrate point is clear of the dome's own image (its rim plus a margin
    // for perspective: higher points of the dome project a little further out).
    ground[static_cast<std::size_t>(x)] = (X > xc + r + 0.3 || X < xc - r - 0.3) ? 1 : 0;
  }
  for (std::int32_t x = 1; x < 639; ++x) {
    const int sx = shade[static_cast<std::size_t>(x)];
    n_shadow += sx * ground[static_cast<std::size_t>(x)];
    if (!ground[static_cast<std::size_t>(x)] || shade[static_cast<std::size_t>(x - 1)] != sx ||
        shade[static_cast<std::size_t>(x + 1)] != sx)
      continue;
    const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
    CHECK(t.present == (sx == 0));
    if (sx != 0) CHECK(t.shadowed);
    ++compared;
  }
  MESSAGE("shadowed substrate columns by ray-sphere: " << n_shadow);
  CHECK(n_shadow > 8);
  CHECK(compared > 550);
  // The lit side of the dome is seen on the stripe.
  int on_dome = 0;
  for (const sim::scan_column_truth& t : f.truth) on_dome += t.present && t.feature == 0 ? 1 : 0;
  CHECK(on_dome > 10);
}

TEST_CASE("scan_scene: the secondary reflection appears only where the beam meets a transparent bead") {
  const sim::scan_part bead = sim::make_straight_bead_part();
  const sim::scan_setup s = at_part_y(quiet_setup(), 14.0);
  frame f;
  render(s, bead, 0, f);
  REQUIRE(f.st == status::ok);
  // Columns whose stripe is on the bead (feature 0), and those with a reflection.
  std::int32_t bead_lo = 640, bead_hi = -1;
  for (std::int32_t x = 0; x < 640; ++x)
    if (f.truth[static_cast<std::size_t>(x)].present && f.truth[static_cast<std::size_t>(x)].feature == 0) {
      bead_lo = std::min(bead_lo, x);
      bead_hi = std::max(bead_hi, x);
    }
  REQUIRE(bead_hi > bead_lo + 5);
  int reflections = 0;
  double widest = 0.0;
  std::int32_t widest_x = -1;
  for (std::int32_t x = 0; x < 640; ++x) {
    const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
    if (!t.reflection) continue;
    ++reflections;
    CHECK(x >= bead_lo - 2);
    CHECK(x <= bead_hi + 2);
    if (t.present && std::fabs(t.reflection_v_px - t.v_px) > widest) {
      widest = std::fabs(t.reflection_v_px - t.v_px);
      widest_x = x;
    }
  }
  CHECK(reflections >= bead_hi - bead_lo - 2);
  CHECK(f.info.columns_reflection == reflections);
  MESSAGE("reflection columns " << reflections << ", widest separation " << widest << " px");
  REQUIRE(widest > 1.5);
  // In the image: the reflection adds about relative_intensity * peak at its row.
  sim::scan_setup off = s;
  off.reflection.enabled = false;
  frame g;
  render(off, bead, 0, g);
  REQUIRE(g.st == status::ok);
  const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(widest_x)];
  const std::int32_t row = static_cast<std::int32_t>(std::lround(t.reflection_v_px));
  const double added = f.img.at(widest_x, row) - g.img.at(widest_x, row);
  const double expected = s.reflection.relative_intensity * s.scene.stripe_look.peak_dn;
  CHECK(added > 0.7 * expected);
  CHECK(added < 1.1 * expected);
  for (const sim::scan_column_truth& u : g.truth) CHECK_FALSE(u.reflection);
  // An opaque bead reflects nothing either, and renders as with reflections off.
  sim::scan_part opaque = bead;
  opaque.features[0].transparent = false;
  frame o;
  render(s, opaque, 0, o);
  REQUIRE(o.st == status::ok);
  CHECK(o.info.columns_reflection == 0);
  CHECK(o.img.px == g.img.px);
  // On the bare substrate there is none.
  frame b;
  render(s, flat_part(), 0, b);
  CHECK(b.info.columns_reflection == 0);
}

TEST_CASE("scan_scene: dropouts are deterministic per seed and leave no stripe") {
  const sim::scan_part p = sim::make_annular_bead_part();
  sim::scan_setup s = sim::default_scan_setup(p, 0.5);
  s.scene.stripe_look.noise_sigma_dn = 0.0;
  s.dropout.frame_probability = 0.2;
  s.dropout.column_run_probability = 0.01;
  s.dropout.max_run_px = 10;
  s.seed = 7;
  REQUIRE(s.frame_count >= 20);
  const double bg = s.scene.stripe_look.background_dn;
  int dropped_frames = 0, dropped_columns = 0;
  std::vector<std::uint8_t> pattern_a, pattern_b, pattern_c;
  for (std::int32_t n = 0; n < 20; ++n) {
    frame f, g, h;
    render(s, p, n, f);
    render(s, p, n, g);
    sim::scan_setup other = s;
    other.seed = 8;
    render(other, p, n, h);
    REQUIRE(f.st == status::ok);
    CHECK(f.img.px == g.img.px);
    dropped_frames += f.info.frame_dropped ? 1 : 0;
    for (std::int32_t x = 0; x < 640; ++x) {
      const sim::scan_column_truth& t = f.truth[static_cast<std::size_t>(x)];
      pattern_a.push_back(t.dropped ? 1 : 0);
      pattern_b.push_back(g.truth[static_cast<std::size_t>(x)].dropped ? 1 : 0);
      pattern_c.push_back(h.truth[static_cast<std::size_t>(x)].dropped ? 1 : 0);
      if (!t.dropped) continue;
      ++dropped_columns;
      CHECK_FALSE(t.present);
      CHECK_FALSE(t.reflection);
      bool dark = true;
      for (std::int32_t y = 0; y < 480 && dark; ++y) dark = f.img.at(x, y) == bg;
      CHECK(dark);
    }
    if (f.info.frame_dropped) CHECK(f.info.columns_dropped == 640);
  }
  CHECK(pattern_a == pattern_b);
  CHECK(pattern_a != pattern_c);
  CHECK(dropped_frames > 0);
  CHECK(dropped_frames < 20);
  CHECK(dropped_columns > dropped_frames * 640);  // column runs besides the dropped frames
}

TEST_CASE("scan_scene: renders are deterministic and the noise is as set") {
  const sim::scan_part p = sim::make_dots_part();
  sim::scan_setup s = sim::default_scan_setup(p, 0.2);
  frame a, b;
  render(s, p, 20, a);
  render(s, p, 20, b);
  REQUIRE(a.st == status::ok);
  CHECK(a.img.px == b.img.px);
  // The overload with its workspace on the stack gives the same frame.
  frame c;
  c.st = sim::render_scan_frame(s, p, 20, c.img.view(), c.truth.data(), c.truth.size(), &c.info);
  REQUIRE(c.st == status::ok);
  CHECK(a.img.px == c.img.px);
  // Noise: rows far from the stripe are background plus N(0, 2 DN).
  double sum = 0.0, sum2 = 0.0;
  int count = 0;
  for (std::int32_t y = 0; y < 100; ++y)
    for (std::int32_t x = 0; x < 640; ++x) {
      const double d = a.img.at(x, y) - s.scene.stripe_look.background_dn;
      sum += d;
      sum2 += d * d;
      ++count;
    }
  const double mean = sum / count;
  CHECK(std::fabs(mean) < 0.05);
  CHECK(std::sqrt(sum2 / count - mean * mean) == doctest::Approx(2.0).epsilon(0.05));
  // 12-bit pixels: the same truth, levels scaled by 16.
  std::vector<std::uint16_t> deep(640 * 480);
  std::vector<sim::scan_column_truth> deep_truth(640);
  REQUIRE(sim::render_scan_frame(s, p, 20, mutable_image_view<std::uint16_t>{deep.data(), 640, 480, 640, 12},
                                 deep_truth.data(), deep_truth.size(), workspace()) == status::ok);
  std::uint16_t deep_max = 0;
  for (std::uint16_t v : deep) deep_max = v > deep_max ? v : deep_max;
  CHECK(deep_max > 255);
  for (std::int32_t x = 0; x < 640; ++x) {
    CHECK(deep_truth[static_cast<std::size_t>(x)].present == a.truth[static_cast<std::size_t>(x)].present);
    CHECK(deep_truth[static_cast<std::size_t>(x)].v_px == a.truth[static_cast<std::size_t>(x)].v_px);
  }
  // Another frame differs.
  frame d;
  render(s, p, 21, d);
  CHECK(d.img.px != a.img.px);
}

TEST_CASE("scan_scene: bad inputs give status errors") {
  const sim::scan_part p = sim::make_straight_bead_part();
  const sim::scan_setup s = sim::default_scan_setup(p, 0.1);
  frame f;
  auto run = [&](const sim::scan_setup& su, const sim::scan_part& pa, std::int32_t n,
                 mutable_image_view<std::uint8_t> out, std::size_t cap) {
    return sim::render_scan_frame(su, pa, n, out, f.truth.data(), cap, workspace(), nullptr);
  };
  CHECK(run(s, p, 0, f.img.view(), 640) == status::ok);
  CHECK(run(s, p, -1, f.img.view(), 640) == status::invalid_argument);
  CHECK(run(s, p, s.frame_count, f.img.view(), 640) == status::invalid_argument);
  CHECK(run(s, p, 0, f.img.view(), 639) == status::invalid_argument);
  CHECK(sim::render_scan_frame(s, p, 0, f.img.view(), static_cast<sim::scan_column_truth*>(nullptr), 640, workspace()) ==
        status::invalid_argument);
  CHECK(run(s, p, 0, mutable_image_view<std::uint8_t>{f.img.px.data(), 0, 0, 0, 8}, 640) == status::invalid_argument);
  CHECK(run(s, p, 0, mutable_image_view<std::uint8_t>{f.img.px.data(), 640, 479, 640, 8}, 640) == status::invalid_argument);
  CHECK(run(s, p, 0, mutable_image_view<std::uint8_t>{nullptr, 640, 480, 640, 8}, 640) == status::invalid_argument);
  sim::scan_setup bad = s;
  bad.frame_count = 0;
  CHECK(run(bad, p, 0, f.img.view(), 640) == status::invalid_argument);
  bad = s;
  bad.scene.width_px = 0;
  CHECK(run(bad, p, 0, f.img.view(), 640) == status::invalid_argument);
  bad = s;
  bad.march_step_mm = 0.0;
  CHECK(run(bad, p, 0, f.img.view(), 640) == status::invalid_argument);
  bad = s;
  bad.reflection.relative_intensity = 1.5;
  CHECK(run(bad, p, 0, f.img.view(), 640) == status::invalid_argument);
  bad = s;
  bad.dropout.max_run_px = 0;
  CHECK(run(bad, p, 0, f.img.view(), 640) == status::invalid_argument);
  bad = s;
  bad.scene.laser_in_world.n = Eigen::Vector3d(0.0, 0.0, 1.0);  // a horizontal laser plane
  CHECK(run(bad, p, 0, f.img.view(), 640) == status::invalid_argument);
  sim::scan_part tall = p;
  tall.features[0].height_mm = 5.0;
  CHECK(run(s, tall, 0, f.img.view(), 640) == status::invalid_argument);
  sim::scan_part many = p;
  many.feature_count = sim::max_scan_features + 1;
  CHECK(run(s, many, 0, f.img.view(), 640) == status::invalid_argument);
  sim::scan_part full;
  for (std::int32_t i = 0; i < sim::max_scan_features; ++i) CHECK(full.try_add(sim::scan_feature{}) == status::ok);
  CHECK(full.try_add(sim::scan_feature{}) == status::buffer_full);
  // A part above the emitter.
  sim::scan_part high = p;
  high.substrate.z0_mm = 200.0;
  CHECK(run(s, high, 0, f.img.view(), 640) == status::invalid_argument);
  CHECK(sim::numeric_volume_mm3(p.features[0], 0.0) == 0.0);
}

TEST_CASE("scan_scene: a whole scan sees each ready-made part; a 640 x 480 frame renders well under a second") {
  const sim::scan_part parts[4] = {sim::make_straight_bead_part(), sim::make_curved_bead_part(),
                                   sim::make_annular_bead_part(), sim::make_dots_part()};
  const char* names[4] = {"straight", "curved", "annular", "dots"};
  for (int k = 0; k < 4; ++k) {
    // Every 5th frame of a 0.1 mm scan.
    const sim::scan_setup s = sim::default_scan_setup(parts[k], 0.1);
    long samples = 0, lost = 0, on_feature = 0, on_feature_lost = 0;
    int frames = 0;
    frame f;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::int32_t n = 0; n < s.frame_count; n += 5) {
      render(s, parts[k], n, f);
      REQUIRE(f.st == status::ok);
      CHECK_FALSE(f.info.sample_capacity_reached);
      samples += f.info.samples;
      lost += f.info.occluded + f.info.shadowed;
      on_feature += f.info.on_feature;
      on_feature_lost += f.info.on_feature_lost;
      ++frames;
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / frames;
    MESSAGE(std::string(names[k]) << ": " << ms << " ms per frame; line lost " << double(lost) / samples << ", on the features "
                     << double(on_feature_lost) / on_feature);
    CHECK(on_feature > 0);
    CHECK(ms < 1000.0);
  }
}

}  // namespace ridgeline_test_scan_scene
