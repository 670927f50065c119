#include "bench/ground_truth.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "core/camera_models.h"
#include "core/error.h"

namespace firebot {
namespace {

constexpr double kMaxRelativeDepthStep = 0.05;  // 3x3 depth spread beyond 5 %: an occlusion edge

}  // namespace

StereoGroundTruth::StereoGroundTruth(const std::filesystem::path& dataset_root, const StereoCalibration& calibration,
                                     const Rectification& rectification)
    : depth_dir_(dataset_root / "mav0" / "depth0" / "data"), calibration_(calibration), rectification_(rectification) {
  std::error_code ec;
  const auto truth_left = dataset_root / "truth" / "cam0_sensor.yaml", truth_right = dataset_root / "truth" / "cam1_sensor.yaml";
  if (std::filesystem::exists(truth_left, ec) && std::filesystem::exists(truth_right, ec))
    truth_ = stereo_from_euroc(read_euroc_camera(truth_left), read_euroc_camera(truth_right));
  if (std::filesystem::is_directory(depth_dir_, ec))
    for (const auto& entry : std::filesystem::directory_iterator(depth_dir_, ec))
      if (entry.path().extension() == ".png") {
        available_ = true;
        break;
      }
}

cv::Mat StereoGroundTruth::depth_for(TimestampNs t_ns) const {
  if (!available_) return {};
  const std::filesystem::path file = depth_dir_ / (std::to_string(t_ns) + ".png");
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return {};
  const cv::Mat mm = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (mm.empty()) throw DataError(file, "cannot read the depth image (corrupt or not a PNG)");
  if (mm.type() != CV_16UC1) throw DataError(file, "a depth image must be 16-bit single-channel (millimetres)");
  if (mm.size() != calibration_.left.resolution)
    throw DataError(file, "depth image is " + std::to_string(mm.cols) + "x" + std::to_string(mm.rows) +
                              ", the left camera " + std::to_string(calibration_.left.resolution.width) + "x" +
                              std::to_string(calibration_.left.resolution.height));
  cv::Mat metres;
  mm.convertTo(metres, CV_32FC1, 1e-3);
  return metres;
}

std::optional<cv::Point2f> StereoGroundTruth::right_position(const cv::Mat& depth_m, const cv::Point2f& p) const {
  if (depth_m.empty()) return std::nullopt;
  const cv::Matx34d& P1 = rectification_.P1;
  // The ray of the rectified pixel, in the original left camera frame.
  const cv::Vec3d ray_rect((p.x - P1(0, 2)) / P1(0, 0), (p.y - P1(1, 2)) / P1(1, 1), 1.0);
  const cv::Vec3d ray = rectification_.R1.t() * ray_rect;
  if (ray[2] <= 0) return std::nullopt;
  const cv::Vec3d unit_z = ray / ray[2];
  // Its pixel in the original (distorted) left image, where the depth lives.
  // (The left camera's model: equidistant lenses included.)
  const std::vector<cv::Point2d> image =
      project_points(calibration_.left, {cv::Point3d(unit_z[0], unit_z[1], 1.0)});
  if (!std::isfinite(image[0].x) || !std::isfinite(image[0].y)) return std::nullopt;
  const int u = static_cast<int>(std::lround(image[0].x)), v = static_cast<int>(std::lround(image[0].y));
  if (u < 1 || v < 1 || u >= depth_m.cols - 1 || v >= depth_m.rows - 1) return std::nullopt;
  float lo = depth_m.at<float>(v, u), hi = lo;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      lo = std::min(lo, depth_m.at<float>(v + dy, u + dx));
      hi = std::max(hi, depth_m.at<float>(v + dy, u + dx));
    }
  const double z = depth_m.at<float>(v, u);
  if (!(lo > 0.0f) || (hi - lo) > kMaxRelativeDepthStep * z) return std::nullopt;
  if (truth_) return right_position_through_truth(image[0], z);
  // The 3D point in the left frame, in the rectified left frame, then P2.
  const cv::Vec3d X_rect = rectification_.R1 * (unit_z * z);
  const cv::Matx34d& P2 = rectification_.P2;
  const cv::Vec3d q = P2 * cv::Vec4d(X_rect[0], X_rect[1], X_rect[2], 1.0);
  if (q[2] <= 0) return std::nullopt;
  return cv::Point2f(static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2]));
}

std::optional<cv::Point2f> StereoGroundTruth::right_position_through_truth(const cv::Point2d& left_raw,
                                                                           double z) const {
  // The raw left pixel's true ray at the rendered depth, in the true right
  // camera, its raw pixel there, and that pixel as the (wrongly calibrated)
  // rectification of the right image placed it.
  const std::vector<cv::Point2d> ray = undistort_points(truth_->left, {left_raw});
  if (!std::isfinite(ray[0].x) || !std::isfinite(ray[0].y)) return std::nullopt;
  const cv::Vec3d X = truth_->R * cv::Vec3d(ray[0].x * z, ray[0].y * z, z) + truth_->T;
  const std::vector<cv::Point2d> right_raw = project_points(truth_->right, {cv::Point3d(X[0], X[1], X[2])});
  if (!std::isfinite(right_raw[0].x) || !std::isfinite(right_raw[0].y)) return std::nullopt;
  const std::vector<cv::Point2d> rectified =
      undistort_points(calibration_.right, right_raw, rectification_.R2, rectification_.P2);
  if (!std::isfinite(rectified[0].x) || !std::isfinite(rectified[0].y)) return std::nullopt;
  return cv::Point2f(static_cast<float>(rectified[0].x), static_cast<float>(rectified[0].y));
}

}  // namespace firebot
