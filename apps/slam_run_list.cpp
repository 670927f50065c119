#include "apps/slam_run_list.h"

#include <set>

#include "apps/relative_path.h"
#include "core/error.h"

namespace firebot::cli {
namespace fs = std::filesystem;
namespace {

const ParamSchema& entry_schema() {
  static const ParamSchema s = {
      {"dataset", "", "ASL sequence folder"},
      {"config", "", "SLAM config (empty: configs/slam/default.json)"},
      {"seed", Json(), "replaces the config's seed"},
      {"name", "", "output folder under --out (default: <config>/<dataset>[-s<seed>])"},
      {"first", 0, "index of the first pair", 0.0, {}},
      {"frames", 0, "pairs after the stride (0: all)", 0.0, {}},
      {"stride", 1, "every N-th pair", 1.0, {}},
      {"imu", false, "thermal-inertial mode"},
      {"deterministic", true, "same input, same output"},
      {"cost", 1.0, "estimated cost (e.g. pairs x ms per pair); only ratios matter", 0.0, {}},
  };
  return s;
}

}  // namespace

std::vector<SlamRunEntry> read_slam_runs(const fs::path& file) {
  const Json j = read_json_file(file.string());
  const std::string where = file.string();
  if (!j.is_object() || j.value("schema", std::string()) != "firebot.slam-runs/1")
    throw ConfigError(where + ": not a SLAM run list (schema firebot.slam-runs/1)");
  if (!j.contains("runs") || !j["runs"].is_array() || j["runs"].empty())
    throw ConfigError(where + ": \"runs\" must be a non-empty list");
  const fs::path base = fs::absolute(file).parent_path();
  std::vector<SlamRunEntry> runs;
  std::set<std::string> names;
  for (std::size_t i = 0; i < j["runs"].size(); ++i) {
    const std::string at = where + ": runs[" + std::to_string(i) + "]";
    const Json e = resolve_params(entry_schema(), j["runs"][i], at);
    SlamRunEntry r;
    if (e["dataset"].get<std::string>().empty()) throw ConfigError(at + ": \"dataset\" is required");
    r.dataset = path_beside(base, e["dataset"]);
    if (!e["config"].get<std::string>().empty()) r.config = path_beside(base, e["config"]);
    if (!e["seed"].is_null()) {
      if (!e["seed"].is_number_integer() || e["seed"].get<long long>() < 0)
        throw ConfigError(at + ": \"seed\" must be a non-negative integer");
      r.seed = e["seed"].get<std::uint64_t>();
    }
    r.first = e["first"];
    r.frames = e["frames"];
    r.stride = e["stride"];
    r.imu = e["imu"];
    r.deterministic = e["deterministic"];
    r.cost = e["cost"];
    r.name = e["name"];
    if (r.name.empty())
      r.name = (r.config.empty() ? std::string("default") : r.config.stem().string()) + "/" +
               r.dataset.filename().string() + (r.seed ? "-s" + std::to_string(*r.seed) : "");
    const fs::path name(r.name);
    if (name.is_absolute() || r.name.find("..") != std::string::npos)
      throw ConfigError(at + ": \"name\" must be a relative folder without \"..\"");
    if (!names.insert(r.name).second) throw ConfigError(at + ": a second run named \"" + r.name + "\"");
    runs.push_back(r);
  }
  return runs;
}

std::vector<SlamRunEntry> slam_runs_of_shard(const std::vector<SlamRunEntry>& runs, ShardSpec shard) {
  if (!shard.sharded()) return runs;
  std::vector<double> costs;
  for (const SlamRunEntry& r : runs) costs.push_back(r.cost);
  const auto shard_of = balance_by_cost(costs, shard.count);
  std::vector<SlamRunEntry> mine;
  for (std::size_t i = 0; i < runs.size(); ++i)
    if (shard_of[i] == shard.index) mine.push_back(runs[i]);
  return mine;
}

fs::path slam_run_marker(const fs::path& out, const SlamRunEntry& run) { return out / run.name / ".complete"; }

}  // namespace firebot::cli
