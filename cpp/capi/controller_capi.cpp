// C ABI shim for the in-process lock-step controller (ego_controller.h): the lock-step controller
// process (cpp/apps/ego_controller.cpp --clock sim) without its LCM bridge. The bridge's part that
// is not transport is kept: its input checks (loop/input_checks.hpp), its clock gate
// (loop/sim_clock_gate.hpp), its counters and the newest-error choice of its status.

#include "ego_controller.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "capi_util.hpp"
#include "egohumanoid/robot_model.hpp"
#include "loop/clock.hpp"
#include "loop/control_loop.hpp"
#include "loop/controller.hpp"
#include "loop/controller_config.hpp"
#include "loop/input_checks.hpp"
#include "loop/loop_links.hpp"
#include "loop/sim_clock_gate.hpp"

using namespace egohumanoid;

struct ego_controller {
  ControllerConfig cfg;
  std::unique_ptr<RobotModel> model;
  std::unique_ptr<Controller> ctl;
  std::unique_ptr<LoopLinks> links;
  ExternalClock clock;
  std::optional<SimClockGate> gate;
  std::unique_ptr<ControlLoop> loop;
  int64_t period_us = 0;
  bool begun = false;
  // the LCM bridge's counters that the status reports
  int64_t messages_rejected = 0, chunks_received = 0, chunks_superseded = 0;
  int64_t rejected_chunk_shape = 0, rejected_chunk_nonfinite = 0;
  // the newest error of either side, numbered from LoopLinks::error_seq as in the bridge
  int64_t controller_errors_seen = 0, controller_error_seq = 0;
  int64_t input_error_seq = 0, input_error_us = -1;
  std::string input_error;
  ChunkMessage chunk{};

  int reject(int64_t& counter, std::string what) {
    ++counter;
    input_error = what;
    input_error_seq = links->next_error_seq();
    input_error_us = clock.started() ? clock.now_us() : -1;
    return capi::fail(EGO_REJECTED, std::move(what));
  }
};

namespace {

template <size_t N>
void copy_in(const double* src, std::array<double, N>& dst) {
  std::copy_n(src, N, dst.begin());
}
template <size_t N>
void copy_out(const std::array<double, N>& src, double* dst) {
  std::copy_n(src.begin(), N, dst);
}

void to_c(const JointCommand& j, ego_joint_command& o) {
  o.timestamp_us = j.timestamp_us;
  o.seq = j.seq;
  copy_out(j.q, o.q);
  copy_out(j.dq, o.dq);
  copy_out(j.kp, o.kp);
  copy_out(j.kd, o.kd);
  copy_out(j.hand_q, o.hand_q);
  copy_out(j.hand_kp, o.hand_kp);
  copy_out(j.hand_kd, o.hand_kd);
}

void to_c(const LocoCommand& l, ego_loco_command& o) {
  o.timestamp_us = l.timestamp_us;
  o.seq = l.seq;
  o.vx = l.vx;
  o.vy = l.vy;
  o.yaw_rate = l.yaw_rate;
  o.base_height = l.base_height;
}

}  // namespace

extern "C" {

int ego_controller_struct_sizes(int* out, int n) {
  if (out == nullptr || n < 4) return capi::fail(EGO_ERR_ARG, "ego_controller_struct_sizes: need an int[4] buffer");
  out[0] = static_cast<int>(sizeof(ego_robot_state));
  out[1] = static_cast<int>(sizeof(ego_joint_command));
  out[2] = static_cast<int>(sizeof(ego_loco_command));
  out[3] = static_cast<int>(sizeof(ego_controller_status));
  return EGO_OK;
}

int ego_controller_create(const char* config_path, const char* urdf_path, ego_controller** out) {
  return capi::guarded("ego_controller_create", [&]() -> int {
    if (config_path == nullptr || out == nullptr)
      return capi::fail(EGO_ERR_ARG, "ego_controller_create: config_path and out are required");
    *out = nullptr;
    auto h = std::make_unique<ego_controller>();
    try {
      h->cfg = load_controller_config(resolve_repo_path(config_path));
      const std::string urdf = resolve_repo_path(urdf_path != nullptr ? std::string(urdf_path) : h->cfg.urdf);
      h->model = std::make_unique<RobotModel>(RobotModel::from_urdf_file(urdf));
      h->ctl = std::make_unique<Controller>(h->cfg, *h->model);
    } catch (const std::exception& e) {
      return capi::fail(EGO_ERR_FILE, std::string("ego_controller_create: ") + e.what());
    }
    h->links = std::make_unique<LoopLinks>();
    h->gate.emplace(h->clock, static_cast<int64_t>(h->cfg.max_clock_jump_ms * 1000.0));
    const LoopTiming timing = LoopTiming::from_config(h->cfg);
    h->period_us = timing.period_us;
    h->loop = std::make_unique<ControlLoop>(*h->ctl, *h->links, h->clock, timing);
    *out = h.release();
    return EGO_OK;
  });
}

void ego_controller_destroy(ego_controller* controller) { delete controller; }

int ego_controller_period_us(const ego_controller* h, int64_t* out) {
  if (h == nullptr || out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_controller_period_us: NULL argument");
  *out = h->period_us;
  return EGO_OK;
}

int ego_controller_push_state(ego_controller* h, const ego_robot_state* st) {
  return capi::guarded("ego_controller_push_state", [&]() -> int {
    if (h == nullptr || st == nullptr) return capi::fail(EGO_ERR_ARG, "ego_controller_push_state: NULL argument");
    RobotState s;
    s.timestamp_us = st->timestamp_us;
    copy_in(st->q, s.q);
    copy_in(st->dq, s.dq);
    copy_in(st->tau, s.tau);
    copy_in(st->hand_q, s.hand_q);
    copy_in(st->hand_dq, s.hand_dq);
    copy_in(st->base_pos, s.base_pos);
    copy_in(st->base_quat, s.base_quat);
    copy_in(st->base_lin_vel, s.base_lin_vel);
    copy_in(st->base_ang_vel, s.base_ang_vel);
    char why[160];
    if (!check_robot_state(s, why, sizeof why))
      return h->reject(h->messages_rejected, std::string("robot state: ") + why);
    if (!h->links->states.try_push(s))
      return h->reject(h->messages_rejected,
                       "robot state: dropped, the queue to the control cycle is full (step the "
                       "controller between states)");
    return EGO_OK;
  });
}

int ego_controller_push_chunk(ego_controller* h, int64_t seq, int64_t obs_timestamp_us, int64_t publish_timestamp_us,
                              float step_period_s, int num_steps, int action_dim, const float* actions) {
  return capi::guarded("ego_controller_push_chunk", [&]() -> int {
    if (h == nullptr || actions == nullptr) return capi::fail(EGO_ERR_ARG, "ego_controller_push_chunk: NULL argument");
    ++h->chunks_received;
    if (!chunk_shape_fits(num_steps, action_dim))
      return h->reject(h->rejected_chunk_shape, "action chunk: shape (" + std::to_string(num_steps) + ", " +
                                                    std::to_string(action_dim) +
                                                    ") is not (<= " + std::to_string(kMaxChunkSteps) + ", " +
                                                    std::to_string(spec::kActionDim) + ")");
    if (!chunk_step_period_ok(step_period_s))
      return h->reject(h->rejected_chunk_nonfinite, "action chunk: step_period_s must be finite and > 0");
    ChunkMessage& c = h->chunk;
    c.seq = seq;
    c.obs_timestamp_us = obs_timestamp_us;
    c.publish_timestamp_us = publish_timestamp_us;
    c.step_period_s = step_period_s;
    c.num_steps = num_steps;
    c.action_dim = action_dim;
    std::copy_n(actions, static_cast<size_t>(num_steps) * static_cast<size_t>(action_dim), c.actions.begin());
    c.receive_timestamp_us = h->clock.started() ? h->clock.now_us() : 0;
    c.handoff_mono_us = monotonic_us();
    if (h->links->chunks.publish(c)) ++h->chunks_superseded;
    return EGO_OK;
  });
}

int ego_controller_push_operator(ego_controller* h, int64_t timestamp_us, int action) {
  return capi::guarded("ego_controller_push_operator", [&]() -> int {
    if (h == nullptr) return capi::fail(EGO_ERR_ARG, "ego_controller_push_operator: NULL handle");
    if (action < static_cast<int>(OperatorAction::kStart) || action > static_cast<int>(OperatorAction::kReset))
      return h->reject(h->messages_rejected, "operator command: unknown command " + std::to_string(action) +
                                                 " (1 START, 2 HOLD, 3 ESTOP, 4 RESET)");
    if (!h->links->operator_commands.try_push({timestamp_us, static_cast<OperatorAction>(action)}))
      return h->reject(h->messages_rejected, "operator command: dropped, the queue to the control cycle is full");
    return EGO_OK;
  });
}

int ego_controller_step(ego_controller* h, int64_t t_us, ego_joint_command* jc, ego_loco_command* lc, int* produced) {
  return capi::guarded("ego_controller_step", [&]() -> int {
    if (h == nullptr) return capi::fail(EGO_ERR_ARG, "ego_controller_step: NULL handle");
    if (produced != nullptr) *produced = 0;
    const int64_t before = h->clock.now_us();
    switch (h->gate->offer(t_us)) {
      case SimClockGate::Verdict::kAccepted: break;
      case SimClockGate::Verdict::kJumpUnconfirmed:
        return h->reject(h->messages_rejected, "sim clock: jumped " + std::to_string((t_us - before) / 1000) +
                                                   " ms ahead (ignored unless the next ticks confirm it)");
      case SimClockGate::Verdict::kBackwards:
        return h->reject(h->messages_rejected, "sim clock: time went backwards (" + std::to_string(t_us) + " us)");
    }
    const int64_t now = h->clock.now_us();
    const int64_t P = h->period_us;
    JointCommand j;
    LocoCommand l;
    StatusSnapshot s;
    // ControlLoop::run_once waits for its deadline on the clock: call it only for cycles already due
    // (the first deadline is the clock's time rounded up to a period, as in run_once).
    while (h->begun ? h->loop->next_deadline_us() <= now : (now + P - 1) / P * P <= now) {
      if (!h->loop->run_once()) break;
      h->begun = true;
      bool got = false;
      while (h->links->joint_out.try_pop(j)) got = true;
      while (h->links->loco_out.try_pop(l)) got = true;
      while (h->links->status_out.try_pop(s)) {
      }
      if (got) {
        if (jc != nullptr) to_c(j, *jc);
        if (lc != nullptr) to_c(l, *lc);
        if (produced != nullptr) *produced = 1;
      }
      const int64_t n = h->ctl->error_count();
      if (n != h->controller_errors_seen) {  // the cycle numbered its new errors (ControlLoop::note_errors)
        h->controller_errors_seen = n;
        h->controller_error_seq = h->links->error_seq.load();
      }
    }
    return EGO_OK;
  });
}

int ego_controller_status_get(const ego_controller* h, int64_t t_us, ego_controller_status* out) {
  return capi::guarded("ego_controller_status_get", [&]() -> int {
    if (h == nullptr || out == nullptr) return capi::fail(EGO_ERR_ARG, "ego_controller_status_get: NULL argument");
    const StatusSnapshot s = h->ctl->status(t_us);
    ego_controller_status o{};
    o.timestamp_us = s.timestamp_us;
    o.mode = static_cast<int32_t>(s.mode);
    o.mode_since_us = s.mode_since_us;
    o.cycles = s.cycles;
    o.overruns = s.overruns;
    o.chunks_received = h->chunks_received;
    o.chunks_accepted = s.chunks_accepted;
    o.reject_stale = s.reject_stale;
    o.reject_nonfinite = s.reject_nonfinite + h->rejected_chunk_nonfinite;
    o.reject_shape = s.reject_shape + h->rejected_chunk_shape;
    o.reject_bounds = s.reject_bounds;
    o.messages_rejected = h->messages_rejected;
    o.chunks_superseded = h->chunks_superseded;
    o.states_out_of_order = s.states_out_of_order;
    o.ik_unreachable = s.ik_unreachable;
    o.active_chunk_seq = s.active_chunk_seq;
    o.last_chunk_age_us = s.last_chunk_age_us;
    o.state_age_us = s.state_age_us;
    o.cycle_mean_us = s.cycle_mean_us;
    o.cycle_p99_us = s.cycle_p99_us;
    o.cycle_max_us = s.cycle_max_us;
    std::snprintf(o.mode_name, sizeof o.mode_name, "%s", mode_name(s.mode));
    std::snprintf(o.mode_reason, sizeof o.mode_reason, "%s", s.mode_reason);
    const bool controller_newer = h->controller_error_seq > h->input_error_seq;
    std::snprintf(o.last_error, sizeof o.last_error, "%s", controller_newer ? s.last_error : h->input_error.c_str());
    o.last_error_us = controller_newer ? s.last_error_us : h->input_error_us;
    o.error_count = std::max(h->controller_error_seq, h->input_error_seq);
    *out = o;
    return EGO_OK;
  });
}

}  // extern "C"
