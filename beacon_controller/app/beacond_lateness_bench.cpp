// Benchmark: real-clock edge lateness of beacond's loop vs a relative-sleep toggle loop (the peer).
//
// Both play the example config's run timeline for the same time on CLOCK_MONOTONIC against a
// backend that only records when each write happened. beacond's Scheduler sleeps to absolute
// deadlines; the peer (gpioset's toggle loop style) sleeps the nominal gap after each write, so
// its error against the ideal schedule accumulates. Prints p50/p99/max of |write - ideal| for
// both and their ratio. Measures, never asserts: this VM has millisecond hypervisor stalls.
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "beacond/clock.hpp"
#include "beacond/config.hpp"
#include "beacond/lateness_stats.hpp"
#include "beacond/scheduler.hpp"
#include "beacond/timeline.hpp"
#include "rt/realtime.hpp"

namespace {

using lps::beacond::Timeline;

// Records the time of every write into a buffer sized up front.
class RecordingLines final : public lps::beacond::Lines {
 public:
  RecordingLines(lps::beacond::Clock& clock, std::size_t capacity) : clock_(clock) {
    times_.reserve(capacity);
  }
  std::size_t count() const noexcept override { return 1; }
  bool set(std::uint64_t) noexcept override {
    if (times_.size() < times_.capacity()) times_.push_back(clock_.now_ns());
    return true;
  }
  std::optional<std::uint64_t> get() noexcept override { return 0; }
  std::string last_error() const override { return ""; }
  const std::vector<std::int64_t>& times() const { return times_; }

 private:
  lps::beacond::Clock& clock_;
  std::vector<std::int64_t> times_;
};

struct Dist {
  double p50_us, p99_us, max_us;
};

Dist distribution(std::vector<std::int64_t> err) {
  std::sort(err.begin(), err.end());
  auto at = [&](double q) {
    return static_cast<double>(
               err[static_cast<std::size_t>(q * static_cast<double>(err.size() - 1))]) /
           1e3;
  };
  return {at(0.5), at(0.99), static_cast<double>(err.back()) / 1e3};
}

std::vector<std::int64_t> ideal_times(const Timeline& t, std::int64_t t_start, std::size_t n) {
  std::vector<std::int64_t> out;
  for (std::int64_t c = t_start; out.size() < n; c += t.period_ns)
    for (const auto& e : t.edges)
      if (out.size() < n) out.push_back(c + e.offset_ns);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  const std::string config = argc > 2 ? argv[2] : "beacon_controller/config/example.yaml";
  try {
    const lps::codebook::Codebook book;
    const auto cfg = lps::beacond::load_config(config, book);
    const Timeline t = build_timeline(cfg, book, lps::beacond::Mode::kRun);
    std::string why;
    const bool locked = lps::rt::lock_memory(why);
    const bool fifo = lps::rt::make_current_thread_fifo(50, why);
    std::printf(
        "beacond lateness benchmark: %.1f s each, %zu edges/period of %.1f ms, "
        "mlockall %s, SCHED_FIFO %s\n",
        seconds, t.edges.size(), static_cast<double>(t.period_ns) / 1e6, locked ? "yes" : "no",
        fifo ? "yes" : ("no (" + why + ")").c_str());
    lps::beacond::MonotonicClock clock;
    const auto duration = static_cast<std::int64_t>(seconds * 1e9);
    const std::size_t capacity =
        static_cast<std::size_t>(seconds * 1e9 / static_cast<double>(t.period_ns) + 2) *
        t.edges.size();

    // beacond's Scheduler: absolute deadlines.
    RecordingLines abs_lines(clock, capacity);
    lps::beacond::LatenessStats stats;
    std::atomic<bool> stop{false};
    const std::int64_t t0 = clock.now_ns() + 10'000'000;
    lps::beacond::Scheduler(abs_lines, clock, stats).run(t, t0, t0 + duration, stop);
    // After a stall the Scheduler writes the latest edge due and skips the rest, so each write
    // is compared with the latest ideal edge at or before it.
    const auto ideal_abs = ideal_times(t, t0, capacity + t.edges.size());
    std::vector<std::int64_t> err_abs;
    for (const std::int64_t w : abs_lines.times()) {
      const auto it = std::upper_bound(ideal_abs.begin(), ideal_abs.end(), w);
      err_abs.push_back(it == ideal_abs.begin() ? 0 : w - *std::prev(it));
    }

    // The peer: sleep the nominal gap after each write (relative nanosleep).
    RecordingLines rel_lines(clock, capacity);
    const std::int64_t t1 = clock.now_ns() + 10'000'000;
    clock.sleep_until(t1);
    std::size_t e = 0;
    while (clock.now_ns() < t1 + duration) {
      rel_lines.set(t.edges[e].mask);
      const std::size_t next = (e + 1) % t.edges.size();
      const std::int64_t gap = next == 0 ? t.period_ns - t.edges[e].offset_ns
                                         : t.edges[next].offset_ns - t.edges[e].offset_ns;
      timespec ts{static_cast<time_t>(gap / 1'000'000'000), static_cast<long>(gap % 1'000'000'000)};
      nanosleep(&ts, nullptr);
      e = next;
    }
    const auto ideal_rel = ideal_times(t, t1, rel_lines.times().size());
    std::vector<std::int64_t> err_rel;
    for (std::size_t i = 0; i < rel_lines.times().size(); ++i)
      err_rel.push_back(rel_lines.times()[i] - ideal_rel[i]);

    const Dist a = distribution(err_abs);
    const Dist r = distribution(err_rel);
    const auto s = stats.summary();
    std::printf("%-34s %10s %10s %10s %8s\n", "edge error vs ideal schedule", "p50 us", "p99 us",
                "max us", "edges");
    std::printf("%-34s %10.1f %10.1f %10.1f %8zu\n", "beacond (absolute deadlines)", a.p50_us,
                a.p99_us, a.max_us, err_abs.size());
    std::printf("%-34s %10.1f %10.1f %10.1f %8zu\n", "peer (relative sleeps)", r.p50_us, r.p99_us,
                r.max_us, err_rel.size());
    std::printf("ratio peer/beacond: p50 %.1fx, p99 %.1fx, max %.1fx\n", r.p50_us / a.p50_us,
                r.p99_us / a.p99_us, r.max_us / a.max_us);
    std::printf(
        "beacond's own stats: wake-up lateness p50 %.1f us, p99 %.1f us, max %.1f us, "
        "%llu missed edges\n",
        static_cast<double>(s.p50_ns) / 1e3, static_cast<double>(s.p99_ns) / 1e3,
        static_cast<double>(s.max_ns) / 1e3, static_cast<unsigned long long>(s.missed));
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "beacond_lateness_bench: error: %s\n", ex.what());
    return 1;
  }
  return 0;
}
