// `firebot keypoints`: mean keypoints per left frame of some extractors over
// one or more sequences (AGC'd, hot-masked, rectified, as in the benchmark).

#include <cstdio>
#include <fstream>
#include <iostream>

#include "apps/commands.h"
#include "bench/keypoint_survey.h"
#include "core/error.h"

namespace firebot::cli {
namespace {

struct KeypointsArgs {
  std::vector<std::string> datasets;
  std::vector<std::string> extractors = {"sift", "orb", "fast", "gftt"};
  std::string params;
  std::string json;
  std::size_t first = 0;
  std::size_t count = 0;
  std::size_t stride = 1;
  bool quiet = false;
};

int run(const KeypointsArgs& args) {
  KeypointSurveyOptions options;
  for (const auto& d : args.datasets) options.datasets.emplace_back(d);
  options.extractors = args.extractors;
  if (!args.params.empty()) options.params = read_json_file(args.params);
  options.selection.first = args.first;
  if (args.count > 0) options.selection.count = args.count;
  options.selection.stride = args.stride;
  options.progress = args.quiet ? 0 : -1;

  const auto rows = survey_keypoints(options);
  std::printf("%-24s %-16s %7s %10s %9s\n", "dataset", "extractor", "frames", "mean kps", "std");
  for (const auto& row : rows)
    std::printf("%-24s %-16s %7zu %10.1f %9.1f\n", row.dataset.c_str(), row.extractor.c_str(), row.frames, row.mean,
                row.stddev);
  if (!args.json.empty()) {
    std::ofstream out(args.json);
    out << to_json(rows).dump(1) << '\n';
    if (!out) throw DataError(args.json, "cannot write JSON");
  }
  return 0;
}

void add_keypoints_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("keypoints", "Mean keypoints per left frame of extractors over sequences");
  auto args = std::make_shared<KeypointsArgs>();
  cmd->add_option("--dataset", args->datasets, "ASL sequence folder (repeatable)")->required();
  cmd->add_option("--extractors", args->extractors, "Extractor types (default: sift orb fast gftt)")->delimiter(',');
  cmd->add_option("--params", args->params, "JSON {\"<type>\": {params}} overriding the thesis defaults");
  cmd->add_option("--json", args->json, "Also write the table as JSON");
  cmd->add_option("--first", args->first, "Index of the first pair");
  cmd->add_option("--count", args->count, "Number of pairs (0 = all)");
  cmd->add_option("--stride", args->stride, "Use every N-th pair")->check(CLI::PositiveNumber);
  cmd->add_flag("--quiet", args->quiet, "No progress");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterKeypoints("keypoints", add_keypoints_command);

}  // namespace
}  // namespace firebot::cli
