#include "slam/imu_factors.h"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "core/error.h"
#include "slam/optimizer.h"
#include "slam/so3_jacobians.h"

namespace firebot::slam {

void bias_to_array(const ImuBias& b, double* out) {
  for (int k = 0; k < 3; ++k) {
    out[k] = b.gyro[k];
    out[3 + k] = b.accel[k];
  }
}

ImuBias bias_from_array(const double* x) {
  ImuBias b;
  b.gyro = Eigen::Vector3d(x[0], x[1], x[2]);
  b.accel = Eigen::Vector3d(x[3], x[4], x[5]);
  return b;
}

NavState body_state(const Pose& T_cw, const Pose& T_cb, const Eigen::Vector3d& v_wb) {
  NavState s;
  s.R_wb = T_cw.rotation().transpose() * T_cb.rotation();
  s.p_wb = T_cw.rotation().transpose() * (T_cb.translation() - T_cw.translation());
  s.v_wb = v_wb;
  return s;
}

Pose camera_pose(const NavState& body, const Pose& T_cb) {
  Pose T_wb = Pose::Identity();
  T_wb.linear() = body.R_wb;
  T_wb.translation() = body.p_wb;
  return T_cb * T_wb.inverse();
}

Eigen::Matrix<double, 9, 1> inertial_residual(const Preintegration& pim, const NavState& state_i,
                                              const NavState& state_j, const ImuBias& bias_i,
                                              const Eigen::Vector3d& gravity_w, InertialJacobians* jacobians) {
  const double dt = pim.dt();
  const Eigen::Matrix3d& Ri = state_i.R_wb;
  const Eigen::Matrix3d& Rj = state_j.R_wb;
  const Eigen::Vector3d dbg = bias_i.gyro - pim.linearisation_bias().gyro;
  const Eigen::Matrix3d dR = pim.corrected_delta_R(bias_i);
  const Eigen::Matrix3d error_R = dR.transpose() * Ri.transpose() * Rj;
  // The velocity and position changes that the state implies, in body frame i.
  const Eigen::Vector3d dv_world = state_j.v_wb - state_i.v_wb - gravity_w * dt;
  const Eigen::Vector3d dp_world = state_j.p_wb - state_i.p_wb - state_i.v_wb * dt - 0.5 * gravity_w * dt * dt;
  Eigen::Matrix<double, 9, 1> r;
  r.segment<3>(0) = log_so3(error_R);
  r.segment<3>(3) = Ri.transpose() * dv_world - pim.corrected_delta_V(bias_i);
  r.segment<3>(6) = Ri.transpose() * dp_world - pim.corrected_delta_P(bias_i);
  if (!jacobians) return r;

  InertialJacobians& J = *jacobians;
  const Eigen::Matrix3d Jr_inv = inverse_right_jacobian_so3(r.segment<3>(0));
  const Eigen::Matrix3d Ri_T = Ri.transpose();
  J.theta_i.setZero();
  J.p_i.setZero();
  J.v_i.setZero();
  J.theta_j.setZero();
  J.p_j.setZero();
  J.v_j.setZero();
  J.bias_i.setZero();
  // Rotation: R_i Exp(d) enters as Exp(-d) on the left of R_i^T R_j, moved
  // to the right through R_j^T R_i; R_j Exp(d) enters on the right directly.
  J.theta_i.block<3, 3>(0, 0) = -Jr_inv * Rj.transpose() * Ri;
  J.theta_j.block<3, 3>(0, 0) = Jr_inv;
  // The corrected dR = dR0 Exp(J_g dbg): a bias step moves it by Jr(J_g dbg) J_g on the right.
  J.bias_i.block<3, 3>(0, 0) =
      -Jr_inv * error_R.transpose() * right_jacobian_so3(pim.dR_dbg() * dbg) * pim.dR_dbg();
  // (R_i Exp(d))^T x ~= R_i^T x + [R_i^T x]x d.
  J.theta_i.block<3, 3>(3, 0) = skew(Ri_T * dv_world);
  J.v_i.block<3, 3>(3, 0) = -Ri_T;
  J.v_j.block<3, 3>(3, 0) = Ri_T;
  J.bias_i.block<3, 3>(3, 0) = -pim.dV_dbg();
  J.bias_i.block<3, 3>(3, 3) = -pim.dV_dba();
  J.theta_i.block<3, 3>(6, 0) = skew(Ri_T * dp_world);
  J.p_i.block<3, 3>(6, 0) = -Ri_T;
  J.p_j.block<3, 3>(6, 0) = Ri_T;
  J.v_i.block<3, 3>(6, 0) = -Ri_T * dt;
  J.bias_i.block<3, 3>(6, 0) = -pim.dP_dbg();
  J.bias_i.block<3, 3>(6, 3) = -pim.dP_dba();
  return r;
}

Eigen::MatrixXd sqrt_information(const Eigen::MatrixXd& covariance, const std::string& what) {
  if (!covariance.allFinite()) throw Error(what + ": the covariance is not finite");
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(covariance);
  const double largest = eig.eigenvalues().maxCoeff();
  if (!(largest > 0))
    throw Error(what + ": the covariance is zero (are the IMU noise densities or random walks set?)");
  const Eigen::VectorXd floored = eig.eigenvalues().cwiseMax(largest * 1e-10);
  return floored.cwiseSqrt().cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
}

// ---- writing Jacobians in Ceres's row-major layout -------------------------------------

namespace {

template <int Rows, int Cols>
void write_block(const Eigen::Matrix<double, Rows, Cols>& J, double* out) {
  if (!out) return;
  Eigen::Map<Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor>> M(out);
  M = J;
}

// A pose block: the 6 tangent columns, then the zero 7th (PoseManifold's
// PlusJacobian is [I6; 0], see slam/optimizer.h).
template <int Rows>
void write_pose_block(const Eigen::Matrix<double, Rows, 6>& J, double* out) {
  if (!out) return;
  Eigen::Map<Eigen::Matrix<double, Rows, 7, Eigen::RowMajor>> M(out);
  M.template leftCols<6>() = J;
  M.col(6).setZero();
}

// d(residual) / d[rho, phi] of the camera pose T_cw, from the Jacobians on
// the body's rotation and position. Under T <- Exp([rho, phi]) T:
//   R_wb <- R_wb Exp(-R_cb^T phi),   p_wb <- p_wb + R_cw^T ([t_cb]x phi - rho).
Eigen::Matrix<double, 9, 6> pose_tangent_jacobian(const Eigen::Matrix<double, 9, 3>& d_theta,
                                                  const Eigen::Matrix<double, 9, 3>& d_p, const Pose& T_cw,
                                                  const Pose& T_cb) {
  const Eigen::Matrix3d R_cw_T = T_cw.rotation().transpose();
  Eigen::Matrix<double, 9, 6> J;
  J.leftCols<3>() = -d_p * R_cw_T;
  J.rightCols<3>() = -d_theta * T_cb.rotation().transpose() + d_p * R_cw_T * skew(T_cb.translation());
  return J;
}

}  // namespace

// ---- the inertial factor ---------------------------------------------------------------------

InertialFactor::InertialFactor(const Preintegration& pim, const Pose& T_cb, const Eigen::Vector3d& gravity_w,
                               double sigma_scale)
    : pim_(pim),
      T_cb_(T_cb),
      gravity_w_(gravity_w),
      sqrt_info_(sqrt_information(pim.covariance(), "inertial factor over " + std::to_string(pim.dt()) + " s") /
                 sigma_scale) {}

bool InertialFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Pose T_cw_i = pose_from_array(parameters[0]);
  const Pose T_cw_j = pose_from_array(parameters[3]);
  const NavState state_i = body_state(T_cw_i, T_cb_, Eigen::Map<const Eigen::Vector3d>(parameters[1]));
  const NavState state_j = body_state(T_cw_j, T_cb_, Eigen::Map<const Eigen::Vector3d>(parameters[4]));
  const ImuBias bias_i = bias_from_array(parameters[2]);
  InertialJacobians J;
  const Eigen::Matrix<double, 9, 1> r =
      inertial_residual(pim_, state_i, state_j, bias_i, gravity_w_, jacobians ? &J : nullptr);
  Eigen::Map<Eigen::Matrix<double, 9, 1>> weighted(residuals);
  weighted = sqrt_info_ * r;
  if (!jacobians) return true;
  write_pose_block<9>(sqrt_info_ * pose_tangent_jacobian(J.theta_i, J.p_i, T_cw_i, T_cb_), jacobians[0]);
  write_block<9, 3>(sqrt_info_ * J.v_i, jacobians[1]);
  write_block<9, 6>(sqrt_info_ * J.bias_i, jacobians[2]);
  write_pose_block<9>(sqrt_info_ * pose_tangent_jacobian(J.theta_j, J.p_j, T_cw_j, T_cb_), jacobians[3]);
  write_block<9, 3>(sqrt_info_ * J.v_j, jacobians[4]);
  write_block<9, 6>(Eigen::Matrix<double, 9, 6>::Zero(), jacobians[5]);
  return true;
}

// ---- bias walk and priors ------------------------------------------------------------------

BiasWalkFactor::BiasWalkFactor(const Matrix6d& covariance)
    : sqrt_info_(sqrt_information(covariance, "bias random walk factor")) {}

bool BiasWalkFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> b_i(parameters[0]), b_j(parameters[1]);
  Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residuals);
  r = sqrt_info_ * (b_j - b_i);
  if (!jacobians) return true;
  write_block<6, 6>(-sqrt_info_, jacobians[0]);
  write_block<6, 6>(sqrt_info_, jacobians[1]);
  return true;
}

BiasPriorFactor::BiasPriorFactor(const ImuBias& prior, const Matrix6d& covariance)
    : sqrt_info_(sqrt_information(covariance, "bias prior factor")) {
  bias_to_array(prior, prior_.data());
}

bool BiasPriorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> b(parameters[0]);
  Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residuals);
  r = sqrt_info_ * (b - prior_);
  if (jacobians) write_block<6, 6>(sqrt_info_, jacobians[0]);
  return true;
}

VelocityPriorFactor::VelocityPriorFactor(const Eigen::Vector3d& prior, const Eigen::Matrix3d& covariance)
    : prior_(prior), sqrt_info_(sqrt_information(covariance, "velocity prior factor")) {}

bool VelocityPriorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> v(parameters[0]);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = sqrt_info_ * (v - prior_);
  if (jacobians) write_block<3, 3>(sqrt_info_, jacobians[0]);
  return true;
}

}  // namespace firebot::slam
