// The drift monitor: persistent structure in the per-camera beacon residuals -> a flag.
//
// Method (docs/calibration.md "Drift monitor"): a camera whose mount has turned by a small
// body-frame rotation d_k about its projection centre (R_body_camera_true = exp([d_k]x)
// R_body_camera_believed) measures m = exp(-[d_k]x) u ~ u + u x d_k for the direction u that a
// pose and the believed extrinsics predict. The residuals r = m - u of one epoch are taken
// against the pose solved from all cameras' bearings, which has absorbed part of any rotation;
// so each epoch's residuals are modelled as r = A dx + B_k d_k, with dx the epoch's 6-dof pose
// correction (body-frame position and attitude, a nuisance: A = P/|p| [-I | [q]x], P = I - u u^T,
// p the camera-to-beacon vector, q = p + o the body-origin-to-beacon vector) and B_k = [u]x; the
// pose is eliminated per epoch (Schur complement of its 6x6 information) and the reduced
// information and gradient of the stacked rotations d = (d_1..d_K) are accumulated recursively,
// exponentially forgotten with time constant tau over the accumulated epochs. Each epoch a
// camera's views of one beacon are averaged first and their sigma floored
// (residual_sigma_floor_rad: one epoch's bearings of a beacon share their errors), so one epoch
// weighs what one view is worth. d is solved on its identifiable subspace (eigen-directions of
// the information with sigma <= max_sigma_rad; minimum norm elsewhere), sigma from the inverse
// information times the weighted least-squares variance factor when the residuals are larger than
// their sigma says. What is identifiable: a rotation common to every camera is (up to the cameras'
// lever arms, |o|/range ~ 1 %) a body attitude change, so only the cameras' relative rotations are
// observed; each camera's d_k is reported in the minimum-norm gauge (relative to the rig's mean),
// and the flag's size is the largest relative rotation |d_i - d_j|. One camera alone observes
// nothing (its rotation about its centre is exactly a body rotation plus a translation): state
// not_observable, never flagged. The test: chi2 = d^T Sigma^-1 d on the identifiable subspace;
// the monitor flags when, for hold_s of accumulated time without a break, chi2 >= flag_chi2 AND
// the largest relative rotation >= min_rotation_rad (significant and large enough to matter:
// well below it is calibration noise, not a bump); it clears when chi2 < clear_chi2 or the
// relative rotation < clear_rotation_rad for clear_hold_s (hysteresis). Beside it, per camera and
// per bin of the camera-frame azimuth of the bearing, a forgotten sign-persistence statistic
// |sum sign(r)| / sum 1 of the horizontal and vertical residual components (the issue's "the same
// sign at the same bearing over time"): ~0 for noise, 1 for a bias; reported, not part of the flag.
// Allocation: sized at construction (at most kMaxCameras cameras); add() and close_epoch() never
// allocate.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace lps::drift {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

struct DriftConfig {
  bool enabled = true;
  double time_constant_s = 15;                // forgetting of the estimate (accumulated time)
  double residual_sigma_floor_rad = 1.75e-4;  // one camera's view of a beacon in one epoch
  double max_residual_rad = 0.035;            // larger (2 deg): not this camera's mount, skipped
  double max_sigma_rad = 1.75e-3;             // a direction worse than 0.1 deg: unidentifiable
  double min_rotation_rad = 2.6e-3;           // 0.15 deg: flag only rotations at least this big
  double flag_chi2 = 25;                      // and this significant
  double hold_s = 1.0;                        // the condition held this long raises the flag
  double clear_rotation_rad = 1.3e-3;         // 0.075 deg
  double clear_chi2 = 9;
  double clear_hold_s = 10;      // all cameras below either this long: cleared
  double min_speed_mps = 0.5;    // accumulate only while moving (new geometry)
  double min_accumulated_s = 5;  // before this much driving: not yet observable
  int bins = 8;                  // azimuth bins of the sign-persistence statistic
  // Throws std::invalid_argument naming the key (as drift.<key>) and the value.
  void validate() const;
};

enum class DriftState : std::uint8_t { kNotObservable, kOk, kFlagged };
std::string_view to_string(DriftState s);  // not_observable, ok, flagged
char drift_letter(DriftState s);           // U, O, F ($PLPS field 15)

struct CameraDrift {
  Vec3 rotation_rad = Vec3::Zero();  // body-frame mount rotation, minimum-norm gauge
  Vec3 sigma_rad = Vec3::Zero();     // per body axis, same gauge (identifiable part)
  int dof = 0;                       // identifiable directions that involve this camera
  double persistence = 0;            // max over well-filled bins of the sign persistence, 0..1
  std::uint64_t views = 0;           // (beacon, epoch) views accumulated in all
};

class DriftMonitor {
 public:
  static constexpr int kMaxCameras = 4;
  static constexpr int kN = 3 * kMaxCameras;
  using MatN = Eigen::Matrix<double, kN, kN>;
  using VecN = Eigen::Matrix<double, kN, 1>;

  // R_body_camera[i]: camera i's believed extrinsic rotation (for the persistence bins);
  // beacons: the map's size (per-epoch scratch). Throws std::invalid_argument on a bad config
  // or more than kMaxCameras cameras.
  DriftMonitor(std::span<const Mat3> R_body_camera, std::size_t beacons, DriftConfig config);

  // One observation of this epoch: camera, beacon index, the measured direction in the body
  // frame (any length), the predicted camera-to-beacon vector p (body frame, metres: the pose's
  // R^T (X - c) - o), the camera's projection centre o (body frame) and the measurement's sigma
  // (rad). Ignored (returns false) for an index out of range or a bad value.
  bool add(std::size_t camera, std::size_t beacon, const Vec3& measured_body,
           const Vec3& predicted_body_m, const Vec3& origin_body_m, double sigma_rad) noexcept;
  // Closes the epoch at sensor time t_ns: accumulate its views (a fix while moving) or drop
  // them, then re-test. Call once per epoch, accumulate or not.
  void close_epoch(std::int64_t t_ns, bool accumulate) noexcept;
  void reset() noexcept;  // a new map or calibration: forget everything

  DriftState state() const { return state_; }
  std::size_t cameras() const { return cams_.size(); }
  const CameraDrift& camera(std::size_t i) const { return cams_[i].out; }
  double chi2() const { return chi2_; }
  int dof() const { return dof_; }
  double variance_factor() const { return scale_; }
  double max_relative_rad() const { return max_rel_; }  // largest |d_i - d_j|
  double accumulated_s() const { return accumulated_s_; }
  const DriftConfig& config() const { return config_; }

 private:
  struct Slot {  // one camera's views of one beacon in the current epoch
    Vec3 sum_r = Vec3::Zero();
    Vec3 p = Vec3::UnitZ();
    Vec3 o = Vec3::Zero();
    double sum_w = 0;
    int n = 0;
  };
  struct Cam {
    Mat3 R_body_camera = Mat3::Identity();
    std::vector<std::array<double, 3>> bins;  // forgotten {sum sign h, sum sign v, count}
    CameraDrift out;
  };
  bool accumulate_epoch(double f) noexcept;
  void solve() noexcept;

  DriftConfig config_;
  std::vector<Cam> cams_;
  std::vector<Slot> slots_;  // cameras x beacons
  std::vector<std::uint32_t> touched_;
  std::size_t beacons_ = 0;
  std::size_t touched_count_ = 0;
  MatN info_ = MatN::Zero();  // reduced information of d, forgotten
  VecN eta_ = VecN::Zero();   // reduced gradient
  double rss_ = 0;            // residual sum of squares after the pose fit, forgotten
  double n_ = 0;              // its degrees of freedom (2 per view - 6 per epoch), forgotten
  double chi2_ = 0, scale_ = 1, max_rel_ = 0;
  int dof_ = 0;
  DriftState state_ = DriftState::kNotObservable;
  std::int64_t last_t_ns_ = -1;
  double accumulated_s_ = 0;
  double exceed_s_ = 0, below_s_ = 0;
};

}  // namespace lps::drift
