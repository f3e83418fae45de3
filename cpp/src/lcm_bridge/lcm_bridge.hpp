#pragma once
// The controller's link to LCM: a receive thread decodes and validates incoming messages and hands
// them to the control thread through LoopLinks (lock-free SPSC queues; chunks latest-wins); a
// publisher thread takes the control thread's outputs from LoopLinks and publishes them. The
// control thread never touches LCM, allocates or locks. Malformed messages are rejected, counted
// and described (last error, numbered from LoopLinks::error_seq), and the bridge goes on.

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "egohumanoid/channels_generated.hpp"
#include "loop/clock.hpp"
#include "loop/loop_links.hpp"
#include "loop/realtime.hpp"
#include "loop/sim_clock_gate.hpp"

namespace egohumanoid {

// Default names from config/channels.yaml (channels_generated.hpp, generated at build time).
struct BridgeChannels {
  std::string action_chunk{channels::kActionChunk};
  std::string robot_state{channels::kRobotState};
  std::string joint_command{channels::kJointCommand};
  std::string locomotion_command{channels::kLocomotionCommand};
  std::string controller_status{channels::kControllerStatus};
  std::string operator_command{channels::kOperatorCommand};
  std::string sim_clock{channels::kSimClock};
  static BridgeChannels with_suffix(const std::string& suffix);
};

// Counters kept by the bridge (receive thread writes, anyone reads).
struct BridgeCounters {
  std::atomic<int64_t> states{0}, chunks{0}, operator_commands{0}, clock_ticks{0};
  std::atomic<int64_t> rejected_messages{0};     // undecodable or invalid state/operator/clock messages
  std::atomic<int64_t> rejected_chunk_shape{0};  // chunks with a shape the bridge cannot carry
  std::atomic<int64_t> rejected_chunk_nonfinite{0};
  std::atomic<int64_t> chunks_superseded{
      0};  // handed over but replaced by a newer one before the control thread took it
  std::atomic<int64_t> queue_full_drops{0};  // a queue to the control thread was full (last error says which)
};

// Where a chunk's transport time goes, per chunk [us], newest 512 (see README "Benchmarks").
struct ChunkLatencyBreakdown {
  double wire_p50_us = 0, wire_p99_us = 0;      // publish_timestamp_us -> LCM callback entry (wall clock)
  double decode_p50_us = 0, decode_p99_us = 0;  // callback entry -> handed to the control thread
  double total_p50_us = 0, total_p99_us = 0;    // publish_timestamp_us -> handed over
};

class LcmBridge {
 public:
  // sim_clock: when non-null, EGO_SIM_CLOCK messages drive it through a SimClockGate (lock-step,
  // max_clock_jump_us); robot state and chunk timestamps are then on the simulator's clock.
  // Throws std::runtime_error if LCM cannot start.
  LcmBridge(const std::string& lcm_url, BridgeChannels channels, LoopLinks& links, const Clock& clock,
            ExternalClock* sim_clock, int64_t max_clock_jump_us = 50'000);
  ~LcmBridge();
  LcmBridge(const LcmBridge&) = delete;
  LcmBridge& operator=(const LcmBridge&) = delete;

  // Starts the receive and publisher threads; returns once the receive thread has subscribed.
  // receive_priority > 0: the receive thread asks for SCHED_FIFO at that priority before it
  // subscribes, so LCM's own receive thread (created on subscription) inherits it (for a robot
  // computer with cores to spare; on the shared 2-core test machine it made chunks slower, see
  // config/controller.yaml). A refusal is reported (receive_realtime()), never fatal.
  void start(int receive_priority = 0);
  void stop();
  // What the receive thread obtained (valid after start()).
  const RealtimeResult& receive_realtime() const { return rx_rt_; }

  const BridgeCounters& counters() const { return counters_; }
  std::string last_error() const;
  ChunkLatencyBreakdown chunk_latency() const;

 private:
  void receive_loop(int priority);
  void publish_loop();
  void reject(const std::string& what, std::atomic<int64_t>& counter);
  void on_state(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_chunk(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_operator(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_clock(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void publish_status(const StatusSnapshot& s);

  lcm::LCM lcm_;
  BridgeChannels ch_;
  LoopLinks& links_;
  const Clock& clock_;
  ExternalClock* sim_clock_;
  std::optional<SimClockGate> gate_;
  BridgeCounters counters_;
  std::atomic<bool> running_{false};
  std::thread rx_thread_, tx_thread_;
  RealtimeResult rx_rt_{false, "not requested"};
  std::atomic<bool> subscribed_{false};
  mutable std::mutex err_mu_;
  std::string last_error_;
  int64_t last_error_seq_ = 0;
  int64_t last_error_us_ = -1;
  ChunkMessage chunk_buf_{};  // receive thread only: decoded in place
  // chunk latency rings (receive thread writes, publisher reads; both non-real-time)
  mutable std::mutex lat_mu_;
  static constexpr int kLatRing = 512;
  int64_t lat_wire_[kLatRing] = {0}, lat_decode_[kLatRing] = {0};
  int64_t lat_count_ = 0;
};

}  // namespace egohumanoid
