// `ridgeline scan`, run as a child process: the simulated scan of the dots part (frames also
// written), the same frames read back from disk (the recorded path must give the same report),
// the volumes against the parts' exact volumes, every output file read back, and bad input.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <regex>
#include <string>
#include <vector>

#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/pgm.hpp"
#include "preview_png.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

// A namespace of its own: the test files of this executable build as unity translation units.
namespace ridgeline_test_scan_cli {

namespace fs = std::filesystem;
namespace io = ridgeline::io;


using tool_test::run_result;
run_result run_scan(const std::vector<std::string>& args) {
  std::vector<std::string> a{"scan"};
  a.insert(a.end(), args.begin(), args.end());
  return tool_test::run_tool(a);
}

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

// Report fields, found by their documented names in the JSON text.
double number_after(const std::string& s, std::size_t at) {
  while (at < s.size() && (s[at] == ' ' || s[at] == '[')) ++at;
  return std::strtod(s.c_str() + at, nullptr);
}

double field(const std::string& s, const std::string& key, std::size_t from = 0) {
  const std::size_t at = s.find("\"" + key + "\":", from);
  REQUIRE_MESSAGE(at != std::string::npos, key);
  return number_after(s, at + key.size() + 3);
}

struct json_region {
  double volume_mm3 = 0, above_mm3 = 0, area_mm2 = 0, max_height_mm = 0, mean_height_mm = 0, cx = 0, cy = 0;
  double length_mm = 0, width_mm = 0, local_datum_um = 0, datum_ring_cells = 0;
  bool has_truth = false;
  double true_mm3 = 0;
};

std::vector<json_region> regions_of(const std::string& json) {
  std::vector<json_region> out;
  std::size_t at = json.find("\"regions\": [");
  REQUIRE(at != std::string::npos);
  for (;;) {
    at = json.find("{\"id\":", at);
    if (at == std::string::npos) break;
    const std::size_t end = json.find('}', at);
    const std::string obj = json.substr(at, end - at + 1);
    json_region r;
    r.volume_mm3 = field(obj, "volume_mm3");
    r.above_mm3 = field(obj, "volume_above_threshold_mm3");
    r.area_mm2 = field(obj, "area_mm2");
    r.max_height_mm = field(obj, "max_height_mm");
    r.mean_height_mm = field(obj, "mean_height_mm");
    r.length_mm = field(obj, "length_mm");
    r.width_mm = field(obj, "width_mm");
    r.local_datum_um = field(obj, "local_datum_um");
    r.datum_ring_cells = field(obj, "datum_ring_cells");
    const std::size_t c = obj.find("\"centroid_mm\": [");
    REQUIRE(c != std::string::npos);
    r.cx = number_after(obj, c + 16);
    r.cy = number_after(obj, obj.find(',', c + 16) + 1);
    CHECK(contains(obj, "\"bbox_mm\": ["));
    const std::size_t t = obj.find("\"true_volume_mm3\": ");
    if (t != std::string::npos && obj.compare(t + 19, 4, "null") != 0) {
      r.has_truth = true;
      r.true_mm3 = number_after(obj, t + 19);
    }
    out.push_back(r);
    at = end;
  }
  return out;
}

// The report without what depends on where the frames came from: the source line, the
// simulation line and the regions' true_* fields.
std::string without_source(const std::string& json) {
  std::string s = std::regex_replace(json, std::regex("  \"source\": [^\n]*\n"), "");
  s = std::regex_replace(s, std::regex("  \"simulation\": [^\n]*\n"), "");
  return std::regex_replace(s, std::regex(", \"true_[a-z0-9_]*\": [^,}]*"), "");
}

// The dots part simulated at 0.2 mm with its frames written, made once (about 1 s).
const fs::path& dots_scan() {
  static const fs::path dir = [] {
    const fs::path d = tool_test::fresh_dir("scan_dots");
    const run_result r = run_scan({"--simulate", "dots", "--pitch-mm", "0.2", "--write-frames", "--out", (d / "A").string()});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    MESSAGE(r.out);
    return d / "A";
  }();
  return dir;
}

TEST_CASE("scan --simulate dots: every output file, and the volumes within 6 % of the truth") {
  const fs::path a = dots_scan();
  for (const char* f : {"depth.pgm", "depth.json", "preview.png", "points.ply", "points.csv", "report.json",
                        "frames/calibration.json", "frames/frame_0000.pgm"})
    CHECK_MESSAGE(fs::is_regular_file(a / f), f);
  const std::string json = tool_test::read_file(a / "report.json");
  CHECK(contains(json, "\"format\": \"ridgeline-scan-report\""));
  CHECK(field(json, "version") == 1);
  const int frames = static_cast<int>(field(json, "frames"));
  CHECK(fs::is_regular_file(a / "frames" / ("frame_00" + std::to_string(frames - 1) + ".pgm")));
  CHECK_FALSE(fs::exists(a / "frames" / ("frame_00" + std::to_string(frames) + ".pgm")));
  CHECK(field(json, "pitch_mm") == doctest::Approx(0.2));
  CHECK(contains(json, "\"axis\": \"cols\""));
  // Bookkeeping of the chain.
  CHECK(field(json, "frames_extracted") == frames);
  CHECK(field(json, "frames_failed") == 0);
  CHECK(field(json, "points_map_failed") == 0);
  CHECK(field(json, "profiles_accepted") == frames);
  CHECK(field(json, "rows_written") == frames);
  // The datum: the ready-made substrate's 0.3 degree tilt.
  CHECK(field(json, "tilt_deg") == doctest::Approx(0.3).epsilon(0.1));
  CHECK(field(json, "normal") != 0.0);
  CHECK(field(json, "rms_um") < 20.0);

  // The depth map reads back with the report's geometry.
  io::depth_map_data map;
  const io::outcome o = io::read_depth_map_dir(a.string(), map);
  REQUIRE_MESSAGE(o.ok(), o.error);
  CHECK(map.width_cells == field(json, "width_cells"));
  CHECK(map.height_cells == frames);
  CHECK(map.dx_um == 100);
  CHECK(map.dy_um == 200);
  std::int64_t valid = 0;
  for (std::int32_t v : map.heights_um) valid += v != ridgeline::depth_invalid_um ? 1 : 0;
  CHECK(valid == field(json, "valid_cells"));
  CHECK(tool_test::read_file(a / "preview.png").compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);
  const std::string ply = tool_test::read_file(a / "points.ply");
  CHECK(ply.compare(0, 4, "ply\n") == 0);
  CHECK(contains(ply, "element vertex " + std::to_string(valid) + "\n"));
  const std::string csv = tool_test::read_file(a / "points.csv");
  CHECK(csv.compare(0, 15, "x_mm,y_mm,z_mm\n") == 0);
  std::int64_t lines = 0;
  for (char c : csv) lines += c == '\n' ? 1 : 0;
  CHECK(lines == valid + 1);
  const io::pgm_read_result frame0 = io::read_pgm_file((a / "frames" / "frame_0000.pgm").string());
  REQUIRE(frame0.ok());
  CHECK(frame0.image.width_px == 640);
  CHECK(frame0.image.height_px == 480);

  // Five dots, each matched to its feature; rim-inclusive volume within 6 % (the chain's own
  // test measured -4.6 .. +0.5 % at this pitch).
  const std::vector<json_region> regions = regions_of(json);
  REQUIRE(regions.size() == 5);
  double sum_true = 0.0;
  for (const json_region& r : regions) {
    REQUIRE(r.has_truth);
    const double rel = (r.volume_mm3 - r.true_mm3) / r.true_mm3;
    MESSAGE("dot at (" << r.cx << ", " << r.cy << ") mm: true " << r.true_mm3 << " mm3, measured " << r.volume_mm3
                       << " mm3 (" << 100.0 * rel << " %), above threshold only " << r.above_mm3
                       << " mm3, local datum " << r.local_datum_um << " um over " << r.datum_ring_cells << " cells");
    CHECK(std::fabs(rel) < 0.06);
    // The local datum (default ring of 4 cells) is the ground beside the dot: near the plane.
    CHECK(r.datum_ring_cells > 0);
    CHECK(std::fabs(r.local_datum_um) < 10.0);
    CHECK(r.area_mm2 > 0.0);
    CHECK(r.max_height_mm > r.mean_height_mm);
    sum_true += r.true_mm3;
  }
  CHECK(field(json, "true_total_volume_mm3") == doctest::Approx(sum_true).epsilon(1e-5));
  CHECK(field(json, "regions_matched") == 5);
}

TEST_CASE("scan --simulate dots: preview.png shows the levelled map, the dots outlined and labelled") {
  const fs::path a = dots_scan();
  const preview_test::png_image img = preview_test::read_png(tool_test::read_file(a / "preview.png"));
  REQUIRE_MESSAGE(img.error.empty(), img.error);
  CHECK(img.width_px <= 1200);
  CHECK(img.width_px >= 600);
  const preview_test::preview_look l = preview_test::look_at(img);
  CHECK(l.outline_px > 5 * 20);  // five dots, each outlined
  CHECK(l.text_px > 1000);       // title, labels, ticks, legend
  CHECK(l.viridis_px > 20000);
  // The substrate is tilted by 0.3 degrees (about 0.3 mm across the map, a quarter of the
  // colour range): levelled, its two ends have the same colour, near the bottom of the bar.
  REQUIRE(l.ground_left >= 0);
  MESSAGE("ground colour index at the ends: " << l.ground_left << ", " << l.ground_right);
  CHECK(std::abs(l.ground_left - l.ground_right) <= 6);
  CHECK(l.ground_left <= 30);
  // The depth map written beside it is the one shown: heights above the datum, the same ground.
  io::depth_map_data map;
  REQUIRE(io::read_depth_map_dir(a.string(), map).ok());
  std::int64_t left = 0, right = 0, nl = 0, nr = 0;
  for (std::int32_t j = 0; j < map.height_cells; ++j)
    for (std::int32_t i = 0; i < map.width_cells; ++i) {
      const std::int32_t z = map.heights_um[static_cast<std::size_t>(j * map.width_cells + i)];
      if (z == ridgeline::depth_invalid_um || std::abs(z) > 100) continue;
      if (i < map.width_cells / 4) left += z, ++nl;
      if (i >= 3 * map.width_cells / 4) right += z, ++nr;
    }
  REQUIRE((nl > 0 && nr > 0));
  CHECK(std::abs(static_cast<double>(left) / nl - static_cast<double>(right) / nr) < 20.0);
}

TEST_CASE("scan --preview-range-mm: a given range, and a bad one is a usage error") {
  const fs::path d = tool_test::fresh_dir("scan_preview_range");
  const run_result bad = run_scan({"--simulate", "straight", "--preview-range-mm", "2,1", "--out", (d / "x").string()});
  CHECK(bad.status == 2);
  CHECK(contains(bad.err, "--preview-range-mm"));
  const run_result bad2 = run_scan({"--simulate", "straight", "--preview-range-mm", "1", "--out", (d / "x").string()});
  CHECK(bad2.status == 2);
}

TEST_CASE("scan --frames on the written frames gives the simulated scan's report") {
  const fs::path a = dots_scan();
  const fs::path b = tool_test::fresh_dir("scan_dots_recorded") / "B";
  const run_result r = run_scan({"--calib", (a / "frames" / "calibration.json").string(), "--frames",
                                 (a / "frames").string(), "--pitch-mm", "0.2", "--out", b.string()});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string ja = tool_test::read_file(a / "report.json"), jb = tool_test::read_file(b / "report.json");
  CHECK(contains(jb, "\"kind\": \"frames\""));
  CHECK_FALSE(contains(jb, "true_volume_mm3"));
  CHECK(without_source(ja) == without_source(jb));
  CHECK(tool_test::read_file(a / "depth.pgm") == tool_test::read_file(b / "depth.pgm"));
  CHECK(tool_test::read_file(a / "depth.json") == tool_test::read_file(b / "depth.json"));
  CHECK(tool_test::read_file(a / "points.csv") == tool_test::read_file(b / "points.csv"));
  // The table names every region.
  CHECK(contains(r.out, "total 5 regions"));
}

TEST_CASE("scan --simulate straight: the bead's volume within 3 % of the truth") {
  const fs::path d = tool_test::fresh_dir("scan_straight");
  const run_result r = run_scan({"--simulate", "straight", "--pitch-mm", "0.3", "--seed", "11", "--out", (d / "S").string()});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  MESSAGE(r.out);
  const std::string json = tool_test::read_file(d / "S" / "report.json");
  const std::vector<json_region> regions = regions_of(json);
  REQUIRE(regions.size() == 1);
  REQUIRE(regions[0].has_truth);
  const double rel = (regions[0].volume_mm3 - regions[0].true_mm3) / regions[0].true_mm3;
  MESSAGE("straight bead: true " << regions[0].true_mm3 << " mm3, measured " << regions[0].volume_mm3 << " mm3 ("
                                 << 100.0 * rel << " %), above threshold " << regions[0].above_mm3 << " mm3, length "
                                 << regions[0].length_mm << " mm, width " << regions[0].width_mm << " mm");
  // The chain's own test measured +1.8 % at 0.2 mm (its map is narrower); goal 0.5 %, not met.
  CHECK(std::fabs(rel) < 0.03);
  CHECK(regions[0].above_mm3 < regions[0].volume_mm3);
  CHECK(regions[0].max_height_mm == doctest::Approx(0.7).epsilon(0.05));
  CHECK(regions[0].length_mm == doctest::Approx(std::hypot(16.0, 20.0) + 1.8).epsilon(0.05));
}

TEST_CASE("scan --k: the fixed K = 12 and the automatic K (the default) both measure the bead") {
  // The simulated scan's stripe is bright: auto's K is near the paper's 12, and the volumes agree.
  const fs::path d = tool_test::fresh_dir("scan_k");
  double volume[2] = {0, 0};
  const char* k[2] = {"12", "auto"};
  for (int i = 0; i < 2; ++i) {
    const run_result r = run_scan({"--simulate", "straight", "--pitch-mm", "0.3", "--seed", "11", "--k", k[i], "--out",
                                   (d / k[i]).string()});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const std::vector<json_region> regions = regions_of(tool_test::read_file(d / k[i] / "report.json"));
    REQUIRE(regions.size() == 1);
    CHECK(std::fabs(regions[0].volume_mm3 - regions[0].true_mm3) < 0.03 * regions[0].true_mm3);
    volume[i] = regions[0].volume_mm3;
  }
  MESSAGE("straight bead: --k 12 " << volume[0] << " mm3, --k auto " << volume[1] << " mm3");
  CHECK(volume[1] == doctest::Approx(volume[0]).epsilon(0.01));
}

TEST_CASE("scan --simulate straight --reflection: --reflection-side after takes the reflection out") {
  // The default scene: the reflection lies 1-4 px from the stripe, inside its region
  // (bench_volume: -24 % without the correction, +1.5 % with it, +2.0 % reflection-free).
  const fs::path d = tool_test::fresh_dir("scan_reflection");
  const run_result plain = run_scan({"--simulate", "straight", "--reflection", "--pitch-mm", "0.3", "--seed", "11",
                                     "--out", (d / "P").string()});
  const run_result fixed = run_scan({"--simulate", "straight", "--reflection", "--reflection-side", "after",
                                     "--pitch-mm", "0.3", "--seed", "11", "--out", (d / "F").string()});
  REQUIRE_MESSAGE(plain.status == 0, plain.err);
  REQUIRE_MESSAGE(fixed.status == 0, fixed.err);
  const std::string jp = tool_test::read_file(d / "P" / "report.json"), jf = tool_test::read_file(d / "F" / "report.json");
  CHECK(contains(jp, "\"reflection_side\": \"none\""));
  CHECK(contains(jf, "\"reflection_side\": \"after\""));
  CHECK(field(jp, "points_reflection_corrected") == 0);
  CHECK(field(jf, "points_reflection_corrected") > 100);
  CHECK(field(jf, "frames_without_ground") == 0);
  const std::vector<json_region> rp = regions_of(jp), rf = regions_of(jf);
  REQUIRE(rp.size() == 1);
  REQUIRE(rf.size() == 1);
  const double ep = (rp[0].volume_mm3 - rp[0].true_mm3) / rp[0].true_mm3;
  const double ef = (rf[0].volume_mm3 - rf[0].true_mm3) / rf[0].true_mm3;
  MESSAGE("reflection on, default scene: " << 100.0 * ep << " % plain, " << 100.0 * ef << " % with --reflection-side after");
  CHECK(ep < -0.10);
  CHECK(std::fabs(ef) < 0.04);
  const run_result bad = run_scan({"--simulate", "straight", "--reflection-side", "below", "--out", (d / "X").string()});
  CHECK(bad.status == 2);
  CHECK(contains(bad.err, "--reflection-side"));
}

TEST_CASE("scan --centre: the estimator reaches the report, a bad name is a usage error") {
  const fs::path d = tool_test::fresh_dir("scan_centre");
  const run_result peak = run_scan({"--simulate", "straight", "--centre", "peak", "--pitch-mm", "0.3", "--seed", "11",
                                    "--out", (d / "P").string()});
  REQUIRE_MESSAGE(peak.status == 0, peak.err);
  const std::string jp = tool_test::read_file(d / "P" / "report.json");
  CHECK(contains(jp, "\"centre\": \"peak\""));
  const std::vector<json_region> rp = regions_of(jp);
  REQUIRE(rp.size() == 1);
  CHECK(std::fabs((rp[0].volume_mm3 - rp[0].true_mm3) / rp[0].true_mm3) < 0.05);
  const run_result bad = run_scan({"--simulate", "straight", "--centre", "mean", "--out", (d / "X").string()});
  CHECK(bad.status == 2);
  CHECK(contains(bad.err, "--centre"));
}

TEST_CASE("scan --material transparent: the top surface and the reflection's side from the calibration") {
  // A reflection as bright as 0.6 of the substrate's stripe (the bead's own is 0.8): the default
  // chain loses a third of the volume (bench_volume: -38 % at 1024 x 768); the transparent one
  // finds the side (after, for the simulator's camera) and keeps the bead within 3 %.
  const fs::path d = tool_test::fresh_dir("scan_transparent");
  const run_result plain = run_scan({"--simulate", "straight", "--reflection-intensity", "0.6", "--pitch-mm", "0.3",
                                     "--seed", "12", "--out", (d / "P").string()});
  const run_result tr = run_scan({"--simulate", "straight", "--reflection-intensity", "0.6", "--material", "transparent",
                                  "--pitch-mm", "0.3", "--seed", "12", "--out", (d / "T").string()});
  REQUIRE_MESSAGE(plain.status == 0, plain.err);
  REQUIRE_MESSAGE(tr.status == 0, tr.err);
  const std::string jp = tool_test::read_file(d / "P" / "report.json"), jt = tool_test::read_file(d / "T" / "report.json");
  for (const char* key : {"\"material\": \"opaque\"", "\"policy\": \"best\"", "\"reflection_side\": \"none\""})
    CHECK_MESSAGE(contains(jp, key), key);
  for (const char* key : {"\"material\": \"transparent\"", "\"policy\": \"leading-edge\"", "\"reflection_side\": \"after\""})
    CHECK_MESSAGE(contains(jt, key), key);
  CHECK(contains(jt, "\"reflection_intensity\": 0.6,"));
  CHECK(contains(tr.out, "selection: "));
  const std::vector<json_region> rp = regions_of(jp), rt = regions_of(jt);
  REQUIRE(rp.size() == 1);
  REQUIRE(rt.size() == 1);
  const double ep = (rp[0].volume_mm3 - rp[0].true_mm3) / rp[0].true_mm3;
  const double et = (rt[0].volume_mm3 - rt[0].true_mm3) / rt[0].true_mm3;
  MESSAGE("reflection 0.6, default scene: " << 100.0 * ep << " % opaque chain, " << 100.0 * et << " % transparent");
  CHECK(ep < -0.2);
  CHECK(std::fabs(et) < 0.03);
  // An explicit side or policy wins over the material's.
  const run_result given = run_scan({"--simulate", "straight", "--reflection-intensity", "0.6", "--material", "transparent",
                                     "--reflection-side", "none", "--policy", "nearest", "--pitch-mm", "0.5", "--out",
                                     (d / "G").string()});
  REQUIRE_MESSAGE(given.status == 0, given.err);
  const std::string jg = tool_test::read_file(d / "G" / "report.json");
  for (const char* key : {"\"material\": \"transparent\"", "\"policy\": \"nearest\"", "\"reflection_side\": \"none\""})
    CHECK_MESSAGE(contains(jg, key), key);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--material", "glass"}, std::vector<std::string>{"--policy", "brightest"},
        std::vector<std::string>{"--reflection-intensity", "1.5"}}) {
    std::vector<std::string> a = {"--simulate", "straight", "--out", (d / "X").string()};
    a.insert(a.end(), args.begin(), args.end());
    const run_result bad = run_scan(a);
    CHECK(bad.status == 2);
    CHECK(contains(bad.err, args[0]));
  }
}

// A recorded scan of 8 frames (frames 0..7 of the dots scan) to break in various ways.
fs::path small_scan(const std::string& name) {
  const fs::path src = dots_scan() / "frames";
  const fs::path d = tool_test::fresh_dir(name);
  for (int n = 0; n < 8; ++n) {
    const std::string f = "frame_000" + std::to_string(n) + ".pgm";
    fs::copy_file(src / f, d / f);
  }
  return d;
}

TEST_CASE("scan: bad input exits 1, usage errors 2, with the reason") {
  const std::string cal = (dots_scan() / "frames" / "calibration.json").string();
  const fs::path work = tool_test::fresh_dir("scan_bad");
  const std::string out = (work / "out").string();

  SUBCASE("a good small scan, with unpadded names, is accepted") {
    const fs::path d = small_scan("scan_small");
    for (int n = 0; n < 8; ++n)
      fs::rename(d / ("frame_000" + std::to_string(n) + ".pgm"), d / ("frame_" + std::to_string(n) + ".pgm"));
    tool_test::write_file(d / "notes.txt", "other files are ignored\n");
    const run_result r = run_scan({"--calib", cal, "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK_MESSAGE(r.status == 0, r.err);
    CHECK(contains(r.out, "8 frames"));
  }
  SUBCASE("a missing frames directory") {
    const run_result r = run_scan({"--calib", cal, "--frames", (work / "nope").string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "nope: not a directory"), r.err);
  }
  SUBCASE("a directory without frames") {
    const run_result r = run_scan({"--calib", cal, "--frames", work.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "no frame files"), r.err);
  }
  SUBCASE("a corrupt (truncated) frame") {
    const fs::path d = small_scan("scan_corrupt");
    const std::string bytes = tool_test::read_file(d / "frame_0005.pgm");
    tool_test::write_file(d / "frame_0005.pgm", bytes.substr(0, 1000));
    const run_result r = run_scan({"--calib", cal, "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "frame_0005.pgm: truncated pixel data"), r.err);
    CHECK_FALSE(fs::exists(work / "out" / "report.json"));
  }
  SUBCASE("a frame of another size") {
    const fs::path d = small_scan("scan_size");
    std::vector<std::uint8_t> px(320 * 240, 10);
    const auto img = ridgeline::image_view<std::uint8_t>::create(px.data(), 320, 240, 320, 8).value();
    REQUIRE(io::write_pgm_file((d / "frame_0003.pgm").string(), img, 255).ok());
    const run_result r = run_scan({"--calib", cal, "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "frame_0003.pgm: size 320 x 240 px differs from frame 0's 640 x 480 px"), r.err);
  }
  SUBCASE("frame 0 not of the calibration's size") {
    const fs::path d = small_scan("scan_size0");
    std::vector<std::uint8_t> px(320 * 240, 10);
    const auto img = ridgeline::image_view<std::uint8_t>::create(px.data(), 320, 240, 320, 8).value();
    REQUIRE(io::write_pgm_file((d / "frame_0000.pgm").string(), img, 255).ok());
    const run_result r = run_scan({"--calib", cal, "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "the calibration is for 640 x 480 px images"), r.err);
  }
  SUBCASE("a gap in the numbering") {
    const fs::path d = small_scan("scan_gap");
    fs::remove(d / "frame_0004.pgm");
    const run_result r = run_scan({"--calib", cal, "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "frame 4 is missing"), r.err);
  }
  SUBCASE("a frame named twice") {
    const fs::path d = small_scan("scan_twice");
    fs::copy_file(d / "frame_0002.pgm", d / "frame_2.pgm");
    const run_result r = run_scan({"--calib", cal, "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "both name frame 2"), r.err);
  }
  SUBCASE("a bad calibration file") {
    const fs::path d = small_scan("scan_badcal");
    tool_test::write_file(work / "bad.json", "{\"format\": \"ridgeline-calibration\", \"version\": 1");
    const run_result r =
        run_scan({"--calib", (work / "bad.json").string(), "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(r.status == 1);
    CHECK_MESSAGE(contains(r.err, "bad.json: line 1"), r.err);
    const run_result m =
        run_scan({"--calib", (work / "missing.json").string(), "--frames", d.string(), "--pitch-mm", "0.2", "--out", out});
    CHECK(m.status == 1);
    CHECK_MESSAGE(contains(m.err, "missing.json"), m.err);
  }
  SUBCASE("usage errors") {
    const std::string d = small_scan("scan_usage").string();
    struct usage_case {
      std::vector<std::string> args;
      const char* message;
    };
    const std::vector<usage_case> cases = {
        {{"--calib", cal, "--frames", d, "--out", out}, "--pitch-mm P is required with --frames"},
        {{"--frames", d, "--pitch-mm", "0.2", "--out", out}, "--calib FILE is required with --frames"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0.2"}, "--out OUTDIR is required"},
        {{"--calib", cal, "--pitch-mm", "0.2", "--out", out}, "--frames DIR or --simulate PART is required"},
        {{"--simulate", "dots", "--frames", d, "--out", out}, "exclude each other"},
        {{"--simulate", "cube", "--out", out}, "--simulate: expected straight, curved, annular or dots"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0.2", "--seed", "3", "--out", out}, "--seed needs --simulate"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0.15555", "--out", out}, "whole number of um"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0", "--out", out}, "--pitch-mm: expected a number"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0.2", "--axis", "diag", "--out", out}, "--axis: expected rows"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0.2", "--cell-um", "0", "--out", out}, "--cell-um"},
        {{"--calib", cal, "--frames", d, "--pitch-mm", "0.2", "--k", "zero", "--out", out}, "--k: expected"},
        {{"--bogus"}, "unknown option '--bogus'"},
    };
    for (const usage_case& c : cases) {
      const run_result r = run_scan(c.args);
      CHECK_MESSAGE(r.status == 2, c.message);
      CHECK_MESSAGE(contains(r.err, c.message), r.err);
    }
  }
  SUBCASE("help") {
    const run_result r = run_scan({"--help"});
    CHECK(r.status == 0);
    CHECK(contains(r.out, "usage: ridgeline scan"));
  }
}

}  // namespace ridgeline_test_scan_cli
