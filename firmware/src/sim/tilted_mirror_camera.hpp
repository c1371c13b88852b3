// Truth model for the thesis' camera/mirror misalignment (§6.1): an OCamCalib camera whose
// perspective camera is tilted relative to the mirror's axis.
//
// Method: the catadioptric system is an aligned OCamCalib model `ocam` (the mirror's image as an
// ideal camera whose optical axis is the mirror's axis would see it). The real perspective
// camera, of focal length f (pixels) with its principal point at the ocam centre, is rotated
// about its own centre of projection by R_aligned_real (rotation vector `tilt_rad`, about the
// camera's x and y axes). A pixel p of the real image is the aligned pixel
// p_al = H p with H = K R_aligned_real K^-1, K = [f 0 u0; 0 f v0; 0 0 1] (the rotation
// homography), so unproject(p) = ocam.unproject(H p) and project(ray) = H^-1 ocam.project(ray).
// The image is no longer radially symmetric about any centre: to first order the tilt moves the
// centre by f * tilt (which a fit absorbs), to second order it adds projective terms of
// ~tilt * rho^2 / f pixels that OCamCalib's affine [c d; e 1] cannot represent.
// Assumptions: the system stays central (the camera turns about its centre of projection, not
// displaced off the mirror axis); the mirror itself is the aligned ocam model.
// Outputs: pixels and unit rays with analytic Jacobians; no allocation in project/unproject.
#pragma once

#include "camera/camera_model.hpp"
#include "camera/ocam.hpp"

namespace lps::sim {

class TiltedMirrorCamera final : public camera::CameraModel {
 public:
  // tilt_rad: rotation vector R_aligned_real (|tilt| < 0.3 rad); camera_focal_px > 0.
  // Throws std::invalid_argument naming the bad value.
  TiltedMirrorCamera(const camera::OcamParams& aligned, const camera::Vec3& tilt_rad,
                     double camera_focal_px);

  std::string_view kind() const override { return "ocam"; }
  int width() const override { return ocam_.width(); }
  int height() const override { return ocam_.height(); }
  bool project(const camera::Vec3& ray, camera::Vec2* pixel,
               camera::Mat23* J = nullptr) const override;
  bool unproject(const camera::Vec2& pixel, camera::Vec3* ray,
                 camera::Mat32* J = nullptr) const override;

  const camera::OcamCamera& aligned() const { return ocam_; }
  const camera::Mat3& homography() const { return H_; }  // real pixel -> aligned pixel

 private:
  camera::OcamCamera ocam_;
  camera::Mat3 H_, H_inv_;
};

}  // namespace lps::sim
