// Tests of the laser-sweep simulator (sim/sweep_scene.hpp, sim/sweep_render.hpp): the rendered
// values against the light and laser models evaluated again here, the truth against independent
// geometry (projection, plane, height field), normals against finite differences of the depth,
// the laser's absence, determinism, noise statistics, bit depths, bad input; on the presets and
// on scenes drawn at random.
#include <doctest/doctest.h>

#include "independent_camera.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ridgeline/sim/sweep_render.hpp"
#include "ridgeline/sim/sweep_scene.hpp"

using ridgeline::mutable_rgb_view;
using ridgeline::status;
using namespace ridgeline::sim;

TEST_SUITE_BEGIN("sim");

namespace {

using ridgeline_test::independent_project;
using ridgeline_test::independent_ray;

struct sweep_prepared {
  sweep_scene scene;
  std::vector<sweep_render_pixel> render;
  std::vector<sweep_truth_pixel> truth;
  sweep_static st;
  explicit sweep_prepared(const sweep_scene& s) : scene(s), render(sweep_pixels_needed(s)), truth(sweep_pixels_needed(s)) {
    st = sweep_static{render.data(), truth.data(), render.size()};
  }
  const sweep_truth_pixel& t(int u, int v) const { return truth[static_cast<std::size_t>(v) * scene.camera.width_px + u]; }
  const sweep_render_pixel& r(int u, int v) const { return render[static_cast<std::size_t>(v) * scene.camera.width_px + u]; }
};

template <typename Pixel>
struct sweep_rgb_image {
  std::int32_t w, h;
  std::vector<Pixel> data;
  mutable_rgb_view<Pixel> view;
  sweep_rgb_image(std::int32_t width, std::int32_t height, int bits) : w(width), h(height), data(3u * width * height) {
    view = mutable_rgb_view<Pixel>{data.data(), w, h, 3 * w, bits};
  }
  int at(int u, int v, int c) const { return data[(static_cast<std::size_t>(v) * w + u) * 3 + c]; }
};

// The surface in the object frame, marched with a fine fixed step (not the simulator's march):
// true when the segment from p towards d stays above h.
bool sweep_fine_path_free(const sweep_object& ob, const Eigen::Vector3d& p, const Eigen::Vector3d& d, double len) {
  const double top = sweep_max_height_mm(ob);
  for (double s = 0.02; s < len; s += 0.02) {
    const Eigen::Vector3d q = p + s * d;
    if (q.z() > top) return true;
    if (std::fabs(q.x()) <= ob.floor_half_x_mm && std::fabs(q.y()) <= ob.floor_half_y_mm &&
        q.z() < sweep_height_mm(ob, q.x(), q.y()) - 1e-6)
      return false;
  }
  return true;
}

double sweep_angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / 3.141592653589793;
}

Eigen::Vector3d sweep_to_object(const sweep_scene& s, const Eigen::Vector3d& p_cam) {
  return s.object.object_to_camera.R.transpose() * (p_cam - s.object.object_to_camera.t_mm);
}

}  // namespace

TEST_CASE("sweep: each pixel's surface point, normal and value follow the model, recomputed by hand") {
  for (sweep_object_kind kind : {sweep_object_kind::shell, sweep_object_kind::steps}) {
    CAPTURE(to_string(kind));
    sweep_scene s = compact_sweep_scene(kind);
    s.lights.crosstalk[0][1] = 0.08f;  // a crosstalk, so that C is not the identity
    s.lights.crosstalk[2][1] = 0.05f;
    sweep_prepared p(s);
    REQUIRE(precompute_sweep(s, p.st) == status::ok);
    sweep_rgb_image<std::uint8_t> off(s.camera.width_px, s.camera.height_px, 8), on(s.camera.width_px, s.camera.height_px, 8);
    sweep_frame_options o;
    o.noise = false;
    o.laser_on = false;
    REQUIRE(render_sweep_frame(s, p.st, 5, o, off.view) == status::ok);
    o.laser_on = true;
    REQUIRE(render_sweep_frame(s, p.st, 5, o, on.view) == status::ok);
    const ridgeline::sweep::frame_plane pl = sweep_plane(s, 5);
    const Eigen::Vector3d pn(pl.n[0], pl.n[1], pl.n[2]);
    const Eigen::Vector3d emitter(s.laser.motion.axis_point_mm[0], s.laser.motion.axis_point_mm[1],
                                  s.laser.motion.axis_point_mm[2]);
    const sweep_texture tex = make_sweep_texture(s.object.texture_seed);
    ridgeline::sim::rng g(11);
    int checked = 0, shadowed = 0, lasered = 0, near_edge = 0;
    for (int trial = 0; trial < 400; ++trial) {
      const int u = static_cast<int>(g.uniform_below(s.camera.width_px));
      const int v = static_cast<int>(g.uniform_below(s.camera.height_px));
      const sweep_truth_pixel& t = p.t(u, v);
      if (!(t.flags & sweep_hit)) continue;
      const Eigen::Vector3d P(p.r(u, v).point_mm[0], p.r(u, v).point_mm[1], p.r(u, v).point_mm[2]);
      // Geometry: on the pixel's ray, on the surface, depth and range.
      const Eigen::Vector2d uv = independent_project(s.camera.intrinsics, P);
      CHECK(std::fabs(uv.x() - u) < 2e-3);
      CHECK(std::fabs(uv.y() - v) < 2e-3);
      const Eigen::Vector3d q = sweep_to_object(s, P);
      CHECK(std::fabs(q.z() - sweep_height_mm(s.object, q.x(), q.y())) < 1e-3);
      CHECK(t.depth_mm == doctest::Approx(P.z()).epsilon(1e-6));
      CHECK(t.range_mm == doctest::Approx(P.norm()).epsilon(1e-6));
      // Normal: a wider difference than the simulator's, in the camera frame.
      const double e = 2e-3;
      const double gx = (sweep_height_mm(s.object, q.x() + e, q.y()) - sweep_height_mm(s.object, q.x() - e, q.y())) / (2 * e);
      const double gy = (sweep_height_mm(s.object, q.x(), q.y() + e) - sweep_height_mm(s.object, q.x(), q.y() - e)) / (2 * e);
      const Eigen::Vector3d n_obj = Eigen::Vector3d(-gx, -gy, 1.0).normalized();
      const Eigen::Vector3d n = s.object.object_to_camera.R * n_obj;
      const Eigen::Vector3d tn(t.normal[0], t.normal[1], t.normal[2]);
      CHECK(std::fabs(tn.norm() - 1.0) < 1e-5);
      CHECK(sweep_angle_deg(n, tn) < 0.05);
      CHECK(tn.dot(P) < 0.0);  // towards the camera
      CHECK(t.albedo == doctest::Approx(sweep_albedo(tex, s.object.texture_contrast, q)).epsilon(1e-6));
      // Lights: which reach the point (a fine march of our own), and the value.
      double term[3] = {0, 0, 0};
      bool skip = false;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d l = Eigen::Vector3d(s.lights.lights[k].direction[0], s.lights.lights[k].direction[1],
                                                  s.lights.lights[k].direction[2]).normalized();
        const double c = n.dot(l);
        const bool reach = c > 0.0 && sweep_fine_path_free(s.object, q + 1e-4 * n_obj, s.object.object_to_camera.R.transpose() * l, 1e4);
        // Within 0.5 mm of a shadow's edge the simulator's march (steps up to 0.4 mm) may
        // differ from this fine one: such pixels are counted, not compared.
        if (reach != bool((t.light_mask() >> k) & 1u)) {
          const Eigen::Vector3d lo = s.object.object_to_camera.R.transpose() * l;
          bool edge = c < 0.05;
          for (double dx : {-0.5, 0.5})
            for (int axis = 0; axis < 2; ++axis) {
              Eigen::Vector3d q2 = q;
              q2[axis] += dx;
              q2.z() = sweep_height_mm(s.object, q2.x(), q2.y()) + 1e-4;
              edge = edge || sweep_fine_path_free(s.object, q2, lo, 1e4) != reach;
            }
          CHECK(edge);
          ++near_edge;
          skip = true;
          break;
        }
        if (!reach) { ++shadowed; continue; }
        term[k] = s.lights.lights[k].intensity_dn * std::exp(-s.lights.lights[k].attenuation_per_mm * (P.norm() - s.lights.working_distance_mm)) *
                  t.albedo * c;
      }
      if (skip) continue;
      const Eigen::Vector3d to_e = emitter - P;
      const double cl = n.dot(to_e.normalized());
      const bool seen = cl > 0.0 && sweep_fine_path_free(s.object, q + 1e-4 * n_obj, sweep_to_object(s, emitter) - q, 1.0);
      const double dist = pn.dot(P) - pl.d_mm;
      for (int c = 0; c < 3; ++c) {
        double expect = s.lights.lights[c].backscatter_dn;
        for (int k = 0; k < 3; ++k) expect += s.lights.crosstalk[c][k] * term[k];
        CHECK(std::fabs(off.at(u, v, c) - std::min(255.0, expect)) <= 0.5 + 1e-3);
        if (seen == bool(t.flags & sweep_laser_seen)) {
          double laser = 0.0;
          if (seen) {
            laser = s.laser.peak_dn * s.laser.gain[c] * t.albedo * cl *
                    std::exp(-s.lights.lights[c].attenuation_per_mm * (to_e.norm() + P.norm() - 2 * s.lights.working_distance_mm)) *
                    std::exp(-0.5 * dist * dist / (s.laser.sigma_mm * s.laser.sigma_mm));
          }
          CHECK(std::fabs(on.at(u, v, c) - std::min(255.0, std::floor(expect + laser + 0.5))) <= 1.0);
        }
      }
      ++checked;
    }
    CHECK(checked > 300);
    CHECK(near_edge <= checked / 50);
    if (kind == sweep_object_kind::steps) CHECK(shadowed > 0);
    // Pixels on the plane: the laser adds its model value there.
    std::vector<sweep_row_truth> rows(s.camera.height_px);
    REQUIRE(sweep_truth_centres(s, p.st, 5, rows.data(), s.camera.height_px) == status::ok);
    for (int v = 0; v < s.camera.height_px; v += 7) {
      if (!(rows[v].flags & sweep_row_found)) continue;
      const int u = static_cast<int>(std::lround(rows[v].x_px));
      if (u < 0 || u >= s.camera.width_px || !(p.t(u, v).flags & sweep_laser_seen)) continue;
      CHECK(on.at(u, v, 0) > off.at(u, v, 0));
      ++lasered;
    }
    CHECK(lasered > 10);
  }
}

TEST_CASE("sweep: the truth centre lies on the frame's plane and on the surface, on presets and random scenes") {
  std::vector<sweep_scene> scenes = {compact_sweep_scene(sweep_object_kind::shell), compact_sweep_scene(sweep_object_kind::steps)};
  for (std::uint64_t seed = 1; seed <= 6; ++seed) scenes.push_back(random_sweep_scene(seed * 7919u, 160, 120, 8));
  int scene_index = 0;
  for (const sweep_scene& s : scenes) {
    CAPTURE(scene_index++);
    sweep_prepared p(s);
    REQUIRE(precompute_sweep(s, p.st) == status::ok);
    std::vector<sweep_row_truth> rows(s.camera.height_px);
    int found = 0, total = 0, near_edge = 0;
    for (int f = 0; f < s.laser.frame_count; f += 3) {
      REQUIRE(sweep_truth_centres(s, p.st, f, rows.data(), s.camera.height_px) == status::ok);
      const ridgeline::sweep::frame_plane pl = sweep_plane(s, f);
      const Eigen::Vector3d n(pl.n[0], pl.n[1], pl.n[2]);
      for (int v = 0; v < s.camera.height_px; ++v) {
        ++total;
        if (!(rows[v].flags & sweep_row_found)) {
          CHECK(std::isnan(rows[v].x_px));
          continue;
        }
        ++found;
        const double x = rows[v].x_px;
        REQUIRE(x >= 0.0);
        REQUIRE(x <= s.camera.width_px - 1.0);
        // Triangulate: the independent ray of (x, v) with the plane, then that point must lie on the surface.
        const Eigen::Vector3d ray = independent_ray(s.camera.intrinsics, x, v);
        const double lambda = pl.d_mm / n.dot(ray);
        const Eigen::Vector3d X = lambda * ray;
        const Eigen::Vector3d q = sweep_to_object(s, X);
        CHECK(std::fabs(q.z() - sweep_height_mm(s.object, q.x(), q.y())) < 1e-3);
        // and it reprojects to (x, v).
        const Eigen::Vector2d uv = independent_project(s.camera.intrinsics, X);
        CHECK(std::fabs(uv.x() - x) < 1e-6);
        CHECK(std::fabs(uv.y() - v) < 1e-6);
        // A whole stripe: the emitter sees 2 px either side; a cut one is flagged.
        const int uc = static_cast<int>(std::lround(x));
        bool whole = uc >= 2 && uc + 2 < s.camera.width_px;
        for (int k = uc - 2; whole && k <= uc + 2; ++k) whole = (p.t(k, v).flags & sweep_laser_seen) != 0;
        if (!whole) CHECK((rows[v].flags & sweep_row_near_edge) != 0);
        near_edge += (rows[v].flags & sweep_row_near_edge) != 0;
        // The precomputed plane distance changes sign across it.
        const int u0 = static_cast<int>(std::floor(x));
        if (u0 + 1 < s.camera.width_px) {
          const auto& a = p.r(u0, v).point_mm;
          const auto& b = p.r(u0 + 1, v).point_mm;
          const double da = n.x() * a[0] + n.y() * a[1] + n.z() * a[2] - pl.d_mm;
          const double db = n.x() * b[0] + n.y() * b[1] + n.z() * b[2] - pl.d_mm;
          CHECK(da * db <= 1e-6);
        }
      }
    }
    CHECK(found > total / 4);  // the sweeps cross the object
    CHECK(near_edge < found / 3);
    if (scene_index == 2) CHECK(near_edge > 0);  // the steps' walls and shadows cut some stripes
  }
}

TEST_CASE("sweep: normals are unit and match finite differences of the depth map") {
  for (sweep_object_kind kind : {sweep_object_kind::shell, sweep_object_kind::steps}) {
    CAPTURE(to_string(kind));
    const sweep_scene s = compact_sweep_scene(kind);
    sweep_prepared p(s);
    REQUIRE(precompute_sweep(s, p.st) == status::ok);
    auto point = [&](int u, int v) {
      const Eigen::Vector3d ray = independent_ray(s.camera.intrinsics, u, v);
      return Eigen::Vector3d(ray * p.t(u, v).depth_mm);
    };
    std::vector<double> err;
    for (int v = 1; v + 1 < s.camera.height_px; ++v)
      for (int u = 1; u + 1 < s.camera.width_px; ++u) {
        const sweep_truth_pixel& t = p.t(u, v);
        if (!(t.flags & sweep_hit)) {
          CHECK(std::isnan(t.depth_mm));
          continue;
        }
        const Eigen::Vector3d tn(t.normal[0], t.normal[1], t.normal[2]);
        CHECK(std::fabs(tn.norm() - 1.0) < 1e-5);
        bool smooth = true;
        for (int dv = -1; dv <= 1; ++dv)
          for (int du = -1; du <= 1; ++du)
            smooth = smooth && (p.t(u + du, v + dv).flags & sweep_hit) && std::fabs(p.t(u + du, v + dv).depth_mm - t.depth_mm) < 3.0;
        if (!smooth) continue;
        const Eigen::Vector3d du = point(u + 1, v) - point(u - 1, v);
        const Eigen::Vector3d dv = point(u, v + 1) - point(u, v - 1);
        Eigen::Vector3d fd = du.cross(dv).normalized();
        if (fd.dot(point(u, v)) > 0.0) fd = -fd;
        err.push_back(sweep_angle_deg(fd, tn));
      }
    REQUIRE(err.size() > 1000u);
    std::sort(err.begin(), err.end());
    CHECK(err[err.size() / 2] < 0.5);
    CHECK(err[err.size() * 9 / 10] < 3.0);
  }
}

TEST_CASE("sweep: the laser is absent where the emitter does not see the point and away from the plane") {
  const sweep_scene s = compact_sweep_scene(sweep_object_kind::steps);
  sweep_prepared p(s);
  REQUIRE(precompute_sweep(s, p.st) == status::ok);
  sweep_rgb_image<std::uint8_t> off(s.camera.width_px, s.camera.height_px, 8), on(s.camera.width_px, s.camera.height_px, 8);
  sweep_frame_options o;
  o.noise = false;
  int unseen = 0, far = 0, near = 0;
  for (int f = 0; f < s.laser.frame_count; f += 5) {
    o.laser_on = false;
    REQUIRE(render_sweep_frame(s, p.st, f, o, off.view) == status::ok);
    o.laser_on = true;
    REQUIRE(render_sweep_frame(s, p.st, f, o, on.view) == status::ok);
    const ridgeline::sweep::frame_plane pl = sweep_plane(s, f);
    for (int v = 0; v < s.camera.height_px; ++v)
      for (int u = 0; u < s.camera.width_px; ++u) {
        const sweep_truth_pixel& t = p.t(u, v);
        const auto& P = p.r(u, v).point_mm;
        const double dist = pl.n[0] * P[0] + pl.n[1] * P[1] + pl.n[2] * P[2] - pl.d_mm;
        const bool same = on.at(u, v, 0) == off.at(u, v, 0) && on.at(u, v, 1) == off.at(u, v, 1) &&
                          on.at(u, v, 2) == off.at(u, v, 2);
        if (!(t.flags & sweep_laser_seen)) {
          CHECK(same);
          ++unseen;
        } else if (!(std::fabs(dist) < 5.0 * s.laser.sigma_mm)) {
          CHECK(same);
          ++far;
        } else if (std::fabs(dist) < 0.3 * s.laser.sigma_mm && t.albedo > 0.5) {
          CHECK(on.at(u, v, 0) > off.at(u, v, 0) + 20);
          ++near;
        }
      }
  }
  CHECK(unseen > 100);  // the steps' laser shadows
  CHECK(far > 1000);
  CHECK(near > 50);
}

TEST_CASE("sweep: frames are deterministic; the seed, the frame and laser-off change the noise") {
  const sweep_scene s = compact_sweep_scene(sweep_object_kind::shell);
  sweep_prepared p(s);
  REQUIRE(precompute_sweep(s, p.st) == status::ok);
  const int w = s.camera.width_px, h = s.camera.height_px;
  sweep_rgb_image<std::uint8_t> a(w, h, 8), b(w, h, 8), c(w, h, 8);
  sweep_frame_options o;
  o.seed = 99;
  REQUIRE(render_sweep_frame(s, p.st, 3, o, a.view) == status::ok);
  REQUIRE(render_sweep_frame(s, p.st, 3, o, b.view) == status::ok);
  CHECK(a.data == b.data);
  sweep_prepared p2(s);  // a second precompute gives the same bytes
  REQUIRE(precompute_sweep(s, p2.st) == status::ok);
  REQUIRE(render_sweep_frame(s, p2.st, 3, o, b.view) == status::ok);
  CHECK(a.data == b.data);
  o.seed = 100;
  REQUIRE(render_sweep_frame(s, p.st, 3, o, c.view) == status::ok);
  CHECK(a.data != c.data);
  o.seed = 99;
  o.laser_on = false;
  REQUIRE(render_sweep_frame(s, p.st, 4, o, b.view) == status::ok);
  REQUIRE(render_sweep_frame(s, p.st, 5, o, c.view) == status::ok);
  int differ = 0;  // two laser-off frames differ only by noise
  for (std::size_t i = 0; i < b.data.size(); ++i) differ += b.data[i] != c.data[i];
  CHECK(differ > static_cast<int>(b.data.size() / 4));
}

TEST_CASE("sweep: noise has zero mean and the variance read^2 + dn_per_electron * signal") {
  sweep_scene s = compact_sweep_scene(sweep_object_kind::shell, 12);
  s.camera.read_noise_dn = 6.0;
  s.camera.dn_per_electron = 0.5;
  sweep_prepared p(s);
  REQUIRE(precompute_sweep(s, p.st) == status::ok);
  const int w = s.camera.width_px, h = s.camera.height_px;
  sweep_rgb_image<std::uint16_t> clean(w, h, 12), noisy(w, h, 12);
  sweep_frame_options o;
  o.laser_on = false;
  o.noise = false;
  REQUIRE(render_sweep_frame(s, p.st, 0, o, clean.view) == status::ok);
  // Bins of the clean signal; in each, the mean and variance of (noisy - clean) over 4 frames.
  double sum[4] = {0, 0, 0, 0}, sum2[4] = {0, 0, 0, 0}, sig[4] = {0, 0, 0, 0}, cnt[4] = {0, 0, 0, 0};
  for (int f = 0; f < 4; ++f) {
    o.noise = true;
    o.seed = 1000 + f;
    REQUIRE(render_sweep_frame(s, p.st, f, o, noisy.view) == status::ok);
    for (std::size_t i = 0; i < clean.data.size(); ++i) {
      const double x = clean.data[i];
      if (x < 20.0 || x > 4000.0) continue;
      const int bin = x < 400 ? 0 : x < 900 ? 1 : x < 1500 ? 2 : 3;
      const double d = double(noisy.data[i]) - x;
      sum[bin] += d;
      sum2[bin] += d * d;
      sig[bin] += x;
      cnt[bin] += 1.0;
    }
  }
  int bins = 0;
  for (int b = 0; b < 4; ++b) {
    if (cnt[b] < 5000) continue;
    ++bins;
    const double mean = sum[b] / cnt[b];
    const double var = sum2[b] / cnt[b] - mean * mean;
    const double expect = 36.0 + 0.5 * sig[b] / cnt[b] + 1.0 / 12.0;  // + the rounding's variance
    CAPTURE(b);
    CHECK(std::fabs(mean) < 0.05 * std::sqrt(expect));
    CHECK(var == doctest::Approx(expect).epsilon(0.05));
  }
  CHECK(bins >= 2);
}

TEST_CASE("sweep: 8 and 16-bit (12 significant) output agree and saturate at maxval") {
  const sweep_scene s8 = compact_sweep_scene(sweep_object_kind::shell, 8);
  const sweep_scene s12 = compact_sweep_scene(sweep_object_kind::shell, 12);
  sweep_prepared p8(s8), p12(s12);
  REQUIRE(precompute_sweep(s8, p8.st) == status::ok);
  REQUIRE(precompute_sweep(s12, p12.st) == status::ok);
  const int w = s8.camera.width_px, h = s8.camera.height_px;
  sweep_rgb_image<std::uint8_t> a(w, h, 8);
  sweep_rgb_image<std::uint16_t> b(w, h, 12);
  sweep_frame_options o;
  o.noise = false;
  REQUIRE(render_sweep_frame(s8, p8.st, 6, o, a.view) == status::ok);
  REQUIRE(render_sweep_frame(s12, p12.st, 6, o, b.view) == status::ok);
  const double f = 4095.0 / 255.0;
  for (std::size_t i = 0; i < a.data.size(); ++i)
    if (a.data[i] < 255) REQUIRE(std::fabs(b.data[i] - f * a.data[i]) <= 0.5 * f + 1.0);
  // Bright lights saturate exactly at maxval.
  sweep_scene bright8 = s8, bright12 = s12;
  for (int k = 0; k < 3; ++k) {
    bright8.lights.lights[k].intensity_dn *= 3.0f;
    bright12.lights.lights[k].intensity_dn *= 3.0f;
  }
  sweep_prepared q8(bright8), q12(bright12);
  REQUIRE(precompute_sweep(bright8, q8.st) == status::ok);
  REQUIRE(precompute_sweep(bright12, q12.st) == status::ok);
  o.noise = true;
  REQUIRE(render_sweep_frame(bright8, q8.st, 6, o, a.view) == status::ok);
  REQUIRE(render_sweep_frame(bright12, q12.st, 6, o, b.view) == status::ok);
  CHECK(*std::max_element(a.data.begin(), a.data.end()) == 255);
  CHECK(*std::max_element(b.data.begin(), b.data.end()) == 4095);
  CHECK(std::count(b.data.begin(), b.data.end(), std::uint16_t(4095)) > 100);
}

TEST_CASE("sweep: the unmixing variant has no red scene light; backscatter variation is smooth and bounded") {
  sweep_scene s = compact_sweep_scene(sweep_object_kind::shell);
  sweep_make_unmix(s);
  s.backscatter_variation = 0.3;
  sweep_prepared p(s);
  REQUIRE(precompute_sweep(s, p.st) == status::ok);
  sweep_rgb_image<std::uint8_t> off(s.camera.width_px, s.camera.height_px, 8);
  sweep_frame_options o;
  o.noise = false;
  o.laser_on = false;
  REQUIRE(render_sweep_frame(s, p.st, 2, o, off.view) == status::ok);
  for (int v = 0; v < s.camera.height_px; v += 5)
    for (int u = 0; u < s.camera.width_px; u += 5) {
      const double b = s.lights.lights[0].backscatter_dn;
      CHECK(off.at(u, v, 0) == static_cast<int>(std::floor(sweep_backscatter_dn(s, 0, u, v) + 0.5)));
      CHECK(std::fabs(sweep_backscatter_dn(s, 0, u, v) - b) <= 0.3 * b + 1e-9);
    }
  CHECK(s.laser.gain[1] == 0.0);
}

TEST_CASE("sweep: bad configuration and storage are rejected with a status") {
  const sweep_scene good = compact_sweep_scene();
  CHECK(validate(good) == status::ok);
  auto bad = [&](auto change) {
    sweep_scene s = good;
    change(s);
    return validate(s);
  };
  CHECK(bad([](sweep_scene& s) { s.camera.width_px = 0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.camera.bit_depth = 17; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.camera.intrinsics.fx_px = -1.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.camera.read_noise_dn = -0.1; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.lights.lights[1].direction[0] = 2.0f; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.lights.lights[2].attenuation_per_mm = -1e-4f; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.lights.working_distance_mm = 0.0f; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.lights.crosstalk[0][2] = NAN; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.laser.sigma_mm = 0.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.laser.frame_count = 0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.laser.gain[0] = -1.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.laser.motion.axis_dir[0] = 0.5; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.laser.motion.normal_at_zero[0] = 0.0; s.laser.motion.normal_at_zero[1] = 1.0; s.laser.motion.normal_at_zero[2] = 0.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.object.object_to_camera.R(0, 0) = 2.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.object.object_to_camera.t_mm.z() = 20.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.object.texture_contrast = 1.5; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.object.height_mm = 0.0; }) == status::invalid_argument);
  CHECK(bad([](sweep_scene& s) { s.backscatter_variation = 1.0; }) == status::invalid_argument);

  sweep_prepared p(good);
  sweep_static short_storage = p.st;
  short_storage.count -= 1;
  CHECK(precompute_sweep(good, short_storage) == status::invalid_argument);
  sweep_static null_storage = p.st;
  null_storage.truth = nullptr;
  CHECK(precompute_sweep(good, null_storage) == status::invalid_argument);
  REQUIRE(precompute_sweep(good, p.st) == status::ok);
  sweep_rgb_image<std::uint8_t> img(good.camera.width_px, good.camera.height_px, 8);
  sweep_rgb_image<std::uint16_t> img16(good.camera.width_px, good.camera.height_px, 12);
  CHECK(render_sweep_frame(good, p.st, 0, sweep_frame_options{}, img.view) == status::ok);
  CHECK(render_sweep_frame(good, p.st, 0, sweep_frame_options{}, img16.view) == status::invalid_argument);  // 12 != 8 bits
  mutable_rgb_view<std::uint8_t> narrow = img.view;
  narrow.width_px -= 1;
  CHECK(render_sweep_frame(good, p.st, 0, sweep_frame_options{}, narrow) == status::invalid_argument);
  CHECK(render_sweep_frame(good, short_storage, 0, sweep_frame_options{}, img.view) == status::invalid_argument);
  std::vector<sweep_row_truth> rows(good.camera.height_px - 1);
  CHECK(sweep_truth_centres(good, p.st, 0, rows.data(), good.camera.height_px - 1) == status::invalid_argument);
  CHECK(sweep_bytes_needed(good) == sweep_pixels_needed(good) * (sizeof(sweep_render_pixel) + sizeof(sweep_truth_pixel)));
  CHECK(sweep_pixels_needed(good) == static_cast<std::size_t>(good.camera.width_px) * good.camera.height_px);
}

TEST_SUITE_END();
