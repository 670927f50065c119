#include "places/vocabulary_training.h"

#include <chrono>
#include <system_error>

#include "core/error.h"
#include "core/progress.h"  // seconds_since
#include "core/run_environment.h"
#include "places/vocabulary_header.h"

namespace firebot::places {
namespace fs = std::filesystem;
namespace {

// The descriptors of every stride-th usable left image of one dataset,
// appended to `images`; returns the frozen images skipped.
std::size_t collect_descriptors(const fs::path& root, const Pipeline& pipeline,
                                const VocabularyTrainingOptions& options, std::vector<cv::Mat>& images) {
  const AslDataset dataset(root);
  if (dataset.pairs().empty()) throw DataError(root, "no stereo pairs (cam0 and cam1 share no timestamps)");
  FrameSelection selection;
  selection.stride = options.stride;
  PlaceFeatureOptions features = options.features;
  features.progress_label = "vocab " + root.filename().string();
  return for_each_place_image(dataset, dataset.select(selection), pipeline, features,
                              [&](PlaceImage&& image) { images.push_back(std::move(image.descriptors)); });
}

}  // namespace

VocabularyTrainingResult train_vocabulary(const Pipeline& pipeline, const Json& pipeline_json,
                                          const VocabularyTrainingOptions& options) {
  if (options.datasets.empty()) throw ConfigError("vocabulary training: no dataset given");
  if (options.stride == 0) throw ConfigError("vocabulary training: stride must be >= 1");
  const VocabularyInfo info = vocabulary_info(pipeline, pipeline_json);

  VocabularyTrainingResult result;
  const auto feature_start = std::chrono::steady_clock::now();
  std::vector<cv::Mat> images;
  for (const fs::path& root : options.datasets)
    result.frozen_skipped += collect_descriptors(root, pipeline, options, images);
  result.feature_seconds = seconds_since(feature_start);

  const auto clustering_start = std::chrono::steady_clock::now();
  result.vocabulary = Vocabulary::train(images, info, options.params);
  result.clustering_seconds = seconds_since(clustering_start);
  result.images = result.vocabulary.info().training_images;
  result.descriptors = result.vocabulary.info().training_descriptors;
  result.peak_rss_bytes = peak_rss_bytes();
  return result;
}

Json training_record(const VocabularyTrainingResult& result, const VocabularyTrainingOptions& options,
                     const Json& pipeline_json, const std::string& pipeline_source, const fs::path& vocabulary_file) {
  Json datasets = Json::array();
  for (const fs::path& d : options.datasets) datasets.push_back(d.string());
  std::error_code ec;
  const auto bytes = fs::file_size(vocabulary_file, ec);
  return {{"schema", "firebot.vocab-train/1"},
          {"vocabulary_file", vocabulary_file.string()},
          {"file_bytes", ec ? Json() : Json(bytes)},
          {"vocabulary", vocabulary_header(result.vocabulary)},
          {"words", result.vocabulary.words()},
          {"images", result.images},
          {"descriptors", result.descriptors},
          {"frozen_skipped", result.frozen_skipped},
          {"training_seconds", result.feature_seconds + result.clustering_seconds},
          {"feature_seconds", result.feature_seconds},
          {"clustering_seconds", result.clustering_seconds},
          {"peak_rss_bytes", result.peak_rss_bytes},
          {"settings",
           {{"datasets", datasets},
            {"stride", options.stride},
            {"branching", options.params.branching},
            {"levels", options.params.levels},
            {"kmeans_iterations", options.params.kmeans_iterations},
            {"seed", options.params.seed},
            {"scoring", to_string(options.params.scoring)},
            {"max_keypoints", options.features.max_keypoints},
            {"grid", {options.features.grid.width, options.features.grid.height}},
            {"skip_frozen", options.features.skip_frozen},
            {"rectification_alpha", options.features.rectification_alpha},
            {"thermal", to_json(options.features.thermal)}}},
          {"pipeline", pipeline_json},
          {"pipeline_source", pipeline_source},
          {"environment", {{"cpu", cpu_model()}, {"commit", git_commit()}, {"utc", utc_now()}}}};
}

}  // namespace firebot::places
