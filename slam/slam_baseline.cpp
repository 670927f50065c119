#include "slam/slam_baseline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "core/error.h"
#include "slam/point_cloud.h"

namespace firebot::slam {
namespace {

constexpr const char* kSchema = "firebot.slam-baseline/1";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class Rule {
  kEqual,   // must not change
  kNoDrop,  // lower is a regression, higher an improvement
  kNoRise,  // higher is a regression, lower an improvement
  kBand,    // +-count_rel either way
  kError,   // may grow by max(error_rel * baseline, error_abs_m)
  kShown,   // not compared
};

struct Metric {
  const char* name;
  Rule rule;
  bool integer;  // a count (non-negative integer); else a number >= 0 or null
};

const Metric kMetrics[] = {
    {"frames", Rule::kEqual, true},
    {"tracked_frames", Rule::kNoDrop, true},
    {"maps", Rule::kNoRise, true},
    {"keyframes", Rule::kBand, true},
    {"map_points", Rule::kBand, true},
    {"ate_rmse_m", Rule::kError, false},
    {"rpe_1s_translation_rmse_m", Rule::kError, false},
    {"rpe_1m_translation_rmse_m", Rule::kError, false},
    {"median_ms_per_frame", Rule::kShown, false},
};

const char* const kIdentity[] = {"sequence", "pipeline"};

// What is wrong with `metrics` (keys named as prefix + key); none when fine.
std::optional<std::string> metrics_problem(const Json& metrics, const std::string& prefix) {
  if (!metrics.is_object()) return prefix.empty() ? "the metrics are not a JSON object" : "'metrics' is not an object";
  for (const char* key : kIdentity) {
    if (!metrics.contains(key)) return "'" + prefix + key + "' is missing";
    if (!metrics[key].is_string()) return "'" + prefix + key + "' must be a string";
  }
  for (const Metric& m : kMetrics) {
    if (!metrics.contains(m.name)) return "'" + prefix + m.name + "' is missing";
    const Json& v = metrics[m.name];
    if (m.integer) {
      if (!v.is_number_integer() || v.get<long long>() < 0) return "'" + prefix + m.name + "' must be a non-negative integer";
    } else if (!v.is_null() && (!v.is_number() || !(v.get<double>() >= 0.0))) {
      return "'" + prefix + m.name + "' must be a non-negative number or null";
    }
  }
  if (metrics["tracked_frames"].get<long long>() > metrics["frames"].get<long long>())
    return "'" + prefix + "tracked_frames' exceeds '" + prefix + "frames'";
  return std::nullopt;
}

double value(const Json& metrics, const char* name) {
  const Json& v = metrics[name];
  return v.is_null() ? kNaN : v.get<double>();
}

using Row = SlamComparison::Row;

Row one_sided(Row row, double limit, bool higher_is_worse, double improved_beyond) {
  row.limit = limit;
  row.relation = higher_is_worse ? "<=" : ">=";
  const bool worse = higher_is_worse ? row.current > limit : row.current < limit;
  const bool better = higher_is_worse ? row.current < improved_beyond : row.current > improved_beyond;
  row.verdict = worse ? "regression" : better ? "improved" : "ok";
  return row;
}

// Whole-count bounds, rounded inwards; the 1e-9 absorbs the decimal
// tolerance's representation error (5000 * 0.85 is 4249.9999...).
Row band(Row row, double rel) {
  const double low = std::ceil(row.baseline * (1.0 - rel) - 1e-9);
  const double high = std::floor(row.baseline * (1.0 + rel) + 1e-9);
  const bool fell = row.current < row.baseline;
  row.limit = fell ? low : high;
  row.relation = fell ? ">=" : "<=";
  row.verdict = (row.current < low || row.current > high) ? "regression" : "ok";
  return row;
}

Row error_row(Row row, const SlamTolerances& t) {
  if (std::isnan(row.baseline)) {
    row.limit = kNaN;
    row.verdict = "not compared";
    return row;
  }
  const double margin = std::max(t.error_rel * row.baseline, t.error_abs_m);
  if (std::isnan(row.current)) {  // the run lost a metric the baseline had
    row.limit = row.baseline + margin;
    row.relation = "<=";
    row.verdict = "regression";
    return row;
  }
  return one_sided(row, row.baseline + margin, true, row.baseline - margin);
}

Row compare_metric(const Metric& m, const Json& baseline, const Json& current, const SlamTolerances& t) {
  Row row{m.name, value(baseline, m.name), value(current, m.name), kNaN, "", "not compared"};
  switch (m.rule) {
    case Rule::kEqual:
      row.limit = row.baseline;
      row.relation = "==";
      row.verdict = row.current == row.baseline ? "ok" : "regression";
      return row;
    case Rule::kNoDrop: return one_sided(row, row.baseline, false, row.baseline);
    case Rule::kNoRise: return one_sided(row, row.baseline, true, row.baseline);
    case Rule::kBand: return band(row, t.count_rel);
    case Rule::kError: return error_row(row, t);
    case Rule::kShown: return row;
  }
  return row;
}

void check_tolerances(const SlamTolerances& t) {
  if (!(t.error_rel >= 0.0) || !(t.error_abs_m >= 0.0) || !(t.count_rel >= 0.0) || !std::isfinite(t.error_rel) ||
      !std::isfinite(t.error_abs_m) || !std::isfinite(t.count_rel))
    throw ConfigError("SLAM baseline: tolerances must be finite and >= 0");
}

bool is_count(const std::string& metric) {
  for (const Metric& m : kMetrics)
    if (metric == m.name) return m.integer;
  return false;
}

// Counts as integers; metres and milliseconds to 5 significant digits, enough
// to see a limit's margin (0.0625) without a row of zeros.
std::string format_value(double v, bool count) {
  if (std::isnan(v)) return "null";
  char text[64];
  std::snprintf(text, sizeof text, count ? "%.0f" : "%.5g", v);
  return text;
}

std::string format_limit(const Row& row) {
  if (row.relation.empty()) return "-";
  return row.relation + " " + format_value(row.limit, is_count(row.metric));
}

Json tolerances_json(const SlamTolerances& t) {
  return {{"error_rel", t.error_rel},
          {"error_abs_m", t.error_abs_m},
          {"count_rel", t.count_rel},
          {"rules",
           {{"frames", "equal"},
            {"tracked_frames", "may not drop"},
            {"maps", "may not increase"},
            {"keyframes, map_points", "within +-count_rel"},
            {"ate_rmse_m, rpe_1s_translation_rmse_m, rpe_1m_translation_rmse_m",
             "may grow by max(error_rel * baseline, error_abs_m); lower is fine"},
            {"median_ms_per_frame", "not compared"}}}};
}

}  // namespace

void validate_slam_metrics(const Json& metrics, const std::string& context) {
  if (const auto problem = metrics_problem(metrics, "")) throw ConfigError(context + ": " + *problem);
}

SlamComparison compare_slam(const Json& baseline, const Json& current, const SlamTolerances& tolerances) {
  check_tolerances(tolerances);
  validate_slam_metrics(baseline, "SLAM baseline");
  validate_slam_metrics(current, "SLAM run");
  for (const char* key : kIdentity)
    if (baseline[key] != current[key])
      throw ConfigError(std::string("SLAM baseline: it is for ") + key + " '" + baseline[key].get<std::string>() +
                        "', the run is for '" + current[key].get<std::string>() + "'");
  SlamComparison comparison;
  for (const Metric& m : kMetrics) {
    comparison.rows.push_back(compare_metric(m, baseline, current, tolerances));
    if (comparison.rows.back().verdict == "regression") comparison.regression = true;
  }
  return comparison;
}

std::string format_table(const SlamComparison& comparison) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-27s %12s %12s %14s  %s\n", "metric", "baseline", "current", "limit", "verdict");
  out += line;
  for (const Row& row : comparison.rows) {
    std::snprintf(line, sizeof line, "%-27s %12s %12s %14s  %s\n", row.metric.c_str(),
                  format_value(row.baseline, is_count(row.metric)).c_str(),
                  format_value(row.current, is_count(row.metric)).c_str(), format_limit(row).c_str(), row.verdict.c_str());
    out += line;
  }
  out += comparison.regression ? "result: REGRESSION against the baseline\n" : "result: within the baseline's tolerances\n";
  return out;
}

Json read_slam_baseline(const std::filesystem::path& path) {
  const Json doc = read_json_file(path.string());
  if (!doc.is_object()) throw DataError(path, "not a SLAM baseline (not a JSON object)");
  if (!doc.contains("schema")) throw DataError(path, "'schema' is missing (expected \"" + std::string(kSchema) + "\")");
  if (doc["schema"] != kSchema)
    throw DataError(path, "'schema' is " + doc["schema"].dump() + ", expected \"" + std::string(kSchema) + "\"");
  if (!doc.contains("metrics")) throw DataError(path, "'metrics' is missing");
  if (const auto problem = metrics_problem(doc["metrics"], "metrics.")) throw DataError(path, *problem);
  return doc["metrics"];
}

void write_slam_baseline(const std::filesystem::path& path, const Json& metrics, const Json& provenance,
                         const SlamTolerances& tolerances) {
  check_tolerances(tolerances);
  validate_slam_metrics(metrics, "SLAM baseline " + path.string());
  // Ordered, so a reader sees the schema and the numbers first.
  nlohmann::ordered_json doc;
  doc["schema"] = kSchema;
  doc["metrics"] = nlohmann::ordered_json(metrics);
  doc["provenance"] = nlohmann::ordered_json(provenance);
  doc["tolerances"] = nlohmann::ordered_json(tolerances_json(tolerances));
  doc["how_to_update"] = "rerun the same `firebot slam ... --update-baseline` on sequence '" +
                         metrics["sequence"].get<std::string>() + "' with pipeline '" +
                         metrics["pipeline"].get<std::string>() +
                         "', check that the new numbers are a deliberate change, not a regression, and commit this file";
  write_file_atomically(path, doc.dump(2) + "\n");
}

}  // namespace firebot::slam
