// ridgeline io library: the stereo calibration file (see stereo_file.hpp), written with
// json_writer and read with the calibration file's strict JSON reader (json_reader.hpp).
#include "ridgeline/io/stereo_file.hpp"

#include <cmath>
#include <string>

#include <Eigen/LU>

#include "json_reader.hpp"
#include "ridgeline/io/json_writer.hpp"

namespace ridgeline::io {

namespace {

using detail::json_parser;
using detail::json_value;
using detail::reader;

bool write_view(json_writer& w, const char* name, const stereo::camera_view& v) {
  w.key(name).begin_object();
  const bool finite = detail::write_image_camera(w, v.width_px, v.height_px, v.camera);
  w.end_object();
  return finite;
}

outcome bad(const std::string& what) { return outcome::failure(status::bad_format, what); }

}  // namespace

outcome format_stereo_calibration_json(const stereo_calibration_file& f, std::string& out) {
  const stereo::stereo_rig& rig = f.rig;
  if (rig.left.width_px <= 0 || rig.left.height_px <= 0 || rig.right.width_px <= 0 || rig.right.height_px <= 0)
    return outcome::failure(status::invalid_argument, "an image size is not positive");
  json_writer w;
  bool finite = true;
  auto num = [&](double v) {
    if (!std::isfinite(v)) finite = false;
    w.g17(v);
  };
  w.begin_object()
      .field("format", stereo_calibration_format_name)
      .field("version", stereo_calibration_format_version);
  finite = write_view(w, "left", rig.left) && finite;
  finite = write_view(w, "right", rig.right) && finite;
  w.key("right_from_left").begin_object().key("R").begin_array();
  for (int r = 0; r < 3; ++r) {
    w.begin_array(true);
    for (int k = 0; k < 3; ++k) num(rig.right_from_left.R(r, k));
    w.end_array();
  }
  w.end_array().key("t_mm").begin_array(true);
  for (int i = 0; i < 3; ++i) num(rig.right_from_left.t_mm(i));
  w.end_array().end_object();
  if (!f.figures.empty()) {
    w.key("report").begin_object();
    for (const auto& fig : f.figures) {
      w.key(fig.first);
      num(fig.second);
    }
    w.end_object();
  }
  w.end_object();
  if (!finite) return bad("a stereo calibration value is not a finite number");
  out = w.str();
  return outcome::success();
}

outcome parse_stereo_calibration_json(const std::string& text, stereo_calibration_file& out) {
  json_value root;
  json_parser p(text);
  if (!p.parse(root)) return bad(p.error());
  if (root.kind != json_value::object_v) return bad("not a stereo calibration file: the document is not a JSON object");
  const json_value* fmt = root.find("format");
  if (fmt == nullptr || fmt->kind != json_value::string_v || fmt->text != stereo_calibration_format_name) {
    std::string what = std::string("not a stereo calibration file: \"format\" must be \"") + stereo_calibration_format_name + "\"";
    if (fmt != nullptr && fmt->kind == json_value::string_v) what += ", got \"" + fmt->text + "\"";
    return bad(what);
  }
  reader r;
  double version = 0.0;
  if (!r.number(root, "", "version", version)) return bad(r.error);
  if (version != std::floor(version) || version < 1.0) return bad("field \"version\" must be a positive integer");
  if (version != stereo_calibration_format_version)
    return outcome::failure(status::unsupported, "unsupported version " + std::to_string(static_cast<long long>(version)) +
                                                     " (this tool reads version " +
                                                     std::to_string(stereo_calibration_format_version) + ")");
  stereo_calibration_file f;
  stereo::stereo_rig& rig = f.rig;
  for (int side = 0; side < 2; ++side) {
    const char* name = side == 0 ? "left" : "right";
    stereo::camera_view& v = side == 0 ? rig.left : rig.right;
    const json_value* obj = r.member(root, "", name, json_value::object_v, "an object");
    if (obj == nullptr || !detail::read_image_camera(r, *obj, name, v.width_px, v.height_px, v.camera)) return bad(r.error);
  }
  const json_value* rl = r.member(root, "", "right_from_left", json_value::object_v, "an object");
  if (rl == nullptr) return bad(r.error);
  const json_value* R = r.member(*rl, "right_from_left", "R", json_value::array_v, "an array of 3 rows");
  if (R == nullptr) return bad(r.error);
  if (R->items.size() != 3) return bad("field \"right_from_left.R\" must hold 3 rows");
  for (int row = 0; row < 3; ++row) {
    // The row as a member of a one-member object, so that reader::vector names it "R[row]".
    json_value holder;
    holder.kind = json_value::object_v;
    const std::string key = "R[" + std::to_string(row) + "]";
    holder.members.emplace_back(key, R->items[static_cast<std::size_t>(row)]);
    double v[3];
    if (!r.vector(holder, "right_from_left", key, v, 3)) return bad(r.error);
    for (int k = 0; k < 3; ++k) rig.right_from_left.R(row, k) = v[k];
  }
  const Eigen::Matrix3d& M = rig.right_from_left.R;
  const double orth = (M.transpose() * M - Eigen::Matrix3d::Identity()).norm();
  const double det = M.determinant();
  if (!(orth <= stereo_rotation_tolerance) || !(det > 0.0))
    return bad("field \"right_from_left.R\" is not a rotation (|R^T R - I| = " + std::to_string(orth) +
               ", det = " + std::to_string(det) + "; tolerance 1e-6)");
  double t[3];
  if (!r.vector(*rl, "right_from_left", "t_mm", t, 3)) return bad(r.error);
  rig.right_from_left.t_mm = Eigen::Vector3d(t[0], t[1], t[2]);
  if (!(rig.right_from_left.t_mm.norm() > 0.0)) return bad("field \"right_from_left.t_mm\" is zero: the cameras coincide");
  if (const json_value* rep = root.find("report")) {
    if (rep->kind != json_value::object_v) return bad("field \"report\" must be an object");
    for (const auto& m : rep->members)
      if (m.second.kind == json_value::number_v) f.figures.emplace_back(m.first, m.second.number);
  }
  out = std::move(f);
  return outcome::success();
}

outcome write_stereo_calibration_file(const std::string& path, const stereo_calibration_file& f) {
  std::string text;
  const outcome o = format_stereo_calibration_json(f, text);
  if (!o.ok()) return outcome::failure(o.code, path + ": " + o.error);
  return detail::write_whole(path, text.data(), text.size());
}

outcome read_stereo_calibration_file(const std::string& path, stereo_calibration_file& out) {
  std::string text;
  const outcome o = detail::read_whole(path, text);
  if (!o.ok()) return o;
  if (text.empty()) return outcome::failure(status::truncated, path + ": empty file");
  const outcome p = parse_stereo_calibration_json(text, out);
  if (!p.ok()) return outcome::failure(p.code, path + ": " + p.error);
  return outcome::success();
}

}  // namespace ridgeline::io
