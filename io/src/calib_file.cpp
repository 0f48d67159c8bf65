// ridgeline io library: the calibration file (see calib_file.hpp): a JSON writer and a small
// strict JSON parser (RFC 8259: objects, arrays, strings, numbers, true, false, null; no
// comments, no trailing commas, no duplicate keys).
#include "ridgeline/io/calib_file.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>

#include <Eigen/LU>

#include "ridgeline/calib/calib_blob.hpp"
#include "ridgeline/io/json_writer.hpp"

namespace ridgeline::io {

namespace {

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

outcome read_whole(const std::string& path, std::string& text) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return outcome::failure(status::io_error, path + ": cannot open the file: " + std::strerror(errno));
  text.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  if (f.bad()) return outcome::failure(status::io_error, path + ": read error");
  return outcome::success();
}

outcome write_whole(const std::string& path, const void* data, std::size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return outcome::failure(status::io_error, path + ": cannot create the file: " + std::strerror(errno));
  const bool written = std::fwrite(data, 1, n, f) == n;
  if (std::fclose(f) != 0 || !written) return outcome::failure(status::io_error, path + ": write error");
  return outcome::success();
}

}  // namespace

outcome format_calibration_json(const calibration_file& f, std::string& out) {
  const calib::sensor_calibration& c = f.cal;
  json_writer w;
  bool finite = true;
  auto num = [&](double v) {
    if (!std::isfinite(v)) finite = false;
    w.g17(v);
  };
  auto vec3 = [&](const Eigen::Vector3d& v) {
    w.begin_array(true);
    for (int i = 0; i < 3; ++i) num(v(i));
    w.end_array();
  };
  w.begin_object()
      .field("format", calibration_format_name)
      .field("version", calibration_format_version)
      .key("image")
      .begin_object(true)
      .field("width_px", c.image_width_px)
      .field("height_px", c.image_height_px)
      .end_object();
  w.key("camera").begin_object();
  const std::pair<const char*, double> cam[] = {{"fx_px", c.camera.fx_px}, {"fy_px", c.camera.fy_px},
                                                {"cx_px", c.camera.cx_px}, {"cy_px", c.camera.cy_px},
                                                {"k1", c.camera.k1},       {"k2", c.camera.k2},
                                                {"k3", c.camera.k3},       {"p1", c.camera.p1},
                                                {"p2", c.camera.p2}};
  for (const auto& m : cam) {
    w.key(m.first);
    num(m.second);
  }
  w.end_object().field("world_frame", calib::to_string(f.frame));
  w.key("world_to_camera").begin_object().key("R").begin_array();
  for (int r = 0; r < 3; ++r) {
    w.begin_array(true);
    for (int k = 0; k < 3; ++k) num(c.world_to_camera.R(r, k));
    w.end_array();
  }
  w.end_array().key("t_mm");
  vec3(c.world_to_camera.t_mm);
  w.end_object();
  w.key("laser_plane_camera").begin_object(true).key("n");
  vec3(c.laser_in_camera.n);
  w.key("d_mm");
  num(c.laser_in_camera.d_mm);
  w.end_object().field("method", f.method).key("report").begin_object();
  for (const auto& fig : f.figures) {
    w.key(fig.first);
    num(fig.second);
  }
  for (const auto& note : f.notes) w.field(note.first, note.second);
  if (!f.parameters.empty()) {
    w.key("parameters").begin_object();
    for (const auto& p : f.parameters) {
      w.key(p.name).begin_object(true).key("value");
      num(p.value);
      w.key("sigma");
      if (std::isnan(p.sigma)) w.null();  // not determined by the data
      else num(p.sigma);
      w.end_object();
    }
    w.end_object();
  }
  w.end_object().end_object();
  if (!finite) return outcome::failure(status::bad_format, "a calibration value is not a finite number");
  out = w.str();
  return outcome::success();
}

outcome parse_calibration_json(const std::string& text, calibration_file& out) {
  json_value root;
  json_parser p(text);
  if (!p.parse(root)) return outcome::failure(status::bad_format, p.error());
  if (root.kind != json_value::object_v) return outcome::failure(status::bad_format, "not a calibration file: the document is not a JSON object");
  const json_value* fmt = root.find("format");
  if (fmt == nullptr || fmt->kind != json_value::string_v || fmt->text != calibration_format_name)
    return outcome::failure(status::bad_format, std::string("not a calibration file: \"format\" must be \"") + calibration_format_name + "\"");
  reader r;
  double version = 0.0;
  if (!r.number(root, "", "version", version)) return outcome::failure(status::bad_format, r.error);
  if (version != std::floor(version) || version < 1.0)
    return outcome::failure(status::bad_format, "field \"version\" must be a positive integer");
  if (version != calibration_format_version)
    return outcome::failure(status::unsupported, "unsupported version " + std::to_string(static_cast<long long>(version)) +
                            " (this tool reads version " + std::to_string(calibration_format_version) + ")");
  calibration_file f;
  calib::sensor_calibration& c = f.cal;
  const json_value* img = r.member(root, "", "image", json_value::object_v, "an object");
  if (img == nullptr) return outcome::failure(status::bad_format, r.error);
  double w = 0.0, h = 0.0;
  if (!r.number(*img, "image", "width_px", w) || !r.number(*img, "image", "height_px", h)) return outcome::failure(status::bad_format, r.error);
  if (w != std::floor(w) || h != std::floor(h) || w < 1 || h < 1 || w > 65535 || h > 65535)
    return outcome::failure(status::bad_format, "\"image\": width_px and height_px must be integers in 1..65535");
  c.image_width_px = static_cast<std::int32_t>(w);
  c.image_height_px = static_cast<std::int32_t>(h);
  const json_value* cam = r.member(root, "", "camera", json_value::object_v, "an object");
  if (cam == nullptr) return outcome::failure(status::bad_format, r.error);
  double* cams[] = {&c.camera.fx_px, &c.camera.fy_px, &c.camera.cx_px, &c.camera.cy_px, &c.camera.k1,
                    &c.camera.k2,    &c.camera.k3,    &c.camera.p1,    &c.camera.p2};
  const char* cam_names[] = {"fx_px", "fy_px", "cx_px", "cy_px", "k1", "k2", "k3", "p1", "p2"};
  for (int i = 0; i < 9; ++i)
    if (!r.number(*cam, "camera", cam_names[i], *cams[i])) return outcome::failure(status::bad_format, r.error);
  if (!(c.camera.fx_px > 0.0) || !(c.camera.fy_px > 0.0))
    return outcome::failure(status::bad_format, "\"camera\": fx_px and fy_px must be positive");
  // Optional: every file before it was in the board frame.
  if (const json_value* fr = root.find("world_frame")) {
    if (fr->kind != json_value::string_v || fr->text.find('\0') != std::string::npos ||
        !calib::output_frame_from_string(fr->text.c_str(), f.frame))
      return outcome::failure(status::bad_format, "field \"world_frame\" must be \"board\" or \"profiler\"");
  }
  const json_value* wc = r.member(root, "", "world_to_camera", json_value::object_v, "an object");
  if (wc == nullptr) return outcome::failure(status::bad_format, r.error);
  const json_value* R = r.member(*wc, "world_to_camera", "R", json_value::array_v, "an array of 3 rows");
  if (R == nullptr) return outcome::failure(status::bad_format, r.error);
  if (R->items.size() != 3) return outcome::failure(status::bad_format, "field \"world_to_camera.R\" must hold 3 rows");
  for (int row = 0; row < 3; ++row) {
    json_value holder;
    holder.kind = json_value::object_v;
    holder.members.emplace_back("R[" + std::to_string(row) + "]", R->items[static_cast<std::size_t>(row)]);
    double v[3];
    if (!r.vector(holder, "world_to_camera", "R[" + std::to_string(row) + "]", v, 3)) return outcome::failure(status::bad_format, r.error);
    for (int k = 0; k < 3; ++k) c.world_to_camera.R(row, k) = v[k];
  }
  const Eigen::Matrix3d& M = c.world_to_camera.R;
  const double orth = (M.transpose() * M - Eigen::Matrix3d::Identity()).norm();
  if (!(orth <= 1e-6) || !(M.determinant() > 0.0))
    return outcome::failure(status::bad_format, "field \"world_to_camera.R\" is not a rotation (|R^T R - I| = " + std::to_string(orth) +
                            ", det = " + std::to_string(M.determinant()) + "; tolerance 1e-6)");
  double t[3];
  if (!r.vector(*wc, "world_to_camera", "t_mm", t, 3)) return outcome::failure(status::bad_format, r.error);
  c.world_to_camera.t_mm = Eigen::Vector3d(t[0], t[1], t[2]);
  const json_value* lp = r.member(root, "", "laser_plane_camera", json_value::object_v, "an object");
  if (lp == nullptr) return outcome::failure(status::bad_format, r.error);
  double n[3];
  if (!r.vector(*lp, "laser_plane_camera", "n", n, 3) || !r.number(*lp, "laser_plane_camera", "d_mm", c.laser_in_camera.d_mm))
    return outcome::failure(status::bad_format, r.error);
  c.laser_in_camera.n = Eigen::Vector3d(n[0], n[1], n[2]);
  if (!(std::fabs(c.laser_in_camera.n.norm() - 1.0) <= 1e-6))
    return outcome::failure(status::bad_format, "field \"laser_plane_camera.n\" is not a unit vector (tolerance 1e-6)");
  const json_value* method = r.member(root, "", "method", json_value::string_v, "a string");
  if (method == nullptr) return outcome::failure(status::bad_format, r.error);
  if (method->text != "auto" && method->text != "two-step" && method->text != "truth")
    return outcome::failure(status::bad_format, "field \"method\" must be \"auto\", \"two-step\" or \"truth\", got \"" + method->text + "\"");
  f.method = method->text;
  const json_value* rep = r.member(root, "", "report", json_value::object_v, "an object");
  if (rep == nullptr) return outcome::failure(status::bad_format, r.error);
  for (const auto& m : rep->members) {
    if (m.first == "parameters" && m.second.kind == json_value::object_v) {
      for (const auto& pm : m.second.members) {
        calib_parameter cp;
        cp.name = pm.first;
        const json_value* sg = pm.second.kind == json_value::object_v ? pm.second.find("sigma") : nullptr;
        const bool null_sigma = sg != nullptr && sg->kind == json_value::null_v;
        if (null_sigma) cp.sigma = std::nan("");
        if (pm.second.kind != json_value::object_v ||
            !r.number(pm.second, "report.parameters." + pm.first, "value", cp.value) ||
            (!null_sigma && !r.number(pm.second, "report.parameters." + pm.first, "sigma", cp.sigma)))
          return outcome::failure(status::bad_format, r.error.empty() ? "field \"report.parameters." + pm.first + "\" must be an object" : r.error);
        f.parameters.push_back(cp);
      }
    } else if (m.second.kind == json_value::number_v) {
      f.figures.emplace_back(m.first, m.second.number);
    } else if (m.second.kind == json_value::string_v) {
      f.notes.emplace_back(m.first, m.second.text);
    }  // other report entries are kept by nobody: the report is for people
  }
  out = std::move(f);
  return outcome::success();
}

outcome write_calibration_json_file(const std::string& path, const calibration_file& f) {
  std::string text;
  const outcome o = format_calibration_json(f, text);
  if (!o.ok()) return outcome::failure(o.code, path + ": " + o.error);
  return write_whole(path, text.data(), text.size());
}

outcome write_calibration_blob_file(const std::string& path, const calib::sensor_calibration& cal) {
  std::uint8_t blob[calib::calibration_blob_bytes];
  const calib::blob_result r = calib::write_calibration_blob(cal, blob, sizeof blob);
  if (!r.ok()) return outcome::failure(status::invalid_argument, path + ": " + calib::to_string(r.issue));
  return write_whole(path, blob, r.bytes);
}

outcome read_calibration_file(const std::string& path, calibration_file& out) {
  std::string text;
  const outcome o = read_whole(path, text);
  if (!o.ok()) return o;
  if (text.empty()) return outcome::failure(status::truncated, path + ": empty file");
  if (text.size() >= 4 && std::memcmp(text.data(), calib::blob_magic, 4) == 0) {
    calibration_file f;
    const calib::blob_result r = calib::read_calibration_blob(reinterpret_cast<const std::uint8_t*>(text.data()),
                                                              text.size(), f.cal);
    if (!r.ok()) return outcome::failure(status::bad_format, path + ": calibration blob: " + calib::to_string(r.issue));
    f.method = "blob";
    out = std::move(f);
    return outcome::success();
  }
  const outcome p = parse_calibration_json(text, out);
  if (!p.ok()) return outcome::failure(status::bad_format, path + ": " + p.error);
  return outcome::success();
}

}  // namespace ridgeline::io
