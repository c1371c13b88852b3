// Readout-window controller: which sensor window to read, from the identified tracks.
//
// Method: once at least min_identified beacons are identified, the window is the smallest
// full-width horizontal band covering them plus margin_px above and below (the sensor's crop is
// by rows: rows, not columns, set the frame rate, as on the IMX296), rounded out to row_align and
// at least min_height rows; only when that band is at most max_band_height rows (the beacons lie
// near the horizon) — otherwise full frames. Hysteresis keeps it from chattering: the band is
// re-requested only when a beacon comes within edge_px of its edge or the band could shrink by
// more than shrink_px. When no identified beacon has been seen for lost_frames frames, or every
// rescan_frames frames for rescan_length frames (so beacons outside the band are found), it asks
// for the full sensor. Search: a full frame of a 1456x1088 sensor reads in 16.8 ms (60 fps), under
// one chip of a 300 fps code, so nothing decodes there; but a beacon's modulation is still seen
// (each frame samples a chip at random) and its track lives past its probation. In full frames
// the controller therefore probes: a band of min_height rows around the rows where most such
// unidentified tracks (age >= probe_min_age) lie, for probe_frames frames (more than a code
// period at the band's rate); a beacon identified there gives the normal band, a probe that
// identifies nothing puts its rows on a probe_cooldown_frames cooldown and returns to full frames
// to try the next rows. Pure logic: no I/O; storage sized at construction, update() does not
// allocate; the caller passes the request on to FrameSource::request_window. Outputs: the window
// wanted now.
#pragma once

#include <optional>
#include <span>
#include <vector>

#include "decode/beacon_tracker.hpp"
#include "source/frame.hpp"

namespace lps::decode {

struct WindowControllerConfig {
  int margin_px = 24;
  int min_height = 96;
  int max_band_height = 256;
  int row_align = 4;
  int edge_px = 8;
  int shrink_px = 48;
  int min_identified = 1;
  int lost_frames = 30;
  int rescan_frames = 1500;  // 5 s at 300 fps; 0 disables the periodic full-frame rescan
  int rescan_length = 90;    // > one code period at 300 fps, so new beacons can be decoded
  // Search from full frames (0 disables): probe bands around unidentified modulation.
  int probe_frames = 120;           // frames a probe band is held (0.4 s at 300 fps)
  int probe_min_age = 12;           // an unidentified track this old is a candidate
  int probe_cooldown_frames = 600;  // rows a probe found nothing in wait this long
};

class WindowController {
 public:
  // Throws std::invalid_argument for a bad sensor size or configuration.
  WindowController(int full_width, int full_height, WindowControllerConfig config = {});

  // One frame's tracks (identified ones count). Returns the window wanted from now on.
  source::Window update(std::span<const TrackState> tracks) noexcept;

  source::Window current() const { return current_; }
  bool probing() const { return probe_left_ > 0; }
  source::Window full() const { return {0, 0, full_w_, full_h_}; }
  bool windowed() const { return !(current_ == full()); }

 private:
  int full_w_, full_h_;
  WindowControllerConfig config_;
  source::Window current_;
  int frames_without_ = 0;
  int frames_windowed_ = 0;
  int rescan_left_ = 0;
  // Search: frames left in the current probe, and each row bucket's cooldown (frames).
  static constexpr int kBucketRows = 32;
  int probe_left_ = 0;
  std::vector<int> cooldown_;
  source::Window probe_band(std::span<const TrackState> tracks) const noexcept;
};

}  // namespace lps::decode
