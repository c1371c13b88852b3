// lps-eval detect: the synthetic camera -> detector -> tracker against the simulator's truth.
//
// Method: runs SyntheticCamera(scenario) frame by frame through detect::FrameDifferencer and
// decode::BeaconTracker (optionally the WindowController), and scores every frame against
// sim::FrameTruth. A beacon-frame is a frame in which the beacon is in view and lit for its whole
// exposure (a dark LED cannot be seen), counted after the beacon's acquisition (its first correct
// observation) and only for beacons whose per-pixel SBR reaches min_sbr (the targets
// apply to SBR >= 0.3). An observation is correct when its ID is a beacon in view and it lies
// within match_px of that beacon's true pixel; wrong when it carries a scenario beacon's ID but
// sits on another beacon (or that beacon is out of view); mislocated when it is far from its
// beacon and from every other; a ghost when its ID is no beacon of the scenario. The centroid bound
// is the Cramer-Rao bound of a pixel-integrated Gaussian spot (the optics' psf_sigma_px) with the
// frame's signal (signal_e x scintillation_gain x on_fraction), background_e and the sensor's read
// noise, background known, amplitude unknown, evaluated at the true sub-pixel position. Outputs:
// DetectEvalResult (lps-eval prints it as one JSON object).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace lps::eval {

struct DetectEvalConfig {
  std::string scenario_path;
  std::int64_t frames = 0;               // 0: the scenario's own count
  bool window_control = false;           // let the window controller move the readout window
  bool reject_one_frame_events = false;  // detect::DifferencerConfig's glint option
  bool motion_compensation = true;       // detect::MotionConfig::enabled
  bool psf_weighted_level = true;        // decode::TrackerConfig's (false: the 3x3 sum)
  double min_sbr = 0.3;                  // beacons below this per-pixel SBR are not scored
  double match_px = 2.0;                 // an observation this close to the truth is that beacon
  int verbose_every = 0;                 // > 0: a trace of every Nth frame on stderr
  double jump_px = 20.0;  // a true pixel jumping this far between frames: a new episode
  // Overrides of the scenario file (unset: the file's): its random seed (clock offsets, noise,
  // scintillation, glints: another draw of the same scene) and its exposure.
  std::optional<std::uint64_t> seed;
  std::optional<double> exposure_us;
};

// One beacon's continuous stretch in view (and unblocked: sim::Beacon::occluded_s).
struct EpisodeResult {
  std::uint32_t id = 0;
  bool scored = false;                  // SBR >= min_sbr, and identified or in view >= 0.5 s
  std::optional<double> acquisition_s;  // from coming into view to the correct ID
  double in_view_s = 0;                 // first to last frame in view
  std::int64_t beacon_frames = 0, detected = 0;
  std::int64_t visible_frames = 0, visible_detected = 0;  // of those, SNR >= 5 in a 3x3 aperture
  double ideal_frames = 0;  // the beacon-frames an ideal detector would see (DetectEvalResult)
  double mean_snr = 0;      // the photons' SNR in a 3x3 aperture, mean over its beacon-frames
};

struct DetectEvalResult {
  std::string scenario;
  std::uint64_t seed = 0;          // the scenario's, or the override
  double exposure_us = 0;          // likewise
  std::int64_t frames = 0;         // frames processed
  std::int64_t beacon_frames = 0;  // scored beacon-frames after acquisition
  std::int64_t detected = 0;       // of which with a correct observation
  // Beacon-frames whose spot (signal x this frame's scintillation) has an SNR >= 5 in a 3x3
  // aperture: what the photons let any detector see; and of those, detected.
  std::int64_t visible_frames = 0, visible_detected = 0;
  // The beacon-frames an ideal detector would see, expected: one that knows each spot's true
  // position and shape and reports it when its matched filter's amplitude lies 4 of its sigmas
  // above zero (the tracker's floor for a fit in a lit frame; a false alarm in 3e-5 frames). A
  // frame of expected matched-filter SNR mu (spot_detection_snr) counts Phi(mu - 4). Over the
  // beacon-frames, the detection rate's bound at that false-alarm rate.
  double ideal_frames = 0;
  // Per episode (a beacon continuously in view; a teleporting pose starts a new one):
  int beacons_scored = 0;         // episodes with SBR >= min_sbr
  int beacons_acquired = 0;       // of which identified
  int beacons_within_half_s = 0;  // identified within 0.5 s of coming into view
  int beacons_below_sbr = 0;
  int beacons_brief = 0;  // in view < 0.5 s and never identified (not scored)
  std::int64_t observations = 0;
  std::int64_t correct = 0;
  std::int64_t wrong_ids = 0;        // an ID on another beacon's spot (or of a beacon out of view)
  std::int64_t mislocated = 0;       // the right ID more than match_px from its beacon, near none
  std::int64_t outliers_5sigma = 0;  // correct observations more than 5 of their sigmas off
  std::int64_t ghost_ids = 0;
  // Frames a beacon in view had its light blocked (sim::Beacon::occluded_s; not beacon-frames),
  // and observations of it in them: positions the photons never showed.
  std::int64_t occluded_frames = 0, occluded_observations = 0;
  std::int64_t decodes = 0;  // accepted decodes (initial and re-decodes)
  std::int64_t timeouts = 0, errors = 0;
  std::int64_t window_changes = 0;
  // Why identified tracks' frames gave no observation (sums of decode::TrackerStats).
  std::int64_t on_samples = 0, unclassified = 0, fits_rejected = 0, no_background = 0;
  std::int64_t ring_clipped = 0, pair_fits = 0;  // lights the photometry and the fit worked round
  std::int64_t fits_gated = 0;  // identified tracks' fits or centroids outside their gate
  std::int64_t births = 0, history_decodes = 0;  // tracks born; young tracks' history decodes
  std::vector<double> acquisition_s;             // per acquired beacon
  std::vector<EpisodeResult> episodes;
  std::optional<double> centroid_rmse_px, centroid_crlb_px;
  double pipeline_ms_per_frame = 0;  // detector + tracker, wall clock (informative only)
};

// Throws (sim::ScenarioError, std::invalid_argument) for a bad scenario or configuration.
DetectEvalResult run_detect_eval(const DetectEvalConfig& config);

// One JSON object: the keys (frames, beacon_frames, detect_rate, correct_id_rate,
// wrong_ids, ghost_ids, acq_median_s, acq_p95_s, centroid_rmse_px, centroid_crlb_px) and the counts
// behind them. A rate without a denominator is omitted, never NaN.
nlohmann::json to_json(const DetectEvalResult& r);

// The Cramer-Rao bound of one axis (x) of a pixel-integrated Gaussian spot's centre; frac_x/y in
// [-0.5, 0.5] is the true position relative to the nearest pixel centre. Electrons throughout.
double spot_centroid_crlb_px(double signal_e, double psf_sigma_px, double background_e,
                             double read_noise_e, double frac_x, double frac_y);

// The SNR of the same spot's amplitude, fitted with its position and shape known (the matched
// filter: signal x sqrt(sum g^2 / var) over the pixels' PSF shares g).
double spot_detection_snr(double signal_e, double psf_sigma_px, double background_e,
                          double read_noise_e, double frac_x, double frac_y);

}  // namespace lps::eval
