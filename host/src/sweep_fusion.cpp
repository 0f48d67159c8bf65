// ridgeline host library: the fusion half of the sweep chain (sweep_fusion.hpp).
#include "ridgeline/host/sweep_fusion.hpp"

#include <chrono>
#include <ctime>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>

#include "ridgeline/calib/camera_model.hpp"
#include "ridgeline/photometric/attenuation.hpp"
#include "ridgeline/sweep/triangulate.hpp"

namespace ridgeline::host {

namespace {

// Processor time of this (single-threaded) process: the "one core" figure, which a busy
// machine's other processes do not inflate as they do wall time.
using cpu_time = std::clock_t;
cpu_time cpu_now() { return std::clock(); }
double ms_since(cpu_time t0) { return 1000.0 * static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC; }

}  // namespace

sweep_fusion::sweep_fusion(std::int32_t w, std::int32_t h) : solver_(w, h, true) {}
sweep_fusion::~sweep_fusion() = default;

io::outcome sweep_fusion::create(const calib::camera_intrinsics& camera, const photometric::light_set& lights,
                                 std::int32_t width_px, std::int32_t height_px, int bit_depth,
                                 const sweep_fusion_config& config, std::unique_ptr<sweep_fusion>& out) {
  pixel_rays rays;
  if (io::outcome o = make_pixel_rays(camera, width_px, height_px, rays); !o.ok()) return o;
  const result<photometric::normal_setup> setup = photometric::normal_setup::create(lights, bit_depth, config.normals);
  if (!setup)
    return io::outcome::failure(status::invalid_argument,
                                std::string("the lights cannot be inverted: ") + to_string(setup.error()) +
                                    (setup.error() == status::numeric_failure
                                         ? " (light directions nearly coplanar or crosstalk singular)"
                                         : " (a direction not of unit length, an intensity <= 0, a backscatter out of range)"));
  if (config.attenuation_iterations < 0 || config.attenuation_iterations > 20)
    return io::outcome::failure(status::invalid_argument, "attenuation iterations outside 0..20");
  std::unique_ptr<sweep_fusion> f(new sweep_fusion(width_px, height_px));
  f->camera_ = camera;
  f->lights_ = lights;
  f->config_ = config;
  f->bit_depth_ = bit_depth;
  f->rays_ = std::move(rays);
  f->setup_ = *setup;
  const std::size_t n = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
  f->ray_norm_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    f->ray_norm_[i] = f->rays_.valid[i] ? static_cast<float>(std::sqrt(f->rays_.x[i] * f->rays_.x[i] +
                                                                       f->rays_.y[i] * f->rays_.y[i] + 1.0))
                                        : std::numeric_limits<float>::quiet_NaN();
  out = std::move(f);
  return io::outcome::success();
}

io::outcome sweep_fusion::run(const rgb_view<std::uint8_t>& background, const std::vector<laser_centre>& centres,
                              const std::vector<sweep::frame_plane>& planes, sweep_fusion_result& out) {
  return run_impl(background, centres, planes, out);
}
io::outcome sweep_fusion::run(const rgb_view<std::uint16_t>& background, const std::vector<laser_centre>& centres,
                              const std::vector<sweep::frame_plane>& planes, sweep_fusion_result& out) {
  return run_impl(background, centres, planes, out);
}

template <typename Pixel>
io::outcome sweep_fusion::run_impl(const rgb_view<Pixel>& background, const std::vector<laser_centre>& centres,
                                   const std::vector<sweep::frame_plane>& planes, sweep_fusion_result& out) {
  const std::int32_t w = rays_.width_px, h = rays_.height_px;
  if (background.width_px() != w || background.height_px() != h)
    return io::outcome::failure(status::invalid_argument,
                                "background of " + std::to_string(background.width_px()) + " x " +
                                    std::to_string(background.height_px()) + " px for a chain of " + std::to_string(w) +
                                    " x " + std::to_string(h));
  if (background.bit_depth() != bit_depth_)
    return io::outcome::failure(status::invalid_argument, "background of " + std::to_string(background.bit_depth()) +
                                                              " bits for a chain of " + std::to_string(bit_depth_));
  const auto t_start = cpu_now();
  out = sweep_fusion_result{};
  out.width_px = w;
  out.height_px = h;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);

  // 1. Triangulation (seed section 3.1): each centre with its frame's plane.
  auto t0 = cpu_now();
  std::unordered_map<std::int32_t, const sweep::frame_plane*> plane_of;
  for (const sweep::frame_plane& p : planes) plane_of[p.frame] = &p;
  out.points.reserve(centres.size());
  for (const laser_centre& c : centres) {
    const auto it = plane_of.find(c.frame);
    if (it == plane_of.end()) {
      ++out.centres_without_plane;
      continue;
    }
    const sweep::triangulated_point t = sweep::triangulate_px(camera_, *it->second, c.x_px, c.row);
    if (!t.ok()) {
      ++out.centres_not_triangulated;
      continue;
    }
    out.points.push_back(laser_depth_point{c.row, c.x_px, t.z_mm, c.frame});
  }
  out.timing.triangulate_ms = ms_since(t0);

  std::vector<photometric::normal_q14> nq(n);
  std::vector<std::uint8_t> mask(n);
  std::vector<std::uint16_t> range_q4(n, 0);
  const photometric::normal_map map{nq.data(), nullptr, mask.data(), w, h, w};
  const image_view<std::uint16_t> range_view(range_q4.data(), w, h, w, 16);
  // The gain table over the ranges the scene can have: a tenth of the working distance to four
  // times it (clamped to the table's 4095 mm).
  const double d_mm = lights_.working_distance_mm;
  const bool attenuating = lights_.lights[0].attenuation_per_mm > 0.0f || lights_.lights[1].attenuation_per_mm > 0.0f ||
                           lights_.lights[2].attenuation_per_mm > 0.0f;
  photometric::attenuation_lut<256> lut;
  if (attenuating && d_mm > 0.0) {
    const result<photometric::attenuation_lut<256>> l =
        photometric::attenuation_lut<256>::create(lights_, 0.1 * d_mm, std::fmin(4.0 * d_mm, 4095.0));
    if (!l) return io::outcome::failure(status::invalid_argument, "the lights' attenuation cannot be tabulated");
    lut = *l;
    (void)photometric::fill_working_plane_ranges(ray_norm_.data(), w, d_mm, w, h, range_q4.data(), w);
  }
  std::vector<double> log_ps;
  log_depth_gradients grad;
  std::vector<float> previous;
  std::vector<std::int32_t> fused_regions;
  const int passes = 1 + (attenuating ? config_.attenuation_iterations : 0);
  for (int pass = 0; pass < passes; ++pass) {
    // 2. Normals (seed section 3.2), with the Beer-Lambert gains of the current ranges.
    t0 = cpu_now();
    const status s = attenuating ? photometric::solve_normals_attenuated(setup_, lut, background, range_view, map)
                                 : photometric::solve_normals(setup_, background, map);
    if (s != status::ok) return io::outcome::failure(s, std::string("normals: ") + to_string(s));
    out.normals_xyz.assign(3 * n, std::numeric_limits<float>::quiet_NaN());
    out.normal_pixels = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (mask[i] != 0) continue;
      const float k = 1.0f / photometric::normal_one_q14;
      out.normals_xyz[3 * i] = nq[i].x * k;
      out.normals_xyz[3 * i + 1] = nq[i].y * k;
      out.normals_xyz[3 * i + 2] = nq[i].z * k;
      ++out.normal_pixels;
    }
    out.timing.normals_ms += ms_since(t0);
    // 3. Integration.
    t0 = cpu_now();
    poisson_report prep;
    poisson_options popt = config_.poisson;
    popt.warm_start = pass > 0;  // the last pass's surface is close: fewer CG steps
    gradients_from_normals(rays_, out.normals_xyz.data(), grad);
    // The regions (depth_fusion.hpp's label_regions): the integration does not join them.
    // From the second pass on, the cuts the last fusion found through known pixels (an
    // occluding edge's corner) cut the integration too, so the jump there does not bend the
    // surfaces on either side.
    if (config_.fusion.split_regions) {
      if (pass > 0 && fused_regions.size() == n)
        grad.region = fused_regions;
      else
        (void)label_regions(w, h, grad.known, region_erosion_for(config_.fusion, w), grad.region);
    }
    if (io::outcome o = solver_.solve(grad, log_ps, popt, &prep); !o.ok()) return o;
    out.cg_iterations.push_back(prep.iterations);
    out.timing.integrate_ms += ms_since(t0);
    // 4. Fusion (seed section 3.4).
    t0 = cpu_now();
    if (io::outcome o = fuse_depth(w, h, log_ps, grad.known, out.points, config_.fusion, out.depth_mm, &out.report,
                                   grad.region.empty() ? nullptr : &grad.region, &fused_regions);
        !o.ok())
      return o;
    out.timing.fuse_ms += ms_since(t0);
    if (pass > 0) {
      double s2 = 0.0;
      std::size_t c = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(out.depth_mm[i]) && std::isfinite(previous[i])) {
          s2 += (out.depth_mm[i] - previous[i]) * (out.depth_mm[i] - previous[i]);
          ++c;
        }
      out.pass_change_mm.push_back(c ? std::sqrt(s2 / static_cast<double>(c)) : 0.0);
    }
    if (pass + 1 < passes) {
      previous = out.depth_mm;
      t0 = cpu_now();
      (void)photometric::fill_ranges_from_depth(ray_norm_.data(), w, out.depth_mm.data(), w, w, h, range_q4.data(), w);
      out.timing.normals_ms += ms_since(t0);
    }
  }
  out.timing.total_ms = ms_since(t_start);
  // The comparisons (not timed): the last pass's photometric surface alone, and the laser alone.
  fusion_options o = config_.fusion;
  o.mode = fusion_mode::photometric_only;
  (void)fuse_depth(w, h, log_ps, grad.known, out.points, o, out.photometric_depth_mm);
  o.mode = fusion_mode::laser_only;
  (void)fuse_depth(w, h, log_ps, grad.known, out.points, o, out.laser_depth_mm);
  return io::outcome::success();
}

}  // namespace ridgeline::host
