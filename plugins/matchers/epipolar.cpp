// Descriptor matching for rectified stereo pairs: a right keypoint is a
// candidate for a left one only if it lies on (nearly) the same row,
// |y_left - y_right| <= maxRowDistance, with a disparity x_left - x_right in
// [minDisparity, maxDisparity]. Nearest neighbour by Hamming or L2 (from the
// descriptors' norm), optional cross-check under the same constraints. Right
// keypoints are bucketed by integer row and sorted by x, so each query reads
// only the few candidates in its band instead of all of them (brute force).
// Ties in distance go to the lower index, as cv::BFMatcher does, so on the
// same candidate sets the result equals brute force restricted by hand.

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core/hal/hal.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"

namespace firebot {
namespace {

// Keypoints grouped by integer row, each row sorted by x.
class RowIndex {
 public:
  explicit RowIndex(const std::vector<cv::KeyPoint>& keypoints) : keypoints_(keypoints) {
    if (keypoints.empty()) return;
    float lo = keypoints[0].pt.y, hi = keypoints[0].pt.y;
    for (const auto& k : keypoints) {
      lo = std::min(lo, k.pt.y);
      hi = std::max(hi, k.pt.y);
    }
    first_row_ = static_cast<int>(std::floor(lo));
    rows_.resize(static_cast<std::size_t>(static_cast<int>(std::floor(hi)) - first_row_ + 1));
    for (std::size_t i = 0; i < keypoints.size(); ++i)
      rows_[static_cast<std::size_t>(row_of(keypoints[i].pt.y) - first_row_)].push_back(
          {keypoints[i].pt.x, static_cast<int>(i)});
    for (auto& row : rows_) std::sort(row.begin(), row.end());
  }

  // Calls visit(index) for every keypoint with |y - ky| <= max_dy and x_lo <= kx <= x_hi.
  template <class Visit>
  void for_each_in_band(float y, float max_dy, float x_lo, float x_hi, Visit&& visit) const {
    if (rows_.empty()) return;
    const int r0 = std::max(row_of(y - max_dy), first_row_);
    const int r1 = std::min(row_of(y + max_dy), first_row_ + static_cast<int>(rows_.size()) - 1);
    for (int r = r0; r <= r1; ++r) {
      const auto& row = rows_[static_cast<std::size_t>(r - first_row_)];
      auto it = std::lower_bound(row.begin(), row.end(), std::make_pair(x_lo, std::numeric_limits<int>::min()));
      for (; it != row.end() && it->first <= x_hi; ++it)
        if (std::abs(keypoints_[static_cast<std::size_t>(it->second)].pt.y - y) <= max_dy) visit(it->second);
    }
  }

 private:
  static int row_of(float y) { return static_cast<int>(std::floor(y)); }
  const std::vector<cv::KeyPoint>& keypoints_;
  int first_row_ = 0;
  std::vector<std::vector<std::pair<float, int>>> rows_;
};

class EpipolarMatcher final : public Matcher {
 public:
  explicit EpipolarMatcher(const Json& p)
      : max_row_distance_(p["maxRowDistance"].get<double>()),
        min_disparity_(p["minDisparity"].get<double>()),
        max_disparity_(p["maxDisparity"].get<double>()),
        cross_check_(p["crossCheck"].get<bool>()) {
    if (min_disparity_ > max_disparity_)
      throw ConfigError("matcher 'epipolar': minDisparity must not exceed maxDisparity");
  }

  std::vector<cv::DMatch> match(const FeatureSet& left, const FeatureSet& right) const override {
    check(left, "left");
    check(right, "right");
    if (left.descriptors.empty() || right.descriptors.empty()) return {};
    if (left.norm != right.norm || left.descriptors.type() != right.descriptors.type() ||
        left.descriptors.cols != right.descriptors.cols)
      throw ConfigError("matcher 'epipolar': left and right descriptors differ in type, size or norm");
    const bool hamming = left.norm == DescriptorNorm::Hamming;

    // Best right for each left (disparity d = xl - xr: xr in [xl - dmax, xl - dmin]).
    const RowIndex right_rows(right.keypoints);
    const auto forward = best_partners(left, right, right_rows, hamming, -1.0);
    if (!cross_check_) return to_matches(forward);
    // Best left for each right (xl in [xr + dmin, xr + dmax]), kept only when mutual.
    const RowIndex left_rows(left.keypoints);
    const auto backward = best_partners(right, left, left_rows, hamming, +1.0);
    std::vector<Partner> mutual(forward.size());
    for (std::size_t i = 0; i < forward.size(); ++i)
      if (forward[i].index >= 0 && backward[static_cast<std::size_t>(forward[i].index)].index == static_cast<int>(i))
        mutual[i] = forward[i];
    return to_matches(mutual);
  }

 private:
  struct Partner {
    int index = -1;
    double distance = std::numeric_limits<double>::infinity();
  };

  static void check(const FeatureSet& set, const char* side) {
    if (set.descriptors.empty()) return;
    if (set.descriptors.rows != static_cast<int>(set.keypoints.size()))
      throw ConfigError(std::string("matcher 'epipolar': ") + side + " has " + std::to_string(set.keypoints.size()) +
                        " keypoints but " + std::to_string(set.descriptors.rows) + " descriptor rows");
    const int expected = set.norm == DescriptorNorm::Hamming ? CV_8UC1 : CV_32FC1;
    if (set.descriptors.type() != expected)
      throw ConfigError(std::string("matcher 'epipolar': ") + side + " descriptors must be " +
                        (expected == CV_8UC1 ? "CV_8U for Hamming" : "CV_32F for L2"));
  }

  static double distance(const cv::Mat& a, int i, const cv::Mat& b, int j, bool hamming) {
    if (hamming) return cv::hal::normHamming(a.ptr<std::uint8_t>(i), b.ptr<std::uint8_t>(j), a.cols);
    const float* pa = a.ptr<float>(i);
    const float* pb = b.ptr<float>(j);
    float sum = 0.0f;
    for (int k = 0; k < a.cols; ++k) sum += (pa[k] - pb[k]) * (pa[k] - pb[k]);
    return std::sqrt(static_cast<double>(sum));
  }

  // For each keypoint of `from`, its nearest neighbour in `to` within the band.
  // direction -1: `from` is left (partner x = x - d); +1: `from` is right.
  std::vector<Partner> best_partners(const FeatureSet& from, const FeatureSet& to, const RowIndex& to_rows,
                                     bool hamming, double direction) const {
    std::vector<Partner> best(from.keypoints.size());
    const double near = direction * min_disparity_, far = direction * max_disparity_;
    for (std::size_t i = 0; i < from.keypoints.size(); ++i) {
      const cv::Point2f& p = from.keypoints[i].pt;
      const float x_lo = static_cast<float>(p.x + std::min(near, far));
      const float x_hi = static_cast<float>(p.x + std::max(near, far));
      Partner& b = best[i];
      to_rows.for_each_in_band(p.y, static_cast<float>(max_row_distance_), x_lo, x_hi, [&](int j) {
        const double d = distance(from.descriptors, static_cast<int>(i), to.descriptors, j, hamming);
        if (d < b.distance || (d == b.distance && j < b.index)) b = {j, d};
      });
    }
    return best;
  }

  static std::vector<cv::DMatch> to_matches(const std::vector<Partner>& partners) {
    std::vector<cv::DMatch> matches;
    for (std::size_t i = 0; i < partners.size(); ++i)
      if (partners[i].index >= 0)
        matches.emplace_back(static_cast<int>(i), partners[i].index, static_cast<float>(partners[i].distance));
    return matches;
  }

  double max_row_distance_;
  double min_disparity_;
  double max_disparity_;
  bool cross_check_;
};

const Registrar<Matcher> kRegisterEpipolar({
    "epipolar",
    "nearest neighbour within the epipolar band of a rectified pair, Hamming or L2 from the descriptor",
    {
        {"maxRowDistance", 2.0, "largest |y_left - y_right| of a candidate [px]", 0.0, 1000.0},
        {"minDisparity", 0.0, "smallest x_left - x_right of a candidate [px]", -10000.0, 10000.0},
        {"maxDisparity", 128.0, "largest x_left - x_right of a candidate [px]", -10000.0, 10000.0},
        {"crossCheck", true, "keep a match only if it is the best in both directions"},
    },
    [](const Json& p) { return std::make_unique<EpipolarMatcher>(p); },
});

}  // namespace
}  // namespace firebot
