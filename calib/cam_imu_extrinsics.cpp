#include "calib/cam_imu_extrinsics.h"

namespace firebot::calib {

cv::Matx44d cam0_body_pose(const Eigen::Matrix3d& R_cam_imu, const cv::Matx44d& T_b_imu,
                           const cv::Matx44d& current_T_b_cam0, const std::optional<Eigen::Vector3d>& t_cam_imu) {
  cv::Matx33d R_b_imu;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R_b_imu(r, c) = T_b_imu(r, c);
  cv::Matx33d R_imu_cam;  // R_cam_imu^T
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R_imu_cam(r, c) = R_cam_imu(c, r);
  const cv::Matx33d R_b_cam = R_b_imu * R_imu_cam;
  cv::Vec3d position(current_T_b_cam0(0, 3), current_T_b_cam0(1, 3), current_T_b_cam0(2, 3));
  if (t_cam_imu) {
    // p_imu = R_imu_cam p_cam - R_imu_cam t: cam0's origin in the IMU frame, then in the body.
    const cv::Vec3d t((*t_cam_imu)[0], (*t_cam_imu)[1], (*t_cam_imu)[2]);
    const cv::Vec3d in_imu = -(R_imu_cam * t);
    position = R_b_imu * in_imu + cv::Vec3d(T_b_imu(0, 3), T_b_imu(1, 3), T_b_imu(2, 3));
  }
  cv::Matx44d T = cv::Matx44d::eye();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T(r, c) = R_b_cam(r, c);
    T(r, 3) = position[r];
  }
  return T;
}

cv::Matx44d cam1_body_pose(const cv::Matx44d& T_b_cam0, const StereoCalibration& stereo) {
  cv::Matx44d T_cam1_cam0 = cv::Matx44d::eye();  // x_right = R x_left + T
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T_cam1_cam0(r, c) = stereo.R(r, c);
    T_cam1_cam0(r, 3) = stereo.T[r];
  }
  return T_b_cam0 * T_cam1_cam0.inv();
}

}  // namespace firebot::calib
