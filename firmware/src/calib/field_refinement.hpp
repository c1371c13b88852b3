// In-field refinement of camera intrinsics and camera-to-body extrinsics from beacon observations
// (issue 8 part 2): a bundle adjustment over epoch body poses and the rig's calibration, with
// the beacons' surveyed positions held fixed.
//
// Method: Levenberg-Marquardt on the whitened reprojection error r = (pixel - project(X)) / sigma,
// X = R_body_camera^T (R_world_body(t)^T (beacon - p_world_body(t)) - t_body_camera), with a Huber
// loss on |r| (iteratively reweighted). Each observation belongs to the epoch nearest in time
// (within max_time_offset_s); the pose at its own time t is the epoch pose moved by the
// velocity and body rate of the epoch poses within motion_window_s (held fixed in a solve and
// recomputed from the refined poses between solves): p(t) = p_k + v_k dt, R(t) = R_k Exp(w_k dt).
// The normal equations are reduced onto the calibration parameters by the Schur complement of the
// 6x6 pose blocks, so thousands of epochs cost little. Parameters (per camera, chosen by
// FieldOptions::free):
//   pinhole fx fy cx cy k1 k2 p1 p2 k3; fisheye fx fy cx cy k1 k2 k3 k4 (and for both "f": fx and
//   fy together at their aspect ratio, square pixels); ocam cu cv c d e
//   (centre_px and the affine; the polynomial is held), and the extrinsics "rotation"
//   (R_body_camera <- R_body_camera Exp(phi)) and "translation" (t_body_camera_m).
// Gauge: the body frame is defined by the reference camera's mounting. The reference camera's
// extrinsics are never free (an error in them is indistinguishable from a rotated / shifted body
// and is absorbed by the poses); every other camera's extrinsics are estimated relative to it.
// An ocam misalignment_deg is a rotation of the camera's rays and, for a central model, the same
// as the camera's rotation: it is held and the rotation estimated instead.
// Covariance: the inverse of the reduced normal matrix (data + priors) at the solution, scaled by
// max(1, chi2/dof) so an optimistic sigma_px does not make it optimistic too.
// Observability: a free parameter is "not determined by this data" when its posterior sigma is
// above max_sigma_ratio times its prior sigma, or when, in prior-sigma units, the data's
// information matrix has an eigenvalue below min_relative_eigenvalue (of the largest) with a
// component above 0.5 on it; the weakest such parameter is put back to its prior value and
// fixed, the rest solved again, until none is left (one at a time: of two parameters the data
// only determines together, like a narrow camera's yaw and cx, the better-known one stays free).
// Assumptions: the beacon map is right (survey errors enter as calibration error); observations
// are identified (IDs correct); the epoch poses are good enough to start from (lpsd's output).
// Diagnostics: LPS_CALIB_DEBUG set in the environment traces LM steps and the observability
// eigenvalues on stderr.
// Outputs: FieldResult: refined rig, per-parameter estimate / sigma / determined flag, per-camera
// RMS before and after.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "camera/rig_config.hpp"
#include "resect/geometry.hpp"

namespace lps::calib {

struct CalibError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct FieldObservation {
  std::int64_t t_ns = 0;        // sensor time of the centroid (row mid-exposure)
  std::size_t camera = 0;       // index into the rig
  std::uint32_t beacon_id = 0;  // only for reports
  camera::Vec3 beacon_world_m;  // surveyed position, world ENU
  camera::Vec2 pixel;           // full-sensor pixel, pixel-centre convention
  double sigma_px = 0.1;
};

struct FieldEpoch {
  std::int64_t t_ns = 0;
  resect::Pose pose;  // T_world_body, the starting value
};

struct FieldOptions {
  // Names of the free parameters, for every camera: f (or fx fy) cx cy k1 k2 p1 p2 k3 k4, cu cv
  // c d e, "rotation", "translation" ("extrinsics" = both). Names a model does not have are
  // ignored. With beacons all at one height fy alone is degenerate with the vehicle's height
  // (v - cy = fy dh / d for every beacon), so the default ties fy to fx.
  std::set<std::string> free = {"f", "cx", "cy", "k1", "k2", "rotation"};
  std::size_t reference_camera = 0;  // its extrinsics define the body frame (never free)
  double max_time_offset_s = 0.05;   // observation-to-epoch time offset accepted
  double motion_window_s = 0.3;      // velocity / rate baseline: poses within this of the epoch
  std::size_t min_beacons_per_epoch = 3;
  double huber_k = 3.0;  // on the whitened 2-D residual norm
  int max_iterations = 50;
  // Prior sigmas (the starting calibration's uncertainty), in parameter units; relative ones
  // multiply the focal length.
  double prior_focal_rel = 0.05;
  double prior_centre_px = 20;
  double prior_k1 = 0.1, prior_k2 = 0.1, prior_p = 0.01, prior_k3 = 0.1, prior_k4 = 0.1;
  double prior_affine = 0.01;
  double prior_rotation_rad = 0.05;
  double prior_translation_m = 0.2;
  // Observability test.
  double max_sigma_ratio = 0.5;
  double min_relative_eigenvalue = 1e-10;
};

struct ParameterEstimate {
  std::string camera;
  std::string name;  // "fx", ..., "rotation_x" (body-perturbation axis), "translation_x"
  double prior = 0, estimate = 0, sigma = 0, prior_sigma = 0;
  bool determined = true;
};

struct CameraResidualStats {
  std::string camera;
  std::size_t observations = 0;
  double rms_before_px = 0, rms_after_px = 0;
  double noise_rms_px = 0;  // what the sigma_px allow: sqrt(mean(2 sigma^2))
};

struct FieldResult {
  camera::RigConfig rig;  // the refined calibration
  std::vector<ParameterEstimate> parameters;
  std::vector<CameraResidualStats> cameras;
  std::vector<FieldEpoch> epochs;         // refined poses of the epochs used
  std::vector<FieldEpoch> epochs_before;  // the same, fitted with the starting calibration
  std::size_t observations_used = 0, observations_rejected = 0;
  int iterations = 0;
  double chi2_per_dof = 0;
  bool converged = false;
};

// Runs the refinement. Throws CalibError for unusable input (no epochs with enough beacons, a
// camera index outside the rig, a reference camera outside the rig) with a hint.
FieldResult refine_field_calibration(const camera::RigConfig& rig,
                                     const std::vector<FieldObservation>& observations,
                                     const std::vector<FieldEpoch>& epochs,
                                     const FieldOptions& options = {});

// Intrinsic parameter names of a camera model, in the order the refinement uses.
std::vector<std::string> intrinsic_names(const camera::CameraParams& params);
// Value of a named intrinsic, and the parameters with it replaced.
double get_intrinsic(const camera::CameraParams& params, const std::string& name);
void set_intrinsic(camera::CameraParams* params, const std::string& name, double value);
// d pixel / d intrinsic (2 x names) at camera-frame ray X, for the names of intrinsic_names;
// false where the model cannot image X. The pixel is returned too.
bool project_with_intrinsic_jacobian(const camera::CameraModel& model,
                                     const camera::CameraParams& params, const camera::Vec3& X,
                                     camera::Vec2* pixel, camera::Mat23* J_ray,
                                     Eigen::Matrix<double, 2, Eigen::Dynamic>* J_intrinsics);

}  // namespace lps::calib
