// A tiny check harness for the programs that run inside the test VM (static, no doctest): each
// check prints one line, the program ends with "RESULT <name> PASS|FAIL checks=N failed=M",
// which scripts/vm-test reads from the serial console.
#ifndef RIDGELINE_TESTS_PORT_VM_CHECK_HPP
#define RIDGELINE_TESTS_PORT_VM_CHECK_HPP

#include <cstdarg>
#include <cstdio>

namespace ridgeline_vm {

struct checker {
  const char* name;
  int checks = 0;
  int failed = 0;

  // Prints "  ok   what" or "  FAIL what"; returns cond.
  bool check(bool cond, const char* fmt, ...) __attribute__((format(printf, 3, 4))) {
    ++checks;
    if (!cond) ++failed;
    std::printf("  %s ", cond ? "ok  " : "FAIL");
    va_list ap;
    va_start(ap, fmt);
    std::vprintf(fmt, ap);
    va_end(ap);
    std::printf("\n");
    std::fflush(stdout);
    return cond;
  }

  void info(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    std::printf("  info ");
    va_list ap;
    va_start(ap, fmt);
    std::vprintf(fmt, ap);
    va_end(ap);
    std::printf("\n");
    std::fflush(stdout);
  }

  int finish() const {
    std::printf("RESULT %s %s checks=%d failed=%d\n", name, failed == 0 && checks > 0 ? "PASS" : "FAIL", checks,
                failed);
    std::fflush(stdout);
    return failed == 0 && checks > 0 ? 0 : 1;
  }
};

}  // namespace ridgeline_vm

#endif  // RIDGELINE_TESTS_PORT_VM_CHECK_HPP
