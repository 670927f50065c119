#pragma once
// Test images and ground-truth scores for feature plugins: textured images
// (8-bit and thermal-like 16-bit), known warps, repeatability and matching
// score with the truth taken from the warp (as in Mikolajczyk & Schmid's
// protocol and OpenCV's invariance tests).

#include <opencv2/core.hpp>
#include <vector>

#include "core/frame.h"

namespace firebot::testing {

// Deterministic texture: smoothed noise at several scales plus discs,
// rectangles and lines, so blob, corner and edge detectors all find features.
cv::Mat textured_image(cv::Size size, unsigned seed = 1);
// The same texture mapped to thermal-like raw counts 20500-33000 (CV_16UC1).
cv::Mat textured_image16(cv::Size size, unsigned seed = 1);

// A Frame around `image`: CV_16UC1 -> raw16 (img8 = linear map of its range),
// CV_8UC1 -> img8 and raw16 = the 8-bit values widened. No mask.
Frame make_frame(const cv::Mat& image);

// Homographies.
cv::Matx33d rotation_scale_about_center(cv::Size size, double degrees, double scale);
cv::Matx33d translation(double dx, double dy);
// The image warped by H (linear interpolation, black outside).
cv::Mat warp(const cv::Mat& image, const cv::Matx33d& H);
cv::Mat add_gaussian_noise(const cv::Mat& image, double sigma, unsigned seed = 2);

cv::Point2f apply(const cv::Matx33d& H, const cv::Point2f& p);

// Share of keypoints of A that land inside B (after H, `border` px margin) and
// have a keypoint of B within `tolerance_px`. 0 when none land inside.
double repeatability(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b, const cv::Matx33d& H,
                     cv::Size size_b, double tolerance_px = 2.5, int border = 0);

// Correct matches (queryIdx in A, trainIdx in B, |H a - b| <= tolerance) divided
// by the number of A keypoints that land inside B.
double matching_score(const std::vector<cv::KeyPoint>& a, const std::vector<cv::KeyPoint>& b,
                      const std::vector<cv::DMatch>& matches, const cv::Matx33d& H, cv::Size size_b,
                      double tolerance_px = 2.5);

}  // namespace firebot::testing
