#include "reports/report.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <set>
#include <sstream>
#include <string>

#include "core/error.h"
#include "reports/seed_spread.h"
#include "reports/json_path.h"
#include "reports/scoring.h"
#include "reports/svg_plot.h"
#include "slam/point_cloud.h"  // write_file_atomically

namespace firebot::report {
namespace {

// The report is built once as a list of blocks, then rendered to HTML and to
// Markdown, so both files always hold the same tables and numbers.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<bool> bold;        // per row: the top candidates, as in the thesis tables
  std::size_t text_columns = 1;  // the first columns are text (left-aligned), the rest numbers
};

struct Block {
  enum class Kind { Heading, Paragraph, Note, List, Table, Chart, Code, Svg };
  Kind kind = Kind::Paragraph;
  int level = 2;   // headings
  std::string id;  // heading anchor
  std::string text;
  std::vector<std::string> items;
  Table table;
  BarChart chart;
  std::string svg;   // Svg: one <svg> element, inline in the HTML ...
  std::string file;  // ... and written beside report.md under this name
};

using Document = std::vector<Block>;

Block heading(int level, std::string id, std::string text) {
  Block b;
  b.kind = Block::Kind::Heading;
  b.level = level;
  b.id = std::move(id);
  b.text = std::move(text);
  return b;
}
Block text_block(Block::Kind kind, std::string text) {
  Block b;
  b.kind = kind;
  b.text = std::move(text);
  return b;
}
Block list_block(std::vector<std::string> items) {
  Block b;
  b.kind = Block::Kind::List;
  b.items = std::move(items);
  return b;
}
Block table_block(Table table) {
  Block b;
  b.kind = Block::Kind::Table;
  b.table = std::move(table);
  return b;
}
Block chart_block(BarChart chart) {
  Block b;
  b.kind = Block::Kind::Chart;
  b.chart = std::move(chart);
  return b;
}

// A name usable as an HTML id: letters and digits, the rest as '-'.
std::string slug(const std::string& text) {
  std::string out;
  for (char c : text) {
    const bool alnum = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (alnum)
      out += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
    else if (!out.empty() && out.back() != '-')
      out += '-';
  }
  while (!out.empty() && out.back() == '-') out.pop_back();
  return out.empty() ? "x" : out;
}

// A JSON value for a reader: strings bare, fractions at 4 significant digits.
std::string json_text(const Json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (value.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", value.get<double>());
    return buf;
  }
  return value.dump();
}

std::vector<const ResultRow*> rows_of(const MergedRuns& m, const std::string& dataset) {
  std::vector<const ResultRow*> rows;
  for (const std::string& pipeline : m.pipelines)
    if (const ResultRow* row = find_row(m, dataset, pipeline)) rows.push_back(row);
  return rows;
}

// ---- views -----------------------------------------------------------------

// Tables 10-12, plus the normalised entropy and the ground-truth columns that
// any row of the dataset has.
Table results_table(const MergedRuns& m, const std::string& dataset, const std::set<std::string>& top) {
  const auto rows = rows_of(m, dataset);
  const auto any = [&](std::optional<double> ResultRow::*field) {
    return std::any_of(rows.begin(), rows.end(), [&](const ResultRow* r) { return (r->*field).has_value(); });
  };
  const bool tp = any(&ResultRow::true_precision), ip = any(&ResultRow::inlier_precision),
             wi = any(&ResultRow::wrong_inliers);
  Table t;
  t.header = {"Combination",     "FPS",        "Keypoints", "Match rate",          "Total matches", "Recall",
              "Correct matches", "Efficiency", "Entropy",   "Entropy (normalised)"};
  if (tp) t.header.push_back("True precision");
  if (ip) t.header.push_back("Inlier precision");
  if (wi) t.header.push_back("Wrong inliers");
  for (const ResultRow* r : rows) {
    std::vector<std::string> cells = {r->pipeline,
                                      format_number(r->fps, 1),
                                      format_number(r->keypoints, 0),
                                      format_number(r->match_rate, 3),
                                      format_number(r->matches, 0),
                                      format_number(r->recall, 3),
                                      format_number(r->correct_matches, 0),
                                      format_number(r->efficiency, 3),
                                      format_number(r->entropy_counts, 0),
                                      format_number(r->entropy, 2)};
    if (tp) cells.push_back(format_number(r->true_precision, 3));
    if (ip) cells.push_back(format_number(r->inlier_precision, 3));
    if (wi) cells.push_back(format_number(r->wrong_inliers, 1));
    t.rows.push_back(std::move(cells));
    t.bold.push_back(top.count(r->pipeline) > 0);
  }
  return t;
}

// How each mean came about: frames counted, frames that needed special
// handling, speed relative to the reference pipeline, and the source file.
Table frames_table(const MergedRuns& m, const std::vector<RunFile>& runs, const std::string& dataset) {
  Table t;
  t.header = {"Combination", "Extractor",       "Descriptor",           "Matcher",         "Run file",
              "Frames",      "Without matches", "Below RANSAC minimum", "Without inliers", "Speed ratio"};
  t.text_columns = 5;
  for (const ResultRow* r : rows_of(m, dataset)) {
    t.rows.push_back({r->pipeline, r->extractor, r->descriptor.value_or("none (tracker)"),
                      r->matcher.empty() ? "-" : r->matcher, runs[r->run].path.filename().string(),
                      format_number(r->frames, 0), format_number(r->frames_without_matches, 0),
                      format_number(r->frames_below_ransac_minimum, 0), format_number(r->frames_without_inliers, 0),
                      format_number(r->speed_ratio, 2)});
    t.bold.push_back(false);
  }
  return t;
}

// The dataset's entry of the run file in words: the schema's fields in its
// order, then any others.
std::string dataset_summary(const Json& info) {
  static const std::vector<std::string> kOrder = {"path",       "heat_level",     "pairs_selected",
                                                  "pairs_used", "frozen_skipped", "ground_truth"};
  std::string text;
  const auto add = [&](const std::string& key, const Json& value) {
    text += (text.empty() ? "" : "; ") + key + ": " + json_text(value);
  };
  for (const std::string& key : kOrder)
    if (info.contains(key)) add(key, info.at(key));
  for (const auto& [key, value] : info.items())
    if (key != "name" && std::find(kOrder.begin(), kOrder.end(), key) == kOrder.end()) add(key, value);
  return text.empty() ? "No details recorded." : text + ".";
}

// Fig. 5.14: one group per extractor, one bar per dataset. Pipelines sharing
// an extractor detect the same keypoints; their mean is shown.
BarChart keypoints_chart(const MergedRuns& m) {
  BarChart c;
  c.id = "fig-keypoints";
  c.title = "Keypoints per extractor over the datasets (fig. 5.14)";
  c.y_label = "Mean keypoints (left image)";
  c.decimals = 0;
  for (const ResultRow& r : m.rows)
    if (std::find(c.groups.begin(), c.groups.end(), r.extractor) == c.groups.end()) c.groups.push_back(r.extractor);
  for (const std::string& dataset : m.datasets) {
    BarSeries s{dataset, {}};
    for (const std::string& extractor : c.groups) {
      double sum = 0;
      int n = 0;
      for (const ResultRow& r : m.rows)
        if (r.dataset == dataset && r.extractor == extractor) sum += r.keypoints, ++n;
      s.values.push_back(n > 0 ? std::optional<double>(sum / n) : std::nullopt);
    }
    c.series.push_back(std::move(s));
  }
  return c;
}

// Fig. 5.15: match rate, recall and efficiency per combination of one dataset.
BarChart rates_chart(const MergedRuns& m, const std::string& dataset) {
  BarChart c;
  c.id = "fig-rates-" + slug(dataset);
  c.title = "Rate metrics, " + dataset + " (fig. 5.15)";
  c.y_label = "Rate";
  c.decimals = 3;
  BarSeries rate{"Match rate", {}}, recall{"Recall", {}}, efficiency{"Efficiency", {}};
  for (const ResultRow* r : rows_of(m, dataset)) {
    c.groups.push_back(r->pipeline);
    rate.values.push_back(r->match_rate);
    recall.values.push_back(r->recall);
    efficiency.values.push_back(r->efficiency);
  }
  c.series = {rate, recall, efficiency};
  return c;
}

// Figs. 5.16-5.17: relative change (a - b) / b of each rate, in percent.
BarChart change_chart(const MergedRuns& m, const std::string& a, const std::string& b) {
  BarChart c;
  c.id = "fig-change-" + slug(a) + "-vs-" + slug(b);
  c.title = "Change in rate metrics in " + a + " relative to " + b + " (figs. 5.16-5.17)";
  c.y_label = "Relative change (%)";
  c.decimals = 1;
  c.value_suffix = "%";
  const auto change = [](double va, double vb) {
    return vb != 0 ? std::optional<double>(100.0 * (va - vb) / vb) : std::nullopt;
  };
  BarSeries rate{"Match rate", {}}, recall{"Recall", {}}, efficiency{"Efficiency", {}};
  for (const std::string& pipeline : m.pipelines) {
    const ResultRow* ra = find_row(m, a, pipeline);
    const ResultRow* rb = find_row(m, b, pipeline);
    if (!ra || !rb) continue;
    c.groups.push_back(pipeline);
    rate.values.push_back(change(ra->match_rate, rb->match_rate));
    recall.values.push_back(change(ra->recall, rb->recall));
    efficiency.values.push_back(change(ra->efficiency, rb->efficiency));
  }
  c.series = {rate, recall, efficiency};
  return c;
}

// Figs. 5.18 and 5.19: one metric per combination, one bar per dataset.
BarChart per_dataset_chart(const MergedRuns& m, std::string id, std::string title, std::string y_label, int decimals,
                           std::optional<double> (*get)(const ResultRow&)) {
  BarChart c;
  c.id = std::move(id);
  c.title = std::move(title);
  c.y_label = std::move(y_label);
  c.decimals = decimals;
  c.groups = m.pipelines;
  for (const std::string& dataset : m.datasets) {
    BarSeries s{dataset, {}};
    for (const std::string& pipeline : m.pipelines) {
      const ResultRow* r = find_row(m, dataset, pipeline);
      s.values.push_back(r ? get(*r) : std::nullopt);
    }
    c.series.push_back(std::move(s));
  }
  return c;
}

std::string rated(double score) {
  return std::string(rating_name(rating_of(score))) + " (" + format_number(score, 2) + ")";
}

Table ranking_table(const std::vector<Candidate>& top) {
  Table t;
  t.header = {"Rank",      "Candidate",       "Number of keypoints", "Efficiency", "Distribution of keypoints",
              "Real-time", "BoVW compatible", "Mean score",          "Datasets"};
  t.text_columns = 7;
  for (std::size_t i = 0; i < top.size(); ++i) {
    const Candidate& c = top[i];
    t.rows.push_back({std::to_string(i + 1), c.pipeline, rated(c.keypoints), rated(c.efficiency), rated(c.distribution),
                      rated(c.real_time), c.bovw ? "Yes" : "No", format_number(c.mean, 2), std::to_string(c.datasets)});
    t.bold.push_back(false);
  }
  return t;
}

Table bands_table() {
  Table t;
  t.header = {"Rating", "Insufficient", "Sufficient", "Good", "Very good", "High", "Excellent"};
  t.rows = {{"Score", "< 5.5", "[5.5, 6.5)", "[6.5, 7.5)", "[7.5, 8.5)", "[8.5, 10.0)", "10.0"}};
  t.bold = {false};
  t.text_columns = 7;
  return t;
}

// What produced a run: its file, status, environment and protocol.
void add_run_section(Document& doc, const RunFile& run, std::size_t index) {
  const Json& j = run.json;
  doc.push_back(
      heading(3, "run-" + std::to_string(index + 1), "Run " + std::to_string(index + 1) + ": " + run.path.string()));
  Table t;
  t.header = {"Field", "Value"};
  t.text_columns = 2;
  const auto add = [&](const std::string& key, const Json& value) {
    t.rows.push_back({key, json_text(value)});
    t.bold.push_back(false);
  };
  for (const char* key : {"schema", "created_utc", "completed", "error", "reference_pipeline"})
    if (j.contains(key)) add(key, j.at(key));
  for (const auto& [key, value] : j.at("environment").items()) add("environment." + key, value);
  std::string names;
  for (const Json& d : j.at("datasets")) names += (names.empty() ? "" : ", ") + d.at("name").get<std::string>();
  add("datasets", names.empty() ? Json("none") : Json(names));
  add("results", j.at("results").size());
  doc.push_back(table_block(std::move(t)));
  doc.push_back(text_block(Block::Kind::Paragraph, "Protocol:"));
  doc.push_back(text_block(Block::Kind::Code, j.at("protocol").dump(2)));
}

// Warnings a reader must see before trusting the numbers.
std::vector<std::string> run_warnings(const std::vector<RunFile>& runs) {
  std::vector<std::string> notes;
  for (const RunFile& run : runs) {
    const Json& j = run.json;
    if (!j.at("completed").get<bool>()) {
      const std::string why =
          j.contains("error") && j.at("error").is_string() ? j.at("error").get<std::string>() : "no reason recorded";
      notes.push_back(run.path.string() + " did not complete (" + why + "): its results may be partial.");
    }
    const Json& env = j.at("environment");
    if (env.contains("shards_concurrent_on_one_host") && env.at("shards_concurrent_on_one_host") == true) {
      notes.push_back(run.path.string() + ": merged from shards that ran at the same time on one host: FPS and "
                                          "speed ratios include each other's load.");
    } else if (env.at("timing_under_load").get<bool>()) {
      const std::string jobs = env.contains("jobs") ? json_text(env.at("jobs")) : "several";
      notes.push_back(run.path.string() + ": timings were taken under load (" + jobs +
                      " jobs in parallel): FPS and speed ratios are not isolated.");
    }
  }
  return notes;
}

// ---- spread over seeds -------------------------------------------------------

std::string spread_cell(const Spread& s, int decimals) {
  if (s.n == 0) return "-";
  return format_number(s.mean, decimals) + " ± " + format_number(s.std, decimals) + " (" +
         format_number(s.min, decimals) + "–" + format_number(s.max, decimals) + ")";
}

Table spread_table(const std::vector<SpreadRow>& rows, bool slam) {
  Table t;
  t.header = slam ? std::vector<std::string>{"Config / dataset group", "Seeds", "ATE RMSE [m]", "ATE [% of path]",
                                             "Median time per frame [ms]", "Frames tracked [%]"}
                  : std::vector<std::string>{"Dataset group", "Combination", "Seeds", "Keypoints", "Match rate",
                                             "Recall", "Efficiency", "Entropy", "FPS", "True precision"};
  t.text_columns = slam ? 1 : 2;
  const std::vector<int> decimals = slam ? std::vector<int>{3, 2, 1, 1} : std::vector<int>{0, 3, 3, 3, 0, 1, 3};
  for (const SpreadRow& r : rows) {
    std::vector<std::string> row = {r.group};
    if (!slam) row.push_back(r.pipeline);
    std::size_t seeds = 0;
    for (const Spread& m : r.metrics) seeds = std::max(seeds, m.n);
    row.push_back(std::to_string(seeds));
    for (std::size_t m = 0; m < r.metrics.size(); ++m) row.push_back(spread_cell(r.metrics[m], decimals[m]));
    t.rows.push_back(std::move(row));
    t.bold.push_back(false);
  }
  return t;
}

void add_spread_section(Document& doc, const std::vector<SpreadRow>& rows, bool slam) {
  if (rows.empty()) return;
  doc.push_back(heading(slam ? 3 : 2, slam ? "slam-spread" : "spread", "Spread over seeds"));
  doc.push_back(text_block(
      Block::Kind::Paragraph,
      std::string(slam ? "SLAM output folders" : "Datasets") +
          " whose names differ only in a trailing -s<seed> (as firebot sweep names the sequences it simulates) are "
          "seeds of one group. Each cell: mean ± standard deviation (sample, n - 1) (minimum–maximum) over the "
          "seeds."));
  doc.push_back(table_block(spread_table(rows, slam)));
}

void add_bench_sections(Document& doc, const std::vector<RunFile>& runs, const MergedRuns& m) {
  const std::vector<Candidate> top = rank_candidates(m, 6);
  std::set<std::string> top_names;
  for (const Candidate& c : top) top_names.insert(c.pipeline);
  if (top_names.size() == m.pipelines.size()) top_names.clear();  // bold only means something when some are left out

  std::string files;
  for (const RunFile& run : runs) files += (files.empty() ? "" : ", ") + run.path.string();
  std::string datasets;
  for (const std::string& d : m.datasets) datasets += (datasets.empty() ? "" : ", ") + d;
  doc.push_back(text_block(Block::Kind::Paragraph,
                           "Generated by firebot report from " + std::to_string(runs.size()) + " run file(s): " +
                               files + ". Datasets in the order given: " + (datasets.empty() ? "none" : datasets) +
                               " (give them from the coldest to the hottest to read the change plots as in the "
                               "thesis). Bold rows are the top candidates of the ranking."));
  for (const std::string& note : run_warnings(runs)) doc.push_back(text_block(Block::Kind::Note, note));
  if (m.rows.empty()) doc.push_back(text_block(Block::Kind::Note, "The run files hold no results."));

  doc.push_back(heading(2, "results", "Results per dataset (tables 10-12)"));
  doc.push_back(text_block(Block::Kind::Paragraph,
                           "Means over the frames of each dataset. Entropy is on the thesis's scale (chi-squared on "
                           "inlier counts per bin, 320 bins); Entropy (normalised) is eq. 44 with shares, 0 (uniform) "
                           "to 319 (one bin). Ground-truth columns appear when the dataset has ground truth."));
  for (std::size_t d = 0; d < m.datasets.size(); ++d) {
    const std::string& dataset = m.datasets[d];
    doc.push_back(heading(3, "results-" + slug(dataset), dataset));
    const Json& info = m.dataset_info[d];
    if (info.contains("error") && info.at("error").is_string())
      doc.push_back(text_block(Block::Kind::Note, dataset + ": " + info.at("error").get<std::string>()));
    doc.push_back(text_block(Block::Kind::Paragraph, dataset_summary(m.dataset_info[d])));
    doc.push_back(table_block(results_table(m, dataset, top_names)));
    doc.push_back(table_block(frames_table(m, runs, dataset)));
  }

  add_spread_section(doc, bench_spread(m), false);

  doc.push_back(heading(2, "keypoints", "Keypoints per extractor (fig. 5.14)"));
  doc.push_back(chart_block(keypoints_chart(m)));

  doc.push_back(heading(2, "rates", "Rate metrics (fig. 5.15)"));
  for (const std::string& dataset : m.datasets) doc.push_back(chart_block(rates_chart(m, dataset)));

  doc.push_back(heading(2, "change", "Change of the rates between datasets (figs. 5.16-5.17)"));
  if (m.datasets.size() < 2) {
    doc.push_back(text_block(Block::Kind::Paragraph, "Needs at least two datasets."));
  } else {
    doc.push_back(text_block(Block::Kind::Paragraph,
                             "For each pair of consecutive datasets A, B: 100 x (A - B) / B per combination. Negative "
                             "values are a decrease in A with respect to B, as figs. 5.16-5.17 show for TSC 1 and "
                             "TSC 2 with respect to TSC 3."));
    for (std::size_t d = 0; d + 1 < m.datasets.size(); ++d)
      doc.push_back(chart_block(change_chart(m, m.datasets[d], m.datasets[d + 1])));
  }

  doc.push_back(heading(2, "entropy", "Mean entropy (fig. 5.18)"));
  doc.push_back(chart_block(per_dataset_chart(m, "fig-entropy", "Mean entropy per frame (fig. 5.18, thesis scale)",
                                              "Entropy (chi-squared on counts)", 0,
                                              [](const ResultRow& r) { return r.entropy_counts; })));
  doc.push_back(heading(2, "fps", "Frames per second (fig. 5.19)"));
  doc.push_back(chart_block(per_dataset_chart(m, "fig-fps", "Average frames per second (fig. 5.19)", "FPS (timed part)",
                                              1, [](const ResultRow& r) { return std::optional<double>(r.fps); })));

  doc.push_back(heading(2, "ranking", "Ranking of the top candidates (tables 13-14)"));
  doc.push_back(list_block(scoring_rule_text()));
  doc.push_back(table_block(bands_table()));
  doc.push_back(table_block(ranking_table(top)));
  doc.push_back(text_block(Block::Kind::Paragraph, "Scores of all combinations, by the same rule:"));
  doc.push_back(table_block(ranking_table(rank_candidates(m, m.pipelines.size()))));
}

// ---- SLAM runs ---------------------------------------------------------------


std::optional<double> scaled(std::optional<double> v, double factor) {
  if (v) return *v * factor;
  return v;
}

std::string string_at(const Json& j, std::initializer_list<const char*> path, const std::string& fallback = "-") {
  const Json* node = &j;
  for (const char* key : path) {
    if (!node->is_object() || !node->contains(key)) return fallback;
    node = &node->at(key);
  }
  return node->is_string() ? node->get<std::string>() : fallback;
}

// A run's name in the tables: its folder as given.
std::string slam_label(const SlamRun& run) { return run.dir.string(); }

// Keys of the object at `key` of each json, in order of first appearance.
std::vector<std::string> union_keys(const std::vector<const Json*>& jsons, const char* key) {
  std::vector<std::string> keys;
  for (const Json* j : jsons)
    if (j->is_object() && j->contains(key) && j->at(key).is_object())
      for (const auto& [k, v] : j->at(key).items())
        if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  return keys;
}

// Empty ("-") for runs without loop closing (no vocabulary, or an older slam.json).
std::string loop_count(const Json& slam, const char* key) { return format_number(number_at(slam, {"loop_closing", key}), 0); }

Table slam_frames_table(const std::vector<SlamRun>& runs) {
  Table t;
  t.header = {"Run",      "Pipeline", "Dataset",   "Frames",     "Tracked",   "Relocalised",
              "Frozen",   "Lost",     "Dropped",   "Maps",       "Keyframes", "Map points",
              "Filtered points", "Loops closed", "Maps merged"};
  t.text_columns = 3;
  for (const SlamRun& r : runs) {
    const Json& s = r.slam;
    const auto total = [&](const char* key) { return format_number(number_at(s, {"totals", key}), 0); };
    t.rows.push_back({slam_label(r), string_at(s, {"config", "pipeline", "name"}), string_at(s, {"dataset", "path"}),
                      total("frames"), total("tracked"), total("relocalised"), total("frozen"), total("lost"),
                      total("dropped"), total("maps"), total("keyframes"), total("map_points"),
                      total("map_points_filtered"), loop_count(s, "loops"), loop_count(s, "merges")});
    t.bold.push_back(false);
  }
  return t;
}

Table slam_accuracy_table(const std::vector<SlamRun>& runs) {
  std::vector<const Json*> evals;
  for (const SlamRun& r : runs) evals.push_back(&r.eval);
  const std::vector<std::string> deltas = union_keys(evals, "rpe");
  Table t;
  t.header = {"Run", "Alignment", "Associated", "Path [m]", "ATE RMSE [m]", "ATE [% of path]", "ATE median [m]",
              "ATE max [m]"};
  t.text_columns = 2;
  for (const std::string& d : deltas) {
    t.header.push_back("RPE " + d + " translation RMSE [m]");
    t.header.push_back("RPE " + d + " rotation RMSE [deg]");
  }
  for (const SlamRun& r : runs) {
    const Json& e = r.eval;
    std::vector<std::string> row = {slam_label(r),
                                    e.is_null() ? "no eval.json" : string_at(e, {"alignment", "type"}),
                                    format_number(number_at(e, {"associated"}), 0),
                                    format_number(number_at(e, {"path_length_m"}), 1),
                                    format_number(number_at(e, {"ate", "rmse"}), 3),
                                    format_number(number_at(e, {"ate_percent_of_path"}), 2),
                                    format_number(number_at(e, {"ate", "median"}), 3),
                                    format_number(number_at(e, {"ate", "max"}), 3)};
    for (const std::string& d : deltas) {
      const Json rpe = e.is_object() && e.contains("rpe") && e.at("rpe").is_object() && e.at("rpe").contains(d)
                           ? e.at("rpe").at(d)
                           : Json();
      row.push_back(format_number(number_at(rpe, {"translation_m", "rmse"}), 3));
      row.push_back(format_number(number_at(rpe, {"rotation_deg", "rmse"}), 2));
    }
    t.rows.push_back(std::move(row));
    t.bold.push_back(false);
  }
  return t;
}

Table slam_map_table(const std::vector<SlamRun>& runs) {
  Table t;
  t.header = {"Run",         "Alignment from", "Points",      "Median [m]",   "p90 [m]",
              "Mean [m]",    "Within 5 cm",    "Within 10 cm", "Within 25 cm", "Outside room"};
  t.text_columns = 2;
  for (const SlamRun& r : runs) {
    const Json& e = r.eval_map;
    const auto share = [&](const char* key) {
      const std::string text = format_number(scaled(number_at(e, {key}), 100.0), 1);
      return text == "-" ? text : text + "%";
    };
    t.rows.push_back({slam_label(r), e.is_null() ? "no eval_map.json" : string_at(e, {"alignment", "from"}),
                      format_number(number_at(e, {"points"}), 0), format_number(number_at(e, {"distance_m", "median"}), 3),
                      format_number(number_at(e, {"distance_m", "p90"}), 3),
                      format_number(number_at(e, {"distance_m", "mean"}), 3), share("within_5cm"), share("within_10cm"),
                      share("within_25cm"), format_number(number_at(e, {"outside_room"}), 0)});
    t.bold.push_back(false);
  }
  return t;
}

Table slam_timing_table(const std::vector<SlamRun>& runs) {
  std::vector<const Json*> timings;
  for (const SlamRun& r : runs) timings.push_back(&r.timing);
  // The stages in the order a frame passes them, then any others (JSON keys are sorted).
  std::vector<std::string> stages;
  const std::vector<std::string> recorded = union_keys(timings, "median_stage_ms");
  for (const char* known : {"prepare", "frontend", "tracking", "mapping"})
    if (std::find(recorded.begin(), recorded.end(), known) != recorded.end()) stages.push_back(known);
  for (const std::string& k : recorded)
    if (std::find(stages.begin(), stages.end(), k) == stages.end()) stages.push_back(k);
  Table t;
  t.header = {"Run", "Mode", "Median [ms/frame]", "Mean [ms/frame]", "p90 [ms/frame]", "Max [ms/frame]"};
  t.text_columns = 2;
  for (const std::string& s : stages) t.header.push_back(s + " median [ms]");
  t.header.push_back("Peak RSS [MiB]");
  for (const SlamRun& r : runs) {
    const Json& tm = r.timing;
    std::string mode = r.slam.value("mode", Json::object()).value("deterministic", false) ? "deterministic" : "threaded";
    if (r.slam.value("mode", Json::object()).value("realtime", false)) mode += ", realtime";
    std::vector<std::string> row = {slam_label(r), mode, format_number(number_at(tm, {"median_ms_per_frame"}), 1),
                                    format_number(number_at(tm, {"mean_ms_per_frame"}), 1),
                                    format_number(number_at(tm, {"p90_ms_per_frame"}), 1),
                                    format_number(number_at(tm, {"max_ms_per_frame"}), 1)};
    for (const std::string& s : stages) {
      const Json stage = tm.is_object() && tm.contains("median_stage_ms") && tm.at("median_stage_ms").is_object() &&
                                 tm.at("median_stage_ms").contains(s)
                             ? tm.at("median_stage_ms").at(s)
                             : Json();
      row.push_back(format_number(stage.is_number() ? std::optional<double>(stage.get<double>()) : std::nullopt, 1));
    }
    row.push_back(format_number(scaled(number_at(tm, {"peak_rss_bytes"}), 1.0 / 1048576.0), 0));
    t.rows.push_back(std::move(row));
    t.bold.push_back(false);
  }
  return t;
}

// eval.svg's <svg> element (anything before it, such as an XML prolog,
// dropped); empty when there is none or it could run code.
std::string inline_svg(const std::string& text) {
  const std::size_t begin = text.find("<svg");
  const std::size_t end = text.rfind("</svg>");
  if (begin == std::string::npos || end == std::string::npos || end < begin) return "";
  std::string svg = text.substr(begin, end + 6 - begin);
  for (const char* bad : {"<script", "<foreignObject", "javascript:", "href=\"http"})
    if (svg.find(bad) != std::string::npos) return "";
  return svg;
}

void add_slam_section(Document& doc, const std::vector<SlamRun>& runs) {
  doc.push_back(heading(2, "slam", "SLAM runs"));
  doc.push_back(text_block(
      Block::Kind::Paragraph,
      "Outputs of firebot slam (slam.json), with its trajectory evaluation against the ground truth (eval.json: ATE "
      "after the alignment shown, RPE per delta of path or time) and the map evaluation of firebot eval-map "
      "(eval_map.json: distance of every map point to the nearest true surface after the trajectory's alignment). "
      "Tracked frames exclude frozen ones (FFC/NUC: their pose is propagated); \"-\" means not recorded."));
  for (const SlamRun& r : runs)
    if (!r.slam.at("completed").get<bool>()) {
      const Json& error = r.slam.contains("error") ? r.slam.at("error") : Json();
      doc.push_back(text_block(Block::Kind::Note, slam_label(r) + " did not complete (" +
                                                      (error.is_string() ? error.get<std::string>() : "stopped") +
                                                      "): its numbers cover the frames before it stopped."));
    }
  doc.push_back(heading(3, "slam-frames", "Frames, maps and points"));
  doc.push_back(table_block(slam_frames_table(runs)));
  doc.push_back(heading(3, "slam-accuracy", "Trajectory accuracy (ATE, RPE)"));
  doc.push_back(table_block(slam_accuracy_table(runs)));
  doc.push_back(heading(3, "slam-map", "Map accuracy"));
  if (std::none_of(runs.begin(), runs.end(), [](const SlamRun& r) { return r.eval_map.is_object(); }))
    doc.push_back(text_block(Block::Kind::Paragraph,
                             "No run has eval_map.json (firebot eval-map DIR/map.ply --trajectory DIR/trajectory.tum "
                             "--gt DATASET writes it)."));
  else
    doc.push_back(table_block(slam_map_table(runs)));
  doc.push_back(heading(3, "slam-timing", "Time per frame"));
  doc.push_back(text_block(Block::Kind::Paragraph,
                           "Wall-clock time per frame from reading the pair to the tracked pose (local mapping runs "
                           "beside it unless deterministic); stage medians as slam.json records them."));
  doc.push_back(table_block(slam_timing_table(runs)));
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string n = std::to_string(i + 1);
    doc.push_back(heading(3, "slam-trajectory-" + n, "Trajectory " + n + ": " + slam_label(runs[i])));
    const std::string svg = inline_svg(runs[i].eval_svg);
    if (svg.empty()) {
      doc.push_back(text_block(Block::Kind::Paragraph, runs[i].eval_svg.empty()
                                                           ? "No eval.svg in " + runs[i].dir.string() + "."
                                                           : "eval.svg of " + runs[i].dir.string() +
                                                                 " holds no plain <svg> element: not shown."));
      continue;
    }
    Block b;
    b.kind = Block::Kind::Svg;
    b.id = "fig-slam-trajectory-" + n;
    b.text = "Estimated trajectory (aligned) over the ground truth: " + runs[i].dir.string() + "/eval.svg";
    b.svg = svg;
    b.file = "slam-" + n + "-trajectory.svg";
    doc.push_back(std::move(b));
  }
  add_spread_section(doc, slam_spread(runs), true);
}

Document build_document(const std::vector<RunFile>& runs, const MergedRuns& m, const std::vector<SlamRun>& slam_runs) {
  Document doc;
  if (runs.empty()) {
    std::string dirs;
    for (const SlamRun& run : slam_runs) dirs += (dirs.empty() ? "" : ", ") + run.dir.string();
    doc.push_back(text_block(Block::Kind::Paragraph, "Generated by firebot report from " +
                                                         std::to_string(slam_runs.size()) +
                                                         " SLAM output folder(s): " + dirs + "."));
    add_slam_section(doc, slam_runs);
    return doc;
  }
  add_bench_sections(doc, runs, m);
  if (!slam_runs.empty()) add_slam_section(doc, slam_runs);
  doc.push_back(heading(2, "runs", "Runs: environment and protocol"));
  for (std::size_t r = 0; r < runs.size(); ++r) add_run_section(doc, runs[r], r);
  doc.push_back(heading(3, "merge", "Merged results"));
  if (m.overrides.empty())
    doc.push_back(text_block(Block::Kind::Paragraph, "No dataset x pipeline appears in more than one run file."));
  else
    doc.push_back(list_block(m.overrides));
  return doc;
}

// ---- rendering -------------------------------------------------------------

constexpr const char* kTitle = "Firebot benchmark report";

constexpr const char* kStyle = R"(body { font-family: sans-serif; margin: 24px; color: #222; }
table { border-collapse: collapse; margin: 8px 0 20px 0; font-size: 13px; }
th, td { border: 1px solid #bbb; padding: 3px 8px; }
th { background: #eef1f5; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.top td { font-weight: bold; }
.note { background: #fff3cd; border-left: 4px solid #e0a800; padding: 6px 10px; margin: 8px 0; }
.plot { margin: 8px 0 24px 0; }
.plot svg { max-width: 100%; height: auto; }
figure { margin: 0; }
figcaption { font-size: 12px; color: #555; }
pre { background: #f6f8fa; padding: 8px; font-size: 12px; overflow-x: auto; }
nav li { margin: 2px 0; })";

std::string html_table(const Table& t) {
  std::ostringstream out;
  out << "<table>\n<thead><tr>";
  for (const auto& h : t.header) out << "<th>" << xml_escape(h) << "</th>";
  out << "</tr></thead>\n<tbody>\n";
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    out << (t.bold[r] ? "<tr class=\"top\">" : "<tr>");
    for (std::size_t c = 0; c < t.rows[r].size(); ++c)
      out << (c < t.text_columns ? "<td>" : "<td class=\"num\">") << xml_escape(t.rows[r][c]) << "</td>";
    out << "</tr>\n";
  }
  out << "</tbody>\n</table>\n";
  return out.str();
}

std::string render_html(const Document& doc) {
  std::ostringstream out;
  out << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>" << kTitle
      << "</title>\n<style>\n"
      << kStyle << "\n</style>\n</head>\n<body>\n<h1>" << kTitle << "</h1>\n";
  out << "<nav>\n<ul>\n";
  for (const Block& b : doc)
    if (b.kind == Block::Kind::Heading && b.level == 2)
      out << "<li><a href=\"#" << b.id << "\">" << xml_escape(b.text) << "</a></li>\n";
  out << "</ul>\n</nav>\n";
  for (const Block& b : doc) {
    switch (b.kind) {
      case Block::Kind::Heading:
        out << "<h" << b.level << " id=\"" << b.id << "\">" << xml_escape(b.text) << "</h" << b.level << ">\n";
        break;
      case Block::Kind::Paragraph:
        out << "<p>" << xml_escape(b.text) << "</p>\n";
        break;
      case Block::Kind::Note:
        out << "<p class=\"note\"><strong>Note:</strong> " << xml_escape(b.text) << "</p>\n";
        break;
      case Block::Kind::List:
        out << "<ul>\n";
        for (const auto& item : b.items) out << "<li>" << xml_escape(item) << "</li>\n";
        out << "</ul>\n";
        break;
      case Block::Kind::Table:
        out << html_table(b.table);
        break;
      case Block::Kind::Chart:
        out << "<figure id=\"" << b.chart.id << "\">\n<div class=\"plot\">\n"
            << bar_chart_svg(b.chart) << "</div>\n<figcaption>" << xml_escape(b.chart.title)
            << ". The numbers are also in report.md.</figcaption>\n</figure>\n";
        break;
      case Block::Kind::Code:
        out << "<pre>" << xml_escape(b.text) << "</pre>\n";
        break;
      case Block::Kind::Svg:
        out << "<figure id=\"" << b.id << "\">\n<div class=\"plot\">\n"
            << b.svg << "\n</div>\n<figcaption>" << xml_escape(b.text) << ".</figcaption>\n</figure>\n";
        break;
    }
  }
  out << "</body>\n</html>\n";
  return out.str();
}

std::string markdown_table(const Table& t) {
  std::ostringstream out;
  out << '|';
  for (const auto& h : t.header) out << ' ' << markdown_cell(h) << " |";
  out << "\n|";
  for (std::size_t c = 0; c < t.header.size(); ++c) out << (c < t.text_columns ? "---|" : "---:|");
  out << '\n';
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    out << '|';
    for (const auto& cell : t.rows[r]) {
      const std::string text = markdown_cell(cell);
      out << ' ' << (t.bold[r] && text != "-" ? "**" + text + "**" : text) << " |";
    }
    out << '\n';
  }
  return out.str();
}

std::string render_markdown(const Document& doc) {
  std::ostringstream out;
  out << "# " << kTitle << "\n\n";
  for (const Block& b : doc) {
    switch (b.kind) {
      case Block::Kind::Heading:
        out << std::string(static_cast<std::size_t>(b.level), '#') << ' ' << b.text << "\n\n";
        break;
      case Block::Kind::Paragraph:
        out << b.text << "\n\n";
        break;
      case Block::Kind::Note:
        out << "> **Note:** " << b.text << "\n\n";
        break;
      case Block::Kind::List:
        for (const auto& item : b.items) out << "- " << item << '\n';
        out << '\n';
        break;
      case Block::Kind::Table:
        out << markdown_table(b.table) << '\n';
        break;
      case Block::Kind::Chart:
        out << "**" << b.chart.title << "** (plot: report.html#" << b.chart.id << "; " << b.chart.y_label << ")\n\n"
            << bar_chart_markdown(b.chart) << '\n';
        break;
      case Block::Kind::Code:
        out << "```json\n" << b.text << "\n```\n\n";
        break;
      case Block::Kind::Svg:
        out << "![" << b.text << "](" << b.file << ")\n\n";
        break;
    }
  }
  return out.str();
}

}  // namespace

ReportFiles write_report(const std::vector<RunFile>& runs, const std::filesystem::path& out_dir) {
  return write_report(runs, {}, out_dir);
}

ReportFiles write_report(const std::vector<RunFile>& runs, const std::vector<SlamRun>& slam_runs,
                         const std::filesystem::path& out_dir) {
  if (runs.empty() && slam_runs.empty()) throw ConfigError("report: no run files given");
  for (const RunFile& run : runs) validate_run(run);
  const MergedRuns merged = merge_runs(runs);
  const Document doc = build_document(runs, merged, slam_runs);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec || !std::filesystem::is_directory(out_dir)) throw DataError(out_dir, "cannot create the output folder");
  ReportFiles files{out_dir / "report.md", out_dir / "report.html"};
  slam::write_file_atomically(files.markdown, render_markdown(doc));
  slam::write_file_atomically(files.html, render_html(doc));
  for (const Block& b : doc)
    if (b.kind == Block::Kind::Svg) slam::write_file_atomically(out_dir / b.file, b.svg + "\n");
  const auto bench_rows = bench_spread(merged);
  const auto slam_rows = slam_spread(slam_runs);
  if (!bench_rows.empty() || !slam_rows.empty())
    slam::write_file_atomically(out_dir / "spread.json", spread_json(bench_rows, slam_rows).dump(1) + "\n");
  return files;
}

}  // namespace firebot::report
