// `ridgeline simulate-grid` and `ridgeline grid`, run as child processes: simulated pairs at
// random rigs (the rig drawn from the seed) through the whole pipeline, checked against the
// simulator's truth.csv; the CSV header, PLY and PNG outputs; bad inputs exit 1 naming the file.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ridgeline/io/stereo_file.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;
namespace io = ridgeline::io;
using tool_test::run_result;
using tool_test::run_tool;

constexpr const char* csv_header = "i,j,u_left,v_left,u_right,v_right,X_mm,Y_mm,Z_mm";

std::vector<std::string> split(const std::string& line, char sep = ',') {
  std::vector<std::string> f;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      f.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  f.push_back(cur);
  return f;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) v.push_back(line);
  return v;
}

struct truth_row {
  int i = 0, j = 0;
  bool hit = false;
  double x = 0, y = 0, z = 0, ul = 0, vl = 0, ur = 0, vr = 0;
  bool visible_both = false, clean_both = false;
};

std::vector<truth_row> read_truth(const fs::path& p) {
  const std::vector<std::string> l = lines_of(tool_test::read_file(p));
  REQUIRE(!l.empty());
  CHECK(l[0] == "i,j,X_mm,Y_mm,Z_mm,u_left,v_left,u_right,v_right,visible_left,visible_right,clean_left,clean_right");
  std::vector<truth_row> out;
  for (std::size_t k = 1; k < l.size(); ++k) {
    const std::vector<std::string> f = split(l[k]);
    REQUIRE(f.size() == 13);
    truth_row t;
    t.i = std::atoi(f[0].c_str());
    t.j = std::atoi(f[1].c_str());
    t.hit = !f[2].empty();
    if (t.hit) {
      t.x = std::atof(f[2].c_str());
      t.y = std::atof(f[3].c_str());
      t.z = std::atof(f[4].c_str());
    }
    t.ul = std::atof(f[5].c_str());
    t.vl = std::atof(f[6].c_str());
    t.ur = std::atof(f[7].c_str());
    t.vr = std::atof(f[8].c_str());
    t.visible_both = f[9] == "1" && f[10] == "1";
    t.clean_both = f[11] == "1" && f[12] == "1";
    out.push_back(t);
  }
  return out;
}

struct out_row {
  bool indexed = false;
  int i = 0, j = 0;
  double ul = 0, vl = 0, ur = 0, vr = 0, x = 0, y = 0, z = 0;
};

std::vector<out_row> parse_grid_csv(const std::string& text) {
  const std::vector<std::string> l = lines_of(text);
  REQUIRE(!l.empty());
  CHECK(l[0] == csv_header);
  std::vector<out_row> out;
  for (std::size_t k = 1; k < l.size(); ++k) {
    const std::vector<std::string> f = split(l[k]);
    REQUIRE_MESSAGE(f.size() == 9, l[k]);
    out_row r;
    CHECK(f[0].empty() == f[1].empty());
    r.indexed = !f[0].empty();
    if (r.indexed) {
      r.i = std::atoi(f[0].c_str());
      r.j = std::atoi(f[1].c_str());
    }
    double* v[7] = {&r.ul, &r.vl, &r.ur, &r.vr, &r.x, &r.y, &r.z};
    for (int c = 0; c < 7; ++c) {
      REQUIRE(!f[static_cast<std::size_t>(c + 2)].empty());
      *v[c] = std::atof(f[static_cast<std::size_t>(c + 2)].c_str());
    }
    out.push_back(r);
  }
  return out;
}

fs::path simulate(const std::string& name, const std::vector<std::string>& extra) {
  const fs::path d = tool_test::fresh_dir(name);
  std::vector<std::string> args{"simulate-grid", "--out", d.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  const run_result r = run_tool(args);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  for (const char* f : {"left.pgm", "right.pgm", "stereo.json", "truth.csv"}) REQUIRE(fs::exists(d / f));
  return d;
}

run_result grid_on(const fs::path& d, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args{"grid", "--stereo", (d / "stereo.json").string(), "--left", (d / "left.pgm").string(),
                                "--right", (d / "right.pgm").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_tool(args);
}

// Checks one pair end to end; returns the fraction of clean crossings found.
double check_pair(const fs::path& d, const run_result& r) {
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::vector<out_row> rows = parse_grid_csv(r.out);
  const std::vector<truth_row> truth = read_truth(d / "truth.csv");
  io::stereo_calibration_file sf;
  REQUIRE(io::read_stereo_calibration_file((d / "stereo.json").string(), sf).ok());
  const double f_px = 0.5 * (sf.rig.left.camera.fx_px + sf.rig.left.camera.fy_px);
  const double baseline_mm = sf.rig.right_from_left.t_mm.norm();

  // Each output row belongs to the truth crossing nearest to it in the left image; farther than
  // 2 px from every visible crossing it is a false point.
  int clean = 0, found_clean = 0, false_points = 0;
  for (const truth_row& t : truth) clean += t.clean_both ? 1 : 0;
  std::map<std::pair<int, int>, int> seen;
  bool offset_set = false;
  int di = 0, dj = 0, index_mismatch = 0, indexed = 0;
  for (const out_row& o : rows) {
    const truth_row* best = nullptr;
    double best_d = 1e30;
    for (const truth_row& t : truth) {
      if (!t.visible_both) continue;
      const double dd = std::hypot(t.ul - o.ul, t.vl - o.vl);
      if (dd < best_d) {
        best_d = dd;
        best = &t;
      }
    }
    // Crossings near an occlusion, shadow or fold edge (not clean) have arms on two faces: their
    // points are only required to be near; farther than 2 px from a clean crossing, or 6 px
    // from one near an edge, a point is false.
    const double best_dr = best == nullptr ? 1e30 : std::hypot(best->ur - o.ur, best->vr - o.vr);
    if (best == nullptr || (best->clean_both ? (best_d > 2.0 || best_dr > 2.0) : (best_d > 6.0 || best_dr > 6.0))) {
      ++false_points;
      continue;
    }
    CHECK_MESSAGE((++seen[std::make_pair(best->i, best->j)] == 1), "crossing (" << best->i << ", " << best->j << ") output twice");
    if (best->clean_both) {
      ++found_clean;
      // The 3-D tolerance from the geometry: 0.25 px of disparity error in depth
      // (dZ = Z^2 / (f B) dd) and 0.25 px across (Z / f), 8 sigma of a 0.03 px detector.
      const double z = best->z;
      const double tol_z = z * z / (f_px * baseline_mm) * 0.25;
      const double tol_xy = z / f_px * 0.25;
      const double err = std::sqrt((o.x - best->x) * (o.x - best->x) + (o.y - best->y) * (o.y - best->y) +
                                   (o.z - best->z) * (o.z - best->z));
      CHECK_MESSAGE(err <= std::sqrt(tol_z * tol_z + 2.0 * tol_xy * tol_xy) + 0.01,
                    "crossing (" << best->i << ", " << best->j << "): 3-D error " << err << " mm at Z " << z);
      CHECK(best_d < 0.5);
      CHECK(best_dr < 0.5);
    }
    if (o.indexed) {
      ++indexed;
      if (!offset_set) {
        di = best->i - o.i;
        dj = best->j - o.j;
        offset_set = true;
      } else if (best->i - o.i != di || best->j - o.j != dj) {
        ++index_mismatch;
      }
    }
  }
  CHECK_MESSAGE(index_mismatch == 0, index_mismatch << " of " << indexed << " indexed rows off the common (i, j) offset");
  CHECK(indexed >= static_cast<int>(rows.size()) / 2);
  // Pseudo-crossings where a strip meets a silhouette or shadow edge can survive (the
  // benchmark's false % counts them against the goal): one, or one in 30 points, here.
  CHECK_MESSAGE(false_points <= 1 + static_cast<int>(rows.size()) / 30, false_points << " false points of " << rows.size());
  REQUIRE(clean > 20);
  return static_cast<double>(found_clean) / clean;
}

// The PLY header and its vertices against the CSV's points; the PNG's signature, size and
// first chunk.
void check_outputs(const fs::path& out, const std::string& csv, std::int64_t width, std::int64_t height) {
  const std::vector<out_row> rows = parse_grid_csv(csv);
  const std::vector<std::string> ply = lines_of(tool_test::read_file(out / "points.ply"));
  REQUIRE(ply.size() >= 7);
  CHECK(ply[0] == "ply");
  CHECK(ply[1] == "format ascii 1.0");
  std::size_t k = 0, vertices = 0;
  for (; k < ply.size() && ply[k] != "end_header"; ++k)
    if (ply[k].compare(0, 15, "element vertex ") == 0) vertices = std::strtoul(ply[k].c_str() + 15, nullptr, 10);
  REQUIRE(k < ply.size());
  CHECK(vertices == rows.size());
  REQUIRE(ply.size() == k + 1 + rows.size());
  for (std::size_t n = 0; n < rows.size(); ++n) {
    const std::vector<std::string> f = split(ply[k + 1 + n], ' ');
    REQUIRE(f.size() == 3);
    CHECK(std::atof(f[0].c_str()) == doctest::Approx(rows[n].x).epsilon(1e-6));
    CHECK(std::atof(f[1].c_str()) == doctest::Approx(rows[n].y).epsilon(1e-6));
    CHECK(std::atof(f[2].c_str()) == doctest::Approx(rows[n].z).epsilon(1e-6));
  }
  const std::string png = tool_test::read_file(out / "overlay.png");
  REQUIRE(png.size() > 33);
  CHECK(png.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);
  CHECK(png.compare(12, 4, "IHDR") == 0);
  auto be32 = [&](std::size_t at) {
    return (static_cast<std::uint32_t>(static_cast<unsigned char>(png[at])) << 24) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(png[at + 1])) << 16) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(png[at + 2])) << 8) |
           static_cast<std::uint32_t>(static_cast<unsigned char>(png[at + 3]));
  };
  CHECK(be32(16) == static_cast<std::uint32_t>(2 * width));  // both images side by side
  CHECK(be32(20) == static_cast<std::uint32_t>(height));
  // Stored deflate: at least every pixel's three bytes are in the file.
  CHECK(png.size() >= static_cast<std::size_t>(height * (1 + 6 * width)));
}

std::pair<std::int64_t, std::int64_t> pgm_size(const fs::path& p) {
  std::istringstream in(tool_test::read_file(p));
  std::string magic;
  std::int64_t w = 0, h = 0;
  in >> magic >> w >> h;
  return {w, h};
}

}  // namespace

TEST_CASE("grid: simulated pairs at random rigs give the truth's points, indices up to one offset") {
  const char* scenes[] = {"plane", "fold", "curved"};
  int n = 0;
  for (const char* seed : {"3", "8", "21"}) {
    const std::string scene = scenes[n++ % 3];
    CAPTURE(seed);
    CAPTURE(scene);
    const fs::path d = simulate(std::string("grid_random_") + seed, {"--preset", "random", "--seed", seed, "--scene", scene});
    const fs::path out = d / "out";
    const run_result r = grid_on(d, {"--out", out.string()});
    const double found = check_pair(d, r);
    CHECK_MESSAGE(found >= 0.95, "found " << 100.0 * found << " % of the clean crossings");
    const auto size = pgm_size(d / "left.pgm");
    check_outputs(out, r.out, size.first, size.second);
  }
}

TEST_CASE("grid: 16-bit images and a step scene with occlusion") {
  const fs::path d = simulate("grid_16bit", {"--preset", "random", "--seed", "5", "--scene", "steps", "--bits", "16"});
  CHECK(tool_test::read_file(d / "left.pgm").find("65535") != std::string::npos);
  const run_result r = grid_on(d);
  CHECK(check_pair(d, r) >= 0.9);
}

TEST_CASE("grid: bad inputs exit 1 and name the file") {
  const fs::path d = simulate("grid_bad", {"--preset", "random", "--seed", "2"});
  const fs::path other = simulate("grid_bad_other", {"--preset", "random", "--seed", "9"});
  REQUIRE(pgm_size(d / "left.pgm") != pgm_size(other / "left.pgm"));
  const std::string rig = (d / "stereo.json").string(), left = (d / "left.pgm").string(), right = (d / "right.pgm").string();

  const std::string missing = (d / "missing.pgm").string();
  run_result r = run_tool({"grid", "--stereo", rig, "--left", missing, "--right", right});
  CHECK(r.status == 1);
  CHECK(r.err.find(missing) != std::string::npos);
  CHECK(r.out.empty());

  // A size that differs from the calibration.
  const std::string wrong = (other / "right.pgm").string();
  r = run_tool({"grid", "--stereo", rig, "--left", left, "--right", wrong});
  CHECK(r.status == 1);
  CHECK(r.err.find(wrong) != std::string::npos);

  // Not a PGM.
  const fs::path text = d / "notes.pgm";
  tool_test::write_file(text, std::string("hello, not an image\n"));
  r = run_tool({"grid", "--stereo", rig, "--left", text.string(), "--right", right});
  CHECK(r.status == 1);
  CHECK(r.err.find(text.string()) != std::string::npos);

  // Malformed stereo files: truncated JSON, a missing field, not JSON at all.
  const std::string json = tool_test::read_file(d / "stereo.json");
  const fs::path cut = d / "cut.json";
  tool_test::write_file(cut, json.substr(0, json.size() / 2));
  const fs::path nok1 = d / "no_k1.json";
  std::string no_k1 = json;
  const std::size_t at = no_k1.find("\"k1\"");
  REQUIRE(at != std::string::npos);
  no_k1.replace(at, 4, "\"kx\"");
  tool_test::write_file(nok1, no_k1);
  for (const fs::path& bad : {cut, nok1, text, d / "absent.json"}) {
    r = run_tool({"grid", "--stereo", bad.string(), "--left", left, "--right", right});
    CAPTURE(bad);
    CHECK(r.status == 1);
    CHECK(r.err.find(bad.string()) != std::string::npos);
    CHECK(r.out.empty());
  }

  // Usage errors are status 2.
  CHECK(run_tool({"grid", "--left", left, "--right", right}).status == 2);
  CHECK(run_tool({"grid", "--stereo", rig, "--left", left, "--right", right, "--spacing-px", "x"}).status == 2);
  CHECK(run_tool({"simulate-grid", "--out", (d / "x").string(), "--scene", "torus"}).status == 2);
  CHECK(run_tool({"help", "grid"}).out.find(csv_header) != std::string::npos);
}
