#pragma once
// Precision and recall of loop candidates over the score threshold.
//
// Every query image has one candidate, its best-scoring earlier image. At a
// threshold t the accepted candidates are those scoring >= t that passed the
// feature check (places/loop_verification.h); precision is the share of them
// that show the same place (ground truth), recall the share of the revisits
// (query images that have an earlier image of the same place long enough
// ago) whose accepted candidate finds that revisit.

#include <cstddef>
#include <optional>
#include <vector>

namespace firebot::places {

// What one query's candidate is, for counting.
struct CandidateOutcome {
  double score = 0;
  bool verified = false;       // passed the feature check
  bool same_place = false;     // ground truth: the two images show one place
  bool finds_revisit = false;  // the query is a revisit and this candidate is one of its old views
};

struct PrPoint {
  double threshold = 0;
  std::size_t accepted = 0, true_accepted = 0, revisits_found = 0;
  std::optional<double> precision;  // none when nothing is accepted
  std::optional<double> recall;     // none when there are no revisits
};

PrPoint evaluate_at(const std::vector<CandidateOutcome>& candidates, std::size_t revisits, double threshold);

// `steps` thresholds evenly from 0 to the highest score (both included).
std::vector<PrPoint> precision_recall_curve(const std::vector<CandidateOutcome>& candidates, std::size_t revisits,
                                            int steps = 40);

// The threshold with the highest recall among those where every accepted
// candidate is true (precision 1.0, something accepted), tried at every
// candidate's own score; of equal recalls the highest threshold (the
// safest). None when no threshold reaches precision 1.0.
std::optional<PrPoint> best_recall_at_full_precision(const std::vector<CandidateOutcome>& candidates,
                                                     std::size_t revisits);

}  // namespace firebot::places
