#pragma once
// A synthetic IMU for the preintegration and inertial-factor tests: a body
// that turns at a constant body rate while its position follows smooth
// closed-form curves, so the true state and its derivatives are known at
// every instant, and the ideal gyro and accelerometer readings follow.

#include <cmath>
#include <vector>

#include "datasets/asl_dataset.h"
#include "slam/imu_preintegration.h"
#include "slam/stereo_camera.h"

namespace firebot::slam::testing {

inline const Eigen::Vector3d kGravity(0, 0, -9.81);

// EuRoC's ADIS16448 densities (imu0/sensor.yaml).
inline ImuNoise euroc_noise() {
  ImuNoise n;
  n.gyro_noise_density = 1.6968e-4;
  n.accel_noise_density = 2.0e-3;
  n.gyro_random_walk = 1.9393e-5;
  n.accel_random_walk = 3.0e-3;
  return n;
}

struct SyntheticMotion {
  Eigen::Matrix3d R0 = exp_so3(Eigen::Vector3d(0.2, -0.4, 1.1));
  Eigen::Vector3d omega_b = Eigen::Vector3d(0.3, -0.5, 0.8);  // rad/s, body frame
  ImuBias bias;                                                // added to the readings

  // p(t) = [A sin(f t), B cos(h t), C t^2 / 2 + D t]
  double A = 1.5, f = 0.9, B = 0.8, h = 1.3, C = 0.4, D = 0.7;

  Eigen::Matrix3d R(double t) const { return R0 * exp_so3(omega_b * t); }
  Eigen::Vector3d p(double t) const { return {A * std::sin(f * t), B * std::cos(h * t), 0.5 * C * t * t + D * t}; }
  Eigen::Vector3d v(double t) const {
    return {A * f * std::cos(f * t), -B * h * std::sin(h * t), C * t + D};
  }
  Eigen::Vector3d a(double t) const { return {-A * f * f * std::sin(f * t), -B * h * h * std::cos(h * t), C}; }

  NavState state(double t) const {
    NavState s;
    s.R_wb = R(t);
    s.p_wb = p(t);
    s.v_wb = v(t);
    return s;
  }

  ImuSample sample(double t) const {
    const Eigen::Vector3d gyro = omega_b + bias.gyro;
    const Eigen::Vector3d accel = R(t).transpose() * (a(t) - kGravity) + bias.accel;
    ImuSample s;
    s.t_ns = static_cast<TimestampNs>(std::llround(t * 1e9));
    s.gyro = cv::Vec3d(gyro.x(), gyro.y(), gyro.z());
    s.accel = cv::Vec3d(accel.x(), accel.y(), accel.z());
    return s;
  }

  // Samples at rate_hz over [0, duration_s] (both ends included).
  std::vector<ImuSample> samples(double duration_s, double rate_hz) const {
    std::vector<ImuSample> out;
    const long n = std::lround(duration_s * rate_hz);
    for (long k = 0; k <= n; ++k) out.push_back(sample(static_cast<double>(k) / rate_hz));
    return out;
  }
};

inline TimestampNs seconds_to_ns(double t) { return static_cast<TimestampNs>(std::llround(t * 1e9)); }

}  // namespace firebot::slam::testing
