#pragma once
// Normalised cross-correlation and the NCC template tracker of the gradient
// method (thesis sec. 4.2 and 5.3.1).
//
// The tracker creates the right-image positions itself, which the Matcher
// interface (DMatch: queryIdx -> trainIdx into right.keypoints) cannot return.
// track_ncc() is therefore the real interface; the "ncc" Matcher wraps it and
// can only report a tracked point when the caller supplied right keypoints
// (one within 1 px of the tracked position), see plugins/matchers/ncc.cpp.

#include <opencv2/core.hpp>
#include <vector>

#include "features/features.h"
#include "core/frame.h"

namespace firebot {

// Zero-mean NCC of two equally sized single-channel CV_32F patches:
//   sum((a - mean a)(b - mean b)) / sqrt(sum (a - mean a)^2 * sum (b - mean b)^2)
// in [-1, 1], invariant to b -> gain * b + offset for gain > 0. 0 when either
// patch is flat (the correlation is undefined, and a flat patch cannot be
// tracked). Sizes or types that differ are a ConfigError.
double ncc(const cv::Mat& a, const cv::Mat& b);

enum class NccImage { Gradient, Intensity };

struct NccParams {
  int template_size = 11;  // odd side of the template [px]
  int search_size = 15;    // odd side of the window of template centres searched [px]
  int max_disparity = 0;   // 0: the thesis's window centred at the same (x, y); d > 0 widens it to x - d - r
  double min_ncc = 0.7;    // acceptance threshold of the peak
  InputDepth depth = InputDepth::Bits8;
  NccImage image = NccImage::Gradient;  // the thesis correlates the gradient amplitude image
};

struct TrackedPoint {
  int index = -1;         // into the keypoints given to track_ncc
  cv::Point peak;         // integer centre of the best template position in the right image
  cv::Point2f position;   // in the right image, sub-pixel
  double score = 0.0;     // NCC at the integer peak
};

// For each keypoint: the template around its rounded position in the left
// image is compared with every candidate centre (u, v) in the right image,
// v in [y - r, y + r], u in [x - maxDisparity - r, x + r], r = search_size / 2,
// whose template lies fully inside the image. The best candidate is kept when
// its NCC is >= min_ncc; it is refined to sub-pixel by the vertex of the 2-D
// quadratic through the 3x3 scores around the peak (offset -H^-1 g from the
// central differences g and H); where that neighbourhood is incomplete (peak
// on the window's edge) or not a maximum, by the 1-D parabola
// (s[-1] - s[+1]) / (2 (s[-1] - 2 s[0] + s[+1])) along each axis that has
// both neighbours; offsets are clamped to +-0.5. The
// keypoint's own fractional position is carried over. Keypoints whose template
// leaves the left image, or without an accepted peak, are not returned.
std::vector<TrackedPoint> track_ncc(const Frame& left, const std::vector<cv::KeyPoint>& keypoints, const Frame& right,
                                    const NccParams& params);

}  // namespace firebot
