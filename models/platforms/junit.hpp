#pragma once
// JUnit XML for CI dashboards: `rtlm compare --junit FILE` (a testcase per compared pair) and
// `rtlm verify --junit FILE` (a testcase per verified scene). The subset of the format that
// Jenkins, GitLab and GitHub reporters read: <testsuites> of <testsuite>s of <testcase>s, each
// with an optional <failure> or <error>, <properties> and <system-out>.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace rtlm::junit {

struct Problem {
  std::string message;  // one line (the attribute)
  std::string type;     // "difference", "verify", "run-error"
  std::string text;     // details (the element's text)
};

struct TestCase {
  std::string name, classname;
  double time_s = 0.0;
  std::optional<Problem> failure;  // the check ran and did not pass
  std::optional<Problem> error;    // the check could not run
  std::vector<std::pair<std::string, std::string>> properties;
  std::string system_out;
};

struct TestSuite {
  std::string name;
  double time_s = 0.0;
  std::vector<std::pair<std::string, std::string>> properties;
  std::vector<TestCase> cases;
};

// Text made safe for XML 1.0 content and attribute values: & < > " ' escaped, tab, newline
// and carriage return as character references (kept in attributes), other control
// characters and invalid UTF-8 replaced by U+FFFD (XML 1.0 cannot carry them at all).
std::string escape(std::string_view text);

// The document: <?xml?> then <testsuites> with the totals (tests, failures, errors, time).
std::string to_xml(const std::vector<TestSuite>& suites, const std::string& name);

// A path --junit may write: its directory exists and nothing but a regular file is there.
// Throws tlm::ConfigError naming `option` (exit 2).
void check_output(const std::filesystem::path& file, const std::string& option);

// Writes to_xml() to FILE.tmp and renames it to FILE: a reader never sees half a file.
// Throws std::runtime_error on failure.
void write(const std::filesystem::path& file, const std::vector<TestSuite>& suites, const std::string& name);

}  // namespace rtlm::junit
