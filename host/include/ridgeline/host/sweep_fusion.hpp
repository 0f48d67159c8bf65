// ridgeline host library: the fusion half of the laser-sweep chain (issue 15 item 5, seed
// section 3.4) once the frames are separated and the laser centres extracted: triangulation of
// every centre with its frame's laser plane (sweep/triangulate.hpp), normals from the restored background (seed section
// 3.2, photometric/normals.hpp), their integration (normal_integration.hpp), the fusion with the
// laser points (depth_fusion.hpp), then the attenuation loop: the fused depth gives every pixel
// its range, the normals are solved again with the Beer-Lambert gains of those ranges
// (photometric/attenuation.hpp), integrated and fused again, a fixed number of times.
#ifndef RIDGELINE_HOST_SWEEP_FUSION_HPP
#define RIDGELINE_HOST_SWEEP_FUSION_HPP

#include <cstdint>
#include <memory>
#include <vector>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/core/rgb_view.hpp"
#include "ridgeline/host/depth_fusion.hpp"
#include "ridgeline/host/normal_integration.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/photometric/lights.hpp"
#include "ridgeline/photometric/normals.hpp"
#include "ridgeline/sweep/types.hpp"

namespace ridgeline::host {

/// One extracted laser centre: frame n, image row, sub-pixel column (the CSV `frame,row,x` of
/// `ridgeline separate`).
struct laser_centre {
  std::int32_t frame = 0;
  std::int32_t row = 0;
  float x_px = 0.0f;
};

struct sweep_fusion_config {
  poisson_options poisson{};
  fusion_options fusion{};
  photometric::normal_config normals{};
  /// Passes of the attenuation loop after the first (which uses the working-distance plane's
  /// ranges): each re-solves the normals with the ranges of the last fused depth.
  int attenuation_iterations = 1;
};

/// Milliseconds of processor time per stage of one run (single-threaded: one core), summed over
/// the attenuation passes.
struct sweep_fusion_timing {
  double triangulate_ms = 0.0;
  double normals_ms = 0.0;
  double integrate_ms = 0.0;
  double fuse_ms = 0.0;
  double total_ms = 0.0;
};

struct sweep_fusion_result {
  std::int32_t width_px = 0, height_px = 0;
  std::vector<float> depth_mm;                 ///< fused camera Z, NaN unknown
  std::vector<float> photometric_depth_mm;     ///< the last pass's photometric_only map
  std::vector<float> laser_depth_mm;           ///< laser_only map
  std::vector<laser_depth_point> points;       ///< triangulated centres
  std::vector<float> normals_xyz;              ///< the last pass's normals (3 per pixel, NaN masked)
  std::int32_t centres_without_plane = 0;      ///< centres whose frame has no plane
  std::int32_t centres_not_triangulated = 0;   ///< ray parallel to or behind the plane
  std::int32_t normal_pixels = 0;              ///< pixels with a normal (last pass)
  fusion_report report{};
  sweep_fusion_timing timing{};
  /// The change of the fused depth each attenuation pass made (RMS over the pixels known in
  /// both, mm): one entry per pass after the first.
  std::vector<double> pass_change_mm;
  std::vector<int> cg_iterations;              ///< the integration's CG steps per pass
};

/// The chain for one camera and lights file at one image size and bit depth: the ray table, the
/// FFTW plans and the photometric set-up made once, reused by every run.
class sweep_fusion {
 public:
  /// Fails (invalid_argument, with a sentence) for a bad size, camera or lights file (the
  /// photometric set-up's outcomes: non-unit directions, coplanar lights, ...).
  static io::outcome create(const calib::camera_intrinsics& camera, const photometric::light_set& lights,
                            std::int32_t width_px, std::int32_t height_px, int bit_depth,
                            const sweep_fusion_config& config, std::unique_ptr<sweep_fusion>& out);

  /// Runs the chain on the background image (rgb_view of the set-up's size and bit depth) and
  /// the laser centres with their frames' planes. Fails (invalid_argument) for an image of
  /// another size or bit depth, or no usable laser point.
  io::outcome run(const rgb_view<std::uint8_t>& background, const std::vector<laser_centre>& centres,
                  const std::vector<sweep::frame_plane>& planes, sweep_fusion_result& out);
  io::outcome run(const rgb_view<std::uint16_t>& background, const std::vector<laser_centre>& centres,
                  const std::vector<sweep::frame_plane>& planes, sweep_fusion_result& out);

  const pixel_rays& rays() const noexcept { return rays_; }
  const sweep_fusion_config& config() const noexcept { return config_; }

  ~sweep_fusion();

 private:
  sweep_fusion(std::int32_t w, std::int32_t h);
  template <typename Pixel>
  io::outcome run_impl(const rgb_view<Pixel>& background, const std::vector<laser_centre>& centres,
                       const std::vector<sweep::frame_plane>& planes, sweep_fusion_result& out);

  calib::camera_intrinsics camera_{};
  photometric::light_set lights_{};
  sweep_fusion_config config_{};
  int bit_depth_ = 8;
  pixel_rays rays_;
  std::vector<float> ray_norm_;
  poisson_dct_solver solver_;
  photometric::normal_setup setup_{};
};

}  // namespace ridgeline::host

#endif  // RIDGELINE_HOST_SWEEP_FUSION_HPP
