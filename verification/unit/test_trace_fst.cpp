// FST waveforms (tlm/trace/fst.hpp through VcdWriter): the FST file must hold exactly the value
// changes of the VCD written beside it. GTKWave's own fst2vcd (Debian package gtkwave, which
// scripts/setup installs) turns the FST back into VCD text; both texts are read into, per
// signal name, the sequence of (time, value), with the header's formatting, identifier codes
// and leading-zero trimming normalised away, and compared. First on writer calls made here
// (every signal kind, x values, a window, a filter, a coarser timescale), then on the rtlm
// command running a small TRE scene.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tlm/time.hpp"
#include "tlm/trace/filter.hpp"
#include "tlm/trace/vcd.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace {

namespace fs = std::filesystem;
using tlm::Time;
using tlm::trace::TraceFilter;
using tlm::trace::VcdHandle;
using tlm::trace::VcdWriter;
using rtlm::testing::slurp;

constexpr const char* kFst2Vcd = "/usr/bin/fst2vcd";

// What a VCD text says, with everything a second writer may legitimately spell differently
// taken out: per full signal name its declaration ("wire 4") and its value changes in order,
// vectors left-extended to the declared width (IEEE 1364 §18.2.1), reals as %.16g (fst2vcd
// prints 16 significant digits, so the last of a 17-digit double is not comparable this way).
struct Changes {
  std::map<std::string, std::string> decls;
  std::map<std::string, std::vector<std::pair<std::uint64_t, std::string>>> values;
  std::vector<std::uint64_t> stamps;  // every #time in the file
  std::string timescale;              // "1fs", blanks removed
};

std::string real_text(const std::string& v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.16g", std::strtod(v.c_str(), nullptr));
  return buf;
}

Changes read_changes(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> tok;
  for (std::string t; in >> t;) tok.push_back(t);
  Changes c;
  std::vector<std::string> scope;
  std::map<std::string, std::pair<std::string, unsigned>> by_id;  // id -> name, width
  std::size_t i = 0;
  auto need = [&](std::size_t n) {
    if (i + n > tok.size()) throw std::runtime_error("VCD ends inside a command");
  };
  auto skip_to_end = [&] {
    while (i < tok.size() && tok[i] != "$end") ++i;
    ++i;
  };
  // Header.
  while (i < tok.size() && tok[i] != "$enddefinitions") {
    const std::string& t = tok[i++];
    if (t == "$scope") {
      need(3);
      scope.push_back(tok[i + 1]);
      i += 2;
      skip_to_end();
    } else if (t == "$upscope") {
      if (scope.empty()) throw std::runtime_error("$upscope at top level");
      scope.pop_back();
      skip_to_end();
    } else if (t == "$var") {
      need(5);
      const std::string type = tok[i], width = tok[i + 1], id = tok[i + 2], leaf = tok[i + 3];
      i += 4;
      std::string name;
      for (const auto& s : scope) name += s + ".";
      name += leaf;
      if (tok[i] != "$end") c.decls[name + " range"] = tok[i];  // "[3:0]"
      skip_to_end();
      c.decls[name] = type + " " + width;
      by_id[id] = {name, static_cast<unsigned>(std::stoul(width))};
      c.values[name];  // declared, perhaps never changed
    } else if (t == "$timescale") {
      while (i < tok.size() && tok[i] != "$end") c.timescale += tok[i++];
      ++i;
    } else {
      skip_to_end();  // $date, $version, $comment
    }
  }
  if (i >= tok.size()) throw std::runtime_error("no $enddefinitions");
  i += 2;
  // Value changes.
  std::uint64_t now = 0;
  auto add = [&](const std::string& id, std::string v, char kind) {
    auto it = by_id.find(id);
    if (it == by_id.end()) throw std::runtime_error("unknown identifier code '" + id + "'");
    if (kind == 'r') {
      v = real_text(v);
    } else if (v.size() < it->second.second) {
      const char fill = (v[0] == 'x' || v[0] == 'z') ? v[0] : '0';
      v = std::string(it->second.second - v.size(), fill) + v;
    }
    c.values[it->second.first].emplace_back(now, v);
  };
  while (i < tok.size()) {
    const std::string& t = tok[i++];
    if (t[0] == '#') {
      now = std::stoull(t.substr(1));
      c.stamps.push_back(now);
    } else if (t[0] == '$') {
      continue;  // $dumpvars, $end: the values inside are those at the current time
    } else if (t[0] == 'b' || t[0] == 'B' || t[0] == 'r' || t[0] == 'R') {
      need(1);
      add(tok[i++], t.substr(1), static_cast<char>(t[0] | 0x20));
    } else {
      add(t.substr(1), t.substr(0, 1), 's');
    }
  }
  return c;
}

// fst2vcd's text of `fst`; fails the test (does not skip) when the tool is missing.
std::string fst_as_vcd(const fs::path& fst) {
  if (!fs::exists(kFst2Vcd)) {
    ADD_FAILURE() << kFst2Vcd
                  << " is missing: install the Debian package gtkwave (scripts/setup does)";
    return {};
  }
  const fs::path out = fst.string() + ".fst2vcd.vcd";
  const std::string cmd = std::string(kFst2Vcd) + " -f '" + fst.string() + "' -o '" + out.string() +
                          "' >/dev/null 2>'" + out.string() + ".err'";
  const int rc = rtlm::testing::exit_code(std::system(cmd.c_str()));
  EXPECT_EQ(rc, 0) << cmd << ": " << slurp(out.string() + ".err");
  return slurp(out);
}

// The VCD and fst2vcd's reading of the FST agree on declarations, every change and every stamp.
void expect_same_changes(const fs::path& vcd, const fs::path& fst) {
  const std::string ours = slurp(vcd), theirs = fst_as_vcd(fst);
  ASSERT_FALSE(ours.empty()) << vcd;
  ASSERT_FALSE(theirs.empty()) << fst;
  Changes a, b;
  ASSERT_NO_THROW(a = read_changes(ours)) << vcd;
  ASSERT_NO_THROW(b = read_changes(theirs)) << "fst2vcd of " << fst;
  EXPECT_EQ(a.timescale, b.timescale);
  EXPECT_EQ(a.decls, b.decls);
  EXPECT_EQ(a.stamps, b.stamps);
  ASSERT_EQ(a.values.size(), b.values.size());
  for (const auto& [name, seq] : a.values) {
    const auto it = b.values.find(name);
    ASSERT_NE(it, b.values.end()) << name << " missing from the FST";
    EXPECT_EQ(seq, it->second) << "changes of " << name << " differ";
  }
}

fs::path out_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(RTLM_BINARY_DIR) / "test_output" / "trace_fst" / info->name();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A deterministic stream of changes on every kind of signal: bits, vectors of 1, 7, 12 and 64
// bits, 32- and 64-bit integers (negative ones too), reals (exact and not), x, several changes
// of one signal in one step, a glitch that returns to the written value, a never-set signal.
void write_waves(VcdWriter& w) {
  const VcdHandle clk = w.declare_bit("top.clk");
  const VcdHandle busy = w.declare_bit("top.cpu.busy");
  const VcdHandle state = w.declare_vector("top.cpu.state", 3);
  const VcdHandle one = w.declare_vector("top.cpu.one", 1);
  const VcdHandle addr = w.declare_vector("top.cpu.addr", 64);
  const VcdHandle depth = w.declare_vector("top.q.depth", 7);
  const VcdHandle count = w.declare_int("top.q.count", 32);
  const VcdHandle delta = w.declare_int("top.q.delta", 64);
  const VcdHandle temp = w.declare_real("top.temp");
  const VcdHandle power = w.declare_real("top.power");
  const VcdHandle flag = w.declare_bit("other.flag");
  const VcdHandle deep = w.declare_vector("other.deep.a.b.c", 12);
  w.declare_bit("lonely");  // never set: x throughout
  std::uint64_t rng = 0x9E3779B97F4A7C15ull;
  auto next = [&rng] {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
  };
  for (std::uint64_t step = 0; step < 3000; ++step) {
    const Time t = Time::fs(step * 3'700 + (next() % 3) * 1'000);  // 3.7 ps apart, some merge
    w.change(clk, t, step & 1);
    const std::uint64_t r = next();
    if (r & 1) w.change(busy, t, (r >> 1) & 1);
    if (r & 2) w.change(state, t, (r >> 8) & 7);
    if ((r & 0x3c) == 0) w.change_x(state, t);
    if (r & 4) w.change(one, t, (r >> 20) & 1);
    if (r & 8) w.change(addr, t, next());
    if ((r & 0x1f0) == 0x10) w.change_x(addr, t);
    if (r & 16) w.change(depth, t, (r >> 30) % 100);
    if (r & 32) w.change(count, t, static_cast<std::int32_t>(next()));
    if (r & 64) w.change(delta, t, -static_cast<std::int64_t>((r >> 40) & 0xFFFF));
    if ((r & 0x700) == 0x100) w.change_x(count, t);
    if (r & 128) w.change(temp, t, static_cast<double>((r >> 12) & 0xFF) / 8.0);
    if (r & 256) w.change(power, t, 0.1 * static_cast<double>((r >> 24) & 0xFFF));
    if (r & 512) {  // a glitch: back to the value it had, so nothing is written
      w.change(flag, t, 1);
      w.change(flag, t, 0);
    } else if (r & 1024) {
      w.change(flag, t, (r >> 50) & 1);
    }
    if (r & 2048) {  // the last change in a step wins
      w.change(deep, t, (r >> 33) & 0xFFF);
      w.change(deep, t, (r >> 45) & 0xFFF);
    }
  }
  w.change(temp, Time::fs(3000 * 3'700 + 5'000), std::numeric_limits<double>::infinity());
  w.change(power, Time::fs(3000 * 3'700 + 5'000), -0.0);
}

struct Case {
  const char* name;
  const char* window;
  const char* patterns;
  Time timescale;
};

const Case kCases[] = {
    {"everything", "", "", Time::fs(1)},
    {"window", "1 ns:7 ns", "", Time::fs(1)},
    {"filter", "", "top.cpu.*,*.deep.*,lonely", Time::fs(1)},
    {"window_filter_ps", "2 ns:", "top.q.*,top.temp,other.*", Time::ps(1)},
};

TEST(TraceFst, SameChangesAsVcd) {
  const fs::path d = out_dir();
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    const fs::path vcd = d / (std::string(c.name) + ".vcd");
    const fs::path fst = d / (std::string(c.name) + ".fst");
    {
      VcdWriter w(VcdWriter::Files{.vcd = vcd.string(), .fst = fst.string()},
                  TraceFilter::parse(c.window, c.patterns), c.timescale);
      EXPECT_TRUE(w.writes_vcd());
      EXPECT_TRUE(w.writes_fst());
      write_waves(w);
      w.close(Time::ns(20));
    }
    EXPECT_FALSE(fs::exists(fst.string() + ".hier")) << "GTKWave's temporary file left behind";
    expect_same_changes(vcd, fst);
  }
}

TEST(TraceFst, FormatsDoNotInfluenceEachOtherAndRunsAreByteIdentical) {
  const fs::path d = out_dir();
  const Case& c = kCases[3];
  auto write = [&](const std::string& vcd, const std::string& fst) {
    VcdWriter w(VcdWriter::Files{.vcd = vcd, .fst = fst}, TraceFilter::parse(c.window, c.patterns),
                c.timescale);
    write_waves(w);
    // No close(): the destructor finishes both files, as when a run unwinds.
  };
  write((d / "both.vcd").string(), (d / "both.fst").string());
  write((d / "alone.vcd").string(), "");
  write("", (d / "alone.fst").string());
  write("", (d / "again.fst").string());
  const std::string fst = slurp(d / "both.fst");
  EXPECT_GT(fst.size(), 300u);
  EXPECT_TRUE(slurp(d / "both.vcd") == slurp(d / "alone.vcd")) << "writing FST changed the VCD";
  EXPECT_TRUE(fst == slurp(d / "alone.fst")) << "writing VCD changed the FST";
  EXPECT_TRUE(fst == slurp(d / "again.fst")) << "two identical runs gave different FST files";
  EXPECT_NE(fst.find("RenderTLM simulation"), std::string::npos) << "the header's fixed date";
  expect_same_changes(d / "both.vcd", d / "alone.fst");
}

TEST(TraceFst, NoPathIsAnError) {
  EXPECT_THROW(VcdWriter(VcdWriter::Files{}), std::invalid_argument);
  EXPECT_THROW(VcdWriter(VcdWriter::Files{.vcd = {}, .fst = "/nonexistent-dir/x.fst"}),
               std::runtime_error);
}

// The rtlm command: `--trace vcd,fst` writes both files from one run, and they agree; `--trace
// fst` alone with a window and a filter agrees with `--trace vcd` given the same options.
TEST(TraceFst, CliWritesFstThatMatchesVcd) {
  namespace rt = rtlm::testing;
  // test_tre_cli.cpp's small TRE settings: a 256x256 map, a 128x72 image.
  const std::string scene =
      "run tre-default --fidelity lt --frames 1 --quiet --set tre.render.width=128"
      " --set tre.render.height=72 --set tre.map.width=256 --set tre.map.height=256"
      " --set tre.render.visibility_steps=200 --set tre.shade.haze_steps=200"
      " --set tre.path.margin=40 --set tre.path.clearance=15 --set tre.path.speed=5";
  {
    const fs::path d = rt::scratch("trace_fst/both");
    const rt::CliResult r = rt::run_rtlm(scene + " --trace vcd,fst --out " + d.string(), d);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto report = rt::read_json(d / "report.json");
    const auto outputs = report["outputs"].dump();
    EXPECT_NE(outputs.find("\"trace.vcd\""), std::string::npos) << outputs;
    EXPECT_NE(outputs.find("\"trace.fst\""), std::string::npos) << outputs;
    EXPECT_GT(fs::file_size(d / "trace.vcd"), fs::file_size(d / "trace.fst"));
    expect_same_changes(d / "trace.vcd", d / "trace.fst");
  }
  const std::string narrow =
      " --trace-window '100 us:300 us' --trace-filter '*.spe?.mfc.tag_status,*.eib.*'";
  const fs::path v = rt::scratch("trace_fst/vcd"), f = rt::scratch("trace_fst/fst");
  const rt::CliResult rv = rt::run_rtlm(scene + narrow + " --trace vcd --out " + v.string(), v);
  const rt::CliResult rf = rt::run_rtlm(scene + narrow + " --trace fst --out " + f.string(), f);
  ASSERT_EQ(rv.code, 0) << rv.err;
  ASSERT_EQ(rf.code, 0) << rf.err;
  EXPECT_FALSE(fs::exists(f / "trace.vcd"));
  expect_same_changes(v / "trace.vcd", f / "trace.fst");
}

TEST(TraceFst, CliNamesFstAmongValidTraceKinds) {
  namespace rt = rtlm::testing;
  const fs::path d = rt::scratch("trace_fst/bad_kind");
  const rt::CliResult r = rt::run_rtlm("run tre-default --trace fsdb --out " + d.string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("valid: vcd, fst, perfetto"), std::string::npos) << r.err;
}

}  // namespace
