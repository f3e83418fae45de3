#include "lcm_bridge/lcm_bridge.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "egolcm/action_chunk_t.hpp"
#include "egolcm/controller_status_t.hpp"
#include "egolcm/joint_command_t.hpp"
#include "egolcm/locomotion_command_t.hpp"
#include "egolcm/operator_command_t.hpp"
#include "egolcm/robot_state_t.hpp"
#include "egolcm/sim_clock_t.hpp"
#include "loop/input_checks.hpp"

namespace egohumanoid {
namespace {

// Decode; false for a message that does not decode. The generated decoders can throw (a
// variable-length array resized from an unchecked size: std::length_error, std::bad_alloc), and an
// exception must never leave the LCM callback (it would terminate the process): caught here.
template <class Msg>
bool decode(const lcm::ReceiveBuffer* rbuf, Msg& msg) noexcept {
  try {
    return msg.decode(rbuf->data, 0, rbuf->data_size) >= 0;
  } catch (...) {
    return false;
  }
}

// action_chunk_t decoded straight off the wire into a ChunkMessage: no allocation (the generated
// decoder builds one vector per step, and resizes them from unchecked sizes: a negative size
// throws, a huge one would allocate gigabytes). Layout, all big-endian: 8-byte type hash, seq,
// obs_timestamp_us, publish_timestamp_us (int64), step_period_s (float), num_steps, action_dim
// (int32), actions[num_steps][action_dim] (float), inference_ms (float), policy (int32 length
// with the NUL, then the bytes).
enum class WireResult { kOk, kTooShort, kWrongType, kShape };

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
int64_t be64(const uint8_t* p) { return static_cast<int64_t>((uint64_t{be32(p)} << 32) | be32(p + 4)); }
float bef(const uint8_t* p) {
  const uint32_t u = be32(p);
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

WireResult decode_chunk(const lcm::ReceiveBuffer* rbuf, ChunkMessage& c) noexcept {
  constexpr size_t kHeader = 8 + 3 * 8 + 4 + 4 + 4;
  const auto* b = static_cast<const uint8_t*>(rbuf->data);
  const size_t size = rbuf->data_size;
  if (b == nullptr || size < kHeader) return WireResult::kTooShort;
  if (be64(b) != egolcm::action_chunk_t::getHash()) return WireResult::kWrongType;
  c.seq = be64(b + 8);
  c.obs_timestamp_us = be64(b + 16);
  c.publish_timestamp_us = be64(b + 24);
  c.step_period_s = bef(b + 32);
  c.num_steps = static_cast<int32_t>(be32(b + 36));
  c.action_dim = static_cast<int32_t>(be32(b + 40));
  if (!chunk_shape_fits(c.num_steps, c.action_dim)) return WireResult::kShape;
  const size_t n = static_cast<size_t>(c.num_steps) * spec::kActionDim;
  const size_t tail = kHeader + 4 * n;
  if (size < tail + 8) return WireResult::kTooShort;
  const size_t name_len = be32(b + tail + 4);
  if (name_len < 1 || size < tail + 8 + name_len) return WireResult::kTooShort;
  const uint8_t* p = b + kHeader;
  for (size_t i = 0; i < n; ++i, p += 4) c.actions[i] = bef(p);
  return WireResult::kOk;
}

double percentile(std::vector<int64_t> v, double p) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return static_cast<double>(v[k]);
}

}  // namespace

BridgeChannels BridgeChannels::with_suffix(const std::string& s) {
  BridgeChannels c;
  for (std::string* name : {&c.action_chunk, &c.robot_state, &c.joint_command, &c.locomotion_command,
                            &c.controller_status, &c.operator_command, &c.sim_clock})
    *name += s;
  return c;
}

// The controller's modes and operator commands are the LCM types' constants (lcm_types/).
static_assert(egolcm::controller_status_t::MODE_IDLE == static_cast<int8_t>(Mode::kIdle));
static_assert(egolcm::controller_status_t::MODE_RUNNING == static_cast<int8_t>(Mode::kRunning));
static_assert(egolcm::controller_status_t::MODE_HOLD == static_cast<int8_t>(Mode::kHold));
static_assert(egolcm::controller_status_t::MODE_FAULT == static_cast<int8_t>(Mode::kFault));
static_assert(egolcm::controller_status_t::MODE_ESTOP == static_cast<int8_t>(Mode::kEstop));
static_assert(egolcm::operator_command_t::START == static_cast<int8_t>(OperatorAction::kStart));
static_assert(egolcm::operator_command_t::HOLD == static_cast<int8_t>(OperatorAction::kHold));
static_assert(egolcm::operator_command_t::ESTOP == static_cast<int8_t>(OperatorAction::kEstop));
static_assert(egolcm::operator_command_t::RESET == static_cast<int8_t>(OperatorAction::kReset));

LcmBridge::LcmBridge(const std::string& url, BridgeChannels channels, LoopLinks& links, const Clock& clock,
                     ExternalClock* sim_clock, int64_t max_clock_jump_us)
    : lcm_(url), ch_(std::move(channels)), links_(links), clock_(clock), sim_clock_(sim_clock) {
  if (sim_clock_ != nullptr) gate_.emplace(*sim_clock_, max_clock_jump_us);
  if (!lcm_.good())
    throw std::runtime_error("LCM could not start on '" + url + "' (is there a multicast route? see scripts/netns.sh)");
}

LcmBridge::~LcmBridge() { stop(); }

void LcmBridge::start(int receive_priority) {
  if (running_.exchange(true)) return;
  rx_thread_ = std::thread(&LcmBridge::receive_loop, this, receive_priority);
  subscribed_.wait(false, std::memory_order_acquire);
  tx_thread_ = std::thread(&LcmBridge::publish_loop, this);
}

void LcmBridge::stop() {
  if (!running_.exchange(false)) return;
  links_.notify();
  if (rx_thread_.joinable()) rx_thread_.join();
  if (tx_thread_.joinable()) tx_thread_.join();
}

std::string LcmBridge::last_error() const {
  std::lock_guard<std::mutex> lk(err_mu_);
  return last_error_;
}

void LcmBridge::reject(const std::string& what, std::atomic<int64_t>& counter) {
  counter.fetch_add(1);
  std::lock_guard<std::mutex> lk(err_mu_);
  last_error_ = what;
  last_error_seq_ = links_.next_error_seq();
  last_error_us_ = clock_.now_us();
}

ChunkLatencyBreakdown LcmBridge::chunk_latency() const {
  std::vector<int64_t> wire, dec, tot;
  {
    std::lock_guard<std::mutex> lk(lat_mu_);
    const int64_t n = std::min<int64_t>(lat_count_, kLatRing);
    wire.assign(lat_wire_, lat_wire_ + n);
    dec.assign(lat_decode_, lat_decode_ + n);
  }
  for (size_t i = 0; i < wire.size(); ++i) tot.push_back(wire[i] + dec[i]);
  ChunkLatencyBreakdown b;
  b.wire_p50_us = percentile(wire, 0.5);
  b.wire_p99_us = percentile(wire, 0.99);
  b.decode_p50_us = percentile(dec, 0.5);
  b.decode_p99_us = percentile(dec, 0.99);
  b.total_p50_us = percentile(tot, 0.5);
  b.total_p99_us = percentile(tot, 0.99);
  return b;
}

void LcmBridge::receive_loop(int priority) {
  if (priority > 0) rx_rt_ = request_fifo(priority);
  // Subscribing creates LCM's own receive thread (udpm): from here, so it inherits this thread's
  // scheduling policy.
  lcm_.subscribe(ch_.robot_state, &LcmBridge::on_state, this);
  lcm_.subscribe(ch_.action_chunk, &LcmBridge::on_chunk, this);
  lcm_.subscribe(ch_.operator_command, &LcmBridge::on_operator, this);
  if (sim_clock_ != nullptr) lcm_.subscribe(ch_.sim_clock, &LcmBridge::on_clock, this);
  subscribed_.store(true, std::memory_order_release);
  subscribed_.notify_all();
  while (running_.load()) lcm_.handleTimeout(20);
}

void LcmBridge::on_state(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  egolcm::robot_state_t m{};
  if (!decode(rbuf, m))
    return reject(ch_.robot_state + ": undecodable message (wrong type?)", counters_.rejected_messages);
  RobotState s;
  s.timestamp_us = m.timestamp_us;
  std::copy_n(m.q, 29, s.q.begin());
  std::copy_n(m.dq, 29, s.dq.begin());
  std::copy_n(m.tau, 29, s.tau.begin());
  std::copy_n(m.hand_q, 14, s.hand_q.begin());
  std::copy_n(m.hand_dq, 14, s.hand_dq.begin());
  std::copy_n(m.base_pos, 3, s.base_pos.begin());
  std::copy_n(m.base_quat, 4, s.base_quat.begin());
  std::copy_n(m.base_lin_vel, 3, s.base_lin_vel.begin());
  std::copy_n(m.base_ang_vel, 3, s.base_ang_vel.begin());
  char why[160];
  if (!check_robot_state(s, why, sizeof why)) return reject(ch_.robot_state + ": " + why, counters_.rejected_messages);
  counters_.states.fetch_add(1);
  if (!links_.states.try_push(s))
    reject(ch_.robot_state + ": dropped, the queue to the control thread is full", counters_.queue_full_drops);
}

void LcmBridge::on_chunk(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  const int64_t t_entry = clock_.now_us();
  ChunkMessage& c = chunk_buf_;
  switch (decode_chunk(rbuf, c)) {
    case WireResult::kOk: break;
    case WireResult::kTooShort:
      return reject(ch_.action_chunk + ": undecodable message (too short)", counters_.rejected_messages);
    case WireResult::kWrongType:
      return reject(ch_.action_chunk + ": undecodable message (wrong type?)", counters_.rejected_messages);
    case WireResult::kShape:
      counters_.chunks.fetch_add(1);
      return reject(ch_.action_chunk + ": shape (" + std::to_string(c.num_steps) + ", " + std::to_string(c.action_dim) +
                        ") is not (<= " + std::to_string(kMaxChunkSteps) + ", " + std::to_string(spec::kActionDim) +
                        ")",
                    counters_.rejected_chunk_shape);
  }
  counters_.chunks.fetch_add(1);
  if (!chunk_step_period_ok(c.step_period_s))
    return reject(ch_.action_chunk + ": step_period_s must be finite and > 0", counters_.rejected_chunk_nonfinite);
  c.receive_timestamp_us = clock_.now_us();
  c.handoff_mono_us = monotonic_us();
  if (links_.chunks.publish(c)) counters_.chunks_superseded.fetch_add(1);
  if (!sim_clock_) {  // transport latency, on the shared wall clock
    std::lock_guard<std::mutex> lk(lat_mu_);
    lat_wire_[lat_count_ % kLatRing] = t_entry - c.publish_timestamp_us;
    lat_decode_[lat_count_ % kLatRing] = c.receive_timestamp_us - t_entry;
    ++lat_count_;
  }
}

void LcmBridge::on_operator(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  egolcm::operator_command_t m{};
  if (!decode(rbuf, m))
    return reject(ch_.operator_command + ": undecodable message (wrong type?)", counters_.rejected_messages);
  if (m.command < egolcm::operator_command_t::START || m.command > egolcm::operator_command_t::RESET)
    return reject(ch_.operator_command + ": unknown command " + std::to_string(m.command) +
                      " (1 START, 2 HOLD, 3 ESTOP, 4 RESET)",
                  counters_.rejected_messages);
  counters_.operator_commands.fetch_add(1);
  OperatorCommand c{m.timestamp_us, static_cast<OperatorAction>(m.command)};
  if (!links_.operator_commands.try_push(c))
    reject(ch_.operator_command + ": dropped, the queue to the control thread is full", counters_.queue_full_drops);
}

void LcmBridge::on_clock(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  egolcm::sim_clock_t m{};
  if (!decode(rbuf, m))
    return reject(ch_.sim_clock + ": undecodable message (wrong type?)", counters_.rejected_messages);
  const int64_t cur = sim_clock_->now_us();
  switch (gate_->offer(m.timestamp_us)) {
    case SimClockGate::Verdict::kAccepted: break;
    case SimClockGate::Verdict::kJumpUnconfirmed:
      return reject(ch_.sim_clock + ": jumped " + std::to_string((m.timestamp_us - cur) / 1000) +
                        " ms ahead (ignored unless the next ticks confirm it)",
                    counters_.rejected_messages);
    case SimClockGate::Verdict::kBackwards:
      return reject(ch_.sim_clock + ": time went backwards (" + std::to_string(m.timestamp_us) + " us)",
                    counters_.rejected_messages);
  }
  counters_.clock_ticks.fetch_add(1);
}

void LcmBridge::publish_loop() {
  egolcm::joint_command_t jm{};
  egolcm::locomotion_command_t lm{};
  auto publish_loco = [&](const LocoCommand& c) {
    lm.timestamp_us = c.timestamp_us;
    lm.seq = c.seq;
    lm.vx = c.vx;
    lm.vy = c.vy;
    lm.yaw_rate = c.yaw_rate;
    lm.base_height = c.base_height;
    lcm_.publish(ch_.locomotion_command, &lm);
  };
  JointCommand jc;
  LocoCommand lc;
  StatusSnapshot st;
  uint32_t seen = links_.out_signal.load(std::memory_order_acquire);
  while (true) {
    bool any = false;
    while (links_.joint_out.try_pop(jc)) {
      any = true;
      jm.timestamp_us = jc.timestamp_us;
      jm.seq = jc.seq;
      std::copy(jc.q.begin(), jc.q.end(), jm.q);
      std::copy(jc.dq.begin(), jc.dq.end(), jm.dq);
      std::copy(jc.kp.begin(), jc.kp.end(), jm.kp);
      std::copy(jc.kd.begin(), jc.kd.end(), jm.kd);
      std::copy(jc.hand_q.begin(), jc.hand_q.end(), jm.hand_q);
      std::copy(jc.hand_kp.begin(), jc.hand_kp.end(), jm.hand_kp);
      std::copy(jc.hand_kd.begin(), jc.hand_kd.end(), jm.hand_kd);
      // Locomotion first: a lock-step simulator steps on the joint command.
      if (links_.loco_out.try_pop(lc)) publish_loco(lc);
      lcm_.publish(ch_.joint_command, &jm);
    }
    while (links_.loco_out.try_pop(lc)) {
      any = true;
      publish_loco(lc);
    }
    while (links_.status_out.try_pop(st)) {
      any = true;
      publish_status(st);
    }
    if (any) continue;
    if (!running_.load()) break;
    links_.out_signal.wait(seen, std::memory_order_acquire);
    seen = links_.out_signal.load(std::memory_order_acquire);
  }
}

void LcmBridge::publish_status(const StatusSnapshot& s) {
  egolcm::controller_status_t m{};
  m.timestamp_us = s.timestamp_us;
  m.mode = static_cast<int8_t>(s.mode);
  m.mode_name = mode_name(s.mode);
  m.mode_since_us = s.mode_since_us;
  m.mode_reason = s.mode_reason;
  m.cycles = s.cycles;
  m.overruns = s.overruns;
  m.chunks_received = counters_.chunks.load();
  m.chunks_accepted = s.chunks_accepted;
  m.reject_stale = s.reject_stale;
  m.reject_nonfinite = s.reject_nonfinite + counters_.rejected_chunk_nonfinite.load();
  m.reject_shape = s.reject_shape + counters_.rejected_chunk_shape.load();
  m.reject_bounds = s.reject_bounds;
  m.chunks_rejected = m.reject_stale + m.reject_nonfinite + m.reject_shape + m.reject_bounds;
  m.messages_rejected = counters_.rejected_messages.load();
  m.queue_drops = counters_.queue_full_drops.load() + links_.output_drops.load();
  m.chunks_superseded = counters_.chunks_superseded.load();
  m.states_out_of_order = s.states_out_of_order;
  m.ik_unreachable = s.ik_unreachable;
  m.active_chunk_seq = s.active_chunk_seq;
  m.last_chunk_age_us = s.last_chunk_age_us;
  m.state_age_us = s.state_age_us;
  m.cycle_mean_us = s.cycle_mean_us;
  m.cycle_p99_us = s.cycle_p99_us;
  m.cycle_max_us = s.cycle_max_us;
  m.realtime_priority = s.realtime_priority;
  m.memory_locked = s.memory_locked;
  const ChunkLatencyBreakdown lat = chunk_latency();
  m.chunk_latency_p50_us = lat.total_p50_us;
  m.chunk_latency_p99_us = lat.total_p99_us;
  m.chunk_wire_p50_us = lat.wire_p50_us;
  m.chunk_wire_p99_us = lat.wire_p99_us;
  m.chunk_decode_p50_us = lat.decode_p50_us;
  m.chunk_decode_p99_us = lat.decode_p99_us;
  m.chunk_pickup_p50_us = s.chunk_pickup_p50_us;
  m.chunk_pickup_p99_us = s.chunk_pickup_p99_us;
  // The newest error wins, the control thread's (chunk rules, IK, mode) or the bridge's (messages):
  // both are numbered from one sequence (LoopLinks::error_seq).
  {
    std::lock_guard<std::mutex> lk(err_mu_);
    const bool controller_newer = s.error_seq > last_error_seq_;
    m.last_error = controller_newer ? std::string(s.last_error) : last_error_;
    m.last_error_us = controller_newer ? s.last_error_us : last_error_us_;
    m.error_count = std::max(s.error_seq, last_error_seq_);
  }
  lcm_.publish(ch_.controller_status, &m);
}

}  // namespace egohumanoid
