#pragma once
// Test support: expects a call to throw a given exception type whose message names every one of
// a few parts (a file and line, a key, a valid range).
#include <gtest/gtest.h>

#include <initializer_list>
#include <string>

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

}  // namespace rtlm::testing
