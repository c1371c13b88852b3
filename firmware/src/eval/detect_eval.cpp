// lps-eval detect: SyntheticCamera -> FrameDifferencer -> BeaconTracker, scored against truth.
#include "eval/detect_eval.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "codebook/chip_decoder.hpp"
#include "codebook/cyclic_code.hpp"
#include "decode/beacon_tracker.hpp"
#include "decode/window_controller.hpp"
#include "detect/frame_differencer.hpp"
#include "sim/scenario.hpp"
#include "sim/synthetic_camera.hpp"

namespace lps::eval {

namespace {
// The Fisher information of a pixel-integrated Gaussian spot's (x, y, amplitude per electron of
// signal); frac_x/y as in spot_centroid_crlb_px.
Eigen::Matrix3d spot_information(double signal_e, double psf_sigma_px, double background_e,
                                 double read_noise_e, double frac_x, double frac_y) {
  const double s = psf_sigma_px;
  auto cdf = [s](double z) { return 0.5 * std::erfc(-z / (s * std::sqrt(2.0))); };
  auto pdf = [s](double z) { return std::exp(-0.5 * z * z / (s * s)) / (s * std::sqrt(2 * M_PI)); };
  const int r = static_cast<int>(std::ceil(5 * s)) + 2;
  Eigen::Matrix3d f = Eigen::Matrix3d::Zero();
  for (int y = -r; y <= r; ++y) {
    for (int x = -r; x <= r; ++x) {
      const double gx = cdf(x + 0.5 - frac_x) - cdf(x - 0.5 - frac_x);
      const double gy = cdf(y + 0.5 - frac_y) - cdf(y - 0.5 - frac_y);
      const double dgx = -(pdf(x + 0.5 - frac_x) - pdf(x - 0.5 - frac_x));
      const double dgy = -(pdf(y + 0.5 - frac_y) - pdf(y - 0.5 - frac_y));
      const double var = signal_e * gx * gy + background_e + read_noise_e * read_noise_e;
      const Eigen::Vector3d j(signal_e * dgx * gy, signal_e * gx * dgy, gx * gy);
      f += j * j.transpose() / var;
    }
  }
  return f;
}
}  // namespace

double spot_centroid_crlb_px(double signal_e, double psf_sigma_px, double background_e,
                             double read_noise_e, double frac_x, double frac_y) {
  return std::sqrt(
      spot_information(signal_e, psf_sigma_px, background_e, read_noise_e, frac_x, frac_y)
          .inverse()(0, 0));
}

double spot_detection_snr(double signal_e, double psf_sigma_px, double background_e,
                          double read_noise_e, double frac_x, double frac_y) {
  // The amplitude's own information: its position and shape known.
  return signal_e * std::sqrt(spot_information(signal_e, psf_sigma_px, background_e, read_noise_e,
                                               frac_x, frac_y)(2, 2));
}

namespace {
constexpr double kVisibleSnr = 5.0;      // a beacon-frame the photons let a detector see
constexpr double kIdealSnr = 4.0;        // DetectEvalResult::ideal_frames' threshold
constexpr double kAcquireWithinS = 0.5;  // the correct-ID target

double quantile(const std::vector<double>& sorted, double q) {
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(sorted.size() - 1, i + 1);
  return sorted[i] + (pos - static_cast<double>(i)) * (sorted[j] - sorted[i]);
}
}  // namespace

nlohmann::json to_json(const DetectEvalResult& r) {
  nlohmann::json j;
  j["scenario"] = r.scenario;
  j["seed"] = r.seed;
  j["exposure_us"] = r.exposure_us;
  j["frames"] = r.frames;
  j["beacon_frames"] = r.beacon_frames;
  if (r.beacon_frames > 0) {
    j["detect_rate"] = static_cast<double>(r.detected) / static_cast<double>(r.beacon_frames);
    j["visible_fraction"] =
        static_cast<double>(r.visible_frames) / static_cast<double>(r.beacon_frames);
  }
  if (r.visible_frames > 0)
    j["detect_rate_visible"] =
        static_cast<double>(r.visible_detected) / static_cast<double>(r.visible_frames);
  if (r.beacon_frames > 0)
    j["ideal_detect_rate"] = r.ideal_frames / static_cast<double>(r.beacon_frames);
  j["beacons_scored"] = r.beacons_scored;
  j["beacons_acquired"] = r.beacons_acquired;
  j["beacons_below_sbr"] = r.beacons_below_sbr;
  j["beacons_brief"] = r.beacons_brief;
  if (r.beacons_scored > 0)
    j["correct_id_rate"] = static_cast<double>(r.beacons_within_half_s) / r.beacons_scored;
  j["observations"] = r.observations;
  j["wrong_ids"] = r.wrong_ids;
  j["mislocated"] = r.mislocated;
  j["outliers_5sigma"] = r.outliers_5sigma;
  j["ghost_ids"] = r.ghost_ids;
  j["occluded_frames"] = r.occluded_frames;
  j["occluded_observations"] = r.occluded_observations;
  j["decodes"] = r.decodes;
  if (r.decodes > 0)
    j["wrong_ids_per_decode"] =
        static_cast<double>(r.wrong_ids + r.ghost_ids) / static_cast<double>(r.decodes);
  if (!r.acquisition_s.empty()) {
    j["acq_median_s"] = quantile(r.acquisition_s, 0.5);
    j["acq_p95_s"] = quantile(r.acquisition_s, 0.95);
  }
  if (r.centroid_rmse_px) j["centroid_rmse_px"] = *r.centroid_rmse_px;
  if (r.centroid_crlb_px) j["centroid_crlb_px"] = *r.centroid_crlb_px;
  if (r.centroid_rmse_px && r.centroid_crlb_px && *r.centroid_crlb_px > 0)
    j["centroid_crlb_ratio"] = *r.centroid_rmse_px / *r.centroid_crlb_px;
  nlohmann::json eps = nlohmann::json::array();
  for (const EpisodeResult& e : r.episodes) {
    nlohmann::json o;
    o["id"] = e.id;
    o["scored"] = e.scored;
    o["acq_s"] = e.acquisition_s ? nlohmann::json(*e.acquisition_s) : nlohmann::json(nullptr);
    o["in_view_s"] = e.in_view_s;
    o["beacon_frames"] = e.beacon_frames;
    if (e.beacon_frames > 0) {
      o["detect_rate"] = static_cast<double>(e.detected) / static_cast<double>(e.beacon_frames);
      o["mean_snr"] = e.mean_snr;
      o["visible_fraction"] =
          static_cast<double>(e.visible_frames) / static_cast<double>(e.beacon_frames);
      o["ideal_detect_rate"] = e.ideal_frames / static_cast<double>(e.beacon_frames);
    }
    if (e.visible_frames > 0)
      o["detect_rate_visible"] =
          static_cast<double>(e.visible_detected) / static_cast<double>(e.visible_frames);
    eps.push_back(o);
  }
  j["episodes"] = eps;
  j["timeouts"] = r.timeouts;
  j["errors"] = r.errors;
  j["window_changes"] = r.window_changes;
  j["tracker"] = {{"on_samples", r.on_samples},
                  {"unclassified", r.unclassified},
                  {"fits_rejected", r.fits_rejected},
                  {"no_background", r.no_background},
                  {"ring_clipped", r.ring_clipped},
                  {"fits_gated", r.fits_gated},
                  {"pair_fits", r.pair_fits},
                  {"births", r.births},
                  {"history_decodes", r.history_decodes}};
  j["pipeline_ms_per_frame"] = r.pipeline_ms_per_frame;
  return j;
}

DetectEvalResult run_detect_eval(const DetectEvalConfig& config) {
  sim::Scenario scenario =
      sim::load_scenario(config.scenario_path, sim::default_camera_factory(), config.seed);
  if (config.frames > 0) scenario.frames = config.frames;
  if (config.exposure_us) {
    scenario.sensor.exposure_us = *config.exposure_us;
    sim::validate(scenario);  // the exposure against the frame period, by name
  }
  if (scenario.frames <= 0)
    throw std::invalid_argument("the scenario is unbounded: give --frames N");
  const sim::Sensor& sensor = scenario.sensor;
  const double dn_per_e = sensor.dn_per_e();

  const codebook::Codebook book(scenario.beacons.code);
  const codebook::ChipDecoder chips(book, 1);
  detect::DifferencerConfig dc;
  dc.noise = {dn_per_e, sensor.read_noise_e * dn_per_e, sensor.black_level_dn};
  dc.reject_one_frame_events = config.reject_one_frame_events;
  dc.motion.enabled = config.motion_compensation;
  decode::TrackerConfig tc;
  tc.timing.chip_period_ns = scenario.beacons.chip_period_s() * 1e9;
  tc.timing.frames_per_chip = scenario.beacons.frames_per_chip;
  tc.noise = dc.noise;
  tc.fit.psf_sigma_px = scenario.optics.psf_sigma_px;
  tc.psf_weighted_level = config.psf_weighted_level;

  sim::SyntheticCamera camera(scenario);
  const source::SensorInfo& info = camera.sensor();
  detect::FrameDifferencer detector(info.full_width, info.full_height, info.bit_depth, dc);
  decode::BeaconTracker tracker(chips, tc);
  decode::WindowController windows(info.full_width, info.full_height);

  DetectEvalResult r;
  r.scenario = scenario.name;
  r.seed = scenario.seed;
  r.exposure_us = scenario.sensor.exposure_us;
  // An episode is one continuous stretch of a beacon in view; a jump of its true pixel (a
  // scenario's "hold" pose change teleports the camera) starts a new one that must re-acquire.
  struct Episode {
    std::uint32_t id = 0;
    bool scored = false;
    std::int64_t first_view_ns = -1, acquired_ns = -1;
    std::int64_t beacon_frames = 0, detected = 0;
    std::int64_t last_view_ns = -1;
    std::int64_t visible_frames = 0, visible_detected = 0;
    double ideal_frames = 0;
    double sum_snr = 0;  // over its scored beacon-frames
  };
  struct PerBeacon {
    int episode = -1;
    std::uint64_t last_sequence = 0;
    Eigen::Vector2d last_pixel = {0, 0};
  };
  std::vector<Episode> episodes;
  std::map<std::uint32_t, PerBeacon> beacons;
  double se = 0, crlb2 = 0;
  std::int64_t centroid_n = 0;
  double pipeline_s = 0;

  camera.start();
  source::FrameView view;
  for (std::int64_t n = 0; n < scenario.frames; ++n) {
    const source::NextStatus st = camera.next(std::chrono::milliseconds(100), &view);
    if (st == source::NextStatus::kEnd) break;
    if (st == source::NextStatus::kTimeout) {
      ++r.timeouts;
      continue;
    }
    if (st == source::NextStatus::kError) {
      ++r.errors;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto regions = detector.process(view);
    const auto obs = tracker.update(view, regions, detector.shift(), &detector.history());
    pipeline_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (config.window_control) {
      const source::Window w = windows.update(tracker.tracks());
      if (!(w == camera.window()) && camera.request_window(w)) ++r.window_changes;
    }
    ++r.frames;
    if (config.verbose_every > 0 && n % config.verbose_every == 0) {
      std::fprintf(
          stderr, "frame %lld: window %d,%d %dx%d, %zu regions, %d tracks (%d identified)\n",
          static_cast<long long>(n), view.window.x, view.window.y, view.window.width,
          view.window.height, regions.size(), tracker.stats().tracks, tracker.stats().identified);
      const detect::DifferencerStats& ds = detector.stats();
      std::fprintf(stderr,
                   "  motion %s x %.3f +- %.3f%s y %.3f +- %.3f%s, grid moved %d,%d, "
                   "neighbourhood test %s, %d candidate blocks, %d large regions dropped\n",
                   ds.motion.estimated ? "estimated" : "none", ds.motion.x.shift_px,
                   ds.motion.x.sigma_px, ds.motion.x.valid ? "" : " (unobservable)",
                   ds.motion.y.shift_px, ds.motion.y.sigma_px,
                   ds.motion.y.valid ? "" : " (unobservable)", detector.shift().whole_dx_px,
                   detector.shift().whole_dy_px, ds.neighbourhood_test ? "on" : "off",
                   ds.candidate_blocks, ds.rejected_large);
      for (const sim::BeaconTruth& bt : camera.truth().beacons) {
        if (!bt.in_view) continue;
        const int px = static_cast<int>(std::lround(bt.pixel.x()));
        const int py = static_cast<int>(std::lround(bt.pixel.y()));
        std::fprintf(stderr,
                     "  id %u at (%.2f, %.2f) on %.2f signal %.0f e bg %.0f e sbr %.2f: M %.2f T "
                     "%.2f DN\n",
                     bt.id, bt.pixel.x(), bt.pixel.y(), bt.on_fraction, bt.signal_e,
                     bt.background_e, bt.peak_sbr, detector.modulation_dn(px, py),
                     detector.threshold_dn(px, py));
      }
      for (const decode::TrackState& t : tracker.tracks())
        std::fprintf(stderr, "  track %u at (%.2f, %.2f) age %d missed %d id %d\n", t.serial, t.x,
                     t.y, t.age_frames, t.missed_frames,
                     t.identified ? static_cast<int>(t.id) : -1);
    }
    const decode::TrackerStats& ts = tracker.stats();
    r.decodes += ts.accepted;
    r.on_samples += ts.on_samples;
    r.unclassified += ts.unclassified;
    r.fits_rejected += ts.fits_rejected;
    r.no_background += ts.no_background;
    r.ring_clipped += ts.ring_clipped;
    r.fits_gated += ts.fits_gated;
    r.pair_fits += ts.pair_fits;
    r.births += ts.births;
    r.history_decodes += ts.history_decodes;
    const sim::FrameTruth& truth = camera.truth();
    const std::int64_t t_ns = view.timestamp_ns;
    // A beacon whose light is blocked is out of view for its episodes: one that comes back after
    // more than 8 frames starts a new one, whose acquisition is its re-identification.
    for (const sim::BeaconTruth& bt : truth.beacons) {
      if (!bt.in_view || bt.occluded) continue;
      PerBeacon& pb = beacons[bt.id];
      const bool continuous = pb.episode >= 0 && pb.last_sequence + 8 > view.sequence &&
                              (bt.pixel - pb.last_pixel).norm() < config.jump_px;
      if (!continuous) {
        pb.episode = static_cast<int>(episodes.size());
        episodes.push_back({bt.id, bt.peak_sbr >= config.min_sbr, t_ns, -1, 0, 0, t_ns});
      }
      episodes[static_cast<std::size_t>(pb.episode)].last_view_ns = t_ns;
      pb.last_sequence = view.sequence;
      pb.last_pixel = bt.pixel;
    }
    // Score observations.
    std::map<std::uint32_t, bool> seen_correct;
    for (const decode::Observation& o : obs) {
      ++r.observations;
      const sim::BeaconTruth* b = nullptr;
      bool in_scenario = false;
      for (const sim::BeaconTruth& bt : truth.beacons) {
        if (bt.id != o.id) continue;
        in_scenario = true;
        if (bt.in_view) b = &bt;
      }
      if (!b) {
        if (in_scenario) {
          ++r.wrong_ids;
        } else {
          ++r.ghost_ids;
        }
        continue;
      }
      if (b->occluded) {
        ++r.occluded_observations;
        continue;
      }
      const double dx = o.x - b->pixel.x(), dy = o.y - b->pixel.y();
      if (std::hypot(dx, dy) > config.match_px) {
        // Another beacon's spot carrying this ID is a wrong ID; no beacon there, a mislocation.
        bool on_other = false;
        for (const sim::BeaconTruth& bt : truth.beacons)
          if (bt.in_view && bt.id != o.id &&
              std::hypot(o.x - bt.pixel.x(), o.y - bt.pixel.y()) <= config.match_px)
            on_other = true;
        ++(on_other ? r.wrong_ids : r.mislocated);
        continue;
      }
      ++r.correct;
      seen_correct[o.id] = true;
      // The reported sigma's honesty: an error beyond 5 of its sigmas (on either axis; the
      // resection's chi-square sees it as an outlier).
      if (o.sigma_px > 0 && std::max(std::abs(dx), std::abs(dy)) > 5.0 * o.sigma_px)
        ++r.outliers_5sigma;
      const PerBeacon& pb = beacons[o.id];
      if (pb.episode < 0) continue;
      Episode& ep = episodes[static_cast<std::size_t>(pb.episode)];
      if (ep.acquired_ns < 0) ep.acquired_ns = t_ns;
      if (ep.scored && b->on_fraction >= 0.999) {
        se += dx * dx + dy * dy;
        const double fx = b->pixel.x() - std::round(b->pixel.x());
        const double fy = b->pixel.y() - std::round(b->pixel.y());
        const double cx = spot_centroid_crlb_px(
            b->signal_e * b->scintillation_gain * b->on_fraction, scenario.optics.psf_sigma_px,
            b->background_e, sensor.read_noise_e, fx, fy);
        const double cy = spot_centroid_crlb_px(
            b->signal_e * b->scintillation_gain * b->on_fraction, scenario.optics.psf_sigma_px,
            b->background_e, sensor.read_noise_e, fy, fx);
        crlb2 += cx * cx + cy * cy;
        ++centroid_n;
      }
    }
    // Score beacon-frames (episodes start before the observations of the frame are scored).
    for (const sim::BeaconTruth& bt : truth.beacons) {
      if (!bt.in_view) continue;
      if (bt.occluded) {
        ++r.occluded_frames;
        continue;
      }
      const Episode& ep = episodes[static_cast<std::size_t>(beacons[bt.id].episode)];
      if (!ep.scored || ep.acquired_ns < 0 || bt.on_fraction < 0.999) continue;
      ++r.beacon_frames;
      ++episodes[static_cast<std::size_t>(beacons[bt.id].episode)].beacon_frames;
      const bool seen = seen_correct.count(bt.id) != 0;
      if (seen) {
        ++r.detected;
        ++episodes[static_cast<std::size_t>(beacons[bt.id].episode)].detected;
      }
      // What the photons allow: this frame's spot (with its scintillation) against the noise of
      // a 3x3 aperture.
      const double s_e = bt.signal_e * bt.scintillation_gain;
      const double snr =
          s_e /
          std::sqrt(s_e + 9.0 * (bt.background_e + sensor.read_noise_e * sensor.read_noise_e));
      Episode& epm = episodes[static_cast<std::size_t>(beacons[bt.id].episode)];
      epm.sum_snr += snr;
      if (snr >= kVisibleSnr) {
        ++r.visible_frames;
        ++epm.visible_frames;
        if (seen) {
          ++r.visible_detected;
          ++epm.visible_detected;
        }
      }
      const double mf_snr = spot_detection_snr(
          s_e, scenario.optics.psf_sigma_px, bt.background_e, sensor.read_noise_e,
          bt.pixel.x() - std::round(bt.pixel.x()), bt.pixel.y() - std::round(bt.pixel.y()));
      const double p_ideal = 0.5 * std::erfc((kIdealSnr - mf_snr) / std::sqrt(2.0));
      r.ideal_frames += p_ideal;
      epm.ideal_frames += p_ideal;
    }
  }
  camera.stop();
  for (const Episode& ep : episodes) {
    EpisodeResult& er = r.episodes.emplace_back();
    er.id = ep.id;
    er.scored = ep.scored;
    er.beacon_frames = ep.beacon_frames;
    er.detected = ep.detected;
    er.visible_frames = ep.visible_frames;
    er.visible_detected = ep.visible_detected;
    er.ideal_frames = ep.ideal_frames;
    if (ep.beacon_frames > 0) er.mean_snr = ep.sum_snr / static_cast<double>(ep.beacon_frames);
    if (ep.acquired_ns >= 0)
      er.acquisition_s = 1e-9 * static_cast<double>(ep.acquired_ns - ep.first_view_ns);
    er.in_view_s = 1e-9 * static_cast<double>(ep.last_view_ns - ep.first_view_ns);
    if (!ep.scored) {
      ++r.beacons_below_sbr;
      continue;
    }
    // In view for less than the 0.5 s the ID target allows (a beacon the shaking moves in and
    // out of the band's edge), and not identified: not scored.
    if (!er.acquisition_s && er.in_view_s < kAcquireWithinS) {
      er.scored = false;
      ++r.beacons_brief;
      continue;
    }
    ++r.beacons_scored;
    if (ep.acquired_ns < 0) continue;
    ++r.beacons_acquired;
    const double acq = 1e-9 * static_cast<double>(ep.acquired_ns - ep.first_view_ns);
    r.acquisition_s.push_back(acq);
    if (acq <= kAcquireWithinS) ++r.beacons_within_half_s;
  }
  std::sort(r.acquisition_s.begin(), r.acquisition_s.end());
  if (centroid_n > 0) {
    r.centroid_rmse_px = std::sqrt(se / static_cast<double>(centroid_n));
    r.centroid_crlb_px = std::sqrt(crlb2 / static_cast<double>(centroid_n));
  }
  r.pipeline_ms_per_frame = r.frames > 0 ? 1e3 * pipeline_s / static_cast<double>(r.frames) : 0;
  return r;
}

}  // namespace lps::eval
