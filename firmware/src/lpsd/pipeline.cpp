// lpsd's pipeline: see pipeline.hpp for the method.
#include "lpsd/pipeline.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "sim/scenario.hpp"

namespace lps::lpsd {
namespace {

detect::DifferencerConfig differencer_config(const DetectionParams& d) {
  detect::DifferencerConfig c;
  c.noise = d.noise;
  c.reject_one_frame_events = d.reject_one_frame_events;
  c.motion.enabled = d.image_motion_compensation;
  return c;
}

decode::TrackerConfig tracker_config(const DetectionParams& d) {
  decode::TrackerConfig c;
  c.timing.chip_period_ns = d.chip_period_ns;
  c.timing.frames_per_chip = d.frames_per_chip;
  c.noise = d.noise;
  c.fit.psf_sigma_px = d.psf_sigma_px;
  return c;
}

resect::Mat3 exp_so3(const resect::Vec3& w) {
  const double a = w.norm();
  if (a < 1e-12) return resect::Mat3::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

resect::Mat3 skew(const resect::Vec3& v) {
  resect::Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

DetectionParams detection_params(const sim::Scenario& s) {
  DetectionParams d;
  d.noise = {s.sensor.dn_per_e(), s.sensor.read_noise_e * s.sensor.dn_per_e(),
             s.sensor.black_level_dn};
  d.psf_sigma_px = s.optics.psf_sigma_px;
  d.code = s.beacons.code;
  d.chip_period_ns = s.beacons.chip_period_s() * 1e9;
  d.frames_per_chip = s.beacons.frames_per_chip;
  return d;
}

Pipeline::Pipeline(const map::BeaconMap& map, const camera::Rig& rig,
                   std::span<const source::SensorInfo> sensors, const DetectionParams& detection,
                   PipelineConfig config)
    : map_(&map),
      rig_(rig),
      config_(std::move(config)),
      book_(detection.code),
      chips_(book_, 1),
      filter_(config_.filter) {
  for (std::size_t dof = 1; dof < motion_chi2_limit_.size(); ++dof)
    motion_chi2_limit_[dof] = resect::chi2_quantile_upper(static_cast<int>(dof), 1e-3);
  if (config_.camera_indices.empty() || config_.camera_indices.size() != sensors.size())
    throw std::invalid_argument("pipeline: " + std::to_string(sensors.size()) + " sources but " +
                                std::to_string(config_.camera_indices.size()) +
                                " rig cameras named for them");
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const std::size_t cam = config_.camera_indices[i];
    const source::SensorInfo& sensor = sensors[i];
    if (cam >= rig_.size())
      throw std::invalid_argument("pipeline: camera index " + std::to_string(cam) +
                                  " is not in the rig (" + std::to_string(rig_.size()) +
                                  " cameras)");
    const camera::CameraModel& model = *rig_.camera(cam).model;
    if (model.width() != sensor.full_width || model.height() != sensor.full_height)
      throw std::invalid_argument(
          "calibration of camera '" + rig_.camera(cam).name + "' is for " +
          std::to_string(model.width()) + "x" + std::to_string(model.height()) +
          " pixels but the sensor (" + sensor.model + ") is " + std::to_string(sensor.full_width) +
          "x" + std::to_string(sensor.full_height) + " (calibrate this camera at full resolution)");
    FrontEnd f;
    f.camera = cam;
    f.detector = std::make_unique<detect::FrameDifferencer>(
        sensor.full_width, sensor.full_height, sensor.bit_depth, differencer_config(detection));
    f.tracker = std::make_unique<decode::BeaconTracker>(chips_, tracker_config(detection));
    fronts_.push_back(std::move(f));
  }
  if (config_.epoch_period_ns <= 0) throw std::invalid_argument("pipeline: epoch period <= 0");
  records_.resize(kMaxRecords);
  comp_.resize(kMaxRecords);
  later_.resize(kMaxRecords);
  has_new_.assign(map_->beacons().size(), 0);
  fused_.reserve(resect::kMaxBeacons);
  drift_fused_.reserve(resect::kMaxBeacons);
  per_beacon_first_.assign(map_->beacons().size(), -1);
  make_drift();
}

void Pipeline::make_drift() {
  drift_.reset();
  if (!config_.drift.enabled) return;
  std::vector<drift::Mat3> mounts;
  for (std::size_t i = 0; i < rig_.size(); ++i) mounts.push_back(rig_.camera(i).R_body_camera);
  try {
    drift_ = std::make_unique<drift::DriftMonitor>(mounts, map_->beacons().size(), config_.drift);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("pipeline: ") + e.what());
  }
}

std::string Pipeline::drift_status(std::size_t max_chars) const {
  if (!drift_) return "";
  const std::string head = ",drift=" + std::string(drift::to_string(drift_->state()));
  std::string deg = ",drift_deg=";
  char b[48];
  for (std::size_t k = 0; k < fronts_.size(); ++k) {
    const drift::CameraDrift& c = drift_->camera(fronts_[k].camera);
    if (k > 0) deg += ";";  // STATUS fields are comma-separated
    if (c.dof == 0) {
      deg += "-";
      continue;
    }
    std::snprintf(b, sizeof b, "%.3f/%.3f", c.rotation_rad.norm() * 180 / M_PI,
                  c.sigma_rad.maxCoeff() * 180 / M_PI);
    deg += b;
  }
  return head.size() + deg.size() <= max_chars ? head + deg : head.size() <= max_chars ? head : "";
}

std::string Pipeline::drift_parameter() const {
  if (!drift_) return "";
  std::string v(drift::to_string(drift_->state()));
  char b[96];
  for (const FrontEnd& f : fronts_) {
    const drift::CameraDrift& c = drift_->camera(f.camera);
    std::snprintf(b, sizeof b, ";%s:%.3f/%.3f", rig_.camera(f.camera).name.c_str(),
                  c.rotation_rad.norm() * 180 / M_PI, c.sigma_rad.maxCoeff() * 180 / M_PI);
    v += b;
  }
  std::snprintf(b, sizeof b, ";rel:%.3f", drift_->max_relative_rad() * 180 / M_PI);
  return v + b;
}

std::string Pipeline::drift_json() const {
  if (!drift_) return "null";
  nlohmann::json j;
  j["state"] = std::string(drift::to_string(drift_->state()));
  j["accumulated_s"] = drift_->accumulated_s();
  j["chi2"] = drift_->chi2();
  j["dof"] = drift_->dof();
  j["variance_factor"] = drift_->variance_factor();
  j["max_relative_deg"] = drift_->max_relative_rad() * 180 / M_PI;
  nlohmann::json cams = nlohmann::json::object();
  for (const FrontEnd& f : fronts_) {
    const drift::CameraDrift& c = drift_->camera(f.camera);
    nlohmann::json o;
    o["rotation_deg"] = {c.rotation_rad.x() * 180 / M_PI, c.rotation_rad.y() * 180 / M_PI,
                         c.rotation_rad.z() * 180 / M_PI};
    nlohmann::json sg = nlohmann::json::array();
    for (int a = 0; a < 3; ++a)
      sg.push_back(std::isfinite(c.sigma_rad[a]) ? nlohmann::json(c.sigma_rad[a] * 180 / M_PI)
                                                 : nlohmann::json(nullptr));
    o["sigma_deg"] = sg;
    o["dof"] = c.dof;
    o["persistence"] = c.persistence;
    o["views"] = c.views;
    cams[rig_.camera(f.camera).name] = o;
  }
  j["cameras"] = cams;
  return j.dump();
}

// Drift monitor: each camera's bearings of this epoch against the bearing a pose and the rig's
// extrinsics predict (from the bearing's own projection centre), while moving (a parked vehicle
// repeats one geometry). The pose is the validated fix; when the fix failed the consistency test
// (or needed an exclusion) — what a bumped mount does to every fix once its rotation is many
// bearing sigmas — a relaxed solve of the same bearings (sigmas x kRelax, no exclusion: the
// same least-squares pose, a test that passes) stands in, for the monitor only.
void Pipeline::drift_epoch(const EpochResult& e, const std::optional<filter::FilterState>& motion,
                           const std::optional<resect::Pose>& fix_pose,
                           std::size_t comp_count) noexcept {
  constexpr double kRelax = 1e-3;
  const bool moving = motion && motion->velocity_world_mps.norm() >= config_.drift.min_speed_mps;
  std::optional<resect::Pose> pose = fix_pose;
  if (moving && !pose && fused_.size() >= 4 &&
      (e.resection == resect::Status::kInconsistent || e.beacons_excluded > 0)) {
    drift_fused_.clear();
    for (const resect::Observation& o : fused_) {
      drift_fused_.push_back(o);
      drift_fused_.back().sqrt_info *= kRelax;
    }
    resect::EstimatorOptions opts = config_.estimator;
    opts.try_exclusion = false;
    opts.prior_position_m = motion->pose.position_m;
    const resect::Estimate est = resect::estimate_pose(drift_fused_, opts);
    if (est.status == resect::Status::kOk && !est.ambiguous) pose = est.pose;
  }
  const bool accumulate = moving && pose;
  // Only this epoch's own bearings: a carried one was moved 0.1-0.3 s by the filter's rate, whose
  // error (a few mrad on rough ground: close_epoch()) its sigma does not carry, and would build up
  // as a false mount rotation.
  const std::uint64_t this_epoch = stats_.epochs - 1;
  if (accumulate)
    for (std::size_t i = 0; i < comp_count; ++i) {
      const Record& r = comp_[i];
      if (r.epoch != this_epoch) continue;
      const resect::Vec3& X = map_->beacons()[static_cast<std::size_t>(r.beacon)].position_m;
      const resect::Vec3 pred = pose->R_world_body.transpose() * (X - pose->position_m) - r.origin;
      const double info = 0.5 * (r.sqrt_info.transpose() * r.sqrt_info).trace();
      if (info > 0)
        drift_->add(r.camera, static_cast<std::size_t>(r.beacon), r.bearing, pred, r.origin,
                    1.0 / std::sqrt(info));
    }
  drift_->close_epoch(e.t_ref_ns, accumulate);
}

void Pipeline::set_map(const map::BeaconMap& map) {
  map_ = &map;
  record_count_ = 0;  // bearings of the old map's beacons are not this map's
  per_beacon_first_.assign(map_->beacons().size(), -1);
  has_new_.assign(map_->beacons().size(), 0);
  filter_.reset();
  make_drift();  // sized for the new map's beacons
}

void Pipeline::set_filter_max_coast(double s) {
  filter::FilterConfig c = config_.filter;
  c.max_coast_s = s;
  c.validate();
  config_.filter = c;
  filter_ = filter::PoseFilter(c);
}

bool Pipeline::process(const source::FrameView& frame, std::size_t source_index) noexcept {
  if (source_index >= fronts_.size()) return false;
  FrontEnd& fe = fronts_[source_index];
  ++stats_.frames;
  if (fe.have_sequence && frame.sequence > fe.last_sequence + 1)
    stats_.dropped_frames += frame.sequence - fe.last_sequence - 1;
  fe.last_sequence = frame.sequence;
  fe.have_sequence = true;
  if (epoch_end_ns_ < 0) epoch_end_ns_ = next_boundary(frame.timestamp_ns);

  const auto regions = fe.detector->process(frame);
  const auto observations =
      fe.tracker->update(frame, regions, fe.detector->shift(), &fe.detector->history());
  fe.last = observations;
  for (const decode::Observation& o : observations) {
    ++stats_.observations;
    const int b = map_->index_of(o.id);
    if (b < 0) {
      ++stats_.unknown_ids;
      continue;
    }
    const double sigma = std::max(o.sigma_px, config_.pixel_sigma_floor_px);
    const auto rb = rig_.bearing(fe.camera, {o.x, o.y}, sigma);
    if (!rb) {
      ++stats_.unprojectable;
      continue;
    }
    if (record_count_ >= records_.size()) {
      ++stats_.overflow;
      continue;
    }
    Record& r = records_[record_count_++];
    r.beacon = b;
    r.t_ns = o.t_ns;
    r.bearing = rb->bearing_body;
    r.origin = rb->origin_body_m;
    r.sqrt_info = rb->sqrt_info;
    r.epoch = stats_.epochs;
    r.camera = fe.camera;
  }
  if (source_index != 0 || frame.timestamp_ns < epoch_end_ns_) return false;
  late_close_ = frame.timestamp_ns - epoch_end_ns_ > config_.epoch_period_ns;
  close_epoch(frame);
  // The next grid instant. After a short gap in camera 0's frames (frames dropped while this
  // loop stalled) the epochs it skipped are closed one per frame from here on, late but on the
  // grid and from the bearings that follow, so the output keeps its rate (AgIO, gpsd); after a
  // long gap (a stalled source) the empty epochs are skipped.
  const std::int64_t next = epoch_end_ns_ + config_.epoch_period_ns;
  if (frame.timestamp_ns - next < kCatchUpNs) {
    epoch_end_ns_ = next;
    epoch_end_utc_ns_ += config_.epoch_period_ns;
  } else {
    epoch_end_ns_ = next_boundary(frame.timestamp_ns);
  }
  return true;
}

std::int64_t Pipeline::next_boundary(std::int64_t sensor_ns) noexcept {
  const std::int64_t p = config_.epoch_period_ns;
  const std::int64_t utc = sensor_ns + utc_offset_ns_;
  const std::int64_t k = (utc >= 0 ? utc / p : (utc - p + 1) / p) + 1;
  epoch_end_utc_ns_ = k * p;
  return k * p - utc_offset_ns_;
}

bool Pipeline::cold_motion(const resect::Estimate& fix, filter::PoseMeasurement* m) const noexcept {
  // Each bearing's rate in the body frame: the beacon's point q + o from the body origin moves
  // as d(q + o)/dt = -omega x (q + o) - R^T v, so B du/dt = (B [(q + o) / r]x) omega - (B R^T / r)
  // v (r = |q|, the range from the camera); weighted least squares over (v, omega).
  const resect::Mat3& R = fix.pose.R_world_body;
  Eigen::Matrix<double, 6, 6> N = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> h = Eigen::Matrix<double, 6, 1>::Zero();
  std::array<Eigen::Matrix<double, 2, 6>, resect::kMaxBeacons> A;
  std::array<const BearingRate*, resect::kMaxBeacons> used{};
  std::size_t n = 0;
  for (std::size_t i = 0; i < rate_count_; ++i) {
    const BearingRate& br = rates_[i];
    if (std::find(fix.used.begin(), fix.used.end(), br.id) == fix.used.end()) continue;
    const map::MapBeacon* mb = map_->find(br.id);
    if (!mb) continue;
    const resect::Vec3 from_body = R.transpose() * (mb->position_m - fix.pose.position_m);
    const double r = std::max(1.0, (from_body - br.origin).norm());
    const resect::Mat23 B = resect::tangent_basis(br.mean);
    Eigen::Matrix<double, 2, 6>& a = A[n];
    a.leftCols<3>() = -B * R.transpose() / r;
    a.rightCols<3>() = B * skew(from_body / r);
    N += a.transpose() * br.info * a;
    h += a.transpose() * br.info * br.rate;
    used[n++] = &br;
  }
  if (n < 4) return false;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(N);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return false;
  const Eigen::Matrix<double, 6, 1> x = ldlt.solve(h);
  double chi2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const resect::Vec2 res = used[i]->rate - A[i] * x;
    chi2 += res.dot(used[i]->info * res);
  }
  const std::size_t dof = 2 * n - 6;
  if (!(chi2 <= motion_chi2_limit_[dof])) return false;
  m->velocity_world_mps = x.head<3>();
  m->angular_rate_body_rps = x.tail<3>();
  m->motion_covariance = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  // What the line leaves out (the motion's change over the epoch, the tracker's smoothing).
  m->motion_covariance.diagonal().head<3>().array() +=
      config_.cold_start_velocity_floor_mps * config_.cold_start_velocity_floor_mps;
  m->motion_covariance.diagonal().tail<3>().array() +=
      config_.cold_start_rate_floor_rps * config_.cold_start_rate_floor_rps;
  return m->motion_covariance.allFinite();
}

void Pipeline::close_epoch(const source::FrameView& frame) noexcept {
  EpochResult& e = epoch_;
  e = EpochResult{};
  e.frame_timestamp_ns = frame.timestamp_ns;
  e.t_ref_ns = epoch_end_ns_;
  e.utc_ns = epoch_end_utc_ns_;
  // Bearings from after the epoch's instant belong to the epochs after it: those of the frame that
  // closes it (the first past its end, exposed after it), and after a gap in the frames those
  // that the late closes of the gap's epochs see. Set aside here, they are the next epoch's.
  std::size_t now = 0, later = 0;
  for (std::size_t i = 0; i < record_count_; ++i) {
    if (records_[i].t_ns > e.t_ref_ns)
      later_[later++] = records_[i];
    else
      records_[now++] = records_[i];
  }
  record_count_ = now;
  e.observations = static_cast<int>(record_count_);
  ++stats_.epochs;

  std::optional<filter::FilterState> predicted =
      filter_.initialized() ? filter_.predict(e.t_ref_ns) : std::nullopt;
  // The motion compensation may use a stale state (past max_coast_s): its velocity and rate,
  // not its position, matter, and they are better than none.
  const std::optional<filter::FilterState> motion =
      predicted
          ? predicted
          : (config_.stale_motion_compensation ? filter_.extrapolate(e.t_ref_ns) : std::nullopt);
  // Motion is known once the filter's velocity is (after its first fixes): before, bearings are
  // not compensated (the fix is still stamped at their mean time, t_fix below).
  const bool motion_known = motion && motion->covariance.block<3, 3>(3, 3).diagonal().maxCoeff() <
                                          config_.max_velocity_sigma_for_compensation_mps *
                                              config_.max_velocity_sigma_for_compensation_mps;
  // Pass 0: which records this epoch uses (a carried bearing only stands in for a beacon this
  // epoch did not see) and their mean time t_fix. Bearings are moved to t_fix, not t_ref, and the
  // fix is stamped there: a velocity error dv then moves the bearings around t_fix both ways and
  // cancels in the fix, instead of shifting every one by dv (t_ref - t); the filter carries the
  // fix to t_ref with its own (honest) covariance.
  const std::uint64_t this_epoch = stats_.epochs - 1;
  std::fill(has_new_.begin(), has_new_.end(), 0);
  for (std::size_t i = 0; i < record_count_; ++i)
    if (records_[i].epoch == this_epoch) has_new_[static_cast<std::size_t>(records_[i].beacon)] = 1;
  // t_fix is the mean of this epoch's own bearings (carried ones are few, down-weighted by their
  // motion error below, and would pull t_fix back towards the previous fix); of all of them when
  // every one is carried.
  double sum_new_s = 0, sum_all_s = 0;
  int n_new = 0, n_all = 0;
  for (std::size_t i = 0; i < record_count_; ++i) {
    const double dt = 1e-9 * static_cast<double>(records_[i].t_ns - e.t_ref_ns);
    sum_all_s += dt;
    ++n_all;
    if (records_[i].epoch == this_epoch) {
      sum_new_s += dt;
      ++n_new;
    }
  }
  const double mean_dt_s = n_new > 0 ? sum_new_s / n_new : (n_all > 0 ? sum_all_s / n_all : 0.0);
  std::int64_t t_fix_ns = e.t_ref_ns + std::llround(1e9 * mean_dt_s);
  // The filter takes fixes in time order: never before the last one.
  if (filter_.initialized())
    t_fix_ns = std::min(e.t_ref_ns, std::max(t_fix_ns, filter_.last_fix_t_ns() + 1'000'000));
  e.t_fix_ns = record_count_ > 0 ? t_fix_ns : 0;
  const resect::Mat3 Pvv =
      motion ? resect::Mat3(motion->covariance.block<3, 3>(3, 3)) : resect::Mat3::Zero();
  const resect::Mat3 Pww =
      motion ? resect::Mat3(motion->covariance.block<3, 3>(9, 9)) : resect::Mat3::Zero();

  // Fuse each beacon's bearings at t_fix.
  fused_.clear();
  std::fill(per_beacon_first_.begin(), per_beacon_first_.end(), -1);
  struct Acc {
    resect::Vec3 sum_u = resect::Vec3::Zero();
    resect::Vec3 origin = resect::Vec3::Zero();
    double sum_dt = 0;  // of the bearings' times about t_fix, s
    resect::Mat2 info = resect::Mat2::Zero();
    resect::Vec2 info_delta = resect::Vec2::Zero();
    // Cold start (motion unknown): the bearing as a line in time about t_fix, e = a + b dt, in the
    // mean's tangent coordinates; normal equations over (a, b).
    Eigen::Matrix4d H = Eigen::Matrix4d::Zero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    double sum_w = 0, sum_w_dt = 0, sum_w_dt2 = 0;  // weights trace(I): the time spread
    int n = 0;
  };
  std::array<Acc, resect::kMaxBeacons> acc{};
  std::array<int, resect::kMaxBeacons> acc_beacon{};
  int n_acc = 0;
  // Pass 1: compensate each record (in place) and find its accumulator.
  std::size_t comp_count = 0;
  const bool cold = config_.motion_compensation && !motion_known;
  for (std::size_t i = 0; i < record_count_; ++i) {
    const Record& raw = records_[i];
    if (raw.epoch != this_epoch && has_new_[static_cast<std::size_t>(raw.beacon)]) continue;
    // Without the motion a carried bearing cannot be brought to t_fix: left out.
    if (cold && raw.epoch != this_epoch) continue;
    Record& r = comp_[comp_count++];
    r = raw;
    const double dt = 1e-9 * static_cast<double>(r.t_ns - t_fix_ns);
    if (config_.motion_compensation && motion_known) {
      const resect::Mat3 E = exp_so3(motion->angular_rate_body_rps * dt);
      const resect::Vec3& b = map_->beacons()[static_cast<std::size_t>(r.beacon)].position_m;
      // The camera where the bearing was taken (the range at t, not at t_fix; `motion` is the
      // state at t_ref, whose attitude and velocity differ from t_fix's by second-order terms).
      const double dt_ref = 1e-9 * static_cast<double>(r.t_ns - e.t_ref_ns);
      const resect::Vec3 cam_world = motion->pose.position_m + motion->velocity_world_mps * dt_ref +
                                     motion->pose.R_world_body * r.origin;
      const double range = (b - cam_world).norm();
      const resect::Vec3 q =
          E * (r.origin + range * r.bearing) +
          motion->pose.R_world_body.transpose() * (motion->velocity_world_mps * dt);
      const resect::Vec3 u = (q - r.origin).normalized();
      // The error's tangent coordinates move with the bearing: e' = B(u') E B(u)^T e.
      const resect::Mat2 M =
          resect::tangent_basis(u) * E * resect::tangent_basis(r.bearing).transpose();
      r.sqrt_info = r.sqrt_info * M.transpose();
      r.bearing = u;
    }
    int& slot = per_beacon_first_[static_cast<std::size_t>(r.beacon)];
    if (slot < 0) {
      if (n_acc >= resect::kMaxBeacons) continue;
      slot = n_acc;
      acc_beacon[static_cast<std::size_t>(n_acc)] = r.beacon;
      ++n_acc;
    }
    Acc& a = acc[static_cast<std::size_t>(slot)];
    a.sum_u += r.bearing;
    a.origin += r.origin;
    a.sum_dt += dt;
    ++a.n;
  }
  // Pass 2: information-weighted mean in the tangent plane of each beacon's plain mean.
  for (std::size_t i = 0; i < comp_count; ++i) {
    const Record& r = comp_[i];
    const int slot = per_beacon_first_[static_cast<std::size_t>(r.beacon)];
    if (slot < 0) continue;
    Acc& a = acc[static_cast<std::size_t>(slot)];
    const resect::Vec3 mean = a.sum_u.normalized();
    const resect::Mat23 B = resect::tangent_basis(mean);
    const resect::Mat2 M = B * resect::tangent_basis(r.bearing).transpose();  // e_mean = M e
    const resect::Mat2 S = r.sqrt_info * M.transpose();  // sqrt info in the mean's basis
    const resect::Mat2 I = S.transpose() * S;
    const resect::Vec2 y = B * (r.bearing - mean);
    a.info += I;
    a.info_delta += I * y;
    if (cold) {
      const double dt = 1e-9 * static_cast<double>(r.t_ns - t_fix_ns);
      a.H.topLeftCorner<2, 2>() += I;
      a.H.topRightCorner<2, 2>() += dt * I;
      a.H.bottomLeftCorner<2, 2>() += dt * I;
      a.H.bottomRightCorner<2, 2>() += dt * dt * I;
      a.g.head<2>() += I * y;
      a.g.tail<2>() += dt * (I * y);
      const double w = I.trace();
      a.sum_w += w;
      a.sum_w_dt += w * dt;
      a.sum_w_dt2 += w * dt * dt;
    }
  }
  int fitted = 0;  // cold start: beacons whose bearings were fitted as lines in time
  rate_count_ = 0;
  for (int k = 0; k < n_acc; ++k) {
    const Acc& a = acc[static_cast<std::size_t>(k)];
    const map::MapBeacon& mb =
        map_->beacons()[static_cast<std::size_t>(acc_beacon[static_cast<std::size_t>(k)])];
    const resect::Vec3 mean = a.sum_u.normalized();
    const resect::Mat23 B = resect::tangent_basis(mean);
    resect::Mat2 info = a.info;
    const Eigen::LDLT<resect::Mat2> ldlt(info);
    if (ldlt.info() != Eigen::Success || !(info.determinant() > 0)) continue;
    resect::Vec2 delta = ldlt.solve(a.info_delta);
    // Cold start: with the motion unknown, each beacon's bearings are fitted as a line in time
    // and taken at t_fix (its own rate stands in for the vehicle's motion, to first order), when
    // they span enough time (kMinFitSpreadS) for the rate to be determined; the information on
    // the value at t_fix is the Schur complement of the rate's. Else their plain mean at their
    // mean time, floored at cold_start_sigma_rad.
    bool line_fit = false;
    if (cold && config_.cold_start_line_fit && a.n >= 4 && a.sum_w > 0) {
      const double mean_t = a.sum_w_dt / a.sum_w;
      const double spread2 = a.sum_w_dt2 / a.sum_w - mean_t * mean_t;
      if (spread2 >= kMinFitSpreadS * kMinFitSpreadS) {
        const Eigen::Matrix2d Hbb = a.H.bottomRightCorner<2, 2>();
        const Eigen::LLT<Eigen::Matrix2d> lbb(Hbb);
        if (lbb.info() == Eigen::Success) {
          const Eigen::Matrix2d Hab = a.H.topRightCorner<2, 2>();
          const resect::Mat2 Ia = a.H.topLeftCorner<2, 2>() - Hab * lbb.solve(Hab.transpose());
          const resect::Vec2 ga = a.g.head<2>() - Hab * lbb.solve(a.g.tail<2>());
          const Eigen::LDLT<resect::Mat2> la(Ia);
          if (la.info() == Eigen::Success && Ia.determinant() > 0) {
            info = Ia;
            delta = la.solve(ga);
            line_fit = true;
            ++fitted;
            // The rate: b = Hbb^-1 (g_b - Hba a), its information the Schur complement of a's.
            const Eigen::LLT<Eigen::Matrix2d> laa(a.H.topLeftCorner<2, 2>());
            if (laa.info() == Eigen::Success && rate_count_ < rates_.size()) {
              BearingRate& br = rates_[rate_count_++];
              br.id =
                  map_->beacons()[static_cast<std::size_t>(acc_beacon[static_cast<std::size_t>(k)])]
                      .id;
              br.mean = a.sum_u.normalized();
              br.origin = a.origin / a.n;
              br.rate = lbb.solve(a.g.tail<2>() - Hab.transpose() * delta);
              br.info = Hbb - Hab.transpose() * laa.solve(Hab);
            }
          }
        }
      }
    }
    resect::Observation o;
    o.id = mb.id;
    o.beacon_world_m = mb.position_m;
    o.bearing_body = (mean + B.transpose() * delta).normalized();
    o.origin_body_m = a.origin / a.n;
    // The fused covariance: the centroids' own, scaled by fused_sigma_scale (successive fits share
    // the tracker's background patch, so their errors are not independent and N of them are
    // worth fewer), plus min_bearing_sigma_rad^2 for what no fit sees (centroid bias near
    // saturation, calibration), in each eigen-direction. Uncompensated (motion not yet known):
    // the vehicle's unknown motion within the epoch smears the bearings; the cold-start floor
    // caps the information instead.
    Eigen::SelfAdjointEigenSolver<resect::Mat2> es(info);
    resect::Vec2 ev = es.eigenvalues().cwiseMax(1e-6);
    if (cold) {
      const double floor_rad =
          std::max(config_.min_bearing_sigma_rad,
                   line_fit ? config_.cold_start_fit_sigma_rad : config_.cold_start_sigma_rad);
      ev = ev.cwiseMin(1.0 / (floor_rad * floor_rad));
    } else {
      const double k2 = config_.fused_sigma_scale * config_.fused_sigma_scale;
      const double f2 = config_.min_bearing_sigma_rad * config_.min_bearing_sigma_rad;
      for (int j = 0; j < 2; ++j) ev(j) = 1.0 / (k2 / ev(j) + f2);
    }
    resect::Mat2 info_c = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
    // The motion that moved the bearings is itself uncertain: a velocity error dv moves a bearing
    // taken dt from t_fix by B R^T dv dt / range, a rate error dw turns it by B [u]x dw dt. In the
    // fused bearing that is the same error at the bearings' mean time about t_fix (the spread
    // about that mean averages out), and it is added to the fused covariance: about nothing for a
    // beacon seen through the epoch, most for a carried one (0.1-0.3 s old), which is then weighted
    // by how well the filter knows the motion that carried it. The rate's part is left out for a
    // beacon seen this epoch: its bearings straddle t_fix as every other beacon's do, so a rate
    // error turns them all nearly alike, which the fix's attitude absorbs; counting it as
    // independent per beacon would swell the fix's attitude covariance, then the filter's rate
    // covariance, then this term again (on the default pass: sigma_h 2-5 cm for 0.2 cm errors).
    if (config_.motion_compensation && motion_known && a.n > 0) {
      const double dt_mean = a.sum_dt / a.n;
      const double dt2 = dt_mean * dt_mean;
      const bool carried =
          !has_new_[static_cast<std::size_t>(acc_beacon[static_cast<std::size_t>(k)])];
      const resect::Vec3 cam_world =
          motion->pose.position_m + motion->pose.R_world_body * o.origin_body_m;
      const double range = std::max(1.0, (mb.position_m - cam_world).norm());
      const resect::Mat3 Rt = motion->pose.R_world_body.transpose();
      const resect::Mat23 Jv = B * Rt / range;
      resect::Mat2 C_motion = dt2 * (Jv * Pvv * Jv.transpose());
      if (carried) {
        const resect::Mat23 Jw = B * skew(mean);
        C_motion += dt2 * (Jw * Pww * Jw.transpose());
      }
      const resect::Mat2 C_meas = info_c.inverse();
      // A carried bearing whose motion error swamps its noise tells the fix next to nothing, and
      // counted as a beacon it would make a redundancy the fix does not have (a fault on another
      // beacon then passes the chi-square test unseen): it is left out.
      if (carried && C_motion.trace() > config_.max_carried_motion_ratio *
                                            config_.max_carried_motion_ratio * C_meas.trace())
        continue;
      const resect::Mat2 C = C_meas + C_motion;
      info_c = C.inverse();
    }
    // Re-express in the fused bearing's own basis (nearly the mean's).
    const resect::Mat2 Mf = resect::tangent_basis(o.bearing_body) * B.transpose();
    const resect::Mat2 info_f = Mf * info_c * Mf.transpose();
    const Eigen::LLT<resect::Mat2> llt(info_f);
    o.sqrt_info = llt.matrixL().transpose();
    fused_line_fit_[fused_.size()] = line_fit;
    fused_.push_back(o);
  }
  e.beacons_seen = static_cast<int>(fused_.size());
  // Cold start: a beacon seen too briefly for a line fit has an unknown motion error (its rate
  // times its mean time's offset from t_fix); with 4 fitted beacons (redundancy) it is left out.
  if (cold && fitted >= 4 && fitted < static_cast<int>(fused_.size())) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < fused_.size(); ++i)
      if (fused_line_fit_[i]) fused_[k++] = fused_[i];
    fused_.resize(k);
  }
  // Keep the bearings recent enough to be carried into the next epoch.
  std::size_t kept = 0;
  if (config_.carry_over_ns > 0)
    for (std::size_t i = 0; i < record_count_; ++i)
      if (records_[i].t_ns > e.t_ref_ns - config_.carry_over_ns) records_[kept++] = records_[i];
  for (std::size_t i = 0; i < later; ++i) {
    records_[kept] = later_[i];
    records_[kept++].epoch = stats_.epochs;  // the epoch now open
  }
  record_count_ = kept;

  bool validated_fix = false, degraded_fix = false;
  std::optional<resect::Pose> drift_pose;  // the validated fix's pose
  // An epoch closed a period or more late, after a gap in the frames (process()), has at most the
  // few bearings from before the gap, and its sentence goes out late: the filter's prediction
  // carries it (coasting, within max_coast_s), and the filter is not updated. The gap's other
  // epochs have no bearings of their own and coast too.
  if (fused_.size() >= 3 && !late_close_) {
    resect::EstimatorOptions opts = config_.estimator;
    if (predicted) opts.prior_position_m = predicted->pose.position_m;  // t_ref's: a hint only
    const resect::Estimate est = resect::estimate_pose(fused_, opts);
    e.resection = est.status;
    ++stats_.resection_status[static_cast<std::size_t>(est.status) & 15u];
    if (est.status == resect::Status::kOk) {
      ++stats_.fixes;
      e.beacons_used = static_cast<int>(est.used.size());
      e.beacons_excluded = static_cast<int>(est.excluded.size());
      e.protection_level_m = est.protection_level_m;
      e.chi2 = est.chi2;
      e.dof = est.dof;
      e.rpy_sigma_rad = est.rpy_sigma_rad;
      filter::PoseMeasurement m;
      m.t_ns = t_fix_ns;
      m.pose = est.pose;
      m.covariance = est.covariance;
      if (cold && config_.cold_start_motion) m.has_motion = cold_motion(est, &m);
      e.updated = true;
      e.update = filter_.update(m);
      const bool accepted = e.update == filter::UpdateResult::kAccepted ||
                            e.update == filter::UpdateResult::kInitialized ||
                            e.update == filter::UpdateResult::kReinitialized;
      if (e.update == filter::UpdateResult::kGated) ++stats_.gated;
      if (accepted) {
        // Validated: redundancy, no exclusion, bearings brought to t_fix (by the known motion,
        // or each by its own fitted line), the output carried to t_ref by a velocity known well
        // enough (the filter's after this fix), and a fix the running filter accepted (a first
        // fix after (re-)initialisation is degraded).
        const bool at_t_fix = !config_.motion_compensation || motion_known ||
                              (fitted == static_cast<int>(fused_.size()));
        const bool redundant = est.dof > 0 && est.excluded.empty() && !est.ambiguous && at_t_fix;
        const std::optional<filter::FilterState> after = filter_.predict(e.t_ref_ns);
        const bool motion_good =
            !config_.motion_compensation ||
            (after && after->covariance.block<3, 3>(3, 3).diagonal().maxCoeff() <
                          config_.max_velocity_sigma_for_validation_mps *
                              config_.max_velocity_sigma_for_validation_mps);
        validated_fix = redundant && motion_good && e.update == filter::UpdateResult::kAccepted;
        degraded_fix = !validated_fix;
      }
      if (validated_fix) drift_pose = est.pose;
    }
  } else {
    e.resection = resect::Status::kTooFewBeacons;
  }
  if (drift_) {
    drift_epoch(e, motion_known ? motion : std::nullopt, drift_pose, comp_count);
    e.drift = drift_->state();
  }
  e.state = filter_.initialized() ? filter_.predict(e.t_ref_ns) : std::nullopt;
  if (!e.state) {
    e.integrity = nmea::Integrity::kNoFix;
  } else if (validated_fix) {
    e.integrity = nmea::Integrity::kValidated;
  } else if (degraded_fix) {
    e.integrity = nmea::Integrity::kDegraded;
  } else {
    e.integrity = nmea::Integrity::kCoasting;
  }
  switch (e.integrity) {
    case nmea::Integrity::kValidated:
      ++stats_.validated;
      break;
    case nmea::Integrity::kDegraded:
      ++stats_.degraded;
      break;
    case nmea::Integrity::kCoasting:
      ++stats_.coasting;
      break;
    case nmea::Integrity::kNoFix:
      ++stats_.no_fix;
      break;
  }
}

}  // namespace lps::lpsd
