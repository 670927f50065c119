// `firebot eval`: accuracy of an estimated trajectory against ground truth
// (ATE after alignment, RPE per metre and per second; slam/evaluation.h),
// written as OUT/eval.json and OUT/eval.svg with a short table on stdout.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>

#include "apps/commands.h"
#include "core/error.h"
#include "slam/evaluation.h"

namespace firebot::cli {
namespace {

struct EvalArgs {
  std::string estimate;
  std::string groundtruth;
  std::string align = "se3";
  std::string frame;  // empty: from the estimate's file name
  std::vector<std::string> deltas;  // empty: 1m and 1s
  double max_dt_ms = 20.0;
  std::string scene;
  std::string out;
  bool no_plot = false;
  bool quiet = false;
};

double number_or_nan(const Json& j) { return j.is_number() ? j.get<double>() : std::nan(""); }

// `deltas`: the RPE keys in the order asked for (the json sorts them by name).
void print_table(const Json& e, const std::vector<slam::RpeDelta>& deltas) {
  std::printf("eval: %zu of %zu poses associated (max dt %g ms), %s alignment (scale %.4f), gt path %.2f m over %.1f s\n",
              e["associated"].get<std::size_t>(), e["estimate_poses"].get<std::size_t>(),
              e["max_difference_ms"].get<double>(), e["alignment"]["type"].get<std::string>().c_str(),
              e["alignment"]["scale"].get<double>(), e["path_length_m"].get<double>(), e["duration_s"].get<double>());
  if (e["lateral_spread_m"].get<double>() < 0.25)
    std::printf("note: the ground truth lies on a line (%.3f m across it): the rotation about it is not determined\n",
                e["lateral_spread_m"].get<double>());
  const Json& ate = e["ate"];
  std::printf("ATE   rmse %.4f m (%.2f %% of path)  mean %.4f  median %.4f  max %.4f  std %.4f\n",
              ate["rmse"].get<double>(), number_or_nan(e["ate_percent_of_path"]), ate["mean"].get<double>(),
              ate["median"].get<double>(), ate["max"].get<double>(), ate["std"].get<double>());
  std::printf("RPE   %-6s %6s %10s %10s %10s %9s %10s\n", "delta", "pairs", "t rmse [m]", "t mean [m]", "t max [m]",
              "t [%]", "r rmse [deg]");
  for (const slam::RpeDelta& delta : deltas) {
    const std::string name = delta.name();
    const Json& r = e["rpe"][name];
    if (r["pairs"].get<std::size_t>() == 0) {
      std::printf("      %-6s %6d   (no pair: the ground truth is shorter than the delta)\n", name.c_str(), 0);
      continue;
    }
    std::printf("      %-6s %6zu %10.4f %10.4f %10.4f %9.3f %10.4f\n", name.c_str(), r["pairs"].get<std::size_t>(),
                r["translation_m"]["rmse"].get<double>(), r["translation_m"]["mean"].get<double>(),
                r["translation_m"]["max"].get<double>(), number_or_nan(r["translation_percent"]),
                r["rotation_deg"]["rmse"].get<double>());
  }
}

// The frame asked for, else the one the file name says (trajectory_body.tum: body).
slam::TrajectoryFrame frame_of(const EvalArgs& args, std::string& why) {
  if (!args.frame.empty()) {
    why = "--frame";
    return slam::parse_frame(args.frame);
  }
  why = "from the file name; --frame to choose";
  return slam::frame_of_file(args.estimate);
}

int run(const EvalArgs& args) {
  slam::EvalOptions options;
  options.estimate = args.estimate;
  options.groundtruth = args.groundtruth;
  std::string why;
  options.frame = frame_of(args, why);
  options.scene = args.scene;
  options.out_dir = args.out;
  options.write_svg = !args.no_plot;
  options.settings.alignment = slam::parse_alignment(args.align);
  options.settings.max_difference_ns = static_cast<TimestampNs>(std::llround(args.max_dt_ms * 1e6));
  if (!args.deltas.empty()) {
    options.settings.deltas.clear();
    std::set<std::string> seen;  // a delta given twice is measured once
    for (const std::string& d : args.deltas) {
      const slam::RpeDelta delta = slam::parse_delta(d);
      if (seen.insert(delta.name()).second) options.settings.deltas.push_back(delta);
    }
  }
  const Json e = slam::evaluate_files(options);
  if (!args.quiet) {
    std::printf("eval: %s frame (%s): ground truth %s%s%s\n", slam::to_string(options.frame).c_str(), why.c_str(),
                e["groundtruth_file"].get<std::string>().c_str(),
                e["groundtruth_derived"].get<bool>() ? ", derived through cam0's T_BS" : "",
                e["groundtruth_interpolated"].get<bool>() ? ", interpolated to the estimate's stamps" : "");
    print_table(e, options.settings.deltas);
    const std::filesystem::path out = args.out.empty() ? std::filesystem::path(args.estimate).parent_path() : std::filesystem::path(args.out);
    std::cout << "eval: wrote " << (out.empty() ? std::filesystem::path(".") : out).string() << "/eval.json"
              << (e["plot"].is_null() ? "" : " and eval.svg") << '\n';
  }
  return 0;
}

void add_eval_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("eval", "Trajectory accuracy against ground truth: ATE, RPE per 1 m and 1 s (eval.json, eval.svg)");
  auto args = std::make_shared<EvalArgs>();
  cmd->add_option("estimate", args->estimate, "Estimated trajectory (TUM, or ASL csv)")->required();
  cmd->add_option("groundtruth", args->groundtruth,
                  "Ground truth: TUM or ASL csv file (taken to be of the estimate's frame), or a dataset folder "
                  "(camera: groundtruth.tum, body: mav0/state_groundtruth_estimate0/data.csv; either derived from the "
                  "other through cam0's T_BS when missing)")
      ->required();
  cmd->add_option("--frame", args->frame,
                  "Frame of the estimate: camera (left camera, trajectory.tum; against groundtruth.tum) or body "
                  "(IMU, trajectory_body.tum; against the ASL ground truth, interpolated to the estimate's stamps). "
                  "Default: body for a file name ending in _body, else camera")
      ->check(CLI::IsMember({"camera", "body"}, CLI::ignore_case));
  cmd->add_option("--align", args->align, "Alignment of the estimate onto the ground truth: se3, sim3 or none")
      ->capture_default_str();
  cmd->add_option("--delta", args->deltas, "RPE spacing, metres of path or seconds, e.g. 1m, 1s (repeatable; default both)")
      ->delimiter(',');
  cmd->add_option("--max-dt-ms", args->max_dt_ms, "Largest time difference of an associated pose pair [ms]")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--scene", args->scene,
                  "Simulator scene.json: floor plan under the plot, RPE around FFC freezes (default: the dataset's, if any)");
  cmd->add_option("--out", args->out, "Output folder for eval.json and eval.svg (default: the estimate's folder)");
  cmd->add_flag("--no-plot", args->no_plot, "Do not write eval.svg");
  cmd->add_flag("--quiet", args->quiet, "No table");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterEval("eval", add_eval_command);

}  // namespace
}  // namespace firebot::cli
