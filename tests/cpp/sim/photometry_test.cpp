// The simulator's photometry against the link budget (tests/vectors/link_budget_sbr.json) on the
// noon_{filter,nofilter}_*m scenarios, in truth and in rendered pixels.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sim/photometry.hpp"
#include "sim_test_util.hpp"

namespace lps::sim {
namespace {

nlohmann::json vectors() {
  std::ifstream in(std::string(LPS_SOURCE_DIR) + "/tests/vectors/link_budget_sbr.json");
  EXPECT_TRUE(in.good());
  return nlohmann::json::parse(in);
}

TEST(Photometry, PeakSbrMatchesTheLinkBudget) {
  const auto v = vectors();
  const int ranges[] = {25, 50, 100, 200};
  for (const char* kind : {"filter", "nofilter"}) {
    const auto& ref = v[std::string(kind) == "filter" ? "with_filter" : "without_filter"];
    for (int i = 0; i < 4; ++i) {
      const std::string name = std::string("noon_") + kind + "_" + std::to_string(ranges[i]) + "m";
      SCOPED_TRACE(name);
      const Scenario scenario = load_scenario(test::scenario_path(name));
      // Electrons scale with the exposure (the unfiltered scenarios expose 50 us, not the link
      // budget's 200 us, so the noon background does not saturate); S/B does not.
      const double scale = scenario.sensor.exposure_us * 1e-6 / v["exposure_s"].get<double>();
      SyntheticCamera cam(scenario);
      cam.start();
      test::next_frame(cam);
      const BeaconTruth& b = cam.truth().beacons.at(0);
      ASSERT_TRUE(b.in_view);
      EXPECT_NEAR(b.pixel.x(), 728.0, 1e-3);
      EXPECT_NEAR(b.pixel.y(), 544.0, 1e-3);
      const double sbr_e = ref["signal_to_background_e"][i].get<double>();
      const double sbr_w = ref["signal_to_background_w"][i].get<double>();
      // The link budget assumes half the spot in the peak pixel; a centred sigma 0.48 px
      // Gaussian puts 0.492 there. In electrons we agree to a few per cent; the script's quoted
      // S/B is a ratio of watts, which without the filter is ~18 % above the electron ratio.
      EXPECT_NEAR(b.peak_sbr / sbr_e, 1.0, 0.05) << "electron S/B " << sbr_e;
      EXPECT_NEAR(b.peak_sbr / sbr_w, 1.0, 0.20) << "power S/B " << sbr_w;
      EXPECT_NEAR(b.background_e / (scale * ref["background_e"].get<double>()), 1.0, 0.05);
      EXPECT_NEAR(b.signal_e * 0.5 / (scale * ref["signal_e_peak_pixel"][i].get<double>()), 1.0,
                  0.05);
    }
  }
}

// The pixels say what the truth says: the lit peak pixel's mean excess over the background.
TEST(Photometry, RenderedPeakPixelMatchesTruth) {
  for (const char* name : {"noon_filter_100m", "noon_filter_200m"}) {
    SCOPED_TRACE(name);
    Scenario s = load_scenario(test::scenario_path(name));
    s.sensor.drop_probability = 0;
    SyntheticCamera cam(s);
    cam.start();
    const double g = s.sensor.dn_per_e();
    double excess = 0, expected = 0;
    int lit = 0;
    for (int k = 0; k < 200; ++k) {
      const auto f = test::next_frame(cam);
      const BeaconTruth& b = cam.truth().beacons[0];
      if (b.on_fraction < 1) continue;
      const int x = 728 - f.window.x, y = 544 - f.window.y;
      double ring = 0;  // background from a ring 6 px out
      int n = 0;
      for (int dy = -6; dy <= 6; ++dy)
        for (int dx = -6; dx <= 6; ++dx)
          if (std::max(std::abs(dx), std::abs(dy)) == 6) {
            ring += f.at(x + dx, y + dy);
            ++n;
          }
      excess += (f.at(x, y) - ring / n) / g;
      expected += b.peak_sbr * b.background_e;
      ++lit;
    }
    ASSERT_GT(lit, 50);
    EXPECT_NEAR(excess / expected, 1.0, 0.05) << lit << " lit frames";
  }
}

TEST(Photometry, BackgroundScalesWithSolidAngleAndExposure) {
  Scenario a = parse_scenario(test::minimal_yaml("  exposure_us: 100\n"), "a.yaml");
  Scenario b = parse_scenario(test::minimal_yaml("  exposure_us: 400\n"), "b.yaml");
  const Photometry pa(a), pb(b);
  EXPECT_DOUBLE_EQ(pa.ground_e_per_s_sr(), pb.ground_e_per_s_sr());
  // The filter passes the LED's central 10 nm of 20 nm FWHM at 0.9: link_budget.py's 0.43.
  EXPECT_NEAR(pa.in_band_share(a.beacons.led), 0.43, 0.01);
}

}  // namespace
}  // namespace lps::sim
