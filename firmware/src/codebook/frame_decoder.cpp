// Frame-rate decoder: boundary-phase hypotheses, timestamp slotting, mid-range threshold.
#include "codebook/frame_decoder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace lps::codebook {

FrameDecoder::FrameDecoder(const ChipDecoder& chips, FrameTiming timing)
    : chips_(chips), timing_(timing), n_(chips.length_chips()) {
  if (timing.frames_per_chip < 2)
    throw std::invalid_argument("frames_per_chip = " + std::to_string(timing.frames_per_chip) +
                                ": the chip period must be a whole number >= 2 of frames");
  if (!(timing.chip_period_ns > 0.0))
    throw std::invalid_argument("chip_period_ns must be positive");
  if (n_ > kMaxChips) throw std::invalid_argument("code longer than FrameDecoder::kMaxChips");
  period_ns_ = timing.chip_period_ns * n_;
}

std::optional<WindowMatch> FrameDecoder::decode(std::span<const FrameSample> frames,
                                                int max_periods,
                                                std::int64_t exposure_ns) const noexcept {
  if (frames.empty() || max_periods < 1 || max_periods > kMaxPeriods) return std::nullopt;
  const std::int64_t t0 = frames.front().t_ns;
  const double chip = timing_.chip_period_ns;
  const double frame = chip / timing_.frames_per_chip;
  std::size_t count = 0;
  const double span_ns = period_ns_ * max_periods;
  while (count < frames.size() && static_cast<double>(frames[count].t_ns - t0) < span_ns) ++count;
  if (count > kMaxFrames) return std::nullopt;
  // The window must reach to within two frames of a whole period (one may be dropped).
  if (static_cast<double>(frames[count - 1].t_ns - t0) < period_ns_ - 2.5 * frame)
    return std::nullopt;

  std::array<std::uint8_t, kMaxFrames> slots{};
  std::array<std::uint8_t, kMaxFrames> previous{};
  std::array<float, kMaxChips> sum{};
  std::array<int, kMaxChips> hits{};
  std::array<float, kMaxChips> soft{};
  std::array<float, kMaxChips> best_soft{};
  // With the exposure known (an eighth to a half of a frame), phases a quarter frame apart, and
  // each leaves out the samples within `guard` of its boundaries: one of them lies within an
  // eighth of a frame of the true boundary, so a sample it keeps is lit by one chip only. A frame
  // halfway between two boundaries stays in (guard < half a frame), so a chip keeps at least one
  // frame. Below an eighth of a frame the guard is mostly the phases' spacing and would leave out
  // frames lit by one chip: a faint beacon's chips read from fewer frames (low_sun_behind_beacons
  // at 200 us: its 200 m beacon identified at 0.70 s instead of 0.24 s), and few beacons straddle.
  const bool gated = exposure_ns > 0 && static_cast<double>(exposure_ns) >= 0.125 * frame &&
                     static_cast<double>(exposure_ns) <= 0.5 * frame;
  const int hypotheses = (gated ? 4 : 2) * timing_.frames_per_chip;
  const double guard =
      gated ? 0.5 * static_cast<double>(exposure_ns) + 0.5 * chip / hypotheses : 0.0;
  constexpr std::uint8_t kLeftOut = 0xff;
  float best_contrast = -1.0f;
  double best_begin_rel = 0.0;
  int words = 0;
  // Consecutive phases with the same assignment form a group; its mean phase is the estimate.
  double group_sum = 0.0;
  int group_size = 0;
  bool best_is_current = false;
  for (int h = 0; h < hypotheses; ++h) {
    // Slot 0 starts at `begin`, which lies (h + 0.5) / hypotheses of a chip before t0.
    const double begin_rel = -(h + 0.5) * chip / hypotheses;
    for (std::size_t j = 0; j < count; ++j) {
      const double rel = static_cast<double>(frames[j].t_ns - t0) - begin_rel;
      const double c = std::floor(rel / chip);
      const double into = rel - c * chip;  // from the chip's start
      slots[j] = gated && std::min(into, chip - into) < guard
                     ? kLeftOut
                     : static_cast<std::uint8_t>(static_cast<long>(c) % n_);
    }
    if (h > 0) {
      bool same = true;
      for (std::size_t j = 0; j < count && same; ++j) same = slots[j] == previous[j];
      if (same) {
        group_sum += begin_rel;
        ++group_size;
        if (best_is_current) best_begin_rel = group_sum / group_size;
        continue;
      }
    }
    group_sum = begin_rel;
    group_size = 1;
    best_is_current = false;
    for (std::size_t j = 0; j < count; ++j) previous[j] = slots[j];
    sum.fill(0.0f);
    hits.fill(0);
    for (std::size_t j = 0; j < count; ++j) {
      if (slots[j] == kLeftOut) continue;
      sum[slots[j]] += frames[j].level;
      ++hits[slots[j]];
    }
    float lo = 0.0f;
    float hi = 0.0f;
    bool any = false;
    for (int i = 0; i < n_; ++i) {
      if (hits[i] == 0) continue;
      sum[i] /= static_cast<float>(hits[i]);
      if (!any || sum[i] < lo) lo = sum[i];
      if (!any || sum[i] > hi) hi = sum[i];
      any = true;
    }
    if (!(hi > lo)) continue;
    const float mid = 0.5f * (lo + hi);
    const float half = 0.5f * (hi - lo);
    float contrast = 0.0f;
    for (int i = 0; i < n_; ++i) {
      soft[i] = hits[i] ? (sum[i] - mid) / half : 0.0f;
      contrast += std::abs(soft[i]);
    }
    ++words;
    // A misaligned phase mixes neighbouring chips at every transition and loses contrast; only
    // the sharpest phase is decoded, so random flicker gets one chance per window, not k.
    if (contrast > best_contrast) {
      best_contrast = contrast;
      best_begin_rel = begin_rel;
      best_soft = soft;
      best_is_current = true;
    }
  }
  if (best_contrast < 0.0f) return std::nullopt;
  const auto hit = chips_.decode_soft(std::span<const float>(best_soft.data(), n_));
  if (!hit) return std::nullopt;
  if (gated)
    best_begin_rel = refine_phase(frames.first(count), t0, best_begin_rel, *hit, exposure_ns);
  const double chip0 = static_cast<double>(t0) + best_begin_rel + ((n_ - hit->shift) % n_) * chip;
  std::optional<WindowMatch> best =
      WindowMatch{*hit, static_cast<std::int64_t>(std::llround(chip0)), 0};
  best->phases_tried = words;
  return best;
}

// The gated phases are a quarter frame apart and leave out different samples, so the best one
// places the boundaries to within about a quarter frame. With the word known, each sample's level
// is predicted as the share of its exposure the word lights; the phase whose predictions correlate
// best with the levels (steps of a 128th of a chip over half a chip either side of the best
// phase; the middle of a tie, else a parabola through the highest three) is the estimate, from
// every sample, the straddling ones included.
double FrameDecoder::refine_phase(std::span<const FrameSample> frames, std::int64_t t0,
                                  double begin_rel, const ChipMatch& hit,
                                  std::int64_t exposure_ns) const noexcept {
  constexpr int kSteps = 128;
  const double chip = timing_.chip_period_ns;
  const double half_exposure = 0.5 * static_cast<double>(exposure_ns);
  const Word word = chips_.codebook().word(hit.id);
  auto on = [&](double c) {
    const long code_chip = ((static_cast<long>(c) + hit.shift) % n_ + n_) % n_;
    return (word >> code_chip) & 1u;
  };
  std::array<double, kSteps + 1> score{};
  for (int m = 0; m <= kSteps; ++m) {
    const double begin = begin_rel + (m - kSteps / 2) * chip / kSteps;
    double sp = 0, sl = 0, spp = 0, sll = 0, spl = 0;
    for (const FrameSample& x : frames) {
      const double a = static_cast<double>(x.t_ns - t0) - begin - half_exposure;
      const double b = a + 2 * half_exposure;
      // The exposure [a, b] spans at most two chips (it is at most half a frame).
      const double ca = std::floor(a / chip);
      const double edge = (ca + 1) * chip;
      const double lit = b <= edge ? (on(ca) ? b - a : 0.0)
                                   : (on(ca) ? edge - a : 0.0) + (on(ca + 1) ? b - edge : 0.0);
      const double p = lit / (b - a);
      const double l = x.level;
      sp += p;
      sl += l;
      spp += p * p;
      sll += l * l;
      spl += p * l;
    }
    const double k = static_cast<double>(frames.size());
    const double cov = spl - sp * sl / k;
    const double var = (spp - sp * sp / k) * (sll - sl * sl / k);
    score[static_cast<std::size_t>(m)] = var > 0 ? cov / std::sqrt(var) : -1.0;
  }
  int best = 0;
  for (int m = 1; m <= kSteps; ++m)
    if (score[static_cast<std::size_t>(m)] > score[static_cast<std::size_t>(best)]) best = m;
  // Phases that move no boundary across an exposure predict the same levels and score the same:
  // the boundary is anywhere in that stretch, and its middle is the estimate.
  const double top = score[static_cast<std::size_t>(best)];
  auto same = [&](int m) { return std::abs(score[static_cast<std::size_t>(m)] - top) <= 1e-9; };
  int lo = best, hi = best;
  while (lo > 0 && same(lo - 1)) --lo;
  while (hi < kSteps && same(hi + 1)) ++hi;
  double offset = 0.5 * (lo + hi);
  if (lo == hi && best > 0 && best < kSteps) {
    const double l = score[static_cast<std::size_t>(best - 1)];
    const double c = score[static_cast<std::size_t>(best)];
    const double r = score[static_cast<std::size_t>(best + 1)];
    const double curvature = l - 2 * c + r;
    if (curvature < 0) offset += std::clamp(0.5 * (l - r) / curvature, -0.5, 0.5);
  }
  return begin_rel + (offset - kSteps / 2) * chip / kSteps;
}

}  // namespace lps::codebook
