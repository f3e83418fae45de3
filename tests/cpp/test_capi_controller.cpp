// The in-process lock-step controller of the C ABI (cpp/capi/ego_controller.h): it gives, cycle for
// cycle, the joint and locomotion commands of the lock-step controller process's loop (a
// ControlLoop on an ExternalClock fed through LoopLinks, as the LCM bridge feeds it), applies the
// bridge's input checks, never blocks on a tick that is not a deadline, and reports its status.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "ego_controller.h"
#include "egohumanoid/robot_model.hpp"
#include "loop/control_loop.hpp"
#include "loop/controller_config.hpp"
#include "test_chunks.hpp"

using namespace egohumanoid;

namespace {

constexpr int64_t kT0 = 1'000'000;  // lockstep.start_time_us
constexpr int64_t kP = 2000;        // 500 Hz [us]
constexpr const char* kConfig = "config/controller.yaml";

RobotState standing(int64_t t, double drift = 0.0) {
  RobotState s;
  s.timestamp_us = t;
  s.q[16] = 0.1 + drift;
  s.q[18] = 0.3;
  s.q[23] = -0.1 - drift;
  s.q[25] = 0.3;
  s.base_pos = {0, 0, 0.75};
  return s;
}

ego_robot_state to_c(const RobotState& s) {
  ego_robot_state o{};
  o.timestamp_us = s.timestamp_us;
  std::copy(s.q.begin(), s.q.end(), o.q);
  std::copy(s.dq.begin(), s.dq.end(), o.dq);
  std::copy(s.tau.begin(), s.tau.end(), o.tau);
  std::copy(s.hand_q.begin(), s.hand_q.end(), o.hand_q);
  std::copy(s.hand_dq.begin(), s.hand_dq.end(), o.hand_dq);
  std::copy(s.base_pos.begin(), s.base_pos.end(), o.base_pos);
  std::copy(s.base_quat.begin(), s.base_quat.end(), o.base_quat);
  std::copy(s.base_lin_vel.begin(), s.base_lin_vel.end(), o.base_lin_vel);
  std::copy(s.base_ang_vel.begin(), s.base_ang_vel.end(), o.base_ang_vel);
  return o;
}

// A chunk that moves the left wrist forward, walks (vx bin +1) and closes the right hand.
ChunkMessage moving_chunk(int64_t seq, int64_t t_obs) {
  ChunkMessage c = test_support::zero_chunk(seq, t_obs);
  for (int k = 0; k < c.num_steps; ++k) {
    float* a = c.actions.data() + static_cast<size_t>(k) * spec::kActionDim;
    a[spec::kLeftWrist] = 0.002f;
    a[spec::kLocomotion] = 1.0f;
    a[spec::kGripper + 1] = 1.0f;
  }
  return c;
}

struct Handle {
  ego_controller* h = nullptr;
  Handle() { EXPECT_EQ(ego_controller_create(kConfig, nullptr, &h), EGO_OK) << ego_last_error(); }
  ~Handle() { ego_controller_destroy(h); }
};

}  // namespace

TEST(CapiController, CreateRejectsBadArgumentsAndFiles) {
  ego_controller* h = nullptr;
  EXPECT_EQ(ego_controller_create(nullptr, nullptr, &h), EGO_ERR_ARG);
  EXPECT_EQ(ego_controller_create(kConfig, nullptr, nullptr), EGO_ERR_ARG);
  EXPECT_EQ(ego_controller_create("no/such/controller.yaml", nullptr, &h), EGO_ERR_FILE);
  EXPECT_NE(std::string(ego_last_error()).find("no/such/controller.yaml"), std::string::npos) << ego_last_error();
  EXPECT_EQ(h, nullptr);
  EXPECT_EQ(ego_controller_create(kConfig, "no/such/robot.urdf", &h), EGO_ERR_FILE);
  ego_controller_destroy(nullptr);  // accepted
  int sizes[4];
  ASSERT_EQ(ego_controller_struct_sizes(sizes, 4), EGO_OK);
  EXPECT_EQ(sizes[0], static_cast<int>(sizeof(ego_robot_state)));
  EXPECT_EQ(ego_controller_struct_sizes(sizes, 3), EGO_ERR_ARG);
}

TEST(CapiController, SameCommandsAsTheLockstepControlLoop) {
  // The controller process's loop, fed the way the LCM bridge feeds it in lock-step.
  const ControllerConfig cfg = load_controller_config(resolve_repo_path(kConfig));
  const RobotModel model = RobotModel::from_urdf_file(resolve_repo_path(cfg.urdf));
  Controller ctl(cfg, model);
  auto links = std::make_unique<LoopLinks>();
  ExternalClock clock;
  ControlLoop loop(ctl, *links, clock, LoopTiming::from_config(cfg));
  Handle c;
  int64_t period = 0;
  ASSERT_EQ(ego_controller_period_us(c.h, &period), EGO_OK);
  ASSERT_EQ(period, kP);

  int running = 0;
  for (int k = 0; k < 400; ++k) {
    const int64_t t = kT0 + k * kP;
    const RobotState s = standing(t, 1e-4 * k);
    ASSERT_TRUE(links->states.try_push(s));
    const ego_robot_state cs = to_c(s);
    ASSERT_EQ(ego_controller_push_state(c.h, &cs), EGO_OK) << ego_last_error();
    if (k % 25 == 0) {  // a 20 Hz frame's chunk, due at its own step (policy_latency_steps 0)
      const ChunkMessage ch = moving_chunk(k / 25, t);
      links->chunks.publish(ch);
      ASSERT_EQ(ego_controller_push_chunk(c.h, ch.seq, ch.obs_timestamp_us, ch.publish_timestamp_us, ch.step_period_s,
                                          ch.num_steps, ch.action_dim, ch.actions.data()),
                EGO_OK)
          << ego_last_error();
    }
    ASSERT_TRUE(clock.set(t));
    ASSERT_TRUE(loop.run_once());
    JointCommand jc;
    LocoCommand lc;
    ASSERT_TRUE(links->joint_out.try_pop(jc));
    ASSERT_TRUE(links->loco_out.try_pop(lc));

    ego_joint_command cj{};
    ego_loco_command cl{};
    int produced = 0;
    ASSERT_EQ(ego_controller_step(c.h, t, &cj, &cl, &produced), EGO_OK) << ego_last_error();
    ASSERT_EQ(produced, 1) << "step " << k;
    EXPECT_EQ(cj.timestamp_us, jc.timestamp_us);
    EXPECT_EQ(cj.seq, jc.seq);
    EXPECT_EQ(std::memcmp(cj.q, jc.q.data(), sizeof cj.q), 0) << "step " << k;
    EXPECT_EQ(std::memcmp(cj.dq, jc.dq.data(), sizeof cj.dq), 0) << "step " << k;
    EXPECT_EQ(std::memcmp(cj.kp, jc.kp.data(), sizeof cj.kp), 0);
    EXPECT_EQ(std::memcmp(cj.hand_q, jc.hand_q.data(), sizeof cj.hand_q), 0) << "step " << k;
    EXPECT_EQ(cl.timestamp_us, lc.timestamp_us);
    EXPECT_EQ(cl.vx, lc.vx);
    EXPECT_EQ(cl.yaw_rate, lc.yaw_rate);
    EXPECT_EQ(cl.base_height, lc.base_height);
    ego_controller_status st{};
    ASSERT_EQ(ego_controller_status_get(c.h, t, &st), EGO_OK);
    EXPECT_EQ(st.mode, static_cast<int32_t>(ctl.mode()));
    running += st.mode == 1;
  }
  EXPECT_GT(running, 300);  // the chunks were executed, not only held
  ego_controller_status st{};
  ASSERT_EQ(ego_controller_status_get(c.h, kT0 + 399 * kP, &st), EGO_OK);
  EXPECT_EQ(st.cycles, 400);
  EXPECT_EQ(st.chunks_received, 16);
  EXPECT_EQ(st.chunks_accepted, 16);
  EXPECT_STREQ(st.mode_name, "RUNNING");
}

TEST(CapiController, StepRunsOnlyDueCyclesAndNeverBlocks) {
  Handle c;
  int produced = -1;
  ego_joint_command jc{};
  EXPECT_EQ(ego_controller_step(c.h, kT0, &jc, nullptr, &produced), EGO_OK);
  EXPECT_EQ(produced, 0);  // no robot state yet: the cycle ran, nothing to command
  const ego_robot_state s = to_c(standing(kT0 + 1000));
  ASSERT_EQ(ego_controller_push_state(c.h, &s), EGO_OK);
  EXPECT_EQ(ego_controller_step(c.h, kT0 + 1000, &jc, nullptr, &produced), EGO_OK);  // between deadlines
  EXPECT_EQ(produced, 0);
  EXPECT_EQ(ego_controller_step(c.h, kT0 + 2 * kP, &jc, nullptr, &produced), EGO_OK);  // two cycles due
  EXPECT_EQ(produced, 1);
  EXPECT_EQ(jc.timestamp_us, kT0 + 2 * kP);
  ego_controller_status st{};
  ASSERT_EQ(ego_controller_status_get(c.h, kT0 + 2 * kP, &st), EGO_OK);
  EXPECT_EQ(st.cycles, 3);
  EXPECT_STREQ(st.mode_name, "IDLE");
  EXPECT_EQ(ego_controller_step(c.h, kT0, &jc, nullptr, &produced), EGO_REJECTED);  // backwards
  EXPECT_EQ(produced, 0);
  EXPECT_EQ(ego_controller_step(c.h, kT0 + 10'000'000, &jc, nullptr, &produced), EGO_REJECTED);  // a jump
  EXPECT_NE(std::string(ego_last_error()).find("jumped"), std::string::npos) << ego_last_error();
}

TEST(CapiController, InputChecksOfTheBridge) {
  Handle c;
  ego_robot_state s = to_c(standing(kT0));
  s.q[3] = NAN;
  EXPECT_EQ(ego_controller_push_state(c.h, &s), EGO_REJECTED);
  EXPECT_NE(std::string(ego_last_error()).find("non-finite"), std::string::npos) << ego_last_error();
  s = to_c(standing(kT0));
  s.base_quat[0] = 0.5;
  EXPECT_EQ(ego_controller_push_state(c.h, &s), EGO_REJECTED);
  s = to_c(standing(0));
  EXPECT_EQ(ego_controller_push_state(c.h, &s), EGO_REJECTED);
  EXPECT_EQ(ego_controller_push_state(c.h, nullptr), EGO_ERR_ARG);

  const ChunkMessage ch = moving_chunk(1, kT0);
  EXPECT_EQ(ego_controller_push_chunk(c.h, 1, kT0, kT0, 0.05f, 65, 18, ch.actions.data()), EGO_REJECTED);
  EXPECT_EQ(ego_controller_push_chunk(c.h, 1, kT0, kT0, 0.05f, 50, 17, ch.actions.data()), EGO_REJECTED);
  EXPECT_EQ(ego_controller_push_chunk(c.h, 1, kT0, kT0, NAN, 50, 18, ch.actions.data()), EGO_REJECTED);
  EXPECT_EQ(ego_controller_push_chunk(c.h, 1, kT0, kT0, 0.05f, 50, 18, nullptr), EGO_ERR_ARG);
  EXPECT_EQ(ego_controller_push_operator(c.h, kT0, 9), EGO_REJECTED);

  ego_controller_status st{};
  ASSERT_EQ(ego_controller_status_get(c.h, kT0, &st), EGO_OK);
  EXPECT_EQ(st.messages_rejected, 4);
  EXPECT_EQ(st.reject_shape, 2);
  EXPECT_EQ(st.reject_nonfinite, 1);
  EXPECT_EQ(st.chunks_received, 3);
  EXPECT_NE(std::string(st.last_error).find("unknown command 9"), std::string::npos) << st.last_error;
  EXPECT_EQ(st.error_count, 7);
}
