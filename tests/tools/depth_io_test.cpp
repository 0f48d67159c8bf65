// The depth-map files of the io library (depth.pgm + depth.json, PNG preview, PLY, CSV) and
// the volume analysis (analyse_depth_map, volume_report_json), in memory and in a scratch
// directory. The PNG is decoded by an independent minimal parser written here (its own CRC-32
// and Adler-32), so a bug shared by writer and reader cannot hide.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "depth_scene.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/pgm.hpp"
#include "ridgeline/io/volume_report.hpp"
#include "tool_test_support.hpp"

namespace {

namespace io = ridgeline::io;
using ridgeline::depth_invalid_um;

// --- An independent PNG reader: signature, chunks with CRC, IHDR, stored-block zlib ---------

std::uint32_t bitwise_crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::uint32_t slow_adler32(const std::vector<std::uint8_t>& v) {
  std::uint64_t a = 1, b = 0;
  for (std::uint8_t x : v) {
    a = (a + x) % 65521;
    b = (b + a) % 65521;
  }
  return static_cast<std::uint32_t>((b << 16) | a);
}

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

struct png_decoded {
  std::string error;  // empty when the file is good
  std::uint32_t width = 0, height = 0;
  int bit_depth = 0, colour_type = 0, compression = 0, filter = 0, interlace = 0;
  int idat_chunks = 0, stored_blocks = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3
};

png_decoded decode_png(const std::vector<std::uint8_t>& f) {
  png_decoded d;
  static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (f.size() < 8 || std::memcmp(f.data(), sig, 8) != 0) return d.error = "bad signature", d;
  std::size_t p = 8;
  std::vector<std::uint8_t> z;
  bool ihdr = false, iend = false;
  while (p < f.size()) {
    if (f.size() - p < 12) return d.error = "truncated chunk", d;
    const std::uint32_t len = be32(&f[p]);
    if (f.size() - p - 12 < len) return d.error = "chunk longer than the file", d;
    const std::string type(reinterpret_cast<const char*>(&f[p + 4]), 4);
    const std::uint8_t* data = &f[p + 8];
    if (bitwise_crc32(&f[p + 4], len + 4) != be32(&f[p + 8 + len])) return d.error = "bad CRC in " + type, d;
    if (!ihdr && type != "IHDR") return d.error = "first chunk is not IHDR", d;
    if (type == "IHDR") {
      if (len != 13) return d.error = "IHDR length", d;
      ihdr = true;
      d.width = be32(data);
      d.height = be32(data + 4);
      d.bit_depth = data[8];
      d.colour_type = data[9];
      d.compression = data[10];
      d.filter = data[11];
      d.interlace = data[12];
    } else if (type == "IDAT") {
      ++d.idat_chunks;
      z.insert(z.end(), data, data + len);
    } else if (type == "IEND") {
      iend = true;
      p += 12 + len;
      break;
    }
    p += 12 + len;
  }
  if (!iend || p != f.size()) return d.error = "no IEND at the end", d;
  // zlib: CMF, FLG, stored blocks, Adler-32.
  if (z.size() < 6 || (z[0] & 0x0f) != 8 || ((z[0] << 8) | z[1]) % 31 != 0 || (z[1] & 0x20) != 0)
    return d.error = "bad zlib header", d;
  std::size_t q = 2;
  std::vector<std::uint8_t> raw;
  for (;;) {
    if (q + 5 > z.size()) return d.error = "truncated deflate block", d;
    const std::uint8_t hdr = z[q];
    if ((hdr >> 1) != 0) return d.error = "not a stored block", d;
    const std::uint32_t len = z[q + 1] | (std::uint32_t{z[q + 2]} << 8);
    const std::uint32_t nlen = z[q + 3] | (std::uint32_t{z[q + 4]} << 8);
    if ((len ^ 0xffffu) != nlen) return d.error = "LEN / NLEN mismatch", d;
    q += 5;
    if (z.size() - q < len) return d.error = "stored block beyond the data", d;
    raw.insert(raw.end(), z.begin() + static_cast<std::ptrdiff_t>(q), z.begin() + static_cast<std::ptrdiff_t>(q + len));
    q += len;
    ++d.stored_blocks;
    if (hdr & 1) break;
  }
  if (z.size() - q != 4) return d.error = "bad zlib trailer length", d;
  if (be32(&z[q]) != slow_adler32(raw)) return d.error = "bad Adler-32", d;
  const std::size_t stride = 1 + 3 * static_cast<std::size_t>(d.width);
  if (raw.size() != stride * d.height) return d.error = "wrong amount of pixel data", d;
  for (std::uint32_t y = 0; y < d.height; ++y) {
    if (raw[y * stride] != 0) return d.error = "filter type is not 0", d;
    d.rgb.insert(d.rgb.end(), raw.begin() + static_cast<std::ptrdiff_t>(y * stride + 1),
                 raw.begin() + static_cast<std::ptrdiff_t>((y + 1) * stride));
  }
  return d;
}

std::string text_of(const std::vector<std::uint8_t>& v) { return std::string(v.begin(), v.end()); }

std::vector<std::uint8_t> scene_pgm(io::depth_map_data& d, io::depth_encoding& enc) {
  enc = io::choose_depth_encoding(d.view());
  std::vector<std::uint8_t> pgm;
  REQUIRE(io::encode_depth_pgm(d.view(), enc, pgm).ok());
  return pgm;
}

}  // namespace

TEST_CASE("depth map directory: written and read back cell for cell") {
  io::depth_map_data d = depth_scene::make();
  const auto dir = tool_test::fresh_dir("depth_io_roundtrip");
  io::depth_encoding enc;
  const io::outcome w = io::write_depth_map_dir(dir.string(), d.view(), &enc);
  REQUIRE_MESSAGE(w.ok(), w.error);
  CHECK(enc.z_scale_um == 1);
  CHECK(enc.max_error_um == 0);
  io::depth_map_data back;
  const io::outcome r = io::read_depth_map_dir(dir.string(), back);
  REQUIRE_MESSAGE(r.ok(), r.error);
  CHECK(back.width_cells == d.width_cells);
  CHECK(back.height_cells == d.height_cells);
  CHECK(back.dx_um == d.dx_um);
  CHECK(back.dy_um == d.dy_um);
  CHECK(back.x0_um == d.x0_um);
  CHECK(back.y0_um == d.y0_um);
  CHECK(back.heights_um == d.heights_um);
  // The files are what the format says.
  const std::string json = tool_test::read_file(dir / "depth.json");
  CHECK(json.find("\"format\": \"ridgeline-depth-map\"") != std::string::npos);
  CHECK(json.find("\"version\": 1") != std::string::npos);
  CHECK(json.find("\"invalid\": 0") != std::string::npos);
  const io::pgm_read_result pgm = io::read_pgm_file((dir / "depth.pgm").string());
  REQUIRE(pgm.ok());
  CHECK(pgm.image.maxval == 65535);
  CHECK(pgm.image.width_px == depth_scene::width);
  std::int64_t lo = INT64_MAX;
  for (std::int32_t v : d.heights_um)
    if (v != depth_invalid_um && v < lo) lo = v;
  CHECK(enc.z_offset_um == lo - 1);  // the lowest height is sample 1
  CHECK(pgm.image.pixels16[static_cast<std::size_t>(depth_scene::shadow_i0)] == 0);  // invalid -> 0
}

TEST_CASE("depth map encoding: a range beyond 65534 um takes a coarser scale, error <= scale / 2") {
  io::depth_map_data d;
  d.width_cells = 64;
  d.height_cells = 3;
  d.heights_um.resize(64 * 3);
  for (std::size_t k = 0; k < d.heights_um.size(); ++k)
    d.heights_um[k] = -50000 + static_cast<std::int32_t>(k * 200000 / (d.heights_um.size() - 1)) + (k % 7 == 0 ? 3 : 0);
  d.heights_um[5] = depth_invalid_um;
  const io::depth_encoding enc = io::choose_depth_encoding(d.view());
  CHECK(enc.z_scale_um == 4);  // ceil(200003 / 65534)
  CHECK(enc.max_error_um == 2);
  std::vector<std::uint8_t> pgm;
  REQUIRE(io::encode_depth_pgm(d.view(), enc, pgm).ok());
  io::depth_map_data back;
  const io::outcome r = io::decode_depth_map(io::format_depth_json(d.view(), enc), pgm.data(), pgm.size(), back);
  REQUIRE_MESSAGE(r.ok(), r.error);
  std::int64_t worst = 0;
  for (std::size_t k = 0; k < d.heights_um.size(); ++k) {
    if (d.heights_um[k] == depth_invalid_um) {
      CHECK(back.heights_um[k] == depth_invalid_um);
      continue;
    }
    const std::int64_t e = std::llabs(static_cast<long long>(back.heights_um[k]) - d.heights_um[k]);
    worst = e > worst ? e : worst;
  }
  CHECK(worst <= 2);
  // A height outside a given encoding is refused, naming the cell.
  io::depth_encoding tight{0, 1, 0};
  std::vector<std::uint8_t> bad;
  const io::outcome o = io::encode_depth_pgm(d.view(), tight, bad);
  CHECK_FALSE(o.ok());
  CHECK(o.error.find("cell (0, 0)") != std::string::npos);
}

TEST_CASE("depth map reader: corrupt, truncated and mismatched files fail with a clear message") {
  io::depth_map_data d = depth_scene::make();
  io::depth_encoding enc;
  const std::vector<std::uint8_t> pgm = scene_pgm(d, enc);
  const std::string json = io::format_depth_json(d.view(), enc);
  io::depth_map_data out;
  auto fails_with = [&](const std::string& j, const std::vector<std::uint8_t>& p, const std::string& needle) {
    const io::outcome o = io::decode_depth_map(j, p.data(), p.size(), out);
    CHECK_FALSE(o.ok());
    CHECK_MESSAGE(o.error.find(needle) != std::string::npos, o.error);
  };
  REQUIRE(io::decode_depth_map(json, pgm.data(), pgm.size(), out).ok());

  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string j = json;
    const std::size_t at = j.find(from);
    REQUIRE(at != std::string::npos);
    return j.replace(at, from.size(), to);
  };
  fails_with(replaced("\"width\": 400", "\"width\": 401"), pgm, "depth.pgm: 400 x 300 cells, but depth.json says 401 x 300");
  fails_with(replaced("\"height\": 300", "\"height\": 3"), pgm, "says 400 x 3");
  fails_with(replaced("\"version\": 1", "\"version\": 2"), pgm, "unsupported version 2");
  fails_with(replaced("ridgeline-depth-map", "something-else"), pgm, "field \"format\"");
  fails_with(replaced("\"dx_um\": 100,\n", ""), pgm, "missing field \"dx_um\"");
  fails_with(replaced("\"dx_um\": 100", "\"dx_um\": 0"), pgm, "\"dx_um\" must be an integer");
  fails_with(replaced("\"dy_um\": 100", "\"dy_um\": 1.5"), pgm, "found 1.5");
  fails_with(replaced("\"z_scale_um\": 1", "\"z_scale_um\": \"1\""), pgm, "z_scale_um");
  fails_with(replaced("\"invalid\": 0", "\"invalid\": 65535"), pgm, "\"invalid\"");
  fails_with(replaced("\"z_offset_um\": ", "\"z_offset_um\": 2147483000"), pgm, "z_offset_um");
  fails_with(replaced("\"image\": \"depth.pgm\"", "\"image\": \"../x.pgm\""), pgm, "\"image\"");
  fails_with(replaced(",\n  \"height\"", "\n  \"height\""), pgm, "line 6, column 3: expected ',' or '}'");
  fails_with("", pgm, "line 1, column 1: expected a JSON object");
  fails_with("[1, 2]", pgm, "expected a JSON object");
  fails_with(json + "x", pgm, "unexpected text after the JSON object");
  // Every truncation of the sidecar fails (the object never closes), none crashes.
  for (std::size_t n = 0; n + 1 < json.size(); ++n) {
    const io::outcome o = io::decode_depth_map(json.substr(0, n), pgm.data(), pgm.size(), out);
    CHECK_FALSE(o.ok());
  }
  // Mutated bytes: either a clean success or a message, never a crash.
  for (std::size_t n = 0; n < json.size(); ++n)
    for (const char c : {'\0', '"', '{', '9', '-', '\\', 'e'}) {
      std::string j = json;
      j[n] = c;
      (void)io::decode_depth_map(j, pgm.data(), pgm.size(), out).ok();
    }

  // The image.
  std::vector<std::uint8_t> cut(pgm.begin(), pgm.begin() + static_cast<std::ptrdiff_t>(pgm.size() - 1000));
  fails_with(json, cut, "depth.pgm: truncated pixel data: expected 240000 bytes, found 239000");
  fails_with(json, {}, "depth.pgm: empty file");
  fails_with(json, tool_test::bytes_of("P6\n1 1\n255\nabc"), "depth.pgm: a PPM colour image");
  std::vector<std::uint8_t> eight;
  std::vector<std::uint8_t> px(static_cast<std::size_t>(depth_scene::width) * depth_scene::height, 7);
  REQUIRE(io::encode_pgm(ridgeline::image_view<std::uint8_t>(px.data(), depth_scene::width, depth_scene::height,
                                                               depth_scene::width, 8),
                           255, eight)
              .ok());
  fails_with(json, eight, "maxval 255, expected a 16-bit depth image with maxval 65535");
  for (std::size_t n = 0; n < 40; ++n) {
    std::vector<std::uint8_t> head(pgm.begin(), pgm.begin() + static_cast<std::ptrdiff_t>(n));
    CHECK_FALSE(io::decode_depth_map(json, head.data(), head.size(), out).ok());
  }

  // Files: missing directory and missing image name the file.
  const auto dir = tool_test::fresh_dir("depth_io_missing");
  io::outcome o = io::read_depth_map_dir((dir / "nothing").string(), out);
  CHECK_FALSE(o.ok());
  CHECK(o.error.find("depth.json: cannot open") == 0);
  tool_test::write_file(dir / "depth.json", json);
  o = io::read_depth_map_dir(dir.string(), out);
  CHECK_FALSE(o.ok());
  CHECK(o.error.find("depth.pgm: cannot open") == 0);
}

TEST_CASE("PNG preview: valid chunks and CRCs, stored deflate blocks that inflate to the colours") {
  io::depth_map_data d = depth_scene::make();
  std::vector<std::uint8_t> png;
  REQUIRE(io::encode_depth_png(d.view(), io::depth_png_options{}, png).ok());
  const png_decoded p = decode_png(png);
  REQUIRE_MESSAGE(p.error.empty(), p.error);
  CHECK(p.width == static_cast<std::uint32_t>(depth_scene::width));
  CHECK(p.height == static_cast<std::uint32_t>(depth_scene::height));
  CHECK(p.bit_depth == 8);
  CHECK(p.colour_type == 2);
  CHECK(p.compression == 0);
  CHECK(p.filter == 0);
  CHECK(p.interlace == 0);
  CHECK(p.idat_chunks == 1);
  CHECK(p.stored_blocks == 6);  // 300 * 1201 bytes in blocks of 65535
  // Every pixel: black where invalid, else the table entry of its height in [min, max].
  std::int64_t lo = INT64_MAX, hi = INT64_MIN;
  for (std::int32_t v : d.heights_um)
    if (v != depth_invalid_um) {
      lo = v < lo ? v : lo;
      hi = v > hi ? v : hi;
    }
  const auto& lut = io::viridis_table();
  std::size_t wrong = 0, invalid = 0;
  for (std::size_t k = 0; k < d.heights_um.size(); ++k) {
    std::array<std::uint8_t, 3> want{{0, 0, 0}};
    if (d.heights_um[k] != depth_invalid_um) {
      const double u = static_cast<double>(d.heights_um[k] - lo) / static_cast<double>(hi - lo);
      want = lut[static_cast<std::size_t>(u * 255.0 + 0.5)];
    } else {
      ++invalid;
    }
    if (p.rgb[3 * k] != want[0] || p.rgb[3 * k + 1] != want[1] || p.rgb[3 * k + 2] != want[2]) ++wrong;
  }
  CHECK(invalid > 3000);
  CHECK(wrong == 0);
  // viridis: dark blue-purple to yellow, green rising monotonically.
  CHECK(lut[0][0] == 0x44);
  CHECK(lut[0][2] == 0x54);
  CHECK(lut[255][0] == 0xfd);
  CHECK(lut[255][1] == 0xe7);
  for (std::size_t i = 1; i < 256; ++i) CHECK(lut[i][1] >= lut[i - 1][1]);

  // A larger map: several IDAT chunks (1 MiB each) and a fixed range with clamping.
  io::depth_map_data big;
  big.width_cells = 700;
  big.height_cells = 520;
  big.heights_um.resize(700 * 520);
  for (std::size_t k = 0; k < big.heights_um.size(); ++k) big.heights_um[k] = static_cast<std::int32_t>(k % 1000) - 100;
  io::depth_png_options opt;
  opt.auto_range = false;
  opt.z_min_um = 0;
  opt.z_max_um = 510;
  opt.invalid_rgb = {{128, 128, 128}};
  big.heights_um[1] = depth_invalid_um;
  std::vector<std::uint8_t> png2;
  REQUIRE(io::encode_depth_png(big.view(), opt, png2).ok());
  const png_decoded q = decode_png(png2);
  REQUIRE_MESSAGE(q.error.empty(), q.error);
  CHECK(q.idat_chunks == 2);
  CHECK(q.rgb[0] == lut[0][0]);  // -100 clamps to the minimum
  CHECK(q.rgb[3] == 128);        // invalid: the chosen grey
  const std::size_t k = 100 + 255;  // 255 um -> index 128
  CHECK(q.rgb[3 * k + 1] == lut[128][1]);
  const std::size_t top = 900;  // 800 um: clamps to the maximum
  CHECK(q.rgb[3 * top + 1] == lut[255][1]);

  // Corruption is seen by the parser (it is a real check, not a tautology).
  std::vector<std::uint8_t> bad = png;
  bad[40] ^= 0x01;
  CHECK_FALSE(decode_png(bad).error.empty());
  CHECK(io::adler32(reinterpret_cast<const std::uint8_t*>("Wikipedia"), 9) == 0x11E60398u);
  io::depth_png_options backwards;
  backwards.auto_range = false;
  backwards.z_min_um = 5;
  backwards.z_max_um = 4;
  CHECK_FALSE(io::encode_depth_png(d.view(), backwards, png2).ok());
  const auto dir = tool_test::fresh_dir("depth_io_png");
  REQUIRE(io::write_depth_png_file((dir / "preview.png").string(), d.view()).ok());
  CHECK(tool_test::read_file(dir / "preview.png") == text_of(png));
}

TEST_CASE("RGB PNG: any image round-trips through the independent decoder byte for byte") {
  // Sizes that straddle the 65535-byte stored-block limit, so several blocks are tested.
  const std::int32_t sizes[][2] = {{1, 1}, {7, 3}, {300, 80}, {129, 257}};
  std::uint32_t state = 12345u;
  for (const auto& sz : sizes) {
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(sz[0]) * static_cast<std::size_t>(sz[1]) * 3);
    for (std::uint8_t& b : rgb) {
      state = state * 1664525u + 1013904223u;
      b = static_cast<std::uint8_t>(state >> 24);
    }
    std::vector<std::uint8_t> png;
    REQUIRE(io::encode_rgb_png(sz[0], sz[1], rgb.data(), png).ok());
    const png_decoded p = decode_png(png);
    REQUIRE_MESSAGE(p.error.empty(), p.error);
    CHECK(p.width == static_cast<std::uint32_t>(sz[0]));
    CHECK(p.height == static_cast<std::uint32_t>(sz[1]));
    CHECK(p.colour_type == 2);
    CHECK(p.rgb == rgb);
  }
  std::vector<std::uint8_t> png;
  const std::uint8_t one[3] = {1, 2, 3};
  CHECK_FALSE(io::encode_rgb_png(0, 1, one, png).ok());
  CHECK_FALSE(io::encode_rgb_png(1, 1, nullptr, png).ok());
  CHECK(png.empty());
}

TEST_CASE("PLY and CSV point clouds: valid cells only, mm, exact to the um") {
  io::depth_map_data d;
  d.width_cells = 3;
  d.height_cells = 2;
  d.dx_um = 250;
  d.dy_um = 1000;
  d.x0_um = -500;
  d.y0_um = 1234;
  d.heights_um = {1500, depth_invalid_um, -20, 0, 7, 123456};
  const std::string ply = io::format_depth_ply(d.view());
  CHECK(ply ==
        "ply\nformat ascii 1.0\ncomment ridgeline depth map, valid cells, mm\nelement vertex 5\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n"
        "-0.5 1.234 1.5\n0 1.234 -0.02\n-0.5 2.234 0\n-0.25 2.234 0.007\n0 2.234 123.456\n");
  const std::string csv = io::format_depth_csv(d.view());
  CHECK(csv == "x_mm,y_mm,z_mm\n-0.5,1.234,1.5\n0,1.234,-0.02\n-0.5,2.234,0\n-0.25,2.234,0.007\n0,2.234,123.456\n");
  const auto dir = tool_test::fresh_dir("depth_io_cloud");
  REQUIRE(io::write_depth_ply_file((dir / "m.ply").string(), d.view()).ok());
  REQUIRE(io::write_depth_csv_file((dir / "m.csv").string(), d.view()).ok());
  CHECK(tool_test::read_file(dir / "m.ply") == ply);
  CHECK(tool_test::read_file(dir / "m.csv") == csv);
  io::depth_map_data scene = depth_scene::make();
  const std::string big = io::format_depth_ply(scene.view());
  CHECK(big.find("element vertex " + std::to_string(scene.view().valid_count()) + "\n") != std::string::npos);
}

TEST_CASE("analyse_depth_map: box and spherical cap on a tilted plane") {
  io::depth_map_data d = depth_scene::make();
  const std::vector<std::int32_t> before = d.heights_um;
  io::volume_options opt;
  opt.threshold = io::volume_threshold_mode::fixed;
  opt.threshold_um = 100;
  io::volume_report r;
  const io::outcome o = io::analyse_depth_map(d.view(), opt, r);
  REQUIRE_MESSAGE(o.ok(), o.error);
  CHECK(d.heights_um == before);  // the caller's map is not changed
  CHECK(r.plane.rms_residual_um < 2.5);  // uniform +-3 um noise: sigma 1.73 um (+ rounding)
  CHECK(r.plane_tilt_deg == doctest::Approx(std::atan(std::hypot(0.02, 0.01)) * 57.29577951308232).epsilon(1e-3));
  REQUIRE(r.regions.size() == 2);
  const ridgeline::region_measure& box = r.regions[0].measure;  // first row 50 (the cap starts at row ~100)
  const ridgeline::region_measure& cap = r.regions[1].measure;
  // Box: exact footprint; heights 2000 um +- noise; tolerance 0.05 mm3 (noise and rounding sum
  // to < 0.01 mm3 over 4800 cells, plane error over the box < 0.5 um).
  CHECK(box.cell_count == 4800);
  CHECK(box.area_mm2 == doctest::Approx(48.0));
  CHECK(std::fabs(box.volume_mm3 - depth_scene::box_volume_mm3) < 0.05);
  CHECK(std::fabs(box.centroid_x_mm - depth_scene::box_cx_mm) < 1e-9);
  CHECK(std::fabs(box.centroid_y_mm - depth_scene::box_cy_mm) < 1e-9);
  CHECK(std::fabs(box.max_height_mm - 2.0) < 0.006);
  CHECK(box.x_min_mm == doctest::Approx(5.0));
  CHECK(box.x_max_mm == doctest::Approx(13.0));
  CHECK(box.length_mm == doctest::Approx(8.0));
  CHECK(box.width_mm == doctest::Approx(6.0));
  // Cap: against the discrete truth at the same threshold (0.05 mm3) and the analytic volume:
  // cells below 100 um at the rim are lost, about pi a T^2 / slope = 0.165 mm3 (0.2 %).
  const double discrete = depth_scene::cap_discrete_volume_mm3(100.0);
  CHECK(std::fabs(cap.volume_mm3 - discrete) < 0.05);
  CHECK(std::fabs(cap.volume_mm3 - depth_scene::cap_volume_mm3()) < 0.005 * depth_scene::cap_volume_mm3());
  CHECK(std::fabs(cap.centroid_x_mm - 28.0) < 0.02);
  CHECK(std::fabs(cap.centroid_y_mm - 15.0) < 0.02);
  CHECK(std::fabs(cap.max_height_mm - 2.0) < 0.006);
  CHECK(r.total_volume_above_threshold_mm3 == doctest::Approx(box.volume_mm3 + cap.volume_mm3));
  // The rim-inclusive volume (6 cells, local datum of a 4-cell ring: the scan's defaults) adds
  // the ground round the box (noise, +-3 um: < 0.05 mm3) and the cap's rim below the threshold,
  // which brings the cap to its analytic volume (0.1 %).
  CHECK(std::fabs(r.regions[0].volume_with_rim_mm3 - depth_scene::box_volume_mm3) < 0.05);
  CHECK(std::fabs(r.regions[1].volume_with_rim_mm3 - depth_scene::cap_volume_mm3()) < 0.001 * depth_scene::cap_volume_mm3());
  CHECK(r.regions[1].volume_with_rim_mm3 > cap.volume_mm3);
  CHECK(r.total_volume_mm3 == doctest::Approx(r.regions[0].volume_with_rim_mm3 + r.regions[1].volume_with_rim_mm3));

  const std::string json = io::volume_report_json(r);
  for (const char* key : {"\"format\": \"ridgeline-volume-report\"", "\"regions\": [", "\"volume_mm3\": ",
                          "\"area_mm2\": ", "\"max_height_mm\": ", "\"centroid_mm\": [", "\"threshold_um\": 100",
                          "\"mode\": \"fixed\"", "\"mode\": \"auto\"", "\"max_runs\": 524288", "\"runs\": "})
    CHECK_MESSAGE(json.find(key) != std::string::npos, key);
  const std::string table = io::volume_report_table(r);
  CHECK(table.find("total 2 regions") != std::string::npos);

  // The filters drop regions, counted.
  opt.min_area_mm2 = 60.0;  // the box (48 mm2) goes, the cap (~78 mm2) stays
  REQUIRE(io::analyse_depth_map(d.view(), opt, r).ok());
  CHECK(r.regions.size() == 1);
  CHECK(r.segmentation.dropped_small == 1);
}

TEST_CASE("analyse_depth_map: errors are values with messages") {
  io::volume_report r;
  io::volume_options opt;
  io::depth_map_data empty;
  CHECK(io::analyse_depth_map(empty.view(), opt, r).error == "the depth map is empty");
  io::depth_map_data none;
  none.width_cells = 4;
  none.height_cells = 4;
  none.heights_um.assign(16, depth_invalid_um);
  CHECK(io::analyse_depth_map(none.view(), opt, r).error == "the depth map has no valid cell");
  io::depth_map_data d = depth_scene::make();
  opt.plane = io::volume_plane_mode::roi;
  opt.plane_roi = ridgeline::cell_rect{390, 0, 20, 10};
  const io::outcome o = io::analyse_depth_map(d.view(), opt, r);
  CHECK(o.error.find("is not inside the 400 x 300 map") != std::string::npos);

  // More runs than the table holds: vertical stripes on every other column of 1024 x 1030
  // cells are 512 x 1030 = 527360 runs > 524288 (but only 512 labels).
  io::depth_map_data stripes;
  stripes.width_cells = 1024;
  stripes.height_cells = 1030;
  stripes.heights_um.resize(1024 * 1030);
  for (std::size_t k = 0; k < stripes.heights_um.size(); ++k) stripes.heights_um[k] = (k % 2 == 0) ? 1000 : 0;
  io::volume_options flat;
  flat.plane = io::volume_plane_mode::none;
  flat.threshold = io::volume_threshold_mode::fixed;
  flat.threshold_um = 500;
  const io::outcome ov = io::analyse_depth_map(stripes.view(), flat, r);
  CHECK_FALSE(ov.ok());
  CHECK_MESSAGE(ov.error.find("more than 524288 foreground runs") != std::string::npos, ov.error);
  CHECK(r.regions.empty());
  // A flat map: Otsu has nothing to split.
  io::depth_map_data flat_map;
  flat_map.width_cells = 10;
  flat_map.height_cells = 10;
  flat_map.heights_um.assign(100, 42);
  io::volume_options otsu;
  otsu.plane = io::volume_plane_mode::none;
  otsu.threshold = io::volume_threshold_mode::otsu_1d;
  CHECK(io::analyse_depth_map(flat_map.view(), otsu, r).error.find("Otsu found no threshold") == 0);
}
