// The pipeline on the default scenario (the synthetic camera, as fast as it renders): validated
// fixes against the simulator's truth, honest integrity states, no allocation per frame.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "camera/rig_config.hpp"
#include "lpsd/config.hpp"
#include "lpsd/pipeline.hpp"
#include "map/beacon_map.hpp"
#include "resect/geometry.hpp"
#include "sim/scenario.hpp"
#include "sim/synthetic_camera.hpp"
#include "sim/trajectory.hpp"
#include "support/alloc_counter.hpp"

namespace {

using namespace lps;

struct PipelineRun {
  int epochs = 0, validated = 0, degraded = 0, coasting = 0, no_fix = 0;
  double max_validated_h_err_m = 0, sum_h2 = 0, max_heading_err_deg = 0;
  double max_validated_h_err_over_sigma = 0;  // the error against the sigma the epoch reports
  long allocations_in_process = 0;
  std::vector<std::int64_t> utc_ns;  // of every epoch closed, in order
  int first_fix_epoch = -1;          // the first epoch with a state (the filter's first fix)
  int first_validated_epoch = -1;
  // Each fused bearing of a validated epoch against the truth at its fix's time, whitened by its
  // square-root information: per beacon ID, the sum of |z|^2 (two tangent axes) and the count.
  std::map<std::uint32_t, std::pair<double, int>> bearing_z2;
  struct Fix {
    double t_s, h_err_m, h_sigma_m;
  };
  std::vector<Fix> collected;  // validated epochs after RunOptions::collect_from_s
  int collected_epochs = 0;    // every epoch after it
};

struct RunOptions {
  bool break_map = false;        // beacon 5 surveyed 1 m off
  bool rolling_shutter = false;  // the sensor read row by row (15 us a row)
  bool compensate = true;        // lpsd's motion compensation
  double gap_start_s = -1;       // camera frames lost from this time (a stalled loop) ...
  double gap_s = 0;              // ... for this long
  bool cold_start_line_fit = true;
  std::vector<sim::Waypoint> waypoints{};  // non-empty: the vehicle's path instead of the pass's
  double blend_s = 0;                      // with waypoints: the trajectory's blend
  // Validated epochs from this time on are collected (time since the start, error, sigma).
  double collect_from_s = 1e300;
};

PipelineRun run_default(double seconds, RunOptions opt) {
  const bool break_map = opt.break_map;
  const std::string root = LPS_SOURCE_DIR;
  const lpsd::LpsdConfig cfg = lpsd::load_config(root + "/firmware/config/default.yaml");
  map::BeaconMap beacons = map::load_beacon_map(cfg.map_file);
  if (break_map) {
    // Beacon 5 surveyed 1 m off: its bearing disagrees with the others.
    std::vector<map::MapBeacon> list = beacons.beacons();
    for (auto& b : list)
      if (b.id == 5) b.position_m.y() += 1.0;
    beacons = map::BeaconMap(beacons.origin(), list);
  }
  const camera::Rig rig = camera::build_rig(cfg.rig);
  sim::Scenario s = sim::load_scenario(cfg.source.scenario);
  s.frames = static_cast<std::int64_t>(seconds * s.sensor.frame_rate_hz);
  s.sensor.rolling_shutter = opt.rolling_shutter;
  if (!opt.waypoints.empty()) {
    s.vehicle.trajectory.waypoints = opt.waypoints;
    s.vehicle.trajectory.blend_s = opt.blend_s;
  }
  sim::SyntheticCamera cam(s);
  const sim::TrajectoryModel truth(s.vehicle, s.scene.vibration, s.seed);
  const lpsd::DetectionParams det = lpsd::detection_params(s);
  lpsd::PipelineConfig pc;
  pc.estimator = cfg.estimator;
  pc.filter = cfg.filter;
  pc.min_bearing_sigma_rad = cfg.min_bearing_sigma_deg * M_PI / 180;
  pc.fused_sigma_scale = cfg.fused_sigma_scale;
  pc.motion_compensation = opt.compensate;
  pc.carry_over_ns = static_cast<std::int64_t>(cfg.carry_over_s * 1e9);
  pc.max_carried_motion_ratio = cfg.carry_over_max_motion_ratio;
  pc.filter.keep_motion_on_reinit = true;
  pc.cold_start_line_fit = opt.cold_start_line_fit;
  lpsd::Pipeline p(beacons, rig, cam.sensor(), det, pc);

  PipelineRun r;
  cam.start();
  source::FrameView v;
  while (cam.next(std::chrono::milliseconds(100), &v) == source::NextStatus::kFrame) {
    const double t_s = 1e-9 * static_cast<double>(v.timestamp_ns - s.start_time_ns);
    if (t_s >= opt.gap_start_s && t_s < opt.gap_start_s + opt.gap_s) continue;
    const long a0 = test::allocation_count();
    const bool closed = p.process(v);
    if (v.timestamp_ns - s.start_time_ns > 1'000'000'000)  // after start-up
      r.allocations_in_process += test::allocation_count() - a0;
    if (!closed) continue;
    const lpsd::EpochResult& e = p.epoch();
    ++r.epochs;
    const double t_ref_s = 1e-9 * static_cast<double>(e.t_ref_ns - s.start_time_ns);
    if (t_ref_s >= opt.collect_from_s) ++r.collected_epochs;
    r.utc_ns.push_back(e.utc_ns);
    switch (e.integrity) {
      case nmea::Integrity::kValidated:
        ++r.validated;
        break;
      case nmea::Integrity::kDegraded:
        ++r.degraded;
        break;
      case nmea::Integrity::kCoasting:
        ++r.coasting;
        break;
      case nmea::Integrity::kNoFix:
        ++r.no_fix;
        break;
    }
    if (e.integrity == nmea::Integrity::kNoFix) {
      EXPECT_FALSE(e.state.has_value()) << "a no-fix epoch carried a state to output";
      continue;
    }
    EXPECT_TRUE(e.state.has_value());
    if (r.first_fix_epoch < 0) r.first_fix_epoch = r.epochs - 1;
    if (e.integrity != nmea::Integrity::kValidated) continue;
    if (r.first_validated_epoch < 0) r.first_validated_epoch = r.epochs - 1;
    const resect::Pose at_fix =
        truth.body_pose(1e-9 * static_cast<double>(e.t_fix_ns - s.start_time_ns));
    for (const resect::Observation& o : p.fused()) {
      const resect::Vec3 u =
          (at_fix.R_world_body.transpose() * (o.beacon_world_m - at_fix.position_m) -
           o.origin_body_m)
              .normalized();
      const resect::Vec2 z =
          o.sqrt_info * (resect::tangent_basis(o.bearing_body.normalized()) * (u - o.bearing_body));
      auto& [sum, n] = r.bearing_z2[o.id];
      sum += z.squaredNorm();
      ++n;
    }
    EXPECT_GE(e.beacons_used, 4) << "validated needs redundancy";
    const resect::Pose t =
        truth.body_pose(1e-9 * static_cast<double>(e.t_ref_ns - s.start_time_ns));
    const double dh = (e.state->pose.position_m - t.position_m).head<2>().norm();
    r.max_validated_h_err_m = std::max(r.max_validated_h_err_m, dh);
    r.max_validated_h_err_over_sigma = std::max(r.max_validated_h_err_over_sigma,
                                                dh / e.state->position_sigma_m().head<2>().norm());
    r.sum_h2 += dh * dh;
    if (t_ref_s >= opt.collect_from_s)
      r.collected.push_back({t_ref_s, dh, e.state->position_sigma_m().head<2>().norm()});
    const double dyaw = resect::true_heading_deg(e.state->pose.R_world_body) -
                        resect::true_heading_deg(t.R_world_body);
    r.max_heading_err_deg = std::max(r.max_heading_err_deg, std::fabs(std::remainder(dyaw, 360.0)));
  }
  cam.stop();
  return r;
}

TEST(Pipeline, DefaultScenarioGivesValidatedCentimetreFixes) {
  const PipelineRun r = run_default(8.0, {});
  EXPECT_GE(r.epochs, 75);
  EXPECT_GE(r.validated, r.epochs / 3) << "validated " << r.validated << " of " << r.epochs;
  ASSERT_GT(r.validated, 0);
  const double rms = std::sqrt(r.sum_h2 / r.validated);
  EXPECT_LT(rms, 0.04) << "horizontal RMS of validated fixes";
  EXPECT_LT(r.max_validated_h_err_m, 0.15);
  EXPECT_LT(r.max_heading_err_deg, 0.1);
  // The sigma is honest: before the uncertain motion that carries bearings to the fix's time was
  // in their covariance, the first validated fixes were 3-5 cm off with a sigma of 1.1-1.6 cm.
  EXPECT_LT(r.max_validated_h_err_over_sigma, 3.0) << "a validated fix far outside its sigma";
  EXPECT_EQ(r.allocations_in_process, 0) << "process() allocated";
  std::printf(
      "[ measured ] %d epochs: %d validated, %d degraded, %d coasting, %d no fix; "
      "validated horizontal RMS %.2f cm, max %.2f cm (%.2f sigma), heading max %.4f deg\n",
      r.epochs, r.validated, r.degraded, r.coasting, r.no_fix, 100 * rms,
      100 * r.max_validated_h_err_m, r.max_validated_h_err_over_sigma, r.max_heading_err_deg);
}

// A tractor braking to a stop at the end of a pass (1.7 m/s^2, the default scenario's) keeps its
// fixes validated through the stop, within their sigma. The constant-velocity filter lags a
// steady deceleration: with this test's one camera (sigma_h 0.6-0.9 cm) the braking's fixes are
// up to 2.1 cm (2.4 sigma) off, against 1.4 cm (2.1 sigma) for the same stretch driven straight
// through. With default.yaml's quiet model beside it (IMM) the braking's first fix, before the
// manoeuvring model has taken over, is 1.9 cm off (2.08 cm max, 2.77 sigma); without the output's
// position covariance floored at the manoeuvring model's, that fix was at 3.8 sigma. Stopping dead
// instead (blend_s = 0, as the default scenario did until 2026-12-24) the filter gates the stop and
// re-initialises: 39 of 45 epochs validated, and this test fails; in lpsd's soaks that stop, when
// not gated, gave validated fixes 3.8-8.6 cm off (9-21 sigma).
TEST(Pipeline, AVehicleBrakingToAStopKeepsItsFixesValidatedAndWithinTheirSigma) {
  RunOptions opt;
  const double v = 200.0 / 60;  // the pass's speed
  // The pass's first 30 m, where this test's one (forward) camera sees eight beacons.
  opt.waypoints = {{0, {0, 80, 0}, {0, 0, 0}}, {9, {9 * v, 80, 0}, {0, 0, 0}}};
  opt.blend_s = 2.0;         // braking from 8 s, standing from 10 s
  opt.collect_from_s = 7.5;  // just before the braking to 2 s after the stop
  const PipelineRun r = run_default(12.0, opt);
  ASSERT_GE(r.collected_epochs, 40);
  EXPECT_GE(static_cast<int>(r.collected.size()), r.collected_epochs - 2)
      << "the braking cost validated epochs";
  double worst = 0, worst_z = 0;
  for (const auto& f : r.collected) {
    worst = std::max(worst, f.h_err_m);
    worst_z = std::max(worst_z, f.h_err_m / f.h_sigma_m);
  }
  EXPECT_LT(worst, 0.03) << "a validated fix of the braking more than 3 cm off";
  EXPECT_LT(worst_z, 3.0) << "a validated fix of the braking outside its sigma";
  std::printf("[ measured ] braking: %zu of %d epochs validated, max %.2f cm (%.2f sigma)\n",
              r.collected.size(), r.collected_epochs, 100 * worst, worst_z);
}

// A fused bearing's sigma is its error's: the bearings of one beacon in one epoch, fused with their
// centroids' sigmas scaled for their correlation (fused_sigma_scale) plus a small systematic
// sigma, against the truth. Run with 0.0015 deg in quadrature and no scale (about the old floor of
// 0.0015 deg) the bright beacons at 20-90 m (real error ~6e-6 rad) come out at 0.22-0.26 of their
// sigma; with no scale and no systematic term (fits taken as independent) the beacons at
// 100-200 m come out at 1.23-1.29 (docs/lpsd.md "Bearing sigma").
TEST(Pipeline, AFusedBearingsSigmaIsItsError) {
  const PipelineRun r = run_default(8.0, {});
  int beacons = 0;
  for (const auto& [id, acc] : r.bearing_z2) {
    const auto& [sum, n] = acc;
    if (n < 20) continue;
    ++beacons;
    const double rms = std::sqrt(sum / (2.0 * n));  // per tangent axis
    EXPECT_GT(rms, 0.35) << "beacon " << id << ": a fused sigma far above its error (" << n
                         << " epochs)";
    EXPECT_LT(rms, 1.15) << "beacon " << id << ": a fused sigma below its error (" << n
                         << " epochs)";
    std::printf("[ measured ] beacon %u: %d fused bearings, error / sigma rms %.2f\n", id, n, rms);
  }
  EXPECT_GE(beacons, 6) << "too few beacons seen through the pass";
}

// Cold start: before the filter knows the velocity, each beacon's bearings are fitted as a line
// in time and taken at the fix's time, so the first fixes are as good as the rest and the second
// one (the first the running filter accepts, its velocity from two fixes) can be validated. With
// the plain mean of each beacon's bearings at their mean time (floored at 0.02 deg) the filter
// needs four or five fixes. The very first fix has beacons identified late in its epoch (one or
// two bearings, no line) and is looser, so the second often still waits for a third.
TEST(Pipeline, AColdStartIsValidatedWithinItsThirdFix) {
  const PipelineRun r = run_default(2.0, {});
  const PipelineRun m = run_default(2.0, {.cold_start_line_fit = false});
  ASSERT_GE(r.first_fix_epoch, 0) << "no fix at all";
  ASSERT_GE(r.first_validated_epoch, 0) << "nothing validated in 2 s";
  ASSERT_GE(m.first_validated_epoch, 0) << "nothing validated in 2 s without the line fit";
  EXPECT_EQ(r.first_fix_epoch, m.first_fix_epoch) << "the same acquisition";
  EXPECT_LE(r.first_validated_epoch - r.first_fix_epoch, 3);
  EXPECT_LT(r.first_validated_epoch, m.first_validated_epoch) << "the line fit gained nothing";
  EXPECT_LT(r.max_validated_h_err_m, 0.03);
  EXPECT_LT(r.max_validated_h_err_over_sigma, 3.0) << "a validated fix far outside its sigma";
  std::printf(
      "[ measured ] first fix at epoch %d; first validated at %d with the line fit (%d of %d "
      "validated), at %d without (%d)\n",
      r.first_fix_epoch, r.first_validated_epoch, r.validated, r.epochs, m.first_validated_epoch,
      m.validated);
}

// Frames lost for 0.35 s (the loop stalled, the camera dropped them): the epochs in the gap are
// closed late, one per frame after it, so the output keeps its grid; they have no bearings of
// their own (those after the gap are the later epochs') and coast; fixes stay honest. A gap
// longer than Pipeline::kCatchUpNs (a stalled source) skips its empty epochs.
TEST(Pipeline, AShortGapInTheFramesKeepsTheEpochGrid) {
  const std::int64_t period = 100'000'000;  // firmware/config/default.yaml: 10 Hz
  const PipelineRun r = run_default(6.0, {.gap_start_s = 3.02, .gap_s = 0.35});
  ASSERT_GE(r.utc_ns.size(), 50u);
  for (std::size_t i = 1; i < r.utc_ns.size(); ++i)
    EXPECT_EQ(r.utc_ns[i] - r.utc_ns[i - 1], period) << "epoch " << i << " of the grid skipped";
  EXPECT_GE(r.coasting, 3) << "the epochs closed late coast on the filter, they are no fix";
  EXPECT_LT(r.max_validated_h_err_m, 0.15);
  EXPECT_LT(r.max_heading_err_deg, 0.1);
  const PipelineRun l = run_default(6.0, {.gap_start_s = 3.02, .gap_s = 1.5});
  int skipped = 0;
  for (std::size_t i = 1; i < l.utc_ns.size(); ++i)
    if (l.utc_ns[i] - l.utc_ns[i - 1] != period) {
      ++skipped;
      EXPECT_EQ(l.utc_ns[i] - l.utc_ns[i - 1], 15 * period) << "the 14 empty epochs skipped";
    }
  EXPECT_EQ(skipped, 1);
  EXPECT_LT(l.max_validated_h_err_m, 0.15);
}

TEST(Pipeline, AMisSurveyedBeaconIsNeverPartOfAValidatedFixThatIsWrong) {
  // With beacon 5 moved 1 m in the map, an epoch that uses it fails the chi-square test
  // (excluded with >= 5 beacons: degraded) — a validated fix stays within centimetres.
  const PipelineRun r = run_default(5.0, {.break_map = true});
  EXPECT_GT(r.epochs, 40);
  EXPECT_LT(r.max_validated_h_err_m, 0.15);
}

TEST(Pipeline, MotionCompensationKeepsARollingShutterOnTheMoveAtCentimetres) {
  // Bearings of one epoch span 100 ms of driving at 3.3 m/s (and a rolling shutter's rows add
  // their own times): moved to the epoch time they give centimetre fixes; averaged as they are,
  // the fix lags the vehicle by about v x 50 ms and fails its consistency test.
  const PipelineRun on = run_default(6.0, {.rolling_shutter = true, .compensate = true});
  const PipelineRun off = run_default(6.0, {.rolling_shutter = true, .compensate = false});
  ASSERT_GT(on.validated, 20);
  const double rms_on = std::sqrt(on.sum_h2 / on.validated);
  EXPECT_LT(rms_on, 0.04);
  const double rms_off = off.validated > 0 ? std::sqrt(off.sum_h2 / off.validated) : 1.0;
  EXPECT_GT(rms_off, 3 * rms_on) << "compensation made no difference";
  std::printf(
      "[ measured ] rolling shutter, 3.3 m/s: validated RMS %.2f cm compensated (%d "
      "epochs), %.2f cm without (%d validated)\n",
      100 * rms_on, on.validated, 100 * rms_off, off.validated);
}

TEST(Pipeline, RefusesACalibrationForAnotherSensorSize) {
  const std::string root = LPS_SOURCE_DIR;
  lpsd::LpsdConfig cfg = lpsd::load_config(root + "/firmware/config/default.yaml");
  const map::BeaconMap beacons = map::load_beacon_map(cfg.map_file);
  auto& pin = std::get<camera::PinholeParams>(cfg.rig.cameras[0].params);
  pin.width = 1280;
  pin.height = 800;
  const camera::Rig rig = camera::build_rig(cfg.rig);
  source::SensorInfo info;
  info.model = "imx296";
  info.full_width = 1456;
  info.full_height = 1088;
  try {
    lpsd::Pipeline p(beacons, rig, info, lpsd::DetectionParams{}, lpsd::PipelineConfig{});
    FAIL() << "accepted a 1280x800 calibration on a 1456x1088 sensor";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1280x800"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1456x1088"), std::string::npos) << e.what();
  }
}

}  // namespace
