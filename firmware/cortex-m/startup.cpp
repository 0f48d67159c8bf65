// ridgeline firmware: vector table and reset handler for ARMv6-M/ARMv7-M (Cortex-M0+, M4F, M7).
//
// No C library start-up (crt0) is linked (-nostartfiles): the reset handler enables the FPU,
// copies .data, clears .bss and runs the static constructors itself, so nothing can pull in
// newlib's stdio or heap through the start-up path.
#include <cstddef>
#include <cstdint>

#include "semihosting.hpp"

// Defined by the linker script (cortex-m.ld).
extern "C" {
extern std::uint32_t __stack_top;
extern std::uint32_t __data_load_start;
extern std::uint32_t __data_start;
extern std::uint32_t __data_end;
extern std::uint32_t __bss_start;
extern std::uint32_t __bss_end;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
}

// The firmware proper (main.cpp). Not main(): ISO C++ does not let a program call main.
int firmware_main();

namespace {

// Plain C++ after the FPU is on: the compiler may use floating-point registers anywhere from
// here on (it does for block copies with -mfloat-abi=hard).
[[noreturn]] void start_c_runtime() noexcept {
  const std::uint32_t* load = &__data_load_start;
  for (std::uint32_t* p = &__data_start; p < &__data_end;) *p++ = *load++;
  for (std::uint32_t* p = &__bss_start; p < &__bss_end;) *p++ = 0;
  for (void (**ctor)() = __init_array_start; ctor < __init_array_end; ++ctor) (*ctor)();
  ridgeline_fw::semihosting::exit(firmware_main());
}

// A fault or an unexpected interrupt: report it as exit status 3 rather than hang qemu.
void fault_handler() noexcept {
  ridgeline_fw::semihosting::write0("firmware: fault or unexpected exception\n");
  ridgeline_fw::semihosting::exit(3);
}

}  // namespace

// PendSV is the firmware's "camera DMA row complete" interrupt (main.cpp defines it); an image
// that does not use it (the benchmark) keeps this weak default.
extern "C" __attribute__((weak)) void ridgeline_pendsv_handler() { fault_handler(); }

// Naked, so that not one instruction (a floating-point spill included) runs before the FPU is
// enabled: the first FP instruction with the FPU off is a UsageFault, which locks up the core
// this early.
extern "C" [[noreturn]] __attribute__((naked)) void ridgeline_reset_handler() {
#if defined(__ARM_FP)
  // CPACR (0xE000ED88): full access to coprocessors 10 and 11, the FPU; then wait until the
  // write takes effect.
  asm volatile(
      "ldr r0, =0xE000ED88\n"
      "ldr r1, [r0]\n"
      "ldr r2, =0x00F00000\n"
      "orr r1, r1, r2\n"
      "str r1, [r0]\n"
      "dsb\n"
      "isb\n" ::: "r0", "r1", "r2", "memory");
#endif
  // An absolute jump: a plain branch reaches only 2 KiB on ARMv6-M.
  asm volatile(
      "ldr r0, =%c0\n"
      "bx r0\n" ::"i"(&start_c_runtime)
      : "r0");
}

// The vector table: initial stack pointer, then the handlers. The core reads it at address 0.
using vector_entry = void (*)();
extern "C" __attribute__((section(".isr_vector"), used)) const vector_entry ridgeline_vector_table[16] = {
    reinterpret_cast<vector_entry>(&__stack_top),
    ridgeline_reset_handler,
    fault_handler,  // NMI
    fault_handler,  // HardFault
    fault_handler,  // MemManage
    fault_handler,  // BusFault
    fault_handler,  // UsageFault
    nullptr,
    nullptr,
    nullptr,
    nullptr,
    fault_handler,  // SVCall
    fault_handler,  // DebugMonitor
    nullptr,
    ridgeline_pendsv_handler,  // PendSV
    fault_handler,  // SysTick
};
