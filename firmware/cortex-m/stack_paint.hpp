// The stack a firmware used, measured by painting: paint_stack() fills the free RAM between the
// end of .bss (the linker scripts' __bss_end; the stack grows down towards it) and a little
// below its caller's frame with a pattern; stack_used() then counts the bytes no longer painted.
// Shared by the extractor firmware (main.cpp) and the grid firmware (grid_fw.cpp).
#ifndef RIDGELINE_FW_STACK_PAINT_HPP
#define RIDGELINE_FW_STACK_PAINT_HPP

#include <cstdint>

extern "C" std::uint32_t __bss_end;  // cortex-m.ld, microbit.ld: the stack grows down towards it

namespace ridgeline_fw {

constexpr std::uint32_t stack_paint = 0x5a17c0deu;

/// Paints the stack from the end of .bss up to a little below this function's frame; returns
/// the top of the painted span.
__attribute__((noinline)) inline std::uint32_t* paint_stack() noexcept {
  std::uint32_t* const top = static_cast<std::uint32_t*>(__builtin_frame_address(0)) - 16;
  for (std::uint32_t* p = &__bss_end; p < top; ++p) *p = stack_paint;
  return top;
}

/// Bytes of the painted span below `top` that were written since paint_stack().
inline std::uint32_t stack_used(const std::uint32_t* top) noexcept {
  const std::uint32_t* p = &__bss_end;
  while (p < top && *p == stack_paint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<const char*>(top) - reinterpret_cast<const char*>(p));
}

/// Bytes between the end of .bss and `top`: the stack there was room for.
inline std::uint32_t stack_room(const std::uint32_t* top) noexcept {
  return static_cast<std::uint32_t>(reinterpret_cast<const char*>(top) - reinterpret_cast<const char*>(&__bss_end));
}

}  // namespace ridgeline_fw

#endif  // RIDGELINE_FW_STACK_PAINT_HPP
