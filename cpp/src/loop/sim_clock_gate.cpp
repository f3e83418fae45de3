#include "loop/sim_clock_gate.hpp"

namespace egohumanoid {

SimClockGate::Verdict SimClockGate::offer(int64_t t) noexcept {
  const int64_t cur = clock_.now_us();
  if (t >= 0 && clock_.started() && t > cur + max_jump_us_) {
    // A jump ahead: accept it only once kConfirmations ticks in a row advance from it.
    const bool continues = jump_count_ > 0 && t >= jump_last_us_ && t - jump_last_us_ <= max_jump_us_;
    jump_count_ = continues ? jump_count_ + 1 : 1;
    jump_last_us_ = t;
    if (jump_count_ < kConfirmations) return Verdict::kJumpUnconfirmed;
  }
  jump_count_ = 0;
  if (t < 0 || !clock_.set(t)) return Verdict::kBackwards;
  return Verdict::kAccepted;
}

}  // namespace egohumanoid
