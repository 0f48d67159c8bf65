// ridgeline io library: the calibration file (see calib_file.hpp), written with json_writer and
// read with the strict JSON reader of json_reader.hpp (shared with stereo_file.cpp).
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
#include "json_reader.hpp"

namespace ridgeline::io {

namespace {

using detail::json_parser;
using detail::json_value;
using detail::read_whole;
using detail::reader;
using detail::write_whole;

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
      .field("version", calibration_format_version);
  if (!detail::write_image_camera(w, c.image_width_px, c.image_height_px, c.camera)) finite = false;
  w.field("world_frame", calib::to_string(f.frame));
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
  if (!detail::read_image_camera(r, root, "", c.image_width_px, c.image_height_px, c.camera))
    return outcome::failure(status::bad_format, r.error);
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
