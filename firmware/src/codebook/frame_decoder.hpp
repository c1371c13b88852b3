// Frame-rate decoder: one code period of timestamped camera samples of one blob -> beacon ID.
//
// Method: the camera runs unsynchronised at k >= 2 frames per chip, so the chip boundaries are
// somewhere between samples. We try 2k boundary phases spaced half a frame apart (at least one of
// them lies a quarter frame or more from every sample), assign each sample to a chip slot by its
// timestamp modulo the code period (so a window starting mid-chip wraps onto itself: the code is
// cyclic), average each slot and threshold at the mid-range of the slot means. Of the distinct
// sample->slot assignments (at most k) only the one with the most contrast (sum of |soft chip|) is
// decoded with ChipDecoder: a misaligned phase mixes neighbouring chips at every transition, and
// trying one word per window keeps random flicker's false-decode chance at the per-word figure.
// Dropped frames are harmless: slots are formed from timestamps, not frame counts; a slot left
// empty reads as an unreliable off chip. A sample whose exposure straddles a boundary reads a
// mix of its two chips; given the exposure (an eighth to a half of a frame), the phases are tried a
// quarter frame apart and each phase leaves out the samples whose exposure may overlap one of its
// boundaries (within half the exposure plus half the phase step), so every chip is read from the
// frames wholly inside it. Without, a straddling sample is averaged into the chip its centre lies
// in: on the right side of the threshold when the levels are linear, but a tracker's soft-limited
// levels read a half-lit frame nearly as on, and an off chip between two on chips, each edge
// half lit, then sits at the threshold (a beacon whose boundaries fall mid-exposure). Clock drift
// of +-100 ppm moves boundaries by 0.4 % of a chip over a period (1.4 % over kMaxPeriods) and is
// ignored. Outputs: ChipMatch
// plus the estimated start time of code chip 0. Allocation-free: all scratch lives on the stack,
// bounded by kMaxFrames and kMaxChips.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "codebook/chip_decoder.hpp"

namespace lps::codebook {

struct FrameSample {
  std::int64_t t_ns = 0;  // mid-exposure, CLOCK_MONOTONIC (sensor timestamp + exposure / 2)
  float level = 0;        // the blob's brightness (any affine scale: only its ordering matters)
};

struct FrameTiming {
  double chip_period_ns = 2e9 / 300.0;  // the beacons' chip period (2 frames at 300 fps)
  int frames_per_chip = 2;              // k, a whole number >= 2
};

struct WindowMatch {
  ChipMatch chip;
  std::int64_t chip0_t_ns = 0;  // estimated start of code chip 0, within one period of the window
  int phases_tried = 0;         // distinct sample->slot assignments compared (<= k)
};

class FrameDecoder {
 public:
  static constexpr std::size_t kMaxFrames = 2048;
  static constexpr int kMaxChips = 64;

  // Throws std::invalid_argument for frames_per_chip < 2 or a non-positive chip period.
  FrameDecoder(const ChipDecoder& chips, FrameTiming timing);

  double period_ns() const { return period_ns_; }
  const FrameTiming& timing() const { return timing_; }
  const ChipDecoder& chips() const { return chips_; }

  static constexpr int kMaxPeriods = 4;

  // frames: ascending timestamps, from the first sample of the window on; samples later than
  // max_periods code periods after the first are ignored. A window of several periods folds onto
  // one (slots by timestamp modulo the period): each chip is averaged over every period, so noise
  // and a scintillation fade of one chip in one period weigh less, at the same one word decoded
  // per window. Returns nullopt when the window is shorter than a period, holds more than
  // kMaxFrames samples, has no contrast, does not decode, or max_periods is outside
  // 1..kMaxPeriods.
  // exposure_ns: the samples' exposure (0: unknown; under an eighth or over half a frame: no
  // sample is left out).
  std::optional<WindowMatch> decode(std::span<const FrameSample> frames, int max_periods = 1,
                                    std::int64_t exposure_ns = 0) const noexcept;

 private:
  double refine_phase(std::span<const FrameSample> frames, std::int64_t t0, double begin_rel,
                      const ChipMatch& hit, std::int64_t exposure_ns) const noexcept;
  const ChipDecoder& chips_;
  FrameTiming timing_;
  int n_;
  double period_ns_;
};

}  // namespace lps::codebook
