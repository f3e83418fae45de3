// Command-line reading shared by the apps (ego_controller, ego_dds_bridge): one flag at a time,
// values checked (a number that does not parse is an error, not 0), usage on stderr and exit 2.
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace egohumanoid {

class ArgReader {
 public:
  /// `usage_line`: the synopsis printed after "usage: " with every error.
  ArgReader(int argc, char** argv, std::string prog, std::string usage_line)
      : argc_(argc), argv_(argv), prog_(std::move(prog)), usage_(std::move(usage_line)) {}

  /// The next flag, or false when all are read. `-h`/`--help` prints the usage and exits 2.
  bool next() {
    if (++i_ >= argc_) return false;
    flag_ = argv_[i_];
    if (flag_ == "-h" || flag_ == "--help") fail("help");
    return true;
  }
  const std::string& flag() const { return flag_; }
  bool is(const char* name) const { return flag_ == name; }

  /// The current flag's value (the next argument).
  std::string value() {
    if (i_ + 1 >= argc_) fail(flag_ + " needs a value");
    return argv_[++i_];
  }
  /// The current flag's value as a finite number >= `min`.
  double number(double min = 0.0) {
    const std::string v = value();
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(x) || x < min) {
      char lo[32];
      std::snprintf(lo, sizeof lo, "%g", min);
      fail(flag_ + " needs a number >= " + lo + ", got '" + v + "'");
    }
    return x;
  }
  /// The current flag's value, one of `a` or `b`.
  std::string choice(const char* a, const char* b) {
    const std::string v = value();
    if (v != a && v != b) fail(flag_ + " must be '" + a + "' or '" + b + "', got '" + v + "'");
    return v;
  }
  [[noreturn]] void unknown() const { fail("unknown argument '" + flag_ + "'"); }
  [[noreturn]] void fail(const std::string& msg) const {
    std::fprintf(stderr, "%s: %s\nusage: %s %s\n", prog_.c_str(), msg.c_str(), prog_.c_str(), usage_.c_str());
    std::exit(2);
  }

 private:
  int argc_;
  char** argv_;
  std::string prog_, usage_;
  int i_ = 0;
  std::string flag_;
};

}  // namespace egohumanoid
