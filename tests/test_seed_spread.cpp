// The report's spread over seeds (reports/seed_spread.h): seed groups by
// name, the statistics on a hand-computed case, grouping of benchmark rows
// and SLAM folders.

#include <catch2/catch.hpp>
#include <cmath>

#include "reports/seed_spread.h"

using namespace firebot::report;

TEST_CASE("seed groups: a trailing -s<digits> and nothing else", "[report][spread]") {
  CHECK(seed_group("garage-hot-s12") == std::optional<std::string>("garage-hot"));
  CHECK(seed_group("tiny-s0") == std::optional<std::string>("tiny"));
  CHECK_FALSE(seed_group("garage-hot"));
  CHECK_FALSE(seed_group("garage-hot-s"));
  CHECK_FALSE(seed_group("garage-hot-s1x"));
  CHECK_FALSE(seed_group("-s3"));
  CHECK_FALSE(seed_group("garage-s3-hot"));
}

TEST_CASE("spread: mean, sample standard deviation, min and max by hand", "[report][spread]") {
  // 1, 2, 3, 4: mean 2.5, squares of the deviations 2.25 + 0.25 + 0.25 + 2.25 = 5, / (4 - 1).
  const Spread s = spread_of({4, 1, 3, 2});
  CHECK(s.n == 4);
  CHECK(s.mean == 2.5);
  CHECK(s.std == Approx(std::sqrt(5.0 / 3.0)));
  CHECK(s.min == 1);
  CHECK(s.max == 4);
  CHECK(spread_of({7}).std == 0);
  CHECK(spread_of({}).n == 0);
}

TEST_CASE("spread over benchmark rows: groups of two or more seeds per pipeline", "[report][spread]") {
  MergedRuns m;
  auto row = [](const char* dataset, const char* pipeline, double recall) {
    ResultRow r;
    r.dataset = dataset;
    r.pipeline = pipeline;
    r.recall = recall;
    r.keypoints = 100 * recall;
    return r;
  };
  m.rows = {row("hot-s1", "ORB", 0.8),  row("hot-s2", "ORB", 0.9),  row("hot-s1", "SIFT", 0.5),
            row("hot-s2", "SIFT", 0.7), row("cold-s1", "ORB", 0.4), row("tsc1", "ORB", 0.1)};
  const auto rows = bench_spread(m);
  REQUIRE(rows.size() == 2);  // cold has one seed, tsc1 none
  CHECK(rows[0].group == "hot");
  CHECK(rows[0].pipeline == "ORB");
  CHECK(rows[1].pipeline == "SIFT");
  const std::size_t recall = 2;
  REQUIRE(bench_metric_names()[recall] == "recall");
  CHECK(rows[0].metrics[recall].mean == Approx(0.85));
  CHECK(rows[0].metrics[recall].std == Approx(std::sqrt(2 * 0.05 * 0.05)));
  CHECK(rows[1].metrics[recall].min == 0.5);
  CHECK(rows[1].metrics[0].max == Approx(70));
  CHECK(rows[0].metrics[4].n == 0);  // no entropy recorded: no spread
  const Json j = spread_json(rows, {});
  CHECK(j["bench"][1]["metrics"]["recall"]["max"] == 0.7);
  CHECK(j["bench"][0]["metrics"]["entropy"].is_null());
}

TEST_CASE("spread over SLAM folders <config>/<dataset>-s<seed>", "[report][spread]") {
  auto run = [](const char* dir, double ate, double frames, double tracked) {
    SlamRun r;
    r.dir = dir;
    r.eval = {{"ate", {{"rmse", ate}}}, {"ate_percent_of_path", ate * 10}};
    r.slam = {{"totals", {{"frames", frames}, {"tracked", tracked}}}};
    return r;
  };
  const std::vector<SlamRun> runs = {run("sweep/slam/default/hot-s1", 0.2, 100, 100),
                                     run("sweep/slam/default/hot-s2/", 0.4, 100, 90),
                                     run("sweep/slam/orb/hot-s1", 0.3, 10, 10)};
  const auto rows = slam_spread(runs);
  REQUIRE(rows.size() == 1);
  CHECK(rows[0].group == "default/hot");
  CHECK(rows[0].metrics[0].mean == Approx(0.3));
  CHECK(rows[0].metrics[1].max == Approx(4.0));
  CHECK(rows[0].metrics[2].n == 0);  // no timing
  CHECK(rows[0].metrics[3].min == Approx(90));
}
