// io::outcome, the host's one error shape: success, and failures of the io library with the
// reason code a caller branches on and the message a person reads.
#include <doctest/doctest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "ridgeline/io/csv.hpp"
#include "ridgeline/io/depth_io.hpp"
#include "ridgeline/io/outcome.hpp"
#include "ridgeline/io/pgm.hpp"

namespace ridgeline_test_outcome {

namespace io = ridgeline::io;
using ridgeline::status;

TEST_SUITE("io") {

TEST_CASE("outcome: success is ok with no message; a failure keeps its code and message") {
  const io::outcome s = io::outcome::success();
  CHECK(s.ok());
  CHECK(s.code == status::ok);
  CHECK(s.error.empty());
  CHECK(s == status::ok);

  const io::outcome f = io::outcome::failure(status::bad_format, "field \"x\" is missing");
  CHECK_FALSE(f.ok());
  CHECK(f.code == status::bad_format);
  CHECK(f == status::bad_format);
  CHECK(f != status::ok);
  CHECK(f.error == "field \"x\" is missing");

  // A failure is never ok, whatever code the caller passed.
  const io::outcome g = io::outcome::failure(status::ok, "no reason given");
  CHECK_FALSE(g.ok());
  CHECK(g.code == status::io_error);
}

TEST_CASE("outcome: the io library's failures carry the code of their kind") {
  std::vector<io::point_row> rows;
  const io::outcome bad = io::parse_point_csv("not,the,header\n1,2,3\n", rows);
  CHECK(bad.code == status::bad_format);
  CHECK_FALSE(bad.error.empty());

  io::depth_map_data d;
  const std::string missing = (std::filesystem::temp_directory_path() / "ridgeline-no-such-dir-1f3a").string();
  const io::outcome nf = io::read_depth_map_dir(missing, d);
  CHECK(nf.code == status::io_error);
  CHECK(nf.error.find("depth.json") != std::string::npos);  // the caller adds the directory

  std::vector<std::uint8_t> out;
  const std::uint8_t px[4] = {1, 2, 3, 200};
  const ridgeline::image_view<std::uint8_t> img(px, 2, 2, 2);
  const io::outcome range = io::encode_pgm(img, 100, out);  // a sample above maxval
  CHECK(range.code == status::invalid_argument);
  CHECK(out.empty());

  const io::pgm_read_result r = io::read_pgm("P5 2 2 255\n\x01", 12);
  CHECK(r.error == io::pgm_errc::truncated);
  CHECK(r.code() == status::truncated);
  const io::outcome ro = r.as_outcome();
  CHECK(ro.code == status::truncated);
  CHECK(ro.error == r.message);
}

TEST_CASE("outcome: every pgm reading error maps to one status") {
  using E = io::pgm_errc;
  CHECK(io::to_status(E::ok) == status::ok);
  CHECK(io::to_status(E::unreadable) == status::io_error);
  CHECK(io::to_status(E::empty) == status::truncated);
  CHECK(io::to_status(E::truncated) == status::truncated);
  CHECK(io::to_status(E::too_large) == status::too_large);
  for (const E e : {E::bad_magic, E::bad_header, E::bad_maxval, E::bad_size, E::bad_sample})
    CHECK(io::to_status(e) == status::bad_format);
}

}  // TEST_SUITE("io")

}  // namespace ridgeline_test_outcome
