// The observation-log reader (format: docs/lpsd.md).
#include "calib/observation_log.hpp"

#include <cmath>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "resect/geometry.hpp"

namespace lps::calib {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

[[noreturn]] void fail(const std::string& source, std::size_t line, const std::string& what) {
  throw CalibError(source + ":" + std::to_string(line) + ": " + what);
}

double number(const nlohmann::json& j, const char* key, const std::string& src, std::size_t line) {
  if (!j.contains(key) || !j[key].is_number())
    fail(src, line, std::string("missing number '") + key + "'");
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) fail(src, line, std::string("'") + key + "' is not finite");
  return v;
}

camera::Vec3 vec3(const nlohmann::json& j, const char* key, const std::string& src,
                  std::size_t line) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    fail(src, line, std::string("'") + key + "' must be a list of 3 numbers");
  }
  camera::Vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!j[key][i].is_number()) fail(src, line, std::string("'") + key + "' must be numbers");
    v(i) = j[key][i].get<double>();
  }
  return v;
}

}  // namespace

ObservationLog read_observation_log(std::istream& in, const std::string& source) {
  ObservationLog log;
  std::string text;
  std::size_t line = 0;
  bool header = false;
  while (std::getline(in, text)) {
    ++line;
    if (text.empty()) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      fail(source, line, std::string("not JSON: ") + e.what());
    }
    if (!j.is_object() || !j.contains("type") || !j["type"].is_string()) {
      fail(source, line, "expected an object with a string 'type'");
    }
    const std::string type = j["type"].get<std::string>();
    if (!header) {
      if (type != "header" || j.value("format", "") != "lps-observations") {
        fail(source, line,
             "no lps-observations header (hint: record the log with lpsd --observations FILE)");
      }
      if (j.value("version", 0) != 1) fail(source, line, "unsupported version (this reads 1)");
      log.config = j.value("config", "");
      log.sensor = j.value("sensor", "");
      if (j.contains("cameras") && j["cameras"].is_array()) {
        for (const auto& c : j["cameras"]) {
          if (c.is_string()) log.cameras.push_back(c.get<std::string>());
        }
      }
      header = true;
      continue;
    }
    if (type == "observation") {
      LogObservation o;
      o.t_ns = static_cast<std::int64_t>(number(j, "t_ns", source, line));
      if (!j.contains("camera") || !j["camera"].is_string()) fail(source, line, "missing 'camera'");
      o.camera = j["camera"].get<std::string>();
      const double id = number(j, "id", source, line);
      if (id < 0 || id > 4294967295.0 || id != std::floor(id)) fail(source, line, "bad 'id'");
      o.id = static_cast<std::uint32_t>(id);
      o.x = number(j, "x", source, line);
      o.y = number(j, "y", source, line);
      o.sigma_px = number(j, "sigma_px", source, line);
      log.observations.push_back(o);
    } else if (type == "epoch") {
      LogEpoch e;
      e.t_ns = static_cast<std::int64_t>(number(j, "t_ns", source, line));
      e.integrity = j.value("integrity", "");
      e.beacons = j.value("beacons", 0);
      e.position_m = vec3(j, "position_m", source, line);
      e.rpy_deg = vec3(j, "rpy_deg", source, line);
      log.epochs.push_back(e);
    } else if (type == "header") {
      fail(source, line, "a second header (hint: concatenated logs must be recorded separately)");
    } else {
      fail(source, line, "unknown record type '" + type + "'");
    }
  }
  if (!header) {
    throw CalibError(source +
                     ": empty: no lps-observations header (hint: record the log with "
                     "lpsd --observations FILE)");
  }
  return log;
}

void resolve_log(const ObservationLog& log, const camera::RigConfig& rig, const map::BeaconMap& map,
                 std::vector<FieldObservation>* observations, std::vector<FieldEpoch>* epochs) {
  std::map<std::string, std::size_t> index;
  std::string names;
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    index[rig.cameras[i].name] = i;
    names += (i ? ", " : "") + rig.cameras[i].name;
  }
  std::set<std::uint32_t> missing;
  for (const auto& o : log.observations) {
    const auto it = index.find(o.camera);
    if (it == index.end()) {
      throw CalibError("camera '" + o.camera + "' of the log is not in the rig (" + names +
                       ") (hint: pass the --config the log was recorded with)");
    }
    const map::MapBeacon* b = map.find(o.id);
    if (b == nullptr) {
      missing.insert(o.id);
      continue;
    }
    FieldObservation f;
    f.t_ns = o.t_ns;
    f.camera = it->second;
    f.beacon_id = o.id;
    f.beacon_world_m = b->position_m;
    f.pixel = camera::Vec2(o.x, o.y);
    f.sigma_px = o.sigma_px;
    observations->push_back(f);
  }
  if (!missing.empty()) {
    std::string ids;
    for (auto id : missing) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
    throw CalibError("beacon IDs " + ids + " of the log are not in the map" +
                     (map.description().empty() ? "" : " (" + map.description() + ")") +
                     " (hint: calibrate against the map the log was recorded with, --config)");
  }
  for (const auto& e : log.epochs) {
    if (e.integrity == "invalid") continue;
    FieldEpoch f;
    f.t_ns = e.t_ns;
    f.pose.position_m = e.position_m;
    f.pose.R_world_body = resect::rotation_from_rpy(
        {e.rpy_deg.x() * kDeg, e.rpy_deg.y() * kDeg, e.rpy_deg.z() * kDeg});
    epochs->push_back(f);
  }
}

}  // namespace lps::calib
