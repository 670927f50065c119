#include "datasets/import/ros1_bag.h"

#include <algorithm>
#include <cstdio>
#include <iomanip>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/progress.h"
#include "datasets/import/ros_calibration.h"
#include "datasets/import/ros_images.h"

#ifdef FIREBOT_HAVE_ROS1
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <tf2_msgs/TFMessage.h>
#endif

namespace firebot {
namespace fs = std::filesystem;

std::string format_topic_table(const std::vector<BagTopicStats>& topics) {
  std::size_t width = 5, type_width = 4;
  for (const BagTopicStats& t : topics) {
    width = std::max(width, t.topic.size());
    type_width = std::max(type_width, t.type.size());
  }
  std::ostringstream out;
  out << std::left << std::setw(static_cast<int>(width)) << "topic" << "  " << std::setw(static_cast<int>(type_width))
      << "type" << "  " << std::right << std::setw(8) << "messages" << "  " << std::setw(9) << "rate [Hz]" << '\n';
  for (const BagTopicStats& t : topics)
    out << std::left << std::setw(static_cast<int>(width)) << t.topic << "  " << std::setw(static_cast<int>(type_width))
        << t.type << "  " << std::right << std::setw(8) << t.count << "  " << std::setw(9) << std::fixed
        << std::setprecision(1) << t.rate_hz << '\n';
  return out.str();
}

#ifndef FIREBOT_HAVE_ROS1

bool ros1_bags_supported() { return false; }

namespace {
[[noreturn]] void unsupported() {
  throw ConfigError("this firebot was built without ROS 1 bag support: install librosbag-storage-dev, "
                    "libsensor-msgs-dev and libtf2-msgs-dev (scripts/setup.sh does) and rebuild");
}
}  // namespace

std::vector<BagTopicStats> list_ros1_bags(const std::vector<fs::path>&) { unsupported(); }
void import_ros1_bags(const std::vector<fs::path>&, const BagTopics&, ImportSink&, int) { unsupported(); }

struct Ros1BagWriter::Impl {};
Ros1BagWriter::Ros1BagWriter(const fs::path&) { unsupported(); }
Ros1BagWriter::~Ros1BagWriter() = default;
void Ros1BagWriter::image(const std::string&, TimestampNs, const cv::Mat&, const std::string&, const std::string&,
                          TimestampNs) {}
void Ros1BagWriter::compressed_png(const std::string&, TimestampNs, const cv::Mat&, TimestampNs) {}
void Ros1BagWriter::imu(const std::string&, const ImuSample&, TimestampNs) {}
void Ros1BagWriter::camera_info(const std::string&, TimestampNs, const RosCameraInfo&) {}
void Ros1BagWriter::tf_static(TimestampNs, const std::string&, const std::string&, const cv::Vec4d&, const cv::Vec3d&) {}
void Ros1BagWriter::close() {}

#else

bool ros1_bags_supported() { return true; }

namespace {

TimestampNs to_ns(const ros::Time& t) {
  return static_cast<TimestampNs>(t.sec) * 1'000'000'000LL + static_cast<TimestampNs>(t.nsec);
}

// The bags, opened; a bag that rosbag cannot open is named with the reason.
std::vector<std::unique_ptr<rosbag::Bag>> open_bags(const std::vector<fs::path>& files) {
  if (files.empty()) throw ConfigError("import rosbag: no bag given");
  std::vector<std::unique_ptr<rosbag::Bag>> bags;
  for (const fs::path& file : files) {
    std::error_code ec;
    if (!fs::is_regular_file(file, ec))
      throw DataError(file, fs::exists(file, ec) ? "is not a file" : "file not found");
    auto bag = std::make_unique<rosbag::Bag>();
    try {
      bag->open(file.string(), rosbag::bagmode::Read);
    } catch (const ros::Exception& e) {
      throw DataError(file, std::string("cannot be read as a ROS 1 bag (") + e.what() +
                                "); a recording cut short has no index: `rosbag reindex` repairs it");
    }
    bags.push_back(std::move(bag));
  }
  return bags;
}

struct TopicTypes {
  std::map<std::string, std::string> types;  // topic -> datatype
  std::string listing() const {
    std::string text;
    for (const auto& [topic, type] : types) text += (text.empty() ? "" : ", ") + topic + " (" + type + ")";
    return text.empty() ? "none" : text;
  }
};

TopicTypes topic_types(const std::vector<std::unique_ptr<rosbag::Bag>>& bags) {
  TopicTypes result;
  for (const auto& bag : bags) {
    rosbag::View view(*bag);
    for (const rosbag::ConnectionInfo* c : view.getConnections()) result.types[c->topic] = c->datatype;
  }
  return result;
}

void require_topic(const TopicTypes& topics, const std::string& topic, const std::set<std::string>& allowed,
                   const fs::path& bag, const std::string& role) {
  const auto it = topics.types.find(topic);
  if (it == topics.types.end())
    throw DataError(bag, "has no topic '" + topic + "' (" + role + "); topics there: " + topics.listing());
  if (!allowed.count(it->second)) {
    std::string names;
    for (const std::string& a : allowed) names += (names.empty() ? "" : " or ") + a;
    throw DataError(bag, "topic '" + topic + "' (" + role + ") is " + it->second + ", expected " + names);
  }
}

RosCameraInfo info_from_msg(const sensor_msgs::CameraInfo& m) {
  RosCameraInfo info;
  info.width = static_cast<int>(m.width);
  info.height = static_cast<int>(m.height);
  info.distortion_model = m.distortion_model;
  info.D.assign(m.D.begin(), m.D.end());
  std::copy(m.K.begin(), m.K.end(), info.K.val);
  std::copy(m.R.begin(), m.R.end(), info.R.val);
  std::copy(m.P.begin(), m.P.end(), info.P.val);
  info.frame_id = m.header.frame_id;
  return info;
}

// Streams one view over every bag into the sink.
class Ros1Importer {
 public:
  Ros1Importer(const BagTopics& topics, ImportSink& sink, std::string source)
      : topics_(topics), sink_(sink), source_(std::move(source)) {}

  void handle(const rosbag::MessageInstance& m, std::size_t index) {
    const std::string& topic = m.getTopic();
    const std::string where = source_ + " " + topic + " #" + std::to_string(index);
    for (int cam = 0; cam < 2; ++cam) {
      if (topic == (cam == 0 ? topics_.left : topics_.right)) {
        image(cam, m, where);
        return;
      }
      if (topic == (cam == 0 ? topics_.left_info : topics_.right_info)) {
        if (!stream_.calibration.info[cam])
          if (auto info = m.instantiate<sensor_msgs::CameraInfo>()) stream_.calibration.info[cam] = info_from_msg(*info);
        return;
      }
    }
    if (topic == topics_.imu) {
      if (auto imu = m.instantiate<sensor_msgs::Imu>()) {
        ImuSample s;
        s.t_ns = topics_.receive_time ? to_ns(m.getTime()) : to_ns(imu->header.stamp);
        s.gyro = {imu->angular_velocity.x, imu->angular_velocity.y, imu->angular_velocity.z};
        s.accel = {imu->linear_acceleration.x, imu->linear_acceleration.y, imu->linear_acceleration.z};
        if (stream_.calibration.imu_frame.empty()) stream_.calibration.imu_frame = imu->header.frame_id;
        sink_.add_imu(s, where);
      }
      return;
    }
    if (topic == "/tf_static") {
      if (auto tf = m.instantiate<tf2_msgs::TFMessage>()) {
        for (const auto& t : tf->transforms) {
          RosTransform r;
          r.parent = t.header.frame_id;
          r.child = t.child_frame_id;
          const auto& q = t.transform.rotation;
          r.R = rotation_from_quaternion(q.w, q.x, q.y, q.z);
          r.t = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
          stream_.calibration.tf_static.push_back(r);
        }
      }
    }
  }

  const RosCalibration& calibration() const { return stream_.calibration; }
  TimestampNs last_stamp() const { return stream_.last_stamp; }

 private:
  void image(int cam, const rosbag::MessageInstance& m, const std::string& where) {
    cv::Mat pixels;
    TimestampNs stamp = 0;
    std::string frame;
    if (m.getDataType() == "sensor_msgs/CompressedImage") {
      const auto msg = m.instantiate<sensor_msgs::CompressedImage>();
      if (!msg) return;
      pixels = decode_ros_compressed(msg->format, msg->data.data(), msg->data.size(), where);
      stamp = to_ns(msg->header.stamp);
      frame = msg->header.frame_id;
    } else {
      const auto msg = m.instantiate<sensor_msgs::Image>();
      if (!msg) return;
      RosImageView view{msg->width, msg->height, msg->encoding, msg->is_bigendian != 0, msg->step,
                        msg->data.data(), msg->data.size()};
      pixels = decode_ros_image(view, where);
      stamp = to_ns(msg->header.stamp);
      frame = msg->header.frame_id;
    }
    if (topics_.receive_time) stamp = to_ns(m.getTime());
    stream_.add_image(sink_, cam, stamp, frame, std::move(pixels), where);
  }

  const BagTopics& topics_;
  ImportSink& sink_;
  std::string source_;
  RosStream stream_;
};

}  // namespace

std::vector<BagTopicStats> list_ros1_bags(const std::vector<fs::path>& files) {
  const auto bags = open_bags(files);
  std::map<std::string, BagTopicStats> stats;
  std::map<std::string, std::pair<ros::Time, ros::Time>> span;
  for (const auto& bag : bags) {
    rosbag::View view(*bag);
    for (const rosbag::ConnectionInfo* c : view.getConnections()) {
      rosbag::View topic_view(*bag, rosbag::TopicQuery(c->topic));
      BagTopicStats& s = stats[c->topic];
      s.topic = c->topic;
      s.type = c->datatype;
      s.count += topic_view.size();
      if (topic_view.size() == 0) continue;
      auto it = span.find(c->topic);
      const ros::Time b = topic_view.getBeginTime(), e = topic_view.getEndTime();
      if (it == span.end())
        span[c->topic] = {b, e};
      else
        it->second = {std::min(it->second.first, b), std::max(it->second.second, e)};
    }
  }
  std::vector<BagTopicStats> result;
  for (auto& [topic, s] : stats) {
    const auto it = span.find(topic);
    if (it != span.end() && s.count > 1) {
      const double seconds = (it->second.second - it->second.first).toSec();
      if (seconds > 0) s.rate_hz = static_cast<double>(s.count - 1) / seconds;
    }
    result.push_back(s);
  }
  return result;
}

void import_ros1_bags(const std::vector<fs::path>& files, const BagTopics& topics, ImportSink& sink, int progress) {
  const auto bags = open_bags(files);
  const TopicTypes types = topic_types(bags);
  const std::set<std::string> image_types = {"sensor_msgs/Image", "sensor_msgs/CompressedImage"};
  if (topics.left.empty() || topics.right.empty())
    throw ConfigError("import rosbag: --left and --right topics are required; topics there: " + types.listing());
  require_topic(types, topics.left, image_types, files[0], "--left");
  require_topic(types, topics.right, image_types, files[0], "--right");
  std::vector<std::string> wanted = {topics.left, topics.right};
  if (!topics.imu.empty()) {
    require_topic(types, topics.imu, {"sensor_msgs/Imu"}, files[0], "--imu");
    wanted.push_back(topics.imu);
  }
  for (const auto* info : {&topics.left_info, &topics.right_info}) {
    if (info->empty()) continue;
    require_topic(types, *info, {"sensor_msgs/CameraInfo"}, files[0], info == &topics.left_info ? "--left-info" : "--right-info");
    wanted.push_back(*info);
  }
  if (types.types.count("/tf_static") && types.types.at("/tf_static") == "tf2_msgs/TFMessage")
    wanted.push_back("/tf_static");

  rosbag::View view;
  for (const auto& bag : bags) view.addQuery(*bag, rosbag::TopicQuery(wanted));
  const std::string source = files.size() == 1 ? files[0].filename().string() : std::to_string(files.size()) + " bags";
  Ros1Importer importer(topics, sink, source);
  sink.source_info()["format"] = "ROS 1 bag";
  sink.source_info()["topics"] = types.types;
  Progress bar("import", view.size(), progress);
  std::size_t index = 0;
  try {
    for (const rosbag::MessageInstance& m : view) {
      importer.handle(m, index++);
      bar.advance();
      if (index % 64 == 0 && importer.last_stamp() != 0 && !sink.before_window_end(importer.last_stamp())) break;
    }
  } catch (const ros::Exception& e) {
    sink.problem("bag damaged", source + ": reading stopped at message " + std::to_string(index) + ": " + e.what() +
                                    "; the messages before it were imported");
  }
  bar.finish();
  importer.calibration().apply_to(sink, source);
}

// ---------------------------------------------------------------------------
// Writer (tests)
// ---------------------------------------------------------------------------

namespace {

ros::Time to_ros_time(TimestampNs t) {
  return ros::Time(static_cast<std::uint32_t>(t / 1'000'000'000LL), static_cast<std::uint32_t>(t % 1'000'000'000LL));
}

}  // namespace

struct Ros1BagWriter::Impl {
  rosbag::Bag bag;
  bool open = false;
};

Ros1BagWriter::Ros1BagWriter(const fs::path& file) : impl_(std::make_unique<Impl>()) {
  try {
    impl_->bag.open(file.string(), rosbag::bagmode::Write);
  } catch (const ros::Exception& e) {
    throw DataError(file, std::string("cannot be written as a ROS 1 bag: ") + e.what());
  }
  impl_->open = true;
}

Ros1BagWriter::~Ros1BagWriter() {
  try {
    close();
  } catch (const std::exception&) {
    // A destructor must not throw; close() reports errors when called.
  }
}

void Ros1BagWriter::close() {
  if (!impl_->open) return;
  impl_->open = false;
  impl_->bag.close();
}

void Ros1BagWriter::image(const std::string& topic, TimestampNs stamp, const cv::Mat& pixels,
                          const std::string& encoding, const std::string& frame_id, TimestampNs delay_ns) {
  sensor_msgs::Image m;
  m.header.stamp = to_ros_time(stamp);
  m.header.frame_id = frame_id;
  m.height = static_cast<std::uint32_t>(pixels.rows);
  m.width = static_cast<std::uint32_t>(pixels.cols);
  m.encoding = encoding;
  m.is_bigendian = 0;
  const std::size_t row = static_cast<std::size_t>(pixels.cols) * pixels.elemSize();
  m.step = static_cast<std::uint32_t>(row);
  m.data.resize(row * static_cast<std::size_t>(pixels.rows));
  for (int r = 0; r < pixels.rows; ++r) std::memcpy(m.data.data() + row * static_cast<std::size_t>(r), pixels.ptr(r), row);
  impl_->bag.write(topic, to_ros_time(stamp + delay_ns), m);
}

void Ros1BagWriter::compressed_png(const std::string& topic, TimestampNs stamp, const cv::Mat& pixels,
                                   TimestampNs delay_ns) {
  sensor_msgs::CompressedImage m;
  m.header.stamp = to_ros_time(stamp);
  m.format = pixels.depth() == CV_16U ? "mono16; png compressed" : "mono8; png compressed";
  std::vector<std::uint8_t> png;
  cv::imencode(".png", pixels, png);
  m.data = png;
  impl_->bag.write(topic, to_ros_time(stamp + delay_ns), m);
}

void Ros1BagWriter::imu(const std::string& topic, const ImuSample& s, TimestampNs delay_ns) {
  sensor_msgs::Imu m;
  m.header.stamp = to_ros_time(s.t_ns);
  m.header.frame_id = "imu";
  m.orientation.w = 1.0;
  m.angular_velocity.x = s.gyro[0];
  m.angular_velocity.y = s.gyro[1];
  m.angular_velocity.z = s.gyro[2];
  m.linear_acceleration.x = s.accel[0];
  m.linear_acceleration.y = s.accel[1];
  m.linear_acceleration.z = s.accel[2];
  impl_->bag.write(topic, to_ros_time(s.t_ns + delay_ns), m);
}

void Ros1BagWriter::camera_info(const std::string& topic, TimestampNs stamp, const RosCameraInfo& info) {
  sensor_msgs::CameraInfo m;
  m.header.stamp = to_ros_time(stamp);
  m.header.frame_id = info.frame_id;
  m.width = static_cast<std::uint32_t>(info.width);
  m.height = static_cast<std::uint32_t>(info.height);
  m.distortion_model = info.distortion_model;
  m.D = info.D;
  std::copy(info.K.val, info.K.val + 9, m.K.begin());
  std::copy(info.R.val, info.R.val + 9, m.R.begin());
  std::copy(info.P.val, info.P.val + 12, m.P.begin());
  impl_->bag.write(topic, to_ros_time(stamp), m);
}

void Ros1BagWriter::tf_static(TimestampNs stamp, const std::string& parent, const std::string& child,
                              const cv::Vec4d& q, const cv::Vec3d& t) {
  tf2_msgs::TFMessage m;
  geometry_msgs::TransformStamped ts;
  ts.header.stamp = to_ros_time(stamp);
  ts.header.frame_id = parent;
  ts.child_frame_id = child;
  ts.transform.translation.x = t[0];
  ts.transform.translation.y = t[1];
  ts.transform.translation.z = t[2];
  ts.transform.rotation.w = q[0];
  ts.transform.rotation.x = q[1];
  ts.transform.rotation.y = q[2];
  ts.transform.rotation.z = q[3];
  m.transforms.push_back(ts);
  impl_->bag.write("/tf_static", to_ros_time(stamp), m);
}

#endif

}  // namespace firebot
