// `firebot simulate`: writes a simulated thermal stereo-inertial garage
// sequence (ASL layout, calibration as written by the rig, ground truth, scene.json).

#include <chrono>
#include <filesystem>
#include <iostream>

#include "apps/commands.h"
#include "core/error.h"
#include "core/params.h"
#include "core/progress.h"
#include "datasets/sim/sim_calibration_board.h"
#include "datasets/sim/sim_imu_calibration.h"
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
  bool reuse = false;
};

namespace fs = std::filesystem;

// The option names whose values differ between two scene.json "options"
// objects (a key present in only one counts as different).
std::string differing_options(const Json& old_options, const Json& new_options) {
  std::string names;
  auto add = [&names](const std::string& key) { names += (names.empty() ? "" : ", ") + key; };
  for (const auto& [key, value] : new_options.items())
    if (!old_options.contains(key) || old_options[key] != value) add(key);
  for (const auto& [key, value] : old_options.items())
    if (!new_options.contains(key)) add(key);
  return names;
}

// --reuse: true when `out` already holds this simulation (a complete one:
// scene.json is written last, with the same options). A folder that holds
// another simulation is cleared first, so no file of the old one (a longer
// drive's images, truth/ of a calibration error) survives; a folder that
// firebot simulate did not write is never cleared.
bool reuse_or_clear(const fs::path& out, const Json& new_options, bool quiet) {
  const fs::path scene_file = out / "scene.json";
  if (!fs::exists(scene_file)) return false;
  Json old;
  try {
    old = read_json_file(scene_file.string());
  } catch (const std::exception&) {
    old = Json();
  }
  if (!old.is_object() || old.value("generator", std::string()) != "firebot simulate") {
    if (!quiet) std::cout << "simulate: " << scene_file.string() << " was not written by firebot simulate; writing over it\n";
    return false;
  }
  const Json old_options = old.value("options", Json::object());
  if (old_options == new_options) {
    if (!quiet) std::cout << "simulate: " << out.string() << " already holds this simulation; kept (--reuse)\n";
    return true;
  }
  if (!quiet)
    std::cout << "simulate: " << out.string() << " holds another simulation (options differ: "
              << differing_options(old_options, new_options) << "); writing it again\n";
  for (const char* name : {"mav0", "truth", "scene.json", "groundtruth.tum", "truth.json"}) fs::remove_all(out / name);
  return false;
}

// Runs `write(progress)` with done/total, rate and ETA on a terminal
// (silent in logs and with --quiet); returns the seconds it took.
template <typename Write>
double write_with_progress(const std::string& label, std::size_t total, bool quiet, Write&& write) {
  const auto start = std::chrono::steady_clock::now();
  Progress progress(label, total, quiet ? 0 : -1);
  std::size_t reported = 0;
  write([&](std::size_t done) {
    progress.advance(done - reported);
    reported = done;
  });
  return seconds_since(start);
}

// The calibration-board recording (datasets/sim/sim_calibration_board.h):
// its own options, the cameras of another preset.
int run_calib_board(const SimulateArgs& args, Json overrides) {
  if (overrides.is_object()) {
    if (args.seed >= 0) overrides["seed"] = args.seed;
    if (args.frames > 0) overrides["frames"] = args.frames;
  }
  const sim::BoardOptions board = sim::resolve_board_options(overrides);
  const sim::BoardSimulator simulator(board, sim::resolve_options(board.camera_preset, {{"seed", board.seed}}));
  const double seconds = write_with_progress(
      "simulate", static_cast<std::size_t>(simulator.frame_count()), args.quiet, [&](const auto& advance) {
        simulator.write(args.out, [&](int done, int) { advance(static_cast<std::size_t>(done)); });
      });
  if (!args.quiet)
    std::cout << "simulate: wrote " << simulator.frame_count() << " board pairs (" << board.columns << "x"
              << board.rows << " asymmetric circle grid, " << board.step_m * 1000 << " mm step) to " << args.out
              << " in " << seconds << " s; the true calibration is in " << args.out << "/truth/\n";
  return 0;
}

// IMU calibration recordings (calib-imu-static, calib-six-position):
// datasets/sim/sim_imu_calibration.h. They have no frames.
int run_imu_calibration(const SimulateArgs& args, Json overrides) {
  if (args.frames >= 0) throw ConfigError("simulate: --frames does not apply to preset '" + args.preset + "'");
  if (overrides.is_object()) overrides.erase("frames");
  const sim::ImuCalibSimOptions options = sim::resolve_imu_calibration_options(args.preset, overrides);
  std::size_t written = 0;
  const double seconds = write_with_progress(
      "simulate " + args.preset, sim::imu_calibration_sample_count(options), args.quiet, [&](const auto& advance) {
        written = sim::write_imu_calibration(options, args.out, [&](std::size_t done, std::size_t) { advance(done); });
      });
  if (!args.quiet)
    std::cout << "simulate: wrote " << written << " IMU samples (" << args.preset << ", " << options.rate_hz
              << " Hz) and truth.json to " << args.out << " in " << seconds << " s\n";
  return 0;
}

int run(const SimulateArgs& args) {
  if (args.preset == "calib-board")
    return run_calib_board(args, args.config.empty() ? Json::object() : read_json_file(args.config));
  Json overrides = args.config.empty() ? Json::object() : read_json_file(args.config);
  if (overrides.is_null()) overrides = Json::object();
  if (overrides.is_object()) {
    if (args.seed >= 0) overrides["seed"] = args.seed;
    if (args.frames >= 0) overrides["frames"] = args.frames;
  }
  if (sim::is_imu_calibration_preset(args.preset)) return run_imu_calibration(args, overrides);
  const sim::SimOptions options = sim::resolve_options(args.preset, overrides);
  const sim::Simulator simulator(options);
  if (args.reuse && reuse_or_clear(args.out, simulator.scene_json()["options"], args.quiet)) return 0;
  const double seconds = write_with_progress(
      "simulate", static_cast<std::size_t>(simulator.frame_count()), args.quiet, [&](const auto& advance) {
        simulator.write(args.out, [&](int done, int) { advance(static_cast<std::size_t>(done)); });
      });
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
  cmd->add_option("--preset", args->preset,
                  "tiny | garage-cold | garage-warm | garage-hot; calibration recordings (README 'Calibrate your "
                  "rig'): calib-board | calib-imu-static | calib-six-position | calib-rotation");
  cmd->add_option("--out", args->out, "Output sequence folder")->required();
  cmd->add_option("--config", args->config, "JSON file overriding any option (scene.json's \"options\" lists them)");
  cmd->add_option("--seed", args->seed, "Seed of every random choice")->check(CLI::NonNegativeNumber);
  cmd->add_option("--frames", args->frames, "Number of stereo pairs (0 = the whole drive)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary line");
  cmd->add_flag("--reuse", args->reuse,
                "Keep --out when it already holds this simulation (scene.json's options equal); otherwise clear "
                "the old simulation there and write it again (garage presets)");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterSimulate("simulate", add_simulate_command);

}  // namespace
}  // namespace firebot::cli
