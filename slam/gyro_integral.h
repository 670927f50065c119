#pragma once
// The gyroscope's integral G(t) = int w dt over a stream of IMU samples,
// exact for rates linear between samples, so that the rotation vector over
// [a, b] is G(b) - G(a) for small rotations (50 ms of a 0.5 rad/s turn is
// 0.025 rad, its second-order term 3e-4 rad, below tracking's noise) and
// (G(b) - G(a)) / (b - a) is the mean rate over [a, b]. Used by the
// time-offset search (slam/imu_time_offset.h) and the camera-IMU
// calibration (calib/camera_imu.h).

#include <Eigen/Core>
#include <vector>

#include "datasets/asl_dataset.h"

namespace firebot::slam {

class GyroIntegral {
 public:
  // `imu` sorted by time; kept by reference, so it must outlive this.
  explicit GyroIntegral(const std::vector<ImuSample>& imu);
  // Whether t (seconds, the samples' clock) lies within the samples.
  bool covers(double t_s) const;
  // G(t); clamped to the ends outside the samples.
  Eigen::Vector3d at(double t_s) const;

 private:
  double stamp(std::size_t i) const;
  Eigen::Vector3d rate(std::size_t i) const;
  const std::vector<ImuSample>& imu_;
  std::vector<Eigen::Vector3d> integral_;
};

}  // namespace firebot::slam
