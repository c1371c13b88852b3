// The detector's recent block sums: a ring of frames and block-resolution aperture photometry.
#include "detect/block_history.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace lps::detect {

BlockHistory::BlockHistory(std::size_t max_bytes, int max_frames, NoiseModel noise)
    : max_frames_(max_frames), noise_(noise) {
  if (max_frames < 0) throw std::invalid_argument("history max_frames must be >= 0");
  data_.assign(max_bytes / sizeof(std::uint16_t), 0);
  frames_.resize(static_cast<std::size_t>(max_frames));
}

void BlockHistory::lay_out(int blocks) noexcept {
  slot_blocks_ = blocks;
  slots_ =
      blocks > 0
          ? static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(max_frames_),
                                                   data_.size() / static_cast<std::size_t>(blocks)))
          : 0;
  head_ = 0;
  count_ = 0;
}

std::uint16_t* BlockHistory::push(const Frame& frame) noexcept {
  const int blocks = frame.width * frame.height;
  if (blocks <= 0) return nullptr;
  // Laid out for this view with a block to spare each way (the view's blocks on the reference
  // grid change by one with the parity of the image's offset); a view of under half the slot
  // (a band after full frames) is laid out afresh, so it keeps as many frames as it can.
  if (blocks > slot_blocks_ || 2 * ((frame.width + 1) * (frame.height + 1)) < slot_blocks_)
    lay_out((frame.width + 1) * (frame.height + 1));
  if (slots_ == 0) return nullptr;
  frames_[static_cast<std::size_t>(head_)] = frame;
  std::uint16_t* slot = data_.data() + static_cast<std::size_t>(head_) * slot_blocks_;
  head_ = (head_ + 1) % slots_;
  count_ = std::min(count_ + 1, slots_);
  return slot;
}

void BlockHistory::shift_reference(int kx, int ky) noexcept {
  for (int i = 0; i < count_; ++i) {
    Frame& f = frames_[static_cast<std::size_t>((head_ - 1 - i + slots_) % slots_)];
    f.bx0 -= kx;
    f.by0 -= ky;
    f.offset_x += 2 * kx;
    f.offset_y += 2 * ky;
  }
}

template <typename Sink>
void BlockHistory::read(const SpotPath& spot, int ox, int oy, std::int64_t before_ns, int skip,
                        Sink&& sink) const noexcept {
  auto block_var = [&](double s) {
    return noise_.dn_per_e * std::max(0.0, s - 4.0 * noise_.black_level_dn) +
           4.0 * noise_.read_noise_dn * noise_.read_noise_dn + 4.0 / 12.0;  // + quantisation
  };
  const Frame& newest = frames_[static_cast<std::size_t>((head_ - 1 + slots_) % slots_)];
  // The spot on the reference grid (newest frame's), and its row for the rolling shutter.
  const double xr = spot.x - newest.offset_x, yr = spot.y - newest.offset_y;
  int seen = 0;
  for (int i = 0; i < count_; ++i) {
    const int s = (head_ - count_ + i + slots_) % slots_;
    const Frame& f = frames_[static_cast<std::size_t>(s)];
    if (f.timestamp_ns >= before_ns) continue;
    if (seen++ < skip) continue;
    const double dt = 1e-9 * static_cast<double>(f.timestamp_ns - spot.t_ns);
    const double x = xr + spot.vx_px_s * dt, y = yr + spot.vy_px_s * dt;
    // Block b covers reference pixels [2b - 1/2, 2b + 3/2); its corners are k = b and b + 1 and
    // the core at corner k is blocks k - 1, k.
    const int kx = static_cast<int>(std::floor((x + 0.5) / 2.0)) + ox;
    const int ky = static_cast<int>(std::floor((y + 0.5) / 2.0)) + oy;
    // The core's two block rows, two blocks each side: the background comes from the same rows,
    // as a beacon sits on the horizon and a ring above and below it would mix sky and ground
    // differently from the core (and flicker as the horizon moves by fractions of a pixel).
    const int x0 = kx - 3 - f.bx0, y0 = ky - 1 - f.by0;  // the strip's top-left in the slot
    if (x0 < 0 || y0 < 0 || x0 + 6 > f.width || y0 + 2 > f.height) continue;
    const std::uint16_t* d = data_.data() + static_cast<std::size_t>(s) * slot_blocks_;
    int core = 0, side = 0, lo = 1 << 16, hi = 0;
    double core_var = 0;
    for (int j = 0; j < 2; ++j) {
      const std::uint16_t* r = d + static_cast<std::size_t>(y0 + j) * f.width + x0;
      for (int i2 : {0, 1, 4, 5}) {
        side += r[i2];
        lo = std::min<int>(lo, r[i2]);
        hi = std::max<int>(hi, r[i2]);
      }
      core += r[2] + r[3];
      core_var += block_var(r[2]) + block_var(r[3]);
    }
    // The side's mean without its highest and lowest block (a glint, the spot's wing).
    const double background = (side - lo - hi) / 6.0;
    const double var = core_var + 16.0 * block_var(background) / 6.0;
    const int row = std::max(static_cast<int>(std::lround(y)) + f.offset_y - f.window_y, 0);
    sink(HistoryLevel{f.timestamp_ns + row * f.line_time_ns + f.exposure_ns / 2,
                      static_cast<float>(static_cast<double>(core) - 4.0 * background),
                      static_cast<float>(std::sqrt(var))});
  }
}

int BlockHistory::levels(const SpotPath& spot, std::int64_t before_ns,
                         std::span<HistoryLevel> out) const noexcept {
  if (count_ == 0 || out.empty()) return 0;
  // A position or velocity that is not a pixel's (non-finite, or beyond any sensor) reads nothing.
  for (const double v : {spot.x, spot.y, spot.vx_px_s, spot.vy_px_s}) {
    if (!(std::abs(v) < 1e6)) return 0;
  }
  // The frames to read, oldest first: the newest out.size() of those exposed before before_ns.
  int n = 0;
  for (int i = 0; i < count_; ++i) {
    const Frame& f = frames_[static_cast<std::size_t>((head_ - count_ + i + slots_) % slots_)];
    if (f.timestamp_ns < before_ns) ++n;
  }
  const int skip = std::max(0, n - static_cast<int>(out.size()));
  // The spot's position is known to a block or so (a region's centroid sits at a block's centre
  // when it is one block), it may lie across a block's edge, and a young track's velocity is
  // uncertain by more than it takes to leave a core in a period: of the four cores round the spot,
  // each on its path and standing still, the one whose level varies most over the frames is where
  // the beacon blinks.
  SpotPath best = spot;
  int best_x = 0, best_y = 0;
  double best_var = -1;
  for (int still = 0; still <= 1; ++still) {
    SpotPath path = spot;
    if (still) {
      if (spot.vx_px_s == 0 && spot.vy_px_s == 0) break;
      path.vx_px_s = path.vy_px_s = 0;
    }
    for (int ox = 0; ox <= 1; ++ox) {
      for (int oy = 0; oy <= 1; ++oy) {
        double sum = 0, sum2 = 0;
        int m = 0;
        read(path, ox, oy, before_ns, skip, [&](const HistoryLevel& h) {
          sum += h.level;
          sum2 += static_cast<double>(h.level) * h.level;
          ++m;
        });
        const double var = m > 1 ? (sum2 - sum * sum / m) / (m - 1) : 0.0;
        if (var > best_var) {
          best_var = var;
          best = path;
          best_x = ox;
          best_y = oy;
        }
      }
    }
  }
  int written = 0;
  read(best, best_x, best_y, before_ns, skip,
       [&](const HistoryLevel& h) { out[static_cast<std::size_t>(written++)] = h; });
  return written;
}

}  // namespace lps::detect
