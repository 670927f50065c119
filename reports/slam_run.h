#pragma once
// SLAM output folders for the report: what `firebot slam` writes into --out
// (slam/slam_outputs.h: slam.json, schema firebot.slam-run/1; timing.json in
// deterministic mode) and what the evaluations add (eval.json, firebot.eval/1,
// and eval.svg from `firebot eval` / `firebot slam`; eval_map.json,
// firebot.eval_map/1, from `firebot eval-map`). Only slam.json is required.
//
// The report reads, from slam.json: completed, error, dataset.path,
// config.pipeline.name, mode.deterministic / realtime, totals.frames,
// tracked, frozen, lost, maps, keyframes, map_points (numbers; relocalised,
// dropped, map_points_filtered when present) and timing (slam.json's, else
// timing.json's: median / mean / p90 / max_ms_per_frame, median_stage_ms,
// peak_rss_bytes, all optional); from eval.json: associated, path_length_m,
// ate {rmse, median, max}, ate_percent_of_path, rpe.<delta>.translation_m /
// rotation_deg .rmse; from eval_map.json: points, distance_m {median, p90,
// mean}, within_5cm / 10cm / 25cm, outside_room. Missing evaluation numbers
// show as "-".

#include <filesystem>
#include <string>

#include "reports/run_file.h"

namespace firebot::report {

inline constexpr const char* kSlamRunSchema = "firebot.slam-run/1";

struct SlamRun {
  std::filesystem::path dir;        // the output folder
  std::filesystem::path slam_file;  // dir/slam.json
  Json slam;                        // slam.json
  Json timing;                      // slam.json's "timing", else timing.json, else null
  Json eval;                        // eval.json, or null
  Json eval_map;                    // eval_map.json, or null
  std::string eval_svg;             // eval.svg's text, empty when there is none
};

// True for a folder that holds slam.json, or a file named slam.json.
bool is_slam_output(const std::filesystem::path& path);

// Reads a SLAM output folder (or its slam.json) and whatever evaluation lies
// beside it. DataError naming the file: slam.json missing, a file that is not
// JSON, a wrong schema, or a missing / ill-typed field the report reads
// ("totals.tracked: missing").
SlamRun load_slam_run(const std::filesystem::path& path);

}  // namespace firebot::report
