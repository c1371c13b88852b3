// Tests of lps::filter::PoseFilter: straight, turning and model-drawn trajectories with fixes drawn
// from their covariance (error below the raw fixes, NEES/NIS consistent), dropouts bridged and
// refused, outliers gated, re-initialisation after a jump, invalid input, yaw wrap, no allocation,
// and the prediction against finite differences of the model.
#include "filter/pose_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/alloc_counter.hpp"

namespace lps::filter {
namespace {

using resect::Mat3;
using resect::Mat6;
using resect::Vec3;
using Vec6 = Eigen::Matrix<double, 6, 1>;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr std::int64_t kStepNs = 100'000'000;  // 10 Hz fixes
constexpr std::int64_t kT0Ns = 5'000'000'000;  // an arbitrary monotonic start

Mat3 exp_so3(const Vec3& phi) {
  const double t = phi.norm();
  if (t < 1e-12) return Mat3::Identity();
  return Eigen::AngleAxisd(t, phi / t).toRotationMatrix();
}
Vec3 log_so3(const Mat3& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}
Mat3 rz(double yaw) { return Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix(); }
Mat3 rpy(double roll, double pitch, double yaw) {
  return rz(yaw) * Eigen::AngleAxisd(pitch, Vec3::UnitY()).toRotationMatrix() *
         Eigen::AngleAxisd(roll, Vec3::UnitX()).toRotationMatrix();
}

struct Truth {
  Vec3 p = Vec3::Zero();
  Mat3 R = Mat3::Identity();
};

// A resection-like fix covariance: 3 cm horizontal, 6 cm vertical, 0.2/0.2/0.3 degree, with east
// position and yaw correlated (a beacon map off to one side) and some north-roll correlation.
Mat6 fix_covariance() {
  Vec6 sigma;
  sigma << 0.03, 0.03, 0.06, 0.2 * kDeg, 0.2 * kDeg, 0.3 * kDeg;
  Mat6 corr = Mat6::Identity();
  corr(0, 5) = corr(5, 0) = 0.4;
  corr(1, 3) = corr(3, 1) = -0.3;
  corr(0, 1) = corr(1, 0) = 0.2;
  return sigma.asDiagonal() * corr * sigma.asDiagonal();
}

// Fixes drawn from a covariance of the fix's error n = [n_p; n_theta] with p_true = p_meas + n_p
// and R_true = R_meas exp([n_theta]x): truth = fix (+) error on both blocks, as resect::Estimate
// states it (drawing p_meas = p_true + n_p instead would flip the sign of the cross-covariance).
class FixSource {
 public:
  FixSource(std::uint64_t seed, const Mat6& cov) : rng_(seed), cov_(cov), l_(cov.llt().matrixL()) {}
  PoseMeasurement fix(std::int64_t t_ns, const Truth& truth) {
    Vec6 z;
    for (int i = 0; i < 6; ++i) z(i) = normal_(rng_);
    const Vec6 n = l_ * z;
    PoseMeasurement m;
    m.t_ns = t_ns;
    m.pose.position_m = truth.p - n.head<3>();
    m.pose.R_world_body = truth.R * exp_so3(-n.tail<3>());
    m.covariance = cov_;
    return m;
  }
  std::mt19937_64& rng() { return rng_; }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_;
  Mat6 cov_;
  Mat6 l_;
};

// [p_true - p_est; dtheta] with R_true = R_est exp([dtheta]x): the filter's error convention.
Vec6 pose_error(const FilterState& s, const Truth& truth) {
  Vec6 e;
  e.head<3>() = truth.p - s.pose.position_m;
  e.tail<3>() = log_so3(s.pose.R_world_body.transpose() * truth.R);
  return e;
}

double nees(const FilterState& s, const Truth& truth) {
  const Vec6 e = pose_error(s, truth);
  return e.dot(s.pose_covariance().llt().solve(e));
}

struct RunStats {
  int epochs = 0, scored = 0, gated = 0;
  double mean_nees = 0, mean_nis = 0;
  double rms_filtered_pos_m = 0, rms_raw_pos_m = 0;
  double rms_filtered_horizontal_m = 0;
  double rms_filtered_att_rad = 0, rms_raw_att_rad = 0;
  double max_filtered_att_rad = 0;
};

// Runs the filter over truth(k) for k = 0..epochs-1 at 10 Hz; scores epochs after the warm-up.
RunStats run(const std::function<Truth(int)>& truth_at, int epochs, std::uint64_t seed,
             const FilterConfig& config = {}, int warmup = 30) {
  PoseFilter f(config);
  FixSource src(seed, fix_covariance());
  RunStats st;
  double se_f = 0, se_r = 0, sa_f = 0, sa_r = 0, sh_f = 0;
  for (int k = 0; k < epochs; ++k) {
    const std::int64_t t = kT0Ns + k * kStepNs;
    const Truth truth = truth_at(k);
    const PoseMeasurement m = src.fix(t, truth);
    const UpdateResult r = f.update(m);
    if (r == UpdateResult::kGated) ++st.gated;
    const std::optional<FilterState> s = f.predict(t);
    if (!s || k < warmup) continue;
    ++st.scored;
    st.mean_nees += nees(*s, truth);
    st.mean_nis += f.last_nis();
    const Vec6 ef = pose_error(*s, truth);
    se_f += ef.head<3>().squaredNorm();
    sh_f += ef.head<2>().squaredNorm();
    sa_f += ef.tail<3>().squaredNorm();
    st.max_filtered_att_rad = std::max(st.max_filtered_att_rad, ef.tail<3>().norm());
    se_r += (m.pose.position_m - truth.p).squaredNorm();
    sa_r += log_so3(m.pose.R_world_body.transpose() * truth.R).squaredNorm();
  }
  st.epochs = epochs;
  const double n = st.scored;
  st.mean_nees /= n;
  st.mean_nis /= n;
  st.rms_filtered_pos_m = std::sqrt(se_f / n);
  st.rms_filtered_horizontal_m = std::sqrt(sh_f / n);
  st.rms_raw_pos_m = std::sqrt(se_r / n);
  st.rms_filtered_att_rad = std::sqrt(sa_f / n);
  st.rms_raw_att_rad = std::sqrt(sa_r / n);
  return st;
}

void print(const char* name, std::uint64_t seed, const RunStats& s) {
  std::printf(
      "[ measured ] %s seed %llu: %d epochs, NEES mean %.2f (6 dof), NIS mean %.2f, gated %d; "
      "position RMS filtered %.2f cm / raw %.2f cm (ratio %.3f); attitude RMS filtered %.4f deg / "
      "raw %.4f deg (ratio %.3f)\n",
      name, static_cast<unsigned long long>(seed), s.scored, s.mean_nees, s.mean_nis, s.gated,
      100 * s.rms_filtered_pos_m, 100 * s.rms_raw_pos_m, s.rms_filtered_pos_m / s.rms_raw_pos_m,
      s.rms_filtered_att_rad / kDeg, s.rms_raw_att_rad / kDeg,
      s.rms_filtered_att_rad / s.rms_raw_att_rad);
}

// 2.5 m/s heading 30 degrees north of east, slightly tilted, on a gentle slope.
Truth straight(int k) {
  const double t = 0.1 * k;
  const Vec3 v(2.5 * std::cos(30 * kDeg), 2.5 * std::sin(30 * kDeg), 0.05);
  return {Vec3(10, -20, 1.5) + v * t, rpy(1.5 * kDeg, -1.0 * kDeg, 30 * kDeg)};
}

// A tractor turning at 3 m/s on a 20 m radius (yaw rate 0.15 rad/s, one lap in 42 s), rolled 2
// degrees: the body rate is constant, the world velocity turns. Crosses yaw +-180 degrees.
Truth circle(int k) {
  const double t = 0.1 * k, v = 3.0, r = 20.0;
  const double yaw = 100 * kDeg + (v / r) * t;
  return {Vec3(50 + r * std::sin(yaw), 40 - r * std::cos(yaw), 1.2), rpy(2 * kDeg, 0, yaw)};
}

TEST(PoseFilter, StraightLineBeatsRawFixesAndIsConsistent) {
  const std::uint64_t seed = 11;
  const RunStats s = run(straight, 1500, seed);
  print("straight", seed, s);
  EXPECT_EQ(s.gated, 0) << "seed " << seed;
  EXPECT_LT(s.rms_filtered_pos_m, 0.9 * s.rms_raw_pos_m) << "seed " << seed;
  EXPECT_LT(s.rms_filtered_att_rad, 0.9 * s.rms_raw_att_rad) << "seed " << seed;
  EXPECT_GT(s.mean_nees, 3.0) << "seed " << seed;
  EXPECT_LT(s.mean_nees, 9.0) << "seed " << seed;
}

TEST(PoseFilter, TurningBeatsRawFixesAndIsConsistent) {
  const std::uint64_t seed = 12;
  const RunStats s = run(circle, 1500, seed);  // 150 s: three and a half laps
  print("turning", seed, s);
  EXPECT_EQ(s.gated, 0) << "seed " << seed;
  EXPECT_LT(s.rms_filtered_pos_m, 0.9 * s.rms_raw_pos_m) << "seed " << seed;
  EXPECT_LT(s.rms_filtered_att_rad, 0.9 * s.rms_raw_att_rad) << "seed " << seed;
  EXPECT_GT(s.mean_nees, 3.0) << "seed " << seed;
  EXPECT_LT(s.mean_nees, 9.0) << "seed " << seed;
}

// When the truth follows the filter's own model (white acceleration and angular acceleration of
// the configured densities), NEES and NIS must average their dof, 6, closely.
TEST(PoseFilter, ModelDrawnTrajectoryHasNeesAndNisOfSix) {
  const std::uint64_t seed = 13;
  const FilterConfig c;
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::normal_distribution<double> normal;
  const double dt = 0.1;
  // Exact discrete noise of a double integrator, Cholesky factor [[a, 0], [b, d]] times sqrt(q).
  const double a = std::sqrt(dt * dt * dt / 3), b = (dt * dt / 2) / a, d = std::sqrt(dt - b * b);
  std::vector<Truth> truth(2500);
  Vec3 p(0, 0, 1), v(1, 0.5, 0), w(0, 0, 0.05);
  Mat3 r = rz(-40 * kDeg);
  for (Truth& tr : truth) {
    tr = {p, r};
    Vec3 dp, dv, dth, dw;
    for (int i = 0; i < 3; ++i) {
      const double q = i < 2 ? c.accel_psd_horizontal : c.accel_psd_vertical;
      const double z1 = normal(rng), z2 = normal(rng), z3 = normal(rng), z4 = normal(rng);
      dp(i) = std::sqrt(q) * a * z1;
      dv(i) = std::sqrt(q) * (b * z1 + d * z2);
      dth(i) = std::sqrt(c.angular_accel_psd) * a * z3;
      dw(i) = std::sqrt(c.angular_accel_psd) * (b * z3 + d * z4);
    }
    p += v * dt + dp;
    v += dv;
    r = r * exp_so3(w * dt) * exp_so3(dth);
    w += dw;
  }
  const RunStats s = run([&](int k) { return truth[k]; }, 2500, seed, c);
  print("model-drawn", seed, s);
  EXPECT_LE(s.gated, 2) << "seed " << seed;
  EXPECT_NEAR(s.mean_nees, 6.0, 0.6) << "seed " << seed;
  EXPECT_NEAR(s.mean_nis, 6.0, 0.6) << "seed " << seed;
}

// The prediction's state and covariance against finite differences of the constant-velocity
// model: a spinning, tumbling body (0.3 s at up to 1 rad/s), without process noise so that the
// covariance is exactly F P F^T.
TEST(PoseFilter, PredictionMatchesFiniteDifferencesOfTheModel) {
  const std::uint64_t seed = 14;
  FilterConfig c;
  c.accel_psd_horizontal = c.accel_psd_vertical = c.angular_accel_psd = 0;
  const Vec3 w_true(0.3, -0.2, 1.0);
  const auto spin = [&](int k) {
    return Truth{Vec3(2, 1, 0.2) * (0.1 * k), rpy(0.1, -0.2, 2.5) * exp_so3(w_true * (0.1 * k))};
  };
  PoseFilter f(c);
  FixSource src(seed, fix_covariance());
  for (int k = 0; k < 30; ++k) f.update(src.fix(kT0Ns + k * kStepNs, spin(k)));
  const std::int64_t t0 = kT0Ns + 29 * kStepNs, t1 = t0 + 3 * kStepNs;
  const std::optional<FilterState> s0 = f.predict(t0), s1 = f.predict(t1);
  ASSERT_TRUE(s0 && s1);
  const double dt = 0.3;
  ASSERT_GT(s0->angular_rate_body_rps.norm(), 0.9);

  struct Nominal {
    Vec3 p, v, w;
    Mat3 R;
  };
  const auto propagate = [dt](Nominal n) {
    n.p += n.v * dt;
    n.R = n.R * exp_so3(n.w * dt);
    return n;
  };
  const Nominal n0{s0->pose.position_m, s0->velocity_world_mps, s0->angular_rate_body_rps,
                   s0->pose.R_world_body};
  const Nominal n1 = propagate(n0);
  EXPECT_LT((n1.p - s1->pose.position_m).norm(), 1e-12);
  EXPECT_LT((n1.R - s1->pose.R_world_body).norm(), 1e-12);
  EXPECT_EQ(n1.v, s1->velocity_world_mps);
  EXPECT_EQ(n1.w, s1->angular_rate_body_rps);

  // Columns of F L, L L^T = P0, by central differences along each column of L.
  const Mat12 l = s0->covariance.llt().matrixL();
  const auto error_after = [&](const Vec12& d) {
    Nominal n = n0;
    n.p += d.segment<3>(0);
    n.v += d.segment<3>(3);
    n.R = n.R * exp_so3(d.segment<3>(6));
    n.w += d.segment<3>(9);
    n = propagate(n);
    Vec12 e;
    e << n.p - s1->pose.position_m, n.v - s1->velocity_world_mps,
        log_so3(s1->pose.R_world_body.transpose() * n.R), n.w - s1->angular_rate_body_rps;
    return e;
  };
  Mat12 fl;
  for (int j = 0; j < 12; ++j) {
    const double eps = 1e-4 / l.col(j).norm();
    fl.col(j) = (error_after(eps * l.col(j)) - error_after(-eps * l.col(j))) / (2 * eps);
  }
  const Mat12 expected = fl * fl.transpose();
  const double scale = expected.cwiseAbs().maxCoeff();
  EXPECT_LT((expected - s1->covariance).cwiseAbs().maxCoeff(), 1e-6 * scale)
      << "seed " << seed << "\nexpected\n"
      << expected << "\ngot\n"
      << s1->covariance;
}

// Runs 5 s of the straight line and returns the filter; the last fix is at epoch 49.
PoseFilter settled_filter(FixSource* src, const FilterConfig& c = {}) {
  PoseFilter f(c);
  for (int k = 0; k < 50; ++k) f.update(src->fix(kT0Ns + k * kStepNs, straight(k)));
  return f;
}

TEST(PoseFilter, BridgesA300msDropoutAndRefuses600ms) {
  const std::uint64_t seed = 21;
  FixSource src(seed, fix_covariance());
  PoseFilter f = settled_filter(&src);
  const std::int64_t t_last = kT0Ns + 49 * kStepNs;
  const std::optional<FilterState> at_fix = f.predict(t_last);
  ASSERT_TRUE(at_fix);
  EXPECT_FALSE(at_fix->coasting);

  const std::optional<FilterState> coast = f.predict(t_last + 3 * kStepNs);
  ASSERT_TRUE(coast) << "seed " << seed;
  EXPECT_TRUE(coast->coasting);
  EXPECT_NEAR(coast->age_s, 0.3, 1e-12);
  EXPECT_EQ(coast->t_ns, t_last + 3 * kStepNs);
  // The bound grows while coasting, and it holds: the error is inside 4 sigma per axis.
  const Vec3 sigma = coast->position_sigma_m();
  EXPECT_GT(sigma.x(), at_fix->position_sigma_m().x());
  const Vec3 err = straight(52).p - coast->pose.position_m;
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(err(i)), 4 * sigma(i)) << "axis " << i;
  std::printf("[ measured ] coasting 0.3 s: position error %.2f cm, sigma (%.2f, %.2f, %.2f) cm\n",
              100 * err.norm(), 100 * sigma.x(), 100 * sigma.y(), 100 * sigma.z());

  EXPECT_TRUE(f.predict(t_last + 5 * kStepNs));  // exactly max_coast_s: still given
  EXPECT_FALSE(f.predict(t_last + 6 * kStepNs));
  EXPECT_FALSE(f.predict(t_last - 1));  // before the last update: not a prediction

  // The fix after a 0.3 s gap is fused normally.
  PoseFilter bridged = f;
  EXPECT_EQ(bridged.update(src.fix(t_last + 3 * kStepNs, straight(52))), UpdateResult::kAccepted);
  // A fix after 0.6 s starts again from the fix itself.
  const PoseMeasurement late = src.fix(t_last + 6 * kStepNs, straight(55));
  EXPECT_EQ(f.update(late), UpdateResult::kReinitialized);
  const std::optional<FilterState> re = f.predict(late.t_ns);
  ASSERT_TRUE(re);
  EXPECT_EQ(re->pose.position_m, late.pose.position_m);
  EXPECT_TRUE(re->velocity_world_mps.isZero());
}

void expect_same_state(const PoseFilter& f, const FilterState& before, std::int64_t t_ns) {
  const std::optional<FilterState> after = f.predict(t_ns);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->pose.position_m, before.pose.position_m);
  EXPECT_EQ(after->pose.R_world_body, before.pose.R_world_body);
  EXPECT_EQ(after->velocity_world_mps, before.velocity_world_mps);
  EXPECT_EQ(after->angular_rate_body_rps, before.angular_rate_body_rps);
  EXPECT_EQ(after->covariance, before.covariance);
}

// A fix carrying its measured motion (lpsd's cold start: the bearings' rates): at initialisation
// it replaces the priors, so the second fix already knows the velocity; in a running filter it
// is fused after the pose, and one that fails its gate is left out with the pose kept.
TEST(PoseFilter, AMeasuredMotionInitialisesAndIsFused) {
  FixSource src(31, fix_covariance());
  const Vec3 v_true = (straight(1).p - straight(0).p) / 0.1;
  PoseMeasurement first = src.fix(kT0Ns, straight(0));
  first.has_motion = true;
  first.velocity_world_mps = v_true + Vec3(0.01, -0.02, 0.005);
  first.angular_rate_body_rps = Vec3::Zero();
  Mat6 mc = Mat6::Identity() * 0.03 * 0.03;
  mc.bottomRightCorner<3, 3>() = Mat3::Identity() * 0.002 * 0.002;
  first.motion_covariance = mc;
  PoseFilter f{FilterConfig{}};
  ASSERT_EQ(f.update(first), UpdateResult::kInitialized);
  std::optional<FilterState> s = f.predict(kT0Ns);
  ASSERT_TRUE(s);
  EXPECT_NEAR((s->velocity_world_mps - first.velocity_world_mps).norm(), 0, 1e-12);
  EXPECT_NEAR(std::sqrt(s->covariance(3, 3)), 0.03, 1e-9) << "the motion's sigma, not the prior's";
  EXPECT_NEAR(std::sqrt(s->covariance(9, 9)), 0.002, 1e-9);

  // Without the motion the same fix leaves the velocity at the 3 m/s prior.
  PoseFilter plain{FilterConfig{}};
  PoseMeasurement bare = first;
  bare.has_motion = false;
  ASSERT_EQ(plain.update(bare), UpdateResult::kInitialized);
  EXPECT_NEAR(std::sqrt(plain.predict(kT0Ns)->covariance(3, 3)), 3.0, 1e-9);

  // Running: a consistent motion tightens the velocity; a wrong one (5 m/s off) is left out.
  for (int k = 1; k < 20; ++k)
    ASSERT_EQ(f.update(src.fix(kT0Ns + k * kStepNs, straight(k))), UpdateResult::kAccepted);
  PoseFilter g = f;
  PoseMeasurement good = src.fix(kT0Ns + 20 * kStepNs, straight(20));
  PoseMeasurement bad = good;
  good.has_motion = bad.has_motion = true;
  good.velocity_world_mps = v_true;
  bad.velocity_world_mps = v_true + Vec3(5, 0, 0);
  good.angular_rate_body_rps = bad.angular_rate_body_rps = Vec3::Zero();
  good.motion_covariance = bad.motion_covariance = Mat6::Identity() * 0.01 * 0.01;
  PoseMeasurement none = good;
  none.has_motion = false;
  PoseFilter h = f;
  ASSERT_EQ(f.update(good), UpdateResult::kAccepted);
  ASSERT_EQ(g.update(bad), UpdateResult::kAccepted) << "the pose is still good";
  ASSERT_EQ(h.update(none), UpdateResult::kAccepted);
  const FilterState fg = *f.predict(good.t_ns), gb = *g.predict(good.t_ns),
                    hn = *h.predict(good.t_ns);
  EXPECT_LT(fg.covariance(3, 3), 0.5 * hn.covariance(3, 3)) << "the motion was not fused";
  EXPECT_LT((fg.velocity_world_mps - v_true).norm(), 0.03);
  EXPECT_NEAR((gb.velocity_world_mps - hn.velocity_world_mps).norm(), 0, 1e-12)
      << "a motion outside the gate moved the state";
  EXPECT_NEAR(gb.covariance(3, 3), hn.covariance(3, 3), 1e-15);

  // A motion covariance that is not positive definite makes the fix invalid: nothing changes.
  PoseMeasurement broken = src.fix(kT0Ns + 21 * kStepNs, straight(21));
  broken.has_motion = true;
  broken.motion_covariance = -Mat6::Identity();
  EXPECT_EQ(h.update(broken), UpdateResult::kInvalid);
}

TEST(PoseFilter, GatesA5mOutlierAndKeepsTheState) {
  const std::uint64_t seed = 22;
  FixSource src(seed, fix_covariance());
  PoseFilter f = settled_filter(&src);
  EXPECT_NEAR(f.gate_threshold(), 27.856, 0.001);  // chi-square(6) upper 1e-4 quantile
  const std::int64_t t = kT0Ns + 50 * kStepNs;
  const std::optional<FilterState> before = f.predict(t);
  ASSERT_TRUE(before);
  PoseMeasurement outlier = src.fix(t, straight(50));
  outlier.pose.position_m += Vec3(5, 0, 0);
  EXPECT_EQ(f.update(outlier), UpdateResult::kGated) << "seed " << seed;
  EXPECT_GT(f.last_nis(), f.gate_threshold());
  EXPECT_EQ(f.consecutive_rejections(), 1);
  expect_same_state(f, *before, t);

  EXPECT_EQ(f.update(src.fix(t + kStepNs, straight(51))), UpdateResult::kAccepted);
  EXPECT_EQ(f.consecutive_rejections(), 0);
  EXPECT_LT(f.last_nis(), f.gate_threshold());
}

TEST(PoseFilter, ReinitialisesToANewTruthAfterRepeatedRejections) {
  const std::uint64_t seed = 23;
  FixSource src(seed, fix_covariance());
  FilterConfig c;
  c.max_coast_s = 2.0;  // so that it is the rejection count, not the coast limit, that decides
  PoseFilter f = settled_filter(&src, c);
  // The vehicle was somewhere else all along (e.g. the first fixes came from a wrong ambiguity
  // decision): the truth jumps 5 m and 20 degrees of yaw.
  const auto jumped = [](int k) {
    Truth t = straight(k);
    t.p += Vec3(4, -3, 0);
    t.R = rz(20 * kDeg) * t.R;
    return t;
  };
  for (int k = 50; k < 50 + c.reinit_after_rejections; ++k) {
    EXPECT_EQ(f.update(src.fix(kT0Ns + k * kStepNs, jumped(k))), UpdateResult::kGated) << k;
  }
  EXPECT_EQ(f.consecutive_rejections(), c.reinit_after_rejections);
  const int k_re = 50 + c.reinit_after_rejections;
  const PoseMeasurement m = src.fix(kT0Ns + k_re * kStepNs, jumped(k_re));
  EXPECT_EQ(f.update(m), UpdateResult::kReinitialized);
  EXPECT_EQ(f.consecutive_rejections(), 0);
  std::optional<FilterState> s = f.predict(m.t_ns);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->pose.position_m, m.pose.position_m);
  EXPECT_EQ(s->pose.R_world_body, m.pose.R_world_body);
  // And it tracks the new truth from there.
  int accepted = 0;
  for (int k = k_re + 1; k < k_re + 40; ++k) {
    accepted += f.update(src.fix(kT0Ns + k * kStepNs, jumped(k))) == UpdateResult::kAccepted;
  }
  EXPECT_EQ(accepted, 39);
  s = f.predict(kT0Ns + (k_re + 39) * kStepNs);
  ASSERT_TRUE(s);
  EXPECT_LT((s->pose.position_m - jumped(k_re + 39).p).norm(), 0.1) << "seed " << seed;
  EXPECT_LT(pose_error(*s, jumped(k_re + 39)).tail<3>().norm(), 0.5 * kDeg) << "seed " << seed;
}

TEST(PoseFilter, InvalidFixesChangeNothing) {
  const std::uint64_t seed = 24;
  FixSource src(seed, fix_covariance());
  PoseFilter fresh{FilterConfig{}};
  PoseMeasurement nan_fix = src.fix(kT0Ns, straight(0));
  nan_fix.pose.position_m.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(fresh.update(nan_fix), UpdateResult::kInvalid);
  EXPECT_FALSE(fresh.initialized());
  EXPECT_FALSE(fresh.predict(kT0Ns));

  PoseFilter f = settled_filter(&src);
  const std::int64_t t_last = kT0Ns + 49 * kStepNs;
  const std::optional<FilterState> before = f.predict(t_last);
  ASSERT_TRUE(before);

  EXPECT_EQ(f.update(src.fix(t_last - 1'000'000, straight(49))), UpdateResult::kInvalid);
  PoseMeasurement m = src.fix(t_last + kStepNs, straight(50));
  m.pose.position_m.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.update(m), UpdateResult::kInvalid);
  m = src.fix(t_last + kStepNs, straight(50));
  m.pose.R_world_body(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(f.update(m), UpdateResult::kInvalid);
  m = src.fix(t_last + kStepNs, straight(50));
  m.covariance(4, 4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.update(m), UpdateResult::kInvalid);
  m = src.fix(t_last + kStepNs, straight(50));
  m.covariance(2, 2) = -1e-4;  // not positive definite
  EXPECT_EQ(f.update(m), UpdateResult::kInvalid);
  m = src.fix(t_last + kStepNs, straight(50));
  m.pose.R_world_body *= 1.01;  // not a rotation
  EXPECT_EQ(f.update(m), UpdateResult::kInvalid);
  m = src.fix(t_last + kStepNs, straight(50));
  m.pose.R_world_body.col(2) *= -1;  // a reflection
  EXPECT_EQ(f.update(m), UpdateResult::kInvalid);
  EXPECT_EQ(f.consecutive_rejections(), 0);
  expect_same_state(f, *before, t_last);

  // A gated fix still counts for time order: an older one after it is refused.
  PoseMeasurement outlier = src.fix(t_last + 2 * kStepNs, straight(51));
  outlier.pose.position_m.z() += 5;
  EXPECT_EQ(f.update(outlier), UpdateResult::kGated);
  EXPECT_EQ(f.update(src.fix(t_last + kStepNs, straight(50))), UpdateResult::kInvalid);
  EXPECT_EQ(f.update(src.fix(t_last + 2 * kStepNs, straight(51))), UpdateResult::kAccepted);
}

// Yaw from 170 through 180 to -100 degrees at 0.4 rad/s: the innovation is a rotation, not a
// difference of angles, so nothing jumps by 360 degrees.
TEST(PoseFilter, YawWrapsAroundPlusMinus180) {
  const std::uint64_t seed = 25;
  const auto wrap = [](int k) {
    const double t = 0.1 * k, yaw = 170 * kDeg + 0.4 * t;
    return Truth{Vec3(1, 2, 0.5) * t, rpy(0.5 * kDeg, 1 * kDeg, yaw)};
  };
  PoseFilter f{FilterConfig{}};
  FixSource src(seed, fix_covariance());
  double max_err = 0;
  bool crossed = false;
  for (int k = 0; k < 40; ++k) {
    const Truth tr = wrap(k);
    ASSERT_NE(f.update(src.fix(kT0Ns + k * kStepNs, tr)), UpdateResult::kGated) << k;
    const std::optional<FilterState> s = f.predict(kT0Ns + k * kStepNs);
    ASSERT_TRUE(s);
    const double yaw = resect::roll_pitch_yaw(s->pose.R_world_body).yaw_rad;
    crossed = crossed || yaw < 0;
    if (k >= 10) max_err = std::max(max_err, pose_error(*s, tr).tail<3>().norm());
  }
  EXPECT_TRUE(crossed);
  EXPECT_LT(max_err, 1.0 * kDeg) << "seed " << seed;
  std::printf("[ measured ] yaw wrap: max attitude error %.3f deg\n", max_err / kDeg);
}

// The interacting multiple models (pose_filter.hpp): a quiet model beside the manoeuvring one.
FilterConfig imm_config(const FilterConfig& base = {}) {
  FilterConfig c = base;
  c.quiet_accel_psd_horizontal = 0.04 * c.accel_psd_horizontal;
  return c;
}

TEST(PoseFilter, TheQuietModelSmoothsASteadyPassAndStaysConsistent) {
  const std::uint64_t seed = 31;
  const RunStats one = run(straight, 1500, seed);
  const RunStats imm = run(straight, 1500, seed, imm_config());
  print("straight, one model", seed, one);
  print("straight, IMM", seed, imm);
  EXPECT_EQ(imm.gated, 0);
  // The quiet model averages over seconds: the horizontal error well below the single model's
  // (the vertical one is the same: the models differ in their horizontal noise only).
  std::printf("[ measured ] straight: horizontal RMS one model %.2f cm, IMM %.2f cm\n",
              100 * one.rms_filtered_horizontal_m, 100 * imm.rms_filtered_horizontal_m);
  EXPECT_LT(imm.rms_filtered_horizontal_m, 0.8 * one.rms_filtered_horizontal_m);
  EXPECT_GT(imm.mean_nees, 3.0);
  EXPECT_LT(imm.mean_nees, 9.0);
  PoseFilter f{imm_config()};
  FixSource src(seed, fix_covariance());
  for (int k = 0; k < 300; ++k) f.update(src.fix(kT0Ns + k * kStepNs, straight(k)));
  const std::optional<FilterState> s = f.predict(kT0Ns + 299 * kStepNs);
  ASSERT_TRUE(s);
  EXPECT_GT(s->quiet_probability, 0.9);
  const std::optional<FilterState> single = PoseFilter{FilterConfig{}}.predict(kT0Ns);
  EXPECT_FALSE(single);
}

// A tractor at 3.4 m/s braking at 1.7 m/s^2 to a stop (2 s) and standing: fixes of 5 mm.
Truth braking(int k) {
  const double t = 0.1 * k, v0 = 3.4, a = 1.7, t_brake = 20.0, t_stop = t_brake + v0 / a;
  double x;
  if (t < t_brake)
    x = v0 * t;
  else if (t < t_stop)
    x = v0 * t - 0.5 * a * (t - t_brake) * (t - t_brake);
  else
    x = v0 * t_brake + 0.5 * v0 * v0 / a;
  return {Vec3(x, 5.0, 1.0), rpy(0, 0, 0)};
}

struct BrakingRun {
  double rms_steady_m = 0;   // 5-20 s: the pass
  double max_braking_m = 0;  // 20-24 s: braking and the first 2 s standing
  double max_braking_z = 0;  // the largest horizontal error over its sigma there
  int gated = 0;
  double min_quiet_probability = 1, last_quiet_probability = 0;
};

BrakingRun run_braking(const FilterConfig& c, std::uint64_t seed) {
  Mat6 cov = Mat6::Zero();
  cov.diagonal() << 2.5e-5, 2.5e-5, 1e-4, 1e-6, 1e-6, 1e-6;  // 5 mm, 5 mm, 1 cm, 0.06 deg
  FixSource src(seed, cov);
  PoseFilter f(c);
  BrakingRun r;
  double se = 0;
  int n = 0;
  for (int k = 0; k < 300; ++k) {
    const std::int64_t t = kT0Ns + k * kStepNs;
    if (f.update(src.fix(t, braking(k))) == UpdateResult::kGated) ++r.gated;
    const std::optional<FilterState> s = f.predict(t);
    if (!s) continue;
    const double e = (s->pose.position_m - braking(k).p).head<2>().norm();
    if (k >= 50 && k < 200) {
      se += e * e;
      ++n;
    }
    if (k >= 200 && k < 240) {
      r.max_braking_m = std::max(r.max_braking_m, e);
      r.max_braking_z = std::max(r.max_braking_z, e / s->position_sigma_m().head<2>().norm());
      r.min_quiet_probability = std::min(r.min_quiet_probability, s->quiet_probability);
    }
    r.last_quiet_probability = s->quiet_probability;
  }
  r.rms_steady_m = std::sqrt(se / n);
  return r;
}

TEST(PoseFilter, TheManoeuvringModelTakesOverWhileBraking) {
  const std::uint64_t seed = 32;
  FilterConfig manoeuvring;
  manoeuvring.accel_psd_horizontal = 0.05;  // lpsd's default.yaml
  FilterConfig quiet = manoeuvring;
  quiet.accel_psd_horizontal = 0.002;
  FilterConfig imm = manoeuvring;
  imm.quiet_accel_psd_horizontal = 0.002;
  const BrakingRun m = run_braking(manoeuvring, seed);
  const BrakingRun q = run_braking(quiet, seed);
  const BrakingRun i = run_braking(imm, seed);
  std::printf(
      "[ measured ] braking 1.7 m/s^2, 5 mm fixes: steady RMS / braking max / gated: manoeuvring "
      "%.2f / %.2f cm / %d, quiet %.2f / %.2f cm / %d, IMM %.2f / %.2f cm / %d (quiet "
      "probability min %.3f while braking, %.3f at the end); braking error / sigma max: "
      "manoeuvring %.2f, IMM %.2f\n",
      100 * m.rms_steady_m, 100 * m.max_braking_m, m.gated, 100 * q.rms_steady_m,
      100 * q.max_braking_m, q.gated, 100 * i.rms_steady_m, 100 * i.max_braking_m, i.gated,
      i.min_quiet_probability, i.last_quiet_probability, m.max_braking_z, i.max_braking_z);
  // On the pass the IMM is the quiet model; braking, the manoeuvring one; no fix gated.
  EXPECT_LT(i.rms_steady_m, 0.88 * m.rms_steady_m);
  EXPECT_LT(i.rms_steady_m, 1.05 * q.rms_steady_m);
  EXPECT_LT(i.max_braking_m, 0.5 * q.max_braking_m);
  EXPECT_LT(i.max_braking_m, 1.5 * m.max_braking_m);
  EXPECT_EQ(i.gated, 0);
  // The braking's first fixes, before the probabilities move, are no further outside their sigma
  // than the manoeuvring model's alone (the output's position covariance is at least its).
  EXPECT_LT(i.max_braking_z, 1.1 * m.max_braking_z);
  EXPECT_LT(i.min_quiet_probability, 0.2);
  EXPECT_GT(i.last_quiet_probability, 0.8);
}

TEST(PoseFilter, NoAllocationInUpdateOrPredict) {
  for (const FilterConfig& config : {FilterConfig{}, imm_config()}) {
    FixSource src(26, fix_covariance());
    PoseFilter f{config};
    std::vector<PoseMeasurement> fixes;
    for (int k = 0; k < 600; ++k) fixes.push_back(src.fix(kT0Ns + k * kStepNs, circle(k)));
    fixes[300].pose.position_m.x() += 10;  // one gated
    long allocations = 0;
    double sum = 0;
    for (int k = 0; k < 600; ++k) {
      const long before = test::allocation_count();
      f.update(fixes[k]);
      const std::optional<FilterState> s = f.predict(fixes[k].t_ns + kStepNs / 2);
      allocations += test::allocation_count() - before;
      if (s) sum += s->pose.position_m.x();
    }
    EXPECT_NE(sum, 0);
    EXPECT_EQ(allocations, 0) << (config.quiet_accel_psd_horizontal > 0 ? "IMM" : "one model");
  }
}

TEST(PoseFilter, ConfigValidationNamesTheField) {
  const auto expect_throws = [](const FilterConfig& c, const std::string& field) {
    try {
      c.validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
    EXPECT_THROW(PoseFilter{c}, std::invalid_argument) << field;
  };
  EXPECT_NO_THROW(FilterConfig{}.validate());
  FilterConfig c;
  c.accel_psd_horizontal = -1;
  expect_throws(c, "accel_psd_horizontal");
  c = {};
  c.accel_psd_vertical = std::numeric_limits<double>::quiet_NaN();
  expect_throws(c, "accel_psd_vertical");
  c = {};
  c.angular_accel_psd = std::numeric_limits<double>::infinity();
  expect_throws(c, "angular_accel_psd");
  c = {};
  c.max_coast_s = 0;
  expect_throws(c, "max_coast_s");
  c = {};
  c.gate_probability = 1;
  expect_throws(c, "gate_probability");
  c = {};
  c.reinit_after_rejections = 0;
  expect_throws(c, "reinit_after_rejections");
  c = {};
  c.init_velocity_sigma_mps = 0;
  expect_throws(c, "init_velocity_sigma_mps");
  c = {};
  c.init_rate_sigma_rps = -0.1;
  expect_throws(c, "init_rate_sigma_rps");
  c = {};
  c.quiet_accel_psd_horizontal = c.accel_psd_horizontal;  // not quieter
  expect_throws(c, "quiet_accel_psd_horizontal");
  c.quiet_accel_psd_horizontal = -0.01;
  expect_throws(c, "quiet_accel_psd_horizontal");
  c = imm_config();
  EXPECT_NO_THROW(c.validate());
  c.quiet_mean_duration_s = 0;
  expect_throws(c, "quiet_mean_duration_s");
  c = imm_config();
  c.manoeuvre_mean_duration_s = std::numeric_limits<double>::quiet_NaN();
  expect_throws(c, "manoeuvre_mean_duration_s");
}

TEST(PoseFilter, ResultNamesAndReset) {
  EXPECT_EQ(to_string(UpdateResult::kInitialized), "initialized");
  EXPECT_EQ(to_string(UpdateResult::kAccepted), "accepted");
  EXPECT_EQ(to_string(UpdateResult::kGated), "gated");
  EXPECT_EQ(to_string(UpdateResult::kReinitialized), "reinitialized");
  EXPECT_EQ(to_string(UpdateResult::kInvalid), "invalid");
  FixSource src(27, fix_covariance());
  PoseFilter f{FilterConfig{}};
  const PoseMeasurement m = src.fix(kT0Ns, straight(0));
  EXPECT_EQ(f.update(m), UpdateResult::kInitialized);
  ASSERT_TRUE(f.initialized());
  const std::optional<FilterState> s = f.predict(kT0Ns);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->pose_covariance(), m.covariance);
  EXPECT_NEAR(s->covariance(3, 3), 9.0, 1e-12);   // init_velocity_sigma_mps^2
  EXPECT_NEAR(s->covariance(9, 9), 0.25, 1e-12);  // init_rate_sigma_rps^2
  f.reset();
  EXPECT_FALSE(f.initialized());
  EXPECT_FALSE(f.predict(kT0Ns));
  EXPECT_EQ(f.update(src.fix(kT0Ns - kStepNs, straight(0))), UpdateResult::kInitialized);
}

}  // namespace
}  // namespace lps::filter
