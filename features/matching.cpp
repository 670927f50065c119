// The matcher interface's default searches (features/features.h): k-nearest
// neighbours over the allowed train rows, and Lowe's ratio test.
//
// Only allowed pairs are compared. Without restrictions every query row goes
// through the kernels' all-rows paths (features/hamming.h, l2_match.h); with a
// candidate mask the allowed rows are read off the mask; with predicted
// positions the train keypoints are bucketed in a grid of cells about the
// search radius wide, so a query visits the few cells its window overlaps
// instead of every train keypoint (SLAM's projection search asks for a
// radius of a few pixels in a whole image of keypoints).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "core/error.h"
#include "features/features.h"
#include "features/hamming.h"
#include "features/l2_match.h"

namespace firebot {
namespace {

void check_window(const FeatureSet& query, const FeatureSet& train, const MatchWindow& window) {
  const std::size_t query_rows = query.keypoints.size(), train_rows = train.keypoints.size();
  if (!window.candidates.empty() &&
      (window.candidates.type() != CV_8UC1 || static_cast<std::size_t>(window.candidates.rows) != query_rows ||
       static_cast<std::size_t>(window.candidates.cols) != train_rows))
    throw ConfigError("matcher: the candidate mask must be CV_8UC1 of query keypoints x train keypoints (" +
                      std::to_string(query_rows) + " x " + std::to_string(train_rows) + "), got " +
                      std::to_string(window.candidates.rows) + " x " + std::to_string(window.candidates.cols) +
                      (window.candidates.type() == CV_8UC1 ? "" : " of another type"));
  if (!window.predicted.empty() && window.predicted.size() != query_rows)
    throw ConfigError("matcher: one predicted position per query keypoint is needed (" + std::to_string(query_rows) +
                      "), got " + std::to_string(window.predicted.size()));
  if (!window.predicted.empty() && !(window.radius_px > 0.f && std::isfinite(window.radius_px)))
    throw ConfigError("matcher: a search window needs a positive, finite radius");
}

void check_comparable(const FeatureSet& query, const FeatureSet& train) {
  if (query.norm != train.norm || query.descriptors.type() != train.descriptors.type() ||
      query.descriptors.cols != train.descriptors.cols)
    throw ConfigError(std::string("matcher: query and train descriptors differ in type, size or norm (") +
                      to_string(query.norm) + " " + std::to_string(query.descriptors.cols) + " columns vs " +
                      to_string(train.norm) + " " + std::to_string(train.descriptors.cols) + " columns)");
  if (query.norm == DescriptorNorm::Hamming && query.descriptors.type() != CV_8UC1)
    throw ConfigError("matcher: Hamming descriptors must be CV_8UC1");
  if (query.norm == DescriptorNorm::L2 && query.descriptors.type() != CV_32FC1)
    throw ConfigError("matcher: L2 descriptors must be CV_32FC1");
  if (static_cast<std::size_t>(query.descriptors.rows) != query.keypoints.size() ||
      static_cast<std::size_t>(train.descriptors.rows) != train.keypoints.size())
    throw ConfigError("matcher: descriptor rows and keypoints differ in number");
}

// Keypoint indices bucketed by square cells (counting sort: each cell's
// indices contiguous and increasing). Keypoints with a non-finite position
// are left out: they lie within no radius of anything.
class KeypointGrid {
 public:
  KeypointGrid(const std::vector<cv::KeyPoint>& keypoints, double cell_hint) {
    bool any = false;
    double x_lo = 0, x_hi = 0, y_lo = 0, y_hi = 0;
    for (const cv::KeyPoint& k : keypoints) {
      if (!finite(k.pt)) continue;
      x_lo = any ? std::min(x_lo, static_cast<double>(k.pt.x)) : k.pt.x;
      x_hi = any ? std::max(x_hi, static_cast<double>(k.pt.x)) : k.pt.x;
      y_lo = any ? std::min(y_lo, static_cast<double>(k.pt.y)) : k.pt.y;
      y_hi = any ? std::max(y_hi, static_cast<double>(k.pt.y)) : k.pt.y;
      any = true;
    }
    if (!any) return;
    // Cells about the radius wide, but never many more cells than keypoints
    // (a tiny radius over a wide spread would otherwise allocate millions).
    const double width = x_hi - x_lo, height = y_hi - y_lo;
    const double cap = 4.0 * static_cast<double>(keypoints.size()) + 16.0;
    cell_ = std::max({cell_hint, std::sqrt(width * height / cap), width / cap, height / cap, 1e-6});
    x0_ = x_lo;
    y0_ = y_lo;
    cols_ = static_cast<int>(width / cell_) + 1;
    rows_ = static_cast<int>(height / cell_) + 1;
    start_.assign(static_cast<std::size_t>(cols_) * rows_ + 1, 0);
    std::vector<int> cell_of(keypoints.size(), -1);
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      if (!finite(keypoints[i].pt)) continue;
      cell_of[i] = column(keypoints[i].pt.x) + cols_ * row(keypoints[i].pt.y);
      ++start_[static_cast<std::size_t>(cell_of[i]) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    indices_.resize(static_cast<std::size_t>(start_.back()));
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < keypoints.size(); ++i)
      if (cell_of[i] >= 0)
        indices_[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[i])]++)] = static_cast<int>(i);
  }

  // Calls visit(index) for every keypoint in the cells that overlap the
  // square of half side `half` around `centre` (a superset of the disc).
  template <class Visit>
  void for_each_near(const cv::Point2f& centre, double half, Visit&& visit) const {
    if (cols_ == 0) return;
    const double x_lo = centre.x - half, x_hi = centre.x + half, y_lo = centre.y - half, y_hi = centre.y + half;
    if (x_hi < x0_ || y_hi < y0_ || x_lo > x0_ + cell_ * cols_ || y_lo > y0_ + cell_ * rows_) return;
    const int c0 = clamp_cell(x_lo, x0_, cols_), c1 = clamp_cell(x_hi, x0_, cols_);
    const int r0 = clamp_cell(y_lo, y0_, rows_), r1 = clamp_cell(y_hi, y0_, rows_);
    for (int r = r0; r <= r1; ++r) {
      const std::size_t first = static_cast<std::size_t>(r) * cols_;
      for (int i = start_[first + c0]; i < start_[first + c1 + 1]; ++i) visit(indices_[static_cast<std::size_t>(i)]);
    }
  }

 private:
  static bool finite(const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); }
  int clamp_cell(double v, double origin, int count) const {
    return static_cast<int>(std::clamp(std::floor((v - origin) / cell_), 0.0, static_cast<double>(count - 1)));
  }
  int column(float x) const { return clamp_cell(x, x0_, cols_); }
  int row(float y) const { return clamp_cell(y, y0_, rows_); }

  double cell_ = 1.0, x0_ = 0.0, y0_ = 0.0;
  int cols_ = 0, rows_ = 0;
  std::vector<int> start_;  // cell c holds indices_[start_[c], start_[c + 1])
  std::vector<int> indices_;
};

// MatchWindow's radius test, in float: |train - predicted|^2 <= radius^2 (the
// epipolar matcher's knn tests it the same way).
bool within(const cv::Point2f& train, const cv::Point2f& predicted, float radius) {
  const cv::Point2f d = train - predicted;
  return d.x * d.x + d.y * d.y <= radius * radius;
}

}  // namespace

std::vector<std::vector<cv::DMatch>> Matcher::knn(const FeatureSet& query, const FeatureSet& train, int k,
                                                  const MatchWindow& window) const {
  if (k < 1) throw ConfigError("matcher: knn needs k >= 1, got " + std::to_string(k));
  check_window(query, train, window);
  std::vector<std::vector<cv::DMatch>> result(query.keypoints.size());
  if (query.descriptors.empty() || train.descriptors.empty()) return result;
  check_comparable(query, train);

  const cv::Mat& mask = window.candidates;
  std::function<void(int, std::vector<int>&)> candidates;  // empty: every train row
  std::unique_ptr<KeypointGrid> grid;
  if (!window.predicted.empty()) {
    const float radius = window.radius_px;
    grid = std::make_unique<KeypointGrid>(train.keypoints, radius);
    candidates = [&, radius](int q, std::vector<int>& rows) {
      const cv::Point2f& p = window.predicted[static_cast<std::size_t>(q)];
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) return;  // no window, no candidates
      // A margin far above float rounding keeps every keypoint that the exact
      // test below may accept inside the visited cells.
      const double half = radius + 1e-4 * (radius + std::abs(p.x) + std::abs(p.y)) + 1e-3;
      const std::uint8_t* allowed = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(q);
      grid->for_each_near(p, half, [&](int t) {
        if ((allowed == nullptr || allowed[t] != 0) &&
            within(train.keypoints[static_cast<std::size_t>(t)].pt, p, radius))
          rows.push_back(t);
      });
    };
  } else if (!mask.empty()) {
    candidates = [&mask](int q, std::vector<int>& rows) {
      // Branch-free: a mask of mixed zeros and ones defeats branch prediction.
      const std::uint8_t* allowed = mask.ptr<std::uint8_t>(q);
      rows.resize(static_cast<std::size_t>(mask.cols));
      std::size_t count = 0;
      for (int t = 0; t < mask.cols; ++t) {
        rows[count] = t;
        count += allowed[t] != 0 ? 1 : 0;
      }
      rows.resize(count);
    };
  }
  if (query.norm == DescriptorNorm::Hamming)
    return binary::knn_hamming(query.descriptors, train.descriptors, k, candidates);
  return l2::knn_l2(query.descriptors, train.descriptors, k, candidates);
}

std::vector<cv::DMatch> Matcher::match_ratio(const FeatureSet& query, const FeatureSet& train, double ratio,
                                             const MatchWindow& window) const {
  if (!(ratio > 0.0 && ratio <= 1.0)) throw ConfigError("matcher: the ratio of the ratio test must be in (0, 1]");
  std::vector<cv::DMatch> matches;
  for (const std::vector<cv::DMatch>& nearest : knn(query, train, 2, window)) {
    if (nearest.empty()) continue;
    if (nearest.size() == 1 || nearest[0].distance < ratio * nearest[1].distance) matches.push_back(nearest[0]);
  }
  return matches;
}

std::vector<cv::DMatch> Matcher::track(const FeatureSet&, const Frame&, std::vector<cv::KeyPoint>&,
                                       const std::vector<cv::Point2f>&) const {
  throw ConfigError("this matcher does not track: give it right keypoints and call match()");
}

}  // namespace firebot
