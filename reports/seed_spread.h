#pragma once
// The spread of a sweep's results over seeds (`firebot report` on the
// merged runs of `firebot sweep`, README "Running large sweeps"): datasets
// whose names differ only in a trailing "-s<seed>" (garage-hot-s1,
// garage-hot-s2, ...) are seeds of one group, and so are SLAM output folders
// <config>/<dataset>-s<seed>. For each group with two or more seeds: mean,
// standard deviation (sample, n - 1), minimum and maximum of every metric of
// tables 10-12 per pipeline, and of the SLAM's ATE.

#include <optional>
#include <string>
#include <vector>

#include "reports/run_file.h"
#include "reports/slam_run.h"

namespace firebot::report {

// "garage-hot-s12" -> "garage-hot"; none when the name has no "-s<digits>" end.
std::optional<std::string> seed_group(const std::string& name);

struct Spread {
  std::size_t n = 0;
  double mean = 0, std = 0, min = 0, max = 0;  // std: sample (n - 1); 0 for n = 1
};
// Of the values given (n = 0 for none).
Spread spread_of(const std::vector<double>& values);

struct SpreadRow {
  std::string group;            // the dataset group, or "<config>/<group>" for SLAM
  std::string pipeline;         // empty for SLAM rows
  std::vector<Spread> metrics;  // in the order of the matching *_metric_names()
};

// Keypoints, match rate, recall, efficiency, entropy (thesis scale), FPS,
// true precision: table 10-12's columns and the ground truth's.
const std::vector<std::string>& bench_metric_names();
// ATE RMSE [m], ATE [% of path], median time per frame [ms], frames tracked [%].
const std::vector<std::string>& slam_metric_names();

// Groups with at least two seeds, in order of first appearance.
std::vector<SpreadRow> bench_spread(const MergedRuns& merged);
std::vector<SpreadRow> slam_spread(const std::vector<SlamRun>& runs);

// Both as JSON, for the report's spread.json.
Json spread_json(const std::vector<SpreadRow>& bench, const std::vector<SpreadRow>& slam);

}  // namespace firebot::report
