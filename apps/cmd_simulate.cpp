// `firebot simulate`: writes a simulated thermal stereo-inertial garage
// sequence (ASL layout, exact calibration and ground truth, scene.json).

#include <chrono>
#include <iostream>

#include "apps/commands.h"
#include "core/params.h"
#include "core/progress.h"
#include "datasets/sim/simulator.h"

namespace firebot::cli {
namespace {

struct SimulateArgs {
  std::string preset = "tiny";
  std::string out;
  std::string config;
  long long seed = -1;   // -1: the preset's (or the config's)
  int frames = -1;       // -1: the preset's (or the config's)
  bool quiet = false;
};

int run(const SimulateArgs& args) {
  Json overrides = args.config.empty() ? Json::object() : read_json_file(args.config);
  if (overrides.is_null()) overrides = Json::object();
  if (overrides.is_object()) {
    if (args.seed >= 0) overrides["seed"] = args.seed;
    if (args.frames >= 0) overrides["frames"] = args.frames;
  }
  const sim::SimOptions options = sim::resolve_options(args.preset, overrides);
  const sim::Simulator simulator(options);
  const auto start = std::chrono::steady_clock::now();
  {
    // done/total, rate and ETA on a terminal; silent in logs and with --quiet.
    Progress progress("simulate", static_cast<std::size_t>(simulator.frame_count()), args.quiet ? 0 : -1);
    std::size_t reported = 0;
    simulator.write(args.out, [&](int done, int) {
      progress.advance(static_cast<std::size_t>(done) - reported);
      reported = static_cast<std::size_t>(done);
    });
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!args.quiet)
    std::cout << "simulate: wrote " << simulator.frame_count() << " pairs (" << options.width << "x" << options.height
              << ", heat " << sim::to_string(options.heat) << ", " << simulator.ffc_events().size()
              << " FFC events) to " << args.out << " in " << seconds << " s ("
              << simulator.frame_count() / std::max(seconds, 1e-9) << " pairs/s)\n";
  return 0;
}

void add_simulate_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("simulate", "Write a simulated thermal stereo-inertial garage sequence (ASL layout)");
  auto args = std::make_shared<SimulateArgs>();
  cmd->add_option("--preset", args->preset, "tiny | garage-cold | garage-warm | garage-hot | calib-rotation (the rig turned by hand in the garage, for calib cam-imu)");
  cmd->add_option("--out", args->out, "Output sequence folder")->required();
  cmd->add_option("--config", args->config, "JSON file overriding any option (scene.json's \"options\" lists them)");
  cmd->add_option("--seed", args->seed, "Seed of every random choice")->check(CLI::NonNegativeNumber);
  cmd->add_option("--frames", args->frames, "Number of stereo pairs (0 = the whole drive)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary line");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegister("simulate", add_simulate_command);

}  // namespace
}  // namespace firebot::cli
