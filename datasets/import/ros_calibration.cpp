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

namespace {

cv::Matx44d rigid(const cv::Matx33d& R, const cv::Vec3d& t) {
  return cv::Matx44d(R(0, 0), R(0, 1), R(0, 2), t[0], R(1, 0), R(1, 1), R(1, 2), t[1], R(2, 0), R(2, 1), R(2, 2), t[2],
                     0, 0, 0, 1);
}

}  // namespace

std::optional<cv::Matx44d> RosCalibration::pose_of(const std::string& child, const std::string& parent) const {
  if (child.empty() || parent.empty()) return std::nullopt;
  for (const RosTransform& tf : tf_static) {
    if (tf.parent == parent && tf.child == child) return rigid(tf.R, tf.t);
    if (tf.parent == child && tf.child == parent) return rigid(tf.R.t(), -(tf.R.t() * tf.t));
  }
  return std::nullopt;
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
  if (const auto T_imu_left = pose_of(frame[0], imu_frame)) {
    // x_left = R x_right + t' with R' = R^T, t' = -R^T T (the inverse of x_right = R x_left + T)
    const cv::Matx44d T_left_right = rigid(stereo->R.t(), -(stereo->R.t() * stereo->T));
    stereo->left.T_BS = *T_imu_left;
    stereo->right.T_BS = *T_imu_left * T_left_right;
    from += " + /tf_static " + imu_frame + " -> " + frame[0];
  } else if (!imu_frame.empty()) {
    sink.problem("no camera-IMU extrinsics",
                 source + ": /tf_static has no transform between the IMU frame '" + imu_frame + "' and '" + frame[0] +
                     "': the cameras' T_BS are left at identity; for `firebot slam --imu` pass --calib with a Kalibr "
                     "camchain (T_cam_imu)");
  }
  sink.set_calibration(*stereo, from);
}

void RosStream::add_image(ImportSink& sink, int cam, TimestampNs stamp, const std::string& frame_id, cv::Mat pixels,
                          const std::string& where) {
  if (stamp == 0) {
    sink.problem("zero header stamp", where + ": header stamp is 0; pass --receive-time to use the bag's time");
    return;
  }
  if (calibration.frame[cam].empty()) calibration.frame[cam] = frame_id;
  last_stamp = stamp;
  sink.add_image(cam, stamp, std::move(pixels), where);
}

}  // namespace firebot
