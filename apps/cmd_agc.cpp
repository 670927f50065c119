// `firebot agc`: AGC previews, hot-mask overlays and per-frame dynamic range.

#include <iostream>

#include "apps/commands.h"
#include "apps/agc_job.h"
#include "core/error.h"

namespace firebot::cli {
namespace {

struct AgcArgs {
  std::string dataset;
  std::string out;
  std::string config;
  std::size_t first = 0;
  std::size_t count = 0;  // 0 = all
  std::size_t stride = 1;
  double pair_tolerance_ms = 5.0;
  bool no_images = false;
  bool quiet = false;
};

int run(const AgcArgs& args) {
  AgcJobOptions options;
  options.dataset = args.dataset;
  options.out = args.out;
  if (!args.config.empty()) options.thermal_config = read_json_file(args.config);
  options.thermal = args.config.empty() ? thermal_params_from_json(options.thermal_config)
                                        : thermal_params_from_file(args.config);
  options.selection.first = args.first;
  if (args.count > 0) options.selection.count = args.count;
  options.selection.stride = args.stride;
  options.pairing.tolerance_ns = static_cast<TimestampNs>(args.pair_tolerance_ms * 1e6);
  options.write_images = !args.no_images;
  options.progress = args.quiet ? 0 : -1;

  const AgcJobSummary summary = run_agc_job(options);
  if (summary.unpaired_left + summary.unpaired_right > 0)
    std::cerr << "warning: " << summary.unpaired_left << " left and " << summary.unpaired_right
              << " right images have no partner within the pairing tolerance (listed in agc.json)\n";
  if (!args.quiet)
    std::cout << "agc: " << summary.pairs_processed << " pairs, " << summary.frozen_frames
              << " frozen frames; wrote " << summary.json_file.string() << '\n';
  return 0;
}

void add_agc_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("agc", "Linear AGC (eqs. 9-11), hot mask and frozen-frame detection over a sequence");
  auto args = std::make_shared<AgcArgs>();
  cmd->add_option("--dataset", args->dataset, "ASL sequence folder (contains mav0/)")->required();
  cmd->add_option("--out", args->out, "Output folder for previews, overlays and agc.json")->required();
  cmd->add_option("--config", args->config, "Thermal JSON config (see configs/thermal.json); defaults of sec. 5.1");
  cmd->add_option("--first", args->first, "Index of the first stereo pair");
  cmd->add_option("--count", args->count, "Number of pairs (0 = all)");
  cmd->add_option("--stride", args->stride, "Use every N-th pair")->check(CLI::PositiveNumber);
  cmd->add_option("--pair-tolerance-ms", args->pair_tolerance_ms, "Max left/right time difference of a pair [ms]")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-images", args->no_images, "Write agc.json only");
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary line");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterAgc("agc", add_agc_command);

}  // namespace
}  // namespace firebot::cli
