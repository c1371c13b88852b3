// Scenario files: the named set loads and renders; bad files fail with file, line, key and why.
#include <filesystem>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "sim/truth_json.hpp"
#include "sim_test_util.hpp"

namespace lps::sim {
namespace {

const char* const kNamed[] = {"default",
                              "night",
                              "noon_filter_25m",
                              "noon_filter_50m",
                              "noon_filter_100m",
                              "noon_filter_200m",
                              "noon_nofilter_25m",
                              "noon_nofilter_50m",
                              "noon_nofilter_100m",
                              "noon_nofilter_200m",
                              "low_sun_behind_beacons",
                              "glints",
                              "mains_flicker",
                              "vibration",
                              "rolling_shutter_driving_2mps",
                              "occlusion",
                              "bench"};

TEST(Scenario, TheNamedSetIsExactlyTheFilesAndEachRenders) {
  std::set<std::string> files, named(std::begin(kNamed), std::end(kNamed));
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(LPS_SOURCE_DIR) + "/tests/scenarios"))
    if (e.path().extension() == ".yaml") files.insert(e.path().stem().string());
  EXPECT_EQ(files, named) << "tests/scenarios/ and docs/scenarios.md list the same set";
  for (const char* name : kNamed) {
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(test::scenario_path(name));
    EXPECT_EQ(s.name, name);
    SyntheticCamera cam(s);
    cam.start();
    for (int k = 0; k < 3; ++k) {
      const auto f = test::next_frame(cam);
      EXPECT_EQ(f.pixels.size(), static_cast<std::size_t>(f.width) * f.height);
      EXPECT_FALSE(truth_json_line(cam.truth()).empty());
    }
    EXPECT_GT(s.frames, 0);
  }
}

void expect_error(const std::string& yaml, const std::string& what1, const std::string& what2) {
  try {
    parse_scenario(yaml, "bad.yaml");
    ADD_FAILURE() << "no error for: " << what1;
  } catch (const ScenarioError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.yaml"), std::string::npos) << m;
    EXPECT_NE(m.find(what1), std::string::npos) << m;
    EXPECT_NE(m.find(what2), std::string::npos) << m;
  }
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(Scenario, BadFilesGiveClearErrors) {
  const std::string good = test::minimal_yaml();
  EXPECT_NO_THROW(parse_scenario(good, "good.yaml"));
  expect_error(good + "bogus: 1\n", "key 'bogus'", "unknown key");
  expect_error(replace(good, "  width: 256\n", "  widht: 256\n"), "key 'sensor.widht'",
               "allowed here");
  expect_error(replace(good, "fx: 400", "fx: four hundred"), "optics.camera.fx",
               "expected a number");
  expect_error(replace(good, "  width: 256\n", "  width: -3\n"), "sensor.width", "outside");
  expect_error(test::minimal_yaml("  window: [0, 100, 256, 100]\n"), "sensor.window", "not inside");
  expect_error(test::minimal_yaml("  exposure_us: 5000\n"), "sensor.exposure_us",
               "longer than the frame period");
  expect_error(replace(good, "{id: 3,", "{id: 5000,"), "beacons", "outside the codebook");
  expect_error(replace(good, "  list:\n", "  list:\n    - {id: 3, position_m: [1, 2, 3]}\n"),
               "beacons", "used twice");
  expect_error(replace(good, "drift_ppm: 50}", "drift_ppm: 50, occluded_s: [[0.5, 0.2]]}"),
               "beacons.list[0].occluded_s[0]", "must end after it starts");
  expect_error(
      replace(good, "drift_ppm: 50}", "drift_ppm: 50, occluded_s: [[0.1, 0.5], [0.4, 1]]}"),
      "beacons.list[0].occluded_s[1]", "must start after the interval before it ends");
  expect_error(replace(good, "drift_ppm: 50}", "drift_ppm: 50, occluded_s: [0.1, 0.5]}"),
               "beacons.list[0].occluded_s[0]", "expected [from, to] in s");
  expect_error(replace(good, "[50, 0, 2]", "[50, 0]"), "beacons.list[0].position_m",
               "expected [x, y, z]");
  expect_error(replace(good, "vehicle:\n", "vehicles:\n"), "key 'vehicles'", "unknown key");
  expect_error(replace(good, "sensor:\n", "sensor:\n  shutter: sideways\n"), "sensor.shutter",
               "one of: global, rolling");
  expect_error(replace(good, "model: pinhole", "model: telecentric"), "optics.camera.model",
               "unknown value");
  expect_error("beacons: [1, 2\n", "bad.yaml", "YAML error");
  expect_error(replace(good, "focal_length_mm: 4.0", "focal_length_mm: 8.0"),
               "optics.focal_length_mm", "disagrees with fx x pixel size");
  expect_error(replace(good, "      - {t_s: 0, position_m: [0, 0, 0]}\n",
                       "      - {t_s: 1, position_m: [0, 0, 0]}\n      - {t_s: 0.5, "
                       "position_m: [1, 0, 0]}\n"),
               "waypoints[1].t_s", "ascend");
  expect_error(replace(good, "      - {t_s: 0, position_m: [0, 0, 0]}\n",
                       "      - {t_s: 0, position_m: [0, 0, 0]}\n      - {t_s: 1.5, "
                       "position_m: [1, 0, 0]}\n    blend_s: 2\n"),
               "vehicle.trajectory.blend_s", "longer than the 1.5 s between waypoints 0 and 1");
  expect_error(replace(good, "      - {t_s: 0, position_m: [0, 0, 0]}\n",
                       "      - {t_s: 0, position_m: [0, 0, 0]}\n    interpolate: hold\n"
                       "    blend_s: 1\n"),
               "vehicle.trajectory.blend_s", "no motion to blend");
  try {
    load_scenario("/nonexistent/scenario.yaml");
    ADD_FAILURE();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scenario.yaml"), std::string::npos);
  }
}

TEST(Scenario, ErrorsCarryTheLine) {
  try {
    parse_scenario(test::minimal_yaml() + "scintillation: 3\n", "lined.yaml");
    ADD_FAILURE();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("lined.yaml:"), std::string::npos) << e.what();
  }
}

// A seed given at load replaces the file's before the beacons' clocks are drawn (lps-eval detect
// --seed): another draw of the scene; the file's own seed given again is the same draw.
TEST(Scenario, ASeedAtLoadRedrawsTheBeaconsClocks) {
  const std::string path = std::string(LPS_SOURCE_DIR) + "/tests/scenarios/default.yaml";
  const Scenario file = load_scenario(path);
  const Scenario same = load_scenario(path, default_camera_factory(), file.seed);
  const Scenario other = load_scenario(path, default_camera_factory(), file.seed + 1);
  EXPECT_EQ(other.seed, file.seed + 1);
  ASSERT_EQ(file.beacons.beacons.size(), other.beacons.beacons.size());
  int moved = 0;
  for (std::size_t k = 0; k < file.beacons.beacons.size(); ++k) {
    EXPECT_EQ(same.beacons.beacons[k].clock_offset_s, file.beacons.beacons[k].clock_offset_s);
    EXPECT_EQ(same.beacons.beacons[k].drift_ppm, file.beacons.beacons[k].drift_ppm);
    EXPECT_EQ(other.beacons.beacons[k].id, file.beacons.beacons[k].id);
    if (other.beacons.beacons[k].clock_offset_s != file.beacons.beacons[k].clock_offset_s) ++moved;
  }
  EXPECT_EQ(moved, static_cast<int>(file.beacons.beacons.size()));
}

}  // namespace
}  // namespace lps::sim
