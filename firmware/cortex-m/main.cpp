// ridgeline reference firmware for a Cortex-M4F (also built for the M7 and M0+).
//
// The shape of a line-scan sensor's firmware without its hardware: a camera DMA fills a static
// frame buffer row by row and raises an interrupt per row; the main loop hands each completed
// row to the streaming extractor (stripe_extractor::push_line) and sends every point of the
// profile out through a UART-like transmitter. Here the "camera" is a simulated frame embedded
// in flash (sim_frame.hpp, rendered on the build host), the row interrupt is PendSV, and the
// UART is the semihosting console, so that qemu can run it and a test can compare the profile
// with the host's. No heap, no exceptions, no RTTI, no C library stdio.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "profile_format.hpp"
#include "semihosting.hpp"
#include "sim_frame.hpp"

namespace {

using ridgeline_fw::sim_frame::height_px;
using ridgeline_fw::sim_frame::width_px;

// The frame buffer a camera DMA would write: in RAM, owned by the firmware, never on the heap.
alignas(4) std::uint8_t frame_buffer[height_px][width_px];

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

}  // namespace

// The row interrupt: one row of the sensor into the frame buffer.
extern "C" void ridgeline_pendsv_handler() {
  const std::int32_t row = rows_delivered;
  if (row >= height_px) return;
  std::memcpy(frame_buffer[row], ridgeline_fw::sim_frame::pixels + row * width_px,
              static_cast<std::size_t>(width_px));
  rows_delivered = row + 1;
}

int firmware_main() {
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
    const ridgeline::line_view<std::uint8_t> line{frame_buffer[y], width_px};
    if (extractor.push_line(line, sink) != ridgeline::status::ok) return 2;
  }
  if (extractor.finish(sink) != ridgeline::status::ok) return 2;
  ridgeline_fw::write_footer(uart, extractor.stats());
  uart.flush();
  return 0;
}
