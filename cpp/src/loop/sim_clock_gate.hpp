#pragma once
// SimClockGate: decides which simulator clock ticks (EGO_SIM_CLOCK) may move the controller's
// ExternalClock. A tick further ahead than max_jump_us is rejected (one stray or forged message
// must not move the clock) unless kConfirmations consecutive ticks, each advancing by at most
// max_jump_us from the previous one, confirm the new time base (a restarted simulator); the last
// of them is accepted. A tick older than the clock is rejected (time never goes backwards).
// Thread: the one thread that receives clock ticks.

#include <cstdint>

#include "loop/clock.hpp"

namespace egohumanoid {

class SimClockGate {
 public:
  static constexpr int kConfirmations = 3;
  enum class Verdict { kAccepted, kJumpUnconfirmed, kBackwards };

  SimClockGate(ExternalClock& clock, int64_t max_jump_us) noexcept : clock_(clock), max_jump_us_(max_jump_us) {}

  // Offer a tick [us]; it sets the clock when accepted.
  Verdict offer(int64_t t_us) noexcept;
  int64_t max_jump_us() const noexcept { return max_jump_us_; }

 private:
  ExternalClock& clock_;
  int64_t max_jump_us_;
  int64_t jump_last_us_ = -1;  // the newest tick of a pending jump
  int jump_count_ = 0;         // consecutive ticks of the pending jump
};

}  // namespace egohumanoid
