#pragma once
// A ground vehicle's motion with its exact IMU, for the thermal-inertial
// tests: planar driving with turns, a fixed mount tilt, a small vibration
// in roll and pitch, gravity along world -z. Rates and accelerations come
// from central differences of the closed-form pose (step 1e-5 s: errors
// ~1e-9), so the IMU is exact up to the noise a test adds.

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "datasets/asl_dataset.h"
#include "slam/inertial_initialisation.h"
#include "slam/stereo_camera.h"

namespace firebot::test {

struct GroundMotion {
  double speed = 0.5;           // m/s cruising
  double turn = 0.4;            // rad of yaw swing
  double vibration_rad = 0.003; // roll / pitch amplitude
  double start_s = 0;           // at rest before this
  bool still = false;           // never moves

  Eigen::Matrix3d R_wb(double t) const {
    const double m = moving(t);
    const double yaw = still ? 0.3 : 0.3 + turn * std::sin(0.5 * m) * (1 - std::exp(-m));
    const double roll = still ? 0 : vibration_rad * std::sin(2 * M_PI * 1.3 * t);
    const double pitch = still ? 0 : vibration_rad * std::sin(2 * M_PI * 2.1 * t + 1);
    // A tilted mount (as a camera-aligned IMU) so no axis is aligned with gravity.
    const Eigen::Matrix3d mount = (Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()) *
                                   Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitY())).toRotationMatrix();
    return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX())).toRotationMatrix() * mount;
  }
  Eigen::Vector3d p_wb(double t) const {
    if (still) return {1, 2, 0.5};
    const double m = moving(t);
    // Smooth start: distance s(m) with speed ramping up over the first 2 s.
    const double s = speed * (m - (1 - std::exp(-m)) * 1.0);
    return {1 + s * std::cos(0.2 * std::sin(0.3 * m)), 2 + 0.8 * std::sin(0.25 * s), 0.5};
  }
  double moving(double t) const { return std::max(0.0, t - start_s); }

  Eigen::Vector3d velocity(double t) const { return (p_wb(t + kStep) - p_wb(t - kStep)) / (2 * kStep); }
  Eigen::Vector3d acceleration(double t) const {
    return (p_wb(t + kStep) - 2 * p_wb(t) + p_wb(t - kStep)) / (kStep * kStep);
  }
  Eigen::Vector3d rate_b(double t) const {
    return slam::log_so3(R_wb(t - kStep).transpose() * R_wb(t + kStep)) / (2 * kStep);
  }
  static constexpr double kStep = 1e-4;
};

inline const Eigen::Vector3d kGravityW{0, 0, -slam::kStandardGravity};

struct ImuNoiseSpec {
  double gyro_sigma = 0, accel_sigma = 0;  // per sample
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
  int faulty_accel_axis = -1;              // 30x noise and a fast drift (the simulator's fault)
  int stuck_accel_axis = -1;               // reads a constant
  unsigned seed = 1;
};

// IMU samples at rate_hz over [t0, t1], stamps in ns (camera clock) plus offset_s.
inline std::vector<ImuSample> imu_samples(const GroundMotion& m, double t0, double t1, double rate_hz,
                                          const ImuNoiseSpec& n = {}, double offset_s = 0) {
  std::mt19937 rng(n.seed);
  std::normal_distribution<double> normal;
  std::vector<ImuSample> out;
  double drift = 0;
  for (long k = static_cast<long>(std::ceil(t0 * rate_hz)); k <= static_cast<long>(std::floor(t1 * rate_hz)); ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    const Eigen::Vector3d w = m.rate_b(t) + n.gyro_bias;
    Eigen::Vector3d f = m.R_wb(t).transpose() * (m.acceleration(t) - kGravityW) + n.accel_bias;
    ImuSample s;
    s.t_ns = static_cast<TimestampNs>(std::llround((t + offset_s) * 1e9));
    for (int a = 0; a < 3; ++a) {
      s.gyro[a] = w[a] + n.gyro_sigma * normal(rng);
      const bool faulty = a == n.faulty_accel_axis;
      if (faulty) drift += 0.0226 / std::sqrt(rate_hz) * normal(rng);
      s.accel[a] = f[a] + n.accel_sigma * (faulty ? 30.0 : 1.0) * normal(rng) + (faulty ? drift : 0.0);
      if (a == n.stuck_accel_axis) s.accel[a] = 1.25;
    }
    out.push_back(s);
  }
  return out;
}

// Visual body poses at fps over [t0, t1] with position / rotation noise.
inline std::vector<slam::BodyPose> body_poses(const GroundMotion& m, double t0, double t1, double fps,
                                              double position_noise = 0, double rotation_noise = 0, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  std::vector<slam::BodyPose> out;
  for (long k = static_cast<long>(std::ceil(t0 * fps)); k <= static_cast<long>(std::floor(t1 * fps)); ++k) {
    const double t = static_cast<double>(k) / fps;
    slam::BodyPose p;
    p.t_ns = static_cast<TimestampNs>(std::llround(t * 1e9));
    const Eigen::Vector3d dphi(normal(rng), normal(rng), normal(rng));
    p.R_wb = m.R_wb(t) * slam::exp_so3(rotation_noise * dphi);
    p.p_wb = m.p_wb(t) + position_noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    out.push_back(p);
  }
  return out;
}

inline double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
}

}  // namespace firebot::test
