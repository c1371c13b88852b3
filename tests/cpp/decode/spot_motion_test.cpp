// Tests of the tracker's spot motion filter: a faint still spot's noise is not read as motion, a
// bright moving spot's velocity is learnt, a shaking image is followed without a velocity, a spot
// put back elsewhere keeps its velocity when asked.
#include "decode/spot_motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace lps::decode {
namespace {

constexpr std::int64_t kFrameNs = 3'333'333;  // 300 fps

TEST(SpotMotion, AFaintStillSpotIsNotReadAsMoving) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.3);
  SpotMotion m;
  double raw_velocity_sq = 0, last_x = 0;
  for (int i = 1; i <= 300; ++i) {
    const double x = 100.0 + noise(rng), y = 50.0 + noise(rng);
    m.update(x, y, 0.3, i * kFrameNs);
    if (i > 1) raw_velocity_sq += std::pow((x - last_x) / (kFrameNs * 1e-9), 2);
    last_x = x;
  }
  // Differencing consecutive positions reads ~130 px/s of motion (4 px over a 10-frame dark
  // run); the filter a few, and its prediction through the run stays within the aperture.
  EXPECT_GT(std::sqrt(raw_velocity_sq / 299), 100.0);
  EXPECT_LT(std::abs(m.vx()), 15.0);
  EXPECT_LT(std::abs(m.vy()), 15.0);
  EXPECT_NEAR(m.x(), 100.0, 0.15);
  EXPECT_NEAR(m.predict_x(310 * kFrameNs), 100.0, 0.4);
  EXPECT_NEAR(m.predict_y(310 * kFrameNs), 50.0, 0.4);
}

TEST(SpotMotion, ABrightMovingSpotsVelocityIsLearnt) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0.0, 0.02);
  SpotMotion m;
  const double v = 120.0;  // px/s
  for (int i = 1; i <= 40; ++i) {
    const double t = i * kFrameNs * 1e-9;
    m.update(200.0 + v * t + noise(rng), 80.0 - 0.5 * v * t + noise(rng), 0.02, i * kFrameNs);
  }
  EXPECT_NEAR(m.vx(), v, 10.0);
  EXPECT_NEAR(m.vy(), -0.5 * v, 10.0);
  // Ten frames of a dark run later, the prediction is still on the spot.
  const double t = 50 * kFrameNs * 1e-9;
  EXPECT_NEAR(m.predict_x(50 * kFrameNs), 200.0 + v * t, 0.3);
  EXPECT_NEAR(m.predict_y(50 * kFrameNs), 80.0 - 0.5 * v * t, 0.3);
}

TEST(SpotMotion, AShakingImageIsFollowedWithoutAVelocity) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> shake(0.0, 0.4);
  SpotMotion m;
  double worst = 0;
  for (int i = 1; i <= 300; ++i) {
    const double x = 300.0 + shake(rng);
    m.update(x, 40.0, 0.03, i * kFrameNs, 0.3);
    worst = std::max(worst, std::abs(m.x() - x));
  }
  // The position stays with the shaken spot (a precise measurement), the velocity near zero.
  EXPECT_LT(worst, 0.1);
  EXPECT_LT(std::abs(m.vx()), 15.0);
}

TEST(SpotMotion, StartMoveAndRestart) {
  SpotMotion m;
  EXPECT_FALSE(m.started());
  EXPECT_DOUBLE_EQ(m.predict_x(kFrameNs), 0.0);
  m.update(10.0, 20.0, 0.5, kFrameNs);
  EXPECT_TRUE(m.started());
  EXPECT_DOUBLE_EQ(m.x(), 10.0);
  EXPECT_DOUBLE_EQ(m.position_sigma(), 0.5);
  m.move(1.5, -2.0);
  EXPECT_DOUBLE_EQ(m.x(), 11.5);
  EXPECT_DOUBLE_EQ(m.y(), 18.0);
  m.start(5.0, 6.0, 1.0, 2 * kFrameNs);
  EXPECT_DOUBLE_EQ(m.vx(), 0.0);
  EXPECT_EQ(m.t_ns(), 2 * kFrameNs);
  m.clear();
  EXPECT_FALSE(m.started());
}

// Put back somewhere else (a detector region, after a dark run): the position and its time as
// given, the learnt velocity kept or restarted.
TEST(SpotMotion, RestartAtKeepsTheVelocityWhenAsked) {
  SpotMotion m;
  const double v = 100.0;  // px/s
  for (int i = 1; i <= 40; ++i) m.update(200.0 + v * i * kFrameNs * 1e-9, 80.0, 0.02, i * kFrameNs);
  ASSERT_NEAR(m.vx(), v, 10.0);
  const double learnt = m.vx();
  SpotMotion kept = m, restarted = m;
  kept.restart_at(190.0, 81.0, 1.0, true);
  restarted.restart_at(190.0, 81.0, 1.0, false);
  for (const SpotMotion* s : {&kept, &restarted}) {
    EXPECT_DOUBLE_EQ(s->x(), 190.0);
    EXPECT_DOUBLE_EQ(s->y(), 81.0);
    EXPECT_DOUBLE_EQ(s->position_sigma(), 1.0);
    EXPECT_EQ(s->t_ns(), m.t_ns());
  }
  EXPECT_DOUBLE_EQ(kept.vx(), learnt);
  EXPECT_DOUBLE_EQ(restarted.vx(), 0.0);
  // Kept, the prediction goes on moving from where it was put.
  EXPECT_NEAR(kept.predict_x(m.t_ns() + 5 * kFrameNs), 190.0 + learnt * 5 * kFrameNs * 1e-9, 1e-9);
  EXPECT_DOUBLE_EQ(restarted.predict_x(m.t_ns() + 5 * kFrameNs), 190.0);
}

}  // namespace
}  // namespace lps::decode
