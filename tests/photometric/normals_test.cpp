// Multispectral photometric stereo (photometric/normals.hpp, attenuation.hpp): random light
// sets and surfaces, images synthesised here from the model in plain double maths, the inverse
// checked independently (Eigen's 3x3 inverse, not the header's).
#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <vector>

#include "doctest/doctest.h"
#include "ridgeline/photometric/attenuation.hpp"
#include "ridgeline/photometric/normals.hpp"
#include "ridgeline/sim/rng.hpp"

// Everything in a namespace of its own: the Eigen suite is a unity build, and unqualified
// lookup then finds these helpers before other test files' ones.
namespace photometric_normals_test {

using namespace ridgeline;
using namespace ridgeline::photometric;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct lights_case {
  light_set set;
  int bits = 8;
  double max_value = 255.0;
};

// Directions 20-50 degrees off the optical axis (towards the camera side, z < 0), azimuths
// roughly 120 degrees apart; intensities, backscatter, optional crosstalk and attenuation.
lights_case random_lights(sim::rng& g, int bits, bool crosstalk, bool attenuation) {
  lights_case c;
  c.bits = bits;
  c.max_value = std::ldexp(1.0, bits) - 1.0;
  const double a0 = g.uniform(0.0, 2.0 * kPi);
  for (int k = 0; k < 3; ++k) {
    const double tilt = g.uniform(20.0, 50.0) * kPi / 180.0;
    const double az = a0 + k * 2.0 * kPi / 3.0 + g.uniform(-25.0, 25.0) * kPi / 180.0;
    channel_light& l = c.set.lights[k];
    l.channel = static_cast<rgb_channel>(k);
    l.direction[0] = static_cast<float>(std::sin(tilt) * std::cos(az));
    l.direction[1] = static_cast<float>(std::sin(tilt) * std::sin(az));
    l.direction[2] = static_cast<float>(-std::cos(tilt));
    l.intensity_dn = static_cast<float>(g.uniform(0.5, 0.85) * c.max_value);
    l.backscatter_dn = static_cast<float>(g.uniform(0.0, 0.06) * c.max_value);
    l.attenuation_per_mm = attenuation ? static_cast<float>(g.uniform(0.0, 0.004)) : 0.0f;
  }
  c.set.working_distance_mm = static_cast<float>(g.uniform(300.0, 600.0));
  if (crosstalk)
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k)
        if (r != k) c.set.crosstalk[r][k] = static_cast<float>(g.uniform(0.0, 0.15));
  return c;
}

Eigen::Vector3d dir(const light_set& s, int k) {
  // The float direction normalised in double, as the header's set-up does.
  Eigen::Vector3d v(s.lights[k].direction[0], s.lights[k].direction[1], s.lights[k].direction[2]);
  return v.normalized();
}

// A unit normal towards the camera, at most `max_deg` from -Z.
Eigen::Vector3d random_normal(sim::rng& g, double max_deg) {
  const double ct = g.uniform(std::cos(max_deg * kPi / 180.0), 1.0);
  const double st = std::sqrt(1.0 - ct * ct);
  const double az = g.uniform(0.0, 2.0 * kPi);
  return Eigen::Vector3d(st * std::cos(az), st * std::sin(az), -ct);
}

// The model of lights.hpp: the unmixed per-light signal and the channel values (unrounded).
struct rendered {
  double signal[3];  // E_k a_k rho max(0, l_k . n)
  double value[3];   // I_c
};

rendered render(const lights_case& c, const Eigen::Vector3d& n, double rho, double range_mm) {
  rendered r{};
  for (int k = 0; k < 3; ++k) {
    const channel_light& l = c.set.lights[k];
    const double a = std::exp(-static_cast<double>(l.attenuation_per_mm) *
                              (range_mm - c.set.working_distance_mm));
    r.signal[k] = l.intensity_dn * a * rho * std::fmax(0.0, dir(c.set, k).dot(n));
  }
  for (int ch = 0; ch < 3; ++ch) {
    r.value[ch] = c.set.lights[ch].backscatter_dn;
    for (int k = 0; k < 3; ++k) r.value[ch] += c.set.crosstalk[ch][k] * r.signal[k];
  }
  return r;
}

std::int32_t quantise(double v, double max_value) {
  const double q = std::floor(v + 0.5);
  return static_cast<std::int32_t>(q < 0.0 ? 0.0 : (q > max_value ? max_value : q));
}

// m = rho n from I - B: the inverse of C diag(E) L, computed with Eigen.
Eigen::Matrix3d model_inverse(const lights_case& c) {
  Eigen::Matrix3d C, L;
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
  for (int r = 0; r < 3; ++r) {
    L.row(r) = dir(c.set, r).transpose();
    E(r, r) = c.set.lights[r].intensity_dn;
    for (int k = 0; k < 3; ++k) C(r, k) = c.set.crosstalk[r][k];
  }
  return (C * E * L).inverse();
}

// The largest |dm| from rounding each channel by at most 0.5 DN (plus the header's 1/512 DN
// backscatter rounding), given per-light gains.
double rounding_bound(const lights_case& c, const Eigen::Vector3d& gains) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) C(r, k) = c.set.crosstalk[r][k];
  // M = L^-1 diag(1/E) diag(g) C^-1 = model_inverse with the gains inserted.
  const Eigen::Matrix3d M = model_inverse(c) * C * gains.asDiagonal() * C.inverse();
  const double q = 0.5 + 1.0 / 512.0;
  return std::sqrt((M.cwiseAbs() * Eigen::Vector3d::Constant(q)).squaredNorm());
}

double angle_rad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Vector3d from_q14(const normal_q14& n) {
  return Eigen::Vector3d(n.x, n.y, n.z) / normal_one_q14;
}

}  // namespace

TEST_CASE("photometric: the fixed-point normals recover random surfaces within the rounding bound") {
  sim::rng g(0x5eed0415u);
  int checked = 0;
  for (int trial = 0; trial < 48; ++trial) {
    const int bits = (trial % 2 == 0) ? 8 : 16;
    const lights_case c = random_lights(g, bits, trial % 3 != 0, false);
    const result<normal_setup> s = normal_setup::create(c.set, bits);
    REQUIRE(s.has_value());
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d n = random_normal(g, 35.0);
      const double rho = g.uniform(0.2, 1.0);
      const rendered r = render(c, n, rho, c.set.working_distance_mm);
      std::int32_t px[3];
      bool usable = true;
      for (int ch = 0; ch < 3; ++ch) {
        px[ch] = quantise(r.value[ch], c.max_value);
        if (px[ch] >= c.max_value) usable = false;
        // Far enough above the shadow margin that no rounding can cross it.
        if (r.signal[ch] < s->shadow_margin_dn + 2.0 * std::ldexp(1.0, bits - 8)) usable = false;
      }
      if (!usable) continue;
      const pixel_normal p = solve_pixel(*s, px);
      REQUIRE(p.mask == 0);
      const double bound = rounding_bound(c, Eigen::Vector3d::Ones());
      REQUIRE(bound < rho);
      const double tol = std::asin(bound / rho) + 3.0 / normal_one_q14;
      CHECK(angle_rad(from_q14(p.n), n) <= tol);
      CHECK(std::fabs(from_q14(p.n).norm() - 1.0) <= 2.0 / normal_one_q14);
      CHECK(std::fabs(p.albedo_q12 / double(albedo_one_q12) - rho) <= bound + 1.0 / albedo_one_q12);
      ++checked;
    }
  }
  CHECK(checked > 4000);
}

TEST_CASE("photometric: saturation and per-light shadow masks are exact") {
  sim::rng g(0xa5a5f00du);
  int shadowed = 0, saturated = 0, valid = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const int bits = (trial % 2 == 0) ? 8 : 16;
    const lights_case c = random_lights(g, bits, trial % 2 == 1, false);
    const result<normal_setup> s = normal_setup::create(c.set, bits);
    REQUIRE(s.has_value());
    const double q = std::ldexp(1.0, bits - 8);
    for (int i = 0; i < 400; ++i) {
      const Eigen::Vector3d n = random_normal(g, 85.0);
      const double rho = g.uniform(0.2, 1.6);  // above 1: some pixels saturate
      const rendered r = render(c, n, rho, c.set.working_distance_mm);
      std::uint8_t expected = 0;
      bool ambiguous = false;
      std::int32_t px[3];
      for (int k = 0; k < 3; ++k) {
        px[k] = quantise(r.value[k], c.max_value);
        if (px[k] >= c.max_value) expected |= mask_saturated;
        if (r.signal[k] == 0.0)
          expected = static_cast<std::uint8_t>(expected | mask_shadowed | (mask_shadow_r << k));
        else if (r.signal[k] < s->shadow_margin_dn + 2.0 * q)
          ambiguous = true;  // a light grazing the surface: too close to the margin to call
      }
      if (expected & mask_saturated) expected = mask_saturated;  // then no shadow bits
      if (ambiguous && expected != mask_saturated) continue;
      // n_z <= -cos(85 deg) and rho >= 0.2: never dark or facing away when solved.
      const pixel_normal p = solve_pixel(*s, px);
      CHECK(p.mask == expected);
      const pixel_normal_reference ref =
          solve_pixel_reference(*s, std::vector<double>{double(px[0]), double(px[1]), double(px[2])}.data());
      CHECK(ref.mask == expected);
      if (expected & mask_shadowed) ++shadowed;
      if (expected & mask_saturated) ++saturated;
      if (expected == 0) ++valid;
      if (expected != 0) CHECK((p.n.x == 0 && p.n.y == 0 && p.n.z == 0));
    }
  }
  CHECK(shadowed > 200);
  CHECK(saturated > 200);
  CHECK(valid > 1000);
}

TEST_CASE("photometric: the fixed-point path agrees with the double reference over many pixels") {
  sim::rng g(0x0fedcba9u);
  long compared = 0, mask_differs = 0, pixels = 0;
  double worst_rad = 0.0, worst_albedo = 0.0, worst_albedo_rho = 0.0;
  for (int trial = 0; trial < 16; ++trial) {
    const int bits = (trial % 2 == 0) ? 8 : 16;
    const lights_case c = random_lights(g, bits, trial % 4 >= 2, false);
    const result<normal_setup> s = normal_setup::create(c.set, bits);
    REQUIRE(s.has_value());
    for (int i = 0; i < 2000; ++i) {
      std::int32_t px[3];
      double pd[3];
      for (int k = 0; k < 3; ++k) {
        px[k] = static_cast<std::int32_t>(g.uniform_int(0, static_cast<std::int32_t>(c.max_value)));
        pd[k] = px[k];
      }
      const pixel_normal p = solve_pixel(*s, px);
      const pixel_normal_reference ref = solve_pixel_reference(*s, pd);
      ++pixels;
      if (p.mask != ref.mask) {
        ++mask_differs;
        continue;
      }
      if (p.mask != 0) continue;
      const Eigen::Vector3d nr(ref.n[0], ref.n[1], ref.n[2]);
      // The fixed-point set-up rounds B to 1/256 DN: on the faintest pixels that shows.
      const double bb = std::sqrt((model_inverse(c).cwiseAbs() * Eigen::Vector3d::Constant(1.0 / 512.0)).squaredNorm());
      worst_rad = std::fmax(worst_rad, angle_rad(from_q14(p.n), nr) - std::asin(std::fmin(1.0, bb / ref.albedo)));
      const double ea = std::fabs(p.albedo_q12 / double(albedo_one_q12) - ref.albedo) - bb;
      if (ea > worst_albedo) {
        worst_albedo = ea;
        worst_albedo_rho = ref.albedo;
      }
      ++compared;
    }
  }
  CHECK(mask_differs <= pixels / 1000);
  CHECK(compared > 2000);
  CHECK(worst_rad <= 4.0 / normal_one_q14);  // ~0.014 degrees
  CHECK(worst_albedo <= 1.0 / albedo_one_q12 + 1e-4 * worst_albedo_rho);
}

TEST_CASE("photometric: ill-conditioned and invalid set-ups are rejected") {
  sim::rng g(0x111u);
  for (int trial = 0; trial < 20; ++trial) {
    lights_case c = random_lights(g, 8, trial % 2 == 1, false);
    REQUIRE(normal_setup::create(c.set, 8).has_value());

    // Coplanar lights: the third direction in the plane of the first two (then unit length).
    lights_case cop = c;
    const Eigen::Vector3d a = dir(c.set, 0), b = dir(c.set, 1);
    const double w = g.uniform(0.2, 0.8);
    const Eigen::Vector3d m = (w * a + (1.0 - w) * b).normalized();
    for (int j = 0; j < 3; ++j) cop.set.lights[2].direction[j] = static_cast<float>(m[j]);
    CHECK(normal_setup::create(cop.set, 8).error() == status::numeric_failure);

    // Singular crosstalk: the blue channel sees exactly what the green one sees.
    lights_case sing = c;
    for (int k = 0; k < 3; ++k) sing.set.crosstalk[2][k] = sing.set.crosstalk[1][k];
    CHECK(normal_setup::create(sing.set, 8).error() == status::numeric_failure);

    lights_case bad = c;
    bad.set.lights[trial % 3].intensity_dn = 0.0f;
    CHECK(normal_setup::create(bad.set, 8).error() == status::invalid_argument);
    bad = c;
    for (float& v : bad.set.lights[trial % 3].direction) v *= 1.05f;
    CHECK(normal_setup::create(bad.set, 8).error() == status::invalid_argument);
    bad = c;
    bad.set.lights[trial % 3].backscatter_dn = NAN;
    CHECK(normal_setup::create(bad.set, 8).error() == status::invalid_argument);
    bad = c;
    bad.set.lights[trial % 3].backscatter_dn = 255.0f;
    CHECK(normal_setup::create(bad.set, 8).error() == status::invalid_argument);
  }
  light_set ok = random_lights(g, 8, false, false).set;
  CHECK(normal_setup::create(ok, 0).error() == status::invalid_argument);
  CHECK(normal_setup::create(ok, 17).error() == status::invalid_argument);
  // The default light_set has all three lights along -Z: coplanar (rank 1) and E = 0.
  CHECK(!normal_setup::create(light_set{}, 8).has_value());
}

TEST_CASE("photometric: the integer square root and the helpers") {
  static_assert(photometric::detail::isqrt_u32(0) == 0, "");
  static_assert(photometric::detail::isqrt_u32(15) == 3, "");
  static_assert(photometric::detail::isqrt_u32(16) == 4, "");
  static_assert(photometric::detail::isqrt_u32(4294967295u) == 65535u, "");
  sim::rng g(7);
  for (int i = 0; i < 10000; ++i) {
    const std::uint32_t v = g.next_u32();
    const std::uint64_t r = photometric::detail::isqrt_u32(v);
    CHECK((r * r <= v && (r + 1) * (r + 1) > v));
  }
}

namespace {

// A small image of random surfaces in caller storage, rendered through the model.
struct test_image {
  std::int32_t w = 0, h = 0;
  std::vector<std::uint16_t> rgb16;  // interleaved, R G B
  std::vector<Eigen::Vector3d> truth;
  std::vector<double> rho;
  std::vector<double> range_mm;
};

test_image render_image(const lights_case& c, sim::rng& g, std::int32_t w, std::int32_t h,
                        bool ranges) {
  test_image im;
  im.w = w;
  im.h = h;
  im.rgb16.resize(static_cast<std::size_t>(w) * h * 3);
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x) {
      const Eigen::Vector3d n = random_normal(g, 40.0);
      const double rho = g.uniform(0.3, 0.9);
      const double drawn = g.uniform(c.set.working_distance_mm - 150.0, c.set.working_distance_mm + 250.0);
      const double r = ranges ? drawn : c.set.working_distance_mm;
      const rendered v = render(c, n, rho, r);
      for (int k = 0; k < 3; ++k)
        im.rgb16[(static_cast<std::size_t>(y) * w + x) * 3 + k] =
            static_cast<std::uint16_t>(quantise(v.value[k], c.max_value));
      im.truth.push_back(n);
      im.rho.push_back(rho);
      im.range_mm.push_back(r);
    }
  return im;
}

struct outputs {
  std::vector<normal_q14> n;
  std::vector<std::uint16_t> albedo;
  std::vector<std::uint8_t> mask;
  normal_map map(std::int32_t w, std::int32_t h) {
    n.assign(static_cast<std::size_t>(w) * h, normal_q14{});
    albedo.assign(n.size(), 0);
    mask.assign(n.size(), 0xff);
    return normal_map{n.data(), albedo.data(), mask.data(), w, h, w};
  }
};

}  // namespace

TEST_CASE_TEMPLATE("photometric: interleaved, BGR and planar views give the per-pixel answers", Pixel,
                   std::uint8_t, std::uint16_t) {
  sim::rng g(sizeof(Pixel) == 1 ? 21u : 22u);
  const int bits = sizeof(Pixel) == 1 ? 8 : 12;
  const lights_case c = random_lights(g, bits, true, false);
  const normal_setup s = normal_setup::create(c.set, bits).value();
  const std::int32_t w = 37, h = 23;
  const test_image im = render_image(c, g, w, h, false);
  const std::int32_t stride = 3 * w + 5;  // padded rows
  std::vector<Pixel> rgb(static_cast<std::size_t>(stride) * h, 0), bgr(rgb.size(), 0);
  std::vector<Pixel> planes[3];
  for (auto& p : planes) p.assign(static_cast<std::size_t>(w + 2) * h, 0);
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      for (int k = 0; k < 3; ++k) {
        const Pixel v = static_cast<Pixel>(im.rgb16[(static_cast<std::size_t>(y) * w + x) * 3 + k]);
        rgb[static_cast<std::size_t>(y) * stride + 3 * x + k] = v;
        bgr[static_cast<std::size_t>(y) * stride + 3 * x + (2 - k)] = v;
        planes[k][static_cast<std::size_t>(y) * (w + 2) + x] = v;
      }
  const auto v_rgb = rgb_view<Pixel>::create(rgb.data(), w, h, stride, bits, rgb_order::rgb).value();
  const auto v_bgr = rgb_view<Pixel>::create(bgr.data(), w, h, stride, bits, rgb_order::bgr).value();
  const auto v_pl = planar_rgb_view<Pixel>::create(planes[0].data(), planes[1].data(),
                                                   planes[2].data(), w, h, w + 2, bits).value();
  outputs a, b, p;
  REQUIRE(solve_normals(s, v_rgb, a.map(w, h)) == status::ok);
  REQUIRE(solve_normals(s, v_bgr, b.map(w, h)) == status::ok);
  REQUIRE(solve_normals(s, v_pl, p.map(w, h)) == status::ok);
  int valid = 0;
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      std::int32_t px[3] = {im.rgb16[i * 3], im.rgb16[i * 3 + 1], im.rgb16[i * 3 + 2]};
      const pixel_normal e = solve_pixel(s, px);
      for (const outputs* o : {&a, &b, &p}) {
        CHECK(o->mask[i] == e.mask);
        CHECK(o->n[i].x == e.n.x);
        CHECK(o->n[i].y == e.n.y);
        CHECK(o->n[i].z == e.n.z);
        CHECK(o->albedo[i] == e.albedo_q12);
      }
      if (e.mask == 0) ++valid;
    }
  CHECK(valid > w * h / 2);
  // A view of another bit depth, or an output of another size, is refused.
  const auto v_other = rgb_view<Pixel>::create(rgb.data(), w, h, stride, bits - 1).value();
  CHECK(solve_normals(s, v_other, a.map(w, h)) == status::invalid_argument);
  CHECK(solve_normals(s, v_rgb, a.map(w - 1, h)) == status::invalid_argument);
}

TEST_CASE("photometric: with the range map the attenuated image gives the unattenuated normals") {
  sim::rng g(0xbeef15u);
  for (int trial = 0; trial < 8; ++trial) {
    const int bits = trial % 4 == 3 ? 8 : 16;
    lights_case c = random_lights(g, bits, trial % 2 == 1, true);
    // Clearly different coefficients per channel, so that ignoring them biases the normals.
    c.set.lights[0].attenuation_per_mm = static_cast<float>(g.uniform(0.002, 0.004));
    c.set.lights[2].attenuation_per_mm = static_cast<float>(g.uniform(0.0, 0.0005));
    lights_case air = c;
    for (auto& l : air.set.lights) l.attenuation_per_mm = 0.0f;
    // Keep the attenuated signal below saturation at the nearest range.
    for (auto& l : c.set.lights) l.intensity_dn *= 0.5f;
    for (auto& l : air.set.lights) l.intensity_dn *= 0.5f;
    const normal_setup s = normal_setup::create(c.set, bits).value();
    const double D = c.set.working_distance_mm;
    const auto lut = attenuation_lut<256>::create(c.set, D - 200.0, D + 300.0).value();
    const std::int32_t w = 40, h = 30;
    sim::rng g2 = g;  // the same surfaces for both images
    const test_image wet = render_image(c, g, w, h, true);
    const test_image dry = render_image(air, g2, w, h, false);
    REQUIRE(wet.truth[7].isApprox(dry.truth[7]));
    std::vector<std::uint16_t> range(static_cast<std::size_t>(w) * h);
    for (std::size_t i = 0; i < range.size(); ++i) range[i] = range_q4_from_mm(wet.range_mm[i]);
    const auto v_wet = rgb_view<std::uint16_t>::create(wet.rgb16.data(), w, h, 3 * w, bits).value();
    const auto v_dry = rgb_view<std::uint16_t>::create(dry.rgb16.data(), w, h, 3 * w, bits).value();
    const auto v_range = image_view<std::uint16_t>::create(range.data(), w, h, w, 16).value();
    outputs corrected, dry_out, uncorrected;
    REQUIRE(solve_normals_attenuated(s, lut, v_wet, v_range, corrected.map(w, h)) == status::ok);
    REQUIRE(solve_normals(s, v_dry, dry_out.map(w, h)) == status::ok);
    REQUIRE(solve_normals(s, v_wet, uncorrected.map(w, h)) == status::ok);
    double sum_corr = 0.0, sum_unc = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < range.size(); ++i) {
      if (dry_out.mask[i] != 0 || corrected.mask[i] != 0) continue;
      const channel_light* L = c.set.lights;
      Eigen::Vector3d gains;
      for (int k = 0; k < 3; ++k) gains[k] = std::exp(L[k].attenuation_per_mm * (wet.range_mm[i] - D));
      const double bw = rounding_bound(c, gains), bd = rounding_bound(c, Eigen::Vector3d::Ones());
      // Rounding of both images, the range's 1/32 mm and the table's interpolation (< 1e-4).
      const double tol = std::asin(std::fmin(1.0, bw / wet.rho[i])) + std::asin(std::fmin(1.0, bd / wet.rho[i])) +
                         8.0 / normal_one_q14 + 2e-4;
      const double e = angle_rad(from_q14(corrected.n[i]), from_q14(dry_out.n[i]));
      CHECK(e <= tol);
      sum_corr += angle_rad(from_q14(corrected.n[i]), wet.truth[i]);
      if (uncorrected.mask[i] == 0) sum_unc += angle_rad(from_q14(uncorrected.n[i]), wet.truth[i]);
      ++n;
    }
    CHECK(n > w * h / 2);
    CHECK(sum_unc > 5.0 * sum_corr);  // the correction matters on these scenes
  }
}

TEST_CASE("photometric: the attenuation table follows exp(A (r - D))") {
  sim::rng g(99);
  for (int trial = 0; trial < 10; ++trial) {
    const lights_case c = random_lights(g, 8, false, true);
    const double D = c.set.working_distance_mm;
    const auto lut = attenuation_lut<256>::create(c.set, D - 250.0, D + 400.0).value();
    for (int i = 0; i < 500; ++i) {
      const double r = g.uniform(D - 250.0, D + 400.0);
      std::int32_t gq[3];
      lut.gains_q14(range_q4_from_mm(r), gq);
      for (int k = 0; k < 3; ++k) {
        const double expect = std::exp(c.set.lights[k].attenuation_per_mm * (r - D));
        CHECK(std::fabs(gq[k] / double(normal_one_q14) - expect) <= 2e-4 * expect + 1.0 / normal_one_q14);
      }
    }
    std::int32_t one[3];
    lut.gains_q14(0, one);
    CHECK((one[0] == normal_one_q14 && one[1] == normal_one_q14 && one[2] == normal_one_q14));
  }
  light_set s;
  s.working_distance_mm = 400.0f;
  CHECK(attenuation_lut<64>::create(s, 0.0, 500.0).error() == status::invalid_argument);
  CHECK(attenuation_lut<64>::create(s, 300.0, 200.0).error() == status::invalid_argument);
  s.lights[1].attenuation_per_mm = -0.001f;
  CHECK(attenuation_lut<64>::create(s, 100.0, 500.0).error() == status::invalid_argument);
}

TEST_CASE("photometric: range maps from the working plane and from a depth map") {
  sim::rng g(5);
  for (int trial = 0; trial < 5; ++trial) {
    calib::camera_intrinsics cam;
    cam.fx_px = g.uniform(300.0, 900.0);
    cam.fy_px = cam.fx_px * g.uniform(0.98, 1.02);
    const std::int32_t w = 64, h = 48;
    cam.cx_px = w / 2.0 + g.uniform(-3.0, 3.0);
    cam.cy_px = h / 2.0 + g.uniform(-3.0, 3.0);
    std::vector<float> norms(static_cast<std::size_t>(w) * h);
    REQUIRE(fill_ray_norms(cam, w, h, norms.data(), w) == status::ok);
    const double D = g.uniform(200.0, 800.0);
    std::vector<std::uint16_t> r(norms.size()), rd(norms.size());
    REQUIRE(fill_working_plane_ranges(norms.data(), w, D, w, h, r.data(), w) == status::ok);
    std::vector<float> depth(norms.size());
    for (auto& z : depth) z = static_cast<float>(g.uniform(100.0, 900.0));
    depth[3] = NAN;
    REQUIRE(fill_ranges_from_depth(norms.data(), w, depth.data(), w, w, h, rd.data(), w) == status::ok);
    for (std::int32_t y = 0; y < h; ++y)
      for (std::int32_t x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        const double xn = (x - cam.cx_px) / cam.fx_px, yn = (y - cam.cy_px) / cam.fy_px;
        const double len = std::sqrt(xn * xn + yn * yn + 1.0);
        CHECK(std::fabs(r[i] / 16.0 - D * len) <= 1.0 / 32.0 + 1e-4 * D);
        if (i == 3) CHECK(rd[i] == 0);
        else CHECK(std::fabs(rd[i] / 16.0 - depth[i] * len) <= 1.0 / 32.0 + 1e-4 * depth[i]);
      }
  }
}

TEST_CASE_TEMPLATE("photometric: the 3 x 3 mean solves the mean light signals of the valid neighbours", Pixel,
                   std::uint8_t, std::uint16_t) {
  sim::rng g(sizeof(Pixel) == 1 ? 0x33u : 0x34u);
  for (int trial = 0; trial < 6; ++trial) {
    const int bits = sizeof(Pixel) == 1 ? 8 : 16;
    lights_case c = random_lights(g, bits, trial % 2 == 1, false);
    const normal_setup s = normal_setup::create(c.set, bits).value();
    const std::int32_t w = 33, h = 21;
    test_image im = render_image(c, g, w, h, false);
    // Some saturated and some shadowed pixels (a channel at the maximum or at the backscatter).
    for (int k = 0; k < 40; ++k) {
      const std::size_t i = g.uniform_below(static_cast<std::uint32_t>(w * h));
      const int ch = static_cast<int>(g.uniform_below(3));
      im.rgb16[i * 3 + ch] = static_cast<std::uint16_t>(k % 2 ? c.max_value : std::floor(c.set.lights[ch].backscatter_dn));
    }
    std::vector<Pixel> px(im.rgb16.begin(), im.rgb16.end());
    const auto view = rgb_view<Pixel>::create(px.data(), w, h, 3 * w, bits).value();
    normal_smoothing_storage<64> storage;
    outputs plain, mean;
    REQUIRE(solve_normals(s, view, plain.map(w, h)) == status::ok);
    REQUIRE(solve_normals(s, view, mean.map(w, h), storage.view()) == status::ok);

    // The expectation in double: x = C^-1 (I - B) with Eigen, own tests, mean, solve.
    Eigen::Matrix3d C, Minv = model_inverse(c);
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) C(r, k) = c.set.crosstalk[r][k];
    const Eigen::Matrix3d Cinv = C.inverse();
    const Eigen::Matrix3d G = Minv * C;  // L^-1 diag(1/E)
    std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(w) * h);
    std::vector<bool> ok(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
      Eigen::Vector3d I, B;
      bool sat = false;
      for (int k = 0; k < 3; ++k) {
        I[k] = px[i * 3 + k];
        B[k] = c.set.lights[k].backscatter_dn;
        sat = sat || I[k] >= c.max_value;
      }
      x[i] = Cinv * (I - B);
      ok[i] = !sat && x[i].minCoeff() > s.shadow_margin_dn;
      CHECK(ok[i] == (plain.mask[i] == 0 || (plain.mask[i] & (mask_saturated | mask_shadowed)) == 0));
    }
    int solved = 0;
    for (std::int32_t y = 0; y < h; ++y)
      for (std::int32_t xx = 0; xx < w; ++xx) {
        const std::size_t i = static_cast<std::size_t>(y) * w + xx;
        // Saturation and shadow masks are the unsmoothed ones.
        CHECK((mean.mask[i] & (mask_saturated | mask_shadowed | mask_shadow_r | mask_shadow_g | mask_shadow_b)) ==
              (plain.mask[i] & (mask_saturated | mask_shadowed | mask_shadow_r | mask_shadow_g | mask_shadow_b)));
        if (!ok[i]) continue;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int n = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const std::int32_t yy = y + dy, x2 = xx + dx;
            if (yy < 0 || yy >= h || x2 < 0 || x2 >= w) continue;
            const std::size_t j = static_cast<std::size_t>(yy) * w + x2;
            if (!ok[j]) continue;
            sum += x[j];
            ++n;
          }
        const Eigen::Vector3d m = G * (sum / n);
        if (m.norm() < s.min_albedo * 1.01 || m.z() > -1e-3) continue;  // near the dark / away limits
        REQUIRE(mean.mask[i] == 0);
        const double bb = std::sqrt((G.cwiseAbs() * Cinv.cwiseAbs() * Eigen::Vector3d::Constant(1.0 / 512.0)).squaredNorm());
        CHECK(angle_rad(from_q14(mean.n[i]), m.normalized()) <= std::asin(std::fmin(1.0, bb / m.norm())) + 4.0 / normal_one_q14);
        ++solved;
      }
    CHECK(solved > w * h / 2);
    // Storage narrower than the image.
    normal_smoothing_storage<16> narrow;
    CHECK(solve_normals(s, view, mean.map(w, h), narrow.view()) == status::invalid_argument);
  }
}

TEST_CASE("photometric: the 3 x 3 mean reduces the noise on a plane of textured albedo") {
  sim::rng g(0x77u);
  const lights_case c = random_lights(g, 16, true, false);
  const normal_setup s = normal_setup::create(c.set, 16).value();
  const std::int32_t w = 48, h = 32;
  const Eigen::Vector3d n = random_normal(g, 30.0);
  std::vector<std::uint16_t> px(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < px.size() / 3; ++i) {
    const rendered r = render(c, n, g.uniform(0.3, 0.9), c.set.working_distance_mm);
    for (int k = 0; k < 3; ++k)  // noise of about 1 % of the signal range
      px[i * 3 + k] = static_cast<std::uint16_t>(quantise(r.value[k] + g.uniform(-1.0, 1.0) * 0.01 * c.max_value, c.max_value));
  }
  const auto view = rgb_view<std::uint16_t>::create(px.data(), w, h, 3 * w, 16).value();
  normal_smoothing_storage<64> storage;
  outputs plain, mean;
  REQUIRE(solve_normals(s, view, plain.map(w, h)) == status::ok);
  REQUIRE(solve_normals(s, view, mean.map(w, h), storage.view()) == status::ok);
  double e_plain = 0.0, e_mean = 0.0;
  int count = 0;
  for (std::size_t i = 0; i < plain.mask.size(); ++i) {
    if (plain.mask[i] != 0 || mean.mask[i] != 0) continue;
    e_plain += angle_rad(from_q14(plain.n[i]), n);
    e_mean += angle_rad(from_q14(mean.n[i]), n);
    ++count;
  }
  REQUIRE(count > w * h * 9 / 10);
  // Nine samples: the error falls by about 3 (2 with the border's smaller neighbourhoods).
  CHECK(e_mean < 0.5 * e_plain);
}

}  // namespace photometric_normals_test
