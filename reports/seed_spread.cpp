#include "reports/seed_spread.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <map>
#include <utility>

#include "reports/json_path.h"

namespace firebot::report {
namespace {

using RowMetric = std::function<std::optional<double>(const ResultRow&)>;

const std::vector<RowMetric>& bench_metrics() {
  static const std::vector<RowMetric> m = {
      [](const ResultRow& r) { return std::optional<double>(r.keypoints); },
      [](const ResultRow& r) { return std::optional<double>(r.match_rate); },
      [](const ResultRow& r) { return std::optional<double>(r.recall); },
      [](const ResultRow& r) { return std::optional<double>(r.efficiency); },
      [](const ResultRow& r) { return r.entropy_counts; },
      [](const ResultRow& r) { return std::optional<double>(r.fps); },
      [](const ResultRow& r) { return r.true_precision; },
  };
  return m;
}

std::optional<double> tracked_percent(const SlamRun& r) {
  const auto frames = number_at(r.slam, {"totals", "frames"});
  const auto tracked = number_at(r.slam, {"totals", "tracked"});
  if (!frames || !tracked || *frames <= 0) return std::nullopt;
  return 100.0 * *tracked / *frames;
}

using SlamMetric = std::function<std::optional<double>(const SlamRun&)>;

const std::vector<SlamMetric>& slam_metrics() {
  static const std::vector<SlamMetric> m = {
      [](const SlamRun& r) {
        return number_at(r.eval, {"ate", "rmse"});
      },
      [](const SlamRun& r) { return number_at(r.eval, {"ate_percent_of_path"}); },
      [](const SlamRun& r) { return number_at(r.timing, {"median_ms_per_frame"}); },
      tracked_percent,
  };
  return m;
}

// Groups keyed by name, in order of first appearance, each with its members.
template <typename T>
struct Groups {
  std::vector<std::string> order;
  std::map<std::string, std::vector<const T*>> members;
  void add(const std::string& key, const T* item) {
    if (!members.count(key)) order.push_back(key);
    members[key].push_back(item);
  }
};

// One row per group of two or more seeds: each metric's spread over the
// members that have it. `split` turns a group key into (group, pipeline).
template <typename T, typename Metric, typename Split>
std::vector<SpreadRow> spread_rows(Groups<T>& groups, const std::vector<Metric>& metrics, Split split) {
  std::vector<SpreadRow> out;
  for (const std::string& key : groups.order) {
    const auto& members = groups.members[key];
    if (members.size() < 2) continue;
    auto [group, pipeline] = split(key);
    SpreadRow s{group, pipeline, {}};
    for (const Metric& metric : metrics) {
      std::vector<double> values;
      for (const T* m : members)
        if (const auto v = metric(*m)) values.push_back(*v);
      s.metrics.push_back(spread_of(values));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace

std::optional<std::string> seed_group(const std::string& name) {
  const auto dash = name.rfind("-s");
  if (dash == std::string::npos || dash == 0 || dash + 2 >= name.size()) return std::nullopt;
  for (std::size_t i = dash + 2; i < name.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(name[i]))) return std::nullopt;
  return name.substr(0, dash);
}

Spread spread_of(const std::vector<double>& values) {
  Spread s;
  s.n = values.size();
  if (values.empty()) return s;
  double sum = 0;
  for (const double v : values) sum += v;
  s.mean = sum / static_cast<double>(s.n);
  double sq = 0;
  for (const double v : values) sq += (v - s.mean) * (v - s.mean);
  s.std = s.n > 1 ? std::sqrt(sq / static_cast<double>(s.n - 1)) : 0.0;
  s.min = *std::min_element(values.begin(), values.end());
  s.max = *std::max_element(values.begin(), values.end());
  return s;
}

const std::vector<std::string>& bench_metric_names() {
  static const std::vector<std::string> n = {"keypoints", "match_rate", "recall",        "efficiency",
                                             "entropy",   "fps",        "true_precision"};
  return n;
}

const std::vector<std::string>& slam_metric_names() {
  static const std::vector<std::string> n = {"ate_rmse_m", "ate_percent_of_path", "median_ms_per_frame",
                                             "tracked_percent"};
  return n;
}

std::vector<SpreadRow> bench_spread(const MergedRuns& merged) {
  Groups<ResultRow> groups;
  for (const ResultRow& r : merged.rows)
    if (const auto g = seed_group(r.dataset)) groups.add(*g + "\n" + r.pipeline, &r);
  return spread_rows(groups, bench_metrics(), [](const std::string& key) {
    return std::pair(key.substr(0, key.find('\n')), key.substr(key.find('\n') + 1));
  });
}

std::vector<SpreadRow> slam_spread(const std::vector<SlamRun>& runs) {
  Groups<SlamRun> groups;
  for (const SlamRun& r : runs) {
    const std::filesystem::path dir = r.dir.lexically_normal();
    const std::filesystem::path folder = dir.has_filename() ? dir : dir.parent_path();
    if (const auto g = seed_group(folder.filename().string()))
      groups.add(folder.parent_path().filename().string() + "/" + *g, &r);
  }
  return spread_rows(groups, slam_metrics(), [](const std::string& key) { return std::pair(key, std::string()); });
}

Json spread_json(const std::vector<SpreadRow>& bench, const std::vector<SpreadRow>& slam) {
  auto rows = [](const std::vector<SpreadRow>& list, const std::vector<std::string>& names) {
    Json out = Json::array();
    for (const SpreadRow& r : list) {
      Json metrics = Json::object();
      for (std::size_t m = 0; m < names.size(); ++m) {
        const Spread& s = r.metrics[m];
        metrics[names[m]] =
            s.n == 0 ? Json() : Json{{"n", s.n}, {"mean", s.mean}, {"std", s.std}, {"min", s.min}, {"max", s.max}};
      }
      Json row = {{"group", r.group}, {"metrics", metrics}};
      if (!r.pipeline.empty()) row["pipeline"] = r.pipeline;
      out.push_back(row);
    }
    return out;
  };
  return {{"schema", "firebot.spread/1"},
          {"std", "sample (n - 1)"},
          {"bench", rows(bench, bench_metric_names())},
          {"slam", rows(slam, slam_metric_names())}};
}

}  // namespace firebot::report
