#pragma once
// Inertial initialisation that works on a ground vehicle.
//
// Why not ORB-SLAM3's: its inertial-only MAP step solves scale, gravity and
// biases from the IMU alone and needs the three axes excited; a robot on a
// garage floor never rolls or pitches, so pitch and roll flip (thesis sec.
// 5.5.2.2, 6) and its "not enough acceleration" test never passes. Here the
// stereo pair gives metric poses from the first frame, so only gravity,
// velocities and biases are unknown, and the problem is linear:
//
// - at rest (robot still, images still): the accelerometer's mean is -g in
//   the body frame and the gyro's mean is its bias;
// - moving: the gyro bias from the rotations between frames (Gauss-Newton on
//   the preintegrated rotations), then velocities, gravity and accelerometer
//   bias by weighted linear least squares from the preintegrated velocity
//   and position changes between the visual poses. Gravity and the
//   accelerometer bias across it are nearly confounded when the body never
//   tilts; a weak prior on the bias and a planar-motion prior (velocities
//   across gravity are small) settle them, and |g| is fixed afterwards.
// Either result is refused when the gravity found disagrees by more than
// 10 degrees with the mean specific force (a flip can never be accepted).

#include <string>
#include <vector>

#include "slam/imu_preintegration.h"

namespace firebot::slam {

constexpr double kStandardGravity = 9.81;  // m/s^2, the simulator's value

// A visual pose of the body (IMU) in the SLAM's world at a camera time.
struct BodyPose {
  TimestampNs t_ns = 0;
  Eigen::Matrix3d R_wb = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_wb = Eigen::Vector3d::Zero();
};

struct InertialInitialisation {
  bool ok = false;
  std::string mode;                    // "stationary" or "moving"
  std::string reason;                  // why not ok
  Eigen::Vector3d gravity_w = Eigen::Vector3d::Zero();
  ImuBias bias;
  std::vector<Eigen::Vector3d> velocities;  // per pose given (moving), zero at rest
  double gravity_vs_specific_force_deg = 0;  // the flip guard's angle
};

struct MovingInitOptions {
  double position_noise_m = 0.005;     // visual per-frame noise
  double accel_bias_prior = 0.2;       // m/s^2, std of the bias prior
  double planar_velocity_prior = 0.1;  // m/s, std of the velocity along gravity
};

// `imu` in the camera clock. Poses sorted by time, spanning the rest.
InertialInitialisation initialise_at_rest(const std::vector<BodyPose>& poses, const std::vector<ImuSample>& imu);
InertialInitialisation initialise_moving(const std::vector<BodyPose>& poses, const std::vector<ImuSample>& imu,
                                         const ImuNoise& noise, const MovingInitOptions& options = {});

// The gyro bias that makes the preintegrated rotations between consecutive
// poses agree with the visual ones (Gauss-Newton, re-integrating each step).
Eigen::Vector3d gyro_bias_from_rotations(const std::vector<BodyPose>& poses, const std::vector<ImuSample>& imu,
                                         const ImuNoise& noise);

// Angle between gravity and minus the mean specific force over the poses
// (both in the world) [deg].
double gravity_specific_force_angle_deg(const Eigen::Vector3d& gravity_w, const std::vector<BodyPose>& poses,
                                        const std::vector<ImuSample>& imu);

}  // namespace firebot::slam
