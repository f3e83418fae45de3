// ego_controller: the 500 Hz real-time loop. LCM in (chunks, robot state, operator, sim clock),
// LCM out (joint and locomotion commands, status). See README "Channels" and config/controller.yaml.
//
//   ego_controller [--config PATH] [--lcm-url URL] [--channel-suffix S] [--clock wall|sim]
//                  [--duration-s S] [--quiet]

#include <signal.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "cli_args.hpp"
#include "egohumanoid/channels_generated.hpp"
#include "egohumanoid/robot_model.hpp"
#include "lcm_bridge/lcm_bridge.hpp"
#include "loop/clock.hpp"
#include "loop/control_loop.hpp"
#include "loop/controller.hpp"
#include "loop/controller_config.hpp"
#include "loop/realtime.hpp"

using namespace egohumanoid;

namespace {

std::atomic<bool> g_stop{false};
Clock* g_clock = nullptr;

void on_signal(int) {
  g_stop.store(true);
  if (g_clock) g_clock->stop();
}

CommonArgs parse_args(int argc, char** argv) {
  CommonArgs a;
  a.config = "config/controller.yaml";
  ArgReader r(argc, argv, "ego_controller", kCommonUsage);
  while (r.next())
    if (!read_common(r, a)) r.unknown();
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  const CommonArgs args = parse_args(argc, argv);
  const char* clock_name = args.sim_clock ? "sim" : "wall";
  ControllerConfig cfg;
  std::unique_ptr<RobotModel> model;
  try {
    cfg = load_controller_config(resolve_repo_path(args.config));
    model = std::make_unique<RobotModel>(RobotModel::from_urdf_file(resolve_repo_path(cfg.urdf)));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_controller: %s\n", e.what());
    return 2;
  }

  WallClock wall;
  ExternalClock sim;
  Clock& clock = args.sim_clock ? static_cast<Clock&>(sim) : static_cast<Clock&>(wall);
  g_clock = &clock;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  auto links = std::make_unique<LoopLinks>();
  std::unique_ptr<LcmBridge> bridge;
  std::unique_ptr<Controller> ctl;
  try {
    bridge = std::make_unique<LcmBridge>(args.lcm_url, BridgeChannels::with_suffix(args.suffix), *links, clock,
                                         args.sim_clock ? &sim : nullptr,
                                         static_cast<int64_t>(cfg.max_clock_jump_ms * 1000.0));
    ctl = std::make_unique<Controller>(cfg, *model);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_controller: %s\n", e.what());
    return 2;
  }
  ControlLoop loop(*ctl, *links, clock, LoopTiming::from_config(cfg, args.duration_s));

  const RealtimeResult mem = cfg.lock_memory ? lock_memory() : RealtimeResult{false, "not requested"};
  const bool wall_clock = !args.sim_clock;  // lock-step with a simulator: no real-time requests
  bridge->start(wall_clock ? cfg.receive_priority
                           : 0);  // before the loop's SCHED_FIFO: the publisher keeps the normal policy
  const RealtimeResult rt = request_fifo(wall_clock ? cfg.realtime_priority : 0);
  if (!rt.ok && cfg.require_realtime) {
    std::fprintf(stderr, "ego_controller: real-time priority required (loop.require_realtime) but %s\n",
                 rt.what.c_str());
    bridge->stop();
    return 3;
  }
  ctl->set_realtime(rt.ok);
  ctl->set_memory_locked(mem.ok);
  if (!args.quiet)
    std::fprintf(
        stderr,
        "ego_controller: %.0f Hz, clock=%s, lcm=%s, suffix='%s', realtime: %s, receive thread: %s, memory: %s\n",
        cfg.rate_hz, clock_name, args.lcm_url.c_str(), args.suffix.c_str(), rt.what.c_str(),
        bridge->receive_realtime().what.c_str(), mem.what.c_str());

  // An external clock: until the simulator's first tick, announce readiness with a status every
  // 100 ms (wall time), so a lock-step simulator knows it can start.
  while (!loop.clock_ready() && !g_stop.load()) {
    loop.announce();
    timespec ts{0, 100'000'000};
    nanosleep(&ts, nullptr);
  }
  while (!g_stop.load(std::memory_order_relaxed) && loop.run_once()) {
  }
  loop.finish();
  bridge->stop();
  if (!args.quiet) {
    const StatusSnapshot s = ctl->status(clock.now_us());
    const BridgeCounters& b = bridge->counters();
    std::fprintf(stderr,
                 "ego_controller: stopped in %s after %lld cycles (%lld overruns), cycle mean %.1f us p99 %.1f us; "
                 "messages rejected %lld, chunks superseded %lld, queue drops in %lld out %lld\n",
                 mode_name(s.mode), static_cast<long long>(s.cycles), static_cast<long long>(s.overruns),
                 s.cycle_mean_us, s.cycle_p99_us, static_cast<long long>(b.rejected_messages.load()),
                 static_cast<long long>(b.chunks_superseded.load()), static_cast<long long>(b.queue_full_drops.load()),
                 static_cast<long long>(links->output_drops.load()));
  }
  return 0;
}
