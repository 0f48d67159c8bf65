// ridgeline io library: a small JSON writer for the tools' reports. It owns the commas,
// quotes, escapes and indentation, so that a report is a sequence of key / value calls rather
// than string concatenation.
//
// Layout: an object or array opened with `one_line` false puts each member on its own line,
// indented two spaces per level, and its closing bracket on a line of its own; one opened with
// `one_line` true (and everything inside it) stays on one line, members separated by ", ".
// An empty container is "{}" / "[]". Numbers are written as the caller formats them: whole
// numbers exactly, fixed(v, decimals) with that many decimals, g17(v) round-trip exact;
// non-finite values are written as null (JSON has no NaN or infinity).
#ifndef RIDGELINE_IO_JSON_WRITER_HPP
#define RIDGELINE_IO_JSON_WRITER_HPP

#include <string>
#include <string_view>
#include <vector>

namespace ridgeline::io {

/// `text` as a JSON string literal (quotes, backslashes and control characters escaped).
std::string json_quote(std::string_view text);

class json_writer {
 public:
  /// Containers. Inside an object, each value (a container too) follows key().
  json_writer& begin_object(bool one_line = false);
  json_writer& end_object();
  json_writer& begin_array(bool one_line = false);
  json_writer& end_array();
  /// The next member's key (inside an object only).
  json_writer& key(std::string_view k);

  json_writer& value(std::string_view s);  ///< a string
  json_writer& value(const char* s) { return value(std::string_view(s)); }
  json_writer& value(bool b);
  /// Whole numbers of every integer type (std::int64_t and std::size_t included), exactly.
  json_writer& value(long long v);
  json_writer& value(unsigned long long v);
  json_writer& value(int v) { return value(static_cast<long long>(v)); }
  json_writer& value(unsigned v) { return value(static_cast<unsigned long long>(v)); }
  json_writer& value(long v) { return value(static_cast<long long>(v)); }
  json_writer& value(unsigned long v) { return value(static_cast<unsigned long long>(v)); }
  json_writer& value(short v) { return value(static_cast<long long>(v)); }
  json_writer& value(unsigned short v) { return value(static_cast<unsigned long long>(v)); }
  json_writer& fixed(double v, int decimals);  ///< v with `decimals` decimals
  json_writer& g17(double v);                  ///< v to 17 significant digits
  json_writer& null();

  /// key(k) then the value: the common case.
  template <typename T>
  json_writer& field(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }
  json_writer& field_fixed(std::string_view k, double v, int decimals) {
    key(k);
    return fixed(v, decimals);
  }
  json_writer& field_g17(std::string_view k, double v) {
    key(k);
    return g17(v);
  }

  /// The text so far; after the outermost container is closed it ends with a newline.
  const std::string& str() const noexcept { return out_; }

 private:
  struct level {
    bool one_line;
    bool empty;
  };
  void before_value();
  void raw(std::string_view text);
  json_writer& close(char bracket);

  std::string out_;
  std::vector<level> stack_;
  bool after_key_ = false;
};

}  // namespace ridgeline::io

#endif  // RIDGELINE_IO_JSON_WRITER_HPP
