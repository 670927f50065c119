#pragma once
// Comparing a SLAM run's summary metrics with a stored baseline, for CI. The
// idea is the benchmark's (bench/baseline.h), the metrics are the SLAM's:
//
//   {"sequence": "garage-hot-200", "pipeline": "SURF-BRIEF", "frames": 200,
//    "tracked_frames": 200, "maps": 1, "keyframes": 40, "map_points": 5000,
//    "ate_rmse_m": 0.05, "rpe_1s_translation_rmse_m": 0.02,
//    "rpe_1m_translation_rmse_m": 0.03, "median_ms_per_frame": 20.0}
//
// Every key above must be present. The error metrics (ate_*, rpe_*) and the
// timing may be null (no ground truth; a run shorter than 1 s or 1 m); the
// counts are non-negative integers; other keys are ignored. A baseline value
// of null is not compared; a number in the baseline and null in the run is a
// regression (the run lost what the baseline had).
//
// The rules, one per metric:
//   frames              must be equal: another count means another input, not
//                       a better or worse SLAM
//   tracked_frames      may not drop (exact); more is an improvement
//   maps                may not increase (a map more = tracking was lost once
//                       more); fewer is an improvement
//   keyframes,          within +-count_rel of the baseline, either way: on the
//   map_points          same frames a different count means the mapping
//                       changed, which the errors alone can hide
//   ate_rmse_m,         may grow by at most max(error_rel * baseline,
//   rpe_*_rmse_m        error_abs_m); the absolute floor keeps a near-perfect
//                       baseline (millimetres) from failing on noise. Lower is
//                       an improvement once it is below baseline minus the
//                       same margin, and fine anyway.
//   median_ms_per_frame not compared (CI machines differ), only shown
// sequence and pipeline must be equal (ConfigError otherwise: the files are
// for different runs).

#include <filesystem>
#include <string>
#include <vector>

#include "core/params.h"

namespace firebot::slam {

struct SlamTolerances {
  double error_rel = 0.25;    // ATE/RPE: relative growth allowed ...
  double error_abs_m = 0.01;  // ... or this absolute growth [m], whichever is larger
  double count_rel = 0.15;    // keyframes, map_points: relative change allowed either way
};

struct SlamComparison {
  struct Row {
    std::string metric;
    double baseline = 0.0;  // NaN where null
    double current = 0.0;   // NaN where null
    // The bound `current` is held to, on the side it moved to (for counts that
    // may not move either way: the lower bound when it fell, else the upper).
    // NaN when not compared.
    double limit = 0.0;
    std::string relation;  // how: "<=", ">=", "==", or "" when not compared
    std::string verdict;   // "ok", "regression", "improved", or "not compared"
  };
  bool regression = false;  // any row's verdict is "regression"
  std::vector<Row> rows;    // one per metric, in the order of the table above
};

// Both arguments are metric objects as above (read_slam_baseline() returns
// the baseline's). ConfigError naming the side ("baseline"/"run") and the key
// for a missing or ill-typed metric, or when sequence/pipeline differ.
SlamComparison compare_slam(const Json& baseline, const Json& current, const SlamTolerances& tolerances = {});

// An aligned text table, one line per metric, with a last line saying whether
// the run regressed.
std::string format_table(const SlamComparison& comparison);

// Checks a metrics object as compare_slam() needs it; ConfigError prefixed
// with `context` naming the key.
void validate_slam_metrics(const Json& metrics, const std::string& context);

// A baseline file:
//   {"schema": "firebot.slam-baseline/1", "metrics": {...}, "provenance": {...},
//    "tolerances": {...}, "how_to_update": "..."}
// Returns its validated "metrics" object. DataError naming the file when it is
// missing or unreadable, or for a wrong schema or a missing / ill-typed key
// (named as "metrics.<key>"); ConfigError when it is not JSON.
Json read_slam_baseline(const std::filesystem::path& path);

// Writes a baseline file (pretty JSON, through a temporary renamed into
// place): the metrics (validated first, ConfigError: a baseline that cannot be
// read back is never written), the caller's provenance (commit, command,
// date, machine: whatever lets a reader trust it), an echo of the tolerances
// it is meant to be compared with, and how to update it.
void write_slam_baseline(const std::filesystem::path& path, const Json& metrics, const Json& provenance,
                         const SlamTolerances& tolerances = {});

}  // namespace firebot::slam
