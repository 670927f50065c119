#pragma once
// The pipeline (and frame preparation) of `firebot vocab train` and
// `firebot loops`, chosen as `firebot slam` chooses it, so that a
// vocabulary fits the SLAM that will use it:
//   --config SLAM.json                      its pipeline, thermal settings and rectification
//   --pipeline-config F --pipeline NAME     a row of a benchmark config (with --config's
//                                           or the default config's other settings)
//   neither                                 configs/slam/default.json (SURF-BRIEF)

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <string>

#include "features/pipeline.h"
#include "places/place_features.h"

namespace firebot::cli {

struct PipelineArgs {
  std::string config;           // a SLAM config
  std::string pipeline_config;  // a benchmark config ...
  std::string pipeline;         // ... and the name of one of its rows
};

void add_pipeline_options(CLI::App& cmd, PipelineArgs& args);

struct PlacePipeline {
  Json json;           // the pipeline object
  std::string source;  // "<slam config>" or "<benchmark config>#<name>"
  std::unique_ptr<Pipeline> pipeline;
  ThermalParams thermal;
  double rectification_alpha = 0;
  int max_keypoints = 0;  // the SLAM frontend's left-image budget and grid
  cv::Size grid;
};

// ConfigError for a pipeline that has no descriptor (naming the file and
// the row), an unknown row, or --pipeline without --pipeline-config.
PlacePipeline resolve_place_pipeline(const PipelineArgs& args);

// Creates `folder` (and its parents) before any work, so that a run is not
// lost to an output path that cannot be written; DataError naming it.
void prepare_output_folder(const std::filesystem::path& folder);

// Frame preparation and detection as the config's SLAM does them: its
// thermal settings, rectification, keypoint budget and grid.
places::PlaceFeatureOptions place_feature_options(const PlacePipeline& p, bool quiet);

}  // namespace firebot::cli
