#include "reports/realism_document.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace firebot::report {
namespace {

std::string format_with(const char* pattern, double value) {
  char text[48];
  std::snprintf(text, sizeof text, pattern, value);
  return text;
}

std::string yes_no(const std::optional<bool>& v) { return !v ? "n/a" : *v ? "yes" : "no"; }

std::string table_row(const std::vector<std::string>& cells) {
  std::string line = "|";
  for (const auto& c : cells) line += " " + c + " |";
  return line + "\n";
}

// "|---|---:|...": the first `text` columns left-aligned, the rest right.
std::string table_rule(std::size_t columns, std::size_t text) {
  std::string line = "|";
  for (std::size_t i = 0; i < columns; ++i) line += i < text ? "---|" : "---:|";
  return line + "\n";
}

std::string dataset_section(const DatasetComparison& d, const RealismTolerances& tol) {
  std::ostringstream md;
  md << "## " << d.dataset << ": " << d.heat_level << ", thesis table " << d.table << " (" << d.thesis_dataset
     << ")\n\n";
  const std::vector<std::string> header = {"row",    "keypoints", "thesis", "Δ",          "match rate", "thesis", "Δ",
                                           "recall", "thesis",    "Δ",      "efficiency", "thesis",     "Δ"};
  md << table_row(header) << table_rule(header.size(), 1);
  for (const auto& r : d.rows) {
    const auto rate = [](double ours, double thesis) {
      return std::vector<std::string>{format_with("%.3f", ours), format_with("%.3f", thesis), format_with("%+.3f", ours - thesis)};
    };
    std::vector<std::string> cells = {r.pipeline + (r.cnn ? " (CNN)" : ""), format_with("%.0f", r.ours.keypoints),
                                      format_with("%.0f", r.thesis.keypoints),
                                      format_with("%+.0f %%", 100.0 * (r.ours.keypoints / r.thesis.keypoints - 1.0))};
    for (const auto& part : {rate(r.ours.match_rate, r.thesis.match_rate), rate(r.ours.recall, r.thesis.recall),
                             rate(r.ours.efficiency, r.thesis.efficiency)})
      cells.insert(cells.end(), part.begin(), part.end());
    md << table_row(cells);
  }
  md << "\n- rows with recall and match rate within ±" << format_with("%.2f", tol.rate_abs) << ": " << d.rates_within
     << " of " << d.rows.size() << "\n- keypoints within ±" << format_with("%.0f", 100.0 * tol.keypoints_rel)
     << " %: " << d.keypoints_within << " of " << d.rows.size() << "\n";
  auto list = [&md](const char* label, const std::vector<std::string>& names) {
    if (names.empty()) return;
    md << "- " << label << ": ";
    for (std::size_t i = 0; i < names.size(); ++i) md << (i ? ", " : "") << names[i];
    md << "\n";
  };
  list("thesis rows not run", d.thesis_not_run);
  list("rows not in the thesis table", d.not_in_thesis);
  return md.str() + "\n";
}

std::string trends_section(const std::vector<TrendCheck>& trends) {
  std::ostringstream md;
  md << "## Trends of the thesis\n\nThe same check on the thesis's numbers and on ours; per heat level among the rows "
        "both have.\n\n";
  const std::vector<std::string> header = {"check", "thesis", "ours", "thesis values", "our values"};
  md << table_row(header) << table_rule(header.size(), header.size());
  for (const auto& t : trends)
    md << table_row({t.name, yes_no(t.thesis), yes_no(t.ours), t.thesis_values, t.our_values});
  return md.str() + "\n";
}

// "mean ± std" of one statistic of an image-stats sequence, "-" when absent.
std::string stat_cell(const Json& stats, const char* key, const char* pattern, double scale = 1.0) {
  if (!stats.is_object() || !stats.contains(key)) return "-";
  const Json& s = stats.at(key);
  if (!s.is_object() || !s.contains("mean") || !s.at("mean").is_number()) return "-";
  std::string cell = format_with(pattern, scale * s.at("mean").get<double>());
  if (s.contains("std") && s.at("std").is_number()) cell += " ± " + format_with(pattern, scale * s.at("std").get<double>());
  return cell;
}

std::string image_stats_section(const std::vector<ImageStatsFile>& files) {
  std::ostringstream md;
  md << "## Image statistics of the AGC output\n\n"
        "Mean ± std over the measured frames (`firebot image-stats`; method in its JSON). slope: radially averaged "
        "power spectrum, log-log fit; peak: largest spectral sample over the fitted law; g50/g90/g99: Sobel gradient "
        "percentiles [grey/px]; noise: temporal sigma of one frame [grey] (noise16: raw counts); col/row: column/row "
        "noise [grey]; sat/zero: share of pixels at 255/0; mean/std: the AGC output's.\n\n";
  const std::vector<std::string> header = {"dataset", "cam",     "frames", "slope", "peak",  "g50",    "g90",  "g99",
                                           "noise",   "noise16", "col",    "row",   "sat %", "zero %", "mean", "std"};
  md << table_row(header) << table_rule(header.size(), 2);
  for (const auto& file : files)
    for (const Json& seq : file.json.at("sequences")) {
      const Json stats = seq.value("stats", Json::object());
      md << table_row({seq.value("dataset", std::string("?")), seq.value("camera", std::string("?")),
                       std::to_string(seq.value("frames", 0)), stat_cell(stats, "spectrum_slope", "%.2f"),
                       stat_cell(stats, "peak_ratio", "%.0f"), stat_cell(stats, "gradient_p50", "%.2f"),
                       stat_cell(stats, "gradient_p90", "%.2f"), stat_cell(stats, "gradient_p99", "%.1f"),
                       stat_cell(stats, "temporal_noise", "%.2f"), stat_cell(stats, "temporal_noise_raw", "%.1f"),
                       stat_cell(stats, "column_noise", "%.2f"), stat_cell(stats, "row_noise", "%.2f"),
                       stat_cell(stats, "saturated_fraction", "%.2f", 100.0),
                       stat_cell(stats, "zero_fraction", "%.2f", 100.0), stat_cell(stats, "mean", "%.1f"),
                       stat_cell(stats, "stddev", "%.1f")});
    }
  return md.str() + "\n";
}

Json rates_json(const Rates& r) {
  return {{"keypoints", r.keypoints}, {"match_rate", r.match_rate}, {"recall", r.recall}, {"efficiency", r.efficiency}};
}

Json optional_bool(const std::optional<bool>& v) { return v ? Json(*v) : Json(); }

}  // namespace

ImageStatsFile load_image_stats(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "image statistics file not found");
  std::stringstream text;
  text << in.rdbuf();
  ImageStatsFile file{path, Json()};
  try {
    file.json = Json::parse(text.str());
  } catch (const Json::exception& e) {  // also out_of_range: a number like 1e400 (tests/fuzz)
    throw DataError(path, std::string("not valid JSON (") + e.what() + ")");
  }
  // Not value("schema", std::string()): a schema that is not a string threw a
  // json type_error (the pattern tests/fuzz found in bench/baseline.cpp).
  if (!file.json.is_object() || !file.json.contains("schema") || !file.json["schema"].is_string() ||
      file.json["schema"] != kImageStatsSchema)
    throw DataError(path, std::string("schema: expected \"") + kImageStatsSchema + "\" (firebot image-stats --json)");
  if (!file.json.contains("sequences") || !file.json.at("sequences").is_array())
    throw DataError(path, "sequences: missing or not an array");
  return file;
}

std::string realism_markdown(const RealismComparison& comparison, const RealismInputs& inputs) {
  std::ostringstream md;
  md << "# Simulator realism: our benchmark against the thesis's tables 10-12\n\n"
     << "Thesis tables: `" << inputs.thesis.string() << "` (TSC 1/2/3 = cold/warm/hot). Run files:";
  for (const auto& run : inputs.runs) md << " `" << run.string() << "`";
  md << ". Δ = ours - thesis (keypoints: relative).\n\n";
  for (const auto& s : comparison.skipped) md << "- not compared: " << s << "\n";
  if (!comparison.skipped.empty()) md << "\n";
  for (const auto& d : comparison.datasets) md << dataset_section(d, comparison.tolerances);
  md << trends_section(comparison.trends);
  if (!inputs.image_stats.empty()) md << image_stats_section(inputs.image_stats);
  return md.str();
}

Json realism_json(const RealismComparison& comparison, const RealismInputs& inputs) {
  Json datasets = Json::array();
  for (const auto& d : comparison.datasets) {
    Json rows = Json::array();
    for (const auto& r : d.rows)
      rows.push_back({{"pipeline", r.pipeline},
                      {"cnn", r.cnn},
                      {"descriptor", r.descriptor},
                      {"ours", rates_json(r.ours)},
                      {"thesis", rates_json(r.thesis)},
                      {"delta",
                       {{"keypoints_rel", r.ours.keypoints / r.thesis.keypoints - 1.0},
                        {"match_rate", r.ours.match_rate - r.thesis.match_rate},
                        {"recall", r.ours.recall - r.thesis.recall},
                        {"efficiency", r.ours.efficiency - r.thesis.efficiency}}},
                      {"rates_within", r.rates_within},
                      {"keypoints_within", r.keypoints_within}});
    datasets.push_back({{"dataset", d.dataset},
                        {"heat_level", d.heat_level},
                        {"thesis_table", d.table},
                        {"thesis_dataset", d.thesis_dataset},
                        {"compared", d.rows.size()},
                        {"rates_within", d.rates_within},
                        {"keypoints_within", d.keypoints_within},
                        {"thesis_not_run", d.thesis_not_run},
                        {"not_in_thesis", d.not_in_thesis},
                        {"rows", rows}});
  }
  Json trends = Json::array();
  for (const auto& t : comparison.trends)
    trends.push_back({{"check", t.name},
                      {"thesis", optional_bool(t.thesis)},
                      {"ours", optional_bool(t.ours)},
                      {"thesis_values", t.thesis_values},
                      {"our_values", t.our_values}});
  Json runs = Json::array();
  for (const auto& r : inputs.runs) runs.push_back(r.string());
  Json stats = Json::array();
  for (const auto& f : inputs.image_stats)
    for (const Json& seq : f.json.at("sequences")) stats.push_back(seq);
  return {
      {"schema", "firebot.realism/1"},
      {"thesis_tables", inputs.thesis.string()},
      {"runs", runs},
      {"tolerances",
       {{"rate_abs", comparison.tolerances.rate_abs}, {"keypoints_rel", comparison.tolerances.keypoints_rel}}},
      {"skipped", comparison.skipped},
      {"datasets", datasets},
      {"trends", trends},
      {"image_stats_method", inputs.image_stats.empty() ? Json() : inputs.image_stats[0].json.value("method", Json())},
      {"image_stats", stats}};
}

}  // namespace firebot::report
