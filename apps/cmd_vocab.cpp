// `firebot vocab`: vocabularies of visual words for place recognition.
//   vocab train  trains one for a pipeline's descriptor on sequences and
//                writes VOC and its training record VOC.json
//   vocab info   prints a vocabulary's header

#include <cstdio>
#include <fstream>
#include <iostream>

#include "apps/commands.h"
#include "apps/place_pipeline.h"
#include "core/error.h"
#include "places/vocabulary_header.h"
#include "places/vocabulary_training.h"

namespace firebot::cli {
namespace {

struct TrainArgs {
  std::vector<std::string> datasets;
  std::string out;
  PipelineArgs pipeline;
  int branching = 10;  // k and L of ORB-SLAM3's vocabulary, which the thesis adopted (sec. 5.5.1)
  int levels = 6;
  std::size_t stride = 5;
  std::uint64_t seed = 1;
  std::string scoring = "l2";
  bool quiet = false;
};

std::filesystem::path record_file(const std::string& vocabulary) { return vocabulary + ".json"; }

void write_record(const std::filesystem::path& file, const Json& record) {
  std::ofstream out(file);
  out << record.dump(1) << '\n';
  if (!out) throw DataError(file, "cannot write the training record");
}

void print_training(const Json& r, const std::string& out) {
  const Json& v = r["vocabulary"];
  std::printf("vocab: %s (%s, %d columns, %s), k = %d, L = %d: %zu words from %llu descriptors of %llu images\n",
              v["pipeline_name"].get<std::string>().c_str(), v["descriptor_type"].get<std::string>().c_str(),
              v["descriptor_cols"].get<int>(), v["norm"].get<std::string>().c_str(), v["branching"].get<int>(),
              v["levels"].get<int>(), r["words"].get<std::size_t>(), r["descriptors"].get<unsigned long long>(),
              r["images"].get<unsigned long long>());
  std::printf("vocab: %.1f s (features %.1f s, clustering %.1f s), peak memory %.0f MiB, file %.1f MB\n",
              r["training_seconds"].get<double>(), r["feature_seconds"].get<double>(),
              r["clustering_seconds"].get<double>(), r["peak_rss_bytes"].get<double>() / 1048576.0,
              r["file_bytes"].is_number() ? r["file_bytes"].get<double>() / 1e6 : 0.0);
  std::printf("vocab: wrote %s and %s\n", out.c_str(), record_file(out).string().c_str());
}

int run_train(const TrainArgs& args) {
  const PlacePipeline p = resolve_place_pipeline(args.pipeline);
  prepare_output_folder(std::filesystem::path(args.out).parent_path());
  places::VocabularyTrainingOptions options;
  for (const auto& d : args.datasets) options.datasets.emplace_back(d);
  options.stride = args.stride;
  options.features = place_feature_options(p, args.quiet);
  options.params.branching = args.branching;
  options.params.levels = args.levels;
  options.params.seed = args.seed;
  options.params.scoring = places::scoring_from_string(args.scoring, "--scoring");

  const places::VocabularyTrainingResult result = places::train_vocabulary(*p.pipeline, p.json, options);
  result.vocabulary.save(args.out);
  const Json record = places::training_record(result, options, p.json, p.source, args.out);
  write_record(record_file(args.out), record);
  if (!args.quiet) print_training(record, args.out);
  return 0;
}

int run_info(const std::string& file) {
  const places::Vocabulary vocabulary = places::Vocabulary::load(file);
  const Json header = places::vocabulary_header(vocabulary);
  for (const auto& [key, value] : header.items())
    std::cout << key << ": " << (value.is_string() ? value.get<std::string>() : value.dump()) << '\n';
  return 0;
}

void add_train(CLI::App& vocab, Action& action) {
  auto* cmd = vocab.add_subcommand("train", "Train a vocabulary tree (k-means, TF-IDF) for a pipeline's descriptor");
  auto args = std::make_shared<TrainArgs>();
  cmd->add_option("--dataset", args->datasets, "ASL sequence folder (repeatable)")->required();
  cmd->add_option("--out", args->out, "Vocabulary file to write (its training record goes to OUT.json)")->required();
  add_pipeline_options(*cmd, args->pipeline);
  cmd->add_option("--k", args->branching, "Branches per node")->capture_default_str()->check(CLI::Range(2, 1000));
  cmd->add_option("--levels", args->levels, "Levels of the tree (words at this depth)")
      ->capture_default_str()
      ->check(CLI::Range(1, 12));
  cmd->add_option("--stride", args->stride, "Use every N-th pair of each dataset")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", args->seed, "Seed of the k-means++ initialisation")->capture_default_str();
  cmd->add_option("--scoring", args->scoring, "Similarity score: l2 (eq. 45) or l1")
      ->capture_default_str()
      ->check(CLI::IsMember({"l2", "l1"}));
  cmd->add_flag("--quiet", args->quiet, "No progress and no summary");
  cmd->callback([&action, args] { action = [args] { return run_train(*args); }; });
}

void add_info(CLI::App& vocab, Action& action) {
  auto* cmd = vocab.add_subcommand("info", "Print a vocabulary's header (descriptor, pipeline, k, L, words)");
  auto file = std::make_shared<std::string>();
  cmd->add_option("vocabulary", *file, "Vocabulary file")->required();
  cmd->callback([&action, file] { action = [file] { return run_info(*file); }; });
}

void add_vocab_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("vocab", "Vocabularies of visual words for place recognition (train, info)");
  cmd->require_subcommand(1);
  add_train(*cmd, action);
  add_info(*cmd, action);
}

const CommandRegistrar kRegisterVocab("vocab", add_vocab_command);

}  // namespace
}  // namespace firebot::cli
