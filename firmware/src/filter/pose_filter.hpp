// The pose filter of lpsd: smooths resection fixes, bridges short dropouts, gates outliers.
//
// Method: an error-state (multiplicative) extended Kalman filter over a constant-velocity model
// of T_world_body. Nominal state: position p and velocity v (world ENU, m, m/s), attitude
// R = R_world_body, angular rate w (body FLU, rad/s). Error state, 12-vector:
// [dp (world), dv (world), dtheta (body), dw (body)] with R_true = R * exp([dtheta]x), the
// convention of resect::Estimate's covariance (docs/conventions.md).
// Propagation over dt: p += v dt, R <- R exp([w dt]x), v and w constant. Each axis of the
// acceleration (world east, north, up) and of the angular acceleration (body x, y, z) is white
// noise of spectral density q; the exact discrete process noise of the resulting
// double integrator is q [dt^3/3, dt^2/2; dt^2/2, dt]. The attitude error propagates with
// exp(-[w dt]x) and picks up the rate error through the right Jacobian Jr(w dt) dt.
// Measurement: a resection fix (pose + 6x6 covariance of [p (world), dtheta (body)]). Innovation
// [p_meas - p_pred; log(R_pred^T R_meas)], Jacobian [I 0 0 0; 0 0 I 0] (first order in the
// attitude error); the normalised innovation squared (NIS) is gated by the chi-square(6) quantile
// of 1 - gate_probability. Joseph-form covariance update, symmetrised; after the error is
// injected (R <- R exp([dtheta]x)) the attitude covariance is moved to the new tangent space by
// Jr(dtheta).
// Assumptions: fixes are unbiased with the covariance they carry, errors independent between
// fixes (resection solves each frame alone); the vehicle's acceleration is small against the
// white-noise model over a 0.1 s step (a tractor turning at 3 m/s on a 20 m radius, 0.45 m/s^2,
// lags by under a centimetre); the body axes turn little within one step (the angular noise is
// integrated in the axes at the step's start); timestamps are CLOCK_MONOTONIC ns, one clock.
// Interacting multiple models (IMM; Blom and Bar-Shalom 1988, Bar-Shalom, Li and Kirubarajan,
// "Estimation with Applications to Tracking and Navigation", 11.6), when
// quiet_accel_psd_horizontal > 0: a second constant-velocity model with that east/north
// acceleration density runs beside the one above. The first (manoeuvring) follows braking and
// turning; the quiet one is a vehicle holding its speed and heading on a pass, and averages its
// fixes over seconds instead of a few tenths. Which one the vehicle follows is a two-state
// continuous-time Markov chain with mean stays quiet_mean_duration_s and manoeuvre_mean_duration_s
// (the exact transition matrix over each step). Each fix: the models' states are mixed by the chain
// (weighted means, covariances with their spread; attitudes as rotation vectors about the target
// model's attitude), propagated with their own noise and corrected; the fix's Gaussian
// likelihood under each model's innovation updates the mode probabilities. The gate passes a fix
// that either model accepts (the manoeuvring model's wider prediction is what admits a braking
// vehicle's fixes). Outputs are the probability-weighted combination (with the spread), except
// that the position block of their covariance is never below the manoeuvring model's: a
// manoeuvre shows first in the innovation of its first fix, and until the probabilities have
// moved the quiet model's sigma understates the lag it starts (one camera, braking at 1.7 m/s^2
// from a steady pass: 1.9 cm off at sigma 0.5 cm). The attitude covariances of the models are
// taken in each other's tangent spaces without transport (their attitudes differ by the noise of
// a few fixes, ~1e-4 rad).
// Outputs: FilterState at any requested time not more than max_coast_s after the last accepted
// fix; never a state from no fix, never a prediction past max_coast_s (the caller then reports
// no position: docs/resection.md, "Pose filter"). No heap allocation in update() or predict().
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include <Eigen/Core>

#include "resect/geometry.hpp"

namespace lps::filter {

using Vec12 = Eigen::Matrix<double, 12, 1>;
using Mat12 = Eigen::Matrix<double, 12, 12>;

struct FilterConfig {
  double accel_psd_horizontal = 0.5;  // white-acceleration spectral density, (m/s^2)^2/Hz, E/N
  double accel_psd_vertical = 0.05;   // (m/s^2)^2/Hz, up
  double angular_accel_psd = 0.05;    // (rad/s^2)^2/Hz, each body axis
  double max_coast_s = 0.5;  // predictions further than this past the last accepted update refused
  double gate_probability = 1e-4;   // false-rejection probability of the 6-dof Mahalanobis gate
  int reinit_after_rejections = 5;  // this many consecutive gated fixes: re-initialise from next
  double init_velocity_sigma_mps = 3.0;  // prior 1-sigma of each velocity axis at initialisation
  double init_rate_sigma_rps = 0.5;      // prior 1-sigma of each angular-rate axis
  bool keep_motion_on_reinit =
      false;  // a re-initialisation keeps the last velocity and rate (mean)
  // IMM (above): the quiet model's east/north acceleration density, (m/s^2)^2/Hz, below
  // accel_psd_horizontal (its vertical and angular ones are the manoeuvring model's: a rough
  // field shakes a vehicle on a steady pass as much as in a turn); 0 = one model.
  double quiet_accel_psd_horizontal = 0;
  double quiet_mean_duration_s = 20.0;     // mean stay in the quiet model (s)
  double manoeuvre_mean_duration_s = 2.0;  // mean stay in the manoeuvring model (s)
  // Throws std::invalid_argument naming the field, its value and the valid range.
  void validate() const;
};

// A model's process noise: spectral densities of the east/north, up and angular accelerations.
struct ProcessNoise {
  double horizontal = 0, vertical = 0, angular = 0;
};

struct PoseMeasurement {
  std::int64_t t_ns = 0;  // CLOCK_MONOTONIC (the frame's sensor timestamp)
  resect::Pose pose;
  resect::Mat6 covariance = resect::Mat6::Identity();  // [position world, dtheta body]
  // Optional: the motion measured with the fix (lpsd: from the bearings' rates within the epoch).
  // A (re-)initialising fix takes it in place of the init priors; a running filter fuses it after
  // the pose (its own gate; a motion that fails it is left out, the pose kept).
  bool has_motion = false;
  resect::Vec3 velocity_world_mps = resect::Vec3::Zero();
  resect::Vec3 angular_rate_body_rps = resect::Vec3::Zero();
  resect::Mat6 motion_covariance = resect::Mat6::Identity();  // [velocity world, omega body]
};

enum class UpdateResult : std::uint8_t {
  kInitialized,    // first fix (or first after reset()): the state is the fix
  kAccepted,       // fused
  kGated,          // the innovation failed the gate: state unchanged
  kReinitialized,  // too long since the last accepted fix, or too many gated: state is the fix
  kInvalid,        // NaN/infinite, non-PD covariance, not a rotation, time going backwards
};
std::string_view to_string(UpdateResult result);

struct FilterState {
  std::int64_t t_ns = 0;
  resect::Pose pose;
  Eigen::Vector3d velocity_world_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_rate_body_rps = Eigen::Vector3d::Zero();
  Mat12 covariance = Mat12::Zero();  // [pos world, vel world, dtheta body, omega body]
  double age_s = 0;                  // since the last accepted update
  bool coasting = false;             // t_ns is after the last update (a prediction)
  double quiet_probability = 0;      // IMM: the quiet model's probability (0 with one model)

  // 1-sigma of the position, world ENU, metres (sqrt of the covariance's diagonal).
  resect::Vec3 position_sigma_m() const;
  // The pose block [pos world, dtheta body] of the covariance, as resect::Estimate carries it.
  resect::Mat6 pose_covariance() const;
};

class PoseFilter {
 public:
  explicit PoseFilter(FilterConfig config);  // validates (throws std::invalid_argument)

  // Fuses one fix. Fixes must come in time order (equal times are accepted as simultaneous); an
  // out-of-order or invalid fix returns kInvalid and changes nothing.
  UpdateResult update(const PoseMeasurement& m) noexcept;

  // The state predicted to t_ns (>= the last accepted update's time); nullopt when not
  // initialised, when t_ns is before the last accepted update, or when it is more than
  // max_coast_s after it.
  // predict() without the max_coast_s limit: only for motion compensation, never an output.
  std::optional<FilterState> extrapolate(std::int64_t t_ns) const noexcept;
  std::optional<FilterState> predict(std::int64_t t_ns) const noexcept;

  bool initialized() const { return initialized_; }
  void reset();
  int consecutive_rejections() const { return consecutive_rejections_; }
  // The time of the last valid fix, accepted or gated (the next must not be before it).
  std::int64_t last_fix_t_ns() const { return last_fix_t_ns_; }
  // The last innovation's normalised squared Mahalanobis distance (0 after an initialisation; with
  // two models the smaller, the one the gate decides on), and the gate threshold it is compared
  // with.
  double last_nis() const { return last_nis_; }
  double gate_threshold() const { return gate_threshold_; }
  const FilterConfig& config() const { return config_; }

 private:
  static constexpr int kMaxModes = 2;  // 0 manoeuvring, 1 quiet
  static constexpr int kQuiet = 1;

  void initialize(const PoseMeasurement& m);
  void fuse_motion(const PoseMeasurement& m, FilterState* s) const noexcept;
  // The Markov chain's long-run share of the quiet model (where a (re-)initialisation starts).
  double stationary_quiet_probability() const noexcept;
  // P(mode i at t -> mode j at t + dt) of the Markov chain, p[i][j].
  void transition(double dt, double p[kMaxModes][kMaxModes]) const noexcept;
  // state_ from the models' states and probabilities.
  void combine_modes() noexcept;
  FilterState predicted(std::int64_t t_ns) const noexcept;

  FilterConfig config_;
  double gate_threshold_ = 0;
  std::int64_t max_coast_ns_ = 0;
  bool initialized_ = false;
  int modes_ = 1;
  ProcessNoise noise_[kMaxModes];
  FilterState mode_[kMaxModes];             // each model's state at the last accepted update
  double probability_[kMaxModes] = {1, 0};  // and its probability
  FilterState state_;                       // at the last accepted update (the models' combination)
  std::int64_t last_fix_t_ns_ = 0;          // of the last valid fix, accepted or gated (time order)
  int consecutive_rejections_ = 0;
  double last_nis_ = 0;
};

}  // namespace lps::filter
