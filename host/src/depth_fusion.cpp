// ridgeline host library: depth fusion (depth_fusion.hpp; seed section 3.4).
#include "ridgeline/host/depth_fusion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "ridgeline/fusion/laser_distance.hpp"

namespace ridgeline::host {

namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  return v[m];
}

}  // namespace

io::outcome fuse_depth(std::int32_t width_px, std::int32_t height_px, const std::vector<double>& log_ps,
                       const std::vector<std::uint8_t>& known, const std::vector<laser_depth_point>& points,
                       const fusion_options& options, std::vector<float>& depth_mm, fusion_report* report) {
  fusion_report rep;
  const std::size_t w = static_cast<std::size_t>(width_px < 0 ? 0 : width_px);
  const std::size_t h = static_cast<std::size_t>(height_px < 0 ? 0 : height_px);
  if (w == 0 || h == 0 || log_ps.size() != w * h || known.size() != w * h)
    return io::outcome::failure(status::invalid_argument, "the photometric depth does not have the image's size");
  const bool laser_only = options.mode == fusion_mode::laser_only;
  // The residual (or, laser-only, ln Z itself) of every usable point, grouped by row.
  std::vector<std::vector<fusion::row_sample>> rows(h);
  std::vector<std::vector<std::int32_t>> row_frame(h);
  std::vector<double> all;
  for (const laser_depth_point& p : points) {
    const bool on_image = p.row >= 0 && static_cast<std::size_t>(p.row) < h && std::isfinite(p.x_px) && p.x_px >= 0.0f &&
                          p.x_px <= static_cast<float>(w - 1) && p.z_mm > 0.0 && std::isfinite(p.z_mm);
    if (!on_image) {
      ++rep.points_outside;
      continue;
    }
    double value = std::log(p.z_mm);
    if (!laser_only) {
      // ln Z_photometric at the sub-pixel centre: linear between the two pixels, or the one
      // that is known.
      const std::size_t row = static_cast<std::size_t>(p.row) * w;
      const std::size_t u0 = static_cast<std::size_t>(std::floor(p.x_px));
      const std::size_t u1 = std::min(u0 + 1, w - 1);
      const double t = p.x_px - static_cast<double>(u0);
      const bool k0 = known[row + u0] != 0, k1 = known[row + u1] != 0;
      double ps;
      if (k0 && k1)
        ps = (1.0 - t) * log_ps[row + u0] + t * log_ps[row + u1];
      else if (k0 && t < 0.5)
        ps = log_ps[row + u0];
      else if (k1 && t >= 0.5)
        ps = log_ps[row + u1];
      else {
        ++rep.points_outside;
        continue;
      }
      value -= ps;
    }
    rows[static_cast<std::size_t>(p.row)].push_back(fusion::row_sample{p.x_px, static_cast<float>(value)});
    row_frame[static_cast<std::size_t>(p.row)].push_back(p.frame);
  }
  // Outliers: against the median residual of their row (laser-only: not applicable, ln Z varies).
  for (std::size_t v = 0; v < h; ++v) {
    auto& r = rows[v];
    auto& fr = row_frame[v];
    if (r.empty() || laser_only || !(options.outlier_log_depth > 0.0) || r.size() < 3) continue;
    std::vector<double> vals;
    for (const auto& s : r) vals.push_back(s.value);
    const double med = median_of(vals);
    std::size_t keep = 0;
    for (std::size_t k = 0; k < r.size(); ++k) {
      if (std::fabs(r[k].value - med) > options.outlier_log_depth) {
        ++rep.points_outliers;
        continue;
      }
      r[keep] = r[k];
      fr[keep] = fr[k];
      ++keep;
    }
    r.resize(keep);
    fr.resize(keep);
  }
  // Smoothing along each line: the mean residual of the same frame's points within k rows.
  if (!laser_only && options.line_smoothing_rows > 0) {
    const std::int64_t k = options.line_smoothing_rows;
    // Per frame, the residual of each row (NaN: none), as a dense column per frame.
    std::vector<std::int32_t> frames;
    for (const auto& fr : row_frame) frames.insert(frames.end(), fr.begin(), fr.end());
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    const std::size_t nf = frames.size();
    std::vector<double> line(nf * h, std::numeric_limits<double>::quiet_NaN());
    auto slot = [&](std::int32_t f) {
      return static_cast<std::size_t>(std::lower_bound(frames.begin(), frames.end(), f) - frames.begin());
    };
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t q = 0; q < rows[v].size(); ++q) line[slot(row_frame[v][q]) * h + v] = rows[v][q].value;
    // Prefix sums per frame: the mean over [v - k, v + k] in O(1).
    std::vector<double> sum(h + 1), cnt(h + 1);
    std::vector<double> smoothed(nf * h, std::numeric_limits<double>::quiet_NaN());
    for (std::size_t f = 0; f < nf; ++f) {
      const double* l = line.data() + f * h;
      for (std::size_t v = 0; v < h; ++v) {
        const bool ok = std::isfinite(l[v]);
        sum[v + 1] = sum[v] + (ok ? l[v] : 0.0);
        cnt[v + 1] = cnt[v] + (ok ? 1.0 : 0.0);
      }
      for (std::size_t v = 0; v < h; ++v) {
        if (!std::isfinite(l[v])) continue;
        const std::size_t a = static_cast<std::size_t>(std::max<std::int64_t>(0, static_cast<std::int64_t>(v) - k));
        const std::size_t b = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(h), static_cast<std::int64_t>(v) + k + 1));
        smoothed[f * h + v] = (sum[b] - sum[a]) / (cnt[b] - cnt[a]);
      }
    }
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t q = 0; q < rows[v].size(); ++q)
        rows[v][q].value = static_cast<float>(smoothed[slot(row_frame[v][q]) * h + v]);
  }
  for (auto& r : rows) {
    if (r.empty()) continue;
    for (const auto& s : r) all.push_back(s.value);
    rep.points_used += static_cast<std::int32_t>(r.size());
    fusion::sort_row_samples(r.data(), r.size());
  }
  if (rep.points_used == 0) {
    if (report) *report = rep;
    return io::outcome::failure(status::invalid_argument, "no laser point falls on the photometric surface");
  }
  rep.median_residual = median_of(all);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  depth_mm.assign(w * h, nan);
  if (options.mode == fusion_mode::photometric_only) {
    for (std::size_t i = 0; i < w * h; ++i)
      if (known[i]) {
        depth_mm[i] = static_cast<float>(std::exp(log_ps[i] + rep.median_residual));
        ++rep.pixels_known;
      }
    if (report) *report = rep;
    return io::outcome::success();
  }
  // The residual field: along the rows between the lines, then down the columns for rows the
  // lines miss.
  std::vector<float> field(w * h, nan);
  for (std::size_t v = 0; v < h; ++v) {
    const std::vector<fusion::row_sample>& r = rows[v];
    if (r.empty()) continue;
    (void)fusion::interpolate_row(r.data(), r.size(), width_px, field.data() + v * w, options.limits);
  }
  (void)fusion::fill_columns(field.data(), width_px, height_px, w, options.limits);
  if (!laser_only && options.field_smoothing_px > 0) {
    const std::int64_t k = options.field_smoothing_px;
    std::vector<double> sum(w + 1), cnt(w + 1);
    for (std::size_t v = 0; v < h; ++v) {
      float* row = field.data() + v * w;
      for (std::size_t u = 0; u < w; ++u) {
        const bool ok = std::isfinite(row[u]);
        sum[u + 1] = sum[u] + (ok ? row[u] : 0.0);
        cnt[u + 1] = cnt[u] + (ok ? 1.0 : 0.0);
      }
      for (std::size_t u = 0; u < w; ++u) {
        if (!std::isfinite(row[u])) continue;
        const std::size_t a = static_cast<std::size_t>(std::max<std::int64_t>(0, static_cast<std::int64_t>(u) - k));
        const std::size_t b = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(w), static_cast<std::int64_t>(u) + k + 1));
        row[u] = static_cast<float>((sum[b] - sum[a]) / (cnt[b] - cnt[a]));
      }
    }
  }
  for (std::size_t i = 0; i < w * h; ++i) {
    if (!std::isfinite(field[i])) continue;
    if (laser_only) {
      depth_mm[i] = std::exp(field[i]);
    } else {
      if (!known[i]) continue;
      depth_mm[i] = static_cast<float>(std::exp(log_ps[i] + static_cast<double>(field[i])));
    }
    ++rep.pixels_known;
  }
  if (report) *report = rep;
  return io::outcome::success();
}

std::vector<float> laser_distance_px(std::int32_t width_px, std::int32_t height_px,
                                     const std::vector<laser_depth_point>& points) {
  const std::size_t w = static_cast<std::size_t>(width_px < 1 ? 1 : width_px);
  const std::size_t h = static_cast<std::size_t>(height_px < 1 ? 1 : height_px);
  std::vector<std::uint8_t> mask(w * h, 0);
  for (const laser_depth_point& p : points) {
    if (!std::isfinite(p.x_px)) continue;
    const long u = std::lround(p.x_px);
    if (p.row >= 0 && static_cast<std::size_t>(p.row) < h && u >= 0 && static_cast<std::size_t>(u) < w)
      mask[static_cast<std::size_t>(p.row) * w + static_cast<std::size_t>(u)] = 1;
  }
  std::vector<std::uint32_t> d2(w * h);
  std::vector<std::int64_t> scratch(fusion::laser_distance_scratch_count(static_cast<std::int32_t>(w), static_cast<std::int32_t>(h)));
  std::vector<float> out(w * h, std::numeric_limits<float>::infinity());
  if (fusion::squared_laser_distance(mask.data(), static_cast<std::int32_t>(w), static_cast<std::int32_t>(h), w, d2.data(), w,
                                     scratch.data(), scratch.size()) != status::ok)
    return out;
  for (std::size_t i = 0; i < w * h; ++i)
    if (d2[i] != fusion::no_laser_distance2) out[i] = std::sqrt(static_cast<float>(d2[i]));
  return out;
}

}  // namespace ridgeline::host
