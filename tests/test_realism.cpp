// The realism comparison (reports/realism.h, reports/thesis_tables.h,
// reports/realism_document.h): the shipped thesis tables, then hand-made run
// files built from the thesis's own numbers with known perturbations, so
// every count and trend has a known answer.

#include <catch2/catch.hpp>

#include <functional>

#include "core/error.h"
#include "reports/realism.h"
#include "reports/realism_document.h"
#include "reports/thesis_tables.h"
#include "tests/tests_support.h"

using namespace firebot::report;
using Catch::Contains;
using firebot::DataError;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

const std::filesystem::path kThesisFile = std::filesystem::path(FIREBOT_SOURCE_DIR) / "reports" / "thesis_tables.json";

Json stat(double mean) { return {{"mean", mean}, {"std", 0.0}}; }

// A result row as `firebot bench` writes it, with the given rates.
Json result(const std::string& dataset, const ThesisRow& row, const Rates& r) {
  const bool tracker = row.pipeline.rfind("Gradient", 0) == 0;
  return {{"dataset", dataset},
          {"pipeline", row.pipeline},
          {"extractor", "x"},
          {"descriptor", tracker ? Json(nullptr) : Json("d")},
          {"matcher", tracker ? "ncc" : "bruteforce"},
          {"metrics",
           {{"keypoints", stat(r.keypoints)},
            {"match_rate", stat(r.match_rate)},
            {"matches", stat(r.keypoints * r.match_rate)},
            {"recall", stat(r.recall)},
            {"correct_matches", stat(r.keypoints * r.match_rate * r.recall)},
            {"efficiency", r.efficiency},
            {"fps", 10.0}}}};
}

// Changes the rates of one dataset x pipeline before it is written.
using Perturb = std::function<void(const std::string& heat, const std::string& pipeline, Rates& rates)>;

// One run: per heat level a dataset holding every classical row of the
// thesis table at the thesis's numbers, as perturbed; plus a dataset no heat
// level can be found for.
RunFile run_from_thesis(const ThesisTables& thesis, const Perturb& perturb) {
  Json datasets = Json::array(), results = Json::array();
  const std::vector<std::pair<std::string, Json>> names = {
      {"garage-cold-60", "cold"}, {"garage-warm-60", nullptr}, {"sim-h", "hot"}};  // warm: from the name
  for (const auto& [name, heat] : names) {
    datasets.push_back({{"name", name}, {"heat_level", heat}});
    const std::string level = heat.is_string() ? heat.get<std::string>() : "warm";
    for (const ThesisRow& row : thesis.for_heat(level)->rows) {
      if (row.cnn) continue;
      Rates r{row.keypoints, row.match_rate, row.recall, row.efficiency};
      perturb(level, row.pipeline, r);
      results.push_back(result(name, row, r));
    }
  }
  datasets.push_back({{"name", "mystery"}, {"heat_level", nullptr}});
  results.push_back(result("garage-cold-60", ThesisRow{"ORB-EPIPOLAR", "", false}, Rates{1000, 0.5, 0.9, 0.45}));
  RunFile run{"hand-made.json",
              {{"schema", kRunSchema},
               {"completed", true},
               {"environment", {{"timing_under_load", false}}},
               {"protocol", Json::object()},
               {"datasets", datasets},
               {"results", results}}};
  validate_run(run);
  return run;
}

const TrendCheck& trend(const RealismComparison& c, const std::string& starts_with) {
  for (const auto& t : c.trends)
    if (t.name.rfind(starts_with, 0) == 0) return t;
  FAIL("no trend check starting with " << starts_with);
  throw std::logic_error("unreachable");
}

}  // namespace

TEST_CASE("the shipped thesis tables hold tables 10-12 with every row", "[realism]") {
  const ThesisTables thesis = load_thesis_tables(kThesisFile);
  REQUIRE(thesis.tables.size() == 3);
  CHECK(thesis.for_heat("cold")->table == 10);
  CHECK(thesis.for_heat("warm")->table == 11);
  CHECK(thesis.for_heat("hot")->table == 12);
  CHECK(thesis.for_heat("cold")->rows.size() == 22);  // ORB-SURF and Harris-Laplace-BRIEF only in table 10
  CHECK(thesis.for_heat("warm")->rows.size() == 20);
  CHECK(thesis.for_heat("hot")->rows.size() == 20);
  for (const auto& table : thesis.tables) {
    std::size_t cnn = 0;
    for (const auto& row : table.rows) cnn += row.cnn;
    CHECK(cnn == 2);
    REQUIRE(table.find("SURF-CNN-256"));
    CHECK(table.find("SURF-CNN-256")->cnn);
    CHECK(table.find("SURF-CNN-256")->thesis_name == "SURF-CNN (64, 256)");
  }
  // Spot checks against the printed tables.
  CHECK(thesis.for_heat("cold")->find("SIFT")->keypoints == 580);
  CHECK(thesis.for_heat("warm")->find("FAST-BRIEF")->keypoints == 923);
  CHECK(thesis.for_heat("hot")->find("SURF-BRIEF")->efficiency == Approx(0.562));
  CHECK(thesis.for_heat("hot")->find("Gradient-based (16-bit)")->match_rate == Approx(0.926));
  CHECK(thesis.for_heat("cold")->find("GFTT-SURF")->recall == Approx(0.057));
}

TEST_CASE("a broken thesis tables file is named with the field", "[realism][errors]") {
  TempDir dir;
  const auto file = dir.path() / "tables.json";
  write_text(file, R"({"schema": "firebot.thesis-tables/1", "tables": [{"table": 10, "dataset": "TSC1",
                       "heat_level": "cold", "rows": [{"pipeline": "SIFT", "thesis_name": "SIFT", "cnn": false}]}]})");
  CHECK_THROWS_WITH(load_thesis_tables(file), Contains("tables.json") && Contains("tables[0].rows[0].fps: missing"));
  CHECK_THROWS_AS(load_thesis_tables(dir.path() / "none.json"), DataError);
}

TEST_CASE("runs at the thesis's numbers match every row and every trend", "[realism]") {
  const ThesisTables thesis = load_thesis_tables(kThesisFile);
  const auto merged = merge_runs({run_from_thesis(thesis, [](const std::string&, const std::string&, Rates&) {})});
  const RealismComparison c = compare_with_thesis(merged, thesis);
  REQUIRE(c.datasets.size() == 3);
  CHECK(c.datasets[0].heat_level == "cold");
  CHECK(c.datasets[1].heat_level == "warm");  // from the name
  CHECK(c.datasets[1].table == 11);
  CHECK(c.datasets[0].rows.size() == 20);
  CHECK(c.datasets[0].rates_within == 20);
  CHECK(c.datasets[0].keypoints_within == 20);
  CHECK(c.datasets[0].thesis_not_run == std::vector<std::string>{"SURF-CNN-256 (CNN)", "ORB-CNN-256 (CNN)"});
  CHECK(c.datasets[0].not_in_thesis == std::vector<std::string>{"ORB-EPIPOLAR"});
  REQUIRE(c.skipped.size() == 1);
  CHECK_THAT(c.skipped[0], Contains("mystery"));
  REQUIRE(c.trends.size() == 4);
  for (const auto& t : c.trends) {
    INFO(t.name << ": " << t.thesis_values << " / " << t.our_values);
    CHECK(t.thesis == std::optional<bool>(true));
    CHECK(t.ours == std::optional<bool>(true));
    CHECK(t.thesis_values == t.our_values);
  }
  CHECK(trend(c, "SIFT").our_values == "580, 521, 479");
  CHECK(trend(c, "SURF-BRIEF").our_values == "cold 1st of 18; warm 1st of 16; hot 1st of 16");
}

TEST_CASE("perturbed rows and broken trends are counted", "[realism]") {
  const ThesisTables thesis = load_thesis_tables(kThesisFile);
  const auto merged = merge_runs({run_from_thesis(thesis, [](const std::string& heat, const std::string& p, Rates& r) {
    if (heat == "cold" && p == "SIFT") r.recall += 0.06;                       // rates out
    if (heat == "cold" && p == "ORB") r.match_rate -= 0.05;                    // at the tolerance: within
    if (heat == "cold" && p == "FAST-BRIEF") r.keypoints *= 1.36;              // keypoints out
    if (heat == "cold" && p == "GFTT-BRIEF") r.keypoints *= 0.66;              // -34 %: within
    if (heat == "cold" && p == "GFTT-ORB") r.keypoints *= 0.64;                // keypoints out
    if (heat == "hot" && p == "SIFT") r.keypoints = 600;                       // SIFT no longer falls
    if (heat == "hot" && p == "SURF-BRIEF") r.efficiency = 0.40;               // below 4 others
    if (heat == "warm" && p == "Gradient-based (16-bit)") r.efficiency = 0.6;  // below the 8-bit 0.688
  })});
  const RealismComparison c = compare_with_thesis(merged, thesis);
  REQUIRE(c.datasets.size() == 3);
  CHECK(c.datasets[0].rates_within == 19);
  CHECK(c.datasets[0].keypoints_within == 18);
  CHECK(c.datasets[1].rates_within == 18);
  CHECK(c.datasets[1].keypoints_within == 18);
  CHECK(trend(c, "SIFT").thesis == std::optional<bool>(true));
  CHECK(trend(c, "SIFT").ours == std::optional<bool>(false));
  CHECK(trend(c, "SIFT").our_values == "580, 521, 600");
  CHECK(trend(c, "FAST").ours == std::optional<bool>(true));  // 1.36 x 1789 still falls
  CHECK(trend(c, "SURF-BRIEF").ours == std::optional<bool>(false));
  CHECK_THAT(trend(c, "SURF-BRIEF").our_values, Contains("hot 11th of 16"));
  CHECK(trend(c, "Gradient").ours == std::optional<bool>(false));
  CHECK_THAT(trend(c, "Gradient").our_values, Contains("warm 0.600 vs 0.688"));
  CHECK(trend(c, "Gradient").thesis == std::optional<bool>(true));

  const RealismInputs inputs{{"hand-made.json"}, kThesisFile, {}};
  const std::string md = realism_markdown(c, inputs);
  CHECK_THAT(md, Contains("## garage-cold-60: cold, thesis table 10 (TSC1)"));
  CHECK_THAT(md, Contains("rows with recall and match rate within ±0.05: 19 of 20"));
  CHECK_THAT(md, Contains("keypoints within ±35 %: 18 of 20"));
  CHECK_THAT(md, Contains("| FAST-BRIEF | 2433 | 1789 | +36 % |"));
  const Json j = realism_json(c, inputs);
  CHECK(j["schema"] == "firebot.realism/1");
  CHECK(j["datasets"][0]["rates_within"] == 19);
  CHECK(j["datasets"][0]["compared"] == 20);
  CHECK(j["trends"][0]["ours"] == false);
}

TEST_CASE("a missing heat level leaves the keypoint trends undecided", "[realism]") {
  const ThesisTables thesis = load_thesis_tables(kThesisFile);
  RunFile run = run_from_thesis(thesis, [](const std::string&, const std::string&, Rates&) {});
  Json kept = Json::array();
  for (const Json& r : run.json["results"])
    if (r["dataset"] == "sim-h") kept.push_back(r);
  run.json["results"] = kept;
  run.json["datasets"] = Json::array({{{"name", "sim-h"}, {"heat_level", "hot"}}});
  const RealismComparison c = compare_with_thesis(merge_runs({run}), thesis);
  CHECK(trend(c, "SIFT").thesis == std::optional<bool>(true));
  CHECK_FALSE(trend(c, "SIFT").ours.has_value());
  CHECK(trend(c, "SURF-BRIEF").ours == std::optional<bool>(true));  // decided on the hot dataset alone
  CHECK(trend(c, "SURF-BRIEF").our_values == "hot 1st of 16");
}

TEST_CASE("image statistics files are checked and tabulated", "[realism]") {
  TempDir dir;
  const auto good = dir.path() / "stats.json";
  write_text(good, R"({"schema": "firebot.image-stats/1", "method": {}, "sequences": [{"dataset": "garage-hot-60",
    "camera": "left", "frames": 6, "stats": {"spectrum_slope": {"n": 6, "mean": -2.1, "std": 0.05},
    "temporal_noise_raw": {"n": 0, "mean": null, "std": null}}}]})");
  const auto bad = dir.path() / "bad.json";
  write_text(bad, R"({"schema": "firebot.bench/1", "sequences": []})");
  CHECK_THROWS_WITH(load_image_stats(bad), Contains("bad.json") && Contains("firebot.image-stats/1"));
  const RealismInputs inputs{{}, kThesisFile, {load_image_stats(good)}};
  const std::string md = realism_markdown(RealismComparison{}, inputs);
  CHECK_THAT(md, Contains("| garage-hot-60 | left | 6 | -2.10 ± 0.05 | - |"));
  CHECK(realism_json(RealismComparison{}, inputs)["image_stats"].size() == 1);
}
