#include "loop/control_loop.hpp"

#include <algorithm>
#include <cmath>

namespace egohumanoid {

LoopTiming LoopTiming::from_config(const ControllerConfig& c, double duration_s) {
  LoopTiming t;
  t.period_us = static_cast<int64_t>(std::llround(1e6 / c.rate_hz));
  t.status_period_us = static_cast<int64_t>(std::llround(1e6 / c.status_rate_hz));
  t.max_clock_jump_us = static_cast<int64_t>(c.max_clock_jump_ms * 1000.0);
  t.duration_us = duration_s > 0 ? static_cast<int64_t>(duration_s * 1e6) : 0;
  return t;
}

void LatencyHistogram::add(int64_t us) noexcept {
  ++bins_[std::clamp<int64_t>(us, 0, kMax)];
  ++n_;
}

double LatencyHistogram::percentile(double p) const noexcept {
  if (n_ == 0) return -1.0;
  const auto target = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(p * static_cast<double>(n_))));
  int64_t acc = 0;
  for (int i = 0; i <= kMax; ++i) {
    acc += bins_[i];
    if (acc >= target) return static_cast<double>(i) + 1.0;
  }
  return static_cast<double>(kMax) + 1.0;
}

ControlLoop::ControlLoop(Controller& ctl, LoopLinks& links, Clock& clock, const LoopTiming& timing, Timer timer)
    : ctl_(ctl), links_(links), clock_(clock), timing_(timing), timer_(timer) {}

bool ControlLoop::clock_ready() const noexcept { return clock_.started(); }

void ControlLoop::note_errors() noexcept {
  const int64_t n = ctl_.error_count();
  if (n != errors_seen_) {
    error_seq_ = links_.next_error_seq(n - errors_seen_);
    errors_seen_ = n;
  }
}

void ControlLoop::push_status(int64_t t) noexcept {
  note_errors();
  StatusSnapshot s = ctl_.status(t);
  s.error_seq = error_seq_;
  s.chunk_pickup_p50_us = pickup_.percentile(0.5);
  s.chunk_pickup_p99_us = pickup_.percentile(0.99);
  if (!links_.status_out.try_push(s)) links_.output_drops.fetch_add(1, std::memory_order_relaxed);
}

void ControlLoop::announce() noexcept {
  push_status(0);
  links_.notify();
}

void ControlLoop::finish() noexcept {
  push_status(clock_.now_us());
  links_.notify();
}

bool ControlLoop::run_once() noexcept {
  const int64_t P = timing_.period_us;
  if (!begun_) {
    if (!clock_.started()) return false;
    const int64_t now = clock_.now_us();
    if (now > INT64_MAX - 2 * P) return false;  // a stopped external clock reads INT64_MAX
    // Wall: the next multiple of the period. Sim: the simulator's time, rounded up to a period.
    t_next_ = clock_.external() ? (now + P - 1) / P * P : (now / P + 1) * P;
    t_end_ = timing_.duration_us > 0 ? t_next_ + timing_.duration_us : INT64_MAX;
    t_status_ = t_next_;
    begun_ = true;
  }
  if (t_next_ > t_end_) return false;
  if (!clock_.wait_until(t_next_)) return false;
  const int64_t t = t_next_;
  const int64_t t0 = timer_();
  while (links_.states.try_pop(st_)) ctl_.on_robot_state(st_);
  while (links_.operator_commands.try_pop(op_)) ctl_.on_operator(op_, t);
  if (const ChunkMessage* c = links_.chunks.take()) {
    pickup_.add(t0 - c->handoff_mono_us);
    ctl_.on_chunk(*c, t);
  }
  bool pushed = false;
  if (ctl_.step(t, jc_, lc_)) {
    if (!links_.loco_out.try_push(lc_)) links_.output_drops.fetch_add(1, std::memory_order_relaxed);
    if (!links_.joint_out.try_push(jc_)) links_.output_drops.fetch_add(1, std::memory_order_relaxed);
    pushed = true;
  }
  if (t >= t_status_) {
    push_status(t);
    t_status_ += timing_.status_period_us;
    if (t_status_ <= t) t_status_ = t + timing_.status_period_us;  // after a time-base jump
    pushed = true;
  } else {
    note_errors();
  }
  if (pushed) links_.notify();
  ++cycles_;
  const int64_t dt = timer_() - t0;
  t_next_ += P;
  bool overrun = false;
  const int64_t now = clock_.now_us();
  if (clock_.external()) {
    if (now - t_next_ > timing_.max_clock_jump_us) {
      t_next_ = now / P * P;
      ++rebases_;
    }
  } else if (now > t_next_) {  // missed one or more deadlines: count once, skip to the next future one
    overrun = true;
    t_next_ += (now - t_next_) / P * P + P;
  }
  ctl_.record_cycle(static_cast<double>(dt), overrun);
  return true;
}

}  // namespace egohumanoid
