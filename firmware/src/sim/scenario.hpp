// A synthetic-camera scenario: typed structs with their defaults, loaded and validated from YAML.
//
// The schema, units and every default are documented in docs/scenarios.md; the named scenarios
// live in tests/scenarios/. Conventions (docs/conventions.md): world is local ENU in metres,
// T_world_body maps body points into the world, angles in configuration keys end in _deg, times
// inside are seconds (double) or nanoseconds (integer, _ns). The photometric defaults are the
// numbers of hardware/beacon/link_budget.yaml, so the simulator and the link budget agree.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "camera/camera_model.hpp"
#include "codebook/cyclic_code.hpp"
#include "source/frame.hpp"
#include "source/frame_source.hpp"

namespace lps::sim {

// A start-up error in a scenario file: file, line and key, what is wrong, and a hint.
struct ScenarioError : source::SourceError {
  using source::SourceError::SourceError;
};

// A piecewise-linear spectrum: (wavelength nm, value) pairs, ascending wavelength.
using Spectrum = std::vector<std::pair<double, double>>;

struct SpectralBand {
  double min_nm = 400, max_nm = 700;
};

struct BandpassFilter {
  double center_nm = 455;
  double fwhm_nm = 10;  // modelled as a flat top of this width (link_budget.py)
  double peak_transmission = 0.9;
};

enum class BeamPattern : std::uint8_t {
  kOmni,        // intensity flux / pi in every direction (a ring of LEDs or a diffuser)
  kLambertian,  // flux / pi * cos(angle from axis), zero behind
  kGaussian,    // flux / pi * exp(-angle^2 / (2 sigma^2)), sigma from beam_fwhm_deg
};

// A light source's spectrum and power: the LED model of link_budget.py.
struct Emitter {
  double radiant_flux_w = 0.5;
  double peak_nm = 455;
  double fwhm_nm = 20;  // Gaussian spectrum
  BeamPattern pattern = BeamPattern::kOmni;
  double beam_fwhm_deg = 120;                       // kGaussian only
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // kLambertian / kGaussian, world frame
};

struct Beacon {
  std::uint32_t id = 0;
  std::string name;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  double clock_offset_s = 0;  // beacon clock minus simulation clock at t = 0
  double drift_ppm = 0;       // beacon clock rate error: +100 runs 100 ppm fast
  // Intervals [from, to) in s of the run's time (from its first frame) when something between
  // the camera and the beacon blocks its light: a person, a vehicle, a bale. Ascending, apart.
  std::vector<std::pair<double, double>> occluded_s;
  bool occluded_at(double t_s) const {
    for (const auto& [from, to] : occluded_s)
      if (t_s >= from && t_s < to) return true;
    return false;
  }
};

struct BeaconSet {
  double camera_fps = 300;  // beacond's timing.camera_fps and frames_per_chip: the chip period
  int frames_per_chip = 2;
  codebook::CodeParams code;  // the codebook (default: docs/blink_code.md)
  Emitter led;
  std::vector<Beacon> beacons;

  // Rounded to whole nanoseconds exactly as beacond's TimingConfig::chip_period_ns.
  double chip_period_s() const {
    return static_cast<double>(std::llround(frames_per_chip * 1e9 / camera_fps)) * 1e-9;
  }
};

enum class PsfKind : std::uint8_t {
  kGaussian,  // one Gaussian of sigma_px
  kAiry,      // Airy-ish: a Gaussian core (84 %) and a ring-like halo (16 %), blurred by sigma_px
};

struct CameraSpec {
  std::string model = "pinhole";          // pinhole | fisheye | ocam (lps_camera's models)
  double fx = 0, fy = 0, cx = 0, cy = 0;  // ocam: cx, cy is the distortion centre
  std::vector<double> distortion;         // pinhole: k1 k2 p1 p2 [k3]; fisheye: k1 k2 k3 k4
  std::vector<double> ocam_poly, ocam_inverse_poly;  // ocam: a0.., inverse polynomial
  double ocam_c = 1, ocam_d = 0, ocam_e = 0;         // ocam affine
};

struct Optics {
  CameraSpec camera;
  double focal_length_mm = 4.0;  // with f_number: the aperture area pi (f / 2N)^2
  double f_number = 2.0;
  double transmission = 0.9;
  std::optional<BandpassFilter> filter;
  SpectralBand response_band;  // the sensor responds flat inside (behind an IR-cut filter)
  PsfKind psf = PsfKind::kGaussian;
  // 0.48 px: a spot centred on a pixel puts half its light into it, link_budget.yaml's
  // peak_pixel_fraction.
  double psf_sigma_px = 0.48;
};

struct Sensor {
  std::string model = "synthetic";
  int width = 1456, height = 1088;  // IMX296
  double pixel_size_um = 3.45;
  double quantum_efficiency = 0.5;  // flat over the response band (link budget: 0.5 at 455 nm)
  double full_well_e = 10000;
  double read_noise_e = 3.0;
  int bit_depth = 10;
  double black_level_dn = 60;
  double analogue_gain = 1.0;
  // DN per electron at gain 1; 0 means (2^bit_depth - 1) / full_well_e.
  double conversion_gain_dn_per_e = 0;
  bool rolling_shutter = false;
  double line_time_us = 15.0;  // readout time per row (and the rolling-shutter row offset)
  int vblank_lines = 30;
  double exposure_us = 200;
  double frame_rate_hz = 300;  // requested; readout of the window may make it slower
  double frame_jitter_us = 0;  // Gaussian jitter of each frame's start
  double drop_probability = 0;
  source::Window window;  // initial readout window; empty means the full sensor

  double dn_per_e() const {
    const double g = conversion_gain_dn_per_e > 0 ? conversion_gain_dn_per_e
                                                  : ((1 << bit_depth) - 1) / full_well_e;
    return g * analogue_gain;
  }
};

struct Sun {
  double elevation_deg = 60;
  double azimuth_deg = 0;  // counter-clockwise from east, like yaw
  // Global irradiance on the horizontal ground (link_budget.yaml, ASTM G173-like).
  Spectrum irradiance_w_m2_nm;
  double irradiance_scale = 1;  // 0 at night; a low sun lights the ground less
  bool disk = true;             // draw the sun's disk (saturating) when it is in view
};

struct Sky {
  Spectrum radiance_w_m2_sr_nm;  // clear sky away from the sun
  double scale = 1;
  double aureole_gain = 0;  // radiance x (1 + gain exp(-angle / width)) towards the sun
  double aureole_width_deg = 10;
};

struct Shadow {
  double normal_deg = 90;  // direction (ccw from east) across the shadow band
  double offset_m = 0;     // band start along the normal at t = 0
  double width_m = 5;
  double speed_mps = 0;         // drift along the normal
  double sway_amplitude_m = 0;  // tree shadows swaying in the wind
  double sway_hz = 0.5;
};

struct Glints {
  double rate_per_mpx = 0;             // mean glints per frame per million ground pixels
  double min_e = 2000, max_e = 50000;  // total electrons, log-uniform
  double sigma_px = 0.6;
};

struct FlickerLight {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Emitter emitter;                // spectrum and power (pattern omni)
  double frequency_hz = 100;      // twice the mains frequency
  double modulation_depth = 1.0;  // intensity (1 + m cos(2 pi f t)); 1 for an unfiltered LED lamp
  double phase_deg = 0;
};

struct Vibration {
  Eigen::Vector3d amplitude_deg = Eigen::Vector3d::Zero();  // roll, pitch, yaw
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();  // body x, y, z
  double frequency_hz = 12;
};

struct Scene {
  Sun sun;
  Spectrum ground_reflectance;  // Lambertian vegetation (link_budget.yaml)
  Sky sky;
  double shadow_factor = 0.25;  // ground radiance inside a shadow
  std::vector<Shadow> shadows;
  Glints glints;
  std::vector<FlickerLight> flicker_lights;
  Vibration vibration;
};

struct Atmosphere {
  double scintillation_index = 0;          // sigma_I^2 at the reference range
  double scintillation_reference_m = 200;  // scales as (range / reference)^(11/6) (Rytov)
  double scintillation_time_s = 0.005;     // correlation time of the log-amplitude
  double attenuation_db_per_km = 0;
};

struct Waypoint {
  double t_s = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d rpy_deg = Eigen::Vector3d::Zero();  // roll, pitch, yaw of R_world_body
};

struct Trajectory {
  std::vector<Waypoint> waypoints;  // one waypoint: a static pose
  bool hold = false;  // true: each pose holds until the next waypoint's time (static poses)
  // > 0: each change of velocity and rotation rate at a waypoint after the first is spread over
  // blend_s seconds centred on it, at constant acceleration (the last waypoint: braking to a
  // stop); 0: the changes are instantaneous. Not with hold. trajectory.hpp has the method.
  double blend_s = 0;
};

// A bumped mount, for the drift monitor's tests: from start_s on, the simulated camera named
// `camera` (every camera when empty) is turned about its projection centre by the body-frame
// rotation vector rotation_deg (x roll, y pitch, z yaw): R_body_camera_true = exp([r]x)
// R_body_camera. lpsd keeps the calibration it was given: the true mount and the believed one now
// differ.
struct MountError {
  std::string camera;
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();
  double start_s = 0;
};

struct Vehicle {
  // T_body_camera: rpy 0 looks along body x with image right = body -y, image down = body -z.
  Eigen::Vector3d camera_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d camera_rpy_deg = Eigen::Vector3d::Zero();
  std::string camera_name;  // which rig camera this simulated one is (set by lpsd), for mount_error
  std::optional<MountError> mount_error;
  Trajectory trajectory;
};

struct Scenario {
  std::string name;
  std::string source;  // the file it came from, for messages
  std::uint64_t seed = 1;
  std::int64_t start_time_ns = 1'000'000'000;  // CLOCK_MONOTONIC of simulation time 0
  std::int64_t frames = 0;                     // 0: unbounded
  BeaconSet beacons;
  Optics optics;
  Sensor sensor;
  Scene scene;
  Atmosphere atmosphere;
  Vehicle vehicle;
  // The camera model built from optics.camera (by the loader's factory, or set by the caller).
  std::shared_ptr<const camera::CameraModel> camera_model;
};

// Builds a camera model from its spec (throws ScenarioError). The default uses lps_camera.
using CameraFactory = std::function<std::shared_ptr<const camera::CameraModel>(
    const CameraSpec&, const Sensor&, const std::string& source)>;
CameraFactory default_camera_factory();

// Parses and validates a scenario. Unknown keys, wrong types and out-of-range values throw
// ScenarioError naming the file, line and key. `factory` may be empty: the model is then left
// for the caller to set. `seed` replaces the file's `seed` (another draw of the same scene: the
// beacons' random clock offsets and drifts, drawn here, and everything the camera draws).
Scenario parse_scenario(const std::string& yaml_text, const std::string& source,
                        const CameraFactory& factory = default_camera_factory(),
                        std::optional<std::uint64_t> seed = std::nullopt);
Scenario load_scenario(const std::string& path,
                       const CameraFactory& factory = default_camera_factory(),
                       std::optional<std::uint64_t> seed = std::nullopt);

// Checks the cross-field rules (window inside the sensor, exposure inside the frame, IDs in the
// codebook and unique ...). parse_scenario calls it; SyntheticCamera calls it again for scenarios
// built in code.
void validate(const Scenario& s);

// R_body_camera of a mount with the given roll, pitch, yaw (see Vehicle).
Eigen::Matrix3d mount_rotation(const Eigen::Vector3d& rpy_deg);

}  // namespace lps::sim
