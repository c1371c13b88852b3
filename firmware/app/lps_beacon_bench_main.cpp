// lps-beacon-bench: a replay or a scenario -> detector -> tracker -> per-beacon bench report
// (JSON).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "benchtest/beacon_bench.hpp"
#include "sim/scenario.hpp"
#include "sim/synthetic_camera.hpp"
#include "source/replay_source.hpp"

namespace {

void usage(FILE* to) {
  std::fputs(
      "usage: lps-beacon-bench (--replay FILE.lpsr | --scenario FILE.yaml) [--seconds S]\n"
      "                        [--camera-fps F --frames-per-chip K]\n"
      "                        [--dn-per-e X --read-noise-e Y --black-level-dn Z] [--psf-sigma-px "
      "P]\n"
      "Runs the frames through the detector and tracker and prints one JSON object: per "
      "identified\n"
      "ID its observations, first identification, decode confidence, fitted amplitude, position\n"
      "and measured chip period (ppm against the configured one), plus modulated tracks that "
      "never\n"
      "decoded (docs/host_tools.md, \"Bench-testing beacons\"). For a scenario, timing and noise\n"
      "come from it; for a replay, --camera-fps, --frames-per-chip, --dn-per-e, --read-noise-e "
      "and\n"
      "--black-level-dn are required.\n",
      to);
}

struct Args {
  std::string replay, scenario;
  std::optional<double> seconds, camera_fps, frames_per_chip, dn_per_e, read_noise_e,
      black_level_dn, psf_sigma_px;
};

[[noreturn]] void bad(const std::string& what) {
  std::fprintf(stderr, "lps-beacon-bench: %s\n", what.c_str());
  usage(stderr);
  std::exit(2);
}

double number(const std::string& k, const std::string& v, bool positive) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end || !std::isfinite(x) || (positive ? !(x > 0) : x < 0))
    bad(k + " '" + v + "': expected a " + (positive ? "positive" : "non-negative") + " number");
  return x;
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "-h" || k == "--help") {
      usage(stdout);
      std::exit(0);
    }
    if (i + 1 >= argc) bad("option " + k + " needs a value");
    const std::string v = argv[++i];
    if (k == "--replay") {
      a.replay = v;
    } else if (k == "--scenario") {
      a.scenario = v;
    } else if (k == "--seconds") {
      a.seconds = number(k, v, true);
    } else if (k == "--camera-fps") {
      a.camera_fps = number(k, v, true);
    } else if (k == "--frames-per-chip") {
      a.frames_per_chip = number(k, v, true);
      if (*a.frames_per_chip != std::floor(*a.frames_per_chip) || *a.frames_per_chip < 2)
        bad("--frames-per-chip '" + v + "': expected a whole number >= 2");
    } else if (k == "--dn-per-e") {
      a.dn_per_e = number(k, v, true);
    } else if (k == "--read-noise-e") {
      a.read_noise_e = number(k, v, false);
    } else if (k == "--black-level-dn") {
      a.black_level_dn = number(k, v, false);
    } else if (k == "--psf-sigma-px") {
      a.psf_sigma_px = number(k, v, true);
    } else {
      bad("unknown option '" + k + "'");
    }
  }
  if (a.replay.empty() == a.scenario.empty()) bad("give --replay FILE or --scenario FILE (one)");
  if (!a.replay.empty()) {
    if (!a.camera_fps || !a.frames_per_chip)
      bad("a replay needs --camera-fps and --frames-per-chip (beacond's timing)");
    if (!a.dn_per_e || !a.read_noise_e || !a.black_level_dn)
      bad("a replay needs --dn-per-e, --read-noise-e and --black-level-dn (the sensor's noise)");
  } else if (a.camera_fps || a.frames_per_chip || a.dn_per_e || a.read_noise_e ||
             a.black_level_dn || a.psf_sigma_px) {
    bad("timing and noise come from the scenario: drop --camera-fps ... --psf-sigma-px");
  }
  return a;
}

std::int64_t chip_period_ns(double frames_per_chip, double camera_fps) {
  // beacond's rounding (docs/blink_code.md): whole nanoseconds.
  return std::llround(frames_per_chip * 1e9 / camera_fps);
}

struct ReplayFactory : lps::benchtest::SourceFactory {
  std::string path;
  std::unique_ptr<lps::source::ReplaySource> src;
  lps::source::FrameSource& open() override {
    src = std::make_unique<lps::source::ReplaySource>(lps::source::ReplayConfig{path});
    src->start();
    return *src;
  }
};

struct ScenarioFactory : lps::benchtest::SourceFactory {
  const lps::sim::Scenario* scenario = nullptr;
  std::int64_t frames = 0;
  std::unique_ptr<lps::sim::SyntheticCamera> cam;
  lps::source::FrameSource& open() override {
    cam = std::make_unique<lps::sim::SyntheticCamera>(*scenario);
    cam->set_frame_limit(frames);
    cam->start();
    return *cam;
  }
};

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  try {
    lps::benchtest::BenchConfig config;
    nlohmann::json source;
    std::int64_t max_frames = 0;
    lps::benchtest::BenchResult result;
    if (!args.replay.empty()) {
      config.chip_period_ns = chip_period_ns(*args.frames_per_chip, *args.camera_fps);
      config.frames_per_chip = static_cast<int>(*args.frames_per_chip);
      config.noise = {*args.dn_per_e, *args.read_noise_e * *args.dn_per_e, *args.black_level_dn};
      if (args.psf_sigma_px) config.psf_sigma_px = *args.psf_sigma_px;
      if (args.seconds) max_frames = std::llround(*args.seconds * *args.camera_fps);
      ReplayFactory sources;
      sources.path = args.replay;
      source = {{"replay", args.replay}};
      result = lps::benchtest::run_bench(sources, config, max_frames);
    } else {
      const lps::sim::Scenario scenario = lps::sim::load_scenario(args.scenario);
      const lps::sim::Sensor& s = scenario.sensor;
      config.chip_period_ns = std::llround(scenario.beacons.chip_period_s() * 1e9);
      config.frames_per_chip = scenario.beacons.frames_per_chip;
      config.code = scenario.beacons.code;
      config.noise = {s.dn_per_e(), s.read_noise_e * s.dn_per_e(), s.black_level_dn};
      config.psf_sigma_px = scenario.optics.psf_sigma_px;
      ScenarioFactory sources;
      sources.scenario = &scenario;
      sources.frames = scenario.frames > 0 ? scenario.frames : 300;
      if (args.seconds) {
        const lps::sim::SyntheticCamera probe(scenario);
        const auto& w = s.window;
        const lps::source::Window win =
            w.width > 0 ? w : lps::source::Window{0, 0, s.width, s.height};
        sources.frames =
            std::max<std::int64_t>(1, std::llround(*args.seconds / probe.frame_period_s(win)));
      }
      source = {{"scenario", args.scenario}, {"name", scenario.name}};
      result = lps::benchtest::run_bench(sources, config, 0);
    }
    if (result.frames == 0) throw std::runtime_error("no frames could be read");
    nlohmann::json j = lps::benchtest::to_json(result);
    j["source"] = source;
    std::cout << j.dump(2) << '\n';
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lps-beacon-bench: %s\n", e.what());
    return 1;
  }
}
