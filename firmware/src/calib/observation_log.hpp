// lpsd's observation log (docs/lpsd.md, "The observation log"): JSON Lines with a header, one
// line per identified centroid and one per epoch pose. A strict, line-fed parser: a missing or
// foreign header, malformed lines and unknown record types are errors naming the line.
#pragma once

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "calib/field_refinement.hpp"
#include "map/beacon_map.hpp"

namespace lps::calib {

struct LogObservation {
  std::int64_t t_ns = 0;
  std::string camera;
  std::uint32_t id = 0;
  double x = 0, y = 0, sigma_px = 0;
};

struct LogEpoch {
  std::int64_t t_ns = 0;
  std::string integrity;
  int beacons = 0;
  camera::Vec3 position_m = camera::Vec3::Zero();
  camera::Vec3 rpy_deg = camera::Vec3::Zero();
};

struct ObservationLog {
  std::string config;  // the lpsd config the log was recorded with (header "config")
  std::vector<std::string> cameras;
  std::string sensor;
  std::vector<LogObservation> observations;
  std::vector<LogEpoch> epochs;
};

// Throws CalibError naming source and line.
ObservationLog read_observation_log(std::istream& in, const std::string& source);

// Resolves a log against the rig and map: camera names to indices, beacon IDs to surveyed
// positions, epochs (any integrity but "invalid") to poses. Throws CalibError for a camera not
// in the rig or a beacon not in the map, with a hint.
void resolve_log(const ObservationLog& log, const camera::RigConfig& rig, const map::BeaconMap& map,
                 std::vector<FieldObservation>* observations, std::vector<FieldEpoch>* epochs);

}  // namespace lps::calib
