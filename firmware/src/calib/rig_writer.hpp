// Writes a RigConfig as the rig YAML camera::load_rig_config reads (docs/camera_models.md), all
// intrinsics inline, at full precision (round-trips exactly).
#pragma once

#include <string>

#include "camera/rig_config.hpp"

namespace lps::calib {

// header: comment lines (without '#') put at the top.
std::string format_rig_yaml(const camera::RigConfig& rig, const std::string& header = "");

// Writes text to path atomically: a temporary beside it, fsync, rename; throws CalibError and
// leaves path untouched on failure.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace lps::calib
