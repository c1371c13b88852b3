// Ground truth: the truth pixel is the camera model's projection of the beacon at the true pose
// (at the row's time under a rolling shutter), the rendered spot's centroid lands on it, and a
// seed reproduces every pixel.
#include <array>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "sim/trajectory.hpp"
#include "sim_test_util.hpp"

namespace lps::sim {
namespace {

Eigen::Vector2d project(const Scenario& s, const resect::Pose& body, const Eigen::Vector3d& X) {
  const Eigen::Matrix3d R_wc = body.R_world_body * mount_rotation(s.vehicle.camera_rpy_deg);
  const Eigen::Vector3d C = body.position_m + body.R_world_body * s.vehicle.camera_position_m;
  Eigen::Vector2d px;
  EXPECT_TRUE(s.camera_model->project(R_wc.transpose() * (X - C), &px));
  return px;
}

TEST(Truth, PixelIsTheModelsProjectionAtTheTruePose) {
  Scenario s = load_scenario(test::scenario_path("default"));
  SyntheticCamera cam(s);
  cam.start();
  int checked = 0;
  for (int k = 0; k < 30; ++k) {
    test::next_frame(cam);
    const FrameTruth& t = cam.truth();
    resect::Pose body;
    body.R_world_body = t.R_world_body;
    body.position_m = t.position_m;
    for (std::size_t i = 0; i < t.beacons.size(); ++i) {
      const BeaconTruth& b = t.beacons[i];
      if (!b.in_view) continue;
      const Eigen::Vector2d px = project(s, body, s.beacons.beacons[i].position_m);
      EXPECT_NEAR((px - b.pixel).norm(), 0.0, 1e-6) << "beacon " << b.id;
      ++checked;
    }
  }
  EXPECT_GT(checked, 30);
}

TEST(Truth, RollingShutterPixelIsTheProjectionAtItsRowTime) {
  Scenario s = load_scenario(test::scenario_path("rolling_shutter_driving_2mps"));
  // Turn fast so rows differ visibly: 30 deg/s.
  s.vehicle.trajectory.waypoints = {{0, {-30, 50, 0}, {0, 0, -15}}, {1, {-28, 50, 0}, {0, 0, 15}}};
  SyntheticCamera cam(s);
  const TrajectoryModel traj(s.vehicle, s.scene.vibration, s.seed);
  cam.start();
  int checked = 0;
  for (int k = 0; k < 60; ++k) {
    const auto f = test::next_frame(cam);
    const FrameTruth& t = cam.truth();
    for (std::size_t i = 0; i < t.beacons.size(); ++i) {
      const BeaconTruth& b = t.beacons[i];
      if (!b.in_view) continue;
      const double t_row = (b.row_mid_exposure_ns - static_cast<double>(s.start_time_ns)) * 1e-9;
      const Eigen::Vector2d at_row =
          project(s, traj.body_pose(t_row), s.beacons.beacons[i].position_m);
      EXPECT_NEAR((at_row - b.pixel).norm(), 0.0, 0.01) << "beacon " << b.id;
      EXPECT_NEAR(
          b.row_mid_exposure_ns,
          static_cast<double>(f.timestamp_ns) + (b.pixel.y() - f.window.y) * 15'000 + 100'000,
          50.0);
      ++checked;
    }
  }
  EXPECT_GT(checked, 20);
}

TEST(Truth, RenderedCentroidLandsOnTheTruthPixel) {
  Scenario s = parse_scenario(test::minimal_yaml("  window: [96, 64, 64, 64]\n"), "centroid.yaml");
  s.beacons.beacons[0].position_m = {50, 0.173, 2.111};  // off the pixel grid
  s.optics.psf_sigma_px = 1.0;
  SyntheticCamera cam(s);
  cam.start();
  std::vector<double> lit(64 * 64), dark(64 * 64);
  int nl = 0, nd = 0;
  Eigen::Vector2d truth;
  for (int k = 0; k < 200; ++k) {
    const auto f = test::next_frame(cam);
    const BeaconTruth& b = cam.truth().beacons[0];
    truth = b.pixel;
    auto& acc = b.on_fraction == 1 ? lit : dark;
    if (b.on_fraction != 1 && b.on_fraction != 0) continue;
    (b.on_fraction == 1 ? nl : nd)++;
    for (int i = 0; i < 64 * 64; ++i) acc[i] += f.pixels[i];
  }
  ASSERT_GT(nl, 20);
  ASSERT_GT(nd, 20);
  double sw = 0, su = 0, sv = 0;
  const int cu = static_cast<int>(std::lround(truth.x())) - 96;
  const int cv = static_cast<int>(std::lround(truth.y())) - 64;
  for (int y = cv - 5; y <= cv + 5; ++y)
    for (int x = cu - 5; x <= cu + 5; ++x) {
      const double w = lit[y * 64 + x] / nl - dark[y * 64 + x] / nd;
      sw += w;
      su += w * (x + 96);
      sv += w * (y + 64);
    }
  EXPECT_NEAR(su / sw, truth.x(), 0.03);
  EXPECT_NEAR(sv / sw, truth.y(), 0.03);
}

// The PSF integrates to the spot's electrons (Gaussian and Airy-ish with its halo).
TEST(Truth, SpotEnergyIsConserved) {
  for (const char* psf : {"gaussian", "airy"}) {
    SCOPED_TRACE(psf);
    // Dark scene, 1 DN/e and a deep well: no saturation, quantisation far below the noise.
    std::string y = test::minimal_yaml(
        "  window: [96, 64, 64, 64]\n  bit_depth: 16\n  full_well_e: 100000\n"
        "  conversion_gain_dn_per_e: 1\n",
        "scene: {sun: {elevation_deg: 60, irradiance_scale: 0.01}}\n");
    y.replace(y.find("sensor:"), 7, std::string("  psf: ") + psf + "\nsensor:");
    Scenario s = parse_scenario(y, "energy.yaml");
    s.beacons.beacons[0].position_m = {50, 0.05, 2.03};
    SyntheticCamera cam(s);
    cam.start();
    std::vector<double> lit(64 * 64), dark(64 * 64);
    int nl = 0, nd = 0;
    double signal = 0;
    for (int k = 0; k < 200; ++k) {
      const auto f = test::next_frame(cam);
      const BeaconTruth& b = cam.truth().beacons[0];
      if (b.on_fraction != 1 && b.on_fraction != 0) continue;
      signal = b.signal_e;
      auto& acc = b.on_fraction == 1 ? lit : dark;
      (b.on_fraction == 1 ? nl : nd)++;
      for (int i = 0; i < 64 * 64; ++i) acc[i] += f.pixels[i];
    }
    double sum = 0;
    for (int i = 0; i < 64 * 64; ++i) sum += lit[i] / nl - dark[i] / nd;
    EXPECT_NEAR(sum / s.sensor.dn_per_e() / signal, 1.0, 0.01) << signal << " e";
  }
}

// A beacon blocked (Beacon::occluded_s) is not drawn, and its truth says so, only while blocked.
TEST(Truth, AnOccludedBeaconIsNotDrawn) {
  const std::string y = test::minimal_yaml(
      "  window: [96, 64, 64, 64]\n  bit_depth: 16\n  full_well_e: 100000\n"
      "  conversion_gain_dn_per_e: 1\n",
      "scene: {sun: {elevation_deg: 60, irradiance_scale: 0.01}}\n");
  Scenario s = parse_scenario(y, "occluded.yaml");
  s.beacons.beacons[0].position_m = {50, 0.05, 2.03};
  s.beacons.beacons[0].occluded_s = {{0.2, 0.6}};
  SyntheticCamera cam(s);
  cam.start();
  // Per part (unblocked, blocked): lit and dark frames' pixel sums, for their means' difference.
  std::array<std::vector<double>, 2> lit, dark;
  std::array<int, 2> nl{}, nd{};
  for (auto& v : lit) v.assign(64 * 64, 0.0);
  for (auto& v : dark) v.assign(64 * 64, 0.0);
  double signal = 0;
  for (int k = 0; k < 240; ++k) {
    const auto f = test::next_frame(cam);
    const BeaconTruth& b = cam.truth().beacons[0];
    const double t_s = (b.row_mid_exposure_ns - static_cast<double>(s.start_time_ns)) * 1e-9;
    EXPECT_EQ(b.occluded, t_s >= 0.2 && t_s < 0.6) << t_s;
    if (b.on_fraction != 1 && b.on_fraction != 0) continue;
    signal = b.signal_e;
    const std::size_t part = b.occluded ? 1 : 0;
    auto& acc = b.on_fraction == 1 ? lit[part] : dark[part];
    (b.on_fraction == 1 ? nl : nd)[part]++;
    for (int i = 0; i < 64 * 64; ++i) acc[static_cast<std::size_t>(i)] += f.pixels[i];
  }
  for (std::size_t part = 0; part < 2; ++part) {
    SCOPED_TRACE(part);
    ASSERT_GT(nl[part], 10);
    ASSERT_GT(nd[part], 10);
    double sum = 0;
    for (std::size_t i = 0; i < 64 * 64; ++i)
      sum += lit[part][i] / nl[part] - dark[part][i] / nd[part];
    EXPECT_NEAR(sum / s.sensor.dn_per_e() / signal, part == 0 ? 1.0 : 0.0, 0.02) << signal << " e";
  }
}

TEST(Truth, SameSeedSamePixelsOtherSeedOthers) {
  const auto render = [](std::uint64_t seed) {
    Scenario s = load_scenario(test::scenario_path("glints"));
    s.seed = seed;
    SyntheticCamera cam(s);
    cam.start();
    std::vector<std::uint16_t> all;
    for (int k = 0; k < 4; ++k) {
      const auto f = test::next_frame(cam);
      all.insert(all.end(), f.pixels.begin(), f.pixels.end());
    }
    return all;
  };
  const auto a = render(3), b = render(3), c = render(4);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

}  // namespace
}  // namespace lps::sim
