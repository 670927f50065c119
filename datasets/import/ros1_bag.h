#pragma once
// ROS 1 bags (Debian's librosbag-storage) into an ASL sequence through the
// import sink: sensor_msgs/Image and CompressedImage for the two cameras,
// sensor_msgs/Imu, sensor_msgs/CameraInfo for the calibration, /tf_static for
// the stereo extrinsics when the right camera_info has no baseline. Messages
// stream in bag order; memory does not grow with the bag.
// Built only when the ROS 1 libraries were found (FIREBOT_HAVE_ROS1).

#include <filesystem>
#include <string>
#include <vector>

#include "core/calibration_formats.h"
#include "datasets/import/import_sink.h"

namespace firebot {

struct BagTopics {
  std::string left, right, imu, left_info, right_info;
  // Stamp images and IMU samples with the bag's receive time instead of
  // the message header (for drivers that leave the header empty).
  bool receive_time = false;
};

struct BagTopicStats {
  std::string topic, type;
  std::size_t count = 0;
  double rate_hz = 0.0;  // over the topic's first to last receive time
};

// false when this build has no ROS 1 support (the functions then throw).
bool ros1_bags_supported();

std::vector<BagTopicStats> list_ros1_bags(const std::vector<std::filesystem::path>& bags);
// One line per topic: "topic  type  count  rate".
std::string format_topic_table(const std::vector<BagTopicStats>& topics);

// Streams the topics into `sink`. A calibration set on the sink before
// (--calib) wins over the bag's camera_info. DataError for a bag that cannot
// be opened, a topic that is missing (the message lists the topics there) or
// of the wrong type, an image of a non-thermal encoding.
void import_ros1_bags(const std::vector<std::filesystem::path>& bags, const BagTopics& topics, ImportSink& sink,
                      int progress = -1);

// A ROS 1 bag writer for the tests, which write their own bags (the message
// types above; stamps in ns; receive time = stamp + `delay_ns`).
class Ros1BagWriter {
 public:
  explicit Ros1BagWriter(const std::filesystem::path& file);
  ~Ros1BagWriter();
  Ros1BagWriter(const Ros1BagWriter&) = delete;
  Ros1BagWriter& operator=(const Ros1BagWriter&) = delete;
  // Raw Image; `encoding` as ROS names it; 16-bit pixels written little-endian.
  void image(const std::string& topic, TimestampNs stamp, const cv::Mat& pixels, const std::string& encoding,
             const std::string& frame_id = "", TimestampNs delay_ns = 0);
  void compressed_png(const std::string& topic, TimestampNs stamp, const cv::Mat& pixels, TimestampNs delay_ns = 0);
  void imu(const std::string& topic, const ImuSample& sample, TimestampNs delay_ns = 0);
  void camera_info(const std::string& topic, TimestampNs stamp, const RosCameraInfo& info);
  void tf_static(TimestampNs stamp, const std::string& parent, const std::string& child, const cv::Vec4d& q_wxyz,
                 const cv::Vec3d& t);
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace firebot
