// The OpenCV features2d wrappers (extractors sift, orb, gftt, brisk;
// descriptors sift, brisk, and the existing orb) with the thesis settings of
// sec. 4.4.1 as their defaults: invariance to known warps (repeatability and
// matching score with the truth taken from the homography), rotation
// invariance where the method claims it, the mask, OpenCV's border behaviour
// with ORB's edgeThreshold = 1, and every bad input as a typed error.
//
// Thresholds: each was measured on textured_image(640x512, seed 1) with the
// hidden test case "[.measure]" (run: test_opencv_plugins "[.measure]"), and
// the assertion sits a margin below the measurement: about 0.8x the measured
// value, rounded down, so small numeric differences between OpenCV builds
// pass while a broken wrapper (wrong parameters, lost mask, wrong image,
// wrong norm) drops far below. The measured values are quoted next to each
// threshold.

#include <catch2/catch.hpp>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "features/features.h"
#include "features/plugins/common/sift_octave.h"
#include "core/registry.h"
#include "tests/feature_fixtures.h"

using namespace firebot;
using namespace firebot::testing;

namespace {

const cv::Size kSize(640, 512);

const cv::Mat& base_image() {
  static const cv::Mat image = textured_image(kSize, 1);
  return image;
}

// One known change of the image: B = change(A), with points mapped by H.
struct Change {
  std::string name;
  cv::Matx33d H;
  cv::Mat image;
};

cv::Mat blurred(const cv::Mat& image, double sigma) {
  cv::Mat out;
  cv::GaussianBlur(image, out, cv::Size(), sigma);
  return out;
}

// A small projective change: slight rotation/shear, a shift and perspective.
cv::Matx33d small_homography() { return {1.03, 0.04, -12.0, -0.03, 0.98, 9.0, 4.0e-5, -3.0e-5, 1.0}; }

const std::vector<Change>& changes() {
  static const std::vector<Change> all = [] {
    const cv::Mat& a = base_image();
    std::vector<Change> list;
    for (const auto& [name, degrees, scale] : std::vector<std::tuple<std::string, double, double>>{
             {"rotation 30", 30.0, 1.0}, {"rotation 90", 90.0, 1.0}, {"scale 0.5", 0.0, 0.5}, {"scale 2", 0.0, 2.0}}) {
      const cv::Matx33d H = rotation_scale_about_center(kSize, degrees, scale);
      list.push_back({name, H, warp(a, H)});
    }
    list.push_back({"blur 1.5", cv::Matx33d::eye(), blurred(a, 1.5)});
    list.push_back({"noise 8", cv::Matx33d::eye(), add_gaussian_noise(a, 8.0, 7)});
    list.push_back({"homography", small_homography(), warp(a, small_homography())});
    return list;
  }();
  return all;
}

const Change& change(const std::string& name) {
  for (const auto& c : changes())
    if (c.name == name) return c;
  FAIL("no change named " << name);
  throw;  // unreachable
}

std::vector<cv::KeyPoint> detect(const std::string& extractor, const cv::Mat& image, const Json& params = {}) {
  return Registry<Extractor>::instance().create(extractor, params)->detect(make_frame(image));
}

// Detections on the unchanged image are reused by every change (BRISK with
// the thesis threshold 1 finds ~14000 keypoints; detecting once saves time).
const std::vector<cv::KeyPoint>& base_keypoints(const std::string& extractor) {
  static std::map<std::string, std::vector<cv::KeyPoint>> cache;
  if (!cache.count(extractor)) cache[extractor] = detect(extractor, base_image());
  return cache[extractor];
}

double repeatability_of(const std::string& extractor, const Change& c, const cv::Matx33d& error = cv::Matx33d::eye()) {
  const auto b = detect(extractor, c.image);
  return repeatability(base_keypoints(extractor), b, error * c.H, kSize, 2.5, 0);
}

struct Pair {
  std::string extractor;
  Json extractor_params;
  std::string descriptor;
  std::string label() const { return extractor + (extractor_params.empty() ? "" : extractor_params.dump()) + "+" + descriptor; }
};

struct Described {
  Frame frame;
  FeatureSet set;
};

Described describe(const Pair& pair, const cv::Mat& image) {
  Described out;
  out.frame = make_frame(image);
  out.set.keypoints = Registry<Extractor>::instance().create(pair.extractor, pair.extractor_params)->detect(out.frame);
  const auto plugin = Registry<Descriptor>::instance().create(pair.descriptor);
  out.set.descriptors = plugin->compute(out.frame, out.set.keypoints);  // may drop keypoints
  out.set.norm = plugin->norm();
  REQUIRE(out.set.descriptors.rows == static_cast<int>(out.set.keypoints.size()));
  return out;
}

double matching_score_of(const Pair& pair, const Change& c) {
  static std::map<std::string, Described> base_cache;
  if (!base_cache.count(pair.label())) base_cache[pair.label()] = describe(pair, base_image());
  Described& a = base_cache[pair.label()];
  a.set.frame = &a.frame;
  Described b = describe(pair, c.image);
  b.set.frame = &b.frame;
  const auto matcher = Registry<Matcher>::instance().create("bruteforce", {{"crossCheck", true}});
  const auto matches = matcher->match(a.set, b.set);
  return matching_score(a.set.keypoints, b.set.keypoints, matches, c.H, kSize, 2.5);
}

// The extractor/descriptor pairs whose matching score is tested: each
// descriptor wrapper on the keypoints the thesis paired it with (SIFT row,
// ORB row, GFTT-BRISK row), and BRISK on its own keypoints with threshold 30:
// the thesis threshold 1 gives ~14000 keypoints, whose brute-force matching is
// too slow for a unit test and says nothing more about the descriptor.
const Pair kSiftSift{"sift", Json::object(), "sift"};
const Pair kOrbOrb{"orb", Json::object(), "orb"};
const Pair kGfttBrisk{"gftt", Json::object(), "brisk"};
const Pair kBriskBrisk{"brisk", Json{{"threshold", 30}}, "brisk"};
const std::vector<Pair> kPairs = {kSiftSift, kOrbOrb, kGfttBrisk, kBriskBrisk};

// A 6 px error added to the true homography: the repeatability it still gets
// is the chance level of "some keypoint within 2.5 px" for that detector's
// density.
const cv::Matx33d kWrongBy6px = translation(6.0, 0.0);

}  // namespace

TEST_CASE("measure repeatability and matching score of the OpenCV wrappers", "[.measure]") {
  std::cout << std::fixed << std::setprecision(3);
  for (const char* extractor : {"sift", "orb", "gftt", "brisk"}) {
    std::cout << extractor << " keypoints " << base_keypoints(extractor).size() << "\n";
    for (const auto& c : changes()) std::cout << "  repeatability " << c.name << " " << repeatability_of(extractor, c) << "\n";
    std::cout << "  chance level (homography off by 6 px) "
              << repeatability_of(extractor, change("homography"), kWrongBy6px) << "\n";
  }
  for (const auto& pair : kPairs)
    for (const auto& c : changes())
      std::cout << pair.label() << " matching score " << c.name << " " << matching_score_of(pair, c) << "\n";
}

namespace {

// Minimum values asserted per change, in the order of changes():
// rotation 30, rotation 90, scale 0.5, scale 2, blur 1.5, noise 8, homography.
// A negative entry means "not asserted" (the method does not claim it).
using Thresholds = std::vector<double>;

void check_repeatability(const std::string& extractor, const Thresholds& minimum) {
  REQUIRE(minimum.size() == changes().size());
  for (std::size_t i = 0; i < changes().size(); ++i) {
    const double measured = repeatability_of(extractor, changes()[i]);
    INFO(extractor << " repeatability under " << changes()[i].name << " = " << measured);
    if (minimum[i] >= 0.0) CHECK(measured >= minimum[i]);
  }
}

void check_matching_score(const Pair& pair, const Thresholds& minimum) {
  REQUIRE(minimum.size() == changes().size());
  for (std::size_t i = 0; i < changes().size(); ++i) {
    const double measured = matching_score_of(pair, changes()[i]);
    INFO(pair.label() << " matching score under " << changes()[i].name << " = " << measured);
    if (minimum[i] >= 0.0) CHECK(measured >= minimum[i]);
  }
}

}  // namespace

// Repeatability, 2.5 px tolerance. Measured (seed 1) in the comments:
// rot30, rot90, scale 0.5, scale 2, blur, noise, homography.
TEST_CASE("sift extractor repeatability under known warps", "[opencv][sift]") {
  // measured 0.610 0.799 0.831 0.636 0.547 0.311 0.678. sigma = 0.5 gives many
  // small, noise-driven blobs: noise (sigma 8) and blur hit SIFT hardest.
  check_repeatability("sift", {0.48, 0.64, 0.66, 0.50, 0.43, 0.24, 0.54});
}

TEST_CASE("orb extractor repeatability under known warps", "[opencv][orb]") {
  // measured 0.913 0.900 0.974 0.817 0.968 0.955 0.928
  check_repeatability("orb", {0.73, 0.72, 0.78, 0.65, 0.77, 0.76, 0.74});
}

TEST_CASE("gftt extractor repeatability under known warps", "[opencv][gftt]") {
  // measured 0.877 0.997 0.787 0.912 0.707 0.398 0.875. Single-scale corners:
  // scale 0.5 is still found because strong corners survive the halving.
  check_repeatability("gftt", {0.70, 0.80, 0.63, 0.73, 0.56, 0.32, 0.70});
}

TEST_CASE("brisk extractor repeatability under known warps", "[opencv][brisk]") {
  // measured 0.835 0.835 0.851 0.622 0.655 0.982 0.887. With threshold 1 BRISK
  // finds ~14000 keypoints, so the chance level is high (0.57, see the next
  // test case); the margin over chance is checked there.
  check_repeatability("brisk", {0.67, 0.67, 0.68, 0.50, 0.52, 0.78, 0.71});
}

TEST_CASE("every extractor repeats far above the chance level of its keypoint density", "[opencv]") {
  // Repeatability under the small homography minus the repeatability obtained
  // with the homography off by 6 px (chance of a keypoint within 2.5 px).
  // measured margins: sift 0.61, orb 0.65, gftt 0.73, brisk 0.32.
  const std::map<std::string, double> minimum_margin = {{"sift", 0.48}, {"orb", 0.52}, {"gftt", 0.58}, {"brisk", 0.25}};
  for (const auto& [extractor, minimum] : minimum_margin) {
    const double right = repeatability_of(extractor, change("homography"));
    const double chance = repeatability_of(extractor, change("homography"), kWrongBy6px);
    INFO(extractor << ": repeatability " << right << ", chance level " << chance);
    CHECK(right - chance >= minimum);
  }
}

// Matching score (correct cross-checked brute-force matches / visible
// keypoints), 2.5 px tolerance.
TEST_CASE("sift descriptor matching score and rotation invariance", "[opencv][sift]") {
  // measured 0.387 0.681 0.673 0.586 0.469 0.234 0.468 (rot30 is below rot90:
  // interpolation of a 30 deg warp blurs the tiny sigma-0.5 blobs).
  check_matching_score(kSiftSift, {0.30, 0.54, 0.53, 0.46, 0.37, 0.18, 0.37});
}

TEST_CASE("orb pipeline matching score and rotation invariance", "[opencv][orb]") {
  // orb extractor + orb descriptor (patchSize 50), the thesis "ORB" row.
  // measured 0.603 0.544 0.167 0.232 0.768 0.813 0.670. The scale changes are
  // weak: 0.5 and 2 are not levels of the 1.3 pyramid, and the 50 px
  // descriptor border drops many keypoints of the zoomed image.
  check_matching_score(kOrbOrb, {0.48, 0.43, 0.13, 0.18, 0.61, 0.65, 0.53});
}

TEST_CASE("brisk descriptor on gftt corners matching score and rotation invariance", "[opencv][brisk]") {
  // measured 0.761 0.956 0.008 0.010 0.403 0.205 0.792. GFTT corners have a
  // fixed size (blockSize = 3), so no scale invariance is claimed: scale
  // changes are not asserted. BRISK measures its own orientation: rotation
  // is matched well.
  check_matching_score(kGfttBrisk, {0.60, 0.76, -1.0, -1.0, 0.32, 0.16, 0.63});
}

TEST_CASE("brisk descriptor on brisk keypoints matching score and rotation invariance", "[opencv][brisk]") {
  // threshold 30 (see kBriskBrisk). measured 0.487 0.476 0.389 0.246 0.309 0.724 0.545
  check_matching_score(kBriskBrisk, {0.38, 0.38, 0.31, 0.19, 0.24, 0.57, 0.43});
}

// Masks, budgets and bad frames: tests/test_plugin_contracts.cpp, for every registered plugin.

TEST_CASE("gftt finds the four corners of a square computed by hand", "[opencv][gftt]") {
  // A white 100x80 square on black, corners at (200,150), (299,150), (200,229),
  // (299,229). Shi-Tomasi's min eigenvalue peaks at corners only (edges have
  // one zero eigenvalue), so with 3x3 suppression the strongest four are
  // within ~1.5 px of the true corners; size = blockSize = 3.
  cv::Mat image(kSize, CV_8UC1, cv::Scalar(0));
  cv::rectangle(image, cv::Rect(200, 150, 100, 80), cv::Scalar(255), cv::FILLED);
  const auto keypoints = Registry<Extractor>::instance().create("gftt", {{"maxCorners", 4}})->detect(make_frame(image));
  REQUIRE(keypoints.size() == 4);
  for (const cv::Point2f corner : {cv::Point2f(199.5f, 149.5f), cv::Point2f(299.5f, 149.5f), cv::Point2f(199.5f, 229.5f),
                                   cv::Point2f(299.5f, 229.5f)}) {
    double nearest = 1e9;
    for (const auto& kp : keypoints) nearest = std::min(nearest, static_cast<double>(cv::norm(kp.pt - corner)));
    INFO("corner " << corner << " nearest keypoint " << nearest << " px");
    CHECK(nearest <= 1.5);
  }
  for (const auto& kp : keypoints) CHECK(kp.size == Approx(3.0));
}

TEST_CASE("orb with edgeThreshold 1 measures orientation on mirrored pixels, never outside the image",
          "[opencv][orb]") {
  // The experiment behind the choice in features/plugins/extractors/orb.cpp. OpenCV
  // pads each pyramid level with BORDER_REFLECT_101; the orientation of a
  // level-0 keypoint near the border must therefore equal the one OpenCV
  // computes on an explicitly reflect-101 padded copy (where the patch lies
  // wholly inside real memory). Equal angles show where the pixels came from.
  const cv::Mat& image = base_image();
  const auto keypoints = Registry<Extractor>::instance().create("orb")->detect(make_frame(image));
  constexpr int kPad = 64;
  cv::Mat padded;
  cv::copyMakeBorder(image, padded, kPad, kPad, kPad, kPad, cv::BORDER_REFLECT_101);
  std::vector<cv::KeyPoint> on_padded;
  cv::ORB::create(100000, 1.3f, 1, 31, 0, 2, cv::ORB::FAST_SCORE, 31, 2)->detect(padded, on_padded);
  std::size_t near_border = 0, found = 0, same_angle = 0;
  float closest = 1e9f;
  for (const auto& kp : keypoints) {
    const float border = std::min({kp.pt.x, kp.pt.y, kSize.width - 1 - kp.pt.x, kSize.height - 1 - kp.pt.y});
    closest = std::min(closest, border);
    if (kp.octave != 0 || border >= 22.0f) continue;  // 22 = ceil(15 * sqrt 2): the rotated patch leaves the image
    ++near_border;
    for (const auto& other : on_padded)
      if (cv::norm(other.pt - (kp.pt + cv::Point2f(kPad, kPad))) < 0.01) {
        ++found;
        same_angle += std::abs(other.angle - kp.angle) < 0.01f ? 1 : 0;
        break;
      }
  }
  INFO(near_border << " level-0 keypoints within 22 px of the border, " << found << " found on the padded image, "
                   << same_angle << " with the same angle; closest to the border " << closest << " px");
  CHECK(near_border > 20);                  // edgeThreshold 1 does let keypoints close to the border
  CHECK(closest >= 3.0f);                   // FAST's circle of radius 3 keeps them 3 px inside
  CHECK(found >= near_border * 9 / 10);     // the same corners
  CHECK(same_angle == found);               // the same orientation: mirrored pixels, not stray memory
}

TEST_CASE("orb WTA_K is recorded but does not change the keypoints", "[opencv][orb]") {
  const Frame frame = make_frame(base_image());
  const auto with4 = Registry<Extractor>::instance().create("orb", {{"WTA_K", 4}})->detect(frame);
  const auto with2 = Registry<Extractor>::instance().create("orb", {{"WTA_K", 2}})->detect(frame);
  REQUIRE(with4.size() == with2.size());
  for (std::size_t i = 0; i < with4.size(); ++i) {
    CHECK(with4[i].pt == with2[i].pt);
    CHECK(with4[i].angle == with2[i].angle);
  }
  // FAST-score ties are kept: more than nFeatures, as in the thesis (1700-1800 for 1500).
  CHECK(with4.size() >= 1500);
}

TEST_CASE("brisk descriptor: only patternScale changes the descriptors", "[opencv][brisk]") {
  const Frame frame = make_frame(base_image());
  const auto corners = Registry<Extractor>::instance().create("gftt")->detect(frame);
  auto keypoints_a = corners, keypoints_b = corners, keypoints_c = corners;
  const cv::Mat a = Registry<Descriptor>::instance().create("brisk")->compute(frame, keypoints_a);
  const cv::Mat b =
      Registry<Descriptor>::instance().create("brisk", {{"threshold", 60}, {"octaves", 0}})->compute(frame, keypoints_b);
  const cv::Mat c = Registry<Descriptor>::instance().create("brisk", {{"patternScale", 2.0}})->compute(frame, keypoints_c);
  REQUIRE(a.rows > 1000);
  CHECK(a.cols == 64);
  CHECK(a.type() == CV_8UC1);
  REQUIRE(a.size() == b.size());
  CHECK(cv::norm(a, b, cv::NORM_HAMMING) == 0.0);
  CHECK(c.rows < a.rows);  // a larger pattern fits in fewer places
}

TEST_CASE("sift descriptor on sift keypoints matches OpenCV's detect-and-compute with the thesis settings",
          "[opencv][sift]") {
  // The two plugins split one OpenCV call. The extractor turns OpenCV's
  // packed octave code into a plain level and the descriptor recovers the
  // code from the size (features/plugins/common/sift_octave.h). Measured: identical
  // to cv::SIFT::compute on OpenCV's own keypoints, but OpenCV's
  // compute-on-given-keypoints path differs from its detectAndCompute by
  // 5.8 % (relative L2 over all rows), an OpenCV property (it rebuilds the
  // pyramid with a different octave count). Asserted: exact equality with
  // compute, relative difference < 0.10 to detectAndCompute.
  const Frame frame = make_frame(base_image());
  auto keypoints = Registry<Extractor>::instance().create("sift")->detect(frame);
  const cv::Mat ours = Registry<Descriptor>::instance().create("sift")->compute(frame, keypoints);
  const auto sift = cv::SIFT::create(2500, 3, 0.01, 3.0, 0.5);
  std::vector<cv::KeyPoint> computed_keypoints, reference_keypoints;
  sift->detect(base_image(), computed_keypoints);
  REQUIRE(computed_keypoints.size() == keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    CHECK(keypoints[i].pt == computed_keypoints[i].pt);
    CHECK(keypoints[i].octave == sift::level_from_packed(computed_keypoints[i].octave, 3));
  }
  cv::Mat computed, reference;
  sift->compute(base_image(), computed_keypoints, computed);
  sift->detectAndCompute(base_image(), cv::noArray(), reference_keypoints, reference);
  REQUIRE(ours.size() == reference.size());
  REQUIRE(ours.size() == computed.size());
  CHECK(ours.type() == CV_32FC1);
  CHECK(ours.cols == 128);
  CHECK(cv::norm(ours, computed, cv::NORM_INF) == 0.0);
  const double relative = cv::norm(ours, reference) / cv::norm(reference);
  INFO("relative L2 difference to detectAndCompute " << relative);
  CHECK(relative < 0.10);
}

TEST_CASE("descriptors report their norm and keep their shape for no keypoints", "[opencv]") {
  const Frame frame = make_frame(base_image());
  const auto& registry = Registry<Descriptor>::instance();
  std::vector<cv::KeyPoint> none;
  CHECK(registry.create("sift")->norm() == DescriptorNorm::L2);
  CHECK(registry.create("brisk")->norm() == DescriptorNorm::Hamming);
  const cv::Mat sift = registry.create("sift")->compute(frame, none);
  CHECK(sift.rows == 0);
  CHECK(sift.cols == 128);
  CHECK(sift.type() == CV_32FC1);
  const cv::Mat brisk = registry.create("brisk")->compute(frame, none);
  CHECK(brisk.rows == 0);
  CHECK(brisk.cols == 64);
  CHECK(brisk.type() == CV_8UC1);
}

TEST_CASE("defaults are the thesis settings of sec. 4.4.1", "[opencv]") {
  const auto& extractors = Registry<Extractor>::instance();
  const Json sift = extractors.resolve("sift", {});
  CHECK(sift == Json{{"nFeatures", 2500}, {"nOctaveLayers", 3}, {"contrastThreshold", 0.01}, {"edgeThreshold", 3.0},
                     {"sigma", 0.5}});
  const Json orb = extractors.resolve("orb", {});
  CHECK(orb == Json{{"nFeatures", 1500}, {"scaleFactor", 1.3}, {"nlevels", 8}, {"edgeThreshold", 1}, {"firstLevel", 0},
                    {"WTA_K", 4}, {"scoreType", "FAST"}, {"patchSize", 31}, {"fastThreshold", 2}});
  const Json gftt = extractors.resolve("gftt", {});
  CHECK(gftt == Json{{"maxCorners", 1500}, {"qualityLevel", 0.0005}, {"minDistance", 0.25}, {"blockSize", 3},
                     {"useHarrisDetector", false}, {"k", 0.001}});
  const Json brisk = Json{{"threshold", 1}, {"octaves", 3}, {"patternScale", 1.0}};
  CHECK(extractors.resolve("brisk", {}) == brisk);
  CHECK(Registry<Descriptor>::instance().resolve("brisk", {}) == brisk);
  // The thesis writes thresholds as floats: 1.0 and 2.0 are accepted as ints.
  CHECK(Registry<Descriptor>::instance().resolve("brisk", {{"threshold", 1.0}})["threshold"] == 1);
  CHECK(extractors.resolve("orb", {{"fastThreshold", 2.0}})["fastThreshold"] == 2);
}

TEST_CASE("bad parameters of the OpenCV wrappers are typed errors", "[opencv]") {
  // Bad frames and unknown parameters: tests/test_plugin_contracts.cpp, for every plugin.
  // Ill-typed and out-of-range values, and combinations OpenCV would assert on.
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("sift", {{"nFeatures", "many"}}), ConfigError);
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("orb", {{"scaleFactor", 1.0}}), ConfigError);
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("orb", {{"scoreType", "BEST"}}), ConfigError);
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("orb", {{"nlevels", 2}, {"firstLevel", 2}}), ConfigError);
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("gftt", {{"qualityLevel", 0.0}}), ConfigError);
  CHECK_THROWS_AS(Registry<Extractor>::instance().create("brisk", {{"threshold", 1.5}}), ConfigError);
  CHECK_THROWS_AS(Registry<Descriptor>::instance().create("brisk", {{"patternScale", -1.0}}), ConfigError);
}

TEST_CASE("sift descriptor ignores the octave field and picks the level from the size", "[opencv][sift]") {
  // Descriptors never read KeyPoint::octave (features/features.h): a code
  // that OpenCV would assert on (octave -56) and a plain level give the
  // same descriptor as the right code, and the caller's octave comes back.
  const Frame frame = make_frame(base_image());
  const auto descriptor = Registry<Descriptor>::instance().create("sift");
  std::vector<cv::KeyPoint> foreign = {cv::KeyPoint(320.f, 256.f, 12.f, -1.f, 0.f, 200)};
  std::vector<cv::KeyPoint> plain = {cv::KeyPoint(320.f, 256.f, 12.f, -1.f, 0.f, 3)};
  const cv::Mat a = descriptor->compute(frame, foreign), b = descriptor->compute(frame, plain);
  REQUIRE(a.rows == 1);
  CHECK(cv::norm(a, b, cv::NORM_INF) == 0.0);
  CHECK(foreign[0].octave == 200);
  // By hand: size 12 px, sigma 0.5, 3 layers: log2(12 / 1) = 3.585, 3 x 3.585
  // = 10.75 -> 11 = 3 o + l with l in 1..3: octave 3, layer 2.
  CHECK(sift::packed_from_size(12.f, 0.5, 3, frame.img8.size()) == (3 | 2 << 8));
  CHECK(sift::level_from_packed(3 | 2 << 8, 3) == 13);  // 3 (3 + 1) + 2 - 1
}
