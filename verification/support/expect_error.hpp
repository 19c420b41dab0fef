#pragma once
// Test support: expects a call to throw a given exception type whose message names every one of
// a few parts (a file and line, a key, a valid range).
#include <gtest/gtest.h>

#include <exception>
#include <initializer_list>
#include <string>

#include "tlm/config.hpp"

namespace rtlm::testing {

template <class E, class F>
void expect_error(F&& f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "no exception";
  } catch (const E& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << " / " << p;
  }
}

// The message of the ConfigError f() throws; "(not a ConfigError) ..." for another exception,
// "(no error)" when it returns: for EXPECT_THAT(..., HasSubstr(...)) on the message.
template <class F>
std::string config_error_of(F&& f) {
  try {
    f();
  } catch (const tlm::ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("(not a ConfigError) ") + e.what();
  }
  return "(no error)";
}

}  // namespace rtlm::testing
