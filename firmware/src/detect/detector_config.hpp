// The detector's sensor noise model and motion-compensation settings, shared by the frame
// differencer and the global motion estimator.
#pragma once

namespace lps::detect {

struct NoiseModel {
  double dn_per_e = 0.1;       // conversion gain at the frame's analogue gain
  double read_noise_dn = 0.3;  // read noise, DN
  double black_level_dn = 0;
};

// Global motion compensation (detect/global_motion.hpp): the image's translation between frames
// is estimated and the differencer keeps its state in stabilised coordinates, so a camera shaken
// by the vehicle's vibration still sees a beacon blink in one place and an edge that moved as no
// modulation.
struct MotionConfig {
  bool enabled = true;
  int search_px = 3;            // shifts searched around the last frame's shift, pixels
  double max_sigma_px = 0.3;    // an axis estimated less certainly than this reports no shift
  double moving_px = 0.3;       // the image moves: a frame shift (or its residual) above this
  int moving_hold_frames = 16;  // the neighbourhood test stays on this long after the last move
};

}  // namespace lps::detect
