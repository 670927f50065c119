#include "reports/run_file.h"

#include <algorithm>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace firebot::report {
namespace {

// The JSON types a field may have; the *OrNull kinds accept null too.
enum class Kind { String, StringOrNull, Bool, Number, NumberOrNull, Object, ObjectOrNull, Array };

const char* kind_name(Kind kind) {
  switch (kind) {
    case Kind::String:
      return "a string";
    case Kind::StringOrNull:
      return "a string or null";
    case Kind::Bool:
      return "true or false";
    case Kind::Number:
      return "a number";
    case Kind::NumberOrNull:
      return "a number or null";
    case Kind::Object:
      return "an object";
    case Kind::ObjectOrNull:
      return "an object or null";
    case Kind::Array:
      return "an array";
  }
  return "?";
}

bool has_kind(const Json& value, Kind kind) {
  switch (kind) {
    case Kind::String:
      return value.is_string();
    case Kind::StringOrNull:
      return value.is_string() || value.is_null();
    case Kind::Bool:
      return value.is_boolean();
    case Kind::Number:
      return value.is_number();
    case Kind::NumberOrNull:
      return value.is_number() || value.is_null();
    case Kind::Object:
      return value.is_object();
    case Kind::ObjectOrNull:
      return value.is_object() || value.is_null();
    case Kind::Array:
      return value.is_array();
  }
  return false;
}

// "text" with quotes; appending avoids GCC 12's false -Wrestrict on "literal" + std::string&&.
std::string quoted(const std::string& text) {
  std::string out = "\"";
  out += text;
  out += '"';
  return out;
}

std::string join_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

// Validation context: every message names the file and the dotted field.
struct Checker {
  const RunFile& run;

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw DataError(run.path, field + ": " + problem);
  }

  // A required field of `parent` (an object at `parent_path`).
  const Json& need(const Json& parent, const std::string& parent_path, const std::string& key, Kind kind) const {
    const std::string path = join_path(parent_path, key);
    if (!parent.contains(key)) fail(path, "missing");
    const Json& value = parent.at(key);
    if (!has_kind(value, kind)) fail(path, std::string("expected ") + kind_name(kind) + ", found " + value.type_name());
    return value;
  }

  // An optional field: absent is fine, present must have the kind.
  void allow(const Json& parent, const std::string& parent_path, const std::string& key, Kind kind) const {
    if (parent.contains(key)) need(parent, parent_path, key, kind);
  }

  // A {"mean": x, "std": y} statistic; `nullable_mean` for metrics that are
  // undefined when no frame contributes (entropy without inliers).
  void stat(const Json& metrics, const std::string& path, const std::string& key, bool nullable_mean) const {
    const Json& value = need(metrics, path, key, Kind::Object);
    need(value, join_path(path, key), "mean", nullable_mean ? Kind::NumberOrNull : Kind::Number);
  }
  void optional_stat(const Json& metrics, const std::string& path, const std::string& key) const {
    if (!metrics.contains(key) || metrics.at(key).is_null()) return;
    const Json& value = need(metrics, path, key, Kind::ObjectOrNull);
    need(value, join_path(path, key), "mean", Kind::NumberOrNull);
  }
};

void check_result(const Checker& check, const Json& result, const std::string& path, const Json& dataset_names) {
  const Json& dataset = check.need(result, path, "dataset", Kind::String);
  if (std::find(dataset_names.begin(), dataset_names.end(), dataset) == dataset_names.end())
    check.fail(join_path(path, "dataset"), quoted(dataset.get<std::string>()) + " is not listed in \"datasets\"");
  check.need(result, path, "pipeline", Kind::String);
  check.need(result, path, "extractor", Kind::String);
  check.need(result, path, "descriptor", Kind::StringOrNull);  // null = tracker: decides BoVW compatibility
  check.allow(result, path, "matcher", Kind::String);
  for (const char* key : {"frames", "frames_without_matches", "frames_below_ransac_minimum", "frames_without_inliers"})
    check.allow(result, path, key, Kind::Number);

  const std::string mpath = join_path(path, "metrics");
  const Json& metrics = check.need(result, path, "metrics", Kind::Object);
  for (const char* key : {"keypoints", "match_rate", "matches", "recall", "correct_matches"})
    check.stat(metrics, mpath, key, false);
  // null when no frame had inliers (entropy is undefined for an empty set).
  check.optional_stat(metrics, mpath, "entropy");
  check.optional_stat(metrics, mpath, "entropy_counts");
  check.need(metrics, mpath, "efficiency", Kind::Number);
  check.need(metrics, mpath, "fps", Kind::Number);
  check.allow(metrics, mpath, "speed_ratio", Kind::NumberOrNull);
  for (const char* key : {"true_precision", "inlier_precision", "wrong_inliers"})
    check.optional_stat(metrics, mpath, key);
}

std::optional<double> optional_number(const Json& parent, const char* key) {
  if (!parent.contains(key) || !parent.at(key).is_number()) return std::nullopt;
  return parent.at(key).get<double>();
}

// Mean of a {"mean", "std"} statistic that may be absent or null.
std::optional<double> optional_mean(const Json& metrics, const char* key) {
  if (!metrics.contains(key) || !metrics.at(key).is_object()) return std::nullopt;
  return optional_number(metrics.at(key), "mean");
}

ResultRow to_row(const Json& result, std::size_t run_index) {
  const Json& m = result.at("metrics");
  ResultRow row;
  row.dataset = result.at("dataset").get<std::string>();
  row.pipeline = result.at("pipeline").get<std::string>();
  row.extractor = result.at("extractor").get<std::string>();
  if (result.at("descriptor").is_string()) row.descriptor = result.at("descriptor").get<std::string>();
  row.matcher = result.value("matcher", std::string());
  row.fps = m.at("fps").get<double>();
  row.keypoints = m.at("keypoints").at("mean").get<double>();
  row.match_rate = m.at("match_rate").at("mean").get<double>();
  row.matches = m.at("matches").at("mean").get<double>();
  row.recall = m.at("recall").at("mean").get<double>();
  row.correct_matches = m.at("correct_matches").at("mean").get<double>();
  row.efficiency = m.at("efficiency").get<double>();
  row.entropy = optional_mean(m, "entropy");
  row.entropy_counts = optional_mean(m, "entropy_counts");
  row.true_precision = optional_mean(m, "true_precision");
  row.inlier_precision = optional_mean(m, "inlier_precision");
  row.wrong_inliers = optional_mean(m, "wrong_inliers");
  row.speed_ratio = optional_number(m, "speed_ratio");
  row.frames = optional_number(result, "frames");
  row.frames_without_matches = optional_number(result, "frames_without_matches");
  row.frames_below_ransac_minimum = optional_number(result, "frames_below_ransac_minimum");
  row.frames_without_inliers = optional_number(result, "frames_without_inliers");
  row.run = run_index;
  return row;
}

template <typename T>
std::size_t index_of_or_add(std::vector<T>& list, const T& value) {
  const auto it = std::find(list.begin(), list.end(), value);
  if (it != list.end()) return static_cast<std::size_t>(it - list.begin());
  list.push_back(value);
  return list.size() - 1;
}

}  // namespace

void validate_run(const RunFile& run) {
  const Checker check{run};
  const Json& j = run.json;
  if (!j.is_object()) check.fail("(top level)", std::string("expected an object, found ") + j.type_name());
  if (!j.contains("schema")) check.fail("schema", std::string("missing (expected \"") + kRunSchema + "\")");
  const Json& schema = check.need(j, "", "schema", Kind::String);
  if (schema != kRunSchema) check.fail("schema", quoted(schema.get<std::string>()) + " is not " + quoted(kRunSchema));
  check.need(j, "", "completed", Kind::Bool);
  check.allow(j, "", "error", Kind::StringOrNull);
  check.allow(j, "", "created_utc", Kind::String);
  check.allow(j, "", "reference_pipeline", Kind::StringOrNull);
  const Json& environment = check.need(j, "", "environment", Kind::Object);
  check.need(environment, "environment", "timing_under_load", Kind::Bool);
  check.need(j, "", "protocol", Kind::Object);

  const Json& datasets = check.need(j, "", "datasets", Kind::Array);
  Json names = Json::array();
  for (std::size_t i = 0; i < datasets.size(); ++i) {
    const std::string path = "datasets[" + std::to_string(i) + "]";
    if (!datasets[i].is_object()) check.fail(path, std::string("expected an object, found ") + datasets[i].type_name());
    names.push_back(check.need(datasets[i], path, "name", Kind::String));
  }
  const Json& results = check.need(j, "", "results", Kind::Array);
  for (std::size_t i = 0; i < results.size(); ++i) {
    const std::string path = "results[" + std::to_string(i) + "]";
    if (!results[i].is_object()) check.fail(path, std::string("expected an object, found ") + results[i].type_name());
    check_result(check, results[i], path, names);
  }
}

RunFile load_run_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw DataError(path, "run file not found");
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw DataError(path, "cannot read run file");
  RunFile run{path, Json()};
  try {
    run.json = Json::parse(text.str());
  } catch (const Json::exception& e) {  // also out_of_range: a number like 1e400 (tests/fuzz)
    throw DataError(path, std::string("not valid JSON (") + e.what() + ")");
  }
  validate_run(run);
  return run;
}

MergedRuns merge_runs(const std::vector<RunFile>& runs) {
  MergedRuns merged;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const Json& j = runs[r].json;
    for (const Json& info : j.at("datasets")) {
      const std::size_t d = index_of_or_add(merged.datasets, info.at("name").get<std::string>());
      if (d == merged.dataset_info.size())
        merged.dataset_info.push_back(info);
      else
        merged.dataset_info[d] = info;  // the later file describes the data it used
    }
    for (const Json& result : j.at("results")) {
      ResultRow row = to_row(result, r);
      index_of_or_add(merged.pipelines, row.pipeline);
      auto it = std::find_if(merged.rows.begin(), merged.rows.end(), [&](const ResultRow& old) {
        return old.dataset == row.dataset && old.pipeline == row.pipeline;
      });
      if (it == merged.rows.end()) {
        merged.rows.push_back(std::move(row));
        continue;
      }
      merged.overrides.push_back(row.dataset + " x " + row.pipeline + ": " + runs[r].path.string() + " replaces " +
                                 runs[it->run].path.string() + " (the later file wins)");
      *it = std::move(row);
    }
  }
  return merged;
}

const ResultRow* find_row(const MergedRuns& merged, const std::string& dataset, const std::string& pipeline) {
  for (const auto& row : merged.rows)
    if (row.dataset == dataset && row.pipeline == pipeline) return &row;
  return nullptr;
}

}  // namespace firebot::report
