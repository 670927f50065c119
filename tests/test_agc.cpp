// Linear AGC, eqs. 9-11, on hand-made 16-bit images whose percentiles,
// mapping and gain are computed by hand in the comments.

#include <catch2/catch.hpp>
#include <numeric>

#include "core/agc.h"
#include "core/error.h"

using namespace firebot;

namespace {

// A 10x10 image holding 20000, 20001, ..., 20099 once each (row-major).
cv::Mat ramp_image() {
  cv::Mat image(10, 10, CV_16UC1);
  for (int i = 0; i < 100; ++i) image.at<std::uint16_t>(i / 10, i % 10) = static_cast<std::uint16_t>(20000 + i);
  return image;
}

AgcParams no_gain() {
  AgcParams p;
  p.brightness_correction = false;
  return p;
}

}  // namespace

TEST_CASE("percentile: smallest intensity whose cumulative count reaches ceil(p N)") {
  std::vector<std::uint64_t> histogram(65536, 0);
  histogram[10] = 1;
  histogram[20] = 98;
  histogram[30] = 1;  // N = 100
  CHECK(histogram_percentile(histogram, 100, 0.0) == 10);    // k = 1: the minimum
  CHECK(histogram_percentile(histogram, 100, 1.0) == 10);    // k = 1
  CHECK(histogram_percentile(histogram, 100, 1.5) == 20);    // k = 2
  CHECK(histogram_percentile(histogram, 100, 99.0) == 20);   // k = 99: C(20) = 99
  CHECK(histogram_percentile(histogram, 100, 99.5) == 30);   // k = 100
  CHECK(histogram_percentile(histogram, 100, 100.0) == 30);  // the maximum
  CHECK_THROWS_AS(histogram_percentile(histogram, 0, 50.0), Error);
}

TEST_CASE("eq. 9 on a ramp with the thesis percentages 0 % and 99 %") {
  const AgcResult r = apply_agc(ramp_image(), no_gain());
  // p_l = 0 -> the minimum 20000; p_u = 99 -> the 99th smallest value 20098.
  CHECK(r.low == 20000);
  CHECK(r.high == 20098);
  CHECK_FALSE(r.range_collapsed);
  // I8 = round(255 (I - 20000) / 98)
  CHECK(r.img8.at<std::uint8_t>(0, 0) == 0);     // 20000 -> 0
  CHECK(r.img8.at<std::uint8_t>(0, 1) == 3);     // 255/98 = 2.602 -> 3
  CHECK(r.img8.at<std::uint8_t>(4, 9) == 128);   // 20049: 127.5 -> 128 (half away from zero)
  CHECK(r.img8.at<std::uint8_t>(9, 8) == 255);   // 20098 -> 255
  CHECK(r.img8.at<std::uint8_t>(9, 9) == 255);   // 20099 above I_pu: clipped
  CHECK(r.gain == 1.0);
}

TEST_CASE("eq. 9 with a lower percentage clips the dark end to 0") {
  AgcParams p = no_gain();
  p.lower_percent = 10.0;  // k = 10 -> the 10th smallest, 20009
  p.upper_percent = 90.0;  // k = 90 -> 20089
  const AgcResult r = apply_agc(ramp_image(), p);
  CHECK(r.low == 20009);
  CHECK(r.high == 20089);
  CHECK(r.img8.at<std::uint8_t>(0, 0) == 0);    // below I_pl
  CHECK(r.img8.at<std::uint8_t>(4, 9) == 128);  // 20049: 255 * 40/80 = 127.5 -> 128
  CHECK(r.img8.at<std::uint8_t>(9, 9) == 255);
}

TEST_CASE("I_max caps the upper intensity so hot pixels do not darken the scene") {
  // 90 pixels at 20000, 10 at 50000: p_u = 99 % gives 50000, capped at 40000.
  cv::Mat image(10, 10, CV_16UC1, cv::Scalar(20000));
  image.rowRange(0, 1).setTo(50000);
  const AgcResult r = apply_agc(image, no_gain());
  CHECK(r.low == 20000);
  CHECK(r.high == 40000);
  CHECK(r.img8.at<std::uint8_t>(0, 0) == 255);  // hot: clipped
  CHECK(r.img8.at<std::uint8_t>(5, 5) == 0);

  // A warm pixel in between maps linearly inside the capped range.
  image.at<std::uint16_t>(5, 5) = 30000;  // 255 * 10000 / 20000 = 127.5 -> 128
  CHECK(apply_agc(image, no_gain()).img8.at<std::uint8_t>(5, 5) == 128);
}

TEST_CASE("eqs. 10-11: the gain brings the mean brightness to b_d") {
  // 50 pixels at 1000, 50 at 2000 -> I8 is 0 or 255, mean brightness 0.5.
  cv::Mat image(10, 10, CV_16UC1, cv::Scalar(1000));
  image.rowRange(5, 10).setTo(2000);
  AgcParams p;
  p.target_brightness = 0.25;
  const AgcResult r = apply_agc(image, p);
  CHECK(r.mean_brightness == Approx(0.5));
  CHECK(r.gain == Approx(0.5));                  // g = 0.25 / 0.5
  CHECK(r.img8.at<std::uint8_t>(9, 0) == 128);   // 0.5 * 255 = 127.5 -> 128
  CHECK(r.img8.at<std::uint8_t>(0, 0) == 0);

  // A gain above 1 saturates at 255 instead of wrapping.
  p.target_brightness = 0.75;  // g = 1.5: 255 -> 382 -> 255
  CHECK(apply_agc(image, p).img8.at<std::uint8_t>(9, 0) == 255);
}

TEST_CASE("the gain on the ramp matches a hand-computed mean") {
  AgcParams p;  // b_d = 0.5
  const AgcResult r = apply_agc(ramp_image(), p);
  // mean of round(255 i / 98) for i = 0..98, plus 255 for i = 99, divided by 255 * 100.
  double sum = 255.0;
  for (int i = 0; i < 99; ++i) sum += std::round(255.0 * i / 98.0);
  CHECK(r.mean_brightness == Approx(sum / (255.0 * 100.0)));
  CHECK(r.gain == Approx(0.5 / r.mean_brightness));
  const int expected = static_cast<int>(std::round(r.gain * 128.0));
  CHECK(r.img8.at<std::uint8_t>(4, 9) == expected);
}

TEST_CASE("edge case: a flat image gives all zeros and gain 1") {
  const cv::Mat flat(8, 8, CV_16UC1, cv::Scalar(25000));
  const AgcResult r = apply_agc(flat, AgcParams{});
  CHECK(r.range_collapsed);
  CHECK(r.low == 25000);
  CHECK(r.high == 25001);
  CHECK(cv::countNonZero(r.img8) == 0);
  CHECK(r.gain == 1.0);
  CHECK(std::isfinite(r.mean_brightness));
}

TEST_CASE("edge case: an all-hot image gives 255 before the gain, round(255 b_d) after") {
  const cv::Mat hot(8, 8, CV_16UC1, cv::Scalar(50000));
  CHECK(cv::countNonZero(apply_agc(hot, no_gain()).img8 == 255) == 64);
  const AgcResult r = apply_agc(hot, AgcParams{});
  CHECK(r.range_collapsed);
  CHECK(r.low == 39999);
  CHECK(r.high == 40000);
  CHECK(r.gain == Approx(0.5));
  CHECK(cv::countNonZero(r.img8 == 128) == 64);  // 0.5 * 255 = 127.5 -> 128
}

TEST_CASE("edge case: an empty statistics mask falls back to the whole image") {
  const cv::Mat none(10, 10, CV_8UC1, cv::Scalar(0));
  const AgcResult masked = apply_agc(ramp_image(), no_gain(), none);
  const AgcResult full = apply_agc(ramp_image(), no_gain());
  CHECK(masked.stats_from_full_image);
  CHECK(masked.low == full.low);
  CHECK(masked.high == full.high);
  CHECK(cv::norm(masked.img8, full.img8, cv::NORM_INF) == 0);
}

TEST_CASE("a statistics mask restricts the histogram to its pixels") {
  cv::Mat mask(10, 10, CV_8UC1, cv::Scalar(0));
  mask.rowRange(0, 5).setTo(255);  // only 20000..20049 count
  const AgcResult r = apply_agc(ramp_image(), no_gain(), mask);
  CHECK(r.low == 20000);
  CHECK(r.high == 20049);  // k = ceil(0.99 * 50) = 50: the 50th value
  CHECK_FALSE(r.stats_from_full_image);
}

TEST_CASE("edge case: 8-bit input passes through unchanged") {
  cv::Mat image(4, 4, CV_8UC1);
  for (int i = 0; i < 16; ++i) image.at<std::uint8_t>(i / 4, i % 4) = static_cast<std::uint8_t>(i * 10);
  const AgcResult r = apply_agc(image, AgcParams{});
  CHECK(cv::norm(r.img8, image, cv::NORM_INF) == 0);
  CHECK(r.low == 0);
  CHECK(r.high == 255);
  CHECK(r.gain == 1.0);
}

TEST_CASE("AGC parameters from JSON: defaults of sec. 5.1 and validation") {
  const AgcParams d = agc_params_from_json(Json::object());
  CHECK(d.lower_percent == 0.0);
  CHECK(d.upper_percent == 99.0);
  CHECK(d.max_intensity == 40000);
  CHECK(d.brightness_correction);
  CHECK(agc_params_from_json({{"max_intensity", 35000}}).max_intensity == 35000);
  CHECK_THROWS_WITH(agc_params_from_json({{"max_intensty", 1}}), Catch::Contains("max_intensity"));
  CHECK_THROWS_AS(agc_params_from_json({{"upper_percent", "high"}}), ConfigError);
  CHECK_THROWS_AS(agc_params_from_json({{"upper_percent", 120.0}}), ConfigError);
  CHECK_THROWS_AS(agc_params_from_json({{"lower_percent", 60.0}, {"upper_percent", 50.0}}), ConfigError);
  CHECK_THROWS_AS(apply_agc(cv::Mat(4, 4, CV_32FC1, cv::Scalar(1.0f)), AgcParams{}), Error);
}
