#pragma once
// Arm IK for one 7-DoF G1 arm: the waist is held at a given value, the target is the end-effector
// pose in the pelvis frame.
//
// Method: Levenberg-Marquardt on the weighted 6-D pose error e = (w_pos * (p_t - p), w_rot *
// log(R_t R^T)) with damping lambda = scale * |e|^2 + damping_floor (Sugihara's rule: large far from
// the target, vanishing near it), step accepted only when the cost falls (else the scale grows);
// joint limits by projection (joints on a bound that the step would push outward are frozen and
// the step re-solved) and clamping. When an attempt stalls (no convergence within
// attempt_iterations, or the cost stops falling), it restarts from a deterministic pseudo-random
// configuration (a generator reseeded from `restart_seed` at every solve), within a total
// iteration budget. No wall-clock timeouts: the result depends only on the inputs and the config.
//
// Thread-safety: an ArmIk is used by one thread at a time (solve() writes its workspace); give each
// thread its own. Allocation: the constructor copies what it needs from the RobotModel; solve()
// never allocates (fixed-size Eigen only) and never throws.

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "egohumanoid/robot_model.hpp"

namespace egohumanoid {

using ArmQ = Eigen::Matrix<double, spec::kArmDof, 1>;  // [rad], shoulder_pitch .. wrist_yaw
using WaistQ = Eigen::Vector3d;                        // [rad], waist yaw, roll, pitch

struct IkConfig {
  double pos_tolerance_m = 1e-4;                   // success: |p_t - p| <= this [m]
  double rot_tolerance_rad = 1e-3;                 // ... and the rotation angle between R_t and R <= this [rad]
  double pos_weight = 1.0;                         // weight of the position error [1/m] in the cost
  double rot_weight = 0.3;                         // weight of the orientation error [1/rad] (0.3: 1 rad ~ 30 cm)
  int max_iterations = 1500;                       // total budget over all attempts (one FK + Jacobian each)
  int max_attempts = 40;                           // the seed's attempt plus up to max_attempts - 1 restarts
  int attempt_iterations = 60;                     // an attempt that has not converged after this many restarts
  int stall_window = 6;                            // restart when the cost fell by less than stall_ratio ...
  double stall_ratio = 0.05;                       // ... (relative) over the last stall_window iterations
  double damping_scale = 1.0;                      // initial scale of |e|^2 in lambda (adapted within an attempt)
  double damping_floor = 1e-6;                     // lambda's constant part (keeps singular steps bounded)
  std::uint64_t restart_seed = 0x5eed1234abcdULL;  // restart configurations (fixed => deterministic)
  // When no attempt converges: true returns the closest configuration reached from the seed (no
  // branch flips while tracking a target beyond reach); false, the closest over all restarts.
  bool closest_from_seed = true;
};

enum class IkStatus : int {
  kConverged = 0,    // within both tolerances
  kUnreachable = 1,  // not within tolerance: q_out is the closest configuration found (see closest_from_seed)
  kBadInput = 2,     // non-finite target, seed or waist: q_out = seed clamped (or mid-range)
};

struct IkResult {
  IkStatus status = IkStatus::kBadInput;
  int iterations = 0;        // FK + Jacobian evaluations used
  int attempts = 0;          // 1 + restarts
  double pos_error_m = 0;    // |p_t - p(q_out)| [m]
  double rot_error_rad = 0;  // angle of R_t^T R(q_out) [rad]
  double residual = 0;       // weighted error norm |e| of q_out
  bool ok() const { return status == IkStatus::kConverged; }
};

class ArmIk {
 public:
  // Copies side's chain and arm limits from the model. Throws std::invalid_argument on a bad config.
  ArmIk(const RobotModel& model, Side side, const IkConfig& config = {});

  // Solves for the 7 arm joints so that the EE reaches target_pelvis, waist held at `waist`,
  // starting from `seed` (clamped into the limits; pass the current solution for a warm start).
  // q_out always holds a within-limit configuration.
  IkResult solve(const Eigen::Isometry3d& target_pelvis, const ArmQ& seed, const WaistQ& waist, ArmQ& q_out);

  // EE pose in the pelvis frame for the arm joints q and waist (compact chain, no allocation).
  Eigen::Isometry3d fk(const ArmQ& q, const WaistQ& waist) const;

  const IkConfig& config() const { return config_; }
  void set_config(const IkConfig& config);  // throws std::invalid_argument
  Side side() const { return side_; }
  const ArmQ& lower() const { return lo_; }  // [rad]
  const ArmQ& upper() const { return hi_; }  // [rad]
  ArmQ mid_range() const { return 0.5 * (lo_ + hi_); }

 private:
  using Mat67 = Eigen::Matrix<double, 6, spec::kArmDof>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  struct Eval {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Vec6 e = Vec6::Zero();  // weighted error
    double cost = 0;        // 0.5 |e|^2
    double pos_err = 0;     // [m]
    double rot_err = 0;     // [rad]
  };

  void base_pose(const WaistQ& waist, Eigen::Matrix3d& R, Eigen::Vector3d& p) const;
  void evaluate(const ArmQ& q, Eval& ev, Mat67* J) const;
  bool converged(const Eval& ev) const;

  Side side_;
  IkConfig config_;
  RevoluteFrame waist_[kNumWaistJoints];
  RevoluteFrame arm_[spec::kArmDof];
  Eigen::Matrix3d tip_R_;
  Eigen::Vector3d tip_p_;
  ArmQ lo_, hi_;
  // Per-solve workspace.
  Eigen::Matrix3d base_R_;
  Eigen::Vector3d base_p_;
  Eigen::Matrix3d target_R_;
  Eigen::Vector3d target_p_;
};

}  // namespace egohumanoid
