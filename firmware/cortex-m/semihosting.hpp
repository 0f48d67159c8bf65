// ridgeline firmware: the two Arm semihosting calls the firmware uses, for qemu (or a debug
// probe) to show its output and take its exit status. No C library I/O is involved.
#ifndef RIDGELINE_FIRMWARE_SEMIHOSTING_HPP
#define RIDGELINE_FIRMWARE_SEMIHOSTING_HPP

#include <cstdint>

namespace ridgeline_fw::semihosting {

// Operation numbers of the Arm semihosting specification.
constexpr std::uint32_t sys_write0 = 0x04;         // write a NUL-terminated string
constexpr std::uint32_t sys_exit_extended = 0x20;  // stop, with an exit status
constexpr std::uint32_t adp_stopped_application_exit = 0x20026;

// On M-profile cores the request is BKPT 0xAB with the operation in r0 and its argument in r1.
inline std::uint32_t call(std::uint32_t op, const void* arg) noexcept {
  register std::uint32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

inline void write0(const char* nul_terminated) noexcept { (void)call(sys_write0, nul_terminated); }

/// Ends the program; qemu exits with `status`.
[[noreturn]] inline void exit(int status) noexcept {
  const std::uint32_t block[2] = {adp_stopped_application_exit, static_cast<std::uint32_t>(status)};
  (void)call(sys_exit_extended, block);
  for (;;) {
  }  // without a debugger attached the call returns: stop here
}

}  // namespace ridgeline_fw::semihosting

#endif  // RIDGELINE_FIRMWARE_SEMIHOSTING_HPP
