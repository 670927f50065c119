#pragma once
// The realism report (reports/realism.h) as Markdown and JSON, with the
// image statistics of the compared sequences (`firebot image-stats` JSON,
// schema "firebot.image-stats/1") as one more table.

#include <filesystem>
#include <string>
#include <vector>

#include "reports/realism.h"

namespace firebot::report {

inline constexpr const char* kImageStatsSchema = "firebot.image-stats/1";

struct ImageStatsFile {
  std::filesystem::path path;
  Json json;
};

// DataError(path, ...) when missing, not JSON, not of the schema, or without
// a "sequences" array.
ImageStatsFile load_image_stats(const std::filesystem::path& path);

struct RealismInputs {
  std::vector<std::filesystem::path> runs;
  std::filesystem::path thesis;
  std::vector<ImageStatsFile> image_stats;
};

std::string realism_markdown(const RealismComparison& comparison, const RealismInputs& inputs);
// Schema "firebot.realism/1": tolerances, per dataset its rows (ours, thesis,
// deltas, within flags) and counts, the trend checks, and the image
// statistics' sequences as read.
Json realism_json(const RealismComparison& comparison, const RealismInputs& inputs);

}  // namespace firebot::report
