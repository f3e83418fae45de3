// ego_dds_bridge: the controller's LCM commands -> Unitree's DDS interface of a G1 (or the DDS fake),
// and the robot's DDS state -> robot_state_t on LCM. A separate process rather than a controller
// mode: it is the last software before the motors, so it must outlive a controller that crashes or
// hangs (it then ramps the arm_sdk weight out) and can be restarted, dry-run or audited on its own.
//
//   ego_dds_bridge [--config PATH] [--lcm-url URL] [--channel-suffix S] [--clock wall|sim]
//                  [--duration-s S] [--quiet] [--dry-run] [--summary PATH] [--stamp-commands]
//
// --clock sim (lock-step with the fake): the bridge's time is the fake's LowState_ tick [ms], and
// each LowCmd_ carries the command's time in reserve[0..1] so the fake steps on it (--stamp-commands:
// the same on the wall clock, for `egohumanoid bench bridge`). See docs/real_g1.md for the real
// robot and config/dds_bridge.yaml for every threshold.

#include <signal.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli_args.hpp"
#include "dds_bridge/bridge.hpp"
#include "dds_bridge/bridge_config.hpp"
#include "egohumanoid/robot_model.hpp"
#include "loop/controller_config.hpp"

using namespace egohumanoid;
using namespace egohumanoid::dds;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

struct Args {
  std::string config;
  BridgeOptions opt;
};

Args parse_args(int argc, char** argv) {
  CommonArgs common;
  common.config = "config/dds_bridge.yaml";
  BridgeOptions opt;
  ArgReader r(argc, argv, "ego_dds_bridge",
              std::string(kCommonUsage) + " [--dry-run] [--summary PATH] [--stamp-commands]");
  while (r.next()) {
    if (read_common(r, common)) continue;
    if (r.is("--dry-run")) opt.dry_run = true;
    else if (r.is("--summary")) opt.summary = r.value();
    else if (r.is("--stamp-commands")) opt.stamp = true;
    else r.unknown();
  }
  opt.lcm_url = common.lcm_url;
  opt.suffix = common.suffix;
  opt.sim_clock = common.sim_clock;
  opt.duration_s = common.duration_s;
  opt.quiet = common.quiet;
  return {common.config, opt};
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse_args(argc, argv);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  try {
    const BridgeConfig cfg = load_bridge_config(resolve_repo_path(args.config));
    const RobotModel model = RobotModel::from_urdf_file(resolve_repo_path(cfg.urdf));
    if (!model.has_hand_joints()) throw std::runtime_error("the model " + cfg.urdf + " has no hand joints");
    return run_bridge(args.opt, cfg, model, g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ego_dds_bridge: %s\n", e.what());
    return 2;
  }
}
