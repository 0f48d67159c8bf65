// The pure parts of the V4L2 capture (format arithmetic, sequence accounting) and the device
// errors that need no driver. The device itself is tested against vivid in the VM (tests/port/vm).
#include <doctest/doctest.h>

#include <cstdint>

#include "ridgeline/port/v4l2_capture.hpp"

namespace ridgeline_test_v4l2_logic {

using ridgeline::status;
using namespace ridgeline::port;

// The fourcc values of linux/videodev2.h, spelled out so that this test needs no Linux header.
static_assert(v4l2_fourcc_of(v4l2_pixel_format::grey) == 0x59455247u, "GREY");
static_assert(v4l2_fourcc_of(v4l2_pixel_format::y10) == 0x20303159u, "Y10 ");
static_assert(v4l2_fourcc_of(v4l2_pixel_format::y12) == 0x20323159u, "Y12 ");
static_assert(v4l2_fourcc_of(v4l2_pixel_format::y16) == 0x20363159u, "Y16 ");
static_assert(v4l2_bit_depth_of(v4l2_pixel_format::y12) == 12, "Y12 carries 12 bits");
static_assert(v4l2_bytes_per_pixel_of(v4l2_pixel_format::grey) == 1, "GREY is one byte");
static_assert(v4l2_bytes_per_pixel_of(v4l2_pixel_format::y10) == 2, "Y10 is a 16-bit word");
static_assert(v4l2_format_fits<std::uint8_t>(v4l2_pixel_format::grey), "GREY reads as uint8_t");
static_assert(!v4l2_format_fits<std::uint8_t>(v4l2_pixel_format::y16), "Y16 does not read as uint8_t");
static_assert(v4l2_format_fits<std::uint16_t>(v4l2_pixel_format::y10), "Y10 reads as uint16_t");

TEST_CASE("v4l2_check_format: what vivid returns at 640x480 is accepted") {
  const auto grey = v4l2_pixel_format::grey;
  const auto y16 = v4l2_pixel_format::y16;
  CHECK(v4l2_check_format(grey, 640, 480, v4l2_fourcc_of(grey), 640, 480, 640, 307200) == status::ok);
  CHECK(v4l2_check_format(y16, 640, 480, v4l2_fourcc_of(y16), 640, 480, 1280, 614400) == status::ok);
  // Padded rows (a pitch aligned to 64 bytes) are fine; the last row need not be padded.
  CHECK(v4l2_check_format(grey, 100, 2, v4l2_fourcc_of(grey), 100, 2, 128, 228) == status::ok);
}

TEST_CASE("v4l2_check_format: another format or size is unsupported, an inconsistent pitch bad_format") {
  const auto grey = v4l2_pixel_format::grey;
  const auto y10 = v4l2_pixel_format::y10;
  CHECK(v4l2_check_format(y10, 640, 480, v4l2_fourcc_of(grey), 640, 480, 640, 307200) == status::unsupported);
  CHECK(v4l2_check_format(grey, 641, 479, v4l2_fourcc_of(grey), 640, 480, 640, 307200) == status::unsupported);
  CHECK(v4l2_check_format(y10, 640, 480, v4l2_fourcc_of(y10), 640, 480, 640, 614400) == status::bad_format);
  CHECK(v4l2_check_format(y10, 640, 480, v4l2_fourcc_of(y10), 640, 480, 1281, 614400) == status::bad_format);
  CHECK(v4l2_check_format(grey, 640, 480, v4l2_fourcc_of(grey), 640, 480, 640, 307199) == status::bad_format);
}

TEST_CASE("v4l2_sequence_tracker: gapless sequences drop nothing") {
  v4l2_sequence_tracker t;
  std::uint64_t s64 = 99;
  for (std::uint32_t s = 0; s < 10; ++s) {
    CHECK(t.update(s, s64) == 0);
    CHECK(s64 == s);
  }
  CHECK(t.dropped_total() == 0);
  CHECK(t.frames() == 10);
}

TEST_CASE("v4l2_sequence_tracker: gaps are counted, the first frame never is") {
  v4l2_sequence_tracker t;
  std::uint64_t s64 = 0;
  CHECK(t.update(5, s64) == 0);  // a driver may start above 0
  CHECK(s64 == 5);
  CHECK(t.update(6, s64) == 0);
  CHECK(t.update(9, s64) == 2);
  CHECK(s64 == 9);
  CHECK(t.update(10, s64) == 0);
  CHECK(t.dropped_total() == 2);
  t.reset();
  CHECK(t.update(0, s64) == 0);
  CHECK(t.dropped_total() == 0);
}

TEST_CASE("v4l2_sequence_tracker: the 32-bit wrap extends to 64 bits without a false drop") {
  v4l2_sequence_tracker t;
  std::uint64_t s64 = 0;
  CHECK(t.update(0xfffffffeu, s64) == 0);
  CHECK(t.update(0xffffffffu, s64) == 0);
  CHECK(t.update(0u, s64) == 0);
  CHECK(s64 == 0x100000000ull);
  CHECK(t.update(2u, s64) == 1);
  CHECK(s64 == 0x100000002ull);
}

TEST_CASE("v4l2_sequence_tracker: a repeated or older number is no drop and keeps the count rising") {
  v4l2_sequence_tracker t;
  std::uint64_t s64 = 0;
  CHECK(t.update(3, s64) == 0);
  CHECK(t.update(3, s64) == 0);
  CHECK(s64 == 4);
  CHECK(t.update(1, s64) == 0);
  CHECK(s64 == 5);
  CHECK(t.repeats() == 2);
  CHECK(t.dropped_total() == 0);
}

TEST_CASE("v4l2_capture: errors without a driver") {
  v4l2_capture8 cam;
  frame_info info{};
  ridgeline::image_view<std::uint8_t> img;
  CHECK(cam.next_frame(0, info, img) == status::out_of_order);
  std::uint32_t index = 99;
  CHECK(cam.next_frame_kept(0, info, img, index) == status::out_of_order);
  CHECK(index == 99);
  CHECK(cam.requeue(0) == status::invalid_argument);
  CHECK(cam.device().kept_buffers() == 0);
  CHECK(cam.device().set_buffer_count(1) == status::invalid_argument);
  CHECK(cam.device().set_buffer_count(v4l2_device::max_buffers + 1) == status::invalid_argument);
  CHECK(cam.device().set_buffer_count(8) == status::ok);
  CHECK(cam.start() == status::out_of_order);
  CHECK(cam.stop() == status::ok);

  v4l2_config cfg;
  cfg.format = v4l2_pixel_format::y12;
  CHECK(cam.open(cfg) == status::invalid_argument);
  CHECK(cam.last_error().find("Y12") != std::string_view::npos);

  cfg.format = v4l2_pixel_format::grey;
  cfg.buffer_count = 1;
  CHECK(cam.open(cfg) == status::invalid_argument);

  cfg.buffer_count = 4;
  cfg.device_path = "/nonexistent/video0";
  CHECK(cam.open(cfg) == status::io_error);
  CHECK(cam.last_error().find("No such file") != std::string_view::npos);

  // A file that is no V4L2 device.
  cfg.device_path = "/dev/null";
  const status s = cam.open(cfg).code;
  CHECK((s == status::unsupported || s == status::io_error));
  CHECK_FALSE(cam.device().is_open());
}

}  // namespace ridgeline_test_v4l2_logic
