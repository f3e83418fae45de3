#pragma once
// ControlLoop: the controller's fixed-rate loop around Controller, with time injected (a Clock for
// deadlines and command stamps, a timer for cycle durations), so tests drive it with a fake clock
// and a simulator drives it in lock-step. The executable (cpp/apps/ego_controller.cpp) only parses
// arguments, builds it and calls run_once() until it returns false.
//
// Each cycle at deadline t [us, the clock's base]:
//   1. wait until the clock reaches t (wall: absolute sleep; sim: the simulator's tick)
//   2. hand the inputs of LoopLinks to the controller: robot states, operator commands, the
//      newest chunk (latest-wins mailbox), then Controller::step(t) -> joint + locomotion command
//   3. a status snapshot every status period; notify the publisher when anything was pushed
//   4. the next deadline:
//      wall   t + period; when the clock is already past it (the cycle or the wait overran),
//             one overrun is counted and the loop skips to the next future multiple of the
//             period (no burst of catch-up cycles)
//      sim    t + period; when the simulator's clock is more than max_clock_jump_us past it (a
//             confirmed jump of its time base, see SimClockGate), the loop continues from the
//             clock's current period instead of replaying every cycle in between
// Thread: one thread (the control thread) calls everything but stop(); no allocation, locks or
// exceptions after construction.

#include <cstdint>

#include "loop/clock.hpp"
#include "loop/controller.hpp"
#include "loop/loop_links.hpp"

namespace egohumanoid {

struct LoopTiming {
  int64_t period_us = 2000;           // control period [us]
  int64_t status_period_us = 20000;   // status snapshot period [us]
  int64_t max_clock_jump_us = 50000;  // sim clock only: a larger gap to the clock re-bases the loop [us]
  int64_t duration_us = 0;            // stop after this long from the first deadline [us] (0: never)
  static LoopTiming from_config(const ControllerConfig& c, double duration_s = 0);
};

// A histogram of latencies with 1 us bins up to kMax [us] (the last bin holds everything above),
// for percentiles without allocation.
class LatencyHistogram {
 public:
  static constexpr int kMax = 5000;
  void add(int64_t us) noexcept;
  // p in [0, 1]: the upper edge of the bin holding that fraction [us]; -1 when empty.
  double percentile(double p) const noexcept;
  int64_t count() const noexcept { return n_; }

 private:
  int64_t bins_[kMax + 1] = {0};
  int64_t n_ = 0;
};

class ControlLoop {
 public:
  using Timer = int64_t (*)();  // monotonic time [us] for cycle durations

  ControlLoop(Controller& ctl, LoopLinks& links, Clock& clock, const LoopTiming& timing, Timer timer = &monotonic_us);

  // Publish one status snapshot now (before the first tick of an external clock, so a lock-step
  // simulator knows the controller is up).
  void announce() noexcept;
  // Whether the clock can pace the loop (an external clock only after its first tick).
  bool clock_ready() const noexcept;
  // Wait for the next deadline and run that cycle. False when the clock was stopped or the
  // duration is over (the cycle did not run). The first call takes the first deadline: the
  // next multiple of the period (wall) or the simulator's current time rounded up.
  bool run_once() noexcept;
  // A final status snapshot (on the way out).
  void finish() noexcept;

  int64_t next_deadline_us() const noexcept { return t_next_; }
  int64_t cycles_run() const noexcept { return cycles_; }
  int64_t rebases() const noexcept { return rebases_; }  // sim time-base jumps followed
  const LatencyHistogram& chunk_pickup() const noexcept { return pickup_; }

 private:
  void push_status(int64_t t) noexcept;
  void note_errors() noexcept;

  Controller& ctl_;
  LoopLinks& links_;
  Clock& clock_;
  LoopTiming timing_;
  Timer timer_;
  bool begun_ = false;
  int64_t t_next_ = 0, t_end_ = INT64_MAX, t_status_ = 0;
  int64_t cycles_ = 0, rebases_ = 0;
  int64_t errors_seen_ = 0, error_seq_ = 0;
  LatencyHistogram pickup_;
  RobotState st_{};
  OperatorCommand op_{};
  JointCommand jc_{};
  LocoCommand lc_{};
};

}  // namespace egohumanoid
