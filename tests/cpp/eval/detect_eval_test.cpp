// The detection pipeline on the named daylight clutter scenarios, scored against the simulator's
// truth: regressions in the detector or the tracker show here as lost beacon-frames or IDs.
// Thresholds sit a little under what was measured (docs/detection.md) so that a real loss fails
// and the simulator's fixed seeds keep the run deterministic.
#include "eval/detect_eval.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

namespace lps::eval {
namespace {

DetectEvalResult run(const std::string& name) {
  DetectEvalConfig c;
  c.scenario_path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/" + name + ".yaml";
  return run_detect_eval(c);
}

double rate(std::int64_t n, std::int64_t d) {
  return d > 0 ? static_cast<double>(n) / static_cast<double>(d) : 0.0;
}

// correct_per_outlier: at least this many correct observations for each one 5 sigma off.
void expect_clean(const DetectEvalResult& r, std::int64_t correct_per_outlier = 1000) {
  EXPECT_EQ(r.wrong_ids, 0);
  EXPECT_EQ(r.ghost_ids, 0);
  EXPECT_EQ(r.mislocated, 0);
  // The reported sigmas are honest: an observation 5 of them off is rare.
  EXPECT_LE(r.outliers_5sigma * correct_per_outlier, r.correct);
  EXPECT_GT(r.beacons_scored, 0);
  EXPECT_EQ(r.beacons_within_half_s, r.beacons_scored);
  ASSERT_TRUE(r.centroid_rmse_px && r.centroid_crlb_px);
  EXPECT_LT(*r.centroid_rmse_px, 1.5 * *r.centroid_crlb_px);
}

// The ideal detector's SNR, against closed forms: a spot wide against its pixels on a flat
// background b keeps signal x sqrt(sum g^2 / b), sum g^2 -> 1 / (4 pi (sigma^2 + 1/12)) (the
// pixel's box widens the PSF); all of a spot in
// one pixel (sigma -> 0) is a single pixel's signal / sqrt(signal + b + read^2).
TEST(SpotDetectionSnr, MatchesItsClosedForms) {
  const double wide = spot_detection_snr(100, 3.0, 1e4, 0, 0, 0);
  EXPECT_NEAR(wide, 100 * std::sqrt(1 / (4 * M_PI * (9.0 + 1.0 / 12)) / 1e4), 2e-5);
  EXPECT_NEAR(spot_detection_snr(400, 0.01, 100, 3, 0, 0), 400 / std::sqrt(400 + 100 + 9.0), 1e-6);
  // The same light split over four pixels (the spot on their corner) reads a weaker filter.
  EXPECT_LT(spot_detection_snr(200, 0.48, 50, 3, 0.5, 0.5),
            spot_detection_snr(200, 0.48, 50, 3, 0, 0));
  EXPECT_DOUBLE_EQ(spot_detection_snr(0, 0.48, 50, 3, 0, 0), 0.0);
}

// The camera shakes by up to 9 px at 12 Hz: tracks follow the image motion, and where the motion
// estimate leaves a spot beyond its prediction, a lit beacon is searched for 2 px round it.
TEST(DetectEval, VibrationKeepsNearlyEveryBeaconFrame) {
  const DetectEvalResult r = run("vibration");
  expect_clean(r);
  EXPECT_GE(rate(r.detected, r.beacon_frames), 0.99);
}

// Leaf glints round the beacons: none may take a track off its spot, and one beside a spot is
// left out of its fit (0.991; 0.984 without).
TEST(DetectEval, GlintsKeepNearlyEveryBeaconFrame) {
  const DetectEvalResult r = run("glints");
  expect_clean(r);
  EXPECT_GE(rate(r.detected, r.beacon_frames), 0.985);
}

// The sky towards a low sun behind the beacons: the faintest beacon (S/B 0.31) fades below what
// the photons show in a few percent of its frames; of the frames they show, nearly all are kept.
TEST(DetectEval, LowSunKeepsTheFramesThePhotonsShow) {
  const DetectEvalResult r = run("low_sun_behind_beacons");
  expect_clean(r);
  EXPECT_GE(rate(r.visible_detected, r.visible_frames), 0.98);
  // Measured 0.993 (0.971 before PSF-weighted levels and a fit's floor of SNR 4 in lit frames).
  EXPECT_GE(rate(r.detected, r.beacon_frames), 0.985);
}

// The default pass (beacons at 65-370 m, the farthest at S/B 0.5-0.6 and scintillating): every
// beacon gives an identified position within 0.5 s, half of them within 0.25 s. The faint ones'
// modulation reaches the detector's threshold 15-60 frames after they came into view, so their
// first windows start with the detector's history (median 0.327 s without). (A track's velocity
// once restarted at its ID for the farthest beacon's sake, its first fit 0.14 s after its ID
// without; it carries over now, and over seeds 1-8 this pass keeps every figure: below,
// ASpotSweptAcrossTheImageKeepsItsTrackAfterItsId.)
TEST(DetectEval, TheDefaultPassIdentifiesEveryBeaconWithinHalfASecond) {
  const DetectEvalResult r = run("default");
  // Its far beacons' fits 5 sigma off: 2 in 8,542 over 3000 frames, 1 in these 703.
  expect_clean(r, 500);
  EXPECT_EQ(r.beacons_scored, 8);
  ASSERT_EQ(r.acquisition_s.size(), static_cast<std::size_t>(r.beacons_scored));
  EXPECT_LE(r.acquisition_s[r.acquisition_s.size() / 2 - 1], 0.25);  // sorted: the lower median
  EXPECT_GE(rate(r.visible_detected, r.visible_frames), 0.985);      // measured 1.000 (0.993)
  // Of all its beacon-frames, the fades too: measured 0.957 (0.927 with the 3x3 sum and the
  // fit's floor at SNR 5 in lit frames).
  EXPECT_GE(rate(r.detected, r.beacon_frames), 0.95);
  // A detector knowing each spot's position, at the tracker's fit floor, would see 0.968 of
  // them (seeds 1-8): the fades below it are beyond any detector with that false-alarm rate,
  // and one that detects more than the bound allows is scoring something else.
  const double ideal = r.ideal_frames / static_cast<double>(r.beacon_frames);
  EXPECT_LT(ideal, 0.99);
  EXPECT_GT(ideal, 0.93);
  EXPECT_LE(rate(r.detected, r.beacon_frames), ideal + 0.005);
}

// Other draws of the default pass (its beacons' clocks, scintillation, noise): at 800 us a chip
// boundary falls inside a quarter of the exposures. The decoder given the exposure reads each chip
// from the frames wholly inside it (51 of these 56 beacons within 0.5 s without: seed 7's beacon 2,
// its boundaries mid-exposure, at 0.73 s), and a frame the code lights for most of its exposure
// is an on frame (of the visible frames 0.983-0.993 without, the chip 0 it places now being
// precise enough to put a boundary just inside a fully lit exposure).
TEST(DetectEval, OtherDrawsOfTheDefaultPassIdentifyNearlyEveryBeacon) {
  DetectEvalConfig c;
  c.scenario_path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/default.yaml";
  int within = 0, scored = 0;
  for (std::uint64_t seed = 2; seed <= 8; ++seed) {
    SCOPED_TRACE(seed);
    c.seed = seed;
    const DetectEvalResult r = run_detect_eval(c);
    EXPECT_EQ(r.wrong_ids, 0);
    EXPECT_EQ(r.ghost_ids, 0);
    EXPECT_EQ(r.mislocated, 0);
    EXPECT_GE(r.beacons_within_half_s, r.beacons_scored - 1);
    EXPECT_GE(rate(r.visible_detected, r.visible_frames), 0.985);
    within += r.beacons_within_half_s;
    scored += r.beacons_scored;
  }
  EXPECT_EQ(scored, 56);
  EXPECT_GE(within, 54);  // measured 55 (54 before a young track's patch followed its spot)
}

// The far beacons of the default pass and the low sun are background-limited: an identified
// track's level weighted by the PSF (its corner pixels hold ~2 % of the light each but a full
// pixel's noise) has 1.7-1.8x the SNR of the 3x3 sum, and keeps frames a scintillation fade took
// below the sum's reach. Every draw keeps more of its beacon-frames, with no ID lost or wrong.
TEST(DetectEval, PsfWeightedLevelsKeepMoreOfTheFarBeaconsFrames) {
  for (const char* name : {"default", "low_sun_behind_beacons"}) {
    SCOPED_TRACE(name);
    DetectEvalConfig c;
    c.scenario_path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/" + name + ".yaml";
    std::int64_t frames = 0, weighted = 0, summed = 0;
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      SCOPED_TRACE(seed);
      c.seed = seed;
      c.psf_weighted_level = true;
      const DetectEvalResult w = run_detect_eval(c);
      c.psf_weighted_level = false;
      const DetectEvalResult s = run_detect_eval(c);
      EXPECT_EQ(w.wrong_ids, 0);
      EXPECT_EQ(w.ghost_ids, 0);
      EXPECT_EQ(w.mislocated, 0);
      EXPECT_GE(w.beacons_within_half_s, s.beacons_within_half_s);
      EXPECT_GT(rate(w.detected, w.beacon_frames), rate(s.detected, s.beacon_frames));
      frames += w.beacon_frames;
      weighted += w.detected;
      summed += s.detected * w.beacon_frames / std::max<std::int64_t>(s.beacon_frames, 1);
    }
    // Measured: default 0.9361 -> 0.9552, low sun 0.9757 -> 0.9867 (seeds 1-4).
    EXPECT_GE(rate(weighted - summed, frames), 0.005);
  }
}

// Things pass between the camera and six beacons of the default pass after their IDs
// (tests/scenarios/occlusion.yaml). While a beacon's light is blocked nothing of it may be
// reported: the tracker's coast (an identified track lives 42 frames without a fit) predicts
// its spot in frames its code lights, and the fit there has a floor of SNR 4 (over seeds 1-8,
// before the innovation gates: 0 observations of blocked beacons in 2,397 blocked beacon-frames;
// 3 at a floor of 3.5, 6 at 3). Back in view (a new episode), a beacon blocked for less than the
// coast still has its ID (beacon 2, 0.1 s: its first frame back, measured 0-0.02 s); one blocked
// longer is identified again (beacon 5, 0.3 s: measured 0.18-0.26 s).
TEST(DetectEval, AnOccludedBeaconIsNotReported) {
  DetectEvalConfig c;
  c.scenario_path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/occlusion.yaml";
  std::int64_t blocked = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    SCOPED_TRACE(seed);
    c.seed = seed;
    const DetectEvalResult r = run_detect_eval(c);
    EXPECT_EQ(r.occluded_observations, 0);
    EXPECT_EQ(r.wrong_ids, 0);
    EXPECT_EQ(r.ghost_ids, 0);
    EXPECT_EQ(r.mislocated, 0);
    blocked += r.occluded_frames;
    std::array<int, 2> episodes{};  // beacons 2 and 5: before the block, then after it
    for (const EpisodeResult& e : r.episodes) {
      if (e.id != 2 && e.id != 5) continue;
      SCOPED_TRACE(e.id);
      ASSERT_TRUE(e.acquisition_s);
      if (++episodes[e.id == 2 ? 0 : 1] == 2) {
        EXPECT_LE(*e.acquisition_s, e.id == 2 ? 0.05 : 0.4);
      }
    }
    EXPECT_EQ(episodes[0], 2);
    EXPECT_EQ(episodes[1], 2);
  }
  EXPECT_GE(blocked, 2300);  // 8 x ~300 (a beacon out of view is not blocked)
}

// The episode of beacon `id` in the scenario's draw `seed`.
EpisodeResult episode(const std::string& name, std::uint64_t seed, std::uint32_t id) {
  DetectEvalConfig c;
  c.scenario_path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/" + name + ".yaml";
  c.seed = seed;
  const DetectEvalResult r = run_detect_eval(c);
  EXPECT_EQ(r.wrong_ids, 0);
  EXPECT_EQ(r.ghost_ids, 0);
  for (const EpisodeResult& e : r.episodes)
    if (e.id == id) return e;
  ADD_FAILURE() << "no episode of beacon " << id;
  return {};
}

// Driving past at 2 m/s with a rolling shutter, draw 7: beacon 5 comes into view at the image's
// edge moving 100 px/s, is identified at 0.23 s and goes dark for 8 frames. Its track keeps the
// velocity it had before the ID. (0.04 of its 25 frames detected with the velocity restarted at
// the ID, the track left 3 px behind for good.)
TEST(DetectEval, ASpotSweptAcrossTheImageKeepsItsTrackAfterItsId) {
  const EpisodeResult e = episode("rolling_shutter_driving_2mps", 7, 5);
  ASSERT_TRUE(e.acquisition_s);
  EXPECT_LE(*e.acquisition_s, 0.5);
  ASSERT_GE(e.beacon_frames, 20);
  EXPECT_GE(rate(e.detected, e.beacon_frames), 0.95);  // measured 1.0
}

// Draw 5 of the same: beacon 1 (SNR 61) crosses the image at 100 px/s and is dark for 7 frames
// before its ID; its lit position, put back onto the detector region lagging behind the spot,
// keeps its velocity. (Identified at 0.56 s with the velocity restarted there, its aperture
// behind the spot; 0.233 s now.)
TEST(DetectEval, ASpotSweptAcrossTheImageIsIdentifiedWithinHalfASecond) {
  const EpisodeResult e = episode("rolling_shutter_driving_2mps", 5, 1);
  ASSERT_TRUE(e.acquisition_s);
  EXPECT_LE(*e.acquisition_s, 0.5);
}

// Glints, draw 8: an off frame filled the pixels a re-centred patch had just uncovered while a
// glint lay on them. The glint in the background reads as ring pixels far below the rest, which
// the aperture leaves out, and the next off frame replaces it. (0.786 of beacon 2's 262 frames
// detected without: no frame read as dark again, so the background never mended.)
TEST(DetectEval, AGlintTakenIntoTheBackgroundIsMended) {
  const EpisodeResult e = episode("glints", 8, 2);
  ASSERT_GE(e.beacon_frames, 200);
  EXPECT_GE(rate(e.detected, e.beacon_frames), 0.98);  // measured 1.0
}

// Glints, draw 5: for one frame a glint's region merged with beacon 5's (SNR 31) and took its
// young track 5 px off the spot. From the next frame the track takes, of the regions in its gate,
// the one nearest where it last saw its spot lit: the beacon's own. (Identified at 0.513 s when
// it took the one nearest its last region, the glint's, for 38 frames; 0.25 s now.)
TEST(DetectEval, AYoungTrackKeepsToItsSpotWhenAGlintsRegionMergesWithIt) {
  const EpisodeResult e = episode("glints", 5, 5);
  ASSERT_TRUE(e.acquisition_s);
  EXPECT_LE(*e.acquisition_s, 0.3);
}

// The default pass's farthest beacon (11, ~370 m, S/B 0.6 on the horizon's edge, SNR ~9) drifts
// 3.4 px/s across the image. Its young track's patch follows its lit position, so the aperture
// keeps a known background under it. (Draw 3: never identified in the run's 1 s when the patch
// moved only with the detector's coarse regions; the aperture left its cover, its centroids slid
// along the edge and the track lost the spot. Draw 8: 0.62 s.)
TEST(DetectEval, TheFarthestBeaconsYoungTrackKeepsItsBackgroundUnderIt) {
  const EpisodeResult late = episode("default", 3, 11);
  ASSERT_TRUE(late.acquisition_s);
  EXPECT_LE(*late.acquisition_s, 0.6);  // measured 0.51
  const EpisodeResult e = episode("default", 8, 11);
  ASSERT_TRUE(e.acquisition_s);
  EXPECT_LE(*e.acquisition_s, 0.5);
}

// Noon at 25-200 m with the bandpass filter and 25-100 m without (50 us exposure): every
// beacon-frame, and the ID within a code period and a few frames (0.25 s; a period is 0.233 s).
// A young track's off level comes from its off frames even when it is born in a long lit run.
TEST(DetectEval, NoonBeaconsAreIdentifiedWithinAPeriod) {
  for (const char* name :
       {"noon_filter_25m", "noon_filter_50m", "noon_filter_100m", "noon_filter_200m",
        "noon_nofilter_25m", "noon_nofilter_50m", "noon_nofilter_100m"}) {
    SCOPED_TRACE(name);
    const DetectEvalResult r = run(name);
    expect_clean(r);
    EXPECT_EQ(r.detected, r.beacon_frames);
    ASSERT_FALSE(r.acquisition_s.empty());
    EXPECT_LE(r.acquisition_s.back(), 0.25);
  }
}

// `lps-eval detect --seed / --seeds / --exposure-us`: another draw of the same scene, and the
// same scene exposed longer (more photons against the same per-pixel S/B, a tighter bound).
TEST(DetectEval, TheSeedAndExposureOverridesDrawAnotherSceneAndCollectMorePhotons) {
  DetectEvalConfig c;
  c.scenario_path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/noon_filter_200m.yaml";
  const DetectEvalResult base = run_detect_eval(c);
  c.seed = 7;
  const DetectEvalResult other = run_detect_eval(c);
  EXPECT_NE(base.seed, 7u);
  EXPECT_EQ(other.seed, 7u);
  ASSERT_TRUE(base.centroid_rmse_px && other.centroid_rmse_px);
  EXPECT_NE(*base.centroid_rmse_px, *other.centroid_rmse_px);  // other noise, other errors
  expect_clean(other);

  c.seed.reset();
  c.exposure_us = 2 * base.exposure_us;
  const DetectEvalResult longer = run_detect_eval(c);
  EXPECT_EQ(longer.exposure_us, 2 * base.exposure_us);
  ASSERT_TRUE(base.centroid_crlb_px && longer.centroid_crlb_px);
  // Twice the photons of spot and background: the bound falls by ~1/sqrt(2).
  EXPECT_LT(*longer.centroid_crlb_px, 0.8 * *base.centroid_crlb_px);
  EXPECT_GT(*longer.centroid_crlb_px, 0.6 * *base.centroid_crlb_px);
  expect_clean(longer);

  c.exposure_us = 4000;  // longer than the 3.33 ms frame
  try {
    run_detect_eval(c);
    ADD_FAILURE() << "a 4 ms exposure at 300 fps was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("exposure"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lps::eval
