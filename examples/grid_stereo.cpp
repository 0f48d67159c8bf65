// Laser-grid stereo in one call: a pair of images of a projected grid and a calibrated rig in,
// the 3-D points of the grid's crossings out (stereo/grid_stereo.hpp). Here the pair comes from
// the simulator; on a device the two images come from the cameras and the rig from
// `ridgeline stereo-calibrate` (its JSON file: io/stereo_file.hpp on a host, or compiled in).
//
//   example_grid_stereo        prints one line per point: i j u_left v_left X Y Z
#include <cstdint>
#include <cstdio>
#include <vector>

#include "ridgeline/sim/grid_render.hpp"
#include "ridgeline/sim/grid_scene.hpp"
#include "ridgeline/stereo/grid_stereo.hpp"

namespace {

// The pipeline holds all its storage (about 2 MB for these capacities: images up to 2048 px
// wide, 1024 crossings per image). Static, so that it is neither on the stack nor on the heap.
ridgeline::stereo::grid_stereo_pipeline<ridgeline::stereo::grid_stereo_capacity::seed_device> pipeline;

}  // namespace

int main() {
  using namespace ridgeline;

  // 1. A rig and a pair of images: here a simulated 640 px rig looking at a folded surface.
  sim::rng r(2024u);
  const sim::grid_setup setup = sim::random_grid_setup(r, 640, 640);
  const sim::grid_scene scene = sim::make_grid_scene(sim::grid_surface::fold_convex, setup.working_distance_mm);
  const stereo::stereo_rig& rig = setup.rig;  // what stereo-calibrate gives you
  const std::int32_t w = rig.left.width_px, h = rig.left.height_px;
  std::vector<std::uint8_t> left(static_cast<std::size_t>(w) * h), right(left.size());
  if (sim::render_grid_pair(setup, scene, 1u, mutable_image_view<std::uint8_t>{left.data(), w, h, w, 8},
                            mutable_image_view<std::uint8_t>{right.data(), w, h, w, 8}) != status::ok)
    return 1;

  // 2. The one call. The defaults measure the strip width and the grid spacing in the images.
  const status st = pipeline.run(rig, image_view<std::uint8_t>(left.data(), w, h, w),
                                 image_view<std::uint8_t>(right.data(), w, h, w), stereo::grid_stereo_config{});
  if (st != status::ok && st != status::buffer_full) {  // buffer_full: some crossings dropped, rest valid
    std::printf("pipeline failed: %s\n", to_string(st));
    return 1;
  }

  // 3. The points (left camera frame, mm) and the counts.
  const stereo::grid_stereo_report& rep = pipeline.report();
  std::printf("%d + %d crossings found, %d refined, %d matched, %d points\n", rep.left.candidates,
              rep.right.candidates, rep.left.refined + rep.right.refined, rep.matched, rep.points);
  std::printf("i j u_left_px v_left_px X_mm Y_mm Z_mm\n");
  for (std::size_t k = 0; k < pipeline.point_count(); ++k) {
    const stereo::grid_stereo_point& p = pipeline.point(k);
    if (p.indexed) std::printf("%d %d ", p.i, p.j);
    else std::printf("- - ");  // not connected to the reference crossing: indices unknown
    std::printf("%.2f %.2f %.3f %.3f %.3f\n", p.u_left_px, p.v_left_px, p.x_mm, p.y_mm, p.z_mm);
  }
  return rep.points > 0 ? 0 : 1;
}
