#pragma once
// Brute-force matching of float descriptors (CV_32FC1 rows: SIFT, SURF, CNN)
// by Euclidean distance, written for speed: eight query rows against one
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
// knn_l2 is the k-nearest search of Matcher::knn over the same kernels,
// optionally restricted to given train rows per query row.

#include <functional>
#include <opencv2/core.hpp>
#include <vector>

namespace firebot::l2 {

// Squared Euclidean distance of two float rows of length `size`. Bit for bit
// the value every matcher here computes for that pair, on every CPU path.
float squared_distance(const float* a, const float* b, int size);

// queryIdx indexes rows of `query`, trainIdx rows of `train`. Both must be
// CV_32FC1 with the same number of columns (Error otherwise).
std::vector<cv::DMatch> match_l2(const cv::Mat& query, const cv::Mat& train, bool cross_check);

// The train rows one query row may be compared with: called once per query
// row, it appends them (any order, each once) to the empty vector it is given.
using CandidateRows = std::function<void(int query_row, std::vector<int>& train_rows)>;

// For each query row, its k nearest train rows, nearest first, ties (equal
// distance as returned: sqrt of squared_distance, in float) to the lower train
// row; fewer when fewer are candidates. A pair whose distance is not finite
// (NaN or infinite descriptors) is never returned. With `candidates` only
// those rows are compared, otherwise all of them (the blocked fast path).
// Same input rules as match_l2; k >= 1, candidate rows in range (Error
// otherwise).
std::vector<std::vector<cv::DMatch>> knn_l2(const cv::Mat& query, const cv::Mat& train, int k,
                                            const CandidateRows& candidates = {});

}  // namespace firebot::l2
