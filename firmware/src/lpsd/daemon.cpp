// lpsd's daemon loop: see daemon.hpp.
#include "lpsd/daemon.hpp"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "resect/geometry.hpp"
#include "rt/realtime.hpp"
#include "sim/scenario.hpp"
#include "sim/synthetic_camera.hpp"
#if defined(LPS_HAVE_LIBCAMERA)
#include "source/libcamera_source.hpp"
#endif
#include "source/replay_source.hpp"
#include "source/threaded_source.hpp"

namespace lps::lpsd {
namespace {

namespace fs = std::filesystem;

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
std::int64_t mono_ns() { return clock_ns(CLOCK_MONOTONIC); }

// CLOCK_REALTIME - CLOCK_MONOTONIC, from a monotonic reading bracketing the realtime one.
std::int64_t realtime_offset_ns() {
  const std::int64_t a = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t r = clock_ns(CLOCK_REALTIME);
  const std::int64_t b = clock_ns(CLOCK_MONOTONIC);
  return r - (a + (b - a) / 2);
}

void sleep_until(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = deadline_ns / 1'000'000'000;
  ts.tv_nsec = deadline_ns % 1'000'000'000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::size_t put(std::span<char> out, std::size_t at, std::string_view s) {
  const std::size_t n = std::min(s.size(), out.size() > at ? out.size() - at : 0);
  std::memcpy(out.data() + at, s.data(), n);
  return at + n;
}

std::string fmt(double v, int decimals) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

std::optional<double> parse_number(std::string_view s) {
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

bool file_exists(const std::string& p) {
  struct stat st {};
  return !p.empty() && ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// The synthetic camera's beacons must be where the map says (a survey error is a real thing to
// simulate, so a difference is reported, not refused).
void compare_map_with_scenario(const map::BeaconMap& m, const sim::Scenario& s) {
  for (const sim::Beacon& b : s.beacons.beacons) {
    const map::MapBeacon* mb = m.find(b.id);
    if (!mb) {
      std::fprintf(stderr, "lpsd: warning: scenario beacon %u is not in the beacon map\n", b.id);
    } else if ((mb->position_m - b.position_m).norm() > 0.01) {
      std::fprintf(stderr, "lpsd: warning: beacon %u is %.3f m from where the map puts it\n", b.id,
                   (mb->position_m - b.position_m).norm());
    }
  }
}

}  // namespace

std::unique_ptr<serial::SerialLink> open_link(const std::string& spec, int baud) {
  if (spec == "-") return std::make_unique<serial::SerialLink>(serial::SerialLink::open_stdout());
  if (spec.rfind("pty:", 0) == 0)
    return std::make_unique<serial::SerialLink>(serial::SerialLink::open_pty(spec.substr(4), baud));
  if (spec.rfind("file:", 0) == 0)
    return std::make_unique<serial::SerialLink>(serial::SerialLink::open_file(spec.substr(5)));
  return std::make_unique<serial::SerialLink>(serial::SerialLink::open_device(spec, baud));
}

Daemon::ScratchDir::~ScratchDir() {
  if (path.empty()) return;
  std::error_code ec;
  fs::remove_all(path, ec);  // best effort: a leftover empty directory in /tmp is harmless
}

Daemon::Daemon(const DaemonOptions& options) : options_(options) {
  config_ = load_config(options_.config_path);
  if (options_.serial) config_.serial_port = *options_.serial;
  if (options_.baud) {
    if (!serial::supported_baud(*options_.baud))
      throw ConfigError("--baud " + std::to_string(*options_.baud) + ": not a supported rate (" +
                        serial::supported_bauds() + ")");
    config_.baud = *options_.baud;
  }
  if (options_.store_dir) config_.maintenance.store_dir = *options_.store_dir;

  // The store: uploads land here; its map and calibration win over the config's paths.
  std::string store_dir = config_.maintenance.store_dir;
  const bool have_store = !store_dir.empty();
  if (!have_store) {
    const char* tmpdir = std::getenv("TMPDIR");
    std::string tmpl = std::string(tmpdir && *tmpdir ? tmpdir : "/tmp") + "/lpsd-nostore-XXXXXX";
    if (!mkdtemp(tmpl.data()))
      throw std::runtime_error("cannot create a temporary store in " + tmpl + ": " +
                               std::strerror(errno));
    store_dir = tmpl;
    scratch_store_.path = store_dir;
  }
  std::error_code ec;
  fs::create_directories(store_dir, ec);
  if (ec) throw ConfigError("maintenance.store_dir " + store_dir + ": " + ec.message());
  protocol::FileStoreConfig sc;
  sc.directory = store_dir;
  store_ = std::make_unique<protocol::FileStore>(sc);
  // Without a configured store the temporary one only satisfies the server: check_upload
  // refuses every upload.

  const std::string stored_map = have_store ? store_->current_path(protocol::FileKind::kMap) : "";
  map_ = std::make_unique<map::BeaconMap>(
      map::load_beacon_map(file_exists(stored_map) ? stored_map : config_.map_file));
  const std::string stored_cal =
      have_store ? store_->current_path(protocol::FileKind::kCalibration) : "";
  try {
    rig_ = std::make_unique<camera::Rig>(camera::build_rig(
        file_exists(stored_cal) ? camera::load_rig_config(stored_cal) : config_.rig));
  } catch (const camera::CalibrationError& e) {
    throw ConfigError(e.what());
  }

  // Which rig camera each source is: source.cameras (names), else the rig's first camera.
  if (config_.source.cameras.empty()) {
    camera_indices_ = {0};
  } else {
    for (const std::string& name : config_.source.cameras) {
      const std::size_t i = rig_->find(name);
      if (i >= rig_->size())
        throw ConfigError(config_.source_file + ": source.cameras: '" + name +
                          "' is not a camera of the rig");
      camera_indices_.push_back(i);
    }
    if (camera_indices_.size() > 1 && config_.source.kind != SourceKind::kSynthetic)
      throw ConfigError(config_.source_file +
                        ": source.cameras: several cameras need the synthetic source (one "
                        "libcamera or replay stream per lpsd today)");
  }
  DetectionParams& det = det_;
  switch (config_.source.kind) {
    case SourceKind::kSynthetic: {
      scenario_ = std::make_unique<sim::Scenario>(sim::load_scenario(config_.source.scenario));
      sim::Scenario& s = *scenario_;
      s.frames = 0;  // lpsd runs until told to stop
      // Put simulated time on this machine's monotonic clock.
      s.start_time_ns = mono_ns() + 200'000'000;
      det = detection_params(s);
      if ((config_.beacons.camera_fps && *config_.beacons.camera_fps != s.beacons.camera_fps) ||
          (config_.beacons.frames_per_chip &&
           *config_.beacons.frames_per_chip != s.beacons.frames_per_chip))
        throw ConfigError(config_.source_file +
                          ": beacons timing differs from the scenario's beacons (camera_fps " +
                          fmt(s.beacons.camera_fps, 1) + ", frames_per_chip " +
                          std::to_string(s.beacons.frames_per_chip) + ")");
      compare_map_with_scenario(*map_, s);
      readout_line_ns_ = s.sensor.line_time_us * 1e3;
      // One simulated camera per rig camera, mounted where the rig says, each with its own
      // sensor noise (seed); the beacons (clocks resolved at load) are the same world.
      const Eigen::Matrix3d forward = sim::mount_rotation(Eigen::Vector3d::Zero());
      for (std::size_t k = 0; k < camera_indices_.size(); ++k) {
        sim::Scenario sk = s;
        const camera::RigCamera& rc = rig_->camera(camera_indices_[k]);
        if (camera_indices_.size() > 1 || !config_.source.cameras.empty()) {
          const resect::RollPitchYaw rpy =
              resect::roll_pitch_yaw(rc.R_body_camera * forward.transpose());
          sk.vehicle.camera_position_m = rc.t_body_camera_m;
          sk.vehicle.camera_rpy_deg =
              Eigen::Vector3d(rpy.roll_rad, rpy.pitch_rad, rpy.yaw_rad) * 180.0 / M_PI;
          sk.seed = s.seed + 1000003ull * k;
        }
        sk.vehicle.camera_name = rc.name;  // vehicle.mount_error names the camera it bumps
        // Each simulated camera renders in its own producer thread into a pool of frame
        // buffers and releases a frame when its readout would end, as a real camera does.
        source::ThreadedSourceConfig tc;
        tc.realtime = config_.source.pace == Pacing::kRealtime;
        tc.readout_line_ns = static_cast<std::int64_t>(std::llround(readout_line_ns_));
        // 32 buffers: rendering runs up to 100 ms ahead at 300 fps, so a stall of the rendering
        // thread shorter than that delays no frame (0.28 MB resident each with the 1456x96
        // window). On the shared 2-core VM threads stall for 50-150 ms at times (docs/lpsd.md).
        tc.pool_frames = 32;
        auto threaded = std::make_unique<source::ThreadedSource>(
            std::make_unique<sim::SyntheticCamera>(sk), tc);
        producers_.push_back(threaded.get());
        sources_.push_back(std::move(threaded));
      }
      source_text_ = "synthetic";
      trajectory_ = std::make_unique<sim::TrajectoryModel>(s.vehicle, s.scene.vibration, s.seed);
      break;
    }
    case SourceKind::kReplay: {
      source::ReplayConfig rc;
      rc.path = config_.source.replay;
      sources_.push_back(std::make_unique<source::ReplaySource>(rc));
      source_text_ = "replay";
      break;
    }
    case SourceKind::kLibcamera: {
#if defined(LPS_HAVE_LIBCAMERA)
      source::LibcameraConfig lc;
      lc.camera = config_.source.camera;
      lc.mode_width = config_.source.mode_width;
      lc.mode_height = config_.source.mode_height;
      lc.bit_depth = config_.source.bit_depth;
      lc.exposure_us = config_.source.exposure_us;
      lc.analogue_gain = config_.source.analogue_gain;
      const auto period_us =
          static_cast<std::int64_t>(std::llround(1e6 / config_.source.frame_rate_hz));
      lc.frame_duration_min_us = lc.frame_duration_max_us = period_us;
      lc.sensor_subdev = config_.source.sensor_subdev;
      lc.rolling_shutter = config_.source.rolling_shutter;
      lc.line_time_ns = config_.source.line_time_ns;
      sources_.push_back(std::make_unique<source::LibcameraSource>(lc));
      source_text_ = "libcamera";
      break;
#else
      throw ConfigError(config_.source_file +
                        ": source.kind libcamera: this lpsd was built without libcamera "
                        "(configure with -DLPS_WITH_HARDWARE=ON)");
#endif
    }
  }
  if (config_.source.kind != SourceKind::kSynthetic) {
    const double dn = *config_.detection.dn_per_e;
    det.noise = {dn, *config_.detection.read_noise_e * dn, *config_.detection.black_level_dn};
    det.chip_period_ns = static_cast<double>(
        std::llround(*config_.beacons.frames_per_chip * 1e9 / *config_.beacons.camera_fps));
    det.frames_per_chip = *config_.beacons.frames_per_chip;
  }
  if (config_.detection.psf_sigma_px) det.psf_sigma_px = *config_.detection.psf_sigma_px;
  det.reject_one_frame_events = config_.detection.reject_one_frame_events;
  det.image_motion_compensation = config_.detection.image_motion_compensation;
  realtime_ =
      config_.source.pace == Pacing::kRealtime || config_.source.kind == SourceKind::kLibcamera;

  const source::SensorInfo& info = sources_[0]->sensor();
  sensor_text_ = std::to_string(info.full_width) + "x" + std::to_string(info.full_height);
  std::vector<source::SensorInfo> sensors;
  for (const auto& src : sources_) sensors.push_back(src->sensor());
  PipelineConfig pc;
  pc.epoch_period_ns = static_cast<std::int64_t>(std::llround(1e9 / config_.rate_hz));
  pc.estimator = config_.estimator;
  pc.filter = config_.filter;
  pc.filter.keep_motion_on_reinit = true;  // lpsd compensates motion with it (docs: pose filter)
  pc.min_bearing_sigma_rad = config_.min_bearing_sigma_deg * M_PI / 180.0;
  pc.fused_sigma_scale = config_.fused_sigma_scale;
  pc.motion_compensation = config_.motion_compensation;
  pc.camera_indices = camera_indices_;
  pc.carry_over_ns = static_cast<std::int64_t>(std::llround(config_.carry_over_s * 1e9));
  pc.max_carried_motion_ratio = config_.carry_over_max_motion_ratio;
  pc.drift = config_.drift;
  try {
    pipeline_ = std::make_unique<Pipeline>(*map_, *rig_, sensors, det, pc);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(config_.source_file + ": " + e.what());
  }
  if (config_.detection.window_control)
    windows_ = std::make_unique<decode::WindowController>(info.full_width, info.full_height);
  writer_ = std::make_unique<nmea::EpochWriter>(config_.output, geo::LocalFrame(map_->origin()));

  link_ = open_link(config_.serial_port, config_.baud);
  // The line must carry the epochs: a worst-case epoch at the rate within 90 % of the baud.
  {
    nmea::EpochInput in;
    in.utc_ns = 1'800'000'000'000'000'000;
    in.integrity = nmea::Integrity::kValidated;
    in.velocity_world_mps = geo::Vec3(-12.345, -12.345, 0);
    in.position_covariance_world_m2 = geo::Mat3::Identity() * 1e-4;
    in.rpy_sigma_rad = geo::Vec3::Constant(1e-3);
    in.age_s = 0.1;
    in.yaw_rate_dps = -12.3;
    in.beacons_used = 12;
    in.protection_level_m = 1.234;
    if (writer_->build(in) == nmea::EpochStatus::kOk) {
      const double load = link_->line_seconds(writer_->view().size()) * config_.rate_hz;
      if (load > 0.9)
        throw ConfigError("serial link: " + std::to_string(writer_->view().size()) +
                          "-byte epochs at " + fmt(config_.rate_hz, 1) + " Hz need " +
                          fmt(100 * load, 0) + " % of " + std::to_string(config_.baud) +
                          " baud (raise serial.baud or lower output.rate_hz)");
    }
  }
  if (!options_.truth_path.empty()) {
    if (!trajectory_)
      throw ConfigError("--truth needs the synthetic source (only a simulation knows the truth)");
    truth_ = std::fopen(options_.truth_path.c_str(), "w");
    if (!truth_) throw ConfigError("--truth " + options_.truth_path + ": " + std::strerror(errno));
    std::fputs("t_utc_ns,x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg\n", truth_);
  }
  if (!options_.observations_path.empty()) {
    observations_ = std::fopen(options_.observations_path.c_str(), "w");
    if (!observations_)
      throw ConfigError("--observations " + options_.observations_path + ": " +
                        std::strerror(errno));
    // The header names what the pixels mean: the config (rig, calibration, map) they came with.
    nlohmann::json h;
    h["type"] = "header";
    h["format"] = "lps-observations";
    h["version"] = 1;
    h["writer"] = kVersion;
    h["config"] = fs::absolute(options_.config_path).string();
    h["map"] = map_->description();
    nlohmann::json cams = nlohmann::json::array();
    for (std::size_t k = 0; k < camera_indices_.size(); ++k)
      cams.push_back(rig_->camera(camera_indices_[k]).name);
    h["cameras"] = cams;
    h["sensor"] = sensor_text_;
    std::fprintf(observations_, "%s\n", h.dump().c_str());
  }
  protocol::MaintenanceConfig mc;
  mc.unlock_code = have_store ? config_.maintenance.unlock_code : "";
  mc.unlock_timeout_ns = static_cast<std::int64_t>(config_.maintenance.unlock_timeout_s * 1e9);
  protocol::MaintenanceBackend& backend = *this;
  server_ = std::make_unique<protocol::MaintenanceServer>(mc, backend, *store_);
  if (!options_.quiet)
    std::fprintf(stderr, "lpsd: %s, %s %s, %zu beacons, output %s at %.1f Hz on %s\n", kVersion,
                 source_text_.c_str(), sensor_text_.c_str(), map_->beacons().size(),
                 config_.output_profile.c_str(), config_.rate_hz, link_->description().c_str());
}

Daemon::~Daemon() {
  if (truth_) std::fclose(truth_);
  if (observations_) std::fclose(observations_);
}

void Daemon::log_observations(std::size_t source_index) {
  // One line per identified centroid: what in-field calibration refines against (docs/lpsd.md).
  const std::string& cam = rig_->camera(pipeline_->camera_of(source_index)).name;
  for (const decode::Observation& o : pipeline_->last_observations(source_index))
    std::fprintf(observations_,
                 "{\"type\":\"observation\",\"t_ns\":%lld,\"camera\":\"%s\",\"id\":%u,"
                 "\"x\":%.4f,\"y\":%.4f,\"sigma_px\":%.4f}\n",
                 static_cast<long long>(o.t_ns), cam.c_str(), o.id, o.x, o.y, o.sigma_px);
}

void Daemon::log_epoch(const EpochResult& e) {
  if (!e.state) return;
  const resect::RollPitchYaw rpy = resect::roll_pitch_yaw(e.state->pose.R_world_body);
  const resect::Vec3& p = e.state->pose.position_m;
  std::fprintf(observations_,
               "{\"type\":\"epoch\",\"t_ns\":%lld,\"utc_ns\":%lld,\"integrity\":\"%s\","
               "\"beacons\":%d,\"position_m\":[%.4f,%.4f,%.4f],"
               "\"rpy_deg\":[%.5f,%.5f,%.5f],\"quiet\":%.4f}\n",
               static_cast<long long>(e.t_ref_ns), static_cast<long long>(e.utc_ns),
               std::string(nmea::to_string(e.integrity)).c_str(), e.beacons_used, p.x(), p.y(),
               p.z(), rpy.roll_rad * 180 / M_PI, rpy.pitch_rad * 180 / M_PI,
               rpy.yaw_rad * 180 / M_PI, e.state->quiet_probability);
}

bool Daemon::apply_output(const nmea::OutputConfig& out, double rate_hz) {
  try {
    out.validate();
    if (rate_hz > max_rate_hz(config_.output_profile) || rate_hz < 0.1) return false;
    const double period_cs = 100.0 / rate_hz;
    if (std::fabs(period_cs - std::round(period_cs)) > 1e-9) return false;
    auto w = std::make_unique<nmea::EpochWriter>(out, geo::LocalFrame(map_->origin()));
    writer_ = std::move(w);
  } catch (const std::exception&) {
    return false;
  }
  config_.output = out;
  config_.rate_hz = rate_hz;
  pipeline_->set_epoch_period(static_cast<std::int64_t>(std::llround(1e9 / rate_hz)));
  return true;
}

std::optional<std::size_t> Daemon::get_parameter(std::string_view name, std::span<char> out) {
  const nmea::OutputConfig& o = config_.output;
  std::string v;
  if (name == "output.rate_hz")
    v = fmt(config_.rate_hz, 2);
  else if (name == "output.talker")
    v = o.talker;
  else if (name == "output.profile")
    v = config_.output_profile;
  else if (name == "output.rmc")
    v = o.rmc ? "1" : "0";
  else if (name == "output.vtg")
    v = o.vtg ? "1" : "0";
  else if (name == "output.hdt")
    v = o.hdt ? "1" : "0";
  else if (name == "output.gga")
    v = o.gga ? "1" : "0";
  else if (name == "output.gst")
    v = o.gst ? "1" : "0";
  else if (name == "output.zda")
    v = o.zda ? "1" : "0";
  else if (name == "output.paogi")
    v = o.paogi ? "1" : "0";
  else if (name == "output.plps")
    v = o.plps ? "1" : "0";
  else if (name == "output.quality.validated_max_sigma_m")
    v = fmt(o.quality.validated_max_sigma_m, 4);
  else if (name == "filter.max_coast_s")
    v = fmt(pipeline_->config().filter.max_coast_s, 3);
  else if (name == "serial.baud")
    v = std::to_string(config_.baud);
  else if (name == "sensor.size")
    v = sensor_text_;
  else if (name == "drift" && pipeline_->drift())
    v = pipeline_->drift_parameter();
  else
    return std::nullopt;
  return put(out, 0, v);
}

protocol::Reason Daemon::set_parameter(std::string_view name, std::string_view value) {
  nmea::OutputConfig o = config_.output;
  double rate = config_.rate_hz;
  auto flag = [&](bool* f) {
    if (value != "0" && value != "1") return false;
    *f = value == "1";
    return true;
  };
  bool ok = false;
  if (name == "output.rate_hz") {
    const auto v = parse_number(value);
    ok = v.has_value();
    if (ok) rate = *v;
  } else if (name == "output.talker") {
    ok = value.size() == 2 && std::isupper(static_cast<unsigned char>(value[0])) &&
         std::isupper(static_cast<unsigned char>(value[1]));
    if (ok) o.talker = std::string(value);
  } else if (name == "output.rmc")
    ok = flag(&o.rmc);
  else if (name == "output.vtg")
    ok = flag(&o.vtg);
  else if (name == "output.hdt")
    ok = flag(&o.hdt);
  else if (name == "output.gga")
    ok = flag(&o.gga);
  else if (name == "output.gst")
    ok = flag(&o.gst);
  else if (name == "output.zda")
    ok = flag(&o.zda);
  else if (name == "output.paogi")
    ok = flag(&o.paogi);
  else if (name == "output.plps")
    ok = flag(&o.plps);
  else if (name == "output.quality.validated_max_sigma_m") {
    const auto v = parse_number(value);
    ok = v && *v >= 0 && *v <= 100;
    if (ok) o.quality.validated_max_sigma_m = *v;
  } else if (name == "filter.max_coast_s") {
    const auto v = parse_number(value);
    if (!v || *v < 0 || *v > 10) return protocol::Reason::kBadValue;
    try {
      pipeline_->set_filter_max_coast(*v);
    } catch (const std::exception&) {
      return protocol::Reason::kBadValue;
    }
    return protocol::Reason::kOk;
  } else if (name == "output.profile" || name == "serial.baud" || name == "sensor.size" ||
             name == "drift") {
    return protocol::Reason::kBadValue;  // read-only here: upload a config and restart
  } else {
    return protocol::Reason::kUnknownParam;
  }
  if (!ok || !apply_output(o, rate)) return protocol::Reason::kBadValue;
  // The new output must still fit the line.
  return protocol::Reason::kOk;
}

void Daemon::latency_percentiles(double* p50, double* p99, double* max) const {
  percentiles(latency_ns_, p50, p99, max);
}

void Daemon::percentiles(const std::array<std::int64_t, kLatencies>& ring, double* p50, double* p99,
                         double* max) const {
  const std::size_t n = latency_count_;
  *p50 = *p99 = *max = 0;
  if (n == 0) return;
  std::copy(ring.begin(), ring.begin() + static_cast<std::ptrdiff_t>(n), latency_scratch_.begin());
  auto* b = latency_scratch_.data();
  std::sort(b, b + n);
  *p50 = 1e-6 * static_cast<double>(b[(n - 1) / 2]);
  *p99 = 1e-6 * static_cast<double>(
                    b[static_cast<std::size_t>(std::floor(0.99 * static_cast<double>(n - 1)))]);
  *max = 1e-6 * static_cast<double>(b[n - 1]);
}

std::size_t Daemon::status(std::span<char> out) {
  const EpochResult& e = last_epoch_;
  double p50 = 0, p99 = 0, mx = 0;
  latency_percentiles(&p50, &p99, &mx);
  std::string s = "state=" + std::string(nmea::to_string(e.integrity)) +
                  ",beacons=" + std::to_string(e.beacons_used) +
                  ",excluded=" + std::to_string(e.beacons_excluded) +
                  ",seen=" + std::to_string(e.beacons_seen);
  if (e.state) {
    const double sh = std::sqrt(e.state->covariance(0, 0) + e.state->covariance(1, 1));
    s += ",sigma_h_m=" + fmt(sh, 3);
  }
  s += ",latency_p50_ms=" + (realtime_ ? fmt(p50, 2) : std::string("na"));
  s += ",latency_p99_ms=" + (realtime_ ? fmt(p99, 2) : std::string("na"));
  s += ",epochs=" + std::to_string(summary_.epochs) +
       ",frames=" + std::to_string(pipeline_->stats().frames) +
       ",dropped=" + std::to_string(pipeline_->stats().dropped_frames) +
       ",uptime_s=" + fmt(1e-9 * static_cast<double>(mono_ns() - start_ns_), 0) +
       ",sensor=" + sensor_text_ + ",firmware=" + firmware_state_ +
       ",sched=" + (fifo_ ? "fifo" : "normal");
  s += pipeline_->drift_status(out.size() > s.size() ? out.size() - s.size() : 0);
  return put(out, 0, s);
}

protocol::Reason Daemon::check_upload(protocol::FileKind kind, const std::string& staged,
                                      std::string* detail) {
  if (config_.maintenance.store_dir.empty()) {
    *detail = "no maintenance.store_dir configured";
    return protocol::Reason::kBadValue;
  }
  try {
    switch (kind) {
      case protocol::FileKind::kMap:
        (void)map::load_beacon_map(staged);
        break;
      case protocol::FileKind::kCalibration: {
        const camera::Rig rig = camera::build_rig(camera::load_rig_config(staged));
        const camera::CameraModel& m = *rig.camera(0).model;
        const source::SensorInfo& info = sources_[0]->sensor();
        if (m.width() != info.full_width || m.height() != info.full_height) {
          *detail = "calibration is for " + std::to_string(m.width()) + "x" +
                    std::to_string(m.height()) + " but the sensor is " + sensor_text_;
          return protocol::Reason::kBadValue;
        }
        break;
      }
      case protocol::FileKind::kConfig:
        (void)parse_config(
            [&] {
              std::FILE* f = std::fopen(staged.c_str(), "rb");
              std::string t;
              if (!f) return t;
              char buf[4096];
              std::size_t n;
              while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) t.append(buf, n);
              std::fclose(f);
              return t;
            }(),
            "uploaded config", fs::absolute(fs::path(config_.source_file)).parent_path().string());
        break;
      case protocol::FileKind::kFirmware:
        break;  // started with --self-test after the commit, rolled back if that fails
    }
  } catch (const std::exception& ex) {
    std::string w = ex.what();
    const auto colon = w.find("': ");
    *detail = colon != std::string::npos ? w.substr(colon + 3) : w;
    std::fprintf(stderr, "lpsd: upload of %s refused: %s\n",
                 std::string(protocol::to_string(kind)).c_str(), ex.what());
    return protocol::Reason::kBadValue;
  }
  return protocol::Reason::kOk;
}

void Daemon::committed(protocol::FileKind kind) {
  try {
    switch (kind) {
      case protocol::FileKind::kMap: {
        auto m = std::make_unique<map::BeaconMap>(
            map::load_beacon_map(store_->current_path(protocol::FileKind::kMap)));
        pipeline_->set_map(*m);
        writer_ = std::make_unique<nmea::EpochWriter>(config_.output, geo::LocalFrame(m->origin()));
        map_ = std::move(m);
        break;
      }
      case protocol::FileKind::kCalibration: {
        auto rig = std::make_unique<camera::Rig>(camera::build_rig(
            camera::load_rig_config(store_->current_path(protocol::FileKind::kCalibration))));
        std::vector<source::SensorInfo> sensors;
        for (const auto& src : sources_) sensors.push_back(src->sensor());
        pipeline_ = std::make_unique<Pipeline>(*map_, *rig, sensors, det_, pipeline_->config());
        rig_ = std::move(rig);
        break;
      }
      case protocol::FileKind::kConfig:
        break;  // applies at the next start
      case protocol::FileKind::kFirmware: {
        // Start the new binary in self-test mode; a binary that does not start is rolled back.
        const std::string bin = store_->current_path(protocol::FileKind::kFirmware);
        const pid_t pid = fork();
        if (pid == 0) {
          const std::string cfg = fs::absolute(options_.config_path).string();
          execl(bin.c_str(), bin.c_str(), "--self-test", "--config", cfg.c_str(),
                static_cast<char*>(nullptr));
          _exit(127);
        }
        bool ok = false;
        if (pid > 0) {
          const std::int64_t deadline =
              mono_ns() + static_cast<std::int64_t>(config_.maintenance.firmware_self_test_s * 1e9);
          int st = 0;
          while (true) {
            const pid_t r = waitpid(pid, &st, WNOHANG);
            if (r == pid) {
              ok = WIFEXITED(st) && WEXITSTATUS(st) == 0;
              break;
            }
            if (mono_ns() > deadline) {
              kill(pid, SIGKILL);
              waitpid(pid, &st, 0);
              break;
            }
            sleep_until(mono_ns() + 5'000'000);
          }
        }
        if (ok) {
          firmware_state_ = "staged";
        } else {
          if (store_->rollback(protocol::FileKind::kFirmware) ==
              protocol::StoreError::kNoPrevious) {
            // The first firmware upload: there is nothing to go back to, so remove it.
            ::unlink(bin.c_str());
          }
          firmware_state_ = "rolled_back";
          std::fprintf(stderr, "lpsd: the uploaded firmware failed its self-test: rolled back\n");
        }
        break;
      }
    }
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "lpsd: applying the new %s failed: %s\n",
                 std::string(protocol::to_string(kind)).c_str(), ex.what());
  }
}

void Daemon::emit_epoch(const EpochResult& e) {
  const std::int64_t utc_ns = e.utc_ns != 0 ? e.utc_ns : e.t_ref_ns + utc_offset_ns_;
  if (have_emitted_ && utc_ns <= last_emitted_utc_ns_) {
    // Older than what the line already carried (a no-fix epoch written during a stall, then
    // the pipeline catching up on the gap): consumers need time to go forward; not written.
    ++summary_.dropped_epochs;
    return;
  }
  // Instants of the grid between the last epoch written and this one (the first frame came a
  // period after the start-up's no-fix epoch, so the pipeline's first epoch is one instant on)
  // get no-fix epochs first: the rate goes on (AgIO, gpsd), never a position not computed.
  const std::int64_t period = pipeline_->config().epoch_period_ns;
  if (have_emitted_ && utc_ns - last_emitted_utc_ns_ > period &&
      utc_ns - last_emitted_utc_ns_ <= Pipeline::kCatchUpNs)
    for (std::int64_t u = last_emitted_utc_ns_ + period; u < utc_ns; u += period)
      emit_epoch(no_fix_epoch(u));
  have_emitted_ = true;
  last_emitted_utc_ns_ = utc_ns;
  last_epoch_ = e;
  ++summary_.epochs;
  nmea::EpochInput in;
  in.utc_ns = utc_ns;
  in.integrity = e.integrity;
  if (e.state && e.integrity != nmea::Integrity::kNoFix) {
    const filter::FilterState& s = *e.state;
    in.position_world_m = s.pose.position_m;
    in.R_world_body = s.pose.R_world_body;
    in.velocity_world_mps = s.velocity_world_mps;
    in.position_covariance_world_m2 = s.covariance.block<3, 3>(0, 0);
    in.rpy_sigma_rad = s.covariance.block<3, 3>(6, 6).diagonal().cwiseSqrt();
    in.age_s = s.age_s;
    in.yaw_rate_dps = -s.angular_rate_body_rps.z() * 180.0 / M_PI;
    in.beacons_used = e.beacons_used;
    in.beacons_excluded = e.beacons_excluded;
    in.protection_level_m = e.protection_level_m;
  }
  if (e.drift) in.drift_letter = drift::drift_letter(*e.drift);
  switch (e.integrity) {
    case nmea::Integrity::kValidated:
      ++summary_.validated;
      break;
    case nmea::Integrity::kDegraded:
      ++summary_.degraded;
      break;
    case nmea::Integrity::kCoasting:
      ++summary_.coasting;
      break;
    case nmea::Integrity::kNoFix:
      ++summary_.no_fix;
      break;
  }
  if (writer_->build(in) != nmea::EpochStatus::kOk) {
    ++summary_.dropped_epochs;
    return;
  }
  write_epoch(e.frame_timestamp_ns);
  if (truth_ && e.frame_timestamp_ns > 0) {
    const double t_s = 1e-9 * static_cast<double>(e.t_ref_ns - scenario_->start_time_ns);
    const resect::Pose p = trajectory_->body_pose(t_s);
    const resect::RollPitchYaw rpy = resect::roll_pitch_yaw(p.R_world_body);
    std::fprintf(truth_, "%lld,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", static_cast<long long>(in.utc_ns),
                 p.position_m.x(), p.position_m.y(), p.position_m.z(), rpy.roll_rad * 180 / M_PI,
                 rpy.pitch_rad * 180 / M_PI, rpy.yaw_rad * 180 / M_PI);
  }
}

EpochResult Daemon::no_fix_epoch(std::int64_t utc_ns) const {
  EpochResult e;  // no state, no frame (frame_timestamp_ns 0: no latency, no truth row)
  e.utc_ns = utc_ns;
  e.t_ref_ns = utc_ns - utc_offset_ns_;
  e.integrity = nmea::Integrity::kNoFix;
  return e;
}

void Daemon::emit_no_fix(std::int64_t now_ns) {
  // On the epoch grid, one epoch per grid instant that has passed since the last one written
  // (at start-up, the instant just passed): consumers see the rate go on, never an instant
  // off the grid (AgIO drops fixes closer than 50 ms apart) nor one twice.
  if (!offset_known_) utc_offset_ns_ = source_offset_ns_ + realtime_offset_ns();
  const std::int64_t p = pipeline_->config().epoch_period_ns;
  const std::int64_t now_utc = now_ns - source_offset_ns_ + utc_offset_ns_;
  const std::int64_t due_utc = have_emitted_
                                   ? last_emitted_utc_ns_ + p
                                   : (now_utc >= 0 ? now_utc / p : (now_utc - p + 1) / p) * p;
  if (due_utc > now_utc) return;
  emit_epoch(no_fix_epoch(due_utc));
}

void Daemon::write_epoch(std::int64_t frame_timestamp_ns) {
  const std::int64_t budget =
      std::min<std::int64_t>(pipeline_->config().epoch_period_ns / 2, 50'000'000);
  const serial::WriteStatus ws = link_->write_all(writer_->view(), budget);
  const std::int64_t t = mono_ns();
  last_write_ns_ = t;
  if (ws != serial::WriteStatus::kOk) {
    ++summary_.dropped_epochs;
    return;
  }
  ++summary_.written;
  if (realtime_ && frame_timestamp_ns > 0) {
    processing_ns_[latency_head_] = t - frame_available_ns_;
    latency_ns_[latency_head_] = t - (frame_timestamp_ns + source_offset_ns_);
    latency_head_ = (latency_head_ + 1) % kLatencies;
    latency_count_ = std::min(latency_count_ + 1, kLatencies);
  }
}

// Paced in real time, the frames of camera k whose readout ends by source 0's frame's (plus 1 ms
// for the cameras' frame jitter): the same instant, without waiting for a later frame (a camera
// one frame ahead of source 0 after a drop must not hold source 0's epoch back by a frame
// period) and without running ahead of source 0 when lpsd is behind. Paced asap, one frame per
// source-0 frame (the sources render in lock-step: runs repeat).
void Daemon::process_other_camera(std::size_t k, std::int64_t release0_ns) {
  for (int taken = 0; taken < 8; ++taken) {
    const std::int64_t c2 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    const source::NextStatus sk =
        realtime_ && k < producers_.size()
            ? producers_[k]->next_released_by(release0_ns + 1'000'000, &other_view_)
            : sources_[k]->next(std::chrono::milliseconds(20), &other_view_);
    source_cpu_ns_ += clock_ns(CLOCK_THREAD_CPUTIME_ID) - c2;
    if (sk != source::NextStatus::kFrame) return;
    const std::int64_t c3 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    pipeline_->process(other_view_, k);
    pipeline_cpu_ns_ += clock_ns(CLOCK_THREAD_CPUTIME_ID) - c3;
    if (observations_) log_observations(k);
    if (!realtime_) return;
  }
}

void Daemon::service_link(std::int64_t now_ns) {
  std::array<std::uint8_t, 512> buf{};
  for (int rounds = 0; rounds < 8; ++rounds) {
    const long n = link_->read_some(buf);
    if (n <= 0) return;
    for (long i = 0; i < n; ++i) {
      const std::string_view reply = server_->feed(buf[static_cast<std::size_t>(i)], now_ns);
      if (!reply.empty()) link_->write_all(reply, 100'000'000);
    }
  }
}

RunSummary Daemon::run(const std::atomic<bool>& stop) {
  if (config_.realtime && realtime_) {  // never SCHED_FIFO a loop that runs flat out (asap)
    // Frame in, epoch out is the deadline: lock memory and run the loop SCHED_FIFO when the
    // kernel permits (root or CAP_SYS_NICE / RLIMIT_RTPRIO); otherwise say so and go on.
    // Memory is not mlockall()ed: every library mapping would count (OpenCV's BLAS alone
    // maps ~250 MB of thread buffers, against a 100 MB budget); the pipeline allocates nothing
    // per frame and touches the same pages every frame, so it does not fault in steady state.
    std::string why;
    fifo_ = rt::make_current_thread_fifo(config_.rt_priority, why);
    if (!fifo_ && !options_.quiet)
      std::fprintf(stderr, "lpsd: note: SCHED_FIFO %d refused (%s): normal scheduling\n",
                   config_.rt_priority, why.c_str());
  }
  for (auto& src : sources_) src->start();
  source::FrameSource* const source0 = sources_[0].get();
  if (config_.source.window && !source0->request_window(*config_.source.window))
    std::fprintf(stderr, "lpsd: warning: the source refused readout window %d,%d %dx%d\n",
                 config_.source.window->x, config_.source.window->y, config_.source.window->width,
                 config_.source.window->height);
  start_ns_ = mono_ns();
  last_write_ns_ = start_ns_;
  last_frame_rx_ns_ = start_ns_;
  const std::int64_t end_ns = options_.duration_s >= 0
                                  ? start_ns_ + static_cast<std::int64_t>(options_.duration_s * 1e9)
                                  : INT64_MAX;
  source::FrameView view;
  std::uint64_t errors = 0;
  while (!stop.load(std::memory_order_relaxed)) {
    std::int64_t now = mono_ns();
    if (realtime_ && now >= end_ns) break;
    service_link(now);
    const std::int64_t c0 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    const source::NextStatus st = source0->next(std::chrono::milliseconds(20), &view);
    source_cpu_ns_ += clock_ns(CLOCK_THREAD_CPUTIME_ID) - c0;
    now = mono_ns();
    if (st == source::NextStatus::kEnd) break;
    if (st == source::NextStatus::kError) {
      if (errors++ % 100 == 0)
        std::fprintf(stderr, "lpsd: source error: %.*s\n",
                     static_cast<int>(source0->last_error().size()), source0->last_error().data());
    }
    if (st != source::NextStatus::kFrame) {
      // A stalled source: no frame for two periods; no-fix epochs at the rate from then on.
      // Frames that come late (a simulator slower than real time) are not a stall: their
      // epochs are still to come.
      if (now - last_frame_rx_ns_ > 2 * pipeline_->config().epoch_period_ns) emit_no_fix(now);
      continue;
    }
    last_frame_rx_ns_ = now;
    if (!offset_known_) {
      // A replay's recorded times start "now"; live and synthetic frames are on this clock.
      if (config_.source.kind == SourceKind::kReplay)
        source_offset_ns_ = now + 50'000'000 - view.timestamp_ns;
      offset_known_ = true;
      utc_offset_ns_ = source_offset_ns_ + realtime_offset_ns();
      pipeline_->set_utc_offset(utc_offset_ns_);
    }
    frame_available_ns_ = now;
    if (realtime_ && config_.source.kind != SourceKind::kLibcamera) {
      // Released when its readout would end (absolute deadline).
      const std::int64_t release = view.timestamp_ns + source_offset_ns_ + view.exposure_ns +
                                   static_cast<std::int64_t>(view.height * readout_line_ns_);
      if (release > now) {
        sleep_until(std::min(release, end_ns));
        frame_available_ns_ = release;
      } else if (now - release > 5'000'000) {
        ++source_late_frames_;  // the simulator (or replay) delivered it late: not lpsd's time
      }
    }
    // Paced asap, --duration is sensor time (reproducible runs).
    if (!realtime_ && options_.duration_s >= 0) {
      if (first_ts_ns_ < 0) first_ts_ns_ = view.timestamp_ns;
      if (view.timestamp_ns - first_ts_ns_ >= static_cast<std::int64_t>(options_.duration_s * 1e9))
        break;
    }
    ++summary_.frames;
    // The other cameras' frames of this instant first: source 0's frame closes the epoch.
    const std::int64_t release0 = view.timestamp_ns + source_offset_ns_ + view.exposure_ns +
                                  static_cast<std::int64_t>(view.height * readout_line_ns_);
    for (std::size_t k = 1; k < sources_.size(); ++k) process_other_camera(k, release0);
    const std::int64_t c1 = clock_ns(CLOCK_THREAD_CPUTIME_ID);
    const bool closed = pipeline_->process(view, 0);
    pipeline_cpu_ns_ += clock_ns(CLOCK_THREAD_CPUTIME_ID) - c1;
    if (observations_) {
      log_observations(0);
      if (closed) log_epoch(pipeline_->epoch());
    }
    if (windows_) {
      const source::Window w = windows_->update(pipeline_->tracker().tracks());
      if (!(w == source0->window())) source0->request_window(w);
    }
    if (closed) {
      emit_epoch(pipeline_->epoch());
      utc_offset_ns_ = source_offset_ns_ + realtime_offset_ns();
      pipeline_->set_utc_offset(utc_offset_ns_);
    }
  }
  for (auto& src : sources_) src->stop();
  for (const source::ThreadedSource* p : producers_) source_cpu_ns_ += p->producer_cpu_ns();
  RunSummary s = summary_;
  s.frames = pipeline_->stats().frames;
  latency_percentiles(&s.latency_p50_ms, &s.latency_p99_ms, &s.latency_max_ms);
  s.latency_measured = realtime_ && latency_count_ > 0;
  if (s.frames > 0) {
    s.pipeline_cpu_us_per_frame =
        1e-3 * static_cast<double>(pipeline_cpu_ns_) / static_cast<double>(s.frames);
    s.source_cpu_us_per_frame =
        1e-3 * static_cast<double>(source_cpu_ns_) / static_cast<double>(s.frames);
  }
  return s;
}

std::string Daemon::summary_json(const RunSummary& s) const {
  nlohmann::json j;
  j["frames"] = s.frames;
  j["dropped_frames"] = pipeline_->stats().dropped_frames;
  j["epochs"] = s.epochs;
  j["written"] = s.written;
  j["dropped_epochs"] = s.dropped_epochs;
  j["validated"] = s.validated;
  j["degraded"] = s.degraded;
  j["coasting"] = s.coasting;
  j["no_fix"] = s.no_fix;
  j["gated"] = pipeline_->stats().gated;
  j["unknown_ids"] = pipeline_->stats().unknown_ids;
  nlohmann::json rs = nlohmann::json::object();
  for (std::size_t i = 0; i < 16; ++i)
    if (pipeline_->stats().resection_status[i] > 0)
      rs[std::string(resect::to_string(static_cast<resect::Status>(i)))] =
          pipeline_->stats().resection_status[i];
  j["resection"] = rs;
  j["sched"] = fifo_ ? "fifo" : "normal";
  j["pipeline_cpu_us_per_frame"] = s.pipeline_cpu_us_per_frame;
  j["source_cpu_us_per_frame"] = s.source_cpu_us_per_frame;
  j["source_late_frames"] = source_late_frames_;
  j["drift"] = nlohmann::json::parse(pipeline_->drift_json());
  if (!producers_.empty()) {
    std::uint64_t late = 0, dropped = 0;
    for (const source::ThreadedSource* p : producers_) {
      late += p->late_frames();
      dropped += p->dropped_frames();
    }
    j["producer_late_frames"] = late;
    j["producer_dropped_frames"] = dropped;
  }
  if (s.latency_measured) {
    double p50 = 0, p99 = 0, mx = 0;
    percentiles(processing_ns_, &p50, &p99, &mx);
    j["processing_p50_ms"] = p50;
    j["processing_p99_ms"] = p99;
    j["latency_p50_ms"] = s.latency_p50_ms;
    j["latency_p99_ms"] = s.latency_p99_ms;
    j["latency_max_ms"] = s.latency_max_ms;
  }
  return j.dump();
}

}  // namespace lps::lpsd
