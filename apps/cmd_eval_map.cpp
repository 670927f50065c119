// `firebot eval-map`: accuracy of the SLAM's map against the simulated
// garage: map points aligned into the simulator's world with the SE3
// alignment of the SLAM trajectory to the ground truth, then their distances
// to the nearest true surface (slam/map_evaluation.h), written as
// OUT/eval_map.json with a short summary on stdout.

#include <cmath>
#include <cstdio>
#include <iostream>

#include "apps/commands.h"
#include "core/error.h"
#include "slam/map_evaluation.h"

namespace firebot::cli {
namespace {

struct EvalMapArgs {
  std::string map;
  std::string scene;
  std::string trajectory;
  std::string groundtruth;
  std::string out;
  std::string align = "se3";
  double max_dt_ms = 20.0;
  bool quiet = false;
};

void print_summary(const Json& m) {
  std::printf("eval-map: %zu points (%zu more than 25 cm outside the room), aligned by %zu poses (%s from %s, "
              "trajectory ATE rmse %.4f m)\n",
              m["points"].get<std::size_t>(), m["outside_room"].get<std::size_t>(), m["associated"].get<std::size_t>(),
              m["alignment"]["type"].get<std::string>().c_str(), m["alignment"]["from"].get<std::string>().c_str(),
              m["trajectory_ate"]["rmse"].get<double>());
  if (m["distance_m"].is_null()) return;
  const Json& d = m["distance_m"];
  std::printf("distance to the nearest surface [m]: median %.4f  p90 %.4f  mean %.4f  max %.4f\n",
              d["median"].get<double>(), d["p90"].get<double>(), d["mean"].get<double>(), d["max"].get<double>());
  std::printf("within 5 cm %.1f %%, 10 cm %.1f %%, 25 cm %.1f %%\n", 100 * m["within_5cm"].get<double>(),
              100 * m["within_10cm"].get<double>(), 100 * m["within_25cm"].get<double>());
}

int run(const EvalMapArgs& args) {
  slam::MapEvalOptions options;
  options.map = args.map;
  options.scene = args.scene;
  options.trajectory = args.trajectory;
  options.groundtruth = args.groundtruth;
  options.out_dir = args.out;
  options.alignment = slam::parse_alignment(args.align);
  options.max_difference_ns = static_cast<TimestampNs>(std::llround(args.max_dt_ms * 1e6));
  const Json m = slam::evaluate_map_files(options);
  if (!args.quiet) {
    print_summary(m);
    const std::filesystem::path out = args.out.empty() ? std::filesystem::path(args.map).parent_path() : std::filesystem::path(args.out);
    std::cout << "eval-map: wrote " << (out.empty() ? std::filesystem::path(".") : out).string() << "/eval_map.json\n";
  }
  return 0;
}

void add_eval_map_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("eval-map", "Map accuracy against the simulated garage: point-to-surface distances (eval_map.json)");
  auto args = std::make_shared<EvalMapArgs>();
  cmd->add_option("map", args->map, "Map points (PLY with vertex x, y, z) in the SLAM's world frame")->required();
  cmd->add_option("--trajectory", args->trajectory, "The SLAM's trajectory (TUM), in the map's frame")->required();
  cmd->add_option("--gt", args->groundtruth, "Ground truth: TUM or ASL csv file, or the dataset folder")->required();
  cmd->add_option("--scene", args->scene, "The simulator's scene.json (default: the dataset's, next to the ground truth)");
  cmd->add_option("--out", args->out, "Output folder for eval_map.json (default: the map's folder)");
  cmd->add_option("--align", args->align, "Alignment of the trajectory onto the ground truth: se3, sim3 or none")
      ->capture_default_str();
  cmd->add_option("--max-dt-ms", args->max_dt_ms, "Largest time difference of an associated pose pair [ms]")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args->quiet, "No summary");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterEvalMap("eval-map", add_eval_map_command);

}  // namespace
}  // namespace firebot::cli
