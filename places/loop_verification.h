#pragma once
// Checking a loop candidate by its features (thesis sec. 4.5.1): the
// descriptors of the two images are matched only within the same node of
// the vocabulary's direct index (features whose words share an ancestor a
// few levels above the words), and the match is judged by eq. 46, the RMS of
// the matched keypoints' coordinate differences: a revisit from nearly the
// same pose sees the same features at nearly the same pixels.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "features/features.h"
#include "places/vocabulary.h"

namespace firebot::places {

struct NodeMatchLimits {
  double ratio = 0.8;              // nearest must be closer than ratio x the second nearest
  double hamming_fraction = 0.25;  // largest Hamming distance, as a share of the descriptor's bits
  double l2_max = 0.7;             // largest L2 distance between unit-length float rows
  // The train row's nearest query row in the node must be the query row
  // too, as the pipelines' bruteforce matcher does with crossCheck: a
  // repeated structure elsewhere in the image otherwise adds matches
  // hundreds of pixels off, and eq. 46 squares them.
  bool cross_check = true;
};

// Matches query rows to train rows: for each query row, the nearest train
// row in the same direct-index node, kept when it is within the distance
// limit, passes the ratio test against the second nearest of that node (a
// node with one train row has no second: the limit alone decides) and,
// with cross_check, has that query row as its own nearest in the node (ties:
// the lower row), so no two matches share a feature (without it several
// query rows may match one train row). queryIdx / trainIdx
// index the rows; sorted by queryIdx.
std::vector<cv::DMatch> match_within_nodes(const cv::Mat& query, const FeatureVector& query_nodes, const cv::Mat& train,
                                           const FeatureVector& train_nodes, DescriptorNorm norm,
                                           const NodeMatchLimits& limits = {});

// Eq. 46: sqrt(1/N sum_i (u1i - u2i)^2 + (v1i - v2i)^2) over the N matched
// keypoint pairs; 0 for N = 0 (no pair, no error: callers check N first).
double rms_error(const std::vector<cv::Point2f>& first, const std::vector<cv::Point2f>& second);
double rms_error(const std::vector<cv::KeyPoint>& query, const std::vector<cv::KeyPoint>& train,
                 const std::vector<cv::DMatch>& matches);

// The matches consistent with one epipolar geometry: RANSAC on the
// fundamental matrix with the benchmark's settings (thesis sec. 4.4.3: 3 px,
// confidence 0.99). Eq. 46 squares each offset, so a few matches hundreds
// of pixels off (a repeated structure elsewhere in the image) outweigh
// dozens of right ones; the right ones of a revisit share the geometry of
// the two poses, the wrong ones do not. Fewer than 8 matches (no model) or a
// degenerate set: none.
struct EpipolarCheck {
  bool enabled = true;
  double threshold_px = 3.0;
  double confidence = 0.99;
};
std::vector<cv::DMatch> epipolar_inliers(const std::vector<cv::KeyPoint>& query, const std::vector<cv::KeyPoint>& train,
                                         const std::vector<cv::DMatch>& matches, const EpipolarCheck& check = {});

struct VerificationLimits {
  double max_rms_px = 20.0;  // thesis table 15
  int min_matches = 12;      // fewer matches say too little about the view
};

struct Verification {
  int node_matches = 0;  // found within the direct-index nodes
  int matches = 0;       // of those, the ones eq. 46 is computed on (after the epipolar check)
  double rms_px = 0;
  bool accepted = false;
  std::string rejected_by;  // "", "matches" or "rms"
};

Verification verify(int matches, double rms_px, const VerificationLimits& limits);

}  // namespace firebot::places
