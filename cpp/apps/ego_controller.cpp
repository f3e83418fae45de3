// ego_controller: the 500 Hz real-time loop. LCM in (chunks, robot state, operator, sim clock),
// LCM out (joint and locomotion commands, status). See README "Channels" and config/controller.yaml.
//
//   ego_controller [--config PATH] [--lcm-url URL] [--channel-suffix S] [--clock wall|sim]
//                  [--duration-s S] [--quiet]

#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <time.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "egohumanoid/clock.hpp"
#include "egohumanoid/controller.hpp"
#include "egohumanoid/controller_config.hpp"
#include "egohumanoid/lcm_bridge.hpp"
#include "egohumanoid/robot_model.hpp"

using namespace egohumanoid;

namespace {

std::atomic<bool> g_stop{false};
Clock* g_clock = nullptr;

void on_signal(int) {
  g_stop.store(true);
  if (g_clock) g_clock->stop();
}

struct Args {
  std::string config = "config/controller.yaml";
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string suffix;
  std::string clock = "wall";
  double duration_s = 0;  // 0: until signalled
  bool quiet = false;
};

[[noreturn]] void usage(const char* msg) {
  std::fprintf(stderr,
               "ego_controller: %s\nusage: ego_controller [--config PATH] [--lcm-url URL] [--channel-suffix S] "
               "[--clock wall|sim] [--duration-s S] [--quiet]\n",
               msg);
  std::exit(2);
}

Args parse_args(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) usage((k + " needs a value").c_str());
      return argv[++i];
    };
    if (k == "--config") a.config = val();
    else if (k == "--lcm-url") a.lcm_url = val();
    else if (k == "--channel-suffix") a.suffix = val();
    else if (k == "--clock") a.clock = val();
    else if (k == "--duration-s") a.duration_s = std::atof(val().c_str());
    else if (k == "--quiet") a.quiet = true;
    else if (k == "-h" || k == "--help") usage("help");
    else usage(("unknown argument '" + k + "'").c_str());
  }
  if (a.clock != "wall" && a.clock != "sim") usage("--clock must be 'wall' or 'sim'");
  return a;
}

bool request_realtime(int priority, std::string& why) {
  if (priority <= 0) {
    why = "not requested";
    return false;
  }
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    why = std::string("SCHED_FIFO refused: ") + std::strerror(rc);
    return false;
  }
  why = "SCHED_FIFO priority " + std::to_string(priority);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse_args(argc, argv);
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
  Clock& clock = args.clock == "sim" ? static_cast<Clock&>(sim) : static_cast<Clock&>(wall);
  g_clock = &clock;
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::unique_ptr<LcmBridge> bridge;
  std::unique_ptr<Controller> ctl;
  try {
    bridge = std::make_unique<LcmBridge>(args.lcm_url, BridgeChannels::with_suffix(args.suffix), clock,
                                         args.clock == "sim" ? &sim : nullptr,
                                         static_cast<int64_t>(cfg.max_clock_jump_ms * 1000.0));
    ctl = std::make_unique<Controller>(cfg, *model);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_controller: %s\n", e.what());
    return 2;
  }
  bridge->start();

  std::string rt_why;
  const bool rt = request_realtime(args.clock == "wall" ? cfg.realtime_priority : 0, rt_why);
  if (!rt && cfg.require_realtime) {
    std::fprintf(stderr, "ego_controller: real-time priority required (loop.require_realtime) but %s\n", rt_why.c_str());
    bridge->stop();
    return 3;
  }
  ctl->set_realtime(rt);
  if (!args.quiet)
    std::fprintf(stderr, "ego_controller: %.0f Hz, clock=%s, lcm=%s, suffix='%s', realtime: %s\n", cfg.rate_hz,
                 args.clock.c_str(), args.lcm_url.c_str(), args.suffix.c_str(), rt_why.c_str());

  const int64_t period = static_cast<int64_t>(std::llround(1e6 / cfg.rate_hz));
  const int64_t status_period = static_cast<int64_t>(std::llround(1e6 / cfg.status_rate_hz));
  // First deadline: the next multiple of the period (wall), or the simulator's first tick.
  int64_t t_next;
  if (clock.external()) {
    // Until the simulator's first tick, announce readiness with a status every 100 ms (wall time),
    // so a lock-step simulator knows it can start.
    while (!sim.started() && !g_stop.load()) {
      bridge->status_out.try_push(ctl->status(0));
      bridge->notify();
      timespec ts{0, 100'000'000};
      nanosleep(&ts, nullptr);
    }
    if (g_stop.load()) {
      bridge->stop();
      return 0;
    }
    t_next = (clock.now_us() + period - 1) / period * period;
  } else {
    t_next = (clock.now_us() / period + 1) * period;
  }
  const int64_t t_end = args.duration_s > 0 ? t_next + static_cast<int64_t>(args.duration_s * 1e6) : INT64_MAX;
  int64_t t_status = t_next;
  const int64_t max_jump_us = static_cast<int64_t>(cfg.max_clock_jump_ms * 1000.0);

  JointCommand jc;
  LocoCommand lc;
  RobotState st;
  ChunkMessage cm;
  OperatorCommand op;
  while (!g_stop.load(std::memory_order_relaxed) && t_next <= t_end) {
    if (!clock.wait_until(t_next)) break;
    const int64_t t0 = monotonic_us();
    while (bridge->states.try_pop(st)) ctl->on_robot_state(st);
    while (bridge->operator_commands.try_pop(op)) ctl->on_operator(op, t_next);
    while (bridge->chunks.try_pop(cm)) ctl->on_chunk(cm, t_next);
    bool pushed = false;
    if (ctl->step(t_next, jc, lc)) {
      if (!bridge->loco_out.try_push(lc)) bridge->count_output_drop();
      if (!bridge->joint_out.try_push(jc)) bridge->count_output_drop();
      pushed = true;
    }
    if (t_next >= t_status) {
      if (!bridge->status_out.try_push(ctl->status(t_next))) bridge->count_output_drop();
      t_status += status_period;
      if (t_status <= t_next) t_status = t_next + status_period;  // after a time-base jump
      pushed = true;
    }
    if (pushed) bridge->notify();
    const int64_t dt = monotonic_us() - t0;
    t_next += period;
    bool overrun = false;
    if (clock.external()) {
      // A confirmed jump of the simulator's time base (a restarted sim): continue from its current
      // period instead of replaying every cycle in between.
      const int64_t now = clock.now_us();
      if (now - t_next > max_jump_us) t_next = now / period * period;
    } else {
      const int64_t now = clock.now_us();
      if (now > t_next) {  // missed one or more deadlines: count once, skip to the next future one
        overrun = true;
        t_next += (now - t_next) / period * period + period;
      }
    }
    ctl->record_cycle(static_cast<double>(dt), overrun);
  }
  bridge->status_out.try_push(ctl->status(clock.now_us()));
  bridge->notify();
  bridge->stop();
  if (!args.quiet) {
    const StatusSnapshot s = ctl->status(clock.now_us());
    const BridgeCounters& b = bridge->counters();
    std::fprintf(stderr,
                 "ego_controller: stopped in %s after %lld cycles (%lld overruns), cycle mean %.1f us p99 %.1f us; "
                 "messages rejected %lld, queue drops in %lld out %lld\n",
                 mode_name(s.mode), static_cast<long long>(s.cycles), static_cast<long long>(s.overruns),
                 s.cycle_mean_us, s.cycle_p99_us, static_cast<long long>(b.rejected_messages.load()),
                 static_cast<long long>(b.queue_full_drops.load()), static_cast<long long>(b.output_queue_drops.load()));
  }
  return 0;
}
