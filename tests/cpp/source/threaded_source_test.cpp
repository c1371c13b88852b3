// ThreadedSource over the real synthetic camera: the FrameSource contract, asap frames identical
// to the unthreaded camera's (determinism), real-time release never before readout end with the
// camera's own timestamps, and dropped frames (counted, as sequence gaps) when the consumer stalls.
#include "source/threaded_source.hpp"

#include <time.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "../sim/sim_test_util.hpp"
#include "frame_source_contract.hpp"
#include "sim/scenario.hpp"
#include "sim/synthetic_camera.hpp"

namespace lps::source {
namespace {

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

sim::Scenario default_scenario() { return sim::load_scenario(sim::test::scenario_path("default")); }

// A scenario on this machine's clock, starting shortly, as lpsd runs it.
sim::Scenario live_scenario() {
  sim::Scenario s = default_scenario();
  s.start_time_ns = mono_ns() + 20'000'000;
  s.frames = 0;  // unbounded, as lpsd runs it
  return s;
}

ThreadedSourceConfig realtime_config(const sim::Scenario& s, int pool = 6) {
  ThreadedSourceConfig c;
  c.realtime = true;
  c.readout_line_ns = static_cast<std::int64_t>(s.sensor.line_time_us * 1e3);
  c.pool_frames = pool;
  return c;
}

TEST(ThreadedSource, RefusesABadPoolOrNoSource) {
  ThreadedSourceConfig c;
  c.pool_frames = 1;
  EXPECT_THROW(ThreadedSource(std::make_unique<sim::SyntheticCamera>(default_scenario()), c),
               SourceError);
  EXPECT_THROW(ThreadedSource(nullptr, ThreadedSourceConfig{}), SourceError);
}

TEST(ThreadedSource, NextBeforeStartIsAnErrorNotACrash) {
  ThreadedSource src(std::make_unique<sim::SyntheticCamera>(default_scenario()),
                     ThreadedSourceConfig{});
  FrameView f;
  EXPECT_EQ(src.next(std::chrono::milliseconds(1), &f), NextStatus::kError);
  EXPECT_FALSE(src.last_error().empty());
}

TEST(ThreadedSource, PassesTheFrameSourceContractInRealTime) {
  sim::Scenario s = live_scenario();
  s.sensor.drop_probability = 0.1;  // the camera's own drops: sequence gaps
  auto cam = std::make_unique<sim::SyntheticCamera>(s);
  cam->set_frame_limit(40);
  ThreadedSource src(std::move(cam), realtime_config(s));
  const int n = testing::check_frame_source_contract(src, 100, std::chrono::seconds(1));
  EXPECT_GT(n, 20);
  EXPECT_LT(n, 40);
}

// asap: the same frames, in the same order, with the same pixels as the camera run unthreaded,
// window changes included.
TEST(ThreadedSource, AsapGivesTheUnthreadedCamerasFramesExactly) {
  sim::Scenario s = default_scenario();
  s.sensor.drop_probability = 0.05;
  sim::SyntheticCamera bare(s);
  ThreadedSourceConfig c;
  c.realtime = false;
  ThreadedSource src(std::make_unique<sim::SyntheticCamera>(s), c);
  bare.start();
  src.start();
  const Window other{200, 400, 640, 128};
  for (int i = 0; i < 60; ++i) {
    SCOPED_TRACE(::testing::Message() << "frame " << i);
    if (i == 25) {
      ASSERT_TRUE(bare.request_window(other));
      ASSERT_TRUE(src.request_window(other));
      EXPECT_EQ(src.window(), other);
    }
    FrameView a, b;
    ASSERT_EQ(bare.next(std::chrono::milliseconds(20), &a), NextStatus::kFrame);
    // A timeout far below a frame's render time: asap waits for the frame anyway.
    ASSERT_EQ(src.next(std::chrono::nanoseconds(1), &b), NextStatus::kFrame) << src.last_error();
    ASSERT_EQ(a.sequence, b.sequence);
    ASSERT_EQ(a.timestamp_ns, b.timestamp_ns);
    ASSERT_EQ(a.window, b.window);
    ASSERT_EQ(a.exposure_ns, b.exposure_ns);
    ASSERT_EQ(a.line_time_ns, b.line_time_ns);
    ASSERT_EQ(b.stride_px, b.width);
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x)
        if (a.at(x, y) != b.at(x, y)) FAIL() << "pixel " << x << "," << y << " differs";
  }
  EXPECT_EQ(src.dropped_frames(), 0u);
  src.stop();
}

// Real time: every frame carries the camera's timestamp for its sequence number and is
// released no earlier than its readout end.
TEST(ThreadedSource, ReleasesAtReadoutEndWithTheCamerasTimestamps) {
  const sim::Scenario s = live_scenario();
  std::map<std::uint64_t, std::int64_t> expected;
  {
    sim::SyntheticCamera bare(s);
    bare.start();
    FrameView f;
    for (int i = 0; i < 400; ++i) {  // room for drops on a stalled machine
      ASSERT_EQ(bare.next(std::chrono::milliseconds(20), &f), NextStatus::kFrame);
      expected[f.sequence] = f.timestamp_ns;
    }
  }
  const ThreadedSourceConfig c = realtime_config(s, 32);
  ThreadedSource src(std::make_unique<sim::SyntheticCamera>(s), c);
  src.start();
  std::uint64_t prev = 0;
  int got = 0;
  FrameView f;
  while (got < 60) {
    const NextStatus st = src.next(std::chrono::seconds(1), &f);
    ASSERT_EQ(st, NextStatus::kFrame) << src.last_error();
    const std::int64_t now = mono_ns();
    ++got;
    if (got > 1) {
      EXPECT_GT(f.sequence, prev);
    }
    prev = f.sequence;
    ASSERT_TRUE(expected.count(f.sequence));
    EXPECT_EQ(f.timestamp_ns, expected[f.sequence]);
    const std::int64_t release = f.timestamp_ns + f.exposure_ns + f.height * c.readout_line_ns;
    EXPECT_GE(now, release) << "frame " << f.sequence << " released before its readout ended";
  }
  src.stop();
}

// A consumer that stops taking frames while the camera runs on: the frames whose readout ends
// with every buffer taken are lost, as sequence gaps, counted by dropped_frames().
TEST(ThreadedSource, AStalledConsumerSeesCountedDrops) {
  sim::Scenario s = live_scenario();
  s.sensor.drop_probability = 0;  // only the consumer's drops
  ThreadedSource src(std::make_unique<sim::SyntheticCamera>(s), realtime_config(s, 3));
  src.start();
  FrameView f;
  ASSERT_EQ(src.next(std::chrono::seconds(1), &f), NextStatus::kFrame) << src.last_error();
  std::uint64_t prev = f.sequence, gaps = 0;
  // 30 frame periods with the pool (3 buffers: one held, two queued) full.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(src.next(std::chrono::seconds(1), &f), NextStatus::kFrame) << src.last_error();
    ASSERT_GT(f.sequence, prev);
    gaps += f.sequence - prev - 1;
    prev = f.sequence;
  }
  src.stop();
  EXPECT_GT(src.dropped_frames(), 20u);
  EXPECT_EQ(gaps, src.dropped_frames()) << "every drop is a sequence gap and nothing else is";
}

// A frame whose readout ends after the timeout is not handed out early, and not lost: it stays
// queued for the next call.
TEST(ThreadedSource, AFrameNotYetReleasedStaysQueued) {
  sim::Scenario s = live_scenario();
  s.sensor.drop_probability = 0;
  const ThreadedSourceConfig c = realtime_config(s, 32);
  ThreadedSource src(std::make_unique<sim::SyntheticCamera>(s), c);
  src.start();
  FrameView f;
  int early = 0;
  std::uint64_t prev = 0, gaps = 0;
  auto took = [&](int i) {
    if (i > 0) gaps += f.sequence - prev - 1;
    prev = f.sequence;
  };
  for (int i = 0; i < 30; ++i) {
    ASSERT_EQ(src.next(std::chrono::seconds(1), &f), NextStatus::kFrame) << src.last_error();
    ASSERT_TRUE(i == 0 || f.sequence > prev);
    took(i);
    // Straight after a release the next frame is a frame period away.
    const NextStatus st = src.next(std::chrono::nanoseconds(0), &f);
    if (st == NextStatus::kTimeout) {
      ++early;
      EXPECT_FALSE(src.last_error().empty());
    } else {
      ASSERT_EQ(st, NextStatus::kFrame);  // this consumer was late: the frame was released
      ASSERT_GT(f.sequence, prev);
      EXPECT_GE(mono_ns(), f.timestamp_ns + f.exposure_ns + f.height * c.readout_line_ns);
      took(1);
    }
  }
  src.stop();
  EXPECT_GT(early, 0);
  // A frame answered with kTimeout came with the next call: only real drops (a stalled machine
  // filling the pool) leave gaps.
  EXPECT_EQ(gaps, src.dropped_frames());
}

TEST(ThreadedSource, RestartCarriesOnInSequence) {
  const sim::Scenario s = live_scenario();
  ThreadedSource src(std::make_unique<sim::SyntheticCamera>(s), realtime_config(s));
  src.start();
  FrameView f;
  ASSERT_EQ(src.next(std::chrono::seconds(1), &f), NextStatus::kFrame);
  const std::uint64_t a = f.sequence;
  src.stop();
  src.start();
  ASSERT_EQ(src.next(std::chrono::seconds(1), &f), NextStatus::kFrame) << src.last_error();
  EXPECT_GT(f.sequence, a);
  src.stop();
}

}  // namespace
}  // namespace lps::source
