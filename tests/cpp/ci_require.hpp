#pragma once
// The CI rule of the C++ tests (as tests/conftest.py's for pytest): with CI=true a missing
// prerequisite (a generated model, a built file) fails the test instead of skipping it, so a broken
// set-up cannot give a green run. Outside CI it is a skip with the same message.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace egohumanoid::test {

inline bool in_ci() {
  const char* v = std::getenv("CI");
  if (v == nullptr) return false;
  const std::string s(v);
  return s == "true" || s == "1" || s == "yes" || s == "TRUE" || s == "True";
}

}  // namespace egohumanoid::test

// Skip the test (outside CI) or fail it (CI=true) when `cond` is false; `msg` says what is missing.
#define EGO_REQUIRE_OR_SKIP(cond, msg)                                    \
  do {                                                                    \
    if (!(cond)) {                                                        \
      if (::egohumanoid::test::in_ci()) {                                 \
        GTEST_FAIL() << "CI=true: a missing prerequisite fails: " << msg; \
      } else {                                                            \
        GTEST_SKIP() << msg;                                              \
      }                                                                   \
    }                                                                     \
  } while (0)
