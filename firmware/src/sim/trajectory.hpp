// The vehicle's true pose over time: waypoints interpolated (or held), plus vibration.
//
// Method: position linear between waypoints, rotation by quaternion slerp, clamped before the
// first and after the last waypoint; in "hold" mode each pose holds until the next waypoint.
// With a blend (trajectory.blend_s = b > 0) the path near each waypoint w after the first is the
// linear path averaged over a window of width b: within |t - t_w| < b/2, with u = t - t_w, h =
// b/2 and the segments' velocities v_in, v_out (v_out = 0 at the last waypoint, where the pose
// then holds), p = p_w + (v_out (u + h)^2 - v_in (u - h)^2) / (4h): the velocity goes from v_in
// to v_out at the constant acceleration (v_out - v_in) / b, continuous in position and velocity.
// The rotation does the same in the waypoint's tangent space: each segment turns at a constant
// body rate w = log(R_a^T R_b) / dt (what slerp does), and R = R_w exp(the same average of the
// rates). The vehicle is moving at its first waypoint (an observation starts mid-pass), so that
// one is not blended; blends do not overlap (the loader refuses b longer than a segment).
// Vibration is a small body-frame rotation and translation, a sum of two sinusoids per axis
// (the given frequency and 2.37 times it at half amplitude) with seeded phases: R = R_path
// exp([dtheta]x), p = p_path + R_path dp. A vehicle.mount_error for this camera turns its
// mount from its start time on: R_body_camera = exp([r]x) R_body_camera (scenario.hpp).
#pragma once

#include <array>
#include <cstdint>

#include "resect/geometry.hpp"
#include "sim/scenario.hpp"

namespace lps::sim {

class TrajectoryModel {
 public:
  TrajectoryModel(const Vehicle& vehicle, const Vibration& vibration, std::uint64_t seed);

  // T_world_body at simulation time t (seconds), vibration included.
  resect::Pose body_pose(double t_s) const;
  // The camera's pose: R_world_camera and the projection centre in the world.
  void camera_pose(double t_s, Eigen::Matrix3d* R_world_camera, Eigen::Vector3d* center_m) const;

 private:
  const Trajectory& traj_;
  Vibration vib_;
  Eigen::Matrix3d R_body_camera_;
  Eigen::Matrix3d R_body_camera_bumped_;  // after mount_error's start (same when none)
  double bump_start_s_ = 1e300;
  Eigen::Vector3d t_body_camera_;
  std::array<double, 12> phase_{};
  bool vibrates_ = false;
};

}  // namespace lps::sim
