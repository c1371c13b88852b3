// lps-eval: evaluation workloads from the command line, one subcommand per study.
//
//   lps-eval resection [--beacons 3|4] [--noise-deg D] [--method ours|thesis] [--seed N]
//                      [--failures N]       one JSON object on stdout
//   lps-eval resection --table [--seed N]   Table 4-1: ours, the thesis baseline, the thesis
//
//   lps-eval detect --scenario FILE [--frames N] [--seed N | --seeds FIRST-LAST]
//                   [--exposure-us US] ...        detection against the simulator's truth
// Later studies add an entry to kCommands.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "eval/detect_eval.hpp"
#include "eval/resection_eval.hpp"
#include "eval/thesis_table.hpp"

namespace {

using lps::eval::Method;
using lps::eval::ResectionEvalConfig;
using lps::eval::ResectionEvalResult;

// "--key value" and "--key=value" options of one subcommand, each name declared with whether it
// takes a value. Unknown or repeated options are errors naming the option.
class Options {
 public:
  Options(std::string_view command, const std::vector<std::string>& args,
          const std::map<std::string, bool, std::less<>>& spec) {
    for (std::size_t i = 0; i < args.size(); ++i) {
      std::string key = args[i], value;
      if (key.rfind("--", 0) != 0) {
        throw std::invalid_argument("unexpected argument '" + key + "' to " + std::string(command));
      }
      const auto eq = key.find('=');
      const bool inline_value = eq != std::string::npos;
      if (inline_value) {
        value = key.substr(eq + 1);
        key = key.substr(0, eq);
      }
      const auto it = spec.find(key);
      if (it == spec.end()) {
        throw std::invalid_argument("unknown option " + key + " for " + std::string(command) +
                                    " (see lps-eval --help)");
      }
      if (it->second && !inline_value) {
        if (i + 1 >= args.size()) throw std::invalid_argument(key + " needs a value");
        value = args[++i];
      } else if (!it->second && inline_value) {
        throw std::invalid_argument(key + " takes no value");
      }
      if (!values_.emplace(key, value).second) {
        throw std::invalid_argument(key + " given twice");
      }
    }
  }

  bool has(const std::string& key) const { return values_.count(key) != 0; }

  std::optional<std::string> get(const std::string& key) const {
    const auto it = values_.find(key);
    if (it == values_.end()) return std::nullopt;
    return it->second;
  }

  double number(const std::string& key, double fallback) const {
    const auto v = get(key);
    if (!v) return fallback;
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(*v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != v->size() || !std::isfinite(x)) {
      throw std::invalid_argument(key + " needs a number, got '" + *v + "'");
    }
    return x;
  }

  std::uint64_t unsigned_integer(const std::string& key, std::uint64_t fallback) const {
    const auto v = get(key);
    if (!v) return fallback;
    std::size_t used = 0;
    std::uint64_t x = 0;
    try {
      if (!v->empty() && (*v)[0] != '-') x = std::stoull(*v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != v->size()) {
      throw std::invalid_argument(key + " needs a non-negative integer, got '" + *v + "'");
    }
    return x;
  }

 private:
  std::map<std::string, std::string> values_;
};

constexpr std::string_view kUsage =
    "usage: lps-eval <command> [options]\n"
    "\n"
    "commands:\n"
    "  resection   the thesis' resection workload: 196,020 grid points in a 100 m square of\n"
    "              beacons A(0,0,0) B(100,0,0) C(100,100,0) D(0,100,0), z = 1..20 m\n"
    "      --beacons 3|4          A, B, C or all four (default 4)\n"
    "      --noise-deg D          azimuth and zenith each uniform in +-D/2 (default 0)\n"
    "      --method ours|thesis   our estimator or the thesis baseline (default ours)\n"
    "      --seed N               noise seed (default 1)\n"
    "      --failures N           list the first N failing points (default 0)\n"
    "      --table                Table 4-1: ours, thesis baseline, thesis published\n"
    "  detect      a scenario through the synthetic camera, detector and decoder, scored\n"
    "              against the simulator's truth\n"
    "      --scenario FILE        scenario YAML (tests/scenarios/)\n"
    "      --frames N             frames to run (default: the scenario's)\n"
    "      --min-sbr X            score beacons with per-pixel SBR >= X (default 0.3)\n"
    "      --window-control       let the window controller set the readout window\n"
    "      --reject-one-frame-events  the detector takes back glint-like one-frame steps\n"
    "      --no-motion-compensation   the detector does not follow the image's global motion\n"
    "      --aperture-level       the tracker's levels are the 3x3 sum, not PSF-weighted\n"
    "      --seed N               the scenario's random seed instead of the file's (another\n"
    "                             draw of the same scene: clocks, noise, scintillation, glints)\n"
    "      --seeds FIRST-LAST     one run per seed: {scenario, seeds, summary (min / median /\n"
    "                             max of each figure), runs (each run's object)}\n"
    "      --exposure-us US       the sensor's exposure instead of the file's\n"
    "      --verbose N            trace every Nth frame on stderr\n"
    "\n"
    "resection prints one JSON object; lengths in cm unless the key says otherwise.\n"
    "detect prints one JSON object; times in s, positions in px.\n";

double cm(double m) { return m * 100; }

nlohmann::json to_json(const ResectionEvalConfig& config, const ResectionEvalResult& r) {
  nlohmann::json j;
  j["method"] = std::string(lps::eval::to_string(config.method));
  j["beacons"] = config.beacon_count;
  j["noise_deg"] = config.noise_deg;
  j["seed"] = config.seed;
  j["points"] = r.points;
  j["correct_1mm"] = r.correct_1mm;
  j["wrong_accepted"] = r.wrong_accepted;
  j["rejected"] = r.rejected;
  j["rejected_by"] = r.rejected_by;
  if (config.method == Method::kOurs) {
    j["ambiguous"] = r.ambiguous;
    j["ambiguous_truth_in_candidates"] = r.ambiguous_truth_in_candidates;
    j["weight_sigma_deg"] = r.weight_sigma_rad * 180.0 / 3.14159265358979323846;
  } else {
    j["angle_check_deg"] = r.angle_check_rad * 180.0 / 3.14159265358979323846;
  }
  if (r.error_m.count > 0) {
    j["mean_cm"] = cm(r.error_m.mean);
    j["cep_cm"] = cm(r.error_m.median);
    j["cep_horizontal_cm"] = cm(r.horizontal_error_m.median);
    j["r95_cm"] = cm(r.error_m.r95);
    j["rms_cm"] = cm(r.error_m.rms);
    j["max_cm"] = cm(r.error_m.max);
  }
  if (r.crlb_points > 0) {
    j["crlb_rms_cm"] = cm(r.crlb_rms_m);
    if (r.crlb_rms_m > 0) {
      j["crlb_ratio"] = r.error_m.rms / r.crlb_rms_m;
    }
  }
  if (!r.failures.empty()) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& f : r.failures) {
      nlohmann::json e{{"point", f.xyz}, {"reason", f.reason}};
      if (f.position_m) {
        e["position"] = {f.position_m->x(), f.position_m->y(), f.position_m->z()};
        e["error_m"] = f.error_m;
      }
      list.push_back(e);
    }
    j["failures"] = list;
  }
  return j;
}

void print_table(std::uint64_t seed) {
  std::printf(
      "Table 4-1 (thesis section 4.3.2): 196,020 points, azimuth and zenith uniform in +-d/2,\n"
      "seed %llu. ours = P3P + Gauss-Newton on all bearings; base = thesis method "
      "re-implemented\n(angle check 3d); thesis = published. CEP = median 3-D error (the thesis "
      "does not say\nwhether its CEP is horizontal; the horizontal median is CEPh). Errors in "
      "cm.\n",
      static_cast<unsigned long long>(seed));
  for (const int beacons : {3, 4}) {
    const auto& published =
        beacons == 3 ? lps::eval::kTable41ThreeBeacons : lps::eval::kTable41FourBeacons;
    std::printf("\n%d beacons%s\n", beacons, beacons == 3 ? " (A, B, C)" : "");
    std::printf(
        "  d(deg) |  rejected: ours  base thes |  mean: ours   base  thesis |"
        "  CEP: ours   base  thesis | CEPh: ours   base |  R95: ours   base  thesis |"
        "  RMS: ours  CRLB  ratio\n");
    for (const auto& row : published) {
      ResectionEvalConfig config;
      config.beacon_count = beacons;
      config.noise_deg = row.delta_deg;
      config.seed = seed;
      config.method = Method::kOurs;
      const ResectionEvalResult ours = lps::eval::run_resection_eval(config);
      config.method = Method::kThesis;
      const ResectionEvalResult base = lps::eval::run_resection_eval(config);
      const double ratio = ours.crlb_rms_m > 0 ? ours.error_m.rms / ours.crlb_rms_m : 0;
      std::printf(
          "  %6.2f |          %5zu %5zu %4d | %10.2f %6.2f %7.2f | %9.2f %6.2f %7.2f |"
          " %10.2f %6.2f | %9.2f %6.2f %7.2f | %9.2f %5.2f %6.3f\n",
          row.delta_deg, ours.rejected, base.rejected, row.rejected, ours.error_m.mean * 100,
          base.error_m.mean * 100, row.mean_cm, ours.error_m.median * 100,
          base.error_m.median * 100, row.cep_cm, ours.horizontal_error_m.median * 100,
          base.horizontal_error_m.median * 100, ours.error_m.r95 * 100, base.error_m.r95 * 100,
          row.r95_cm, ours.error_m.rms * 100, ours.crlb_rms_m * 100, ratio);
      std::fflush(stdout);
    }
  }
}

int run_resection(const std::vector<std::string>& args) {
  const Options opts("resection", args,
                     {{"--beacons", true},
                      {"--noise-deg", true},
                      {"--method", true},
                      {"--seed", true},
                      {"--failures", true},
                      {"--table", false}});
  const std::uint64_t seed = opts.unsigned_integer("--seed", 1);
  if (opts.has("--table")) {
    for (const char* key : {"--beacons", "--noise-deg", "--method", "--failures"}) {
      if (opts.has(key)) {
        throw std::invalid_argument(std::string(key) + " does not apply to --table");
      }
    }
    print_table(seed);
    return 0;
  }
  ResectionEvalConfig config;
  config.seed = seed;
  const std::uint64_t beacons = opts.unsigned_integer("--beacons", 4);
  if (beacons != 3 && beacons != 4) {
    throw std::invalid_argument("--beacons must be 3 or 4, got " + *opts.get("--beacons"));
  }
  config.beacon_count = static_cast<int>(beacons);
  config.noise_deg = opts.number("--noise-deg", 0);
  if (config.noise_deg < 0 || config.noise_deg > 10) {
    throw std::invalid_argument("--noise-deg must be within [0, 10] degrees, got " +
                                *opts.get("--noise-deg"));
  }
  if (const auto m = opts.get("--method")) {
    const auto method = lps::eval::method_from_string(*m);
    if (!method) throw std::invalid_argument("--method must be ours or thesis, got '" + *m + "'");
    config.method = *method;
  }
  config.max_failures_listed = opts.unsigned_integer("--failures", 0);
  std::cout << to_json(config, lps::eval::run_resection_eval(config)).dump() << '\n';
  return 0;
}

int run_detect(const std::vector<std::string>& args) {
  const Options opts("detect", args,
                     {{"--scenario", true},
                      {"--frames", true},
                      {"--min-sbr", true},
                      {"--window-control", false},
                      {"--reject-one-frame-events", false},
                      {"--no-motion-compensation", false},
                      {"--aperture-level", false},
                      {"--seed", true},
                      {"--seeds", true},
                      {"--exposure-us", true},
                      {"--verbose", true}});
  lps::eval::DetectEvalConfig config;
  const auto scenario = opts.get("--scenario");
  if (!scenario) throw std::invalid_argument("detect needs --scenario FILE");
  config.scenario_path = *scenario;
  config.frames = static_cast<std::int64_t>(opts.unsigned_integer("--frames", 0));
  config.min_sbr = opts.number("--min-sbr", config.min_sbr);
  config.window_control = opts.has("--window-control");
  config.reject_one_frame_events = opts.has("--reject-one-frame-events");
  config.motion_compensation = !opts.has("--no-motion-compensation");
  config.psf_weighted_level = !opts.has("--aperture-level");
  config.verbose_every = static_cast<int>(opts.unsigned_integer("--verbose", 0));
  if (opts.has("--exposure-us")) {
    const double us = opts.number("--exposure-us", 0);
    if (!(us > 0 && us <= 1e6))
      throw std::invalid_argument("--exposure-us must be within (0, 1e6] us, got " +
                                  *opts.get("--exposure-us"));
    config.exposure_us = us;
  }
  if (opts.has("--seed") && opts.has("--seeds"))
    throw std::invalid_argument("give --seed N or --seeds FIRST-LAST, not both");
  if (opts.has("--seed")) config.seed = opts.unsigned_integer("--seed", 1);
  if (!opts.has("--seeds")) {
    std::cout << lps::eval::to_json(lps::eval::run_detect_eval(config)).dump() << '\n';
    return 0;
  }
  // Several draws of the same scene: each run's object and, per figure, min / median / max.
  const std::string range = *opts.get("--seeds");
  const std::size_t dash = range.find('-');
  std::uint64_t first = 0, last = 0;
  try {
    std::size_t used = 0;
    if (dash == std::string::npos || dash == 0) throw std::invalid_argument(range);
    first = std::stoull(range.substr(0, dash), &used);
    if (used != dash) throw std::invalid_argument(range);
    last = std::stoull(range.substr(dash + 1), &used);
    if (used != range.size() - dash - 1) throw std::invalid_argument(range);
  } catch (const std::exception&) {
    throw std::invalid_argument("--seeds must be FIRST-LAST (e.g. 1-8), got '" + range + "'");
  }
  if (last < first || last - first >= 1000)
    throw std::invalid_argument("--seeds " + range + ": need FIRST <= LAST, at most 1000 seeds");
  nlohmann::json runs = nlohmann::json::array();
  std::map<std::string, std::vector<double>> figures;
  for (std::uint64_t seed = first; seed <= last; ++seed) {
    config.seed = seed;
    const nlohmann::json j = lps::eval::to_json(lps::eval::run_detect_eval(config));
    for (const char* key : {"detect_rate", "detect_rate_visible", "visible_fraction",
                            "ideal_detect_rate", "correct_id_rate", "acq_median_s", "acq_p95_s",
                            "centroid_rmse_px", "centroid_crlb_ratio", "wrong_ids_per_decode"})
      if (j.contains(key) && j[key].is_number()) figures[key].push_back(j[key].get<double>());
    for (const char* key : {"wrong_ids", "ghost_ids", "mislocated", "occluded_observations"})
      if (j.contains(key) && j[key].is_number()) figures[key].push_back(j[key].get<double>());
    runs.push_back(j);
  }
  nlohmann::json summary = nlohmann::json::object();
  for (auto& [key, v] : figures) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    const double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    summary[key] = {{"min", v.front()}, {"median", median}, {"max", v.back()}, {"n", n}};
  }
  nlohmann::json out;
  out["scenario"] = runs.front()["scenario"];
  out["seeds"] = {first, last};
  out["summary"] = summary;
  out["runs"] = runs;
  std::cout << out.dump() << '\n';
  return 0;
}

struct Command {
  std::string_view name;
  int (*run)(const std::vector<std::string>& args);
};
constexpr Command kCommands[] = {
    {"resection", run_resection},
    {"detect", run_detect},
};

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  if (args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::cout << kUsage;
    return 0;
  }
  for (const Command& command : kCommands) {
    if (args[0] != command.name) continue;
    if (args.size() > 1 && (args[1] == "--help" || args[1] == "-h")) {
      std::cout << kUsage;
      return 0;
    }
    try {
      return command.run({args.begin() + 1, args.end()});
    } catch (const std::exception& e) {
      std::cerr << "lps-eval " << command.name << ": error: " << e.what() << '\n';
      return 2;
    }
  }
  std::cerr << "lps-eval: error: unknown command '" << args[0] << "' (commands:";
  for (const Command& command : kCommands) std::cerr << ' ' << command.name;
  std::cerr << "; see lps-eval --help)\n";
  return 2;
}
