// BRIEF descriptor: the shipped, versioned pattern file (stable, equal to its
// generator, checksum-protected), hand-computed binary tests and Hamming
// distances, matching under small translation/blur/noise (high) and under a
// 60 degree rotation (collapses: BRIEF is not rotation invariant), errors.

#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/binary_pattern.h"
#include "features/hamming.h"
#include "tests/feature_fixtures.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::make_frame;

namespace {

std::unique_ptr<Descriptor> brief(const Json& params = Json::object()) {
  return Registry<Descriptor>::instance().create("brief", params);
}

std::string read_all(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// Matching score of BRIEF between `image` and `warped` = image under H, with
// the project's cross-checked brute-force matcher. The keypoints of `warped`
// are those of `image` moved by H (not detected again), so the score measures
// the descriptor alone, not the detector's repeatability.
double brief_matching_score(const cv::Mat& image, const cv::Mat& warped, const cv::Matx33d& H) {
  const auto descriptor = brief();
  const Frame frame_a = make_frame(image), frame_b = make_frame(warped);
  std::vector<cv::KeyPoint> a = Registry<Extractor>::instance().create("fast", {{"threshold", 20}})->detect(frame_a);
  std::vector<cv::KeyPoint> b = a;
  for (auto& kp : b) kp.pt = testing::apply(H, kp.pt);
  const cv::Mat da = descriptor->compute(frame_a, a);
  const cv::Mat db = descriptor->compute(frame_b, b);
  FeatureSet left{nullptr, a, da, DescriptorNorm::Hamming};
  FeatureSet right{nullptr, b, db, DescriptorNorm::Hamming};
  const auto matches = Registry<Matcher>::instance().create("bruteforce")->match(left, right);
  return firebot::testing::matching_score(a, b, matches, H, warped.size());
}

}  // namespace

TEST_CASE("brief shipped pattern loads identically and equals its generator") {
  const auto file = binary::shipped_data_file("brief_pattern_v1.txt");
  const auto first = binary::read_binary_pattern(file, "brief", 1, 4);
  const auto second = binary::read_binary_pattern(file, "brief", 1, 4);
  REQUIRE(first.rows() == 512);
  CHECK(first.numbers == second.numbers);
  CHECK(first.header.at("version") == "1");

  const auto generated = binary::generate_brief_pattern(512, 48, 2010);
  std::vector<int> numbers;
  for (const auto& p : generated) numbers.insert(numbers.end(), {p.x1, p.y1, p.x2, p.y2});
  CHECK(numbers == first.numbers);
  // The generator alone is deterministic too, and its spread is G II's
  // sigma = S / 5 = 9.6 px (a little less after clipping to +-23).
  double sum_squares = 0;
  for (const int n : numbers) sum_squares += n * n;
  const double spread = std::sqrt(sum_squares / static_cast<double>(numbers.size()));
  CHECK(spread > 8.5);
  CHECK(spread < 10.0);
  for (const int n : numbers) CHECK(std::abs(n) <= 23);
}

TEST_CASE("brief pattern with one changed number is rejected naming the checksum") {
  testing::TempDir dir("brief-pattern");
  std::string text = read_all(binary::shipped_data_file("brief_pattern_v1.txt"));
  // Change the first number of the first data row (the first line not a comment).
  std::size_t row = 0;
  while (text[row] == '#') row = text.find('\n', row) + 1;
  const std::size_t end = text.find(' ', row);
  const int value = std::stoi(text.substr(row, end - row));
  text = text.substr(0, row) + std::to_string(value == 5 ? 6 : 5) + text.substr(end);
  const auto modified = dir.path() / "brief_modified.txt";
  testing::write_text(modified, text);
  CHECK_THROWS_AS(brief({{"patternFile", modified.string()}}), DataError);
  CHECK_THROWS_WITH(brief({{"patternFile", modified.string()}}),
                    Catch::Contains("checksum") && Catch::Contains("brief_modified.txt"));

  const auto missing = dir.path() / "no_such_pattern.txt";
  CHECK_THROWS_AS(brief({{"patternFile", missing.string()}}), DataError);
  CHECK_THROWS_WITH(brief({{"patternFile", missing.string()}}), Catch::Contains("no_such_pattern.txt"));
}

TEST_CASE("pattern files round-trip and fnv1a64 matches hand values") {
  // FNV-1a 64 of no bytes is the offset basis; of the bytes 01 00 00 00:
  // ((basis ^ 1) * prime) then three times (* prime) for the zero bytes.
  CHECK(binary::fnv1a64({}) == 0xcbf29ce484222325ull);
  std::uint64_t expected = 0xcbf29ce484222325ull;
  for (const std::uint64_t byte : {1ull, 0ull, 0ull, 0ull}) expected = (expected ^ byte) * 1099511628211ull;
  CHECK(binary::fnv1a64({1}) == expected);
  CHECK(binary::fnv1a64({1}) == 0xad2aca7747985764ull);
  CHECK(binary::fnv1a64({1, -2, 300}) == 0xd138c7a1bb0bcd62ull);

  testing::TempDir dir("brief-roundtrip");
  const auto file = dir.path() / "p.txt";
  binary::write_binary_pattern(file, "brief", 1, 4, {1, -2, 3, 4, 5, 6, -7, 8}, {"a comment"});
  const auto pattern = binary::read_binary_pattern(file, "brief", 1, 4);
  CHECK(pattern.rows() == 2);
  CHECK(pattern.at(1, 2) == -7);
  CHECK(pattern.comments == std::vector<std::string>{"a comment"});
  CHECK_THROWS_WITH(binary::read_binary_pattern(file, "freak", 1, 2), Catch::Contains("kind 'brief'"));
  CHECK_THROWS_WITH(binary::read_binary_pattern(file, "brief", 2, 4), Catch::Contains("version 1"));
}

TEST_CASE("brief binary tests on a hand-made smoothed patch") {
  // 5x5 smoothed values, centre (2, 2); value = 10 * row + column.
  cv::Mat smoothed(5, 5, CV_32FC1);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 5; ++c) smoothed.at<float>(r, c) = static_cast<float>(10 * r + c);
  const std::vector<binary::PointPair> pairs{
      {-1, 0, 1, 0},   // 21 < 23 -> 1
      {1, 0, -1, 0},   // 23 < 21 -> 0
      {0, -2, 0, 2},   // 2 < 42 -> 1
      {2, 2, -2, -2},  // 44 < 0 -> 0
      {0, 0, 0, 0},    // 22 < 22 -> 0 (equal is not less)
      {-2, 1, 2, -1},  // 30 < 14 -> 0
      {2, -1, -2, 1},  // 14 < 30 -> 1
      {0, 1, 1, 1},    // 32 < 33 -> 1
      {1, 1, 0, 1},    // 33 < 32 -> 0   (second byte, bit 0)
  };
  // Two bytes; bits least significant first: 1,0,1,0,0,0,1,1 -> 0b11000101.
  std::uint8_t out[2] = {0xAA, 0xAA};
  binary::brief_tests(smoothed, {2, 2}, pairs, 8, out);
  CHECK(out[0] == 0xC5);
  CHECK(out[1] == 0xAA);  // only `bits` bits are written
}

TEST_CASE("brief descriptor of a hand-made step image") {
  // Left half 50, right half 200. A pattern (16 bytes = 128 pairs) alternating
  // (-10,0)->(10,0), dark < bright = 1, and its reverse = 0: every byte is
  // 0b01010101. The 9x9 box around x = 40 or 60 stays on one side.
  cv::Mat image(100, 100, CV_8UC1, cv::Scalar(50));
  image.colRange(50, 100).setTo(200);
  std::vector<int> numbers;
  for (int i = 0; i < 128; ++i) {
    const int sign = i % 2 == 0 ? 1 : -1;
    numbers.insert(numbers.end(), {-10 * sign, 0, 10 * sign, 0});
  }
  testing::TempDir dir("brief-step");
  const auto file = dir.path() / "step.txt";
  binary::write_binary_pattern(file, "brief", 1, 4, numbers, {});
  const auto descriptor = brief({{"descriptorSize", 16}, {"patternFile", file.string()}});
  std::vector<cv::KeyPoint> keypoints{cv::KeyPoint(50.2f, 50.f, 7.f), cv::KeyPoint(10.f, 10.f, 7.f),
                                      cv::KeyPoint(74.f, 50.f, 7.f)};
  const cv::Mat d = descriptor->compute(make_frame(image), keypoints);
  // (10, 10) and (74, 50) are closer than 23 + 4 px to the border: dropped
  // (a kept centre needs 27 <= x <= 72).
  REQUIRE(keypoints.size() == 1);
  CHECK(keypoints[0].pt.x == 50.2f);
  REQUIRE(d.rows == 1);
  REQUIRE(d.cols == 16);
  for (int c = 0; c < 16; ++c) CHECK(d.at<std::uint8_t>(0, c) == 0x55);

  // The same on 16-bit raw counts.
  cv::Mat image16;
  image.convertTo(image16, CV_16UC1, 100.0, 20000.0);
  std::vector<cv::KeyPoint> keypoints16{cv::KeyPoint(50.f, 50.f, 7.f)};
  const auto descriptor16 = brief({{"descriptorSize", 16}, {"patternFile", file.string()}, {"depth", "16"}});
  const cv::Mat d16 = descriptor16->compute(make_frame(image16), keypoints16);
  REQUIRE(d16.rows == 1);
  CHECK(cv::norm(d16, d, cv::NORM_HAMMING) == 0.0);
  CHECK(descriptor16->input_depth() == InputDepth::Bits16);
  CHECK(descriptor16->norm() == DescriptorNorm::Hamming);
}

TEST_CASE("hamming distance of known byte strings") {
  const std::uint8_t a[2] = {0xFF, 0x00}, b[2] = {0x0F, 0x01};
  CHECK(binary::hamming_distance(a, b, 2) == 5);  // 4 bits in 0xF0, 1 in 0x01
  std::uint8_t zeros[64] = {}, mixed[64] = {};
  mixed[0] = 0x01;   // 1
  mixed[9] = 0x03;   // 2 (second 64-bit word)
  mixed[63] = 0xFF;  // 8 (last word)
  CHECK(binary::hamming_distance(zeros, mixed, 64) == 11);
  CHECK(binary::hamming_distance(mixed, mixed, 64) == 0);
  std::uint8_t ones[13];
  std::fill(ones, ones + 13, std::uint8_t{0xFF});
  CHECK(binary::hamming_distance(zeros, ones, 13) == 104);  // one word + 5 tail bytes
}

TEST_CASE("hamming matcher equals OpenCV's cross-checked brute force") {
  // 64-byte rows take the unrolled path, 32 and 13 bytes the generic one
  // (13: one word and five tail bytes).
  for (const int bytes : {64, 32, 13}) {
    cv::Mat query(300, bytes, CV_8UC1), train(283, bytes, CV_8UC1);
    cv::RNG rng(7);
    rng.fill(query, cv::RNG::UNIFORM, 0, 256);
    rng.fill(train, cv::RNG::UNIFORM, 0, 256);
    query.rowRange(0, 100).copyTo(train.rowRange(50, 150));  // 100 true matches
    for (const bool cross_check : {true, false}) {
      std::vector<cv::DMatch> expected;
      cv::BFMatcher(cv::NORM_HAMMING, cross_check).match(query, train, expected);
      const auto actual = binary::match_hamming(query, train, cross_check);
      REQUIRE(actual.size() == expected.size());
      for (std::size_t i = 0; i < actual.size(); ++i) {
        CHECK(actual[i].queryIdx == expected[i].queryIdx);
        CHECK(actual[i].trainIdx == expected[i].trainIdx);
        CHECK(actual[i].distance == expected[i].distance);
      }
    }
    const auto matches = binary::match_hamming(query, train, true);
    int exact = 0;
    for (const auto& m : matches) exact += (m.queryIdx < 100 && m.trainIdx == m.queryIdx + 50 && m.distance == 0);
    CHECK(exact == 100);
    CHECK_THROWS_AS(binary::match_hamming(query, train.colRange(0, 8).clone(), true), Error);
  }
}

TEST_CASE("brief matches under small translation blur and noise but not under 60 degree rotation") {
  const cv::Size size(640, 512);
  const cv::Mat image = testing::textured_image(size, 1);

  const auto shift = testing::translation(6.4, -3.7);
  const double translated = brief_matching_score(image, testing::warp(image, shift), shift);
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(), 1.0);
  const double blur = brief_matching_score(image, blurred, cv::Matx33d::eye());
  const double noise = brief_matching_score(image, testing::add_gaussian_noise(image, 4.0), cv::Matx33d::eye());
  const auto turn = testing::rotation_scale_about_center(size, 60.0, 1.0);
  const double rotated = brief_matching_score(image, testing::warp(image, turn), turn);
  WARN("brief matching score: translation " << translated << ", blur " << blur << ", noise " << noise
                                            << ", rotation 60 deg " << rotated);
  CHECK(translated > 0.9);
  CHECK(blur > 0.9);
  CHECK(noise > 0.9);
  CHECK(rotated < 0.1);  // no rotation invariance, by design
}

TEST_CASE("brief descriptor sizes 16 32 64 use prefixes of the pattern") {
  const cv::Mat image = testing::textured_image(cv::Size(200, 160), 3);
  const std::vector<cv::KeyPoint> keypoints{cv::KeyPoint(100.f, 80.f, 7.f), cv::KeyPoint(60.f, 50.f, 7.f)};
  cv::Mat full;
  for (const int bytes : {64, 32, 16}) {
    auto kps = keypoints;
    const cv::Mat d = brief({{"descriptorSize", bytes}})->compute(make_frame(image), kps);
    REQUIRE(d.rows == 2);
    REQUIRE(d.cols == bytes);
    CHECK(d.type() == CV_8UC1);
    if (full.empty())
      full = d;
    else
      CHECK(cv::norm(d, full.colRange(0, bytes), cv::NORM_HAMMING) == 0.0);
  }
}

TEST_CASE("brief gives the same bits from 8-bit and 16-bit data of the same values") {
  // An 8-bit frame's raw16 holds the same values widened: the 8-bit path
  // smooths into 16-bit integers, the 16-bit path into float; both box sums
  // are exact, so every comparison and bit agrees, also in keypoint order
  // (the tests run top to bottom, the rows stay in keypoint order).
  const Frame frame = make_frame(testing::textured_image(cv::Size(320, 240), 4));
  std::vector<cv::KeyPoint> keypoints;
  for (int k = 0; k < 200; ++k)
    keypoints.emplace_back(cv::Point2f(static_cast<float>(30 + (k * 37) % 260), static_cast<float>(220 - (k * 53) % 190)),
                           7.f);
  auto keypoints16 = keypoints;
  const cv::Mat d8 = brief({{"depth", "8"}})->compute(frame, keypoints);
  const cv::Mat d16 = brief({{"depth", "16"}})->compute(frame, keypoints16);
  REQUIRE(d8.rows > 150);
  REQUIRE(d8.rows == d16.rows);
  CHECK(cv::norm(d8, d16, cv::NORM_HAMMING) == 0.0);
  for (std::size_t k = 0; k < keypoints.size(); ++k) CHECK(keypoints[k].pt == keypoints16[k].pt);
  // And the row of a keypoint does not depend on the others.
  std::vector<cv::KeyPoint> one{keypoints[17]};
  const cv::Mat single = brief()->compute(frame, one);
  CHECK(cv::norm(single, d8.row(17), cv::NORM_HAMMING) == 0.0);
}

TEST_CASE("brief errors are typed") {
  CHECK_THROWS_AS(brief({{"descriptorSize", 20}}), ConfigError);
  CHECK_THROWS_WITH(brief({{"descriptorSize", 20}}), Catch::Contains("descriptorSize") && Catch::Contains("16, 32, 64"));
  CHECK_THROWS_AS(brief({{"bytes", 32}}), ConfigError);
  CHECK_THROWS_AS(brief({{"depth", "12"}}), ConfigError);

  const auto descriptor = brief();
  std::vector<cv::KeyPoint> keypoints{cv::KeyPoint(50.f, 50.f, 7.f)};
  Frame empty;
  CHECK_THROWS_AS(descriptor->compute(empty, keypoints), ConfigError);

  Frame wrong_type;
  wrong_type.img8 = cv::Mat(100, 100, CV_16UC1, cv::Scalar(3));
  CHECK_THROWS_AS(descriptor->compute(wrong_type, keypoints), ConfigError);

  Frame only8;
  only8.img8 = cv::Mat(100, 100, CV_8UC1, cv::Scalar(3));
  CHECK_THROWS_AS(brief({{"depth", "16"}})->compute(only8, keypoints), ConfigError);

  Frame bad_mask = make_frame(cv::Mat(100, 100, CV_8UC1, cv::Scalar(3)));
  bad_mask.mask = cv::Mat(50, 50, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(descriptor->compute(bad_mask, keypoints), ConfigError);
}
