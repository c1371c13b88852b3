// Scenario YAML -> Scenario: strict keys (unknown ones rejected with key, file and line), typed
// values, ranges, and the cross-field checks of validate().
#include "sim/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "config/yaml_reader.hpp"
#include "resect/geometry.hpp"

namespace lps::sim {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// link_budget.yaml: global solar spectral irradiance on a horizontal surface (ASTM G173-like).
const Spectrum kSolarIrradiance = {{400, 1.10}, {425, 1.35}, {450, 1.55}, {475, 1.60}, {500, 1.55},
                                   {525, 1.52}, {550, 1.52}, {575, 1.48}, {600, 1.45}, {625, 1.40},
                                   {650, 1.35}, {675, 1.32}, {700, 1.25}};
// link_budget.yaml: Lambertian reflectance of a field scene (green canopy, soil, dry matter).
const Spectrum kVegetation = {{400, 0.07},  {425, 0.075}, {450, 0.08}, {475, 0.085}, {500, 0.10},
                              {525, 0.15},  {550, 0.19},  {575, 0.17}, {600, 0.13},  {625, 0.10},
                              {650, 0.085}, {675, 0.08},  {700, 0.12}};
// Clear sky away from the sun: a Rayleigh-like lambda^-4 radiance of 0.06 W/(m^2 sr nm) at
// 450 nm (clear-sky zenith radiance is 0.03-0.1 there); scenarios scale it.
Spectrum rayleigh_sky() {
  Spectrum s;
  for (double l = 400; l <= 700; l += 25) s.emplace_back(l, 0.06 * std::pow(450.0 / l, 4));
  return s;
}

// The shared strict reader plus the scenario's own composite types.
class Parser : public config::YamlReader<ScenarioError> {
 public:
  using YamlReader::YamlReader;

  Eigen::Vector3d vec3(const YAML::Node& n, const std::string& key, double lo = -1e7,
                       double hi = 1e7) const {
    if (!n.IsSequence() || n.size() != 3) fail(n, key, "expected [x, y, z]");
    return {number(n[0], key + "[0]", lo, hi), number(n[1], key + "[1]", lo, hi),
            number(n[2], key + "[2]", lo, hi)};
  }

  std::vector<double> numbers(const YAML::Node& n, const std::string& key, std::size_t max) const {
    if (!n.IsSequence() || n.size() > max)
      fail(n, key, "expected a list of at most " + std::to_string(max) + " numbers");
    std::vector<double> out;
    for (std::size_t i = 0; i < n.size(); ++i)
      out.push_back(number(n[i], key + "[" + std::to_string(i) + "]", -1e12, 1e12));
    return out;
  }

  Spectrum spectrum(const YAML::Node& n, const std::string& key, double hi) const {
    if (!n.IsSequence() || n.size() < 2 || n.size() > 1000)
      fail(n, key, "expected a list of [nm, value] pairs (2 .. 1000)");
    Spectrum s;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string k = key + "[" + std::to_string(i) + "]";
      if (!n[i].IsSequence() || n[i].size() != 2) fail(n[i], k, "expected [nm, value]");
      const double l = number(n[i][0], k, 200, 2000);
      if (!s.empty() && l <= s.back().first) fail(n[i], k, "wavelengths must ascend");
      s.emplace_back(l, number(n[i][1], k, 0, hi));
    }
    return s;
  }

  Emitter emitter(const YAML::Node& n, const std::string& key, Emitter e) const {
    check_map(n, key, {"radiant_flux_w", "peak_nm", "fwhm_nm", "pattern", "beam_fwhm_deg", "axis"});
    if (n["radiant_flux_w"])
      e.radiant_flux_w = number(n["radiant_flux_w"], key + ".radiant_flux_w", 0, 1e4);
    if (n["peak_nm"]) e.peak_nm = number(n["peak_nm"], key + ".peak_nm", 200, 2000);
    if (n["fwhm_nm"]) e.fwhm_nm = number(n["fwhm_nm"], key + ".fwhm_nm", 0.1, 2000);
    if (n["pattern"]) {
      const auto p = choice(n["pattern"], key + ".pattern", {"omni", "lambertian", "gaussian"});
      e.pattern = p == "omni"         ? BeamPattern::kOmni
                  : p == "lambertian" ? BeamPattern::kLambertian
                                      : BeamPattern::kGaussian;
    }
    if (n["beam_fwhm_deg"])
      e.beam_fwhm_deg = number(n["beam_fwhm_deg"], key + ".beam_fwhm_deg", 0.1, 360);
    if (n["axis"]) {
      e.axis = vec3(n["axis"], key + ".axis", -1e3, 1e3);
      if (e.axis.norm() < 1e-9) fail(n["axis"], key + ".axis", "must not be zero");
      e.axis.normalize();
    }
    return e;
  }
};

void check_nesting(const std::string& text, const std::string& source) {
  if (text.size() > (8u << 20)) throw ScenarioError(source + ": file larger than 8 MiB");
  int depth = 0;
  for (char c : text) {
    if (c == '[' || c == '{') ++depth;
    if (c == ']' || c == '}') --depth;
    if (depth > 16) throw ScenarioError(source + ": nesting deeper than 16 levels");
  }
}

void parse_beacons(const Parser& p, const YAML::Node& n, BeaconSet& b, std::uint64_t seed) {
  p.check_map(n, "beacons",
              {"camera_fps", "frames_per_chip", "code", "led", "list", "grid", "clock"});
  if (n["camera_fps"]) b.camera_fps = p.number(n["camera_fps"], "beacons.camera_fps", 1, 10000);
  if (n["frames_per_chip"])
    b.frames_per_chip =
        static_cast<int>(p.integer(n["frames_per_chip"], "beacons.frames_per_chip", 2, 100));
  if (const auto c = n["code"]) {
    p.check_map(c, "beacons.code", {"length_chips", "generator", "weight", "max_run", "num_ids"});
    auto& cp = b.code;
    if (c["length_chips"])
      cp.length_chips =
          static_cast<int>(p.integer(c["length_chips"], "beacons.code.length_chips", 2, 63));
    if (c["generator"])
      cp.generator = static_cast<std::uint64_t>(
          p.integer(c["generator"], "beacons.code.generator", 1, (1ll << 62)));
    if (c["weight"])
      cp.weight = static_cast<int>(p.integer(c["weight"], "beacons.code.weight", 1, 63));
    if (c["max_run"])
      cp.max_run = static_cast<int>(p.integer(c["max_run"], "beacons.code.max_run", 1, 63));
    if (c["num_ids"])
      cp.num_ids =
          static_cast<std::uint32_t>(p.integer(c["num_ids"], "beacons.code.num_ids", 1, 1 << 20));
  }
  if (n["led"]) b.led = p.emitter(n["led"], "beacons.led", b.led);
  // Clock defaults: random offsets over a code period and drift of a few tens of ppm, seeded.
  std::string offsets = "random";
  double drift_sigma_ppm = 20;
  if (const auto c = n["clock"]) {
    p.check_map(c, "beacons.clock", {"offsets", "drift_ppm_sigma"});
    if (c["offsets"]) offsets = p.choice(c["offsets"], "beacons.clock.offsets", {"random", "zero"});
    if (c["drift_ppm_sigma"])
      drift_sigma_ppm = p.number(c["drift_ppm_sigma"], "beacons.clock.drift_ppm_sigma", 0, 1000);
  }
  std::uint64_t state = seed * 0x9E3779B97F4A7C15ull + 0x5151;
  auto uniform = [&state] {
    state += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  const double period_s = b.chip_period_s() * b.code.length_chips;
  auto clock_defaults = [&](Beacon& bc) {
    if (offsets == "random") bc.clock_offset_s = uniform() * period_s;
    const double u1 = std::max(uniform(), 1e-300), u2 = uniform();
    bc.drift_ppm = drift_sigma_ppm * std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
  };
  if (const auto g = n["grid"]) {
    p.check_map(g, "beacons.grid", {"origin_m", "spacing_m", "nx", "ny", "first_id"});
    const Eigen::Vector3d origin =
        g["origin_m"] ? p.vec3(g["origin_m"], "beacons.grid.origin_m") : Eigen::Vector3d(0, 0, 1.5);
    const double spacing =
        g["spacing_m"] ? p.number(g["spacing_m"], "beacons.grid.spacing_m", 0.01, 1e5) : 100;
    const int nx = g["nx"] ? static_cast<int>(p.integer(g["nx"], "beacons.grid.nx", 1, 100)) : 3;
    const int ny = g["ny"] ? static_cast<int>(p.integer(g["ny"], "beacons.grid.ny", 1, 100)) : 3;
    const auto first = g["first_id"] ? static_cast<std::uint32_t>(p.integer(
                                           g["first_id"], "beacons.grid.first_id", 0, 1 << 20))
                                     : 0u;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        Beacon bc;
        bc.id = first + static_cast<std::uint32_t>(j * nx + i);
        bc.name = "G" + std::to_string(bc.id);
        bc.position_m = origin + Eigen::Vector3d(i * spacing, j * spacing, 0);
        clock_defaults(bc);
        b.beacons.push_back(bc);
      }
  }
  if (const auto l = n["list"]) {
    if (!l.IsSequence()) p.fail(l, "beacons.list", "expected a list of beacons");
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string k = "beacons.list[" + std::to_string(i) + "]";
      const auto e = l[i];
      p.check_map(e, k, {"id", "name", "position_m", "clock_offset_s", "drift_ppm", "occluded_s"});
      Beacon bc;
      if (!e["id"]) p.fail(e, k + ".id", "missing");
      if (!e["position_m"]) p.fail(e, k + ".position_m", "missing");
      bc.id = static_cast<std::uint32_t>(p.integer(e["id"], k + ".id", 0, 1 << 20));
      bc.name = e["name"] ? p.text(e["name"], k + ".name") : std::to_string(bc.id);
      bc.position_m = p.vec3(e["position_m"], k + ".position_m");
      clock_defaults(bc);
      if (e["clock_offset_s"])
        bc.clock_offset_s = p.number(e["clock_offset_s"], k + ".clock_offset_s", -1e6, 1e6);
      if (e["drift_ppm"]) bc.drift_ppm = p.number(e["drift_ppm"], k + ".drift_ppm", -1e4, 1e4);
      if (const auto o = e["occluded_s"]) {
        const std::string ko = k + ".occluded_s";
        if (!o.IsSequence() || o.size() > 1000)
          p.fail(o, ko, "expected a list of [from, to] intervals in s (at most 1000)");
        for (std::size_t j = 0; j < o.size(); ++j) {
          const std::string kj = ko + "[" + std::to_string(j) + "]";
          if (!o[j].IsSequence() || o[j].size() != 2) p.fail(o[j], kj, "expected [from, to] in s");
          const double from = p.number(o[j][0], kj + "[0]", 0, 1e7);
          const double to = p.number(o[j][1], kj + "[1]", 0, 1e7);
          if (!(to > from)) p.fail(o[j], kj, "must end after it starts");
          if (!bc.occluded_s.empty() && from < bc.occluded_s.back().second)
            p.fail(o[j], kj, "must start after the interval before it ends");
          bc.occluded_s.emplace_back(from, to);
        }
      }
      b.beacons.push_back(bc);
    }
  }
}

void parse_optics(const Parser& p, const YAML::Node& n, Optics& o) {
  p.check_map(n, "optics",
              {"camera", "focal_length_mm", "f_number", "transmission", "filter",
               "response_band_nm", "psf", "psf_sigma_px"});
  if (const auto c = n["camera"]) {
    p.check_map(
        c, "optics.camera",
        {"model", "fx", "fy", "cx", "cy", "distortion", "poly", "inverse_poly", "c", "d", "e"});
    auto& s = o.camera;
    if (c["model"])
      s.model = p.choice(c["model"], "optics.camera.model", {"pinhole", "fisheye", "ocam"});
    for (auto [key, dst] : {std::pair{"fx", &s.fx}, {"fy", &s.fy}, {"cx", &s.cx}, {"cy", &s.cy}})
      if (c[key]) *dst = p.number(c[key], std::string("optics.camera.") + key, -1e6, 1e6);
    if (c["distortion"]) s.distortion = p.numbers(c["distortion"], "optics.camera.distortion", 8);
    if (c["poly"]) s.ocam_poly = p.numbers(c["poly"], "optics.camera.poly", 16);
    if (c["inverse_poly"])
      s.ocam_inverse_poly = p.numbers(c["inverse_poly"], "optics.camera.inverse_poly", 32);
    if (c["c"]) s.ocam_c = p.number(c["c"], "optics.camera.c", -1e3, 1e3);
    if (c["d"]) s.ocam_d = p.number(c["d"], "optics.camera.d", -1e3, 1e3);
    if (c["e"]) s.ocam_e = p.number(c["e"], "optics.camera.e", -1e3, 1e3);
    if (s.model == "ocam" && s.ocam_poly.empty())
      p.fail(c, "optics.camera.poly", "missing for model 'ocam'");
    if ((s.model == "pinhole" || s.model == "fisheye") && (s.fx <= 0 || s.fy <= 0))
      p.fail(c, "optics.camera.fx", "fx and fy must be given and positive");
  }
  if (n["focal_length_mm"])
    o.focal_length_mm = p.number(n["focal_length_mm"], "optics.focal_length_mm", 0.1, 1000);
  if (n["f_number"]) o.f_number = p.number(n["f_number"], "optics.f_number", 0.5, 64);
  if (n["transmission"]) o.transmission = p.number(n["transmission"], "optics.transmission", 0, 1);
  if (const auto f = n["filter"]) {
    if (f.IsNull() || (f.IsScalar() && f.Scalar() == "none")) {
      o.filter.reset();
    } else {
      p.check_map(f, "optics.filter", {"center_nm", "fwhm_nm", "peak_transmission"});
      BandpassFilter b;
      if (f["center_nm"])
        b.center_nm = p.number(f["center_nm"], "optics.filter.center_nm", 200, 2000);
      if (f["fwhm_nm"]) b.fwhm_nm = p.number(f["fwhm_nm"], "optics.filter.fwhm_nm", 0.1, 2000);
      if (f["peak_transmission"])
        b.peak_transmission =
            p.number(f["peak_transmission"], "optics.filter.peak_transmission", 0, 1);
      o.filter = b;
    }
  }
  if (const auto r = n["response_band_nm"]) {
    if (!r.IsSequence() || r.size() != 2)
      p.fail(r, "optics.response_band_nm", "expected [min, max]");
    o.response_band.min_nm = p.number(r[0], "optics.response_band_nm[0]", 200, 2000);
    o.response_band.max_nm = p.number(r[1], "optics.response_band_nm[1]", 200, 2000);
    if (o.response_band.max_nm <= o.response_band.min_nm + 1)
      p.fail(r, "optics.response_band_nm", "max must exceed min by more than 1 nm");
  }
  if (n["psf"])
    o.psf = p.choice(n["psf"], "optics.psf", {"gaussian", "airy"}) == "gaussian"
                ? PsfKind::kGaussian
                : PsfKind::kAiry;
  if (n["psf_sigma_px"])
    o.psf_sigma_px = p.number(n["psf_sigma_px"], "optics.psf_sigma_px", 0.05, 5);
}

void parse_sensor(const Parser& p, const YAML::Node& n, Sensor& s) {
  p.check_map(n, "sensor",
              {"model", "width", "height", "pixel_size_um", "quantum_efficiency", "full_well_e",
               "read_noise_e", "bit_depth", "black_level_dn", "analogue_gain",
               "conversion_gain_dn_per_e", "shutter", "line_time_us", "vblank_lines", "exposure_us",
               "frame_rate_hz", "frame_jitter_us", "drop_probability", "window"});
  if (n["model"]) s.model = p.text(n["model"], "sensor.model");
  if (n["width"]) s.width = static_cast<int>(p.integer(n["width"], "sensor.width", 8, 8192));
  if (n["height"]) s.height = static_cast<int>(p.integer(n["height"], "sensor.height", 8, 8192));
  if (n["pixel_size_um"])
    s.pixel_size_um = p.number(n["pixel_size_um"], "sensor.pixel_size_um", 0.1, 100);
  if (n["quantum_efficiency"])
    s.quantum_efficiency = p.number(n["quantum_efficiency"], "sensor.quantum_efficiency", 0, 1);
  if (n["full_well_e"]) s.full_well_e = p.number(n["full_well_e"], "sensor.full_well_e", 10, 1e7);
  if (n["read_noise_e"])
    s.read_noise_e = p.number(n["read_noise_e"], "sensor.read_noise_e", 0, 1000);
  if (n["bit_depth"])
    s.bit_depth = static_cast<int>(p.integer(n["bit_depth"], "sensor.bit_depth", 8, 16));
  if (n["black_level_dn"])
    s.black_level_dn = p.number(n["black_level_dn"], "sensor.black_level_dn", 0, 65535);
  if (n["analogue_gain"])
    s.analogue_gain = p.number(n["analogue_gain"], "sensor.analogue_gain", 1, 64);
  if (n["conversion_gain_dn_per_e"])
    s.conversion_gain_dn_per_e =
        p.number(n["conversion_gain_dn_per_e"], "sensor.conversion_gain_dn_per_e", 1e-4, 100);
  if (n["shutter"])
    s.rolling_shutter =
        p.choice(n["shutter"], "sensor.shutter", {"global", "rolling"}) == "rolling";
  if (n["line_time_us"])
    s.line_time_us = p.number(n["line_time_us"], "sensor.line_time_us", 0.1, 1000);
  if (n["vblank_lines"])
    s.vblank_lines =
        static_cast<int>(p.integer(n["vblank_lines"], "sensor.vblank_lines", 0, 100000));
  if (n["exposure_us"]) s.exposure_us = p.number(n["exposure_us"], "sensor.exposure_us", 1, 1e7);
  if (n["frame_rate_hz"])
    s.frame_rate_hz = p.number(n["frame_rate_hz"], "sensor.frame_rate_hz", 0.1, 10000);
  if (n["frame_jitter_us"])
    s.frame_jitter_us = p.number(n["frame_jitter_us"], "sensor.frame_jitter_us", 0, 1e5);
  if (n["drop_probability"])
    s.drop_probability = p.number(n["drop_probability"], "sensor.drop_probability", 0, 0.5);
  if (const auto w = n["window"]) {
    if (!w.IsSequence() || w.size() != 4)
      p.fail(w, "sensor.window", "expected [x, y, width, height]");
    s.window.x = static_cast<int>(p.integer(w[0], "sensor.window[0]", 0, 8192));
    s.window.y = static_cast<int>(p.integer(w[1], "sensor.window[1]", 0, 8192));
    s.window.width = static_cast<int>(p.integer(w[2], "sensor.window[2]", 1, 8192));
    s.window.height = static_cast<int>(p.integer(w[3], "sensor.window[3]", 1, 8192));
  }
}

void parse_scene(const Parser& p, const YAML::Node& n, Scene& s) {
  p.check_map(n, "scene",
              {"sun", "ground_reflectance", "sky", "shadow_factor", "shadows", "glints",
               "flicker_lights", "vibration"});
  if (const auto u = n["sun"]) {
    p.check_map(u, "scene.sun",
                {"elevation_deg", "azimuth_deg", "irradiance_w_m2_nm", "irradiance_scale", "disk"});
    if (u["elevation_deg"])
      s.sun.elevation_deg = p.number(u["elevation_deg"], "scene.sun.elevation_deg", -90, 90);
    if (u["azimuth_deg"])
      s.sun.azimuth_deg = p.number(u["azimuth_deg"], "scene.sun.azimuth_deg", -360, 360);
    if (u["irradiance_w_m2_nm"])
      s.sun.irradiance_w_m2_nm =
          p.spectrum(u["irradiance_w_m2_nm"], "scene.sun.irradiance_w_m2_nm", 100);
    if (u["irradiance_scale"])
      s.sun.irradiance_scale = p.number(u["irradiance_scale"], "scene.sun.irradiance_scale", 0, 10);
    if (u["disk"]) s.sun.disk = p.boolean(u["disk"], "scene.sun.disk");
  }
  if (n["ground_reflectance"])
    s.ground_reflectance = p.spectrum(n["ground_reflectance"], "scene.ground_reflectance", 1);
  if (const auto k = n["sky"]) {
    p.check_map(k, "scene.sky",
                {"radiance_w_m2_sr_nm", "scale", "aureole_gain", "aureole_width_deg"});
    if (k["radiance_w_m2_sr_nm"])
      s.sky.radiance_w_m2_sr_nm =
          p.spectrum(k["radiance_w_m2_sr_nm"], "scene.sky.radiance_w_m2_sr_nm", 100);
    if (k["scale"]) s.sky.scale = p.number(k["scale"], "scene.sky.scale", 0, 1e3);
    if (k["aureole_gain"])
      s.sky.aureole_gain = p.number(k["aureole_gain"], "scene.sky.aureole_gain", 0, 1e6);
    if (k["aureole_width_deg"])
      s.sky.aureole_width_deg =
          p.number(k["aureole_width_deg"], "scene.sky.aureole_width_deg", 0.1, 180);
  }
  if (n["shadow_factor"])
    s.shadow_factor = p.number(n["shadow_factor"], "scene.shadow_factor", 0, 1);
  if (const auto l = n["shadows"]) {
    if (!l.IsSequence() || l.size() > 16)
      p.fail(l, "scene.shadows", "expected a list of at most 16 shadows");
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string k = "scene.shadows[" + std::to_string(i) + "]";
      p.check_map(
          l[i], k,
          {"normal_deg", "offset_m", "width_m", "speed_mps", "sway_amplitude_m", "sway_hz"});
      Shadow sh;
      if (l[i]["normal_deg"])
        sh.normal_deg = p.number(l[i]["normal_deg"], k + ".normal_deg", -360, 360);
      if (l[i]["offset_m"]) sh.offset_m = p.number(l[i]["offset_m"], k + ".offset_m", -1e6, 1e6);
      if (l[i]["width_m"]) sh.width_m = p.number(l[i]["width_m"], k + ".width_m", 0.001, 1e6);
      if (l[i]["speed_mps"])
        sh.speed_mps = p.number(l[i]["speed_mps"], k + ".speed_mps", -1e3, 1e3);
      if (l[i]["sway_amplitude_m"])
        sh.sway_amplitude_m = p.number(l[i]["sway_amplitude_m"], k + ".sway_amplitude_m", 0, 1e3);
      if (l[i]["sway_hz"]) sh.sway_hz = p.number(l[i]["sway_hz"], k + ".sway_hz", 0, 1e3);
      s.shadows.push_back(sh);
    }
  }
  if (const auto g = n["glints"]) {
    p.check_map(g, "scene.glints", {"rate_per_mpx", "min_e", "max_e", "sigma_px"});
    if (g["rate_per_mpx"])
      s.glints.rate_per_mpx = p.number(g["rate_per_mpx"], "scene.glints.rate_per_mpx", 0, 1e4);
    if (g["min_e"]) s.glints.min_e = p.number(g["min_e"], "scene.glints.min_e", 1, 1e8);
    if (g["max_e"]) s.glints.max_e = p.number(g["max_e"], "scene.glints.max_e", 1, 1e8);
    if (g["sigma_px"]) s.glints.sigma_px = p.number(g["sigma_px"], "scene.glints.sigma_px", 0.1, 5);
    if (s.glints.max_e < s.glints.min_e) p.fail(g, "scene.glints.max_e", "must be >= min_e");
  }
  if (const auto l = n["flicker_lights"]) {
    if (!l.IsSequence() || l.size() > 16)
      p.fail(l, "scene.flicker_lights", "expected a list of at most 16 lights");
    for (std::size_t i = 0; i < l.size(); ++i) {
      const std::string k = "scene.flicker_lights[" + std::to_string(i) + "]";
      p.check_map(l[i], k,
                  {"position_m", "emitter", "frequency_hz", "modulation_depth", "phase_deg"});
      FlickerLight f;
      f.emitter.peak_nm = 550;
      f.emitter.fwhm_nm = 200;
      if (!l[i]["position_m"]) p.fail(l[i], k + ".position_m", "missing");
      f.position_m = p.vec3(l[i]["position_m"], k + ".position_m");
      if (l[i]["emitter"]) f.emitter = p.emitter(l[i]["emitter"], k + ".emitter", f.emitter);
      if (l[i]["frequency_hz"])
        f.frequency_hz = p.number(l[i]["frequency_hz"], k + ".frequency_hz", 0, 1e5);
      if (l[i]["modulation_depth"])
        f.modulation_depth = p.number(l[i]["modulation_depth"], k + ".modulation_depth", 0, 1);
      if (l[i]["phase_deg"]) f.phase_deg = p.number(l[i]["phase_deg"], k + ".phase_deg", -360, 360);
      s.flicker_lights.push_back(f);
    }
  }
  if (const auto v = n["vibration"]) {
    p.check_map(v, "scene.vibration", {"amplitude_deg", "translation_m", "frequency_hz"});
    if (v["amplitude_deg"])
      s.vibration.amplitude_deg =
          p.vec3(v["amplitude_deg"], "scene.vibration.amplitude_deg", 0, 10);
    if (v["translation_m"])
      s.vibration.translation_m = p.vec3(v["translation_m"], "scene.vibration.translation_m", 0, 1);
    if (v["frequency_hz"])
      s.vibration.frequency_hz =
          p.number(v["frequency_hz"], "scene.vibration.frequency_hz", 0.01, 1e4);
  }
}

void parse_vehicle(const Parser& p, const YAML::Node& n, Vehicle& v) {
  p.check_map(n, "vehicle", {"T_body_camera", "trajectory", "mount_error"});
  if (const auto m = n["mount_error"]) {
    p.check_map(m, "vehicle.mount_error", {"camera", "rotation_deg", "start_s"});
    MountError e;
    if (m["camera"]) e.camera = p.text(m["camera"], "vehicle.mount_error.camera");
    if (!m["rotation_deg"]) p.fail(m, "vehicle.mount_error.rotation_deg", "missing");
    e.rotation_deg = p.vec3(m["rotation_deg"], "vehicle.mount_error.rotation_deg", -30, 30);
    if (m["start_s"]) e.start_s = p.number(m["start_s"], "vehicle.mount_error.start_s", 0, 1e7);
    v.mount_error = e;
  }
  if (const auto m = n["T_body_camera"]) {
    p.check_map(m, "vehicle.T_body_camera", {"position_m", "rpy_deg"});
    if (m["position_m"])
      v.camera_position_m = p.vec3(m["position_m"], "vehicle.T_body_camera.position_m", -100, 100);
    if (m["rpy_deg"])
      v.camera_rpy_deg = p.vec3(m["rpy_deg"], "vehicle.T_body_camera.rpy_deg", -360, 360);
  }
  if (const auto t = n["trajectory"]) {
    p.check_map(t, "vehicle.trajectory", {"waypoints", "interpolate", "blend_s"});
    if (t["interpolate"])
      v.trajectory.hold = p.choice(t["interpolate"], "vehicle.trajectory.interpolate",
                                   {"linear", "hold"}) == "hold";
    const auto w = t["waypoints"];
    if (!w || !w.IsSequence() || w.size() == 0 || w.size() > 100000)
      p.fail(t, "vehicle.trajectory.waypoints",
             "expected a non-empty list of {t_s, position_m, rpy_deg}");
    for (std::size_t i = 0; i < w.size(); ++i) {
      const std::string k = "vehicle.trajectory.waypoints[" + std::to_string(i) + "]";
      p.check_map(w[i], k, {"t_s", "position_m", "rpy_deg"});
      Waypoint wp;
      if (w[i]["t_s"]) wp.t_s = p.number(w[i]["t_s"], k + ".t_s", 0, 1e7);
      if (!w[i]["position_m"]) p.fail(w[i], k + ".position_m", "missing");
      wp.position_m = p.vec3(w[i]["position_m"], k + ".position_m");
      if (w[i]["rpy_deg"]) wp.rpy_deg = p.vec3(w[i]["rpy_deg"], k + ".rpy_deg", -360, 360);
      if (!v.trajectory.waypoints.empty() && wp.t_s <= v.trajectory.waypoints.back().t_s)
        p.fail(w[i]["t_s"] ? w[i]["t_s"] : w[i], k + ".t_s", "waypoint times must ascend");
      v.trajectory.waypoints.push_back(wp);
    }
    if (const auto b = t["blend_s"]) {
      v.trajectory.blend_s = p.number(b, "vehicle.trajectory.blend_s", 0, 3600);
      if (v.trajectory.hold && v.trajectory.blend_s > 0)
        p.fail(b, "vehicle.trajectory.blend_s", "a held trajectory has no motion to blend");
      const auto& wps = v.trajectory.waypoints;
      for (std::size_t i = 1; i < wps.size(); ++i)
        if (wps[i].t_s - wps[i - 1].t_s < v.trajectory.blend_s) {
          std::ostringstream m;
          m << "longer than the " << wps[i].t_s - wps[i - 1].t_s << " s between waypoints " << i - 1
            << " and " << i << " (blends must not overlap)";
          p.fail(b, "vehicle.trajectory.blend_s", m.str());
        }
    }
  }
}

}  // namespace

Eigen::Matrix3d mount_rotation(const Eigen::Vector3d& rpy_deg) {
  // Columns: camera x -> body -y, camera y -> body -z, camera z -> body x.
  Eigen::Matrix3d forward;
  forward << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  const resect::RollPitchYaw rpy{rpy_deg.x() * kDegToRad, rpy_deg.y() * kDegToRad,
                                 rpy_deg.z() * kDegToRad};
  return resect::rotation_from_rpy(rpy) * forward;
}

void validate(const Scenario& s) {
  const std::string& src = s.source.empty() ? std::string("scenario") : s.source;
  auto fail = [&](const std::string& key, const std::string& what) {
    throw ScenarioError(src + ": key '" + key + "': " + what);
  };
  const auto& se = s.sensor;
  if (se.window.width > 0 || se.window.height > 0) {
    const source::Window full{0, 0, se.width, se.height};
    if (!full.contains(se.window) || se.window.width <= 0 || se.window.height <= 0)
      fail("sensor.window",
           "window [" + std::to_string(se.window.x) + ", " + std::to_string(se.window.y) + ", " +
               std::to_string(se.window.width) + ", " + std::to_string(se.window.height) +
               "] is not inside the " + std::to_string(se.width) + "x" + std::to_string(se.height) +
               " sensor");
  }
  if (se.exposure_us * 1e-6 > 1.0 / se.frame_rate_hz)
    fail("sensor.exposure_us", "exposure " + std::to_string(se.exposure_us) +
                                   " us is longer than the frame period at " +
                                   std::to_string(se.frame_rate_hz) + " fps");
  if (s.optics.response_band.max_nm <= s.optics.response_band.min_nm)
    fail("optics.response_band_nm", "empty band");
  if (s.beacons.beacons.empty()) fail("beacons", "no beacons (give beacons.list or beacons.grid)");
  std::set<std::uint32_t> ids;
  for (const auto& b : s.beacons.beacons) {
    if (b.id >= s.beacons.code.num_ids)
      fail("beacons", "beacon " + b.name + " has id " + std::to_string(b.id) +
                          ", outside the codebook's " + std::to_string(s.beacons.code.num_ids) +
                          " IDs");
    if (!ids.insert(b.id).second) fail("beacons", "id " + std::to_string(b.id) + " used twice");
  }
  if (s.beacons.beacons.size() > 4096) fail("beacons", "more than 4096 beacons");
  if (s.vehicle.trajectory.waypoints.empty())
    fail("vehicle.trajectory.waypoints", "missing: give at least one pose");
  if (s.scene.sun.irradiance_w_m2_nm.size() < 2 || s.scene.ground_reflectance.size() < 2 ||
      s.scene.sky.radiance_w_m2_sr_nm.size() < 2)
    fail("scene", "spectra need at least two points");
  if (s.frames < 0) fail("frames", "must not be negative");
  if (s.optics.camera.model != "ocam" && s.optics.camera.fx > 0) {
    // The photometry takes the aperture from focal_length_mm and the pixel's solid angle from
    // the model: they must describe the same lens.
    const double f_mm = s.optics.camera.fx * se.pixel_size_um * 1e-3;
    if (std::abs(f_mm / s.optics.focal_length_mm - 1) > 0.05)
      fail("optics.focal_length_mm",
           std::to_string(s.optics.focal_length_mm) + " mm disagrees with fx x pixel size = " +
               std::to_string(f_mm) + " mm (more than 5 %): fix one of them");
  }
  if (!s.camera_model) fail("optics.camera", "no camera model was built");
  if (s.camera_model->width() != se.width || s.camera_model->height() != se.height)
    fail("optics.camera", "the camera model is " + std::to_string(s.camera_model->width()) + "x" +
                              std::to_string(s.camera_model->height()) + ", the sensor " +
                              std::to_string(se.width) + "x" + std::to_string(se.height));
}

Scenario parse_scenario(const std::string& text, const std::string& source,
                        const CameraFactory& factory, std::optional<std::uint64_t> seed) {
  check_nesting(text, source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ScenarioError(source + ":" + std::to_string(e.mark.line + 1) + ": YAML error: " + e.msg);
  }
  const Parser p(source);
  p.check_map(root, "",
              {"name", "seed", "start_time_ns", "frames", "beacons", "optics", "sensor", "scene",
               "atmosphere", "vehicle"});
  Scenario s;
  s.source = source;
  s.scene.sun.irradiance_w_m2_nm = kSolarIrradiance;
  s.scene.ground_reflectance = kVegetation;
  s.scene.sky.radiance_w_m2_sr_nm = rayleigh_sky();
  if (root["name"]) s.name = p.text(root["name"], "name");
  if (root["seed"])
    s.seed = static_cast<std::uint64_t>(p.integer(root["seed"], "seed", 0, (1ll << 62)));
  if (seed) s.seed = *seed;  // before anything drawn at load (the beacons' clocks)
  if (root["start_time_ns"])
    s.start_time_ns = p.integer(root["start_time_ns"], "start_time_ns", 0, (1ll << 62));
  if (root["frames"]) s.frames = p.integer(root["frames"], "frames", 0, 1ll << 40);
  if (!root["beacons"]) p.fail(root, "beacons", "missing", "give beacons.list or beacons.grid");
  parse_beacons(p, root["beacons"], s.beacons, s.seed);
  if (root["optics"]) parse_optics(p, root["optics"], s.optics);
  if (root["sensor"]) parse_sensor(p, root["sensor"], s.sensor);
  if (root["scene"]) parse_scene(p, root["scene"], s.scene);
  if (const auto a = root["atmosphere"]) {
    p.check_map(a, "atmosphere",
                {"scintillation_index", "scintillation_reference_m", "scintillation_time_s",
                 "attenuation_db_per_km"});
    auto& at = s.atmosphere;
    if (a["scintillation_index"])
      at.scintillation_index =
          p.number(a["scintillation_index"], "atmosphere.scintillation_index", 0, 10);
    if (a["scintillation_reference_m"])
      at.scintillation_reference_m =
          p.number(a["scintillation_reference_m"], "atmosphere.scintillation_reference_m", 1, 1e6);
    if (a["scintillation_time_s"])
      at.scintillation_time_s =
          p.number(a["scintillation_time_s"], "atmosphere.scintillation_time_s", 1e-6, 100);
    if (a["attenuation_db_per_km"])
      at.attenuation_db_per_km =
          p.number(a["attenuation_db_per_km"], "atmosphere.attenuation_db_per_km", 0, 1000);
  }
  if (!root["vehicle"]) p.fail(root, "vehicle", "missing", "give vehicle.trajectory.waypoints");
  parse_vehicle(p, root["vehicle"], s.vehicle);
  if (factory) s.camera_model = factory(s.optics.camera, s.sensor, source);
  if (s.camera_model) validate(s);
  return s;
}

Scenario load_scenario(const std::string& path, const CameraFactory& factory,
                       std::optional<std::uint64_t> seed) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the scenario file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), path, factory, seed);
}

}  // namespace lps::sim
