// lpsd configuration: the shipped default loads; bad keys and values are refused by name.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "lpsd/config.hpp"

namespace {

using lps::lpsd::ConfigError;

std::string default_text() {
  std::ifstream in(std::string(LPS_SOURCE_DIR) + "/firmware/config/default.yaml");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string error_of(const std::string& text) {
  try {
    lps::lpsd::parse_config(text, "lpsd.yaml", std::string(LPS_SOURCE_DIR) + "/firmware/config");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(LpsdConfig, TheShippedDefaultLoads) {
  const auto c =
      lps::lpsd::load_config(std::string(LPS_SOURCE_DIR) + "/firmware/config/default.yaml");
  EXPECT_EQ(c.source.kind, lps::lpsd::SourceKind::kSynthetic);
  EXPECT_NE(c.source.scenario.find("tests/scenarios/default.yaml"), std::string::npos);
  EXPECT_NE(c.map_file.find("firmware/config/default_map.yaml"), std::string::npos);
  ASSERT_EQ(c.rig.cameras.size(), 2u);  // front and rear (hardware/vehicle fore_aft)
  EXPECT_EQ(c.source.cameras, (std::vector<std::string>{"front", "rear"}));
  EXPECT_DOUBLE_EQ(c.rate_hz, 10.0);
  EXPECT_EQ(c.output.talker, "GN");
  EXPECT_TRUE(c.output.rmc && c.output.vtg && c.output.hdt && c.output.gga && c.output.plps);
  EXPECT_FALSE(c.output.paogi);
  EXPECT_DOUBLE_EQ(c.fused_sigma_scale, 1.5);
  EXPECT_DOUBLE_EQ(c.min_bearing_sigma_deg, 0.0002);
}

TEST(LpsdConfig, RefusesUnknownKeysAndBadValuesByName) {
  const std::string d = default_text();
  const std::pair<std::string, std::string> bad[] = {
      {d + "colour: red\n", "key 'colour': unknown key"},
      {replace(d, "  rate_hz: 10", "  rate_hz: 3"), "whole number of centiseconds"},
      {replace(d, "  rate_hz: 10", "  rate_hz: 0"), "output.rate_hz"},
      {replace(d, "  talker: GN", "  talker: gn"), "two uppercase letters"},
      {replace(replace(d, "  profile: gpsd", "  profile: agopengps"), "  rate_hz: 10",
               "  rate_hz: 25"),
       "at most 20 Hz"},
      {replace(d, "sentences: [RMC, VTG, HDT, GGA, GST, ZDA, PLPS]", "sentences: [RMC, RMC]"),
       "appears twice"},
      {replace(d, "sentences: [RMC, VTG, HDT, GGA, GST, ZDA, PLPS]", "sentences: [XYZ]"),
       "unknown value 'XYZ'"},
      {replace(d, "  baud: 115200", "  baud: 12345"), "serial.baud"},
      {replace(d, "  kind: synthetic", "  kind: webcam"), "source.kind"},
      {replace(d, "  scenario: ../../tests/scenarios/default.yaml\n", ""),
       "source.scenario': required"},
      {replace(d, "  kind: synthetic", "  kind: replay"), "source.replay': required"},
      {replace(d, "  max_coast_s: 0.5", "  max_coast_s: -1"), "filter.max_coast_s"},
      // The quiet model must be quieter than the manoeuvring one.
      {replace(d, "  quiet_accel_psd_horizontal: 0.002", "  quiet_accel_psd_horizontal: 0.05"),
       "quiet_accel_psd_horizontal"},
      {replace(d, "  max_coast_s: 0.5", "  max_coast_s: 0.5\n  manoeuvre_mean_duration_s: 0"),
       "filter.manoeuvre_mean_duration_s"},
      {replace(d, "  half_space: none", "  half_space: sideways"), "resection.half_space"},
      {replace(d, "  fused_sigma_scale: 1.5", "  fused_sigma_scale: 0.5"),
       "resection.fused_sigma_scale"},
      {replace(d, "map:\n  file: default_map.yaml\n", ""), "key 'map': required"},
      {replace(d, "fx: 811.6,", "fx: -1,"), "fx"},
      {replace(d, "      pixel_sigma_px: 0.1\n", "      pixel_sigma_px: 0.1\n      lens: wide\n"),
       "lens"},
  };
  for (const auto& [text, want] : bad) {
    const std::string e = error_of(text);
    EXPECT_NE(e.find(want), std::string::npos) << "want '" << want << "', got: " << e;
  }
  EXPECT_EQ(error_of(d), "");
}

// The documented realtime section (docs/lpsd.md) is read, not refused as an unknown key.
TEST(LpsdConfig, TheRealtimeSectionIsRead) {
  const std::string d = default_text();
  const auto c =
      lps::lpsd::parse_config(d + "realtime:\n  enabled: false\n  priority: 42\n", "lpsd.yaml",
                              std::string(LPS_SOURCE_DIR) + "/firmware/config");
  EXPECT_FALSE(c.realtime);
  EXPECT_EQ(c.rt_priority, 42);
  EXPECT_NE(error_of(d + "realtime:\n  priority: 100\n").find("realtime.priority"),
            std::string::npos);
  EXPECT_NE(error_of(d + "realtime:\n  mlock: true\n").find("realtime.mlock"), std::string::npos);
}

// Image motion compensation is on unless the detection section turns it off, by that name.
TEST(LpsdConfig, ImageMotionCompensationIsOnByDefaultAndCanBeTurnedOff) {
  const std::string d = default_text();
  const std::string dir = std::string(LPS_SOURCE_DIR) + "/firmware/config";
  EXPECT_TRUE(lps::lpsd::parse_config(d, "lpsd.yaml", dir).detection.image_motion_compensation);
  const std::string off = d + "detection:\n  image_motion_compensation: false\n";
  EXPECT_FALSE(lps::lpsd::parse_config(off, "lpsd.yaml", dir).detection.image_motion_compensation);
  EXPECT_NE(error_of(d + "detection:\n  image_motion_compensation: maybe\n")
                .find("detection.image_motion_compensation"),
            std::string::npos);
}

TEST(LpsdConfig, ARealCameraNeedsItsNoiseModelAndBeaconTiming) {
  std::string d = replace(default_text(), "  kind: synthetic", "  kind: libcamera");
  EXPECT_NE(error_of(d).find("dn_per_e, read_noise_e and black_level_dn are required"),
            std::string::npos);
  d += "detection: {dn_per_e: 0.1, read_noise_e: 3, black_level_dn: 60}\n";
  EXPECT_NE(error_of(d).find("camera_fps and frames_per_chip are required"), std::string::npos);
  d += "beacons: {camera_fps: 300, frames_per_chip: 2}\n";
  EXPECT_EQ(error_of(d), "");
}

}  // namespace
