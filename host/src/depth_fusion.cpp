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

std::int32_t label_regions(std::int32_t width_px, std::int32_t height_px, const std::vector<std::uint8_t>& known,
                           std::int32_t erode_px, std::vector<std::int32_t>& labels) {
  const std::size_t w = static_cast<std::size_t>(width_px < 0 ? 0 : width_px);
  const std::size_t h = static_cast<std::size_t>(height_px < 0 ? 0 : height_px);
  labels.assign(w * h, 0);
  if (known.size() != w * h) return 0;
  // The core: the known pixels erode_px steps (4-neighbours) from any unknown pixel.
  std::vector<std::uint8_t> core(known.begin(), known.end());
  for (std::int32_t step = 0; step < erode_px; ++step) {
    std::vector<std::uint8_t> next = core;
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t u = 0; u < w; ++u) {
        const std::size_t i = v * w + u;
        if (!core[i]) continue;
        next[i] = (u == 0 || core[i - 1]) && (u + 1 == w || core[i + 1]) && (v == 0 || core[i - w]) &&
                  (v + 1 == h || core[i + w]);
      }
    core.swap(next);
  }
  std::int32_t count = 0;
  std::vector<std::size_t> stack;
  for (std::size_t s = 0; s < w * h; ++s) {
    if (!core[s] || labels[s] != 0) continue;
    const std::int32_t l = ++count;
    labels[s] = l;
    stack.push_back(s);
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      const std::size_t u = i % w;
      auto visit = [&](std::size_t j) {
        if (core[j] && labels[j] == 0) {
          labels[j] = l;
          stack.push_back(j);
        }
      };
      if (u > 0) visit(i - 1);
      if (u + 1 < w) visit(i + 1);
      if (i >= w) visit(i - w);
      if (i + w < w * h) visit(i + w);
    }
  }
  if (erode_px > 0) {
    // The known pixels off the core join a labelled neighbour, growing the regions back over
    // the eroded rim (erode_px + 1 sweeps); what is still unlabelled after that stays 0.
    for (std::int32_t pass = 0; pass <= erode_px; ++pass) {
      std::vector<std::int32_t> next = labels;
      for (std::size_t i = 0; i < w * h; ++i) {
        if (!known[i] || labels[i] != 0) continue;
        const std::size_t u = i % w;
        std::int32_t l = 0;
        if (u > 0 && labels[i - 1]) l = labels[i - 1];
        else if (u + 1 < w && labels[i + 1]) l = labels[i + 1];
        else if (i >= w && labels[i - w]) l = labels[i - w];
        else if (i + w < w * h && labels[i + w]) l = labels[i + w];
        next[i] = l;
      }
      labels.swap(next);
    }
  }
  return count;
}

io::outcome fuse_depth(std::int32_t width_px, std::int32_t height_px, const std::vector<double>& log_ps,
                       const std::vector<std::uint8_t>& known, const std::vector<laser_depth_point>& points,
                       const fusion_options& options, std::vector<float>& depth_mm, fusion_report* report,
                       const std::vector<std::int32_t>* regions, std::vector<std::int32_t>* regions_out) {
  fusion_report rep;
  const std::size_t w = static_cast<std::size_t>(width_px < 0 ? 0 : width_px);
  const std::size_t h = static_cast<std::size_t>(height_px < 0 ? 0 : height_px);
  if (w == 0 || h == 0 || log_ps.size() != w * h || known.size() != w * h)
    return io::outcome::failure(status::invalid_argument, "the photometric depth does not have the image's size");
  const bool laser_only = options.mode == fusion_mode::laser_only;
  // The regions: each is fused on its own. Without the split (and for the laser alone, which
  // needs no normals) the whole image is region 1.
  std::vector<std::int32_t> region;
  const bool split = options.split_regions && !laser_only;
  if (split && regions && regions->size() == w * h) {
    region = *regions;
    for (std::int32_t l : region) rep.regions = std::max(rep.regions, l);
  } else if (split) {
    rep.regions = label_regions(width_px, height_px, known, region_erosion_for(options, width_px), region);
  } else {
    region.assign(w * h, 1);
    rep.regions = 1;
  }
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
    const std::size_t row = static_cast<std::size_t>(p.row) * w;
    const std::size_t u0 = static_cast<std::size_t>(std::floor(p.x_px));
    const std::size_t u1 = std::min(u0 + 1, w - 1);
    const double t = p.x_px - static_cast<double>(u0);
    // The point's region: its nearer pixel's, else the other one's.
    const std::size_t un = t < 0.5 ? u0 : u1, uf = t < 0.5 ? u1 : u0;
    const std::int32_t reg = region[row + un] > 0 ? region[row + un] : region[row + uf];
    if (reg <= 0) {
      ++rep.points_outside;
      continue;
    }
    if (!laser_only) {
      // ln Z_photometric at the sub-pixel centre: linear between the two pixels when both are
      // known and in the point's region, else the one that is.
      const bool k0 = known[row + u0] != 0 && region[row + u0] == reg, k1 = known[row + u1] != 0 && region[row + u1] == reg;
      double ps;
      if (k0 && k1)
        ps = (1.0 - t) * log_ps[row + u0] + t * log_ps[row + u1];
      else if (k0 && (t < 0.5 || !split))
        ps = log_ps[row + u0];
      else if (k1 && (t >= 0.5 || !split))
        ps = log_ps[row + u1];
      else {
        ++rep.points_outside;
        continue;
      }
      value -= ps;
    }
    rows[static_cast<std::size_t>(p.row)].push_back(fusion::row_sample{p.x_px, static_cast<float>(value), reg});
    row_frame[static_cast<std::size_t>(p.row)].push_back(p.frame);
  }
  // Depth steps that the normals do not show (an occluding edge with known normals on both
  // sides): the laser's raw residuals jump there. The points are joined into clusters where
  // neighbours (the same line on the next rows, the next line on the same row) of one region
  // agree within step_log_depth; clusters of fewer than min_cluster_points are dropped (as
  // outliers), and every pixel of a region takes the cluster of the geodesically nearest point
  // (a breadth-first growth from the points through the region's pixels), so a region that two
  // clusters share is cut between them.
  if (split && options.step_log_depth > 0.0) {
    struct pref {
      std::uint32_t row, k;
    };
    std::vector<pref> ids;
    std::vector<std::size_t> first(h + 1, 0);
    for (std::size_t v = 0; v < h; ++v) {
      first[v] = ids.size();
      for (std::size_t q = 0; q < rows[v].size(); ++q) ids.push_back(pref{static_cast<std::uint32_t>(v), static_cast<std::uint32_t>(q)});
    }
    first[h] = ids.size();
    const std::size_t np = ids.size();
    std::vector<std::size_t> parent(np);
    for (std::size_t i = 0; i < np; ++i) parent[i] = i;
    auto find = [&](std::size_t i) {
      while (parent[i] != i) {
        parent[i] = parent[parent[i]];
        i = parent[i];
      }
      return i;
    };
    auto join = [&](std::size_t a, std::size_t b) {
      const fusion::row_sample& sa = rows[ids[a].row][ids[a].k];
      const fusion::row_sample& sb = rows[ids[b].row][ids[b].k];
      if (sa.region != sb.region || !(std::fabs(sa.value - sb.value) <= options.step_log_depth)) return;
      parent[find(a)] = find(b);
    };
    for (std::size_t v = 0; v < h; ++v) {
      // The next line on the row (by x).
      std::vector<std::size_t> order(first[v + 1] - first[v]);
      for (std::size_t q = 0; q < order.size(); ++q) order[q] = first[v] + q;
      std::sort(order.begin(), order.end(),
                [&](std::size_t a, std::size_t b) { return rows[v][ids[a].k].x_px < rows[v][ids[b].k].x_px; });
      for (std::size_t q = 1; q < order.size(); ++q) join(order[q - 1], order[q]);
      // The same line on the next two rows.
      for (std::size_t dv = 1; dv <= 2 && v + dv < h; ++dv)
        for (std::size_t a = first[v]; a < first[v + 1]; ++a)
          for (std::size_t b = first[v + dv]; b < first[v + dv + 1]; ++b)
            if (row_frame[v][ids[a].k] == row_frame[v + dv][ids[b].k]) join(a, b);
    }
    std::vector<std::int32_t> size(np, 0), cluster(np, 0);
    for (std::size_t i = 0; i < np; ++i) ++size[find(i)];
    std::int32_t clusters = 0;
    // A cluster below min_cluster_points is dropped only where its region holds a larger one
    // (it then disagrees with the rest of its surface); alone in its region it stays.
    std::vector<std::int32_t> largest(static_cast<std::size_t>(rep.regions) + 1, 0);
    for (std::size_t i = 0; i < np; ++i)
      if (find(i) == i) {
        std::int32_t& m = largest[static_cast<std::size_t>(rows[ids[i].row][ids[i].k].region)];
        m = std::max(m, size[i]);
      }
    for (std::size_t i = 0; i < np; ++i)
      if (find(i) == i && (size[i] >= options.min_cluster_points ||
                           largest[static_cast<std::size_t>(rows[ids[i].row][ids[i].k].region)] < options.min_cluster_points))
        cluster[i] = ++clusters;
    // The growth: seeds at the points' pixels, then 4-neighbours of the same region.
    std::vector<std::int32_t> label(w * h, 0);
    std::vector<std::size_t> queue;
    queue.reserve(w * h);
    for (std::size_t i = 0; i < np; ++i) {
      const std::int32_t c = cluster[find(i)];
      const fusion::row_sample& s = rows[ids[i].row][ids[i].k];
      const std::size_t u = static_cast<std::size_t>(std::lround(s.x_px));
      const std::size_t px = static_cast<std::size_t>(ids[i].row) * w + std::min(u, w - 1);
      if (c == 0 || region[px] != s.region || label[px] != 0) continue;
      label[px] = c;
      queue.push_back(px);
    }
    // The growth goes by clearance (the distance to the nearest pixel without a normal): first
    // through the pixels at least 16 px from one, then 8, 4, 2 and the rest, so the open parts
    // of a surface are claimed by their own points before a narrow passage (an occluding edge's
    // corner where no shadow parts the surfaces) lets another cluster through.
    std::vector<std::uint8_t> unknown(w * h);
    for (std::size_t i = 0; i < w * h; ++i) unknown[i] = known[i] ? 0 : 1;
    std::vector<std::uint32_t> d2(w * h);
    std::vector<std::int64_t> scratch(fusion::laser_distance_scratch_count(width_px, height_px));
    if (fusion::squared_laser_distance(unknown.data(), width_px, height_px, w, d2.data(), w, scratch.data(), scratch.size()) !=
        status::ok)
      d2.assign(w * h, 0);
    for (const std::uint32_t clearance : {256u, 64u, 16u, 4u, 0u}) {
      if (clearance == 256u) {
        // the seeds are the first front
      } else {
        queue.clear();
        for (std::size_t i = 0; i < w * h; ++i)
          if (label[i] != 0) queue.push_back(i);
      }
      for (std::size_t head = 0; head < queue.size(); ++head) {
        const std::size_t i = queue[head];
        const std::size_t u = i % w;
        auto visit = [&](std::size_t j) {
          if (label[j] == 0 && region[j] == region[i] && (d2[j] == fusion::no_laser_distance2 || d2[j] >= clearance)) {
            label[j] = label[i];
            queue.push_back(j);
          }
        };
        if (u > 0) visit(i - 1);
        if (u + 1 < w) visit(i + 1);
        if (i >= w) visit(i - w);
        if (i + w < w * h) visit(i + w);
      }
    }
    // The points of a dropped cluster go; the others take their cluster as region (a point
    // whose pixel another cluster reached first keeps its own).
    for (std::size_t v = 0; v < h; ++v) {
      auto& r = rows[v];
      auto& fr = row_frame[v];
      std::size_t keep = 0;
      for (std::size_t q = 0; q < r.size(); ++q) {
        const std::int32_t c = cluster[find(first[v] + q)];
        if (c == 0) {
          ++rep.points_outliers;
          continue;
        }
        r[keep] = r[q];
        r[keep].region = c;
        fr[keep] = fr[q];
        ++keep;
      }
      r.resize(keep);
      fr.resize(keep);
    }
    // Regions no point reached keep labels above the clusters' (unanchored, counted below).
    std::vector<std::int32_t> rename(static_cast<std::size_t>(rep.regions) + 1, 0);
    std::int32_t next = clusters;
    for (std::size_t i = 0; i < w * h; ++i) {
      if (label[i] != 0 || region[i] <= 0) continue;
      std::int32_t& rn = rename[static_cast<std::size_t>(region[i])];
      if (rn == 0) rn = ++next;
      label[i] = rn;
    }
    region.swap(label);
    rep.regions = next;
  }
  // Outliers (laser-only: not applicable, ln Z varies): against the median residual of their
  // row within their region; with split regions, against the median of their own line's
  // points within outlier_rows rows in the same region instead, which a depth step that the
  // regions miss (the residual then differs between the two sides of the step) does not
  // turn into a wrong majority.
  if (!laser_only && options.outlier_log_depth > 0.0 && split) {
    const std::int64_t k = 4;
    std::vector<std::int32_t> frames;
    for (const auto& fr : row_frame) frames.insert(frames.end(), fr.begin(), fr.end());
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    const std::size_t nf = frames.size();
    std::vector<double> line(nf * h, std::numeric_limits<double>::quiet_NaN());
    std::vector<std::int32_t> line_region(nf * h, 0);
    auto slot = [&](std::int32_t f) {
      return static_cast<std::size_t>(std::lower_bound(frames.begin(), frames.end(), f) - frames.begin());
    };
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t q = 0; q < rows[v].size(); ++q) {
        const std::size_t i = slot(row_frame[v][q]) * h + v;
        line[i] = rows[v][q].value;
        line_region[i] = rows[v][q].region;
      }
    std::vector<double> vals;
    for (std::size_t v = 0; v < h; ++v) {
      auto& r = rows[v];
      auto& fr = row_frame[v];
      std::size_t keep = 0;
      for (std::size_t q = 0; q < r.size(); ++q) {
        const std::size_t f = slot(fr[q]);
        const std::size_t a0 = static_cast<std::size_t>(std::max<std::int64_t>(0, static_cast<std::int64_t>(v) - k));
        const std::size_t b0 = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(h), static_cast<std::int64_t>(v) + k + 1));
        vals.clear();
        for (std::size_t y = a0; y < b0; ++y)
          if (line_region[f * h + y] == r[q].region && std::isfinite(line[f * h + y])) vals.push_back(line[f * h + y]);
        if (vals.size() >= 3 && std::fabs(r[q].value - median_of(vals)) > options.outlier_log_depth) {
          ++rep.points_outliers;
          continue;
        }
        r[keep] = r[q];
        fr[keep] = fr[q];
        ++keep;
      }
      r.resize(keep);
      fr.resize(keep);
    }
  }
  for (std::size_t v = 0; v < h && !split; ++v) {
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
  // Smoothing along each line: the mean residual of the same frame's points within k rows, in
  // the same region.
  if (!laser_only && options.line_smoothing_rows > 0) {
    const std::int64_t k = options.line_smoothing_rows;
    std::vector<std::int32_t> frames;
    for (const auto& fr : row_frame) frames.insert(frames.end(), fr.begin(), fr.end());
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    const std::size_t nf = frames.size();
    std::vector<double> line(nf * h, std::numeric_limits<double>::quiet_NaN());
    std::vector<std::int32_t> line_region(nf * h, 0);
    auto slot = [&](std::int32_t f) {
      return static_cast<std::size_t>(std::lower_bound(frames.begin(), frames.end(), f) - frames.begin());
    };
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t q = 0; q < rows[v].size(); ++q) {
        const std::size_t i = slot(row_frame[v][q]) * h + v;
        line[i] = rows[v][q].value;
        line_region[i] = rows[v][q].region;
      }
    std::vector<double> smoothed(nf * h, std::numeric_limits<double>::quiet_NaN());
    if (!split) {
      // One region: prefix sums per frame, the mean over [v - k, v + k] in O(1).
      std::vector<double> sum(h + 1), cnt(h + 1);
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
    } else {
      // Per region: the points of the window in the same region only (a line has few regions;
      // the direct sum is 2 k + 1 terms per point).
      for (std::size_t f = 0; f < nf; ++f) {
        const double* l = line.data() + f * h;
        const std::int32_t* lr = line_region.data() + f * h;
        for (std::size_t v = 0; v < h; ++v) {
          if (!std::isfinite(l[v])) continue;
          const std::size_t a = static_cast<std::size_t>(std::max<std::int64_t>(0, static_cast<std::int64_t>(v) - k));
          const std::size_t b = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(h), static_cast<std::int64_t>(v) + k + 1));
          double s = 0.0;
          int c = 0;
          for (std::size_t q = a; q < b; ++q)
            if (lr[q] == lr[v] && std::isfinite(l[q])) {
              s += l[q];
              ++c;
            }
          smoothed[f * h + v] = s / c;
        }
      }
    }
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t q = 0; q < rows[v].size(); ++q)
        rows[v][q].value = static_cast<float>(smoothed[slot(row_frame[v][q]) * h + v]);
  }
  std::vector<std::vector<double>> region_values(static_cast<std::size_t>(rep.regions) + 1);
  for (auto& r : rows) {
    if (r.empty()) continue;
    for (const auto& s : r) {
      all.push_back(s.value);
      region_values[static_cast<std::size_t>(s.region)].push_back(s.value);
    }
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
  // lines miss, each within its region.
  std::vector<float> field(w * h, nan);
  for (std::size_t v = 0; v < h; ++v) {
    const std::vector<fusion::row_sample>& r = rows[v];
    if (r.empty()) continue;
    (void)fusion::interpolate_row_regions(r.data(), r.size(), region.data() + v * w, width_px, field.data() + v * w,
                                          options.limits);
  }
  (void)fusion::fill_columns_regions(field.data(), region.data(), width_px, height_px, w, w, options.limits);
  if (!laser_only && options.field_smoothing_px > 0) {
    // Along each row over the known values of the same run of one region.
    const std::int64_t k = options.field_smoothing_px;
    std::vector<double> sum(w + 1), cnt(w + 1);
    std::vector<float> out_row(w);
    for (std::size_t v = 0; v < h; ++v) {
      float* row = field.data() + v * w;
      const std::int32_t* rr = region.data() + v * w;
      std::size_t a0 = 0;
      while (a0 < w) {
        std::size_t b0 = a0 + 1;
        while (b0 < w && rr[b0] == rr[a0]) ++b0;
        sum[a0] = 0.0;
        cnt[a0] = 0.0;
        for (std::size_t u = a0; u < b0; ++u) {
          const bool ok = std::isfinite(row[u]);
          sum[u + 1] = sum[u] + (ok ? row[u] : 0.0);
          cnt[u + 1] = cnt[u] + (ok ? 1.0 : 0.0);
        }
        for (std::size_t u = a0; u < b0; ++u) {
          out_row[u] = row[u];
          if (!std::isfinite(row[u])) continue;
          const std::size_t a = static_cast<std::size_t>(std::max<std::int64_t>(static_cast<std::int64_t>(a0), static_cast<std::int64_t>(u) - k));
          const std::size_t b = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(b0), static_cast<std::int64_t>(u) + k + 1));
          out_row[u] = static_cast<float>((sum[b] - sum[a]) / (cnt[b] - cnt[a]));
        }
        a0 = b0;
      }
      for (std::size_t u = 0; u < w; ++u) row[u] = out_row[u];
    }
  }
  // Where two regions touch (a cut the laser placed through known pixels, or two grown rims
  // meeting), the cut's place is known only to about a line's spacing: the pixels within
  // cut_margin_px of it are left unknown rather than given one side's depth.
  std::vector<std::uint8_t> at_cut;
  if (split && options.cut_margin_px > 0) {
    std::vector<std::uint8_t> b(w * h, 0);
    for (std::size_t v = 0; v < h; ++v)
      for (std::size_t u = 0; u < w; ++u) {
        const std::size_t i = v * w + u;
        const std::int32_t l = region[i];
        if (l <= 0) continue;
        if ((u + 1 < w && region[i + 1] > 0 && region[i + 1] != l) || (v + 1 < h && region[i + w] > 0 && region[i + w] != l)) {
          b[i] = 1;
          if (u + 1 < w && region[i + 1] > 0 && region[i + 1] != l) b[i + 1] = 1;
          if (v + 1 < h && region[i + w] > 0 && region[i + w] != l) b[i + w] = 1;
        }
      }
    const std::int64_t r = options.cut_margin_px;
    std::vector<std::int32_t> c(std::max(w, h) + 1);
    std::vector<std::uint8_t> t(w * h, 0);
    for (std::size_t v = 0; v < h; ++v) {
      c[0] = 0;
      for (std::size_t u = 0; u < w; ++u) c[u + 1] = c[u] + b[v * w + u];
      for (std::size_t u = 0; u < w; ++u) {
        const std::size_t a0 = static_cast<std::size_t>(std::max<std::int64_t>(0, static_cast<std::int64_t>(u) - r));
        const std::size_t b0 = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(w), static_cast<std::int64_t>(u) + r + 1));
        t[v * w + u] = c[b0] - c[a0] > 0;
      }
    }
    at_cut.assign(w * h, 0);
    for (std::size_t u = 0; u < w; ++u) {
      c[0] = 0;
      for (std::size_t v = 0; v < h; ++v) c[v + 1] = c[v] + t[v * w + u];
      for (std::size_t v = 0; v < h; ++v) {
        const std::size_t a0 = static_cast<std::size_t>(std::max<std::int64_t>(0, static_cast<std::int64_t>(v) - r));
        const std::size_t b0 = static_cast<std::size_t>(std::min<std::int64_t>(static_cast<std::int64_t>(h), static_cast<std::int64_t>(v) + r + 1));
        at_cut[v * w + u] = c[b0] - c[a0] > 0;
      }
    }
  }
  std::vector<double> region_median(region_values.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<std::uint8_t> unanchored_seen(region_values.size(), 0);
  for (std::size_t l = 1; l < region_values.size(); ++l)
    if (!region_values[l].empty()) region_median[l] = median_of(region_values[l]);
  for (std::size_t i = 0; i < w * h; ++i) {
    if (laser_only) {
      if (!std::isfinite(field[i])) continue;
      depth_mm[i] = std::exp(field[i]);
      ++rep.pixels_known;
      continue;
    }
    if (!known[i]) continue;
    if (!at_cut.empty() && at_cut[i]) {
      ++rep.pixels_at_cuts;
      continue;
    }
    double f = field[i];
    const std::size_t l = static_cast<std::size_t>(region[i] > 0 ? region[i] : 0);
    if (!std::isfinite(f) && l > 0) {
      if (!std::isfinite(region_median[l])) {
        ++rep.pixels_unanchored;
        if (!unanchored_seen[l]) {
          unanchored_seen[l] = 1;
          ++rep.regions_unanchored;
        }
        continue;
      }
      if (!options.fill_regions || !split) continue;
      f = region_median[l];
      ++rep.pixels_region_filled;
    }
    if (!std::isfinite(f)) continue;
    depth_mm[i] = static_cast<float>(std::exp(log_ps[i] + f));
    ++rep.pixels_known;
  }
  if (regions_out) regions_out->swap(region);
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
