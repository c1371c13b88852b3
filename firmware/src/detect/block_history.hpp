// The detector's recent past: its 2x2 block sums of the last frames, so that a beacon found late
// is decoded from frames before it was found.
//
// Why: the differencer finds a faint beacon only when its running mean of |dS| has crossed the
// threshold, 15-60 frames after the beacon came into view (default scenario, SNR 9-11 in a 3x3
// aperture), and the decoder then needs a whole code period of the track's own samples: the ID
// came one period after the track's birth. With the block sums of the frames before, a young
// track's first windows start with the levels its beacon had in them, and the first period is
// complete as soon as the beacon has been in view for one.
// Method: a ring of frames, each the view's block sums (the differencer's S, on its stabilised
// reference grid, so a scene point stays in one block while the camera shakes) with the frame's
// timing and where its blocks lie. Levels() reads, for a spot at a pixel of the newest frame, each
// older frame's aperture photometry at block resolution: 2x2 blocks (4x4 pixels) at a corner of
// the block where the spot was then, minus the mean of the same two block rows' two blocks each
// side without their highest and lowest (a ring above and below would mix sky and ground on the
// horizon and flicker as it moves by fractions of a pixel), with its standard deviation from the
// noise model, at the mid-exposure of the spot's row. Where the spot was is extrapolated back
// along its own motion (the tracker's estimate; parallax while driving moves a beacon 5 px in a
// code period) and, as a young track's velocity is often wrong, standing still: of the eight
// candidates (four corners, two paths) the one whose level varies most is where the beacon
// blinks. Where both are wrong its old levels fade and the decode fails.
// Capacity: max_bytes of block sums (at least one frame's view is needed, else nothing is kept);
// the number of frames is that over one frame's blocks, at most max_frames. A larger view, or one
// under half the size the ring is laid out for (a band after full frames), starts the ring afresh.
// Allocation: storage is sized in the constructor; push and levels never allocate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "detect/detector_config.hpp"

namespace lps::detect {

// One old frame's level where a spot is now.
struct HistoryLevel {
  std::int64_t t_ns = 0;  // mid-exposure of the spot's row in that frame
  float level = 0;        // DN: the 2x2-block core minus its rows' background
  float sigma = 0;        // its standard deviation (the noise model), DN
};

class BlockHistory {
 public:
  // Throws std::invalid_argument for a negative max_frames.
  BlockHistory(std::size_t max_bytes, int max_frames, NoiseModel noise);

  // Where one frame's blocks lie and when it was exposed. Block (bx, by) covers pixels 2 bx,
  // 2 bx + 1 (and rows likewise) of the reference grid; image pixel = reference pixel + offset.
  struct Frame {
    int bx0 = 0, by0 = 0, width = 0, height = 0;  // blocks, reference grid
    int offset_x = 0, offset_y = 0;               // pixels
    std::int64_t timestamp_ns = 0, line_time_ns = 0, exposure_ns = 0;
    int window_y = 0;  // the view's first full-sensor row (rolling shutter)
  };

  // Starts a frame and returns where its height rows of width block sums go (row-major, stride
  // width), or nullptr when nothing is kept (no room for one frame of this view).
  std::uint16_t* push(const Frame& frame) noexcept;
  // Forget every frame (a stall, a reset).
  void clear() noexcept { count_ = 0; }
  // The frames' reference grid moved by (kx, ky) blocks (reference = old reference - k).
  void shift_reference(int kx, int ky) noexcept;

  int frames() const noexcept { return count_; }
  int capacity_frames() const noexcept { return slots_; }

  // Where a spot is: at image pixel (x, y) of the newest frame at t_ns, moving across the
  // stabilised grid at (vx, vy) pixels a second (its own motion, beyond the image's).
  struct SpotPath {
    double x = 0, y = 0;
    double vx_px_s = 0, vy_px_s = 0;
    std::int64_t t_ns = 0;
  };
  // The spot's levels in every kept frame exposed before before_ns (oldest first) whose core and
  // side blocks round the spot lie in its view. Returns how many were written to out (at most
  // out.size(), the newest of them).
  int levels(const SpotPath& spot, std::int64_t before_ns,
             std::span<HistoryLevel> out) const noexcept;

 private:
  void lay_out(int blocks) noexcept;
  // Each frame's level of the core at the corner (ox, oy) of the block holding the spot (0: its
  // top-left corner, the core is that block and the ones left of and above it; 1: right,
  // below), oldest first, of the frames before before_ns after the first skip of them.
  template <typename Sink>
  void read(const SpotPath& spot, int ox, int oy, std::int64_t before_ns, int skip,
            Sink&& sink) const noexcept;

  std::vector<std::uint16_t> data_;
  int max_frames_;
  NoiseModel noise_;
  int slot_blocks_ = 0;  // block sums a slot holds
  int slots_ = 0;
  std::vector<Frame> frames_;
  int head_ = 0, count_ = 0;  // ring: head_ is the next slot written
};

}  // namespace lps::detect
