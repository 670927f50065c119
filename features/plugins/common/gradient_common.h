#pragma once
// Shared pieces of the gradient-based feature method (thesis sec. 4.2): the
// Sobel gradient amplitude image, used both to select features and as the
// image the NCC tracker correlates ("template matching via cross-correlation
// on the gradient image").

#include <opencv2/core.hpp>

namespace firebot {

// sqrt(Gx^2 + Gy^2) of the 3x3 Sobel derivatives, CV_32FC1, same size as
// `image` (CV_8UC1 or CV_16UC1; anything else is a ConfigError). Borders are
// replicated, so the outermost pixels see a zero derivative across the border.
cv::Mat gradient_magnitude(const cv::Mat& image);

}  // namespace firebot

#include <cstdint>
#include <vector>

namespace firebot {

struct GradientFeatureParams {
  double global_offset = 15.0;  // added to each block's median amplitude
  double min_distance = 15.0;   // accepted features are at least this far apart [px]
  int block_size = 32;          // side of the square blocks [px]
  std::uint32_t seed = 0;       // order in which the non-maximum candidates are tried
};

// Per block: globalOffset + median of the amplitudes of the usable pixels of
// the block (mean of the two middle values for an even count), CV_64FC1 with
// one element per block (ceil(rows / blockSize) x ceil(cols / blockSize);
// the last row/column of blocks may be smaller). A block without usable pixels
// gets +infinity (no candidates). `mask` is empty or CV_8UC1 of the same size.
cv::Mat block_thresholds(const cv::Mat& magnitude, const cv::Mat& mask, int block_size, double global_offset);

// The selection of sec. 4.2 on a gradient amplitude image (CV_32FC1):
// candidates are usable pixels strictly above their block's threshold; first
// every block's maximum candidate is placed (strongest first), then all other
// candidates of the image in a random order drawn from `seed`, each accepted
// only if no accepted feature lies closer than min_distance (the exclusion
// discs reach across block borders). response = amplitude, size = 11 (the
// thesis's tracking template), octave 0.
std::vector<cv::KeyPoint> select_gradient_features(const cv::Mat& magnitude, const cv::Mat& mask,
                                                   const GradientFeatureParams& params);

}  // namespace firebot
