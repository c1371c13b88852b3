// A frame source run in its own producer thread, the way a real camera delivers frames from its
// hardware: the inner source (the synthetic camera) produces frames ahead of time into a fixed
// pool of preallocated buffers, and each is handed to the consumer no earlier than the moment
// its readout would end.
//
// Contract (FrameSource's): next() returns frames in sequence order with the inner source's
// sensor timestamps and sequence numbers; a view stays valid until the next call to next() or
// stop().
//
// Paced in real time (ThreadedSourceConfig::realtime): the producer renders up to pool_frames - 1
// frames ahead of the consumer. The release time of a frame is
//   timestamp_ns + exposure_ns + height * readout_line_ns
// (its readout end, CLOCK_MONOTONIC), and next() sleeps to it with clock_nanosleep(TIMER_ABSTIME)
// when it is within the timeout; a frame released later stays queued (kTimeout), so a consumer
// can take what one camera has released so far without waiting for its next frame.
// A consumer that falls behind sees what a real camera's would: a frame whose release time comes
// while every buffer is still queued or held is dropped (a sequence gap, counted in
// dropped_frames()). A frame the producer finished after its release time is released at once
// (counted in late_frames() when more than 5 ms late): the producer could not keep up.
// Paced asap (realtime = false): the producer renders the next frame only when next() asks for
// it and next() waits for it whatever its timeout (the unthreaded source's behaviour), so the
// frames, their order and window changes are exactly the inner source's: runs repeat.
// Window requests are checked against the full sensor here and applied by the producer before
// the next frame it renders: in real time that is the frame after the ones already rendered
// ahead (a few frames of delay, like a real camera's request queue).
// Scheduling: the producer inherits its creator's policy; under SCHED_FIFO/RR it drops to one
// priority below it, so the consumer preempts rendering ahead of time.
// Nothing allocates per frame: the pool, the queue and the error text are sized at start().
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "source/frame_source.hpp"

namespace lps::source {

struct ThreadedSourceConfig {
  bool realtime = true;                        // release at readout end; false: lock-step (asap)
  std::int64_t readout_line_ns = 0;            // the readout's row time (release-time term)
  int pool_frames = 6;                         // preallocated frame buffers (>= 2)
  std::int64_t late_threshold_ns = 5'000'000;  // late_frames() counts releases later than this
};

class ThreadedSource : public FrameSource {
 public:
  // Throws SourceError for a pool of fewer than 2 frames or a null inner source.
  ThreadedSource(std::unique_ptr<FrameSource> inner, const ThreadedSourceConfig& config);
  ~ThreadedSource() override;

  const SensorInfo& sensor() const override;
  // Starts the inner source in the calling thread (its errors throw here), then the producer.
  void start() override;
  // Stops and joins the producer, then stops the inner source.
  void stop() override;
  NextStatus next(std::chrono::nanoseconds timeout, FrameView* out) override;
  // Real time: the next frame if its readout ends by deadline_ns (CLOCK_MONOTONIC; sleeping to
  // it if that is still ahead), else kTimeout with the frame left queued, whenever the caller
  // comes: a consumer that is behind takes one camera's frames up to another camera's instant,
  // not all it has queued. asap: next().
  NextStatus next_released_by(std::int64_t deadline_ns, FrameView* out);
  bool request_window(const Window& w) override;
  Window window() const override;
  std::string_view last_error() const override;

  // Frames the inner source produced that found no free buffer by their release time.
  std::uint64_t dropped_frames() const { return dropped_.load(std::memory_order_relaxed); }
  // Frames released more than late_threshold_ns after their release time (producer too slow).
  std::uint64_t late_frames() const { return late_.load(std::memory_order_relaxed); }
  // CPU time of the producer thread (its rendering), ns.
  std::int64_t producer_cpu_ns() const { return producer_cpu_ns_.load(std::memory_order_relaxed); }
  // The inner source, for what is not part of FrameSource (e.g. a simulator's truth). Not to be
  // called while streaming.
  FrameSource& inner() { return *inner_; }

 private:
  struct Slot {
    std::unique_ptr<std::uint16_t[]> pixels;
    FrameView view;  // pixels point into `pixels`
    std::int64_t release_ns = 0;
  };
  struct Entry {
    int slot = -1;  // -1: a status without a frame (kEnd, kError)
    NextStatus status = NextStatus::kFrame;
  };

  void produce();
  bool push_locked(const Entry& e);

  std::unique_ptr<FrameSource> inner_;
  ThreadedSourceConfig config_;
  std::size_t slot_capacity_px_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable ready_cv_;  // the consumer waits for a queued entry
  std::condition_variable free_cv_;   // the producer waits for a free slot (or a request)
  std::vector<Slot> slots_;
  std::vector<int> free_;     // stack of free slot indices
  std::vector<Entry> queue_;  // ring of pool_frames + 2 entries
  std::size_t q_head_ = 0, q_size_ = 0;
  int held_ = -1;                               // the slot whose view the consumer holds
  std::uint64_t requested_ = 0, produced_ = 0;  // asap lock-step
  bool running_ = false, stopping_ = false, ended_ = false;
  Window window_;
  Window pending_window_;
  bool window_pending_ = false;
  std::string producer_error_, error_;
  std::thread thread_;
  std::atomic<std::uint64_t> dropped_{0}, late_{0};
  std::atomic<std::int64_t> producer_cpu_ns_{0};
};

}  // namespace lps::source
