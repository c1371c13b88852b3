// beacond's core: mode changes, reload, status, stats, self-test and the safe state.
#include "beacond/daemon.hpp"

#include <cstdio>
#include <sstream>

#include "beacond/control.hpp"
#include "beacond/scheduler.hpp"
#include "codebook/chip_decoder.hpp"
#include "rt/realtime.hpp"

namespace lps::beacond {
namespace {

// Lead time from the end of the timing thread's set-up to the first edge of a mode.
constexpr std::int64_t kStartLeadNs = 1'000'000;

LineRequest request_for(const Config& c) {
  LineRequest r;
  r.chip = c.gpio.chip;
  r.consumer = c.gpio.consumer;
  r.offsets = c.offsets();
  r.active_low = c.gpio.active_low;
  r.initial_mask = c.safe_mask();
  return r;
}

bool same_lines(const Config& a, const Config& b) {
  return a.gpio.chip == b.gpio.chip && a.gpio.active_low == b.gpio.active_low &&
         a.offsets() == b.offsets() && a.gpio.consumer == b.gpio.consumer;
}

std::string us(std::int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", static_cast<double>(ns) / 1e3);
  return buf;
}

}  // namespace

Daemon::Daemon(DaemonOptions options, Clock& clock, const codebook::Codebook& book)
    : options_(std::move(options)), clock_(clock), book_(book) {}

Daemon::~Daemon() { shutdown(); }

void Daemon::open(const Config& config) {
  lines_ = open_lines(options_.gpio_spec, request_for(config), clock_);
}

void Daemon::start() {
  config_ = load_config(options_.config_path, book_);
  open(config_);
  std::string why;
  mlocked_ = options_.realtime && rt::lock_memory(why);
  rt_note_ = mlocked_            ? "mlockall: yes"
             : options_.realtime ? "mlockall: not permitted (" + why + ")"
                                 : "mlockall: not requested";
  started_ns_ = clock_.now_ns();
  if (options_.mode != Mode::kSelftest) start_mode(options_.mode);
}

void Daemon::start_mode(Mode mode) {
  stop_thread();
  mode_ = mode;
  timeline_ = build_timeline(config_, book_, mode == Mode::kSelftest ? Mode::kOff : mode);
  stop_ = false;
  thread_ = std::thread([this] {
    if (options_.realtime) {
      std::string why;
      fifo_ = rt::make_current_thread_fifo(options_.rt_priority, why);
      std::lock_guard lock(failure_mutex_);
      fifo_note_ = fifo_ ? "SCHED_FIFO: yes (priority " + std::to_string(options_.rt_priority) + ")"
                         : "SCHED_FIFO: not permitted (" + why + "), running SCHED_OTHER";
    }
    rt_ready_ = true;
    rt_ready_.notify_all();
    Scheduler scheduler(*lines_, clock_, stats_);
    // After the set-up: with mlockall(MCL_FUTURE) the new stack is faulted in first.
    const std::int64_t t_start = clock_.now_ns() + kStartLeadNs;
    const RunResult r = scheduler.run(timeline_, t_start, options_.end_ns, stop_);
    if (!r.ok) {
      std::lock_guard lock(failure_mutex_);
      failure_ = r.error;
      failed_ = true;
    } else if (!stop_) {
      finished_ = true;
    }
  });
}

void Daemon::stop_thread() {
  if (!thread_.joinable()) return;
  stop_ = true;
  thread_.join();
}

void Daemon::shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  stop_thread();
  if (lines_) {
    if (!lines_->set(config_.safe_mask())) {
      std::fprintf(stderr, "beacond: error: could not set the safe state: %s\n",
                   lines_->last_error().c_str());
    }
    lines_->flush();
  }
}

std::string Daemon::realtime_note() const {
  if (thread_.joinable()) rt_ready_.wait(false);
  std::lock_guard lock(failure_mutex_);
  return rt_note_ + "; " + (options_.realtime ? fifo_note_ : "SCHED_FIFO: not requested");
}

std::string Daemon::failure() const {
  std::lock_guard lock(failure_mutex_);
  return failure_;
}

std::string Daemon::set_mode(Mode mode) {
  if (mode == Mode::kSelftest) {
    const Mode previous = mode_;
    stop_thread();
    const SelftestReport r = selftest();
    start_mode(previous);
    std::string flat = r.text;
    for (char& c : flat)
      if (c == '\n') c = ';';
    return std::string(r.ok ? "ok" : "err") + " selftest " + (r.ok ? "pass" : "fail") + ": " + flat;
  }
  start_mode(mode);
  return "ok mode=" + std::string(mode_name(mode));
}

std::string Daemon::reload() {
  Config fresh;
  try {
    fresh = load_config(options_.config_path, book_);
  } catch (const ConfigError& e) {
    return std::string("err config: ") + e.what() + " (still running the previous config)";
  }
  const Mode mode = mode_;
  if (same_lines(fresh, config_)) {
    stop_thread();
    config_ = fresh;
  } else {
    // Open the new lines before letting go of the old ones would fail on shared lines: put the
    // old ones safe, release them, then request the new set in its safe state.
    stop_thread();
    lines_->set(config_.safe_mask());
    lines_->flush();
    lines_.reset();
    try {
      open(fresh);
    } catch (const GpioError& e) {
      failed_ = true;
      std::lock_guard lock(failure_mutex_);
      failure_ = e.what();
      return std::string("err gpio: ") + e.what();
    }
    config_ = fresh;
  }
  start_mode(mode);
  return "ok reloaded " + config_.source + " lines=" + std::to_string(config_.beacons.size());
}

std::string Daemon::status() const {
  std::ostringstream s;
  s << "ok mode=" << mode_name(mode_) << " lines=" << config_.beacons.size()
    << " chip=" << config_.gpio.chip << " gpio=" << options_.gpio_spec
    << " chip_period_ns=" << config_.timing.chip_period_ns() << " period_ns=" << timeline_.period_ns
    << " sched=" << (fifo_ ? "fifo" : "other") << " mlock=" << (mlocked_ ? "yes" : "no")
    << " uptime_s=" << (clock_.now_ns() - started_ns_) / 1'000'000'000 << " ids=";
  for (std::size_t i = 0; i < config_.beacons.size(); ++i)
    s << (i ? "," : "") << config_.beacons[i].line << ":" << config_.beacons[i].id;
  return s.str();
}

std::string Daemon::stats() const {
  const LatenessSummary l = stats_.summary();
  std::ostringstream s;
  s << "ok edges=" << l.edges << " missed=" << l.missed << " late_p50_us=" << us(l.p50_ns)
    << " late_p99_us=" << us(l.p99_ns) << " late_max_us=" << us(l.max_ns)
    << " late_mean_us=" << us(static_cast<std::int64_t>(l.mean_ns));
  return s.str();
}

SelftestReport Daemon::selftest() {
  SelftestReport r;
  std::ostringstream out;
  auto check = [&](bool ok, const std::string& what) {
    out << (ok ? "pass " : "FAIL ") << what << "\n";
    r.ok = r.ok && ok;
  };
  // Each line alone, then all, then none: the backend must read back what was written.
  const std::size_t n = config_.beacons.size();
  for (std::size_t i = 0; i <= n + 1; ++i) {
    const std::uint64_t all = n >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n) - 1;
    const std::uint64_t mask = i < n ? std::uint64_t{1} << i : (i == n ? all : 0);
    const bool wrote = lines_->set(mask);
    const auto back = lines_->get();
    const std::string what = i < n ? "line " + std::to_string(config_.beacons[i].line) + " (" +
                                         config_.beacons[i].name + ") alone"
                                   : (i == n ? "all lines on" : "all lines off");
    check(wrote && back && *back == mask, what);
    clock_.sleep_until(clock_.now_ns() + 20'000'000);
  }
  // Every configured ID round-trips through the codebook decoder from every shift.
  const codebook::ChipDecoder decoder(book_, 1);
  bool codes_ok = true;
  for (const auto& b : config_.beacons) {
    for (int s = 0; s < book_.length_chips(); ++s) {
      const auto hit = decoder.decode(codebook::rotate(book_.word(b.id), s, book_.length_chips()));
      codes_ok = codes_ok && hit && hit->id == b.id && hit->shift == s;
    }
  }
  check(codes_ok, "codebook round trip of " + std::to_string(n) + " IDs");
  // The clock: 50 one-millisecond absolute sleeps, report the worst wake-up lateness.
  std::int64_t worst = 0;
  std::int64_t t = clock_.now_ns();
  for (int i = 0; i < 50; ++i) {
    t += 1'000'000;
    clock_.sleep_until(t);
    worst = std::max(worst, clock_.now_ns() - t);
  }
  // Reported, not judged: a loaded machine or a hypervisor stall is not a wiring fault.
  const bool timely = worst < config_.timing.chip_period_ns() / 4;
  out << (timely ? "info" : "WARN") << " clock: worst wake-up lateness " << us(worst)
      << " us of 50 sleeps" << (timely ? "" : " (over a quarter chip: expect chip errors)") << "\n";
  lines_->set(config_.safe_mask());
  lines_->flush();
  r.text = out.str();
  if (!r.text.empty()) r.text.pop_back();
  return r;
}

std::string Daemon::handle_line(std::string_view line) {
  const Command c = parse_command(line);
  if (!lines_) return "err no GPIO lines: " + failure();
  switch (c.kind) {
    case Command::Kind::kEmpty:
      return "";
    case Command::Kind::kStatus:
      lines_->flush();
      return status();
    case Command::Kind::kStats:
      lines_->flush();
      return stats();
    case Command::Kind::kMode:
      return set_mode(c.mode);
    case Command::Kind::kReload:
      return reload();
    case Command::Kind::kHelp:
      return std::string(help_text());
    case Command::Kind::kQuit:
      quit_ = true;
      return "ok bye";
    case Command::Kind::kInvalid:
      return "err " + c.error;
  }
  return "err internal";
}

}  // namespace lps::beacond
