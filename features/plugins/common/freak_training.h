#pragma once
// FREAK (Alahi, Ortiz, Vandergheynst, CVPR 2012): the retinal sampling
// pattern, its sampling at a keypoint, and the training that selects the 512
// test pairs. The descriptor plugin (features/plugins/descriptors/freak.cpp) and the
// `firebot train-freak` command both use this file, so the pairs are always
// trained on exactly the intensities the descriptor compares.
//
// The pattern, written from the paper's description (sec. 4.1, fig. 4):
// 43 points = 7 concentric rings of 6 points + the centre. The ring radii
// shrink geometrically towards the centre (the density of receptive fields
// grows towards the fovea): r_k = R * 2^(-k/2), k = 0..6, R = 2/3 (so the
// innermost ring is R/8). Every other ring is turned by 30 degrees (the
// hexagonal packing of the paper's figure). Each point's receptive field has
// sigma = r_k / 2 (the centre takes the innermost ring's), so neighbouring
// fields on a ring (chord r_k) and between rings overlap, as the paper wants.
// Units: pixels / patternScale; R = 2/3 makes patternScale mean what it means
// in OpenCV's FREAK (outer ring at 2/3 patternScale for the smallest keypoint).
//
// Smoothing of each receptive field: the mean over the square of half-width
// round(sigma) px from an integral image (the box approximation of the
// Gaussian that the paper's implementation uses), at the rounded point.

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace firebot::freak {

constexpr int kRings = 7;
constexpr int kPointsPerRing = 6;
constexpr int kPoints = kRings * kPointsPerRing + 1;   // 43
constexpr int kCandidatePairs = kPoints * (kPoints - 1) / 2;  // 903
constexpr int kDescriptorPairs = 512;                  // 64 bytes
constexpr int kOrientationPairs = 45;
// Keypoint size that gets the pattern at patternScale (OpenCV's smallest).
constexpr double kReferenceKeypointSize = 7.0;

struct RetinaPoint {
  double x, y, sigma;  // pattern units (pixels / patternScale)
};

using PointIndexPair = std::pair<int, int>;

// The 43 points: index 0..5 outer ring ... 36..41 innermost ring, 42 centre.
const std::array<RetinaPoint, kPoints>& retina_pattern();
// The 45 pairs of eq. 3: in each of the five outer rings the pairs (i, i+2)
// and (i, i+3) (mod 6), a set symmetric about the centre, long-range (chord
// >= sqrt(3) r) and with no pair across rings of different blur.
const std::array<PointIndexPair, kOrientationPairs>& orientation_pairs();
// All 903 pairs (i < j) in lexicographic order: the training candidates.
std::vector<PointIndexPair> all_point_pairs();

struct SamplingOptions {
  double pattern_scale = 15.0;
  int n_octaves = 4;              // scales 1 .. 2^nOctaves of the pattern
  bool scale_normalized = true;   // pattern grows with the keypoint size
  bool orientation_normalized = true;
};

// Receptive-field means of the 43 points around keypoints of one image.
class RetinaSampler {
 public:
  // `image`: CV_8UC1 or CV_16UC1 (raw counts).
  RetinaSampler(const cv::Mat& image, const SamplingOptions& options);

  // The 43 means at `keypoint`, the pattern turned by the orientation of
  // eq. 3 when orientation_normalized (kp.angle is then set to it, in degrees,
  // OpenCV's convention; otherwise left alone and unused). false, and
  // `keypoint` untouched, when any receptive field leaves the image or the
  // keypoint is larger than the largest pattern scale.
  bool sample(cv::KeyPoint& keypoint, std::array<float, kPoints>& means) const;

  // The orientation (radians, image coordinates) from the means of the
  // unrotated pattern: atan2 of eq. 3's sum of (I_a - I_b)(P_a - P_b)/|P_a - P_b|.
  static double orientation(const std::array<float, kPoints>& unrotated_means);

 private:
  bool sample_at(cv::Point2f centre, double scale, double angle, std::array<float, kPoints>& means) const;
  cv::Mat integral_;  // CV_64FC1, (rows+1) x (cols+1)
  SamplingOptions options_;
};

// FREAK's test: 1 if I(P_a) - I(P_b) > 0 (thesis eq. 72 with FREAK's tau).
// Bit i (LSB-first in byte i / 8) for pairs[i], i < pairs.size().
void freak_tests(const std::array<float, kPoints>& means, const std::vector<PointIndexPair>& pairs,
                 std::uint8_t* out);

// ---- training --------------------------------------------------------------

struct TrainingOptions {
  int pairs = kDescriptorPairs;
  double initial_threshold = 0.2;  // |correlation| a kept pair must stay below
  double threshold_step = 0.02;    // raised by this until `pairs` are kept
};

struct TrainingResult {
  std::vector<PointIndexPair> pairs;  // in selection order (coarse to fine)
  double threshold = 0.0;             // the final correlation threshold
  int keypoints = 0;                  // rows of the test matrix
  std::vector<int> keypoints_per_image;  // train_pairs only: rows each image gave
};

// The paper's selection (sec. 4.3) on a test matrix: one row per training
// keypoint, one column per candidate pair (CV_8UC1, values 0/1). Columns are
// sorted by |mean - 0.5| (ties: lower index first), then greedily kept when
// their |Pearson correlation| with every kept column is below the threshold;
// if fewer than options.pairs are kept the threshold is raised and the
// selection restarts. Constant columns are never kept. Returns the kept column
// indices as pairs of `candidates`. Error when no threshold below 1 gets there
// (too few or too uniform keypoints). Deterministic.
TrainingResult select_pairs(const cv::Mat& tests, const std::vector<PointIndexPair>& candidates,
                            const TrainingOptions& options = {});

// |Pearson correlation| of two 0/1 columns of `tests` (0 when one is constant).
double column_correlation(const cv::Mat& tests, int column_a, int column_b);

// The test matrix of all 903 candidates over `keypoints` of `image`; keypoints
// the pattern does not fit are skipped (the returned matrix has fewer rows).
cv::Mat candidate_tests(const cv::Mat& image, std::vector<cv::KeyPoint> keypoints, const SamplingOptions& options);

struct TrainingSetOptions {
  SamplingOptions sampling;
  TrainingOptions selection;
  int max_keypoints = 50000;          // over all images (the paper used 50000)
  int keypoints_per_image = 1000;     // ORB detector, nFeatures
};

// Detects ORB keypoints (with their sizes) on each 8-bit image, stacks their
// candidate tests (at most max_keypoints rows, taken image by image) and
// selects the pairs.
TrainingResult train_pairs(const std::vector<cv::Mat>& images, const TrainingSetOptions& options);

}  // namespace firebot::freak
