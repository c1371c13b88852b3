// Beacon tracker: association, level sampling, on/off classification, centroid, FrameDecoder.
#include "decode/beacon_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace lps::decode {

namespace {
constexpr int kHalf = BeaconTracker::kPatch / 2;
constexpr std::size_t kMaxPairs = 4096;
constexpr double kShakingPx = 0.3;  // an image shift this large: the camera is shaking
constexpr int kShakingHoldFrames = 60;
constexpr float kGlintFactor = 3.0f;  // a level this many times the usual on level: a glint
// A frame the decoded code puts inside an on chip: on when this significant above the off
// level, with a fit of this fraction of the usual amplitude, and up to this many times the
// usual level (scintillation peaks of 4x occur at index 0.4). The code already says the beacon
// is lit, so this is not a detection decision but a floor under the fit (which has its own
// min_fit_snr): at 3 sigma a beacon of SNR 12 (a 3x3 aperture's photons) lost 4 % of its frames
// to scintillation fades, at 2 sigma 2 % (default scenario, 3000 frames: detect rate 0.65 ->
// 0.74, of the visible frames 0.86 -> 0.93); at 1.5 and 1 fits to noise came through.
constexpr float kCodeOnSigma = 2.0f;
constexpr float kCodeOffSigma = 2.0f;
constexpr double kCodeOnAmplitudeRatio = 0.1;
// And the fit's own floor there: its SNR (amplitude / its sigma) at least 4 instead of
// min_fit_snr. The fit starts where the track predicts the spot, in a frame the code lights;
// the default pass's far beacons (S/B 0.5, scintillation index ~1) keep 0.938 -> 0.958 of their
// frames (seeds 1-8), with none mislocated nor 5 sigma off, the centroid's RMSE still
// 1.03-1.17x its Cramer-Rao bound (at 3.5: 0.966, likewise clean; docs/detection.md).
constexpr double kCodeOnFitSnr = 4.0;
// An identified track's fit farther from its prediction than this many of their combined
// standard deviations, and than kFitGateMinPx, is not its beacon.
constexpr double kFitGateSigmas = 4.0;
constexpr double kFitGateMinPx = 1.5;
constexpr float kCodeOnGlintFactor = 6.0f;
constexpr double kCodeEdgeMargin = 0.05;  // chips kept clear of an exposure's ends
// An exposure the code lights for this share or more is an on frame: given its exposure, the
// decoder places chip 0 to tens of microseconds, and a boundary in the gap just after an exposure
// is then placed inside it half the time (the default pass's seed 4 at 1 ms: 11 of its 17 missed
// visible frames were such, fully lit, held to the stricter threshold of an unknown state).
constexpr double kCodeOnLitShare = 0.75;
// A fit one spot explains this badly (a glint beside or on it, a neighbour's light) gives no
// centroid: over 10^5 glint frames this takes the centroid error from 1.9x to 1.15x the bound.
constexpr double kMaxFitChi2 = 4.0;
// A glint beside the spot: this many sigma above the fit, at most this many pixels.
constexpr double kOutlierSigma = 5.0;
constexpr int kMaxOutliers = 16;
// The lit position's measurement noise: the 3x3 centroid's bias floor and its largest sigma; a
// region's coarse centroid; while the camera shakes, the image motion the estimate left (up to
// a pixel a frame) is noise to the spot's own smooth motion.
constexpr double kCentroidBiasPx = 0.1;
constexpr double kMaxCentroidSigmaPx = 1.5;
constexpr double kRegionSigmaPx = 1.0;
constexpr double kShakingSigmaPx = 0.3;
// A track has lost its spot after this many frames without a fit (identified: frames its code
// puts inside an on chip); then a detector region may put it back.
constexpr int kLostOnFrames = 6;
constexpr double kLostDistancePx = 2.0;  // and the region is this far off
// Before an ID, the patch follows the lit position where the frame's region lies this near it
// and the spot moves less than this (a glint beside it pulls a centroid, and its velocity, off).
constexpr double kLitRegionAgreePx = 1.0;
constexpr double kFollowSpotPxPerFrame = 0.1;
constexpr double kKnownPositionSigmaPx = 0.25;
constexpr int kKnownPositionFrames = 4;
// A spot anywhere on a pixel, uniformly: its position's standard deviation on that pixel.
constexpr double kUnknownSubPixelSigmaPx = 0.29;
constexpr double kSlowSpotPxPerFrame = 0.05;  // and moves less than this
// A spot this far from its patch's centre at most, where the view's edge holds the patch in.
constexpr int kEdgeOffsetPx = 2;
// A track younger than a code period is decoded from the detector's history once it has sampled
// its spot this many frames (the off level's minimum: its position has settled on the spot).
constexpr int kMinHistoryDecodeSamples = 12;
// and its usual on level stands this many of its sigmas above its off level (it blinks).
constexpr float kMinHistoryDecodeZ = 4.0f;
}  // namespace

BeaconTracker::BeaconTracker(const codebook::ChipDecoder& chips, TrackerConfig config)
    : frames_(chips, config.timing), config_(config) {
  if (!(config.gate_px > 0)) throw std::invalid_argument("gate_px must be positive");
  if (config.max_missed_frames < 1) throw std::invalid_argument("max_missed_frames must be >= 1");
  if (config.max_missed_frames_identified < config.max_missed_frames)
    throw std::invalid_argument("max_missed_frames_identified must be >= max_missed_frames");
  if (config.decode_periods < 1 || config.decode_periods > codebook::FrameDecoder::kMaxPeriods)
    throw std::invalid_argument("decode_periods must be 1.." +
                                std::to_string(codebook::FrameDecoder::kMaxPeriods));
  if (!(config.background_alpha > 0 && config.background_alpha <= 1))
    throw std::invalid_argument("background_alpha must be in (0, 1]");
  frame_ns_ = config.timing.chip_period_ns / config.timing.frames_per_chip;
  if (config.decode_periods * frames_.period_ns() / frame_ns_ > kHistory - 8)
    throw std::invalid_argument("code period longer than the tracker's history");
  tracks_.resize(kMaxTracks);
  scratch_.resize(kHistory);
  window_.resize(kHistory);
  window_sigma_.resize(kHistory);
  levels_.resize(static_cast<std::size_t>(
      std::ceil(config.decode_periods * frames_.period_ns() / frame_ns_) + 4));
  history_.resize(levels_.size());
  history_sigma_.resize(levels_.size());
  sort_scratch_.resize(kHistory);
  pairs_.resize(kMaxPairs);
  region_used_.resize(detect::FrameDifferencer::kMaxRegions);
  // The PSF's shares of a spot on a pixel's centre, in its 3x3 (1D; widened by the spot's place
  // on the pixel), to search with when the level is PSF-weighted: the plain sum's best position
  // is often a pixel off a faint spot (its 3x3 still holds 85 % of the light), where the weights
  // would miss most of it.
  const std::array<double, 3> g = psf_shares(0.0, kUnknownSubPixelSigmaPx);
  double sw = 0, sw2 = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    centre_w_[i] = static_cast<float>(g[i]);
    for (std::size_t j = 0; j < 3; ++j) {
      const double wt = g[i] * g[j];
      sw += wt;
      sw2 += wt * wt;
    }
  }
  centre_scale_ = static_cast<float>(sw / sw2);
  centre_sum_ = static_cast<float>(sw);
}

void BeaconTracker::reset() {
  for (Track& t : tracks_) t.active = false;
  state_count_ = 0;
  observation_count_ = 0;
}

void BeaconTracker::start_track(const detect::Region& r) {
  for (Track& t : tracks_) {
    if (t.active) continue;
    t.active = true;
    t.identified = false;
    t.id = 0;
    t.serial = next_serial_++;
    t.confidence = 0;
    t.chip0_t_ns = 0;
    t.decodes = 0;
    t.x = r.x;
    t.y = r.y;
    t.cx = static_cast<int>(std::lround(r.x));
    t.cy = static_cast<int>(std::lround(r.y));
    t.age = 0;
    t.missed = 0;
    t.samples_since_decode = 0;
    t.off_count = 0;
    t.amplitude = 0;
    t.flips = 0;
    t.last_state = -1;
    t.frames_since_fit = 1000;
    t.code_on_unfit = 0;
    t.lit.clear();
    t.carry_x = t.carry_y = 0;
    t.head = 0;
    t.count = 0;
    t.associated = true;
    ++stats_.births;
    return;
  }
}

// The off level of a track: the lower quartile of its levels over (at most) the last period. The
// code is on 18 of 35 chips, so over a period the lower quartile lies inside the off population
// whatever the on level does (scintillation fades it by tens of percent from frame to frame).
// Over less than a period only the run limit holds (at most 4 chips on, then one off: in n frames
// at least 2 floor(n / 10) off frames, one of which may straddle an edge), so a young track takes
// the lower sixteenth: a beacon that starts in a long lit stretch would otherwise read its on
// level (or a half-lit frame) as off, and its light would enter the background.
namespace {
// The lower and upper quartile of v[0, n) (reordered), or the lower sixteenth (above) when n is
// under a period.
void off_and_upper(float* v, int n, int period_frames, float* off, float* upper) noexcept {
  const int k = n >= period_frames ? n / 4 : n / 16;
  std::nth_element(v, v + k, v + n);
  *off = v[k];
  std::nth_element(v, v + (3 * n) / 4, v + n);
  *upper = v[(3 * n) / 4];
}
}  // namespace

bool BeaconTracker::off_level(const Track& t, int n, float* off, float* upper) noexcept {
  if (n < 12) return false;
  float* v = sort_scratch_.data();
  for (int i = 0; i < n; ++i) v[i] = t.history[(t.head - 1 - i + 2 * kHistory) % kHistory].level;
  off_and_upper(v, n, static_cast<int>(frames_.period_ns() / frame_ns_), off, upper);
  return true;
}

bool BeaconTracker::off_level(const codebook::FrameSample* samples, int n, float* off,
                              float* upper) noexcept {
  if (n < 12) return false;
  float* v = sort_scratch_.data();
  for (int i = 0; i < n; ++i) v[i] = samples[i].level;
  off_and_upper(v, n, static_cast<int>(frames_.period_ns() / frame_ns_), off, upper);
  return true;
}

// On / off by the level's significance above the off level, z = (level - off) / sigma (sigma from
// the noise model): on when well above noise and not a deep fade of the usual on level, off when
// within noise. Frames in between (an exposure straddling a transition, a deep fade) are neither.
bool BeaconTracker::classify(const Track& t, float level, float sigma, CodeState code, bool* on,
                             bool* glint) noexcept {
  const int n = std::min(t.count, static_cast<int>(frames_.period_ns() / frame_ns_));
  float off = 0, upper = 0;
  if (!off_level(t, n, &off, &upper)) return false;
  const float z = (level - off) / sigma;
  const float z_upper = (upper - off) / sigma;
  // The decoded code says the beacon is lit for this whole exposure: a deep scintillation fade
  // that is still clearly above the off level is an on frame (the fraction of the usual level
  // is there to tell a fade from a straddled chip edge, which the code rules out here), and so is
  // a scintillation peak of several times the usual level.
  const float glint_factor = code == CodeState::kOn ? kCodeOnGlintFactor : kGlintFactor;
  // Far brighter than this track's usual on level once that is established: a glint on top.
  if (t.identified && z_upper > 8.0f && z > glint_factor * z_upper) {
    *glint = true;
    return false;
  }
  // Where the code is known, it decides which state a frame can be in: a faded on frame is not
  // an off frame (its light must not enter the background), a bright off frame is a glint.
  if (code == CodeState::kOn) {
    *on = true;
    return z > kCodeOnSigma;
  }
  if (code == CodeState::kOff) {
    *on = false;
    return z < kCodeOffSigma;
  }
  if (z > std::max(4.0f, (t.identified ? 0.2f : 0.4f) * z_upper)) {
    *on = true;
    return true;
  }
  if (z < 2.0f) {
    *on = false;
    return true;
  }
  return false;
}

// What the track's decoded code says of an exposure centred at t_ns: lit (throughout, or for
// kCodeOnLitShare of it), dark throughout, or neither (a chip edge inside it, with a margin for the
// beacon's clock drift since the decode, or no decode yet).
BeaconTracker::CodeState BeaconTracker::code_state(const Track& t, std::int64_t t_ns,
                                                   std::int64_t exposure_ns) const noexcept {
  if (!t.identified || t.decodes == 0) return CodeState::kUnknown;
  const codebook::ChipDecoder& chips = frames_.chips();
  const int n = chips.length_chips();
  const double chip = frames_.timing().chip_period_ns;
  const double margin = kCodeEdgeMargin * chip;
  const double t0 =
      static_cast<double>(t_ns - t.chip0_t_ns) - 0.5 * static_cast<double>(exposure_ns);
  const double t1 = t0 + static_cast<double>(exposure_ns);
  const double c0 = std::floor((t0 - margin) / chip), c1 = std::floor((t1 + margin) / chip);
  if (c1 - c0 > 1) return CodeState::kUnknown;  // an exposure over a chip or more
  const codebook::Word word = chips.codebook().word(t.id);
  auto bit = [&](double c) {
    const long k = static_cast<long>(c) % n;
    return ((word >> ((k + n) % n)) & 1u) != 0;
  };
  const bool a = bit(c0), b = bit(c1);
  if (a == b) return a ? CodeState::kOn : CodeState::kOff;
  // An edge within the margin: lit for most of the exposure is still an on frame (its spot is
  // the beacon's, dimmer), but dark for most of it is no off frame (its light would enter the
  // background).
  const double edge = (c0 + 1) * chip;
  const double lit = std::clamp((a ? edge - t0 : t1 - edge) / std::max(t1 - t0, 1.0), 0.0, 1.0);
  return lit >= kCodeOnLitShare ? CodeState::kOn : CodeState::kUnknown;
}

// Moves the sampling centre, keeping the background patch where it overlaps (the rest is unknown,
// NaN, until the next off frame): a slowly moving spot keeps its background.
void BeaconTracker::recentre(Track& t, int cx, int cy) noexcept {
  const int dx = cx - t.cx, dy = cy - t.cy;
  t.cx = cx;
  t.cy = cy;
  if (std::abs(dx) >= kPatch || std::abs(dy) >= kPatch) {
    t.off_count = 0;
    return;
  }
  std::array<float, kPatch* kPatch> old = t.background;
  for (int py = 0; py < kPatch; ++py) {
    for (int px = 0; px < kPatch; ++px) {
      const int ox = px + dx, oy = py + dy;
      t.background[static_cast<std::size_t>(py * kPatch + px)] =
          ox >= 0 && oy >= 0 && ox < kPatch && oy < kPatch
              ? old[static_cast<std::size_t>(oy * kPatch + ox)]
              : std::numeric_limits<float>::quiet_NaN();
    }
  }
}

double BeaconTracker::jitter_px() const noexcept {
  return shaking_frames_ > 0 ? kShakingSigmaPx : 0.0;
}

namespace {
// Pixels of a fitted patch far above the fitted spot (> kOutlierSigma: a glint) or below it (a
// background pixel holding an old glint) and at least 2 px from its centre (Chebyshev) become
// non-finite, so the next fit skips them. True when 1 to kMaxOutliers pixels went (more is not
// one glint beside one spot).
bool mask_outliers(std::array<float, BeaconTracker::kPatch * BeaconTracker::kPatch>& patch,
                   const detect::SpotFit& f, double background_var, double dn_per_e) noexcept {
  constexpr int n = BeaconTracker::kPatch;
  const double s = std::max(f.sigma_psf_px, 0.1) * std::sqrt(2.0);
  auto g = [s](int u, double c) {
    return 0.5 * (std::erf((u + 0.5 - c) / s) - std::erf((u - 0.5 - c) / s));
  };
  std::array<double, n> gx{}, gy{};
  for (int i = 0; i < n; ++i) {
    gx[static_cast<std::size_t>(i)] = g(i, f.x);
    gy[static_cast<std::size_t>(i)] = g(i, f.y);
  }
  int masked = 0;
  std::array<int, n * n> which{};
  for (int v = 0; v < n; ++v) {
    for (int u = 0; u < n; ++u) {
      const float p = patch[static_cast<std::size_t>(v * n + u)];
      if (!std::isfinite(p)) continue;
      if (std::max(std::abs(u - f.x), std::abs(v - f.y)) < 2.0) continue;
      const double m =
          f.amplitude_dn * gx[static_cast<std::size_t>(u)] * gy[static_cast<std::size_t>(v)];
      const double e = p - m;
      const double var = background_var + dn_per_e * std::max(m, 0.0);
      if (e * e > kOutlierSigma * kOutlierSigma * var) {
        if (masked == kMaxOutliers) return false;
        which[static_cast<std::size_t>(masked++)] = v * n + u;
      }
    }
  }
  for (int k = 0; k < masked; ++k)
    patch[static_cast<std::size_t>(which[static_cast<std::size_t>(k)])] =
        std::numeric_limits<float>::quiet_NaN();
  return masked > 0;
}
}  // namespace

std::array<double, 3> BeaconTracker::psf_shares(double d, double position_sigma_px) const noexcept {
  const double psf = config_.fit.psf_sigma_px;
  const double s =
      std::max(std::sqrt(psf * psf + position_sigma_px * position_sigma_px), 0.1) * std::sqrt(2.0);
  std::array<double, 3> g{};
  for (int k = -1; k <= 1; ++k)
    g[static_cast<std::size_t>(k + 1)] =
        0.5 * (std::erf((k + 0.5 - d) / s) - std::erf((k - 0.5 - d) / s));
  return g;
}

void BeaconTracker::sample(Track& t, const source::FrameView& f) noexcept {
  const source::Window& w = f.window;
  if (f.width < kPatch || f.height < kPatch) return;
  // The patch stays inside the view: a spot within a patch's half of the view's edge (a beacon
  // at the band's end, or shaken towards it) is sampled off the patch's centre. Beyond that the
  // spot is (mostly) outside the view.
  auto in_view = [&](int cx, int cy) {
    return std::pair{std::clamp(cx, w.x + kHalf, w.x + f.width - 1 - kHalf),
                     std::clamp(cy, w.y + kHalf, w.y + f.height - 1 - kHalf)};
  };
  auto recentre_in_view = [&](double x, double y) {
    const auto [cx, cy] =
        in_view(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
    if (cx != t.cx || cy != t.cy) recentre(t, cx, cy);
  };
  {
    const auto [cx, cy] = in_view(t.cx, t.cy);
    if (std::abs(cx - t.cx) > kEdgeOffsetPx || std::abs(cy - t.cy) > kEdgeOffsetPx) return;
    if (cx != t.cx || cy != t.cy) recentre(t, cx, cy);
  }
  // Aperture photometry where the spot is now: the 3x3 sum minus the local background from the
  // ring of 16 pixels around it, at the best of the positions around the prediction of the
  // track's motion filter (below: 1 to 25 of them). The detector's regions lag a moving spot (its
  // running mean spans ~8 frames), so they only seed the prediction. Once the track has a
  // background patch (its off frames) covering the search, the photometry is of the frame minus
  // that background: a far beacon sits on the horizon, and a ring across the sky / ground edge
  // leaves a bias that changes by more than a faint spot's level from one position to the next,
  // so the best of the positions would be the edge, not the spot.
  const std::int64_t t_view_ns = f.row_mid_exposure_ns(std::clamp(t.cy - w.y, 0, f.height - 1));
  double pred_x = t.x, pred_y = t.y;
  if (t.lit.started()) {
    pred_x = t.lit.predict_x(t_view_ns);
    pred_y = t.lit.predict_y(t_view_ns);
  }
  // The aperture's centre: its 3x3 inside the view; the ring is what of it lies inside (16
  // pixels but within 2 px of the view's edge).
  const int px0 = std::clamp(static_cast<int>(std::lround(pred_x)) - w.x, 1, f.width - 2);
  const int py0 = std::clamp(static_cast<int>(std::lround(pred_y)) - w.y, 1, f.height - 2);
  auto inside = [&](int vx, int vy) { return vx >= 0 && vy >= 0 && vx < f.width && vy < f.height; };
  const int patch_x = t.cx - w.x - kHalf, patch_y = t.cy - w.y - kHalf;  // view coordinates
  // The background of view pixel (vx, vy) (inside the patch).
  auto bg_at = [&](int vx, int vy) {
    return t.background[static_cast<std::size_t>((vy - patch_y) * kPatch + (vx - patch_x))];
  };
  // The 5x5 around view pixel (vx, vy) has a known background.
  // (Usually the whole patch is known: then only the bounds are checked.)
  const bool complete =
      std::none_of(t.background.begin(), t.background.end(), [](float b) { return std::isnan(b); });
  // (The patch lies inside the view: pixels of the 5x5 outside the view are not needed.)
  auto covered = [&](int vx, int vy) {
    const int x0 = std::max(vx - 2, 0), y0 = std::max(vy - 2, 0);
    const int x1 = std::min(vx + 2, f.width - 1), y1 = std::min(vy + 2, f.height - 1);
    if (x0 < patch_x || y0 < patch_y || x1 >= patch_x + kPatch || y1 >= patch_y + kPatch)
      return false;
    if (complete) return true;
    for (int yy = y0; yy <= y1; ++yy) {
      for (int xx = x0; xx <= x1; ++xx) {
        if (std::isnan(bg_at(xx, yy))) return false;
      }
    }
    return true;
  };
  const bool temporal = t.off_count > 0 && shaking_frames_ == 0 && covered(px0, py0);
  float level = -1e30f, ring = 0, core = 0;  // the best position's level, ring sum, 3x3 sum
  int ax = px0, ay = py0, ring_n = 16;
  // Where the decoded code says the beacon is lit, the search reaches 2 px: what the image
  // motion estimate left of a shaking camera's motion can put the spot beyond 1 px of its
  // prediction, and a lit beacon is the brightest thing there.
  // An identified spot whose position is known to a fraction of a pixel on a still camera (and
  // confirmed by a fit in the last few frames) is measured where it is: the best of several
  // positions is biased upwards by the noise (by ~1.5 sigma for 9), which costs a faint beacon's
  // off and on levels their separation.
  const CodeState code_view = code_state(t, t_view_ns, f.exposure_ns);
  int reach = 1;
  if (code_view == CodeState::kOn && px0 >= 4 && py0 >= 4 && px0 + 4 < f.width &&
      py0 + 4 < f.height)
    reach = 2;
  if (t.identified && shaking_frames_ == 0 && t.lit.started() &&
      t.frames_since_fit <= kKnownPositionFrames &&
      t.lit.position_sigma() < kKnownPositionSigmaPx &&
      std::hypot(t.lit.vx(), t.lit.vy()) * 1e-9 * frame_ns_ < kSlowSpotPxPerFrame)
    reach = 0;
  // (Identified tracks only: a young track's levels feed its first decodes, and weighted they
  // cost more IDs than they bring, measured over seeds 1-8 of every scenario: docs/detection.md.)
  const bool weighted = config_.psf_weighted_level && t.identified;
  const std::array<float, 3> centre_w = weighted ? centre_w_ : std::array<float, 3>{1, 1, 1};
  const float centre_scale = weighted ? centre_scale_ : 1.0f;
  const float centre_sum = weighted ? centre_sum_ : 9.0f;
  for (int oy = -reach; oy <= reach; ++oy) {
    for (int ox = -reach; ox <= reach; ++ox) {
      const int cx = px0 + ox, cy = py0 + oy;
      if (cx < 1 || cy < 1 || cx > f.width - 2 || cy > f.height - 2) continue;
      if (temporal && !covered(cx, cy)) continue;
      float in_sum = 0, ring_sum = 0, weighted_in = 0;
      int n = 0;
      const bool whole = cx >= 2 && cy >= 2 && cx + 2 < f.width && cy + 2 < f.height;
      for (int dy = -2; dy <= 2; ++dy) {
        if (!whole && (cy + dy < 0 || cy + dy >= f.height)) continue;
        const std::uint16_t* row = f.row(cy + dy);
        for (int dx = -2; dx <= 2; ++dx) {
          if (!whole && (cx + dx < 0 || cx + dx >= f.width)) continue;
          const float v =
              static_cast<float>(row[cx + dx]) - (temporal ? bg_at(cx + dx, cy + dy) : 0.0f);
          if (std::abs(dx) <= 1 && std::abs(dy) <= 1) {
            in_sum += v;
            weighted_in += centre_w[static_cast<std::size_t>(dx + 1)] *
                           centre_w[static_cast<std::size_t>(dy + 1)] * v;
          } else {
            ring_sum += v;
            ++n;
          }
        }
      }
      const float l =
          weighted ? centre_scale * (weighted_in - (centre_sum / static_cast<float>(n)) * ring_sum)
                   : in_sum - (9.0f / static_cast<float>(n)) * ring_sum;
      if (l > level) {
        level = l;
        core = in_sum;
        ring = ring_sum;
        ring_n = n;
        ax = cx;
        ay = cy;
      }
    }
  }
  const detect::NoiseModel& nm = config_.noise;
  const double bg_alpha = t.off_count == 1 ? 1.0 : config_.background_alpha;
  const double bg_noise = temporal ? 1.0 + bg_alpha / (2.0 - bg_alpha) : 1.0;
  // A glint in the ring (a few pixels far above the rest for one frame) would take the level
  // down by its light / n, and a lit frame would read as dark: ring pixels more than 5 sigma
  // above the ring's median leave it. (A spot centred in the aperture puts under 1 % of its
  // light in a ring pixel.) And below it: a glint taken into the background (an off frame
  // filling pixels a re-centred patch had just uncovered) reads as a ring pixel far below the
  // rest in every frame after, raising the level so that no frame is dark again and the
  // background never mends (glints seed 8: a beacon of SNR 28 lost for 0.7 s).
  if (t.identified && level > -1e29f) {
    std::array<float, 16> values{}, raw{};
    int m = 0;
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        if ((std::abs(dx) != 2 && std::abs(dy) != 2) || !inside(ax + dx, ay + dy)) continue;
        const float v = static_cast<float>(f.row(ay + dy)[ax + dx]);
        raw[static_cast<std::size_t>(m)] = v;
        values[static_cast<std::size_t>(m++)] = v - (temporal ? bg_at(ax + dx, ay + dy) : 0.0f);
      }
    }
    std::array<float, 16> sorted = values;
    std::nth_element(sorted.begin(), sorted.begin() + m / 2, sorted.begin() + m);
    std::nth_element(raw.begin(), raw.begin() + m / 2, raw.begin() + m);
    const double raw_median =
        std::max(0.0, raw[static_cast<std::size_t>(m / 2)] - nm.black_level_dn);
    const float median = sorted[static_cast<std::size_t>(m / 2)];
    const float clip = 5.0f * static_cast<float>(std::sqrt(
                                  bg_noise * (nm.dn_per_e * raw_median +
                                              nm.read_noise_dn * nm.read_noise_dn + 1.0 / 12.0)));
    float kept = 0;
    int n = 0;
    for (int i = 0; i < m; ++i) {
      const float v = values[static_cast<std::size_t>(i)];
      if (std::abs(v - median) > clip) continue;
      kept += v;
      ++n;
    }
    if (n < m && n >= m / 2) {
      ring = kept;
      ring_n = n;
      level = core - (9.0f / static_cast<float>(n)) * ring;
      ++stats_.ring_clipped;
    }
  }
  // Its noise: 9 pixels plus (9/n)^2 x n ring pixels of the local background's variance (the
  // background patch's own noise on top when subtracted: an exponential mean of the off frames).
  float raw_ring = ring;
  int raw_n = ring_n;
  if (temporal) {
    raw_ring = 0;
    raw_n = 0;
    for (int dy = -2; dy <= 2; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        if ((std::abs(dx) == 2 || std::abs(dy) == 2) && inside(ax + dx, ay + dy)) {
          raw_ring += bg_at(ax + dx, ay + dy);
          ++raw_n;
        }
      }
    }
  }
  const double ring_bg = std::max(0.0, raw_ring / static_cast<double>(raw_n) - nm.black_level_dn);
  // The level as the PSF weighs it: the 3x3's pixels above the ring's background, each weighted
  // by the PSF's share of the spot in it (the spot where the prediction puts it, within the
  // aperture's centre pixel), scaled to the same expectation as the aperture's sum. A faint
  // beacon is background-limited, and the corner pixels carry ~2 % of its light each but a full
  // pixel's noise: weighted, its level's SNR is 1.7-1.8x the plain sum's (docs/detection.md
  // "PSF-weighted levels"). The noise of sum w_i (v_i - b), b the ring's mean of n pixels, is
  // sum w^2 + (sum w)^2 / n pixels' variance; with w = 1 the aperture's 9 + 81 / n.
  double noise_pixels = 9.0 + 81.0 / ring_n;
  if (weighted && level > -1e29f) {
    // Where in the centre pixel the spot is, and how well that is known: the lit position's
    // prediction when it is known to a third of a pixel and falls on that pixel, else the
    // pixel's centre, a spot anywhere on it (0.29 px). The weights are the PSF widened by that
    // uncertainty: weights half a pixel off the spot's side of the pixel keep 0.85-1.2x the
    // plain sum's SNR, a pixel off 0.46x; centred and widened, 1.15-1.77x (a spot in the
    // pixel's corner ... centre).
    double dx0 = 0, dy0 = 0, pos_sigma = kUnknownSubPixelSigmaPx;
    if (t.lit.started() && t.lit.position_sigma() < 0.35) {
      const double ex = pred_x - w.x - ax, ey = pred_y - w.y - ay;
      if (std::abs(ex) <= 0.5 && std::abs(ey) <= 0.5) {
        dx0 = ex;
        dy0 = ey;
        pos_sigma = t.lit.position_sigma();
      }
    }
    const std::array<double, 3> gx = psf_shares(dx0, pos_sigma), gy = psf_shares(dy0, pos_sigma);
    const double b = ring / static_cast<float>(ring_n);
    double sum_w = 0, sum_w2 = 0, sum_wv = 0;
    for (int dy = -1; dy <= 1; ++dy) {
      const std::uint16_t* row = f.row(ay + dy);
      for (int dx = -1; dx <= 1; ++dx) {
        const double wt =
            gx[static_cast<std::size_t>(dx + 1)] * gy[static_cast<std::size_t>(dy + 1)];
        const double v = static_cast<double>(row[ax + dx]) -
                         (temporal ? static_cast<double>(bg_at(ax + dx, ay + dy)) : 0.0);
        sum_w += wt;
        sum_w2 += wt * wt;
        sum_wv += wt * (v - b);
      }
    }
    const double scale = sum_w / sum_w2;
    level = static_cast<float>(scale * sum_wv);
    noise_pixels = scale * scale * (sum_w2 + sum_w * sum_w / ring_n);
  }
  const float sigma = static_cast<float>(
      std::sqrt(noise_pixels * bg_noise *
                (nm.dn_per_e * ring_bg + nm.read_noise_dn * nm.read_noise_dn + 1.0 / 12.0)));
  const std::int64_t t_ns = f.row_mid_exposure_ns(ay);
  if (t.count > 0 && t_ns <= t.history[(t.head - 1 + kHistory) % kHistory].t_ns) return;
  bool on = false;
  const CodeState code = code_state(t, t_ns, f.exposure_ns);
  if (code == CodeState::kOn) ++t.code_on_unfit;
  bool glint = false;
  const bool classified = classify(t, level, sigma, code, &on, &glint);
  t.history[t.head] = {t_ns, level};
  t.sigma[static_cast<std::size_t>(t.head)] = sigma;
  t.head = (t.head + 1) % kHistory;
  t.count = std::min(t.count + 1, kHistory);
  ++t.samples_since_decode;
  if (t.identified) {
    if (!classified) {
      ++stats_.unclassified;
    } else if (on) {
      ++stats_.on_samples;
    }
  }
  // A glint on the aperture in a frame the code puts inside an on chip (far brighter than the
  // usual on level): no lit position from it, but the fit below may tell the spot from the glint.
  const bool glinted = !classified && glint && code == CodeState::kOn;
  if (!classified && !glinted) return;
  if (glinted) {
    on = true;
  } else {
    if (on && (code == CodeState::kOn || (!t.identified && t.last_state == 0))) t.self_seen = true;
    if (t.last_state >= 0 && t.last_state != static_cast<int>(on)) ++t.flips;
    t.last_state = static_cast<int>(on);
  }
  // The motion estimate before this frame's centroid: a spot fit, when there is one, replaces
  // the centroid as this frame's measurement.
  SpotMotion prior = t.lit;
  const float ring_mean = ring / static_cast<float>(ring_n);
  if (on && !glinted) {
    // The lit position: the background-subtracted intensity centroid of the 3x3 aperture, with
    // its noise (6 of the 9 pixels lie a pixel off each axis; plus a floor for the 3x3
    // centroid's pull towards the pixel centre).
    double sw = 0, sx = 0, sy = 0;
    for (int dy = -1; dy <= 1; ++dy) {
      const std::uint16_t* row = f.row(ay + dy);
      for (int dx = -1; dx <= 1; ++dx) {
        const float b = temporal ? bg_at(ax + dx, ay + dy) : 0.0f;
        const double v = std::max(0.0f, static_cast<float>(row[ax + dx]) - b - ring_mean);
        sw += v;
        sx += v * dx;
        sy += v * dy;
      }
    }
    const double lx = ax + w.x + (sw > 0 ? sx / sw : 0.0);
    const double ly = ay + w.y + (sw > 0 ? sy / sw : 0.0);
    const double pixel_var = nm.dn_per_e * (ring_bg + std::max(0.0, sw / 9.0)) +
                             nm.read_noise_dn * nm.read_noise_dn + 1.0 / 12.0;
    const double centroid_sigma =
        sw > 0
            ? std::min(kMaxCentroidSigmaPx,
                       std::sqrt(6.0 * pixel_var / (sw * sw) + kCentroidBiasPx * kCentroidBiasPx))
            : kMaxCentroidSigmaPx;
    // How far the spot was from where this track expected it: beacon-like tracks' misses are
    // the image motion the detector could not see (common_motion).
    if (t.lit.started() && t.flips >= config_.min_flips && innovation_count_ < kMaxTracks) {
      innovation_beacon_[static_cast<std::size_t>(innovation_count_)] =
          t.identified && (t.frames_since_fit <= kKnownPositionFrames ||
                           (shaking_frames_ > 0 && t.code_on_unfit <= 2));
      innovation_x_[static_cast<std::size_t>(innovation_count_)] = static_cast<float>(lx - pred_x);
      innovation_y_[static_cast<std::size_t>(innovation_count_++)] =
          static_cast<float>(ly - pred_y);
    }
    // An identified track's lit position takes the centroid only inside its innovation gate (as
    // the fit below): a light beside a blocked beacon, in the aperture's search, must not pull
    // the track onto itself.
    const bool centroid_gated =
        t.identified && shaking_frames_ == 0 && t.lit.started() &&
        std::hypot(lx - pred_x, ly - pred_y) >
            std::max(kFitGateMinPx,
                     kFitGateSigmas * std::hypot(t.lit.predict_sigma(t_ns), centroid_sigma));
    if (centroid_gated) {
      ++stats_.fits_gated;
    } else {
      t.lit.update(lx, ly, centroid_sigma, t_ns, jitter_px());
      t.lit_this_frame = true;
    }
  }
  if (!on) {
    const int vx = t.cx - w.x, vy = t.cy - w.y;
    // A moving spot moves over its background: then only the latest off frame is current.
    const double speed_px = std::hypot(t.lit.vx(), t.lit.vy()) * 1e-9 * frame_ns_;
    const float a = t.off_count == 0 || speed_px > kSlowSpotPxPerFrame
                        ? 1.0f
                        : static_cast<float>(config_.background_alpha);
    const detect::NoiseModel& bn = config_.noise;
    for (int py = 0; py < kPatch; ++py) {
      const std::uint16_t* row = f.row(vy - kHalf + py) + (vx - kHalf);
      for (int px = 0; px < kPatch; ++px) {
        float& b = t.background[static_cast<std::size_t>(py * kPatch + px)];
        const float v = static_cast<float>(row[px]);
        if (std::isnan(b) || t.off_count == 0) {
          b = v;
          continue;
        }
        // A glint (or a neighbour's light) in an off frame must not enter the background; one
        // that did (filling a pixel the patch had just uncovered) is far above an off frame's
        // value, which replaces it outright once the track is identified and its off frames
        // are the code's. (Before the ID, over seeds 1-8, that put off two IDs past 0.5 s.)
        const float var = static_cast<float>(
            bn.dn_per_e * std::max(0.0, static_cast<double>(b) - bn.black_level_dn) +
            bn.read_noise_dn * bn.read_noise_dn + 1.0);
        const bool outlier = (v - b) * (v - b) > 36.0f * var;
        if (t.off_count > 2 && v > b && outlier) continue;
        b += (t.identified && v < b && outlier ? 1.0f : a) * (v - b);
      }
    }
    ++t.off_count;
    return;
  }
  // Keep the patch on the spot (the fit only follows what lies inside it). Before the ID the lit
  // position is a 3x3 centroid's, which a glint beside the spot pulls: the patch follows it only
  // where this frame's detector region agrees. (A young track's patch otherwise moves only with
  // the regions, in steps of their 2x2 blocks: default draw 3's farthest beacon, drifting
  // 3.4 px/s on the horizon's edge, left its aperture's background cover 1.5 px later, its raw
  // centroids slid along the edge and it was not identified in the run's 1 s.)
  const bool follow =
      t.identified ||
      (t.associated && std::hypot(t.x - t.lit.x(), t.y - t.lit.y()) < kLitRegionAgreePx &&
       std::hypot(t.lit.vx(), t.lit.vy()) * 1e-9 * frame_ns_ < kFollowSpotPxPerFrame);
  if (follow && (std::abs(t.lit.x() - t.cx) > 1.5 || std::abs(t.lit.y() - t.cy) > 1.5))
    recentre_in_view(t.lit.x(), t.lit.y());
  if (!t.identified) return;
  const int vx = t.cx - w.x, vy = t.cy - w.y;
  if (t.off_count == 0) {
    ++stats_.no_background;
    return;
  }
  std::array<float, kPatch * kPatch> patch;
  const std::uint16_t saturated = static_cast<std::uint16_t>((1u << f.bit_depth) - 1u);
  double bg_sum = 0;
  int bg_n = 0;
  for (const float b : t.background) {
    if (std::isnan(b)) continue;
    bg_sum += b;
    ++bg_n;
  }
  // Pixels the patch moved onto since the last off frame have no background yet (a spot moving
  // a few pixels through a dark run, the patch re-centred on it): they take the mean of the known
  // ones (at least a patch row's worth; the ground around a beacon is smooth at this scale), or
  // the spot under them could not be fitted at all until the next off frame.
  if (bg_n < kPatch) {
    ++stats_.no_background;
    return;
  }
  const float bg_fill = static_cast<float>(bg_sum / bg_n);
  for (int py = 0; py < kPatch; ++py) {
    const std::uint16_t* row = f.row(vy - kHalf + py) + (vx - kHalf);
    for (int px = 0; px < kPatch; ++px) {
      const std::size_t i = static_cast<std::size_t>(py * kPatch + px);
      const float b = std::isnan(t.background[i]) ? bg_fill : t.background[i];
      // Saturated pixels carry no position information: the fit skips them.
      patch[i] = row[px] >= saturated ? std::numeric_limits<float>::quiet_NaN()
                                      : static_cast<float>(row[px]) - b;
    }
  }
  const double bg = std::max(0.0, bg_sum / bg_n - nm.black_level_dn);
  const double a = t.off_count == 1 ? 1.0 : config_.background_alpha;
  const double var =
      (nm.dn_per_e * bg + nm.read_noise_dn * nm.read_noise_dn + 1.0 / 12.0) * (1.0 + a / (2.0 - a));
  detect::SpotFitConfig fit = config_.fit;
  fit.dn_per_e = nm.dn_per_e;
  auto r = detect::fit_spot(patch, kPatch, t.lit.x() - (t.cx - kHalf), t.lit.y() - (t.cy - kHalf),
                            var, fit);
  // Where the track expects the spot, in patch coordinates.
  const double sx = pred_x - (t.cx - kHalf), sy = pred_y - (t.cy - kHalf);
  // One spot explains the patch badly: a glint (or a neighbour's light) beside the beacon shows
  // as a few pixels far above the fitted spot, away from its core. Without them, fit again.
  const bool bad_fit = r && r->chi2_per_dof >= kMaxFitChi2;
  std::array<float, kPatch * kPatch> unmasked;
  if (bad_fit) unmasked = patch;
  if (bad_fit && mask_outliers(patch, *r, var, nm.dn_per_e)) {
    // The pixels left out must not be where the spot was expected: then the fit had found a
    // brighter light beside the beacon (a glint), and the beacon was what it left out.
    bool spot_masked = false;
    for (int i = 0; i < kPatch * kPatch; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (std::isnan(patch[k]) && std::isfinite(unmasked[k]) && std::abs(i % kPatch - sx) < 1.5 &&
          std::abs(i / kPatch - sy) < 1.5)
        spot_masked = true;
    }
    if (!spot_masked) r = detect::fit_spot(patch, kPatch, r->x, r->y, var, fit);
  }
  // Still explained badly in a frame the code puts in an on chip: a light too close to the spot
  // to leave out (a glint on the aperture's edge spreads into the core). The spot where the
  // track predicted it and the brightest pixel at least 1.5 px from there, fitted together.
  if (bad_fit && r && r->chi2_per_dof >= kMaxFitChi2 && code == CodeState::kOn) {
    int best = -1;
    for (int i = 0; i < kPatch * kPatch; ++i) {
      const float v = unmasked[static_cast<std::size_t>(i)];
      if (!std::isfinite(v) || std::hypot(i % kPatch - sx, i / kPatch - sy) < 1.5) continue;
      if (best < 0 || v > unmasked[static_cast<std::size_t>(best)]) best = i;
    }
    if (best >= 0) {
      const auto pair =
          detect::fit_spot_pair(unmasked, kPatch, sx, sy, best % kPatch, best / kPatch, var, fit);
      if (pair && std::hypot(pair->spot.x - sx, pair->spot.y - sy) < 1.0) {
        r = pair->spot;
        ++stats_.pair_fits;
      }
    }
  }
  // A fit to noise (the beacon has gone: occluded, or the view jumped) must not be reported.
  const bool significant =
      r && r->sigma_x_px < 1.0 && r->sigma_y_px < 1.0 &&
      r->amplitude_dn >
          (code == CodeState::kOn ? kCodeOnFitSnr : config_.min_fit_snr) * r->sigma_amplitude_dn &&
      r->chi2_per_dof < kMaxFitChi2 &&
      r->amplitude_dn >
          (code == CodeState::kOn ? kCodeOnAmplitudeRatio : config_.min_amplitude_ratio) *
              t.amplitude;
  const double x = r ? t.cx - kHalf + r->x : 0, y = r ? t.cy - kHalf + r->y : 0;
  // And where the track expects its spot, within what the prediction and the fit allow (an
  // innovation gate): an identified track moved off its beacon (glints, 3 x 10^5 frames: the
  // image motion estimate read a 3 px shift twice on a slow scene, and moved every track 6 px)
  // must not report the next light in its patch as the beacon. (Not while the camera shakes:
  // what the image motion estimate leaves of the shake is not Gaussian, and gated there the
  // vibration scenario lost 0.015 of its frames.)
  bool gated = false;
  if (significant && prior.started() && shaking_frames_ == 0) {
    const double s = std::hypot(prior.predict_sigma(t_ns), std::max(r->sigma_x_px, r->sigma_y_px));
    gated = std::hypot(x - prior.predict_x(t_ns), y - prior.predict_y(t_ns)) >
            std::max(kFitGateMinPx, kFitGateSigmas * s);
    if (gated) ++stats_.fits_gated;
  }
  if (!significant || gated || std::abs(x - t.cx) > kHalf - 0.5 ||
      std::abs(y - t.cy) > kHalf - 0.5) {
    ++stats_.fits_rejected;
    return;
  }
  t.amplitude =
      t.amplitude == 0 ? r->amplitude_dn : t.amplitude + 0.1 * (r->amplitude_dn - t.amplitude);
  t.x = x;
  t.y = y;
  t.frames_since_fit = 0;
  t.code_on_unfit = 0;
  t.self_seen = true;
  prior.update(x, y, std::max(r->sigma_x_px, r->sigma_y_px), t_ns, jitter_px());
  t.lit = prior;
  if (observation_count_ < observations_.size()) {
    Observation& o = observations_[observation_count_++];
    o.id = t.id;
    o.x = x;
    o.y = y;
    o.sigma_px = std::max(r->sigma_x_px, r->sigma_y_px);
    o.t_ns =
        f.row_mid_exposure_ns(std::clamp(static_cast<int>(std::lround(y)) - w.y, 0, f.height - 1));
    o.track_age_frames = t.age;
    o.confidence = t.confidence;
    o.track = t.serial;
  }
  // Follow a moving spot: re-centre when the fit has moved a pixel from the centre.
  if (std::abs(x - t.cx) > 1.0 || std::abs(y - t.cy) > 1.0) recentre_in_view(x, y);
}

// All beacons move together when the camera turns: the median of this frame's innovations (lit,
// beacon-like tracks: where the spot was found minus where the track predicted it) is image
// motion that the detector's estimate missed (a scene without features along an axis), and the
// tracks that were not lit this frame move by it too, so an off beacon is still under its
// aperture when it comes back on. Needs two innovations within a pixel of their median.
void BeaconTracker::common_motion() noexcept {
  // Two estimates: from every beacon-like track, and from the identified beacons alone. The
  // beacons' tracks follow the beacons' (a field of glints has many beacon-like tracks, and two
  // of them agreeing by chance must not move a beacon's track); the others follow all.
  struct Estimate {
    bool valid = false;
    float x = 0, y = 0;
  };
  auto estimate = [this](bool beacons_only) {
    std::array<float, kMaxTracks> ix{}, iy{};
    int n = 0;
    for (int i = 0; i < innovation_count_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (beacons_only && !innovation_beacon_[k]) continue;
      ix[static_cast<std::size_t>(n)] = innovation_x_[k];
      iy[static_cast<std::size_t>(n++)] = innovation_y_[k];
    }
    Estimate e;
    if (n < 1) return e;
    auto median = [n](std::array<float, kMaxTracks> v) {
      std::nth_element(v.begin(), v.begin() + n / 2, v.begin() + n);
      return v[static_cast<std::size_t>(n / 2)];
    };
    e.x = median(ix);
    e.y = median(iy);
    int agree = 0;
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (std::abs(ix[k] - e.x) < 1.0f && std::abs(iy[k] - e.y) < 1.0f) ++agree;
    }
    // One lit track alone moves the others only while the camera shakes (a turn of the camera
    // moves every beacon alike; driving moves a near beacon faster than a far one) and when it
    // is an identified beacon fitted in the last few frames (not a glint): on a camera shaking
    // across an axis without features, the only beacon lit while the others sit through a dark
    // run is all there is to follow (vibration, 10^5 frames, two beacons in view: a track was
    // left 3 px behind its spot for 7 frames).
    const bool one_beacon = n == 1 && beacons_only && shaking_frames_ > 0;
    e.valid = (agree >= 2 || one_beacon) && (std::abs(e.x) >= 0.25f || std::abs(e.y) >= 0.25f);
    return e;
  };
  if (innovation_count_ < 1) return;
  const Estimate all = estimate(false), beacons = estimate(true);
  for (Track& t : tracks_) {
    if (!t.active || t.lit_this_frame || !t.lit.started()) continue;
    const Estimate& e = t.identified ? beacons : all;
    if (!e.valid) continue;
    t.lit.move(e.x, e.y);
    t.x += e.x;
    t.y += e.y;
  }
}

// A track's own samples look like a beacon's: their usual on level (upper quartile) is clearly
// above their off level, kMinHistoryDecodeZ of their median sigma, as an on frame is classified.
// A glint's or noise's track (one bright frame, or none) does not, and is not decoded from the
// history: that would be every young track's window, every other frame, and each window decoded
// is a chance of a false ID.
bool BeaconTracker::blinks(const codebook::FrameSample* samples, const float* sigma,
                           int n) noexcept {
  float off = 0, upper = 0;
  if (!off_level(samples, n, &off, &upper)) return false;
  float* v = sort_scratch_.data();
  std::copy(sigma, sigma + n, v);
  std::nth_element(v, v + n / 2, v + n);
  return upper - off > kMinHistoryDecodeZ * v[n / 2];
}

// Soft-limit levels through tanh((level - off) / scale) against the off level and usual on level
// (upper quartile) of the reference samples, scale half the usual on level but at least 3 sigma:
// an on chip at the usual level and one twice as bright (scintillation, a spot sliding across
// pixels) both read as on, so the decoder's mid-range threshold is not pulled up by the brightest
// frames; noise stays small and linear.
bool BeaconTracker::soft_limit(const codebook::FrameSample* samples, const float* sigma, int n,
                               const codebook::FrameSample* ref, int n_ref,
                               codebook::FrameSample* out) noexcept {
  float off = 0, upper = 0;
  if (!off_level(ref, n_ref, &off, &upper)) return false;
  for (int i = 0; i < n; ++i) {
    const float scale = std::max(3.0f * sigma[i], 0.5f * (upper - off));
    out[i] = {samples[i].t_ns, std::tanh((samples[i].level - off) / scale)};
  }
  return true;
}

std::optional<codebook::WindowMatch> BeaconTracker::decode_soft(const codebook::FrameSample* soft,
                                                                int n, int periods,
                                                                std::int64_t exposure_ns) noexcept {
  ++stats_.decodes;
  auto m = frames_.decode(std::span<const codebook::FrameSample>(soft, n), periods, exposure_ns);
  if (!m || m->chip.confidence < config_.min_confidence ||
      m->chip.distance > config_.max_chip_errors)
    return std::nullopt;
  return m;
}

void BeaconTracker::try_decode(Track& t, const source::FrameView& f,
                               const detect::BlockHistory* history) noexcept {
  const double period = frames_.period_ns();
  if (t.count < 2) return;
  const int period_frames = static_cast<int>(period / frame_ns_);
  if (t.identified && t.samples_since_decode < period_frames) return;
  // Before an ID, every other frame: acquisition is a frame later at worst, the cost halves.
  if (!t.identified && (t.age & 1)) return;
  // The track's own samples, oldest first (as many as decode_periods periods need).
  const int live = std::min(t.count, static_cast<int>(levels_.size()) + 4);
  codebook::FrameSample* own = window_.data();
  for (int i = 0; i < live; ++i) {
    const int k = (t.head - live + i + 2 * kHistory) % kHistory;
    own[i] = t.history[static_cast<std::size_t>(k)];
    window_sigma_[static_cast<std::size_t>(i)] = t.sigma[static_cast<std::size_t>(k)];
  }
  // Before an ID, once the track has sampled its spot for a while (its position settled), the
  // spot's levels in the detector's frames before the track's first sample go in front of them:
  // the first period is complete when the beacon has been in view for one, not the track alive.
  // Each part is soft-limited against its own off and on levels (the history's block photometry,
  // a 4x4 core, sits at another offset and scale than the track's aperture). The history's
  // levels are less precise, so the track's own samples are used wherever they reach: the
  // history is read only for windows they do not fill.
  int early = 0, early_count = 0;
  bool loaded = false;
  auto load_history = [&] {
    if (loaded) return;
    loaded = true;
    if (t.identified || history == nullptr || live < kMinHistoryDecodeSamples ||
        !blinks(own, window_sigma_.data(), live))
      return;
    // Where the spot is now and how it moves (its lit position's filter, once it has one).
    detect::BlockHistory::SpotPath path{t.x, t.y, 0, 0, f.timestamp_ns};
    if (t.lit.started()) {
      path.x = t.lit.predict_x(f.timestamp_ns);
      path.y = t.lit.predict_y(f.timestamp_ns);
      path.vx_px_s = t.lit.vx();
      path.vy_px_s = t.lit.vy();
    }
    early_count = history->levels(path, f.timestamp_ns + 1, levels_);
    for (int i = 0; i < early_count; ++i) {
      const detect::HistoryLevel& h = levels_[static_cast<std::size_t>(i)];
      history_[static_cast<std::size_t>(i)] = {h.t_ns, h.level};
      history_sigma_[static_cast<std::size_t>(i)] = h.sigma;
      if (h.t_ns < own[0].t_ns) early = i + 1;
    }
  };
  // The series: the history's early part, then the track's own; times oldest first.
  auto at = [&](int i) {
    return i < early ? history_[static_cast<std::size_t>(i)].t_ns : own[i - early].t_ns;
  };
  // How many of the newest samples span `periods` code periods (or as many as there are).
  auto newest = [&](int periods) {
    const int total = early + live;
    const double span = period * periods;
    const std::int64_t last = at(total - 1);
    int n = 0;
    while (n < total && static_cast<double>(last - at(total - 1 - n)) < span - 0.5 * frame_ns_) ++n;
    return n;
  };
  // The newest n samples, soft-limited part by part into scratch_.
  auto attempt = [&](int n, int periods) -> std::optional<codebook::WindowMatch> {
    const int start = early + live - n;
    const int w = std::max(early - start, 0);  // samples from the history
    // The early part against all of the history's levels (a period or more of them).
    if (w > 0 && !soft_limit(history_.data() + start, history_sigma_.data() + start, w,
                             history_.data(), early_count, scratch_.data()))
      return std::nullopt;
    const int from = std::max(start, early) - early;  // the track's own part: own[from, live)
    if (!soft_limit(own + from, window_sigma_.data() + from, live - from, own + from, live - from,
                    scratch_.data() + w))
      return std::nullopt;
    if (w > 0) ++stats_.history_decodes;
    return decode_soft(scratch_.data(), n, periods, f.exposure_ns);
  };
  const double own_span = static_cast<double>(own[live - 1].t_ns - own[0].t_ns);
  if (own_span < period - 2.5 * frame_ns_) load_history();
  const int n1 = newest(1);
  if (static_cast<double>(at(early + live - 1) - at(early + live - n1)) < period - 2.5 * frame_ns_)
    return;
  t.samples_since_decode = 0;
  // The last period first: a new track's first samples (before its position and background
  // settled) leave it within a period. Before an ID, when that fails, the last decode_periods
  // periods folded onto one: a chip faded in one period is averaged with the others. (Two words
  // per attempt at most: twice the per-window false-decode figure.)
  auto m = attempt(n1, 1);
  if (!m && !t.identified && config_.decode_periods > 1) {
    if (own_span < config_.decode_periods * period - 0.5 * frame_ns_) load_history();
    const int n = newest(config_.decode_periods);
    if (n > n1 + period_frames / 2) m = attempt(n, config_.decode_periods);
  }
  if (m) accept(t, *m);
}

void BeaconTracker::accept(Track& t, const codebook::WindowMatch& m) noexcept {
  ++stats_.accepted;
  if (t.identified && m.chip.id != t.id) {
    t.active = false;
    ++stats_.dropped_id_change;
    return;
  }
  if (!t.identified) {
    // One track per beacon: a second track holding the same ID nearby is a split region.
    for (const Track& o : tracks_) {
      if (&o == &t || !o.active || !o.identified || o.id != m.chip.id) continue;
      if (std::hypot(o.x - t.x, o.y - t.y) < 3 * config_.gate_px) {
        t.active = false;
        ++stats_.dropped_duplicate;
        return;
      }
    }
  }
  // The lit position's motion carries over from the centroids before the ID: a spot the vehicle's
  // motion sweeps across the image (rolling shutter while driving: 100 px/s at the image's edge)
  // goes dark for up to 8 frames right after its ID, and a velocity restarted from its prior
  // (20 px/s) left it 3 px behind, out of the aperture's reach, for good. (The restart was meant
  // for a faint beacon on the horizon's edge whose centroids pulled it to -30 px/s; measured over
  // seeds 1-8 of every scenario, keeping it loses nothing there: docs/detection.md "Moving spots".)
  t.identified = true;
  t.id = m.chip.id;
  t.confidence = m.chip.confidence;
  t.chip0_t_ns = m.chip0_t_ns;
  ++t.decodes;
}

std::span<const Observation> BeaconTracker::update(const source::FrameView& f,
                                                   std::span<const detect::Region> regions,
                                                   const detect::ImageShift& shift,
                                                   const detect::BlockHistory* history) noexcept {
  stats_ = {};
  observation_count_ = 0;
  if (std::abs(shift.dx_px) + std::abs(shift.dy_px) > kShakingPx) {
    shaking_frames_ = kShakingHoldFrames;
  } else if (shaking_frames_ > 0) {
    --shaking_frames_;
  }
  if (!shift.zero()) {
    for (Track& t : tracks_) {
      if (!t.active) continue;
      const double dx = shift.dx_at(t.x, t.y), dy = shift.dy_at(t.x, t.y);
      t.x += dx;
      t.y += dy;
      t.lit.move(dx, dy);
      // The patch (and its background) moves with the scene in whole pixels.
      t.carry_x += dx;
      t.carry_y += dy;
      const int mx = static_cast<int>(std::lround(t.carry_x));
      const int my = static_cast<int>(std::lround(t.carry_y));
      t.cx += mx;
      t.cy += my;
      t.carry_x -= mx;
      t.carry_y -= my;
    }
  }
  const std::size_t nr = std::min(regions.size(), region_used_.size());
  // Gated pairs, nearest first.
  std::size_t np = 0;
  const double gate2 = config_.gate_px * config_.gate_px;
  for (int ti = 0; ti < kMaxTracks; ++ti) {
    Track& t = tracks_[static_cast<std::size_t>(ti)];
    t.associated = false;
    if (!t.active) continue;
    // A young track that has seen its spot lit in the last few frames knows where the spot is
    // better than its last region does: of the regions in its gate it takes the nearest to that
    // lit prediction. (Glints draw 5: a glint's region merged with the beacon's for a frame and
    // took a track 5 px off its spot; from the next frame the glint's region was nearer the track
    // than the beacon's own, which lay inside the track's gate and so started no track either,
    // and the ID waited 38 frames, until 0.513 s.)
    const bool fresh =
        !t.identified && t.lit.started() &&
        static_cast<double>(f.timestamp_ns - t.lit.t_ns()) <= kLostOnFrames * frame_ns_;
    const double near_x = fresh ? t.lit.predict_x(f.timestamp_ns) : t.x;
    const double near_y = fresh ? t.lit.predict_y(f.timestamp_ns) : t.y;
    for (std::size_t ri = 0; ri < nr && np < kMaxPairs; ++ri) {
      const double dx = regions[ri].x - t.x, dy = regions[ri].y - t.y;
      if (dx * dx + dy * dy > gate2) continue;
      const double nx = regions[ri].x - near_x, ny = regions[ri].y - near_y;
      pairs_[np++] = {static_cast<float>(nx * nx + ny * ny), ti, static_cast<int>(ri)};
    }
  }
  std::sort(pairs_.begin(), pairs_.begin() + static_cast<std::ptrdiff_t>(np),
            [](const Pair& a, const Pair& b) { return a.d2 < b.d2; });
  std::fill(region_used_.begin(), region_used_.end(), std::uint8_t{0});
  for (std::size_t i = 0; i < np; ++i) {
    Track& t = tracks_[static_cast<std::size_t>(pairs_[i].track)];
    const auto ri = static_cast<std::size_t>(pairs_[i].region);
    if (t.associated || region_used_[ri]) continue;
    t.associated = true;
    region_used_[ri] = 1;
    const detect::Region& r = regions[ri];
    // The lit position ran off the spot (onto a glint, or lost in a long dark run): the region
    // (which lags a moving spot by a few pixels at most) puts it back.
    // Only once the fits have stopped (a good fit keeps a moving spot's lit position honest) and
    // the spot has not been found lit for a while (the aperture search follows it between fits).
    // An identified track knows when its beacon is dark (a run of off chips lasts up to 8
    // frames): only on frames without a fit count, or a glint's region beside a beacon in a dark
    // run would take the track off its spot.
    const bool lost = t.identified ? t.code_on_unfit > kLostOnFrames
                                   : t.frames_since_fit > kLostOnFrames &&
                                         static_cast<double>(f.timestamp_ns - t.lit.t_ns()) >
                                             kLostOnFrames * frame_ns_;
    // Put back, the spot keeps its velocity (unless the camera shakes: then the velocity is the
    // jitter's): a spot crossing the image at 100 px/s through a dark run was put back onto the
    // region lagging behind it with its velocity restarted, and its aperture fell behind it
    // (rolling shutter draw 5: beacon 1 of SNR 61 identified at 0.56 s).
    if (t.lit.started() && lost && std::hypot(t.lit.x() - r.x, t.lit.y() - r.y) > kLostDistancePx) {
      t.lit.restart_at(r.x, r.y, kRegionSigmaPx, shaking_frames_ == 0);
    }
    // The region is coarse (2x2 blocks); the fit wins once the track has one.
    if (!t.identified || t.off_count == 0) {
      t.x = r.x;
      t.y = r.y;
    }
    if ((!t.identified || lost) && (std::abs(r.x - t.cx) > 2.0 || std::abs(r.y - t.cy) > 2.0)) {
      recentre(t, static_cast<int>(std::lround(r.x)), static_cast<int>(std::lround(r.y)));
    }
  }
  // Regions near no track start tracks (a region inside a track's gate is the same spot).
  for (std::size_t ri = 0; ri < nr; ++ri) {
    if (region_used_[ri]) continue;
    bool near = false;
    for (const Track& t : tracks_) {
      if (!t.active) continue;
      const double dx = regions[ri].x - t.x, dy = regions[ri].y - t.y;
      if (dx * dx + dy * dy <= gate2) {
        near = true;
        break;
      }
    }
    if (!near) start_track(regions[ri]);
  }
  state_count_ = 0;
  innovation_count_ = 0;
  for (Track& t : tracks_) t.lit_this_frame = false;
  for (Track& t : tracks_) {
    if (!t.active) continue;
    // A faint beacon's modulation hovers around the detector's threshold, so its regions come and
    // go; a track that sees the beacon itself is not missing it.
    t.missed = t.associated ? 0 : t.missed + 1;
    t.self_seen = false;
    ++t.frames_since_fit;
    sample(t, f);
    if (t.self_seen) t.missed = 0;
    if (t.missed >
        (t.identified ? config_.max_missed_frames_identified : config_.max_missed_frames)) {
      t.active = false;
      continue;
    }
    try_decode(t, f, history);
    if (!t.active) continue;
    ++t.age;
    if (!t.identified && t.age >= config_.probation_frames && t.flips < config_.min_flips) {
      t.active = false;
      ++stats_.dropped_unmodulated;
      continue;
    }
    ++stats_.tracks;
    if (t.identified) ++stats_.identified;
    states_[state_count_++] = {t.serial, t.identified, t.id,         t.x,       t.y,        t.age,
                               t.missed, t.confidence, t.chip0_t_ns, t.decodes, t.amplitude};
  }
  drop_duplicates();
  common_motion();
  return {observations_.data(), observation_count_};
}

void BeaconTracker::drop_duplicates() noexcept {
  // The check at an ID (accept) holds only then: a track moved off its spot (a false image shift)
  // that another track's ID found alone, and that later came back onto it, reports the beacon
  // beside the other (glints, 3 x 10^5 frames: beacon 5 by two tracks for 42,870 frames), and
  // lpsd would weigh one beacon's bearing twice in an epoch. The track fitted more recently stays
  // (then the older: its serial is what lpsd has been seeing).
  for (Track& a : tracks_) {
    if (!a.active || !a.identified) continue;
    for (Track& b : tracks_) {
      if (&a == &b || !b.active || !b.identified || b.id != a.id) continue;
      if (std::hypot(a.x - b.x, a.y - b.y) >= 3 * config_.gate_px) continue;
      const bool drop_a = a.frames_since_fit != b.frames_since_fit
                              ? a.frames_since_fit > b.frames_since_fit
                              : a.serial > b.serial;
      Track& gone = drop_a ? a : b;
      gone.active = false;
      ++stats_.dropped_duplicate;
      --stats_.tracks;
      --stats_.identified;
      auto obs_end =
          std::remove_if(observations_.begin(),
                         observations_.begin() + static_cast<std::ptrdiff_t>(observation_count_),
                         [&](const Observation& o) { return o.track == gone.serial; });
      observation_count_ = static_cast<std::size_t>(obs_end - observations_.begin());
      auto state_end = std::remove_if(
          states_.begin(), states_.begin() + static_cast<std::ptrdiff_t>(state_count_),
          [&](const TrackState& st) { return st.serial == gone.serial; });
      state_count_ = static_cast<std::size_t>(state_end - states_.begin());
      if (drop_a) break;
    }
  }
}

}  // namespace lps::decode
