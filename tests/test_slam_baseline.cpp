#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "core/error.h"
#include "slam/slam_baseline.h"
#include "tests/tests_support.h"

using namespace firebot;
using firebot::slam::SlamComparison;
using firebot::slam::SlamTolerances;

namespace {

Json baseline_metrics() {
  return Json{{"sequence", "garage-hot-200"},
              {"pipeline", "SURF-BRIEF"},
              {"frames", 200},
              {"tracked_frames", 190},
              {"maps", 1},
              {"keyframes", 40},
              {"map_points", 5000},
              {"ate_rmse_m", 0.05},
              {"rpe_1s_translation_rmse_m", 0.02},
              {"rpe_1m_translation_rmse_m", 0.03},
              {"median_ms_per_frame", 20.0}};
}

const SlamComparison::Row& row_of(const SlamComparison& c, const std::string& metric) {
  for (const auto& row : c.rows)
    if (row.metric == metric) return row;
  FAIL("no row for " << metric);
  return c.rows.front();
}

// The verdict on `metric` when the run has `value` and is otherwise the baseline.
std::string verdict(const std::string& metric, const Json& value) {
  Json run = baseline_metrics();
  run[metric] = value;
  const SlamComparison c = slam::compare_slam(baseline_metrics(), run);
  const std::string v = row_of(c, metric).verdict;
  CHECK(c.regression == (v == "regression"));
  for (const auto& row : c.rows)
    if (row.metric != metric) CHECK(row.verdict != "regression");
  return v;
}

}  // namespace

TEST_CASE("SLAM baseline: the same run passes, every metric shown") {
  const SlamComparison c = slam::compare_slam(baseline_metrics(), baseline_metrics());
  CHECK_FALSE(c.regression);
  CHECK(c.rows.size() == 9);
  CHECK(row_of(c, "median_ms_per_frame").verdict == "not compared");
  const std::string table = slam::format_table(c);
  for (const char* metric : {"frames", "tracked_frames", "maps", "keyframes", "map_points", "ate_rmse_m",
                             "rpe_1s_translation_rmse_m", "rpe_1m_translation_rmse_m", "median_ms_per_frame"})
    CHECK_THAT(table, Catch::Contains(metric));
  CHECK_THAT(table, Catch::Contains("within"));
}

TEST_CASE("SLAM baseline: errors may grow by max(25 %, 1 cm), just past the limit is a regression") {
  // ATE 0.05: 25 % = 12.5 mm beats 1 cm, limit 0.0625.
  CHECK(verdict("ate_rmse_m", 0.0625 + 1e-6) == "regression");
  CHECK(verdict("ate_rmse_m", 0.0625 - 1e-6) == "ok");
  CHECK(verdict("ate_rmse_m", 0.0375 - 1e-6) == "improved");
  CHECK(verdict("ate_rmse_m", 0.0) == "improved");
  // RPE 1 s 0.02: 1 cm beats 25 % (5 mm), limit 0.03.
  CHECK(verdict("rpe_1s_translation_rmse_m", 0.03 + 1e-6) == "regression");
  CHECK(verdict("rpe_1s_translation_rmse_m", 0.03 - 1e-6) == "ok");
  CHECK(verdict("rpe_1s_translation_rmse_m", 0.01 - 1e-6) == "improved");
  // RPE 1 m 0.03: 1 cm beats 7.5 mm, limit 0.04.
  CHECK(verdict("rpe_1m_translation_rmse_m", 0.04 + 1e-6) == "regression");
  CHECK(verdict("rpe_1m_translation_rmse_m", 0.04 - 1e-6) == "ok");
  // A run that lost the metric the baseline had regressed.
  CHECK(verdict("ate_rmse_m", nullptr) == "regression");

  Json run = baseline_metrics();
  run["ate_rmse_m"] = 0.07;
  const SlamComparison c = slam::compare_slam(baseline_metrics(), run);
  const auto& row = row_of(c, "ate_rmse_m");
  CHECK(row.limit == Approx(0.0625));
  CHECK(row.relation == "<=");
}

TEST_CASE("SLAM baseline: tracked frames may not drop, maps may not rise, frames must match") {
  CHECK(verdict("tracked_frames", 189) == "regression");
  CHECK(verdict("tracked_frames", 190) == "ok");
  CHECK(verdict("tracked_frames", 191) == "improved");
  CHECK(verdict("maps", 2) == "regression");
  CHECK(verdict("maps", 1) == "ok");
  CHECK(verdict("maps", 0) == "improved");
  CHECK(verdict("frames", 201) == "regression");
  CHECK(verdict("frames", 199) == "regression");
}

TEST_CASE("SLAM baseline: keyframes and map points within 15 % either way") {
  CHECK(verdict("keyframes", 33) == "regression");  // 40 * 0.85 = 34
  CHECK(verdict("keyframes", 34) == "ok");
  CHECK(verdict("keyframes", 46) == "ok");  // 40 * 1.15 = 46
  CHECK(verdict("keyframes", 47) == "regression");
  CHECK(verdict("map_points", 4249) == "regression");
  CHECK(verdict("map_points", 4250) == "ok");
  CHECK(verdict("map_points", 5750) == "ok");
  CHECK(verdict("map_points", 5751) == "regression");

  Json run = baseline_metrics();
  run["map_points"] = 4000;
  const SlamComparison c = slam::compare_slam(baseline_metrics(), run);
  const auto& fell = row_of(c, "map_points");
  CHECK(fell.limit == 4250);
  CHECK(fell.relation == ">=");
}

TEST_CASE("SLAM baseline: timing is shown, never compared, and null errors in the baseline are not compared") {
  CHECK(verdict("median_ms_per_frame", 1000.0) == "not compared");
  Json base = baseline_metrics();
  base["ate_rmse_m"] = nullptr;
  Json run = baseline_metrics();
  run["ate_rmse_m"] = 5.0;
  const SlamComparison c = slam::compare_slam(base, run);
  CHECK_FALSE(c.regression);
  CHECK(row_of(c, "ate_rmse_m").verdict == "not compared");
  CHECK_THAT(slam::format_table(c), Catch::Contains("null"));
}

TEST_CASE("SLAM baseline: tolerances are the caller's") {
  SlamTolerances loose;
  loose.error_rel = 1.0;
  Json run = baseline_metrics();
  run["ate_rmse_m"] = 0.09;
  CHECK_FALSE(slam::compare_slam(baseline_metrics(), run, loose).regression);
  CHECK(slam::compare_slam(baseline_metrics(), run).regression);
}

TEST_CASE("SLAM baseline: missing or ill-typed keys and other runs are errors naming the key") {
  Json base = baseline_metrics();
  base.erase("keyframes");
  CHECK_THROWS_AS(slam::compare_slam(base, baseline_metrics()), ConfigError);
  CHECK_THROWS_WITH(slam::compare_slam(base, baseline_metrics()),
                    Catch::Contains("baseline") && Catch::Contains("'keyframes' is missing"));
  CHECK_THROWS_WITH(slam::compare_slam(baseline_metrics(), base), Catch::Contains("run") && Catch::Contains("keyframes"));
  base = baseline_metrics();
  base["maps"] = 1.5;
  CHECK_THROWS_WITH(slam::compare_slam(base, baseline_metrics()), Catch::Contains("'maps'"));
  base = baseline_metrics();
  base["ate_rmse_m"] = "small";
  CHECK_THROWS_WITH(slam::compare_slam(base, baseline_metrics()), Catch::Contains("'ate_rmse_m'"));
  Json other = baseline_metrics();
  other["pipeline"] = "ORB-ORB";
  CHECK_THROWS_WITH(slam::compare_slam(baseline_metrics(), other), Catch::Contains("pipeline") && Catch::Contains("ORB-ORB"));
}

TEST_CASE("SLAM baseline file: round trip, schema, provenance, tolerances, how to update") {
  testing::TempDir dir("firebot-slam-baseline");
  const auto file = dir.path() / "slam-baseline.json";
  const Json provenance = {{"commit", "abc123"}, {"command", "firebot slam --dataset data/tiny"}};
  slam::write_slam_baseline(file, baseline_metrics(), provenance);
  CHECK(slam::read_slam_baseline(file) == baseline_metrics());
  const Json doc = read_json_file(file.string());
  CHECK(doc["schema"] == "firebot.slam-baseline/1");
  CHECK(doc["provenance"] == provenance);
  CHECK(doc["tolerances"]["error_rel"] == 0.25);
  CHECK(doc["tolerances"]["error_abs_m"] == 0.01);
  CHECK(doc["tolerances"]["count_rel"] == 0.15);
  CHECK_THAT(doc["how_to_update"].get<std::string>(), Catch::Contains("--update-baseline"));

  Json bad = baseline_metrics();
  bad.erase("tracked_frames");
  CHECK_THROWS_AS(slam::write_slam_baseline(file, bad, provenance), ConfigError);
  CHECK(slam::read_slam_baseline(file) == baseline_metrics());  // the old file is untouched
}

TEST_CASE("SLAM baseline file: missing keys, wrong schema and missing files name the file and key") {
  testing::TempDir dir("firebot-slam-baseline");
  const auto file = dir.path() / "slam-baseline.json";
  Json doc = {{"schema", "firebot.slam-baseline/1"}, {"metrics", baseline_metrics()}};
  doc["metrics"].erase("rpe_1m_translation_rmse_m");
  testing::write_text(file, doc.dump());
  CHECK_THROWS_AS(slam::read_slam_baseline(file), DataError);
  CHECK_THROWS_WITH(slam::read_slam_baseline(file),
                    Catch::Contains(file.string()) && Catch::Contains("metrics.rpe_1m_translation_rmse_m"));
  doc["metrics"] = baseline_metrics();
  doc["metrics"]["frames"] = "200";
  testing::write_text(file, doc.dump());
  CHECK_THROWS_WITH(slam::read_slam_baseline(file), Catch::Contains(file.string()) && Catch::Contains("metrics.frames"));
  doc["schema"] = "firebot.bench/1";
  testing::write_text(file, doc.dump());
  CHECK_THROWS_WITH(slam::read_slam_baseline(file), Catch::Contains(file.string()) && Catch::Contains("schema"));
  testing::write_text(file, "{\"schema\": \"firebot.slam-baseline/1\"}");
  CHECK_THROWS_WITH(slam::read_slam_baseline(file), Catch::Contains(file.string()) && Catch::Contains("'metrics'"));
  testing::write_text(file, "{ not json");
  CHECK_THROWS_AS(slam::read_slam_baseline(file), ConfigError);
  CHECK_THROWS_WITH(slam::read_slam_baseline(dir.path() / "none.json"), Catch::Contains("none.json"));
}
