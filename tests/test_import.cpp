// firebot import: ROS 1 bags, ROS 2 bags and image folders written by the
// tests themselves, into ASL sequences that AslDataset reads unchanged.

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <functional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "core/calibration_formats.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "datasets/import/cdr.h"
#include "datasets/import/image_folder.h"
#include "datasets/import/import_sink.h"
#include "datasets/import/ros1_bag.h"
#include "datasets/import/ros2_bag.h"
#include "tests/tests_support.h"

namespace firebot {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;

constexpr TimestampNs kStart = 1'600'000'000'000'000'000LL;  // an epoch in ns
constexpr TimestampNs kFramePeriod = 50'000'000;             // 20 Hz
constexpr TimestampNs kRightOffset = 1'000'000;              // right 1 ms after left

// What a recording holds: pixels per camera, IMU samples, camera infos.
struct Recording {
  std::vector<cv::Mat> left, right;
  std::vector<TimestampNs> stamps;  // left stamps
  std::vector<ImuSample> imu;
  RosCameraInfo info[2];
};

cv::Mat random_image(std::mt19937& rng, cv::Size size, int type) {
  cv::Mat m(size, type);
  std::uniform_int_distribution<int> value(0, type == CV_16UC1 ? 65535 : 255);
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) {
      if (type == CV_16UC1)
        m.at<std::uint16_t>(r, c) = static_cast<std::uint16_t>(value(rng));
      else
        m.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(value(rng));
    }
  return m;
}

// fx = 100, baseline 0.1 m: the right P's Tx is -fx * B = -10.
RosCameraInfo camera_info(bool right) {
  RosCameraInfo info;
  info.width = 64;
  info.height = 48;
  info.distortion_model = "plumb_bob";
  info.D = {-0.1, 0.01, 0.0, 0.0, 0.0};
  info.K = cv::Matx33d(100, 0, 32, 0, 100, 24, 0, 0, 1);
  info.P = cv::Matx34d(100, 0, 32, right ? -10.0 : 0.0, 0, 100, 24, 0, 0, 0, 1, 0);
  info.frame_id = right ? "right_optical" : "left_optical";
  return info;
}

Recording make_recording(std::size_t pairs, int type = CV_16UC1, cv::Size size = {64, 48}) {
  std::mt19937 rng(7);
  Recording rec;
  for (std::size_t i = 0; i < pairs; ++i) {
    rec.stamps.push_back(kStart + static_cast<TimestampNs>(i) * kFramePeriod);
    rec.left.push_back(random_image(rng, size, type));
    rec.right.push_back(random_image(rng, size, type));
  }
  for (TimestampNs t = kStart; t < kStart + static_cast<TimestampNs>(pairs) * kFramePeriod; t += 5'000'000) {
    ImuSample s;
    s.t_ns = t;
    s.gyro = {0.01, -0.02, 0.03};
    s.accel = {0.1, 0.2, 9.81};
    rec.imu.push_back(s);
  }
  rec.info[0] = camera_info(false);
  rec.info[1] = camera_info(true);
  return rec;
}

// Messages in receive order as a driver sends them: IMU interleaved.
void write_ros1(const fs::path& file, const Recording& rec, bool compressed = false, bool with_info = true) {
  Ros1BagWriter bag(file);
  std::size_t k = 0;
  for (std::size_t i = 0; i < rec.stamps.size(); ++i) {
    const TimestampNs t = rec.stamps[i];
    while (k < rec.imu.size() && rec.imu[k].t_ns <= t) bag.imu("/imu", rec.imu[k++], 200'000);
    if (with_info && i == 0) {
      bag.camera_info("/left/camera_info", t, rec.info[0]);
      bag.camera_info("/right/camera_info", t, rec.info[1]);
    }
    const std::string enc = rec.left[i].depth() == CV_16U ? "mono16" : "mono8";
    if (compressed) {
      bag.compressed_png("/left/image", t, rec.left[i], 2'000'000);
      bag.compressed_png("/right/image", t + kRightOffset, rec.right[i], 2'000'000);
    } else {
      bag.image("/left/image", t, rec.left[i], enc, "left_optical", 2'000'000);
      bag.image("/right/image", t + kRightOffset, rec.right[i], enc, "right_optical", 2'000'000);
    }
  }
  while (k < rec.imu.size()) bag.imu("/imu", rec.imu[k++], 200'000);
}

Ros2Stamp stamp2(TimestampNs t) {
  return {static_cast<std::int32_t>(t / 1'000'000'000LL), static_cast<std::uint32_t>(t % 1'000'000'000LL)};
}

std::vector<std::uint8_t> pixel_bytes(const cv::Mat& m, bool big_endian) {
  std::vector<std::uint8_t> bytes;
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) {
      if (m.depth() == CV_16U) {
        const std::uint16_t v = m.at<std::uint16_t>(r, c);
        const std::uint8_t lo = static_cast<std::uint8_t>(v & 0xFF), hi = static_cast<std::uint8_t>(v >> 8);
        bytes.push_back(big_endian ? hi : lo);
        bytes.push_back(big_endian ? lo : hi);
      } else {
        bytes.push_back(m.at<std::uint8_t>(r, c));
      }
    }
  return bytes;
}

void write_ros2(const fs::path& folder, const Recording& rec, bool big_endian = false) {
  Ros2BagWriter bag(folder);
  const int left = bag.add_topic("/left/image", "sensor_msgs/msg/Image");
  const int right = bag.add_topic("/right/image", "sensor_msgs/msg/Image");
  const int imu = bag.add_topic("/imu", "sensor_msgs/msg/Imu");
  const int left_info = bag.add_topic("/left/camera_info", "sensor_msgs/msg/CameraInfo");
  const int right_info = bag.add_topic("/right/camera_info", "sensor_msgs/msg/CameraInfo");
  std::size_t k = 0;
  for (std::size_t i = 0; i < rec.stamps.size(); ++i) {
    const TimestampNs t = rec.stamps[i];
    while (k < rec.imu.size() && rec.imu[k].t_ns <= t) {
      const ImuSample& s = rec.imu[k++];
      bag.write(imu, s.t_ns + 200'000, encode_ros2_imu(stamp2(s.t_ns), s.gyro.val, s.accel.val, !big_endian));
    }
    if (i == 0) {
      bag.write(left_info, t, encode_ros2_camera_info(stamp2(t), rec.info[0], !big_endian));
      bag.write(right_info, t, encode_ros2_camera_info(stamp2(t), rec.info[1], !big_endian));
    }
    const bool wide = rec.left[i].depth() == CV_16U;
    const auto step = static_cast<std::uint32_t>(rec.left[i].cols * (wide ? 2 : 1));
    const std::string enc = wide ? "16UC1" : "mono8";
    bag.write(left, t + 2'000'000,
              encode_ros2_image(stamp2(t), "left_optical", enc, 64, 48, step, pixel_bytes(rec.left[i], big_endian),
                                big_endian, !big_endian));
    bag.write(right, t + 3'000'000,
              encode_ros2_image(stamp2(t + kRightOffset), "right_optical", enc, 64, 48, step,
                                pixel_bytes(rec.right[i], big_endian), big_endian, !big_endian));
  }
  while (k < rec.imu.size()) {
    const ImuSample& s = rec.imu[k++];
    bag.write(imu, s.t_ns + 200'000, encode_ros2_imu(stamp2(s.t_ns), s.gyro.val, s.accel.val, !big_endian));
  }
}

BagTopics standard_topics(bool with_info = true) {
  BagTopics topics;
  topics.left = "/left/image";
  topics.right = "/right/image";
  topics.imu = "/imu";
  if (with_info) {
    topics.left_info = "/left/camera_info";
    topics.right_info = "/right/camera_info";
  }
  return topics;
}

ImportOptions options_for(const fs::path& out) {
  ImportOptions options;
  options.out = out;
  options.source = "test";
  return options;
}

bool same_pixels(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

// The imported sequence holds exactly the recording.
void check_sequence(const fs::path& out, const Recording& rec, bool with_imu = true) {
  const AslDataset ds(out);
  REQUIRE(ds.pairs().size() == rec.stamps.size());
  for (std::size_t i = 0; i < rec.stamps.size(); ++i) {
    CHECK(ds.pairs()[i].t_ns == rec.stamps[i]);
    CHECK(ds.pairs()[i].right.t_ns == rec.stamps[i] + kRightOffset);
    const StereoFrame f = ds.load_pair(i);
    const cv::Mat left = rec.left[i].depth() == CV_16U ? f.left.raw16 : f.left.img8;
    const cv::Mat right = rec.right[i].depth() == CV_16U ? f.right.raw16 : f.right.img8;
    CHECK(same_pixels(left, rec.left[i]));
    CHECK(same_pixels(right, rec.right[i]));
  }
  REQUIRE(ds.calibration());
  CHECK(ds.calibration()->T[0] == Approx(-0.1));
  CHECK(ds.calibration()->left.K(0, 0) == Approx(100.0));
  if (!with_imu) return;
  REQUIRE(ds.imu().size() == rec.imu.size());
  CHECK(ds.imu().front().accel[2] == Approx(9.81));
}

std::string read_all(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

nlohmann::json import_json(const fs::path& out) { return nlohmann::json::parse(read_all(out / "import.json")); }

bool has_problem(const fs::path& out, const std::string& kind) {
  const nlohmann::json j = import_json(out);
  for (const auto& p : j["summary"]["problems"])
    if (p["kind"] == kind) return true;
  return false;
}

void truncate_file(const fs::path& file, double fraction) {
  const std::string bytes = read_all(file);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(static_cast<double>(bytes.size()) * fraction));
}

}  // namespace

// ---------------------------------------------------------------------------
// Calibration formats, on cases computed by hand
// ---------------------------------------------------------------------------

TEST_CASE("stereo from ROS camera_info: R = R_r^T R_l, T = R_r^T (Tx/fx, Ty/fy, 0)", "[import][calibration]") {
  RosCameraInfo left = camera_info(false), right = camera_info(true);
  std::string why;
  auto s = stereo_from_ros(left, right, why);
  REQUIRE(s);
  CHECK(s->T[0] == Approx(-0.1));  // Tx / fx = -10 / 100
  CHECK(cv::norm(s->R - cv::Matx33d::eye()) < 1e-12);
  CHECK(s->left.distortion_model == "radial-tangential");
  // Right camera rotated by 90 degrees about z for rectification: R_r = Rz(90),
  // so R = Rz(90)^T and T = Rz(90)^T (-0.1, 0, 0) = (0, 0.1, 0).
  right.R = cv::Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 1);
  s = stereo_from_ros(left, right, why);
  REQUIRE(s);
  CHECK(s->T[0] == Approx(0.0).margin(1e-12));
  CHECK(s->T[1] == Approx(0.1));
  CHECK(s->R(0, 1) == Approx(1.0));
  // No baseline: calibrated one by one.
  right.P(0, 3) = 0.0;
  CHECK_FALSE(stereo_from_ros(left, right, why));
  CHECK(why.find("no baseline") != std::string::npos);
}

TEST_CASE("camera_info R and P from OpenCV's stereoRectify give back the stereo R and T", "[import][calibration]") {
  StereoCalibration truth;
  truth.left = camera_from_ros(camera_info(false));
  truth.right = camera_from_ros(camera_info(true));
  const cv::Vec3d rvec(0.02, -0.03, 0.01);
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  truth.R = cv::Matx33d(R);
  truth.T = cv::Vec3d(-0.12, 0.004, -0.002);
  const Rectification rect = build_rectification(truth, 0.0);
  RosCameraInfo left = camera_info(false), right = camera_info(true);
  left.R = rect.R1;
  left.P = rect.P1;
  right.R = rect.R2;
  right.P = rect.P2;
  std::string why;
  const auto s = stereo_from_ros(left, right, why);
  REQUIRE(s);
  CHECK(cv::norm(s->R - truth.R) < 1e-9);
  CHECK(cv::norm(s->T - truth.T) < 1e-9);
}

TEST_CASE("camera_info and Kalibr model names map to the camera models", "[import][calibration]") {
  CHECK(distortion_model_from_name("plumb_bob") == "radial-tangential");
  CHECK(distortion_model_from_name("rational_polynomial") == "rational");
  CHECK(distortion_model_from_name("equidistant") == "equidistant");
  CHECK(distortion_model_from_name("pinhole-equi") == "equidistant");
  CHECK(distortion_model_from_name("none") == "radial-tangential");
  CHECK(distortion_model_from_name("fov") == "fov");  // unknown: validate() refuses it
  RosCameraInfo fisheye = camera_info(false), fisheye_right = camera_info(true);
  fisheye.distortion_model = fisheye_right.distortion_model = "equidistant";
  fisheye.D = fisheye_right.D = {0.01, -0.002, 0.0005, 0.0};
  std::string why;
  const auto s = stereo_from_ros(fisheye, fisheye_right, why);
  REQUIRE(s);
  CHECK_NOTHROW(validate(*s, "fisheye"));
  fisheye.D = {0.1, 0.01, 0, 0, 0, 0, 0, 0};
  fisheye.distortion_model = "rational_polynomial";
  CHECK_NOTHROW(validate(camera_from_ros(fisheye), "rational"));
  fisheye.distortion_model = "fov";
  CHECK_THROWS_WITH(validate(camera_from_ros(fisheye), "left.yaml"), Catch::Contains("left.yaml") && Catch::Contains("fov"));
}

TEST_CASE("tf extrinsics: the right camera 0.1 m along x of the left gives T = (-0.1, 0, 0)", "[import][calibration]") {
  StereoCalibration s;
  set_stereo_extrinsics_from_tf(s, cv::Matx33d::eye(), {0.1, 0, 0}, true);
  CHECK(s.T[0] == Approx(-0.1));
  set_stereo_extrinsics_from_tf(s, cv::Matx33d::eye(), {-0.1, 0, 0}, false);
  CHECK(s.T[0] == Approx(-0.1));
}

TEST_CASE("Kalibr camchain and ROS camera_info YAML are read", "[import][calibration]") {
  TempDir dir;
  const fs::path camchain = dir.path() / "camchain.yaml";
  testing::write_text(camchain,
                      "cam0:\n  camera_model: pinhole\n  intrinsics: [400.0, 401.0, 320.0, 256.0]\n"
                      "  distortion_model: radtan\n  distortion_coeffs: [-0.2, 0.05, 0.001, -0.001]\n"
                      "  resolution: [640, 512]\n"
                      "  T_cam_imu:\n  - [1.0, 0.0, 0.0, 0.05]\n  - [0.0, 1.0, 0.0, 0.0]\n"
                      "  - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n"
                      "cam1:\n  camera_model: pinhole\n  intrinsics: [402.0, 403.0, 321.0, 255.0]\n"
                      "  distortion_model: radtan\n  distortion_coeffs: [-0.2, 0.05, 0.0, 0.0]\n"
                      "  resolution: [640, 512]\n"
                      "  T_cn_cnm1:\n  - [1.0, 0.0, 0.0, -0.12]\n  - [0.0, 1.0, 0.0, 0.0]\n"
                      "  - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n");
  CHECK(detect_calibration_format(camchain) == CalibrationFormat::KalibrCamchain);
  const StereoCalibration s = read_stereo_calibration_files({camchain});
  CHECK(s.left.K(1, 1) == Approx(401.0));
  CHECK(s.right.K(0, 2) == Approx(321.0));
  CHECK(s.T[0] == Approx(-0.12));
  // T_BS = T_cam_imu^-1: the left camera at x = -0.05 m in the IMU frame.
  CHECK(s.left.T_BS(0, 3) == Approx(-0.05));
  // The right camera: (T_10 T_c0_imu)^-1 puts it at x = -0.05 + 0.12.
  CHECK(s.right.T_BS(0, 3) == Approx(0.07));

  const fs::path left = dir.path() / "left.yaml", right = dir.path() / "right.yaml";
  auto write_info = [](const fs::path& file, double tx) {
    testing::write_text(file, "image_width: 640\nimage_height: 512\ncamera_name: thermal\n"
                              "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [400, 0, 320, 0, 400, 256, 0, 0, 1]\n"
                              "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
                              "  data: [-0.1, 0.01, 0, 0, 0]\n"
                              "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
                              "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [400, 0, 320, " +
                                  std::to_string(tx) + ", 0, 400, 256, 0, 0, 0, 1, 0]\n");
  };
  write_info(left, 0.0);
  write_info(right, -48.0);  // baseline 0.12 m
  CHECK(detect_calibration_format(left) == CalibrationFormat::RosCameraInfo);
  const StereoCalibration r = read_stereo_calibration_files({left, right});
  CHECK(r.T[0] == Approx(-0.12));
  CHECK(r.left.resolution == cv::Size(640, 512));
  // One camera_info alone cannot make a stereo calibration.
  CHECK_THROWS_WITH(read_stereo_calibration_files({left}), Catch::Contains("right camera's file"));
  const fs::path kalibr_imu = dir.path() / "imu.yaml";
  testing::write_text(kalibr_imu, "accelerometer_noise_density: 0.002\naccelerometer_random_walk: 0.0003\n"
                                  "gyroscope_noise_density: 0.00017\ngyroscope_random_walk: 2e-05\n"
                                  "rostopic: /imu0\nupdate_rate: 200.0\n");
  const ImuModel imu = read_imu_noise_yaml(kalibr_imu);
  CHECK(imu.rate_hz == Approx(200.0));
  CHECK(imu.gyroscope_noise_density == Approx(0.00017));
}

TEST_CASE("the sensor.yaml templates of the guide read", "[import][calibration]") {
  const fs::path templates = fs::path(FIREBOT_SOURCE_DIR) / "configs" / "templates";
  const CameraModel camera = read_euroc_camera(templates / "camera_sensor.yaml");
  CHECK(camera.resolution == cv::Size(640, 512));
  CHECK(read_euroc_imu(templates / "imu_sensor.yaml").rate_hz == Approx(200.0));
  CHECK(read_imu_noise_yaml(templates / "imu_sensor.yaml").gyroscope_noise_density == Approx(0.00017));
}

// ---------------------------------------------------------------------------
// CDR
// ---------------------------------------------------------------------------

TEST_CASE("CDR aligns each primitive to its size after the header, in both byte orders", "[import][cdr]") {
  for (const bool little : {true, false}) {
    CdrWriter w(little);
    w.u8(7);
    w.f64(1.5);  // 7 padding bytes before it
    w.string("ab");
    w.u32(9);
    const auto& b = w.buffer();
    // header 4 + u8 1 + pad 7 + f64 8 + len 4 + "ab\0" 3 + pad 1 + u32 4 = 32
    CHECK(b.size() == 32);
    CHECK(b[1] == (little ? 1 : 0));
    CdrReader r(b.data(), b.size(), "msg");
    CHECK(r.u8() == 7);
    CHECK(r.f64() == 1.5);
    CHECK(r.string() == "ab");
    CHECK(r.u32() == 9);
    CHECK_THROWS_AS(r.u32(), DataError);  // past the end: an error, not a read
  }
  const std::uint8_t huge[] = {0, 1, 0, 0, 0xFF, 0xFF, 0xFF, 0x7F};
  CdrReader r(huge, sizeof(huge), "msg");
  CHECK_THROWS_WITH(r.bytes(), Catch::Contains("longer than"));
}

// ---------------------------------------------------------------------------
// ROS 1
// ---------------------------------------------------------------------------

TEST_CASE("a ROS 1 bag with mono16 stereo, camera_info and IMU imports exactly", "[import][ros1]") {
  REQUIRE(ros1_bags_supported());  // scripts/setup.sh installs the ROS 1 libraries
  TempDir dir;
  const Recording rec = make_recording(12);
  write_ros1(dir.path() / "rec.bag", rec);
  ImportSink sink(options_for(dir.path() / "out"));
  import_ros1_bags({dir.path() / "rec.bag"}, standard_topics(), sink, 0);
  const ImportSummary summary = sink.finish();
  CHECK(summary.pairs == 12);
  CHECK(summary.bit_depth == 16);
  CHECK(summary.calibration_written);
  CHECK(summary.imu_rate_hz == Approx(200.0));
  check_sequence(dir.path() / "out", rec);
  CHECK(import_json(dir.path() / "out")["status"] == "ok");

  const std::vector<BagTopicStats> topics = list_ros1_bags({dir.path() / "rec.bag"});
  REQUIRE(topics.size() == 5);
  for (const BagTopicStats& t : topics)
    if (t.topic == "/left/image") {
      CHECK(t.type == "sensor_msgs/Image");
      CHECK(t.count == 12);
      CHECK(t.rate_hz == Approx(20.0));
    }
}

TEST_CASE("ROS 1 compressed 16-bit PNG images and 8-bit images import exactly", "[import][ros1]") {
  REQUIRE(ros1_bags_supported());  // scripts/setup.sh installs the ROS 1 libraries
  TempDir dir;
  const Recording rec = make_recording(5);
  write_ros1(dir.path() / "c.bag", rec, true);
  ImportSink sink(options_for(dir.path() / "out"));
  import_ros1_bags({dir.path() / "c.bag"}, standard_topics(), sink, 0);
  sink.finish();
  check_sequence(dir.path() / "out", rec);

  const Recording rec8 = make_recording(4, CV_8UC1);
  write_ros1(dir.path() / "8.bag", rec8);
  ImportSink sink8(options_for(dir.path() / "out8"));
  import_ros1_bags({dir.path() / "8.bag"}, standard_topics(), sink8, 0);
  CHECK(sink8.finish().bit_depth == 8);
  check_sequence(dir.path() / "out8", rec8);
}

TEST_CASE("ROS 1 bad input: missing topic, rgb8, truncated bag, zero focal length, time window", "[import][ros1]") {
  REQUIRE(ros1_bags_supported());  // scripts/setup.sh installs the ROS 1 libraries
  TempDir dir;
  const Recording rec = make_recording(6);
  write_ros1(dir.path() / "rec.bag", rec);
  SECTION("a missing topic lists the topics there") {
    ImportSink sink(options_for(dir.path() / "out"));
    BagTopics topics = standard_topics();
    topics.right = "/cam1/image_raw";
    CHECK_THROWS_WITH(import_ros1_bags({dir.path() / "rec.bag"}, topics, sink, 0),
                      Catch::Contains("no topic '/cam1/image_raw'") && Catch::Contains("/right/image (sensor_msgs/Image)"));
  }
  SECTION("an IMU topic given as a camera is the wrong type") {
    ImportSink sink(options_for(dir.path() / "out"));
    BagTopics topics = standard_topics();
    topics.left = "/imu";
    CHECK_THROWS_WITH(import_ros1_bags({dir.path() / "rec.bag"}, topics, sink, 0),
                      Catch::Contains("is sensor_msgs/Imu"));
  }
  SECTION("rgb8 on a thermal topic") {
    {
      Ros1BagWriter bag(dir.path() / "rgb.bag");
      const cv::Mat colour(48, 64, CV_8UC3, cv::Scalar(1, 2, 3));
      bag.image("/left/image", kStart, colour, "rgb8");
      bag.image("/right/image", kStart, colour, "rgb8");
    }
    ImportSink sink(options_for(dir.path() / "out"));
    BagTopics topics = standard_topics(false);
    topics.imu.clear();
    CHECK_THROWS_WITH(import_ros1_bags({dir.path() / "rgb.bag"}, topics, sink, 0),
                      Catch::Contains("encoding 'rgb8' is not a thermal image"));
    sink.fail("rgb8");
    CHECK_FALSE(fs::exists(dir.path() / "out"));  // refused at the first image: nothing written
  }
  SECTION("a truncated bag names the file and the repair") {
    fs::copy_file(dir.path() / "rec.bag", dir.path() / "cut.bag");
    truncate_file(dir.path() / "cut.bag", 0.5);
    ImportSink sink(options_for(dir.path() / "out"));
    CHECK_THROWS_WITH(import_ros1_bags({dir.path() / "cut.bag"}, standard_topics(), sink, 0),
                      Catch::Contains("cut.bag") && Catch::Contains("rosbag reindex"));
  }
  SECTION("camera_info with zero focal length: imported, no sensor.yaml, the problem listed") {
    Recording bad = rec;
    bad.info[0].K(0, 0) = 0.0;
    write_ros1(dir.path() / "f0.bag", bad);
    ImportSink sink(options_for(dir.path() / "out"));
    import_ros1_bags({dir.path() / "f0.bag"}, standard_topics(), sink, 0);
    const ImportSummary s = sink.finish();
    CHECK(s.pairs == 6);
    CHECK_FALSE(s.calibration_written);
    CHECK_FALSE(fs::exists(dir.path() / "out" / "mav0" / "cam0" / "sensor.yaml"));
    CHECK(has_problem(dir.path() / "out", "calibration invalid"));
  }
  SECTION("no baseline in camera_info: the extrinsics and the IMU's come from /tf_static") {
    Recording mono = rec;
    mono.info[1].P(0, 3) = 0.0;
    write_ros1(dir.path() / "tf.bag", mono);
    {
      // The same recording again with /tf_static: right 0.1 m along the left's x,
      // the left camera 0.05 m along the IMU's y.
      Ros1BagWriter bag(dir.path() / "tf2.bag");
      bag.tf_static(kStart, "left_optical", "right_optical", {1, 0, 0, 0}, {0.1, 0, 0});
      bag.tf_static(kStart, "imu", "left_optical", {1, 0, 0, 0}, {0, 0.05, 0});
      for (std::size_t i = 0; i < mono.stamps.size(); ++i) {
        if (i == 0) {
          bag.camera_info("/left/camera_info", mono.stamps[0], mono.info[0]);
          bag.camera_info("/right/camera_info", mono.stamps[0], mono.info[1]);
        }
        bag.imu("/imu", mono.imu[i]);
        bag.image("/left/image", mono.stamps[i], mono.left[i], "mono16", "left_optical");
        bag.image("/right/image", mono.stamps[i] + kRightOffset, mono.right[i], "mono16", "right_optical");
      }
    }
    ImportSink without(options_for(dir.path() / "out_no_tf"));
    import_ros1_bags({dir.path() / "tf.bag"}, standard_topics(), without, 0);
    CHECK_FALSE(without.finish().calibration_written);
    CHECK(has_problem(dir.path() / "out_no_tf", "no stereo extrinsics"));
    ImportSink with(options_for(dir.path() / "out_tf"));
    import_ros1_bags({dir.path() / "tf2.bag"}, standard_topics(), with, 0);
    CHECK(with.finish().calibration_written);
    const StereoCalibration s = *AslDataset(dir.path() / "out_tf").calibration();
    CHECK(s.T[0] == Approx(-0.1));
    CHECK(s.left.T_BS(1, 3) == Approx(0.05));
    CHECK(s.right.T_BS(0, 3) == Approx(0.1));  // x_imu of the right camera's origin
    CHECK(s.right.T_BS(1, 3) == Approx(0.05));
  }
  SECTION("--start and --duration keep a window of the stamps") {
    ImportOptions o = options_for(dir.path() / "out");
    o.start_s = 0.1;
    o.duration_s = 0.1;
    ImportSink sink(o);
    import_ros1_bags({dir.path() / "rec.bag"}, standard_topics(), sink, 0);
    CHECK(sink.finish().pairs == 2);  // frames at 0.10 and 0.15 s (0.20 s + 1 ms right is outside)
  }
}

// ---------------------------------------------------------------------------
// ROS 2
// ---------------------------------------------------------------------------

TEST_CASE("a ROS 2 sqlite3 bag imports to the same sequence as the ROS 1 bag", "[import][ros2]") {
  TempDir dir;
  const Recording rec = make_recording(10);
  for (const bool big_endian : {false, true}) {
    const fs::path bag = dir.path() / (big_endian ? "be_bag" : "le_bag");
    const fs::path out = dir.path() / (big_endian ? "be_out" : "le_out");
    write_ros2(bag, rec, big_endian);
    ImportSink sink(options_for(out));
    import_ros2_bag(bag, standard_topics(), sink, 0);
    const ImportSummary s = sink.finish();
    CHECK(s.pairs == 10);
    check_sequence(out, rec);
  }
  if (ros1_bags_supported()) {
    write_ros1(dir.path() / "rec.bag", rec);
    ImportSink sink(options_for(dir.path() / "ros1_out"));
    import_ros1_bags({dir.path() / "rec.bag"}, standard_topics(), sink, 0);
    sink.finish();
    for (const char* file : {"mav0/cam0/data.csv", "mav0/cam1/data.csv", "mav0/imu0/data.csv", "mav0/cam0/sensor.yaml",
                             "mav0/cam1/sensor.yaml"})
      CHECK(read_all(dir.path() / "ros1_out" / file) == read_all(dir.path() / "le_out" / file));
    const std::string first = std::to_string(rec.stamps[3]) + ".png";
    CHECK(read_all(dir.path() / "ros1_out/mav0/cam0/data" / first) == read_all(dir.path() / "le_out/mav0/cam0/data" / first));
  }
  const std::vector<BagTopicStats> topics = list_ros2_bag(dir.path() / "le_bag");
  CHECK(topics.size() == 5);
}

TEST_CASE("ROS 2 bad input: truncated database, MCAP storage, missing topic", "[import][ros2]") {
  TempDir dir;
  const Recording rec = make_recording(4);
  write_ros2(dir.path() / "bag", rec);
  SECTION("missing topic") {
    ImportSink sink(options_for(dir.path() / "out"));
    BagTopics topics = standard_topics();
    topics.imu = "/imu0";
    CHECK_THROWS_WITH(import_ros2_bag(dir.path() / "bag", topics, sink, 0),
                      Catch::Contains("no topic '/imu0'") && Catch::Contains("/imu (sensor_msgs/msg/Imu)"));
  }
  SECTION("truncated .db3") {
    truncate_file(dir.path() / "bag" / "bag_0.db3", 0.3);
    ImportSink sink(options_for(dir.path() / "out"));
    try {
      import_ros2_bag(dir.path() / "bag", standard_topics(), sink, 0);
      sink.finish();
      FAIL("a truncated database imported without an error");
    } catch (const DataError& e) {
      CHECK_THAT(e.what(), Catch::Contains("bag_0.db3") || Catch::Contains("no stereo pair"));
    }
  }
  SECTION("MCAP storage is named, with what to run") {
    testing::write_text(dir.path() / "mcap" / "metadata.yaml",
                        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n");
    ImportSink sink(options_for(dir.path() / "out"));
    CHECK_THROWS_WITH(import_ros2_bag(dir.path() / "mcap", standard_topics(), sink, 0),
                      Catch::Contains("MCAP") && Catch::Contains("ros2 bag convert"));
  }
}

// ---------------------------------------------------------------------------
// Image folders
// ---------------------------------------------------------------------------

TEST_CASE("time stamps from file names: the unit detected", "[import][images]") {
  CHECK(number_in_name("frame_000123.tiff") == "000123");
  CHECK(number_in_name("1403636579.763555527.png") == "1403636579.763555527");
  CHECK(number_in_name("left-1600000000123456789.png") == "1600000000123456789");
  auto g = stamps_from_numbers({"1600000000000000000", "1600000000050000000"}, "x");
  CHECK(g.unit == "ns");
  CHECK(g.stamps[1] == 1600000000050000000LL);
  g = stamps_from_numbers({"1600000000000000", "1600000000050000"}, "x");
  CHECK(g.unit == "us");
  CHECK(g.stamps[1] == 1600000000050000000LL);
  g = stamps_from_numbers({"1600000000000", "1600000000050"}, "x");
  CHECK(g.unit == "ms");
  g = stamps_from_numbers({"1403636579.763555527", "1403636579.8"}, "x");
  CHECK(g.unit == "s");
  CHECK(g.stamps[0] == 1403636579763555527LL);  // exact, no double rounding
  CHECK(g.stamps[1] == 1403636579800000000LL);
  // Relative stamps: 50 ms steps in ms, us and ns.
  CHECK(stamps_from_numbers({"0", "50", "100"}, "x").unit == "ms");
  CHECK(stamps_from_numbers({"0", "50000", "100000"}, "x").unit == "us");
  CHECK(stamps_from_numbers({"0", "50000000", "100000000"}, "x").unit == "ns");
  CHECK_THROWS_WITH(stamps_from_numbers({"0", "1", "2", "3"}, "left/"), Catch::Contains("frame numbers"));
  // Numbers that do not fit in 64-bit ns are the user's to fix, named, not std::out_of_range.
  CHECK_THROWS_AS(stamps_from_numbers({"16000000000000000000000", "16000000000000050000000"}, "left/"), ConfigError);
  CHECK_THROWS_WITH(stamps_from_numbers({"16000000000000000000000", "16000000000000050000000"}, "left/"),
                    Catch::Contains("left/") && Catch::Contains("does not fit in 64-bit nanoseconds"));
  // 9223372036854775807 ns fits; the same count in ms (x 10^6) does not.
  CHECK_THROWS_AS(stamps_from_numbers({"9223372036854", "9223372036904"}, "x"), ConfigError);
  CHECK_THROWS_AS(stamps_from_numbers({"99999999999999999999.5", "99999999999999999999.6"}, "x"), ConfigError);
  CHECK_THROWS_AS(stamps_from_numbers({"9223372036.9", "9223372037.0"}, "x"), ConfigError);  // whole + fraction
}

TEST_CASE("folders of 16-bit TIFF and PNG import with each timestamp convention", "[import][images]") {
  TempDir dir;
  const Recording rec = make_recording(6);
  auto write_folder = [&](const std::string& name, const std::string& ext,
                          const std::function<std::string(std::size_t, int)>& file_name) {
    for (int cam = 0; cam < 2; ++cam) {
      const fs::path folder = dir.path() / name / (cam == 0 ? "left" : "right");
      fs::create_directories(folder);
      for (std::size_t i = 0; i < rec.stamps.size(); ++i)
        cv::imwrite((folder / (file_name(i, cam) + ext)).string(), cam == 0 ? rec.left[i] : rec.right[i]);
    }
  };
  auto stamp = [&](std::size_t i, int cam) { return rec.stamps[i] + (cam == 1 ? kRightOffset : 0); };
  auto run = [&](const std::string& name, ImageFolderOptions o) {
    o.left = dir.path() / name / "left";
    o.right = dir.path() / name / "right";
    ImportSink sink(options_for(dir.path() / (name + "_out")));
    std::string why_not;
    sink.set_calibration(*stereo_from_ros(rec.info[0], rec.info[1], why_not), "test");
    import_image_folders(o, sink, 0);
    return sink.finish();
  };
  write_folder("ns_tiff", ".tiff", [&](std::size_t i, int cam) { return std::to_string(stamp(i, cam)); });
  CHECK(run("ns_tiff", {}).pairs == 6);
  check_sequence(dir.path() / "ns_tiff_out", rec, false);

  write_folder("us_png", ".png", [&](std::size_t i, int cam) { return "img_" + std::to_string(stamp(i, cam) / 1000); });
  CHECK(run("us_png", {}).pairs == 6);
  check_sequence(dir.path() / "us_png_out", rec, false);

  write_folder("seconds", ".png", [&](std::size_t i, int cam) {
    const TimestampNs t = stamp(i, cam);
    char text[64];
    std::snprintf(text, sizeof(text), "%lld.%09lld", static_cast<long long>(t / 1'000'000'000LL),
                  static_cast<long long>(t % 1'000'000'000LL));
    return std::string(text);
  });
  CHECK(run("seconds", {}).pairs == 6);
  check_sequence(dir.path() / "seconds_out", rec, false);

  // Frame numbers: refused without --rate; --rate gives t = i / rate.
  write_folder("numbered", ".tif", [](std::size_t i, int) { return "frame_" + std::to_string(i); });
  CHECK_THROWS_WITH(run("numbered", {}), Catch::Contains("frame numbers"));
  ImageFolderOptions rate;
  rate.rate_hz = 20.0;
  CHECK(run("numbered", rate).pairs == 6);
  const AslDataset ds(dir.path() / "numbered_out");
  CHECK(ds.pairs()[5].t_ns == 250'000'000);
  // --stamps: one per line in file-name order (seconds).
  std::string lines;
  for (std::size_t i = 0; i < rec.stamps.size(); ++i) lines += std::to_string(i * 0.05 + 10.0) + "\n";
  testing::write_text(dir.path() / "stamps.txt", lines);
  ImageFolderOptions stamped;
  stamped.stamps_file = dir.path() / "stamps.txt";
  fs::remove_all(dir.path() / "numbered_out");
  CHECK(run("numbered", stamped).pairs == 6);
  CHECK(AslDataset(dir.path() / "numbered_out").pairs()[1].t_ns == 10'050'000'000LL);
}

TEST_CASE("image folders: left/right size mismatch, stamps going backwards, a corrupt file", "[import][images]") {
  TempDir dir;
  std::mt19937 rng(3);
  const fs::path left = dir.path() / "left", right = dir.path() / "right";
  fs::create_directories(left);
  fs::create_directories(right);
  for (int i = 0; i < 4; ++i) {
    const std::string name = std::to_string(kStart + i * kFramePeriod) + ".png";
    cv::imwrite((left / name).string(), random_image(rng, {64, 48}, CV_16UC1));
    cv::imwrite((right / name).string(), random_image(rng, {32, 24}, CV_16UC1));
  }
  ImageFolderOptions o;
  o.left = left;
  o.right = right;
  {
    ImportSink sink(options_for(dir.path() / "out"));
    import_image_folders(o, sink, 0);
    CHECK_THROWS_WITH(sink.finish(), Catch::Contains("no stereo pair written"));
    CHECK(import_json(dir.path() / "out")["status"] == "failed");
    CHECK(has_problem(dir.path() / "out", "left/right differ"));
  }
  // Right images of the same size, one corrupt.
  for (int i = 0; i < 4; ++i)
    cv::imwrite((right / (std::to_string(kStart + i * kFramePeriod) + ".png")).string(),
                random_image(rng, {64, 48}, CV_16UC1));
  testing::write_text(right / (std::to_string(kStart + 2 * kFramePeriod) + ".png"), "\x89PNG truncated");
  {
    ImportSink sink(options_for(dir.path() / "out2"));
    import_image_folders(o, sink, 0);
    const ImportSummary s = sink.finish();
    CHECK(s.pairs == 3);
    CHECK(s.unpaired[0] == 1);
    CHECK(has_problem(dir.path() / "out2", "unreadable image"));
    CHECK(has_problem(dir.path() / "out2", "no calibration"));
  }
  // The sink refuses stamps going backwards per camera and keeps the rest.
  {
    ImportSink sink(options_for(dir.path() / "out3"));
    const cv::Mat img = random_image(rng, {64, 48}, CV_16UC1);
    sink.add_image(0, kStart + kFramePeriod, img.clone(), "a");
    sink.add_image(1, kStart + kFramePeriod, img.clone(), "b");
    sink.add_image(0, kStart, img.clone(), "c");
    sink.add_image(0, kStart + 2 * kFramePeriod, img.clone(), "d");
    sink.add_image(1, kStart + 2 * kFramePeriod, img.clone(), "e");
    const ImportSummary s = sink.finish();
    CHECK(s.pairs == 2);
    CHECK(s.dropped[0] == 1);
    CHECK(has_problem(dir.path() / "out3", "stamps going backwards"));
  }
  // An output folder that already holds a sequence is refused.
  CHECK_THROWS_WITH(ImportSink(options_for(dir.path() / "out2")), Catch::Contains("already holds a sequence"));
}

}  // namespace firebot
