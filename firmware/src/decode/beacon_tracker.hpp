// Beacon tracker: modulation regions -> tracks -> blink-code IDs -> identified pixel observations.
//
// Method: nearest-neighbour association of the detector's regions to tracks (greedy by distance,
// gated in pixels); a track coasts through frames without a region (a beacon that does not change
// for up to 4 chips loses its modulation for a while) and dies after max_missed_frames (an
// identified one after max_missed_frames_identified) without a region in which its own samples
// did not show the beacon either (a significant fit, an on frame
// where the decoded code is on, or before an ID a change to on): a faint beacon's modulation
// hovers round the detector's threshold and its regions come and go. Each track samples, every
// frame it lies in the view, the level where the spot is predicted (aperture photometry: 3x3 sum
// minus the 16-pixel ring's background, the best of 3x3 positions around the prediction of the
// track's motion filter, decode/spot_motion.hpp, so a moving spot keeps its level; the detector's
// regions lag a moving spot and only seed it), time-stamped at that row's mid-exposure
// (FrameView::row_mid_exposure_ns: rolling shutter). Once the track has a background patch (below)
// over the search and the camera is not shaking, the photometry is of the frame minus that
// background: a far beacon sits on the horizon, and a ring across the sky / ground edge leaves a
// bias that differs between neighbouring positions by more than a faint spot's level. The
// samples of the last code period go through codebook::FrameDecoder (any start phase, dropped
// frames, drift); before an ID, when they do not decode, those of the last decode_periods periods
// folded onto one (a chip faded by scintillation in one period is averaged with the others).
// Before an ID, where the track's own samples do not reach back a whole window, the window starts
// with the spot's levels in the detector's kept frames before the track was born
// (detect::BlockHistory: block photometry along the spot's path), each part soft-limited against
// its own off and on levels: a faint beacon the detector finds 15-60 frames after it came into
// view is decoded once it has been in view for a period. Only tracks whose own samples blink (a
// usual on level 4 sigma above the off level, after 12 samples) are decoded that way.
// Samples are soft-limited first, tanh((level - off) / max(3 sigma, half the usual on level)), so
// that scintillation's bright frames do not pull the decoder's mid-range threshold above the
// faded ones. An ID is accepted when the decode's confidence and corrected-chip count pass the
// thresholds; this is where glints (one frame, no codeword), mains flicker (periodic at 100/120 Hz,
// not a codeword of weight 18 with runs <= 4) and vibration edges (random contrast) are rejected.
// Tracks that have not changed state min_flips times after probation_frames (a beacon changes at
// least every 4 chips) are dropped early, which keeps a glint storm from filling the table. A
// track keeps its ID while seen and is re-decoded every period; a re-decode to a different ID
// drops the track (it is born again and must re-acquire). Frames are classified on / off by the
// level's significance over the track's off level (its lower quartile; sigma from the noise
// model); once a track is identified its decoded code and chip phase decide the state of the
// exposures that lie inside a chip: inside an on chip a frame is on when 3 sigma above off, of up
// to 6 times the usual level (deep scintillation peaks are beacon frames), and otherwise neither
// (a fade, whose light must not enter the background); inside an off chip it is off when within
// 2 sigma, otherwise neither (a glint). Off frames update a per-track background patch
// (exponential mean, latest frame only when the spot moves, glints excluded), on frames give the
// centroid: detect::fit_spot on (frame - background), i.e. the modulation amplitude, with its own
// sigma, reported only when significant and when one spot explains the patch (chi-square per
// degree of freedom <= 4, after a second fit without up to 6 pixels far above the first that lie
// 2 px or more from the spot: a glint beside it). Outputs per frame: identified observations in on
// frames, fixed capacity. Assumptions: beacons are at least gate_px apart in the image; one track
// per beacon (a second track that decodes to an ID already held nearby is dropped); own image
// motion below ~1 px a frame beyond the image's global motion, which the detector estimates
// (detect::ImageShift, a shift and a rotation): tracks, their motion filters and their background
// patches move with it (a patch by whole pixels, carrying the rest, so its background stays on the
// same piece of scene); what the detector missed (an axis without features) the lit tracks'
// common innovation moves the others by. Allocation: all storage is sized at construction;
// update() never allocates.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "codebook/chip_decoder.hpp"
#include "codebook/frame_decoder.hpp"
#include "decode/spot_motion.hpp"
#include "detect/frame_differencer.hpp"
#include "detect/spot_centroid.hpp"
#include "source/frame.hpp"

namespace lps::decode {

struct TrackerConfig {
  codebook::FrameTiming timing;
  double gate_px = 6.0;        // association gate
  int max_missed_frames = 14;  // coast through a 4-chip run at 2 frames a chip, plus margin
  // An identified track coasts three times as long: a faint far beacon (S/B 0.5, scintillation
  // index ~1) shows nothing in 14 frames now and then, and its ID costs 0.3-0.5 s to regain
  // (default pass, 3000 frames: of the visible frames 0.933 -> 0.990 detected, 7 -> 1 deaths).
  int max_missed_frames_identified = 42;
  // FrameDecoder soft agreement needed to accept an ID: random flicker decodes in ~3.5e-5 of
  // windows, ~3e-5 at >= 0.40 (docs/blink_code.md; 0.45 rejected far beacons decoded at 0.43).
  float min_confidence = 0.40f;
  double min_fit_snr = 5.0;           // an on-frame fit's amplitude / its standard deviation
  double min_amplitude_ratio = 0.25;  // and at least this fraction of the track's mean amplitude
  int max_chip_errors = 1;            // corrected chips allowed in an accepted decode
  // Before an ID, when the last period does not decode, the last this many periods folded onto
  // one: a far beacon's chips fade with scintillation, and one faded chip in one period is
  // averaged out. Re-decodes of an identified track use one period, so a changed ID shows within
  // a period.
  int decode_periods = 2;
  // A beacon changes state at least every 4 chips (runs <= 4); a track that has not changed
  // state min_flips times by this age is a one-off (a glint) and is dropped to free its slot.
  int probation_frames = 50;
  int min_flips = 3;
  detect::NoiseModel noise;  // for the centroid's weights
  detect::SpotFitConfig fit;
  double background_alpha = 0.25;  // off-state background patch: exponential mean
  // An identified track's level weighs the aperture's pixels by the PSF (fit.psf_sigma_px) rather
  // than summing them: 1.7-1.8x the SNR on a background-limited spot (docs/detection.md).
  bool psf_weighted_level = true;
};

// One identified beacon in one frame.
struct Observation {
  std::uint32_t id = 0;
  double x = 0, y = 0;       // full-sensor pixels, sub-pixel centroid
  double sigma_px = 0;       // standard deviation estimate of x and y (the larger)
  std::int64_t t_ns = 0;     // mid-exposure of the centroid's row
  int track_age_frames = 0;  // frames since the track was born
  float confidence = 0;      // the last decode's soft agreement, [-1, 1]
  std::uint32_t track = 0;   // the track's serial number (stable while tracked)
};

// What a track is doing this frame, for evaluation and the window controller.
struct TrackState {
  std::uint32_t serial = 0;
  bool identified = false;
  std::uint32_t id = 0;
  double x = 0, y = 0;
  int age_frames = 0;
  int missed_frames = 0;
  // Read-only diagnostics (the bench test, docs/host_tools.md): the last accepted decode's soft
  // agreement and chip-0 start (codebook::WindowMatch::chip0_t_ns, 0 before the first), how many
  // decodes were accepted, and the fitted modulation amplitude (exponential mean, DN; 0 before
  // the first significant on-frame fit).
  float confidence = 0;
  std::int64_t chip0_t_ns = 0;
  int decodes = 0;
  double amplitude_dn = 0;
};

struct TrackerStats {
  int tracks = 0;
  int identified = 0;
  int decodes = 0;              // decode attempts this frame
  int accepted = 0;             // of which accepted
  int dropped_id_change = 0;    // tracks dropped because a re-decode disagreed (this frame)
  int dropped_duplicate = 0;    // second tracks of an identified beacon (at their ID, or later)
  int dropped_unmodulated = 0;  // tracks that never blinked like a beacon (glints)
  int births = 0;
  int on_samples = 0;       // identified tracks' samples classified on
  int unclassified = 0;     // identified tracks' samples between the on and off levels
  int fits_rejected = 0;    // on samples whose fit failed or was not significant
  int no_background = 0;    // on samples before an off sample filled the background
  int fits_gated = 0;       // identified tracks' fits or centroids outside their gate: not taken
  int ring_clipped = 0;     // samples with ring pixels left out (a glint, a bright spot's wings)
  int pair_fits = 0;        // fits of the spot together with a light beside it
  int history_decodes = 0;  // decode attempts on the detector's history (young tracks)
};

class BeaconTracker {
 public:
  static constexpr int kMaxTracks = 128;
  static constexpr int kHistory = 512;  // samples per track (> one period at 2 kfps / 0.23 s)
  static constexpr int kPatch = 7;      // background / fit patch side
  static constexpr int kMaxObservations = kMaxTracks;

  // chips must outlive the tracker. Throws std::invalid_argument for a bad configuration.
  BeaconTracker(const codebook::ChipDecoder& chips, TrackerConfig config);

  // One frame: its regions from the detector (same frame) and the image's motion since the
  // previous frame (FrameDifferencer::shift(); zero without motion compensation): every track
  // moves with it before it is associated and sampled. Returns the identified observations
  // (valid until the next call). Never allocates, never throws.
  // history (the detector's, FrameDifferencer::history(); may be null): a track younger than a
  // code period is decoded from its spot's levels in the detector's last frames, so its first
  // decode needs the beacon to have been in view for a period, not the track to have lived one.
  std::span<const Observation> update(const source::FrameView& frame,
                                      std::span<const detect::Region> regions,
                                      const detect::ImageShift& shift = {},
                                      const detect::BlockHistory* history = nullptr) noexcept;

  // The live tracks after the last update (identified or not).
  std::span<const TrackState> tracks() const { return {states_.data(), state_count_}; }
  const TrackerStats& stats() const { return stats_; }
  const TrackerConfig& config() const { return config_; }
  void reset();

 private:
  struct Track {
    bool active = false;
    bool identified = false;
    std::uint32_t id = 0;
    std::uint32_t serial = 0;
    float confidence = 0;
    std::int64_t chip0_t_ns = 0;  // the last accepted decode's start of chip 0
    int decodes = 0;              // accepted decodes
    double x = 0, y = 0;          // best position (fit when measured, else the region)
    int cx = 0, cy = 0;           // sampling / patch centre, full-sensor pixels
    int age = 0, missed = 0;
    int samples_since_decode = 0;
    int flips = 0;                // on <-> off changes of the classified state
    int last_state = -1;          // -1 none yet, 0 off, 1 on
    int frames_since_fit = 1000;  // frames since the last accepted centroid fit
    int code_on_unfit = 0;        // frames inside a decoded on chip since the last fit
    int off_count = 0;            // off frames in the background patch since the last re-centre
    double amplitude = 0;         // exponential mean of the fitted amplitude, DN
    // Where the spot is and how it moves, from the frames classified on (not started: none yet).
    SpotMotion lit;
    double carry_x = 0, carry_y = 0;  // image motion not yet applied to the patch (< 0.5 px)
    std::array<float, kPatch * kPatch> background{};
    std::array<codebook::FrameSample, kHistory> history{};
    std::array<float, kHistory> sigma{};  // each sample's noise (the noise model), DN
    int head = 0, count = 0;              // ring buffer
    bool associated = false;
    bool lit_this_frame = false;
    // Its own samples showed the beacon this frame (a significant fit, an on frame where the
    // decoded code is on, or, before an ID, a change to on): it lives without the detector.
    bool self_seen = false;
  };

  void start_track(const detect::Region& r);
  void sample(Track& t, const source::FrameView& f) noexcept;
  void recentre(Track& t, int cx, int cy) noexcept;
  void try_decode(Track& t, const source::FrameView& f,
                  const detect::BlockHistory* history) noexcept;
  // The samples' usual on level is clearly above their off level (a beacon's, not a glint's).
  bool blinks(const codebook::FrameSample* samples, const float* sigma, int n) noexcept;
  // n samples soft-limited against the off and on levels of n_ref reference samples, into out.
  bool soft_limit(const codebook::FrameSample* samples, const float* sigma, int n,
                  const codebook::FrameSample* ref, int n_ref, codebook::FrameSample* out) noexcept;
  // One decode of n soft samples over `periods` code periods: the match when it passes the
  // acceptance thresholds.
  std::optional<codebook::WindowMatch> decode_soft(const codebook::FrameSample* soft, int n,
                                                   int periods, std::int64_t exposure_ns) noexcept;
  void accept(Track& t, const codebook::WindowMatch& m) noexcept;
  void common_motion() noexcept;
  // Two identified tracks of one ID that have come together: the one fitted longer ago goes, with
  // its observation and state of this frame.
  void drop_duplicates() noexcept;
  double jitter_px() const noexcept;
  bool off_level(const Track& t, int n, float* off, float* upper) noexcept;
  bool off_level(const codebook::FrameSample* samples, int n, float* off, float* upper) noexcept;
  enum class CodeState { kUnknown, kOn, kOff };
  CodeState code_state(const Track& t, std::int64_t t_ns, std::int64_t exposure_ns) const noexcept;
  // The PSF's shares of a spot d px from a pixel's centre in it and its two neighbours (1D), the
  // PSF widened by the spot's position uncertainty.
  std::array<double, 3> psf_shares(double d, double position_sigma_px) const noexcept;
  // A sample's state (false: neither clearly; *glint: far above the usual on level).
  bool classify(const Track& t, float level, float sigma, CodeState code, bool* on,
                bool* glint) noexcept;

  codebook::FrameDecoder frames_;
  TrackerConfig config_;
  double frame_ns_;
  // The PSF-weighted level's weights for a spot on a pixel's centre (1D), their 2D sum / sum of
  // squares and sum (BeaconTracker's constructor).
  std::array<float, 3> centre_w_{1, 1, 1};
  float centre_scale_ = 1, centre_sum_ = 9;
  std::vector<Track> tracks_;
  std::uint32_t next_serial_ = 1;
  std::vector<codebook::FrameSample> scratch_;
  std::vector<codebook::FrameSample> window_;  // a decode's own samples, oldest first
  std::vector<float> window_sigma_;
  std::vector<detect::HistoryLevel> levels_;    // a young track's levels from the history
  std::vector<codebook::FrameSample> history_;  // the same as decoder samples, and their sigmas
  std::vector<float> history_sigma_;
  std::vector<float> sort_scratch_;
  std::array<Observation, kMaxObservations> observations_{};
  std::size_t observation_count_ = 0;
  std::array<TrackState, kMaxTracks> states_{};
  std::size_t state_count_ = 0;
  struct Pair {
    float d2;
    int track, region;
  };
  std::vector<Pair> pairs_;
  std::array<float, kMaxTracks> innovation_x_{}, innovation_y_{};
  // From an identified track fitted in the last 4 frames (while the camera
  // shakes: or missing at most 2 of its code's on frames since its last fit).
  std::array<bool, kMaxTracks> innovation_beacon_{};
  int innovation_count_ = 0;
  int shaking_frames_ = 0;  // > 0: the image moved by more than kShakingPx lately
  std::vector<std::uint8_t> region_used_;
  TrackerStats stats_;
};

}  // namespace lps::decode
