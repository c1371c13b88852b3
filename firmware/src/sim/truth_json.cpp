// FrameTruth -> one JSON line (fields in truth_json.hpp).
#include "sim/truth_json.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "resect/geometry.hpp"

namespace lps::sim {

std::string truth_json_line(const FrameTruth& t) {
  nlohmann::ordered_json j;
  j["sequence"] = t.sequence;
  j["timestamp_ns"] = t.timestamp_ns;
  j["dropped"] = t.dropped;
  j["position_m"] = {t.position_m.x(), t.position_m.y(), t.position_m.z()};
  auto& R = j["R_world_body"] = nlohmann::ordered_json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R.push_back(t.R_world_body(r, c));
  const auto rpy = resect::roll_pitch_yaw(t.R_world_body);
  const double k = 180.0 / M_PI;
  j["rpy_deg"] = {rpy.roll_rad * k, rpy.pitch_rad * k, rpy.yaw_rad * k};
  auto& bs = j["beacons"] = nlohmann::ordered_json::array();
  for (const auto& b : t.beacons) {
    nlohmann::ordered_json o;
    o["id"] = b.id;
    o["in_view"] = b.in_view;
    o["on"] = b.on;
    o["on_fraction"] = b.on_fraction;
    if (b.projects) o["pixel"] = {b.pixel.x(), b.pixel.y()};
    o["signal_e"] = b.signal_e;
    o["background_e"] = b.background_e;
    o["peak_sbr"] = b.peak_sbr;
    o["range_m"] = b.range_m;
    o["scintillation_gain"] = b.scintillation_gain;
    o["row_mid_exposure_ns"] = std::llround(b.row_mid_exposure_ns);
    o["occluded"] = b.occluded;
    bs.push_back(std::move(o));
  }
  return j.dump();
}

}  // namespace lps::sim
