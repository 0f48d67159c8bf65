// ridgeline-head: the executable. Settings from --config FILE and flags, SIGINT / SIGTERM end
// the run cleanly (the head finishes the frame, flushes its queues for a bounded time, closes
// the sockets and the tty, and exits 0).
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "ridgeline/head/head.hpp"

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

int usage_error(const std::string& message) {
  std::fprintf(stderr, "ridgeline-head: %s\nTry 'ridgeline-head --help'.\n", message.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ridgeline::head;
  head_options opt;
  // The configuration file first, wherever --config stands, then the flags in order.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(usage_text(), stdout);
      return 0;
    }
    if (a == "--config" || a.rfind("--config=", 0) == 0) {
      std::string path;
      if (a == "--config") {
        if (i + 1 >= argc) return usage_error("option '--config' needs a value");
        path = argv[++i];
      } else {
        path = a.substr(9);
      }
      std::ifstream in(path);
      if (!in) return usage_error(path + ": cannot be read: " + std::strerror(errno));
      std::ostringstream text;
      text << in.rdbuf();
      const ridgeline::io::outcome r = apply_config_text(text.str(), opt);
      if (!r.ok()) return usage_error(path + ": " + r.error);
    }
  }
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--config") { ++i; continue; }
    if (a.rfind("--config=", 0) == 0) continue;
    if (a.size() < 3 || a.compare(0, 2, "--") != 0) return usage_error("unexpected argument '" + a + "'");
    std::string key = a.substr(2), value;
    const std::size_t eq = key.find('=');
    if (eq != std::string::npos) {
      value = key.substr(eq + 1);
      key = key.substr(0, eq);
    } else {
      if (i + 1 >= argc) return usage_error("option '--" + key + "' needs a value");
      value = argv[++i];
    }
    const ridgeline::io::outcome r = apply_option(key, value, opt);
    if (!r.ok()) return usage_error("--" + r.error);
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  head h;
  const ridgeline::io::outcome r = h.open(opt);
  if (!r.ok()) {
    std::fprintf(stderr, "ridgeline-head: %s\n", r.error.c_str());
    return 1;
  }
  if (!opt.quiet)
    std::fprintf(stderr, "ridgeline-head: source %s, %d frames per scan%s%s%s%s\n", opt.source.c_str(), h.scan_frames(),
                 opt.tcp.empty() ? "" : (", tcp port " + std::to_string(h.tcp_port())).c_str(),
                 opt.http.empty() ? "" : (", web page on port " + std::to_string(h.http_port())).c_str(),
                 opt.serial.empty() ? "" : ", serial ", opt.serial.c_str());
  if (!opt.ready_file.empty()) {
    const std::string tmp = opt.ready_file + ".tmp";
    std::FILE* f = std::fopen(tmp.c_str(), "w");
    if (f == nullptr || std::fprintf(f, "tcp_port=%u\n", static_cast<unsigned>(h.tcp_port())) < 0 ||
        (!opt.http.empty() && std::fprintf(f, "http_port=%u\n", static_cast<unsigned>(h.http_port())) < 0) ||
        std::fclose(f) != 0 || std::rename(tmp.c_str(), opt.ready_file.c_str()) != 0) {
      std::fprintf(stderr, "ridgeline-head: %s: cannot be written\n", opt.ready_file.c_str());
      return 1;
    }
  }
  const int rc = h.run(g_stop);
  if (!opt.quiet) {
    const head_counters& c = h.counters();
    std::fprintf(stderr, "ridgeline-head: stopped after %llu frames, %llu profiles, %llu scans\n",
                 static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.profiles_sent),
                 static_cast<unsigned long long>(c.scans_completed));
  }
  return rc;
}
