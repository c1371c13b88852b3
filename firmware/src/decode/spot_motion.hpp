// A tracked spot's image position and velocity: a constant-velocity Kalman filter.
//
// Method: state (position, velocity) per image axis, white-noise acceleration of spectral density
// accel_psd between measurements, position measurements with an isotropic standard deviation (the
// tracker's aperture centroid or spot fit, weighted by its own SNR). The two axes see the same
// measurement noise and process noise, so they share one 2x2 covariance. Why a filter and not the
// step between consecutive lit frames: a faint beacon's centroid scatters by tenths of a pixel
// from frame to frame, and differencing it over 3 ms reads as tens of pixels a second of motion
// that is not there; extrapolated through a dark run, that walks the tracker's aperture off the
// spot onto the scene's texture. Weighted by their noise, a faint spot's positions average and a
// bright one's velocity is still learnt within a few frames. The prior on velocity
// (initial_speed_sigma) says most spots move slowly. Units: pixels, pixels per second, ns
// timestamps (CLOCK_MONOTONIC). Header-only, no allocation.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace lps::decode {

struct SpotMotionConfig {
  double accel_psd = 4e3;  // px^2/s^3: 63 px/s of velocity change in a second
  double initial_speed_sigma =
      20;                  // px/s, a new track's velocity prior (0.07 px a frame at 300 fps)
  double max_speed = 900;  // px/s, the velocity is clamped to this (3 px a frame)
  // While the camera shakes the residual jitter is position noise and the velocity changes this
  // much more slowly (a spot's own motion does not shake).
  double shaking_accel_scale = 0.01;
};

class SpotMotion {
 public:
  SpotMotion() = default;
  explicit SpotMotion(SpotMotionConfig config) : config_(config) {}

  bool started() const { return t_ns_ != 0; }
  std::int64_t t_ns() const { return t_ns_; }
  double x() const { return x_; }
  double y() const { return y_; }
  double vx() const { return vx_; }
  double vy() const { return vy_; }
  double position_sigma() const { return std::sqrt(p00_); }

  // A first measurement (or a restart at a new place): the velocity returns to its prior.
  void start(double x, double y, double sigma_px, std::int64_t t_ns) {
    x_ = x;
    y_ = y;
    vx_ = vy_ = 0;
    p00_ = sigma_px * sigma_px;
    p01_ = 0;
    p11_ = config_.initial_speed_sigma * config_.initial_speed_sigma;
    t_ns_ = t_ns;
  }
  void clear() { t_ns_ = 0; }
  // The spot is somewhere else (the measurement time unchanged): its position restarts there,
  // its velocity too unless keep_velocity (then its uncertainty returns to at least the prior's).
  void restart_at(double x, double y, double sigma_px, bool keep_velocity) {
    const double vx = vx_, vy = vy_, p11 = p11_;
    start(x, y, sigma_px, t_ns_);
    if (!keep_velocity) return;
    vx_ = vx;
    vy_ = vy;
    p11_ = std::max(p11, p11_);
  }

  // Where the spot is expected at t_ns (extrapolated from the last measurement).
  double predict_x(std::int64_t t_ns) const { return x_ + vx_ * seconds(t_ns); }
  double predict_y(std::int64_t t_ns) const { return y_ + vy_ * seconds(t_ns); }
  // And the standard deviation of that prediction (each axis; jitter_px as in update).
  double predict_sigma(std::int64_t t_ns, double jitter_px = 0) const {
    const double dt = seconds(t_ns);
    return std::sqrt(predicted_p00(dt, accel(jitter_px), jitter_px));
  }

  // A position measurement at t_ns with standard deviation sigma_px (each axis). jitter_px: the
  // image moved by this much at random since the last measurement (a shaking camera's residual
  // motion after global compensation), which the position follows and the velocity does not.
  void update(double mx, double my, double sigma_px, std::int64_t t_ns, double jitter_px = 0) {
    if (!started()) {
      start(mx, my, sigma_px, t_ns);
      return;
    }
    const double dt = seconds(t_ns);
    // Predict.
    x_ += vx_ * dt;
    y_ += vy_ * dt;
    const double q = accel(jitter_px);
    const double p00 = predicted_p00(dt, q, jitter_px);
    const double p01 = p01_ + dt * p11_ + q * dt * dt / 2;
    const double p11 = p11_ + q * dt;
    // Update.
    const double s = p00 + sigma_px * sigma_px;
    const double k0 = p00 / s, k1 = p01 / s;
    const double ex = mx - x_, ey = my - y_;
    x_ += k0 * ex;
    y_ += k0 * ey;
    vx_ = std::clamp(vx_ + k1 * ex, -config_.max_speed, config_.max_speed);
    vy_ = std::clamp(vy_ + k1 * ey, -config_.max_speed, config_.max_speed);
    p00_ = (1 - k0) * p00;
    p01_ = (1 - k0) * p01;
    p11_ = p11 - k1 * p01;
    t_ns_ = std::max(t_ns_, t_ns);
  }

  // The image moved (global motion, or the common motion of the other spots): the estimate
  // moves with it, uncertainty unchanged.
  void move(double dx, double dy) {
    x_ += dx;
    y_ += dy;
  }

 private:
  // The process noise's spectral density (smaller while the camera shakes: jitter_px > 0).
  double accel(double jitter_px) const {
    return jitter_px > 0 ? config_.accel_psd * config_.shaking_accel_scale : config_.accel_psd;
  }
  // The position variance carried dt seconds past the last measurement.
  double predicted_p00(double dt, double q, double jitter_px) const {
    return p00_ + 2 * dt * p01_ + dt * dt * p11_ + q * dt * dt * dt / 3 + jitter_px * jitter_px;
  }
  double seconds(std::int64_t t_ns) const {
    return std::max(0.0, 1e-9 * static_cast<double>(t_ns - t_ns_));
  }

  SpotMotionConfig config_;
  double x_ = 0, y_ = 0, vx_ = 0, vy_ = 0;
  double p00_ = 0, p01_ = 0, p11_ = 0;  // position / cross / velocity covariance, per axis
  std::int64_t t_ns_ = 0;               // time of the last measurement (0: none yet)
};

}  // namespace lps::decode
