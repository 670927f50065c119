#pragma once
// On-manifold IMU preintegration (Forster et al., "On-Manifold Preintegration
// for Real-Time Visual-Inertial Odometry", 2017), with midpoint integration.
//
// Between two keyframes i and j the gyro and accelerometer readings are
// summarised, in the body frame of i, as a rotation dR, a velocity change dV
// and a position change dP that do not depend on the state at i:
//
//   R_j = R_i dR,   v_j = v_i + g dt + R_i dV,   p_j = p_i + v_i dt + 1/2 g dt^2 + R_i dP
//
// They are integrated once at a linearisation bias; a later bias estimate is
// applied by a first-order correction (bias Jacobians, Forster eq. 44). Errors
// use Forster's conventions and order [rotation, velocity, position]:
// dR_true = dR Exp(dphi), dV_true = dV + dv, dP_true = dP + dp.

#include <vector>

#include <Eigen/Core>

#include "core/calibration.h"
#include "core/frame.h"
#include "datasets/asl_dataset.h"
#include "slam/stereo_camera.h"

namespace firebot::slam {

// Continuous-time noise densities, as in EuRoC's imu0/sensor.yaml.
struct ImuNoise {
  double gyro_noise_density = 0, accel_noise_density = 0;  // rad/s/sqrt(Hz), m/s^2/sqrt(Hz)
  double gyro_random_walk = 0, accel_random_walk = 0;      // rad/s^2/sqrt(Hz), m/s^3/sqrt(Hz)
};

// The densities of an EuRoC imu0/sensor.yaml.
ImuNoise noise_of(const ImuModel& model);

struct ImuBias {
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero(), accel = Eigen::Vector3d::Zero();
};

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

class Preintegration {
 public:
  Preintegration(const ImuBias& linearisation_bias, const ImuNoise& noise);

  // One step of dt > 0 seconds between two measurements (midpoint rule: the
  // mean of the two gyro readings rotates; the accelerations, rotated at both
  // ends, are averaged). Readings are raw: the linearisation bias is removed
  // here. Throws firebot::Error for a dt that is not positive and finite.
  void integrate(const Eigen::Vector3d& gyro0, const Eigen::Vector3d& accel0, const Eigen::Vector3d& gyro1,
                 const Eigen::Vector3d& accel1, double dt);

  double dt() const { return dt_; }
  int steps() const { return steps_; }
  const Eigen::Matrix3d& delta_R() const { return dR_; }
  const Eigen::Vector3d& delta_V() const { return dV_; }
  const Eigen::Vector3d& delta_P() const { return dP_; }

  // 9x9 covariance of the [rotation, velocity, position] errors, propagated
  // from the noise densities (discrete sigma = density / sqrt(step dt)).
  const Matrix9d& covariance() const { return covariance_; }

  // Bias Jacobians at the linearisation bias (d(dR)/dbg in the tangent space
  // of dR, on the right).
  Eigen::Matrix3d dR_dbg() const { return bias_jacobian_.block<3, 3>(0, 0); }
  Eigen::Matrix3d dV_dbg() const { return bias_jacobian_.block<3, 3>(3, 0); }
  Eigen::Matrix3d dV_dba() const { return bias_jacobian_.block<3, 3>(3, 3); }
  Eigen::Matrix3d dP_dbg() const { return bias_jacobian_.block<3, 3>(6, 0); }
  Eigen::Matrix3d dP_dba() const { return bias_jacobian_.block<3, 3>(6, 3); }

  const ImuBias& linearisation_bias() const { return bias_; }
  const ImuNoise& noise() const { return noise_; }

  // The deltas at bias b by the first-order correction, without
  // re-integration (Forster eq. 44); exact at the linearisation bias.
  Eigen::Matrix3d corrected_delta_R(const ImuBias& b) const;
  Eigen::Vector3d corrected_delta_V(const ImuBias& b) const;
  Eigen::Vector3d corrected_delta_P(const ImuBias& b) const;

  // Covariance of the bias random walk over dt():
  // diag(gyro_rw^2 dt (x3), accel_rw^2 dt (x3)), order [gyro, accel].
  Matrix6d bias_walk_covariance() const;

 private:
  ImuBias bias_;
  ImuNoise noise_;
  double dt_ = 0;
  int steps_ = 0;
  Eigen::Matrix3d dR_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d dV_ = Eigen::Vector3d::Zero(), dP_ = Eigen::Vector3d::Zero();
  Matrix9d covariance_ = Matrix9d::Zero();
  // Rows [rotation, velocity, position], columns [gyro bias, accel bias].
  Eigen::Matrix<double, 9, 6> bias_jacobian_ = Eigen::Matrix<double, 9, 6>::Zero();
};

// Preintegrates the samples over [t0_ns, t1_ns] (stamps already in the
// camera clock). The ends are linearly interpolated between the neighbouring
// samples. The samples must be sorted, finite and unique in time (ImuStream
// guarantees it). Throws firebot::Error naming the interval when there are
// no samples, when t1 <= t0, when no sample lies at or before t0 or at or
// after t1, or when two consecutive samples that the interval uses (the
// bracketing ones included) are more than max_gap_s apart.
Preintegration preintegrate(const std::vector<ImuSample>& samples, TimestampNs t0_ns, TimestampNs t1_ns,
                            const ImuBias& bias, const ImuNoise& noise, double max_gap_s = 0.5);

// Navigation state of the body (IMU) in the world.
struct NavState {
  Eigen::Matrix3d R_wb = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_wb = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_wb = Eigen::Vector3d::Zero();
};

// The state at the end of the preintegration, with the deltas corrected to
// `bias`: R_j = R_i dR(b), v_j = v_i + g dt + R_i dV(b),
// p_j = p_i + v_i dt + 1/2 g dt^2 + R_i dP(b).
NavState predict(const NavState& state, const Preintegration& pim, const Eigen::Vector3d& gravity_w,
                 const ImuBias& bias);

}  // namespace firebot::slam
