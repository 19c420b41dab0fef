// Hostile and mistaken inputs (issue 16): files that are not regular files, image headers that
// declare more than their file can hold, and the CLI's exit code 2 naming the key that pointed
// at the file. The CLI cases run under `timeout` (a hang fails the test instead of stalling
// CTest) and, where a header would make a loader allocate, under a 2 GB address-space limit.
#include <sys/stat.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <new>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scenes/image_io.hpp"
#include "tlm/config.hpp"
#include "tlm/input_file.hpp"
#include "verification/support/expect_error.hpp"
#include "verification/support/rtlm_cli.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using rtlm::testing::run_rtlm;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("rtlm-hostile-" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path make_fifo(const fs::path& p) {
  EXPECT_EQ(::mkfifo(p.c_str(), 0600), 0) << p;
  return p;
}

using rtlm::testing::config_error_of;

// PNG chunks need a correct CRC-32 (libpng rejects the header otherwise).
std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

std::string be32(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}

std::string chunk(const std::string& type, const std::string& data) {
  return be32(static_cast<std::uint32_t>(data.size())) + type + data + be32(crc32(type + data));
}

// A tiny PNG whose header declares width x height pixels (colour type 0 grey, 2 RGB) and
// whose data is a few bytes: nothing a decoder could fill the declared image from.
fs::path lying_png(const fs::path& p, std::uint32_t w, std::uint32_t h, int bit_depth, int colour_type) {
  std::string ihdr = be32(w) + be32(h);
  ihdr += static_cast<char>(bit_depth);
  ihdr += static_cast<char>(colour_type);
  ihdr += std::string(3, '\0');
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) +
                          chunk("IDAT", std::string("\x78\x9c\x03\x00\x00\x00\x00\x01", 8)) + chunk("IEND", "");
  std::ofstream(p, std::ios::binary) << png;
  return p;
}

}  // namespace

TEST(InputFile, RefusesWhatIsNotARegularFileWithoutOpeningIt) {
  const fs::path d = scratch("input");
  const fs::path fifo = make_fifo(d / "pipe");
  // Returns at once: stat(), never open() (opening a FIFO for reading blocks).
  EXPECT_THAT(config_error_of([&] { tlm::check_input_file(fifo, "tre.map.file"); }),
              AllOf(HasSubstr("tre.map.file: "), HasSubstr("pipe"), HasSubstr("FIFO")));
  EXPECT_THAT(config_error_of([&] { tlm::check_input_file(d, "--config"); }),
              AllOf(HasSubstr("--config: "), HasSubstr("a directory")));
  EXPECT_THAT(config_error_of([&] { tlm::check_input_file(d / "absent.json", "k"); }), HasSubstr("no such file"));
  EXPECT_THAT(config_error_of([&] { tlm::check_input_file("", "k"); }), HasSubstr("empty path"));
  EXPECT_THAT(config_error_of([&] { tlm::check_input_file("/dev/null", "k"); }), HasSubstr("character device"));
  std::ofstream(d / "ok.txt") << "12345";
  EXPECT_EQ(tlm::check_input_file(d / "ok.txt", "k"), 5u);
  EXPECT_EQ(tlm::read_text_file(d / "ok.txt", "k"), "12345");
  EXPECT_THAT(config_error_of([&] { tlm::read_text_file(d / "ok.txt", "keyframes", 4); }),
              AllOf(HasSubstr("keyframes: "), HasSubstr("5 bytes"), HasSubstr("limit for this file is 4 bytes")));
  // Outputs: absent or regular is fine, a FIFO is refused.
  EXPECT_NO_THROW(tlm::check_output_file(d / "new.json", "--out"));
  EXPECT_NO_THROW(tlm::check_output_file(d / "ok.txt", "--out"));
  EXPECT_THAT(config_error_of([&] { tlm::check_output_file(fifo, "--out"); }),
              AllOf(HasSubstr("--out: cannot write"), HasSubstr("FIFO")));
}

TEST(InputFile, LoadForKeyNamesTheKeyAndTheFileOnce) {
  EXPECT_EQ(config_error_of([] { tlm::load_for_key("mpbr.object.mesh", "a.obj", []() -> int { throw std::runtime_error("a.obj:3: bad face"); }); }),
            "mpbr.object.mesh = 'a.obj': a.obj:3: bad face");
  EXPECT_THAT(config_error_of([] { tlm::load_for_key("tre.map.file", "m.png", []() -> int { throw std::bad_alloc(); }); }),
              AllOf(HasSubstr("tre.map.file = 'm.png'"), HasSubstr("out of memory")));
  // A message that already names the key is not prefixed twice.
  EXPECT_EQ(config_error_of([] { tlm::load_for_key("k.x", "f", []() -> int { throw tlm::ConfigError("k.x: is not set"); }); }),
            "k.x: is not set");
  EXPECT_EQ(tlm::load_for_key("k", "f", [] { return 7; }), 7);
}

TEST(ImageHeader, APngCannotDeclareMoreThanItsBytesCanHold) {
  namespace sc = rtlm::scenes;
  // 100000 x 100000 16-bit grey in 74 bytes: 20 GB raw, deflate cannot expand that far.
  EXPECT_THAT(config_error_of([] { sc::check_image_header("h.png", "height image", "png", 100000, 100000, 1, 2, 74,
                                                   UINT64_MAX); }),
              AllOf(HasSubstr("height image 'h.png'"), HasSubstr("100000x100000"), HasSubstr("74-byte PNG")));
  // The same pixels, at a plausible size for the file: fine (the limit is the caller's).
  EXPECT_NO_THROW(sc::check_image_header("h.png", "height image", "png", 100000, 100000, 1, 2,
                                         std::uint64_t{30} << 20, UINT64_MAX));
  // Pixel limit, whatever the format; and the part held (a crop) is what counts when given.
  EXPECT_THAT(config_error_of([] { sc::check_image_header("b.exr", "background depth", "openexr", 60000, 60000, 1, 4,
                                                   std::uint64_t{1} << 30); }),
              AllOf(HasSubstr("background depth 'b.exr'"), HasSubstr("limit is 268435456 pixels")));
  EXPECT_NO_THROW(sc::check_image_header("b.exr", "crop", "openexr", 60000, 60000, 1, 4, std::uint64_t{1} << 30,
                                         sc::kMaxImagePixels, 1000 * 1000));
  EXPECT_THAT(config_error_of([] { sc::check_image_header("z.png", "image", "png", 0, 10, 1, 1, 100); }),
              HasSubstr("declares 0x10"));
}

TEST(ImageHeader, ReadImageRefusesALyingPngBeforeDecoding) {
  const fs::path d = scratch("readimage");
  lying_png(d / "big.png", 60000, 60000, 8, 2);
  EXPECT_THAT(config_error_of([&] { rtlm::scenes::read_image(d / "big.png"); }),
              AllOf(HasSubstr("big.png"), HasSubstr("60000x60000")));
  EXPECT_THAT(config_error_of([&] { rtlm::scenes::read_image(make_fifo(d / "p.png")); }), HasSubstr("FIFO"));
}

// ---- the rtlm command ------------------------------------------------------------------------

TEST(HostileCli, FifosAsInputsOrOutputsAreRefusedAtOnce) {
  const fs::path d = scratch("clififo");
  const std::string fifo = make_fifo(d / "pipe.json").string();
  const std::string guard = "timeout 60";
  struct Case {
    std::string args, key;
  };
  const std::vector<Case> cases{
      {"run example --config " + fifo, "config file"},
      {"run tre-default --frames 1 --set tre.path.kind=keyframes --set tre.path.keyframes_file=" + fifo,
       "tre.path.keyframes_file"},
      {"run tre-default --frames 1 --set tre.map.source=heightmap --set tre.map.file=" + fifo, "tre.map.file"},
      {"run example --calibration " + fifo, "--calibration"},
  };
  for (const Case& c : cases) {
    const auto r = run_rtlm(c.args + " --quiet --out " + (d / "o").string(), d, guard);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.err;
    EXPECT_THAT(r.err, AllOf(HasSubstr(c.key), HasSubstr("pipe.json"), HasSubstr("FIFO"))) << c.args;
  }
  // A FIFO where an output goes.
  fs::create_directories(d / "out");
  make_fifo(d / "out" / "trace.json");
  const auto r = run_rtlm("run example --trace perfetto --quiet --out " + (d / "out").string(), d, guard);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, AllOf(HasSubstr("trace.json"), HasSubstr("FIFO")));
}

TEST(HostileCli, TinyImagesWithHugeHeadersExitTwoInBoundedMemory) {
  const fs::path d = scratch("clipng");
  // The address-space cap makes an allocation from the header fail the test (it would be
  // std::bad_alloc, i.e. exit 2 with "out of memory", not the header message asserted here).
  // Not under ASan, which reserves terabytes of address space for its shadow memory.
#if defined(__SANITIZE_ADDRESS__)
  const std::string guard = "timeout 120";
#else
  const std::string guard = "timeout 120 prlimit --as=2000000000";
#endif
  const fs::path hm = lying_png(d / "hm.png", 100000, 100000, 16, 0);
  auto r = run_rtlm("run tre-default --frames 1 --quiet --set tre.map.source=heightmap --set tre.map.file=" +
                        hm.string() + " --out " + (d / "o1").string(),
                    d, guard);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, AllOf(HasSubstr("tre.map.file"), HasSubstr("hm.png"), HasSubstr("100000x100000")));

  const fs::path bg = lying_png(d / "bg.png", 640, 480, 8, 2);  // the right size, a lying body
  const fs::path big = lying_png(d / "huge.png", 60000, 60000, 8, 2);
  std::string maps;
  for (const char* k : {"albedo", "normal", "depth", "lighting"})
    maps += std::string(" --set mpbr.background.") + k + "=" + (std::string(k) == "depth" ? big : bg).string();
  r = run_rtlm("run mpbr-default --quiet --set mpbr.background.source=files" + maps + " --out " + (d / "o2").string(),
               d, guard);
  EXPECT_EQ(r.code, 2) << r.err;
  // The albedo is read first: it names its key; its data cannot be decoded (a bad file, exit 2).
  EXPECT_THAT(r.err, HasSubstr("mpbr.background.albedo = '"));
  // The 60000 x 60000 depth map, on its own key, is refused by its size before decoding.
  maps = "";
  for (const char* k : {"albedo", "normal", "depth", "lighting"})
    maps += std::string(" --set mpbr.background.") + k + "=" + big.string();
  r = run_rtlm("run mpbr-default --quiet --set mpbr.background.source=files" + maps + " --out " + (d / "o3").string(),
               d, guard);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, AllOf(HasSubstr("mpbr.background.albedo"), HasSubstr("60000x60000"), HasSubstr("expected 640x480")));
}

TEST(HostileCli, BadMeshAndWeightFilesExitTwoNamingTheKey) {
  const fs::path d = scratch("climesh");
  std::ofstream(d / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  auto r = run_rtlm("run mpbr-default --quiet --set mpbr.object.mesh=" + (d / "bad.obj").string() + " --out " +
                        (d / "o").string(),
                    d, "timeout 60");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, AllOf(HasSubstr("mpbr.object.mesh = '"), HasSubstr("bad.obj")));
  std::ofstream(d / "w.bin") << "not weights";
  r = run_rtlm("run mpbr-ir-rt --quiet --set mpbr.ir.weights=" + (d / "w.bin").string() + " --out " +
                   (d / "o").string(),
               d, "timeout 60");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_THAT(r.err, AllOf(HasSubstr("mpbr.ir.weights = '"), HasSubstr("w.bin")));
}

TEST(HostileCli, OptionMistakesGetPlainMessages) {
  const fs::path d = scratch("cliopts");
  auto r = run_rtlm("run example --out ''", d, "timeout 60");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--out: the output directory name is empty"));
  r = run_rtlm("run example --frames 0 --out " + (d / "o").string(), d, "timeout 60");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("not in range 1 to 2147483647"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("1797")));  // not the 309-digit double maximum
}

TEST(HostileCli, SigtermEndsTheRunLikeCtrlC) {
  // What batch schedulers, `timeout` and Dask send: a partial report naming the signal, valid
  // traces, exit 1. The signal goes once the trace is being written (trace.vcd.tmp: a trace
  // has its final name only when whole; rtlm's handlers are in place by then).
  const fs::path d = scratch("sigterm");
  const std::string run = std::string(RTLM_BINARY_DIR) + "/rtlm run example --frames 1000000 --trace vcd,perfetto " +
                          "--trace-window :50us --quiet --out " + d.string() + " 2>" + (d / "stderr.txt").string() +
                          " >/dev/null";
  const std::string vcd = (d / "trace.vcd.tmp").string();
  const std::string cmd = "sh -c '" + run + " & p=$!; i=0; while [ ! -e " + vcd +
                          " ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i+1)); done; sleep 0.2; kill -TERM $p; wait $p'";
  const int code = rtlm::testing::exit_code(std::system(cmd.c_str()));
  const std::string err = rtlm::testing::slurp(d / "stderr.txt");
  EXPECT_EQ(code, 1) << err;
  EXPECT_THAT(err, HasSubstr("interrupted (SIGTERM)"));
  const auto rep = rtlm::testing::read_json(d / "report.json");
  ASSERT_TRUE(rep.contains("interrupted")) << err;
  EXPECT_TRUE(rep["interrupted"].get<bool>());
  EXPECT_EQ(rep.value("interrupted_by", ""), "SIGTERM");
  EXPECT_LT(rep["frames"].get<int>(), 1000000);
  EXPECT_TRUE(nlohmann::json::accept(rtlm::testing::slurp(d / "trace.json")));
  EXPECT_TRUE(nlohmann::json::accept(rtlm::testing::slurp(d / "stats.json")));
  EXPECT_EQ(rep.value("interrupted_phase", ""), "simulation");
  for (const char* f : {"trace.vcd.tmp", "trace.json.tmp", "report.json.tmp"}) EXPECT_FALSE(fs::exists(d / f)) << f;
}

// At `functional` simulated time never advances (every step is a delta cycle): the stop is
// still seen, through the kernel's poll every 1024 delta cycles.
TEST(HostileCli, SigtermStopsAFunctionalRunWhoseTimeNeverAdvances) {
  const fs::path d = scratch("sigterm-functional");
  const std::string small =
      " --set tre.render.width=128 --set tre.render.height=72 --set tre.map.width=256 --set tre.map.height=256"
      " --set tre.render.visibility_steps=200 --set tre.shade.haze_steps=200 --set tre.path.margin=40"
      " --set tre.path.clearance=15 --set tre.path.speed=5";
  const std::string run = std::string(RTLM_BINARY_DIR) + "/rtlm run tre-default --fidelity functional " +
                          "--frames 2000000000 --quiet --out " + d.string() + small + " 2>" +
                          (d / "stderr.txt").string() + " >/dev/null";
  const std::string frame = (d / "frame_0002.png").string();
  const std::string cmd = "timeout -s KILL 120 sh -c '" + run + " & p=$!; i=0; while [ ! -e " + frame +
                          " ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i+1)); done; kill -TERM $p; wait $p'";
  const int code = rtlm::testing::exit_code(std::system(cmd.c_str()));
  const std::string err = rtlm::testing::slurp(d / "stderr.txt");
  EXPECT_EQ(code, 1) << err;
  EXPECT_THAT(err, HasSubstr("interrupted (SIGTERM) during simulation at 0 s"));
  const auto rep = rtlm::testing::read_json(d / "report.json");
  ASSERT_TRUE(rep.contains("interrupted")) << err;
  EXPECT_EQ(rep.value("interrupted_phase", ""), "simulation");
  EXPECT_GE(rep["frames"].get<int>(), 3);
}

// A signal while the scene is still being built (tre-benchmark generates a 7455 x 8005 map
// for seconds) ends the run there, not when the build is done: exit 1, report.json saying
// phase "build" and no frames, empty statistics, valid traces, and the message says so.
TEST(HostileCli, SigtermDuringTheSceneBuildEndsItThere) {
  const fs::path d = scratch("sigterm-build");
  const std::string run = std::string(RTLM_BINARY_DIR) + "/rtlm run tre-benchmark --frames 1 --fidelity functional " +
                          "--trace vcd,perfetto --quiet --out " + d.string() + " 2>" + (d / "stderr.txt").string() +
                          " >/dev/null";
  const std::string lock = (d / ".rtlm.lock").string();
  // The lock holds the pid once configuration is done (the handlers are installed before it).
  const std::string cmd = "sh -c '" + run + " & p=$!; i=0; while [ \"$(cat " + lock +
                          " 2>/dev/null)\" != \"$p\" ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i+1)); done; " +
                          "sleep 0.3; kill -TERM $p; wait $p'";
  const int code = rtlm::testing::exit_code(std::system(cmd.c_str()));
  const std::string err = rtlm::testing::slurp(d / "stderr.txt");
  EXPECT_EQ(code, 1) << err;
  EXPECT_THAT(err, HasSubstr("interrupted (SIGTERM) while building scene 'tre-benchmark'"));
  const auto rep = rtlm::testing::read_json(d / "report.json");
  ASSERT_TRUE(rep.contains("interrupted")) << err;
  EXPECT_TRUE(rep["interrupted"].get<bool>());
  EXPECT_EQ(rep.value("interrupted_phase", ""), "build");
  EXPECT_EQ(rep.value("interrupted_by", ""), "SIGTERM");
  EXPECT_EQ(rep["frames"].get<int>(), 0);
  EXPECT_EQ(rep["frames_requested"].get<int>(), 1);
  EXPECT_TRUE(rep["params"].contains("tre.map.width")) << rep["params"].dump().substr(0, 200);
  EXPECT_EQ(rtlm::testing::read_json(d / "stats.json"), nlohmann::json::object());
  EXPECT_TRUE(nlohmann::json::accept(rtlm::testing::slurp(d / "trace.json")));
  EXPECT_THAT(rtlm::testing::slurp(d / "trace.vcd"), HasSubstr("$enddefinitions"));
}

TEST(HostileCli, OneRunPerOutputDirectoryAndNoStaleFrames) {
  const fs::path d = scratch("outlock");
  const fs::path out = d / "out";
  fs::create_directories(out);
  // Frames from an earlier, longer run are removed (and said), other files are left alone.
  for (const char* f : {"frame_0007.png", "frame_0123.png"}) std::ofstream(out / f) << "old";
  std::ofstream(out / "notes.txt") << "mine";
  // Partial files of a run killed mid-write go too; a .tmp of the user's stays.
  for (const char* f : {"trace.vcd.tmp", "frame_0002.png.tmp", "mine.tmp"}) std::ofstream(out / f) << "half";
  auto r = run_rtlm("run example --frames 1 --quiet --out " + out.string(), d, "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("removed 2 frame_*.png left in"));
  EXPECT_THAT(r.err, HasSubstr("removed 2 partial file(s) (*.tmp) left in"));
  EXPECT_FALSE(fs::exists(out / "frame_0007.png"));
  EXPECT_FALSE(fs::exists(out / "trace.vcd.tmp"));
  EXPECT_FALSE(fs::exists(out / "frame_0002.png.tmp"));
  EXPECT_TRUE(fs::exists(out / "mine.tmp"));
  EXPECT_TRUE(fs::exists(out / "notes.txt"));
  EXPECT_FALSE(fs::exists(out / "report.json.tmp"));  // written aside and renamed
  EXPECT_TRUE(nlohmann::json::accept(rtlm::testing::slurp(out / "report.json")));
  // While a run holds the directory, a second one is refused, naming the holder's pid.
  const std::string run = std::string(RTLM_BINARY_DIR) + "/rtlm run example --frames 1000000 --quiet --out " +
                          out.string() + " 2>/dev/null >/dev/null";
  const std::string second = std::string(RTLM_BINARY_DIR) + "/rtlm run example --frames 1 --quiet --out " +
                             out.string() + " 2>" + (d / "second.txt").string();
  const std::string cmd = "sh -c '" + run + " & p=$!; i=0; while ! grep -qs . " + (out / ".rtlm.lock").string() +
                          " || [ \"$(cat " + (out / ".rtlm.lock").string() + ")\" != \"$p\" ]; do sleep 0.05; i=$((i+1)); " +
                          "[ $i -gt 1200 ] && break; done; " + second + "; rc=$?; kill -INT $p; wait $p; exit $rc'";
  const int code = rtlm::testing::exit_code(std::system(cmd.c_str()));
  const std::string err = rtlm::testing::slurp(d / "second.txt");
  EXPECT_EQ(code, 2) << err;
  EXPECT_THAT(err, AllOf(HasSubstr("is in use by another rtlm run"), HasSubstr(".rtlm.lock")));
  // After the holder has gone, the directory is free again.
  r = run_rtlm("run example --frames 1 --quiet --out " + out.string(), d, "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
}

TEST(HostileCli, MessagesNameTheFileAndLineAndDoNotEchoHugeValues) {
  const fs::path d = scratch("climsg");
  std::ofstream(d / "overflow.json") << "{\n  \"example\": {\"generators\": 1e400}\n}\n";
  auto r = run_rtlm("run example --quiet --config " + (d / "overflow.json").string() + " --out " + (d / "o").string(),
                    d, "timeout 60");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, AllOf(HasSubstr("overflow.json:2:"), HasSubstr("number overflow parsing '1e400'")));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("[json.exception")));
  // A 1 MB value and a 1 MB key: the message stays short.
  const std::string huge(1'000'000, 'x');
  std::ofstream(d / "value.json") << "{\"example\": {\"memory\": {\"latency\": \"" << huge << "\"}}}";
  std::ofstream(d / "key.json") << "{\"" << huge << "\": 1}";
  for (const char* f : {"value.json", "key.json"}) {
    r = run_rtlm("run example --quiet --config " + (d / f).string() + " --out " + (d / "o").string(), d, "timeout 60");
    EXPECT_EQ(r.code, 2) << f;
    EXPECT_LT(r.err.size(), 1000u) << f;
    EXPECT_THAT(r.err, AllOf(HasSubstr(f), HasSubstr("xxx...(100000"), HasSubstr(" chars)"))) << r.err.substr(0, 300);
  }
  // Scientific notation is a number with a unit like any other.
  r = run_rtlm("run example --quiet --set 'example.memory.latency=1e1 ns' --out " + (d / "o").string(), d, "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(rtlm::testing::read_json(d / "o" / "report.json")["params"].value("example.memory.latency", ""), "10 ns");
}

TEST(HostileCli, TracesThatMatchNothingAreSaid) {
  const fs::path d = scratch("clitrace");
  auto r = run_rtlm("run example --quiet --trace vcd,perfetto --trace-filter 'nomatch*' --out " + (d / "o").string(), d,
                    "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, AllOf(HasSubstr("warning: trace.vcd has no signals"), HasSubstr("warning: trace.json has no events"),
                           HasSubstr("'nomatch*'")));
  r = run_rtlm("run example --quiet --trace vcd,perfetto --out " + (d / "o").string(), d, "timeout 60");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("warning")));
}
