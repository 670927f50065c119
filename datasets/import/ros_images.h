#pragma once
// Pixels of ROS image messages (sensor_msgs/Image, sensor_msgs/CompressedImage)
// as OpenCV images, shared by the ROS 1 and ROS 2 importers. Thermal topics
// carry one channel: mono8/8UC1 or mono16/16UC1 (14-bit cores such as the
// FLIR Boson send their 14 bits in mono16 and the values are kept as sent).
// C++17-clean: the ROS 1 importer includes it.

#include <cstddef>
#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace firebot {

// The fields of a sensor_msgs/Image, its data not copied.
struct RosImageView {
  std::uint32_t width = 0, height = 0;
  std::string encoding;
  bool big_endian = false;
  std::uint32_t step = 0;  // bytes per row
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

// true for the encodings a thermal topic may have.
bool is_thermal_encoding(const std::string& encoding);

// A CV_8UC1 or CV_16UC1 copy of the image (16-bit in host byte order).
// DataError naming `where` for another encoding (rgb8 on a thermal topic),
// a step shorter than a row, or data shorter than height x step.
cv::Mat decode_ros_image(const RosImageView& image, const std::string& where);

// A CompressedImage's PNG (8- or 16-bit; also the 12-byte-header variant of
// compressedDepth) or other format OpenCV decodes, as one channel. DataError
// for data that does not decode or holds colour.
cv::Mat decode_ros_compressed(const std::string& format, const std::uint8_t* data, std::size_t size,
                              const std::string& where);

}  // namespace firebot
