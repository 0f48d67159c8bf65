// ridgeline: build-time options and the one assertion macro.
//
// Every option is a 0/1 (or numeric) macro that a user may define before including any
// ridgeline header, or in a header named by RIDGELINE_USER_CONFIG. Unknown values are errors.
#ifndef RIDGELINE_CONFIG_HPP
#define RIDGELINE_CONFIG_HPP

#if defined(RIDGELINE_USER_CONFIG)
#include RIDGELINE_USER_CONFIG
#endif

#if __cplusplus < 201703L && !(defined(_MSVC_LANG) && _MSVC_LANG >= 201703L)
#error "ridgeline needs C++17 or later: compile with -std=c++17 (or newer)."
#endif

/// RIDGELINE_ENABLE_ASSERT: 1 checks programmer-error preconditions (a view indexed out of range,
/// unchecked_push_back on a full buffer) and calls the assert handler; 0 compiles them out.
#ifndef RIDGELINE_ENABLE_ASSERT
#define RIDGELINE_ENABLE_ASSERT 1
#endif
#if RIDGELINE_ENABLE_ASSERT != 0 && RIDGELINE_ENABLE_ASSERT != 1
#error "RIDGELINE_ENABLE_ASSERT must be 0 or 1."
#endif

/// RIDGELINE_ENABLE_SIMD: 1 lets hot loops use SSE2 (x86-64) or NEON (AArch64) intrinsics where
/// the compiler targets them; 0 forces the portable scalar path. Both give identical results.
#ifndef RIDGELINE_ENABLE_SIMD
#define RIDGELINE_ENABLE_SIMD 1
#endif
#if RIDGELINE_ENABLE_SIMD != 0 && RIDGELINE_ENABLE_SIMD != 1
#error "RIDGELINE_ENABLE_SIMD must be 0 or 1."
#endif

/// RIDGELINE_ENABLE_DISPATCH: 1 lets an x86-64 GCC/Clang build choose the line scan's widest
/// vector path (AVX2, AVX-512BW) at run time, once, by cpuid (__builtin_cpu_supports); 0 keeps
/// the path the compiler targets (-march), with no cpuid (firmware, freestanding builds). Only
/// with RIDGELINE_ENABLE_SIMD 1; every path gives identical results.
#ifndef RIDGELINE_ENABLE_DISPATCH
#define RIDGELINE_ENABLE_DISPATCH 1
#endif
#if RIDGELINE_ENABLE_DISPATCH != 0 && RIDGELINE_ENABLE_DISPATCH != 1
#error "RIDGELINE_ENABLE_DISPATCH must be 0 or 1."
#endif

/// RIDGELINE_ENABLE_CENTRE_FIT: 1 compiles the centre estimators of extract/centre_fit.hpp,
/// extract/halo_fit.hpp and extract/two_component.hpp (centre_estimator::peak, robust and two)
/// into the extractor's region centring; 0 leaves them out (cog only: scripts/cross-check prints
/// both sizes; the fits of two and robust are single-precision float, soft float on an M0+), and
/// validate() then rejects an extractor_config asking for them with status::invalid_argument.
#ifndef RIDGELINE_ENABLE_CENTRE_FIT
#define RIDGELINE_ENABLE_CENTRE_FIT 1
#endif
#if RIDGELINE_ENABLE_CENTRE_FIT != 0 && RIDGELINE_ENABLE_CENTRE_FIT != 1
#error "RIDGELINE_ENABLE_CENTRE_FIT must be 0 or 1."
#endif

/// RIDGELINE_CRC32_SLICES: how many 256-entry tables the CRC-32 (core/crc32.hpp) uses for runs
/// of bytes: 1 (one byte per step, 1 KiB of tables), 4, 8 or 16 (slice-by-N: N bytes per step,
/// N KiB of tables, several times faster on a host). Every choice gives the same CRC. Default 16,
/// except 1 on an M-profile Arm (Cortex-M), where the tables would cost 7-15 KiB of flash. (On
/// x86-64 with dispatch, runs of 64 bytes and more fold by PCLMULQDQ where the CPU has it.)
#ifndef RIDGELINE_CRC32_SLICES
#if defined(__ARM_ARCH_PROFILE) && __ARM_ARCH_PROFILE == 'M'
#define RIDGELINE_CRC32_SLICES 1
#else
#define RIDGELINE_CRC32_SLICES 16
#endif
#endif
#if RIDGELINE_CRC32_SLICES != 1 && RIDGELINE_CRC32_SLICES != 4 && RIDGELINE_CRC32_SLICES != 8 && \
    RIDGELINE_CRC32_SLICES != 16
#error "RIDGELINE_CRC32_SLICES must be 1, 4, 8 or 16."
#endif

namespace ridgeline {

/// Signature of the handler called when a precondition fails (programmer error, not bad input).
using assert_handler_fn = void (*)(const char* expression, const char* file, int line);

namespace detail {
inline void default_assert_handler(const char*, const char*, int) { __builtin_trap(); }
inline assert_handler_fn& assert_handler_ref() noexcept {
  static assert_handler_fn handler = &default_assert_handler;
  return handler;
}
}  // namespace detail

/// Replaces the precondition-failure handler (default: trap). Returns the previous one.
inline assert_handler_fn set_assert_handler(assert_handler_fn handler) noexcept {
  assert_handler_fn previous = detail::assert_handler_ref();
  detail::assert_handler_ref() = handler ? handler : &detail::default_assert_handler;
  return previous;
}

}  // namespace ridgeline

/// RIDGELINE_NOINLINE: keeps a rarely taken path out of line, so that the loop around its
/// caller's common path stays small enough to inline (GCC and Clang; elsewhere nothing).
#if defined(__GNUC__)
#define RIDGELINE_NOINLINE __attribute__((noinline))
#else
#define RIDGELINE_NOINLINE
#endif

// A function the compiler must inline (GCC, Clang), for the hot-path helpers measured to lose
// as calls: detail/event_scan.hpp's scans, calib/ray_table.hpp's evaluate().
#if defined(__GNUC__) || defined(__clang__)
#define RIDGELINE_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define RIDGELINE_ALWAYS_INLINE inline
#endif

#if RIDGELINE_ENABLE_ASSERT
#define RIDGELINE_ASSERT(expr)                                                                  \
  ((expr) ? static_cast<void>(0)                                                               \
          : ::ridgeline::detail::assert_handler_ref()(#expr, __FILE__, __LINE__))
#else
#define RIDGELINE_ASSERT(expr) static_cast<void>(0)
#endif

#endif  // RIDGELINE_CONFIG_HPP
