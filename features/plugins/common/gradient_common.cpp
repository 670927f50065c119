#include "features/plugins/common/gradient_common.h"

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace firebot {

cv::Mat gradient_magnitude(const cv::Mat& image) {
  if (image.empty()) throw ConfigError("gradient: empty image");
  if (image.type() != CV_8UC1 && image.type() != CV_16UC1)
    throw ConfigError("gradient: image must be CV_8UC1 or CV_16UC1");
  // Float derivatives: a 16-bit Sobel response exceeds the range of 16-bit ints.
  cv::Mat gx, gy, magnitude;
  cv::Sobel(image, gx, CV_32F, 1, 0, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(image, gy, CV_32F, 0, 1, 3, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::magnitude(gx, gy, magnitude);
  return magnitude;
}

}  // namespace firebot

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace firebot {
namespace {

double median_of(std::vector<float>& values) {
  const std::size_t n = values.size();
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(values.begin(), middle, values.end());
  const double upper = *middle;
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), middle);
  return 0.5 * (lower + upper);
}

cv::Rect block_rect(int block_row, int block_col, int block_size, cv::Size image) {
  const cv::Rect block(block_col * block_size, block_row * block_size, block_size, block_size);
  return block & cv::Rect(0, 0, image.width, image.height);
}

void check_inputs(const cv::Mat& magnitude, const cv::Mat& mask, int block_size) {
  if (magnitude.empty() || magnitude.type() != CV_32FC1)
    throw ConfigError("gradient features: the amplitude image must be a non-empty CV_32FC1");
  if (!mask.empty() && (mask.size() != magnitude.size() || mask.type() != CV_8UC1))
    throw ConfigError("gradient features: mask must be CV_8UC1 and the size of the image");
  if (block_size < 1) throw ConfigError("gradient features: blockSize must be at least 1");
}

// Occupancy map of the accepted features' exclusion discs.
class FeatureMap {
 public:
  FeatureMap(cv::Size size, double min_distance)
      : blocked_(size, CV_8UC1, cv::Scalar(0)), radius_(static_cast<int>(std::ceil(min_distance))),
        min_distance_sq_(min_distance * min_distance) {}

  bool is_free(int row, int col) const { return blocked_.at<std::uint8_t>(row, col) == 0; }

  // Blocks every pixel closer than min_distance to (row, col).
  void place(int row, int col) {
    for (int dy = -radius_; dy <= radius_; ++dy) {
      const int y = row + dy;
      if (y < 0 || y >= blocked_.rows) continue;
      for (int dx = -radius_; dx <= radius_; ++dx) {
        const int x = col + dx;
        if (x < 0 || x >= blocked_.cols) continue;
        if (static_cast<double>(dx * dx + dy * dy) < min_distance_sq_) blocked_.at<std::uint8_t>(y, x) = 1;
      }
    }
  }

 private:
  cv::Mat blocked_;
  int radius_;
  double min_distance_sq_;
};

struct Candidate {
  int row, col;
  float amplitude;
};

}  // namespace

cv::Mat block_thresholds(const cv::Mat& magnitude, const cv::Mat& mask, int block_size, double global_offset) {
  check_inputs(magnitude, mask, block_size);
  const int block_rows = (magnitude.rows + block_size - 1) / block_size;
  const int block_cols = (magnitude.cols + block_size - 1) / block_size;
  cv::Mat thresholds(block_rows, block_cols, CV_64FC1);
  std::vector<float> values;
  for (int br = 0; br < block_rows; ++br) {
    for (int bc = 0; bc < block_cols; ++bc) {
      const cv::Rect block = block_rect(br, bc, block_size, magnitude.size());
      values.clear();
      for (int row = block.y; row < block.y + block.height; ++row) {
        const float* amplitude = magnitude.ptr<float>(row);
        const std::uint8_t* usable_row = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(row);
        for (int col = block.x; col < block.x + block.width; ++col)
          if (usable_row == nullptr || usable_row[col] != 0) values.push_back(amplitude[col]);
      }
      thresholds.at<double>(br, bc) =
          values.empty() ? std::numeric_limits<double>::infinity() : global_offset + median_of(values);
    }
  }
  return thresholds;
}

std::vector<cv::KeyPoint> select_gradient_features(const cv::Mat& magnitude, const cv::Mat& mask,
                                                   const GradientFeatureParams& params) {
  const cv::Mat thresholds = block_thresholds(magnitude, mask, params.block_size, params.global_offset);
  if (params.min_distance < 0.0) throw ConfigError("gradient features: minDistance must not be negative");

  // Candidates of every block, its maximum (first in raster order on ties) apart.
  std::vector<Candidate> block_maxima, others, in_block;
  for (int br = 0; br < thresholds.rows; ++br) {
    for (int bc = 0; bc < thresholds.cols; ++bc) {
      const cv::Rect block = block_rect(br, bc, params.block_size, magnitude.size());
      const double threshold = thresholds.at<double>(br, bc);
      in_block.clear();
      std::size_t best = 0;
      for (int row = block.y; row < block.y + block.height; ++row) {
        const float* amplitudes = magnitude.ptr<float>(row);
        const std::uint8_t* usable_row = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(row);
        for (int col = block.x; col < block.x + block.width; ++col) {
          const float amplitude = amplitudes[col];
          if (!(amplitude > threshold) || (usable_row != nullptr && usable_row[col] == 0)) continue;
          if (!in_block.empty() && amplitude > in_block[best].amplitude) best = in_block.size();
          in_block.push_back({row, col, amplitude});
        }
      }
      for (std::size_t i = 0; i < in_block.size(); ++i) (i == best ? block_maxima : others).push_back(in_block[i]);
    }
  }
  // Strongest block maximum first: where two maxima of neighbouring blocks lie
  // within minDistance, the stronger one wins (stable sort keeps block order on ties).
  std::stable_sort(block_maxima.begin(), block_maxima.end(),
                   [](const Candidate& a, const Candidate& b) { return a.amplitude > b.amplitude; });
  // "The remaining candidates then have equal chance": a uniform shuffle of
  // all of them. Fisher-Yates with mt19937 written out, because std::shuffle's
  // sequence differs between standard libraries and results must not.
  std::mt19937 rng(params.seed);
  for (std::size_t i = others.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(rng() % i);
    std::swap(others[i - 1], others[j]);
  }

  FeatureMap map(magnitude.size(), params.min_distance);
  std::vector<cv::KeyPoint> keypoints;
  for (const auto* list : {&block_maxima, &others}) {
    for (const Candidate& c : *list) {
      if (!map.is_free(c.row, c.col)) continue;
      map.place(c.row, c.col);
      keypoints.emplace_back(cv::Point2f(static_cast<float>(c.col), static_cast<float>(c.row)), 11.0f, -1.0f,
                             c.amplitude, 0);
    }
  }
  return keypoints;
}

}  // namespace firebot
