// Tests of the float-descriptor brute-force matcher (features/l2_match.h):
// distances on hand cases, and the same matches as OpenCV's cv::BFMatcher
// (NORM_L2) with and without cross-check, for the descriptor lengths of
// SURF (64), SIFT and CNN (128, 256) and an odd one, and for query counts
// that do not fill the matcher's blocks of four rows.

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <opencv2/features2d.hpp>

#include "core/error.h"
#include "features/l2_match.h"

using namespace firebot;

TEST_CASE("l2: squared distance on hand cases") {
  const float a[3] = {1.0f, 2.0f, 3.0f}, b[3] = {4.0f, 6.0f, 3.0f};
  CHECK(l2::squared_distance(a, b, 3) == 25.0f);  // 3^2 + 4^2 + 0
  float x[19], y[19];  // two blocks of eight and a tail of three
  for (int k = 0; k < 19; ++k) {
    x[k] = static_cast<float>(k);
    y[k] = static_cast<float>(k) + (k % 2 == 0 ? 1.0f : -2.0f);
  }
  CHECK(l2::squared_distance(x, y, 19) == 10 * 1.0f + 9 * 4.0f);  // 10 even k, 9 odd k
  CHECK(l2::squared_distance(x, x, 19) == 0.0f);
}

TEST_CASE("l2 matcher equals OpenCV's brute force") {
  for (const int size : {64, 128, 256, 37}) {
    for (const int query_rows : {301, 4, 3, 1}) {
      cv::Mat query(query_rows, size, CV_32FC1), train(283, size, CV_32FC1);
      cv::RNG rng(static_cast<std::uint64_t>(size * 1000 + query_rows));
      rng.fill(query, cv::RNG::NORMAL, 0.0, 1.0);
      rng.fill(train, cv::RNG::NORMAL, 0.0, 1.0);
      const int copied = std::min(query_rows, 100);
      query.rowRange(0, copied).copyTo(train.rowRange(50, 50 + copied));  // true matches
      for (const bool cross_check : {true, false}) {
        INFO("size " << size << ", query rows " << query_rows << ", cross-check " << cross_check);
        std::vector<cv::DMatch> expected;
        cv::BFMatcher(cv::NORM_L2, cross_check).match(query, train, expected);
        const auto actual = l2::match_l2(query, train, cross_check);
        REQUIRE(actual.size() == expected.size());
        for (std::size_t i = 0; i < actual.size(); ++i) {
          CHECK(actual[i].queryIdx == expected[i].queryIdx);
          CHECK(actual[i].trainIdx == expected[i].trainIdx);
          CHECK(actual[i].distance == Approx(expected[i].distance).epsilon(1e-5).margin(1e-5));
        }
      }
      int exact = 0;
      for (const auto& m : l2::match_l2(query, train, true))
        exact += (m.queryIdx < copied && m.trainIdx == m.queryIdx + 50 && m.distance == 0.0f);
      CHECK(exact == copied);
    }
  }
}

TEST_CASE("l2 matcher: ties keep the first row, NaN rows match nothing, bad input is rejected") {
  cv::Mat train(3, 8, CV_32FC1, cv::Scalar(1.0f));  // three identical train rows
  const cv::Mat query(1, 8, CV_32FC1, cv::Scalar(1.0f));
  const auto matches = l2::match_l2(query, train, false);
  REQUIRE(matches.size() == 1);
  CHECK(matches[0].trainIdx == 0);

  cv::Mat with_nan(2, 8, CV_32FC1, cv::Scalar(0.5f));
  with_nan.at<float>(0, 3) = std::numeric_limits<float>::quiet_NaN();
  const auto found = l2::match_l2(with_nan, train, false);
  REQUIRE(found.size() == 1);
  CHECK(found[0].queryIdx == 1);

  CHECK(l2::match_l2(cv::Mat(), train, true).empty());
  CHECK_THROWS_AS(l2::match_l2(query, train.colRange(0, 4).clone(), true), Error);
  CHECK_THROWS_AS(l2::match_l2(cv::Mat(1, 8, CV_64FC1, cv::Scalar(1.0)), train, true), Error);
}
