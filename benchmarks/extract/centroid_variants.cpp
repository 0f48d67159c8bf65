// Why the centroid is what it is: RMS centre error of weight variants on single noise-free and
// noisy Gaussian stripes over 64 sub-pixel phases, unclipped and clipped (8-bit).
//
//   bench_centroid_variants [--quick] [--json FILE]
//
// Variants (all over the equation-7 region [b, d], weights measured from the floor T):
//   eq9_pure   w = I / (256 - I), the paper's equation 9 as written (double)
//   eq9_flat   equation 9 held flat above 3/4 of full scale (double)
//   ridgeline  ridgeline's region_centroid: equation 9 with its tangent above 3/4, and the
//              half-level flank crossings for clipped regions (integer, the library itself)
//   linear     w = I (double)
//   crossing   midpoint of the half-height flank crossings, for every region (double)
//   no_floor   ridgeline's weight without the floor T (w(I) itself), unclipped regions (double)
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/extract/centroid.hpp"

using namespace ridgeline;

namespace {
double eq9(double i) { const double u = std::min(i / 256.0, 255.0 / 256.0); return u / (1 - u); }
double eq9_flat(double i) { const double u = std::min(i / 256.0, 0.75); return u / (1 - u); }
double eq9_tangent(double i) { const double u = i / 256.0; return u < 0.75 ? u / (1 - u) : 3 + 16 * (u - 0.75); }
}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE]");
  if (!opt.ok) return 2;
  const int reps = opt.quick ? 2 : 20;
  const char* names[6] = {"eq9_pure", "eq9_flat", "ridgeline", "linear", "crossing", "no_floor"};
  bench::json_rows json;
  std::printf("Centre error (RMS px) of centroid variants, 64 sub-pixel phases, background 10 DN, 8-bit\n\n");
  std::printf("%6s %6s %6s %8s | %9s %9s %9s %9s %9s %9s\n", "sigma", "peak", "noise", "clipped", names[0],
              names[1], names[2], names[3], names[4], names[5]);
  std::mt19937 rng(1);
  std::normal_distribution<double> nd(0, 1);
  const density_weight<std::uint8_t> weight(8);
  for (double sigma : {1.5, 2.0, 3.0})
    for (double peak : {120.0, 200.0, 230.0, 245.0, 500.0, 1500.0})
      for (double noise : {0.0, 2.0}) {
        double se[6] = {0, 0, 0, 0, 0, 0};
        long n = 0, clipped_px = 0;
        for (int k = 0; k < 64; ++k)
          for (int rep = 0; rep < (noise > 0 ? reps : 1); ++rep) {
            const double x0 = 40 + k / 64.0;
            std::vector<double> line(80);
            std::vector<std::uint8_t> px(80);
            for (int x = 0; x < 80; ++x) {
              const double s = sigma * std::sqrt(2.0);
              double v = 10 + peak * sigma * std::sqrt(2 * M_PI) * 0.5 *
                                  (std::erf((x + .5 - x0) / s) - std::erf((x - .5 - x0) / s));
              v = std::min(255.0, std::max(0.0, std::round(v + noise * nd(rng))));
              line[static_cast<std::size_t>(x)] = v;
              px[static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(v);
              clipped_px += v >= 255;
            }
            int b = -1, d = -1;  // equation 7 with K = 12, no filter
            for (int x = 1; x < 80; ++x) {
              if (line[static_cast<std::size_t>(x)] - line[static_cast<std::size_t>(x - 1)] >= 12 && b < 0) b = x;
              if (line[static_cast<std::size_t>(x - 1)] - line[static_cast<std::size_t>(x)] >= 12) d = x - 1;
            }
            if (b < 1 || d < b) continue;
            const double t = std::max(line[static_cast<std::size_t>(b - 1)], line[static_cast<std::size_t>(d + 1)]);
            auto cog = [&](auto w, bool floor = true) {
              double sw = 0, swx = 0;
              for (int x = b; x <= d; ++x) {
                const double ww = std::max(0.0, w(line[static_cast<std::size_t>(x)]) - (floor ? w(t) : 0.0));
                sw += ww;
                swx += ww * x;
              }
              return swx / sw;
            };
            auto crossing = [&]() {
              const double mx = *std::max_element(line.begin() + b, line.begin() + d + 1);
              const double lv = t + 0.5 * (mx - t);
              int xl = b;
              while (line[static_cast<std::size_t>(xl)] < lv) ++xl;
              int xr = d;
              while (line[static_cast<std::size_t>(xr)] < lv) --xr;
              const double left = xl - 1 + (lv - line[static_cast<std::size_t>(xl - 1)]) /
                                               (line[static_cast<std::size_t>(xl)] - line[static_cast<std::size_t>(xl - 1)]);
              const double right = xr + (line[static_cast<std::size_t>(xr)] - lv) /
                                            (line[static_cast<std::size_t>(xr)] - line[static_cast<std::size_t>(xr + 1)]);
              return 0.5 * (left + right);
            };
            subpixel ours{};
            if (!region_centroid(px.data(), 80, b, d, weight, 255u, ours)) continue;
            const double est[6] = {cog(eq9), cog(eq9_flat), ours.px(), cog([](double i) { return i; }), crossing(),
                                   cog(eq9_tangent, false)};
            for (int m = 0; m < 6; ++m) se[m] += (est[m] - x0) * (est[m] - x0);
            ++n;
          }
        if (n == 0) continue;
        const double clipped = static_cast<double>(clipped_px) / (64.0 * (noise > 0 ? reps : 1));
        std::printf("%6.1f %6.0f %6.0f %8.1f |", sigma, peak, noise, clipped);
        json.begin_row();
        json.add("sigma_px", sigma);
        json.add("peak_dn", peak);
        json.add("noise_dn", noise);
        json.add("clipped_px_per_line", clipped);
        for (int m = 0; m < 6; ++m) {
          const double rms = std::sqrt(se[m] / static_cast<double>(n));
          std::printf(" %9.4f", rms);
          json.add(names[m], rms);
        }
        std::printf("\n");
      }
  if (!opt.json_path.empty() && !json.write(opt.json_path, "centroid_variants", {})) return 1;
  return 0;
}
