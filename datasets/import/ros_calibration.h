#pragma once
// The calibration a ROS recording carries: the two cameras' CameraInfo and,
// for pairs calibrated one by one, the rigid transform between the camera
// frames in /tf_static. Shared by the ROS 1 and ROS 2 importers.
// C++17-clean: the ROS 1 importer includes it.

#include <optional>
#include <string>
#include <vector>

#include "core/calibration_formats.h"
#include "datasets/import/import_sink.h"

namespace firebot {

struct RosTransform {
  std::string parent, child;
  cv::Matx33d R = cv::Matx33d::eye();  // x_parent = R x_child + t
  cv::Vec3d t;
};

cv::Matx33d rotation_from_quaternion(double w, double x, double y, double z);

struct RosCalibration {
  std::optional<RosCameraInfo> info[2];  // the first CameraInfo of each camera
  std::string frame[2];                  // the images' header.frame_id
  std::string imu_frame;                 // the IMU messages' header.frame_id
  std::vector<RosTransform> tf_static;

  // Sets the sink's calibration from the CameraInfos (extrinsics from the
  // right P, else from /tf_static between the two frames) unless the sink
  // already has one; otherwise lists a problem saying what to pass. The
  // cameras' T_BS (body = IMU, as EuRoC) come from /tf_static between the
  // IMU's frame and the left camera's when it has one.
  void apply_to(ImportSink& sink, const std::string& source) const;

 private:
  // The pose of frame `child` in frame `parent` from one direct /tf_static
  // transform in either direction; empty when there is none.
  std::optional<cv::Matx44d> pose_of(const std::string& child, const std::string& parent) const;
};

// What both importers keep while they stream a bag.
struct RosStream {
  RosCalibration calibration;
  TimestampNs last_stamp = 0;  // of the last image handed on; the window check reads it
  // Hands a decoded image of camera `cam` to the sink; a zero stamp (a driver
  // that leaves the header empty) is listed instead. Remembers the camera's
  // frame for the extrinsics.
  void add_image(ImportSink& sink, int cam, TimestampNs stamp, const std::string& frame_id, cv::Mat pixels,
                 const std::string& where);
};

}  // namespace firebot
