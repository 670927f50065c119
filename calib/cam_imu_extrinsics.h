#pragma once
// The cameras' T_BS (EuRoC: the sensor's pose in the body frame) from the
// estimated camera-IMU rotation.
//
// The rotation is estimated; the translation is not (thesis sec. 4.1.5: it
// only shows in the accelerations through the lever arm; the thesis takes it
// from the CAD model, eq. 53). It is either kept (cam0's position in the
// body frame as the dataset's T_BS has it) or given as eq. 53's c_t_b, the
// IMU's origin in cam0's frame.

#include <Eigen/Core>
#include <optional>
#include <opencv2/core.hpp>

#include "core/calibration.h"

namespace firebot::calib {

// cam0 in the body frame: T_b_cam0 = T_b_imu * T_imu_cam0, with T_imu_cam0's
// rotation R_cam_imu^T and its translation from `t_cam_imu` (p_cam0 =
// R_cam_imu p_imu + t_cam_imu) or, without it, cam0's position in the body
// of `current_T_b_cam0`.
cv::Matx44d cam0_body_pose(const Eigen::Matrix3d& R_cam_imu, const cv::Matx44d& T_b_imu,
                           const cv::Matx44d& current_T_b_cam0, const std::optional<Eigen::Vector3d>& t_cam_imu);

// cam1 in the body frame: cam0's composed with the stereo extrinsics
// (x_right = R x_left + T, so cam1 in cam0 is [R^T, -R^T T]).
cv::Matx44d cam1_body_pose(const cv::Matx44d& T_b_cam0, const StereoCalibration& stereo);

}  // namespace firebot::calib
