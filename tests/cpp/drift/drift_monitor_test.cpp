// lps::drift::DriftMonitor on a synthetic residual stream: two cameras (the default rig's front
// and rear mounts) each see 5 beacons 30-150 m away spread over their field of view at a slowly
// changing geometry; the measured bearing is the true one turned by exp(-[d]x) (a mount rotated
// by d) plus Gaussian noise, the predicted one that of the true pose (the monitor eliminates a
// pose correction per epoch, so a rotation common to both cameras is invisible and only their
// relative rotation counts). Seeds are fixed and printed on failure.
#include "drift/drift_monitor.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "support/alloc_counter.hpp"

namespace lps::drift {
namespace {

constexpr double kDeg = M_PI / 180.0;

Mat3 front_mount() {
  Mat3 r;
  r << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return r;
}
Mat3 rear_mount() {
  Mat3 r;
  r << 0, 0, -1, 1, 0, 0, 0, -1, 0;
  return r;
}

Mat3 exp_so3(const Vec3& w) {
  const double a = w.norm();
  if (a < 1e-15) return Mat3::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

struct Stream {
  std::vector<Mat3> mounts;
  std::mt19937_64 rng;
  double noise_rad;
  explicit Stream(std::uint64_t seed, double noise = 0.003 * kDeg, int cameras = 2)
      : rng(seed), noise_rad(noise) {
    mounts.push_back(front_mount());
    if (cameras > 1) mounts.push_back(rear_mount());
  }
  // One epoch at time t: 5 beacons per camera, azimuth -40..40 deg in the camera, elevation
  // -2..+1 deg, 30-150 m, drifting with t; camera c's mount turned by rot[c].
  void epoch(DriftMonitor& m, double t_s, const std::vector<Vec3>& rot) {
    std::normal_distribution<double> n(0.0, noise_rad);
    for (std::size_t c = 0; c < mounts.size(); ++c) {
      const Vec3 origin = c == 0 ? Vec3(1.0, 0, 2.5) : Vec3(0.9, 0, 2.5);
      for (int b = 0; b < 5; ++b) {
        const double cd = static_cast<double>(c);
        const double az = (-40 + 20 * b + 7 * std::sin(0.05 * t_s + b + 3.0 * cd)) * kDeg;
        const double el = (-0.5 - 1.5 * std::cos(0.03 * t_s + 2 * b)) * kDeg;
        const double range = 90 + 60 * std::sin(0.02 * t_s + 1.3 * b + cd);
        const Vec3 dir_cam(std::sin(az) * std::cos(el), -std::sin(el), std::cos(az) * std::cos(el));
        const Vec3 p = range * (mounts[c] * dir_cam);
        const Vec3 u = p.normalized();
        Vec3 mv = exp_so3(-rot[c]) * u;
        const Vec3 e1 = u.cross(Vec3::UnitZ()).normalized(), e2 = u.cross(e1);
        mv += n(rng) * e1 + n(rng) * e2;
        // Three views of the beacon per epoch, sharing one error (as one epoch's do).
        for (int k = 0; k < 3; ++k)
          m.add(c, static_cast<std::size_t>(c * 5 + b), mv, p, origin, noise_rad * std::sqrt(3.0));
      }
    }
    m.close_epoch(static_cast<std::int64_t>(std::llround(t_s * 1e9)), true);
  }
};

std::vector<Mat3> rig() { return {front_mount(), rear_mount()}; }

TEST(DriftMonitor, FlagsAndEstimatesATrueRotation) {
  for (const Vec3 axis : {Vec3::UnitZ(), Vec3::UnitY(), Vec3::UnitX()}) {
    const std::uint64_t seed = 11;
    SCOPED_TRACE("seed " + std::to_string(seed) + ", axis " + std::to_string(axis.x()) +
                 std::to_string(axis.y()) + std::to_string(axis.z()));
    const auto mounts = rig();
    DriftMonitor m(mounts, 10, DriftConfig{});
    Stream s(seed);
    const Vec3 d = 0.5 * kDeg * axis;
    double flagged_at = -1;
    for (int i = 0; i < 600; ++i) {
      const double t = 0.1 * i;
      s.epoch(m, t, {t >= 10 ? d : Vec3::Zero(), Vec3::Zero()});
      if (t < 10) {
        EXPECT_NE(m.state(), DriftState::kFlagged) << "t " << t;
      }
      if (flagged_at < 0 && m.state() == DriftState::kFlagged) flagged_at = t;
    }
    ASSERT_GT(flagged_at, 0) << "never flagged";
    EXPECT_LT(flagged_at - 10, 10) << "flagged " << flagged_at - 10 << " s after the bump";
    // 50 s after the bump with tau 15 s the estimate has forgotten 96 % of the time before it.
    // Only the relative rotation is identifiable: front - rear is the bump.
    const CameraDrift& f = m.camera(0);
    const CameraDrift& r = m.camera(1);
    EXPECT_GE(m.dof(), 3);
    EXPECT_LT((f.rotation_rad - r.rotation_rad - d).norm(), 0.05 * kDeg)
        << "front " << f.rotation_rad.transpose() / kDeg << " rear "
        << r.rotation_rad.transpose() / kDeg << " deg";
    EXPECT_NEAR(m.max_relative_rad(), 0.5 * kDeg, 0.05 * kDeg);
    EXPECT_GT(m.chi2(), DriftConfig{}.flag_chi2);
    EXPECT_GT(f.persistence, 0.5);
  }
}

TEST(DriftMonitor, NoiseAloneNeverFlagsInAnHour) {
  const std::uint64_t seed = 5;
  const auto mounts = rig();
  DriftMonitor m(mounts, 10, DriftConfig{});
  // Noise 10x the nominal: the variance factor absorbs it instead of the test firing.
  Stream s(seed, 0.03 * kDeg);
  int flagged = 0;
  double max_rot = 0;
  for (int i = 0; i < 36000; ++i) {
    s.epoch(m, 0.1 * i, {Vec3::Zero(), Vec3::Zero()});
    flagged += m.state() == DriftState::kFlagged;
    if (i > 100) max_rot = std::max(max_rot, m.max_relative_rad());
  }
  EXPECT_EQ(flagged, 0) << "seed " << seed;
  EXPECT_EQ(m.state(), DriftState::kOk);
  EXPECT_LT(max_rot, 0.05 * kDeg) << "seed " << seed;
  EXPECT_LT(m.camera(0).persistence, 0.5);
  EXPECT_LT(m.chi2(), DriftConfig{}.clear_chi2);
}

TEST(DriftMonitor, ClearsWithHysteresisOnceTheMountIsBack) {
  const auto mounts = rig();
  DriftMonitor m(mounts, 10, DriftConfig{});
  Stream s(3);
  const Vec3 d(0, 0, 0.5 * kDeg);
  double cleared_at = -1;
  bool was_flagged = false;
  for (int i = 0; i < 1500; ++i) {
    const double t = 0.1 * i;
    s.epoch(m, t, {t >= 10 && t < 60 ? d : Vec3::Zero(), Vec3::Zero()});
    if (t >= 10 && t < 60 && m.state() == DriftState::kFlagged) was_flagged = true;
    if (was_flagged && cleared_at < 0 && m.state() == DriftState::kOk) cleared_at = t;
  }
  ASSERT_TRUE(was_flagged);
  ASSERT_GT(cleared_at, 60) << "cleared before the mount was back";
  // |d| decays as exp(-t/15): below clear_rotation (0.075 deg of 0.5) after ~28 s, then 10 s.
  EXPECT_LT(cleared_at, 60 + 60);
  EXPECT_EQ(m.state(), DriftState::kOk);
}

TEST(DriftMonitor, OneCameraIsNotObservableAndNeverFlags) {
  const std::vector<Mat3> mounts = {front_mount()};
  DriftMonitor m(mounts, 10, DriftConfig{});
  Stream s(7, 0.003 * kDeg, 1);
  for (int i = 0; i < 600; ++i) {
    s.epoch(m, 0.1 * i, {Vec3(0, 0, 0.5 * kDeg)});
    EXPECT_EQ(m.state(), DriftState::kNotObservable) << "epoch " << i;
  }
}

TEST(DriftMonitor, ARotationOfTheWholeRigIsAnAttitudeNotADrift) {
  const auto mounts = rig();
  DriftMonitor m(mounts, 10, DriftConfig{});
  Stream s(13);
  const Vec3 d(0.2 * kDeg, -0.3 * kDeg, 0.5 * kDeg);
  for (int i = 0; i < 600; ++i) {
    s.epoch(m, 0.1 * i, {d, d});
    EXPECT_NE(m.state(), DriftState::kFlagged) << "epoch " << i;
  }
  EXPECT_LT(m.max_relative_rad(), 0.02 * kDeg);
}

TEST(DriftMonitor, HoldsItsStateWhileNothingIsAccumulated) {
  const auto mounts = rig();
  DriftMonitor m(mounts, 10, DriftConfig{});
  Stream s(9);
  for (int i = 0; i < 300; ++i) s.epoch(m, 0.1 * i, {Vec3(0, 0.5 * kDeg, 0), Vec3::Zero()});
  ASSERT_EQ(m.state(), DriftState::kFlagged);
  const Vec3 before = m.camera(0).rotation_rad;
  for (int i = 300; i < 3000; ++i) {  // parked: no accumulation
    m.add(0, 0, Vec3::UnitX(), Vec3::UnitX() * 50, Vec3::Zero(), 1e-4);
    m.close_epoch(static_cast<std::int64_t>(i) * 100'000'000, false);
  }
  EXPECT_EQ(m.state(), DriftState::kFlagged);
  EXPECT_EQ(m.camera(0).rotation_rad, before);
  m.reset();
  EXPECT_EQ(m.state(), DriftState::kNotObservable);
}

TEST(DriftMonitor, RejectsBadInputAndBadConfig) {
  const auto mounts = rig();
  DriftMonitor m(mounts, 10, DriftConfig{});
  const Vec3 o = Vec3::Zero(), x = Vec3::UnitX();
  EXPECT_TRUE(m.add(0, 0, x, 50 * x, o, 1e-4));
  EXPECT_FALSE(m.add(2, 0, x, 50 * x, o, 1e-4));   // no such camera
  EXPECT_FALSE(m.add(0, 10, x, 50 * x, o, 1e-4));  // no such beacon
  EXPECT_FALSE(m.add(0, 0, Vec3::Zero(), 50 * x, o, 1e-4));
  EXPECT_FALSE(m.add(0, 0, x, 50 * x, o, 0));
  EXPECT_FALSE(m.add(0, 0, Vec3(1, NAN, 0), 50 * x, o, 1e-4));
  EXPECT_FALSE(m.add(0, 0, Vec3::UnitY(), 50 * x, o, 1e-4));  // 90 deg: not a drift
  DriftConfig c;
  c.time_constant_s = 0.1;
  try {
    DriftMonitor bad(mounts, 10, c);
    FAIL() << "accepted time_constant_s 0.1";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("drift.time_constant_s"), std::string::npos) << e.what();
  }
  c = DriftConfig{};
  c.clear_rotation_rad = 2 * c.min_rotation_rad;
  EXPECT_THROW(DriftMonitor(mounts, 10, c), std::invalid_argument);
  EXPECT_THROW(DriftMonitor(std::vector<Mat3>{}, 10, DriftConfig{}), std::invalid_argument);
  EXPECT_THROW(DriftMonitor(std::vector<Mat3>(5, front_mount()), 10, DriftConfig{}),
               std::invalid_argument);
}

TEST(DriftMonitor, NeverAllocatesPerEpoch) {
  const auto mounts = rig();
  DriftMonitor m(mounts, 10, DriftConfig{});
  Stream s(1);
  const std::vector<Vec3> none = {Vec3::Zero(), Vec3::Zero()};
  s.epoch(m, 0, none);
  const long before = test::allocation_count();
  for (int i = 1; i < 200; ++i) s.epoch(m, 0.1 * i, none);
  EXPECT_EQ(test::allocation_count(), before);
}

}  // namespace
}  // namespace lps::drift
