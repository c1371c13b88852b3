// FieldRefinement on generated problems: observations straight from the camera models at known
// poses (no renderer), a starting calibration with the thesis' kind of error, and a data set that
// cannot determine a parameter.
#include "calib/field_refinement.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace lps::calib {
namespace {

using camera::Mat3;
using camera::Vec2;
using camera::Vec3;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Mat3 exp_so3(const Vec3& w) {
  const double th = w.norm();
  if (th < 1e-15) return Mat3::Identity();
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}

camera::CameraConfig pinhole(const std::string& name, const Mat3& R, const Vec3& t) {
  camera::CameraConfig c;
  c.name = name;
  camera::PinholeParams p;
  p.width = 1456;
  p.height = 1088;
  p.fx = p.fy = 811.6;
  p.cx = 727.5;
  p.cy = 543.5;
  p.distortion[0] = -0.02;
  p.distortion[1] = 0.005;
  c.params = p;
  c.R_body_camera = R;
  c.t_body_camera_m = t;
  c.pixel_sigma_px = 0.05;
  return c;
}

camera::RigConfig default_like_rig() {
  Mat3 fwd, back;
  fwd << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  back << 0, 0, -1, 1, 0, 0, 0, -1, 0;
  camera::RigConfig rig;
  rig.cameras.push_back(pinhole("front", fwd, Vec3(1.0, 0, 2.5)));
  rig.cameras.push_back(pinhole("rear", back, Vec3(0.9, 0, 2.5)));
  return rig;
}

struct Generated {
  std::vector<FieldObservation> obs;
  std::vector<FieldEpoch> epochs;  // truth
};

// A vehicle driving at 3.3 m/s with a slow turn through a field of beacons at mixed heights,
// observed between epochs (10 Hz) at random times with Gaussian pixel noise.
Generated generate(const camera::RigConfig& truth, const std::vector<Vec3>& beacons, int epochs,
                   double speed_mps, double sigma_px, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_px);
  std::uniform_real_distribution<double> offset(-0.045, 0.045);
  const double yaw_rate = 0.05;  // rad/s
  auto pose_at = [&](double t) {
    resect::Pose p;
    const double yaw = 0.3 + yaw_rate * t;
    p.R_world_body = exp_so3(Vec3(0, 0, yaw)) * exp_so3(Vec3(0.01 * std::sin(t), 0.01, 0));
    p.position_m = Vec3(20 + speed_mps * t * std::cos(0.3 + 0.5 * yaw_rate * t),
                        30 + speed_mps * t * std::sin(0.3 + 0.5 * yaw_rate * t), 0.0);
    return p;
  };
  std::vector<std::unique_ptr<camera::CameraModel>> models;
  for (const auto& c : truth.cameras) models.push_back(camera::make_camera(c.params));
  Generated g;
  for (int k = 0; k < epochs; ++k) {
    const double tk = 0.1 * k;
    g.epochs.push_back({static_cast<std::int64_t>(std::llround(tk * 1e9)), pose_at(tk)});
    for (int rep = 0; rep < 2; ++rep) {
      for (std::size_t c = 0; c < truth.cameras.size(); ++c) {
        for (std::size_t b = 0; b < beacons.size(); ++b) {
          // Observations at their own time: the motion model of the refinement (constant
          // velocity and rate from neighbouring epochs) is only approximately right.
          const double t = tk + offset(rng);
          const resect::Pose p = pose_at(t);
          const auto& cam = truth.cameras[c];
          const Vec3 Xb = p.R_world_body.transpose() * (beacons[b] - p.position_m);
          const Vec3 Xc = cam.R_body_camera.transpose() * (Xb - cam.t_body_camera_m);
          Vec2 px;
          if (!models[c]->project(Xc, &px) || !models[c]->in_image(px)) continue;
          if (Xc.norm() > 260) continue;
          FieldObservation o;
          o.t_ns = static_cast<std::int64_t>(std::llround(t * 1e9));
          o.camera = c;
          o.beacon_id = static_cast<std::uint32_t>(b);
          o.beacon_world_m = beacons[b];
          o.pixel = px + Vec2(noise(rng), noise(rng));
          o.sigma_px = sigma_px;
          g.obs.push_back(o);
        }
      }
    }
  }
  return g;
}

// A 1280x720 omnidirectional camera's calibration (OCamCalib's sample values).
camera::OcamParams sample_ocam() {
  camera::OcamParams oc;
  oc.width = 1280;
  oc.height = 720;
  oc.centre_px = Vec2(638.74, 361.32);
  oc.c = 0.999780;
  oc.d = -0.000091;
  oc.e = -0.000002;
  oc.pol = {-239.72, 0, 5.85e-5, -2.64e-7, 5.45e-10};
  return oc;
}

std::vector<Vec3> field_beacons() {
  std::vector<Vec3> b;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 4; ++j) {
      b.emplace_back(-60.0 + 50 * i, -40.0 + 50 * j, 1.0 + 2.5 * ((i + 2 * j) % 4));
    }
  }
  return b;
}

double truth_value(const camera::RigConfig& truth, const camera::RigConfig& start,
                   const ParameterEstimate& p) {
  std::size_t c = 0;
  while (truth.cameras[c].name != p.camera) ++c;
  if (p.name.rfind("rotation_", 0) == 0) {
    const Eigen::AngleAxisd aa(truth.cameras[c].R_body_camera *
                               start.cameras[c].R_body_camera.transpose());
    return (aa.angle() * aa.axis())(p.name.back() - 'x');
  }
  if (p.name.rfind("translation_", 0) == 0)
    return truth.cameras[c].t_body_camera_m(p.name.back() - 'x');
  return get_intrinsic(truth.cameras[c].params, p.name);
}

TEST(FieldRefinement, RecoversFocalErrorAndCameraRotationWithinThreeSigma) {
  const std::uint32_t seed = 8;
  SCOPED_TRACE("seed " + std::to_string(seed));
  const auto truth = default_like_rig();
  const double sigma = 0.05;
  const auto g = generate(truth, field_beacons(), 60, 3.3, sigma, seed);
  ASSERT_GT(g.obs.size(), 1000u);
  // The thesis' kind of error: a 2 % focal error and a 1.5 deg camera rotation.
  camera::RigConfig start = truth;
  for (auto& c : start.cameras) {
    auto& p = std::get<camera::PinholeParams>(c.params);
    p.fx *= 1.02;
    p.fy *= 1.02;
    p.cx += 3;
    p.distortion[0] = 0;
  }
  start.cameras[1].R_body_camera =
      exp_so3(Vec3(0.3, -0.5, 1.2).normalized() * 1.5 * kDeg) * start.cameras[1].R_body_camera;
  // Starting poses a few cm and a tenth of a degree off.
  auto epochs = g.epochs;
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  for (auto& e : epochs) {
    e.pose.position_m += Vec3(n(rng), n(rng), n(rng)) * 0.05;
    e.pose.R_world_body = e.pose.R_world_body * exp_so3(Vec3(n(rng), n(rng), n(rng)) * 0.1 * kDeg);
  }
  FieldOptions opt;
  opt.free = {"fx", "fy", "cx", "cy", "k1", "k2", "rotation"};
  const FieldResult r = refine_field_calibration(start, g.obs, epochs, opt);
  EXPECT_TRUE(r.converged);
  ASSERT_EQ(r.cameras.size(), 2u);
  const double noise_rms = sigma * std::sqrt(2.0);  // of a 2-D pixel error
  for (const auto& c : r.cameras) {
    SCOPED_TRACE(c.camera);
    EXPECT_GT(c.rms_before_px, 10 * noise_rms);
    EXPECT_LT(c.rms_after_px, 1.1 * noise_rms);
    EXPECT_GT(c.rms_after_px, 0.8 * noise_rms);  // below it by the fitted dof
  }
  ASSERT_EQ(r.parameters.size(), 2u * 6 + 3);
  for (const auto& p : r.parameters) {
    SCOPED_TRACE(p.camera + " " + p.name);
    EXPECT_TRUE(p.determined);
    const double t = truth_value(truth, start, p);
    EXPECT_LT(std::abs(p.estimate - t), 3 * p.sigma)
        << "estimate " << p.estimate << " truth " << t << " sigma " << p.sigma;
    EXPECT_LT(p.sigma, 0.1 * p.prior_sigma);
  }
}

// The thesis' trouble (§6.1): an omnidirectional camera whose mirror is tilted against the camera
// by 1.5 deg, and whose centre is 2 px off, calibrated as if aligned. For the central OCamCalib
// model the misalignment is a rotation of the camera's rays, so the camera's rotation takes it up
// (with the centre); the refined rig must put every observed beacon where the true one does.
TEST(FieldRefinement, AnOmniCamerasMirrorTiltIsTakenUpByItsRotationAndCentre) {
  const std::uint32_t seed = 12;
  SCOPED_TRACE("seed " + std::to_string(seed));
  camera::RigConfig truth = default_like_rig();
  camera::OcamParams oc = sample_ocam();
  const Vec3 tilt = Vec3(0.6, -0.8, 0.1).normalized() * 1.5 * kDeg;
  oc.misalignment_rad = tilt;
  truth.cameras[1].name = "omni";
  truth.cameras[1].params = oc;
  const double sigma = 0.05;
  const auto g = generate(truth, field_beacons(), 60, 3.3, sigma, seed);
  std::size_t omni_obs = 0;
  for (const auto& o : g.obs) omni_obs += o.camera == 1;
  ASSERT_GT(omni_obs, 500u);
  camera::RigConfig start = truth;
  auto& so = std::get<camera::OcamParams>(start.cameras[1].params);
  so.misalignment_rad = Vec3::Zero();  // believed aligned
  so.centre_px += Vec2(2.0, -1.5);
  FieldOptions opt;
  opt.free = {"cu", "cv", "rotation"};
  const FieldResult r = refine_field_calibration(start, g.obs, g.epochs, opt);
  EXPECT_TRUE(r.converged);
  const double noise_rms = sigma * std::sqrt(2.0);
  ASSERT_EQ(r.cameras.size(), 2u);
  EXPECT_GT(r.cameras[1].rms_before_px, 10 * noise_rms);
  EXPECT_LT(r.cameras[1].rms_after_px, 1.1 * noise_rms);
  // The refined rig against the true one at every observed beacon, from the true poses: the
  // calibration's own error, without the pixel noise.
  const auto true_model = camera::make_camera(truth.cameras[1].params);
  const auto refined_model = camera::make_camera(r.rig.cameras[1].params);
  double se = 0;
  int n = 0;
  for (const auto& o : g.obs) {
    if (o.camera != 1) continue;
    // The pose at the observation's own time, as generate() drew it: the nearest epoch's
    // differs, but both rigs see the beacon from the same body-frame point.
    const auto k = std::min<std::size_t>(
        g.epochs.size() - 1,
        static_cast<std::size_t>(std::llround(static_cast<double>(o.t_ns) / 1e8)));
    const auto& e = g.epochs[k];
    const Vec3 Xb = e.pose.R_world_body.transpose() * (o.beacon_world_m - e.pose.position_m);
    Vec2 pt, pr;
    const auto& ct = truth.cameras[1];
    const auto& cr = r.rig.cameras[1];
    if (!true_model->project(ct.R_body_camera.transpose() * (Xb - ct.t_body_camera_m), &pt) ||
        !refined_model->project(cr.R_body_camera.transpose() * (Xb - cr.t_body_camera_m), &pr))
      continue;
    se += (pt - pr).squaredNorm();
    ++n;
  }
  ASSERT_GT(n, 500);
  const double calib_error_px = std::sqrt(se / n);
  EXPECT_LT(calib_error_px, 0.05) << "the refined omni camera misplaces the beacons";
  std::printf(
      "[ measured ] omni camera, 1.5 deg mirror tilt + 2.5 px centre: RMS %.4f -> %.4f px "
      "(noise %.4f); calibration error at the beacons %.4f px\n",
      r.cameras[1].rms_before_px, r.cameras[1].rms_after_px, noise_rms, calib_error_px);
  // The rotation it found is the tilt (up to what the centre took of it).
  const Eigen::AngleAxisd rot(r.rig.cameras[1].R_body_camera *
                              start.cameras[1].R_body_camera.transpose());
  const Eigen::AngleAxisd want(truth.cameras[1].R_body_camera * exp_so3(tilt) *
                               start.cameras[1].R_body_camera.transpose());
  EXPECT_NEAR(rot.angle() / kDeg, want.angle() / kDeg, 0.5);
}

TEST(FieldRefinement, BeaconsNearTheImageCentreCannotDetermineK2) {
  const std::uint32_t seed = 3;
  SCOPED_TRACE("seed " + std::to_string(seed));
  camera::RigConfig truth;
  Mat3 fwd;
  fwd << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  truth.cameras.push_back(pinhole("front", fwd, Vec3::Zero()));
  // Beacons far ahead within a few degrees of the optical axis: normalised radius below 0.1,
  // where k2's r^5 is 1e-5 of k1's r^3 effect at the edge.
  std::vector<Vec3> beacons;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 3; ++j)
      beacons.emplace_back(230.0 + 10 * i, -12.0 + 12 * j, 3.0 + 6 * (i % 2));
  }
  std::vector<FieldEpoch> epochs;
  std::vector<FieldObservation> obs;
  auto model = camera::make_camera(truth.cameras[0].params);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int k = 0; k < 30; ++k) {
    resect::Pose p;
    p.position_m = Vec3(0.5 * k, 0.2 * std::sin(k), 0);
    p.R_world_body = exp_so3(Vec3(0, 0, 0.01 * std::sin(0.3 * k)));
    epochs.push_back({k * 100'000'000LL, p});
    for (std::size_t b = 0; b < beacons.size(); ++b) {
      const Vec3 Xc = fwd.transpose() * (p.R_world_body.transpose() * (beacons[b] - p.position_m));
      Vec2 px;
      ASSERT_TRUE(model->project(Xc, &px));
      obs.push_back({k * 100'000'000LL, 0, static_cast<std::uint32_t>(b), beacons[b],
                     px + Vec2(noise(rng), noise(rng)), 0.05});
    }
  }
  FieldOptions opt;
  opt.free = {"fx", "k1", "k2"};
  const FieldResult r = refine_field_calibration(truth, obs, epochs, opt);
  ASSERT_EQ(r.parameters.size(), 3u);
  const auto& k2 = r.parameters[2];
  EXPECT_EQ(k2.name, "k2");
  EXPECT_FALSE(k2.determined);
  EXPECT_EQ(k2.estimate, k2.prior);  // left at its prior value
  EXPECT_EQ(std::get<camera::PinholeParams>(r.rig.cameras[0].params).distortion[1], k2.prior);
  EXPECT_TRUE(r.parameters[0].determined);  // the focal length is
}

TEST(FieldRefinement, IntrinsicJacobiansMatchFiniteDifferences) {
  camera::PinholeParams ph;
  ph.width = 1456;
  ph.height = 1088;
  ph.fx = 811;
  ph.fy = 809;
  ph.cx = 727;
  ph.cy = 543;
  ph.distortion = {-0.1, 0.02, 0.001, -0.002, 0.003, 0, 0, 0};
  camera::FisheyeParams fe;
  fe.width = 1456;
  fe.height = 1088;
  fe.fx = 400;
  fe.fy = 401;
  fe.cx = 728;
  fe.cy = 544;
  fe.alpha = 0.001;
  fe.k = {0.01, -0.002, 0.0005, -0.0001};
  const camera::OcamParams oc = sample_ocam();
  for (const camera::CameraParams& params :
       {camera::CameraParams(ph), camera::CameraParams(fe), camera::CameraParams(oc)}) {
    const auto model = camera::make_camera(params);
    SCOPED_TRACE(std::string(model->kind()));
    Vec3 X;
    ASSERT_TRUE(model->unproject(Vec2(900, 200), &X));
    Vec2 px;
    camera::Mat23 Jr;
    Eigen::Matrix<double, 2, Eigen::Dynamic> J;
    ASSERT_TRUE(project_with_intrinsic_jacobian(*model, params, X, &px, &Jr, &J));
    const auto names = intrinsic_names(params);
    ASSERT_EQ(J.cols(), static_cast<Eigen::Index>(names.size()));
    for (std::size_t i = 0; i < names.size(); ++i) {
      SCOPED_TRACE(names[i]);
      const double v = get_intrinsic(params, names[i]);
      const double h = 1e-6 * std::max(1.0, std::abs(v));
      Vec2 pp, pm;
      auto a = params, b = params;
      set_intrinsic(&a, names[i], v + h);
      set_intrinsic(&b, names[i], v - h);
      ASSERT_TRUE(camera::make_camera(a)->project(X, &pp));
      ASSERT_TRUE(camera::make_camera(b)->project(X, &pm));
      const Vec2 fd = (pp - pm) / (2 * h);
      EXPECT_LT((fd - J.col(static_cast<Eigen::Index>(i))).norm(), 1e-5 * (1 + fd.norm()));
    }
  }
}

TEST(FieldRefinement, NoUsableEpochIsAnErrorWithAHint) {
  const auto rig = default_like_rig();
  std::vector<FieldEpoch> epochs(1);
  std::vector<FieldObservation> obs(2);
  try {
    refine_field_calibration(rig, obs, epochs);
    FAIL();
  } catch (const CalibError& e) {
    EXPECT_NE(std::string(e.what()).find("hint"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lps::calib
