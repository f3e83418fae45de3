// The controller executes wrist targets in the action space's base frame (base_frame.hpp), not in
// the pelvis link frame: when the measured pelvis pitches under a zero-delta plan, the arms move so
// that the hands stay where they were in the base frame. Injected clock, perfect tracking, no LCM.
#include <gtest/gtest.h>

#include <cmath>

#include "egohumanoid/base_frame.hpp"
#include "egohumanoid/robot_model.hpp"
#include "loop/controller.hpp"
#include "loop/controller_config.hpp"
#include "test_chunks.hpp"

using namespace egohumanoid;

namespace {

constexpr int64_t kPeriod = 2000;  // 500 Hz [us]

const RobotModel& model() {
  static const RobotModel m = RobotModel::from_urdf_file(resolve_repo_path("models/g1/g1_29dof_dex3.urdf"));
  return m;
}

using test_support::zero_chunk;  // every action zero: hold the wrists where they are (in the base frame)

struct Rig {
  ControllerConfig cfg;
  Controller ctl{cfg, model()};
  JointCommand jc;
  LocoCommand lc;
  int64_t t = 1'000'000;
  int64_t seq = 0;
  bool have_cmd = false;
  double pitch_rad = 0.0;  // measured pelvis pitch about its y axis (forward lean)

  RobotState state() const {
    RobotState s;
    s.timestamp_us = t;
    s.q[18] = s.q[25] = 0.3;  // elbows bent as in the default pose
    s.q[16] = 0.1;
    s.q[23] = -0.1;
    if (have_cmd) {
      s.q = jc.q;  // perfect tracking
      s.hand_q = jc.hand_q;
    }
    s.base_pos = {0, 0, 0.75};
    s.base_quat = {std::cos(pitch_rad / 2), 0, std::sin(pitch_rad / 2), 0};
    return s;
  }
  void run(int cycles) {
    for (int i = 0; i < cycles; ++i) {
      t += kPeriod;
      ctl.on_robot_state(state());
      if (i % 20 == 0) ctl.on_chunk(zero_chunk(++seq, t), t);  // a fresh plan every 40 ms
      have_cmd = ctl.step(t, jc, lc) || have_cmd;
    }
  }
  FkResult fk() const {
    BodyQ q;
    for (int i = 0; i < kNumBodyJoints; ++i) q(i) = jc.q[static_cast<std::size_t>(i)];
    return model().fk(q);
  }
};

}  // namespace

TEST(ControllerBaseFrame, HandsHoldTheirBasePoseWhenThePelvisPitches) {
  Rig r;
  r.run(200);  // RUNNING, settled at an upright pelvis (base frame = pelvis link frame)
  ASSERT_EQ(r.ctl.mode(), Mode::kRunning);
  const FkResult before = r.fk();
  r.pitch_rad = 0.12;  // the pelvis leans forward ~7 deg (e.g. the walking policy on hardware)
  r.run(1000);         // 2 s: new IK targets at 20 Hz, smoothed to convergence
  ASSERT_EQ(r.ctl.mode(), Mode::kRunning);
  const FkResult after = r.fk();
  const Eigen::Matrix3d B_R_P = base_frame::base_R_pelvis(Eigen::Quaterniond(std::cos(0.06), 0, std::sin(0.06), 0));
  for (const auto& [b, a] : {std::pair{before.left_ee, after.left_ee}, std::pair{before.right_ee, after.right_ee}}) {
    // In the base frame the hand did not move (IK tolerance, smoothing converged) ...
    const Eigen::Isometry3d a_B = base_frame::pelvis_to_base(a, B_R_P);
    EXPECT_LT((a_B.translation() - b.translation()).norm(), 2e-3);
    EXPECT_LT(Eigen::AngleAxisd(a_B.linear().transpose() * b.linear()).angle(), 1e-2);
    // ... so in the pelvis link frame it did: the arm compensated the pitch.
    EXPECT_GT((a.translation() - b.translation()).norm(), 2e-2);
  }
}
