// ridgeline command-line tool: the three extraction methods behind one call, for whole frames
// of either pixel width.
#ifndef RIDGELINE_TOOLS_METHODS_HPP
#define RIDGELINE_TOOLS_METHODS_HPP

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/extract/axis.hpp"
#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/stripe_point.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::cli {

/// The longest image line the tool extracts, in px: the capacity of the dwmf column buffer and
/// of the steger scratch rows, applied to all methods alike.
inline constexpr std::int32_t tool_max_line_px = 8192;

enum class method_id : std::uint8_t { dwmf, ggcm, steger };

const char* to_string(method_id m) noexcept;
/// Parses "dwmf", "ggcm" or "steger".
bool parse_method(const std::string& name, method_id& out) noexcept;
/// Parses "best", "strongest", "first", "last", "nearest" or "leading-edge" (not "all": one
/// point per line). leading-edge looks for extractor_config::leading_end (low_x unless the
/// caller sets it; `scan` takes it from the calibration).
bool parse_policy(const std::string& name, spot_policy& out) noexcept;

struct method_settings;
/// Parses the value of --k: "auto" (k_auto) or a fixed K of 1..65535 DN; success, or
/// invalid_argument with the usage error.
io::outcome parse_k_option(const std::string& text, method_settings& s);

/// What to run, with the parameters the command line may change. Grey levels that default to
/// "scaled" follow the frame's bit depth: the 8-bit value times 2^(bits - 8).
struct method_settings {
  method_id method = method_id::dwmf;
  stripe_axis axis = stripe_axis::rows;
  // dwmf (default_config_for_bit_depth, then these)
  /// K from each frame's noise and contrast (threshold_mode::automatic; the tools' default), or
  /// the fixed gradient_threshold_dn.
  bool k_auto = true;
  std::int32_t gradient_threshold_dn = -1;  ///< fixed K in DN; -1: the scaled default (12 at 8 bits)
  std::int32_t mean_filter_width_px = -1;   ///< -1: the default
  spot_policy policy = spot_policy::best;
  centre_estimator centre = centre_estimator::cog;  ///< how each candidate region is centred
  centroid_weight weight = centroid_weight::density;  ///< the pixel weights (--weight)
  // ggcm
  std::int32_t ggcm_threshold_dn = 0;  ///< T in DN
  // steger
  std::int32_t steger_sigma_q8 = 512;       ///< 1/256 px
  std::int32_t steger_curvature_q8 = -1;    ///< 1/256 DN/px^2; -1: 256 scaled
};

/// Runs a method over whole frames. Holds the extractor state and scratch memory (about
/// 200 KiB, allocated once); reuse one runner for a sequence.
class frame_runner {
 public:
  frame_runner();
  ~frame_runner();
  frame_runner(const frame_runner&) = delete;
  frame_runner& operator=(const frame_runner&) = delete;

  /// One point per line of img into points (resized to the number of lines: rows, or columns
  /// with axis cols). Fails, with a message, when a line is longer than tool_max_line_px, the
  /// image is empty, or a parameter is out of range for this frame's bit depth.
  io::outcome run(const method_settings& s, image_view<std::uint8_t> img,
                    std::vector<stripe_point>& points);
  io::outcome run(const method_settings& s, image_view<std::uint16_t> img,
                    std::vector<stripe_point>& points);

 private:
  struct state;
  template <typename Pixel>
  io::outcome run_impl(const method_settings& s, image_view<Pixel> img,
                         std::vector<stripe_point>& points);
  std::unique_ptr<state> state_;
};

}  // namespace ridgeline::cli

#endif  // RIDGELINE_TOOLS_METHODS_HPP
