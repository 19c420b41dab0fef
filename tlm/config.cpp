#include "tlm/config.hpp"

#include "tlm/input_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace tlm {

using nlohmann::json;

namespace {

// Nesting deeper than this in a configuration file is certainly a mistake; the bound also
// keeps the recursive walks below from exhausting the stack on hostile input.
constexpr int kMaxObjectDepth = 64;

std::string trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

std::string join(const std::vector<std::string>& parts, std::string_view sep) {
  std::string out;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    if (k) out += sep;
    out += parts[k];
  }
  return out;
}

// Invalid UTF-8 (raw --set bytes) is shown as U+FFFD rather than making dump() throw.
std::string quote(std::string_view s) {
  return json(std::string(s)).dump(-1, ' ', false, json::error_handler_t::replace);
}

// True when `s` is valid UTF-8: nlohmann's dump() (report.json, messages) throws on anything
// else, so no string that fails this may enter a Config (found by verification/fuzz).
bool valid_utf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) n = 0, cp = c;
    else if ((c & 0xE0) == 0xC0) n = 1, cp = c & 0x1Fu;
    else if ((c & 0xF0) == 0xE0) n = 2, cp = c & 0x0Fu;
    else if ((c & 0xF8) == 0xF0) n = 3, cp = c & 0x07u;
    else return false;
    if (i + n >= s.size()) return false;  // the sequence runs past the end
    for (std::size_t k = 1; k <= n; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3Fu);
    }
    // overlong forms, surrogates and code points past U+10FFFF are not UTF-8
    constexpr std::uint32_t kMin[] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMin[n] || (cp >= 0xD800 && cp <= 0xDFFF) || cp > 0x10FFFF) return false;
    i += n + 1;
  }
  return true;
}

// Maps every object key of a JSON text to the line:column of its opening quote, by dotted
// path. nlohmann's DOM keeps no positions, so this re-scans the text (already validated by
// nlohmann) tracking strings and escapes, comments, nesting and keys. Values inside arrays
// are leaves for the configuration, so keys inside arrays are not recorded.
class KeyLocator {
 public:
  KeyLocator(std::string_view text, std::string origin) : s_(text), origin_(std::move(origin)) {}

  // One appearance of a dotted path: where, and whether its value is an object.
  struct Occurrence {
    SourcePos pos;
    bool object;
  };
  // path -> every occurrence, in text order. Throws ConfigError on a key repeated inside
  // one object (nlohmann's DOM would silently keep only the last).
  std::map<std::string, std::vector<Occurrence>> run() {
    if (s_.substr(0, 3) == "\xEF\xBB\xBF") i_ = 3;  // UTF-8 BOM, as nlohmann skips it
    skip_ws();
    if (peek() == '{') object("", 1);
    return std::move(keys_);
  }

 private:
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void bump() {
    if (i_ >= s_.size()) return;
    char c = s_[i_++];
    if (c == '\n') {
      ++line_;
      col_ = 1;
    } else if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) {
      ++col_;  // UTF-8 continuation bytes do not start a new character
    }
  }
  // Whitespace and the comments nlohmann accepts with ignore_comments.
  void skip_ws() {
    for (;;) {
      char c = peek();
      if (c == ' ' || c == '\t' || c == '\n' || c == '\r') {
        bump();
      } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '/') {
        while (i_ < s_.size() && peek() != '\n') bump();
      } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '*') {
        bump();
        bump();
        while (i_ < s_.size() && !(peek() == '*' && i_ + 1 < s_.size() && s_[i_ + 1] == '/'))
          bump();
        bump();
        bump();
      } else {
        return;
      }
    }
  }
  unsigned hex4() {
    unsigned v = 0;
    for (int k = 0; k < 4; ++k) {
      char c = peek();
      bump();
      v <<= 4;
      if (c >= '0' && c <= '9') v |= static_cast<unsigned>(c - '0');
      else if (c >= 'a' && c <= 'f') v |= static_cast<unsigned>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') v |= static_cast<unsigned>(c - 'A' + 10);
    }
    return v;
  }
  static void append_utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  // At an opening quote: consumes the string and returns it decoded, so that keys written
  // with escapes ("\u0063ell") match the keys of nlohmann's DOM.
  std::string string() {
    std::string out;
    bump();
    while (i_ < s_.size() && peek() != '"') {
      char c = peek();
      bump();
      if (c != '\\') {
        out += c;
        continue;
      }
      char e = peek();
      bump();
      switch (e) {
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          unsigned cp = hex4();
          if (cp >= 0xD800 && cp < 0xDC00 && peek() == '\\') {  // surrogate pair
            bump();
            bump();
            unsigned lo = hex4();
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          append_utf8(out, cp);
          break;
        }
        default: out += e; break;  // \" \\ \/
      }
    }
    bump();
    return out;
  }
  // Skips any value without recording keys; iterative, so deep arrays cannot overflow.
  void skip_value() {
    int depth = 0;
    do {
      skip_ws();
      char c = peek();
      if (c == '"') {
        string();
      } else if (c == '{' || c == '[') {
        ++depth;
        bump();
      } else if (c == '}' || c == ']') {
        --depth;
        bump();
      } else if (c == ',' || c == ':') {
        bump();
      } else if (c == '\0') {
        return;
      } else {
        while (i_ < s_.size() && std::strchr(",:]} \t\r\n/", peek()) == nullptr) bump();
      }
    } while (depth > 0);
  }
  void object(const std::string& prefix, int depth) {
    if (depth > kMaxObjectDepth)
      throw ConfigError(fmt::format("{}:{}:{}: objects nested deeper than {} levels", origin_,
                                    line_, col_, kMaxObjectDepth));
    bump();  // '{'
    std::map<std::string, SourcePos> here;  // keys of this object
    for (;;) {
      skip_ws();
      if (peek() != '"') break;  // '}' (or end of text)
      SourcePos pos{origin_, line_, col_};
      std::string key = string();
      std::string path = prefix.empty() ? key : prefix + "." + key;
      if (auto [it, fresh] = here.emplace(key, pos); !fresh)
        throw ConfigError(fmt::format("duplicate key '{}' ({}); first set at {}", path,
                                      pos.str(), it->second.str()));
      skip_ws();
      bump();  // ':'
      skip_ws();
      bool is_object = peek() == '{';
      keys_[path].push_back({pos, is_object});
      if (is_object) object(path, depth + 1);
      else skip_value();
      skip_ws();
      if (peek() == ',') bump();
    }
    bump();  // '}'
  }

  std::string_view s_;
  std::string origin_;
  std::size_t i_ = 0;
  int line_ = 1;
  int col_ = 1;
  std::map<std::string, std::vector<Occurrence>> keys_;
};

// Collects the leaves of nested objects under their dotted paths. Objects are descended (an
// empty one sets nothing); everything else, arrays included, is a leaf value.
void flatten(const json& obj, const std::string& prefix,
             std::vector<std::pair<std::string, const json*>>& out) {
  for (const auto& [k, v] : obj.items()) {
    std::string path = prefix.empty() ? k : prefix + "." + k;
    if (v.is_object()) flatten(v, path, out);
    else out.emplace_back(std::move(path), &v);
  }
}

const char* kNameRule = "segments of letters, digits, '_' or '-' separated by '.'";

}  // namespace

std::string SourcePos::str() const {
  if (line <= 0) return origin;
  return fmt::format("{}:{}:{}", origin, line, column);
}

bool is_valid_param_name(std::string_view name) {
  if (name.empty()) return false;
  bool seg_empty = true;
  for (char c : name) {
    if (c == '.') {
      if (seg_empty) return false;
      seg_empty = true;
    } else if (is_name_char(c)) {
      seg_empty = false;
    } else {
      return false;
    }
  }
  return !seg_empty;
}

// ---- Config -----------------------------------------------------------------------------

void Config::load_json_file(const std::string& path) {
  load_json_text(read_text_file(path, "config file"), path);
}

std::string clip_long_runs(std::string_view message, std::size_t max_run) {
  std::string out;
  std::size_t i = 0;
  while (i < message.size()) {
    std::size_t j = i;
    while (j < message.size() && !std::isspace(static_cast<unsigned char>(message[j]))) ++j;
    if (j - i > max_run)
      out += fmt::format("{}...({} chars)", message.substr(i, 40), j - i);
    else
      out += message.substr(i, j - i);
    while (j < message.size() && std::isspace(static_cast<unsigned char>(message[j]))) out += message[j++];
    i = j;
  }
  return out;
}

void Config::load_json_text(std::string_view text, const std::string& origin) {
  json doc;
  try {
    doc = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/true,
                      /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    throw ConfigError(fmt::format("{}: invalid JSON: {}", origin, e.what()));
  } catch (const json::exception& e) {
    // e.g. out_of_range 406 "number overflow parsing '1e400'": no position from the parser,
    // so the line of the quoted token is looked up.
    std::string msg = e.what();
    if (const auto close = msg.find("] "); msg.rfind("[json.exception", 0) == 0 && close != std::string::npos)
      msg = msg.substr(close + 2);
    std::string where = origin;
    const auto q0 = msg.find('\''), q1 = q0 == std::string::npos ? q0 : msg.find('\'', q0 + 1);
    if (q1 != std::string::npos && q1 > q0 + 1) {
      const std::string token = msg.substr(q0 + 1, q1 - q0 - 1);
      if (const auto at = text.find(token); at != std::string_view::npos) {
        const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n');
        const auto nl = text.rfind('\n', at);
        const auto col = at - (nl == std::string_view::npos ? 0 : nl + 1) + 1;
        where = fmt::format("{}:{}:{}", origin, line, col);
      }
    }
    throw ConfigError(fmt::format("{}: invalid JSON value: {}", where, msg));
  }
  if (!doc.is_object())
    throw ConfigError(
        fmt::format("{}: the top level must be a JSON object of parameters, got {}", origin,
                    doc.type_name()));

  auto positions = KeyLocator(text, origin).run();
  // {"a":{"b":1}, "a.b":2} sets one parameter twice: report it rather than guess. Two
  // objects for one path ({"a.b":{"c":1}, "a":{"b":{"d":2}}}) are fine: their leaves differ.
  for (const auto& [path, seen] : positions) {
    if (seen.size() < 2) continue;
    auto leaf = std::find_if(seen.begin(), seen.end(), [](const auto& o) { return !o.object; });
    if (leaf == seen.end()) continue;
    const auto& other = leaf == seen.begin() ? seen[1] : seen.front();
    auto earlier = [](const SourcePos& a, const SourcePos& b) {
      return std::pair(a.line, a.column) < std::pair(b.line, b.column);
    };
    const auto& [first, second] = std::minmax(leaf->pos, other.pos, earlier);
    throw ConfigError(fmt::format("duplicate key '{}' ({}); first set at {}", path,
                                  second.str(), first.str()));
  }

  std::vector<std::pair<std::string, const json*>> leaves;
  flatten(doc, "", leaves);
  std::map<std::string, ConfigValue, std::less<>> parsed;
  for (auto& [path, value] : leaves) {
    auto it = positions.find(path);
    SourcePos where = it != positions.end() ? it->second.front().pos : SourcePos{origin, 0, 0};
    if (!is_valid_param_name(path))
      throw ConfigError(
          fmt::format("invalid parameter name '{}' ({}): expected {}", path, where.str(),
                      kNameRule));
    parsed[path] = ConfigValue{*value, false, std::move(where)};
  }
  // Merge only after the whole document is good, so a failed load changes nothing.
  for (auto& [k, v] : parsed) values_.insert_or_assign(k, std::move(v));
}

void Config::set_override(const std::string& assignment) {
  auto eq = assignment.find('=');
  std::string key = trim(std::string_view(assignment).substr(0, eq));
  if (eq == std::string::npos || key.empty())
    throw ConfigError(fmt::format(
        "malformed --set '{}': expected key=value, e.g. --set cell.spes=4", assignment));
  if (!is_valid_param_name(key))
    throw ConfigError(fmt::format("invalid parameter name '{}' in --set '{}': expected {}", key,
                                  assignment, kNameRule));
  std::string text = trim(std::string_view(assignment).substr(eq + 1));
  if (!valid_utf8(text))
    throw ConfigError(fmt::format("--set {}: the value is not valid UTF-8 text", quote(assignment)));
  values_.insert_or_assign(
      key, ConfigValue{json(std::move(text)), true, SourcePos{"command line --set " + assignment}});
}

void Config::set(const std::string& key, json value, const std::string& origin) {
  std::vector<std::pair<std::string, const json*>> leaves;
  json holder = json::object();
  holder[key] = std::move(value);
  flatten(holder, "", leaves);
  for (auto& [path, v] : leaves) {
    if (!is_valid_param_name(path))
      throw ConfigError(fmt::format("invalid parameter name '{}' ({}): expected {}", path,
                                    origin, kNameRule));
    if (v->is_string() && !valid_utf8(v->get_ref<const std::string&>()))
      throw ConfigError(fmt::format("{} ({}): the value is not valid UTF-8 text", path, origin));
    values_.insert_or_assign(path, ConfigValue{*v, false, SourcePos{origin}});
  }
}

const ConfigValue* Config::find(std::string_view key) const {
  auto it = values_.find(key);
  return it == values_.end() ? nullptr : &it->second;
}

std::vector<std::string> Config::keys() const {
  std::vector<std::string> out;
  out.reserve(values_.size());
  for (const auto& kv : values_) out.push_back(kv.first);
  return out;
}

// ---- Values -----------------------------------------------------------------------------

const char* to_string(ParamType t) {
  switch (t) {
    case ParamType::Bool: return "bool";
    case ParamType::Int: return "int";
    case ParamType::Double: return "double";
    case ParamType::String: return "string";
    case ParamType::Enum: return "enum";
    case ParamType::Time: return "time";
  }
  return "?";
}

std::string format_param_value(const ParamValue& v) {
  struct Visitor {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return fmt::format("{}", d); }
    std::string operator()(const std::string& s) const { return s; }
    std::string operator()(Time t) const { return t.str(); }
  };
  return std::visit(Visitor{}, v);
}

json param_value_json(const ParamValue& v) {
  struct Visitor {
    json operator()(bool b) const { return b; }
    json operator()(std::int64_t i) const { return i; }
    json operator()(double d) const { return d; }
    json operator()(const std::string& s) const { return s; }
    json operator()(Time t) const { return t.str(); }
  };
  return std::visit(Visitor{}, v);
}

std::string ParamInfo::value_str() const { return format_param_value(value); }
std::string ParamInfo::default_str() const { return format_param_value(default_value); }

std::string ParamInfo::range_str() const {
  if (type == ParamType::Enum) return join(choices, "|");
  if (type == ParamType::Bool) return "true|false";
  if (min && max)
    return fmt::format("[{}, {}]", format_param_value(*min), format_param_value(*max));
  if (min) return ">= " + format_param_value(*min);
  if (max) return "<= " + format_param_value(*max);
  return "";
}

namespace {

// " cycles" or "" — appended to numbers in messages.
std::string unit_suffix(const ParamInfo& p) { return p.unit.empty() ? "" : " " + p.unit; }

// What a valid value looks like, for "expected ..." messages.
std::string expectation(const ParamInfo& p) {
  std::string range = p.range_str();
  auto bounded = [&](std::string what) {
    if (range.empty()) return what;
    return what + (range[0] == '[' ? " in " : " ") + range + unit_suffix(p);
  };
  switch (p.type) {
    case ParamType::Bool: return "true or false";
    case ParamType::Int: return bounded("an integer");
    case ParamType::Double: return bounded("a number");
    case ParamType::String: return "a string";
    case ParamType::Enum: return "one of the choices: " + join(p.choices, ", ");
    case ParamType::Time: return bounded("a time with a unit (e.g. \"10 ns\")");
  }
  return "?";
}

// How the user's value looks, for "got ..." messages. Long values are cut.
std::string describe(const ConfigValue& cv) {
  std::string text = cv.from_text ? quote(cv.value.get<std::string>())
                                  : std::string(cv.value.type_name()) + " " + cv.value.dump();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

[[noreturn]] void type_error(const ParamInfo& p, const ConfigValue& cv) {
  throw ConfigError(fmt::format("{}: expected {}, got {} ({})", p.name, expectation(p),
                                describe(cv), cv.where.str()));
}

// The user's text for a value that may be given as a string (--set text or JSON string).
const std::string* text_of(const ConfigValue& cv) {
  return cv.value.is_string() ? cv.value.get_ptr<const std::string*>() : nullptr;
}

std::optional<std::int64_t> parse_int(std::string_view s) {
  bool neg = false;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    neg = s[0] == '-';
    s.remove_prefix(1);
  }
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    base = 16;  // addresses and masks read naturally in hex
    s.remove_prefix(2);
  }
  if (s.empty() || s[0] == '+' || s[0] == '-') return std::nullopt;
  std::uint64_t mag = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), mag, base);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  constexpr auto kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  if (neg) {
    if (mag > kMax + 1) return std::nullopt;
    return mag == kMax + 1 ? std::numeric_limits<std::int64_t>::min()
                           : -static_cast<std::int64_t>(mag);
  }
  if (mag > kMax) return std::nullopt;
  return static_cast<std::int64_t>(mag);
}

std::optional<double> parse_double(std::string_view s) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty() || s[0] == '+') return std::nullopt;
  double d = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), d);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(d)) return std::nullopt;
  return d;
}

template <class T>
void check_range(const ParamInfo& p, const ConfigValue& cv, const T& v) {
  bool low = p.min && v < std::get<T>(*p.min);
  bool high = p.max && v > std::get<T>(*p.max);
  if (low || high)
    throw ConfigError(fmt::format("{}: {}{} is out of range {}{} ({})", p.name,
                                  format_param_value(v), unit_suffix(p), p.range_str(),
                                  unit_suffix(p), cv.where.str()));
}

// Converts and validates the user's value for a declared parameter.
ParamValue convert(const ParamInfo& p, const ConfigValue& cv) {
  const json& j = cv.value;
  const std::string* text = text_of(cv);
  switch (p.type) {
    case ParamType::Bool: {
      if (cv.from_text) {
        if (*text == "true" || *text == "1") return true;
        if (*text == "false" || *text == "0") return false;
        type_error(p, cv);
      }
      if (!j.is_boolean()) type_error(p, cv);
      return j.get<bool>();
    }
    case ParamType::Int: {
      std::int64_t v = 0;
      if (cv.from_text) {
        auto parsed = parse_int(*text);
        if (!parsed) type_error(p, cv);
        v = *parsed;
      } else if (j.is_number_unsigned()) {
        // Larger than any int64: certainly out of range, whatever the bounds.
        if (j.get<std::uint64_t>() >
            static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
          type_error(p, cv);
        v = j.get<std::int64_t>();
      } else if (j.is_number_integer()) {
        v = j.get<std::int64_t>();
      } else {
        type_error(p, cv);  // 3.0 included: a float in the file hints at a wrong unit
      }
      check_range(p, cv, v);
      return v;
    }
    case ParamType::Double: {
      double v = 0;
      if (cv.from_text) {
        auto parsed = parse_double(*text);
        if (!parsed) type_error(p, cv);
        v = *parsed;
      } else if (j.is_number()) {
        v = j.get<double>();
        if (!std::isfinite(v)) type_error(p, cv);
      } else {
        type_error(p, cv);
      }
      check_range(p, cv, v);
      return v;
    }
    case ParamType::String: {
      if (!text) type_error(p, cv);
      return *text;
    }
    case ParamType::Enum: {
      if (!text) type_error(p, cv);
      if (std::find(p.choices.begin(), p.choices.end(), *text) == p.choices.end())
        throw ConfigError(fmt::format("{}: {} is not one of the choices: {} ({})", p.name,
                                      quote(*text), join(p.choices, ", "), cv.where.str()));
      return *text;
    }
    case ParamType::Time: {
      if (!text) type_error(p, cv);
      std::string t = trim(*text);
      // parse_time reads a bare number as femtoseconds; in a config "10" more likely
      // meant ns or cycles, so a unit is required.
      if (t.empty() || !std::isalpha(static_cast<unsigned char>(t.back()))) type_error(p, cv);
      Time v;
      try {
        v = parse_time(t);
      } catch (const std::invalid_argument& e) {
        throw ConfigError(fmt::format("{}: {}; expected {} ({})", p.name, e.what(),
                                      expectation(p), cv.where.str()));
      }
      check_range(p, cv, v);
      return v;
    }
  }
  type_error(p, cv);
}

[[noreturn]] void spec_error(const std::string& name, const std::string& why) {
  throw std::logic_error(fmt::format("parameter '{}': {}", name, why));
}

// Programming errors in a declaration: caught the first time the model runs.
void validate_spec(const ParamInfo& p) {
  if (!is_valid_param_name(p.name))
    spec_error(p.name, std::string("invalid name: expected ") + kNameRule);
  if (p.description.empty()) spec_error(p.name, "no description (parameters are documented)");
  bool numeric = p.type == ParamType::Int || p.type == ParamType::Double ||
                 p.type == ParamType::Time;
  if (!numeric && (p.min || p.max)) spec_error(p.name, "min/max only apply to numbers and times");
  if (p.type != ParamType::Enum && !p.choices.empty())
    spec_error(p.name, "choices only apply to string parameters");
  if (p.type == ParamType::Double) {
    auto finite = [](const std::optional<ParamValue>& v) {
      return !v || std::isfinite(std::get<double>(*v));
    };
    if (!std::isfinite(std::get<double>(p.default_value)) || !finite(p.min) || !finite(p.max))
      spec_error(p.name, "default and bounds must be finite");
  }
  if (p.min && p.max && *p.max < *p.min) spec_error(p.name, "min > max");
  if ((p.min && p.default_value < *p.min) || (p.max && p.default_value > *p.max))
    spec_error(p.name, fmt::format("default {} outside {}", p.default_str(), p.range_str()));
  if (p.type == ParamType::Enum) {
    std::set<std::string> seen;
    for (const auto& c : p.choices)
      if (c.empty() || !seen.insert(c).second) spec_error(p.name, "empty or repeated choice");
    if (!seen.count(std::get<std::string>(p.default_value)))
      spec_error(p.name, fmt::format("default '{}' is not one of the choices {}", p.default_str(),
                                     p.range_str()));
  }
}

// The first difference between two declarations of one name, or "" if they agree.
std::string spec_difference(const ParamInfo& a, const ParamInfo& b) {
  auto opt = [](const std::optional<ParamValue>& v) {
    return v ? format_param_value(*v) : std::string("none");
  };
  if (a.type != b.type) return fmt::format("type {} vs {}", to_string(a.type), to_string(b.type));
  if (a.default_value != b.default_value)
    return fmt::format("default {} vs {}", a.default_str(), b.default_str());
  if (a.min != b.min) return fmt::format("min {} vs {}", opt(a.min), opt(b.min));
  if (a.max != b.max) return fmt::format("max {} vs {}", opt(a.max), opt(b.max));
  if (a.choices != b.choices) return fmt::format("choices {} vs {}", a.range_str(), b.range_str());
  if (a.unit != b.unit) return fmt::format("unit '{}' vs '{}'", a.unit, b.unit);
  if (a.description != b.description)
    return fmt::format("description \"{}\" vs \"{}\"", a.description, b.description);
  return "";
}

std::vector<std::string> split_dots(std::string_view s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    auto dot = s.find('.', start);
    out.emplace_back(s.substr(start, dot == std::string_view::npos ? dot : dot - start));
    if (dot == std::string_view::npos) return out;
    start = dot + 1;
  }
}

}  // namespace

// ---- ParamRegistry ----------------------------------------------------------------------

ParamRegistry::ParamRegistry() : config_(&empty_) {}
ParamRegistry::ParamRegistry(const Config& config) : config_(&config) {}

const ParamValue& ParamRegistry::declare_impl(ParamInfo info) {
  validate_spec(info);
  if (auto it = params_.find(info.name); it != params_.end()) {
    std::string diff = spec_difference(it->second, info);
    if (!diff.empty())
      throw std::logic_error(
          fmt::format("parameter '{}' declared twice with different specs: {}", info.name, diff));
    return it->second.value;
  }
  if (const ConfigValue* cv = config_->find(info.name)) {
    info.value = convert(info, *cv);
    info.source = cv->where.str();
    info.user_set = true;
  } else {
    info.source = "default";
  }
  info.order = params_.size();
  return params_.emplace(info.name, std::move(info)).first->second.value;
}

std::int64_t ParamRegistry::get_int(const std::string& name, std::int64_t def, std::int64_t min,
                                    std::int64_t max, const std::string& unit,
                                    const std::string& desc) {
  return declare(
      ParamSpec<std::int64_t>(name, def).in_range(min, max).with_unit(unit).describe(desc));
}

double ParamRegistry::get_double(const std::string& name, double def, double min, double max,
                                 const std::string& unit, const std::string& desc) {
  return declare(ParamSpec<double>(name, def).in_range(min, max).with_unit(unit).describe(desc));
}

bool ParamRegistry::get_bool(const std::string& name, bool def, const std::string& desc) {
  return declare(ParamSpec<bool>(name, def).describe(desc));
}

std::string ParamRegistry::get_enum(const std::string& name, const std::string& def,
                                    const std::vector<std::string>& choices,
                                    const std::string& desc) {
  if (choices.empty()) spec_error(name, "an enum needs at least one choice");
  return declare(ParamSpec<std::string>(name, def).one_of(choices).describe(desc));
}

std::string ParamRegistry::get_string(const std::string& name, const std::string& def,
                                      const std::string& desc) {
  return declare(ParamSpec<std::string>(name, def).describe(desc));
}

Time ParamRegistry::get_time(const std::string& name, Time def, Time min, Time max,
                             const std::string& desc) {
  return declare(ParamSpec<Time>(name, def).in_range(min, max).describe(desc));
}

bool ParamRegistry::contains(std::string_view name) const { return find(name) != nullptr; }

const ParamInfo* ParamRegistry::find(std::string_view name) const {
  auto it = params_.find(name);
  return it == params_.end() ? nullptr : &it->second;
}

std::vector<ParamInfo> ParamRegistry::params(Order order) const {
  std::vector<ParamInfo> out;
  out.reserve(params_.size());
  for (const auto& kv : params_) out.push_back(kv.second);
  if (order == Order::ByDeclaration)
    std::sort(out.begin(), out.end(),
              [](const ParamInfo& a, const ParamInfo& b) { return a.order < b.order; });
  return out;
}

std::vector<std::string> ParamRegistry::unused_keys(const Config& config) const {
  std::vector<std::string> out;
  for (const auto& kv : config.entries())
    if (!params_.count(kv.first)) out.push_back(kv.first);
  return out;
}

void ParamRegistry::check_unused(const Config& config) const {
  constexpr std::size_t kMaxListed = 12;
  auto list = [&](std::vector<std::string> names) {
    std::size_t more = names.size() > kMaxListed ? names.size() - kMaxListed : 0;
    names.resize(std::min(names.size(), kMaxListed));
    std::string s = join(names, ", ");
    if (more) s += fmt::format(" (and {} more)", more);
    return s;
  };

  std::vector<std::string> lines;
  for (const auto& key : unused_keys(config)) {
    std::string line = fmt::format("unknown parameter '{}' ({})", key,
                                   config.find(key)->where.str());
    // A misspelling is usually within a few edits; allow more for longer names.
    std::size_t limit = std::clamp<std::size_t>(key.size() / 4, 1, 3);
    std::size_t best = std::numeric_limits<std::size_t>::max();
    std::vector<std::string> close;
    for (const auto& kv : params_) {
      std::size_t d = edit_distance(key, kv.first);
      if (d < best) {
        best = d;
        close.clear();
      }
      if (d == best && close.size() < 3) close.push_back("'" + kv.first + "'");
    }
    if (best <= limit) {
      line += "; did you mean " + join(close, " or ") + "?";
    } else {
      // No close name: show what exists under the longest prefix the key shares with the
      // declared names ("cell.spe.foo" -> everything under "cell.spe").
      auto segs = split_dots(key);
      bool found = false;
      for (std::size_t n = segs.size(); n >= 1 && !found; --n) {
        std::vector<std::string> first(segs.begin(), segs.begin() + static_cast<std::ptrdiff_t>(n));
        std::string prefix = join(first, ".") + ".";
        std::vector<std::string> under;
        for (auto it = params_.lower_bound(prefix);
             it != params_.end() && it->first.compare(0, prefix.size(), prefix) == 0; ++it)
          under.push_back(it->first);
        if (!under.empty()) {
          line += fmt::format("; valid parameters under '{}': {}",
                              prefix.substr(0, prefix.size() - 1), list(std::move(under)));
          found = true;
        }
      }
      if (!found) {
        std::set<std::string> tops;
        for (const auto& kv : params_) tops.insert(split_dots(kv.first).front());
        if (tops.empty())
          line += "; no parameters are declared";
        else
          line += "; valid top-level groups: " +
                  list(std::vector<std::string>(tops.begin(), tops.end()));
      }
    }
    lines.push_back(std::move(line));
  }
  if (lines.empty()) return;
  if (lines.size() == 1) throw ConfigError(lines.front());
  throw ConfigError(fmt::format("{} unknown parameters (no model declared them):\n  {}",
                                lines.size(), join(lines, "\n  ")));
}

json ParamRegistry::to_json() const {
  json out = json::object();
  for (const auto& [name, p] : params_) out[name] = param_value_json(p.value);
  return out;
}

std::string ParamRegistry::format_table() const {
  std::vector<std::array<std::string, 6>> rows;
  rows.push_back({"NAME", "VALUE", "DEFAULT", "UNIT", "RANGE/CHOICES", "DESCRIPTION"});
  bool any_user = false;
  for (const auto& [name, p] : params_) {
    std::string value = p.value_str();
    if (!p.is_default()) {
      value += "*";
      any_user = true;
    }
    rows.push_back({name, value, p.default_str(), p.unit, p.range_str(), p.description});
  }
  std::array<std::size_t, 6> width{};
  for (const auto& r : rows)
    for (std::size_t c = 0; c < r.size(); ++c) width[c] = std::max(width[c], r[c].size());
  std::string out;
  for (const auto& r : rows) {
    std::string line;
    for (std::size_t c = 0; c + 1 < r.size(); ++c) line += fmt::format("{:<{}}  ", r[c], width[c]);
    line += r.back();
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  if (any_user) out += "* set by the user\n";
  return out;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  // Three rolling rows: the transposition case looks two rows back.
  std::vector<std::size_t> prev2(b.size() + 1), prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        cur[j] = std::min(cur[j], prev2[j - 2] + 1);
    }
    std::swap(prev2, prev);
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace tlm
