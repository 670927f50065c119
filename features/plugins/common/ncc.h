#pragma once
// Normalised cross-correlation and the NCC template tracker of the gradient
// method (thesis sec. 4.2 and 5.3.1).
//
// The tracker creates the right-image positions itself: the "ncc" Matcher's
// track() returns them as right keypoints; its match(), whose DMatch must
// point into given right keypoints, reports a tracked point only when one
// lies within 1 px of it (features/plugins/matchers/ncc.cpp).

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
//
// With `starts` (one per keypoint; empty = none) the window of candidates is
// the same but placed around the rounded start instead of the keypoint's own
// position: v in [sy - r, sy + r], u in [sx - maxDisparity - r, sx + r] (SLAM:
// where a map point or the last disparity predicts it). The template is still
// the left one. A keypoint whose start is not finite, or whose coordinates
// exceed 2^24 px in size (beyond any image), is not tracked.
std::vector<TrackedPoint> track_ncc(const Frame& left, const std::vector<cv::KeyPoint>& keypoints, const Frame& right,
                                    const NccParams& params, const std::vector<cv::Point2f>& starts = {});

}  // namespace firebot
