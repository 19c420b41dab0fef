// Unit tests of tlm::Config and tlm::ParamRegistry: sources and positions, type rules,
// validation messages, unknown-key reports, listing.
#include "tlm/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

using tlm::Config;
using tlm::ConfigError;
using tlm::ParamRegistry;
using tlm::ParamSpec;
using tlm::Time;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

// Runs `fn`, expects a ConfigError and returns its message.
template <class F>
std::string config_error(F&& fn) {
  try {
    fn();
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ConfigError, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected ConfigError, nothing thrown";
  return {};
}

template <class F>
std::string logic_error(F&& fn) {
  try {
    fn();
  } catch (const std::logic_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected std::logic_error";
  return {};
}

Config from_json(const std::string& text, const std::string& origin = "scene.json") {
  Config c;
  c.load_json_text(text, origin);
  return c;
}

std::int64_t spe_count(ParamRegistry& reg) {
  return reg.get_int("cell.spe.count", 8, 1, 8, "SPEs", "SPEs in use (Cell BE: 8 per chip)");
}

// ---- Config sources ---------------------------------------------------------------------

TEST(Config, NestedObjectsFlattenToDottedKeys) {
  Config nested = from_json(R"({"cell": {"spe": {"count": 4}, "eib": {"rings": 4}}})");
  Config dotted = from_json(R"({"cell.spe.count": 4, "cell.eib.rings": 4})");
  Config mixed = from_json(R"({"cell": {"spe.count": 4}, "cell.eib": {"rings": 4}})");
  EXPECT_EQ(nested.keys(), (std::vector<std::string>{"cell.eib.rings", "cell.spe.count"}));
  EXPECT_EQ(dotted.keys(), nested.keys());
  EXPECT_EQ(mixed.keys(), nested.keys());
  for (const Config* c : {&nested, &dotted, &mixed}) {
    ParamRegistry reg(*c);
    EXPECT_EQ(spe_count(reg), 4);
  }
}

TEST(Config, RecordsFileLineAndColumnOfEachKey) {
  Config c = from_json(
      "{\n"
      "  \"cell\": {\n"
      "    \"spe\": {\"count\": 4},\n"
      "    // a comment with a \"quoted\" word and a brace {\n"
      "    \"eib.rings\": 4,\n"
      "    \"name\": \"a \\\"tricky\\\" {string}\", \"x\": [ {\"y\": 1} ]\n"
      "  }\n"
      "}\n");
  EXPECT_EQ(c.find("cell.spe.count")->where.str(), "scene.json:3:13");
  EXPECT_EQ(c.find("cell.eib.rings")->where.str(), "scene.json:5:5");
  EXPECT_EQ(c.find("cell.name")->where.str(), "scene.json:6:5");
  EXPECT_EQ(c.find("cell.x")->where.str(), "scene.json:6:38");
  EXPECT_TRUE(c.find("cell.x")->value.is_array());  // arrays are leaf values
  EXPECT_FALSE(c.contains("cell.x.y"));
}

TEST(Config, ColumnsCountCharactersNotBytes) {
  // "é" is two bytes in UTF-8 but one column in an editor.
  Config c = from_json("{\"s\": \"\xC3\xA9\xC3\xA9\", \"k\": 1}");
  EXPECT_EQ(c.find("k")->where.str(), "scene.json:1:13");
}

TEST(Config, EscapedKeysMatchTheirDecodedName) {
  Config c = from_json(R"({"\u0063ell": {"spe": {"count": 2}}})");
  ASSERT_TRUE(c.contains("cell.spe.count"));
  EXPECT_EQ(c.find("cell.spe.count")->where.str(), "scene.json:1:24");
}

TEST(Config, JsonSyntaxErrorNamesFileAndNlohmannPosition) {
  std::string msg = config_error([] { from_json("{\n  \"a\": 1,\n  \"b\": }\n", "broken.json"); });
  EXPECT_THAT(msg, HasSubstr("broken.json"));
  EXPECT_THAT(msg, HasSubstr("parse error at line 3, column 8"));
}

TEST(Config, TopLevelMustBeAnObject) {
  EXPECT_THAT(config_error([] { from_json("[1, 2]", "list.json"); }),
              AllOf(HasSubstr("list.json"), HasSubstr("object")));
}

TEST(Config, DuplicateKeysAreReportedWithBothPositions) {
  EXPECT_THAT(config_error([] { from_json("{\"a\": 1,\n \"a\": 2}"); }),
              AllOf(HasSubstr("duplicate key 'a'"), HasSubstr("scene.json:2:2"),
                    HasSubstr("scene.json:1:2")));
  EXPECT_THAT(config_error([] {
                from_json(R"({"cell": {"spe": {"count": 4}}, "cell.spe.count": 5})");
              }),
              AllOf(HasSubstr("duplicate key 'cell.spe.count'"), HasSubstr("scene.json:1:33"),
                    HasSubstr("scene.json:1:19")));
  // Two objects for one path are fine when their leaves differ.
  Config ok = from_json(R"({"a.b": {"c": 1}, "a": {"b": {"d": 2}}})");
  EXPECT_EQ(ok.keys(), (std::vector<std::string>{"a.b.c", "a.b.d"}));
}

TEST(Config, InvalidKeyNamesAreRejected) {
  EXPECT_THAT(config_error([] { from_json(R"({"a..b": 1})"); }),
              AllOf(HasSubstr("'a..b'"), HasSubstr("scene.json:1:2")));
  EXPECT_THAT(config_error([] { from_json(R"({"a": {"has space": 1}})"); }),
              HasSubstr("a.has space"));
}

TEST(Config, FailedLoadChangesNothing) {
  Config c = from_json(R"({"a": 1})");
  EXPECT_THROW(c.load_json_text(R"({"a": 2, "b..c": 3})", "bad.json"), ConfigError);
  EXPECT_EQ(c.keys(), std::vector<std::string>{"a"});
  EXPECT_EQ(c.find("a")->value, 1);
}

TEST(Config, LoadsFilesAndReportsUnreadableOnes) {
  auto path = std::filesystem::path(::testing::TempDir()) / "rtlm_test_config_scene.json";
  {
    std::ofstream out(path);
    out << "{\n  \"cell\": {\n    \"spe\": {\"count\": \"four\"}\n  }\n}\n";
  }
  Config c;
  c.load_json_file(path.string());
  EXPECT_EQ(c.find("cell.spe.count")->where.str(), path.string() + ":3:13");
  std::filesystem::remove(path);
  EXPECT_THAT(config_error([&] { c.load_json_file(path.string()); }),
              AllOf(HasSubstr("cannot read"), HasSubstr("no such file"), HasSubstr(path.string())));
}

TEST(Config, DeepNestingIsRejectedNotRecursedInto) {
  std::string deep_objects;
  for (int i = 0; i < 100; ++i) deep_objects += "{\"k\": ";
  deep_objects += "1" + std::string(100, '}');
  EXPECT_THAT(config_error([&] { from_json(deep_objects); }), HasSubstr("nested deeper"));
  // Deep arrays are a leaf value: skipped without recursion.
  std::string deep_array = "{\"k\": " + std::string(5000, '[') + std::string(5000, ']') + "}";
  EXPECT_TRUE(from_json(deep_array).find("k")->value.is_array());
}

TEST(Config, ProgrammaticSetFlattensObjects) {
  Config c;
  c.set("cell", {{"spe", {{"count", 2}}}}, "unit test");
  c.set("mpbr.tiles", 16);
  EXPECT_EQ(c.keys(), (std::vector<std::string>{"cell.spe.count", "mpbr.tiles"}));
  EXPECT_EQ(c.find("cell.spe.count")->where.str(), "unit test");
  EXPECT_FALSE(c.find("mpbr.tiles")->from_text);
  ParamRegistry reg(c);
  EXPECT_EQ(spe_count(reg), 2);
  EXPECT_THROW(c.set("bad key", 1), ConfigError);
}

TEST(Config, SetOverrideParsesKeyEqualsValue) {
  Config c;
  c.set_override("cell.spe.count=4");
  c.set_override(" cell.mode = timed ");
  c.set_override("cell.label=a=b");  // only the first '=' splits
  EXPECT_TRUE(c.find("cell.spe.count")->from_text);
  EXPECT_EQ(c.find("cell.spe.count")->value, "4");
  EXPECT_EQ(c.find("cell.spe.count")->where.str(), "command line --set cell.spe.count=4");
  EXPECT_EQ(c.find("cell.mode")->value, "timed");
  EXPECT_EQ(c.find("cell.label")->value, "a=b");
}

TEST(Config, MalformedSetIsAnError) {
  Config c;
  EXPECT_THAT(config_error([&] { c.set_override("cell.spe.count"); }),
              AllOf(HasSubstr("malformed --set 'cell.spe.count'"), HasSubstr("key=value")));
  EXPECT_THAT(config_error([&] { c.set_override("=4"); }), HasSubstr("malformed"));
  EXPECT_THAT(config_error([&] { c.set_override("a b=4"); }), HasSubstr("invalid parameter name"));
}

TEST(Config, LaterSourcesOverrideEarlierOnes) {
  Config c = from_json(R"({"cell": {"spe": {"count": 2}, "eib": {"rings": 4}}})", "base.json");
  c.load_json_text(R"({"cell.spe.count": 3})", "scene.json");
  {
    ParamRegistry reg(c);
    EXPECT_EQ(spe_count(reg), 3);
    EXPECT_EQ(reg.find("cell.spe.count")->source, "scene.json:1:2");
  }
  c.set_override("cell.spe.count=6");
  ParamRegistry reg(c);
  EXPECT_EQ(spe_count(reg), 6);
  EXPECT_EQ(reg.find("cell.spe.count")->source, "command line --set cell.spe.count=6");
  EXPECT_EQ(reg.get_int("cell.eib.rings", 1, 1, 8, "", "rings"), 4);  // untouched key stays
}

// ---- Types and validation ---------------------------------------------------------------

TEST(Params, DefaultsWhenUnset) {
  ParamRegistry reg;
  EXPECT_EQ(spe_count(reg), 8);
  EXPECT_TRUE(reg.find("cell.spe.count")->is_default());
  EXPECT_EQ(reg.get_time("cell.eib.latency", Time::ns(10), Time::ns(1), Time::us(1), "hop"),
            Time::ns(10));
  EXPECT_EQ(reg.get_enum("cell.mode", "timed", {"functional", "timed"}, "fidelity"), "timed");
  EXPECT_EQ(reg.get_string("scene.name", "teapot", "scene"), "teapot");
  EXPECT_TRUE(reg.get_bool("trace.enable", true, "trace"));
  EXPECT_DOUBLE_EQ(reg.get_double("cell.util", 0.5, 0, 1, "", "target"), 0.5);
}

TEST(Params, WrongTypeNamesKeyRangeValueAndPosition) {
  Config c = from_json("{\n  \"cell\": {\n    \"spe\": {\"count\": \"four\"}\n  }\n}\n");
  ParamRegistry reg(c);
  EXPECT_EQ(config_error([&] { spe_count(reg); }),
            "cell.spe.count: expected an integer in [1, 8] SPEs, got string \"four\" "
            "(scene.json:3:13)");
}

TEST(Params, IntegerRules) {
  auto get = [](const std::string& json_value) {
    Config c = from_json(R"({"n": )" + json_value + "}");
    ParamRegistry reg(c);
    return reg.get_int("n", 1, -10, 1000, "", "n");
  };
  EXPECT_EQ(get("7"), 7);
  EXPECT_EQ(get("-3"), -3);
  EXPECT_THAT(config_error([&] { get("3.5"); }),
              AllOf(HasSubstr("n: expected an integer"), HasSubstr("got number 3.5")));
  EXPECT_THAT(config_error([&] { get("3.0"); }), HasSubstr("expected an integer"));
  EXPECT_THAT(config_error([&] { get("true"); }), HasSubstr("got boolean true"));
  EXPECT_THAT(config_error([&] { get("18446744073709551615"); }), HasSubstr("expected an integer"));

  auto set = [](const std::string& text) {
    Config c;
    c.set_override("n=" + text);
    ParamRegistry reg(c);
    return reg.get_int("n", 1, -10, 1000, "", "n");
  };
  EXPECT_EQ(set("42"), 42);
  EXPECT_EQ(set("+5"), 5);
  EXPECT_EQ(set("-10"), -10);
  EXPECT_EQ(set("0x10"), 16);
  for (const char* bad : {"3.0", "4x", "", "four", "--1", "0x"})
    EXPECT_THAT(config_error([&] { set(bad); }),
                AllOf(HasSubstr("n: expected an integer in [-10, 1000]"),
                      HasSubstr("command line --set n=")))
        << bad;
}

TEST(Params, OutOfRangeNamesRangeAndUnit) {
  Config c = from_json(R"({"cell": {"eib": {"credits": 200}}})");
  ParamRegistry reg(c);
  EXPECT_EQ(config_error([&] {
              reg.get_int("cell.eib.credits", 16, 1, 64, "credits", "per ramp (CBE handbook)");
            }),
            "cell.eib.credits: 200 credits is out of range [1, 64] credits (scene.json:1:19)");
  Config low = from_json(R"({"x": -0.5})");
  ParamRegistry reg2(low);
  EXPECT_THAT(config_error([&] { reg2.get_double("x", 0.5, 0.0, 1.0, "", "ratio"); }),
              AllOf(HasSubstr("x: -0.5 is out of range [0, 1]"), HasSubstr("scene.json:1:2")));
  // Boundaries are inclusive.
  Config edge = from_json(R"({"x": 1, "cell.spe.count": 1})");
  ParamRegistry reg3(edge);
  EXPECT_DOUBLE_EQ(reg3.get_double("x", 0.5, 0.0, 1.0, "", "ratio"), 1.0);
  EXPECT_EQ(spe_count(reg3), 1);
}

TEST(Params, OneSidedRanges) {
  Config c = from_json(R"({"a": 0, "b": 10})");
  ParamRegistry reg(c);
  EXPECT_THAT(config_error([&] {
                reg.declare(ParamSpec<std::int64_t>("a", 4).at_least(1).describe("a"));
              }),
              HasSubstr("a: 0 is out of range >= 1"));
  EXPECT_THAT(config_error([&] {
                reg.declare(ParamSpec<std::int64_t>("b", 4).at_most(8).describe("b"));
              }),
              HasSubstr("b: 10 is out of range <= 8"));
}

TEST(Params, DoublesAcceptIntegersAndRejectText) {
  Config c = from_json(R"({"a": 2, "b": "2.5"})");
  c.set_override("c=1e-3");
  c.set_override("d=nan");
  ParamRegistry reg(c);
  EXPECT_DOUBLE_EQ(reg.get_double("a", 0, 0, 10, "", "a"), 2.0);
  EXPECT_THAT(config_error([&] { reg.get_double("b", 0, 0, 10, "", "b"); }),
              AllOf(HasSubstr("b: expected a number in [0, 10]"), HasSubstr("got string \"2.5\"")));
  EXPECT_DOUBLE_EQ(reg.get_double("c", 0, 0, 10, "", "c"), 1e-3);
  EXPECT_THAT(config_error([&] { reg.get_double("d", 0, 0, 10, "", "d"); }),
              HasSubstr("expected a number"));
}

TEST(Params, BoolRules) {
  Config c = from_json(R"({"j1": true, "j2": 1, "j3": "true"})");
  for (const char* t : {"t1=true", "t2=false", "t3=1", "t4=0", "t5=yes"}) c.set_override(t);
  ParamRegistry reg(c);
  EXPECT_TRUE(reg.get_bool("j1", false, "j1"));
  EXPECT_THAT(config_error([&] { reg.get_bool("j2", false, "j2"); }),
              AllOf(HasSubstr("j2: expected true or false"), HasSubstr("got number 1")));
  EXPECT_THAT(config_error([&] { reg.get_bool("j3", false, "j3"); }), HasSubstr("got string"));
  EXPECT_TRUE(reg.get_bool("t1", false, "t"));
  EXPECT_FALSE(reg.get_bool("t2", true, "t"));
  EXPECT_TRUE(reg.get_bool("t3", false, "t"));
  EXPECT_FALSE(reg.get_bool("t4", true, "t"));
  EXPECT_THAT(config_error([&] { reg.get_bool("t5", true, "t"); }),
              AllOf(HasSubstr("expected true or false"), HasSubstr("got \"yes\"")));
}

TEST(Params, EnumListsChoices) {
  Config c = from_json(R"({"cell": {"mode": "fast"}, "other": 3})");
  ParamRegistry reg(c);
  std::vector<std::string> choices{"functional", "timed", "cycle"};
  EXPECT_EQ(config_error([&] { reg.get_enum("cell.mode", "timed", choices, "fidelity"); }),
            "cell.mode: \"fast\" is not one of the choices: functional, timed, cycle "
            "(scene.json:1:11)");
  EXPECT_THAT(config_error([&] { reg.get_enum("other", "timed", choices, "x"); }),
              AllOf(HasSubstr("expected one of the choices: functional, timed, cycle"),
                    HasSubstr("got number 3")));
  Config ok;
  ok.set_override("cell.mode=cycle");
  ParamRegistry reg2(ok);
  EXPECT_EQ(reg2.get_enum("cell.mode", "timed", choices, "fidelity"), "cycle");
}

TEST(Params, StringsMustBeStringsInJson) {
  Config c = from_json(R"({"s": 5, "t": "ok"})");
  c.set_override("u=5");
  ParamRegistry reg(c);
  EXPECT_THAT(config_error([&] { reg.get_string("s", "", "s"); }),
              AllOf(HasSubstr("s: expected a string"), HasSubstr("got number 5")));
  EXPECT_EQ(reg.get_string("t", "", "t"), "ok");
  EXPECT_EQ(reg.get_string("u", "", "u"), "5");  // --set text is already a string
}

TEST(Params, TimeValuesAreStringsWithUnits) {
  Config c = from_json(R"({"a": "10 ns", "b": "2.5us", "c": 10, "d": "10", "e": "10 nss",
                           "f": "5 s"})");
  c.set_override("g=250 ps");
  ParamRegistry reg(c);
  auto get = [&](const std::string& n) {
    return reg.get_time(n, Time::ns(1), Time::ps(1), Time::ms(1), "latency");
  };
  EXPECT_EQ(get("a"), Time::ns(10));
  EXPECT_EQ(get("b"), Time::ns(2500));
  EXPECT_EQ(get("g"), Time::ps(250));
  EXPECT_THAT(config_error([&] { get("c"); }),
              AllOf(HasSubstr("c: expected a time with a unit"), HasSubstr("[1 ps, 1 ms]"),
                    HasSubstr("got number 10"), HasSubstr("scene.json:1:30")));
  EXPECT_THAT(config_error([&] { get("d"); }),
              AllOf(HasSubstr("d: expected a time with a unit"), HasSubstr("got string \"10\"")));
  EXPECT_THAT(config_error([&] { get("e"); }),
              AllOf(HasSubstr("e: invalid time '10 nss'"), HasSubstr("unknown unit")));
  EXPECT_THAT(config_error([&] { get("f"); }),
              HasSubstr("f: 5 s is out of range [1 ps, 1 ms] (scene.json:2:28)"));
}

TEST(Params, DeclareWithSpecStruct) {
  Config c = from_json(R"({"mem": {"latency": "60 ns"}})");
  ParamRegistry reg(c);
  Time t = reg.declare(ParamSpec<Time>("mem.latency", Time::ns(50))
                           .in_range(Time::ns(1), Time::us(10))
                           .describe("XDR access (CBE handbook)"));
  EXPECT_EQ(t, Time::ns(60));
  const auto* p = reg.find("mem.latency");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->type, tlm::ParamType::Time);
  EXPECT_EQ(p->default_str(), "50 ns");
  EXPECT_EQ(p->value_str(), "60 ns");
  EXPECT_EQ(p->range_str(), "[1 ns, 10 us]");
  EXPECT_EQ(p->source, "scene.json:1:10");
}

// ---- Declarations -----------------------------------------------------------------------

TEST(Params, RedeclaringIdenticallyReturnsTheSameValue) {
  Config c;
  c.set_override("cell.spe.count=5");
  ParamRegistry reg(c);
  EXPECT_EQ(spe_count(reg), 5);
  EXPECT_EQ(spe_count(reg), 5);
  EXPECT_EQ(reg.size(), 1u);
}

TEST(Params, RedeclaringDifferentlyIsALogicError) {
  ParamRegistry reg;
  spe_count(reg);
  const std::string desc = "SPEs in use (Cell BE: 8 per chip)";
  EXPECT_THAT(logic_error([&] { reg.get_int("cell.spe.count", 4, 1, 8, "SPEs", desc); }),
              AllOf(HasSubstr("cell.spe.count"), HasSubstr("default 8 vs 4")));
  EXPECT_THAT(logic_error([&] { reg.get_int("cell.spe.count", 8, 1, 16, "SPEs", desc); }),
              HasSubstr("max 8 vs 16"));
  EXPECT_THAT(logic_error([&] { reg.get_double("cell.spe.count", 8, 1, 8, "SPEs", "x"); }),
              HasSubstr("type int vs double"));
  EXPECT_THAT(logic_error([&] { reg.get_int("cell.spe.count", 8, 1, 8, "SPEs", "other"); }),
              HasSubstr("description"));
}

TEST(Params, InconsistentSpecsAreLogicErrors) {
  ParamRegistry reg;
  EXPECT_THAT(logic_error([&] { reg.get_int("a", 0, 1, 8, "", "a"); }),
              HasSubstr("default 0 outside [1, 8]"));
  EXPECT_THAT(logic_error([&] { reg.get_int("b", 5, 8, 1, "", "b"); }), HasSubstr("min > max"));
  EXPECT_THAT(logic_error([&] { reg.get_enum("c", "x", {"a", "b"}, "c"); }),
              HasSubstr("not one of the choices"));
  EXPECT_THAT(logic_error([&] { reg.get_int("d", 1, 0, 8, "", ""); }), HasSubstr("description"));
  EXPECT_THAT(logic_error([&] { reg.get_int("bad..name", 1, 0, 8, "", "x"); }),
              HasSubstr("invalid name"));
  EXPECT_THAT(logic_error([&] {
                reg.declare(ParamSpec<bool>("e", false).at_least(false).describe("e"));
              }),
              HasSubstr("min/max"));
  EXPECT_EQ(reg.size(), 0u);
}

TEST(Params, TwoRegistriesAreIndependent) {
  Config ca, cb;
  ca.set_override("cell.spe.count=2");
  cb.set_override("cell.spe.count=7");
  ParamRegistry a(ca), b(cb);
  EXPECT_EQ(spe_count(a), 2);
  EXPECT_EQ(spe_count(b), 7);
  // A spec that would conflict in a shared registry is fine in another one.
  EXPECT_NO_THROW(b.get_int("only.in.b", 1, 0, 9, "", "b"));
  EXPECT_FALSE(a.contains("only.in.b"));
  EXPECT_NO_THROW(a.get_double("only.in.b", 1, 0, 9, "", "a"));
  EXPECT_EQ(a.find("only.in.b")->type, tlm::ParamType::Double);
  EXPECT_EQ(b.find("only.in.b")->type, tlm::ParamType::Int);
}

// ---- Unknown keys -----------------------------------------------------------------------

ParamRegistry& declare_cell(ParamRegistry& reg) {
  spe_count(reg);
  reg.get_int("cell.spe.ls_size", 256, 16, 1024, "KiB", "local store (CBE handbook)");
  reg.get_time("cell.eib.latency", Time::ns(10), Time::ns(1), Time::us(1), "hop latency");
  reg.get_bool("mpbr.tiler.enable", true, "binning");
  return reg;
}

TEST(Params, UnknownKeySuggestsTheClosestName) {
  Config c = from_json("{\n  \"cell\": {\n    \"spe\": {\n      \"cuont\": 4}}}");
  ParamRegistry reg(c);
  declare_cell(reg);
  EXPECT_EQ(reg.unused_keys(c), std::vector<std::string>{"cell.spe.cuont"});
  EXPECT_EQ(config_error([&] { reg.check_unused(); }),
            "unknown parameter 'cell.spe.cuont' (scene.json:4:7); did you mean "
            "'cell.spe.count'?");
}

TEST(Params, UnknownKeyWithoutCloseNameListsTheGroup) {
  Config c;
  c.set_override("cell.spe.frequency=3");
  ParamRegistry reg(c);
  declare_cell(reg);
  std::string msg = config_error([&] { reg.check_unused(); });
  EXPECT_THAT(msg, HasSubstr("unknown parameter 'cell.spe.frequency' (command line --set "
                             "cell.spe.frequency=3)"));
  EXPECT_THAT(msg,
              HasSubstr("valid parameters under 'cell.spe': cell.spe.count, cell.spe.ls_size"));
  EXPECT_THAT(msg, Not(HasSubstr("did you mean")));
}

TEST(Params, UnknownTopLevelListsTheGroups) {
  Config c = from_json(R"({"gpu": {"cores": 4}})");
  ParamRegistry reg(c);
  declare_cell(reg);
  EXPECT_THAT(config_error([&] { reg.check_unused(); }),
              HasSubstr("unknown parameter 'gpu.cores' (scene.json:1:10); valid top-level "
                        "groups: cell, mpbr"));
}

TEST(Params, AllUnknownKeysAreReportedAtOnce) {
  Config c = from_json("{\"cell.spe.cuont\": 1,\n \"cell.eib.latncy\": \"1 ns\", \"zzz\": 0}");
  c.set_override("mpbr.tiler.enabel=1");
  ParamRegistry reg(c);
  declare_cell(reg);
  std::string msg = config_error([&] { reg.check_unused(); });
  EXPECT_THAT(msg, HasSubstr("4 unknown parameters"));
  EXPECT_THAT(msg, HasSubstr("'cell.spe.cuont' (scene.json:1:2); did you mean 'cell.spe.count'?"));
  EXPECT_THAT(msg,
              HasSubstr("'cell.eib.latncy' (scene.json:2:2); did you mean 'cell.eib.latency'?"));
  EXPECT_THAT(msg, HasSubstr("'mpbr.tiler.enabel' (command line --set mpbr.tiler.enabel=1); "
                             "did you mean 'mpbr.tiler.enable'?"));
  EXPECT_THAT(msg, HasSubstr("'zzz' (scene.json:2:29)"));
  EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 4);
}

TEST(Params, CheckUnusedPassesWhenEverythingIsDeclared) {
  Config c = from_json(R"({"cell": {"spe": {"count": 4}}})");
  ParamRegistry reg(c);
  declare_cell(reg);
  EXPECT_NO_THROW(reg.check_unused());
  EXPECT_NO_THROW(reg.check_unused(c));
}

TEST(EditDistance, CountsTranspositionsAsOneEdit) {
  EXPECT_EQ(tlm::edit_distance("count", "count"), 0u);
  EXPECT_EQ(tlm::edit_distance("cuont", "count"), 1u);
  EXPECT_EQ(tlm::edit_distance("cont", "count"), 1u);
  EXPECT_EQ(tlm::edit_distance("", "abc"), 3u);
  EXPECT_EQ(tlm::edit_distance("kitten", "sitting"), 3u);
}

// ---- Listing ----------------------------------------------------------------------------

TEST(Params, ListingByNameAndDeclarationOrder) {
  ParamRegistry reg;
  reg.get_int("z.last", 1, 0, 2, "", "z");
  reg.get_int("a.first", 1, 0, 2, "", "a");
  auto by_name = reg.params();
  auto by_decl = reg.params(ParamRegistry::Order::ByDeclaration);
  ASSERT_EQ(by_name.size(), 2u);
  EXPECT_EQ(by_name[0].name, "a.first");
  EXPECT_EQ(by_decl[0].name, "z.last");
  EXPECT_EQ(by_decl[1].order, 1u);
}

TEST(Params, ToJsonRoundTripsThroughConfig) {
  Config c;
  c.set_override("cell.eib.latency=2.5 ns");
  c.set_override("cell.spe.count=3");
  ParamRegistry reg(c);
  declare_cell(reg);
  reg.get_double("cell.util", 0.25, 0, 1, "", "target");
  reg.get_enum("cell.mode", "timed", {"functional", "timed"}, "fidelity");
  nlohmann::json j = reg.to_json();
  EXPECT_EQ(j, nlohmann::json::parse(R"({"cell.eib.latency": "2.5 ns", "cell.spe.count": 3,
      "cell.spe.ls_size": 256, "mpbr.tiler.enable": true, "cell.util": 0.25,
      "cell.mode": "timed"})"));

  Config again;
  again.load_json_text(j.dump(), "report.json");
  ParamRegistry reg2(again);
  declare_cell(reg2);
  reg2.get_double("cell.util", 0.25, 0, 1, "", "target");
  reg2.get_enum("cell.mode", "timed", {"functional", "timed"}, "fidelity");
  EXPECT_EQ(reg2.to_json(), j);
  EXPECT_NO_THROW(reg2.check_unused());
}

TEST(Params, TableShowsEveryColumn) {
  Config c;
  c.set_override("cell.spe.count=3");
  ParamRegistry reg(c);
  declare_cell(reg);
  reg.get_enum("cell.mode", "timed", {"functional", "timed"}, "fidelity level");
  std::string table = reg.format_table();
  EXPECT_THAT(table, HasSubstr("NAME"));
  EXPECT_THAT(table, HasSubstr("DESCRIPTION"));
  for (const char* name : {"cell.spe.count", "cell.spe.ls_size", "cell.eib.latency",
                           "mpbr.tiler.enable", "cell.mode"})
    EXPECT_THAT(table, HasSubstr(name));
  EXPECT_THAT(table, HasSubstr("functional|timed"));
  EXPECT_THAT(table, HasSubstr("[1 ns, 1 us]"));
  EXPECT_THAT(table, HasSubstr("SPEs in use (Cell BE: 8 per chip)"));
  EXPECT_THAT(table, HasSubstr("3*"));  // user-set value is marked
  EXPECT_THAT(table, HasSubstr("* set by the user"));
  // Columns are aligned: every row's VALUE column starts at the same offset.
  std::istringstream lines(table);
  std::string header, row;
  std::getline(lines, header);
  auto col = header.find("VALUE");
  while (std::getline(lines, row)) {
    if (row.rfind("cell.spe.count", 0) == 0) {
      EXPECT_EQ(row.substr(col, 2), "3*");
    }
  }
}

}  // namespace
