#include "places/precision_recall.h"

#include <algorithm>

namespace firebot::places {

PrPoint evaluate_at(const std::vector<CandidateOutcome>& candidates, std::size_t revisits, double threshold) {
  PrPoint p;
  p.threshold = threshold;
  for (const CandidateOutcome& c : candidates) {
    if (!c.verified || c.score < threshold) continue;
    ++p.accepted;
    p.true_accepted += c.same_place ? 1 : 0;
    p.revisits_found += c.finds_revisit ? 1 : 0;
  }
  if (p.accepted > 0) p.precision = static_cast<double>(p.true_accepted) / static_cast<double>(p.accepted);
  if (revisits > 0) p.recall = static_cast<double>(p.revisits_found) / static_cast<double>(revisits);
  return p;
}

std::vector<PrPoint> precision_recall_curve(const std::vector<CandidateOutcome>& candidates, std::size_t revisits,
                                            int steps) {
  double top = 0;
  for (const CandidateOutcome& c : candidates) top = std::max(top, c.score);
  std::vector<PrPoint> curve;
  const int n = std::max(2, steps);
  for (int k = 0; k < n; ++k) curve.push_back(evaluate_at(candidates, revisits, top * k / (n - 1)));
  return curve;
}

std::optional<PrPoint> best_recall_at_full_precision(const std::vector<CandidateOutcome>& candidates,
                                                     std::size_t revisits) {
  std::optional<PrPoint> best;
  for (const CandidateOutcome& c : candidates) {
    if (!c.verified) continue;
    const PrPoint p = evaluate_at(candidates, revisits, c.score);
    if (!p.precision || *p.precision < 1.0) continue;
    const double recall = p.recall.value_or(0.0);
    const double best_recall = best ? best->recall.value_or(0.0) : -1.0;
    if (recall > best_recall || (recall == best_recall && p.threshold > best->threshold)) best = p;
  }
  return best;
}

}  // namespace firebot::places
