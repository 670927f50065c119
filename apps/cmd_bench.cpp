// `firebot bench`: the thesis benchmark protocol (sec. 4.4) over datasets and
// pipelines, written as a run file (reports/README.md), optionally checked
// against a stored baseline.
//
// Exit codes: 0 done (and no regression), 1 error (the run file is still
// written, with "completed": false and the error), 3 regression against the
// baseline (table on stderr), 128 + signal when SIGINT/SIGTERM stopped it
// (the run file written with what was measured, "completed": false).

#include <cstdio>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include "apps/commands.h"
#include "apps/stop_signals.h"
#include "bench/baseline.h"
#include "bench/bench_runner.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "core/suggest.h"

namespace firebot::cli {
namespace {

struct BenchArgs {
  std::vector<std::string> datasets;
  std::string config;  // empty: the shipped configs/thesis.json (core/data_paths.h)
  std::vector<std::string> only;  // pipeline names
  std::string thermal;
  std::string out;
  std::string baseline;
  bool update_baseline = false;
  BaselineTolerances tolerances;
  std::size_t first = 0;
  std::size_t frames = 0;
  std::size_t stride = 1;
  int jobs = 1;
  std::string reference = "ORB";
  bool per_frame = false;
  bool keep_frozen = false;
  bool quiet = false;
  std::string shard;       // "I/N"; empty: the whole run
  std::size_t shard_block = 16;
  std::string cost_from;   // a previous run file: the pipelines' times per pair
};

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path, "cannot open the config");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_json(const std::string& path, const Json& j) {
  std::ofstream out(path);
  out << j.dump(1) << '\n';
  if (!out) throw DataError(path, "cannot write the run file");
}

// Keeps only the named pipelines (in the config's order); unknown names are errors.
void keep_only(std::vector<std::unique_ptr<Pipeline>>& pipelines, const std::vector<std::string>& names,
               const std::string& config) {
  if (names.empty()) return;
  std::set<std::string> wanted(names.begin(), names.end());
  std::vector<std::unique_ptr<Pipeline>> kept;
  std::string valid;
  std::vector<std::string> all;
  for (auto& p : pipelines) {
    valid += (valid.empty() ? "" : ", ") + p->name();
    all.push_back(p->name());
    if (wanted.erase(p->name())) kept.push_back(std::move(p));
  }
  if (!wanted.empty())
    throw ConfigError(config + ": no pipeline named \"" + *wanted.begin() + "\"" + did_you_mean(*wanted.begin(), all) +
                      " (valid: " + valid + ")");
  pipelines = std::move(kept);
}

void print_table(const Json& run) {
  std::printf("%-18s %-26s %7s %6s %6s %7s %6s %7s %6s %8s %6s\n", "dataset", "combination", "FPS", "kps", "rate",
              "matches", "recall", "correct", "eff", "entropy", "xORB");
  for (const Json& r : run["results"]) {
    const Json& m = r["metrics"];
    auto mean = [&](const char* k) { return m[k].is_null() ? 0.0 : m[k]["mean"].get<double>(); };
    const double ratio = m["speed_ratio"].is_null() ? 0.0 : m["speed_ratio"].get<double>();
    std::printf("%-18s %-26s %7.1f %6.0f %6.3f %7.0f %6.3f %7.0f %6.3f %8.0f %6.2f\n",
                r["dataset"].get<std::string>().c_str(), r["pipeline"].get<std::string>().c_str(),
                m["fps"].get<double>(), mean("keypoints"), mean("match_rate"), mean("matches"), mean("recall"),
                mean("correct_matches"), m["efficiency"].get<double>(), mean("entropy_counts"), ratio);
  }
}

int run(const BenchArgs& args) {
  BenchOptions options;
  for (const auto& d : args.datasets) options.datasets.emplace_back(d);
  const std::string config = args.config.empty() ? find_data_file("configs/thesis.json").string() : args.config;
  options.config_file = config;
  options.config_text = read_text(config);
  auto pipelines = load_pipelines(parse_json_text(options.config_text, config), config);
  keep_only(pipelines, args.only, config);
  if (!args.thermal.empty()) options.thermal = thermal_params_from_file(args.thermal);
  options.selection.first = args.first;
  if (args.frames > 0) options.selection.count = args.frames;
  options.selection.stride = args.stride;
  options.jobs = args.jobs;
  options.reference_pipeline = args.reference;
  options.per_frame = args.per_frame;
  options.skip_frozen = !args.keep_frozen;
  options.progress = args.quiet ? 0 : -1;
  if (!args.shard.empty()) {
    options.shard = parse_shard(args.shard);
    options.shard_block_pairs = args.shard_block;
    std::vector<std::string> names;
    for (const auto& p : pipelines) names.push_back(p->name());
    // Without --cost-from: the shipped times of the thesis pipelines (others get their median).
    const std::string source = args.cost_from.empty() ? find_data_file("configs/bench_costs.json").string() : args.cost_from;
    const Json costs = read_json_file(source);
    options.pipeline_costs = pipeline_costs(names, &costs);
    options.pipeline_costs_source = source;
  }
  Json baseline;
  if (!args.baseline.empty() && !args.update_baseline) {
    baseline = read_json_file(args.baseline);
    // Checked before the run, against itself: a malformed baseline fails now
    // (naming the file), not after minutes of benchmarking.
    try {
      compare_to_baseline(baseline, baseline, args.tolerances);
    } catch (const ConfigError& e) {
      throw DataError(args.baseline, e.what());
    }
  }

  Json run;
  options.stop_signal = &stop_signal();
  try {
    StopSignals signals;
    run_benchmark(options, pipelines, run);
  } catch (const std::exception&) {
    if (!run.is_null()) write_json(args.out, run);  // keep what was measured
    std::cerr << "bench: stopped early; partial results in " << args.out << '\n';
    throw;
  }
  write_json(args.out, run);
  if (const int signal = run.value("interrupted_by_signal", 0)) {
    std::cerr << "bench: stopped by signal " << signal << "; partial results in " << args.out << '\n';
    return 128 + signal;
  }
  if (!args.quiet) {
    print_table(run);
    std::cout << "bench: wrote " << args.out << '\n';
  }
  if (args.update_baseline) {
    write_json(args.baseline, run);
    std::cout << "bench: baseline " << args.baseline << " rewritten\n";
    return 0;
  }
  if (!baseline.is_null()) {
    const auto changes = compare_to_baseline(run, baseline, args.tolerances);
    if (!changes.empty()) {
      std::cerr << "bench: " << changes.size() << " metric(s) outside the tolerances of the baseline " << args.baseline << ":\n"
                << format_changes(changes);
      return 3;
    }
    std::cout << "bench: no regression against " << args.baseline << '\n';
  }
  return 0;
}

void add_bench_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("bench", "Thesis feature benchmark (sec. 4.4): RANSAC recall, efficiency, entropy");
  auto args = std::make_shared<BenchArgs>();
  cmd->add_option("--dataset", args->datasets, "ASL sequence folder (repeatable)")->required();
  cmd->add_option("--config", args->config, "Pipelines JSON {\"pipelines\": [...]} (default: the shipped configs/thesis.json)");
  cmd->add_option("--pipelines", args->only, "Run only these pipelines (names from the config)")->delimiter(',');
  cmd->add_option("--thermal", args->thermal, "Thermal JSON config (configs/thermal.json shape)");
  cmd->add_option("--out", args->out, "Run file to write (JSON, schema firebot.bench/1)")->required();
  cmd->add_option("--baseline", args->baseline, "Stored run to compare with (exit 3 on a regression)");
  cmd->add_flag("--update-baseline", args->update_baseline, "Write this run over --baseline instead of comparing");
  cmd->add_option("--tolerance", args->tolerances.rate_abs, "Allowed absolute drop of rates and precisions")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--entropy-tolerance", args->tolerances.entropy_rel, "Allowed relative rise of entropy")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--count-tolerance", args->tolerances.count_rel,
                  "Allowed relative change of keypoint and match counts (either way) and drop of inliers")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--speed-tolerance", args->tolerances.speed_ratio_rel,
                  "Allowed relative rise of the time ratio to the reference pipeline")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--first", args->first, "Index of the first pair");
  cmd->add_option("--frames", args->frames, "Number of pairs after the stride (0 = all)");
  cmd->add_option("--stride", args->stride, "Use every N-th pair")->check(CLI::PositiveNumber);
  cmd->add_option("--jobs", args->jobs, "Pipelines in parallel threads (timings then under load)")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--reference", args->reference, "Pipeline that speed ratios refer to")->capture_default_str();
  cmd->add_flag("--per-frame", args->per_frame, "Also write per-pair series");
  cmd->add_flag("--keep-frozen", args->keep_frozen, "Do not skip frozen (FFC) pairs");
  cmd->add_flag("--quiet", args->quiet, "No progress and no table");
  cmd->add_option("--shard", args->shard,
                  "Run only shard I of N (I/N, 0-based) of the dataset x pipeline x block work, balanced by estimated "
                  "cost; join the N run files with `firebot merge`");
  cmd->add_option("--shard-block", args->shard_block, "Selected pairs per work item of --shard")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--cost-from", args->cost_from,
                  "Run file of an earlier run (or a costs file like configs/bench_costs.json): its pipelines' times per pair weight the --shard plan (default: configs/bench_costs.json)")
      ->check(CLI::ExistingFile);
  cmd->callback([&action, args] {
    if (args->update_baseline && args->baseline.empty()) throw CLI::ValidationError("--update-baseline needs --baseline FILE");
    if (!args->shard.empty() && !args->baseline.empty())
      throw CLI::ValidationError("--shard and --baseline: compare the merged run (firebot merge) with the baseline");
    if (args->shard.empty() && !args->cost_from.empty()) throw CLI::ValidationError("--cost-from needs --shard I/N");
    action = [args] { return run(*args); };
  });
}

const CommandRegistrar kRegisterBench("bench", add_bench_command);

}  // namespace
}  // namespace firebot::cli
