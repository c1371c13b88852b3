// In-field refinement: bundle adjustment over epoch poses and the rig calibration. Method and
// gauge: field_refinement.hpp.
#include "calib/field_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <utility>

#include <Eigen/Dense>

namespace lps::calib {
namespace {

using camera::Mat23;
using camera::Mat3;
using camera::Vec2;
using camera::Vec3;
using Mat26 = Eigen::Matrix<double, 2, 6>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;
using Mat2X = Eigen::Matrix<double, 2, Eigen::Dynamic>;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Mat3 exp_so3(const Vec3& w) {
  const double th = w.norm();
  if (th < 1e-12) return Mat3::Identity() + skew(w);
  return Eigen::AngleAxisd(th, w / th).toRotationMatrix();
}

Vec3 log_so3(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

enum class Kind { kIntrinsic, kRotation, kTranslation };

struct Param {
  std::size_t camera = 0;
  Kind kind = Kind::kIntrinsic;
  std::string name;  // intrinsic name, or the axis-suffixed extrinsic name
  int index = 0;     // intrinsic: index in intrinsic_names; extrinsic: axis
  double prior = 0, prior_sigma = 1;
};

struct State {
  camera::RigConfig rig;
  std::vector<resect::Pose> poses;  // per used epoch
};

struct Link {                      // one observation, resolved against the epochs
  std::size_t obs = 0, epoch = 0;  // epoch: index into the used epochs
  double dt_s = 0;
};

struct Motion {
  Vec3 velocity = Vec3::Zero();   // world, m/s
  Vec3 body_rate = Vec3::Zero();  // rad/s, right perturbation of R_world_body
};

double param_value(const State& s, const camera::RigConfig& prior_rig, const Param& p) {
  const auto& cam = s.rig.cameras[p.camera];
  switch (p.kind) {
    case Kind::kIntrinsic:
      return get_intrinsic(cam.params, p.name);
    case Kind::kRotation:
      return log_so3(cam.R_body_camera *
                     prior_rig.cameras[p.camera].R_body_camera.transpose())(p.index);
    case Kind::kTranslation:
      return cam.t_body_camera_m(p.index);
  }
  return 0;
}

// Applies a calibration step dx (and pose steps) to a copy of the state.
State apply_step(const State& s, const std::vector<Param>& params, const VecX& dc,
                 const std::vector<Vec6>& dp) {
  State out = s;
  std::vector<Vec3> drot(out.rig.cameras.size(), Vec3::Zero());
  for (std::size_t i = 0; i < params.size(); ++i) {
    const Param& p = params[i];
    auto& cam = out.rig.cameras[p.camera];
    switch (p.kind) {
      case Kind::kIntrinsic:
        set_intrinsic(&cam.params, p.name, get_intrinsic(cam.params, p.name) + dc(i));
        break;
      case Kind::kRotation:
        drot[p.camera](p.index) = dc(i);
        break;
      case Kind::kTranslation:
        cam.t_body_camera_m(p.index) += dc(i);
        break;
    }
  }
  for (std::size_t c = 0; c < drot.size(); ++c) {
    if (!drot[c].isZero()) {
      out.rig.cameras[c].R_body_camera = exp_so3(drot[c]) * out.rig.cameras[c].R_body_camera;
    }
  }
  for (std::size_t k = 0; k < out.poses.size(); ++k) {
    auto& pose = out.poses[k];
    pose.R_world_body = pose.R_world_body * exp_so3(dp[k].head<3>());
    pose.position_m += dp[k].tail<3>();
  }
  return out;
}

class Problem {
 public:
  void set_motion(std::vector<Motion> m) { motion_ = std::move(m); }

  Problem(const std::vector<FieldObservation>& obs, std::vector<Link> links,
          std::vector<Motion> motion, camera::RigConfig prior_rig, const FieldOptions& opt)
      : obs_(obs),
        links_(std::move(links)),
        motion_(std::move(motion)),
        prior_rig_(std::move(prior_rig)),
        opt_(opt) {}

  std::vector<std::unique_ptr<camera::CameraModel>> models(const State& s) const {
    std::vector<std::unique_ptr<camera::CameraModel>> m;
    for (const auto& c : s.rig.cameras) m.push_back(camera::make_camera(c.params));
    return m;
  }

  // Residual (whitened, predicted - observed) and Jacobians of one link; false if not imaged.
  bool linearize(const State& s, const std::vector<std::unique_ptr<camera::CameraModel>>& m,
                 const Link& l, const std::vector<Param>& params, Vec2* r, Mat26* Jp,
                 Mat2X* Jc) const {
    const FieldObservation& o = obs_[l.obs];
    const auto& cam = s.rig.cameras[o.camera];
    const resect::Pose& pose = s.poses[l.epoch];
    const Motion& mo = motion_[l.epoch];
    const Mat3 E = exp_so3(mo.body_rate * l.dt_s);
    const Vec3 p = pose.position_m + mo.velocity * l.dt_s;
    const Vec3 Y = pose.R_world_body.transpose() * (o.beacon_world_m - p);
    const Vec3 Xb = E.transpose() * Y;
    const Vec3 d = Xb - cam.t_body_camera_m;
    const Vec3 Xc = cam.R_body_camera.transpose() * d;
    Vec2 px;
    Mat23 Jray;
    Mat2X Jint;
    if (!project_with_intrinsic_jacobian(*m[o.camera], cam.params, Xc, &px, &Jray, &Jint)) {
      return false;
    }
    const double inv = 1.0 / o.sigma_px;
    *r = (px - o.pixel) * inv;
    if (Jp != nullptr) {
      const Mat23 Jb = Jray * cam.R_body_camera.transpose() * inv;  // d px / d Xb, whitened
      Jp->leftCols<3>() = Jb * E.transpose() * skew(Y);
      Jp->rightCols<3>() = -Jb * E.transpose() * pose.R_world_body.transpose();
      Jc->setZero(2, static_cast<Eigen::Index>(params.size()));
      for (std::size_t i = 0; i < params.size(); ++i) {
        const Param& q = params[i];
        if (q.camera != o.camera) continue;
        const auto col = static_cast<Eigen::Index>(i);
        switch (q.kind) {
          case Kind::kIntrinsic:
            Jc->col(col) = Jint.col(q.index) * inv;
            break;
          case Kind::kRotation:
            Jc->col(col) = (Jb * skew(d)).col(q.index);
            break;
          case Kind::kTranslation:
            Jc->col(col) = -Jb.col(q.index);
            break;
        }
      }
    }
    return true;
  }

  double huber_weight(double s) const { return s <= opt_.huber_k ? 1.0 : opt_.huber_k / s; }
  double huber_cost(double s) const {
    return s <= opt_.huber_k ? s * s : 2 * opt_.huber_k * s - opt_.huber_k * opt_.huber_k;
  }

  double prior_cost(const State& s, const std::vector<Param>& params) const {
    double c = 0;
    for (const Param& p : params) {
      const double z = (param_value(s, prior_rig_, p) - p.prior) / p.prior_sigma;
      c += z * z;
    }
    return c;
  }

  double cost(const State& s, const std::vector<Param>& params) const {
    const auto m = models(s);
    double c = 0;
    Vec2 r;
    for (const Link& l : links_) {
      if (linearize(s, m, l, params, &r, nullptr, nullptr)) c += huber_cost(r.norm());
    }
    return c + prior_cost(s, params);
  }

  struct Normal {
    std::vector<Mat6> App;
    std::vector<Mat6X> Apc;
    std::vector<Vec6> bp;
    MatX Acc;
    VecX bc;
    double chi2 = 0;
    std::size_t n = 0;
  };

  Normal build(const State& s, const std::vector<Param>& params, bool with_prior) const {
    const auto nc = static_cast<Eigen::Index>(params.size());
    Normal N;
    N.App.assign(s.poses.size(), Mat6::Zero());
    N.Apc.assign(s.poses.size(), Mat6X::Zero(6, nc));
    N.bp.assign(s.poses.size(), Vec6::Zero());
    N.Acc = MatX::Zero(nc, nc);
    N.bc = VecX::Zero(nc);
    const auto m = models(s);
    Vec2 r;
    Mat26 Jp;
    Mat2X Jc;
    for (const Link& l : links_) {
      if (!linearize(s, m, l, params, &r, &Jp, &Jc)) continue;
      const double w = huber_weight(r.norm());
      N.chi2 += w * r.squaredNorm();
      N.n += 2;
      N.App[l.epoch] += w * Jp.transpose() * Jp;
      N.Apc[l.epoch] += w * Jp.transpose() * Jc;
      N.bp[l.epoch] += w * Jp.transpose() * r;
      N.Acc += w * Jc.transpose() * Jc;
      N.bc += w * Jc.transpose() * r;
    }
    if (with_prior) {
      for (Eigen::Index i = 0; i < nc; ++i) {
        const Param& p = params[static_cast<std::size_t>(i)];
        const double sg2 = p.prior_sigma * p.prior_sigma;
        N.Acc(i, i) += 1.0 / sg2;
        N.bc(i) += (param_value(s, prior_rig_, p) - p.prior) / sg2;
      }
    }
    return N;
  }

  // Schur complement onto the calibration parameters (lambda: Marquardt damping).
  static MatX reduced(const Normal& N, double lambda, VecX* g, std::vector<Mat6>* Ainv) {
    MatX S = N.Acc;
    S.diagonal() += lambda * N.Acc.diagonal().cwiseMax(1e-9);
    *g = N.bc;
    Ainv->resize(N.App.size());
    for (std::size_t k = 0; k < N.App.size(); ++k) {
      Mat6 A = N.App[k];
      A.diagonal() += lambda * N.App[k].diagonal().cwiseMax(1e-9);
      (*Ainv)[k] = A.ldlt().solve(Mat6::Identity());
      S -= N.Apc[k].transpose() * (*Ainv)[k] * N.Apc[k];
      *g -= N.Apc[k].transpose() * (*Ainv)[k] * N.bp[k];
    }
    return S;
  }

  // S x = b with Jacobi scaling (parameters span k2 ~ 1e-5 to f ~ 1e3 in their effect), through
  // a pivoted LDLT.
  static VecX solve_scaled(const MatX& S, const VecX& b) {
    const VecX d = S.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
    const MatX Ss = d.asDiagonal() * S * d.asDiagonal();
    return d.asDiagonal() * VecX(Ss.ldlt().solve(d.asDiagonal() * b));
  }

  // Levenberg-Marquardt. Returns the iterations taken.
  int solve(State* s, const std::vector<Param>& params, bool* converged) const {
    double lambda = 1e-4;
    double c = cost(*s, params);
    *converged = false;
    int it = 0;
    for (; it < opt_.max_iterations; ++it) {
      const Normal N = build(*s, params, true);
      bool accepted = false;
      for (int tries = 0; tries < 12 && !accepted; ++tries) {
        VecX g;
        std::vector<Mat6> Ainv;
        const MatX S = reduced(N, lambda, &g, &Ainv);
        const VecX dc = params.empty() ? VecX() : solve_scaled(S, -g);
        std::vector<Vec6> dp(N.App.size());
        for (std::size_t k = 0; k < N.App.size(); ++k) {
          dp[k] = -Ainv[k] * (N.bp[k] + (params.empty() ? Vec6::Zero() : Vec6(N.Apc[k] * dc)));
        }
        State trial;
        try {
          trial = apply_step(*s, params, dc, dp);
        } catch (const std::exception&) {  // a model rejected the parameters: damp more
          lambda *= 4;
          continue;
        }
        double ct = std::numeric_limits<double>::infinity();
        try {
          ct = cost(trial, params);
        } catch (const std::exception&) {
        }
        if (std::getenv("LPS_CALIB_DEBUG") != nullptr) {
          std::fprintf(stderr, "it %d lambda %g cost %g -> %g\n", it, lambda, c, ct);
        }
        if (ct <= c) {
          const double rel = (c - ct) / std::max(c, 1e-30);
          *s = std::move(trial);
          c = ct;
          lambda = std::max(lambda / 3, 1e-12);
          accepted = true;
          if (rel < 1e-7) {
            *converged = true;
            return it + 1;
          }
        } else {
          lambda *= 4;
        }
      }
      if (!accepted) {  // no descent at any damping: at the minimum to numerical precision
        *converged = true;
        return it + 1;
      }
    }
    return it;
  }

  double noise_rms_px(std::size_t camera) const {
    double sum = 0;
    std::size_t n = 0;
    for (const Link& l : links_) {
      if (obs_[l.obs].camera != camera) continue;
      sum += 2 * obs_[l.obs].sigma_px * obs_[l.obs].sigma_px;
      ++n;
    }
    return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
  }

  double rms_px(const State& s, std::size_t camera, std::size_t* n) const {
    const auto m = models(s);
    double sum = 0;
    *n = 0;
    Vec2 r;
    for (const Link& l : links_) {
      if (obs_[l.obs].camera != camera) continue;
      if (!linearize(s, m, l, {}, &r, nullptr, nullptr)) continue;
      sum += (r * obs_[l.obs].sigma_px).squaredNorm();
      ++*n;
    }
    return *n > 0 ? std::sqrt(sum / static_cast<double>(*n)) : 0.0;
  }

 private:
  const std::vector<FieldObservation>& obs_;
  std::vector<Link> links_;
  std::vector<Motion> motion_;
  camera::RigConfig prior_rig_;
  const FieldOptions& opt_;
};

// Velocity and body rate at each pose from the poses about motion_window_s before and after it
// (a central difference over a wide baseline, so pose noise hardly enters).
std::vector<Motion> motion_from(const std::vector<std::int64_t>& t_ns,
                                const std::vector<resect::Pose>& poses, double window_s) {
  std::vector<Motion> out(poses.size());
  const auto w = static_cast<std::int64_t>(window_s * 1e9);
  std::size_t a = 0, b = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    while (t_ns[k] - t_ns[a] > w) ++a;
    if (b < k) b = k;
    while (b + 1 < poses.size() && t_ns[b + 1] - t_ns[k] <= w) ++b;
    const double span = static_cast<double>(t_ns[b] - t_ns[a]) * 1e-9;
    if (b > a && span > 0) {
      out[k].velocity = (poses[b].position_m - poses[a].position_m) / span;
      out[k].body_rate = log_so3(poses[a].R_world_body.transpose() * poses[b].R_world_body) / span;
    }
  }
  return out;
}

double prior_sigma_for(const camera::CameraParams& params, const std::string& name,
                       const FieldOptions& o) {
  if (name == "fx" || name == "fy" || name == "f")
    return o.prior_focal_rel * get_intrinsic(params, name);
  if (name == "cx" || name == "cy" || name == "cu" || name == "cv") return o.prior_centre_px;
  if (name == "k1") return o.prior_k1;
  if (name == "k2") return o.prior_k2;
  if (name == "k3") return o.prior_k3;
  if (name == "k4") return o.prior_k4;
  if (name == "p1" || name == "p2") return o.prior_p;
  return o.prior_affine;  // c, d, e
}

const char* kAxis[3] = {"x", "y", "z"};

}  // namespace

std::vector<std::string> intrinsic_names(const camera::CameraParams& params) {
  if (std::holds_alternative<camera::PinholeParams>(params)) {
    return {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "f"};
  }
  if (std::holds_alternative<camera::FisheyeParams>(params)) {
    return {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4", "f"};
  }
  return {"cu", "cv", "c", "d", "e"};
}

namespace {
double* intrinsic_ref(camera::CameraParams* params, const std::string& n) {
  if (auto* p = std::get_if<camera::PinholeParams>(params)) {
    if (n == "fx") return &p->fx;
    if (n == "fy") return &p->fy;
    if (n == "cx") return &p->cx;
    if (n == "cy") return &p->cy;
    if (n == "k1") return &p->distortion[0];
    if (n == "k2") return &p->distortion[1];
    if (n == "p1") return &p->distortion[2];
    if (n == "p2") return &p->distortion[3];
    if (n == "k3") return &p->distortion[4];
  } else if (auto* f = std::get_if<camera::FisheyeParams>(params)) {
    if (n == "fx") return &f->fx;
    if (n == "fy") return &f->fy;
    if (n == "cx") return &f->cx;
    if (n == "cy") return &f->cy;
    if (n == "k1") return &f->k[0];
    if (n == "k2") return &f->k[1];
    if (n == "k3") return &f->k[2];
    if (n == "k4") return &f->k[3];
  } else if (auto* o = std::get_if<camera::OcamParams>(params)) {
    if (n == "cu") return &o->centre_px.x();
    if (n == "cv") return &o->centre_px.y();
    if (n == "c") return &o->c;
    if (n == "d") return &o->d;
    if (n == "e") return &o->e;
  }
  throw CalibError("no intrinsic parameter '" + n + "' in this camera model");
}
}  // namespace

double get_intrinsic(const camera::CameraParams& params, const std::string& name) {
  if (name == "f") return get_intrinsic(params, "fx");
  return *intrinsic_ref(const_cast<camera::CameraParams*>(&params), name);
}

void set_intrinsic(camera::CameraParams* params, const std::string& name, double value) {
  if (name == "f") {  // fx and fy together, keeping the pixel aspect ratio
    const double aspect = get_intrinsic(*params, "fy") / get_intrinsic(*params, "fx");
    *intrinsic_ref(params, "fx") = value;
    *intrinsic_ref(params, "fy") = value * aspect;
    return;
  }
  *intrinsic_ref(params, name) = value;
}

bool project_with_intrinsic_jacobian(const camera::CameraModel& model,
                                     const camera::CameraParams& params, const Vec3& X, Vec2* pixel,
                                     Mat23* J_ray, Mat2X* J) {
  if (!model.project(X, pixel, J_ray)) return false;
  if (const auto* p = std::get_if<camera::PinholeParams>(&params)) {
    const double x = X.x() / X.z(), y = X.y() / X.z();
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const auto& k = p->distortion;
    const double num = 1 + k[0] * r2 + k[1] * r4 + k[4] * r6;
    const double den = 1 + k[5] * r2 + k[6] * r4 + k[7] * r6;
    const double rad = num / den;
    const double xd = x * rad + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x);
    const double yd = y * rad + k[2] * (r2 + 2 * y * y) + 2 * k[3] * x * y;
    J->setZero(2, 10);
    (*J)(0, 0) = xd;
    (*J)(1, 1) = yd;
    (*J)(0, 2) = 1;
    (*J)(1, 3) = 1;
    const double rp[3] = {r2, r4, r6};
    const int col[3] = {4, 5, 8};
    for (int i = 0; i < 3; ++i) {
      (*J)(0, col[i]) = p->fx * x * rp[i] / den;
      (*J)(1, col[i]) = p->fy * y * rp[i] / den;
    }
    (*J)(0, 6) = p->fx * 2 * x * y;
    (*J)(1, 6) = p->fy * (r2 + 2 * y * y);
    (*J)(0, 7) = p->fx * (r2 + 2 * x * x);
    (*J)(1, 7) = p->fy * 2 * x * y;
    J->col(9) = J->col(0) + J->col(1) * (p->fy / p->fx);
    return true;
  }
  if (const auto* f = std::get_if<camera::FisheyeParams>(&params)) {
    const double rxy = std::hypot(X.x(), X.y());
    const double th = std::atan2(rxy, X.z());
    const double ux = rxy > 1e-300 ? X.x() / rxy : 0.0, uy = rxy > 1e-300 ? X.y() / rxy : 0.0;
    const double t2 = th * th;
    const double thd = th * (1 + t2 * (f->k[0] + t2 * (f->k[1] + t2 * (f->k[2] + t2 * f->k[3]))));
    const double xp = thd * ux, yp = thd * uy;
    J->setZero(2, 9);
    (*J)(0, 0) = xp + f->alpha * yp;
    (*J)(1, 1) = yp;
    (*J)(0, 2) = 1;
    (*J)(1, 3) = 1;
    double tp = th * t2;
    for (int i = 0; i < 4; ++i, tp *= t2) {
      (*J)(0, 4 + i) = f->fx * (ux + f->alpha * uy) * tp;
      (*J)(1, 4 + i) = f->fy * uy * tp;
    }
    J->col(8) = J->col(0) + J->col(1) * (f->fy / f->fx);
    return true;
  }
  const auto& o = std::get<camera::OcamParams>(params);
  // (v - cv, u - cu) = [c d; e 1] (x, y): the ideal-sensor point this pixel came from.
  Eigen::Matrix2d A;
  A << o.c, o.d, o.e, 1;
  const Vec2 q = A.inverse() * Vec2(pixel->y() - o.centre_px.y(), pixel->x() - o.centre_px.x());
  J->setZero(2, 5);
  (*J)(0, 0) = 1;     // du/dcu
  (*J)(1, 1) = 1;     // dv/dcv
  (*J)(1, 2) = q(0);  // dv/dc
  (*J)(1, 3) = q(1);  // dv/dd
  (*J)(0, 4) = q(0);  // du/de
  return true;
}

FieldResult refine_field_calibration(const camera::RigConfig& rig,
                                     const std::vector<FieldObservation>& observations,
                                     const std::vector<FieldEpoch>& epochs_in,
                                     const FieldOptions& opt) {
  const std::size_t ncam = rig.cameras.size();
  if (ncam == 0) throw CalibError("the rig has no cameras");
  if (opt.reference_camera >= ncam) {
    throw CalibError("reference camera index " + std::to_string(opt.reference_camera) +
                     " is outside the rig of " + std::to_string(ncam) + " cameras");
  }
  if (epochs_in.size() < 1) {
    throw CalibError(
        "no epochs: the log has no pose to start from (hint: record with lpsd "
        "--observations while it outputs fixes)");
  }
  std::vector<FieldEpoch> epochs = epochs_in;
  std::sort(epochs.begin(), epochs.end(),
            [](const FieldEpoch& a, const FieldEpoch& b) { return a.t_ns < b.t_ns; });
  std::vector<std::int64_t> times(epochs.size());
  for (std::size_t k = 0; k < epochs.size(); ++k) times[k] = epochs[k].t_ns;

  // Nearest epoch per observation.
  const auto max_dt_ns = static_cast<std::int64_t>(opt.max_time_offset_s * 1e9);
  std::vector<std::pair<std::size_t, std::size_t>> raw;  // (obs, epoch in all)
  std::size_t rejected = 0;
  std::vector<std::set<std::uint32_t>> beacons(epochs.size());
  for (std::size_t j = 0; j < observations.size(); ++j) {
    const auto& o = observations[j];
    if (o.camera >= ncam) {
      throw CalibError("observation camera index " + std::to_string(o.camera) +
                       " is outside the rig");
    }
    if (!(o.sigma_px > 0) || !o.pixel.allFinite()) {
      ++rejected;
      continue;
    }
    auto it = std::lower_bound(times.begin(), times.end(), o.t_ns);
    std::size_t k = static_cast<std::size_t>(it - times.begin());
    if (k == times.size() || (k > 0 && o.t_ns - times[k - 1] < times[k] - o.t_ns)) k = k - 1;
    const std::int64_t dt = o.t_ns - times[k];
    if ((dt < 0 ? -dt : dt) > max_dt_ns) {
      ++rejected;
      continue;
    }
    raw.emplace_back(j, k);
    beacons[k].insert(o.beacon_id);
  }
  // Epochs with enough beacons get a pose; their motion from the neighbouring input poses.
  std::vector<std::size_t> used_index(epochs.size(), SIZE_MAX);
  State state;
  state.rig = rig;
  std::vector<Motion> motion;
  std::vector<std::int64_t> used_times;
  for (std::size_t k = 0; k < epochs.size(); ++k) {
    if (beacons[k].size() < opt.min_beacons_per_epoch) continue;
    used_index[k] = state.poses.size();
    state.poses.push_back(epochs[k].pose);
    used_times.push_back(epochs[k].t_ns);
  }
  {
    std::vector<resect::Pose> all_poses;
    for (const auto& e : epochs) all_poses.push_back(e.pose);
    const auto all_motion = motion_from(times, all_poses, opt.motion_window_s);
    for (std::size_t k = 0; k < epochs.size(); ++k) {
      if (used_index[k] != SIZE_MAX) motion.push_back(all_motion[k]);
    }
  }
  std::vector<Link> links;
  for (const auto& [j, k] : raw) {
    if (used_index[k] == SIZE_MAX) {
      ++rejected;
      continue;
    }
    links.push_back(
        {j, used_index[k], static_cast<double>(observations[j].t_ns - times[k]) * 1e-9});
  }
  if (state.poses.empty()) {
    throw CalibError("no epoch has observations of " + std::to_string(opt.min_beacons_per_epoch) +
                     " or more beacons within " + std::to_string(opt.max_time_offset_s) +
                     " s (hint: a longer log, or a larger max time offset)");
  }
  // Drop observations the starting calibration cannot image at all.
  {
    const Problem probe(observations, links, motion, rig, opt);
    const auto m = probe.models(state);
    std::vector<Link> kept;
    Vec2 r;
    for (const Link& l : links) {
      if (probe.linearize(state, m, l, {}, &r, nullptr, nullptr)) {
        kept.push_back(l);
      } else {
        ++rejected;
      }
    }
    links = std::move(kept);
  }
  Problem problem(observations, links, motion, rig, opt);

  FieldResult result;
  result.observations_rejected = rejected;
  result.observations_used = links.size();

  // Stage 1: poses only, at the starting calibration (the "before" residuals).
  // The motion comes from the refined poses once they are refined (the input poses' noise
  // would enter as velocity error times the time offset).
  bool conv = false;
  for (int pass = 0; pass < 2; ++pass) {
    problem.solve(&state, {}, &conv);
    problem.set_motion(motion_from(used_times, state.poses, opt.motion_window_s));
  }
  for (std::size_t c = 0; c < ncam; ++c) {
    CameraResidualStats st;
    st.camera = rig.cameras[c].name;
    st.rms_before_px = problem.rms_px(state, c, &st.observations);
    st.noise_rms_px = problem.noise_rms_px(c);
    result.cameras.push_back(st);
  }

  for (std::size_t k = 0; k < state.poses.size(); ++k) {
    result.epochs_before.push_back({used_times[k], state.poses[k]});
  }

  // The free parameters.
  std::set<std::string> free = opt.free;
  if (free.count("f") != 0 && (free.count("fx") != 0 || free.count("fy") != 0)) {
    throw CalibError(
        "free parameters: 'f' (fx and fy together) with 'fx' or 'fy' (hint: one "
        "focal length f for square pixels, or fx and fy apart)");
  }
  if (free.count("extrinsics") != 0) {
    free.insert("rotation");
    free.insert("translation");
  }
  std::vector<Param> all;
  for (std::size_t c = 0; c < ncam; ++c) {
    const auto& cp = rig.cameras[c].params;
    const auto names = intrinsic_names(cp);
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (free.count(names[i]) == 0) continue;
      all.push_back({c, Kind::kIntrinsic, names[i], static_cast<int>(i),
                     get_intrinsic(cp, names[i]), prior_sigma_for(cp, names[i], opt)});
    }
    if (c == opt.reference_camera) continue;  // the gauge
    for (int a = 0; a < 3; ++a) {
      if (free.count("rotation") != 0) {
        all.push_back({c, Kind::kRotation, std::string("rotation_") + kAxis[a], a, 0.0,
                       opt.prior_rotation_rad});
      }
    }
    for (int a = 0; a < 3; ++a) {
      if (free.count("translation") != 0) {
        all.push_back({c, Kind::kTranslation, std::string("translation_") + kAxis[a], a,
                       rig.cameras[c].t_body_camera_m(a), opt.prior_translation_m});
      }
    }
  }

  // Stage 2: everything, then the observability test; undetermined parameters go back to their
  // prior and are fixed, and the rest is solved again.
  std::vector<Param> params = all;
  std::vector<bool> undetermined(all.size(), false);
  std::vector<double> sigma(all.size(), 0);
  // One parameter at a time (the weakest), warm-started from the last solution with it put
  // back: of two parameters the data only determines together (a narrow camera's yaw and cx),
  // the one the prior knows better stays free.
  for (std::size_t round = 0; round <= all.size(); ++round) {
    std::vector<Param> active;
    std::vector<std::size_t> map_to_all;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (!undetermined[i]) {
        active.push_back(all[i]);
        map_to_all.push_back(i);
      }
    }
    params = active;
    for (int pass = 0; pass < 2; ++pass) {
      result.iterations += problem.solve(&state, params, &conv);
      problem.set_motion(motion_from(used_times, state.poses, opt.motion_window_s));
    }
    result.iterations += problem.solve(&state, params, &conv);
    result.converged = conv;
    // Covariance and observability at the solution.
    const auto N_data = problem.build(state, params, false);
    const auto N = problem.build(state, params, true);
    VecX g;
    std::vector<Mat6> Ainv;
    const MatX S_data = Problem::reduced(N_data, 0, &g, &Ainv);
    const MatX S = Problem::reduced(N, 0, &g, &Ainv);
    const double dof = static_cast<double>(N.n) - 6.0 * static_cast<double>(state.poses.size()) -
                       static_cast<double>(params.size());
    result.chi2_per_dof = dof > 0 ? N.chi2 / dof : 0;
    const double scale = std::max(1.0, result.chi2_per_dof);
    if (params.empty()) break;
    const VecX dj = S.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
    const MatX Ss = dj.asDiagonal() * S * dj.asDiagonal();
    const MatX cov = dj.asDiagonal() * Ss.ldlt().solve(MatX::Identity(S.rows(), S.cols())) *
                     dj.asDiagonal() * scale;
    VecX D(static_cast<Eigen::Index>(params.size()));
    for (std::size_t i = 0; i < params.size(); ++i) {
      D(static_cast<Eigen::Index>(i)) = params[i].prior_sigma;
    }
    const MatX A = D.asDiagonal() * S_data * D.asDiagonal();
    Eigen::SelfAdjointEigenSolver<MatX> es(A);
    const double emax = std::max(es.eigenvalues().maxCoeff(), 1e-300);
    if (std::getenv("LPS_CALIB_DEBUG") != nullptr) {
      for (Eigen::Index e = 0; e < es.eigenvalues().size(); ++e) {
        Eigen::Index top = 0;
        es.eigenvectors().col(e).cwiseAbs().maxCoeff(&top);
        std::fprintf(stderr, "eig %g rel %g top %s.%s (%.2f)\n", es.eigenvalues()(e),
                     es.eigenvalues()(e) / emax,
                     rig.cameras[params[static_cast<std::size_t>(top)].camera].name.c_str(),
                     params[static_cast<std::size_t>(top)].name.c_str(), es.eigenvectors()(top, e));
      }
    }
    std::size_t worst = SIZE_MAX;
    double worst_score = 0;
    for (std::size_t i = 0; i < params.size(); ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      sigma[map_to_all[i]] = std::sqrt(std::max(cov(ii, ii), 0.0));
      const double ratio = sigma[map_to_all[i]] / params[i].prior_sigma;
      double score = ratio > opt.max_sigma_ratio ? ratio : 0.0;
      for (Eigen::Index e = 0; e < es.eigenvalues().size(); ++e) {
        const double load = std::abs(es.eigenvectors()(ii, e));
        if (es.eigenvalues()(e) < opt.min_relative_eigenvalue * emax && load > 0.5) {
          score = std::max(score, 1e6 + load);  // singular directions first
        }
      }
      if (score > worst_score) {
        worst_score = score;
        worst = i;
      }
    }
    if (worst == SIZE_MAX) break;
    undetermined[map_to_all[worst]] = true;
    // Put it back to its prior value for the next round.
    const Param& p = params[worst];
    auto& cam = state.rig.cameras[p.camera];
    if (p.kind == Kind::kIntrinsic) {
      set_intrinsic(&cam.params, p.name, p.prior);
    } else if (p.kind == Kind::kTranslation) {
      cam.t_body_camera_m(p.index) = p.prior;
    } else {
      const Mat3& R0 = rig.cameras[p.camera].R_body_camera;
      Vec3 w = log_so3(cam.R_body_camera * R0.transpose());
      w(p.index) = 0;
      cam.R_body_camera = exp_so3(w) * R0;
    }
  }

  for (std::size_t c = 0; c < ncam; ++c) {
    std::size_t n = 0;
    result.cameras[c].rms_after_px = problem.rms_px(state, c, &n);
  }
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Param& p = all[i];
    ParameterEstimate e;
    e.camera = rig.cameras[p.camera].name;
    e.name = p.name;
    e.prior = p.prior;
    e.prior_sigma = p.prior_sigma;
    e.determined = !undetermined[i];
    e.estimate = e.determined ? param_value(state, rig, p) : p.prior;
    e.sigma = e.determined ? sigma[i] : p.prior_sigma;
    result.parameters.push_back(e);
  }
  result.rig = state.rig;
  for (std::size_t k = 0; k < state.poses.size(); ++k) {
    result.epochs.push_back({used_times[k], state.poses[k]});
  }
  return result;
}

}  // namespace lps::calib
