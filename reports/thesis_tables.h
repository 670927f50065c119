#pragma once
// The thesis's benchmark tables 10-12 (TSC 1-3 = the cold, warm and hot fire
// recordings) as data, read from reports/thesis_tables.json (schema
// "firebot.thesis-tables/1"): what the simulator's benchmark rates are held
// against (reports/realism.h).

#include <filesystem>
#include <string>
#include <vector>

#include "reports/run_file.h"

namespace firebot::report {

inline constexpr const char* kThesisTablesSchema = "firebot.thesis-tables/1";

// One row as the thesis prints it.
struct ThesisRow {
  std::string pipeline;     // the row's name in configs/thesis.json
  std::string thesis_name;  // as printed, e.g. "SURF-CNN (64, 256)"
  bool cnn = false;         // a CNN-descriptor row
  double fps = 0, keypoints = 0, match_rate = 0, matches = 0, recall = 0, correct_matches = 0, efficiency = 0,
         entropy = 0;
};

struct ThesisTable {
  int table = 0;           // 10, 11, 12
  std::string dataset;     // "TSC1" ...
  std::string heat_level;  // "cold", "warm", "hot"
  std::vector<ThesisRow> rows;
  const ThesisRow* find(const std::string& pipeline) const;
};

struct ThesisTables {
  std::filesystem::path path;
  std::vector<ThesisTable> tables;
  // The table of a heat level, or nullptr.
  const ThesisTable* for_heat(const std::string& heat_level) const;
};

// DataError(path, ...) when the file is missing, not JSON, or a field is
// missing or of the wrong type (the message names the field).
ThesisTables load_thesis_tables(const std::filesystem::path& path);
ThesisTables parse_thesis_tables(const Json& json, const std::filesystem::path& source);

}  // namespace firebot::report
