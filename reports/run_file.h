#pragma once
// Benchmark run files (schema "firebot.bench/1", reports/README.md): loading,
// validation of the fields the report reads, and merging several files (e.g.
// one per dataset) into one table of dataset x pipeline rows.

#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace firebot::report {

using Json = nlohmann::json;

inline constexpr const char* kRunSchema = "firebot.bench/1";

// One run file as read: its parsed JSON and where it came from.
struct RunFile {
  std::filesystem::path path;
  Json json;
};

// Reads and validates a run file. DataError(path, ...) when it is missing,
// not JSON, or fails validate_run().
RunFile load_run_file(const std::filesystem::path& path);

// Checks the schema tag and every field the report reads. Throws
// DataError(run.path, "<field>: <problem>"), e.g. "results[2].metrics.recall.mean:
// missing". Fields the report only displays (cpu, compiler, ...) may be absent.
void validate_run(const RunFile& run);

// One dataset x pipeline result, the numbers the report shows (means).
struct ResultRow {
  std::string dataset;
  std::string pipeline;
  std::string extractor;
  std::optional<std::string> descriptor;  // none for trackers (no BoVW possible)
  std::string matcher;
  double fps = 0;
  double keypoints = 0;
  double match_rate = 0;
  double matches = 0;
  double recall = 0;
  double correct_matches = 0;
  double efficiency = 0;
  std::optional<double> entropy;         // eq. 44 on shares, 0..319; none without inliers
  std::optional<double> entropy_counts;  // the thesis tables' scale
  std::optional<double> true_precision;  // ground-truth metrics, when the dataset has them
  std::optional<double> inlier_precision;
  std::optional<double> wrong_inliers;
  std::optional<double> speed_ratio;
  std::optional<double> frames;
  std::optional<double> frames_without_matches;
  std::optional<double> frames_below_ransac_minimum;
  std::optional<double> frames_without_inliers;
  std::size_t run = 0;  // index of the run file it came from
};

// Run files merged: datasets and pipelines in order of first appearance, one
// row per dataset x pipeline. When two files hold the same dataset x pipeline
// the later file wins; `overrides` says so in words for the report.
struct MergedRuns {
  std::vector<std::string> datasets;
  std::vector<std::string> pipelines;
  std::vector<ResultRow> rows;
  std::vector<Json> dataset_info;  // the "datasets" entry per dataset (from the file that listed it last)
  std::vector<std::string> overrides;
};

// Expects validated runs (load_run_file or validate_run).
MergedRuns merge_runs(const std::vector<RunFile>& runs);

// The row of `dataset` x `pipeline`, or nullptr.
const ResultRow* find_row(const MergedRuns& merged, const std::string& dataset, const std::string& pipeline);

}  // namespace firebot::report
