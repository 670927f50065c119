// `firebot cnn-patches`: training pairs for the CNN descriptor (thesis sec.
// 4.3.2) from simulated sequences with ground-truth depth: keypoints on the
// rectified left image and the patch at their true position in the right
// image, written as .npy for cnn/train.py (bench/cnn_patch_export.h).

#include <iostream>

#include "apps/commands.h"
#include "core/error.h"
#include "bench/cnn_patch_export.h"

namespace firebot::cli {
namespace {

struct CnnPatchesArgs {
  std::vector<std::string> datasets;
  std::string out;
  std::vector<std::string> extractors = {"surf", "orb"};
  int size = 32;
  double scale = 1.5;
  int max_window = 128;
  std::size_t first = 0, count = 0, stride = 1;
  std::size_t max_per_pair = 300;
  std::uint64_t seed = 1;
  std::string thermal;
  bool quiet = false;
};

int run(const CnnPatchesArgs& args) {
  cnn::PatchExportOptions options;
  for (const auto& d : args.datasets) options.datasets.emplace_back(d);
  options.out = args.out;
  options.extractors = args.extractors;
  options.geometry.size = args.size;
  options.geometry.scale = args.scale;
  options.geometry.max_window = args.max_window;
  options.selection.first = args.first;
  if (args.count > 0) options.selection.count = args.count;
  options.selection.stride = args.stride;
  options.max_per_pair = args.max_per_pair;
  options.seed = args.seed;
  if (!args.thermal.empty()) options.thermal = thermal_params_from_file(args.thermal);
  options.progress = args.quiet ? 0 : -1;
  const cnn::PatchExportResult result = cnn::export_training_patches(options);
  std::cout << "cnn-patches: " << result.patches << " matching patch pairs from " << result.pairs_used
            << " stereo pairs (skipped: " << result.no_truth << " without true position, " << result.outside
            << " outside image or mask), wrote " << args.out << '\n';
  return 0;
}

void add_cnn_patches_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("cnn-patches", "Export matching stereo patch pairs for CNN descriptor training");
  auto args = std::make_shared<CnnPatchesArgs>();
  cmd->add_option("--dataset", args->datasets, "Simulated ASL sequence with depth (repeatable)")->required();
  cmd->add_option("--out", args->out, "Output folder (left.npy, right.npy, group.npy, meta.json)")->required();
  cmd->add_option("--extractors", args->extractors, "Extractor types, thesis settings (default: surf,orb)")
      ->delimiter(',');
  cmd->add_option("--size", args->size, "Patch side [px]: 32 or 64")->check(CLI::IsMember({32, 64}));
  cmd->add_option("--scale", args->scale, "Window side / keypoint size")->check(CLI::Range(0.1, 10.0));
  cmd->add_option("--max-window", args->max_window, "Largest window side [px]")->check(CLI::Range(8, 1024));
  cmd->add_option("--first", args->first, "Index of the first pair");
  cmd->add_option("--count", args->count, "Number of pairs after stride (0 = all)");
  cmd->add_option("--stride", args->stride, "Use every N-th pair")->check(CLI::PositiveNumber);
  cmd->add_option("--max-per-pair", args->max_per_pair, "Keypoints drawn per pair and extractor")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", args->seed, "Seed of the keypoint draw");
  cmd->add_option("--thermal", args->thermal, "Thermal JSON config (configs/thermal.json shape)");
  cmd->add_flag("--quiet", args->quiet, "No progress");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterCnnPatches("cnn-patches", add_cnn_patches_command);

}  // namespace
}  // namespace firebot::cli
