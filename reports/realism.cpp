#include "reports/realism.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>

namespace firebot::report {
namespace {

const std::vector<std::string> kHeats = {"cold", "warm", "hot"};
// Ties at the tolerance count as within (0.55 vs 0.50 is 0.05, not 0.0500001).
constexpr double kSlack = 1e-9;

std::string format(const char* pattern, double value) {
  char text[48];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

std::string ordinal(std::size_t n) {
  const char* suffix = (n % 100 >= 11 && n % 100 <= 13) ? "th"
                       : n % 10 == 1                    ? "st"
                       : n % 10 == 2                    ? "nd"
                       : n % 10 == 3                    ? "rd"
                                                        : "th";
  return std::to_string(n) + suffix;
}

Rates rates_of(const ResultRow& r) { return {r.keypoints, r.match_rate, r.recall, r.efficiency}; }
Rates rates_of(const ThesisRow& r) { return {r.keypoints, r.match_rate, r.recall, r.efficiency}; }

RowComparison compare_row(const ResultRow& ours, const ThesisRow& thesis, const RealismTolerances& tol) {
  RowComparison c;
  c.pipeline = thesis.pipeline;
  c.cnn = thesis.cnn;
  c.descriptor = ours.descriptor.has_value();
  c.ours = rates_of(ours);
  c.thesis = rates_of(thesis);
  c.rates_within = std::abs(c.ours.match_rate - c.thesis.match_rate) <= tol.rate_abs + kSlack &&
                   std::abs(c.ours.recall - c.thesis.recall) <= tol.rate_abs + kSlack;
  c.keypoints_within =
      c.thesis.keypoints > 0 && std::abs(c.ours.keypoints / c.thesis.keypoints - 1.0) <= tol.keypoints_rel + kSlack;
  return c;
}

DatasetComparison compare_dataset(const MergedRuns& merged, const std::string& name, const std::string& heat,
                                  const ThesisTable& table, const RealismTolerances& tol) {
  DatasetComparison d;
  d.dataset = name;
  d.heat_level = heat;
  d.table = table.table;
  d.thesis_dataset = table.dataset;
  for (const ThesisRow& t : table.rows) {
    const ResultRow* ours = find_row(merged, name, t.pipeline);
    if (!ours) {
      d.thesis_not_run.push_back(t.pipeline + (t.cnn ? " (CNN)" : ""));
      continue;
    }
    d.rows.push_back(compare_row(*ours, t, tol));
    d.rates_within += d.rows.back().rates_within;
    d.keypoints_within += d.rows.back().keypoints_within;
  }
  for (const ResultRow& r : merged.rows)
    if (r.dataset == name && !table.find(r.pipeline)) d.not_in_thesis.push_back(r.pipeline);
  return d;
}

// The first compared dataset of each heat level.
const DatasetComparison* at_heat(const std::vector<DatasetComparison>& datasets, const std::string& heat) {
  for (const auto& d : datasets)
    if (d.heat_level == heat) return &d;
  return nullptr;
}

const RowComparison* row_of(const DatasetComparison& d, const std::string& pipeline) {
  for (const auto& r : d.rows)
    if (r.pipeline == pipeline) return &r;
  return nullptr;
}

// Keypoints of `pipeline` fall from cold to warm to hot: on the thesis
// tables, and on the compared datasets (which need all three heat levels).
TrendCheck falling_keypoints(const std::string& label, const std::string& pipeline, const ThesisTables& thesis,
                             const std::vector<DatasetComparison>& datasets) {
  TrendCheck check;
  check.name = label + " keypoints fall cold > warm > hot";
  std::vector<double> theirs, ours;
  for (const auto& heat : kHeats) {
    const ThesisTable* table = thesis.for_heat(heat);
    const ThesisRow* t = table ? table->find(pipeline) : nullptr;
    if (t) theirs.push_back(t->keypoints);
    const DatasetComparison* d = at_heat(datasets, heat);
    const RowComparison* r = d ? row_of(*d, pipeline) : nullptr;
    if (r) ours.push_back(r->ours.keypoints);
  }
  auto judge = [](const std::vector<double>& v, std::optional<bool>& result, std::string& values) {
    if (v.size() != 3) {
      values = "needs " + std::string("cold, warm and hot");
      return;
    }
    result = v[0] > v[1] && v[1] > v[2];
    values = format("%.0f", v[0]) + ", " + format("%.0f", v[1]) + ", " + format("%.0f", v[2]);
  };
  judge(theirs, check.thesis, check.thesis_values);
  judge(ours, check.ours, check.our_values);
  return check;
}

// A per-heat-level condition on one compared dataset's rows, for the thesis
// side (rows' thesis numbers) and ours; true when it holds at every heat level
// that has a compared dataset.
using HeatCondition =
    std::function<std::optional<bool>(const DatasetComparison&, bool thesis_side, std::string& values)>;

TrendCheck at_every_heat(const std::string& name, const std::vector<DatasetComparison>& datasets,
                         const HeatCondition& condition) {
  TrendCheck check;
  check.name = name;
  for (bool thesis_side : {true, false}) {
    std::optional<bool> all;
    std::string values;
    bool missing = false;
    for (const auto& heat : kHeats) {
      const DatasetComparison* d = at_heat(datasets, heat);
      if (!d) continue;
      std::string v;
      const std::optional<bool> holds = condition(*d, thesis_side, v);
      values += (values.empty() ? "" : "; ") + heat + " " + v;
      if (!holds)
        missing = true;
      else
        all = all.value_or(true) && *holds;
    }
    if (missing) all.reset();
    if (values.empty()) values = "no compared dataset";
    (thesis_side ? check.thesis : check.ours) = all;
    (thesis_side ? check.thesis_values : check.our_values) = values;
  }
  return check;
}

std::optional<bool> surf_brief_top3(const DatasetComparison& d, bool thesis_side, std::string& values) {
  std::vector<const RowComparison*> ranked;
  for (const auto& r : d.rows)
    if (r.descriptor) ranked.push_back(&r);
  auto efficiency = [thesis_side](const RowComparison* r) {
    return thesis_side ? r->thesis.efficiency : r->ours.efficiency;
  };
  std::stable_sort(ranked.begin(), ranked.end(),
                   [&](const RowComparison* a, const RowComparison* b) { return efficiency(a) > efficiency(b); });
  for (std::size_t i = 0; i < ranked.size(); ++i)
    if (ranked[i]->pipeline == "SURF-BRIEF") {
      values = ordinal(i + 1) + " of " + std::to_string(ranked.size());
      return i < 3;
    }
  values = "SURF-BRIEF not run";
  return std::nullopt;
}

std::optional<bool> gradient16_at_least_gradient8(const DatasetComparison& d, bool thesis_side, std::string& values) {
  const RowComparison* g8 = row_of(d, "Gradient-based (8-bit)");
  const RowComparison* g16 = row_of(d, "Gradient-based (16-bit)");
  if (!g8 || !g16) {
    values = "a gradient row not run";
    return std::nullopt;
  }
  const double e8 = thesis_side ? g8->thesis.efficiency : g8->ours.efficiency;
  const double e16 = thesis_side ? g16->thesis.efficiency : g16->ours.efficiency;
  values = format("%.3f", e16) + " vs " + format("%.3f", e8);
  return e16 >= e8;
}

}  // namespace

std::string heat_level_of(const MergedRuns& merged, std::size_t dataset) {
  const Json& info = merged.dataset_info.at(dataset);
  if (info.contains("heat_level") && info.at("heat_level").is_string()) return info.at("heat_level").get<std::string>();
  for (const auto& heat : kHeats)
    if (merged.datasets.at(dataset).find(heat) != std::string::npos) return heat;
  return {};
}

RealismComparison compare_with_thesis(const MergedRuns& merged, const ThesisTables& thesis,
                                      const RealismTolerances& tolerances) {
  RealismComparison out;
  out.tolerances = tolerances;
  for (std::size_t i = 0; i < merged.datasets.size(); ++i) {
    const std::string& name = merged.datasets[i];
    const std::string heat = heat_level_of(merged, i);
    if (heat.empty()) {
      out.skipped.push_back(name + ": no heat level (scene.json) and no cold, warm or hot in its name");
      continue;
    }
    const ThesisTable* table = thesis.for_heat(heat);
    if (!table) {
      out.skipped.push_back(name + ": the thesis tables have no table for heat level \"" + heat + "\"");
      continue;
    }
    out.datasets.push_back(compare_dataset(merged, name, heat, *table, tolerances));
  }
  out.trends.push_back(falling_keypoints("SIFT", "SIFT", thesis, out.datasets));
  out.trends.push_back(falling_keypoints("FAST (FAST-BRIEF)", "FAST-BRIEF", thesis, out.datasets));
  out.trends.push_back(at_every_heat("SURF-BRIEF among the top 3 efficiencies of the descriptor pipelines",
                                     out.datasets, surf_brief_top3));
  out.trends.push_back(at_every_heat("Gradient-based (16-bit) efficiency >= Gradient-based (8-bit)", out.datasets,
                                     gradient16_at_least_gradient8));
  return out;
}

}  // namespace firebot::report
