// One NMEA epoch of lpsd's output: RMC, VTG, HDT, GGA (+ GST, ZDA, PAOGI, PLPS) in one buffer.
//
// The pose arrives in the map's world frame (ENU at the map origin, docs/conventions.md); the
// position goes to WGS84 through ECEF (lps::geo) and the attitude is re-expressed in the ENU frame
// at the vehicle's own latitude/longitude, so HDT, PAOGI and the course are true, not grid.
// UTC is given by the caller (it maps the frame's sensor time to UTC); this module does no I/O.
// Output never fabricates: without a fix every position field is empty and GGA quality is 0;
// unknown values (no velocity, no covariance, infinite protection level) are empty fields.
// Field layouts, units and examples: docs/protocol.md, "NMEA output".
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "geo/wgs84.hpp"
#include "nmea/sentence_writer.hpp"

namespace lps::nmea {

// Thrown by OutputConfig::validate and EpochWriter's constructor: the offending value and a hint.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The integrity state of an epoch, decided upstream (estimator + filter).
enum class Integrity : std::uint8_t {
  kNoFix,      // no valid position: empty position fields, quality 0
  kValidated,  // a fix that passed the consistency test with redundancy
  kDegraded,   // a fix without redundancy (3 beacons) or after an exclusion
  kCoasting,   // the filter bridging a dropout on its prediction alone
};
std::string_view to_string(Integrity integrity);
char integrity_letter(Integrity integrity);  // V, D, C, N (PLPS field 13)

// Integrity state -> GGA quality (also PAOGI field 6 and the RMC/VTG mode letter).
struct QualityMapping {
  int validated = 4;                    // validated and horizontal sigma <= the threshold
  int validated_over_sigma = 5;         // validated but sigma above it (or unknown)
  double validated_max_sigma_m = 0.05;  // horizontal 1-sigma, metres
  int degraded = 5;
  int coasting = 6;
  // No fix is always 0 and is not configurable: a non-zero quality would dress up no position.
  int quality_for(Integrity integrity, std::optional<double> horizontal_sigma_m) const;
};

struct OutputConfig {
  std::string talker = "GN";  // two uppercase letters; AgIO accepts only GP and GN
  bool rmc = true, vtg = true, hdt = true, gga = true;
  bool gst = false, zda = false, paogi = false, plps = false;
  QualityMapping quality;
  // Geoid separation N (metres, geoid above ellipsoid) at the site, e.g. EGM96 at the map origin.
  // With it GGA altitude is h - N and field 11 is N; without it the altitude is the ellipsoidal
  // height and field 11 is 0.0, which states exactly that (gpsd then reports altHAE = h).
  std::optional<double> geoid_separation_m;
  double min_course_speed_mps = 0.1;  // below it the course fields are empty
  // HDOP-like value when the input carries none: horizontal sigma / this reference (empty if 0).
  double hdop_reference_sigma_m = 0.01;
  std::size_t max_epoch_bytes = 0;  // 0: no budget beyond the buffer
  int minute_decimals = 6;          // 6 decimals of minutes = 1.9 mm of latitude

  static OutputConfig gpsd_profile();       // RMC, VTG, HDT, GGA, ZDA, PLPS
  static OutputConfig agopengps_profile();  // VTG, HDT, GGA, PAOGI, each epoch < 301 bytes
  // Throws ConfigError; checks a worst-case epoch against max_epoch_bytes.
  void validate() const;
};

struct EpochInput {
  std::int64_t utc_ns = 0;  // UTC of the fix (Unix epoch, ns); mapped from sensor time upstream
  Integrity integrity = Integrity::kNoFix;
  geo::Vec3 position_world_m = geo::Vec3::Zero();
  geo::Mat3 R_world_body = geo::Mat3::Identity();
  std::optional<geo::Vec3> velocity_world_mps;            // world ENU
  std::optional<geo::Mat3> position_covariance_world_m2;  // world ENU
  std::optional<geo::Vec3> rpy_sigma_rad;                 // roll, pitch, yaw
  std::optional<double> hdop;                             // from geometry, if the caller has one
  std::optional<double> age_s;                            // since the last measurement update
  std::optional<double> yaw_rate_dps;                     // positive clockwise seen from above
  int beacons_used = 0;
  int beacons_excluded = 0;
  double protection_level_m = 0;  // infinite -> empty field
  // The drift monitor's state letter (O ok, F flagged, U not observable): $PLPS field 15, which
  // is left out (14 fields, as before the monitor) when there is none.
  std::optional<char> drift_letter;
};

enum class EpochStatus : std::uint8_t { kOk, kOverBudget, kBadTime };

class EpochWriter {
 public:
  static constexpr std::size_t kBufferBytes = 1024;
  static constexpr std::size_t kMaxProprietaryBytes = 100;  // gpsd keeps these harmless

  EpochWriter(OutputConfig config, const geo::LocalFrame& frame);  // validates config

  // Builds one epoch; on kOk view() holds it, otherwise view() is empty (never half an epoch).
  EpochStatus build(const EpochInput& in);
  std::string_view view() const { return writer_.view(); }
  const OutputConfig& config() const { return config_; }

 private:
  OutputConfig config_;
  geo::LocalFrame frame_;
  std::array<char, kBufferBytes> buffer_{};
  SentenceWriter writer_{buffer_};
};

}  // namespace lps::nmea
