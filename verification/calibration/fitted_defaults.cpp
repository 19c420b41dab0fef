#include "verification/calibration/fitted_defaults.hpp"

#include "tlm/input_file.hpp"

#include <fstream>
#include <sstream>

namespace rtlm::calibration {

nlohmann::json load_calibration_layer(const std::string& choice, const std::string& platform,
                                      tlm::Config& config) {
  if (choice == "none") return {{"file", nullptr}, {"note", "uncalibrated: declared defaults"}};
  std::string text, name;
  if (choice.empty()) {
    text = std::string(builtin_fitted_text());
    name = std::string(kBuiltinFittedName) + " (built in)";
  } else {
    text = tlm::read_text_file(choice, "--calibration");
    name = choice;
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw tlm::ConfigError("calibration file " + name + " is not JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("platforms") || !j["platforms"].is_object())
    throw tlm::ConfigError("calibration file " + name + ": needs an object 'platforms' {platform: {param: value}}");
  nlohmann::json info{{"file", name}, {"params", 0}};
  if (j.contains("generated")) info["generated"] = j["generated"];
  const auto& plats = j["platforms"];
  auto it = plats.find(platform);
  if (it == plats.end()) return info;
  if (!it->is_object())
    throw tlm::ConfigError("calibration file " + name + ": platforms." + platform + " must be an object");
  config.load_json_text(it->dump(), "calibration " + name + " platforms." + platform);
  info["params"] = it->size();
  return info;
}

}  // namespace rtlm::calibration
