#pragma once
// The per-pair quantities of the thesis benchmark (sec. 4.4.2-4.4.4) and their
// means over a dataset. Formulas are kept here, away from the runner, so that
// tests can check each one on hand-made cases.

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

namespace firebot {

// RANSAC settings of sec. 4.4.3: fundamental matrix, 3.0 px, 0.99 confidence.
struct RansacSettings {
  double threshold_px = 3.0;
  double confidence = 0.99;
  int min_matches = 8;  // the 8-point model; fewer matches: no RANSAC, recall 0
};

// Inlier flags (one per correspondence) of RANSAC on the fundamental matrix.
// Fewer than min_matches correspondences, or a degenerate set, gives all false.
std::vector<bool> ransac_fundamental_inliers(const std::vector<cv::Point2f>& left,
                                             const std::vector<cv::Point2f>& right, const RansacSettings& settings);

// Eq. 39, one pair: N_matches / N_keypoints_left (0 when there are no keypoints).
double match_rate(std::size_t matches, std::size_t keypoints_left);
// Eq. 40, one pair: N_inliers / N_matches (0 when there are no matches).
double recall(std::size_t inliers, std::size_t matches);

// The 320 equal bins of sec. 4.4.4, laid out as a grid over the image.
struct EntropyGrid {
  int columns = 20;
  int rows = 16;  // 20 x 16 = 320 bins of 32 x 32 px on a 640 x 512 image
  int bins() const { return columns * rows; }
};

// Eqs. 42-44: H = sum over bins of Q (P/Q - 1)^2 with P the share of the
// points in the bin and Q = 1/bins. 0 for a perfectly uniform set, bins - 1 for
// all points in one bin. Undefined (nullopt) for no points. Points outside the
// image are clamped into the border bins.
std::optional<double> distribution_entropy(const std::vector<cv::Point2f>& points, cv::Size image,
                                           const EntropyGrid& grid = {});

// Mean and population standard deviation of a series.
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
  std::size_t n = 0;
};
MeanStd mean_std(const std::vector<double>& values);

// Eq. 41: efficiency = mean match rate x mean recall (a product of means, as
// in the thesis tables: e.g. table 10 SIFT 0.533 x 0.670 = 0.357).
double efficiency(double mean_match_rate, double mean_recall);

}  // namespace firebot
