#include "apps/sweep.h"

#include <fstream>
#include <set>
#include <sstream>

#include "core/data_paths.h"
#include "apps/relative_path.h"
#include "core/error.h"
#include "features/pipeline.h"

namespace firebot::cli {
namespace fs = std::filesystem;
namespace {

const ParamSchema& top_schema() {
  static const ParamSchema s = {
      {"schema", "firebot.sweep/1", "format of this file", {}, {}, {"firebot.sweep/1"}},
      {"name", "sweep", "job name on the cluster, prefix of the logs"},
      {"datasets", Json::array(), "ASL sequence folders (relative to the sweep file)"},
      {"simulate", Json::object(), "simulator presets x seeds to generate on the nodes"},
      {"bench", Json(), "benchmark runs: configs, grid, shards"},
      {"slam", Json(), "SLAM runs: one per dataset x config"},
      {"slurm", Json::object(), "sbatch settings"},
  };
  return s;
}

const ParamSchema& simulate_schema() {
  static const ParamSchema s = {
      {"presets", Json::array(), "firebot simulate presets (garage-cold, garage-warm, garage-hot, ...)"},
      {"seeds", Json::array({0}), "seeds, one sequence per preset x seed"},
      {"frames", 0, "stereo pairs per sequence (0: the whole drive)", 0.0, {}},
      {"config", "", "simulator options JSON for every sequence (relative to the sweep file)"},
  };
  return s;
}

const ParamSchema& bench_schema() {
  static const ParamSchema s = {
      {"configs", Json::array(), "pipeline configs (default: the shipped configs/thesis.json)"},
      {"pipelines", Json::array(), "only these pipelines of each config"},
      {"first", 0, "index of the first pair", 0.0, {}},
      {"frames", 0, "pairs after the stride (0: all)", 0.0, {}},
      {"stride", 1, "every N-th pair", 1.0, {}},
      {"shards", 1, "shards per run (tasks of the array)", 1.0, 1000.0},
      {"block_pairs", 16, "selected pairs per work item", 1.0, {}},
      {"cost_from", "", "run file whose pipeline times weight the shards"},
      {"per_frame", false, "keep the per-pair series in the merged runs"},
      {"grid", Json::array(), "[{\"pipeline\", \"param\", \"values\"}]: one run per point of their product"},
  };
  return s;
}

const ParamSchema& grid_schema() {
  static const ParamSchema s = {
      {"pipeline", "", "name of the pipeline in each config"},
      {"param", "", "dotted path in it, e.g. extractor.params.nFeatures"},
      {"values", Json::array(), "the values to try"},
  };
  return s;
}

const ParamSchema& slam_schema() {
  static const ParamSchema s = {
      {"configs", Json::array(), "SLAM configs (default: configs/slam/default.json)"},
      {"first", 0, "index of the first pair", 0.0, {}},
      {"frames", 0, "pairs after the stride (0: all)", 0.0, {}},
      {"stride", 1, "every N-th pair", 1.0, {}},
      {"imu", false, "thermal-inertial mode"},
      {"deterministic", true, "same input, same output"},
      {"seeds", Json::array(), "SLAM seeds, a run per seed (empty: the config's)"},
      {"shards", 0, "tasks the runs are dealt to (0: one task per run)", 0.0, 10000.0},
  };
  return s;
}

const ParamSchema& slurm_schema() {
  static const ParamSchema s = {
      {"partition", "", "sbatch --partition (empty: the cluster's default)"},
      {"account", "", "sbatch --account"},
      {"time", "02:00:00", "sbatch --time of every task"},
      {"mem_per_cpu", "2G", "sbatch --mem-per-cpu"},
      {"bench_cpus", 1, "--cpus-per-task of a benchmark shard (the protocol times one thread)", 1.0, 256.0},
      {"slam_cpus", 2, "--cpus-per-task of a SLAM run (tracking and mapping threads)", 1.0, 256.0},
      {"extra", Json::array(), "more sbatch options, e.g. [\"--qos=long\"]"},
  };
  return s;
}

std::vector<std::string> strings(const Json& array, const std::string& where) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < array.size(); ++i) {
    if (!array[i].is_string() || array[i].get<std::string>().empty())
      throw ConfigError(where + "[" + std::to_string(i) + "]: expected a non-empty string");
    out.push_back(array[i].get<std::string>());
  }
  return out;
}

// A file or folder name made of what any shell and file system take.
std::string file_label(const std::string& text) {
  std::string out;
  for (const char c : text)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '=' || c == '_') ? c : '_';
  return out;
}

std::string quoted(const fs::path& p) { return shell_quote(p.string()); }

std::string firebot_call(const std::string& subcommand) { return "\"$FIREBOT\" " + subcommand; }

// The grid's points: every combination of one value per entry.
struct GridPoint {
  std::string label;                                                 // "ORB.nFeatures=500+..."
  std::vector<std::tuple<std::string, std::string, Json>> settings;  // pipeline, dotted param, value
};

std::vector<GridPoint> grid_points(const Json& grid, const std::string& where) {
  std::vector<GridPoint> points = {{}};
  for (std::size_t g = 0; g < grid.size(); ++g) {
    const std::string at = where + ".grid[" + std::to_string(g) + "]";
    const Json entry = resolve_params(grid_schema(), grid[g], at);
    const std::string pipeline = entry["pipeline"], param = entry["param"];
    if (pipeline.empty() || param.empty()) throw ConfigError(at + ": needs \"pipeline\" and \"param\"");
    if (entry["values"].empty()) throw ConfigError(at + ": \"values\" is empty");
    std::vector<GridPoint> next;
    for (const GridPoint& p : points)
      for (const Json& value : entry["values"]) {
        GridPoint q = p;
        const std::string short_param = param.substr(param.rfind('.') + 1);
        q.label += (q.label.empty() ? "" : "+") + pipeline + "." + short_param + "=" +
                   (value.is_string() ? value.get<std::string>() : value.dump());
        q.settings.emplace_back(pipeline, param, value);
        next.push_back(q);
      }
    points = next;
  }
  return points;
}

// The config with one grid point applied; the pipelines it changes are
// renamed "NAME [param=value]", so that the report keeps every point apart.
Json apply_grid_point(Json config, const GridPoint& point, const std::string& config_path) {
  for (const auto& [pipeline, param, value] : point.settings) {
    bool found = false;
    for (Json& p : config["pipelines"]) {
      if (!p.is_object() || p.value("name", std::string()) != pipeline) continue;
      found = true;
      Json* at = &p;
      std::stringstream path(param);
      std::string key;
      std::vector<std::string> keys;
      while (std::getline(path, key, '.')) keys.push_back(key);
      for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
        if (!at->is_object()) throw ConfigError(config_path + ": " + pipeline + "." + param + ": not an object path");
        at = &(*at)[keys[k]];
        if (at->is_null()) *at = Json::object();
      }
      (*at)[keys.back()] = value;
    }
    if (!found)
      throw ConfigError(config_path + ": the grid names pipeline \"" + pipeline + "\", which it does not have");
  }
  for (Json& p : config["pipelines"]) {
    std::string suffix;
    for (const auto& [pipeline, param, value] : point.settings)
      if (p.value("name", std::string()) == pipeline)
        suffix += (suffix.empty() ? "" : ", ") + param.substr(param.rfind('.') + 1) + "=" +
                  (value.is_string() ? value.get<std::string>() : value.dump());
    if (!suffix.empty()) p["name"] = p["name"].get<std::string>() + " [" + suffix + "]";
  }
  return config;
}

SweepTask simulate_task(const std::string& preset, long long seed, const Json& sim, const fs::path& base,
                        const fs::path& folder) {
  std::string cmd = firebot_call("simulate --preset " + shell_quote(preset) + " --seed " + std::to_string(seed));
  if (sim["frames"].get<long long>() > 0) cmd += " --frames " + std::to_string(sim["frames"].get<long long>());
  if (!sim["config"].get<std::string>().empty()) cmd += " --config " + quoted(path_beside(base, sim["config"]));
  // The marker is written last: a sequence cut short by a killed task is simulated again.
  cmd += " --quiet --out " + quoted(folder) + " && touch " + quoted(folder / ".complete");
  return {"simulate " + preset + " seed " + std::to_string(seed), cmd, "test -f " + quoted(folder / ".complete"), 1};
}

void plan_bench(const Json& bench, const fs::path& base, const std::vector<fs::path>& datasets, const Json& slurm,
                const fs::path& out, const std::string& where, SweepPlan& plan, std::vector<std::string>& runs) {
  std::vector<std::string> configs = strings(bench["configs"], where + ".configs");
  if (configs.empty()) configs.push_back(find_data_file("configs/thesis.json").string());
  const auto points = grid_points(bench["grid"], where);
  const auto shards = bench["shards"].get<std::size_t>();
  for (const std::string& config_name : configs) {
    const fs::path config_path = path_beside(base, config_name);
    const Json config = read_json_file(config_path.string());
    for (const GridPoint& point : points) {
      std::string label = file_label(config_path.stem().string());
      fs::path used_config = config_path;
      if (!point.settings.empty()) {
        label += "-" + file_label(point.label);
        used_config = out / "configs" / (label + ".json");
        plan.files.emplace_back(used_config, apply_grid_point(config, point, config_path.string()));
      }
      const fs::path run_dir = out / "runs" / label;
      std::string common = "bench";
      for (const fs::path& d : datasets) common += " --dataset " + quoted(d);
      common += " --config " + quoted(used_config);
      auto names = strings(bench["pipelines"], where + ".pipelines");
      if (!point.settings.empty()) {
        const Json& derived = plan.files.back().second;
        // The grid renames the pipelines it changes: the filter follows them.
        for (std::string& n : names)
          for (std::size_t p = 0; p < config["pipelines"].size(); ++p)
            if (config["pipelines"][p].value("name", std::string()) == n) n = derived["pipelines"][p]["name"];
      }
      // A config the runs would refuse is refused now, not on every node.
      const Json& used = point.settings.empty() ? config : plan.files.back().second;
      std::set<std::string> known;
      for (const auto& p : load_pipelines(used, used_config.string())) known.insert(p->name());
      for (const std::string& n : names)
        if (!known.count(n))
          throw ConfigError(where + ".pipelines: " + used_config.string() + " has no pipeline \"" + n + "\"");
      if (!names.empty()) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ",") + n;
        common += " --pipelines " + shell_quote(list);
      }
      for (const char* key : {"first", "frames", "stride"})
        common += std::string(" --") + key + " " + std::to_string(bench[key].get<long long>());
      if (bench["per_frame"].get<bool>()) common += " --per-frame";
      if (!bench["cost_from"].get<std::string>().empty())
        common += " --cost-from " + quoted(path_beside(base, bench["cost_from"]));
      common += " --shard-block " + std::to_string(bench["block_pairs"].get<long long>());
      std::string merge = "merge";
      for (std::size_t i = 0; i < shards; ++i) {
        const std::string shard = std::to_string(i) + "/" + std::to_string(shards);
        const fs::path file = run_dir / ("shard-" + std::to_string(i) + "-of-" + std::to_string(shards) + ".json");
        plan.bench.push_back({"bench " + label + " shard " + shard,
                              "mkdir -p " + quoted(run_dir) + " && " +
                                  firebot_call(common + " --shard " + shard + " --quiet --out " + quoted(file)),
                              firebot_call("merge --validate " + quoted(file)) + " >/dev/null 2>&1",
                              slurm["bench_cpus"].get<int>()});
        merge.append(" ").append(quoted(file));  // (GCC 12 -Wrestrict false positive on += " " + ...)
      }
      plan.finish.push_back(firebot_call(merge + " --out " + quoted(run_dir / "run.json")));
      runs.push_back((run_dir / "run.json").string());
    }
  }
}

void plan_slam(const Json& slam, const fs::path& base, const std::vector<fs::path>& datasets, const Json& slurm,
               const fs::path& out, const std::string& where, SweepPlan& plan, std::vector<std::string>& runs) {
  std::vector<std::string> configs = strings(slam["configs"], where + ".configs");
  if (configs.empty()) configs.push_back(find_data_file("configs/slam/default.json").string());
  for (const Json& seed : slam["seeds"])
    if (!seed.is_number_integer() || seed.get<long long>() < 0)
      throw ConfigError(where + ".seeds: " + seed.dump() + " is not a non-negative integer");
  // The run list `firebot slam --runs` reads; its shards are the tasks.
  Json list = Json::array();
  const auto frames = slam["frames"].get<long long>();
  const auto stride = slam["stride"].get<long long>();
  for (const std::string& config_name : configs) {
    const fs::path config_path = path_beside(base, config_name);
    if (!fs::exists(config_path)) throw ConfigError(where + ".configs: no file " + config_path.string());
    const std::string config_label = file_label(config_path.stem().string());
    for (const fs::path& d : datasets) {
      const Json seeds = slam["seeds"].empty() ? Json::array({Json()}) : slam["seeds"];
      for (const Json& seed : seeds) {
        std::string name = config_label + "/" + file_label(d.filename().string());
        if (!seed.is_null()) name += "-s" + std::to_string(seed.get<long long>());
        Json entry = {{"dataset", d.string()},
                      {"config", config_path.string()},
                      {"name", name},
                      {"first", slam["first"]},
                      {"frames", frames},
                      {"stride", stride},
                      {"imu", slam["imu"]},
                      {"deterministic", slam["deterministic"]},
                      // Sequences simulated on the nodes do not exist yet: the pair count is
                      // the one known estimate (frames, or a whole drive's ~2300).
                      {"cost", static_cast<double>(frames > 0 ? frames : 2300) / static_cast<double>(stride)}};
        if (!seed.is_null()) entry["seed"] = seed;
        list.push_back(entry);
        runs.push_back((out / "slam" / name).string());
      }
    }
  }
  const fs::path list_file = out / "slam_runs.json";
  plan.files.emplace_back(list_file, Json{{"schema", "firebot.slam-runs/1"}, {"runs", list}});
  const std::size_t shards = slam["shards"].get<std::size_t>() == 0 ? list.size() : slam["shards"].get<std::size_t>();
  for (std::size_t i = 0; i < shards; ++i) {
    const std::string shard = std::to_string(i) + "/" + std::to_string(shards);
    const std::string call =
        "slam --runs " + quoted(list_file) + " --shard " + shard + " --out " + quoted(out / "slam");
    plan.slam.push_back({"slam shard " + shard, firebot_call(call + " --quiet"),
                         firebot_call(call + " --check") + " >/dev/null 2>&1", slurm["slam_cpus"].get<int>()});
  }
}

}  // namespace

std::string shell_quote(const std::string& word) {
  std::string out = "'";
  for (const char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

SweepPlan plan_sweep(const fs::path& sweep_file, const fs::path& out) {
  const std::string where = sweep_file.string();
  const Json sweep = resolve_params(top_schema(), read_json_file(where), where);
  const fs::path base = fs::absolute(sweep_file).parent_path();
  SweepPlan plan;
  plan.slurm = resolve_params(slurm_schema(), sweep["slurm"], where + ": slurm");
  strings(plan.slurm["extra"], where + ": slurm.extra");

  std::vector<fs::path> datasets;
  for (const auto& d : strings(sweep["datasets"], where + ": datasets")) {
    const fs::path path = path_beside(base, d);
    if (!fs::is_directory(path)) throw ConfigError(where + ": datasets: no folder " + path.string());
    datasets.push_back(path);
  }
  const Json sim = resolve_params(simulate_schema(), sweep["simulate"], where + ": simulate");
  for (const std::string& preset : strings(sim["presets"], where + ": simulate.presets"))
    for (const Json& seed : sim["seeds"]) {
      if (!seed.is_number_integer() || seed.get<long long>() < 0)
        throw ConfigError(where + ": simulate.seeds: " + seed.dump() + " is not a non-negative integer");
      // "-s<seed>" ends the name: the report's spread over seeds groups by what is before it.
      const fs::path folder = out / "data" / (file_label(preset) + "-s" + std::to_string(seed.get<long long>()));
      plan.simulate.push_back(simulate_task(preset, seed.get<long long>(), sim, base, folder));
      datasets.push_back(folder);
    }
  if (datasets.empty()) throw ConfigError(where + ": no datasets and no simulate.presets: nothing to run on");
  if (sweep["bench"].is_null() && sweep["slam"].is_null())
    throw ConfigError(where + ": neither \"bench\" nor \"slam\": nothing to run");

  // Run files and SLAM folders name a dataset by its folder's name.
  std::set<std::string> dataset_names;
  for (const fs::path& d : datasets)
    if (!dataset_names.insert(d.filename().string()).second)
      throw ConfigError(where + ": two datasets named \"" + d.filename().string() +
                        "\" (the runs name a dataset by its folder): rename or link one");
  std::vector<std::string> reported;
  if (!sweep["bench"].is_null()) {
    const Json bench = resolve_params(bench_schema(), sweep["bench"], where + ": bench");
    plan_bench(bench, base, datasets, plan.slurm, out, where + ": bench", plan, reported);
  }
  if (!sweep["slam"].is_null()) {
    const Json slam = resolve_params(slam_schema(), sweep["slam"], where + ": slam");
    plan_slam(slam, base, datasets, plan.slurm, out, where + ": slam", plan, reported);
  }
  std::set<std::string> outputs;
  for (const auto& r : reported)
    if (!outputs.insert(r).second)
      throw ConfigError(where + ": two runs would write " + r + " (configs of one file name in two folders?)");
  std::string report = "report";
  for (const auto& r : reported) report += " " + shell_quote(r);
  plan.finish.push_back(firebot_call(report + " --out " + quoted(out / "report")));
  plan.slurm["name"] = sweep["name"];
  return plan;
}

}  // namespace firebot::cli

namespace firebot::cli {
namespace {

void write_file(const fs::path& path, const std::string& text, bool executable) {
  fs::create_directories(path.parent_path());
  {
    std::ofstream out(path);
    out << text;
    if (!out) throw DataError(path, "cannot write it");
  }
  if (executable)
    fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                    fs::perm_options::add);
}

std::string bash_array(const char* name, const std::vector<SweepTask>& tasks, std::string SweepTask::*field) {
  std::string out = std::string(name) + "=(\n";
  for (const SweepTask& t : tasks) out += "  " + shell_quote(t.*field) + "\n";
  return out + ")\n";
}

std::string tasks_script(const SweepPlan& plan, const fs::path& out, const fs::path& firebot) {
  std::string s =
      "#!/usr/bin/env bash\n"
      "# Written by `firebot sweep`: the sweep's tasks, by stage.\n"
      "#   tasks.sh count STAGE       number of tasks of the stage (simulate, bench, slam)\n"
      "#   tasks.sh pending STAGE     the ids whose output is missing or invalid, comma-separated\n"
      "#   tasks.sh done STAGE ID     exit 0 when task ID's output exists and validates\n"
      "#   tasks.sh run STAGE ID      run task ID unless it is done (what a Slurm array task runs)\n"
      "#   tasks.sh finish            refuse while a task is not done, else merge the shards and write the report\n"
      "# $FIREBOT overrides the binary; it must be reachable at the same path on every node.\n"
      "set -euo pipefail\n"
      "FIREBOT=${FIREBOT:-" +
      quoted(firebot) +
      "}\n"
      "export FIREBOT\n"
      "OUT=" +
      quoted(out) + "\n\n";
  s += bash_array("simulate_name", plan.simulate, &SweepTask::name) +
       bash_array("simulate_run", plan.simulate, &SweepTask::command) +
       bash_array("simulate_done", plan.simulate, &SweepTask::done);
  s += bash_array("bench_name", plan.bench, &SweepTask::name) +
       bash_array("bench_run", plan.bench, &SweepTask::command) +
       bash_array("bench_done", plan.bench, &SweepTask::done);
  s += bash_array("slam_name", plan.slam, &SweepTask::name) + bash_array("slam_run", plan.slam, &SweepTask::command) +
       bash_array("slam_done", plan.slam, &SweepTask::done);
  s += "finish_steps=(\n";
  for (const auto& f : plan.finish) s += "  " + shell_quote(f) + "\n";
  s += ")\n";
  s += R"SH(
die() { echo "tasks.sh: $*" >&2; exit 2; }
stage_arrays() {
  case ${1:-} in simulate | bench | slam) ;; *) die "no stage '${1:-}' (simulate, bench, slam)" ;; esac
  declare -gn names="${1}_name" runs="${1}_run" checks="${1}_done"
}
task_id() {
  [[ ${1:-} =~ ^[0-9]+$ ]] && ((10#$1 < ${#runs[@]})) || die "$stage has no task '${1:-}' (0..$((${#runs[@]} - 1)))"
  echo $((10#$1))
}
is_done() { eval "${checks[$1]}" >/dev/null 2>&1; }

cd "$OUT"
action=${1:-}
stage=${2:-}
case $action in
  count) stage_arrays "$stage"; echo "${#runs[@]}" ;;
  pending)
    stage_arrays "$stage"
    ids=""
    for ((i = 0; i < ${#runs[@]}; i++)); do is_done "$i" || ids+="${ids:+,}$i"; done
    echo "$ids" ;;
  done) stage_arrays "$stage"; is_done "$(task_id "${3:-}")" ;;
  run)
    stage_arrays "$stage"
    id=$(task_id "${3:-}")
    if is_done "$id"; then echo "skip: ${names[$id]} (done)"; exit 0; fi
    echo "$(date -u +%FT%TZ) start: ${names[$id]} on $(hostname)"
    eval "${runs[$id]}"
    is_done "$id" || { echo "tasks.sh: ${names[$id]} ended but its output does not validate" >&2; exit 1; }
    echo "$(date -u +%FT%TZ) done: ${names[$id]}" ;;
  finish)
    missing=0
    for s in simulate bench slam; do
      stage_arrays "$s"
      for ((i = 0; i < ${#runs[@]}; i++)); do
        is_done "$i" || { echo "not done: $s task $i (${names[$i]})" >&2; missing=$((missing + 1)); }
      done
    done
    ((missing == 0)) || { echo "tasks.sh: $missing task(s) not done; run the sweep's script again to resume" >&2; exit 1; }
    for step in "${finish_steps[@]}"; do eval "$step"; done ;;
  *) die "usage: tasks.sh count|pending STAGE | done|run STAGE ID | finish" ;;
esac
)SH";
  return s;
}

std::string submit_script(const SweepPlan& plan) {
  const Json& slurm = plan.slurm;
  std::string common = "sbatch --parsable --job-name=" + shell_quote(slurm["name"].get<std::string>()) +
                       " --time=" + shell_quote(slurm["time"].get<std::string>());
  if (!slurm["partition"].get<std::string>().empty())
    common += " --partition=" + shell_quote(slurm["partition"].get<std::string>());
  if (!slurm["account"].get<std::string>().empty())
    common += " --account=" + shell_quote(slurm["account"].get<std::string>());
  if (!slurm["mem_per_cpu"].get<std::string>().empty())
    common += " --mem-per-cpu=" + shell_quote(slurm["mem_per_cpu"].get<std::string>());
  for (const Json& e : slurm["extra"]) common += " " + shell_quote(e.get<std::string>());
  std::string s =
      "#!/usr/bin/env bash\n"
      "# Written by `firebot sweep --emit slurm`: submits the tasks that are not done as sbatch arrays\n"
      "# (simulate, then bench and slam once every sequence exists), then one merge + report job\n"
      "# after them. Run it again after a failure: it submits only what is missing.\n"
      "set -euo pipefail\n"
      "here=$(cd \"$(dirname \"$0\")\" && pwd)\n"
      "mkdir -p \"$here/logs\"\n"
      "sb=(" +
      common +
      ")\n"
      "bench_cpus=" +
      std::to_string(slurm["bench_cpus"].get<int>()) +
      "\n"
      "slam_cpus=" +
      std::to_string(slurm["slam_cpus"].get<int>()) + "\n";
  s += R"SH(
# An array of the stage's pending tasks; prints the job id (nothing when none is pending).
submit_stage() {
  local stage=$1 cpus=$2 ids
  shift 2
  ids=$(bash "$here/tasks.sh" pending "$stage")
  [[ -n $ids ]] || return 0
  local id
  id=$("${sb[@]}" "$@" --array="$ids" --cpus-per-task="$cpus" --output="$here/logs/$stage-%a.log" \
    --wrap="bash '$here/tasks.sh' run $stage \$SLURM_ARRAY_TASK_ID")
  id=${id%%;*}  # --parsable prints "jobid[;cluster]"
  echo "submitted: $stage array $id (tasks $ids)" >&2
  echo "$id"
}

after_simulate=()
simulate_job=$(submit_stage simulate 1)
if [[ -n $simulate_job ]]; then
  # A sequence that failed cancels the tasks that need it instead of leaving them pending.
  after_simulate=(--dependency="afterok:$simulate_job" --kill-on-invalid-dep=yes)
fi
work=()
bench_job=$(submit_stage bench "$bench_cpus" "${after_simulate[@]}")
[[ -z $bench_job ]] || work+=("$bench_job")
slam_job=$(submit_stage slam "$slam_cpus" "${after_simulate[@]}")
[[ -z $slam_job ]] || work+=("$slam_job")
[[ -z $simulate_job ]] || work+=("$simulate_job")
after_work=()
if ((${#work[@]} > 0)); then after_work=(--dependency="afterany:$(IFS=:; echo "${work[*]}")"); fi
# afterany: the finish job runs even when a task failed, and says which.
finish_job=$("${sb[@]}" "${after_work[@]}" --cpus-per-task=1 --output="$here/logs/finish.log" \
  --wrap="bash '$here/tasks.sh' finish")
finish_job=${finish_job%%;*}
echo "submitted: merge + report $finish_job (log: $here/logs/finish.log)"
echo "$finish_job" >"$here/finish_job_id"
)SH";
  return s;
}

std::string shell_script() {
  return R"SH(#!/usr/bin/env bash
# Written by `firebot sweep --emit shell`: runs the sweep on this machine, JOBS tasks at a
# time (default 1; the benchmark times one thread per task, so JOBS above the core count
# slows every timing), logs in logs/, then merges and writes the report. Run it again
# after a failure or a kill: tasks whose output exists and validates are skipped.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
jobs=${JOBS:-1}
mkdir -p "$here/logs"
for stage in simulate bench slam; do
  n=$(bash "$here/tasks.sh" count "$stage")
  ((n > 0)) || continue
  echo "sweep: $stage, $n task(s), $jobs at a time"
  seq 0 $((n - 1)) | xargs -P "$jobs" -I{} bash -c \
    'bash "$1/tasks.sh" run "$2" "$3" >"$1/logs/$2-$3.log" 2>&1 || { echo "sweep: $2 task $3 failed, see $1/logs/$2-$3.log" >&2; exit 1; }' \
    _ "$here" "$stage" {} || { echo "sweep: stopped; run $0 again to resume" >&2; exit 1; }
done
bash "$here/tasks.sh" finish
)SH";
}

}  // namespace

fs::path write_sweep(const SweepPlan& plan, const fs::path& out, const std::string& emit, const fs::path& firebot) {
  if (emit != "slurm" && emit != "shell") throw ConfigError("--emit " + emit + ": expected slurm or shell");
  for (const auto& [path, config] : plan.files) write_file(path, config.dump(2) + "\n", false);
  write_file(out / "tasks.sh", tasks_script(plan, out, firebot), true);
  const fs::path script = out / (emit == "slurm" ? "submit.sh" : "run_all.sh");
  write_file(script, emit == "slurm" ? submit_script(plan) : shell_script(), true);
  return script;
}

}  // namespace firebot::cli
