// Sub-pixel spot centroid: Gauss-Newton fit of a pixel-integrated Gaussian to a patch.
#include "detect/spot_centroid.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Dense>

namespace lps::detect {

namespace {

constexpr int kMaxSize = 15;
constexpr double kInvSqrt2 = 0.70710678118654752;
constexpr double kInvSqrt2Pi = 0.39894228040143268;

double big_phi(double z) { return 0.5 * std::erfc(-z * kInvSqrt2); }
double small_phi(double z) { return kInvSqrt2Pi * std::exp(-0.5 * z * z); }

// Per axis: pixel integral g, d g / d centre, d g / d s.
struct Axis {
  std::array<double, kMaxSize> g{}, dc{}, ds{};
};

void axis_terms(int size, double c, double s, Axis* out) {
  for (int u = 0; u < size; ++u) {
    const double ap = (u + 0.5 - c) / s, am = (u - 0.5 - c) / s;
    const double pp = small_phi(ap), pm = small_phi(am);
    out->g[u] = big_phi(ap) - big_phi(am);
    out->dc[u] = -(pp - pm) / s;
    out->ds[u] = -(pp * ap - pm * am) / s;
  }
}

// The weighted residual per degree of freedom of a model mu(u, v) of the patch (parameters:
// np), non-finite pixels skipped.
template <class Model>
double chi2_per_dof(std::span<const float> patch, int size, int np, double var_floor,
                    double dn_per_e, const Model& mu_at) {
  double chi2 = 0;
  int n = 0;
  for (int v = 0; v < size; ++v) {
    for (int u = 0; u < size; ++u) {
      const float value = patch[static_cast<std::size_t>(v * size + u)];
      if (!std::isfinite(value)) continue;
      const double mu = mu_at(u, v);
      const double r = value - mu;
      chi2 += r * r / (var_floor + dn_per_e * std::max(0.0, mu));
      ++n;
    }
  }
  return n > np ? chi2 / (n - np) : 0.0;
}

}  // namespace

std::optional<SpotFit> fit_spot(std::span<const float> patch, int size, double x0, double y0,
                                double background_var_dn2, const SpotFitConfig& config) noexcept {
  if (size < 3 || size > kMaxSize || patch.size() < static_cast<std::size_t>(size * size))
    return std::nullopt;
  const double var_floor = std::max(background_var_dn2, 1e-6);
  double x = x0, y = y0, s = config.psf_sigma_px;
  double amp = 0;
  for (int i = 0; i < size * size; ++i) {
    const float value = patch[static_cast<std::size_t>(i)];
    if (std::isfinite(value)) amp += std::max(0.0f, value);
  }
  if (!(amp > 0)) return std::nullopt;
  const int np = config.fit_sigma ? 4 : 3;
  Axis ax, ay;
  Eigen::Matrix4d info = Eigen::Matrix4d::Zero();
  SpotFit fit;
  for (int it = 0; it < config.max_iterations; ++it) {
    axis_terms(size, x, s, &ax);
    axis_terms(size, y, s, &ay);
    Eigen::Matrix4d h = Eigen::Matrix4d::Zero();
    Eigen::Vector4d b = Eigen::Vector4d::Zero();
    for (int v = 0; v < size; ++v) {
      for (int u = 0; u < size; ++u) {
        const double gxy = ax.g[u] * ay.g[v];
        const double mu = amp * gxy;
        const float value = patch[static_cast<std::size_t>(v * size + u)];
        if (!std::isfinite(value)) continue;  // a saturated or defective pixel: no information
        const double r = value - mu;
        const double wgt = 1.0 / (var_floor + config.dn_per_e * std::max(0.0, mu));
        const Eigen::Vector4d j(amp * ax.dc[u] * ay.g[v], amp * ax.g[u] * ay.dc[v], gxy,
                                amp * (ax.ds[u] * ay.g[v] + ax.g[u] * ay.ds[v]));
        h.noalias() += wgt * j * j.transpose();
        b.noalias() += wgt * r * j;
      }
    }
    info = h;
    Eigen::Vector4d step = Eigen::Vector4d::Zero();
    if (np == 4) {
      step = h.ldlt().solve(b);
    } else {
      step.head<3>() = h.topLeftCorner<3, 3>().ldlt().solve(b.head<3>());
    }
    if (!step.allFinite()) return std::nullopt;
    // Damp steps larger than a pixel (a poor start far from the spot).
    const double len = std::hypot(step[0], step[1]);
    const double scale = len > 1.0 ? 1.0 / len : 1.0;
    x += scale * step[0];
    y += scale * step[1];
    amp += scale * step[2];
    if (np == 4) s = std::clamp(s + scale * step[3], 0.25, 3.0);
    fit.iterations = it + 1;
    if (!(amp > 0) || x < -0.5 || y < -0.5 || x > size - 0.5 || y > size - 0.5) return std::nullopt;
    if (len < 1e-4) break;
  }
  Eigen::Matrix4d cov = Eigen::Matrix4d::Zero();
  if (np == 4) {
    cov = info.inverse();
  } else {
    cov.topLeftCorner<3, 3>() = info.topLeftCorner<3, 3>().inverse();
  }
  if (!(cov(0, 0) > 0) || !(cov(1, 1) > 0)) return std::nullopt;
  // How well one spot explains the patch: a glint beside it, or a second light, does not.
  axis_terms(size, x, s, &ax);
  axis_terms(size, y, s, &ay);
  fit.chi2_per_dof = chi2_per_dof(patch, size, np, var_floor, config.dn_per_e,
                                  [&](int u, int v) { return amp * ax.g[u] * ay.g[v]; });
  fit.x = x;
  fit.y = y;
  fit.amplitude_dn = amp;
  fit.sigma_psf_px = s;
  fit.sigma_x_px = std::sqrt(cov(0, 0));
  fit.sigma_y_px = std::sqrt(cov(1, 1));
  fit.sigma_amplitude_dn = std::sqrt(std::max(0.0, cov(2, 2)));
  return fit;
}

std::optional<SpotPairFit> fit_spot_pair(std::span<const float> patch, int size, double x0,
                                         double y0, double x1, double y1, double background_var_dn2,
                                         const SpotFitConfig& config) noexcept {
  if (size < 3 || size > kMaxSize || patch.size() < static_cast<std::size_t>(size * size))
    return std::nullopt;
  const double var_floor = std::max(background_var_dn2, 1e-6);
  const double s = config.psf_sigma_px;
  using Vector7d = Eigen::Matrix<double, 7, 1>;
  using Matrix7d = Eigen::Matrix<double, 7, 7>;
  // Start amplitudes: each spot's brightest pixel over its PSF's peak fraction.
  auto peak = [&](double cx, double cy) {
    const int u = std::clamp(static_cast<int>(std::lround(cx)), 0, size - 1);
    const int v = std::clamp(static_cast<int>(std::lround(cy)), 0, size - 1);
    const float value = patch[static_cast<std::size_t>(v * size + u)];
    Axis gx, gy;
    axis_terms(size, cx, s, &gx);
    axis_terms(size, cy, s, &gy);
    const double g = gx.g[static_cast<std::size_t>(u)] * gy.g[static_cast<std::size_t>(v)];
    return std::isfinite(value) && g > 0 ? std::max(0.0, static_cast<double>(value)) / g : 0.0;
  };
  // x0, y0, a0, x1, y1, a1, s1: the first spot has the PSF's width, the second its own.
  Vector7d p;
  p << x0, y0, peak(x0, y0), x1, y1, peak(x1, y1), s;
  if (!(p[2] > 0) || !(p[5] > 0)) return std::nullopt;
  Axis ax0, ay0, ax1, ay1;
  Matrix7d info = Matrix7d::Zero();
  SpotPairFit fit;
  auto terms = [&] {
    axis_terms(size, p[0], s, &ax0);
    axis_terms(size, p[1], s, &ay0);
    axis_terms(size, p[3], p[6], &ax1);
    axis_terms(size, p[4], p[6], &ay1);
  };
  auto model = [&](std::size_t u, std::size_t v) {
    return p[2] * ax0.g[u] * ay0.g[v] + p[5] * ax1.g[u] * ay1.g[v];
  };
  for (int it = 0; it < config.max_iterations; ++it) {
    terms();
    Matrix7d h = Matrix7d::Zero();
    Vector7d b = Vector7d::Zero();
    for (int v = 0; v < size; ++v) {
      for (int u = 0; u < size; ++u) {
        const float value = patch[static_cast<std::size_t>(v * size + u)];
        if (!std::isfinite(value)) continue;
        const auto ku = static_cast<std::size_t>(u), kv = static_cast<std::size_t>(v);
        const double mu = model(ku, kv);
        const double r = value - mu;
        const double wgt = 1.0 / (var_floor + config.dn_per_e * std::max(0.0, mu));
        Vector7d j;
        j << p[2] * ax0.dc[ku] * ay0.g[kv], p[2] * ax0.g[ku] * ay0.dc[kv], ax0.g[ku] * ay0.g[kv],
            p[5] * ax1.dc[ku] * ay1.g[kv], p[5] * ax1.g[ku] * ay1.dc[kv], ax1.g[ku] * ay1.g[kv],
            p[5] * (ax1.ds[ku] * ay1.g[kv] + ax1.g[ku] * ay1.ds[kv]);
        h.noalias() += wgt * j * j.transpose();
        b.noalias() += wgt * r * j;
      }
    }
    info = h;
    const Vector7d step = h.ldlt().solve(b);
    if (!step.allFinite()) return std::nullopt;
    // Damp steps larger than a pixel, per spot.
    const double len = std::max(std::hypot(step[0], step[1]), std::hypot(step[3], step[4]));
    p += (len > 1.0 ? 1.0 / len : 1.0) * step;
    p[6] = std::clamp(p[6], 0.25, 2.0);
    fit.spot.iterations = it + 1;
    for (const int k : {0, 3}) {
      if (!(p[k + 2] > 0) || p[k] < -0.5 || p[k + 1] < -0.5 || p[k] > size - 0.5 ||
          p[k + 1] > size - 0.5)
        return std::nullopt;
    }
    if (std::hypot(p[0] - p[3], p[1] - p[4]) < 1.0) return std::nullopt;
    if (len < 1e-4) break;
  }
  const Matrix7d cov = info.inverse();
  if (!cov.allFinite() || !(cov(0, 0) > 0) || !(cov(1, 1) > 0)) return std::nullopt;
  terms();
  fit.spot.chi2_per_dof =
      chi2_per_dof(patch, size, 7, var_floor, config.dn_per_e, [&](int u, int v) {
        return model(static_cast<std::size_t>(u), static_cast<std::size_t>(v));
      });
  fit.spot.x = p[0];
  fit.spot.y = p[1];
  fit.spot.amplitude_dn = p[2];
  fit.spot.sigma_psf_px = s;
  fit.spot.sigma_x_px = std::sqrt(cov(0, 0));
  fit.spot.sigma_y_px = std::sqrt(cov(1, 1));
  fit.spot.sigma_amplitude_dn = std::sqrt(std::max(0.0, cov(2, 2)));
  fit.x2 = p[3];
  fit.y2 = p[4];
  fit.amplitude2_dn = p[5];
  fit.sigma2_psf_px = p[6];
  return fit;
}

}  // namespace lps::detect
