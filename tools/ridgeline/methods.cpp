// ridgeline command-line tool: the extraction methods (see methods.hpp).
#include "methods.hpp"

#include <string>

#include "cli.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/ggcm.hpp"
#include "ridgeline/extract/steger.hpp"

namespace ridgeline::cli {

const char* to_string(method_id m) noexcept {
  switch (m) {
    case method_id::dwmf: return "dwmf";
    case method_id::ggcm: return "ggcm";
    case method_id::steger: return "steger";
  }
  return "unknown";
}

bool parse_method(const std::string& name, method_id& out) noexcept {
  for (method_id m : {method_id::dwmf, method_id::ggcm, method_id::steger})
    if (name == to_string(m)) {
      out = m;
      return true;
    }
  return false;
}

bool parse_policy(const std::string& name, spot_policy& out) noexcept {
  spot_policy p{};
  if (!spot_policy_from_string(name.c_str(), p) || p == spot_policy::all) return false;
  out = p;
  return true;
}

io::outcome parse_k_option(const std::string& text, method_settings& s) {
  if (text == "auto") {
    s.k_auto = true;
    return {};
  }
  std::int64_t v = 0;
  const io::outcome r = parse_int_option(text, "k", 1, 65535, v);
  if (!r.ok()) return io::outcome::failure(r.code, r.error + " (or auto)");
  s.k_auto = false;
  s.gradient_threshold_dn = static_cast<std::int32_t>(v);
  return {};
}

struct frame_runner::state {
  frame_extractor<std::uint8_t, tool_max_line_px> dwmf8;
  frame_extractor<std::uint16_t, tool_max_line_px> dwmf16;
  steger_scratch<static_cast<std::size_t>(tool_max_line_px)> scratch;
  // The last Steger configuration, kept because building one computes its kernels.
  steger_config steger{};
  std::int32_t steger_sigma_q8 = -1;
  std::int32_t steger_curvature_q8 = -1;

  frame_extractor<std::uint8_t, tool_max_line_px>& dwmf(std::uint8_t*) { return dwmf8; }
  frame_extractor<std::uint16_t, tool_max_line_px>& dwmf(std::uint16_t*) { return dwmf16; }
};

frame_runner::frame_runner() : state_(std::make_unique<state>()) {}
frame_runner::~frame_runner() = default;

io::outcome frame_runner::run(const method_settings& s, image_view<std::uint8_t> img,
                                std::vector<stripe_point>& points) {
  return run_impl(s, img, points);
}

io::outcome frame_runner::run(const method_settings& s, image_view<std::uint16_t> img,
                                std::vector<stripe_point>& points) {
  return run_impl(s, img, points);
}

template <typename Pixel>
io::outcome frame_runner::run_impl(const method_settings& s, image_view<Pixel> img,
                                     std::vector<stripe_point>& points) {
  const bool rows = s.axis == stripe_axis::rows;
  const std::int32_t lines = rows ? img.height_px() : img.width_px();
  const std::int32_t length = rows ? img.width_px() : img.height_px();
  if (img.empty()) return io::outcome::failure(status::invalid_argument, "the image is empty");
  if (length > tool_max_line_px)
    return io::outcome::failure(status::bad_format, 
        "frame " + std::to_string(img.width_px()) + " x " + std::to_string(img.height_px()) +
        " is too large: its " + (rows ? "rows" : "columns") + " are " + std::to_string(length) +
        " px long, more than the tool's capacity of " + std::to_string(tool_max_line_px) + " px");
  points.resize(static_cast<std::size_t>(lines));
  const int bits = img.bit_depth();
  const int scale_shift = bits > 8 ? bits - 8 : 0;

  status st = status::ok;
  switch (s.method) {
    case method_id::dwmf: {
      extractor_config cfg = default_config_for_bit_depth(bits);
      if (s.gradient_threshold_dn > 0) cfg.gradient_threshold_dn = s.gradient_threshold_dn;
      cfg.k_mode = s.k_auto ? threshold_mode::automatic : threshold_mode::fixed;
      if (s.mean_filter_width_px > 0) cfg.mean_filter_width_px = s.mean_filter_width_px;
      cfg.policy = s.policy;
      cfg.centre = s.centre;
      cfg.weight = s.weight;
      cfg.axis = s.axis;
      auto& x = state_->dwmf(static_cast<Pixel*>(nullptr));
      if (x.configure(cfg) != status::ok)
        return io::outcome::failure(status::invalid_argument, "the dwmf parameters are out of range for " +
                                      std::to_string(bits) + "-bit data");
      st = x.extract(img, points.data(), points.size());
      break;
    }
    case method_id::ggcm: {
      ggcm_config cfg{};
      cfg.threshold_dn = static_cast<std::uint16_t>(s.ggcm_threshold_dn);
      st = ggcm_frame(img, s.axis, cfg, points.data(), points.size());
      break;
    }
    case method_id::steger: {
      const std::int32_t curvature =
          s.steger_curvature_q8 >= 0 ? s.steger_curvature_q8 : (256 << scale_shift);
      if (curvature != state_->steger_curvature_q8 || s.steger_sigma_q8 != state_->steger_sigma_q8) {
        result<steger_config> c = steger_config::create(s.steger_sigma_q8, curvature);
        if (!c) return io::outcome::failure(status::invalid_argument, "the steger parameters are out of range");
        state_->steger = c.value();
        state_->steger_sigma_q8 = s.steger_sigma_q8;
        state_->steger_curvature_q8 = curvature;
      }
      st = steger_frame(img, s.axis, state_->steger, state_->scratch, points.data(), points.size());
      break;
    }
  }
  if (st != status::ok)
    return io::outcome::failure(st, std::string(to_string(s.method)) + " failed: " + ridgeline::to_string(st));
  return io::outcome::success();
}

}  // namespace ridgeline::cli
