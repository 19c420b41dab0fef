#pragma once
// The calibrated parameter layer: verification/calibration/fitted.json (written by
// `rtlm calibrate`, built into rtlm) sits above the models' declared defaults and below the
// scene, --config and --set.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "tlm/config.hpp"

namespace rtlm::calibration {

// The text of verification/calibration/fitted.json as it was at build time.
std::string_view builtin_fitted_text();
inline constexpr const char* kBuiltinFittedName = "verification/calibration/fitted.json";

// Loads the calibration layer for `platform` into `config` (call before any other layer).
// `choice`: "" = the built-in fitted file, "none" = uncalibrated, otherwise a file path.
// Returns what report.json records under "calibration". Throws tlm::ConfigError on a bad file.
nlohmann::json load_calibration_layer(const std::string& choice, const std::string& platform,
                                      tlm::Config& config);

}  // namespace rtlm::calibration
