#include "slam/frontend.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "features/hamming.h"

namespace firebot::slam {

int FrameFeatures::stereo_count() const {
  return static_cast<int>(std::count_if(depth.begin(), depth.end(), [](float d) { return d > 0; }));
}

double descriptor_distance(const cv::Mat& a, const cv::Mat& b, DescriptorNorm norm) {
  if (norm == DescriptorNorm::Hamming) return binary::hamming_distance(a.ptr<std::uint8_t>(), b.ptr<std::uint8_t>(), a.cols);
  const float* x = a.ptr<float>();
  const float* y = b.ptr<float>();
  double sum = 0;
  for (int i = 0; i < a.cols; ++i) {
    const double d = static_cast<double>(x[i]) - y[i];
    sum += d * d;
  }
  return std::sqrt(sum);  // NaN stays NaN and fails every "<=" test
}

double max_match_distance(const FrontendParams& params, const cv::Mat& descriptors, DescriptorNorm norm) {
  if (norm == DescriptorNorm::Hamming) return params.hamming_max_fraction * 8.0 * descriptors.cols;
  return params.l2_max_distance;
}

// ---- keypoint grid -----------------------------------------------------------------

KeypointGrid::KeypointGrid(const std::vector<cv::KeyPoint>& keypoints, cv::Size image_size, int cell_px)
    : keypoints_(&keypoints), cell_(cell_px) {
  cols_ = std::max(1, (image_size.width + cell_ - 1) / cell_);
  rows_ = std::max(1, (image_size.height + cell_ - 1) / cell_);
  cells_.assign(static_cast<std::size_t>(cols_ * rows_), {});
  for (int i = 0; i < static_cast<int>(keypoints.size()); ++i) {
    const int cx = std::clamp(static_cast<int>(keypoints[i].pt.x) / cell_, 0, cols_ - 1);
    const int cy = std::clamp(static_cast<int>(keypoints[i].pt.y) / cell_, 0, rows_ - 1);
    cells_[static_cast<std::size_t>(cy * cols_ + cx)].push_back(i);
  }
}

void KeypointGrid::within(double u, double v, double radius, std::vector<int>& out) const {
  out.clear();
  if (!keypoints_ || !std::isfinite(u) || !std::isfinite(v)) return;
  const int x0 = std::max(0, static_cast<int>(std::floor((u - radius) / cell_)));
  const int x1 = std::min(cols_ - 1, static_cast<int>(std::floor((u + radius) / cell_)));
  const int y0 = std::max(0, static_cast<int>(std::floor((v - radius) / cell_)));
  const int y1 = std::min(rows_ - 1, static_cast<int>(std::floor((v + radius) / cell_)));
  const double r2 = radius * radius;
  for (int cy = y0; cy <= y1; ++cy)
    for (int cx = x0; cx <= x1; ++cx)
      for (int i : cells_[static_cast<std::size_t>(cy * cols_ + cx)]) {
        const cv::Point2f& p = (*keypoints_)[static_cast<std::size_t>(i)].pt;
        const double du = p.x - u, dv = p.y - v;
        if (du * du + dv * dv <= r2) out.push_back(i);
      }
  std::sort(out.begin(), out.end());
}

// ---- frontend ----------------------------------------------------------------------

StereoFrontend::StereoFrontend(const Pipeline& pipeline, const StereoCamera& camera, const FrontendParams& params)
    : pipeline_(pipeline),
      camera_(camera),
      params_(params),
      levels_(1.0, std::max(1.2, pipeline.extractor().scale_factor())),
      row_stats_(camera.size.height) {
  if (!pipeline.descriptor()) throw ConfigError("SLAM frontend: pipeline \"" + pipeline.name() + "\" has no descriptor");
}

FrameFeatures StereoFrontend::describe(const Frame& frame, int budget, std::size_t index) {
  DetectOptions options;
  options.max_keypoints = budget;
  options.grid = cv::Size(params_.grid_columns, params_.grid_rows);
  FeatureSet set = pipeline_.features(frame, options);
  FrameFeatures f;
  f.t_ns = frame.t_ns;
  f.index = index;
  f.keypoints = std::move(set.keypoints);
  f.descriptors = set.descriptors;
  f.norm = set.norm;
  if (f.norm == DescriptorNorm::L2) {
    // Unit length: one distance threshold serves SIFT, SURF and the CNN.
    if (f.descriptors.type() != CV_32F) f.descriptors.convertTo(f.descriptors, CV_32F);
    for (int r = 0; r < f.descriptors.rows; ++r) {
      cv::Mat row = f.descriptors.row(r);
      const double n = cv::norm(row);
      if (n > 0 && std::isfinite(n)) row /= n;
    }
  }
  if (!levels_set_ && f.keypoints.size() >= 20) {
    std::vector<float> sizes;
    for (const auto& k : f.keypoints) sizes.push_back(k.size);
    levels_ = ScaleLevels::from_sizes(sizes, pipeline_.extractor().scale_factor());
    levels_set_ = true;
  }
  f.levels.resize(f.keypoints.size());
  f.intensity.resize(f.keypoints.size());
  for (std::size_t i = 0; i < f.keypoints.size(); ++i) {
    f.levels[i] = levels_.level(f.keypoints[i].size);
    const int x = std::clamp(static_cast<int>(std::lround(f.keypoints[i].pt.x)), 0, frame.img8.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(f.keypoints[i].pt.y)), 0, frame.img8.rows - 1);
    f.intensity[i] = frame.img8.at<std::uint8_t>(y, x);
  }
  f.right_u.assign(f.keypoints.size(), -1.f);
  f.depth.assign(f.keypoints.size(), -1.f);
  return f;
}

FrameFeatures StereoFrontend::describe_only(const Frame& frame, std::size_t index, bool left) {
  return describe(frame, left ? params_.max_keypoints : params_.right_max_keypoints, index);
}

FrameFeatures StereoFrontend::process(const StereoFrame& pair) {
  FrameFeatures left = describe(pair.left, params_.max_keypoints, pair.index);
  const FrameFeatures right = describe(pair.right, params_.right_max_keypoints, pair.index);
  left.t_ns = pair.t_ns;
  match_stereo(left, right, pair.left, pair.right);
  return left;
}

double StereoFrontend::refine_subpixel(const cv::Mat& left, const cv::Mat& right, const cv::KeyPoint& kp,
                                       double right_u, bool& ok) const {
  ok = false;
  const int w = params_.subpixel_window;
  constexpr int range = 5;
  const int xl = static_cast<int>(std::lround(kp.pt.x)), yl = static_cast<int>(std::lround(kp.pt.y));
  const int xr0 = static_cast<int>(std::lround(right_u));
  if (yl - w < 0 || yl + w >= left.rows || xl - w < 0 || xl + w >= left.cols) return right_u;
  if (xr0 - range - w < 0 || xr0 + range + w >= right.cols) return right_u;
  // SAD after removing each window's mean (robust to the two cameras'
  // gains), in integers: n * SAD(a - mean_a, b - mean_b) = SAD(n a - sum_a, n b - sum_b).
  const int side = 2 * w + 1, n = side * side;
  auto window_sum = [&](const cv::Mat& image, int x0) {
    int sum = 0;
    for (int y = yl - w; y <= yl + w; ++y) {
      const std::uint8_t* row = image.ptr<std::uint8_t>(y);
      for (int x = x0 - w; x <= x0 + w; ++x) sum += row[x];
    }
    return sum;
  };
  const int sum_l = window_sum(left, xl);
  std::array<long, 2 * range + 1> sad{};
  for (int d = -range; d <= range; ++d) {
    const int xr = xr0 + d;
    const int sum_r = window_sum(right, xr);
    long s = 0;
    for (int dy = -w; dy <= w; ++dy) {
      const std::uint8_t* a = left.ptr<std::uint8_t>(yl + dy) + xl - w;
      const std::uint8_t* b = right.ptr<std::uint8_t>(yl + dy) + xr - w;
      for (int x = 0; x < side; ++x) s += std::abs((n * a[x] - sum_l) - (n * b[x] - sum_r));
    }
    sad[static_cast<std::size_t>(d + range)] = s;
  }
  const auto best = std::min_element(sad.begin(), sad.end()) - sad.begin();
  if (best == 0 || best == 2 * range) return right_u;  // minimum at the edge: no reliable refinement
  const double s0 = static_cast<double>(sad[static_cast<std::size_t>(best - 1)]);
  const double s1 = static_cast<double>(sad[static_cast<std::size_t>(best)]);
  const double s2 = static_cast<double>(sad[static_cast<std::size_t>(best + 1)]);
  const double denom = 2.0 * (s0 + s2 - 2.0 * s1);
  const double delta = denom > 0 ? (s0 - s2) / denom : 0.0;
  if (delta < -1 || delta > 1) return right_u;
  ok = true;
  return xr0 + static_cast<double>(best - range) + delta;
}

void StereoFrontend::match_stereo(FrameFeatures& left, const FrameFeatures& right, const Frame& left_frame,
                                  const Frame& right_frame) {
  const int rows = camera_.size.height;
  if (left.keypoints.empty() || right.keypoints.empty() || rows <= 0) return;
  std::vector<int> right_levels(right.keypoints.size());
  for (std::size_t j = 0; j < right.keypoints.size(); ++j) right_levels[j] = levels_.level(right.keypoints[j].size);
  // Right keypoints indexed by every row their band covers.
  std::vector<std::vector<int>> by_row(static_cast<std::size_t>(rows));
  for (int j = 0; j < static_cast<int>(right.keypoints.size()); ++j) {
    const auto& kp = right.keypoints[static_cast<std::size_t>(j)];
    const double r = params_.stereo_row_tolerance_px * levels_.scale(right_levels[static_cast<std::size_t>(j)]);
    const int y0 = std::max(0, static_cast<int>(std::floor(kp.pt.y - r)));
    const int y1 = std::min(rows - 1, static_cast<int>(std::ceil(kp.pt.y + r)));
    for (int y = y0; y <= y1; ++y) by_row[static_cast<std::size_t>(y)].push_back(j);
  }
  const double max_distance = max_match_distance(params_, left.descriptors, left.norm);
  const double min_disparity = std::max(params_.min_disparity_px, camera_.fx / params_.max_depth_baselines);
  const double max_disparity = camera_.fx;  // depth >= one baseline
  const bool refine = params_.subpixel_window > 0 && !left_frame.img8.empty() && !right_frame.img8.empty();
  std::vector<double> residuals;
  std::vector<int> matched, matched_right;
  for (std::size_t i = 0; i < left.keypoints.size(); ++i) {
    const auto& kp = left.keypoints[i];
    const int y = static_cast<int>(std::lround(kp.pt.y));
    if (y < 0 || y >= rows) continue;
    double best = std::numeric_limits<double>::infinity(), second = best;
    int best_j = -1;
    for (int j : by_row[static_cast<std::size_t>(y)]) {
      const auto& rk = right.keypoints[static_cast<std::size_t>(j)];
      const double disparity = kp.pt.x - rk.pt.x;
      if (disparity < min_disparity * 0.5 || disparity > max_disparity) continue;
      if (!ScaleLevels::neighbours(left.levels[i], right_levels[static_cast<std::size_t>(j)])) continue;
      const double d = descriptor_distance(left.descriptors.row(static_cast<int>(i)), right.descriptors.row(j), left.norm);
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_j < 0 || !(best <= max_distance)) continue;
    if (std::isfinite(second) && !(best < params_.stereo_ratio * second)) continue;
    double right_u = right.keypoints[static_cast<std::size_t>(best_j)].pt.x;
    if (refine) {
      bool ok = false;
      right_u = refine_subpixel(left_frame.img8, right_frame.img8, kp, right_u, ok);
      if (!ok) continue;
    }
    const double disparity = kp.pt.x - right_u;
    if (disparity < min_disparity || disparity > max_disparity) continue;
    left.right_u[i] = static_cast<float>(right_u);
    left.depth[i] = static_cast<float>(camera_.depth_from_disparity(disparity));
    residuals.push_back(best);
    matched.push_back(static_cast<int>(i));
    matched_right.push_back(best_j);
  }
  // Descriptor distances far above the typical one are likely wrong partners
  // (repeated structure along a row): ORB-SLAM's median rule.
  if (residuals.size() >= 10) {
    std::vector<double> sorted = residuals;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    const double limit = 2.0 * sorted[sorted.size() / 2];
    for (std::size_t k = 0; k < matched.size(); ++k)
      if (residuals[k] > limit && limit > 0) {
        left.right_u[static_cast<std::size_t>(matched[k])] = -1.f;
        left.depth[static_cast<std::size_t>(matched[k])] = -1.f;
      }
  }
  for (std::size_t k = 0; k < matched.size(); ++k) {
    const auto i = static_cast<std::size_t>(matched[k]);
    if (left.right_u[i] < 0) continue;
    const cv::Point2f& l = left.keypoints[i].pt;
    const cv::Point2f& r = right.keypoints[static_cast<std::size_t>(matched_right[k])].pt;
    row_stats_.add(l.y, r.y - l.y);
    if (samples_) samples_->push_back({l.x, l.y, r.x, r.y});
  }
}

}  // namespace firebot::slam
