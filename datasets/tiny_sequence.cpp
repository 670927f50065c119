#include "datasets/tiny_sequence.h"

#include <cmath>
#include <random>

#include "core/error.h"
#include "datasets/asl_dataset.h"

namespace firebot {
namespace {

constexpr double kFocalPx = 100.0;
constexpr double kSpeedPxPerFrame = 2.0;  // sideways image motion

// Scene radiance (raw counts) at panorama coordinates (u, v).
double scene_counts(double u, double v, int height) {
  double value = 22000.0 + 2500.0 * std::sin(u / 13.0) * std::cos(v / 9.0) + 1500.0 * std::sin(u / 5.0 + v / 7.0);
  // Warm objects: Gaussian bumps on a fixed grid.
  for (int k = 0; k < 12; ++k) {
    const double cu = 20.0 + 37.0 * k;
    const double cv = 40.0 + 23.0 * (k % 4);
    const double d2 = (u - cu) * (u - cu) + (v - cv) * (v - cv);
    value += 6000.0 * std::exp(-d2 / 30.0);
  }
  // Hot smoke under the ceiling (top 12 % of the rows) and a fire blob.
  if (v < 0.12 * height) value = 43000.0 + 500.0 * std::sin(u / 3.0);
  const double fire = (u - 120.0) * (u - 120.0) + (v - 70.0) * (v - 70.0);
  if (fire < 60.0) value = 52000.0;
  return value;
}

cv::Mat render(const TinySequenceOptions& o, double offset_u, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 30.0);
  cv::Mat image(o.height, o.width, o.bit_depth == 16 ? CV_16UC1 : CV_8UC1);
  for (int y = 0; y < o.height; ++y) {
    for (int x = 0; x < o.width; ++x) {
      const double counts = scene_counts(x + offset_u, y, o.height) + noise(rng);
      if (o.bit_depth == 16) {
        image.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(std::clamp(counts, 0.0, 65535.0));
      } else {  // 8-bit: a fixed linear map of the scene range 20000-36000 to 0-255
        image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::clamp((counts - 20000.0) / 16000.0 * 255.0, 0.0, 255.0));
      }
    }
  }
  return image;
}

StereoCalibration tiny_calibration(const TinySequenceOptions& o) {
  CameraModel camera;
  camera.resolution = cv::Size(o.width, o.height);
  camera.K = cv::Matx33d(kFocalPx, 0, o.width / 2.0, 0, kFocalPx, o.height / 2.0, 0, 0, 1);
  camera.distortion = {0.0, 0.0, 0.0, 0.0};
  camera.rate_hz = o.fps;
  StereoCalibration stereo;
  stereo.left = camera;
  stereo.right = camera;
  // Baseline chosen so the constant disparity corresponds to a 1.33 m deep wall.
  stereo.right.T_BS(0, 3) = 0.08;
  stereo.T = cv::Vec3d(-0.08, 0.0, 0.0);
  return stereo;
}

}  // namespace

void write_tiny_sequence(const std::filesystem::path& root, const TinySequenceOptions& o) {
  if (o.bit_depth != 8 && o.bit_depth != 16) throw ConfigError("tiny sequence: bit_depth must be 8 or 16");
  if (o.pairs < 1 || o.width < 16 || o.height < 16) throw ConfigError("tiny sequence: too few pairs or pixels");
  std::mt19937 rng(o.seed);
  AslWriter writer(root);
  const StereoCalibration calibration = tiny_calibration(o);
  writer.write_calibration(calibration);

  const auto period_ns = static_cast<TimestampNs>(std::llround(1e9 / o.fps));
  cv::Mat previous_left, previous_right;
  std::vector<PoseStamped> poses;
  for (int i = 0; i < o.pairs; ++i) {
    const TimestampNs t = o.start_ns + i * period_ns;
    const double offset = kSpeedPxPerFrame * i;
    cv::Mat left, right;
    if (i == o.frozen_pair && i > 0) {  // FFC: the camera repeats its last image
      left = previous_left;
      right = previous_right;
    } else {
      left = render(o, offset, rng);
      right = render(o, offset + o.disparity_px, rng);
    }
    writer.add_image(0, t, left);
    writer.add_image(1, t, right);
    previous_left = left;
    previous_right = right;
    // The camera moves sideways by kSpeedPxPerFrame px at the wall depth.
    const double depth_m = kFocalPx * 0.08 / o.disparity_px;
    PoseStamped pose;
    pose.t_ns = t;
    pose.position = cv::Vec3d(offset * depth_m / kFocalPx, 0.0, 0.0);
    poses.push_back(pose);
  }

  // IMU at 100 Hz: constant velocity, no rotation, gravity along -y of the camera.
  ImuModel imu;
  imu.rate_hz = 100.0;
  imu.gyroscope_noise_density = 1.7e-4;
  imu.gyroscope_random_walk = 2e-5;
  imu.accelerometer_noise_density = 2e-3;
  imu.accelerometer_random_walk = 3e-3;
  writer.write_imu_model(imu);
  const TimestampNs end_ns = o.start_ns + (o.pairs - 1) * period_ns;
  for (TimestampNs t = o.start_ns; t <= end_ns; t += 10'000'000) writer.add_imu({t, {0.0, 0.0, 0.0}, {0.0, -9.81, 0.0}});
  writer.write_groundtruth(poses);
  writer.flush();
}

}  // namespace firebot
