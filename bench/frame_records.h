#pragma once
// What the benchmark measures on one stereo pair for one pipeline, and the
// means of DESIGN.md's table over a dataset. Kept apart from the runner so
// that `firebot merge` (bench/bench_merge.h) can rebuild a result block from
// the per-pair records of several shards and get the very numbers a single
// run computes: the same records, summed in the same order, by this code.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "core/frame.h"
#include "core/params.h"

namespace firebot {

struct FrameRecord {
  std::size_t index = 0;  // the pair's index in the sequence
  TimestampNs t_ns = 0;
  // Detected keypoints (eq. 39's N_kl, the thesis's "keypoints" column),
  // and how many of them the descriptor described (fewer when it drops some).
  std::size_t keypoints = 0, keypoints_right = 0, matches = 0, inliers = 0;
  std::size_t described = 0, described_right = 0;
  double seconds = 0.0;           // the timed part (detection, description, matching)
  std::optional<double> entropy;  // of the inliers' left positions
  bool has_ground_truth = false;
  std::size_t gt_evaluable = 0, gt_correct = 0;                  // matches with a trustworthy true position
  std::size_t gt_evaluable_inliers = 0, gt_correct_inliers = 0;  // the same among RANSAC inliers
};

// The names a result block carries for its pipeline.
struct PipelineNames {
  std::string name, extractor, descriptor, matcher;  // descriptor empty: the extractor describes
};

// One entry of a result block's "per_frame" array, and back. from_json
// throws ConfigError naming `where` and the missing or mistyped field.
Json frame_json(const FrameRecord& record);
FrameRecord frame_record_from_json(const Json& j, const std::string& where);

// The result block of one dataset x pipeline: counts and the means of the
// protocol's metrics ("speed_ratio" null: the caller sets it once the
// reference pipeline's time is known).
Json summarise(const PipelineNames& pipeline, const std::string& dataset, const std::vector<FrameRecord>& records,
               bool per_frame);

// Sets "speed_ratio" of results[first..] to their mean time over the
// reference pipeline's among them (left null when it is not there).
void add_speed_ratios(Json& results, std::size_t first, const std::string& reference);

}  // namespace firebot
