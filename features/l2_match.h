#pragma once
// Brute-force matching of float descriptors (CV_32FC1 rows: SIFT, SURF, CNN)
// by Euclidean distance, written for speed: four query rows against one
// train row at a time with eight independent partial sums per row (which
// the compiler turns into vector registers; an AVX2 copy is chosen at run
// time), and cross-check done in the same single pass over all pairs, as
// features/hamming.h does for binary descriptors.
// Why: cv::BFMatcher(NORM_L2, crossCheck) took ~90 % of a SURF or CNN stereo
// pair's matching time (69 ms for 1200 x 1200 128-d descriptors here).
// Semantics equal cv::BFMatcher(cv::NORM_L2, crossCheck): for each query row
// the first train row of smallest distance; with cross-check a match is kept
// only if that query row is also the first of smallest distance for the
// train row. Distances are Euclidean (not squared). The sums are taken in a
// different order than OpenCV's, so distances agree to float rounding and
// only exact near-ties could pick another row.

#include <opencv2/core.hpp>
#include <vector>

namespace firebot::l2 {

// Squared Euclidean distance of two float rows of length `size`.
float squared_distance(const float* a, const float* b, int size);

// queryIdx indexes rows of `query`, trainIdx rows of `train`. Both must be
// CV_32FC1 with the same number of columns (Error otherwise).
std::vector<cv::DMatch> match_l2(const cv::Mat& query, const cv::Mat& train, bool cross_check);

}  // namespace firebot::l2
