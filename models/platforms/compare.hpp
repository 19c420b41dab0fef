#pragma once
// `rtlm compare REF NEW`: two runs' results (report.json, stats.json, verify.json, a run
// directory or a tree of run directories) compared value by value under per-statistic
// tolerances (docs/compare.md). The timing tier (verification/timing/) checks its references
// with it.
//
// Every JSON document is flattened into dotted paths of leaves ("stats.example.gen0.latency.mean",
// array elements as "frame_times_s[1]"); numbers compare under the first tolerance rule whose
// glob matches the path, everything else (strings, booleans, null, a change of type) exactly.
// A path in REF but not in NEW is "missing", one in NEW only "added"; both are differences.
#include <cstddef>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace rtlm::compare {

// The leaves of a JSON document by dotted path, in path order. Objects join their keys with
// '.', arrays append "[i]"; an empty object or array is a leaf of its own ({} or []). A
// top-level scalar has the path "".
std::map<std::string, nlohmann::json> flatten(const nlohmann::json& doc);

// Globs over dotted paths: '*' matches any run of characters within one segment (not '.'),
// '?' one character other than '.', and a segment that is exactly "**" any number of whole
// segments, none included ("**.mean" matches "mean" and "a.b.mean"). Everything else is
// literal, '[' and ']' included ("buckets[*]"). The whole path must match.
bool glob_match(std::string_view glob, std::string_view path);
// Why a glob is unusable ("" if it is fine): empty, an empty segment ("a..b", a leading or
// trailing '.'), "**" inside a segment ("a**"), or a '{', '}' or '\' (no alternatives or
// escapes: no path holds them).
std::string glob_problem(std::string_view glob);

// What a rule does with the values its glob matches.
struct Rule {
  enum class Kind { kTolerance, kExact, kIgnore };
  std::string match;  // the glob; empty for the default rule
  Kind kind = Kind::kExact;
  double abs = 0.0;  // |new - ref| <= abs passes ...
  double rel = 0.0;  // ... as does |new - ref| <= rel * max(|ref|, |new|)
  std::string label;  // how output names it: "default", "rules[2] stats.**.mean", "built-in host_*"
  // "abs=1e-09 rel=0.01", "exact" or "ignore".
  std::string describe() const;
};

// A tolerance file, or the built-in defaults (exact, with the built-in ignores).
struct Tolerances {
  Rule fallback;            // "default": for paths no rule matches
  std::vector<Rule> rules;  // in order: the built-in ignores, then the file's rules
  bool ref_keys_only = false;  // only paths present in REF are compared ("added" is not looked for)
  std::string source = "built-in";  // the file, for the output

  // Exact by default, ignoring what always differs between two runs of the same thing:
  // host_* (host timing: host_time_s, host_run_s, ...) and **.desc (a stat's description).
  static Tolerances builtin();
  // Reads and validates a tolerance file (schema in docs/compare.md). Throws tlm::ConfigError
  // naming the file, the key (JSON path, "rules[1].rel") and what is valid.
  static Tolerances load(const std::filesystem::path& file);
  static Tolerances parse(const nlohmann::json& doc, const std::string& file);

  // The first rule matching the path, else the default; its index in rules (-1: default).
  int rule_index(const std::string& path) const;
  const Rule& rule_for(const std::string& path) const;
};

// One value that differs between REF and NEW.
struct Change {
  enum class Kind { kValue, kType, kMissing, kAdded };
  std::string path;
  Kind kind = Kind::kValue;
  nlohmann::json ref, now;  // null for the side that lacks the path
  // Numbers only (both sides numbers): new - ref and (new - ref) / |ref| (+-inf from 0).
  std::optional<double> delta, rel_delta;
  std::string rule;  // label of the rule that applied
  bool within = false;  // within the rule's tolerance: reported only with --all
};

// The comparison of one pair of documents (or a run present on one side only).
struct FileResult {
  std::string name;  // relative name: "report.json", "tre-a/report.json"
  std::filesystem::path ref_path, new_path;  // empty on the side that lacks it
  std::size_t compared = 0;  // paths compared (present on both sides, not ignored)
  std::vector<Change> changes;  // every difference, beyond tolerance first, by size
  std::map<std::string, std::size_t> ignored;  // rule label -> paths it ignored
  enum class Side { kBoth, kRefOnly, kNewOnly } side = Side::kBoth;  // a run or file on one side only
  std::size_t failures() const;  // changes beyond tolerance (+1 for a one-sided run)
  bool one_sided() const { return side != Side::kBoth; }
};

// Compares two documents. match_counts (indexed like tol.rules, grown as needed) counts the
// paths each rule matched, so that a rule matching nothing can be pointed out.
FileResult compare_json(const nlohmann::json& ref, const nlohmann::json& now, const Tolerances& tol,
                        std::string name, std::vector<std::size_t>* match_counts = nullptr);

// Sorts changes: beyond tolerance before within; then changes without a size (type, string,
// missing, added) before numbers; numbers by |rel delta|, then |delta|, descending; then path.
void sort_changes(std::vector<Change>& changes);

// What REF and NEW are, paired up: for each pair the two files (one empty for a run on one
// side only). A file against a file; a run directory (holding report.json, stats.json or
// verify.json) against a run directory or a file; a tree of run directories against a tree,
// paired by relative path. Throws tlm::ConfigError when a path is missing or the two cannot
// be paired (a file against a tree).
struct FilePair {
  std::string name;
  std::filesystem::path ref, now;
};
std::vector<FilePair> pair_up(const std::filesystem::path& ref, const std::filesystem::path& now);

// `rtlm compare` options.
struct Options {
  std::string ref, now;
  std::string tolerances;  // file; empty: built-in
  bool ref_keys_only = false;
  bool all = false;  // also list changes within tolerance
  int max_lines = 40;  // changes listed per pair; 0: all
  std::string junit;  // JUnit XML file to write; empty: none
};

// Runs the comparison, prints the changes on `out` and errors on `err`; returns 0 (all within
// tolerance), 1 (differences) or 2 (usage, unreadable input or a bad tolerance file).
int run(const Options& opt, std::ostream& out, std::ostream& err);

// The text table of one pair's changes (at most max_lines rows; 0: all), as run() prints it.
std::string format_result(const FileResult& r, bool all, int max_lines);

}  // namespace rtlm::compare
