// The clocks: WallClock paces with absolute deadlines, ExternalClock never goes backwards and
// wakes its waiter, SimClockGate's jump rule (rejected and counted unless 3 ticks confirm), and
// the real-time requests (reported, never assumed).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include <sys/mman.h>

#include <fstream>
#include <string>

#include "loop/clock.hpp"
#include "loop/realtime.hpp"
#include "loop/sim_clock_gate.hpp"

using namespace egohumanoid;
using V = SimClockGate::Verdict;

TEST(WallClock, WaitUntilReturnsAtOrAfterTheDeadlineAndTimeIsMonotonic) {
  WallClock c;
  const int64_t t0 = c.now_us();
  int64_t prev = t0;
  for (int i = 1; i <= 5; ++i) {
    const int64_t d = t0 + i * 2000;
    ASSERT_TRUE(c.wait_until(d));
    const int64_t now = c.now_us();
    EXPECT_GE(now, d) << "woke before the deadline";
    EXPECT_GE(now, prev);
    prev = now;
  }
  EXPECT_TRUE(c.wait_until(t0)) << "a past deadline returns at once";
  c.stop();
  EXPECT_FALSE(c.wait_until(c.now_us() + 1000)) << "stopped";
}

TEST(ExternalClock, StartsUnsetNeverGoesBackwardsAndWakesItsWaiter) {
  ExternalClock c;
  EXPECT_FALSE(c.started());
  EXPECT_TRUE(c.set(1000));
  EXPECT_TRUE(c.started());
  EXPECT_FALSE(c.set(999)) << "backwards";
  EXPECT_EQ(c.now_us(), 1000);
  EXPECT_TRUE(c.set(1000)) << "the same time again is fine";
  EXPECT_TRUE(c.wait_until(1000));
  std::atomic<int> phase{0};
  std::thread waiter([&] { phase = c.wait_until(5000) ? 1 : -1; });
  c.set(3000);
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(phase.load(), 0) << "woke before its deadline";
  c.set(5000);
  waiter.join();
  EXPECT_EQ(phase.load(), 1);
  std::thread stopped([&] { phase = c.wait_until(1'000'000) ? 1 : -1; });
  c.stop();
  stopped.join();
  EXPECT_EQ(phase.load(), -1) << "stop() wakes a waiter with false";
}

TEST(SimClockGate, AJumpAheadIsRejectedUnlessThreeConsecutiveTicksConfirmIt) {
  ExternalClock c;
  SimClockGate g(c, 50'000);
  EXPECT_EQ(g.offer(0), V::kAccepted) << "the first tick sets the clock whatever it is";
  EXPECT_EQ(g.offer(2000), V::kAccepted);
  EXPECT_EQ(g.offer(52'000), V::kAccepted) << "exactly max_jump ahead is not a jump";
  // One stray tick 10 s ahead: rejected; the next normal tick is accepted and cancels it.
  EXPECT_EQ(g.offer(10'000'000), V::kJumpUnconfirmed);
  EXPECT_EQ(c.now_us(), 52'000);
  EXPECT_EQ(g.offer(54'000), V::kAccepted);
  EXPECT_EQ(g.offer(10'002'000), V::kJumpUnconfirmed) << "a new jump starts counting again";
  EXPECT_EQ(g.offer(56'000), V::kAccepted);
  // A restarted simulator: three ticks in a row from the new base; the third is accepted.
  EXPECT_EQ(g.offer(20'000'000), V::kJumpUnconfirmed);
  EXPECT_EQ(g.offer(20'002'000), V::kJumpUnconfirmed);
  EXPECT_EQ(c.now_us(), 56'000);
  EXPECT_EQ(g.offer(20'004'000), V::kAccepted);
  EXPECT_EQ(c.now_us(), 20'004'000);
  EXPECT_EQ(g.offer(20'006'000), V::kAccepted);
}

TEST(SimClockGate, JumpTicksThatDoNotFollowEachOtherDoNotConfirm) {
  ExternalClock c;
  SimClockGate g(c, 50'000);
  ASSERT_EQ(g.offer(1000), V::kAccepted);
  EXPECT_EQ(g.offer(5'000'000), V::kJumpUnconfirmed);
  EXPECT_EQ(g.offer(9'000'000), V::kJumpUnconfirmed) << "4 s after the previous jump tick: a new jump";
  EXPECT_EQ(g.offer(8'999'000), V::kJumpUnconfirmed) << "going back within the pending jump: starts over";
  EXPECT_EQ(g.offer(9'001'000), V::kJumpUnconfirmed);
  EXPECT_EQ(g.offer(9'003'000), V::kAccepted);
}

TEST(SimClockGate, BackwardsTicksAreRejected) {
  ExternalClock c;
  SimClockGate g(c, 50'000);
  EXPECT_EQ(g.offer(-5), V::kBackwards) << "negative time";
  ASSERT_EQ(g.offer(10'000), V::kAccepted);
  EXPECT_EQ(g.offer(8000), V::kBackwards);
  EXPECT_EQ(c.now_us(), 10'000);
}

// lock_memory(): either the memory is really locked (VmLck in /proc/self/status) or the refusal
// says what to change; request_fifo() likewise.
TEST(Realtime, LockMemoryLocksOrSaysWhy) {
  const RealtimeResult r = lock_memory(64 * 1024, 1024 * 1024);
  std::ifstream f("/proc/self/status");
  long locked_kb = -1;
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmLck:", 0) == 0) locked_kb = std::atol(line.c_str() + 6);
  if (r.ok) {
    EXPECT_GT(locked_kb, 1000) << r.what;
    EXPECT_NE(r.what.find("memory locked"), std::string::npos) << r.what;
    munlockall();
  } else {
    EXPECT_NE(r.what.find("ulimit -l"), std::string::npos) << "a refusal names the remedy: " << r.what;
  }
  EXPECT_FALSE(request_fifo(0).ok);
  EXPECT_EQ(request_fifo(0).what, "not requested");
}
