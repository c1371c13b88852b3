// Beacon bench test: pass 1 (detector + tracker bookkeeping), pass 2 (light-curve chip period).
#include "benchtest/beacon_bench.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include "codebook/chip_decoder.hpp"
#include "decode/beacon_tracker.hpp"

namespace lps::benchtest {

namespace {

constexpr auto kTimeout = std::chrono::milliseconds(200);
constexpr double kNearIdentifiedPx = 6.0;  // an undecoded track this close is the beacon's own
constexpr std::size_t kMaxErrorMessages = 5;
constexpr double kMinExposureFraction = 0.5;  // the light curve times boundaries from here on

// The fraction of [u_a, u_b] (chip units) during which the code is lit, from its cumulative count.
struct LitIntegral {
  std::vector<double> cum;  // lit chips in [0, j)
  std::vector<std::uint8_t> chips;
  double n = 0, weight = 0;

  explicit LitIntegral(const std::vector<std::uint8_t>& c) : chips(c) {
    n = static_cast<double>(c.size());
    cum.resize(c.size() + 1, 0.0);
    for (std::size_t j = 0; j < c.size(); ++j) cum[j + 1] = cum[j] + c[j];
    weight = cum.back();
  }
  double at(double u) const {
    const double q = std::floor(u / n);
    const double r = u - q * n;
    const auto j = std::min(static_cast<std::size_t>(r), chips.size() - 1);
    return q * weight + cum[j] + chips[j] * (r - static_cast<double>(j));
  }
  double fraction(double ua, double ub) const {
    if (ub - ua < 1e-9) {
      const double q = std::floor(ua / n);
      const auto j = std::min(static_cast<std::size_t>(ua - q * n), chips.size() - 1);
      return chips[j];
    }
    return (at(ub) - at(ua)) / (ub - ua);
  }
};

struct Model {
  const std::vector<LevelSample>& s;
  const LitIntegral& lit;
  std::int64_t t_ref_ns;

  // Predicted lit fractions for chip boundaries at t_ref + phase + k * chip_ns.
  void predict(double phase_ns, double chip_ns, std::vector<double>& p) const {
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double mid = static_cast<double>(s[i].t_mid_ns - t_ref_ns) - phase_ns;
      const double half = 0.5 * static_cast<double>(s[i].exposure_ns);
      p[i] = lit.fraction((mid - half) / chip_ns, (mid + half) / chip_ns);
    }
  }
  // Least-squares off and amplitude for the prediction; returns the residual sum of squares.
  double cost(double phase_ns, double chip_ns, std::vector<double>& p, double* off,
              double* amp) const {
    predict(phase_ns, chip_ns, p);
    const double n = static_cast<double>(s.size());
    double sp = 0, sy = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      sp += p[i];
      sy += s[i].level;
    }
    const double mp = sp / n, my = sy / n;
    double spp = 0, spy = 0, syy = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double dp = p[i] - mp, dy = s[i].level - my;
      spp += dp * dp;
      spy += dp * dy;
      syy += dy * dy;
    }
    const double a = spp > 0 ? spy / spp : 0;
    if (!(a > 0)) {
      *off = my;
      *amp = 0;
      return syy;
    }
    *amp = a;
    *off = my - a * mp;
    return syy - spy * a;
  }
};

void photometry(const source::FrameView& f, int cx, int cy, std::vector<LevelSample>* out) {
  const int vx = cx - f.window.x, vy = cy - f.window.y;
  if (vx < 2 || vy < 2 || vx + 2 >= f.width || vy + 2 >= f.height) return;
  double in_sum = 0, ring_sum = 0;
  for (int dy = -2; dy <= 2; ++dy) {
    const std::uint16_t* row = f.row(vy + dy);
    for (int dx = -2; dx <= 2; ++dx) {
      const double v = row[vx + dx];
      if (std::abs(dx) <= 1 && std::abs(dy) <= 1) {
        in_sum += v;
      } else {
        ring_sum += v;
      }
    }
  }
  out->push_back({f.row_mid_exposure_ns(vy), f.exposure_ns, in_sum - (9.0 / 16.0) * ring_sum});
}

std::optional<double> decode_drift_period(const std::vector<std::int64_t>& chip0, double chip_ns,
                                          int n_chips) {
  if (chip0.size() < 3) return std::nullopt;
  const double period = chip_ns * n_chips;
  double sm = 0, st = 0, smm = 0, smt = 0;
  const double k = static_cast<double>(chip0.size());
  for (const std::int64_t c : chip0) {
    const double dt = static_cast<double>(c - chip0.front());
    const double m = std::round(dt / period);
    sm += m;
    st += dt;
    smm += m * m;
    smt += m * dt;
  }
  const double den = k * smm - sm * sm;
  if (!(den > 0)) return std::nullopt;
  return (k * smt - sm * st) / den / n_chips;
}

}  // namespace

std::optional<ChipPeriodFit> fit_chip_period(const std::vector<LevelSample>& samples,
                                             const std::vector<std::uint8_t>& chips,
                                             double nominal_chip_ns, double frame_ns,
                                             double max_search_ppm) {
  if (samples.size() < 2 * chips.size() || chips.empty() || !(nominal_chip_ns > 0))
    return std::nullopt;
  const LitIntegral lit(chips);
  const std::int64_t t_ref = samples[samples.size() / 2].t_mid_ns;
  const Model model{samples, lit, t_ref};
  const double half_span_ns =
      0.5 * static_cast<double>(samples.back().t_mid_ns - samples.front().t_mid_ns);
  const double n_chips = static_cast<double>(chips.size());
  std::vector<double> p(samples.size());
  double off = 0, amp = 0;
  // Grid: phase over one code period in 1/16 chip, period steps that slip 1/16 chip at the ends.
  const double phase_step = nominal_chip_ns / 16.0;
  const double ppm_step = std::max(1.0, 1e6 * phase_step / std::max(half_span_ns, 1.0));
  double best = std::numeric_limits<double>::infinity(), best_phase = 0, best_ppm = 0;
  for (double ppm = -max_search_ppm; ppm <= max_search_ppm + 1e-9; ppm += ppm_step) {
    const double chip_ns = nominal_chip_ns * (1 + 1e-6 * ppm);
    for (int k = 0; k < static_cast<int>(16 * n_chips); ++k) {
      const double c = model.cost(k * phase_step, chip_ns, p, &off, &amp);
      if (c < best) {
        best = c;
        best_phase = k * phase_step;
        best_ppm = ppm;
      }
    }
  }
  // Pattern search around the best grid point, halving the steps when no neighbour is better.
  double dph = phase_step / 2, dppm = ppm_step / 2;
  for (int it = 0; it < 400 && dph > 0.5; ++it) {
    bool moved = false;
    for (int a = -1; a <= 1; ++a) {
      for (int b = -1; b <= 1; ++b) {
        if (a == 0 && b == 0) continue;
        const double ph = best_phase + a * dph, pp = best_ppm + b * dppm;
        const double c = model.cost(ph, nominal_chip_ns * (1 + 1e-6 * pp), p, &off, &amp);
        if (c < best) {
          best = c;
          best_phase = ph;
          best_ppm = pp;
          moved = true;
        }
      }
    }
    if (!moved) {
      dph /= 2;
      dppm /= 2;
    }
  }
  ChipPeriodFit fit;
  fit.chip_period_ns = nominal_chip_ns * (1 + 1e-6 * best_ppm);
  model.cost(best_phase, fit.chip_period_ns, p, &off, &amp);
  if (!(amp > 0)) return std::nullopt;
  fit.off_level_dn = off;
  fit.on_off_dn = amp;
  fit.samples = static_cast<int>(samples.size());
  {
    std::vector<std::int64_t> e(samples.size());
    for (std::size_t i = 0; i < samples.size(); ++i) e[i] = samples[i].exposure_ns;
    std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
    fit.exposure_fraction = static_cast<double>(e[e.size() / 2]) / frame_ns;
  }
  const double dof = static_cast<double>(samples.size()) - 4;
  fit.residual_rms_dn = std::sqrt(std::max(0.0, best) / static_cast<double>(samples.size()));
  // Standard deviation from the normal matrix of (phase, chip period, off, amplitude); the
  // derivatives by central differences wide enough to see the piecewise-linear model's slopes.
  const double h_ph = std::max(1000.0, 0.01 * nominal_chip_ns);
  const double h_p = 1e-5 * nominal_chip_ns;
  std::vector<double> pp(samples.size()), pm(samples.size()), qp(samples.size()),
      qm(samples.size());
  model.predict(best_phase + h_ph, fit.chip_period_ns, pp);
  model.predict(best_phase - h_ph, fit.chip_period_ns, pm);
  model.predict(best_phase, fit.chip_period_ns + h_p, qp);
  model.predict(best_phase, fit.chip_period_ns - h_p, qm);
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector4d j(amp * (pp[i] - pm[i]) / (2 * h_ph), amp * (qp[i] - qm[i]) / (2 * h_p),
                            1.0, p[i]);
    normal += j * j.transpose();
  }
  const double var = dof > 0 ? best / dof : 0;
  Eigen::FullPivLU<Eigen::Matrix4d> lu(normal);
  if (lu.isInvertible() && var > 0) {
    const double v = lu.inverse()(1, 1) * var;
    if (v > 0 && std::isfinite(v)) fit.sigma_ns = std::sqrt(v);
  }
  return fit;
}

BenchResult run_bench(SourceFactory& sources, const BenchConfig& config, std::int64_t max_frames) {
  if (config.chip_period_ns <= 0 || config.frames_per_chip < 2)
    throw std::invalid_argument("the chip period must be positive and frames_per_chip >= 2");
  const codebook::Codebook book(config.code);
  const codebook::ChipDecoder chip_decoder(book, 1);
  detect::DifferencerConfig dc;
  dc.noise = config.noise;
  decode::TrackerConfig tc;
  tc.timing.chip_period_ns = static_cast<double>(config.chip_period_ns);
  tc.timing.frames_per_chip = config.frames_per_chip;
  tc.noise = config.noise;
  tc.fit.psf_sigma_px = config.psf_sigma_px;

  BenchResult r;
  r.config = config;
  const int period_frames = config.frames_per_chip * book.length_chips();
  struct Candidate {
    double x = 0, y = 0;
    int age = 0;
    bool identified = false;
  };
  std::map<std::uint32_t, Candidate> serials;                // every track seen
  std::map<std::uint32_t, std::uint32_t> first_serial;       // id -> the first track holding it
  std::map<std::uint32_t, int> last_decodes;                 // serial -> decodes seen
  std::map<std::uint32_t, std::set<std::uint32_t>> holders;  // id -> tracks that held it

  // Pass 1: the pipeline.
  {
    source::FrameSource& src = sources.open();
    const source::SensorInfo& info = src.sensor();
    detect::FrameDifferencer detector(info.full_width, info.full_height, info.bit_depth, dc);
    decode::BeaconTracker tracker(chip_decoder, tc);
    source::FrameView view;
    while (max_frames <= 0 || r.frames < max_frames) {
      const source::NextStatus st = src.next(kTimeout, &view);
      if (st == source::NextStatus::kEnd) break;
      if (st == source::NextStatus::kTimeout) {
        // A finite source that stalls is finished for a bench run.
        if (++r.timeouts > 5) break;
        continue;
      }
      if (st == source::NextStatus::kError) {
        ++r.errors;
        if (r.error_messages.size() < kMaxErrorMessages)
          r.error_messages.emplace_back(src.last_error());
        continue;
      }
      if (r.frames == 0) r.first_t_ns = view.timestamp_ns;
      r.last_t_ns = view.timestamp_ns;
      ++r.frames;
      const auto regions = detector.process(view);
      const auto obs = tracker.update(view, regions, detector.shift(), &detector.history());
      r.decodes += tracker.stats().accepted;
      for (const decode::Observation& o : obs) ++r.beacons[o.id].observations;
      for (const decode::TrackState& t : tracker.tracks()) {
        Candidate& c = serials[t.serial];
        c.x = t.x;
        c.y = t.y;
        c.age = t.age_frames;
        if (!t.identified) continue;
        c.identified = true;
        BeaconReport& b = r.beacons[t.id];
        b.id = t.id;
        ++b.frames_identified;
        if (b.first_identified_ns < 0) b.first_identified_ns = view.timestamp_ns - r.first_t_ns;
        if (!first_serial.count(t.id)) first_serial[t.id] = t.serial;
        holders[t.id].insert(t.serial);
        b.tracks = static_cast<int>(holders[t.id].size());
        int& seen = last_decodes[t.serial];
        if (t.decodes > seen) {
          b.confidences.push_back(t.confidence);
          if (first_serial[t.id] == t.serial) b.chip0_ns.push_back(t.chip0_t_ns);
          seen = t.decodes;
        }
        if (t.amplitude_dn > 0) b.amplitude_dn = t.amplitude_dn;
        b.x = t.x;
        b.y = t.y;
      }
    }
    src.stop();
  }
  // Observations of an ID never reported by a live identified track cannot happen; drop empties.
  for (auto it = r.beacons.begin(); it != r.beacons.end();)
    it = it->second.frames_identified == 0 ? r.beacons.erase(it) : std::next(it);
  for (const auto& [serial, c] : serials) {
    if (c.identified || c.age < period_frames) continue;
    bool near = false;
    for (const auto& [id, b] : r.beacons)
      if (std::hypot(b.x - c.x, b.y - c.y) < kNearIdentifiedPx) near = true;
    if (!near) r.unidentified.push_back({serial, c.x, c.y, c.age});
  }
  for (auto& [id, b] : r.beacons)
    b.decode_chip_period_ns = decode_drift_period(
        b.chip0_ns, static_cast<double>(config.chip_period_ns), book.length_chips());
  if (r.beacons.empty()) return r;

  // Pass 2: the light curve at each identified beacon's final position.
  std::map<std::uint32_t, std::vector<LevelSample>> curves;
  {
    source::FrameSource& src = sources.open();
    source::FrameView view;
    std::int64_t frames = 0, timeouts = 0;
    while (max_frames <= 0 || frames < max_frames) {
      const source::NextStatus st = src.next(kTimeout, &view);
      if (st == source::NextStatus::kEnd) break;
      if (st == source::NextStatus::kTimeout) {
        if (++timeouts > 5) break;
        continue;
      }
      if (st != source::NextStatus::kFrame) continue;
      ++frames;
      for (const auto& [id, b] : r.beacons)
        photometry(view, static_cast<int>(std::lround(b.x)), static_cast<int>(std::lround(b.y)),
                   &curves[id]);
    }
    src.stop();
  }
  std::vector<std::uint8_t> chips(static_cast<std::size_t>(book.length_chips()));
  for (auto& [id, b] : r.beacons) {
    book.chips(id, chips);
    b.light_curve = fit_chip_period(
        curves[id], chips, static_cast<double>(config.chip_period_ns),
        static_cast<double>(config.chip_period_ns) / config.frames_per_chip, config.max_search_ppm);
  }
  return r;
}

nlohmann::json to_json(const BenchResult& r) {
  const double cfg = static_cast<double>(r.config.chip_period_ns);
  auto ppm = [cfg](double measured) { return 1e6 * (measured - cfg) / cfg; };
  nlohmann::json j;
  j["frames"] = r.frames;
  if (r.frames > 1) j["duration_s"] = 1e-9 * static_cast<double>(r.last_t_ns - r.first_t_ns);
  j["configured"] = {{"chip_period_ns", r.config.chip_period_ns},
                     {"frames_per_chip", r.config.frames_per_chip}};
  nlohmann::json beacons = nlohmann::json::array();
  for (const auto& [id, b] : r.beacons) {
    nlohmann::json o;
    o["id"] = id;
    o["observations"] = b.observations;
    o["frames_identified"] = b.frames_identified;
    o["first_identified_s"] = 1e-9 * static_cast<double>(b.first_identified_ns);
    o["tracks"] = b.tracks;
    o["decodes"] = b.confidences.size();
    if (!b.confidences.empty()) {
      double s = 0;
      for (const float c : b.confidences) s += c;
      o["confidence_mean"] = s / static_cast<double>(b.confidences.size());
      o["confidence_min"] = *std::min_element(b.confidences.begin(), b.confidences.end());
    }
    if (b.amplitude_dn > 0) o["amplitude_dn"] = b.amplitude_dn;
    o["x_px"] = b.x;
    o["y_px"] = b.y;
    nlohmann::json cp;
    // A short exposure only brackets the chip boundaries between frames: then the fit is not
    // trusted as the measurement (docs/host_tools.md), though it is still reported.
    if (b.light_curve && b.light_curve->sigma_ns > 0 &&
        b.light_curve->exposure_fraction >= kMinExposureFraction) {
      const ChipPeriodFit& f = *b.light_curve;
      cp["method"] = "light_curve";
      cp["measured_ns"] = f.chip_period_ns;
      cp["error_ppm"] = ppm(f.chip_period_ns);
      cp["sigma_ppm"] = 1e6 * f.sigma_ns / cfg;
    } else if (b.decode_chip_period_ns) {
      // Each decode's chip 0 is located to about half a frame: that over the decodes' span.
      const double span_ns = static_cast<double>(b.chip0_ns.back() - b.chip0_ns.front());
      cp["method"] = "decode_drift";
      cp["measured_ns"] = *b.decode_chip_period_ns;
      cp["error_ppm"] = ppm(*b.decode_chip_period_ns);
      cp["resolution_ppm"] = 1e6 * 0.5 * cfg / r.config.frames_per_chip / span_ns;
    }
    if (b.light_curve) {
      const ChipPeriodFit& f = *b.light_curve;
      cp["light_curve"] = {{"measured_ns", f.chip_period_ns},
                           {"error_ppm", ppm(f.chip_period_ns)},
                           {"samples", f.samples},
                           {"on_off_dn", f.on_off_dn},
                           {"off_level_dn", f.off_level_dn},
                           {"residual_rms_dn", f.residual_rms_dn},
                           {"exposure_fraction", f.exposure_fraction}};
      if (f.sigma_ns > 0) cp["light_curve"]["sigma_ppm"] = 1e6 * f.sigma_ns / cfg;
    }
    if (b.decode_chip_period_ns)
      cp["decode_drift"] = {{"measured_ns", *b.decode_chip_period_ns},
                            {"error_ppm", ppm(*b.decode_chip_period_ns)},
                            {"decodes", b.chip0_ns.size()}};
    if (!cp.empty()) o["chip_period"] = cp;
    beacons.push_back(o);
  }
  j["beacons"] = beacons;
  nlohmann::json un = nlohmann::json::array();
  for (const UnidentifiedTrack& u : r.unidentified)
    un.push_back({{"track", u.serial}, {"x_px", u.x}, {"y_px", u.y}, {"age_frames", u.age_frames}});
  j["unidentified"] = un;
  j["totals"] = {{"frames", r.frames},
                 {"identified_ids", r.beacons.size()},
                 {"unidentified_tracks", r.unidentified.size()},
                 {"decodes", r.decodes},
                 {"frame_errors", r.errors},
                 {"timeouts", r.timeouts}};
  if (!r.error_messages.empty()) j["frame_error_messages"] = r.error_messages;
  return j;
}

}  // namespace lps::benchtest
