// Image statistics (bench/image_statistics.h, bench/image_stats_survey.h) on
// hand-made images whose answer is known by construction: power-law noise
// synthesised in the Fourier domain, white noise, a checkerboard, column
// stripes of known amplitude, frame pairs with known Gaussian noise, ramps;
// then the survey over a written sequence with a frozen frame.

#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "bench/image_statistics.h"
#include "bench/image_stats_survey.h"
#include "core/error.h"
#include "datasets/asl_dataset.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::testing::TempDir;

namespace {

constexpr int kRows = 256;
constexpr int kCols = 320;  // not square: frequencies scale per axis

// A real Gaussian random field whose power falls as f^slope (slope 0: white):
// complex Gaussian coefficients times f^(slope / 2), inverse DFT, real part;
// scaled to standard deviation `sigma`. CV_64F.
cv::Mat power_law_noise(double slope, double sigma, std::uint64_t seed, int rows = kRows, int cols = kCols) {
  cv::RNG rng(seed);
  cv::Mat re(rows, cols, CV_64F), im(rows, cols, CV_64F);
  rng.fill(re, cv::RNG::NORMAL, 0.0, 1.0);
  rng.fill(im, cv::RNG::NORMAL, 0.0, 1.0);
  for (int v = 0; v < rows; ++v)
    for (int u = 0; u < cols; ++u) {
      const double fx = static_cast<double>(u <= cols / 2 ? u : u - cols) / cols;
      const double fy = static_cast<double>(v <= rows / 2 ? v : v - rows) / rows;
      const double f = std::hypot(fx, fy);
      const double amplitude = f > 0 ? std::pow(f, slope / 2.0) : 0.0;
      re.at<double>(v, u) *= amplitude;
      im.at<double>(v, u) *= amplitude;
    }
  cv::Mat planes[] = {re, im}, spectrum, field;
  cv::merge(planes, 2, spectrum);
  cv::idft(spectrum, field, cv::DFT_SCALE | cv::DFT_COMPLEX_OUTPUT);
  cv::Mat parts[2];
  cv::split(field, parts);
  cv::Scalar mean, sd;
  cv::meanStdDev(parts[0], mean, sd);
  return (parts[0] - mean[0]) * (sigma / sd[0]);
}

cv::Mat to_8bit(const cv::Mat& image, double offset = 128.0) {
  cv::Mat out;
  image.convertTo(out, CV_8U, 1.0, offset);  // rounds and saturates
  return out;
}

cv::Mat gaussian(int rows, int cols, double sigma, std::uint64_t seed) {
  cv::Mat noise(rows, cols, CV_64F);
  cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  return noise;
}

// Square-wave checkerboard of the given period, values +-amplitude.
cv::Mat checkerboard(int period, double amplitude) {
  cv::Mat board(kRows, kCols, CV_64F);
  for (int y = 0; y < kRows; ++y)
    for (int x = 0; x < kCols; ++x)
      board.at<double>(y, x) = ((x / (period / 2) + y / (period / 2)) % 2 ? 1 : -1) * amplitude;
  return board;
}

// Offsets a * s_x per column, s_x = +-1 at random.
cv::Mat column_stripes(double a, std::uint64_t seed, int rows = kRows, int cols = kCols) {
  std::mt19937_64 rng(seed);
  cv::Mat stripes(rows, cols, CV_64F);
  for (int x = 0; x < cols; ++x) {
    const double s = rng() % 2 ? 1.0 : -1.0;
    stripes.col(x).setTo(a * s);
  }
  return stripes;
}

// A smooth scene: slow waves in both directions.
cv::Mat smooth_scene(double amplitude, int rows = kRows, int cols = kCols) {
  cv::Mat scene(rows, cols, CV_64F);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      scene.at<double>(y, x) = amplitude * (std::sin(2 * CV_PI * x / 200.0) + 0.7 * std::cos(2 * CV_PI * y / 150.0));
  return scene;
}

}  // namespace

TEST_CASE("spectrum slope of power-law noise with slope -2 is -2", "[image_statistics]") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const cv::Mat noise = power_law_noise(-2.0, 30.0, seed);
    const SpectrumFit fit = power_spectrum_slope(noise);
    INFO("seed " << seed);
    CHECK(fit.slope == Approx(-2.0).margin(0.15));
    CHECK(fit.bins_used == 16);
    // And after the AGC's rounding to 8 bits (std 30 around mid-grey: no clipping to speak of).
    CHECK(power_spectrum_slope(to_8bit(noise)).slope == Approx(-2.0).margin(0.15));
  }
  SpectrumFit fit = power_spectrum_slope(power_law_noise(-2.0, 30.0, 1));
  CHECK(fit.band_low_cycles_per_px == Approx(4.0 / kRows));  // of the shorter side
  CHECK(fit.band_high_cycles_per_px == Approx(0.35));
}

TEST_CASE("spectrum slope of white noise is 0, of steeper noise steeper", "[image_statistics]") {
  CHECK(power_spectrum_slope(gaussian(kRows, kCols, 20.0, 7)).slope == Approx(0.0).margin(0.15));
  CHECK(power_spectrum_slope(to_8bit(gaussian(kRows, kCols, 20.0, 8))).slope == Approx(0.0).margin(0.15));
  CHECK(power_spectrum_slope(power_law_noise(-3.0, 30.0, 9)).slope == Approx(-3.0).margin(0.15));
}

TEST_CASE("a masked region does not change the slope of the rest", "[image_statistics]") {
  cv::Mat image = to_8bit(power_law_noise(-2.0, 30.0, 4));
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(255));
  const cv::Rect hot(200, 20, 80, 60);
  image(hot).setTo(255);  // a saturated hot region, masked out as the hot mask does
  mask(hot).setTo(0);
  CHECK(power_spectrum_slope(image, mask).slope == Approx(-2.0).margin(0.25));
}

TEST_CASE("a lattice gives a large periodic-peak ratio, power-law noise does not", "[image_statistics]") {
  const cv::Mat noise = power_law_noise(-2.0, 30.0, 5);
  const SpectrumFit plain = power_spectrum_slope(noise);
  // +-10 on noise of std 30: the fundamental's sample holds (0.405 x 10 x N / 4)^2
  // (N pixels, Hann window mean 1/4), about 100 times the noise's sample there.
  const SpectrumFit lattice = power_spectrum_slope(noise + checkerboard(8, 10.0));
  // Noise: about ln(number of samples in the band) = ln(~31000) = 10.
  CHECK(plain.peak_ratio > 3.0);
  CHECK(plain.peak_ratio < 40.0);
  CHECK(lattice.peak_ratio > 300.0);
  // The checkerboard's fundamental: 1/8 cycles/px in x and in y.
  CHECK(lattice.peak_cycles_per_px == Approx(std::sqrt(2.0) / 8.0).margin(1e-6));
  CHECK(power_spectrum_slope(gaussian(kRows, kCols, 20.0, 6)).peak_ratio < 40.0);
}

TEST_CASE("the spectrum fit refuses a band that does not fit", "[image_statistics][errors]") {
  const cv::Mat noise = gaussian(64, 64, 1.0, 1);
  SpectrumBand band;
  band.high_cycles_per_px = 0.6;  // beyond Nyquist
  CHECK_THROWS_AS(power_spectrum_slope(noise, {}, band), ConfigError);
  band = {};
  band.low_cycles_per_image = 30.0;  // 30/64 > 0.35
  CHECK_THROWS_AS(power_spectrum_slope(noise, {}, band), ConfigError);
}

TEST_CASE("gradient percentiles of a linear ramp equal its slope", "[image_statistics]") {
  cv::Mat ramp(kRows, kCols, CV_64F);
  for (int y = 0; y < kRows; ++y)
    for (int x = 0; x < kCols; ++x) ramp.at<double>(y, x) = 2.0 * x + 1.0 * y;
  const GradientPercentiles g = gradient_percentiles(ramp);
  CHECK(g.p50 == Approx(std::sqrt(5.0)).epsilon(1e-5));
  CHECK(g.p90 == Approx(std::sqrt(5.0)).epsilon(1e-5));
  CHECK(g.p99 == Approx(std::sqrt(5.0)).epsilon(1e-5));

  // 8-bit, one grey level per pixel across 200 columns.
  cv::Mat ramp8(100, 200, CV_8UC1);
  for (int x = 0; x < 200; ++x) ramp8.col(x).setTo(x);
  const GradientPercentiles g8 = gradient_percentiles(ramp8);
  CHECK(g8.p50 == Approx(1.0));
  CHECK(g8.p99 == Approx(1.0));
}

TEST_CASE("gradient percentiles use the usable pixels only", "[image_statistics]") {
  cv::Mat image(100, 200, CV_64F);
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x) image.at<double>(y, x) = x < 100 ? 1.0 * x : 100.0 + 5.0 * (x - 100);
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(255));
  mask.colRange(99, 200).setTo(0);  // the steep half and the column whose Sobel sees it
  CHECK(gradient_percentiles(image, mask).p99 == Approx(1.0));
  CHECK(gradient_percentiles(image).p99 == Approx(5.0));
  CHECK(std::isnan(gradient_percentiles(image, cv::Mat::zeros(image.size(), CV_8UC1)).p50));
}

TEST_CASE("temporal noise of two frames with Gaussian noise sigma is sigma", "[image_statistics]") {
  const cv::Mat scene = smooth_scene(40.0) + power_law_noise(-2.0, 15.0, 11);
  SECTION("8-bit, sigma 3") {
    const cv::Mat a = to_8bit(scene + gaussian(kRows, kCols, 3.0, 12));
    const cv::Mat b = to_8bit(scene + gaussian(kRows, kCols, 3.0, 13));
    CHECK(temporal_noise(a, b) == Approx(3.0).epsilon(0.10));
    CHECK(temporal_noise(a, b, low_gradient_pixels(a, b, {})) == Approx(3.0).epsilon(0.10));
  }
  SECTION("8-bit, sigma 0.8: the grouped median resolves noise below one grey level") {
    const cv::Mat a = to_8bit(scene + gaussian(kRows, kCols, 0.8, 14));
    const cv::Mat b = to_8bit(scene + gaussian(kRows, kCols, 0.8, 15));
    // One frame's noise includes its own rounding (variance 1/12).
    CHECK(temporal_noise(a, b) == Approx(std::sqrt(0.64 + 1.0 / 12.0)).epsilon(0.10));
  }
  SECTION("raw 16-bit counts, sigma 40, and a level change between the frames") {
    cv::Mat a, b;
    cv::Mat(scene * 50.0 + gaussian(kRows, kCols, 40.0, 16)).convertTo(a, CV_16U, 1.0, 30000.0);
    cv::Mat(scene * 50.0 + gaussian(kRows, kCols, 40.0, 17)).convertTo(b, CV_16U, 1.0, 30120.0);
    CHECK(temporal_noise(a, b) == Approx(40.0).epsilon(0.10));
  }
  SECTION("8-bit, sigma 1, with the AGC's gain 3 % higher and 2 levels brighter in the second frame") {
    const cv::Mat a = to_8bit(scene + gaussian(kRows, kCols, 1.0, 20));
    cv::Mat b;
    cv::Mat(scene + gaussian(kRows, kCols, 1.0, 21) + 128.0).convertTo(b, CV_8U, 1.03, 2.0);
    // d spans about 0.03 x 45 (the scene's std) = 1.4 levels besides the noise.
    CHECK(temporal_noise(a, b) == Approx(std::sqrt(1.0 + 1.0 / 12.0)).epsilon(0.10));
  }
  SECTION("an object that moved into 10 % of the second frame is ignored") {
    const cv::Mat a = to_8bit(scene + gaussian(kRows, kCols, 3.0, 18));
    cv::Mat b = to_8bit(scene + gaussian(kRows, kCols, 3.0, 19));
    b(cv::Rect(0, 0, kCols / 4, kRows * 2 / 5)).setTo(250);
    CHECK(temporal_noise(a, b, low_gradient_pixels(a, b, {})) == Approx(3.0).epsilon(0.10));
  }
  CHECK(std::isnan(temporal_noise(to_8bit(scene), to_8bit(scene), cv::Mat::zeros(kRows, kCols, CV_8UC1))));
}

TEST_CASE("low-gradient pixels are the flatter half of the usable pixels", "[image_statistics]") {
  const cv::Mat a = to_8bit(smooth_scene(40.0) + power_law_noise(-2.0, 15.0, 21));
  cv::Mat mask(a.size(), CV_8UC1, cv::Scalar(255));
  mask.rowRange(0, 64).setTo(0);
  const cv::Mat low = low_gradient_pixels(a, a, mask);
  const double usable = cv::countNonZero(mask);
  CHECK(cv::countNonZero(low) / usable == Approx(0.5).margin(0.05));
  CHECK(cv::countNonZero(low.rowRange(0, 64)) == 0);
}

TEST_CASE("column stripes of amplitude a give column noise a and no row noise", "[image_statistics]") {
  const double a = 2.0;
  const cv::Mat scene = smooth_scene(30.0) + gaussian(kRows, kCols, 2.0, 31);
  const cv::Mat striped = to_8bit(scene + column_stripes(a, 32));
  CHECK(column_noise(striped) == Approx(a).epsilon(0.10));
  CHECK(row_noise(striped) < 0.2 * a);
  // Rows: the same stripes turned by 90 degrees.
  const cv::Mat rows =
      to_8bit(smooth_scene(30.0, kCols, kRows) + gaussian(kCols, kRows, 2.0, 33) + column_stripes(a, 34, kCols, kRows));
  CHECK(row_noise(cv::Mat(rows.t())) == Approx(a).epsilon(0.10));
  // Without stripes only the noise's trace is left (about 2 / sqrt(256) = 0.13).
  CHECK(column_noise(to_8bit(scene)) < 0.3);
}

TEST_CASE("column noise stays linear below one grey level and ignores a curved scene", "[image_statistics]") {
  // 0.3 grey levels of stripes under 0.5 of temporal noise, rounded to 8 bits.
  const cv::Mat faint = to_8bit(smooth_scene(30.0) + gaussian(kRows, kCols, 0.5, 35) + column_stripes(0.3, 36));
  CHECK(column_noise(faint) == Approx(0.3).epsilon(0.20));
  // A scene varying along the rows with period 40 px: a 9-px box mean would
  // leave (81 - 1)/24 x its curvature, about 1.6 grey levels; the quadratic fit nothing.
  cv::Mat waves(kRows, kCols, CV_64F);
  for (int x = 0; x < kCols; ++x) waves.col(x).setTo(20.0 * std::cos(2 * CV_PI * x / 40.0));
  CHECK(column_noise(waves + gaussian(kRows, kCols, 1.0, 37)) < 0.15);
}

TEST_CASE("column noise ignores masked pixels and stripes of another amplitude there", "[image_statistics]") {
  cv::Mat image = smooth_scene(30.0) + gaussian(kRows, kCols, 1.0, 41) + column_stripes(1.0, 42);
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(255));
  const cv::Rect hot(0, 0, kCols, kRows / 2);
  image(hot) += column_stripes(10.0, 43, kRows / 2, kCols);
  mask(hot).setTo(0);
  CHECK(column_noise(image, mask) == Approx(1.0).epsilon(0.10));
  CHECK(column_noise(image) > 3.0);
}

TEST_CASE("intensity statistics count saturated and zero pixels over the whole image", "[image_statistics]") {
  cv::Mat image(10, 20, CV_8UC1, cv::Scalar(255));  // half at 255
  image.colRange(10, 15).setTo(0);                  // a quarter at 0
  image.colRange(15, 20).setTo(100);                // a quarter at 100
  const IntensityStats s = intensity_stats(image);
  CHECK(s.saturated_fraction == Approx(0.5));
  CHECK(s.zero_fraction == Approx(0.25));
  CHECK(s.mean == Approx(0.5 * 255 + 0.25 * 100));
  CHECK(s.stddev > 100.0);
  CHECK_THROWS_AS(intensity_stats(cv::Mat(4, 4, CV_32F)), Error);
}

namespace {

// Ten 8-bit pairs (the AGC passes 8-bit images through): one scene with
// column stripes, fresh Gaussian noise per frame; pair 5 repeats pair 4 (a
// frozen camera).
void write_noisy_sequence(const std::filesystem::path& root, double sigma, double stripes) {
  AslWriter writer(root);
  const cv::Mat scene = smooth_scene(30.0) + power_law_noise(-2.0, 10.0, 51) + column_stripes(stripes, 52);
  cv::Mat previous;
  for (int i = 0; i < 10; ++i) {
    const cv::Mat left = i == 5 ? previous : to_8bit(scene + gaussian(kRows, kCols, sigma, 100 + i));
    const TimestampNs t = 1'000'000'000 + i * 50'000'000LL;
    writer.add_image(0, t, left);
    writer.add_image(1, t + 1000, to_8bit(scene + gaussian(kRows, kCols, sigma, 200 + i)));
    previous = left;
  }
}

}  // namespace

TEST_CASE("the survey measures every stride-th frame against the next one", "[image_statistics][survey]") {
  TempDir dir;
  const auto root = dir.path() / "noisy";
  write_noisy_sequence(root, 2.0, 1.5);
  ImageStatsOptions options;
  options.datasets = {root};
  options.selection.stride = 2;  // pairs 0, 2, 4, 6, 8; partners 1, 3, 5, 7, 9
  options.progress = 0;
  const auto rows = survey_image_stats(options);
  REQUIRE(rows.size() == 1);
  const ImageStatsRow& r = rows[0];
  CHECK(r.dataset == "noisy");
  CHECK(r.camera == "left");
  CHECK(r.source_bit_depth == 8);
  CHECK(r.frames == 5);
  CHECK(r.frozen_skipped == 0);
  CHECK(r.temporal_noise.n == 4);  // 4-5 is left out: 5 repeats 4
  CHECK(r.temporal_noise.mean == Approx(2.0).epsilon(0.10));
  CHECK(r.temporal_noise_raw.n == 0);  // an 8-bit source has no raw counts of its own
  CHECK(r.column_noise.mean == Approx(1.5).epsilon(0.15));
  CHECK(r.spectrum_slope.n == 5);
  CHECK(r.spectrum_slope.mean < -1.0);
  CHECK(r.saturated_fraction.mean == Approx(0.0).margin(0.01));

  options.right = true;
  options.selection.first = 5;  // 5 (frozen: repeats 4... but 4 is not loaded), 7, 9
  const auto both = survey_image_stats(options);
  REQUIRE(both.size() == 2);
  CHECK(both[1].camera == "right");
  CHECK(both[1].temporal_noise.n == 2);  // 5-6, 7-8; 9 is the last pair
  CHECK(both[1].temporal_noise.mean == Approx(2.0).epsilon(0.10));

  const Json j = to_json(both, options);
  CHECK(j["schema"] == "firebot.image-stats/1");
  CHECK(j["sequences"].size() == 2);
  CHECK(j["sequences"][0]["stats"]["temporal_noise_raw"]["mean"].is_null());
  CHECK(j["method"]["spectrum"]["band_high_cycles_per_px"] == 0.35);
}

TEST_CASE("the survey names a missing or corrupt sequence", "[image_statistics][survey][errors]") {
  TempDir dir;
  ImageStatsOptions options;
  options.progress = 0;
  options.datasets = {dir.path() / "nothere"};
  CHECK_THROWS_WITH(survey_image_stats(options), Catch::Contains("nothere"));
  const auto root = dir.path() / "noisy";
  write_noisy_sequence(root, 2.0, 0.0);
  options.datasets = {root};
  options.selection.first = 20;
  CHECK_THROWS_AS(survey_image_stats(options), DataError);
}
