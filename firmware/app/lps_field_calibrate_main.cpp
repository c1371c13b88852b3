// lps-field-calibrate: in-field refinement of the rig calibration from an lpsd observation log
// (docs/calibration.md, "In-field refinement"). Loads the log, the lpsd config (rig and beacon
// map), runs calib::refine_field_calibration, writes the refined rig YAML atomically and an
// optional JSON report; a failed run writes nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calib/field_refinement.hpp"
#include "calib/observation_log.hpp"
#include "calib/rig_writer.hpp"
#include "lpsd/config.hpp"
#include "map/beacon_map.hpp"
#include "resect/geometry.hpp"

namespace {

constexpr const char* kUsage =
    "usage: lps-field-calibrate --observations LOG.jsonl --out RIG.yaml [--config LPSD.yaml]\n"
    "         [--free f,cx,cy,k1,k2,rotation] [--reference CAMERA] [--report REPORT.json]\n"
    "         [--max-time-offset-s 0.05] [--huber-k 3]\n"
    "Refines camera intrinsics and camera-to-body extrinsics from beacon observations recorded\n"
    "by `lpsd --observations`. The config defaults to the one named in the log's header.\n"
    "Free names: f (= fx, fy at their aspect) or fx fy, cx cy k1 k2 p1 p2 k3 k4 (pinhole,\n"
    "fisheye), cu cv c d e (ocam),\n"
    "rotation, translation, extrinsics (= both). The reference camera (default: the first)\n"
    "keeps its mounting: it defines the body frame.\n";

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');) {
    if (!t.empty()) out.push_back(t);
  }
  return out;
}

int run(int argc, char** argv) {
  std::string obs_path, config_path, out_path, report_path, reference;
  lps::calib::FieldOptions opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw UsageError(a + " needs a value");
      return argv[++i];
    };
    if (a == "--observations") {
      obs_path = value();
    } else if (a == "--config") {
      config_path = value();
    } else if (a == "--out") {
      out_path = value();
    } else if (a == "--report") {
      report_path = value();
    } else if (a == "--reference") {
      reference = value();
    } else if (a == "--free") {
      opt.free.clear();
      static const std::vector<std::string> known = {
          "f",  "fx", "fy", "cx", "cy", "k1", "k2",       "p1",          "p2",        "k3",
          "k4", "cu", "cv", "c",  "d",  "e",  "rotation", "translation", "extrinsics"};
      for (const auto& n : split(value())) {
        if (std::find(known.begin(), known.end(), n) == known.end()) {
          throw UsageError("--free: unknown parameter '" + n + "'");
        }
        opt.free.insert(n);
      }
    } else if (a == "--huber-k") {
      opt.huber_k = std::stod(value());
    } else if (a == "--max-time-offset-s") {
      opt.max_time_offset_s = std::stod(value());
    } else if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else {
      throw UsageError("unknown argument '" + a + "'");
    }
  }
  if (obs_path.empty() || out_path.empty())
    throw UsageError("--observations and --out are required");

  std::ifstream in(obs_path);
  if (!in) throw lps::calib::CalibError(obs_path + ": cannot open");
  const auto log = lps::calib::read_observation_log(in, obs_path);
  if (config_path.empty()) {
    if (log.config.empty()) {
      throw lps::calib::CalibError(obs_path + ": the header names no config (hint: --config)");
    }
    config_path = log.config;
  }
  const auto cfg = lps::lpsd::load_config(config_path);
  const auto map = lps::map::load_beacon_map(cfg.map_file);
  std::vector<lps::calib::FieldObservation> obs;
  std::vector<lps::calib::FieldEpoch> epochs;
  lps::calib::resolve_log(log, cfg.rig, map, &obs, &epochs);
  constexpr std::size_t kMinObservations = 30;
  if (obs.size() < kMinObservations) {
    throw lps::calib::CalibError(
        obs_path + ": " + std::to_string(obs.size()) + " observations, too few (at least " +
        std::to_string(kMinObservations) + ") (hint: record a longer drive, lpsd --duration 60)");
  }
  if (!reference.empty()) {
    std::size_t k = 0;
    while (k < cfg.rig.cameras.size() && cfg.rig.cameras[k].name != reference) ++k;
    if (k == cfg.rig.cameras.size()) {
      throw UsageError("--reference: no camera '" + reference + "' in the rig");
    }
    opt.reference_camera = k;
  }
  const auto r = lps::calib::refine_field_calibration(cfg.rig, obs, epochs, opt);

  std::ostringstream sum;
  sum << "field calibration: " << r.observations_used << " observations ("
      << r.observations_rejected << " not used), " << r.epochs.size() << " epochs, " << r.iterations
      << " iterations" << (r.converged ? "" : " (NOT converged)") << ", chi2/dof " << r.chi2_per_dof
      << "\n";
  for (const auto& c : r.cameras) {
    char b[200];
    std::snprintf(b, sizeof b, "  %-8s %6zu obs  RMS %.4f px -> %.4f px (noise %.4f px)\n",
                  c.camera.c_str(), c.observations, c.rms_before_px, c.rms_after_px,
                  c.noise_rms_px);
    sum << b;
  }
  for (const auto& p : r.parameters) {
    const bool angle = p.name.rfind("rotation_", 0) == 0;
    const double s = angle ? 180.0 / 3.14159265358979323846 : 1.0;
    char b[240];
    std::snprintf(b, sizeof b, "  %-8s %-14s %14.6f -> %14.6f  ± %.3g%s%s\n", p.camera.c_str(),
                  p.name.c_str(), p.prior * s, p.estimate * s, p.sigma * s, angle ? " deg" : "",
                  p.determined ? "" : "  not determined by this data: left at its prior");
    sum << b;
  }
  const std::string header =
      "Rig calibration refined in the field by lps-field-calibrate (docs/calibration.md)\nfrom " +
      obs_path + " with " + config_path + ".\n" + sum.str();
  const std::string yaml = lps::calib::format_rig_yaml(r.rig, header);
  // Read back what is about to be written: it must load as the rig lpsd reads.
  (void)lps::camera::build_rig(r.rig);
  std::string report;
  if (!report_path.empty()) {
    nlohmann::json j;
    j["observations_used"] = r.observations_used;
    j["observations_rejected"] = r.observations_rejected;
    j["epochs"] = r.epochs.size();
    j["iterations"] = r.iterations;
    j["converged"] = r.converged;
    j["chi2_per_dof"] = r.chi2_per_dof;
    for (const auto& c : r.cameras) {
      j["cameras"].push_back({{"camera", c.camera},
                              {"observations", c.observations},
                              {"rms_before_px", c.rms_before_px},
                              {"rms_after_px", c.rms_after_px},
                              {"noise_rms_px", c.noise_rms_px}});
    }
    for (const auto& p : r.parameters) {
      j["parameters"].push_back({{"camera", p.camera},
                                 {"name", p.name},
                                 {"prior", p.prior},
                                 {"prior_sigma", p.prior_sigma},
                                 {"estimate", p.estimate},
                                 {"sigma", p.sigma},
                                 {"determined", p.determined}});
    }
    // Epoch poses after and before (fitted with the starting calibration): for position-bias
    // checks against a simulator's truth.
    for (const auto* list : {&r.epochs, &r.epochs_before}) {
      auto& arr = j[list == &r.epochs ? "epochs_after" : "epochs_before"];
      arr = nlohmann::json::array();
      for (const auto& e : *list) {
        const auto rpy = lps::resect::roll_pitch_yaw(e.pose.R_world_body);
        constexpr double kToDeg = 180.0 / 3.14159265358979323846;
        arr.push_back(
            {{"t_ns", e.t_ns},
             {"position_m", {e.pose.position_m.x(), e.pose.position_m.y(), e.pose.position_m.z()}},
             {"rpy_deg", {rpy.roll_rad * kToDeg, rpy.pitch_rad * kToDeg, rpy.yaw_rad * kToDeg}}});
      }
    }
    report = j.dump(1) + "\n";
  }
  lps::calib::write_file_atomically(out_path, yaml);
  if (!report_path.empty()) lps::calib::write_file_atomically(report_path, report);
  std::cout << sum.str() << "wrote " << out_path
            << (report_path.empty() ? "" : " and " + report_path) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const UsageError& e) {
    std::cerr << "lps-field-calibrate: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "lps-field-calibrate: " << e.what() << "\n";
    return 1;
  }
}
