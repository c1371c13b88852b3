// Detector throughput: our FrameDifferencer (and with the tracker) against a plain OpenCV
// absdiff + threshold + connectedComponentsWithStats pipeline on the same frames.
//
// Frames: 1456x1088 (IMX296 full frame) and a 1456x96 band, 10-bit, a sunlit-vegetation
// background (2,000 e mean with +-1,000 e fixed texture), Poisson + read noise, eight beacons
// blinking at one chip every two frames. 16 frames are rendered once; every iteration processes
// the next one, so both sides difference real noisy frames. "shaking" frames move the whole
// scene by up to +-2 px in x and +-3 px in y from frame to frame (the vibration case: motion
// estimated, the neighbourhood test on); "without_motion_compensation" is the differencer alone.
// The OpenCV peer works on 16-bit Mats: absdiff(frame, previous) -> threshold(THRESH_BINARY) at a
// fixed 8-sigma level -> convertTo(CV_8U) (connectedComponents needs 8-bit) ->
// connectedComponentsWithStats (8-way); it has no noise model, no history and no sub-pixel output,
// so it is the lower bound of any frame-differencing detector. Both run single-threaded
// (cv::setNumThreads(0)).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "codebook/chip_decoder.hpp"
#include "codebook/cyclic_code.hpp"
#include "decode/beacon_tracker.hpp"
#include "detect/frame_differencer.hpp"
#include "ratio_reporter.hpp"

namespace {

constexpr int kWidth = 1456, kHeight = 1088, kFrames = 16;
constexpr double kDnPerE = 1023.0 / 10000.0, kReadE = 3.0, kBlackDn = 60;

struct Frames {
  std::vector<std::vector<std::uint16_t>> data;
};

// The shaking camera's image offset in frame k, pixels (a 12 Hz-like wobble of +-3 px).
int shake_x(int k) { return static_cast<int>(std::lround(2.0 * std::sin(0.7 * k))); }
int shake_y(int k) { return static_cast<int>(std::lround(3.0 * std::sin(0.5 * k + 1))); }

Frames render(bool shaking) {
  Frames out;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u(-1, 1);
  constexpr int kPad = 8;
  const int tw = kWidth + 2 * kPad;
  std::vector<double> texture(static_cast<std::size_t>(tw) * (kHeight + 2 * kPad));
  for (double& t : texture) t = 2000 + 1000 * u(rng);
  const lps::codebook::Codebook book;
  for (int k = 0; k < kFrames; ++k) {
    const int ox = kPad + (shaking ? shake_x(k) : 0), oy = kPad + (shaking ? shake_y(k) : 0);
    std::vector<double> e(static_cast<std::size_t>(kWidth) * kHeight);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x)
        e[static_cast<std::size_t>(y) * kWidth + x] =
            texture[static_cast<std::size_t>(y + oy) * tw + x + ox];
    {
      for (int b = 0; b < 8; ++b) {
        const std::uint32_t id = static_cast<std::uint32_t>(b * 100);
        const int chip = (k / 2) % book.length_chips();
        if (!((book.word(id) >> chip) & 1u)) continue;
        const int x = 100 + 160 * b + ox - kPad, y = 40 + 4 * b + oy - kPad;  // in the band too
        e[static_cast<std::size_t>(y) * kWidth + x] += 3000;
        e[static_cast<std::size_t>(y) * kWidth + x + 1] += 1500;
        e[static_cast<std::size_t>(y + 1) * kWidth + x] += 1500;
      }
      std::vector<std::uint16_t> px(e.size());
      for (std::size_t i = 0; i < e.size(); ++i) {
        const double v = e[i] + std::sqrt(e[i]) * n01(rng) + kReadE * n01(rng);
        px[i] =
            static_cast<std::uint16_t>(std::clamp(std::round(kBlackDn + kDnPerE * v), 0.0, 1023.0));
      }
      out.data.push_back(std::move(px));
    }
  }
  return out;
}

const Frames& frames(bool shaking = false) {
  static const Frames still = render(false), shaken = render(true);
  return shaking ? shaken : still;
}

lps::source::FrameView view(int k, int height, bool shaking = false) {
  const auto& d = frames(shaking).data[static_cast<std::size_t>(k % kFrames)];
  lps::source::FrameView v;
  v.pixels = std::span<const std::uint16_t>(d.data(), static_cast<std::size_t>(kWidth) * height);
  v.width = kWidth;
  v.height = height;
  v.stride_px = kWidth;
  v.bit_depth = 10;
  v.window = {0, 0, kWidth, height};
  v.timestamp_ns = 1'000'000'000 + static_cast<std::int64_t>(k) * 3'333'333;
  v.exposure_ns = 200'000;
  v.sequence = static_cast<std::uint64_t>(k);
  return v;
}

lps::detect::DifferencerConfig differencer_config(bool motion = true) {
  lps::detect::DifferencerConfig c;
  c.noise = {kDnPerE, kReadE * kDnPerE, kBlackDn};
  c.motion.enabled = motion;
  return c;
}

// mode: 0 still frames, motion compensation on (the default); 1 still, compensation off (the
// differencer alone); 2 shaking frames (compensation on, the neighbourhood test engaged).
void ours(benchmark::State& state, int height, int mode) {
  lps::detect::FrameDifferencer det(kWidth, kHeight, 10, differencer_config(mode != 1));
  const bool shaking = mode == 2;
  int k = 0;
  for (int i = 0; i < 8; ++i) det.process(view(k++, height, shaking));  // past the start-up
  std::size_t regions = 0;
  for (auto _ : state) {
    regions += det.process(view(k++, height, shaking)).size();
    benchmark::DoNotOptimize(regions);
  }
  state.counters["regions/frame"] =
      static_cast<double>(regions) / static_cast<double>(state.iterations());
}

void ours_with_tracker(benchmark::State& state, int height) {
  static const lps::codebook::Codebook book;
  static const lps::codebook::ChipDecoder chips(book, 1);
  lps::detect::FrameDifferencer det(kWidth, kHeight, 10, differencer_config());
  lps::decode::TrackerConfig tc;
  tc.noise = differencer_config().noise;
  lps::decode::BeaconTracker tracker(chips, tc);
  int k = 0;
  for (int i = 0; i < 8; ++i) {
    const auto v = view(k++, height);
    const auto regions = det.process(v);
    tracker.update(v, regions, det.shift(), &det.history());
  }
  for (auto _ : state) {
    const auto v = view(k++, height);
    const auto regions = det.process(v);
    benchmark::DoNotOptimize(tracker.update(v, regions, det.shift(), &det.history()).size());
  }
}

void opencv_absdiff_cc(benchmark::State& state, int height) {
  cv::Mat diff(height, kWidth, CV_16U), mask16(height, kWidth, CV_16U),
      mask8(height, kWidth, CV_8U);
  cv::Mat labels, stats, centroids;
  // Fixed threshold: 8 sigma of a difference of two frames at the mean background (no model).
  const double sigma =
      std::sqrt(2.0 * (kDnPerE * kDnPerE * 2000 + kDnPerE * kDnPerE * kReadE * kReadE));
  int k = 1;
  int components = 0;
  for (auto _ : state) {
    auto& a = frames().data[static_cast<std::size_t>(k % kFrames)];
    auto& b = frames().data[static_cast<std::size_t>((k - 1) % kFrames)];
    const cv::Mat cur(height, kWidth, CV_16U, const_cast<std::uint16_t*>(a.data()));
    const cv::Mat prev(height, kWidth, CV_16U, const_cast<std::uint16_t*>(b.data()));
    cv::absdiff(cur, prev, diff);
    cv::threshold(diff, mask16, 8 * sigma, 255, cv::THRESH_BINARY);
    mask16.convertTo(mask8, CV_8U);
    components += cv::connectedComponentsWithStats(mask8, labels, stats, centroids, 8, CV_32S);
    benchmark::DoNotOptimize(components);
    ++k;
  }
  state.counters["components/frame"] =
      static_cast<double>(components) / static_cast<double>(state.iterations());
}

BENCHMARK_CAPTURE(ours, full, kHeight, 0)
    ->Name("detect_1456x1088/ours")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours, full_no_motion, kHeight, 1)
    ->Name("detect_1456x1088/ours_without_motion_compensation")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours, full_shaking, kHeight, 2)
    ->Name("detect_1456x1088/ours_shaking")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours_with_tracker, full, kHeight)
    ->Name("detect_1456x1088/ours_with_tracker")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(opencv_absdiff_cc, full, kHeight)
    ->Name("detect_1456x1088/opencv_absdiff_cc")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours, band, 96, 0)->Name("detect_1456x96/ours")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours, band_no_motion, 96, 1)
    ->Name("detect_1456x96/ours_without_motion_compensation")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours, band_shaking, 96, 2)
    ->Name("detect_1456x96/ours_shaking")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(ours_with_tracker, band, 96)
    ->Name("detect_1456x96/ours_with_tracker")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(opencv_absdiff_cc, band, 96)
    ->Name("detect_1456x96/opencv_absdiff_cc")
    ->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(0);
  frames();  // render the frames before anything is timed
  return lps::bench::run_with_ratio_table(argc, argv);
}
