// ridgeline io library: the JSON writer (see json_writer.hpp).
#include "ridgeline/io/json_writer.hpp"

#include <cmath>
#include <cstdio>

#include "ridgeline/io/csv.hpp"

namespace ridgeline::io {

std::string json_quote(std::string_view text) {
  std::string o = "\"";
  for (char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      o.push_back('\\');
      o.push_back(c);
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      o += buf;
    } else {
      o.push_back(c);
    }
  }
  return o + "\"";
}

void json_writer::before_value() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (stack_.empty()) return;
  level& l = stack_.back();
  if (l.one_line) {
    if (!l.empty) out_ += ", ";
  } else {
    out_ += l.empty ? "\n" : ",\n";
    out_.append(2 * stack_.size(), ' ');
  }
  l.empty = false;
}

void json_writer::raw(std::string_view text) {
  before_value();
  out_ += text;
}

json_writer& json_writer::key(std::string_view k) {
  before_value();
  out_ += json_quote(k);
  out_ += ": ";
  after_key_ = true;
  return *this;
}

json_writer& json_writer::begin_object(bool one_line) {
  raw("{");
  stack_.push_back(level{one_line || (!stack_.empty() && stack_.back().one_line), true});
  return *this;
}

json_writer& json_writer::begin_array(bool one_line) {
  raw("[");
  stack_.push_back(level{one_line || (!stack_.empty() && stack_.back().one_line), true});
  return *this;
}

json_writer& json_writer::close(char bracket) {
  const level l = stack_.back();
  stack_.pop_back();
  if (!l.one_line && !l.empty) {
    out_ += '\n';
    out_.append(2 * stack_.size(), ' ');
  }
  out_ += bracket;
  if (stack_.empty()) out_ += '\n';
  return *this;
}

json_writer& json_writer::end_object() { return close('}'); }
json_writer& json_writer::end_array() { return close(']'); }

json_writer& json_writer::value(std::string_view s) {
  raw(json_quote(s));
  return *this;
}
json_writer& json_writer::value(bool b) {
  raw(b ? "true" : "false");
  return *this;
}
json_writer& json_writer::value(long long v) {
  raw(std::to_string(v));
  return *this;
}
json_writer& json_writer::value(unsigned long long v) {
  raw(std::to_string(v));
  return *this;
}
json_writer& json_writer::fixed(double v, int decimals) {
  if (!std::isfinite(v)) return null();
  raw(format_fixed(v, decimals));
  return *this;
}
json_writer& json_writer::g17(double v) {
  if (!std::isfinite(v)) return null();
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  raw(buf);
  return *this;
}
json_writer& json_writer::null() {
  raw("null");
  return *this;
}

}  // namespace ridgeline::io
