#pragma once
// Configuration: hierarchical, self-documenting parameters (in the spirit of SST's
// ELI parameter documentation).
//
//   Config        the user's values: JSON files and --set overrides, each value
//                 remembering where it came from ("scene.json:12:5").
//   ParamRegistry one per simulation: models declare every parameter they read
//                 (name, type, default, unit, range or choices, description) and get
//                 back the user's validated value or the default. After the platform is
//                 built, check_unused() reports every user key no model declared.
//
// Parameter names are dotted paths of segments [A-Za-z0-9_-]+: "cell.spe.count".
// In JSON, nested objects flatten to dotted keys, so {"cell":{"spe":{"count":4}}} and
// {"cell.spe.count": 4} are the same setting.
//
// There is no global state: two simulations in one process each own a Config and a
// ParamRegistry and cannot see each other's parameters.
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "tlm/time.hpp"

namespace tlm {

// A user error in the configuration (bad value, unknown key, unreadable file). The message
// names the key, the source position and what would have been valid.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The message with every whitespace-free run longer than `max_run` characters (longer than any sane path) cut to its
// first 40 and a count: a 10 MB value or key is not echoed back whole.
std::string clip_long_runs(std::string_view message, std::size_t max_run = 400);

// Where one user value came from: a JSON key's position, or a command-line --set.
struct SourcePos {
  std::string origin;  // file name / origin name, or "command line --set a.b=v"
  int line = 0;        // 1-based; 0 when the origin has no position (command line)
  int column = 0;      // 1-based, counted in characters (UTF-8 code points)

  // "scene.json:12:5", or just the origin when there is no position.
  std::string str() const;
};

// One value given by the user. JSON values keep their JSON type; --set values are raw text
// that is parsed according to the parameter's declared type when a model declares it.
struct ConfigValue {
  nlohmann::json value;    // the JSON value, or a string holding the --set text
  bool from_text = false;  // true for --set: `value` is text to be parsed per type
  SourcePos where;
};

// The user's parameter values, merged from several sources; later sources override
// earlier ones key by key.
class Config {
 public:
  // Reads and merges a JSON file; `path` is used as the origin name in messages.
  // Throws ConfigError if the file cannot be read, is not valid JSON (nlohmann's
  // parse_error message, prefixed with the file name), has no top-level object, has an
  // invalid key or sets the same flattened key twice.
  void load_json_file(const std::string& path);
  // Same for JSON text held in memory; `origin` names it in messages. Comments (// and
  // /* */) are accepted, as nlohmann's ignore_comments allows.
  void load_json_text(std::string_view text, const std::string& origin);
  // A command-line override "a.b.c=value". The value text is kept raw and parsed per the
  // declared type later. Throws ConfigError when there is no '=' or the key is invalid.
  void set_override(const std::string& assignment);
  // Programmatic setting (tests, tools); `origin` names it in messages.
  void set(const std::string& key, nlohmann::json value, const std::string& origin = "program");

  const ConfigValue* find(std::string_view key) const;
  bool contains(std::string_view key) const { return find(key) != nullptr; }
  bool empty() const { return values_.empty(); }
  std::size_t size() const { return values_.size(); }
  // All keys, sorted.
  std::vector<std::string> keys() const;
  const std::map<std::string, ConfigValue, std::less<>>& entries() const { return values_; }

 private:
  std::map<std::string, ConfigValue, std::less<>> values_;
};

// The type of a declared parameter. Enum is a string restricted to a list of choices.
enum class ParamType { Bool, Int, Double, String, Enum, Time };
const char* to_string(ParamType t);

// A parameter value of any declared type.
using ParamValue = std::variant<bool, std::int64_t, double, std::string, Time>;

// What a model declares about one parameter. T is one of bool, std::int64_t, double,
// std::string (an enum when `choices` is non-empty) or Time. Built fluently:
//   reg.declare(ParamSpec<std::int64_t>("cell.spe.count", 8).in_range(1, 8)
//                   .with_unit("SPEs").describe("SPEs in use (CBE handbook: 8 per chip)"));
template <class T>
struct ParamSpec {
  std::string name;                  // full dotted name
  T default_value{};                 // used when the user gives no value
  std::string unit;                  // e.g. "cycles", "bytes", "MHz"; "" when unitless
  std::optional<T> min;              // inclusive bounds, numbers and Time only
  std::optional<T> max;
  std::vector<std::string> choices;  // enums only (T = std::string)
  std::string description;           // one line; cite the default's source

  ParamSpec(std::string n, T def) : name(std::move(n)), default_value(std::move(def)) {}
  ParamSpec& in_range(T lo, T hi) {
    min = std::move(lo);
    max = std::move(hi);
    return *this;
  }
  ParamSpec& at_least(T lo) {
    min = std::move(lo);
    return *this;
  }
  ParamSpec& at_most(T hi) {
    max = std::move(hi);
    return *this;
  }
  ParamSpec& with_unit(std::string u) {
    unit = std::move(u);
    return *this;
  }
  ParamSpec& one_of(std::vector<std::string> c) {
    choices = std::move(c);
    return *this;
  }
  ParamSpec& describe(std::string d) {
    description = std::move(d);
    return *this;
  }
};

// A declared parameter: its spec (type-erased), current value and where that came from.
struct ParamInfo {
  std::string name;
  ParamType type = ParamType::Int;
  ParamValue default_value;
  ParamValue value;
  std::optional<ParamValue> min;
  std::optional<ParamValue> max;
  std::vector<std::string> choices;
  std::string unit;
  std::string description;
  std::string source;      // "default", or the SourcePos string of the user's value
  bool user_set = false;   // the value came from the Config rather than the default
  std::size_t order = 0;   // declaration index, 0-based

  bool is_default() const { return !user_set; }
  // Human-readable renderings used by the table: "10 ns", "true", "timed", "0.5".
  std::string value_str() const;
  std::string default_str() const;
  // "[1, 8]", ">= 1", "functional|timed", "true|false", or "".
  std::string range_str() const;
};

// Renders a parameter value as text ("10 ns", "true", "4", "0.25", "timed").
std::string format_param_value(const ParamValue& v);
// The JSON form of a value: numbers and bools as JSON, strings as strings, Time as its
// str() text ("12.5 ns") so that it can be loaded back.
nlohmann::json param_value_json(const ParamValue& v);

// The parameters of one simulation. Holds a reference to the Config it reads from, which
// must outlive the registry. Not thread-safe: models declare while the platform is built.
class ParamRegistry {
 public:
  enum class Order { ByName, ByDeclaration };

  // A registry without user values (every parameter takes its default).
  ParamRegistry();
  explicit ParamRegistry(const Config& config);
  ParamRegistry(const Config&&) = delete;  // the registry keeps a reference
  ParamRegistry(const ParamRegistry&) = delete;
  ParamRegistry& operator=(const ParamRegistry&) = delete;

  // Declares a parameter and returns the value to use: the user's value (converted and
  // validated; ConfigError if wrong) or the default. Declaring the same name again with an
  // identical spec returns the same value; a different spec, or an inconsistent spec
  // (default out of range, choices on a non-string...), throws std::logic_error.
  template <class T>
  T declare(const ParamSpec<T>& spec) {
    static_assert(std::is_same_v<T, bool> || std::is_same_v<T, std::int64_t> ||
                      std::is_same_v<T, double> || std::is_same_v<T, std::string> ||
                      std::is_same_v<T, Time>,
                  "parameter types: bool, std::int64_t, double, std::string, tlm::Time");
    ParamInfo info;
    info.name = spec.name;
    info.type = type_of<T>(spec.choices.empty());
    info.default_value = spec.default_value;
    info.value = spec.default_value;
    if (spec.min) info.min = ParamValue(*spec.min);
    if (spec.max) info.max = ParamValue(*spec.max);
    info.choices = spec.choices;
    info.unit = spec.unit;
    info.description = spec.description;
    return std::get<T>(declare_impl(std::move(info)));
  }

  // Convenience forms of declare().
  std::int64_t get_int(const std::string& name, std::int64_t def, std::int64_t min,
                       std::int64_t max, const std::string& unit, const std::string& desc);
  double get_double(const std::string& name, double def, double min, double max,
                    const std::string& unit, const std::string& desc);
  bool get_bool(const std::string& name, bool def, const std::string& desc);
  std::string get_enum(const std::string& name, const std::string& def,
                       const std::vector<std::string>& choices, const std::string& desc);
  std::string get_string(const std::string& name, const std::string& def,
                         const std::string& desc);
  Time get_time(const std::string& name, Time def, Time min, Time max, const std::string& desc);

  // Throws one ConfigError listing every key of `config` that no model declared, each with
  // its source position and either a did-you-mean suggestion (edit distance) or the valid
  // parameters under the closest existing prefix. Does nothing when all keys are known.
  void check_unused(const Config& config) const;
  void check_unused() const { check_unused(*config_); }
  // The keys of `config` that no model declared, sorted.
  std::vector<std::string> unused_keys(const Config& config) const;

  bool contains(std::string_view name) const;
  const ParamInfo* find(std::string_view name) const;
  std::size_t size() const { return params_.size(); }
  std::vector<ParamInfo> params(Order order = Order::ByName) const;

  // {"cell.spe.count": 8, "cell.eib.latency": "10 ns", ...}: flat dotted keys (sorted),
  // current values. Loading it back with Config::load_json_text reproduces the run.
  nlohmann::json to_json() const;
  // Aligned text table: name, value, default, unit, range/choices, description, sorted by
  // name. Values the user set (rather than defaults) are marked with a trailing '*'.
  std::string format_table() const;

 private:
  template <class T>
  static constexpr ParamType type_of(bool no_choices) {
    if constexpr (std::is_same_v<T, bool>) return ParamType::Bool;
    else if constexpr (std::is_same_v<T, std::int64_t>) return ParamType::Int;
    else if constexpr (std::is_same_v<T, double>) return ParamType::Double;
    else if constexpr (std::is_same_v<T, Time>) return ParamType::Time;
    else return no_choices ? ParamType::String : ParamType::Enum;
  }
  const ParamValue& declare_impl(ParamInfo info);

  Config empty_;  // backs the default constructor
  const Config* config_;
  std::map<std::string, ParamInfo, std::less<>> params_;
};

// Optimal-string-alignment edit distance (insertions, deletions, substitutions and
// adjacent transpositions each cost 1). Exposed for tests and tools.
std::size_t edit_distance(std::string_view a, std::string_view b);

// True for a valid dotted parameter name: non-empty segments of [A-Za-z0-9_-].
bool is_valid_param_name(std::string_view name);

}  // namespace tlm
