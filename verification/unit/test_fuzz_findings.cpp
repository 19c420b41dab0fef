// Each fault the fuzz targets found (verification/fuzz, docs/reliability.md "Fuzzing"), as a
// unit test of the release build: the input's class, not only the fuzzer's reproducer (which
// verification/fuzz/regressions/ replays in the fuzz build).
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scenes/image_io.hpp"
#include "tlm/config.hpp"
#include "tlm/input_file.hpp"
#include "verification/support/expect_error.hpp"

namespace {

using ::testing::HasSubstr;

using rtlm::testing::config_error_of;

// fuzz_config, regressions/config/set_value_invalid_utf8: `--set fuzz.frames=214z\xb759705` made
// the int parser's message (json::dump of the value) throw nlohmann's type_error 316, which the
// CLI reported as "cannot build scene" (exit 1) with raw json.exception text; a string value
// would also have made report.json's parameters throw. Now every raw byte sequence that is not
// UTF-8 is refused where it enters the Config.
TEST(FuzzFindings, SetValuesThatAreNotUtf8AreConfigErrors) {
  for (const std::string& bad : {std::string("k.n=214z\xb7" "59705"), std::string("k.s=\xff"),
                                std::string("k.s=\xc3"),                  // truncated sequence
                                std::string("k.s=\xc0\xaf"),              // overlong '/'
                                std::string("k.s=\xed\xa0\x80"),          // a surrogate
                                std::string("k.s=\xf4\x90\x80\x80")}) {  // above U+10FFFF
    tlm::Config c;
    EXPECT_THAT(config_error_of([&] { c.set_override(bad); }), HasSubstr("not valid UTF-8")) << bad;
    EXPECT_TRUE(c.empty());
  }
  tlm::Config c;
  EXPECT_THAT(config_error_of([&] { c.set("k.s", std::string("a\xfe")); }), HasSubstr("not valid UTF-8"));
  // Valid UTF-8 of every length is kept as it is.
  c.set_override("k.s=gr\xc3\xbc\xc3\x9f \xe2\x82\xac \xf0\x9f\x98\x80");
  tlm::ParamRegistry reg(c);
  EXPECT_EQ(reg.get_string("k.s", "", "a string"), "gr\xc3\xbc\xc3\x9f \xe2\x82\xac \xf0\x9f\x98\x80");
  EXPECT_NO_THROW((void)reg.to_json().dump());
}

// The same --set, valid UTF-8 but not a number: a ConfigError naming the key, never a json
// exception.
TEST(FuzzFindings, BadNumbersInSetAreConfigErrorsNamingTheKey) {
  tlm::Config c;
  c.set_override("k.n=214z\xc2\xb7" "59705");
  tlm::ParamRegistry reg(c);
  EXPECT_THAT(config_error_of([&] { reg.get_int("k.n", 1, 1, 8, "", "an int"); }), HasSubstr("k.n"));
}

// fuzz_image and fuzz_heightmap, regressions/{image,heightmap}/png_chunk_length_*: a PNG
// whose tEXt chunk declared 1.9 GB made libpng (inside OpenImageIO's open, before any header
// check) allocate 1.9 GB. Every chunk must now fit in the file; a well-formed PNG still reads.
TEST(FuzzFindings, APngChunkLongerThanTheFileIsRefusedBeforeOpening) {
  namespace fs = std::filesystem;
  const fs::path d = fs::path(RTLM_BINARY_DIR) / "test-scratch" / "fuzz_findings";
  fs::create_directories(d);
  rtlm::scenes::Image img(3, 2, 0.5f, 0.25f, 1.0f);
  rtlm::scenes::write_png(d / "ok.png", img);
  EXPECT_EQ(rtlm::scenes::read_image(d / "ok.png").width, 3);
  const std::string png = tlm::read_text_file(d / "ok.png", "test");
  // After the signature and IHDR (8 + 25 bytes): a tEXt chunk declaring 0x7600_0000 bytes.
  const std::string lying = png.substr(0, 33) + std::string("\x76\x00\x00\x00tEXtabc", 11);
  std::ofstream(d / "lying.png", std::ios::binary) << lying;
  try {
    rtlm::scenes::read_image(d / "lying.png");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("PNG chunk 'tEXt' at byte 33 declares 1979711488 bytes"));
  }
  // Not a PNG: the walk leaves it to OpenImageIO.
  EXPECT_NO_THROW(rtlm::scenes::check_image_chunks(d / "x", "role", 0));
}

}  // namespace
