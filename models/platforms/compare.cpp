#include "models/platforms/compare.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "models/platforms/junit.hpp"
#include "tlm/config.hpp"
#include "tlm/input_file.hpp"

namespace rtlm::compare {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kMaxDepth = 256;  // deeper JSON is refused rather than recursed into
constexpr std::uint64_t kMaxInputBytes = std::uint64_t{1} << 30;
// The files of a run directory that compare looks at, in order of preference for the
// report: report.json holds stats.json's content under "stats", so stats.json is compared
// only when a side has no report.json.
constexpr const char* kReportFiles[] = {"report.json", "stats.json"};
constexpr const char* kVerifyFile = "verify.json";

void flatten_into(const json& j, const std::string& path, int depth, std::map<std::string, json>& out) {
  if (depth > kMaxDepth) throw tlm::ConfigError(fmt::format("'{}': nested deeper than {} levels", path, kMaxDepth));
  if (j.is_object() && !j.empty()) {
    for (const auto& [k, v] : j.items()) flatten_into(v, path.empty() ? k : path + "." + k, depth + 1, out);
  } else if (j.is_array() && !j.empty()) {
    for (std::size_t i = 0; i < j.size(); ++i) flatten_into(j[i], fmt::format("{}[{}]", path, i), depth + 1, out);
  } else {
    out[path] = j;  // a later duplicate ("a.b" as a key and as a path) keeps the last; see docs
  }
}

std::vector<std::string_view> split_dots(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t dot = s.find('.', pos);
    if (dot == std::string_view::npos) {
      out.push_back(s.substr(pos));
      return out;
    }
    out.push_back(s.substr(pos, dot - pos));
    pos = dot + 1;
  }
}

// '*' and '?' within one segment (the classic iterative wildcard match).
bool segment_match(std::string_view g, std::string_view s) {
  std::size_t gi = 0, si = 0, star = std::string_view::npos, mark = 0;
  while (si < s.size()) {
    if (gi < g.size() && (g[gi] == '?' || g[gi] == s[si])) {
      ++gi, ++si;
    } else if (gi < g.size() && g[gi] == '*') {
      star = gi++;
      mark = si;
    } else if (star != std::string_view::npos) {
      gi = star + 1;
      si = ++mark;
    } else {
      return false;
    }
  }
  while (gi < g.size() && g[gi] == '*') ++gi;
  return gi == g.size();
}

bool segments_match(const std::vector<std::string_view>& g, std::size_t gi, const std::vector<std::string_view>& p,
                    std::size_t pi) {
  if (gi == g.size()) return pi == p.size();
  if (g[gi] == "**") {
    for (std::size_t k = pi; k <= p.size(); ++k)
      if (segments_match(g, gi + 1, p, k)) return true;
    return false;
  }
  return pi < p.size() && segment_match(g[gi], p[pi]) && segments_match(g, gi + 1, p, pi + 1);
}

double to_double(const json& j) { return j.get<double>(); }

// new - ref, exactly for integers that fit (counters beyond 2^53 stay exact in the sign).
double difference(const json& ref, const json& now) {
  if (ref.is_number_integer() && now.is_number_integer()) {
    const auto wide = [](const json& j) -> long double {
      return j.is_number_unsigned() ? static_cast<long double>(j.get<std::uint64_t>())
                                    : static_cast<long double>(j.get<std::int64_t>());
    };
    return static_cast<double>(wide(now) - wide(ref));
  }
  return to_double(now) - to_double(ref);
}

std::string show(const json& j) {
  std::string s = j.dump();
  if (s.size() > 28) s = s.substr(0, 25) + "...";
  return s;
}

std::string show_delta(const Change& c) {
  if (!c.delta) return "";
  return fmt::format("{:+.6g}", *c.delta);
}

std::string show_rel(const Change& c) {
  if (!c.rel_delta) return "";
  if (std::isinf(*c.rel_delta)) return *c.rel_delta > 0 ? "+inf" : "-inf";
  return fmt::format("{:+.3g}%", 100.0 * *c.rel_delta);
}

const char* kind_word(const Change& c) {
  if (c.within) return "within";
  switch (c.kind) {
    case Change::Kind::kValue: return "changed";
    case Change::Kind::kType: return "type";
    case Change::Kind::kMissing: return "missing";
    case Change::Kind::kAdded: return "added";
  }
  return "?";
}

// ---- tolerance files ---------------------------------------------------------------------

[[noreturn]] void bad(const std::string& file, const std::string& key, const std::string& what) {
  throw tlm::ConfigError(fmt::format("{}: {}: {}", file, key.empty() ? "(top level)" : key, what));
}

double tolerance_value(const json& v, const std::string& file, const std::string& key) {
  if (!v.is_number()) bad(file, key, fmt::format("must be a number >= 0 (got {})", v.dump()));
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < 0) bad(file, key, fmt::format("must be a finite number >= 0 (got {})", v.dump()));
  return x;
}

// A rule's body: abs/rel, exact or ignore (and match/why for rules, which the caller allows).
Rule parse_rule(const json& r, const std::string& file, const std::string& key, bool is_default) {
  static const std::set<std::string> kRuleKeys{"match", "abs", "rel", "exact", "ignore", "why"};
  static const std::set<std::string> kDefaultKeys{"abs", "rel", "exact", "why"};
  const auto& valid = is_default ? kDefaultKeys : kRuleKeys;
  const std::string valid_list = is_default ? "abs, rel, exact, why" : "match, abs, rel, exact, ignore, why";
  if (!r.is_object()) bad(file, key, fmt::format("must be an object with keys {} (got {})", valid_list, show(r)));
  for (const auto& [k, v] : r.items())
    if (!valid.count(k)) bad(file, key + "." + k, "unknown key; valid: " + valid_list);
  Rule rule;
  if (!is_default) {
    if (!r.contains("match")) bad(file, key + ".match", "missing: each rule needs a glob over dotted paths");
    const json& m = r["match"];
    if (!m.is_string()) bad(file, key + ".match", fmt::format("must be a string (got {})", show(m)));
    rule.match = m.get<std::string>();
    if (const std::string why = glob_problem(rule.match); !why.empty())
      bad(file, key + ".match", fmt::format("bad glob '{}': {}", rule.match, why));
  }
  if (r.contains("why") && !r["why"].is_string()) bad(file, key + ".why", "must be a string (free text)");
  const auto flag = [&](const char* name) {
    if (!r.contains(name)) return false;
    if (!r[name].is_boolean()) bad(file, key + "." + name, fmt::format("must be true or false (got {})", show(r[name])));
    return r[name].get<bool>();
  };
  const bool exact = flag("exact");
  const bool ignore = !is_default && flag("ignore");
  const bool has_abs = r.contains("abs"), has_rel = r.contains("rel");
  if (has_abs) rule.abs = tolerance_value(r["abs"], file, key + ".abs");
  if (has_rel) rule.rel = tolerance_value(r["rel"], file, key + ".rel");
  if ((exact || ignore) && (has_abs || has_rel))
    bad(file, key, fmt::format("'{}: true' cannot be combined with abs or rel", exact ? "exact" : "ignore"));
  if (exact && ignore) bad(file, key, "'exact' and 'ignore' cannot both be true");
  if (ignore) rule.kind = Rule::Kind::kIgnore;
  else if (has_abs || has_rel) rule.kind = Rule::Kind::kTolerance;
  else if (exact) rule.kind = Rule::Kind::kExact;
  else bad(file, key, "needs one of abs, rel (numbers >= 0), exact: true" + std::string(is_default ? "" : " or ignore: true"));
  return rule;
}

json load_json(const fs::path& p, const std::string& what) {
  std::string text, why;
  tlm::check_input_file(p, what);
  if (!tlm::read_regular_file(p, kMaxInputBytes, text, why))
    throw tlm::ConfigError(fmt::format("{}: cannot read '{}': {}", what, p.string(), why));
  try {
    return json::parse(text, nullptr, true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    const std::size_t at = std::min<std::size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n');
    const std::size_t nl = text.rfind('\n', at == 0 ? 0 : at - 1);
    const std::size_t col = nl == std::string::npos ? at + 1 : at - nl;
    std::string msg = e.what();
    if (const auto pos = msg.find("parse error"); pos != std::string::npos) msg = msg.substr(pos);
    throw tlm::ConfigError(fmt::format("{}:{}:{}: not valid JSON: {}", p.string(), line, col, msg));
  }
}

// ---- pairing -----------------------------------------------------------------------------

enum class What { kFile, kRun, kTree };

bool is_run_dir(const fs::path& d) {
  std::error_code ec;
  for (const char* f : kReportFiles)
    if (fs::is_regular_file(d / f, ec)) return true;
  return fs::is_regular_file(d / kVerifyFile, ec);
}

What classify(const fs::path& p, const char* side) {
  std::error_code ec;
  const auto st = fs::status(p, ec);
  if (ec || !fs::exists(st)) throw tlm::ConfigError(fmt::format("{} '{}': no such file or directory", side, p.string()));
  if (fs::is_regular_file(st)) return What::kFile;
  if (!fs::is_directory(st))
    throw tlm::ConfigError(fmt::format("{} '{}': not a regular file or a directory", side, p.string()));
  return is_run_dir(p) ? What::kRun : What::kTree;
}

// The pairs of two run directories: report.json (or stats.json if a side has no report.json)
// and verify.json, each on one side only if the other lacks it.
void pair_runs(const fs::path& ref, const fs::path& now, const std::string& prefix, std::vector<FilePair>& out) {
  std::error_code ec;
  const auto has = [&ec](const fs::path& d, const char* f) { return fs::is_regular_file(d / f, ec); };
  bool paired = false;
  for (const char* f : kReportFiles)
    if (has(ref, f) && has(now, f)) {
      out.push_back({prefix + f, ref / f, now / f});
      paired = true;
      break;
    }
  if (!paired) {
    for (const char* f : kReportFiles)
      if (has(ref, f)) {
        out.push_back({prefix + f, ref / f, {}});
        break;
      }
    for (const char* f : kReportFiles)
      if (has(now, f)) {
        out.push_back({prefix + f, {}, now / f});
        break;
      }
  }
  if (has(ref, kVerifyFile) || has(now, kVerifyFile))
    out.push_back({prefix + kVerifyFile, has(ref, kVerifyFile) ? ref / kVerifyFile : fs::path(),
                   has(now, kVerifyFile) ? now / kVerifyFile : fs::path()});
}

// The file of a run directory to compare with a lone file: the same name, else the report.
fs::path file_of_run(const fs::path& run, const fs::path& file) {
  std::error_code ec;
  if (fs::is_regular_file(run / file.filename(), ec)) return run / file.filename();
  for (const char* f : kReportFiles)
    if (fs::is_regular_file(run / f, ec)) return run / f;
  return run / kVerifyFile;
}

// Run directories below root, by relative path ("." for root itself never: root is a tree).
std::set<std::string> runs_below(const fs::path& root) {
  std::set<std::string> out;
  std::error_code ec;
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    if (it.depth() > 16) {
      it.disable_recursion_pending();
      continue;
    }
    std::error_code e2;
    if (it->is_directory(e2) && !it->is_symlink(e2) && is_run_dir(it->path()))
      out.insert(fs::relative(it->path(), root, e2).generic_string());
  }
  return out;
}

// The JUnit testsuite of a pair: its run directory ("." at the top; a run on one side only,
// named "dir/", is its own).
std::string suite_of(const std::string& name) {
  if (!name.empty() && name.back() == '/') return name.substr(0, name.size() - 1);
  const auto slash = name.rfind('/');
  return slash == std::string::npos ? "." : name.substr(0, slash);
}

}  // namespace

// ---- flattening and globs ----------------------------------------------------------------

std::map<std::string, json> flatten(const json& doc) {
  std::map<std::string, json> out;
  flatten_into(doc, "", 0, out);
  return out;
}

bool glob_match(std::string_view glob, std::string_view path) {
  return segments_match(split_dots(glob), 0, split_dots(path), 0);
}

std::string glob_problem(std::string_view glob) {
  if (glob.empty()) return "empty";
  for (char c : glob)
    if (c == '{' || c == '}' || c == '\\')
      return fmt::format("'{}' is not supported (globs have *, ? and ** only; no alternatives or escapes)", c);
  for (auto seg : split_dots(glob)) {
    if (seg.empty()) return "an empty segment (a leading, trailing or doubled '.')";
    if (seg != "**" && seg.find("**") != std::string_view::npos)
      return fmt::format("'**' must be a whole segment (got '{}'); '*' matches within a segment", seg);
  }
  return "";
}

// ---- tolerances --------------------------------------------------------------------------

std::string Rule::describe() const {
  switch (kind) {
    case Kind::kExact: return "exact";
    case Kind::kIgnore: return "ignore";
    case Kind::kTolerance:
      if (abs > 0 && rel > 0) return fmt::format("abs={:g} rel={:g}", abs, rel);
      if (abs > 0) return fmt::format("abs={:g}", abs);
      return fmt::format("rel={:g}", rel);
  }
  return "?";
}

namespace {
void add_builtin_ignores(Tolerances& t) {
  // Host timing (report.json's host_*, a summary's host_ir_s or host_s.{...}) and stat
  // descriptions differ between runs of the same model or say nothing about results.
  for (const char* g : {"**.host_*", "**.host_*.**", "**.desc"}) {
    Rule r;
    r.match = g;
    r.kind = Rule::Kind::kIgnore;
    r.label = std::string("built-in ") + g;
    t.rules.push_back(r);
  }
}
}  // namespace

Tolerances Tolerances::builtin() {
  Tolerances t;
  t.fallback.kind = Rule::Kind::kExact;
  t.fallback.label = "default";
  add_builtin_ignores(t);
  return t;
}

Tolerances Tolerances::load(const fs::path& file) { return parse(load_json(file, "--tolerances"), file.string()); }

Tolerances Tolerances::parse(const json& doc, const std::string& file) {
  static const std::set<std::string> kTop{"about", "default", "rules", "builtin_ignores", "ref_keys_only"};
  const std::string valid = "about, builtin_ignores, default, ref_keys_only, rules";
  if (!doc.is_object()) bad(file, "", "must be a JSON object with keys " + valid);
  for (const auto& [k, v] : doc.items())
    if (!kTop.count(k)) bad(file, k, "unknown key; valid: " + valid);
  if (doc.contains("about") && !doc["about"].is_string()) bad(file, "about", "must be a string (free text)");
  Tolerances t;
  t.source = file;
  t.fallback.kind = Rule::Kind::kExact;
  if (doc.contains("default")) t.fallback = parse_rule(doc["default"], file, "default", true);
  t.fallback.label = "default";
  const auto flag = [&](const char* name, bool dflt) {
    if (!doc.contains(name)) return dflt;
    if (!doc[name].is_boolean()) bad(file, name, fmt::format("must be true or false (got {})", show(doc[name])));
    return doc[name].get<bool>();
  };
  t.ref_keys_only = flag("ref_keys_only", false);
  // The built-in ignores come first: what always differs between runs is never compared,
  // whatever a broad rule of the file ("stats.**") says; "builtin_ignores": false turns them off.
  if (flag("builtin_ignores", true)) add_builtin_ignores(t);
  if (doc.contains("rules")) {
    const json& rules = doc["rules"];
    if (!rules.is_array()) bad(file, "rules", "must be an array of rule objects ({\"match\": GLOB, \"rel\": 0.01})");
    for (std::size_t i = 0; i < rules.size(); ++i) {
      const std::string key = fmt::format("rules[{}]", i);
      Rule r = parse_rule(rules[i], file, key, false);
      r.label = key + " " + r.match;
      t.rules.push_back(std::move(r));
    }
  }
  return t;
}

int Tolerances::rule_index(const std::string& path) const {
  for (std::size_t i = 0; i < rules.size(); ++i)
    if (glob_match(rules[i].match, path)) return static_cast<int>(i);
  return -1;
}

const Rule& Tolerances::rule_for(const std::string& path) const {
  const int i = rule_index(path);
  return i < 0 ? fallback : rules[static_cast<std::size_t>(i)];
}

// ---- comparison --------------------------------------------------------------------------

std::size_t FileResult::failures() const {
  std::size_t n = one_sided() ? 1 : 0;
  for (const auto& c : changes)
    if (!c.within) ++n;
  return n;
}

void sort_changes(std::vector<Change>& changes) {
  std::sort(changes.begin(), changes.end(), [](const Change& a, const Change& b) {
    if (a.within != b.within) return !a.within;
    const bool na = a.rel_delta.has_value(), nb = b.rel_delta.has_value();
    if (na != nb) return !na;  // sizeless changes first
    if (na) {
      const double ra = std::abs(*a.rel_delta), rb = std::abs(*b.rel_delta);
      if (ra != rb) return ra > rb;
      const double da = std::abs(*a.delta), db = std::abs(*b.delta);
      if (da != db) return da > db;
    }
    return a.path < b.path;
  });
}

FileResult compare_json(const json& ref, const json& now, const Tolerances& tol, std::string name,
                        std::vector<std::size_t>* match_counts) {
  FileResult r;
  r.name = std::move(name);
  const auto a = flatten(ref);
  const auto b = flatten(now);
  if (match_counts && match_counts->size() < tol.rules.size()) match_counts->resize(tol.rules.size(), 0);
  const auto rule_of = [&](const std::string& path) -> const Rule& {
    const int i = tol.rule_index(path);
    if (i < 0) return tol.fallback;
    if (match_counts) ++(*match_counts)[static_cast<std::size_t>(i)];
    return tol.rules[static_cast<std::size_t>(i)];
  };
  for (const auto& [path, rv] : a) {
    const Rule& rule = rule_of(path);
    if (rule.kind == Rule::Kind::kIgnore) {
      ++r.ignored[rule.label];
      continue;
    }
    const auto it = b.find(path);
    if (it == b.end()) {
      r.changes.push_back({path, Change::Kind::kMissing, rv, nullptr, std::nullopt, std::nullopt, rule.label, false});
      continue;
    }
    ++r.compared;
    const json& nv = it->second;
    if (rv.is_number() && nv.is_number()) {
      if (rv == nv) continue;  // exact, integers against floats numerically
      Change c{path, Change::Kind::kValue, rv, nv, difference(rv, nv), std::nullopt, rule.label, false};
      const double x = to_double(rv), y = to_double(nv);
      c.rel_delta = x != 0 ? *c.delta / std::abs(x) : (*c.delta > 0 ? 1 : -1) * std::numeric_limits<double>::infinity();
      if (rule.kind == Rule::Kind::kTolerance) {
        const double d = std::abs(*c.delta);
        c.within = d <= rule.abs || d <= rule.rel * std::max(std::abs(x), std::abs(y));
      }
      r.changes.push_back(std::move(c));
    } else if (rv.type() != nv.type()) {
      r.changes.push_back({path, Change::Kind::kType, rv, nv, std::nullopt, std::nullopt, rule.label, false});
    } else if (rv != nv) {
      r.changes.push_back({path, Change::Kind::kValue, rv, nv, std::nullopt, std::nullopt, rule.label, false});
    }
  }
  if (!tol.ref_keys_only) {
    for (const auto& [path, nv] : b) {
      if (a.count(path)) continue;
      const Rule& rule = rule_of(path);
      if (rule.kind == Rule::Kind::kIgnore) {
        ++r.ignored[rule.label];
        continue;
      }
      r.changes.push_back({path, Change::Kind::kAdded, nullptr, nv, std::nullopt, std::nullopt, rule.label, false});
    }
  }
  sort_changes(r.changes);
  return r;
}

std::vector<FilePair> pair_up(const fs::path& ref, const fs::path& now) {
  const What wr = classify(ref, "REF"), wn = classify(now, "NEW");
  std::vector<FilePair> out;
  if (wr == What::kFile && wn == What::kFile) {
    out.push_back({ref.filename().string(), ref, now});
  } else if (wr == What::kFile && wn == What::kRun) {
    const fs::path n = file_of_run(now, ref);
    out.push_back({n.filename().string(), ref, n});
  } else if (wr == What::kRun && wn == What::kFile) {
    const fs::path r = file_of_run(ref, now);
    out.push_back({r.filename().string(), r, now});
  } else if (wr == What::kRun && wn == What::kRun) {
    pair_runs(ref, now, "", out);
  } else if (wr == What::kTree && wn == What::kTree) {
    const auto a = runs_below(ref), b = runs_below(now);
    if (a.empty() && b.empty())
      throw tlm::ConfigError(fmt::format("REF '{}' and NEW '{}' hold no run (no report.json, stats.json or "
                                         "verify.json in them or in any directory below)",
                                         ref.string(), now.string()));
    std::set<std::string> all(a.begin(), a.end());
    all.insert(b.begin(), b.end());
    for (const auto& run : all) {
      if (a.count(run) && b.count(run)) pair_runs(ref / run, now / run, run + "/", out);
      else if (a.count(run)) out.push_back({run + "/", ref / run, {}});
      else out.push_back({run + "/", {}, now / run});
    }
  } else {
    const auto word = [](What w) {
      return w == What::kFile ? "a file" : w == What::kRun ? "a run directory" : "a directory of runs";
    };
    throw tlm::ConfigError(fmt::format("cannot pair REF '{}' ({}) with NEW '{}' ({}): compare a file or run "
                                       "directory with a file or run directory, or two directories of runs",
                                       ref.string(), word(wr), now.string(), word(wn)));
  }
  return out;
}

std::string format_result(const FileResult& r, bool all, int max_lines) {
  std::string s;
  if (r.one_sided()) {
    return fmt::format("  {}: only in {} ({})\n", r.name, r.side == FileResult::Side::kNewOnly ? "NEW" : "REF",
                       (r.ref_path.empty() ? r.new_path : r.ref_path).string());
  }
  const std::size_t fails = r.failures();
  const std::size_t within = r.changes.size() - fails;
  std::size_t ignored = 0;
  for (const auto& [k, n] : r.ignored) ignored += n;
  s += fmt::format("  {}: {} of {} values beyond tolerance, {} within, {} ignored\n", r.name, fails, r.compared, within,
                   ignored);
  std::vector<const Change*> rows;
  for (const auto& c : r.changes)
    if (all || !c.within) rows.push_back(&c);
  if (rows.empty()) return s;
  std::vector<std::array<std::string, 7>> cells;
  cells.push_back({"change", "path", "ref", "new", "delta", "rel", "rule"});
  const std::size_t shown = max_lines > 0 ? std::min<std::size_t>(rows.size(), static_cast<std::size_t>(max_lines)) : rows.size();
  for (std::size_t i = 0; i < shown; ++i) {
    const Change& c = *rows[i];
    cells.push_back({kind_word(c), c.path.empty() ? "(root)" : c.path,
                     c.kind == Change::Kind::kAdded ? "-" : show(c.ref), c.kind == Change::Kind::kMissing ? "-" : show(c.now),
                     show_delta(c), show_rel(c), c.rule});
  }
  std::array<std::size_t, 7> w{};
  for (const auto& row : cells)
    for (std::size_t k = 0; k < row.size(); ++k) w[k] = std::max(w[k], row[k].size());
  for (const auto& row : cells) {
    std::string line = "    ";
    for (std::size_t k = 0; k < row.size(); ++k)
      line += k + 1 < row.size() ? fmt::format("{:<{}}  ", row[k], w[k]) : row[k];
    s += line + "\n";
  }
  if (shown < rows.size())
    s += fmt::format("    ... and {} more (--max-lines 0 lists all)\n", rows.size() - shown);
  return s;
}

// ---- the command -------------------------------------------------------------------------

int run(const Options& opt, std::ostream& out, std::ostream& err) {
  Tolerances tol;
  std::vector<FilePair> pairs;
  try {
    tol = opt.tolerances.empty() ? Tolerances::builtin() : Tolerances::load(opt.tolerances);
    if (opt.ref_keys_only) tol.ref_keys_only = true;
    if (opt.max_lines < 0) throw tlm::ConfigError(fmt::format("--max-lines: must be >= 0 (got {})", opt.max_lines));
    if (!opt.junit.empty()) junit::check_output(opt.junit, "--junit");
    pairs = pair_up(opt.ref, opt.now);
  } catch (const std::exception& e) {
    err << "rtlm compare: " << tlm::clip_long_runs(e.what()) << "\n";
    return 2;
  }

  std::vector<FileResult> results;
  std::vector<std::size_t> matches(tol.rules.size(), 0);
  std::vector<double> seconds;
  for (const auto& p : pairs) {
    const auto c0 = std::chrono::steady_clock::now();
    FileResult r;
    if (p.ref.empty() || p.now.empty()) {
      r.name = p.name;
      r.ref_path = p.ref;
      r.new_path = p.now;
      r.side = p.ref.empty() ? FileResult::Side::kNewOnly : FileResult::Side::kRefOnly;
    } else {
      try {
        r = compare_json(load_json(p.ref, "REF"), load_json(p.now, "NEW"), tol, p.name, &matches);
        r.ref_path = p.ref;
        r.new_path = p.now;
      } catch (const std::exception& e) {
        err << "rtlm compare: " << tlm::clip_long_runs(e.what()) << "\n";
        return 2;
      }
    }
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count());
    results.push_back(std::move(r));
  }

  out << fmt::format("rtlm compare {} {} (tolerances: {}{})\n", opt.ref, opt.now, tol.source,
                     tol.ref_keys_only ? ", only REF's keys" : "");
  std::size_t fails = 0, failed_pairs = 0, compared = 0, within = 0;
  std::map<std::string, std::size_t> ignored;
  for (const auto& r : results) {
    out << format_result(r, opt.all, opt.max_lines);
    fails += r.failures();
    failed_pairs += r.failures() > 0 ? 1 : 0;
    compared += r.compared;
    within += static_cast<std::size_t>(std::count_if(r.changes.begin(), r.changes.end(), [](const Change& c) { return c.within; }));
    for (const auto& [k, n] : r.ignored) ignored[k] += n;
  }
  std::string ign;
  std::size_t ignored_total = 0;
  for (const auto& [k, n] : ignored) {
    ign += fmt::format("{}{} {}", ign.empty() ? "" : ", ", k, n);
    ignored_total += n;
  }
  for (std::size_t i = 0; i < tol.rules.size(); ++i)
    if (matches[i] == 0 && tol.rules[i].label.rfind("built-in", 0) != 0)
      out << fmt::format("  note: {} ({}) matched no value\n", tol.rules[i].label, tol.rules[i].describe());
  out << fmt::format("rtlm compare: {}: {} difference{} beyond tolerance in {} of {} pair{}; {} values compared, {} "
                     "within tolerance, {} ignored{}\n",
                     fails ? "FAIL" : "OK", fails, fails == 1 ? "" : "s", failed_pairs, results.size(),
                     results.size() == 1 ? "" : "s", compared, within, ignored_total,
                     ign.empty() ? "" : " (" + ign + ")");

  if (!opt.junit.empty()) {
    std::map<std::string, junit::TestSuite> suites;  // by run directory
    for (std::size_t i = 0; i < results.size(); ++i) {
      const FileResult& r = results[i];
      const std::string suite = suite_of(r.name);
      auto& s = suites[suite];
      s.name = "rtlm compare " + (suite == "." ? opt.ref : suite);
      s.time_s += seconds[i];
      junit::TestCase c;
      c.name = r.name;
      c.classname = "compare." + (suite == "." ? std::string("run") : suite);
      c.time_s = seconds[i];
      c.properties = {{"ref", r.ref_path.string()}, {"new", r.new_path.string()},
                      {"compared", std::to_string(r.compared)}, {"tolerances", tol.source}};
      if (r.failures() > 0) {
        std::string first;
        if (r.one_sided()) first = fmt::format("only in {}", r.side == FileResult::Side::kNewOnly ? "NEW" : "REF");
        else {
          const Change& ch = r.changes.front();
          first = fmt::format("{} values beyond tolerance; largest: {} {} -> {}", r.failures(), ch.path,
                              ch.kind == Change::Kind::kAdded ? "-" : show(ch.ref),
                              ch.kind == Change::Kind::kMissing ? "-" : show(ch.now));
        }
        c.failure = junit::Problem{first, "difference", format_result(r, false, 200)};
      }
      s.cases.push_back(std::move(c));
    }
    std::vector<junit::TestSuite> list;
    for (auto& [k, s] : suites) list.push_back(std::move(s));
    try {
      junit::write(opt.junit, list, "rtlm compare");
    } catch (const std::exception& e) {
      err << "rtlm compare: --junit: " << e.what() << "\n";
      return 1;
    }
  }
  return fails ? 1 : 0;
}

}  // namespace rtlm::compare
