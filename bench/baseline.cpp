#include "bench/baseline.h"

#include <cstdio>
#include <optional>

#include "core/error.h"

namespace firebot {
namespace {

// Higher-is-better metrics compared with an absolute tolerance.
const char* const kRates[] = {"match_rate", "recall", "efficiency", "true_precision", "inlier_precision"};

// Per-pair counts compared with a relative tolerance, either way: on the same
// frames a change means the detector or matcher changed.
const char* const kSteadyCounts[] = {"keypoints", "keypoints_right", "matches"};

// A metric's value: a number, or the mean of a {"mean", "std"} object; none when null.
std::optional<double> value_of(const Json& metrics, const char* name) {
  if (!metrics.contains(name)) return std::nullopt;
  const Json& v = metrics[name];
  if (v.is_number()) return v.get<double>();
  if (v.is_object() && v.contains("mean") && v["mean"].is_number()) return v["mean"].get<double>();
  return std::nullopt;
}

// A string field of a result; none when the result is not an object or the
// field is missing or not a string. Never const operator[] on a missing key
// (undefined behaviour in nlohmann::json) and never get<std::string>() on a
// non-string (a type_error, i.e. an internal error at the CLI): a hand-edited
// baseline may hold anything (found by tests/fuzz/fuzz_baseline).
std::optional<std::string> name_of(const Json& result, const char* key) {
  if (!result.is_object()) return std::nullopt;
  const auto it = result.find(key);
  if (it == result.end() || !it->is_string()) return std::nullopt;
  return it->get<std::string>();
}

// The metrics object of a result, or null (value_of then finds nothing).
const Json& metrics_of(const Json& result) {
  static const Json none;
  if (!result.is_object()) return none;
  const auto it = result.find("metrics");
  return it == result.end() ? none : *it;
}

const Json* find_result(const Json& run, const std::string& dataset, const std::string& pipeline) {
  for (const Json& r : run["results"])
    if (name_of(r, "dataset") == dataset && name_of(r, "pipeline") == pipeline) return &r;
  return nullptr;
}

void check_schema(const Json& j, const char* which) {
  // Not j.value("schema", ""): a schema that is not a string made it throw a
  // json type_error (tests/fuzz/corpus/baseline/regress-schema-number.json).
  const auto is_bench_schema = [&] {
    const auto it = j.find("schema");
    return it != j.end() && it->is_string() && *it == "firebot.bench/1";
  };
  if (!j.is_object() || !is_bench_schema() || !j.contains("results") || !j["results"].is_array())
    throw ConfigError(std::string("baseline comparison: the ") + which + " is not a firebot.bench/1 run file");
}

}  // namespace

std::vector<BaselineChange> compare_to_baseline(const Json& run, const Json& baseline,
                                                const BaselineTolerances& tolerances) {
  check_schema(run, "run");
  check_schema(baseline, "baseline");
  std::vector<BaselineChange> changes;
  std::size_t index = 0;
  for (const Json& b : baseline["results"]) {
    const auto dataset_name = name_of(b, "dataset"), pipeline_name = name_of(b, "pipeline");
    if (!dataset_name || !pipeline_name)
      throw ConfigError("baseline comparison: the baseline's results[" + std::to_string(index) +
                        "] has no string \"dataset\" and \"pipeline\"");
    ++index;
    const std::string& dataset = *dataset_name;
    const std::string& pipeline = *pipeline_name;
    const Json* r = find_result(run, dataset, pipeline);
    if (r == nullptr) {
      changes.push_back({dataset, pipeline, "-", 0, 0, 0, "missing from the run"});
      continue;
    }
    const Json& bm = metrics_of(b);
    const Json& rm = metrics_of(*r);
    // The run's value of a metric the baseline has; none (and a change) when the run lacks it.
    auto current = [&](const char* metric, double was, double allowed) -> std::optional<double> {
      const auto now = value_of(rm, metric);
      if (!now) changes.push_back({dataset, pipeline, metric, was, 0, allowed, "missing from the run"});
      return now;
    };
    auto compare = [&](const char* metric, bool higher_is_better, double allowed) {
      const auto was = value_of(bm, metric);
      if (!was) return;
      const auto now = current(metric, *was, allowed);
      if (now && (higher_is_better ? *now < allowed : *now > allowed))
        changes.push_back({dataset, pipeline, metric, *was, *now, allowed, "worse"});
    };
    auto compare_steady = [&](const char* metric, double low, double high) {
      const auto was = value_of(bm, metric);
      if (!was) return;
      const auto now = current(metric, *was, low);
      if (!now) return;
      if (*now < low) changes.push_back({dataset, pipeline, metric, *was, *now, low, "fell"});
      if (*now > high) changes.push_back({dataset, pipeline, metric, *was, *now, high, "rose"});
    };
    for (const char* metric : kRates)
      if (const auto was = value_of(bm, metric)) compare(metric, true, *was - tolerances.rate_abs);
    for (const char* metric : kSteadyCounts)
      if (const auto was = value_of(bm, metric))
        compare_steady(metric, *was * (1.0 - tolerances.count_rel), *was * (1.0 + tolerances.count_rel));
    // More RANSAC inliers is an improvement; fewer is a regression.
    if (const auto was = value_of(bm, "correct_matches"))
      compare("correct_matches", true, *was * (1.0 - tolerances.count_rel));
    if (const auto was = value_of(bm, "entropy")) compare("entropy", false, *was * (1.0 + tolerances.entropy_rel));
    if (const auto was = value_of(bm, "speed_ratio"))
      compare("speed_ratio", false, *was * (1.0 + tolerances.speed_ratio_rel));
  }
  return changes;
}

std::string format_changes(const std::vector<BaselineChange>& changes) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-22s %-26s %-17s %10s %10s %10s  %s\n", "dataset", "pipeline", "metric",
                "baseline", "now", "allowed", "problem");
  out += line;
  for (const BaselineChange& c : changes) {
    std::snprintf(line, sizeof line, "%-22s %-26s %-17s %10.4f %10.4f %10.4f  %s\n", c.dataset.c_str(),
                  c.pipeline.c_str(), c.metric.c_str(), c.baseline, c.current, c.allowed, c.problem.c_str());
    out += line;
  }
  return out;
}

}  // namespace firebot
