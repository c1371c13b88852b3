// Beacon map loading: docs/beacon_map.md's rules, on config::YamlReader.
#include "map/beacon_map.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "config/yaml_reader.hpp"

namespace lps::map {

BeaconMap::BeaconMap(geo::Geodetic origin, std::vector<MapBeacon> beacons, std::string description)
    : origin_(origin), beacons_(std::move(beacons)), description_(std::move(description)) {
  if (beacons_.empty()) throw MapError("beacon map: no beacons");
  std::sort(beacons_.begin(), beacons_.end(),
            [](const MapBeacon& a, const MapBeacon& b) { return a.id < b.id; });
  std::set<std::string> names;
  for (std::size_t i = 0; i < beacons_.size(); ++i) {
    if (i > 0 && beacons_[i].id == beacons_[i - 1].id)
      throw MapError("beacon map: beacon id " + std::to_string(beacons_[i].id) +
                     " appears twice (IDs must be unique)");
    if (!beacons_[i].name.empty() && !names.insert(beacons_[i].name).second)
      throw MapError("beacon map: beacon name '" + beacons_[i].name +
                     "' appears twice (names must be unique)");
  }
}

int BeaconMap::index_of(std::uint32_t id) const noexcept {
  const auto it = std::lower_bound(beacons_.begin(), beacons_.end(), id,
                                   [](const MapBeacon& b, std::uint32_t v) { return b.id < v; });
  if (it == beacons_.end() || it->id != id) return -1;
  return static_cast<int>(it - beacons_.begin());
}

const MapBeacon* BeaconMap::find(std::uint32_t id) const noexcept {
  const int i = index_of(id);
  return i < 0 ? nullptr : &beacons_[static_cast<std::size_t>(i)];
}

namespace {

using Reader = config::YamlReader<MapError>;

bool valid_name(const std::string& s) {
  if (s.empty() || s.size() > 32) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '.' || c == '-';
  });
}

geo::Vec3 triple(const Reader& r, const YAML::Node& n, const std::string& key, double lo,
                 double hi) {
  if (!n.IsSequence() || n.size() != 3) r.fail(n, key, "expected [x, y, z]");
  return {r.number(n[0], key + "[0]", lo, hi), r.number(n[1], key + "[1]", lo, hi),
          r.number(n[2], key + "[2]", lo, hi)};
}

}  // namespace

BeaconMap parse_beacon_map(std::string_view yaml_text, const std::string& source) {
  const Reader r(source);
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    throw MapError(source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw MapError(source + ": expected a mapping with origin and beacons");
  r.check_map(root, "", {"version", "description", "origin", "beacons"});
  if (root["version"] && r.integer(root["version"], "version", 1, 1) != 1)
    r.fail(root["version"], "version", "unsupported version");
  std::string description;
  if (root["description"]) description = r.text(root["description"], "description", 1000);
  const YAML::Node o = root["origin"];
  if (!o) r.fail(root, "origin", "required", "lat_deg, lon_deg, h_m of the ENU origin");
  r.check_map(o, "origin", {"lat_deg", "lon_deg", "h_m"});
  for (const char* k : {"lat_deg", "lon_deg", "h_m"})
    if (!o[k]) r.fail(o, std::string("origin.") + k, "required");
  const geo::Geodetic origin{r.number(o["lat_deg"], "origin.lat_deg", -90, 90),
                             r.number(o["lon_deg"], "origin.lon_deg", -180, 180),
                             r.number(o["h_m"], "origin.h_m", -12000, 100000)};
  const YAML::Node list = root["beacons"];
  if (!list || !list.IsSequence() || list.size() == 0)
    r.fail(list ? list : root, "beacons", "expected a non-empty list of beacons");
  std::vector<MapBeacon> beacons;
  std::set<std::uint32_t> ids;
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node b = list[i];
    const std::string key = "beacons[" + std::to_string(i) + "]";
    r.check_map(b, key, {"id", "name", "enu_m", "sigma_m"});
    if (!b["id"]) r.fail(b, key + ".id", "required");
    if (!b["enu_m"]) r.fail(b, key + ".enu_m", "required");
    MapBeacon m;
    const std::string id_text = b["id"].IsScalar() ? b["id"].Scalar() : "";
    if (id_text.empty() || id_text.find_first_not_of("0123456789") != std::string::npos)
      r.fail(b["id"], key + ".id", "expected a whole number 0 .. 4294967295");
    m.id = static_cast<std::uint32_t>(r.integer(b["id"], key + ".id", 0, 4294967295LL));
    if (!ids.insert(m.id).second)
      r.fail(b["id"], key + ".id", "id " + std::to_string(m.id) + " appears twice",
             "IDs must be unique");
    if (b["name"]) {
      m.name = r.text(b["name"], key + ".name", 32);
      if (!valid_name(m.name))
        r.fail(b["name"], key + ".name", "'" + m.name + "' is not 1-32 of A-Z a-z 0-9 _ . -");
      if (!names.insert(m.name).second)
        r.fail(b["name"], key + ".name", "name '" + m.name + "' appears twice");
    }
    m.position_m = triple(r, b["enu_m"], key + ".enu_m", -1e6, 1e6);
    if (const YAML::Node s = b["sigma_m"]) {
      if (s.IsSequence()) {
        m.sigma_m = triple(r, s, key + ".sigma_m", 0, 1e3);
      } else {
        const double v = r.number(s, key + ".sigma_m", 0, 1e3);
        m.sigma_m = geo::Vec3::Constant(v);
      }
    }
    beacons.push_back(std::move(m));
  }
  return BeaconMap(origin, std::move(beacons), std::move(description));
}

BeaconMap load_beacon_map(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MapError(path + ": cannot read the beacon map (missing or unreadable)");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_beacon_map(text.str(), path);
}

}  // namespace lps::map
