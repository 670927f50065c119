#pragma once
// Mean keypoints per left frame for a set of extractors over sequences, on
// the images the thesis protocol feeds them (sec. 4.4.2): AGC'd 8-bit (or raw
// 16-bit for 16-bit plugins), hot-masked, rectified. Used to tune the
// simulator against tables 10-12 (scripts/sim_realism.sh) and as a quick look
// at a new dataset.

#include <filesystem>
#include <string>
#include <vector>

#include "core/params.h"
#include "core/thermal.h"
#include "datasets/asl_dataset.h"

namespace firebot {

struct KeypointSurveyOptions {
  std::vector<std::filesystem::path> datasets;
  // Extractor type names; each runs with its registered defaults (the thesis
  // settings of sec. 4.4.1) merged with `params[type]` when given.
  std::vector<std::string> extractors = {"sift", "orb", "fast", "gftt"};
  Json params = Json::object();
  FrameSelection selection;
  ThermalParams thermal;
  double rectification_alpha = 0.2;  // fig. 5.3-5.4
  bool skip_frozen = true;           // frozen frames repeat the previous one
  int progress = -1;
};

struct KeypointSurveyRow {
  std::string dataset;  // folder name
  std::string extractor;
  std::size_t frames = 0;
  double mean = 0.0;
  double stddev = 0.0;
};

std::vector<KeypointSurveyRow> survey_keypoints(const KeypointSurveyOptions& options);
Json to_json(const std::vector<KeypointSurveyRow>& rows);

}  // namespace firebot
