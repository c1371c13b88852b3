// Beacon map loading: docs/beacon_map.md's rules, each refusal naming what is wrong.
#include <gtest/gtest.h>

#include <string>

#include "map/beacon_map.hpp"

namespace {

using lps::map::MapError;
using lps::map::parse_beacon_map;

const char* const kMap = R"(version: 1
origin: {lat_deg: 52.0, lon_deg: 5.0, h_m: 45.0}
beacons:
  - {id: 7, name: "B", enu_m: [100.0, 0.0, 2.0], sigma_m: 0.01}
  - {id: 3, name: "A", enu_m: [0.0, 0.0, 2.0], sigma_m: [0.005, 0.004, 0.003]}
)";

std::string error_of(const std::string& text) {
  try {
    parse_beacon_map(text, "map.yaml");
  } catch (const MapError& e) {
    return e.what();
  }
  return "";
}

TEST(BeaconMap, ParsesSortsAndFindsById) {
  const auto m = parse_beacon_map(kMap, "map.yaml");
  ASSERT_EQ(m.beacons().size(), 2u);
  EXPECT_EQ(m.beacons()[0].id, 3u);  // sorted by ID
  EXPECT_EQ(m.index_of(7), 1);
  EXPECT_EQ(m.index_of(5), -1);
  ASSERT_NE(m.find(7), nullptr);
  EXPECT_DOUBLE_EQ(m.find(7)->position_m.x(), 100.0);
  EXPECT_DOUBLE_EQ(m.find(7)->sigma_m.z(), 0.01);
  EXPECT_DOUBLE_EQ(m.find(3)->sigma_m.y(), 0.004);
  EXPECT_DOUBLE_EQ(m.origin().lat_deg, 52.0);
}

TEST(BeaconMap, TheShippedDefaultMapLoads) {
  const auto m =
      lps::map::load_beacon_map(std::string(LPS_SOURCE_DIR) + "/firmware/config/default_map.yaml");
  EXPECT_EQ(m.beacons().size(), 12u);
  EXPECT_DOUBLE_EQ(m.find(5)->position_m.x(), 100.0);  // ID = 4 row + column
  EXPECT_DOUBLE_EQ(m.find(5)->position_m.y(), 100.0);
}

TEST(BeaconMap, RefusesBadMapsNamingTheKey) {
  const std::string head = "origin: {lat_deg: 52.0, lon_deg: 5.0, h_m: 45.0}\nbeacons:\n";
  const std::pair<std::string, std::string> bad[] = {
      {head + "  - {id: 1, enu_m: [0, 0, 0]}\n  - {id: 1, enu_m: [1, 0, 0]}\n", "appears twice"},
      {head + "  - {id: 1, name: A, enu_m: [0, 0, 0]}\n  - {id: 2, name: A, enu_m: [1, 0, 0]}\n",
       "name 'A' appears twice"},
      {head + "  - {id: 1, enu_m: [0, 0, 0], colour: red}\n", "beacons[0].colour': unknown key"},
      {head + "  - {id: 1.5, enu_m: [0, 0, 0]}\n", "beacons[0].id"},
      {head + "  - {id: -1, enu_m: [0, 0, 0]}\n", "beacons[0].id"},
      {head + "  - {id: 1, enu_m: [0, .nan, 0]}\n", "enu_m[1]"},
      {head + "  - {id: 1, enu_m: [2e6, 0, 0]}\n", "outside"},
      {head + "  - {id: 1, enu_m: [0, 0]}\n", "expected [x, y, z]"},
      {head + "  - {id: 1}\n", "enu_m': required"},
      {"beacons:\n  - {id: 1, enu_m: [0, 0, 0]}\n", "origin': required"},
      {"origin: {lat_deg: 95, lon_deg: 5.0, h_m: 0}\nbeacons:\n  - {id: 1, enu_m: [0, 0, 0]}\n",
       "origin.lat_deg"},
      {head, "non-empty list"},
      {"[1, 2]", "expected a mapping"},
      {"origin: {lat_deg: 52.0\n", "not valid YAML"},
  };
  for (const auto& [text, want] : bad) {
    const std::string e = error_of(text);
    EXPECT_NE(e.find(want), std::string::npos) << "map:\n" << text << "\nerror: " << e;
    EXPECT_NE(e.find("map.yaml"), std::string::npos) << e;
  }
}

TEST(BeaconMap, AMissingFileIsAClearError) {
  try {
    lps::map::load_beacon_map("/nonexistent/map.yaml");
    FAIL() << "no error";
  } catch (const MapError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/map.yaml"), std::string::npos);
  }
}

}  // namespace
