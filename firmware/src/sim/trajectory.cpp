// The vehicle's true pose over time (method in trajectory.hpp).
#include "sim/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "sim/noise.hpp"

namespace lps::sim {
namespace {
constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d rot_deg(const Eigen::Vector3d& rpy_deg) {
  return resect::rotation_from_rpy({rpy_deg.x() * kDeg, rpy_deg.y() * kDeg, rpy_deg.z() * kDeg});
}

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}
}  // namespace

TrajectoryModel::TrajectoryModel(const Vehicle& vehicle, const Vibration& vibration,
                                 std::uint64_t seed)
    : traj_(vehicle.trajectory),
      vib_(vibration),
      R_body_camera_(mount_rotation(vehicle.camera_rpy_deg)),
      R_body_camera_bumped_(R_body_camera_),
      t_body_camera_(vehicle.camera_position_m) {
  if (const auto& e = vehicle.mount_error;
      e && (e->camera.empty() || e->camera == vehicle.camera_name)) {
    R_body_camera_bumped_ = exp_so3(e->rotation_deg * kDeg) * R_body_camera_;
    bump_start_s_ = e->start_s;
  }
  std::uint64_t x = seed ^ 0x7669627261746533ull;
  for (auto& p : phase_) p = 2 * M_PI * static_cast<double>(splitmix64(x) >> 11) * 0x1.0p-53;
  vibrates_ = vib_.amplitude_deg.norm() > 0 || vib_.translation_m.norm() > 0;
}

resect::Pose TrajectoryModel::body_pose(double t_s) const {
  const auto& w = traj_.waypoints;
  resect::Pose pose;
  if (w.size() == 1 || t_s <= w.front().t_s) {
    pose.R_world_body = rot_deg(w.front().rpy_deg);
    pose.position_m = w.front().position_m;
  } else if (t_s >= w.back().t_s) {
    pose.R_world_body = rot_deg(w.back().rpy_deg);
    pose.position_m = w.back().position_m;
  } else {
    const auto it = std::upper_bound(w.begin(), w.end(), t_s,
                                     [](double v, const Waypoint& p) { return v < p.t_s; });
    const Waypoint& b = *it;
    const Waypoint& a = *(it - 1);
    if (traj_.hold) {
      pose.R_world_body = rot_deg(a.rpy_deg);
      pose.position_m = a.position_m;
    } else {
      const double f = (t_s - a.t_s) / (b.t_s - a.t_s);
      pose.position_m = a.position_m + f * (b.position_m - a.position_m);
      const Eigen::Quaterniond qa(rot_deg(a.rpy_deg)), qb(rot_deg(b.rpy_deg));
      pose.R_world_body = qa.slerp(f, qb).toRotationMatrix();
    }
  }
  if (vibrates_) {
    const double wt = 2 * M_PI * vib_.frequency_hz * t_s;
    Eigen::Vector3d dtheta, dp;
    for (int i = 0; i < 3; ++i) {
      const double s = std::sin(wt + phase_[i]) + 0.5 * std::sin(2.37 * wt + phase_[3 + i]);
      const double u = std::sin(wt + phase_[6 + i]) + 0.5 * std::sin(2.37 * wt + phase_[9 + i]);
      dtheta[i] = vib_.amplitude_deg[i] * kDeg * s;
      dp[i] = vib_.translation_m[i] * u;
    }
    pose.position_m += pose.R_world_body * dp;
    pose.R_world_body = pose.R_world_body * exp_so3(dtheta);
  }
  return pose;
}

void TrajectoryModel::camera_pose(double t_s, Eigen::Matrix3d* R_world_camera,
                                  Eigen::Vector3d* center_m) const {
  const resect::Pose b = body_pose(t_s);
  *R_world_camera =
      b.R_world_body * (t_s >= bump_start_s_ ? R_body_camera_bumped_ : R_body_camera_);
  *center_m = b.position_m + b.R_world_body * t_body_camera_;
}

}  // namespace lps::sim
