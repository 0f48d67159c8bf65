// ridgeline io library: depth maps to and from files (see depth_io.hpp for the formats).
#include "ridgeline/io/depth_io.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "ridgeline/core/crc32.hpp"
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/io/pgm.hpp"

namespace ridgeline::io {

namespace {

struct file_closer {
  void operator()(std::FILE* f) const noexcept { std::fclose(f); }
};

bool read_whole_file(const std::string& path, std::string& out, std::string& error) {
  errno = 0;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    error = "cannot read: is a directory";
    return false;
  }
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "rb"));
  if (!f) {
    error = std::string("cannot open: ") + std::strerror(errno);
    return false;
  }
  out.clear();
  char buf[65536];
  for (;;) {
    const std::size_t n = std::fread(buf, 1, sizeof buf, f.get());
    out.append(buf, n);
    if (n < sizeof buf) break;
  }
  if (std::ferror(f.get())) {
    error = std::string("read error: ") + std::strerror(errno);
    return false;
  }
  return true;
}

// --- A small JSON reader: the whole grammar is checked, top-level members are kept ---------

struct json_member {
  std::string key;
  enum kind_t { string, number, other } kind = other;
  std::string text;  // the string's value, or the number as written
};

class json_reader {
 public:
  explicit json_reader(const std::string& t) : t_(t) {}

  bool parse_top(std::vector<json_member>& members) {
    skip_ws();
    if (peek() != '{') return fail("expected a JSON object ('{')");
    ++p_;
    skip_ws();
    if (peek() == '}') {
      ++p_;
    } else {
      for (;;) {
        skip_ws();
        json_member m;
        if (peek() != '"') return fail("expected a member name (a string)");
        if (!parse_string(&m.key)) return false;
        skip_ws();
        if (peek() != ':') return fail("expected ':'");
        ++p_;
        skip_ws();
        const char c = peek();
        if (c == '"') {
          m.kind = json_member::string;
          if (!parse_string(&m.text)) return false;
        } else if (c == '-' || (c >= '0' && c <= '9')) {
          m.kind = json_member::number;
          const std::size_t start = p_;
          if (!parse_number()) return false;
          m.text = t_.substr(start, p_ - start);
        } else if (!parse_value(1)) {
          return false;
        }
        members.push_back(std::move(m));
        skip_ws();
        if (peek() == ',') {
          ++p_;
          continue;
        }
        if (peek() == '}') {
          ++p_;
          break;
        }
        return fail("expected ',' or '}'");
      }
    }
    skip_ws();
    if (p_ != t_.size()) return fail("unexpected text after the JSON object");
    return true;
  }

  const std::string& error() const { return error_; }

 private:
  char peek() const { return p_ < t_.size() ? t_[p_] : '\0'; }
  bool at_end() const { return p_ >= t_.size(); }
  void skip_ws() {
    while (!at_end() && (t_[p_] == ' ' || t_[p_] == '\t' || t_[p_] == '\n' || t_[p_] == '\r')) ++p_;
  }
  bool fail(const std::string& what) {
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < p_ && i < t_.size(); ++i) {
      if (t_[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    error_ = "line " + std::to_string(line) + ", column " + std::to_string(col) + ": " +
             (at_end() ? what + " (the text ends here)" : what);
    return false;
  }
  bool parse_string(std::string* out) {
    ++p_;  // the opening quote
    for (;;) {
      if (at_end()) return fail("unterminated string");
      const unsigned char c = static_cast<unsigned char>(t_[p_]);
      if (c == '"') {
        ++p_;
        return true;
      }
      if (c < 0x20) return fail("control character in a string");
      if (c == '\\') {
        ++p_;
        const char e = peek();
        switch (e) {
          case '"': case '\\': case '/': if (out) out->push_back(e); break;
          case 'b': if (out) out->push_back('\b'); break;
          case 'f': if (out) out->push_back('\f'); break;
          case 'n': if (out) out->push_back('\n'); break;
          case 'r': if (out) out->push_back('\r'); break;
          case 't': if (out) out->push_back('\t'); break;
          case 'u':
            for (int k = 1; k <= 4; ++k) {
              const char h = p_ + k < t_.size() ? t_[p_ + k] : '\0';
              const bool hex = (h >= '0' && h <= '9') || (h >= 'a' && h <= 'f') || (h >= 'A' && h <= 'F');
              if (!hex) return fail("bad \\u escape");
            }
            if (out) out->push_back('?');  // names here are ASCII; the value is not needed
            p_ += 4;
            break;
          default: return fail("bad escape in a string");
        }
        ++p_;
        continue;
      }
      if (out) out->push_back(static_cast<char>(c));
      ++p_;
    }
  }
  bool digits() {
    if (!(peek() >= '0' && peek() <= '9')) return fail("expected a digit");
    while (peek() >= '0' && peek() <= '9') ++p_;
    return true;
  }
  bool parse_number() {
    if (peek() == '-') ++p_;
    if (peek() == '0') {
      ++p_;
    } else if (!digits()) {
      return false;
    }
    if (peek() == '.') {
      ++p_;
      if (!digits()) return false;
    }
    if (peek() == 'e' || peek() == 'E') {
      ++p_;
      if (peek() == '+' || peek() == '-') ++p_;
      if (!digits()) return false;
    }
    return true;
  }
  bool literal(const char* word) {
    const std::size_t n = std::strlen(word);
    if (t_.compare(p_, n, word) != 0) return fail("expected a value");
    p_ += n;
    return true;
  }
  bool parse_value(int depth) {
    if (depth > 64) return fail("nested too deeply");
    skip_ws();
    const char c = peek();
    if (c == '"') return parse_string(nullptr);
    if (c == '-' || (c >= '0' && c <= '9')) return parse_number();
    if (c == 't') return literal("true");
    if (c == 'f') return literal("false");
    if (c == 'n') return literal("null");
    if (c == '[' || c == '{') {
      const char close = c == '[' ? ']' : '}';
      ++p_;
      skip_ws();
      if (peek() == close) {
        ++p_;
        return true;
      }
      for (;;) {
        skip_ws();
        if (close == '}') {
          if (peek() != '"') return fail("expected a member name (a string)");
          if (!parse_string(nullptr)) return false;
          skip_ws();
          if (peek() != ':') return fail("expected ':'");
          ++p_;
        }
        if (!parse_value(depth + 1)) return false;
        skip_ws();
        if (peek() == ',') {
          ++p_;
          continue;
        }
        if (peek() == close) {
          ++p_;
          return true;
        }
        return fail(std::string("expected ',' or '") + close + "'");
      }
    }
    return fail("expected a value");
  }

  const std::string& t_;
  std::size_t p_ = 0;
  std::string error_;
};

const json_member* find_member(const std::vector<json_member>& ms, const char* key) {
  const json_member* found = nullptr;
  for (const json_member& m : ms)
    if (m.key == key) found = &m;  // the last one wins, as most JSON readers do
  return found;
}

// An integer field in [lo, hi]; the message names the field.
bool get_int(const std::vector<json_member>& ms, const char* key, std::int64_t lo, std::int64_t hi,
             std::int64_t& out, std::string& error) {
  const json_member* m = find_member(ms, key);
  if (m == nullptr) {
    error = std::string("missing field \"") + key + "\"";
    return false;
  }
  const std::string range = std::to_string(lo) + ".." + std::to_string(hi);
  if (m->kind != json_member::number) {
    error = std::string("field \"") + key + "\" must be an integer in " + range;
    return false;
  }
  const std::string& s = m->text;
  std::size_t i = s[0] == '-' ? 1 : 0;
  bool integer = i < s.size() && s.size() - i <= 18;
  for (std::size_t k = i; k < s.size() && integer; ++k) integer = s[k] >= '0' && s[k] <= '9';
  std::int64_t v = 0;
  if (integer) {
    for (std::size_t k = i; k < s.size(); ++k) v = v * 10 + (s[k] - '0');
    if (i == 1) v = -v;
  }
  if (!integer || v < lo || v > hi) {
    error = std::string("field \"") + key + "\" must be an integer in " + range + ", found " + s;
    return false;
  }
  out = v;
  return true;
}

constexpr std::int64_t int32_lo = std::numeric_limits<std::int32_t>::min();
constexpr std::int64_t int32_hi = std::numeric_limits<std::int32_t>::max();

void put_be32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 24));
  out.push_back(static_cast<std::uint8_t>(v >> 16));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}

// A PNG chunk: length, type, data, CRC-32 over type and data.
void put_chunk(std::vector<std::uint8_t>& out, const char* type, const std::uint8_t* data, std::size_t size) {
  put_be32(out, static_cast<std::uint32_t>(size));
  const std::size_t type_at = out.size();
  out.insert(out.end(), type, type + 4);
  if (size > 0) out.insert(out.end(), data, data + size);
  put_be32(out, crc32(out.data() + type_at, size + 4));
}

// Appends the mm value of um exactly (3 decimals, trailing zeros removed).
void append_mm(std::string& s, std::int64_t um) {
  if (um < 0) {
    s.push_back('-');
    um = -um;
  }
  s += std::to_string(um / 1000);
  const std::int64_t frac = um % 1000;
  if (frac != 0) {
    char buf[8];
    std::snprintf(buf, sizeof buf, ".%03d", static_cast<int>(frac));
    std::string f(buf);
    while (f.back() == '0') f.pop_back();
    s += f;
  }
}

template <typename F>
void for_each_valid(const depth_map& map, F&& f) {
  for (std::int32_t j = 0; j < map.height_cells(); ++j) {
    const std::int32_t* row = map.row_ptr(j);
    for (std::int32_t i = 0; i < map.width_cells(); ++i)
      if (row[i] != depth_invalid_um) f(map.cell_x_um(i), map.cell_y_um(j), row[i]);
  }
}

}  // namespace

depth_map depth_map_data::view() noexcept {
  return depth_map(heights_um.empty() ? nullptr : heights_um.data(), width_cells, height_cells, width_cells,
                   dx_um, dy_um, x0_um, y0_um);
}

depth_map_data depth_map_data::copy_of(const depth_map& map) {
  depth_map_data d;
  d.width_cells = map.width_cells();
  d.height_cells = map.height_cells();
  d.dx_um = map.dx_um();
  d.dy_um = map.dy_um();
  d.x0_um = map.x0_um();
  d.y0_um = map.y0_um();
  d.heights_um.resize(static_cast<std::size_t>(d.width_cells) * static_cast<std::size_t>(d.height_cells));
  for (std::int32_t j = 0; j < map.height_cells(); ++j) {
    const std::int32_t* row = map.row_ptr(j);
    std::copy(row, row + map.width_cells(), d.heights_um.begin() + static_cast<std::ptrdiff_t>(j) * d.width_cells);
  }
  return d;
}

depth_encoding choose_depth_encoding(const depth_map& map) noexcept {
  std::int64_t lo = std::numeric_limits<std::int64_t>::max();
  std::int64_t hi = std::numeric_limits<std::int64_t>::min();
  for_each_valid(map, [&](std::int64_t, std::int64_t, std::int32_t z) {
    lo = z < lo ? z : lo;
    hi = z > hi ? z : hi;
  });
  depth_encoding e{};
  if (hi < lo) return e;  // no valid cell
  const std::int64_t range = hi - lo;
  e.z_scale_um = range <= 65534 ? 1 : (range + 65533) / 65534;
  e.z_offset_um = lo - e.z_scale_um;
  // Rounding to the nearest step: at most half a step off.
  e.max_error_um = e.z_scale_um / 2;
  return e;
}

outcome encode_depth_pgm(const depth_map& map, const depth_encoding& enc, std::vector<std::uint8_t>& out) {
  if (map.empty() || map.data() == nullptr) return outcome::failure(status::invalid_argument, "the depth map is empty");
  if (map.width_cells() > depth_map_max_side_cells || map.height_cells() > depth_map_max_side_cells)
    return outcome::failure(status::invalid_argument, "the depth map is larger than 32767 x 32767 cells");
  if (enc.z_scale_um < 1) return outcome::failure(status::invalid_argument, "z_scale_um must be >= 1");
  const std::int32_t w = map.width_cells();
  const std::int32_t h = map.height_cells();
  std::vector<std::uint16_t> samples(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (std::int32_t j = 0; j < h; ++j) {
    const std::int32_t* row = map.row_ptr(j);
    for (std::int32_t i = 0; i < w; ++i) {
      std::int64_t v = 0;
      if (row[i] != depth_invalid_um) {
        const std::int64_t num = static_cast<std::int64_t>(row[i]) - enc.z_offset_um;
        v = detail::div_round(num, enc.z_scale_um);
        if (num < 0 || v < 1 || v > 65535)
          return outcome::failure(status::bad_format, "height " + std::to_string(row[i]) + " um at cell (" + std::to_string(i) + ", " +
                                  std::to_string(j) + ") is outside the encoding's range");
      }
      samples[static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i)] =
          static_cast<std::uint16_t>(v);
    }
  }
  return encode_pgm(image_view<std::uint16_t>(samples.data(), w, h, w, 16), 65535, out);
}

std::string format_depth_json(const depth_map& map, const depth_encoding& enc) {
  json_writer w;
  w.begin_object()
      .field("format", depth_map_format_name)
      .field("version", depth_map_format_version)
      .field("image", depth_map_pgm_name)
      .field("width", map.width_cells())
      .field("height", map.height_cells())
      .field("dx_um", map.dx_um())
      .field("dy_um", map.dy_um())
      .field("x0_um", map.x0_um())
      .field("y0_um", map.y0_um())
      .field("z_offset_um", enc.z_offset_um)
      .field("z_scale_um", enc.z_scale_um)
      .field("invalid", 0)
      .end_object();
  return w.str();
}

outcome parse_depth_json(const std::string& text, depth_json_info& out) {
  std::vector<json_member> ms;
  json_reader r(text);
  if (!r.parse_top(ms)) return outcome::failure(status::bad_format, r.error());
  const json_member* fmt = find_member(ms, "format");
  if (fmt == nullptr) return outcome::failure(status::bad_format, "missing field \"format\"");
  if (fmt->kind != json_member::string || fmt->text != depth_map_format_name)
    return outcome::failure(status::bad_format, std::string("field \"format\" must be \"") + depth_map_format_name + "\"");
  std::string err;
  std::int64_t version = 0, w = 0, h = 0, dx = 0, dy = 0, x0 = 0, y0 = 0, off = 0, scale = 0, invalid = 0;
  if (!get_int(ms, "version", 0, 1000000, version, err)) return outcome::failure(status::bad_format, err);
  if (version != depth_map_format_version)
    return outcome::failure(status::unsupported, "unsupported version " + std::to_string(version) + " (this reader reads version " +
                            std::to_string(depth_map_format_version) + ")");
  if (!get_int(ms, "width", 1, depth_map_max_side_cells, w, err) ||
      !get_int(ms, "height", 1, depth_map_max_side_cells, h, err) || !get_int(ms, "dx_um", 1, int32_hi, dx, err) ||
      !get_int(ms, "dy_um", 1, int32_hi, dy, err) || !get_int(ms, "x0_um", int32_lo, int32_hi, x0, err) ||
      !get_int(ms, "y0_um", int32_lo, int32_hi, y0, err) ||
      !get_int(ms, "z_offset_um", int32_lo, int32_hi, off, err) ||
      !get_int(ms, "z_scale_um", 1, 65536, scale, err) || !get_int(ms, "invalid", 0, 0, invalid, err))
    return outcome::failure(status::bad_format, err);
  // Every sample 1..65535 must decode to a valid int32 height.
  if (off + scale <= int32_lo || off + 65535 * scale > int32_hi)
    return outcome::failure(status::invalid_argument, "z_offset_um + v * z_scale_um leaves the int32 range for v in 1..65535");
  out = depth_json_info{};
  if (const json_member* img = find_member(ms, "image")) {
    if (img->kind != json_member::string || img->text.empty() || img->text.find('/') != std::string::npos ||
        img->text.find('\\') != std::string::npos)
      return outcome::failure(status::bad_format, "field \"image\" must be a file name in the same directory");
    out.image = img->text;
  }
  out.width_cells = static_cast<std::int32_t>(w);
  out.height_cells = static_cast<std::int32_t>(h);
  out.dx_um = static_cast<std::int32_t>(dx);
  out.dy_um = static_cast<std::int32_t>(dy);
  out.x0_um = static_cast<std::int32_t>(x0);
  out.y0_um = static_cast<std::int32_t>(y0);
  out.encoding.z_offset_um = off;
  out.encoding.z_scale_um = scale;
  return outcome::success();
}

namespace {

outcome decode_with(const depth_json_info& info, const pgm_read_result& pgm, depth_map_data& out) {
  const std::string image = info.image;
  if (!pgm.ok()) return outcome::failure(pgm.code(), image + ": " + pgm.message);
  const pgm_image& img = pgm.image;
  if (img.maxval != 65535)
    return outcome::failure(status::bad_format, image + ": maxval " + std::to_string(img.maxval) +
                            ", expected a 16-bit depth image with maxval 65535");
  if (img.width_px != info.width_cells || img.height_px != info.height_cells)
    return outcome::failure(status::bad_format, image + ": " + std::to_string(img.width_px) + " x " + std::to_string(img.height_px) +
                            " cells, but " + depth_map_json_name + " says " + std::to_string(info.width_cells) +
                            " x " + std::to_string(info.height_cells));
  out = depth_map_data{};
  out.width_cells = info.width_cells;
  out.height_cells = info.height_cells;
  out.dx_um = info.dx_um;
  out.dy_um = info.dy_um;
  out.x0_um = info.x0_um;
  out.y0_um = info.y0_um;
  out.heights_um.resize(img.pixels16.size());
  for (std::size_t k = 0; k < img.pixels16.size(); ++k) {
    const std::uint16_t v = img.pixels16[k];
    out.heights_um[k] = v == 0 ? depth_invalid_um
                               : static_cast<std::int32_t>(info.encoding.z_offset_um + v * info.encoding.z_scale_um);
  }
  return outcome::success();
}

}  // namespace

outcome decode_depth_map(const std::string& json_text, const void* pgm, std::size_t pgm_size, depth_map_data& out) {
  depth_json_info info;
  outcome o = parse_depth_json(json_text, info);
  if (!o.ok()) return outcome::failure(o.code, std::string(depth_map_json_name) + ": " + o.error);
  return decode_with(info, read_pgm(pgm, pgm_size), out);
}

outcome write_bytes_file(const std::string& path, const void* data, std::size_t size) {
  errno = 0;
  std::unique_ptr<std::FILE, file_closer> f(std::fopen(path.c_str(), "wb"));
  if (!f) return outcome::failure(status::io_error, std::string("cannot create: ") + std::strerror(errno));
  const std::size_t put = size == 0 ? 0 : std::fwrite(data, 1, size, f.get());
  const bool flushed = std::fflush(f.get()) == 0;
  if (put != size || !flushed) return outcome::failure(status::io_error, std::string("write error: ") + std::strerror(errno));
  if (std::fclose(f.release()) != 0) return outcome::failure(status::io_error, std::string("write error: ") + std::strerror(errno));
  return outcome::success();
}

outcome write_depth_map_dir(const std::string& dir, const depth_map& map, depth_encoding* used) {
  const depth_encoding enc = choose_depth_encoding(map);
  std::vector<std::uint8_t> pgm;
  outcome o = encode_depth_pgm(map, enc, pgm);
  if (!o.ok()) return o;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return outcome::failure(status::io_error, dir + ": cannot create the directory: " + ec.message());
  const std::filesystem::path d(dir);
  const std::string pgm_path = (d / depth_map_pgm_name).string();
  o = write_bytes_file(pgm_path, pgm.data(), pgm.size());
  if (!o.ok()) return outcome::failure(o.code, pgm_path + ": " + o.error);
  const std::string json = format_depth_json(map, enc);
  const std::string json_path = (d / depth_map_json_name).string();
  o = write_bytes_file(json_path, json.data(), json.size());
  if (!o.ok()) return outcome::failure(o.code, json_path + ": " + o.error);
  if (used != nullptr) *used = enc;
  return outcome::success();
}

outcome read_depth_map_dir(const std::string& dir, depth_map_data& out) {
  const std::filesystem::path d(dir);
  std::string text, err;
  if (!read_whole_file((d / depth_map_json_name).string(), text, err))
    return outcome::failure(status::io_error, std::string(depth_map_json_name) + ": " + err);
  depth_json_info info;
  outcome o = parse_depth_json(text, info);
  if (!o.ok()) return outcome::failure(o.code, std::string(depth_map_json_name) + ": " + o.error);
  return decode_with(info, read_pgm_file((d / info.image).string()), out);
}

// --- Colour preview -----------------------------------------------------------------------

const std::array<std::array<std::uint8_t, 3>, 256>& viridis_table() noexcept {
  // matplotlib's viridis at 10 evenly spaced points (0, 1/9, ..., 1), interpolated linearly.
  static const std::array<std::array<std::uint8_t, 3>, 256> table = [] {
    constexpr std::uint8_t key[10][3] = {{0x44, 0x01, 0x54}, {0x48, 0x28, 0x78}, {0x3e, 0x49, 0x89},
                                         {0x31, 0x68, 0x8e}, {0x26, 0x82, 0x8e}, {0x1f, 0x9e, 0x89},
                                         {0x35, 0xb7, 0x79}, {0x6e, 0xce, 0x58}, {0xb5, 0xde, 0x2b},
                                         {0xfd, 0xe7, 0x25}};
    std::array<std::array<std::uint8_t, 3>, 256> t{};
    for (int i = 0; i < 256; ++i) {
      const double u = i / 255.0 * 9.0;
      int k = static_cast<int>(u);
      if (k > 8) k = 8;
      const double f = u - k;
      for (int c = 0; c < 3; ++c)
        t[static_cast<std::size_t>(i)][static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>(key[k][c] + f * (key[k + 1][c] - key[k][c]) + 0.5);
    }
    return t;
  }();
  return table;
}

std::uint32_t adler32(const std::uint8_t* data, std::size_t size) noexcept {
  std::uint32_t a = 1, b = 0;
  while (size > 0) {
    const std::size_t n = size < 5552 ? size : 5552;  // the largest block without overflow
    for (std::size_t i = 0; i < n; ++i) {
      a += data[i];
      b += a;
    }
    a %= 65521u;
    b %= 65521u;
    data += n;
    size -= n;
  }
  return (b << 16) | a;
}

outcome encode_depth_png(const depth_map& map, const depth_png_options& opt, std::vector<std::uint8_t>& out) {
  if (map.empty() || map.data() == nullptr) return outcome::failure(status::invalid_argument, "the depth map is empty");
  std::int64_t lo = opt.z_min_um, hi = opt.z_max_um;
  if (opt.auto_range) {
    lo = std::numeric_limits<std::int64_t>::max();
    hi = std::numeric_limits<std::int64_t>::min();
    for_each_valid(map, [&](std::int64_t, std::int64_t, std::int32_t z) {
      lo = z < lo ? z : lo;
      hi = z > hi ? z : hi;
    });
    if (hi < lo) lo = hi = 0;
  } else if (hi < lo) {
    return outcome::failure(status::invalid_argument, "the colour range's maximum is below its minimum");
  }
  const std::size_t w = static_cast<std::size_t>(map.width_cells());
  const std::size_t h = static_cast<std::size_t>(map.height_cells());
  if (static_cast<std::uint64_t>(h) * (1 + 3 * static_cast<std::uint64_t>(w)) > (std::uint64_t{1} << 32))
    return outcome::failure(status::invalid_argument, "the depth map is too large for a PNG preview (more than 4 GiB of pixels)");
  std::vector<std::uint8_t> rgb;
  rgb.reserve(3 * w * h);
  const auto& lut = viridis_table();
  const double span = static_cast<double>(hi - lo);
  for (std::int32_t j = 0; j < map.height_cells(); ++j) {
    const std::int32_t* row = map.row_ptr(j);
    for (std::int32_t i = 0; i < map.width_cells(); ++i) {
      if (row[i] == depth_invalid_um) {
        rgb.insert(rgb.end(), opt.invalid_rgb.begin(), opt.invalid_rgb.end());
        continue;
      }
      std::int64_t z = row[i];
      z = z < lo ? lo : (z > hi ? hi : z);
      const std::size_t idx = span > 0.0 ? static_cast<std::size_t>(static_cast<double>(z - lo) / span * 255.0 + 0.5) : 0;
      rgb.insert(rgb.end(), lut[idx].begin(), lut[idx].end());
    }
  }
  return encode_rgb_png(map.width_cells(), map.height_cells(), rgb.data(), out);
}

outcome encode_rgb_png(std::int32_t width_px, std::int32_t height_px, const std::uint8_t* rgb,
                       std::vector<std::uint8_t>& out) {
  if (width_px <= 0 || height_px <= 0 || rgb == nullptr)
    return outcome::failure(status::invalid_argument, "the image is empty");
  const std::uint64_t w = static_cast<std::uint64_t>(width_px);
  const std::uint64_t h = static_cast<std::uint64_t>(height_px);
  const std::uint64_t raw_size = h * (1 + 3 * w);
  if (raw_size > (std::uint64_t{1} << 32))
    return outcome::failure(status::invalid_argument, "the image is too large for a PNG (more than 4 GiB of pixels)");
  // The filtered scanlines (filter type 0 = none), then the zlib stream of stored blocks.
  std::vector<std::uint8_t> raw;
  raw.reserve(static_cast<std::size_t>(raw_size));
  for (std::uint64_t j = 0; j < h; ++j) {
    raw.push_back(0);
    const std::uint8_t* row = rgb + static_cast<std::size_t>(j * 3 * w);
    raw.insert(raw.end(), row, row + static_cast<std::size_t>(3 * w));
  }
  std::vector<std::uint8_t> z;
  z.reserve(raw.size() + raw.size() / 65535 * 5 + 16);
  z.push_back(0x78);  // CMF: deflate, 32 K window
  z.push_back(0x01);  // FLG: no dictionary, fastest; (0x78 * 256 + 0x01) % 31 == 0
  std::size_t pos = 0;
  do {
    const std::size_t n = raw.size() - pos < 65535 ? raw.size() - pos : 65535;
    const bool final_block = pos + n == raw.size();
    z.push_back(final_block ? 1 : 0);  // BFINAL, BTYPE = 00 (stored)
    z.push_back(static_cast<std::uint8_t>(n & 0xff));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n & 0xff));
    z.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xff));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos), raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
  } while (pos < raw.size());
  put_be32(z, adler32(raw.data(), raw.size()));

  static constexpr std::uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.insert(out.end(), signature, signature + 8);
  std::vector<std::uint8_t> ihdr;
  put_be32(ihdr, static_cast<std::uint32_t>(w));
  put_be32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.push_back(8);  // bit depth
  ihdr.push_back(2);  // colour type: RGB
  ihdr.push_back(0);  // compression: deflate
  ihdr.push_back(0);  // filter method 0
  ihdr.push_back(0);  // no interlace
  put_chunk(out, "IHDR", ihdr.data(), ihdr.size());
  constexpr std::size_t idat_max = std::size_t{1} << 20;  // IDAT chunks of at most 1 MiB
  for (std::size_t at = 0; at < z.size(); at += idat_max)
    put_chunk(out, "IDAT", z.data() + at, z.size() - at < idat_max ? z.size() - at : idat_max);
  put_chunk(out, "IEND", nullptr, 0);
  return outcome::success();
}

outcome write_depth_png_file(const std::string& path, const depth_map& map, const depth_png_options& opt) {
  std::vector<std::uint8_t> png;
  outcome o = encode_depth_png(map, opt, png);
  if (!o.ok()) return o;
  return write_bytes_file(path, png.data(), png.size());
}

outcome write_rgb_png_file(const std::string& path, std::int32_t width_px, std::int32_t height_px,
                           const std::uint8_t* rgb) {
  std::vector<std::uint8_t> png;
  outcome o = encode_rgb_png(width_px, height_px, rgb, png);
  if (!o.ok()) return o;
  return write_bytes_file(path, png.data(), png.size());
}

// --- Point clouds -------------------------------------------------------------------------

std::string format_depth_ply(const depth_map& map) {
  const std::int64_t n = map.empty() ? 0 : map.valid_count();
  std::string s = "ply\nformat ascii 1.0\ncomment ridgeline depth map, valid cells, mm\nelement vertex " +
                  std::to_string(n) + "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  if (n == 0) return s;
  for_each_valid(map, [&](std::int64_t x, std::int64_t y, std::int32_t z) {
    append_mm(s, x);
    s.push_back(' ');
    append_mm(s, y);
    s.push_back(' ');
    append_mm(s, z);
    s.push_back('\n');
  });
  return s;
}

std::string format_depth_csv(const depth_map& map) {
  std::string s = "x_mm,y_mm,z_mm\n";
  if (map.empty()) return s;
  for_each_valid(map, [&](std::int64_t x, std::int64_t y, std::int32_t z) {
    append_mm(s, x);
    s.push_back(',');
    append_mm(s, y);
    s.push_back(',');
    append_mm(s, z);
    s.push_back('\n');
  });
  return s;
}

outcome write_depth_ply_file(const std::string& path, const depth_map& map) {
  const std::string s = format_depth_ply(map);
  return write_bytes_file(path, s.data(), s.size());
}

outcome write_depth_csv_file(const std::string& path, const depth_map& map) {
  const std::string s = format_depth_csv(map);
  return write_bytes_file(path, s.data(), s.size());
}

}  // namespace ridgeline::io
