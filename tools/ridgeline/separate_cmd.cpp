// ridgeline separate: laser separation of a sweep's colour frames (docs/sweep.md "Laser
// separation"): laser_<n>.pgm and background_<n>.ppm per frame, and the laser centre of every
// frame and image row (or column) as CSV on stdout, in the style of `ridgeline extract`.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "cli.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/frame_folder.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/ppm.hpp"
#include "ridgeline/sweep/laser_off.hpp"
#include "ridgeline/sweep/separation.hpp"
#include "ridgeline/sweep/spectral_unmix.hpp"

namespace ridgeline::cli {

namespace {

namespace fs = std::filesystem;
constexpr const char* command = "separate";

constexpr const char* separate_usage =
    "usage: ridgeline separate --frames DIR --out OUTDIR [--axis rows|cols] [options]\n"
    "\n"
    "Separates the laser line from a sweep of a static scene: DIR holds frame_<n>.ppm (8 or\n"
    "16 bit, all of one size and depth; taken in the order of n). Writes OUTDIR/laser_<n>.pgm\n"
    "(the laser-only grey image) and OUTDIR/background_<n>.ppm (the restored scene), and prints\n"
    "CSV frame,row,x: the laser centre of every frame and image row (with --axis cols: column,\n"
    "and x is the row position), x empty where there is none.\n"
    "\n"
    "options:\n"
    "  --mode M          keyframe (default: seed section 3.3, a ring of frames), laser-off\n"
    "                    (alternating exposures, see --off), or unmix (spectral unmixing)\n"
    "  --ring K          keyframe: frames in the ring, 3..32 (default 8; latency K/2)\n"
    "  --threshold T     keyframe: the distortion threshold, 'auto' (default: from the noise),\n"
    "                    one DN value for all channels, or R,G,B\n"
    "  --noise-factor F  keyframe, auto threshold: times the 90th percentile of the difference\n"
    "                    to the reference (default 2.5)\n"
    "  --margin PX       keyframe: widening of each distorted run, 0..255 px (default 3)\n"
    "  --search S        keyframe: symmetric (default, the seed's pairs) or independent\n"
    "  --reference R     keyframe: minimum (default, per-pixel minimum of the frames so far) or\n"
    "                    absolute\n"
    "  --laser R,G,B     the laser's colour (default 1,1,1): the channel weights of the laser\n"
    "                    image, the channels tested (those above 0), the unmixing's laser\n"
    "  --off even|odd    laser-off: which frame numbers n are the laser-off exposures (default\n"
    "                    even); only the laser-on frames are written and printed\n"
    "  --scene R,G,B     unmix: a scene light colour to cancel (give it up to twice)\n"
    "  --normalise on|off  divide the laser image by the restored background (default on: the\n"
    "                    surface's albedo cancels)\n"
    "  --backscatter R,G,B  the constant part of the background per channel, DN (the lights\n"
    "                    file's backscatter_dn; default 0,0,0): left out of the normalisation and\n"
    "                    subtracted before unmixing\n"
    "  --k DN            the extractor's gradient threshold (default 4 DN, scaled to the depth)\n"
    "\n"
    "exit status: 0 success, 1 bad input (no frames, unreadable or corrupt file, frames of\n"
    "different sizes or bit depths, an ill-conditioned unmixing) or an output error, 2 usage\n"
    "error.\n";

struct settings {
  std::string frames_dir, out_dir;
  stripe_axis axis = stripe_axis::rows;
  enum class mode_t { keyframe, laser_off, unmix } mode = mode_t::keyframe;
  sweep::keyframe_config key{};
  double laser[3] = {1.0, 1.0, 1.0};
  bool off_even = true;
  sweep::unmix_setup unmix{};
  std::int32_t k_dn = 0;  // 0: the default for the depth
};

bool parse_triple(const std::string& s, double lo, double hi, double out[3]) {
  const char* p = s.c_str();
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p || errno != 0 || !(v >= lo && v <= hi)) return false;
    out[i] = v;
    p = end;
    if (i < 2) {
      if (*p != ',') return false;
      ++p;
    }
  }
  return *p == '\0';
}

std::string settings_from(const parsed_args& a, settings& s) {
  const std::string* f = a.last("frames");
  const std::string* o = a.last("out");
  if (f == nullptr) return "--frames DIR is required";
  if (o == nullptr) return "--out OUTDIR is required";
  s.frames_dir = *f;
  s.out_dir = *o;
  if (const std::string* ax = a.last("axis")) {
    if (*ax == "rows") s.axis = stripe_axis::rows;
    else if (*ax == "cols") s.axis = stripe_axis::cols;
    else return "unknown axis '" + *ax + "' (rows or cols)";
  }
  if (const std::string* m = a.last("mode")) {
    if (*m == "keyframe") s.mode = settings::mode_t::keyframe;
    else if (*m == "laser-off") s.mode = settings::mode_t::laser_off;
    else if (*m == "unmix") s.mode = settings::mode_t::unmix;
    else return "unknown mode '" + *m + "' (keyframe, laser-off or unmix)";
  }
  std::int64_t v = 0;
  s.key.ring_frames = 8;
  if (const std::string* r = a.last("ring")) {
    if (const io::outcome e = parse_int_option(*r, "ring", 3, 32, v); !e.ok()) return e.error;
    s.key.ring_frames = static_cast<int>(v);
  }
  sweep::separation_thresholds& t = s.key.thresholds;
  if (const std::string* th = a.last("threshold")) {
    double tr[3];
    if (*th == "auto") {
      t.source = sweep::threshold_source::automatic;
    } else if (parse_triple(*th, 1, 65535, tr)) {
      t.source = sweep::threshold_source::fixed;
      for (int c = 0; c < 3; ++c) t.fixed_dn[c] = static_cast<std::int32_t>(tr[c]);
    } else {
      if (const io::outcome e = parse_int_option(*th, "threshold", 1, 65535, v); !e.ok())
        return "--threshold: expected 'auto', a DN value in 1..65535 or R,G,B, got '" + *th + "'";
      t.source = sweep::threshold_source::fixed;
      for (int c = 0; c < 3; ++c) t.fixed_dn[c] = static_cast<std::int32_t>(v);
    }
  }
  if (const std::string* nf = a.last("noise-factor")) {
    double d = 0;
    if (const io::outcome e = parse_double_option(*nf, "noise-factor", 0.01, 100.0, d); !e.ok()) return e.error;
    t.noise_factor_permille = static_cast<std::int32_t>(d * 1000.0 + 0.5);
  }
  if (const std::string* m = a.last("margin")) {
    if (const io::outcome e = parse_int_option(*m, "margin", 0, 255, v); !e.ok()) return e.error;
    t.margin_px = static_cast<std::int32_t>(v);
  }
  if (const std::string* se = a.last("search")) {
    if (*se == "symmetric") s.key.search = sweep::pair_search::symmetric;
    else if (*se == "independent") s.key.search = sweep::pair_search::independent;
    else return "unknown search '" + *se + "' (symmetric or independent)";
  }
  if (const std::string* re = a.last("reference")) {
    if (*re == "minimum") t.reference = sweep::distortion_reference::running_minimum;
    else if (*re == "absolute") t.reference = sweep::distortion_reference::absolute;
    else return "unknown reference '" + *re + "' (minimum or absolute)";
  }
  if (const std::string* l = a.last("laser"))
    if (!parse_triple(*l, 0.0, 1e6, s.laser) || !(s.laser[0] + s.laser[1] + s.laser[2] > 0.0))
      return "--laser: expected R,G,B (non-negative, not all 0), got '" + *l + "'";
  if (sweep::weights_for_colour(s.laser[0], s.laser[1], s.laser[2], s.key.weights) != status::ok)
    return "--laser: bad colour";
  t.laser_channels = static_cast<std::uint8_t>((s.laser[0] > 0 ? 1 : 0) | (s.laser[1] > 0 ? 2 : 0) | (s.laser[2] > 0 ? 4 : 0));
  if (const std::string* off = a.last("off")) {
    if (*off == "even") s.off_even = true;
    else if (*off == "odd") s.off_even = false;
    else return "--off: expected even or odd, got '" + *off + "'";
  }
  const std::vector<std::string> scenes = a.all("scene");
  if (scenes.size() > 2) return "--scene: at most two scene colours";
  s.unmix.scene_count = static_cast<int>(scenes.size());
  for (std::size_t i = 0; i < scenes.size(); ++i)
    if (!parse_triple(scenes[i], 0.0, 1e6, s.unmix.scene[i]))
      return "--scene: expected R,G,B (non-negative), got '" + scenes[i] + "'";
  for (int c = 0; c < 3; ++c) s.unmix.laser[c] = s.laser[c];
  if (const std::string* nm = a.last("normalise")) {
    if (*nm == "on") s.key.normalisation.enabled = true;
    else if (*nm == "off") s.key.normalisation.enabled = false;
    else return "--normalise: expected on or off, got '" + *nm + "'";
  }
  s.unmix.normalise = s.key.normalisation.enabled;
  if (const std::string* bs = a.last("backscatter")) {
    double b[3];
    if (!parse_triple(*bs, 0.0, 65535.0, b)) return "--backscatter: expected R,G,B in 0..65535 DN, got '" + *bs + "'";
    for (int c = 0; c < 3; ++c) {
      s.key.normalisation.offset_dn[c] = static_cast<std::int32_t>(b[c] + 0.5);
      s.unmix.offset_dn[c] = s.key.normalisation.offset_dn[c];
    }
  }
  if (const std::string* k = a.last("k")) {
    if (const io::outcome e = parse_int_option(*k, "k", 1, 65535, v); !e.ok()) return e.error;
    s.k_dn = static_cast<std::int32_t>(v);
  }
  return {};
}

// The run over one sample type.
template <typename Pixel>
class runner {
 public:
  runner(const settings& s, std::int32_t w, std::int32_t h, int bits) : s_(s), w_(w), h_(h), bits_(bits) {}

  // Sets up; "" or the error (reported against the first frame).
  std::string start() {
    extractor_config ec = sweep::separated_extractor_config(s_.axis, bits_);
    if (s_.k_dn > 0) ec.gradient_threshold_dn = s_.k_dn;
    ex_ = std::make_unique<extractor_t>();
    if (ex_->configure(ec) != status::ok) return "bad extractor settings";
    points_.resize(static_cast<std::size_t>(s_.axis == stripe_axis::rows ? h_ : w_));
    if (s_.mode == settings::mode_t::keyframe) {
      const sweep::separation_sizes z = key_t::sizes_for(w_, h_, s_.key.ring_frames);
      frames_.resize(z.frames);
      reference_.resize(z.reference);
      spans_.resize(z.spans);
      counts_.resize(z.span_counts);
      background_.resize(z.background);
      laser_.resize(z.laser);
      rows_.resize(z.rows);
      key_ = std::make_unique<key_t>();
      const sweep::separation_buffers<Pixel> b{frames_.data(), frames_.size(), reference_.data(), reference_.size(),
                                               spans_.data(), spans_.size(), counts_.data(), counts_.size(),
                                               background_.data(), background_.size(), laser_.data(), laser_.size(),
                                               rows_.data(), rows_.size()};
      const status st = key_->configure(s_.key, w_, h_, bits_, b);
      if (st == status::too_large) return "frames wider than 8192 px are not supported by separate";
      if (st != status::ok) return std::string("cannot set up the separation: ") + to_string(st);
    } else if (s_.mode == settings::mode_t::laser_off) {
      const std::size_t n = 3 * static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_);
      frames_.resize(3 * n);
      background_.resize(n);
      laser_.resize(n / 3);
      off_ = std::make_unique<sweep::laser_off_separator<Pixel>>();
      if (off_->configure(s_.key.weights, w_, h_, bits_,
                          {frames_.data(), frames_.size(), background_.data(), background_.size(), laser_.data(),
                           laser_.size()},
                          s_.key.normalisation) != status::ok)
        return "cannot set up the laser-off separation";
    } else {
      const status st = unmix_.configure(s_.unmix);
      if (st == status::numeric_failure)
        return "the unmixing set-up is ill-conditioned: the laser colour is (nearly) a combination of the scene "
               "colours, or the two scene colours are (nearly) parallel";
      if (st != status::ok) return "bad unmixing colours";
      background_.resize(3 * static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_));
      laser_.resize(static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_));
    }
    return {};
  }

  // Takes frame number n; "" or the error.
  std::string push(std::int64_t n, rgb_view<Pixel> v) {
    numbers_.push_back(n);
    auto sink = [this](const sweep::separated_frame<Pixel>& f) { deliver(f); };
    status st = status::ok;
    if (s_.mode == settings::mode_t::keyframe) {
      st = key_->push(v, sink);
    } else if (s_.mode == settings::mode_t::laser_off) {
      const bool off = (n % 2 == 0) == s_.off_even;
      st = off_->push(v, !off, sink);
    } else {
      mutable_image_view<Pixel> lo{laser_.data(), w_, h_, w_, bits_};
      mutable_rgb_view<Pixel> bo{background_.data(), w_, h_, 3 * w_, bits_};
      st = unmix_.separate(v, lo, bo);
      if (st == status::ok) {
        sweep::separated_frame<Pixel> f;
        f.frame = static_cast<std::int32_t>(numbers_.size() - 1);
        f.laser = lo.view();
        f.background = bo.view();
        deliver(f);
      }
    }
    if (st != status::ok) return std::string("separation failed: ") + to_string(st);
    return error_;
  }

  std::string finish() {
    auto sink = [this](const sweep::separated_frame<Pixel>& f) { deliver(f); };
    if (key_) (void)key_->flush(sink);
    if (off_) (void)off_->flush(sink);
    return error_;
  }
  const std::string& error_file() const { return error_file_; }

 private:
  using key_t = sweep::keyframe_separator<Pixel, 32, 8192, 8>;
  using extractor_t = frame_extractor<Pixel, 8192>;

  void deliver(const sweep::separated_frame<Pixel>& f) {
    if (!error_.empty()) return;
    const std::int64_t n = numbers_[static_cast<std::size_t>(f.frame)];
    const std::string laser_path = (fs::path(s_.out_dir) / ("laser_" + std::to_string(n) + ".pgm")).string();
    const std::string bg_path = (fs::path(s_.out_dir) / ("background_" + std::to_string(n) + ".ppm")).string();
    io::outcome o = io::write_pgm_file(laser_path, f.laser, (1u << bits_) - 1u);
    if (!o.ok()) {
      error_file_ = laser_path;
      error_ = o.error;
      return;
    }
    o = io::write_ppm_file(bg_path, f.background);
    if (!o.ok()) {
      error_file_ = bg_path;
      error_ = o.error;
      return;
    }
    const status st = sweep::extract_separated(*ex_, f, points_.data(), points_.size());
    if (st != status::ok) {
      error_file_ = laser_path;
      error_ = std::string("extraction failed: ") + to_string(st);
      return;
    }
    std::string out;
    const std::string prefix = std::to_string(n) + ",";
    for (std::size_t line = 0; line < points_.size(); ++line) {
      out += prefix;
      out += std::to_string(line);
      out.push_back(',');
      if (points_[line].valid()) io::append_q8(out, points_[line].x.q8);
      out.push_back('\n');
    }
    if (std::fwrite(out.data(), 1, out.size(), stdout) != out.size()) {
      error_file_ = "standard output";
      error_ = "write error";
    }
  }

  const settings& s_;
  std::int32_t w_, h_;
  int bits_;
  std::vector<Pixel> frames_, reference_, background_, laser_;
  std::vector<sweep::row_span> spans_;
  std::vector<std::uint8_t> counts_;
  std::vector<sweep::row_outcome> rows_;
  std::unique_ptr<key_t> key_;
  std::unique_ptr<sweep::laser_off_separator<Pixel>> off_;
  sweep::spectral_unmixer<Pixel> unmix_;
  std::unique_ptr<extractor_t> ex_;
  std::vector<stripe_point> points_;
  std::vector<std::int64_t> numbers_;
  std::string error_, error_file_;
};

int fail(const std::string& file, const std::string& reason) { return input_error(command, file, reason); }

template <typename Pixel>
int run_all(const settings& s, const std::vector<io::frame_file>& files, io::ppm_read_result first) {
  const std::int32_t w = first.image.width_px, h = first.image.height_px;
  const std::uint32_t maxval = first.image.maxval;
  runner<Pixel> r(s, w, h, first.image.bit_depth);
  const std::string& first_file = files.front().path;
  if (std::string e = r.start(); !e.empty()) return fail(first_file, e);
  bool is_first = true;
  for (const io::frame_file& ff : files) {
    const std::int64_t n = ff.frame;
    const std::string& file = ff.path;
    io::ppm_read_result img = is_first ? std::move(first) : io::read_ppm_file(file);
    is_first = false;
    if (!img.ok()) return fail(file, img.message);
    if (img.image.width_px != w || img.image.height_px != h)
      return fail(file, "frame size " + std::to_string(img.image.width_px) + " x " + std::to_string(img.image.height_px) +
                            " differs from the first frame's (" + first_file + ")");
    if (img.image.maxval != maxval)
      return fail(file, "maxval " + std::to_string(img.image.maxval) + " differs from the first frame's " +
                            std::to_string(maxval) + " (" + first_file + ")");
    rgb_view<Pixel> v;
    if constexpr (sizeof(Pixel) == 1) v = img.image.view8();
    else v = img.image.view16();
    if (std::string e = r.push(n, v); !e.empty()) return fail(r.error_file().empty() ? file : r.error_file(), e);
  }
  if (std::string e = r.finish(); !e.empty()) return fail(r.error_file(), e);
  return exit_ok;
}

}  // namespace

const char* separate_usage_text(const std::string& cmd) { return cmd == command ? separate_usage : nullptr; }

int run_separate(int argc, char** argv) {
  const std::vector<option_spec> specs = {{"frames", true}, {"out", true},    {"axis", true},      {"mode", true},
                                          {"ring", true},   {"threshold", true}, {"noise-factor", true},
                                          {"margin", true}, {"search", true}, {"reference", true}, {"laser", true},
                                          {"off", true},    {"scene", true},  {"k", true},
                                          {"normalise", true}, {"backscatter", true}};
  parsed_args a;
  if (const int rc = parse_command_args(argc, argv, command, specs, a); rc >= 0) return rc;
  settings s;
  if (const std::string err = settings_from(a, s); !err.empty()) return usage_error(command, err);
  std::vector<io::frame_file> files;
  if (const io::outcome o = io::list_frame_folder(s.frames_dir, files); !o.ok()) {
    // The message starts with the directory.
    std::fflush(stdout);
    std::fprintf(stderr, "ridgeline %s: %s\n", command, o.error.c_str());
    return exit_bad_input;
  }
  std::error_code ec;
  fs::create_directories(s.out_dir, ec);
  if (ec || !fs::is_directory(s.out_dir, ec)) return fail(s.out_dir, "cannot create the output directory");
  const std::string& first_file = files.front().path;
  io::ppm_read_result first = io::read_ppm_file(first_file);
  if (!first.ok()) return fail(first_file, first.message);
  std::fputs((std::string(io::point_csv_header) + "\n").c_str(), stdout);
  const int rc = first.image.wide() ? run_all<std::uint16_t>(s, files, std::move(first))
                                    : run_all<std::uint8_t>(s, files, std::move(first));
  if (rc != exit_ok) return rc;
  if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::fprintf(stderr, "ridgeline %s: error writing to standard output\n", command);
    return exit_bad_input;
  }
  return exit_ok;
}

}  // namespace ridgeline::cli
