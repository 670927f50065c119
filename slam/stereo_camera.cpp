#include "slam/stereo_camera.h"

#include <cmath>

#include "core/calibration.h"
#include "core/error.h"

namespace firebot::slam {

StereoCamera StereoCamera::from_rectification(const Rectification& rect) {
  StereoCamera cam;
  cam.fx = rect.P1(0, 0);
  cam.fy = rect.P1(1, 1);
  cam.cx = rect.P1(0, 2);
  cam.cy = rect.P1(1, 2);
  cam.baseline = rect.baseline;
  cam.size = rect.size;
  const bool finite = std::isfinite(cam.fx) && std::isfinite(cam.fy) && std::isfinite(cam.cx) &&
                      std::isfinite(cam.cy) && std::isfinite(cam.baseline);
  if (!finite || cam.fx <= 0 || cam.fy <= 0 || cam.size.width <= 0 || cam.size.height <= 0)
    throw CalibrationError("rectified stereo camera: focal lengths and image size must be positive and finite");
  if (!(cam.baseline > 0))
    throw CalibrationError("rectified stereo camera: the right camera must lie on the left camera's +x side "
                           "(baseline " + std::to_string(cam.baseline) + " m); are cam0 and cam1 swapped?");
  return cam;
}

Eigen::Matrix3d exp_so3(const Eigen::Vector3d& omega) {
  const double angle = omega.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
}

Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Pose normalised(const Pose& T) {
  Pose out = Pose::Identity();
  out.linear() = Eigen::Quaterniond(T.rotation()).normalized().toRotationMatrix();
  out.translation() = T.translation();
  return out;
}

}  // namespace firebot::slam
