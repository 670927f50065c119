// `firebot realism RUN.json... [--thesis FILE] [--image-stats FILE...]`:
// the benchmark rates of simulated sequences against the thesis's tables
// 10-12 by heat level, the thesis's trends checked on both, and the image
// statistics beside them (reports/realism.h), as Markdown on stdout and in
// --markdown, and as JSON in --json.

#include <fstream>
#include <iostream>

#include "apps/commands.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "reports/realism_document.h"
#include "slam/point_cloud.h"  // write_file_atomically

namespace firebot::cli {
namespace {

struct RealismArgs {
  std::vector<std::string> runs;
  std::string thesis;  // empty: the shipped reports/thesis_tables.json (core/data_paths.h)
  std::vector<std::string> image_stats;
  std::string markdown;
  std::string json;
  report::RealismTolerances tolerances;
  bool quiet = false;
};

int run(const RealismArgs& args) {
  std::vector<report::RunFile> runs;
  report::RealismInputs inputs;
  for (const auto& path : args.runs) {
    runs.push_back(report::load_run_file(path));
    inputs.runs.emplace_back(path);
  }
  inputs.thesis = args.thesis.empty() ? find_data_file("reports/thesis_tables.json").string() : args.thesis;
  const report::ThesisTables thesis = report::load_thesis_tables(inputs.thesis);
  for (const auto& path : args.image_stats) inputs.image_stats.push_back(report::load_image_stats(path));

  const auto comparison = report::compare_with_thesis(report::merge_runs(runs), thesis, args.tolerances);
  const std::string markdown = report::realism_markdown(comparison, inputs);
  if (!args.quiet) std::cout << markdown;
  if (!args.markdown.empty()) slam::write_file_atomically(args.markdown, markdown);
  if (!args.json.empty()) slam::write_file_atomically(args.json, report::realism_json(comparison, inputs).dump(1) + "\n");
  return 0;
}

void add_realism_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("realism", "Benchmark runs of simulated sequences against the thesis's tables 10-12");
  auto args = std::make_shared<RealismArgs>();
  cmd->add_option("runs", args->runs,
                  "Run files of `firebot bench` (each dataset is compared with the thesis table of "
                  "its heat level: scene.json's, or cold/warm/hot in its name)")
      ->required();
  cmd->add_option("--thesis", args->thesis,
                  "The thesis tables (schema firebot.thesis-tables/1; default: the shipped reports/thesis_tables.json)");
  cmd->add_option("--image-stats", args->image_stats, "`firebot image-stats --json` files to add (repeatable)");
  cmd->add_option("--markdown", args->markdown, "Write the report as Markdown");
  cmd->add_option("--json", args->json, "Write the comparison as JSON (schema firebot.realism/1)");
  cmd->add_option("--rate-tolerance", args->tolerances.rate_abs, "Match rate and recall: allowed absolute difference")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--keypoint-tolerance", args->tolerances.keypoints_rel, "Keypoints: allowed relative difference")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args->quiet, "Do not print the report");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterRealism("realism", add_realism_command);

}  // namespace
}  // namespace firebot::cli
