// Global image motion between consecutive frames, from integral projections of the gradient.
//
// Method: each frame's column profile (the sum over the view's rows of the horizontal gradient's
// magnitude |I(x + 1, y) - I(x, y)|) and row profile (the sum over the columns of the vertical
// gradient's magnitude) are compared with the previous frame's. Gradient magnitudes, not
// intensities: a horizontal edge (the horizon) has no horizontal gradient, so moving it up or
// down leaves the column profile as it was, where an intensity profile would see every column
// change and mistake part of it for a horizontal shift; likewise for the rows. For each integer
// shift s within search_px of the last frame's shift (the image's motion changes little from one
// frame to the next, and a periodic scene, crop rows, has other minima a period away) the
// mean-removed squared difference of P(x) and Q(x - s)
// over their overlap is taken (mean removal makes it blind to a uniform brightness change; a best
// shift on the range's edge, a jolt beyond it, repeats the search over twice the range); the
// best must lie 6 standard deviations of a cost below the median cost (a featureless profile has
// shallow dips anywhere), and a parabola through the three values around the best shift gives the
// sub-pixel part. Its standard deviation is sqrt(r / C): r the residual per sample left at the best
// shift (sensor noise and everything else that changed, as bad as noise for the shift), C the
// curvature of the summed squared difference. An axis less certain than max_sigma_px (a featureless
// scene along it: a flat field under a horizontal horizon has no x information) reports no shift on
// that axis, which is also the axis along which motion does not change the image. The vehicle's
// body vibration turns the camera by a few tenths of a degree: over a 1-2 degree field of a readout
// band that is a translation to a small fraction of a pixel, plus the roll: 0.1 deg of roll moves
// the ends of a 1456-pixel band by +-1.3 px, so the rotation is estimated from the vertical
// shifts of the view's left and right halves (FrameMotion::rotation_rad).
// Blinking beacons, glints and flicker are spikes in a profile: mostly they add to the residual,
// not to the curvature; but two spikes that happen to lie s apart in consecutive frames make a
// false minimum at s, so the left and right halves of the view must each find the same shift on
// their own (within 2 px or 3 sigma: roll moves the halves apart), which a chance alignment does
// not. Over a featureless axis (no estimate in the last frame) bright glints are the largest
// things in the profile and pairs of them can line up in both halves: a shift of 1.5 px or more
// there, the camera still for moving_hold_frames before it, must also be found between the frame
// and the one before last, which has no glints at those places (the glints scenario's 3 px false
// shift of a still camera). Assumptions: the view keeps its size between the two frames
// (otherwise no estimate). Allocation: buffers sized at construction; update() does not allocate.
#pragma once

#include <cstdint>
#include <vector>

#include "detect/detector_config.hpp"
#include "source/frame.hpp"

namespace lps::detect {

// One axis' estimate.
struct AxisMotion {
  double shift_px = 0;   // image content moved by this many pixels since the previous frame
  double sigma_px = 0;   // its standard deviation (infinity when unobservable)
  bool valid = false;    // observable and inside the search range
  bool at_edge = false;  // not valid: the best shift lay on the searched range's edge
};

struct FrameMotion {
  AxisMotion x, y;  // at the view's centre
  // The image's rotation (radians, positive from +x towards +y: the camera rolled) from the
  // vertical shifts of the left and right halves; valid when both were estimated.
  double rotation_rad = 0;
  bool rotation_valid = false;
  double centre_x_px = 0, centre_y_px = 0;  // full-sensor pixel the rotation turns about
  bool estimated = false;  // false: first frame, a window change, or motion estimation off
};

class GlobalMotion {
 public:
  // Sized for a full_width x full_height sensor.
  GlobalMotion(int full_width, int full_height, int bit_depth, MotionConfig config);

  // The motion of this frame's content relative to the previous frame's. Never allocates.
  FrameMotion update(const source::FrameView& frame) noexcept;
  void reset() {
    have_previous_ = have_before_previous_ = false;
    predicted_x_ = predicted_y_ = 0;
    still_frames_ = 0;
  }

 private:
  static constexpr int kMaxCandidates = 65;  // shifts searched: search_px <= 32
  struct Profile {
    const std::uint32_t* p;  // n bins
    int n;
    int begin;               // full-sensor coordinate of bin 0
    double samples_per_bin;  // pixels summed in a bin
  };
  struct ProfileSet {
    std::uint32_t* col_all = nullptr;
    std::uint32_t *row_all = nullptr, *row_a = nullptr, *row_b = nullptr;  // a, b: left, right
  };
  AxisMotion estimate(const std::uint32_t* p, const std::uint32_t* q, int n, int begin_p,
                      int begin_q, int s_lo, int s_hi, double samples_per_bin) const noexcept;
  // older: the profile of the frame before last (nullptr: none, or another window); last_valid:
  // the last frame had an estimate on this axis.
  AxisMotion estimate_axis(const Profile& now, const Profile& before, const Profile* older,
                           bool last_valid, const Profile (&now_halves)[2],
                           const Profile (&before_halves)[2], double samples_per_bin, int predicted,
                           AxisMotion (&halves)[2]) const noexcept;

  int full_w_, full_h_, bit_depth_;
  MotionConfig config_;
  std::vector<std::uint32_t> storage_;
  ProfileSet profiles_[3];
  int current_ = 0;  // profiles_[current_] is filled by this frame, the next two are older
  source::Window previous_, before_previous_;
  bool have_previous_ = false;
  bool have_before_previous_ = false;  // and the frame before it had the same window size
  bool last_x_valid_ = false, last_y_valid_ = false;  // the last frame had an estimate
  int still_frames_ = 0;                   // frames since either axis last moved > moving_px
  int predicted_x_ = 0, predicted_y_ = 0;  // the last frame's shift, whole pixels
};

}  // namespace lps::detect
