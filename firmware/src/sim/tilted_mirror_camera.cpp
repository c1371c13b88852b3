// The tilted-camera OCamCalib truth model (tilted_mirror_camera.hpp).
#include "sim/tilted_mirror_camera.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>

namespace lps::sim {

namespace {

using camera::Mat3;
using camera::Vec2;
using camera::Vec3;

// p' = dehomogenised H [p; 1] and d p' / d p.
bool apply(const Mat3& H, const Vec2& p, Vec2* out, camera::Mat2* J) {
  const Vec3 h = H * Vec3(p.x(), p.y(), 1);
  if (!(std::abs(h.z()) > 1e-12)) return false;
  const Vec2 q = h.head<2>() / h.z();
  if (!q.allFinite()) return false;
  if (J != nullptr) {
    *J = (H.topLeftCorner<2, 2>() - q * H.block<1, 2>(2, 0)) / h.z();
  }
  *out = q;
  return true;
}

}  // namespace

TiltedMirrorCamera::TiltedMirrorCamera(const camera::OcamParams& aligned, const Vec3& tilt_rad,
                                       double camera_focal_px)
    : ocam_(aligned) {
  if (!tilt_rad.allFinite() || !(tilt_rad.norm() < 0.3))
    throw std::invalid_argument("tilted mirror camera: tilt must be finite and below 0.3 rad");
  if (!(camera_focal_px > 0) || !std::isfinite(camera_focal_px))
    throw std::invalid_argument("tilted mirror camera: camera focal length must be positive, got " +
                                std::to_string(camera_focal_px));
  Mat3 K = Mat3::Identity();
  K(0, 0) = K(1, 1) = camera_focal_px;
  K(0, 2) = aligned.centre_px.x();
  K(1, 2) = aligned.centre_px.y();
  const double a = tilt_rad.norm();
  const Mat3 R = a > 0 ? Eigen::AngleAxisd(a, tilt_rad / a).toRotationMatrix() : Mat3::Identity();
  H_ = K * R * K.inverse();
  H_inv_ = K * R.transpose() * K.inverse();
}

bool TiltedMirrorCamera::unproject(const Vec2& pixel, Vec3* ray, camera::Mat32* J) const {
  if (!pixel.allFinite() || !in_image(pixel)) return false;
  Vec2 q;
  camera::Mat2 Jh;
  if (!apply(H_, pixel, &q, J != nullptr ? &Jh : nullptr)) return false;
  Vec3 r;
  camera::Mat32 Jo;
  if (!ocam_.unproject_unbounded(q, &r, J != nullptr ? &Jo : nullptr)) return false;
  if (J != nullptr) *J = Jo * Jh;
  *ray = r;
  return true;
}

bool TiltedMirrorCamera::project(const Vec3& ray, Vec2* pixel, camera::Mat23* J) const {
  Vec2 q;
  camera::Mat23 Jo;
  if (!ocam_.project(ray, &q, J != nullptr ? &Jo : nullptr)) return false;
  Vec2 p;
  camera::Mat2 Jh;
  if (!apply(H_inv_, q, &p, J != nullptr ? &Jh : nullptr)) return false;
  if (J != nullptr) *J = Jh * Jo;
  *pixel = p;
  return true;
}

}  // namespace lps::sim
