// The `ridgeline` executable, run as a child process: simulate -> extract against the truth,
// axis cols on a transposed frame, every method, bad inputs, usage errors and the demo.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/sim/scenarios.hpp"
#include "tool_test_support.hpp"

#ifndef RIDGELINE_CLI_PATH
#error "RIDGELINE_CLI_PATH must name the ridgeline executable (tests/tools/CMakeLists.txt)."
#endif

namespace {

namespace fs = std::filesystem;
using ridgeline::io::point_row;


using tool_test::run_result;
using tool_test::run_tool;

std::vector<point_row> parse_table(const std::string& csv) {
  std::vector<point_row> rows;
  const ridgeline::io::outcome o = ridgeline::io::parse_point_csv(csv, rows);
  CHECK_MESSAGE(o.ok(), o.error);
  return rows;
}

std::size_t count_lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

std::vector<std::string> frame_files(const fs::path& dir, int frames) {
  std::vector<std::string> files;
  for (int n = 0; n < frames; ++n) {
    std::string num = std::to_string(n);
    num.insert(0, 4 - num.size(), '0');
    files.push_back((dir / ("frame_" + num + ".pgm")).string());
  }
  return files;
}

// The extract output against simulate's truth.csv, line for line.
void check_against_truth(const std::string& csv, const fs::path& truth_csv, int frames, int rows_per_frame,
                         double tolerance_px, double min_found_share) {
  CHECK(csv.compare(0, 12, "frame,row,x\n") == 0);
  CHECK(count_lines(csv) == static_cast<std::size_t>(frames * rows_per_frame + 1));
  const std::vector<point_row> got = parse_table(csv);
  const std::vector<point_row> truth = parse_table(tool_test::read_file(truth_csv));
  REQUIRE(got.size() == static_cast<std::size_t>(frames * rows_per_frame));
  REQUIRE(truth.size() == got.size());
  std::size_t truth_rows = 0, found = 0, far = 0, not_q8 = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    CHECK(got[i].frame == static_cast<std::int64_t>(i) / rows_per_frame);
    CHECK(got[i].row == static_cast<std::int64_t>(i) % rows_per_frame);
    CHECK(truth[i].frame == got[i].frame);
    CHECK(truth[i].row == got[i].row);
    if (got[i].has_x && std::floor(got[i].x * 256.0) != got[i].x * 256.0) ++not_q8;
    if (!truth[i].has_x) continue;
    ++truth_rows;
    if (!got[i].has_x) continue;
    ++found;
    const double e = std::fabs(got[i].x - truth[i].x);
    worst = e > worst ? e : worst;
    if (e > tolerance_px) ++far;
  }
  CHECK(not_q8 == 0);
  CHECK_MESSAGE(far == 0, "worst error " << worst << " px");
  CHECK(truth_rows > 0);
  CHECK(static_cast<double>(found) >= min_found_share * static_cast<double>(truth_rows));
}

}  // namespace

TEST_SUITE("cli") {

TEST_CASE("cli: simulate a clean sequence, extract it, compare with the truth") {
  const fs::path dir = tool_test::fresh_dir("clean");
  const run_result sim = run_tool({"simulate", "--scenario", "clean", "--frames", "3", "--out", dir.string()});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  CHECK(fs::exists(dir / "truth.csv"));
  const std::vector<std::string> files = frame_files(dir, 3);
  for (const std::string& f : files) CHECK(fs::exists(f));
  CHECK_FALSE(fs::exists(dir / "frame_0003.pgm"));

  const ridgeline::io::pgm_read_result first = ridgeline::io::read_pgm_file(files[0]);
  REQUIRE(first.ok());
  CHECK(first.image.width_px == 640);
  CHECK(first.image.height_px == 480);
  CHECK(first.image.maxval == 255);

  std::vector<std::string> args = {"extract"};
  args.insert(args.end(), files.begin(), files.end());
  const run_result ex = run_tool(args);
  REQUIRE(ex.exited);
  CHECK(ex.status == 0);
  CHECK(ex.err.empty());
  check_against_truth(ex.out, dir / "truth.csv", 3, 480, 0.1, 0.999);

  // The same with an explicit --method dwmf --axis rows, and with the flags after the files.
  args.insert(args.begin() + 1, {"--method=dwmf", "--axis", "rows"});
  CHECK(run_tool(args).out == ex.out);
}

TEST_CASE("cli: a 12-bit sequence is written as 16-bit PGM with maxval 4095 and extracts") {
  const fs::path dir = tool_test::fresh_dir("bit12");
  const run_result sim = run_tool({"simulate", "--scenario=bit12", "--frames=2", "--width=320", "--height=200",
                                   "--seed", "7", "--out", dir.string()});
  REQUIRE_MESSAGE(sim.status == 0, sim.err);
  const std::vector<std::string> files = frame_files(dir, 2);
  const std::string head = tool_test::read_file(files[0]).substr(0, 14);
  CHECK(head == "P5\n320 200\n409");
  const ridgeline::io::pgm_read_result img = ridgeline::io::read_pgm_file(files[0]);
  REQUIRE(img.ok());
  CHECK(img.image.maxval == 4095);
  CHECK(img.image.bit_depth == 12);
  const run_result ex = run_tool({"extract", files[0], files[1]});
  CHECK(ex.status == 0);
  check_against_truth(ex.out, dir / "truth.csv", 2, 200, 0.1, 0.999);
}

TEST_CASE("cli: dropout rows are empty in the truth, and dwmf invents no measured point there") {
  const fs::path dir = tool_test::fresh_dir("dropouts");
  REQUIRE(run_tool({"simulate", "--scenario", "dropouts_long", "--frames", "1", "--out", dir.string()}).status == 0);
  const run_result ex = run_tool({"extract", frame_files(dir, 1)[0]});
  REQUIRE(ex.status == 0);
  const std::vector<point_row> got = parse_table(ex.out);
  const std::vector<point_row> truth = parse_table(tool_test::read_file(dir / "truth.csv"));
  REQUIRE(got.size() == truth.size());
  std::size_t absent = 0, reported = 0;
  for (std::size_t i = 0; i < got.size(); ++i)
    if (!truth[i].has_x) {
      ++absent;
      reported += got[i].has_x;
    }
  CHECK(absent >= 60);  // gaps of 30 and 40 rows (gap repair fills at most 4)
  CHECK(reported == 0);
}

TEST_CASE("cli: --axis cols on the transposed frame gives the same x as rows on the original") {
  const fs::path dir = tool_test::fresh_dir("transpose");
  REQUIRE(run_tool({"simulate", "--scenario", "noisy", "--frames", "1", "--width", "300", "--height", "200",
                    "--out", dir.string()}).status == 0);
  const std::string original = frame_files(dir, 1)[0];
  const ridgeline::io::pgm_read_result r = ridgeline::io::read_pgm_file(original);
  REQUIRE(r.ok());
  const std::int32_t w = r.image.width_px, h = r.image.height_px;
  std::vector<std::uint8_t> t(r.image.pixels8.size());
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      t[static_cast<std::size_t>(x) * h + y] = r.image.pixels8[static_cast<std::size_t>(y) * w + x];
  const std::string transposed = (dir / "transposed.pgm").string();
  REQUIRE(ridgeline::io::write_pgm_file(transposed, ridgeline::image_view<std::uint8_t>(t.data(), h, w, h), 255).ok());

  for (const char* method : {"dwmf", "ggcm", "steger"}) {
    CAPTURE(method);
    const run_result rows = run_tool({"extract", "--method", method, original});
    const run_result cols = run_tool({"extract", "--method", method, "--axis", "cols", transposed});
    REQUIRE(rows.status == 0);
    REQUIRE(cols.status == 0);
    CHECK(count_lines(cols.out) == static_cast<std::size_t>(h + 1));
    CHECK(cols.out == rows.out);
  }
}

TEST_CASE("cli: ggcm and steger produce a full table") {
  const fs::path dir = tool_test::fresh_dir("methods");
  REQUIRE(run_tool({"simulate", "--scenario", "clean", "--frames", "2", "--width", "256", "--height", "100",
                    "--out", dir.string()}).status == 0);
  const std::vector<std::string> files = frame_files(dir, 2);
  for (const char* method : {"ggcm", "steger"}) {
    CAPTURE(method);
    const run_result ex = run_tool({"extract", "--method", method, files[0], files[1]});
    REQUIRE(ex.status == 0);
    CHECK(ex.err.empty());
    CHECK(count_lines(ex.out) == 201u);
    const std::vector<point_row> got = parse_table(ex.out);
    REQUIRE(got.size() == 200u);
    std::size_t with_x = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
      CHECK(got[i].frame == static_cast<std::int64_t>(i / 100));
      CHECK(got[i].row == static_cast<std::int64_t>(i % 100));
      with_x += got[i].has_x;
    }
    CHECK(with_x >= 190u);
  }
  // The baselines' own parameters.
  CHECK(run_tool({"extract", "--method", "ggcm", "--threshold", "40", files[0]}).status == 0);
  CHECK(run_tool({"extract", "--method", "steger", "--sigma", "1.5", "--curvature", "2", files[0]}).status == 0);
  CHECK(run_tool({"extract", "--k", "20", "--filter", "5", "--policy", "strongest", files[0]}).status == 0);
  // The centre estimators (extractor_config::centre): a point on nearly every row each, cog the
  // default's output exactly, and the others within a tenth of a pixel of it on a clean stripe.
  const run_result def = run_tool({"extract", files[0]});
  REQUIRE(def.status == 0);
  const std::vector<point_row> def_rows = parse_table(def.out);
  for (const char* centre : {"cog", "peak", "two", "robust"}) {
    CAPTURE(centre);
    const run_result ex = run_tool({"extract", "--centre", centre, files[0]});
    REQUIRE(ex.status == 0);
    const std::vector<point_row> got = parse_table(ex.out);
    REQUIRE(got.size() == def_rows.size());
    std::size_t close = 0;
    for (std::size_t i = 0; i < got.size(); ++i)
      close += got[i].has_x && def_rows[i].has_x && std::fabs(got[i].x - def_rows[i].x) < 0.1;
    CHECK(close >= 95u);
    if (std::string(centre) == "cog") CHECK(ex.out == def.out);
  }
  // --weight linear changes the centres (equation 9's weights are the default), within a tenth
  // of a pixel on a clean stripe; --weight density is the default exactly.
  const run_result lin = run_tool({"extract", "--centre", "peak", "--weight", "linear", files[0]});
  REQUIRE(lin.status == 0);
  CHECK(run_tool({"extract", "--weight", "density", files[0]}).out == def.out);
  CHECK(lin.out != run_tool({"extract", "--centre", "peak", files[0]}).out);
  // The new policies run; nearest follows the previous line's point, so on one clean stripe it
  // gives the default's points.
  CHECK(run_tool({"extract", "--policy", "nearest", files[0]}).out == def.out);
  CHECK(run_tool({"extract", "--policy", "leading-edge", files[0]}).status == 0);
}

TEST_CASE("cli: extract's K is automatic by default, --k N fixes it") {
  // A dim, thin stripe (peak 30 DN, FWHM 1.5 px, noise 1 DN) with two long gaps: the fixed K = 12
  // misses most of it, the automatic K finds it and reports nothing in the gaps.
  const fs::path dir = tool_test::fresh_dir("kauto");
  const int w = 320, h = 240;
  const ridgeline::sim::stripe_scenario sc = ridgeline::sim::make_dim_thin_scenario(w, h, 30.0, 1.5, 1.0, 6.0);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w * h));
  std::vector<ridgeline::sim::truth_row> truth(static_cast<std::size_t>(h));
  ridgeline::mutable_image_view<std::uint8_t> mv{px.data(), w, h, w, 8};
  REQUIRE(ridgeline::sim::render_stripe_frame(sc, 21, mv, truth.data(), truth.size()) == ridgeline::status::ok);
  const std::string file = (dir / "dim.pgm").string();
  REQUIRE(ridgeline::io::write_pgm_file(file, mv.view(), 255).ok());
  const run_result dflt = run_tool({"extract", file});
  const run_result automatic = run_tool({"extract", "--k", "auto", file});
  const run_result fixed = run_tool({"extract", "--k", "12", file});
  REQUIRE(dflt.status == 0);
  REQUIRE(automatic.status == 0);
  REQUIRE(fixed.status == 0);
  CHECK(dflt.out == automatic.out);
  auto count = [&](const std::string& out, long& found, long& present, long& in_gaps) {
    const std::vector<point_row> rows = parse_table(out);
    REQUIRE(rows.size() == truth.size());
    found = present = in_gaps = 0;
    for (std::size_t y = 0; y < rows.size(); ++y) {
      if (truth[y].present) {
        ++present;
        found += rows[y].has_x ? 1 : 0;
      } else {
        // Rows of the two long gaps (more than 4 rows from any present row) stay empty.
        bool near = false;
        for (std::size_t d = 1; d <= 4 && !near; ++d)
          near = (y >= d && truth[y - d].present) || (y + d < truth.size() && truth[y + d].present);
        in_gaps += !near && rows[y].has_x ? 1 : 0;
      }
    }
  };
  long found = 0, present = 0, in_gaps = 0;
  count(automatic.out, found, present, in_gaps);
  CHECK(found >= present * 99 / 100);
  CHECK(in_gaps == 0);
  count(fixed.out, found, present, in_gaps);
  CHECK(found < present * 6 / 10);
}

TEST_CASE("cli: bad inputs exit 1 with the file name and the reason, never a signal") {
  const fs::path dir = tool_test::fresh_dir("bad");
  struct bad_case {
    const char* name;
    std::string content;  // empty with write=false: the file is not created
    bool write;
    const char* reason;
  };
  const std::vector<bad_case> cases = {
      {"magic.pgm", "P2\n2 2\n255\n1 2 3 4\n", true, "P2"},
      {"colour.pgm", "P6\n2 2\n255\n" + std::string(12, 'x'), true, "PPM"},
      {"garbage.pgm", "this is not an image", true, "not a PGM file"},
      {"truncated.pgm", "P5\n640 480\n255\n" + std::string(1000, 'x'), true,
       "truncated pixel data: expected 307200 bytes, found 1000"},
      {"zero.pgm", "P5\n0 480\n255\n", true, "width is 0"},
      {"zero_height.pgm", "P5\n640 0\n255\n", true, "height is 0"},
      {"maxval0.pgm", "P5\n4 4\n0\n" + std::string(16, 'x'), true, "maxval 0"},
      {"huge.pgm", "P5\n100000 100000\n255\n", true, "exceeds the limit"},
      {"many_pixels.pgm", "P5\n60000 60000\n255\n", true, "more than the limit"},
      {"badnum.pgm", "P5\n64 abc\n255\n", true, "expected the height"},
      {"empty.pgm", "", true, "empty file"},
      {"missing.pgm", "", false, "cannot open"},
      {"wide_line.pgm", "P5\n9000 1\n255\n" + std::string(9000, '\0'), true, "capacity of 8192 px"},
  };
  for (const bad_case& c : cases) {
    CAPTURE(c.name);
    const fs::path p = dir / c.name;
    if (c.write) tool_test::write_file(p, c.content);
    const run_result r = run_tool({"extract", p.string()});
    CHECK_MESSAGE(r.exited, "killed by signal " << r.signal);
    CHECK(r.status == 1);
    CHECK(r.out == "frame,row,x\n");
    CHECK(r.err.find("ridgeline extract: " + p.string() + ": ") == 0);
    CHECK_MESSAGE(r.err.find(c.reason) != std::string::npos, r.err);
  }
  // A directory is unreadable.
  const run_result d = run_tool({"extract", dir.string()});
  CHECK(d.exited);
  CHECK(d.status == 1);
  CHECK(d.err.find(dir.string()) != std::string::npos);
  // A tall frame is fine along rows but too long for axis cols.
  tool_test::write_file(dir / "tall.pgm", "P5\n4 9000\n255\n" + std::string(36000, '\0'));
  CHECK(run_tool({"extract", (dir / "tall.pgm").string()}).status == 0);
  const run_result tall = run_tool({"extract", "--axis", "cols", (dir / "tall.pgm").string()});
  CHECK(tall.status == 1);
  CHECK(tall.err.find("columns are 9000 px long") != std::string::npos);
}

TEST_CASE("cli: the rows of good files before a bad one stay printed, nothing after it") {
  const fs::path dir = tool_test::fresh_dir("mixed");
  REQUIRE(run_tool({"simulate", "--scenario", "clean", "--frames", "2", "--width", "128", "--height", "50",
                    "--out", dir.string()}).status == 0);
  const std::vector<std::string> files = frame_files(dir, 2);
  tool_test::write_file(dir / "bad.pgm", "P5\n128 50\n255\n" + std::string(10, 'x'));
  const run_result r = run_tool({"extract", files[0], (dir / "bad.pgm").string(), files[1]});
  CHECK(r.exited);
  CHECK(r.status == 1);
  CHECK(count_lines(r.out) == 51u);
  const std::vector<point_row> rows = parse_table(r.out);
  REQUIRE(rows.size() == 50u);
  CHECK(rows.back().frame == 0);
  CHECK(r.err == "ridgeline extract: " + (dir / "bad.pgm").string() +
                     ": truncated pixel data: expected 6400 bytes, found 10\n");
}

TEST_CASE("cli: usage errors exit 2 with the usage on stderr; help exits 0") {
  const run_result unknown_flag = run_tool({"extract", "--frobnicate", "x.pgm"});
  CHECK(unknown_flag.status == 2);
  CHECK(unknown_flag.out.empty());
  CHECK(unknown_flag.err.find("unknown option '--frobnicate'") != std::string::npos);
  CHECK(unknown_flag.err.find("usage: ridgeline extract") != std::string::npos);

  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {},
           {"frobnicate"},
           {"--frobnicate"},
           {"extract"},
           {"extract", "--method", "magic", "a.pgm"},
           {"extract", "--axis", "diagonal", "a.pgm"},
           {"extract", "--k", "0", "a.pgm"},
           {"extract", "--k", "automatic", "a.pgm"},
           {"extract", "--filter", "4", "a.pgm"},
           {"extract", "--policy", "all", "a.pgm"},
           {"extract", "--centre", "median", "a.pgm"},
           {"extract", "--weight", "heavy", "a.pgm"},
           {"extract", "--sigma", "9", "a.pgm"},
           {"extract", "a.pgm", "--method"},
           {"simulate", "--out", "x"},
           {"simulate", "--scenario", "nosuch", "--out", "x"},
           {"simulate", "--scenario", "clean"},
           {"simulate", "--scenario", "clean", "--frames", "0", "--out", "x"},
           {"simulate", "--scenario", "clean", "--width", "100000", "--out", "x"},
           {"simulate", "--list=yes"},
           {"demo", "--scenario", "nosuch"},
           {"demo", "--frames", "-1"},
           {"demo", "extra"},
           {"help", "nosuch"},
       }) {
    std::string joined;
    for (const std::string& a : args) joined += a + " ";
    CAPTURE(joined);
    const run_result r = run_tool(args);
    CHECK(r.exited);
    CHECK(r.status == 2);
    CHECK(r.out.empty());
    CHECK(r.err.find("ridgeline") == 0);
  }

  const run_result help = run_tool({"--help"});
  CHECK(help.status == 0);
  CHECK(help.out.find("usage: ridgeline <command>") == 0);
  CHECK(help.out.find("exit status") != std::string::npos);
  for (const char* cmd : {"extract", "simulate", "demo"}) {
    CAPTURE(cmd);
    const run_result h = run_tool({"help", cmd});
    CHECK(h.status == 0);
    CHECK(h.out.find(std::string("usage: ridgeline ") + cmd) == 0);
    CHECK(run_tool({cmd, "--help"}).out == h.out);
  }
  CHECK(run_tool({"--version"}).out.find("ridgeline ") == 0);
}

TEST_CASE("cli: simulate --list names every scenario") {
  const run_result r = run_tool({"simulate", "--list"});
  CHECK(r.status == 0);
  CHECK(r.out ==
        "clean\nnoisy\nspeckle\nreflection55\nhalo_glints\nsaturated\ndropouts_short\ndropouts_long\nbit12\n");
}

TEST_CASE("cli: the demo prints its table, and dwmf invents no point in dropouts") {
  const run_result r = run_tool({"demo", "--frames", "2", "--width", "320", "--height", "240", "--scenario",
                                 "clean,dropouts_long", "--scenario", "bit12"});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(r.err.empty());
  CHECK(r.out.find("320 x 240 px, 3 scenarios, 6 frames") != std::string::npos);
  for (const char* word : {"clean ", "dropouts_long ", "bit12 ", "dwmf", "ggcm", "steger", "ms/frame"})
    CHECK_MESSAGE(r.out.find(word) != std::string::npos, word);
  // The dwmf line of dropouts_long: scenario method found% rms outl% invented filled ...
  const std::size_t at = r.out.find("\ndropouts_long ");
  REQUIRE(at != std::string::npos);
  const std::string line = r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1);
  std::vector<std::string> words;
  for (std::size_t i = 0; i < line.size();) {
    const std::size_t j = line.find_first_not_of(' ', i);
    if (j == std::string::npos) break;
    const std::size_t k = line.find(' ', j);
    words.push_back(line.substr(j, k == std::string::npos ? std::string::npos : k - j));
    i = k == std::string::npos ? line.size() : k;
  }
  REQUIRE(words.size() >= 7);
  CHECK(words[1] == "dwmf");
  CHECK(words[2] == "100.00");
  CHECK(words[5] == "0");
  for (std::size_t i = 0; i < r.out.size();) {  // every line fits 100 columns
    const std::size_t e = r.out.find('\n', i);
    CHECK(e - i <= 100u);
    i = e + 1;
  }
}

}  // TEST_SUITE("cli")
