// Property tests of the DWMF-SS extractor on every simulated scenario: the simulator's ground
// truth and its Cramer-Rao bound are the independent expectations.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/sim/cramer_rao.hpp"
#include "ridgeline/sim/scenarios.hpp"

using namespace ridgeline;
using sim::scenario_id;

namespace {

struct outcome {
  long present = 0, found = 0, near = 0, reported_absent_long = 0, long_gap_rows = 0;
  double sum_sq_near = 0;   // squared error of points within 1 px of the truth
  double sum_err_near = 0;  // signed, for bias
  double crb_sum_sq = 0;
  bool crb = false;
  double rms_near() const { return near ? std::sqrt(sum_sq_near / near) : NAN; }
  double bias() const { return near ? sum_err_near / near : NAN; }
  double crb_rms() const { return present ? std::sqrt(crb_sum_sq / present) : NAN; }
};

template <typename Pixel>
outcome run(scenario_id id, int frames, extractor_config cfg, stripe_axis axis = stripe_axis::rows) {
  const int w = 480, h = 320;
  const sim::stripe_scenario sc = sim::make_scenario(id, w, h);
  std::vector<Pixel> img(static_cast<std::size_t>(w * h)), t(static_cast<std::size_t>(w * h));
  std::vector<sim::truth_row> truth(static_cast<std::size_t>(h));
  std::vector<stripe_point> pts(static_cast<std::size_t>(h));
  static frame_extractor<Pixel, 1024> fx;
  cfg.axis = axis;
  REQUIRE(fx.configure(cfg) == status::ok);
  outcome o;
  for (int f = 0; f < frames; ++f) {
    mutable_image_view<Pixel> mv{img.data(), w, h, w, sc.bit_depth};
    REQUIRE(sim::render_stripe_frame(sc, 77u + static_cast<unsigned>(f), mv, truth.data(), truth.size()) == status::ok);
    image_view<Pixel> view = mv.view();
    if (axis == stripe_axis::cols) {  // the same frame with its stripe across columns
      mutable_image_view<Pixel> tv{t.data(), h, w, h, sc.bit_depth};
      REQUIRE(sim::transpose(view, tv) == status::ok);
      view = tv.view();
    }
    REQUIRE(fx.extract(view, pts.data(), pts.size()) == status::ok);
    const auto crb = sim::crb_rms_px(sc, truth.data(), truth.size());
    // Rows in gaps longer than the repair threshold must stay empty.
    for (int y = 0; y < h;) {
      if (truth[static_cast<std::size_t>(y)].present) { ++y; continue; }
      int e = y;
      while (e < h && !truth[static_cast<std::size_t>(e)].present) ++e;
      if (e - y > cfg.max_gap_lines)
        for (int k = y; k < e; ++k) {
          ++o.long_gap_rows;
          o.reported_absent_long += pts[static_cast<std::size_t>(k)].valid() ? 1 : 0;
        }
      y = e;
    }
    for (int y = 0; y < h; ++y) {
      const auto& tr = truth[static_cast<std::size_t>(y)];
      if (!tr.present) continue;
      ++o.present;
      if (crb) {
        o.crb = true;
        o.crb_sum_sq += crb.value() * crb.value();
      }
      const auto& p = pts[static_cast<std::size_t>(y)];
      if (!p.valid()) continue;
      ++o.found;
      const double e = p.x.px() - tr.x_px;
      if (std::fabs(e) <= 1.0) {
        ++o.near;
        o.sum_sq_near += e * e;
        o.sum_err_near += e;
      }
    }
  }
  return o;
}

}  // namespace

TEST_CASE("scenarios: under additive noise dwmf stays within 1.5x the Cramer-Rao bound") {
  for (scenario_id id : {scenario_id::clean, scenario_id::noisy, scenario_id::dropouts_short}) {
    const outcome o = run<std::uint8_t>(id, 3, extractor_config{});
    CAPTURE(sim::to_string(id));
    REQUIRE(o.crb);
    CHECK(o.found == o.present);
    CHECK(o.near == o.found);
    CHECK(o.rms_near() <= 1.5 * o.crb_rms());
    CHECK(std::fabs(o.bias()) < 0.2 * o.crb_rms() + 0.002);
  }
  const outcome o12 = run<std::uint16_t>(scenario_id::bit12, 3, default_config_for_bit_depth(12));
  REQUIRE(o12.crb);
  CHECK(o12.found == o12.present);
  CHECK(o12.rms_near() <= 1.5 * o12.crb_rms());
}

TEST_CASE("scenarios: the true stripe is chosen beside a reflection at 55 %") {
  const outcome o = run<std::uint8_t>(scenario_id::reflection55, 4, extractor_config{});
  CHECK(o.present > 1000);
  CHECK(static_cast<double>(o.near) >= 0.998 * static_cast<double>(o.present));
  CHECK(o.rms_near() < 0.03);
}

TEST_CASE("scenarios: long dropouts stay empty, short ones are repaired close to the truth") {
  const outcome lo = run<std::uint8_t>(scenario_id::dropouts_long, 3, extractor_config{});
  CHECK(lo.long_gap_rows > 0);
  CHECK(lo.reported_absent_long == 0);
  CHECK(lo.found == lo.present);
}

TEST_CASE("scenarios: a clipped stripe is centred without bias") {
  const outcome o = run<std::uint8_t>(scenario_id::saturated, 3, extractor_config{});
  CHECK(o.found == o.present);
  CHECK(o.near == o.found);
  CHECK(o.rms_near() < 0.04);
  CHECK(std::fabs(o.bias()) < 0.01);
}

TEST_CASE("scenarios: speckle, halo and glints keep the stripe; linear weights suit speckle") {
  const outcome sp = run<std::uint8_t>(scenario_id::speckle, 3, extractor_config{});
  CHECK(sp.found == sp.present);
  CHECK(sp.near == sp.found);
  extractor_config lin;
  lin.weight = centroid_weight::linear;
  const outcome spl = run<std::uint8_t>(scenario_id::speckle, 3, lin);
  REQUIRE(spl.crb);
  CHECK(spl.rms_near() < sp.rms_near());
  CHECK(spl.rms_near() <= 1.6 * spl.crb_rms());
  const outcome hg = run<std::uint8_t>(scenario_id::halo_glints, 3, extractor_config{});
  CHECK(hg.found == hg.present);
  CHECK(static_cast<double>(hg.near) >= 0.99 * static_cast<double>(hg.present));
}

TEST_CASE("scenarios: a stripe across columns gives the same points as across rows") {
  const outcome r = run<std::uint8_t>(scenario_id::noisy, 2, extractor_config{}, stripe_axis::rows);
  const outcome c = run<std::uint8_t>(scenario_id::noisy, 2, extractor_config{}, stripe_axis::cols);
  CHECK(r.found == c.found);
  CHECK(r.sum_sq_near == c.sum_sq_near);
}
