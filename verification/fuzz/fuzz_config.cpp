// libFuzzer target: the configuration layer as `rtlm run --config FILE --set K=V` drives it:
// tlm::Config::load_json_text (the text load_json_file reads), set_override for each line
// after "#set\n", then a registry declaring one parameter of every type reads the values
// (bool, int and double ranges, string, enum, time: the --set text parsed per type), reports
// unused keys with did-you-mean suggestions, and renders its table and JSON. Every refusal
// is a tlm::ConfigError (exit 2); tlm::parse_time's std::invalid_argument is allowed only
// from parse_time itself.
#include <cstddef>
#include <cstdint>
#include <string>

#include "tlm/config.hpp"
#include "verification/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace rtlm;
  const auto parts = fuzz::split(std::string_view(reinterpret_cast<const char*>(data), size), "#set\n");
  const std::string_view json_text = parts.first, sets = parts.second;
  tlm::Config config;
  fuzz::run_loader([&] { config.load_json_text(json_text, "fuzz.json"); });
  std::string_view rest = sets;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    const std::string line(rest.substr(0, nl));
    rest = nl == std::string_view::npos ? std::string_view{} : rest.substr(nl + 1);
    fuzz::run_loader([&] { config.set_override(line); });
    const auto eq = line.find('=');
    if (eq != std::string::npos)
      fuzz::run_loader<true>([&] { (void)tlm::parse_time(line.substr(eq + 1)); });
  }
  using tlm::Time;
  tlm::ParamRegistry reg(config);
  fuzz::run_loader([&] { reg.get_bool("fuzz.flag", false, "a bool"); });
  fuzz::run_loader([&] { reg.get_int("fuzz.count", 4, 1, 8, "SPEs", "an int in [1, 8]"); });
  fuzz::run_loader([&] { reg.get_int("fuzz.frames", 1, 1, 2147483647, "", "an int, wide range"); });
  fuzz::run_loader([&] { reg.get_double("fuzz.ratio", 0.5, 0.0, 1.0, "", "a double in [0, 1]"); });
  fuzz::run_loader([&] {
    reg.declare(tlm::ParamSpec<double>("fuzz.scale", 1.0).at_least(0.0).describe("a double >= 0"));
  });
  fuzz::run_loader([&] { reg.get_string("fuzz.file", "", "a string"); });
  fuzz::run_loader([&] { reg.get_enum("fuzz.fidelity", "at", {"functional", "lt", "at", "cycle"}, "an enum"); });
  fuzz::run_loader([&] { reg.get_time("fuzz.latency", Time::ns(10), Time::zero(), Time::s(1), "a time"); });
  fuzz::run_loader([&] {
    reg.declare(tlm::ParamSpec<Time>("fuzz.interval", Time::zero()).describe("a time, no range"));
  });
  fuzz::run_loader([&] { reg.check_unused(); });
  (void)reg.unused_keys(config);
  (void)reg.to_json().dump();
  (void)reg.format_table();
  for (const auto& info : reg.params(tlm::ParamRegistry::Order::ByDeclaration))
    (void)(info.value_str() + info.default_str() + info.range_str());
  return 0;
}
