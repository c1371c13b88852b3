// One NMEA epoch of lpsd's output (see epoch_writer.hpp and docs/protocol.md "NMEA output").
#include "nmea/epoch_writer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

namespace lps::nmea {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kKnotsPerMps = 3600.0 / 1852.0;
constexpr double kMaxPlausibleSpeed_mps = 200.0;  // faster is a filter fault: the field goes empty

// RMC mode letter of a GGA quality (NMEA 4.1).
char rmc_mode(int quality) {
  switch (quality) {
    case 0:
      return 'N';
    case 1:
      return 'A';
    case 2:
      return 'D';
    case 3:
      return 'P';
    case 4:
      return 'R';
    case 5:
      return 'F';
    case 6:
      return 'E';
    case 7:
      return 'M';
    case 8:
      return 'S';
    default:
      return 'N';
  }
}

// VTG knows no R/F: RTK solutions are differential.
char vtg_mode(int quality) {
  const char m = rmc_mode(quality);
  return (m == 'R' || m == 'F' || m == 'P') ? 'D' : m;
}

char nav_status(Integrity integrity) {
  switch (integrity) {
    case Integrity::kValidated:
      return 'S';
    case Integrity::kDegraded:
      return 'C';
    case Integrity::kCoasting:
      return 'U';
    case Integrity::kNoFix:
      return 'V';
  }
  return 'V';
}

struct Derived {
  bool fix = false;
  geo::LocalAttitude local;
  std::optional<double> speed_mps, course_deg;
  std::optional<geo::Mat3> cov_local;
  std::optional<double> sigma_h_m;
  std::optional<double> hdop;
  int quality = 0;
  double altitude_m = 0, separation_m = 0;
};

Derived derive(const OutputConfig& c, const geo::LocalFrame& frame, const EpochInput& in) {
  Derived d;
  d.fix = in.integrity != Integrity::kNoFix && in.position_world_m.allFinite() &&
          in.R_world_body.allFinite();
  if (d.fix) {
    d.local = geo::to_local(frame, in.position_world_m, in.R_world_body);
    d.fix = std::isfinite(d.local.position.lat_deg) && std::isfinite(d.local.position.lon_deg) &&
            std::isfinite(d.local.position.h_m);
  }
  if (!d.fix) return d;
  const geo::Mat3 R_local_world = frame.local_rotation(in.position_world_m);
  if (in.velocity_world_mps && in.velocity_world_mps->allFinite()) {
    const geo::Vec3 v = R_local_world * *in.velocity_world_mps;
    const double speed = std::hypot(v.x(), v.y());
    if (speed <= kMaxPlausibleSpeed_mps) {
      d.speed_mps = speed;
      if (speed >= c.min_course_speed_mps) {
        double course = std::atan2(v.x(), v.y()) * kRadToDeg;
        if (course < 0) course += 360.0;
        d.course_deg = course >= 360.0 ? 0.0 : course;
      }
    }
  }
  if (in.position_covariance_world_m2 && in.position_covariance_world_m2->allFinite()) {
    d.cov_local = R_local_world * *in.position_covariance_world_m2 * R_local_world.transpose();
    const double h2 = (*d.cov_local)(0, 0) + (*d.cov_local)(1, 1);
    if (h2 >= 0) d.sigma_h_m = std::sqrt(h2);
  }
  if (in.hdop && std::isfinite(*in.hdop) && *in.hdop >= 0) {
    d.hdop = std::min(*in.hdop, 99.9);
  } else if (d.sigma_h_m && c.hdop_reference_sigma_m > 0) {
    d.hdop = std::min(*d.sigma_h_m / c.hdop_reference_sigma_m, 99.9);
  }
  d.quality = c.quality.quality_for(in.integrity, d.sigma_h_m);
  d.separation_m = c.geoid_separation_m.value_or(0.0);
  d.altitude_m = d.local.position.h_m - d.separation_m;
  return d;
}

std::string_view address(char* out, std::string_view talker, std::string_view type) {
  std::size_t n = 0;
  for (const char ch : talker) out[n++] = ch;
  for (const char ch : type) out[n++] = ch;
  return {out, n};
}

void date_field(SentenceWriter& w, const UtcFields& t) {
  const int parts[] = {t.day, t.month, t.year % 100};
  char s[6];
  for (int i = 0; i < 3; ++i) {
    s[2 * i] = static_cast<char>('0' + parts[i] / 10);
    s[2 * i + 1] = static_cast<char>('0' + parts[i] % 10);
  }
  w.field({s, 6});
}

void write_rmc(SentenceWriter& w, std::string_view talker, const Derived& d, const EpochInput& in,
               const UtcFields& t, const OutputConfig& c) {
  char a[8];
  w.begin(address(a, talker, "RMC"));
  w.field_time(t);
  w.field_char(d.fix ? 'A' : 'V');
  if (d.fix) {
    w.field_latitude(d.local.position.lat_deg, c.minute_decimals);
    w.field_longitude(d.local.position.lon_deg, c.minute_decimals);
  } else {
    for (int i = 0; i < 4; ++i) w.empty_field();
  }
  if (d.speed_mps)
    w.field_fixed(*d.speed_mps * kKnotsPerMps, 3);
  else
    w.empty_field();
  if (d.course_deg)
    w.field_fixed(*d.course_deg, 2);
  else
    w.empty_field();
  date_field(w, t);
  w.empty_field();  // magnetic variation: not known
  w.empty_field();
  w.field_char(rmc_mode(d.quality));
  w.field_char(nav_status(d.fix ? in.integrity : Integrity::kNoFix));
  w.end();
}

void write_vtg(SentenceWriter& w, std::string_view talker, const Derived& d) {
  char a[8];
  w.begin(address(a, talker, "VTG"));
  if (d.course_deg)
    w.field_fixed(*d.course_deg, 2);
  else
    w.empty_field();
  w.field("T");
  w.empty_field();
  w.field("M");
  if (d.speed_mps)
    w.field_fixed(*d.speed_mps * kKnotsPerMps, 3);
  else
    w.empty_field();
  w.field("N");
  if (d.speed_mps)
    w.field_fixed(*d.speed_mps * 3.6, 3);
  else
    w.empty_field();
  w.field("K");
  w.field_char(vtg_mode(d.quality));
  w.end();
}

void write_hdt(SentenceWriter& w, std::string_view talker, const Derived& d) {
  char a[8];
  w.begin(address(a, talker, "HDT"));
  if (d.fix)
    w.field_fixed(d.local.true_heading_deg, 3);
  else
    w.empty_field();
  w.field("T");
  w.end();
}

int clamp_count(int n) { return std::clamp(n, 0, 99); }

// Seconds with one decimal below 10 s, whole seconds up to 99: three characters at most, so the
// widest GGA keeps NMEA's 82 bytes.
void age_field(SentenceWriter& w, double age_s) {
  if (age_s < 9.95) {
    w.field_fixed(age_s, 1);
  } else {
    w.field_int(std::llround(std::min(age_s, 99.0)));
  }
}

// The fields GGA and AgOpenGPS' PAOGI share, time to altitude; empty position fields without a
// fix (never a stale position).
void write_fix_fields(SentenceWriter& w, const Derived& d, const EpochInput& in, const UtcFields& t,
                      const OutputConfig& c) {
  w.field_time(t);
  if (d.fix) {
    w.field_latitude(d.local.position.lat_deg, c.minute_decimals);
    w.field_longitude(d.local.position.lon_deg, c.minute_decimals);
  } else {
    for (int i = 0; i < 4; ++i) w.empty_field();
  }
  w.field_int(d.quality);
  w.field_int(clamp_count(in.beacons_used), 2);
  if (d.fix && d.hdop)
    w.field_fixed(*d.hdop, 1);
  else
    w.empty_field();
  if (d.fix)
    w.field_fixed(d.altitude_m, 2);
  else
    w.empty_field();
}

void write_gga(SentenceWriter& w, std::string_view talker, const Derived& d, const EpochInput& in,
               const UtcFields& t, const OutputConfig& c) {
  char a[8];
  w.begin(address(a, talker, "GGA"));
  write_fix_fields(w, d, in, t, c);
  w.field("M");
  if (d.fix)
    w.field_fixed(d.separation_m, 2);
  else
    w.empty_field();
  w.field("M");
  if (d.fix && in.age_s && *in.age_s >= 0)
    age_field(w, *in.age_s);
  else
    w.empty_field();
  w.empty_field();  // reference station ID: none
  w.end();
}

void write_gst(SentenceWriter& w, std::string_view talker, const Derived& d, const UtcFields& t) {
  char a[8];
  w.begin(address(a, talker, "GST"));
  w.field_time(t);
  w.empty_field();  // RMS of range residuals: a resection has no ranges
  if (d.fix && d.cov_local) {
    const geo::Mat3& cv = *d.cov_local;
    const double ee = cv(0, 0), nn = cv(1, 1), en = cv(0, 1);
    const double mean = 0.5 * (ee + nn);
    const double r = std::hypot(0.5 * (ee - nn), en);
    const double major = std::sqrt(std::max(mean + r, 0.0));
    const double minor = std::sqrt(std::max(mean - r, 0.0));
    // Major axis direction counter-clockwise from east -> degrees clockwise from true north.
    double orient = 90.0 - 0.5 * std::atan2(2 * en, ee - nn) * kRadToDeg;
    orient = std::fmod(orient + 360.0, 180.0);
    if (r <= 1e-6 * mean) orient = 0.0;  // a circle has no orientation: say 0, not noise
    w.field_fixed(major, 3);
    w.field_fixed(minor, 3);
    w.field_fixed(orient, 1);
    w.field_fixed(std::sqrt(std::max(nn, 0.0)), 3);
    w.field_fixed(std::sqrt(std::max(ee, 0.0)), 3);
    w.field_fixed(std::sqrt(std::max(cv(2, 2), 0.0)), 3);
  } else {
    for (int i = 0; i < 6; ++i) w.empty_field();
  }
  w.end();
}

void write_zda(SentenceWriter& w, std::string_view talker, const UtcFields& t) {
  char a[8];
  w.begin(address(a, talker, "ZDA"));
  w.field_time(t);
  w.field_int(t.day, 2);
  w.field_int(t.month, 2);
  w.field_int(t.year, 4);
  w.field("00");  // local zone hours: we speak UTC
  w.field("00");
  w.end();
}

void write_paogi(SentenceWriter& w, const Derived& d, const EpochInput& in, const UtcFields& t,
                 const OutputConfig& c) {
  w.begin("PAOGI");
  write_fix_fields(w, d, in, t, c);
  if (d.fix && in.age_s && *in.age_s >= 0)
    age_field(w, *in.age_s);
  else
    w.empty_field();
  if (d.speed_mps)
    w.field_fixed(*d.speed_mps * kKnotsPerMps, 3);
  else
    w.empty_field();
  if (d.fix) {
    w.field_fixed(d.local.true_heading_deg, 3);
    w.field_fixed(d.local.roll_rad * kRadToDeg, 2);    // AgOpenGPS: + right side down, as ours
    w.field_fixed(-d.local.pitch_rad * kRadToDeg, 2);  // AgOpenGPS: + nose up; ours + nose down
  } else {
    for (int i = 0; i < 3; ++i) w.empty_field();
  }
  if (d.fix && in.yaw_rate_dps)
    w.field_fixed(*in.yaw_rate_dps, 2);
  else
    w.empty_field();
  w.end();
}

// $PLPS: the pose in the map's own frame and its integrity, <= 100 bytes with CRLF. Coordinates,
// sigmas and the protection level lose decimals rather than the sentence outgrowing gpsd's limit.
void write_plps(SentenceWriter& w, const Derived& d, const EpochInput& in, const UtcFields& t) {
  const bool pose = d.fix;
  // Decimals of {coordinates, sigmas, protection level} per attempt; the last has no pose.
  constexpr int kDecimals[][3] = {{3, 3, 2}, {2, 2, 1}, {1, 1, 0}, {0, 0, 0}};
  for (int level = 0; level < 4; ++level) {
    const int xyz_decimals = kDecimals[level][0];
    const int sigma_decimals = kDecimals[level][1];
    const int pl_decimals = kDecimals[level][2];
    w.begin("PLPS");
    w.field_time(t);
    const bool with_pose = pose && level < 3;
    if (with_pose) {
      for (int i = 0; i < 3; ++i) w.field_fixed(in.position_world_m[i], xyz_decimals);
      // Attitude in the world frame: yaw counter-clockwise from map east (docs/conventions.md).
      const geo::Mat3& r = in.R_world_body;
      w.field_fixed(std::atan2(r(2, 1), r(2, 2)) * kRadToDeg, 2);
      w.field_fixed(std::asin(std::clamp(-r(2, 0), -1.0, 1.0)) * kRadToDeg, 2);
      w.field_fixed(std::atan2(r(1, 0), r(0, 0)) * kRadToDeg, 2);
    } else {
      for (int i = 0; i < 6; ++i) w.empty_field();
    }
    if (with_pose && d.sigma_h_m)
      w.field_fixed(*d.sigma_h_m, sigma_decimals);
    else
      w.empty_field();
    if (with_pose && d.cov_local && (*d.cov_local)(2, 2) >= 0)
      w.field_fixed(std::sqrt((*d.cov_local)(2, 2)), sigma_decimals);
    else
      w.empty_field();
    if (with_pose && in.rpy_sigma_rad)
      w.field_fixed((*in.rpy_sigma_rad)[2] * kRadToDeg, 2);
    else
      w.empty_field();
    w.field_int(std::clamp(in.beacons_used, 0, 999));
    w.field_int(std::clamp(in.beacons_excluded, 0, 999));
    w.field_char(integrity_letter(pose ? in.integrity : Integrity::kNoFix));
    if (pose && std::isfinite(in.protection_level_m) && in.protection_level_m >= 0 &&
        in.protection_level_m < 1000)
      w.field_fixed(in.protection_level_m, pl_decimals);
    else
      w.empty_field();
    if (in.drift_letter) w.field_char(*in.drift_letter);
    const std::size_t n = w.end();
    if (n == 0 || n <= EpochWriter::kMaxProprietaryBytes) return;  // done, or overflow (seen)
    w.retract_last();  // too long: take it back and retry coarser
  }
}

}  // namespace

std::string_view to_string(Integrity integrity) {
  switch (integrity) {
    case Integrity::kNoFix:
      return "no_fix";
    case Integrity::kValidated:
      return "validated";
    case Integrity::kDegraded:
      return "degraded";
    case Integrity::kCoasting:
      return "coasting";
  }
  return "unknown";
}

char integrity_letter(Integrity integrity) {
  switch (integrity) {
    case Integrity::kValidated:
      return 'V';
    case Integrity::kDegraded:
      return 'D';
    case Integrity::kCoasting:
      return 'C';
    case Integrity::kNoFix:
      return 'N';
  }
  return 'N';
}

int QualityMapping::quality_for(Integrity integrity,
                                std::optional<double> horizontal_sigma_m) const {
  switch (integrity) {
    case Integrity::kValidated:
      return (horizontal_sigma_m && *horizontal_sigma_m <= validated_max_sigma_m)
                 ? validated
                 : validated_over_sigma;
    case Integrity::kDegraded:
      return degraded;
    case Integrity::kCoasting:
      return coasting;
    case Integrity::kNoFix:
      return 0;
  }
  return 0;
}

OutputConfig OutputConfig::gpsd_profile() {
  OutputConfig c;
  c.zda = true;
  c.plps = true;
  return c;
}

OutputConfig OutputConfig::agopengps_profile() {
  OutputConfig c;
  c.rmc = false;  // AgIO ignores RMC; with PAOGI it would push the epoch past AgIO's 301 bytes
  c.paogi = true;
  c.max_epoch_bytes = 300;
  return c;
}

void OutputConfig::validate() const {
  if (talker.size() != 2 ||
      !std::all_of(talker.begin(), talker.end(), [](char ch) { return ch >= 'A' && ch <= 'Z'; }))
    throw ConfigError("nmea talker '" + talker +
                      "' is not two uppercase letters (hint: GN, or GP for AgOpenGPS)");
  const int qs[] = {quality.validated, quality.validated_over_sigma, quality.degraded,
                    quality.coasting};
  for (const int q : qs)
    if (q < 1 || q > 8)
      throw ConfigError("GGA quality " + std::to_string(q) +
                        " is outside 1..8 (hint: 4 RTK fixed, 5 float, 6 dead reckoning; 0 is "
                        "reserved for no fix)");
  if (!(quality.validated_max_sigma_m > 0))
    throw ConfigError("quality.validated_max_sigma_m must be > 0 metres");
  if (!(min_course_speed_mps >= 0)) throw ConfigError("min_course_speed_mps must be >= 0");
  if (!(hdop_reference_sigma_m >= 0)) throw ConfigError("hdop_reference_sigma_m must be >= 0");
  if (geoid_separation_m && !(std::abs(*geoid_separation_m) < 200.0))
    throw ConfigError("geoid_separation_m " + std::to_string(*geoid_separation_m) +
                      " is not a geoid separation (EGM96 spans -107..+86 m)");
  if (minute_decimals < 4 || minute_decimals > 8)
    throw ConfigError("minute_decimals " + std::to_string(minute_decimals) +
                      " is outside 4..8 (hint: 6 gives 1.9 mm of latitude)");
  if (max_epoch_bytes > EpochWriter::kBufferBytes)
    throw ConfigError("max_epoch_bytes " + std::to_string(max_epoch_bytes) + " exceeds the " +
                      std::to_string(EpochWriter::kBufferBytes) + "-byte epoch buffer");
}

EpochWriter::EpochWriter(OutputConfig config, const geo::LocalFrame& frame)
    : config_(std::move(config)), frame_(frame) {
  config_.validate();
  if (config_.max_epoch_bytes == 0) return;
  // Budget check on a worst case: widest fields everywhere (southern/western hemisphere, big
  // numbers, every optional value present).
  OutputConfig probe_config = config_;
  probe_config.max_epoch_bytes = 0;
  EpochWriter probe(probe_config, geo::LocalFrame({-89.5, -179.9, 9000.0}));
  EpochInput w;
  w.utc_ns = 4102444799990000000;  // 2099-12-31 23:59:59.99
  w.integrity = Integrity::kCoasting;
  w.position_world_m = {-9999.999, -9999.999, -999.999};
  w.R_world_body = geo::Mat3::Identity();
  w.R_world_body << -0.7, -0.1, -0.7071, 0.1, -0.99, 0.0, -0.7071, 0.0, 0.7;  // roughly
  w.velocity_world_mps = geo::Vec3(-60.0, -60.0, 0.0);
  w.position_covariance_world_m2 = geo::Mat3::Identity() * 99.0;
  w.rpy_sigma_rad = geo::Vec3(1.5, 1.5, 1.5);
  w.hdop = 99.9;
  w.age_s = 99.9;
  w.yaw_rate_dps = -199.99;
  w.beacons_used = 99;
  w.beacons_excluded = 99;
  w.protection_level_m = 999.99;
  if (probe.build(w) != EpochStatus::kOk || probe.view().size() > config_.max_epoch_bytes)
    throw ConfigError("a worst-case epoch takes " + std::to_string(probe.view().size()) +
                      " bytes, over max_epoch_bytes " + std::to_string(config_.max_epoch_bytes) +
                      " (hint: disable GST/ZDA/PLPS or RMC, as the agopengps profile does)");
}

EpochStatus EpochWriter::build(const EpochInput& in) {
  writer_.clear();
  if (in.utc_ns < 0) return EpochStatus::kBadTime;
  const UtcFields t = utc_fields(in.utc_ns);
  const Derived d = derive(config_, frame_, in);
  const std::string_view talker = config_.talker;
  if (config_.rmc) write_rmc(writer_, talker, d, in, t, config_);
  if (config_.vtg) write_vtg(writer_, talker, d);
  if (config_.hdt) write_hdt(writer_, talker, d);
  if (config_.gga) write_gga(writer_, talker, d, in, t, config_);
  if (config_.gst) write_gst(writer_, talker, d, t);
  if (config_.zda) write_zda(writer_, talker, t);
  if (config_.paogi) write_paogi(writer_, d, in, t, config_);
  if (config_.plps) write_plps(writer_, d, in, t);
  if (writer_.overflowed() ||
      (config_.max_epoch_bytes != 0 && writer_.size() > config_.max_epoch_bytes)) {
    writer_.clear();
    return EpochStatus::kOverBudget;
  }
  return EpochStatus::kOk;
}

}  // namespace lps::nmea
