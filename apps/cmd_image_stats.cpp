// `firebot image-stats`: how real a sequence's images look (spectrum slope,
// periodic peaks, gradients, temporal/column/row noise, saturation) on the
// AGC output, one row per sequence (and camera); the same numbers for a real
// recording and a simulated one (bench/image_stats_survey.h).

#include <cstdio>
#include <fstream>

#include "apps/commands.h"
#include "bench/image_stats_survey.h"
#include "core/error.h"

namespace firebot::cli {
namespace {

struct ImageStatsArgs {
  std::vector<std::string> datasets;
  std::string json;
  std::size_t first = 0;
  std::size_t frames = 0;
  std::size_t stride = 10;
  bool right = false;
  bool quiet = false;
};

// "-" for a statistic no frame gave (e.g. raw noise of an 8-bit sequence).
std::string cell(const Spread& s, const char* format, double scale = 1.0) {
  if (s.n == 0) return "-";
  char text[32];
  std::snprintf(text, sizeof text, format, s.mean * scale);
  return text;
}

void print_table(const std::vector<ImageStatsRow>& rows) {
  std::printf("%-22s %-5s %6s %6s %7s %6s %6s %6s %6s %7s %6s %6s %6s %6s %6s %6s\n", "dataset", "cam", "frames",
              "slope", "peak", "g50", "g90", "g99", "noise", "noise16", "col", "row", "sat%", "zero%", "mean", "std");
  for (const auto& r : rows)
    std::printf("%-22s %-5s %6zu %6s %7s %6s %6s %6s %6s %7s %6s %6s %6s %6s %6s %6s\n", r.dataset.c_str(),
                r.camera.c_str(), r.frames, cell(r.spectrum_slope, "%.2f").c_str(), cell(r.peak_ratio, "%.0f").c_str(),
                cell(r.gradient_p50, "%.2f").c_str(), cell(r.gradient_p90, "%.2f").c_str(),
                cell(r.gradient_p99, "%.1f").c_str(), cell(r.temporal_noise, "%.2f").c_str(),
                cell(r.temporal_noise_raw, "%.1f").c_str(), cell(r.column_noise, "%.2f").c_str(),
                cell(r.row_noise, "%.2f").c_str(), cell(r.saturated_fraction, "%.2f", 100.0).c_str(),
                cell(r.zero_fraction, "%.2f", 100.0).c_str(), cell(r.mean, "%.1f").c_str(),
                cell(r.stddev, "%.1f").c_str());
  std::printf(
      "means over the frames (spreads in the JSON); slope: power spectrum, peak: periodic-peak ratio, g: "
      "Sobel gradient percentiles [grey/px], noise: temporal sigma [grey] (noise16: raw counts), col/row: "
      "column/row noise [grey], sat/zero: pixels at 255/0\n");
}

int run(const ImageStatsArgs& args) {
  ImageStatsOptions options;
  for (const auto& d : args.datasets) options.datasets.emplace_back(d);
  options.selection.first = args.first;
  if (args.frames > 0) options.selection.count = args.frames;
  options.selection.stride = args.stride;
  options.right = args.right;
  options.progress = args.quiet ? 0 : -1;

  const auto rows = survey_image_stats(options);
  if (!args.quiet) print_table(rows);
  if (!args.json.empty()) {
    std::ofstream out(args.json);
    out << to_json(rows, options).dump(1) << '\n';
    if (!out) throw DataError(args.json, "cannot write JSON");
  }
  return 0;
}

void add_image_stats_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "image-stats",
      "Spectrum slope, periodic peaks, gradients, temporal/column/row noise, saturation of the AGC output");
  auto args = std::make_shared<ImageStatsArgs>();
  cmd->add_option("--dataset", args->datasets, "ASL sequence folder (repeatable)")->required();
  cmd->add_option("--json", args->json, "Also write the rows as JSON (schema firebot.image-stats/1)");
  cmd->add_option("--first", args->first, "Index of the first pair");
  cmd->add_option("--frames", args->frames, "Number of pairs after the stride (0 = all)");
  cmd->add_option("--stride", args->stride, "Measure every N-th pair")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--right", args->right, "Also the right camera (a row of its own)");
  cmd->add_flag("--quiet", args->quiet, "No progress and no table");
  cmd->callback([&action, args] { action = [args] { return run(*args); }; });
}

const CommandRegistrar kRegisterImageStats("image-stats", add_image_stats_command);

}  // namespace
}  // namespace firebot::cli
