#include "bench/shard_plan.h"

#include <algorithm>
#include <charconv>
#include <optional>
#include <tuple>

#include "core/error.h"

namespace firebot {
namespace {

bool parse_size(std::string_view text, std::size_t& value) {
  if (text.empty()) return false;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size();
}

// Every item of the run, in (dataset, pipeline, begin) order.
std::vector<WorkItem> all_items(const std::vector<std::size_t>& pairs_per_dataset,
                                const std::vector<double>& cost_per_pipeline, std::size_t block_pairs) {
  if (block_pairs == 0) throw ConfigError("shard plan: a block must hold at least one pair");
  std::vector<WorkItem> items;
  for (std::size_t d = 0; d < pairs_per_dataset.size(); ++d)
    for (std::size_t p = 0; p < cost_per_pipeline.size(); ++p)
      for (std::size_t begin = 0; begin < pairs_per_dataset[d]; begin += block_pairs) {
        const std::size_t end = std::min(pairs_per_dataset[d], begin + block_pairs);
        items.push_back({d, p, begin, end, static_cast<double>(end - begin) * cost_per_pipeline[p]});
      }
  return items;
}

// The shard of each item of all_items(), by the longest-processing-time rule.
std::vector<std::size_t> assign(const std::vector<WorkItem>& items, std::size_t shard_count,
                                std::vector<double>& load) {
  std::vector<double> costs;
  for (const WorkItem& w : items) costs.push_back(w.cost);
  return balance_by_cost(costs, shard_count, &load);  // items are in (dataset, pipeline, begin) order
}

}  // namespace

std::vector<std::size_t> balance_by_cost(const std::vector<double>& costs, std::size_t shard_count,
                                         std::vector<double>* load_out) {
  if (shard_count == 0) throw ConfigError("shard plan: at least one shard");
  std::vector<std::size_t> order(costs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return costs[a] > costs[b]; });
  std::vector<double> load(shard_count, 0.0);
  std::vector<std::size_t> shard_of(costs.size(), 0);
  for (const std::size_t i : order) {
    const auto lightest = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    shard_of[i] = lightest;
    load[lightest] += costs[i];
  }
  if (load_out) *load_out = load;
  return shard_of;
}

ShardSpec parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  ShardSpec spec;
  const bool ok = slash != std::string::npos && parse_size(std::string_view(text).substr(0, slash), spec.index) &&
                  parse_size(std::string_view(text).substr(slash + 1), spec.count);
  if (!ok || spec.count == 0 || spec.index >= spec.count)
    throw ConfigError("--shard \"" + text + "\": expected I/N with 0 <= I < N (e.g. 0/4 ... 3/4)");
  return spec;
}

std::vector<double> pipeline_costs(const std::vector<std::string>& pipelines, const Json* source, double fallback_ms) {
  auto positive = [](const Json& v) { return v.is_number() && v.get<double>() > 0.0; };
  std::vector<std::optional<double>> found(pipelines.size());
  if (source != nullptr && source->is_object()) {
    const Json& table = source->value("time_ms", Json());    // a costs file (configs/bench_costs.json)
    const Json& results = source->value("results", Json());  // a run file
    for (std::size_t p = 0; p < pipelines.size(); ++p) {
      if (table.is_object() && table.contains(pipelines[p]) && positive(table[pipelines[p]]))
        found[p] = table[pipelines[p]].get<double>();
      if (!results.is_array()) continue;
      for (const Json& r : results) {
        if (found[p] || !r.is_object() || r.value("pipeline", std::string()) != pipelines[p]) continue;
        const Json time = r.value("metrics", Json::object()).value("time_ms", Json::object());
        if (time.is_object() && time.contains("mean") && positive(time["mean"])) found[p] = time["mean"].get<double>();
      }
    }
  }
  std::vector<double> known;
  for (const auto& f : found)
    if (f) known.push_back(*f);
  // A pipeline the source lacks weighs as its typical one: the median.
  double unknown = fallback_ms;
  if (!known.empty()) {
    std::sort(known.begin(), known.end());
    const std::size_t n = known.size();
    unknown = n % 2 ? known[n / 2] : 0.5 * (known[n / 2 - 1] + known[n / 2]);
  }
  std::vector<double> costs;
  for (const auto& f : found) costs.push_back(f.value_or(unknown));
  return costs;
}

std::vector<WorkItem> plan_shard(const std::vector<std::size_t>& pairs_per_dataset,
                                 const std::vector<double>& cost_per_pipeline, std::size_t block_pairs,
                                 ShardSpec shard) {
  const std::vector<WorkItem> items = all_items(pairs_per_dataset, cost_per_pipeline, block_pairs);
  std::vector<double> load;
  const std::vector<std::size_t> shard_of = assign(items, shard.count, load);
  std::vector<WorkItem> mine;
  for (std::size_t i = 0; i < items.size(); ++i)
    if (shard_of[i] == shard.index) mine.push_back(items[i]);
  std::sort(mine.begin(), mine.end(), [](const WorkItem& x, const WorkItem& y) {
    return std::tie(x.dataset, x.begin, x.pipeline) < std::tie(y.dataset, y.begin, y.pipeline);
  });
  return mine;
}

std::vector<double> shard_costs(const std::vector<std::size_t>& pairs_per_dataset,
                                const std::vector<double>& cost_per_pipeline, std::size_t block_pairs,
                                std::size_t shard_count) {
  std::vector<double> load;
  assign(all_items(pairs_per_dataset, cost_per_pipeline, block_pairs), shard_count, load);
  return load;
}

}  // namespace firebot
