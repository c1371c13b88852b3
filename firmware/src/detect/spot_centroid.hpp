// Sub-pixel centroid of one modulation spot: a pixel-integrated Gaussian fitted to a patch.
//
// Method: weighted least squares (Gauss-Newton, up to 10 steps) of the model
//   mu(u, v) = A [Phi((u + 1/2 - x) / s) - Phi((u - 1/2 - x) / s)] [same in v, y]
// to a background-subtracted patch (on-state minus the off-state background: the modulation
// amplitude, not the brightness), weights 1 / (background variance + shot noise of the model).
// With that noise model this is the maximum-likelihood estimate under a Gaussian approximation of
// Poisson + read noise, so its variance approaches the Cramer-Rao bound (Winick 1986; the fit is
// what makes a spot of sigma ~0.5 px, mostly in one pixel, free of the pixel-locking bias of a
// plain weighted centroid). The PSF width s is either fixed (the optics' value) or fitted too.
// Assumptions: one spot in the patch, roughly Gaussian, background already subtracted.
// Outputs: x, y in the patch's pixel coordinates (centre of its top-left pixel = (0, 0)), the
// amplitude A (DN summed over the spot), s, the fit's own standard deviations, and its chi-square
// per degree of freedom (about 1 when one spot and the noise model explain the patch).
#pragma once

#include <optional>
#include <span>

namespace lps::detect {

struct SpotFitConfig {
  double psf_sigma_px = 0.48;  // start value, and the value when !fit_sigma
  bool fit_sigma = false;
  double dn_per_e = 0.1;  // shot noise of the spot itself: var = dn_per_e * signal_dn
  int max_iterations = 10;
};

struct SpotFit {
  double x = 0, y = 0;      // patch pixel coordinates
  double amplitude_dn = 0;  // integrated spot signal
  double sigma_psf_px = 0;
  double sigma_x_px = 0, sigma_y_px = 0;  // standard deviations of x, y from the fit's information
  double sigma_amplitude_dn = 0;          // and of the amplitude (amplitude / this = the SNR)
  double chi2_per_dof = 0;                // weighted residual per degree of freedom (~1: one spot)
  int iterations = 0;
};

// patch: size x size values, row-major (non-finite values, e.g. saturated pixels, are skipped);
// (x0, y0): start position in patch coordinates; background_var_dn2: noise variance of one
// background-subtracted pixel. Returns nullopt when the fit does not converge inside the patch or
// the amplitude is not positive. Allocation-free.
std::optional<SpotFit> fit_spot(std::span<const float> patch, int size, double x0, double y0,
                                double background_var_dn2, const SpotFitConfig& config) noexcept;

// Two spots in one patch: the first of the PSF's width (config.psf_sigma_px; config.fit_sigma
// is ignored), the second of its own (fitted, 0.25-2 px): the beacon and a light beside it, e.g.
// a leaf glint, that one spot cannot explain and that lies too close to the spot's core to be
// left out.
// The first spot starts at (x0, y0), the second at (x1, y1). Its sigmas come from the joint
// information, so the second spot's correlation with the first is in them. Returns nullopt when
// the fit does not converge inside the patch, an amplitude is not positive, or the two spots
// come within 1 px of each other (then they are not told apart). Allocation-free.
struct SpotPairFit {
  SpotFit spot;  // the first spot; chi2_per_dof is of the two-spot model
  double x2 = 0, y2 = 0, amplitude2_dn = 0, sigma2_psf_px = 0;
};
std::optional<SpotPairFit> fit_spot_pair(std::span<const float> patch, int size, double x0,
                                         double y0, double x1, double y1, double background_var_dn2,
                                         const SpotFitConfig& config) noexcept;

}  // namespace lps::detect
