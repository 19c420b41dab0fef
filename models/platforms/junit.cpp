#include "models/platforms/junit.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "tlm/config.hpp"
#include "tlm/input_file.hpp"

namespace rtlm::junit {

namespace fs = std::filesystem;

namespace {

// Length of the valid UTF-8 sequence at s[i] that XML 1.0 allows, or 0.
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto b = static_cast<unsigned char>(s[i]);
  std::size_t n = 0;
  std::uint32_t cp = 0;
  if (b < 0x80) return 1;
  if ((b & 0xE0) == 0xC0) n = 2, cp = b & 0x1F;
  else if ((b & 0xF0) == 0xE0) n = 3, cp = b & 0x0F;
  else if ((b & 0xF8) == 0xF0) n = 4, cp = b & 0x07;
  else return 0;
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto c = static_cast<unsigned char>(s[i + k]);
    if ((c & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (c & 0x3F);
  }
  const bool overlong = (n == 2 && cp < 0x80) || (n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000);
  const bool invalid = cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF) || cp == 0xFFFE || cp == 0xFFFF;
  return overlong || invalid ? 0 : n;
}

std::string attr(const std::string& name, const std::string& value) { return " " + name + "=\"" + escape(value) + "\""; }

void properties(std::string& x, const std::vector<std::pair<std::string, std::string>>& props, const char* indent) {
  if (props.empty()) return;
  x += std::string(indent) + "<properties>\n";
  for (const auto& [k, v] : props)
    x += std::string(indent) + "  <property" + attr("name", k) + attr("value", v) + "/>\n";
  x += std::string(indent) + "</properties>\n";
}

void problem(std::string& x, const char* element, const Problem& p) {
  x += std::string("      <") + element + attr("message", p.message) + attr("type", p.type) + ">" + escape(p.text) +
       "</" + element + ">\n";
}

}  // namespace

std::string escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const char c = s[i];
    switch (c) {
      case '&': out += "&amp;"; ++i; continue;
      case '<': out += "&lt;"; ++i; continue;
      case '>': out += "&gt;"; ++i; continue;
      case '"': out += "&quot;"; ++i; continue;
      case '\'': out += "&apos;"; ++i; continue;
      case '\t': out += "&#9;"; ++i; continue;
      case '\n': out += "&#10;"; ++i; continue;
      case '\r': out += "&#13;"; ++i; continue;
      default: break;
    }
    const std::size_t n = utf8_length(s, i);
    if (n == 0 || static_cast<unsigned char>(c) < 0x20) {
      out += "\xEF\xBF\xBD";  // U+FFFD: XML 1.0 has no way to carry the byte
      ++i;
      continue;
    }
    out.append(s.substr(i, n));
    i += n;
  }
  return out;
}

std::string to_xml(const std::vector<TestSuite>& suites, const std::string& name) {
  std::size_t tests = 0, failures = 0, errors = 0;
  double time = 0.0;
  std::string body;
  for (const auto& s : suites) {
    std::size_t f = 0, e = 0;
    for (const auto& c : s.cases) {
      if (c.error) ++e;
      else if (c.failure) ++f;
    }
    tests += s.cases.size();
    failures += f;
    errors += e;
    time += s.time_s;
    body += "  <testsuite" + attr("name", s.name) + attr("tests", std::to_string(s.cases.size())) +
            attr("failures", std::to_string(f)) + attr("errors", std::to_string(e)) + attr("skipped", "0") +
            attr("time", fmt::format("{:.3f}", s.time_s)) + ">\n";
    properties(body, s.properties, "    ");
    for (const auto& c : s.cases) {
      body += "    <testcase" + attr("name", c.name) + attr("classname", c.classname) +
              attr("time", fmt::format("{:.3f}", c.time_s)) + ">\n";
      properties(body, c.properties, "      ");
      if (c.error) problem(body, "error", *c.error);
      else if (c.failure) problem(body, "failure", *c.failure);
      if (!c.system_out.empty()) body += "      <system-out>" + escape(c.system_out) + "</system-out>\n";
      body += "    </testcase>\n";
    }
    body += "  </testsuite>\n";
  }
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites" + attr("name", name) +
         attr("tests", std::to_string(tests)) + attr("failures", std::to_string(failures)) +
         attr("errors", std::to_string(errors)) + attr("time", fmt::format("{:.3f}", time)) + ">\n" + body +
         "</testsuites>\n";
}

void check_output(const fs::path& file, const std::string& option) {
  if (file.empty()) throw tlm::ConfigError(option + ": the file name is empty");
  const fs::path dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw tlm::ConfigError(fmt::format("{} {}: the directory {} does not exist", option, file.string(), dir.string()));
  tlm::check_output_file(file, option);
}

void write(const fs::path& file, const std::vector<TestSuite>& suites, const std::string& name) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) throw std::runtime_error(fmt::format("cannot write {}: {}", tmp.string(), std::strerror(errno)));
    f << to_xml(suites, name);
    f.flush();
    if (!f) throw std::runtime_error(fmt::format("error writing {}: {}", tmp.string(), std::strerror(errno)));
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(fmt::format("cannot rename {} to {}", tmp.string(), file.string()));
  }
}

}  // namespace rtlm::junit
