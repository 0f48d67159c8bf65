// Benchmark output helpers: fixed-width tables for people and a flat JSON file for tools.
#ifndef RIDGELINE_BENCH_REPORT_HPP
#define RIDGELINE_BENCH_REPORT_HPP

#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

namespace ridgeline::bench {

/// One JSON object per result row, keys in insertion order.
class json_rows {
 public:
  void begin_row() { rows_.emplace_back(); }
  void add(const char* key, const std::string& value) { rows_.back().emplace_back(key, quote(value)); }
  void add(const char* key, const char* value) { add(key, std::string(value)); }
  void add(const char* key, double value) {
    char buf[64];
    // JSON has no NaN or infinity: both are written as null.
    if (value != value || value - value != 0.0) std::snprintf(buf, sizeof buf, "null");
    else std::snprintf(buf, sizeof buf, "%.9g", value);
    rows_.back().emplace_back(key, buf);
  }
  void add(const char* key, long long value) { rows_.back().emplace_back(key, std::to_string(value)); }
  void add(const char* key, bool value) { rows_.back().emplace_back(key, value ? "true" : "false"); }

  /// Writes {"benchmark": name, "meta": {...}, "results": [...]} to path; false on an i/o error.
  bool write(const std::string& path, const char* name,
             const std::vector<std::pair<std::string, std::string>>& meta) const {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) return false;
    std::fprintf(f, "{\n  \"benchmark\": %s,\n  \"meta\": {", quote(name).c_str());
    for (std::size_t i = 0; i < meta.size(); ++i)
      std::fprintf(f, "%s%s: %s", i ? ", " : "", quote(meta[i].first).c_str(), quote(meta[i].second).c_str());
    std::fprintf(f, "},\n  \"results\": [\n");
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      std::fprintf(f, "    {");
      for (std::size_t i = 0; i < rows_[r].size(); ++i)
        std::fprintf(f, "%s%s: %s", i ? ", " : "", quote(rows_[r][i].first).c_str(), rows_[r][i].second.c_str());
      std::fprintf(f, "}%s\n", r + 1 < rows_.size() ? "," : "");
    }
    std::fprintf(f, "  ]\n}\n");
    return std::fclose(f) == 0;
  }

 private:
  static std::string quote(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') o += '\\';
      o += c;
    }
    return o + "\"";
  }
  std::vector<std::vector<std::pair<std::string, std::string>>> rows_;
};

/// Command-line options every benchmark takes: --json FILE, --quick, and --section NAME (a
/// benchmark with named sections runs that one alone; empty: all).
struct options {
  std::string json_path;
  std::string section;
  bool quick = false;
  bool ok = true;
  bool runs(const char* name) const { return section.empty() || section == name; }
};

inline options parse_options(int argc, char** argv, const char* usage) {
  options o;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json") && i + 1 < argc) o.json_path = argv[++i];
    else if (!std::strcmp(argv[i], "--quick")) o.quick = true;
    else if (!std::strcmp(argv[i], "--section") && i + 1 < argc) o.section = argv[++i];
    else {
      std::fprintf(stderr, "usage: %s %s\n", argv[0], usage);
      o.ok = false;
    }
  }
  return o;
}

}  // namespace ridgeline::bench

#endif
