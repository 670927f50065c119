// `firebot merge SHARD.json... --out RUN.json`: the run files of
// `firebot bench --shard I/N` joined into the run file of the unsharded run
// (bench/bench_merge.h): metrics recomputed from every pair's record,
// timings kept per shard with its host.
//
// Exit codes: 0 merged (or valid), 1 a shard is missing, duplicated, incomplete or of
// another run (nothing written).

#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "bench/bench_merge.h"
#include "core/error.h"
#include "slam/point_cloud.h"  // write_file_atomically

namespace firebot::cli {
namespace {

struct MergeArgs {
  std::vector<std::string> shards;
  std::string out;
  bool validate = false;
};

int run(const MergeArgs& args) {
  std::vector<ShardFile> shards;
  for (const auto& path : args.shards) shards.push_back({path, read_json_file(path)});
  if (args.validate) {
    for (const ShardFile& f : shards) validate_bench_shard(f);
    std::printf("merge: %zu complete shard file(s)\n", shards.size());
    return 0;
  }
  const Json merged = merge_bench_shards(shards);
  slam::write_file_atomically(args.out, merged.dump(1) + "\n");  // a failed write leaves no half file
  std::size_t pairs = 0;
  for (const Json& d : merged["datasets"]) pairs += d["pairs_used"].get<std::size_t>();
  std::printf("merge: %zu shards, %zu datasets, %zu results, %zu pairs per pipeline -> %s\n", shards.size(),
              merged["datasets"].size(), merged["results"].size(), pairs, args.out.c_str());
  return 0;
}

void add_merge_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "merge", "Join the run files of `firebot bench --shard I/N` into the single run's file (metrics bit-identical)");
  auto args = std::make_shared<MergeArgs>();
  cmd->add_option("shards", args->shards, "Every shard's run file (any order)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out, "Merged run file to write (schema firebot.bench/1)");
  cmd->add_flag("--validate", args->validate,
                "Only check that each file is a complete shard (what a resumed sweep skips); exit 1 naming the first "
                "that is not");
  cmd->callback([&action, args] {
    if (!args->validate && args->out.empty()) throw CLI::ValidationError("--out RUN.json is required (or --validate)");
    action = [args] { return run(*args); };
  });
}

const CommandRegistrar kRegisterMerge("merge", add_merge_command);

}  // namespace
}  // namespace firebot::cli
