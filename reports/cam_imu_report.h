#pragma once
// What `firebot calib cam-imu` writes besides its JSON: cam_imu.md (the
// numbers and how to read them) and cam_imu_rates.svg (|omega| of camera
// and IMU after synchronisation, and the per-axis residual of the rotation).

#include <opencv2/core.hpp>
#include <string>

#include "calib/camera_imu.h"

namespace firebot::report {

struct CamImuReport {
  std::string dataset;
  std::string translation_source;  // where T_BS's translation came from (it is not estimated)
  cv::Matx44d T_BS_cam0 = cv::Matx44d::eye(), T_BS_cam1 = cv::Matx44d::eye();
  double tracking_s = 0, total_s = 0;
};

std::string cam_imu_markdown(const calib::CamImuResult& result, const CamImuReport& report);
std::string cam_imu_rates_svg(const calib::CamImuResult& result);

}  // namespace firebot::report
