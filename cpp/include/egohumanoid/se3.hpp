#pragma once
// SO(3) / SE(3) helpers shared by the integrator, the blender and IK. Poses are Eigen::Isometry3d.
// The delta convention of the action space: D = inverse(T_t) * T_(t+1), packed as
// (dx, dy, dz, rx, ry, rz) = (translation of D [m], log of D's rotation as a rotation vector [rad]).

#include <Eigen/Geometry>

namespace egohumanoid::se3 {

using Vec6 = Eigen::Matrix<double, 6, 1>;

// exp: rotation vector [rad] -> rotation matrix. Exact near zero (Taylor terms).
Eigen::Matrix3d so3_exp(const Eigen::Vector3d& w);
// log: rotation matrix -> rotation vector [rad], |w| in [0, pi]; stable near 0 and near pi.
Eigen::Vector3d so3_log(const Eigen::Matrix3d& R);

// D = inverse(a) * b, packed as (translation, rotation vector).
Vec6 delta(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
// a * D(d): applies a packed delta in a's frame.
Eigen::Isometry3d apply_delta(const Eigen::Isometry3d& a, const Vec6& d);

// 4x4 row-major double[16] <-> Isometry3d (the C ABI's pose layout).
Eigen::Isometry3d from_row_major(const double* m16);
void to_row_major(const Eigen::Isometry3d& T, double* m16);

}  // namespace egohumanoid::se3
