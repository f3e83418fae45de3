// ControlLoop under a fake clock: deadlines, overruns and catch-up, lock-step waits on the
// simulator's clock, time-base jumps, latest-wins chunk pickup, error numbering, and no
// allocation per cycle.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

#include "alloc_counter.hpp"
#include "egohumanoid/robot_model.hpp"
#include "loop/control_loop.hpp"
#include "loop/controller_config.hpp"
#include "test_chunks.hpp"

using namespace egohumanoid;

namespace {

constexpr int64_t kP = 2000;  // 500 Hz [us]

const RobotModel& model() {
  static const RobotModel m = RobotModel::from_urdf_file(resolve_repo_path("models/g1/g1_29dof_dex3.urdf"));
  return m;
}

// A wall-like clock the test moves: wait_until() jumps to the deadline when it is ahead (the
// sleep), returns at once when the clock is already past it (a late wake-up).
class FakeClock final : public Clock {
 public:
  int64_t now = 1'000'300;
  int waits = 0;
  int64_t now_us() const override { return now; }
  bool wait_until(int64_t d) override {
    ++waits;
    if (stopped) return false;
    if (now < d) now = d;
    return true;
  }
  void stop() override { stopped = true; }
  bool external() const override { return false; }
  bool stopped = false;
};

// The cycle-duration timer: a global the test sets (ControlLoop takes a plain function pointer).
std::atomic<int64_t> g_timer_us{0};
int64_t fake_timer() { return g_timer_us.load(); }

RobotState standing(int64_t t) {
  RobotState s;
  s.timestamp_us = t;
  s.q[16] = 0.1;
  s.q[18] = 0.3;
  s.q[23] = -0.1;
  s.q[25] = 0.3;
  s.base_pos = {0, 0, 0.75};
  return s;
}

ChunkMessage chunk(int64_t seq, int64_t t_obs) { return test_support::zero_chunk(seq, t_obs); }

struct Rig {
  ControllerConfig cfg;
  Controller ctl{cfg, model()};
  std::unique_ptr<LoopLinks> links = std::make_unique<LoopLinks>();
  LoopTiming timing = LoopTiming::from_config(cfg);
  std::vector<JointCommand> drain_joint() {
    std::vector<JointCommand> v;
    JointCommand jc;
    while (links->joint_out.try_pop(jc)) v.push_back(jc);
    return v;
  }
};

}  // namespace

TEST(ControlLoop, FirstDeadlineIsTheNextPeriodAndCommandsCarryTheirDeadline) {
  Rig r;
  FakeClock clk;
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &fake_timer);
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  ASSERT_TRUE(loop.run_once());
  auto cmds = r.drain_joint();
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].timestamp_us, 1'002'000);  // the next multiple of the period after 1'000'300
  EXPECT_EQ(loop.next_deadline_us(), 1'004'000);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(loop.run_once());
  cmds = r.drain_joint();
  ASSERT_EQ(cmds.size(), 5u);
  for (size_t i = 0; i < cmds.size(); ++i) EXPECT_EQ(cmds[i].timestamp_us, 1'004'000 + 2000 * static_cast<int64_t>(i));
  EXPECT_EQ(r.ctl.status(clk.now).overruns, 0);
}

TEST(ControlLoop, AnOverrunIsCountedOnceAndTheLoopSkipsToTheNextFutureDeadline) {
  Rig r;
  FakeClock clk;
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &fake_timer);
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  ASSERT_TRUE(loop.run_once());  // cycle at 1'002'000
  const int64_t t1 = loop.next_deadline_us();
  ASSERT_EQ(t1, 1'004'000);
  clk.now = t1 + 3 * kP + 500;   // woke 3.25 periods late (or the cycle took that long)
  ASSERT_TRUE(loop.run_once());  // runs the late cycle t1 once, no burst of catch-up cycles
  auto cmds = r.drain_joint();
  ASSERT_EQ(cmds.size(), 2u);
  EXPECT_EQ(cmds[1].timestamp_us, t1);
  EXPECT_EQ(r.ctl.status(clk.now).overruns, 1);
  EXPECT_EQ(loop.next_deadline_us(), t1 + 4 * kP) << "the next multiple of the period in the future";
  ASSERT_TRUE(loop.run_once());
  EXPECT_EQ(r.ctl.status(clk.now).overruns, 1) << "on time again: no new overrun";
  cmds = r.drain_joint();
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].timestamp_us, t1 + 4 * kP);
  // Exactly on a deadline is not late.
  clk.now = loop.next_deadline_us() + kP;
  ASSERT_TRUE(loop.run_once());
  EXPECT_EQ(r.ctl.status(clk.now).overruns, 0 + 1);
}

TEST(ControlLoop, CycleDurationComesFromTheTimer) {
  Rig r;
  FakeClock clk;
  struct Slow {
    static int64_t timer() {  // every call 40 us later: a cycle of 40 us
      static int64_t t = 0;
      return t += 40;
    }
  };
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &Slow::timer);
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(loop.run_once());
  const StatusSnapshot s = r.ctl.status(clk.now);
  EXPECT_DOUBLE_EQ(s.cycle_mean_us, 40.0);
  EXPECT_DOUBLE_EQ(s.cycle_max_us, 40.0);
}

TEST(ControlLoop, DurationEndsTheLoopAndAStoppedClockStopsIt) {
  Rig r;
  FakeClock clk;
  LoopTiming t = r.timing;
  t.duration_us = 10 * kP;
  ControlLoop loop(r.ctl, *r.links, clk, t, &fake_timer);
  int n = 0;
  while (loop.run_once()) ++n;
  EXPECT_EQ(n, 11);  // deadlines t0 .. t0 + duration inclusive
  Rig r2;
  FakeClock clk2;
  ControlLoop loop2(r2.ctl, *r2.links, clk2, r2.timing, &fake_timer);
  ASSERT_TRUE(loop2.run_once());
  clk2.stop();
  EXPECT_FALSE(loop2.run_once());
}

TEST(ControlLoop, StatusEveryStatusPeriod) {
  Rig r;
  FakeClock clk;
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &fake_timer);
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(loop.run_once());  // 100 ms at 50 Hz status: 5
  int n = 0;
  StatusSnapshot s;
  while (r.links->status_out.try_pop(s)) ++n;
  EXPECT_EQ(n, 5);
  EXPECT_EQ(s.cycles, 41);  // the status of the 41st cycle (1, 11, 21, 31, 41)
}

// Lock-step: each simulator tick releases exactly the cycle of that time; the loop waits for the
// next tick (no cycle runs ahead of the simulator), and a confirmed jump of the simulator's time
// base re-bases the loop instead of replaying the cycles in between.
TEST(ControlLoop, SimClockWaitsForEachTickAndFollowsATimeBaseJump) {
  Rig r;
  ExternalClock sim;
  ControlLoop loop(r.ctl, *r.links, sim, r.timing, &fake_timer);
  EXPECT_FALSE(loop.clock_ready());
  loop.announce();
  StatusSnapshot s;
  ASSERT_TRUE(r.links->status_out.try_pop(s)) << "a status before the first tick (readiness)";
  std::atomic<int> cycles{0};
  std::atomic<bool> quit{false};
  ASSERT_TRUE(sim.set(10'000));
  ASSERT_TRUE(r.links->states.try_push(standing(10'000)));
  std::thread ctl([&] {
    while (!quit.load() && loop.run_once()) cycles.fetch_add(1);
  });
  auto wait_cycles = [&](int n) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (cycles.load() < n && std::chrono::steady_clock::now() < end) std::this_thread::yield();
    return cycles.load();
  };
  ASSERT_EQ(wait_cycles(1), 1);
  EXPECT_EQ(loop.next_deadline_us(), 12'000);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(cycles.load(), 1) << "no cycle may run before the simulator's next tick";
  for (int k = 1; k <= 5; ++k) {
    ASSERT_TRUE(sim.set(10'000 + k * kP));
    ASSERT_EQ(wait_cycles(1 + k), 1 + k);
  }
  auto cmds = r.drain_joint();
  ASSERT_EQ(cmds.size(), 6u);
  for (size_t i = 0; i < cmds.size(); ++i) EXPECT_EQ(cmds[i].timestamp_us, 10'000 + kP * static_cast<int64_t>(i));
  // The simulator restarted its time base 10 s ahead (accepted by the SimClockGate after its
  // confirmations): the loop runs the pending cycle, then continues from the clock's period.
  ASSERT_TRUE(sim.set(10'020'000));
  ASSERT_EQ(wait_cycles(8), 8);
  EXPECT_EQ(loop.rebases(), 1);
  cmds = r.drain_joint();
  ASSERT_EQ(cmds.size(), 2u);
  EXPECT_EQ(cmds[0].timestamp_us, 22'000);
  EXPECT_EQ(cmds[1].timestamp_us, 10'020'000);
  EXPECT_EQ(r.ctl.status(0).overruns, 0) << "a simulator's clock never counts overruns";
  quit.store(true);
  sim.stop();
  ctl.join();
}

TEST(ControlLoop, TakesTheNewestChunkAndMeasuresItsPickup) {
  Rig r;
  FakeClock clk;
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &fake_timer);
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  ASSERT_TRUE(loop.run_once());
  g_timer_us = 5000;
  for (int seq = 1; seq <= 3; ++seq) {
    ChunkMessage c = chunk(seq, clk.now);
    c.handoff_mono_us = 5000 - 100 * (4 - seq);  // handed over 300, 200, 100 us before the cycle
    const bool superseded = r.links->chunks.publish(c);
    EXPECT_EQ(superseded, seq > 1);
  }
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  ASSERT_TRUE(loop.run_once());
  const StatusSnapshot s = r.ctl.status(clk.now);
  EXPECT_EQ(s.chunks_accepted, 1);
  EXPECT_EQ(s.active_chunk_seq, 3) << "the newest chunk of the burst";
  EXPECT_EQ(loop.chunk_pickup().count(), 1);
  EXPECT_DOUBLE_EQ(loop.chunk_pickup().percentile(0.5), 101.0);  // upper edge of the 100 us bin
  g_timer_us = 0;
}

TEST(ControlLoop, ControllerErrorsTakeNumbersFromTheSharedSequence) {
  Rig r;
  FakeClock clk;
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &fake_timer);
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  ASSERT_TRUE(loop.run_once());
  EXPECT_EQ(r.links->next_error_seq(), 1);  // another thread's error (the bridge's)
  ChunkMessage bad = chunk(1, clk.now);
  bad.actions[3] = std::numeric_limits<float>::quiet_NaN();
  r.links->chunks.publish(bad);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(loop.run_once());  // up to the next status
  StatusSnapshot s, last;
  bool any = false;
  while (r.links->status_out.try_pop(s)) {
    last = s;
    any = true;
  }
  ASSERT_TRUE(any);
  EXPECT_EQ(last.error_count, 1);
  EXPECT_EQ(last.error_seq, 2) << "the controller's error is newer than the bridge's (seq 1)";
  EXPECT_NE(std::string(last.last_error).find("chunk seq 1 rejected"), std::string::npos) << last.last_error;
}

TEST(ControlLoop, NoAllocationPerCycle) {
  Rig r;
  FakeClock clk;
  ControlLoop loop(r.ctl, *r.links, clk, r.timing, &fake_timer);
  ASSERT_TRUE(r.links->states.try_push(standing(clk.now)));
  r.links->chunks.publish(chunk(1, clk.now + kP));
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(loop.run_once());  // warm-up: RUNNING
  const long before = g_allocations.load();
  for (int i = 0; i < 300; ++i) {
    RobotState st = standing(clk.now);
    r.links->states.try_push(st);
    if (i % 25 == 0) r.links->chunks.publish(chunk(2 + i, clk.now));
    if (i == 200) r.links->operator_commands.try_push({clk.now, OperatorAction::kEstop});
    if (i == 250) r.links->operator_commands.try_push({clk.now, OperatorAction::kReset});
    if (i == 120) clk.now += 5 * kP;  // an overrun
    ASSERT_TRUE(loop.run_once());
    JointCommand jc;
    LocoCommand lc;
    StatusSnapshot s;
    while (r.links->joint_out.try_pop(jc)) {
    }
    while (r.links->loco_out.try_pop(lc)) {
    }
    while (r.links->status_out.try_pop(s)) {
    }
  }
  EXPECT_EQ(g_allocations.load() - before, 0) << "a loop cycle allocated";
}

TEST(ControlLoop, AStoppedSimClockEndsTheLoopBeforeItsFirstCycle) {
  Rig r;
  ExternalClock sim;
  ControlLoop loop(r.ctl, *r.links, sim, r.timing, &fake_timer);
  sim.stop();  // e.g. a signal before the simulator's first tick
  EXPECT_FALSE(loop.run_once());
  EXPECT_EQ(loop.cycles_run(), 0);
}
