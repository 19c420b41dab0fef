#pragma once
// Running the rtlm command from a test: a scratch directory per case and the exit code and
// stderr of one invocation (the CLI tests of the golden tier).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

namespace rtlm::testing {

struct CliResult {
  int code = -1;
  std::string err;
};

// An empty directory build/test-scratch/<name>.
inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path d = std::filesystem::path(RTLM_BINARY_DIR) / "test-scratch" / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// Runs `rtlm ARGS`, stderr kept in dir/stderr.txt.
inline CliResult rtlm(const std::string& args, const std::filesystem::path& dir) {
  const std::filesystem::path err = dir / "stderr.txt";
  const std::string cmd = std::string(RTLM_BINARY_DIR) + "/rtlm " + args + " 2>" + err.string() + " >/dev/null";
  const int st = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream f(err);
  std::stringstream ss;
  ss << f.rdbuf();
  r.err = ss.str();
  return r;
}

// Parses a JSON file; an empty object if it is missing.
inline nlohmann::json read_json(const std::filesystem::path& p) {
  nlohmann::json j = nlohmann::json::object();
  std::ifstream f(p);
  if (f) f >> j;
  return j;
}

}  // namespace rtlm::testing
