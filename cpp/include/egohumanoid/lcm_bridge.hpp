#pragma once
// The controller's link to LCM: a receive thread decodes and validates incoming messages and hands
// them to the control thread through lock-free SPSC queues; a publisher thread takes the control
// thread's outputs from SPSC queues and publishes them. The control thread never touches LCM,
// allocates or locks. Malformed messages are rejected, counted and described (last error), and
// the bridge goes on.

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "egohumanoid/clock.hpp"
#include "egohumanoid/messages.hpp"
#include "egohumanoid/spsc_queue.hpp"

namespace egohumanoid {

struct BridgeChannels {
  std::string action_chunk = "EGO_ACTION_CHUNK";
  std::string robot_state = "EGO_ROBOT_STATE";
  std::string joint_command = "EGO_JOINT_CMD";
  std::string locomotion_command = "EGO_LOCO_CMD";
  std::string controller_status = "EGO_CONTROLLER_STATUS";
  std::string operator_command = "EGO_OPERATOR_CMD";
  std::string sim_clock = "EGO_SIM_CLOCK";
  static BridgeChannels with_suffix(const std::string& suffix);
};

// A status snapshot produced by the control thread (plain data; the publisher adds bridge counters).
struct StatusSnapshot {
  int64_t timestamp_us = 0;
  Mode mode = Mode::kIdle;
  int64_t cycles = 0, overruns = 0;
  int64_t chunks_accepted = 0;
  int64_t reject_stale = 0, reject_nonfinite = 0, reject_shape = 0, reject_bounds = 0;
  int64_t ik_unreachable = 0;
  int64_t active_chunk_seq = -1;
  int64_t last_chunk_age_us = -1;
  int64_t state_age_us = -1;
  int64_t states_out_of_order = 0;  // robot states older than the newest one, dropped
  double cycle_mean_us = 0, cycle_p99_us = 0, cycle_max_us = 0;
  bool realtime_priority = false;
  char last_error[160] = {0};
};

// Counters kept by the bridge (receive thread writes, anyone reads).
struct BridgeCounters {
  std::atomic<int64_t> states{0}, chunks{0}, operator_commands{0}, clock_ticks{0};
  std::atomic<int64_t> rejected_messages{0};     // undecodable or invalid state/operator/clock messages
  std::atomic<int64_t> rejected_chunk_shape{0};  // chunks with a shape the bridge cannot carry
  std::atomic<int64_t> rejected_chunk_nonfinite{0};
  std::atomic<int64_t> queue_full_drops{0};      // a queue to the control thread was full (last error says which)
  std::atomic<int64_t> output_queue_drops{0};    // a queue to the publisher thread was full (count_output_drop)
};

class LcmBridge {
 public:
  // sim_clock: when non-null, EGO_SIM_CLOCK messages drive it (lock-step); robot state and chunk
  // timestamps are then on the simulator's clock. Throws std::runtime_error if LCM cannot start.
  // max_clock_jump_us: a sim clock tick further ahead than this is rejected (one stray or forged
  // message must not move the controller's clock) unless kClockJumpConfirmations consecutive
  // ticks confirm the new time base (a restarted simulator).
  LcmBridge(const std::string& lcm_url, BridgeChannels channels, const Clock& clock, ExternalClock* sim_clock,
            int64_t max_clock_jump_us = 50'000);
  ~LcmBridge();
  LcmBridge(const LcmBridge&) = delete;
  LcmBridge& operator=(const LcmBridge&) = delete;

  void start();
  void stop();

  // Inputs: receive thread -> control thread.
  SpscQueue<RobotState, 16> states;
  SpscQueue<ChunkMessage, 8> chunks;
  SpscQueue<OperatorCommand, 16> operator_commands;
  // Outputs: control thread -> publisher thread. Call notify() after pushing.
  SpscQueue<JointCommand, 32> joint_out;
  SpscQueue<LocoCommand, 32> loco_out;
  SpscQueue<StatusSnapshot, 8> status_out;
  void notify() noexcept;
  // The control thread counts an output it could not push (a full queue to the publisher).
  void count_output_drop() noexcept;

  const BridgeCounters& counters() const { return counters_; }
  std::string last_error() const;

 private:
  void receive_loop();
  void publish_loop();
  void reject(const std::string& what, std::atomic<int64_t>& counter);
  void on_state(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_chunk(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_operator(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_clock(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void publish_status(const StatusSnapshot& s);

  lcm::LCM lcm_;
  BridgeChannels ch_;
  const Clock& clock_;
  ExternalClock* sim_clock_;
  BridgeCounters counters_;
  std::atomic<bool> running_{false};
  std::atomic<uint32_t> out_signal_{0};
  static constexpr int kClockJumpConfirmations = 3;
  int64_t max_clock_jump_us_;
  int64_t jump_base_us_ = -1;  // receive thread only: the tick that started a pending jump
  int64_t jump_last_us_ = -1;
  int jump_count_ = 0;
  std::thread rx_thread_, tx_thread_;
  mutable std::mutex err_mu_;
  std::string last_error_;
  // chunk transport latency ring (receive thread writes, publisher reads; both non-real-time)
  mutable std::mutex lat_mu_;
  int64_t lat_ring_[512] = {0};
  int64_t lat_count_ = 0;
};

}  // namespace egohumanoid
