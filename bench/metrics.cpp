#include "bench/metrics.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>

namespace firebot {

std::vector<bool> ransac_fundamental_inliers(const std::vector<cv::Point2f>& left,
                                             const std::vector<cv::Point2f>& right, const RansacSettings& settings) {
  std::vector<bool> inliers(left.size(), false);
  if (left.size() != right.size() || static_cast<int>(left.size()) < std::max(8, settings.min_matches)) return inliers;
  cv::Mat mask;
  cv::Mat F;
  try {
    F = cv::findFundamentalMat(left, right, cv::FM_RANSAC, settings.threshold_px, settings.confidence, mask);
  } catch (const cv::Exception&) {
    return inliers;  // degenerate input (e.g. all points identical): no model, no inliers
  }
  if (F.empty() || mask.empty()) return inliers;
  for (std::size_t i = 0; i < inliers.size(); ++i) inliers[i] = mask.at<std::uint8_t>(static_cast<int>(i)) != 0;
  return inliers;
}

double match_rate(std::size_t matches, std::size_t keypoints_left) {
  return keypoints_left == 0 ? 0.0 : static_cast<double>(matches) / static_cast<double>(keypoints_left);
}

double recall(std::size_t inliers, std::size_t matches) {
  return matches == 0 ? 0.0 : static_cast<double>(inliers) / static_cast<double>(matches);
}

std::optional<double> distribution_entropy(const std::vector<cv::Point2f>& points, cv::Size image,
                                           const EntropyGrid& grid) {
  if (points.empty() || image.width <= 0 || image.height <= 0) return std::nullopt;
  std::vector<std::size_t> counts(static_cast<std::size_t>(grid.bins()), 0);
  for (const cv::Point2f& p : points) {
    const int c = std::clamp(static_cast<int>(std::floor(p.x * grid.columns / image.width)), 0, grid.columns - 1);
    const int r = std::clamp(static_cast<int>(std::floor(p.y * grid.rows / image.height)), 0, grid.rows - 1);
    ++counts[static_cast<std::size_t>(r * grid.columns + c)];
  }
  const double q = 1.0 / grid.bins();
  const double total = static_cast<double>(points.size());
  double h = 0.0;
  for (const std::size_t n : counts) {
    const double p = static_cast<double>(n) / total;
    const double f = (p / q - 1.0) * (p / q - 1.0);  // eq. 43
    h += f * q;                                       // eqs. 42, 44
  }
  return h;
}

MeanStd mean_std(const std::vector<double>& values) {
  MeanStd s;
  s.n = values.size();
  if (values.empty()) return s;
  double sum = 0.0;
  for (double v : values) sum += v;
  s.mean = sum / static_cast<double>(values.size());
  double sq = 0.0;
  for (double v : values) sq += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(sq / static_cast<double>(values.size()));
  return s;
}

double efficiency(double mean_match_rate, double mean_recall) { return mean_match_rate * mean_recall; }

}  // namespace firebot
