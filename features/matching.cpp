// The matcher interface's default searches (features/features.h): exhaustive
// k-nearest neighbours over the allowed train rows, and Lowe's ratio test.

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "features/features.h"
#include "features/hamming.h"
#include "features/l2_match.h"

namespace firebot {
namespace {

void check_comparable(const FeatureSet& query, const FeatureSet& train, const MatchWindow& window) {
  if (query.norm != train.norm || query.descriptors.type() != train.descriptors.type() ||
      query.descriptors.cols != train.descriptors.cols)
    throw ConfigError("matcher: query and train descriptors differ in type, size or norm");
  if (query.norm == DescriptorNorm::Hamming && query.descriptors.type() != CV_8UC1)
    throw ConfigError("matcher: Hamming descriptors must be CV_8UC1");
  if (query.norm == DescriptorNorm::L2 && query.descriptors.type() != CV_32FC1)
    throw ConfigError("matcher: L2 descriptors must be CV_32FC1");
  if (static_cast<std::size_t>(query.descriptors.rows) != query.keypoints.size() ||
      static_cast<std::size_t>(train.descriptors.rows) != train.keypoints.size())
    throw ConfigError("matcher: descriptor rows and keypoints differ in number");
  if (!window.candidates.empty() &&
      (window.candidates.type() != CV_8UC1 || window.candidates.rows != query.descriptors.rows ||
       window.candidates.cols != train.descriptors.rows))
    throw ConfigError("matcher: the candidate mask must be CV_8UC1, query rows x train rows");
  if (!window.predicted.empty() && window.predicted.size() != query.keypoints.size())
    throw ConfigError("matcher: one predicted position per query keypoint is needed");
  if (!window.predicted.empty() && !(window.radius_px > 0.f))
    throw ConfigError("matcher: a search window needs a positive radius");
}

bool allowed(const MatchWindow& window, const FeatureSet& train, int q, int t) {
  if (!window.candidates.empty() && window.candidates.at<std::uint8_t>(q, t) == 0) return false;
  if (!window.predicted.empty()) {
    const cv::Point2f d = train.keypoints[static_cast<std::size_t>(t)].pt - window.predicted[static_cast<std::size_t>(q)];
    if (d.x * d.x + d.y * d.y > window.radius_px * window.radius_px) return false;
  }
  return true;
}

float distance(const FeatureSet& query, const FeatureSet& train, int q, int t) {
  if (query.norm == DescriptorNorm::Hamming)
    return static_cast<float>(binary::hamming_distance(query.descriptors.ptr<std::uint8_t>(q),
                                                       train.descriptors.ptr<std::uint8_t>(t), query.descriptors.cols));
  return std::sqrt(l2::squared_distance(query.descriptors.ptr<float>(q), train.descriptors.ptr<float>(t),
                                        query.descriptors.cols));
}

}  // namespace

std::vector<std::vector<cv::DMatch>> Matcher::knn(const FeatureSet& query, const FeatureSet& train, int k,
                                                  const MatchWindow& window) const {
  if (k < 1) throw ConfigError("matcher: knn needs k >= 1");
  std::vector<std::vector<cv::DMatch>> result(query.keypoints.size());
  if (query.descriptors.empty() || train.descriptors.empty()) return result;
  check_comparable(query, train, window);
  std::vector<cv::DMatch> row;
  for (int q = 0; q < query.descriptors.rows; ++q) {
    row.clear();
    for (int t = 0; t < train.descriptors.rows; ++t)
      if (allowed(window, train, q, t)) row.emplace_back(q, t, distance(query, train, q, t));
    const auto nearer = [](const cv::DMatch& a, const cv::DMatch& b) {
      return a.distance != b.distance ? a.distance < b.distance : a.trainIdx < b.trainIdx;
    };
    const std::size_t keep = std::min(row.size(), static_cast<std::size_t>(k));
    std::partial_sort(row.begin(), row.begin() + static_cast<std::ptrdiff_t>(keep), row.end(), nearer);
    result[static_cast<std::size_t>(q)].assign(row.begin(), row.begin() + static_cast<std::ptrdiff_t>(keep));
  }
  return result;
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
