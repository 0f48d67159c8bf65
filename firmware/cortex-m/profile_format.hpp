// ridgeline firmware: the extractor settings and the text form of a profile, shared by the
// Cortex-M firmware and its host reference build, so that both print byte-identical lines.
//
// One line per image row, "<row> <x_q8> <peak_dn> <width_px> <source>", where x_q8 is the
// stripe centre in 1/256 px (-1 when the row has no point) and source is 0 none, 1 measured,
// 2 interpolated; then "stats ..." and "end". Integers only: the comparison is exact.
#ifndef RIDGELINE_FIRMWARE_PROFILE_FORMAT_HPP
#define RIDGELINE_FIRMWARE_PROFILE_FORMAT_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/extract/config.hpp"
#include "ridgeline/extract/extractor.hpp"
#include "ridgeline/extract/stripe_point.hpp"

namespace ridgeline_fw {

/// Candidates kept per row: the stripe, a reflection and a few glints fit.
constexpr std::size_t max_candidates_per_row = 8;
using extractor_type = ridgeline::stripe_extractor<std::uint8_t, max_candidates_per_row>;

/// The paper's defaults (the firmware has no configuration channel).
constexpr ridgeline::extractor_config firmware_config() noexcept {
  return ridgeline::extractor_config{};
}

/// Formats into a caller-owned buffer: no printf, so newlib's stdio (and the heap it uses for
/// its buffers) is never linked.
class line_formatter {
 public:
  static constexpr std::size_t capacity_chars = 96;

  void clear() noexcept { size_ = 0; }
  const char* data() const noexcept { return buffer_; }
  std::size_t size() const noexcept { return size_; }

  line_formatter& text(const char* s) noexcept {
    while (*s != '\0') put(*s++);
    return *this;
  }
  line_formatter& number(std::int32_t value) noexcept {
    // Through uint32 so that INT32_MIN negates without overflow.
    std::uint32_t magnitude = static_cast<std::uint32_t>(value);
    if (value < 0) {
      put('-');
      magnitude = 0u - magnitude;
    }
    char digits[10];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + magnitude % 10u);
      magnitude /= 10u;
    } while (magnitude != 0u);
    while (n > 0) put(digits[--n]);
    return *this;
  }
  line_formatter& number(std::uint32_t value) noexcept {
    return number(static_cast<std::int32_t>(value));
  }

 private:
  // A line longer than the buffer is cut, never written past the end.
  void put(char c) noexcept {
    if (size_ < capacity_chars) buffer_[size_++] = c;
  }
  char buffer_[capacity_chars] = {};
  std::size_t size_ = 0;
};

/// Writes one row of the profile to `tx` (anything with write(const char*, std::size_t)).
template <typename Tx>
void write_point(Tx& tx, std::int32_t row, const ridgeline::stripe_point& p) noexcept {
  line_formatter f;
  f.number(row).text(" ").number(p.valid() ? p.x.q8 : -1).text(" ");
  f.number(static_cast<std::int32_t>(p.peak)).text(" ").number(static_cast<std::int32_t>(p.width_px));
  f.text(" ").number(static_cast<std::int32_t>(p.source)).text("\n");
  tx.write(f.data(), f.size());
}

/// The frame's header line.
template <typename Tx>
void write_header(Tx& tx, std::int32_t width_px, std::int32_t height_px) noexcept {
  line_formatter f;
  f.text("profile ").number(width_px).text("x").number(height_px).text(" 8-bit\n");
  tx.write(f.data(), f.size());
}

/// The frame's counters and the closing line.
template <typename Tx>
void write_footer(Tx& tx, const ridgeline::extraction_stats& s) noexcept {
  line_formatter f;
  f.text("stats lines ").number(s.lines).text(" candidates ").number(s.candidates);
  f.text(" chosen ").number(s.chosen_points).text(" measured ").number(s.measured_points);
  f.text(" empty ").number(s.empty_lines).text("\n");
  tx.write(f.data(), f.size());
  f.clear();
  f.text("end\n");
  tx.write(f.data(), f.size());
}

}  // namespace ridgeline_fw

#endif  // RIDGELINE_FIRMWARE_PROFILE_FORMAT_HPP
