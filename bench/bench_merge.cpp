#include "bench/bench_merge.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "bench/frame_records.h"
#include "bench/shard_plan.h"
#include "core/error.h"

namespace firebot {
namespace {

const Json& member(const Json& j, const char* key, const std::string& path, const char* what) {
  if (!j.is_object() || !j.contains(key)) throw ConfigError(path + ": no \"" + key + "\" (" + what + ")");
  return j[key];
}

// The shard block, checked for the fields the merge reads.
const Json& shard_block(const ShardFile& f) {
  if (!f.run.is_object() || f.run.value("schema", std::string()) != "firebot.bench/1")
    throw ConfigError(f.path + ": not a benchmark run file (schema firebot.bench/1)");
  if (!f.run.contains("shard") || !f.run["shard"].is_object())
    throw ConfigError(f.path + ": not a shard (written without --shard I/N); nothing to merge");
  const Json& s = f.run["shard"];
  for (const char* key : {"index", "count", "block_pairs"})
    if (!s.contains(key) || !s[key].is_number_integer() || s[key].get<long long>() < 0)
      throw ConfigError(f.path + ": shard block without a non-negative integer \"" + key + "\"");
  if (s["count"].get<long long>() > 100000 || s["count"].get<long long>() == 0)
    throw ConfigError(f.path + ": shard count " + s["count"].dump() + " is not 1 .. 100000");
  for (const char* key : {"pipelines", "pipeline_costs_ms", "items"})
    if (!s.contains(key) || !s[key].is_array())
      throw ConfigError(f.path + ": shard block without the array \"" + key + "\"");
  if (f.run.value("completed", false) != true)
    throw ConfigError(f.path + ": shard " + std::to_string(s["index"].get<std::size_t>()) + " did not complete (" +
                      f.run.value("error", Json("no error recorded")).dump() + "); run it again");
  return s;
}

// What must be equal in every shard of one run, with the name it goes by in errors.
std::vector<std::pair<std::string, Json>> identity(const ShardFile& f) {
  const Json& s = f.run["shard"];
  const Json& env = member(f.run, "environment", f.path, "the run's environment");
  Json datasets = Json::array();
  for (const Json& d : member(f.run, "datasets", f.path, "the datasets"))
    datasets.push_back({d.value("path", Json()), d.value("pairs_selected", Json())});
  return {{"shard count", s["count"]},
          {"config (hash)", env.value("config_hash", Json())},
          {"commit", env.value("git_commit", Json())},
          {"protocol", member(f.run, "protocol", f.path, "the protocol")},
          {"datasets", datasets},
          {"pipelines", s["pipelines"]},
          {"block size", s["block_pairs"]},
          {"pipeline costs", s["pipeline_costs_ms"]},
          {"--per-frame", s.value("per_frame_requested", Json())},
          {"reference pipeline", f.run.value("reference_pipeline", Json())}};
}

void check_same_run(const std::vector<const ShardFile*>& by_index) {
  const auto reference = identity(*by_index[0]);
  for (std::size_t i = 1; i < by_index.size(); ++i) {
    const auto other = identity(*by_index[i]);
    for (std::size_t k = 0; k < reference.size(); ++k)
      if (reference[k].second != other[k].second)
        throw ConfigError(by_index[i]->path + " and " + by_index[0]->path + " are shards of different runs: their " +
                          reference[k].first + " differ (" + other[k].second.dump() + " vs " +
                          reference[k].second.dump() + ")");
  }
}

// Orders the shards by index; refuses duplicates and gaps.
std::vector<const ShardFile*> order_by_index(const std::vector<ShardFile>& shards) {
  if (shards.empty()) throw ConfigError("merge: no shard files given");
  const std::size_t count = shard_block(shards[0])["count"].get<std::size_t>();
  std::vector<const ShardFile*> by_index(count, nullptr);
  for (const ShardFile& f : shards) {
    const Json& s = shard_block(f);
    const auto index = s["index"].get<std::size_t>();
    if (s["count"].get<std::size_t>() != count)
      throw ConfigError(f.path + " and " + shards[0].path +
                        " are shards of different runs: their shard count differ (" + s["count"].dump() + " vs " +
                        std::to_string(count) + ")");
    if (index >= count)
      throw ConfigError(f.path + ": shard index " + std::to_string(index) + " is not below its count");
    if (by_index[index])
      throw ConfigError("merge: shard " + std::to_string(index) + "/" + std::to_string(count) +
                        " given twice: " + by_index[index]->path + " and " + f.path);
    by_index[index] = &f;
  }
  std::string missing;
  for (std::size_t i = 0; i < count; ++i)
    if (!by_index[i]) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
  if (!missing.empty()) throw ConfigError("merge: shard(s) " + missing + " of " + std::to_string(count) + " missing");
  return by_index;
}

bool is_count(const Json& j, const char* key) {
  return j.contains(key) && j[key].is_number_integer() && j[key].get<long long>() >= 0;
}

// The types of every field the merge reads, so that it reads only what is there.
void check_layout(const ShardFile& f) {
  for (const char* key : {"environment", "protocol"})
    if (!f.run.contains(key) || !f.run[key].is_object()) throw ConfigError(f.path + ": no \"" + key + "\" object");
  if (f.run.contains("reference_pipeline") && !f.run["reference_pipeline"].is_string() &&
      !f.run["reference_pipeline"].is_null())
    throw ConfigError(f.path + ": \"reference_pipeline\" is not a name");
  for (const Json& name : f.run["shard"]["pipelines"])
    if (!name.is_string()) throw ConfigError(f.path + ": shard.pipelines holds a non-name");
  for (std::size_t d = 0; d < f.run["datasets"].size(); ++d) {
    const Json& block = f.run["datasets"][d];
    const std::string where = f.path + ": datasets[" + std::to_string(d) + "]";
    if (!block.contains("name") || !block["name"].is_string()) throw ConfigError(where + ": no \"name\"");
    for (const char* key : {"wall_s", "timed_s"})
      if (block.contains(key) && !block[key].is_number())
        throw ConfigError(where + ": \"" + key + "\" is not a number");
    const Json blocks = block.value("shard_blocks", Json::array());
    if (!blocks.is_array()) throw ConfigError(where + ": \"shard_blocks\" is not a list");
    for (const Json& b : blocks)
      if (!b.is_object() || !is_count(b, "begin") || !is_count(b, "frozen_skipped"))
        throw ConfigError(where + ": a shard block without \"begin\" and \"frozen_skipped\" counts");
  }
  for (std::size_t r = 0; r < f.run["results"].size(); ++r) {
    const Json& result = f.run["results"][r];
    const std::string where = f.path + ": results[" + std::to_string(r) + "]";
    if (!result.is_object()) throw ConfigError(where + " is not an object");
    for (const char* key : {"pipeline", "extractor", "matcher"})
      if (!result.contains(key) || !result[key].is_string()) throw ConfigError(where + ": no \"" + key + "\" name");
    if (result.contains("descriptor") && !result["descriptor"].is_string() && !result["descriptor"].is_null())
      throw ConfigError(where + ": \"descriptor\" is not a name");
    if (!result.contains("per_frame") || !result["per_frame"].is_array())
      throw ConfigError(where + ": no \"per_frame\" list (the per-pair records a shard keeps)");
  }
}

// A shard must hold exactly the items the plan gives it.
void check_items(const ShardFile& f) {
  const Json& s = f.run["shard"];
  std::vector<std::size_t> pairs;
  for (const Json& d : member(f.run, "datasets", f.path, "the datasets")) {
    if (!d.is_object() || !is_count(d, "pairs_selected"))
      throw ConfigError(f.path + ": a dataset block without a \"pairs_selected\" count");
    pairs.push_back(d["pairs_selected"].get<std::size_t>());
  }
  std::vector<double> costs;
  try {
    costs = s["pipeline_costs_ms"].get<std::vector<double>>();
  } catch (const Json::exception&) {
    throw ConfigError(f.path + ": \"pipeline_costs_ms\" is not a list of numbers");
  }
  const auto index = s["index"].get<std::size_t>();
  // The plan has an item per block of every dataset x pipeline: a count no
  // benchmark reaches (10^7 items) is a damaged file, not a plan to compute.
  const auto block = s["block_pairs"].get<std::size_t>();
  double items = 0;
  for (const std::size_t n : pairs)
    items += std::ceil(static_cast<double>(n) / static_cast<double>(std::max<std::size_t>(block, 1)));
  if (costs.size() != s["pipelines"].size())
    throw ConfigError(f.path + ": " + std::to_string(costs.size()) + " pipeline costs for " +
                      std::to_string(s["pipelines"].size()) + " pipelines");
  if (items * static_cast<double>(costs.size()) > 1e7)
    throw ConfigError(f.path + ": implausible plan (" + std::to_string(static_cast<long long>(items)) +
                      " blocks per pipeline): a damaged file");
  Json expected = Json::array();
  for (const WorkItem& w :
       plan_shard(pairs, costs, s["block_pairs"].get<std::size_t>(), {index, s["count"].get<std::size_t>()}))
    expected.push_back({{"dataset", w.dataset}, {"pipeline", w.pipeline}, {"begin", w.begin}, {"end", w.end}});
  if (s["items"] != expected)
    throw ConfigError(f.path + ": its items are not those the plan gives shard " + std::to_string(index) +
                      " (edited, or written by another version)");
  const std::size_t results = pairs.size() * s["pipelines"].size();
  if (!f.run.contains("results") || !f.run["results"].is_array() || f.run["results"].size() != results)
    throw ConfigError(f.path + ": expected " + std::to_string(results) + " result blocks (datasets x pipelines)");
  check_layout(f);
}

// The dataset block a single run writes, from the shards' blocks of it.
Json merged_dataset(const std::vector<const ShardFile*>& by_index, std::size_t d, std::size_t pairs_used,
                    bool single_thread) {
  Json out = by_index[0]->run["datasets"][d];
  std::map<std::size_t, std::size_t> frozen_by_block;
  double wall_s = 0.0, timed_s = 0.0;
  for (const ShardFile* f : by_index) {
    const Json& block = f->run["datasets"][d];
    wall_s += block.value("wall_s", 0.0);
    timed_s += block.value("timed_s", 0.0);
    for (const Json& b : block.value("shard_blocks", Json::array()))
      frozen_by_block[b.value("begin", std::size_t{0})] = b.value("frozen_skipped", std::size_t{0});
  }
  std::size_t frozen = 0;
  for (const auto& [begin, n] : frozen_by_block) frozen += n;
  const auto selected = out.value("pairs_selected", std::size_t{0});
  if (pairs_used + frozen != selected)
    throw ConfigError("merge: " + out.value("name", std::string()) + " has " + std::to_string(selected) +
                      " selected pairs but the shards hold " + std::to_string(pairs_used) + " measured and " +
                      std::to_string(frozen) + " frozen ones");
  out.erase("shard_blocks");
  out["pairs_done"] = out["pairs_selected"];
  out["pairs_used"] = pairs_used;
  out["frozen_skipped"] = frozen;
  out["error"] = nullptr;
  out["wall_s"] = wall_s;  // summed over the shards' hosts
  out["timed_s"] = timed_s;
  out["overhead_share"] = wall_s > 0 && single_thread ? Json(1.0 - timed_s / wall_s) : Json();
  return out;
}

// Every shard's per-pair records of dataset d x pipeline p, in pair order.
std::vector<FrameRecord> gather(const std::vector<const ShardFile*>& by_index, std::size_t d, std::size_t p,
                                std::size_t pipeline_count, PipelineNames& names) {
  std::vector<FrameRecord> records;
  std::set<std::size_t> seen;
  for (const ShardFile* f : by_index) {
    const Json& results = f->run["results"];
    const std::size_t at = d * pipeline_count + p;
    if (!results.is_array() || at >= results.size())
      throw ConfigError(f->path + ": results[" + std::to_string(at) + "] missing");
    const Json& r = results[at];
    const std::string where = f->path + ": results[" + std::to_string(at) + "]";
    if (r.value("pipeline", std::string()) != f->run["shard"]["pipelines"][p].get<std::string>())
      throw ConfigError(where + " is not pipeline " + f->run["shard"]["pipelines"][p].dump());
    names = {r.value("pipeline", std::string()), r.value("extractor", std::string()),
             r.value("descriptor", Json()).is_string() ? r["descriptor"].get<std::string>() : std::string(),
             r.value("matcher", std::string())};
    for (const Json& frame : member(r, "per_frame", where, "the per-pair records a shard keeps")) {
      FrameRecord record = frame_record_from_json(frame, where);
      if (!seen.insert(record.index).second)
        throw ConfigError(where + ": pair " + std::to_string(record.index) + " measured by two shards");
      records.push_back(record);
    }
  }
  std::stable_sort(records.begin(), records.end(),
                   [](const FrameRecord& a, const FrameRecord& b) { return a.index < b.index; });
  return records;
}

Json shard_summary(const ShardFile& f) {
  double wall_s = 0.0, timed_s = 0.0;
  for (const Json& d : f.run["datasets"]) {
    wall_s += d.value("wall_s", 0.0);
    timed_s += d.value("timed_s", 0.0);
  }
  return {{"index", f.run["shard"]["index"]},
          {"file", f.path},
          {"host", f.run["shard"].value("host", Json())},
          {"created_utc", f.run.value("created_utc", Json())},
          {"cpu", f.run["environment"].value("cpu", Json())},
          {"wall_s", wall_s},
          {"timed_s", timed_s}};
}

// Seconds since the epoch of a "2026-12-21T10:53:25Z" stamp; none otherwise.
std::optional<double> utc_seconds(const Json& stamp) {
  if (!stamp.is_string()) return std::nullopt;
  std::tm tm{};
  std::istringstream in(stamp.get<std::string>());
  in >> std::get_time(&tm, "%Y-%m-%dT%H:%M:%SZ");
  if (in.fail()) return std::nullopt;
  return static_cast<double>(timegm(&tm));
}

// Did two shards run at the same time on one host? Their timings then
// include each other's load. The stamps have whole seconds, so an overlap
// counts from one second on.
bool shards_overlapped(const std::vector<const ShardFile*>& by_index) {
  struct Span {
    std::string host;
    double start, end;
  };
  std::vector<Span> spans;
  for (const ShardFile* f : by_index) {
    const Json summary = shard_summary(*f);
    const auto start = utc_seconds(summary["created_utc"]);
    if (!start || !summary["host"].is_string()) continue;
    spans.push_back({summary["host"].get<std::string>(), *start, *start + summary["wall_s"].get<double>()});
  }
  for (std::size_t a = 0; a < spans.size(); ++a)
    for (std::size_t b = a + 1; b < spans.size(); ++b)
      if (spans[a].host == spans[b].host &&
          std::min(spans[a].end, spans[b].end) - std::max(spans[a].start, spans[b].start) > 1.0)
        return true;
  return false;
}

// The merge proper, on shards whose layout check_items has checked.
Json merge_checked(const std::vector<ShardFile>& shards) {
  const std::vector<const ShardFile*> by_index = order_by_index(shards);
  for (const ShardFile* f : by_index) check_items(*f);
  check_same_run(by_index);
  const Json& first = by_index[0]->run;
  const std::size_t pipeline_count = first["shard"]["pipelines"].size();
  const bool per_frame = first["shard"].value("per_frame_requested", false);
  const bool single_thread = !first["environment"].contains("jobs") || first["environment"]["jobs"] == 1;
  Json merged = first;
  merged.erase("shard");
  merged["datasets"] = Json::array();
  merged["results"] = Json::array();
  for (std::size_t d = 0; d < first["datasets"].size(); ++d) {
    const std::string name = first["datasets"][d].value("name", std::string());
    const std::size_t begin = merged["results"].size();
    std::size_t pairs_used = 0;
    for (std::size_t p = 0; p < pipeline_count; ++p) {
      PipelineNames names;
      const auto records = gather(by_index, d, p, pipeline_count, names);
      if (p == 0) pairs_used = records.size();
      if (records.size() != pairs_used)
        throw ConfigError("merge: pipeline " + names.name + " has " + std::to_string(records.size()) + " pairs of " +
                          name + " where " + first["shard"]["pipelines"][0].get<std::string>() + " has " +
                          std::to_string(pairs_used));
      merged["results"].push_back(summarise(names, name, records, per_frame));
    }
    merged["datasets"].push_back(merged_dataset(by_index, d, pairs_used, single_thread));
    if (merged["reference_pipeline"].is_string())
      add_speed_ratios(merged["results"], begin, merged["reference_pipeline"].get<std::string>());
  }
  merged["completed"] = true;
  merged["error"] = nullptr;
  merged["interrupted_by_signal"] = 0;
  merged["shards"] = Json::array();
  for (const ShardFile* f : by_index) merged["shards"].push_back(shard_summary(*f));
  if (shards_overlapped(by_index)) {
    merged["environment"]["timing_under_load"] = true;
    merged["environment"]["shards_concurrent_on_one_host"] = true;
  }
  return merged;
}

}  // namespace

void validate_bench_shard(const ShardFile& shard) {
  try {
    shard_block(shard);
    check_items(shard);
    for (std::size_t at = 0; at < shard.run["results"].size(); ++at) {
      const std::string where = shard.path + ": results[" + std::to_string(at) + "]";
      for (const Json& frame : shard.run["results"][at]["per_frame"]) frame_record_from_json(frame, where);
    }
  } catch (const Json::exception& e) {
    throw ConfigError(shard.path + ": a field of an unexpected type (" + e.what() + ")");
  }
}

Json merge_bench_shards(const std::vector<ShardFile>& shards) {
  try {
    return merge_checked(shards);
  } catch (const Json::exception& e) {
    // A backstop: check_layout types what the merge reads.
    throw ConfigError(std::string("merge: a shard file has a field of an unexpected type (") + e.what() + ")");
  }
}

}  // namespace firebot
