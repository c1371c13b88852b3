// A frame source run in its own producer thread: see threaded_source.hpp.
#include "source/threaded_source.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace lps::source {
namespace {

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = deadline_ns / 1'000'000'000;
  ts.tv_nsec = deadline_ns % 1'000'000'000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// std::chrono::steady_clock is CLOCK_MONOTONIC (libstdc++), the frames' clock.
std::chrono::steady_clock::time_point at_ns(std::int64_t t_ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_ns));
}

constexpr std::size_t kErrorCapacity = 256;

void copy_text(std::string& to, std::string_view from) {
  to.assign(from.data(), std::min(from.size(), to.capacity()));  // never grows: reserved
}

}  // namespace

ThreadedSource::ThreadedSource(std::unique_ptr<FrameSource> inner,
                               const ThreadedSourceConfig& config)
    : inner_(std::move(inner)), config_(config) {
  if (!inner_) throw SourceError("ThreadedSource: no inner source");
  if (config_.pool_frames < 2)
    throw SourceError("ThreadedSource: pool_frames " + std::to_string(config_.pool_frames) +
                      " (need at least 2: one held by the consumer, one being filled)");
  const SensorInfo& info = inner_->sensor();
  slot_capacity_px_ = static_cast<std::size_t>(info.full_width) * info.full_height;
  window_ = inner_->window();
  producer_error_.reserve(kErrorCapacity);
  error_.reserve(kErrorCapacity);
}

ThreadedSource::~ThreadedSource() { stop(); }

const SensorInfo& ThreadedSource::sensor() const { return inner_->sensor(); }

void ThreadedSource::start() {
  if (running_) return;
  if (slots_.empty()) {
    // The pool: full-sensor capacity each (a window may grow to it), the current window's rows
    // touched now so the steady state does not fault.
    const std::size_t n = static_cast<std::size_t>(config_.pool_frames);
    slots_.resize(n);
    const std::size_t used = static_cast<std::size_t>(window_.width) * window_.height;
    for (Slot& s : slots_) {
      s.pixels.reset(new std::uint16_t[slot_capacity_px_]);
      std::memset(s.pixels.get(), 0, std::min(used, slot_capacity_px_) * sizeof(std::uint16_t));
    }
    free_.reserve(n);
    queue_.resize(n + 2);
  }
  inner_->start();
  {
    std::lock_guard lk(mutex_);
    free_.clear();
    for (int i = static_cast<int>(slots_.size()) - 1; i >= 0; --i) free_.push_back(i);
    q_head_ = q_size_ = 0;
    held_ = -1;
    requested_ = produced_ = 0;
    stopping_ = false;
    ended_ = false;
    running_ = true;
  }
  thread_ = std::thread([this] { produce(); });
}

void ThreadedSource::stop() {
  {
    std::lock_guard lk(mutex_);
    if (!running_) return;
    stopping_ = true;
  }
  free_cv_.notify_all();
  ready_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  inner_->stop();
  std::lock_guard lk(mutex_);
  running_ = false;
  stopping_ = false;
}

bool ThreadedSource::push_locked(const Entry& e) {
  if (q_size_ == queue_.size()) return false;
  queue_[(q_head_ + q_size_) % queue_.size()] = e;
  ++q_size_;
  return true;
}

void ThreadedSource::produce() {
  // The thread inherits its creator's scheduling. Under a real-time policy it runs one priority
  // below: the consumer, woken at a release, never waits behind frames rendered ahead (a real
  // camera's hardware takes no CPU from it); it still runs before normal-priority work.
  int policy = SCHED_OTHER;
  sched_param sp{};
  if (pthread_getschedparam(pthread_self(), &policy, &sp) == 0 &&
      (policy == SCHED_FIFO || policy == SCHED_RR) &&
      sp.sched_priority > sched_get_priority_min(policy)) {
    --sp.sched_priority;
    pthread_setschedparam(pthread_self(), policy, &sp);
  }
  const std::int64_t cpu0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
  for (;;) {
    {
      std::unique_lock lk(mutex_);
      if (!config_.realtime) free_cv_.wait(lk, [&] { return stopping_ || requested_ > produced_; });
      if (stopping_) break;
      if (window_pending_) {
        if (inner_->request_window(pending_window_)) window_ = pending_window_;
        window_pending_ = false;
      }
    }
    FrameView v;
    const NextStatus st = inner_->next(std::chrono::milliseconds(100), &v);
    producer_cpu_ns_.store(clock_ns(CLOCK_THREAD_CPUTIME_ID) - cpu0, std::memory_order_relaxed);
    if (st != NextStatus::kFrame) {
      if (st == NextStatus::kTimeout && config_.realtime) continue;  // the consumer times out
      std::lock_guard lk(mutex_);
      if (st != NextStatus::kEnd) copy_text(producer_error_, inner_->last_error());
      if (push_locked({-1, st})) ++produced_;
      ready_cv_.notify_one();
      if (st == NextStatus::kEnd) {
        ended_ = true;
        break;
      }
      continue;
    }
    const std::int64_t release = v.timestamp_ns + v.exposure_ns +
                                 static_cast<std::int64_t>(v.height) * config_.readout_line_ns;
    int slot = -1;
    {
      std::unique_lock lk(mutex_);
      if (config_.realtime) {
        // A buffer must be free by the time the readout ends, as for a real sensor.
        free_cv_.wait_until(lk, at_ns(release), [&] { return stopping_ || !free_.empty(); });
      } else {
        free_cv_.wait(lk, [&] { return stopping_ || !free_.empty(); });
      }
      if (stopping_) break;
      if (free_.empty()) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      slot = free_.back();
      free_.pop_back();
    }
    Slot& s = slots_[static_cast<std::size_t>(slot)];
    const std::size_t w = static_cast<std::size_t>(v.width), h = static_cast<std::size_t>(v.height);
    if (w * h > slot_capacity_px_ || v.stride_px < v.width) {
      std::lock_guard lk(mutex_);
      free_.push_back(slot);
      copy_text(producer_error_, "a frame larger than the sensor (or stride < width)");
      if (push_locked({-1, NextStatus::kError})) ++produced_;
      ready_cv_.notify_one();
      continue;
    }
    for (std::size_t y = 0; y < h; ++y)
      std::memcpy(s.pixels.get() + y * w,
                  v.pixels.data() + y * static_cast<std::size_t>(v.stride_px),
                  w * sizeof(std::uint16_t));
    s.view = v;
    s.view.pixels = std::span<const std::uint16_t>(s.pixels.get(), w * h);
    s.view.stride_px = v.width;
    s.release_ns = release;
    if (config_.realtime && clock_ns(CLOCK_MONOTONIC) - release > config_.late_threshold_ns)
      late_.fetch_add(1, std::memory_order_relaxed);
    std::lock_guard lk(mutex_);
    push_locked({slot, NextStatus::kFrame});  // never full: an entry per slot and two more
    ++produced_;
    ready_cv_.notify_one();
  }
}

NextStatus ThreadedSource::next(std::chrono::nanoseconds timeout, FrameView* out) {
  return next_released_by(clock_ns(CLOCK_MONOTONIC) + timeout.count(), out);
}

NextStatus ThreadedSource::next_released_by(std::int64_t deadline, FrameView* out) {
  std::unique_lock lk(mutex_);
  if (!running_) {
    copy_text(error_, "next() before start()");
    return NextStatus::kError;
  }
  if (held_ >= 0) {  // the previous view ends here
    free_.push_back(held_);
    held_ = -1;
    free_cv_.notify_one();
  }
  if (!config_.realtime) {
    if (q_size_ == 0 && !ended_) {
      ++requested_;
      free_cv_.notify_one();
      ready_cv_.wait(lk, [&] { return q_size_ > 0 || ended_; });
    }
  } else {
    if (!ready_cv_.wait_until(lk, at_ns(deadline), [&] { return q_size_ > 0 || ended_; })) {
      copy_text(error_, "no frame from the producer within the timeout");
      return NextStatus::kTimeout;
    }
    // A frame whose readout ends after the timeout is not available yet: it stays queued.
    const Entry& head = queue_[q_head_];
    if (q_size_ > 0 && head.slot >= 0 &&
        slots_[static_cast<std::size_t>(head.slot)].release_ns > deadline) {
      copy_text(error_, "the next frame's readout ends after the deadline");
      return NextStatus::kTimeout;
    }
  }
  if (q_size_ == 0) return NextStatus::kEnd;
  const Entry e = queue_[q_head_];
  q_head_ = (q_head_ + 1) % queue_.size();
  --q_size_;
  if (e.slot < 0) {
    if (e.status != NextStatus::kEnd) copy_text(error_, producer_error_);
    return e.status;
  }
  held_ = e.slot;
  const Slot& s = slots_[static_cast<std::size_t>(e.slot)];
  lk.unlock();
  if (config_.realtime && s.release_ns > clock_ns(CLOCK_MONOTONIC)) sleep_until_ns(s.release_ns);
  *out = s.view;
  return NextStatus::kFrame;
}

bool ThreadedSource::request_window(const Window& w) {
  const SensorInfo& info = inner_->sensor();
  const Window full{0, 0, info.full_width, info.full_height};
  if (w.width <= 0 || w.height <= 0 || !full.contains(w)) return false;
  std::lock_guard lk(mutex_);
  pending_window_ = w;
  window_pending_ = true;
  return true;
}

Window ThreadedSource::window() const {
  std::lock_guard lk(mutex_);
  return window_pending_ ? pending_window_ : window_;
}

std::string_view ThreadedSource::last_error() const { return error_; }

}  // namespace lps::source
