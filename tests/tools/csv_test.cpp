// The CSV helpers of the io library: exact 1/256 px decimals and the point table parser.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "ridgeline/io/csv.hpp"

using ridgeline::io::format_fixed;
using ridgeline::io::format_q8;
using ridgeline::io::parse_point_csv;
using ridgeline::io::point_row;

TEST_SUITE("io") {

TEST_CASE("csv: q8 values print exactly, in the shortest form") {
  CHECK(format_q8(0) == "0");
  CHECK(format_q8(256) == "1");
  CHECK(format_q8(128) == "0.5");
  CHECK(format_q8(1) == "0.00390625");
  CHECK(format_q8(-1) == "-0.00390625");
  CHECK(format_q8(-128) == "-0.5");
  CHECK(format_q8(2047 * 256 + 255) == "2047.99609375");  // %.6g would print 2048
  CHECK(format_q8(std::numeric_limits<std::int32_t>::max()) == "8388607.99609375");
  CHECK(format_q8(std::numeric_limits<std::int32_t>::min()) == "-8388608");
  // Every value of a wide range reads back to the same q8.
  for (std::int32_t q = -70000; q <= 70000; ++q) {
    const std::string s = format_q8(q);
    const double back = std::strtod(s.c_str(), nullptr) * 256.0;
    if (back != static_cast<double>(q)) {
      FAIL_CHECK("q8 " << q << " printed as " << s);
      break;
    }
  }
}

TEST_CASE("csv: fixed decimals without trailing zeros") {
  CHECK(format_fixed(1.5, 6) == "1.5");
  CHECK(format_fixed(2.0, 6) == "2");
  CHECK(format_fixed(319.971220, 6) == "319.97122");
  CHECK(format_fixed(-0.0000001, 6) == "0");
  CHECK(format_fixed(-0.25, 3) == "-0.25");
}

TEST_CASE("csv: point tables parse, and bad lines are reported with their number") {
  std::vector<point_row> rows;
  REQUIRE(parse_point_csv("frame,row,x\n0,0,12.5\n0,1,\r\n1,0,-3", rows).ok());
  REQUIRE(rows.size() == 3);
  CHECK(rows[0].frame == 0);
  CHECK(rows[0].has_x);
  CHECK(rows[0].x == 12.5);
  CHECK_FALSE(rows[1].has_x);
  CHECK(rows[2].frame == 1);
  CHECK(rows[2].x == -3.0);

  rows.clear();
  CHECK(parse_point_csv("frame,row,x\n", rows).ok());
  CHECK(rows.empty());
  const ridgeline::io::outcome header = parse_point_csv("f,r,x\n0,0,1\n", rows);
  CHECK(header.error.find("line 1") != std::string::npos);
  CHECK(parse_point_csv("frame,row,x\n0,0\n", rows).error.find("line 2: expected 3 fields") == 0);
  CHECK(parse_point_csv("frame,row,x\n0,a,1\n", rows).error.find("bad row") != std::string::npos);
  CHECK(parse_point_csv("frame,row,x\n0,0,1x\n", rows).error.find("bad x") != std::string::npos);
  CHECK_FALSE(parse_point_csv("", rows).ok());
}

}  // TEST_SUITE("io")
