// The frame folder (io/frame_folder.hpp): frame_<n>.ppm files sorted by number, other entries
// ignored, and every error (missing, not a directory, unreadable, empty, duplicate, too large).
#include <doctest/doctest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "ridgeline/io/frame_folder.hpp"
#include "tool_test_support.hpp"

using ridgeline::io::frame_file;
using ridgeline::io::frame_number_of;
using ridgeline::io::list_frame_folder;
using ridgeline::io::outcome;

TEST_SUITE("io") {

TEST_CASE("frame folder: file names") {
  CHECK(frame_number_of("frame_0.ppm") == 0);
  CHECK(frame_number_of("frame_17.ppm") == 17);
  CHECK(frame_number_of("frame_007.ppm") == 7);
  CHECK(frame_number_of("frame_2147483647.ppm") == 2147483647);
  CHECK(frame_number_of("frame_2147483648.ppm") == -2);
  CHECK(frame_number_of("frame_99999999999999999999999.ppm") == -2);
  CHECK(frame_number_of("frame_99999999999999999999x.ppm") == -1);
  for (const char* no : {"frame_.ppm", "frame_-1.ppm", "frame_+1.ppm", "frame_1.PPM", "frame_1.pgm", "Frame_1.ppm",
                         "frame_1.ppm.bak", "xframe_1.ppm", "frame_1a.ppm", "frame_ 1.ppm", "frame1.ppm", "laser_1.ppm", ""})
    CHECK_MESSAGE(frame_number_of(no) == -1, no);
}

TEST_CASE("frame folder: frames sorted by number, other entries ignored") {
  const auto dir = tool_test::fresh_dir("frame_folder_good");
  // Numbers drawn so that the lexicographic and the numeric order differ.
  const std::vector<std::string> names = {"frame_10.ppm", "frame_2.ppm", "frame_0.ppm", "frame_0100.ppm", "frame_9.ppm"};
  for (const std::string& n : names) tool_test::write_file(dir / n, std::string("P6 1 1 255\n\x01\x02\x03"));
  for (const char* other : {"frame_1.pgm", "frame_x.ppm", "frame_.ppm", "readme.txt", "laser_3.ppm", "frame_4.ppm.bak"})
    tool_test::write_file(dir / other, std::string("x"));
  std::filesystem::create_directories(dir / "sub");
  std::vector<frame_file> frames;
  const outcome o = list_frame_folder(dir.string(), frames);
  REQUIRE_MESSAGE(o.ok(), o.error);
  REQUIRE(frames.size() == 5);
  const int want[] = {0, 2, 9, 10, 100};
  const char* file[] = {"frame_0.ppm", "frame_2.ppm", "frame_9.ppm", "frame_10.ppm", "frame_0100.ppm"};
  for (std::size_t i = 0; i < 5; ++i) {
    CHECK(frames[i].frame == want[i]);
    CHECK(frames[i].path == (dir / file[i]).string());
    CHECK(std::filesystem::exists(frames[i].path));
  }
}

TEST_CASE("frame folder: every error names the directory") {
  std::vector<frame_file> frames(1);
  frames[0].frame = 42;
  auto fails = [&](const std::string& dir, ridgeline::status code, const std::string& reason) {
    const outcome o = list_frame_folder(dir, frames);
    CHECK(o.code == code);
    CHECK_MESSAGE(o.error.rfind(dir + ": ", 0) == 0, "message: " << o.error);
    CHECK_MESSAGE(o.error.find(reason) != std::string::npos, "message: " << o.error);
    REQUIRE(frames.size() == 1);
    CHECK(frames[0].frame == 42);  // unchanged
  };
  const auto base = tool_test::fresh_dir("frame_folder_bad");
  fails((base / "missing").string(), ridgeline::status::io_error, "no such directory");
  tool_test::write_file(base / "plain_file", std::string("x"));
  fails((base / "plain_file").string(), ridgeline::status::io_error, "not a directory");

  std::filesystem::create_directories(base / "empty");
  tool_test::write_file(base / "empty" / "notes.txt", std::string("x"));
  fails((base / "empty").string(), ridgeline::status::not_found, "no frame_<n>.ppm files");

  std::filesystem::create_directories(base / "dup");
  for (const char* n : {"frame_3.ppm", "frame_7.ppm", "frame_007.ppm"}) tool_test::write_file(base / "dup" / n, std::string("x"));
  fails((base / "dup").string(), ridgeline::status::bad_format, "frame 7 twice: frame_007.ppm and frame_7.ppm");

  std::filesystem::create_directories(base / "big");
  tool_test::write_file(base / "big" / "frame_3000000000.ppm", std::string("x"));
  fails((base / "big").string(), ridgeline::status::bad_format, "frame_3000000000.ppm: frame number above 2147483647");

  std::filesystem::create_directories(base / "subdir" / "frame_3.ppm");
  fails((base / "subdir").string(), ridgeline::status::bad_format, "frame_3.ppm is not a regular file");

  // Permissions do not stop root: the check runs only where they are enforced.
  if (geteuid() != 0) {
    std::filesystem::create_directories(base / "locked");
    tool_test::write_file(base / "locked" / "frame_1.ppm", std::string("x"));
    std::filesystem::permissions(base / "locked", std::filesystem::perms::none);
    fails((base / "locked").string(), ridgeline::status::io_error, "cannot list");
    std::filesystem::permissions(base / "locked", std::filesystem::perms::owner_all);
  }
}

}  // TEST_SUITE("io")
