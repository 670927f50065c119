#include "bench/keypoint_survey.h"

#include <cmath>
#include <memory>
#include <optional>

#include "features/features.h"
#include "core/progress.h"
#include "features/frame_preparation.h"
#include "core/registry.h"

namespace firebot {
namespace {

struct RunningStats {
  std::size_t n = 0;
  double sum = 0.0;
  double sum_sq = 0.0;
  void add(double x) {
    ++n;
    sum += x;
    sum_sq += x * x;
  }
  double mean() const { return n ? sum / static_cast<double>(n) : 0.0; }
  double stddev() const {
    if (n < 2) return 0.0;
    const double m = mean();
    return std::sqrt(std::max(0.0, sum_sq / static_cast<double>(n) - m * m));
  }
};

std::vector<KeypointSurveyRow> survey_one(const std::filesystem::path& path, const KeypointSurveyOptions& options,
                                          const std::vector<std::unique_ptr<Extractor>>& extractors) {
  const AslDataset dataset(path);
  const auto indices = dataset.select(options.selection);
  std::optional<Rectification> rect;
  if (dataset.calibration()) rect = build_rectification(*dataset.calibration(), options.rectification_alpha);

  std::vector<RunningStats> stats(extractors.size());
  FramePreparation preparation(options.thermal, rect);
  PrefetchingReader reader(dataset, indices);
  Progress progress("keypoints " + path.filename().string(), indices.size(), options.progress);
  while (auto pair = reader.next()) {
    progress.advance();
    preparation.prepare(pair->left, Side::Left);  // the left frame as the protocol sees it
    if (pair->left.frozen && options.skip_frozen) continue;
    for (std::size_t e = 0; e < extractors.size(); ++e)
      stats[e].add(static_cast<double>(extractors[e]->detect(pair->left).size()));
  }

  std::vector<KeypointSurveyRow> rows;
  for (std::size_t e = 0; e < extractors.size(); ++e)
    rows.push_back({path.filename().string(), options.extractors[e], stats[e].n, stats[e].mean(), stats[e].stddev()});
  return rows;
}

}  // namespace

std::vector<KeypointSurveyRow> survey_keypoints(const KeypointSurveyOptions& options) {
  if (!options.params.is_object()) throw ConfigError("keypoint survey: params must be an object keyed by extractor");
  std::vector<std::unique_ptr<Extractor>> extractors;
  for (const auto& type : options.extractors)
    extractors.push_back(Registry<Extractor>::instance().create(type, options.params.value(type, Json::object())));
  std::vector<KeypointSurveyRow> rows;
  for (const auto& dataset : options.datasets) {
    auto more = survey_one(dataset, options, extractors);
    rows.insert(rows.end(), more.begin(), more.end());
  }
  return rows;
}

Json to_json(const std::vector<KeypointSurveyRow>& rows) {
  Json out = Json::array();
  for (const auto& row : rows)
    out.push_back({{"dataset", row.dataset},
                   {"extractor", row.extractor},
                   {"frames", row.frames},
                   {"mean_keypoints", row.mean},
                   {"stddev_keypoints", row.stddev}});
  return {{"schema", "firebot.keypoints/1"}, {"rows", out}};
}

}  // namespace firebot
