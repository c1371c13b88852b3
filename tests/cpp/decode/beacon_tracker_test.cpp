// Tests of lps::decode::BeaconTracker over the detector: IDs from every start phase, centroid vs
// the Cramer-Rao bound, clutter gives no ID, an ID change drops the track, no allocation.
#include "decode/beacon_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <vector>

#include "blink_scene.hpp"
#include "codebook/chip_decoder.hpp"
#include "detect/frame_differencer.hpp"
#include "support/alloc_counter.hpp"

namespace lps::decode {
namespace {

const codebook::Codebook& book() {
  static const codebook::Codebook b;
  return b;
}
const codebook::ChipDecoder& chips() {
  static const codebook::ChipDecoder d(book(), 1);
  return d;
}

// Detector + tracker configured for a scene.
struct Pipeline {
  explicit Pipeline(const test::SceneConfig& c) : Pipeline(c, tracker_config(c)) {}
  Pipeline(const test::SceneConfig& c, const TrackerConfig& t)
      : det(c.width, c.height, c.bit_depth, differencer_config(c)), tracker(chips(), t) {}

  static detect::DifferencerConfig differencer_config(const test::SceneConfig& c) {
    detect::DifferencerConfig d;
    const auto n = test::scene_noise(c);
    d.noise = {n.dn_per_e, n.read_noise_dn, n.black_dn};
    return d;
  }
  static TrackerConfig tracker_config(const test::SceneConfig& c) {
    TrackerConfig t;
    t.timing.chip_period_ns = 1e9 * c.frames_per_chip / c.fps;
    t.timing.frames_per_chip = c.frames_per_chip;
    const auto n = test::scene_noise(c);
    t.noise = {n.dn_per_e, n.read_noise_dn, n.black_dn};
    return t;
  }
  // As lpsd runs it: with the detector's history for young tracks (history = false: without).
  std::span<const Observation> step(const source::FrameView& v) {
    const auto regions = det.process(v);
    return tracker.update(v, regions, det.shift(), history ? &det.history() : nullptr);
  }

  detect::FrameDifferencer det;
  BeaconTracker tracker;
  bool history = true;
};

TEST(BeaconTracker, DecodesTheRightIdFromEveryStartPhase) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  int worst_frames = 0, total = 0, runs = 0;
  for (const std::uint32_t id : {0u, 1u, 517u, 1023u}) {
    for (int phase = 0; phase < 8; ++phase) {
      c.seed = 100 + id * 8 + static_cast<std::uint64_t>(phase);
      test::BlinkScene scene(c, book());
      scene.spots.push_back({.id = id,
                             .x = 30.3,
                             .y = 22.6,
                             .signal_e = 5000,
                             .clock_offset_s = 0.7 + phase * scene.chip_s() / 8});
      Pipeline p(c);
      int first = -1, wrong = 0;
      for (int i = 0; i < 150; ++i) {
        for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
          if (o.id != id) {
            ++wrong;
          } else if (first < 0) {
            first = i;
          }
        }
      }
      EXPECT_EQ(wrong, 0) << "id " << id << " phase " << phase << " seed " << c.seed;
      ASSERT_GE(first, 0) << "id " << id << " phase " << phase << " seed " << c.seed;
      worst_frames = std::max(worst_frames, first);
      total += first;
      ++runs;
    }
  }
  // One period is 70 frames (0.233 s); the target is 0.25 s = 75 frames median, 0.5 s worst.
  std::printf("frames to the first identified observation: mean %.1f, worst %d\n",
              static_cast<double>(total) / runs, worst_frames);
  EXPECT_LE(total / runs, 75);
  EXPECT_LE(worst_frames, 150);
}

// A track born inside a long lit stretch (runs of up to 4 chips on) has more on samples than off
// ones for a while: its off level must still come from the off frames, or its first background
// takes in the beacon's light and the first period does not decode. Every start chip of the
// code, a bright beacon: identified within a period and a few frames.
TEST(BeaconTracker, EveryStartChipDecodesWithinAPeriod) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.background_e = 2000;
  int worst = 0;
  const int n = book().length_chips();
  for (int chip = 0; chip < n; ++chip) {
    c.seed = 300 + static_cast<std::uint64_t>(chip);
    test::BlinkScene scene(c, book());
    scene.spots.push_back({.id = 5,
                           .x = 30.6,
                           .y = 22.4,
                           .signal_e = 8000,
                           .clock_offset_s = (chip + 0.3) * scene.chip_s() - 1.0});
    Pipeline p(c);
    int first = -1;
    for (int i = 0; i < 200 && first < 0; ++i) {
      for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
        EXPECT_EQ(o.id, 5u) << "start chip " << chip;
        if (first < 0) first = i;
      }
    }
    ASSERT_GE(first, 0) << "start chip " << chip;
    worst = std::max(worst, first);
  }
  std::printf("every start chip: worst %d frames to the first identified observation\n", worst);
  EXPECT_LE(worst, 80);  // a period is 70 frames
}

TEST(BeaconTracker, RollingShutterAndSlowMotionStillDecode) {
  test::SceneConfig c;
  c.width = 96;
  c.height = 96;
  c.line_time_ns = 15000;  // 1.4 ms across the frame
  c.seed = 7;
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 321, .x = 20.2, .y = 80.4, .vx = 6.0, .vy = -2.0, .signal_e = 6000});
  Pipeline p(c);
  int right = 0, wrong = 0;
  for (int i = 0; i < 600; ++i) {
    for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
      (o.id == 321 ? right : wrong)++;
    }
  }
  EXPECT_EQ(wrong, 0) << "seed 7";
  EXPECT_GT(right, 200) << "seed 7";
}

// A camera shaken by the vehicle (+-3 px x, +-4 px y at 12 Hz, up to a pixel a frame) over a
// horizon: the detector follows the image, the tracks move with it, both beacons decode and their
// observations stay on the spots. Without motion compensation the same scene decodes neither.
struct ShakeRun {
  int right = 0, wrong = 0, first = -1;
  double max_error_px = 0;
  long allocations = 0;
};

ShakeRun run_shaking(bool compensate) {
  const test::SceneConfig c = test::shaken_horizon(41, 600);
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 12, .x = 60.3, .y = 52.6, .signal_e = 8000});
  scene.spots.push_back(
      {.id = 900, .x = 250.7, .y = 49.2, .signal_e = 8000, .clock_offset_s = 0.1});
  detect::DifferencerConfig d = Pipeline::differencer_config(c);
  d.motion.enabled = compensate;
  detect::FrameDifferencer det(c.width, c.height, c.bit_depth, d);
  BeaconTracker tracker(chips(), Pipeline::tracker_config(c));
  ShakeRun r;
  for (int i = 0; i < 600; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    const source::FrameView v = scene.render(k);
    const long a0 = test::allocation_count();
    const auto regions = det.process(v);
    const auto obs = tracker.update(v, regions, det.shift());
    if (i > 100) r.allocations += test::allocation_count() - a0;
    const double ox = scene.shake_x(scene.t_mid(k)), oy = scene.shake_y(scene.t_mid(k));
    for (const Observation& o : obs) {
      const test::Spot* s =
          o.id == 12 ? &scene.spots[0] : (o.id == 900 ? &scene.spots[1] : nullptr);
      if (!s) {
        ++r.wrong;
        continue;
      }
      ++r.right;
      if (r.first < 0) r.first = i;
      r.max_error_px = std::max(r.max_error_px, std::hypot(o.x - (s->x + ox), o.y - (s->y + oy)));
    }
  }
  return r;
}

TEST(BeaconTracker, AShakingCameraStillDecodes) {
  const ShakeRun on = run_shaking(true), off = run_shaking(false);
  std::printf(
      "shaking: compensated %d observations (first at frame %d, largest error %.3f px), "
      "not compensated %d\n",
      on.right, on.first, on.max_error_px, off.right);
  EXPECT_EQ(on.wrong, 0) << "seed 41";
  EXPECT_GE(on.right, 300) << "seed 41";
  EXPECT_LE(on.first, 150) << "seed 41";
  EXPECT_LT(on.max_error_px, 0.5) << "seed 41";
  EXPECT_EQ(on.allocations, 0);
  EXPECT_LT(off.right, on.right / 4);  // the comparison: the shaking is what defeats it
}

// Shaking across an axis the image has no features on (the horizon fixes y, nothing fixes x:
// +-3 px at 12 Hz, up to 0.8 px a frame): while one beacon sits through a dark run of its code,
// the other's lit spot is all that shows the shake, and it alone moves the dark one's track, so
// the dark one is found where it is when it comes back on (without that: 93 % and 86 % of the
// lit frames). At +-4 px the tracks lose their spots either way.
TEST(BeaconTracker, OneLitBeaconCarriesTheOthersThroughAFeaturelessShake) {
  test::SceneConfig c = test::shaken_horizon(43, 0);
  c.shake_start_s = 1.5;  // identified first on a still camera (frame 150)
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 12, .x = 60.3, .y = 52.6, .signal_e = 8000});
  scene.spots.push_back(
      {.id = 900, .x = 250.7, .y = 49.2, .signal_e = 8000, .clock_offset_s = 0.1});
  Pipeline p(c);
  std::array<int, 2> lit{}, seen{}, first{-1, -1};
  int wrong = 0;
  for (int i = 0; i < 1500; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    const auto obs = p.step(scene.render(k));
    const double ox = scene.shake_x(scene.t_mid(k)), oy = scene.shake_y(scene.t_mid(k));
    for (std::size_t b = 0; b < 2; ++b) {
      const test::Spot& s = scene.spots[b];
      bool here = false;
      for (const Observation& o : obs)
        here = here || (o.id == s.id && std::hypot(o.x - (s.x + ox), o.y - (s.y + oy)) < 0.5);
      if (here && first[b] < 0) first[b] = i;
      if (first[0] >= 0 && first[1] >= 0 && scene.truth_on()[b] >= 0.999) {
        ++lit[b];
        seen[b] += here;
      }
    }
    for (const Observation& o : obs) wrong += o.id != 12 && o.id != 900;
  }
  std::printf("featureless shake: %d of %d and %d of %d lit frames observed\n", seen[0], lit[0],
              seen[1], lit[1]);
  EXPECT_EQ(wrong, 0) << "seed 43";
  ASSERT_GE(first[0], 0) << "seed 43";
  ASSERT_GE(first[1], 0) << "seed 43";
  for (std::size_t b = 0; b < 2; ++b) EXPECT_GE(seen[b], lit[b] * 98 / 100) << "seed 43, " << b;
}

// Scintillation (log-normal gain per frame, sigma of ln 0.58: index 0.4 at 200 m) fades a beacon to
// a fifth of its level and peaks it at four times: once identified, the decoded code says which
// frames are lit, and those are observed, fades and peaks alike.
TEST(BeaconTracker, ScintillationFadesAndPeaksOfALitChipAreObserved) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.background_e = 1500;
  c.seed = 51;
  test::BlinkScene scene(c, book());
  scene.spots.push_back(
      {.id = 333, .x = 30.4, .y = 22.3, .signal_e = 4000, .scintillation_sigma = 0.58});
  Pipeline p(c);
  int lit = 0, seen = 0, wrong = 0, acquired = -1, faded = 0, faded_seen = 0;
  for (int i = 0; i < 1500; ++i) {
    const auto obs = p.step(scene.render(static_cast<std::uint64_t>(i)));
    bool here = false;
    for (const Observation& o : obs) {
      if (o.id != 333) {
        ++wrong;
        continue;
      }
      here = here || std::hypot(o.x - 30.4, o.y - 22.3) < 1.0;
      if (acquired < 0) acquired = i;
    }
    if (acquired < 0 || scene.truth_on()[0] < 0.999) continue;
    ++lit;
    seen += here;
    if (scene.truth_gain()[0] < 0.35) {
      ++faded;
      faded_seen += here;
    }
  }
  std::printf("scintillating beacon: %d of %d lit frames observed, %d of %d fades below 0.35\n",
              seen, lit, faded_seen, faded);
  EXPECT_EQ(wrong, 0) << "seed 51";
  ASSERT_GE(acquired, 0) << "seed 51";
  EXPECT_GE(seen, lit * 98 / 100) << "seed 51";
  EXPECT_GE(faded_seen, faded * 8 / 10) << "seed 51";
}

// A spot crossing the image at a third of a pixel a frame (a tractor turning at 3 deg/s with a
// 6 mm lens) moves a few pixels through each dark run of its code: its patch is re-centred onto
// pixels with no background yet, which take the known pixels' mean, so the lit frames after a
// dark run are still fitted and the track keeps the spot.
TEST(BeaconTracker, ASpotMovingAThirdOfAPixelAFrameIsObservedInItsLitFrames) {
  test::SceneConfig c;
  c.width = 256;
  c.height = 64;
  c.line_time_ns = 15000;
  c.seed = 61;
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 77, .x = 30.2, .y = 31.6, .vx = 100.0, .signal_e = 5000});
  Pipeline p(c);
  int lit = 0, seen = 0, wrong = 0, acquired = -1;
  for (int i = 0; i < 600; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    const double x = 30.2 + 100.0 * (scene.t_mid(k) - 1.0);
    bool here = false;
    for (const Observation& o : p.step(scene.render(k))) {
      if (o.id != 77) {
        ++wrong;
        continue;
      }
      here = here || std::hypot(o.x - x, o.y - 31.6) < 1.0;
      if (acquired < 0) acquired = i;
    }
    if (acquired < 0 || scene.truth_on()[0] < 0.999) continue;
    ++lit;
    seen += here;
  }
  std::printf("moving spot: %d of %d lit frames observed, acquired at frame %d\n", seen, lit,
              acquired);
  EXPECT_EQ(wrong, 0) << "seed 61";
  ASSERT_GE(acquired, 0) << "seed 61";
  EXPECT_LE(acquired, 150) << "seed 61";
  EXPECT_GE(seen, lit * 97 / 100) << "seed 61";
}

TEST(BeaconTracker, CentroidRmseWithinTheBound) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.background_e = 2000;
  c.seed = 31;
  for (const double signal : {12000.0, 4000.0}) {  // 12,000 e: the peak pixel just below full well
    test::BlinkScene scene(c, book());
    const double tx = 31.37, ty = 22.81;
    scene.spots.push_back({.id = 99, .x = tx, .y = ty, .signal_e = signal});
    Pipeline p(c);
    double se = 0;
    int n = 0;
    for (int i = 0; i < 1200; ++i) {
      for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
        if (o.id != 99 || scene.truth_on()[0] < 0.999) continue;
        se += (o.x - tx) * (o.x - tx) + (o.y - ty) * (o.y - ty);
        ++n;
      }
    }
    ASSERT_GT(n, 300) << "seed 31";
    const double rmse = std::sqrt(se / n);
    const double crlb = std::sqrt(2.0) * test::spot_crlb_px(signal, 0.48, c.background_e,
                                                            c.read_noise_e, tx - 31, ty - 23);
    std::printf("signal %.0f e: %d observations, rmse %.4f px, CRLB %.4f px, ratio %.2f\n", signal,
                n, rmse, crlb, rmse / crlb);
    EXPECT_LT(rmse, 1.5 * crlb) << "seed 31 signal " << signal;
    if (signal > 10000) {
      EXPECT_LT(rmse, 0.05);
    }
  }
}

// Beacons 1.3-1.7 px from the view's edges (a band's end, the first and last rows): the 7 x 7
// patch stays inside the view with the spot off its centre, so they are identified and their
// lit frames fitted like any other (a patch centred on the spot would reach past the edge).
TEST(BeaconTracker, BeaconsBesideTheViewsEdgesAreObserved) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 71;
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 21, .x = 61.6, .y = 20.3, .signal_e = 6000});
  scene.spots.push_back({.id = 22, .x = 1.7, .y = 30.4, .signal_e = 6000, .clock_offset_s = 0.1});
  scene.spots.push_back({.id = 23, .x = 30.2, .y = 45.6, .signal_e = 6000, .clock_offset_s = 0.2});
  Pipeline p(c);
  std::array<int, 3> lit{}, seen{}, first{-1, -1, -1};
  std::array<double, 3> max_error{};
  int wrong = 0;
  for (int i = 0; i < 900; ++i) {
    const auto obs = p.step(scene.render(static_cast<std::uint64_t>(i)));
    for (std::size_t k = 0; k < 3; ++k) {
      const test::Spot& s = scene.spots[k];
      bool here = false;
      for (const Observation& o : obs) {
        if (o.id != s.id) continue;
        here = true;
        max_error[k] = std::max(max_error[k], std::hypot(o.x - s.x, o.y - s.y));
      }
      if (here && first[k] < 0) first[k] = i;
      if (first[k] >= 0 && scene.truth_on()[k] >= 0.999) {
        ++lit[k];
        seen[k] += here;
      }
    }
    for (const Observation& o : obs) wrong += o.id < 21 || o.id > 23;
  }
  EXPECT_EQ(wrong, 0) << "seed 71";
  for (std::size_t k = 0; k < 3; ++k) {
    std::printf(
        "beacon at (%.1f, %.1f): first observed at frame %d, then %d of %d lit frames, largest "
        "error %.3f px\n",
        scene.spots[k].x, scene.spots[k].y, first[k], seen[k], lit[k], max_error[k]);
    EXPECT_GE(first[k], 0) << "seed 71, beacon " << k;
    EXPECT_LE(first[k], 150) << "seed 71, beacon " << k;
    EXPECT_GE(seen[k], lit[k] * 98 / 100) << "seed 71, beacon " << k;
    EXPECT_LT(max_error[k], 0.2) << "seed 71, beacon " << k;
  }
}

// Every kind of clutter, each long enough for many decode attempts: no ID may come out.
void expect_no_id(test::SceneConfig c, const std::function<void(test::BlinkScene&)>& add,
                  const char* what, int frames, bool expect_tracks) {
  test::BlinkScene scene(c, book());
  add(scene);
  Pipeline p(c);
  int ids = 0, births = 0, decodes = 0;
  for (int i = 0; i < frames; ++i) {
    ids += static_cast<int>(p.step(scene.render(static_cast<std::uint64_t>(i))).size());
    births += p.tracker.stats().births;
    decodes += p.tracker.stats().decodes;
  }
  EXPECT_EQ(ids, 0) << what << " seed " << c.seed;
  if (expect_tracks) {
    EXPECT_GT(births, 0) << what << ": the clutter never reached the tracker";
  }
  std::printf("%s: %d frames, %d track births, %d decode attempts, %d IDs\n", what, frames, births,
              decodes, ids);
}

TEST(BeaconTracker, ClutterGivesNoId) {
  test::SceneConfig c;
  c.width = 96;
  c.height = 64;
  c.background_e = 5000;
  c.texture_e = 2000;
  c.seed = 41;
  expect_no_id(
      c,
      [](test::BlinkScene& s) {
        s.spots.push_back({.x = 20.4, .y = 30.2, .signal_e = 80000, .blinking = false});
      },
      "steady bright source", 1500, false);
  c.glint_rate = 2.0;
  c.seed = 42;
  expect_no_id(
      c, [](test::BlinkScene&) {}, "glints", 3000, true);
  c.glint_rate = 0;
  c.seed = 43;
  expect_no_id(
      c,
      [](test::BlinkScene& s) {
        s.flickers.push_back({.x = 50.3, .y = 20.7, .signal_e = 20000, .mains_hz = 50});
        s.flickers.push_back({.x = 70.6, .y = 40.2, .signal_e = 20000, .mains_hz = 60});
      },
      "100 Hz and 120 Hz flicker", 3000, true);
  c.seed = 44;
  expect_no_id(
      c,
      [](test::BlinkScene& s) {
        s.edges.push_back({.x = 40.0, .amplitude_px = 0.7, .hz = 13.0, .contrast_e = 4000});
      },
      "vibrating edge", 3000, true);
}

// A far beacon sits on the horizon, where the sky meets the ground: a faint spot (per-frame SNR
// about 5 in its aperture) on a strong edge. The photometry subtracts the track's own background
// (its off frames), so the edge does not pull the aperture off the spot, and the track lives on
// its own samples while the detector's regions come and go: one track, the right ID, and most of
// its on frames observed.
TEST(BeaconTracker, AFaintBeaconOnTheHorizonKeepsOneTrack) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 77;
  c.background_e = 1500;
  c.horizon_y = 24.0;
  c.sky_extra_e = 4000;
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 612, .x = 31.3, .y = 24.6, .signal_e = 1100});
  Pipeline p(c);
  int observations = 0, wrong = 0, first = -1;
  std::set<std::uint32_t> serials;
  const int frames = 900;
  for (int i = 0; i < frames; ++i) {
    for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
      if (o.id != 612 || std::hypot(o.x - 31.3, o.y - 24.6) > 1.0) {
        ++wrong;
        continue;
      }
      if (first < 0) first = i;
      ++observations;
      serials.insert(o.track);
    }
  }
  EXPECT_EQ(wrong, 0);
  ASSERT_GE(first, 0) << "never identified";
  EXPECT_LT(first, 150);  // within 0.5 s
  EXPECT_EQ(serials.size(), 1u);
  // About half the frames after acquisition are on frames; most give a centroid.
  EXPECT_GT(observations, (frames - first) * 2 / 5);
}

// Leaf glints sparkling round a beacon (two a frame in a 64 x 48 view: one within the track's
// gate every ~15 frames): a glint's region merged with the beacon's, or beside it while the beacon
// is in a run of off chips (up to 8 frames), must not take the track off its spot (an identified
// track counts only the frames its code puts inside an on chip as frames without the beacon),
// and a glint in the fit's patch beside the spot is left out of the fit, not the frame.
TEST(BeaconTracker, GlintsBesideABeaconDoNotTakeItsTrack) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 91;
  c.glint_rate = 2.0;
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 77, .x = 30.4, .y = 20.6, .signal_e = 6000});
  Pipeline p(c);
  int right = 0, off_spot = 0, first = -1, lit = 0;
  for (int i = 0; i < 1500; ++i) {
    bool here = false;
    for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
      if (o.id != 77 || std::hypot(o.x - 30.4, o.y - 20.6) > 0.5) {
        ++off_spot;
        continue;
      }
      if (first < 0) first = i;
      here = true;
    }
    if (first < 0 || scene.truth_on()[0] < 0.999) continue;
    ++lit;
    right += here;
  }
  std::printf(
      "glints round a beacon: first at frame %d, then %d of %d lit frames observed, %d off the "
      "spot\n",
      first, right, lit, off_spot);
  ASSERT_GE(first, 0) << "never identified";
  EXPECT_LE(off_spot, 2);
  // 0.991; 0.961 without the ring's glint pixels left out and the spot fitted together with a
  // glint too close to leave out (so also without the lit frames a glint on the aperture made
  // too bright to classify), 0.93 without masking a glint beside the spot out of its fit either,
  // 0.89 without the on-chip rule as well.
  EXPECT_GT(right, lit * 98 / 100);
}

// An identified beacon that shows nothing for 0.1 s (30 frames: a deep fade of a faint far
// beacon, a post passing in front) keeps its track and ID, and is observed again from its first
// lit frame (with max_missed_frames_identified at 14 the track dies: an ID costs 0.25 s or more
// to regain). Gone for 0.2 s it is back within 60 lit frames.
TEST(BeaconTracker, AnIdentifiedBeaconKeepsItsTrackThroughAShortDarkness) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 97;
  for (const double dark_s : {0.1, 0.2}) {
    test::BlinkScene scene(c, book());
    scene.spots.push_back({.id = 55,
                           .x = 30.4,
                           .y = 20.6,
                           .signal_e = 5000,
                           .hidden_from_s = 3.0,
                           .hidden_to_s = 3.0 + dark_s});
    Pipeline p(c);
    int lit_after = 0, seen_after = 0, first_after = -1;
    std::set<std::uint32_t> serials_before, serials_after;
    for (int i = 0; i < 1200; ++i) {
      const auto k = static_cast<std::uint64_t>(i);
      const auto obs = p.step(scene.render(k));
      const double t = scene.t_mid(k);
      bool here = false;
      for (const Observation& o : obs) {
        ASSERT_EQ(o.id, 55u) << "seed 97";
        here = true;
        (t < 3.0 ? serials_before : serials_after).insert(o.track);
      }
      if (t >= 3.0 + dark_s && scene.truth_on()[0] >= 0.999) {
        ++lit_after;
        seen_after += here;
        if (here && first_after < 0) first_after = lit_after;
      }
    }
    std::printf(
        "dark %.1f s: first observed on lit frame %d after it, %d of %d, tracks %zu -> %zu\n",
        dark_s, first_after, seen_after, lit_after, serials_before.size(), serials_after.size());
    ASSERT_EQ(serials_before.size(), 1u) << "seed 97";
    ASSERT_EQ(serials_after.size(), 1u) << "seed 97";
    EXPECT_EQ(*serials_after.begin(), *serials_before.begin()) << "the same track";
    if (dark_s < 0.15) {
      EXPECT_EQ(first_after, 1) << "seed 97";
      EXPECT_GE(seen_after, lit_after * 99 / 100) << "seed 97";
    } else {
      // Noise in the code's on frames kept the track, but its lit position wandered: a region
      // puts it back on the spot after 6 on frames without a fit (34 lit frames here).
      EXPECT_LE(first_after, 60) << "seed 97";
    }
  }
}

// One beacon, two identified tracks: the beacon's spot jumps 25 px away (the view jumped, the
// image motion estimate missed it), a second track is born there and identified, and then the
// spot drifts back onto the first track, which was coasting where the spot had been (kept alive
// here beyond the default 42 frames; in the glints scenario a false image shift moved a track off
// its spot and back). Come together, the two would both report the beacon, and lpsd would weigh
// its bearing twice in an epoch: one of them goes, and the beacon is still reported.
TEST(BeaconTracker, TwoTracksOfOneBeaconThatComeTogetherReportItOnce) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 31;
  test::BlinkScene scene(c, book());
  const double jump_s = 2.5, drift_s = 3.3, back_s = 4.3;  // camera time (frame 0 at 1 s)
  scene.spots.push_back({.id = 55,
                         .x = 20.4,
                         .y = 20.6,
                         .signal_e = 5000,
                         .hidden_from_s = jump_s,
                         .hidden_to_s = back_s});
  scene.spots.push_back({.id = 55,
                         .x = 45.4,
                         .y = 20.6,
                         .signal_e = 5000,
                         .shown_from_s = jump_s,
                         .shown_to_s = drift_s});
  // From (45.4, 20.6) at drift_s to (20.4, 20.6) at back_s.
  scene.spots.push_back({.id = 55,
                         .x = 45.4 + 25.0 * (drift_s - 1.0),
                         .y = 20.6,
                         .vx = -25.0,
                         .signal_e = 5000,
                         .shown_from_s = drift_s,
                         .shown_to_s = back_s});
  TrackerConfig tc = Pipeline::tracker_config(c);
  tc.max_missed_frames_identified = 1000;
  Pipeline p(c, tc);
  int twice = 0, lit_after = 0, seen_after = 0, dropped = 0;
  std::set<std::uint32_t> identified_before_drift;
  for (int i = 0; i < 1650; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    const auto obs = p.step(scene.render(k));
    const double t = scene.t_mid(k);
    dropped += p.tracker.stats().dropped_duplicate;
    int n55 = 0;
    for (const Observation& o : obs) {
      ASSERT_EQ(o.id, 55u) << "seed 31";
      ++n55;
    }
    twice += n55 > 1;
    if (t > drift_s && t < drift_s + 0.01)
      for (const TrackState& st : p.tracker.tracks())
        if (st.identified) identified_before_drift.insert(st.serial);
    if (t >= back_s + 0.2 && scene.truth_on()[0] >= 0.999) {
      ++lit_after;
      seen_after += n55 > 0;
    }
  }
  std::printf(
      "identified tracks before the drift %zu; dropped %d; frames reported twice %d; "
      "after, %d of %d lit frames reported\n",
      identified_before_drift.size(), dropped, twice, seen_after, lit_after);
  ASSERT_EQ(identified_before_drift.size(), 2u) << "the staging: two tracks of beacon 55";
  EXPECT_EQ(twice, 0);
  EXPECT_GE(dropped, 1);
  EXPECT_GE(seen_after, lit_after * 95 / 100);
}

// While an identified beacon is blocked, a light blinking its code in phase (its reflection in a
// puddle or a cab window) shows 2.4 px from where its track predicts it, inside the track's
// search. Its fits and aperture centroids lie beyond the track's innovation gate: they neither
// move the track nor are reported as the beacon. After 4 lit frames without a fit a detector
// region re-seeds the track (how a track follows a real jump), and the blocked beacon's region
// is gone, so the light is then taken: from one camera an in-phase reflection is the beacon, for
// the resection's residual test to reject. Measured: first reported on its 4th lit frame; on its
// 1st without the gates. (The gates' field case: glints, 3 x 10^5 frames, a false 3 px image
// shift moved a track 6 px off its beacon, and it reported two fits on a glint; gated, none.)
TEST(BeaconTracker, ALightBesideABlockedBeaconIsNotReportedAtOnce) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 97;
  test::BlinkScene scene(c, book());
  scene.spots.push_back(
      {.id = 55, .x = 30.4, .y = 20.6, .signal_e = 5000, .hidden_from_s = 3.0, .hidden_to_s = 3.3});
  scene.spots.push_back(
      {.id = 55, .x = 32.6, .y = 21.6, .signal_e = 5000, .shown_from_s = 3.0, .shown_to_s = 3.3});
  Pipeline p(c);
  int lit_frames = 0, first_reported = -1, gated = 0;
  for (int i = 0; i < 1000; ++i) {
    const auto k = static_cast<std::uint64_t>(i);
    const auto obs = p.step(scene.render(k));
    const double t = scene.t_mid(k);
    gated += p.tracker.stats().fits_gated;
    if (t < 3.0 || t >= 3.3) continue;
    if (scene.truth_on()[1] >= 0.999) ++lit_frames;
    for (const Observation& o : obs)
      if (std::hypot(o.x - 32.6, o.y - 21.6) < 1.0 && first_reported < 0)
        first_reported = lit_frames;
  }
  std::printf("the light first reported on its lit frame %d; %d fits gated\n", first_reported,
              gated);
  EXPECT_GT(gated, 0);
  EXPECT_TRUE(first_reported < 0 || first_reported >= 3) << "seed 97";
}

// A faint beacon's modulation takes the detector's running mean over its threshold tens of
// frames after the beacon came into view; decoded from the detector's history of those frames it
// is identified once it has been in view for a code period (70 frames), not once its track has
// lived one. Faint beacons (SNR ~7 in a 3x3 aperture, found in frames 7-22) from first light, 8
// seeds, the same frames with and without the history.
TEST(BeaconTracker, AFaintBeaconFoundLateIsIdentifiedAPeriodAfterItCameIntoView) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  std::vector<int> with, without;
  int gain = 0;
  for (int seed = 0; seed < 8; ++seed) {
    c.seed = 700 + static_cast<std::uint64_t>(seed);
    const std::uint32_t id = 40u + static_cast<std::uint32_t>(seed) * 97u;
    int first[2] = {-1, -1}, birth = -1;
    for (const bool history : {true, false}) {
      test::BlinkScene scene(c, book());
      scene.spots.push_back({.id = id,
                             .x = 30.3 + 0.1 * seed,
                             .y = 22.6,
                             .signal_e = 1000,
                             .clock_offset_s = 0.37 * seed});
      Pipeline p(c);
      p.history = history;
      for (int i = 0; i < 400 && first[history] < 0; ++i) {
        const auto obs = p.step(scene.render(static_cast<std::uint64_t>(i)));
        if (birth < 0 && !p.tracker.tracks().empty()) birth = i;
        for (const Observation& o : obs) {
          ASSERT_EQ(o.id, id) << "seed " << c.seed;
          first[history] = i;
        }
      }
      ASSERT_GE(first[history], 0) << "seed " << c.seed << (history ? "" : " without history");
    }
    std::printf("seed %llu: track born in frame %d, identified in frame %d (without history %d)\n",
                static_cast<unsigned long long>(c.seed), birth, first[1], first[0]);
    EXPECT_LE(first[1], first[0]) << "seed " << c.seed;
    with.push_back(first[1]);
    without.push_back(first[0]);
    gain += first[0] - first[1];
  }
  std::sort(with.begin(), with.end());
  std::sort(without.begin(), without.end());
  std::printf("median frame of the first ID: %d with the history, %d without\n", with[4],
              without[4]);
  // A period is 70 frames; the target is 0.25 s (75 frames) median.
  EXPECT_LE(with[4], 80);
  EXPECT_GE(gain, 4 * static_cast<int>(with.size()));
}

TEST(BeaconTracker, TrackThatChangesIdIsDropped) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.seed = 51;
  test::BlinkScene scene(c, book());
  const std::int64_t switch_ns = 1'000'000'000 + 400 * scene.frame_ns();
  scene.spots.push_back(
      {.id = 17, .x = 30.5, .y = 20.5, .signal_e = 8000, .switch_ns = switch_ns, .switch_id = 400});
  Pipeline p(c);
  int dropped = 0, old_late = 0, new_ids = 0, old_before = 0;
  for (int i = 0; i < 800; ++i) {
    for (const Observation& o : p.step(scene.render(static_cast<std::uint64_t>(i)))) {
      if (o.id == 17 && i < 400) ++old_before;
      if (o.id == 17 && i > 400 + 150) ++old_late;
      if (o.id == 400) ++new_ids;
    }
    dropped += p.tracker.stats().dropped_id_change;
  }
  EXPECT_GT(old_before, 100);
  EXPECT_GE(dropped, 1);
  EXPECT_EQ(old_late, 0);
  EXPECT_GT(new_ids, 50);
}

TEST(BeaconTracker, NoAllocationPerFrame) {
  test::SceneConfig c;
  c.width = 64;
  c.height = 48;
  c.glint_rate = 0.5;
  test::BlinkScene scene(c, book());
  scene.spots.push_back({.id = 3, .x = 30.5, .y = 20.5, .signal_e = 8000});
  scene.spots.push_back({.id = 700, .x = 12.2, .y = 33.5, .signal_e = 5000});
  Pipeline p(c);
  long allocations = 0;
  int observations = 0;
  for (std::uint64_t i = 0; i < 400; ++i) {
    const source::FrameView v =
        scene.render(i, i < 200 ? source::Window{} : source::Window{0, 8, 64, 32});
    const long before = test::allocation_count();
    observations += static_cast<int>(p.step(v).size());
    allocations += test::allocation_count() - before;
  }
  EXPECT_GT(observations, 100);
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace lps::decode
