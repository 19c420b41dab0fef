// libFuzzer target: keyframes JSON (tre.path.keyframes_file / tre.path.keyframes) as the TRE
// platform reads it: nlohmann's parse (a parse error becomes the platform's ConfigError),
// scenes::parse_keyframes, CameraPath::from_keyframes with both interpolations, and the path
// evaluated at its ends, inside and outside. Refusals: tlm::ConfigError from the parser;
// std::invalid_argument, documented, from from_keyframes and at().
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "scenes/camera_path.hpp"
#include "verification/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rtlm;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(data, data + size);
  } catch (const nlohmann::json::exception&) {
    return 0;  // the platform reports "FILE: not JSON: ..." (exit 2)
  }
  fuzz::run_loader<true>([&] {
    const auto keys = scenes::parse_keyframes(j, "fuzz.json");
    for (const auto interp : {scenes::Interpolation::catmull_rom, scenes::Interpolation::monotone}) {
      const auto path = scenes::CameraPath::from_keyframes(keys, interp);
      const double t0 = path.start(), d = path.duration();
      for (const double f : {-1.0, 0.0, 0.25, 0.5, 0.999, 1.0, 2.0}) {
        const scenes::CameraPose p = path.at(t0 + f * d);
        (void)p;
      }
    }
  });
  return 0;
}
