// `firebot slam`: the stereo SLAM over one ASL sequence (slam/slam_system.h),
// its outputs in --out, then `firebot eval` against the ground truth when
// the dataset has one, optionally checked against a stored baseline.
//
// Exit codes: 0 done (and no regression), 1 error (outputs still written,
// "completed": false), 3 regression against the baseline (table on stderr),
// 128 + signal when SIGINT/SIGTERM stopped it (outputs written).

#include <cmath>
#include <fstream>
#include <optional>
#include <cstdio>
#include <iostream>
#include <string>

#include "apps/commands.h"
#include "apps/slam_run_list.h"
#include "apps/stop_signals.h"
#include "apps/view_session.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "slam/evaluation.h"
#include "slam/slam_baseline.h"
#include "slam/live_feed.h"
#include "slam/slam_system.h"
#include "view/live_broadcast.h"
#include "view/run_folder.h"

namespace firebot::cli {
namespace {

struct SlamArgs {
  std::string dataset;
  std::string out = "out/slam";
  std::string config;
  std::string pipeline_config;
  std::string pipeline;
  bool imu = false;
  bool no_self_calibration = false;
  bool deterministic = false;
  bool realtime = false;
  bool no_eval = false;
  std::size_t first = 0, frames = 0, stride = 1;
  std::string baseline;
  std::string vocabulary;
  std::string load_map, save_map;
  std::vector<std::string> blackouts;
  bool update_baseline = false;
  bool quiet = false;
  std::optional<std::uint64_t> seed;  // replaces the config's
  std::string runs;                   // a run list (apps/slam_run_list.h) instead of --dataset
  std::string shard;                  // with --runs: "I/N"
  bool check = false;                 // with --runs: only say whether the shard's runs are complete
  bool serve = false;                 // the operator view while it runs
  ViewArgs view;
  double linger = 0;                  // with --serve: keep serving this long after the run (< 0: until Ctrl-C)
};

// --serve: the feed the SLAM publishes into, the broadcast that turns it into
// events, and the server; declared in this order, so the server stops first.
struct LiveView {
  slam::LiveFeed feed;
  view::LiveBroadcast broadcast{feed};
  view::RunFolder folder;
  std::unique_ptr<view::ViewServer> server;

  explicit LiveView(const SlamArgs& args) : folder(args.out, "", false) {
    broadcast.start();
    server = start_view_server(args.view, &broadcast, &folder, "slam");
  }
  ~LiveView() {
    if (server) server->stop();
    broadcast.stop();
  }
};

slam::SlamConfig resolve_config(const SlamArgs& args) {
  const std::string file = args.config.empty() ? find_data_file("configs/slam/default.json").string() : args.config;
  Json json = read_json_file(file);
  if (!args.pipeline_config.empty() || !args.pipeline.empty()) {
    if (args.pipeline_config.empty() || args.pipeline.empty())
      throw ConfigError("--pipeline-config and --pipeline go together (a benchmark config and one of its rows)");
    if (!json.is_object()) throw ConfigError(file + ": a SLAM config must be a JSON object");
    json.erase("pipeline");
    json["pipeline_config"] = args.pipeline_config;
    json["pipeline_name"] = args.pipeline;
  }
  if (!args.vocabulary.empty()) {
    if (!json.is_object()) throw ConfigError(file + ": a SLAM config must be a JSON object");
    json["loop_closing"]["vocabulary"] = std::filesystem::absolute(args.vocabulary).string();
  }
  if (args.seed) {
    if (!json.is_object()) throw ConfigError(file + ": a SLAM config must be a JSON object");
    json["seed"] = *args.seed;
  }
  return slam::slam_config_from_json(json, file);
}

// "START:DURATION" in seconds from the first frame.
std::pair<double, double> parse_blackout(const std::string& text) {
  const auto colon = text.find(':');
  try {
    if (colon != std::string::npos) {
      std::size_t used_a = 0, used_b = 0;
      const double start = std::stod(text.substr(0, colon), &used_a);
      const double duration = std::stod(text.substr(colon + 1), &used_b);
      if (used_a == colon && used_b == text.size() - colon - 1 && start >= 0 && duration > 0 &&
          std::isfinite(start + duration))
        return {start, start + duration};
    }
  } catch (const std::exception&) {
  }
  throw ConfigError("--blackout '" + text + "': expected START:DURATION in seconds, e.g. 60:5");
}

// The number at `path`, or null when the run has none (a short run has no
// 1 m RPE pairs): a baseline skips nulls, a table prints "-".
Json value_at(const Json& j, std::initializer_list<const char*> path) {
  const Json* node = &j;
  for (const char* key : path) {
    if (!node->is_object() || !node->contains(key)) return Json();
    node = &(*node)[key];
  }
  return node->is_number() ? *node : Json();
}

double number_at(const Json& j, std::initializer_list<const char*> path) {
  const Json v = value_at(j, path);
  return v.is_number() ? v.get<double>() : std::nan("");
}

// The numbers a SLAM baseline compares (slam/slam_baseline.h).
Json baseline_metrics(const Json& run, const Json& eval, const SlamArgs& args) {
  const Json& totals = run["totals"];
  return {{"sequence", std::filesystem::path(args.dataset).filename().string()},
          {"pipeline", run["config"]["pipeline"].value("name", "")},
          {"frames", totals["frames"]},
          {"tracked_frames", totals["tracked"].get<int>() + totals["frozen"].get<int>()},
          {"maps", totals["maps"]},
          {"keyframes", totals["keyframes"]},
          {"map_points", totals["map_points"]},
          {"ate_rmse_m", value_at(eval, {"ate", "rmse"})},
          {"rpe_1s_translation_rmse_m", value_at(eval, {"rpe", "1s", "translation_m", "rmse"})},
          {"rpe_1m_translation_rmse_m", value_at(eval, {"rpe", "1m", "translation_m", "rmse"})},
          {"median_ms_per_frame", value_at(run, {"timing", "median_ms_per_frame"})}};
}

void print_summary(const Json& run, const Json& eval) {
  const Json& t = run["totals"];
  std::printf("slam: %d frames: %d tracked, %d frozen (FFC), %d lost, %d dropped; %d map(s), %d keyframes, %d points\n",
              t["frames"].get<int>(), t["tracked"].get<int>(), t["frozen"].get<int>(), t["lost"].get<int>(),
              t["dropped"].get<int>(), t["maps"].get<int>(), t["keyframes"].get<int>(), t["map_points"].get<int>());
  std::printf("slam: median %.1f ms, mean %.1f ms per frame; peak RSS %.0f MiB\n",
              number_at(run, {"timing", "median_ms_per_frame"}), number_at(run, {"timing", "mean_ms_per_frame"}),
              number_at(run, {"timing", "peak_rss_bytes"}) / 1048576.0);
  // "-" where the run has no value (a drive shorter than 1 m has no 1 m RPE).
  auto metres = [&](std::initializer_list<const char*> path) {
    const double v = number_at(eval, path);
    char text[32];
    std::snprintf(text, sizeof text, "%.3f m", v);
    return std::isfinite(v) ? std::string(text) : std::string("-");
  };
  if (!eval.is_null())
    std::printf("eval: ATE RMSE %s (%.2f %% of %.1f m), RPE 1 s %s, RPE 1 m %s\n", metres({"ate", "rmse"}).c_str(),
                number_at(eval, {"ate_percent_of_path"}), number_at(eval, {"path_length_m"}),
                metres({"rpe", "1s", "translation_m", "rmse"}).c_str(), metres({"rpe", "1m", "translation_m", "rmse"}).c_str());
}

int run_one(const SlamArgs& args, slam::LiveFeed* live) {
  slam::SlamRunOptions options;
  options.live = live;
  options.dataset = args.dataset;
  options.out_dir = args.out;
  options.config = resolve_config(args);
  if (args.imu) options.config.imu.enabled = true;
  options.config.effective["imu"]["enabled"] = options.config.imu.enabled;
  if (args.no_self_calibration) options.config.self_calibration.enabled = false;
  options.config.effective["self_calibration"]["stereo"] = options.config.self_calibration.enabled;
  options.deterministic = args.deterministic;
  options.realtime = args.realtime;
  options.first = args.first;
  options.count = args.frames;
  options.stride = args.stride;
  options.progress = args.quiet ? 0 : -1;
  options.stop_signal = &stop_signal();
  for (const std::string& b : args.blackouts) options.blackouts.push_back(parse_blackout(b));
  options.load_map = args.load_map;
  options.save_map = args.save_map;
  slam::SlamRunSummary summary;
  {
    StopSignals signals;
    summary = slam::run_slam(options);
  }
  if (summary.signal) {
    std::cerr << "slam: stopped by signal " << summary.signal << "; partial outputs in " << args.out << "\n";
    return 128 + summary.signal;
  }
  Json eval;
  std::filesystem::path gt;
  if (!args.no_eval) {
    try {
      gt = slam::find_groundtruth(args.dataset);
    } catch (const DataError&) {
      gt.clear();  // no ground truth: nothing to evaluate
    }
  }
  if (!gt.empty()) {
    slam::EvalOptions eo;
    eo.estimate = std::filesystem::path(args.out) / "trajectory.tum";
    // The folder, not the file found: the camera's ground truth is derived
    // through cam0's T_BS where the dataset has only the body's (EuRoC).
    eo.groundtruth = args.dataset;
    eo.frame = slam::TrajectoryFrame::Camera;
    eo.out_dir = args.out;
    try {
      eval = slam::evaluate_files(eo);
    } catch (const DataError& e) {
      // Too few poses to align (a run of a frame or two, or one that never
      // initialised): the SLAM's outputs stand; only a baseline needs eval.
      if (!args.baseline.empty()) throw;
      std::cerr << "warning: no evaluation: " << e.what() << "\n";
    }
  }
  if (!args.quiet) print_summary(summary.run, eval);
  if (args.baseline.empty()) return 0;
  if (eval.is_null()) throw ConfigError("--baseline: the dataset has no ground truth to evaluate against");
  const Json metrics = baseline_metrics(summary.run, eval, args);
  if (args.update_baseline) {
    slam::write_slam_baseline(args.baseline, metrics,
                              {{"git_commit", summary.run["timing"]["environment"]["git_commit"]},
                               {"created_utc", summary.run["timing"]["created_utc"]},
                               {"cpu", summary.run["timing"]["environment"]["cpu"]},
                               {"dataset", args.dataset},
                               {"deterministic", args.deterministic}});
    std::cout << "slam: baseline " << args.baseline << " rewritten\n";
    return 0;
  }
  const slam::SlamComparison comparison = slam::compare_slam(slam::read_slam_baseline(args.baseline), metrics);
  (comparison.regression ? std::cerr : std::cout) << slam::format_table(comparison);
  return comparison.regression ? 3 : 0;
}

int run(const SlamArgs& args) {
  if (!args.serve) return run_one(args, nullptr);
  LiveView live(args);
  const int code = run_one(args, &live.feed);
  if (code < 128 && args.linger != 0) {
    std::cerr << "slam: run over; the operator view stays up "
              << (args.linger < 0 ? std::string("until Ctrl-C") : "for " + std::to_string(args.linger) + " s") << "\n";
    const int signal = serve_until_stopped(args.linger);
    if (signal) return 128 + signal;
  }
  return code;
}

// --runs: the shard's runs one after another, each in its own folder; a
// run that fails does not stop the others. 0 when every one ended well.
int run_list(const SlamArgs& args) {
  const ShardSpec shard = args.shard.empty() ? ShardSpec{} : parse_shard(args.shard);
  const auto runs = slam_runs_of_shard(read_slam_runs(args.runs), shard);
  const std::filesystem::path out(args.out);
  std::size_t pending = 0;
  for (const SlamRunEntry& r : runs) pending += !std::filesystem::exists(slam_run_marker(out, r));
  if (args.check) {
    std::printf("slam: %zu of %zu run(s) of this shard complete\n", runs.size() - pending, runs.size());
    return pending == 0 ? 0 : 1;
  }
  std::vector<std::string> failed;
  for (const SlamRunEntry& r : runs) {
    if (std::filesystem::exists(slam_run_marker(out, r))) {
      std::printf("slam: skip %s (complete)\n", r.name.c_str());
      continue;
    }
    SlamArgs one = args;
    one.runs.clear();
    one.dataset = r.dataset.string();
    one.config = r.config.string();
    one.seed = r.seed;
    one.first = r.first;
    one.frames = r.frames;
    one.stride = r.stride;
    one.imu = r.imu;
    one.deterministic = r.deterministic;
    one.out = (out / r.name).string();
    std::printf("slam: run %s on %s\n", r.name.c_str(), one.dataset.c_str());
    std::fflush(stdout);
    int code = 1;
    try {
      code = run(one);
    } catch (const std::exception& e) {
      std::cerr << "slam: " << r.name << ": " << e.what() << "\n";
    }
    if (code >= 128) return code;  // a stop signal ends the shard
    if (code != 0) {
      failed.push_back(r.name);
      continue;
    }
    std::ofstream(slam_run_marker(out, r)) << "done\n";
  }
  if (failed.empty()) return 0;
  std::string list;
  for (const auto& f : failed) list += (list.empty() ? "" : ", ") + f;
  std::cerr << "slam: " << failed.size() << " run(s) failed: " << list << "\n";
  return 1;
}

void add_slam_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("slam", "Stereo thermal SLAM on an ASL sequence: trajectory, map, slam.json");
  auto args = std::make_shared<SlamArgs>();
  cmd->add_option("--dataset", args->dataset, "ASL sequence folder (mav0/cam0, cam1 with sensor.yaml)");
  cmd->add_option("--runs", args->runs,
                  "Instead of --dataset: a run list (schema firebot.slam-runs/1: dataset, config, seed per run), "
                  "each run in --out/<name>")
      ->check(CLI::ExistingFile);
  cmd->add_option("--shard", args->shard, "With --runs: only shard I of N (I/N) of the runs, balanced by their cost");
  cmd->add_flag("--check", args->check, "With --runs: exit 0 when every run of the shard is complete, else 1");
  cmd->add_option("--seed", args->seed, "Replace the config's seed (RANSAC and sampling)");
  cmd->add_option("--out", args->out, "Output folder (trajectory.tum, map.ply, slam.json, ...)")->capture_default_str();
  cmd->add_option("--config", args->config, "SLAM config JSON (default: configs/slam/default.json, SURF-BRIEF)");
  cmd->add_option("--pipeline-config", args->pipeline_config, "A benchmark config (e.g. configs/thesis.json) ...");
  cmd->add_option("--pipeline", args->pipeline, "... and the name of its row to use as the SLAM's features");
  cmd->add_flag("--imu", args->imu, "Thermal-inertial mode: the IMU (mav0/imu0) initialises, predicts, bridges short blackouts and is watched by a health guard (same as \"imu\": {\"enabled\": true} in the config)");
  cmd->add_flag("--no-self-calibration", args->no_self_calibration,
                "Use the stereo calibration as written, even when the stereo matches' rows show it does not fit (same as "
                "\"self_calibration\": {\"stereo\": false} in the config)");
  cmd->add_flag("--deterministic", args->deterministic,
                "One thread, fixed order, seeded RANSAC: the same input gives the same bytes");
  cmd->add_flag("--realtime", args->realtime, "Play at the recording's timestamps, drop frames when behind");
  cmd->add_option("--first", args->first, "Index of the first pair");
  cmd->add_option("--frames", args->frames, "Number of pairs after the stride (0 = all)");
  cmd->add_option("--stride", args->stride, "Use every N-th pair")->check(CLI::PositiveNumber);
  cmd->add_option("--vocabulary", args->vocabulary,
                  "Vocabulary of the pipeline's descriptor (`firebot vocab train`): turns on loop closing and "
                  "map merging (overrides the config's loop_closing.vocabulary)");
  cmd->add_option("--save-map", args->save_map,
                  "Write the atlas (keyframes, points, covisibility) to this map file at the end (also after an "
                  "error or a stop signal)");
  cmd->add_option("--load-map", args->load_map,
                  "Start from a saved map: relocalise in it and extend it (same pipeline and vocabulary)");
  cmd->add_option("--blackout", args->blackouts,
                  "START:DURATION [s]: blank both cameras for this interval (a test of losing track, new maps "
                  "and merging); repeatable");
  cmd->add_flag("--no-eval", args->no_eval, "Do not evaluate against the dataset's ground truth");
  cmd->add_option("--baseline", args->baseline, "Stored SLAM baseline to compare with (exit 3 on a regression)");
  cmd->add_flag("--update-baseline", args->update_baseline, "Write this run's metrics over --baseline");
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  cmd->add_flag("--serve", args->serve,
                "Operator view in the browser while the SLAM runs: live thermal video, 3D map, trajectory "
                "(see --bind, --token, --linger)");
  add_view_options(*cmd, args->view);
  cmd->add_option("--linger", args->linger,
                  "With --serve: keep serving this many seconds after the run (-1: until Ctrl-C)")
      ->capture_default_str();
  cmd->callback([&action, args] {
    if (args->runs.empty() == args->dataset.empty()) throw CLI::ValidationError("give --dataset DIR or --runs RUNS.json");
    if (args->runs.empty() && (!args->shard.empty() || args->check))
      throw CLI::ValidationError("--shard and --check go with --runs RUNS.json");
    if (!args->runs.empty() && (!args->baseline.empty() || !args->save_map.empty() || !args->load_map.empty()))
      throw CLI::ValidationError("--runs: --baseline, --save-map and --load-map apply to one run (--dataset)");
    if (!args->runs.empty() && args->serve) throw CLI::ValidationError("--serve applies to one run (--dataset)");
    action = [args] { return args->runs.empty() ? run(*args) : run_list(*args); };
  });
}

CommandRegistrar registrar("slam", add_slam_command);

}  // namespace
}  // namespace firebot::cli
