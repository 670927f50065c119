// Gradient-based features (thesis sec. 4.2) and the NCC template tracker
// (sec. 4.2, 5.3.1): the formulas on hand-computed cases, the selection rules,
// determinism, tracking accuracy on rectified pairs of known disparity, errors.

#include <catch2/catch.hpp>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/gradient_common.h"
#include "features/plugins/common/ncc.h"
#include "tests/feature_fixtures.h"

using namespace firebot;
using namespace firebot::testing;

namespace {

cv::Mat patch(std::initializer_list<float> values, int rows, int cols) {
  cv::Mat m(rows, cols, CV_32FC1);
  std::copy(values.begin(), values.end(), m.begin<float>());
  return m;
}

std::unique_ptr<Extractor> extractor(const std::string& name, const Json& params = Json::object()) {
  return Registry<Extractor>::instance().create(name, params);
}

// right(x, y) = left(x + d, y): a rectified pair with disparity d (any depth),
// linear interpolation for fractional d, the uncovered strip replicated.
cv::Mat shifted_left_by(const cv::Mat& image, double d) {
  const cv::Matx23d m(1, 0, d, 0, 1, 0);
  cv::Mat out;
  cv::warpAffine(image, out, m, image.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  return out;
}

struct TrackingResult {
  std::size_t keypoints = 0, tracked = 0, within_half_pixel = 0;
  std::size_t disparity_within_half_pixel = 0;  // |x error| only
};

TrackingResult track_shifted_pair(const cv::Mat& image, double d, const NccParams& params, const std::string& extractor_name) {
  const Frame left = make_frame(image);
  const Frame right = make_frame(shifted_left_by(image, d));
  const auto keypoints = extractor(extractor_name)->detect(left);
  const auto tracked = track_ncc(left, keypoints, right, params);
  TrackingResult result;
  result.keypoints = keypoints.size();
  result.tracked = tracked.size();
  for (const auto& t : tracked) {
    const cv::Point2f truth = keypoints[static_cast<std::size_t>(t.index)].pt - cv::Point2f(static_cast<float>(d), 0.0f);
    if (cv::norm(t.position - truth) <= 0.5) ++result.within_half_pixel;
    if (std::abs(t.position.x - truth.x) <= 0.5) ++result.disparity_within_half_pixel;
  }
  return result;
}

}  // namespace

TEST_CASE("NCC of tiny patches computed by hand") {
  const cv::Mat a = patch({1, 2, 3, 4}, 2, 2);
  SECTION("identical patches correlate to 1") { CHECK(ncc(a, a) == Approx(1.0)); }
  SECTION("a negated patch correlates to -1") { CHECK(ncc(a, -a) == Approx(-1.0)); }
  SECTION("an affine intensity change b = 3 a + 7 correlates to 1") {
    const cv::Mat b = a * 3.0 + 7.0;
    CHECK(ncc(a, b) == Approx(1.0));
  }
  SECTION("two middle values swapped: 4 / 5") {
    // centred a = (-1.5, -0.5, 0.5, 1.5), centred b = (-1.5, 0.5, -0.5, 1.5):
    // cross = 2.25 - 0.25 - 0.25 + 2.25 = 4, both norms^2 = 5, NCC = 4 / 5.
    CHECK(ncc(a, patch({1, 3, 2, 4}, 2, 2)) == Approx(0.8));
  }
  SECTION("a flat patch gives 0, not a division by zero") { CHECK(ncc(a, patch({5, 5, 5, 5}, 2, 2)) == 0.0); }
  SECTION("patches of different size are an error") {
    CHECK_THROWS_AS(ncc(a, patch({1, 2, 3}, 1, 3)), ConfigError);
  }
}

TEST_CASE("Sobel amplitude of a vertical step computed by hand") {
  // Step 0 -> 100 between columns 4 and 5: Sobel x = (I(x+1) - I(x-1)) * (1 + 2 + 1)
  // = 400 on columns 4 and 5, 0 elsewhere; no vertical derivative.
  cv::Mat image(10, 10, CV_8UC1, cv::Scalar(0));
  image(cv::Rect(5, 0, 5, 10)).setTo(100);
  const cv::Mat g = gradient_magnitude(image);
  CHECK(g.at<float>(5, 4) == Approx(400.0f));
  CHECK(g.at<float>(5, 5) == Approx(400.0f));
  CHECK(g.at<float>(5, 3) == 0.0f);
  CHECK(g.at<float>(5, 6) == 0.0f);
  // The 16-bit path gives the same numbers on the same values.
  cv::Mat image16;
  image.convertTo(image16, CV_16UC1);
  CHECK(gradient_magnitude(image16).at<float>(0, 4) == Approx(400.0f));
}

TEST_CASE("Per-block threshold is globalOffset plus the block median") {
  // 4x4 amplitudes in 2x2 blocks:
  //   block (0,0) = {1, 2, 5, 10}  median (2 + 5) / 2 = 3.5
  //   block (0,1) = {4, 4, 4, 8}   median 4
  //   block (1,0) = {0, 0, 0, 0}   median 0
  //   block (1,1) = {9, 1, 3, 7}   median (3 + 7) / 2 = 5
  const cv::Mat m = patch({1, 2, 4, 4,   //
                           5, 10, 4, 8,  //
                           0, 0, 9, 1,   //
                           0, 0, 3, 7},
                          4, 4);
  const cv::Mat t = block_thresholds(m, cv::Mat(), 2, 10.0);
  REQUIRE(t.size() == cv::Size(2, 2));
  CHECK(t.at<double>(0, 0) == Approx(13.5));
  CHECK(t.at<double>(0, 1) == Approx(14.0));
  CHECK(t.at<double>(1, 0) == Approx(10.0));
  CHECK(t.at<double>(1, 1) == Approx(15.0));

  SECTION("masked pixels do not enter the median") {
    cv::Mat mask(4, 4, CV_8UC1, cv::Scalar(255));
    mask.at<std::uint8_t>(1, 1) = 0;  // drop the 10: {1, 2, 5} -> median 2
    mask(cv::Rect(0, 2, 2, 2)).setTo(0);  // block (1,0) fully masked: no threshold
    const cv::Mat tm = block_thresholds(m, mask, 2, 10.0);
    CHECK(tm.at<double>(0, 0) == Approx(12.0));
    CHECK(std::isinf(tm.at<double>(1, 0)));
  }
  SECTION("the last row and column of blocks may be partial") {
    // 3x3 with blockSize 2: blocks (0,1), (1,0) have two pixels, (1,1) one.
    const cv::Mat crop = m(cv::Rect(0, 0, 3, 3)).clone();  // rows {1,2,4},{5,10,4},{0,0,9}
    const cv::Mat tc = block_thresholds(crop, cv::Mat(), 2, 0.0);
    REQUIRE(tc.size() == cv::Size(2, 2));
    CHECK(tc.at<double>(0, 1) == Approx(4.0));  // {4, 4}
    CHECK(tc.at<double>(1, 0) == Approx(0.0));  // {0, 0}
    CHECK(tc.at<double>(1, 1) == Approx(9.0));  // {9}
  }
}

TEST_CASE("Candidates are strictly above the threshold, block maximum first, discs respected") {
  // One 32x32 block of zeros with a 9x9 plateau of 10 and its centre 20:
  // median 0, threshold 1, the 81 plateau pixels are candidates. With
  // minDistance 15 only one feature fits in the plateau, and it must be the
  // block maximum whatever the seed.
  cv::Mat m(32, 32, CV_32FC1, cv::Scalar(0));
  m(cv::Rect(10, 10, 9, 9)).setTo(10);
  m.at<float>(14, 14) = 20;
  for (std::uint32_t seed : {0u, 1u, 2u, 3u, 4u}) {
    GradientFeatureParams p;
    p.global_offset = 1.0;
    p.seed = seed;
    const auto kps = select_gradient_features(m, cv::Mat(), p);
    REQUIRE(kps.size() == 1);
    CHECK(kps[0].pt == cv::Point2f(14, 14));
    CHECK(kps[0].response == 20.0f);
  }
  SECTION("an amplitude equal to the threshold is not a candidate") {
    GradientFeatureParams p;
    p.global_offset = 20.0;  // threshold = 0 + 20: the maximum itself is not above it
    CHECK(select_gradient_features(m, cv::Mat(), p).empty());
  }
  SECTION("with minDistance 0 every candidate is a feature") {
    GradientFeatureParams p;
    p.global_offset = 1.0;
    p.min_distance = 0.0;
    CHECK(select_gradient_features(m, cv::Mat(), p).size() == 81);
  }
  SECTION("discs reach across block borders") {
    // Two blocks side by side, each with a single candidate, 4 px apart across the border.
    cv::Mat two(32, 64, CV_32FC1, cv::Scalar(0));
    two.at<float>(16, 30) = 50;
    two.at<float>(16, 34) = 40;
    GradientFeatureParams p;
    p.global_offset = 1.0;
    const auto kps = select_gradient_features(two, cv::Mat(), p);
    REQUIRE(kps.size() == 1);
    CHECK(kps[0].pt == cv::Point2f(30, 16));  // the stronger block maximum wins
  }
}

TEST_CASE("Gradient features keep minDistance and are deterministic for a seed") {
  for (const char* name : {"gradient8", "gradient16"}) {
    CAPTURE(name);
    // 16-bit features on thermal-like raw counts, where globalOffset 1000 is meant for.
    const Frame frame = make_frame(std::string(name) == "gradient8" ? textured_image(cv::Size(640, 512), 4)
                                                                     : textured_image16(cv::Size(640, 512), 4));
    const auto a = extractor(name)->detect(frame);
    REQUIRE(a.size() > 200);
    double closest = 1e9;
    for (std::size_t i = 0; i < a.size(); ++i)
      for (std::size_t j = i + 1; j < a.size(); ++j) closest = std::min(closest, cv::norm(a[i].pt - a[j].pt));
    CHECK(closest >= 15.0);
    const auto b = extractor(name)->detect(frame);
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i].pt == b[i].pt);
    const auto c = extractor(name, {{"seed", 7}})->detect(frame);
    std::size_t same = 0;
    for (std::size_t i = 0; i < std::min(a.size(), c.size()); ++i) same += a[i].pt == c[i].pt ? 1 : 0;
    CHECK(same < a.size());  // another seed, another order of the non-maximum candidates
  }
}

TEST_CASE("Gradient extractors register with the thesis settings") {
  const auto p8 = Registry<Extractor>::instance().resolve("gradient8", Json::object());
  const auto p16 = Registry<Extractor>::instance().resolve("gradient16", Json::object());
  CHECK(p8["globalOffset"] == Approx(15.0));
  CHECK(p16["globalOffset"] == Approx(1000.0));
  CHECK(p8["minDistance"] == Approx(15.0));
  CHECK(p8["blockSize"] == 32);
  CHECK(p8["seed"] == 0);
  CHECK(extractor("gradient8")->input_depth() == InputDepth::Bits8);
  CHECK(extractor("gradient16")->input_depth() == InputDepth::Bits16);
}

TEST_CASE("Gradient features honour the mask") {
  Frame frame = make_frame(textured_image(cv::Size(320, 256), 9));
  frame.mask = cv::Mat(frame.img8.size(), CV_8UC1, cv::Scalar(255));
  frame.mask(cv::Rect(0, 0, 320, 128)).setTo(0);
  const auto kps = extractor("gradient8")->detect(frame);
  REQUIRE_FALSE(kps.empty());
  for (const auto& k : kps) CHECK(k.pt.y >= 128.0f);
}

TEST_CASE("Gradient extractors and the NCC tracker reject bad input") {
  Frame empty;
  CHECK_THROWS_AS(extractor("gradient8")->detect(empty), ConfigError);
  CHECK_THROWS_AS(extractor("gradient16")->detect(empty), ConfigError);
  Frame wrong_depth;
  wrong_depth.img8 = cv::Mat(64, 64, CV_16UC1, cv::Scalar(0));
  wrong_depth.raw16 = cv::Mat(64, 64, CV_8UC1, cv::Scalar(0));
  CHECK_THROWS_AS(extractor("gradient8")->detect(wrong_depth), ConfigError);
  CHECK_THROWS_AS(extractor("gradient16")->detect(wrong_depth), ConfigError);
  Frame bad_mask = make_frame(textured_image(cv::Size(64, 64), 1));
  bad_mask.mask = cv::Mat(10, 10, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(extractor("gradient8")->detect(bad_mask), ConfigError);
  CHECK_THROWS_AS(extractor("gradient8", {{"globalOfset", 3}}), ConfigError);
  CHECK_THROWS_AS(extractor("gradient8", {{"minDistance", "far"}}), ConfigError);
  CHECK_THROWS_AS(extractor("gradient16", {{"blockSize", 0}}), ConfigError);

  const auto& matchers = Registry<Matcher>::instance();
  CHECK_THROWS_AS(matchers.create("ncc", {{"depth", "12"}}), ConfigError);
  CHECK_THROWS_AS(matchers.create("ncc", {{"templateSize", 10}}), ConfigError);
  CHECK_THROWS_AS(matchers.create("ncc", {{"window", 3}}), ConfigError);
  const Frame good = make_frame(textured_image(cv::Size(64, 64), 1));
  NccParams p16;
  p16.depth = InputDepth::Bits16;
  CHECK_THROWS_AS(track_ncc(good, {cv::KeyPoint(30, 30, 11)}, wrong_depth, p16), ConfigError);
  CHECK_THROWS_AS(track_ncc(good, {cv::KeyPoint(30, 30, 11)}, empty, NccParams{}), ConfigError);
  // No frame in the feature sets: the tracker cannot read images.
  FeatureSet left, right;
  left.keypoints = {cv::KeyPoint(30, 30, 11)};
  CHECK_THROWS_AS(matchers.create("ncc")->match(left, right), ConfigError);
}

TEST_CASE("Gradient + NCC tracker: tracked positions on a rectified pair of known disparity") {
  NccParams params;  // thesis: 11x11 template, 15x15 window at the same position, NCC >= 0.7
  SECTION("8-bit, d = 5 px (inside the thesis window)") {
    params.depth = InputDepth::Bits8;
    const auto r = track_shifted_pair(textured_image(cv::Size(640, 512), 11), 5.0, params, "gradient8");
    WARN("8-bit d=5: " << r.keypoints << " keypoints, " << r.tracked << " tracked, " << r.within_half_pixel
                       << " within 0.5 px");
    CHECK(r.tracked >= 0.8 * static_cast<double>(r.keypoints));
    CHECK(r.within_half_pixel >= 0.9 * static_cast<double>(r.tracked));
  }
  SECTION("16-bit, d = 6 px") {
    params.depth = InputDepth::Bits16;
    const auto r = track_shifted_pair(textured_image16(cv::Size(640, 512), 12), 6.0, params, "gradient16");
    WARN("16-bit d=6: " << r.keypoints << " keypoints, " << r.tracked << " tracked, " << r.within_half_pixel
                        << " within 0.5 px");
    CHECK(r.tracked >= 0.8 * static_cast<double>(r.keypoints));
    CHECK(r.within_half_pixel >= 0.9 * static_cast<double>(r.tracked));
  }
  SECTION("fractional d = 4.5 px: the disparity is recovered by the sub-pixel fit") {
    // Gradient features are edge pixels: along an edge the NCC peak is flat
    // (aperture problem), so once the right image is resampled (d = 4.5) the
    // row of the peak wanders; the disparity across the edge stays accurate.
    const auto r = track_shifted_pair(textured_image(cv::Size(640, 512), 13), 4.5, params, "gradient8");
    WARN("8-bit d=4.5: " << r.keypoints << " keypoints, " << r.tracked << " tracked, " << r.within_half_pixel
                         << " within 0.5 px, " << r.disparity_within_half_pixel << " with |x error| <= 0.5 px");
    CHECK(r.disparity_within_half_pixel >= 0.9 * static_cast<double>(r.tracked));
    CHECK(r.within_half_pixel >= 0.8 * static_cast<double>(r.tracked));
  }
  SECTION("d = 20 px needs maxDisparity") {
    const cv::Mat image = textured_image(cv::Size(640, 512), 14);
    const auto thesis = track_shifted_pair(image, 20.0, params, "gradient8");
    params.max_disparity = 24;
    const auto wide = track_shifted_pair(image, 20.0, params, "gradient8");
    WARN("8-bit d=20: thesis window " << thesis.within_half_pixel << " correct of " << thesis.keypoints
                                      << ", maxDisparity 24: " << wide.within_half_pixel << " correct, " << wide.tracked
                                      << " tracked");
    CHECK(thesis.within_half_pixel < 0.1 * static_cast<double>(thesis.keypoints));
    CHECK(wide.tracked >= 0.8 * static_cast<double>(wide.keypoints));
    CHECK(wide.within_half_pixel >= 0.9 * static_cast<double>(wide.tracked));
  }
}

TEST_CASE("The tracker's score is the NCC of the gradient patches at its peak") {
  // The tracker sums windows with integral images; its scores must equal the
  // direct formula of ncc() on the same 11x11 Sobel amplitude patches.
  const cv::Mat image = textured_image16(cv::Size(320, 256), 16);
  const Frame left = make_frame(image);
  const Frame right = make_frame(shifted_left_by(image, 3.0));
  NccParams params;
  params.depth = InputDepth::Bits16;
  const auto keypoints = extractor("gradient16")->detect(left);
  const auto tracked = track_ncc(left, keypoints, right, params);
  REQUIRE(tracked.size() > 50);
  const cv::Mat gl = gradient_magnitude(left.raw16), gr = gradient_magnitude(right.raw16);
  for (const auto& t : tracked) {
    const cv::Point c(cvRound(keypoints[static_cast<std::size_t>(t.index)].pt.x),
                      cvRound(keypoints[static_cast<std::size_t>(t.index)].pt.y));
    const double direct = ncc(gl(cv::Rect(c.x - 5, c.y - 5, 11, 11)), gr(cv::Rect(t.peak.x - 5, t.peak.y - 5, 11, 11)));
    REQUIRE(t.score == Approx(direct).margin(1e-4));
    REQUIRE(t.score >= 0.7);
  }
}

TEST_CASE("NCC matcher reports tracked points against the given right keypoints") {
  const cv::Mat image = textured_image(cv::Size(640, 512), 15);
  const Frame left_frame = make_frame(image);
  const Frame right_frame = make_frame(shifted_left_by(image, 5.0));
  FeatureSet left, right;
  left.frame = &left_frame;
  right.frame = &right_frame;
  left.keypoints = extractor("gradient8")->detect(left_frame);
  REQUIRE(left.keypoints.size() > 100);
  // Right keypoints at the true positions, in reverse order, so trainIdx != queryIdx.
  for (auto it = left.keypoints.rbegin(); it != left.keypoints.rend(); ++it)
    right.keypoints.emplace_back(it->pt - cv::Point2f(5.0f, 0.0f), it->size);
  const auto matcher = Registry<Matcher>::instance().create("ncc");
  const auto matches = matcher->match(left, right);
  CHECK(matches.size() >= 0.8 * static_cast<double>(left.keypoints.size()));
  std::size_t correct = 0;
  for (const auto& m : matches)
    correct += m.trainIdx == static_cast<int>(left.keypoints.size()) - 1 - m.queryIdx ? 1 : 0;
  CHECK(correct >= 0.95 * static_cast<double>(matches.size()));
  for (const auto& m : matches) CHECK(m.distance <= 0.3f + 1e-6f);  // 1 - NCC with NCC >= 0.7

  SECTION("no right keypoints: nothing to point at") {
    right.keypoints.clear();
    CHECK(matcher->match(left, right).empty());
  }
}
