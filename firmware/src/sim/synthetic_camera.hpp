// The synthetic camera: a physically modelled twin of the real sensor, behind FrameSource.
//
// This header fixes the contract other stages build against (the ground truth per frame); the
// scenario, optics, sensor, scene and atmosphere models live beside it (sim/scenario.hpp ...).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "source/frame_source.hpp"

namespace lps::sim {

struct Scenario;  // sim/scenario.hpp: loaded and validated from YAML

// What was really there in one frame, for evaluation.
struct BeaconTruth {
  std::uint32_t id = 0;            // blink-code ID
  bool in_view = false;            // projects inside the frame's readout window
  bool on = false;                 // LED lit at mid-exposure of the beacon's row
  double on_fraction = 0;          // fraction of the beacon's row exposure the LED was lit
  Eigen::Vector2d pixel = {0, 0};  // true image position, full-sensor pixels (centroid of the PSF)
  double signal_e = 0;             // expected LED electrons per frame when fully on (whole spot)
  double background_e = 0;         // expected background electrons per pixel per frame at the spot
  double peak_sbr = 0;             // per-pixel signal-to-background ratio at the spot's peak
  // Added by the simulator (not part of the original contract):
  bool projects = false;           // the camera model images it (pixel is meaningful)
  double range_m = 0;              // camera centre to beacon
  double scintillation_gain = 1;   // this frame's log-normal intensity factor (mean 1)
  double row_mid_exposure_ns = 0;  // mid-exposure time of the row the spot lies on (absolute)
  bool occluded = false;           // its light blocked at that time (Beacon::occluded_s): not drawn
};

struct FrameTruth {
  std::uint64_t sequence = 0;
  std::int64_t timestamp_ns = 0;
  bool dropped = false;  // the sensor produced it but it was lost (the source skips it)
  Eigen::Matrix3d R_world_body = Eigen::Matrix3d::Identity();  // true T_world_body at mid-frame
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  std::vector<BeaconTruth> beacons;  // one per beacon of the scenario, in scenario order
};

class SyntheticCamera : public source::FrameSource {
 public:
  // Throws source::SourceError for an invalid scenario.
  explicit SyntheticCamera(const Scenario& scenario);
  ~SyntheticCamera() override;

  const source::SensorInfo& sensor() const override;
  void start() override;
  void stop() override;
  source::NextStatus next(std::chrono::nanoseconds timeout, source::FrameView* out) override;
  bool request_window(const source::Window& w) override;
  source::Window window() const override;
  std::string_view last_error() const override;

  // Ground truth of the frame last returned by next().
  const FrameTruth& truth() const;
  // Ground truth of the frames dropped just before it (dropped = true), oldest first; at most
  // kMaxSkippedTruths are kept (a longer run of drops keeps its first 15 and its last).
  static constexpr std::size_t kMaxSkippedTruths = 16;
  std::span<const FrameTruth> skipped_truths() const;
  // Ends the stream (kEnd) after this many sensor frames, dropped ones included; 0: unbounded.
  // Starts from the scenario's `frames`.
  void set_frame_limit(std::int64_t frames);
  // The frame period of a readout window: max(1 / frame_rate, (height + vblank) * line time).
  double frame_period_s(const source::Window& w) const;
  const Scenario& scenario() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lps::sim
