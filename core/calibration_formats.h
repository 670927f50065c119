#pragma once
// Calibration files of other tools, turned into the project's models:
// - ROS sensor_msgs/CameraInfo (from a bag, or the camera_info YAML that
//   camera_calibration and camera_info_manager write),
// - Kalibr's camchain.yaml (cam0/cam1 intrinsics, T_cn_cnm1, T_cam_imu),
// - one entry point that takes one or two files of any supported kind.
//
// Conventions
// - ROS CameraInfo: R is the camera's rectifying rotation; the right camera's
//   P = [fx' 0 cx' Tx; 0 fy' cy' Ty; 0 0 1 0] with Tx = -fx' * baseline, and
//   P projects points given in the LEFT rectified frame. So
//   x_right = R_r^T (R_l x_left + (Tx/fx', Ty/fy', 0)).
// - Kalibr: T_cn_cnm1 maps cam(n-1) points to cam(n): x_cam1 = T x_cam0;
//   T_cam_imu maps IMU points to the camera, so the camera's T_BS (body = IMU)
//   is its inverse.
// - tf (/tf_static): a transform with parent P and child C is the pose of C in
//   P: x_P = R x_C + t.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/calibration.h"

namespace firebot {

// sensor_msgs/CameraInfo, the fields a calibration needs.
struct RosCameraInfo {
  int width = 0, height = 0;
  std::string distortion_model;  // plumb_bob, rational_polynomial, equidistant
  std::vector<double> D;
  cv::Matx33d K = cv::Matx33d::zeros();
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Matx34d P = cv::Matx34d::zeros();
  std::string frame_id;
};

// The distortion model's canonical name (core/camera_models.h) for a name
// used by ROS, Kalibr, EuRoC or OpenCV (plumb_bob and radtan are
// radial-tangential, rational_polynomial rational, pinhole-equi equidistant);
// "none" and "" are radial-tangential; an unknown name is returned as given.
std::string distortion_model_from_name(const std::string& name);

// The camera of a CameraInfo (not validated; `what` names the source).
CameraModel camera_from_ros(const RosCameraInfo& info);
// The stereo calibration of a pair of CameraInfos from the right camera's P.
// Empty, with the reason in `why_not`, when P holds no baseline (the cameras
// were calibrated one by one).
std::optional<StereoCalibration> stereo_from_ros(const RosCameraInfo& left, const RosCameraInfo& right,
                                                 std::string& why_not);
// A rigid transform from /tf_static as the stereo extrinsics: the pose of
// the right camera in the left (`right_in_left` true) or the other way round.
void set_stereo_extrinsics_from_tf(StereoCalibration& stereo, const cv::Matx33d& R_tf, const cv::Vec3d& t_tf,
                                   bool right_in_left);

// camera_info YAML (image_width, image_height, camera_matrix, distortion_model,
// distortion_coefficients, rectification_matrix, projection_matrix).
// DataError naming the file and key when malformed.
RosCameraInfo read_ros_camera_info_yaml(const std::filesystem::path& file);

// Kalibr camchain.yaml with cam0 and cam1 (pinhole cameras). The cameras'
// T_BS come from T_cam_imu when present (body = IMU), else cam0 is the body.
StereoCalibration read_kalibr_camchain(const std::filesystem::path& file);

// IMU noise of an EuRoC imu0/sensor.yaml or a Kalibr imu.yaml (the same
// four noise keys; Kalibr has update_rate and no T_BS: the IMU is then the
// body). Validated.
ImuModel read_imu_noise_yaml(const std::filesystem::path& file);

// What a calibration file is, from its keys.
enum class CalibrationFormat { OpenCvStereo, KalibrCamchain, RosCameraInfo, EurocSensor, Unknown };
CalibrationFormat detect_calibration_format(const std::filesystem::path& file);
std::string calibration_format_name(CalibrationFormat format);

// One file (OpenCV FileStorage stereo or Kalibr camchain) or two files (left
// and right: ROS camera_info YAML or EuRoC sensor.yaml). Validated; errors
// name the file and what is missing.
StereoCalibration read_stereo_calibration_files(const std::vector<std::filesystem::path>& files);

}  // namespace firebot
