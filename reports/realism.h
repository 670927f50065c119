#pragma once
// How close the simulator's benchmark rates come to the thesis's real fire
// data: every dataset of the run files is held against the thesis table of
// its heat level (cold, warm, hot = tables 10, 11, 12), row by row (keypoints,
// match rate, recall, efficiency, with deltas), with two counts per dataset:
//   rows whose recall and match rate are both within +-rate_abs of the thesis,
//   rows whose keypoints are within +-keypoints_rel of the thesis;
// and the trends the thesis reports across the heat levels, checked on the
// thesis's numbers and on ours the same way:
//   SIFT and FAST (FAST-BRIEF) keypoints fall from cold to warm to hot;
//   SURF-BRIEF is among the 3 most efficient descriptor pipelines at every
//   heat level (among the rows both sides have, so a row we did not run
//   changes neither side's ranking);
//   the 16-bit gradient tracker is at least as efficient as the 8-bit one at
//   every heat level.

#include <optional>
#include <string>
#include <vector>

#include "reports/run_file.h"
#include "reports/thesis_tables.h"

namespace firebot::report {

struct RealismTolerances {
  double rate_abs = 0.05;       // match rate and recall, absolute
  double keypoints_rel = 0.35;  // keypoints, relative to the thesis
};

// The four numbers compared.
struct Rates {
  double keypoints = 0, match_rate = 0, recall = 0, efficiency = 0;
};

struct RowComparison {
  std::string pipeline;
  bool cnn = false;
  bool descriptor = false;  // has a descriptor (the gradient trackers have none)
  Rates ours, thesis;
  bool rates_within = false;      // match rate and recall both within rate_abs
  bool keypoints_within = false;  // keypoints within keypoints_rel
};

struct DatasetComparison {
  std::string dataset;
  std::string heat_level;
  int table = 0;                            // the thesis table it is held against
  std::string thesis_dataset;               // "TSC1" ...
  std::vector<RowComparison> rows;          // in the thesis table's order
  std::vector<std::string> thesis_not_run;  // thesis rows the run does not have ("(CNN)" marked)
  std::vector<std::string> not_in_thesis;   // run rows the table does not have
  std::size_t rates_within = 0;
  std::size_t keypoints_within = 0;
};

struct TrendCheck {
  std::string name;
  std::optional<bool> thesis, ours;  // empty: a value it needs is missing
  std::string thesis_values, our_values;
};

struct RealismComparison {
  RealismTolerances tolerances;
  std::vector<DatasetComparison> datasets;
  std::vector<std::string> skipped;  // datasets without a heat level or a thesis table, and why
  std::vector<TrendCheck> trends;
};

// The heat level of a merged dataset: its "heat_level" (scene.json of a
// simulated sequence), else "cold", "warm" or "hot" in its name; empty when
// neither says.
std::string heat_level_of(const MergedRuns& merged, std::size_t dataset);

// The trends use the first dataset of each heat level.
RealismComparison compare_with_thesis(const MergedRuns& merged, const ThesisTables& thesis,
                                      const RealismTolerances& tolerances = {});

}  // namespace firebot::report
