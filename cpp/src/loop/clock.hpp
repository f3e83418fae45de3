#pragma once
// Injected clocks for the control loop. Timestamps are int64 microseconds on the run's clock base:
// the wall clock (CLOCK_REALTIME, shared with the policy and the robot through the host or PTP) or
// the simulator's clock (EGO_SIM_CLOCK messages) in lock-step. Pacing of the wall clock uses
// absolute deadlines on CLOCK_MONOTONIC, so wall-clock adjustments never stretch or squash a cycle.

#include <atomic>
#include <cstdint>

namespace egohumanoid {

class Clock {
 public:
  virtual ~Clock() = default;
  // Current time [us] on the clock base. Any thread.
  virtual int64_t now_us() const = 0;
  // Block the calling (control) thread until now_us() >= deadline_us or stop() was called.
  // Returns false when stopped.
  virtual bool wait_until(int64_t deadline_us) = 0;
  // Wake any waiter and make further waits return false. Any thread.
  virtual void stop() = 0;
  // True when the clock is driven from outside (simulator lock-step).
  virtual bool external() const = 0;
  // False until the clock has a time (an external clock before its first tick).
  virtual bool started() const { return true; }
};

// Wall clock. now_us() reads CLOCK_REALTIME; wait_until() sleeps with clock_nanosleep(TIMER_ABSTIME)
// on CLOCK_MONOTONIC using the offset between the two taken at construction.
class WallClock final : public Clock {
 public:
  WallClock();
  int64_t now_us() const override;
  bool wait_until(int64_t deadline_us) override;
  void stop() override { stopped_.store(true); }
  bool external() const override { return false; }

 private:
  int64_t realtime_minus_monotonic_us_;
  std::atomic<bool> stopped_{false};
};

// Clock set from outside (the LCM receive thread, on each EGO_SIM_CLOCK message). Time never goes
// backwards: set() with an older time is ignored and returns false.
class ExternalClock final : public Clock {
 public:
  int64_t now_us() const override { return t_us_.load(std::memory_order_acquire); }
  bool set(int64_t t_us);
  bool wait_until(int64_t deadline_us) override;
  void stop() override;
  bool external() const override { return true; }
  bool started() const override { return now_us() >= 0; }

 private:
  std::atomic<int64_t> t_us_{-1};
  std::atomic<bool> stopped_{false};
};

// Monotonic time [us] for measuring durations (cycle time, latencies).
int64_t monotonic_us();

}  // namespace egohumanoid
