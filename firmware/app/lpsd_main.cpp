// lpsd: the vehicle daemon. Parses the command line, builds the daemon, runs it, catches once.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "lpsd/daemon.hpp"

namespace {

constexpr const char* kUsage =
    "usage: lpsd --config FILE [--serial PATH|-|pty:LINK|file:PATH] [--pty LINK] [--baud N]\n"
    "            [--store DIR] [--duration SECONDS] [--self-test] [--quiet]\n"
    "            [--truth FILE] [--observations FILE]\n"
    "Turns camera frames into an NMEA pose stream (docs/lpsd.md). --serial - writes NMEA to\n"
    "stdout; --pty LINK creates a pseudo-terminal and symlinks its slave to LINK (what gpsd or\n"
    "`lps` open). Without --duration it runs until SIGINT/SIGTERM. A run summary (JSON) goes to\n"
    "stderr at exit. --self-test loads everything, runs 0.5 s into /dev/null and exits 0 when\n"
    "the unit would start (a new firmware is rolled back when it fails). --truth FILE (synthetic\n"
    "source only) writes the true pose of every epoch as a CSV for `lps analyze --truth`.\n"
    "--observations FILE records every identified centroid and epoch pose (JSON Lines) for\n"
    "in-field calibration (docs/lpsd.md).\n";

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

[[noreturn]] void usage_error(const std::string& msg) {
  std::fprintf(stderr, "lpsd: error: %s\n%s", msg.c_str(), kUsage);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  lps::lpsd::DaemonOptions o;
  bool self_test = false;
  std::vector<std::string> v(argv + 1, argv + argc);
  auto value = [&](std::size_t& i) -> const std::string& {
    if (i + 1 >= v.size()) usage_error(v[i] + " needs a value");
    return v[++i];
  };
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string& a = v[i];
    if (a == "--config") {
      o.config_path = value(i);
    } else if (a == "--serial") {
      o.serial = value(i);
    } else if (a == "--pty") {
      o.serial = "pty:" + value(i);
    } else if (a == "--baud") {
      char* end = nullptr;
      const long b = std::strtol(value(i).c_str(), &end, 10);
      if (*end != '\0' || b <= 0) usage_error("--baud '" + v[i] + "': expected bits per second");
      o.baud = static_cast<int>(b);
    } else if (a == "--store") {
      o.store_dir = value(i);
    } else if (a == "--duration") {
      char* end = nullptr;
      o.duration_s = std::strtod(value(i).c_str(), &end);
      if (*end != '\0' || !(o.duration_s >= 0) || o.duration_s > 1e9)
        usage_error("--duration '" + v[i] + "': expected seconds >= 0");
    } else if (a == "--truth") {
      o.truth_path = value(i);
    } else if (a == "--observations") {
      o.observations_path = value(i);
    } else if (a == "--self-test") {
      self_test = true;
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else {
      usage_error("unknown option '" + a + "'");
    }
  }
  if (o.config_path.empty()) usage_error("--config FILE is required");
  if (self_test) {
    o.serial = "file:/dev/null";
    o.duration_s = 0.5;
    o.quiet = true;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  try {
    lps::lpsd::Daemon daemon(o);
    const lps::lpsd::RunSummary s = daemon.run(g_stop);
    if (!o.quiet) std::fprintf(stderr, "lpsd: summary %s\n", daemon.summary_json(s).c_str());
    return s.exit_code;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lpsd: error: %s\n", e.what());
    return 1;
  }
}
