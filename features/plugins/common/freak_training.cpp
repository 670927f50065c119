#include "features/plugins/common/freak_training.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace firebot::freak {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kOuterRadius = 2.0 / 3.0;

std::array<RetinaPoint, kPoints> build_retina_pattern() {
  std::array<RetinaPoint, kPoints> points{};
  for (int ring = 0; ring < kRings; ++ring) {
    const double radius = kOuterRadius * std::pow(2.0, -0.5 * ring);
    const double turn = (ring % 2 == 1) ? kPi / 6.0 : 0.0;  // hexagonal packing
    for (int i = 0; i < kPointsPerRing; ++i) {
      const double angle = turn + 2.0 * kPi * i / kPointsPerRing;
      points[static_cast<std::size_t>(ring * kPointsPerRing + i)] = {radius * std::cos(angle),
                                                                     radius * std::sin(angle), radius / 2.0};
    }
  }
  const double innermost_sigma = points[(kRings - 1) * kPointsPerRing].sigma;
  points[kPoints - 1] = {0.0, 0.0, innermost_sigma};
  return points;
}

std::array<PointIndexPair, kOrientationPairs> build_orientation_pairs() {
  std::array<PointIndexPair, kOrientationPairs> pairs{};
  std::size_t n = 0;
  for (int ring = 0; ring < 5; ++ring) {
    const int first = ring * kPointsPerRing;
    for (int i = 0; i < kPointsPerRing; ++i) pairs[n++] = {first + i, first + (i + 2) % kPointsPerRing};
    for (int i = 0; i < kPointsPerRing / 2; ++i) pairs[n++] = {first + i, first + i + 3};
  }
  return pairs;
}

// Bits of one 0/1 column, packed 64 rows per word, for fast co-occurrence counts.
std::vector<std::uint64_t> pack_column(const cv::Mat& tests, int column) {
  std::vector<std::uint64_t> words(static_cast<std::size_t>((tests.rows + 63) / 64), 0);
  for (int r = 0; r < tests.rows; ++r)
    if (tests.at<std::uint8_t>(r, column) != 0) words[static_cast<std::size_t>(r / 64)] |= 1ull << (r % 64);
  return words;
}

double correlation_from_counts(double both, double ones_a, double ones_b, double n) {
  const double pa = ones_a / n, pb = ones_b / n;
  const double variance = pa * (1.0 - pa) * pb * (1.0 - pb);
  if (variance <= 0.0) return 0.0;
  return std::abs(both / n - pa * pb) / std::sqrt(variance);
}

// Greedy pass at one threshold over the sorted candidate columns.
std::vector<int> greedy_selection(const std::vector<int>& order, int wanted, double threshold,
                                  const std::function<double(int, int)>& correlation) {
  std::vector<int> kept;
  for (const int column : order) {
    bool independent = true;
    for (const int other : kept)
      if (correlation(column, other) >= threshold) {
        independent = false;
        break;
      }
    if (independent) kept.push_back(column);
    if (static_cast<int>(kept.size()) == wanted) break;
  }
  return kept;
}

}  // namespace

const std::array<RetinaPoint, kPoints>& retina_pattern() {
  static const auto pattern = build_retina_pattern();
  return pattern;
}

const std::array<PointIndexPair, kOrientationPairs>& orientation_pairs() {
  static const auto pairs = build_orientation_pairs();
  return pairs;
}

std::vector<PointIndexPair> all_point_pairs() {
  std::vector<PointIndexPair> pairs;
  pairs.reserve(kCandidatePairs);
  for (int i = 0; i < kPoints; ++i)
    for (int j = i + 1; j < kPoints; ++j) pairs.emplace_back(i, j);
  return pairs;
}

RetinaSampler::RetinaSampler(const cv::Mat& image, const SamplingOptions& options) : options_(options) {
  CV_Assert(image.type() == CV_8UC1 || image.type() == CV_16UC1);
  cv::integral(image, integral_, CV_64F);  // exact for 16-bit sums too
}

bool RetinaSampler::sample_at(cv::Point2f centre, double scale, double angle,
                              std::array<float, kPoints>& means) const {
  const double cos_a = std::cos(angle), sin_a = std::sin(angle);
  const int cols = integral_.cols - 1, rows = integral_.rows - 1;
  const auto& pattern = retina_pattern();
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    const RetinaPoint& p = pattern[i];
    const int x = cvRound(centre.x + scale * (cos_a * p.x - sin_a * p.y));
    const int y = cvRound(centre.y + scale * (sin_a * p.x + cos_a * p.y));
    const int h = cvRound(scale * p.sigma);
    if (x - h < 0 || y - h < 0 || x + h >= cols || y + h >= rows) return false;
    const double sum = integral_.at<double>(y + h + 1, x + h + 1) - integral_.at<double>(y - h, x + h + 1) -
                       integral_.at<double>(y + h + 1, x - h) + integral_.at<double>(y - h, x - h);
    means[i] = static_cast<float>(sum / ((2.0 * h + 1.0) * (2.0 * h + 1.0)));
  }
  return true;
}

double RetinaSampler::orientation(const std::array<float, kPoints>& unrotated_means) {
  const auto& pattern = retina_pattern();
  double ox = 0.0, oy = 0.0;
  for (const auto& [a, b] : orientation_pairs()) {
    const RetinaPoint& pa = pattern[static_cast<std::size_t>(a)];
    const RetinaPoint& pb = pattern[static_cast<std::size_t>(b)];
    const double dx = pa.x - pb.x, dy = pa.y - pb.y;
    const double length = std::hypot(dx, dy);
    const double difference =
        static_cast<double>(unrotated_means[static_cast<std::size_t>(a)]) - unrotated_means[static_cast<std::size_t>(b)];
    ox += difference * dx / length;
    oy += difference * dy / length;
  }
  return std::atan2(oy, ox);
}

bool RetinaSampler::sample(cv::KeyPoint& keypoint, std::array<float, kPoints>& means) const {
  const double relative_size =
      options_.scale_normalized ? std::max(1.0, keypoint.size / kReferenceKeypointSize) : 1.0;
  if (relative_size > std::pow(2.0, options_.n_octaves)) return false;
  const double scale = options_.pattern_scale * relative_size;
  if (!options_.orientation_normalized) return sample_at(keypoint.pt, scale, 0.0, means);
  if (!sample_at(keypoint.pt, scale, 0.0, means)) return false;
  const double angle = orientation(means);
  if (!sample_at(keypoint.pt, scale, angle, means)) return false;
  // OpenCV's convention: degrees in [0, 360).
  float degrees = static_cast<float>(angle * 180.0 / kPi);
  if (degrees < 0.0f) degrees += 360.0f;
  if (degrees >= 360.0f) degrees = 0.0f;  // -1e-9 + 360 rounds to 360 in float
  keypoint.angle = degrees;
  return true;
}

void freak_tests(const std::array<float, kPoints>& means, const std::vector<PointIndexPair>& pairs,
                 std::uint8_t* out) {
  std::fill(out, out + (pairs.size() + 7) / 8, std::uint8_t{0});
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const bool brighter =
        means[static_cast<std::size_t>(pairs[i].first)] - means[static_cast<std::size_t>(pairs[i].second)] > 0.0f;
    if (brighter) out[i / 8] = static_cast<std::uint8_t>(out[i / 8] | (1u << (i % 8)));
  }
}

double column_correlation(const cv::Mat& tests, int column_a, int column_b) {
  double ones_a = 0, ones_b = 0, both = 0;
  for (int r = 0; r < tests.rows; ++r) {
    const bool a = tests.at<std::uint8_t>(r, column_a) != 0, b = tests.at<std::uint8_t>(r, column_b) != 0;
    ones_a += a;
    ones_b += b;
    both += a && b;
  }
  return tests.rows == 0 ? 0.0 : correlation_from_counts(both, ones_a, ones_b, tests.rows);
}

TrainingResult select_pairs(const cv::Mat& tests, const std::vector<PointIndexPair>& candidates,
                            const TrainingOptions& options) {
  if (tests.type() != CV_8UC1 || tests.cols != static_cast<int>(candidates.size()))
    throw Error("freak training: the test matrix must be CV_8UC1 with one column per candidate pair");
  if (tests.rows < 2) throw Error("freak training: needs at least 2 keypoints, got " + std::to_string(tests.rows));
  const int columns = tests.cols;
  const double n = tests.rows;

  std::vector<std::vector<std::uint64_t>> packed;
  std::vector<double> ones(static_cast<std::size_t>(columns));
  for (int c = 0; c < columns; ++c) {
    packed.push_back(pack_column(tests, c));
    ones[static_cast<std::size_t>(c)] = cv::countNonZero(tests.col(c));
  }

  // Candidates by |mean - 0.5| (largest variance first); constant ones dropped.
  std::vector<int> order;
  for (int c = 0; c < columns; ++c)
    if (ones[static_cast<std::size_t>(c)] > 0 && ones[static_cast<std::size_t>(c)] < n) order.push_back(c);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return std::abs(ones[static_cast<std::size_t>(a)] / n - 0.5) < std::abs(ones[static_cast<std::size_t>(b)] / n - 0.5);
  });

  // Correlations are computed once and remembered across thresholds.
  std::vector<float> memo(static_cast<std::size_t>(columns) * static_cast<std::size_t>(columns), -1.0f);
  const auto correlation = [&](int a, int b) -> double {
    float& slot = memo[static_cast<std::size_t>(std::min(a, b)) * static_cast<std::size_t>(columns) +
                       static_cast<std::size_t>(std::max(a, b))];
    if (slot < 0.0f) {
      const auto& wa = packed[static_cast<std::size_t>(a)];
      const auto& wb = packed[static_cast<std::size_t>(b)];
      double both = 0;
      for (std::size_t w = 0; w < wa.size(); ++w) both += __builtin_popcountll(wa[w] & wb[w]);
      slot = static_cast<float>(
          correlation_from_counts(both, ones[static_cast<std::size_t>(a)], ones[static_cast<std::size_t>(b)], n));
    }
    return slot;
  };

  for (int step = 0;; ++step) {
    const double threshold = options.initial_threshold + step * options.threshold_step;
    if (threshold > 1.0)
      throw Error("freak training: no correlation threshold below 1 keeps " + std::to_string(options.pairs) +
                  " pairs (" + std::to_string(order.size()) + " non-constant candidates over " +
                  std::to_string(tests.rows) + " keypoints); use more or more varied training images");
    const std::vector<int> kept = greedy_selection(order, options.pairs, threshold, correlation);
    if (static_cast<int>(kept.size()) < options.pairs) continue;
    TrainingResult result;
    result.threshold = threshold;
    result.keypoints = tests.rows;
    for (const int column : kept) result.pairs.push_back(candidates[static_cast<std::size_t>(column)]);
    return result;
  }
}

cv::Mat candidate_tests(const cv::Mat& image, std::vector<cv::KeyPoint> keypoints, const SamplingOptions& options) {
  const RetinaSampler sampler(image, options);
  const std::vector<PointIndexPair> candidates = all_point_pairs();
  cv::Mat tests(0, kCandidatePairs, CV_8UC1);
  std::array<float, kPoints> means{};
  std::vector<std::uint8_t> row(kCandidatePairs);
  for (auto& kp : keypoints) {
    if (!sampler.sample(kp, means)) continue;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      const float difference = means[static_cast<std::size_t>(candidates[i].first)] -
                               means[static_cast<std::size_t>(candidates[i].second)];
      row[i] = difference > 0.0f ? 1 : 0;  // the same test as freak_tests()
    }
    tests.push_back(cv::Mat(1, kCandidatePairs, CV_8UC1, row.data()));
  }
  return tests;
}

TrainingResult train_pairs(const std::vector<cv::Mat>& images, const TrainingSetOptions& options) {
  const auto orb = cv::ORB::create(options.keypoints_per_image);
  cv::Mat all_tests(0, kCandidatePairs, CV_8UC1);
  std::vector<int> per_image;
  for (const cv::Mat& image : images) {
    if (all_tests.rows >= options.max_keypoints) {
      per_image.push_back(0);
      continue;
    }
    if (image.type() != CV_8UC1) throw Error("freak training: images must be 8-bit single channel");
    std::vector<cv::KeyPoint> keypoints;
    orb->detect(image, keypoints);
    const cv::Mat tests = candidate_tests(image, keypoints, options.sampling);
    const int take = std::min(tests.rows, options.max_keypoints - all_tests.rows);
    if (take > 0) all_tests.push_back(tests.rowRange(0, take));
    per_image.push_back(std::max(take, 0));
  }
  if (all_tests.rows < 2)
    throw Error("freak training: the images gave " + std::to_string(all_tests.rows) +
                " keypoints whose pattern fits (an ORB keypoint of size 31 needs about 66 px of border at "
                "patternScale 15); use larger or more images");
  TrainingResult result = select_pairs(all_tests, all_point_pairs(), options.selection);
  result.keypoints_per_image = std::move(per_image);
  return result;
}

}  // namespace firebot::freak
