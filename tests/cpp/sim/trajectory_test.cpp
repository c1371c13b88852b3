// The true trajectory: linear between waypoints, and with a blend a constant acceleration through
// each waypoint after the first, continuous in position, velocity and rotation rate; braking to a
// stop at the last waypoint.
#include "sim/trajectory.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace lps::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

Vehicle vehicle(std::vector<Waypoint> w, double blend_s) {
  Vehicle v;
  v.trajectory.waypoints = std::move(w);
  v.trajectory.blend_s = blend_s;
  return v;
}

Eigen::Vector3d position(const TrajectoryModel& m, double t) { return m.body_pose(t).position_m; }

Eigen::Vector3d velocity(const TrajectoryModel& m, double t, double dt = 1e-4) {
  return (position(m, t + dt) - position(m, t - dt)) / (2 * dt);
}

Eigen::Vector3d acceleration(const TrajectoryModel& m, double t, double dt = 1e-3) {
  return (position(m, t + dt) - 2 * position(m, t) + position(m, t - dt)) / (dt * dt);
}

// Body-frame rate, from R(t)^T R(t + dt).
Eigen::Vector3d rate(const TrajectoryModel& m, double t, double dt = 1e-4) {
  const Eigen::AngleAxisd d(m.body_pose(t - dt).R_world_body.transpose() *
                            m.body_pose(t + dt).R_world_body);
  return d.angle() * d.axis() / (2 * dt);
}

TEST(Trajectory, ABlendAcceleratesEvenlyThroughAWaypointAndIsTheLinearPathOutsideIt) {
  // 2 m/s along x for 10 s, then 1 m/s along y; blend 2 s.
  const std::vector<Waypoint> w = {
      {0, {0, 0, 0}, {0, 0, 0}}, {10, {20, 0, 0}, {0, 0, 0}}, {20, {20, 10, 0}, {0, 0, 0}}};
  const Vehicle v0 = vehicle(w, 0), v2 = vehicle(w, 2.0);  // the models keep references
  const TrajectoryModel linear(v0, {}, 1), blended(v2, {}, 1);
  for (const double t : {0.0, 3.0, 8.99, 11.01, 15.0, 18.9})
    EXPECT_NEAR((position(linear, t) - position(blended, t)).norm(), 0, 1e-12) << t;
  // Inside: (v_out - v_in) / 2 s = (-1, 0.5, 0) m/s^2, everywhere in the blend.
  for (const double t : {9.05, 9.5, 10.0, 10.7, 10.95})
    EXPECT_NEAR((acceleration(blended, t) - Eigen::Vector3d(-1, 0.5, 0)).norm(), 0, 1e-6) << t;
  // The velocity is continuous at the blend's ends and halfway at the waypoint.
  EXPECT_NEAR((velocity(blended, 9.0) - Eigen::Vector3d(2, 0, 0)).norm(), 0, 1e-3);
  EXPECT_NEAR((velocity(blended, 11.0) - Eigen::Vector3d(0, 1, 0)).norm(), 0, 1e-3);
  EXPECT_NEAR((velocity(blended, 10.0) - Eigen::Vector3d(1, 0.5, 0)).norm(), 0, 1e-6);
  // The corner is cut by (v_out - v_in) h / 4.
  EXPECT_NEAR((position(blended, 10.0) - Eigen::Vector3d(19.5, 0.25, 0)).norm(), 0, 1e-12);
  // Linear interpolation has the step instead.
  EXPECT_NEAR(acceleration(linear, 9.5).norm(), 0, 1e-6);
  EXPECT_NEAR((velocity(linear, 10.0 + 1e-3) - Eigen::Vector3d(0, 1, 0)).norm(), 0, 1e-6);
}

TEST(Trajectory, TheLastWaypointIsAStopBrakedOverTheBlend) {
  // The default pass: 200 m in 60 s, blend 2 s: 3.33 m/s braked at 1.67 m/s^2.
  const std::vector<Waypoint> w = {{0, {0, 80, 0}, {0, 0, 0}}, {60, {200, 80, 0}, {0, 0, 0}}};
  const Vehicle v2 = vehicle(w, 2.0);
  const TrajectoryModel m(v2, {}, 1);
  const double v = 200.0 / 60;
  // Moving at full speed from the first waypoint on: it is not blended.
  EXPECT_NEAR((velocity(m, 0.001) - Eigen::Vector3d(v, 0, 0)).norm(), 0, 1e-6);
  EXPECT_NEAR((velocity(m, 58.99) - Eigen::Vector3d(v, 0, 0)).norm(), 0, 1e-3);
  EXPECT_NEAR(acceleration(m, 60.2).x(), -v / 2, 1e-6);
  EXPECT_NEAR(velocity(m, 60.999).norm(), 0, 2e-3);
  // Stopped at the last waypoint's position, and held there.
  for (const double t : {61.0, 62.0, 600.0})
    EXPECT_NEAR((position(m, t) - Eigen::Vector3d(200, 80, 0)).norm(), 0, 1e-12) << t;
  // Where a constant deceleration from 59 s puts it.
  EXPECT_NEAR(position(m, 60.0).x(), 200 - v / 4, 1e-9);
}

TEST(Trajectory, ATurnsRateChangesEvenlyThroughTheBlend) {
  // The rolling-shutter scenario's turn: -15 -> 15 deg of yaw in 10 s, then straight; blend 2 s.
  const std::vector<Waypoint> w = {{0, {-30, 50, 0}, {0, 0, -15}},
                                   {10, {-10.2, 50, 0}, {0, 0, 15}},
                                   {100, {163.7, 96.6, 0}, {0, 0, 15}}};
  const Vehicle v0 = vehicle(w, 0), v2 = vehicle(w, 2.0);  // the models keep references
  const TrajectoryModel linear(v0, {}, 1), blended(v2, {}, 1);
  const double w_in = 3 * kDeg;  // rad/s about body z
  EXPECT_NEAR(rate(blended, 8.99).z(), w_in, 1e-6);
  EXPECT_NEAR(rate(blended, 9.5).z(), 0.75 * w_in, 1e-6);
  EXPECT_NEAR(rate(blended, 10.0).z(), 0.5 * w_in, 1e-6);
  EXPECT_NEAR(rate(blended, 10.5).z(), 0.25 * w_in, 1e-6);
  EXPECT_NEAR(rate(blended, 11.01).norm(), 0, 1e-9);
  EXPECT_NEAR(rate(linear, 9.5).z(), w_in, 1e-6);
  // Outside the blend the rotation is slerp's.
  for (const double t : {5.0, 8.99, 11.01, 50.0}) {
    const Eigen::Matrix3d d =
        linear.body_pose(t).R_world_body.transpose() * blended.body_pose(t).R_world_body;
    EXPECT_NEAR(Eigen::AngleAxisd(d).angle(), 0, 1e-9) << t;
  }
  // At the waypoint the yaw is short of its 15 deg by w_in h / 4.
  const Eigen::Matrix3d R = blended.body_pose(10.0).R_world_body;
  EXPECT_NEAR(std::atan2(R(1, 0), R(0, 0)), 15 * kDeg - w_in / 4, 1e-9);
}

}  // namespace
}  // namespace lps::sim
