#pragma once
// Sharding of a benchmark (`firebot bench --shard I/N`): the work of a run is
// cut into items of one dataset x one pipeline x one block of consecutive
// selected pairs, and the items are dealt to N shards so that each gets about
// the same estimated cost (pairs x the pipeline's time per pair), not the
// same count. Every shard computes the same plan from the same inputs, so no
// coordinator is needed: a shard runs its own items, `firebot merge`
// (bench/bench_merge.h) joins the shards' run files into the single run's.

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "core/params.h"

namespace firebot {

struct ShardSpec {
  std::size_t index = 0;  // 0 .. count-1
  std::size_t count = 0;  // 0: not sharded (the whole run); 1: the whole run as shard 0/1
  bool sharded() const { return count > 0; }
};

// "I/N" with 0 <= I < N; anything else is a ConfigError that quotes it.
ShardSpec parse_shard(const std::string& text);

struct WorkItem {
  std::size_t dataset = 0;         // position in the run's dataset list
  std::size_t pipeline = 0;        // position in the run's pipeline list
  std::size_t begin = 0, end = 0;  // positions in the dataset's selected pairs, [begin, end)
  double cost = 0.0;               // estimated: pairs x the pipeline's cost per pair
};

// The longest-processing-time rule on any list of jobs: the costliest first
// (ties: the lower position), each to the shard with the least cost so far
// (ties: the lowest index). Returns each job's shard; `load` gets the shards'
// totals. Within 4/3 of the best balance, and deterministic.
std::vector<std::size_t> balance_by_cost(const std::vector<double>& costs, std::size_t shard_count,
                                         std::vector<double>* load = nullptr);

// Estimated time per pair of each pipeline, in ms, from `source`: a costs
// file (schema firebot.pipeline-costs/1, "time_ms": {name: ms}, as
// configs/bench_costs.json) or a previous run file (each pipeline's first
// "time_ms" mean). A pipeline it lacks gets the median of those it has;
// with none (or no source), every pipeline gets `fallback_ms`. Only the
// ratios matter.
std::vector<double> pipeline_costs(const std::vector<std::string>& pipelines, const Json* previous_run,
                                   double fallback_ms = 10.0);

// The items of shard `shard`, ordered by (dataset, begin, pipeline).
// Blocks hold `block_pairs` selected pairs (the last of a dataset fewer).
// Assignment: every item of the run, the costliest first (ties broken by
// dataset, pipeline, begin), goes to the shard with the least cost so far
// (ties: the lowest index): the longest-processing-time rule, within 4/3
// of the best balance, and deterministic.
std::vector<WorkItem> plan_shard(const std::vector<std::size_t>& pairs_per_dataset,
                                 const std::vector<double>& cost_per_pipeline, std::size_t block_pairs,
                                 ShardSpec shard);

// The estimated cost of every shard (for the plan's log and the tests).
std::vector<double> shard_costs(const std::vector<std::size_t>& pairs_per_dataset,
                                const std::vector<double>& cost_per_pipeline, std::size_t block_pairs,
                                std::size_t shard_count);

}  // namespace firebot
