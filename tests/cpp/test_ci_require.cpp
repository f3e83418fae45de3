// The CI rule of the C++ tests (ci_require.hpp): CI=true turns a missing prerequisite into a failure;
// outside CI it is a skip.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "ci_require.hpp"

namespace {

// Sets CI for one scope and restores what was there.
class ScopedCi {
 public:
  explicit ScopedCi(const char* value) {
    const char* old = std::getenv("CI");
    had_ = old != nullptr;
    if (had_) old_ = old;
    if (value != nullptr) {
      setenv("CI", value, 1);
    } else {
      unsetenv("CI");
    }
  }
  ~ScopedCi() {
    if (had_) {
      setenv("CI", old_.c_str(), 1);
    } else {
      unsetenv("CI");
    }
  }

 private:
  bool had_ = false;
  std::string old_;
};

void require_missing() { EGO_REQUIRE_OR_SKIP(false, "the thing is missing"); }
void require_present() { EGO_REQUIRE_OR_SKIP(true, "never shown"); }

}  // namespace

TEST(CiRequire, RecognisesCiValues) {
  for (const char* v : {"true", "1", "yes", "TRUE", "True"}) {
    ScopedCi ci(v);
    EXPECT_TRUE(egohumanoid::test::in_ci()) << v;
  }
  for (const char* v : {"", "false", "0", "no"}) {
    ScopedCi ci(v);
    EXPECT_FALSE(egohumanoid::test::in_ci()) << v;
  }
  ScopedCi ci(nullptr);
  EXPECT_FALSE(egohumanoid::test::in_ci());
}

TEST(CiRequire, MissingPrerequisiteFailsUnderCi) {
  ScopedCi ci("true");
  EXPECT_FATAL_FAILURE(require_missing(), "CI=true: a missing prerequisite fails: the thing is missing");
  require_present();  // a present prerequisite neither fails nor skips
}
