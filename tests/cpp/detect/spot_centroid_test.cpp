// Tests of lps::detect::fit_spot: noise-free accuracy, noisy RMSE against the Cramer-Rao bound, and
// the chi-square that tells one spot from a spot with a glint beside it; fit_spot_pair: a spot
// and a glint too close to leave out.
#include "detect/spot_centroid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "blink_scene.hpp"

namespace lps::detect {
namespace {

constexpr int kSize = 7;

// A spot of `signal` electrons at (x, y) in a 7x7 patch, in electrons (background subtracted).
std::vector<double> spot(double x, double y, double sigma, double signal) {
  std::vector<double> p(kSize * kSize);
  auto cdf = [sigma](double z) { return 0.5 * std::erfc(-z / (sigma * std::sqrt(2.0))); };
  for (int v = 0; v < kSize; ++v)
    for (int u = 0; u < kSize; ++u)
      p[static_cast<std::size_t>(v * kSize + u)] =
          signal * (cdf(u + 0.5 - x) - cdf(u - 0.5 - x)) * (cdf(v + 0.5 - y) - cdf(v - 0.5 - y));
  return p;
}

// A patch of electrons (background subtracted) seen by the sensor: the background added, shot
// and read noise (Gaussian approximations), gain g, the background's mean taken off again (DN).
std::vector<float> observe(const std::vector<double>& e, double background, double read, double g,
                           std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0, 1);
  std::vector<float> p(e.size());
  for (std::size_t i = 0; i < e.size(); ++i) {
    const double total = e[i] + background;
    p[i] = static_cast<float>(g *
                              (total + std::sqrt(total) * n01(rng) + read * n01(rng) - background));
  }
  return p;
}

TEST(SpotFit, NoiseFreeSubPixelPositions) {
  for (const double sigma : {0.48, 0.8, 1.5}) {
    double worst = 0;
    for (double dx = -0.5; dx <= 0.5; dx += 0.125)
      for (double dy = -0.5; dy <= 0.5; dy += 0.125) {
        const auto e = spot(3 + dx, 3 + dy, sigma, 5000);
        std::vector<float> p(e.begin(), e.end());
        SpotFitConfig cfg;
        cfg.psf_sigma_px = sigma;
        const auto f = fit_spot(p, kSize, 3, 3, 1.0, cfg);
        ASSERT_TRUE(f) << sigma << " " << dx << " " << dy;
        worst = std::max(worst, std::hypot(f->x - 3 - dx, f->y - 3 - dy));
      }
    EXPECT_LT(worst, 1e-3) << "sigma " << sigma;
  }
}

TEST(SpotFit, FittedWidthRecoversTheSigma) {
  const auto e = spot(3.2, 2.7, 1.1, 8000);
  std::vector<float> p(e.begin(), e.end());
  SpotFitConfig cfg;
  cfg.psf_sigma_px = 0.7;
  cfg.fit_sigma = true;
  const auto f = fit_spot(p, kSize, 3, 3, 1.0, cfg);
  ASSERT_TRUE(f);
  EXPECT_NEAR(f->sigma_psf_px, 1.1, 1e-3);
  EXPECT_NEAR(f->x, 3.2, 1e-3);
}

TEST(SpotFit, NoisyRmseNearTheCramerRaoBound) {
  const std::uint64_t seed = 21;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  struct Case {
    double signal_e, background_e;
  };
  for (const Case c : {Case{20000, 2000}, Case{3000, 2000}, Case{1500, 500}}) {
    const double read = 3.0, g = 0.1;
    double se = 0, crlb2 = 0;
    int fits = 0;
    const int trials = 2000;
    for (int t = 0; t < trials; ++t) {
      const double x = 3 + u(rng), y = 3 + u(rng);
      auto e = spot(x, y, 0.48, c.signal_e);
      std::vector<float> p(e.size());
      for (std::size_t i = 0; i < e.size(); ++i) {
        const double total = e[i] + c.background_e;
        const double noisy = total + std::sqrt(total) * n01(rng) + read * n01(rng);
        // Subtract a well-averaged background (as the tracker's off-state mean, 1/8 of the noise).
        const double bg = c.background_e + std::sqrt(c.background_e / 7.0) * n01(rng);
        p[i] = static_cast<float>(g * (noisy - bg));
      }
      SpotFitConfig cfg;
      cfg.dn_per_e = g;
      const double var = g * g * (c.background_e * (1 + 1 / 7.0) + read * read);
      const auto f = fit_spot(p, kSize, 3, 3, var, cfg);
      if (!f) continue;
      ++fits;
      se += (f->x - x) * (f->x - x) + (f->y - y) * (f->y - y);
      const double b = test::spot_crlb_px(c.signal_e, 0.48, c.background_e, read, x - 3, y - 3);
      crlb2 += 2 * b * b;
    }
    ASSERT_GE(fits, trials * 99 / 100) << "seed " << seed;
    const double rmse = std::sqrt(se / fits), crlb = std::sqrt(crlb2 / fits);
    EXPECT_LT(rmse, 1.3 * crlb) << "seed " << seed << " signal " << c.signal_e << " rmse " << rmse
                                << " crlb " << crlb;
    if (c.signal_e >= 20000) {
      EXPECT_LT(rmse, 0.05);
    }
    std::printf("signal %.0f e, background %.0f e: rmse %.4f px, CRLB %.4f px, ratio %.3f\n",
                c.signal_e, c.background_e, rmse, crlb, rmse / crlb);
  }
}

// chi2_per_dof: about 1 for one noisy spot; a glint of the spot's brightness 2 px from it (one
// frame's sparkle on the ground beside a beacon) is far beyond the tracker's limit of 4.
TEST(SpotFit, ChiSquareTellsOneSpotFromASpotWithAGlint) {
  const std::uint64_t seed = 23;
  std::mt19937_64 rng(seed);
  const double g = 0.1, background = 2000, read = 3;
  const double var = g * g * (background + read * read);
  SpotFitConfig cfg;
  cfg.dn_per_e = g;
  double sum_clean = 0, worst_clean = 0, least_glint = 1e9;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    for (const bool glint : {false, true}) {
      auto e = spot(3.1, 2.9, 0.48, 8000);
      if (glint) {
        const auto extra = spot(5.0, 3.6, 0.6, 8000);
        for (std::size_t i = 0; i < e.size(); ++i) e[i] += extra[i];
      }
      const std::vector<float> p = observe(e, background, read, g, rng);
      const auto f = fit_spot(p, kSize, 3, 3, var, cfg);
      if (!glint) {
        ASSERT_TRUE(f) << "seed " << seed;
        sum_clean += f->chi2_per_dof;
        worst_clean = std::max(worst_clean, f->chi2_per_dof);
      } else if (f) {
        least_glint = std::min(least_glint, f->chi2_per_dof);
      }
    }
  }
  std::printf("chi2/dof: one spot mean %.2f, largest %.2f; with a glint at least %.1f\n",
              sum_clean / trials, worst_clean, least_glint);
  EXPECT_NEAR(sum_clean / trials, 1.0, 0.15) << "seed " << seed;
  EXPECT_LT(worst_clean, 2.0) << "seed " << seed;
  EXPECT_GT(least_glint, 4.0) << "seed " << seed;
}

// A glint of twice the spot's brightness and its own width (0.6 px against the PSF's 0.48), 1.3
// to 2.3 px from the spot: too close to leave out of a one-spot fit (its light reaches the core),
// which it pulls by tenths of a pixel. The two-spot fit, started at the spot and at the glint's
// brightest pixel, finds the spot within its own sigmas, with a chi-square of one spot's noise;
// its position sigma is honest (the pull's RMS over its sigma near 1).
TEST(SpotFit, PairFitTellsTheSpotFromAGlintBesideIt) {
  const std::uint64_t seed = 29;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> angle(0, 2 * M_PI), dist(1.3, 2.3);
  const double g = 0.1, background = 2000, read = 3;
  const double var = g * g * (background + read * read);
  SpotFitConfig cfg;
  cfg.dn_per_e = g;
  const double sx = 3.2, sy = 2.9;
  int converged = 0;
  double single_worst = 0, pair_worst = 0, pull2 = 0, chi2_sum = 0;
  const int trials = 300;
  for (int t = 0; t < trials; ++t) {
    const double a = angle(rng), d = dist(rng);
    const double gx = sx + d * std::cos(a), gy = sy + d * std::sin(a);
    auto e = spot(sx, sy, 0.48, 6000);
    const auto extra = spot(gx, gy, 0.6, 12000);
    for (std::size_t i = 0; i < e.size(); ++i) e[i] += extra[i];
    const std::vector<float> p = observe(e, background, read, g, rng);
    const auto one = fit_spot(p, kSize, sx, sy, var, cfg);
    if (one) single_worst = std::max(single_worst, std::hypot(one->x - sx, one->y - sy));
    const int gu = static_cast<int>(std::lround(gx)), gv = static_cast<int>(std::lround(gy));
    const auto two = fit_spot_pair(p, kSize, sx + 0.1, sy - 0.1, gu, gv, var, cfg);
    if (!two) continue;
    ++converged;
    const double err = std::hypot(two->spot.x - sx, two->spot.y - sy);
    pair_worst = std::max(pair_worst, err);
    pull2 += std::pow((two->spot.x - sx) / two->spot.sigma_x_px, 2) +
             std::pow((two->spot.y - sy) / two->spot.sigma_y_px, 2);
    chi2_sum += two->spot.chi2_per_dof;
    EXPECT_NEAR(two->x2, gx, 0.2) << "seed " << seed << " trial " << t;
    EXPECT_NEAR(two->y2, gy, 0.2) << "seed " << seed << " trial " << t;
    EXPECT_NEAR(two->sigma2_psf_px, 0.6, 0.15) << "seed " << seed << " trial " << t;
  }
  const double pull_rms = std::sqrt(pull2 / (2.0 * converged));
  std::printf(
      "glint 1.3-2.3 px from the spot: one-spot fit off by up to %.2f px; pair fit converged in "
      "%d of %d, off by up to %.3f px, pull RMS %.2f, chi2/dof mean %.2f\n",
      single_worst, converged, trials, pair_worst, pull_rms, chi2_sum / converged);
  EXPECT_GE(converged, trials * 98 / 100) << "seed " << seed;
  EXPECT_GT(single_worst, 0.2) << "seed " << seed;  // the comparison: one spot cannot
  EXPECT_LT(pair_worst, 0.15) << "seed " << seed;
  EXPECT_GT(pull_rms, 0.7) << "seed " << seed;
  EXPECT_LT(pull_rms, 1.3) << "seed " << seed;
  EXPECT_LT(chi2_sum / converged, 1.5) << "seed " << seed;
}

// Two spots closer than a pixel are not told apart: no pair.
TEST(SpotFit, PairFitRefusesSpotsWithinAPixel) {
  auto e = spot(3.0, 3.0, 0.48, 6000);
  const auto extra = spot(3.5, 3.3, 0.48, 6000);
  std::vector<float> p(e.size());
  for (std::size_t i = 0; i < e.size(); ++i) p[i] = static_cast<float>(0.1 * (e[i] + extra[i]));
  SpotFitConfig cfg;
  cfg.dn_per_e = 0.1;
  EXPECT_FALSE(fit_spot_pair(p, kSize, 3.0, 3.0, 4, 4, 20.0, cfg));
}

}  // namespace
}  // namespace lps::detect
