// ROS 2 message payloads (CDR) decoded as `firebot import` decodes rows of a
// bag (datasets/import/ros2_bag.cpp). The first byte picks the message type.
#include "datasets/import/ros2_bag.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* const kTypes[] = {"sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage",
                                       "sensor_msgs/msg/Imu", "sensor_msgs/msg/CameraInfo",
                                       "tf2_msgs/msg/TFMessage"};
  firebot::fuzz::expect_ok_or_error(
      [&] { firebot::decode_ros2_message_for_fuzzing(kTypes[data[0] % 5], data + 1, size - 1); });
  return 0;
}
