#pragma once
// Running the rtlm command from a test (the CLI tests of the unit, golden and calibration tiers):
// a scratch directory per case, and the exit code and stderr of one invocation. The test target
// defines RTLM_BINARY_DIR (rtlm_test in verification/CMakeLists.txt); the binary is
// RTLM_BINARY_DIR/rtlm.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

namespace rtlm::testing {

struct CliResult {
  int code = -1;    // exit code; -1 if rtlm did not exit normally (a signal)
  std::string err;  // everything it wrote to stderr
};

// The whole file as bytes; empty if it cannot be opened.
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The exit code in a std::system() status; -1 if the command did not exit normally.
inline int exit_code(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }

// An empty directory build/test-scratch/<name> (name may hold '/': "cli/report").
inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path d = std::filesystem::path(RTLM_BINARY_DIR) / "test-scratch" / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// Runs `ENV rtlm ARGS` through the shell (ENV: e.g. "NAME=value", may be empty), stdout kept in
// dir/stdout.txt and stderr in dir/stderr.txt.
inline CliResult run_rtlm(const std::string& args, const std::filesystem::path& dir, const std::string& env = "") {
  const std::filesystem::path err = dir / "stderr.txt";
  const std::string cmd = env + " " + std::string(RTLM_BINARY_DIR) + "/rtlm " + args + " 2>" + err.string() + " >" +
                          (dir / "stdout.txt").string();
  CliResult r;
  r.code = exit_code(std::system(cmd.c_str()));
  r.err = slurp(err);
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
