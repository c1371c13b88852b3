// lpsd configuration loading (docs/lpsd.md).
#include "lpsd/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "config/yaml_reader.hpp"
#include "serial/serial_link.hpp"

namespace lps::lpsd {
namespace {

using Reader = config::YamlReader<ConfigError>;
namespace fs = std::filesystem;

std::string resolve(const std::string& base_dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute()) return p;
  return (fs::path(base_dir) / p).lexically_normal().string();
}

void parse_source(const Reader& r, const YAML::Node& n, const std::string& base, SourceConfig* s) {
  r.check_map(n, "source",
              {"kind", "scenario", "replay", "pace", "camera", "mode", "bit_depth", "exposure_us",
               "analogue_gain", "frame_rate_hz", "sensor_subdev", "shutter", "line_time_ns",
               "window", "cameras"});
  if (!n["kind"]) r.fail(n, "source.kind", "required", "synthetic, replay or libcamera");
  const std::string kind = r.choice(n["kind"], "source.kind", {"synthetic", "replay", "libcamera"});
  s->kind = kind == "synthetic" ? SourceKind::kSynthetic
            : kind == "replay"  ? SourceKind::kReplay
                                : SourceKind::kLibcamera;
  if (n["scenario"]) s->scenario = resolve(base, r.text(n["scenario"], "source.scenario", 4096));
  if (n["replay"]) s->replay = resolve(base, r.text(n["replay"], "source.replay", 4096));
  if (s->kind == SourceKind::kSynthetic && s->scenario.empty())
    r.fail(n, "source.scenario", "required for kind synthetic", "a file from tests/scenarios/");
  if (s->kind == SourceKind::kReplay && s->replay.empty())
    r.fail(n, "source.replay", "required for kind replay", "a .lpsr file from lps-sim or lpsd");
  if (n["pace"])
    s->pace = r.choice(n["pace"], "source.pace", {"realtime", "asap"}) == "realtime"
                  ? Pacing::kRealtime
                  : Pacing::kAsFastAsPossible;
  if (n["camera"]) s->camera = r.text(n["camera"], "source.camera", 255);
  if (const YAML::Node m = n["mode"]) {
    if (!m.IsSequence() || m.size() != 2) r.fail(m, "source.mode", "expected [width, height]");
    s->mode_width = static_cast<int>(r.integer(m[0], "source.mode[0]", 16, 16384));
    s->mode_height = static_cast<int>(r.integer(m[1], "source.mode[1]", 16, 16384));
  }
  if (n["bit_depth"])
    s->bit_depth = static_cast<int>(r.integer(n["bit_depth"], "source.bit_depth", 0, 16));
  if (n["exposure_us"])
    s->exposure_us = r.integer(n["exposure_us"], "source.exposure_us", 1, 1'000'000);
  if (n["analogue_gain"])
    s->analogue_gain = r.number(n["analogue_gain"], "source.analogue_gain", 1, 64);
  if (n["frame_rate_hz"])
    s->frame_rate_hz = r.number(n["frame_rate_hz"], "source.frame_rate_hz", 1, 2000);
  if (n["sensor_subdev"])
    s->sensor_subdev = r.text(n["sensor_subdev"], "source.sensor_subdev", 255);
  if (n["shutter"])
    s->rolling_shutter =
        r.choice(n["shutter"], "source.shutter", {"global", "rolling"}) == "rolling";
  if (n["line_time_ns"])
    s->line_time_ns = r.integer(n["line_time_ns"], "source.line_time_ns", 0, 1'000'000);
  if (const YAML::Node cams = n["cameras"]) {
    if (!cams.IsSequence() || cams.size() == 0 || cams.size() > 8)
      r.fail(cams, "source.cameras", "expected a list of 1 .. 8 rig camera names");
    for (std::size_t i = 0; i < cams.size(); ++i) {
      const std::string name = r.text(cams[i], "source.cameras[" + std::to_string(i) + "]", 64);
      for (const std::string& other : s->cameras)
        if (other == name) r.fail(cams[i], "source.cameras", "'" + name + "' appears twice");
      s->cameras.push_back(name);
    }
  }
  if (const YAML::Node w = n["window"]) {
    if (!w.IsSequence() || w.size() != 4)
      r.fail(w, "source.window", "expected [x, y, width, height]");
    s->window = source::Window{static_cast<int>(r.integer(w[0], "source.window[0]", 0, 16384)),
                               static_cast<int>(r.integer(w[1], "source.window[1]", 0, 16384)),
                               static_cast<int>(r.integer(w[2], "source.window[2]", 1, 16384)),
                               static_cast<int>(r.integer(w[3], "source.window[3]", 1, 16384))};
  }
}

void parse_output(const Reader& r, const YAML::Node& n, LpsdConfig* c) {
  r.check_map(n, "output",
              {"profile", "rate_hz", "talker", "sentences", "geoid_separation_m", "quality",
               "min_course_speed_mps", "minute_decimals"});
  if (n["profile"])
    c->output_profile = r.choice(n["profile"], "output.profile", {"gpsd", "agopengps", "custom"});
  c->output = c->output_profile == "agopengps" ? nmea::OutputConfig::agopengps_profile()
                                               : nmea::OutputConfig::gpsd_profile();
  if (n["rate_hz"]) c->rate_hz = r.number(n["rate_hz"], "output.rate_hz", 0.1, 50);
  {
    const double period_cs = 100.0 / c->rate_hz;  // NMEA times have centisecond resolution
    if (std::fabs(period_cs - std::round(period_cs)) > 1e-9)
      r.fail(n["rate_hz"], "output.rate_hz",
             "the epoch period 1/rate must be a whole number of centiseconds",
             "e.g. 1, 2, 5, 10, 20 or 25 Hz: NMEA times show hundredths of a second");
  }
  if (c->rate_hz > max_rate_hz(c->output_profile))
    r.fail(n["rate_hz"], "output.rate_hz",
           "at most " + std::to_string(static_cast<int>(max_rate_hz(c->output_profile))) +
               " Hz with profile " + c->output_profile,
           "AgIO drops fixes closer than 50 ms apart");
  if (n["talker"]) {
    const std::string t = r.text(n["talker"], "output.talker", 2);
    if (t.size() != 2 || !std::isupper(static_cast<unsigned char>(t[0])) ||
        !std::isupper(static_cast<unsigned char>(t[1])))
      r.fail(n["talker"], "output.talker", "expected two uppercase letters", "GN or GP");
    c->output.talker = t;
  }
  if (const YAML::Node s = n["sentences"]) {
    if (!s.IsSequence() || s.size() == 0)
      r.fail(s, "output.sentences", "expected a list, e.g. [RMC, VTG, HDT, GGA]");
    nmea::OutputConfig& o = c->output;
    o.rmc = o.vtg = o.hdt = o.gga = o.gst = o.zda = o.paogi = o.plps = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::string k = "output.sentences[" + std::to_string(i) + "]";
      const std::string v =
          r.choice(s[i], k, {"RMC", "VTG", "HDT", "GGA", "GST", "ZDA", "PAOGI", "PLPS"});
      bool* flag = v == "RMC"     ? &o.rmc
                   : v == "VTG"   ? &o.vtg
                   : v == "HDT"   ? &o.hdt
                   : v == "GGA"   ? &o.gga
                   : v == "GST"   ? &o.gst
                   : v == "ZDA"   ? &o.zda
                   : v == "PAOGI" ? &o.paogi
                                  : &o.plps;
      if (*flag) r.fail(s[i], k, v + " appears twice");
      *flag = true;
    }
  }
  if (n["geoid_separation_m"])
    c->output.geoid_separation_m =
        r.number(n["geoid_separation_m"], "output.geoid_separation_m", -150, 150);
  if (n["min_course_speed_mps"])
    c->output.min_course_speed_mps =
        r.number(n["min_course_speed_mps"], "output.min_course_speed_mps", 0, 10);
  if (n["minute_decimals"])
    c->output.minute_decimals =
        static_cast<int>(r.integer(n["minute_decimals"], "output.minute_decimals", 4, 8));
  if (const YAML::Node q = n["quality"]) {
    r.check_map(
        q, "output.quality",
        {"validated", "validated_over_sigma", "validated_max_sigma_m", "degraded", "coasting"});
    nmea::QualityMapping& m = c->output.quality;
    if (q["validated"])
      m.validated = static_cast<int>(r.integer(q["validated"], "output.quality.validated", 1, 8));
    if (q["validated_over_sigma"])
      m.validated_over_sigma = static_cast<int>(
          r.integer(q["validated_over_sigma"], "output.quality.validated_over_sigma", 1, 8));
    if (q["validated_max_sigma_m"])
      m.validated_max_sigma_m =
          r.number(q["validated_max_sigma_m"], "output.quality.validated_max_sigma_m", 0, 100);
    if (q["degraded"])
      m.degraded = static_cast<int>(r.integer(q["degraded"], "output.quality.degraded", 1, 8));
    if (q["coasting"])
      m.coasting = static_cast<int>(r.integer(q["coasting"], "output.quality.coasting", 1, 8));
  }
  try {
    c->output.validate();
  } catch (const nmea::ConfigError& e) {
    r.fail(n, "output", e.what());
  }
}

}  // namespace

double max_rate_hz(const std::string& profile) { return profile == "agopengps" ? 20.0 : 50.0; }

LpsdConfig parse_config(const std::string& yaml_text, const std::string& source,
                        const std::string& base_dir) {
  const Reader r(source);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ":" + std::to_string(e.mark.line + 1) +
                      ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw ConfigError(source + ": expected a mapping (see docs/lpsd.md)");
  r.check_map(root, "",
              {"map", "rig", "source", "detection", "beacons", "resection", "filter", "output",
               "serial", "maintenance", "drift", "realtime"});
  LpsdConfig c;
  c.source_file = source;
  c.output = nmea::OutputConfig::gpsd_profile();
  if (!root["map"]) r.fail(root, "map", "required", "map: {file: beacon_map.yaml}");
  r.check_map(root["map"], "map", {"file"});
  if (!root["map"]["file"]) r.fail(root["map"], "map.file", "required");
  c.map_file = resolve(base_dir, r.text(root["map"]["file"], "map.file", 4096));

  if (!root["rig"])
    r.fail(root, "rig", "required", "rig: {cameras: [...]} (docs/camera_models.md)");
  try {
    c.rig = camera::parse_rig_config(root["rig"], source, base_dir, "rig.");
  } catch (const camera::CalibrationError& e) {
    throw ConfigError(e.what());
  }

  if (!root["source"])
    r.fail(root, "source", "required", "source: {kind: synthetic, scenario: ...}");
  parse_source(r, root["source"], base_dir, &c.source);

  if (const YAML::Node d = root["detection"]) {
    r.check_map(d, "detection",
                {"dn_per_e", "read_noise_e", "black_level_dn", "psf_sigma_px",
                 "reject_one_frame_events", "image_motion_compensation", "window_control"});
    if (d["dn_per_e"])
      c.detection.dn_per_e = r.number(d["dn_per_e"], "detection.dn_per_e", 1e-4, 100);
    if (d["read_noise_e"])
      c.detection.read_noise_e = r.number(d["read_noise_e"], "detection.read_noise_e", 0, 1000);
    if (d["black_level_dn"])
      c.detection.black_level_dn =
          r.number(d["black_level_dn"], "detection.black_level_dn", 0, 65535);
    if (d["psf_sigma_px"])
      c.detection.psf_sigma_px = r.number(d["psf_sigma_px"], "detection.psf_sigma_px", 0.2, 10);
    if (d["reject_one_frame_events"])
      c.detection.reject_one_frame_events =
          r.boolean(d["reject_one_frame_events"], "detection.reject_one_frame_events");
    if (d["image_motion_compensation"])
      c.detection.image_motion_compensation =
          r.boolean(d["image_motion_compensation"], "detection.image_motion_compensation");
    if (d["window_control"])
      c.detection.window_control = r.boolean(d["window_control"], "detection.window_control");
  }
  if (c.source.kind != SourceKind::kSynthetic &&
      !(c.detection.dn_per_e && c.detection.read_noise_e && c.detection.black_level_dn))
    r.fail(root["detection"] ? root["detection"] : root, "detection",
           "dn_per_e, read_noise_e and black_level_dn are required for a real camera or replay",
           "the sensor's conversion gain, read noise and black level");
  if (const YAML::Node b = root["beacons"]) {
    r.check_map(b, "beacons", {"camera_fps", "frames_per_chip"});
    if (b["camera_fps"])
      c.beacons.camera_fps = r.number(b["camera_fps"], "beacons.camera_fps", 1, 10000);
    if (b["frames_per_chip"])
      c.beacons.frames_per_chip =
          static_cast<int>(r.integer(b["frames_per_chip"], "beacons.frames_per_chip", 2, 16));
  }
  if (c.source.kind != SourceKind::kSynthetic &&
      !(c.beacons.camera_fps && c.beacons.frames_per_chip))
    r.fail(root["beacons"] ? root["beacons"] : root, "beacons",
           "camera_fps and frames_per_chip are required", "beacond's timing section");

  if (const YAML::Node s = root["resection"]) {
    r.check_map(s, "resection",
                {"false_alarm_probability", "missed_detection_probability", "half_space",
                 "exclusion", "min_bearing_sigma_deg", "fused_sigma_scale", "motion_compensation",
                 "carry_over_s", "carry_over_max_motion_ratio"});
    if (s["false_alarm_probability"])
      c.estimator.false_alarm_probability =
          r.number(s["false_alarm_probability"], "resection.false_alarm_probability", 1e-9, 0.5);
    if (s["missed_detection_probability"])
      c.estimator.missed_detection_probability = r.number(
          s["missed_detection_probability"], "resection.missed_detection_probability", 1e-9, 0.5);
    if (s["half_space"]) {
      const std::string h =
          r.choice(s["half_space"], "resection.half_space", {"up", "down", "none"});
      c.estimator.half_space = h == "up"     ? resect::HalfSpace::kUp
                               : h == "down" ? resect::HalfSpace::kDown
                                             : resect::HalfSpace::kNone;
    }
    if (s["exclusion"])
      c.estimator.try_exclusion = r.boolean(s["exclusion"], "resection.exclusion");
    if (s["min_bearing_sigma_deg"])
      c.min_bearing_sigma_deg =
          r.number(s["min_bearing_sigma_deg"], "resection.min_bearing_sigma_deg", 1e-6, 10);
    if (s["fused_sigma_scale"])
      c.fused_sigma_scale = r.number(s["fused_sigma_scale"], "resection.fused_sigma_scale", 1, 100);
    if (s["motion_compensation"])
      c.motion_compensation = r.boolean(s["motion_compensation"], "resection.motion_compensation");
    if (s["carry_over_s"])
      c.carry_over_s = r.number(s["carry_over_s"], "resection.carry_over_s", 0, 1);
    if (s["carry_over_max_motion_ratio"])
      c.carry_over_max_motion_ratio = r.number(s["carry_over_max_motion_ratio"],
                                               "resection.carry_over_max_motion_ratio", 0, 1e6);
  } else {
    c.estimator.half_space = resect::HalfSpace::kNone;
  }
  if (const YAML::Node f = root["filter"]) {
    r.check_map(f, "filter",
                {"accel_psd_horizontal", "accel_psd_vertical", "angular_accel_psd", "max_coast_s",
                 "gate_probability", "reinit_after_rejections", "quiet_accel_psd_horizontal",
                 "quiet_mean_duration_s", "manoeuvre_mean_duration_s"});
    filter::FilterConfig& fc = c.filter;
    if (f["accel_psd_horizontal"])
      fc.accel_psd_horizontal =
          r.number(f["accel_psd_horizontal"], "filter.accel_psd_horizontal", 1e-6, 1e4);
    if (f["accel_psd_vertical"])
      fc.accel_psd_vertical =
          r.number(f["accel_psd_vertical"], "filter.accel_psd_vertical", 1e-6, 1e4);
    if (f["angular_accel_psd"])
      fc.angular_accel_psd =
          r.number(f["angular_accel_psd"], "filter.angular_accel_psd", 1e-8, 1e4);
    if (f["max_coast_s"]) fc.max_coast_s = r.number(f["max_coast_s"], "filter.max_coast_s", 0, 10);
    if (f["gate_probability"])
      fc.gate_probability = r.number(f["gate_probability"], "filter.gate_probability", 1e-12, 0.5);
    if (f["quiet_accel_psd_horizontal"])
      fc.quiet_accel_psd_horizontal =
          r.number(f["quiet_accel_psd_horizontal"], "filter.quiet_accel_psd_horizontal", 0, 1e4);
    if (f["quiet_mean_duration_s"])
      fc.quiet_mean_duration_s =
          r.number(f["quiet_mean_duration_s"], "filter.quiet_mean_duration_s", 0.01, 1e6);
    if (f["manoeuvre_mean_duration_s"])
      fc.manoeuvre_mean_duration_s =
          r.number(f["manoeuvre_mean_duration_s"], "filter.manoeuvre_mean_duration_s", 0.01, 1e6);
    if (f["reinit_after_rejections"])
      fc.reinit_after_rejections = static_cast<int>(
          r.integer(f["reinit_after_rejections"], "filter.reinit_after_rejections", 1, 1000));
    try {
      fc.validate();
    } catch (const std::invalid_argument& e) {
      r.fail(f, "filter", e.what());
    }
  }
  if (root["output"]) parse_output(r, root["output"], &c);
  if (const YAML::Node s = root["serial"]) {
    r.check_map(s, "serial", {"port", "baud"});
    if (s["port"]) c.serial_port = r.text(s["port"], "serial.port", 4096);
    if (s["baud"]) {
      c.baud = static_cast<int>(r.integer(s["baud"], "serial.baud", 1, 4'000'000));
      if (!serial::supported_baud(c.baud))
        r.fail(s["baud"], "serial.baud", "not a supported rate", serial::supported_bauds());
    }
  }
  if (const YAML::Node m = root["maintenance"]) {
    r.check_map(m, "maintenance",
                {"unlock_code", "store_dir", "unlock_timeout_s", "firmware_self_test_s"});
    if (m["unlock_code"]) {
      c.maintenance.unlock_code = m["unlock_code"].IsScalar() ? m["unlock_code"].Scalar() : "";
      if (c.maintenance.unlock_code.find_first_of(",*$!\\^~") != std::string::npos)
        r.fail(m["unlock_code"], "maintenance.unlock_code", "must not contain , * $ ! \\ ^ ~");
    }
    if (m["store_dir"])
      c.maintenance.store_dir =
          resolve(base_dir, r.text(m["store_dir"], "maintenance.store_dir", 4096));
    if (m["unlock_timeout_s"])
      c.maintenance.unlock_timeout_s =
          r.number(m["unlock_timeout_s"], "maintenance.unlock_timeout_s", 1, 86400);
    if (m["firmware_self_test_s"])
      c.maintenance.firmware_self_test_s =
          r.number(m["firmware_self_test_s"], "maintenance.firmware_self_test_s", 1, 600);
  }
  if (const YAML::Node d = root["drift"]) {
    // The drift monitor (docs/lpsd.md "Drift monitor"); angles in degrees at this edge.
    r.check_map(d, "drift",
                {"enabled", "time_constant_s", "residual_sigma_floor_deg", "max_residual_deg",
                 "max_sigma_deg", "min_rotation_deg", "flag_chi2", "hold_s", "clear_rotation_deg",
                 "clear_chi2", "clear_hold_s", "min_speed_mps", "min_accumulated_s", "bins"});
    drift::DriftConfig& dc = c.drift;
    constexpr double kRad = M_PI / 180.0;
    if (d["enabled"]) dc.enabled = r.boolean(d["enabled"], "drift.enabled");
    if (d["time_constant_s"])
      dc.time_constant_s = r.number(d["time_constant_s"], "drift.time_constant_s", 1, 3600);
    const auto angle = [&](const char* key, double lo_deg, double hi_deg, double* out) {
      if (d[key]) *out = kRad * r.number(d[key], std::string("drift.") + key, lo_deg, hi_deg);
    };
    angle("residual_sigma_floor_deg", 1e-4, 0.5, &dc.residual_sigma_floor_rad);
    angle("max_residual_deg", 0.01, 10, &dc.max_residual_rad);
    angle("max_sigma_deg", 1e-3, 10, &dc.max_sigma_rad);
    angle("min_rotation_deg", 0, 10, &dc.min_rotation_rad);
    angle("clear_rotation_deg", 0, 10, &dc.clear_rotation_rad);
    if (d["flag_chi2"]) dc.flag_chi2 = r.number(d["flag_chi2"], "drift.flag_chi2", 1e-3, 1e9);
    if (d["clear_chi2"]) dc.clear_chi2 = r.number(d["clear_chi2"], "drift.clear_chi2", 0, 1e9);
    if (d["hold_s"]) dc.hold_s = r.number(d["hold_s"], "drift.hold_s", 0, 600);
    if (d["clear_hold_s"])
      dc.clear_hold_s = r.number(d["clear_hold_s"], "drift.clear_hold_s", 0, 3600);
    if (d["min_speed_mps"])
      dc.min_speed_mps = r.number(d["min_speed_mps"], "drift.min_speed_mps", 0, 50);
    if (d["min_accumulated_s"])
      dc.min_accumulated_s = r.number(d["min_accumulated_s"], "drift.min_accumulated_s", 0, 3600);
    if (d["bins"]) dc.bins = static_cast<int>(r.integer(d["bins"], "drift.bins", 1, 64));
    try {
      dc.validate();
    } catch (const std::invalid_argument& e) {
      r.fail(d, "drift", e.what());
    }
  }
  if (const YAML::Node rt = root["realtime"]) {
    r.check_map(rt, "realtime", {"enabled", "priority"});
    if (rt["enabled"]) c.realtime = r.boolean(rt["enabled"], "realtime.enabled");
    if (rt["priority"])
      c.rt_priority = static_cast<int>(r.integer(rt["priority"], "realtime.priority", 1, 99));
  }
  return c;
}

LpsdConfig load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot read the configuration (missing or unreadable)");
  std::ostringstream text;
  text << in.rdbuf();
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  return parse_config(text.str(), path, base.string());
}

}  // namespace lps::lpsd
