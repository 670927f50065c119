// Descriptor matching for rectified stereo pairs: a right keypoint is a
// candidate for a left one only if it lies on (nearly) the same row,
// |y_left - y_right| <= maxRowDistance, with a disparity x_left - x_right in
// [minDisparity, maxDisparity]. Nearest neighbour by Hamming or L2 (from the
// descriptors' norm), optional cross-check under the same constraints. Right
// keypoints are bucketed by integer row and sorted by x, so each query reads
// only the few candidates in its band instead of all of them (brute force).
// Ties in distance go to the lower index, as cv::BFMatcher does, so on the
// same candidate sets the result equals brute force restricted by hand.
// knn() (and so match_ratio()) searches the same band, with the window's
// mask and radius on top.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core/hal/hal.hpp>
#include <string>

#include "core/error.h"
#include "core/registry.h"
#include "features/features.h"
#include "features/hamming.h"
#include "features/l2_match.h"

namespace firebot {
namespace {

// Keypoints grouped by integer row, each row sorted by x. Keypoints with a
// non-finite position are left out: they lie in no band.
class RowIndex {
 public:
  explicit RowIndex(const std::vector<cv::KeyPoint>& keypoints) : keypoints_(keypoints) {
    const auto finite = [](const cv::KeyPoint& k) { return std::isfinite(k.pt.x) && std::isfinite(k.pt.y); };
    bool any = false;
    float lo = 0.f, hi = 0.f;
    for (const auto& k : keypoints) {
      if (!finite(k)) continue;
      lo = any ? std::min(lo, k.pt.y) : k.pt.y;
      hi = any ? std::max(hi, k.pt.y) : k.pt.y;
      any = true;
    }
    if (!any) return;
    first_row_ = static_cast<int>(std::floor(lo));
    rows_.resize(static_cast<std::size_t>(static_cast<int>(std::floor(hi)) - first_row_ + 1));
    for (std::size_t i = 0; i < keypoints.size(); ++i)
      if (finite(keypoints[i]))
        rows_[static_cast<std::size_t>(row_of(keypoints[i].pt.y) - first_row_)].push_back(
            {keypoints[i].pt.x, static_cast<int>(i)});
    for (auto& row : rows_) std::sort(row.begin(), row.end());
  }

  // Calls visit(index) for every keypoint with |y - ky| <= max_dy and x_lo <= kx <= x_hi.
  template <class Visit>
  void for_each_in_band(float y, float max_dy, float x_lo, float x_hi, Visit&& visit) const {
    for_each_in_rows(y - max_dy, y + max_dy, x_lo, x_hi, [&](int i) {
      if (std::abs(keypoints_[static_cast<std::size_t>(i)].pt.y - y) <= max_dy) visit(i);
    });
  }

  // Calls visit(index) for every keypoint with x_lo <= kx <= x_hi on the
  // integer rows floor(y_lo) .. floor(y_hi): a superset of y_lo <= ky <= y_hi
  // that the caller narrows.
  template <class Visit>
  void for_each_in_rows(float y_lo, float y_hi, float x_lo, float x_hi, Visit&& visit) const {
    if (rows_.empty() || !(y_lo <= y_hi) || !(x_lo <= x_hi)) return;  // also NaN bounds
    const float last_row = static_cast<float>(first_row_ + static_cast<int>(rows_.size()) - 1);
    if (y_hi < static_cast<float>(first_row_) || y_lo >= last_row + 1.0f) return;
    // Clamped in float first: bounds far outside the keypoints must not overflow int.
    const int r0 = row_of(std::max(y_lo, static_cast<float>(first_row_)));
    const int r1 = row_of(std::min(y_hi, last_row));
    for (int r = r0; r <= r1; ++r) {
      const auto& row = rows_[static_cast<std::size_t>(r - first_row_)];
      auto it = std::lower_bound(row.begin(), row.end(), std::make_pair(x_lo, std::numeric_limits<int>::min()));
      for (; it != row.end() && it->first <= x_hi; ++it) visit(it->second);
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

  // The default's k-nearest search over the band only: query = left, train =
  // right, a train keypoint is a candidate when match() would consider it
  // (the same row band and disparity range, tested the same way), and the
  // window's mask and radius restrict further. Distances come from the same
  // kernels as the default's, so the band is the only difference.
  std::vector<std::vector<cv::DMatch>> knn(const FeatureSet& query, const FeatureSet& train, int k,
                                           const MatchWindow& window) const override {
    if (k < 1) throw ConfigError("matcher 'epipolar': knn needs k >= 1, got " + std::to_string(k));
    check(query, "query");
    check(train, "train");
    check_window(query, train, window);
    std::vector<std::vector<cv::DMatch>> result(query.keypoints.size());
    if (query.descriptors.empty() || train.descriptors.empty()) return result;
    if (query.norm != train.norm || query.descriptors.type() != train.descriptors.type() ||
        query.descriptors.cols != train.descriptors.cols)
      throw ConfigError("matcher 'epipolar': query and train descriptors differ in type, size or norm");

    const RowIndex train_rows(train.keypoints);
    const float max_dy = static_cast<float>(max_row_distance_);
    const bool windowed = !window.predicted.empty();
    const float radius = window.radius_px;
    const cv::Mat& mask = window.candidates;
    const auto candidates = [&](int q, std::vector<int>& rows) {
      const cv::Point2f& p = query.keypoints[static_cast<std::size_t>(q)].pt;
      // The band of match()'s forward search (best_partners, direction -1).
      float x_lo = static_cast<float>(p.x - max_disparity_), x_hi = static_cast<float>(p.x - min_disparity_);
      float y_lo = p.y - max_dy, y_hi = p.y + max_dy;
      cv::Point2f predicted;
      if (windowed) {
        predicted = window.predicted[static_cast<std::size_t>(q)];
        if (!std::isfinite(predicted.x) || !std::isfinite(predicted.y)) return;  // no window, no candidates
        // The window's bounding box, with a margin far above float rounding so
        // that it never cuts off a keypoint the exact test accepts.
        const float half = radius + 1e-4f * (radius + std::abs(predicted.x) + std::abs(predicted.y)) + 1e-3f;
        x_lo = std::max(x_lo, predicted.x - half);
        x_hi = std::min(x_hi, predicted.x + half);
        y_lo = std::max(y_lo, predicted.y - half);
        y_hi = std::min(y_hi, predicted.y + half);
      }
      const std::uint8_t* allowed = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(q);
      train_rows.for_each_in_rows(y_lo, y_hi, x_lo, x_hi, [&](int t) {
        const cv::Point2f& r = train.keypoints[static_cast<std::size_t>(t)].pt;
        if (!(std::abs(r.y - p.y) <= max_dy)) return;
        if (allowed != nullptr && allowed[t] == 0) return;
        if (windowed) {
          const cv::Point2f d = r - predicted;
          if (!(d.x * d.x + d.y * d.y <= radius * radius)) return;
        }
        rows.push_back(t);
      });
    };
    if (query.norm == DescriptorNorm::Hamming)
      return binary::knn_hamming(query.descriptors, train.descriptors, k, candidates);
    return l2::knn_l2(query.descriptors, train.descriptors, k, candidates);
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

  static void check_window(const FeatureSet& query, const FeatureSet& train, const MatchWindow& window) {
    const std::size_t query_rows = query.keypoints.size(), train_rows = train.keypoints.size();
    if (!window.candidates.empty() &&
        (window.candidates.type() != CV_8UC1 || static_cast<std::size_t>(window.candidates.rows) != query_rows ||
         static_cast<std::size_t>(window.candidates.cols) != train_rows))
      throw ConfigError(
          "matcher 'epipolar': the candidate mask must be CV_8UC1 of query keypoints x train keypoints (" +
          std::to_string(query_rows) + " x " + std::to_string(train_rows) + "), got " +
          std::to_string(window.candidates.rows) + " x " + std::to_string(window.candidates.cols) +
          (window.candidates.type() == CV_8UC1 ? "" : " of another type"));
    if (!window.predicted.empty() && window.predicted.size() != query_rows)
      throw ConfigError("matcher 'epipolar': one predicted position per query keypoint is needed (" +
                        std::to_string(query_rows) + "), got " + std::to_string(window.predicted.size()));
    if (!window.predicted.empty() && !(window.radius_px > 0.f && std::isfinite(window.radius_px)))
      throw ConfigError("matcher 'epipolar': a search window needs a positive, finite radius");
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
