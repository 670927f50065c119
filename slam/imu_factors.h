#pragma once
// Ceres factors of the inertial terms, with analytic Jacobians: the
// preintegrated IMU between two keyframes (Forster et al. 2017, eq. 45) and
// the random walk of the IMU biases, plus priors on bias and velocity.
//
// Parameter blocks (conventions of slam/optimizer.h):
//   pose      T_cw of the left rectified camera, 7 doubles [t, q(xyzw)], on
//             PoseManifold (left increment [rho, phi]); the Jacobian holds
//             the 6 tangent columns and a zero 7th column;
//   velocity  v_wb of the body (IMU) in the world, 3 doubles;
//   bias      [gyro bias (3), accelerometer bias (3)].
// The body relates to the camera by the fixed T_cb (p_c = T_cb p_b), so
// R_wb = R_cw^T R_cb and p_wb = R_cw^T (t_cb - t_cw).
//
// This header includes Ceres (and glog: see slam/ceres_factors.h for tests).

#include <ceres/ceres.h>

#include <string>

#include "slam/imu_preintegration.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {

void bias_to_array(const ImuBias& b, double* out);
ImuBias bias_from_array(const double* x);

// The body's navigation state from the camera pose T_cw and the body's
// world velocity, and back.
NavState body_state(const Pose& T_cw, const Pose& T_cb, const Eigen::Vector3d& v_wb);
Pose camera_pose(const NavState& body, const Pose& T_cb);

// d(residual) / d(perturbation) of the unweighted inertial residual, per
// state perturbation: rotations on the right (R <- R Exp(dtheta)),
// positions and velocities added in the world frame.
struct InertialJacobians {
  Eigen::Matrix<double, 9, 3> theta_i, p_i, v_i, theta_j, p_j, v_j;
  Eigen::Matrix<double, 9, 6> bias_i;  // [gyro, accel]
};

// The unweighted residual [r_R, r_v, r_p] (Forster eq. 45) with the deltas
// corrected to bias_i:
//   r_R = Log(dR(b_i)^T R_i^T R_j)
//   r_v = R_i^T (v_j - v_i - g dt) - dV(b_i)
//   r_p = R_i^T (p_j - p_i - v_i dt - g dt^2 / 2) - dP(b_i)
// and, when `jacobians` is not null, its Jacobians.
Eigen::Matrix<double, 9, 1> inertial_residual(const Preintegration& pim, const NavState& state_i,
                                              const NavState& state_j, const ImuBias& bias_i,
                                              const Eigen::Vector3d& gravity_w, InertialJacobians* jacobians = nullptr);

// A square root S of the information, S^T S = covariance^-1, so that S r is
// a whitened residual (S = D^-1/2 V^T from the eigen-decomposition V D V^T). Eigenvalues below 1e-10 of the largest are raised to
// that floor (a short preintegration's covariance is nearly singular: one
// step drives velocity and position by the same accelerometer noise). A
// covariance that is zero or not finite is a firebot::Error naming `what`.
Eigen::MatrixXd sqrt_information(const Eigen::MatrixXd& covariance, const std::string& what);

// Blocks: pose_i (7), velocity_i (3), bias_i (6), pose_j (7), velocity_j (3),
// bias_j (6). The residual is weighted by the preintegration's square-root
// information. bias_j gets a zero Jacobian: it enters through BiasWalkFactor.
class InertialFactor : public ceres::SizedCostFunction<9, 7, 3, 6, 7, 3, 6> {
 public:
  // sigma_scale > 1 widens the preintegration's standard deviations (for
  // what the noise model leaves out: gravity and bias errors, image lag).
  InertialFactor(const Preintegration& pim, const Pose& T_cb, const Eigen::Vector3d& gravity_w,
                 double sigma_scale = 1.0);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  const Preintegration& preintegration() const { return pim_; }

 private:
  Preintegration pim_;
  Pose T_cb_;
  Eigen::Vector3d gravity_w_;
  Matrix9d sqrt_info_;
};

// r = S (b_j - b_i), S from the random walk's covariance over the interval
// (Preintegration::bias_walk_covariance()).
class BiasWalkFactor : public ceres::SizedCostFunction<6, 6, 6> {
 public:
  explicit BiasWalkFactor(const Matrix6d& covariance);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Matrix6d sqrt_info_;
};

// r = S (b - prior).
class BiasPriorFactor : public ceres::SizedCostFunction<6, 6> {
 public:
  BiasPriorFactor(const ImuBias& prior, const Matrix6d& covariance);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Matrix<double, 6, 1> prior_;
  Matrix6d sqrt_info_;
};

// r = S (v - prior).
class VelocityPriorFactor : public ceres::SizedCostFunction<3, 3> {
 public:
  VelocityPriorFactor(const Eigen::Vector3d& prior, const Eigen::Matrix3d& covariance);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d prior_;
  Eigen::Matrix3d sqrt_info_;
};

}  // namespace firebot::slam
