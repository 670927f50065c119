// Sharded benchmarks (bench/shard_plan.h, bench/bench_merge.h): the plan on a
// hand-computed case, every item in exactly one shard, shards merged in any
// order equal to the unsharded run, and every refusal of the merge.

#include <algorithm>
#include <catch2/catch.hpp>
#include <set>
#include <tuple>

#include "bench/bench_merge.h"
#include "bench/bench_runner.h"
#include "bench/shard_plan.h"
#include "core/data_paths.h"
#include "core/error.h"
#include "datasets/sim/simulator.h"
#include "features/pipeline.h"
#include "tests/tests_support.h"

using namespace firebot;
using Catch::Matchers::Contains;

namespace {

// 14 pairs, so that blocks of 4 leave a short last block.
const std::filesystem::path& tiny_sequence() {
  static testing::TempDir dir("firebot-shard-test");
  static const std::filesystem::path root = [] {
    const auto options = sim::resolve_options("tiny", Json{{"frames", 14}, {"depth_every", 2}, {"seed", 9}});
    sim::Simulator(options).write(dir.path() / "tiny14", {});
    return dir.path() / "tiny14";
  }();
  return root;
}

Json config() {
  auto pipeline = [](const char* name, const char* extractor, const char* descriptor) {
    return Json{{"name", name},
                {"extractor", {{"type", extractor}}},
                {"descriptor", {{"type", descriptor}}},
                {"matcher", {{"type", "bruteforce"}}}};
  };
  return {{"schema", "firebot.pipelines/1"},
          {"pipelines",
           {pipeline("ORB", "orb", "orb"), pipeline("GFTT-BRIEF", "gftt", "brief"),
            pipeline("FAST-BRIEF", "fast", "brief")}}};
}

BenchOptions options_for(ShardSpec shard) {
  BenchOptions options;
  options.datasets = {tiny_sequence(), tiny_sequence()};  // two datasets: the items span both
  options.config_text = config().dump();
  options.progress = 0;
  options.shard = shard;
  options.shard_block_pairs = 4;
  options.pipeline_costs = {1.0, 2.0, 1.5};
  return options;
}

Json run_with(const BenchOptions& options) {
  const auto pipelines = load_pipelines(config(), "test");
  Json run;
  run_benchmark(options, pipelines, run);
  return run;
}

// The shards of a 3-way run, made once: they take seconds.
const std::vector<ShardFile>& three_shards() {
  static const std::vector<ShardFile> shards = [] {
    std::vector<ShardFile> s;
    for (std::size_t i = 0; i < 3; ++i)
      s.push_back({"shard" + std::to_string(i) + ".json", run_with(options_for({i, 3}))});
    return s;
  }();
  return shards;
}

// Everything a single run and a merge must agree on: all but the timings.
Json without_timings(Json run) {
  for (Json& r : run["results"]) {
    for (const char* k : {"time_ms", "fps", "speed_ratio"}) r["metrics"].erase(k);
    if (r.contains("per_frame"))
      for (Json& f : r["per_frame"]) f.erase("time_ms");
  }
  for (Json& d : run["datasets"])
    for (const char* k : {"wall_s", "timed_s", "overhead_share"}) d.erase(k);
  for (const char* k : {"created_utc", "shards"}) run.erase(k);
  return run;
}

}  // namespace

TEST_CASE("shard specs: I/N with 0 <= I < N, anything else named", "[bench][shard]") {
  CHECK(parse_shard("0/1").count == 1);
  CHECK(parse_shard("3/4").index == 3);
  CHECK(parse_shard("3/4").sharded());
  for (const char* bad : {"4/4", "1/0", "1", "/2", "1/", "a/2", "-1/2", "1/2x", " 1/2"})
    CHECK_THROWS_WITH(parse_shard(bad), Contains(std::string("\"") + bad + "\"") && Contains("I/N"));
}

TEST_CASE("shard plan: longest processing time first on a hand-computed case", "[bench][shard]") {
  // One dataset of 10 pairs, blocks of 4: [0,4) [4,8) [8,10); pipeline 0
  // costs 1 per pair, pipeline 1 costs 3. Items by cost: p1 12, 12, 6, p0 4, 4, 2.
  // 12 -> s0, 12 -> s1, 6 -> s0 (18), 4 -> s1 (16), 4 -> s1 (20), 2 -> s0 (20).
  const std::vector<std::size_t> pairs = {10};
  const std::vector<double> costs = {1.0, 3.0};
  const auto s0 = plan_shard(pairs, costs, 4, {0, 2});
  const auto s1 = plan_shard(pairs, costs, 4, {1, 2});
  auto keys = [](const std::vector<WorkItem>& items) {
    std::vector<std::tuple<std::size_t, std::size_t, std::size_t>> k;
    for (const WorkItem& i : items) k.emplace_back(i.pipeline, i.begin, i.end);
    return k;
  };
  // Ordered by (dataset, begin, pipeline).
  CHECK(keys(s0) == std::vector<std::tuple<std::size_t, std::size_t, std::size_t>>{{1, 0, 4}, {0, 8, 10}, {1, 8, 10}});
  CHECK(keys(s1) == std::vector<std::tuple<std::size_t, std::size_t, std::size_t>>{{0, 0, 4}, {0, 4, 8}, {1, 4, 8}});
  CHECK(shard_costs(pairs, costs, 4, 2) == std::vector<double>{20.0, 20.0});
  CHECK_THROWS_AS(plan_shard(pairs, costs, 0, {0, 2}), ConfigError);
}

TEST_CASE("shard plan: every item in exactly one shard, whatever the count", "[bench][shard]") {
  const std::vector<std::size_t> pairs = {37, 5, 0, 16};
  const std::vector<double> costs = {10.0, 250.0, 3.0};
  for (std::size_t n = 1; n <= 7; ++n) {
    INFO("shards " << n);
    std::set<std::tuple<std::size_t, std::size_t, std::size_t>> seen;
    std::size_t covered = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (const WorkItem& w : plan_shard(pairs, costs, 8, {i, n})) {
        CHECK(seen.emplace(w.dataset, w.pipeline, w.begin).second);
        covered += w.end - w.begin;
      }
    CHECK(covered == (37 + 5 + 16) * costs.size());
    const auto load = shard_costs(pairs, costs, 8, n);
    // The rule's bound: no shard above the mean plus the largest item.
    const double total = (37 + 5 + 16) * (10.0 + 250.0 + 3.0);
    for (const double l : load) CHECK(l <= total / static_cast<double>(n) + 8 * 250.0);
  }
}

TEST_CASE("pipeline costs come from a costs file or a previous run, the median for the rest", "[bench][shard]") {
  const Json previous = {{"results",
                          {{{"pipeline", "SIFT"}, {"metrics", {{"time_ms", {{"mean", 80.0}}}}}},
                           {{"pipeline", "ORB"}, {"metrics", {{"time_ms", {{"mean", 5.0}}}}}},
                           {{"pipeline", "BAD"}, {"metrics", {{"time_ms", {{"mean", "x"}}}}}}}}};
  // Known: 5 and 80, so the median 42.5 for BAD (not a number) and NEW.
  CHECK(pipeline_costs({"ORB", "SIFT", "BAD", "NEW"}, &previous, 7.0) == std::vector<double>{5.0, 80.0, 42.5, 42.5});
  const Json table = {{"schema", "firebot.pipeline-costs/1"},
                      {"time_ms", {{"A", 1.0}, {"B", 2.0}, {"C", 9.0}, {"Z", -1}}}};
  CHECK(pipeline_costs({"C", "A", "Z", "B"}, &table) == std::vector<double>{9.0, 1.0, 2.0, 2.0});
  CHECK(pipeline_costs({"ORB"}, nullptr) == std::vector<double>{10.0});
  CHECK(pipeline_costs({"X", "Y"}, &table, 3.0) == std::vector<double>{3.0, 3.0});
}

TEST_CASE("the shipped costs cover every pipeline of the shipped thesis config", "[bench][shard]") {
  const Json costs = read_json_file(find_data_file("configs/bench_costs.json").string());
  REQUIRE(costs["schema"] == "firebot.pipeline-costs/1");
  for (const auto& p : load_pipelines(find_data_file("configs/thesis.json")))
    CHECK(costs["time_ms"].contains(p->name()));
}

TEST_CASE("shards merged in any order are the unsharded run, timings aside", "[bench][shard]") {
  const Json single = run_with(options_for({}));
  std::vector<ShardFile> shards = three_shards();
  CHECK(shards[0].run["shard"]["items"].size() + shards[1].run["shard"]["items"].size() +
            shards[2].run["shard"]["items"].size() ==
        2 * 3 * 4);  // 2 datasets x 3 pipelines x blocks [0,4) [4,8) [8,12) [12,14)
  std::reverse(shards.begin(), shards.end());
  const Json merged = merge_bench_shards(shards);
  CHECK(without_timings(merged) == without_timings(single));
  CHECK(merged["results"][0]["metrics"]["speed_ratio"] == 1.0);  // ORB against itself, recomputed
  REQUIRE(merged["shards"].size() == 3);
  CHECK(merged["shards"][0]["index"] == 0);
  CHECK(merged["shards"][2]["file"] == "shard2.json");
  CHECK(merged["shards"][1]["host"].is_string());
  CHECK_FALSE(merged.contains("shard"));
  CHECK_FALSE(merged["results"][0].contains("per_frame"));     // not asked for
  CHECK(merged["environment"]["timing_under_load"] == false);  // one after the other

  // Two shards that ran at the same time on one host: their timings say so.
  shards[0].run["created_utc"] = "2026-12-21T10:00:00Z";
  shards[1].run["created_utc"] = "2026-12-21T10:00:01Z";
  for (auto* s : {&shards[0], &shards[1]})
    for (Json& d : s->run["datasets"]) d["wall_s"] = 5.0;
  const Json concurrent = merge_bench_shards(shards);
  CHECK(concurrent["environment"]["timing_under_load"] == true);
  CHECK(concurrent["environment"]["shards_concurrent_on_one_host"] == true);
  CHECK(without_timings(concurrent)["results"] == without_timings(single)["results"]);
  shards[1].run["shard"]["host"] = "another-node";
  CHECK(merge_bench_shards(shards)["environment"]["timing_under_load"] == false);
}

TEST_CASE("merge refuses what is not one complete set of shards of one run", "[bench][shard]") {
  const std::vector<ShardFile>& shards = three_shards();
  SECTION("a missing shard") {
    CHECK_THROWS_WITH(merge_bench_shards({shards[0], shards[2]}), Contains("shard(s) 1 of 3 missing"));
  }
  SECTION("a shard given twice") {
    CHECK_THROWS_WITH(merge_bench_shards({shards[0], shards[1], shards[1], shards[2]}),
                      Contains("given twice") && Contains("shard1.json"));
  }
  SECTION("another config") {
    auto edited = shards;
    edited[1].run["environment"]["config_hash"] = "fnv1a64:0000000000000000";
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("shard1.json") && Contains("config (hash) differ"));
  }
  SECTION("another commit") {
    auto edited = shards;
    edited[2].run["environment"]["git_commit"] = "0123abc";
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("shard2.json") && Contains("commit differ"));
  }
  SECTION("another dataset") {
    auto edited = shards;
    edited[1].run["datasets"][1]["path"] = "/elsewhere/tiny14";
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("datasets differ"));
  }
  SECTION("another shard count") {
    auto edited = shards;
    edited[1].run["shard"]["count"] = 4;
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("shard count differ"));
  }
  SECTION("an incomplete shard") {
    auto edited = shards;
    edited[0].run["completed"] = false;
    edited[0].run["error"] = "stopped by signal 15";
    CHECK_THROWS_WITH(merge_bench_shards(edited),
                      Contains("shard0.json") && Contains("did not complete") && Contains("signal 15"));
  }
  SECTION("an unsharded run file") {
    auto edited = shards;
    edited[0].run.erase("shard");
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("shard0.json: not a shard"));
  }
  SECTION("items that are not the plan's") {
    auto edited = shards;
    edited[1].run["shard"]["items"].erase(0);
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("shard1.json: its items are not those the plan gives"));
  }
  SECTION("a pair measured twice") {
    auto edited = shards;
    Json& frames0 = edited[0].run["results"][0]["per_frame"];
    Json& frames1 = edited[1].run["results"][0]["per_frame"];
    REQUIRE_FALSE(frames0.empty());
    frames1.push_back(frames0[0]);
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("measured by two shards"));
  }
  SECTION("a pair record lost") {
    auto edited = shards;
    for (auto& s : edited)
      if (!s.run["results"][0]["per_frame"].empty()) {
        s.run["results"][0]["per_frame"].erase(0);
        break;
      }
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("where ORB has") || Contains("selected pairs but"));
  }
  SECTION("a malformed pair record") {
    auto edited = shards;
    for (auto& s : edited)
      if (!s.run["results"][1]["per_frame"].empty()) {
        s.run["results"][1]["per_frame"][0]["matches"] = "many";
        break;
      }
    CHECK_THROWS_WITH(merge_bench_shards(edited), Contains("\"matches\" is not a non-negative integer"));
  }
  SECTION("no shard at all") { CHECK_THROWS_AS(merge_bench_shards({}), ConfigError); }
}
