#include "places/loop_verification.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "core/error.h"
#include "features/hamming.h"

namespace firebot::places {
namespace {

double l2_distance(const float* a, const float* b, int cols) {
  double sum = 0;
  for (int i = 0; i < cols; ++i) {
    const double d = static_cast<double>(a[i]) - b[i];
    sum += d * d;
  }
  return std::sqrt(sum);
}

double row_distance(const cv::Mat& query, int q, const cv::Mat& train, int t, DescriptorNorm norm) {
  if (norm == DescriptorNorm::Hamming) return binary::hamming_distance(query.ptr(q), train.ptr(t), query.cols);
  return l2_distance(query.ptr<float>(q), train.ptr<float>(t), query.cols);
}

void check_inputs(const cv::Mat& query, const cv::Mat& train, DescriptorNorm norm) {
  const int depth = norm == DescriptorNorm::Hamming ? CV_8U : CV_32F;
  for (const cv::Mat* m : {&query, &train})
    if (!m->empty() && (m->depth() != depth || m->channels() != 1))
      throw ConfigError(std::string("loop verification: ") + to_string(norm) + " descriptors must be " +
                        (depth == CV_8U ? "CV_8U" : "CV_32F") + " rows");
  if (!query.empty() && !train.empty() && query.cols != train.cols)
    throw ConfigError("loop verification: descriptors of " + std::to_string(query.cols) + " and " +
                      std::to_string(train.cols) + " columns cannot be compared");
}

// The nearest train row of one query row among `rows` and the distance of
// the second nearest (infinite when there is none).
struct Nearest {
  int row = -1;
  double best = std::numeric_limits<double>::infinity();
  double second = std::numeric_limits<double>::infinity();
};

Nearest nearest_in_node(const cv::Mat& query, int q, const cv::Mat& train, const std::vector<int>& rows,
                        DescriptorNorm norm) {
  Nearest n;
  for (const int t : rows) {
    const double d = row_distance(query, q, train, t, norm);
    if (!std::isfinite(d)) continue;  // NaN rows never match
    if (d < n.best) {
      n.second = n.best;
      n.best = d;
      n.row = t;
    } else if (d < n.second) {
      n.second = d;
    }
  }
  return n;
}

}  // namespace

std::vector<cv::DMatch> match_within_nodes(const cv::Mat& query, const FeatureVector& query_nodes, const cv::Mat& train,
                                           const FeatureVector& train_nodes, DescriptorNorm norm,
                                           const NodeMatchLimits& limits) {
  check_inputs(query, train, norm);
  const double max_distance =
      norm == DescriptorNorm::Hamming ? limits.hamming_fraction * 8.0 * query.cols : limits.l2_max;
  std::vector<cv::DMatch> matches;
  for (const auto& [node, query_rows] : query_nodes) {
    const auto other = train_nodes.find(node);
    if (other == train_nodes.end()) continue;
    for (const int q : query_rows) {
      const Nearest n = nearest_in_node(query, q, train, other->second, norm);
      if (n.row < 0 || n.best > max_distance) continue;
      if (std::isfinite(n.second) && n.best >= limits.ratio * n.second) continue;
      if (limits.cross_check && nearest_in_node(train, n.row, query, query_rows, norm).row != q) continue;
      matches.emplace_back(q, n.row, static_cast<float>(n.best));
    }
  }
  std::sort(matches.begin(), matches.end(),
            [](const cv::DMatch& a, const cv::DMatch& b) { return a.queryIdx < b.queryIdx; });
  return matches;
}

double rms_error(const std::vector<cv::Point2f>& first, const std::vector<cv::Point2f>& second) {
  if (first.size() != second.size())
    throw Error("rms_error: " + std::to_string(first.size()) + " and " + std::to_string(second.size()) + " points");
  if (first.empty()) return 0;
  double sum = 0;
  for (std::size_t i = 0; i < first.size(); ++i) {
    const double du = static_cast<double>(first[i].x) - second[i].x;
    const double dv = static_cast<double>(first[i].y) - second[i].y;
    sum += du * du + dv * dv;
  }
  return std::sqrt(sum / static_cast<double>(first.size()));
}

double rms_error(const std::vector<cv::KeyPoint>& query, const std::vector<cv::KeyPoint>& train,
                 const std::vector<cv::DMatch>& matches) {
  std::vector<cv::Point2f> a, b;
  for (const cv::DMatch& m : matches) {
    a.push_back(query.at(static_cast<std::size_t>(m.queryIdx)).pt);
    b.push_back(train.at(static_cast<std::size_t>(m.trainIdx)).pt);
  }
  return rms_error(a, b);
}

std::vector<cv::DMatch> epipolar_inliers(const std::vector<cv::KeyPoint>& query, const std::vector<cv::KeyPoint>& train,
                                         const std::vector<cv::DMatch>& matches, const EpipolarCheck& check) {
  if (!check.enabled) return matches;
  if (matches.size() < 8) return {};
  std::vector<cv::Point2f> a, b;
  for (const cv::DMatch& m : matches) {
    a.push_back(query.at(static_cast<std::size_t>(m.queryIdx)).pt);
    b.push_back(train.at(static_cast<std::size_t>(m.trainIdx)).pt);
  }
  cv::Mat mask, F;
  try {
    F = cv::findFundamentalMat(a, b, cv::FM_RANSAC, check.threshold_px, check.confidence, mask);
  } catch (const cv::Exception&) {
    return {};  // degenerate (e.g. all points on a line): no model, no inliers
  }
  if (F.empty() || mask.empty()) return {};
  std::vector<cv::DMatch> inliers;
  for (std::size_t i = 0; i < matches.size(); ++i)
    if (mask.at<std::uint8_t>(static_cast<int>(i))) inliers.push_back(matches[i]);
  return inliers;
}

Verification verify(int matches, double rms_px, const VerificationLimits& limits) {
  Verification v;
  v.matches = matches;
  v.rms_px = rms_px;
  if (matches < limits.min_matches)
    v.rejected_by = "matches";
  else if (!(rms_px <= limits.max_rms_px))
    v.rejected_by = "rms";
  v.accepted = v.rejected_by.empty();
  return v;
}

}  // namespace firebot::places
