#include "calib/stereo_quality.h"

#include <algorithm>
#include <cmath>

#include "core/camera_models.h"
#include "core/error.h"

namespace firebot::calib {
namespace {

cv::Matx33d skew(const cv::Vec3d& t) { return {0, -t[2], t[1], t[2], 0, -t[0], -t[1], t[0], 0}; }

// Raw pixels -> undistorted pixels of the same camera (its own K).
std::vector<cv::Point2d> undistorted_pixels(const CameraModel& camera, const std::vector<cv::Point2d>& raw) {
  std::vector<cv::Point2d> out = undistort_points(camera, raw);
  const cv::Matx33d& K = camera.K;
  for (cv::Point2d& p : out) p = {K(0, 0) * p.x + K(0, 1) * p.y + K(0, 2), K(1, 1) * p.y + K(1, 2)};
  return out;
}

void check_pairs(const StereoPoints& o) {
  if (o.left.size() != o.right.size())
    throw ConfigError("calib: an observation has " + std::to_string(o.left.size()) + " left and " +
                    std::to_string(o.right.size()) + " right points");
}

}  // namespace

cv::Matx33d essential_matrix(const StereoCalibration& stereo) {
  const cv::Vec3d t_left = stereo.R.t() * stereo.T;
  return stereo.R * skew(t_left);
}

cv::Matx33d fundamental_matrix(const StereoCalibration& stereo) {
  return stereo.right.K.inv().t() * essential_matrix(stereo) * stereo.left.K.inv();
}

EpipolarError epipolar_error(const StereoCalibration& stereo, const std::vector<StereoPoints>& observations) {
  const cv::Matx33d F = fundamental_matrix(stereo);
  double sum_eq16 = 0.0, sum_distance = 0.0;
  EpipolarError error;
  for (const StereoPoints& o : observations) {
    check_pairs(o);
    if (o.left.empty()) continue;
    const auto left = undistorted_pixels(stereo.left, o.left);
    const auto right = undistorted_pixels(stereo.right, o.right);
    for (std::size_t i = 0; i < left.size(); ++i) {
      const cv::Vec3d p(left[i].x, left[i].y, 1.0), q(right[i].x, right[i].y, 1.0);
      const cv::Vec3d line = F * p;  // the epipolar line of p in the right image
      const double residual = q.dot(line);
      sum_eq16 += residual * residual;
      const double norm = std::hypot(line[0], line[1]);
      const double distance = norm > 0 ? residual / norm : 0.0;
      sum_distance += distance * distance;
      ++error.points;
    }
  }
  if (error.points > 0) {
    error.rms_eq16 = std::sqrt(sum_eq16 / static_cast<double>(error.points));
    error.rms_line_distance_px = std::sqrt(sum_distance / static_cast<double>(error.points));
  }
  return error;
}

RowError rectified_row_error(const StereoCalibration& stereo, const Rectification& rectification,
                             const std::vector<StereoPoints>& observations, int cells_x, int cells_y) {
  if (cells_x < 1 || cells_y < 1) throw ConfigError("calib: the error map needs at least one cell each way");
  RowError error;
  error.cells_x = cells_x;
  error.cells_y = cells_y;
  std::vector<double> cell_sum(static_cast<std::size_t>(cells_x * cells_y), 0.0);
  error.cell_points.assign(cell_sum.size(), 0);
  double sum = 0.0;
  const cv::Size size = stereo.left.resolution;
  for (const StereoPoints& o : observations) {
    check_pairs(o);
    if (o.left.empty()) continue;
    const auto left = undistort_points(stereo.left, o.left, rectification.R1, rectification.P1);
    const auto right = undistort_points(stereo.right, o.right, rectification.R2, rectification.P2);
    for (std::size_t i = 0; i < left.size(); ++i) {
      const double dy = left[i].y - right[i].y;
      sum += dy * dy;
      ++error.points;
      const int cx = std::clamp(static_cast<int>(o.left[i].x * cells_x / std::max(1, size.width)), 0, cells_x - 1);
      const int cy = std::clamp(static_cast<int>(o.left[i].y * cells_y / std::max(1, size.height)), 0, cells_y - 1);
      const std::size_t cell = static_cast<std::size_t>(cy * cells_x + cx);
      cell_sum[cell] += dy * dy;
      ++error.cell_points[cell];
    }
  }
  if (error.points > 0) error.rms_px = std::sqrt(sum / static_cast<double>(error.points));
  error.cell_rms_px.resize(cell_sum.size());
  for (std::size_t c = 0; c < cell_sum.size(); ++c)
    error.cell_rms_px[c] = error.cell_points[c] > 0 ? std::sqrt(cell_sum[c] / static_cast<double>(error.cell_points[c]))
                                                   : std::nan("");
  return error;
}

}  // namespace firebot::calib
