#pragma once
// Comparing a benchmark run with a stored one (reports/baselines/). Quality
// metrics may not get worse beyond a tolerance; speed is compared only as the
// ratio to the reference pipeline of the same run, never as absolute time,
// because CI machines differ. Keypoint and match counts may not move either
// way beyond a tolerance: on the same frames a different count means the
// detector or matcher changed, which the rates alone can hide (fewer
// keypoints and fewer matches keep the match rate).

#include <string>
#include <vector>

#include "core/params.h"

namespace firebot {

struct BaselineTolerances {
  double rate_abs = 0.02;        // match rate, recall, efficiency, true/inlier precision: absolute drop
  double entropy_rel = 0.10;     // entropy (lower is better): relative rise
  double speed_ratio_rel = 1.0;  // speed_ratio (lower is better): relative rise; generous, timings are noisy
  // keypoints, keypoints_right, matches (per-pair means): relative change
  // either way; correct_matches (RANSAC inliers): relative drop only.
  double count_rel = 0.05;
};

struct BaselineChange {
  std::string dataset;
  std::string pipeline;
  std::string metric;
  double baseline = 0.0;
  double current = 0.0;
  double allowed = 0.0;  // the bound that was crossed: the worst (or, for "fell", lowest; "rose", highest) value accepted
  std::string problem;   // "worse"; "fell" or "rose" for a count that may not move; "missing from the run"
};

// Every dataset x pipeline of the baseline must be in the run and within the
// tolerances on every compared metric the baseline has. Results only in the
// run are ignored.
std::vector<BaselineChange> compare_to_baseline(const Json& run, const Json& baseline,
                                                const BaselineTolerances& tolerances);

// A fixed-width table of the changes, for the terminal.
std::string format_changes(const std::vector<BaselineChange>& changes);

}  // namespace firebot
