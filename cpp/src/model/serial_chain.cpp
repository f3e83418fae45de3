#include <cmath>
#include <stdexcept>

#include "egohumanoid/robot_model_chain.hpp"

namespace egohumanoid {

Eigen::Matrix3d axis_rotation(const Eigen::Vector3d& a, double q) {
  const double c = std::cos(q);
  const double s = std::sin(q);
  const double v = 1.0 - c;
  Eigen::Matrix3d R;
  R << c + a.x() * a.x() * v, a.x() * a.y() * v - a.z() * s, a.x() * a.z() * v + a.y() * s,
      a.y() * a.x() * v + a.z() * s, c + a.y() * a.y() * v, a.y() * a.z() * v - a.x() * s,
      a.z() * a.x() * v - a.y() * s, a.z() * a.y() * v + a.x() * s, c + a.z() * a.z() * v;
  return R;
}

void SerialChain::add_joint(const Eigen::Isometry3d& F, const Eigen::Vector3d& axis) {
  if (n_ >= kMaxJoints) throw std::length_error("SerialChain: more than kMaxJoints joints");
  const double norm = axis.norm();
  if (!(norm > 1e-12)) throw std::invalid_argument("SerialChain: joint axis has zero length");
  const Eigen::Isometry3d G = pending_ * F;
  RevoluteFrame& j = joints_[static_cast<std::size_t>(n_++)];
  j.R = G.linear();
  j.p = G.translation();
  j.axis = axis / norm;
  pending_.setIdentity();
  tip_.setIdentity();
}

void SerialChain::add_fixed(const Eigen::Isometry3d& F) {
  pending_ = pending_ * F;
  tip_ = pending_;
}

Eigen::Isometry3d SerialChain::pose(const double* q) const {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < n_; ++i) {
    const RevoluteFrame& j = joints_[static_cast<std::size_t>(i)];
    p += R * j.p;
    R = (R * j.R * axis_rotation(j.axis, q[i])).eval();
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p + R * tip_.translation();
  T.linear() = R * tip_.linear();
  return T;
}

}  // namespace egohumanoid
