#include "reports/scoring.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace firebot::report {
namespace {

double clamp_score(double score) { return std::clamp(score, 0.0, 10.0); }

// Best (largest or smallest) value of a metric over the rows of one dataset.
template <typename Get>
std::optional<double> best_of(const std::vector<const ResultRow*>& rows, Get get, bool lower_is_better) {
  std::optional<double> best;
  for (const ResultRow* row : rows) {
    const std::optional<double> value = get(*row);
    if (!value) continue;
    if (!best || (lower_is_better ? *value < *best : *value > *best)) best = value;
  }
  return best;
}

struct ScoreSums {
  double keypoints = 0, efficiency = 0, distribution = 0, real_time = 0;
  std::size_t datasets = 0;
};

}  // namespace

Rating rating_of(double score) {
  if (score >= 10.0) return Rating::Excellent;
  if (score >= 8.5) return Rating::High;
  if (score >= 7.5) return Rating::VeryGood;
  if (score >= 6.5) return Rating::Good;
  if (score >= 5.5) return Rating::Sufficient;
  return Rating::Insufficient;
}

const char* rating_name(Rating rating) {
  switch (rating) {
    case Rating::Insufficient:
      return "Insufficient";
    case Rating::Sufficient:
      return "Sufficient";
    case Rating::Good:
      return "Good";
    case Rating::VeryGood:
      return "Very good";
    case Rating::High:
      return "High";
    case Rating::Excellent:
      return "Excellent";
  }
  return "?";
}

// value / best first: equal values give exactly 1, hence exactly 10.
double proportional_score(double value, double best) {
  if (!(best > 0)) return 0.0;
  return clamp_score(10.0 * (value / best));
}

double inverse_score(double value, double best) {
  if (!(value > 0)) return 10.0;
  return clamp_score(10.0 * (best / value));
}

double realtime_score(double fps, double camera_fps) { return clamp_score(10.0 * (fps / camera_fps)); }

double round_score(double score) { return std::round(score * 100.0) / 100.0; }

std::vector<Candidate> rank_candidates(const MergedRuns& merged, std::size_t top) {
  std::vector<ScoreSums> sums(merged.pipelines.size());
  std::vector<bool> bovw(merged.pipelines.size(), false);
  for (const std::string& dataset : merged.datasets) {
    std::vector<const ResultRow*> rows;
    for (const ResultRow& row : merged.rows)
      if (row.dataset == dataset) rows.push_back(&row);
    const auto kps = best_of(
        rows, [](const ResultRow& r) { return std::optional<double>(r.keypoints); }, false);
    const auto eff = best_of(
        rows, [](const ResultRow& r) { return std::optional<double>(r.efficiency); }, false);
    const auto ent = best_of(
        rows, [](const ResultRow& r) { return r.entropy; }, true);
    for (const ResultRow* row : rows) {
      const auto p = static_cast<std::size_t>(
          std::find(merged.pipelines.begin(), merged.pipelines.end(), row->pipeline) - merged.pipelines.begin());
      ScoreSums& s = sums[p];
      s.keypoints += proportional_score(row->keypoints, kps.value_or(0.0));
      s.efficiency += proportional_score(row->efficiency, eff.value_or(0.0));
      // No inliers at all: nothing is distributed, the worst score.
      s.distribution += row->entropy ? inverse_score(*row->entropy, ent.value_or(0.0)) : 0.0;
      s.real_time += realtime_score(row->fps);
      s.datasets += 1;
      bovw[p] = row->descriptor.has_value();
    }
  }

  std::vector<Candidate> candidates;
  for (std::size_t p = 0; p < merged.pipelines.size(); ++p) {
    const ScoreSums& s = sums[p];
    if (s.datasets == 0) continue;
    const double n = static_cast<double>(s.datasets);
    Candidate c;
    c.pipeline = merged.pipelines[p];
    c.keypoints = round_score(s.keypoints / n);
    c.efficiency = round_score(s.efficiency / n);
    c.distribution = round_score(s.distribution / n);
    c.real_time = round_score(s.real_time / n);
    c.bovw = bovw[p];
    c.mean = round_score((c.keypoints + c.efficiency + c.distribution + c.real_time) / 4.0);
    c.datasets = s.datasets;
    candidates.push_back(c);
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.mean > b.mean; });
  if (candidates.size() > top) candidates.resize(top);
  return candidates;
}

std::vector<std::string> scoring_rule_text() {
  return {
      "The thesis does not say how a metric becomes a score; this report uses the following rule.",
      "Per dataset, relative to the best combination of that dataset:",
      "Number of keypoints = 10 x keypoints / largest keypoints.",
      "Efficiency = 10 x efficiency / largest efficiency.",
      "Distribution of keypoints = 10 x lowest entropy / entropy, with the normalised entropy (eq. 44, P = share of "
      "inliers per bin, which does not grow with the number of inliers); a combination without inliers scores 0.",
      "Real-time = 10 x FPS / 20 (the camera's frame rate), capped at 10.",
      "BoVW compatible = the pipeline has a descriptor (trackers have none, so no vocabulary can be built).",
      "Each score is averaged over the datasets the combination was run on and rounded to 0.01; the rating follows "
      "table 14. Candidates are ranked by the mean of the four numeric scores; the top 6 are shown.",
  };
}

}  // namespace firebot::report
