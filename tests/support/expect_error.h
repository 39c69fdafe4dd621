#pragma once
// gtest helper shared by the unit tests: f() must throw jampack::Error whose message contains
// `needle` (the message is what a user reads, so tests pin the words that matter).
#include "jampack/core/error.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace jampack::testing_support {

inline void ExpectThrowWith(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected an Error mentioning '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

}  // namespace jampack::testing_support
