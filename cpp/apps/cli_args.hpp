// Command-line reading shared by the apps (ego_controller, ego_dds_bridge): one flag at a time,
// values checked (a number that does not parse is an error, not 0), usage on stderr and exit 2;
// the flags both apps take are read by read_common().
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

#include "egohumanoid/channels_generated.hpp"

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

// The flags of both programs on the LCM bus, with their defaults.
struct CommonArgs {
  std::string config;                      // --config PATH (each program's own default)
  std::string lcm_url{channels::kLcmUrl};  // --lcm-url URL (config/channels.yaml)
  std::string suffix;                      // --channel-suffix S, appended to every LCM channel name
  bool sim_clock = false;                  // --clock wall|sim (sim: lock-step with a simulator's clock)
  double duration_s = 0;                   // --duration-s S [s]; 0: until signalled
  bool quiet = false;                      // --quiet
};
// Their synopsis, the start of each program's usage line.
inline constexpr const char* kCommonUsage =
    "[--config PATH] [--lcm-url URL] [--channel-suffix S] [--clock wall|sim] [--duration-s S] [--quiet]";

// Reads the current flag of `r` into `a` when it is one of the common flags; false when it is not.
inline bool read_common(ArgReader& r, CommonArgs& a) {
  if (r.is("--config")) a.config = r.value();
  else if (r.is("--lcm-url")) a.lcm_url = r.value();
  else if (r.is("--channel-suffix")) a.suffix = r.value();
  else if (r.is("--clock")) a.sim_clock = r.choice("wall", "sim") == "sim";
  else if (r.is("--duration-s")) a.duration_s = r.number();
  else if (r.is("--quiet")) a.quiet = true;
  else return false;
  return true;
}

}  // namespace egohumanoid
