// Tests of the fast PNG encoder (datasets/png_writer.h): every image must
// come back bit-identical through libpng (cv::imdecode), on each of the
// encoder's paths: Huffman-coded, stored (incompressible data), a code that
// needs its length limit, and alphabets with a single symbol.

#include <catch2/catch.hpp>

#include <algorithm>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/error.h"
#include "datasets/png_writer.h"
#include "tests/tests_support.h"

using namespace firebot;

namespace {

cv::Mat decode(const std::vector<std::uint8_t>& png) {
  return cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1, const_cast<std::uint8_t*>(png.data())),
                      cv::IMREAD_UNCHANGED);
}

bool identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

// A 16-bit thermal-like image: a smooth ramp with Gaussian noise of a few counts.
cv::Mat thermal_like(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 12.0);
  cv::Mat image(height, width, CV_16UC1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(
          std::clamp(21000.0 + 20.0 * x + 7.0 * y + noise(rng), 0.0, 65535.0));
  return image;
}

}  // namespace

TEST_CASE("png: 16-bit thermal-like images round-trip and compress") {
  const cv::Mat image = thermal_like(640, 512, 1);
  const std::vector<std::uint8_t> png = encode_png(image);
  CHECK(identical(decode(png), image));
  // Huffman coding of the Sub-filtered bytes: well below the raw 2 bytes per pixel.
  CHECK(png.size() < static_cast<std::size_t>(image.total()) * 2 * 3 / 4);
  std::vector<std::uint8_t> reference;
  REQUIRE(cv::imencode(".png", image, reference));
  INFO("ours " << png.size() << " bytes, cv::imencode " << reference.size());
  CHECK(png.size() < reference.size() * 11 / 10);  // within 10 % of OpenCV's LZ77 + Huffman
}

TEST_CASE("png: 8-bit images, odd sizes, one pixel") {
  std::mt19937 rng(2);
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(3, 7), cv::Size(333, 21)}) {
    cv::Mat image(size, CV_8UC1);
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((x * 3 + y) & 0xff);
    INFO(size);
    CHECK(identical(decode(encode_png(image)), image));
  }
  const cv::Mat one(1, 1, CV_16UC1, cv::Scalar(54321));
  CHECK(identical(decode(encode_png(one)), one));
}

TEST_CASE("png: a constant image (one literal besides the end of block)") {
  const cv::Mat flat(64, 80, CV_16UC1, cv::Scalar(20500));
  const std::vector<std::uint8_t> png = encode_png(flat);
  CHECK(identical(decode(png), flat));
  CHECK(png.size() < 1500);  // ~1 bit per byte
}

TEST_CASE("png: incompressible data falls back to stored blocks") {
  std::mt19937 rng(3);
  cv::Mat noise(300, 400, CV_16UC1);  // 240 KB of raw bytes: several 64 KB stored blocks
  for (int y = 0; y < noise.rows; ++y)
    for (int x = 0; x < noise.cols; ++x) noise.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(rng());
  const std::vector<std::uint8_t> png = encode_png(noise);
  CHECK(identical(decode(png), noise));
  // No expansion beyond the filter bytes (one per row) and the block and chunk headers.
  CHECK(png.size() < noise.total() * 2 + static_cast<std::size_t>(noise.rows) + 100);
}

TEST_CASE("png: skewed byte frequencies need the 15-bit code length limit") {
  // Filtered bytes with Fibonacci frequencies (symbol k appears fib(k + 1)
  // times) make an unrestricted Huffman tree about 24 levels deep.
  std::vector<std::uint8_t> deltas;
  std::uint64_t a = 1, b = 1;
  for (int k = 0; k < 24; ++k) {
    deltas.insert(deltas.end(), a, static_cast<std::uint8_t>(k));
    const std::uint64_t c = a + b;
    a = b;
    b = c;
  }
  std::shuffle(deltas.begin(), deltas.end(), std::mt19937(4));
  const int width = 1000, height = static_cast<int>((deltas.size() + width - 1) / width);
  cv::Mat image(height, width, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < height; ++y) {
    std::uint8_t value = 0;  // the Sub filter's left neighbour of x = 0 is 0
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      value = static_cast<std::uint8_t>(value + (i < deltas.size() ? deltas[i] : 0));
      image.at<std::uint8_t>(y, x) = value;
    }
  }
  CHECK(identical(decode(encode_png(image)), image));
}

TEST_CASE("png: bad input and unwritable files give clear errors") {
  CHECK_THROWS_AS(encode_png(cv::Mat()), ConfigError);
  CHECK_THROWS_AS(encode_png(cv::Mat(4, 4, CV_32FC1, cv::Scalar(0))), ConfigError);
  CHECK_THROWS_AS(encode_png(cv::Mat(4, 4, CV_8UC3, cv::Scalar(0))), ConfigError);
  firebot::testing::TempDir dir;
  const auto missing = dir.path() / "no_such_folder" / "x.png";
  try {
    write_png(missing, cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)));
    FAIL("no error");
  } catch (const DataError& e) {
    CHECK_THAT(e.what(), Catch::Contains("no_such_folder"));
  }
  const auto ok = dir.path() / "x.png";
  const cv::Mat image = thermal_like(32, 24, 5);
  write_png(ok, image);
  CHECK(identical(cv::imread(ok.string(), cv::IMREAD_UNCHANGED), image));
}
