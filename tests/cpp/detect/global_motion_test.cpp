// Tests of lps::detect::GlobalMotion (image shift between frames from gradient projections) and of
// the differencer's motion compensation: a shaking camera's moving horizon is not modulation.
#include "detect/global_motion.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <initializer_list>
#include <random>
#include <vector>

#include "blink_scene.hpp"
#include "codebook/cyclic_code.hpp"
#include "detect/frame_differencer.hpp"
#include "support/alloc_counter.hpp"

namespace lps::detect {
namespace {

const codebook::Codebook& book() {
  static const codebook::Codebook b;
  return b;
}

test::SceneConfig shaking_scene(std::uint64_t seed) { return test::shaken_horizon(seed, 1500); }

struct Errors {
  int frames = 0, valid_x = 0, valid_y = 0;
  double max_x = 0, max_y = 0, ss_x = 0, ss_y = 0;
};

Errors run(const test::SceneConfig& c, int frames, double glint_rate = 0) {
  test::SceneConfig cc = c;
  cc.glint_rate = glint_rate;
  test::BlinkScene scene(cc, book());
  GlobalMotion gm(c.width, c.height, c.bit_depth, MotionConfig{});
  Errors e;
  for (int i = 0; i < frames; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    const FrameMotion m = gm.update(scene.render(k));
    if (i == 0) {
      EXPECT_FALSE(m.estimated);
      continue;
    }
    EXPECT_TRUE(m.estimated);
    ++e.frames;
    const double tx = scene.shake_x(scene.t_mid(k)) - scene.shake_x(scene.t_mid(k - 1));
    const double ty = scene.shake_y(scene.t_mid(k)) - scene.shake_y(scene.t_mid(k - 1));
    if (m.x.valid) {
      ++e.valid_x;
      e.max_x = std::max(e.max_x, std::abs(m.x.shift_px - tx));
      e.ss_x += (m.x.shift_px - tx) * (m.x.shift_px - tx);
    }
    if (m.y.valid) {
      ++e.valid_y;
      e.max_y = std::max(e.max_y, std::abs(m.y.shift_px - ty));
      e.ss_y += (m.y.shift_px - ty) * (m.y.shift_px - ty);
    }
  }
  return e;
}

TEST(GlobalMotion, FollowsAShakingTexturedScene) {
  const Errors e = run(shaking_scene(3), 300);
  std::printf("shift error RMS x %.3f y %.3f px, largest %.3f %.3f px\n",
              std::sqrt(e.ss_x / e.valid_x), std::sqrt(e.ss_y / e.valid_y), e.max_x, e.max_y);
  EXPECT_EQ(e.valid_x, e.frames);
  EXPECT_EQ(e.valid_y, e.frames);
  // x sees the smooth texture: the parabola is exact for it. y is dominated by the horizon, a
  // sharp step whose cost is not a parabola: the sub-pixel part locks by up to ~0.3 px (the
  // differencer's neighbourhood test takes that up).
  EXPECT_LT(std::sqrt(e.ss_x / e.valid_x), 0.05) << "seed 3";
  EXPECT_LT(e.max_x, 0.15) << "seed 3";
  EXPECT_LT(std::sqrt(e.ss_y / e.valid_y), 0.15) << "seed 3";
  EXPECT_LT(e.max_y, 0.35) << "seed 3";
}

TEST(GlobalMotion, AFeaturelessAxisReportsNoShift) {
  // The horizon alone: vertical motion is seen, horizontal motion cannot be (and does not change
  // the image), so x is reported unobservable rather than guessed.
  test::SceneConfig c = shaking_scene(4);
  c.smooth_texture_e = 0;
  const Errors e = run(c, 300);
  EXPECT_GE(e.valid_y, e.frames - 3);
  EXPECT_LT(std::sqrt(e.ss_y / e.valid_y), 0.15) << "seed 4";
  EXPECT_LE(e.valid_x, 3) << "seed 4";
}

TEST(GlobalMotion, GlintsOnAStillFlatSceneAreNoMotion) {
  // Dozens of one-frame glints a frame: two of them lying s apart in consecutive frames is a dip
  // in one half's cost at s, which the other half does not share.
  test::SceneConfig c = shaking_scene(5);
  c.shake_x_px = c.shake_y_px = 0;
  c.horizon_y = -1;
  c.smooth_texture_e = 0;
  c.glint_e = 30000;
  test::SceneConfig cc = c;
  cc.glint_rate = 40;
  test::BlinkScene scene(cc, book());
  GlobalMotion gm(c.width, c.height, c.bit_depth, MotionConfig{});
  int moved = 0;
  for (std::uint64_t i = 0; i < 300; ++i) {
    const FrameMotion m = gm.update(scene.render(i));
    if ((m.x.valid && std::abs(m.x.shift_px) > 0.5) || (m.y.valid && std::abs(m.y.shift_px) > 0.5))
      ++moved;
  }
  EXPECT_LE(moved, 3) << "seed 5";
}

// The glints scenario's failure, staged: over a still, featureless field (x has only noise; in
// the scenario also the horizon, which the column profile does not see) bright one-frame glints
// are the largest things in the column profile, and pairs of them 3 px apart in consecutive
// frames, pairs in each half, made a minimum deep enough to pass for a 3 px shift with both
// halves agreeing (twice in 9 x 10^4 frames there, and every track moved 6 px). A change of
// motion must now also be found between the frame and the one before last, which has no glints
// there (without that check this test reads -3.03 +- 0.03 px, as the scenario read -3.02).
TEST(GlobalMotion, ChanceAlignmentsOfGlintsInBothHalvesAreNoMotion) {
  constexpr int kW = 1456, kH = 96;
  std::mt19937_64 rng(17);
  std::normal_distribution<double> noise(0.0, 6.0);
  auto frame = [&](std::vector<std::uint16_t>& px,
                   std::initializer_list<std::array<double, 2>> glints) {
    px.resize(static_cast<std::size_t>(kW) * kH);
    for (auto& v : px) v = static_cast<std::uint16_t>(std::lround(300 + noise(rng)));
    for (const auto& g : glints)
      for (int y = static_cast<int>(g[1]) - 2; y <= static_cast<int>(g[1]) + 2; ++y)
        for (int x = static_cast<int>(g[0]) - 2; x <= static_cast<int>(g[0]) + 2; ++x) {
          const double r2 = (x - g[0]) * (x - g[0]) + (y - g[1]) * (y - g[1]);
          auto& v = px[static_cast<std::size_t>(y) * kW + x];
          v = static_cast<std::uint16_t>(std::min(1023.0, v + 700 * std::exp(-r2 / 0.72)));
        }
  };
  std::vector<std::uint16_t> a, b, c, d;
  frame(a, {});
  frame(
      b,
      {{200.2, 30.4}, {400.6, 70.3}, {600.1, 44.8}, {900.3, 60.2}, {1100.7, 25.5}, {1300.4, 80.1}});
  // Each 3 px left of one of the last frame's, in other rows.
  frame(
      c,
      {{197.2, 50.4}, {397.6, 20.3}, {597.1, 64.8}, {897.3, 20.2}, {1097.7, 75.5}, {1297.4, 40.1}});
  frame(d, {});
  GlobalMotion gm(kW, kH, 10, MotionConfig{});
  std::int64_t t = 0;
  std::uint64_t seq = 0;
  auto view = [&](const std::vector<std::uint16_t>& px) {
    source::FrameView v;
    v.pixels = px;
    v.width = v.stride_px = kW;
    v.height = kH;
    v.window = {0, 0, kW, kH};
    v.timestamp_ns = t += 3'333'333;
    v.sequence = ++seq;
    return v;
  };
  for (int i = 0; i < 20; ++i) {  // a still camera (the check is for a camera that was still)
    frame(a, {});
    gm.update(view(a));
  }
  const FrameMotion mb = gm.update(view(b));
  EXPECT_FALSE(mb.x.valid && std::abs(mb.x.shift_px) >= 1.0);
  const FrameMotion mc = gm.update(view(c));
  EXPECT_FALSE(mc.x.valid && std::abs(mc.x.shift_px) >= 1.0)
      << "x " << mc.x.shift_px << " +- " << mc.x.sigma_px;
  const FrameMotion md = gm.update(view(d));
  EXPECT_FALSE(md.x.valid && std::abs(md.x.shift_px) >= 1.0);
}

// A jolt: the image moves ~4 px between two frames after a nearly still one, further from the
// last shift than the search_px (3) range reaches (its edge is 3 px away, so ~2.5 px is found);
// the best shift on that range's edge sends the search twice as far before giving up. Without it
// every track was left behind by the jolt (the vibration scenario over 20,000 frames: an identified
// beacon's track 9 px off its spot for 0.5 s).
TEST(GlobalMotion, FollowsAJoltBeyondItsSearchRange) {
  test::SceneConfig c = shaking_scene(7);
  c.shake_x_px = 0;
  c.shake_y_px = 4;
  test::BlinkScene scene(c, book());
  GlobalMotion gm(c.width, c.height, c.bit_depth, MotionConfig{});
  const std::uint64_t a = 0, b = 1;
  gm.update(scene.render(a));
  const FrameMotion still = gm.update(scene.render(b));
  ASSERT_TRUE(still.y.valid);
  const double centre = std::round(still.y.shift_px);  // where the next search is centred
  std::uint64_t j = b + 1;
  auto jump = [&](std::uint64_t k) {
    return scene.shake_y(scene.t_mid(k)) - scene.shake_y(scene.t_mid(b));
  };
  while (j < 200 && !(std::abs(jump(j) - centre) > 3.5 && std::abs(jump(j) - centre) < 4.5)) ++j;
  ASSERT_LT(j, 200u) << "no frame 3.5-4.5 px from frame " << b;
  const FrameMotion m = gm.update(scene.render(j));
  ASSERT_TRUE(m.y.valid) << "a " << jump(j) << " px jolt (the search centred on " << centre
                         << ") gave no estimate";
  EXPECT_NEAR(m.y.shift_px, jump(j), 0.35);
}

TEST(GlobalMotion, AWindowChangeGivesNoEstimate) {
  test::SceneConfig c = shaking_scene(6);
  test::BlinkScene scene(c, book());
  GlobalMotion gm(c.width, c.height, c.bit_depth, MotionConfig{});
  EXPECT_FALSE(gm.update(scene.render(0, {0, 0, 320, 96})).estimated);
  EXPECT_TRUE(gm.update(scene.render(1, {0, 0, 320, 96})).estimated);
  EXPECT_FALSE(gm.update(scene.render(2, {0, 16, 320, 64})).estimated);  // another size
  EXPECT_TRUE(gm.update(scene.render(3, {0, 16, 320, 64})).estimated);
}

TEST(GlobalMotion, RejectsABadConfiguration) {
  MotionConfig m;
  m.search_px = 1;
  EXPECT_THROW(GlobalMotion(64, 48, 10, m), std::invalid_argument);
  m.search_px = 40;  // more candidates than the cost table holds
  EXPECT_THROW(GlobalMotion(64, 48, 10, m), std::invalid_argument);
}

// The differencer on the shaking scene with two blinking beacons: with motion compensation the
// horizon and the texture make (almost) no regions and the beacons keep theirs; without it the
// moving horizon is modulation everywhere along it.
struct RegionCount {
  int near_beacons = 0, elsewhere = 0;
  long allocations = 0;  // in process() after the first frames
};

RegionCount count_regions(bool compensate) {
  const test::SceneConfig c = shaking_scene(8);
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 5, .x = 60.3, .y = 52.6, .signal_e = 6000});
  scene.spots.push_back({.id = 700, .x = 250.7, .y = 47.2, .signal_e = 6000});
  DifferencerConfig d;
  const auto n = test::scene_noise(c);
  d.noise = {n.dn_per_e, n.read_noise_dn, n.black_dn};
  d.motion.enabled = compensate;
  FrameDifferencer det(c.width, c.height, c.bit_depth, d);
  RegionCount r;
  for (std::uint64_t i = 0; i < 400; ++i) {
    const source::FrameView v = scene.render(i);
    const long a0 = test::allocation_count();
    const auto regions = det.process(v);
    if (i < 30) continue;
    r.allocations += test::allocation_count() - a0;
    const double ox = scene.shake_x(scene.t_mid(i)), oy = scene.shake_y(scene.t_mid(i));
    for (const Region& g : regions) {
      bool near = false;
      for (const test::Spot& s : scene.spots)
        near = near || std::hypot(g.x - (s.x + ox), g.y - (s.y + oy)) < 6;
      (near ? r.near_beacons : r.elsewhere)++;
    }
  }
  return r;
}

TEST(FrameDifferencerMotion, AShakingHorizonIsNotModulation) {
  const RegionCount on = count_regions(true), off = count_regions(false);
  std::printf("regions near the beacons / elsewhere: compensated %d / %d, not %d / %d\n",
              on.near_beacons, on.elsewhere, off.near_beacons, off.elsewhere);
  // 370 frames x 2 beacons; the neighbourhood test costs a beacon on this textured ground some
  // frames (600 of 740 seen), and leaves ~0.1 false regions a frame where without compensation
  // there are ~20.
  EXPECT_EQ(on.allocations, 0);  // the motion estimate and the neighbourhood test included
  EXPECT_GE(on.near_beacons, 500);
  EXPECT_LE(on.elsewhere, 80);
  EXPECT_GE(off.elsewhere, 3000);  // the comparison: the same scene without compensation
}

}  // namespace
}  // namespace lps::detect
