// Tests of the frame-rate decoder against a simulated unsynchronised camera: drift, drops,
// occlusion, flicker.
#include "codebook/frame_decoder.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace lps::codebook {
namespace {

struct Fixture {
  Codebook book;
  ChipDecoder chips{book, 1};
};
const Fixture& fx() {
  static const Fixture f;
  return f;
}

// A beacon whose chip 0 starts at t = 0 on its own clock (chip period chip_ns), filmed by a
// camera whose exposure of exposure_ns is centred on each timestamp. Returns the fraction of the
// exposure during which the LED was on: the light integrates, so edges give partial levels.
struct Beacon {
  Word code;
  int n;
  double chip_ns;
  bool on(long chip_index) const {
    const long i = ((chip_index % n) + n) % n;
    return (code >> i) & 1;
  }
  float level(double t_mid, double exposure_ns) const {
    const double a = t_mid - exposure_ns / 2;
    const double b = t_mid + exposure_ns / 2;
    double lit = 0;
    for (double c = std::floor(a / chip_ns); c * chip_ns < b; c += 1) {
      const double lo = std::max(a, c * chip_ns);
      const double hi = std::min(b, (c + 1) * chip_ns);
      if (hi > lo && on(static_cast<long>(c))) lit += hi - lo;
    }
    return static_cast<float>(lit / exposure_ns);
  }
};

constexpr double kChipNs = 2e9 / 300.0;  // 2 frames a chip at 300 fps
constexpr int kFramesPerChip = 2;

std::vector<FrameSample> film(const Beacon& beacon, double t_start, double frame_ns, int frames,
                              double exposure_ns, int dropped, std::mt19937_64& rng,
                              double noise = 0.0) {
  std::normal_distribution<float> gauss(0.0f, static_cast<float>(noise));
  std::vector<FrameSample> out;
  for (int i = 0; i < frames; ++i) {
    if (i == dropped) continue;
    const double t = t_start + i * frame_ns;
    float level = beacon.level(t, exposure_ns);
    if (noise > 0) level += gauss(rng);
    out.push_back({static_cast<std::int64_t>(std::llround(t)), level});
  }
  return out;
}

// The target: every ID, from every start phase, under +-100 ppm drift between beacon and
// camera and with one dropped frame per period, decodes to its own ID and the right chip phase.
TEST(FrameDecoder, EveryIdEveryPhaseWithDriftAndOneDroppedFrame) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  const int frames = n * kFramesPerChip;
  const int phases_per_chip = 4;
  std::mt19937_64 rng(7);
  long decoded = 0;
  for (std::uint32_t id = 0; id < f.book.size(); ++id) {
    for (const double drift : {+100e-6, -100e-6}) {
      // Beacon fast and camera slow, or the other way round: 200 ppm relative.
      const Beacon beacon{f.book.word(id), n, kChipNs * (1 - drift)};
      const double frame_ns = kChipNs / kFramesPerChip * (1 + drift);
      for (int ph = 0; ph < n * phases_per_chip; ++ph) {
        const double t_start = 1e9 + ph * kChipNs / phases_per_chip + 0.37 * frame_ns;
        const double exposure = (ph % 2 ? 1.0 : 0.3) * frame_ns;
        const int dropped = 1 + static_cast<int>((id * 7 + ph) % (frames - 1));
        const auto samples = film(beacon, t_start, frame_ns, frames, exposure, dropped, rng, 0.03);
        const auto hit = dec.decode(samples);
        ASSERT_TRUE(hit) << "id " << id << " phase " << ph << " drift " << drift;
        ASSERT_EQ(hit->chip.id, id) << "phase " << ph << " drift " << drift;
        // Code chip 0 starts at a whole number of beacon periods: the estimate is good to the
        // half gap between the samples either side of a boundary, at most half a frame + slack.
        const double period = beacon.chip_ns * n;
        double off = std::fmod(static_cast<double>(hit->chip0_t_ns), period);
        if (off > period / 2) off -= period;
        ASSERT_LT(std::abs(off), 0.6 * frame_ns) << "id " << id << " phase " << ph;
        ASSERT_LE(hit->phases_tried, kFramesPerChip);
        ++decoded;
      }
    }
  }
  EXPECT_EQ(decoded, 1024L * 2 * 35 * phases_per_chip);
}

TEST(FrameDecoder, HigherFrameRatesAndShortOcclusion) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  std::mt19937_64 rng(11);
  for (const int k : {2, 3, 4, 6}) {
    const FrameDecoder dec(f.chips, {kChipNs, k});
    for (std::uint32_t id = 0; id < f.book.size(); id += 37) {
      const Beacon beacon{f.book.word(id), n, kChipNs};
      const double frame_ns = kChipNs / k;
      auto samples = film(beacon, 5e8 + id * 1e5, frame_ns, n * k, frame_ns, 10, rng);
      // An occlusion of half a chip reads as off, darkening at most one chip slot below the
      // threshold: one chip error, corrected.
      for (int i = 20; i < 20 + k / 2; ++i) samples[i].level = 0;
      const auto hit = dec.decode(samples);
      ASSERT_TRUE(hit) << "k " << k << " id " << id;
      EXPECT_EQ(hit->chip.id, id);
      EXPECT_LE(hit->chip.distance, 1);
    }
  }
}

// Longer occlusions lose the window but must never produce a wrong ID.
TEST(FrameDecoder, LongOcclusionNeverGivesAWrongId) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  std::mt19937_64 rng(13);
  int lost = 0;
  for (std::uint32_t id = 0; id < f.book.size(); ++id) {
    const Beacon beacon{f.book.word(id), n, kChipNs};
    const double frame_ns = kChipNs / kFramesPerChip;
    auto samples = film(beacon, 3e8 + id * 3.3e5, frame_ns, n * 2, frame_ns, -1, rng);
    const int start = static_cast<int>(id % 60);
    for (int i = start; i < start + 8; ++i) samples[i].level = 0;  // 4 chips dark
    const auto hit = dec.decode(samples);
    if (!hit) {
      ++lost;
      continue;
    }
    ASSERT_EQ(hit->chip.id, id);
  }
  std::printf("4-chip occlusion: %d of 1024 windows lost, none wrong\n", lost);
}

TEST(FrameDecoder, RefusesShortWindowsAndFlatSignals) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  std::mt19937_64 rng(17);
  const Beacon beacon{f.book.word(3), n, kChipNs};
  const auto samples = film(beacon, 0, kChipNs / 2, n * 2, kChipNs / 2, -1, rng);
  EXPECT_FALSE(dec.decode(std::span(samples).first(50)));
  std::vector<FrameSample> flat = samples;
  for (auto& s : flat) s.level = 1;
  EXPECT_FALSE(dec.decode(flat));
  EXPECT_FALSE(dec.decode({}));
  EXPECT_THROW(FrameDecoder(f.chips, {kChipNs, 1}), std::invalid_argument);
}

// Windows of uniform random levels at the frame rate, each starting at a random phase: how many
// decode, and how many of those pass the tracker's acceptance (decode::TrackerConfig::
// min_confidence, 0.40).
struct FlickerDecodes {
  long hits = 0, confident = 0;
};
FlickerDecodes random_flicker(const FrameDecoder& dec, int n, long trials, unsigned seed,
                              std::int64_t exposure_ns) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  std::vector<FrameSample> window(n * kFramesPerChip);
  FlickerDecodes r;
  for (long t = 0; t < trials; ++t) {
    const double t0 = 1e9 + uniform(rng) * kChipNs;
    for (std::size_t i = 0; i < window.size(); ++i)
      window[i] = {
          static_cast<std::int64_t>(t0 + static_cast<double>(i) * kChipNs / kFramesPerChip),
          uniform(rng)};
    if (const auto m = dec.decode(window, 1, exposure_ns)) {
      ++r.hits;
      if (m->chip.confidence >= 0.40f) ++r.confident;
    }
  }
  return r;
}

// Random per-frame flicker: the decoder decodes one chip word per window, so the per-window
// false-decode rate is the per-word probability, below 1e-4.
TEST(FrameDecoder, RandomFlickerFalseDecodeRate) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  const unsigned seed = 99;
  const long trials = 600'000;
  const auto [hits, confident] = random_flicker(dec, n, trials, seed, 0);
  const double bound = false_decode_probability(f.book.params(), 1);
  const double measured = static_cast<double>(hits) / trials;
  std::printf(
      "frame-level random flicker: %ld/%ld windows decoded = %.3g (%ld at confidence >= 0.40), "
      "computed %.3g (seed %u)\n",
      hits, trials, measured, confident, bound, seed);
  EXPECT_LT(static_cast<double>(confident) / trials, 1e-4);
  const double expected = bound * trials;
  EXPECT_NEAR(static_cast<double>(hits), expected, 5 * std::sqrt(expected)) << "seed " << seed;
  EXPECT_LT(bound, 1e-4);
}

// Several periods folded onto one: a beacon whose on chips fade deeply at random (scintillation)
// decodes from two periods far more often than from one, and a window is cut at max_periods.
TEST(FrameDecoder, FoldingTwoPeriodsAveragesFadedChips) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  const double frame_ns = kChipNs / kFramesPerChip;
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  int one = 0, two = 0;
  const int trials = 400;
  for (int k = 0; k < trials; ++k) {
    const std::uint32_t id = static_cast<std::uint32_t>(k) % f.book.size();
    const Beacon beacon{f.book.word(id), n, kChipNs};
    std::vector<FrameSample> s = film(beacon, 1e9 + uniform(rng) * kChipNs, frame_ns,
                                      2 * n * kFramesPerChip, 100e3, -1, rng, 0.15);
    // One frame in six fades to a tenth of its level (an on frame reads nearly off).
    for (FrameSample& x : s) {
      if (uniform(rng) < 1.0f / 6.0f) x.level *= 0.1f;
    }
    const auto a = dec.decode(std::span<const FrameSample>(s.data(), s.size() / 2));
    const auto b = dec.decode(s, 2);
    if (a && a->chip.id == id && a->chip.distance <= 1) ++one;
    if (b && b->chip.id == id && b->chip.distance <= 1) ++two;
    // Never a different ID.
    if (b) {
      EXPECT_EQ(b->chip.id, id);
    }
  }
  std::printf("faded chips: one period %d/%d, two periods folded %d/%d\n", one, trials, two,
              trials);
  EXPECT_GT(two, one + trials / 10);
  EXPECT_GT(two, trials * 4 / 5);
}

// A tracker's levels are soft-limited (decode::BeaconTracker::soft_limit: tanh against the usual
// on level), so a half-lit frame reads nearly as on; with every chip boundary in the middle of an
// exposure (the worst phase: a beacon whose clock puts its edges there stays so for seconds) an
// off chip between two on chips then averages to the threshold. Given the exposure, the decoder
// leaves the straddling frames out and reads each chip from the frame wholly inside it.
TEST(FrameDecoder, TheExposureGivenAStraddlingFrameIsLeftOut) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  const double frame_ns = kChipNs / kFramesPerChip;
  const double exposure_ns = 800e3;  // the default scenario's, a quarter of the frame
  std::mt19937_64 rng(41);
  std::normal_distribution<float> gauss(0.0f, 0.08f);
  int plain = 0, gated = 0, wrong = 0;
  const int trials = 1024;
  for (int k = 0; k < trials; ++k) {
    const std::uint32_t id = static_cast<std::uint32_t>(k) % f.book.size();
    const Beacon beacon{f.book.word(id), n, kChipNs};
    // Boundaries at t = 0 mod the chip: frame 0 centred on one, every other frame straddling.
    auto s = film(beacon, 1e9, frame_ns, n * kFramesPerChip, exposure_ns, -1, rng);
    for (FrameSample& x : s) x.level = std::tanh(2.5f * x.level) + gauss(rng);
    const auto a = dec.decode(s);
    const auto b = dec.decode(s, 1, static_cast<std::int64_t>(exposure_ns));
    // The tracker's acceptance: confidence >= 0.40 (decode::TrackerConfig::min_confidence).
    if (a && a->chip.id == id && a->chip.confidence >= 0.40f) ++plain;
    if (b && b->chip.id == id && b->chip.confidence >= 0.40f) ++gated;
    if (b && b->chip.id != id) ++wrong;
  }
  std::printf("boundaries mid-exposure, soft-limited levels: %d / %d IDs plain, %d gated\n", plain,
              trials, gated);
  EXPECT_GT(gated, trials * 9 / 10);
  EXPECT_LT(plain, gated - trials / 5) << "the case is no test: the plain decoder reads it";
  EXPECT_EQ(wrong, 0);
}

// Given the exposure, the phase comes from the levels too: exact (to the noise) when a boundary
// lies inside an exposure, the middle of the gap between two exposures otherwise, which is as
// good as the plain decoder's estimate there; never worse.
TEST(FrameDecoder, TheExposureGivenChipZeroIsPlacedByTheStraddlingFrames) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  const double frame_ns = kChipNs / kFramesPerChip;
  const double exposure_ns = 800e3;
  const double period = kChipNs * n;
  std::mt19937_64 rng(5);
  auto error_ns = [&](std::int64_t chip0) {
    double off = std::fmod(static_cast<double>(chip0), period);
    return std::abs(off > period / 2 ? off - period : off);
  };
  for (int ph = 0; ph < 32; ++ph) {
    // The first sample's centre ph / 32 of a frame after a boundary.
    const double t_start = 1e9 + ph * frame_ns / 32;
    // A boundary a tenth of the exposure or more inside it (lit or dark for a tenth).
    const bool straddles = std::min(ph, 32 - ph) * frame_ns / 32 < 0.4 * exposure_ns;
    double worst_plain = 0, worst_gated = 0;
    for (std::uint32_t id = 0; id < 64; ++id) {
      const Beacon beacon{f.book.word(id), n, kChipNs};
      const auto s =
          film(beacon, t_start, frame_ns, n * kFramesPerChip, exposure_ns, -1, rng, 0.02);
      const auto a = dec.decode(s);
      const auto b = dec.decode(s, 1, static_cast<std::int64_t>(exposure_ns));
      ASSERT_TRUE(a && b) << "phase " << ph << " id " << id;
      ASSERT_EQ(b->chip.id, id);
      worst_plain = std::max(worst_plain, error_ns(a->chip0_t_ns));
      worst_gated = std::max(worst_gated, error_ns(b->chip0_t_ns));
    }
    if (straddles) {
      EXPECT_LT(worst_gated, 0.05 * exposure_ns) << "phase " << ph << "/32 of a frame";
    } else {
      EXPECT_LT(worst_gated, worst_plain + 0.02 * frame_ns) << "phase " << ph << "/32 of a frame";
    }
  }
}

// Leaving samples out and trying twice the phases still decodes one word a window: random flicker
// gives no more false IDs than the per-word figure.
TEST(FrameDecoder, TheExposureGivenRandomFlickerStaysAtThePerWordRate) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  const long trials = 300'000;
  const auto [hits, confident] = random_flicker(dec, n, trials, 17, 800'000);
  const double expected = false_decode_probability(f.book.params(), 1) * trials;
  std::printf(
      "random flicker, exposure given: %ld/%ld decoded (%ld at confidence >= 0.40), "
      "per-word figure %.1f\n",
      hits, trials, confident, expected);
  EXPECT_LT(static_cast<double>(confident) / trials, 1e-4);
  EXPECT_LT(static_cast<double>(hits), expected + 5 * std::sqrt(expected));
}

TEST(FrameDecoder, MaxPeriodsOutsideItsRangeDecodesNothing) {
  const auto& f = fx();
  const int n = f.book.length_chips();
  const FrameDecoder dec(f.chips, {kChipNs, kFramesPerChip});
  std::mt19937_64 rng(3);
  const Beacon beacon{f.book.word(5), n, kChipNs};
  const auto s =
      film(beacon, 1e9, kChipNs / kFramesPerChip, 2 * n * kFramesPerChip, 100e3, -1, rng);
  ASSERT_TRUE(dec.decode(s, 2));
  EXPECT_EQ(dec.decode(s, 2)->chip.id, 5u);
  EXPECT_FALSE(dec.decode(s, 0));
  EXPECT_FALSE(dec.decode(s, FrameDecoder::kMaxPeriods + 1));
}

}  // namespace
}  // namespace lps::codebook
