#pragma once
// `firebot bench`: the thesis benchmark protocol (sec. 4.4) over datasets and
// pipelines, written as a run file of schema firebot.bench/1 (reports/README.md).

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bench/metrics.h"
#include "bench/shard_plan.h"
#include "features/pipeline.h"
#include "core/params.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"

namespace firebot {

struct BenchOptions {
  std::vector<std::filesystem::path> datasets;
  std::filesystem::path config_file;  // recorded in the run file (the pipelines are passed in)
  std::string config_text;            // hashed into the run file
  FrameSelection selection;
  ThermalParams thermal;
  RansacSettings ransac;
  EntropyGrid grid;
  double rectification_alpha = 0.2;
  double ground_truth_tolerance_px = 1.0;
  bool skip_frozen = true;
  bool per_frame = false;
  int jobs = 1;                       // > 1: pipelines in parallel threads, timings under load
  std::size_t chunk_pairs = 16;       // pairs preprocessed before the timed loop (memory bound)
  // --shard I/N: only this shard's items (shard_plan.h); the run file then
  // keeps every pair's record and a "shard" block for `firebot merge`.
  ShardSpec shard;
  std::size_t shard_block_pairs = 16;  // selected pairs per work item
  std::vector<double> pipeline_costs;  // ms per pair, one per pipeline; empty: all equal
  std::string pipeline_costs_source;   // the file they came from, recorded
  std::string reference_pipeline = "ORB";
  int progress = -1;                  // Progress's enabled flag
  // Nonzero: stop before the next pair, keep what was measured (the signal number).
  const std::atomic<int>* stop_signal = nullptr;
};

// Runs every pipeline on every dataset. `run` is filled as the work goes (the
// header first, then one result block per finished dataset), so that a caller
// can still write what was done when an error stops the run: it then has
// "completed": false and the exception propagates. A stop signal ends it
// without an exception: "completed": false, "interrupted_by_signal": N.
void run_benchmark(const BenchOptions& options, const std::vector<std::unique_ptr<Pipeline>>& pipelines, Json& run);

// The header of a run file: schema, environment, protocol; "completed": false
// until run_benchmark finishes.
Json run_header(const BenchOptions& options);

// 64-bit FNV-1a of a text, as 16 hex digits: identifies a config's exact text.
std::string fnv1a64_hex(const std::string& text);

}  // namespace firebot
