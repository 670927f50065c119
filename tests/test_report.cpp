#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "reports/report.h"
#include "reports/run_file.h"
#include "reports/scoring.h"
#include "reports/svg_plot.h"
#include "tests/tests_support.h"

using namespace firebot::report;
using Catch::Contains;
using firebot::testing::TempDir;
using firebot::testing::write_text;

namespace {

Json stat(double mean) { return {{"mean", mean}, {"std", 0.1 * mean}}; }

struct Numbers {
  double fps, keypoints, match_rate, matches, recall, correct, efficiency, entropy, entropy_counts;
};

// One result row as `firebot bench` writes it (reports/README.md).
Json result(const std::string& dataset, const std::string& pipeline, const std::string& extractor,
            const Json& descriptor, const Numbers& n, bool ground_truth) {
  Json metrics = {{"keypoints", stat(n.keypoints)},
                  {"keypoints_right", stat(n.keypoints)},
                  {"match_rate", stat(n.match_rate)},
                  {"matches", stat(n.matches)},
                  {"recall", stat(n.recall)},
                  {"correct_matches", stat(n.correct)},
                  {"efficiency", n.efficiency},
                  {"entropy", stat(n.entropy)},
                  {"entropy_counts", stat(n.entropy_counts)},
                  {"time_ms", stat(1000.0 / n.fps)},
                  {"fps", n.fps},
                  {"speed_ratio", 1.0},
                  {"true_precision", ground_truth ? stat(0.912) : Json(nullptr)},
                  {"inlier_precision", ground_truth ? stat(0.987) : Json(nullptr)},
                  {"wrong_inliers", ground_truth ? stat(4.5) : Json(nullptr)},
                  {"ground_truth_frames", ground_truth ? 10 : 0}};
  return {{"dataset", dataset},
          {"pipeline", pipeline},
          {"extractor", extractor},
          {"descriptor", descriptor},
          {"matcher", descriptor.is_null() ? "ncc" : "bruteforce"},
          {"frames", 10},
          {"frames_without_matches", 0},
          {"frames_below_ransac_minimum", 1},
          {"frames_without_inliers", 0},
          {"metrics", metrics}};
}

Json run_json(const std::vector<std::string>& datasets, const Json& results, bool under_load = false,
              bool completed = true) {
  Json ds = Json::array();
  for (const auto& name : datasets)
    ds.push_back({{"name", name},
                  {"path", "data/" + name},
                  {"heat_level", nullptr},
                  {"pairs_selected", 10},
                  {"pairs_used", 10},
                  {"frozen_skipped", 0},
                  {"ground_truth", name == "hot" ? "depth" : "none"}});
  return {{"schema", "firebot.bench/1"},
          {"created_utc", "2026-12-13T21:30:00Z"},
          {"completed", completed},
          {"error", completed ? Json(nullptr) : Json("stopped by the test")},
          {"environment",
           {{"cpu", "Test CPU"},
            {"cores", 2},
            {"compiler", "GCC 12.2.0"},
            {"opencv", "4.6.0"},
            {"git_commit", "unknown"},
            {"config_file", "configs/test.json"},
            {"config_sha256", "00"},
            {"jobs", under_load ? 2 : 1},
            {"timing_under_load", under_load},
            {"opencv_threads", 1}}},
          {"protocol", {{"ransac", {{"model", "fundamental"}, {"threshold_px", 3.0}}}, {"entropy_bins", {20, 16}}}},
          {"reference_pipeline", "ORB"},
          {"datasets", ds},
          {"results", results}};
}

// 2 datasets x 3 pipelines; the tracker has no descriptor and, on "hot"
// (the dataset with ground truth), null ground-truth metrics.
Json synthetic_run(bool under_load = false) {
  Json results = Json::array();
  results.push_back(result("cold", "ORB", "orb", "orb", {15.2, 1795, 0.4, 718, 0.8, 574, 0.32, 14.52, 8333}, false));
  results.push_back(
      result("cold", "SURF-BRIEF", "surf", "brief", {7.3, 1241, 0.51, 633, 0.837, 530, 0.427, 5.9, 3129}, false));
  results.push_back(result("cold", "Gradient (16-bit)", "gradient16", nullptr,
                           {44.0, 950, 0.9, 855, 0.9, 770, 0.81, 0.75, 579}, false));
  results.push_back(result("hot", "ORB", "orb", "orb", {16.0, 1682, 0.5, 841, 0.82, 690, 0.41, 19.0, 13290}, true));
  results.push_back(
      result("hot", "SURF-BRIEF", "surf", "brief", {7.7, 1177, 0.624, 735, 0.901, 662, 0.562, 6.56, 4341}, true));
  results.push_back(result("hot", "Gradient (16-bit)", "gradient16", nullptr,
                           {35.8, 1089, 0.926, 1008, 0.852, 859, 0.789, 0.93, 797}, false));
  return run_json({"cold", "hot"}, results, under_load);
}

RunFile write_run(const TempDir& dir, const std::string& name, const Json& json) {
  const auto path = dir.path() / name;
  write_text(path, json.dump(1));
  return load_run_file(path);
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + what.size())) ++n;
  return n;
}

// Tag balance: every element opened is closed, in order (void elements aside).
// Returns "" when balanced, else what went wrong. Attribute values and text are
// escaped by the report, so '<' and '>' only delimit tags.
std::string check_tag_balance(const std::string& html) {
  std::vector<std::string> open;
  for (std::size_t pos = html.find('<'); pos != std::string::npos; pos = html.find('<', pos + 1)) {
    const std::size_t end = html.find('>', pos);
    if (end == std::string::npos) return "unterminated tag at " + std::to_string(pos);
    const std::string tag = html.substr(pos + 1, end - pos - 1);
    if (tag.empty()) return "empty tag at " + std::to_string(pos);
    if (tag[0] == '!') continue;  // <!DOCTYPE html>
    const bool closing = tag[0] == '/';
    const std::string body = closing ? tag.substr(1) : tag;
    const std::string name = body.substr(0, body.find_first_of(" \t\n/"));
    if (closing) {
      if (open.empty() || open.back() != name)
        return "</" + name + "> closes <" + (open.empty() ? std::string("nothing") : open.back()) + ">";
      open.pop_back();
    } else if (tag.back() != '/' && name != "meta" && name != "br") {
      open.push_back(name);
    }
  }
  return open.empty() ? "" : "<" + open.back() + "> never closed";
}

}  // namespace

TEST_CASE("report: the tag-balance checker itself catches broken markup") {
  CHECK(check_tag_balance("<p><svg><rect></rect></svg></p>").empty());
  CHECK(check_tag_balance("<!DOCTYPE html><head><meta charset=\"utf-8\"/></head>").empty());
  CHECK_FALSE(check_tag_balance("<svg><rect></svg>").empty());
  CHECK_FALSE(check_tag_balance("<p><b></p></b>").empty());
  CHECK_FALSE(check_tag_balance("<svg>").empty());
}

TEST_CASE("report: ratings follow the score bands of table 14") {
  CHECK(rating_of(0.0) == Rating::Insufficient);
  CHECK(rating_of(5.49) == Rating::Insufficient);
  CHECK(rating_of(5.5) == Rating::Sufficient);
  CHECK(rating_of(6.49) == Rating::Sufficient);
  CHECK(rating_of(6.5) == Rating::Good);
  CHECK(rating_of(7.49) == Rating::Good);
  CHECK(rating_of(7.5) == Rating::VeryGood);
  CHECK(rating_of(8.49) == Rating::VeryGood);
  CHECK(rating_of(8.5) == Rating::High);
  CHECK(rating_of(9.99) == Rating::High);
  CHECK(rating_of(10.0) == Rating::Excellent);
  CHECK(std::string(rating_name(Rating::VeryGood)) == "Very good");
}

TEST_CASE("report: metric-to-score rules") {
  CHECK(proportional_score(600, 1200) == Approx(5.0));
  CHECK(proportional_score(0.427, 0.427) == 10.0);  // the best is exactly 10: Excellent
  CHECK(proportional_score(3, 0) == 0.0);           // nothing to compare with
  CHECK(inverse_score(4.0, 2.0) == Approx(5.0));    // twice the best entropy: half the score
  CHECK(inverse_score(0.75, 0.75) == 10.0);
  CHECK(inverse_score(0.0, 0.0) == 10.0);      // perfectly uniform
  CHECK(realtime_score(10.0) == Approx(5.0));  // half the 20 fps camera rate
  CHECK(realtime_score(44.0) == 10.0);         // capped
  CHECK(realtime_score(17.0) == Approx(8.5));
  CHECK(round_score(9.996) == 10.0);
}

TEST_CASE("report: ranking on a hand-computed case") {
  TempDir dir("firebot-report");
  Json results = Json::array();
  // keypoints, efficiency, entropy, fps chosen so the scores are round:
  //   A: kps 10, eff 5, dist 5, real-time 5    -> mean 6.25
  //   B: kps 5, eff 10, dist 10, real-time 10  -> mean 8.75 (tracker: not BoVW)
  //   C: kps 8, eff 2.5, dist 2.5, real-time 10 -> mean 5.75
  results.push_back(result("d", "A", "surf", "brief", {10, 1000, 0.5, 500, 0.8, 400, 0.4, 2.0, 800}, false));
  results.push_back(result("d", "B", "gradient16", nullptr, {40, 500, 0.9, 450, 0.9, 400, 0.8, 1.0, 400}, false));
  results.push_back(result("d", "C", "gftt", "orb", {20, 800, 0.25, 200, 0.8, 160, 0.2, 4.0, 640}, false));
  const RunFile run = write_run(dir, "run.json", run_json({"d"}, results));
  const MergedRuns merged = merge_runs({run});

  const auto ranked = rank_candidates(merged, 6);
  REQUIRE(ranked.size() == 3);
  CHECK(ranked[0].pipeline == "B");
  CHECK(ranked[1].pipeline == "A");
  CHECK(ranked[2].pipeline == "C");
  CHECK(ranked[0].mean == Approx(8.75));
  CHECK(ranked[1].mean == Approx(6.25));
  CHECK(ranked[2].mean == Approx(5.75));
  CHECK_FALSE(ranked[0].bovw);
  CHECK(ranked[1].bovw);
  CHECK(rating_of(ranked[1].keypoints) == Rating::Excellent);      // 10
  CHECK(rating_of(ranked[1].efficiency) == Rating::Insufficient);  // 5
  CHECK(rating_of(ranked[2].keypoints) == Rating::VeryGood);       // 8
  CHECK(rating_of(ranked[0].mean) == Rating::High);                // 8.75
  CHECK(rating_of(ranked[1].mean) == Rating::Sufficient);          // 6.25
  CHECK(rank_candidates(merged, 2).size() == 2);
}

TEST_CASE("report: scores average over datasets") {
  TempDir dir("firebot-report");
  Json results = Json::array();
  // X has the most keypoints on d1 (10) and 60 % of the best on d2 (6): 8, Very good.
  results.push_back(result("d1", "X", "orb", "orb", {20, 1000, 0.5, 500, 0.8, 400, 0.4, 2.0, 800}, false));
  results.push_back(result("d2", "X", "orb", "orb", {20, 600, 0.5, 300, 0.8, 240, 0.4, 2.0, 480}, false));
  results.push_back(result("d2", "Y", "gftt", "brief", {20, 1000, 0.5, 500, 0.8, 400, 0.4, 2.0, 800}, false));
  const MergedRuns merged = merge_runs({write_run(dir, "run.json", run_json({"d1", "d2"}, results))});
  const auto ranked = rank_candidates(merged, 6);
  const auto x = std::find_if(ranked.begin(), ranked.end(), [](const Candidate& c) { return c.pipeline == "X"; });
  REQUIRE(x != ranked.end());
  CHECK(x->datasets == 2);
  CHECK(x->keypoints == Approx(8.0));
  CHECK(rating_of(x->keypoints) == Rating::VeryGood);
}

TEST_CASE("report: writes Markdown and a well-formed self-contained HTML with one SVG per plot") {
  TempDir dir("firebot-report");
  const RunFile run = write_run(dir, "run.json", synthetic_run(/*under_load=*/true));
  const ReportFiles files = write_report({run}, dir.path() / "out");
  REQUIRE(std::filesystem::exists(files.html));
  REQUIRE(std::filesystem::exists(files.markdown));
  const std::string html = read_text(files.html);
  const std::string md = read_text(files.markdown);
  // FIREBOT_KEEP_REPORT=DIR keeps this report for a look in a browser
  // (scripts/render_report.sh DIR/report.html DIR/report.png).
  if (const char* keep = std::getenv("FIREBOT_KEEP_REPORT")) {
    std::filesystem::create_directories(keep);
    std::filesystem::copy_file(files.html, std::filesystem::path(keep) / "report.html",
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::copy_file(files.markdown, std::filesystem::path(keep) / "report.md",
                               std::filesystem::copy_options::overwrite_existing);
  }

  CHECK(html.rfind("<!DOCTYPE html>", 0) == 0);
  INFO("tag balance: " << check_tag_balance(html));
  CHECK(check_tag_balance(html).empty());
  // Plots: keypoints (1) + rates per dataset (2) + change cold vs hot (1) + entropy (1) + FPS (1).
  CHECK(count(html, "<svg ") == 6);
  CHECK(count(html, "</svg>") == 6);
  for (const char* id :
       {"fig-keypoints", "fig-rates-cold", "fig-rates-hot", "fig-change-cold-vs-hot", "fig-entropy", "fig-fps"})
    CHECK(count(html, std::string("id=\"") + id + "\"") == 1);
  // Self-contained: no scripts, no external resources (the SVG namespace is a name, not a fetch).
  CHECK(count(html, "<script") == 0);
  CHECK(count(html, "src=") == 0);
  CHECK(count(html, "href=\"http") == 0);

  // Table 10-12 columns and values: ORB on cold: 15.2 fps, 1795 keypoints, entropy 8333 (normalised 14.52).
  CHECK(count(html,
              "<th>Combination</th><th>FPS</th><th>Keypoints</th><th>Match rate</th><th>Total matches</th>"
              "<th>Recall</th><th>Correct matches</th><th>Efficiency</th><th>Entropy</th>") == 2);
  CHECK(count(html,
              "<td>ORB</td><td class=\"num\">15.2</td><td class=\"num\">1795</td><td class=\"num\">0.400</td>"
              "<td class=\"num\">718</td><td class=\"num\">0.800</td><td class=\"num\">574</td>"
              "<td class=\"num\">0.320</td><td class=\"num\">8333</td><td class=\"num\">14.52</td>") == 1);
  CHECK(count(md, "| ORB | 15.2 | 1795 | 0.400 | 718 | 0.800 | 574 | 0.320 | 8333 | 14.52 |") == 1);
  // Ground-truth columns only for "hot"; the tracker's are null there.
  CHECK(count(html, "<th>True precision</th>") == 1);
  CHECK(count(html, "<td class=\"num\">0.912</td><td class=\"num\">0.987</td><td class=\"num\">4.5</td>") == 2);
  CHECK(count(md, "| 0.789 | 797 | 0.93 | - | - | - |") == 1);
  CHECK(count(html, "none (tracker)") == 2);

  // Change in match rate of ORB on cold relative to hot: (0.4 - 0.5) / 0.5 = -20.0 %.
  CHECK(count(html, ">-20.0%</text>") == 1);
  CHECK(count(md, "| ORB | -20.0% |") == 1);
  // The ranking, its rule and the environment are shown; the load warning too.
  CHECK(count(html, "10 x FPS / 20") == 1);
  CHECK(count(md, "| 1 | Gradient (16-bit) |") == 2);  // top 6 and the table of all combinations
  CHECK(count(html, "Test CPU") == 1);
  CHECK(count(html, "timings were taken under load") == 1);
  CHECK(count(html, "did not complete") == 0);
}

TEST_CASE("report: merged run files, the later one wins and the report says so") {
  TempDir dir("firebot-report");
  Json first = synthetic_run();
  Json second = run_json({"hot", "warm"}, Json::array(), false, /*completed=*/false);
  second["results"].push_back(
      result("hot", "ORB", "orb", "orb", {99.9, 1682, 0.5, 841, 0.82, 690, 0.41, 19.0, 13290}, true));
  second["results"].push_back(
      result("warm", "ORB", "orb", "orb", {15.5, 1700, 0.45, 765, 0.81, 620, 0.36, 17.0, 10540}, false));
  const RunFile a = write_run(dir, "a.json", first);
  const RunFile b = write_run(dir, "b.json", second);

  const MergedRuns merged = merge_runs({a, b});
  CHECK(merged.datasets == std::vector<std::string>{"cold", "hot", "warm"});
  CHECK(merged.rows.size() == 7);
  REQUIRE(find_row(merged, "hot", "ORB"));
  CHECK(find_row(merged, "hot", "ORB")->fps == 99.9);
  REQUIRE(merged.overrides.size() == 1);
  CHECK_THAT(merged.overrides[0], Contains("hot x ORB") && Contains("b.json replaces") && Contains("a.json"));

  const std::string html = read_text(write_report({a, b}, dir.path() / "out").html);
  CHECK(check_tag_balance(html).empty());
  CHECK(count(html, "<td class=\"num\">99.9</td>") == 1);
  CHECK(count(html, "b.json replaces") == 1);
  CHECK(count(html, "did not complete (stopped by the test)") == 1);
  CHECK(count(html, "<svg ") == 1 + 3 + 2 + 1 + 1);  // three datasets: two consecutive pairs
}

TEST_CASE("report: bad run files give a DataError naming the file and the field") {
  TempDir dir("firebot-report");
  const auto bad = [&](const std::string& name, const std::string& text) {
    write_text(dir.path() / name, text);
    return (dir.path() / name);
  };
  const auto message_of = [](const std::filesystem::path& path) -> std::string {
    try {
      load_run_file(path);
    } catch (const firebot::DataError& e) {
      CHECK(e.path() == path);
      return e.what();
    }
    return "no error";
  };

  CHECK_THAT(message_of(dir.path() / "missing.json"), Contains("missing.json") && Contains("not found"));
  CHECK_THAT(message_of(bad("text.json", "this is not json")), Contains("text.json") && Contains("not valid JSON"));

  Json j = synthetic_run();
  j.erase("schema");
  CHECK_THAT(message_of(bad("noschema.json", j.dump())), Contains("noschema.json") && Contains("schema: missing"));
  j["schema"] = "firebot.bench/0";
  CHECK_THAT(message_of(bad("oldschema.json", j.dump())), Contains("schema") && Contains("firebot.bench/0"));

  j = synthetic_run();
  j["results"][1]["metrics"].erase("recall");
  CHECK_THAT(message_of(bad("norecall.json", j.dump())),
             Contains("norecall.json") && Contains("results[1].metrics.recall: missing"));
  j = synthetic_run();
  j["results"][0]["metrics"]["efficiency"] = "high";
  CHECK_THAT(message_of(bad("type.json", j.dump())),
             Contains("results[0].metrics.efficiency: expected a number, found string"));
  j = synthetic_run();
  j["results"][2].erase("descriptor");
  CHECK_THAT(message_of(bad("nodesc.json", j.dump())), Contains("results[2].descriptor: missing"));
  j = synthetic_run();
  j["results"][3]["dataset"] = "garage";
  CHECK_THAT(message_of(bad("unknown.json", j.dump())), Contains("results[3].dataset") && Contains("garage"));
  j = synthetic_run();
  j["environment"].erase("timing_under_load");
  CHECK_THAT(message_of(bad("noload.json", j.dump())), Contains("environment.timing_under_load: missing"));
  CHECK_THAT(message_of(bad("array.json", "[1, 2]")), Contains("expected an object"));

  CHECK_THROWS_AS(write_report({}, dir.path() / "out"), firebot::ConfigError);
}

TEST_CASE("report: SVG bar chart draws negative values, missing values and escapes names") {
  BarChart chart;
  chart.id = "t";
  chart.title = "A <b> & c";
  chart.y_label = "Value";
  chart.groups = {"g1", "g2"};
  chart.series = {{"s<1>", {2.0, -1.0}}, {"s2", {std::nullopt, 3.5}}};
  chart.decimals = 1;
  const std::string svg = bar_chart_svg(chart);
  CHECK(check_tag_balance(svg).empty());
  CHECK(count(svg, "<rect ") == 1 + 2 + 3);  // background, legend swatches, bars (one value missing)
  CHECK(count(svg, ">-1.0</text>") == 1);
  CHECK(count(svg, ">n/a</text>") == 1);
  CHECK(count(svg, "A &lt;b&gt; &amp; c") == 2);  // <title> and the heading
  CHECK(count(svg, "s&lt;1&gt;") >= 1);
  CHECK(bar_chart_markdown(chart) == "| Group | s<1> | s2 |\n|---|---:|---:|\n| g1 | 2.0 | - |\n| g2 | -1.0 | 3.5 |\n");
  CHECK(format_number(-0.0001, 2) == "0.00");
}

namespace {

// A SLAM output folder as `firebot slam` + `firebot eval-map` leave it
// (slam/slam_outputs.h, slam/evaluation.h, slam/map_evaluation.h), by hand.
Json slam_json(bool completed, bool with_timing) {
  Json j = {{"schema", "firebot.slam-run/1"},
            {"completed", completed},
            {"interrupted_by_signal", 0},
            {"error", completed ? Json() : Json("stopped by the test")},
            {"dataset", {{"path", "data/garage-hot-120"}, {"pairs", 120}}},
            {"mode", {{"deterministic", !with_timing}, {"realtime", false}, {"threads", with_timing ? 3 : 1}}},
            {"config", {{"pipeline", {{"name", with_timing ? "SURF-BRIEF" : "ORB"}}}}},
            {"totals",
             {{"frames", 120}, {"tracked", 110}, {"frozen", 6}, {"lost", 4}, {"not_initialised", 0}, {"relocalised", 1},
              {"dropped", 0}, {"maps", 2}, {"keyframes", 15}, {"map_points", 4321}, {"map_points_filtered", 3000}}},
            {"frames", Json::array()}};
  const Json timing = {{"median_ms_per_frame", 48.3},
                       {"mean_ms_per_frame", 51.5},
                       {"p90_ms_per_frame", 70.0},
                       {"max_ms_per_frame", 120.0},
                       {"median_stage_ms", {{"prepare", 3.2}, {"frontend", 30.4}, {"tracking", 12.1}}},
                       {"peak_rss_bytes", 268435456}};
  if (with_timing) j["timing"] = timing;
  return j;
}

Json eval_json() {
  const auto stats = [](double rmse) { return Json{{"rmse", rmse}, {"mean", rmse}, {"median", rmse}, {"max", rmse}}; };
  return {{"schema", "firebot.eval/1"},
          {"alignment", {{"type", "se3"}}},
          {"associated", 110},
          {"path_length_m", 25.5},
          {"ate", {{"rmse", 0.123}, {"mean", 0.11}, {"median", 0.1}, {"max", 0.3}, {"std", 0.05}}},
          {"ate_percent_of_path", 0.482},
          {"rpe",
           {{"1m", {{"pairs", 90}, {"translation_m", stats(0.045)}, {"rotation_deg", stats(0.8)}}},
            {"1s", {{"pairs", 100}, {"translation_m", stats(0.032)}, {"rotation_deg", stats(0.51)}}}}}};
}

Json eval_map_json() {
  return {{"schema", "firebot.eval_map/1"},
          {"alignment", {{"type", "se3"}, {"from", "positions"}}},
          {"points", 4321},
          {"outside_room", 12},
          {"distance_m", {{"median", 0.062}, {"p90", 0.2}, {"mean", 0.09}, {"rmse", 0.12}, {"max", 1.5}}},
          {"within_5cm", 0.4},
          {"within_10cm", 0.65},
          {"within_25cm", 0.9}};
}

constexpr const char* kEvalSvg =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" "
    "height=\"100\"><polyline points=\"0,0 10,10\" fill=\"none\" stroke=\"#000\"/><text x=\"5\" y=\"50\">ground "
    "truth &amp; estimate</text></svg>\n";

// The first run: everything; the second: deterministic (timing.json), stopped, no evaluation.
void write_slam_outputs(const std::filesystem::path& full, const std::filesystem::path& bare) {
  write_text(full / "slam.json", slam_json(true, true).dump(1));
  write_text(full / "eval.json", eval_json().dump(1));
  write_text(full / "eval_map.json", eval_map_json().dump(1));
  write_text(full / "eval.svg", kEvalSvg);
  write_text(bare / "slam.json", slam_json(false, false).dump(1));
  write_text(bare / "timing.json", Json{{"median_ms_per_frame", 61.0}, {"mean_ms_per_frame", 66.0}}.dump(1));
}

}  // namespace

TEST_CASE("report: SLAM outputs add a section with the trajectory plot, accuracy, map and timing tables") {
  TempDir dir("firebot-report");
  const auto full = dir.path() / "slam-full", bare = dir.path() / "slam-bare";
  write_slam_outputs(full, bare);
  CHECK(is_slam_output(full));
  CHECK(is_slam_output(bare / "slam.json"));
  CHECK_FALSE(is_slam_output(dir.path()));
  const RunFile run = write_run(dir, "run.json", synthetic_run());
  CHECK_FALSE(is_slam_output(run.path));

  const std::vector<SlamRun> slam = {load_slam_run(full), load_slam_run(bare / "slam.json")};
  CHECK(slam[0].eval.is_object());
  CHECK(slam[1].eval.is_null());
  CHECK(slam[1].dir == bare);
  CHECK(slam[1].timing.at("median_ms_per_frame") == 61.0);  // from timing.json

  const ReportFiles files = write_report({run}, slam, dir.path() / "out");
  const std::string html = read_text(files.html);
  const std::string md = read_text(files.markdown);
  if (const char* keep = std::getenv("FIREBOT_KEEP_REPORT")) {
    std::filesystem::create_directories(keep);
    for (const auto& f : {files.html, files.markdown, dir.path() / "out" / "slam-1-trajectory.svg"})
      std::filesystem::copy_file(f, std::filesystem::path(keep) / ("slam-" + f.filename().string()),
                                 std::filesystem::copy_options::overwrite_existing);
  }
  INFO("tag balance: " << check_tag_balance(html));
  CHECK(check_tag_balance(html).empty());
  // The benchmark's 6 plots and the one trajectory, inline; no prolog, no script.
  CHECK(count(html, "<svg ") == 7);
  CHECK(count(html, "id=\"fig-slam-trajectory-1\"") == 1);
  CHECK(count(html, "<?xml") == 0);
  CHECK(count(html, "<script") == 0);
  CHECK(count(html, "ground truth &amp; estimate") == 1);
  CHECK(count(html, "<a href=\"#slam\">SLAM runs</a>") == 1);
  // The section sits before the runs' environment.
  CHECK(html.find("id=\"slam\"") < html.find("id=\"runs\""));
  // Markdown: the plot as a copied file.
  CHECK(count(md, "](slam-1-trajectory.svg)") == 1);
  CHECK(read_text(dir.path() / "out" / "slam-1-trajectory.svg").rfind("<svg ", 0) == 0);
  CHECK_FALSE(std::filesystem::exists(dir.path() / "out" / "slam-2-trajectory.svg"));
  CHECK(count(md, "No eval.svg in " + bare.string()) == 1);

  // Frames, maps, points.
  CHECK(count(md, "| SURF-BRIEF | data/garage-hot-120 | 120 | 110 | 1 | 6 | 4 | 0 | 2 | 15 | 4321 | 3000 |") == 1);
  // ATE and RPE (deltas in eval.json's key order).
  CHECK(count(md, "| Run | Alignment | Associated | Path [m] | ATE RMSE [m] | ATE [% of path] | ATE median [m] | "
                  "ATE max [m] | RPE 1m translation RMSE [m] | RPE 1m rotation RMSE [deg] | RPE 1s translation "
                  "RMSE [m] | RPE 1s rotation RMSE [deg] |") == 1);
  CHECK(count(md, "| se3 | 110 | 25.5 | 0.123 | 0.48 | 0.100 | 0.300 | 0.045 | 0.80 | 0.032 | 0.51 |") == 1);
  CHECK(count(md, "| no eval.json | - | - | - | - | - | - | - | - | - | - |") == 1);
  // Map accuracy.
  CHECK(count(md, "| positions | 4321 | 0.062 | 0.200 | 0.090 | 40.0% | 65.0% | 90.0% | 12 |") == 1);
  CHECK(count(md, "| no eval_map.json | - | - | - | - | - | - | - | - |") == 1);
  // Time per frame: stage medians, peak RSS in MiB; timing.json of the deterministic run.
  CHECK(count(md, "| prepare median [ms] | frontend median [ms] | tracking median [ms] | Peak RSS [MiB] |") == 1);
  CHECK(count(md, "| threaded | 48.3 | 51.5 | 70.0 | 120.0 | 3.2 | 30.4 | 12.1 | 256 |") == 1);
  CHECK(count(md, "| deterministic | 61.0 | 66.0 | - | - | - | - | - | - |") == 1);
  CHECK(count(html, "did not complete (stopped by the test)") == 1);

  // SLAM outputs alone: the SLAM section only.
  const ReportFiles alone = write_report({}, {slam[0]}, dir.path() / "alone");
  const std::string alone_html = read_text(alone.html);
  CHECK(check_tag_balance(alone_html).empty());
  CHECK(count(alone_html, "<svg ") == 1);
  CHECK(count(alone_html, "id=\"runs\"") == 0);
  CHECK(count(alone_html, "1 SLAM output folder(s)") == 1);
}

TEST_CASE("report: without SLAM outputs the report is the benchmark report") {
  TempDir dir("firebot-report");
  const RunFile run = write_run(dir, "run.json", synthetic_run());
  const ReportFiles a = write_report({run}, dir.path() / "a");
  const ReportFiles b = write_report({run}, {}, dir.path() / "b");
  CHECK(read_text(a.html) == read_text(b.html));
  CHECK(read_text(a.markdown) == read_text(b.markdown));
  CHECK(count(read_text(a.html), "SLAM") == 0);
  CHECK_THROWS_AS(write_report({}, {}, dir.path() / "c"), firebot::ConfigError);
}

TEST_CASE("report: bad SLAM outputs give a DataError naming the file and the field") {
  TempDir dir("firebot-report");
  const auto message_of = [](const std::filesystem::path& path) -> std::string {
    try {
      load_slam_run(path);
    } catch (const firebot::DataError& e) {
      return e.what();
    }
    return "no error";
  };
  CHECK_THAT(message_of(dir.path() / "none"), Contains("slam.json") && Contains("not found"));
  write_text(dir.path() / "text" / "slam.json", "not json");
  CHECK_THAT(message_of(dir.path() / "text"), Contains("slam.json") && Contains("not valid JSON"));
  Json j = slam_json(true, true);
  j["schema"] = "firebot.bench/1";
  write_text(dir.path() / "schema" / "slam.json", j.dump());
  CHECK_THAT(message_of(dir.path() / "schema"), Contains("schema") && Contains("firebot.slam-run/1"));
  j = slam_json(true, true);
  j["totals"].erase("tracked");
  write_text(dir.path() / "field" / "slam.json", j.dump());
  CHECK_THAT(message_of(dir.path() / "field"), Contains("totals.tracked: missing"));
  write_text(dir.path() / "eval" / "slam.json", slam_json(true, true).dump());
  write_text(dir.path() / "eval" / "eval.json", "{");
  CHECK_THAT(message_of(dir.path() / "eval"), Contains("eval.json") && Contains("not valid JSON"));
}
