// Readout-window controller: horizontal band around identified beacons, full frames otherwise.
#include "decode/window_controller.hpp"

#include <algorithm>
#include <stdexcept>

namespace lps::decode {

WindowController::WindowController(int full_width, int full_height, WindowControllerConfig config)
    : full_w_(full_width), full_h_(full_height), config_(config) {
  if (full_width < 1 || full_height < 1) throw std::invalid_argument("bad sensor size");
  if (config.row_align < 1 || config.min_height < 1 || config.margin_px < 0 ||
      config.max_band_height < config.min_height || config.lost_frames < 1 ||
      config.rescan_frames < 0 || config.rescan_length < 0 || config.min_identified < 1 ||
      config.probe_frames < 0 || config.probe_min_age < 1 || config.probe_cooldown_frames < 0)
    throw std::invalid_argument("inconsistent window controller configuration");
  current_ = full();
  cooldown_.assign(static_cast<std::size_t>(full_height / kBucketRows + 1), 0);
}

// The band to probe: min_height rows centred on the candidate (an unidentified track old enough
// to have blinked like a beacon, in rows not on cooldown) with the most candidates within half
// a band of it; an empty window when there is none.
source::Window WindowController::probe_band(std::span<const TrackState> tracks) const noexcept {
  const int half = config_.min_height / 2;
  int best_count = 0;
  double best_y = 0;
  for (const TrackState& c : tracks) {
    if (c.identified || c.age_frames < config_.probe_min_age) continue;
    const int bucket = std::clamp(static_cast<int>(c.y), 0, full_h_ - 1) / kBucketRows;
    if (cooldown_[static_cast<std::size_t>(bucket)] > 0) continue;
    int count = 0;
    double sum = 0;
    for (const TrackState& o : tracks) {
      if (o.identified || o.age_frames < config_.probe_min_age || std::abs(o.y - c.y) > half)
        continue;
      ++count;
      sum += o.y;
    }
    if (count > best_count) {
      best_count = count;
      best_y = sum / count;
    }
  }
  if (best_count == 0) return {};
  const int a = config_.row_align;
  const int height = ((config_.min_height + a - 1) / a) * a;
  int y0 = static_cast<int>(best_y) - height / 2;
  y0 = std::clamp((y0 / a) * a, 0, std::max(0, full_h_ - height));
  return {0, y0, full_w_, std::min(height, full_h_)};
}

source::Window WindowController::update(std::span<const TrackState> tracks) noexcept {
  double lo = 0, hi = 0;
  int n = 0;
  for (const TrackState& t : tracks) {
    if (!t.identified) continue;
    lo = n == 0 ? t.y : std::min(lo, t.y);
    hi = n == 0 ? t.y : std::max(hi, t.y);
    ++n;
  }
  for (int& c : cooldown_) c = c > 0 ? c - 1 : 0;
  if (rescan_left_ > 0) {
    --rescan_left_;
    current_ = full();
    return current_;
  }
  if (n < config_.min_identified) {
    if (probe_left_ > 0) {
      // Probing: hold the band; when it ends with nothing identified, its rows cool down.
      if (--probe_left_ == 0) {
        const int b1 = (current_.y + current_.height - 1) / kBucketRows;
        for (int b = current_.y / kBucketRows; b <= b1; ++b)
          cooldown_[static_cast<std::size_t>(b)] = config_.probe_cooldown_frames;
        current_ = full();
        frames_without_ = 0;
      }
      return current_;
    }
    if (++frames_without_ >= config_.lost_frames) {
      current_ = full();
      frames_windowed_ = 0;
    }
    if (!windowed() && config_.probe_frames > 0) {
      const source::Window band = probe_band(tracks);
      if (band.height > 0) {
        current_ = band;
        probe_left_ = config_.probe_frames;
      }
    }
    return current_;
  }
  frames_without_ = 0;
  probe_left_ = 0;
  if (windowed() && config_.rescan_frames > 0 && ++frames_windowed_ >= config_.rescan_frames) {
    frames_windowed_ = 0;
    rescan_left_ = config_.rescan_length;
    current_ = full();
    return current_;
  }
  const int a = config_.row_align;
  int y0 = static_cast<int>(lo) - config_.margin_px;
  int y1 = static_cast<int>(hi) + 1 + config_.margin_px;  // exclusive
  y0 = std::max(0, (y0 / a) * a);
  y1 = std::min(full_h_, ((y1 + a - 1) / a) * a);
  if (y1 - y0 < config_.min_height) {
    const int grow = config_.min_height - (y1 - y0);
    y0 = std::max(0, y0 - (grow / 2 / a) * a);
    y1 = std::min(full_h_, y0 + ((config_.min_height + a - 1) / a) * a);
    y0 = std::max(0, y1 - ((config_.min_height + a - 1) / a) * a);
  }
  if (y1 - y0 > config_.max_band_height) {
    current_ = full();
    return current_;
  }
  const source::Window want{0, y0, full_w_, y1 - y0};
  if (!windowed()) {
    current_ = want;
    return current_;
  }
  // Hysteresis: keep the band while every beacon is well inside it and it is not much too tall.
  const bool near_edge =
      lo < current_.y + config_.edge_px || hi > current_.y + current_.height - 1 - config_.edge_px;
  const bool too_tall = current_.height - want.height > config_.shrink_px;
  if (near_edge || too_tall) current_ = want;
  return current_;
}

}  // namespace lps::decode
