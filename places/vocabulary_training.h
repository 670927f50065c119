#pragma once
// Training a vocabulary on sequences: the place features of every
// `stride`-th pair of each dataset (places/place_features.h), then the
// vocabulary tree (places/vocabulary.h), with what it cost. `firebot vocab
// train` is this call plus the files.

#include <cstdint>
#include <filesystem>
#include <vector>

#include "features/pipeline.h"
#include "places/place_features.h"
#include "places/vocabulary.h"

namespace firebot::places {

struct VocabularyTrainingOptions {
  std::vector<std::filesystem::path> datasets;
  std::size_t stride = 5;  // every stride-th pair: neighbours repeat nearly the same view
  PlaceFeatureOptions features;
  VocabularyParams params;
};

struct VocabularyTrainingResult {
  Vocabulary vocabulary;
  std::uint64_t images = 0, descriptors = 0;
  std::uint64_t frozen_skipped = 0;
  double feature_seconds = 0;     // loading, preparation, detection, description
  double clustering_seconds = 0;  // k-means tree and weights
  long long peak_rss_bytes = 0;   // of the process, after training (getrusage)
};

// DataError for a dataset that does not exist or holds no pairs, and when
// the images give fewer descriptors than the tree has branches; ConfigError
// for a pipeline without descriptor or parameters out of range.
VocabularyTrainingResult train_vocabulary(const Pipeline& pipeline, const Json& pipeline_json,
                                          const VocabularyTrainingOptions& options);

// The training record written beside a vocabulary (VOC.json): vocabulary
// header, counts, times, memory, settings.
Json training_record(const VocabularyTrainingResult& result, const VocabularyTrainingOptions& options,
                     const Json& pipeline_json, const std::string& pipeline_source,
                     const std::filesystem::path& vocabulary_file);

}  // namespace firebot::places
