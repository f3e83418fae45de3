#include "loop/clock.hpp"

#include <time.h>

#include <cerrno>
#include <cstdint>

namespace egohumanoid {
namespace {
int64_t read_us(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}
}  // namespace

int64_t monotonic_us() { return read_us(CLOCK_MONOTONIC); }

WallClock::WallClock() : realtime_minus_monotonic_us_(read_us(CLOCK_REALTIME) - read_us(CLOCK_MONOTONIC)) {}

int64_t WallClock::now_us() const { return read_us(CLOCK_MONOTONIC) + realtime_minus_monotonic_us_; }

bool WallClock::wait_until(int64_t deadline_us) {
  const int64_t mono = deadline_us - realtime_minus_monotonic_us_;
  timespec ts{};
  ts.tv_sec = mono / 1000000;
  ts.tv_nsec = (mono % 1000000) * 1000;
  while (!stopped_.load(std::memory_order_relaxed)) {
    const int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    if (rc == 0) return !stopped_.load(std::memory_order_relaxed);
    if (rc != EINTR) return false;
  }
  return false;
}

bool ExternalClock::set(int64_t t_us) {
  int64_t cur = t_us_.load(std::memory_order_relaxed);
  if (t_us < cur) return false;
  t_us_.store(t_us, std::memory_order_release);
  t_us_.notify_all();
  return true;
}

bool ExternalClock::wait_until(int64_t deadline_us) {
  for (;;) {
    if (stopped_.load(std::memory_order_acquire)) return false;
    const int64_t cur = t_us_.load(std::memory_order_acquire);
    if (cur >= deadline_us) return true;
    t_us_.wait(cur, std::memory_order_acquire);
  }
}

void ExternalClock::stop() {
  stopped_.store(true, std::memory_order_release);
  // Change the value so a waiter blocked in wait() wakes and sees stopped_.
  t_us_.store(INT64_MAX, std::memory_order_release);
  t_us_.notify_all();
}

}  // namespace egohumanoid
