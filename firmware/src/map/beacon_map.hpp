// The beacon map: where every beacon is, in the map's local ENU frame with its WGS84 origin.
//
// File format and rules: docs/beacon_map.md (the same rules as host/lps/beacon_map.py): unknown
// or repeated keys, non-finite numbers, duplicate IDs or names, positions beyond 1e6 m are
// refused with the file, line and key. Lookup by ID is a sorted array: no allocation per call.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "geo/wgs84.hpp"

namespace lps::map {

struct MapError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct MapBeacon {
  std::uint32_t id = 0;
  std::string name;
  geo::Vec3 position_m = geo::Vec3::Zero();  // world ENU at the origin
  geo::Vec3 sigma_m = geo::Vec3::Zero();     // 1-sigma survey uncertainty per axis (0: unknown)
};

class BeaconMap {
 public:
  BeaconMap() = default;
  // Throws MapError for an empty list or duplicate IDs / names.
  BeaconMap(geo::Geodetic origin, std::vector<MapBeacon> beacons, std::string description = "");

  const geo::Geodetic& origin() const { return origin_; }
  const std::vector<MapBeacon>& beacons() const { return beacons_; }  // sorted by ID
  const std::string& description() const { return description_; }
  // The beacon with this ID, or nullptr. Binary search; never allocates.
  const MapBeacon* find(std::uint32_t id) const noexcept;
  // Index into beacons() of the beacon with this ID, or -1.
  int index_of(std::uint32_t id) const noexcept;

 private:
  geo::Geodetic origin_;
  std::vector<MapBeacon> beacons_;
  std::string description_;
};

// Parses map text; source names it in errors ("beacon_map.yaml"). Throws MapError.
BeaconMap parse_beacon_map(std::string_view yaml_text, const std::string& source);
// Reads and parses a file. Throws MapError (also for a missing or unreadable file).
BeaconMap load_beacon_map(const std::string& path);

}  // namespace lps::map
