// Global image motion from integral projections (method in global_motion.hpp).
#include "detect/global_motion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace lps::detect {

namespace {
constexpr double kMinDepthSigma = 6.0;
constexpr double kHalvesAgreePx = 2.0;
// A shift this large on an axis without an estimate in the last frame must also be found between
// this frame and the one before last (from 1 px: the vibration scenario's x, seen only in its lit
// beacons, which blink, lost true 1 px shifts to it, 0.9979 -> 0.9967 of its beacon-frames).
constexpr double kRecheckPx = 1.5;
}  // namespace

GlobalMotion::GlobalMotion(int full_width, int full_height, int bit_depth, MotionConfig config)
    : full_w_(full_width), full_h_(full_height), bit_depth_(bit_depth), config_(config) {
  if (config.search_px < 2 || 2 * config.search_px + 1 > kMaxCandidates)
    throw std::invalid_argument("motion.search_px must be in 2.." +
                                std::to_string((kMaxCandidates - 1) / 2));
  if (!(config.max_sigma_px > 0)) throw std::invalid_argument("motion.max_sigma_px must be > 0");
  storage_.assign(3 * static_cast<std::size_t>(full_width + 3 * full_height), 0);
  std::uint32_t* next = storage_.data();
  for (ProfileSet& set : profiles_) {
    set.col_all = next;
    next += full_width;
    for (std::uint32_t** row : {&set.row_all, &set.row_a, &set.row_b}) {
      *row = next;
      next += full_height;
    }
  }
}

AxisMotion GlobalMotion::estimate(const std::uint32_t* p, const std::uint32_t* q, int n,
                                  int begin_p, int begin_q, int s_lo, int s_hi,
                                  double samples_per_bin) const noexcept {
  AxisMotion out;
  out.sigma_px = std::numeric_limits<double>::infinity();
  // Mean-removed squared difference per sample of P(x) and Q(x - s); its overlap length.
  auto cost = [&](int s, int* len) {
    const int x0 = std::max(begin_p, begin_q + s), x1 = std::min(begin_p + n, begin_q + n + s);
    *len = x1 - x0;
    if (*len < std::max(8, n / 2)) return std::numeric_limits<double>::infinity();
    // A bin is at most 16384 rows x 2^14 DN (2.7e8): d fits 64 bits and so does its sum over
    // 16384 bins, but not the sum of d^2 (up to 1.2e21), which is a double.
    std::int64_t sd = 0;
    double sd2 = 0;
    const std::uint32_t* __restrict pp = p + (x0 - begin_p);
    const std::uint32_t* __restrict qq = q + (x0 - s - begin_q);
    for (int i = 0; i < *len; ++i) {
      const std::int64_t d = static_cast<std::int64_t>(pp[i]) - static_cast<std::int64_t>(qq[i]);
      sd += d;
      const auto dd = static_cast<double>(d);
      sd2 += dd * dd;
    }
    const double sum = static_cast<double>(sd);
    return (sd2 - sum * sum / *len) / *len;
  };
  const int m = s_hi - s_lo + 1;
  if (m < 3 || m > kMaxCandidates) return out;
  double c[kMaxCandidates];
  int len[kMaxCandidates];
  int best = 0;  // index into c
  for (int i = 0; i < m; ++i) {
    c[i] = cost(s_lo + i, &len[i]);
    if (c[i] < c[best]) best = i;
  }
  // The best shift must be inside the range searched, with finite neighbours.
  if (best == 0 || best == m - 1) {
    out.at_edge = std::isfinite(c[best]);
    return out;
  }
  if (!std::isfinite(c[best - 1]) || !std::isfinite(c[best]) || !std::isfinite(c[best + 1]))
    return out;
  const int best_len = len[best];
  const double a = c[best - 1], b = c[best], d = c[best + 1];
  // A featureless profile's costs are noise about one level, with shallow dips anywhere: the
  // minimum must lie below the typical cost (the median) by kMinDepthSigma standard deviations
  // of a cost (a mean of len squared differences: sd = mean * sqrt(2 / len)).
  double sorted[kMaxCandidates];
  std::copy(c, c + m, sorted);
  std::nth_element(sorted, sorted + m / 2, sorted + m);
  if (!(sorted[m / 2] - b > kMinDepthSigma * b * std::sqrt(2.0 / best_len))) return out;
  const double denom = a + d - 2 * b;
  if (!(denom > 0)) return out;
  const double sub = std::clamp(0.5 * (a - d) / denom, -0.5, 0.5);
  // The shift's noise comes from what is left at the best shift: sensor noise, and whatever else
  // changed (a beacon or glint, a moving shadow), which is as bad as noise for the shift. A floor
  // of one DN of quantisation per summed pixel keeps a noiseless scene finite.
  const double var_residual = std::max(b, samples_per_bin / 6.0);
  const double curvature_sum = 0.5 * denom * best_len;
  out.shift_px = s_lo + best + sub;
  out.sigma_px = std::sqrt(var_residual / curvature_sum);
  out.valid = out.sigma_px <= config_.max_sigma_px;
  return out;
}

AxisMotion GlobalMotion::estimate_axis(const Profile& now, const Profile& before,
                                       const Profile* older, bool last_valid,
                                       const Profile (&now_halves)[2],
                                       const Profile (&before_halves)[2], double samples_per_bin,
                                       int predicted, AxisMotion (&half)[2]) const noexcept {
  half[0] = half[1] = {0, std::numeric_limits<double>::infinity(), false};
  // Around the last frame's shift: the image's motion changes little from one frame to the next,
  // and a periodic scene (crop rows) has other minima a period away.
  const int k = config_.search_px;
  AxisMotion whole = estimate(now.p, before.p, now.n, now.begin, before.begin, predicted - k,
                              predicted + k, samples_per_bin);
  // A jolt (a wheel in a rut) can move the image further from the last frame's shift than the
  // range searched: its best lies on the range's edge. Search twice as far once before giving
  // up; a frame without an estimate leaves every track behind by the whole jolt.
  if (!whole.valid && whole.at_edge)
    whole = estimate(now.p, before.p, now.n, now.begin, before.begin, predicted - 2 * k,
                     predicted + 2 * k, samples_per_bin);
  if (!whole.valid) return {0, whole.sigma_px, false};
  // An axis that had no estimate in the last frame (a featureless one: the glints scenario's x,
  // estimated in 1 of 7 x 10^4 frames) and now reports a shift must also find it between this
  // frame and the one before last. Over such an axis one-frame glints are the largest things in
  // the profile, and pairs of them s apart in consecutive frames outweigh everything else in the
  // cost (a 3 px false shift of a still camera, twice in 9 x 10^4 frames, both halves agreeing);
  // the frame before last has no glints there. A camera's motion moves every frame's content:
  // over the two frames by some shift near this one (the last frame's is unknown). An axis
  // estimated in the last frame is not checked (its two-frame shift would be the two estimates'
  // sum; checked so, the vibration scenario lost 0.017 of its beacon-frames), nor one of a camera
  // that has moved in the last moving_hold_frames (the shaking camera's x, seen only in its lit
  // beacons, which blink and may be dark in the frame before last: checked, the vibration
  // scenario's 10^5 frames lost 0.9965 -> 0.9932 of their beacon-frames).
  if (still_frames_ >= config_.moving_hold_frames && !last_valid &&
      std::abs(whole.shift_px) >= kRecheckPx) {
    if (older == nullptr) return {0, std::numeric_limits<double>::infinity(), false};
    const int c = static_cast<int>(std::lround(whole.shift_px));
    const AxisMotion two =
        estimate(now.p, older->p, now.n, now.begin, older->begin, c - k, c + k, samples_per_bin);
    if (!two.valid) return {0, std::numeric_limits<double>::infinity(), false};
  }
  // Each half of the view on its own (the left and right columns, for either axis) must find the
  // same shift: a chance alignment of glints, or of one beacon with another's light, happens in
  // one place, a camera's motion moves both halves.
  const int s = static_cast<int>(std::lround(whole.shift_px));
  for (int i = 0; i < 2; ++i) {
    const Profile& a = now_halves[i];
    const Profile& b = before_halves[i];
    half[i] = estimate(a.p, b.p, a.n, a.begin, b.begin, s - 2, s + 2, a.samples_per_bin);
  }
  const double tolerance =
      std::max(kHalvesAgreePx, 3.0 * std::hypot(half[0].sigma_px, half[1].sigma_px));
  if (!half[0].valid || !half[1].valid || std::abs(half[0].shift_px - half[1].shift_px) > tolerance)
    return {0, std::numeric_limits<double>::infinity(), false};
  return whole;
}

FrameMotion GlobalMotion::update(const source::FrameView& f) noexcept {
  FrameMotion m;
  const source::Window& w = f.window;
  if (f.width < 16 || f.height < 16 || w.width != f.width || w.height != f.height ||
      w.x + w.width > full_w_ || w.y + w.height > full_h_) {
    have_previous_ = false;
    return m;
  }
  // Gradient-magnitude projections: column x collects |I(x + 1, y) - I(x, y)| over the rows, row
  // y collects |I(x, y + 1) - I(x, y)| over the columns, and over the left and right columns
  // apart. A horizontal edge (the horizon) has no x gradient, so moving it up or down leaves the
  // column profile as it was.
  const std::uint32_t mask = (1u << bit_depth_) - 1u;
  const int w1 = f.width - 1, h1 = f.height - 1;
  const int xm = w1 / 2;
  ProfileSet& cur = profiles_[current_];
  std::fill(cur.col_all, cur.col_all + w1, 0u);
  // Two rows per pass (y and y + 1, reading y + 2 for the second's y gradient): the column
  // profile is read and written once per two rows. Integer sums: the order does not matter.
  int y = 0;
  for (; y + 1 < h1; y += 2) {
    const std::uint16_t* __restrict r = f.row(y);
    const std::uint16_t* __restrict d = f.row(y + 1);
    const std::uint16_t* __restrict e = f.row(y + 2);
    std::uint32_t* __restrict col = cur.col_all;
    auto pass2 = [&](int x0, int x1, std::uint32_t* first, std::uint32_t* second) {
      std::uint32_t s0 = 0, s1 = 0;
      for (int x = x0; x < x1; ++x) {
        const std::int32_t v = static_cast<std::int32_t>(r[x] & mask);
        const std::int32_t u = static_cast<std::int32_t>(d[x] & mask);
        const std::int32_t gx0 = static_cast<std::int32_t>(r[x + 1] & mask) - v;
        const std::int32_t gx1 = static_cast<std::int32_t>(d[x + 1] & mask) - u;
        const std::int32_t gy0 = u - v;
        const std::int32_t gy1 = static_cast<std::int32_t>(e[x] & mask) - u;
        col[x] += static_cast<std::uint32_t>((gx0 < 0 ? -gx0 : gx0) + (gx1 < 0 ? -gx1 : gx1));
        s0 += static_cast<std::uint32_t>(gy0 < 0 ? -gy0 : gy0);
        s1 += static_cast<std::uint32_t>(gy1 < 0 ? -gy1 : gy1);
      }
      *first = s0;
      *second = s1;
    };
    std::uint32_t l0, l1, r0, r1;
    pass2(0, xm, &l0, &l1);
    pass2(xm, w1, &r0, &r1);
    cur.row_a[y] = l0;
    cur.row_b[y] = r0;
    cur.row_all[y] = l0 + r0;
    cur.row_a[y + 1] = l1;
    cur.row_b[y + 1] = r1;
    cur.row_all[y + 1] = l1 + r1;
  }
  for (; y < h1; ++y) {
    const std::uint16_t* __restrict r = f.row(y);
    const std::uint16_t* __restrict d = f.row(y + 1);
    std::uint32_t* __restrict col = cur.col_all;
    // One pass over the row for both gradients, split at the middle column for the halves.
    auto pass = [&](int x0, int x1) {
      std::uint32_t sum = 0;
      for (int x = x0; x < x1; ++x) {
        const std::int32_t v = static_cast<std::int32_t>(r[x] & mask);
        const std::int32_t gx = static_cast<std::int32_t>(r[x + 1] & mask) - v;
        const std::int32_t gy = static_cast<std::int32_t>(d[x] & mask) - v;
        col[x] += static_cast<std::uint32_t>(gx < 0 ? -gx : gx);
        sum += static_cast<std::uint32_t>(gy < 0 ? -gy : gy);
      }
      return sum;
    };
    const std::uint32_t left = pass(0, xm), right = pass(xm, w1);
    cur.row_a[y] = left;
    cur.row_b[y] = right;
    cur.row_all[y] = left + right;
  }
  const source::Window& p = previous_;
  if (have_previous_ && p.width == w.width && p.height == w.height) {
    const ProfileSet& old = profiles_[(current_ + 2) % 3];
    const ProfileSet& older = profiles_[(current_ + 1) % 3];
    const bool three = have_before_previous_;
    const Profile older_col{older.col_all, w1, before_previous_.x, static_cast<double>(h1)};
    const Profile older_row{older.row_all, h1, before_previous_.y, static_cast<double>(w1)};
    // x: the column profile, and its left and right halves; y: the row profile, and the row
    // profiles of the left and right columns.
    const double rows = h1, cols = w1;
    const int xn = w1 / 2;
    AxisMotion halves[2];
    m.x = estimate_axis({cur.col_all, w1, w.x, rows}, {old.col_all, w1, p.x, rows},
                        three ? &older_col : nullptr, last_x_valid_,
                        {{cur.col_all, xn, w.x, rows}, {cur.col_all + xn, w1 - xn, w.x + xn, rows}},
                        {{old.col_all, xn, p.x, rows}, {old.col_all + xn, w1 - xn, p.x + xn, rows}},
                        rows, predicted_x_, halves);
    m.y = estimate_axis({cur.row_all, h1, w.y, cols}, {old.row_all, h1, p.y, cols},
                        three ? &older_row : nullptr, last_y_valid_,
                        {{cur.row_a, h1, w.y, 0.5 * cols}, {cur.row_b, h1, w.y, 0.5 * cols}},
                        {{old.row_a, h1, p.y, 0.5 * cols}, {old.row_b, h1, p.y, 0.5 * cols}}, cols,
                        predicted_y_, halves);
    m.centre_x_px = w.x + 0.5 * w1;
    m.centre_y_px = w.y + 0.5 * h1;
    // The halves' centres are half the view's width apart; a difference within twice its noise
    // is no rotation.
    const double spread = halves[1].shift_px - halves[0].shift_px;
    if (m.y.valid && halves[0].valid && halves[1].valid &&
        std::abs(spread) > 2.0 * std::hypot(halves[0].sigma_px, halves[1].sigma_px)) {
      m.rotation_rad = spread / (0.5 * w1);
      m.rotation_valid = true;
    }
    m.estimated = true;
  }
  predicted_x_ = m.x.valid ? static_cast<int>(std::lround(m.x.shift_px)) : 0;
  predicted_y_ = m.y.valid ? static_cast<int>(std::lround(m.y.shift_px)) : 0;
  last_x_valid_ = m.x.valid;
  last_y_valid_ = m.y.valid;
  const bool moved = (m.x.valid && std::abs(m.x.shift_px) > config_.moving_px) ||
                     (m.y.valid && std::abs(m.y.shift_px) > config_.moving_px);
  still_frames_ = moved ? 0 : std::min(still_frames_ + 1, 1 << 20);
  have_before_previous_ =
      have_previous_ && previous_.width == w.width && previous_.height == w.height;
  before_previous_ = previous_;
  current_ = (current_ + 1) % 3;
  previous_ = w;
  have_previous_ = true;
  return m;
}

}  // namespace lps::detect
