// The drift monitor: see drift_monitor.hpp for the method.
#include "drift/drift_monitor.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace lps::drift {
namespace {

void require(bool ok, const char* key, double value, const char* what) {
  if (!ok)
    throw std::invalid_argument(std::string("drift.") + key + " = " + std::to_string(value) + ": " +
                                what);
}

double sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }

}  // namespace

void DriftConfig::validate() const {
  require(std::isfinite(time_constant_s) && time_constant_s >= 1 && time_constant_s <= 3600,
          "time_constant_s", time_constant_s, "must be 1..3600 s");
  require(residual_sigma_floor_rad > 0 && residual_sigma_floor_rad < 0.01,
          "residual_sigma_floor_deg", residual_sigma_floor_rad * 180 / M_PI,
          "must be > 0 and < 0.57 deg");
  require(max_residual_rad > 0 && max_residual_rad <= 0.2, "max_residual_deg",
          max_residual_rad * 180 / M_PI, "must be > 0 and <= 11.5 deg");
  require(max_sigma_rad > 0 && max_sigma_rad <= 0.2, "max_sigma_deg", max_sigma_rad * 180 / M_PI,
          "must be > 0 and <= 11.5 deg");
  require(min_rotation_rad >= 0 && min_rotation_rad < 0.2, "min_rotation_deg",
          min_rotation_rad * 180 / M_PI, "must be 0..11.5 deg");
  require(clear_rotation_rad >= 0 && clear_rotation_rad <= min_rotation_rad, "clear_rotation_deg",
          clear_rotation_rad * 180 / M_PI, "must be 0..min_rotation_deg (hysteresis)");
  require(std::isfinite(flag_chi2) && flag_chi2 > 0, "flag_chi2", flag_chi2, "must be > 0");
  require(clear_chi2 >= 0 && clear_chi2 <= flag_chi2, "clear_chi2", clear_chi2,
          "must be 0..flag_chi2 (hysteresis)");
  require(hold_s >= 0 && hold_s <= 600, "hold_s", hold_s, "must be 0..600 s");
  require(clear_hold_s >= 0 && clear_hold_s <= 3600, "clear_hold_s", clear_hold_s,
          "must be 0..3600 s");
  require(min_speed_mps >= 0 && min_speed_mps <= 50, "min_speed_mps", min_speed_mps,
          "must be 0..50 m/s");
  require(min_accumulated_s >= 0 && min_accumulated_s <= 3600, "min_accumulated_s",
          min_accumulated_s, "must be 0..3600 s");
  require(bins >= 1 && bins <= 64, "bins", bins, "must be 1..64");
}

std::string_view to_string(DriftState s) {
  switch (s) {
    case DriftState::kNotObservable:
      return "not_observable";
    case DriftState::kOk:
      return "ok";
    case DriftState::kFlagged:
      return "flagged";
  }
  return "?";
}

char drift_letter(DriftState s) {
  switch (s) {
    case DriftState::kNotObservable:
      return 'U';
    case DriftState::kOk:
      return 'O';
    case DriftState::kFlagged:
      return 'F';
  }
  return 'U';
}

DriftMonitor::DriftMonitor(std::span<const Mat3> R_body_camera, std::size_t beacons,
                           DriftConfig config)
    : config_(config), beacons_(beacons) {
  config_.validate();
  if (R_body_camera.empty()) throw std::invalid_argument("drift monitor: no cameras");
  if (R_body_camera.size() > static_cast<std::size_t>(kMaxCameras))
    throw std::invalid_argument("drift monitor: " + std::to_string(R_body_camera.size()) +
                                " cameras, at most " + std::to_string(kMaxCameras));
  cams_.resize(R_body_camera.size());
  for (std::size_t i = 0; i < cams_.size(); ++i) {
    cams_[i].R_body_camera = R_body_camera[i];
    cams_[i].bins.assign(static_cast<std::size_t>(config_.bins), {0.0, 0.0, 0.0});
  }
  slots_.resize(cams_.size() * std::max<std::size_t>(beacons_, 1));
  touched_.resize(slots_.size());
  reset();
}

void DriftMonitor::reset() noexcept {
  for (Cam& c : cams_) {
    for (auto& b : c.bins) b = {0.0, 0.0, 0.0};
    c.out = CameraDrift{};
  }
  for (std::size_t i = 0; i < touched_count_; ++i) slots_[touched_[i]] = Slot{};
  touched_count_ = 0;
  info_.setZero();
  eta_.setZero();
  rss_ = n_ = chi2_ = max_rel_ = 0;
  scale_ = 1;
  dof_ = 0;
  state_ = DriftState::kNotObservable;
  last_t_ns_ = -1;
  accumulated_s_ = exceed_s_ = below_s_ = 0;
}

bool DriftMonitor::add(std::size_t camera, std::size_t beacon, const Vec3& measured_body,
                       const Vec3& predicted_body_m, const Vec3& origin_body_m,
                       double sigma_rad) noexcept {
  if (camera >= cams_.size() || beacon >= beacons_) return false;
  if (!(sigma_rad > 0) || !std::isfinite(sigma_rad) || !measured_body.allFinite() ||
      !predicted_body_m.allFinite() || !origin_body_m.allFinite())
    return false;
  const double nm = measured_body.norm(), np = predicted_body_m.norm();
  if (!(nm > 0) || !(np > 0)) return false;
  const Vec3 u = predicted_body_m / np;
  Vec3 r = measured_body / nm - u;
  r -= u * u.dot(r);  // tangent to u (first order)
  if (r.norm() > config_.max_residual_rad) return false;
  const std::size_t k = camera * beacons_ + beacon;
  Slot& s = slots_[k];
  if (s.n == 0) {
    touched_[touched_count_++] = static_cast<std::uint32_t>(k);
    s.p = predicted_body_m;
    s.o = origin_body_m;
  }
  const double w = 1.0 / (sigma_rad * sigma_rad);
  s.sum_r += w * r;
  s.sum_w += w;
  ++s.n;
  return true;
}

bool DriftMonitor::accumulate_epoch(double f) noexcept {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat36 = Eigen::Matrix<double, 3, 6>;
  using Mat6N = Eigen::Matrix<double, 6, kN>;
  Mat6 hxx = Mat6::Zero();
  Mat6N hxd = Mat6N::Zero();
  MatN hdd = MatN::Zero();
  Vec6 gx = Vec6::Zero();
  VecN gd = VecN::Zero();
  double rss = 0;
  const double floor2 = config_.residual_sigma_floor_rad * config_.residual_sigma_floor_rad;
  for (std::size_t i = 0; i < touched_count_; ++i) {
    const Slot& s = slots_[touched_[i]];
    const int k = static_cast<int>(touched_[i] / beacons_);
    const Vec3 r = s.sum_r / s.sum_w;
    const double w = 1.0 / std::max(floor2, 1.0 / s.sum_w);
    const double range = s.p.norm();
    const Vec3 u = s.p / range;
    const Vec3 q = s.p + s.o;
    const Mat3 P = Mat3::Identity() - u * u.transpose();
    Mat3 qx, ux;
    qx << 0, -q.z(), q.y(), q.z(), 0, -q.x(), -q.y(), q.x(), 0;
    ux << 0, -u.z(), u.y(), u.z(), 0, -u.x(), -u.y(), u.x(), 0;
    Mat36 A;
    A.leftCols<3>() = -P / range;
    A.rightCols<3>() = P * qx / range;
    hxx += w * A.transpose() * A;
    hxd.middleCols<3>(3 * k) += w * A.transpose() * ux;
    hdd.block<3, 3>(3 * k, 3 * k) += w * ux.transpose() * ux;
    gx += w * A.transpose() * r;
    gd.segment<3>(3 * k) += w * ux.transpose() * r;
    rss += w * r.squaredNorm();
  }
  const Eigen::SelfAdjointEigenSolver<Mat6> es(hxx);
  if (es.info() != Eigen::Success || touched_count_ < 3 ||
      !(es.eigenvalues()[0] > 1e-9 * es.eigenvalues()[5]))
    return false;  // the pose is not determined by these views: nothing to learn
  const Mat6 hxx_inv = es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                       es.eigenvectors().transpose();
  info_ = f * info_ + (hdd - hxd.transpose() * hxx_inv * hxd);
  eta_ = f * eta_ + (gd - hxd.transpose() * hxx_inv * gx);
  rss_ = f * rss_ + std::max(0.0, rss - gx.dot(hxx_inv * gx));
  n_ = f * n_ + (2.0 * static_cast<double>(touched_count_) - 6.0);
  return true;
}

void DriftMonitor::close_epoch(std::int64_t t_ns, bool accumulate) noexcept {
  const double dt =
      last_t_ns_ >= 0 ? std::clamp(1e-9 * static_cast<double>(t_ns - last_t_ns_), 0.0, 1.0) : 0.0;
  last_t_ns_ = t_ns;
  bool acc = accumulate && config_.enabled && touched_count_ > 0;
  if (acc) {
    const double f = std::exp(-dt / config_.time_constant_s);
    acc = accumulate_epoch(f);
    if (acc) {
      constexpr double kHalfPi = M_PI / 2;
      for (Cam& c : cams_)
        for (auto& b : c.bins)
          for (double& v : b) v *= f;
      for (std::size_t i = 0; i < touched_count_; ++i) {
        const Slot& s = slots_[touched_[i]];
        Cam& c = cams_[touched_[i] / beacons_];
        const Vec3 r = s.sum_r / s.sum_w;
        ++c.out.views;
        const Vec3 pc = c.R_body_camera.transpose() * s.p;
        const Vec3 rc = c.R_body_camera.transpose() * r;
        const double az = std::atan2(pc.x(), pc.z());
        const int nb = config_.bins;
        const int b =
            std::clamp(static_cast<int>(std::floor((az + kHalfPi) / M_PI * nb)), 0, nb - 1);
        auto& bin = c.bins[static_cast<std::size_t>(b)];
        bin[0] += sign(rc.x());
        bin[1] += sign(rc.y());
        bin[2] += 1;
      }
      accumulated_s_ += dt;
    }
  }
  for (std::size_t i = 0; i < touched_count_; ++i) slots_[touched_[i]] = Slot{};
  touched_count_ = 0;
  if (!acc) return;  // nothing new: the state holds (parked, or no usable fix)

  solve();
  const bool can_see = dof_ > 0 && accumulated_s_ >= config_.min_accumulated_s;
  const bool exceeds =
      can_see && chi2_ >= config_.flag_chi2 && max_rel_ >= config_.min_rotation_rad;
  const bool below =
      dof_ == 0 || chi2_ < config_.clear_chi2 || max_rel_ < config_.clear_rotation_rad;
  exceed_s_ = exceeds ? exceed_s_ + dt : 0.0;
  below_s_ = below ? below_s_ + dt : 0.0;
  if (state_ == DriftState::kFlagged) {
    if (below_s_ >= config_.clear_hold_s)
      state_ = can_see ? DriftState::kOk : DriftState::kNotObservable;
  } else if (!can_see) {
    state_ = DriftState::kNotObservable;
  } else if (exceeds && exceed_s_ >= config_.hold_s) {
    state_ = DriftState::kFlagged;
    below_s_ = 0;
  } else {
    state_ = DriftState::kOk;
  }
}

void DriftMonitor::solve() noexcept {
  const Eigen::SelfAdjointEigenSolver<MatN> es(info_);
  VecN d = VecN::Zero();
  MatN cov = MatN::Zero();
  chi2_ = 0;
  dof_ = 0;
  max_rel_ = 0;
  for (Cam& c : cams_) c.out.dof = 0;
  if (es.info() != Eigen::Success) return;
  const VecN lam = es.eigenvalues();
  const MatN& V = es.eigenvectors();
  const double top = lam.maxCoeff();
  // The variance factor of the weighted fit: residual sum of squares after the fitted
  // rotations over its degrees of freedom, never below 1 (the sigmas say at least this much).
  double explained = 0;
  int fitted = 0;
  for (int i = 0; i < kN; ++i)
    if (lam[i] > 1e-12 * top && lam[i] > 0) {
      const double z = V.col(i).dot(eta_);
      explained += z * z / lam[i];
      ++fitted;
    }
  scale_ = std::max(1.0, (rss_ - explained) / std::max(1.0, n_ - fitted));
  const double max_var = config_.max_sigma_rad * config_.max_sigma_rad;
  for (int i = 0; i < kN; ++i) {
    if (!(lam[i] > 0) || scale_ / lam[i] > max_var) continue;
    const VecN v = V.col(i);
    const double z = v.dot(eta_);
    d += v * (z / lam[i]);
    chi2_ += z * z / lam[i] / scale_;
    cov += v * v.transpose() * (scale_ / lam[i]);
    ++dof_;
    for (std::size_t k = 0; k < cams_.size(); ++k)
      if (v.segment<3>(3 * static_cast<int>(k)).squaredNorm() > 0.05) ++cams_[k].out.dof;
  }
  for (std::size_t k = 0; k < cams_.size(); ++k) {
    CameraDrift& o = cams_[k].out;
    const int b = 3 * static_cast<int>(k);
    o.rotation_rad = d.segment<3>(b);
    for (int a = 0; a < 3; ++a) o.sigma_rad[a] = std::sqrt(std::max(0.0, cov(b + a, b + a)));
    double best = 0;
    for (const auto& bin : cams_[k].bins)
      if (bin[2] >= 20)
        best = std::max(best, std::max(std::abs(bin[0]), std::abs(bin[1])) / bin[2]);
    o.persistence = best;
  }
  for (std::size_t i = 0; i < cams_.size(); ++i)
    for (std::size_t j = i + 1; j < cams_.size(); ++j)
      if (cams_[i].out.views > 0 && cams_[j].out.views > 0)
        max_rel_ =
            std::max(max_rel_, (cams_[i].out.rotation_rad - cams_[j].out.rotation_rad).norm());
}

}  // namespace lps::drift
