#pragma once
// The bridge's loop (one thread): LCM joint/locomotion commands in -> SafetyCore -> DDS out
// (rt/arm_sdk or rt/lowcmd, Dex3, LocoClient RPC); DDS robot state in -> robot_state_t on LCM;
// status on EGO_DDS_BRIDGE_STATUS. cpp/apps/ego_dds_bridge.cpp is its command line.

#include <atomic>
#include <cstdint>
#include <string>

#include "dds_bridge/bridge_config.hpp"
#include "egohumanoid/channels_generated.hpp"
#include "egohumanoid/robot_model.hpp"

namespace egohumanoid::dds {

struct BridgeOptions {
  std::string lcm_url{channels::kLcmUrl};  // config/channels.yaml
  std::string suffix;                      // appended to every LCM channel name
  std::string summary;                     // JSON counters written here at exit ("" = none)
  bool sim_clock = false;                  // lock-step: time = the robot's LowState_ tick; commands stamped
  bool stamp = false;                      // stamp LowCmd_ reserve[0..1] with the command's time on the wall clock too
  bool dry_run = false;                    // no DDS writer is created
  bool quiet = false;
  double duration_s = 0;  // > 0: ramp out after this long (wall clock)
};

// Runs until `stop` (then ramps out) or the duration; returns the process exit status (0; 3 when
// lowcmd mode is refused). Throws std::runtime_error when DDS or LCM cannot start.
int run_bridge(const BridgeOptions& opt, const BridgeConfig& cfg, const RobotModel& model,
               const std::atomic<bool>& stop);

}  // namespace egohumanoid::dds
