#pragma once
// The features place recognition works on: those of the left image of
// selected stereo pairs, prepared as the benchmark and the SLAM prepare them
// (FramePreparation: AGC, hot mask, frozen flag, and the dataset's
// rectification when it has a calibration), detected with the SLAM
// frontend's budget and grid, float rows as CV_32F of unit length as the
// frontend makes them. A vocabulary trained on these rows serves the SLAM's
// keyframes, and loop candidates are judged on what the SLAM would see.

#include <cstddef>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/thermal.h"
#include "datasets/asl_dataset.h"
#include "features/pipeline.h"
#include "places/vocabulary.h"

namespace firebot::places {

struct PlaceFeatureOptions {
  ThermalParams thermal;             // the AGC and hot mask (sec. 5.1 defaults)
  double rectification_alpha = 0.0;  // free scaling of the rectification; the SLAM's default
  int max_keypoints = 1500;          // the SLAM frontend's left-image budget
  cv::Size grid{8, 6};               // ... spread over these cells
  bool skip_frozen = true;           // a frozen (FFC) image repeats an older view
  int progress = -1;                 // core/progress.h: -1 auto, 0 off
  std::string progress_label = "features";
};

// Keypoints and descriptors of one left image.
struct PlaceImage {
  std::size_t pair_index = 0;  // index into dataset.pairs()
  TimestampNs t_ns = 0;        // the left image's stamp
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  // CV_8U (binary) or CV_32F unit rows (float)
};

// ConfigError naming `where` unless the pipeline describes its keypoints:
// a tracker (the gradient method's NCC) has no descriptors to turn into words.
void require_descriptor(const Pipeline& pipeline, const std::string& where);

// What a vocabulary for this pipeline records: descriptor plugin, width,
// element type (CV_32F for every float descriptor), norm, name and the hash
// of the pipeline's JSON. ConfigError for a pipeline without descriptor.
VocabularyInfo vocabulary_info(const Pipeline& pipeline, const Json& pipeline_json);

// The rows as place recognition uses them: binary rows unchanged, float rows
// converted to CV_32F and scaled to unit length (rows of norm 0 or NaN kept).
cv::Mat place_descriptors(const cv::Mat& descriptors, DescriptorNorm norm);

// Calls `consume` for every selected pair (indices into dataset.pairs(), in
// time order) whose left image is not frozen (unless skip_frozen is off),
// with that image's features. Returns the number of frozen images skipped.
// Errors of the dataset (a missing or corrupt image) are DataErrors naming
// the file.
std::size_t for_each_place_image(const AslDataset& dataset, const std::vector<std::size_t>& indices,
                                 const Pipeline& pipeline, const PlaceFeatureOptions& options,
                                 const std::function<void(PlaceImage&&)>& consume);

}  // namespace firebot::places
