// Tests of lps::detect::BlockHistory: block photometry of a spot in old frames, its noise, times,
// capacity, the reference grid moving, a moving spot, and the differencer keeping its frames.
#include "detect/block_history.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "blink_scene.hpp"
#include "codebook/cyclic_code.hpp"
#include "detect/frame_differencer.hpp"
#include "support/alloc_counter.hpp"

namespace lps::detect {
namespace {

constexpr NoiseModel kNoise{0.1, 0.3, 0};

// A frame of w x h blocks at (bx0, by0), every block `background` but the ones listed.
struct Blocks {
  int bx0 = 0, by0 = 0, w = 0, h = 0;
  std::vector<std::uint16_t> v;
  Blocks(int x0, int y0, int width, int height, std::uint16_t background)
      : bx0(x0),
        by0(y0),
        w(width),
        h(height),
        v(static_cast<std::size_t>(width * height), background) {}
  void set(int bx, int by, std::uint16_t value) {
    v[static_cast<std::size_t>((by - by0) * w + (bx - bx0))] = value;
  }
};

void push(BlockHistory& h, const Blocks& b, std::int64_t t_ns, int offset_x = 0, int offset_y = 0,
          std::int64_t line_time_ns = 0) {
  BlockHistory::Frame f{b.bx0, b.by0, b.w, b.h, offset_x, offset_y, t_ns, line_time_ns, 100'000, 0};
  std::uint16_t* d = h.push(f);
  ASSERT_NE(d, nullptr);
  std::copy(b.v.begin(), b.v.end(), d);
}

TEST(BlockHistory, ReadsACoreMinusItsRowsBackground) {
  BlockHistory h(1 << 20, 64, kNoise);
  // A spot at pixel (21.0, 11.0): block (10, 5) holds pixels 20-21, rows 10-11.
  for (int i = 0; i < 10; ++i) {
    Blocks b(0, 0, 32, 16, 400);
    if (i % 2 == 1) b.set(10, 5, 400 + 200);  // lit in odd frames
    // Above and below the core's rows: brighter sky that must not enter its background.
    for (int x = 0; x < 32; ++x) {
      b.set(x, 3, 900);
      b.set(x, 7, 900);
    }
    push(h, b, 1'000'000 * i);
  }
  std::array<HistoryLevel, 16> out{};
  const int n = h.levels({21.0, 11.0, 0, 0, 9'000'000}, 9'000'000, out);
  ASSERT_EQ(n, 9) << "the frames before before_ns only";
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(out[static_cast<std::size_t>(i)].t_ns, 1'000'000 * i + 50'000) << "mid-exposure";
    EXPECT_NEAR(out[static_cast<std::size_t>(i)].level, i % 2 == 1 ? 200.0 : 0.0, 1e-3) << i;
  }
  // Core of 4 blocks at 400 DN and the side's mean of 6: 4 x (0.1 x 400 + 4 x 0.09 + 1/3) plus
  // 16 / 6 of one block's variance.
  const double block_var = 0.1 * 400 + 4 * 0.09 + 4.0 / 12.0;
  EXPECT_NEAR(out[0].sigma, std::sqrt(4 * block_var + 16.0 * block_var / 6.0), 1e-3);
  EXPECT_EQ(h.frames(), 10);
}

TEST(BlockHistory, KeepsTheNewestFramesItHasRoomFor) {
  // Room for 3 frames of (32 + 1) x (16 + 1) blocks.
  BlockHistory h(3 * 33 * 17 * sizeof(std::uint16_t), 64, kNoise);
  for (int i = 0; i < 7; ++i) {
    Blocks b(0, 0, 32, 16, 400);
    b.set(10, 5, static_cast<std::uint16_t>(400 + 10 * i));
    push(h, b, 1'000'000 * i);
  }
  EXPECT_EQ(h.capacity_frames(), 3);
  EXPECT_EQ(h.frames(), 3);
  std::array<HistoryLevel, 2> out{};
  // The newest two of those before 6 ms: frames 4 and 5.
  ASSERT_EQ(h.levels({21.0, 11.0, 0, 0, 6'000'000}, 6'000'000, out), 2);
  EXPECT_NEAR(out[0].level, 40.0, 1e-3);
  EXPECT_NEAR(out[1].level, 50.0, 1e-3);
  // A larger view lays the ring out afresh (room for one frame of it); a cleared ring reads
  // nothing.
  Blocks big(0, 0, 40, 20, 400);
  push(h, big, 8'000'000);
  EXPECT_EQ(h.frames(), 1);
  EXPECT_EQ(h.capacity_frames(), 1);
  EXPECT_EQ(h.levels({21.0, 11.0, 0, 0, 9'000'000}, 9'000'000, out), 1);
  // A position or velocity that is no pixel's reads nothing.
  EXPECT_EQ(h.levels({std::nan(""), 11.0, 0, 0, 9'000'000}, 9'000'000, out), 0);
  EXPECT_EQ(h.levels({21.0, 11.0, 1e300, 0, 9'000'000}, 9'000'000, out), 0);
  h.clear();
  EXPECT_EQ(h.levels({21.0, 11.0, 0, 0, 9'000'000}, 9'000'000, out), 0);
  // No room for one frame: nothing is kept.
  BlockHistory tiny(16, 64, kNoise);
  BlockHistory::Frame f{0, 0, 32, 16, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(tiny.push(f), nullptr);
}

TEST(BlockHistory, FollowsTheGridAndTheSpotsOwnMotion) {
  BlockHistory h(1 << 20, 64, kNoise);
  // The spot moves 2 px (one block) right every frame on the reference grid, blinking (lit in
  // even frames); the image is offset by 6 px from the grid.
  const int offset_x = 6;
  for (int i = 0; i < 9; ++i) {
    Blocks b(0, 0, 40, 16, 300);
    if (i % 2 == 0) b.set(8 + i, 5, 300 + 100);
    push(h, b, 1'000'000 * i, offset_x);
  }
  // Now (frame 8) at image pixel 2 x 16 + 6 + 0.5: moving at 2 px a ms = 2000 px/s.
  auto expect_blinks = [&](const BlockHistory::SpotPath& path) {
    std::array<HistoryLevel, 16> out{};
    ASSERT_EQ(h.levels(path, 9'000'000, out), 9);
    for (int i = 0; i < 9; ++i)
      EXPECT_NEAR(out[static_cast<std::size_t>(i)].level, i % 2 == 0 ? 100.0 : 0.0, 1e-3) << i;
  };
  expect_blinks({2 * 16 + offset_x + 0.5, 11.0, 2000.0, 0, 8'000'000});
  // The grid recentred by 3 blocks (reference = old - 3): the same spot reads the same.
  h.shift_reference(3, 0);
  expect_blinks({2 * 16 + offset_x + 0.5, 11.0, 2000.0, 0, 8'000'000});
  // A velocity far off (a young track's estimate): standing still is tried too.
  BlockHistory s(1 << 20, 64, kNoise);
  for (int i = 0; i < 9; ++i) {
    Blocks b(0, 0, 40, 16, 300);
    if (i % 2 == 0) b.set(12, 5, 300 + 100);
    push(s, b, 1'000'000 * i);
  }
  std::array<HistoryLevel, 16> out{};
  ASSERT_EQ(s.levels({2 * 12 + 0.5, 11.0, 3000.0, 0, 8'000'000}, 9'000'000, out), 9);
  for (int i = 0; i < 9; ++i)
    EXPECT_NEAR(out[static_cast<std::size_t>(i)].level, i % 2 == 0 ? 100.0 : 0.0, 1e-3) << i;
}

TEST(BlockHistory, RollingShutterRowTimes) {
  BlockHistory h(1 << 20, 64, kNoise);
  Blocks b(0, 0, 32, 16, 300);
  push(h, b, 1'000'000, 0, 0, 10'000);
  push(h, b, 2'000'000, 0, 0, 10'000);
  std::array<HistoryLevel, 4> out{};
  ASSERT_EQ(h.levels({21.0, 11.0, 0, 0, 2'000'000}, 2'000'000, out), 1);
  EXPECT_EQ(out[0].t_ns, 1'000'000 + 11 * 10'000 + 50'000);
}

TEST(BlockHistory, TheDifferencerKeepsItsFramesWithoutAllocating) {
  const codebook::Codebook book;
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 5;
  test::BlinkScene scene(c, book);
  scene.spots.push_back({.id = 3, .x = 30.5, .y = 20.5, .signal_e = 20000});
  DifferencerConfig d;
  const auto n = test::scene_noise(c);
  d.noise = {n.dn_per_e, n.read_noise_dn, n.black_dn};
  d.history_frames = 40;
  FrameDifferencer det(c.width, c.height, c.bit_depth, d);
  std::vector<double> truth;
  for (std::uint64_t i = 0; i < 30; ++i) det.process(scene.render(i));
  long allocations = 0;
  std::int64_t last_ns = 0;
  for (std::uint64_t i = 30; i < 60; ++i) {
    const source::FrameView v = scene.render(i);
    const long before = test::allocation_count();
    det.process(v);
    allocations += test::allocation_count() - before;
    truth.push_back(scene.truth_on()[0]);
    last_ns = v.timestamp_ns;
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(det.history().frames(), 40);
  std::array<HistoryLevel, 64> out{};
  const int got = det.history().levels({30.5, 20.5, 0, 0, last_ns}, last_ns + 1, out);
  ASSERT_EQ(got, 40);
  // The last 30 levels follow the beacon's on fraction: 20,000 e x 0.1023 DN/e when on.
  const double on_dn = 20000 * c.dn_per_e;
  for (int i = 0; i < 30; ++i) {
    const double expect = truth[static_cast<std::size_t>(i)] * on_dn;
    EXPECT_NEAR(out[static_cast<std::size_t>(10 + i)].level, expect, 0.05 * on_dn + 60) << i;
  }
}

}  // namespace
}  // namespace lps::detect
