// Hot-region mask and frozen-frame detection on constructed images/sequences.

#include <catch2/catch.hpp>

#include "core/error.h"
#include "core/thermal.h"

using namespace firebot;

TEST_CASE("hot mask: pixels above I_max and a disc margin around them are unusable") {
  cv::Mat raw(21, 21, CV_16UC1, cv::Scalar(22000));
  raw.at<std::uint16_t>(10, 10) = 45000;
  raw.at<std::uint16_t>(0, 0) = 40000;  // equal to I_max: still usable (strictly above is hot)
  const cv::Mat usable = hot_region_mask(raw, 40000, 3);
  CHECK(usable.at<std::uint8_t>(10, 10) == 0);
  CHECK(usable.at<std::uint8_t>(10, 13) == 0);  // distance 3: inside the margin
  CHECK(usable.at<std::uint8_t>(13, 10) == 0);
  CHECK(usable.at<std::uint8_t>(10, 14) == 255);  // distance 4: outside
  CHECK(usable.at<std::uint8_t>(13, 13) == 255);  // diagonal corner outside the disc
  CHECK(usable.at<std::uint8_t>(0, 0) == 255);
  CHECK(cv::countNonZero(hot_region_mask(raw, 40000, 0) == 0) == 1);  // no margin: one pixel
  CHECK(cv::countNonZero(hot_region_mask(raw, 50000, 3)) == 21 * 21);
  CHECK_THROWS_AS(hot_region_mask(cv::Mat(4, 4, CV_8UC1), 40000, 3), Error);
}

TEST_CASE("frozen frames: a repeated raw image is flagged, noise is not") {
  cv::Mat a(16, 16, CV_16UC1), b(16, 16, CV_16UC1);
  cv::randu(a, 20000, 30000);
  cv::randu(b, 20000, 30000);
  FrozenFrameDetector detector(0.5);
  CHECK_FALSE(detector.update(a));  // no previous frame
  CHECK_FALSE(detector.update(b));
  CHECK(detector.update(b));  // exact repeat
  CHECK(detector.run_length() == 1);
  cv::Mat b_almost = b.clone();
  b_almost.at<std::uint16_t>(3, 3) += 10;  // mean abs diff 10/256 = 0.04 <= 0.5
  CHECK(detector.update(b_almost));
  CHECK(detector.run_length() == 2);
  CHECK(detector.last_mean_abs_diff() == Approx(10.0 / 256.0));
  CHECK_FALSE(detector.update(a));  // motion again
  CHECK(detector.run_length() == 0);
  CHECK_FALSE(detector.update(cv::Mat(8, 8, CV_16UC1, cv::Scalar(0))));  // size change

  FrozenFrameDetector exact(0.0);
  exact.update(b);
  CHECK_FALSE(exact.update(b_almost));
  CHECK(exact.update(b_almost));
}

TEST_CASE("frozen frames in a constructed sequence: only the FFC repeats are flagged") {
  // 10 frames with noise; frames 4, 5, 6 repeat frame 3 (a 3-frame freeze), then
  // the offset jumps by 300 counts, as after a flat-field correction.
  std::vector<cv::Mat> sequence;
  cv::RNG rng(7);
  for (int i = 0; i < 10; ++i) {
    cv::Mat frame(32, 32, CV_16UC1);
    rng.fill(frame, cv::RNG::NORMAL, 25000 + (i >= 7 ? 300 : 0), 30);
    sequence.push_back(i >= 4 && i <= 6 ? sequence[3].clone() : frame);
  }
  FrozenFrameDetector detector;
  std::vector<int> flagged;
  for (int i = 0; i < 10; ++i)
    if (detector.update(sequence[static_cast<std::size_t>(i)])) flagged.push_back(i);
  CHECK(flagged == std::vector<int>{4, 5, 6});
}

TEST_CASE("preprocess_frame fills img8, the hot mask and the frozen flag") {
  Frame frame;
  frame.raw16 = cv::Mat(20, 20, CV_16UC1, cv::Scalar(22000));
  frame.raw16.rowRange(10, 20).setTo(26000);
  frame.raw16.at<std::uint16_t>(0, 0) = 60000;
  ThermalParams params;
  params.hot_mask_margin_px = 1;
  FrozenFrameDetector frozen(params.frozen_max_mean_abs_diff);
  const ThermalStats stats = preprocess_frame(frame, params, frozen);
  CHECK(frame.img8.type() == CV_8UC1);
  CHECK(frame.mask.at<std::uint8_t>(0, 0) == 0);
  CHECK(frame.mask.at<std::uint8_t>(0, 1) == 0);  // radius-1 disc: the 4-neighbours
  CHECK(frame.mask.at<std::uint8_t>(1, 0) == 0);
  CHECK(frame.mask.at<std::uint8_t>(1, 1) == 255);  // diagonal: sqrt(2) > 1
  CHECK(frame.mask.at<std::uint8_t>(5, 5) == 255);
  CHECK(stats.masked_fraction == Approx(3.0 / 400.0));  // (0,0), (0,1), (1,0)
  CHECK_FALSE(frame.frozen);
  Frame again;
  again.raw16 = frame.raw16.clone();
  CHECK(preprocess_frame(again, params, frozen).frozen);

  // An 8-bit source: pass-through and no hot mask.
  Frame eight;
  eight.source_bit_depth = 8;
  eight.img8 = cv::Mat(10, 10, CV_8UC1, cv::Scalar(200));
  eight.img8.convertTo(eight.raw16, CV_16U);
  FrozenFrameDetector frozen8;
  preprocess_frame(eight, params, frozen8);
  CHECK(eight.mask.empty());
  CHECK(cv::countNonZero(eight.img8 == 200) == 100);
}

TEST_CASE("thermal config JSON: sections, defaults and errors") {
  const ThermalParams d = thermal_params_from_json(Json::object());
  CHECK(d.agc.max_intensity == 40000);
  CHECK(d.hot_mask_enabled);
  const ThermalParams p = thermal_params_from_json(
      {{"agc", {{"upper_percent", 98.0}}}, {"hot_mask", {{"margin_px", 2}}}, {"frozen", {{"max_mean_abs_diff", 0.0}}}});
  CHECK(p.agc.upper_percent == 98.0);
  CHECK(p.hot_mask_margin_px == 2);
  CHECK(p.frozen_max_mean_abs_diff == 0.0);
  CHECK_THROWS_WITH(thermal_params_from_json({{"agk", Json::object()}}), Catch::Contains("valid parameters: agc"));
  CHECK_THROWS_AS(thermal_params_from_json({{"hot_mask", {{"margin_px", -1}}}}), ConfigError);
  CHECK_THROWS_AS(thermal_params_from_json(Json::array()), ConfigError);
  // Round trip through to_json.
  const ThermalParams back = thermal_params_from_json(to_json(p));
  CHECK(back.agc.upper_percent == 98.0);
  CHECK(back.hot_mask_margin_px == 2);
}
