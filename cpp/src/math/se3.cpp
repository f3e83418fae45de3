#include "egohumanoid/se3.hpp"

#include <cmath>

namespace egohumanoid::se3 {

Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w) {
  const double th2 = w.squaredNorm();
  const double th = std::sqrt(th2);
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  double a, b;  // sin(th)/th, (1-cos(th))/th^2
  if (th < 1e-6) {
    a = 1.0 - th2 / 6.0;
    b = 0.5 - th2 / 24.0;
  } else {
    a = std::sin(th) / th;
    b = (1.0 - std::cos(th)) / th2;
  }
  return Eigen::Matrix3d::Identity() + a * W + b * W * W;
}

Eigen::Vector3d so3_log(const Eigen::Matrix3d& R) {
  // Through the quaternion: accurate over the whole range, including near pi.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;  // small angle: log ~ 2 * vec(q)
  const double th = 2.0 * std::atan2(s, q.w());
  return v * (th / s);
}

Vec6 delta(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Isometry3d D = a.inverse() * b;
  Vec6 d;
  d.head<3>() = D.translation();
  d.tail<3>() = so3_log(D.rotation());
  return d;
}

Eigen::Isometry3d apply_delta(const Eigen::Isometry3d& a, const Vec6& d) {
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = so3_exp(d.tail<3>());
  D.translation() = d.head<3>();
  return a * D;
}

Eigen::Isometry3d from_row_major(const double* m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = m[4 * r + c];
    T.translation()(r) = m[4 * r + 3];
  }
  return T;
}

void to_row_major(const Eigen::Isometry3d& T, double* m) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[4 * r + c] = T.linear()(r, c);
    m[4 * r + 3] = T.translation()(r);
  }
  m[12] = m[13] = m[14] = 0.0;
  m[15] = 1.0;
}

}  // namespace egohumanoid::se3
