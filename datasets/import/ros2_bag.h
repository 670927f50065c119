#pragma once
// ROS 2 bags in the sqlite3 storage (a folder with metadata.yaml and .db3
// files, or one .db3) into an ASL sequence through the import sink, with the
// CDR decoding of exactly the messages the ROS 1 importer reads:
// sensor_msgs/msg/Image, CompressedImage, Imu, CameraInfo and
// tf2_msgs/msg/TFMessage on /tf_static. MCAP storage is not read (the
// message says how to convert). Rows stream in the order they were recorded.
// The writer and the encoders are for the tests, which write their own bags.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/import/import_sink.h"
#include "core/calibration_formats.h"
#include "datasets/import/ros1_bag.h"  // BagTopics, BagTopicStats

namespace firebot {

std::vector<BagTopicStats> list_ros2_bag(const std::filesystem::path& bag);
void import_ros2_bag(const std::filesystem::path& bag, const BagTopics& topics, ImportSink& sink, int progress = -1);

struct Ros2Stamp {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
};

// Decodes one message payload of `type` (sensor_msgs/msg/Image,
// CompressedImage, Imu, CameraInfo, tf2_msgs/msg/TFMessage) exactly as the
// importer does and drops the result: the entry point of
// tests/fuzz/fuzz_cdr_ros2.cpp. DataError for a damaged message.
void decode_ros2_message_for_fuzzing(const std::string& type, const std::uint8_t* data, std::size_t size);

// CDR payloads of the message types, for writing test bags.
std::vector<std::uint8_t> encode_ros2_image(const Ros2Stamp& stamp, const std::string& frame_id,
                                            const std::string& encoding, std::uint32_t width, std::uint32_t height,
                                            std::uint32_t step, const std::vector<std::uint8_t>& data,
                                            bool big_endian_pixels = false, bool little_endian_cdr = true);
std::vector<std::uint8_t> encode_ros2_compressed_image(const Ros2Stamp& stamp, const std::string& frame_id,
                                                       const std::string& format, const std::vector<std::uint8_t>& data);
std::vector<std::uint8_t> encode_ros2_imu(const Ros2Stamp& stamp, const double gyro[3], const double accel[3],
                                          bool little_endian_cdr = true);
std::vector<std::uint8_t> encode_ros2_camera_info(const Ros2Stamp& stamp, const RosCameraInfo& info,
                                                  bool little_endian_cdr = true);

// A minimal rosbag2 sqlite3 writer: <folder>/<name>_0.db3 and metadata.yaml.
class Ros2BagWriter {
 public:
  explicit Ros2BagWriter(const std::filesystem::path& folder);
  ~Ros2BagWriter();
  Ros2BagWriter(const Ros2BagWriter&) = delete;
  Ros2BagWriter& operator=(const Ros2BagWriter&) = delete;
  int add_topic(const std::string& name, const std::string& type);
  void write(int topic_id, std::int64_t receive_time_ns, const std::vector<std::uint8_t>& cdr);
  void close();  // also writes metadata.yaml

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace firebot
