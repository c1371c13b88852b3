// Modulation detector: incremental frame differencing -> blobs of modulation (not brightness).
//
// Method: the sensor is binned 2x2 into blocks (sums of four pixels; a beacon spot of sigma
// ~0.5 px lies in one or two blocks, and binning quarters the state memory traffic). Per block we
// keep the previous frame's sum S' and an exponential running mean M of |S - S'| (time constant
// 2^ema_shift frames). Steady light (sun, sky, vegetation) has E|dS| = 0.80 sigma_d, the noise of
// a difference of two frames, which the sensor's Poisson + read noise model gives from the
// block's own brightness: sigma_d^2 = 2 (g (S - 4 black) + 4 r^2) DN^2 with g DN per electron and
// r the read noise in DN. A blinking beacon adds |on - off| at every chip transition (about one
// frame in four for the codebook, runs <= 4 chips). A block is a candidate when M exceeds
// sigma_d (0.80 + k * 0.60 sqrt(a / (2 - a))), the noise mean plus k standard deviations of the
// running mean (a = 2^-ema_shift). The per-block threshold map is refreshed from the brightness on
// a rolling schedule (one block row in 8 per frame, plus every block entering the window), so the
// per-pixel loop is branch-free 16/32-bit integer work the compiler vectorises. Candidates are
// labelled into 8-connected regions row by row (runs + union-find, fixed capacity). Each region
// gives a coarse full-sensor centroid (threshold-subtracted M over its blocks), its peak and SNR;
// the precise centroid is the tracker's job (detect/spot_centroid.hpp on on-minus-off patches).
// Rejection of glints, flicker and edges is by the temporal signature downstream (decode/): here
// they are regions like any other, or too large (max_region_blocks) to be a beacon; optionally
// (reject_one_frame_events) a step that is undone the next frame is taken back from M, since a
// beacon's shortest run is two frames.
// Motion (MotionConfig, on by default): a shaking camera moves every edge of the scene (the
// horizon, shadow edges) by pixels between frames, and each would flicker like a beacon. The
// image's translation between frames is estimated (detect/global_motion.hpp) and the state is
// kept on a stabilised reference grid, image = reference + a whole-pixel offset that follows the
// accumulated motion, so a scene point stays in one block and a beacon keeps blinking in one
// place. The offset is whole pixels, so up to half a pixel (plus the estimate's error) is left;
// while the image moves (a shift above moving_px within the last moving_hold_frames), each block's
// difference is taken against the range of its 3x3 neighbourhood, both ways: |S - clamp(S, min,
// max of the previous frame's S' around it)| and |S' - clamp(S', min, max of this frame's S)|,
// the larger (an edge that moved by less than a block lies within its neighbours' range; a
// beacon turning on exceeds the previous neighbourhood and one turning off the present one). The
// range is widened by an eighth of itself: at a texture's crest the blocks' samples miss the
// peak that a sub-pixel move brings under a block. Detail at the scale of the blocks (periods
// under ~8 px) moving by a fraction of a pixel still differences. The test costs a beacon the
// neighbourhood's noise range, so it is used only while moving. The grid has a 32-block margin
// round the sensor; when the image has moved further, the state is moved back (one copy).
// Readout windows: blocks of the current view that were not in the previous view (on the
// reference grid) start afresh (M = 0, S' = S), so a window change or the image moving past the
// view's edge never produces a burst of false modulation. Assumptions: monochrome or raw values
// where a beacon's 2x2 block sum modulates; bit_depth <= 14. Outputs: span of Region in
// full-sensor pixels of this frame, valid until the next process().
// Allocation: all buffers are sized in the constructor; process() never allocates.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "detect/block_history.hpp"
#include "detect/detector_config.hpp"
#include "detect/global_motion.hpp"
#include "source/frame.hpp"

namespace lps::detect {

struct DifferencerConfig {
  NoiseModel noise;
  int ema_shift = 3;               // running mean over ~2^shift frames (1/8)
  double k_sigma = 8.0;            // threshold: noise mean + k standard deviations of M
  int max_region_blocks = 64;      // larger modulated regions (shadows, whole-scene motion) dropped
  int threshold_refresh_rows = 8;  // a block row's threshold is refreshed every this many frames
  // Take back one-frame events (up, then straight back down: glints) from M. Off by default: on
  // the glints scenario it lifts detection from 0.77 to 0.93, but while driving with a rolling
  // shutter it costs acquisitions (correct ID within 0.5 s 0.67 -> 0.33); see docs/detection.md.
  bool reject_one_frame_events = false;
  MotionConfig motion;  // global motion compensation (on by default)
  // The last frames' block sums kept for the tracker (detect/block_history.hpp): a beacon found
  // late is decoded from the frames before it was found. 10 MiB holds the 144 frames of two
  // code periods (at 2 frames a chip) of the default 1456x96 band (lpsd's RSS grows by 10 MiB a
  // camera), 13 full 1456x1088 frames (which cannot decode 300-fps beacons anyway). With 8 MiB
  // (117 frames) the default pass's faintest beacon took 0.83 s instead of 0.47. 0: none.
  std::size_t history_bytes = std::size_t{10} << 20;
  int history_frames = 144;  // at most this many frames (two code periods and a few)
};

// How the image moved this frame relative to the previous one (content at p then is at p + d
// now): the estimate (a shift and a small rotation, so the displacement depends on the pixel),
// and the whole pixels by which the differencer moved its stabilised grid. The tracker moves its
// tracks by dx_at / dy_at.
struct ImageShift {
  double dx_px = 0, dy_px = 0;  // at (centre_x_px, centre_y_px)
  double rotation_rad = 0;      // about that point
  double centre_x_px = 0, centre_y_px = 0;
  int whole_dx_px = 0, whole_dy_px = 0;

  // The displacement of the content at full-sensor pixel (x, y), small-angle rotation.
  double dx_at(double, double y) const { return dx_px - rotation_rad * (y - centre_y_px); }
  double dy_at(double x, double) const { return dy_px + rotation_rad * (x - centre_x_px); }
  bool zero() const { return dx_px == 0 && dy_px == 0 && rotation_rad == 0; }
};

// One connected region of modulation, full-sensor pixel coordinates.
struct Region {
  double x = 0, y = 0;         // coarse centroid of the modulation, pixels
  int peak_x = 0, peak_y = 0;  // top-left pixel of the peak block
  float peak_snr = 0;          // peak M / sigma_d of that block
  float amplitude_dn = 0;      // peak M (mean |difference| of the block sum), DN
  int blocks = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // bounding box, pixels, inclusive
};

struct DifferencerStats {
  int candidate_blocks = 0;
  int regions = 0;
  int rejected_large = 0;
  bool overflow = false;            // runs or regions beyond capacity were dropped this frame
  bool reinitialised = false;       // some blocks started afresh (first frame or window change)
  FrameMotion motion;               // this frame's global motion estimate (motion compensation on)
  bool neighbourhood_test = false;  // the image is moving: differences were taken against the
                                    // 3x3 block neighbourhood's range
};

class FrameDifferencer {
 public:
  static constexpr int kMaxRuns = 16384;
  static constexpr int kMaxRegions = 1024;  // a glint storm at noon fills a few hundred

  // Sizes every buffer for a full_width x full_height sensor. Throws std::invalid_argument for a
  // bad size, bit depth or configuration.
  FrameDifferencer(int full_width, int full_height, int bit_depth, DifferencerConfig config);

  // Updates the state with one frame and returns its regions (valid until the next call).
  // A frame that does not fit the sensor returns no regions and sets stats().overflow.
  std::span<const Region> process(const source::FrameView& frame) noexcept;

  const DifferencerStats& stats() const { return stats_; }
  // This frame's image motion (zero with motion compensation off).
  const ImageShift& shift() const { return shift_; }
  const DifferencerConfig& config() const { return config_; }
  // The block sums of the last frames, this one the newest (config().history_bytes).
  const BlockHistory& history() const { return history_; }
  // Forget all history (e.g. after a stall): the next frame starts afresh everywhere.
  void reset() {
    have_previous_ = false;
    motion_.reset();
    history_.clear();
  }

  // Block-level state for tests and tools: the running mean |dS| and threshold, DN.
  double modulation_dn(int px, int py) const;
  double threshold_dn(int px, int py) const;

 private:
  void build_threshold_lut();
  // Block (bx, by) of the stabilised reference grid: storage index, and the view pixel of its
  // top-left corner.
  double block_dn(const std::vector<std::uint32_t>& v, int px, int py) const;
  std::size_t index(int bx, int by) const {
    return static_cast<std::size_t>(by + kMargin) * stride_ +
           static_cast<std::size_t>(bx + kMargin);
  }
  void update_span(const source::FrameView& f, int by, int bx0, int bx1, bool init,
                   bool refresh) noexcept;
  void sum_span(const source::FrameView& f, int by, int bx0, int bx1) noexcept;
  void neighbourhood_span(int by, int bx0, int bx1, int oy0, int oy1, bool refresh) noexcept;
  void track_motion(const source::FrameView& f) noexcept;
  void recentre(int kx, int ky) noexcept;
  void label(int by0, int by1, int bx0, int bx1) noexcept;
  void keep_history(const source::FrameView& f, int by0, int by1, int bx0, int bx1) noexcept;

  int full_w_, full_h_, bit_depth_;
  DifferencerConfig config_;
  int blocks_w_, blocks_h_;
  // The reference grid extends kMargin blocks beyond the sensor on every side, so the image can
  // move that far before the state is moved back (recentre).
  static constexpr int kMargin = 32;
  std::size_t stride_ = 0;  // blocks per storage row
  int storage_h_ = 0;
  static constexpr int kFracBits = 8;     // fixed-point fraction bits of M
  float noise_mean_fraction_;             // noise mean of M as a fraction of the threshold
  std::vector<std::uint16_t> prev_;       // S' per block
  std::vector<std::int16_t> last_diff_;   // S' - S'' per block (one-frame events)
  std::vector<std::uint32_t> mean_abs_;   // M per block, fixed point (kFracBits)
  std::vector<std::uint32_t> threshold_;  // per block, same units as M
  std::vector<std::uint32_t> lut_;        // block sum -> threshold
  std::vector<float> lut_sigma_;          // block sum -> sigma_d
  std::vector<std::uint8_t> row_hit_;     // block row has a candidate (storage rows)
  std::vector<std::uint16_t> cur_;        // this frame's S (neighbourhood test)
  std::vector<std::uint16_t> scratch_;    // 4 rows: vertical min / max of S' and S (+2 edges)
  GlobalMotion motion_;
  BlockHistory history_;
  double motion_x_ = 0, motion_y_ = 0;  // accumulated image motion, pixels
  int offset_x_ = 0, offset_y_ = 0;     // whole pixels: image = reference + offset
  int anchor_x_ = 0, anchor_y_ = 0;     // offset - round(accumulated motion): recentring
  int moving_frames_ = 0;               // neighbourhood test on while > 0
  double last_dx_ = 0, last_dy_ = 0;    // the last frame's applied shift (extrapolation)
  bool extrapolated_x_ = false, extrapolated_y_ = false;
  ImageShift shift_;
  bool have_previous_ = false;
  source::Window previous_blocks_;  // in reference block coordinates
  std::uint64_t frame_count_ = 0;

  struct Run {
    int row, x0, x1;  // block coordinates, inclusive
    int parent;
  };
  std::vector<Run> runs_;
  int run_count_ = 0;
  struct Acc {
    double w, wx, wy;
    int blocks, peak_bx, peak_by, bx0, by0, bx1, by1;
    std::uint32_t peak_m;
  };
  std::vector<Acc> acc_;
  std::vector<int> root_to_acc_;
  std::vector<Region> regions_;
  int region_count_ = 0;
  DifferencerStats stats_;
};

}  // namespace lps::detect
