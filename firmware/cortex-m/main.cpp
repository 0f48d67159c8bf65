// ridgeline reference firmware for a Cortex-M4F (also built for the M7 and M0+).
//
// The shape of a line-scan sensor's firmware without its hardware: a camera DMA fills a static
// frame buffer row by row and raises an interrupt per row; the main loop hands each completed
// row to the streaming extractor (stripe_extractor::push_line) and sends every point of the
// profile out through a UART-like transmitter. Here the "camera" is a simulated frame embedded
// in flash (sim_frame.hpp, rendered on the build host), the row interrupt is PendSV, and the
// UART is the semihosting console, so that qemu can run it and a test can compare the profile
// with the host's. No heap, no exceptions, no RTTI, no C library stdio.
//
// The frame buffer holds RIDGELINE_FW_FRAME_BUFFER_ROWS rows (0: the whole frame). The Cortex-M0+
// build runs on qemu's microbit machine, whose 16 KiB of RAM cannot hold the 32 KiB frame: there
// it is a ring of two rows, the DMA writing one while the extractor reads the other, which is
// all the streaming extractor needs. The firmware also reports the stack it used (an "info"
// line, which the comparison leaves out): the stack below main's frame is painted first and its
// untouched part measured afterwards.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "profile_format.hpp"
#include "semihosting.hpp"
#include "sim_frame.hpp"
#include "stack_paint.hpp"

#ifndef RIDGELINE_FW_FRAME_BUFFER_ROWS
#define RIDGELINE_FW_FRAME_BUFFER_ROWS 0
#endif

namespace {

using ridgeline_fw::sim_frame::height_px;
using ridgeline_fw::sim_frame::width_px;

constexpr std::int32_t buffer_rows = RIDGELINE_FW_FRAME_BUFFER_ROWS > 0 ? RIDGELINE_FW_FRAME_BUFFER_ROWS : height_px;
static_assert(buffer_rows >= 2 || buffer_rows == height_px,
              "a ring needs two rows: one being filled while the other is extracted");

// The frame buffer a camera DMA would write: in RAM, owned by the firmware, never on the heap.
// Row y of the frame is in frame_buffer[y % buffer_rows].
alignas(4) std::uint8_t frame_buffer[buffer_rows][width_px];

// Written by the interrupt, read by the main loop.
volatile std::int32_t rows_delivered = 0;

// The extractor's state (candidate rings, screening window): static, a few KiB of .bss.
ridgeline_fw::extractor_type extractor;

/// A UART-like transmitter: a line buffer that is sent when a line is complete or the buffer is
/// full, as a driver feeding a TX FIFO would. Sending is a semihosting write here.
class console_uart {
 public:
  void write(const char* data, std::size_t size) noexcept {
    for (std::size_t i = 0; i < size; ++i) {
      buffer_[used_++] = data[i];
      if (data[i] == '\n' || used_ == capacity_chars) flush();
    }
  }
  void flush() noexcept {
    if (used_ == 0) return;
    buffer_[used_] = '\0';  // semihosting's write0 takes a NUL-terminated string
    ridgeline_fw::semihosting::write0(buffer_);
    used_ = 0;
  }

 private:
  static constexpr std::size_t capacity_chars = 128;
  char buffer_[capacity_chars + 1] = {};
  std::size_t used_ = 0;
};

console_uart uart;

// Asks the "camera" for the next row: pends PendSV (ICSR.PENDSVSET), whose handler does what a
// DMA completion interrupt would have done by then.
void request_next_row() noexcept {
  volatile std::uint32_t* const icsr = reinterpret_cast<volatile std::uint32_t*>(0xE000ED04);
  *icsr = 1u << 28;
  asm volatile("dsb\n isb" ::: "memory");
}

// The frame through the extractor, its profile out: 0, or 1 (configuration), 2 (extraction).
__attribute__((noinline)) int extract_frame() noexcept {
  if (extractor.configure(ridgeline_fw::firmware_config()) != ridgeline::status::ok) return 1;
  if (extractor.begin(width_px, 8) != ridgeline::status::ok) return 1;
  ridgeline_fw::write_header(uart, width_px, height_px);
  auto sink = [](std::int32_t row, const ridgeline::stripe_point& p) noexcept {
    ridgeline_fw::write_point(uart, row, p);
  };
  for (std::int32_t y = 0; y < height_px; ++y) {
    request_next_row();
    while (rows_delivered <= y) {
      // The interrupt has been taken by now on qemu; real hardware would sleep here (WFI).
    }
    const ridgeline::line_view<std::uint8_t> line{frame_buffer[y % buffer_rows], width_px};
    if (extractor.push_line(line, sink) != ridgeline::status::ok) return 2;
  }
  if (extractor.finish(sink) != ridgeline::status::ok) return 2;
  ridgeline_fw::write_footer(uart, extractor.stats());
  return 0;
}

}  // namespace

// The row interrupt: one row of the sensor into the frame buffer.
extern "C" void ridgeline_pendsv_handler() {
  const std::int32_t row = rows_delivered;
  if (row >= height_px) return;
  std::memcpy(frame_buffer[row % buffer_rows], ridgeline_fw::sim_frame::pixels + row * width_px,
              static_cast<std::size_t>(width_px));
  rows_delivered = row + 1;
}

int firmware_main() {
  const std::uint32_t* const top = ridgeline_fw::paint_stack();
  const int result = extract_frame();
  const std::uint32_t used = ridgeline_fw::stack_used(top);
  ridgeline_fw::line_formatter f;
  f.text("info stack_bytes ").number(used).text(" of ").number(ridgeline_fw::stack_room(top)).text("\n");
  uart.write(f.data(), f.size());
  uart.flush();
  return result;
}
