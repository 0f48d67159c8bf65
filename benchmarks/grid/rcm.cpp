// bench_grid_rcm: the robust correction (grid/rcm.hpp, RCM, seed section 2.3) on simulated
// laser-grid frames (sim/grid_scene.hpp, sim/grid_render.hpp): per scene, the crossings refined,
// the RMS and largest error against the simulator's truth, the Cramer-Rao bound of the same
// weighted fits, FLM's own error (the candidates), OpenCV's cornerSubPix on the same candidates
// where OpenCV is installed, and the time per image.
//
// The Cramer-Rao bound: each Steger centre the fit kept has the bound 1 / sqrt(I) of a centre
// estimated from its cut, I = sum over the cut's pixels of (d mu / d c)^2 / var, with mu the
// noiseless frame (rendered at 16 bits without noise), d mu / d c = -(d mu / d across) by a
// central difference, and var = read^2 + mu * dn_per_electron + 1/12 (the renderer's noise and
// the quantisation; saturated pixels carry none), as sim/cramer_rao.hpp does for one row. The
// bounds are propagated through the same weighted fits (C = M^-1 (sum w^2 var phi phi^T) M^-1)
// and the intersection (J^-1 diag(var H, var G) J^-T) to a bound on E|error|^2 per crossing;
// "CRB" is the RMS of its square root, "ratio" the measured RMS over it.
//
// Scenes: the seed's set-up (2048 x 2048, f 3500 px, 120 mm, 1 m; sim::seed_grid_setup) on a
// plane, a fold (box edge), a cylinder, a step with occlusion, dim and no ambient light, a dim
// laser (no saturation), and the second preset (1280 x 1024, sim::compact_grid_setup).
// --quick: two small random rigs (a plane and a fold), in a few seconds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "../common/report.hpp"
#include "ridgeline/grid/flm.hpp"
#include "ridgeline/grid/rcm.hpp"
#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"

#ifdef RIDGELINE_BENCH_HAS_OPENCV
#include <opencv2/imgproc.hpp>
#endif

namespace {

using namespace ridgeline;
using clock_type = std::chrono::steady_clock;

struct scene_case {
  std::string name;
  sim::grid_setup setup;
  sim::grid_scene scene;
  double strip_fwhm_px = 6.0;
  double spacing_px = 91.0;
};

struct scene_result {
  std::string name;
  int width = 0, height = 0;
  int visible = 0;        // visible crossings in the left image
  int candidates = 0;     // FLM candidates
  int matched = 0;        // candidates within 8 px of a visible crossing
  int refined = 0;        // matched candidates RCM refined (outcome ok)
  int failed = 0;         // matched candidates RCM refused
  double rms_px = 0.0, max_px = 0.0, crb_px = 0.0, flm_rms_px = 0.0, cv_rms_px = -1.0;
  double clean_rms_px = 0.0;  // the same without the crossings near an edge
  int clean = 0;
  double pred_rms_px = 0.0;   // RMS of sqrt(trace of RCM's own covariance)
  double plain_rms_px = 0.0;  // RCM without the texture compensation
  double rcm_ms = 0.0, flm_ms = 0.0, cv_ms = -1.0;
  double us_per_crossing = 0.0;
};

double ms_since(clock_type::time_point t0) {
  return std::chrono::duration<double, std::milli>(clock_type::now() - t0).count();
}

/// The bound on E|error|^2 of one crossing, from the fits' kept centres (see the file comment).
double crossing_crb_var(const grid::rcm_detail& det, const grid::crossing_point& p,
                        const std::vector<std::uint16_t>& clean16, int width, int height,
                        const sim::grid_camera_noise& noise, double strip_sigma_px) {
  auto mu = [&](int x, int y) {
    return static_cast<double>(clean16[static_cast<std::size_t>(y) * width + x]) / 257.0;
  };
  double strip_var[2] = {0.0, 0.0};
  for (int s = 0; s < 2; ++s) {
    const grid::rcm_strip_detail& d = s == 0 ? det.horizontal : det.vertical;
    const int p_n = d.degree + 1;
    double M[3][3] = {}, S[3][3] = {};
    for (int i = 0; i < d.count; ++i) {
      if (!d.inlier[i]) continue;
      const int a = static_cast<int>(std::lround(d.along_px[i]));
      const int c = static_cast<int>(std::lround(d.across_px[i]));
      const int k = static_cast<int>(std::ceil(5.0 * strip_sigma_px)) + 2;
      double info = 0.0;
      for (int q = c - k; q <= c + k; ++q) {
        int x0, y0, x1, y1, x2, y2;  // the pixel and its two neighbours across the strip
        if (s == 0) { x0 = x1 = x2 = a; y0 = q; y1 = q - 1; y2 = q + 1; }
        else { y0 = y1 = y2 = a; x0 = q; x1 = q - 1; x2 = q + 1; }
        if (x1 < 0 || y1 < 0 || x2 >= width || y2 >= height) continue;
        const double m0 = mu(x0, y0);
        if (m0 >= 254.5) continue;  // saturated: no information
        const double g = 0.5 * (mu(x2, y2) - mu(x1, y1));
        const double var = noise.read_noise_dn * noise.read_noise_dn + m0 * noise.dn_per_electron + 1.0 / 12.0;
        info += g * g / var;
      }
      if (!(info > 0.0)) return -1.0;
      const double vi = 1.0 / info;
      const double x = (d.along_px[i] - d.origin_px) / d.scale_px;
      const double phi[3] = {1.0, x, x * x};
      const double w = d.weight[i];
      for (int r = 0; r < p_n; ++r)
        for (int cc = 0; cc < p_n; ++cc) {
          M[r][cc] += w * phi[r] * phi[cc];
          S[r][cc] += w * w * vi * phi[r] * phi[cc];
        }
    }
    // M^-1 by Gauss-Jordan (2 x 2 or 3 x 3, double).
    double inv[3][3] = {}, A[3][6] = {};
    for (int r = 0; r < p_n; ++r) {
      for (int cc = 0; cc < p_n; ++cc) A[r][cc] = M[r][cc];
      A[r][p_n + r] = 1.0;
    }
    for (int col = 0; col < p_n; ++col) {
      const double piv = A[col][col];
      if (!(std::fabs(piv) > 1e-300)) return -1.0;
      for (int cc = 0; cc < 2 * p_n; ++cc) A[col][cc] /= piv;
      for (int r = 0; r < p_n; ++r)
        if (r != col) {
          const double f = A[r][col];
          for (int cc = 0; cc < 2 * p_n; ++cc) A[r][cc] -= f * A[col][cc];
        }
    }
    for (int r = 0; r < p_n; ++r)
      for (int cc = 0; cc < p_n; ++cc) inv[r][cc] = A[r][p_n + cc];
    double C[3][3] = {};
    for (int r = 0; r < p_n; ++r)
      for (int cc = 0; cc < p_n; ++cc)
        for (int k1 = 0; k1 < p_n; ++k1)
          for (int k2 = 0; k2 < p_n; ++k2) C[r][cc] += inv[r][k1] * S[k1][k2] * inv[k2][cc];
    const double at = s == 0 ? p.u_px : p.v_px;
    const double x = (at - d.origin_px) / d.scale_px;
    const double phi[3] = {1.0, x, x * x};
    double v = 0.0;
    for (int r = 0; r < p_n; ++r)
      for (int cc = 0; cc < p_n; ++cc) v += phi[r] * C[r][cc] * phi[cc];
    strip_var[s] = v;
  }
  const double hs = p.horizontal_slope, gs = p.vertical_slope, det_j = hs * gs - 1.0;
  const double a00 = gs / det_j, a01 = 1.0 / det_j, a10 = 1.0 / det_j, a11 = hs / det_j;
  return (a00 * a00 + a10 * a10) * strip_var[0] + (a01 * a01 + a11 * a11) * strip_var[1];
}

scene_result run_scene(const scene_case& sc, std::uint64_t seed, int repeats) {
  scene_result res;
  res.name = sc.name;
  const stereo::camera_view& cam = sc.setup.rig.left;
  const int w = cam.width_px, h = cam.height_px;
  res.width = w;
  res.height = h;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * h);
  std::vector<std::uint16_t> clean(static_cast<std::size_t>(w) * h);
  if (sim::render_grid_image(sc.setup, sc.scene, sim::grid_camera::left, seed,
                             mutable_image_view<std::uint8_t>{img.data(), w, h, w, 8}) != status::ok) {
    std::fprintf(stderr, "%s: render failed\n", sc.name.c_str());
    return res;
  }
  sim::grid_setup quiet = sc.setup;
  quiet.noise.read_noise_dn = 0.0;
  quiet.noise.dn_per_electron = 0.0;
  if (sim::render_grid_image(quiet, sc.scene, sim::grid_camera::left, seed,
                             mutable_image_view<std::uint16_t>{clean.data(), w, h, w, 16}) != status::ok) {
    std::fprintf(stderr, "%s: noiseless render failed\n", sc.name.c_str());
    return res;
  }
  std::vector<sim::crossing_truth> truth(4096);
  sim::grid_truth_summary summary;
  if (sim::grid_truth(sc.setup, sc.scene, truth.data(), truth.size(), summary) != status::ok) return res;
  truth.resize(static_cast<std::size_t>(summary.stored));
  std::vector<const sim::crossing_truth*> visible;
  for (const auto& t : truth)
    if (t.visible_left()) visible.push_back(&t);
  res.visible = static_cast<int>(visible.size());

  const image_view<std::uint8_t> view(img.data(), w, h, w, 8);
  // FLM candidates.
  grid::flm_config fc;
  fc.strip_width_px = static_cast<std::int32_t>(std::lround(sc.strip_fwhm_px));
  std::vector<std::uint32_t> integral(grid::flm_workspace_words(w, h, fc));
  std::vector<grid::flm_peak> peaks(65536);
  const grid::flm_workspace ws{integral.data(), integral.size(), peaks.data(), static_cast<std::int32_t>(peaks.size())};
  std::vector<grid::crossing_candidate> cands(8192);
  grid::flm_report rep;
  const auto tf = clock_type::now();
  const status fs = grid::find_crossings(view, fc, ws, cands.data(), static_cast<std::int32_t>(cands.size()), rep);
  res.flm_ms = ms_since(tf);
  if (fs == status::invalid_argument) return res;
  cands.resize(static_cast<std::size_t>(rep.candidates));
  res.candidates = rep.candidates;

  // RCM over every candidate, timed.
  grid::rcm_config rc = grid::rcm_config_for(static_cast<float>(sc.strip_fwhm_px / 2.3548),
                                             static_cast<float>(sc.spacing_px));
  const grid::rcm_refiner rcm = grid::rcm_refiner::create(rc).value();
  grid::rcm_config rc_plain = rc;
  rc_plain.texture_compensation = false;
  const grid::rcm_refiner rcm_plain = grid::rcm_refiner::create(rc_plain).value();
  double plain_sq = 0.0;
  int plain_n = 0;
  std::vector<grid::crossing_point> pts(cands.size());
  double best = 1e300;
  // One untimed pass first: the first touch of the frame's pages and the caches.
  if (rcm.refine_all(view, cands.data(), cands.size(), pts.data(), pts.size()) != status::ok) return res;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = clock_type::now();
    if (rcm.refine_all(view, cands.data(), cands.size(), pts.data(), pts.size()) != status::ok) return res;
    best = std::min(best, ms_since(t0));
  }
  res.rcm_ms = best;
  res.us_per_crossing = cands.empty() ? 0.0 : 1000.0 * best / static_cast<double>(cands.size());

#ifdef RIDGELINE_BENCH_HAS_OPENCV
  const cv::Mat cvimg(h, w, CV_8UC1, img.data());
  std::vector<cv::Point2f> corners;
  for (const auto& c : cands) corners.emplace_back(static_cast<float>(c.u_px), static_cast<float>(c.v_px));
  const int half = static_cast<int>(std::lround(2.0 * sc.strip_fwhm_px));
  const auto tc = clock_type::now();
  if (!corners.empty())
    cv::cornerSubPix(cvimg, corners, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 40, 0.001));
  res.cv_ms = ms_since(tc);
  double cv_sq = 0.0;
  int cv_n = 0;
#endif

  double sq = 0.0, clean_sq = 0.0, crb_sq = 0.0, flm_sq = 0.0, pred_sq = 0.0;
  int crb_n = 0;
  const double sigma = sc.strip_fwhm_px / 2.3548;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const sim::crossing_truth* best_t = nullptr;
    double best_d = 8.0;
    for (const auto* t : visible) {
      const double d = std::hypot(t->u_left_px - cands[k].u_px, t->v_left_px - cands[k].v_px);
      if (d < best_d) {
        best_d = d;
        best_t = t;
      }
    }
    if (best_t == nullptr) continue;
    ++res.matched;
    flm_sq += best_d * best_d;
    grid::rcm_detail det;
    const auto r = rcm.refine(view, cands[k], &det);
    if (!r || r.value().outcome != grid::refine_outcome::ok) {
      ++res.failed;
      continue;
    }
    const grid::crossing_point& p = r.value();
    ++res.refined;
    const auto rp = rcm_plain.refine(view, cands[k]);
    if (rp && rp.value().outcome == grid::refine_outcome::ok) {
      const double ep = std::hypot(rp.value().u_px - best_t->u_left_px, rp.value().v_px - best_t->v_left_px);
      plain_sq += ep * ep;
      ++plain_n;
    }
    const double e = std::hypot(p.u_px - best_t->u_left_px, p.v_px - best_t->v_left_px);
    sq += e * e;
    res.max_px = std::max(res.max_px, e);
    if (best_t->clean_left()) {
      clean_sq += e * e;
      ++res.clean;
    }
    pred_sq += p.cov_uu_px2 + p.cov_vv_px2;
    const double cv = crossing_crb_var(det, p, clean, w, h, sc.setup.noise, sigma);
    if (cv > 0.0) {
      crb_sq += cv;
      ++crb_n;
    }
#ifdef RIDGELINE_BENCH_HAS_OPENCV
    const double ec = std::hypot(corners[k].x - best_t->u_left_px, corners[k].y - best_t->v_left_px);
    cv_sq += ec * ec;
    ++cv_n;
#endif
  }
  if (res.refined > 0) {
    res.rms_px = std::sqrt(sq / res.refined);
    res.pred_rms_px = std::sqrt(pred_sq / res.refined);
  }
  if (plain_n > 0) res.plain_rms_px = std::sqrt(plain_sq / plain_n);
  if (res.clean > 0) res.clean_rms_px = std::sqrt(clean_sq / res.clean);
  if (crb_n > 0) res.crb_px = std::sqrt(crb_sq / crb_n);
  if (res.matched > 0) res.flm_rms_px = std::sqrt(flm_sq / res.matched);
#ifdef RIDGELINE_BENCH_HAS_OPENCV
  if (cv_n > 0) res.cv_rms_px = std::sqrt(cv_sq / cv_n);
#endif
  return res;
}

scene_case make_case(const std::string& name, const sim::grid_setup& g, sim::grid_surface surface,
                     sim::ambient_level ambient, double laser_scale, double fwhm_px, double spacing_px) {
  scene_case c;
  c.name = name;
  c.setup = g;
  c.setup.projector.peak_dn *= laser_scale;
  c.scene = sim::make_grid_scene(surface, g.working_distance_mm);
  c.scene.ambient_dn = sim::ambient_dn(ambient);
  c.strip_fwhm_px = fwhm_px;
  c.spacing_px = spacing_px;
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  const bench::options opt = bench::parse_options(argc, argv, "[--quick] [--json FILE] [--section SCENE]");
  if (!opt.ok) return 2;
  using sim::ambient_level;
  using sim::grid_surface;
  std::vector<scene_case> cases;
  if (opt.quick) {
    sim::rng r(1414);
    for (int k = 0; k < 2; ++k) {
      sim::grid_setup g = sim::random_grid_setup(r, 480, 640);
      // The drawn rig's strip width and pitch in pixels at its distance.
      const double f = g.rig.left.camera.fx_px;
      const double fwhm = 2.3548 * g.projector.sigma_rad * f;
      const double pitch = g.projector.pitch_rad * f;
      cases.push_back(make_case(k == 0 ? "random rig, plane" : "random rig, fold", g,
                                k == 0 ? grid_surface::plane : grid_surface::fold_convex,
                                ambient_level::normal, 1.0, fwhm, pitch));
    }
  } else {
    const sim::grid_setup seed = sim::seed_grid_setup();
    const double fs = seed.rig.left.camera.fx_px;
    const double fwhm = 2.3548 * seed.projector.sigma_rad * fs, pitch = seed.projector.pitch_rad * fs;
    cases.push_back(make_case("plane", seed, grid_surface::plane, ambient_level::normal, 1.0, fwhm, pitch));
    cases.push_back(make_case("fold", seed, grid_surface::fold_convex, ambient_level::normal, 1.0, fwhm, pitch));
    cases.push_back(make_case("curved", seed, grid_surface::cylinder, ambient_level::normal, 1.0, fwhm, pitch));
    cases.push_back(make_case("steps", seed, grid_surface::step, ambient_level::normal, 1.0, fwhm, pitch));
    cases.push_back(make_case("dim", seed, grid_surface::plane, ambient_level::dim, 1.0, fwhm, pitch));
    cases.push_back(make_case("no light", seed, grid_surface::plane, ambient_level::none, 1.0, fwhm, pitch));
    cases.push_back(make_case("dim laser", seed, grid_surface::plane, ambient_level::normal, 0.3, fwhm, pitch));
    const sim::grid_setup second = sim::compact_grid_setup();
    const double f2 = second.rig.left.camera.fx_px;
    cases.push_back(make_case("second preset", second, grid_surface::plane, ambient_level::normal, 1.0,
                              2.3548 * second.projector.sigma_rad * f2, second.projector.pitch_rad * f2));
  }

  std::printf("RCM (grid/rcm.hpp) on simulated frames, left camera; errors against the simulator's truth\n");
#ifdef RIDGELINE_BENCH_HAS_OPENCV
  std::printf("cv: OpenCV cornerSubPix on the same FLM candidates (window 2 FWHM half-size)\n");
#else
  std::printf("cv: not built with OpenCV\n");
#endif
  std::printf("%-18s %9s %4s %4s %4s %4s %8s %8s %8s %8s %6s %8s %8s %8s %8s %8s %7s %7s\n", "scene", "size",
              "vis", "cand", "ok", "fail", "rms px", "max px", "clean", "CRB px", "ratio", "cov px", "no tex",
              "FLM px", "cv px", "RCM ms", "us/pt", "FLM ms");
  bench::json_rows json;
  std::uint64_t seed = 77;
  for (const auto& c : cases) {
    if (!opt.runs(c.name.c_str())) {
      ++seed;
      continue;
    }
    const scene_result r = run_scene(c, seed++, opt.quick ? 1 : 15);
    char size[32];
    std::snprintf(size, sizeof size, "%dx%d", r.width, r.height);
    std::printf("%-18s %9s %4d %4d %4d %4d %8.4f %8.4f %8.4f %8.4f %6.2f %8.4f %8.4f %8.3f %8.3f %8.2f %7.2f %7.1f\n",
                r.name.c_str(), size, r.visible, r.candidates, r.refined, r.failed, r.rms_px, r.max_px,
                r.clean_rms_px, r.crb_px, r.crb_px > 0 ? r.rms_px / r.crb_px : 0.0, r.pred_rms_px, r.plain_rms_px,
                r.flm_rms_px, r.cv_rms_px, r.rcm_ms, r.us_per_crossing, r.flm_ms);
    json.begin_row();
    json.add("scene", r.name);
    json.add("width_px", static_cast<long long>(r.width));
    json.add("height_px", static_cast<long long>(r.height));
    json.add("visible", static_cast<long long>(r.visible));
    json.add("candidates", static_cast<long long>(r.candidates));
    json.add("matched", static_cast<long long>(r.matched));
    json.add("refined", static_cast<long long>(r.refined));
    json.add("failed", static_cast<long long>(r.failed));
    json.add("rms_px", r.rms_px);
    json.add("max_px", r.max_px);
    json.add("clean_rms_px", r.clean_rms_px);
    json.add("crb_rms_px", r.crb_px);
    json.add("ratio", r.crb_px > 0 ? r.rms_px / r.crb_px : 0.0);
    json.add("predicted_rms_px", r.pred_rms_px);
    json.add("no_texture_rms_px", r.plain_rms_px);
    json.add("flm_rms_px", r.flm_rms_px);
    json.add("opencv_rms_px", r.cv_rms_px);
    json.add("rcm_ms", r.rcm_ms);
    json.add("us_per_crossing", r.us_per_crossing);
    json.add("flm_ms", r.flm_ms);
    json.add("opencv_ms", r.cv_ms);
  }
  std::printf("vis: visible crossings; cand: FLM candidates; ok/fail: candidates within 8 px of a visible\n"
              "crossing that RCM refined / refused; rms, max: RCM error; clean: RMS without crossings near\n"
              "an edge; CRB: RMS Cramer-Rao bound of the same fits; ratio = rms / CRB; cov: RMS of RCM's own\n"
              "sqrt(trace cov); no tex: RCM's RMS without texture compensation; FLM: the candidates' RMS error; RCM ms: all candidates of the image, best\n"
              "of the repeats, one core; us/pt: per candidate.\n");
  if (!opt.json_path.empty() && !json.write(opt.json_path, "bench_grid_rcm", {{"quick", opt.quick ? "1" : "0"}}))
    return 1;
  return 0;
}
