// ridgeline io library: the lights file (see lights_file.hpp), written with json_writer and
// read with the calibration files' strict JSON reader (json_reader.hpp, without its camera
// part, so no Eigen).
#include "ridgeline/io/lights_file.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#define RIDGELINE_IO_JSON_READER_NO_CAMERA
#include "json_reader.hpp"
#include "ridgeline/io/json_writer.hpp"

namespace ridgeline::io {

namespace {

using detail::json_parser;
using detail::json_value;
using detail::reader;
using photometric::channel_light;
using photometric::light_set;

outcome bad(const std::string& what) { return outcome::failure(status::bad_format, what); }

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// The rules of one light (lights_file.hpp), for the reader and the writer alike; `name` is
// the light's path ("lights[1]"). Empty when the light is good.
std::string check_light(const std::string& name, const double dir[3], double intensity, double backscatter,
                        double attenuation) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(dir[i])) return "field \"" + name + ".direction\"[" + std::to_string(i) + "] is not a finite number";
  const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  if (!(len > 0.0)) return "field \"" + name + ".direction\" is the zero vector";
  if (!(dir[2] < 0.0))
    return "field \"" + name + ".direction\" has z = " + num(dir[2]) +
           " >= 0: the vector towards the light must point back to the camera's side (negative z, camera frame "
           "X right, Y down, Z forward)";
  if (!std::isfinite(intensity) || !(intensity > 0.0))
    return "field \"" + name + ".intensity_dn\" must be a finite number > 0, got " + num(intensity);
  if (!std::isfinite(backscatter) || !(backscatter >= 0.0))
    return "field \"" + name + ".backscatter_dn\" must be a finite number >= 0, got " + num(backscatter);
  if (!std::isfinite(attenuation) || !(attenuation >= 0.0))
    return "field \"" + name + ".attenuation_per_mm\" must be a finite number >= 0, got " + num(attenuation);
  return {};
}

std::string check_working_distance(double d) {
  if (!std::isfinite(d) || !(d > 0.0)) return "field \"working_distance_mm\" must be a finite number > 0, got " + num(d);
  return {};
}

std::string check_crosstalk(const double c[3][3]) {
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(c[r][k]))
        return "field \"crosstalk\"[" + std::to_string(r) + "][" + std::to_string(k) + "] is not a finite number";
  for (int r = 0; r < 3; ++r)
    if (!(c[r][r] > 0.0))
      return "field \"crosstalk\"[" + std::to_string(r) + "][" + std::to_string(r) + "] is " + num(c[r][r]) +
             ": the diagonal must be > 0 (each channel sees its own light)";
  const double det = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) -
                     c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0]) +
                     c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]);
  if (!(std::fabs(det) > lights_min_crosstalk_det))
    return "field \"crosstalk\" is singular (det = " + num(det) + "): it cannot be inverted";
  return {};
}

bool is_identity(const float c[3][3]) {
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      if (c[r][k] != (r == k ? 1.0f : 0.0f)) return false;
  return true;
}

int channel_index(const std::string& s) {
  if (s == "r") return 0;
  if (s == "g") return 1;
  if (s == "b") return 2;
  return -1;
}

// A row of a JSON array of arrays as a member of a one-member object, so that reader::vector
// names it ("crosstalk[1]").
bool read_row(reader& r, const json_value& item, const std::string& key, double* out, std::size_t n) {
  json_value holder;
  holder.kind = json_value::object_v;
  holder.members.emplace_back(key, item);
  return r.vector(holder, "", key, out, n);
}

}  // namespace

outcome format_lights_json(const light_set& lights, std::string& out) {
  auto invalid = [](const std::string& what) { return outcome::failure(status::invalid_argument, what); };
  std::string e = check_working_distance(lights.working_distance_mm);
  if (!e.empty()) return invalid(e);
  for (int i = 0; i < rgb_channel_count; ++i) {
    const channel_light& l = lights.lights[i];
    const std::string name = "lights[" + std::to_string(i) + "]";
    if (static_cast<int>(l.channel) != i)
      return invalid(name + " is the light of channel \"" + to_string(l.channel) + "\"; light_set::lights[" +
                     std::to_string(i) + "] must be channel \"" + to_string(static_cast<rgb_channel>(i)) + "\"");
    const double dir[3] = {l.direction[0], l.direction[1], l.direction[2]};
    e = check_light(name, dir, l.intensity_dn, l.backscatter_dn, l.attenuation_per_mm);
    if (!e.empty()) return invalid(e);
  }
  double c[3][3];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) c[r][k] = lights.crosstalk[r][k];
  e = check_crosstalk(c);
  if (!e.empty()) return invalid(e);

  json_writer w;
  w.begin_object().field("format", lights_format_name).field("version", lights_format_version);
  w.key("working_distance_mm").g17(lights.working_distance_mm);
  w.key("lights").begin_array();
  for (int i = 0; i < rgb_channel_count; ++i) {
    const channel_light& l = lights.lights[i];
    w.begin_object(true).field("channel", to_string(l.channel));
    w.key("direction").begin_array(true).g17(l.direction[0]).g17(l.direction[1]).g17(l.direction[2]).end_array();
    w.key("intensity_dn").g17(l.intensity_dn);
    w.key("backscatter_dn").g17(l.backscatter_dn);
    w.key("attenuation_per_mm").g17(l.attenuation_per_mm);
    w.end_object();
  }
  w.end_array();
  if (!is_identity(lights.crosstalk)) {
    w.key("crosstalk").begin_array();
    for (int r = 0; r < 3; ++r) {
      w.begin_array(true);
      for (int k = 0; k < 3; ++k) w.g17(lights.crosstalk[r][k]);
      w.end_array();
    }
    w.end_array();
  }
  w.end_object();
  out = w.str();
  return outcome::success();
}

outcome parse_lights_json(const std::string& text, light_set& out) {
  json_value root;
  json_parser p(text);
  if (!p.parse(root)) return bad(p.error());
  if (root.kind != json_value::object_v) return bad("not a lights file: the document is not a JSON object");
  const json_value* fmt = root.find("format");
  if (fmt == nullptr || fmt->kind != json_value::string_v || fmt->text != lights_format_name) {
    std::string what = std::string("not a lights file: \"format\" must be \"") + lights_format_name + "\"";
    if (fmt != nullptr && fmt->kind == json_value::string_v) what += ", got \"" + fmt->text + "\"";
    return bad(what);
  }
  reader r;
  double version = 0.0;
  if (!r.number(root, "", "version", version)) return bad(r.error);
  if (version != std::floor(version) || version < 1.0) return bad("field \"version\" must be a positive integer");
  if (version != lights_format_version)
    return outcome::failure(status::unsupported, "unsupported version " + num(version) + " (this tool reads version " +
                                                     std::to_string(lights_format_version) + ")");
  light_set s;
  double d = 0.0;
  if (!r.number(root, "", "working_distance_mm", d)) return bad(r.error);
  std::string e = check_working_distance(d);
  if (!e.empty()) return bad(e);
  s.working_distance_mm = static_cast<float>(d);

  const json_value* arr = r.member(root, "", "lights", json_value::array_v, "an array of 3 lights");
  if (arr == nullptr) return bad(r.error);
  if (arr->items.size() != 3)
    return bad("field \"lights\" must hold 3 lights (one per channel r, g, b), not " + std::to_string(arr->items.size()));
  bool seen[3] = {false, false, false};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string name = "lights[" + std::to_string(i) + "]";
    const json_value& o = arr->items[i];
    if (o.kind != json_value::object_v) return bad("field \"" + name + "\" must be an object");
    const json_value* ch = r.member(o, name, "channel", json_value::string_v, "a string (\"r\", \"g\" or \"b\")");
    if (ch == nullptr) return bad(r.error);
    const int c = channel_index(ch->text);
    if (c < 0) return bad("field \"" + name + ".channel\" is \"" + ch->text + "\": it must be \"r\", \"g\" or \"b\"");
    if (seen[c]) return bad("field \"" + name + ".channel\": channel \"" + ch->text + "\" has a light already");
    seen[c] = true;
    double dir[3], intensity = 0.0, backscatter = 0.0, attenuation = 0.0;
    if (!r.vector(o, name, "direction", dir, 3) || !r.number(o, name, "intensity_dn", intensity) ||
        !r.number(o, name, "backscatter_dn", backscatter))
      return bad(r.error);
    if (o.find("attenuation_per_mm") != nullptr && !r.number(o, name, "attenuation_per_mm", attenuation))
      return bad(r.error);
    e = check_light(name, dir, intensity, backscatter, attenuation);
    if (!e.empty()) return bad(e);
    const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    channel_light& l = s.lights[c];
    l.channel = static_cast<rgb_channel>(c);
    for (int k = 0; k < 3; ++k) l.direction[k] = static_cast<float>(dir[k] / len);
    l.intensity_dn = static_cast<float>(intensity);
    l.backscatter_dn = static_cast<float>(backscatter);
    l.attenuation_per_mm = static_cast<float>(attenuation);
  }
  // Three distinct channels among three lights: every channel has one.

  if (const json_value* ct = root.find("crosstalk")) {
    if (ct->kind != json_value::array_v || ct->items.size() != 3)
      return bad("field \"crosstalk\" must be an array of 3 rows of 3 numbers");
    double c[3][3];
    for (int row = 0; row < 3; ++row)
      if (!read_row(r, ct->items[static_cast<std::size_t>(row)], "crosstalk[" + std::to_string(row) + "]", c[row], 3))
        return bad(r.error);
    e = check_crosstalk(c);
    if (!e.empty()) return bad(e);
    for (int row = 0; row < 3; ++row)
      for (int k = 0; k < 3; ++k) s.crosstalk[row][k] = static_cast<float>(c[row][k]);
  }
  out = s;
  return outcome::success();
}

outcome write_lights_file(const std::string& path, const light_set& lights) {
  std::string text;
  const outcome o = format_lights_json(lights, text);
  if (!o.ok()) return outcome::failure(o.code, path + ": " + o.error);
  return detail::write_whole(path, text.data(), text.size());
}

outcome read_lights_file(const std::string& path, light_set& out) {
  std::string text;
  const outcome o = detail::read_whole(path, text);
  if (!o.ok()) return o;
  if (text.empty()) return outcome::failure(status::truncated, path + ": empty file");
  const outcome p = parse_lights_json(text, out);
  if (!p.ok()) return outcome::failure(p.code, path + ": " + p.error);
  return outcome::success();
}

}  // namespace ridgeline::io
