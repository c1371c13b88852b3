// The vehicle's true pose over time (method in trajectory.hpp).
#include "sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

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

Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// The pose within the blend about waypoints w[i] (method in trajectory.hpp): u = t - t_i, h the
// blend's half width.
resect::Pose blended(const std::vector<Waypoint>& w, std::size_t i, double u, double h) {
  const Waypoint& a = w[i - 1];
  const Waypoint& m = w[i];
  const Eigen::Matrix3d Ra = rot_deg(a.rpy_deg), Rm = rot_deg(m.rpy_deg);
  const double dt_in = m.t_s - a.t_s;
  const Eigen::Vector3d v_in = (m.position_m - a.position_m) / dt_in;
  const Eigen::Vector3d w_in = log_so3(Ra.transpose() * Rm) / dt_in;
  Eigen::Vector3d v_out = Eigen::Vector3d::Zero(), w_out = Eigen::Vector3d::Zero();
  if (i + 1 < w.size()) {
    const Waypoint& b = w[i + 1];
    const double dt_out = b.t_s - m.t_s;
    v_out = (b.position_m - m.position_m) / dt_out;
    w_out = log_so3(Rm.transpose() * rot_deg(b.rpy_deg)) / dt_out;
  }
  const double k_out = (u + h) * (u + h) / (4 * h), k_in = (u - h) * (u - h) / (4 * h);
  resect::Pose pose;
  pose.position_m = m.position_m + k_out * v_out - k_in * v_in;
  pose.R_world_body = Rm * exp_so3(k_out * w_out - k_in * w_in);
  return pose;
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
  const double h = 0.5 * traj_.blend_s;
  // The first waypoint whose time is after t - h (so t < t_w + h): if also t > t_w - h, t lies
  // within its blend (blends do not overlap: only this waypoint's can hold t).
  const auto next = std::upper_bound(w.begin(), w.end(), t_s - h,
                                     [](double v, const Waypoint& p) { return v < p.t_s; });
  const bool in_blend = h > 0 && next != w.end() && next != w.begin() && t_s > next->t_s - h;
  if (in_blend) {
    pose = blended(w, static_cast<std::size_t>(next - w.begin()), t_s - next->t_s, h);
  } else if (w.size() == 1 || t_s <= w.front().t_s) {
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
