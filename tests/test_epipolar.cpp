// Epipolar-band matcher for rectified pairs: constraints on a hand-made case,
// equality with brute force restricted by hand, Hamming and L2, cross-check,
// a real rectified pair, errors.

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <random>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "tests/feature_fixtures.h"

using namespace firebot;
using namespace firebot::testing;

namespace {

std::unique_ptr<Matcher> epipolar(const Json& params = Json::object()) {
  return Registry<Matcher>::instance().create("epipolar", params);
}

FeatureSet binary_set(std::vector<cv::KeyPoint> keypoints, cv::Mat descriptors) {
  FeatureSet set;
  set.keypoints = std::move(keypoints);
  set.descriptors = std::move(descriptors);
  set.norm = DescriptorNorm::Hamming;
  return set;
}

cv::Mat bytes(std::initializer_list<std::initializer_list<int>> rows) {
  cv::Mat m(static_cast<int>(rows.size()), static_cast<int>(rows.begin()->size()), CV_8UC1);
  int r = 0;
  for (const auto& row : rows) {
    int c = 0;
    for (int v : row) m.at<std::uint8_t>(r, c++) = static_cast<std::uint8_t>(v);
    ++r;
  }
  return m;
}

// Brute force over every pair, keeping only those inside the band: the
// reference the matcher must equal. Ties go to the lower index (as BFMatcher).
std::vector<cv::DMatch> restricted_brute_force(const FeatureSet& l, const FeatureSet& r, double max_dy, double dmin,
                                               double dmax, bool cross_check) {
  auto allowed = [&](int i, int j) {
    const cv::Point2f a = l.keypoints[static_cast<std::size_t>(i)].pt, b = r.keypoints[static_cast<std::size_t>(j)].pt;
    const double d = a.x - b.x;
    return std::abs(a.y - b.y) <= max_dy && d >= dmin && d <= dmax;
  };
  const int norm = l.norm == DescriptorNorm::Hamming ? cv::NORM_HAMMING : cv::NORM_L2;
  auto dist = [&](int i, int j) { return cv::norm(l.descriptors.row(i), r.descriptors.row(j), norm); };
  auto best_right = [&](int i) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int j = 0; j < r.descriptors.rows; ++j)
      if (allowed(i, j) && dist(i, j) < bd) bd = dist(i, j), best = j;
    return best;
  };
  auto best_left = [&](int j) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int i = 0; i < l.descriptors.rows; ++i)
      if (allowed(i, j) && dist(i, j) < bd) bd = dist(i, j), best = i;
    return best;
  };
  std::vector<cv::DMatch> matches;
  for (int i = 0; i < l.descriptors.rows; ++i) {
    const int j = best_right(i);
    if (j < 0 || (cross_check && best_left(j) != i)) continue;
    matches.emplace_back(i, j, static_cast<float>(dist(i, j)));
  }
  return matches;
}

// Random binary descriptors with planted partners: right keypoint i is left
// keypoint i moved by a disparity in [0, 128] and |dy| <= 2, its descriptor
// with a few bits flipped; plus unrelated right keypoints.
std::pair<FeatureSet, FeatureSet> planted_pair(int n, int extra, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> ux(140.0f, 630.0f), uy(5.0f, 505.0f), udy(-2.0f, 2.0f), ud(0.0f, 128.0f);
  std::uniform_int_distribution<int> byte(0, 255), bit(0, 255);
  cv::Mat left_desc(n, 32, CV_8UC1), right_desc(n + extra, 32, CV_8UC1);
  std::vector<cv::KeyPoint> lk, rk;
  for (int i = 0; i < n; ++i) {
    const cv::Point2f p(ux(rng), uy(rng));
    lk.emplace_back(p, 7.0f);
    rk.emplace_back(cv::Point2f(p.x - ud(rng), p.y + udy(rng)), 7.0f);
    for (int b = 0; b < 32; ++b) left_desc.at<std::uint8_t>(i, b) = static_cast<std::uint8_t>(byte(rng));
    left_desc.row(i).copyTo(right_desc.row(i));
    for (int f = 0; f < 10; ++f) {
      const int which = bit(rng);
      right_desc.at<std::uint8_t>(i, which / 8) ^= static_cast<std::uint8_t>(1 << (which % 8));
    }
  }
  for (int j = n; j < n + extra; ++j) {
    rk.emplace_back(cv::Point2f(ux(rng), uy(rng)), 7.0f);
    for (int b = 0; b < 32; ++b) right_desc.at<std::uint8_t>(j, b) = static_cast<std::uint8_t>(byte(rng));
  }
  return {binary_set(lk, left_desc), binary_set(rk, right_desc)};
}

bool same_matches(const std::vector<cv::DMatch>& a, const std::vector<cv::DMatch>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].queryIdx != b[k].queryIdx || a[k].trainIdx != b[k].trainIdx || a[k].distance != b[k].distance)
      return false;
  return true;
}

}  // namespace

TEST_CASE("Epipolar matcher rejects pairs outside the row band and the disparity range") {
  // One left keypoint at (200, 100). Right candidates, descriptor distance to it:
  //   0: (190, 103)  distance 0  - |dy| = 3 > 2: rejected
  //   1: (205, 100)  distance 0  - disparity -5 < 0: rejected
  //   2: ( 60, 100)  distance 0  - disparity 140 > 128: rejected
  //   3: (150, 101.5) distance 8 - allowed: the match
  //   4: (120,  98)  distance 16 - allowed but farther in descriptor space
  const FeatureSet left = binary_set({cv::KeyPoint(200, 100, 7)}, bytes({{0, 0}}));
  const FeatureSet right = binary_set({cv::KeyPoint(190, 103, 7), cv::KeyPoint(205, 100, 7), cv::KeyPoint(60, 100, 7),
                                       cv::KeyPoint(150, 101.5f, 7), cv::KeyPoint(120, 98, 7)},
                                      bytes({{0, 0}, {0, 0}, {0, 0}, {255, 0}, {255, 255}}));
  const auto matches = epipolar()->match(left, right);
  REQUIRE(matches.size() == 1);
  CHECK(matches[0].queryIdx == 0);
  CHECK(matches[0].trainIdx == 3);
  CHECK(matches[0].distance == 8.0f);

  SECTION("the limits are inclusive and configurable") {
    const auto wide = epipolar({{"maxRowDistance", 3.0}})->match(left, right);
    REQUIRE(wide.size() == 1);
    CHECK(wide[0].trainIdx == 0);
    const auto far = epipolar({{"maxDisparity", 140.0}})->match(left, right);
    REQUIRE(far.size() == 1);
    CHECK(far[0].trainIdx == 2);
    const auto negative = epipolar({{"minDisparity", -5.0}})->match(left, right);
    REQUIRE(negative.size() == 1);
    CHECK(negative[0].trainIdx == 1);
  }
  SECTION("nothing in the band: no match") {
    const FeatureSet lonely = binary_set({cv::KeyPoint(200, 300, 7)}, bytes({{0, 0}}));
    CHECK(epipolar()->match(lonely, right).empty());
  }
}

TEST_CASE("Epipolar matcher equals brute force restricted to the band by hand") {
  const auto [left, right] = planted_pair(300, 300, 21);
  for (bool cross_check : {true, false}) {
    CAPTURE(cross_check);
    const auto ours = epipolar({{"crossCheck", cross_check}})->match(left, right);
    const auto reference = restricted_brute_force(left, right, 2.0, 0.0, 128.0, cross_check);
    CHECK(same_matches(ours, reference));
    std::size_t planted = 0;
    for (const auto& m : ours) planted += m.queryIdx == m.trainIdx ? 1 : 0;
    CHECK(planted >= 0.99 * 300);
  }
  SECTION("other limits") {
    const auto ours = epipolar({{"maxRowDistance", 0.5}, {"minDisparity", 10.0}, {"maxDisparity", 60.0}})
                          ->match(left, right);
    CHECK(same_matches(ours, restricted_brute_force(left, right, 0.5, 10.0, 60.0, true)));
  }
}

TEST_CASE("Epipolar matcher uses L2 for float descriptors") {
  FeatureSet left, right;
  left.norm = right.norm = DescriptorNorm::L2;
  left.keypoints = {cv::KeyPoint(50, 20, 7), cv::KeyPoint(80, 40, 7)};
  right.keypoints = {cv::KeyPoint(45, 20, 7), cv::KeyPoint(30, 20.5f, 7), cv::KeyPoint(70, 40, 7)};
  left.descriptors = (cv::Mat_<float>(2, 2) << 0, 0, 3, 4);
  right.descriptors = (cv::Mat_<float>(3, 2) << 3, 4, 0.5f, 0, 3, 4.5f);
  const auto matches = epipolar()->match(left, right);
  REQUIRE(matches.size() == 2);
  CHECK(matches[0].trainIdx == 1);
  CHECK(matches[0].distance == Approx(0.5));  // |(0,0) - (0.5,0)|
  CHECK(matches[1].trainIdx == 2);
  CHECK(matches[1].distance == Approx(0.5));
}

TEST_CASE("Epipolar matcher on a rectified image pair finds the true disparity") {
  const cv::Mat image = textured_image(cv::Size(640, 512), 31);
  const double d = 12.0;
  const Frame left_frame = make_frame(image);
  const Frame right_frame = make_frame(warp(image, translation(-d, 0.0)));
  const auto fast = Registry<Extractor>::instance().create("fast");
  const auto orb = Registry<Descriptor>::instance().create("orb");
  FeatureSet left, right;
  left.frame = &left_frame;
  right.frame = &right_frame;
  left.keypoints = fast->detect(left_frame);
  right.keypoints = fast->detect(right_frame);
  left.descriptors = orb->compute(left_frame, left.keypoints);
  right.descriptors = orb->compute(right_frame, right.keypoints);
  left.norm = right.norm = orb->norm();
  const auto matches = epipolar()->match(left, right);
  REQUIRE(matches.size() > 200);
  std::size_t correct = 0;
  for (const auto& m : matches) {
    const cv::Point2f delta = left.keypoints[static_cast<std::size_t>(m.queryIdx)].pt -
                              right.keypoints[static_cast<std::size_t>(m.trainIdx)].pt;
    correct += std::abs(delta.x - d) <= 1.0 && std::abs(delta.y) <= 1.0 ? 1 : 0;
  }
  WARN("epipolar FAST+ORB, d = 12: " << correct << " of " << matches.size() << " matches at the true disparity");
  CHECK(correct >= 0.95 * static_cast<double>(matches.size()));
}

TEST_CASE("Epipolar matcher rejects inconsistent input and bad parameters") {
  const FeatureSet good = binary_set({cv::KeyPoint(10, 10, 7)}, bytes({{1, 2}}));
  FeatureSet rows_mismatch = binary_set({cv::KeyPoint(10, 10, 7), cv::KeyPoint(5, 10, 7)}, bytes({{1, 2}}));
  CHECK_THROWS_AS(epipolar()->match(good, rows_mismatch), ConfigError);
  FeatureSet float_as_hamming = binary_set({cv::KeyPoint(10, 10, 7)}, cv::Mat(1, 2, CV_32FC1, cv::Scalar(0)));
  CHECK_THROWS_AS(epipolar()->match(good, float_as_hamming), ConfigError);
  FeatureSet other_norm = good;
  other_norm.norm = DescriptorNorm::L2;
  other_norm.descriptors = cv::Mat(1, 2, CV_32FC1, cv::Scalar(0));
  CHECK_THROWS_AS(epipolar()->match(good, other_norm), ConfigError);
  FeatureSet wider = binary_set({cv::KeyPoint(10, 10, 7)}, bytes({{1, 2, 3}}));
  CHECK_THROWS_AS(epipolar()->match(good, wider), ConfigError);
  CHECK(epipolar()->match(good, FeatureSet{}).empty());
  CHECK_THROWS_AS(epipolar({{"maxRowDistanc", 1.0}}), ConfigError);
  CHECK_THROWS_AS(epipolar({{"crossCheck", "yes"}}), ConfigError);
  CHECK_THROWS_AS(epipolar({{"minDisparity", 50.0}, {"maxDisparity", 10.0}}), ConfigError);
}
