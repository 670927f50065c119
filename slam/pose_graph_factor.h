#pragma once
// The Ceres factor of slam/pose_graph.h: one relative-pose edge between two
// pose blocks of 7 doubles on PoseManifold (slam/ceres_factors.h). This
// header includes Ceres, and with it glog: a test includes it before
// catch.hpp and then #undef CHECK.
//
// The Jacobians come from automatic differentiation, but not of the 7
// ambient numbers: PoseManifold's PlusJacobian is [I6; 0], so Ceres expects
// the first 6 ambient columns to hold the Jacobian with respect to the left
// increment delta = [rho, phi] (see slam/optimizer.h). The residual is
// therefore written as a template of the two increments, evaluated with
// ceres::Jet at delta = 0 around the current poses.

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>

#include "slam/stereo_camera.h"

namespace firebot::slam {

namespace pose_graph_detail {

// A pose as a unit quaternion and a translation in any scalar type.
template <typename T>
struct PoseT {
  Eigen::Quaternion<T> q;
  Eigen::Matrix<T, 3, 1> t;
};

// From a pose block [tx ty tz qx qy qz qw] (normalised: the solver's steps
// keep it unit length only to rounding).
template <typename T>
PoseT<T> pose_from_block(const double* x) {
  const Eigen::Quaterniond q = Eigen::Quaterniond(x[6], x[3], x[4], x[5]).normalized();
  return {q.cast<T>(), Eigen::Vector3d(x[0], x[1], x[2]).cast<T>()};
}

template <typename T>
PoseT<T> pose_cast(const Pose& pose) {
  return {Eigen::Quaterniond(pose.rotation()).cast<T>(), pose.translation().cast<T>()};
}

// Exp(delta) * pose for delta = [rho, phi]: R <- exp(phi) R, t <- exp(phi) t + rho,
// PoseManifold::Plus in templated form. Ceres's AngleAxisToQuaternion has a
// first-order branch at phi = 0, so Jets at zero get the right derivative.
template <typename T>
PoseT<T> left_increment(const PoseT<T>& pose, const T* delta) {
  T wxyz[4];
  ceres::AngleAxisToQuaternion(delta + 3, wxyz);
  const Eigen::Quaternion<T> dq(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  const Eigen::Matrix<T, 3, 1> rho(delta[0], delta[1], delta[2]);
  return {dq * pose.q, dq * pose.t + rho};
}

// The edge's residual [t_E, log(R_E)] of E = Z^-1 * T_to * T_from^-1 (unweighted).
template <typename T>
void relative_pose_error(const PoseT<T>& from, const PoseT<T>& to, const PoseT<T>& measured_inverse, T* residual) {
  // T_to * T_from^-1 = (R_to R_from^T, t_to - R_to R_from^T t_from)
  const Eigen::Quaternion<T> q_rel = to.q * from.q.conjugate();
  const Eigen::Matrix<T, 3, 1> t_rel = to.t - q_rel * from.t;
  const Eigen::Quaternion<T> q_err = measured_inverse.q * q_rel;
  const Eigen::Matrix<T, 3, 1> t_err = measured_inverse.q * t_rel + measured_inverse.t;
  // (QuaternionToAngleAxis picks the shorter of q and -q: angles stay within pi.)
  const T wxyz[4] = {q_err.w(), q_err.x(), q_err.y(), q_err.z()};
  for (int i = 0; i < 3; ++i) residual[i] = t_err[i];
  ceres::QuaternionToAngleAxis(wxyz, residual + 3);
}

}  // namespace pose_graph_detail

// Residual = sqrt(weight) * [t_E, log(R_E)]; parameter blocks: T_cw of the
// edge's `from` and `to` poses.
class RelativePoseFactor : public ceres::CostFunction {
 public:
  RelativePoseFactor(const Pose& T_to_from, double weight);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Pose measured_inverse_;
  double sqrt_weight_;
};

}  // namespace firebot::slam
