// `firebot loops`: the thesis's loop-candidate experiment (secs. 4.5.1,
// 5.5.1) on one sequence with a trained vocabulary, judged against the
// sequence's ground truth when it has one (places/loop_benchmark.h).

#include <cstdio>
#include <iostream>

#include "apps/commands.h"
#include "apps/place_pipeline.h"
#include "core/error.h"
#include "places/loop_benchmark.h"
#include "places/loop_outputs.h"

namespace firebot::cli {
namespace {

struct LoopsArgs {
  std::string dataset;
  std::string vocabulary;
  std::string out;
  PipelineArgs pipeline;
  places::LoopBenchmarkOptions options;  // the protocol's numbers, defaults of the thesis
  bool no_epipolar = false;
  bool quiet = false;
};

std::string number(const std::optional<double>& v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", v.value_or(0.0));
  return v ? text : "-";
}

void print_summary(const places::LoopBenchmarkResult& r, const LoopsArgs& args) {
  const places::PrPoint& p = r.at_threshold;
  std::printf("loops: %zu images, %zu queries; %zu candidates at score >= %.3f", r.images.size(), r.candidates.size(),
              p.accepted, args.options.score_threshold);
  if (r.has_ground_truth) {
    std::printf(": %zu true, %zu false, precision %s; %zu revisits, %zu found, recall %s\n", p.true_accepted,
                p.accepted - p.true_accepted, number(p.precision).c_str(), r.revisits, p.revisits_found,
                number(p.recall).c_str());
    if (r.best_at_full_precision)
      std::printf("loops: best recall at precision 1.0: %s at score >= %.4f (%zu candidates)\n",
                  number(r.best_at_full_precision->recall).c_str(), r.best_at_full_precision->threshold,
                  r.best_at_full_precision->accepted);
    else
      std::printf("loops: no threshold accepts only true candidates\n");
    if (r.score_only_best)
      std::printf("loops: by the score alone (no feature check): recall %s at precision 1.0, score >= %.4f\n",
                  number(r.score_only_best->recall).c_str(), r.score_only_best->threshold);
  } else {
    std::printf(" (no ground truth)\n");
  }
  std::printf("loops: wrote %s/loops.json, loops.md, similarity.png\n", args.out.c_str());
}

int run(const LoopsArgs& args) {
  const PlacePipeline p = resolve_place_pipeline(args.pipeline);
  const places::Vocabulary vocabulary = places::Vocabulary::load(args.vocabulary);
  prepare_output_folder(args.out);
  places::LoopBenchmarkOptions options = args.options;
  options.dataset = args.dataset;
  options.vocabulary_name = args.vocabulary;
  options.epipolar.enabled = !args.no_epipolar;
  options.features = place_feature_options(p, args.quiet);

  const places::LoopBenchmarkResult result = places::run_loop_benchmark(vocabulary, *p.pipeline, p.json, options);
  for (const std::string& w : result.warnings) std::cerr << "warning: " << w << '\n';
  places::write_loop_outputs(args.out, result, options, vocabulary, p.json, p.source);
  if (!args.quiet) print_summary(result, args);
  return 0;
}

void add_loops_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("loops", "Loop-closure candidates by bag of words (thesis sec. 5.5.1, table 15)");
  auto args = std::make_shared<LoopsArgs>();
  places::LoopBenchmarkOptions& o = args->options;
  cmd->add_option("--dataset", args->dataset, "ASL sequence folder")->required();
  cmd->add_option("--vocab", args->vocabulary, "Vocabulary file (`firebot vocab train`)")->required();
  cmd->add_option("--out", args->out, "Output folder for loops.json, loops.md and similarity.png")->required();
  add_pipeline_options(*cmd, args->pipeline);
  cmd->add_option("--every", o.every, "Use every N-th pair")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--min-gap", o.min_gap_s, "A candidate is at least this much older than the query [s]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--score", o.score_threshold, "Similarity threshold of a candidate")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--rms", o.verification.max_rms_px, "Largest RMS of the matched coordinates (eq. 46) [px]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--min-matches", o.verification.min_matches, "Fewest matches of an accepted candidate")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-epipolar", args->no_epipolar,
                "Eq. 46 over every match of the direct-index nodes, without the RANSAC check of their geometry");
  cmd->add_option("--levels-up", o.levels_up, "Match within direct-index nodes this many levels above the words")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--true-distance", o.same_place.distance_m, "A true candidate: camera centres this close [m]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--true-heading", o.same_place.heading_deg, "... and optical axes this close [deg]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  cmd->add_option("--revisit-gap", o.revisit_gap_s, "A revisit: an earlier image of the place this much older [s]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterLoops("loops", add_loops_command);

}  // namespace
}  // namespace firebot::cli
