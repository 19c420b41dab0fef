// Unit tests of the trace layer (tlm/trace): the time/name filter, the buffered sink, the
// VCD writer (read back with a small VCD parser below) and the Chrome/Perfetto JSON
// writer (read back with nlohmann::json).
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tlm/time.hpp"
#include "tlm/trace/filter.hpp"
#include "tlm/trace/perfetto.hpp"
#include "tlm/trace/vcd.hpp"

namespace {

using namespace tlm;
using namespace tlm::literals;
using tlm::trace::PerfettoWriter;
using tlm::trace::RawJson;
using tlm::trace::TraceFilter;
using tlm::trace::VcdHandle;
using tlm::trace::VcdWriter;
using json = nlohmann::json;

// ------------------------------------------------------------------ helpers

// A fresh output path per test (ctest runs tests in parallel processes).
std::string out_path(const std::string& suffix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::path(RTLM_BINARY_DIR) / "test_output" / "trace";
  std::filesystem::create_directories(dir);
  auto p = dir / (std::string(info->test_suite_name()) + "." + info->name() + suffix);
  std::filesystem::remove(p);
  return p.string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

constexpr std::uint64_t ns(std::uint64_t v) { return v * 1'000'000ULL; }

// A small VCD reader: enough of IEEE 1364 §18 to check what VcdWriter produces. It
// throws std::runtime_error on anything malformed, so "parses" means "is valid".
struct VcdVar {
  std::string type;
  unsigned width = 0;
  std::string id;
  std::string range;
};

struct VcdFile {
  std::string timescale;
  std::map<std::string, VcdVar> vars;             // full hierarchical name -> var
  std::map<std::string, std::string> name_of_id;  // id -> full name
  // Full name -> (time, value) in file order; values without the b/r prefix.
  std::map<std::string, std::vector<std::pair<std::uint64_t, std::string>>> changes;
  std::vector<std::uint64_t> times;  // every #stamp
  std::optional<std::uint64_t> dumpvars_time;
  std::map<std::string, std::string> dumpvars;  // values inside $dumpvars

  std::optional<std::string> value_at(const std::string& name, std::uint64_t t) const {
    std::optional<std::string> v;
    auto it = changes.find(name);
    if (it == changes.end()) return v;
    for (const auto& [when, val] : it->second)
      if (when <= t) v = val;
    return v;
  }
  std::size_t count(const std::string& name) const {
    auto it = changes.find(name);
    return it == changes.end() ? 0 : it->second.size();
  }
};

VcdFile parse_vcd(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> tok;
  for (std::string w; in >> w;) tok.push_back(w);
  auto fail = [](const std::string& why) { throw std::runtime_error("bad VCD: " + why); };
  VcdFile f;
  std::size_t i = 0;
  auto next = [&]() -> const std::string& {
    if (i >= tok.size()) fail("unexpected end of file");
    return tok[i++];
  };
  auto until_end = [&]() {
    std::string body;
    for (std::string w = next(); w != "$end"; w = next()) body += (body.empty() ? "" : " ") + w;
    return body;
  };
  std::vector<std::string> scope;
  bool defs_done = false;
  while (!defs_done) {
    const std::string w = next();
    if (w == "$date" || w == "$version" || w == "$comment") {
      until_end();
    } else if (w == "$timescale") {
      f.timescale = until_end();
    } else if (w == "$scope") {
      next();  // module
      scope.push_back(next());
      if (next() != "$end") fail("$scope without $end");
    } else if (w == "$upscope") {
      if (scope.empty()) fail("$upscope at top level");
      scope.pop_back();
      if (next() != "$end") fail("$upscope without $end");
    } else if (w == "$var") {
      VcdVar v;
      v.type = next();
      v.width = static_cast<unsigned>(std::stoul(next()));
      v.id = next();
      std::string ref = next();
      std::string extra = until_end();
      v.range = extra;
      std::string full;
      for (const auto& s : scope) full += s + ".";
      full += ref;
      if (f.vars.contains(full)) fail("duplicate var " + full);
      if (f.name_of_id.contains(v.id)) fail("duplicate id " + v.id);
      f.name_of_id[v.id] = full;
      f.vars[full] = v;
    } else if (w == "$enddefinitions") {
      if (next() != "$end") fail("$enddefinitions without $end");
      if (!scope.empty()) fail("unclosed $scope");
      defs_done = true;
    } else {
      fail("unexpected token in header: " + w);
    }
  }
  bool have_time = false, in_dump = false;
  std::uint64_t now = 0;
  auto record = [&](const std::string& id, const std::string& value) {
    if (!have_time) fail("value change before any time stamp");
    auto it = f.name_of_id.find(id);
    if (it == f.name_of_id.end()) fail("unknown id '" + id + "'");
    f.changes[it->second].emplace_back(now, value);
    if (in_dump) f.dumpvars[it->second] = value;
  };
  while (i < tok.size()) {
    const std::string w = next();
    if (w[0] == '#') {
      const std::uint64_t t = std::stoull(w.substr(1));
      if (have_time && t < now) fail("time goes backwards at " + w);
      now = t;
      have_time = true;
      f.times.push_back(t);
    } else if (w == "$dumpvars") {
      if (!have_time) fail("$dumpvars before a time stamp");
      in_dump = true;
      f.dumpvars_time = now;
    } else if (w == "$end") {
      if (!in_dump) fail("stray $end");
      in_dump = false;
    } else if (w[0] == '0' || w[0] == '1' || w[0] == 'x' || w[0] == 'z') {
      record(w.substr(1), w.substr(0, 1));
    } else if (w[0] == 'b' || w[0] == 'r') {
      const std::string value = w.substr(1);
      record(next(), value);
    } else {
      fail("unexpected token in body: " + w);
    }
  }
  if (in_dump) fail("unterminated $dumpvars");
  return f;
}

VcdFile read_vcd(const std::string& path) { return parse_vcd(slurp(path)); }

json read_json(const std::string& path) { return json::parse(slurp(path)); }

// Events of one phase ("X", "M", ...) in file order.
std::vector<json> events(const json& doc, const std::string& ph) {
  std::vector<json> out;
  for (const auto& e : doc.at("traceEvents"))
    if (e.at("ph") == ph) out.push_back(e);
  return out;
}

// ------------------------------------------------------------------ TraceFilter

TEST(TraceFilter, DefaultsRecordEverything) {
  TraceFilter f;
  EXPECT_TRUE(f.in_window(Time::zero()));
  EXPECT_TRUE(f.in_window(Time::s(1000)));
  EXPECT_TRUE(f.in_window(Time::max()));
  EXPECT_TRUE(f.match("cell.eib.ring0.occupancy"));
  EXPECT_TRUE(f.match(""));
}

TEST(TraceFilter, ParsesWindows) {
  auto f = TraceFilter::parse("10 ns:30 ns");
  EXPECT_EQ(f.begin(), 10_ns);
  EXPECT_EQ(f.end(), 30_ns);
  EXPECT_FALSE(f.in_window(Time::fs(ns(10) - 1)));
  EXPECT_TRUE(f.in_window(10_ns));  // inclusive start
  EXPECT_TRUE(f.in_window(Time::fs(ns(30) - 1)));
  EXPECT_FALSE(f.in_window(30_ns));  // exclusive end

  f = TraceFilter::parse("5 us:");
  EXPECT_EQ(f.begin(), 5_us);
  EXPECT_TRUE(f.unbounded_end());
  EXPECT_TRUE(f.in_window(Time::s(100)));

  f = TraceFilter::parse(":1 ms");
  EXPECT_EQ(f.begin(), Time::zero());
  EXPECT_EQ(f.end(), 1_ms);

  f = TraceFilter::parse(" 2.5us : 3 us ");
  EXPECT_EQ(f.begin(), Time::ns(2500));
  EXPECT_EQ(f.end(), 3_us);

  for (const char* all : {"", ":", "  "}) {
    f = TraceFilter::parse(all);
    EXPECT_EQ(f.begin(), Time::zero()) << all;
    EXPECT_TRUE(f.unbounded_end()) << all;
  }
}

TEST(TraceFilter, WindowErrorsNameTheText) {
  for (const char* bad : {"5 us", "abc:1 ms", "1 ms:5 us", "1 ms:1 ms", "1 furlong:",
                          "1 ns:2 ns:3 ns", ":0.5 fs"}) {
    try {
      TraceFilter::parse(bad);
      ADD_FAILURE() << "no exception for '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(TraceFilter(10_ns, 5_ns), std::invalid_argument);
}

TEST(TraceFilter, Overlap) {
  auto f = TraceFilter::parse("10 ns:20 ns");
  EXPECT_FALSE(f.overlaps(0_ns, 10_ns));  // ends where the window starts
  EXPECT_TRUE(f.overlaps(5_ns, 11_ns));
  EXPECT_TRUE(f.overlaps(12_ns, 13_ns));
  EXPECT_TRUE(f.overlaps(19_ns, 40_ns));
  EXPECT_FALSE(f.overlaps(20_ns, 40_ns));
  EXPECT_TRUE(f.overlaps(0_ns, 100_ns));
  EXPECT_TRUE(f.overlaps(10_ns, 10_ns));  // zero length = instant
  EXPECT_FALSE(f.overlaps(20_ns, 20_ns));
}

TEST(TraceFilter, GlobPatterns) {
  using tlm::trace::glob_match;
  EXPECT_TRUE(glob_match("cell.*", "cell.eib.ring0.occupancy"));  // '*' crosses dots
  EXPECT_TRUE(glob_match("*.occupancy", "cell.eib.ring0.occupancy"));
  EXPECT_TRUE(glob_match("cell.eib.ring?.*", "cell.eib.ring3.busy"));
  EXPECT_FALSE(glob_match("cell.eib.ring?.*", "cell.eib.ring12.busy"));  // '?' is one char
  EXPECT_TRUE(glob_match("*ring*busy", "cell.eib.ring12.busy"));
  EXPECT_TRUE(glob_match("a*b*c", "aXbYbZc"));
  EXPECT_FALSE(glob_match("a*b*c", "aXbYbZ"));
  EXPECT_TRUE(glob_match("*", ""));
  EXPECT_FALSE(glob_match("cell", "cell.eib"));  // whole-name match
  EXPECT_FALSE(glob_match("Cell.*", "cell.eib"));  // case-sensitive

  TraceFilter f;
  f.set_patterns(" cell.eib.* , *.temp,,");
  ASSERT_EQ(f.patterns().size(), 2u);
  EXPECT_TRUE(f.match("cell.eib.ring0.busy"));
  EXPECT_TRUE(f.match("mpbr.gpu.temp"));
  EXPECT_FALSE(f.match("cell.spe0.busy"));
  f.set_patterns("");
  EXPECT_TRUE(f.match("anything.at.all"));

  using tlm::trace::glob_match_prefix;
  EXPECT_TRUE(glob_match_prefix("cell.eib.*", "cell."));
  EXPECT_TRUE(glob_match_prefix("cell.eib.*", "cell.eib.ring0."));
  EXPECT_FALSE(glob_match_prefix("cell.eib.*", "cell.spe0."));
  EXPECT_TRUE(glob_match_prefix("*.temp", "cell.spe0."));
  EXPECT_TRUE(glob_match_prefix("cell.spe?.dma", "cell.spe7."));
  EXPECT_FALSE(glob_match_prefix("cell.spe?.dma", "cell.spe10."));
}

// ------------------------------------------------------------------ FileSink

TEST(FileSink, BuffersAndWritesEverything) {
  const std::string path = out_path(".txt");
  std::string expect;
  {
    tlm::trace::FileSink sink(path);
    for (int i = 0; i < 30000; ++i) {  // ~200 KiB through a 64 KiB buffer
      sink.write("v");
      sink.write_uint(static_cast<std::uint64_t>(i));
      sink.put(' ');
      sink.write_int(-i);
      sink.put('\n');
      // Appends, not "v" + std::string(...): GCC 12 -O3 gives a false -Wrestrict there.
      expect.append("v").append(std::to_string(i)).append(" ").append(std::to_string(-i));
      expect.append("\n");
    }
    const std::string big(tlm::trace::FileSink::kBufferSize + 17, 'z');  // bigger than buffer
    sink.write(big);
    expect += big;
    sink.write_double(0.1);
    sink.write_double(-2.5e-300);
    expect += "0.1-2.5e-300";
    sink.flush();
    // flush() reached the file, which keeps its partial name until it is whole.
    EXPECT_EQ(slurp(path + ".tmp"), expect);
    EXPECT_FALSE(std::filesystem::exists(path));
  }
  EXPECT_EQ(slurp(path), expect);  // closed by the destructor: renamed
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_THROW(tlm::trace::FileSink("/nonexistent-dir/x/y.vcd"), std::runtime_error);
}

// A sink closed explicitly is published at once; a second close() changes nothing; an
// existing file of that name is replaced whole.
TEST(FileSink, PublishesOnClose) {
  const std::string path = out_path(".txt");
  {
    std::ofstream(path) << "an earlier run's longer file\n";
  }
  tlm::trace::FileSink sink(path);
  sink.write("new\n");
  EXPECT_EQ(slurp(path), "an earlier run's longer file\n");  // untouched until whole
  sink.close();
  EXPECT_EQ(slurp(path), "new\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_NO_THROW(sink.close());
  EXPECT_EQ(slurp(path), "new\n");
}

// ------------------------------------------------------------------ VCD

// The signals and changes shared by several VCD tests.
void write_basic_vcd(const std::string& path) {
  VcdWriter vcd(path);
  auto busy = vcd.declare_bit("cell.eib.ring0.busy");
  auto occ = vcd.declare_vector("cell.eib.ring0.occupancy", 4);
  auto cnt = vcd.declare_int("cell.spe0.count", 32);
  auto big = vcd.declare_int("cell.spe0.big", 64);
  auto temp = vcd.declare_real("cell.temp");
  vcd.declare_bit("clk");  // top level, no scope, never set
  auto busy1 = vcd.declare_bit("cell.eib.ring1.busy");
  vcd.change(busy, 0_ns, 1);
  vcd.change(occ, 0_ns, 5u);
  vcd.change(busy, 10_ns, true);  // same value: compressed away
  vcd.change(occ, 10_ns, 5);      // same value: compressed away
  vcd.change(cnt, 10_ns, -1);
  vcd.change(busy, 20_ns, 0);
  vcd.change(occ, 20_ns, 10);
  vcd.change(occ, 20_ns, 0x1C);  // last change in a step wins; truncated to 4 bits
  vcd.change(busy, 30_ns, 1);    // a glitch inside one step that ends on the
  vcd.change(busy, 30_ns, 0);    // written value writes nothing, not even "#30..."
  vcd.change(temp, 40_ns, 2.5);
  vcd.change(big, 40_ns, std::uint64_t{1} << 40);
  vcd.change(busy1, 40_ns, 7);  // non-zero -> 1
  vcd.change_x(busy1, 45_ns);
  vcd.close(50_ns);
}

TEST(Vcd, HeaderScopesAndValues) {
  const std::string path = out_path(".vcd");
  write_basic_vcd(path);
  const std::string text = slurp(path);
  EXPECT_NE(text.find("$timescale 1 fs $end"), std::string::npos);
  EXPECT_NE(text.find("$scope module cell $end"), std::string::npos);
  EXPECT_NE(text.find("$var wire 4 "), std::string::npos);
  EXPECT_NE(text.find("occupancy [3:0] $end"), std::string::npos);

  VcdFile f;
  ASSERT_NO_THROW(f = parse_vcd(text));
  EXPECT_EQ(f.timescale, "1 fs");
  ASSERT_EQ(f.vars.size(), 7u);
  EXPECT_EQ(f.vars.at("cell.eib.ring0.busy").type, "wire");
  EXPECT_EQ(f.vars.at("cell.eib.ring0.busy").width, 1u);
  EXPECT_EQ(f.vars.at("cell.eib.ring0.occupancy").width, 4u);
  EXPECT_EQ(f.vars.at("cell.eib.ring0.occupancy").range, "[3:0]");
  EXPECT_EQ(f.vars.at("cell.spe0.count").type, "integer");
  EXPECT_EQ(f.vars.at("cell.spe0.count").width, 32u);
  EXPECT_EQ(f.vars.at("cell.spe0.big").width, 64u);
  EXPECT_EQ(f.vars.at("cell.temp").type, "real");
  EXPECT_EQ(f.vars.at("cell.temp").width, 64u);
  EXPECT_EQ(f.vars.at("clk").width, 1u);
  for (const auto& [name, v] : f.vars)
    for (char c : v.id) EXPECT_TRUE(c >= '!' && c <= '~') << name;

  // $dumpvars at 0 holds the values of time 0 and x for never-set signals.
  ASSERT_TRUE(f.dumpvars_time.has_value());
  EXPECT_EQ(*f.dumpvars_time, 0u);
  EXPECT_EQ(f.dumpvars.size(), 7u);
  EXPECT_EQ(f.dumpvars.at("cell.eib.ring0.busy"), "1");
  EXPECT_EQ(f.dumpvars.at("cell.eib.ring0.occupancy"), "101");
  EXPECT_EQ(f.dumpvars.at("cell.spe0.count"), "x");
  EXPECT_EQ(f.dumpvars.at("clk"), "x");
  EXPECT_EQ(f.dumpvars.at("cell.temp"), "0");

  EXPECT_EQ(f.value_at("cell.eib.ring0.busy", ns(15)), "1");
  EXPECT_EQ(f.value_at("cell.eib.ring0.busy", ns(20)), "0");
  EXPECT_EQ(f.value_at("cell.eib.ring0.busy", ns(35)), "0");
  EXPECT_EQ(f.value_at("cell.eib.ring0.occupancy", ns(20)), "1100");
  EXPECT_EQ(f.value_at("cell.spe0.count", ns(10)), std::string(32, '1'));
  EXPECT_EQ(f.value_at("cell.spe0.big", ns(40)), "1" + std::string(40, '0'));
  EXPECT_EQ(f.value_at("cell.temp", ns(40)), "2.5");
  EXPECT_EQ(f.value_at("cell.eib.ring1.busy", ns(40)), "1");
  EXPECT_EQ(f.value_at("cell.eib.ring1.busy", ns(45)), "x");

  // Compression: repeated values and the 30 ns glitch wrote nothing.
  EXPECT_EQ(f.count("cell.eib.ring0.busy"), 2u);        // dump, 20 ns
  EXPECT_EQ(f.count("cell.eib.ring0.occupancy"), 2u);   // dump, 20 ns
  EXPECT_EQ(f.times, (std::vector<std::uint64_t>{0, ns(10), ns(20), ns(40), ns(45), ns(50)}));
}

TEST(Vcd, DeterministicOutput) {
  const std::string a = out_path(".a.vcd"), b = out_path(".b.vcd");
  write_basic_vcd(a);
  write_basic_vcd(b);
  const std::string ta = slurp(a);
  EXPECT_FALSE(ta.empty());
  EXPECT_EQ(ta, slurp(b));
}

TEST(Vcd, WindowDropsOutsideAndDumpsAtStart) {
  const std::string path = out_path(".vcd");
  {
    VcdWriter vcd(path, TraceFilter::parse("10 ns:30 ns"));
    auto busy = vcd.declare_bit("m.busy");
    auto occ = vcd.declare_vector("m.occ", 8);
    auto never = vcd.declare_bit("m.never");
    vcd.change(busy, 0_ns, 1);
    vcd.change(busy, 5_ns, 0);  // before the window: remembered only
    vcd.change(occ, 5_ns, 3);
    vcd.change(busy, 15_ns, 1);
    vcd.change(occ, 15_ns, 3);  // equals the value dumped at t0
    vcd.change(busy, 25_ns, 0);
    vcd.change(busy, 30_ns, 1);  // at the window end: dropped
    vcd.change(occ, 40_ns, 9);   // after: dropped
    (void)never;
  }
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  ASSERT_TRUE(f.dumpvars_time.has_value());
  EXPECT_EQ(*f.dumpvars_time, ns(10));
  EXPECT_EQ(f.dumpvars.at("m.busy"), "0");
  EXPECT_EQ(f.dumpvars.at("m.occ"), "11");
  EXPECT_EQ(f.dumpvars.at("m.never"), "x");
  EXPECT_EQ(f.value_at("m.busy", ns(15)), "1");
  EXPECT_EQ(f.value_at("m.busy", ns(29)), "0");
  EXPECT_EQ(f.value_at("m.busy", ns(100)), "0");
  EXPECT_EQ(f.count("m.occ"), 1u);
  // Nothing before t0; the final stamp is clipped to the window end.
  EXPECT_EQ(f.times, (std::vector<std::uint64_t>{ns(10), ns(15), ns(25), ns(30)}));
}

TEST(Vcd, ChangesAtWindowStartFoldIntoDumpvars) {
  const std::string path = out_path(".vcd");
  {
    VcdWriter vcd(path, TraceFilter::parse("10 ns:"));
    auto a = vcd.declare_bit("a");
    auto b = vcd.declare_vector("b", 3);
    vcd.change(a, 5_ns, 1);
    vcd.change(a, 10_ns, 0);
    vcd.change(b, 10_ns, 6);
    vcd.change(b, 12_ns, 7);
  }
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  EXPECT_EQ(*f.dumpvars_time, ns(10));
  EXPECT_EQ(f.dumpvars.at("a"), "0");
  EXPECT_EQ(f.dumpvars.at("b"), "110");
  EXPECT_EQ(f.count("a"), 1u);
  EXPECT_EQ(f.times, (std::vector<std::uint64_t>{ns(10), ns(12)}));
}

TEST(Vcd, WindowNeverReachedStillValid) {
  const std::string path = out_path(".vcd");
  {
    VcdWriter vcd(path, TraceFilter::parse("1 ms:"));
    auto a = vcd.declare_bit("top.a");
    vcd.change(a, 5_ns, 1);
  }
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  EXPECT_EQ(f.vars.size(), 1u);
  EXPECT_TRUE(f.times.empty());
  EXPECT_EQ(f.count("top.a"), 0u);
}

TEST(Vcd, GlobFilterRemovesSignals) {
  const std::string path = out_path(".vcd");
  {
    TraceFilter filter;
    filter.set_patterns("cell.eib.*,cell.spe?.count");
    VcdWriter vcd(path, filter);
    auto eib = vcd.declare_bit("cell.eib.ring0.busy");
    auto c0 = vcd.declare_int("cell.spe0.count");
    auto c10 = vcd.declare_int("cell.spe10.count");  // '?' is one character
    auto mfc = vcd.declare_bit("cell.spe0.mfc.busy");
    auto t = vcd.declare_real("cell.temp");
    EXPECT_TRUE(eib.enabled());
    EXPECT_TRUE(c0.enabled());
    EXPECT_FALSE(c10.enabled());
    EXPECT_FALSE(mfc.enabled());
    EXPECT_FALSE(t.enabled());
    EXPECT_EQ(vcd.declared_count(), 5u);
    EXPECT_EQ(vcd.enabled_count(), 2u);
    vcd.change(eib, 1_ns, 1);
    vcd.change(c10, 1_ns, 5);  // disabled: ignored
    vcd.change(mfc, 2_ns, 1);
    vcd.change(t, 2_ns, 1.5);
    vcd.change(c0, 3_ns, 42);
  }
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  std::vector<std::string> names;
  for (const auto& [n, v] : f.vars) names.push_back(n);
  EXPECT_EQ(names, (std::vector<std::string>{"cell.eib.ring0.busy", "cell.spe0.count"}));
  EXPECT_EQ(f.value_at("cell.spe0.count", ns(3)), "101010");
  EXPECT_EQ(f.times, (std::vector<std::uint64_t>{0, ns(1), ns(3)}));
}

TEST(Vcd, CoarserTimescaleDividesTicks) {
  const std::string path = out_path(".vcd");
  {
    VcdWriter vcd(path, {}, Time::ps(1));
    auto a = vcd.declare_bit("a");
    vcd.change(a, Time::fs(1500), 1);
    vcd.change(a, Time::fs(1900), 0);  // same 1 ps tick: merged, the last value wins
    vcd.change(a, Time::ns(2), 1);
  }
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  EXPECT_EQ(f.timescale, "1 ps");
  EXPECT_EQ(f.value_at("a", 1), "0");
  EXPECT_EQ(f.value_at("a", 2000), "1");
  EXPECT_EQ(f.times, (std::vector<std::uint64_t>{0, 1, 2000}));
  EXPECT_THROW(VcdWriter(out_path(".bad.vcd"), {}, Time::fs(20)), std::invalid_argument);
}

TEST(Vcd, TimeGoingBackwardsThrows) {
  const std::string path = out_path(".vcd");
  VcdWriter vcd(path, TraceFilter::parse("", "only.this"));
  auto a = vcd.declare_bit("a.b");
  auto off = vcd.declare_bit("other");
  ASSERT_FALSE(a.enabled());
  vcd.change(a, 10_ns, 1);
  EXPECT_THROW(vcd.change(a, 5_ns, 0), std::logic_error);
  EXPECT_THROW(vcd.change(off, 9_ns, 0), std::logic_error);  // checked for disabled too
  vcd.change(a, 10_ns, 0);  // equal time is fine
}

TEST(Vcd, DeclarationRules) {
  const std::string path = out_path(".vcd");
  VcdWriter vcd(path);
  auto a = vcd.declare_bit("top.a");
  EXPECT_THROW(vcd.declare_bit("top.a"), std::invalid_argument);     // twice
  EXPECT_THROW(vcd.declare_bit("top.a.b"), std::invalid_argument);   // below a signal
  EXPECT_THROW(vcd.declare_bit("top"), std::invalid_argument);       // a scope
  EXPECT_THROW(vcd.declare_bit("top..x"), std::invalid_argument);
  EXPECT_THROW(vcd.declare_bit("top.has space"), std::invalid_argument);
  EXPECT_THROW(vcd.declare_vector("v", 0), std::invalid_argument);
  EXPECT_THROW(vcd.declare_vector("v", 65), std::invalid_argument);
  EXPECT_THROW(vcd.declare_int("i", 16), std::invalid_argument);
  EXPECT_THROW(vcd.change(a, 0_ns, 0.5), std::logic_error);  // double on a bit
  vcd.change(a, 0_ns, 1);
  EXPECT_THROW(vcd.declare_bit("late"), std::logic_error);
  vcd.close();
  vcd.close();  // idempotent
  EXPECT_THROW(vcd.change(a, 1_ns, 0), std::logic_error);
  EXPECT_NO_THROW(read_vcd(path));
}

TEST(Vcd, ExceptionLeavesValidFile) {
  const std::string path = out_path(".vcd");
  auto run = [&] {
    VcdWriter vcd(path);
    auto a = vcd.declare_bit("sim.a");
    auto n = vcd.declare_int("sim.n", 64);
    vcd.change(a, 0_ns, 1);
    vcd.change(n, 3_ns, -5);
    vcd.change(a, 5_ns, 0);  // still pending when the exception unwinds
    throw std::runtime_error("model failure");
  };
  EXPECT_THROW(run(), std::runtime_error);
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  EXPECT_EQ(f.value_at("sim.a", ns(5)), "0");
  EXPECT_EQ(f.value_at("sim.n", ns(3)), std::string(61, '1') + "011");
  EXPECT_EQ(f.times.back(), ns(5));
}

TEST(Vcd, LongRunCrossesBufferBoundaries) {
  const std::string path = out_path(".vcd");
  constexpr int kSteps = 50000;
  {
    VcdWriter vcd(path);
    auto clk = vcd.declare_bit("soc.clk");
    auto cnt = vcd.declare_vector("soc.cnt", 16);
    auto r = vcd.declare_real("soc.load");
    for (int i = 0; i < kSteps; ++i) {
      const Time t = Time::ps(static_cast<Time::rep>(i) * 500);
      vcd.change(clk, t, i & 1);
      vcd.change(cnt, t, i / 2);
      vcd.change(r, t, (i % 10) * 0.125);
    }
  }
  EXPECT_GT(std::filesystem::file_size(path), 4 * tlm::trace::FileSink::kBufferSize);
  VcdFile f;
  ASSERT_NO_THROW(f = read_vcd(path));
  EXPECT_EQ(f.count("soc.clk"), static_cast<std::size_t>(kSteps));
  EXPECT_EQ(f.count("soc.cnt"), static_cast<std::size_t>(kSteps / 2));
  EXPECT_EQ(f.value_at("soc.cnt", 12'345ULL * 500'000), "1100000011100");  // 12345/2 = 6172
  EXPECT_EQ(f.value_at("soc.load", 12'345ULL * 500'000), "0.625");
}

TEST(Vcd, Vcd2fstAcceptsOutput) {
  if (std::system("command -v vcd2fst >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "vcd2fst (GTKWave) not on PATH";
  const std::string vcd = out_path(".vcd"), fst = out_path(".fst");
  write_basic_vcd(vcd);
  const std::string cmd = "vcd2fst '" + vcd + "' '" + fst + "' >/dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc)) << cmd;
  EXPECT_EQ(WEXITSTATUS(rc), 0) << cmd;
  ASSERT_TRUE(std::filesystem::exists(fst));
  EXPECT_GT(std::filesystem::file_size(fst), 0u);

  // Round trip through fst2vcd (same package) when available: the FST holds our data.
  if (std::system("command -v fst2vcd >/dev/null 2>&1") != 0) return;
  const std::string back = out_path(".back.vcd");
  ASSERT_EQ(std::system(("fst2vcd '" + fst + "' > '" + back + "' 2>/dev/null").c_str()), 0);
  VcdFile orig, f;
  ASSERT_NO_THROW(orig = read_vcd(vcd));
  ASSERT_NO_THROW(f = read_vcd(back));
  ASSERT_EQ(f.vars.size(), orig.vars.size());
  auto as_number = [](const std::optional<std::string>& v) {
    return v ? std::stoull(*v, nullptr, 2) : ~0ULL;  // fst2vcd pads vectors with zeros
  };
  for (const auto& [name, var] : orig.vars) {
    ASSERT_TRUE(f.vars.contains(name)) << name;
    EXPECT_EQ(f.vars.at(name).width, var.width) << name;
  }
  EXPECT_EQ(as_number(f.value_at("cell.eib.ring0.occupancy", ns(25))), 12u);
  EXPECT_EQ(as_number(f.value_at("cell.spe0.big", ns(40))), std::uint64_t{1} << 40);
  EXPECT_EQ(f.value_at("cell.eib.ring0.busy", ns(20)), "0");
  EXPECT_EQ(f.value_at("cell.temp", ns(40)), "2.5");
}

// ------------------------------------------------------------------ Perfetto

void write_basic_trace(const std::string& path) {
  PerfettoWriter pw(path);
  const int spe = pw.track("cell.spe0");
  const int eib = pw.track("cell.eib");
  EXPECT_EQ(pw.track("cell.spe0"), spe);  // same name, same track
  pw.complete(spe, "dma", Time::fs(1'234'567), Time::fs(1'234'567) + Time::ns(500),
              json{{"bytes", 128}, {"tag", "t\"1"}});
  pw.complete(eib, "xfer", 2_ns, 3_ns, RawJson{R"({"ring":0})"});
  pw.complete(eib, "idle", 3_ns, 3_ns);
  pw.instant(spe, "kick", 1_ns);
  pw.counter(eib, "occupancy", 2_ns, 3);
  pw.counter(eib, "occupancy", 4_ns, std::int64_t{-9'000'000'000});
  pw.counter(eib, "load", 3_ns, 0.25);
  pw.counter("global", "frames", 4_ns, std::uint64_t{7});
  pw.flow_begin(spe, "req", 1_ns, 42);
  pw.flow_end(eib, "req", Time::s(5) + Time::fs(1), 42);
}

TEST(Perfetto, EventFields) {
  const std::string path = out_path(".json");
  write_basic_trace(path);
  const std::string text = slurp(path);
  // Exact decimal microseconds from femtoseconds.
  EXPECT_NE(text.find(R"("ts":0.001234567)"), std::string::npos);
  EXPECT_NE(text.find(R"("dur":0.5,)"), std::string::npos);
  EXPECT_NE(text.find(R"("ts":5000000.000000001)"), std::string::npos);
  EXPECT_NE(text.find(R"("ts":0.002,)"), std::string::npos);
  EXPECT_NE(text.find(R"("dur":0)"), std::string::npos);

  json doc;
  ASSERT_NO_THROW(doc = json::parse(text));
  EXPECT_EQ(doc.at("displayTimeUnit"), "ns");

  const auto meta = events(doc, "M");
  std::map<int, std::string> thread_names;
  bool process = false;
  for (const auto& m : meta) {
    EXPECT_EQ(m.at("pid"), 1);
    if (m.at("name") == "process_name") {
      process = true;
      EXPECT_EQ(m.at("args").at("name"), "rtlm");
    } else if (m.at("name") == "thread_name") {
      thread_names[m.at("tid").get<int>()] = m.at("args").at("name").get<std::string>();
    }
  }
  EXPECT_TRUE(process);
  EXPECT_EQ(thread_names, (std::map<int, std::string>{{1, "cell.spe0"}, {2, "cell.eib"}}));

  const auto x = events(doc, "X");
  ASSERT_EQ(x.size(), 3u);
  EXPECT_EQ(x[0].at("name"), "dma");
  EXPECT_EQ(x[0].at("tid"), 1);
  EXPECT_EQ(x[0].at("pid"), 1);
  EXPECT_DOUBLE_EQ(x[0].at("ts").get<double>(), 0.001234567);
  EXPECT_DOUBLE_EQ(x[0].at("dur").get<double>(), 0.5);
  EXPECT_EQ(x[0].at("args").at("bytes"), 128);
  EXPECT_EQ(x[0].at("args").at("tag"), "t\"1");
  EXPECT_EQ(x[0].at("cat"), "rtlm");
  EXPECT_EQ(x[1].at("tid"), 2);
  EXPECT_EQ(x[1].at("args").at("ring"), 0);
  EXPECT_EQ(x[2].at("dur"), 0);

  const auto inst = events(doc, "i");
  ASSERT_EQ(inst.size(), 1u);
  EXPECT_EQ(inst[0].at("name"), "kick");
  EXPECT_EQ(inst[0].at("s"), "t");
  EXPECT_EQ(inst[0].at("ts"), 0.001);

  const auto c = events(doc, "C");
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0].at("name"), "cell.eib.occupancy");
  EXPECT_EQ(c[0].at("tid"), 2);
  EXPECT_TRUE(c[0].at("args").at("value").is_number_integer());
  EXPECT_EQ(c[0].at("args").at("value"), 3);
  EXPECT_EQ(c[1].at("args").at("value").get<std::int64_t>(), -9'000'000'000);
  EXPECT_EQ(c[2].at("name"), "cell.eib.load");
  EXPECT_EQ(c[2].at("args").at("value"), 0.25);
  EXPECT_EQ(c[3].at("name"), "global.frames");
  EXPECT_EQ(c[3].at("tid"), 0);
  EXPECT_EQ(c[3].at("args").at("value"), 7);

  const auto s = events(doc, "s"), f = events(doc, "f");
  ASSERT_EQ(s.size(), 1u);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(s[0].at("id"), 42);
  EXPECT_EQ(f[0].at("id"), 42);
  EXPECT_EQ(s[0].at("tid"), 1);
  EXPECT_EQ(f[0].at("tid"), 2);
  EXPECT_EQ(f[0].at("bp"), "e");
  EXPECT_FALSE(s[0].contains("bp"));
  EXPECT_EQ(s[0].at("cat"), f[0].at("cat"));
  EXPECT_EQ(s[0].at("name"), "req");
}

TEST(Perfetto, DeterministicOutput) {
  const std::string a = out_path(".a.json"), b = out_path(".b.json");
  write_basic_trace(a);
  write_basic_trace(b);
  EXPECT_EQ(slurp(a), slurp(b));
}

TEST(Perfetto, WindowKeepsOverlappingEvents) {
  const std::string path = out_path(".json");
  {
    PerfettoWriter pw(path, TraceFilter::parse("10 ns:20 ns"));
    const int t = pw.track("m");
    pw.complete(t, "before", 0_ns, 5_ns);
    pw.complete(t, "touching", 5_ns, 10_ns);  // ends where the window starts
    pw.complete(t, "into", 5_ns, 15_ns);
    pw.complete(t, "across", 0_ns, 100_ns);
    pw.complete(t, "inside", 12_ns, 13_ns);
    pw.complete(t, "out_of", 15_ns, 25_ns);
    pw.complete(t, "at_end", 20_ns, 30_ns);
    pw.complete(t, "zero_at_start", 10_ns, 10_ns);
    pw.complete(t, "zero_at_end", 20_ns, 20_ns);
    pw.instant(t, "i9", 9_ns);
    pw.instant(t, "i10", 10_ns);
    pw.instant(t, "i20", 20_ns);
    pw.counter(t, "c", 19_ns, 1);
    pw.counter(t, "c", 21_ns, 2);
    pw.flow_begin(t, "fl", 9_ns, 1);
    pw.flow_end(t, "fl", 11_ns, 1);
  }
  json doc;
  ASSERT_NO_THROW(doc = read_json(path));
  std::vector<std::string> names;
  for (const auto& e : doc.at("traceEvents"))
    if (e.at("ph") != "M") names.push_back(e.at("ph").get<std::string>() + ":" +
                                           e.at("name").get<std::string>());
  EXPECT_EQ(names, (std::vector<std::string>{"X:into", "X:across", "X:inside", "X:out_of",
                                             "X:zero_at_start", "i:i10", "C:m.c", "f:fl"}));
}

TEST(Perfetto, NameFilterByTrackOrEvent) {
  const std::string path = out_path(".json");
  {
    TraceFilter filter;
    filter.set_patterns("cell.eib,cell.spe0.dma*");
    PerfettoWriter pw(path, filter);
    const int eib = pw.track("cell.eib");
    const int spe0 = pw.track("cell.spe0");
    const int spe1 = pw.track("cell.spe1");
    pw.complete(eib, "xfer", 0_ns, 1_ns);  // whole track enabled
    pw.counter(eib, "occupancy", 1_ns, 4);
    pw.complete(spe0, "dma_get", 0_ns, 2_ns);
    pw.complete(spe0, "compute", 2_ns, 3_ns);  // not matched
    pw.instant(spe0, "dma_done", 3_ns);
    pw.complete(spe1, "dma_get", 0_ns, 2_ns);  // track not matched at all
    pw.counter("global", "frames", 1_ns, 1);
  }
  json doc;
  ASSERT_NO_THROW(doc = read_json(path));
  std::vector<std::string> seen, threads;
  for (const auto& e : doc.at("traceEvents")) {
    if (e.at("ph") == "M") {
      if (e.at("name") == "thread_name") threads.push_back(e.at("args").at("name"));
      continue;
    }
    seen.push_back(std::to_string(e.at("tid").get<int>()) + ":" + e.at("name").get<std::string>());
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"1:xfer", "1:cell.eib.occupancy", "2:dma_get",
                                            "2:dma_done"}));
  EXPECT_EQ(threads, (std::vector<std::string>{"cell.eib", "cell.spe0"}));  // no spe1
}

TEST(Perfetto, EscapesStrings) {
  const std::string path = out_path(".json");
  const std::string weird = "q\"b\\n\nt\tc\x01 \xC3\xA9 bad\xFF end";
  {
    PerfettoWriter pw(path);
    const int t = pw.track("track \"x\"");
    pw.complete(t, weird, 0_ns, 1_ns, json{{"k", weird}});
  }
  json doc;
  ASSERT_NO_THROW(doc = read_json(path));
  const auto x = events(doc, "X");
  ASSERT_EQ(x.size(), 1u);
  const std::string expect = "q\"b\\n\nt\tc\x01 \xC3\xA9 bad\xEF\xBF\xBD end";  // U+FFFD
  EXPECT_EQ(x[0].at("name"), expect);
  EXPECT_EQ(x[0].at("args").at("k"), expect);
  bool found = false;
  for (const auto& m : events(doc, "M"))
    if (m.at("name") == "thread_name") found = m.at("args").at("name") == "track \"x\"";
  EXPECT_TRUE(found);
}

TEST(Perfetto, ExceptionLeavesParseableFile) {
  const std::string path = out_path(".json");
  auto run = [&] {
    PerfettoWriter pw(path);
    const int t = pw.track("sim");
    for (int i = 0; i < 20000; ++i)  // several buffer drains before the failure
      pw.complete(t, "work", Time::ns(static_cast<Time::rep>(i)),
                  Time::ns(static_cast<Time::rep>(i) + 1), RawJson{R"({"i":1})"});
    throw std::runtime_error("model failure");
  };
  EXPECT_THROW(run(), std::runtime_error);
  json doc;
  ASSERT_NO_THROW(doc = read_json(path));
  const auto x = events(doc, "X");
  ASSERT_EQ(x.size(), 20000u);
  EXPECT_EQ(x.back().at("ts"), 19.999);
}

TEST(Perfetto, Errors) {
  const std::string path = out_path(".json");
  PerfettoWriter pw(path);
  const int t = pw.track("m");
  EXPECT_THROW(pw.complete(t, "neg", 5_ns, 4_ns), std::invalid_argument);
  EXPECT_THROW(pw.complete(t, "arr", 0_ns, 1_ns, json::array({1, 2})), std::invalid_argument);
  EXPECT_THROW(pw.complete(7, "x", 0_ns, 1_ns), std::out_of_range);
  EXPECT_THROW(pw.counter(-1, "x", 0_ns, 1.0), std::out_of_range);
  pw.counter(t, "nan", 0_ns, std::numeric_limits<double>::quiet_NaN());
  pw.close();
  pw.close();  // idempotent
  EXPECT_THROW(pw.instant(t, "late", 1_ns), std::logic_error);
  json doc;
  ASSERT_NO_THROW(doc = read_json(path));
  const auto c = events(doc, "C");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_TRUE(c[0].at("args").at("value").is_null());
}

}  // namespace
