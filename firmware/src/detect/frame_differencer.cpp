// Modulation detector: binned running |frame difference| against a Poisson + read noise threshold.
#include "detect/frame_differencer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace lps::detect {

namespace {
constexpr double kAbsMeanPerSigma = 0.7978845608;  // E|N(0, s)| = s sqrt(2 / pi)
constexpr double kAbsStdPerSigma = 0.6028102749;   // sd|N(0, s)| = s sqrt(1 - 2 / pi)
constexpr int kRangeWidenShift = 3;  // the neighbourhood range is widened by an eighth of itself
}  // namespace

FrameDifferencer::FrameDifferencer(int full_width, int full_height, int bit_depth,
                                   DifferencerConfig config)
    : full_w_(full_width),
      full_h_(full_height),
      bit_depth_(bit_depth),
      config_(config),
      motion_(full_width, full_height, bit_depth, config.motion),
      history_(config.history_bytes, config.history_frames, config.noise) {
  if (full_width < 2 || full_height < 2 || full_width > 16384 || full_height > 16384)
    throw std::invalid_argument("sensor size " + std::to_string(full_width) + "x" +
                                std::to_string(full_height) + " out of range");
  if (bit_depth < 1 || bit_depth > 14)
    throw std::invalid_argument("bit_depth = " + std::to_string(bit_depth) +
                                ": the differencer handles 1..14 bits");
  if (config.ema_shift < 1 || config.ema_shift > 8)
    throw std::invalid_argument("ema_shift = " + std::to_string(config.ema_shift) +
                                " (1..8 expected)");
  if (!(config.k_sigma > 0) || !(config.noise.dn_per_e > 0) || !(config.noise.read_noise_dn >= 0))
    throw std::invalid_argument("k_sigma and dn_per_e must be positive, read_noise_dn >= 0");
  if (config.threshold_refresh_rows < 1)
    throw std::invalid_argument("threshold_refresh_rows must be >= 1");
  blocks_w_ = full_width / 2;
  blocks_h_ = full_height / 2;
  if (config.motion.moving_hold_frames < 0)
    throw std::invalid_argument("motion.moving_hold_frames must be >= 0");
  stride_ = static_cast<std::size_t>(blocks_w_ + 2 * kMargin);
  storage_h_ = blocks_h_ + 2 * kMargin;
  const std::size_t blocks = stride_ * static_cast<std::size_t>(storage_h_);
  prev_.assign(blocks, 0);
  cur_.assign(blocks, 0);
  scratch_.assign(4 * (stride_ + 2), 0);
  last_diff_.assign(blocks, 0);
  mean_abs_.assign(blocks, 0);
  threshold_.assign(blocks, 0);
  row_hit_.assign(static_cast<std::size_t>(storage_h_), 0);
  runs_.resize(kMaxRuns);
  acc_.resize(kMaxRegions);
  root_to_acc_.resize(kMaxRuns);
  regions_.resize(kMaxRegions);
  build_threshold_lut();
}

void FrameDifferencer::build_threshold_lut() {
  const int max_sum = 4 * ((1 << bit_depth_) - 1);
  lut_.assign(static_cast<std::size_t>(max_sum) + 1, 0);
  lut_sigma_.assign(static_cast<std::size_t>(max_sum) + 1, 0);
  const double a = std::ldexp(1.0, -config_.ema_shift);
  const double factor =
      kAbsMeanPerSigma + config_.k_sigma * kAbsStdPerSigma * std::sqrt(a / (2.0 - a));
  noise_mean_fraction_ = static_cast<float>(kAbsMeanPerSigma / factor);
  const NoiseModel& n = config_.noise;
  for (int s = 0; s <= max_sum; ++s) {
    const double signal = std::max(0.0, s - 4.0 * n.black_level_dn);
    // Difference of two frames of a 4-pixel sum: twice the variance of one sum.
    const double var = 2.0 * (n.dn_per_e * signal + 4.0 * n.read_noise_dn * n.read_noise_dn);
    // Quantisation (1/12 DN^2 per pixel and frame) keeps a noiseless model from a zero threshold.
    const double sigma = std::sqrt(var + 8.0 / 12.0);
    lut_sigma_[s] = static_cast<float>(sigma);
    lut_[s] = static_cast<std::uint32_t>(std::lround(sigma * factor * (1 << kFracBits)));
  }
}

namespace {
int floor_half(int a) { return a >> 1; }  // arithmetic shift: floor(a / 2)
int ceil_half(int a) { return -((-a) >> 1); }

// lo[i], hi[i] = min, max of a[i], b[i], c[i]. A function of its own, not inlined, so that its
// restrict parameters let GCC vectorise it: with six inputs and four outputs in one loop it gave
// up (more alias checks than it versions for), and inlined it loses the restrict.
[[gnu::noinline]] void min_max3(const std::uint16_t* __restrict a,
                                const std::uint16_t* __restrict b,
                                const std::uint16_t* __restrict c, std::uint16_t* __restrict lo,
                                std::uint16_t* __restrict hi, int n) noexcept {
  for (int i = 0; i < n; ++i) {
    lo[i] = std::min(std::min(a[i], b[i]), c[i]);
    hi[i] = std::max(std::max(a[i], b[i]), c[i]);
  }
}
}  // namespace

// The block holding full-sensor pixel (px, py) of the current frame: M or the threshold, DN
// (0 outside the reference grid).
double FrameDifferencer::block_dn(const std::vector<std::uint32_t>& v, int px, int py) const {
  const int bx = floor_half(px - offset_x_), by = floor_half(py - offset_y_);
  if (bx < -kMargin || by < -kMargin || bx >= blocks_w_ + kMargin || by >= blocks_h_ + kMargin)
    return 0;
  return std::ldexp(static_cast<double>(v[index(bx, by)]), -kFracBits);
}

double FrameDifferencer::modulation_dn(int px, int py) const { return block_dn(mean_abs_, px, py); }

double FrameDifferencer::threshold_dn(int px, int py) const { return block_dn(threshold_, px, py); }

void FrameDifferencer::update_span(const source::FrameView& f, int by, int bx0, int bx1, bool init,
                                   bool refresh) noexcept {
  if (bx1 <= bx0) return;
  const int vy = 2 * by + offset_y_ - f.window.y;
  const int vx = 2 * bx0 + offset_x_ - f.window.x;
  const std::uint16_t* __restrict r0 = f.row(vy) + vx;
  const std::uint16_t* __restrict r1 = f.row(vy + 1) + vx;
  const std::size_t base = index(bx0, by);
  std::uint16_t* __restrict sp = prev_.data() + base;
  std::uint32_t* __restrict mp = mean_abs_.data() + base;
  std::uint32_t* __restrict tp = threshold_.data() + base;
  std::int16_t* __restrict dp = last_diff_.data() + base;
  const int n = bx1 - bx0;
  const std::uint32_t mask = (1u << bit_depth_) - 1u;
  if (init) {
    for (int i = 0; i < n; ++i) {
      const std::uint32_t s =
          (r0[2 * i] & mask) + (r0[2 * i + 1] & mask) + (r1[2 * i] & mask) + (r1[2 * i + 1] & mask);
      sp[i] = static_cast<std::uint16_t>(s);
      mp[i] = 0;
      tp[i] = lut_[s];
      dp[i] = 0;
    }
    return;
  }
  const int shift = config_.ema_shift;
  std::uint32_t hit = 0;
  if (!config_.reject_one_frame_events) {
    // The hot loop: branch-free integer work on contiguous rows (vectorised by the compiler).
    for (int i = 0; i < n; ++i) {
      const std::int32_t s = static_cast<std::int32_t>((r0[2 * i] & mask) + (r0[2 * i + 1] & mask) +
                                                       (r1[2 * i] & mask) + (r1[2 * i + 1] & mask));
      const std::int32_t d = s - static_cast<std::int32_t>(sp[i]);
      const std::int32_t a = (d < 0 ? -d : d) << kFracBits;
      const std::int32_t m = static_cast<std::int32_t>(mp[i]);
      const std::int32_t next = m + ((a - m) >> shift);
      sp[i] = static_cast<std::uint16_t>(s);
      mp[i] = static_cast<std::uint32_t>(next);
      hit |= static_cast<std::uint32_t>(static_cast<std::uint32_t>(next) > tp[i]);
    }
  } else {
    for (int i = 0; i < n; ++i) {
      const std::int32_t s = static_cast<std::int32_t>((r0[2 * i] & mask) + (r0[2 * i + 1] & mask) +
                                                       (r1[2 * i] & mask) + (r1[2 * i + 1] & mask));
      const std::int32_t d = s - static_cast<std::int32_t>(sp[i]);
      const std::int32_t a = (d < 0 ? -d : d) << kFracBits;
      const std::int32_t m = static_cast<std::int32_t>(mp[i]);
      // A one-frame event (a glint: up, then straight back down to where it was) cannot be a
      // beacon, whose shortest run is two frames: two opposite steps above twice the threshold
      // that nearly cancel take back the last frame's contribution and add nothing for this one.
      const std::int32_t p = dp[i];
      const std::int32_t ap = (p < 0 ? -p : p) << kFracBits;
      const std::int32_t t = static_cast<std::int32_t>(tp[i]);
      const std::int32_t back = (p + d < 0 ? -(p + d) : p + d) << kFracBits;  // net change
      const bool spike = (p ^ d) < 0 && a > 2 * t && ap > 2 * t && 2 * back < (a < ap ? a : ap);
      const std::int32_t undone = m - (m >> shift) - (ap >> shift);
      const std::int32_t next = spike ? (undone < 0 ? 0 : undone) : m + ((a - m) >> shift);
      const std::int32_t dc = d < -32767 ? -32767 : (d > 32767 ? 32767 : d);
      dp[i] = static_cast<std::int16_t>(spike ? 0 : dc);
      sp[i] = static_cast<std::uint16_t>(s);
      mp[i] = static_cast<std::uint32_t>(next);
      hit |= static_cast<std::uint32_t>(static_cast<std::uint32_t>(next) > tp[i]);
    }
  }
  if (refresh) {
    for (int i = 0; i < n; ++i) tp[i] = lut_[sp[i]];
  }
  if (hit) row_hit_[static_cast<std::size_t>(by + kMargin)] = 1;
}

void FrameDifferencer::sum_span(const source::FrameView& f, int by, int bx0, int bx1) noexcept {
  const int vy = 2 * by + offset_y_ - f.window.y;
  const int vx = 2 * bx0 + offset_x_ - f.window.x;
  const std::uint16_t* __restrict r0 = f.row(vy) + vx;
  const std::uint16_t* __restrict r1 = f.row(vy + 1) + vx;
  std::uint16_t* __restrict cp = cur_.data() + index(bx0, by);
  const std::uint32_t mask = (1u << bit_depth_) - 1u;
  for (int i = 0; i < bx1 - bx0; ++i) {
    cp[i] = static_cast<std::uint16_t>((r0[2 * i] & mask) + (r0[2 * i + 1] & mask) +
                                       (r1[2 * i] & mask) + (r1[2 * i + 1] & mask));
  }
}

// The difference against the 3x3 neighbourhood's range (header), for the blocks [bx0, bx1) of row
// by: the overlap of this view and the previous one, rows [oy0, oy1). The neighbourhood is cut at
// the overlap's edge (edge values repeated), so the loops are branch-free and vectorise.
void FrameDifferencer::neighbourhood_span(int by, int bx0, int bx1, int oy0, int oy1,
                                          bool refresh) noexcept {
  if (bx1 <= bx0) return;
  const int up = std::max(by - 1, oy0), down = std::min(by + 1, oy1 - 1);
  const int n = bx1 - bx0;
  // Vertical min / max of S' and S per column, at scratch index 1..n (0 and n + 1 repeat the
  // edges).
  std::uint16_t* __restrict pmin = scratch_.data();
  std::uint16_t* __restrict pmax = pmin + (stride_ + 2);
  std::uint16_t* __restrict cmin = pmax + (stride_ + 2);
  std::uint16_t* __restrict cmax = cmin + (stride_ + 2);
  {
    min_max3(prev_.data() + index(bx0, up), prev_.data() + index(bx0, by),
             prev_.data() + index(bx0, down), pmin + 1, pmax + 1, n);
    min_max3(cur_.data() + index(bx0, up), cur_.data() + index(bx0, by),
             cur_.data() + index(bx0, down), cmin + 1, cmax + 1, n);
    for (std::uint16_t* v : {pmin, pmax, cmin, cmax}) {
      v[0] = v[1];
      v[n + 1] = v[n];
    }
  }
  const std::size_t base = index(bx0, by);
  const std::uint16_t* __restrict sp = prev_.data() + base;
  const std::uint16_t* __restrict cp = cur_.data() + base;
  std::uint32_t* __restrict mp = mean_abs_.data() + base;
  std::uint32_t* __restrict tp = threshold_.data() + base;
  std::int16_t* __restrict dp = last_diff_.data() + base;
  const int shift = config_.ema_shift;
  std::uint32_t hit = 0;
  // The range test in 16-bit lanes with saturating arithmetic (twice the lanes of 32-bit work):
  // a widened bound past 0 or 65535 clamps there, and as S and S' are 4-pixel sums of at most
  // 14 bits (<= 65532) the distances are those of unbounded arithmetic.
  auto sub_sat = [](std::uint16_t a, std::uint16_t b) {
    return static_cast<std::uint16_t>(a > b ? a - b : 0);
  };
  auto add_sat = [](std::uint16_t a, std::uint16_t b) {
    const std::uint32_t r = static_cast<std::uint32_t>(a) + b;
    return static_cast<std::uint16_t>(r > 0xffffu ? 0xffffu : r);
  };
  for (int i = 0; i < n; ++i) {
    std::uint16_t lo_p = std::min(std::min(pmin[i], pmin[i + 1]), pmin[i + 2]);
    std::uint16_t hi_p = std::max(std::max(pmax[i], pmax[i + 1]), pmax[i + 2]);
    std::uint16_t lo_c = std::min(std::min(cmin[i], cmin[i + 1]), cmin[i + 2]);
    std::uint16_t hi_c = std::max(std::max(cmax[i], cmax[i + 1]), cmax[i + 2]);
    // Widened by a fraction of itself: at a texture's peak the blocks' samples miss the crest
    // that a sub-pixel move brings under a block.
    const auto wp = static_cast<std::uint16_t>((hi_p - lo_p) >> kRangeWidenShift);
    const auto wc = static_cast<std::uint16_t>((hi_c - lo_c) >> kRangeWidenShift);
    lo_p = sub_sat(lo_p, wp);
    hi_p = add_sat(hi_p, wp);
    lo_c = sub_sat(lo_c, wc);
    hi_c = add_sat(hi_c, wc);
    const std::uint16_t s = cp[i], sv = sp[i];
    // Distance of S from [lo_p, hi_p] and of S' from [lo_c, hi_c]; the larger.
    const std::uint16_t d1 = std::max(sub_sat(s, hi_p), sub_sat(lo_p, s));
    const std::uint16_t d2 = std::max(sub_sat(sv, hi_c), sub_sat(lo_c, sv));
    const std::int32_t a = static_cast<std::int32_t>(std::max(d1, d2)) << kFracBits;
    const std::int32_t mv = static_cast<std::int32_t>(mp[i]);
    const std::int32_t next = mv + ((a - mv) >> shift);
    mp[i] = static_cast<std::uint32_t>(next);
    dp[i] = 0;
    hit |= static_cast<std::uint32_t>(static_cast<std::uint32_t>(next) > tp[i]);
  }
  if (refresh) {
    for (int i = 0; i < n; ++i) tp[i] = lut_[cp[i]];
  }
  if (hit) row_hit_[static_cast<std::size_t>(by + kMargin)] = 1;
}

void FrameDifferencer::track_motion(const source::FrameView& f) noexcept {
  shift_ = {};
  if (!config_.motion.enabled) return;
  const MotionConfig& mc = config_.motion;
  const FrameMotion m = motion_.update(f);
  stats_.motion = m;
  if (moving_frames_ > 0) --moving_frames_;
  if (!m.estimated) return;
  // Shifts within twice their own noise are not accumulated: a still camera's reference grid
  // does not random-walk. Slow motion below that is what the differencer handles unaided.
  // An axis without an estimate this frame (the halves disagreed: a glint storm, a beacon
  // blinking on the only feature) keeps moving as it did the frame before, once: a shaking
  // camera's image does not stop for a frame, and a still one's last shift was zero.
  auto axis = [](const AxisMotion& a, double* last, bool* extrapolated) {
    if (!a.valid) {
      const double v = *extrapolated ? 0.0 : *last;
      *extrapolated = true;
      *last = 0;
      return v;
    }
    *extrapolated = false;
    *last = std::abs(a.shift_px) > 2.0 * a.sigma_px ? a.shift_px : 0.0;
    return *last;
  };
  const double dx = axis(m.x, &last_dx_, &extrapolated_x_);
  const double dy = axis(m.y, &last_dy_, &extrapolated_y_);
  motion_x_ += dx;
  motion_y_ += dy;
  const int nx = static_cast<int>(std::lround(motion_x_)) + anchor_x_;
  const int ny = static_cast<int>(std::lround(motion_y_)) + anchor_y_;
  shift_ = {dx, dy, 0, m.centre_x_px, m.centre_y_px, nx - offset_x_, ny - offset_y_};
  if (m.rotation_valid) shift_.rotation_rad = m.rotation_rad;
  offset_x_ = nx;
  offset_y_ = ny;
  const double residual =
      std::max(std::abs(dx - shift_.whole_dx_px), std::abs(dy - shift_.whole_dy_px));
  if (std::max(std::abs(dx), std::abs(dy)) > mc.moving_px || residual > mc.moving_px)
    moving_frames_ = mc.moving_hold_frames + 1;
}

// Moves the reference grid by (kx, ky) blocks (reference = old reference - k) and the state with
// it, when the image has moved so far that the view would leave the grid's margin.
void FrameDifferencer::recentre(int kx, int ky) noexcept {
  const std::ptrdiff_t off =
      static_cast<std::ptrdiff_t>(ky) * static_cast<std::ptrdiff_t>(stride_) + kx;
  auto move = [off](auto& v) {
    const auto n = static_cast<std::ptrdiff_t>(v.size());
    if (off > 0 && off < n) {
      std::copy(v.begin() + off, v.end(), v.begin());
    } else if (off < 0 && -off < n) {
      std::copy_backward(v.begin(), v.end() + off, v.end());
    }
  };
  move(prev_);
  move(mean_abs_);
  move(threshold_);
  move(last_diff_);
  anchor_x_ += 2 * kx;
  anchor_y_ += 2 * ky;
  offset_x_ += 2 * kx;
  offset_y_ += 2 * ky;
  previous_blocks_.x -= kx;
  previous_blocks_.y -= ky;
  history_.shift_reference(kx, ky);
}

// This frame's block sums (S', now this frame's) into the history.
void FrameDifferencer::keep_history(const source::FrameView& f, int by0, int by1, int bx0,
                                    int bx1) noexcept {
  const int w = bx1 - bx0;
  std::uint16_t* d = history_.push({bx0, by0, w, by1 - by0, offset_x_, offset_y_, f.timestamp_ns,
                                    f.line_time_ns, f.exposure_ns, f.window.y});
  if (d == nullptr) return;
  for (int by = by0; by < by1; ++by) {
    const auto src = prev_.begin() + static_cast<std::ptrdiff_t>(index(bx0, by));
    std::copy(src, src + w, d + static_cast<std::ptrdiff_t>(by - by0) * w);
  }
}

std::span<const Region> FrameDifferencer::process(const source::FrameView& f) noexcept {
  stats_ = {};
  region_count_ = 0;
  const source::Window& w = f.window;
  const bool fits = f.width == w.width && f.height == w.height && w.x >= 0 && w.y >= 0 &&
                    w.x + w.width <= full_w_ && w.y + w.height <= full_h_ && f.width > 0 &&
                    f.height > 0 && f.stride_px >= f.width &&
                    f.pixels.size() >= static_cast<std::size_t>(f.height - 1) * f.stride_px +
                                           static_cast<std::size_t>(f.width);
  if (!fits) {
    stats_.overflow = true;
    return {};
  }
  track_motion(f);
  // Whole reference blocks inside the view.
  int bx0 = ceil_half(w.x - offset_x_), bx1 = floor_half(w.x + w.width - offset_x_);
  int by0 = ceil_half(w.y - offset_y_), by1 = floor_half(w.y + w.height - offset_y_);
  if (bx0 < -kMargin || bx1 > blocks_w_ + kMargin || by0 < -kMargin || by1 > blocks_h_ + kMargin) {
    const int kx =
        bx0 < -kMargin || bx1 > blocks_w_ + kMargin ? bx0 - (blocks_w_ - (bx1 - bx0)) / 2 : 0;
    const int ky =
        by0 < -kMargin || by1 > blocks_h_ + kMargin ? by0 - (blocks_h_ - (by1 - by0)) / 2 : 0;
    recentre(kx, ky);
    bx0 -= kx;
    bx1 -= kx;
    by0 -= ky;
    by1 -= ky;
  }
  const source::Window& p = previous_blocks_;
  const int ox0 = std::max(bx0, p.x), ox1 = std::min(bx1, p.x + p.width);
  const int oy0 = std::max(by0, p.y), oy1 = std::min(by1, p.y + p.height);
  const int refresh = config_.threshold_refresh_rows;
  const int phase = static_cast<int>(frame_count_ % static_cast<std::uint64_t>(refresh));
  std::fill(row_hit_.begin() + (by0 + kMargin), row_hit_.begin() + (by1 + kMargin),
            std::uint8_t{0});
  const bool neighbourhood = have_previous_ && moving_frames_ > 0;
  stats_.neighbourhood_test = neighbourhood;
  if (neighbourhood) {
    for (int by = by0; by < by1; ++by) sum_span(f, by, bx0, bx1);
  }
  for (int by = by0; by < by1; ++by) {
    const bool row_known = have_previous_ && by >= oy0 && by < oy1 && ox1 > ox0;
    const bool refresh_row = ((by + kMargin) % refresh) == phase;
    if (!row_known) {
      update_span(f, by, bx0, bx1, true, false);
      stats_.reinitialised = true;
      continue;
    }
    if (ox0 > bx0 || ox1 < bx1) stats_.reinitialised = true;
    update_span(f, by, bx0, ox0, true, false);
    if (neighbourhood) {
      neighbourhood_span(by, ox0, ox1, oy0, oy1, refresh_row);
    } else {
      update_span(f, by, ox0, ox1, false, refresh_row);
    }
    update_span(f, by, ox1, bx1, true, false);
  }
  // The neighbourhood test read S' and S side by side: this frame's sums become S' now.
  if (neighbourhood) {
    for (int by = oy0; by < oy1 && ox1 > ox0; ++by) {
      std::copy(cur_.begin() + static_cast<std::ptrdiff_t>(index(ox0, by)),
                cur_.begin() + static_cast<std::ptrdiff_t>(index(ox1, by)),
                prev_.begin() + static_cast<std::ptrdiff_t>(index(ox0, by)));
    }
  }
  have_previous_ = true;
  previous_blocks_ = {bx0, by0, bx1 - bx0, by1 - by0};
  ++frame_count_;
  keep_history(f, by0, by1, bx0, bx1);
  label(by0, by1, bx0, bx1);
  return {regions_.data(), static_cast<std::size_t>(region_count_)};
}

void FrameDifferencer::label(int by0, int by1, int bx0, int bx1) noexcept {
  run_count_ = 0;
  int prev_row_begin = 0, prev_row_end = 0, prev_row = -2;
  auto find = [this](int i) {
    while (runs_[i].parent != i) {
      runs_[i].parent = runs_[runs_[i].parent].parent;
      i = runs_[i].parent;
    }
    return i;
  };
  for (int by = by0; by < by1; ++by) {
    if (!row_hit_[static_cast<std::size_t>(by + kMargin)]) continue;
    // Indexed by reference block column bx (>= -kMargin: inside the row's storage).
    const std::uint32_t* mp = mean_abs_.data() + index(0, by);
    const std::uint32_t* tp = threshold_.data() + index(0, by);
    const int row_begin = run_count_;
    for (int bx = bx0; bx < bx1; ++bx) {
      if (mp[bx] <= tp[bx]) continue;
      const int start = bx;
      while (bx + 1 < bx1 && mp[bx + 1] > tp[bx + 1]) ++bx;
      ++stats_.candidate_blocks;
      stats_.candidate_blocks += bx - start;
      if (run_count_ == kMaxRuns) {
        stats_.overflow = true;
        break;
      }
      Run& r = runs_[run_count_];
      r = {by, start, bx, run_count_};
      // 8-connected to the previous row's runs.
      if (prev_row == by - 1) {
        for (int j = prev_row_begin; j < prev_row_end; ++j) {
          const Run& q = runs_[j];
          if (q.x0 > r.x1 + 1 || q.x1 + 1 < r.x0) continue;
          const int a = find(j), b = find(run_count_);
          if (a != b) runs_[std::max(a, b)].parent = std::min(a, b);
        }
      }
      ++run_count_;
    }
    prev_row_begin = row_begin;
    prev_row_end = run_count_;
    prev_row = by;
  }
  // Accumulate each component.
  int accs = 0;
  for (int i = 0; i < run_count_; ++i) {
    const int root = find(i);
    int k;
    if (root == i) {
      if (accs == kMaxRegions) {
        stats_.overflow = true;
        root_to_acc_[i] = -1;
        continue;
      }
      k = accs++;
      root_to_acc_[i] = k;
      acc_[k] = {0, 0, 0, 0, 0, 0, runs_[i].x0, runs_[i].row, runs_[i].x1, runs_[i].row, 0};
    } else {
      k = root_to_acc_[root];
      if (k < 0) continue;
    }
    Acc& a = acc_[k];
    const Run& r = runs_[i];
    for (int bx = r.x0; bx <= r.x1; ++bx) {
      const std::size_t bi = index(bx, r.row);
      const std::uint32_t m = mean_abs_[bi];
      const float floor = noise_mean_fraction_ * static_cast<float>(threshold_[bi]);
      const double wgt = std::max(0.0, static_cast<double>(m) - floor);
      a.w += wgt;
      a.wx += wgt * (2 * bx + offset_x_ + 0.5);
      a.wy += wgt * (2 * r.row + offset_y_ + 0.5);
      if (m > a.peak_m || a.blocks == 0) {
        a.peak_m = m;
        a.peak_bx = bx;
        a.peak_by = r.row;
      }
      ++a.blocks;
    }
    a.bx0 = std::min(a.bx0, r.x0);
    a.bx1 = std::max(a.bx1, r.x1);
    a.by0 = std::min(a.by0, r.row);
    a.by1 = std::max(a.by1, r.row);
  }
  for (int k = 0; k < accs; ++k) {
    const Acc& a = acc_[k];
    if (a.blocks > config_.max_region_blocks) {
      ++stats_.rejected_large;
      continue;
    }
    Region& g = regions_[region_count_++];
    const std::size_t pi = index(a.peak_bx, a.peak_by);
    const double peak_dn = std::ldexp(static_cast<double>(a.peak_m), -kFracBits);
    g.x = a.w > 0 ? a.wx / a.w : 2 * a.peak_bx + offset_x_ + 0.5;
    g.y = a.w > 0 ? a.wy / a.w : 2 * a.peak_by + offset_y_ + 0.5;
    g.peak_x = 2 * a.peak_bx + offset_x_;
    g.peak_y = 2 * a.peak_by + offset_y_;
    g.amplitude_dn = static_cast<float>(peak_dn);
    g.peak_snr = static_cast<float>(peak_dn / lut_sigma_[prev_[pi]]);
    g.blocks = a.blocks;
    g.x0 = 2 * a.bx0 + offset_x_;
    g.y0 = 2 * a.by0 + offset_y_;
    g.x1 = 2 * a.bx1 + 1 + offset_x_;
    g.y1 = 2 * a.by1 + 1 + offset_y_;
  }
  stats_.regions = region_count_;
}

}  // namespace lps::detect
