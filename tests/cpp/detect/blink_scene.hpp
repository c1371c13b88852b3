// Test scenes for the detector and decoder: blinking Gaussian spots and clutter on a noisy sensor.
//
// Independent of the simulator (lps_sim): a spot blinks per the codebook with its own clock
// offset, integrated over the exposure; the sensor adds Poisson (normal approximation) and read
// noise, a black level and quantisation. Clutter: steady bright spots, glints (random one-frame
// flashes), a 100 Hz flicker light (|sin|^2 of the mains) and a vertical edge vibrating sideways.
// A shaking camera (shake_*): the whole image moves, the horizon (a pixel-integrated step), the
// smooth texture, the spots and the edges with it (the fixed random texture does not move).
// Seeded: every scene is reproducible from its seed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "codebook/cyclic_code.hpp"
#include "source/frame.hpp"

namespace lps::test {

struct Spot {
  std::uint32_t id = 0;
  double x = 0, y = 0;      // full-sensor pixels
  double vx = 0, vy = 0;    // pixels per second
  double signal_e = 20000;  // electrons per frame when on for the whole exposure
  double sigma_px = 0.48;
  double clock_offset_s = 0;    // beacon clock minus camera clock
  bool blinking = true;         // false: steady light
  std::int64_t switch_ns = -1;  // from this time on blink switch_id instead
  std::uint32_t switch_id = 0;
  double scintillation_sigma = 0;  // > 0: a log-normal gain (mean 1) per frame, this sigma of ln
  double hidden_from_s = -1, hidden_to_s = -1;  // dark over [from, to) (camera clock, s)
  double shown_from_s = -1, shown_to_s = -1;    // to >= 0: dark outside [from, to)
};

struct Flicker {
  double x = 0, y = 0, signal_e = 20000, sigma_px = 1.0, mains_hz = 50;  // light at 2 x mains
};

struct Edge {
  double x = 0, amplitude_px = 1.0, hz = 13.0, contrast_e = 3000;
};

struct SceneConfig {
  int width = 128, height = 96;
  double fps = 300;
  double exposure_s = 200e-6;
  int frames_per_chip = 2;
  double background_e = 2000;
  double texture_e = 0;  // +- texture amplitude of a fixed random background pattern
  double read_noise_e = 3.0;
  double dn_per_e = 0.1023;
  double black_dn = 60;
  int bit_depth = 10;
  bool noise = true;
  double glint_rate = 0;  // glints per frame
  double glint_e = 20000;
  std::int64_t line_time_ns = 0;
  std::uint64_t seed = 1;
  // The camera shakes: image offset (shake_x_px sin(2 pi shake_hz t), shake_y_px sin(2 pi
  // shake_hz t + 1)) at mid-exposure, t counted from shake_start_s (still before it; frame 0 is
  // at t = 1 s).
  double shake_x_px = 0, shake_y_px = 0, shake_hz = 12, shake_start_s = 0;
  double horizon_y = -1;  // > 0: above this row (at rest) the sky adds sky_extra_e
  double sky_extra_e = 0;
  // +- amplitude of a smooth pattern that moves with the image (periods 13-29 px: detail at the
  // scale of the 2 x 2 blocks moving by a fraction of a pixel defeats differencing, see
  // detect/frame_differencer.hpp)
  double smooth_texture_e = 0;
};

class BlinkScene {
 public:
  BlinkScene(SceneConfig c, const codebook::Codebook& book)
      : c_(c),
        book_(book),
        rng_(c.seed),
        pixels_(static_cast<std::size_t>(c.width) * c.height),
        electrons_(pixels_.size()),
        texture_(pixels_.size(), 0.0) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (double& t : texture_) t = c.texture_e * u(rng_);
  }

  std::vector<Spot> spots;
  std::vector<Flicker> flickers;
  std::vector<Edge> edges;

  double chip_s() const { return c_.frames_per_chip / c_.fps; }
  std::int64_t frame_ns() const { return static_cast<std::int64_t>(std::llround(1e9 / c_.fps)); }

  // Fraction of [t0, t1] (seconds, beacon clock) that `id` is lit.
  double on_fraction(std::uint32_t id, double t0, double t1) const {
    const codebook::Word w = book_.word(id);
    const int n = book_.length_chips();
    const double chip = chip_s();
    double lit = 0;
    const long k0 = static_cast<long>(std::floor(t0 / chip));
    const long k1 = static_cast<long>(std::floor(t1 / chip));
    for (long k = k0; k <= k1; ++k) {
      const double a = std::max(t0, static_cast<double>(k) * chip);
      const double b = std::min(t1, static_cast<double>(k + 1) * chip);
      if (b <= a) continue;
      const long idx = ((k % n) + n) % n;
      if ((w >> idx) & 1u) lit += b - a;
    }
    return lit / (t1 - t0);
  }

  // The image offset of the shaking camera at time t (seconds), pixels.
  double shake_x(double t) const {
    const double s = std::max(t - c_.shake_start_s, 0.0);
    return c_.shake_x_px * std::sin(2 * M_PI * c_.shake_hz * s);
  }
  double shake_y(double t) const {
    const double s = std::max(t - c_.shake_start_s, 0.0);
    return c_.shake_y_px * std::sin(2 * M_PI * c_.shake_hz * s + 1.0);
  }
  // Mid-exposure time of frame `index`, seconds.
  double t_mid(std::uint64_t index) const {
    return (1e9 + static_cast<double>(index) * static_cast<double>(frame_ns()) +
            0.5 * c_.exposure_s * 1e9) *
           1e-9;
  }

  // Renders frame `index` of the whole sensor; the returned view is valid until the next call.
  source::FrameView render(std::uint64_t index, source::Window window = {}) {
    if (window.width == 0) window = {0, 0, c_.width, c_.height};
    const std::int64_t t0_ns = 1'000'000'000 + static_cast<std::int64_t>(index) * frame_ns();
    std::fill(electrons_.begin(), electrons_.end(), c_.background_e);
    for (std::size_t i = 0; i < electrons_.size(); ++i) electrons_[i] += texture_[i];
    const double t_mid = (static_cast<double>(t0_ns) + 0.5 * c_.exposure_s * 1e9) * 1e-9;
    const double ox = shake_x(t_mid), oy = shake_y(t_mid);
    if (c_.horizon_y > 0 || c_.smooth_texture_e > 0) {
      for (int y = 0; y < c_.height; ++y) {
        // Sky: the part of the pixel above the (moved) horizon.
        const double sky =
            c_.horizon_y > 0 ? std::clamp(c_.horizon_y + oy - (y - 0.5), 0.0, 1.0) * c_.sky_extra_e
                             : 0.0;
        const double ty = std::sin(2 * M_PI * (y - oy) / 13.1 + 0.5);
        for (int x = 0; x < c_.width; ++x) {
          const double tx =
              std::sin(2 * M_PI * (x - ox) / 17.3) + 0.5 * std::sin(2 * M_PI * (x - ox) / 29.1);
          electrons_[static_cast<std::size_t>(y) * c_.width + x] +=
              sky + c_.smooth_texture_e * tx * ty / 1.5;
        }
      }
    }
    truth_on_.assign(spots.size(), 0.0);
    truth_gain_.assign(spots.size(), 1.0);
    for (std::size_t s = 0; s < spots.size(); ++s) {
      const Spot& sp = spots[s];
      const double tb = static_cast<double>(t0_ns) * 1e-9 + sp.clock_offset_s;
      double f = 1.0;
      if (sp.blinking) {
        const bool switched = sp.switch_ns >= 0 && t0_ns >= sp.switch_ns;
        f = on_fraction(switched ? sp.switch_id : sp.id, tb, tb + c_.exposure_s);
      }
      if (t_mid >= sp.hidden_from_s && t_mid < sp.hidden_to_s) f = 0;
      if (sp.shown_to_s >= 0 && (t_mid < sp.shown_from_s || t_mid >= sp.shown_to_s)) f = 0;
      truth_on_[s] = f;
      if (sp.scintillation_sigma > 0) {
        std::normal_distribution<double> g(-0.5 * sp.scintillation_sigma * sp.scintillation_sigma,
                                           sp.scintillation_sigma);
        truth_gain_[s] = std::exp(g(rng_));
        f *= truth_gain_[s];
      }
      const double x = sp.x + sp.vx * (t_mid - 1.0) + ox, y = sp.y + sp.vy * (t_mid - 1.0) + oy;
      add_gaussian(x, y, sp.sigma_px, sp.signal_e * f);
    }
    for (const Flicker& fl : flickers) {
      const double ph = std::sin(2 * M_PI * fl.mains_hz * t_mid);
      add_gaussian(fl.x, fl.y, fl.sigma_px, fl.signal_e * ph * ph);
    }
    for (const Edge& e : edges) {
      const double xe = e.x + e.amplitude_px * std::sin(2 * M_PI * e.hz * t_mid) + ox;
      for (int y = 0; y < c_.height; ++y)
        for (int x = 0; x < c_.width; ++x) {
          // Pixel-integrated step: the lit fraction of the pixel right of the edge.
          const double f = std::clamp(x + 0.5 - xe, 0.0, 1.0);
          electrons_[static_cast<std::size_t>(y) * c_.width + x] += e.contrast_e * f;
        }
    }
    if (c_.glint_rate > 0) {
      std::poisson_distribution<int> count(c_.glint_rate);
      std::uniform_real_distribution<double> ux(3, c_.width - 4), uy(3, c_.height - 4);
      for (int g = count(rng_); g > 0; --g) add_gaussian(ux(rng_), uy(rng_), 0.6, c_.glint_e);
    }
    std::normal_distribution<double> normal(0.0, 1.0);
    const double max_dn = (1 << c_.bit_depth) - 1;
    for (std::size_t i = 0; i < pixels_.size(); ++i) {
      double e = electrons_[i];
      if (c_.noise)
        e += std::sqrt(std::max(0.0, e)) * normal(rng_) + c_.read_noise_e * normal(rng_);
      const double dn = std::clamp(std::round(c_.black_dn + c_.dn_per_e * e), 0.0, max_dn);
      pixels_[i] = static_cast<std::uint16_t>(dn);
    }
    source::FrameView v;
    const std::size_t off = static_cast<std::size_t>(window.y) * c_.width + window.x;
    v.pixels = std::span<const std::uint16_t>(pixels_.data() + off, pixels_.size() - off);
    v.width = window.width;
    v.height = window.height;
    v.stride_px = c_.width;
    v.bit_depth = c_.bit_depth;
    v.window = window;
    v.timestamp_ns = t0_ns + static_cast<std::int64_t>(window.y) * c_.line_time_ns;
    v.line_time_ns = c_.line_time_ns;
    v.exposure_ns = static_cast<std::int64_t>(std::llround(c_.exposure_s * 1e9));
    v.sequence = index;
    return v;
  }

  // On fraction of each spot in the last rendered frame.
  const std::vector<double>& truth_on() const { return truth_on_; }
  // Scintillation gain of each spot in the last rendered frame (1 without).
  const std::vector<double>& truth_gain() const { return truth_gain_; }
  const SceneConfig& config() const { return c_; }
  const std::vector<double>& electrons() const { return electrons_; }

  void add_gaussian(double cx, double cy, double sigma, double total_e) {
    if (total_e <= 0) return;
    const int r = static_cast<int>(std::ceil(4 * sigma)) + 1;
    const int x0 = std::max(0, static_cast<int>(cx) - r),
              x1 = std::min(c_.width - 1, static_cast<int>(cx) + r);
    const int y0 = std::max(0, static_cast<int>(cy) - r),
              y1 = std::min(c_.height - 1, static_cast<int>(cy) + r);
    auto cdf = [sigma](double z) { return 0.5 * std::erfc(-z / (sigma * std::sqrt(2.0))); };
    for (int y = y0; y <= y1; ++y) {
      const double gy = cdf(y + 0.5 - cy) - cdf(y - 0.5 - cy);
      for (int x = x0; x <= x1; ++x) {
        const double gx = cdf(x + 0.5 - cx) - cdf(x - 0.5 - cx);
        electrons_[static_cast<std::size_t>(y) * c_.width + x] += total_e * gx * gy;
      }
    }
  }

 private:
  SceneConfig c_;
  const codebook::Codebook& book_;
  std::mt19937_64 rng_;
  std::vector<std::uint16_t> pixels_;
  std::vector<double> electrons_;
  std::vector<double> texture_;
  std::vector<double> truth_on_;
  std::vector<double> truth_gain_;
};

// A camera shaken by the vehicle over a horizon, the motion-compensation tests' scene: 320 x 96,
// 3000 e ground with a smooth texture of +-texture_e, 4000 e more sky above row 40.3, and a 12 Hz
// shake of +-3 px (x) and +-4 px (y): up to ~0.8 px and ~1 px a frame at 300 fps.
inline SceneConfig shaken_horizon(std::uint64_t seed, double texture_e) {
  SceneConfig c;
  c.width = 320;
  c.height = 96;
  c.background_e = 3000;
  c.shake_x_px = 3;
  c.shake_y_px = 4;
  c.horizon_y = 40.3;
  c.sky_extra_e = 4000;
  c.smooth_texture_e = texture_e;
  c.seed = seed;
  return c;
}

// Noise model matching a scene, for the detector and tracker.
struct SceneNoise {
  double dn_per_e, read_noise_dn, black_dn;
};
inline SceneNoise scene_noise(const SceneConfig& c) {
  return {c.dn_per_e, c.read_noise_e * c.dn_per_e, c.black_dn};
}

// Cramer-Rao bound (x) of a pixel-integrated Gaussian spot's centre with unknown amplitude,
// known background: signal_e electrons, background_e per pixel, read noise; in pixels.
inline double spot_crlb_px(double signal_e, double sigma_px, double background_e,
                           double read_noise_e, double cx = 0.3, double cy = 0.2) {
  auto cdf = [sigma_px](double z) { return 0.5 * std::erfc(-z / (sigma_px * std::sqrt(2.0))); };
  auto pdf = [sigma_px](double z) {
    return std::exp(-0.5 * z * z / (sigma_px * sigma_px)) / (sigma_px * std::sqrt(2 * M_PI));
  };
  double f[3][3] = {};
  for (int y = -6; y <= 6; ++y)
    for (int x = -6; x <= 6; ++x) {
      const double gx = cdf(x + 0.5 - cx) - cdf(x - 0.5 - cx);
      const double gy = cdf(y + 0.5 - cy) - cdf(y - 0.5 - cy);
      const double dgx = -(pdf(x + 0.5 - cx) - pdf(x - 0.5 - cx));
      const double dgy = -(pdf(y + 0.5 - cy) - pdf(y - 0.5 - cy));
      const double mu = signal_e * gx * gy;
      const double var = mu + background_e + read_noise_e * read_noise_e;
      const double j[3] = {signal_e * dgx * gy, signal_e * gx * dgy, gx * gy};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) f[a][b] += j[a] * j[b] / var;
    }
  // Invert the 3x3 Fisher matrix; return sqrt of the (0, 0) element.
  const double det = f[0][0] * (f[1][1] * f[2][2] - f[1][2] * f[2][1]) -
                     f[0][1] * (f[1][0] * f[2][2] - f[1][2] * f[2][0]) +
                     f[0][2] * (f[1][0] * f[2][1] - f[1][1] * f[2][0]);
  const double c00 = (f[1][1] * f[2][2] - f[1][2] * f[2][1]) / det;
  return std::sqrt(c00);
}

}  // namespace lps::test
