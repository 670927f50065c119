#pragma once
// The ranking of the top candidates (thesis tables 13-14). The thesis rates
// candidates on a 0-10 scale but does not say how a metric becomes a score;
// the rule used here is stated in scoring_rule_text() and printed in the report:
//   per dataset, relative to the best combination of that dataset,
//     Number of keypoints        10 x keypoints / best keypoints
//     Efficiency                 10 x efficiency / best efficiency
//     Distribution of keypoints  10 x best entropy / entropy (lower is better)
//     Real-time                  10 x FPS / 20 (the camera rate), capped at 10
//     BoVW compatible            yes when the pipeline has a descriptor
//   then each score is averaged over the datasets, rounded to 0.01, and rated
//   with the bands of table 14; candidates are ranked by the mean of the four
//   numeric scores.

#include <cstddef>
#include <string>
#include <vector>

#include "reports/run_file.h"

namespace firebot::report {

// Table 14.
enum class Rating { Insufficient, Sufficient, Good, VeryGood, High, Excellent };

// Insufficient < 5.5 <= Sufficient < 6.5 <= Good < 7.5 <= Very good < 8.5 <= High < 10 = Excellent.
Rating rating_of(double score);
const char* rating_name(Rating rating);

inline constexpr double kCameraFps = 20.0;  // the thesis camera's frame rate

// 10 x value / best for a higher-is-better metric, clamped to [0, 10]; 0 when best <= 0.
double proportional_score(double value, double best);
// 10 x best / value for a lower-is-better metric, clamped to [0, 10]; 10 when value <= 0.
double inverse_score(double value, double best);
// 10 x fps / camera_fps, clamped to [0, 10].
double realtime_score(double fps, double camera_fps = kCameraFps);
// Rounded to 0.01: the precision shown, so a printed 10.00 is always rated Excellent.
double round_score(double score);

struct Candidate {
  std::string pipeline;
  double keypoints = 0;  // 0..10 each
  double efficiency = 0;
  double distribution = 0;
  double real_time = 0;
  bool bovw = false;         // has a descriptor
  double mean = 0;           // of the four numeric scores: the ranking key
  std::size_t datasets = 0;  // how many datasets the scores average over
};

// Scores every pipeline, best first (ties keep the pipelines' order), at most `top`.
std::vector<Candidate> rank_candidates(const MergedRuns& merged, std::size_t top = 6);

// The rule above, one sentence per criterion, for the report.
std::vector<std::string> scoring_rule_text();

}  // namespace firebot::report
