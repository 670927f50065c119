// Our SURF (features/plugins/common/surf_core.h, extractor and descriptor "surf"):
// hand-computed integral image and 9x9 box filters, the scale of a Gaussian
// blob, rotation invariance (and its absence with upright), repeatability,
// agreement with OpenCV-contrib 4.6's SURF, 16-bit vs 8-bit, typed errors.

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "features/plugins/common/surf_core.h"
#include "tests/feature_fixtures.h"
#include "tests/reference_data.h"

using namespace firebot;
using namespace firebot::testing;

namespace {

const cv::Size kSize(640, 512);

std::unique_ptr<Extractor> surf_extractor(const Json& params = Json::object()) {
  return Registry<Extractor>::instance().create("surf", params);
}
std::unique_ptr<Descriptor> surf_descriptor(const Json& params = Json::object()) {
  return Registry<Descriptor>::instance().create("surf", params);
}

FeatureSet describe_frame(const Frame& frame, const Json& extractor_params, const Json& descriptor_params) {
  FeatureSet set;
  set.frame = &frame;
  set.keypoints = surf_extractor(extractor_params)->detect(frame);
  set.descriptors = surf_descriptor(descriptor_params)->compute(frame, set.keypoints);
  set.norm = DescriptorNorm::L2;
  return set;
}

std::vector<cv::DMatch> cross_checked(const FeatureSet& a, const FeatureSet& b) {
  return Registry<Matcher>::instance().create("bruteforce", {{"crossCheck", true}})->match(a, b);
}

// A bright Gaussian blob of standard deviation sigma in the centre of an
// otherwise black square image.
cv::Mat gaussian_blob(int side, double sigma, double amplitude) {
  cv::Mat image(side, side, CV_8UC1);
  const double c = (side - 1) / 2.0;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x) {
      const double r2 = (x - c) * (x - c) + (y - c) * (y - c);
      image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(amplitude * std::exp(-r2 / (2 * sigma * sigma)));
    }
  return image;
}

double angle_difference_deg(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

// Rows of a CSV file of numbers, the header line skipped when `header`.
std::vector<std::vector<double>> read_csv(const std::filesystem::path& path, bool header) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  if (header) std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<double> row;
    std::stringstream fields(line);
    std::string field;
    while (std::getline(fields, field, ',')) row.push_back(std::stod(field));
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

TEST_CASE("surf integral image sums boxes as computed by hand", "[surf]") {
  // 1  2  3  4
  // 5  6  7  8
  // 9 10 11 12
  // 13 14 15 16
  cv::Mat image(4, 4, CV_8UC1);
  for (int k = 0; k < 16; ++k) image.at<std::uint8_t>(k / 4, k % 4) = static_cast<std::uint8_t>(k + 1);
  const surf::IntegralImage integral(image);
  CHECK(integral.box_sum(0, 0, 4, 4) == 136.0);
  CHECK(integral.box_sum(1, 1, 3, 3) == 6 + 7 + 10 + 11);
  CHECK(integral.box_sum(2, 0, 3, 4) == 3 + 7 + 11 + 15);
  int area = 0;
  CHECK(integral.clipped_box_sum(-1, -1, 2, 2, area) == 1 + 2 + 5 + 6);
  CHECK(area == 4);
  CHECK(integral.clipped_box_sum(5, 0, 7, 2, area) == 0.0);
  CHECK(area == 0);

  // 16-bit: sums of large values do not overflow, unit converts to 0..255.
  cv::Mat image16(300, 300, CV_16UC1, cv::Scalar(65535));
  const surf::IntegralImage integral16(image16);
  CHECK(integral16.box_sum(0, 0, 300, 300) == 300.0 * 300.0 * 65535.0);
  CHECK(integral16.unit() == Approx(255.0 / 65535.0));
}

TEST_CASE("surf 9x9 box filters on hand-made patterns", "[surf]") {
  // A 9x9 image with 100 in its top-left 4x4 quadrant (x < 4, y < 4).
  // Dxy: only the top-left lobe [1,4)x[1,4) is lit, all 100 -> +100.
  // Dxx: left lobe [0,3)x[2,7): 6 of 15 pixels lit -> mean 40; centre lobe
  //      [3,6)x[2,7): 2 of 15 -> mean 40/3; right lobe dark.
  //      40 - 2 * 40/3 = 40/3. Dyy is the same by symmetry.
  cv::Mat quadrant(9, 9, CV_8UC1, cv::Scalar(0));
  quadrant(cv::Rect(0, 0, 4, 4)).setTo(100);
  const surf::BoxHessian h = surf::box_hessian(surf::IntegralImage(quadrant), 0, 0, 9);
  CHECK(h.dxy == Approx(100.0));
  CHECK(h.dxx == Approx(40.0 / 3.0));
  CHECK(h.dyy == Approx(40.0 / 3.0));
  CHECK(surf::hessian_determinant(h) == Approx(1600.0 / 9.0 - 0.81 * 10000.0));

  // A bright vertical bar on columns 3..5: Dxx = 0 - 2*100 + 0 = -200;
  // each Dyy lobe (columns 2..6) has 3 of 5 columns lit: 60 - 120 + 60 = 0;
  // Dxy: every lobe has one lit column of three: +1/3 - 1/3 - 1/3 + 1/3 = 0.
  cv::Mat bar(9, 9, CV_8UC1, cv::Scalar(0));
  bar.colRange(3, 6).setTo(100);
  const surf::BoxHessian b = surf::box_hessian(surf::IntegralImage(bar), 0, 0, 9);
  CHECK(b.dxx == Approx(-200.0));
  CHECK(b.dyy == Approx(0.0).margin(1e-9));
  CHECK(b.dxy == Approx(0.0).margin(1e-9));

  // The same pattern as 16-bit counts (x 257 maps 255 to 65535) gives the
  // same response in 0..255 units.
  cv::Mat quadrant16;
  quadrant.convertTo(quadrant16, CV_16UC1, 257.0);
  const surf::BoxHessian h16 = surf::box_hessian(surf::IntegralImage(quadrant16), 0, 0, 9);
  CHECK(h16.dxy == Approx(h.dxy));
  CHECK(h16.dxx == Approx(h.dxx));

  // Haar wavelets of side 4 on a step from 0 to 100 between columns 1 and 2:
  // dx = mean(right half) - mean(left half) = 100, dy = 0.
  cv::Mat step(4, 4, CV_8UC1, cv::Scalar(0));
  step.colRange(2, 4).setTo(100);
  const surf::HaarResponse r = surf::haar_clipped(surf::IntegralImage(step), 0, 0, 4);
  CHECK(r.dx == Approx(100.0));
  CHECK(r.dy == Approx(0.0).margin(1e-12));
}

// Which filter size answers a Gaussian blob most strongly?
// Continuous theory: for a blob exp(-r^2 / 2 sigma_b^2) smoothed by a Gaussian
// of sigma_f, Lxx(0) = -sigma_b^2 / (sigma_b^2 + sigma_f^2)^2, so the
// scale-normalised det sigma_f^4 Lxx Lyy = sigma_b^4 sigma_f^4 /
// (sigma_b^2 + sigma_f^2)^4, maximal at sigma_f = sigma_b (the derivative of
// u^2 / (sigma_b^2 + u)^4 in u = sigma_f^2 vanishes at u = sigma_b^2).
// Which sigma_f does the box filter of side L stand for? Dxx is a second
// difference at spacing h = L/3 of box means of width h (x) and height 2h
// (y). A second difference at spacing h smooths like a triangle of variance
// h^2/6, the box adds h^2/12: sigma_x^2 = h^2/4, sigma_x = L/6; in y the box
// alone: sigma_y^2 = (2h)^2/12, sigma_y = L/5.2. Their geometric mean is
// sigma_f = L/5.58, and the normalisation (box means, i.e. h^2 = L^2/9 times
// the derivative) scales with sigma_f^2 like the theory's, so the peak lies
// at L = 5.58 sigma_b. (Bay's s = 1.2 L/9 = L/7.5 is the sigma of the
// Gaussian the 9x9 filter was cut from; the boxes smooth more than that, so
// in s units the peak is at s = 0.75 sigma_b, not at sigma_b or sigma_b sqrt 2.)
// We check the peak within one layer (6 px in L) for three blob sizes.
TEST_CASE("surf Hessian of a Gaussian blob peaks at filter size 5.58 sigma", "[surf]") {
  for (const double sigma : {2.8, 4.0, 5.6}) {
    const int side = 161;
    const cv::Mat blob = gaussian_blob(side, sigma, 200.0);
    const surf::IntegralImage integral(blob);
    const int centre = side / 2;
    int best_size = 0;
    double best = -1;
    for (int size = 9; size <= 99; size += 6) {
      const double det =
          surf::hessian_determinant(surf::box_hessian(integral, centre - (size - 1) / 2, centre - (size - 1) / 2, size));
      if (det > best) {
        best = det;
        best_size = size;
      }
    }
    const double expected = 5.58 * sigma;
    INFO("sigma " << sigma << " best size " << best_size << " expected " << expected);
    CHECK(std::abs(best_size - expected) <= 6.0);

    // The detector finds it there, with the bright-blob Laplacian sign.
    const auto keypoints = surf::detect_fast_hessian(integral, {});
    REQUIRE(!keypoints.empty());
    const cv::KeyPoint& strongest = keypoints.front();
    CHECK(std::abs(strongest.pt.x - centre) < 1.0);
    CHECK(std::abs(strongest.pt.y - centre) < 1.0);
    INFO("detected size " << strongest.size);
    CHECK(std::abs(strongest.size - expected) <= 6.0);
    CHECK(strongest.class_id == -1);
  }
}

TEST_CASE("surf descriptor is rotation invariant and upright is not", "[surf]") {
  const cv::Mat image = textured_image(kSize, 1);
  const Frame original = make_frame(image);
  const FeatureSet a = describe_frame(original, Json::object(), Json::object());
  const FeatureSet a_upright = describe_frame(original, {{"upright", true}}, {{"upright", true}});
  REQUIRE(a.keypoints.size() > 300);
  for (const double degrees : {30.0, 60.0, 90.0}) {
    const cv::Matx33d H = rotation_scale_about_center(kSize, degrees, 1.0);
    const Frame rotated = make_frame(warp(image, H));
    const FeatureSet b = describe_frame(rotated, Json::object(), Json::object());
    const double score = matching_score(a.keypoints, b.keypoints, cross_checked(a, b), H, kSize);
    INFO("rotation " << degrees << " deg: matching score " << score);
    // Threshold: a correct match needs a repeated keypoint (same place and
    // size) with the same orientation. On this texture of fine noise blobs,
    // repeatability is only ~0.60 at 30 and 60 degrees (0.75 even for a pure
    // half-pixel shift: the bilinear resampling of the warp changes the
    // smallest blobs; 0.89 at 90 degrees, which needs no resampling) and
    // ~70 % of the repeated keypoints get the same orientation within 10
    // degrees, so the matching score is bounded near 0.4 (measured 0.37,
    // 0.34, 0.73). The floors 0.25 (0.5 at 90 degrees) leave room for noise
    // and are still 3x what upright gets at 60 degrees.
    CHECK(score > (degrees == 90.0 ? 0.5 : 0.25));
    if (degrees == 60.0) {
      const FeatureSet b_upright = describe_frame(rotated, {{"upright", true}}, {{"upright", true}});
      const double upright_score =
          matching_score(a_upright.keypoints, b_upright.keypoints, cross_checked(a_upright, b_upright), H, kSize);
      INFO("upright at 60 deg: matching score " << upright_score);
      // Without orientation the 60 degree rotation destroys the descriptor:
      // only near-isotropic blobs still match by chance.
      CHECK(upright_score < 0.1);
      CHECK(upright_score < score / 3);
    }
  }
}

TEST_CASE("surf keypoints are repeatable under scale, blur, noise and a homography", "[surf]") {
  const cv::Mat image = textured_image(kSize, 3);
  const auto extractor = surf_extractor();
  const auto keypoints = extractor->detect(make_frame(image));
  REQUIRE(keypoints.size() > 300);
  struct Case {
    const char* name;
    cv::Matx33d H;
    cv::Mat warped;
    double minimum;
  };
  const cv::Matx33d identity = cv::Matx33d::eye();
  cv::Mat blurred, noisy;
  cv::GaussianBlur(image, blurred, cv::Size(), 1.5);
  noisy = add_gaussian_noise(image, 5.0, 7);
  const cv::Matx33d homography = cv::Matx33d(1.02, 0.03, -8, -0.02, 0.98, 6, 2e-5, -1e-5, 1);
  // Thresholds (measured values in brackets, 2.5 px tolerance, 20 px border):
  // Bay et al. report 60-80 % repeatability for Fast-Hessian at moderate
  // changes (fig. 3 of the paper). Blur (0.70), noise (0.79) and the small
  // homography (0.79) are such changes: floors 0.6, 0.7, 0.65. Under zoom
  // out 0.5 (0.35) the finest blobs of the original (s = 2) shrink below
  // the smallest filter and cannot repeat; under zoom in the finest texture
  // of the zoomed image is new; 0.7 (0.52), 1.4 (0.68), 2.0 (0.60). Floors
  // sit ~0.1 below the measurement.
  const std::vector<Case> cases = {
      {"scale 0.5", rotation_scale_about_center(kSize, 0, 0.5), {}, 0.25},
      {"scale 0.7", rotation_scale_about_center(kSize, 0, 0.7), {}, 0.4},
      {"scale 1.4", rotation_scale_about_center(kSize, 0, 1.4), {}, 0.55},
      {"scale 2.0", rotation_scale_about_center(kSize, 0, 2.0), {}, 0.45},
      {"blur sigma 1.5", identity, blurred, 0.6},
      {"noise sigma 5", identity, noisy, 0.7},
      {"small homography", homography, {}, 0.65},
  };
  for (const Case& c : cases) {
    const cv::Mat target = c.warped.empty() ? warp(image, c.H) : c.warped;
    const auto other = extractor->detect(make_frame(target));
    const double score = repeatability(keypoints, other, c.H, kSize, 2.5, 20);
    INFO(c.name << ": repeatability " << score << " (" << other.size() << " keypoints)");
    CHECK(score > c.minimum);
  }
}

TEST_CASE("surf reproduces OpenCV-contrib 4.6 SURF on the reference image", "[surf][reference]") {
  const std::filesystem::path dir =
      reference_data("opencv-contrib-4.6", {"synth_640x512.png", "surf_kps.csv", "surf_desc.csv"});
  if (dir.empty()) return;
  const cv::Mat image = cv::imread((dir / "synth_640x512.png").string(), cv::IMREAD_GRAYSCALE);
  REQUIRE(!image.empty());
  const auto reference = read_csv(dir / "surf_kps.csv", true);
  const auto reference_desc = read_csv(dir / "surf_desc.csv", false);
  REQUIRE(reference.size() == reference_desc.size());
  REQUIRE(reference.size() > 1000);

  const Frame frame = make_frame(image);
  std::vector<cv::KeyPoint> ours = surf_extractor()->detect(frame);
  const cv::Mat descriptors = surf_descriptor()->compute(frame, ours);
  REQUIRE(descriptors.cols == 128);

  std::size_t located = 0, reproduced = 0;
  double distance_sum = 0;
  for (std::size_t r = 0; r < reference.size(); ++r) {
    const cv::Point2f p(static_cast<float>(reference[r][0]), static_cast<float>(reference[r][1]));
    const double size = reference[r][2], angle = reference[r][3];
    int best = -1;
    double best_distance = 1.5;
    for (std::size_t k = 0; k < ours.size(); ++k) {
      const double d = cv::norm(ours[k].pt - p);
      if (d <= best_distance && std::abs(ours[k].size - size) <= 0.2 * size) {
        best_distance = d;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) continue;
    ++located;
    if (angle_difference_deg(ours[static_cast<std::size_t>(best)].angle, angle) <= 10.0) {
      ++reproduced;
      double squared = 0;
      for (int c = 0; c < 128; ++c) {
        const double diff = descriptors.at<float>(best, c) - reference_desc[r][static_cast<std::size_t>(c)];
        squared += diff * diff;
      }
      distance_sum += std::sqrt(squared);
    }
  }
  const double located_share = static_cast<double>(located) / reference.size();
  const double share = static_cast<double>(reproduced) / reference.size();
  const double mean_distance = reproduced > 0 ? distance_sum / reproduced : 2.0;
  WARN("reference keypoints " << reference.size() << ", ours " << ours.size() << ", position+size found "
                              << located_share << ", with angle too " << share
                              << ", mean L2 descriptor distance " << mean_distance);
  // Differences that are by design (see surf_core.h and the report):
  // - the paper's interpolation limit of 0.5 sample (OpenCV accepts 1.0)
  //   drops the keypoints whose fitted extremum lies farther off;
  // - orientation weights sigma = 2s (paper) instead of OpenCV's 2.5s, and an
  //   exact sliding window instead of OpenCV's 5-degree steps;
  // - the descriptor samples axis-aligned Haar wavelets at rotated points and
  //   rotates the responses (the paper's method) where OpenCV resamples a
  //   rotated, area-averaged patch.
  CHECK(share > 0.6);
  // Unit-length descriptors: 0 identical, sqrt(2) orthogonal; unrelated
  // SURF descriptors are ~1.0 apart.
  CHECK(mean_distance < 0.35);
}

TEST_CASE("surf on raw 16-bit agrees with 8-bit on strong blobs", "[surf]") {
  const Frame frame = make_frame(textured_image16(kSize, 5));
  auto keypoints8 = surf_extractor({{"depth", "8"}})->detect(frame);
  const auto keypoints16 = surf_extractor({{"depth", "16"}})->detect(frame);
  REQUIRE(keypoints8.size() >= 200);
  keypoints8.resize(200);  // strongest first
  std::size_t found = 0;
  for (const auto& k8 : keypoints8)
    for (const auto& k16 : keypoints16)
      if (cv::norm(k8.pt - k16.pt) <= 1.5) {
        ++found;
        break;
      }
  INFO("16-bit keypoints " << keypoints16.size() << ", strongest 200 8-bit found: " << found);
  CHECK(found >= 160);

  // The 16-bit descriptor sees the same structure as the 8-bit one.
  std::vector<cv::KeyPoint> subset(keypoints8.begin(), keypoints8.begin() + 50);
  std::vector<cv::KeyPoint> subset16 = subset;
  const cv::Mat d8 = surf_descriptor({{"depth", "8"}})->compute(frame, subset);
  const cv::Mat d16 = surf_descriptor({{"depth", "16"}})->compute(frame, subset16);
  REQUIRE(d8.rows == d16.rows);
  double mean = 0;
  for (int r = 0; r < d8.rows; ++r) mean += cv::norm(d8.row(r) - d16.row(r)) / d8.rows;
  CHECK(mean < 0.05);
}

TEST_CASE("surf descriptors are unit length with 64 or 128 values", "[surf]") {
  const Frame frame = make_frame(textured_image(kSize, 2));
  for (const bool extended : {false, true}) {
    std::vector<cv::KeyPoint> keypoints = surf_extractor()->detect(frame);
    const cv::Mat d = surf_descriptor({{"extended", extended}})->compute(frame, keypoints);
    REQUIRE(d.rows == static_cast<int>(keypoints.size()));
    CHECK(d.cols == (extended ? 128 : 64));
    CHECK(d.type() == CV_32F);
    for (int r = 0; r < d.rows; r += 37) CHECK(cv::norm(d.row(r)) == Approx(1.0).epsilon(1e-4));
  }
  CHECK(surf_descriptor()->norm() == DescriptorNorm::L2);
  std::vector<cv::KeyPoint> none;
  CHECK(surf_descriptor()->compute(frame, none).rows == 0);
}

TEST_CASE("surf honours the mask", "[surf]") {
  Frame frame = make_frame(textured_image(kSize, 4));
  frame.mask = cv::Mat(kSize, CV_8UC1, cv::Scalar(255));
  frame.mask.colRange(0, 320).setTo(0);
  const auto keypoints = surf_extractor()->detect(frame);
  REQUIRE(!keypoints.empty());
  for (const auto& k : keypoints) CHECK(std::lround(k.pt.x) >= 320);
}

TEST_CASE("surf rejects bad input with typed errors", "[surf]") {
  const auto extractor = surf_extractor();
  const auto descriptor = surf_descriptor();
  Frame empty;
  CHECK_THROWS_AS(extractor->detect(empty), ConfigError);
  std::vector<cv::KeyPoint> keypoints{cv::KeyPoint(10, 10, 20)};
  CHECK_THROWS_AS(descriptor->compute(empty, keypoints), ConfigError);

  Frame wrong_depth;
  wrong_depth.img8 = cv::Mat(64, 64, CV_16UC1, cv::Scalar(0));
  CHECK_THROWS_AS(extractor->detect(wrong_depth), ConfigError);
  CHECK_THROWS_AS(descriptor->compute(wrong_depth, keypoints), ConfigError);
  Frame colour;
  colour.img8 = cv::Mat(64, 64, CV_8UC3, cv::Scalar(0));
  CHECK_THROWS_AS(extractor->detect(colour), ConfigError);
  CHECK_THROWS_AS(surf::IntegralImage(cv::Mat(8, 8, CV_32F)), ConfigError);

  Frame only8;
  only8.img8 = textured_image(cv::Size(64, 64), 1);
  CHECK_THROWS_AS(surf_extractor({{"depth", "16"}})->detect(only8), ConfigError);

  Frame masked = make_frame(textured_image(cv::Size(64, 64), 1));
  masked.mask = cv::Mat(32, 32, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(extractor->detect(masked), ConfigError);

  CHECK_THROWS_AS(surf_extractor({{"hessianTreshold", 5.0}}), ConfigError);
  CHECK_THROWS_AS(surf_extractor({{"nOctaves", "four"}}), ConfigError);
  CHECK_THROWS_AS(surf_extractor({{"nOctaves", 0}}), ConfigError);
  CHECK_THROWS_AS(surf_extractor({{"depth", "12"}}), ConfigError);
  CHECK_THROWS_AS(surf_descriptor({{"extnded", true}}), ConfigError);
  CHECK_THROWS_AS(surf_descriptor({{"extended", 1.5}}), ConfigError);

  // A tiny image has no room for any filter: no keypoints, no crash.
  Frame tiny = make_frame(cv::Mat(8, 8, CV_8UC1, cv::Scalar(7)));
  CHECK(extractor->detect(tiny).empty());
  std::vector<cv::KeyPoint> outside{cv::KeyPoint(100, 100, 20), cv::KeyPoint(4, 4, 200)};
  const cv::Mat d = descriptor->compute(tiny, outside);
  CHECK(d.rows == 1);
  CHECK(outside.size() == 1);
}

TEST_CASE("surf descriptor reuses the detector's integral image only for the image it was built from", "[surf]") {
  const Frame left = make_frame(textured_image(kSize, 11)), right = make_frame(textured_image(kSize, 12));
  const auto extractor = surf_extractor();
  DetectionScratch scratch;
  const std::vector<cv::KeyPoint> detected = extractor->detect(left, {}, scratch);
  const auto* shared = std::any_cast<surf::IntegralScratch>(&scratch);
  REQUIRE(shared != nullptr);
  CHECK(shared->built_from(left.img8));
  // A copy of the pixels is another buffer, and so are the other image and
  // the raw16 view: never mistaken for the detected one.
  CHECK_FALSE(shared->built_from(left.img8.clone()));
  CHECK_FALSE(shared->built_from(right.img8));
  CHECK_FALSE(shared->built_from(left.raw16));
  CHECK(shared->table->box_sum(10, 10, 11, 11) == left.img8.at<std::uint8_t>(10, 10));
}

TEST_CASE("surf detect_and_describe equals detection and description from scratch", "[surf]") {
  // detect_and_describe hands the extractor's table to the descriptor;
  // describing without it builds a new one: same keypoints, same descriptors.
  const Frame left = make_frame(textured_image(kSize, 11)), right = make_frame(textured_image(kSize, 12));
  const auto extractor = surf_extractor();
  const auto descriptor = surf_descriptor({{"extended", false}, {"reuseOrientation", true}});
  for (const Frame* frame : {&left, &right}) {
    const FeatureSet shared = detect_and_describe(*extractor, descriptor.get(), *frame);
    std::vector<cv::KeyPoint> keypoints = extractor->detect(*frame);
    const cv::Mat fresh = descriptor->compute(*frame, keypoints);
    REQUIRE(fresh.rows > 100);
    REQUIRE(shared.keypoints.size() == keypoints.size());
    CHECK(cv::norm(shared.descriptors, fresh, cv::NORM_INF) == 0.0);
  }
}
