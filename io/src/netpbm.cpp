// ridgeline io library, internal: the netpbm reading and writing that the PGM and PPM readers
// and writers share (see netpbm.hpp; the header rules are stated in pgm.hpp and ppm.hpp).
#include "netpbm.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace ridgeline::io::detail {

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
  netpbm_errc code = netpbm_errc::ok;
  std::string message;
  bool set(netpbm_errc c, std::string m) {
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
  if (c < 0) return fail.set(netpbm_errc::bad_header, std::string("header ends before the ") + what);
  if (!is_digit(c))
    return fail.set(netpbm_errc::bad_header, std::string("bad header: expected the ") + what +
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

bool read_dimension(byte_source& s, const char* what, std::uint32_t max_side_px, std::uint32_t& out,
                    parse_failure& fail) {
  header_number n;
  if (!read_number(s, what, n, fail)) return false;
  if (n.value == 0)
    return fail.set(netpbm_errc::bad_size, std::string(what) + " is 0 (an image without pixels)");
  if (n.value > max_side_px)
    return fail.set(netpbm_errc::too_large, std::string(what) + " " + n.text + " exceeds the limit of " +
                                                std::to_string(max_side_px) + " px");
  if (n.after < 0) return fail.set(netpbm_errc::bad_header, std::string("header ends after the ") + what);
  if (!is_space(n.after))
    return fail.set(netpbm_errc::bad_header, std::string("bad header: unexpected ") + describe(n.after) +
                                                 " after the " + what);
  out = static_cast<std::uint32_t>(n.value);
  return true;
}

// The netpbm family by magic digit: the plain and the binary variant of one kind share a name.
const char* kind_of(int digit) {
  switch (digit) {
    case '1':
    case '4': return "a PBM bitmap";
    case '2':
    case '5': return "a PGM grey image";
    case '3':
    case '6': return "a PPM colour image";
    case '7': return "a PAM image";
    default: return nullptr;
  }
}

bool bad_magic(int c0, int c1, const netpbm_format& fmt, parse_failure& fail) {
  const std::string name = fmt.name;
  const std::string magic = std::string("\"P") + fmt.magic_digit + "\"";
  if (c0 == 'P') {
    if (c1 == fmt.magic_digit - 3)
      return fail.set(netpbm_errc::bad_magic, "plain (ASCII) " + name + ", magic \"P" +
                                                  static_cast<char>(c1) + "\", is not supported: only binary " +
                                                  name + " (" + magic + ")");
    if (const char* kind = kind_of(c1))
      return fail.set(netpbm_errc::bad_magic, std::string(kind) + " (magic \"P" + static_cast<char>(c1) +
                                                  "\"), not a " + name + " (" + magic + ")");
  }
  if (c1 < 0)
    return fail.set(netpbm_errc::bad_magic, "not a " + name + " file: too short for the magic number " + magic);
  return fail.set(netpbm_errc::bad_magic, "not a " + name + " file: it starts with " + describe(c0) + " " +
                                              describe(c1) + ", not " + magic);
}

// The whole read, from any source. On failure the source may say the cause was a read error.
netpbm_raster read_from(byte_source& s, const netpbm_format& fmt) {
  netpbm_raster r;
  parse_failure fail;
  auto give_up = [&]() {
    netpbm_raster e;
    e.error = fail.code;
    e.message = std::move(fail.message);
    if (s.failed()) {
      e.error = netpbm_errc::unreadable;
      e.message = "read error: " + s.failure();
    }
    return e;
  };
  const std::string magic = std::string("\"P") + fmt.magic_digit + "\"";

  const int c0 = s.get();
  if (c0 < 0) {
    fail.set(netpbm_errc::empty, std::string("empty file (no ") + fmt.name + " header)");
    return give_up();
  }
  const int c1 = s.get();
  if (c0 != 'P' || c1 != fmt.magic_digit) {
    bad_magic(c0, c1, fmt, fail);
    return give_up();
  }
  const int c2 = s.get();
  if (c2 < 0) {
    fail.set(netpbm_errc::bad_header, "header ends after the magic number");
    return give_up();
  }
  if (!is_space(c2) && c2 != '#') {
    fail.set(netpbm_errc::bad_magic, std::string("not a ") + fmt.name + " file: " + magic +
                                         " is followed by " + describe(c2) + ", not whitespace");
    return give_up();
  }
  s.unget(c2);

  std::uint32_t width = 0;
  std::uint32_t height = 0;
  if (!read_dimension(s, "width", fmt.max_side_px, width, fail) ||
      !read_dimension(s, "height", fmt.max_side_px, height, fail))
    return give_up();
  const std::uint64_t pixels = std::uint64_t{width} * height;
  if (pixels > fmt.max_pixels) {
    fail.set(netpbm_errc::too_large, std::to_string(width) + " x " + std::to_string(height) + " is " +
                                         std::to_string(pixels) + " pixels, more than the limit of " +
                                         std::to_string(fmt.max_pixels));
    return give_up();
  }

  header_number maxval;
  if (!read_number(s, "maxval", maxval, fail)) return give_up();
  if (maxval.value == 0 || maxval.value > 65535) {
    fail.set(netpbm_errc::bad_maxval, "maxval " + maxval.text + " is outside 1..65535");
    return give_up();
  }
  const std::uint32_t mv = static_cast<std::uint32_t>(maxval.value);
  const std::uint64_t channels = static_cast<std::uint64_t>(fmt.channels);
  const std::uint64_t samples = pixels * channels;
  const std::uint64_t bytes_per_sample = mv < 256 ? 1 : 2;
  const std::uint64_t expected = samples * bytes_per_sample;
  auto truncated = [&](std::uint64_t found) {
    fail.set(netpbm_errc::truncated, "truncated pixel data: expected " + std::to_string(expected) +
                                         " bytes, found " + std::to_string(found));
    return give_up();
  };
  if (maxval.after < 0) return truncated(0);
  if (!is_space(maxval.after)) {
    fail.set(netpbm_errc::bad_header, "bad header: unexpected " + describe(maxval.after) +
                                          " after the maxval (expected one whitespace byte)");
    return give_up();
  }

  std::vector<std::uint8_t> raw;
  const std::uint64_t found = s.read_rest(expected, raw);
  if (found < expected) return truncated(found);

  r.width = width;
  r.height = height;
  r.maxval = mv;
  // Sample i is channel i % channels of pixel i / channels.
  auto sample_too_big = [&](std::uint64_t i, std::uint32_t v) {
    const std::uint64_t p = i / channels;
    std::string where = "sample " + std::to_string(v) + " at x " + std::to_string(p % width) + ", y " +
                        std::to_string(p / width);
    if (channels == 3) where += std::string(", channel ") + "rgb"[i % 3];
    fail.set(netpbm_errc::bad_sample, where + " exceeds maxval " + std::to_string(mv));
    return give_up();
  };
  if (bytes_per_sample == 1) {
    if (mv < 255)
      for (std::uint64_t i = 0; i < samples; ++i)
        if (raw[i] > mv) return sample_too_big(i, raw[i]);
    r.samples8 = std::move(raw);
  } else {
    r.samples16.resize(static_cast<std::size_t>(samples));
    for (std::size_t i = 0; i < r.samples16.size(); ++i) {
      const std::uint32_t v = (std::uint32_t{raw[2 * i]} << 8) | raw[2 * i + 1];
      if (v > mv) return sample_too_big(i, v);
      r.samples16[i] = static_cast<std::uint16_t>(v);
    }
  }
  return r;
}

struct file_closer {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

}  // namespace

netpbm_raster read_netpbm(const void* data, std::size_t size, const netpbm_format& fmt) {
  memory_source s(data, size);
  return read_from(s, fmt);
}

netpbm_raster read_netpbm_file(const std::string& path, const netpbm_format& fmt) {
  errno = 0;
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "rb"));
  if (!f) {
    netpbm_raster r;
    r.error = netpbm_errc::unreadable;
    r.message = std::string("cannot open: ") + std::strerror(errno);
    return r;
  }
  file_source s(f.get());
  return read_from(s, fmt);
}

std::string netpbm_header(char magic_digit, std::int32_t width, std::int32_t height, std::uint32_t maxval) {
  char header[64];
  const int n = std::snprintf(header, sizeof header, "P%c\n%d %d\n%u\n", magic_digit, static_cast<int>(width),
                              static_cast<int>(height), static_cast<unsigned>(maxval));
  return std::string(header, static_cast<std::size_t>(n));
}

outcome write_bytes_file(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  errno = 0;
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "wb"));
  if (!f) return outcome::failure(status::io_error, std::string("cannot create: ") + std::strerror(errno));
  const std::size_t put = std::fwrite(bytes.data(), 1, bytes.size(), f.get());
  const bool flushed = std::fflush(f.get()) == 0;
  if (put != bytes.size() || !flushed)
    return outcome::failure(status::io_error, std::string("write error: ") + std::strerror(errno));
  if (std::fclose(f.release()) != 0)
    return outcome::failure(status::io_error, std::string("write error: ") + std::strerror(errno));
  return outcome::success();
}

}  // namespace ridgeline::io::detail
