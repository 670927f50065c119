#pragma once
// The thesis's loop-candidate experiment (secs. 4.5.1, 5.5.1; table 15,
// fig. 5.20) on one sequence, measured against its ground truth:
//
//   every N-th left image -> bag-of-words vector and direct index
//   -> similarity of every pair of images (eq. 45 or the L1 score)
//   -> per query image, the best-scoring EARLIER image at least min_gap_s
//      older (a slow robot sees nearly the same view for a while)
//   -> descriptors matched within direct-index nodes, the matches that
//      share one epipolar geometry (RANSAC, switchable), eq. 46's RMS of
//      their coordinates; accepted when over the score threshold and the
//      RMS and the number of matches pass
//   -> with ground truth: each candidate true or false (camera centres and
//      optical axes close), revisits, precision, recall and their curve.
//
// `firebot loops` is this call plus places/loop_outputs.h.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "features/pipeline.h"
#include "places/loop_verification.h"
#include "places/place_features.h"
#include "places/place_ground_truth.h"
#include "places/precision_recall.h"
#include "places/vocabulary.h"

namespace firebot::places {

struct LoopBenchmarkOptions {
  std::filesystem::path dataset;
  std::string vocabulary_name = "vocabulary";  // the file, for messages
  std::size_t every = 10;                      // every N-th pair (keyframes are about this sparse)
  double min_gap_s = 1.5;                      // candidates at least this much older than the query
  double score_threshold = 0.095;              // thesis table 15
  int levels_up = 2;                           // direct index: nodes this many levels above the words
  NodeMatchLimits match;
  EpipolarCheck epipolar;  // off: eq. 46 over every node match
  VerificationLimits verification;
  SamePlaceLimits same_place;   // a true candidate: centres and axes this close
  double revisit_gap_s = 10.0;  // a revisit: an earlier image of the same place this much older
  int curve_steps = 40;
  PlaceFeatureOptions features;
};

struct LoopImage {
  int number = 0;              // position among the images used (the table's image numbers)
  std::size_t pair_index = 0;  // index into the dataset's pairs
  TimestampNs t_ns = 0;
  int keypoints = 0;
  std::optional<CameraPlace> place;  // from the ground truth
  bool revisit = false;              // an earlier image shows this place, more than revisit_gap_s before
};

// The best earlier image of one query image and what the checks said.
struct LoopCandidate {
  int query = 0, match = 0;  // LoopImage::number
  double score = 0;
  double time_difference_s = 0;
  Verification verification;
  std::optional<double> distance_m, heading_deg;  // with ground truth for both images
  std::optional<bool> same_place;
  bool finds_revisit = false;  // the query is a revisit, this is one of its old views
};

struct LoopBenchmarkResult {
  std::vector<LoopImage> images;
  cv::Mat similarity;                     // CV_64F, images x images, symmetric, 1 on the diagonal
  std::vector<LoopCandidate> candidates;  // one per query image that has an old enough earlier image
  std::size_t frozen_skipped = 0;
  bool has_ground_truth = false;
  std::size_t revisits = 0;
  PrPoint at_threshold;  // summary at options.score_threshold
  std::vector<PrPoint> curve;
  std::optional<PrPoint> best_at_full_precision;
  // The same by the score alone, every candidate counted as verified: how
  // well the bag of words ranks places, apart from eq. 46's limit.
  std::vector<PrPoint> score_only_curve;
  std::optional<PrPoint> score_only_best;
  std::vector<std::string> warnings;  // e.g. another pipeline with the same descriptor
  double seconds = 0;
};

// ConfigError (naming the vocabulary and both descriptors) when the
// vocabulary was trained for another descriptor; DataError for a missing
// dataset or one without pairs; ConfigError for options out of range.
LoopBenchmarkResult run_loop_benchmark(const Vocabulary& vocabulary, const Pipeline& pipeline,
                                       const Json& pipeline_json, const LoopBenchmarkOptions& options);

// The outcome of each candidate, for places/precision_recall.h; with
// `score_only` every candidate counts as verified.
std::vector<CandidateOutcome> outcomes(const std::vector<LoopCandidate>& candidates, bool score_only = false);

}  // namespace firebot::places
