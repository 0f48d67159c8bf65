// ridgeline io library: binary PGM reading and writing (see pgm.hpp for the format rules).
#include "ridgeline/io/pgm.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace ridgeline::io {

namespace {

// A byte stream with one byte of push-back: a memory buffer or a file.
class byte_source {
 public:
  virtual ~byte_source() = default;
  /// The next byte (0..255), or -1 at the end (or on a read error, see failed()).
  int get() {
    if (pushed_ >= 0) {
      const int c = pushed_;
      pushed_ = -1;
      return c;
    }
    return next();
  }
  void unget(int c) { pushed_ = c; }
  /// Reads up to `want` more bytes into out (which is empty) and returns how many there were.
  /// Memory grows with the bytes actually present, never with `want` alone.
  virtual std::uint64_t read_rest(std::uint64_t want, std::vector<std::uint8_t>& out) = 0;
  /// Whether a read failed (as opposed to reaching the end), and the system's reason.
  virtual bool failed() const { return false; }
  virtual std::string failure() const { return {}; }

 protected:
  virtual int next() = 0;

 private:
  int pushed_ = -1;
};

class memory_source final : public byte_source {
 public:
  memory_source(const void* data, std::size_t size)
      : p_(static_cast<const std::uint8_t*>(data)), size_(data ? size : 0) {}

  std::uint64_t read_rest(std::uint64_t want, std::vector<std::uint8_t>& out) override {
    const std::uint64_t left = size_ - pos_;
    if (left < want) return left;  // truncated: nothing is allocated
    out.assign(p_ + pos_, p_ + pos_ + static_cast<std::size_t>(want));
    pos_ += static_cast<std::size_t>(want);
    return want;
  }

 protected:
  int next() override { return pos_ < size_ ? p_[pos_++] : -1; }

 private:
  const std::uint8_t* p_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

class file_source final : public byte_source {
 public:
  explicit file_source(std::FILE* f) : f_(f) {}

  std::uint64_t read_rest(std::uint64_t want, std::vector<std::uint8_t>& out) override {
    constexpr std::size_t chunk = std::size_t{1} << 20;
    std::uint64_t have = 0;
    while (have < want) {
      const std::size_t n = static_cast<std::size_t>(want - have < chunk ? want - have : chunk);
      out.resize(static_cast<std::size_t>(have) + n);
      const std::size_t got = std::fread(out.data() + have, 1, n, f_);
      have += got;
      if (got < n) {
        note_error();
        break;
      }
    }
    out.resize(static_cast<std::size_t>(have));
    return have;
  }
  bool failed() const override { return failed_; }
  std::string failure() const override { return std::strerror(errno_); }

 protected:
  int next() override {
    const int c = std::getc(f_);
    if (c == EOF) {
      note_error();
      return -1;
    }
    return c;
  }

 private:
  void note_error() {
    if (!failed_ && std::ferror(f_)) {
      failed_ = true;
      errno_ = errno;
    }
  }
  std::FILE* f_;
  bool failed_ = false;
  int errno_ = 0;
};

bool is_space(int c) noexcept { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool is_digit(int c) noexcept { return c >= '0' && c <= '9'; }

// "'x'" for a printable byte, "byte 0x07" otherwise, "the end of the file" for -1.
std::string describe(int c) {
  if (c < 0) return "the end of the data";
  char buf[32];
  if (c >= 0x21 && c <= 0x7e)
    std::snprintf(buf, sizeof buf, "'%c'", static_cast<char>(c));
  else
    std::snprintf(buf, sizeof buf, "byte 0x%02x", static_cast<unsigned>(c));
  return buf;
}

// Consumes a comment after its '#': returns the CR or LF that ends it, or -1.
int skip_comment(byte_source& s) {
  int c = 0;
  do c = s.get();
  while (c != -1 && c != '\n' && c != '\r');
  return c;
}

struct header_number {
  std::uint64_t value = 0;  // saturates at value_cap
  std::string text;         // the digits as written (the first 24, then "...")
  std::size_t digits = 0;
  int after = -1;           // the byte that ended the digits (a comment becomes its CR/LF)
};

constexpr std::uint64_t value_cap = std::uint64_t{1} << 40;

class parse_failure {
 public:
  pgm_errc code = pgm_errc::ok;
  std::string message;
  bool set(pgm_errc c, std::string m) {
    code = c;
    message = std::move(m);
    return false;
  }
};

// Skips whitespace and comments, then reads a decimal number.
bool read_number(byte_source& s, const char* what, header_number& n, parse_failure& fail) {
  int c = s.get();
  for (;;) {
    if (c == '#')
      c = skip_comment(s);
    else if (is_space(c))
      c = s.get();
    else
      break;
  }
  if (c < 0) return fail.set(pgm_errc::bad_header, std::string("header ends before the ") + what);
  if (!is_digit(c))
    return fail.set(pgm_errc::bad_header, std::string("bad header: expected the ") + what +
                                              " (a decimal number), found " + describe(c));
  while (is_digit(c)) {
    if (++n.digits <= 24) n.text.push_back(static_cast<char>(c));
    n.value = n.value * 10u + static_cast<std::uint64_t>(c - '0');
    if (n.value > value_cap) n.value = value_cap;
    c = s.get();
  }
  if (n.digits > 24) n.text += "...";
  // As libnetpbm: a comment ends the number, and its CR/LF is the whitespace after it.
  if (c == '#') c = skip_comment(s);
  n.after = c;
  return true;
}

bool read_dimension(byte_source& s, const char* what, std::uint32_t& out, parse_failure& fail) {
  header_number n;
  if (!read_number(s, what, n, fail)) return false;
  if (n.value == 0)
    return fail.set(pgm_errc::bad_size, std::string(what) + " is 0 (an image without pixels)");
  if (n.value > pgm_max_side_px)
    return fail.set(pgm_errc::too_large, std::string(what) + " " + n.text + " exceeds the limit of " +
                                             std::to_string(pgm_max_side_px) + " px");
  if (n.after < 0) return fail.set(pgm_errc::bad_header, std::string("header ends after the ") + what);
  if (!is_space(n.after))
    return fail.set(pgm_errc::bad_header, std::string("bad header: unexpected ") + describe(n.after) +
                                              " after the " + what);
  out = static_cast<std::uint32_t>(n.value);
  return true;
}

bool bad_magic(int c0, int c1, parse_failure& fail) {
  if (c0 == 'P') {
    switch (c1) {
      case '2':
        return fail.set(pgm_errc::bad_magic,
                        "plain (ASCII) PGM, magic \"P2\", is not supported: only binary PGM (\"P5\")");
      case '1':
      case '4':
        return fail.set(pgm_errc::bad_magic, std::string("a PBM bitmap (magic \"P") +
                                                 static_cast<char>(c1) + "\"), not a PGM (\"P5\")");
      case '3':
      case '6':
        return fail.set(pgm_errc::bad_magic, std::string("a PPM colour image (magic \"P") +
                                                 static_cast<char>(c1) + "\"), not a PGM (\"P5\")");
      case '7':
        return fail.set(pgm_errc::bad_magic, "a PAM image (magic \"P7\"), not a PGM (\"P5\")");
      default: break;
    }
  }
  if (c1 < 0)
    return fail.set(pgm_errc::bad_magic, "not a PGM file: too short for the magic number \"P5\"");
  return fail.set(pgm_errc::bad_magic, "not a PGM file: it starts with " + describe(c0) + " " +
                                           describe(c1) + ", not \"P5\"");
}

// The whole read, from any source. On failure the source may say the cause was a read error.
pgm_read_result read_from(byte_source& s) {
  pgm_read_result r;
  parse_failure fail;
  auto give_up = [&]() {
    r.error = fail.code;
    r.message = std::move(fail.message);
    if (s.failed()) {
      r.error = pgm_errc::unreadable;
      r.message = "read error: " + s.failure();
    }
    r.image = pgm_image{};
    return std::move(r);
  };

  const int c0 = s.get();
  if (c0 < 0) {
    fail.set(pgm_errc::empty, "empty file (no PGM header)");
    return give_up();
  }
  const int c1 = s.get();
  if (c0 != 'P' || c1 != '5') {
    bad_magic(c0, c1, fail);
    return give_up();
  }
  const int c2 = s.get();
  if (c2 < 0) {
    fail.set(pgm_errc::bad_header, "header ends after the magic number");
    return give_up();
  }
  if (!is_space(c2) && c2 != '#') {
    fail.set(pgm_errc::bad_magic, "not a PGM file: \"P5\" is followed by " + describe(c2) +
                                      ", not whitespace");
    return give_up();
  }
  s.unget(c2);

  std::uint32_t width = 0;
  std::uint32_t height = 0;
  if (!read_dimension(s, "width", width, fail) || !read_dimension(s, "height", height, fail))
    return give_up();
  const std::uint64_t pixels = std::uint64_t{width} * height;
  if (pixels > pgm_max_pixels) {
    fail.set(pgm_errc::too_large, std::to_string(width) + " x " + std::to_string(height) + " is " +
                                      std::to_string(pixels) + " pixels, more than the limit of " +
                                      std::to_string(pgm_max_pixels));
    return give_up();
  }

  header_number maxval;
  if (!read_number(s, "maxval", maxval, fail)) return give_up();
  if (maxval.value == 0 || maxval.value > pgm_max_maxval) {
    fail.set(pgm_errc::bad_maxval, "maxval " + maxval.text + " is outside 1..65535");
    return give_up();
  }
  const std::uint32_t mv = static_cast<std::uint32_t>(maxval.value);
  const std::uint64_t bytes_per_sample = mv < 256 ? 1 : 2;
  const std::uint64_t expected = pixels * bytes_per_sample;
  auto truncated = [&](std::uint64_t found) {
    fail.set(pgm_errc::truncated, "truncated pixel data: expected " + std::to_string(expected) +
                                      " bytes, found " + std::to_string(found));
    return give_up();
  };
  if (maxval.after < 0) return truncated(0);
  if (!is_space(maxval.after)) {
    fail.set(pgm_errc::bad_header, "bad header: unexpected " + describe(maxval.after) +
                                       " after the maxval (expected one whitespace byte)");
    return give_up();
  }

  std::vector<std::uint8_t> raw;
  const std::uint64_t found = s.read_rest(expected, raw);
  if (found < expected) return truncated(found);

  pgm_image& img = r.image;
  img.width_px = static_cast<std::int32_t>(width);
  img.height_px = static_cast<std::int32_t>(height);
  img.maxval = mv;
  img.bit_depth = bit_depth_for_maxval(mv);
  auto sample_too_big = [&](std::uint64_t i, std::uint32_t v) {
    fail.set(pgm_errc::bad_sample, "sample " + std::to_string(v) + " at x " + std::to_string(i % width) +
                                       ", y " + std::to_string(i / width) + " exceeds maxval " +
                                       std::to_string(mv));
    return give_up();
  };
  if (bytes_per_sample == 1) {
    if (mv < 255)
      for (std::uint64_t i = 0; i < pixels; ++i)
        if (raw[i] > mv) return sample_too_big(i, raw[i]);
    img.pixels8 = std::move(raw);
  } else {
    img.pixels16.resize(static_cast<std::size_t>(pixels));
    for (std::size_t i = 0; i < img.pixels16.size(); ++i) {
      const std::uint32_t v = (std::uint32_t{raw[2 * i]} << 8) | raw[2 * i + 1];
      if (v > mv) return sample_too_big(i, v);
      img.pixels16[i] = static_cast<std::uint16_t>(v);
    }
  }
  return r;
}

struct file_closer {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

}  // namespace

const char* to_string(pgm_errc e) noexcept {
  switch (e) {
    case pgm_errc::ok: return "ok";
    case pgm_errc::unreadable: return "unreadable";
    case pgm_errc::empty: return "empty";
    case pgm_errc::bad_magic: return "bad magic";
    case pgm_errc::bad_header: return "bad header";
    case pgm_errc::bad_maxval: return "bad maxval";
    case pgm_errc::bad_size: return "bad size";
    case pgm_errc::too_large: return "too large";
    case pgm_errc::truncated: return "truncated";
    case pgm_errc::bad_sample: return "bad sample";
  }
  return "unknown";
}

status to_status(pgm_errc e) noexcept {
  switch (e) {
    case pgm_errc::ok: return status::ok;
    case pgm_errc::unreadable: return status::io_error;
    case pgm_errc::empty:
    case pgm_errc::truncated: return status::truncated;
    case pgm_errc::too_large: return status::too_large;
    case pgm_errc::bad_magic:
    case pgm_errc::bad_header:
    case pgm_errc::bad_maxval:
    case pgm_errc::bad_size:
    case pgm_errc::bad_sample: break;
  }
  return status::bad_format;
}

int bit_depth_for_maxval(std::uint32_t maxval) noexcept {
  int bits = 0;
  while (maxval != 0) {
    ++bits;
    maxval >>= 1;
  }
  return bits;
}

image_view<std::uint8_t> pgm_image::view8() const noexcept {
  if (wide() || pixels8.empty()) return {};
  return image_view<std::uint8_t>(pixels8.data(), width_px, height_px, width_px, bit_depth);
}

image_view<std::uint16_t> pgm_image::view16() const noexcept {
  if (!wide() || pixels16.empty()) return {};
  return image_view<std::uint16_t>(pixels16.data(), width_px, height_px, width_px, bit_depth);
}

pgm_read_result read_pgm(const void* data, std::size_t size) {
  memory_source s(data, size);
  return read_from(s);
}

pgm_read_result read_pgm_file(const std::string& path) {
  errno = 0;
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "rb"));
  if (!f) {
    pgm_read_result r;
    r.error = pgm_errc::unreadable;
    r.message = std::string("cannot open: ") + std::strerror(errno);
    return r;
  }
  file_source s(f.get());
  return read_from(s);
}

template <typename Pixel>
outcome encode_pgm(image_view<Pixel> img, std::uint32_t maxval, std::vector<std::uint8_t>& out) {
  if (maxval < 1 || maxval > pgm_max_maxval)
    return outcome::failure(status::invalid_argument, "maxval " + std::to_string(maxval) + " is outside 1..65535");
  const std::int32_t w = img.width_px();
  const std::int32_t h = img.height_px();
  if (img.empty() || img.data() == nullptr) return outcome::failure(status::invalid_argument, "the image is empty");
  if (static_cast<std::uint32_t>(w) > pgm_max_side_px || static_cast<std::uint32_t>(h) > pgm_max_side_px ||
      std::uint64_t(w) * std::uint64_t(h) > pgm_max_pixels)
    return outcome::failure(status::invalid_argument, "the image is larger than PGM readers here accept");
  for (std::int32_t y = 0; y < h; ++y) {
    const Pixel* row = img.row_ptr(y);
    for (std::int32_t x = 0; x < w; ++x)
      if (row[x] > maxval)
        return outcome::failure(status::invalid_argument, "sample " + std::to_string(row[x]) + " at x " + std::to_string(x) +
                                ", y " + std::to_string(y) + " exceeds maxval " +
                                std::to_string(maxval));
  }
  char header[64];
  const int n = std::snprintf(header, sizeof header, "P5\n%d %d\n%u\n", static_cast<int>(w),
                              static_cast<int>(h), static_cast<unsigned>(maxval));
  const bool two = maxval >= 256;
  out.reserve(out.size() + static_cast<std::size_t>(n) +
              static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * (two ? 2u : 1u));
  out.insert(out.end(), header, header + n);
  for (std::int32_t y = 0; y < h; ++y) {
    const Pixel* row = img.row_ptr(y);
    for (std::int32_t x = 0; x < w; ++x) {
      const std::uint32_t v = row[x];
      if (two) out.push_back(static_cast<std::uint8_t>(v >> 8));
      out.push_back(static_cast<std::uint8_t>(v & 0xffu));
    }
  }
  return outcome::success();
}

template <typename Pixel>
outcome write_pgm_file(const std::string& path, image_view<Pixel> img, std::uint32_t maxval) {
  std::vector<std::uint8_t> bytes;
  outcome e = encode_pgm(img, maxval, bytes);
  if (!e.ok()) return e;
  errno = 0;
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "wb"));
  if (!f) return outcome::failure(status::io_error, std::string("cannot create: ") + std::strerror(errno));
  const std::size_t put = std::fwrite(bytes.data(), 1, bytes.size(), f.get());
  const bool flushed = std::fflush(f.get()) == 0;
  if (put != bytes.size() || !flushed) return outcome::failure(status::io_error, std::string("write error: ") + std::strerror(errno));
  if (std::fclose(f.release()) != 0)
    return outcome::failure(status::io_error, std::string("write error: ") + std::strerror(errno));
  return outcome::success();
}

template outcome encode_pgm<std::uint8_t>(image_view<std::uint8_t>, std::uint32_t,
                                          std::vector<std::uint8_t>&);
template outcome encode_pgm<std::uint16_t>(image_view<std::uint16_t>, std::uint32_t,
                                           std::vector<std::uint8_t>&);
template outcome write_pgm_file<std::uint8_t>(const std::string&, image_view<std::uint8_t>,
                                              std::uint32_t);
template outcome write_pgm_file<std::uint16_t>(const std::string&, image_view<std::uint16_t>,
                                               std::uint32_t);

}  // namespace ridgeline::io
