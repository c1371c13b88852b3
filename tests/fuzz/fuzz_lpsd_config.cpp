// libFuzzer target: lpsd's configuration loader (lps::lpsd::parse_config) never crashes and
// refuses bad input only with ConfigError (a rig's CalibrationError arrives wrapped in it); a
// configuration it accepts keeps the invariants the daemon relies on.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "camera/rig_config.hpp"
#include "lpsd/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lps;
  const std::string text(reinterpret_cast<const char*>(data), size);
  // An absolute calibration_file could name a device or a FIFO and block the run.
  if (std::string_view(text).find("/dev") != std::string_view::npos ||
      std::string_view(text).find("/proc") != std::string_view::npos)
    return 0;
  try {
    // Relative files resolve against a directory that does not exist: parse_config itself reads
    // only calibration files, so inline intrinsics are the fuzzed surface.
    const lpsd::LpsdConfig c = lpsd::parse_config(text, "fuzz.yaml", "/nonexistent-lps-fuzz");
    if (c.rig.cameras.empty() || c.map_file.empty()) std::abort();
    if (!(c.rate_hz >= 0.1) || c.rate_hz > lpsd::max_rate_hz(c.output_profile)) std::abort();
    const double period_cs = 100.0 / c.rate_hz;
    if (std::fabs(period_cs - std::round(period_cs)) > 1e-9) std::abort();
    if (c.output.talker.size() != 2) std::abort();
    if (c.source.kind == lpsd::SourceKind::kSynthetic && c.source.scenario.empty()) std::abort();
    const camera::Rig rig = camera::build_rig(c.rig);  // validated by the parser: must not throw
    if (rig.size() != c.rig.cameras.size()) std::abort();
  } catch (const lpsd::ConfigError&) {
    // Refused with a message naming the file, line and key.
  }
  return 0;
}
