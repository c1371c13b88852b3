// The tilted-mirror truth model (sim/tilted_mirror_camera.hpp): no tilt is the OCamCalib model
// itself; with a tilt it round-trips, its Jacobians match central differences, the mirror's
// centre moves by f tan(tilt), and bad parameters are refused.
#include <cmath>

#include <gtest/gtest.h>

#include "camera/ocam.hpp"
#include "sim/tilted_mirror_camera.hpp"

namespace lps::sim {
namespace {

using camera::Vec2;
using camera::Vec3;

camera::OcamParams thesis() {  // docs/camera_models.md, the thesis' §5.1.2 calibration
  camera::OcamParams p;
  p.width = 1280;
  p.height = 720;
  p.centre_px = Vec2(638.74, 361.32);
  p.c = 0.999780;
  p.d = -0.000091;
  p.e = -0.000002;
  p.pol = {-239.72, 0, 5.85e-5, -2.64e-7, 5.45e-10};
  return p;
}

constexpr double kDeg = 3.14159265358979323846 / 180;

TEST(TiltedMirrorCamera, NoTiltIsTheOcamModel) {
  const camera::OcamCamera ocam(thesis());
  const TiltedMirrorCamera cam(thesis(), Vec3::Zero(), 1023);
  for (double u = 0; u < 1280; u += 97) {
    for (double v = 0; v < 720; v += 61) {
      Vec3 a, b;
      ASSERT_TRUE(ocam.unproject(Vec2(u, v), &a));
      ASSERT_TRUE(cam.unproject(Vec2(u, v), &b));
      EXPECT_LT((a - b).norm(), 1e-14);
    }
  }
}

TEST(TiltedMirrorCamera, RoundTripAndJacobians) {
  const TiltedMirrorCamera cam(thesis(), Vec3(1.5 * kDeg, -0.7 * kDeg, 0), 1023);
  double worst_px = 0, worst_jp = 0, worst_ju = 0;
  int n = 0;
  for (double u = 20; u < 1280; u += 83) {
    for (double v = 20; v < 720; v += 53) {
      Vec3 ray;
      camera::Mat32 Ju;
      if (!cam.unproject(Vec2(u, v), &ray, &Ju)) continue;
      ++n;
      Vec2 p;
      camera::Mat23 Jp;
      ASSERT_TRUE(cam.project(ray, &p, &Jp));
      worst_px = std::max(worst_px, (p - Vec2(u, v)).norm());
      const double h = 1e-3;
      for (int k = 0; k < 2; ++k) {
        Vec2 dp = Vec2::Zero();
        dp[k] = h;
        Vec3 r1, r0;
        ASSERT_TRUE(cam.unproject(Vec2(u, v) + dp, &r1));
        ASSERT_TRUE(cam.unproject(Vec2(u, v) - dp, &r0));
        worst_ju = std::max(worst_ju, ((r1 - r0) / (2 * h) - Ju.col(k)).norm() / Ju.col(k).norm());
      }
      for (int k = 0; k < 3; ++k) {
        Vec3 dr = Vec3::Zero();
        dr[k] = 1e-6;
        Vec2 p1, p0;
        ASSERT_TRUE(cam.project(ray + dr, &p1));
        ASSERT_TRUE(cam.project(ray - dr, &p0));
        worst_jp = std::max(worst_jp, ((p1 - p0) / 2e-6 - Jp.col(k)).norm() / Jp.norm());
      }
    }
  }
  std::printf(
      "[ tilted mirror ] %d pixels: round trip %.2g px, Jacobians: unproject %.2g, project %.2g\n",
      n, worst_px, worst_ju, worst_jp);
  EXPECT_GT(n, 150);
  EXPECT_LT(worst_px, 1e-8);
  EXPECT_LT(worst_ju, 1e-5);
  EXPECT_LT(worst_jp, 1e-5);
}

TEST(TiltedMirrorCamera, MirrorCentreMovesByFocalTimesTanTilt) {
  const double f = 1023, tilt = 1.5 * kDeg;
  const TiltedMirrorCamera cam(thesis(), Vec3(tilt, 0, 0), f);
  // The mirror axis is the aligned model's centre ray.
  Vec3 axis;
  ASSERT_TRUE(cam.aligned().unproject(thesis().centre_px, &axis));
  Vec2 p;
  ASSERT_TRUE(cam.project(axis, &p));
  EXPECT_NEAR(p.x(), thesis().centre_px.x(), 1e-9);
  EXPECT_NEAR(std::abs(p.y() - thesis().centre_px.y()), f * std::tan(tilt), 1e-9);
}

TEST(TiltedMirrorCamera, RefusesBadParameters) {
  EXPECT_THROW(TiltedMirrorCamera(thesis(), Vec3(0.4, 0, 0), 1023), std::invalid_argument);
  EXPECT_THROW(TiltedMirrorCamera(thesis(), Vec3::Zero(), 0), std::invalid_argument);
  EXPECT_THROW(TiltedMirrorCamera(thesis(), Vec3(NAN, 0, 0), 1023), std::invalid_argument);
}

}  // namespace
}  // namespace lps::sim
