// Ground truth of a synthetic frame as one JSON object (a line of lps-sim's --truth JSON Lines).
//
// Fields (docs/scenarios.md): sequence, timestamp_ns, dropped, position_m [x, y, z],
// R_world_body (row-major 3x3), rpy_deg [roll, pitch, yaw], beacons: [{id, in_view, on,
// on_fraction, pixel [u, v] (omitted when the beacon does not project), signal_e, background_e,
// peak_sbr, range_m, scintillation_gain, row_mid_exposure_ns, occluded}]. Full double precision.
#pragma once

#include <string>

#include "sim/synthetic_camera.hpp"

namespace lps::sim {

std::string truth_json_line(const FrameTruth& truth);

}  // namespace lps::sim
