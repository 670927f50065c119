#pragma once
// The right Jacobian of SO(3) and its inverse, for on-manifold IMU
// preintegration and its factors (Forster et al. 2017, eq. 8-9):
//
//   Exp(phi + dphi) ~= Exp(phi) Exp(Jr(phi) dphi)
//   Log(Exp(phi) Exp(dphi)) ~= phi + Jr^-1(phi) dphi
//
// exp_so3 / log_so3 themselves live in slam/stereo_camera.h.

#include <Eigen/Core>

namespace firebot::slam {

// [v]x: the matrix of the cross product, [v]x w = v x w.
Eigen::Matrix3d skew(const Eigen::Vector3d& v);

Eigen::Matrix3d right_jacobian_so3(const Eigen::Vector3d& phi);
// Defined for angles below pi (its closed form divides by sin(angle)); the
// residuals it serves are small rotations.
Eigen::Matrix3d inverse_right_jacobian_so3(const Eigen::Vector3d& phi);

}  // namespace firebot::slam
