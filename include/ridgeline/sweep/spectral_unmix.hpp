// ridgeline: laser separation by spectral unmixing, one frame at a time. Not in the seed
// (section 3.3 uses keyframes); it applies when the laser's colour differs from the scene's
// light: the camera's three channels see, per pixel, f = a l + b1 s1 + b2 s2 (+ noise), where l
// is the laser's colour, s1 and s2 are up to two colours of the scene's light (what a white
// surface returns under the scene's lights, per channel) and a, b1, b2 >= 0 vary per pixel. The
// linear combination u . f with u . l = 1 and u . s_k = 0 gives a, the laser's amount, whatever
// the scene's shading and albedo (as long as the albedo is grey: a coloured albedo tilts the
// scene's colour out of span(s1, s2) and leaks in).
//
// u is the minimum-norm solution: l's component orthogonal to span(s_k), divided by its squared
// length. Its norm |u| is the noise gain (per-channel noise sigma becomes |u| sigma). Conditioning
// limits, checked at configure():
// - the scene colours must be independent: the second's component orthogonal to the first at
//   least 5 % of its length (else numeric_failure);
// - the laser must stand out of their span: the gain |u| (with l scaled to a largest component
//   of 1) at most max_noise_gain (default 8, else numeric_failure). With three scene-light
//   colours spanning RGB no combination is left: only two can be cancelled.
//
// Per pixel, integer: a = (sum_c u_c f_c + 2^11) >> 12 with u in Q12, clamped to 0..max. The
// laser-only grey image is a in DN of the laser's strongest channel; the background is
// f_c - l_c a, clamped at 0 (the offset stays in it); the laser image is then divided by the
// background (albedo_normalisation, distortion_area.hpp; off with normalise = false). No heap,
// no state between frames.
#ifndef RIDGELINE_SWEEP_SPECTRAL_UNMIX_HPP
#define RIDGELINE_SWEEP_SPECTRAL_UNMIX_HPP

#include <cmath>
#include <cstddef>
#include <algorithm>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/core/status.hpp"
#include "ridgeline/sweep/distortion_area.hpp"

namespace ridgeline {
namespace sweep {

/// The colours of an unmixing set-up: per channel r, g, b, any positive scale each.
struct unmix_setup {
  double laser[3] = {1.0, 0.0, 0.0};
  double scene[2][3] = {{0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  int scene_count = 2;             ///< 0, 1 or 2 scene colours to cancel
  /// A constant offset per channel subtracted (clamped at 0) before the combination, DN: the
  /// water's backscatter (the lights file's backscatter_dn), a constant colour that would
  /// otherwise be a third scene colour. 0..65535.
  std::int32_t offset_dn[3] = {0, 0, 0};
  double max_noise_gain = 8.0;     ///< >= 1
  /// The laser-only image divided by the background (distortion_area.hpp); its offsets are
  /// taken from offset_dn.
  bool normalise = true;
};

template <typename Pixel>
class spectral_unmixer {
  static_assert(is_pixel<Pixel>::value, "spectral_unmixer reads 8-bit or 16-bit samples.");

 public:
  /// Computes the combination. invalid_argument for a negative or zero laser colour, a zero
  /// scene colour, scene_count outside 0..2 or max_noise_gain below 1; numeric_failure for an
  /// ill-conditioned set-up (see above). On failure nothing changes.
  status configure(const unmix_setup& s) noexcept {
    if (s.scene_count < 0 || s.scene_count > 2 || !(s.max_noise_gain >= 1.0) || s.max_noise_gain > 1000.0)
      return status::invalid_argument;
    for (int c = 0; c < 3; ++c)
      if (s.offset_dn[c] < 0 || s.offset_dn[c] > 65535) return status::invalid_argument;
    double l[3];
    double lmax = 0.0;
    for (int c = 0; c < 3; ++c) {
      if (!(s.laser[c] >= 0.0)) return status::invalid_argument;
      lmax = s.laser[c] > lmax ? s.laser[c] : lmax;
    }
    if (!(lmax > 0.0)) return status::invalid_argument;
    for (int c = 0; c < 3; ++c) l[c] = s.laser[c] / lmax;
    // Orthonormal basis of the scene colours (Gram-Schmidt).
    double e[2][3] = {};
    for (int k = 0; k < s.scene_count; ++k) {
      double v[3] = {s.scene[k][0], s.scene[k][1], s.scene[k][2]};
      const double n0 = std::sqrt(dot(v, v));
      if (!(n0 > 0.0) || !std::isfinite(n0)) return status::invalid_argument;
      for (int m = 0; m < k; ++m) {
        const double p = dot(v, e[m]);
        for (int c = 0; c < 3; ++c) v[c] -= p * e[m][c];
      }
      const double n = std::sqrt(dot(v, v));
      if (n < 0.05 * n0) return status::numeric_failure;
      for (int c = 0; c < 3; ++c) e[k][c] = v[c] / n;
    }
    double p[3] = {l[0], l[1], l[2]};
    for (int k = 0; k < s.scene_count; ++k) {
      const double d = dot(p, e[k]);
      for (int c = 0; c < 3; ++c) p[c] -= d * e[k][c];
    }
    const double pp = dot(p, p);
    if (!(pp > 0.0)) return status::numeric_failure;
    const double gain = 1.0 / std::sqrt(pp);
    if (gain > s.max_noise_gain) return status::numeric_failure;
    for (int c = 0; c < 3; ++c) {
      u_q12_[c] = static_cast<std::int32_t>(std::lround(p[c] / pp * 4096.0));
      l_q12_[c] = static_cast<std::int32_t>(std::lround(l[c] * 4096.0));
    }
    for (int c = 0; c < 3; ++c) offset_[c] = s.offset_dn[c];
    normalise_ = s.normalise;
    gain_ = gain;
    configured_ = true;
    return status::ok;
  }

  /// The noise gain |u| of the configured set-up.
  double noise_gain() const noexcept { return gain_; }
  const std::int32_t* coefficients_q12() const noexcept { return u_q12_; }

  /// Separates one frame into the laser-only image and the background (RGB order), both
  /// caller-owned and of the frame's size. out_of_order before a successful configure();
  /// invalid_argument for an empty frame, null outputs or outputs of another size.
  status separate(rgb_view<Pixel> frame, mutable_image_view<Pixel> laser, mutable_rgb_view<Pixel> background) const noexcept {
    if (!configured_) return status::out_of_order;
    const std::int32_t w = frame.width_px(), h = frame.height_px();
    if (frame.empty() || frame.data() == nullptr || laser.data == nullptr || background.data == nullptr ||
        laser.width_px != w || laser.height_px != h || background.width_px != w || background.height_px != h ||
        laser.stride_px < w || background.stride_samples < 3 * w)
      return status::invalid_argument;
    const std::int64_t max_dn = (std::int64_t{1} << frame.bit_depth()) - 1;
    albedo_normalisation an;
    an.enabled = normalise_;
    for (int c = 0; c < 3; ++c) an.offset_dn[c] = offset_[c];
    const normaliser norm = make_normaliser(an, frame.bit_depth());
    // 32-bit sums for 8-bit samples when |u_c| x 3 x 255 fits (any gain up to about 680),
    // 64-bit otherwise (16-bit samples: |u| up to 1000 x 4096 times three 16-bit samples).
    std::int64_t umax = 0;
    for (int c = 0; c < 3; ++c) umax = std::max<std::int64_t>(umax, u_q12_[c] < 0 ? -std::int64_t{u_q12_[c]} : u_q12_[c]);
    if (sizeof(Pixel) == 1 && umax * 3 * 255 + 4096 < (std::int64_t{1} << 31)) {
      run<std::int32_t>(frame, laser, background, max_dn, norm);
    } else {
      run<std::int64_t>(frame, laser, background, max_dn, norm);
    }
    return status::ok;
  }

 private:
  template <typename T>
  static T sub(T v, T o) noexcept {
    const T d = v - o;
    return d > 0 ? d : 0;
  }

  template <typename acc>
  void run(rgb_view<Pixel> frame, mutable_image_view<Pixel> laser, mutable_rgb_view<Pixel> background, std::int64_t max_dn,
           const normaliser& norm) const noexcept {
    const std::int32_t w = frame.width_px(), h = frame.height_px();
    const acc u0 = u_q12_[0], u1 = u_q12_[1], u2 = u_q12_[2], l0 = l_q12_[0], l1 = l_q12_[1], l2 = l_q12_[2];
    const acc off0 = offset_[0], off1 = offset_[1], off2 = offset_[2], top = static_cast<acc>(max_dn);
    const int o0 = frame.sample_offset(rgb_channel::r), o1 = frame.sample_offset(rgb_channel::g),
              o2 = frame.sample_offset(rgb_channel::b);
    for (std::int32_t y = 0; y < h; ++y) {
      const Pixel* f = frame.row_ptr(y);
      Pixel* lo = laser.row_ptr(y);
      Pixel* bo = background.row_ptr(y);
      for (std::int32_t x = 0; x < w; ++x) {
        const acc f0 = f[3 * x + o0], f1 = f[3 * x + o1], f2 = f[3 * x + o2];
        acc a = (u0 * sub(f0, off0) + u1 * sub(f1, off1) + u2 * sub(f2, off2) + 2048) >> 12;
        a = a < 0 ? 0 : a;
        a = a > top ? top : a;
        const acc b0 = f0 - ((l0 * a + 2048) >> 12);
        const acc b1 = f1 - ((l1 * a + 2048) >> 12);
        const acc b2 = f2 - ((l2 * a + 2048) >> 12);
        const Pixel bp[3] = {static_cast<Pixel>(b0 < 0 ? 0 : b0), static_cast<Pixel>(b1 < 0 ? 0 : b1),
                             static_cast<Pixel>(b2 < 0 ? 0 : b2)};
        bo[3 * x] = bp[0];
        bo[3 * x + 1] = bp[1];
        bo[3 * x + 2] = bp[2];
        lo[x] = normalised_laser(static_cast<Pixel>(a), bp, norm);
      }
    }
  }
  static double dot(const double* a, const double* b) noexcept { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  std::int32_t u_q12_[3] = {4096, 0, 0};
  std::int32_t l_q12_[3] = {4096, 0, 0};
  std::int32_t offset_[3] = {0, 0, 0};
  bool normalise_ = true;
  double gain_ = 1.0;
  bool configured_ = false;
};

}  // namespace sweep
}  // namespace ridgeline

#endif  // RIDGELINE_SWEEP_SPECTRAL_UNMIX_HPP
