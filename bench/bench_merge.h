#pragma once
// `firebot merge`: the run files of the shards of one benchmark
// (`firebot bench --shard I/N`, bench/shard_plan.h) joined into the file the
// unsharded run writes. Every metric is recomputed from the shards' per-pair
// records by the runner's own code (bench/frame_records.h), in the pairs'
// order, so it is bit-identical to the single run's; timings are measured
// on each shard's host and are kept per shard in "shards".

#include <string>
#include <vector>

#include "core/params.h"

namespace firebot {

struct ShardFile {
  std::string path;  // named in every error
  Json run;
};

// Refuses (ConfigError naming the files and what differs) shards of other
// configs, commits, protocols, datasets or pipeline lists, shards that did not
// complete, files that are not shards, and missing or duplicated shards.
Json merge_bench_shards(const std::vector<ShardFile>& shards);

// One shard file alone: a complete shard whose results hold every pair record
// its items need (ConfigError naming the file otherwise).
void validate_bench_shard(const ShardFile& shard);

}  // namespace firebot
