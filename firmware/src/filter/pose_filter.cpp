// Constant-velocity error-state EKF over T_world_body (method: pose_filter.hpp).
#include "filter/pose_filter.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "resect/estimator.hpp"

namespace lps::filter {
namespace {

using resect::Mat3;
using resect::Mat6;
using resect::Vec3;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6x12 = Eigen::Matrix<double, 6, 12>;
using Mat12x6 = Eigen::Matrix<double, 12, 6>;

// Error-state block offsets.
constexpr int kP = 0, kV = 3, kTheta = 6, kOmega = 9;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// exp([phi]x), Rodrigues; Taylor terms below 1e-4 rad keep it exact to rounding.
Mat3 so3_exp(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  const Mat3 k = skew(phi);
  double a, b;  // sin(t)/t, (1 - cos(t))/t^2
  if (t2 < 1e-8) {
    a = 1.0 - t2 / 6.0;
    b = 0.5 - t2 / 24.0;
  } else {
    const double t = std::sqrt(t2);
    a = std::sin(t) / t;
    b = (1.0 - std::cos(t)) / t2;
  }
  return Mat3::Identity() + a * k + b * k * k;
}

// log of a rotation as a rotation vector, through the quaternion (well-conditioned up to pi).
Vec3 so3_log(const Mat3& r) {
  Eigen::Quaterniond q(r);
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double n = q.vec().norm();
  if (n < 1e-9) return (2.0 / q.w()) * q.vec();
  return (2.0 * std::atan2(n, q.w()) / n) * q.vec();
}

// Right Jacobian of SO(3): exp(phi + d) ~= exp(phi) exp(Jr(phi) d).
Mat3 so3_right_jacobian(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  const Mat3 k = skew(phi);
  double a, b;  // (1 - cos(t))/t^2, (t - sin(t))/t^3
  if (t2 < 1e-8) {
    a = 0.5 - t2 / 24.0;
    b = 1.0 / 6.0 - t2 / 120.0;
  } else {
    const double t = std::sqrt(t2);
    a = (1.0 - std::cos(t)) / t2;
    b = (t - std::sin(t)) / (t2 * t);
  }
  return Mat3::Identity() - a * k + b * k * k;
}

// Exact discrete noise of a double integrator driven by white noise of spectral density q.
void add_integrator_noise(Mat12* p, int x, int xdot, int axis, double q, double dt) {
  const double dt2 = dt * dt;
  (*p)(x + axis, x + axis) += q * dt2 * dt / 3.0;
  (*p)(x + axis, xdot + axis) += q * dt2 / 2.0;
  (*p)(xdot + axis, x + axis) += q * dt2 / 2.0;
  (*p)(xdot + axis, xdot + axis) += q * dt;
}

// The constant-velocity model over dt seconds (dt >= 0), state and covariance.
void propagate(const ProcessNoise& c, double dt, FilterState* s) {
  if (dt <= 0) return;
  const Vec3 phi = s->angular_rate_body_rps * dt;
  const Mat3 step = so3_exp(phi);
  Mat12 f = Mat12::Identity();
  f.block<3, 3>(kP, kV) = Mat3::Identity() * dt;
  f.block<3, 3>(kTheta, kTheta) = step.transpose();
  f.block<3, 3>(kTheta, kOmega) = so3_right_jacobian(phi) * dt;

  s->pose.position_m += s->velocity_world_mps * dt;
  s->pose.R_world_body = s->pose.R_world_body * step;
  Mat12 p = f * s->covariance * f.transpose();
  for (int i = 0; i < 3; ++i) {
    add_integrator_noise(&p, kP, kV, i, i < 2 ? c.horizontal : c.vertical, dt);
    add_integrator_noise(&p, kTheta, kOmega, i, c.angular, dt);
  }
  s->covariance = 0.5 * (p + p.transpose());
}

double seconds(std::int64_t dt_ns) { return static_cast<double>(dt_ns) * 1e-9; }

// The weighted mean of n states (weights w summing to 1) with the spread of their means in its
// covariance; attitudes as rotation vectors about in[ref]'s, so out's error state lives in the
// tangent space of the mean attitude (the models' attitudes differ by ~1e-4 rad: their
// covariances are added without transport). t_ns, age and coasting are in[ref]'s.
void mix(const FilterState* in, const double* w, int n, int ref, FilterState* out) {
  const Mat3& r_ref = in[ref].pose.R_world_body;
  Vec12 d[2];
  Vec12 mean = Vec12::Zero();
  for (int i = 0; i < n; ++i) {
    d[i].segment<3>(kP) = in[i].pose.position_m;
    d[i].segment<3>(kV) = in[i].velocity_world_mps;
    d[i].segment<3>(kTheta) = so3_log(r_ref.transpose() * in[i].pose.R_world_body);
    d[i].segment<3>(kOmega) = in[i].angular_rate_body_rps;
    mean += w[i] * d[i];
  }
  Mat12 p = Mat12::Zero();
  for (int i = 0; i < n; ++i) {
    const Vec12 e = d[i] - mean;
    p += w[i] * (in[i].covariance + e * e.transpose());
  }
  const FilterState& base = in[ref];
  out->t_ns = base.t_ns;
  out->age_s = base.age_s;
  out->coasting = base.coasting;
  out->pose.position_m = mean.segment<3>(kP);
  out->velocity_world_mps = mean.segment<3>(kV);
  out->pose.R_world_body =
      Eigen::Quaterniond(r_ref * so3_exp(mean.segment<3>(kTheta))).normalized().toRotationMatrix();
  out->angular_rate_body_rps = mean.segment<3>(kOmega);
  out->covariance = 0.5 * (p + p.transpose());
}

// The Kalman correction of a 6-row linear measurement h of the error state (pht = P h^T, the
// innovation y and its covariance's factor s_llt = LLT(h P h^T + noise)): Joseph-form covariance,
// the error injected into the state, and the attitude error re-expressed about the corrected
// attitude, e_new = Jr(dtheta) e.
void correct(const Mat6x12& h, const Mat12x6& pht, const Mat6& noise, const Eigen::LLT<Mat6>& s_llt,
             const Vec6& y, FilterState* s) {
  const Mat12x6 k = s_llt.solve(pht.transpose()).transpose();
  const Vec12 dx = k * y;
  const Mat12 ikh = Mat12::Identity() - k * h;
  Mat12 p = ikh * s->covariance * ikh.transpose() + k * noise * k.transpose();
  s->pose.position_m += dx.segment<3>(kP);
  s->velocity_world_mps += dx.segment<3>(kV);
  const Vec3 dtheta = dx.segment<3>(kTheta);
  s->pose.R_world_body =
      Eigen::Quaterniond(s->pose.R_world_body * so3_exp(dtheta)).normalized().toRotationMatrix();
  s->angular_rate_body_rps += dx.segment<3>(kOmega);
  const Mat3 g = so3_right_jacobian(dtheta);
  p.middleRows<3>(kTheta) = g * p.middleRows<3>(kTheta);
  p.middleCols<3>(kTheta) = p.middleCols<3>(kTheta) * g.transpose();
  s->covariance = 0.5 * (p + p.transpose());
}

bool is_rotation(const Mat3& r) {
  return (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-6 && r.determinant() > 0;
}

[[noreturn]] void bad_field(const char* field, double value, const char* hint) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  throw std::invalid_argument(std::string("filter config ") + field + " = " + buf + ": " + hint);
}

// The position block of out's covariance raised to at least floor's (the positive part of their
// difference added: the covariance stays positive definite, the rest of it unchanged).
void floor_position_covariance(const Mat12& floor, FilterState* out) {
  const Mat3 d = floor.block<3, 3>(kP, kP) - out->covariance.block<3, 3>(kP, kP);
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(0.5 * (d + d.transpose()));
  const Vec3 lambda = eig.eigenvalues().cwiseMax(0.0);
  if (lambda.maxCoeff() <= 0) return;
  out->covariance.block<3, 3>(kP, kP) +=
      eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
}

}  // namespace

void FilterConfig::validate() const {
  const auto psd = [](const char* field, double v) {
    if (!(v >= 0 && std::isfinite(v))) bad_field(field, v, "need a finite spectral density >= 0");
  };
  psd("accel_psd_horizontal", accel_psd_horizontal);
  psd("accel_psd_vertical", accel_psd_vertical);
  psd("angular_accel_psd", angular_accel_psd);
  if (!(max_coast_s > 0 && max_coast_s <= 60))
    bad_field("max_coast_s", max_coast_s, "need 0 < s <= 60 (seconds of prediction without a fix)");
  if (!(gate_probability >= 1e-12 && gate_probability <= 0.5))
    bad_field("gate_probability", gate_probability,
              "need 1e-12 <= p <= 0.5 (the fraction of good fixes the gate may reject)");
  if (reinit_after_rejections < 1)
    bad_field("reinit_after_rejections", reinit_after_rejections, "need at least 1");
  if (!(init_velocity_sigma_mps > 0 && std::isfinite(init_velocity_sigma_mps)))
    bad_field("init_velocity_sigma_mps", init_velocity_sigma_mps, "need a finite sigma > 0");
  if (!(init_rate_sigma_rps > 0 && std::isfinite(init_rate_sigma_rps)))
    bad_field("init_rate_sigma_rps", init_rate_sigma_rps, "need a finite sigma > 0");
  if (!(quiet_accel_psd_horizontal == 0 ||
        (quiet_accel_psd_horizontal > 0 && quiet_accel_psd_horizontal < accel_psd_horizontal)))
    bad_field("quiet_accel_psd_horizontal", quiet_accel_psd_horizontal,
              "need 0 (one model) or a density above 0 and below accel_psd_horizontal");
  if (!(quiet_mean_duration_s > 0 && quiet_mean_duration_s <= 1e6))
    bad_field("quiet_mean_duration_s", quiet_mean_duration_s, "need 0 < s <= 1e6");
  if (!(manoeuvre_mean_duration_s > 0 && manoeuvre_mean_duration_s <= 1e6))
    bad_field("manoeuvre_mean_duration_s", manoeuvre_mean_duration_s, "need 0 < s <= 1e6");
}

std::string_view to_string(UpdateResult result) {
  switch (result) {
    case UpdateResult::kInitialized:
      return "initialized";
    case UpdateResult::kAccepted:
      return "accepted";
    case UpdateResult::kGated:
      return "gated";
    case UpdateResult::kReinitialized:
      return "reinitialized";
    case UpdateResult::kInvalid:
      return "invalid";
  }
  return "unknown";
}

resect::Vec3 FilterState::position_sigma_m() const {
  return covariance.diagonal().head<3>().cwiseMax(0.0).cwiseSqrt();
}

resect::Mat6 FilterState::pose_covariance() const {
  Mat6 c;
  c.block<3, 3>(0, 0) = covariance.block<3, 3>(kP, kP);
  c.block<3, 3>(0, 3) = covariance.block<3, 3>(kP, kTheta);
  c.block<3, 3>(3, 0) = covariance.block<3, 3>(kTheta, kP);
  c.block<3, 3>(3, 3) = covariance.block<3, 3>(kTheta, kTheta);
  return c;
}

PoseFilter::PoseFilter(FilterConfig config) : config_(config) {
  config_.validate();
  gate_threshold_ = resect::chi2_quantile_upper(6, config_.gate_probability);
  max_coast_ns_ = std::llround(config_.max_coast_s * 1e9);
  modes_ = config_.quiet_accel_psd_horizontal > 0 ? 2 : 1;
  noise_[0] = {config_.accel_psd_horizontal, config_.accel_psd_vertical, config_.angular_accel_psd};
  noise_[kQuiet] = noise_[0];
  noise_[kQuiet].horizontal = config_.quiet_accel_psd_horizontal;
}

double PoseFilter::stationary_quiet_probability() const noexcept {
  // Rates a (quiet -> manoeuvring) and b (back): the chain spends b / (a + b) of its time quiet.
  const double a = 1.0 / config_.quiet_mean_duration_s;
  const double b = 1.0 / config_.manoeuvre_mean_duration_s;
  return b / (a + b);
}

void PoseFilter::transition(double dt, double p[kMaxModes][kMaxModes]) const noexcept {
  const double a = 1.0 / config_.quiet_mean_duration_s;
  const double b = 1.0 / config_.manoeuvre_mean_duration_s;
  const double decay = std::exp(-(a + b) * std::max(dt, 0.0));
  const double pi_quiet = stationary_quiet_probability(), pi_manoeuvre = 1.0 - pi_quiet;
  p[kQuiet][kQuiet] = pi_quiet + pi_manoeuvre * decay;
  p[kQuiet][0] = 1.0 - p[kQuiet][kQuiet];
  p[0][0] = pi_manoeuvre + pi_quiet * decay;
  p[0][kQuiet] = 1.0 - p[0][0];
}

void PoseFilter::combine_modes() noexcept {
  if (modes_ == 1) {
    state_ = mode_[0];
    return;
  }
  const int ref = probability_[kQuiet] >= probability_[0] ? kQuiet : 0;
  mix(mode_, probability_, modes_, ref, &state_);
  floor_position_covariance(mode_[0].covariance, &state_);
  state_.quiet_probability = probability_[kQuiet];
}

void PoseFilter::reset() {
  initialized_ = false;
  state_ = FilterState{};
  for (FilterState& m : mode_) m = FilterState{};
  probability_[0] = 1;
  probability_[kQuiet] = 0;
  last_fix_t_ns_ = 0;
  consecutive_rejections_ = 0;
  last_nis_ = 0;
}

void PoseFilter::initialize(const PoseMeasurement& m) {
  FilterState s;
  s.t_ns = m.t_ns;
  s.pose = m.pose;
  const Mat6 c = 0.5 * (m.covariance + m.covariance.transpose());
  s.covariance.setZero();
  s.covariance.block<3, 3>(kP, kP) = c.block<3, 3>(0, 0);
  s.covariance.block<3, 3>(kP, kTheta) = c.block<3, 3>(0, 3);
  s.covariance.block<3, 3>(kTheta, kP) = c.block<3, 3>(3, 0);
  s.covariance.block<3, 3>(kTheta, kTheta) = c.block<3, 3>(3, 3);
  const double sv2 = config_.init_velocity_sigma_mps * config_.init_velocity_sigma_mps;
  const double sw2 = config_.init_rate_sigma_rps * config_.init_rate_sigma_rps;
  s.covariance.block<3, 3>(kV, kV) = Mat3::Identity() * sv2;
  s.covariance.block<3, 3>(kOmega, kOmega) = Mat3::Identity() * sw2;
  if (m.has_motion) {
    const Mat6 cm = 0.5 * (m.motion_covariance + m.motion_covariance.transpose());
    s.velocity_world_mps = m.velocity_world_mps;
    s.angular_rate_body_rps = m.angular_rate_body_rps;
    s.covariance.block<3, 3>(kV, kV) = cm.block<3, 3>(0, 0);
    s.covariance.block<3, 3>(kV, kOmega) = cm.block<3, 3>(0, 3);
    s.covariance.block<3, 3>(kOmega, kV) = cm.block<3, 3>(3, 0);
    s.covariance.block<3, 3>(kOmega, kOmega) = cm.block<3, 3>(3, 3);
  }
  for (int j = 0; j < modes_; ++j) mode_[j] = s;
  // The models start at the chain's stationary probabilities.
  probability_[kQuiet] = modes_ == 2 ? stationary_quiet_probability() : 0.0;
  probability_[0] = 1.0 - probability_[kQuiet];
  combine_modes();
  initialized_ = true;
  last_fix_t_ns_ = m.t_ns;
  consecutive_rejections_ = 0;
  last_nis_ = 0;
}

void PoseFilter::fuse_motion(const PoseMeasurement& m, FilterState* s) const noexcept {
  // A second, sequential update on [velocity, omega] (taken as independent of the pose's noise:
  // lpsd's rates are the slopes of lines whose values at the fix's time are the pose's bearings,
  // nearly uncorrelated about their mean time). Gated on its own; a gated motion is left out.
  Vec6 y;
  y.head<3>() = m.velocity_world_mps - s->velocity_world_mps;
  y.tail<3>() = m.angular_rate_body_rps - s->angular_rate_body_rps;
  Mat6x12 h = Mat6x12::Zero();
  h.block<3, 3>(0, kV).setIdentity();
  h.block<3, 3>(3, kOmega).setIdentity();
  const Mat6 noise = 0.5 * (m.motion_covariance + m.motion_covariance.transpose());
  const Mat12x6 pht = s->covariance * h.transpose();
  const Eigen::LLT<Mat6> s_llt(h * pht + noise);
  if (s_llt.info() != Eigen::Success) return;
  if (!(y.dot(s_llt.solve(y)) <= gate_threshold_)) return;
  correct(h, pht, noise, s_llt, y, s);
}

UpdateResult PoseFilter::update(const PoseMeasurement& m) noexcept {
  const Mat3& r_meas = m.pose.R_world_body;
  if (!m.pose.position_m.allFinite() || !r_meas.allFinite() || !m.covariance.allFinite() ||
      !is_rotation(r_meas))
    return UpdateResult::kInvalid;
  const Mat6 noise = 0.5 * (m.covariance + m.covariance.transpose());
  const Eigen::LLT<Mat6> noise_llt(noise);
  if (noise_llt.info() != Eigen::Success) return UpdateResult::kInvalid;
  if (m.has_motion) {
    const Mat6 motion_noise = 0.5 * (m.motion_covariance + m.motion_covariance.transpose());
    if (!m.velocity_world_mps.allFinite() || !m.angular_rate_body_rps.allFinite() ||
        !motion_noise.allFinite() || Eigen::LLT<Mat6>(motion_noise).info() != Eigen::Success)
      return UpdateResult::kInvalid;
  }

  if (!initialized_) {
    initialize(m);
    return UpdateResult::kInitialized;
  }
  if (m.t_ns < last_fix_t_ns_) return UpdateResult::kInvalid;
  if (m.t_ns - state_.t_ns > max_coast_ns_ ||
      consecutive_rejections_ >= config_.reinit_after_rejections) {
    // Keep the last velocity and rate as the new state's (uncertain: the init sigmas) mean: a
    // vehicle's motion changes little over a dropout, and the motion compensation of the
    // next epochs uses it (zero would bias every fix along track by v x half an epoch).
    const Vec3 v = state_.velocity_world_mps, w = state_.angular_rate_body_rps;
    initialize(m);
    if (config_.keep_motion_on_reinit && !m.has_motion) {
      for (int j = 0; j < modes_; ++j) {
        mode_[j].velocity_world_mps = v;
        mode_[j].angular_rate_body_rps = w;
      }
      combine_modes();
    }
    return UpdateResult::kReinitialized;
  }

  // Mixing (one model: the identity): model j starts from the chain-weighted mean of the models.
  const double dt = seconds(m.t_ns - state_.t_ns);
  double p[kMaxModes][kMaxModes];
  double c[kMaxModes] = {1, 0};
  FilterState s[kMaxModes];
  if (modes_ == 1) {
    s[0] = mode_[0];
  } else {
    transition(dt, p);
    for (int j = 0; j < modes_; ++j) {
      double w[kMaxModes];
      c[j] = 0;
      for (int i = 0; i < modes_; ++i) c[j] += p[i][j] * probability_[i];
      for (int i = 0; i < modes_; ++i) w[i] = p[i][j] * probability_[i] / c[j];
      mix(mode_, w, modes_, j, &s[j]);
    }
  }

  Mat6x12 h = Mat6x12::Zero();
  h.block<3, 3>(0, kP).setIdentity();
  h.block<3, 3>(3, kTheta).setIdentity();
  Vec6 y[kMaxModes];
  Mat12x6 pht[kMaxModes];
  Eigen::LLT<Mat6> s_llt[kMaxModes];
  double nis[kMaxModes], log_likelihood[kMaxModes];
  double best_nis = std::numeric_limits<double>::infinity();
  for (int j = 0; j < modes_; ++j) {
    propagate(noise_[j], dt, &s[j]);
    y[j].head<3>() = m.pose.position_m - s[j].pose.position_m;
    y[j].tail<3>() = so3_log(s[j].pose.R_world_body.transpose() * r_meas);
    pht[j] = s[j].covariance * h.transpose();
    s_llt[j].compute(h * pht[j] + noise);
    if (s_llt[j].info() != Eigen::Success) return UpdateResult::kInvalid;
    nis[j] = y[j].dot(s_llt[j].solve(y[j]));
    // log N(y; 0, S) up to the constant: -(nis + log det S) / 2.
    const Vec6 l = s_llt[j].matrixLLT().diagonal();
    log_likelihood[j] = -0.5 * nis[j] - l.array().log().sum();
    best_nis = std::min(best_nis, nis[j]);
  }
  last_fix_t_ns_ = m.t_ns;
  last_nis_ = best_nis;
  if (!(best_nis <= gate_threshold_)) {
    ++consecutive_rejections_;
    return UpdateResult::kGated;
  }

  double top = -std::numeric_limits<double>::infinity();
  for (int j = 0; j < modes_; ++j) top = std::max(top, log_likelihood[j]);
  double total = 0;
  for (int j = 0; j < modes_; ++j) {
    correct(h, pht[j], noise, s_llt[j], y[j], &s[j]);
    if (m.has_motion) fuse_motion(m, &s[j]);
    s[j].t_ns = m.t_ns;
    s[j].age_s = 0;
    s[j].coasting = false;
    mode_[j] = s[j];
    probability_[j] = c[j] * std::exp(log_likelihood[j] - top);
    total += probability_[j];
  }
  // Normalised, and kept off 0 and 1: a model that has become certain would never hand over.
  for (int j = 0; j < modes_; ++j)
    probability_[j] = modes_ == 1 ? 1.0 : std::clamp(probability_[j] / total, 1e-9, 1.0 - 1e-9);
  combine_modes();
  consecutive_rejections_ = 0;
  return UpdateResult::kAccepted;
}

FilterState PoseFilter::predicted(std::int64_t t_ns) const noexcept {
  const double dt = seconds(t_ns - state_.t_ns);
  FilterState s[kMaxModes];
  for (int j = 0; j < modes_; ++j) {
    s[j] = mode_[j];
    propagate(noise_[j], dt, &s[j]);
  }
  FilterState out;
  if (modes_ == 1) {
    out = s[0];
  } else {
    double p[kMaxModes][kMaxModes];
    transition(dt, p);
    double w[kMaxModes] = {0, 0};
    for (int j = 0; j < modes_; ++j)
      for (int i = 0; i < modes_; ++i) w[j] += p[i][j] * probability_[i];
    mix(s, w, modes_, w[kQuiet] >= w[0] ? kQuiet : 0, &out);
    floor_position_covariance(s[0].covariance, &out);
    out.quiet_probability = w[kQuiet];
  }
  out.t_ns = t_ns;
  out.age_s = dt;
  return out;
}

std::optional<FilterState> PoseFilter::extrapolate(std::int64_t t_ns) const noexcept {
  if (!initialized_ || t_ns < state_.t_ns) return std::nullopt;
  FilterState s = predicted(t_ns);
  s.coasting = true;
  return s;
}

std::optional<FilterState> PoseFilter::predict(std::int64_t t_ns) const noexcept {
  if (!initialized_ || t_ns < state_.t_ns || t_ns - state_.t_ns > max_coast_ns_)
    return std::nullopt;
  FilterState s = predicted(t_ns);
  s.coasting = t_ns > state_.t_ns;
  return s;
}

}  // namespace lps::filter
