#include "places/place_features.h"

#include <cmath>
#include <optional>

#include "core/error.h"
#include "core/progress.h"
#include "features/frame_preparation.h"

namespace firebot::places {

void require_descriptor(const Pipeline& pipeline, const std::string& where) {
  if (pipeline.descriptor() && !pipeline.tracks()) return;
  throw ConfigError(where + ": pipeline \"" + pipeline.name() + "\" has no descriptor (matcher '" +
                    pipeline.matcher_type() +
                    "' tracks patches by NCC); place recognition turns descriptors into visual words, "
                    "so it needs a pipeline with a \"descriptor\"");
}

VocabularyInfo vocabulary_info(const Pipeline& pipeline, const Json& pipeline_json) {
  require_descriptor(pipeline, "vocabulary");
  const DescriptorInfo d = pipeline.descriptor()->info();
  VocabularyInfo info;
  info.descriptor_type = pipeline.descriptor_type();
  info.descriptor_cols = d.length;
  info.norm = d.norm;
  // Float rows of any depth become CV_32F (place_descriptors()), so a
  // vocabulary always records the type the words are computed from.
  info.descriptor_cv_type = d.norm == DescriptorNorm::Hamming ? CV_8U : CV_32F;
  info.pipeline_name = pipeline.name();
  info.pipeline_hash = pipeline_hash(pipeline_json);
  return info;
}

cv::Mat place_descriptors(const cv::Mat& descriptors, DescriptorNorm norm) {
  if (norm == DescriptorNorm::Hamming) return descriptors;
  cv::Mat rows;
  if (descriptors.depth() == CV_32F)
    rows = descriptors.clone();
  else
    descriptors.convertTo(rows, CV_32F);
  // Unit length, as the SLAM frontend makes them: one L2 limit then serves
  // SIFT, SURF and the CNN alike.
  for (int r = 0; r < rows.rows; ++r) {
    cv::Mat row = rows.row(r);
    const double n = cv::norm(row);
    if (n > 0 && std::isfinite(n)) row /= n;
  }
  return rows;
}

namespace {

std::optional<Rectification> dataset_rectification(const AslDataset& dataset, double alpha) {
  if (!dataset.calibration()) return std::nullopt;
  return build_rectification(*dataset.calibration(), alpha);
}

PlaceImage describe_left(const Pipeline& pipeline, const StereoFrame& pair, const PlaceFeatureOptions& options) {
  DetectOptions detect;
  detect.max_keypoints = options.max_keypoints;
  detect.grid = options.grid;
  FeatureSet set = pipeline.features(pair.left, detect);
  PlaceImage image;
  image.pair_index = pair.index;
  image.t_ns = pair.left.t_ns;
  image.keypoints = std::move(set.keypoints);
  image.descriptors = place_descriptors(set.descriptors, set.norm);
  return image;
}

}  // namespace

std::size_t for_each_place_image(const AslDataset& dataset, const std::vector<std::size_t>& indices,
                                 const Pipeline& pipeline, const PlaceFeatureOptions& options,
                                 const std::function<void(PlaceImage&&)>& consume) {
  require_descriptor(pipeline, dataset.root().string());
  FramePreparation preparation(options.thermal, dataset_rectification(dataset, options.rectification_alpha));
  PrefetchingReader reader(dataset, indices, 2);
  Progress progress(options.progress_label, indices.size(), options.progress);
  std::size_t frozen = 0;
  while (auto pair = reader.next()) {
    progress.advance();
    // Only the left image is described; the frozen detector follows the
    // left stream in the order of the selection.
    preparation.prepare(pair->left, Side::Left);
    if (pair->left.frozen && options.skip_frozen) {
      ++frozen;
      continue;
    }
    consume(describe_left(pipeline, *pair, options));
  }
  return frozen;
}

}  // namespace firebot::places
