// Beacon bench test: which beacons a static camera sees, their IDs, chip periods and brightness.
//
// Method: two passes over the same frames (a replay, or a scenario rendered twice from its seed).
// Pass 1 is the camera's own pipeline, detect::FrameDifferencer -> decode::BeaconTracker, wired as
// lps-eval detect wires it; per ID it counts observations, the first identification, every
// accepted decode's confidence, the fitted amplitude and the position, and lists modulated tracks
// that never decoded. Pass 2 measures each identified beacon's chip period from its light curve:
// every frame gives the level at the beacon's pixel (3x3 aperture minus the 16-pixel ring's
// background), and the model "level = off + A x the fraction of this frame's exposure during
// which the beacon's known code (its ID) was lit" is fitted over the whole run, with the code's
// chip boundaries at t_ref + phase + k P (t_ref the run's middle). off and A are solved linearly
// for each (phase, P); phase and P by a grid over one code period and +-2000 ppm, then pattern
// search; the standard deviation comes from the Gauss-Newton normal matrix at the optimum. A frame
// whose exposure straddles a chip boundary times that boundary to a fraction of the exposure, so
// the precision needs long exposures (3 ms of a 3.33 ms frame: a few ppm in 2 s); with a 200 us
// exposure the boundaries are only bracketed by frames and it degrades to ~a frame over the run
// (the sigma says so). Cross-check: the drift of successive decodes' chip-0 times (each located to
// about half a frame), a straight-line fit over the run.
// Assumptions: camera and beacons static (pass 2 samples at each beacon's final position); the
// measured period is in the camera's clock (camera and beacon drift are relative). Outputs:
// BenchResult, printed by lps-beacon-bench as one JSON object.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "codebook/cyclic_code.hpp"
#include "detect/frame_differencer.hpp"
#include "source/frame.hpp"
#include "source/frame_source.hpp"

namespace lps::benchtest {

struct BenchConfig {
  std::int64_t chip_period_ns = 6666667;  // configured: frames_per_chip / camera_fps, whole ns
  int frames_per_chip = 2;
  codebook::CodeParams code;
  detect::NoiseModel noise;
  double psf_sigma_px = 0.48;
  double max_search_ppm = 2000;  // chip-period search range around the configured one
};

struct ChipPeriodFit {
  double chip_period_ns = 0;
  double sigma_ns = 0;  // 0 when the light curve does not constrain it (no straddling frames)
  double off_level_dn = 0, on_off_dn = 0;  // fitted aperture levels
  double residual_rms_dn = 0;
  double exposure_fraction = 0;  // median exposure / frame period
  int samples = 0;
};

struct BeaconReport {
  std::uint32_t id = 0;
  std::int64_t observations = 0;  // identified on-frame observations (decode::Observation)
  std::int64_t frames_identified = 0;
  std::int64_t first_identified_ns = -1;  // since the first frame
  int tracks = 0;                         // tracks that held this ID (1 on a clean bench)
  std::vector<float> confidences;         // every accepted decode's
  std::vector<std::int64_t> chip0_ns;     // every accepted decode's chip-0 time (first track)
  double amplitude_dn = 0;                // the tracker's fitted amplitude, last value
  double x = 0, y = 0;                    // last position, full-sensor pixels
  std::optional<ChipPeriodFit> light_curve;
  std::optional<double> decode_chip_period_ns;  // from the chip-0 drift
};

struct UnidentifiedTrack {
  std::uint32_t serial = 0;
  double x = 0, y = 0;
  int age_frames = 0;
};

struct BenchResult {
  BenchConfig config;
  std::int64_t frames = 0, errors = 0, timeouts = 0;
  std::int64_t first_t_ns = 0, last_t_ns = 0;
  std::int64_t decodes = 0;
  std::map<std::uint32_t, BeaconReport> beacons;
  std::vector<UnidentifiedTrack> unidentified;  // modulated tracks that never decoded (> 1 period)
  std::vector<std::string> error_messages;      // the first few frame errors
};

// Where the frames come from: open() is called once per pass and must return a started source
// positioned at the first frame (a replay rewound, a scenario rendered afresh from its seed).
struct SourceFactory {
  virtual ~SourceFactory() = default;
  virtual source::FrameSource& open() = 0;
};

// Runs both passes; max_frames bounds each (0: to the source's end). Throws source::SourceError
// and std::invalid_argument for start-up problems; per-frame errors are counted in the result.
BenchResult run_bench(SourceFactory& sources, const BenchConfig& config, std::int64_t max_frames);

// The model fit of pass 2 over one beacon's samples (exposed for tests). chips: the ID's code.
struct LevelSample {
  std::int64_t t_mid_ns = 0, exposure_ns = 0;
  double level = 0;
};
std::optional<ChipPeriodFit> fit_chip_period(const std::vector<LevelSample>& samples,
                                             const std::vector<std::uint8_t>& chips,
                                             double nominal_chip_ns, double frame_ns,
                                             double max_search_ppm);

// One JSON object (docs/host_tools.md, "Bench-testing beacons"). Unknown values are omitted.
nlohmann::json to_json(const BenchResult& r);

}  // namespace lps::benchtest
