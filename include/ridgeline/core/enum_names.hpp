// ridgeline: an enumeration's value from its name, for enumerations numbered 0..last whose
// to_string() (found by argument-dependent lookup) names every value.
#ifndef RIDGELINE_CORE_ENUM_NAMES_HPP
#define RIDGELINE_CORE_ENUM_NAMES_HPP

#include <cstddef>
#include <cstdint>

namespace ridgeline {

/// The value of `Enum` in 0..last whose to_string() is `name` into `out`; false (out unchanged)
/// for any other text or null.
template <typename Enum>
constexpr bool enum_from_string(const char* name, Enum last, Enum& out) noexcept {
  if (name == nullptr) return false;
  for (std::uint32_t k = 0; k <= static_cast<std::uint32_t>(last); ++k) {
    const Enum e = static_cast<Enum>(k);
    const char* t = to_string(e);
    std::size_t i = 0;
    while (name[i] != '\0' && name[i] == t[i]) ++i;
    if (name[i] == '\0' && t[i] == '\0') {
      out = e;
      return true;
    }
  }
  return false;
}

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_ENUM_NAMES_HPP
