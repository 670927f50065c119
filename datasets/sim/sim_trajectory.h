#pragma once
// Ground-vehicle motion with analytic derivatives.
//
// World frame: x along the garage (0..20 m), y across (0..15 m), z up.
// Vehicle frame: x forward, y left, z up. The left camera sits at the vehicle
// reference point, looking forward (camera z = vehicle x, camera x = -y,
// camera y = -z). The planar path (x, y, yaw) is a chain of quintic Hermite
// segments between key poses (position, velocity and zero acceleration at
// each key), so position, velocity and acceleration are continuous and known
// exactly; small roll/pitch vibration and a vertical bob are sums of sines.
// With stationary_start_s > 0 the vehicle first stands still (engine off: no
// vibration either) at the drive's first pose for that long, and the drive
// follows shifted by it.
//
// The calib_rotation drive (`firebot calib cam-imu`) does not drive: the rig
// stands at one place and is turned by hand, yaw back and forth through key
// poses, roll and pitch as slow sums of sines of vibration_deg amplitude
// faded in over the drive's first 2 s, so that the rates start from zero.
// Rotation about all three axes is the point: the camera-IMU rotation is
// fixed by rates about two independent axes at least; about one axis only,
// any rotation about that axis fits as well (calib/procrustes.h).

#include <opencv2/core.hpp>
#include <vector>

#include "datasets/sim/sim_options.h"

namespace firebot::sim {

struct KeyPose {
  double t = 0;             // seconds from the start of the drive
  double x = 0, y = 0, yaw = 0;
  double vx = 0, vy = 0, yaw_rate = 0;
};

// Kinematic state of the left camera at one instant (world frame).
struct CameraState {
  cv::Vec3d position;      // camera centre
  cv::Vec3d velocity;
  cv::Vec3d acceleration;
  cv::Matx33d R_wc;        // camera -> world rotation
  cv::Vec3d omega_c;       // angular velocity in the camera frame [rad/s]
  cv::Vec3d omega_dot_c;   // its derivative [rad/s^2]
};

class Trajectory {
 public:
  Trajectory(const SimOptions& options, std::vector<KeyPose> keys);
  // The standstill and the drive [s].
  double duration() const { return stationary_s_ + keys_.back().t; }
  CameraState state(double t) const;   // t in seconds from the start, clamped to the drive
  double stationary_start_s() const { return stationary_s_; }
  const std::vector<KeyPose>& keys() const { return keys_; }

 private:
  struct Planar {
    double x, y, yaw, dx, dy, dyaw, ddx, ddy, ddyaw;
  };
  // These take the time from the drive's start (after the standstill).
  double drive_duration() const { return keys_.back().t; }
  CameraState drive_state(double t) const;
  Planar planar(double t) const;
  cv::Vec3d vehicle_omega(double t) const;  // body rates in the vehicle frame
  std::vector<KeyPose> keys_;
  double stationary_s_;
  double shake_mps2_;  // imu_vibration_mps2
  double height_;
  double vib_rad_;
  bool hand_held_;  // calib_rotation: vib_rad_ is the hand's roll/pitch amplitude
  double phase_[4];
};

// The default drives (sec. 5.5.2): drive in, circle the central cars, revisit
// the entry point, then leave in reverse (TSC 1-2: counter-clockwise for the
// cold preset, clockwise for the warm one) or, on a wider loop, turn and
// drive out (TSC 3, the hot preset).
Trajectory make_drive(const SimOptions& options);

// Camera (vehicle) -> camera mounting rotation: columns are the camera axes in
// the vehicle frame.
cv::Matx33d vehicle_from_camera();

cv::Vec4d quaternion_wxyz(const cv::Matx33d& R);

}  // namespace firebot::sim
