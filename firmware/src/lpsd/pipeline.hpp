// lpsd's measurement pipeline: frame -> detector -> tracker -> bearings -> resection -> filter.
//
// Method: every frame goes through detect::FrameDifferencer and decode::BeaconTracker; each
// identified observation whose ID is in the beacon map becomes a body-frame bearing through the
// rig (camera::Rig::bearing: unprojection, extrinsics, square-root information from the
// centroid's sigma) stamped with its own row's mid-exposure time, and is kept for the epoch.
// Beacons blink, so one frame rarely shows enough of them: an epoch (1 / output rate of sensor
// time, closed by the first frame at or past its end) collects every frame's bearings. At the
// close, each bearing is moved to the epoch's reference time t_ref (the epoch's end: a whole
// UTC multiple of the period, which the closing frame's exposure has just passed) the epoch's
// bearings are moved to t_fix, the mean time of its own bearings, with the filter's predicted
// velocity and body rate — the rolling-shutter and motion compensation: the beacon's point in the
// body frame at t_fix is E (o + r u) + R^T v dt, E = exp([omega] dt), r the predicted range — then
// the bearings of one beacon are fused in its tangent plane (information-weighted; information
// adds) into one observation, its sigma scaled by fused_sigma_scale with min_bearing_sigma_rad
// added in quadrature, plus the error the uncertain motion adds at the beacon's mean time about
// t_fix (velocity always, rate for a carried beacon).
// The fix is stamped at t_fix; the filter carries it to t_ref. A beacon with no bearing in an
// epoch is represented by its bearings of the last carry_over_ns (compensated the same way) while
// that motion error stays within max_carried_motion_ratio of their noise. Until the filter knows
// the velocity (sigma < 1 m/s) — the cold start — each beacon's bearings are fitted as a line in
// time and taken at t_fix, and the lines' slopes give the vehicle's velocity and body rate, which
// the fix carries into the filter (docs/lpsd.md "Cold start"); a beacon too brief for a line is
// floored at cold_start_sigma_rad and its fix never validated. resect::estimate_pose
// solves the epoch (chi-square detection, exclusion with >= 5 beacons, the filter's prediction as
// the prior that decides a 3-beacon ambiguity); a solved fix updates filter::PoseFilter, whose
// state at t_ref is the epoch's output. Integrity of the output: validated (a fix with redundancy
// that passed the test and the filter's gate), degraded (no redundancy, or after an exclusion),
// coasting (no accepted fix this epoch; the filter's prediction within its max_coast_s), no fix
// (otherwise: nothing is output but the state). Each epoch then feeds the drift monitor
// (drift/drift_monitor.hpp): every camera's compensated bearings against the validated fix's pose
// (or, when the fix failed the consistency test, a relaxed solve of the same bearings) while
// moving; its state is the epoch's `drift`. Allocation: all storage is sized at construction;
// process() never allocates.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "camera/rig.hpp"
#include "codebook/chip_decoder.hpp"
#include "codebook/cyclic_code.hpp"
#include "decode/beacon_tracker.hpp"
#include "decode/window_controller.hpp"
#include "detect/frame_differencer.hpp"
#include "drift/drift_monitor.hpp"
#include "filter/pose_filter.hpp"
#include "map/beacon_map.hpp"
#include "nmea/epoch_writer.hpp"
#include "resect/estimator.hpp"
#include "source/frame.hpp"
#include "source/frame_source.hpp"

namespace lps::sim {
struct Scenario;
}

namespace lps::lpsd {

struct DetectionParams {
  detect::NoiseModel noise;
  double psf_sigma_px = 0.48;
  codebook::CodeParams code;
  double chip_period_ns = 2e9 / 300.0;
  int frames_per_chip = 2;
  bool reject_one_frame_events = false;
  bool image_motion_compensation = true;  // detect::MotionConfig::enabled
};

// What a scenario's simulated camera and beacons imply for detection: the sensor's noise
// model, the optics' PSF, the codebook and the beacons' chip timing.
DetectionParams detection_params(const sim::Scenario& scenario);

struct PipelineConfig {
  std::int64_t epoch_period_ns = 100'000'000;  // 1 / output rate
  resect::EstimatorOptions estimator;
  filter::FilterConfig filter;
  // A fused bearing's covariance: fused_sigma_scale^2 times what its centroids' sigmas give (their
  // errors are correlated through the tracker's background patch: 1.3-1.6x on the default pass,
  // docs/lpsd.md "Bearing sigma"), plus min_bearing_sigma_rad^2 (bias no fit sees).
  double fused_sigma_scale = 1.5;
  double min_bearing_sigma_rad = 3.5e-6;  // 0.0002 deg, added in quadrature
  // Floor of one centroid's sigma: a guard against a fit reporting none, below what a bright
  // beacon's fit gives (0.02 px made beacon 5's fused bearings at 800 us 0.26 of their sigma).
  double pixel_sigma_floor_px = 0.005;
  bool motion_compensation = true;
  // A beacon with no bearing in an epoch: its bearings of the previous epochs not older than
  // this (before t_ref) are compensated to t_ref and used instead (0: off).
  std::int64_t carry_over_ns = 0;
  // A carried bearing is used only while the motion that carried it adds at most this many times
  // its own sigma (the filter's velocity and rate uncertainty over its age): beyond, it would
  // count as redundancy it does not give.
  double max_carried_motion_ratio = 3.0;
  bool stale_motion_compensation = true;  // past max_coast_s: compensate with the last motion
  double max_velocity_sigma_for_compensation_mps = 1.0;
  // A fix is validated only when the motion that moved its bearings is known this well. The
  // motion's error is in the bearings' covariance (close_epoch()); this guards the start-up, when
  // the filter's velocity comes from a few fixes that may share a fault (a mis-surveyed beacon
  // the first fixes could not test); the filter settles near 0.1-0.15 m/s on the default pass.
  double max_velocity_sigma_for_validation_mps = 0.15;
  double cold_start_sigma_rad = 3.5e-4;  // fused-bearing floor while motion is unknown (0.02 deg)
  // ... for a beacon whose bearings were fitted as a line in time (the curvature the line leaves
  // out: a beacon 15 m abeam at 3.3 m/s bends its bearing by ~2e-5 rad over an epoch).
  double cold_start_fit_sigma_rad = 3.5e-5;
  bool cold_start_line_fit = true;  // false: the plain mean at its mean time (for comparison)
  // The lines' rates give the vehicle's velocity and body rate, which initialise the filter (its
  // first fix then knows its motion); sigma floors added to what the rates' noise gives.
  bool cold_start_motion = true;
  double cold_start_velocity_floor_mps = 0.02;
  double cold_start_rate_floor_rps = 0.002;
  // The rig camera each source (frame stream) is, in source order: one front end (detector,
  // tracker) per entry. Source 0 closes the epochs; feed the others' frames of the same instant
  // first.
  std::vector<std::size_t> camera_indices = {0};
  // The drift monitor (drift/drift_monitor.hpp): every validated fix while moving adds each
  // camera's bearings' residuals against the fix's pose and the rig's extrinsics.
  drift::DriftConfig drift;
};

// What one epoch gave (the last closed epoch).
struct EpochResult {
  std::int64_t t_ref_ns = 0;  // sensor time the output describes: a UTC multiple of the period
  std::int64_t utc_ns = 0;    // t_ref in UTC: exactly a multiple of the epoch period
  std::int64_t frame_timestamp_ns = 0;  // the closing frame's timestamp (latency reference)
  std::int64_t t_fix_ns = 0;  // sensor time of the fix: its own bearings' mean (0: no bearings)
  nmea::Integrity integrity = nmea::Integrity::kNoFix;
  std::optional<filter::FilterState> state;  // the output state (absent without a fix)
  resect::Status resection = resect::Status::kTooFewBeacons;
  filter::UpdateResult update = filter::UpdateResult::kInvalid;
  bool updated = false;  // a fix was offered to the filter
  int observations = 0;  // bearings collected
  int beacons_seen = 0;  // distinct map beacons among them
  int beacons_used = 0, beacons_excluded = 0;
  double protection_level_m = 0;
  double chi2 = 0;
  int dof = 0;
  resect::Vec3 rpy_sigma_rad = resect::Vec3::Zero();
  std::optional<drift::DriftState> drift;  // the drift monitor's state (absent when disabled)
};

struct PipelineStats {
  std::uint64_t frames = 0;
  std::uint64_t dropped_frames = 0;  // sequence gaps
  std::uint64_t observations = 0;
  std::uint64_t unknown_ids = 0;  // identified IDs not in the map
  std::uint64_t unprojectable = 0;
  std::uint64_t overflow = 0;  // bearings beyond the epoch buffer
  std::uint64_t epochs = 0, fixes = 0, validated = 0, degraded = 0, coasting = 0, no_fix = 0;
  std::uint64_t gated = 0;
  std::array<std::uint64_t, 16> resection_status{};  // epochs by resect::Status (index)
};

class Pipeline {
 public:
  static constexpr std::size_t kMaxRecords = 8192;  // bearings per epoch
  static constexpr double kMinFitSpreadS = 0.004;   // rms time spread for a cold-start line fit
  // A gap in camera 0's frames up to this long is caught up epoch by epoch (process()).
  static constexpr std::int64_t kCatchUpNs = 1'000'000'000;

  // map and rig must outlive the pipeline; sensors[i] is source i's sensor. Throws
  // std::invalid_argument for a bad configuration or a calibration that does not match its
  // sensor (size).
  Pipeline(const map::BeaconMap& map, const camera::Rig& rig,
           std::span<const source::SensorInfo> sensors, const DetectionParams& detection,
           PipelineConfig config);
  Pipeline(const map::BeaconMap& map, const camera::Rig& rig, const source::SensorInfo& sensor,
           const DetectionParams& detection, PipelineConfig config)
      : Pipeline(map, rig, std::span<const source::SensorInfo>(&sensor, 1), detection,
                 std::move(config)) {}

  // One frame of source `source_index`. Returns true when it closed an epoch (only source 0's
  // frames close epochs); epoch() then holds the result.
  bool process(const source::FrameView& frame, std::size_t source_index = 0) noexcept;
  const EpochResult& epoch() const { return epoch_; }
  const PipelineStats& stats() const { return stats_; }
  const decode::BeaconTracker& tracker(std::size_t source_index = 0) const {
    return *fronts_.at(source_index).tracker;
  }
  std::size_t sources() const { return fronts_.size(); }
  // The identified observations of source i's last frame (valid until its next process()).
  std::span<const decode::Observation> last_observations(std::size_t source_index) const {
    return fronts_.at(source_index).last;
  }
  std::size_t camera_of(std::size_t source_index) const { return fronts_.at(source_index).camera; }
  // The epoch's fused bearings, one per beacon, at epoch().t_fix_ns (what the resection was
  // given; valid until the next process()).
  std::span<const resect::Observation> fused() const { return fused_; }
  const PipelineConfig& config() const { return config_; }
  // The drift monitor, indexed by rig camera (nullptr when drift.enabled is false).
  const drift::DriftMonitor* drift() const { return drift_.get(); }
  // STATUS fields of the drift monitor: ",drift=<state>,drift_deg=<|d|>/<sigma>;..." (per rig
  // camera with a source, in source order; "-" when unidentifiable), only the state when the
  // whole would not fit in max_chars; empty when disabled.
  std::string drift_status(std::size_t max_chars) const;
  // The read-only GET parameter `drift`: "<state>;<camera>:<|d|>/<sigma>;...;rel:<max |d_i -
  // d_j|>" in degrees (no commas: a protocol field), e.g. "flagged;front:0.256/0.004;rear:...".
  std::string drift_parameter() const;
  // The run summary's "drift" object (JSON text): state, and per camera rotation_deg,
  // sigma_deg (null when unidentifiable), chi2, dof, persistence, views. "null" when disabled.
  std::string drift_json() const;

  // Runtime changes (between frames): a new map (the caller keeps it alive), epoch period.
  void set_map(const map::BeaconMap& map);
  void set_epoch_period(std::int64_t ns) { config_.epoch_period_ns = ns; }
  void set_filter_max_coast(double s);
  // UTC - sensor time (ns): epochs are closed on the UTC grid of the epoch period, so each
  // epoch's reference time is a whole UTC multiple of the period (what NMEA's hhmmss.ss shows).
  void set_utc_offset(std::int64_t utc_minus_sensor_ns) { utc_offset_ns_ = utc_minus_sensor_ns; }

 private:
  struct Record {
    int beacon = 0;  // index into map_->beacons()
    std::int64_t t_ns = 0;
    resect::Vec3 bearing = resect::Vec3::UnitX();
    resect::Vec3 origin = resect::Vec3::Zero();
    resect::Mat2 sqrt_info = resect::Mat2::Identity();
    std::uint64_t epoch = 0;  // the epoch it was collected in
    std::size_t camera = 0;   // rig camera index
  };
  void close_epoch(const source::FrameView& frame) noexcept;

  const map::BeaconMap* map_;
  const camera::Rig& rig_;
  PipelineConfig config_;
  codebook::Codebook book_;
  codebook::ChipDecoder chips_;
  struct FrontEnd {
    std::size_t camera = 0;
    std::unique_ptr<detect::FrameDifferencer> detector;
    std::unique_ptr<decode::BeaconTracker> tracker;
    std::span<const decode::Observation> last;
    std::uint64_t last_sequence = 0;
    bool have_sequence = false;
  };
  std::vector<FrontEnd> fronts_;
  filter::PoseFilter filter_;
  std::vector<Record> records_;
  std::vector<Record> comp_;   // scratch: records compensated to t_ref
  std::vector<Record> later_;  // scratch: records from after the epoch being closed, for the next
  std::array<bool, resect::kMaxBeacons> fused_line_fit_{};  // per fused_: cold-start line fit
  // Cold start: each line-fitted beacon's bearing rate (tangent coordinates of `mean`, rad/s)
  // and its information, for the motion the fix initialises the filter with (cold_motion()).
  struct BearingRate {
    std::uint32_t id = 0;
    resect::Vec3 mean = resect::Vec3::UnitX();   // body-frame bearing the basis is taken at
    resect::Vec3 origin = resect::Vec3::Zero();  // its camera's centre, body frame
    resect::Vec2 rate = resect::Vec2::Zero();
    resect::Mat2 info = resect::Mat2::Zero();
  };
  std::array<BearingRate, resect::kMaxBeacons> rates_{};
  std::size_t rate_count_ = 0;
  std::array<double, 2 * resect::kMaxBeacons + 1> motion_chi2_limit_{};  // by dof, p = 1e-3
  // The vehicle's velocity (world) and body rate from the epoch's bearing rates about `fix`:
  // false when fewer than 4 used beacons have a rate or their rates disagree (chi-square).
  bool cold_motion(const resect::Estimate& fix, filter::PoseMeasurement* m) const noexcept;
  std::vector<char> has_new_;  // scratch: per beacon, a bearing of this epoch
  std::size_t record_count_ = 0;
  std::vector<resect::Observation> fused_;
  std::vector<int> per_beacon_first_;  // scratch: first record index per beacon
  std::int64_t next_boundary(std::int64_t sensor_ns) noexcept;
  std::int64_t epoch_end_ns_ = -1;
  std::int64_t epoch_end_utc_ns_ = 0;
  bool late_close_ = false;  // the epoch being closed is closed a period or more late
  std::int64_t utc_offset_ns_ = 0;
  EpochResult epoch_;
  PipelineStats stats_;
  std::unique_ptr<drift::DriftMonitor> drift_;
  std::vector<resect::Observation> drift_fused_;  // scratch: the relaxed solve's bearings
  void make_drift();
  void drift_epoch(const EpochResult& e, const std::optional<filter::FilterState>& motion,
                   const std::optional<resect::Pose>& fix_pose, std::size_t comp_count) noexcept;
};

}  // namespace lps::lpsd
