// lpsd's configuration: one YAML file (beacon map, rig and calibration, source, detection,
// resection, filter, outputs, serial link, maintenance), typed structs with their defaults,
// validated once at start. Schema and defaults: docs/lpsd.md; the shipped default is
// firmware/config/default.yaml (the built-in default scenario on the synthetic camera).
// Unknown or repeated keys, wrong types and out-of-range values are refused naming the file,
// line and key (config::YamlReader); relative paths are relative to the config file.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "camera/rig_config.hpp"
#include "drift/drift_monitor.hpp"
#include "filter/pose_filter.hpp"
#include "nmea/epoch_writer.hpp"
#include "resect/estimator.hpp"
#include "source/frame.hpp"

namespace lps::lpsd {

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class SourceKind : std::uint8_t { kSynthetic, kReplay, kLibcamera };
enum class Pacing : std::uint8_t { kRealtime, kAsFastAsPossible };

struct SourceConfig {
  SourceKind kind = SourceKind::kSynthetic;
  std::string scenario;  // synthetic: the scenario file
  std::string replay;    // replay: the recording
  Pacing pace = Pacing::kRealtime;
  // libcamera
  std::string camera;  // id or index; empty: the first
  int mode_width = 1456, mode_height = 1088, bit_depth = 10;
  std::int64_t exposure_us = 800;  // the default scenario's (docs/detection.md "Exposure")
  double analogue_gain = 1.0;
  double frame_rate_hz = 300;
  std::string sensor_subdev;
  bool rolling_shutter = false;
  std::int64_t line_time_ns = 0;
  std::optional<source::Window> window;  // fixed readout window (full sensor if absent)
  // Rig camera names, one source each (synthetic: one simulated camera per name); empty: the
  // rig's first camera.
  std::vector<std::string> cameras;
};

struct DetectionConfig {
  // Sensor noise model; from the scenario for the synthetic camera when absent.
  std::optional<double> dn_per_e, read_noise_e, black_level_dn;
  std::optional<double> psf_sigma_px;
  bool reject_one_frame_events = false;
  bool image_motion_compensation = true;  // follow a shaking camera's image (detect/global_motion)
  bool window_control = false;            // let the window controller move the readout window
};

struct BeaconTiming {  // beacond's timing: the chip period the beacons blink at
  std::optional<double> camera_fps;
  std::optional<int> frames_per_chip;
};

struct MaintenanceSettings {
  std::string unlock_code = "lps";
  std::string store_dir;  // empty: uploads refused (no store)
  double unlock_timeout_s = 300;
  double firmware_self_test_s = 10;
};

struct LpsdConfig {
  std::string source_file;  // the config file itself
  std::string map_file;     // resolved path
  camera::RigConfig rig;
  SourceConfig source;
  DetectionConfig detection;
  BeaconTiming beacons;
  resect::EstimatorOptions estimator;
  double min_bearing_sigma_deg = 0.0002;  // added in quadrature to a fused bearing's sigma
  double fused_sigma_scale = 1.5;         // on the fused bearing's sigma from its centroids'
  bool motion_compensation = true;
  double carry_over_s = 0;  // a beacon missing from an epoch: its bearings this recent are reused
  // ... while the motion that carries them adds at most this many times their own sigma
  double carry_over_max_motion_ratio = 3.0;
  filter::FilterConfig filter;
  nmea::OutputConfig output;
  std::string output_profile = "gpsd";  // gpsd | agopengps | custom
  double rate_hz = 10;
  std::string serial_port = "-";  // a device path, "-" (stdout), pty:LINK or file:PATH
  int baud = 115200;
  MaintenanceSettings maintenance;
  bool realtime = true;  // mlockall + SCHED_FIFO for the loop, when the kernel permits
  int rt_priority = 20;
  drift::DriftConfig drift;  // the drift monitor (docs/lpsd.md "Drift monitor")
};

// Loads and validates (throws ConfigError naming file, line and key).
LpsdConfig load_config(const std::string& path);
LpsdConfig parse_config(const std::string& yaml_text, const std::string& source,
                        const std::string& base_dir);

// The largest output rate a profile allows (AgIO drops fixes closer than 50 ms).
double max_rate_hz(const std::string& profile);

}  // namespace lps::lpsd
