#pragma once
// Hamming distance and brute-force matching of binary descriptors (CV_8UC1
// rows), written for speed: 64-bit words and the CPU's popcount instruction
// (chosen at run time, a portable fallback otherwise), and cross-check done
// in the same single pass over all pairs (one row of distances at a time, no
// distance matrix is stored).
// Semantics equal cv::BFMatcher(cv::NORM_HAMMING, crossCheck): for each query
// row the first train row of smallest distance; with cross-check a match is
// kept only if that query row is also the first of smallest distance for the
// train row.
// knn_hamming is the k-nearest search of Matcher::knn over the same kernels,
// optionally restricted to given train rows per query row.

#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

namespace firebot::binary {

// Number of differing bits between two byte strings of length `bytes`.
int hamming_distance(const std::uint8_t* a, const std::uint8_t* b, int bytes);

// queryIdx indexes rows of `query`, trainIdx rows of `train`; distance in bits.
// Both must be CV_8UC1 with the same number of columns (Error otherwise).
std::vector<cv::DMatch> match_hamming(const cv::Mat& query, const cv::Mat& train, bool cross_check);

// The train rows one query row may be compared with: called once per query
// row, it appends them (any order, each once) to the empty vector it is given.
using CandidateRows = std::function<void(int query_row, std::vector<int>& train_rows)>;

// For each query row, its k nearest train rows (distance in bits), nearest
// first, ties to the lower train row; fewer when fewer are candidates. With
// `candidates` only those rows are compared, otherwise all of them (the
// fastest path). Same input rules as match_hamming; k >= 1, candidate rows in
// range (Error otherwise).
std::vector<std::vector<cv::DMatch>> knn_hamming(const cv::Mat& query, const cv::Mat& train, int k,
                                                 const CandidateRows& candidates = {});

}  // namespace firebot::binary
