// ridgeline io library, internal (not installed): the strict JSON reader of the calibration
// files (RFC 8259: objects, arrays, strings, numbers, true, false, null; no comments, no trailing
// commas, no duplicate keys), the checked field access that names the field in its errors, the
// "image" / "camera" objects that the calibration file and the stereo calibration file share,
// and whole-file reading and writing. Used by calib_file.cpp and stereo_file.cpp, and without
// the image / camera part (which needs Eigen: define RIDGELINE_IO_JSON_READER_NO_CAMERA before
// including) by lights_file.cpp.
#ifndef RIDGELINE_IO_SRC_JSON_READER_HPP
#define RIDGELINE_IO_SRC_JSON_READER_HPP

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#ifndef RIDGELINE_IO_JSON_READER_NO_CAMERA
#include "ridgeline/calib/types.hpp"
#endif
#include "ridgeline/io/json_writer.hpp"
#include "ridgeline/io/outcome.hpp"

namespace ridgeline::io::detail {

// ---------------------------------------------------------------- JSON values and parser

struct json_value {
  enum kind_t { null_v, bool_v, number_v, string_v, array_v, object_v } kind = null_v;
  bool boolean = false;
  double number = 0.0;
  std::string text;
  std::vector<json_value> items;
  std::vector<std::pair<std::string, json_value>> members;

  const json_value* find(const std::string& key) const {
    for (const auto& m : members)
      if (m.first == key) return &m.second;
    return nullptr;
  }
};

class json_parser {
 public:
  explicit json_parser(const std::string& s) : s_(s) {}

  bool parse(json_value& v) {
    skip_ws();
    if (!value(v, 0)) return false;
    skip_ws();
    if (pos_ != s_.size()) return fail("unexpected text after the JSON document");
    return true;
  }
  const std::string& error() const { return error_; }

 private:
  const std::string& s_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1, col_ = 1;
  std::string error_;

  bool fail(const std::string& what) {
    if (pos_ >= s_.size())
      error_ = "line " + std::to_string(line_) + ", column " + std::to_string(col_) +
               ": unexpected end of file (truncated?): " + what;
    else
      error_ = "line " + std::to_string(line_) + ", column " + std::to_string(col_) + ": " + what;
    return false;
  }
  void advance() {
    if (s_[pos_] == '\n') {
      ++line_;
      col_ = 1;
    } else {
      ++col_;
    }
    ++pos_;
  }
  void skip_ws() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
      advance();
  }
  bool literal(const char* word) {
    const std::size_t n = std::strlen(word);
    for (std::size_t i = 0; i < n; ++i) {
      if (pos_ >= s_.size() || s_[pos_] != word[i]) return fail(std::string("expected '") + word + "'");
      advance();
    }
    return true;
  }
  bool value(json_value& v, int depth) {
    if (depth > 64) return fail("nesting deeper than 64 levels");
    if (pos_ >= s_.size()) return fail("expected a value");
    const char c = s_[pos_];
    if (c == '{') return object(v, depth);
    if (c == '[') return array(v, depth);
    if (c == '"') {
      v.kind = json_value::string_v;
      return string(v.text);
    }
    if (c == 't') { v.kind = json_value::bool_v; v.boolean = true; return literal("true"); }
    if (c == 'f') { v.kind = json_value::bool_v; v.boolean = false; return literal("false"); }
    if (c == 'n') { v.kind = json_value::null_v; return literal("null"); }
    if (c == '-' || (c >= '0' && c <= '9')) return number(v);
    return fail(std::string("unexpected character '") + c + "', expected a value");
  }
  bool digits() {
    if (pos_ >= s_.size() || s_[pos_] < '0' || s_[pos_] > '9') return fail("expected a digit");
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') advance();
    return true;
  }
  bool number(json_value& v) {
    const std::size_t start = pos_;
    if (s_[pos_] == '-') advance();
    if (pos_ < s_.size() && s_[pos_] == '0') {
      advance();
      if (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') return fail("leading zero in a number");
    } else if (!digits()) {
      return false;
    }
    if (pos_ < s_.size() && s_[pos_] == '.') {
      advance();
      if (!digits()) return false;
    }
    if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      advance();
      if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) advance();
      if (!digits()) return false;
    }
    const std::string token = s_.substr(start, pos_ - start);
    errno = 0;
    char* end = nullptr;
    const double d = std::strtod(token.c_str(), &end);
    if (end != token.c_str() + token.size()) return fail("bad number '" + token + "'");
    if (errno == ERANGE && std::isinf(d)) return fail("number out of range '" + token + "'");
    v.kind = json_value::number_v;
    v.number = d;
    return true;
  }
  bool string(std::string& out) {
    advance();  // the opening quote
    out.clear();
    for (;;) {
      if (pos_ >= s_.size()) return fail("unterminated string");
      const char c = s_[pos_];
      if (c == '"') {
        advance();
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) return fail("control character in a string");
      if (c == '\\') {
        advance();
        if (pos_ >= s_.size()) return fail("unterminated string");
        const char e = s_[pos_];
        const char* from = "\"\\/bfnrt";
        const char* to = "\"\\/\b\f\n\r\t";
        const char* k = std::strchr(from, e);
        if (e == 'u') {
          advance();
          unsigned cp = 0;
          for (int i = 0; i < 4; ++i) {
            if (pos_ >= s_.size() || !std::isxdigit(static_cast<unsigned char>(s_[pos_])))
              return fail("bad \\u escape");
            const char h = s_[pos_];
            cp = cp * 16 + static_cast<unsigned>(h <= '9' ? h - '0' : (h | 0x20) - 'a' + 10);
            advance();
          }
          // Basic Multilingual Plane only, as UTF-8 (surrogates kept as they come).
          if (cp < 0x80) out.push_back(static_cast<char>(cp));
          else if (cp < 0x800) { out.push_back(static_cast<char>(0xC0 | (cp >> 6))); out.push_back(static_cast<char>(0x80 | (cp & 0x3F))); }
          else { out.push_back(static_cast<char>(0xE0 | (cp >> 12))); out.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F))); out.push_back(static_cast<char>(0x80 | (cp & 0x3F))); }
          continue;
        }
        if (k == nullptr || e == '\0') return fail(std::string("bad escape '\\") + e + "'");
        out.push_back(to[k - from]);
        advance();
        continue;
      }
      out.push_back(c);
      advance();
    }
  }
  bool array(json_value& v, int depth) {
    v.kind = json_value::array_v;
    advance();
    skip_ws();
    if (pos_ < s_.size() && s_[pos_] == ']') { advance(); return true; }
    for (;;) {
      json_value item;
      skip_ws();
      if (!value(item, depth + 1)) return false;
      v.items.push_back(std::move(item));
      skip_ws();
      if (pos_ >= s_.size()) return fail("expected ',' or ']'");
      if (s_[pos_] == ',') { advance(); continue; }
      if (s_[pos_] == ']') { advance(); return true; }
      return fail(std::string("expected ',' or ']', found '") + s_[pos_] + "'");
    }
  }
  bool object(json_value& v, int depth) {
    v.kind = json_value::object_v;
    advance();
    skip_ws();
    if (pos_ < s_.size() && s_[pos_] == '}') { advance(); return true; }
    for (;;) {
      skip_ws();
      if (pos_ >= s_.size() || s_[pos_] != '"') return fail("expected a key string");
      std::string key;
      if (!string(key)) return false;
      if (v.find(key) != nullptr) return fail("duplicate key \"" + key + "\"");
      skip_ws();
      if (pos_ >= s_.size() || s_[pos_] != ':') return fail("expected ':'");
      advance();
      skip_ws();
      json_value item;
      if (!value(item, depth + 1)) return false;
      v.members.emplace_back(std::move(key), std::move(item));
      skip_ws();
      if (pos_ >= s_.size()) return fail("expected ',' or '}'");
      if (s_[pos_] == ',') { advance(); continue; }
      if (s_[pos_] == '}') { advance(); return true; }
      return fail(std::string("expected ',' or '}', found '") + s_[pos_] + "'");
    }
  }
};

// ---------------------------------------------------------------- field access

struct reader {
  std::string error;

  const json_value* member(const json_value& obj, const std::string& path, const std::string& key,
                           json_value::kind_t kind, const char* kind_name) {
    const std::string full = path.empty() ? key : path + "." + key;
    const json_value* v = obj.find(key);
    if (v == nullptr) {
      error = "missing field \"" + full + "\"";
      return nullptr;
    }
    if (v->kind != kind) {
      error = "field \"" + full + "\" must be " + kind_name;
      return nullptr;
    }
    return v;
  }
  bool number(const json_value& obj, const std::string& path, const std::string& key, double& out) {
    const json_value* v = member(obj, path, key, json_value::number_v, "a number");
    if (v == nullptr) return false;
    if (!std::isfinite(v->number)) {
      error = "field \"" + (path.empty() ? key : path + "." + key) + "\" is not a finite number";
      return false;
    }
    out = v->number;
    return true;
  }
  bool vector(const json_value& obj, const std::string& path, const std::string& key, double* out, std::size_t n) {
    const json_value* v = member(obj, path, key, json_value::array_v, "an array of numbers");
    if (v == nullptr) return false;
    const std::string full = path.empty() ? key : path + "." + key;
    if (v->items.size() != n) {
      error = "field \"" + full + "\" must hold " + std::to_string(n) + " numbers";
      return false;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (v->items[i].kind != json_value::number_v || !std::isfinite(v->items[i].number)) {
        error = "field \"" + full + "\"[" + std::to_string(i) + "] is not a finite number";
        return false;
      }
      out[i] = v->items[i].number;
    }
    return true;
  }
};

inline outcome read_whole(const std::string& path, std::string& text) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return outcome::failure(status::io_error, path + ": cannot open the file: " + std::strerror(errno));
  text.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  if (f.bad()) return outcome::failure(status::io_error, path + ": read error");
  return outcome::success();
}

inline outcome write_whole(const std::string& path, const void* data, std::size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return outcome::failure(status::io_error, path + ": cannot create the file: " + std::strerror(errno));
  const bool written = std::fwrite(data, 1, n, f) == n;
  if (std::fclose(f) != 0 || !written) return outcome::failure(status::io_error, path + ": write error");
  return outcome::success();
}

#ifndef RIDGELINE_IO_JSON_READER_NO_CAMERA
// ---------------------------------------------------------------- image and camera objects

/// Reads parent.image {width_px, height_px} and parent.camera {fx_px, ..., p2}; `path` names
/// the parent in errors ("" for the document itself, "left" for the stereo file's left camera).
/// False with r.error set on a missing or non-numeric field, a size that is not an integer in
/// 1..65535, or a focal length <= 0.
inline bool read_image_camera(reader& r, const json_value& parent, const std::string& path, std::int32_t& width_px,
                              std::int32_t& height_px, calib::camera_intrinsics& cam) {
  const std::string image_path = path.empty() ? "image" : path + ".image";
  const std::string camera_path = path.empty() ? "camera" : path + ".camera";
  const json_value* img = r.member(parent, path, "image", json_value::object_v, "an object");
  if (img == nullptr) return false;
  double w = 0.0, h = 0.0;
  if (!r.number(*img, image_path, "width_px", w) || !r.number(*img, image_path, "height_px", h)) return false;
  if (w != std::floor(w) || h != std::floor(h) || w < 1 || h < 1 || w > 65535 || h > 65535) {
    r.error = "\"" + image_path + "\": width_px and height_px must be integers in 1..65535";
    return false;
  }
  const json_value* c = r.member(parent, path, "camera", json_value::object_v, "an object");
  if (c == nullptr) return false;
  calib::camera_intrinsics k;
  double* fields[] = {&k.fx_px, &k.fy_px, &k.cx_px, &k.cy_px, &k.k1, &k.k2, &k.k3, &k.p1, &k.p2};
  const char* names[] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1", "k2", "k3", "p1", "p2"};
  for (int i = 0; i < 9; ++i)
    if (!r.number(*c, camera_path, names[i], *fields[i])) return false;
  if (!(k.fx_px > 0.0) || !(k.fy_px > 0.0)) {
    r.error = "\"" + camera_path + "\": fx_px and fy_px must be positive";
    return false;
  }
  width_px = static_cast<std::int32_t>(w);
  height_px = static_cast<std::int32_t>(h);
  cam = k;
  return true;
}

/// Writes the members "image" and "camera" into the open object of w (numbers as %.17g, so
/// they read back bit for bit); false when a camera value is not finite.
inline bool write_image_camera(json_writer& w, std::int32_t width_px, std::int32_t height_px,
                               const calib::camera_intrinsics& k) {
  w.key("image").begin_object(true).field("width_px", width_px).field("height_px", height_px).end_object();
  w.key("camera").begin_object();
  const std::pair<const char*, double> cam[] = {{"fx_px", k.fx_px}, {"fy_px", k.fy_px}, {"cx_px", k.cx_px},
                                                {"cy_px", k.cy_px}, {"k1", k.k1},       {"k2", k.k2},
                                                {"k3", k.k3},       {"p1", k.p1},       {"p2", k.p2}};
  bool finite = true;
  for (const auto& m : cam) {
    if (!std::isfinite(m.second)) finite = false;
    w.key(m.first).g17(m.second);
  }
  w.end_object();
  return finite;
}

#endif  // RIDGELINE_IO_JSON_READER_NO_CAMERA

}  // namespace ridgeline::io::detail

#endif  // RIDGELINE_IO_SRC_JSON_READER_HPP
