// The bridge's loop: see bridge.hpp. One thread; not a hard real-time loop (LCM and DDS calls
// allocate), but every controller command is converted and written as soon as it is handled.

#include "dds_bridge/bridge.hpp"
#include <poll.h>
#include <time.h>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include "dds_bridge/bridge_config.hpp"
#include "dds_bridge/convert.hpp"
#include "dds_bridge/dds_link.hpp"
#include "dds_bridge/loco_rpc.hpp"
#include "dds_bridge/safety.hpp"
#include "egohumanoid/robot_model.hpp"
#include "egolcm/dds_bridge_status_t.hpp"
#include "egolcm/joint_command_t.hpp"
#include "egolcm/locomotion_command_t.hpp"
#include "egolcm/robot_state_t.hpp"

namespace egohumanoid::dds {
namespace {

int64_t realtime_us() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

JointLimitsTable limits_from(const RobotModel& m) {
  JointLimitsTable t;
  for (int i = 0; i < kBody; ++i) {
    const auto& l = m.body_limits(i);
    const auto k = static_cast<std::size_t>(i);
    t.lower[k] = l.lower_rad, t.upper[k] = l.upper_rad, t.velocity[k] = l.velocity_rad_s;
  }
  for (int i = 0; i < kHand; ++i) {
    const auto& l = m.hand_limits(i);
    t.hand_lower[static_cast<std::size_t>(i)] = l.lower_rad, t.hand_upper[static_cast<std::size_t>(i)] = l.upper_rad;
  }
  return t;
}

// Everything the loop owns; one thread.
class Bridge {
 public:
  Bridge(const BridgeOptions& a, const BridgeConfig& cfg, const RobotModel& model, const std::atomic<bool>& stop)
      : a_(a), stop_(stop), cfg_(cfg), core_(cfg, limits_from(model)), link_(cfg, a.dry_run),
        rpc_(link_, DdsLink::kSport, cfg.loco_rpc_timeout_ms),
        switcher_(link_, DdsLink::kMotionSwitcher, cfg.loco_rpc_timeout_ms), lcm_(a.lcm_url) {
    if (!lcm_.good()) throw std::runtime_error("LCM cannot start on " + a.lcm_url);
    ch_state_ = "EGO_ROBOT_STATE" + a.suffix;
    ch_status_ = "EGO_DDS_BRIDGE_STATUS" + a.suffix;
    lcm_.subscribe("EGO_JOINT_CMD" + a.suffix, &Bridge::on_joint, this);
    lcm_.subscribe("EGO_LOCO_CMD" + a.suffix, &Bridge::on_loco, this);
  }

  // lowcmd mode drives the legs too: refuse unless the robot says its built-in controller is
  // released (motion_switcher CheckMode answers with an empty name; "ai" while it walks).
  bool lowcmd_allowed(std::string& why) {
    const int64_t t0 = realtime_us(), limit = static_cast<int64_t>(5 * cfg_.loco_rpc_timeout_ms * 1e3);
    int64_t id = -1, t_sent = 0;
    std::string data;
    while (realtime_us() - t0 < limit && !stop_.load()) {
      if (link_.request_matched(DdsLink::kMotionSwitcher) && realtime_us() - t_sent > 250'000) {
        id = switcher_.send(kApiCheckMode, "{}", realtime_us());
        t_sent = realtime_us();
      }
      switcher_.poll(realtime_us());
      if (switcher_.response_data(id, data)) {
        const auto p = data.find("\"name\"");
        const auto q1 = p == std::string::npos ? p : data.find('"', data.find(':', p) + 1);
        const auto q2 = q1 == std::string::npos ? q1 : data.find('"', q1 + 1);
        const std::string name = q2 == std::string::npos ? "?" : data.substr(q1 + 1, q2 - q1 - 1);
        if (name.empty()) return true;
        why = "the robot's built-in controller is active (motion_switcher mode '" + name +
              "'): release it (debug mode) before using dds.mode lowcmd, or use arm_sdk";
        return false;
      }
      timespec ts{0, 10'000'000};
      nanosleep(&ts, nullptr);
    }
    why = "no answer from motion_switcher CheckMode: cannot confirm the built-in controller is released";
    return false;
  }

  int run() {
    if (cfg_.mode == "lowcmd" && !a_.dry_run) {
      std::string why;
      if (!lowcmd_allowed(why)) {
        std::fprintf(stderr, "ego_dds_bridge: refusing dds.mode lowcmd: %s\n", why.c_str());
        return 3;
      }
    }
    const int64_t period_us = static_cast<int64_t>(std::llround(1e6 / cfg_.rate_hz));
    const int64_t status_us = static_cast<int64_t>(std::llround(1e6 / cfg_.status_rate_hz));
    const int64_t wall0 = realtime_us();
    int64_t t_tick = 0, t_status = 0;
    bool fsm_sent = false;
    pollfd pfd{lcm_.getFileno(), POLLIN, 0};
    while (true) {
      // Wait at most 1 ms for LCM, then handle everything pending (each command goes out at once).
      for (int rc = poll(&pfd, 1, 1), n = 0; rc > 0 && n < 64; rc = poll(&pfd, 1, 0), ++n) lcm_.handle();
      take_hand_states();
      const bool new_state = take_states();
      rpc_.poll(now());
      if (unforwarded_ && stand_height_known()) {  // the state held back for the stand height
        unforwarded_ = false;
        publish_state(now());
      }
      if (cfg_.loco_enabled && !fsm_sent && cfg_.loco_startup_fsm_id >= 0 && core_.counters().states > 0 &&
          link_.request_matched()) {
        rpc_.send(kApiSetFsmId, data_json(cfg_.loco_startup_fsm_id), now());  // start-up: walking mode
        fsm_sent = true;
      }
      const bool duration_over = a_.duration_s > 0 && realtime_us() - wall0 > static_cast<int64_t>(a_.duration_s * 1e6);
      if ((stop_.load() || duration_over) && !stop_requested_) {
        stop_requested_ = true;
        core_.request_stop(stop_.load() ? "stop requested (signal)" : "--duration-s reached", now());
      }
      // Timer-driven cycle: every period (wall clock) or on each new state tick (sim clock).
      const int64_t t = now();
      if (a_.sim_clock ? new_state : t - t_tick >= period_us) {
        t_tick = t;
        cycle(t, false, t);
      }
      if (t - t_status >= status_us || tripped_reported_ != core_.tripped()) {
        t_status = t;
        tripped_reported_ = core_.tripped();
        publish_status(t);
      }
      if (stop_requested_ && (core_.finished() || core_.phase() == Phase::kDamping)) break;
      // Lock-step: time only moves with the fake's states; once it is gone there is nothing to ramp.
      if (new_state) wall_last_state_ = realtime_us();
      if (stop_requested_ && a_.sim_clock && realtime_us() - wall_last_state_ > 500'000) break;
    }
    publish_status(now());
    if (!a_.summary.empty()) write_summary();
    if (!a_.quiet) {
      const auto& c = core_.counters();
      std::fprintf(stderr,
                   "ego_dds_bridge: %s; states %lld (bad CRC %lld, rejected %lld), commands %lld, LowCmd_ sent %lld, "
                   "loco requests %lld (errors %lld)%s%s\n",
                   phase_name(core_.phase()), static_cast<long long>(c.states), static_cast<long long>(bad_crc_),
                   static_cast<long long>(bad_state_), static_cast<long long>(c.commands),
                   static_cast<long long>(body_sent_), static_cast<long long>(rpc_.sent()),
                   static_cast<long long>(rpc_.errors()), core_.tripped() ? "; trip: " : "",
                   core_.trip_reason().c_str());
    }
    return 0;
  }

 private:
  int64_t now() const { return a_.sim_clock ? sim_now_us_ : realtime_us(); }

  void error(const std::string& e) {
    last_error_ = e;
    if (!a_.quiet && ++errors_logged_ <= 20) std::fprintf(stderr, "ego_dds_bridge: %s\n", e.c_str());
  }

  void on_joint(const lcm::ReceiveBuffer*, const std::string&, const egolcm::joint_command_t* m) {
    JointCommand c;
    c.timestamp_us = m->timestamp_us;
    c.seq = m->seq;
    for (std::size_t i = 0; i < static_cast<std::size_t>(kBody); ++i)
      c.q[i] = m->q[i], c.dq[i] = m->dq[i], c.kp[i] = m->kp[i], c.kd[i] = m->kd[i];
    for (std::size_t i = 0; i < static_cast<std::size_t>(kHand); ++i)
      c.hand_q[i] = m->hand_q[i], c.hand_kp[i] = m->hand_kp[i], c.hand_kd[i] = m->hand_kd[i];
    std::string why;
    const int64_t t = now();
    if (!core_.on_joint_command(c, t, why)) return error(why);
    cycle(t, true, m->timestamp_us);
  }

  void on_loco(const lcm::ReceiveBuffer*, const std::string&, const egolcm::locomotion_command_t* m) {
    LocoCommand c;
    c.timestamp_us = m->timestamp_us;
    c.vx = m->vx, c.vy = m->vy, c.yaw_rate = m->yaw_rate, c.base_height = m->base_height;
    core_.on_loco_command(c, now());
  }

  void take_hand_states() {
    for (int side = 0; side < 2; ++side) {
      void* samples[8] = {nullptr};
      dds_sample_info_t infos[8];
      const dds_return_t n = dds_take(link_.hand_state_reader(side), samples, infos, 8, 8);
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        std::string why;
        if (decode_handstate(*static_cast<const unitree_hg_msg_dds__HandState_*>(samples[i]), side, cfg_, state_, why))
          ++hand_states_;
        else ++hand_rejected_, error(why);
      }
      if (n > 0) dds_return_loan(link_.hand_state_reader(side), samples, n);
    }
  }

  bool take_states() {
    void* samples[32] = {nullptr};
    dds_sample_info_t infos[32];
    const dds_return_t n = dds_take(link_.lowstate_reader(), samples, infos, 32, 32);
    bool any = false;
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto& s = *static_cast<const unitree_hg_msg_dds__LowState_*>(samples[i]);
      Measured m;
      std::string why;
      const StateReject r = decode_lowstate(s, m, state_, why);
      if (r != StateReject::kNone) {
        (r == StateReject::kCrc ? bad_crc_ : bad_state_)++;
        error(why);
        continue;
      }
      if (a_.sim_clock) {
        const int64_t t = static_cast<int64_t>(s.tick) * 1000;
        if (t < sim_now_us_) {  // the fake's time never goes back: a stale or forged sample
          ++bad_state_, error("LowState_ tick went backwards: dropped");
          continue;
        }
        sim_now_us_ = t;
      }
      mode_machine_ = s.mode_machine;
      const int64_t t = now();
      core_.on_state(m, t);
      any = true;
      unforwarded_ = !stand_height_known();
      if (!unforwarded_) publish_state(t);
    }
    if (n > 0) dds_return_loan(link_.lowstate_reader(), samples, n);
    return any;
  }

  // The robot reports no pelvis height: robot_state_t's base_pos z is the LocoClient's stand height
  // (GetStandHeight once at start-up, then what SetStandHeight set), so the controller's height
  // target starts where the robot is. States are not forwarded until it is known (or timed out).
  bool stand_height_known() {
    if (height_known_) return true;
    const int64_t wall = realtime_us();
    if (!cfg_.loco_enabled || !link_.can_publish()) {  // dry run or no locomotion: the configured height
      height_ = cfg_.standing_height_m;
      return height_known_ = true;
    }
    if (t_height_req_ == 0) t_height_req_ = wall;
    if (link_.request_matched() && wall - t_height_sent_ > 250'000) {  // (re)ask until answered
      height_req_ = rpc_.send(kApiGetStandHeight, "{}", now());
      t_height_sent_ = wall;
    }
    std::string data;
    double h = 0;
    if (rpc_.response_data(height_req_, data) && json_number(data, "data", h) && h > 0.2 && h < 1.2) {
      height_ = h;
      return height_known_ = true;
    }
    if (static_cast<double>(wall - t_height_req_) > 5 * cfg_.loco_rpc_timeout_ms * 1e3) {  // discovery included
      height_ = cfg_.standing_height_m;
      error("GetStandHeight gave no height in time: reporting the configured standing_height_m");
      return height_known_ = true;
    }
    return false;
  }

  void cycle(int64_t t, bool event, int64_t stamp) {
    const Phase before = core_.phase();
    Outputs o = core_.step(t, event);
    if (a_.sim_clock && !event && core_.phase() == Phase::kStopped && mode_machine_ >= 0) {
      // Lock-step only: the fake steps on stamped commands, so a stopped bridge still ticks it with
      // weight 0 (the built-in controller holds the arms). A real robot gets nothing more.
      o.publish_body = true;
      o.weight = 0;
    }
    if (core_.phase() != before && !a_.quiet)
      std::fprintf(stderr, "ego_dds_bridge: %s -> %s%s%s\n", phase_name(before), phase_name(core_.phase()),
                   core_.tripped() ? ": " : "", core_.trip_reason().c_str());
    weight_ = o.weight;
    if (o.publish_body) {
      unitree_hg_msg_dds__LowCmd_ cmd;
      encode_lowcmd(o, cfg_, mode_machine_ < 0 ? 0 : static_cast<uint8_t>(mode_machine_),
                    a_.sim_clock || a_.stamp ? stamp : 0, cmd);
      if (link_.can_publish()) {
        if (link_.write_body(cmd)) ++body_sent_;
        else error("DDS write of " + link_.body_topic() + " failed");
      }
    }
    if (o.publish_hands) {
      for (int side = 0; side < 2; ++side) {
        unitree_hg_msg_dds__MotorCmd_ motors[7];
        unitree_hg_msg_dds__HandCmd_ hc;
        encode_handcmd(o, side, cfg_, motors, hc);
        if (link_.can_publish() && link_.write_hand(side, hc)) ++hand_sent_;
      }
    }
    loco(o, t);
  }

  // SetVelocity when the command changes or every resend period while active; zero at once on a trip.
  void loco(const Outputs& o, int64_t t) {
    if (!cfg_.loco_enabled) return;
    const bool active = o.loco_active;
    if (!active) {
      if (loco_was_active_) {
        rpc_.send(kApiSetVelocity, velocity_json(0, 0, 0, cfg_.loco_request_duration_s), t);
        loco_was_active_ = false;
      }
      return;
    }
    const bool changed =
        std::abs(o.vx - vel_[0]) > 1e-4 || std::abs(o.vy - vel_[1]) > 1e-4 || std::abs(o.yaw_rate - vel_[2]) > 1e-4;
    const double since_ms = static_cast<double>(t - t_vel_) * 1e-3;
    if (!loco_was_active_ || (changed && since_ms >= cfg_.loco_min_period_ms) ||
        since_ms >= cfg_.loco_resend_period_ms) {
      rpc_.send(kApiSetVelocity, velocity_json(o.vx, o.vy, o.yaw_rate, cfg_.loco_request_duration_s), t);
      vel_ = {o.vx, o.vy, o.yaw_rate};
      t_vel_ = t;
      loco_was_active_ = true;
    }
    if (cfg_.loco_stand_height && o.base_height > 0 && std::abs(o.base_height - height_sent_) > 0.005 &&
        static_cast<double>(t - t_height_) >= cfg_.loco_resend_period_ms * 1e3) {
      if (rpc_.send(kApiSetStandHeight, data_json(o.base_height), t) >= 0) height_ = o.base_height;
      height_sent_ = o.base_height;
      t_height_ = t;
    }
  }

  void publish_state(int64_t t) {
    egolcm::robot_state_t m{};
    m.timestamp_us = t;
    m.seq = state_seq_++;
    for (std::size_t i = 0; i < static_cast<std::size_t>(kBody); ++i)
      m.q[i] = state_.q[i], m.dq[i] = state_.dq[i], m.tau[i] = state_.tau[i];
    for (std::size_t i = 0; i < static_cast<std::size_t>(kHand); ++i)
      m.hand_q[i] = state_.hand_q[i], m.hand_dq[i] = state_.hand_dq[i];
    for (std::size_t i = 0; i < 3; ++i)
      m.base_pos[i] = state_.base_pos[i], m.base_lin_vel[i] = state_.base_lin_vel[i],
      m.base_ang_vel[i] = state_.base_ang_vel[i];
    for (std::size_t i = 0; i < 4; ++i) m.base_quat[i] = state_.base_quat[i];
    m.base_pos[2] = height_;
    lcm_.publish(ch_state_, &m);
  }

  void write_summary() const {
    const auto& c = core_.counters();
    std::string reason = core_.trip_reason(), err = last_error_.empty() ? rpc_.last_error() : last_error_;
    for (std::string* str : {&reason, &err})
      for (char& ch : *str)
        if (ch == '"' || ch == '\\' || static_cast<unsigned char>(ch) < 0x20) ch = '\'';
    FILE* f = std::fopen(a_.summary.c_str(), "w");
    if (!f) return;
    std::fprintf(f,
                 "{\"phase\": \"%s\", \"mode\": \"%s\", \"dry_run\": %s, \"states\": %lld, \"states_bad_crc\": %lld, "
                 "\"states_rejected\": %lld, \"hand_states\": %lld, \"hand_states_rejected\": %lld, "
                 "\"joint_commands\": %lld, \"commands_rejected\": %lld, \"targets_clamped\": %lld, "
                 "\"steps_limited\": %lld, \"body_cmds_sent\": %lld, \"hand_cmds_sent\": %lld, "
                 "\"loco_requests_sent\": %lld, \"loco_errors\": %lld, \"tripped\": %s, \"trip_reason\": \"%s\", "
                 "\"last_error\": \"%s\"}\n",
                 phase_name(core_.phase()), cfg_.mode.c_str(), a_.dry_run ? "true" : "false",
                 static_cast<long long>(c.states), static_cast<long long>(bad_crc_), static_cast<long long>(bad_state_),
                 static_cast<long long>(hand_states_), static_cast<long long>(hand_rejected_),
                 static_cast<long long>(c.commands), static_cast<long long>(c.commands_rejected),
                 static_cast<long long>(c.targets_clamped), static_cast<long long>(c.steps_limited),
                 static_cast<long long>(body_sent_), static_cast<long long>(hand_sent_),
                 static_cast<long long>(rpc_.sent()), static_cast<long long>(rpc_.errors()),
                 core_.tripped() ? "true" : "false", reason.c_str(), err.c_str());
    std::fclose(f);
  }

  void publish_status(int64_t t) {
    const auto& c = core_.counters();
    egolcm::dds_bridge_status_t s{};
    s.timestamp_us = t;
    s.phase = phase_name(core_.phase());
    s.mode = cfg_.mode;
    s.dry_run = a_.dry_run;
    s.weight = weight_;
    s.mode_machine = static_cast<int16_t>(mode_machine_);
    s.states = c.states, s.states_bad_crc = bad_crc_, s.states_rejected = bad_state_;
    s.hand_states = hand_states_, s.hand_states_rejected = hand_rejected_;
    s.joint_commands = c.commands, s.commands_rejected = c.commands_rejected;
    s.targets_clamped = c.targets_clamped, s.steps_limited = c.steps_limited;
    s.body_cmds_sent = body_sent_, s.hand_cmds_sent = hand_sent_;
    s.loco_requests_sent = rpc_.sent(), s.loco_errors = rpc_.errors();
    s.tripped = core_.tripped();
    s.trip_reason = core_.trip_reason();
    s.last_error = !rpc_.last_error().empty() && last_error_.empty() ? rpc_.last_error() : last_error_;
    lcm_.publish(ch_status_, &s);
  }

  const BridgeOptions& a_;
  const std::atomic<bool>& stop_;
  BridgeConfig cfg_;
  SafetyCore core_;
  DdsLink link_;
  LocoRpc rpc_, switcher_;
  lcm::LCM lcm_;
  std::string ch_state_, ch_status_, last_error_;
  RobotState state_{};
  int64_t wall_last_state_ = 0, sim_now_us_ = 0, state_seq_ = 0, t_vel_ = 0, t_height_ = 0;
  int mode_machine_ = -1, errors_logged_ = 0;
  int64_t bad_crc_ = 0, bad_state_ = 0, hand_states_ = 0, hand_rejected_ = 0, body_sent_ = 0, hand_sent_ = 0;
  double weight_ = 0, height_ = 0, height_sent_ = 0;
  bool height_known_ = false, unforwarded_ = false;
  int64_t height_req_ = -1, t_height_req_ = 0, t_height_sent_ = 0;
  std::array<double, 3> vel_{};
  bool loco_was_active_ = false, stop_requested_ = false, tripped_reported_ = false;
};

}  // namespace

int run_bridge(const BridgeOptions& opt, const BridgeConfig& cfg, const RobotModel& model,
               const std::atomic<bool>& stop) {
  Bridge bridge(opt, cfg, model, stop);
  if (!opt.quiet)
    std::fprintf(stderr, "ego_dds_bridge: mode %s, domain %d on '%s', clock %s%s, lcm %s suffix '%s'\n",
                 cfg.mode.c_str(), cfg.domain_id, cfg.network_interface.c_str(), opt.sim_clock ? "sim" : "wall",
                 opt.dry_run ? ", DRY RUN (nothing published to DDS)" : "", opt.lcm_url.c_str(), opt.suffix.c_str());
  return bridge.run();
}

}  // namespace egohumanoid::dds
