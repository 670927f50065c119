#pragma once
// `firebot slam --runs RUNS.json --shard I/N --out DIR`: a list of SLAM runs
// (schema firebot.slam-runs/1: dataset, config, seed per run; what
// `firebot sweep` writes for its "slam" block), of which shard I of N runs
// its share, balanced by the runs' estimated cost (pairs x the config's
// cost) with the benchmark's rule (bench/shard_plan.h). Each run writes to
// DIR/<name>, and DIR/<name>/.complete once it ended well, so that a shard
// run again skips what it finished.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bench/shard_plan.h"
#include "core/params.h"

namespace firebot::cli {

struct SlamRunEntry {
  std::string name;                       // folder under --out: "<config>/<dataset>[-s<seed>]"
  std::filesystem::path dataset, config;  // config empty: the default
  std::optional<std::uint64_t> seed;      // the config's "seed" (RANSAC and sampling) replaced
  std::size_t first = 0, frames = 0, stride = 1;
  bool imu = false, deterministic = true;
  double cost = 1.0;  // estimated: pairs x cost_per_pair
};

// Reads and checks a runs file (ConfigError naming it and the entry); paths
// are relative to its folder. Names must be unique.
std::vector<SlamRunEntry> read_slam_runs(const std::filesystem::path& file);

// The runs of shard `shard`, in the file's order.
std::vector<SlamRunEntry> slam_runs_of_shard(const std::vector<SlamRunEntry>& runs, ShardSpec shard);

// The marker a finished run leaves in its folder.
std::filesystem::path slam_run_marker(const std::filesystem::path& out, const SlamRunEntry& run);

}  // namespace firebot::cli
