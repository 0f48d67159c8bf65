// ridgeline io library: the Portable Float Map (see pfm.hpp for the format rules). The file is
// read whole (its size bounds the memory), then parsed from memory with the range checks and
// the message style of the PGM reader (netpbm.cpp).
#include "ridgeline/io/pfm.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "netpbm.hpp"

namespace ridgeline::io {

namespace {

bool is_space(int c) noexcept { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool is_digit(int c) noexcept { return c >= '0' && c <= '9'; }

std::string describe(int c) {
  if (c < 0) return "the end of the data";
  char buf[32];
  if (c >= 0x21 && c <= 0x7e)
    std::snprintf(buf, sizeof buf, "'%c'", static_cast<char>(c));
  else
    std::snprintf(buf, sizeof buf, "byte 0x%02x", static_cast<unsigned>(c));
  return buf;
}

class parser {
 public:
  parser(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}

  pfm_read_result run() {
    if (n_ == 0) return fail(pfm_errc::empty, "empty file (no PFM header)");
    const int c0 = get(), c1 = get();
    if (c0 != 'P' || (c1 != 'F' && c1 != 'f')) return bad_magic(c0, c1);
    const int channels = c1 == 'F' ? 3 : 1;
    const std::string magic = c1 == 'F' ? "\"PF\"" : "\"Pf\"";
    const int c2 = peek();
    if (c2 < 0) return fail(pfm_errc::bad_header, "header ends after the magic number");
    if (!is_space(c2))
      return fail(pfm_errc::bad_magic, "not a PFM file: " + magic + " is followed by " + describe(c2) +
                                           ", not whitespace");
    std::uint32_t width = 0, height = 0;
    if (!dimension("width", width) || !dimension("height", height)) return std::move(result_);
    const std::uint64_t pixels = std::uint64_t{width} * height;
    if (pixels > pfm_max_pixels)
      return fail(pfm_errc::too_large, std::to_string(width) + " x " + std::to_string(height) + " is " +
                                           std::to_string(pixels) + " pixels, more than the limit of " +
                                           std::to_string(pfm_max_pixels));
    double scale = 0.0;
    if (!read_scale(scale)) return std::move(result_);
    const std::uint64_t expected = pixels * static_cast<std::uint64_t>(channels) * 4u;
    // The one whitespace byte that ended the scale (absent at the end of the data).
    if (pos_ < n_) ++pos_;
    const std::uint64_t found = n_ - pos_;
    if (found < expected)
      return fail(pfm_errc::truncated, "truncated float data: expected " + std::to_string(expected) +
                                           " bytes, found " + std::to_string(found));

    pfm_image& img = result_.image;
    img.width_px = static_cast<std::int32_t>(width);
    img.height_px = static_cast<std::int32_t>(height);
    img.channels = channels;
    img.little_endian = scale < 0.0;
    img.scale = static_cast<float>(std::fabs(scale));
    const std::size_t row_samples = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
    img.samples.resize(row_samples * height);
    const std::uint8_t* src = p_ + pos_;
    for (std::uint32_t file_row = 0; file_row < height; ++file_row) {
      float* dst = img.samples.data() + static_cast<std::size_t>(height - 1u - file_row) * row_samples;
      for (std::size_t i = 0; i < row_samples; ++i, src += 4) {
        const std::uint32_t bits =
            img.little_endian
                ? (std::uint32_t{src[0]} | std::uint32_t{src[1]} << 8 | std::uint32_t{src[2]} << 16 |
                   std::uint32_t{src[3]} << 24)
                : (std::uint32_t{src[3]} | std::uint32_t{src[2]} << 8 | std::uint32_t{src[1]} << 16 |
                   std::uint32_t{src[0]} << 24);
        std::memcpy(&dst[i], &bits, 4);
      }
    }
    return std::move(result_);
  }

 private:
  int get() { return pos_ < n_ ? p_[pos_++] : -1; }
  int peek() const { return pos_ < n_ ? p_[pos_] : -1; }

  // Records the failure (the caller then returns std::move(result_)).
  bool set(pfm_errc e, std::string m) {
    result_.error = e;
    result_.message = std::move(m);
    result_.image = pfm_image{};
    return false;
  }
  pfm_read_result fail(pfm_errc e, std::string m) {
    set(e, std::move(m));
    return std::move(result_);
  }

  pfm_read_result bad_magic(int c0, int c1) {
    const char* want = "\"PF\" or \"Pf\"";
    if (c0 == 'P' && c1 >= '1' && c1 <= '7')
      return fail(pfm_errc::bad_magic, std::string("a netpbm image (magic \"P") + static_cast<char>(c1) +
                                           "\"), not a PFM (" + want + ")");
    if (c1 < 0) return fail(pfm_errc::bad_magic, std::string("not a PFM file: too short for the magic number ") + want);
    return fail(pfm_errc::bad_magic, "not a PFM file: it starts with " + describe(c0) + " " + describe(c1) +
                                         ", not " + want);
  }

  // Skips whitespace; a '#' is refused (PFM has no comments).
  bool skip_space(const char* what) {
    while (is_space(peek())) ++pos_;
    if (peek() == '#')
      return set(pfm_errc::bad_header, std::string("bad header: a comment before the ") + what +
                                           " (the PFM format has none)");
    if (peek() < 0) return set(pfm_errc::bad_header, std::string("header ends before the ") + what);
    return true;
  }

  bool dimension(const char* what, std::uint32_t& out) {
    if (!skip_space(what)) return false;
    if (!is_digit(peek()))
      return set(pfm_errc::bad_header, std::string("bad header: expected the ") + what +
                                           " (a decimal number), found " + describe(peek()));
    std::uint64_t v = 0;
    std::string text;
    std::size_t digits = 0;
    while (is_digit(peek())) {
      const int c = get();
      if (++digits <= 24) text.push_back(static_cast<char>(c));
      v = v * 10u + static_cast<std::uint64_t>(c - '0');
      if (v > (std::uint64_t{1} << 40)) v = std::uint64_t{1} << 40;
    }
    if (digits > 24) text += "...";
    if (v == 0) return set(pfm_errc::bad_size, std::string(what) + " is 0 (an image without pixels)");
    if (v > pfm_max_side_px)
      return set(pfm_errc::too_large, std::string(what) + " " + text + " exceeds the limit of " +
                                          std::to_string(pfm_max_side_px) + " px");
    if (peek() < 0) return set(pfm_errc::bad_header, std::string("header ends after the ") + what);
    if (!is_space(peek()))
      return set(pfm_errc::bad_header, std::string("bad header: unexpected ") + describe(peek()) + " after the " + what);
    out = static_cast<std::uint32_t>(v);
    return true;
  }

  bool read_scale(double& out) {
    if (!skip_space("scale")) return false;
    std::string token;
    while (peek() >= 0 && !is_space(peek())) {
      const int c = get();
      if (token.size() < 40) token.push_back(static_cast<char>(c));
    }
    // Decimal only (strtod would also take "nan", "inf" and hexadecimal).
    bool decimal = !token.empty() && token.size() < 40;
    for (char c : token)
      if (!is_digit(c) && c != '-' && c != '+' && c != '.' && c != 'e' && c != 'E') decimal = false;
    char* end = nullptr;
    const double v = decimal ? std::strtod(token.c_str(), &end) : 0.0;
    if (!decimal || end != token.c_str() + token.size() || !std::isfinite(v) || v == 0.0) {
      std::string shown;
      for (char c : token) shown += (c >= 0x20 && c <= 0x7e) ? std::string(1, c) : std::string("?");
      return set(pfm_errc::bad_scale, "scale \"" + shown + (token.size() >= 40 ? "..." : "") +
                                          "\" is not a finite non-zero decimal number (negative: "
                                          "little-endian, positive: big-endian)");
    }
    out = v;
    return true;
  }

  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  pfm_read_result result_;
};

struct file_closer {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

}  // namespace

const char* to_string(pfm_errc e) noexcept {
  switch (e) {
    case pfm_errc::ok: return "ok";
    case pfm_errc::unreadable: return "unreadable";
    case pfm_errc::empty: return "empty";
    case pfm_errc::bad_magic: return "bad magic";
    case pfm_errc::bad_header: return "bad header";
    case pfm_errc::bad_scale: return "bad scale";
    case pfm_errc::bad_size: return "bad size";
    case pfm_errc::too_large: return "too large";
    case pfm_errc::truncated: return "truncated";
  }
  return "unknown";
}

status to_status(pfm_errc e) noexcept {
  switch (e) {
    case pfm_errc::ok: return status::ok;
    case pfm_errc::unreadable: return status::io_error;
    case pfm_errc::empty:
    case pfm_errc::truncated: return status::truncated;
    case pfm_errc::too_large: return status::too_large;
    case pfm_errc::bad_magic:
    case pfm_errc::bad_header:
    case pfm_errc::bad_scale:
    case pfm_errc::bad_size: break;
  }
  return status::bad_format;
}

pfm_read_result read_pfm(const void* data, std::size_t size) {
  parser p(static_cast<const std::uint8_t*>(data), data ? size : 0);
  return p.run();
}

pfm_read_result read_pfm_file(const std::string& path) {
  pfm_read_result r;
  errno = 0;
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "rb"));
  if (!f) {
    r.error = pfm_errc::unreadable;
    r.message = std::string("cannot open: ") + std::strerror(errno);
    return r;
  }
  std::vector<std::uint8_t> bytes;
  constexpr std::size_t chunk = std::size_t{1} << 20;
  for (;;) {
    const std::size_t have = bytes.size();
    bytes.resize(have + chunk);
    const std::size_t got = std::fread(bytes.data() + have, 1, chunk, f.get());
    bytes.resize(have + got);
    if (got < chunk) break;
  }
  if (std::ferror(f.get())) {
    r.error = pfm_errc::unreadable;
    r.message = std::string("read error: ") + std::strerror(errno);
    return r;
  }
  return read_pfm(bytes.data(), bytes.size());
}

outcome encode_pfm(std::int32_t width_px, std::int32_t height_px, int channels, const float* samples,
                   std::size_t count, std::vector<std::uint8_t>& out) {
  if (channels != 1 && channels != 3)
    return outcome::failure(status::invalid_argument, "a PFM has 1 or 3 channels, not " + std::to_string(channels));
  if (width_px <= 0 || height_px <= 0)
    return outcome::failure(status::invalid_argument, "the image is empty (" + std::to_string(width_px) + " x " +
                                                          std::to_string(height_px) + ")");
  if (static_cast<std::uint32_t>(width_px) > pfm_max_side_px || static_cast<std::uint32_t>(height_px) > pfm_max_side_px ||
      std::uint64_t(width_px) * std::uint64_t(height_px) > pfm_max_pixels)
    return outcome::failure(status::invalid_argument, "the image is larger than PFM readers here accept");
  const std::size_t row_samples = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(channels);
  const std::size_t want = row_samples * static_cast<std::size_t>(height_px);
  if (samples == nullptr || count != want)
    return outcome::failure(status::invalid_argument, "expected " + std::to_string(want) + " samples (" +
                                                          std::to_string(width_px) + " x " + std::to_string(height_px) +
                                                          " x " + std::to_string(channels) + "), got " +
                                                          (samples == nullptr ? std::string("none") : std::to_string(count)));
  char header[64];
  const int n = std::snprintf(header, sizeof header, "P%c\n%d %d\n-1.0\n", channels == 3 ? 'F' : 'f',
                              static_cast<int>(width_px), static_cast<int>(height_px));
  out.reserve(out.size() + static_cast<std::size_t>(n) + 4u * want);
  out.insert(out.end(), header, header + n);
  for (std::int32_t file_row = 0; file_row < height_px; ++file_row) {
    const float* row = samples + static_cast<std::size_t>(height_px - 1 - file_row) * row_samples;
    for (std::size_t i = 0; i < row_samples; ++i) {
      std::uint32_t bits = 0;
      std::memcpy(&bits, &row[i], 4);
      for (int b = 0; b < 4; ++b) out.push_back(static_cast<std::uint8_t>(bits >> (8 * b)));
    }
  }
  return outcome::success();
}

outcome write_pfm_file(const std::string& path, std::int32_t width_px, std::int32_t height_px, int channels,
                       const float* samples, std::size_t count) {
  std::vector<std::uint8_t> bytes;
  outcome e = encode_pfm(width_px, height_px, channels, samples, count, bytes);
  if (!e.ok()) return e;
  return detail::write_bytes_file(path, bytes);
}

}  // namespace ridgeline::io
