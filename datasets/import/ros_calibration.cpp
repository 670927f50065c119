#include "datasets/import/ros_calibration.h"

#include <cmath>

namespace firebot {

cv::Matx33d rotation_from_quaternion(double w, double x, double y, double z) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (n > 0) {
    w /= n;
    x /= n;
    y /= n;
    z /= n;
  }
  return cv::Matx33d(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),  //
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y));
}

void RosCalibration::apply_to(ImportSink& sink, const std::string& source) const {
  if (sink.has_calibration()) return;
  if (!info[0] || !info[1]) {
    sink.problem("no camera_info", source + ": no CameraInfo for the " + (info[0] ? "right" : "left") +
                                       " camera; pass --left-info/--right-info topics or --calib FILE");
    return;
  }
  std::string why_not;
  std::optional<StereoCalibration> stereo = stereo_from_ros(*info[0], *info[1], why_not);
  std::string from = source + " camera_info";
  if (!stereo) {
    for (const RosTransform& tf : tf_static) {
      const bool right_in_left = tf.parent == frame[0] && tf.child == frame[1];
      const bool left_in_right = tf.parent == frame[1] && tf.child == frame[0];
      if (!right_in_left && !left_in_right) continue;
      StereoCalibration s;
      s.left = camera_from_ros(*info[0]);
      s.right = camera_from_ros(*info[1]);
      set_stereo_extrinsics_from_tf(s, tf.R, tf.t, right_in_left);
      stereo = s;
      from = source + " camera_info + /tf_static " + tf.parent + " -> " + tf.child;
      break;
    }
  }
  if (!stereo) {
    sink.problem("no stereo extrinsics",
                 source + ": " + why_not + ", and /tf_static has no transform between '" + frame[0] + "' and '" +
                     frame[1] + "'; pass --calib FILE (OpenCV stereo or Kalibr camchain)");
    return;
  }
  sink.set_calibration(*stereo, from);
}

}  // namespace firebot
