// ridgeline host library: integration of a whole image of surface normals to depth (issue 15
// item 5, seed section 3.4), on the host: it allocates and uses FFTW.
//
// The unknown is the log depth ln Z of each pixel. For the surface point X = Z r of the pixel's
// ray r = (x, y, 1) (x, y: the normalised undistorted coordinates of pixel (u, v)), the tangent
// dX/du = Z_u r + Z r_u is perpendicular to the normal n, so
//   d ln Z / du = -(n . r_u) / (n . r),   d ln Z / dv = -(n . r_v) / (n . r)
// with r_u = (dx/du, dy/du, 0); without distortion r_u = (1/fx, 0, 0) and this is
// -n_x / (fx (n . r)) (perspective, so it holds for any focal length and principal point; the
// orthographic p = -n_x / n_z is the limit of a far camera). The gradient field is integrated by
// least squares on the pixel grid with Neumann boundaries (Frankot-Chellappa in its DCT form:
// the grid Laplacian with free ends is diagonal in the DCT-II basis, FFTW's REDFT10 and REDFT01).
#ifndef RIDGELINE_HOST_NORMAL_INTEGRATION_HPP
#define RIDGELINE_HOST_NORMAL_INTEGRATION_HPP

#include <cstdint>
#include <vector>

#include "ridgeline/calib/types.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::host {

/// The ray of every pixel of a calibrated camera: normalised undistorted (x, y) of pixel centre
/// (u, v) (pixel centres at integers, row by row from the top) and its derivatives by u and v
/// (the inverse of the distortion's Jacobian, scaled by 1/fx and 1/fy).
struct pixel_rays {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::vector<double> x, y;            ///< width * height each
  std::vector<double> x_u, x_v, y_u, y_v;
  std::vector<std::uint8_t> valid;     ///< 0 where the undistortion did not converge
};

/// Fills `out` for `camera` and an image of width_px x height_px (1..32767 each). Fails
/// (invalid_argument) for a bad size or a zero focal length; pixels beyond the distortion's fold
/// are marked invalid, not an error.
io::outcome make_pixel_rays(const calib::camera_intrinsics& camera, std::int32_t width_px,
                            std::int32_t height_px, pixel_rays& out);

/// The log-depth gradient field of an image: d ln Z / du and d ln Z / dv per pixel (1/px), and
/// whether it is known.
struct log_depth_gradients {
  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::vector<double> d_du, d_dv;
  std::vector<std::uint8_t> known;
  /// Optional region labels (width * height; empty: none): a pixel pair whose ends lie in
  /// different regions is treated as a pair with an unknown end (a cut: host/depth_fusion.hpp's
  /// label_regions), so each region integrates on its own.
  std::vector<std::int32_t> region;
};

/// The smallest |n . r| / |r| (cosine between the normal and the ray) a normal may have: closer
/// to grazing the gradient is too steep to trust (cos 80 degrees).
inline constexpr double min_normal_ray_cosine = 0.17;

/// Gradients from unit normals `normals_xyz` (3 floats per pixel, row by row, camera frame,
/// pointing towards the camera: n . r < 0; NaN where unknown), by the formula above. A pixel is
/// unknown when its normal is NaN, its ray invalid, or the normal within min_normal_ray_cosine of
/// grazing or facing away. `normals_xyz` must hold 3 * width * height values.
void gradients_from_normals(const pixel_rays& rays, const float* normals_xyz, log_depth_gradients& out);

/// How poisson_dct_solver::solve treats unknown pixels.
struct poisson_options {
  /// The weight of a pixel pair with an unknown end (gradient 0 there) against 1 for the known
  /// pairs. 1 is plain Frankot-Chellappa (one DCT solve; holes pull the known surface towards
  /// flat); a small weight lets each known region keep its own shape and fills holes smoothly
  /// (harmonic), solved by conjugate gradients preconditioned by the DCT solve.
  double hole_weight = 1e-3;
  int max_iterations = 10;          ///< conjugate-gradient steps at most (bench_fusion: 10 already
                                    ///< gives the fused RMS of 40; the laser corrects the rest)
  double tolerance = 1e-7;          ///< stop when |residual| <= tolerance |right-hand side|
  /// Start the conjugate gradients from the log depth passed in (when it has the image's size:
  /// the previous pass of the attenuation loop) instead of the plain DCT solution.
  bool warm_start = false;
};

/// What a solve did.
struct poisson_report {
  int iterations = 0;               ///< conjugate-gradient steps (0: direct, no hole)
  double relative_residual = 0.0;   ///< |b - A z| / |b| at the end
};

/// A Poisson solver for one image size: FFTW plans and buffers made once and reused for every
/// solve (FFTW_ESTIMATE: quick to create; measure_plans: FFTW_MEASURE, slower to create, faster
/// transforms). Not copyable; one thread at a time.
class poisson_dct_solver {
 public:
  poisson_dct_solver(std::int32_t width_px, std::int32_t height_px, bool measure_plans = false);
  ~poisson_dct_solver();
  poisson_dct_solver(const poisson_dct_solver&) = delete;
  poisson_dct_solver& operator=(const poisson_dct_solver&) = delete;

  std::int32_t width_px() const noexcept { return width_; }
  std::int32_t height_px() const noexcept { return height_; }

  /// The weighted least-squares log depth of `g` (same size as the solver): ln Z minimising the
  /// sum over all horizontal and vertical pixel pairs of weight * (difference - mean of the two
  /// gradients)^2 (weight 1 and gradient 0 for pairs with an unknown end: see
  /// poisson_options), up to an additive constant (the result has mean 0 over the image).
  /// invalid_argument when the sizes differ.
  io::outcome solve(const log_depth_gradients& g, std::vector<double>& log_depth,
                    const poisson_options& options = poisson_options{}, poisson_report* report = nullptr);

  /// The plain DCT solve of the Neumann Poisson equation L z = b in place (b: width * height
  /// values, its mean is removed first; z has mean 0).
  void solve_laplacian(double* b_in_z_out);

 private:
  std::int32_t width_ = 0, height_ = 0;
  double* buffer_ = nullptr;
  double* spectrum_ = nullptr;
  void* forward_ = nullptr;
  void* inverse_ = nullptr;
  std::vector<double> eigen_x_, eigen_y_;
  std::vector<double> r_, z_, p_, ap_;
};

/// Depth from normals in one call: rays' gradients, then solve; `log_depth` as solve's.
io::outcome integrate_normals(const pixel_rays& rays, const float* normals_xyz, poisson_dct_solver& solver,
                              std::vector<double>& log_depth, const poisson_options& options = poisson_options{},
                              log_depth_gradients* gradients_out = nullptr, poisson_report* report = nullptr);

}  // namespace ridgeline::host

#endif  // RIDGELINE_HOST_NORMAL_INTEGRATION_HPP
