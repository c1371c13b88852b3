// Frame-rate decoder: boundary-phase hypotheses, timestamp slotting, mid-range threshold.
#include "codebook/frame_decoder.hpp"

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
                                                int max_periods) const noexcept {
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
  const int hypotheses = 2 * timing_.frames_per_chip;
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
      slots[j] = static_cast<std::uint8_t>(static_cast<long>(std::floor(rel / chip)) % n_);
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
  const double chip0 = static_cast<double>(t0) + best_begin_rel + ((n_ - hit->shift) % n_) * chip;
  std::optional<WindowMatch> best =
      WindowMatch{*hit, static_cast<std::int64_t>(std::llround(chip0)), 0};
  best->phases_tried = words;
  return best;
}

}  // namespace lps::codebook
