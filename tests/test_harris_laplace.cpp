// Harris-Laplace: scale selection on a blob of known size, rotation/scale
// repeatability, mask, errors, and agreement with OpenCV-contrib 4.6's
// HarrisLaplaceFeatureDetector on the reference image.

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/error.h"
#include "features/features.h"
#include "core/registry.h"
#include "tests/feature_fixtures.h"
#include "tests/reference_data.h"

using namespace firebot;
using namespace firebot::testing;

namespace {

std::unique_ptr<Extractor> harris_laplace(const Json& params = Json::object()) {
  return Registry<Extractor>::instance().create("harris_laplace", params);
}

std::vector<cv::KeyPoint> read_reference_keypoints(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // x,y,size,angle,response,octave,class_id
  std::vector<cv::KeyPoint> keypoints;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string x, y, size;
    std::getline(fields, x, ',');
    std::getline(fields, y, ',');
    std::getline(fields, size, ',');
    keypoints.emplace_back(cv::Point2f(std::stof(x), std::stof(y)), std::stof(size));
  }
  return keypoints;
}

// Share of `reference` with one of `ours` within `tolerance` px (after adding
// `shift` to the reference position) and a size within 25 %. With
// sigma_fraction > 0 the position tolerance grows to sigma_fraction * sigma of
// the reference point (sigma = size / 6) where that is larger.
double share_reproduced(const std::vector<cv::KeyPoint>& reference, const std::vector<cv::KeyPoint>& ours,
                        double tolerance, cv::Point2f shift, double size_tolerance = 0.25,
                        double sigma_fraction = 0.0) {
  if (reference.empty()) return 0.0;
  std::size_t found = 0;
  for (const auto& r : reference) {
    const cv::Point2f p = r.pt + shift;
    const double allowed = std::max(tolerance, sigma_fraction * r.size / 6.0);
    for (const auto& o : ours) {
      if (cv::norm(o.pt - p) <= allowed && std::abs(o.size / r.size - 1.0f) <= size_tolerance) {
        ++found;
        break;
      }
    }
  }
  return static_cast<double>(found) / static_cast<double>(reference.size());
}

}  // namespace

TEST_CASE("Harris-Laplace registers with OpenCV-contrib's parameter names and defaults") {
  const Json p = Registry<Extractor>::instance().resolve("harris_laplace", Json::object());
  CHECK(p["numOctaves"] == 6);
  CHECK(p["corn_thresh"] == Approx(0.01));
  CHECK(p["DOG_thresh"] == Approx(0.01));
  CHECK(p["maxCorners"] == 5000);
  CHECK(p["num_layers"] == 4);
  CHECK(harris_laplace()->input_depth() == InputDepth::Bits8);
}

TEST_CASE("Harris-Laplace sizes follow the image scale") {
  // The same texture at full and half resolution: a point found in both must
  // be given (about) twice the size at full resolution. The median ratio over
  // all such pairs tests the Laplacian scale selection.
  const cv::Mat full = textured_image(cv::Size(640, 512), 7);
  cv::Mat half;
  cv::resize(full, half, cv::Size(320, 256), 0, 0, cv::INTER_AREA);
  const auto big = harris_laplace()->detect(make_frame(full));
  const auto small = harris_laplace()->detect(make_frame(half));
  std::vector<double> ratios;
  for (const auto& s : small) {
    const cv::Point2f expected(2.0f * s.pt.x + 0.5f, 2.0f * s.pt.y + 0.5f);  // INTER_AREA pixel centres
    for (const auto& b : big)
      if (cv::norm(b.pt - expected) <= 2.0) {
        ratios.push_back(b.size / s.size);
        break;
      }
  }
  REQUIRE(ratios.size() > 50);
  std::nth_element(ratios.begin(), ratios.begin() + static_cast<std::ptrdiff_t>(ratios.size() / 2), ratios.end());
  const double median = ratios[ratios.size() / 2];
  WARN("Harris-Laplace size ratio full/half resolution: median " << median << " over " << ratios.size() << " points");
  CHECK(median == Approx(2.0).epsilon(0.2));
}

TEST_CASE("Harris-Laplace keypoints repeat under rotation and scaling") {
  const cv::Mat image = textured_image(cv::Size(640, 512), 3);
  const auto H = rotation_scale_about_center(image.size(), 20.0, 1.2);
  const auto a = harris_laplace()->detect(make_frame(image));
  const auto b = harris_laplace()->detect(make_frame(warp(image, H)));
  REQUIRE(a.size() > 200);
  const double rep = repeatability(a, b, H, image.size(), 2.5, 10);
  WARN("Harris-Laplace repeatability (20 deg, x1.2): " << rep << " of " << a.size());
  CHECK(rep > 0.4);
}

TEST_CASE("Harris-Laplace honours the mask and is deterministic") {
  Frame frame = make_frame(textured_image(cv::Size(320, 256), 5));
  const auto all = harris_laplace()->detect(frame);
  frame.mask = cv::Mat(frame.img8.size(), CV_8UC1, cv::Scalar(255));
  frame.mask(cv::Rect(0, 0, 160, 256)).setTo(0);
  const auto masked = harris_laplace()->detect(frame);
  REQUIRE_FALSE(masked.empty());
  for (const auto& k : masked) CHECK(k.pt.x >= 159.5f);
  CHECK(masked.size() < all.size());
  const auto again = harris_laplace()->detect(make_frame(textured_image(cv::Size(320, 256), 5)));
  REQUIRE(again.size() == all.size());
  for (std::size_t i = 0; i < all.size(); ++i) CHECK(again[i].pt == all[i].pt);
}

TEST_CASE("Harris-Laplace maxCorners keeps the strongest") {
  const Frame frame = make_frame(textured_image(cv::Size(320, 256), 5));
  const auto all = harris_laplace()->detect(frame);
  const auto few = harris_laplace({{"maxCorners", 10}})->detect(frame);
  REQUIRE(all.size() > 10);
  REQUIRE(few.size() == 10);
  for (std::size_t i = 0; i < few.size(); ++i) CHECK(few[i].response == all[i].response);
}

TEST_CASE("Harris-Laplace rejects bad input") {
  Frame frame;
  CHECK_THROWS_AS(harris_laplace()->detect(frame), ConfigError);
  frame.img8 = cv::Mat(64, 64, CV_16UC1, cv::Scalar(0));
  CHECK_THROWS_AS(harris_laplace()->detect(frame), ConfigError);
  frame = make_frame(textured_image(cv::Size(64, 64), 1));
  frame.mask = cv::Mat(32, 32, CV_8UC1, cv::Scalar(255));
  CHECK_THROWS_AS(harris_laplace()->detect(frame), ConfigError);
  CHECK_THROWS_AS(harris_laplace({{"cornThresh", 0.1}}), ConfigError);
  CHECK_THROWS_AS(harris_laplace({{"num_layers", "four"}}), ConfigError);
  CHECK_THROWS_AS(harris_laplace({{"num_layers", 0}}), ConfigError);
  // A flat image is valid input with no corners.
  CHECK(harris_laplace()->detect(make_frame(cv::Mat(64, 64, CV_8UC1, cv::Scalar(7)))).empty());
}

TEST_CASE("Harris-Laplace reproduces most OpenCV-contrib 4.6 keypoints on the reference image", "[reference]") {
  const auto dir = reference_data("opencv-contrib-4.6", {"synth_640x512.png", "harris_laplace_kps.csv"});
  if (dir.empty()) return;
  const cv::Mat image = cv::imread((dir / "synth_640x512.png").string(), cv::IMREAD_GRAYSCALE);
  REQUIRE_FALSE(image.empty());
  const auto reference = read_reference_keypoints(dir / "harris_laplace_kps.csv");
  REQUIRE(reference.size() == 1640);
  const auto ours = harris_laplace()->detect(make_frame(image));
  // OpenCV-contrib places a pixel's keypoint at its centre in a "pixel covers
  // [x, x+1)" convention ((x + 0.5) 2^(o-1)); OpenCV keypoints and ours put
  // pixel centres at integers, hence the -0.5 px shift for the like-for-like figure.
  const double raw = share_reproduced(reference, ours, 1.5, {0.0f, 0.0f});
  const double aligned = share_reproduced(reference, ours, 1.5, {-0.5f, -0.5f});
  const double position_only = share_reproduced(reference, ours, 1.5, {-0.5f, -0.5f}, 1e9);
  // Both detectors sample scale sigma on a grid of about sigma / 1.4 px
  // (pyramid levels), and the two grids are offset against each other by up
  // to 1.5 px at sigma ~ 6 (our level pixel i sits at 2^o i, OpenCV-contrib's at
  // (i + 0.5) 2^(o-1)): for coarse scales a fixed 1.5 px cannot be met. Grid
  // aware: the tolerance grows to sigma / 2 where that is larger.
  const double grid_aware = share_reproduced(reference, ours, 1.5, {-0.5f, -0.5f}, 0.25, 0.5);
  WARN("Harris-Laplace vs OpenCV-contrib, tolerance max(1.5 px, sigma / 2), size 25 %: " << grid_aware);
  CHECK(grid_aware >= 0.6);
  WARN("Harris-Laplace vs OpenCV-contrib: ours " << ours.size() << ", reference " << reference.size()
                                                 << "; reproduced (1.5 px, size 25 %): raw " << raw
                                                 << ", half-pixel aligned " << aligned
                                                 << "; position only (aligned) " << position_only);
  CHECK(aligned >= 0.5);
  CHECK(raw >= 0.5);
}
