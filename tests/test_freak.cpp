// FREAK descriptor: the retinal pattern and orientation by hand, the shipped
// trained pairs (stable, checksum-protected), rotation invariance with ORB
// keypoints, scale 0.7-1.4, the pair-selection training (hand case and a tiny
// synthetic set: 512 distinct pairs under the threshold, deterministic), errors.

#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/binary_pattern.h"
#include "features/plugins/common/freak_training.h"
#include "tests/feature_fixtures.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::make_frame;

namespace {

std::unique_ptr<Descriptor> freak_descriptor(const Json& params = Json::object()) {
  return Registry<Descriptor>::instance().create("freak", params);
}

std::string read_all(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Matching score of FREAK (ORB keypoints: positions and sizes; FREAK computes
// its own angle) between `image` and `warped` = image under H.
double freak_matching_score(const cv::Mat& image, const cv::Mat& warped, const cv::Matx33d& H) {
  const auto orb = cv::ORB::create(1000);
  const auto descriptor = freak_descriptor();
  std::vector<cv::KeyPoint> a, b;
  orb->detect(image, a);
  orb->detect(warped, b);
  const cv::Mat da = descriptor->compute(make_frame(image), a);
  const cv::Mat db = descriptor->compute(make_frame(warped), b);
  FeatureSet left{nullptr, a, da, DescriptorNorm::Hamming};
  FeatureSet right{nullptr, b, db, DescriptorNorm::Hamming};
  const auto matches = Registry<Matcher>::instance().create("bruteforce")->match(left, right);
  return testing::matching_score(a, b, matches, H, warped.size(), 3.0);
}

// A ramp image: value = 20000 + gx * x + gy * y (16-bit, so no clipping).
cv::Mat ramp(cv::Size size, double gx, double gy) {
  cv::Mat image(size, CV_16UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      image.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(20000 + gx * x + gy * y);
  return image;
}

}  // namespace

TEST_CASE("freak retinal pattern geometry") {
  const auto& pattern = freak::retina_pattern();
  REQUIRE(pattern.size() == 43);
  // Outer ring at 2/3, each ring 1/sqrt(2) of the previous, innermost 2/3/8.
  CHECK(std::hypot(pattern[0].x, pattern[0].y) == Approx(2.0 / 3.0));
  CHECK(std::hypot(pattern[6].x, pattern[6].y) == Approx(2.0 / 3.0 / std::sqrt(2.0)));
  CHECK(std::hypot(pattern[36].x, pattern[36].y) == Approx(2.0 / 3.0 / 8.0));
  CHECK(pattern[0].sigma == Approx(1.0 / 3.0));
  CHECK(pattern[42].x == 0.0);
  CHECK(pattern[42].sigma == pattern[36].sigma);
  // Ring 0 starts at angle 0, ring 1 is turned by 30 degrees.
  CHECK(pattern[0].y == Approx(0.0).margin(1e-12));
  CHECK(std::atan2(pattern[6].y, pattern[6].x) == Approx(3.14159265358979 / 6.0));

  const auto& pairs = freak::orientation_pairs();
  REQUIRE(pairs.size() == 45);
  std::set<freak::PointIndexPair> unique(pairs.begin(), pairs.end());
  CHECK(unique.size() == 45);
  // Symmetric under the pattern's 60 degree rotation (each ring's point i ->
  // i + 1), which maps every pair onto another pair of the set; and every pair
  // lies within one ring.
  const auto unordered = [](int a, int b) { return freak::PointIndexPair{std::min(a, b), std::max(a, b)}; };
  std::set<freak::PointIndexPair> as_sets;
  for (const auto& [a, b] : pairs) as_sets.insert(unordered(a, b));
  for (const auto& [a, b] : pairs) {
    CHECK(a / 6 == b / 6);
    const auto turn = [](int p) { return (p / 6) * 6 + (p % 6 + 1) % 6; };
    CHECK(as_sets.count(unordered(turn(a), turn(b))) == 1);
  }
  CHECK(freak::all_point_pairs().size() == 903);
}

TEST_CASE("freak orientation of a ramp points up the gradient") {
  // On a linear ramp every box mean equals the value at its centre, so eq. 3
  // sums (g . d) d / |d| over the symmetric pairs: a vector along g.
  // A keypoint of size 28 (pattern x4: outer ring at 40 px) keeps the
  // rounding of the points to whole pixels small.
  freak::SamplingOptions options;
  for (const auto& [gx, gy, degrees] : {std::tuple{40.0, 0.0, 0.0}, std::tuple{0.0, 40.0, 90.0},
                                        std::tuple{-30.0, 0.0, 180.0}, std::tuple{20.0, 20.0, 45.0},
                                        std::tuple{10.0, -17.32, 300.0}}) {
    const freak::RetinaSampler sampler(ramp(cv::Size(160, 160), gx, gy), options);
    cv::KeyPoint kp(80.f, 80.f, 28.f);
    std::array<float, freak::kPoints> means{};
    REQUIRE(sampler.sample(kp, means));
    CHECK(kp.angle >= 0.f);
    CHECK(kp.angle < 360.f);
    const double difference = std::remainder(kp.angle - degrees, 360.0);
    CHECK(std::abs(difference) < 1.0);
  }
  // A keypoint whose pattern leaves the image is refused and left untouched.
  const freak::RetinaSampler sampler(ramp(cv::Size(120, 120), 1, 0), options);
  cv::KeyPoint edge(5.f, 60.f, 7.f, 33.f);
  std::array<float, freak::kPoints> means{};
  CHECK_FALSE(sampler.sample(edge, means));
  CHECK(edge.angle == 33.f);
  // Larger than 2^nOctaves x the smallest size: refused.
  cv::KeyPoint huge(60.f, 60.f, 7.f * 17.f);
  CHECK_FALSE(sampler.sample(huge, means));
}

TEST_CASE("freak tests on hand-made receptive-field means") {
  std::array<float, freak::kPoints> means{};
  for (int i = 0; i < freak::kPoints; ++i) means[static_cast<std::size_t>(i)] = static_cast<float>(i);
  means[5] = 100.f;
  // bit = I(a) - I(b) > 0
  const std::vector<freak::PointIndexPair> pairs{{1, 0}, {0, 1}, {5, 42}, {42, 5}, {3, 3},
                                                 {10, 2}, {2, 10}, {6, 5}, {42, 41}};
  // bits: 1,0,1,0,0,1,0,0 | 1 -> 0b00100101 = 0x25, 0x01
  std::uint8_t out[2] = {0xFF, 0xFF};
  freak::freak_tests(means, pairs, out);
  CHECK(out[0] == 0x25);
  CHECK(out[1] == 0x01);
}

TEST_CASE("freak shipped pairs load identically and are 512 distinct pairs") {
  const auto file = binary::shipped_data_file("freak_pairs_v1.txt");
  const auto first = binary::read_binary_pattern(file, "freak", 1, 2);
  const auto second = binary::read_binary_pattern(file, "freak", 1, 2);
  REQUIRE(first.rows() == 512);
  CHECK(first.numbers == second.numbers);
  std::set<std::pair<int, int>> distinct;
  for (int r = 0; r < first.rows(); ++r) {
    const int a = first.at(r, 0), b = first.at(r, 1);
    CHECK(a >= 0);
    CHECK(b < 43);
    distinct.insert({std::min(a, b), std::max(a, b)});
  }
  CHECK(distinct.size() == 512);
  bool says_what_it_was_trained_on = false;
  for (const auto& comment : first.comments) says_what_it_was_trained_on |= comment.find("trained") != std::string::npos;
  CHECK(says_what_it_was_trained_on);
}

TEST_CASE("freak pairs file with one changed number is rejected naming the checksum") {
  testing::TempDir dir("freak-pairs");
  std::string text = read_all(binary::shipped_data_file("freak_pairs_v1.txt"));
  std::size_t row = 0;
  while (text[row] == '#') row = text.find('\n', row) + 1;
  const std::size_t end = text.find(' ', row);
  const int value = std::stoi(text.substr(row, end - row));
  text = text.substr(0, row) + std::to_string(value == 7 ? 8 : 7) + text.substr(end);
  const auto modified = dir.path() / "freak_modified.txt";
  testing::write_text(modified, text);
  CHECK_THROWS_AS(freak_descriptor({{"pairsFile", modified.string()}}), DataError);
  CHECK_THROWS_WITH(freak_descriptor({{"pairsFile", modified.string()}}), Catch::Contains("checksum"));
  const auto missing = dir.path() / "no_such_pairs.txt";
  CHECK_THROWS_AS(freak_descriptor({{"pairsFile", missing.string()}}), DataError);
  CHECK_THROWS_WITH(freak_descriptor({{"pairsFile", missing.string()}}), Catch::Contains("no_such_pairs.txt"));
}

TEST_CASE("freak is rotation invariant with ORB keypoints") {
  const cv::Size size(640, 512);
  const cv::Mat image = testing::textured_image(size, 1);
  for (const double degrees : {30.0, 60.0, 90.0}) {
    const auto H = testing::rotation_scale_about_center(size, degrees, 1.0);
    const double score = freak_matching_score(image, testing::warp(image, H), H);
    WARN("freak matching score, rotation " << degrees << " deg: " << score);
    CHECK(score > 0.45);
  }
}

TEST_CASE("freak matches under scale 0.7 to 1.4") {
  const cv::Size size(640, 512);
  const cv::Mat image = testing::textured_image(size, 1);
  for (const double scale : {0.7, 1.4}) {
    const auto H = testing::rotation_scale_about_center(size, 0.0, scale);
    const double score = freak_matching_score(image, testing::warp(image, H), H);
    WARN("freak matching score, scale " << scale << ": " << score);
    CHECK(score > 0.25);
  }
}

TEST_CASE("freak without orientation normalisation is not rotation invariant") {
  const cv::Size size(640, 512);
  const cv::Mat image = testing::textured_image(size, 1);
  const auto H = testing::rotation_scale_about_center(size, 60.0, 1.0);
  const cv::Mat warped = testing::warp(image, H);
  const auto orb = cv::ORB::create(1000);
  const auto descriptor = freak_descriptor({{"orientationNormalized", false}});
  std::vector<cv::KeyPoint> a, b;
  orb->detect(image, a);
  orb->detect(warped, b);
  const cv::Mat da = descriptor->compute(make_frame(image), a);
  const cv::Mat db = descriptor->compute(make_frame(warped), b);
  const auto matches = Registry<Matcher>::instance().create("bruteforce")->match(
      {nullptr, a, da, DescriptorNorm::Hamming}, {nullptr, b, db, DescriptorNorm::Hamming});
  CHECK(testing::matching_score(a, b, matches, H, warped.size(), 3.0) < 0.15);
}

TEST_CASE("freak 16-bit input gives the same bits as the 8-bit view of a linear image") {
  const cv::Mat image16 = testing::textured_image16(cv::Size(320, 256), 4);
  const Frame frame = make_frame(image16);
  std::vector<cv::KeyPoint> kps8, kps16;
  cv::ORB::create(300)->detect(frame.img8, kps8);
  kps16 = kps8;
  const cv::Mat d8 = freak_descriptor()->compute(frame, kps8);
  const cv::Mat d16 = freak_descriptor({{"depth", "16"}})->compute(frame, kps16);
  REQUIRE(d8.rows == d16.rows);
  REQUIRE(d8.rows > 50);
  REQUIRE(d8.cols == 64);
  // img8 is a rounded linear map of raw16, so only near-ties can differ.
  const double differing = cv::norm(d8, d16, cv::NORM_HAMMING) / (d8.rows * 512.0);
  CHECK(differing < 0.03);
}

TEST_CASE("freak pair selection on a hand-made test matrix") {
  // Columns c0 = 1010, c1 = 1010 (= c0), c2 = 1100, c3 = 1110.
  const cv::Mat tests = (cv::Mat_<std::uint8_t>(4, 4) << 1, 1, 1, 1,  //
                         0, 0, 1, 1,                                  //
                         1, 1, 0, 1,                                  //
                         0, 0, 0, 0);
  const std::vector<freak::PointIndexPair> candidates{{0, 1}, {0, 2}, {0, 3}, {1, 2}};
  // corr(c0, c2): p = 0.5, 0.5, P(both) = 0.25 -> 0. corr(c0, c1) = 1.
  // corr(c0, c3): (0.5 - 0.5 * 0.75) / sqrt(0.25 * 0.1875) = 1 / sqrt(3).
  CHECK(freak::column_correlation(tests, 0, 2) == Approx(0.0));
  CHECK(freak::column_correlation(tests, 0, 1) == Approx(1.0));
  CHECK(freak::column_correlation(tests, 0, 3) == Approx(1.0 / std::sqrt(3.0)));
  CHECK(freak::column_correlation(tests, 2, 3) == Approx(1.0 / std::sqrt(3.0)));

  freak::TrainingOptions two{2, 0.2, 0.02};
  auto result = freak::select_pairs(tests, candidates, two);
  // Sorted by |mean - 0.5|: c0, c1, c2 (mean 0.5), c3 (0.75). c1 = c0 is rejected.
  CHECK(result.pairs == std::vector<freak::PointIndexPair>{{0, 1}, {0, 3}});
  CHECK(result.threshold == Approx(0.2));
  // A third pair needs the threshold above 1/sqrt(3) = 0.577: 0.2 + 19 * 0.02.
  freak::TrainingOptions three{3, 0.2, 0.02};
  result = freak::select_pairs(tests, candidates, three);
  CHECK(result.pairs == std::vector<freak::PointIndexPair>{{0, 1}, {0, 3}, {1, 2}});
  CHECK(result.threshold == Approx(0.58));
  // Four would need c1 = c0 (correlation 1): impossible.
  freak::TrainingOptions four{4, 0.2, 0.02};
  CHECK_THROWS_AS(freak::select_pairs(tests, candidates, four), Error);
}

TEST_CASE("freak training on a tiny synthetic set gives 512 distinct uncorrelated pairs deterministically") {
  std::vector<cv::Mat> images;
  for (unsigned seed = 21; seed <= 23; ++seed) images.push_back(testing::textured_image(cv::Size(400, 320), seed));
  freak::TrainingSetOptions options;
  options.keypoints_per_image = 700;
  const auto result = freak::train_pairs(images, options);
  const auto again = freak::train_pairs(images, options);
  REQUIRE(result.pairs.size() == 512);
  CHECK(result.pairs == again.pairs);
  CHECK(result.threshold == again.threshold);
  std::set<freak::PointIndexPair> distinct(result.pairs.begin(), result.pairs.end());
  CHECK(distinct.size() == 512);
  WARN("tiny training set: " << result.keypoints << " keypoints, threshold " << result.threshold);

  // Rebuild the test matrix the same way and check every kept pair against
  // every other: |correlation| below the final threshold.
  const auto orb = cv::ORB::create(options.keypoints_per_image);
  cv::Mat tests(0, freak::kCandidatePairs, CV_8UC1);
  for (const auto& image : images) {
    std::vector<cv::KeyPoint> keypoints;
    orb->detect(image, keypoints);
    tests.push_back(freak::candidate_tests(image, keypoints, options.sampling));
  }
  REQUIRE(tests.rows == result.keypoints);
  const auto candidates = freak::all_point_pairs();
  std::vector<int> columns;
  for (const auto& pair : result.pairs)
    columns.push_back(static_cast<int>(std::find(candidates.begin(), candidates.end(), pair) - candidates.begin()));
  double worst = 0.0;
  for (std::size_t i = 0; i < columns.size(); ++i)
    for (std::size_t j = i + 1; j < columns.size(); ++j)
      worst = std::max(worst, freak::column_correlation(tests, columns[i], columns[j]));
  CHECK(worst < result.threshold);
}

TEST_CASE("freak errors are typed") {
  CHECK_THROWS_AS(freak_descriptor({{"patternsize", 3}}), ConfigError);
  CHECK_THROWS_AS(freak_descriptor({{"patternScale", "big"}}), ConfigError);
  CHECK_THROWS_AS(freak_descriptor({{"nOctaves", 0}}), ConfigError);
  const auto descriptor = freak_descriptor();
  std::vector<cv::KeyPoint> keypoints{cv::KeyPoint(50.f, 50.f, 7.f)};
  Frame empty;
  CHECK_THROWS_AS(descriptor->compute(empty, keypoints), ConfigError);
  Frame wrong_type;
  wrong_type.img8 = cv::Mat(100, 100, CV_16UC1, cv::Scalar(3));
  CHECK_THROWS_AS(descriptor->compute(wrong_type, keypoints), ConfigError);
  Frame only8;
  only8.img8 = cv::Mat(100, 100, CV_8UC1, cv::Scalar(3));
  CHECK_THROWS_AS(freak_descriptor({{"depth", "16"}})->compute(only8, keypoints), ConfigError);
  Frame bad_mask = make_frame(cv::Mat(100, 100, CV_8UC1, cv::Scalar(3)));
  bad_mask.mask = cv::Mat(100, 99, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(descriptor->compute(bad_mask, keypoints), ConfigError);
  // A keypoint list of nothing describable gives an empty matrix, not an error.
  std::vector<cv::KeyPoint> at_border{cv::KeyPoint(1.f, 1.f, 7.f)};
  const cv::Mat none = descriptor->compute(make_frame(cv::Mat(100, 100, CV_8UC1, cv::Scalar(3))), at_border);
  CHECK(none.rows == 0);
  CHECK(at_border.empty());
}
